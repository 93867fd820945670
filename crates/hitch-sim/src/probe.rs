//! Probes: plant-specific metrics, log channels, scene entities and divergence limits.
//!
//! A probe is stepped by the harness at every physics step with everything the run knows at
//! that instant ([`ProbeContext`]: the full plant state, actuation, environment, the
//! controller's estimate and its covariance, the controller's plant signals, the reference, the
//! command and the controller's diagnostics). It may
//!
//! - keep its own metrics and add them at the end ([`Probe::finish`]): swing angle of a load,
//!   link force, tether-coordinate errors, whatever a case tracks;
//! - register its own MCAP channels (JSON with JSON schemas) and write to them on log ticks,
//!   and add entities to the 3-D scene ([`ProbeLog`], [`crate::log::scene`]);
//! - stop the run as diverged with its own limits ([`Probe::limit`]).
//!
//! Probes compose as tuples (`(a, b)`), and `()` is the probe that does nothing: a simulation
//! without probes pays nothing for them.

use crate::SimError;
use crate::log::McapLog;
use crate::metrics::Metrics;
use hitch_core::{
    Actuation, Diagnostics, Environment, ErrorCovariance, Plant, RigidBodyState, VehicleCommand,
};
use serde::Serialize;

/// What a probe sees at one physics step (before the plant advances over `[t, t + dt]`).
#[derive(Debug)]
pub struct ProbeContext<'a, P: Plant, R, D> {
    /// Physics step index.
    pub k: u64,
    /// Time (s).
    pub t: f64,
    /// The plant.
    pub plant: &'a P,
    /// Its full true state.
    pub x: &'a P::State,
    /// The actuation applied over the step.
    pub u: &'a Actuation,
    /// The environment of the step.
    pub env: &'a Environment,
    /// The state the controller used at its last update (truth or estimate).
    pub estimate: &'a RigidBodyState,
    /// The estimator's error covariance at the last control update, when it keeps one.
    pub covariance: Option<&'a ErrorCovariance>,
    /// The plant signals the controller received at its last update.
    pub aux: &'a D,
    /// The reference of the last control update.
    pub reference: &'a R,
    /// The command of the last control update.
    pub command: &'a VehicleCommand,
    /// The controller's diagnostics after its last update (intermediate commands included).
    pub diagnostics: &'a Diagnostics,
    /// True when the controller ran at this step.
    pub control_tick: bool,
}

/// A probe's handle on the run's log: register channels, write messages, add scene entities.
pub struct ProbeLog<'a> {
    log: &'a mut McapLog,
}

/// A channel a probe registered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelId(u16);

impl<'a> ProbeLog<'a> {
    pub(crate) fn new(log: &'a mut McapLog) -> Self {
        Self { log }
    }

    /// Register a JSON channel on `topic` with a JSON schema titled `title` whose properties
    /// are `(name, JSON schema of the value)` pairs (see [`crate::log::schema`] for the common
    /// ones).
    pub fn channel(
        &mut self,
        topic: &str,
        title: &str,
        properties: &[(&str, &str)],
    ) -> Result<ChannelId, SimError> {
        self.log.add_json_channel(topic, title, properties).map(ChannelId)
    }

    /// Write `msg` (serialised as JSON) on `ch` at time `t`.
    pub fn write<T: Serialize>(&mut self, ch: ChannelId, t: f64, msg: &T) -> Result<(), SimError> {
        self.log.write_json_on(ch.0, t, msg)
    }

    /// Write a `world` → `child` transform on `/tf` at time `t` (a body beside the vehicle: a
    /// moving platform, a load).
    pub fn transform(
        &mut self,
        t: f64,
        child: &str,
        p: &nalgebra::Vector3<f64>,
        q: &nalgebra::UnitQuaternion<f64>,
    ) -> Result<(), SimError> {
        self.log.transform(t, child, p, q)
    }

    /// Add entities (built with [`crate::log::scene::Entity`]) to the 3-D scene at time `t`.
    pub fn scene(&mut self, t: f64, entities: Vec<crate::log::scene::Entity>) -> Result<(), SimError> {
        self.log.scene_entities(t, entities)
    }
}

/// The most samples a run reserves room for up front ([`Probe::reserve`], the harness's tracking
/// recorder): 2²⁰ control updates, 42 MB for the recorder's 40 bytes a sample. A longer run grows
/// its series as it goes.
pub const RESERVED_SAMPLES: usize = 1 << 20;

