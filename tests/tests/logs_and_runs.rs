//! MCAP logs open with the official reader and carry the documented topics — also when a run
//! diverges, is interrupted, or panics; runs are deterministic for a seed.

use hitch_sim::Termination;
use hitch_sim::scenario::{RunOptions, Scenario};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hitch-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Topic → message count, read with the `mcap` crate's reader (summary and all messages).
fn topics(path: &Path) -> BTreeMap<String, usize> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("file has a summary section");
    assert!(!summary.channels.is_empty());
    let mut out = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        serde_json::from_slice::<serde_json::Value>(&m.data).expect("every message is JSON");
        *out.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    out
}

const DOCUMENTED: &[&str] = &[
    "/tf",
    "/pose",
    "/reference/pose",
    "/scene",
    "/state",
    "/reference",
    "/command",
    "/environment",
    "/metrics",
    "/events",
];

fn scenario(name: &str) -> Scenario {
    Scenario::from_toml(hitch_validation::scenarios::shipped(name).unwrap()).unwrap()
}

#[test]
fn log_has_the_documented_topics_at_the_log_rate() {
    let path = tmp("hover.mcap");
    let s = scenario("hover");
    let out = s.run(RunOptions { out: Some(path.clone()), ..Default::default() }).unwrap();
    assert_eq!(out.termination, Termination::Completed);
    let t = topics(&path);
    for topic in DOCUMENTED.iter().chain(["/estimate"].iter()) {
        assert!(t.contains_key(*topic), "missing {topic}: {t:?}");
    }
    // 10 s at a 0.02 s log period: 500 samples, plus the final state.
    assert_eq!(t["/state"], 501);
    assert_eq!(t["/metrics"], 1);
}

#[test]
fn a_diverging_run_still_leaves_a_readable_log() {
    // 40 N downward from t = 1 s: the 1 kg quad cannot hold it and hits the ground.
    let text = format!(
        "{}\n[[forces]]\ntype = \"step\"\nt0 = 1.0\nforce = [0.0, 0.0, -40.0]\n",
        hitch_validation::scenarios::shipped("hover").unwrap()
    );
    let s = Scenario::from_toml(&text).unwrap();
    let path = tmp("diverge.mcap");
    let out = s.run(RunOptions { out: Some(path.clone()), ..Default::default() }).unwrap();
    match out.termination {
        Termination::Diverged { t, reason } => {
            assert!(t > 1.0 && t < 3.0, "t {t}");
            assert!(reason.to_string().contains("ground impact"), "{reason}");
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    let t = topics(&path);
    assert!(t["/events"] >= 2 && t.contains_key("/metrics"));
}

#[test]
fn an_interrupted_run_still_leaves_a_readable_log() {
    let s = scenario("circle");
    let path = tmp("interrupt.mcap");
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    // Raise the flag half-way, as the Ctrl-C handler of `hitch run` would.
    let progress = move |f: f64| {
        if f >= 0.5 {
            s2.store(true, Ordering::Relaxed)
        }
    };
    let out = s
        .run(RunOptions {
            out: Some(path.clone()),
            interrupt: Some(stop),
            progress: Some(Box::new(progress)),
            ..Default::default()
        })
        .unwrap();
    let Termination::Interrupted { t } = out.termination else { panic!("{:?}", out.termination) };
    assert!((t - 7.5).abs() < 0.2, "stopped at {t}");
    assert!(topics(&path)["/events"] >= 2);
}

#[test]
fn a_panic_mid_run_still_leaves_a_readable_log() {
    let s = scenario("hover");
    let path = tmp("panic.mcap");
    let p2 = path.clone();
    let r = std::panic::catch_unwind(move || {
        let progress = |f: f64| {
            if f > 0.3 {
                panic!("simulated failure in user code");
            }
        };
        s.run(RunOptions { out: Some(p2), progress: Some(Box::new(progress)), ..Default::default() })
    });
    assert!(r.is_err());
    let t = topics(&path);
    assert!(t["/state"] > 100, "{t:?}");
}

#[test]
fn same_seed_same_run_bit_for_bit() {
    let s = scenario("hover");
    let run = |seed| {
        s.run(RunOptions { seed: Some(seed), trace_period: Some(0.05), ..Default::default() }).unwrap()
    };
    let (a, b, c) = (run(3), run(3), run(4));
    let key = |r: &hitch_sim::RunResult| r.trace.iter().map(|row| row.x.p_w).collect::<Vec<_>>();
    assert_eq!(key(&a), key(&b));
    assert_eq!(a.metrics, b.metrics);
    assert_ne!(key(&a), key(&c));
}
