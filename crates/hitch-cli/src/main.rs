//! `hitch`: run a scenario, list the shipped scenarios and validation cases, run the suite.
//!
//! ```text
//! hitch run <scenario.toml | shipped-name> [--out FILE.mcap] [--seed N]
//! hitch list
//! hitch validate [--case ID] [--json] [--out DIR]
//! ```

use clap::{Parser, Subcommand};
use hitch_sim::scenario::{RunOptions, Scenario};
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
    /// Run one scenario: a TOML file, or the name of a shipped scenario.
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
    },
    /// List shipped scenarios and validation cases.
    List,
    /// Run the validation suite.
    Validate {
        /// Run only this case.
        #[arg(long)]
        case: Option<String>,
        /// Print the JSON summary instead of the table.
        #[arg(long)]
        json: bool,
        /// Output folder for summary.json, report.md, figures and logs.
        #[arg(long, default_value = "target/validation")]
        out: PathBuf,
    },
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

fn run(scenario: &str, out: Option<PathBuf>, seed: Option<u64>, no_log: bool) -> Result<(), String> {
    let sc = match shipped(scenario) {
        Some(text) if !std::path::Path::new(scenario).exists() => Scenario::from_toml(text),
        _ => Scenario::load(std::path::Path::new(scenario)),
    }
    .map_err(|e| e.to_string())?;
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
    let pb = progress_bar(100, &format!("{} (%)", sc.file.name));
    let pb2 = pb.clone();
    let res = sc
        .run(RunOptions {
            out: out.clone(),
            seed,
            interrupt: Some(stop),
            progress: Some(Box::new(move |f| pb2.set_position((f * 100.0) as u64))),
            ..Default::default()
        })
        .map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    println!("scenario {} — {}", sc.file.name, res.termination.kind());
    if let hitch_sim::Termination::Diverged { t, reason } = res.termination {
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
    if let Some(o) = out {
        println!("  log: {}", o.display());
    }
    Ok(())
}

fn list() {
    println!("shipped scenarios (hitch run <name>):");
    for (name, text) in SHIPPED {
        let desc = Scenario::from_toml(text).map(|s| s.file.description).unwrap_or_default();
        println!("  {name:<18} {desc}");
    }
    println!("\nvalidation cases (hitch validate --case <id>):");
    for c in hitch_validation::CASES {
        println!("  {:<30} {}", c.id, c.title);
    }
}

fn validate(case: Option<String>, json: bool, out: PathBuf) -> Result<bool, String> {
    let n = case.as_ref().map(|_| 1).unwrap_or(hitch_validation::CASES.len()) as u64;
    let pb = progress_bar(n, "validate");
    let results =
        hitch_validation::run_all_with(&out, case.as_deref(), |_| pb.inc(1)).map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&hitch_validation::report::summary_json(&results))
                .map_err(|e| e.to_string())?
        );
    } else {
        println!(
            "{:<30} {:<28} {:>10} {:>4} {:>10}  {:<5} source",
            "case", "metric", "ours", "op", "criterion", "pass"
        );
        for r in &results {
            for c in &r.criteria {
                let v = r.metrics.get(c.metric).unwrap_or(f64::NAN);
                println!(
                    "{:<30} {:<28} {:>10.5} {:>4} {:>10}  {:<5} {}",
                    r.id,
                    c.metric,
                    v,
                    c.op.symbol(),
                    c.value,
                    if c.holds(v) && r.termination == "completed" { "yes" } else { "NO" },
                    c.source
                );
            }
        }
        println!("\nwrote {}/summary.json, report.md, <case>.svg and <case>.mcap", out.display());
    }
    Ok(results.iter().all(|r| r.pass))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Run { scenario, out, seed, no_log } => run(&scenario, out, seed, no_log).map(|_| true),
        Cmd::List => {
            list();
            Ok(true)
        }
        Cmd::Validate { case, json, out } => validate(case, json, out),
    };
    match r {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("validation failed");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
