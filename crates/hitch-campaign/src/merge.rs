//! Joining shards (`merge`, all or nothing) and summarizing a killed campaign from its rows
//! (`summarize`): what reads a campaign folder back, beside [`super::output`], which writes it.

use super::output::{
    Meta, Report, drop_partial_line, file_names, fold_in, io, rows_runs, rows_steps, summarize_folder,
    write_json,
};
use super::rows::{Columns, merge as merge_rows};
use super::runs::Runs;
use super::stats::{input_names, metric_names};
use hitch_sim::SimError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The statistics, `summary.json`, `summary.md` and plots of the whole (unsharded) campaign in
/// `dir` from the rows it holds, without flying anything: for a campaign that was killed (its
/// `campaign.json` still says what was planned). A row cut short at the end is dropped;
/// `campaign.json` is rewritten (atomically) with the rows counted; the runs without a row are
/// the missing ones.
pub fn summarize(dir: &Path) -> Result<Report, SimError> {
    let meta_path = dir.join("campaign.json");
    let text = std::fs::read_to_string(&meta_path).map_err(io(&meta_path))?;
    let mut meta: Meta = serde_json::from_str(&text).map_err(|e| {
        SimError::Scenario(format!("{}: not a campaign description ({e})", meta_path.display()))
    })?;
    if meta.shard.is_some() {
        return Err(SimError::Scenario(format!(
            "{}: a shard's description; merge the shards (`hitch campaign merge`)",
            meta_path.display()
        )));
    }
    let rows = dir.join("runs.csv");
    let part = rows.with_extension("csv.part");
    if !(rows.exists() && drop_partial_line(&rows)?) {
        return Err(SimError::Scenario(format!("{}: no rows to summarize", rows.display())));
    }
    let header = super::rows::header(&meta.inputs, &meta.metrics);
    let total = meta.runs_total;
    let planned = |r: u64| r < total;
    rows_runs(&rows, &header, planned, None)?;
    if part.exists() && drop_partial_line(&part)? {
        rows_runs(&part, &header, planned, None)?;
        fold_in(&rows, &part)?;
    }
    let runs = rows_runs(&rows, &header, planned, None)?;
    let missing = Runs::range(0..meta.runs_total).without(runs.iter());
    meta.runs_finished = runs.len();
    meta.complete = missing.is_empty();
    meta.steps = rows_steps(&rows)?;
    write_json(&meta_path, &meta)?;
    summarize_folder(dir, meta, missing, Duration::ZERO)
}

/// Join the shards in `dir` (`runs-shard-<i>-of-<n>.csv` with their `campaign-shard-*.json`)
/// into `out`'s `runs.csv`, `campaign.json`, statistics and plots. Every shard of one `n`
/// must be there, from one campaign (same fingerprint), complete, and hold the rows its
/// description counts; [`merge_partial`] merges incomplete shards too.
///
/// All or nothing: the outputs are written to a folder beside them and moved into place only
/// when the whole merge succeeded, so a merge that fails (a truncated, doubled or missing
/// shard) leaves the previous result as it was.
pub fn merge(dir: &Path, out: &Path) -> Result<Report, SimError> {
    merge_with(dir, out, false)
}

/// [`merge`], accepting shards that did not finish (interrupted): the result is marked
/// incomplete (`complete: false`) and lists the missing runs.
pub fn merge_partial(dir: &Path, out: &Path) -> Result<Report, SimError> {
    merge_with(dir, out, true)
}

/// The rows of a rows file (streaming), and whether its last line is whole.
fn count_rows(p: &Path) -> Result<(u64, bool), SimError> {
    use std::io::Read;
    let mut f = std::fs::File::open(p).map_err(io(p))?;
    let mut buf = vec![0u8; 1 << 16];
    let (mut newlines, mut last, mut any) = (0u64, b'\n', false);
    loop {
        let n = f.read(&mut buf).map_err(io(p))?;
        if n == 0 {
            break;
        }
        newlines += buf[..n].iter().filter(|b| **b == b'\n').count() as u64;
        last = buf[n - 1];
        any = true;
    }
    let whole = !any || last == b'\n';
    let lines = newlines + u64::from(!whole);
    Ok((lines.saturating_sub(1), whole))
}

