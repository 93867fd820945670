//! The tether cases (Tognon & Franchi, IFAC 2017, Sec. 5) that need code of their own:
//! `tether.robustness_sweep`, the parameter-error sweep behind the paper's "stable […] up to a
//! parametric variation of 50 %. Above the system becomes unstable".
//!
//! The sweep flies the case-b patrol (`tether_case_b`) with every parameter of the
//! controller's model scaled by `1 + e` (vehicle mass and inertia, winch inertia, radius and
//! torque), for `e ≥ 0` and for `−e`: the shipped campaign `tether_robustness` flies the grid of
//! 0.05 on all cores, and a second campaign refines it to 0.005 past the last error that holds.
//! A run *holds* when it completes (no divergence: the harness's over-tilt, speed and position
//! limits), the link never goes slack, the controller reports no fault, and after the 10 s
//! transient the vehicle stays within 1 m of its reference and the link length within 1 m of
//! its own (the bounds of [`crate::tether_table`], which sweeps each parameter alone, from two
//! take-offs, with and without integral action). `max_stable_param_err_pos` and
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
use crate::scenarios::{campaign, shipped};
use hitch_campaign::{Campaign, CampaignFile, Row, Runner, SweepSpec};
use hitch_scenario::{RunOptions, Scenario};
use hitch_sim::metrics::Metrics;
use serde_json::json;
use std::path::Path;

/// Grid step of the sweep (the shipped `tether_robustness` campaign's).
pub const SWEEP_STEP: f64 = 0.05;
/// Resolution of the refinement at the first failure.
pub const SWEEP_RESOLUTION: f64 = 0.005;
/// Largest error swept (the paper's limit is 0.5; beyond 1 the model's parameters would change
/// sign).
pub const SWEEP_MAX: f64 = 0.95;

fn sim(e: hitch_sim::SimError) -> ValidationError {
    ValidationError::Sim { case: "tether.robustness_sweep".into(), source: e }
}

/// The rows of the shipped `tether_robustness` campaign with the sweep's values replaced by
/// `values` (`None`: the file's grid), flown on all cores.
fn sweep(values: Option<Vec<f64>>) -> Result<Vec<Row>, ValidationError> {
    let text = campaign("tether_robustness").expect("shipped");
    let mut file: CampaignFile =
        toml::from_str(text).map_err(|e| sim(hitch_sim::SimError::Scenario(e.to_string())))?;
    if let Some(v) = values {
        let path = file.sweep[0].path.clone();
        file.sweep[0] =
            SweepSpec { path, values: Some(v.into_iter().map(toml::Value::Float).collect()), range: None };
    }
    let scenario = Scenario::from_toml(shipped("tether_case_b").expect("shipped")).map_err(sim)?;
    let c = Campaign::new(file, "tether_case_b".into(), &scenario).map_err(sim)?;
    let mut rows = Vec::new();
    c.each(
        &mut Runner::new(0),
        &(0..c.len()).into(),
        |_| RunOptions::default(),
        Row::from_run,
        |_, r| {
            rows.push(r);
            Ok::<(), ()>(())
        },
    )
    .expect("the sink does not fail");
    Ok(rows)
}

/// The swept error of a row.
fn error_of(r: &Row) -> f64 {
    hitch_campaign::path::as_number(&r.spec.inputs[0]).unwrap_or(f64::NAN)
}

/// Does a run hold ([`crate::tether_table`]'s bounds)?
fn holds(r: &Row) -> bool {
    crate::tether_table::judge_row(r).holds
}

/// In direction `sign`: the largest grid error below which every grid run holds, and the
/// first that fails (if any).
fn grid_limit(rows: &[Row], sign: f64) -> (f64, Option<f64>) {
    let mut ok = 0.0;
    let mut k = 1;
    while k as f64 * SWEEP_STEP <= SWEEP_MAX + 1e-12 {
        let e = k as f64 * SWEEP_STEP;
        let Some(r) = rows.iter().find(|r| (error_of(r) - sign * e).abs() < 1e-9) else { break };
        if !holds(r) {
            return (ok, Some(e));
        }
        ok = e;
        k += 1;
    }
    (ok, None)
}

