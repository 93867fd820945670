//! Runs built and ready to fly, alone or side by side: what a campaign asks of a scenario.
//!
//! [`crate::Scenario::prepare`] builds a run's whole simulation (plant, controller stack, feedback,
//! reference) without flying it. A [`PreparedRun`] then flies alone ([`PreparedRun::run`]) or
//! beside [`LANES`]` − 1` others ([`PreparedRun::run_beside`]): when all of them are the same
//! kind of simulation (the same plant, stack, feedback and integrator types; their numbers may
//! differ) they fly in lock step with one batched integrator step for all
//! ([`hitch_sim::Simulation::run_lanes`]), and every result is exactly the one each gives alone.
//! The multirotor and the tethered vehicle have batched fields; the other plants prepare lazily
//! and fly one by one.

use crate::AnyReference;
use hitch_core::lanes::{BatchPlant, LANES};
use hitch_core::{Actuation, Controller, SignalSet, VehicleCommand};
use hitch_sim::feedback::Feedback;
use hitch_sim::harness::{Integrator, LoggableReference, Simulation};
use hitch_sim::probe::Probe;
use hitch_sim::reference::ReferenceSource;
use hitch_sim::signal_sensors::{AuxSet, Gather};
use hitch_sim::{RunResult, SimError};
use std::any::{Any, TypeId};

/// A run built and ready to fly.
pub trait PreparedRun {
    /// Fly it alone.
    fn run(self: Box<Self>) -> Result<RunResult, SimError>;
    /// Fly it with `others`, side by side when there are [`LANES`]` − 1` of them of its own
    /// kind, else one after another; the results are in order, this run's first, and each is
    /// exactly what it gives alone.
    fn run_beside(self: Box<Self>, others: Vec<Box<dyn PreparedRun>>) -> Vec<Result<RunResult, SimError>>;
    /// The concrete kind of simulation (runs of one kind fly side by side).
    fn kind(&self) -> TypeId;
    /// For [`PreparedRun::run_beside`]: the run as its concrete kind.
    fn into_any(self: Box<Self>) -> Box<dyn Any>;
}

/// What a scenario adds to a run's metrics after it: the waypoint planner's and a step
/// response's metrics, from the file's reference.
pub(crate) struct Post(Option<AnyReference>);

impl Post {
    pub(crate) fn of(reference: &AnyReference) -> Self {
        Self(
            matches!(reference, AnyReference::Waypoints(_) | AnyReference::Step(_))
                .then(|| reference.clone()),
        )
    }

    /// Nothing to add (the attached plants score themselves with their probes).
    pub(crate) fn none() -> Self {
        Self(None)
    }

    pub(crate) fn apply(&self, out: &mut RunResult) {
        match &self.0 {
            Some(AnyReference::Waypoints(plan)) => {
                for (k, v) in &plan.metrics.0 {
                    out.metrics.insert(k, *v);
                }
            }
            Some(AnyReference::Step(s)) => {
                // Step-response metrics against the step's end point, from the step's onset.
                let p = out.recorder.positions();
                let overshoot = hitch_sim::metrics::step_overshoot(p, &s.from, &s.to);
                out.metrics.insert("overshoot_pct", 100.0 * overshoot);
                let band = 0.05 * (s.to - s.from).norm().max(1e-9);
                let ts = out.recorder.settling_time_to(&s.to, s.t0, band).unwrap_or(f64::NAN);
                out.metrics.insert("settling_time_5pct_s", ts);
            }
            _ => {}
        }
    }
}

/// A built simulation and its start.
pub(crate) struct Armed<S, X> {
    pub(crate) sim: S,
    pub(crate) x0: X,
}

/// A built simulation that flies alone or in lanes.
pub(crate) trait LaneSim: 'static {
    fn run(&mut self) -> Result<RunResult, SimError>;
    fn run_lanes(sims: [&mut Self; LANES]) -> [Result<RunResult, SimError>; LANES]
    where
        Self: Sized;
}

