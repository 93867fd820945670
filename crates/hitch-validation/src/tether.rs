//! The tether cases (Tognon & Franchi, IFAC 2017, Sec. 5) that need code of their own:
//! `tether.robustness_sweep`, the parameter-error sweep behind the paper's "stable […] up to a
//! parametric variation of 50 %. Above the system becomes unstable".
//!
//! The sweep flies the case-b patrol (`tether_case_b`) with every parameter of the
//! controller's model scaled by `1 + e` (vehicle mass and inertia, winch inertia, radius and
//! torque), for `e ≥ 0` and for `−e`, on a grid of 0.05 and then bisected to 0.005 at the first
//! failure. A run *holds* when it completes (no divergence: the harness's over-tilt, speed and
//! position limits), the link never goes slack, the controller reports no fault, and the
//! errors after the 10 s transient stay bounded (the largest length error over the second half
//! of the scored time is at most twice that over the first half: no growth). `max_stable_param_err_pos` and
//! `_neg` are the largest `e` below which every run holds in each direction;
//! `max_stable_param_err` is the smaller.
//!
//! Why the two directions differ so much: under a model error the controller's estimate of
//! `q̈` (from its model, as in the paper's `ÿ_q = M̄(a + a_u)`) is biased, and the outer loop
//! of eq. 13 turns a bias `Δl̈` into a static length error `k₂/k₀ Δl̈ = 5.8 s² · Δl̈` with the
//! paper's poles. A model heavier than the vehicle (`e > 0`) lets the vehicle out; a lighter
//! one (`e < 0`) pulls it in, and starting 0.5 m from the winch the patrol's take-off then
//! meets the singular `l → 0` within a few seconds.

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun};
use crate::scenarios::shipped;
use hitch_sim::RunResult;
use hitch_sim::harness::Termination;
use hitch_sim::metrics::Metrics;
use hitch_sim::scenario::{RunOptions, Scenario};
use serde_json::json;
use std::path::Path;

/// Grid step of the sweep.
pub const SWEEP_STEP: f64 = 0.05;
/// Resolution of the bisection at the first failure.
pub const SWEEP_RESOLUTION: f64 = 0.005;
/// Largest error swept (the paper's limit is 0.5; beyond 1 the model's parameters would change
/// sign).
pub const SWEEP_MAX: f64 = 0.95;

/// One run of the sweep.
fn fly(e: f64, mcap: Option<&Path>) -> Result<(bool, RunResult), ValidationError> {
    let sim = |s| ValidationError::Sim { case: "tether.robustness_sweep".into(), source: s };
    let mut file = Scenario::from_toml(shipped("tether_case_b").expect("shipped")).map_err(sim)?.file;
    let t = file.tether.as_mut().expect("a tether scenario");
    t.model_error.all = Some(e);
    let scenario = Scenario::from_file(file).map_err(sim)?;
    let run =
        scenario.run(RunOptions { out: mcap.map(Path::to_path_buf), ..Default::default() }).map_err(sim)?;
    Ok((holds(&run), run))
}

/// Does a run hold (see the module docs)?
fn holds(run: &RunResult) -> bool {
    let m = &run.metrics;
    let completed = matches!(run.termination, Termination::Completed);
    let taut = m.get("link_slack_steps") == Some(0.0);
    let no_fault = run.faults.is_empty();
    let bounded = m.get("max_l_err_m").is_some_and(|v| v.is_finite())
        && m.get("late_to_early_err_ratio").is_some_and(|r| r <= 2.0);
    completed && taut && no_fault && bounded
}

/// A run of the sweep: the signed error, whether it held, its largest length error (m).
type Flown = (f64, bool, f64);

