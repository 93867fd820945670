//! A campaign's output folder: the rows, a description of the campaign (`campaign.json`), and
//! for a whole campaign (unsharded, or merged) the statistics (`summary.json`, `summary.md`)
//! and the figures (`plots/`).
//!
//! | file | what |
//! |---|---|
//! | `runs.csv` | one row per finished run, sorted by run ([`super::rows`]) |
//! | `campaign.json` | name, scenario, fingerprint, runs, inputs, metric columns, wall time, steps |
//! | `summary.json` | the statistics ([`super::stats`]) and the missing runs |
//! | `summary.md` | the same as tables |
//! | `plots/*.svg` | [`super::plot`] |
//! | `logs/run-<i>.mcap` | with `--logs`: every run's log |
//!
//! A shard writes `runs-shard-<i>-of-<n>.csv` and `campaign-shard-<i>-of-<n>.json` only;
//! [`super::merge()`] joins a folder's shards into the files above (and summarizes a killed
//! campaign).
//!
//! **Resume.** [`execute`] into a folder that already holds this campaign (the same file, by
//! its fingerprint, and the same shard) keeps every complete row there and flies only the
//! runs without one: its `runs.csv` is then byte for byte the uninterrupted campaign's. A row
//! is one line written and flushed at once; a line cut short by a kill (no newline at its end)
//! is dropped and its run flown again. The new rows go to `runs.csv.part` and are merged in
//! run order when the campaign ends or is interrupted, so a kill during a resume loses nothing
//! already kept either. A folder holding another campaign is refused, unless
//! [`CampaignOptions::overwrite`]. `campaign.json` is written atomically (a temporary file,
//! synced, renamed over it), so it is always a whole description, never half of one; its
//! `runs_finished` counts the rows when it was written (a killed campaign's says what was
//! planned; resuming it counts the rows again, and their steps). `dropped_metrics` and
//! `wall_time_s` count over the invocations that ended, not over one that was killed.

use super::rows::{Columns, RowWriter, merge as merge_rows};
use super::runner::{Completion, Progress, Runner};
use super::runs::Runs;
use super::stats::{Stats, stats};
use super::{Campaign, plot};
use hitch_sim::SimError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What `campaign.json` (or a shard's) records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Campaign name.
    pub name: String,
    /// Campaign description.
    pub description: String,
    /// Scenario name.
    pub scenario: String,
    /// [`Campaign::fingerprint`].
    pub fingerprint: String,
    /// Runs in the whole campaign.
    pub runs_total: u64,
    /// Runs per grid point.
    pub runs_per_point: u64,
    /// `[i, n]` for shard `i` of `n`.
    pub shard: Option<[u64; 2]>,
    /// Runs this file was to hold.
    pub runs_planned: u64,
    /// Rows written.
    pub runs_finished: u64,
    /// Every planned run has its row.
    pub complete: bool,
    /// The input columns.
    pub inputs: Vec<String>,
    /// The swept ones among them.
    pub swept: Vec<String>,
    /// The metric columns.
    pub metrics: Vec<String>,
    /// Metrics runs reported that are not columns, with their number of runs.
    pub dropped_metrics: BTreeMap<String, u64>,
    /// Worker threads (summed over shards after a merge).
    pub threads: usize,
    /// Wall time of the runs (s; summed over shards after a merge).
    pub wall_time_s: f64,
    /// Physics steps of all rows.
    pub steps: u64,
    /// The runs' simulation loops' wall times, summed (s): `wall_time_s × threads` minus this
    /// is what the campaign machinery (drawing, building scenarios, rows) and idle workers cost.
    #[serde(default)]
    pub loop_time_s: f64,
    /// The hitch version that flew the rows: a resume by another version is refused (its rows
    /// might not be the ones this version flies).
    #[serde(default)]
    pub hitch_version: String,
}

/// Options of [`execute`].
#[derive(Default)]
pub struct CampaignOptions {
    /// The output folder (created).
    pub out: PathBuf,
    /// Worker threads; 0: one per core.
    pub threads: usize,
    /// Run only shard `i` of `n`.
    pub shard: Option<(u64, u64)>,
    /// Write every run's MCAP log to `out/logs/`.
    pub logs: bool,
    /// Stop cleanly when set (Ctrl-C): finished rows are kept.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Progress after each run.
    pub progress: Option<Box<dyn FnMut(Progress)>>,
    /// Start afresh in `out` even when it holds another campaign's (or this one's) results;
    /// otherwise this campaign resumes there and another is refused.
    pub overwrite: bool,
}

