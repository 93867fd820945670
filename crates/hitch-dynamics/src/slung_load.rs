//! A multirotor carrying a point-mass load on a massless cable attached at its centre of mass
//! (Santos, *Load transportation using rotary-wing UAVs*, IST Lisbon, Sec. 2.2, eqs. 5–22; "the
//! paper"), taut-only or as a slack/taut hybrid. The vocabulary is [`hitch_core::slung`].
//!
//! ## The taut model (the paper's eqs. 17–22, in hitch's ENU convention)
//!
//! The states are the load's position and velocity `x_L, v_L`, the cable direction `q ∈ S²`
//! (vehicle to load) with its angular velocity `ω ⊥ q`, and the vehicle's attitude and rate;
//! the vehicle sits at `x_Q = x_L − l q`. Newton's law on the two bodies, joined by the tension
//! `T` along the cable (paper eq. 8), with `F` the non-gravitational force on the vehicle
//! (thrust `f R e₃`, drag, external force):
//!
//! ```text
//! m_Q ẍ_Q = F − m_Q g e₃ + T q          m_L ẍ_L = −m_L g e₃ − T q
//! ```
//!
//! The relative acceleration `l q̈ = ẍ_L − ẍ_Q = −T q (1/m_L + 1/m_Q) − F/m_Q` (gravity cancels),
//! with `q̈ = ω̇ × q − |ω|² q`, gives along `q` the tension and across it the cable's rate:
//!
//! ```text
//! T   = m_L (m_Q l |ω|² − q·F) / (m_Q + m_L)
//! v̇_L = −g e₃ + (q·F − m_Q l |ω|²) q / (m_Q + m_L)       (paper eq. 18)
//! q̇   = ω × q                                            (paper eq. 19)
//! ω̇   = −q × F / (m_Q l)                                  (paper eq. 20; ⊥ q, so qᵀω stays 0)
//! ```
//!
//! and the vehicle's rotation is Euler's equation (paper eqs. 21–22; the cable, attached at the
//! centre of mass, exerts no moment). The test
//! `reduced_model_agrees_with_newton_on_both_bodies` integrates the two bodies in Cartesian
//! coordinates with the tension solved from the constraint `|x_L − x_Q| = l` and finds the same
//! motion.
//!
//! ## The hybrid
//!
//! With [`SlungLoadParams::hybrid`], a tension that would go negative slackens the cable: the
//! vehicle then flies free (its own position and velocity become states) and the load is
//! ballistic (`ẍ_L = −g e₃`). When the distance reaches `l` again the cable becomes taut
//! through an inelastic impulse `J` along it that stops the separating relative velocity and
//! conserves momentum (`J = μ v_rel`, `μ = m_Q m_L / (m_Q + m_L)`; as RotorTM models it); the
//! overshoot within the step is removed about the centre of mass. Both transitions are events
//! (`cable_slack` with `tension_N`, `cable_taut` with `impulse_Ns`). The taut-only model keeps
//! the cable rigid and reports a compressive tension as `cable_compression` once per episode.

use crate::multirotor::{Multirotor, MultirotorState};
use hitch_core::command::MAX_ROTORS;
use hitch_core::manifold::Manifold;
use hitch_core::slung::{LoadMeasurement, LoadSignal};
use hitch_core::{
    Actuation, DescribeVehicle, Environment, ParamError, Plant, PlantEvent, Provides, RigidBodyState, S2,
    VehicleDescription, Wrench, so3,
};
use nalgebra::{SVector, UnitQuaternion, Vector3};

/// Size of the slung-load tangent: load (6), cable (6), free vehicle (6), attitude and rate (6),
/// rotor speeds.
pub const SLUNG_TANGENT: usize = 24 + MAX_ROTORS;

/// Tangent of [`SlungState`]: `[ẋ_L, v̇_L, ω (q's rate), ω̇, ẋ_Q, v̇_Q, Ω, Ω̇, rotor-speed rates]`.
pub type SlungTangent = SVector<f64, SLUNG_TANGENT>;

const I_XL: usize = 0;
const I_VL: usize = 3;
const I_Q: usize = 6;
const I_W: usize = 9;
const I_XQ: usize = 12;
const I_VQ: usize = 15;
const I_TH: usize = 18;
const I_WB: usize = 21;
const I_ROT: usize = 24;

