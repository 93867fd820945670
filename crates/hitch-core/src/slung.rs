//! The vocabulary of a multirotor carrying a point-mass load on a cable (Santos, *Load
//! transportation using rotary-wing UAVs*, IST Lisbon; Sreenath, Lee & Kumar, CDC 2013): the
//! load's signal, which the load controllers need and the slung-load plant
//! (`hitch-dynamics::slung_load`) provides.
//!
//! Conventions (ENU, as everywhere in hitch): `q ∈ S²` is the unit vector from the vehicle to
//! the load (`q = −e₃` when the load hangs at rest), `ω ⊥ q` its angular velocity (`q̇ = ω × q`),
//! `x_L = x_Q + l q` while the cable is taut.
//!
//! [`LoadReference`] is a load trajectory's value to the 6th derivative; [`load_nominal`] is the
//! differential flatness map from it to the vehicle's state and inputs (the geometric load
//! controller's feedforward; trajectories are in `hitch-trajectory::load`).

use crate::error::{ParamError, check_positive, check_vec3};
use crate::flatness::{FlatnessError, thrust_attitude_jet};
use crate::jet::{Jet, Jet3};
use crate::reference::FlatReference;
use crate::signals::Signal;
use crate::state::RigidBodyState;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// What a load sensor reports: the load's position and velocity, the cable direction and its
/// angular velocity, and whether the cable is taut. (The tension depends on the actuation; the
/// plant reports it beside, e.g. `hitch-dynamics`' `SlungLoad::cable_dynamics`.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadMeasurement {
    /// Load position (m, world).
    pub x_l: Vector3<f64>,
    /// Load velocity (m/s, world).
    pub v_l: Vector3<f64>,
    /// Cable direction, vehicle to load (unit; while slack, the direction of the load from the
    /// vehicle).
    pub q: Vector3<f64>,
    /// Angular velocity of `q` (rad/s, world, orthogonal to `q`).
    pub w: Vector3<f64>,
    /// Whether the cable is taut.
    pub taut: bool,
}

/// The signal "load state and cable direction" of a slung-load plant.
#[derive(Debug, Clone, Copy)]
pub struct LoadSignal;
impl Signal for LoadSignal {
    type Data = LoadMeasurement;
    const NAME: &'static str = "slung_load";
}

/// A reference for the load: its position with derivatives to the 6th order (the flatness map
/// of Sreenath, Lee & Kumar, CDC 2013, needs them all: the vehicle's torque depends on
/// `x_L⁽⁶⁾`) and the vehicle's yaw with its first two derivatives.
///
/// Controllers that need fewer orders read the leading ones. A [`FlatReference`] converts with
/// [`LoadReference::from_flat`] (orders 5 and 6 zero: exact for references whose snap is
/// constant, such as a hover or a polynomial of degree 4 or less).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadReference {
    /// `[x_L, ẋ_L, ẍ_L, x_L⁽³⁾, …, x_L⁽⁶⁾]` (m, m/s, …, m/s⁶; world).
    pub x: [Vector3<f64>; 7],
    /// `[ψ, ψ̇, ψ̈]` (rad, rad/s, rad/s²).
    pub yaw: [f64; 3],
}

impl LoadReference {
    /// Hold the load at `p` with the vehicle heading `yaw`.
    pub fn hover(p: Vector3<f64>, yaw: f64) -> Self {
        let mut x = [Vector3::zeros(); 7];
        x[0] = p;
        Self { x, yaw: [yaw, 0.0, 0.0] }
    }

    /// The load reference of a flat reference, the 5th and 6th derivatives zero.
    pub fn from_flat(r: &FlatReference) -> Self {
        Self {
            x: [r.p, r.v, r.a, r.j, r.s, Vector3::zeros(), Vector3::zeros()],
            yaw: [r.yaw, r.yaw_rate, r.yaw_acc],
        }
    }

    /// The leading orders as a [`FlatReference`] (position to snap, yaw to its acceleration).
    pub fn flat(&self) -> FlatReference {
        FlatReference {
            p: self.x[0],
            v: self.x[1],
            a: self.x[2],
            j: self.x[3],
            s: self.x[4],
            yaw: self.yaw[0],
            yaw_rate: self.yaw[1],
            yaw_acc: self.yaw[2],
        }
    }

    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        self.x.iter().all(|v| v.iter().all(|c| c.is_finite())) && self.yaw.iter().all(|y| y.is_finite())
    }
}

/// The vehicle-and-load parameters the flatness map needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadVehicle {
    /// Vehicle mass `m_Q` (kg).
    pub quad_mass: f64,
    /// Load mass `m_L` (kg).
    pub load_mass: f64,
    /// Cable length `l` (m).
    pub cable_length: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Vehicle's principal inertia (kg·m²).
    pub inertia: Vector3<f64>,
}

impl LoadVehicle {
    /// Check that the masses, length, gravity and inertia are positive and finite.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("quad_mass", self.quad_mass)?;
        check_positive("load_mass", self.load_mass)?;
        check_positive("cable_length", self.cable_length)?;
        check_positive("gravity", self.gravity)?;
        check_vec3("inertia", &self.inertia, true)
    }
}

