//! `hitch`: run a scenario, list the plant families, shipped scenarios and validation cases,
//! fly campaigns, run the suite — as a library, so that a user's binary is the whole CLI with
//! their own plant families registered beside hitch's:
//!
//! ```no_run
//! use hitch_scenario::Registry;
//! fn main() -> std::process::ExitCode {
//!     // Registry::standard().with(MyFamily) in a user's crate.
//!     hitch_cli::main_with(Registry::standard())
//! }
//! ```
//!
//! ```text
//! hitch run <scenario.toml | shipped-name> [--out FILE.mcap] [--seed N] [--no-log]
//! hitch list
//! hitch campaign <campaign.toml | shipped-name> [--out DIR] [--threads N] [--shard i/N | --shard slurm] [--logs] [--replay I]
//! hitch campaign merge <DIR> [--out DIR] [--partial]
//! hitch campaign summarize <DIR>
//! hitch validate [--case ID] [--json] [--out DIR] [--baseline FILE [--accept]]
//! ```
//!
//! Exit status (for scripts and batch systems):
//!
//! | status | `hitch run` | `hitch validate` | `hitch campaign` |
//! |---|---|---|---|
//! | 0 | the run completed | every case passes and no metric regressed | every run has its row (whatever its exit) |
//! | 1 | the run diverged | a criterion failed, or a metric worsened against the baseline | merge: runs are missing |
//! | 2 | bad input (the message names the field) or an i/o error | likewise | likewise |
//! | 130 | interrupted (Ctrl-C, or SIGTERM as `scancel` and `kill` send); the log is still complete | — | interrupted; the finished rows are kept |

use clap::{Parser, Subcommand};
use hitch_scenario::{Registry, RunOptions};
use hitch_validation::scenarios::{SHIPPED, shipped};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(name = "hitch", version, about = "Simulate, control and validate multirotors attached to things")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one scenario: a TOML file, or the name of a shipped scenario. Exit status 0 when
    /// the run completed, 1 when it diverged, 2 on bad input, 130 when interrupted.
    Run {
        /// Scenario file or shipped name (see `hitch list`).
        scenario: String,
        /// Write the MCAP log here (default: `<name>.mcap` in the current folder).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Do not write a log.
        #[arg(long)]
        no_log: bool,
        /// Print the result as JSON (termination, metrics, loop wall time, steps).
        #[arg(long)]
        json: bool,
        /// Override the physics step `rates.physics_dt` (s), e.g. for a fine reference run.
        #[arg(long)]
        dt: Option<f64>,
        /// Write the true state at every control update as CSV (`t,x,y,z,vx,vy,vz,qx,qy,qz,qw`).
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Serve the run live to Foxglove or Lichtblick (Foxglove WebSocket) at ADDR:PORT,
        /// paced to the wall clock; default 127.0.0.1:8765 (loopback only); port 0: any free
        /// port (printed). The log is written as without it.
        #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:8765", value_name = "ADDR:PORT")]
        live: Option<String>,
        /// A live run's pace: a factor of real time (0.5: half speed) or `max`.
        #[arg(long, default_value = "1", requires = "live")]
        speed: String,
        /// Hold a live run at its start until a viewer subscribes.
        #[arg(long, requires = "live")]
        live_wait: bool,
        /// Fly again the operator's commands of an earlier run's log (its `operator_input`
        /// events): a live session replayed writes the same log.
        #[arg(long, value_name = "LOG.mcap", conflicts_with = "live")]
        replay: Option<PathBuf>,
    },
    /// List shipped scenarios, campaigns and validation cases.
    List,
    /// Fly a campaign: a scenario many times (seeds, perturbations, sweeps) on all cores, one
    /// CSV row per run, statistics and plots. `hitch campaign merge DIR` joins shards.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Campaign {
        #[command(subcommand)]
        action: Option<CampaignCmd>,
        /// Campaign file or shipped campaign name (see `hitch list`).
        #[arg(required = true)]
        campaign: Option<String>,
        /// Output folder (default: the campaign's name, in the current folder).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Run only shard i of N (`--shard 3/16`; runs i, i+N, i+2N, …); join with `merge`.
        /// `--shard slurm`: the shard of this Slurm array task (its SLURM_ARRAY_* variables),
        /// with SLURM_CPUS_PER_TASK threads unless --threads is given; `--shard slurm/N`: the
        /// task's ID of N (re-submitted tasks of an array 0-(N-1)).
        #[arg(long)]
        shard: Option<String>,
        /// Write every run's MCAP log to `<out>/logs/`.
        #[arg(long)]
        logs: bool,
        /// Fly only run I, with a log (`--log`, default `<out>/run-I.mcap`), and print its row.
        #[arg(long)]
        replay: Option<u64>,
        /// The log of `--replay`.
        #[arg(long, requires = "replay")]
        log: Option<PathBuf>,
        /// Start afresh in `--out` even when it holds results (otherwise the same campaign
        /// resumes there, keeping its rows, and another campaign is refused).
        #[arg(long)]
        overwrite: bool,
    },
    /// Run the validation suite. Exit status 0 when every case passes and no metric regressed
    /// against the baseline, 1 otherwise, 2 on an error.
    Validate {
        /// Run only this case, or the cases of this group (`matrix`, `tether`, `matrix.se3`).
        #[arg(long)]
        case: Option<String>,
        /// Print the JSON summary instead of the table.
        #[arg(long)]
        json: bool,
        /// Output folder for summary.json, report.md, figures and logs.
        #[arg(long, default_value = "target/validation")]
        out: PathBuf,
        /// Compare with this baseline file (default: the baseline built into `hitch`).
        #[arg(long)]
        baseline: Option<PathBuf>,
        /// Write this run's metrics into the `--baseline` file as the new baseline (for the
        /// cases run; others are kept).
        #[arg(long, requires = "baseline")]
        accept: bool,
    },
}