/// State of a vehicle with a slung load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlungState {
    /// Load position (m, world).
    pub x_l: Vector3<f64>,
    /// Load velocity (m/s, world).
    pub v_l: Vector3<f64>,
    /// Cable direction, vehicle to load (taut; while slack, the last taut direction).
    pub q: S2,
    /// Its angular velocity (rad/s, world, ⊥ `q`; zero while slack).
    pub w: Vector3<f64>,
    /// Vehicle position while slack (m; while taut it is `x_L − l q` and this field is stale).
    pub x_q: Vector3<f64>,
    /// Vehicle velocity while slack (m/s).
    pub v_q: Vector3<f64>,
    /// Vehicle attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
    /// Vehicle body rate (rad/s).
    pub w_b: Vector3<f64>,
    /// Rotor speeds (rad/s).
    pub rotor_speeds: [f64; MAX_ROTORS],
    /// Whether the cable is taut.
    pub taut: bool,
    /// A compressive tension has been reported (taut-only model).
    pub compression_reported: bool,
}

impl Manifold for SlungState {
    type Tangent = SlungTangent;
    #[inline]
    fn retract(&self, d: &SlungTangent) -> Self {
        let v3 = |i: usize| Vector3::new(d[i], d[i + 1], d[i + 2]);
        let mut rotor_speeds = self.rotor_speeds;
        for (i, w) in rotor_speeds.iter_mut().enumerate() {
            *w += d[I_ROT + i];
        }
        Self {
            x_l: self.x_l + v3(I_XL),
            v_l: self.v_l + v3(I_VL),
            q: self.q.retract(&v3(I_Q)),
            w: self.w + v3(I_W),
            x_q: self.x_q + v3(I_XQ),
            v_q: self.v_q + v3(I_VQ),
            q_wb: so3::compose(&self.q_wb, &v3(I_TH)),
            w_b: self.w_b + v3(I_WB),
            rotor_speeds,
            taut: self.taut,
            compression_reported: self.compression_reported,
        }
    }
    #[inline]
    fn dexp_inv(&self, delta: &SlungTangent, v: &SlungTangent) -> SlungTangent {
        let v3 = |x: &SlungTangent, i: usize| Vector3::new(x[i], x[i + 1], x[i + 2]);
        let mut out = *v;
        // S² (left action, world rotation vector) and SO(3) (right, body rotation vector).
        out.fixed_rows_mut::<3>(I_Q).copy_from(&self.q.dexp_inv(&v3(delta, I_Q), &v3(v, I_Q)));
        out.fixed_rows_mut::<3>(I_TH).copy_from(&so3::right_jacobian_inv_mul(&v3(delta, I_TH), &v3(v, I_TH)));
        out
    }
    fn is_finite(&self) -> bool {
        [self.x_l, self.v_l, self.w, self.x_q, self.v_q, self.w_b]
            .iter()
            .all(|v| v.iter().all(|c| c.is_finite()))
            && self.q.is_finite()
            && self.q_wb.coords.iter().all(|c| c.is_finite())
            && self.rotor_speeds.iter().all(|w| w.is_finite())
    }
}

/// The load and cable of a [`SlungLoad`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlungLoadParams {
    /// Load mass `m_L` (kg).
    pub load_mass: f64,
    /// Cable length `l` (m).
    pub cable_length: f64,
    /// Slack/taut hybrid (`true`) or the taut-only model.
    pub hybrid: bool,
}

impl SlungLoadParams {
    /// Check the fields; errors name the field, the value and the range.
    pub fn validate(&self) -> Result<(), ParamError> {
        hitch_core::error::check_positive("load_mass", self.load_mass)?;
        hitch_core::error::check_positive("cable_length", self.cable_length)?;
        Ok(())
    }
}

/// A multirotor with a slung load; see the module docs.
#[derive(Debug, Clone)]
pub struct SlungLoad {
    vehicle: Multirotor,
    params: SlungLoadParams,
}

/// What [`SlungLoad::cable_dynamics`] returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableDynamics {
    /// Cable tension (N; negative: the taut model pushes; zero while slack).
    pub tension: f64,
    /// Load acceleration (m/s²).
    pub a_l: Vector3<f64>,
    /// Vehicle acceleration (m/s²).
    pub a_q: Vector3<f64>,
    /// `ω̇` (rad/s², zero while slack).
    pub w_dot: Vector3<f64>,
    /// Torque on the vehicle (N·m, body).
    pub torque_b: Vector3<f64>,
    /// The vehicle's rigid-body state.
    pub body: RigidBodyState,
}

