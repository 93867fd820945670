//! Regressions: every metric of every case against a committed baseline.
//!
//! The pass criteria say whether a result is good enough (a paper's figure, a peer's result, a
//! hitch requirement); many sit far above what hitch achieves, so they would not notice a change
//! that made tracking several times worse. The baseline does: `baseline.json` (next to this
//! crate's `Cargo.toml`, embedded in the binary) holds the value of every metric of every case
//! as last accepted, and each run compares against it with the case's [`Tolerance`]:
//!
//! - a metric whose name says lower is better (it contains `err`, `violation`, `over_budget` or
//!   `settling`) **worsens** when it grows by more than the tolerance, and **improves** when it
//!   shrinks by more (which passes, and asks for a new baseline);
//! - any other metric **changes** when it moves either way by more than the tolerance (a planned
//!   speed, a time, a count: a change in behaviour someone should look at);
//! - a metric of the baseline that a run no longer reports is **missing**; NaN matches NaN.
//!
//! Worsened, changed and missing metrics fail the suite. A new case or metric has no baseline
//! yet and is reported as such. Accept the current results as the new baseline with
//! `cargo xtask validate --accept` (all cases, or `--case ID` for one).

use crate::ValidationError;
use crate::case::{CaseResult, Tolerance};
use serde_json::{Map, Value, json};
use std::collections::BTreeMap;
use std::path::Path;

/// The committed baseline, as built into the binary.
pub const EMBEDDED: &str = include_str!("../baseline.json");

/// Metric values per case id.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Baseline {
    /// `case id → metric → value` (NaN for a metric that was NaN).
    pub cases: BTreeMap<String, BTreeMap<String, f64>>,
}

/// How one metric compares with its baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Within tolerance.
    Same,
    /// Better by more than the tolerance (passes; accept a new baseline).
    Improved,
    /// Worse by more than the tolerance (fails).
    Worse,
    /// Moved by more than the tolerance, for a metric without a better direction (fails).
    Changed,
    /// In the baseline, not in the results (fails).
    Missing,
    /// No baseline for this metric or case yet.
    New,
}

impl Status {
    /// Does this status fail the suite?
    pub fn fails(&self) -> bool {
        matches!(self, Status::Worse | Status::Changed | Status::Missing)
    }
    /// As printed.
    pub fn label(&self) -> &'static str {
        match self {
            Status::Same => "same",
            Status::Improved => "improved",
            Status::Worse => "WORSE",
            Status::Changed => "CHANGED",
            Status::Missing => "MISSING",
            Status::New => "new",
        }
    }
}

/// One metric against its baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Case id.
    pub case: String,
    /// Metric.
    pub metric: String,
    /// Baseline value (`None`: no baseline).
    pub baseline: Option<f64>,
    /// This run's value (`None`: not reported).
    pub value: Option<f64>,
    /// Allowed change (absolute).
    pub allowed: f64,
    /// Verdict.
    pub status: Status,
}

impl Comparison {
    /// Relative change (value − baseline) / |baseline|, when both are finite and the baseline
    /// is not zero.
    pub fn relative_change(&self) -> Option<f64> {
        match (self.baseline, self.value) {
            (Some(b), Some(v)) if b.is_finite() && v.is_finite() && b != 0.0 => Some((v - b) / b.abs()),
            _ => None,
        }
    }
}

/// Does a lower value of `metric` mean a better result?
pub fn lower_is_better(metric: &str) -> bool {
    ["err", "violation", "over_budget", "settling"].iter().any(|k| metric.contains(k))
}

