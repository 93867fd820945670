//! `hitch run --live` against a real Foxglove WebSocket client (the protocol spoken byte for
//! byte over tungstenite): subscribe and receive the log's messages at the run's rates and pace,
//! both names of the protocol, playback control, a client that leaves, the log unchanged, and the
//! command line's refusals.
#![cfg(feature = "live")]

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("hitch_live_{}_{name}", std::process::id()))
}

/// Start `hitch run` with `args`; returns the child and the address it serves.
fn serve(args: &[&str]) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hitch"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("hitch runs");
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let line = lines.next().expect("a line").expect("text");
    let addr = line.strip_prefix("live: ws://").and_then(|r| r.split(' ').next()).expect(&line).to_string();
    // Keep reading the rest so the child never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines {});
    (child, addr)
}

/// `hover` served at 5× real time, held until a viewer subscribes, logged to `out`.
fn serve_hover(out: &std::path::Path) -> (Child, String) {
    serve(&[
        "run",
        "hover",
        "--live",
        "127.0.0.1:0",
        "--live-wait",
        "--speed",
        "5",
        "--out",
        out.to_str().unwrap(),
    ])
}

fn connect(addr: &str, protocol: &str) -> Ws {
    let mut req = format!("ws://{addr}").into_client_request().unwrap();
    req.headers_mut().insert("Sec-WebSocket-Protocol", protocol.parse().unwrap());
    let (mut ws, resp) = tungstenite::connect(req).expect("the handshake");
    let chosen = resp.headers().get("Sec-WebSocket-Protocol").map(|v| v.to_str().unwrap().to_string());
    assert_eq!(chosen.as_deref(), Some(protocol), "the server answers with the protocol offered");
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    }
    ws
}

/// Read text messages until `/scene`, `/state` and `/events` are advertised (channels come one
/// advertisement at a time as the run registers them); topic → channel id.
fn channels(ws: &mut Ws) -> std::collections::HashMap<String, u64> {
    let mut out = std::collections::HashMap::new();
    while !["/scene", "/state", "/events"].iter().all(|t| out.contains_key(*t)) {
        if let Message::Text(t) = ws.read().expect("a message") {
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            if v["op"] == "advertise" {
                for c in v["channels"].as_array().unwrap() {
                    out.insert(c["topic"].as_str().unwrap().to_string(), c["id"].as_u64().unwrap());
                }
            }
        }
    }
    out
}

fn subscribe(ws: &mut Ws, subs: &[(u32, u64)]) {
    let s: Vec<serde_json::Value> =
        subs.iter().map(|(id, ch)| serde_json::json!({"id": id, "channelId": ch})).collect();
    ws.send(Message::Text(serde_json::json!({"op": "subscribe", "subscriptions": s}).to_string().into()))
        .unwrap();
}

/// A message-data frame: (subscription, log time ns, payload length).
fn data(m: &Message) -> Option<(u32, u64, usize)> {
    let Message::Binary(b) = m else { return None };
    (b.first() == Some(&1) && b.len() >= 13).then(|| {
        let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
        let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
        (sub, t, b.len() - 13)
    })
}

fn playback(ws: &mut Ws, play: bool, speed: f32, id: &str) {
    let mut b = vec![3u8, if play { 0 } else { 1 }];
    b.extend_from_slice(&speed.to_le_bytes());
    b.push(0);
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&(id.len() as u32).to_le_bytes());
    b.extend_from_slice(id.as_bytes());
    ws.send(Message::Binary(b.into())).unwrap();
}