impl<P, C, T, F, A, I, Q, X> LaneSim for Armed<Simulation<P, C, T, F, A, I, Q, X>, P::State>
where
    P: BatchPlant + 'static,
    P::State: 'static,
    C: Controller + 'static,
    C::Output: Into<Actuation> + Into<VehicleCommand> + Copy,
    C::Reference: LoggableReference + Clone,
    T: ReferenceSource<P, Output = C::Reference> + 'static,
    F: Feedback<P> + 'static,
    A: AuxSet<P> + Gather<C::Aux, X> + 'static,
    I: Integrator<P::State> + 'static,
    Q: Probe<P, C::Reference, <C::Aux as SignalSet>::Data> + 'static,
    X: 'static,
{
    fn run(&mut self) -> Result<RunResult, SimError> {
        self.sim.run(self.x0.clone())
    }

    fn run_lanes(sims: [&mut Self; LANES]) -> [Result<RunResult, SimError>; LANES] {
        let x0s: [P::State; LANES] = std::array::from_fn(|l| sims[l].x0.clone());
        Simulation::run_lanes(sims.map(|a| &mut a.sim), x0s)
    }
}

/// A built simulation and its start, ready to fly alone or beside others of its kind: what a
/// family's [`crate::Setup::prepare`] returns for a plant with a batched field (any
/// [`BatchPlant`]; one whose `batch` declines flies one by one, exactly as alone).
pub fn batched<P, C, T, F, A, I, Q, X>(
    sim: Simulation<P, C, T, F, A, I, Q, X>,
    x0: P::State,
) -> Box<dyn PreparedRun>
where
    P: BatchPlant + 'static,
    P::State: 'static,
    C: Controller + 'static,
    C::Output: Into<Actuation> + Into<VehicleCommand> + Copy,
    C::Reference: LoggableReference + Clone,
    T: ReferenceSource<P, Output = C::Reference> + 'static,
    F: Feedback<P> + 'static,
    A: AuxSet<P> + Gather<C::Aux, X> + 'static,
    I: Integrator<P::State> + 'static,
    Q: Probe<P, C::Reference, <C::Aux as SignalSet>::Data> + 'static,
    X: 'static,
{
    batched_with_post(Armed { sim, x0 }, Post::none())
}

pub(crate) fn batched_with_post<S: LaneSim>(sim: S, post: Post) -> Box<dyn PreparedRun> {
    Box::new(Prepared { sim, post })
}

/// A run built when it flies (by `f`), alone: for a plant without a batched field, or a run
/// that reads its simulation after it.
pub fn lazy(f: impl FnOnce() -> Result<RunResult, SimError> + 'static) -> Box<dyn PreparedRun> {
    Box::new(Lazy(Box::new(f)))
}

struct Prepared<S> {
    sim: S,
    post: Post,
}

impl<S: LaneSim> PreparedRun for Prepared<S> {
    fn run(self: Box<Self>) -> Result<RunResult, SimError> {
        let Prepared { mut sim, post } = *self;
        let mut out = sim.run()?;
        post.apply(&mut out);
        Ok(out)
    }

    fn run_beside(self: Box<Self>, others: Vec<Box<dyn PreparedRun>>) -> Vec<Result<RunResult, SimError>> {
        let mine = TypeId::of::<Self>();
        if others.len() + 1 != LANES || others.iter().any(|o| o.kind() != mine) {
            return std::iter::once(self as Box<dyn PreparedRun>).chain(others).map(|p| p.run()).collect();
        }
        let mut all: Vec<Self> = std::iter::once(*self)
            .chain(others.into_iter().map(|o| *o.into_any().downcast::<Self>().expect("kind checked")))
            .collect();
        let mut refs = all.iter_mut().map(|p| &mut p.sim);
        let sims: [&mut S; LANES] = std::array::from_fn(|_| refs.next().expect("LANES runs"));
        let results = S::run_lanes(sims);
        results
            .into_iter()
            .zip(&all)
            .map(|(r, p)| {
                r.map(|mut r| {
                    p.post.apply(&mut r);
                    r
                })
            })
            .collect()
    }

    fn kind(&self) -> TypeId {
        TypeId::of::<Self>()
    }

    fn into_any(self: Box<Self>) -> Box<dyn Any> {
        self
    }
}

/// A run built when it flies.
#[allow(clippy::type_complexity)]
struct Lazy(Box<dyn FnOnce() -> Result<RunResult, SimError>>);

impl PreparedRun for Lazy {
    fn run(self: Box<Self>) -> Result<RunResult, SimError> {
        (self.0)()
    }

    fn run_beside(self: Box<Self>, others: Vec<Box<dyn PreparedRun>>) -> Vec<Result<RunResult, SimError>> {
        std::iter::once(self as Box<dyn PreparedRun>).chain(others).map(|p| p.run()).collect()
    }

    fn kind(&self) -> TypeId {
        TypeId::of::<Self>()
    }

    fn into_any(self: Box<Self>) -> Box<dyn Any> {
        self
    }
}
