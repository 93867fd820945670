//! `cargo xtask validate [--quick] [--case ID] [--json] [--accept]`, `cargo xtask bench` and
//! `cargo xtask compare rotorpy [--repeats N]`, `cargo xtask house`.
//!
//! Thin on purpose: it only orchestrates `cargo`. `validate` builds and runs `hitch validate`
//! (release, or the dev profile with `--quick`), which writes `target/validation/` and compares
//! every metric with `crates/hitch-validation/baseline.json`; `--accept` makes this run's metrics
//! the new baseline. `bench` runs
//! the criterion benchmarks of `hitch-tests` and prints one table from criterion's estimates.
//! `compare rotorpy` runs RotorPy's Crazyflie circle in RotorPy (`xtask/compare_rotorpy.py`,
//! needs Python with `rotorpy`) and in hitch, and prints both side by side. `house` checks the
//! workspace's shape: no crate above a quarter of the lines, no modules importing each other
//! ([`house`]).

mod house;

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
        ("plant/multirotor_rk4_step_4_lanes", "four multirotors' RK4 step in lanes (1 ms)"),
        ("tether/plant_rk4_step", "tethered plant's RK4 step (1 ms, on the patrolling platform)"),
        ("tether/plant_rk4_step_4_lanes", "four tethered plants' RK4 step in lanes (1 ms)"),
        ("control/se3_update", "SE(3) controller update"),
        ("control/position_pd_update", "position PD update"),
        ("control/acceleration_inversion_update", "acceleration inversion update"),
        ("control/attitude_update", "attitude controller update"),
        ("control/rate_update", "body-rate controller update"),
        ("control/allocation_update", "allocation update"),
        ("control/lqr_7_states", "LQR, 7 states / 4 inputs (CARE: sign function + Newton–Kleinman)"),
        ("control/dlqr_7_states", "discrete LQR, 7 states / 4 inputs (DARE: doubling + Newton)"),
        ("trajectory/minsnap_10_waypoints", "minimum snap, 10 waypoints"),
        ("trajectory/minsnap_100_waypoints", "minimum snap, 100 waypoints"),
        ("trajectory/minsnap_1500_waypoints", "minimum snap, 1500 waypoints"),
        ("trajectory/constrained_10_segments", "constrained minimum snap, 10 segments (clarabel)"),
        ("trajectory/flatness_map", "flatness map, one evaluation"),
        ("trajectory/piecewise_eval_100_segments", "piecewise polynomial eval (100 segments)"),
        ("loop/circle_crazyflie_10s_log_off", "circle_crazyflie 10 s loop, log off"),
        ("loop/circle_crazyflie_10s_4_runs_in_lanes", "four circle_crazyflie 10 s loops in lanes, log off"),
        ("loop/circle_crazyflie_10s_log_on", "circle_crazyflie 10 s loop, log on"),
        (
            "cooperative/plant_rk4_step_3_vehicles",
            "cooperative plant's RK4 step (3 vehicles + payload, 1 ms)",
        ),
        ("cooperative/controller_update_pseudo_inverse", "cooperative controller update (RotorTM's split)"),
        ("cooperative/controller_update_bounded", "cooperative controller update (bounded split, clarabel)"),
        ("cooperative/cooperative_circle_25s_log_off", "cooperative_circle 25 s loop, log off"),
    ];
    println!("\n| benchmark | median |\n|---|---|");
    for (id, name) in rows {
        let v = estimate(id).map(fmt_ns).unwrap_or_else(|| "not run".into());
        println!("| {name} | {v} |");
    }
    Ok(true)
}

/// `hitch run <scenario> --no-log --json`, `repeats` times: the best loop wall time (s) and the
/// metrics of the first run.
fn hitch_runs(bin: &Path, scenario: &str, repeats: usize) -> Result<(f64, serde_json::Value), String> {
    let mut best = f64::INFINITY;
    let mut first = serde_json::Value::Null;
    for _ in 0..repeats {
        let out = Command::new(bin)
            .args(["run", scenario, "--no-log", "--json"])
            .output()
            .map_err(|e| format!("cannot run {}: {e}", bin.display()))?;
        if !out.status.success() {
            return Err(format!("hitch run {scenario} failed: {}", String::from_utf8_lossy(&out.stderr)));
        }
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)
            .map_err(|e| format!("hitch run {scenario}: bad JSON: {e}"))?;
        best = best.min(v["wall_time_s"].as_f64().unwrap_or(f64::INFINITY));
        if first.is_null() {
            first = v["metrics"].clone();
        }
    }
    Ok((best, first))
}

