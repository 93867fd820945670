//! `cargo xtask validate [--quick] [--case ID] [--json] [--accept]` and `cargo xtask bench`.
//!
//! Thin on purpose: it only orchestrates `cargo`. `validate` builds and runs `hitch validate`
//! (release, or the dev profile with `--quick`), which writes `target/validation/` and compares
//! every metric with `crates/hitch-validation/baseline.json`; `--accept` makes this run's metrics
//! the new baseline. `bench` runs
//! the criterion benchmarks of `hitch-tests` and prints one table from criterion's estimates.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask sits in the workspace").to_path_buf()
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root());
    c
}

fn validate(args: &[String]) -> Result<bool, String> {
    let quick = args.iter().any(|a| a == "--quick");
    let mut c = cargo();
    c.args(["run", "--quiet", "-p", "hitch-cli", "--bin", "hitch"]);
    if !quick {
        c.arg("--release");
    }
    c.args(["--", "validate", "--out"]).arg(root().join("target/validation"));
    // Compare with the committed baseline file (not the copy built into the binary), so that
    // `--accept` writes where `git diff` shows it.
    c.arg("--baseline").arg(root().join("crates/hitch-validation/baseline.json"));
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--quick" => {}
            "--case" => {
                let id = it.next().ok_or("--case needs an id")?;
                c.args(["--case", id]);
            }
            "--json" => {
                c.arg("--json");
            }
            "--accept" => {
                c.arg("--accept");
            }
            other => return Err(format!("unknown option `{other}` for validate")),
        }
    }
    let st = c.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    Ok(st.success())
}

/// Criterion's point estimate (ns) of a benchmark id like `plant/multirotor_rk4_step`.
fn estimate(id: &str) -> Option<f64> {
    let p = root().join("target/criterion").join(id).join("new/estimates.json");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()?;
    v["median"]["point_estimate"].as_f64()
}

fn fmt_ns(ns: f64) -> String {
    if ns >= 1e6 {
        format!("{:.3} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.2} µs", ns / 1e3)
    } else {
        format!("{ns:.1} ns")
    }
}

fn bench(args: &[String]) -> Result<bool, String> {
    let mut c = cargo();
    c.args(["bench", "-p", "hitch-tests", "--features", "bench", "--bench", "hitch", "--"]);
    // `cargo xtask bench -- plant` and `cargo xtask bench plant` both filter by name.
    c.args(args.iter().skip_while(|a| *a == "--"));
    let st = c.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !st.success() {
        return Ok(false);
    }
    let rows = [
        ("plant/multirotor_derivative", "multirotor derivative (one evaluation)"),
        ("plant/multirotor_rk4_step", "multirotor RK4 step (1 ms)"),
        ("control/se3_update", "SE(3) controller update"),
        ("control/position_pd_update", "position PD update"),
        ("control/acceleration_inversion_update", "acceleration inversion update"),
        ("control/attitude_update", "attitude controller update"),
        ("control/rate_update", "body-rate controller update"),
        ("control/allocation_update", "allocation update"),
        ("trajectory/minsnap_10_waypoints", "minimum snap, 10 waypoints"),
        ("trajectory/minsnap_100_waypoints", "minimum snap, 100 waypoints"),
        ("trajectory/minsnap_1500_waypoints", "minimum snap, 1500 waypoints"),
        ("trajectory/constrained_10_segments", "constrained minimum snap, 10 segments (clarabel)"),
        ("trajectory/flatness_map", "flatness map, one evaluation"),
        ("trajectory/piecewise_eval_100_segments", "piecewise polynomial eval (100 segments)"),
        ("loop/circle_crazyflie_10s_log_off", "circle_crazyflie 10 s loop, log off"),
        ("loop/circle_crazyflie_10s_log_on", "circle_crazyflie 10 s loop, log on"),
    ];
    println!("\n| benchmark | median |\n|---|---|");
    for (id, name) in rows {
        let v = estimate(id).map(fmt_ns).unwrap_or_else(|| "not run".into());
        println!("| {name} | {v} |");
    }
    Ok(true)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let r = match args.first().map(String::as_str) {
        Some("validate") => validate(&args[1..]),
        Some("bench") => bench(&args[1..]),
        _ => Err(
            "usage: cargo xtask validate [--quick] [--case ID] [--json] [--accept] | cargo xtask bench [criterion args]"
                .into(),
        ),
    };
    match r {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::from(2)
        }
    }
}