fn plain_log(name: &str) -> Vec<u8> {
    let out = tmp(name);
    let st = Command::new(env!("CARGO_BIN_EXE_hitch"))
        .args(["run", "hover", "--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let bytes = std::fs::read(&out).unwrap();
    let _ = std::fs::remove_file(out);
    bytes
}

const EPOCH: u64 = 946_684_800_000_000_000;

/// `hitch run hover --replay LOG` writes `LOG` again, byte for byte.
fn assert_replay_is_the_same(log: &std::path::Path, name: &str) {
    let again = tmp(name);
    let st = Command::new(env!("CARGO_BIN_EXE_hitch"))
        .args(["run", "hover", "--replay", log.to_str().unwrap(), "--out", again.to_str().unwrap()])
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    assert!(std::fs::read(log).unwrap() == std::fs::read(&again).unwrap(), "the replay writes the same log");
    let _ = std::fs::remove_file(again);
}

#[test]
fn a_viewer_gets_every_scene_and_state_at_the_runs_rate_and_pace_and_the_log_is_unchanged() {
    let out = tmp("a.mcap");
    let (mut child, addr) = serve_hover(&out);
    let mut ws = connect(&addr, "foxglove.sdk.v1");
    let ch = channels(&mut ws);
    for topic in ["/tf", "/scene", "/state", "/reference", "/command", "/events"] {
        assert!(ch.contains_key(topic), "{topic} advertised: {ch:?}");
    }
    subscribe(&mut ws, &[(1, ch["/scene"]), (2, ch["/state"])]);
    let (mut scene, mut state) = (Vec::new(), Vec::new());
    let mut arrivals = Vec::new();
    // Until the run ends and the server closes.
    while let Ok(m) = ws.read() {
        if let Some((sub, t, len)) = data(&m) {
            assert!(len > 0);
            if sub == 1 {
                scene.push(t);
            } else {
                state.push(t);
                arrivals.push((Instant::now(), t));
            }
        }
    }
    assert!(child.wait().unwrap().success());
    // hover: 10 s, the log at 50 Hz, the scene every 0.1 s, from t = 0 (the run waited).
    assert_eq!(scene.first(), Some(&EPOCH));
    assert_eq!(state.first(), Some(&EPOCH));
    assert!(scene.windows(2).all(|w| w[1] - w[0] == 100_000_000), "scene every 0.1 s");
    assert!(state.windows(2).all(|w| w[1] - w[0] == 20_000_000), "state every 0.02 s");
    assert!(scene.len() >= 100 && state.len() >= 500, "{} scenes, {} states", scene.len(), state.len());
    // Paced at 5× real time: 10 s of log take 2 s of wall clock (unpaced, the run takes a
    // tenth of that), less at most the start's delivery delay.
    let ((w0, t0), (w1, t1)) = (arrivals[0], arrivals[arrivals.len() - 1]);
    let due = Duration::from_nanos((t1 - t0) / 5);
    let took = w1.duration_since(w0);
    assert!(took + Duration::from_millis(100) >= due, "10 s of log in {took:?}, due in {due:?}");
    // The file: byte for byte what a run without a viewer writes.
    assert_eq!(std::fs::read(&out).unwrap(), plain_log("a_plain.mcap"));
    let _ = std::fs::remove_file(out);
}

#[test]
fn an_older_client_is_served_paused_and_resumed_and_its_leaving_mid_run_changes_nothing() {
    let out = tmp("b.mcap");
    let (mut child, addr) = serve_hover(&out);
    // Lichtblick 1.28 and ws-protocol clients offer only the older name.
    let mut ws = connect(&addr, "foxglove.websocket.v1");
    let ch = channels(&mut ws);
    subscribe(&mut ws, &[(7, ch["/state"])]);
    let mut last = 0;
    while last < EPOCH + 1_000_000_000 {
        if let Some((7, t, _)) = data(&ws.read().unwrap()) {
            last = t;
        }
    }
    // Pause: the server confirms, and the run holds.
    playback(&mut ws, false, 5.0, "p1");
    let deadline = Instant::now() + Duration::from_secs(5);
    let paused_at = loop {
        let m = ws.read().unwrap();
        if let Message::Binary(b) = &m
            && b.first() == Some(&5)
        {
            assert_eq!(b[1], 1, "status paused");
            break u64::from_le_bytes(b[2..10].try_into().unwrap());
        }
        assert!(Instant::now() < deadline, "no playback state");
    };
    // Whatever was sent before the pause took hold drains; then nothing comes for 0.5 s.
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_millis(100))).unwrap();
    }
    let quiet = Instant::now() + Duration::from_millis(600);
    let mut late = Vec::new();
    while Instant::now() < quiet {
        if let Ok(m) = ws.read()
            && let Some((7, t, _)) = data(&m)
        {
            late.push(t);
        }
    }
    assert!(
        late.iter().all(|&t| t <= paused_at + 20_000_000),
        "sent while paused: {late:?} after {paused_at}"
    );
    // Resume at full pace, read a little, then leave mid-run.
    playback(&mut ws, true, 100.0, "p2");
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    }
    let mut more = 0;
    while more < 10 {
        if data(&ws.read().unwrap()).is_some() {
            more += 1;
        }
    }
    drop(ws);
    assert!(child.wait().unwrap().success(), "the run goes on without its viewer");
    assert_eq!(std::fs::read(&out).unwrap(), plain_log("b_plain.mcap"));
    let _ = std::fs::remove_file(out);
}

