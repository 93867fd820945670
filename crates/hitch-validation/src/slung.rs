//! The slung-load step cases (Santos, *Load transportation using rotary-wing UAVs*, Sec. 6,
//! Figs. 8–9): the same load step flown by the quadrotor backstepping controller, which treats
//! the load as a disturbance, and by the load backstepping controller.
//!
//! Our vehicle and load, chosen within the paper's class (its digits of mass and length are lost
//! in the text): the 1 kg `generic_1kg` quadrotor with rotors up to 900 rad/s (32 N in all, a
//! thrust-to-weight of 2.8 with the load), a 0.2 kg load on a 0.5 m cable, no drag. The step:
//! the load from (0, 0, 1.5) m to (1, 0, 1.5) m over 2 s (a degree-5 smooth step) from 1 s;
//! the quadrotor controller's reference is the load's raised by the cable. Rate loop gains 20,
//! 20, 10 s⁻¹, control and physics at 1 kHz (the load controller's attitude feedforward needs
//! it), 10 s.
//!
//! Metrics of each controller: `settling_time_5pct_s` (from the step's onset until the load
//! stays within 5 % of the step of its target) and `overshoot_pct` of the load position, and
//! the probe's `rms_swing_rad`, `rms_q_horizontal`, `swing_settling_time_s` (into 2°).

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun};
use hitch_control::backstepping::{BacksteppingGains, QuadBackstepping};
use hitch_control::load_backstepping::{LoadBackstepping, LoadGains};
use hitch_control::prelude::*;
use hitch_core::slung::LoadSignal;
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_sim::RunResult;
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_sim::metrics::Metrics;
use hitch_sim::sensors::TruthSignal;
use hitch_sim::slung::SlungProbe;
use hitch_trajectory::SmoothStep;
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
    MultirotorParams { rotor_speed_max: 900.0, drag_quadratic: Vector3::zeros(), ..params::generic_1kg() }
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
        control_period: 0.001,
        log_period: mcap.map(|_| 0.02),
        ..SimConfig::default()
    };
    let probe = SlungProbe::new(1.0, 2f64.to_radians());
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
            let step = SmoothStep {
                from: from + up,
                to: to + up,
                yaw_from: 0.0,
                yaw_to: 0.0,
                t0: 1.0,
                duration: 2.0,
            };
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
            let step = SmoothStep { from, to, yaw_from: 0.0, yaw_to: 0.0, t0: 1.0, duration: 2.0 };
            let mut b = Simulation::builder(plant, stack, step)
                .aux(TruthSignal::<LoadSignal>::default())
                .probe(probe)
                .config(cfg);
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
        "rate_gains": [20.0, 20.0, 10.0], "control_period_s": 0.001,
    })
}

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
                    "hitch requirement: the load ends on its target to 1 cm (5.6 mm measured: its swing is still dying out)",
                ),
                Criterion::le(
                    "settling_time_5pct_s",
                    5.0,
                    "hitch requirement: the load within 5 % of the step 5 s after its onset (4.5 s measured; the load controller: 1.5 s)",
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
                    0.02,
                    "hitch requirement: the load ends within 2 cm of its target (1 cm measured; the controller's derivative simplifications leave a slow tail)",
                ),
            ],
            |c| step_load(&c.mcap),
        ),
    ]
}
