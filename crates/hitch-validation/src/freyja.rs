//! The Freyja cases (Kulkarni et al., ICRA 2021, Sec. IV): hover in wind with a wrong model
//! mass (`freyja.hover_wind`, Fig. 3) and circles of increasing rate flown three ways
//! (`freyja.circles`, Figs. 4–5).

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun, run_shipped, scenario_details};
use hitch_scenario::Scenario;
use hitch_sim::RunResult;
use hitch_sim::metrics::{Metrics, percentile};
use serde_json::{Value, json};
use std::path::Path;

/// Time bias compensation comes on in `freyja_hover_wind` (s): mid-flight of the 60 s run.
pub const HOVER_SWITCH_T: f64 = 30.0;
/// Transient left out of each half (s), as the issue states.
pub const TRANSIENT: f64 = 2.0;

/// The LQR design a scenario's Freyja controller uses, as JSON (`A`, `B`, `Q`, `R`, `K` as rows,
/// closed-loop eigenvalues, Riccati residual).
pub fn lqr_details(s: &Scenario) -> Result<Value, ValidationError> {
    let c = s.freyja().map_err(|e| ValidationError::Sim { case: "freyja".into(), source: e })?;
    let d = c.design();
    let rows = |m: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
    };
    let eig: Vec<[f64; 2]> = d.closed_loop_eigenvalues.iter().map(|l| [l.re, l.im]).collect();
    Ok(json!({
        "A": rows(&d.a), "B": rows(&d.b), "Q": rows(&d.q), "R": rows(&d.r), "K": rows(&d.k),
        "closed_loop_eigenvalues_re_im": eig, "riccati_residual": d.residual,
        "design": format!("{:?}", c.params().design),
    }))
}

