//! The traits that glue hitch together: any controller runs on any plant.
//!
//! - [`Plant`]: a vehicle model. Its state lives on a [`Manifold`]; it exposes the common
//!   [`RigidBodyState`] view every controller understands, and the specific force an IMU feels.
//! - [`crate::Signal`] + [`crate::Provides`] ([`crate::signals`]): plant-specific measurements as
//!   capabilities. A plant with a tether provides a tether signal, one with a load a load signal.
//!   A controller names the signals it needs, so pairing it with the wrong plant is a compile
//!   error that names the controller, the signal and the plant.
//! - [`Controller`]: maps state + plant signals + reference to a command of some level, and
//!   reports [`Diagnostics`]. Layers compose because each level is its own type
//!   ([`crate::command`]).
//! - [`Sensor`] (and [`SensorOf`] for signal sensors), [`Estimator`], [`Trajectory`],
//!   [`DescribeVehicle`].

use crate::command::{Actuation, VehicleCommand};
use crate::error::ParamError;
use crate::frames::GRAVITY;
use crate::manifold::Manifold;
use crate::rotors::RotorLayout;
use crate::samples::{ImuSample, Measurement};
use crate::signals::{Signal, SignalSet};
use crate::state::RigidBodyState;
use crate::wrench::Wrench;
use nalgebra::{Matrix3, SMatrix, Vector3};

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

impl Environment {
    /// This environment with `w` added to its external wrench: how a plant built on another
    /// applies its attachment's pull through the inner plant's dynamics (and its IMU).
    #[must_use]
    pub fn with_wrench(&self, w: Wrench) -> Self {
        Self { ext: self.ext + w, ..*self }
    }
}

/// Something a plant reports about a discrete change of its state (a cable going slack, a tool
/// touching a surface), logged as an event by the harness, with named numeric payload values
/// (an impulse, a contact force) beside its kind and detail.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantEvent {
    /// Short machine-readable kind, e.g. `"cable_slack"`.
    pub kind: &'static str,
    /// Human-readable detail.
    pub detail: String,
    /// Named values, with the unit in the name by convention (`"impulse_Ns"`, `"force_N"`).
    pub payload: Vec<(&'static str, f64)>,
}

impl PlantEvent {
    /// An event of `kind` with `detail` and no payload.
    pub fn new(kind: &'static str, detail: impl Into<String>) -> Self {
        Self { kind, detail: detail.into(), payload: Vec::new() }
    }
    /// Add a named payload value.
    pub fn with(mut self, name: &'static str, value: f64) -> Self {
        self.payload.push((name, value));
        self
    }
    /// The payload value `name`, if present.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.payload.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
    }
}

/// A vehicle model.
///
/// Implement `derivative` (the vector field, with the actuation and environment held over the
/// step), `vehicle` (the rigid-body view controllers see) and `specific_force_b` (what an
/// accelerometer at the centre of mass reads). Hybrid plants also implement `handle_events`;
/// plants with constraints on their state implement `check_state`.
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

    /// Called after every physics step with the actuation and environment of that step: apply
    /// discrete transitions (impacts, slack/taut switches) to `x` and push one event per
    /// transition onto `events`. The default has none.
    fn handle_events(
        &self,
        t: f64,
        x: &mut Self::State,
        u: &Actuation,
        env: &Environment,
        events: &mut Vec<PlantEvent>,
    ) {
        let _ = (t, x, u, env, events);
    }

    /// The wrench the attachment applies to the vehicle at `x` under `u`: the force in the world
    /// frame at the centre of mass (N) and the torque about it in the body frame (N·m), the
    /// convention of [`Environment::ext`]. The harness logs it on `/attachment`, so a plant's
    /// pull on its vehicle (a tether's tension, a cable's, a tool's contact) can be plotted
    /// beside the disturbances of `/environment`. `None` (the default): nothing is attached, and
    /// the topic is absent.
    fn attachment_wrench(&self, t: f64, x: &Self::State, u: &Actuation, env: &Environment) -> Option<Wrench> {
        let _ = (t, x, u, env);
        None
    }

    /// Check a state before a run starts from it (a tool tip inside a surface, a cable longer
    /// than its length, a tether of zero length): an error names the quantity, its value and the
    /// valid range. The harness calls it on the initial state. The default accepts any finite
    /// state.
    fn check_state(&self, x: &Self::State) -> Result<(), ParamError> {
        if x.is_finite() {
            Ok(())
        } else {
            Err(ParamError::new("initial state", "not finite", "finite components"))
        }
    }
}

