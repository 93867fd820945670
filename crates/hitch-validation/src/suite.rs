//! The cases of the suite, built at run time.

use crate::case::{Case, CaseOutput, CaseRun, Criterion, Tolerance, run_shipped, scenario_details};
use hitch_sim::metrics::Metrics;
use serde_json::json;

/// Seeds of the hover Monte Carlo (`core.hover_seeds`).
///
/// Eight runs: enough to show the hover requirement holds seed after seed and to estimate the
/// run-to-run spread of the mean to about ±25 % (the relative standard error of a standard
/// deviation from n = 8 is 1/√(2(n−1)) ≈ 0.27), which is all its regression tolerance needs.
pub const HOVER_SEEDS: [u64; 8] = [1, 2, 3, 4, 5, 6, 7, 8];

/// Run-to-run spread of the hover metrics, measured over seeds 1–16 of the `hover` scenario
/// (`hitch run hover --seed N`): σ/mean = 9.4 % (`rms_pos_err_after_2s_m`), 12.8 %
/// (`max_pos_err_m`), at most 13 % for every metric.
const HOVER_SPREAD: f64 = 0.13;

/// RotorPy 3.0.0's position-error RMS after 2 s on its Crazyflie circle, run here with
/// `xtask/compare_rotorpy.py` (`cargo xtask compare rotorpy`): 0.014037 m.
pub const ROTORPY_CIRCLE_RMS: f64 = 0.01404;

const ROTORPY_PARITY: &str =
    "parity: within 5 % of RotorPy 3.0.0 on the same case, 0.01404 m (xtask/compare_rotorpy.py, run here)";

/// Every case of the suite, in report order.
pub fn cases() -> Vec<Case> {
    let mut all = core_cases();
    all.extend(crate::tether::cases());
    all.extend(crate::slung::cases());
    all.extend(crate::contact::cases());
    all.extend(crate::matrix::cases(&hitch_scenario::Registry::standard()));
    all
}

