//! The quadrotor position controller by backstepping of Santos (*Load transportation using
//! rotary-wing UAVs*, IST Lisbon, Sec. 3.1, eqs. 23–31; "the paper"), actuating on body rates as
//! in the paper's experiments: its output is a [`RatesThrustCmd`] for a rate loop
//! ([`crate::layers::RateController`]) to lower. It knows nothing of a load: on a slung-load
//! plant the load is a disturbance (the paper's comparison).
//!
//! In hitch's ENU convention (thrust `f r` with `r = R e₃` along `+z_b`):
//!
//! ```text
//! u   = ẍ_d − K_p x̃ − K_v ṽ,   x̃ = x − x_d, ṽ = v − v_d                     (eq. 26)
//! U   = u + g e₃,   f = m |U|,   r_d = U / |U|                               (eqs. 27–28)
//! ṙ_d = Π_{r_d} U̇ / |U|,   U̇ = x⃛_d − K_p ṽ − K_v ã,   ã = f r/m − g e₃ − ẍ_d   (eq. 31)
//! Ω   = Rᵀ (K_Ω r × r_d + r_d × ṙ_d) + (k_ψ (ψ_d − ψ) + ψ̇_d) e₃                (eq. 30, + yaw)
//! ```
//!
//! With `V = 1 − rᵀ r_d` and the world angular velocity `R Ω`, `ṙ = RΩ × r` gives
//! `V̇ = −K_Ω |r × r_d|²` (the identity `(r_d × ṙ_d)·(r × r_d) = −ṙ_d·r`, as `r_d ⊥ ṙ_d`): the
//! attitude's thrust axis converges to `r_d`, and with it the position error to the double
//! integrator's `s² + K_v s + K_p`. The paper's `Ω` leaves the rotation about `r` free; a yaw
//! term along the body `z` (which does not move `r`) holds the heading (ZYX yaw). Default gains:
//! the paper's `K_p = 8, K_v = 4, K_Ω = 7`; `k_ψ = 2` (ours).

use crate::model::VehicleModel;
use hitch_core::{Controller, FlatReference, ParamError, RatesThrustCmd, RigidBodyState};
use nalgebra::{Matrix3, Vector3};

/// Gains of [`QuadBackstepping`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BacksteppingGains {
    /// Position gain `K_p` (1/s²).
    pub kp: f64,
    /// Velocity gain `K_v` (1/s).
    pub kv: f64,
    /// Attitude gain `K_Ω` (1/s).
    pub k_omega: f64,
    /// Yaw gain `k_ψ` (1/s).
    pub k_yaw: f64,
}

impl BacksteppingGains {
    /// The paper's gains (Sec. 6): `K_p = 8, K_v = 4, K_Ω = 7`; `k_ψ = 2`.
    pub fn paper() -> Self {
        Self { kp: 8.0, kv: 4.0, k_omega: 7.0, k_yaw: 2.0 }
    }

    /// Check that every gain is finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, v) in [("kp", self.kp), ("kv", self.kv), ("k_omega", self.k_omega), ("k_yaw", self.k_yaw)]
        {
            hitch_core::error::check_positive(name, v)?;
        }
        Ok(())
    }
}

/// The backstepping position controller; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadBackstepping {
    /// The controller's model (mass, gravity).
    pub model: VehicleModel,
    /// Gains.
    pub gains: BacksteppingGains,
}

impl QuadBackstepping {
    /// A controller on `model` with `gains` (validated).
    pub fn new(model: VehicleModel, gains: BacksteppingGains) -> Result<Self, ParamError> {
        gains.validate()?;
        Ok(Self { model, gains })
    }
}

impl Controller for QuadBackstepping {
    type Reference = FlatReference;
    type Aux = ();
    type Output = RatesThrustCmd;