/// Mass, inertia, rotor layout and thrust limits of the vehicle a plant flies: what a generic
/// controller stack needs to be built for any plant without knowing its type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleDescription {
    /// Mass of the vehicle the thrust carries (kg), without attached loads.
    pub mass: f64,
    /// Inertia about the centre of mass, body frame (kg·m²).
    pub inertia: Matrix3<f64>,
    /// Rotor layout (positions, spin directions, torque coefficients).
    pub layout: RotorLayout,
    /// Smallest thrust per rotor (N).
    pub rotor_thrust_min: f64,
    /// Largest thrust per rotor (N).
    pub rotor_thrust_max: f64,
    /// A length that scales the vehicle in 3-D views (arm length, m).
    pub size: f64,
}

impl VehicleDescription {
    /// Largest collective thrust over weight under gravity `g`.
    pub fn thrust_to_weight(&self, g: f64) -> f64 {
        self.layout.len() as f64 * self.rotor_thrust_max / (self.mass * g)
    }
}

/// A plant that can describe the vehicle it flies; see [`VehicleDescription`].
pub trait DescribeVehicle {
    /// The vehicle's description.
    fn description(&self) -> VehicleDescription;
}

/// Named internal signals, faults and intermediate commands a controller reports for the log,
/// the probes and wrench observers; see [`Controller::diagnostics`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Diagnostics {
    /// Named internal signals (`"e_R_norm"`, `"integral_z"`), unit in the name by convention.
    pub values: Vec<(&'static str, f64)>,
    /// Error states now in force (a singular decoupling matrix, a saturated force loop).
    pub faults: Vec<Fault>,
    /// The command each upper layer of a stack produced in its last update, outermost first
    /// (the final output is the stack's own). A wrench observer reads the commanded wrench here.
    pub commands: Vec<VehicleCommand>,
}

impl Diagnostics {
    /// Clear everything (the harness reuses one buffer).
    pub fn clear(&mut self) {
        self.values.clear();
        self.faults.clear();
        self.commands.clear();
    }
    /// The value `name`, if reported.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.values.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
    }
}

/// An error state of a controller: its kind and what it means now.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// Machine-readable kind, e.g. `"singular_decoupling"`.
    pub kind: &'static str,
    /// Human-readable detail.
    pub detail: String,
}

/// A controller (or one layer of a controller stack).
///
/// `Reference` is what it tracks (a [`crate::FlatReference`] for position controllers, a command
/// of a higher level for lowering layers, or a plant-specific reference type); `Aux` names the
/// plant signals it needs (a [`SignalSet`]: `()` for generic controllers, a [`crate::Signal`], or
/// a tuple); `Output` is the command level it produces.
pub trait Controller {
    /// What it tracks.
    type Reference;
    /// The plant signals it needs; `()` for generic controllers.
    type Aux: SignalSet;
    /// The command level it produces.
    type Output;

    /// Compute the command at time `t` from the (estimated) vehicle state, the latest samples
    /// of its signals (each with the time it was taken) and the reference.
    fn update(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        aux: &<Self::Aux as SignalSet>::Data,
        r: &Self::Reference,
    ) -> Self::Output;

    /// [`Controller::update`] of [`crate::lanes::LANES`] controllers of this type at once, one
    /// run each (a campaign flying runs side by side): `out[l]` must be exactly what
    /// `ctrls[l].update(t[l], x[l], aux[l], r[l])` gives. The default updates each alone; a
    /// controller whose law is written over [`crate::lanes::Real`] may evaluate the four in
    /// lanes.
    fn update_lanes(
        ctrls: [&mut Self; crate::lanes::LANES],
        t: [f64; crate::lanes::LANES],
        x: [&RigidBodyState; crate::lanes::LANES],
        aux: [&<Self::Aux as SignalSet>::Data; crate::lanes::LANES],
        r: [&Self::Reference; crate::lanes::LANES],
    ) -> [Self::Output; crate::lanes::LANES]
    where
        Self: Sized,
    {
        let mut it = ctrls.into_iter().enumerate();
        std::array::from_fn(|_| {
            let (l, c) = it.next().expect("one controller per lane");
            c.update(t[l], x[l], aux[l], r[l])
        })
    }

    /// Clear internal state (integrators, filters) before a new run.
    fn reset(&mut self) {}

    /// The parameters a person may change while it flies (gains), with their values, named as
    /// the scenario file names them (`controller.kp[0]`). The default has none.
    fn parameters(&self, out: &mut Vec<(String, f64)>) {
        let _ = out;
    }

    /// Set the parameter `name` (one of [`Self::parameters`]) to `value`: `Ok(true)` when set,
    /// `Ok(false)` when this controller has no such parameter, an error naming the field, the
    /// value and the valid range when refused (the scenario file's checks). The default has
    /// none.
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<bool, crate::ParamError> {
        let _ = (name, value);
        Ok(false)
    }