/// What a campaign (or a merge) produced.
#[derive(Debug)]
pub struct Report {
    /// The description written.
    pub meta: Meta,
    /// The rows file.
    pub rows: PathBuf,
    /// Runs missing (interrupted, or in no shard).
    pub missing: Runs,
    /// The statistics (a whole campaign only).
    pub stats: Option<Stats>,
    /// Figures written.
    pub plots: Vec<PathBuf>,
    /// Wall time.
    pub wall_time: Duration,
    /// Rows kept from earlier invocations (a resumed campaign), 0 when it started afresh.
    pub resumed: u64,
}

pub(crate) fn io(p: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |e| SimError::Io(format!("{}: {e}", p.display()))
}

/// Write `v` to `p` atomically: to a temporary file beside it, synced, then renamed over it, so
/// that `p` is always a whole file (the old one or the new one).
pub(crate) fn write_json(p: &Path, v: &impl Serialize) -> Result<(), SimError> {
    use std::io::Write;
    let text = serde_json::to_string_pretty(v).map_err(|e| SimError::Io(e.to_string()))?;
    let tmp = p.with_extension("json.tmp");
    let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    f.write_all((text + "\n").as_bytes()).map_err(io(&tmp))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, p).map_err(io(p))
}

/// Cut a rows file after its last whole line (a row cut short by a kill has no newline at its
/// end). Returns whether a whole header line remains.
pub(crate) fn drop_partial_line(p: &Path) -> Result<bool, SimError> {
    let bytes = std::fs::read(p).map_err(io(p))?;
    let keep = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
    if keep < bytes.len() {
        let f = std::fs::OpenOptions::new().write(true).open(p).map_err(io(p))?;
        f.set_len(keep as u64).map_err(io(p))?;
        f.sync_all().map_err(io(p))?;
    }
    Ok(keep > 0)
}

/// The run indices of a rows file's rows, checked: the header is `header`, every run is
/// `planned`, and the runs increase.
pub(crate) fn rows_runs(
    p: &Path,
    header: &[String],
    planned: impl Fn(u64) -> bool,
    interrupt: Option<&AtomicBool>,
) -> Result<Runs, SimError> {
    let bad =
        |why: String| SimError::Scenario(format!("{}: {why}; pass --overwrite to start afresh", p.display()));
    let mut r = csv::Reader::from_path(p).map_err(|e| bad(e.to_string()))?;
    let h: Vec<String> = r.headers().map_err(|e| bad(e.to_string()))?.iter().map(String::from).collect();
    if h != header {
        return Err(bad("its columns are not this campaign's".into()));
    }
    // As progressions: a killed campaign's rows are one run after another, one piece.
    let mut runs = Runs::new();
    let mut last: Option<u64> = None;
    for (k, rec) in r.records().enumerate() {
        // Millions of rows take seconds: Ctrl-C is heard meanwhile.
        if k % 4096 == 0 && interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
            return Err(interrupted(&format!("while reading the rows of {}", p.display())));
        }
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        let run: u64 =
            rec.get(0).and_then(|c| c.parse().ok()).ok_or_else(|| bad("a row without a run".into()))?;
        if !planned(run) {
            return Err(bad(format!("run {run} is not one of this campaign's (or this shard's)")));
        }
        if last.is_some_and(|l| l >= run) {
            return Err(bad(format!("run {run} out of order or twice")));
        }
        last = Some(run);
        runs.push(run);
    }
    Ok(runs)
}

/// The error of a campaign interrupted before its first run: nothing was changed.
pub(crate) fn interrupted(when: &str) -> SimError {
    SimError::Scenario(format!("interrupted {when}, before any run: nothing was flown or changed"))
}

/// Merge the rows of `part` into `rows` (both sorted by run), through a temporary file renamed
/// over `rows`; then remove `part`. Returns the rows.
pub(crate) fn fold_in(rows: &Path, part: &Path) -> Result<u64, SimError> {
    let tmp = rows.with_extension("csv.tmp");
    let n = merge_rows(&[rows, part], &tmp)?;
    std::fs::File::open(&tmp).and_then(|f| f.sync_all()).map_err(io(&tmp))?;
    std::fs::rename(&tmp, rows).map_err(io(rows))?;
    std::fs::remove_file(part).map_err(io(part))?;
    Ok(n)
}

