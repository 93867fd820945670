//! Campaigns: the rows and logs are the same on one thread or many and in shards; an
//! interrupted campaign keeps its finished rows and names the missing ones; a run replays from
//! the campaign file and its index alone; the draws follow their distributions; bad campaign
//! files are refused by field.

use hitch_campaign::{Campaign, CampaignOptions, Exit, execute, merge, rows::Columns};
use hitch_scenario::{RunOptions, Scenario};
use hitch_validation::scenarios::shipped;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hitch-campaigns-{}", std::process::id())).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 1.5 s hover in gusts: fast, and every seed flies differently.
const SCENARIO: &str = r#"
[scenario]
name = "gusty_hover"
duration = 1.5
[scenario.vehicle]
preset = "generic_1kg"
[scenario.reference]
type = "hover"
position = [0.0, 0.0, 2.0]
[scenario.wind]
velocity = [3.0, 0.0, 0.0]
[scenario.wind.dryden]
height = 2.0
wind20 = 5.0
"#;

fn campaign(extra: &str) -> Result<Campaign, hitch_sim::SimError> {
    let text = format!("name = \"test\"\n{extra}\n{SCENARIO}");
    Campaign::from_toml(&text, Path::new("."), shipped)
}

const GRID: &str = r#"
runs = 6
seed = 11
metrics = ["rms_pos_err_m", "max_pos_err_m"]
[[sweep]]
path = "wind.velocity[0]"
values = [0.0, 4.0]
[[perturb]]
path = "vehicle.mass"
relative = 0.1
[[perturb]]
path = "wind.velocity[1]"
normal = [0.0, 1.0]
"#;

fn fly(
    c: &Campaign,
    out: &Path,
    threads: usize,
    shard: Option<(u64, u64)>,
    logs: bool,
) -> hitch_campaign::Report {
    execute(c, CampaignOptions { out: out.to_path_buf(), threads, shard, logs, ..Default::default() })
        .unwrap()
}

#[test]
fn rows_are_identical_on_one_thread_or_many_and_across_shards() {
    let c = campaign(GRID).unwrap();
    assert_eq!(c.len(), 12);
    let one = tmp("one");
    let two = tmp("two");
    let r1 = fly(&c, &one, 1, None, false);
    let r2 = fly(&c, &two, 2, None, false);
    assert!(r1.missing.is_empty() && r2.missing.is_empty());
    let a = std::fs::read(one.join("runs.csv")).unwrap();
    assert_eq!(a, std::fs::read(two.join("runs.csv")).unwrap(), "rows differ between 1 and 2 threads");
    assert_eq!(r1.stats, r2.stats);
    // Runs differ from each other (the seeds and draws do something), and the header is as documented.
    let text = String::from_utf8(a.clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "run,grid,replicate,seed,wind.velocity[0],vehicle.mass,wind.velocity[1],exit,t_end_s,steps,faults,rms_pos_err_m,max_pos_err_m,reason"
    );
    assert_eq!(lines.len(), 13);
    let distinct: std::collections::BTreeSet<&str> =
        lines[1..].iter().map(|l| l.split(',').nth(11).unwrap()).collect();
    assert_eq!(distinct.len(), 12, "every run has its own error");

    // Four shards, one thread each, into one folder (as a job array would), then merged.
    let sh = tmp("shards");
    for i in 0..4 {
        let r = fly(&c, &sh, 1, Some((i, 4)), false);
        assert!(r.stats.is_none() && r.missing.is_empty());
        assert_eq!(r.meta.runs_planned, 3);
    }
    let merged = merge(&sh, &sh).unwrap();
    assert!(merged.missing.is_empty());
    // Unsharded, the runs flew four side by side in lanes; a shard's three flew one by one.
    assert_eq!(std::fs::read(sh.join("runs.csv")).unwrap(), a, "merged shards differ from the single run");
    assert_eq!(merged.stats, r1.stats);
    assert_eq!(merged.meta.steps, r1.meta.steps);

    // A missing shard is refused by name; a shard of another campaign too.
    std::fs::remove_file(sh.join("campaign-shard-2-of-4.json")).unwrap();
    let e = merge(&sh, &tmp("merge_out")).unwrap_err().to_string();
    assert!(e.contains("shards 2 of 4 are missing"), "{e}");
    let other = campaign(&GRID.replace("seed = 11", "seed = 12")).unwrap();
    fly(&other, &sh, 1, Some((2, 4)), false);
    let e = merge(&sh, &tmp("merge_out")).unwrap_err().to_string();
    assert!(e.contains("shards of different campaigns"), "{e}");
}

