//! The quadrotor flatness map: flat outputs (position to snap, yaw to its second derivative) to
//! attitude, body rates, angular acceleration, collective thrust and body torques
//! (Mellinger & Kumar, ICRA 2011; Faessler, Franchi & Scaramuzza, RA-L 2018, without drag).
//!
//! The attitude-level part is [`hitch_core::flatness::flat_attitude`] (shared with the SE(3)
//! controller's feedforward); this adds the vehicle's mass and inertia:
//! `T = m |a + g e₃|`, `τ = J ẇ + w × J w`. Singular cases (zero thrust, thrust parallel to the
//! heading) are reported as [`FlatnessError`], never as NaN.

pub use hitch_core::flatness::FlatnessError;
use hitch_core::flatness::flat_attitude;
use hitch_core::{FlatReference, ThrustTorqueCmd};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Everything the flat outputs imply for a rigid multirotor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatInputs {
    /// Attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
    /// Body rate (rad/s).
    pub w_b: Vector3<f64>,
    /// Body angular acceleration (rad/s²).
    pub dw_b: Vector3<f64>,
    /// Collective thrust (N).
    pub thrust: f64,
    /// Its rate (N/s).
    pub thrust_dot: f64,
    /// Body torque about the centre of mass (N·m).
    pub torque_b: Vector3<f64>,
}

impl FlatInputs {
    /// As a thrust + torque command.
    pub fn command(&self) -> ThrustTorqueCmd {
        ThrustTorqueCmd { thrust: self.thrust, torque_b: self.torque_b }
    }
}

/// The flatness map for a vehicle of `mass` (kg) and `inertia` (kg·m², body frame).
pub fn flat_inputs(
    r: &FlatReference,
    mass: f64,
    inertia: &Matrix3<f64>,
    gravity: f64,
) -> Result<FlatInputs, FlatnessError> {
    let fa = flat_attitude(r, gravity)?;
    let torque_b = inertia * fa.dw_b + fa.w_b.cross(&(inertia * fa.w_b));
    Ok(FlatInputs {
        q_wb: fa.q_wb,
        w_b: fa.w_b,
        dw_b: fa.dw_b,
        thrust: mass * fa.thrust_acc,
        thrust_dot: mass * fa.thrust_acc_dot,
        torque_b,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use hitch_core::GRAVITY;

    #[test]
    fn hover_needs_weight_and_no_torque_and_free_fall_is_singular() {
        let j = Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.04));
        let f = flat_inputs(&FlatReference::hover(Vector3::zeros(), 1.0), 1.5, &j, GRAVITY).unwrap();
        assert!((f.thrust - 1.5 * GRAVITY).abs() < 1e-12 && f.torque_b.norm() < 1e-12);
        let r = FlatReference { a: Vector3::new(0.0, 0.0, -GRAVITY), ..Default::default() };
        assert!(matches!(flat_inputs(&r, 1.0, &j, GRAVITY), Err(FlatnessError::ZeroThrust(_))));
        // Thrust along the heading direction (pitched 90°): yaw undefined.
        let r = FlatReference { a: Vector3::new(1e3, 0.0, -GRAVITY), ..Default::default() };
        assert!(matches!(flat_inputs(&r, 1.0, &j, GRAVITY), Err(FlatnessError::HeadingSingular(_))));
    }
}
