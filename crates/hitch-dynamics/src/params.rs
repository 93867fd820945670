//! Multirotor parameter sets, with their sources.

use hitch_core::error::{check_non_negative, check_positive, check_vec3};
use hitch_core::{ParamError, RotorLayout};
use nalgebra::{Matrix3, Vector3};

/// Physical parameters of a multirotor.
///
/// Rotor model (as in RotorPy, Folk et al. 2023): thrust `f_i = k_f ω_i²`, yaw reaction torque
/// `σ_i k_m ω_i²`, first-order motor lag `ω̇_i = (ω_cmd,i − ω_i)/τ_m`, `ω_i ∈ [ω_min, ω_max]`.
/// Body drag in the body frame with `v_r = R_wbᵀ(v − v_wind)`:
/// `f_d = −D_lin ⊙ v_r − |v_r| D_quad ⊙ v_r`; rotor drag at each hub
/// `H_i = −ω_i K_r (v_r + w × r_i)` with `K_r = diag(rotor_drag)`.
#[derive(Debug, Clone, PartialEq)]
pub struct MultirotorParams {
    /// Mass (kg).
    pub mass: f64,
    /// Inertia about the centre of mass, body frame (kg·m²).
    pub inertia: Matrix3<f64>,
    /// Arm length: distance from the centre to each rotor (m).
    pub arm_length: f64,
    /// Number of rotors (4: X-quad, 6: hexa-X), laid out by [`RotorLayout::radial`].
    pub rotors: usize,
    /// Thrust coefficient `k_f` (N/(rad/s)²).
    pub k_thrust: f64,
    /// Torque coefficient `k_m` (N·m/(rad/s)²).
    pub k_torque: f64,
    /// Motor time constant `τ_m` (s); 0 means ideal motors (thrust follows the command at once).
    pub motor_tau: f64,
    /// Minimum rotor speed (rad/s).
    pub rotor_speed_min: f64,
    /// Maximum rotor speed (rad/s).
    pub rotor_speed_max: f64,
    /// Linear drag coefficients, body axes (N/(m/s)).
    pub drag_linear: Vector3<f64>,
    /// Quadratic drag coefficients, body axes (N/(m/s)²).
    pub drag_quadratic: Vector3<f64>,
    /// Rotor drag ("H-force") and induced-inflow coefficients `[k_d, k_d, k_z]`
    /// (N/(rad/s · m/s)): each rotor feels `H_i = −ω_i diag(k) (v_r + w × r_i)` at its hub, as in
    /// RotorPy's multirotor model (after Förster 2015 for the Crazyflie).
    pub rotor_drag: Vector3<f64>,
}

