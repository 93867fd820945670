//! The multi-rate fixed-step simulation loop.
//!
//! Every physics step of `dt`: disturbances give the environment, the feedback samples its
//! sensors when due, the controller runs every `control_period` (its command and auxiliary
//! measurement are held in between: zero-order hold), the log writes every `log_period`, the
//! plant advances by one integrator step, plant events are applied, and divergence is checked.
//! Every period must be a whole number of physics steps; [`steps_per_period`] checks it.

use crate::SimError;
use crate::disturbance::Disturbances;
use crate::feedback::{Feedback, StepContext, Truth};
use crate::log::LogSample;
use crate::log::McapLog;
use crate::metrics::{Metrics, TrackingRecorder};
use crate::sensors::NoAux;
use hitch_core::integrate::{rk4_step, semi_implicit_euler_step};
use hitch_core::so3::tilt;
use hitch_core::{
    Actuation, Controller, Environment, FlatReference, Manifold, Plant, PlantEvent, RigidBodyState,
    SecondOrderState, Sensor, Trajectory, VehicleCommand,
};
use nalgebra::Vector3;
use rand::SeedableRng;
use std::marker::PhantomData;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The RNG of a run: ChaCha8, seeded from the scenario, so runs are reproducible bit for bit
/// across platforms and `rand` versions.
pub type SimRng = rand_chacha::ChaCha8Rng;

/// How many physics steps of `dt` make `period`; an error naming `field` unless the period is a
/// positive whole multiple of `dt` (to 1e-9 relative).
pub fn steps_per_period(field: &str, period: f64, dt: f64) -> Result<u64, SimError> {
    if !(period.is_finite() && period > 0.0) {
        return Err(SimError::Rate { field: field.into(), period, dt });
    }
    let n = (period / dt).round();
    if n < 1.0 || ((n * dt) - period).abs() > 1e-9 * period.max(dt) {
        return Err(SimError::Rate { field: field.into(), period, dt });
    }
    Ok(n as u64)
}

/// A fixed-step integration scheme usable by the harness.
pub trait Integrator<X: Manifold> {
    /// One step of `h` from `(t, x)` along `f`.
    fn step<F: FnMut(f64, &X) -> X::Tangent>(t: f64, x: &X, h: f64, f: F) -> X;
}

/// RK4 (Munthe-Kaas), the default: 4th order on the manifold.
#[derive(Debug, Clone, Copy, Default)]
pub struct Rk4;
impl<X: Manifold> Integrator<X> for Rk4 {
    #[inline]
    fn step<F: FnMut(f64, &X) -> X::Tangent>(t: f64, x: &X, h: f64, f: F) -> X {
        rk4_step(t, x, h, f)
    }
}

/// Semi-implicit Euler, for comparison (needs a [`SecondOrderState`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct SemiImplicitEuler;
impl<X: SecondOrderState> Integrator<X> for SemiImplicitEuler {
    #[inline]
    fn step<F: FnMut(f64, &X) -> X::Tangent>(t: f64, x: &X, h: f64, f: F) -> X {
        semi_implicit_euler_step(t, x, h, f)
    }
}

/// Limits beyond which a run is declared diverged and stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits {
    /// Largest speed (m/s).
    pub max_speed: f64,
    /// Largest tilt of the body z axis from vertical (rad).
    pub max_tilt: f64,
    /// Ground height (m): going below it is an impact. `None`: no ground.
    pub ground_z: Option<f64>,
    /// Largest distance from the reference (m).
    pub max_pos_err: f64,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        Self { max_speed: 50.0, max_tilt: 80f64.to_radians(), ground_z: None, max_pos_err: 20.0 }
    }
}