impl SlungLoad {
    /// Validate and build.
    pub fn new(vehicle: Multirotor, params: SlungLoadParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { vehicle, params })
    }

    /// The vehicle.
    pub fn vehicle_model(&self) -> &Multirotor {
        &self.vehicle
    }

    /// The load and cable.
    pub fn params(&self) -> &SlungLoadParams {
        &self.params
    }

    /// Hovering at `x_q` with the load hanging still below it, rotors at the speed that carries
    /// both (standard gravity).
    pub fn hanging_state(&self, x_q: Vector3<f64>) -> SlungState {
        let l = self.params.cable_length;
        let m = self.vehicle.params().mass + self.params.load_mass;
        let n = self.vehicle.layout().len();
        let w = (m * hitch_core::GRAVITY / (n as f64 * self.vehicle.params().k_thrust)).sqrt();
        let mut rotor_speeds = [0.0; MAX_ROTORS];
        rotor_speeds[..n].fill(w);
        SlungState {
            x_l: x_q - Vector3::z() * l,
            v_l: Vector3::zeros(),
            q: S2::down(),
            w: Vector3::zeros(),
            x_q,
            v_q: Vector3::zeros(),
            q_wb: UnitQuaternion::identity(),
            w_b: Vector3::zeros(),
            rotor_speeds,
            taut: true,
            compression_reported: false,
        }
    }

    /// The vehicle's position and velocity in `x`.
    #[inline]
    fn vehicle_pv(&self, x: &SlungState) -> (Vector3<f64>, Vector3<f64>) {
        if x.taut {
            let l = self.params.cable_length;
            let q = x.q.vec();
            (x.x_l - q * l, x.v_l - x.w.cross(&q) * l)
        } else {
            (x.x_q, x.v_q)
        }
    }

    /// Tension, accelerations and torque at `x`: the model of the module docs.
    pub fn cable_dynamics(&self, x: &SlungState, u: &Actuation, env: &Environment) -> CableDynamics {
        let (p, v) = self.vehicle_pv(x);
        let body = RigidBodyState { p_w: p, v_w: v, q_wb: x.q_wb, w_b: x.w_b };
        let mr = MultirotorState { body, rotor_speeds: x.rotor_speeds };
        let (f, torque_b) = self.vehicle.loads(&mr, u, env);
        let (mq, ml, l) = (self.vehicle.params().mass, self.params.load_mass, self.params.cable_length);
        let g = Vector3::new(0.0, 0.0, env.gravity);
        if !x.taut {
            return CableDynamics {
                tension: 0.0,
                a_l: -g,
                a_q: f / mq - g,
                w_dot: Vector3::zeros(),
                torque_b,
                body,
            };
        }
        let q = x.q.vec();
        let qf = q.dot(&f);
        let w2 = x.w.norm_squared();
        let tension = ml * (mq * l * w2 - qf) / (mq + ml);
        let a_l = -g - q * (tension / ml);
        let a_q = (f + q * tension) / mq - g;
        let w_dot = -q.cross(&f) / (mq * l);
        CableDynamics { tension, a_l, a_q, w_dot, torque_b, body }
    }

    /// The load's measurement (true values) in `x`.
    pub fn load(&self, x: &SlungState) -> LoadMeasurement {
        let (p, _) = self.vehicle_pv(x);
        let q = if x.taut { x.q.vec() } else { (x.x_l - p).try_normalize(1e-12).unwrap_or(x.q.vec()) };
        LoadMeasurement { x_l: x.x_l, v_l: x.v_l, q, w: x.w, taut: x.taut }
    }

    /// Make the cable taut again: the inelastic impulse along it (momentum conserved), the
    /// overshoot removed about the centre of mass. Returns the impulse (N·s).
    fn retaut(&self, x: &mut SlungState) -> f64 {
        let (mq, ml, l) = (self.vehicle.params().mass, self.params.load_mass, self.params.cable_length);
        let m = mq + ml;
        let r = x.x_l - x.x_q;
        let q = r.try_normalize(1e-12).unwrap_or(x.q.vec());
        let v_rel = (x.v_l - x.v_q).dot(&q);
        let j = if v_rel > 0.0 { v_rel * mq * ml / m } else { 0.0 };
        let v_l = x.v_l - q * (j / ml);
        let v_q = x.v_q + q * (j / mq);
        let c = (x.x_l * ml + x.x_q * mq) / m;
        x.x_l = c + q * (l * mq / m);
        x.x_q = c - q * (l * ml / m);
        x.q = S2::new(q).unwrap_or(x.q);
        x.w = q.cross(&(v_l - v_q)) / l;
        x.v_l = v_l;
        x.v_q = v_q;
        x.taut = true;
        j
    }
}

impl Plant for SlungLoad {
    type State = SlungState;

