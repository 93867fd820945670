//! The slung-load step cases (Santos, *Load transportation using rotary-wing UAVs*, Sec. 6,
//! Figs. 8–9): the same load step flown by the quadrotor backstepping controller, which treats
//! the load as a disturbance, and by the load backstepping controller.
//!
//! Our vehicle and load, chosen within the paper's class (its digits of mass and length are lost
//! in the text): the 1 kg `generic_1kg` quadrotor with rotors up to 900 rad/s (32 N in all, a
//! thrust-to-weight of 2.8 with the load), a 0.2 kg load on a 0.5 m cable, no drag. The step:
//! the load from (0, 0, 1.5) m to (1, 0, 1.5) m over 2 s (a degree-13 smooth step, at rest to the 6th derivative at both ends) from 1 s;
//! the quadrotor controller's reference is the load's raised by the cable. Rate loop gains 20,
//! 20, 10 s⁻¹, control at 100 Hz, physics at 1 kHz, 10 s. The load controller reads the load
//! markers (the paper's Vicon: 1 mm, 1 cm/s, 0.5°, 0.05 rad/s of noise); the quadrotor
//! controller reads the vehicle's state.
//!
//! The motors have a 15 ms time constant. With `generic_1kg`'s 30 ms, the load controller's
//! attitude loop rocks at 3.3 Hz: its exact `ṙ_d` feeds the thrust axis back with an effective
//! gain `K_r + K_q + K_ω = 22 s⁻¹`, and a P rate loop over a first-order motor of time constant
//! `τ` is stable only for gains under `1/τ` (33 s⁻¹ at 30 ms: poorly damped at 22). We measured
//! the final load error at 8 mm with 30 ms motors and 0.1 mm with 15 ms.
//!
//! Metrics of each controller: `settling_time_5pct_s` (from the step's onset until the load
//! stays within 5 % of the step of its target) and `overshoot_pct` of the load position, and
//! the probe's `rms_swing_rad`, `rms_q_horizontal`, `swing_settling_time_s` (into 2°).
//!
//! `slung.circle_load_controller` flies the paper's circle (Sec. 5: 1 m radius at 1 m/s) with
//! the load controller on the same markers; `slung.geometric_flatness` flies an aggressive
//! figure-eight of the load with the geometric controller of Sreenath, Lee & Kumar (CDC 2013)
//! on the true load state at 500 Hz (their simulations are noise-free), with and without its
//! flatness feedforward.

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun};
use hitch_control::backstepping::{BacksteppingGains, QuadBackstepping};
use hitch_control::hierarchical::{
    LoadHierarchical, LoadHierarchicalGains, QuadHierarchical, QuadHierarchicalGains,
};
use hitch_control::load_backstepping::{LoadBackstepping, LoadGains};
use hitch_control::load_geometric::{LoadGeometric, LoadGeometricGains};
use hitch_control::prelude::*;
use hitch_core::Trajectory;
use hitch_core::slung::LoadReference;
use hitch_core::slung::LoadSignal;
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_sim::RunResult;
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_sim::metrics::Metrics;
use hitch_sim::sensors::TruthSignal;
use hitch_sim::slung::SlungProbe;
use hitch_sim::slung::{LoadMarkers, LoadPosition};
use hitch_sim::tracking::Track;
use hitch_trajectory::SmoothStep;
use hitch_trajectory::load::{AsFlat, LoadCircle, LoadFigureEight, LoadStep};
use nalgebra::Vector3;
use serde_json::json;
use std::path::Path;

/// Which controller flies the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flown {
    /// The quadrotor controller, the load a disturbance.
    Quad,
    /// The load controller.
    Load,
}

const LOAD_FROM: [f64; 3] = [0.0, 0.0, 1.5];
const LOAD_TO: [f64; 3] = [1.0, 0.0, 1.5];
const CABLE: f64 = 0.5;
const LOAD_MASS: f64 = 0.2;

fn vehicle() -> MultirotorParams {
    MultirotorParams {
        rotor_speed_max: 900.0,
        motor_tau: 0.015,
        drag_quadratic: Vector3::zeros(),
        ..params::generic_1kg()
    }
}

/// The load's positions along a run, `(t, x_L)`.
pub type LoadTrack = Vec<(f64, Vector3<f64>)>;

