//! The `trajectory.intercept` case: meet a target moving at constant velocity, known only from
//! noisy observations at 2 Hz.
//!
//! Setup: the target starts at (6, −3, 1.5) m moving at (0.5, 0.8, 0) m/s; its position is
//! observed at 2 Hz with 0.1 m (1σ per axis) noise, drawn from a seeded ChaCha8 RNG, throughout.
//! The 1 kg quad hovers at (0, 0, 1.5) m for the first 4 s (8 observations). From t = 4 s, at
//! every new observation, a constant-velocity least-squares fit of all observations so far
//! predicts the target, and the planner finds the earliest minimum-snap approach within
//! |v| ≤ 3 m/s, |a| ≤ 3 m/s² that meets the prediction with matched position, velocity and
//! acceleration. Each replan starts from the *reference* state (position to jerk) of the
//! previous plan, so the reference stays C³ and the plan does not chase the vehicle's tracking
//! error — the usual receding-horizon practice. Replanning stops 1 s before the meeting. The
//! SE(3) controller flies the chain and then follows the final prediction. Because plans depend
//! only on the observations and the reference, the whole chain is computed before the flight.

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun};
use hitch_control::prelude::*;
use hitch_core::{FlatReference, Trajectory};
use hitch_dynamics::{Multirotor, params};
use hitch_sim::SimError;
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_trajectory::{
    Hover, InterceptOptions, InterceptTrajectory, MotionModel, VehicleStart, fit_target, plan_intercept,
};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::path::Path;

/// True target position (m) at time `t`.
pub fn target_truth(t: f64) -> (Vector3<f64>, Vector3<f64>) {
    let v = Vector3::new(0.5, 0.8, 0.0);
    (Vector3::new(6.0, -3.0, 1.5) + v * t, v)
}

/// Hover until the first plan starts, then each plan from its start time on.
struct Chain {
    hover: Hover,
    plans: Vec<(f64, InterceptTrajectory)>,
    t_plan: f64,
}

impl Trajectory for Chain {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        if t < self.t_plan {
            return self.hover.eval(t);
        }
        let i = self.plans.partition_point(|(t0, _)| *t0 <= t).saturating_sub(1);
        self.plans[i].1.eval(t)
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
}

