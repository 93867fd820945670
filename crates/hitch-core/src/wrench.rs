//! Forces and torques.

use nalgebra::Vector3;

/// A force and a torque. Which frames and which reference point is stated where it is used;
/// as a plant input ([`crate::Environment::ext`]) the force is in the world frame and the torque
/// in the body frame, about the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force (N).
    pub force: Vector3<f64>,
    /// Torque (N·m).
    pub torque: Vector3<f64>,
}

impl Wrench {
    /// A pure force.
    #[inline]
    pub fn force(force: Vector3<f64>) -> Self {
        Self { force, torque: Vector3::zeros() }
    }
}

impl std::ops::Add for Wrench {
    type Output = Wrench;
    fn add(self, o: Wrench) -> Wrench {
        Wrench { force: self.force + o.force, torque: self.torque + o.torque }
    }
}
