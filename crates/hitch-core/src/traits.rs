//! The traits that glue hitch together: any controller runs on any plant.
//!
//! - [`Plant`]: a vehicle model. Its state lives on a [`Manifold`]; it exposes the common
//!   [`RigidBodyState`] view every controller understands, and the specific force an IMU feels.
//! - [`Signal`] + [`Provides`]: plant-specific measurements as capabilities. A plant with a
//!   tether provides a tether signal, one with a load a load signal. A sensor or controller that
//!   needs a signal bounds on `Provides<S>`, so pairing it with the wrong plant is a compile error.
//! - [`Controller`]: maps state + auxiliary measurements + reference to a command of some level.
//!   Layers compose because each level is its own type ([`crate::command`]).
//! - [`Sensor`], [`Estimator`], [`Trajectory`].

use crate::command::Actuation;
use crate::frames::GRAVITY;
use crate::manifold::Manifold;
use crate::samples::{ImuSample, Measurement};
use crate::state::RigidBodyState;
use crate::wrench::Wrench;
use nalgebra::Vector3;

/// The exogenous inputs a plant sees during one physics step (held constant over the step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// Gravitational acceleration (m/s², positive): gravity is `−g e₃`.
    pub gravity: f64,
    /// Wind velocity at the vehicle, world frame (m/s).
    pub wind_w: Vector3<f64>,
    /// External disturbance wrench: force in the world frame (N), torque in the body frame about
    /// the centre of mass (N·m).
    pub ext: Wrench,
}

impl Default for Environment {
    fn default() -> Self {
        Self { gravity: GRAVITY, wind_w: Vector3::zeros(), ext: Wrench::default() }
    }
}

/// Something a plant reports about a discrete change of its state (a cable going slack, a tool
/// touching a surface), logged as an event by the harness.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantEvent {
    /// Short machine-readable kind, e.g. `"cable_slack"`.
    pub kind: &'static str,
    /// Human-readable detail.
    pub detail: String,
}

/// A vehicle model.
///
/// Implement `derivative` (the vector field, with the actuation and environment held over the
/// step), `vehicle` (the rigid-body view controllers see) and `specific_force_b` (what an
/// accelerometer at the centre of mass reads). Hybrid plants also implement `handle_events`.
pub trait Plant {
    /// The full state (vehicle plus whatever the plant adds: rotor speeds, cable, tool, ...).
    type State: Manifold;

    /// Time derivative of the state, as a tangent vector at `x`.
    fn derivative(
        &self,
        t: f64,
        x: &Self::State,
        u: &Actuation,
        env: &Environment,
    ) -> <Self::State as Manifold>::Tangent;

    /// The vehicle's rigid-body state: the view every controller understands.
    fn vehicle(&self, x: &Self::State) -> RigidBodyState;

    /// Specific force at the centre of mass in the body frame, `Rᵀ(a − g)` (m/s²).
    fn specific_force_b(&self, t: f64, x: &Self::State, u: &Actuation, env: &Environment) -> Vector3<f64>;

    /// Called after every physics step: apply discrete transitions (impacts, slack/taut switches)
    /// and report them. The default has none.
    fn handle_events(&self, t: f64, x: &mut Self::State) -> Option<PlantEvent> {
        let _ = (t, x);
        None
    }
}

/// A kind of plant-specific measurement: a marker type naming the signal and its data.
pub trait Signal {
    /// What the signal carries.
    type Data: Clone;
    /// Name used in logs and error messages.
    const NAME: &'static str;
}

/// A plant that provides the signal `S` (its true value; sensors add noise and delay).
#[diagnostic::on_unimplemented(
    message = "the plant `{Self}` does not provide the signal `{S}`",
    label = "this plant has no `{S}` to measure",
    note = "a sensor or controller that needs `{S}` only works with plants that implement `Provides<{S}>`; use a generic controller, or a plant that has this signal"
)]
pub trait Provides<S: Signal>: Plant {
    /// The true value of the signal in state `x`.
    fn signal(&self, t: f64, x: &Self::State) -> S::Data;
}

/// A controller (or one layer of a controller stack).
///
/// `Reference` is what it tracks (a [`crate::FlatReference`] for position controllers, a command
/// of a higher level for lowering layers); `Aux` is the plant-specific measurement it needs (`()`
/// for generic controllers); `Output` is the command level it produces.
pub trait Controller {
    /// What it tracks.
    type Reference;
    /// Plant-specific measurements it needs; `()` for generic controllers.
    type Aux;
    /// The command level it produces.
    type Output;

    /// Compute the command at time `t` from the (estimated) vehicle state.
    fn update(&mut self, t: f64, x: &RigidBodyState, aux: &Self::Aux, r: &Self::Reference) -> Self::Output;

    /// Clear internal state (integrators, filters) before a new run.
    fn reset(&mut self) {}
}

/// A sensor of plant `P`: samples the true state and returns a measurement, or `None` when it
/// has nothing at this instant (dropout, not yet arrived). Randomness only from `rng`.
pub trait Sensor<P: Plant> {
    /// What it measures.
    type Out;

    /// Sample at time `t`.
    fn sample<R: rand::Rng + ?Sized>(
        &mut self,
        t: f64,
        plant: &P,
        x: &P::State,
        u: &Actuation,
        env: &Environment,
        rng: &mut R,
    ) -> Option<Self::Out>;
}

/// A state estimator: propagate with the IMU, correct with measurements.
pub trait Estimator {
    /// Propagate to `imu.t` with one IMU sample.
    fn predict(&mut self, imu: &ImuSample);
    /// Correct with one measurement.
    fn correct(&mut self, y: &Measurement);
    /// The current estimate of the vehicle's state.
    fn estimate(&self) -> RigidBodyState;
}

/// Something evaluated along time: a reference trajectory, a platform's motion, a force profile.
pub trait Trajectory {
    /// What it gives at each time.
    type Output;
    /// Value at time `t` (s). Before the start it holds the initial value, after the end the
    /// final one.
    fn eval(&self, t: f64) -> Self::Output;
    /// Duration (s); `f64::INFINITY` for trajectories without an end.
    fn duration(&self) -> f64;
}
