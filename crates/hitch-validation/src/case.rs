//! What a validation case is, how it runs and what it returns.
//!
//! A [`Case`] has an id (made at run time, so a suite can generate cases: one per controller and
//! plant), a title, pass criteria with their sources, a regression [`Tolerance`], and the code
//! that runs it: a shipped scenario file ([`Case::scenario`]) or any function
//! ([`Case::code`]) that flies one or several runs (a controller flown three ways, a Monte Carlo)
//! and returns their metrics and a `details` object (gains, seeds, matrices) for the summary.

use crate::ValidationError;
use crate::baseline::{Baseline, Comparison};
use crate::scenarios::shipped;
use hitch_sim::metrics::Metrics;
use hitch_sim::scenario::{RunOptions, Scenario};
use hitch_sim::{RunResult, Termination};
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

/// Run one case, writing its log and figure into `out_dir`.
pub fn run_case(case: &Case, out_dir: &Path) -> Result<CaseResult, ValidationError> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| ValidationError::Io(format!("{}: {e}", out_dir.display())))?;
    let mcap = out_dir.join(format!("{}.mcap", case.id));
    let ctx = CaseContext { id: case.id.clone(), out_dir: out_dir.to_path_buf(), mcap: mcap.clone() };
    let out = case.run(&ctx)?;
    let first =
        out.runs.first().ok_or_else(|| ValidationError::Io(format!("case {} made no run", case.id)))?;
    let termination = out
        .runs
        .iter()
        .map(|r| &r.result.termination)
        .find(|t| **t != Termination::Completed)
        .unwrap_or(&Termination::Completed);
    let completed = *termination == Termination::Completed;
    let pass = completed
        && case
            .criteria
            .iter()
            .filter(|c| c.known_deviation.is_none())
            .all(|c| out.metrics.get(&c.metric).is_some_and(|v| c.holds(v)));
    let figure = out_dir.join(format!("{}.svg", case.id));
    crate::plot::tracking_figure(&figure, &case.id, &first.result).map_err(ValidationError::Io)?;
    Ok(CaseResult {
        id: case.id.clone(),
        pass,
        termination: termination.kind().into(),
        metrics: out.metrics,
        criteria: case.criteria.clone(),
        tolerance: case.tolerance.clone(),
        details: out.details,
        runs: out.runs.len(),
        mcap: mcap.exists().then_some(mcap),
        figure: Some(figure),
        wall_time_s: out.runs.iter().map(|r| r.result.wall_time.as_secs_f64()).sum(),
    })
}

/// The results of a suite run and their comparison with the baseline.
#[derive(Debug, Clone)]
pub struct SuiteRun {
    /// One result per case.
    pub results: Vec<CaseResult>,
    /// Every metric against the baseline.
    pub comparisons: Vec<Comparison>,
}

impl SuiteRun {
    /// Every case passes its criteria and no metric regressed.
    pub fn pass(&self) -> bool {
        self.results.iter().all(|r| r.pass) && !self.regressed()
    }
    /// Some metric worsened, changed or went missing against the baseline.
    pub fn regressed(&self) -> bool {
        self.comparisons.iter().any(|c| c.status.fails())
    }
}

/// Run every case of [`crate::suite::cases`] (or only `only`) against the embedded baseline,
/// then write `summary.json` and `report.md` into `out_dir`.
pub fn run_all(out_dir: &Path, only: Option<&str>) -> Result<SuiteRun, ValidationError> {
    run_all_with(out_dir, only, &Baseline::embedded()?, |_| {})
}

/// The cases `only` names: all of them for `None`, the case with that id, or else the group it
/// prefixes (`matrix` or `matrix.se3` selects `matrix.se3.tether`, …).
///
/// # Errors
/// [`ValidationError::UnknownCase`] when no case has that id or lies in that group.
pub fn select<'a>(all: &'a [Case], only: Option<&str>) -> Result<Vec<&'a Case>, ValidationError> {
    let Some(id) = only else { return Ok(all.iter().collect()) };
    if let Some(c) = all.iter().find(|c| c.id == id) {
        return Ok(vec![c]);
    }
    let group = format!("{}.", id.trim_end_matches('.'));
    let v: Vec<&Case> = all.iter().filter(|c| c.id.starts_with(&group)).collect();
    if v.is_empty() {
        return Err(ValidationError::UnknownCase(id.into()));
    }
    Ok(v)
}

/// [`run_all`] against `baseline`, calling `on_case` after each case (for progress display).
/// `only` selects as [`select`] does.
pub fn run_all_with(
    out_dir: &Path,
    only: Option<&str>,
    baseline: &Baseline,
    on_case: impl FnMut(&CaseResult),
) -> Result<SuiteRun, ValidationError> {
    run_cases(&crate::suite::cases(), out_dir, only, baseline, on_case)
}

/// The validation cases the families of `registry` declare ([`hitch_sim::scenario::Family::cases`]):
/// each runs its family's shipped scenario (loaded with `registry`) and checks its criteria.
pub fn family_cases(registry: &hitch_sim::scenario::Registry) -> Vec<Case> {
    use hitch_sim::scenario::Bound;
    registry
        .cases()
        .into_iter()
        .map(|spec| {
            let criteria = spec
                .criteria
                .iter()
                .map(|(m, b, src)| match b {
                    Bound::AtMost(v) => Criterion::le(m, *v, src),
                    Bound::AtLeast(v) => Criterion::ge(m, *v, src),
                })
                .collect();
            let (registry, name) = (registry.clone(), spec.scenario);
            Case::code(spec.id, spec.title, criteria, move |c| {
                let sim_err = |e| ValidationError::Sim { case: c.id.clone(), source: e };
                let text =
                    registry.scenario(name).ok_or_else(|| ValidationError::UnknownCase(name.into()))?;
                let scenario = registry.load(text).map_err(sim_err)?;
                let opts =
                    RunOptions { out: Some(c.mcap.clone()), trace_period: Some(0.01), ..Default::default() };
                let run = scenario.run(opts).map_err(sim_err)?;
                Ok(CaseOutput::single(run, scenario_details(name, &scenario)))
            })
        })
        .collect()
}

/// [`run_all_with`] over the cases `all`.
pub fn run_cases(
    all: &[Case],
    out_dir: &Path,
    only: Option<&str>,
    baseline: &Baseline,
    mut on_case: impl FnMut(&CaseResult),
) -> Result<SuiteRun, ValidationError> {
    let selected = select(all, only)?;
    let mut results = Vec::new();
    for c in selected {
        let r = run_case(c, out_dir)?;
        on_case(&r);
        results.push(r);
    }
    let comparisons = baseline.compare(&results);
    let run = SuiteRun { results, comparisons };
    crate::report::write_summary(out_dir, &run)?;
    crate::report::write_markdown(out_dir, &run)?;
    Ok(run)
}
