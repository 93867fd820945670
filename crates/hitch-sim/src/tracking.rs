//! What a case scores, separate from what the controller is given.
//!
//! The harness always scores the vehicle's position against the vehicle's flat reference when
//! the reference has one ([`crate::reference::LoggableReference::flat`]): that is the standard
//! metric set (`rms_pos_err_m`, …). An attached vehicle is often judged on something else: the
//! load's position under a slung-load controller, the tether outputs `[l, φ, δ, ψ]` relative to a
//! moving platform, a contact force. A case says what it tracks with a [`Tracked`] output (the
//! plant's value against what the reference asks of it, in the output's own coordinates) and
//! adds it as a probe with [`Track`]:
//!
//! ```
//! use hitch_control::prelude::*;
//! use hitch_dynamics::{Multirotor, params};
//! use hitch_sim::harness::{SimConfig, Simulation};
//! use hitch_sim::tracking::{Track, VehicleYaw};
//! use hitch_trajectory::Hover;
//! use nalgebra::Vector3;
//!
//! let quad = Multirotor::new(params::generic_1kg()).unwrap();
//! let p = quad.params().clone();
//! let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
//! let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
//! let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
//! let x0 = quad.hover_state(Vector3::new(0.0, 0.0, 1.0));
//! // Turn to face +y (yaw π/2) while holding position; score the heading.
//! let hover = Hover { p: Vector3::new(0.0, 0.0, 1.0), yaw: std::f64::consts::FRAC_PI_2 };
//! let mut sim = Simulation::builder(quad, stack, hover)
//!     .probe(Track::new(VehicleYaw).after(3.0))
//!     .config(SimConfig { duration: 5.0, log_period: None, ..SimConfig::default() })
//!     .build()
//!     .unwrap();
//! let out = sim.run(x0).unwrap();
//! assert!((out.metrics.get("max_yaw_err_rad").unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
//! assert!(out.metrics.get("max_yaw_err_after_3s_rad").unwrap() < 0.01); // turned
//! ```
//!
//! The reference type is the controller's own (`Controller::Reference`): a slung load's flat
//! output with its derivatives to the 6th order, tether coordinates on a platform, a force
//! set-point; [`Tracked`] only has to know how to read the desired value out of it. Errors are
//! sampled at the control rate, like the standard metrics.
//!
//! [`VehiclePosition`] and [`VehicleYaw`] are the vehicle outputs for any plant whose reference
//! has a flat part; `Track::new(VehiclePosition)` reproduces the harness's own
//! `rms_pos_err_m` (tested).

use crate::SimError;
use crate::log::schema::NUM;
use crate::metrics::{ErrorSeries, Metrics};
use crate::probe::{ChannelId, Probe, ProbeContext, ProbeLog};
use crate::reference::LoggableReference;
use hitch_core::Plant;

/// An output of the plant that a case scores against the reference `R`.
pub trait Tracked<P: Plant, R> {
    /// Stem of the metric names and of the log topic (`load_pos` gives `rms_load_pos_err_m`
    /// and `/track/load_pos`).
    fn name(&self) -> &str;
    /// Unit symbol of the error (`m`, `rad`, `N`), the last part of every metric name.
    fn unit(&self) -> &str;
    /// Names of the error's components (`["x", "y", "z"]`, `["l", "phi", "delta", "psi"]`).
    fn components(&self) -> &[&str];
    /// Write the error (plant's value − desired value) into `err` (one entry per component) and
    /// return `true`; return `false` when `reference` does not fix this output (nothing is
    /// recorded).
    fn error(&self, t: f64, plant: &P, x: &P::State, reference: &R, err: &mut [f64]) -> bool;
}

/// The vehicle's position against the flat reference's position (m): name `pos`, components
/// `x, y, z`.
#[derive(Debug, Clone, Copy, Default)]
pub struct VehiclePosition;

impl<P: Plant, R: LoggableReference> Tracked<P, R> for VehiclePosition {
    fn name(&self) -> &str {
        "pos"
    }
    fn unit(&self) -> &str {
        "m"
    }
    fn components(&self) -> &[&str] {
        &["x", "y", "z"]
    }
    fn error(&self, _t: f64, plant: &P, x: &P::State, r: &R, err: &mut [f64]) -> bool {
        let Some(p) = r.position() else { return false };
        let e = plant.vehicle(x).p_w - p;
        err.copy_from_slice(e.as_slice());
        true
    }
}

/// The vehicle's heading against the flat reference's yaw (rad, wrapped to `(−π, π]`): name
/// `yaw`. The heading is the angle of the body x axis projected on the horizontal plane.
#[derive(Debug, Clone, Copy, Default)]
pub struct VehicleYaw;

impl<P: Plant, R: LoggableReference> Tracked<P, R> for VehicleYaw {
    fn name(&self) -> &str {
        "yaw"
    }
    fn unit(&self) -> &str {
        "rad"
    }
    fn components(&self) -> &[&str] {
        &["yaw"]
    }
    fn error(&self, _t: f64, plant: &P, x: &P::State, r: &R, err: &mut [f64]) -> bool {
        let Some(yaw) = r.heading() else { return false };
        err[0] = wrap_angle(plant.vehicle(x).yaw() - yaw);
        true
    }
}