#[test]
fn logs_are_byte_identical_on_one_thread_or_many() {
    // A lone run first: the same scenario and seed write the same bytes.
    let sc = Scenario::from_toml(shipped("hover_wind").unwrap()).unwrap();
    let d = tmp("lone");
    let (p, q) = (d.join("a.mcap"), d.join("b.mcap"));
    for path in [&p, &q] {
        sc.run(RunOptions { out: Some(path.clone()), ..Default::default() }).unwrap();
    }
    assert_eq!(
        std::fs::read(&p).unwrap(),
        std::fs::read(&q).unwrap(),
        "two runs of one seed wrote different logs"
    );

    let c = campaign("runs = 4\nseed = 3\n[[perturb]]\npath = \"vehicle.mass\"\nrelative = 0.1\n").unwrap();
    let (one, two) = (tmp("logs1"), tmp("logs2"));
    fly(&c, &one, 1, None, true);
    fly(&c, &two, 2, None, true);
    let mut sizes = Vec::new();
    for i in 0..4 {
        let name = format!("logs/run-{i:06}.mcap");
        let a = std::fs::read(one.join(&name)).unwrap();
        assert_eq!(a, std::fs::read(two.join(&name)).unwrap(), "{name} differs between 1 and 2 threads");
        sizes.push(a.len());
    }
    // Each run's log is its own (a different mass, different gusts).
    let first = std::fs::read(one.join("logs/run-000000.mcap")).unwrap();
    assert_ne!(first, std::fs::read(one.join("logs/run-000001.mcap")).unwrap());
    // The campaign flew its four runs side by side in lanes; run 2 flown alone (a replay) writes
    // the same bytes.
    let alone = one.join("alone.mcap");
    c.replay(2, Some(alone.clone())).unwrap();
    assert_eq!(
        std::fs::read(&alone).unwrap(),
        std::fs::read(one.join("logs/run-000002.mcap")).unwrap(),
        "a run flown in lanes wrote another log than alone"
    );
}

#[test]
fn runs_flown_side_by_side_are_each_the_run_alone() {
    // Four multirotors of one kind with their own masses and gusts: one batched integrator step
    // moves all four (hitch_core::lanes), and each gives exactly its lone run: trace, metrics,
    // steps.
    let c = campaign("runs = 4\nseed = 5\n[[perturb]]\npath = \"vehicle.mass\"\nrelative = 0.1\n").unwrap();
    let opts = || RunOptions { trace_period: Some(0.01), ..Default::default() };
    let prep = |i: u64| c.scenario(i).unwrap().1.unwrap().prepare(opts()).unwrap();
    let alone: Vec<_> = (0..4).map(|i| prep(i).run().unwrap()).collect();
    let beside = prep(0).run_beside((1..4).map(prep).collect());
    assert_eq!(beside.len(), 4);
    for (i, (a, b)) in alone.iter().zip(beside).enumerate() {
        let b = b.unwrap();
        assert_eq!(a.trace, b.trace, "run {i}: trace");
        // (by their text: a metric may be NaN)
        assert_eq!(format!("{:?}", a.metrics), format!("{:?}", b.metrics), "run {i}: metrics");
        assert_eq!((a.steps, &a.termination), (b.steps, &b.termination), "run {i}");
        // ... and they did fly in lanes, every step (alone: none).
        assert_eq!((a.lane_steps, b.lane_steps), (0, b.steps), "run {i}: steps in lanes");
    }
    assert_ne!(alone[0].trace, alone[1].trace, "the runs differ");
}

/// Tognon & Franchi's case c (encoder and state noise) cut to 2 s, the patrolling platform
/// mid-turn by then.
const TETHER: &str = r#"
name = "tether"
runs = 4
seed = 3
[[perturb]]
path = "tether.model_error.all"
uniform = [-0.03, 0.03]
[scenario]
name = "tether_c_short"
duration = 2.0
[scenario.rates]
physics_dt = 0.001
control_period = 0.001
[scenario.plant]
kind = "tether"
[scenario.vehicle]
preset = "tognon_tether"
actuation = "ideal"
[scenario.controller]
type = "tether_dfl"
[scenario.tether.platform]
type = "patrol"
[scenario.tether.reference]
type = "patrol"
[scenario.tether.encoders]
length_std = 0.001
angle_std = 0.0017
length_rate_std = 0.01
angle_rate_std = 0.017
[scenario.tether.state_noise]
attitude_std = 0.0087
rate_std = 0.01
"#;

