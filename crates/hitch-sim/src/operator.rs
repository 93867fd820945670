//! An operator steering the reference while the run flies: a velocity and yaw-rate command
//! (a teleoperation panel's twist) moves the setpoint of any reference.
//!
//! [`Operated`] wraps a reference source. Without an [`OperatorSource`] it is the source itself,
//! bit for bit. With one, at every control update it takes the newest command the source holds,
//! bounds it ([`OperatorConfig`]: the speed and the yaw rate), and applies it `delay` seconds
//! later (a master–slave channel's delay); the setpoint moves with the command in force
//! (`p += v dt`, `ψ += ψ̇ dt`, explicit Euler at the control period) and the reference's velocity
//! and yaw rate get the command added. A command older than `timeout` (simulation seconds) is
//! dropped: the setpoint holds where it is (a dead-man timeout; an operator who lets go, or a
//! link that drops, stops the vehicle instead of flying it on).
//!
//! Each command taken is an event (`operator_input`, with `vx`, `vy`, `vz` m/s and `yaw_rate`
//! rad/s as bounded, at the control update that took it), so the log holds what the operator
//! sent, when it took effect; [`Replay`] feeds those events back, and a replayed run writes the
//! same log (`hitch run --replay`).

use hitch_core::{FlatReference, Plant, PlantEvent};
use nalgebra::Vector3;
use std::collections::VecDeque;

use crate::SimError;
use crate::reference::{ReferenceContext, ReferenceSource};
use crate::rng::SimRng;

/// A command: velocity (m/s, world ENU) and yaw rate (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OperatorInput {
    /// Velocity of the setpoint (m/s, world).
    pub velocity: Vector3<f64>,
    /// Yaw rate (rad/s, counter-clockwise seen from above).
    pub yaw_rate: f64,
}

/// Where commands come from: a live viewer (`hitch-live`), a replayed log ([`Replay`]).
pub trait OperatorSource: Send {
    /// The newest command since the last call, at the control update at time `t` (s).
    fn poll(&mut self, t: f64) -> Option<OperatorInput>;
}

/// The operator channel's bounds, delay and timeout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorConfig {
    /// Each command is multiplied by this first (a panel's unit to m/s and rad/s).
    pub scale: f64,
    /// Largest setpoint speed (m/s): a faster command is shortened to it.
    pub max_speed: f64,
    /// Largest yaw rate (rad/s).
    pub max_yaw_rate: f64,
    /// A command holds this long (s; from its effect, the next command's effect restarting
    /// it); then the setpoint stops.
    pub timeout: f64,
    /// Delay from a command's arrival to its effect (s): the master–slave channel's.
    pub delay: f64,
}

impl Default for OperatorConfig {
    /// 1 m/s, 45 deg/s, 0.5 s timeout, no delay.
    fn default() -> Self {
        Self { scale: 1.0, max_speed: 1.0, max_yaw_rate: 45f64.to_radians(), timeout: 0.5, delay: 0.0 }
    }
}

impl OperatorConfig {
    /// Check the fields; errors name the field, the value and the range.
    pub fn validate(&self) -> Result<(), SimError> {
        use hitch_core::error::{check_non_negative, check_positive};
        check_positive("operator.scale", self.scale)?;
        check_positive("operator.max_speed", self.max_speed)?;
        check_positive("operator.max_yaw_rate", self.max_yaw_rate)?;
        check_positive("operator.timeout", self.timeout)?;
        check_non_negative("operator.delay", self.delay)?;
        Ok(())
    }

    /// `u` scaled and bounded (idempotent on a bounded command).
    pub fn bound(&self, u: &OperatorInput) -> OperatorInput {
        let v = u.velocity * self.scale;
        let n = v.norm();
        let velocity = if n > self.max_speed { v * (self.max_speed / n) } else { v };
        let yaw_rate = (u.yaw_rate * self.scale).clamp(-self.max_yaw_rate, self.max_yaw_rate);
        OperatorInput { velocity, yaw_rate }
    }
}

