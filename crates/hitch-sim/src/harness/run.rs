//! The loop of [`Simulation::run`].

use super::{Integrator, RunResult, Simulation, Termination, TraceRow};
use crate::SimError;
use crate::aux::{AuxSet, Gather};
use crate::feedback::Feedback;
use crate::log::{LogSample, McapLog};
use crate::metrics::{Metrics, TrackingRecorder};
use crate::probe::{Probe, ProbeContext, ProbeLog};
use crate::reference::{LoggableReference, ReferenceContext, ReferenceSource};
use crate::rng::Stream;
use crate::timing::Ticker;
use hitch_core::{
    Actuation, Controller, Diagnostics, Environment, FlatReference, Health, Manifold, Plant, SensorContext,
    SignalSet, VehicleCommand,
};
use nalgebra::Vector3;
use std::sync::atomic::Ordering;
use std::time::Instant;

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
        self.plant.check_state(&x0)?;
        let cfg = self.common.config;
        let dt = cfg.dt;
        let n_steps = self.n_steps;
        let mut rng_fb = Stream::Feedback.rng(cfg.seed);
        let mut rng_dist = Stream::Disturbances.rng(cfg.seed);
        let mut rng_ref = Stream::Reference.rng(cfg.seed);
        let mut log = match &self.common.log_path {
            Some(p) => Some(McapLog::create(p, self.common.vehicle_size, self.feedback.is_estimate())?),
            None => None,
        };
        self.controller.reset();
        self.reference.reset();
        if let Some(l) = log.as_mut() {
            l.event(0.0, "start", &format!("seed {} dt {} s duration {} s", cfg.seed, dt, cfg.duration))?;
            let n = 400usize;
            let horizon = self.reference.duration().min(cfg.duration);
            let pts: Vec<Vector3<f64>> = (0..=n)
                .filter_map(|i| self.reference.preview(horizon * i as f64 / n as f64))
                .filter_map(|r| r.logged().map(|f| f.p))
                .collect();
            if !pts.is_empty() {
                l.log_path(0.0, &pts)?;
            }
            self.probes.open(&mut ProbeLog::new(l))?;
        }
        let mut x = x0;
        let mut u = Actuation::default();
        let mut cmd = VehicleCommand::from(hitch_core::ThrustTorqueCmd::default());
        let mut have_cmd = false;
        let mut aux_data = <C::Aux as SignalSet>::Data::default();
        let mut diag = Diagnostics::default();
        let mut recorder = TrackingRecorder::default();
        let mut trace = Vec::new();
        let mut diag_trace = Vec::new();
        let mut events = Vec::new();
        let mut faults = Vec::new();
        let mut step_events = Vec::new();
        let mut termination = Termination::Completed;
        let mut next_progress = 0u64;
        let progress_step = (n_steps / 100).max(1);
        let start = Instant::now();
        let mut k = 0u64;
        let mut env = Environment::default();
        let mut x_hat = self.plant.vehicle(&x);
        let mut cov = None;
        let mut health = Health::Ok;
        let mut r: Option<C::Reference> = None;
        // The vehicle's reference position (what the tracking metrics and the limits need).
        let mut p_ref: Option<Vector3<f64>> = None;
        // What the log shows as the reference (the vehicle's, or a load's).
        let mut lr: Option<FlatReference> = None;
        let cos_max_tilt = cfg.limits.max_tilt.cos();
        let mut control_ticker = Ticker::new(self.control_every);
        let mut log_ticker = self.log_every.map(Ticker::new);
        let mut trace_ticker = self.trace_every.map(Ticker::new);
        // The vehicle's view of `x`, carried from the end of one step to the start of the next.
        let mut body = self.plant.vehicle(&x);
        while k < n_steps {
            let t = k as f64 * dt;
            env = self.common.disturbances.environment(t, dt, &body, &mut rng_dist);
            let sc = SensorContext { t, plant: &self.plant, x: &x, u: &u, env: &env };
            self.feedback.on_step(k, &sc, &mut rng_fb);
            self.aux.step(k, &sc, &mut rng_fb);
            let control_tick = control_ticker.tick();
            let log_tick = log_ticker.as_mut().is_some_and(Ticker::tick);
            let trace_tick = trace_ticker.as_mut().is_some_and(Ticker::tick);
            if control_tick || log_tick || trace_tick || r.is_none() {
                x_hat = self.feedback.state();
            }
            if control_tick || r.is_none() {
                let rc = ReferenceContext { t, plant: &self.plant, x: &x, estimate: &x_hat };
                let rr = self.reference.reference(&rc, &mut rng_ref);
                p_ref = rr.position();
                if log.is_some() {
                    lr = rr.logged();
                }
                aux_data = self.aux.gather();
                let out = self.controller.update(t, &x_hat, &aux_data, &rr);
                u = out.into();
                cmd = out.into();
                have_cmd = true;
                let had: Vec<&'static str> = diag.faults.iter().map(|f| f.kind).collect();
                diag.clear();
                self.controller.diagnostics(&mut diag);
                for f in &diag.faults {
                    if !had.contains(&f.kind) {
                        if let Some(l) = log.as_mut() {
                            l.event(t, f.kind, &f.detail)?;
                        }
                        faults.push((t, f.clone()));
                    }
                }
                cov = self.feedback.covariance();
                let h = self.feedback.health();
                if h != health {
                    if let Some(l) = log.as_mut() {
                        let (kind, why) = match &h {
                            Health::Ok => ("estimator_ok", String::new()),
                            Health::Degraded(w) => ("estimator_degraded", w.clone()),
                            Health::Failed(w) => ("estimator_failed", w.clone()),
                        };
                        l.event(t, kind, &why)?;
                    }
                    health = h;
                }
                if let Some(p) = &p_ref {
                    recorder.record(t, &body.p_w, p, &body.v_w);
                }
                r = Some(rr);
            }
            let rr = r.as_ref().expect("set on the first step");
            if trace_tick {
                let p_ref = p_ref.unwrap_or_else(|| Vector3::repeat(f64::NAN));
                let c = if self.feedback.is_estimate() { self.feedback.covariance() } else { None };
                trace.push(TraceRow { t, x: body, x_hat, p_ref, cov: c });
                let mut values = diag.values.clone();
                self.feedback.diagnostics(&mut values);
                diag_trace.push((t, values));
            }
            let pc = ProbeContext {
                k,
                t,
                plant: &self.plant,
                x: &x,
                u: &u,
                env: &env,
                estimate: &x_hat,
                covariance: cov.as_ref(),
                aux: &aux_data,
                reference: rr,
                command: &cmd,
                diagnostics: &diag,
                control_tick,
            };
            match (log_tick, log.as_mut()) {
                (true, Some(l)) => {
                    // Probes first, so their scene entities are in this tick's scene.
                    self.probes.step(&pc, Some(&mut ProbeLog::new(l)))?;
                    let sf = self.plant.specific_force_b(t, &x, &u, &env).z;
                    let est = if self.feedback.is_estimate() { Some(&x_hat) } else { None };
                    l.log_step(&LogSample {
                        t,
                        x: &body,
                        estimate: est,
                        reference: lr.as_ref(),
                        command: have_cmd.then_some(&cmd),
                        env: &env,
                        thrust_acc: sf,
                    })?;
                    if !(diag.values.is_empty() && diag.commands.is_empty() && diag.faults.is_empty()) {
                        l.controller(t, &diag)?;
                    }
                    if let Some(e) = est {
                        let mut values = Vec::new();
                        self.feedback.diagnostics(&mut values);
                        l.estimator(t, &body, e, self.feedback.covariance().as_ref(), &values)?;
                    }
                }
                _ => self.probes.step(&pc, None)?,
            }
            let plant = &self.plant;
            x = I::step(t, &x, dt, |tt, s| plant.derivative(tt, s, &u, &env));
            k += 1;
            let t1 = k as f64 * dt;
            plant.handle_events(t1, &mut x, &u, &env, &mut step_events);
            for ev in step_events.drain(..) {
                if let Some(l) = log.as_mut() {
                    l.event_with(t1, ev.kind, &ev.detail, &ev.payload)?;
                }
                events.push((t1, ev));
            }
            body = plant.vehicle(&x);
            if let Some(reason) =
                cfg.limits.check_with_cos(&body, x.is_finite(), p_ref.as_ref(), cos_max_tilt)
            {
                termination = Termination::Diverged { t: t1, reason };
                break;
            }
            if let Some(why) = self.probes.limit(t1, plant, &x) {
                termination = Termination::Diverged { t: t1, reason: super::DivergenceReason::Probe(why) };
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
        // The vehicle's tracking metrics need a vehicle position to track: a reference without
        // one (a load's) leaves them to the plant's probes.
        let mut metrics = if recorder.is_empty() { Metrics::new() } else { recorder.summary() };
        metrics.insert("sim_time_s", t_end);
        let mut est_values = Vec::new();
        self.feedback.diagnostics(&mut est_values);
        for (name, v) in est_values {
            metrics.insert(name, v);
        }
        self.probes.finish(t_end, &mut metrics);
        if let Some(mut l) = log.take() {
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
            wall_time,
        })
    }
}