impl MultirotorParams {
    /// Check every field; the error names the field, the value and the valid range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("mass", self.mass)?;
        check_positive("arm_length", self.arm_length)?;
        check_positive("k_thrust", self.k_thrust)?;
        check_positive("k_torque", self.k_torque)?;
        check_non_negative("motor_tau", self.motor_tau)?;
        check_non_negative("rotor_speed_min", self.rotor_speed_min)?;
        check_positive("rotor_speed_max", self.rotor_speed_max)?;
        if self.rotor_speed_max <= self.rotor_speed_min {
            return Err(ParamError::new(
                "rotor_speed_max",
                self.rotor_speed_max,
                format!("> rotor_speed_min ({})", self.rotor_speed_min),
            ));
        }
        if self.rotors != 4 && self.rotors != 6 && self.rotors != 8 {
            return Err(ParamError::new("rotors", self.rotors, "4, 6 or 8"));
        }
        check_vec3("drag_linear", &self.drag_linear, false)?;
        check_vec3("drag_quadratic", &self.drag_quadratic, false)?;
        check_vec3("rotor_drag", &self.rotor_drag, false)?;
        for (name, d) in [
            ("drag_linear", &self.drag_linear),
            ("drag_quadratic", &self.drag_quadratic),
            ("rotor_drag", &self.rotor_drag),
        ] {
            if d.iter().any(|c| *c < 0.0) {
                return Err(ParamError::new(
                    name,
                    format!("{:?}", d.as_slice()),
                    "non-negative coefficients",
                ));
            }
        }
        let j = self.inertia;
        if !j.iter().all(|v| v.is_finite()) || (j - j.transpose()).norm() > 1e-12 * j.norm() {
            return Err(ParamError::new("inertia", format!("{j:?}"), "a finite symmetric matrix (kg m^2)"));
        }
        let eig = j.symmetric_eigenvalues();
        let (min, max) = (eig.min(), eig.max());
        if min <= 0.0 {
            return Err(ParamError::new(
                "inertia",
                format!("eigenvalues {eig:?}"),
                "positive definite (kg m^2)",
            ));
        }
        // Principal moments of a physical body satisfy the triangle inequality I1 + I2 >= I3.
        // Measured sets can miss it slightly (the Crazyflie's published diag(1.43e-5, 1.43e-5,
        // 2.89e-5) misses by 1 %), so a 5 % margin is allowed.
        let s: f64 = eig.sum();
        if max - (s - max) > 0.05 * max {
            return Err(ParamError::new(
                "inertia",
                format!("principal moments {eig:?}"),
                "moments satisfying I1 + I2 >= I3 (a physical body)",
            ));
        }
        Ok(())
    }

    /// [`MultirotorParams::validate`], and the vehicle must be able to lift itself: thrust-to-weight
    /// above 1 under gravity `g` (an error names it with the value).
    pub fn validate_flyable(&self, g: f64) -> Result<(), ParamError> {
        self.validate()?;
        let tw = self.thrust_to_weight(g);
        if tw <= 1.0 {
            // Named by the mass (a field of the vehicle's parameters), the thrust beside it.
            return Err(ParamError::new(
                "mass",
                format!(
                    "{} kg (thrust-to-weight {tw:.3}, max thrust {:.3} N)",
                    self.mass,
                    self.rotors as f64 * self.max_rotor_thrust()
                ),
                "a thrust-to-weight > 1: the rotors cannot lift the vehicle",
            ));
        }
        Ok(())
    }

    /// The rotor layout implied by `rotors`, `arm_length` and `k_torque / k_thrust`.
    pub fn layout(&self) -> Result<RotorLayout, ParamError> {
        let phase = std::f64::consts::PI / self.rotors as f64;
        RotorLayout::radial(self.rotors, self.arm_length, phase, self.k_torque / self.k_thrust)
    }

    /// Largest thrust one rotor can produce (N).
    pub fn max_rotor_thrust(&self) -> f64 {
        self.k_thrust * self.rotor_speed_max * self.rotor_speed_max
    }

    /// Rotor speed at which equal rotors carry the weight under gravity `g` (rad/s):
    /// `ω_h = √(m g / (n k_f))`, unclamped.
    pub fn hover_rotor_speed(&self, g: f64) -> f64 {
        (self.mass * g / self.rotors as f64 / self.k_thrust).sqrt()
    }

    /// Largest collective thrust over weight under gravity `g`.
    pub fn thrust_to_weight(&self, g: f64) -> f64 {
        self.rotors as f64 * self.max_rotor_thrust() / (self.mass * g)
    }

    /// Smallest thrust one rotor produces (N).
    pub fn min_rotor_thrust(&self) -> f64 {
        self.k_thrust * self.rotor_speed_min * self.rotor_speed_min
    }
}