/// The commands of a log's `operator_input` events, fed back at their times.
#[derive(Debug, Clone, Default)]
pub struct Replay {
    inputs: VecDeque<(f64, OperatorInput)>,
}

impl Replay {
    /// From `(t, command)` pairs in time order (the events' times and values).
    pub fn new(inputs: impl IntoIterator<Item = (f64, OperatorInput)>) -> Self {
        Self { inputs: inputs.into_iter().collect() }
    }
}

impl OperatorSource for Replay {
    fn poll(&mut self, t: f64) -> Option<OperatorInput> {
        let mut out = None;
        // Taken at the control update with this time (bit for bit in a replay of the same run).
        while self.inputs.front().is_some_and(|(ti, _)| *ti <= t) {
            out = self.inputs.pop_front().map(|(_, u)| u);
        }
        out
    }
}

/// An operator's channel: the source, its bounds, the delay queue, the command in force and
/// the dead-man timeout, and the events it made (module docs). [`Operated`] moves a setpoint
/// with it; a reference source of its own (a haptic master's hand) may use it directly.
pub struct OperatorChannel {
    source: Box<dyn OperatorSource>,
    cfg: OperatorConfig,
    /// Commands taken, waiting for their delay: `(time of effect, command)`.
    pending: VecDeque<(f64, OperatorInput)>,
    /// The command in force and since when.
    current: Option<(f64, OperatorInput)>,
    offset: Vector3<f64>,
    yaw: f64,
    last: Option<(f64, OperatorInput)>,
    holding: bool,
    events: Vec<PlantEvent>,
}

impl std::fmt::Debug for OperatorChannel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OperatorChannel")
            .field("cfg", &self.cfg)
            .field("current", &self.current)
            .finish_non_exhaustive()
    }
}

impl OperatorChannel {
    /// A channel from `source` within `cfg`.
    pub fn new(source: Box<dyn OperatorSource>, cfg: OperatorConfig) -> Self {
        Self {
            source,
            cfg,
            pending: VecDeque::new(),
            current: None,
            offset: Vector3::zeros(),
            yaw: 0.0,
            last: None,
            holding: false,
            events: Vec::new(),
        }
    }

    /// Move the events made so far into `out`.
    pub fn take_events(&mut self, out: &mut Vec<PlantEvent>) {
        out.append(&mut self.events);
    }

    /// Forget every command (a new run).
    pub fn reset(&mut self) {
        self.pending.clear();
        self.current = None;
        self.offset = Vector3::zeros();
        self.yaw = 0.0;
        self.last = None;
        self.holding = false;
    }

    /// Take the newest command at the control update at `t`; the command in force at `t`
    /// (zero before the first and after the timeout).
    pub fn step(&mut self, t: f64) -> OperatorInput {
        if let Some(u) = self.source.poll(t) {
            let u = self.cfg.bound(&u);
            let finite = u.velocity.iter().all(|v| v.is_finite()) && u.yaw_rate.is_finite();
            if finite {
                self.events.push(
                    PlantEvent::new("operator_input", format!("operator command at t = {t:.3} s"))
                        .with("vx", u.velocity.x)
                        .with("vy", u.velocity.y)
                        .with("vz", u.velocity.z)
                        .with("yaw_rate", u.yaw_rate),
                );
                self.pending.push_back((t + self.cfg.delay, u));
            }
        }
        // Times compared to within 1 ns: `t` is a multiple of the physics step.
        while self.pending.front().is_some_and(|(ta, _)| *ta <= t + 1e-9) {
            self.current = self.pending.pop_front();
            self.holding = false;
        }
        match self.current {
            Some((since, u)) if t - since < self.cfg.timeout - 1e-9 => u,
            Some(_) => {
                if !self.holding {
                    self.holding = true;
                    self.events.push(PlantEvent::new(
                        "operator_hold",
                        format!("no operator command for {} s at t = {t:.3} s: holding", self.cfg.timeout),
                    ));
                }
                OperatorInput::default()
            }
            None => OperatorInput::default(),
        }
    }
}