    fn derivative(&self, _t: f64, x: &SlungState, u: &Actuation, env: &Environment) -> SlungTangent {
        let cd = self.cable_dynamics(x, u, env);
        let mut d = SlungTangent::zeros();
        d.fixed_rows_mut::<3>(I_XL).copy_from(&x.v_l);
        d.fixed_rows_mut::<3>(I_VL).copy_from(&cd.a_l);
        if x.taut {
            d.fixed_rows_mut::<3>(I_Q).copy_from(&x.w);
            d.fixed_rows_mut::<3>(I_W).copy_from(&cd.w_dot);
        } else {
            d.fixed_rows_mut::<3>(I_XQ).copy_from(&x.v_q);
            d.fixed_rows_mut::<3>(I_VQ).copy_from(&cd.a_q);
        }
        d.fixed_rows_mut::<3>(I_TH).copy_from(&x.w_b);
        d.fixed_rows_mut::<3>(I_WB).copy_from(&self.vehicle.angular_acceleration(&x.w_b, &cd.torque_b));
        let mr = MultirotorState { body: cd.body, rotor_speeds: x.rotor_speeds };
        for (i, r) in self.vehicle.rotor_rates(&mr, u).iter().enumerate() {
            d[I_ROT + i] = *r;
        }
        d
    }

    fn vehicle(&self, x: &SlungState) -> RigidBodyState {
        let (p, v) = self.vehicle_pv(x);
        RigidBodyState { p_w: p, v_w: v, q_wb: x.q_wb, w_b: x.w_b }
    }

    /// The cable's tension along `q`, toward the load (zero while slack; negative when the
    /// taut-only model pushes); no torque (the cable holds the centre of mass).
    fn attachment_wrench(&self, _t: f64, x: &SlungState, u: &Actuation, env: &Environment) -> Option<Wrench> {
        let tension = self.cable_dynamics(x, u, env).tension;
        Some(Wrench { force: x.q.vec() * tension, torque: Vector3::zeros() })
    }

    fn specific_force_b(&self, _t: f64, x: &SlungState, u: &Actuation, env: &Environment) -> Vector3<f64> {
        let cd = self.cable_dynamics(x, u, env);
        x.q_wb.inverse_transform_vector(&(cd.a_q + Vector3::new(0.0, 0.0, env.gravity)))
    }

    fn handle_events(
        &self,
        t: f64,
        x: &mut SlungState,
        u: &Actuation,
        env: &Environment,
        events: &mut Vec<PlantEvent>,
    ) {
        let l = self.params.cable_length;
        if x.taut {
            let tension = self.cable_dynamics(x, u, env).tension;
            if tension < 0.0 && self.params.hybrid {
                let (p, v) = self.vehicle_pv(x);
                x.x_q = p;
                x.v_q = v;
                x.w = Vector3::zeros();
                x.taut = false;
                events.push(
                    PlantEvent::new(
                        "cable_slack",
                        format!("the cable went slack at t = {t:.3} s (tension would be {tension:.3} N)"),
                    )
                    .with("tension_N", tension),
                );
            } else if tension < 0.0 && !x.compression_reported {
                x.compression_reported = true;
                events.push(
                    PlantEvent::new(
                        "cable_compression",
                        format!(
                            "the taut-only cable pushes with {:.3} N: a real cable would go slack",
                            -tension
                        ),
                    )
                    .with("tension_N", tension),
                );
            } else if tension >= 0.0 {
                x.compression_reported = false;
            }
        } else if (x.x_l - x.x_q).norm() >= l {
            let j = self.retaut(x);
            events.push(
                PlantEvent::new(
                    "cable_taut",
                    format!("the cable became taut at t = {t:.3} s: impulse {j:.4} N s"),
                )
                .with("impulse_Ns", j),
            );
        }
    }

    fn check_state(&self, x: &SlungState) -> Result<(), ParamError> {
        if !x.is_finite() {
            return Err(ParamError::new("initial state", "not finite", "finite components"));
        }
        if !x.taut {
            let d = (x.x_l - x.x_q).norm();
            if d > self.params.cable_length * (1.0 + 1e-9) {
                return Err(ParamError::new(
                    "initial load distance",
                    d,
                    format!("at most the cable length, {} m", self.params.cable_length),
                ));
            }
        }
        if x.taut && x.q.vec().dot(&x.w).abs() > 1e-9 * (1.0 + x.w.norm()) {
            return Err(ParamError::new(
                "initial cable rate w",
                format!("{:?}", x.w),
                "orthogonal to q (q . w = 0)",
            ));
        }
        Ok(())
    }
}

impl DescribeVehicle for SlungLoad {
    fn description(&self) -> VehicleDescription {
        self.vehicle.description()
    }
}

impl Provides<LoadSignal> for SlungLoad {
    fn signal(&self, _t: f64, x: &SlungState) -> LoadMeasurement {
        self.load(x)
    }
}

// No batched field yet: in a campaign its runs fly one by one.
hitch_core::unbatched!(SlungLoad);

#[cfg(test)]
mod tests;