/// Bitcraze Crazyflie 2.x, as parametrised in RotorPy (Folk et al., *RotorPy*, 2023,
/// `crazyflie_params.py`): mass 0.03 kg, inertia diag(1.43e-5, 1.43e-5, 2.89e-5) kg·m², arm
/// 0.043 m, `k_f` 2.3e-8 N/(rad/s)², `k_m` 7.8e-10 N·m/(rad/s)², motor time constant 0.072 s,
/// rotor speed 0–2500 rad/s (max thrust 0.144 N per rotor, thrust-to-weight 1.95); rotor drag
/// `k_d` = 10.2506e-7 and induced inflow `k_z` = 7.553e-7 N/(rad/s · m/s) (RotorPy, after Förster,
/// *System identification of the Crazyflie 2.0 nano quadrocopter*, 2015); parasitic body drag
/// zero, as in RotorPy.
pub fn crazyflie() -> MultirotorParams {
    MultirotorParams {
        mass: 0.03,
        inertia: Matrix3::from_diagonal(&Vector3::new(1.43e-5, 1.43e-5, 2.89e-5)),
        arm_length: 0.043,
        rotors: 4,
        k_thrust: 2.3e-8,
        k_torque: 7.8e-10,
        motor_tau: 0.072,
        rotor_speed_min: 0.0,
        rotor_speed_max: 2500.0,
        drag_linear: Vector3::zeros(),
        drag_quadratic: Vector3::zeros(),
        rotor_drag: Vector3::new(10.2506e-7, 10.2506e-7, 7.553e-7),
    }
}

/// A generic 1 kg quadrotor: inertia diag(0.025, 0.025, 0.03) kg·m² (hitch's reference 1 kg vehicle),
/// arm 0.2 m, `k_f` 1e-5 N/(rad/s)² with `ω_max` 700 rad/s (4.9 N per rotor, thrust-to-weight
/// 2.0), `κ = k_m/k_f` = 0.016 m, motor time constant 0.03 s. Drag: quadratic
/// `½ ρ C_d A` with ρ = 1.225 kg/m³, `C_d A` = 0.04 m² side-on and 0.08 m² face-on (0.0245 and
/// 0.049 N/(m/s)²): an engineering estimate for a 0.45 m frame, not a measurement.
pub fn generic_1kg() -> MultirotorParams {
    MultirotorParams {
        mass: 1.0,
        inertia: Matrix3::from_diagonal(&Vector3::new(0.025, 0.025, 0.03)),
        arm_length: 0.2,
        rotors: 4,
        k_thrust: 1.0e-5,
        k_torque: 1.6e-7,
        motor_tau: 0.03,
        rotor_speed_min: 0.0,
        rotor_speed_max: 700.0,
        drag_linear: Vector3::zeros(),
        drag_quadratic: Vector3::new(0.0245, 0.0245, 0.049),
        rotor_drag: Vector3::zeros(),
    }
}

/// The tethered vehicle of Tognon & Franchi (IFAC 2017, Sec. 5): `m_R = 1 kg`, `J_R = 0.25 I₃
/// kg·m²` (the paper's values; a large inertia, about ten times a real 1 kg quadrotor's). The paper
/// models no rotors and no drag: rotor data are [`generic_1kg`]'s (19.6 N of thrust in all,
/// twice the weight), and there is no drag.
pub fn tognon_tether() -> MultirotorParams {
    MultirotorParams {
        inertia: Matrix3::from_diagonal(&Vector3::repeat(0.25)),
        drag_quadratic: Vector3::zeros(),
        ..generic_1kg()
    }
}

/// A 1.2 kg F450-class quadrotor like the one flown in the Freyja paper (§IV: "≈45 cm
/// diagonally, weighs 1.2 kg with battery"). The paper gives no inertia or rotor data; these are
/// estimates: arm 0.225 m (half the 45 cm diagonal); inertia from a lumped-mass model (four
/// 0.06 kg motor/ESC/prop units at the arm tips, a 0.96 kg 0.15 × 0.15 × 0.08 m central body):
/// diag(0.0084, 0.0084, 0.0158) kg·m²; 2212-class motors with 10 × 4.5 in props: `k_f` 8.8e-6
/// N/(rad/s)² with `ω_max` 1000 rad/s (8.8 N per rotor, thrust-to-weight 3.0), `κ` = 0.016 m,
/// motor time constant 0.05 s; quadratic drag as for [`generic_1kg`] scaled to the frame.
pub fn f450() -> MultirotorParams {
    MultirotorParams {
        mass: 1.2,
        inertia: Matrix3::from_diagonal(&Vector3::new(0.0084, 0.0084, 0.0158)),
        arm_length: 0.225,
        rotors: 4,
        k_thrust: 8.8e-6,
        k_torque: 8.8e-6 * 0.016,
        motor_tau: 0.05,
        rotor_speed_min: 0.0,
        rotor_speed_max: 1000.0,
        drag_linear: Vector3::zeros(),
        drag_quadratic: Vector3::new(0.03, 0.03, 0.06),
        rotor_drag: Vector3::zeros(),
    }
}