/// A reference source an operator may steer; see the module docs.
pub struct Operated<R> {
    inner: R,
    channel: Option<OperatorChannel>,
}

impl<R: std::fmt::Debug> std::fmt::Debug for Operated<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Operated")
            .field("inner", &self.inner)
            .field("operated", &self.channel.is_some())
            .finish()
    }
}

impl<R> Operated<R> {
    /// `inner` as it is (no operator).
    pub fn new(inner: R) -> Self {
        Self { inner, channel: None }
    }

    /// `inner` steered by `source` within `cfg`.
    pub fn with_operator(inner: R, source: Box<dyn OperatorSource>, cfg: OperatorConfig) -> Self {
        Self { inner, channel: Some(OperatorChannel::new(source, cfg)) }
    }
}

impl<P: Plant, R: ReferenceSource<P, Output = FlatReference>> ReferenceSource<P> for Operated<R> {
    type Output = FlatReference;

    fn reference(&mut self, c: &ReferenceContext<'_, P>, rng: &mut SimRng) -> FlatReference {
        let base = self.inner.reference(c, rng);
        match self.channel.as_mut() {
            None => base,
            Some(ch) => {
                // The setpoint moved with the command in force since the last update.
                if let Some((t0, u)) = ch.last {
                    let dt = c.t - t0;
                    ch.offset += u.velocity * dt;
                    ch.yaw += u.yaw_rate * dt;
                }
                let u = ch.step(c.t);
                ch.last = Some((c.t, u));
                FlatReference {
                    p: base.p + ch.offset,
                    v: base.v + u.velocity,
                    yaw: base.yaw + ch.yaw,
                    yaw_rate: base.yaw_rate + u.yaw_rate,
                    ..base
                }
            }
        }
    }
    fn preview(&self, t: f64) -> Option<FlatReference> {
        // The planned path is the operator-free one.
        self.inner.preview(t)
    }
    fn duration(&self) -> f64 {
        self.inner.duration()
    }
    fn reset(&mut self) {
        self.inner.reset();
        if let Some(ch) = self.channel.as_mut() {
            ch.reset();
        }
    }
    fn same_schedule(&self, other: &Self) -> bool {
        self.channel.is_none() && other.channel.is_none() && self.inner.same_schedule(&other.inner)
    }
    fn reference_from(&mut self, c: &ReferenceContext<'_, P>, shared: &FlatReference) -> FlatReference {
        self.inner.reference_from(c, shared)
    }
    fn take_events(&mut self, out: &mut Vec<PlantEvent>) {
        if let Some(ch) = self.channel.as_mut() {
            ch.take_events(out);
        }
    }
}

/// The `/events` messages of an earlier run's log whose kind is one of `kinds`, each with its
/// time, as JSON.
fn log_events(path: &std::path::Path, kinds: &[&str]) -> Result<Vec<(f64, serde_json::Value)>, SimError> {
    let io = |e: &dyn std::fmt::Display| SimError::Io(format!("{}: {e}", path.display()));
    let bytes = std::fs::read(path).map_err(|e| io(&e))?;
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).map_err(|e| io(&e))? {
        let m = m.map_err(|e| io(&e))?;
        if m.channel.topic != "/events" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).map_err(|e| io(&e))?;
        if !kinds.iter().any(|k| v["kind"] == *k) {
            continue;
        }
        let t = v["t"].as_f64().ok_or_else(|| io(&"an event without its time"))?;
        out.push((t, v));
    }
    Ok(out)
}

fn missing(path: &std::path::Path, what: &str) -> SimError {
    SimError::Io(format!("{}: {what}", path.display()))
}

