//! MCAP logs open with the official reader and carry the documented topics — also when a run
//! diverges, is interrupted, or panics; runs are deterministic for a seed.

use hitch_scenario::{RunOptions, Scenario};
use hitch_sim::Termination;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hitch-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Decode one message by its channel's encoding and schema: JSON, or the Foxglove protobuf type
/// the schema names.
fn decode(m: &mcap::Message<'_>) {
    use foxglove::Decode;
    use foxglove::messages as fg;
    let schema = m.channel.schema.as_ref().expect("every channel has a schema");
    let data = &m.data[..];
    match (m.channel.message_encoding.as_str(), schema.name.as_str()) {
        ("json", _) => {
            assert_eq!(schema.encoding, "jsonschema");
            serde_json::from_slice::<serde_json::Value>(data).expect("a JSON message");
        }
        ("protobuf", "foxglove.FrameTransform") => drop(fg::FrameTransform::decode(data).unwrap()),
        ("protobuf", "foxglove.PoseInFrame") => drop(fg::PoseInFrame::decode(data).unwrap()),
        ("protobuf", "foxglove.SceneUpdate") => drop(fg::SceneUpdate::decode(data).unwrap()),
        other => panic!("unexpected channel {} {other:?}", m.channel.topic),
    }
}

/// Topic → message count, read with the `mcap` crate's reader (summary and all messages, each
/// decoded).
fn topics(path: &Path) -> BTreeMap<String, usize> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("file has a summary section");
    assert!(!summary.channels.is_empty());
    let mut out = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        decode(&m);
        *out.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    out
}

const DOCUMENTED: &[&str] = &[
    "/tf",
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

/// Every `"type": "array"` in a JSON schema says what its items are (viewers need it: Lichtblick
/// rejected a whole topic over arrays without `items`).
fn arrays_have_items(v: &serde_json::Value, path: &str) {
    match v {
        serde_json::Value::Object(o) => {
            if o.get("type").and_then(|t| t.as_str()) == Some("array") {
                assert!(o.contains_key("items"), "array without items at {path}");
            }
            for (k, x) in o {
                arrays_have_items(x, &format!("{path}/{k}"));
            }
        }
        serde_json::Value::Array(a) => {
            a.iter().enumerate().for_each(|(i, x)| arrays_have_items(x, &format!("{path}/{i}")))
        }
        _ => {}
    }
}

#[test]
fn every_schema_is_complete_and_estimate_is_declared_only_with_an_estimator() {
    let path = tmp("circle_schemas.mcap");
    scenario("circle_crazyflie").run(RunOptions { out: Some(path.clone()), ..Default::default() }).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut foxglove_types = Vec::new();
    for s in summary.schemas.values() {
        match s.encoding.as_str() {
            "jsonschema" => {
                let v: serde_json::Value = serde_json::from_slice(&s.data).expect("a JSON schema");
                assert_eq!(v["type"], "object", "{}", s.name);
                arrays_have_items(&v, &s.name);
            }
            // The Foxglove SDK's own protobuf definitions (a FileDescriptorSet), not a subset.
            "protobuf" => {
                assert!(s.name.starts_with("foxglove."), "{}", s.name);
                assert!(s.data.len() > 200, "{} schema of {} bytes", s.name, s.data.len());
                foxglove_types.push(s.name.clone());
            }
            other => panic!("schema encoding {other}"),
        }
    }
    foxglove_types.sort();
    assert_eq!(foxglove_types, ["foxglove.FrameTransform", "foxglove.PoseInFrame", "foxglove.SceneUpdate"]);
    let t = topics(&path);
    assert!(!summary.channels.values().any(|c| c.topic == "/estimate"), "truth feedback: no /estimate");
    // Every /scene message is complete (a viewer that seeks shows only the latest one): the
    // vehicle, locked to its /tf frame, and the reference path; at 10 Hz over 10 s plus the end.
    let mut scenes = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/scene" {
            use foxglove::Decode;
            let u = foxglove::messages::SceneUpdate::decode(&m.data[..]).unwrap();
            let v = u.entities.iter().find(|e| e.id == "vehicle").expect("the vehicle");
            assert!(v.frame_locked && v.frame_id == "base_link");
            assert_eq!((v.cubes.len(), v.lines.len(), v.arrows.len()), (1, 1, 1));
            let p = u.entities.iter().find(|e| e.id == "reference_path").expect("the path");
            assert_eq!(p.lines[0].points.len(), hitch_sim::log::PATH_POINTS);
            scenes += 1;
        }
    }
    assert_eq!(scenes, t["/scene"]);
    assert_eq!(scenes, 101);
    // Log times start at the documented epoch (2000-01-01), not at 1970.
    let first = mcap::MessageStream::new(&bytes).unwrap().next().unwrap().unwrap();
    assert_eq!(first.log_time, hitch_sim::log::LOG_EPOCH_NS);
}

