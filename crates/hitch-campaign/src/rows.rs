//! One row per run: what the campaign drew, how the run ended, its metrics; written to CSV as
//! each run finishes, read back for the statistics, and merged from shards.
//!
//! Columns: `run, grid, replicate, seed`, the varied fields (by path), `exit` (`completed`,
//! `diverged`, `invalid`: the drawn inputs made an invalid scenario, `failed`: the run could
//! not be flown, e.g. its log could not be written, `panicked`), `t_end_s` (the simulated time
//! reached), `steps`, `faults` (controller faults raised), the metrics, and `reason` (why a run
//! did not complete). A metric a run does not report is an empty cell; numbers are in Rust's
//! shortest round-trip form (`0.1`, `1e-7`, `NaN`, `inf`).

use super::{RunError, RunSpec};
use hitch_sim::SimError;
use hitch_sim::harness::{RunResult, Termination};
use hitch_sim::metrics::Metrics;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use toml::Value;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Exit {
    /// Ran to the end.
    Completed,
    /// Stopped by the divergence check.
    Diverged,
    /// The drawn inputs made an invalid scenario.
    Invalid,
    /// The run could not be flown.
    Failed,
    /// The run panicked (a bug in hitch or in a user plant).
    Panicked,
}

impl Exit {
    /// The name in the `exit` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::Diverged => "diverged",
            Self::Invalid => "invalid",
            Self::Failed => "failed",
            Self::Panicked => "panicked",
        }
    }

    /// The exit of a column entry.
    pub fn parse(s: &str) -> Option<Self> {
        [Self::Completed, Self::Diverged, Self::Invalid, Self::Failed, Self::Panicked]
            .into_iter()
            .find(|e| e.as_str() == s)
    }
}

/// One run's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The run's place, seed and inputs.
    pub spec: RunSpec,
    /// How it ended.
    pub exit: Exit,
    /// Simulated time reached (s); NaN when the run did not start.
    pub t_end: f64,
    /// Physics steps taken.
    pub steps: u64,
    /// Controller faults raised.
    pub faults: u64,
    /// The run's metrics.
    pub metrics: Metrics,
    /// Why the run did not complete (empty when it did).
    pub reason: String,
    /// Wall time of the run's simulation loop (not a column: it differs between machines and
    /// runs; the campaign sums it to measure its own overhead).
    pub loop_time: std::time::Duration,
}

impl Row {
    /// The row of a run's result.
    pub fn from_run(spec: &RunSpec, r: Result<RunResult, RunError>) -> Self {
        let blank = |exit, reason: String| Self {
            spec: spec.clone(),
            exit,
            t_end: f64::NAN,
            steps: 0,
            faults: 0,
            metrics: Metrics::new(),
            reason,
            loop_time: Default::default(),
        };
        match r {
            Err(RunError::Invalid(e)) => blank(Exit::Invalid, e.to_string()),
            Err(RunError::Failed(e)) => blank(Exit::Failed, e.to_string()),
            Err(RunError::Panicked(m)) => blank(Exit::Panicked, m),
            Ok(run) => {
                let (exit, t_end, reason) = match &run.termination {
                    Termination::Completed => {
                        (Exit::Completed, run.metrics.get("sim_time_s").unwrap_or(f64::NAN), String::new())
                    }
                    Termination::Diverged { t, reason } => (Exit::Diverged, *t, reason.to_string()),
                    // The campaign counts interrupted runs as missing; a row of one says so.
                    Termination::Interrupted { t } => (Exit::Failed, *t, "interrupted".into()),
                };
                Self {
                    spec: spec.clone(),
                    exit,
                    t_end,
                    steps: run.steps,
                    faults: run.faults.len() as u64,
                    metrics: run.metrics,
                    reason,
                    loop_time: run.wall_time,
                }
            }
        }
    }
}

/// A number as a cell: Rust's shortest round-trip form, with an exponent where it is shorter.
pub fn number_cell(x: f64) -> String {
    format!("{x:?}")
}