#[derive(Subcommand)]
enum CampaignCmd {
    /// Join the shards in DIR (`runs-shard-<i>-of-<n>.csv` and their JSON) into one campaign.
    Merge {
        /// The folder the shards wrote to.
        dir: PathBuf,
        /// Output folder (default: DIR).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Merge shards that did not finish too (the result is marked incomplete and lists the
        /// missing runs; exit 1); otherwise they are refused.
        #[arg(long)]
        partial: bool,
    },
    /// The statistics and plots of a campaign in DIR from the rows it holds, flying nothing (a
    /// campaign that was killed; running it again into DIR resumes it instead).
    Summarize {
        /// The campaign's output folder.
        dir: PathBuf,
    },
}

/// A number in at most about 10 characters (`0.014742`, not `0.014742000000000002`).
fn short(v: f64) -> String {
    let s = v.to_string();
    if s.len() <= 10 { s } else { format!("{v:.6}") }
}

/// How a command ended, as an exit status.
enum Outcome {
    Ok,
    Failed,
    Interrupted,
}

fn progress_bar(len: u64, msg: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if std::io::stderr().is_terminal() {
        pb.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({elapsed})").expect("valid template"),
        );
        pb.set_message(msg.to_string());
    } else {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb
}

/// The options of `hitch run` besides the scenario.
struct RunArgs {
    out: Option<PathBuf>,
    seed: Option<u64>,
    no_log: bool,
    json: bool,
    dt: Option<f64>,
    trace: Option<PathBuf>,
    live: Option<LiveArgs>,
    replay: Option<PathBuf>,
}

/// `--live`, `--speed`, `--live-wait`.
struct LiveArgs {
    addr: String,
    speed: String,
    wait: bool,
}

mod live;