fn merge_with(dir: &Path, out: &Path, partial: bool) -> Result<Report, SimError> {
    let mut metas: Vec<Meta> = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io(dir))? {
        let p = e.map_err(io(dir))?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if name.starts_with("campaign-shard-") && name.ends_with(".json") {
            let text = std::fs::read_to_string(&p).map_err(io(&p))?;
            let m: Meta = serde_json::from_str(&text)
                .map_err(|e| SimError::Scenario(format!("{}: {e}", p.display())))?;
            metas.push(m);
        }
    }
    if metas.is_empty() {
        return Err(SimError::Scenario(format!(
            "{}: no campaign-shard-<i>-of-<n>.json files (run `hitch campaign <file> --shard i/n --out {}` first)",
            dir.display(),
            dir.display()
        )));
    }
    metas.sort_by_key(|m| m.shard.map(|s| s[0]));
    let m0 = metas[0].clone();
    let n = m0.shard.map_or(1, |s| s[1]);
    for m in &metas {
        if m.fingerprint != m0.fingerprint || m.shard.map(|s| s[1]) != Some(n) {
            return Err(SimError::Scenario(format!(
                "{}: shards of different campaigns (fingerprints {} and {}, or shard counts)",
                dir.display(),
                m0.fingerprint,
                m.fingerprint
            )));
        }
    }
    let mut have: Vec<u64> = metas.iter().filter_map(|m| m.shard.map(|s| s[0])).collect();
    have.sort_unstable();
    // (Not a list of the absent: a shard file may claim any count.)
    let absent = Runs::range(0..n).without(have);
    if !absent.is_empty() {
        return Err(SimError::Scenario(format!(
            "{}: shards {} of {n} are missing (their runs-shard-<i>-of-{n}.csv and campaign-shard-<i>-of-{n}.json)",
            dir.display(),
            absent
        )));
    }
    if m0.runs_total > super::MAX_RUNS {
        return Err(SimError::Scenario(format!(
            "{}: the shards' campaign has {} runs, more than a campaign may ({}): not a campaign hitch wrote",
            dir.display(),
            m0.runs_total,
            super::MAX_RUNS
        )));
    }
    let planned: u64 = metas.iter().map(|m| m.runs_planned).sum();
    if metas.iter().any(|m| m.runs_total != m0.runs_total) || planned != m0.runs_total {
        return Err(SimError::Scenario(format!(
            "{}: the shards plan {planned} runs between them, their descriptions say the campaign has {}: not shards of one campaign",
            dir.display(),
            m0.runs_total
        )));
    }
    let paths: Vec<PathBuf> = (0..n).map(|i| dir.join(file_names(Some((i, n))).0)).collect();
    // Each shard's rows are the ones its description counts, its last row whole; an
    // unfinished shard only when asked.
    let mut wrong = Vec::new();
    let mut unfinished = Vec::new();
    for (m, p) in metas.iter().zip(&paths) {
        let i = m.shard.map_or(0, |s| s[0]);
        let (rows, whole) = count_rows(p)?;
        if !whole {
            wrong.push(format!("shard {i}: its last row is cut short"));
        } else if rows != m.runs_finished {
            wrong.push(format!("shard {i}: {rows} rows where its description counts {}", m.runs_finished));
        }
        if !m.complete {
            unfinished.push(i);
        }
    }
    if !wrong.is_empty() {
        return Err(SimError::Scenario(format!(
            "{}: shards that do not hold what they say ({}): fly them again (they resume)",
            dir.display(),
            wrong.join("; ")
        )));
    }
    if !unfinished.is_empty() && !partial {
        return Err(SimError::Scenario(format!(
            "{}: shards {} of {n} did not finish (fly them again, they resume; or merge the partial results with --partial)",
            dir.display(),
            Runs::from_iter(unfinished)
        )));
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    // Everything is written here first and moved into `out` once all of it succeeded.
    let stage = out.join(".merging");
    if stage.exists() {
        std::fs::remove_dir_all(&stage).map_err(io(&stage))?;
    }
    std::fs::create_dir_all(&stage).map_err(io(&stage))?;
    let staged = merge_staged(&metas, &paths, &stage, m0);
    let report = match staged {
        Ok(r) => r,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(e);
        }
    };
    // Into place: each file renamed over its old one; the figures' folder replaced.
    let moved = |name: &str| -> Result<(), SimError> {
        let (from, to) = (stage.join(name), out.join(name));
        if from.is_dir() && to.exists() {
            std::fs::remove_dir_all(&to).map_err(io(&to))?;
        }
        std::fs::rename(&from, &to).map_err(io(&to))
    };
    for name in ["runs.csv", "summary.json", "summary.md", "plots", "campaign.json"] {
        if stage.join(name).exists() {
            moved(name)?;
        }
    }
    std::fs::remove_dir_all(&stage).map_err(io(&stage))?;
    let at = |p: &Path| out.join(p.strip_prefix(&stage).unwrap_or(p));
    Ok(Report { rows: at(&report.rows), plots: report.plots.iter().map(|p| at(p)).collect(), ..report })
}

/// The merge of `paths` written into `stage`.
fn merge_staged(metas: &[Meta], paths: &[PathBuf], stage: &Path, m0: Meta) -> Result<Report, SimError> {
    let rows = stage.join("runs.csv");
    let start = Instant::now();
    let refs: Vec<&Path> = paths.iter().map(PathBuf::as_path).collect();
    merge_rows(&refs, &rows)?;
    // Which runs are missing: every index without a row.
    let cols = Columns::read(&rows, &[])?;
    // The rows are sorted by run: the gaps between them (memory for the missing, not for all).
    let have = cols.column("run").unwrap_or(&[]).iter().map(|&r| r as u64);
    let missing = Runs::range(0..m0.runs_total).without(have);
    let mut dropped = BTreeMap::new();
    for m in metas {
        for (k, v) in &m.dropped_metrics {
            *dropped.entry(k.clone()).or_insert(0) += v;
        }
    }
    let meta = Meta {
        shard: None,
        runs_planned: m0.runs_total,
        runs_finished: cols.len() as u64,
        complete: missing.is_empty(),
        dropped_metrics: dropped,
        threads: metas.iter().map(|m| m.threads).sum(),
        wall_time_s: metas.iter().map(|m| m.wall_time_s).sum(),
        steps: metas.iter().map(|m| m.steps).sum(),
        loop_time_s: metas.iter().map(|m| m.loop_time_s).sum(),
        inputs: input_names(&cols),
        metrics: metric_names(&cols),
        ..m0
    };
    write_json(&stage.join("campaign.json"), &meta)?;
    summarize_folder(stage, meta, missing, start.elapsed())
}