/// `a` wrapped to `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI { w - std::f64::consts::TAU } else { w }
}

/// The probe that scores a [`Tracked`] output: records its error at every control update, logs
/// it on `/track/<name>` (`t`, `err` = Euclidean norm, one field per component) and adds at the
/// end `rms_<name>_err_<unit>`, `max_<name>_err_<unit>`, `p95_<name>_err_<unit>`,
/// `rms_<name>_err_<component>_<unit>` for each component, and with [`Track::after`]
/// `rms_<name>_err_after_<t>s_<unit>` and `max_<name>_err_after_<t>s_<unit>`.
#[derive(Debug, Clone)]
pub struct Track<S> {
    /// The output.
    pub output: S,
    after: Option<f64>,
    norm: ErrorSeries,
    parts: Vec<ErrorSeries>,
    buf: Vec<f64>,
    ch: Option<ChannelId>,
}

impl<S> Track<S> {
    /// Score `output`.
    pub fn new(output: S) -> Self {
        Self {
            output,
            after: None,
            norm: ErrorSeries::default(),
            parts: Vec::new(),
            buf: Vec::new(),
            ch: None,
        }
    }
    /// Also report the error over `t ≥ t_from` (after a transient), in whole or tenths of seconds
    /// in the metric name (`after_2s`, `after_0.5s`).
    pub fn after(mut self, t_from: f64) -> Self {
        self.after = Some(t_from);
        self
    }
    /// The recorded norm of the error.
    pub fn series(&self) -> &ErrorSeries {
        &self.norm
    }
    /// The recorded series of component `i`.
    pub fn component(&self, i: usize) -> Option<&ErrorSeries> {
        self.parts.get(i)
    }
}

impl<P: Plant, R, D, S: Tracked<P, R>> Probe<P, R, D> for Track<S> {
    fn open(&mut self, log: &mut ProbeLog<'_>) -> Result<(), SimError> {
        let mut props = vec![("t", NUM), ("err", NUM)];
        props.extend(self.output.components().iter().map(|c| (*c, NUM)));
        let topic = format!("/track/{}", self.output.name());
        self.ch = Some(log.channel(&topic, "hitch.TrackingError", &props)?);
        Ok(())
    }

    fn reserve(&mut self, control_ticks: usize) {
        let n = self.output.components().len();
        self.parts.resize(n, ErrorSeries::default());
        for s in std::iter::once(&mut self.norm).chain(&mut self.parts) {
            s.reserve(control_ticks);
        }
    }

    fn step(
        &mut self,
        c: &ProbeContext<'_, P, R, D>,
        log: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        if !c.control_tick {
            return Ok(());
        }
        let n = self.output.components().len();
        self.buf.resize(n, 0.0);
        if self.parts.len() != n {
            self.parts = vec![ErrorSeries::default(); n];
        }
        if !self.output.error(c.t, c.plant, c.x, c.reference, &mut self.buf) {
            return Ok(());
        }
        let norm = self.buf.iter().map(|e| e * e).sum::<f64>().sqrt();
        self.norm.push(c.t, norm);
        for (s, e) in self.parts.iter_mut().zip(&self.buf) {
            s.push(c.t, *e);
        }
        if let (Some(l), Some(ch)) = (log, self.ch) {
            let mut msg = serde_json::Map::new();
            msg.insert("t".into(), c.t.into());
            msg.insert("err".into(), norm.into());
            for (name, e) in self.output.components().iter().zip(&self.buf) {
                msg.insert((*name).into(), (*e).into());
            }
            l.write(ch, c.t, &msg)?;
        }
        Ok(())
    }

    fn finish(&mut self, _t_end: f64, m: &mut Metrics) {
        let (name, unit) = (self.output.name(), self.output.unit());
        let all = f64::NEG_INFINITY;
        m.insert(&format!("rms_{name}_err_{unit}"), self.norm.rms_after(all));
        m.insert(&format!("max_{name}_err_{unit}"), self.norm.max_after(all));
        m.insert(&format!("p95_{name}_err_{unit}"), self.norm.percentile(95.0));
        if let Some(t0) = self.after {
            let tag = if t0.fract() == 0.0 { format!("{t0:.0}") } else { format!("{t0}") };
            m.insert(&format!("rms_{name}_err_after_{tag}s_{unit}"), self.norm.rms_after(t0));
            m.insert(&format!("max_{name}_err_after_{tag}s_{unit}"), self.norm.max_after(t0));
        }
        if self.parts.len() > 1 {
            for (c, s) in self.output.components().iter().zip(&self.parts) {
                m.insert(&format!("rms_{name}_err_{c}_{unit}"), s.rms_after(all));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::wrap_angle;
    use std::f64::consts::PI;

    #[test]
    fn angles_wrap_into_minus_pi_to_pi() {
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.25) - 0.25).abs() < 1e-15);
        assert!((wrap_angle(0.25 + 4.0 * PI) - 0.25).abs() < 1e-12);
    }
}