/// The commands an earlier run's log holds (its `/events` of kind `operator_input`), for a
/// [`Replay`] of it.
pub fn read_inputs(path: &std::path::Path) -> Result<Vec<(f64, OperatorInput)>, SimError> {
    log_events(path, &["operator_input"])?
        .into_iter()
        .map(|(t, v)| {
            let f = |k: &str| {
                v["payload"][k]
                    .as_f64()
                    .ok_or_else(|| missing(path, &format!("an operator_input event without {k}")))
            };
            Ok((
                t,
                OperatorInput {
                    velocity: Vector3::new(f("vx")?, f("vy")?, f("vz")?),
                    yaw_rate: f("yaw_rate")?,
                },
            ))
        })
        .collect()
}

/// A change of a controller's parameter asked while the run flies (a viewer's `setParameters`).
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterRequest {
    /// The asker's id for the answer.
    pub id: u64,
    /// The parameter, as the controller names it (`controller.kp[0]`).
    pub name: String,
    /// The value asked.
    pub value: f64,
}

/// Where parameter changes come from and their answers go: a live viewer (`hitch-live`), a
/// replayed log ([`ReplayParameters`]). The harness applies the requests at the control update
/// that takes them, through [`hitch_core::Controller::set_parameter`] (the file's checks), logs
/// each accepted change as a `parameter_set` event (the name as its detail, `value` in its
/// payload) and each refusal as `parameter_refused`, and answers.
pub trait ParameterLink: Send {
    /// The controller's parameters and their values: at the start and after every change.
    fn publish(&mut self, values: &[(String, f64)]);
    /// The changes asked since the last call, at the control update at `t`.
    fn requests(&mut self, t: f64) -> Vec<ParameterRequest>;
    /// The answer to request `id`: the value set, or why it was refused.
    fn answer(&mut self, id: u64, result: Result<f64, String>);
}

/// The `parameter_set` events of a log, asked again at their times.
#[derive(Debug, Clone, Default)]
pub struct ReplayParameters {
    sets: VecDeque<(f64, String, f64)>,
}

impl ReplayParameters {
    /// From `(t, name, value)` in time order.
    pub fn new(sets: impl IntoIterator<Item = (f64, String, f64)>) -> Self {
        Self { sets: sets.into_iter().collect() }
    }
}

impl ParameterLink for ReplayParameters {
    fn publish(&mut self, _values: &[(String, f64)]) {}
    fn requests(&mut self, t: f64) -> Vec<ParameterRequest> {
        let mut out = Vec::new();
        while self.sets.front().is_some_and(|(ti, _, _)| *ti <= t) {
            if let Some((_, name, value)) = self.sets.pop_front() {
                out.push(ParameterRequest { id: 0, name, value });
            }
        }
        out
    }
    fn answer(&mut self, _id: u64, _result: Result<f64, String>) {}
}

/// The changes asked in an earlier run's log (its `parameter_set` and `parameter_refused`
/// events: a refused one is asked again and refused again), for a [`ReplayParameters`].
pub fn read_parameter_sets(path: &std::path::Path) -> Result<Vec<(f64, String, f64)>, SimError> {
    log_events(path, &["parameter_set", "parameter_refused"])?
        .into_iter()
        .map(|(t, v)| {
            let (Some(detail), Some(value)) = (v["detail"].as_str(), v["payload"]["value"].as_f64()) else {
                return Err(missing(path, "a parameter event without its name or value"));
            };
            let name = if v["kind"] == "parameter_refused" {
                detail.split(REFUSED).next().unwrap_or(detail)
            } else {
                detail
            };
            Ok((t, name.to_string(), value))
        })
        .collect()
}

/// What separates the parameter's name from the reason in a `parameter_refused` event's detail.
const REFUSED: &str = " refused: ";