/// Why a run was declared diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DivergenceReason {
    /// A state component became NaN or infinite.
    NonFinite,
    /// Speed above the limit.
    OverSpeed {
        /// Speed (m/s).
        speed: f64,
        /// Limit (m/s).
        limit: f64,
    },
    /// Tilt above the limit.
    OverTilt {
        /// Tilt (rad).
        tilt: f64,
        /// Limit (rad).
        limit: f64,
    },
    /// Below the ground.
    GroundImpact {
        /// Height (m).
        z: f64,
        /// Ground (m).
        ground: f64,
    },
    /// Too far from the reference.
    PositionError {
        /// Distance (m).
        err: f64,
        /// Limit (m).
        limit: f64,
    },
}

impl std::fmt::Display for DivergenceReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NonFinite => write!(f, "non-finite state"),
            Self::OverSpeed { speed, limit } => write!(f, "over-speed: {speed:.2} m/s > {limit} m/s"),
            Self::OverTilt { tilt, limit } => {
                write!(f, "over-tilt: {:.1} deg > {:.1} deg", tilt.to_degrees(), limit.to_degrees())
            }
            Self::GroundImpact { z, ground } => write!(f, "ground impact: z = {z:.3} m < {ground} m"),
            Self::PositionError { err, limit } => write!(f, "position error {err:.2} m > {limit} m"),
        }
    }
}

impl DivergenceLimits {
    /// Check a state against the limits.
    pub fn check(&self, x: &RigidBodyState, finite: bool, p_ref: &Vector3<f64>) -> Option<DivergenceReason> {
        self.check_with_cos(x, finite, p_ref, self.max_tilt.cos())
    }

    /// [`DivergenceLimits::check`] with `cos(max_tilt)` computed once by the caller (hot path).
    #[inline]
    fn check_with_cos(
        &self,
        x: &RigidBodyState,
        finite: bool,
        p_ref: &Vector3<f64>,
        cos_max_tilt: f64,
    ) -> Option<DivergenceReason> {
        if !finite {
            return Some(DivergenceReason::NonFinite);
        }
        let speed = x.v_w.norm();
        if speed > self.max_speed {
            return Some(DivergenceReason::OverSpeed { speed, limit: self.max_speed });
        }
        // cos(tilt) = R₃₃ = 1 − 2(q_x² + q_y²): compare without an acos on every step.
        let q = x.q_wb.quaternion();
        let r33 = 1.0 - 2.0 * (q.i * q.i + q.j * q.j);
        if r33 < cos_max_tilt {
            return Some(DivergenceReason::OverTilt { tilt: tilt(&x.q_wb), limit: self.max_tilt });
        }
        if let Some(g) = self.ground_z
            && x.p_w.z < g
        {
            return Some(DivergenceReason::GroundImpact { z: x.p_w.z, ground: g });
        }
        let err = (x.p_w - p_ref).norm();
        if err > self.max_pos_err {
            return Some(DivergenceReason::PositionError { err, limit: self.max_pos_err });
        }
        None
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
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
        }
    }
}

/// A reference the harness can log and score: its flat form (position and derivatives).
pub trait LoggableReference {
    /// The reference as flat outputs (position to snap, yaw).
    fn flat(&self) -> FlatReference;
}
impl LoggableReference for FlatReference {
    fn flat(&self) -> FlatReference {
        *self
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
    /// Reference position (m).
    pub p_ref: Vector3<f64>,
}

/// What a run returns.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// How it ended.
    pub termination: Termination,
    /// Standard metrics ([`TrackingRecorder::summary`]) plus `sim_time_s`.
    pub metrics: Metrics,
    /// The position-error samples (control rate).
    pub recorder: TrackingRecorder,
    /// Trace for plots (when a trace period is set).
    pub trace: Vec<TraceRow>,
    /// Plant events with their times.
    pub events: Vec<(f64, PlantEvent)>,
    /// Physics steps taken.
    pub steps: u64,
    /// Wall-clock time of the loop.
    pub wall_time: Duration,
}