/// Fly the step with `which`; the run and the load's positions.
pub fn fly(which: Flown, mcap: Option<&Path>) -> Result<(RunResult, LoadTrack), ValidationError> {
    let sim_err = |e| ValidationError::Sim { case: "slung".into(), source: e };
    let p = vehicle();
    let quad = Multirotor::new(p.clone()).map_err(|e| sim_err(e.into()))?;
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust())
        .map_err(|e| sim_err(e.into()))?;
    let plant =
        SlungLoad::new(quad, SlungLoadParams { load_mass: LOAD_MASS, cable_length: CABLE, hybrid: true })
            .map_err(|e| sim_err(e.into()))?;
    let (from, to) = (Vector3::from(LOAD_FROM), Vector3::from(LOAD_TO));
    let up = Vector3::new(0.0, 0.0, CABLE);
    let x0 = plant.hanging_state(from + up);
    let cfg = SimConfig {
        duration: 10.0,
        control_period: 0.01,
        log_period: mcap.map(|_| 0.02),
        ..SimConfig::default()
    };
    let probe = SlungProbe::new(1.0, 2f64.to_radians());
    let step = LoadStep { from, to, t0: 1.0, duration: 2.0, yaw: 0.0 };
    let vehicle_model = VehicleModel::new(p.mass, p.inertia.diagonal()).map_err(|e| sim_err(e.into()))?;
    let rate = RateController { model: vehicle_model, k: Vector3::new(20.0, 20.0, 10.0) };
    let (run, probe) = match which {
        Flown::Quad => {
            // The quadrotor controller's model carries the load's weight (total mass).
            let model =
                VehicleModel::new(p.mass + LOAD_MASS, p.inertia.diagonal()).map_err(|e| sim_err(e.into()))?;
            let stack = QuadBackstepping::new(model, BacksteppingGains::paper())
                .map_err(|e| sim_err(e.into()))?
                .then(rate)
                .then(alloc);
            let step = AsFlat { load: step, offset: up };
            let mut b = Simulation::builder(plant, stack, step).probe(probe).config(cfg);
            if let Some(m) = mcap {
                b = b.log_to(m, p.arm_length);
            }
            let mut sim = b.build().map_err(sim_err)?;
            let run = sim.run(x0).map_err(sim_err)?;
            (run, sim.probes.1)
        }
        Flown::Load => {
            let stack = LoadBackstepping::new(vehicle_model, LOAD_MASS, CABLE, LoadGains::paper())
                .map_err(|e| sim_err(e.into()))?
                .then(rate)
                .then(alloc);
            let mut b =
                Simulation::builder(plant, stack, step).aux(LoadMarkers::default()).probe(probe).config(cfg);
            if let Some(m) = mcap {
                b = b.log_to(m, p.arm_length);
            }
            let mut sim = b.build().map_err(sim_err)?;
            let run = sim.run(x0).map_err(sim_err)?;
            (run, sim.probes.1)
        }
    };
    Ok((run, probe.load_positions().to_vec()))
}

/// The load-position step metrics and the probe's swing metrics of one run.
fn step_metrics(run: &RunResult, loads: &[(f64, Vector3<f64>)]) -> Metrics {
    let (from, to) = (Vector3::from(LOAD_FROM), Vector3::from(LOAD_TO));
    let pos: Vec<Vector3<f64>> = loads.iter().map(|(_, p)| *p).collect();
    let mut m = Metrics::new();
    m.insert("overshoot_pct", 100.0 * hitch_sim::metrics::step_overshoot(&pos, &from, &to));
    let band = 0.05 * (to - from).norm();
    let mut settle = f64::NAN;
    for (t, p) in loads.iter().rev() {
        if (p - to).norm() > band {
            break;
        }
        settle = *t;
    }
    m.insert("settling_time_5pct_s", settle - 1.0);
    m.insert("final_load_err_m", loads.last().map_or(f64::NAN, |(_, p)| (p - to).norm()));
    for k in [
        "rms_swing_rad",
        "max_swing_rad",
        "rms_q_horizontal",
        "swing_settling_time_s",
        "min_tension_n",
        "slack_episodes",
    ] {
        m.insert(k, run.metrics.get(k).unwrap_or(f64::NAN));
    }
    m
}

/// `slung.step_quad_controller`.
pub fn step_quad(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let (run, loads) = fly(Flown::Quad, Some(mcap))?;
    let m = step_metrics(&run, &loads);
    Ok(CaseOutput {
        metrics: m,
        runs: vec![CaseRun { label: "quadrotor controller".into(), result: run }],
        details: details(),
    })
}