/// The cases of the core, trajectory, Freyja and estimation groups.
fn core_cases() -> Vec<Case> {
    let hover_req_rms =
        "hitch requirement: within 5x the 1 mm mocap position noise (no paper figure for this case)";
    let hover_req_max = "hitch requirement: no excursion beyond 2 cm while hovering on mocap";
    vec![
        Case::scenario(
            "core.hover",
            "1 kg quad hovering at 1 m on an IMU + mocap filter (IMU 200 Hz, mocap 100 Hz, 1 mm noise)",
            "hover",
            vec![
                Criterion::le("rms_pos_err_after_2s_m", 0.005, hover_req_rms),
                Criterion::le("max_pos_err_m", 0.02, hover_req_max),
            ],
        )
        .with_tolerance(Tolerance::noisy(
            3.0 * HOVER_SPREAD,
            1e-9,
            "3 sigma of the run-to-run spread over 16 seeds (sigma/mean <= 13 % for every metric): \
             a change that only redraws the noise stays inside",
        )),
        hover_seeds(hover_req_rms, hover_req_max),
        Case::scenario(
            "core.circle_crazyflie_rotorpy",
            "RotorPy 3.0's Crazyflie circle (1.5 m, 6 s, started on the reference, 100 Hz), hitch configured as RotorPy's SE3Control: a parity case",
            "circle_crazyflie_rotorpy",
            vec![
                Criterion::ge("rms_pos_err_after_2s_m", 0.95 * ROTORPY_CIRCLE_RMS, ROTORPY_PARITY),
                Criterion::le("rms_pos_err_after_2s_m", 1.05 * ROTORPY_CIRCLE_RMS, ROTORPY_PARITY),
            ],
        ),
        Case::scenario(
            "core.circle_crazyflie",
            "The same circle flown by hitch's full SE(3) on RotorPy's gains (rotor-drag compensation, body-rate feedforward)",
            "circle_crazyflie",
            vec![Criterion::le(
                "rms_pos_err_after_2s_m",
                ROTORPY_CIRCLE_RMS,
                "no worse than RotorPy 3.0.0 on the same case: 0.01404 m (xtask/compare_rotorpy.py, run here)",
            )],
        ),
        Case::scenario(
            "core.figure8",
            "F450-class quad on a 4 m x 2 m figure-eight with 0.5 m climb, 10 s period, SE(3) with flatness feedforward",
            "figure8",
            vec![
                Criterion::le(
                    "rms_pos_err_after_2s_m",
                    0.05,
                    "hitch requirement: 5 cm RMS at up to 1.5 m/s on a 1.2 kg vehicle with 50 ms motors (no paper figure)",
                ),
                Criterion::le("max_pos_err_m", 0.15, "hitch requirement: 15 cm worst case including the ramp-in"),
            ],
        ),
        Case::scenario(
            "trajectory.minsnap_waypoints",
            "10-waypoint 3-D course, minimum snap within |v| <= 2 m/s, |a| <= 3 m/s^2 (clarabel), flown by SE(3) on the 1 kg quad",
            "minsnap_waypoints",
            vec![
                Criterion::le(
                    "max_constraint_violation",
                    1e-3,
                    "hitch requirement (issue #3): bounds hold on a 10x finer grid to the solver's stated tolerance, 1e-3 of the bound",
                ),
                Criterion::le("planned_max_speed_mps", 2.002, "the scenario's speed bound, 2 m/s, within the 1e-3 tolerance"),
                Criterion::le(
                    "planned_max_accel_mps2",
                    3.003,
                    "the scenario's acceleration bound, 3 m/s^2, within the 1e-3 tolerance",
                ),
                Criterion::le("max_speed_mps", 2.1, "hitch requirement: the flown speed stays within 5 % of the planned bound"),
                Criterion::le(
                    "rms_pos_err_m",
                    0.03,
                    "hitch requirement: 3 cm RMS tracking of a 2 m/s minimum-snap course on a 1 kg quad (no paper figure)",
                ),
            ],
        )
        // The constraint violation sits at the solver's tolerance (about 1e-7 of the bound):
        // a floor of 1e-4 (a tenth of the criterion) keeps solver-level jitter from failing.
        .with_tolerance(Tolerance::noisy(
            0.02,
            1e-4,
            "deterministic: 2 %, with a 1e-4 floor for the solver-tolerance-level constraint violation",
        )),
        Case::code(
            "trajectory.intercept",
            "Meet a target moving at 0.94 m/s known from 2 Hz observations with 0.1 m noise: fit, minimum-snap intercept within 3 m/s and 3 m/s^2, SE(3) flight",
            vec![
                Criterion::le(
                    "meet_pos_err_over_budget",
                    1.0,
                    "budget = 3x the last fit's predicted 3-D position error at the meeting time (predicted_pos_std_m, from 0.1 m noise at 2 Hz) + 5 cm tracking (hitch requirement)",
                ),
                Criterion::le(
                    "meet_vel_err_over_budget",
                    1.0,
                    "budget = 3x the last fit's predicted 3-D velocity error (predicted_vel_std_mps) + 0.1 m/s tracking (hitch requirement)",
                ),
                Criterion::le("planned_max_speed_mps", 3.0, "the planner's speed bound"),
                Criterion::le("planned_max_accel_mps2", 3.0, "the planner's acceleration bound"),
            ],
            |c| crate::intercept::run(&c.mcap),
        ),
        Case::code(
            "freyja.hover_wind",
            "Freyja Fig. 3: 1.2 kg F450 holding a point in a gusty 5 m/s wind, model mass +0.1 kg, ESKF on IMU + RTK-GNSS (5 Hz, 80 ms); LQG bias compensation switched on at 30 s",
            vec![
                Criterion::ge(
                    "mean_err3d_comp_off_m",
                    0.5,
                    "Freyja paper, Sec. IV-A / Fig. 3: errors \"typically over 0.5 m when the compensation is inactive\"",
                ),
                Criterion::le(
                    "mean_err3d_comp_on_m",
                    0.125,
                    "Freyja paper, Sec. IV-A / Fig. 3: \"diminishes to an average of about 0.125 m\" with compensation (no worse than the paper)",
                ),
                Criterion::le(
                    "bias_settling_time_s",
                    2.0,
                    "Freyja paper, Sec. IV-A: \"the estimator converges to its steady value within 2 s of activation\" (here: first within 10 % of its steady value)",
                ),
            ],
            |c| crate::freyja::hover_wind(&c.mcap),
        ),
        Case::code(
            "freyja.circles",
            "Freyja Figs. 4-5: 1.5 m circle, rate rising to 10 m/s^2 lateral, 2.5 m/s wind from north, ESKF on IMU + RTK-GNSS; flown by feedback only, + feedforward, + bias compensation (same seed)",
            vec![
                Criterion::ge(
                    "p95_lat_err_fb_m",
                    0.75,
                    "Freyja paper, Sec. IV-B / Fig. 5: feedback-only lateral errors \"between 0.75-2 m\"",
                ),
                Criterion::le("p95_lat_err_fb_m", 2.0, "Freyja paper, Sec. IV-B / Fig. 5: feedback only, 0.75-2 m"),
                Criterion::le(
                    "p95_lat_err_lqg_m",
                    0.2,
                    "Freyja paper, Sec. IV-B / Fig. 5: with feedforward and LQG bias compensation \"less than 0.2 m\"",
                ),

                Criterion::le(
                    "median_lat_err_lqg_m",
                    0.2,
                    "Freyja paper, Sec. IV-B / Fig. 5: the full system's error distribution lies under 0.2 m (its centre, here)",
                ),
            ],
            |c| crate::freyja::circles(&c.mcap),
        ),
        Case::code(
            "freyja.docking",
            "Freyja Figs. 6-7: meet a target on a zipline (2.5 m/s, 5 m sag) known from 5 Hz single-point GNSS fixes (1.5 m / 3 m, 30 % lost) and, within 3 m, a 10 Hz relative sensor; intercept planned and replanned in the loop, flown by Freyja's LQG on the ESKF; 10 seeds",
            vec![
                Criterion::le(
                    "worst_plan_to_dock_time_s",
                    8.0,
                    "Freyja paper, abstract and Sec. IV-C / Fig. 7: \"planning and interception occurring in under 8 s\" (every seed)",
                ),
                Criterion::le(
                    "worst_dock_pos_err_m",
                    0.1,
                    "hitch requirement: within 10 cm of the target at the meeting, every seed (a docking mechanism's capture radius; the paper gives no figure; 7.4 cm measured)",
                ),
                Criterion::le(
                    "worst_dock_vel_err_mps",
                    0.2,
                    "hitch requirement: relative speed at the meeting under 0.2 m/s, every seed (13 cm/s measured)",
                ),
                Criterion::le(
                    "worst_dock_ref_err_m",
                    0.04,
                    "hitch requirement: the final plan meets the true target within 2 sigma of the vehicle's own RTK estimate (2 cm), every seed (2.9 cm measured; GNSS alone: up to 2 m)",
                ),
                Criterion::le("worst_planned_max_speed_mps", 5.0 + 1e-6, "the planner's speed bound, 5 m/s"),
                Criterion::le("worst_planned_max_accel_mps2", 4.0 + 1e-6, "the planner's acceleration bound, 4 m/s^2"),
            ],
            |c| crate::docking::run(&c.mcap),
        ),
        Case::code(
            "estimation.ekf_consistency",
            "Error-state EKF on IMU + RTK-GNSS (5 Hz, 80 ms) in a figure-eight, Monte Carlo over 50 seeds from the filter's prior: ANEES, a planted 10 m outlier, a 10 s GNSS outage",
            ekf_consistency_criteria(),
            |c| crate::consistency::ekf_consistency(&c.mcap),
        ),
    ]
}

