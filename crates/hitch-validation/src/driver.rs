//! The driver: runs cases ([`run_case`]), selects them by id or group ([`select`]), runs a
//! suite against a baseline and writes its reports ([`run_cases`], [`run_all`]), and turns the
//! validation cases a registry's families declare into cases ([`family_cases`]).

use crate::ValidationError;
use crate::baseline::Baseline;
use crate::case::{Case, CaseContext, CaseOutput, CaseResult, Criterion, scenario_details};
use crate::report::SuiteRun;
use hitch_scenario::RunOptions;
use hitch_sim::Termination;
use std::path::Path;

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
    match &case.figure {
        Some(panels) => crate::plot::log_figure(&figure, &case.id, &mcap, panels),
        None => crate::plot::tracking_figure(&figure, &case.id, &first.result),
    }
    .map_err(ValidationError::Io)?;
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

/// The validation cases the families of `registry` declare ([`hitch_scenario::Family::cases`]):
/// each runs its family's shipped scenario (loaded with `registry`) and checks its criteria;
/// then the controller × plant matrix over the registry's families ([`crate::matrix::cases`]).
pub fn family_cases(registry: &hitch_scenario::Registry) -> Vec<Case> {
    use hitch_scenario::Bound;
    let mut cases: Vec<Case> = registry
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
        .collect();
    cases.extend(crate::matrix::cases(registry));
    cases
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
