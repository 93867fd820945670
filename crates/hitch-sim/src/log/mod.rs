//! MCAP logs that Foxglove and the official MCAP readers open.
//!
//! Topics (all JSON-encoded; Foxglove's well-known schemas where one fits):
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransform` | `world` → `base_link` (true pose) |
//! | `/pose` | `foxglove.PoseInFrame` | true vehicle pose in `world` |
//! | `/reference/pose` | `foxglove.PoseInFrame` | reference position and the flatness attitude |
//! | `/scene` | `foxglove.SceneUpdate` | 3-D view: vehicle body and arms, thrust arrow, reference path |
//! | `/state` | `hitch.RigidBodyState` | true `p_w, v_w, q_wb, w_b`, roll/pitch/yaw |
//! | `/estimate` | `hitch.RigidBodyState` | the controller's state estimate (when an estimator runs) |
//! | `/reference` | `hitch.FlatReference` | position to snap, yaw and derivatives |
//! | `/command` | `hitch.VehicleCommand` | the stack's output command |
//! | `/environment` | `hitch.Environment` | wind and external wrench |
//! | `/metrics` | `hitch.Metrics` | final metrics of the run |
//! | `/controller` | `hitch.ControllerDiagnostics` | the controller's named signals, faults and the command of every upper layer |
//! | `/events` | `hitch.Event` | start, plant events (with payload), controller faults, estimator health, divergence, interruption, end |
//!
//! Probes ([`crate::probe`]) add channels of their own and entities to `/scene`.
//!
//! The writer finishes the file (summary and footer) when dropped, so a run that diverges,
//! returns an error or unwinds from a panic still leaves a valid file; Ctrl-C is turned into a
//! clean stop by the harness's interrupt flag.

pub mod scene;
pub mod schema;

use crate::SimError;
use hitch_core::flatness::flat_attitude;
use hitch_core::{Environment, FlatReference, RigidBodyState, VehicleCommand};
use mcap::records::MessageHeader;
use nalgebra::{UnitQuaternion, Vector3};
use schema::*;
use serde::Serialize;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Channel ids of a run log.
#[derive(Debug, Clone, Copy)]
struct Channels {
    tf: u16,
    pose: u16,
    ref_pose: u16,
    scene: u16,
    state: u16,
    estimate: u16,
    reference: u16,
    command: u16,
    environment: u16,
    metrics: u16,
    events: u16,
    controller: u16,
}

/// One sample of a run, as [`McapLog::log_step`] writes it.
#[derive(Debug, Clone, Copy)]
pub struct LogSample<'a> {
    /// Time (s).
    pub t: f64,
    /// True state.
    pub x: &'a RigidBodyState,
    /// The controller's estimate, when an estimator runs.
    pub estimate: Option<&'a RigidBodyState>,
    /// The vehicle's flat reference, when the reference gives one.
    pub reference: Option<&'a FlatReference>,
    /// Last command.
    pub command: Option<&'a VehicleCommand>,
    /// Environment.
    pub env: &'a Environment,
    /// Specific force along body z (m/s²), for the thrust arrow.
    pub thrust_acc: f64,
}

/// An MCAP log of one run; see the module docs for the topics.
pub struct McapLog {
    w: mcap::Writer<BufWriter<File>>,
    ch: Channels,
    seq: u32,
    vehicle_size: f64,
}

impl std::fmt::Debug for McapLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLog").field("messages", &self.seq).finish()
    }
}

fn stamp(t: f64) -> Value {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}
fn v3(v: &Vector3<f64>) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}
fn q4(q: &UnitQuaternion<f64>) -> Value {
    json!({"x": q.i, "y": q.j, "z": q.k, "w": q.w})
}
fn arr3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}
fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

/// JSON form of a rigid-body state (`/state`, `/estimate`).
#[derive(Serialize)]
struct StateMsg {
    t: f64,
    p_w: [f64; 3],
    v_w: [f64; 3],
    q_wb_xyzw: [f64; 4],
    w_b: [f64; 3],
    roll_pitch_yaw_deg: [f64; 3],
}

impl StateMsg {
    fn new(t: f64, x: &RigidBodyState) -> Self {
        let (r, p, y) = x.q_wb.euler_angles();
        Self {
            t,
            p_w: arr3(&x.p_w),
            v_w: arr3(&x.v_w),
            q_wb_xyzw: [x.q_wb.i, x.q_wb.j, x.q_wb.k, x.q_wb.w],
            w_b: arr3(&x.w_b),
            roll_pitch_yaw_deg: [r.to_degrees(), p.to_degrees(), y.to_degrees()],
        }
    }
}

fn command_json(t: f64, c: &VehicleCommand) -> Value {
    match c {
        VehicleCommand::Acceleration(a) => {
            json!({"t": t, "level": c.level(), "a_w": arr3(&a.a_w), "yaw": a.yaw, "yaw_rate": a.yaw_rate})
        }
        VehicleCommand::AttitudeThrust(a) => {
            json!({"t": t, "level": c.level(), "q_wb_xyzw": [a.q_wb.i, a.q_wb.j, a.q_wb.k, a.q_wb.w], "thrust": a.thrust, "w_ff_b": arr3(&a.w_ff_b)})
        }
        VehicleCommand::RatesThrust(a) => {
            json!({"t": t, "level": c.level(), "w_b": arr3(&a.w_b), "thrust": a.thrust})
        }
        VehicleCommand::ThrustTorque(a) => {
            json!({"t": t, "level": c.level(), "thrust": a.thrust, "torque_b": arr3(&a.torque_b)})
        }
        VehicleCommand::RotorThrusts(f) => json!({"t": t, "level": c.level(), "rotor_thrusts": f.as_slice()}),
        #[allow(unreachable_patterns)]
        _ => json!({"t": t, "level": c.level()}),
    }
}

impl McapLog {
    /// Create the file and register the schemas and channels. `vehicle_size` (m) scales the 3-D
    /// view (the arm length is a good value).
    pub fn create(path: &Path, vehicle_size: f64) -> Result<Self, SimError> {
        let file = File::create(path).map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
        // zstd chunks with the `zstd` feature, uncompressed otherwise (see the manifest).
        #[cfg(feature = "zstd")]
        let compression = Some(mcap::Compression::Zstd);
        #[cfg(not(feature = "zstd"))]
        let compression = None;
        let opts = mcap::WriteOptions::new().compression(compression).profile("").library("hitch");
        let mut w = opts.create(BufWriter::new(file)).map_err(mcap_err)?;
        let none = BTreeMap::new();
        let mut add = |schema_name: &str, schema: &str, topic: &str| -> Result<u16, SimError> {
            let sid = w.add_schema(schema_name, "jsonschema", schema.as_bytes()).map_err(mcap_err)?;
            w.add_channel(sid, topic, "json", &none).map_err(mcap_err)
        };
        let state_schema = schema_object(
            "hitch.RigidBodyState",
            &[
                ("t", NUM),
                ("p_w", ARR3),
                ("v_w", ARR3),
                ("q_wb_xyzw", ARR4),
                ("w_b", ARR3),
                ("roll_pitch_yaw_deg", ARR3),
            ],
        );
        let pif = schema_pose_in_frame();
        let ch = Channels {
            tf: add("foxglove.FrameTransform", &schema_frame_transform(), "/tf")?,
            pose: add("foxglove.PoseInFrame", &pif, "/pose")?,
            ref_pose: add("foxglove.PoseInFrame", &pif, "/reference/pose")?,
            scene: add("foxglove.SceneUpdate", &schema_scene_update(), "/scene")?,
            state: add("hitch.RigidBodyState", &state_schema, "/state")?,
            estimate: add("hitch.RigidBodyState", &state_schema, "/estimate")?,
            reference: add(
                "hitch.FlatReference",
                &schema_object(
                    "hitch.FlatReference",
                    &[
                        ("t", NUM),
                        ("p", ARR3),
                        ("v", ARR3),
                        ("a", ARR3),
                        ("j", ARR3),
                        ("s", ARR3),
                        ("yaw", NUM),
                        ("yaw_rate", NUM),
                        ("yaw_acc", NUM),
                    ],
                ),
                "/reference",
            )?,
            command: add(
                "hitch.VehicleCommand",
                &schema_object("hitch.VehicleCommand", &[("t", NUM), ("level", STR)]),
                "/command",
            )?,
            environment: add(
                "hitch.Environment",
                &schema_object(
                    "hitch.Environment",
                    &[
                        ("t", NUM),
                        ("wind_w", ARR3),
                        ("ext_force_w", ARR3),
                        ("ext_torque_b", ARR3),
                        ("gravity", NUM),
                    ],
                ),
                "/environment",
            )?,
            metrics: add(
                "hitch.Metrics",
                r#"{"title":"hitch.Metrics","type":"object","additionalProperties":{"type":"number"}}"#,
                "/metrics",
            )?,
            events: add(
                "hitch.Event",
                &schema_object(
                    "hitch.Event",
                    &[("t", NUM), ("kind", STR), ("detail", STR), ("payload", NUM_MAP)],
                ),
                "/events",
            )?,
            controller: add(
                "hitch.ControllerDiagnostics",
                &schema_object(
                    "hitch.ControllerDiagnostics",
                    &[
                        ("t", NUM),
                        ("values", NUM_MAP),
                        (
                            "faults",
                            r#"{"type":"array","items":{"type":"object","properties":{"kind":{"type":"string"},"detail":{"type":"string"}}}}"#,
                        ),
                        (
                            "commands",
                            r#"{"type":"array","items":{"type":"object","properties":{"t":{"type":"number"},"level":{"type":"string"}}}}"#,
                        ),
                    ],
                ),
                "/controller",
            )?,
        };
        Ok(Self { w, ch, seq: 0, vehicle_size })
    }

    fn write(&mut self, channel: u16, t: f64, data: &[u8]) -> Result<(), SimError> {
        let ns = (t.max(0.0) * 1e9).round() as u64;
        self.seq += 1;
        let header =
            MessageHeader { channel_id: channel, sequence: self.seq, log_time: ns, publish_time: ns };
        self.w.write_to_known_channel(&header, data).map_err(mcap_err)
    }

    fn write_json<T: Serialize>(&mut self, channel: u16, t: f64, msg: &T) -> Result<(), SimError> {
        let bytes = serde_json::to_vec(msg).map_err(|e| SimError::Log(e.to_string()))?;
        self.write(channel, t, &bytes)
    }

    /// Register a JSON channel on `topic` whose schema is an object titled `title` with the
    /// given `(name, schema)` properties; returns its id.
    pub fn add_json_channel(
        &mut self,
        topic: &str,
        title: &str,
        properties: &[(&str, &str)],
    ) -> Result<u16, SimError> {
        let schema = schema_object(title, properties);
        let sid = self.w.add_schema(title, "jsonschema", schema.as_bytes()).map_err(mcap_err)?;
        self.w.add_channel(sid, topic, "json", &BTreeMap::new()).map_err(mcap_err)
    }

    /// Write `msg` as JSON on a channel registered with [`McapLog::add_json_channel`].
    pub fn write_json_on<T: Serialize>(&mut self, channel: u16, t: f64, msg: &T) -> Result<(), SimError> {
        self.write_json(channel, t, msg)
    }

    /// Write scene entities (see [`scene::Entity`]) on `/scene`.
    pub fn scene_entities(&mut self, t: f64, entities: Vec<Value>) -> Result<(), SimError> {
        self.write_json(self.ch.scene, t, &json!({"deletions": [], "entities": entities}))
    }

    /// Log the controller's diagnostics on `/controller`.
    pub fn controller(&mut self, t: f64, d: &hitch_core::Diagnostics) -> Result<(), SimError> {
        let values: serde_json::Map<String, Value> = d
            .values
            .iter()
            .map(|(k, v)| (k.to_string(), if v.is_finite() { json!(v) } else { Value::Null }))
            .collect();
        let faults: Vec<Value> =
            d.faults.iter().map(|f| json!({"kind": f.kind, "detail": f.detail})).collect();
        let commands: Vec<Value> = d.commands.iter().map(|c| command_json(t, c)).collect();
        self.write_json(
            self.ch.controller,
            t,
            &json!({"t": t, "values": values, "faults": faults, "commands": commands}),
        )
    }

    /// Log one sample of the run (every log period).
    pub fn log_step(&mut self, s: &LogSample<'_>) -> Result<(), SimError> {
        let LogSample { t, x, estimate, reference: r, command: cmd, env, thrust_acc } = *s;
        let ts = stamp(t);
        let tf = json!({"timestamp": ts, "parent_frame_id": "world", "child_frame_id": "base_link", "translation": v3(&x.p_w), "rotation": q4(&x.q_wb)});
        self.write_json(self.ch.tf, t, &tf)?;
        let pose = json!({"timestamp": ts, "frame_id": "world", "pose": {"position": v3(&x.p_w), "orientation": q4(&x.q_wb)}});
        self.write_json(self.ch.pose, t, &pose)?;
        if let Some(r) = r {
            let q_ref = flat_attitude(r, env.gravity)
                .map(|f| f.q_wb)
                .unwrap_or_else(|_| UnitQuaternion::from_euler_angles(0.0, 0.0, r.yaw));
            let rp = json!({"timestamp": ts, "frame_id": "world", "pose": {"position": v3(&r.p), "orientation": q4(&q_ref)}});
            self.write_json(self.ch.ref_pose, t, &rp)?;
        }
        self.write_json(self.ch.scene, t, &self.vehicle_scene(t, x, thrust_acc))?;
        self.write_json(self.ch.state, t, &StateMsg::new(t, x))?;
        if let Some(e) = estimate {
            self.write_json(self.ch.estimate, t, &StateMsg::new(t, e))?;
        }
        if let Some(r) = r {
            let rj = json!({"t": t, "p": arr3(&r.p), "v": arr3(&r.v), "a": arr3(&r.a), "j": arr3(&r.j), "s": arr3(&r.s), "yaw": r.yaw, "yaw_rate": r.yaw_rate, "yaw_acc": r.yaw_acc});
            self.write_json(self.ch.reference, t, &rj)?;
        }
        if let Some(c) = cmd {
            self.write_json(self.ch.command, t, &command_json(t, c))?;
        }
        let ej = json!({"t": t, "wind_w": arr3(&env.wind_w), "ext_force_w": arr3(&env.ext.force), "ext_torque_b": arr3(&env.ext.torque), "gravity": env.gravity});
        self.write_json(self.ch.environment, t, &ej)
    }

    fn vehicle_scene(&self, t: f64, x: &RigidBodyState, thrust_acc: f64) -> Value {
        let s = self.vehicle_size;
        let pose = json!({"position": v3(&x.p_w), "orientation": q4(&x.q_wb)});
        let zero = json!({"sec": 0, "nsec": 0});
        let d = s * std::f64::consts::FRAC_1_SQRT_2;
        let arms: Vec<Value> = [(d, d), (-d, -d), (d, -d), (-d, d)]
            .iter()
            .map(|(a, b)| json!({"x": a, "y": b, "z": 0.0}))
            .collect();
        // Thrust arrow along +z_b: rotate the x-pointing arrow by −90° about y.
        let up = x.q_wb * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2);
        json!({"deletions": [], "entities": [{
            "timestamp": stamp(t), "frame_id": "world", "id": "vehicle", "lifetime": zero, "frame_locked": false,
            "metadata": [],
            "cubes": [{"pose": pose, "size": {"x": 0.6 * s, "y": 0.6 * s, "z": 0.25 * s}, "color": color(0.2, 0.4, 0.9, 1.0)}],
            "lines": [{"type": 2, "pose": pose, "thickness": 0.08 * s, "scale_invariant": false, "points": arms, "color": color(0.1, 0.1, 0.1, 1.0), "colors": [], "indices": []}],
            "arrows": [{"pose": {"position": v3(&x.p_w), "orientation": q4(&up)}, "shaft_length": s * (0.2 + 0.05 * thrust_acc.max(0.0)), "shaft_diameter": 0.05 * s, "head_length": 0.15 * s, "head_diameter": 0.12 * s, "color": color(0.9, 0.3, 0.1, 1.0)}],
            "spheres": [], "cylinders": [], "triangles": [], "texts": [], "models": []
        }]})
    }

    /// Log the reference path once (a line strip that stays for the whole run).
    pub fn log_path(&mut self, t: f64, points: &[Vector3<f64>]) -> Result<(), SimError> {
        let zero = json!({"sec": 0, "nsec": 0});
        let pts: Vec<Value> = points.iter().map(v3).collect();
        let id = json!({"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}});
        let msg = json!({"deletions": [], "entities": [{
            "timestamp": stamp(t), "frame_id": "world", "id": "reference_path", "lifetime": zero, "frame_locked": false, "metadata": [],
            "lines": [{"type": 0, "pose": id, "thickness": 2.0, "scale_invariant": true, "points": pts, "color": color(0.1, 0.8, 0.2, 1.0), "colors": [], "indices": []}],
            "cubes": [], "arrows": [], "spheres": [], "cylinders": [], "triangles": [], "texts": [], "models": []
        }]});
        self.write_json(self.ch.scene, t, &msg)
    }

    /// Log an event.
    pub fn event(&mut self, t: f64, kind: &str, detail: &str) -> Result<(), SimError> {
        self.event_with(t, kind, detail, &[])
    }

    /// Log an event with named payload values.
    pub fn event_with(
        &mut self,
        t: f64,
        kind: &str,
        detail: &str,
        payload: &[(&str, f64)],
    ) -> Result<(), SimError> {
        let p: serde_json::Map<String, Value> = payload
            .iter()
            .map(|(k, v)| (k.to_string(), if v.is_finite() { json!(v) } else { Value::Null }))
            .collect();
        self.write_json(self.ch.events, t, &json!({"t": t, "kind": kind, "detail": detail, "payload": p}))
    }

    /// Log the final metrics (NaN values are written as null).
    pub fn metrics(&mut self, t: f64, m: &crate::metrics::Metrics) -> Result<(), SimError> {
        let obj: serde_json::Map<String, Value> =
            m.0.iter()
                .map(|(k, v)| (k.clone(), if v.is_finite() { json!(v) } else { Value::Null }))
                .collect();
        self.write_json(self.ch.metrics, t, &Value::Object(obj))
    }

    /// Write the summary and footer and close the file.
    pub fn finish(mut self) -> Result<(), SimError> {
        self.w.finish().map_err(mcap_err)?;
        Ok(())
    }
}

fn mcap_err(e: mcap::McapError) -> SimError {
    SimError::Log(e.to_string())
}
