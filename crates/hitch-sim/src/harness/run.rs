//! The loop of [`Simulation::run`], and of [`Simulation::run_lanes`], which steps several runs
//! side by side.
//!
//! A run's state between two physics steps is a [`Stepper`]: `run` is `start`, then `before`
//! (sensing, control), the integrator step, `observe` (the trace, probes and log of the step,
//! at the state it started from) and `after` (events, limits) until the end, then `finish`.
//! `run_lanes` does the same for [`LANES`] runs at once, with the controllers' updates in lanes
//! where the controller has them ([`Controller::update_lanes`]) and one batched integrator
//! step for all of them where the plant has a batched vector field ([`BatchPlant`]); every
//! other part of every run is its own, exactly as alone.

use super::{Integrator, RunResult, Simulation, Termination, TraceRow};
use crate::SimError;
use crate::feedback::Feedback;
use crate::log::{LogSample, McapLog};
use crate::metrics::{Metrics, TrackingRecorder};
use crate::probe::{Probe, ProbeContext, ProbeLog, RESERVED_SAMPLES};
use crate::reference::{LoggableReference, ReferenceContext, ReferenceSource};
use crate::rng::Stream;
use crate::signal_sensors::{AuxSet, Gather};
use crate::timing::Ticker;
use hitch_core::lanes::{BatchPlant, LANES};
use hitch_core::{
    Actuation, Controller, Diagnostics, Environment, FlatReference, Health, Manifold, Plant, SensorContext,
    SignalSet, VehicleCommand,
};
use nalgebra::Vector3;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// What [`Stepper::sense`] found due this step: the controller's update (its reference is
/// then the stepper's `r`), the log, the trace.
#[derive(Clone, Copy)]
struct Ticks {
    control: bool,
    log: bool,
    trace: bool,
    update: bool,
}