/// The `steps` column of a rows file, summed (streaming).
pub(crate) fn rows_steps(p: &Path) -> Result<u64, SimError> {
    let mut r = csv::Reader::from_path(p).map_err(|e| SimError::Io(format!("{}: {e}", p.display())))?;
    let j = r
        .headers()
        .map_err(|e| SimError::Io(format!("{}: {e}", p.display())))?
        .iter()
        .position(|h| h == "steps")
        .ok_or_else(|| SimError::Io(format!("{}: no steps column", p.display())))?;
    let mut n = 0u64;
    for rec in r.records() {
        let rec = rec.map_err(|e| SimError::Io(format!("{}: {e}", p.display())))?;
        n += rec.get(j).and_then(|c| c.parse::<u64>().ok()).unwrap_or(0);
    }
    Ok(n)
}

/// What a folder already holds of this campaign.
struct Kept {
    /// The description found there.
    meta: Meta,
    /// The runs with a row.
    runs: Runs,
}

/// The state of `out` for this campaign: `None` to start afresh (nothing there, or
/// `overwrite`); the kept rows to resume; an error for another campaign's folder.
fn kept(
    out: &Path,
    meta_path: &Path,
    rows_path: &Path,
    meta: &Meta,
    planned: &Runs,
    overwrite: bool,
    interrupt: Option<&AtomicBool>,
) -> Result<Option<Kept>, SimError> {
    if overwrite || !meta_path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(meta_path).map_err(io(meta_path))?;
    let old: Meta = serde_json::from_str(&text).map_err(|e| {
        SimError::Scenario(format!(
            "{}: not a campaign description ({e}); pass --overwrite to start the campaign afresh in {}",
            meta_path.display(),
            out.display()
        ))
    })?;
    if old.hitch_version != meta.hitch_version {
        return Err(SimError::Scenario(format!(
            "{} holds rows flown by hitch {:?}, this is hitch {}: pass --overwrite to fly them again, or another --out",
            out.display(),
            old.hitch_version,
            meta.hitch_version
        )));
    }
    if old.fingerprint != meta.fingerprint || old.shard != meta.shard {
        let shard = |s: Option<[u64; 2]>| s.map_or("whole".to_string(), |[i, n]| format!("shard {i}/{n}"));
        return Err(SimError::Scenario(format!(
            "{} holds campaign {:?} ({}, fingerprint {}), not this one ({:?}, {}, fingerprint {}): \
             pass --overwrite to replace it, or another --out",
            out.display(),
            old.name,
            shard(old.shard),
            old.fingerprint,
            meta.name,
            shard(meta.shard),
            meta.fingerprint
        )));
    }
    let header = super::rows::header(&meta.inputs, &meta.metrics);
    let part = rows_path.with_extension("csv.part");
    let has = |p: &Path| -> Result<bool, SimError> { Ok(p.exists() && drop_partial_line(p)?) };
    if !has(rows_path)? {
        // Killed before its header: nothing kept.
        let _ = std::fs::remove_file(&part);
        return Ok(Some(Kept { meta: old, runs: Runs::new() }));
    }
    let planned = |r: u64| planned.contains(r);
    rows_runs(rows_path, &header, planned, interrupt)?;
    if has(&part)? {
        // A resume killed before it merged its rows: merge them now.
        rows_runs(&part, &header, planned, interrupt)?;
        fold_in(rows_path, &part)?;
    } else if part.exists() {
        std::fs::remove_file(&part).map_err(io(&part))?;
    }
    let runs = rows_runs(rows_path, &header, planned, interrupt)?;
    Ok(Some(Kept { meta: old, runs }))
}

/// The file names of shard `i` of `n` (or of the whole campaign).
pub fn file_names(shard: Option<(u64, u64)>) -> (String, String) {
    match shard {
        Some((i, n)) => (format!("runs-shard-{i}-of-{n}.csv"), format!("campaign-shard-{i}-of-{n}.json")),
        None => ("runs.csv".into(), "campaign.json".into()),
    }
}