/// Apply `link`'s requests to `controller` (see [`ParameterLink`]), the events into `events`.
pub fn apply_parameters<C: hitch_core::Controller + ?Sized>(
    t: f64,
    controller: &mut C,
    link: &mut dyn ParameterLink,
    events: &mut Vec<PlantEvent>,
) {
    let mut changed = false;
    for req in link.requests(t) {
        let result = match controller.set_parameter(&req.name, req.value) {
            Ok(true) => {
                changed = true;
                events.push(PlantEvent::new("parameter_set", req.name.clone()).with("value", req.value));
                Ok(req.value)
            }
            Ok(false) => {
                let mut known = Vec::new();
                controller.parameters(&mut known);
                let names: Vec<&str> = known.iter().map(|(n, _)| n.as_str()).collect();
                Err(format!("{}: no such parameter (this controller's: {})", req.name, names.join(", ")))
            }
            Err(e) => Err(e.to_string()),
        };
        if let Err(why) = &result {
            events.push(
                PlantEvent::new("parameter_refused", format!("{}{REFUSED}{why}", req.name))
                    .with("value", req.value),
            );
        }
        link.answer(req.id, result);
    }
    if changed {
        let mut values = Vec::new();
        controller.parameters(&mut values);
        link.publish(&values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;
    use hitch_dynamics::{Multirotor, params};
    use hitch_trajectory::primitives::Hover;

    #[test]
    fn a_delayed_command_moves_the_setpoint_at_its_speed_until_its_timeout_then_holds() {
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let x = quad.hover_state(Vector3::zeros());
        let body = quad.vehicle(&x);
        let hover = Hover { p: Vector3::new(0.0, 0.0, 1.0), yaw: 0.0 };
        let cfg = OperatorConfig { delay: 0.2, timeout: 0.5, max_speed: 0.5, ..OperatorConfig::default() };
        // 0.8 m/s east at t = 1 s, shortened to 0.5 m/s; a yaw rate past the bound clipped.
        let replay =
            Replay::new([(1.0, OperatorInput { velocity: Vector3::new(0.8, 0.0, 0.0), yaw_rate: 2.0 })]);
        let mut r = Operated::with_operator(hover, Box::new(replay), cfg);
        let mut rng = Stream::Reference.rng(1);
        let mut events = Vec::new();
        let dt = 0.01;
        let mut at = |k: u32, events: &mut Vec<PlantEvent>| {
            let c = ReferenceContext { t: f64::from(k) * dt, plant: &quad, x: &x, estimate: &body };
            let out = <Operated<Hover> as ReferenceSource<Multirotor>>::reference(&mut r, &c, &mut rng);
            <Operated<Hover> as ReferenceSource<Multirotor>>::take_events(&mut r, events);
            out
        };
        let mut out = Vec::new();
        for k in 0..300 {
            out.push(at(k, &mut events));
        }
        // Nothing before the command's effect at 1.2 s.
        assert!(out[..120].iter().all(|f| f.p == Vector3::new(0.0, 0.0, 1.0) && f.v == Vector3::zeros()));
        // From 1.2 s the setpoint moves at 0.5 m/s and 45 deg/s ...
        for (k, f) in out.iter().enumerate().take(170).skip(120) {
            let s = (k - 120) as f64 * dt;
            assert!((f.p.x - 0.5 * s).abs() < 1e-12 && f.v.x == 0.5, "{k}: {:?}", f.p);
            assert!((f.yaw - 45f64.to_radians() * s).abs() < 1e-12);
        }
        // ... for the 0.5 s timeout, then holds where it got: 0.25 m east.
        for f in &out[171..] {
            assert!((f.p.x - 0.25).abs() < 1e-12 && f.v.x == 0.0, "{:?}", f.p);
        }
        let kinds: Vec<&str> = events.iter().map(|e| e.kind).collect();
        assert_eq!(kinds, ["operator_input", "operator_hold"]);
        assert_eq!(events[0].value("vx"), Some(0.5));
        assert_eq!(events[0].value("yaw_rate"), Some(45f64.to_radians()));
    }
}