/// The state of a run between two physics steps: what the loop of [`Simulation::run`] carries.
struct Stepper<'s, P: Plant, C: Controller, T, F, A, I, Q, X> {
    sim: &'s mut Simulation<P, C, T, F, A, I, Q, X>,
    rng_fb: crate::rng::SimRng,
    rng_dist: crate::rng::SimRng,
    rng_ref: crate::rng::SimRng,
    log: Option<McapLog>,
    x: P::State,
    u: Actuation,
    cmd: VehicleCommand,
    have_cmd: bool,
    aux_data: <C::Aux as SignalSet>::Data,
    diag: Diagnostics,
    recorder: TrackingRecorder,
    trace: Vec<TraceRow>,
    diag_trace: Vec<(f64, Vec<(&'static str, f64)>)>,
    events: Vec<(f64, hitch_core::PlantEvent)>,
    faults: Vec<(f64, hitch_core::Fault)>,
    step_events: Vec<hitch_core::PlantEvent>,
    // The reference's events of this step's update (an operator's commands).
    ref_events: Vec<hitch_core::PlantEvent>,
    termination: Termination,
    stopped: bool,
    // Steps moved by a batched integrator step (`run_lanes`).
    lane_steps: u64,
    next_progress: u64,
    progress_step: u64,
    start: Instant,
    k: u64,
    env: Environment,
    x_hat: hitch_core::RigidBodyState,
    cov: Option<hitch_core::ErrorCovariance>,
    health: Health,
    r: Option<C::Reference>,
    // The vehicle's reference position (what the tracking metrics and the limits need).
    p_ref: Option<Vector3<f64>>,
    // What the log shows as the reference (the vehicle's, or a load's).
    lr: Option<FlatReference>,
    cos_max_tilt: f64,
    control_ticker: Ticker,
    log_ticker: Option<Ticker>,
    trace_ticker: Option<Ticker>,
    // The vehicle's view of `x`, carried from the end of one step to the start of the next.
    body: hitch_core::RigidBodyState,
}

impl<'s, P, C, T, F, A, I, Q, X> Stepper<'s, P, C, T, F, A, I, Q, X>
where
    P: Plant,
    C: Controller,
    C::Output: Into<Actuation> + Into<VehicleCommand> + Copy,
    C::Reference: LoggableReference + Clone,
    T: ReferenceSource<P, Output = C::Reference>,
    F: Feedback<P>,
    A: AuxSet<P> + Gather<C::Aux, X>,
    I: Integrator<P::State>,
    Q: Probe<P, C::Reference, <C::Aux as SignalSet>::Data>,
{
    /// Check `x0`, open the log, reset the controller and the reference.
    fn start(sim: &'s mut Simulation<P, C, T, F, A, I, Q, X>, x0: P::State) -> Result<Self, SimError> {
        sim.plant.check_state(&x0)?;
        let cfg = sim.common.config;
        let mut log = match &sim.common.log_path {
            Some(p) => Some(McapLog::create(p, sim.common.vehicle_size, sim.feedback.is_estimate())?),
            None => None,
        };
        if let (Some(l), Some(sink)) = (log.as_mut(), sim.common.live.take()) {
            l.attach_live(sink);
        }
        if let Some(link) = sim.common.parameters.as_mut() {
            let mut values = Vec::new();
            sim.controller.parameters(&mut values);
            link.publish(&values);
        }
        sim.controller.reset();
        sim.reference.reset();
        if let Some(l) = log.as_mut() {
            l.event(0.0, "start", &format!("seed {} dt {} s duration {} s", cfg.seed, cfg.dt, cfg.duration))?;
            let n = 400usize;
            let horizon = sim.reference.duration().min(cfg.duration);
            let pts: Vec<Vector3<f64>> = (0..=n)
                .filter_map(|i| sim.reference.preview(horizon * i as f64 / n as f64))
                .filter_map(|r| r.logged().map(|f| f.p))
                .collect();
            if !pts.is_empty() {
                l.log_path(0.0, &pts)?;
            }
            sim.probes.open(&mut ProbeLog::new(l))?;
        }
        // Room for every control update up front (capped: a longer run grows as it goes).
        let ticks = sim.n_steps.div_ceil(sim.control_every).min(RESERVED_SAMPLES as u64) as usize;
        sim.probes.reserve(ticks);
        let x_hat = sim.plant.vehicle(&x0);
        let body = sim.plant.vehicle(&x0);
        Ok(Self {
            rng_fb: Stream::Feedback.rng(cfg.seed),
            rng_dist: Stream::Disturbances.rng(cfg.seed),
            rng_ref: Stream::Reference.rng(cfg.seed),
            log,
            x: x0,
            u: Actuation::default(),
            cmd: VehicleCommand::from(hitch_core::ThrustTorqueCmd::default()),
            have_cmd: false,
            aux_data: <C::Aux as SignalSet>::Data::default(),
            diag: Diagnostics::default(),
            recorder: TrackingRecorder::with_capacity(ticks),
            trace: Vec::new(),
            diag_trace: Vec::new(),
            events: Vec::new(),
            faults: Vec::new(),
            step_events: Vec::new(),
            ref_events: Vec::new(),
            termination: Termination::Completed,
            stopped: false,
            lane_steps: 0,
            next_progress: 0,
            progress_step: (sim.n_steps / 100).max(1),
            start: Instant::now(),
            k: 0,
            env: Environment::default(),
            x_hat,
            cov: None,
            health: Health::Ok,
            r: None,
            p_ref: None,
            lr: None,
            cos_max_tilt: cfg.limits.max_tilt.cos(),
            control_ticker: Ticker::new(sim.control_every),
            log_ticker: sim.log_every.map(Ticker::new),
            trace_ticker: sim.trace_every.map(Ticker::new),
            body,
            sim,
        })
    }

    /// Whether another step is due.
    #[inline]
    fn running(&self) -> bool {
        !self.stopped && self.k < self.sim.n_steps
    }

    /// The time of the step about to be taken.
    #[inline]
    fn t(&self) -> f64 {
        self.k as f64 * self.sim.common.config.dt
    }

    /// What a step does before the plant moves: the environment, sensing, the reference and
    /// the controller when due. The trace, the probes and the log of the step follow the
    /// integrator step ([`Self::observe`]).
    #[inline]
    fn before(&mut self) -> Result<Ticks, SimError> {
        let ticks = self.sense(None);
        if ticks.update {
            let t = self.t();
            let (c, x, aux, r) = self.control_parts();
            let out = c.update(t, x, aux, r);
            self.controlled(out)?;
        }
        Ok(ticks)
    }

    /// The first part of [`Self::before`]: the environment, sensing, and the reference with the
    /// controller's signals when a control update is due (then the update itself is the
    /// caller's, alone or in lanes). `shared` is what a source of the same schedule gave at
    /// this step's time in another run ([`ReferenceSource::reference_from`]).
    #[inline]
    fn sense(&mut self, shared: Option<&C::Reference>) -> Ticks {
        let (k, t) = (self.k, self.t());
        let sim = &mut *self.sim;
        self.env =
            sim.common.disturbances.environment(t, sim.common.config.dt, &self.body, &mut self.rng_dist);
        let sc = SensorContext { t, plant: &sim.plant, x: &self.x, u: &self.u, env: &self.env };
        sim.feedback.on_step(k, &sc, &mut self.rng_fb);
        sim.aux.step(k, &sc, &mut self.rng_fb);
        let control_tick = self.control_ticker.tick();
        let log_tick = self.log_ticker.as_mut().is_some_and(Ticker::tick);
        let trace_tick = self.trace_ticker.as_mut().is_some_and(Ticker::tick);
        if control_tick || log_tick || trace_tick || self.r.is_none() {
            self.x_hat = sim.feedback.state();
        }
        let update = control_tick || self.r.is_none();
        if update {
            let rc = ReferenceContext { t, plant: &sim.plant, x: &self.x, estimate: &self.x_hat };
            let rr = match shared {
                Some(r) => sim.reference.reference_from(&rc, r),
                None => sim.reference.reference(&rc, &mut self.rng_ref),
            };
            sim.reference.take_events(&mut self.ref_events);
            if let Some(link) = sim.common.parameters.as_mut() {
                crate::operator::apply_parameters(
                    t,
                    &mut sim.controller,
                    link.as_mut(),
                    &mut self.ref_events,
                );
            }
            self.p_ref = rr.position();
            if self.log.is_some() {
                self.lr = rr.logged();
            }
            self.aux_data = sim.aux.gather();
            self.r = Some(rr);
        }
        Ticks { control: control_tick, log: log_tick, trace: trace_tick, update }
    }

    /// What a control update reads and changes: the controller, the estimate, the signals.
    #[inline]
    fn control_parts(
        &mut self,
    ) -> (&mut C, &hitch_core::RigidBodyState, &<C::Aux as SignalSet>::Data, &C::Reference) {
        let r = self.r.as_ref().expect("set by sense when an update is due");
        (&mut self.sim.controller, &self.x_hat, &self.aux_data, r)
    }

    /// The part of [`Self::before`] after a control update gave `out` (for the reference in
    /// `r`): the command, the controller's diagnostics and faults, the estimator's health, the
    /// tracking record.
    #[inline]
    fn controlled(&mut self, out: C::Output) -> Result<(), SimError> {
        let t = self.t();
        let sim = &mut *self.sim;
        {
            self.u = out.into();
            self.cmd = out.into();
            self.have_cmd = true;
            let had: Vec<&'static str> = self.diag.faults.iter().map(|f| f.kind).collect();
            self.diag.clear();
            sim.controller.diagnostics(&mut self.diag);
            for f in &self.diag.faults {
                if !had.contains(&f.kind) {
                    if let Some(l) = self.log.as_mut() {
                        l.event(t, f.kind, &f.detail)?;
                    }
                    self.faults.push((t, f.clone()));
                }
            }
            self.cov = sim.feedback.covariance();
            let h = sim.feedback.health();
            if h != self.health {
                if let Some(l) = self.log.as_mut() {
                    let (kind, why) = match &h {
                        Health::Ok => ("estimator_ok", String::new()),
                        Health::Degraded(w) => ("estimator_degraded", w.clone()),
                        Health::Failed(w) => ("estimator_failed", w.clone()),
                    };
                    l.event(t, kind, &why)?;
                }
                self.health = h;
            }
            if let Some(p) = &self.p_ref {
                self.recorder.record(t, &self.body.p_w, p, &self.body.v_w);
            }
        }
        Ok(())
    }

    /// The trace, the probes and the log of the step, at the state it started from (`x` until
    /// [`Self::after`]). They run after the integrator step, so that a probe may read what a
    /// batched step computed at that state (the tethered vehicle's link acceleration).
    #[inline]
    fn observe(&mut self, ticks: Ticks) -> Result<(), SimError> {
        let Ticks { control: control_tick, log: log_tick, trace: trace_tick, .. } = ticks;
        let (k, t) = (self.k, self.t());
        let sim = &mut *self.sim;
        let rr = self.r.as_ref().expect("set on the first step");
        if trace_tick {
            let p_ref = self.p_ref.unwrap_or_else(|| Vector3::repeat(f64::NAN));
            let c = if sim.feedback.is_estimate() { sim.feedback.covariance() } else { None };
            self.trace.push(TraceRow { t, x: self.body, x_hat: self.x_hat, p_ref, cov: c });
            let mut values = self.diag.values.clone();
            sim.feedback.diagnostics(&mut values);
            self.diag_trace.push((t, values));
        }
        let pc = ProbeContext {
            k,
            t,
            plant: &sim.plant,
            x: &self.x,
            u: &self.u,
            env: &self.env,
            estimate: &self.x_hat,
            covariance: self.cov.as_ref(),
            aux: &self.aux_data,
            reference: rr,
            command: &self.cmd,
            diagnostics: &self.diag,
            control_tick,
        };
        match (log_tick, self.log.as_mut()) {
            (true, Some(l)) => {
                // Probes first, so their scene entities are in this tick's scene.
                sim.probes.step(&pc, Some(&mut ProbeLog::new(l)))?;
                let sf = sim.plant.specific_force_b(t, &self.x, &self.u, &self.env).z;
                let est = if sim.feedback.is_estimate() { Some(&self.x_hat) } else { None };
                l.log_step(&LogSample {
                    t,
                    x: &self.body,
                    estimate: est,
                    reference: self.lr.as_ref(),
                    command: self.have_cmd.then_some(&self.cmd),
                    env: &self.env,
                    thrust_acc: sf,
                })?;
                if let Some(w) = sim.plant.attachment_wrench(t, &self.x, &self.u, &self.env) {
                    l.attachment(t, &w)?;
                }
                let diag = &self.diag;
                if !(diag.values.is_empty() && diag.commands.is_empty() && diag.faults.is_empty()) {
                    l.controller(t, diag)?;
                }
                if let Some(e) = est {
                    let mut values = Vec::new();
                    sim.feedback.diagnostics(&mut values);
                    l.estimator(t, &self.body, e, sim.feedback.covariance().as_ref(), &values)?;
                }
            }
            _ => sim.probes.step(&pc, None)?,
        }
        Ok(())
    }

    /// The plant's state after this step, integrated alone.
    #[inline]
    fn integrate(&self) -> P::State {
        let (plant, u, env) = (&self.sim.plant, &self.u, &self.env);
        I::step(self.t(), &self.x, self.sim.common.config.dt, |tt, s| plant.derivative(tt, s, u, env))
    }

    /// Everything of a step after the plant moved to `x1`: events, the divergence and probe
    /// limits, the interrupt flag, progress.
    #[inline]
    fn after(&mut self, x1: P::State) -> Result<(), SimError> {
        self.x = x1;
        self.k += 1;
        let k = self.k;
        let sim = &mut *self.sim;
        let t1 = k as f64 * sim.common.config.dt;
        let plant = &sim.plant;
        // The reference's events, at the update that made them (this step's start).
        let t0 = (k - 1) as f64 * sim.common.config.dt;
        for ev in self.ref_events.drain(..) {
            if let Some(l) = self.log.as_mut() {
                l.event_with(t0, ev.kind, &ev.detail, &ev.payload)?;
            }
            self.events.push((t0, ev));
        }
        plant.handle_events(t1, &mut self.x, &self.u, &self.env, &mut self.step_events);
        for ev in self.step_events.drain(..) {
            if let Some(l) = self.log.as_mut() {
                l.event_with(t1, ev.kind, &ev.detail, &ev.payload)?;
            }
            self.events.push((t1, ev));
        }
        self.body = plant.vehicle(&self.x);
        let limits = &sim.common.config.limits;
        if let Some(reason) =
            limits.check_with_cos(&self.body, self.x.is_finite(), self.p_ref.as_ref(), self.cos_max_tilt)
        {
            self.stop(Termination::Diverged { t: t1, reason });
            return Ok(());
        }
        if let Some(why) = sim.probes.limit(t1, plant, &self.x) {
            self.stop(Termination::Diverged { t: t1, reason: super::DivergenceReason::Probe(why) });
            return Ok(());
        }
        if sim.common.interrupt.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
            self.stop(Termination::Interrupted { t: t1 });
            return Ok(());
        }
        if k >= self.next_progress {
            if let Some(p) = sim.common.progress.as_mut() {
                p(k as f64 / sim.n_steps as f64);
            }
            self.next_progress += self.progress_step;
        }
        Ok(())
    }

    fn stop(&mut self, why: Termination) {
        self.termination = why;
        self.stopped = true;
    }

    /// The metrics, the log's last records, the result.
    fn finish(self) -> Result<RunResult, SimError> {
        let Self {
            sim,
            log,
            recorder,
            trace,
            diag_trace,
            events,
            faults,
            termination,
            k,
            body,
            lr,
            start,
            have_cmd,
            cmd,
            env,
            lane_steps,
            ..
        } = self;
        let wall_time = start.elapsed();
        let t_end = k as f64 * sim.common.config.dt;
        // The vehicle's tracking metrics need a vehicle position to track: a reference without
        // one (a load's) leaves them to the plant's probes.
        let mut metrics = if recorder.is_empty() { Metrics::new() } else { recorder.summary() };
        metrics.insert("sim_time_s", t_end);
        let mut est_values = Vec::new();
        sim.feedback.diagnostics(&mut est_values);
        for (name, v) in est_values {
            metrics.insert(name, v);
        }
        sim.probes.finish(t_end, &mut metrics);
        if let Some(mut l) = log {
            // Log the final state so the file ends where the run ended.
            if body.p_w.iter().all(|v| v.is_finite()) {
                let sample = LogSample {
                    t: t_end,
                    x: &body,
                    estimate: None,
                    reference: lr.as_ref(),
                    command: have_cmd.then_some(&cmd),
                    env: &env,
                    thrust_acc: 0.0,
                };
                l.log_step(&sample)?;
            }
            let detail = match &termination {
                Termination::Completed => "ran to the end".to_string(),
                Termination::Diverged { reason, .. } => reason.to_string(),
                Termination::Interrupted { .. } => "interrupted".to_string(),
            };
            l.event(t_end, termination.kind(), &detail)?;
            l.metrics(t_end, &metrics)?;
            l.finish()?;
        }
        Ok(RunResult {
            termination,
            metrics,
            recorder,
            trace,
            diagnostics: diag_trace,
            events,
            faults,
            steps: k,
            lane_steps,
            wall_time,
        })
    }
}