    fn update(&mut self, _t: f64, x: &RigidBodyState, _: &(), d: &FlatReference) -> RatesThrustCmd {
        let (m, g) = (self.model.mass, self.model.gravity);
        let k = &self.gains;
        let rot = x.q_wb.to_rotation_matrix().into_inner();
        let r = rot.column(2).into_owned();
        let (ex, ev) = (x.p_w - d.p, x.v_w - d.v);
        let u = d.a - ex * k.kp - ev * k.kv;
        let big_u = u + Vector3::new(0.0, 0.0, g);
        let n = big_u.norm().max(1e-6 * g);
        let f = m * n;
        let r_d = big_u / n;
        // The thrust this command gives now (the current axis), for the acceleration error.
        let a = r * (f / m) - Vector3::new(0.0, 0.0, g);
        let u_dot = d.j - ev * k.kp - (a - d.a) * k.kv;
        let r_d_dot = (Matrix3::identity() - r_d * r_d.transpose()) * u_dot / n;
        let w_world = r.cross(&r_d) * k.k_omega + r_d.cross(&r_d_dot);
        let mut w_b = rot.transpose() * w_world;
        w_b.z += crate::model::yaw_rate_command(&rot, d.yaw, d.yaw_rate, k.k_yaw);
        RatesThrustCmd { w_b, thrust: f }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn on_the_reference_it_commands_the_flatness_nominal() {
        // A moving reference and the vehicle on it (attitude from the flatness map): the thrust is
        // m |a + g e₃| and the rates turn the thrust axis as the reference's does (the body-x
        // and -y rates of the flatness map).
        let model = VehicleModel::new(1.3, Vector3::new(0.02, 0.02, 0.04)).unwrap();
        let mut c = QuadBackstepping::new(model, BacksteppingGains::paper()).unwrap();
        let d = FlatReference {
            p: Vector3::new(1.0, 2.0, 3.0),
            v: Vector3::new(0.5, -0.2, 0.1),
            a: Vector3::new(1.0, 0.5, -0.3),
            j: Vector3::new(0.4, -0.8, 0.2),
            s: Vector3::zeros(),
            yaw: 0.0,
            yaw_rate: 0.0,
            yaw_acc: 0.0,
        };
        let fa = hitch_core::flatness::flat_attitude(&d, model.gravity).unwrap();
        let x = RigidBodyState { p_w: d.p, v_w: d.v, q_wb: fa.q_wb, w_b: fa.w_b };
        let out = c.update(0.0, &x, &(), &d);
        assert!((out.thrust - model.mass * fa.thrust_acc).abs() < 1e-12);
        // The thrust axis' rate: ṙ = (R Ω) × r must equal the reference's ż.
        let r = fa.q_wb * Vector3::z();
        let rd_dot_ref = (fa.q_wb * fa.w_b).cross(&r);
        let rd_dot = (fa.q_wb * out.w_b).cross(&r);
        assert!((rd_dot - rd_dot_ref).norm() < 1e-12, "{rd_dot:?} vs {rd_dot_ref:?}");
    }

    #[test]
    fn the_thrust_axis_error_decays_as_the_lyapunov_function_says() {
        // The translational dynamics of eq. 23 with ideal thrust and rates (Ṙ = R [Ω]×): along
        // the closed loop, V = 1 − rᵀ r_d (r_d from the state through eqs. 26–28) obeys
        // V̇ = −K_Ω |r × r_d|², and the position then converges. From a tilted start off the
        // hover point, 2 s at 0.1 ms (midpoint steps).
        let model = VehicleModel::new(1.0, Vector3::repeat(0.02)).unwrap();
        let gains = BacksteppingGains::paper();
        let mut c = QuadBackstepping::new(model, gains).unwrap();
        let d = FlatReference::hover(Vector3::zeros(), 0.0);
        let g = Vector3::new(0.0, 0.0, model.gravity);
        let r_d_of = |p: &Vector3<f64>, v: &Vector3<f64>| (-p * gains.kp - v * gains.kv + g).normalize();
        let (mut p, mut v) = (Vector3::new(0.3, -0.2, 0.1), Vector3::new(0.0, 0.2, 0.0));
        let mut q = UnitQuaternion::from_euler_angles(0.6, -0.4, 0.2);
        let h = 1e-4;
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            let f =
                |p: &Vector3<f64>, v: &Vector3<f64>, q: &UnitQuaternion<f64>, c: &mut QuadBackstepping| {
                    let x = RigidBodyState { p_w: *p, v_w: *v, q_wb: *q, w_b: Vector3::zeros() };
                    let out = c.update(0.0, &x, &(), &d);
                    (q * Vector3::z() * (out.thrust / model.mass) - g, out.w_b)
                };
            let vv = 1.0 - (q * Vector3::z()).dot(&r_d_of(&p, &v));
            let r = q * Vector3::z();
            let pred = -gains.k_omega * r.cross(&r_d_of(&p, &v)).norm_squared();
            // Midpoint.
            let (a1, w1) = f(&p, &v, &q, &mut c);
            let (pm, vm) = (p + v * (0.5 * h), v + a1 * (0.5 * h));
            let qm = hitch_core::so3::integrate_body_rate(&q, &w1, 0.5 * h);
            let (a2, w2) = f(&pm, &vm, &qm, &mut c);
            p += vm * h;
            v += a2 * h;
            q = hitch_core::so3::integrate_body_rate(&q, &w2, h);
            let v_next = 1.0 - (q * Vector3::z()).dot(&r_d_of(&p, &v));
            worst = worst.max(((v_next - vv) / h - pred).abs() / (1e-3 + pred.abs()));
        }
        assert!(worst < 0.01, "V' off its prediction by {worst:e} (relative)");
        assert!(p.norm() < 0.05 && 1.0 - (q * Vector3::z()).dot(&r_d_of(&p, &v)) < 1e-6, "{p:?}");
        assert_eq!(
            BacksteppingGains { kv: 0.0, ..BacksteppingGains::paper() }.validate().unwrap_err().field,
            "kv"
        );
    }
}
