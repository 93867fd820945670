//! The slung-load cases that fly manoeuvres rather than the step: the paper's circle with the
//! load controller, the geometric controller's figure-eight, and the slack-and-recover jump
//! (see the parent module for the vehicle, the load and the shared runner).

use super::{CABLE, LOAD_FROM, LOAD_MASS, details, parts, perr, sim_err, vehicle};
use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun};
use hitch_control::load_backstepping::{LoadBackstepping, LoadGains};
use hitch_control::load_geometric::{LoadGeometric, LoadGeometricGains};
use hitch_control::prelude::*;
use hitch_core::Trajectory;
use hitch_core::slung::{LoadReference, LoadSignal};
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_scenario::families::slung::{LoadMarkers, LoadPosition, SlungProbe};
use hitch_sim::RunResult;
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_sim::metrics::Metrics;
use hitch_sim::sensors::TruthSignal;
use hitch_sim::tracking::Track;
use hitch_trajectory::SmoothStep;
use hitch_trajectory::load::{LoadCircle, LoadFigureEight};
use nalgebra::Vector3;
use serde_json::json;
use std::path::Path;

/// Run a load-reference controller stack on a load trajectory from the load hanging still at
/// the trajectory's start, with the load's true signal, the slung probe and the load-position
/// track; the run.
macro_rules! fly_load {
    ($plant:expr, $stack:expr, $traj:expr, $aux:expr, $cfg:expr, $mcap:expr) => {{
        let plant = $plant;
        let traj = $traj;
        let x0 = plant.hanging_state(traj.eval(0.0).x[0] + Vector3::new(0.0, 0.0, CABLE));
        let mut b = Simulation::builder(plant, $stack, traj)
            .aux($aux)
            .probe(SlungProbe::new(1.0, 2f64.to_radians()))
            .probe(Track::new(LoadPosition).after(3.0))
            .config($cfg);
        if let Some(m) = $mcap {
            b = b.log_to(m, vehicle().arm_length);
        }
        let mut sim = b.build().map_err(sim_err)?;
        sim.run(x0).map_err(sim_err)?
    }};
}

/// The metrics every load-tracking case reports, copied from the run.
fn tracking_metrics(run: &RunResult) -> Metrics {
    let mut m = Metrics::new();
    for k in [
        "rms_load_err_m",
        "max_load_err_m",
        "rms_swing_rad",
        "max_swing_rad",
        "min_tension_n",
        "max_tension_n",
        "slack_episodes",
    ] {
        m.insert(k, run.metrics.get(k).unwrap_or(f64::NAN));
    }
    m
}

/// The circle of `slung.circle_load_controller`: 1 m radius at 1 m/s about (0, 0, 1.5) m,
/// ramped in over 2 s (the paper's Sec. 5 circle: "a radius of 1 meter, and the desired speed
/// is equal to 1 m/s").
pub fn circle() -> LoadCircle {
    LoadCircle { center: Vector3::from(LOAD_FROM), radius: 1.0, speed: 1.0, ramp: 2.0, yaw: 0.0 }
}

/// `slung.circle_load_controller`: the load backstepping controller on the circle, two laps.
pub fn circle_load(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let (plant, alloc, model) = parts()?;
    let rate = RateController { model, k: Vector3::new(20.0, 20.0, 10.0) };
    let stack = LoadBackstepping::new(model, LOAD_MASS, CABLE, LoadGains::paper())
        .map_err(perr)?
        .then(rate)
        .then(alloc);
    let duration = 2.0 + 2.0 * std::f64::consts::TAU;
    let cfg = SimConfig { duration, control_period: 0.01, log_period: Some(0.02), ..SimConfig::default() };
    let run = fly_load!(plant, stack, circle(), LoadMarkers::default(), cfg, Some(mcap));
    let m = tracking_metrics(&run);
    let mut d = details();
    d["circle"] = json!({"center_m": LOAD_FROM, "radius_m": 1.0, "speed_m_s": 1.0, "ramp_s": 2.0, "laps": 2});
    Ok(CaseOutput {
        metrics: m,
        runs: vec![CaseRun { label: "load controller".into(), result: run }],
        details: d,
    })
}

/// The figure-eight of `slung.geometric_flatness`: 3 m long, 1 m wide, 0.2 m of height change,
/// 4 s a loop (up to 5.7 m/s² of load acceleration), ramped in over 2 s.
pub fn eight() -> LoadFigureEight {
    LoadFigureEight {
        center: Vector3::from(LOAD_FROM),
        a: 1.5,
        b: 1.0,
        h: 0.2,
        period: 4.0,
        ramp: 2.0,
        yaw: 0.0,
    }
}

