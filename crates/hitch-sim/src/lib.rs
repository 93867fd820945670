//! # hitch-sim
//!
//! The simulation harness of hitch. It composes a plant, a controller stack, a reference, the
//! controller's feedback (truth or an estimator fed by sensors), an auxiliary sensor for
//! plant-specific signals, and disturbances, and runs them at their own rates:
//!
//! - [`harness`]: the multi-rate fixed-step loop, divergence detection, interruption;
//! - [`mod@reference`]: what the controller follows — any trajectory, or a source with state that
//!   replans in the loop from the estimate;
//! - [`signal_sensors`]: the plant-signal sensors a controller needs, each at its own rate, with sample ages;
//! - [`probe`]: plant-specific metrics, log channels, scene entities and divergence limits;
//! - [`tracking`]: what a case scores — vehicle position by default, or any [`tracking::Tracked`]
//!   output (a load's position, tether coordinates, a force) against the controller's own
//!   reference type;
//! - [`sensors`]: ideal state, IMU (noise densities, bias random walk, lever arm), motion
//!   capture (noise, latency), GNSS, compass, [`sensors::TruthSignal`] for any plant signal;
//! - [`feedback`]: truth, noisy truth, [`feedback::Estimated`] (IMU + mocap) or [`feedback::Aided`] (IMU +
//!   any aiding sensors with their own rates, latencies and dropouts);
//! - [`rng`]: one seeded random stream per component; [`timing`]: periods in physics steps;
//! - [`disturbance`]: steady wind, Dryden gusts, external force profiles;
//! - [`metrics`]: RMS / max / percentile position error, settling time, overshoot;
//! - [`log`]: MCAP logs with Foxglove schemas;
//!
//! The harness knows no plant family: plants, controllers and estimators come in through
//! `hitch-core`'s traits. The layers above it are their own crates: `hitch-scenario` (scenario
//! files, the registry of plant families, hitch's five families with their sensors and probes)
//! and `hitch-campaign` (a scenario flown many times on all cores).
//!
//! ```
//! use hitch_control::prelude::*;
//! use hitch_dynamics::{Multirotor, params};
//! use hitch_sim::harness::{Simulation, SimConfig};
//! use hitch_trajectory::Hover;
//! use nalgebra::Vector3;
//!
//! let quad = Multirotor::new(params::generic_1kg()).unwrap();
//! let p = quad.params().clone();
//! let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
//! let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
//! let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
//! let target = Vector3::new(0.0, 0.0, 1.0);
//! let x0 = quad.hover_state(Vector3::new(0.3, 0.0, 0.8));
//! let mut sim = Simulation::builder(quad, stack, Hover { p: target, yaw: 0.0 })
//!     .config(SimConfig { duration: 5.0, log_period: None, ..SimConfig::default() })
//!     .build()
//!     .unwrap();
//! let out = sim.run(x0).unwrap();
//! assert!(out.recorder.rms_after(4.0) < 1e-3); // settled on the target
//! ```

pub mod disturbance;
pub mod feedback;
pub mod harness;
pub mod log;
pub mod metrics;
pub mod operator;
pub mod probe;
pub mod reference;
pub mod rng;
pub mod sensors;
pub mod serde_units;
pub mod signal_sensors;
pub mod timing;
pub mod tracking;

pub use harness::{RunResult, SimConfig, Simulation, Termination};

/// Errors of the harness, and of the scenario loader and campaigns built on it.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A parameter outside its range.
    #[error(transparent)]
    Param(#[from] hitch_core::ParamError),
    /// A period that is not a whole number of physics steps.
    #[error(
        "invalid `{field}` = {period} s: must be a positive whole multiple of the physics step dt = {dt} s"
    )]
    Rate {
        /// Field name.
        field: String,
        /// The period (s).
        period: f64,
        /// The physics step (s).
        dt: f64,
    },
    /// A scenario file that cannot be read or parsed.
    #[error("{0}")]
    Scenario(String),
    /// A component failed (a planner, a solver), with the underlying error as its source.
    #[error("{context}: {source}")]
    Component {
        /// What failed (`reference`, `planner`).
        context: String,
        /// The underlying error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A plant kind or controller the registry does not have, or a controller that does not
    /// fit the plant.
    #[error(transparent)]
    Registry(Box<RegistryMiss>),
    /// A file-system error.
    #[error("i/o: {0}")]
    Io(String),
    /// Writing the log failed.
    #[error("log: {0}")]
    Log(String),
}

/// What a scenario asked of the registry (`hitch_scenario::Registry`) that it does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RegistryMiss {
    /// A `plant.kind` no registered family has.
    #[error("unknown plant.kind {kind:?}: the registered kinds are {known:?}{}", closest.as_ref().map(|c| format!(" (did you mean {c:?}?)")).unwrap_or_default())]
    UnknownKind {
        /// The kind in the file.
        kind: String,
        /// The registered kinds.
        known: Vec<String>,
        /// The closest registered kind.
        closest: Option<String>,
    },
    /// A controller that no family or generic stack knows.
    #[error("unknown controller.type {controller:?}{}; on the {kind} plant it may be one of {fitting:?}", closest.as_ref().map(|c| format!(" (did you mean {c:?}?)")).unwrap_or_default())]
    UnknownController {
        /// The controller in the file.
        controller: String,
        /// The plant kind.
        kind: String,
        /// The controllers that fit the plant.
        fitting: Vec<String>,
        /// The closest known controller.
        closest: Option<String>,
    },
    /// A controller the plant cannot fly: it lacks signals the controller needs.
    #[error(
        "controller.type {controller:?} (the {owner} plant's) does not fit the {kind} plant: {}; the controllers that fit it are {fitting:?}",
        why_unfit(.missing, .kind)
    )]
    UnfitController {
        /// The controller in the file.
        controller: String,
        /// The family that offers it (`generic` for a generic stack).
        owner: String,
        /// The plant kind.
        kind: String,
        /// The signals the controller needs and the plant lacks.
        missing: Vec<String>,
        /// The controllers that fit the plant.
        fitting: Vec<String>,
    },
}

impl From<RegistryMiss> for SimError {
    fn from(m: RegistryMiss) -> Self {
        SimError::Registry(Box::new(m))
    }
}

fn why_unfit(missing: &[String], kind: &str) -> String {
    if missing.is_empty() {
        format!("the {kind} family does not build it")
    } else {
        format!("it needs the signals {missing:?}, which the {kind} plant does not provide")
    }
}