/// The Snapdragon-Flight-based "dragonfly" quadrotor of RotorTM's cooperative cases (Li, Liu,
/// Loianno, *RotorTM*, T-RO 2023; `rotor_tm_config/config/uav_params/snapdragonfly.yaml`): mass
/// 0.25 kg, inertia diag(0.000601, 0.000589, 0.001076) kg·m², arm 0.1075 m, motor coefficient
/// 3.9408732e-9 N/rpm² (3.594e-7 N/(rad/s)²), 5500–16400 rpm (0.12–1.06 N per rotor,
/// thrust-to-weight 1.73). RotorTM's vehicles take force and moment commands, so it gives no
/// torque coefficient and no motor lag: `κ = k_m/k_f` = 0.016 m as for [`generic_1kg`] (ours),
/// ideal motors, no drag (RotorTM models none).
pub fn snapdragonfly() -> MultirotorParams {
    let rpm = std::f64::consts::PI / 30.0; // rad/s per rpm
    let k_thrust = 3.9408732e-9 / (rpm * rpm);
    MultirotorParams {
        mass: 0.25,
        inertia: Matrix3::from_diagonal(&Vector3::new(0.000601, 0.000589, 0.001076)),
        arm_length: 0.1075,
        rotors: 4,
        k_thrust,
        k_torque: k_thrust * 0.016,
        motor_tau: 0.0,
        rotor_speed_min: 5500.0 * rpm,
        rotor_speed_max: 16400.0 * rpm,
        drag_linear: Vector3::zeros(),
        drag_quadratic: Vector3::zeros(),
        rotor_drag: Vector3::zeros(),
    }
}

/// A parameter set by name: `crazyflie`, `generic_1kg`, `f450`, `tognon_tether`, `snapdragonfly`.
pub fn by_name(name: &str) -> Option<MultirotorParams> {
    match name {
        "crazyflie" => Some(crazyflie()),
        "generic_1kg" => Some(generic_1kg()),
        "f450" => Some(f450()),
        "tognon_tether" => Some(tognon_tether()),
        "snapdragonfly" => Some(snapdragonfly()),
        _ => None,
    }
}

/// Names accepted by [`by_name`].
pub const PRESETS: &[&str] = &["crazyflie", "generic_1kg", "f450", "tognon_tether", "snapdragonfly"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_can_hover() {
        for name in PRESETS {
            let p = by_name(name).unwrap();
            p.validate().unwrap();
            let tw = p.rotors as f64 * p.max_rotor_thrust() / (p.mass * hitch_core::GRAVITY);
            assert!(tw > 1.5, "{name}: thrust-to-weight {tw}");
        }
    }

    #[test]
    fn invalid_params_name_the_field() {
        let mut p = generic_1kg();
        p.mass = -1.0;
        assert_eq!(p.validate().unwrap_err().field, "mass");
        let mut p = generic_1kg();
        p.inertia[(2, 2)] = 1.0; // violates I1 + I2 >= I3
        assert_eq!(p.validate().unwrap_err().field, "inertia");
        let mut p = generic_1kg();
        p.rotor_speed_max = f64::NAN;
        assert_eq!(p.validate().unwrap_err().field, "rotor_speed_max");
    }
}
