//! Geometric tracking control on SE(3) (Lee, Leok & McClamroch, *Geometric tracking control of
//! a quadrotor UAV on SE(3)*, CDC 2010), transcribed to ENU/FLU with thrust along `+z_b`.
//!
//! With `e_p = p − p_d`, `e_v = v − v_d` (Lee eq. (17)–(18)):
//! ```text
//! F_d = m (−k_p e_p − k_v e_v + a_d + g e₃ + R D Rᵀ v_d)   desired force; Lee (15) with z up,
//!                                                    plus rotor-drag compensation (Faessler 2018)
//! f   = F_d · R e₃                                   collective thrust; Lee (15)
//! b₃d = F_d/|F_d|, b₂d ∝ b₃d × b₁c, b₁d = b₂d × b₃d  desired attitude R_d; Lee (16), b₁c = [cos ψ, sin ψ, 0]
//! e_R = ½ (R_dᵀR − RᵀR_d)^∨,  e_w = w − RᵀR_d w_d      Lee (10)–(11)
//! τ   = −J(k_R e_R + k_w e_w) + w × J w − J(ŵ RᵀR_d w_d − RᵀR_d ẇ_d)   Lee (16)
//! ```
//! Gains are normalised by mass and inertia (units 1/s² and 1/s), as in RotorPy, so one gain set
//! serves vehicles of different size. The feedforward `w_d, ẇ_d` comes from the reference's
//! jerk, snap and yaw derivatives through [`hitch_core::flatness::flat_attitude`].

use crate::model::VehicleModel;
use hitch_core::flatness::flat_attitude;
use hitch_core::so3::vee;
use hitch_core::{Controller, FlatReference, RigidBodyState, ThrustTorqueCmd};
use nalgebra::{Matrix3, Vector3};

/// Gains of [`Se3Controller`], normalised by mass (position) and inertia (attitude).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se3Gains {
    /// Position gain per axis (1/s²).
    pub kp: Vector3<f64>,
    /// Velocity gain per axis (1/s).
    pub kv: Vector3<f64>,
    /// Attitude gain per body axis (1/s²).
    pub kr: Vector3<f64>,
    /// Angular-rate gain per body axis (1/s).
    pub kw: Vector3<f64>,
}

impl Se3Gains {
    /// Names of the presets [`Se3Gains::preset`] knows.
    pub const PRESETS: &'static [&'static str] = &["crazyflie_100hz", "rotorpy_crazyflie", "medium_quad"];

    /// A preset by name (one of [`Se3Gains::PRESETS`]).
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "crazyflie_100hz" => Some(Self::crazyflie_100hz()),
            "rotorpy_crazyflie" => Some(Self::rotorpy_crazyflie()),
            "medium_quad" => Some(Self::medium_quad()),
            _ => None,
        }
    }

    /// RotorPy 3.0.0's SE(3) gains for the Crazyflie: `k_p = [6.5, 6.5, 15]`, `k_v = [4, 4, 9]`
    /// (`SE3Control.__init__` in `rotorpy/controllers/quadrotor_control.py`), `k_R = 310`,
    /// `k_w = 57` (`kp_att`, `kd_att` in `rotorpy/vehicles/crazyflie_params.py`).
    ///
    /// With the Crazyflie's 72 ms motor time constant and the controller sampled at 100 Hz
    /// (zero-order hold), the linearised single-axis attitude loop `θ̈ = u`, `τ_m u̇ = u_cmd − u`,
    /// `u_cmd = −k_R θ − k_w θ̇` has a closed-loop spectral radius of 0.9796: stable. (A stiffer,
    /// less damped pair such as `k_R = 544`, `k_w = 46.64` gives 1.0069 at 10 ms: unstable at
    /// 100 Hz, stable at 200 Hz with 0.9995.) Flown as RotorPy flies them (no drag compensation,
    /// no body-rate feedforward, g = 9.81), hitch and RotorPy agree on RotorPy's circle within
    /// 1 % (validation case `core.circle_crazyflie_rotorpy`).
    pub fn rotorpy_crazyflie() -> Self {
        Self {
            kp: Vector3::new(6.5, 6.5, 15.0),
            kv: Vector3::new(4.0, 4.0, 9.0),
            kr: Vector3::repeat(310.0),
            kw: Vector3::repeat(57.0),
        }
    }

    /// Softer Crazyflie attitude gains for a 100 Hz controller: RotorPy's position gains, `k_R =
    /// 150`, `k_w = 22` (spectral radius 0.9786 at 10 ms on the sampled loop described at
    /// [`Se3Gains::rotorpy_crazyflie`], ω_n ≈ 12 rad/s).
    pub fn crazyflie_100hz() -> Self {
        Self { kr: Vector3::repeat(150.0), kw: Vector3::repeat(22.0), ..Self::rotorpy_crazyflie() }
    }

    /// Moderate gains for 0.5–2 kg vehicles with 0.03–0.05 s motors: position loop ω_n ≈ 2.4
    /// rad/s (ζ ≈ 0.9), attitude loop ω_n ≈ 12 rad/s (ζ ≈ 0.9).
    pub fn medium_quad() -> Self {
        Self {
            kp: Vector3::new(6.0, 6.0, 8.0),
            kv: Vector3::new(4.5, 4.5, 5.0),
            kr: Vector3::new(150.0, 150.0, 60.0),
            kw: Vector3::new(22.0, 22.0, 14.0),
        }
    }
}