/// `tether.robustness_sweep`; see the module docs. The logged run is the one at the positive
/// limit.
pub fn robustness_sweep(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let grid = sweep(None)?;
    let (pos, bad_pos) = grid_limit(&grid, 1.0);
    let (neg, bad_neg) = grid_limit(&grid, -1.0);
    // The refinement: the errors between the last grid point that holds and the first that
    // fails, every SWEEP_RESOLUTION, both directions in one campaign.
    let steps = (SWEEP_STEP / SWEEP_RESOLUTION).round() as usize;
    let mut fine = Vec::new();
    for (sign, ok, bad) in [(1.0, pos, bad_pos), (-1.0, neg, bad_neg)] {
        if bad.is_some() {
            fine.extend((1..steps).map(|j| sign * (ok + j as f64 * SWEEP_RESOLUTION)));
        }
    }
    let refined = if fine.is_empty() { vec![] } else { sweep(Some(fine))? };
    let limit = |sign: f64, ok: f64| {
        let mut lim = ok;
        let mut mine: Vec<&Row> = refined.iter().filter(|r| error_of(r) * sign > 0.0).collect();
        mine.sort_by(|a, b| (error_of(a) * sign).total_cmp(&(error_of(b) * sign)));
        for r in mine {
            if !holds(r) {
                break;
            }
            lim = error_of(r) * sign;
        }
        lim
    };
    let (pos, neg) = (limit(1.0, pos), limit(-1.0, neg));
    let run = {
        let base = Scenario::from_toml(shipped("tether_case_b").expect("shipped")).map_err(sim)?;
        let mut v = base.to_value().map_err(sim)?;
        let all = hitch_campaign::FieldPath::parse("tether.model_error.all").expect("a field path");
        all.set(&mut v, toml::Value::Float(pos)).map_err(|e| sim(hitch_sim::SimError::Scenario(e.0)))?;
        base.registry()
            .load_value(v)
            .map_err(sim)?
            .run(RunOptions { out: Some(mcap.to_path_buf()), ..Default::default() })
            .map_err(sim)?
    };
    let flown = grid.len() + refined.len() + 1;
    let mut m = Metrics::new();
    m.insert("max_stable_param_err", pos.min(neg));
    m.insert("max_stable_param_err_pos", pos);
    m.insert("max_stable_param_err_neg", neg);
    m.insert("runs", flown as f64);
    m.insert("max_l_err_at_limit_m", run.metrics.get("max_l_err_m").unwrap_or(f64::NAN));
    let mut all: Vec<&Row> = grid.iter().chain(&refined).collect();
    all.sort_by(|a, b| error_of(a).total_cmp(&error_of(b)));
    let table: Vec<_> = all
        .iter()
        .map(|r| {
            json!({"param_err": error_of(r), "holds": holds(r), "exit": r.exit.as_str(),
                   "max_vehicle_err_m": r.metrics.get("max_vehicle_err_m").unwrap_or(f64::NAN),
                   "max_l_err_m": r.metrics.get("max_l_err_m").unwrap_or(f64::NAN)})
        })
        .collect();
    let details = json!({
        "scenario": "tether_case_b",
        "campaign": "tether_robustness (shipped), then a refinement campaign at the first failure",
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
    let cases = vec![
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
            "Tognon & Franchi Sec. 5 case b, extended: the patrol with every model parameter off by +e and by -e, e swept until the closed loop fails (a campaign on a grid of 0.05, refined to 0.005)",
            vec![
                Criterion::ge("max_stable_param_err", 0.5, &format!("{paper}, Sec. 5: \"stable showing acceptable tracking errors up to a parametric variation of 50 %\""))
                    .known_deviation("with \"acceptable\" bounded (within 1 m of the reference and of the link length after 10 s; tether.robustness_table), hitch holds all five parameters off by +0.055 and by -0.03: the mass error biases the controller's l'' estimate, which the paper's poles turn into a static error of k2/k0 = 5.8 s^2 times the bias (2.3 m at -5 %). Counted by completion and no growth alone, +e held to 0.925 with the vehicle 7 m off at +50 %. The paper does not say which way its parameters varied, nor how it judged acceptable; tether.robustness_table shows the inertias hold to 50 % and the mass does not"),
                Criterion::ge("max_stable_param_err_pos", 0.5, &format!("{paper}, Sec. 5: stable up to 50 % (the parameters scaled up)"))
                    .known_deviation("0.055 within the bounds (above)"),
            ],
            |c| robustness_sweep(&c.mcap),
        ),
        Case::code(
            "tether.robustness_table",
            "Tognon & Franchi Sec. 5 case b, parameter by parameter: the patrol with one model parameter off (mass, inertia, winch inertia, radius, torque; all five; all five with the steady pull off too) by +e and by -e, from the paper's take-off 0.5 m off the winch and from 1.5 m, with the paper's law and with integral action, a run holding while the errors stay within 1 m and 15 deg",
            vec![
                Criterion::ge("lim_inertia_pos_t05", 0.5, &format!("{paper}, Sec. 5: stable with acceptable errors up to 50 %: holds for the vehicle's inertia (>= 0.9 measured, the sweep's end)")),
                Criterion::ge("lim_inertia_neg_t05", 0.5, &format!("{paper}, Sec. 5: up to 50 %, the inertia 50 % light (0.7 measured)")),
                Criterion::ge("lim_winch_inertia_pos_t05", 0.5, &format!("{paper}, Sec. 5: up to 50 %: holds for the winch's inertia (>= 0.9 measured)")),
                Criterion::ge("lim_winch_inertia_neg_t05", 0.5, &format!("{paper}, Sec. 5: up to 50 %, the winch's inertia light (>= 0.9 measured)")),
                Criterion::ge("lim_all_pos_t05", 0.5, &format!("{paper}, Sec. 5: up to 50 %, every parameter at once"))
                    .known_deviation("0.05 measured: the mass alone fails at +0.10 (1.5 m off) and -0.05 (2.3 m off): its bias on the controller's l'' estimate times k2/k0 = 5.8 s^2; the inertias hold to 50 %"),
                Criterion::ge("min_lim_t15_int", 0.05, "hitch requirement: with integral action on the patrol kept 1.5 m off the winch, every parameter alone and all together hold the paper's case b, 5 % either way (0.05 measured: the light mass fails at -0.10)"),
                Criterion::ge("lim_mass_pos_t15_int", 0.3, "hitch requirement: integral action lifts the heavy-model mass from +0.05 to +0.30 (measured) on the far patrol"),
                Criterion::ge("lim_winch_torque_pos_t15_int", 0.9, "hitch requirement: with integral action the winch torque holds to the sweep's end (0.9; +0.15 without)"),
            ],
            |c| crate::tether_table::robustness_table(&c.mcap),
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
    ];
    cases
        .into_iter()
        .map(|c| if c.id == "tether.robustness_sweep" { c.with_figure(sweep_figure()) } else { c })
        .collect()
}

/// The robustness sweep's figure, from its log (the run it logs): the link coordinates against
/// their references and the link force.
fn sweep_figure() -> Vec<crate::plot::Panel> {
    use crate::plot::Panel;
    vec![
        Panel::new("l [m]", &[("/tether", "l_ref", "l reference"), ("/tether", "l", "l")]),
        Panel::new("phi [rad]", &[("/tether", "phi_ref", "phi reference"), ("/tether", "phi", "phi")]),
        Panel::new(
            "delta [rad]",
            &[("/tether", "delta_ref", "delta reference"), ("/tether", "delta", "delta")],
        ),
        Panel::new("link force [N]", &[("/tether", "link_force", "link force f_L")]),
    ]
}