/// `cargo xtask compare rotorpy [--repeats N]`: RotorPy's Crazyflie circle in RotorPy and in
/// hitch, side by side (loop wall time, best of N; speed ratio; tracking error).
fn compare(args: &[String]) -> Result<bool, String> {
    if args.first().map(String::as_str) != Some("rotorpy") {
        return Err("usage: cargo xtask compare rotorpy [--repeats N] | cargo xtask house".into());
    }
    let mut repeats = 5usize;
    let mut it = args[1..].iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--repeats" => {
                let n = it.next().ok_or("--repeats needs a number")?;
                repeats = n.parse().map_err(|_| format!("--repeats: `{n}` is not a whole number"))?;
                repeats = repeats.max(1);
            }
            other => return Err(format!("unknown option `{other}` for compare rotorpy")),
        }
    }
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let install = format!(
        "RotorPy is needed for this comparison: install it for `{python}` with `{python} -m pip install rotorpy` \
         (or in a virtual environment: `python3 -m venv .venv && .venv/bin/pip install rotorpy`, then \
         `PYTHON=.venv/bin/python cargo xtask compare rotorpy`)"
    );
    let script = root().join("xtask/compare_rotorpy.py");
    eprintln!("running RotorPy's circle {} times ({python})…", repeats.min(3));
    let out = match Command::new(&python).arg(&script).arg(repeats.min(3).to_string()).output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("cannot run `{python}`: {e}\n{install}");
            return Ok(false);
        }
    };
    if !out.status.success() {
        eprintln!("{}\n{install}", String::from_utf8_lossy(&out.stdout).trim());
        eprintln!("{}", String::from_utf8_lossy(&out.stderr).trim());
        return Ok(false);
    }
    let rp: serde_json::Value =
        serde_json::from_slice(&out.stdout).map_err(|e| format!("RotorPy side: bad JSON: {e}"))?;
    eprintln!("building hitch (release)…");
    let st = cargo()
        .args(["build", "--quiet", "--release", "-p", "hitch-cli", "--bin", "hitch"])
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !st.success() {
        return Ok(false);
    }
    let bin = root().join("target/release/hitch");
    let (t_as, m_as) = hitch_runs(&bin, "circle_crazyflie_rotorpy", repeats)?;
    let (t_full, m_full) = hitch_runs(&bin, "circle_crazyflie", repeats)?;
    let err_hitch = integration_error(&bin)?;
    let t_rp = rp["wall_best_s"].as_f64().unwrap_or(f64::NAN);
    let rms = |m: &serde_json::Value| m["rms_pos_err_after_2s_m"].as_f64().unwrap_or(f64::NAN);
    let (e_rp, e_as, e_full) = (rms(&rp), rms(&m_as), rms(&m_full));
    let version = rp["rotorpy_version"].as_str().unwrap_or("?");
    println!(
        "RotorPy's Crazyflie circle: 1.5 m radius, 6 s period, started on the reference, control at 100 Hz, 10 s, no wind"
    );
    println!("loop wall time: best of {} (RotorPy) and {repeats} (hitch) runs\n", repeats.min(3));
    println!("| | RotorPy {version} | hitch, as RotorPy | hitch, full SE(3) |\n|---|---|---|---|");
    println!(
        "| configuration | SE3Control, RK45 (scipy, default tolerances) | same gains, no drag comp., no rate ff, g = 9.81, RK4 at 2.5 ms | same gains + drag comp. + rate ff, RK4 at 1 ms |"
    );
    println!("| loop wall time | {:.3} s | {:.3} ms | {:.3} ms |", t_rp, t_as * 1e3, t_full * 1e3);
    println!("| speed-up over RotorPy | 1× | {:.0}× | {:.0}× |", t_rp / t_as, t_rp / t_full);
    println!(
        "| position error RMS after 2 s | {:.3} cm | {:.3} cm ({:+.2} %) | {:.3} cm ({:+.1} %) |",
        e_rp * 100.0,
        e_as * 100.0,
        100.0 * (e_as / e_rp - 1.0),
        e_full * 100.0,
        100.0 * (e_full / e_rp - 1.0)
    );
    println!(
        "| integration error (largest position difference to a fine run) | {:.2e} m (RK45 default tolerances vs rtol 1e-11) | {:.2e} m (RK4 2.5 ms vs 0.1 ms) | |",
        rp["integration_error_m"].as_f64().unwrap_or(f64::NAN),
        err_hitch
    );
    Ok(true)
}

/// The true position of `hitch run <scenario> --trace` at every control update.
/// (`dt`: override the scenario's physics step).
fn trace(bin: &Path, scenario: &str, dt: Option<f64>) -> Result<Vec<[f64; 4]>, String> {
    let tag = dt.map_or("own".to_string(), |d| d.to_string());
    let file = std::env::temp_dir().join(format!("hitch_compare_{}_{tag}.csv", std::process::id()));
    let mut c = Command::new(bin);
    c.args(["run", scenario, "--no-log", "--json", "--trace"]).arg(&file);
    if let Some(d) = dt {
        c.args(["--dt", &d.to_string()]);
    }
    let st = c.output().map_err(|e| format!("cannot run {}: {e}", bin.display()))?;
    if !st.status.success() {
        return Err(format!(
            "hitch run {scenario} (dt {tag}) failed: {}",
            String::from_utf8_lossy(&st.stderr)
        ));
    }
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
    let _ = std::fs::remove_file(&file);
    Ok(text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').take(4).filter_map(|x| x.parse().ok()).collect();
            (v.len() == 4).then(|| [v[0], v[1], v[2], v[3]])
        })
        .collect())
}

/// Largest position difference (m) between hitch's timed configuration (the scenario's own RK4
/// step) and a fine run (RK4 at 0.1 ms) of the RotorPy-configured circle, at the control updates.
fn integration_error(bin: &Path) -> Result<f64, String> {
    let (a, b) =
        (trace(bin, "circle_crazyflie_rotorpy", None)?, trace(bin, "circle_crazyflie_rotorpy", Some(1e-4))?);
    if a.len() != b.len() || a.is_empty() {
        return Err(format!("traces of {} and {} samples", a.len(), b.len()));
    }
    Ok(a.iter()
        .zip(&b)
        .map(|(p, q)| ((p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2) + (p[3] - q[3]).powi(2)).sqrt())
        .fold(0.0, f64::max))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let r = match args.first().map(String::as_str) {
        Some("validate") => validate(&args[1..]),
        Some("bench") => bench(&args[1..]),
        Some("compare") => compare(&args[1..]),
        Some("house") => house::run(),
        _ => Err(
            "usage: cargo xtask validate [--quick] [--case ID] [--json] [--accept] | cargo xtask bench [criterion args] | cargo xtask compare rotorpy [--repeats N]"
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