/// The geometric SE(3) tracking controller: flat reference in, thrust and body torque out.
#[derive(Debug, Clone)]
pub struct Se3Controller {
    /// Vehicle model used for the feedforward and to de-normalise the gains.
    pub model: VehicleModel,
    /// Gains.
    pub gains: Se3Gains,
    /// Use the reference's jerk/snap for the `w_d, ẇ_d` feedforward (default true).
    pub rate_feedforward: bool,
}

impl Se3Controller {
    /// A controller for `model` with `gains`.
    pub fn new(model: VehicleModel, gains: Se3Gains) -> Self {
        Self { model, gains, rate_feedforward: true }
    }

    /// Desired attitude from a desired force direction and heading (Lee eq. (16), z up).
    /// Falls back to the current heading's frame when `b₃d` is parallel to `b₁c`.
    pub fn desired_rotation(f_des: &Vector3<f64>, yaw: f64) -> Matrix3<f64> {
        let n = f_des.norm();
        let b3 = if n > 1e-9 { f_des / n } else { Vector3::z() };
        let b1c = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
        let mut b2 = b3.cross(&b1c);
        if b2.norm() < 1e-9 {
            // Pitched 90°: any b2 orthogonal to b3 keeps the attitude defined.
            b2 = b3.cross(&Vector3::new(-yaw.sin(), yaw.cos(), 0.0)).cross(&b3);
        }
        let b2 = b2.normalize();
        let b1 = b2.cross(&b3);
        Matrix3::from_columns(&[b1, b2, b3])
    }
}

impl Controller for Se3Controller {
    type Reference = FlatReference;
    type Aux = ();
    type Output = ThrustTorqueCmd;

    /// `controller.kp[i]`, `kv[i]`, `kr[i]`, `kw[i]` (the file's `[controller] kp = [..]`, …).
    fn parameters(&self, out: &mut Vec<(String, f64)>) {
        let g = &self.gains;
        for (name, k) in [("kp", g.kp), ("kv", g.kv), ("kr", g.kr), ("kw", g.kw)] {
            for (i, v) in k.iter().enumerate() {
                out.push((format!("controller.{name}[{i}]"), *v));
            }
        }
    }

    /// Finite and non-negative, as in the file.
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<bool, hitch_core::ParamError> {
        let g = &mut self.gains;
        for (key, k) in [("kp", &mut g.kp), ("kv", &mut g.kv), ("kr", &mut g.kr), ("kw", &mut g.kw)] {
            for i in 0..3 {
                if name == format!("controller.{key}[{i}]") {
                    if !value.is_finite() || value < 0.0 {
                        return Err(hitch_core::ParamError::new(name, value, "a finite gain >= 0"));
                    }
                    k[i] = value;
                    return Ok(true);
                }
            }
        }
        Ok(false)
    }

