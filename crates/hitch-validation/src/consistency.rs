//! `estimation.ekf_consistency`: Monte Carlo consistency of the error-state EKF on IMU +
//! RTK-GNSS in manoeuvring flight (the shipped `ekf_consistency` scenario), with a planted
//! outlier and a GNSS outage.
//!
//! Each run draws its own truth from the filter's prior (initial error and IMU turn-on biases,
//! `estimator.initial_error`), its own noise and gusts. From the runs:
//!
//! - **ANEES** (Bar-Shalom, Li & Kirubarajan 2001, §5.4.2): at each sample time `t` the
//!   average over the `N` runs of `NEES_i(t) = eᵢᵀ Pᵢ⁻¹ eᵢ` on `[δp, δv, δθ]` (9 dof). For a
//!   consistent filter `N · ANEES(t)` is χ² with `9N` dof, so it lies in
//!   `[χ²₉ₙ⁻¹(0.025), χ²₉ₙ⁻¹(0.975)] / N` with probability 0.95 at each time. Reported:
//!   `anees` (its mean over the sample times), `anees_lo`, `anees_hi`, `anees_in_bounds_pct`
//!   (share of sample times inside) and the 3-dof blocks `anees_pos`, `anees_vel`, `anees_att`
//!   (mean 3 each). Sample times: every 0.5 s from 1 s to the end, outage included.
//! - **Outlier**: the scenario plants one 10 m jump in the first fix at or after 20 s;
//!   `outliers_rejected` counts the runs whose gate rejected a fix in the second after it
//!   (`outlier_runs` the runs). The gate's false alarms on the other fixes,
//!   `gnss_false_rejections`, against `gnss_false_rejections_expected`, (1 − gate probability)
//!   times the clean fixes seen by the gate, with its two-sided 99 % Poisson interval
//!   (`*_lo`, `*_hi`) and the two-sided p-value of the count (`*_p_value`): a gate fed by the
//!   right innovation covariance lands inside.
//! - **Outage**: no fix in `[30, 40)` s. `dropout_reconverge_time_s` is the worst over runs of
//!   the time after the outage until every position axis is first back within 3σ of its
//!   pre-outage level (σ averaged over `[25, 30)` s; sampled every 0.1 s), with its median;
//!   `dropout_reconverge_full_time_s` the same for all nine error components;
//!   `dropout_pos_err_end_m` the mean 3-D error at the end of the outage and
//!   `dropout_pos_std_end_m` the filter's mean 3-D σ there (the filter knows how far it drifted
//!   when the two agree).

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun, scenario_details};
use hitch_campaign::{Campaign, CampaignFile, RunError, Runner, ScenarioRef};
use hitch_core::estimate::state_error;
use hitch_estimation::chi2;
use hitch_scenario::{RunOptions, Scenario};
use hitch_sim::RunResult;
use hitch_sim::metrics::{Metrics, percentile};
use serde_json::json;
use std::path::Path;

/// Number of Monte Carlo runs: the minimum, 50. With 9 dof per run the ANEES interval
/// is 9 ± 13 %: a filter 15 % over- or under-confident falls outside.
pub const RUNS: u64 = 50;
/// Seeds are `SEED0 + i`.
pub const SEED0: u64 = 1;
/// Trace period of the runs (s).
const TRACE: f64 = 0.1;
/// Sample period of the ANEES (s): the NEES of one run is correlated over a few GNSS periods.
const SAMPLE: f64 = 0.5;
/// Time the outlier is planted at (s), as in the scenario file.
pub const OUTLIER_T: f64 = 20.0;
/// The outage (s), as in the scenario file.
pub const OUTAGE: [f64; 2] = [30.0, 40.0];

/// The value of diagnostic `name` in a diagnostics row.
fn diag(row: &[(&str, f64)], name: &str) -> f64 {
    row.iter().find(|(k, _)| *k == name).map_or(f64::NAN, |(_, v)| *v)
}