/// Settings of a simulation that do not depend on its component types.
struct Common {
    disturbances: Disturbances,
    config: SimConfig,
    log_path: Option<PathBuf>,
    vehicle_size: f64,
    interrupt: Option<Arc<AtomicBool>>,
    progress: Option<Box<dyn FnMut(f64)>>,
}

/// Builder of a [`Simulation`]; see [`Simulation::builder`].
pub struct SimulationBuilder<P, C, T, F = Truth, A = NoAux, I = Rk4> {
    plant: P,
    controller: C,
    reference: T,
    feedback: F,
    aux: A,
    common: Common,
    _i: PhantomData<I>,
}

/// A configured simulation: plant, controller stack, reference, feedback, auxiliary sensor,
/// disturbances and configuration. Build one with [`Simulation::builder`].
pub struct Simulation<P, C, T, F = Truth, A = NoAux, I = Rk4> {
    /// The plant.
    pub plant: P,
    /// The controller (stack).
    pub controller: C,
    /// The reference trajectory.
    pub reference: T,
    /// Where the controller's state comes from.
    pub feedback: F,
    /// The sensor that supplies the controller's auxiliary measurement.
    pub aux: A,
    common: Common,
    control_every: u64,
    log_every: Option<u64>,
    trace_every: Option<u64>,
    _i: PhantomData<I>,
}

impl<P, C, T> Simulation<P, C, T> {
    /// Start building: plant, controller and reference; truth feedback, no auxiliary sensor,
    /// RK4, no disturbances, [`SimConfig::default`].
    pub fn builder(plant: P, controller: C, reference: T) -> SimulationBuilder<P, C, T> {
        SimulationBuilder {
            plant,
            controller,
            reference,
            feedback: Truth::default(),
            aux: NoAux,
            common: Common {
                disturbances: Disturbances::default(),
                config: SimConfig::default(),
                log_path: None,
                vehicle_size: 0.2,
                interrupt: None,
                progress: None,
            },
            _i: PhantomData,
        }
    }
}

impl<P, C, T, F, A, I> SimulationBuilder<P, C, T, F, A, I> {
    /// Use `feedback` for the controller's state (default: [`Truth`]).
    pub fn feedback<F2>(self, feedback: F2) -> SimulationBuilder<P, C, T, F2, A, I> {
        let Self { plant, controller, reference, aux, common, .. } = self;
        SimulationBuilder { plant, controller, reference, feedback, aux, common, _i: PhantomData }
    }
    /// Use `aux` as the source of the controller's auxiliary measurement, sampled at the
    /// control rate (default: [`NoAux`]).
    pub fn aux<A2>(self, aux: A2) -> SimulationBuilder<P, C, T, F, A2, I>
    where
        P: Plant,
        A2: Sensor<P>,
    {
        let Self { plant, controller, reference, feedback, common, .. } = self;
        SimulationBuilder { plant, controller, reference, feedback, aux, common, _i: PhantomData }
    }
    /// Integrate with scheme `I2` (default: [`Rk4`]).
    pub fn integrator<I2>(self) -> SimulationBuilder<P, C, T, F, A, I2> {
        let Self { plant, controller, reference, feedback, aux, common, .. } = self;
        SimulationBuilder { plant, controller, reference, feedback, aux, common, _i: PhantomData }
    }
    /// Set the disturbances.
    pub fn disturbances(mut self, d: Disturbances) -> Self {
        self.common.disturbances = d;
        self
    }
    /// Set the configuration.
    pub fn config(mut self, c: SimConfig) -> Self {
        self.common.config = c;
        self
    }
    /// Write an MCAP log to `path`; `vehicle_size` (m, e.g. the arm length) scales the 3-D view.
    pub fn log_to(mut self, path: impl Into<PathBuf>, vehicle_size: f64) -> Self {
        self.common.log_path = Some(path.into());
        self.common.vehicle_size = vehicle_size;
        self
    }
    /// Stop cleanly when `flag` becomes true (e.g. set by a Ctrl-C handler).
    pub fn interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.common.interrupt = Some(flag);
        self
    }
    /// Call `f(fraction_done)` about every 1 % of the run.
    pub fn progress(mut self, f: impl FnMut(f64) + 'static) -> Self {
        self.common.progress = Some(Box::new(f));
        self
    }

    /// Check the rates against the physics step and build.
    pub fn build(self) -> Result<Simulation<P, C, T, F, A, I>, SimError>
    where
        P: Plant,
        F: Feedback<P>,
        C: Controller,
        A: Sensor<P, Out = C::Aux>,
    {
        let Self { plant, controller, reference, mut feedback, aux, common, .. } = self;
        let c = &common.config;
        if !(c.dt.is_finite() && c.dt > 0.0) {
            return Err(SimError::Param(hitch_core::ParamError::new("dt", c.dt, "a finite number > 0 (s)")));
        }
        if !(c.duration.is_finite() && c.duration > 0.0) {
            return Err(SimError::Param(hitch_core::ParamError::new(
                "duration",
                c.duration,
                "a finite number > 0 (s)",
            )));
        }
        let control_every = steps_per_period("control_period", c.control_period, c.dt)?;
        let log_every = c.log_period.map(|p| steps_per_period("log_period", p, c.dt)).transpose()?;
        let trace_every = c.trace_period.map(|p| steps_per_period("trace_period", p, c.dt)).transpose()?;
        feedback.bind(c.dt)?;
        Ok(Simulation {
            plant,
            controller,
            reference,
            feedback,
            aux,
            common,
            control_every,
            log_every,
            trace_every,
            _i: PhantomData,
        })
    }
}