/// `slung.geometric_flatness`: the geometric controller on the figure-eight, with and without
/// the flatness feedforward; the errors after the ramp (`t ≥ 3 s`) over two loops.
pub fn geometric_flatness(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let fly = |ff: bool, mcap: Option<&Path>| -> Result<RunResult, ValidationError> {
        let (plant, alloc, model) = parts()?;
        let mut c =
            LoadGeometric::new(model, LOAD_MASS, CABLE, LoadGeometricGains::default_1kg()).map_err(perr)?;
        c.feedforward = ff;
        let cfg = SimConfig {
            duration: 11.0,
            control_period: 0.002,
            log_period: mcap.map(|_| 0.02),
            ..SimConfig::default()
        };
        Ok(fly_load!(plant, c.then(alloc), eight(), TruthSignal::<LoadSignal>::default(), cfg, mcap))
    };
    let run = fly(true, Some(mcap))?;
    let bare = fly(false, None)?;
    let mut m = tracking_metrics(&run);
    let after = |r: &RunResult, k: &str| r.metrics.get(k).unwrap_or(f64::NAN);
    m.insert("rms_load_err_m", after(&run, "rms_load_err_after_3s_m"));
    m.insert("max_load_err_m", after(&run, "max_load_err_after_3s_m"));
    m.insert("rms_load_err_no_ff_m", after(&bare, "rms_load_err_after_3s_m"));
    m.insert(
        "ff_error_ratio",
        after(&run, "rms_load_err_after_3s_m") / after(&bare, "rms_load_err_after_3s_m"),
    );
    m.insert("peak_load_acc_ms2", peak_acc(&eight(), 3.0, 11.0));
    let mut d = details();
    let g = LoadGeometricGains::default_1kg();
    d["geometric_gains"] = json!({"kx": g.kx.as_slice(), "kv": g.kv.as_slice(), "kq": g.kq, "kw": g.kw, "kr": g.kr.as_slice(), "k_omega": g.k_omega.as_slice()});
    d["eight"] =
        json!({"center_m": LOAD_FROM, "a_m": 1.5, "b_m": 1.0, "h_m": 0.2, "period_s": 4.0, "ramp_s": 2.0});
    d["control_period_s"] = json!(0.002);
    Ok(CaseOutput {
        metrics: m,
        runs: vec![
            CaseRun { label: "geometric, flatness feedforward".into(), result: run },
            CaseRun { label: "geometric, no feedforward".into(), result: bare },
        ],
        details: d,
    })
}

/// `slung.slack_recovery`: a jump, the vehicle climbing 3 m in 1 s and stopping, flown by the
/// SE(3) controller with the load as a disturbance, on the vehicle with its drag
/// (`generic_1kg`'s 0.0245, 0.0245, 0.049 N s²/m²). The stop asks for more than `g` of
/// deceleration: the controller cuts the thrust, the drag then slows the vehicle faster than
/// the load (which has no drag), the cable goes slack, the load flies on ballistically and the
/// cable snaps taut again through the inelastic impulse. (A fast descent does not slacken a
/// drag-free load: with thrust `f ≥ 0` along `+z_b`, `q·f ≤ 0` and the vehicle's drag pulls it
/// up, so the tension `m_L (m_Q l |ω|² − q·F)/M` stays positive.)
pub fn slack_recovery(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let p = MultirotorParams { drag_quadratic: params::generic_1kg().drag_quadratic, ..vehicle() };
    let quad = Multirotor::new(p.clone()).map_err(perr)?;
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).map_err(perr)?;
    let plant =
        SlungLoad::new(quad, SlungLoadParams { load_mass: LOAD_MASS, cable_length: CABLE, hybrid: true })
            .map_err(perr)?;
    let model = VehicleModel::new(p.mass + LOAD_MASS, p.inertia.diagonal()).map_err(perr)?;
    let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
    let (from, to) = (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, 4.0));
    let jump = SmoothStep { from, to, yaw_from: 0.0, yaw_to: 0.0, t0: 1.0, duration: 1.0 };
    let x0 = plant.hanging_state(from);
    let cfg =
        SimConfig { duration: 8.0, control_period: 0.002, log_period: Some(0.01), ..SimConfig::default() };
    let mut sim = Simulation::builder(plant, stack, jump)
        .probe(SlungProbe::new(1.0, 2f64.to_radians()))
        .config(cfg)
        .log_to(mcap, p.arm_length)
        .build()
        .map_err(sim_err)?;
    let run = sim.run(x0).map_err(sim_err)?;
    let mut m = tracking_metrics(&run);
    m.insert("slack_time_s", run.metrics.get("slack_time_s").unwrap_or(f64::NAN));
    let impulses: Vec<f64> = run
        .events
        .iter()
        .filter(|(_, e)| e.kind == "cable_taut")
        .filter_map(|(_, e)| e.payload.iter().find(|(k, _)| *k == "impulse_Ns").map(|(_, v)| *v))
        .collect();
    m.insert("taut_events", impulses.len() as f64);
    m.insert("peak_impulse_ns", impulses.iter().copied().fold(0.0, f64::max));
    let end = run.recorder.positions().last().copied().unwrap_or(Vector3::repeat(f64::NAN));
    m.insert("final_err_m", (end - to).norm());
    let load_end = sim.probes.1.load_positions().last().map_or(Vector3::repeat(f64::NAN), |(_, p)| *p);
    m.insert("final_load_err_m", (load_end - (to - Vector3::new(0.0, 0.0, CABLE))).norm());
    let mut d = details();
    d["jump"] = json!({"from_m": from.as_slice(), "to_m": to.as_slice(), "t0_s": 1.0, "duration_s": 1.0, "shape": "degree-9 smoothstep"});
    d["controller"] =
        json!({"type": "SE(3), medium_quad gains, model mass = vehicle + load", "control_period_s": 0.002});
    d["vehicle"]["drag"] = json!(p.drag_quadratic.as_slice());
    Ok(CaseOutput { metrics: m, runs: vec![CaseRun { label: "SE(3) jump".into(), result: run }], details: d })
}

/// The reference's peak load acceleration over `[t0, t1]` (m/s², sampled every 1 ms).
fn peak_acc<T: Trajectory<Output = LoadReference>>(tr: &T, t0: f64, t1: f64) -> f64 {
    let n = ((t1 - t0) / 1e-3) as usize;
    (0..=n).map(|k| tr.eval(t0 + k as f64 * 1e-3).x[2].norm()).fold(0.0, f64::max)
}