/// A TOML value as a cell.
pub fn value_cell(v: &Value) -> String {
    match v {
        Value::Float(x) => number_cell(*x),
        Value::Integer(i) => i.to_string(),
        Value::String(s) => s.clone(),
        Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// The columns before the inputs.
pub const LEAD: [&str; 4] = ["run", "grid", "replicate", "seed"];
/// The columns between the inputs and the metrics.
pub const MIDDLE: [&str; 4] = ["exit", "t_end_s", "steps", "faults"];
/// The last column.
pub const LAST: &str = "reason";

/// The header for these input and metric columns.
pub fn header(inputs: &[String], metrics: &[String]) -> Vec<String> {
    LEAD.iter()
        .map(|s| s.to_string())
        .chain(inputs.iter().cloned())
        .chain(MIDDLE.iter().map(|s| s.to_string()))
        .chain(metrics.iter().cloned())
        .chain([LAST.to_string()])
        .collect()
}

/// Streams rows to a CSV file, one flushed line per row.
pub struct RowWriter {
    w: csv::Writer<BufWriter<File>>,
    metrics: Vec<String>,
    n_inputs: usize,
    rows: u64,
    dropped: BTreeMap<String, u64>,
}

fn csv_err(path: &Path) -> impl Fn(csv::Error) -> SimError + '_ {
    move |e| SimError::Io(format!("{}: {e}", path.display()))
}

impl RowWriter {
    /// Create (or truncate) `path` and write the header.
    pub fn create(path: &Path, inputs: &[String], metrics: &[String]) -> Result<Self, SimError> {
        let f = File::create(path).map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
        let mut w = csv::Writer::from_writer(BufWriter::new(f));
        w.write_record(header(inputs, metrics)).map_err(csv_err(path))?;
        w.flush().map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
        Ok(Self { w, metrics: metrics.to_vec(), n_inputs: inputs.len(), rows: 0, dropped: BTreeMap::new() })
    }

    /// Write one row and flush it.
    pub fn write(&mut self, row: &Row) -> Result<(), SimError> {
        let s = &row.spec;
        let mut rec: Vec<String> =
            vec![s.index.to_string(), s.grid.to_string(), s.replicate.to_string(), s.seed.to_string()];
        for k in 0..self.n_inputs {
            rec.push(s.inputs.get(k).map(value_cell).unwrap_or_default());
        }
        rec.push(row.exit.as_str().into());
        rec.push(number_cell(row.t_end));
        rec.push(row.steps.to_string());
        rec.push(row.faults.to_string());
        for m in &self.metrics {
            rec.push(row.metrics.get(m).map(number_cell).unwrap_or_default());
        }
        for k in row.metrics.0.keys() {
            if !self.metrics.contains(k) {
                *self.dropped.entry(k.clone()).or_default() += 1;
            }
        }
        // One line: no newlines inside the reason.
        rec.push(row.reason.replace(['\n', '\r'], " "));
        let io = |e: csv::Error| SimError::Io(format!("writing a row: {e}"));
        self.w.write_record(&rec).map_err(io)?;
        self.w.flush().map_err(|e| SimError::Io(format!("writing a row: {e}")))?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Metrics that runs reported but that are not columns, with the number of runs.
    pub fn dropped(&self) -> &BTreeMap<String, u64> {
        &self.dropped
    }
}

/// The numeric and text columns of a rows file, read back.
#[derive(Debug, Clone, Default)]
pub struct Columns {
    /// Column names, as in the header.
    pub names: Vec<String>,
    /// Every column parsed as numbers (NaN where a cell is empty or text).
    pub numbers: Vec<Vec<f64>>,
    /// The `exit` column.
    pub exit: Vec<Option<Exit>>,
    /// The text of the columns listed in `keep_text` when read (e.g. string inputs).
    pub text: BTreeMap<String, Vec<String>>,
}

impl Columns {
    /// Read `path`, keeping the text of the columns in `keep_text`.
    pub fn read(path: &Path, keep_text: &[String]) -> Result<Self, SimError> {
        let mut r = csv::Reader::from_path(path).map_err(csv_err(path))?;
        let names: Vec<String> = r.headers().map_err(csv_err(path))?.iter().map(String::from).collect();
        let mut numbers = vec![Vec::new(); names.len()];
        let mut exit = Vec::new();
        let mut text: BTreeMap<String, Vec<String>> =
            keep_text.iter().filter(|k| names.contains(k)).map(|k| (k.clone(), Vec::new())).collect();
        let exit_col = names.iter().position(|n| n == "exit");
        let text_cols: Vec<(usize, String)> = names
            .iter()
            .enumerate()
            .filter(|(_, n)| text.contains_key(*n))
            .map(|(i, n)| (i, n.clone()))
            .collect();
        for rec in r.records() {
            let rec = rec.map_err(csv_err(path))?;
            for (j, col) in numbers.iter_mut().enumerate() {
                col.push(rec.get(j).and_then(|c| c.parse::<f64>().ok()).unwrap_or(f64::NAN));
            }
            exit.push(exit_col.and_then(|j| rec.get(j)).and_then(Exit::parse));
            for (j, n) in &text_cols {
                text.get_mut(n).expect("kept").push(rec.get(*j).unwrap_or_default().to_string());
            }
        }
        Ok(Self { names, numbers, exit, text })
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.exit.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.exit.is_empty()
    }

    /// The numbers of column `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|j| self.numbers[j].as_slice())
    }
}

/// Join shard files (each sorted by run, as the runner writes them) into `out`, sorted by run,
/// streaming (one row per shard in memory). Every shard must have the same header. Returns the
/// number of rows; a run found in two shards is an error.
pub fn merge(shards: &[&Path], out: &Path) -> Result<u64, SimError> {
    let mut readers = Vec::new();
    let mut header: Option<csv::StringRecord> = None;
    for p in shards {
        let mut r = csv::Reader::from_path(p).map_err(csv_err(p))?;
        let h = r.headers().map_err(csv_err(p))?.clone();
        match &header {
            None => header = Some(h),
            Some(h0) if *h0 != h => {
                return Err(SimError::Scenario(format!(
                    "{}: its columns differ from {}'s: not shards of one campaign",
                    p.display(),
                    shards[0].display()
                )));
            }
            Some(_) => {}
        }
        readers.push((p, r.into_records()));
    }
    let header = header.ok_or_else(|| SimError::Scenario("no shard files to merge".into()))?;
    let f = File::create(out).map_err(|e| SimError::Io(format!("{}: {e}", out.display())))?;
    let mut w = csv::Writer::from_writer(BufWriter::new(f));
    w.write_record(&header).map_err(csv_err(out))?;
    let run_of = |rec: &csv::StringRecord, p: &Path| -> Result<u64, SimError> {
        rec.get(0)
            .and_then(|c| c.parse().ok())
            .ok_or_else(|| SimError::Scenario(format!("{}: a row without a run index", p.display())))
    };
    let mut heads: Vec<Option<(u64, csv::StringRecord)>> = Vec::new();
    for (p, it) in readers.iter_mut() {
        heads.push(match it.next() {
            Some(r) => {
                let r = r.map_err(csv_err(p))?;
                Some((run_of(&r, p)?, r))
            }
            None => None,
        });
    }
    let mut n = 0;
    let mut last: Option<u64> = None;
    while let Some(k) =
        (0..heads.len()).filter(|k| heads[*k].is_some()).min_by_key(|k| heads[*k].as_ref().map(|h| h.0))
    {
        let (run, rec) = heads[k].take().expect("some");
        if last == Some(run) {
            return Err(SimError::Scenario(format!(
                "run {run} is in two shards: not shards of one campaign"
            )));
        }
        if last.is_some_and(|l| run < l) {
            return Err(SimError::Scenario(format!("{}: rows not sorted by run", readers[k].0.display())));
        }
        last = Some(run);
        w.write_record(&rec).map_err(csv_err(out))?;
        n += 1;
        let (p, it) = &mut readers[k];
        heads[k] = match it.next() {
            Some(r) => {
                let r = r.map_err(csv_err(p))?;
                Some((run_of(&r, p)?, r))
            }
            None => None,
        };
    }
    w.flush().map_err(|e| SimError::Io(format!("{}: {e}", out.display())))?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_round_trip() {
        for x in [0.1, 1e-7, 123456.789, -0.0, 1e300, f64::MIN_POSITIVE] {
            assert_eq!(number_cell(x).parse::<f64>().unwrap().to_bits(), x.to_bits(), "{x}");
        }
        assert!(number_cell(f64::NAN).parse::<f64>().unwrap().is_nan());
        assert_eq!(number_cell(f64::INFINITY).parse::<f64>().unwrap(), f64::INFINITY);
        assert_eq!(value_cell(&Value::Integer(3)), "3");
        assert_eq!(value_cell(&Value::String("se3".into())), "se3");
    }

    #[test]
    fn exits_round_trip() {
        for e in [Exit::Completed, Exit::Diverged, Exit::Invalid, Exit::Failed, Exit::Panicked] {
            assert_eq!(Exit::parse(e.as_str()), Some(e));
        }
    }
}