/// Compare `value` with `baseline` under `tol`.
pub fn judge(metric: &str, baseline: f64, value: f64, tol: &Tolerance) -> (Status, f64) {
    let allowed = tol.allowed(metric, baseline);
    let status = match (baseline.is_nan(), value.is_nan()) {
        (true, true) => Status::Same,
        (true, false) | (false, true) => Status::Changed,
        (false, false) => {
            let d = value - baseline;
            if d.abs() <= allowed || baseline == value {
                Status::Same
            } else if !lower_is_better(metric) {
                Status::Changed
            } else if d > 0.0 {
                Status::Worse
            } else {
                Status::Improved
            }
        }
    };
    (status, allowed)
}

impl Baseline {
    /// Parse a baseline file (`{"cases": {id: {metric: value or null}}}`).
    pub fn parse(text: &str) -> Result<Self, ValidationError> {
        let v: Value =
            serde_json::from_str(text).map_err(|e| ValidationError::Io(format!("baseline: {e}")))?;
        let mut cases = BTreeMap::new();
        let Some(obj) = v.get("cases").and_then(Value::as_object) else {
            return Err(ValidationError::Io("baseline: expected an object `cases`".into()));
        };
        for (id, metrics) in obj {
            let mut m = BTreeMap::new();
            for (k, x) in metrics.as_object().into_iter().flatten() {
                m.insert(k.clone(), x.as_f64().unwrap_or(f64::NAN));
            }
            cases.insert(id.clone(), m);
        }
        Ok(Self { cases })
    }

    /// Read a baseline file.
    pub fn load(path: &Path) -> Result<Self, ValidationError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ValidationError::Io(format!("baseline {}: {e}", path.display())))?;
        Self::parse(&text)
    }

    /// The baseline built into the binary.
    pub fn embedded() -> Result<Self, ValidationError> {
        Self::parse(EMBEDDED)
    }

    /// Compare every metric of `results` (and every baseline metric of those cases).
    pub fn compare(&self, results: &[CaseResult]) -> Vec<Comparison> {
        let mut out = Vec::new();
        for r in results {
            let base = self.cases.get(&r.id);
            for (metric, &value) in &r.metrics.0 {
                let (status, baseline, allowed) = match base.and_then(|b| b.get(metric)) {
                    Some(&b) => {
                        let (s, a) = judge(metric, b, value, &r.tolerance);
                        (s, Some(b), a)
                    }
                    None => (Status::New, None, f64::NAN),
                };
                out.push(Comparison {
                    case: r.id.clone(),
                    metric: metric.clone(),
                    baseline,
                    value: Some(value),
                    allowed,
                    status,
                });
            }
            for (metric, &b) in base.into_iter().flatten() {
                if !r.metrics.0.contains_key(metric) {
                    out.push(Comparison {
                        case: r.id.clone(),
                        metric: metric.clone(),
                        baseline: Some(b),
                        value: None,
                        allowed: r.tolerance.allowed(metric, b),
                        status: Status::Missing,
                    });
                }
            }
        }
        out
    }

    /// Replace the entries of the cases in `results` with their metrics (other cases kept).
    pub fn accept(&mut self, results: &[CaseResult]) {
        for r in results {
            self.cases.insert(r.id.clone(), r.metrics.0.clone());
        }
    }

    /// As JSON text (NaN written as `null`), stable order, one metric per line.
    pub fn to_json(&self) -> String {
        let mut cases = Map::new();
        for (id, m) in &self.cases {
            let mm: Map<String, Value> = m
                .iter()
                .map(|(k, v)| (k.clone(), if v.is_finite() { json!(v) } else { Value::Null }))
                .collect();
            cases.insert(id.clone(), Value::Object(mm));
        }
        let v = json!({
            "about": "hitch validation baseline: every metric of every case as last accepted; `cargo xtask validate` fails when one worsens beyond its case's tolerance. Accept new values with `cargo xtask validate --accept`.",
            "cases": cases,
        });
        let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Write to `path`.
    pub fn write(&self, path: &Path) -> Result<(), ValidationError> {
        std::fs::write(path, self.to_json())
            .map_err(|e| ValidationError::Io(format!("baseline {}: {e}", path.display())))
    }
}
