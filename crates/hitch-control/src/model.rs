//! What a controller knows about the vehicle: its own model, which may differ from the plant.

use hitch_core::error::{check_positive, check_vec3};
use hitch_core::{GRAVITY, ParamError};
use nalgebra::{Matrix3, Vector3};

/// The controller's model of the vehicle (mass, inertia, gravity).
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
}

impl VehicleModel {
    /// A model with diagonal inertia and standard gravity; validated.
    pub fn new(mass: f64, inertia_diag: Vector3<f64>) -> Result<Self, ParamError> {
        check_positive("mass", mass)?;
        check_vec3("inertia", &inertia_diag, true)?;
        Ok(Self { mass, inertia: Matrix3::from_diagonal(&inertia_diag), gravity: GRAVITY })
    }
}
