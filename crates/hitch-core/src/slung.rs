//! The vocabulary of a multirotor carrying a point-mass load on a cable (Santos, *Load
//! transportation using rotary-wing UAVs*, IST Lisbon; Sreenath, Lee & Kumar, CDC 2013): the
//! load's signal, which the load controllers need and the slung-load plant
//! (`hitch-dynamics::slung_load`) provides.
//!
//! Conventions (ENU, as everywhere in hitch): `q ∈ S²` is the unit vector from the vehicle to
//! the load (`q = −e₃` when the load hangs at rest), `ω ⊥ q` its angular velocity (`q̇ = ω × q`),
//! `x_L = x_Q + l q` while the cable is taut.

use crate::signals::Signal;
use nalgebra::Vector3;

/// What a load sensor reports: the load's position and velocity, the cable direction and its
/// angular velocity, and whether the cable is taut. (The tension depends on the actuation; the
/// plant reports it beside, e.g. `hitch-dynamics`' `SlungLoad::cable_dynamics`.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadMeasurement {
    /// Load position (m, world).
    pub x_l: Vector3<f64>,
    /// Load velocity (m/s, world).
    pub v_l: Vector3<f64>,
    /// Cable direction, vehicle to load (unit; while slack, the direction of the load from the
    /// vehicle).
    pub q: Vector3<f64>,
    /// Angular velocity of `q` (rad/s, world, orthogonal to `q`).
    pub w: Vector3<f64>,
    /// Whether the cable is taut.
    pub taut: bool,
}

/// The signal "load state and cable direction" of a slung-load plant.
#[derive(Debug, Clone, Copy)]
pub struct LoadSignal;
impl Signal for LoadSignal {
    type Data = LoadMeasurement;
    const NAME: &'static str = "slung_load";
}
