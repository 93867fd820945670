//! `summary.json` and `report.md`.

use crate::ValidationError;
use crate::cases::CaseResult;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// The JSON summary of a suite run (the shape later issues extend with their cases).
pub fn summary_json(results: &[CaseResult]) -> Value {
    let cases: Vec<Value> = results
        .iter()
        .map(|r| {
            let metrics: serde_json::Map<String, Value> = r.metrics.0.iter().map(|(k, v)| (k.clone(), num(*v))).collect();
            let criteria: Vec<Value> = r
                .criteria
                .iter()
                .map(|c| json!({"metric": c.metric, "op": c.op.symbol(), "value": c.value, "source": c.source}))
                .collect();
            json!({
                "id": r.id, "pass": r.pass, "termination": r.termination, "metrics": metrics, "criteria": criteria,
                "mcap": r.mcap, "figure": r.figure, "wall_time_s": r.wall_time_s,
            })
        })
        .collect();
    json!({"cases": cases})
}

/// Write `summary.json`.
pub fn write_summary(dir: &Path, results: &[CaseResult]) -> Result<(), ValidationError> {
    let p = dir.join("summary.json");
    let s = serde_json::to_string_pretty(&summary_json(results))
        .map_err(|e| ValidationError::Io(e.to_string()))?;
    std::fs::write(&p, s).map_err(|e| ValidationError::Io(format!("{}: {e}", p.display())))
}

/// The Markdown report: one row per criterion.
pub fn markdown(results: &[CaseResult]) -> String {
    let mut s = String::from("# hitch validation report\n\n");
    let passed = results.iter().filter(|r| r.pass).count();
    let _ = writeln!(s, "{passed} of {} cases pass.\n", results.len());
    s.push_str("| case | metric | criterion | source | ours | pass |\n|---|---|---|---|---|---|\n");
    for r in results {
        for c in &r.criteria {
            let v = r.metrics.get(c.metric).unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "| `{}` | `{}` | {} {} | {} | {:.4} | {} |",
                r.id,
                c.metric,
                c.op.symbol(),
                c.value,
                c.source,
                v,
                if c.holds(v) && r.termination == "completed" { "yes" } else { "**no**" }
            );
        }
    }
    s.push_str("\n## All metrics\n\n");
    for r in results {
        let _ =
            writeln!(s, "### `{}` ({}; loop wall time {:.2} ms)\n", r.id, r.termination, r.wall_time_s * 1e3);
        if let Some(f) = &r.figure {
            let _ = writeln!(
                s,
                "![{}]({})\n",
                r.id,
                f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
            );
        }
        for (k, v) in &r.metrics.0 {
            let _ = writeln!(s, "- `{k}`: {v:.6}");
        }
        s.push('\n');
    }
    s
}

/// Write `report.md`.
pub fn write_markdown(dir: &Path, results: &[CaseResult]) -> Result<(), ValidationError> {
    let p = dir.join("report.md");
    std::fs::write(&p, markdown(results)).map_err(|e| ValidationError::Io(format!("{}: {e}", p.display())))
}