/// The criteria of `estimation.ekf_consistency` ([`crate::consistency`]).
fn ekf_consistency_criteria() -> Vec<Criterion> {
    use crate::consistency::RUNS;
    use hitch_estimation::chi2;
    let n = RUNS as f64;
    let (lo, hi) = (chi2::quantile(0.025, 9.0 * n) / n, chi2::quantile(0.975, 9.0 * n) / n);
    let anees_src = format!(
        "Bar-Shalom, Li & Kirubarajan 2001, Sec. 5.4.2: for {RUNS} runs of a consistent filter, {RUNS} ANEES is \
         chi-square with 9 x {RUNS} dof, 95 % interval [{lo:.3}, {hi:.3}] (applied to the time mean, which varies less: conservative)"
    );
    vec![
        Criterion::ge("anees", lo, &anees_src),
        Criterion::le("anees", hi, &anees_src),
        Criterion::ge(
            "anees_in_bounds_pct",
            90.0,
            "Bar-Shalom et al. 2001, Sec. 5.4.2: a consistent filter's ANEES lies in its 95 % interval at about 95 % of \
             the times; 90 % allows for the correlation of the samples (0.5 s apart) in time (hitch requirement)",
        ),
        Criterion::ge(
            "outliers_rejected",
            n,
            "issue #8: the planted 10 m GNSS outlier is rejected by the chi-square gate, in every run",
        ),
        Criterion::ge(
            "gnss_false_rejections_p_value",
            0.01,
            "the gate at probability 0.999 rejects 0.1 % of clean fixes when its innovation covariance is right: the \
             count is Poisson, two-sided p >= 0.01 (hitch requirement)",
        ),
        Criterion::le(
            "dropout_reconverge_time_s",
            1.5,
            "issue #8 asks for a stated time: every position axis back within 3 sigma of its pre-outage level within \
             1.5 s (7 RTK fixes at 5 Hz) of a 10 s outage's end, in every run (hitch requirement; 1.1 s measured)",
        ),
        Criterion::le("runs_failed", 0.0, "every run completes with a positive-definite covariance"),
    ]
}

