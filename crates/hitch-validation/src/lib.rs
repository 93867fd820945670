//! # hitch-validation
//!
//! The validation suite: each case runs a shipped scenario or code of its own (one run or
//! several: a Monte Carlo, a controller flown several ways), reports metrics, and has pass
//! criteria, each stating the source of its number (a paper's figure, a peer library's result on
//! the same case, or a hitch requirement, said as such). Every metric is also compared with a
//! committed baseline ([`baseline`]), so a change that makes a result worse fails even where the
//! criterion is far away. Case ids are made at run time ([`suite::cases`]). Running the suite
//! writes, under an output folder (`target/validation/` from `cargo xtask validate`):
//!
//! - `summary.json`: `{"cases":[{"id", "pass", "termination", "metrics", "criteria":[{"metric",
//!   "op","value","source"}], "tolerance", "details", "runs", …}], "baseline": [...]}`;
//! - `report.md`: a table of case, criterion, source, our value, pass;
//! - `<case-id>.svg`: position against reference per axis and the error norm over time;
//! - `<case-id>.mcap`: the run's log (Foxglove, official MCAP readers).
//!
//! ```no_run
//! let run = hitch_validation::run_all(std::path::Path::new("target/validation"), None).unwrap();
//! assert!(run.results.iter().all(|r| r.pass)); // criteria
//! assert!(!run.regressed()); // no metric worse than the committed baseline
//! ```

pub mod baseline;
pub mod case;
pub mod consistency;
pub mod contact;
pub mod docking;
pub mod driver;
pub mod freyja;
pub mod intercept;
pub mod matrix;
pub mod plot;
pub mod report;
pub mod scenarios;
pub mod slung;
pub mod suite;
pub mod tether;
pub mod tether_table;

pub use case::{Case, CaseContext, CaseOutput, CaseResult, CaseRun, Criterion, Op, Tolerance};
pub use driver::{family_cases, run_all, run_all_with, run_case, run_cases, select};
pub use report::SuiteRun;
pub use suite::cases;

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
