//! # hitch-campaign
//!
//! Campaigns: one scenario flown many times — Monte Carlo over seeds, random perturbations of
//! any field, grid sweeps — on all cores, with one row per run streamed to a CSV file,
//! statistics and SVG plots (`hitch campaign`).
//!
//! A campaign file names a scenario (a shipped name, a path relative to the campaign file, or
//! an inline `[scenario]` table), the number of runs per grid point, a seed, and the fields to
//! vary, addressed by their path in the scenario ([`path`]):
//!
//! ```toml
//! name = "mass_and_wind"
//! scenario = "hover_wind"          # or "my_scenario.toml", or an inline [scenario] table
//! runs = 200                       # replicates per grid point
//! seed = 1                         # replicate r flies with the scenario seed `seed + r`
//! metrics = ["rms_pos_err_m"]      # the metric columns (default: every metric of run 0)
//!
//! [[perturb]]
//! path = "vehicle.mass"
//! relative = 0.1                   # uniform within ±10 % of the scenario's value
//!
//! [[perturb]]
//! path = "wind.velocity[0]"
//! normal = [2.0, 0.5]              # mean, standard deviation
//!
//! [[sweep]]
//! path = "controller.kp[0]"
//! values = [4.0, 6.0, 8.0]         # or range = [start, stop, count]
//! ```
//!
//! Distributions: `uniform = [lo, hi]`, `normal = [mean, std]`, `relative = f` (uniform within
//! `value × (1 ± f)`), `relative_normal = f` (`value × (1 + f·N(0, 1))`). Several sweeps span
//! their Cartesian product, the first varying slowest; perturbations apply after the sweep
//! (a relative one is relative to the swept value).
//!
//! ```
//! use hitch_campaign::{Campaign, Exit};
//! let text = r#"
//!     name = "offsets"
//!     runs = 2
//!     [scenario]
//!     name = "hover"
//!     duration = 2.0
//!     vehicle = { preset = "generic_1kg" }
//!     reference = { type = "hover", position = [0.0, 0.0, 1.0] }
//!     initial = { position = [0.1, 0.0, 1.0] }
//!     [[sweep]]
//!     path = "initial.position[0]"
//!     values = [0.1, 0.3]
//! "#;
//! let c = Campaign::from_toml(text, std::path::Path::new("."), |_| None).unwrap();
//! assert_eq!(c.len(), 4); // two grid points, two replicates each
//! let row = c.replay(3, None).unwrap(); // grid point 1 (x0 = 0.3 m), replicate 1
//! assert_eq!(row.exit, Exit::Completed);
//! assert!(row.metrics.get("max_pos_err_m").unwrap() >= 0.3 - 1e-9);
//! ```
//!
//! **Run `i`** is grid point `i / runs`, replicate `i % runs`. Everything about it follows from
//! the campaign file and `i` alone: its scenario seed is `seed + replicate`, and its random
//! draws come from a ChaCha8 stream of that seed set apart for campaigns
//! ([`CAMPAIGN_STREAM`]). Replicate `r` therefore sees the same noise, gusts and draws at every
//! grid point (common random numbers: a metric's change along a sweep is the sweep's, not the
//! noise's). The run's row is the same on one thread or many, in one process or in shards
//! ([`Campaign::shard`]), and `hitch campaign <file> --replay i` flies it again with a log.
//!
//! **Lanes.** A worker takes four consecutive runs at a time ([`Runner::run_grouped`]), builds
//! them ([`Scenario::prepare`]) and, when they are simulations of one kind (a multirotor plant
//! with the same stack: their numbers may differ), flies them in lock step with one batched
//! integrator step for the four plants ([`hitch_sim::Simulation::run_lanes`],
//! [`hitch_core::lanes`]); otherwise one by one. Lane `l` is bit for bit the run alone, so
//! grouping changes the speed only: measured on `crazyflie_seeds`, 1 774 instructions per
//! simulated step against 4 250 alone.
//!
//! Rows are CSV rather than Parquet: a row is written and flushed as its run finishes, so an
//! interrupted or killed campaign leaves a readable file with every finished run (a Parquet
//! file is unreadable until its footer is written), shards join by concatenation, and every
//! tool (pandas, polars, R, a spreadsheet) reads it without a dependency on our side. 100 000
//! rows of 30 columns are about 30 MB; numbers are written in Rust's shortest round-trip form,
//! so nothing is lost to formatting.
//!
//! The pieces: [`runner`] (the parallel, ordered, interruptible runner, usable for any batch of
//! independent jobs), [`runs`] (sets of runs held as progressions: memory flat in the run count),
//! [`slurm`] (the shard of a Slurm array task), [`rows`] (the CSV rows, their reader and the shard
//! merge), [`stats`] (statistics over rows) and [`plot`] (histograms and metric-versus-parameter
//! figures).

