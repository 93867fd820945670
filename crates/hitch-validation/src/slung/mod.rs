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
use hitch_control::prelude::*;
use hitch_core::slung::LoadSignal;
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_scenario::families::slung::LoadMarkers;
use hitch_scenario::families::slung::SlungProbe;
use hitch_sim::RunResult;
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_sim::metrics::Metrics;
use hitch_sim::sensors::TruthSignal;
use hitch_trajectory::load::{AsFlat, LoadStep};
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

/// A simulation error of a slung case.
fn sim_err(e: hitch_sim::SimError) -> ValidationError {
    ValidationError::Sim { case: "slung".into(), source: e }
}

/// A parameter error of a slung case.
fn perr(e: hitch_core::ParamError) -> ValidationError {
    sim_err(e.into())
}

/// The load's positions along a run, `(t, x_L)`.
pub type LoadTrack = Vec<(f64, Vector3<f64>)>;

/// Fly the step with `which`; the run and the load's positions.
pub fn fly(which: Flown, mcap: Option<&Path>) -> Result<(RunResult, LoadTrack), ValidationError> {
    let p = vehicle();
    let (plant, alloc, vehicle_model) = parts()?;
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
    let rate = RateController { model: vehicle_model, k: Vector3::new(20.0, 20.0, 10.0) };
    let (run, probe) = match which {
        Flown::Quad => {
            // The quadrotor controller's model carries the load's weight (total mass).
            let model = VehicleModel::new(p.mass + LOAD_MASS, p.inertia.diagonal()).map_err(perr)?;
            let stack = QuadBackstepping::new(model, BacksteppingGains::paper())
                .map_err(perr)?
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
                .map_err(perr)?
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
    let mut m = hitch_scenario::families::slung::load_step_metrics(loads, &from, &to, 1.0);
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
    let p = vehicle();
    let quad = Multirotor::new(p.clone()).map_err(perr)?;
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).map_err(perr)?;
    let plant =
        SlungLoad::new(quad, SlungLoadParams { load_mass: LOAD_MASS, cable_length: CABLE, hybrid: true })
            .map_err(perr)?;
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).map_err(perr)?;
    Ok((plant, alloc, model))
}

/// `slung.hierarchical`: the hierarchical load controller on the step (true load state, 100 Hz),
/// with the step metrics; and the hierarchical quadrotor controller on the same step with the
/// eq. (50) bound on `ε` over the thrust range it commanded.
pub fn hierarchical(mcap: &Path) -> Result<CaseOutput, ValidationError> {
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

// Criteria of our own, set from what we measured (see the cases' docs).
const CIRCLE_RMS: f64 = 0.01;
const CIRCLE_MAX: f64 = 0.02;
const EIGHT_RMS: f64 = 0.025;
const EIGHT_FF_RATIO: f64 = 0.1;
const HIER_FINAL: f64 = 0.01;
const HIER_SWING: f64 = 0.2;
const SLACK_IMPULSE: f64 = 0.35;

mod maneuvers;
pub use maneuvers::{circle, circle_load, eight, geometric_flatness, slack_recovery};

/// The slung-load cases.
pub fn cases() -> Vec<crate::Case> {
    use crate::{Case, Criterion};
    let cases = vec![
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
    ];
    cases.into_iter().map(|c| c.with_figure(figure())).collect()
}

/// The slung-load cases' figure, from each case's log: the load and the vehicle against the
/// reference (the load's under a load controller, the vehicle's under a vehicle controller),
/// the swing and the cable's tension.
fn figure() -> Vec<crate::plot::Panel> {
    use crate::plot::Panel;
    vec![
        Panel::new(
            "x [m]",
            &[
                ("/reference", "p/0", "reference x"),
                ("/load", "x", "load x"),
                ("/state", "p_w/0", "vehicle x"),
            ],
        ),
        Panel::new(
            "z [m]",
            &[
                ("/reference", "p/2", "reference z"),
                ("/load", "z", "load z"),
                ("/state", "p_w/2", "vehicle z"),
            ],
        ),
        Panel::new("swing [rad]", &[("/load", "swing", "cable swing from the vertical")]),
        Panel::new("tension [N]", &[("/load", "tension", "cable tension")]),
    ]
}
