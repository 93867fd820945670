//! What a controller knows about the vehicle: its own model, which may differ from the plant.

use hitch_core::error::{check_positive, check_vec3};
use hitch_core::{GRAVITY, ParamError};
use nalgebra::{Matrix3, Vector3};

/// The controller's model of the vehicle (mass, inertia, gravity, linear drag).
///
/// Kept separate from the plant's parameters on purpose: model error (a wrong mass, as in the
/// Freyja hover test) is a scenario setting, and `hitch-control` never imports a plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleModel {
    /// Mass (kg).
    pub mass: f64,
    /// Inertia about the centre of mass, body frame (kg·m²).
    pub inertia: Matrix3<f64>,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Linear drag per unit mass along the body axes (1/s): the model `a_drag = −R D Rᵀ v`,
    /// `D = diag(drag_b)`, of rotor drag (Faessler, Franchi & Scaramuzza, *Differential flatness
    /// of quadrotor dynamics subject to rotor drag*, RA-L 2018, eq. (2) with the drag force at
    /// the centre of mass). Zero: no drag compensation.
    pub drag_b: Vector3<f64>,
}

impl VehicleModel {
    /// A model with diagonal inertia and standard gravity; validated.
    pub fn new(mass: f64, inertia_diag: Vector3<f64>) -> Result<Self, ParamError> {
        check_positive("mass", mass)?;
        check_vec3("inertia", &inertia_diag, true)?;
        Ok(Self {
            mass,
            inertia: Matrix3::from_diagonal(&inertia_diag),
            gravity: GRAVITY,
            drag_b: Vector3::zeros(),
        })
    }

    /// The same model with linear drag `drag_b` (1/s per body axis); validated.
    pub fn with_drag(mut self, drag_b: Vector3<f64>) -> Result<Self, ParamError> {
        check_vec3("drag_b", &drag_b, false)?;
        if drag_b.iter().any(|d| *d < 0.0) {
            return Err(ParamError::new("drag_b", format!("{drag_b:?}"), "non-negative (1/s)"));
        }
        self.drag_b = drag_b;
        Ok(self)
    }
}

/// The heading term of the rate-level controllers (backstepping, hierarchical): the body-`z`
/// rate `k (ψ_d − ψ) + ψ̇_d`, with `ψ` the ZYX yaw of `rot` (the body x axis projected on the
/// horizontal plane) and the error wrapped to `[−π, π)`. A rate about `z_b` leaves the thrust
/// axis where it is.
#[inline]
pub(crate) fn yaw_rate_command(rot: &Matrix3<f64>, yaw_d: f64, yaw_rate_d: f64, k: f64) -> f64 {
    let yaw = rot[(1, 0)].atan2(rot[(0, 0)]);
    let e =
        (yaw_d - yaw + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    k * e + yaw_rate_d
}

/// The fault of a load controller updated before its first load sample (it then holds the
/// total weight with zero rates or torque).
pub(crate) fn no_load_signal() -> hitch_core::Fault {
    hitch_core::Fault {
        kind: "no_load_signal",
        detail: "no load sample yet: holding the total weight".into(),
    }
}