/// The largest `e` in direction `sign` below which every run holds, and the runs flown.
fn limit(sign: f64) -> Result<(f64, Vec<Flown>), ValidationError> {
    let mut flown = Vec::new();
    let mut ok = 0.0;
    let mut k = 1;
    let mut bad = None;
    while k as f64 * SWEEP_STEP <= SWEEP_MAX + 1e-12 {
        let e = k as f64 * SWEEP_STEP;
        let (h, run) = fly(sign * e, None)?;
        flown.push((sign * e, h, run.metrics.get("max_l_err_m").unwrap_or(f64::NAN)));
        if !h {
            bad = Some(e);
            break;
        }
        ok = e;
        k += 1;
    }
    if let Some(mut hi) = bad {
        let mut lo = ok;
        while hi - lo > SWEEP_RESOLUTION {
            let mid = 0.5 * (lo + hi);
            let (h, run) = fly(sign * mid, None)?;
            flown.push((sign * mid, h, run.metrics.get("max_l_err_m").unwrap_or(f64::NAN)));
            if h {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        ok = lo;
    }
    Ok((ok, flown))
}

/// `tether.robustness_sweep`; see the module docs. The logged run is the last one that holds
/// in the positive direction.
pub fn robustness_sweep(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let (pos, flown_pos) = limit(1.0)?;
    let (neg, flown_neg) = limit(-1.0)?;
    let (_, run) = fly(pos, Some(mcap))?;
    let mut m = Metrics::new();
    m.insert("max_stable_param_err", pos.min(neg));
    m.insert("max_stable_param_err_pos", pos);
    m.insert("max_stable_param_err_neg", neg);
    m.insert("runs", (flown_pos.len() + flown_neg.len() + 1) as f64);
    m.insert("max_l_err_at_limit_m", run.metrics.get("max_l_err_m").unwrap_or(f64::NAN));
    let table: Vec<_> = flown_pos
        .iter()
        .chain(&flown_neg)
        .map(|(e, h, l)| json!({"param_err": e, "holds": h, "max_l_err_m": l}))
        .collect();
    let details = json!({
        "scenario": "tether_case_b",
        "varied": "every parameter of the controller's model scaled by 1 + e: mass, inertia, winch inertia, radius, torque",
        "grid_step": SWEEP_STEP, "resolution": SWEEP_RESOLUTION, "max": SWEEP_MAX,
        "runs": table,
    });
    Ok(CaseOutput {
        metrics: m,
        runs: vec![CaseRun { label: format!("e = {pos:.3}"), result: run }],
        details,
    })
}

/// The tether cases, in report order.
pub fn cases() -> Vec<crate::Case> {
    use crate::{Case, Criterion};
    let paper = "Tognon & Franchi 2017";
    vec![
        Case::scenario(
            "tether.case_a_initial_error",
            "Tognon & Franchi Fig. 3 (case a): the 50 s patrol on a ground vehicle driving a 4 m x 2 m rectangle, from initial errors of 0.5 m, 10 deg elevation, 5 deg azimuth; exact model, 1 kHz",
            "tether_case_a",
            vec![
                Criterion::ge("convergence_rate", 0.45, &format!("{paper}, Sec. 5: the slowest designed pole, 0.5 1/s, -10 % (fitted over 6-14 s; a linear error system decays at its slowest pole's rate)")),
                Criterion::le("convergence_rate", 0.55, &format!("{paper}, Sec. 5: the slowest designed pole, 0.5 1/s, +10 %")),
                Criterion::ge("link_force_at_rest_n", 5.0 - 1e-6, &format!("{paper}, Sec. 5 case a: the link force \"is exactly equal to f_L* [5 N] whenever l'' is zero\" (worst crossing)")),
                Criterion::le("link_force_at_rest_n", 5.0 + 1e-6, &format!("{paper}, Sec. 5 case a: exactly f_L* = 5 N whenever l'' = 0")),
                Criterion::ge("min_link_force_n", 4.5, &format!("{paper}, Sec. 5 case a: \"always positive and close to f_L*\"; hitch requirement: within 10 % (4.78-5.27 N measured)")),
                Criterion::le("max_link_force_n", 5.5, "hitch requirement: within 10 % of f_L* = 5 N (5.27 N measured)"),
                Criterion::le("max_l_err_m", 0.02, "hitch requirement: what the designed linear error dynamics leave of the initial error at 10 s, 0.013 m measured, +50 %"),
                Criterion::le("max_phi_err_rad", 0.007, "hitch requirement: the linear error dynamics' remainder at 10 s, 0.0046 rad measured, +50 %"),
                Criterion::le("max_delta_err_rad", 0.0035, "hitch requirement: the linear error dynamics' remainder at 10 s, 0.0023 rad measured, +50 %"),
            ],
        ),
        Case::scenario(
            "tether.case_b_parameters",
            "Tognon & Franchi Fig. 4 (case b): the patrol with every parameter of the controller's model 5 % off",
            "tether_case_b",
            vec![
                Criterion::le("late_to_early_err_ratio", 2.0, &format!("{paper}, Sec. 5 case b: \"the error does not go to zero\" but \"remains always bounded\" (no growth after the transient)")),
                Criterion::ge("min_link_force_n", 4.5, "hitch requirement: the link stays taut, within 10 % of f_L* (4.78 N measured)"),
                Criterion::le("max_l_err_m", 0.65, "hitch requirement: the static error k2/k0 x (the model's l'' bias) = 5.8 s^2 x 0.09 m/s^2 = 0.5 m predicts it; 0.59 m measured, +10 % (the paper's Fig. 4 plots position errors up to about 0.8 m)"),
                Criterion::le("max_phi_err_rad", 0.5, "hitch requirement: 0.455 rad measured, +10 %"),
                Criterion::le("max_delta_err_rad", 0.31, "hitch requirement: 0.281 rad measured, +10 %"),
            ],
        ),
        Case::code(
            "tether.robustness_sweep",
            "Tognon & Franchi Sec. 5 case b, extended: the patrol with every model parameter off by +e and by -e, e swept until the closed loop fails (grid 0.05, bisected to 0.005)",
            vec![
                Criterion::ge("max_stable_param_err", 0.5, &format!("{paper}, Sec. 5: \"stable showing acceptable tracking errors up to a parametric variation of 50 %\""))
                    .known_deviation("hitch holds +e up to the sweep's end but fails at about -0.07: a model lighter than the vehicle biases the controller's l'' estimate, which the paper's poles turn into a static length error of 5.8 s^2 x the bias, and from the take-off 0.5 m off the winch that pulls the vehicle onto the singular l = 0. The paper does not say which way its parameters varied, nor how it judged stability"),
                Criterion::ge("max_stable_param_err_pos", 0.5, &format!("{paper}, Sec. 5: stable up to 50 % (the parameters scaled up)")),
            ],
            |c| robustness_sweep(&c.mcap),
        ),
        Case::scenario(
            "tether.case_c_noise",
            "Tognon & Franchi Fig. 5 (case c): the patrol with Gaussian noise on the encoders (1 mm, 0.1 deg; 1 cm/s, 1 deg/s) and on the attitude and rate the controller sees (0.5 deg, 0.01 rad/s)",
            "tether_case_c",
            vec![
                Criterion::le("rms_l_err_m", 0.013, &format!("{paper}, Sec. 5 case c: the error \"remains always bounded\"; hitch requirement: 0.0086 m measured, +50 % (the paper's noise levels are not given; ours are stated in the scenario)")),
                Criterion::le("rms_phi_err_rad", 0.018, "hitch requirement: 0.012 rad measured, +50 %"),
                Criterion::le("rms_delta_err_rad", 0.0125, "hitch requirement: 0.0082 rad measured, +50 %"),
                Criterion::le("max_l_err_m", 0.038, "hitch requirement: 0.025 m measured, +50 %"),
                Criterion::ge("min_link_force_n", 4.5, "hitch requirement: the link stays taut, within 10 % of f_L*"),
            ],
        ),
        Case::scenario(
            "tether.case_d_motor_lag",
            "Tognon & Franchi Fig. 6 (case d): the patrol with the thrust and torques through first-order actuators of 0.2 s",
            "tether_case_d",
            vec![
                Criterion::le("max_l_err_m", 0.02, &format!("{paper}, Sec. 5 case d: \"a very small tracking error\"; hitch requirement: 0.012 m measured, +50 %")),
                Criterion::le("max_phi_err_rad", 0.035, "hitch requirement: 0.023 rad (1.3 deg) measured, +50 %"),
                Criterion::le("max_delta_err_rad", 0.048, "hitch requirement: 0.032 rad measured, +50 %"),
                Criterion::le("max_yaw_err_rad", 0.0045, "hitch requirement: 0.003 rad measured, +50 %"),
                Criterion::ge("min_link_force_n", 4.5, "hitch requirement: the link stays taut, within 10 % of f_L*"),
            ],
        ),
        Case::scenario(
            "tether.tension_bounded_plan",
            "Tognon & Franchi Sec. 4.1: minimum snap through four link-coordinate waypoints with f_L in [2, 8] N (an l'' interval), flown in closed loop on the patrolling platform",
            "tether_plan",
            vec![
                Criterion::ge("min_link_force_n", 1.99, &format!("{paper}, Sec. 4.1: f_L >= f_min = 2 N through the l'' bound; 10 mN for the solver's tolerance (3 mN) and the 1 ms command hold")),
                Criterion::le("max_link_force_n", 8.01, &format!("{paper}, Sec. 4.1: f_L <= f_max = 8 N, likewise")),
                Criterion::le("max_l_err_m", 0.001, "hitch requirement: on the plan from the start (0.56 mm measured, the command hold)"),
            ],
        ),
        Case::scenario(
            "tether.ship_deck",
            "The tether controller holding 2 m out at 60 deg above a ship deck heaving 0.3 m, rolling 5 deg and pitching 2 deg while moving ahead at 1 m/s, from an initial error",
            "tether_ship_deck",
            vec![
                Criterion::le("max_l_err_m", 0.008, "hitch requirement: 0.0053 m measured after the 10 s transient, +50 % (exact model and platform feed)"),
                Criterion::le("max_phi_err_rad", 0.004, "hitch requirement: 0.0026 rad measured, +50 %"),
                Criterion::le("max_delta_err_rad", 0.0024, "hitch requirement: 0.0016 rad measured, +50 %"),
                Criterion::ge("min_link_force_n", 4.5, "hitch requirement: the link stays taut, within 10 % of f_L*"),
            ],
        ),
    ]
}