    /// Report internal signals and faults after an update. The default reports nothing.
    fn diagnostics(&self, d: &mut Diagnostics) {
        let _ = d;
    }
}

/// What a sensor sees when it samples: the time, the plant, its true state, the actuation
/// being applied and the environment.
#[derive(Debug)]
pub struct SensorContext<'a, P: Plant> {
    /// Time (s).
    pub t: f64,
    /// The plant.
    pub plant: &'a P,
    /// Its true state.
    pub x: &'a P::State,
    /// The actuation being applied.
    pub u: &'a Actuation,
    /// The environment of the step.
    pub env: &'a Environment,
}

impl<P: Plant> Clone for SensorContext<'_, P> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<P: Plant> Copy for SensorContext<'_, P> {}

/// A sensor of plant `P`: samples the true state and returns a measurement, or `None` when it
/// has nothing at this instant (dropout, not yet arrived). Randomness only from `rng`.
pub trait Sensor<P: Plant> {
    /// What it measures.
    type Out;

    /// Sample at time `c.t`.
    fn sample<R: rand::Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, rng: &mut R) -> Option<Self::Out>;
}

/// A sensor that measures the plant signal [`SensorOf::Signal`]: what a controller that needs
/// that signal is fed by (a winch encoder for a tether length, a load cell for a line force).
pub trait SensorOf<P: Plant>: Sensor<P, Out = <Self::Signal as Signal>::Data> {
    /// The signal it measures.
    type Signal: Signal;
}

/// A state estimator: propagate with the IMU, correct with measurements.
pub trait Estimator {
    /// Propagate to `imu.t` with one IMU sample.
    fn predict(&mut self, imu: &ImuSample);
    /// Correct with one measurement.
    fn correct(&mut self, y: &Measurement);
    /// The current estimate of the vehicle's state.
    fn estimate(&self) -> RigidBodyState;
    /// Covariance of the estimate's error `[δp, δv, δθ]` (see [`crate::estimate::state_error`]
    /// for the convention), when the estimator keeps one. Used for consistency (NEES) checks.
    fn covariance(&self) -> Option<ErrorCovariance> {
        None
    }
    /// Whether the estimator trusts its estimate.
    fn health(&self) -> Health {
        Health::Ok
    }
    /// Named values the estimator keeps about itself (measurements fused and rejected, ...),
    /// appended to `out`. The harness records them beside the controller's diagnostics.
    fn diagnostics(&self, out: &mut Vec<(&'static str, f64)>) {
        let _ = out;
    }
}

/// Covariance of a rigid-body estimate's error `[δp (3), δv (3), δθ (3)]`.
pub type ErrorCovariance = SMatrix<f64, 9, 9>;

/// An estimator's own view of its estimate.
#[derive(Debug, Clone, PartialEq)]
pub enum Health {
    /// Nominal.
    Ok,
    /// Running on reduced information (an aiding sensor dropped out, a rejected measurement).
    Degraded(String),
    /// The estimate is not to be trusted (covariance not positive definite, a divergence).
    Failed(String),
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
    /// Whether `other` gives the same value, bit for bit, at every time (equal trajectories):
    /// runs flown side by side then evaluate one of them (`hitch-sim`'s `run_lanes`). `false`
    /// by default.
    fn same_as(&self, other: &Self) -> bool
    where
        Self: Sized,
    {
        let _ = other;
        false
    }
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

/// Compile-time check that plant `Self` provides every signal in `N`, which controller `C`
/// needs. The harness requires it when a simulation is built.
#[diagnostic::on_unimplemented(
    message = "the controller `{C}` needs the signal(s) `{N}`, which the plant `{Self}` does not provide",
    label = "this plant lacks a signal the controller needs",
    note = "a plant provides a signal by implementing `Provides<Signal>`; fly this controller on a plant that has its signals, or use a generic controller"
)]
pub trait ProvidesAll<N, C> {}

impl<P, C> ProvidesAll<(), C> for P {}
impl<P: Provides<S>, S: Signal, C> ProvidesAll<S, C> for P {}
impl<P, C, A, B> ProvidesAll<(A, B), C> for P where P: ProvidesAll<A, C> + ProvidesAll<B, C> {}
impl<P, C, A, B, D> ProvidesAll<(A, B, D), C> for P where
    P: ProvidesAll<A, C> + ProvidesAll<B, C> + ProvidesAll<D, C>
{
}
impl<P, C, A, B, D, E> ProvidesAll<(A, B, D, E), C> for P where
    P: ProvidesAll<A, C> + ProvidesAll<B, C> + ProvidesAll<D, C> + ProvidesAll<E, C>
{
}
