//! The lowering layers, each a [`Controller`] of its own whose reference is the command of the
//! level above: position PD → acceleration, acceleration inversion → attitude + thrust,
//! geometric attitude control → body rates + thrust, body-rate control → thrust + torque.
//! Rotor allocation is in [`crate::allocation`].

use crate::geometric::Se3Controller;
use crate::model::VehicleModel;
use crate::stack::{ControllerExt, Then};
use hitch_core::so3::log;
use hitch_core::{
    AccelerationCmd, AttitudeThrustCmd, Controller, FlatReference, RatesThrustCmd, RigidBodyState,
    ThrustTorqueCmd,
};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// Position PD with acceleration feedforward: `a = a_d − k_p e_p − k_v e_v` (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionPd {
    /// Position gain per axis (1/s²).
    pub kp: Vector3<f64>,
    /// Velocity gain per axis (1/s).
    pub kv: Vector3<f64>,
}

impl Controller for PositionPd {
    type Reference = FlatReference;
    type Aux = ();
    type Output = AccelerationCmd;
    fn update(&mut self, _t: f64, x: &RigidBodyState, _: &(), r: &FlatReference) -> AccelerationCmd {
        let a_w = r.a - self.kp.component_mul(&(x.p_w - r.p)) - self.kv.component_mul(&(x.v_w - r.v));
        AccelerationCmd { a_w, yaw: r.yaw, yaw_rate: r.yaw_rate }
    }
}

/// Acceleration → attitude + thrust, by inverting `m a = R T e₃ − m g e₃` (Freyja §III-C, the
/// inversion of its eq. (1), in ENU): `F = m (a + g e₃)`, `z_d = F/|F|`, heading from the yaw,
/// thrust `F · R e₃` (the component the current attitude can produce).
///
/// Body-rate feedforward: the yaw rate about the world vertical, or (when `rate_feedforward`
/// is on, the default) the angular velocity of the desired attitude between consecutive
/// updates, `ω = Log(R_prevᵀ R_d)/Δt` with `R_prev` built from the previous thrust direction
/// and the heading one step back along the commanded yaw rate — what an autopilot's attitude
/// loop feeds forward from its moving attitude target (ArduCopter's `ATC_RATE_FF_ENAB`, on by
/// default). Without it the attitude loop lags the command by about `1/k` (0.125 s at
/// `k = 8`), which on a circle at 2.6 rad/s and 10 m/s² turns into a ~3 m/s² acceleration
/// error. The heading is that of [`Se3Controller::desired_rotation`]
/// ([`hitch_core::so3::heading`] reads it back), not the Euler yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelerationInversion {
    /// The controller's vehicle model (mass, gravity).
    pub model: VehicleModel,
    /// Largest tilt the inversion may command (rad); the horizontal part of `F` is scaled down
    /// to respect it, vertical thrust keeps priority.
    pub max_tilt: f64,
    /// Feed the turning rate of the commanded thrust direction forward.
    pub rate_feedforward: bool,
    last: Option<(f64, Vector3<f64>)>,
}

impl AccelerationInversion {
    /// The inversion with the controller's `model` and tilt limit `max_tilt` (rad), rate
    /// feedforward on.
    pub fn new(model: VehicleModel, max_tilt: f64) -> Self {
        Self { model, max_tilt, rate_feedforward: true, last: None }
    }
    /// The same with the thrust-direction rate feedforward on or off.
    pub fn with_rate_feedforward(mut self, on: bool) -> Self {
        self.rate_feedforward = on;
        self
    }
}