/// `slung.step_load_controller`: the load controller's metrics and its ratios to the
/// quadrotor controller's on the same step.
pub fn step_load(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let (run, loads) = fly(Flown::Load, Some(mcap))?;
    let (run_q, loads_q) = fly(Flown::Quad, None)?;
    let mut m = step_metrics(&run, &loads);
    let mq = step_metrics(&run_q, &loads_q);
    let ratio = |k: &str| m.get(k).unwrap_or(f64::NAN) / mq.get(k).unwrap_or(f64::NAN);
    let (rs, ss) = (ratio("rms_swing_rad"), ratio("swing_settling_time_s"));
    m.insert("rms_swing_ratio_load_to_quad", rs);
    m.insert("swing_settling_ratio_load_to_quad", ss);
    Ok(CaseOutput {
        metrics: m,
        runs: vec![
            CaseRun { label: "load controller".into(), result: run },
            CaseRun { label: "quadrotor controller".into(), result: run_q },
        ],
        details: details(),
    })
}

fn details() -> serde_json::Value {
    let p = vehicle();
    json!({
        "vehicle": {"preset": "generic_1kg", "mass_kg": p.mass, "rotor_speed_max": p.rotor_speed_max, "drag": "none"},
        "load_mass_kg": LOAD_MASS, "cable_length_m": CABLE,
        "step": {"load_from": LOAD_FROM, "load_to": LOAD_TO, "t0_s": 1.0, "duration_s": 2.0},
        "quad_gains": {"kp": 8.0, "kv": 4.0, "k_omega": 7.0, "k_yaw": 2.0},
        "load_gains": {"kp": 6.0, "kv": 5.0, "kq": 9.0, "kw": 6.0, "kr": 7.0, "k_yaw": 2.0},
        "rate_gains": [20.0, 20.0, 10.0], "control_period_s": 0.01,
        "load_sensor": {"kind": "load markers (Vicon-class)", "position_std_m": 1e-3, "velocity_std_m_s": 0.01, "direction_std_deg": 0.5, "rate_std_rad_s": 0.05},
    })
}

/// The plant, the allocator and the controller's vehicle model (without the load) of every
/// slung case.
fn parts() -> Result<(SlungLoad, Allocator, VehicleModel), ValidationError> {
    let sim_err = |e: hitch_core::ParamError| ValidationError::Sim { case: "slung".into(), source: e.into() };
    let p = vehicle();
    let quad = Multirotor::new(p.clone()).map_err(sim_err)?;
    let alloc =
        Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).map_err(sim_err)?;
    let plant =
        SlungLoad::new(quad, SlungLoadParams { load_mass: LOAD_MASS, cable_length: CABLE, hybrid: true })
            .map_err(sim_err)?;
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).map_err(sim_err)?;
    Ok((plant, alloc, model))
}

