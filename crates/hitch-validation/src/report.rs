//! `summary.json` and `report.md`.

use crate::ValidationError;
use crate::baseline::{Comparison, Status};
use crate::case::CaseResult;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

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

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, num)
}

/// The JSON summary of a suite run.
pub fn summary_json(run: &SuiteRun) -> Value {
    let cases: Vec<Value> = run
        .results
        .iter()
        .map(|r| {
            let metrics: serde_json::Map<String, Value> =
                r.metrics.0.iter().map(|(k, v)| (k.clone(), num(*v))).collect();
            let criteria: Vec<Value> = r
                .criteria
                .iter()
                .map(|c| {
                    json!({"metric": c.metric, "op": c.op.symbol(), "value": c.value, "source": c.source,
                           "known_deviation": c.known_deviation})
                })
                .collect();
            let t = &r.tolerance;
            json!({
                "id": r.id, "pass": r.pass, "termination": r.termination, "metrics": metrics, "criteria": criteria,
                "tolerance": {"rel": t.rel, "abs": t.abs, "source": t.source, "overrides": t.overrides},
                "details": r.details, "runs": r.runs, "mcap": r.mcap, "figure": r.figure, "wall_time_s": r.wall_time_s,
            })
        })
        .collect();
    let baseline: Vec<Value> = run
        .comparisons
        .iter()
        .map(|c| {
            json!({"case": c.case, "metric": c.metric, "baseline": opt(c.baseline), "value": opt(c.value),
                   "allowed": num(c.allowed), "status": c.status.label()})
        })
        .collect();
    json!({"pass": run.pass(), "regressed": run.regressed(), "cases": cases, "baseline": baseline})
}

/// Write `summary.json`.
pub fn write_summary(dir: &Path, run: &SuiteRun) -> Result<(), ValidationError> {
    let p = dir.join("summary.json");
    let s =
        serde_json::to_string_pretty(&summary_json(run)).map_err(|e| ValidationError::Io(e.to_string()))?;
    std::fs::write(&p, s).map_err(|e| ValidationError::Io(format!("{}: {e}", p.display())))
}

/// One line per metric that is not within tolerance of its baseline (`case metric baseline ->
/// value (change) allowed status`), and one line per case for metrics without a baseline yet.
pub fn baseline_lines(comparisons: &[Comparison]) -> Vec<String> {
    let mut lines: Vec<String> = comparisons
        .iter()
        .filter(|c| !matches!(c.status, Status::Same | Status::New))
        .map(|c| {
            let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.6}"));
            let change = c.relative_change().map_or(String::new(), |r| format!(" ({:+.1} %)", 100.0 * r));
            format!(
                "{:<36} {:<32} {} -> {}{} allowed ±{:.3e}  {}",
                c.case,
                c.metric,
                f(c.baseline),
                f(c.value),
                change,
                c.allowed,
                c.status.label()
            )
        })
        .collect();
    let mut new_in: Vec<(&str, usize)> = Vec::new();
    for c in comparisons.iter().filter(|c| c.status == Status::New) {
        match new_in.iter_mut().find(|(id, _)| *id == c.case) {
            Some((_, n)) => *n += 1,
            None => new_in.push((&c.case, 1)),
        }
    }
    for (id, n) in new_in {
        lines.push(format!("{id:<30} {n} metric(s) without a baseline yet (new)"));
    }
    lines
}

/// The Markdown report: one row per criterion, the comparison with the baseline, all metrics.
pub fn markdown(run: &SuiteRun) -> String {
    let results = &run.results;
    let mut s = String::from("# hitch validation report\n\n");
    let passed = results.iter().filter(|r| r.pass).count();
    let _ = writeln!(s, "{passed} of {} cases pass their criteria.\n", results.len());
    s.push_str("| case | metric | criterion | source | ours | pass |\n|---|---|---|---|---|---|\n");
    for r in results {
        for c in &r.criteria {
            let v = r.metrics.get(&c.metric).unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "| `{}` | `{}` | {} {} | {} | {:.4} | {} |",
                r.id,
                c.metric,
                c.op.symbol(),
                c.value,
                c.source,
                v,
                match c.verdict(v, r.termination == "completed") {
                    "NO" => "**no**".to_string(),
                    "yes" => "yes".to_string(),
                    _ => format!("no — known deviation: {}", c.known_deviation.as_deref().unwrap_or("")),
                }
            );
        }
    }
    if let Some(t) = crate::matrix::table(results) {
        s.push_str("\n## The controller × plant matrix\n\n");
        s.push_str(&t);
    }
    s.push_str("\n## Against the baseline\n\n");
    let moved = baseline_lines(&run.comparisons);
    let same = run.comparisons.iter().filter(|c| c.status == Status::Same).count();
    let _ = writeln!(
        s,
        "{same} of {} metrics within tolerance of `crates/hitch-validation/baseline.json`{}\n",
        run.comparisons.len(),
        if moved.is_empty() { "." } else { "; the others:" }
    );
    for l in &moved {
        let _ = writeln!(s, "    {l}");
    }
    s.push_str("\n## Cases\n\n");
    for r in results {
        let _ = writeln!(
            s,
            "### `{}` ({}; {} run{}; loop wall time {:.2} ms)\n",
            r.id,
            r.termination,
            r.runs,
            if r.runs == 1 { "" } else { "s" },
            r.wall_time_s * 1e3
        );
        if let Some(f) = &r.figure {
            let _ = writeln!(
                s,
                "![{}]({})\n",
                r.id,
                f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
            );
        }
        let _ = writeln!(
            s,
            "Regression tolerance: {:.1} % (floor {:e}); {}\n",
            100.0 * r.tolerance.rel,
            r.tolerance.abs,
            r.tolerance.source
        );
        for (k, v) in &r.metrics.0 {
            let _ = writeln!(s, "- `{k}`: {v:.6}");
        }
        // A case's own table (`details.table_md`), as Markdown.
        if let Some(t) = r.details.get("table_md").and_then(|t| t.as_str()) {
            let _ = writeln!(s, "\n{t}");
        }
        let _ = writeln!(s, "\nDetails: `{}`\n", r.details);
    }
    s
}

/// Write `report.md`.
pub fn write_markdown(dir: &Path, run: &SuiteRun) -> Result<(), ValidationError> {
    let p = dir.join("report.md");
    std::fs::write(&p, markdown(run)).map_err(|e| ValidationError::Io(format!("{}: {e}", p.display())))
}