/// The per-run numbers the case needs, extracted as the run finishes so the traces can go.
struct RunSummary {
    /// NEES (full, pos, vel, att) at each sample time.
    nees: Vec<[f64; 4]>,
    outlier_rejected: bool,
    /// Gate decisions on clean fixes and the false rejections among them.
    clean_fixes: f64,
    false_rejections: f64,
    reconverge_s: f64,
    reconverge_full_s: f64,
    err_end: f64,
    std_end: f64,
}

fn summarise(run: &RunResult) -> Result<RunSummary, String> {
    if !matches!(run.termination, hitch_sim::Termination::Completed) {
        return Err(format!("run did not complete: {:?}", run.termination));
    }
    let stride = (SAMPLE / TRACE).round() as usize;
    let mut nees = Vec::new();
    for r in run.trace.iter().step_by(stride).filter(|r| r.t >= 1.0 - 1e-9) {
        let cov = r.cov.ok_or("the estimator reports no covariance")?;
        let e = state_error(&r.x, &r.x_hat);
        let chol = cov.cholesky().ok_or_else(|| format!("covariance not positive definite at {} s", r.t))?;
        let full = e.dot(&chol.solve(&e));
        let block = |i: usize| {
            let p = cov.fixed_view::<3, 3>(i, i).into_owned();
            let ei = e.fixed_rows::<3>(i).into_owned();
            p.cholesky().map_or(f64::NAN, |c| ei.dot(&c.solve(&ei)))
        };
        nees.push([full, block(0), block(3), block(6)]);
    }
    let rejected_at = |t: f64| {
        run.diagnostics
            .iter()
            .rev()
            .find(|(tt, _)| *tt <= t + 1e-9)
            .map_or(0.0, |(_, row)| diag(row, "eskf_gnss_rejected"))
    };
    let outlier_rejected = rejected_at(OUTLIER_T + 1.0) - rejected_at(OUTLIER_T - TRACE) >= 1.0;
    let last = run.diagnostics.last().map(|(_, r)| r.as_slice()).unwrap_or(&[]);
    let (fused, rejected) = (diag(last, "eskf_gnss_fused"), diag(last, "eskf_gnss_rejected"));
    let planted = if outlier_rejected { 1.0 } else { 0.0 };
    let clean_fixes = fused + rejected - 1.0;
    let false_rejections = rejected - planted;
    // Outage: the pre-outage σ of each error component, averaged over the 5 s before it; then
    // the first time after the outage at which the error is back within 3 of them, for the
    // position and for all nine components.
    let pre: Vec<_> = run.trace.iter().filter(|r| r.t >= OUTAGE[0] - 5.0 && r.t < OUTAGE[0]).collect();
    let mut sigma = nalgebra::SVector::<f64, 9>::zeros();
    for r in &pre {
        let c = r.cov.expect("checked above");
        sigma += nalgebra::SVector::<f64, 9>::from_fn(|i, _| c[(i, i)].sqrt());
    }
    sigma /= pre.len().max(1) as f64;
    let back = |dims: usize| {
        run.trace
            .iter()
            .filter(|r| r.t >= OUTAGE[1] - 1e-9)
            .find(|r| {
                let e = state_error(&r.x, &r.x_hat);
                (0..dims).all(|i| e[i].abs() <= 3.0 * sigma[i])
            })
            .map_or(f64::INFINITY, |r| r.t - OUTAGE[1])
    };
    let (reconverge_s, reconverge_full_s) = (back(3), back(9));
    let end = run
        .trace
        .iter()
        .rev()
        .find(|r| r.t < OUTAGE[1] - 1e-9)
        .ok_or("the run ended before the outage did")?;
    let c = end.cov.expect("checked above");
    Ok(RunSummary {
        nees,
        outlier_rejected,
        clean_fixes,
        false_rejections,
        reconverge_s,
        reconverge_full_s,
        err_end: (end.x.p_w - end.x_hat.p_w).norm(),
        std_end: (c[(0, 0)] + c[(1, 1)] + c[(2, 2)]).sqrt(),
    })
}