impl Controller for AccelerationInversion {
    type Reference = AccelerationCmd;
    type Aux = ();
    type Output = AttitudeThrustCmd;
    fn update(&mut self, t: f64, x: &RigidBodyState, _: &(), r: &AccelerationCmd) -> AttitudeThrustCmd {
        let m = &self.model;
        let mut f = (r.a_w + Vector3::new(0.0, 0.0, m.gravity)) * m.mass;
        f.z = f.z.max(1e-3 * m.mass * m.gravity);
        let horiz = (f.x * f.x + f.y * f.y).sqrt();
        let max_h = f.z * self.max_tilt.tan();
        if horiz > max_h && horiz > 0.0 {
            let s = max_h / horiz;
            f.x *= s;
            f.y *= s;
        }
        let rd = Se3Controller::desired_rotation(&f, r.yaw);
        let q_wb = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rd));
        let thrust = f.dot(&(x.q_wb * Vector3::z())).max(0.0);
        // Body-rate feedforward: the angular velocity of the desired attitude, from the previous
        // thrust direction and the heading one step back along the commanded yaw rate
        // (`R_prev = D(z_prev, ψ − ψ̇ Δt)`, `ω = Log(R_prevᵀ R_d)/Δt`). It includes the body-z
        // rate that holding the heading convention needs while the thrust direction turns (up
        // to 1.6 rad/s on a 45° cone at 2.6 rad/s): fed back only through the heading error,
        // it left the heading drifting by over 100° on Freyja's circles.
        let z_d = rd.column(2).into_owned();
        let mut w_ff_b = q_wb.inverse_transform_vector(&Vector3::new(0.0, 0.0, r.yaw_rate));
        if self.rate_feedforward {
            if let Some((t0, z0)) = self.last
                && t > t0
            {
                let h = t - t0;
                let r_prev = Se3Controller::desired_rotation(&z0, r.yaw - r.yaw_rate * h);
                let step = Rotation3::from_matrix_unchecked(r_prev.transpose() * rd);
                w_ff_b = step.scaled_axis() / h;
            }
            self.last = Some((t, z_d));
        }
        AttitudeThrustCmd { q_wb, thrust, w_ff_b }
    }

    fn reset(&mut self) {
        self.last = None;
    }
}

/// Geometric attitude control to body rates: `w_cmd = k ⊙ log(q⁻¹ q_d) + R_eᵀ w_ff`, with
/// `R_e = R⁻¹ R_d`; thrust passes through. Exponentially stable on SO(3) away from the antipode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeController {
    /// Attitude gain per body axis (1/s).
    pub k: Vector3<f64>,
    /// Body-rate limit per axis (rad/s).
    pub max_rate: Vector3<f64>,
}

impl Controller for AttitudeController {
    type Reference = AttitudeThrustCmd;
    type Aux = ();
    type Output = RatesThrustCmd;
    fn update(&mut self, _t: f64, x: &RigidBodyState, _: &(), r: &AttitudeThrustCmd) -> RatesThrustCmd {
        let q_e = x.q_wb.inverse() * r.q_wb;
        let w = self.k.component_mul(&log(&q_e)) + q_e * r.w_ff_b;
        let w_b = Vector3::from_fn(|i, _| w[i].clamp(-self.max_rate[i], self.max_rate[i]));
        RatesThrustCmd { w_b, thrust: r.thrust }
    }
}

/// Body-rate control to torque: `τ = J k ⊙ (w_cmd − w) + w × J w`; thrust passes through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateController {
    /// The controller's vehicle model (inertia).
    pub model: VehicleModel,
    /// Rate gain per body axis (1/s).
    pub k: Vector3<f64>,
}

impl Controller for RateController {
    type Reference = RatesThrustCmd;
    type Aux = ();
    type Output = ThrustTorqueCmd;
    fn update(&mut self, _t: f64, x: &RigidBodyState, _: &(), r: &RatesThrustCmd) -> ThrustTorqueCmd {
        let j = &self.model.inertia;
        let torque_b = j * self.k.component_mul(&(r.w_b - x.w_b)) + x.w_b.cross(&(j * x.w_b));
        ThrustTorqueCmd { thrust: r.thrust, torque_b }
    }
}

/// The gains of the lowering layers under a position or acceleration law: the acceleration
/// inversion's tilt limit, the attitude loop and the body-rate loop.
///
/// The defaults are the ones hitch's generic stacks fly (a scenario file's `[controller]`
/// `attitude_gain`, `max_rate`, `rate_gain` and `max_tilt_deg` default to them): hitch's own
/// tuning for 0.03–2 kg vehicles, a rate loop about three times faster than the attitude loop
/// (25 vs 8 s⁻¹ in roll and pitch, half of each in yaw), under a position loop of a few s⁻¹.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoweringGains {
    /// Attitude gain per body axis (1/s).
    pub attitude: Vector3<f64>,
    /// Body-rate limit per axis (rad/s).
    pub max_rate: Vector3<f64>,
    /// Body-rate gain per body axis (1/s).
    pub rate: Vector3<f64>,
    /// Largest commanded tilt (rad).
    pub max_tilt: f64,
}