fn run(registry: &Registry, scenario: &str, args: RunArgs) -> Result<Outcome, String> {
    let RunArgs { out, seed, no_log, json, dt, trace, live, replay } = args;
    let mut sc = match registry.scenario(scenario).or_else(|| shipped(scenario)) {
        Some(text) if !std::path::Path::new(scenario).exists() => registry.load(text),
        _ => hitch_scenario::Scenario::load_in(registry, std::path::Path::new(scenario)),
    }
    .map_err(|e| e.to_string())?;
    if let Some(dt) = dt {
        let mut file = sc.file.clone();
        file.rates.physics_dt = dt;
        sc = sc.with_file(file).map_err(|e| format!("--dt: {e}"))?;
    }
    let out = if no_log {
        None
    } else {
        Some(out.unwrap_or_else(|| PathBuf::from(format!("{}.mcap", sc.file.name))))
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let s = stop.clone();
        // A second Ctrl-C while stopping is ignored; the loop stops at the next step.
        let _ = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed));
    }
    // The live server lives until the run has ended (its sink is in the run's log).
    let server = match &live {
        Some(_) if out.is_none() => {
            return Err("--live serves the run's log as it is written: drop --no-log".into());
        }
        Some(l) => Some(live::start(l, &sc, &stop)?),
        None => None,
    };
    let pb = progress_bar(100, &format!("{} (%)", sc.file.name));
    let pb2 = pb.clone();
    let res = sc
        .run(RunOptions {
            out: out.clone(),
            seed,
            interrupt: Some(stop),
            progress: Some(Box::new(move |f| pb2.set_position((f * 100.0) as u64))),
            trace_period: trace.as_ref().map(|_| sc.config.control_period),
            live: server.as_ref().map(live::sink),
            operator: match (&server, &replay) {
                (Some(s), _) => Some(live::operator(s)),
                (None, Some(p)) => {
                    let inputs = hitch_sim::operator::read_inputs(p).map_err(|e| format!("--replay: {e}"))?;
                    Some(Box::new(hitch_sim::operator::Replay::new(inputs)))
                }
                (None, None) => None,
            },
            parameters: match (&server, &replay) {
                (Some(s), _) => Some(live::parameters(s)),
                (None, Some(p)) => {
                    let sets =
                        hitch_sim::operator::read_parameter_sets(p).map_err(|e| format!("--replay: {e}"))?;
                    Some(Box::new(hitch_sim::operator::ReplayParameters::new(sets)))
                }
                (None, None) => None,
            },
        })
        .map_err(|e| e.to_string())?;
    if let Some(p) = &trace {
        let mut csv = String::from("t,x,y,z,vx,vy,vz,qx,qy,qz,qw\n");
        for r in &res.trace {
            let (b, q) = (&r.x, r.x.q_wb);
            csv.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{}\n",
                r.t, b.p_w.x, b.p_w.y, b.p_w.z, b.v_w.x, b.v_w.y, b.v_w.z, q.i, q.j, q.k, q.w
            ));
        }
        std::fs::write(p, csv).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    pb.finish_and_clear();
    if json {
        let metrics: serde_json::Map<String, serde_json::Value> = res
            .metrics
            .0
            .iter()
            .map(|(k, v)| (k.clone(), if v.is_finite() { (*v).into() } else { serde_json::Value::Null }))
            .collect();
        let v = serde_json::json!({
            "scenario": sc.file.name, "termination": res.termination.kind(), "metrics": metrics,
            "wall_time_s": res.wall_time.as_secs_f64(), "steps": res.steps, "log": out,
        });
        println!("{v}");
    } else {
        println!("scenario {} — {}", sc.file.name, res.termination.kind());
        if let hitch_sim::Termination::Diverged { t, reason } = &res.termination {
            println!("  diverged at t = {t:.3} s: {reason}");
        }
        for (k, v) in &res.metrics.0 {
            println!("  {k:<28} {v:.6}");
        }
        println!(
            "  simulation loop wall time     {:.3} ms ({} steps)",
            res.wall_time.as_secs_f64() * 1e3,
            res.steps
        );
        if let Some(o) = &out {
            println!("  log: {}", o.display());
        }
    }
    Ok(match res.termination {
        hitch_sim::Termination::Completed => Outcome::Ok,
        hitch_sim::Termination::Diverged { .. } => Outcome::Failed,
        hitch_sim::Termination::Interrupted { .. } => Outcome::Interrupted,
    })
}

fn list(registry: &Registry) {
    println!("plant families ([plant] kind = <kind>) and the controllers that fit each:");
    for f in registry.families() {
        println!("  {:<18} {}", f.kind(), f.summary());
        let section = f.section().map(|s| format!("[{s}]")).unwrap_or_else(|| "none".into());
        println!("  {:<18}   section: {section}; signals: {:?}", "", f.signals());
        for c in registry.fitting(f.kind()).unwrap_or_default() {
            let own = if f.controllers().iter().any(|o| o.name == c.name) { "own" } else { "generic" };
            let default = if c.name == f.default_controller() { ", default" } else { "" };
            println!("  {:<18}   - {:<20} ({own}{default}) {}", "", c.name, c.summary);
        }
    }
    println!("\nshipped scenarios (hitch run <name>):");
    let families = registry.families().flat_map(|f| f.scenarios());
    for (name, text) in families.chain(SHIPPED.iter().copied()) {
        // Only those this registry's families fly.
        if let Ok(s) = registry.load(text) {
            println!("  {name:<18} {}", s.file.description);
        }
    }
    println!("\nshipped campaigns (hitch campaign <name>):");
    let families = registry.families().flat_map(|f| f.campaigns());
    for (name, text) in families.chain(hitch_validation::scenarios::CAMPAIGNS.iter().copied()) {
        let desc =
            toml::from_str::<hitch_campaign::CampaignFile>(text).map(|c| c.description).unwrap_or_default();
        println!("  {name:<18} {desc}");
    }
    println!("\nvalidation cases (hitch validate --case <id>):");
    for c in suite(registry) {
        println!("  {:<36} {}", c.id, c.title);
    }
}