/// `P(K ≤ k)` for a Poisson count `K` with mean `lambda`.
fn poisson_cdf(lambda: f64, k: u64) -> f64 {
    let (mut pmf, mut cdf) = ((-lambda).exp(), (-lambda).exp());
    for i in 1..=k {
        pmf *= lambda / i as f64;
        cdf += pmf;
    }
    cdf.min(1.0)
}

/// Two-sided `1 − alpha` interval `[lo, hi]` of a Poisson count with mean `lambda`: `lo` the
/// smallest count with `P(K ≤ lo) > alpha/2`, `hi` the smallest with `P(K > hi) ≤ alpha/2`.
pub fn poisson_interval(lambda: f64, alpha: f64) -> (f64, f64) {
    let lo = (0..).find(|&k| poisson_cdf(lambda, k) > alpha / 2.0).unwrap_or(0);
    let hi = (lo..).find(|&k| 1.0 - poisson_cdf(lambda, k) <= alpha / 2.0).unwrap_or(lo);
    (lo as f64, hi as f64)
}

/// Two-sided p-value of observing `k` from a Poisson count with mean `lambda`:
/// `min(1, 2 min(P(K ≤ k), P(K ≥ k)))`.
pub fn poisson_p_value(lambda: f64, k: u64) -> f64 {
    let below = poisson_cdf(lambda, k);
    let above = if k == 0 { 1.0 } else { 1.0 - poisson_cdf(lambda, k - 1) };
    (2.0 * below.min(above)).min(1.0)
}