impl<P, C, T, F, A, I, Q, X> Simulation<P, C, T, F, A, I, Q, X>
where
    P: Plant,
    C: Controller,
    C::Output: Into<Actuation> + Into<VehicleCommand> + Copy,
    C::Reference: LoggableReference + Clone,
    T: ReferenceSource<P, Output = C::Reference>,
    F: Feedback<P>,
    A: AuxSet<P> + Gather<C::Aux, X>,
    I: Integrator<P::State>,
    Q: Probe<P, C::Reference, <C::Aux as SignalSet>::Data>,
{
    /// Run from `x0` to the end (or until divergence or interruption).
    ///
    /// The plant checks `x0` first ([`Plant::check_state`]): a bad start is an error naming the
    /// quantity. With a log path, the MCAP file is written as the run goes and finished in
    /// every case: completion, divergence, interruption, an error (the writer finishes on drop).
    pub fn run(&mut self, x0: P::State) -> Result<RunResult, SimError> {
        let mut s = Stepper::start(self, x0)?;
        while s.running() {
            let ticks = s.before()?;
            let x1 = s.integrate();
            s.observe(ticks)?;
            s.after(x1)?;
        }
        s.finish()
    }
}

impl<P, C, T, F, A, I, Q, X> Simulation<P, C, T, F, A, I, Q, X>
where
    P: BatchPlant,
    C: Controller,
    C::Output: Into<Actuation> + Into<VehicleCommand> + Copy,
    C::Reference: LoggableReference + Clone,
    T: ReferenceSource<P, Output = C::Reference>,
    F: Feedback<P>,
    A: AuxSet<P> + Gather<C::Aux, X>,
    I: Integrator<P::State>,
    Q: Probe<P, C::Reference, <C::Aux as SignalSet>::Data>,
{
    /// Run [`LANES`] simulations side by side, each from its `x0`: every result is exactly the
    /// one [`Simulation::run`] gives for that simulation alone (same trace, metrics, log bytes).
    ///
    /// Each physics step, every run senses, controls, probes and logs on its own; then, when
    /// all of them are still running at the same time step, one batched integrator step
    /// ([`Integrator::step_lanes`], [`BatchPlant::rk4_step_lanes`]) moves all plants;
    /// otherwise (a run ended early, the plants or their actuations do not batch, another step
    /// length) each moves alone. A run's `wall_time` is its share of the batch's.
    pub fn run_lanes(
        sims: [&mut Self; LANES],
        x0s: [P::State; LANES],
    ) -> [Result<RunResult, SimError>; LANES] {
        let start = Instant::now();
        let batch = P::batch(std::array::from_fn(|l| &sims[l].plant));
        let mut out: [Option<Result<RunResult, SimError>>; LANES] = Default::default();
        let mut st: [Option<_>; LANES] = Default::default();
        for (l, (sim, x0)) in sims.into_iter().zip(x0s).enumerate() {
            match Stepper::start(sim, x0) {
                Ok(s) => st[l] = Some(s),
                Err(e) => out[l] = Some(Err(e)),
            }
        }
        // Every run on one schedule (equal fixed trajectories): the first run's reference at a
        // time is every run's at that time.
        let shared_schedule = match &st {
            [Some(a), rest @ ..] => rest
                .iter()
                .all(|s| s.as_ref().is_some_and(|s| s.sim.reference.same_schedule(&a.sim.reference))),
            _ => false,
        };
        loop {
            // Sensing, then the controllers (in lanes when all four update at once) and what
            // follows an update, each run on its own; then the integrator step, and each run's
            // `observe` and `after`.
            let mut ticks: [Option<Ticks>; LANES] = [None; LANES];
            let (first, rest) = st.split_at_mut(1);
            if let Some(s) = first[0].as_mut().filter(|s| s.running()) {
                ticks[0] = Some(s.sense(None));
            }
            let lead = match (&first[0], ticks[0]) {
                (Some(s0), Some(k)) if shared_schedule && k.update => s0.r.as_ref().map(|r| (s0.t(), r)),
                _ => None,
            };
            for (l, s) in rest.iter_mut().enumerate() {
                if let Some(s) = s.as_mut().filter(|s| s.running()) {
                    let shared = lead.filter(|(t, _)| t.to_bits() == s.t().to_bits()).map(|(_, r)| r);
                    ticks[l + 1] = Some(s.sense(shared));
                }
            }
            let mut outs: Option<[C::Output; LANES]> = None;
            if ticks.iter().all(|k| k.is_some_and(|k| k.update)) {
                let [a, b, c, d] = &mut st;
                let [s0, s1, s2, s3] = [a, b, c, d].map(|s| s.as_mut().expect("sensed, so running"));
                let t = [s0.t(), s1.t(), s2.t(), s3.t()];
                let (p0, p1, p2, p3) =
                    (s0.control_parts(), s1.control_parts(), s2.control_parts(), s3.control_parts());
                let o = C::update_lanes(
                    [p0.0, p1.0, p2.0, p3.0],
                    t,
                    [p0.1, p1.1, p2.1, p3.1],
                    [p0.2, p1.2, p2.2, p3.2],
                    [p0.3, p1.3, p2.3, p3.3],
                );
                outs = Some(o);
            }
            for l in 0..LANES {
                let (Some(s), Some(k)) = (st[l].as_mut(), ticks[l]) else { continue };
                let res = if k.update {
                    let o = match &outs {
                        Some(o) => o[l],
                        None => {
                            let t = s.t();
                            let (c, x, aux, r) = s.control_parts();
                            c.update(t, x, aux, r)
                        }
                    };
                    s.controlled(o)
                } else {
                    Ok(())
                };
                if let Err(e) = res {
                    // The run's log finishes as its stepper drops.
                    st[l] = None;
                    out[l] = Some(Err(e));
                }
            }
            let running: [bool; LANES] = std::array::from_fn(|l| st[l].as_ref().is_some_and(|s| s.running()));
            if !running.iter().any(|r| *r) {
                break;
            }
            let together = match (&batch, &st) {
                (Some(b), [Some(s0), ..]) if running.iter().all(|r| *r) => {
                    let (k, dt) = (s0.k, s0.sim.common.config.dt);
                    let s: [&Stepper<'_, _, _, _, _, _, _, _, _>; LANES] =
                        std::array::from_fn(|l| st[l].as_ref().expect("running"));
                    if s.iter().all(|s| s.k == k && s.sim.common.config.dt == dt) {
                        let xs: [P::State; LANES] = std::array::from_fn(|l| s[l].x.clone());
                        let us: [&Actuation; LANES] = std::array::from_fn(|l| &s[l].u);
                        let envs: [&Environment; LANES] = std::array::from_fn(|l| &s[l].env);
                        let plants: [&P; LANES] = std::array::from_fn(|l| &s[l].sim.plant);
                        I::step_lanes::<P>(b, plants, s0.t(), &xs, dt, us, envs)
                    } else {
                        None
                    }
                }
                _ => None,
            };
            let mut x1: [Option<P::State>; LANES] = match together {
                Some(xs) => {
                    st.iter_mut().flatten().for_each(|s| s.lane_steps += 1);
                    xs.map(Some)
                }
                None => {
                    std::array::from_fn(|l| st[l].as_ref().filter(|s| s.running()).map(|s| s.integrate()))
                }
            };
            for l in 0..LANES {
                if let (Some(s), Some(x), Some(k)) = (st[l].as_mut(), x1[l].take(), ticks[l])
                    && let Err(e) = s.observe(k).and_then(|()| s.after(x))
                {
                    st[l] = None;
                    out[l] = Some(Err(e));
                }
            }
        }
        let started = st.iter().filter(|s| s.is_some()).count().max(1) as u32;
        for l in 0..LANES {
            if let Some(s) = st[l].take() {
                out[l] = Some(s.finish().map(|mut r| {
                    r.wall_time = start.elapsed() / started;
                    r
                }));
            }
        }
        out.map(|r| r.expect("every lane ends in a result or an error"))
    }
}