#[test]
fn tethered_runs_flown_side_by_side_are_each_the_run_alone() {
    // Four tethered vehicles with their own model errors and noise: the link's field in lanes
    // moves all four, each platform at its own plant's clock, and each run is exactly its lone
    // run; with the controller's integral action too (its integrals in lanes).
    let integral = TETHER.replace("type = \"tether_dfl\"", "type = \"tether_dfl\"\nintegral_pole = -0.25");
    for text in [TETHER, integral.as_str()] {
        let c = Campaign::from_toml(text, Path::new("."), shipped).unwrap();
        let opts = || RunOptions { trace_period: Some(0.01), ..Default::default() };
        let prep = |i: u64| c.scenario(i).unwrap().1.unwrap().prepare(opts()).unwrap();
        let alone: Vec<_> = (0..4).map(|i| prep(i).run().unwrap()).collect();
        let beside = prep(0).run_beside((1..4).map(prep).collect());
        for (i, (a, b)) in alone.iter().zip(beside).enumerate() {
            let b = b.unwrap();
            assert_eq!(a.trace, b.trace, "run {i}: trace");
            assert_eq!(format!("{:?}", a.metrics), format!("{:?}", b.metrics), "run {i}: metrics");
            assert_eq!((a.steps, &a.termination), (b.steps, &b.termination), "run {i}");
            assert_eq!((a.lane_steps, b.lane_steps, b.steps), (0, 2000, 2000), "run {i}: steps in lanes");
        }
        assert_ne!(alone[0].trace, alone[1].trace, "the runs differ");
    }
    assert!(integral.contains("integral_pole"));
}

