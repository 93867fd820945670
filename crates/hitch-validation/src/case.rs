//! What a validation case is, what it runs and what it returns: the suite's vocabulary. The
//! driver that runs cases and compares them with the baseline is [`crate::driver`].
//!
//! A [`Case`] has an id (made at run time, so a suite can generate cases: one per controller and
//! plant), a title, pass criteria with their sources, a regression [`Tolerance`], and the code
//! that runs it: a shipped scenario file ([`Case::scenario`]) or any function
//! ([`Case::code`]) that flies one or several runs (a controller flown three ways, a Monte Carlo)
//! and returns their metrics and a `details` object (gains, seeds, matrices) for the summary.

use crate::ValidationError;
use crate::scenarios::shipped;
use hitch_scenario::{RunOptions, Scenario};
use hitch_sim::RunResult;
use hitch_sim::metrics::Metrics;
use serde::Serialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Comparison of a criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Op {
    /// metric ≤ value
    #[serde(rename = "<=")]
    Le,
    /// metric ≥ value
    #[serde(rename = ">=")]
    Ge,
}

impl Op {
    /// As written in reports.
    pub fn symbol(&self) -> &'static str {
        match self {
            Op::Le => "<=",
            Op::Ge => ">=",
        }
    }
}

/// One pass criterion with the source of its number.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Criterion {
    /// Metric name.
    pub metric: String,
    /// Comparison.
    pub op: Op,
    /// Threshold.
    pub value: f64,
    /// Where the number comes from.
    pub source: String,
    /// A paper's figure hitch is known not to reach, with the explanation: the criterion is
    /// still evaluated and reported (`no (known deviation)`), but does not fail the case. The
    /// case's metrics stay under the baseline's regression check.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub known_deviation: Option<String>,
}

impl Criterion {
    /// `metric ≤ value`, with the source of the number.
    pub fn le(metric: &str, value: f64, source: &str) -> Self {
        Self { metric: metric.into(), op: Op::Le, value, source: source.into(), known_deviation: None }
    }
    /// `metric ≥ value`, with the source of the number.
    pub fn ge(metric: &str, value: f64, source: &str) -> Self {
        Self { metric: metric.into(), op: Op::Ge, value, source: source.into(), known_deviation: None }
    }
    /// Mark as a known deviation from the source, with `why`; see [`Criterion::known_deviation`].
    pub fn known_deviation(mut self, why: &str) -> Self {
        self.known_deviation = Some(why.into());
        self
    }
    /// What the report prints in the pass column.
    pub fn verdict(&self, v: f64, completed: bool) -> &'static str {
        match (self.holds(v) && completed, self.known_deviation.is_some()) {
            (true, _) => "yes",
            (false, true) => "no (known deviation)",
            (false, false) => "NO",
        }
    }
    /// Does `v` meet the criterion? NaN never does.
    pub fn holds(&self, v: f64) -> bool {
        match self.op {
            Op::Le => v <= self.value,
            Op::Ge => v >= self.value,
        }
    }
}

/// How far a metric may move from its committed baseline before the suite fails
/// ([`crate::baseline`]): `max(rel · |baseline|, abs)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tolerance {
    /// Relative part.
    pub rel: f64,
    /// Absolute floor, in the metric's unit (so that metrics near zero do not fail on noise).
    pub abs: f64,
    /// Where the numbers come from.
    pub source: String,
    /// Relative tolerances of particular metrics, replacing `rel` for them.
    pub overrides: Vec<(String, f64)>,
}

impl Tolerance {
    /// For a case that is deterministic for its seed: 2 % (floating-point differences between
    /// compilers, machines and harmless reorderings of the arithmetic; far below a change anyone
    /// would call a regression) with a 1e-9 floor.
    pub fn deterministic() -> Self {
        Self {
            rel: 0.02,
            abs: 1e-9,
            source: "deterministic for its seed: 2 % covers floating-point differences between builds".into(),
            overrides: Vec::new(),
        }
    }
    /// A tolerance derived from run-to-run noise, with its source.
    pub fn noisy(rel: f64, abs: f64, source: &str) -> Self {
        Self { rel, abs, source: source.into(), overrides: Vec::new() }
    }
    /// Use the relative tolerance `rel` for `metric`.
    pub fn with_override(mut self, metric: &str, rel: f64) -> Self {
        self.overrides.push((metric.into(), rel));
        self
    }
    /// The allowed change of `metric` whose baseline is `baseline`.
    pub fn allowed(&self, metric: &str, baseline: f64) -> f64 {
        let rel = self.overrides.iter().find(|(m, _)| m == metric).map_or(self.rel, |(_, r)| *r);
        (rel * baseline.abs()).max(self.abs)
    }
}

/// Where a case writes and how it is called.
#[derive(Debug, Clone)]
pub struct CaseContext {
    /// The case's id.
    pub id: String,
    /// Output folder of the suite.
    pub out_dir: PathBuf,
    /// Where the case's (main) MCAP log goes: `<out_dir>/<id>.mcap`.
    pub mcap: PathBuf,
}

/// One run of a case, kept for the figure.
#[derive(Debug, Clone)]
pub struct CaseRun {
    /// What this run is (`seed 3`, `cascade`).
    pub label: String,
    /// The run.
    pub result: RunResult,
}