#[test]
fn a_port_in_use_and_live_without_a_log_exit_2_with_the_reason() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let addr = format!("127.0.0.1:{port}");
    let o = Command::new(env!("CARGO_BIN_EXE_hitch"))
        .args(["run", "hover", "--live", &addr, "--no-log"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--no-log"));
    let out = tmp("c.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_hitch"))
        .args(["run", "hover", "--live", &addr, "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&addr) && err.contains("cannot listen"), "{err}");
    for (speed, why) in [("0", "(0, 1000]"), ("fast", "max")] {
        let o = Command::new(env!("CARGO_BIN_EXE_hitch"))
            .args(["run", "hover", "--live", "127.0.0.1:0", "--speed", speed, "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(why));
    }
    let _ = std::fs::remove_file(out);
}

/// A message-data frame's payload as JSON.
fn json_of(m: &Message) -> Option<serde_json::Value> {
    let Message::Binary(b) = m else { return None };
    (b.first() == Some(&1) && b.len() > 13).then(|| serde_json::from_slice(&b[13..]).unwrap())
}

fn publish(ws: &mut Ws, channel: u32, payload: &[u8]) {
    let mut b = vec![1u8];
    b.extend_from_slice(&channel.to_le_bytes());
    b.extend_from_slice(payload);
    // The run may have ended (the server gone) while this was on its way.
    let _ = ws.send(Message::Binary(b.into()));
}

#[test]
fn a_teleop_twist_moves_the_setpoint_bad_commands_are_refused_a_stale_one_holds_and_the_replay_is_the_same_log()
 {
    let out = tmp("d.mcap");
    let (mut child, addr) = serve_hover(&out);
    let mut ws = connect(&addr, "foxglove.sdk.v1");
    let ch = channels(&mut ws);
    subscribe(&mut ws, &[(3, ch["/reference"]), (4, ch["/events"])]);
    // The Teleop panel's channel: geometry_msgs/Twist in JSON.
    let adv = serde_json::json!({"op": "advertise", "channels": [
        {"id": 9, "topic": "/cmd_vel", "encoding": "json", "schemaName": "geometry_msgs/Twist"}]});
    ws.send(Message::Text(adv.to_string().into())).unwrap();
    let (mut refs, mut inputs, mut holds, mut warnings) = (Vec::new(), Vec::new(), Vec::new(), 0);
    let mut sent = 0;
    let mut read = |m: &Message, refs: &mut Vec<(f64, f64)>, inputs: &mut Vec<f64>, holds: &mut Vec<f64>| {
        if let Message::Text(t) = m
            && t.contains("\"status\"")
            && t.contains("refused")
        {
            warnings += 1;
        }
        if let (Some((sub, _, _)), Some(v)) = (data(m), json_of(m)) {
            match sub {
                3 => refs.push((v["t"].as_f64().unwrap(), v["v"][0].as_f64().unwrap())),
                _ if v["kind"] == "operator_input" => inputs.push(v["t"].as_f64().unwrap()),
                _ if v["kind"] == "operator_hold" => holds.push(v["t"].as_f64().unwrap()),
                _ => {}
            }
        }
    };
    while let Ok(m) = ws.read() {
        read(&m, &mut refs, &mut inputs, &mut holds);
        let t = refs.last().map_or(0.0, |r| r.0);
        // From 1 s of the run, a command at every reference message the viewer sees, for 1 s
        // of the run; a malformed, a not-a-number and an oversized one in the middle.
        if (1.0..2.0).contains(&t) && sent < 200 {
            publish(
                &mut ws,
                9,
                br#"{"linear": {"x": 0.4, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}"#,
            );
            sent += 1;
            if sent == 10 {
                publish(&mut ws, 9, b"{\"linear\": ");
                publish(&mut ws, 9, br#"{"linear": {"x": NaN}}"#);
                publish(&mut ws, 9, &vec![b' '; 5000]);
            }
        }
    }
    assert!(child.wait().unwrap().success(), "the run went on through the bad commands");
    assert_eq!(warnings, 3, "each bad command refused with a warning");
    assert!(!inputs.is_empty());
    let (first, last) = (inputs[0], inputs[inputs.len() - 1]);
    // The setpoint moves at the commanded 0.4 m/s from the control update that took the first
    // command (the next /reference logged at 50 Hz shows it) ...
    let moving: Vec<_> = refs.iter().filter(|(t, _)| *t > first + 0.02 && *t <= last).collect();
    assert!(!moving.is_empty() && moving.iter().all(|(_, v)| *v == 0.4), "{moving:?}");
    assert!(refs.iter().filter(|(t, _)| *t < first).all(|(_, v)| *v == 0.0));
    // ... and holds once no command came for the 0.5 s timeout.
    assert_eq!(holds.len(), 1);
    assert!(
        (holds[0] - (last + 0.5)).abs() <= 0.01 + 1e-9,
        "hold at {} after the last command at {last}",
        holds[0]
    );
    assert!(refs.iter().filter(|(t, _)| *t > holds[0]).all(|(_, v)| *v == 0.0));
    // The session replayed from its log: the same bytes.
    assert_replay_is_the_same(&out, "d_replay.mcap");
    let _ = std::fs::remove_file(out);
}

#[test]
fn a_person_at_the_haptic_masters_handle_flies_the_contact_tool_onto_the_plate() {
    // contact_stationary, 6 s of it: the plate's face 0.5 m ahead of the tip. The script stays
    // off while a person holds the handle; the Teleop twist asks 0.3 m/s toward the plate.
    let text = hitch_validation::scenarios::shipped("contact_stationary").unwrap().to_string();
    let file = tmp("contact.toml");
    let short = text
        .lines()
        .map(|l| if l.starts_with("duration") { "duration = 6.0" } else { l })
        .collect::<Vec<_>>();
    std::fs::write(&file, short.join("\n")).unwrap();
    let fly = |push: bool| -> serde_json::Value {
        let out = tmp(if push { "contact_push.mcap" } else { "contact_still.mcap" });
        let (mut child, addr) = serve(&[
            "run",
            file.to_str().unwrap(),
            "--live",
            "127.0.0.1:0",
            "--live-wait",
            "--speed",
            "4",
            "--out",
            out.to_str().unwrap(),
        ]);
        let mut ws = connect(&addr, "foxglove.websocket.v1");
        let ch = channels(&mut ws);
        subscribe(&mut ws, &[(1, ch["/state"]), (2, ch["/metrics"])]);
        let adv = serde_json::json!({"op": "advertise", "channels": [
            {"id": 5, "topic": "/cmd_vel", "encoding": "json", "schemaName": "geometry_msgs/Twist"}]});
        ws.send(Message::Text(adv.to_string().into())).unwrap();
        let mut metrics = serde_json::Value::Null;
        while let Ok(m) = ws.read() {
            match (data(&m), json_of(&m)) {
                (Some((1, t, _)), _) if push && t >= EPOCH + 200_000_000 => publish(
                    &mut ws,
                    5,
                    br#"{"linear": {"x": 0.3, "y": 0.0, "z": 0.0}, "angular": {"z": 0.0}}"#,
                ),
                (Some((2, _, _)), Some(v)) => metrics = v,
                _ => {}
            }
        }
        assert!(child.wait().unwrap().success());
        let _ = std::fs::remove_file(out);
        metrics
    };
    let pushed = fly(true);
    // The tool reaches the plate (0.5 m at 0.3 m/s: from about 2 s) and stays on it a while
    // (a hand that keeps asking 0.3 m/s into the plate bounces on it: the controller reads the
    // held handle as a press of K_f^f v / K_p^f = 4 N).
    assert!(pushed["touchdowns"].as_f64().unwrap() >= 1.0, "{pushed}");
    assert!(pushed["contact_time_s"].as_f64().unwrap() > 0.3, "{pushed}");
    // Nobody at the handle: the tool hovers where it started.
    let still = fly(false);
    assert_eq!(still["touchdowns"], 0.0, "{still}");
    let _ = std::fs::remove_file(file);
}

#[test]
fn a_gain_set_from_the_viewer_is_applied_an_out_of_range_one_refused_by_name_and_the_replay_is_the_same_log()
{
    let out = tmp("e.mcap");
    let (mut child, addr) = serve_hover(&out);
    let mut ws = connect(&addr, "foxglove.sdk.v1");
    let ch = channels(&mut ws);
    subscribe(&mut ws, &[(4, ch["/events"]), (5, ch["/state"])]);
    let send = |ws: &mut Ws, v: serde_json::Value| ws.send(Message::Text(v.to_string().into())).unwrap();
    let (mut got, mut set_answers, mut warnings, mut events) = (None, Vec::new(), Vec::new(), Vec::new());
    let mut stage = 0;
    while let Ok(m) = ws.read() {
        if let Message::Text(t) = &m {
            let v: serde_json::Value = serde_json::from_str(t).unwrap();
            match v["op"].as_str() {
                Some("parameterValues") if v["id"] == "g1" => got = Some(v["parameters"].clone()),
                Some("parameterValues") if v["id"] == "s1" || v["id"] == "s2" => set_answers.push(v.clone()),
                Some("status") => warnings.push(v["message"].as_str().unwrap_or("").to_string()),
                _ => {}
            }
        }
        if let (Some((4, _, _)), Some(v)) = (data(&m), json_of(&m))
            && v["kind"].as_str().is_some_and(|k| k.starts_with("parameter"))
        {
            events.push(v);
        }
        let t = data(&m).filter(|d| d.0 == 5).map(|d| d.1 - EPOCH);
        if stage == 0 && t.is_some_and(|t| t >= 500_000_000) {
            send(&mut ws, serde_json::json!({"op": "getParameters", "parameterNames": [], "id": "g1"}));
            send(
                &mut ws,
                serde_json::json!({"op": "setParameters", "id": "s1",
                "parameters": [{"name": "controller.kp[2]", "value": -1.0}]}),
            );
            send(
                &mut ws,
                serde_json::json!({"op": "setParameters", "id": "s2",
                "parameters": [{"name": "controller.kp[2]", "value": 9.5}]}),
            );
            stage = 1;
        }
    }
    assert!(child.wait().unwrap().success());
    // The controller's gains, as the file names them (SE(3)'s medium_quad: k_p,z = 8).
    let got = got.expect("the parameters");
    let kpz =
        got.as_array().unwrap().iter().find(|p| p["name"] == "controller.kp[2]").expect("controller.kp[2]");
    assert_eq!(kpz["value"], 8.0);
    assert_eq!(got.as_array().unwrap().len(), 12, "kp, kv, kr, kw per axis: {got}");
    // The out-of-range gain refused by name, the valid one applied, both answered.
    assert!(
        warnings.iter().any(|w| w.contains("controller.kp[2]") && w.contains("-1") && w.contains(">= 0")),
        "{warnings:?}"
    );
    assert_eq!(set_answers.len(), 2, "{set_answers:?}");
    let applied: Vec<_> =
        set_answers.iter().flat_map(|a| a["parameters"].as_array().unwrap().clone()).collect();
    assert_eq!(applied.len(), 1);
    assert_eq!(
        (applied[0]["name"].as_str(), applied[0]["value"].as_f64()),
        (Some("controller.kp[2]"), Some(9.5))
    );
    let kinds: Vec<&str> = events.iter().map(|e| e["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["parameter_refused", "parameter_set"]);
    // The session replayed from its log: the same bytes.
    assert_replay_is_the_same(&out, "e_replay.mcap");
    let _ = std::fs::remove_file(out);
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_a_run_held_for_its_viewer_with_a_valid_log() {
    let out = tmp("f.mcap");
    // Held at its start: no viewer comes.
    let (mut child, _addr) = serve_hover(&out);
    std::thread::sleep(Duration::from_millis(300));
    let st = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(st.success());
    let deadline = Instant::now() + Duration::from_secs(10);
    let code = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s.code();
        }
        assert!(Instant::now() < deadline, "the held run did not stop on Ctrl-C");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(code, Some(130));
    // A whole MCAP file: the magic at both ends.
    let bytes = std::fs::read(&out).unwrap();
    let magic = b"\x89MCAP0\r\n";
    assert!(bytes.starts_with(magic) && bytes.ends_with(magic), "{} bytes", bytes.len());
    let _ = std::fs::remove_file(out);
}
