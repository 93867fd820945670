//! The state of a [`Cooperative`](super::Cooperative) system and its tangent: the payload on
//! SO(3), each taut cable on S², each slack vehicle free; moved only by `retract`.

use super::Cooperative;
use hitch_core::ParamError;
use hitch_core::command::MAX_ROTORS;
use hitch_core::manifold::{Manifold, TangentVector};
use hitch_core::{S2, so3};
use nalgebra::{SVector, UnitQuaternion, Vector3};

/// One vehicle of a [`CooperativeState`] and its cable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableVehicle {
    /// Cable direction, vehicle to attachment point (taut; while slack, the last taut one).
    pub xi: S2,
    /// Its angular velocity (rad/s, world, ⊥ `xi`; zero while slack).
    pub w: Vector3<f64>,
    /// Vehicle position while slack (m, world; stale while taut).
    pub x: Vector3<f64>,
    /// Vehicle velocity while slack (m/s, world; stale while taut).
    pub v: Vector3<f64>,
    /// Vehicle attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
    /// Vehicle body rate (rad/s).
    pub w_b: Vector3<f64>,
    /// Rotor speeds (rad/s).
    pub rotor_speeds: [f64; MAX_ROTORS],
    /// Whether the cable is taut.
    pub taut: bool,
}

/// State of a [`Cooperative`](super::Cooperative) system.
#[derive(Debug, Clone, PartialEq)]
pub struct CooperativeState {
    /// Payload position (m, world).
    pub x_l: Vector3<f64>,
    /// Payload velocity (m/s, world).
    pub v_l: Vector3<f64>,
    /// Payload attitude, payload to world.
    pub q_l: UnitQuaternion<f64>,
    /// Payload body rate (rad/s, payload frame).
    pub w_l: Vector3<f64>,
    /// The vehicles, one per cable.
    pub vehicles: Vec<CableVehicle>,
    /// Whether the payload rests on the ground (held there, at rest, until the cables lift it:
    /// [`Cooperative::with_ground`](super::Cooperative::with_ground)).
    pub grounded: bool,
}

/// Size of one vehicle's tangent: cable (6), free vehicle (6), attitude and rate (6), rotors.
pub const VEHICLE_TANGENT: usize = 18 + MAX_ROTORS;

pub(super) const I_XI: usize = 0;
pub(super) const I_W: usize = 3;
pub(super) const I_X: usize = 6;
pub(super) const I_V: usize = 9;
pub(super) const I_TH: usize = 12;
pub(super) const I_WB: usize = 15;
pub(super) const I_ROT: usize = 18;

/// Tangent of [`CooperativeState`]: the payload's `[ẋ_L, v̇_L, Ω, Ω̇]` and per vehicle
/// `[ω (ξ's rate), ω̇, ẋ, v̇, ω_b, ω̇_b, rotor-speed rates]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CooperativeTangent {
    /// The payload's part.
    pub payload: SVector<f64, 12>,
    /// Each vehicle's part.
    pub vehicles: Vec<SVector<f64, VEHICLE_TANGENT>>,
}

impl CooperativeTangent {
    /// Zero for `n` vehicles.
    pub fn zeros(n: usize) -> Self {
        Self { payload: SVector::zeros(), vehicles: vec![SVector::zeros(); n] }
    }
}

impl TangentVector for CooperativeTangent {
    #[inline]
    fn axpy(&mut self, a: f64, other: &Self) {
        self.payload += other.payload * a;
        for (s, o) in self.vehicles.iter_mut().zip(&other.vehicles) {
            *s += o * a;
        }
    }
    #[inline]
    fn scaled(&self, a: f64) -> Self {
        Self { payload: self.payload * a, vehicles: self.vehicles.iter().map(|v| v * a).collect() }
    }
    fn is_finite(&self) -> bool {
        self.payload.iter().all(|v| v.is_finite())
            && self.vehicles.iter().all(|v| v.iter().all(|c| c.is_finite()))
    }
}

fn v3<const N: usize>(d: &SVector<f64, N>, i: usize) -> Vector3<f64> {
    Vector3::new(d[i], d[i + 1], d[i + 2])
}

impl Manifold for CooperativeState {
    type Tangent = CooperativeTangent;

    fn retract(&self, d: &CooperativeTangent) -> Self {
        let p = &d.payload;
        let vehicles = self
            .vehicles
            .iter()
            .zip(&d.vehicles)
            .map(|(s, d)| {
                let mut rotor_speeds = s.rotor_speeds;
                for (i, w) in rotor_speeds.iter_mut().enumerate() {
                    *w += d[I_ROT + i];
                }
                CableVehicle {
                    xi: s.xi.retract(&v3(d, I_XI)),
                    w: s.w + v3(d, I_W),
                    x: s.x + v3(d, I_X),
                    v: s.v + v3(d, I_V),
                    q_wb: so3::compose(&s.q_wb, &v3(d, I_TH)),
                    w_b: s.w_b + v3(d, I_WB),
                    rotor_speeds,
                    taut: s.taut,
                }
            })
            .collect();
        Self {
            x_l: self.x_l + v3(p, 0),
            v_l: self.v_l + v3(p, 3),
            q_l: so3::compose(&self.q_l, &v3(p, 6)),
            w_l: self.w_l + v3(p, 9),
            vehicles,
            grounded: self.grounded,
        }
    }