/// hitch's validation suite and the cases the registry's families declare.
fn suite(registry: &Registry) -> Vec<hitch_validation::Case> {
    let mut all = hitch_validation::cases();
    let own: Vec<String> = all.iter().map(|c| c.id.clone()).collect();
    all.extend(hitch_validation::family_cases(registry).into_iter().filter(|c| !own.contains(&c.id)));
    all
}

fn validate(
    registry: &Registry,
    case: Option<String>,
    json: bool,
    out: PathBuf,
    baseline_path: Option<PathBuf>,
    accept: bool,
) -> Result<Outcome, String> {
    let baseline = match &baseline_path {
        Some(p) if p.exists() => hitch_validation::baseline::Baseline::load(p),
        Some(_) if accept => Ok(Default::default()),
        Some(p) => {
            Err(hitch_validation::ValidationError::Io(format!("baseline {}: no such file", p.display())))
        }
        None => hitch_validation::baseline::Baseline::embedded(),
    }
    .map_err(|e| e.to_string())?;
    let all = suite(registry);
    let n = hitch_validation::select(&all, case.as_deref()).map_err(|e| e.to_string())?.len() as u64;
    let pb = progress_bar(n, "validate");
    let run = hitch_validation::run_cases(&all, &out, case.as_deref(), &baseline, |_| pb.inc(1))
        .map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&hitch_validation::report::summary_json(&run))
                .map_err(|e| e.to_string())?
        );
    } else {
        println!(
            "{:<36} {:<28} {:>10} {:>4} {:>10}  {:<5} source",
            "case", "metric", "ours", "op", "criterion", "pass"
        );
        for r in &run.results {
            for c in &r.criteria {
                let v = r.metrics.get(&c.metric).unwrap_or(f64::NAN);
                println!(
                    "{:<36} {:<28} {:>10.5} {:>4} {:>10}  {:<5} {}",
                    r.id,
                    c.metric,
                    v,
                    c.op.symbol(),
                    short(c.value),
                    c.verdict(v, r.termination == "completed"),
                    c.source
                );
            }
        }
        if let Some(t) = hitch_validation::matrix::table(&run.results) {
            println!("\nthe controller × plant matrix:\n\n{t}");
        }
        let moved = hitch_validation::report::baseline_lines(&run.comparisons);
        let total = run.comparisons.len();
        println!(
            "
against the baseline: {} of {total} metrics within tolerance",
            total - moved.len()
        );
        for l in &moved {
            println!("  {l}");
        }
        println!("\nwrote {}/summary.json, report.md, <case>.svg and <case>.mcap", out.display());
    }
    if accept && let Some(p) = &baseline_path {
        let mut b = baseline;
        b.accept(&run.results);
        b.write(p).map_err(|e| e.to_string())?;
        println!("accepted this run's metrics as the baseline in {}", p.display());
        return Ok(if run.results.iter().all(|r| r.pass) { Outcome::Ok } else { Outcome::Failed });
    }
    if run.regressed() {
        eprintln!(
            "some metrics moved beyond their tolerance against the baseline; if the change is intended, \
             accept it with `cargo xtask validate --accept`"
        );
    } else if run.comparisons.iter().any(|c| c.status == hitch_validation::baseline::Status::Improved) {
        eprintln!(
            "some metrics improved beyond their tolerance: accept them with `cargo xtask validate --accept`"
        );
    }
    Ok(if run.pass() { Outcome::Ok } else { Outcome::Failed })
}