    fn update(&mut self, _t: f64, x: &RigidBodyState, _aux: &(), r: &FlatReference) -> ThrustTorqueCmd {
        let m = &self.model;
        let g = &self.gains;
        let e_p = x.p_w - r.p;
        let e_v = x.v_w - r.v;
        let rot = x.q_wb.to_rotation_matrix().into_inner();
        let drag_ff = rot * m.drag_b.component_mul(&(rot.transpose() * r.v));
        let f_des = (-g.kp.component_mul(&e_p) - g.kv.component_mul(&e_v)
            + r.a
            + Vector3::new(0.0, 0.0, m.gravity)
            + drag_ff)
            * m.mass;
        let thrust = f_des.dot(&(rot * Vector3::z()));
        let rd = Self::desired_rotation(&f_des, r.yaw);
        let (w_d, dw_d) = match (self.rate_feedforward, flat_attitude(r, m.gravity)) {
            (true, Ok(fa)) => (fa.w_b, fa.dw_b),
            _ => (Vector3::new(0.0, 0.0, r.yaw_rate), Vector3::new(0.0, 0.0, r.yaw_acc)),
        };
        let e_r = vee(&(rd.transpose() * rot - rot.transpose() * rd)) * 0.5;
        let rtrd = rot.transpose() * rd;
        let w_d_b = rtrd * w_d;
        let e_w = x.w_b - w_d_b;
        let j = &m.inertia;
        let torque = -(j * (g.kr.component_mul(&e_r) + g.kw.component_mul(&e_w))) + x.w_b.cross(&(j * x.w_b))
            - j * (x.w_b.cross(&w_d_b) - rtrd * dw_d);
        ThrustTorqueCmd { thrust, torque_b: torque }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::UnitQuaternion;

    fn model() -> VehicleModel {
        VehicleModel::new(1.0, Vector3::new(0.025, 0.025, 0.03)).unwrap()
    }

    #[test]
    fn on_reference_hover_gives_weight_and_no_torque() {
        let mut c = Se3Controller::new(model(), Se3Gains::medium_quad());
        let x = RigidBodyState::at_rest(Vector3::new(1.0, 2.0, 3.0));
        let u = c.update(0.0, &x, &(), &FlatReference::hover(x.p_w, 0.0));
        assert_relative_eq!(u.thrust, hitch_core::GRAVITY, epsilon = 1e-12);
        assert_relative_eq!(u.torque_b.norm(), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn gains_are_parameters_named_as_in_the_file_and_checked_as_there() {
        let mut c = Se3Controller::new(model(), Se3Gains::medium_quad());
        let mut p = Vec::new();
        c.parameters(&mut p);
        assert_eq!(p.len(), 12);
        assert_eq!(p[2], ("controller.kp[2]".to_string(), 8.0));
        assert_eq!(c.set_parameter("controller.kv[1]", 3.5), Ok(true));
        assert_eq!(c.gains.kv.y, 3.5);
        let e = c.set_parameter("controller.kr[0]", -2.0).unwrap_err().to_string();
        assert!(e.contains("controller.kr[0]") && e.contains("-2") && e.contains(">= 0"), "{e}");
        assert!(c.set_parameter("controller.kr[0]", f64::NAN).is_err());
        assert_eq!(c.gains.kr.x, Se3Gains::medium_quad().kr.x, "a refused value changes nothing");
        assert_eq!(c.set_parameter("controller.kp[3]", 1.0), Ok(false));
    }

    #[test]
    fn errors_push_the_right_way() {
        let mut c = Se3Controller::new(model(), Se3Gains::medium_quad());
        // Vehicle below the reference: more thrust. Vehicle west of it (x < x_d): pitch toward
        // +x, which in FLU is a positive torque about body y.
        let x = RigidBodyState::at_rest(Vector3::new(-1.0, 0.0, -0.5));
        let u = c.update(0.0, &x, &(), &FlatReference::hover(Vector3::zeros(), 0.0));
        assert!(u.thrust > hitch_core::GRAVITY);
        assert!(u.torque_b.y > 0.0 && u.torque_b.x.abs() < 1e-12);
        // Yawed by +0.3 rad from the reference: negative yaw torque.
        let mut x = RigidBodyState::at_rest(Vector3::zeros());
        x.q_wb = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3);
        let u = c.update(0.0, &x, &(), &FlatReference::hover(Vector3::zeros(), 0.0));
        assert!(u.torque_b.z < 0.0);
    }

    #[test]
    fn desired_rotation_is_orthonormal_with_heading() {
        let rd = Se3Controller::desired_rotation(&Vector3::new(1.0, -2.0, 9.0), 0.7);
        assert_relative_eq!(rd.transpose() * rd, Matrix3::identity(), epsilon = 1e-12);
        assert_relative_eq!(rd.determinant(), 1.0, epsilon = 1e-12);
        let rd = Se3Controller::desired_rotation(&Vector3::new(1.0, 0.0, 0.0), 0.0);
        assert_relative_eq!(rd.transpose() * rd, Matrix3::identity(), epsilon = 1e-12);
    }
}
