//! The merge on arbitrary shards: the input is split at its first NUL byte into a shard's
//! description (`campaign-shard-0-of-2.json`) and its rows (`runs-shard-0-of-2.csv`), beside a
//! good second shard of a small campaign; `merge` returns a result or an error naming what is
//! wrong, never panics, never allocates for a run count a description merely claims, and a
//! failed merge leaves the previous result in place.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;

/// A good two-run campaign in two shards.
const META_0: &str = r#"{"name":"f","description":"","scenario":"hover","fingerprint":"0000000000000001","runs_total":2,"runs_per_point":2,"shard":[0,2],"runs_planned":1,"runs_finished":1,"complete":true,"inputs":[],"swept":[],"metrics":["rms_pos_err_m"],"dropped_metrics":{},"threads":1,"wall_time_s":0.1,"steps":10,"loop_time_s":0.1,"hitch_version":"0.1.0"}"#;
const ROWS_0: &str = "run,grid,replicate,seed,exit,t_end_s,steps,faults,rms_pos_err_m,reason\n0,0,0,1,completed,1.0,10,0,0.02,\n";
const META_1: &str = r#"{"name":"f","description":"","scenario":"hover","fingerprint":"0000000000000001","runs_total":2,"runs_per_point":2,"shard":[1,2],"runs_planned":1,"runs_finished":1,"complete":true,"inputs":[],"swept":[],"metrics":["rms_pos_err_m"],"dropped_metrics":{},"threads":1,"wall_time_s":0.1,"steps":10,"loop_time_s":0.1,"hitch_version":"0.1.0"}"#;
const ROWS_1: &str = "run,grid,replicate,seed,exit,t_end_s,steps,faults,rms_pos_err_m,reason\n1,0,1,2,completed,1.0,10,0,0.01,\n";

fn dir() -> PathBuf {
    std::env::temp_dir().join(format!("hitch-fuzz-merge-{}", std::process::id()))
}

fuzz_target!(|data: &[u8]| {
    let split = data.iter().position(|b| *b == 0).unwrap_or(data.len());
    let (meta, rows) = (&data[..split], data.get(split + 1..).unwrap_or(&[]));
    let d = dir();
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    // A good merge first: the previous result a failed merge must leave as it was.
    std::fs::write(d.join("campaign-shard-0-of-2.json"), META_0).unwrap();
    std::fs::write(d.join("runs-shard-0-of-2.csv"), ROWS_0).unwrap();
    std::fs::write(d.join("campaign-shard-1-of-2.json"), META_1).unwrap();
    std::fs::write(d.join("runs-shard-1-of-2.csv"), ROWS_1).unwrap();
    hitch_campaign::merge(&d, &d).expect("the good shards merge");
    let before = std::fs::read(d.join("runs.csv")).ok();
    std::fs::write(d.join("campaign-shard-0-of-2.json"), meta).unwrap();
    std::fs::write(d.join("runs-shard-0-of-2.csv"), rows).unwrap();
    if hitch_campaign::merge(&d, &d).is_err() {
        assert_eq!(std::fs::read(d.join("runs.csv")).ok(), before, "a failed merge changed runs.csv");
        assert!(!d.join(".merging").exists(), "a failed merge left its staging folder");
    }
    let _ = hitch_campaign::merge_partial(&d, &d);
});