#[test]
fn an_interrupted_campaign_keeps_its_finished_rows_and_names_the_missing_ones() {
    let c = campaign("runs = 40\nseed = 5\nmetrics = [\"rms_pos_err_m\"]\n").unwrap();
    let full = tmp("full");
    fly(&c, &full, 2, None, false);
    let full_rows = std::fs::read_to_string(full.join("runs.csv")).unwrap();

    let cut = tmp("cut");
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let r = execute(
        &c,
        CampaignOptions {
            out: cut.clone(),
            threads: 2,
            interrupt: Some(stop.clone()),
            progress: Some(Box::new(move |p| {
                if p.done == 7 {
                    s2.store(true, Ordering::Relaxed);
                }
            })),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(stop.load(Ordering::Relaxed));
    let rows = std::fs::read_to_string(cut.join("runs.csv")).unwrap();
    let kept: Vec<&str> = rows.lines().skip(1).collect();
    assert!(kept.len() >= 7 && kept.len() < 40, "{} rows kept", kept.len());
    assert_eq!(kept.len() as u64, r.meta.runs_finished);
    assert!(!r.meta.complete);
    // Every kept row is exactly the row of the uninterrupted campaign.
    for line in &kept {
        assert!(full_rows.lines().any(|l| l == *line), "row not in the full campaign: {line}");
    }
    // Kept and missing together are every run, once.
    let mut all: Vec<u64> = kept.iter().map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    assert!(all.windows(2).all(|w| w[0] < w[1]), "rows not in run order");
    all.extend(r.missing.iter());
    all.sort();
    assert_eq!(all, (0..40).collect::<Vec<_>>());
    let summary = std::fs::read_to_string(cut.join("summary.md")).unwrap();
    assert!(summary.contains(&format!("**missing {} runs**", r.missing.len())), "{summary}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cut.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["missing"], r.missing.len());
}

#[test]
fn a_run_replays_from_the_campaign_and_its_index() {
    let c = campaign(GRID).unwrap();
    let out = tmp("replay");
    fly(&c, &out, 2, None, false);
    let cols = Columns::read(&out.join("runs.csv"), &[]).unwrap();
    let rms = cols.column("rms_pos_err_m").unwrap();
    let mass = cols.column("vehicle.mass").unwrap();
    for i in [0u64, 7, 11] {
        let row = c.replay(i, None).unwrap();
        assert_eq!(row.exit, Exit::Completed);
        assert_eq!(row.metrics.get("rms_pos_err_m").unwrap().to_bits(), rms[i as usize].to_bits());
        let m = hitch_campaign::path::as_number(&row.spec.inputs[1]).unwrap();
        assert_eq!(m.to_bits(), mass[i as usize].to_bits());
    }
    // Replicate r sees the same draws at every grid point (common random numbers).
    let (a, b) = (c.spec(2).unwrap(), c.spec(6 + 2).unwrap());
    assert_eq!(
        (a.seed, a.inputs[1].clone(), a.inputs[2].clone()),
        (b.seed, b.inputs[1].clone(), b.inputs[2].clone())
    );
    assert_ne!(a.inputs[0], b.inputs[0]);
}

#[test]
fn draws_follow_their_distributions() {
    let c = campaign(
        "runs = 4000\n\
         [[perturb]]\npath = \"vehicle.mass\"\nrelative = 0.1\n\
         [[perturb]]\npath = \"wind.velocity[0]\"\nnormal = [2.0, 0.5]\n\
         [[perturb]]\npath = \"wind.velocity[2]\"\nuniform = [-1.0, 3.0]\n\
         [[perturb]]\npath = \"vehicle.inertia[2]\"\nrelative_normal = 0.2\n",
    )
    .unwrap();
    let base_mass = 1.0; // generic_1kg
    let base_jz = hitch_dynamics::params::generic_1kg().inertia[(2, 2)];
    let n = c.len() as usize;
    let mut cols: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
    for i in 0..c.len() {
        let s = c.spec(i).unwrap();
        for (k, v) in s.inputs.iter().enumerate() {
            cols[k].push(hitch_campaign::path::as_number(v).unwrap());
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let std = |v: &[f64]| {
        let m = mean(v);
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    // Uniform within ±10 %: bounds hold, mean 1 ± 4σ/√n, std 0.1/√3.
    let se = |s: f64| 4.0 * s / (n as f64).sqrt();
    assert!(cols[0].iter().all(|m| (m - base_mass).abs() <= 0.1 * base_mass));
    assert!((mean(&cols[0]) - base_mass).abs() < se(0.1 / 3f64.sqrt()));
    assert!((std(&cols[0]) / (0.1 / 3f64.sqrt()) - 1.0).abs() < 0.05);
    // Normal (2, 0.5).
    assert!((mean(&cols[1]) - 2.0).abs() < se(0.5));
    assert!((std(&cols[1]) / 0.5 - 1.0).abs() < 0.05);
    // Uniform on [-1, 3].
    assert!(cols[2].iter().all(|x| (-1.0..=3.0).contains(x)));
    assert!((mean(&cols[2]) - 1.0).abs() < se(4.0 / 12f64.sqrt()));
    // Relative normal, 20 %.
    assert!((mean(&cols[3]) / base_jz - 1.0).abs() < se(0.2));
    assert!((std(&cols[3]) / (0.2 * base_jz) - 1.0).abs() < 0.05);
    // The fields are drawn independently of each other.
    let (m0, m1) = (mean(&cols[0]), mean(&cols[1]));
    let cov: f64 = cols[0].iter().zip(&cols[1]).map(|(a, b)| (a - m0) * (b - m1)).sum::<f64>() / n as f64;
    assert!((cov / (std(&cols[0]) * std(&cols[1]))).abs() < 4.0 / (n as f64).sqrt());
}

#[test]
fn bad_campaign_files_are_refused_by_field() {
    let err = |extra: &str| campaign(extra).unwrap_err().to_string();
    let cases: &[(&str, &[&str])] = &[
        ("runs = 0", &["runs", "0", ">= 1"]),
        // The last replicate's scenario seed must be a TOML integer (issue "never lie": runs
        // were marked invalid with an integer-conversion message).
        (
            "runs = 10\nseed = 9223372036854775800",
            &["`seed` = 9223372036854775800", "at most 9223372036854775798"],
        ),
        (
            "[[perturb]]\npath = \"vehicle.mas\"\nuniform = [1.0, 2.0]",
            &["perturb[0].path", "vehicle.mas", "unknown field `mas`"],
        ),
        (
            "[[perturb]]\npath = \"vehicle.mass\"\nnormal = [1.0, -0.1]",
            &["perturb[0].normal[1]", "-0.1", ">= 0"],
        ),
        ("[[perturb]]\npath = \"vehicle.mass\"\nrelative = -0.1", &["perturb[0].relative", "-0.1", ">= 0"]),
        ("[[perturb]]\npath = \"vehicle.mass\"\nuniform = [2.0, 1.0]", &["perturb[0].uniform", "lo <= hi"]),
        (
            "[[perturb]]\npath = \"vehicle.mass\"\nuniform = [1.0, 2.0]\nrelative = 0.1",
            &["perturb[0]", "exactly one of"],
        ),
        ("[[perturb]]\npath = \"vehicle.preset\"\nrelative = 0.1", &["perturb[0].path", "a numeric field"]),
        (
            "[[perturb]]\npath = \"wind.velocity[5]\"\nnormal = [0.0, 1.0]",
            &["perturb[0].path", "index 5 is past the end"],
        ),
        ("[[perturb]]\npath = \"seed\"\nnormal = [0.0, 1.0]", &["perturb[0].path", "other than `seed`"]),
        ("[[perturb]]\npath = \"vehicle..mass\"\nnormal = [0.0, 1.0]", &["perturb[0].path", "an empty key"]),
        ("[[sweep]]\npath = \"vehicle.mass\"\nvalues = []", &["sweep[0].values", "at least one value"]),
        (
            "[[sweep]]\npath = \"vehicle.mass\"\nvalues = [\"heavy\"]",
            &["sweep[0].values[0]", "the type of `vehicle.mass`"],
        ),
        (
            "[[sweep]]\npath = \"vehicle.mass\"\nrange = [1.0, 2.0, 2.5]",
            &["sweep[0].range[2]", "whole count"],
        ),
        ("[[sweep]]\npath = \"vehicle.mass\"\nvalues = [-1.0]", &["sweep[0]", "vehicle.mass", "-1"]),
        ("[[sweep]]\npath = \"rates.physics_dt\"\nvalues = [0.5]", &["sweep[0]", "rates.physics_dt"]),
        ("runz = 3", &["unknown field `runz`"]),
    ];
    for (extra, want) in cases {
        let e = err(extra);
        for w in *want {
            assert!(e.contains(w), "{extra:?}: {e:?} does not mention {w:?}");
        }
    }
    let e = Campaign::from_toml("name = \"x\"\nscenario = \"no_such_scenario\"\n", Path::new("."), shipped)
        .unwrap_err()
        .to_string();
    assert!(e.contains("scenario") && e.contains("no_such_scenario"), "{e}");
    let c = campaign("runs = 3").unwrap();
    let e = c.shard(4, 4).unwrap_err().to_string();
    assert!(e.contains("--shard") && e.contains("4/4"), "{e}");
    let e = c.spec(3).unwrap_err().to_string();
    assert!(e.contains("run") && e.contains("< 3"), "{e}");
}

#[test]
fn a_drawn_value_that_makes_the_scenario_invalid_is_a_row_not_an_abort() {
    // Masses drawn from N(0.2, 1): about 42 % negative, which the scenario refuses.
    let c = campaign(
        "runs = 12\nmetrics = [\"rms_pos_err_m\"]\n[[perturb]]\npath = \"vehicle.mass\"\nnormal = [0.2, 1.0]",
    )
    .unwrap();
    let out = tmp("invalid");
    let r = fly(&c, &out, 2, None, false);
    let o = &r.stats.unwrap().overall;
    let invalid = o.exits.get("invalid").copied().unwrap_or(0);
    assert!(invalid > 0 && invalid < 12, "{:?}", o.exits);
    assert_eq!(o.runs, 12);
    assert!((o.failure_rate - (12 - o.exits["completed"]) as f64 / 12.0).abs() < 1e-12);
    let rows = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(rows.lines().any(|l| l.contains(",invalid,") && l.contains("vehicle.mass")), "{rows}");
}

/// Options flying `c` into `out` on two threads, stopped after `stop_after` results (never for
/// `None`).
fn flown(
    c: &Campaign,
    out: &Path,
    stop_after: Option<u64>,
    overwrite: bool,
) -> Result<hitch_campaign::Report, hitch_sim::SimError> {
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    execute(
        c,
        CampaignOptions {
            out: out.to_path_buf(),
            threads: 2,
            interrupt: Some(stop),
            progress: Some(Box::new(move |p| {
                if Some(p.done) == stop_after {
                    s2.store(true, Ordering::Relaxed);
                }
            })),
            overwrite,
            ..Default::default()
        },
    )
}

#[test]
fn an_interrupted_campaign_resumes_to_the_bytes_of_an_uninterrupted_one() {
    // Enough runs that a stop after a few leaves most unflown (the workers fly on while the
    // sink catches up, so a stop keeps a few more rows than it asked for).
    let c = campaign("runs = 120\nseed = 9\nmetrics = [\"rms_pos_err_m\"]\n").unwrap();
    let full = tmp("resume-full");
    flown(&c, &full, None, false).unwrap();
    let want = std::fs::read(full.join("runs.csv")).unwrap();

    // Interrupted twice, resumed each time into the same folder.
    let dir = tmp("resume-cut");
    let r = flown(&c, &dir, Some(5), false).unwrap();
    assert!(!r.meta.complete && r.meta.runs_finished >= 5, "{:?}", r.meta);
    let first = r.meta.runs_finished;
    // The second stop may come after the workers have flown the rest (the sink sees results
    // after they finish), so this invocation may or may not complete; it keeps the first's rows.
    let r = flown(&c, &dir, Some(6), false).unwrap();
    let kept = r.meta.runs_finished;
    assert!(kept >= first + 6 && r.resumed == first, "{kept} rows after {first}, {} resumed", r.resumed);
    // campaign.json agrees with the rows.
    let rows = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    assert_eq!(rows.lines().count() as u64 - 1, kept);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campaign.json")).unwrap()).unwrap();
    assert_eq!(meta["runs_finished"], kept);
    let r = flown(&c, &dir, None, false).unwrap();
    assert!(r.meta.complete && r.missing.is_empty());
    assert_eq!(r.meta.runs_finished, 120);
    assert_eq!(
        std::fs::read(dir.join("runs.csv")).unwrap(),
        want,
        "resumed rows differ from the uninterrupted"
    );
    // The statistics are the uninterrupted campaign's (only the times differ).
    let stats = |d: &Path| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
        v["stats"].clone()
    };
    assert_eq!(stats(&dir), stats(&full));
    // Resuming a complete campaign flies nothing and changes no row.
    let r = flown(&c, &dir, None, false).unwrap();
    assert!(r.meta.complete);
    assert_eq!(std::fs::read(dir.join("runs.csv")).unwrap(), want);
}

#[test]
fn a_killed_campaign_resumes_dropping_the_row_cut_short() {
    // What a kill leaves: the description written at the start (nothing finished), whole rows,
    // and a last row cut in the middle; a kill during a resume leaves `runs.csv.part` too.
    let c = campaign("runs = 96\nseed = 4\nmetrics = [\"rms_pos_err_m\"]\n").unwrap();
    let full = tmp("kill-full");
    flown(&c, &full, None, false).unwrap();
    let want = std::fs::read_to_string(full.join("runs.csv")).unwrap();
    let lines: Vec<&str> = want.lines().collect();
    let dir = tmp("kill-cut");
    let r = flown(&c, &dir, Some(3), false).unwrap();
    let meta_at_start = serde_json::json!({"runs_finished": 0, "complete": false});
    let mut meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campaign.json")).unwrap()).unwrap();
    for (k, v) in meta_at_start.as_object().unwrap() {
        meta[k] = v.clone();
    }
    std::fs::write(dir.join("campaign.json"), meta.to_string()).unwrap();
    let kept = r.meta.runs_finished as usize;
    assert!(kept + 8 < 96, "the stop came after {kept} of 96 runs");
    // Rows 0..kept whole, then half of the next row.
    let cut = format!("{}\n{}", lines[..=kept].join("\n"), &lines[kept + 1][..lines[kept + 1].len() / 2]);
    std::fs::write(dir.join("runs.csv"), cut).unwrap();
    // A resume's rows not yet merged: two whole rows further on, and a third cut short.
    let part = format!("{}\n{}\n{}\n{}", lines[0], lines[kept + 3], lines[kept + 5], &lines[kept + 7][..10]);
    std::fs::write(dir.join("runs.csv.part"), part).unwrap();
    let r = flown(&c, &dir, None, false).unwrap();
    assert!(r.meta.complete, "{:?}", r.meta);
    assert_eq!(r.meta.runs_finished, 96);
    assert_eq!(std::fs::read_to_string(dir.join("runs.csv")).unwrap(), want);
    assert!(!dir.join("runs.csv.part").exists());
}

#[test]
fn another_campaign_into_a_campaigns_folder_is_refused_unless_overwriting() {
    let a = campaign("runs = 4\nseed = 1\n").unwrap();
    let b = campaign("runs = 4\nseed = 2\n").unwrap();
    let dir = tmp("other");
    flown(&a, &dir, None, false).unwrap();
    let before = std::fs::read(dir.join("runs.csv")).unwrap();
    let e = flown(&b, &dir, None, false).unwrap_err().to_string();
    assert!(e.contains("holds campaign") && e.contains("--overwrite") && e.contains(a.fingerprint()), "{e}");
    assert_eq!(std::fs::read(dir.join("runs.csv")).unwrap(), before, "the refused campaign touched the rows");
    // With `overwrite`, the other campaign starts afresh there: its rows are its own.
    flown(&b, &dir, None, true).unwrap();
    let fresh = tmp("other-fresh");
    flown(&b, &fresh, None, false).unwrap();
    assert_eq!(std::fs::read(dir.join("runs.csv")).unwrap(), std::fs::read(fresh.join("runs.csv")).unwrap());
}

#[test]
fn a_merge_that_fails_leaves_the_previous_result_byte_for_byte() {
    let c = campaign("runs = 12\nseed = 6\nmetrics = [\"rms_pos_err_m\"]\n").unwrap();
    let sh = tmp("merge-atomic");
    for i in 0..3 {
        fly(&c, &sh, 1, Some((i, 3)), false);
    }
    merge(&sh, &sh).unwrap();
    let outputs = ["runs.csv", "campaign.json", "summary.json", "summary.md"];
    let snapshot = || outputs.map(|f| std::fs::read(sh.join(f)).unwrap());
    let good = snapshot();
    let shard = |i: u64| sh.join(format!("runs-shard-{i}-of-3.csv"));
    let original = std::fs::read_to_string(shard(1)).unwrap();
    let lines: Vec<&str> = original.lines().collect();
    let fails = |text: String, says: &str| {
        std::fs::write(shard(1), text).unwrap();
        let e = merge(&sh, &sh).unwrap_err().to_string();
        assert!(e.contains(says), "`{e}` does not say `{says}`");
        assert_eq!(snapshot(), good, "a failed merge ({says}) changed the previous result");
        assert!(!sh.join(".merging").exists());
    };
    // A shard cut in the middle of its last row, one missing its last row, one holding another
    // shard's run in place of its own.
    fails(format!("{}\n{}", lines[..lines.len() - 1].join("\n"), &lines[lines.len() - 1][..8]), "cut short");
    fails(lines[..lines.len() - 1].join("\n") + "\n", "3 rows where its description counts 4");
    let other = std::fs::read_to_string(shard(0)).unwrap();
    let stolen = other.lines().nth(2).unwrap();
    fails(format!("{}\n{}\n{}\n", lines[0], stolen, lines[2..].join("\n")), "two shards");
    std::fs::write(shard(1), &original).unwrap();
    // A shard missing altogether (its rows and its description).
    let desc1 = sh.join("campaign-shard-1-of-3.json");
    let hidden = (std::fs::read(shard(1)).unwrap(), std::fs::read(&desc1).unwrap());
    std::fs::remove_file(shard(1)).unwrap();
    std::fs::remove_file(&desc1).unwrap();
    let e = merge(&sh, &sh).unwrap_err().to_string();
    assert!(e.contains("shards 1 of 3 are missing"), "{e}");
    assert_eq!(snapshot(), good, "a failed merge (a missing shard) changed the previous result");
    std::fs::write(shard(1), hidden.0).unwrap();
    std::fs::write(&desc1, hidden.1).unwrap();
    // Descriptions claiming a campaign far beyond the limit, or 10^15 shards: refused at once
    // by the figures (nothing is listed or allocated per run or per shard).
    let desc = |i: u64| sh.join(format!("campaign-shard-{i}-of-3.json"));
    let originals: Vec<String> = (0..3).map(|i| std::fs::read_to_string(desc(i)).unwrap()).collect();
    let claims = |key: &str, value: serde_json::Value, says: &str| {
        for i in 0..3 {
            let mut m: serde_json::Value = serde_json::from_str(&originals[i as usize]).unwrap();
            m[key] = if key == "shard" { serde_json::json!([i, value]) } else { value.clone() };
            std::fs::write(desc(i), serde_json::to_string(&m).unwrap()).unwrap();
        }
        let e = merge(&sh, &sh).unwrap_err().to_string();
        assert!(e.contains(says), "`{e}` does not say `{says}`");
        assert_eq!(snapshot(), good, "a failed merge ({says}) changed the previous result");
        (0..3).for_each(|i| std::fs::write(desc(i), &originals[i as usize]).unwrap());
    };
    claims("runs_total", serde_json::json!(1_000_000_000_000_000u64), "more than a campaign may");
    claims(
        "shard",
        serde_json::json!(1_000_000_000_000_000u64),
        "shards 3-999999999999999 of 1000000000000000 are missing",
    );
    merge(&sh, &sh).unwrap();
    assert_eq!(snapshot(), good);
    // A shard that did not finish: refused unless the partial result is asked for.
    let cut = tmp("merge-partial");
    for i in 0..3 {
        let stop = Arc::new(AtomicBool::new(i == 2));
        execute(
            &c,
            CampaignOptions {
                out: cut.clone(),
                threads: 1,
                shard: Some((i, 3)),
                interrupt: Some(stop),
                ..Default::default()
            },
        )
        .unwrap();
    }
    let e = merge(&cut, &cut).unwrap_err().to_string();
    assert!(e.contains("shards 2 of 3 did not finish") && e.contains("--partial"), "{e}");
    let r = hitch_campaign::merge_partial(&cut, &cut).unwrap();
    assert!(!r.meta.complete && r.missing.len() == 4, "{:?}", r.missing);
    assert!(r.missing.iter().all(|i| i % 3 == 2));
}

#[test]
fn more_workers_than_a_few_per_core_are_refused_by_name() {
    let c = campaign("runs = 2\nseed = 1\n").unwrap();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let out = tmp("threads");
    let e = execute(&c, CampaignOptions { out: out.clone(), threads: 100_000, ..Default::default() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("`threads` = 100000") && e.contains(&format!("at most {}", 4 * cores)), "{e}");
    assert!(!out.join("runs.csv").exists(), "nothing flown");
    execute(&c, CampaignOptions { out, threads: 4 * cores, ..Default::default() }).unwrap();
}

#[test]
fn a_killed_campaign_is_summarized_from_its_rows_without_flying_more() {
    // The description a kill leaves says nothing finished; `summarize` counts the rows (the
    // last one, cut short, dropped), writes the statistics and names the missing runs.
    let c = campaign("runs = 40\nseed = 8\nmetrics = [\"rms_pos_err_m\"]\n").unwrap();
    let dir = tmp("summarize");
    let r = flown(&c, &dir, Some(4), false).unwrap();
    let kept = r.meta.runs_finished;
    let mut meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campaign.json")).unwrap()).unwrap();
    meta["runs_finished"] = 0.into();
    std::fs::write(dir.join("campaign.json"), meta.to_string()).unwrap();
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    let mut rows = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    rows.push_str("39,0,39,47,comp");
    std::fs::write(dir.join("runs.csv"), rows).unwrap();
    let s = hitch_campaign::summarize(&dir).unwrap();
    assert_eq!(s.meta.runs_finished, kept);
    assert_eq!(s.missing.len(), 40 - kept);
    assert!(!s.meta.complete);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campaign.json")).unwrap()).unwrap();
    assert_eq!(meta["runs_finished"], kept);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["missing"], 40 - kept);
    assert!(std::fs::read_to_string(dir.join("runs.csv")).unwrap().ends_with('\n'));
}

#[test]
fn ctrl_c_before_the_first_run_changes_nothing() {
    // Interrupted while preparing: while flying run 0 to learn the metric columns (no
    // `metrics` in the file), and while reading a resumed campaign's rows. Both stop with an
    // error that says so, fly nothing, and leave the folder as it was.
    let set = || Some(Arc::new(AtomicBool::new(true)));
    let c = campaign("runs = 40\nseed = 9\n").unwrap();
    let dir = tmp("ctrl-c-columns");
    let e = execute(&c, CampaignOptions { out: dir.clone(), interrupt: set(), ..Default::default() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("interrupted while flying run 0") && e.contains("nothing was flown"), "{e}");
    assert!(!dir.join("campaign.json").exists() && !dir.join("runs.csv").exists());

    let c = campaign("runs = 40\nseed = 9\nmetrics = [\"rms_pos_err_m\"]\n").unwrap();
    let dir = tmp("ctrl-c-resume");
    let r = flown(&c, &dir, Some(3), false).unwrap();
    assert!(!r.meta.complete);
    let before: Vec<(String, Vec<u8>)> = ["runs.csv", "campaign.json", "summary.json"]
        .iter()
        .map(|n| (n.to_string(), std::fs::read(dir.join(n)).unwrap()))
        .collect();
    let e = execute(&c, CampaignOptions { out: dir.clone(), interrupt: set(), ..Default::default() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("interrupted while reading the rows") && e.contains("nothing was flown"), "{e}");
    for (n, bytes) in before {
        assert_eq!(std::fs::read(dir.join(&n)).unwrap(), bytes, "{n} changed");
    }
}