/// Fly a campaign (or one shard of it) into `opts.out`.
pub fn execute(c: &Campaign, mut opts: CampaignOptions) -> Result<Report, SimError> {
    let out = opts.out.clone();
    std::fs::create_dir_all(&out).map_err(io(&out))?;
    // The runs to fly, computed (one progression), never listed.
    let planned = match opts.shard {
        Some((i, n)) => c.shard(i, n)?,
        None => Runs::range(0..c.len()),
    };
    let logs = opts.logs.then(|| out.join("logs"));
    if let Some(l) = &logs {
        std::fs::create_dir_all(l).map_err(io(l))?;
    }
    let metrics = c.metric_columns_or_interrupt(opts.interrupt.as_ref())?;
    let (rows_name, meta_name) = file_names(opts.shard);
    let rows_path = out.join(&rows_name);
    let mut meta = Meta {
        name: c.file.name.clone(),
        description: c.file.description.clone(),
        scenario: c.scenario_name.clone(),
        fingerprint: c.fingerprint().to_string(),
        runs_total: c.len(),
        runs_per_point: c.file.runs,
        shard: opts.shard.map(|(i, n)| [i, n]),
        runs_planned: planned.len(),
        runs_finished: 0,
        complete: false,
        inputs: c.input_names(),
        swept: c.swept_names(),
        metrics: metrics.clone(),
        dropped_metrics: BTreeMap::new(),
        threads: 0,
        wall_time_s: 0.0,
        steps: 0,
        loop_time_s: 0.0,
        hitch_version: env!("CARGO_PKG_VERSION").into(),
    };
    let meta_path = out.join(&meta_name);
    let kept =
        kept(&out, &meta_path, &rows_path, &meta, &planned, opts.overwrite, opts.interrupt.as_deref())?;
    // More workers than a few per core only slow the campaign down (and each takes a while to
    // start, deaf to Ctrl-C meanwhile).
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if opts.threads > 4 * cores {
        return Err(hitch_core::ParamError::new(
            "threads",
            opts.threads,
            format!("at most {} (4 per core on the {cores} here), or 0 for one per core", 4 * cores),
        )
        .into());
    }
    let mut runner = Runner::new(opts.threads);
    meta.threads = runner.threads();
    // The runs to fly: those without a row.
    let todo = match &kept {
        Some(k) => planned.without(k.runs.iter()),
        None => planned,
    };
    if let Some(k) = &kept {
        meta.runs_finished = k.runs.len();
        meta.dropped_metrics = k.meta.dropped_metrics.clone();
    }
    // Written first, so a killed campaign still says what it was.
    write_json(&meta_path, &meta)?;
    if let Some(f) = opts.interrupt.take() {
        runner = runner.interrupt(f);
    }
    if let Some(p) = opts.progress.take() {
        runner = runner.progress(p);
    }
    let part_path = rows_path.with_extension("csv.part");
    let write_to = if kept.is_some() && rows_path.exists() { &part_path } else { &rows_path };
    let mut writer = RowWriter::create(write_to, &meta.inputs, &metrics)?;
    let start = Instant::now();
    let steps = std::cell::Cell::new(0u64);
    let loop_time = std::cell::Cell::new(Duration::ZERO);
    let completion = c.each(
        &mut runner,
        &todo,
        |s| hitch_scenario::RunOptions {
            out: logs.as_deref().map(|d| super::log_path(d, s.index)),
            ..Default::default()
        },
        super::Row::from_run,
        |_, row| {
            steps.set(steps.get() + row.steps);
            loop_time.set(loop_time.get() + row.loop_time);
            writer.write(&row)
        },
    )?;
    let wall = start.elapsed();
    for (k, v) in writer.dropped() {
        *meta.dropped_metrics.entry(k.clone()).or_insert(0) += v;
    }
    let new_rows = writer.rows();
    drop(writer);
    meta.runs_finished = match &kept {
        Some(_) if write_to == &part_path => fold_in(&rows_path, &part_path)?,
        _ => meta.runs_finished + new_rows,
    };
    meta.complete = completion.is_complete();
    meta.wall_time_s = wall.as_secs_f64() + kept.as_ref().map_or(0.0, |k| k.meta.wall_time_s);
    // Resumed: the steps of every row, counted from the rows (a killed run's description did not
    // get to count them).
    meta.steps = if kept.is_some() { rows_steps(&rows_path)? } else { steps.get() };
    meta.loop_time_s = loop_time.get().as_secs_f64() + kept.as_ref().map_or(0.0, |k| k.meta.loop_time_s);
    write_json(&meta_path, &meta)?;
    let Completion { missing, .. } = completion;
    let resumed = kept.as_ref().map_or(0, |k| k.runs.len());
    if opts.shard.is_some() {
        return Ok(Report {
            meta,
            rows: rows_path,
            missing,
            stats: None,
            plots: vec![],
            wall_time: wall,
            resumed,
        });
    }
    let mut report = summarize_folder(&out, meta, missing, wall)?;
    report.resumed = resumed;
    Ok(report)
}