impl Default for LoweringGains {
    fn default() -> Self {
        Self {
            attitude: Vector3::new(8.0, 8.0, 4.0),
            max_rate: Vector3::new(6.0, 6.0, 3.0),
            rate: Vector3::new(25.0, 25.0, 12.0),
            max_tilt: 35f64.to_radians(),
        }
    }
}

/// Acceleration inversion → attitude → body rate: an acceleration command down to collective
/// thrust and body torque. Put it under any law that commands an acceleration (Freyja's LQG,
/// a position PD) and, for a vehicle with rotors, an allocation after it.
pub type Lowering = Then<Then<AccelerationInversion, AttitudeController>, RateController>;

/// The [`Lowering`] layers on the controller's `model` with gains `g`.
pub fn lowering(model: VehicleModel, g: LoweringGains) -> Lowering {
    AccelerationInversion::new(model, g.max_tilt)
        .then(AttitudeController { k: g.attitude, max_rate: g.max_rate })
        .then(RateController { model, k: g.rate })
}

/// The position cascade: position PD (gains `kp` in 1/s², `kv` in 1/s) over the [`Lowering`]
/// layers, from a [`FlatReference`] to thrust and torque — the stack a scenario file names
/// `cascade`.
///
/// ```
/// use hitch_control::prelude::*;
/// use hitch_core::{Controller, FlatReference, RigidBodyState};
/// use nalgebra::Vector3;
///
/// let model = VehicleModel::new(1.0, Vector3::new(0.01, 0.01, 0.02)).unwrap();
/// let gains = Se3Gains::medium_quad();
/// let mut c = cascade(model, gains.kp, gains.kv, LoweringGains::default());
/// // At rest on the reference, it holds the weight: thrust m g, no torque.
/// let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
/// let cmd = c.update(0.0, &x, &(), &FlatReference::hover(x.p_w, 0.0));
/// assert!((cmd.thrust - model.mass * model.gravity).abs() < 1e-12);
/// assert!(cmd.torque_b.norm() < 1e-12);
/// ```
pub fn cascade(
    model: VehicleModel,
    kp: Vector3<f64>,
    kv: Vector3<f64>,
    g: LoweringGains,
) -> Then<PositionPd, Lowering> {
    PositionPd { kp, kv }.then(lowering(model, g))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rate_feedforward_is_the_desired_attitudes_angular_velocity_on_a_cone() {
        // A circle's acceleration: the thrust direction turns about the vertical at Ω, tilted
        // 45°, heading held at 0.3 rad and turning at 0.2 rad/s. The feedforward must be the
        // body angular velocity of D(z(t), ψ(t)), here by a fine central difference.
        let m = model();
        let (omega, a, dt) = (2.6, m.gravity, 0.01);
        let acc = |t: f64| Vector3::new((omega * t).cos(), (omega * t).sin(), 0.0) * a;
        let (psi0, psi_dot) = (0.3, 0.2);
        let cmd = |t: f64| AccelerationCmd { a_w: acc(t), yaw: psi0 + psi_dot * t, yaw_rate: psi_dot };
        let x = RigidBodyState::at_rest(Vector3::zeros());
        let d = |t: f64| {
            let c = cmd(t);
            Se3Controller::desired_rotation(&(c.a_w + Vector3::new(0.0, 0.0, m.gravity)), c.yaw)
        };
        let (mut worst_new, mut worst_minimal) = (0.0f64, 0.0f64);
        for k in 0..8 {
            let t1 = 1.0 + k as f64 * std::f64::consts::TAU / omega / 8.0;
            let mut inv = AccelerationInversion::new(m, 1.2);
            inv.update(t1 - dt, &x, &(), &cmd(t1 - dt));
            let out = inv.update(t1, &x, &(), &cmd(t1));
            // The feedforward is the mean rate over the last interval: its midpoint's, to O(Δt²).
            let (tm, h) = (t1 - dt / 2.0, 1e-6);
            let exact =
                Rotation3::from_matrix_unchecked(d(tm - h).transpose() * d(tm + h)).scaled_axis() / (2.0 * h);
            worst_new = worst_new.max((out.w_ff_b - exact).norm());
            // The thrust direction's minimal turning rate plus the yaw rate about the vertical,
            // as a first version fed forward: it misses the body-z rate the heading needs.
            let (z0, z1) = (d(t1 - dt).column(2).into_owned(), d(t1).column(2).into_owned());
            let minimal = d(t1).transpose() * (Vector3::new(0.0, 0.0, psi_dot) + z0.cross(&z1) / dt);
            worst_minimal = worst_minimal.max((minimal - exact).norm());
        }
        // Measured: 2.3e-4 rad/s (the O(Δt²) of the midpoint), and 1.6 rad/s for the minimal.
        assert!(worst_new < 1e-3, "feedforward vs exact: {worst_new}");
        assert!(worst_minimal > 0.3, "the minimal rotation would err by {worst_minimal}");
    }

    fn model() -> VehicleModel {
        VehicleModel::new(1.2, Vector3::new(0.01, 0.01, 0.02)).unwrap()
    }

    #[test]
    fn inversion_reproduces_the_commanded_acceleration() {
        let mut inv = AccelerationInversion::new(model(), 1.0);
        let a = Vector3::new(1.0, -0.5, 0.3);
        let cmd = AccelerationCmd { a_w: a, yaw: 0.4, yaw_rate: 0.0 };
        // With the vehicle already at the commanded attitude, R T e₃ / m − g e₃ = a.
        let first = inv.update(0.0, &RigidBodyState::default(), &(), &cmd);
        let x = RigidBodyState { q_wb: first.q_wb, ..Default::default() };
        let out = inv.update(0.0, &x, &(), &cmd);
        let acc =
            out.q_wb * Vector3::new(0.0, 0.0, out.thrust) / 1.2 - Vector3::new(0.0, 0.0, hitch_core::GRAVITY);
        assert_relative_eq!(acc, a, epsilon = 1e-12);
        // Heading: the body y axis is perpendicular to b1c = [cos ψ, sin ψ, 0] (Lee's construction).
        let yb = x.q_wb * Vector3::y();
        assert_relative_eq!(yb.dot(&Vector3::new(0.4f64.cos(), 0.4f64.sin(), 0.0)), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn inversion_respects_max_tilt() {
        let mut inv = AccelerationInversion::new(model(), 0.3);
        let cmd = AccelerationCmd { a_w: Vector3::new(50.0, 0.0, 0.0), yaw: 0.0, yaw_rate: 0.0 };
        let out = inv.update(0.0, &RigidBodyState::default(), &(), &cmd);
        assert_relative_eq!(hitch_core::so3::tilt(&out.q_wb), 0.3, epsilon = 1e-12);
    }

    #[test]
    fn attitude_and_rate_layers_drive_errors_to_zero_direction() {
        let mut att = AttitudeController { k: Vector3::repeat(8.0), max_rate: Vector3::repeat(10.0) };
        let q_d = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0);
        let r = AttitudeThrustCmd { q_wb: q_d, thrust: 5.0, w_ff_b: Vector3::zeros() };
        let out = att.update(0.0, &RigidBodyState::default(), &(), &r);
        assert_relative_eq!(out.w_b, Vector3::new(0.8, 0.0, 0.0), epsilon = 1e-12);
        assert_relative_eq!(out.thrust, 5.0);
        let mut rate = RateController { model: model(), k: Vector3::repeat(20.0) };
        let tt = rate.update(0.0, &RigidBodyState::default(), &(), &out);
        assert_relative_eq!(tt.torque_b, Vector3::new(0.01 * 20.0 * 0.8, 0.0, 0.0), epsilon = 1e-12);
    }
}