/// `(log time s, message)` of every message on `topic`.
fn messages_on(path: &Path, topic: &str) -> Vec<(f64, serde_json::Value)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == topic)
        .map(|m| {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            (v["t"].as_f64().unwrap(), v)
        })
        .collect()
}

fn v3(v: &serde_json::Value) -> nalgebra::Vector3<f64> {
    let a: Vec<f64> = v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    nalgebra::Vector3::new(a[0], a[1], a[2])
}

#[test]
fn the_attachment_wrench_is_logged_for_attached_plants_and_absent_for_the_bare_vehicle() {
    let run = |name: &str| {
        let path = tmp(&format!("attachment-{name}.mcap"));
        scenario(name).run(RunOptions { out: Some(path.clone()), ..Default::default() }).unwrap();
        path
    };
    // The bare vehicle: nothing attached, no topic.
    assert!(!topics(&run("circle_crazyflie")).contains_key("/attachment"));
    // The tether: the link pulls the vehicle toward the winch, −f_L R_C d_C(φ, δ) (Tognon &
    // Franchi 2017, Sec. 2; `hitch_core::tether`), rebuilt here from the coordinates the tether
    // probe logs and the platform's attitude on its patrol (the scenario's is the paper's).
    // And f_L is the winch's balance (the paper's eq. 4), J̄_W l̈ − τ̄_W, with J̄_W = J_W / r_W² =
    // 0.15 / 0.2² and τ̄_W = −5 N (the file's steady link force).
    use hitch_core::tether::{PlatformMotion, link_direction};
    let path = run("tether_case_a");
    let (wrench, link) = (messages_on(&path, "/attachment"), messages_on(&path, "/tether"));
    assert!(wrench.len() > 100);
    let patrol = hitch_dynamics::platform::RectanglePatrol::paper();
    let j_bar = 0.15 / (0.2 * 0.2);
    let mut compared = 0;
    for (t, w) in &wrench {
        if let Some((_, l)) = link.iter().find(|(tl, _)| (tl - t).abs() < 1e-9) {
            let f = v3(&w["force_w"]);
            let num = |k: &str| l[k].as_f64().unwrap();
            let f_l = num("link_force");
            let d_w = patrol.state(*t).q_wc * link_direction(num("phi"), num("delta"));
            let want = -d_w * f_l;
            assert!((f - want).norm() < 1e-6 * (1.0 + f_l.abs()), "t = {t}: {f} vs {want}");
            assert!(
                (f_l - (j_bar * num("l_ddot") + 5.0)).abs() < 1e-9 * (1.0 + f_l.abs()),
                "t = {t}: f_L {f_l}"
            );
            assert_eq!(v3(&w["torque_b"]), nalgebra::Vector3::zeros());
            compared += 1;
        }
    }
    assert!(compared > 100, "{compared} samples compared");
    // The slung load at t = 0, hanging still under a hovering vehicle: its weight, straight down.
    let path = run("slung_step_load");
    let (_, first) = &messages_on(&path, "/attachment")[0];
    let f = v3(&first["force_w"]);
    let weight = 0.2 * hitch_core::GRAVITY;
    assert!((f - nalgebra::Vector3::new(0.0, 0.0, -weight)).norm() < 0.02 * weight, "{f}");
    // The contact tool: nothing in free flight at the start, the surface's push once it touches.
    let path = run("contact_stationary");
    let wrench = messages_on(&path, "/attachment");
    assert_eq!(v3(&wrench[0].1["force_w"]), nalgebra::Vector3::zeros());
    let most = wrench.iter().map(|(_, w)| v3(&w["force_w"]).norm()).fold(0.0, f64::max);
    assert!(most > 0.5, "largest tool force on the vehicle {most} N");
}
