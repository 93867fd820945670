//! The cooperative family's run loop: several vehicles, each with its own controller (the
//! cooperative controller for all of them, or one generic stack each), over one plant.
//!
//! The loop is the harness's, written for a team: RK4 physics steps with the plant's
//! slack/taut events after each, the controllers at the control period on the true states, the
//! divergence limits on the payload and on every vehicle, the interrupt flag, and an MCAP log
//! whose `base_link` is the payload (`/state`, `/reference`: the payload's) with a frame per
//! vehicle (`vehicle_0`, …), the payload, cables and vehicles in `/scene` and the family's own
//! `/cooperative` channel (every vehicle's state and thrust, every cable's tension and whether
//! it is taut).

use super::section::CooperativeSetup;
use crate::{RunOptions, Scenario};
use hitch_control::cooperative::{CableObservation, CooperativeController, Distribution};
use hitch_control::prelude::*;
use hitch_core::integrate::rk4_step;
use hitch_core::manifold::Manifold;
use hitch_core::{Actuation, Controller, FlatReference, PlantEvent, ThrustTorqueCmd, Trajectory};
use hitch_dynamics::cooperative::CooperativeState;
use hitch_sim::SimError;
use hitch_sim::harness::{RunResult, Termination, TraceRow};
use hitch_sim::log::McapLog;
use hitch_sim::log::scene::{Color, Entity};
use hitch_sim::metrics::TrackingRecorder;
use hitch_sim::rng::Stream;
use nalgebra::Vector3;
use serde::Serialize;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Who flies the vehicles.
enum Pilots {
    /// The cooperative controller, then each vehicle's actuation.
    Cooperative(Box<CooperativeController>, Vec<Actuate>),
    /// A generic stack per vehicle, each following the payload's reference raised to where it
    /// hangs (its attachment point plus its cable's length straight up).
    Generic(Vec<crate::stacks::GenericStack>, Vec<Vector3<f64>>),
}

#[derive(Serialize)]
struct VehicleMsg {
    p_w: [f64; 3],
    v_w: [f64; 3],
    q_wb: [f64; 4],
    w_b: [f64; 3],
    thrust: f64,
    /// The body torque commanded (ideal actuation), else empty.
    torque_b: Vec<f64>,
    /// The rotor thrusts commanded (rotor actuation), else empty.
    rotor_thrusts: Vec<f64>,
    tension: f64,
    taut: bool,
}

#[derive(Serialize)]
struct TeamMsg {
    t: f64,
    vehicles: Vec<VehicleMsg>,
}

fn a3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn thrust_of(u: &Actuation) -> f64 {
    match u {
        Actuation::ThrustTorque(c) => c.thrust,
        Actuation::Rotors(r) => r.as_slice().iter().sum(),
    }
}

/// Each cable as a controller reads it ([`Cooperative::cable_rate`]).
///
/// [`Cooperative::cable_rate`]: hitch_dynamics::cooperative::Cooperative::cable_rate
fn observe(setup: &CooperativeSetup, x: &CooperativeState) -> Vec<CableObservation> {
    let plant = &setup.plant;
    (0..x.vehicles.len())
        .map(|i| {
            let (xi, w) = plant.cable_rate(x, i);
            CableObservation { vehicle: plant.vehicle(x, i), xi, w }
        })
        .collect()
}