    fn dexp_inv(&self, delta: &CooperativeTangent, v: &CooperativeTangent) -> CooperativeTangent {
        let mut out = v.clone();
        out.payload
            .fixed_rows_mut::<3>(6)
            .copy_from(&so3::right_jacobian_inv_mul(&v3(&delta.payload, 6), &v3(&v.payload, 6)));
        for ((o, s), (dl, vv)) in
            out.vehicles.iter_mut().zip(&self.vehicles).zip(delta.vehicles.iter().zip(&v.vehicles))
        {
            o.fixed_rows_mut::<3>(I_XI).copy_from(&s.xi.dexp_inv(&v3(dl, I_XI), &v3(vv, I_XI)));
            o.fixed_rows_mut::<3>(I_TH).copy_from(&so3::right_jacobian_inv_mul(&v3(dl, I_TH), &v3(vv, I_TH)));
        }
        out
    }

    fn is_finite(&self) -> bool {
        [self.x_l, self.v_l, self.w_l].iter().all(|v| v.iter().all(|c| c.is_finite()))
            && self.q_l.coords.iter().all(|c| c.is_finite())
            && self.vehicles.iter().all(|s| {
                [s.w, s.x, s.v, s.w_b].iter().all(|v| v.iter().all(|c| c.is_finite()))
                    && s.xi.is_finite()
                    && s.q_wb.coords.iter().all(|c| c.is_finite())
                    && s.rotor_speeds.iter().all(|c| c.is_finite())
            })
    }
}

/// A state's checks and the system's invariants.
impl Cooperative {
    /// Check a state before a run: finite, slack vehicles within their cables' reach, taut
    /// cables' rates orthogonal to their directions, one vehicle per cable.
    pub fn check_state(&self, x: &CooperativeState) -> Result<(), ParamError> {
        if x.vehicles.len() != self.vehicles.len() {
            return Err(ParamError::new(
                "initial state vehicles",
                x.vehicles.len(),
                format!("one per cable: {}", self.vehicles.len()),
            ));
        }
        if !x.is_finite() {
            return Err(ParamError::new("initial state", "not finite", "finite components"));
        }
        match self.ground {
            Some(h) if x.x_l.z < h - 1e-9 => {
                return Err(ParamError::new(
                    "initial payload height",
                    x.x_l.z,
                    format!("at least the ground's, {h} m"),
                ));
            }
            Some(h) if x.grounded && ((x.x_l.z - h).abs() > 1e-9 || x.v_l != Vector3::zeros()) => {
                return Err(ParamError::new(
                    "initial payload",
                    format!("grounded at {} m moving {:?}", x.x_l.z, x.v_l.as_slice()),
                    format!("at rest on the ground ({h} m) when grounded"),
                ));
            }
            None if x.grounded => {
                return Err(ParamError::new(
                    "initial payload",
                    "grounded",
                    "airborne: the plant has no ground",
                ));
            }
            _ => {}
        }
        for (i, s) in x.vehicles.iter().enumerate() {
            let l = self.params.cables[i].length;
            if s.taut && s.xi.vec().dot(&s.w).abs() > 1e-9 * (1.0 + s.w.norm()) {
                return Err(ParamError::new(
                    format!("initial vehicles[{i}].w"),
                    format!("{:?}", s.w.as_slice()),
                    "orthogonal to the cable (xi . w = 0)",
                ));
            }
            if !s.taut {
                let d = (self.attachment(x, i).0 - s.x).norm();
                if d > l * (1.0 + 1e-9) {
                    return Err(ParamError::new(
                        format!("initial vehicles[{i}] distance to its attachment"),
                        d,
                        format!("at most the cable length, {l} m"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Total linear momentum (kg·m/s, world).
    pub fn linear_momentum(&self, x: &CooperativeState) -> Vector3<f64> {
        let mut p = x.v_l * self.params.payload.mass;
        for i in 0..self.vehicles.len() {
            p += self.vehicle_pv(x, i).1 * self.vehicles[i].params().mass;
        }
        p
    }

    /// Total angular momentum of the translational motion and the payload's spin about the
    /// world origin (kg·m²/s, world; the vehicles' own spins, which no cable touches, left out).
    pub fn angular_momentum(&self, x: &CooperativeState) -> Vector3<f64> {
        let ml = self.params.payload.mass;
        let mut h = x.x_l.cross(&(x.v_l * ml)) + x.q_l * (self.params.payload.inertia * x.w_l);
        for i in 0..self.vehicles.len() {
            let (p, v) = self.vehicle_pv(x, i);
            h += p.cross(&(v * self.vehicles[i].params().mass));
        }
        h
    }

    /// Kinetic energy of the translational motion and the payload's spin (J; the vehicles' own
    /// spins left out).
    pub fn kinetic_energy(&self, x: &CooperativeState) -> f64 {
        let ml = self.params.payload.mass;
        let mut e = 0.5 * ml * x.v_l.norm_squared() + 0.5 * x.w_l.dot(&(self.params.payload.inertia * x.w_l));
        for i in 0..self.vehicles.len() {
            e += 0.5 * self.vehicles[i].params().mass * self.vehicle_pv(x, i).1.norm_squared();
        }
        e
    }
}
