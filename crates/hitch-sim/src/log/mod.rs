//! MCAP logs that Foxglove and the official MCAP readers open.
//!
//! Topics. The 3-D view uses Foxglove's own message types, protobuf-encoded through the
//! Foxglove SDK (`foxglove` crate), so every such channel carries Foxglove's complete schema;
//! hitch's own signals are JSON with JSON schemas (plot them with `/state.p_w[0]`):
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransform` (protobuf) | `world` → `base_link` (true pose) |
//! | `/reference/pose` | `foxglove.PoseInFrame` (protobuf) | reference position and the flatness attitude |
//! | `/scene` | `foxglove.SceneUpdate` (protobuf) | 3-D view every [`SCENE_PERIOD`]: vehicle body, arms and thrust arrow (locked to `base_link`, so it moves at the `/tf` rate), the planned reference path, probes' entities |
//! | `/state` | `hitch.RigidBodyState` | true `p_w, v_w, q_wb, w_b`, roll/pitch/yaw |
//! | `/estimate` | `hitch.RigidBodyState` | the controller's state estimate (only when an estimator runs) |
//! | `/estimator` | `hitch.EstimatorStatus` | the estimator's σ of position, velocity and attitude error, the NEES of its estimate against the truth, and its named values (fused and rejected measurements, biases); only when an estimator runs |
//! | `/reference` | `hitch.FlatReference` | position to snap, yaw and derivatives |
//! | `/command` | `hitch.VehicleCommand` | the stack's output command |
//! | `/environment` | `hitch.Environment` | wind and external wrench |
//! | `/attachment` | `hitch.AttachmentWrench` | the wrench the plant's attachment applies to the vehicle: force (world) and torque (body) of a tether, a cable, a tool ([`hitch_core::Plant::attachment_wrench`]); absent for a plant with nothing attached |
//! | `/metrics` | `hitch.Metrics` | final metrics of the run |
//! | `/controller` | `hitch.ControllerDiagnostics` | the controller's named signals, faults and the command of every upper layer |
//! | `/events` | `hitch.Event` | start, plant events (with payload), controller faults, estimator health, divergence, interruption, end |
//!
//! Probes ([`crate::probe`]) add channels of their own and entities to `/scene`. A family that
//! runs its own loop writes what fits it: the cooperative family's log has the payload as
//! `base_link` (`/state`, `/reference`), a frame per vehicle (`vehicle_0`, …; written with
//! [`McapLog::transform`]), the payload, cables and vehicles in `/scene` (no vehicle drawn at
//! `base_link`: [`McapLog::without_vehicle`]), and every vehicle's state, command and cable in
//! its `/cooperative` channel instead of one `/command`.
//!
//! Every `/scene` message is complete (vehicle, path and the latest entity of every id): a viewer
//! that seeks shows only the latest message of a topic, and still sees the whole scene.
//!
//! Log and message times are the simulation time after [`LOG_EPOCH_NS`] (2000-01-01 UTC), so
//! viewers show a plausible date and the same run writes the same bytes.
//!
//! The writer finishes the file (summary and footer) when dropped, so a run that diverges,
//! returns an error or unwinds from a panic still leaves a valid file; Ctrl-C is turned into a
//! clean stop by the harness's interrupt flag.

pub mod live;
mod messages;
pub mod scene;
pub mod schema;

use crate::SimError;
use foxglove::Encode;
use foxglove::messages as fg;
use hitch_core::flatness::flat_attitude;
use hitch_core::{Environment, FlatReference, RigidBodyState, VehicleCommand};
use mcap::records::MessageHeader;
use messages::*;
use nalgebra::{UnitQuaternion, Vector3};
use scene::{Color, pose, quat, stamp, vec3};
use schema::*;
use serde::Serialize;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Where log time starts: 2000-01-01T00:00:00Z, in nanoseconds since the Unix epoch.
pub const LOG_EPOCH_NS: u64 = 946_684_800_000_000_000;

/// Period of the `/scene` messages (s): 10 Hz. The vehicle is drawn locked to its `/tf` frame,
/// so it moves at the log rate between scene messages.
pub const SCENE_PERIOD: f64 = 0.1;

/// Most points of the reference path drawn in the scene (it is re-sent with every `/scene`
/// message).
pub const PATH_POINTS: usize = 100;

/// Channel ids of a run log.
#[derive(Debug, Clone, Copy)]
struct Channels {
    tf: u16,
    ref_pose: u16,
    scene: u16,
    state: u16,
    estimate: Option<u16>,
    estimator: Option<u16>,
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
    buf: Vec<u8>,
    path: Option<fg::SceneEntity>,
    /// The latest entity of each id from probes.
    pending: Vec<fg::SceneEntity>,
    next_scene: f64,
    /// `/attachment`, registered with its first message (plants with nothing attached have none).
    attachment: Option<u16>,
    /// Whether `/scene` draws the vehicle at `base_link` ([`McapLog::without_vehicle`]).
    draw_vehicle: bool,
    /// Every channel registered, for a live sink attached later.
    channels: Vec<live::LiveChannel>,
    /// The live mirror, if one is attached ([`McapLog::attach_live`]).
    live: Option<Box<dyn live::LiveSink>>,
}

impl std::fmt::Debug for McapLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLog").field("messages", &self.seq).finish()
    }
}

impl McapLog {
    /// Create the file and register the schemas and channels. `vehicle_size` (m) scales the 3-D
    /// view (the arm length is a good value); `estimate`: declare `/estimate` (an estimator runs).
    pub fn create(path: &Path, vehicle_size: f64, estimate: bool) -> Result<Self, SimError> {
        let file = File::create(path).map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
        // zstd chunks with the `zstd` feature, uncompressed otherwise (see the manifest).
        #[cfg(feature = "zstd")]
        let compression = Some(mcap::Compression::Zstd);
        #[cfg(not(feature = "zstd"))]
        let compression = None;
        let opts = mcap::WriteOptions::new().compression(compression).profile("").library("hitch");
        let mut w = opts.create(BufWriter::with_capacity(1 << 20, file)).map_err(mcap_err)?;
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
        let mut channels = Vec::new();
        let ch = Channels {
            tf: proto_channel::<fg::FrameTransform>(&mut w, &mut channels, "/tf")?,
            ref_pose: proto_channel::<fg::PoseInFrame>(&mut w, &mut channels, "/reference/pose")?,
            scene: proto_channel::<fg::SceneUpdate>(&mut w, &mut channels, "/scene")?,
            state: json_channel(&mut w, &mut channels, "hitch.RigidBodyState", &state_schema, "/state")?,
            estimate: if estimate {
                Some(json_channel(&mut w, &mut channels, "hitch.RigidBodyState", &state_schema, "/estimate")?)
            } else {
                None
            },
            estimator: if estimate {
                let schema = schema_object(
                    "hitch.EstimatorStatus",
                    &[
                        ("t", NUM),
                        ("std_p_w", ARR3),
                        ("std_v_w", ARR3),
                        ("std_att_b", ARR3),
                        ("nees", NUM),
                        ("values", NUM_MAP),
                    ],
                );
                Some(json_channel(&mut w, &mut channels, "hitch.EstimatorStatus", &schema, "/estimator")?)
            } else {
                None
            },
            reference: json_channel(
                &mut w,
                &mut channels,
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
            command: json_channel(
                &mut w,
                &mut channels,
                "hitch.VehicleCommand",
                &schema_object("hitch.VehicleCommand", &[("t", NUM), ("level", STR)]),
                "/command",
            )?,
            environment: json_channel(
                &mut w,
                &mut channels,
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
            metrics: json_channel(
                &mut w,
                &mut channels,
                "hitch.Metrics",
                r#"{"title":"hitch.Metrics","type":"object","additionalProperties":{"type":"number"}}"#,
                "/metrics",
            )?,
            events: json_channel(
                &mut w,
                &mut channels,
                "hitch.Event",
                &schema_object(
                    "hitch.Event",
                    &[("t", NUM), ("kind", STR), ("detail", STR), ("payload", NUM_MAP)],
                ),
                "/events",
            )?,
            controller: json_channel(
                &mut w,
                &mut channels,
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
        Ok(Self {
            w,
            ch,
            seq: 0,
            vehicle_size,
            buf: Vec::with_capacity(1024),
            path: None,
            pending: Vec::new(),
            next_scene: 0.0,
            attachment: None,
            draw_vehicle: true,
            channels,
            live: None,
        })
    }

    /// Mirror the log to `sink` from now on: every channel registered so far at once, then every
    /// channel and message as the log writes them ([`live`]).
    pub fn attach_live(&mut self, mut sink: Box<dyn live::LiveSink>) {
        for c in &self.channels {
            sink.channel(c);
        }
        self.live = Some(sink);
    }

    fn write_buf(&mut self, channel: u16, t: f64) -> Result<(), SimError> {
        let ns = scene::time_ns(LOG_EPOCH_NS, t);
        self.seq += 1;
        let header =
            MessageHeader { channel_id: channel, sequence: self.seq, log_time: ns, publish_time: ns };
        self.w.write_to_known_channel(&header, &self.buf).map_err(mcap_err)?;
        if let Some(l) = self.live.as_mut() {
            l.message(channel, ns, &self.buf);
        }
        Ok(())
    }

    fn write_proto<M: Encode>(&mut self, channel: u16, t: f64, msg: &M) -> Result<(), SimError> {
        self.buf.clear();
        msg.encode(&mut self.buf).map_err(|e| SimError::Log(e.to_string()))?;
        self.write_buf(channel, t)
    }

    fn write_json<T: Serialize>(&mut self, channel: u16, t: f64, msg: &T) -> Result<(), SimError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg).map_err(|e| SimError::Log(e.to_string()))?;
        self.write_buf(channel, t)
    }

    /// Leave the vehicle out of `/scene`: for a log whose `base_link` is not one multirotor (a
    /// payload carried by several, each drawn by the family as scene entities and given its own
    /// frame with [`McapLog::transform`]).
    #[must_use]
    pub fn without_vehicle(mut self) -> Self {
        self.draw_vehicle = false;
        self
    }

    /// Write a `world` → `child` transform on `/tf` (another body's frame beside `base_link`).
    pub fn transform(
        &mut self,
        t: f64,
        child: &str,
        p: &Vector3<f64>,
        q: &UnitQuaternion<f64>,
    ) -> Result<(), SimError> {
        let tf = fg::FrameTransform {
            timestamp: Some(stamp(LOG_EPOCH_NS, t)),
            parent_frame_id: "world".into(),
            child_frame_id: child.into(),
            translation: Some(vec3(p)),
            rotation: Some(quat(q)),
        };
        self.write_proto(self.ch.tf, t, &tf)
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
        let id = json_channel(&mut self.w, &mut self.channels, title, &schema, topic)?;
        if let (Some(l), Some(c)) = (self.live.as_mut(), self.channels.last()) {
            l.channel(c);
        }
        Ok(id)
    }

    /// Write `msg` as JSON on a channel registered with [`McapLog::add_json_channel`].
    pub fn write_json_on<T: Serialize>(&mut self, channel: u16, t: f64, msg: &T) -> Result<(), SimError> {
        self.write_json(channel, t, msg)
    }

    /// Add scene entities (see [`scene::Entity`]) to the `/scene` messages from the next one on;
    /// an entity replaces an earlier one of the same id (the latest of each id is in every
    /// message).
    pub fn scene_entities(&mut self, _t: f64, entities: Vec<scene::Entity>) -> Result<(), SimError> {
        for e in entities {
            let e = e.into_entity(LOG_EPOCH_NS);
            match self.pending.iter_mut().find(|p| p.id == e.id) {
                Some(p) => *p = e,
                None => self.pending.push(e),
            }
        }
        Ok(())
    }

    /// Log the controller's diagnostics on `/controller`.
    pub fn controller(&mut self, t: f64, d: &hitch_core::Diagnostics) -> Result<(), SimError> {
        let msg = ControllerMsg {
            t,
            values: d.values.iter().map(|(k, v)| (*k, finite(*v))).collect(),
            faults: d.faults.iter().map(|f| FaultMsg { kind: f.kind, detail: &f.detail }).collect(),
            commands: d.commands.iter().map(|c| CommandMsg::new(t, c)).collect(),
        };
        self.write_json(self.ch.controller, t, &msg)
    }

    /// Log the wrench the attachment applies to the vehicle on `/attachment`
    /// ([`hitch_core::Plant::attachment_wrench`]): force in the world frame (N), torque about
    /// the centre of mass in the body frame (N·m). The channel is registered with the first
    /// message.
    pub fn attachment(&mut self, t: f64, w: &hitch_core::Wrench) -> Result<(), SimError> {
        let ch = match self.attachment {
            Some(ch) => ch,
            None => {
                let schema = schema_object(
                    "hitch.AttachmentWrench",
                    &[("t", NUM), ("force_w", ARR3), ("torque_b", ARR3)],
                );
                let ch = json_channel(
                    &mut self.w,
                    &mut self.channels,
                    "hitch.AttachmentWrench",
                    &schema,
                    "/attachment",
                )?;
                if let (Some(l), Some(c)) = (self.live.as_mut(), self.channels.last()) {
                    l.channel(c);
                }
                *self.attachment.insert(ch)
            }
        };
        let msg = AttachmentMsg { t, force_w: arr3(&w.force), torque_b: arr3(&w.torque) };
        self.write_json(ch, t, &msg)
    }

    /// Log the estimator's status on `/estimator` (when the log was created with an estimate):
    /// the σ of its error covariance per axis, the NEES of `estimate` against `truth`, and
    /// its named values.
    pub fn estimator(
        &mut self,
        t: f64,
        truth: &RigidBodyState,
        estimate: &RigidBodyState,
        cov: Option<&hitch_core::ErrorCovariance>,
        values: &[(&str, f64)],
    ) -> Result<(), SimError> {
        let Some(ch) = self.ch.estimator else { return Ok(()) };
        let std = |i: usize| cov.map(|c| [0, 1, 2].map(|k| finite(c[(i + k, i + k)].max(0.0).sqrt())));
        let msg = EstimatorMsg {
            t,
            std_p_w: std(0),
            std_v_w: std(3),
            std_att_b: std(6),
            nees: cov.and_then(|c| hitch_core::estimate::nees(truth, estimate, c)).and_then(finite),
            values: values.iter().map(|(k, v)| (*k, finite(*v))).collect(),
        };
        self.write_json(ch, t, &msg)
    }

    /// Log one sample of the run (every log period).
    pub fn log_step(&mut self, s: &LogSample<'_>) -> Result<(), SimError> {
        let LogSample { t, x, estimate, reference: r, command: cmd, env, thrust_acc } = *s;
        let ts = Some(stamp(LOG_EPOCH_NS, t));
        let tf = fg::FrameTransform {
            timestamp: ts,
            parent_frame_id: "world".into(),
            child_frame_id: "base_link".into(),
            translation: Some(vec3(&x.p_w)),
            rotation: Some(quat(&x.q_wb)),
        };
        self.write_proto(self.ch.tf, t, &tf)?;
        if let Some(r) = r {
            let q_ref = flat_attitude(r, env.gravity)
                .map(|f| f.q_wb)
                .unwrap_or_else(|_| UnitQuaternion::from_euler_angles(0.0, 0.0, r.yaw));
            let rp = fg::PoseInFrame { timestamp: ts, frame_id: "world".into(), pose: pose(&r.p, &q_ref) };
            self.write_proto(self.ch.ref_pose, t, &rp)?;
        }
        if t >= self.next_scene - 1e-9 {
            self.next_scene = t + SCENE_PERIOD;
            let mut entities = Vec::with_capacity(2 + self.pending.len());
            if self.draw_vehicle {
                entities.push(self.vehicle_entity(t, thrust_acc));
            }
            entities.extend(self.path.iter().cloned());
            entities.extend(self.pending.iter().cloned());
            self.write_proto(self.ch.scene, t, &fg::SceneUpdate { deletions: vec![], entities })?;
        }
        self.write_json(self.ch.state, t, &StateMsg::new(t, x))?;
        if let (Some(e), Some(ch)) = (estimate, self.ch.estimate) {
            self.write_json(ch, t, &StateMsg::new(t, e))?;
        }
        if let Some(r) = r {
            let rj = RefMsg {
                t,
                p: arr3(&r.p),
                v: arr3(&r.v),
                a: arr3(&r.a),
                j: arr3(&r.j),
                s: arr3(&r.s),
                yaw: r.yaw,
                yaw_rate: r.yaw_rate,
                yaw_acc: r.yaw_acc,
            };
            self.write_json(self.ch.reference, t, &rj)?;
        }
        if let Some(c) = cmd {
            self.write_json(self.ch.command, t, &CommandMsg::new(t, c))?;
        }
        let ej = EnvMsg {
            t,
            wind_w: arr3(&env.wind_w),
            ext_force_w: arr3(&env.ext.force),
            ext_torque_b: arr3(&env.ext.torque),
            gravity: env.gravity,
        };
        self.write_json(self.ch.environment, t, &ej)
    }

    /// The vehicle in the 3-D view: body, arms and thrust arrow, in `base_link` and locked to it.
    fn vehicle_entity(&self, t: f64, thrust_acc: f64) -> fg::SceneEntity {
        let s = self.vehicle_size;
        let body = pose(&Vector3::zeros(), &UnitQuaternion::identity());
        let d = s * std::f64::consts::FRAC_1_SQRT_2;
        let arms: Vec<fg::Point3> = [(d, d), (-d, -d), (d, -d), (-d, d)]
            .iter()
            .map(|(a, b)| fg::Point3 { x: *a, y: *b, z: 0.0 })
            .collect();
        // Thrust arrow along +z_b: rotate the x-pointing arrow by −90° about y.
        let up = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2);
        fg::SceneEntity {
            timestamp: Some(stamp(LOG_EPOCH_NS, t)),
            frame_id: "base_link".into(),
            frame_locked: true,
            id: "vehicle".into(),
            cubes: vec![fg::CubePrimitive {
                pose: body,
                size: Some(fg::Vector3 { x: 0.6 * s, y: 0.6 * s, z: 0.25 * s }),
                color: Color(0.2, 0.4, 0.9, 1.0).fg(),
            }],
            lines: vec![fg::LinePrimitive {
                r#type: fg::line_primitive::Type::LineList as i32,
                pose: body,
                thickness: 0.08 * s,
                scale_invariant: false,
                points: arms,
                color: Color(0.1, 0.1, 0.1, 1.0).fg(),
                colors: vec![],
                indices: vec![],
            }],
            arrows: vec![fg::ArrowPrimitive {
                pose: pose(&Vector3::zeros(), &up),
                shaft_length: s * (0.2 + 0.05 * thrust_acc.max(0.0)),
                shaft_diameter: 0.05 * s,
                head_length: 0.15 * s,
                head_diameter: 0.12 * s,
                color: Color(0.9, 0.3, 0.1, 1.0).fg(),
            }],
            ..Default::default()
        }
    }

    /// Set the planned reference path drawn with every `/scene` message (at most
    /// [`PATH_POINTS`] of `points`, evenly picked, the last one kept).
    pub fn log_path(&mut self, t: f64, points: &[Vector3<f64>]) -> Result<(), SimError> {
        let n = points.len();
        let picked: Vec<Vector3<f64>> = if n <= PATH_POINTS {
            points.to_vec()
        } else {
            (0..PATH_POINTS).map(|i| points[i * (n - 1) / (PATH_POINTS - 1)]).collect()
        };
        let path = scene::Entity::new("reference_path", t).line(&picked, 0.02, Color(0.1, 0.8, 0.2, 1.0));
        self.path = Some(path.into_entity(LOG_EPOCH_NS));
        Ok(())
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
        if let Some(l) = self.live.as_mut() {
            l.finish();
        }
        Ok(())
    }
}

/// Register a JSON channel with its JSON schema.
fn json_channel(
    w: &mut mcap::Writer<BufWriter<File>>,
    channels: &mut Vec<live::LiveChannel>,
    schema_name: &str,
    schema: &str,
    topic: &str,
) -> Result<u16, SimError> {
    let sid = w.add_schema(schema_name, "jsonschema", schema.as_bytes()).map_err(mcap_err)?;
    let id = w.add_channel(sid, topic, "json", &BTreeMap::new()).map_err(mcap_err)?;
    channels.push(live::LiveChannel {
        id,
        topic: topic.into(),
        message_encoding: "json".into(),
        schema_name: schema_name.into(),
        schema_encoding: "jsonschema".into(),
        schema: schema.as_bytes().to_vec(),
    });
    Ok(id)
}

/// Register a channel of a Foxglove SDK message type with its protobuf schema.
fn proto_channel<M: Encode>(
    w: &mut mcap::Writer<BufWriter<File>>,
    channels: &mut Vec<live::LiveChannel>,
    topic: &str,
) -> Result<u16, SimError> {
    let schema =
        M::get_schema().ok_or_else(|| SimError::Log(format!("{topic}: message type without a schema")))?;
    let sid = w.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(mcap_err)?;
    let encoding = M::get_message_encoding();
    let id = w.add_channel(sid, topic, &encoding, &BTreeMap::new()).map_err(mcap_err)?;
    channels.push(live::LiveChannel {
        id,
        topic: topic.into(),
        message_encoding: encoding,
        schema_name: schema.name.clone(),
        schema_encoding: schema.encoding.clone(),
        schema: schema.data.to_vec(),
    });
    Ok(id)
}

fn mcap_err(e: mcap::McapError) -> SimError {
    SimError::Log(e.to_string())
}