/// The scene: the payload (its box and the lines to its attachments), each cable (taut dark,
/// slack light) and each vehicle (a box along its attitude, its rotor span wide).
fn scene(setup: &CooperativeSetup, x: &CooperativeState, t: f64) -> Vec<Entity> {
    let plant = &setup.plant;
    let e = setup.extent.map(|v| v.max(0.01));
    let mut out =
        vec![Entity::new("payload", t).cube(&x.x_l, &x.q_l, &(e * 2.0), Color(0.85, 0.6, 0.2, 0.8))];
    if let Some(h) = plant.ground() {
        // The ground: a thin slab 4 m square under the payload's start, its top at h.
        let c = Vector3::new(0.0, 0.0, h - 0.005);
        out.push(Entity::new("ground", t).cube(
            &c,
            &nalgebra::UnitQuaternion::identity(),
            &Vector3::new(4.0, 4.0, 0.01),
            Color(0.45, 0.55, 0.4, 0.5),
        ));
    }
    for i in 0..x.vehicles.len() {
        let (a, _) = plant.attachment(x, i);
        let (p, _) = plant.vehicle_pv(x, i);
        let color = if x.vehicles[i].taut { Color(0.15, 0.15, 0.15, 1.0) } else { Color(0.6, 0.6, 0.6, 0.6) };
        let span = 2.0 * plant.vehicle_models()[i].params().arm_length;
        out.push(Entity::new(format!("cable_{i}"), t).line(&[p, a], 0.01, color));
        out.push(Entity::new(format!("vehicle_{i}"), t).cube(
            &p,
            &x.vehicles[i].q_wb,
            &Vector3::new(span, span, 0.25 * span),
            Color(0.2, 0.4, 0.9, 1.0),
        ));
    }
    out
}