/// What a case's code returns.
#[derive(Debug, Clone)]
pub struct CaseOutput {
    /// Metrics the criteria and the baseline are checked on.
    pub metrics: Metrics,
    /// The runs, main run first (its trace is the figure); at least one.
    pub runs: Vec<CaseRun>,
    /// Anything a reader needs to reproduce or judge the case (gains, seeds, matrices).
    pub details: Value,
}

impl CaseOutput {
    /// A case of one run whose metrics are the run's own.
    pub fn single(result: RunResult, details: Value) -> Self {
        let metrics = result.metrics.clone();
        Self { metrics, runs: vec![CaseRun { label: "run".into(), result }], details }
    }
}

/// The code of a case.
pub type CaseFn = Box<dyn Fn(&CaseContext) -> Result<CaseOutput, ValidationError> + Send + Sync>;

/// A validation case: what it runs, its criteria and its regression tolerance.
pub struct Case {
    /// Stable id, e.g. `core.circle_crazyflie`.
    pub id: String,
    /// One line on what it shows.
    pub title: String,
    /// Pass criteria.
    pub criteria: Vec<Criterion>,
    /// How far its metrics may move from the baseline.
    pub tolerance: Tolerance,
    /// The figure's panels, read from the case's log ([`crate::plot::log_figure`]); `None`: the
    /// main run's position against its reference ([`crate::plot::tracking_figure`]).
    pub figure: Option<Vec<crate::plot::Panel>>,
    run: CaseFn,
}

impl std::fmt::Debug for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Case").field("id", &self.id).field("title", &self.title).finish_non_exhaustive()
    }
}

impl Case {
    /// A case that runs `f`.
    pub fn code(
        id: impl Into<String>,
        title: impl Into<String>,
        criteria: Vec<Criterion>,
        f: impl Fn(&CaseContext) -> Result<CaseOutput, ValidationError> + Send + Sync + 'static,
    ) -> Self {
        Self {
            id: id.into(),
            title: title.into(),
            criteria,
            tolerance: Tolerance::deterministic(),
            figure: None,
            run: Box::new(f),
        }
    }

    /// A case that runs the shipped scenario `name` (with its own seed), logging and tracing.
    pub fn scenario(
        id: impl Into<String>,
        title: impl Into<String>,
        name: &'static str,
        criteria: Vec<Criterion>,
    ) -> Self {
        Self::code(id, title, criteria, move |c| {
            let (scenario, run) = run_shipped(&c.id, name, None, Some(&c.mcap))?;
            Ok(CaseOutput::single(run, scenario_details(name, &scenario)))
        })
    }

    /// Draw the figure from the case's log, these panels (for a case whose scored output is not
    /// the vehicle's position).
    pub fn with_figure(mut self, panels: Vec<crate::plot::Panel>) -> Self {
        self.figure = Some(panels);
        self
    }

    /// Replace the regression tolerance.
    pub fn with_tolerance(mut self, t: Tolerance) -> Self {
        self.tolerance = t;
        self
    }

    /// Run the case's code.
    pub fn run(&self, c: &CaseContext) -> Result<CaseOutput, ValidationError> {
        (self.run)(c)
    }
}

/// Load the shipped scenario `name`, optionally with another seed, and run it (logging to
/// `mcap` when given, trace every 10 ms).
pub fn run_shipped(
    case: &str,
    name: &str,
    seed: Option<u64>,
    mcap: Option<&Path>,
) -> Result<(Scenario, RunResult), ValidationError> {
    let text = shipped(name).ok_or_else(|| ValidationError::UnknownCase(name.into()))?;
    let sim_err = |e| ValidationError::Sim { case: case.into(), source: e };
    let scenario = Scenario::from_toml(text).map_err(sim_err)?;
    let opts =
        RunOptions { out: mcap.map(Path::to_path_buf), trace_period: Some(0.01), seed, ..Default::default() };
    let run = scenario.run(opts).map_err(sim_err)?;
    Ok((scenario, run))
}

/// The `details` of a scenario case: its name and the file as loaded, defaults filled in
/// (seed, rates, vehicle, gains, estimator, reference).
pub fn scenario_details(name: &str, s: &Scenario) -> Value {
    // The whole file as loaded: the common sections and the family's own, defaults filled in.
    let file = s.to_value().ok().and_then(|v| serde_json::to_value(v).ok());
    serde_json::json!({ "scenario": name, "file": file.unwrap_or_else(|| serde_json::json!(s.file)) })
}

/// The outcome of one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Case id.
    pub id: String,
    /// All criteria hold and every run completed.
    pub pass: bool,
    /// How the runs ended: `completed` when all did, else the first other outcome.
    pub termination: String,
    /// Metrics (NaN serialised as null).
    pub metrics: Metrics,
    /// The criteria, as checked.
    pub criteria: Vec<Criterion>,
    /// The regression tolerance.
    pub tolerance: Tolerance,
    /// The case's details.
    pub details: Value,
    /// Number of runs.
    pub runs: usize,
    /// Path of the MCAP log.
    pub mcap: Option<PathBuf>,
    /// Path of the figure.
    pub figure: Option<PathBuf>,
    /// Wall time of the simulation loops (s).
    pub wall_time_s: f64,
}