/// The options of `hitch campaign` besides the file.
struct CampaignArgs {
    out: Option<PathBuf>,
    threads: usize,
    shard: Option<String>,
    logs: bool,
    replay: Option<u64>,
    log: Option<PathBuf>,
    overwrite: bool,
}

fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let bad = || format!("--shard {s:?}: expected i/N with 0 <= i < N, e.g. 0/4");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (u64, u64) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

fn load_campaign(registry: &Registry, name: &str) -> Result<hitch_campaign::Campaign, String> {
    use hitch_campaign::Campaign;
    let path = std::path::Path::new(name);
    let scenarios = |n: &str| registry.scenario(n).or_else(|| shipped(n));
    match registry.campaign(name).or_else(|| hitch_validation::scenarios::campaign(name)) {
        Some(text) if !path.exists() => {
            Campaign::from_toml_in(registry, text, std::path::Path::new("."), scenarios)
        }
        _ => Campaign::load_in(registry, path, scenarios),
    }
    .map_err(|e| e.to_string())
}

fn campaign(registry: &Registry, name: &str, args: CampaignArgs) -> Result<Outcome, String> {
    use hitch_campaign::{CampaignOptions, execute};
    let c = load_campaign(registry, name)?;
    let out = args.out.unwrap_or_else(|| PathBuf::from(&c.file.name));
    if let Some(i) = args.replay {
        let log = args.log.unwrap_or_else(|| out.join(format!("run-{i}.mcap")));
        if let Some(d) = log.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
        }
        let row = c.replay(i, Some(log.clone())).map_err(|e| e.to_string())?;
        let s = &row.spec;
        println!(
            "campaign {} run {i}: grid point {}, replicate {}, seed {}",
            c.file.name, s.grid, s.replicate, s.seed
        );
        for (k, v) in c.input_names().iter().zip(&s.inputs) {
            println!("  {k:<28} {v}");
        }
        println!(
            "  exit                         {}{}",
            row.exit.as_str(),
            if row.reason.is_empty() { String::new() } else { format!(": {}", row.reason) }
        );
        for (k, v) in &row.metrics.0 {
            println!("  {k:<28} {v:.6}");
        }
        println!("  log: {}", log.display());
        return Ok(Outcome::Ok);
    }
    let mut threads = args.threads;
    let shard = match args.shard.as_deref() {
        Some(a) if a == "slurm" || a.starts_with("slurm/") => {
            let shards = match a.strip_prefix("slurm/") {
                None => None,
                Some(n) => Some(n.trim().parse::<u64>().ok().filter(|n| *n > 0).ok_or_else(|| {
                    format!("--shard {a:?}: expected slurm/N with N >= 1, the array's tasks")
                })?),
            };
            let s = hitch_campaign::slurm::slurm_shard_of(|k| std::env::var(k).ok(), shards)?;
            if threads == 0 {
                threads = s.cpus.unwrap_or(0);
            }
            let on =
                if threads == 0 { "one thread per core".to_string() } else { format!("{threads} threads") };
            eprintln!("Slurm array task: shard {}/{} on {on}", s.shard, s.of);
            Some((s.shard, s.of))
        }
        other => other.map(parse_shard).transpose()?,
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let s = stop.clone();
        let _ = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed));
    }
    let planned = match shard {
        Some((i, n)) => c.shard(i, n).map_err(|e| e.to_string())?.len(),
        None => c.len(),
    };
    let pb = ProgressBar::new(planned);
    if std::io::stderr().is_terminal() {
        pb.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs ({elapsed}, ETA {eta})")
                .expect("valid template"),
        );
        pb.set_message(c.file.name.clone());
    } else {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    let pb2 = pb.clone();
    let report = execute(
        &c,
        CampaignOptions {
            out: out.clone(),
            threads,
            shard,
            logs: args.logs,
            interrupt: Some(stop.clone()),
            // The runs still to fly (all of them, unless resuming).
            progress: Some(Box::new(move |p| {
                pb2.set_length(p.total);
                pb2.set_position(p.done);
            })),
            overwrite: args.overwrite,
        },
    );
    pb.finish_and_clear();
    let report = match report {
        Ok(r) => r,
        // Ctrl-C before the first run (while reading kept rows, or flying run 0 for the
        // columns): nothing was changed.
        Err(e) if stop.load(Ordering::Relaxed) => {
            eprintln!("{e}");
            return Ok(Outcome::Interrupted);
        }
        Err(e) => return Err(e.to_string()),
    };
    print_report(&report);
    Ok(if stop.load(Ordering::Relaxed) && !report.missing.is_empty() {
        Outcome::Interrupted
    } else {
        Outcome::Ok
    })
}