/// Run a load-reference controller stack on a load trajectory from the load hanging still at
/// the trajectory's start, with the load's true signal, the slung probe and the load-position
/// track; the run.
macro_rules! fly_load {
    ($plant:expr, $stack:expr, $traj:expr, $aux:expr, $cfg:expr, $mcap:expr) => {{
        let sim_err = |e| ValidationError::Sim { case: "slung".into(), source: e };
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
        .map_err(|e| ValidationError::Sim { case: "slung".into(), source: e.into() })?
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
        let mut c = LoadGeometric::new(model, LOAD_MASS, CABLE, LoadGeometricGains::default_1kg())
            .map_err(|e| ValidationError::Sim { case: "slung".into(), source: e.into() })?;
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

/// `slung.hierarchical`: the hierarchical load controller on the step (true load state, 100 Hz),
/// with the step metrics; and the hierarchical quadrotor controller on the same step with the
/// eq. (50) bound on `ε` over the thrust range it commanded.
pub fn hierarchical(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let perr = |e: hitch_core::ParamError| ValidationError::Sim { case: "slung".into(), source: e.into() };
    let sim_err = |e| ValidationError::Sim { case: "slung".into(), source: e };
    let (from, to) = (Vector3::from(LOAD_FROM), Vector3::from(LOAD_TO));
    let step = LoadStep { from, to, t0: 1.0, duration: 2.0, yaw: 0.0 };
    let cfg =
        SimConfig { duration: 10.0, control_period: 0.01, log_period: Some(0.02), ..SimConfig::default() };
    // The load controller.
    let (plant, alloc, model) = parts()?;
    let rate = RateController { model, k: Vector3::new(20.0, 20.0, 10.0) };
    let stack = LoadHierarchical::new(model, LOAD_MASS, CABLE, LoadHierarchicalGains::default())
        .map_err(perr)?
        .then(rate)
        .then(alloc);
    let x0 = plant.hanging_state(from + Vector3::new(0.0, 0.0, CABLE));
    // The true load state: on the load markers' noise this controller over-tilts (we measured
    // it): without feedforward its inner loops' high gains (1/ε) act on the noisy cable rate.
    let mut sim = Simulation::builder(plant, stack, step)
        .aux(TruthSignal::<LoadSignal>::default())
        .probe(SlungProbe::new(1.0, 2f64.to_radians()))
        .config(cfg)
        .log_to(mcap, vehicle().arm_length)
        .build()
        .map_err(sim_err)?;
    let run = sim.run(x0).map_err(sim_err)?;
    let mut m = step_metrics(&run, sim.probes.1.load_positions());
    // The quadrotor controller (the load a disturbance, its model the total mass).
    let (plant, alloc, _) = parts()?;
    let p = vehicle();
    let total = VehicleModel::new(p.mass + LOAD_MASS, p.inertia.diagonal()).map_err(perr)?;
    let rate = RateController { model, k: Vector3::new(20.0, 20.0, 10.0) };
    let gains = QuadHierarchicalGains::default();
    let stack = QuadHierarchical::new(total, gains).map_err(perr)?.then(rate).then(alloc);
    let up = Vector3::new(0.0, 0.0, CABLE);
    let mut sim_q = Simulation::builder(plant, stack, AsFlat { load: step, offset: up })
        .probe(SlungProbe::new(1.0, 2f64.to_radians()))
        .config(SimConfig { log_period: None, ..cfg })
        .build()
        .map_err(sim_err)?;
    let run_q = sim_q.run(x0).map_err(sim_err)?;
    let mq = step_metrics(&run_q, sim_q.probes.1.load_positions());
    let quad = &sim_q.controller.outer.outer;
    let (f_lo, f_hi) = quad.thrust_range().unwrap_or((f64::NAN, f64::NAN));
    let bound = quad.epsilon_bound(f_lo, f_hi).map_err(perr)?;
    m.insert("quad_final_load_err_m", mq.get("final_load_err_m").unwrap_or(f64::NAN));
    m.insert("quad_rms_swing_rad", mq.get("rms_swing_rad").unwrap_or(f64::NAN));
    m.insert("quad_epsilon", gains.epsilon);
    m.insert("quad_epsilon_bound_eq50", bound);
    m.insert("quad_thrust_min_n", f_lo);
    m.insert("quad_thrust_max_n", f_hi);
    let mut d = details();
    let g = LoadHierarchicalGains::default();
    d["hierarchical_load_gains"] = json!({"kp": g.kp, "kv": g.kv, "epsilon1_s": g.epsilon1, "kw": g.kw, "epsilon2_s": g.epsilon2, "k_yaw": g.k_yaw});
    d["hierarchical_quad_gains"] =
        json!({"kp": gains.kp, "kv": gains.kv, "epsilon_s": gains.epsilon, "k_yaw": gains.k_yaw});
    Ok(CaseOutput {
        metrics: m,
        runs: vec![
            CaseRun { label: "hierarchical load controller".into(), result: run },
            CaseRun { label: "hierarchical quadrotor controller".into(), result: run_q },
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
    let perr = |e: hitch_core::ParamError| ValidationError::Sim { case: "slung".into(), source: e.into() };
    let sim_err = |e| ValidationError::Sim { case: "slung".into(), source: e };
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

// Criteria of our own, set from what we measured (see the cases' docs).
const CIRCLE_RMS: f64 = 0.01;
const CIRCLE_MAX: f64 = 0.02;
const EIGHT_RMS: f64 = 0.025;
const EIGHT_FF_RATIO: f64 = 0.1;
const HIER_FINAL: f64 = 0.01;
const HIER_SWING: f64 = 0.2;
const SLACK_IMPULSE: f64 = 0.35;

/// The slung-load cases.
pub fn cases() -> Vec<crate::Case> {
    use crate::{Case, Criterion};
    vec![
        Case::code(
            "slung.step_quad_controller",
            "Santos Sec. 6 / Figs. 8-9: a 1 m load step in 2 s flown by the quadrotor backstepping controller with the 0.2 kg load on 0.5 m as a disturbance (1 kg quad)",
            vec![
                Criterion::le(
                    "final_load_err_m",
                    0.01,
                    "hitch requirement: the load ends on its target to 1 cm (7.7 mm measured: its swing is still dying out)",
                ),
                Criterion::le(
                    "settling_time_5pct_s",
                    6.0,
                    "hitch requirement: the load within 5 % of the step 6 s after its onset (5.2 s measured; the load controller: 1.4 s)",
                ),
                Criterion::ge("min_tension_n", 0.0, "the cable stays taut (no slack)"),
            ],
            |c| step_quad(&c.mcap),
        ),
        Case::code(
            "slung.step_load_controller",
            "Santos Sec. 6 / Figs. 8-9: the same step flown by the load backstepping controller, against the quadrotor controller",
            vec![
                Criterion::le(
                    "rms_swing_ratio_load_to_quad",
                    1.0,
                    "Santos, Sec. 6 and 7: the load controller \"showed less swing of the cable\" than the quadrotor controller on the same step",
                ),
                Criterion::le(
                    "swing_settling_ratio_load_to_quad",
                    1.0,
                    "Santos, Sec. 7: less swing \"mainly in terms of oscillation frequency and settling time\"",
                ),
                Criterion::le(
                    "final_load_err_m",
                    0.01,
                    "hitch requirement: the load ends within 1 cm of its target on the noisy markers (6 mm measured)",
                ),
            ],
            |c| step_load(&c.mcap),
        ),
        Case::code(
            "slung.circle_load_controller",
            "Santos Sec. 5 / Fig. 4: the load backstepping controller flies the load around a circle of 1 m radius at 1 m/s (two laps, 2 s ramp-in)",
            vec![
                Criterion::le(
                    "rms_load_err_m",
                    CIRCLE_RMS,
                    "hitch requirement (the paper shows the circle in its Fig. 4 without a number): RMS load error over the run (6 mm measured)",
                ),
                Criterion::le(
                    "max_load_err_m",
                    CIRCLE_MAX,
                    "hitch requirement: peak load error over the run (10 mm measured)",
                ),
                Criterion::ge("min_tension_n", 0.0, "the cable stays taut (no slack)"),
            ],
            |c| circle_load(&c.mcap),
        ),
        Case::code(
            "slung.geometric_flatness",
            "Sreenath, Lee & Kumar (CDC 2013): the geometric load controller with the flatness feedforward flies the load through an aggressive figure-eight (3 m x 1 m, 4 s a loop, up to 5.7 m/s^2)",
            vec![
                Criterion::le(
                    "rms_load_err_m",
                    EIGHT_RMS,
                    "hitch requirement: RMS load error after the ramp",
                ),
                Criterion::le(
                    "ff_error_ratio",
                    EIGHT_FF_RATIO,
                    "Sreenath et al., Sec. V: the flatness feedforward is what makes aggressive load trajectories trackable; the same controller without it errs several times more",
                ),
                Criterion::ge(
                    "min_tension_n",
                    0.5,
                    "Sreenath et al.: the trajectory keeps the cable taut (the flatness map needs T > 0); hitch margin 0.5 N",
                ),
            ],
            |c| geometric_flatness(&c.mcap),
        ),
        Case::code(
            "slung.hierarchical",
            "Santos Sec. 4.2: the hierarchical load controller (time-scale separation) on the step, on the true load state (on the noisy markers it over-tilts); Sec. 3.2: the hierarchical quadrotor controller on it with the eq. (50) bound on epsilon",
            vec![
                Criterion::le(
                    "final_load_err_m",
                    HIER_FINAL,
                    "hitch requirement: the load ends on its target",
                ),
                Criterion::le(
                    "rms_swing_rad",
                    HIER_SWING,
                    "hitch requirement: the swing stays bounded (0.15 rad measured on clean markers; the backstepping load controller's: 0.09 rad, the quadrotor controller's: 0.28 rad)",
                ),
                Criterion::le(
                    "quad_final_load_err_m",
                    HIER_FINAL,
                    "hitch requirement: the hierarchical quadrotor controller also brings the load to its target",
                ),
                Criterion::ge(
                    "quad_epsilon_bound_eq50",
                    1e-6,
                    "Santos eq. (50): the bound exists (f_m > 0) over the commanded thrust range; it is sufficient only, and far below the epsilon that works",
                ),
            ],
            |c| hierarchical(&c.mcap),
        ),
        Case::code(
            "slung.slack_recovery",
            "a 3 m jump in 1 s with the SE(3) controller: the stop slackens the cable (vehicle drag, drag-free load), the load flies ballistically and the cable snaps taut through an inelastic impulse; the vehicle recovers",
            vec![
                Criterion::ge("slack_episodes", 1.0, "the case's premise: the manoeuvre slackens the cable"),
                Criterion::le(
                    "peak_impulse_ns",
                    SLACK_IMPULSE,
                    "hitch requirement: the taut transition stays gentle (0.22 N s measured)",
                ),
                Criterion::le(
                    "final_err_m",
                    0.01,
                    "hitch requirement: the vehicle holds its target again at the end",
                ),
                Criterion::le(
                    "final_load_err_m",
                    0.02,
                    "hitch requirement: the load hangs still below it again",
                ),
            ],
            |c| slack_recovery(&c.mcap),
        ),
    ]
}