/// A per-step hook; see the module docs. `P` is the plant, `R` the controller's reference and
/// `D` the controller's plant-signal data.
pub trait Probe<P: Plant, R, D> {
    /// Register log channels (called once, only when the run writes a log).
    fn open(&mut self, log: &mut ProbeLog<'_>) -> Result<(), SimError> {
        let _ = log;
        Ok(())
    }
    /// Before the first step: the run will take at most `control_ticks` control updates (capped
    /// at [`RESERVED_SAMPLES`]), so that a probe recording at the control rate can allocate
    /// once.
    fn reserve(&mut self, control_ticks: usize) {
        let _ = control_ticks;
    }
    /// One physics step. `log` is given on log ticks.
    fn step(&mut self, c: &ProbeContext<'_, P, R, D>, log: Option<&mut ProbeLog<'_>>)
    -> Result<(), SimError>;
    /// After the plant advanced to `t`: a reason to stop the run as diverged, or `None`.
    fn limit(&mut self, t: f64, plant: &P, x: &P::State) -> Option<String> {
        let _ = (t, plant, x);
        None
    }
    /// At the end of the run (also after divergence or interruption): add metrics.
    fn finish(&mut self, t_end: f64, metrics: &mut Metrics) {
        let _ = (t_end, metrics);
    }
}

impl<P: Plant, R, D> Probe<P, R, D> for () {
    #[inline]
    fn step(&mut self, _: &ProbeContext<'_, P, R, D>, _: Option<&mut ProbeLog<'_>>) -> Result<(), SimError> {
        Ok(())
    }
}

impl<P: Plant, R, D, A: Probe<P, R, D>, B: Probe<P, R, D>> Probe<P, R, D> for (A, B) {
    fn open(&mut self, log: &mut ProbeLog<'_>) -> Result<(), SimError> {
        self.0.open(log)?;
        self.1.open(log)
    }
    fn reserve(&mut self, control_ticks: usize) {
        self.0.reserve(control_ticks);
        self.1.reserve(control_ticks);
    }
    #[inline]
    fn step(
        &mut self,
        c: &ProbeContext<'_, P, R, D>,
        mut log: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        self.0.step(c, log.as_deref_mut())?;
        self.1.step(c, log)
    }
    fn limit(&mut self, t: f64, plant: &P, x: &P::State) -> Option<String> {
        self.0.limit(t, plant, x).or_else(|| self.1.limit(t, plant, x))
    }
    fn finish(&mut self, t_end: f64, metrics: &mut Metrics) {
        self.0.finish(t_end, metrics);
        self.1.finish(t_end, metrics);
    }
}

/// Normalised estimation error squared at every control update ([`hitch_core::estimate::nees`]):
/// logged on `/nees` (`t`, `nees`, `nees_pos`), summarised as `nees_mean`,
/// `nees_pos_mean` (the 3-dof position block) and `nees_samples`. Needs an estimator that reports
/// its covariance; without one it records nothing.
#[derive(Debug, Clone, Default)]
pub struct NeesProbe {
    ch: Option<ChannelId>,
    /// `(t, NEES of the 9-dof error, NEES of the position block)` per control update.
    pub samples: Vec<(f64, f64, f64)>,
}

impl<P: Plant, R, D> Probe<P, R, D> for NeesProbe {
    fn open(&mut self, log: &mut ProbeLog<'_>) -> Result<(), SimError> {
        let n = crate::log::schema::NUM;
        self.ch = Some(log.channel("/nees", "hitch.Nees", &[("t", n), ("nees", n), ("nees_pos", n)])?);
        Ok(())
    }
    fn reserve(&mut self, control_ticks: usize) {
        self.samples.reserve(control_ticks);
    }
    fn step(
        &mut self,
        c: &ProbeContext<'_, P, R, D>,
        log: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        let (true, Some(cov)) = (c.control_tick, c.covariance) else { return Ok(()) };
        let Some((n, np)) = nees_pair(&c.plant.vehicle(c.x), c.estimate, cov) else { return Ok(()) };
        self.samples.push((c.t, n, np));
        if let (Some(l), Some(ch)) = (log, self.ch) {
            l.write(ch, c.t, &serde_json::json!({"t": c.t, "nees": n, "nees_pos": np}))?;
        }
        Ok(())
    }
    fn finish(&mut self, _t_end: f64, metrics: &mut Metrics) {
        let n = self.samples.len() as f64;
        let mean = |f: fn(&(f64, f64, f64)) -> f64| self.samples.iter().map(f).sum::<f64>() / n;
        metrics.insert("nees_samples", n);
        metrics.insert("nees_mean", if n > 0.0 { mean(|s| s.1) } else { f64::NAN });
        metrics.insert("nees_pos_mean", if n > 0.0 { mean(|s| s.2) } else { f64::NAN });
    }
}

/// NEES of the whole error and of its position block (`None` when `cov` is not positive definite).
pub fn nees_pair(truth: &RigidBodyState, est: &RigidBodyState, cov: &ErrorCovariance) -> Option<(f64, f64)> {
    let full = hitch_core::estimate::nees(truth, est, cov)?;
    let e = truth.p_w - est.p_w;
    let pp = cov.fixed_view::<3, 3>(0, 0).into_owned().cholesky()?;
    Some((full, e.dot(&pp.solve(&e))))
}