/// The nominal state and inputs of the vehicle and load on a load reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadNominal {
    /// The vehicle's rigid-body state.
    pub vehicle: RigidBodyState,
    /// Vehicle's acceleration (m/s², world).
    pub vehicle_acc: Vector3<f64>,
    /// Body angular acceleration (rad/s²).
    pub dw_b: Vector3<f64>,
    /// `[q, q̇, q̈]`, the cable direction and its first two derivatives.
    pub q: [Vector3<f64>; 3],
    /// Cable angular velocity `ω = q × q̇` (rad/s).
    pub w: Vector3<f64>,
    /// Its derivative `ω̇ = q × q̈` (rad/s²).
    pub w_dot: Vector3<f64>,
    /// Cable tension `T` (N).
    pub tension: f64,
    /// `[f, ḟ, f̈]`: thrust and its rates (N, N/s, N/s²).
    pub thrust_jet: [f64; 3],
    /// Thrust `f` (N).
    pub thrust: f64,
    /// Body torque (N·m).
    pub torque_b: Vector3<f64>,
}

/// The differential flatness map of Sreenath, Lee & Kumar (CDC 2013, Sec. III; their frame has
/// `e₃` up too), with the load's position and the vehicle's yaw as flat outputs, in hitch's
/// convention (`q` from the vehicle to the load, `M = m_Q + m_L`):
///
/// ```text
/// m_L ẍ_L = −m_L g e₃ − T q        ⇒  q = −(ẍ_L + g e₃)/|ẍ_L + g e₃|,  T = m_L |ẍ_L + g e₃|
/// x_Q = x_L − l q                  (q to its 4th derivative needs x_L to the 6th)
/// F = f R e₃ = m_Q (ẍ_Q + g e₃) + m_L (ẍ_L + g e₃)
/// R: z_b = F/|F| with the ZYX heading ψ; Ω, Ω̇ from Ṙ, R̈;  τ = J Ω̇ + Ω × J Ω
/// ```
///
/// Every derivative is carried exactly by jets. Errors when the load would fall freely
/// (`|ẍ_L + g e₃| = 0`: `q` undefined; `ZeroThrust` with that value), when the thrust vanishes,
/// or when the heading is singular.
pub fn load_nominal(v: &LoadVehicle, r: &LoadReference) -> Result<LoadNominal, FlatnessError> {
    let ge3 = Vector3::new(0.0, 0.0, v.gravity);
    // ẍ_L + g e₃ to its 4th derivative.
    let u = Jet3::<5>::from_derivatives([r.x[2] + ge3, r.x[3], r.x[4], r.x[5], r.x[6]]);
    let n = u.dot(&u).sqrt();
    if n.value().is_nan() || n.value() <= 1e-9 {
        return Err(FlatnessError::ZeroThrust(n.value()));
    }
    let q = Jet::constant(-1.0).div(&n).mul::<Vector3<f64>, Vector3<f64>>(&u);
    let xl = Jet3::<5>::from_derivatives([r.x[0], r.x[1], r.x[2], r.x[3], r.x[4]]);
    let xq = xl - q.scale(v.cable_length);
    let qd = q.derivatives();
    let xqd = xq.derivatives();
    let f = Jet3::<3>::from_derivatives([
        (xqd[2] + ge3) * v.quad_mass + (r.x[2] + ge3) * v.load_mass,
        xqd[3] * v.quad_mass + r.x[3] * v.load_mass,
        xqd[4] * v.quad_mass + r.x[4] * v.load_mass,
    ]);
    let att = thrust_attitude_jet(&f, r.yaw, v.quad_mass + v.load_mass)?;
    let j = Matrix3::from_diagonal(&v.inertia);
    let torque_b = j * att.dw_b + att.w_b.cross(&(j * att.w_b));
    Ok(LoadNominal {
        vehicle: RigidBodyState {
            p_w: xqd[0],
            v_w: xqd[1],
            q_wb: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(att.rot)),
            w_b: att.w_b,
        },
        vehicle_acc: xqd[2],
        dw_b: att.dw_b,
        q: [qd[0], qd[1], qd[2]],
        w: qd[0].cross(&qd[1]),
        w_dot: qd[0].cross(&qd[2]),
        tension: v.load_mass * n.value(),
        thrust_jet: att.thrust,
        thrust: att.thrust[0],
        torque_b,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_round_trip_keeps_the_leading_orders() {
        let f = FlatReference {
            p: Vector3::new(1.0, 2.0, 3.0),
            v: Vector3::new(0.1, 0.2, 0.3),
            a: Vector3::new(-1.0, 0.0, 1.0),
            j: Vector3::new(0.5, 0.5, 0.5),
            s: Vector3::new(2.0, -2.0, 0.0),
            yaw: 0.3,
            yaw_rate: -0.1,
            yaw_acc: 0.05,
        };
        let l = LoadReference::from_flat(&f);
        assert_eq!(l.flat(), f);
        assert_eq!(l.x[5], Vector3::zeros());
        assert!(l.is_finite() && LoadReference::hover(f.p, 0.0).x[1] == Vector3::zeros());
    }
}