/// The statistics, `summary.json`, `summary.md` and plots of a whole campaign's rows in `dir`.
pub(crate) fn summarize_folder(
    dir: &Path,
    meta: Meta,
    missing: Runs,
    wall: Duration,
) -> Result<Report, SimError> {
    let rows = dir.join("runs.csv");
    let cols = Columns::read(&rows, &meta.swept)?;
    let st = stats(&cols, &meta.swept);
    let plots = plot::write_all(&dir.join("plots"), &meta.name, &cols, &st, &meta.swept, &meta.metrics)
        .map_err(|e| SimError::Io(format!("plots: {e}")))?;
    let missing_ranges = missing.to_string();
    write_json(
        &dir.join("summary.json"),
        &serde_json::json!({
            "campaign": meta, "missing": missing.len(), "missing_runs": missing_ranges, "stats": st,
        }),
    )?;
    let md = markdown(&meta, &st, &missing);
    std::fs::write(dir.join("summary.md"), &md).map_err(io(&dir.join("summary.md")))?;
    Ok(Report { meta, rows, missing, stats: Some(st), plots, wall_time: wall, resumed: 0 })
}

fn num(x: f64) -> String {
    if x.is_nan() {
        "—".into()
    } else if x != 0.0 && (x.abs() >= 1e5 || x.abs() < 1e-3) {
        format!("{x:.3e}")
    } else {
        format!("{x:.4}")
    }
}

/// The statistics as Markdown tables (what `hitch campaign` prints).
pub fn markdown(meta: &Meta, st: &Stats, missing: &Runs) -> String {
    let o = &st.overall;
    let mut s = format!("# campaign {} — scenario {}\n\n", meta.name, meta.scenario);
    if !meta.description.is_empty() {
        s += &format!("{}\n\n", meta.description);
    }
    let exits: Vec<String> = o.exits.iter().map(|(k, v)| format!("{v} {k}")).collect();
    s += &format!(
        "{} of {} runs ({}); failure rate {:.2} %\n\n",
        o.runs,
        meta.runs_total,
        exits.join(", "),
        100.0 * o.failure_rate
    );
    if !missing.is_empty() {
        // The ranges, cut after a few hundred characters (an interrupted campaign misses a
        // few runs in flight and one tail; a sparse resume could miss many pieces).
        let mut shown = missing.to_string();
        if shown.len() > 400 {
            let cut = shown[..400].rfind(", ").unwrap_or(0);
            shown.truncate(cut);
            shown += ", …";
        }
        s += &format!("**missing {} runs**: {shown}\n\n", missing.len());
    }
    s += "| metric (completed runs) | n | mean | std | min | p5 | p50 | p95 | max |\n|---|---|---|---|---|---|---|---|---|\n";
    for (m, v) in &o.metrics {
        s += &format!(
            "| {m} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            v.n,
            num(v.mean),
            num(v.std),
            num(v.min),
            num(v.p5),
            num(v.p50),
            num(v.p95),
            num(v.max)
        );
    }
    if !st.grid.is_empty() {
        let shown: Vec<&String> = meta.metrics.iter().take(4).collect();
        s += &format!(
            "\n| grid | {} | runs | failure rate |{}\n|---|{}---|---|{}\n",
            meta.swept.join(" | "),
            shown.iter().map(|m| format!(" {m} (p50) |")).collect::<String>(),
            "---|".repeat(meta.swept.len()),
            "---|".repeat(shown.len())
        );
        for g in &st.grid {
            let vals: Vec<String> =
                meta.swept.iter().map(|k| g.inputs.get(k).cloned().unwrap_or_default()).collect();
            s += &format!(
                "| {} | {} | {} | {:.2} % |{}\n",
                g.grid,
                vals.join(" | "),
                g.stats.runs,
                100.0 * g.stats.failure_rate,
                shown
                    .iter()
                    .map(|m| format!(" {} |", g.stats.metrics.get(*m).map_or("—".into(), |v| num(v.p50))))
                    .collect::<String>()
            );
        }
    }
    if !meta.dropped_metrics.is_empty() {
        s += &format!(
            "\nmetrics reported by runs but not columns (set `metrics` in the campaign file to keep them): {}\n",
            meta.dropped_metrics
                .iter()
                .map(|(k, n)| format!("{k} ({n} runs)"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    s
}