impl<P, C, T, F, A, I> Simulation<P, C, T, F, A, I>
where
    P: Plant,
    C: Controller,
    C::Output: Into<Actuation> + Into<VehicleCommand> + Copy,
    C::Aux: Default,
    C::Reference: LoggableReference,
    T: Trajectory<Output = C::Reference>,
    F: Feedback<P>,
    A: Sensor<P, Out = C::Aux>,
    I: Integrator<P::State>,
{
    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.common.config
    }

    /// Run from `x0` to the end (or until divergence or interruption).
    ///
    /// With a log path, the MCAP file is written as the run goes and finished in every case:
    /// completion, divergence, interruption, an error (the writer finishes on drop).
    pub fn run(&mut self, x0: P::State) -> Result<RunResult, SimError> {
        let cfg = self.common.config;
        let dt = cfg.dt;
        let n_steps = (cfg.duration / dt).round() as u64;
        let mut rng = SimRng::seed_from_u64(cfg.seed);
        let mut log = match &self.common.log_path {
            Some(p) => Some(McapLog::create(p, self.common.vehicle_size)?),
            None => None,
        };
        if let Some(l) = log.as_mut() {
            l.event(0.0, "start", &format!("seed {} dt {} s duration {} s", cfg.seed, dt, cfg.duration))?;
            let n = 400usize;
            let horizon = self.reference.duration().min(cfg.duration);
            let pts: Vec<Vector3<f64>> =
                (0..=n).map(|i| self.reference.eval(horizon * i as f64 / n as f64).flat().p).collect();
            l.log_path(0.0, &pts)?;
        }
        self.controller.reset();
        let mut x = x0;
        let mut u = Actuation::default();
        let mut cmd: Option<VehicleCommand> = None;
        let mut aux = C::Aux::default();
        let mut recorder = TrackingRecorder::default();
        let mut trace = Vec::new();
        let mut events = Vec::new();
        let mut termination = Termination::Completed;
        let mut next_progress = 0u64;
        let progress_step = (n_steps / 100).max(1);
        let start = Instant::now();
        let mut k = 0u64;
        let mut env = Environment::default();
        let mut p_ref = self.plant.vehicle(&x).p_w;
        let cos_max_tilt = cfg.limits.max_tilt.cos();
        while k < n_steps {
            let t = k as f64 * dt;
            let body = self.plant.vehicle(&x);
            env = self.common.disturbances.environment(t, dt, &body, &mut rng);
            self.feedback
                .on_step(&StepContext { k, t, plant: &self.plant, x: &x, u: &u, env: &env }, &mut rng);
            let control_tick = k.is_multiple_of(self.control_every);
            let log_tick = self.log_every.is_some_and(|n| k.is_multiple_of(n));
            let trace_tick = self.trace_every.is_some_and(|n| k.is_multiple_of(n));
            if control_tick || log_tick || trace_tick {
                let r = self.reference.eval(t);
                let fr = r.flat();
                p_ref = fr.p;
                let x_hat = self.feedback.state();
                if control_tick {
                    if let Some(a) = self.aux.sample(t, &self.plant, &x, &u, &env, &mut rng) {
                        aux = a;
                    }
                    let out = self.controller.update(t, &x_hat, &aux, &r);
                    u = out.into();
                    cmd = Some(out.into());
                    recorder.record(t, &body.p_w, &fr.p, &body.v_w);
                }
                if trace_tick {
                    trace.push(TraceRow { t, x: body, x_hat, p_ref: fr.p });
                }
                if let (true, Some(l)) = (log_tick, log.as_mut()) {
                    let sf = self.plant.specific_force_b(t, &x, &u, &env).z;
                    let est = if self.feedback.is_estimate() { Some(&x_hat) } else { None };
                    l.log_step(&LogSample {
                        t,
                        x: &body,
                        estimate: est,
                        reference: &fr,
                        command: cmd.as_ref(),
                        env: &env,
                        thrust_acc: sf,
                    })?;
                }
            }
            let plant = &self.plant;
            x = I::step(t, &x, dt, |tt, s| plant.derivative(tt, s, &u, &env));
            k += 1;
            let t1 = k as f64 * dt;
            if let Some(ev) = plant.handle_events(t1, &mut x) {
                if let Some(l) = log.as_mut() {
                    l.event(t1, ev.kind, &ev.detail)?;
                }
                events.push((t1, ev));
            }
            let b1 = plant.vehicle(&x);
            if let Some(reason) = cfg.limits.check_with_cos(&b1, x.is_finite(), &p_ref, cos_max_tilt) {
                termination = Termination::Diverged { t: t1, reason };
                break;
            }
            if self.common.interrupt.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
                termination = Termination::Interrupted { t: t1 };
                break;
            }
            if k >= next_progress {
                if let Some(p) = self.common.progress.as_mut() {
                    p(k as f64 / n_steps as f64);
                }
                next_progress += progress_step;
            }
        }
        let wall_time = start.elapsed();
        let t_end = k as f64 * dt;
        let mut metrics = recorder.summary();
        metrics.insert("sim_time_s", t_end);
        if let Some(mut l) = log.take() {
            // Log the final state so the file ends where the run ended.
            let body = self.plant.vehicle(&x);
            if body.p_w.iter().all(|v| v.is_finite()) {
                let fr = self.reference.eval(t_end).flat();
                let sample = LogSample {
                    t: t_end,
                    x: &body,
                    estimate: None,
                    reference: &fr,
                    command: cmd.as_ref(),
                    env: &env,
                    thrust_acc: 0.0,
                };
                l.log_step(&sample)?;
            }
            let detail = match termination {
                Termination::Completed => "ran to the end".to_string(),
                Termination::Diverged { reason, .. } => reason.to_string(),
                Termination::Interrupted { .. } => "interrupted".to_string(),
            };
            l.event(t_end, termination.kind(), &detail)?;
            l.metrics(t_end, &metrics)?;
            l.finish()?;
        }
        Ok(RunResult { termination, metrics, recorder, trace, events, steps: k, wall_time })
    }
}