fn print_report(r: &hitch_campaign::Report) {
    let m = &r.meta;
    if r.resumed > 0 {
        eprintln!(
            "resumed: {} rows kept from before, {} flown now (--overwrite starts afresh)",
            r.resumed,
            m.runs_finished - r.resumed
        );
    }
    if let Some(st) = &r.stats {
        print!("{}", hitch_campaign::output::markdown(m, st, &r.missing));
    } else {
        println!(
            "campaign {} shard {:?}: {} of {} runs",
            m.name,
            m.shard.unwrap_or_default(),
            m.runs_finished,
            m.runs_planned
        );
        if !r.missing.is_empty() {
            println!("missing {} runs: {}", r.missing.len(), r.missing);
        }
    }
    let wall = m.wall_time_s.max(1e-9);
    println!(
        "\n{} runs, {} physics steps in {:.3} s on {} threads: {:.3} M steps/s ({:.3} M per thread)",
        m.runs_finished,
        m.steps,
        m.wall_time_s,
        m.threads,
        m.steps as f64 / wall / 1e6,
        m.steps as f64 / wall / 1e6 / m.threads.max(1) as f64
    );
    if m.loop_time_s > 0.0 {
        let spent = m.wall_time_s * m.threads as f64;
        println!(
            "the runs' simulation loops took {:.3} s of the {:.3} s the threads had: campaign overhead (drawing, building, rows, idle workers) {:.1} %",
            m.loop_time_s,
            spent,
            100.0 * (spent - m.loop_time_s) / m.loop_time_s
        );
    }
    println!("rows: {}", r.rows.display());
    if r.stats.is_some() {
        let dir = r.rows.parent().unwrap_or(std::path::Path::new("."));
        println!(
            "statistics: {}/summary.md, summary.json; {} figures in {}/plots",
            dir.display(),
            r.plots.len(),
            dir.display()
        );
    }
}

fn campaign_merge(dir: &std::path::Path, out: Option<PathBuf>, partial: bool) -> Result<Outcome, String> {
    let out = out.unwrap_or_else(|| dir.to_path_buf());
    let merge = if partial { hitch_campaign::merge_partial } else { hitch_campaign::merge };
    let r = merge(dir, &out).map_err(|e| e.to_string())?;
    print_report(&r);
    if !r.missing.is_empty() {
        eprintln!("{} runs are missing from the shards (interrupted?): rerun their shards", r.missing.len());
        return Ok(Outcome::Failed);
    }
    Ok(Outcome::Ok)
}

/// The `hitch` command with the families of `registry`: parse the arguments, run the command,
/// and return its exit status (see the table above).
pub fn main_with(registry: Registry) -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Run { scenario, out, seed, no_log, json, dt, trace, live, speed, live_wait, replay } => {
            let live = live.map(|addr| LiveArgs { addr, speed, wait: live_wait });
            run(&registry, &scenario, RunArgs { out, seed, no_log, json, dt, trace, live, replay })
        }
        Cmd::List => {
            list(&registry);
            Ok(Outcome::Ok)
        }
        Cmd::Validate { case, json, out, baseline, accept } => {
            validate(&registry, case, json, out, baseline, accept)
        }
        Cmd::Campaign { action: Some(CampaignCmd::Merge { dir, out, partial }), .. } => {
            campaign_merge(&dir, out, partial)
        }
        Cmd::Campaign { action: Some(CampaignCmd::Summarize { dir }), .. } => {
            hitch_campaign::summarize(&dir).map_err(|e| e.to_string()).map(|r| {
                print_report(&r);
                if r.missing.is_empty() { Outcome::Ok } else { Outcome::Failed }
            })
        }
        Cmd::Campaign { action: None, campaign: name, out, threads, shard, logs, replay, log, overwrite } => {
            campaign(
                &registry,
                name.as_deref().unwrap_or_default(),
                CampaignArgs { out, threads, shard, logs, replay, log, overwrite },
            )
        }
    };
    match r {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::Failed) => ExitCode::from(1),
        Ok(Outcome::Interrupted) => ExitCode::from(130),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
