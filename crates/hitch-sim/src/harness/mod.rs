//! The multi-rate fixed-step simulation loop.
//!
//! Every physics step of `dt`: disturbances give the environment, the feedback samples its
//! sensors when due, the aux sensors sample the plant signals when due, and every
//! `control_period` the reference source and then the controller run (command, aux samples and
//! reference are held in between: zero-order hold); probes see the step; the log writes every
//! `log_period`; the plant advances by one integrator step; plant events are applied and logged;
//! the divergence limits and the probes' limits are checked. Every period must be a whole number
//! of physics steps ([`crate::timing::steps_per_period`] checks it).
//!
//! - [`limits`]: divergence limits and reasons;
//! - [`integrator`]: RK4 (Munthe-Kaas, the default) and semi-implicit Euler;
//! - `run`: the loop itself, for one run ([`Simulation::run`]) or for four side by side with
//!   one batched integrator step for their plants ([`Simulation::run_lanes`], campaigns).

mod builder;
pub mod integrator;
pub mod limits;
mod run;

pub use builder::{Built, SimulationBuilder, WithAux};
pub use integrator::{Integrator, Rk4, SemiImplicitEuler};
pub use limits::{DivergenceLimits, DivergenceReason};

use crate::disturbance::Disturbances;
use crate::feedback::Truth;
use crate::metrics::{Metrics, TrackingRecorder};
use crate::signal_sensors::NoAux;
use hitch_core::{Fault, PlantEvent, RigidBodyState};
use nalgebra::Vector3;
use std::marker::PhantomData;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

pub use crate::reference::LoggableReference;
pub use crate::rng::SimRng;
pub use crate::timing::steps_per_period;

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Termination {
    /// Ran to the end.
    Completed,
    /// Stopped by the divergence check at time `t`.
    Diverged {
        /// Time (s).
        t: f64,
        /// Why.
        reason: DivergenceReason,
    },
    /// Stopped by the interrupt flag (Ctrl-C) at time `t`.
    Interrupted {
        /// Time (s).
        t: f64,
    },
}

impl Termination {
    /// Short kind for logs and reports.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::Diverged { .. } => "diverged",
            Self::Interrupted { .. } => "interrupted",
        }
    }
}

/// Rates, duration, seed and limits of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Physics step (s).
    pub dt: f64,
    /// Duration (s).
    pub duration: f64,
    /// Controller period (s), a multiple of `dt`.
    pub control_period: f64,
    /// Log period (s), a multiple of `dt`; `None`: no MCAP sampling (events and metrics only).
    pub log_period: Option<f64>,
    /// Period of the in-memory trace used for plots (s); `None`: no trace.
    pub trace_period: Option<f64>,
    /// RNG seed.
    pub seed: u64,
    /// Divergence limits.
    pub limits: DivergenceLimits,
    /// Largest number of physics steps a run may take: a guard against durations no one means
    /// (1e300 s would run until the disk fills). Default 1e8 (27.8 h at 1 kHz).
    pub max_steps: u64,
    /// Largest log a run may write, estimated before it starts (bytes). Default 8 GiB.
    pub max_log_bytes: u64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            duration: 10.0,
            control_period: 0.01,
            log_period: Some(0.02),
            trace_period: None,
            seed: 0,
            limits: DivergenceLimits::default(),
            max_steps: 100_000_000,
            max_log_bytes: 8 << 30,
        }
    }
}

/// One row of the in-memory trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceRow {
    /// Time (s).
    pub t: f64,
    /// True state.
    pub x: RigidBodyState,
    /// State the controller used.
    pub x_hat: RigidBodyState,
    /// Reference position (m); NaN when the reference fixes no vehicle position.
    pub p_ref: Vector3<f64>,
    /// The estimator's error covariance of `x_hat` ([`hitch_core::Estimator::covariance`]),
    /// when it keeps one: with `x` and `x_hat`, what a consistency (NEES) analysis needs.
    pub cov: Option<hitch_core::ErrorCovariance>,
}

/// What a run returns.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// How it ended.
    pub termination: Termination,
    /// Standard metrics ([`TrackingRecorder::summary`]), `sim_time_s`, and the probes' metrics.
    pub metrics: Metrics,
    /// The position-error samples (control rate).
    pub recorder: TrackingRecorder,
    /// Trace for plots (when a trace period is set).
    pub trace: Vec<TraceRow>,
    /// The controller's named diagnostic values at the trace's times (when a trace period is
    /// set), followed by the estimator's ([`hitch_core::Estimator::diagnostics`]):
    /// `(t, [(name, value)])`. The estimator's final values are also in `metrics`.
    pub diagnostics: Vec<(f64, Vec<(&'static str, f64)>)>,
    /// Plant events with their times.
    pub events: Vec<(f64, PlantEvent)>,
    /// Controller faults as they appeared, with their times.
    pub faults: Vec<(f64, Fault)>,
    /// Physics steps taken.
    pub steps: u64,
    /// Of those, the steps taken in one batched integrator step with other runs
    /// ([`Simulation::run_lanes`]); 0 for a run flown alone.
    pub lane_steps: u64,
    /// Wall-clock time of the loop.
    pub wall_time: Duration,
}

/// Settings of a simulation that do not depend on its component types.
pub(crate) struct Common {
    pub(crate) disturbances: Disturbances,
    pub(crate) config: SimConfig,
    pub(crate) log_path: Option<PathBuf>,
    pub(crate) vehicle_size: f64,
    pub(crate) interrupt: Option<Arc<AtomicBool>>,
    pub(crate) progress: Option<Box<dyn FnMut(f64)>>,
    /// The log's live mirror, handed to the log when the run opens it.
    pub(crate) live: Option<Box<dyn crate::log::live::LiveSink>>,
    /// Parameter changes asked while the run flies.
    pub(crate) parameters: Option<Box<dyn crate::operator::ParameterLink>>,
}

/// A configured simulation: plant, controller stack, reference source, feedback, aux sensors,
/// probes, disturbances and configuration. Build one with [`Simulation::builder`].
///
/// `X` is the inferred position of each of the controller's signals in the aux sensor list;
/// users never name it.
pub struct Simulation<P, C, T, F = Truth, A = NoAux, I = Rk4, Q = (), X = ()> {
    /// The plant.
    pub plant: P,
    /// The controller (stack).
    pub controller: C,
    /// The reference source (any [`hitch_core::Trajectory`], or a planner with state).
    pub reference: T,
    /// Where the controller's state comes from.
    pub feedback: F,
    /// The sensors that supply the controller's plant signals.
    pub aux: A,
    /// The probes.
    pub probes: Q,
    pub(crate) common: Common,
    pub(crate) control_every: u64,
    pub(crate) log_every: Option<u64>,
    pub(crate) trace_every: Option<u64>,
    pub(crate) n_steps: u64,
    pub(crate) _i: PhantomData<(I, X)>,
}

impl<P, C, T, F, A, I, Q, X> Simulation<P, C, T, F, A, I, Q, X> {
    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.common.config
    }
}

impl<P, C, T> Simulation<P, C, T> {
    /// Start building: plant, controller and reference; truth feedback, no aux sensors, no
    /// probes, RK4, no disturbances, [`SimConfig::default`].
    pub fn builder(plant: P, controller: C, reference: T) -> SimulationBuilder<P, C, T> {
        SimulationBuilder::new(plant, controller, reference)
    }
}

/// Rough size of one log sample of the standard channels (bytes), measured on the shipped
/// scenarios (about 2.6 kB); used to refuse runs whose log could not be meant.
pub(crate) const LOG_BYTES_PER_SAMPLE: u64 = 2600;