/// Run the case, logging to `mcap`: the flight, its metrics and the case's details (noise, seed,
/// planner bounds, meeting time, replans).
pub fn run(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let err = |e: String| ValidationError::Sim {
        case: "trajectory.intercept".into(),
        source: SimError::Scenario(e),
    };
    let noise = 0.1;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let n = Normal::new(0.0, noise).map_err(|e| err(e.to_string()))?;
    let t_plan = 4.0;
    let observe = |k: usize, rng: &mut rand_chacha::ChaCha8Rng| {
        let t = 0.5 * k as f64;
        (t, target_truth(t).0 + Vector3::new(n.sample(rng), n.sample(rng), n.sample(rng)))
    };
    let mut obs: Vec<(f64, Vector3<f64>)> = (0..8).map(|k| observe(k, &mut rng)).collect();
    let p0 = Vector3::new(0.0, 0.0, 1.5);
    let opts =
        InterceptOptions { v_max: 3.0, a_max: 3.0, window: (0.5, 20.0), fixed_duration: None, order: 4 };
    let mut start =
        VehicleStart { t: t_plan, p: p0, v: Vector3::zeros(), a: Vector3::zeros(), j: Vector3::zeros() };
    let mut chain: Vec<(f64, InterceptTrajectory)> = Vec::new();
    let mut sigma;
    let mut peaks = (0.0f64, 0.0f64);
    loop {
        let pred =
            fit_target(&obs, MotionModel::ConstantVelocity, Some(noise)).map_err(|e| err(e.to_string()))?;
        let plan = plan_intercept(&start, &pred, &opts).map_err(|e| err(e.to_string()))?;
        sigma = (pred.position_std(plan.t_meet).x, pred.velocity_std(plan.t_meet).x);
        peaks = (peaks.0.max(plan.peaks.0), peaks.1.max(plan.peaks.1));
        let t_next = start.t + 0.5;
        let stop = plan.t_meet - t_next < 1.0;
        chain.push((start.t, plan));
        if stop {
            break;
        }
        // The next observation arrives; replan from the reference state at that time.
        obs.push(observe(obs.len(), &mut rng));
        let r = chain.last().expect("one plan").1.eval(t_next);
        start = VehicleStart { t: t_next, p: r.p, v: r.v, a: r.a, j: r.j };
    }
    let t_meet = chain.last().expect("one plan").1.t_meet;
    let (sigma_p, sigma_v) = sigma;
    let replans = chain.len();

    let p = params::generic_1kg();
    let quad = Multirotor::new(p.clone()).map_err(|e| err(e.to_string()))?;
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).map_err(|e| err(e.to_string()))?;
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust())
        .map_err(|e| err(e.to_string()))?;
    let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
    let x0 = quad.hover_state(p0);
    let reference = Chain { hover: Hover { p: p0, yaw: 0.0 }, plans: chain, t_plan };
    let config = SimConfig {
        duration: t_meet + 3.0,
        trace_period: Some(0.01),
        log_period: Some(0.02),
        ..SimConfig::default()
    };
    let mut sim = Simulation::builder(quad, stack, reference)
        .config(config)
        .log_to(mcap, p.arm_length)
        .build()
        .map_err(|e| ValidationError::Sim { case: "trajectory.intercept".into(), source: e })?;
    let run =
        sim.run(x0).map_err(|e| ValidationError::Sim { case: "trajectory.intercept".into(), source: e })?;
    // The vehicle at the meeting time (first trace sample at or after it) against the truth.
    let row = run
        .trace
        .iter()
        .find(|r| r.t >= t_meet - 1e-9)
        .or(run.trace.last())
        .ok_or_else(|| err("empty trace".into()))?;
    let (tp, tv) = target_truth(row.t);
    let mut m = run.metrics.clone();
    m.insert("meet_time_s", t_meet);
    m.insert("time_to_meet_s", t_meet - t_plan);
    m.insert("meet_pos_err_m", (row.x.p_w - tp).norm());
    m.insert("meet_vel_err_mps", (row.x.v_w - tv).norm());
    // The fit's predicted 1σ error at the meeting time, as a 3-D RMS (√3 × per axis).
    m.insert("predicted_pos_std_m", 3f64.sqrt() * sigma_p);
    m.insert("predicted_vel_std_mps", 3f64.sqrt() * sigma_v);
    m.insert("planned_max_speed_mps", peaks.0);
    m.insert("planned_max_accel_mps2", peaks.1);
    m.insert("replans", replans as f64);
    // The error budget: 3σ of the last fit's 3-D prediction error at the meeting time plus the
    // controller's tracking (5 cm, 0.1 m/s); the criteria require each ratio ≤ 1.
    let pos_bound = 3.0 * 3f64.sqrt() * sigma_p + 0.05;
    let vel_bound = 3.0 * 3f64.sqrt() * sigma_v + 0.1;
    m.insert("meet_pos_err_over_budget", m.get("meet_pos_err_m").unwrap_or(f64::NAN) / pos_bound);
    m.insert("meet_vel_err_over_budget", m.get("meet_vel_err_mps").unwrap_or(f64::NAN) / vel_bound);
    let details = serde_json::json!({
        "seed": 42, "observation_noise_m": noise, "observation_rate_hz": 2.0, "t_plan_s": t_plan,
        "v_max_mps": opts.v_max, "a_max_mps2": opts.a_max, "meet_time_s": t_meet, "replans": replans,
        "predicted_pos_std_per_axis_m": sigma_p, "predicted_vel_std_per_axis_mps": sigma_v,
    });
    let metrics = m;
    Ok(CaseOutput { metrics, runs: vec![CaseRun { label: "flight".into(), result: run }], details })
}