pub mod file;
pub mod merge;
pub mod output;
pub mod path;
pub mod plot;
pub mod rows;
pub mod runner;
pub mod runs;
pub mod slurm;
pub mod stats;

pub use file::{CampaignFile, Distribution, PerturbSpec, ScenarioRef, SweepSpec};
pub use merge::{merge, merge_partial, summarize};
pub use output::{CampaignOptions, Meta, Report, execute};
pub use path::FieldPath;
pub use rows::{Exit, Row, RowWriter};
pub use runner::{Completion, Outcome, Progress, Runner};
pub use runs::Runs;

use hitch_core::lanes::LANES;
use hitch_scenario::{Registry, RunOptions, Scenario};
use hitch_sim::SimError;
use hitch_sim::harness::{RunResult, Termination};

/// A run built and ready to fly.
type Prepared = Box<dyn hitch_scenario::PreparedRun>;

/// Fly a prepared run alone; a panic is the run's.
fn fly(p: Prepared) -> Result<RunResult, RunError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| p.run())) {
        Ok(r) => r.map_err(RunError::Failed),
        Err(p) => Err(RunError::Panicked(panic_message(p.as_ref()))),
    }
}
use hitch_core::ParamError;
use rand::SeedableRng;
use std::path::{Path, PathBuf};
use toml::Value;

/// The ChaCha stream id of a run's campaign draws (apart from every [`hitch_sim::rng::Stream`]).
pub const CAMPAIGN_STREAM: u64 = 4 << 32;

/// Largest number of runs in one campaign.
pub const MAX_RUNS: u64 = 1 << 40;

/// Everything about one run that the campaign decides: its place, seed and inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Run index.
    pub index: u64,
    /// Grid point (`index / runs`).
    pub grid: u64,
    /// Replicate (`index % runs`).
    pub replicate: u64,
    /// The scenario seed.
    pub seed: u64,
    /// The value of every varied field, in column order.
    pub inputs: Vec<Value>,
}

/// Why a run produced no result.
#[derive(Debug)]
pub enum RunError {
    /// The inputs drawn make an invalid scenario (a mass drawn negative).
    Invalid(SimError),
    /// The run itself failed (a log that could not be written).
    Failed(SimError),
    /// The run panicked (a bug), with the panic's message.
    Panicked(String),
}

/// A loaded, validated campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The file as parsed.
    pub file: CampaignFile,
    /// The scenario's name.
    pub scenario_name: String,
    base: Value,
    sweeps: Vec<(FieldPath, Vec<Value>)>,
    perturbs: Vec<(FieldPath, Distribution)>,
    /// Input columns: the distinct paths, sweeps first.
    inputs: Vec<FieldPath>,
    fingerprint: String,
    registry: Registry,
}

fn perr(field: impl Into<String>, value: impl std::fmt::Display, range: impl Into<String>) -> SimError {
    ParamError::new(field, value, range).into()
}

/// FNV-1a, 64 bit: a fingerprint stable across platforms and Rust versions.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

impl Campaign {
    /// Read and validate a campaign file; a named scenario is looked up with `shipped` first
    /// (shipped names), then as a path relative to the file.
    pub fn load(path: &Path, shipped: impl Fn(&str) -> Option<&'static str>) -> Result<Self, SimError> {
        Self::load_in(&Registry::standard(), path, shipped)
    }