/// Fly `setup` as `sc` says.
pub(super) fn run(
    setup: &CooperativeSetup,
    sc: &Scenario,
    mut opts: RunOptions,
) -> Result<RunResult, SimError> {
    let cfg = sc.run_config(&opts);
    let plant = &setup.plant;
    let n = plant.vehicle_models().len();
    let reference = sc.reference.clone();
    let x0 = setup.initial_state(&reference.eval(0.0).p)?;
    let mut pilots = if setup.own {
        let c = CooperativeController::new(
            setup.model.clone(),
            setup.payload_gains,
            setup.cable_gains,
            setup.distribution,
        )
        .map_err(crate::fields::at("cooperative"))?
        .with_feedforward(setup.feedforward);
        let act =
            plant.vehicle_models().iter().map(|v| sc.actuate(v.layout())).collect::<Result<Vec<_>, _>>()?;
        Pilots::Cooperative(Box::new(c), act)
    } else {
        let stacks = (0..n).map(|_| sc.generic_stack()).collect::<Result<Vec<_>, _>>()?;
        let offsets = plant.params().cables.iter().map(|c| c.attach + Vector3::z() * c.length).collect();
        Pilots::Generic(stacks, offsets)
    };
    let dt = cfg.dt;
    let steps = ((cfg.duration / dt).round() as u64).min(cfg.max_steps);
    let ctrl_every = hitch_sim::timing::steps_per_period("rates.control_period", cfg.control_period, dt)?;
    let log_every = match cfg.log_period {
        Some(p) => Some(hitch_sim::timing::steps_per_period("rates.log_period", p, dt)?),
        None => None,
    };
    let trace_every = cfg.trace_period.map(|p| ((p / dt).round() as u64).max(1));
    let mut log = match &opts.out {
        Some(path) => {
            let arm = plant.vehicle_models()[0].params().arm_length;
            let mut l = McapLog::create(path, arm, false)?.without_vehicle();
            if let Some(sink) = opts.live.take() {
                l.attach_live(sink);
            }
            let pts: Vec<Vector3<f64>> =
                (0..=200).map(|k| reference.eval(cfg.duration * k as f64 / 200.0).p).collect();
            l.log_path(0.0, &pts)?;
            l.event(
                0.0,
                "start",
                &format!("{} vehicles carrying the payload", plant.vehicle_models().len()),
            )?;
            Some(l)
        }
        None => None,
    };
    let team_ch = match log.as_mut() {
        Some(l) => {
            use hitch_sim::log::schema::{ARR3, ARR4, NUM, NUM_ARRAY};
            let vehicle = format!(
                r#"{{"type":"object","properties":{{"p_w":{ARR3},"v_w":{ARR3},"q_wb":{ARR4},"w_b":{ARR3},"thrust":{NUM},"torque_b":{NUM_ARRAY},"rotor_thrusts":{NUM_ARRAY},"tension":{NUM},"taut":{{"type":"boolean"}}}}}}"#
            );
            let vehicles = format!(r#"{{"type":"array","items":{vehicle}}}"#);
            Some(l.add_json_channel(
                "/cooperative",
                "hitch.Cooperative",
                &[("t", NUM), ("vehicles", &vehicles)],
            )?)
        }
        None => None,
    };
    let mut disturbances = sc.disturbances.clone();
    let mut rng = Stream::Disturbances.rng(cfg.seed);
    let mut x = x0;
    let mut u = vec![Actuation::default(); n];
    let mut events: Vec<(f64, PlantEvent)> = Vec::new();
    let mut recorder = TrackingRecorder::with_capacity((steps / ctrl_every + 1) as usize);
    let mut trace = Vec::new();
    let (mut t_lo, mut t_hi, mut residual) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    let mut outside = 0u64;
    let mut split_failures = 0u64;
    let mut max_tilt = 0.0f64;
    let mut termination = Termination::Completed;
    let started = Instant::now();
    let mut progress = opts.progress;
    let mut k = 0u64;
    while k < steps {
        let t = k as f64 * dt;
        if opts.interrupt.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
            termination = Termination::Interrupted { t };
            break;
        }
        let r = reference.eval(t);
        let payload = plant.payload(&x);
        // This step's environment (gusts advanced once a step), for the controllers' tensions,
        // the log and the physics alike.
        let env = disturbances.environment(t, dt, &payload, &mut rng);
        if k.is_multiple_of(ctrl_every) {
            match &mut pilots {
                Pilots::Cooperative(c, act) => {
                    let cmds: Vec<ThrustTorqueCmd> = c.update(t, &payload, &observe(setup, &x), &r);
                    for i in 0..n {
                        u[i] = act[i].update(t, &plant.vehicle(&x, i), &(), &cmds[i]);
                    }
                    residual = residual.max(c.diagnostics().wrench_residual);
                    split_failures += u64::from(c.diagnostics().split_failed);
                }
                Pilots::Generic(stacks, offsets) => {
                    for i in 0..n {
                        let ri = FlatReference { p: r.p + offsets[i], ..r };
                        u[i] = stacks[i].update(t, &plant.vehicle(&x, i), &(), &ri);
                    }
                }
            }
            recorder.record(t, &x.x_l, &r.p, &x.v_l);
            if t >= setup.spec.score.from - 1e-12 {
                let d = plant.dynamics(&x, &u, &env);
                for tn in &d.tensions {
                    t_lo = t_lo.min(*tn);
                    t_hi = t_hi.max(*tn);
                    if let Distribution::Bounded(b) = setup.distribution
                        && (*tn < b.t_min - 1e-6 || *tn > b.t_max + 1e-6)
                    {
                        outside += 1;
                    }
                }
                max_tilt = max_tilt.max(hitch_core::so3::tilt(&x.q_l));
            }
        }
        if let Some(every) = trace_every
            && k.is_multiple_of(every)
        {
            trace.push(TraceRow { t, x: payload, x_hat: payload, p_ref: r.p, cov: None });
        }
        if let (Some(l), Some(every)) = (log.as_mut(), log_every)
            && k.is_multiple_of(every)
        {
            let d = plant.dynamics(&x, &u, &env);
            l.log_step(&hitch_sim::log::LogSample {
                t,
                x: &payload,
                estimate: None,
                reference: Some(&r),
                command: None,
                env: &env,
                thrust_acc: 0.0,
            })?;
            let mut msg = TeamMsg { t, vehicles: Vec::with_capacity(n) };
            for (i, ui) in u.iter().enumerate() {
                let b = plant.vehicle(&x, i);
                l.transform(t, &format!("vehicle_{i}"), &b.p_w, &b.q_wb)?;
                let q = b.q_wb.quaternion();
                msg.vehicles.push(VehicleMsg {
                    p_w: a3(&b.p_w),
                    v_w: a3(&b.v_w),
                    q_wb: [q.i, q.j, q.k, q.w],
                    w_b: a3(&b.w_b),
                    thrust: thrust_of(ui),
                    torque_b: match ui {
                        Actuation::ThrustTorque(c) => a3(&c.torque_b).to_vec(),
                        Actuation::Rotors(_) => Vec::new(),
                    },
                    rotor_thrusts: match ui {
                        Actuation::Rotors(r) => r.as_slice().to_vec(),
                        Actuation::ThrustTorque(_) => Vec::new(),
                    },
                    tension: d.tensions[i],
                    taut: x.vehicles[i].taut,
                });
            }
            if let Some(ch) = team_ch {
                l.write_json_on(ch, t, &msg)?;
            }
            l.scene_entities(t, scene(setup, &x, t))?;
        }
        // The physics step and its events.
        x = rk4_step(t, &x, dt, |tt, s| plant.derivative(tt, s, &u, &env));
        let mut ev = Vec::new();
        plant.handle_events(t + dt, &mut x, &u, &env, &mut ev);
        for e in ev {
            if let Some(l) = log.as_mut() {
                l.event_with(t + dt, e.kind, &e.detail, &e.payload)?;
            }
            events.push((t + dt, e));
        }
        k += 1;
        // Divergence: the payload against the reference, every vehicle against the limits.
        let finite = x.is_finite();
        let mut why = cfg.limits.check(&plant.payload(&x), finite, Some(&reference.eval(t + dt).p));
        for i in 0..n {
            if why.is_some() {
                break;
            }
            why = cfg.limits.check(&plant.vehicle(&x, i), finite, None);
        }
        if let Some(reason) = why {
            termination = Termination::Diverged { t: t + dt, reason };
            break;
        }
        if let Some(p) = progress.as_mut()
            && k.is_multiple_of(1000)
        {
            p(k as f64 / steps as f64);
        }
    }
    let sim_time = k as f64 * dt;
    let mut metrics = recorder.summary();
    metrics.insert("sim_time_s", sim_time);
    let from = setup.spec.score.from;
    metrics.insert("rms_payload_err_m", recorder.rms_after(from));
    metrics.insert("max_payload_err_m", recorder.max_after(from));
    // No sample scored (score.from past the end): NaN, not ±∞.
    let scored = |v: f64| if v.is_finite() { v } else { f64::NAN };
    metrics.insert("min_tension_n", scored(t_lo));
    metrics.insert("max_tension_n", scored(t_hi));
    metrics.insert("max_payload_tilt_deg", max_tilt.to_degrees());
    let count = |kind: &str| events.iter().filter(|(_, e)| e.kind == kind).count() as f64;
    metrics.insert("slack_events", count("cable_slack"));
    metrics.insert("taut_events", count("cable_taut"));
    let impulse = events
        .iter()
        .filter(|(_, e)| e.kind == "cable_taut")
        .filter_map(|(_, e)| e.value("impulse_Ns"))
        .fold(0.0f64, f64::max);
    metrics.insert("max_taut_impulse_ns", impulse);
    if plant.ground().is_some() {
        metrics.insert("liftoff_events", count("payload_liftoff"));
        metrics.insert("touchdown_events", count("payload_touchdown"));
        let first = events.iter().find(|(_, e)| e.kind == "payload_liftoff").map_or(f64::NAN, |(t, _)| *t);
        metrics.insert("liftoff_time_s", first);
    }
    if let Pilots::Cooperative(..) = pilots {
        metrics.insert("max_wrench_residual", residual);
    }
    if let (Pilots::Cooperative(..), Distribution::Bounded(_)) = (&pilots, setup.distribution) {
        metrics.insert("split_failures", split_failures as f64);
    }
    if let Distribution::Bounded(_) = setup.distribution
        && setup.own
    {
        metrics.insert("samples_outside_tension_bounds", outside as f64);
    }
    if let Some(mut l) = log {
        l.event(sim_time, termination.kind(), &format!("{termination:?}"))?;
        l.metrics(sim_time, &metrics)?;
        l.finish()?;
    }
    Ok(RunResult {
        termination,
        metrics,
        recorder,
        trace,
        diagnostics: Vec::new(),
        events,
        faults: Vec::new(),
        steps: k,
        lane_steps: 0,
        wall_time: started.elapsed(),
    })
}