/// `estimation.ekf_consistency`; see the module docs. The first run is logged to `mcap`.
pub fn ekf_consistency(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let name = "ekf_consistency";
    let text = crate::scenarios::shipped(name).ok_or_else(|| ValidationError::UnknownCase(name.into()))?;
    let sim_err = |e| ValidationError::Sim { case: "estimation.ekf_consistency".into(), source: e };
    let scenario = Scenario::from_toml(text).map_err(sim_err)?;
    let gate = scenario.file.estimator.gate_probability;
    // The Monte Carlo is a campaign of RUNS replicates: run i flies with seed SEED0 + i, on all
    // cores; its result does not depend on the split.
    let file = CampaignFile {
        name: "estimation.ekf_consistency".into(),
        description: String::new(),
        scenario: ScenarioRef::Named(name.into()),
        runs: RUNS,
        seed: SEED0,
        metrics: vec![],
        perturb: vec![],
        sweep: vec![],
    };
    let campaign = Campaign::new(file, name.into(), &scenario).map_err(sim_err)?;
    type Out = Result<(Result<RunSummary, String>, Option<RunResult>), ValidationError>;
    let mut results: Vec<Out> = Vec::new();
    campaign
        .each(
            &mut Runner::new(0),
            &(0..RUNS).into(),
            |s| RunOptions {
                out: (s.index == 0).then(|| mcap.to_path_buf()),
                trace_period: Some(TRACE),
                ..Default::default()
            },
            |s, r| -> Out {
                let run = match r {
                    Ok(run) => run,
                    Err(RunError::Invalid(e) | RunError::Failed(e)) => return Err(sim_err(e)),
                    Err(RunError::Panicked(m)) => return Err(sim_err(hitch_sim::SimError::Scenario(m))),
                };
                let sum = summarise(&run).map_err(|why| format!("seed {}: {why}", s.seed));
                Ok((sum, (s.index == 0).then_some(run)))
            },
            |_, r| {
                results.push(r);
                Ok::<(), ()>(())
            },
        )
        .expect("the sink does not fail");
    let mut runs = Vec::new();
    let mut sums = Vec::new();
    let mut failed = Vec::new();
    for r in results {
        let (s, run) = r?;
        if let Some(run) = run {
            runs.push(CaseRun { label: format!("seed {SEED0}"), result: run });
        }
        match s {
            Ok(s) => sums.push(s),
            Err(why) => failed.push(why),
        }
    }
    let n = sums.len() as f64;
    let k = sums.iter().map(|s| s.nees.len()).min().unwrap_or(0);
    let lo = chi2::quantile(0.025, 9.0 * n) / n;
    let hi = chi2::quantile(0.975, 9.0 * n) / n;
    let mut anees_t = Vec::with_capacity(k);
    let mut blocks = [0.0; 3];
    for j in 0..k {
        let a = sums.iter().map(|s| s.nees[j][0]).sum::<f64>() / n;
        anees_t.push(a);
        for (b, acc) in blocks.iter_mut().enumerate() {
            *acc += sums.iter().map(|s| s.nees[j][b + 1]).sum::<f64>() / n;
        }
    }
    let kf = k.max(1) as f64;
    let inside = anees_t.iter().filter(|a| **a >= lo && **a <= hi).count() as f64;
    let mut m = Metrics::new();
    m.insert("runs", n);
    m.insert("runs_failed", failed.len() as f64);
    m.insert("anees", anees_t.iter().sum::<f64>() / kf);
    m.insert("anees_lo", lo);
    m.insert("anees_hi", hi);
    m.insert("anees_in_bounds_pct", 100.0 * inside / kf);
    m.insert("anees_pos", blocks[0] / kf);
    m.insert("anees_vel", blocks[1] / kf);
    m.insert("anees_att", blocks[2] / kf);
    m.insert("outlier_runs", n);
    m.insert("outliers_rejected", sums.iter().filter(|s| s.outlier_rejected).count() as f64);
    let clean: f64 = sums.iter().map(|s| s.clean_fixes).sum();
    let false_rej: f64 = sums.iter().map(|s| s.false_rejections).sum();
    let expected = (1.0 - gate) * clean;
    let (flo, fhi) = poisson_interval(expected, 0.01);
    m.insert("gnss_false_rejections", false_rej);
    m.insert("gnss_false_rejections_expected", expected);
    m.insert("gnss_false_rejections_lo", flo);
    m.insert("gnss_false_rejections_hi", fhi);
    m.insert("gnss_false_rejections_p_value", poisson_p_value(expected, false_rej.max(0.0) as u64));
    let rec: Vec<f64> = sums.iter().map(|s| s.reconverge_s).collect();
    m.insert("dropout_reconverge_time_s", rec.iter().copied().fold(0.0, f64::max));
    m.insert("dropout_reconverge_time_median_s", percentile(&rec, 50.0));
    let full: Vec<f64> = sums.iter().map(|s| s.reconverge_full_s).collect();
    m.insert("dropout_reconverge_full_time_s", full.iter().copied().fold(0.0, f64::max));
    m.insert("dropout_reconverge_full_time_median_s", percentile(&full, 50.0));
    m.insert("dropout_pos_err_end_m", sums.iter().map(|s| s.err_end).sum::<f64>() / n);
    m.insert("dropout_pos_std_end_m", sums.iter().map(|s| s.std_end).sum::<f64>() / n);
    let details = json!({
        "scenario": scenario_details(name, &scenario),
        "lqr": crate::freyja::lqr_details(&scenario)?,
        "seeds": [SEED0, SEED0 + RUNS - 1],
        "sample_period_s": SAMPLE,
        "samples_per_run": k,
        "outlier_t_s": OUTLIER_T,
        "outage_s": OUTAGE,
        "anees_t": anees_t.iter().step_by(10).collect::<Vec<_>>(),
        "reconverge_time_s_per_run": rec,
        "reconverge_full_time_s_per_run": full,
        "failed_runs": failed,
    });
    Ok(CaseOutput { metrics: m, runs, details })
}