/// Mean of `f(row)` over trace rows with `t` in `[a, b)`.
fn mean_over(run: &RunResult, a: f64, b: f64, f: impl Fn(&hitch_sim::harness::TraceRow) -> f64) -> f64 {
    let v: Vec<f64> = run.trace.iter().filter(|r| r.t >= a && r.t < b).map(f).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The estimated bias vector at each trace time.
fn bias_series(run: &RunResult) -> Vec<(f64, nalgebra::Vector3<f64>)> {
    run.diagnostics
        .iter()
        .map(|(t, vals)| {
            let get = |n: &str| vals.iter().find(|(k, _)| *k == n).map_or(f64::NAN, |(_, v)| *v);
            (*t, nalgebra::Vector3::new(get("bias_x_mps2"), get("bias_y_mps2"), get("bias_z_mps2")))
        })
        .collect()
}

/// `freyja.hover_wind`: the metrics of the paper's Fig. 3.
///
/// - `mean_err3d_comp_off_m`, `mean_err3d_comp_on_m`: mean 3-D position error (truth against
///   the set point) over `[2, 30)` s and `[32, 60]` s;
/// - `mean_err2d_comp_off_m`, `mean_err2d_comp_on_m`: the lateral (horizontal) part;
/// - `bias_settling_time_s`: time from activation until the bias estimate first comes within
///   10 % (of its norm) of its steady value, the mean over the last 10 s — the paper's
///   "converges to its steady value within 2 s of activation". First entry, not "for good": the
///   gusts move the true disturbance by ±0.2 m/s² (±20 %) around its mean, and the estimate
///   follows them;
/// - `steady_bias_norm_mps2`; `rms_est_pos_err_m`, the EKF's position error.
pub fn hover_wind(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let name = "freyja_hover_wind";
    let (scenario, run) = run_shipped("freyja.hover_wind", name, None, Some(mcap))?;
    let p_ref = match scenario.reference {
        hitch_scenario::AnyReference::Hover(h) => h.p,
        _ => unreachable!("freyja_hover_wind is a hover"),
    };
    let t_end = scenario.file.duration;
    let e3 = |r: &hitch_sim::harness::TraceRow| (r.x.p_w - p_ref).norm();
    let e2 = |r: &hitch_sim::harness::TraceRow| (r.x.p_w - p_ref).xy().norm();
    let mut m = Metrics::new();
    m.insert("mean_err3d_comp_off_m", mean_over(&run, TRANSIENT, HOVER_SWITCH_T, e3));
    m.insert("mean_err3d_comp_on_m", mean_over(&run, HOVER_SWITCH_T + TRANSIENT, t_end + 1e-9, e3));
    m.insert("mean_err2d_comp_off_m", mean_over(&run, TRANSIENT, HOVER_SWITCH_T, e2));
    m.insert("mean_err2d_comp_on_m", mean_over(&run, HOVER_SWITCH_T + TRANSIENT, t_end + 1e-9, e2));
    let b = bias_series(&run);
    let tail: Vec<_> = b.iter().filter(|(t, _)| *t >= t_end - 10.0).map(|(_, v)| *v).collect();
    let steady = tail.iter().sum::<nalgebra::Vector3<f64>>() / tail.len().max(1) as f64;
    let band = 0.1 * steady.norm();
    let first_in =
        b.iter().find(|(t, v)| *t >= HOVER_SWITCH_T && (v - steady).norm() <= band).map(|(t, _)| *t);
    let settle = first_in.map_or(f64::INFINITY, |t| t - HOVER_SWITCH_T);
    m.insert("bias_settling_time_s", settle);
    m.insert("steady_bias_norm_mps2", steady.norm());
    // How well the EKF's estimate (what the controller saw) held the truth.
    let est = run.trace.iter().map(|r| (r.x_hat.p_w - r.x.p_w).norm_squared()).sum::<f64>();
    m.insert("rms_est_pos_err_m", (est / run.trace.len().max(1) as f64).sqrt());
    let details = json!({
        "scenario": scenario_details(name, &scenario),
        "lqr": lqr_details(&scenario)?,
        "switch_time_s": HOVER_SWITCH_T,
        "steady_bias_mps2": [steady.x, steady.y, steady.z],
        "windows_s": {"comp_off": [TRANSIENT, HOVER_SWITCH_T], "comp_on": [HOVER_SWITCH_T + TRANSIENT, t_end]},
    });
    Ok(CaseOutput { metrics: m, runs: vec![CaseRun { label: "LQG".into(), result: run }], details })
}

/// One configuration of the circles case.
pub struct CircleConfig {
    /// Label and metric suffix (`fb`, `fbff`, `lqg`).
    pub key: &'static str,
    /// Feedforward on.
    pub feedforward: bool,
    /// Bias compensation on.
    pub compensation: bool,
}

/// The paper's three configurations (Fig. 4 a–c).
pub const CIRCLE_CONFIGS: [CircleConfig; 3] = [
    CircleConfig { key: "fb", feedforward: false, compensation: false },
    CircleConfig { key: "fbff", feedforward: true, compensation: false },
    CircleConfig { key: "lqg", feedforward: true, compensation: true },
];

/// Lateral-acceleration bands (m/s²) the per-rate errors are reported in.
pub const ACCEL_BANDS: [(f64, f64); 4] = [(0.0, 3.0), (3.0, 6.0), (6.0, 8.0), (8.0, 10.5)];

/// `freyja.circles`: the shipped `freyja_circles` scenario flown by feedback only, feedback +
/// feedforward, and the full LQG, with the same seed (so the same wind and noise: every random
/// stream is drawn independently of the controller). Lateral error = horizontal distance to the
/// reference at the same time, after the first 2 s; per band of the reference's lateral
/// acceleration `|a_xy|`.
pub fn circles(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let name = "freyja_circles";
    let text = crate::scenarios::shipped(name).ok_or_else(|| ValidationError::UnknownCase(name.into()))?;
    let mut m = Metrics::new();
    let mut runs = Vec::new();
    let mut details = serde_json::Map::new();
    for (i, cfg) in CIRCLE_CONFIGS.iter().enumerate() {
        let sim_err = |e| ValidationError::Sim { case: "freyja.circles".into(), source: e };
        let base = Scenario::from_toml(text).map_err(sim_err)?;
        let mut file = base.file.clone();
        file.controller.feedforward = cfg.feedforward;
        file.controller.bias_compensation = cfg.compensation;
        let scenario = base.with_file(file).map_err(sim_err)?;
        let opts = hitch_scenario::RunOptions {
            out: (i == CIRCLE_CONFIGS.len() - 1).then(|| mcap.to_path_buf()),
            trace_period: Some(0.01),
            ..Default::default()
        };
        let run = scenario.run(opts).map_err(sim_err)?;
        let mut lat = Vec::new();
        let mut bands: Vec<Vec<f64>> = vec![Vec::new(); ACCEL_BANDS.len()];
        for r in run.trace.iter().filter(|r| r.t >= TRANSIENT) {
            let e = (r.x.p_w - r.p_ref).xy().norm();
            lat.push(e);
            let a = hitch_core::Trajectory::eval(&scenario.reference, r.t).a.xy().norm();
            if let Some(b) = ACCEL_BANDS.iter().position(|(lo, hi)| a >= *lo && a < *hi) {
                bands[b].push(e);
            }
        }
        m.insert(&format!("p95_lat_err_{}_m", cfg.key), percentile(&lat, 95.0));
        m.insert(&format!("median_lat_err_{}_m", cfg.key), percentile(&lat, 50.0));
        for (b, (lo, hi)) in ACCEL_BANDS.iter().enumerate() {
            let tag = format!("{}_a{:.0}to{:.0}", cfg.key, lo, hi);
            m.insert(&format!("median_lat_err_{tag}_m"), percentile(&bands[b], 50.0));
            m.insert(&format!("p95_lat_err_{tag}_m"), percentile(&bands[b], 95.0));
        }
        details.insert(
            cfg.key.into(),
            json!({"feedforward": cfg.feedforward, "bias_compensation": cfg.compensation, "samples": lat.len()}),
        );
        if i == 0 {
            details.insert("scenario".into(), scenario_details(name, &scenario));
            details.insert("lqr".into(), lqr_details(&scenario)?);
        }
        runs.push(CaseRun { label: cfg.key.into(), result: run });
    }
    details.insert("accel_bands_mps2".into(), json!(ACCEL_BANDS));
    // The full system's run is the figure.
    runs.reverse();
    Ok(CaseOutput { metrics: m, runs, details: Value::Object(details) })
}
