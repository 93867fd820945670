//! # hitch-validation
//!
//! The validation suite: each case is a shipped scenario plus metrics plus pass criteria, and
//! every criterion states the source of its number (a paper's figure, a peer library's result on
//! the same case, or a hitch requirement, said as such). Running the suite writes, under an
//! output folder (`target/validation/` from `cargo xtask validate`):
//!
//! - `summary.json`: `{"cases":[{"id", "pass", "metrics", "criteria":[{"metric","op","value","source"}]}]}`;
//! - `report.md`: a table of case, criterion, source, our value, pass;
//! - `<case-id>.svg`: position against reference per axis and the error norm over time;
//! - `<case-id>.mcap`: the run's log (Foxglove, official MCAP readers).
//!
//! ```no_run
//! let results = hitch_validation::run_all(std::path::Path::new("target/validation"), None).unwrap();
//! assert!(results.iter().all(|r| r.pass));
//! ```

pub mod cases;
pub mod intercept;
pub mod plot;
pub mod report;
pub mod scenarios;

pub use cases::{CASES, Case, CaseKind, CaseResult, Criterion, Op, run_all, run_all_with, run_case};

/// Errors of the suite.
#[derive(Debug, thiserror::Error)]
pub enum ValidationError {
    /// The simulation failed.
    #[error("case {case}: {source}")]
    Sim {
        /// Case id.
        case: String,
        /// The error.
        source: hitch_sim::SimError,
    },
    /// Writing an output failed.
    #[error("{0}")]
    Io(String),
    /// Unknown case id.
    #[error("unknown case `{0}`; `hitch list` shows the cases")]
    UnknownCase(String),
}