    /// [`Campaign::load`] with the families of `registry`.
    pub fn load_in(
        registry: &Registry,
        path: &Path,
        shipped: impl Fn(&str) -> Option<&'static str>,
    ) -> Result<Self, SimError> {
        let text =
            std::fs::read_to_string(path).map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_toml_in(registry, &text, &dir, shipped).map_err(|e| match e {
            SimError::Scenario(m) => SimError::Scenario(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parse and validate campaign text; a scenario path is relative to `dir`.
    pub fn from_toml(
        text: &str,
        dir: &Path,
        shipped: impl Fn(&str) -> Option<&'static str>,
    ) -> Result<Self, SimError> {
        Self::from_toml_in(&Registry::standard(), text, dir, shipped)
    }

    /// [`Campaign::from_toml`] with the families of `registry`.
    pub fn from_toml_in(
        registry: &Registry,
        text: &str,
        dir: &Path,
        shipped: impl Fn(&str) -> Option<&'static str>,
    ) -> Result<Self, SimError> {
        let file: CampaignFile = toml::from_str(text).map_err(|e| SimError::Scenario(e.to_string()))?;
        let (scenario_name, scenario) = match &file.scenario {
            ScenarioRef::Named(name) => {
                let p = dir.join(name);
                let text = if p.is_file() {
                    std::fs::read_to_string(&p).map_err(|e| SimError::Io(format!("{}: {e}", p.display())))?
                } else if let Some(t) = shipped(name) {
                    t.to_string()
                } else {
                    return Err(perr(
                        "scenario",
                        format!("{name:?}"),
                        format!(
                            "a shipped scenario (`hitch list`) or a file ({} does not exist)",
                            p.display()
                        ),
                    ));
                };
                let sc = registry
                    .load(&text)
                    .map_err(|e| SimError::Scenario(format!("scenario {name:?}: {e}")))?;
                (sc.file.name.clone(), sc.to_value()?)
            }
            ScenarioRef::Inline(t) => {
                let sc = registry
                    .load_value(Value::Table(t.clone()))
                    .map_err(|e| SimError::Scenario(format!("[scenario]: {e}")))?;
                (sc.file.name.clone(), sc.to_value()?)
            }
        };
        Self::new_in(registry, file, scenario_name, scenario)
    }

    /// A campaign over a loaded scenario (with the families it was loaded with).
    pub fn new(file: CampaignFile, scenario_name: String, scenario: &Scenario) -> Result<Self, SimError> {
        Self::new_in(scenario.registry(), file, scenario_name, scenario.to_value()?)
    }

    /// A campaign over a scenario given as a value ([`Scenario::to_value`]), with the families of
    /// `registry`.
    pub fn new_in(
        registry: &Registry,
        file: CampaignFile,
        scenario_name: String,
        base: Value,
    ) -> Result<Self, SimError> {
        if file.runs == 0 {
            return Err(perr("runs", 0, ">= 1 (runs per grid point)"));
        }
        let mut sweeps = Vec::new();
        for (k, s) in file.sweep.iter().enumerate() {
            let field = format!("sweep[{k}]");
            let path = parse_path(&format!("{field}.path"), &s.path)?;
            let values = match (&s.values, &s.range) {
                (Some(v), None) => {
                    if v.is_empty() {
                        return Err(perr(format!("{field}.values"), "[]", "at least one value"));
                    }
                    v.clone()
                }
                (None, Some([a, b, n])) => {
                    if !(a.is_finite() && b.is_finite()) {
                        return Err(perr(
                            format!("{field}.range"),
                            format!("[{a}, {b}, {n}]"),
                            "finite start and stop",
                        ));
                    }
                    if !(n.fract() == 0.0 && *n >= 1.0 && *n <= 1e6) {
                        return Err(perr(format!("{field}.range[2]"), n, "a whole count in [1, 1e6]"));
                    }
                    let n = *n as usize;
                    let like = path.get(&base);
                    (0..n)
                        .map(|i| {
                            let x = if n == 1 { *a } else { a + (b - a) * i as f64 / (n - 1) as f64 };
                            path::number_like(like, x)
                        })
                        .collect()
                }
                _ => {
                    return Err(perr(field, "values and range", "exactly one of `values` and `range`"));
                }
            };
            sweeps.push((path, values));
        }
        let mut perturbs = Vec::new();
        for (k, p) in file.perturb.iter().enumerate() {
            let field = format!("perturb[{k}]");
            let path = parse_path(&format!("{field}.path"), &p.path)?;
            let given =
                [p.uniform.is_some(), p.normal.is_some(), p.relative.is_some(), p.relative_normal.is_some()];
            if given.iter().filter(|g| **g).count() != 1 {
                return Err(perr(
                    field,
                    format!("{} distributions", given.iter().filter(|g| **g).count()),
                    "exactly one of `uniform`, `normal`, `relative`, `relative_normal`",
                ));
            }
            let d = if let Some([lo, hi]) = p.uniform {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(perr(
                        format!("{field}.uniform"),
                        format!("[{lo}, {hi}]"),
                        "finite bounds with lo <= hi",
                    ));
                }
                Distribution::Uniform(lo, hi)
            } else if let Some([m, s]) = p.normal {
                if !m.is_finite() {
                    return Err(perr(format!("{field}.normal[0]"), m, "a finite mean"));
                }
                if !(s.is_finite() && s >= 0.0) {
                    return Err(perr(format!("{field}.normal[1]"), s, "a standard deviation >= 0"));
                }
                Distribution::Normal(m, s)
            } else if let Some(f) = p.relative {
                if !(f.is_finite() && f >= 0.0) {
                    return Err(perr(format!("{field}.relative"), f, "a fraction >= 0 (0.1 is ±10 %)"));
                }
                Distribution::Relative(f)
            } else {
                let f = p.relative_normal.expect("one given");
                if !(f.is_finite() && f >= 0.0) {
                    return Err(perr(
                        format!("{field}.relative_normal"),
                        f,
                        "a standard deviation >= 0, as a fraction",
                    ));
                }
                Distribution::RelativeNormal(f)
            };
            perturbs.push((path, d));
        }
        let mut inputs: Vec<FieldPath> = Vec::new();
        for p in sweeps.iter().map(|(p, _)| p).chain(perturbs.iter().map(|(p, _)| p)) {
            if !inputs.contains(p) {
                inputs.push(p.clone());
            }
        }
        let total = sweeps.iter().try_fold(file.runs, |acc, (_, v)| acc.checked_mul(v.len() as u64));
        if total.is_none_or(|t| t > MAX_RUNS) {
            return Err(perr("runs", file.runs, format!("at most {MAX_RUNS} runs over the whole grid")));
        }
        // Replicate r flies with the scenario seed `seed + r`, written into its scenario as a
        // TOML integer: the last one must be at most i64::MAX.
        let largest = i64::MAX as u64;
        if file.seed.checked_add(file.runs.saturating_sub(1)).is_none_or(|s| s > largest) {
            return Err(perr(
                "seed",
                file.seed,
                format!(
                    "at most {} (= {largest} - runs + 1: replicate r flies with seed + r, a scenario's seed is at most {largest})",
                    largest - file.runs.saturating_sub(1)
                ),
            ));
        }
        let fingerprint = format!(
            "{:016x}",
            fnv(format!(
                "{}\n{}",
                toml::to_string(&file).unwrap_or_default(),
                toml::to_string(&base).unwrap_or_default()
            )
            .as_bytes())
        );
        let c = Self {
            file,
            scenario_name,
            base,
            sweeps,
            perturbs,
            inputs,
            fingerprint,
            registry: registry.clone(),
        };
        c.check_fields()?;
        Ok(c)
    }

    /// Check every varied field on its own: its path exists in the scenario's schema, its
    /// values have the field's type, and the scenario with the sweep's first value (or the
    /// perturbation's centre) is valid.
    fn check_fields(&self) -> Result<(), SimError> {
        for (k, (path, values)) in self.sweeps.iter().enumerate() {
            let like = path.get(&self.base);
            for (j, v) in values.iter().enumerate() {
                let ok = match (like, v) {
                    (Some(Value::String(_)), Value::String(_)) => true,
                    (Some(Value::Boolean(_)), Value::Boolean(_)) => true,
                    (Some(Value::String(_) | Value::Boolean(_)), _) => false,
                    (_, v) => path::as_number(v).is_some(),
                };
                if !ok {
                    return Err(perr(
                        format!("sweep[{k}].values[{j}]"),
                        v,
                        format!(
                            "a value of the type of `{path}` (in the scenario: {})",
                            like.map_or("absent".into(), |l| l.to_string())
                        ),
                    ));
                }
            }
            self.check_one(&format!("sweep[{k}]"), path, values[0].clone())?;
        }
        for (k, (path, d)) in self.perturbs.iter().enumerate() {
            let field = format!("perturb[{k}]");
            let like = self.grid_point_file(0).ok().and_then(|v| path.get(&v).cloned());
            let base = like.as_ref().and_then(path::as_number);
            if let (Some(l), None) = (&like, base) {
                return Err(perr(
                    format!("{field}.path"),
                    path,
                    format!("a numeric field (in the scenario: {l})"),
                ));
            }
            if d.relative() && base.is_none() {
                return Err(perr(
                    format!("{field}.path"),
                    path,
                    "a field set in the scenario (a relative perturbation needs its value; set it in the scenario file)",
                ));
            }
            let centre = d.value(base.unwrap_or(0.0), 0.5, 0.0);
            self.check_one(&field, path, path::number_like(like.as_ref(), centre))?;
        }
        Ok(())
    }

    fn check_one(&self, field: &str, path: &FieldPath, v: Value) -> Result<(), SimError> {
        let mut f = self.base.clone();
        path.set(&mut f, v).map_err(|e| perr(format!("{field}.path"), path, e.0))?;
        self.registry.load_value(f).map_err(|e| match e {
            SimError::Scenario(m) => {
                perr(format!("{field}.path"), path, format!("a field of the scenario ({m})"))
            }
            e => SimError::Scenario(format!("{field} (`{path}`): {e}")),
        })?;
        Ok(())
    }

    /// Runs in the whole campaign: runs per grid point × grid points.
    pub fn len(&self) -> u64 {
        self.file.runs * self.grid_points()
    }

    /// Never: a campaign has at least one run.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Grid points (1 without sweeps).
    pub fn grid_points(&self) -> u64 {
        self.sweeps.iter().map(|(_, v)| v.len() as u64).product()
    }

    /// The input columns' names (field paths), sweeps first.
    pub fn input_names(&self) -> Vec<String> {
        self.inputs.iter().map(|p| p.to_string()).collect()
    }

    /// The swept fields' names.
    pub fn swept_names(&self) -> Vec<String> {
        self.sweeps.iter().map(|(p, _)| p.to_string()).collect()
    }

    /// A fingerprint of the campaign and its scenario: shards of different campaigns do not merge.
    pub fn fingerprint(&self) -> &str {
        &self.fingerprint
    }

    /// The runs of shard `i` of `n`: `i, i + n, i + 2n, …` (interleaved, so every shard gets
    /// its share of each grid point and of slow and fast runs).
    pub fn shard(&self, i: u64, n: u64) -> Result<Runs, SimError> {
        if n == 0 || i >= n {
            return Err(perr("--shard", format!("{i}/{n}"), "i/N with N >= 1 and 0 <= i < N"));
        }
        Ok(Runs::progression(i, n, self.len().saturating_sub(i).div_ceil(n)))
    }

    /// The scenario table of grid point `g` (sweeps applied).
    fn grid_point_file(&self, g: u64) -> Result<Value, SimError> {
        let mut f = self.base.clone();
        let mut rest = g;
        let mut picks = vec![0usize; self.sweeps.len()];
        for (k, (_, v)) in self.sweeps.iter().enumerate().rev() {
            picks[k] = (rest % v.len() as u64) as usize;
            rest /= v.len() as u64;
        }
        for ((path, v), j) in self.sweeps.iter().zip(picks) {
            path.set(&mut f, v[j].clone()).map_err(|e| SimError::Scenario(e.0))?;
        }
        Ok(f)
    }

    /// Run `index`'s spec and scenario table (inputs and seed applied).
    fn build(&self, index: u64) -> Result<(RunSpec, Value), SimError> {
        if index >= self.len() {
            return Err(perr("run", index, format!("< {} (the campaign's runs)", self.len())));
        }
        let (grid, replicate) = (index / self.file.runs, index % self.file.runs);
        let seed = self.file.seed.wrapping_add(replicate);
        let mut f = self.grid_point_file(grid)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(CAMPAIGN_STREAM);
        for (path, d) in &self.perturbs {
            // Both variates are drawn for every field, so a field's draw does not depend on
            // the other fields' distributions.
            let u: f64 = rand::RngExt::random(&mut rng);
            let z: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut rng);
            let like = path.get(&f).cloned();
            let base = like.as_ref().and_then(path::as_number).unwrap_or(0.0);
            let x = d.value(base, u, z);
            path.set(&mut f, path::number_like(like.as_ref(), x)).map_err(|e| SimError::Scenario(e.0))?;
        }
        if let Value::Table(t) = &mut f {
            t.insert("seed".into(), Value::Integer(seed as i64));
        }
        let inputs =
            self.inputs.iter().map(|p| p.get(&f).cloned().unwrap_or(Value::Float(f64::NAN))).collect();
        Ok((RunSpec { index, grid, replicate, seed, inputs }, f))
    }

    /// Run `index`'s place, seed and inputs.
    pub fn spec(&self, index: u64) -> Result<RunSpec, SimError> {
        self.build(index).map(|(s, _)| s)
    }

    /// Run `index`'s spec and scenario; the scenario is an error ([`RunError::Invalid`]) when
    /// the drawn inputs make it invalid.
    pub fn scenario(&self, index: u64) -> Result<(RunSpec, Result<Scenario, SimError>), SimError> {
        let (spec, f) = self.build(index)?;
        Ok((spec, self.registry.load_value(f)))
    }

    /// Fly the runs `runs` on `runner`, each with the options `opts` gives it (the runner's
    /// interrupt flag is added), and hand `extract`'s value of each to `sink` in index order.
    pub fn each<T, E>(
        &self,
        runner: &mut Runner,
        runs: &Runs,
        opts: impl Fn(&RunSpec) -> RunOptions + Sync,
        extract: impl Fn(&RunSpec, Result<RunResult, RunError>) -> T + Sync,
        sink: impl FnMut(u64, T) -> Result<(), E>,
    ) -> Result<Completion, E>
    where
        T: Send,
    {
        let flag = runner.interrupt_flag();
        let outcome = |spec: &RunSpec, r: Result<RunResult, RunError>| {
            if let Ok(run) = &r
                && matches!(run.termination, Termination::Interrupted { .. })
            {
                return Outcome::Interrupted;
            }
            Outcome::Done(extract(spec, r))
        };
        // Runs `ix`, each built (`prepare`) then flown: side by side when all of them are of one
        // kind ([`hitch_scenario::PreparedRun`]), one by one otherwise. Lane-exact, so the rows
        // do not depend on how the runs are grouped.
        // Plants without a batched vector field fly one by one: no groups (which would only
        // hold runs back from idle workers).
        let batches = matches!(runs.first().map(|i| self.scenario(i)), Some(Ok((_, Ok(sc)))) if sc.batches());
        runner.run_grouped(
            runs,
            if batches { LANES } else { 1 },
            |ix| {
                let built: Vec<(RunSpec, Result<Prepared, RunError>)> =
                    ix.iter().map(|&i| self.prepared(i, &opts, &flag)).collect();
                if built.len() == LANES && built.iter().all(|(_, p)| p.is_ok()) {
                    let (specs, mut runs): (Vec<RunSpec>, Vec<Prepared>) =
                        built.into_iter().map(|(s, p)| (s, p.expect("checked"))).unzip();
                    let first = runs.remove(0);
                    let together =
                        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| first.run_beside(runs)));
                    match together {
                        Ok(results) => {
                            return specs
                                .iter()
                                .zip(results)
                                .map(|(spec, r)| outcome(spec, r.map_err(RunError::Failed)))
                                .collect();
                        }
                        // One of them panicked: fly each again alone, so the panic is that run's
                        // and the others give their rows.
                        Err(_) => {
                            return ix
                                .iter()
                                .map(|&i| {
                                    let (spec, p) = self.prepared(i, &opts, &flag);
                                    let r = p.and_then(fly);
                                    outcome(&spec, r)
                                })
                                .collect();
                        }
                    }
                }
                built.into_iter().map(|(spec, p)| outcome(&spec, p.and_then(fly))).collect()
            },
            sink,
        )
    }