/// `core.hover_seeds`: the hover case over [`HOVER_SEEDS`]; the requirement must hold for the
/// worst seed, and the mean and spread are reported (the mean's tolerance is 3σ/√n).
fn hover_seeds(req_rms: &'static str, req_max: &'static str) -> Case {
    let n = HOVER_SEEDS.len();
    let id = format!("core.hover_seeds{n}");
    let title = format!(
        "core.hover over {n} seeds: the requirement holds for every seed; mean and spread of the error"
    );
    let criteria = vec![
        Criterion::le("worst_rms_pos_err_after_2s_m", 0.005, &format!("{req_rms}, for every seed")),
        Criterion::le("worst_max_pos_err_m", 0.02, &format!("{req_max}, for every seed")),
    ];
    let tol = 3.0 * HOVER_SPREAD / (n as f64).sqrt();
    Case::code(id, title, criteria, |c| {
        let mut runs = Vec::new();
        let mut per_seed = Vec::new();
        for (i, &seed) in HOVER_SEEDS.iter().enumerate() {
            // The first seed's run is logged (the case's MCAP file) and drawn.
            let mcap = (i == 0).then_some(c.mcap.as_path());
            let (scenario, run) = run_shipped(&c.id, "hover", Some(seed), mcap)?;
            if i == 0 {
                per_seed.push(json!({"scenario": scenario_details("hover", &scenario)}));
            }
            runs.push(CaseRun { label: format!("seed {seed}"), result: run });
        }
        let mut m = Metrics::new();
        let mut seeds = Vec::new();
        for name in ["rms_pos_err_after_2s_m", "max_pos_err_m"] {
            let v: Vec<f64> = runs.iter().map(|r| r.result.metrics.get(name).unwrap_or(f64::NAN)).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0);
            m.insert(&format!("mean_{name}"), mean);
            m.insert(&format!("std_{name}"), var.sqrt());
            m.insert(&format!("worst_{name}"), v.iter().copied().fold(f64::NAN, f64::max));
            seeds.push((name, v));
        }
        let per: Vec<_> = HOVER_SEEDS
            .iter()
            .enumerate()
            .map(|(i, s)| json!({"seed": s, "rms_pos_err_after_2s_m": seeds[0].1[i], "max_pos_err_m": seeds[1].1[i]}))
            .collect();
        let details = json!({"seeds": HOVER_SEEDS, "per_seed": per, "base": per_seed});
        Ok(CaseOutput { metrics: m, runs, details })
    })
    .with_tolerance(Tolerance::noisy(
        tol,
        1e-9,
        "3 sigma of the mean of 8 seeds: 3 x 13 % / sqrt(8) (spread measured over 16 seeds); the spread itself \
         (std_*) 3 x 27 %, the standard error of a standard deviation from 8 samples; the worst seed 3 x 13 %",
    )
    .with_override("std_rms_pos_err_after_2s_m", 0.81)
    .with_override("std_max_pos_err_m", 0.81)
    .with_override("worst_rms_pos_err_after_2s_m", 3.0 * HOVER_SPREAD)
    .with_override("worst_max_pos_err_m", 3.0 * HOVER_SPREAD))
}
