//! The paper's position controller, eq. (5) (see [`super`]): a gravity-compensated PD on
//! position through ZYX Euler angles to a PID on the attitude; it flies any plant, and is the
//! inner loop of [`ParallelForceControl`](super::ParallelForceControl).

use crate::model::VehicleModel;
use hitch_core::error::{check_non_negative, check_vec3};
use hitch_core::{Controller, Diagnostics, FlatReference, ParamError, RigidBodyState, ThrustTorqueCmd};
use nalgebra::{Matrix3, Vector3};

/// Gains of [`PositionCascade`] (the paper's eq. 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadeGains {
    /// Position gains `k_p` per world axis (1/s²).
    pub kp: Vector3<f64>,
    /// Velocity gains `k_d` per world axis (1/s).
    pub kd: Vector3<f64>,
    /// Attitude proportional gains `K_P` on roll, pitch, yaw (N·m/rad).
    pub att_kp: Vector3<f64>,
    /// Attitude integral gains `K_I` (N·m/(rad·s)).
    pub att_ki: Vector3<f64>,
    /// Attitude derivative gains `K_D` (N·m·s/rad).
    pub att_kd: Vector3<f64>,
    /// Bound on each attitude integral `|∫η̃|` (rad·s).
    pub att_integral_limit: f64,
    /// Largest commanded roll or pitch (rad).
    pub max_tilt: f64,
}

impl CascadeGains {
    /// Gains for a vehicle of inertia `j` (diagonal, kg·m²): position at 2 rad/s with damping
    /// 0.75 (`k_p = 4`, `k_d = 3`), attitude at 15 rad/s (roll, pitch) and 8 rad/s (yaw) with
    /// damping 0.7 (`K_P = J ω²`, `K_D = 2 ζ ω J`) and a slow integral (`K_I = 0.5 K_P`
    /// s⁻¹), 0.2 rad·s of integral and 30° of tilt. Ours: the paper gives no gains.
    pub fn for_inertia(j: &Vector3<f64>) -> Self {
        let w = Vector3::new(15.0, 15.0, 8.0);
        let att_kp = j.component_mul(&w.component_mul(&w));
        Self {
            kp: Vector3::repeat(4.0),
            kd: Vector3::repeat(3.0),
            att_kp,
            att_ki: att_kp * 0.5,
            att_kd: j.component_mul(&w) * 1.4,
            att_integral_limit: 0.2,
            max_tilt: 30f64.to_radians(),
        }
    }

    /// Check the gains.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec3("kp", &self.kp, true)?;
        check_vec3("kd", &self.kd, true)?;
        check_vec3("att_kp", &self.att_kp, true)?;
        check_vec3("att_kd", &self.att_kd, true)?;
        for (i, k) in self.att_ki.iter().enumerate() {
            check_non_negative(&format!("att_ki[{i}]"), *k)?;
        }
        check_non_negative("att_integral_limit", self.att_integral_limit)?;
        hitch_core::error::check_range("max_tilt", self.max_tilt, 1e-3, 1.5)?;
        Ok(())
    }
}

/// The paper's position controller (eq. 5); see the module docs. The reference's velocity and
/// acceleration, when given, enter as the PD's velocity target and as feedforward (zero for a
/// set point, as in the paper).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionCascade {
    /// The controller's model (mass, gravity).
    pub model: VehicleModel,
    /// Gains.
    pub gains: CascadeGains,
    integral: Vector3<f64>,
    last_t: Option<f64>,
    tilt_cmd: (f64, f64),
}

/// ZYX Euler angles `[φ, θ, ψ]` of `x` and their rates `η̇ = E⁻¹ ω`, with `E` the map `ω = E η̇`.
pub(super) fn euler(x: &RigidBodyState) -> (Vector3<f64>, Vector3<f64>, Matrix3<f64>) {
    let (phi, theta, psi) = x.q_wb.euler_angles();
    let (sp, cp, st, ct) = (phi.sin(), phi.cos(), theta.sin(), theta.cos());
    #[rustfmt::skip]
    let e = Matrix3::new(
        1.0, 0.0, -st,
        0.0, cp, sp * ct,
        0.0, -sp, cp * ct,
    );
    let eta_dot = e.try_inverse().unwrap_or_else(Matrix3::identity) * x.w_b;
    (Vector3::new(phi, theta, psi), eta_dot, e)
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

impl PositionCascade {
    /// A cascade with `gains`, validated.
    pub fn new(model: VehicleModel, gains: CascadeGains) -> Result<Self, ParamError> {
        gains.validate()?;
        Ok(Self { model, gains, integral: Vector3::zeros(), last_t: None, tilt_cmd: (0.0, 0.0) })
    }

    /// The last commanded roll and pitch (rad).
    pub fn tilt_command(&self) -> (f64, f64) {
        self.tilt_cmd
    }
}

impl Controller for PositionCascade {
    type Reference = FlatReference;
    type Aux = ();
    type Output = ThrustTorqueCmd;

    fn update(&mut self, t: f64, x: &RigidBodyState, _: &(), r: &FlatReference) -> ThrustTorqueCmd {
        let g = &self.gains;
        let m = self.model.mass;
        let dt = self.last_t.map_or(0.0, |t0| (t - t0).max(0.0));
        self.last_t = Some(t);
        let (eta, eta_dot, e) = euler(x);
        let (phi, theta, psi) = (eta.x, eta.y, eta.z);
        // Eq. (5), lines 1–3: the PD on the position error (z up: the same form as the paper's).
        let ep = x.p_w - r.p;
        let ev = x.v_w - r.v;
        let u = r.a - g.kp.component_mul(&ep) - g.kd.component_mul(&ev);
        let tilt = (phi.cos() * theta.cos()).max(0.2);
        let u_z = (m * (self.model.gravity + u.z) / tilt).max(0.0);
        // Eq. (5), line 4, in ENU/FLU: the horizontal acceleration in the heading frame asks
        // for pitch (forward) and roll (to the right for positive roll).
        let (a_fwd, a_left) = (psi.cos() * u.x + psi.sin() * u.y, -psi.sin() * u.x + psi.cos() * u.y);
        let s_max = g.max_tilt.sin();
        let f = u_z.max(1e-6);
        let phi_d = (-m * a_left / f).clamp(-s_max, s_max).asin();
        let theta_d = (m * a_fwd / (f * phi_d.cos())).clamp(-s_max, s_max).asin();
        self.tilt_cmd = (phi_d, theta_d);
        // Eq. (5), line 5: the PID on the Euler angles, a generalised force in η; the body
        // torque is E⁻ᵀ u_η (the paper's eq. 1 has M = Eᵀ J E, so u_η = Eᵀ τ).
        let err = Vector3::new(phi - phi_d, theta - theta_d, wrap(psi - r.yaw));
        let lim = g.att_integral_limit;
        self.integral = (self.integral + err * dt).map(|v| v.clamp(-lim, lim));
        let rate_d = Vector3::new(0.0, 0.0, r.yaw_rate);
        let u_eta = -g.att_kd.component_mul(&(eta_dot - rate_d))
            - g.att_kp.component_mul(&err)
            - g.att_ki.component_mul(&self.integral);
        let torque_b = e.transpose().try_inverse().unwrap_or_else(Matrix3::identity) * u_eta;
        ThrustTorqueCmd { thrust: u_z, torque_b }
    }

    fn reset(&mut self) {
        self.integral = Vector3::zeros();
        self.last_t = None;
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        d.values.push(("roll_cmd_rad", self.tilt_cmd.0));
        d.values.push(("pitch_cmd_rad", self.tilt_cmd.1));
    }
}