    /// Run `index` built and ready to fly with the options `opts` gives it (and the runner's
    /// interrupt flag), or why it cannot fly.
    fn prepared(
        &self,
        index: u64,
        opts: &(impl Fn(&RunSpec) -> RunOptions + Sync),
        flag: &Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    ) -> (RunSpec, Result<Prepared, RunError>) {
        let (spec, sc) = match self.scenario(index) {
            Ok(x) => x,
            Err(e) => {
                let spec = RunSpec { index, grid: 0, replicate: 0, seed: 0, inputs: vec![] };
                return (spec, Err(RunError::Invalid(e)));
            }
        };
        let p = match sc {
            Err(e) => Err(RunError::Invalid(e)),
            Ok(sc) => {
                let mut o = opts(&spec);
                if o.interrupt.is_none() {
                    o.interrupt = flag.clone();
                }
                match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| sc.prepare(o))) {
                    Ok(p) => p.map_err(RunError::Failed),
                    Err(p) => Err(RunError::Panicked(panic_message(p.as_ref()))),
                }
            }
        };
        (spec, p)
    }

    /// Fly the runs `runs` and write one row each to `writer`, in index order. With
    /// `logs`, every run writes its MCAP log there as `run-<index>.mcap`.
    pub fn run_rows(
        &self,
        runner: &mut Runner,
        runs: &Runs,
        logs: Option<&Path>,
        writer: &mut RowWriter,
    ) -> Result<Completion, SimError> {
        self.each(
            runner,
            runs,
            |s| RunOptions { out: logs.map(|d| log_path(d, s.index)), ..Default::default() },
            Row::from_run,
            |_, row| writer.write(&row),
        )
    }

    /// The row of one run, flown on this thread (with a log at `out`).
    pub fn replay(&self, index: u64, out: Option<PathBuf>) -> Result<Row, SimError> {
        let (spec, sc) = self.scenario(index)?;
        let r = match sc {
            Err(e) => Err(RunError::Invalid(e)),
            Ok(sc) => sc.run(RunOptions { out, ..Default::default() }).map_err(RunError::Failed),
        };
        Ok(Row::from_run(&spec, r))
    }

    /// The metric columns: the file's `metrics`, or every metric of run 0 (flown here when
    /// the list is empty, in every shard alike, so shards agree on their columns).
    pub fn metric_columns(&self) -> Result<Vec<String>, SimError> {
        self.metric_columns_or_interrupt(None)
    }

    /// [`Campaign::metric_columns`], with run 0 (when flown) stopping at `interrupt`: an
    /// error then, since the columns are not known.
    pub(crate) fn metric_columns_or_interrupt(
        &self,
        interrupt: Option<&std::sync::Arc<std::sync::atomic::AtomicBool>>,
    ) -> Result<Vec<String>, SimError> {
        if !self.file.metrics.is_empty() {
            return Ok(self.file.metrics.clone());
        }
        let (spec, sc) = self.scenario(0)?;
        let r = match sc {
            Err(e) => Err(RunError::Invalid(e)),
            Ok(sc) => {
                let o = RunOptions { interrupt: interrupt.cloned(), ..Default::default() };
                sc.run(o).map_err(RunError::Failed)
            }
        };
        if let Ok(run) = &r
            && matches!(run.termination, Termination::Interrupted { .. })
        {
            return Err(output::interrupted("while flying run 0 for the metric columns"));
        }
        Ok(Row::from_run(&spec, r).metrics.0.keys().cloned().collect())
    }
}

/// The text of a panic's payload.
fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// The log file of run `index` in `dir`.
pub fn log_path(dir: &Path, index: u64) -> PathBuf {
    dir.join(format!("run-{index:06}.mcap"))
}

fn parse_path(field: &str, text: &str) -> Result<FieldPath, SimError> {
    let p = FieldPath::parse(text).map_err(|e| perr(field, format!("{text:?}"), e.0))?;
    if p.as_str() == "seed" || p.as_str() == "name" {
        return Err(perr(
            field,
            format!("{text:?}"),
            "a field other than `seed` (set by the campaign) and `name`",
        ));
    }
    Ok(p)
}
