//! The harness side of the slung-load plant ([`hitch_dynamics::slung_load`]): the load's
//! sensor, and the probe that measures the swing, logs the load and draws it.
//!
//! [`LoadMarkers`] is the paper's Vicon setup (markers on the vehicle and on the load): the
//! load's position and velocity and the cable direction and rate with Gaussian noise; the
//! direction stays a unit vector and the rate orthogonal to it.
//!
//! [`SlungProbe`] records, at every control update, the swing angle (of `q` from the downward
//! vertical) and the horizontal part of `q`, and at every physics step the cable tension and
//! whether the cable is taut. At the end it adds `rms_swing_rad`, `max_swing_rad`,
//! `rms_q_horizontal`, `swing_settling_time_s` (from which time on the swing stays under
//! [`SlungProbe::swing_band`]), `min_tension_n`, `max_tension_n`, `slack_episodes` and
//! `slack_time_s`. It logs `/load` (load position and velocity, `q`, swing, tension, taut) and
//! draws the cable (dark grey when taut, orange when slack) and the load in the 3-D scene.
//!
//! [`LoadPosition`] is the load's position as a [`hitch_sim::tracking::Tracked`] output against a
//! [`LoadReference`] (`Track::new(LoadPosition)` gives `rms_load_err_m`, `max_load_err_m`, …).

use hitch_core::Plant;
use hitch_core::slung::{LoadMeasurement, LoadReference, LoadSignal};
use hitch_core::{ParamError, Provides, Sensor, SensorContext, SensorOf};
use hitch_dynamics::slung_load::SlungLoad;
use hitch_sim::SimError;
use hitch_sim::log::scene::{Color, Entity};
use hitch_sim::log::schema::NUM;
use hitch_sim::metrics::Metrics;
use hitch_sim::probe::{ChannelId, Probe, ProbeContext, ProbeLog};
use hitch_sim::sensors::normal3;
use nalgebra::Vector3;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The load's position against a [`LoadReference`] (m): name `load`, components `x, y, z`.
#[derive(Debug, Clone, Copy, Default)]
pub struct LoadPosition;

impl hitch_sim::tracking::Tracked<SlungLoad, LoadReference> for LoadPosition {
    fn name(&self) -> &str {
        "load"
    }
    fn unit(&self) -> &str {
        "m"
    }
    fn components(&self) -> &[&str] {
        &["x", "y", "z"]
    }
    fn error(
        &self,
        _t: f64,
        plant: &SlungLoad,
        x: &<SlungLoad as Plant>::State,
        r: &LoadReference,
        err: &mut [f64],
    ) -> bool {
        let e = plant.load(x).x_l - r.x[0];
        err.copy_from_slice(e.as_slice());
        true
    }
}

/// Motion-capture markers on the load: position and velocity noise, and the cable direction's
/// (from the two bodies' markers) with its rate's. Defaults: 1 mm, 1 cm/s, 0.5° and 0.05 rad/s
/// (our choice, Vicon-class positions differenced at 100 Hz).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadMarkers {
    /// Load position noise (m).
    pub position_std: f64,
    /// Load velocity noise (m/s).
    pub velocity_std: f64,
    /// Cable direction noise (rad, a rotation of `q` about a random axis ⊥ `q`, per component).
    pub direction_std: f64,
    /// Cable rate noise (rad/s).
    pub rate_std: f64,
}

impl Default for LoadMarkers {
    fn default() -> Self {
        Self { position_std: 1e-3, velocity_std: 0.01, direction_std: 0.5f64.to_radians(), rate_std: 0.05 }
    }
}

impl LoadMarkers {
    /// Markers without noise: the load's true position, velocity, cable direction and rate.
    pub fn exact() -> Self {
        Self { position_std: 0.0, velocity_std: 0.0, direction_std: 0.0, rate_std: 0.0 }
    }

    /// Check that every standard deviation is finite and non-negative.
    pub fn validate(&self) -> Result<(), ParamError> {
        hitch_core::error::check_all_non_negative(&[
            ("position_std", self.position_std),
            ("velocity_std", self.velocity_std),
            ("direction_std", self.direction_std),
            ("rate_std", self.rate_std),
        ])
    }
}

impl<P: Provides<LoadSignal>> Sensor<P> for LoadMarkers {
    type Out = LoadMeasurement;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, rng: &mut R) -> Option<LoadMeasurement> {
        let mut y = c.plant.signal(c.t, c.x);
        y.x_l += normal3(rng) * self.position_std;
        y.v_l += normal3(rng) * self.velocity_std;
        // Rotate q by a small rotation ⊥ q; keep the rate ⊥ the (new) q.
        let dq = normal3(rng) * self.direction_std;
        let dq = dq - y.q * y.q.dot(&dq);
        let q = hitch_core::so3::exp_matrix(&dq) * y.q;
        y.q = q / q.norm();
        let w = y.w + normal3(rng) * self.rate_std;
        y.w = w - y.q * y.q.dot(&w);
        Some(y)
    }
}

impl<P: Provides<LoadSignal>> SensorOf<P> for LoadMarkers {
    type Signal = LoadSignal;
}

/// The slung-load probe; see the module docs.
#[derive(Debug, Clone)]
pub struct SlungProbe {
    /// The swing is scored from this time on (s).
    pub from: f64,
    /// `swing_settling_time_s` is the time from which the swing stays under this angle (rad).
    pub swing_band: f64,
    swing: Vec<(f64, f64, f64)>,
    loads: Vec<(f64, Vector3<f64>)>,
    t_min: f64,
    t_max: f64,
    episodes: u64,
    slack_steps: u64,
    was_taut: bool,
    dt: Option<f64>,
    last_t: f64,
    ch: Option<ChannelId>,
    last_scene: f64,
}

impl SlungProbe {
    /// A probe scoring the swing from `from` (s), settling into `swing_band` (rad).
    pub fn new(from: f64, swing_band: f64) -> Self {
        Self {
            from,
            swing_band,
            swing: Vec::new(),
            loads: Vec::new(),
            t_min: f64::INFINITY,
            t_max: f64::NEG_INFINITY,
            episodes: 0,
            slack_steps: 0,
            was_taut: true,
            dt: None,
            last_t: f64::NAN,
            ch: None,
            last_scene: f64::NEG_INFINITY,
        }
    }

    /// The recorded `(t, swing angle, |q_xy|)` samples (control rate).
    pub fn samples(&self) -> &[(f64, f64, f64)] {
        &self.swing
    }

    /// The recorded load positions `(t, x_L)` (control rate).
    pub fn load_positions(&self) -> &[(f64, Vector3<f64>)] {
        &self.loads
    }
}

impl<R, D> Probe<SlungLoad, R, D> for SlungProbe {
    fn open(&mut self, log: &mut ProbeLog<'_>) -> Result<(), SimError> {
        let props: Vec<(&str, &str)> =
            ["t", "x", "y", "z", "vx", "vy", "vz", "qx", "qy", "qz", "swing", "tension", "taut"]
                .iter()
                .map(|n| (*n, NUM))
                .collect();
        self.ch = Some(log.channel("/load", "hitch.SlungLoad", &props)?);
        Ok(())
    }

    fn step(
        &mut self,
        c: &ProbeContext<'_, SlungLoad, R, D>,
        log: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        let x = c.x;
        let load = c.plant.load(x);
        let tension = c.plant.cable_dynamics(x, c.u, c.env).tension;
        if self.last_t.is_finite() && self.dt.is_none() {
            self.dt = Some(c.t - self.last_t);
        }
        self.last_t = c.t;
        if x.taut {
            self.t_min = self.t_min.min(tension);
            self.t_max = self.t_max.max(tension);
        } else {
            self.slack_steps += 1;
            self.t_min = self.t_min.min(0.0);
            if self.was_taut {
                self.episodes += 1;
            }
        }
        self.was_taut = x.taut;
        let swing = load.q.dot(&-Vector3::z()).clamp(-1.0, 1.0).acos();
        if c.control_tick {
            self.swing.push((c.t, swing, load.q.xy().norm()));
            self.loads.push((c.t, load.x_l));
        }
        if let Some(l) = log {
            if let Some(ch) = self.ch {
                l.write(
                    ch,
                    c.t,
                    &serde_json::json!({
                        "t": c.t, "x": load.x_l.x, "y": load.x_l.y, "z": load.x_l.z,
                        "vx": load.v_l.x, "vy": load.v_l.y, "vz": load.v_l.z,
                        "qx": load.q.x, "qy": load.q.y, "qz": load.q.z,
                        "swing": swing, "tension": if x.taut { tension } else { 0.0 }, "taut": if x.taut { 1.0 } else { 0.0 },
                    }),
                )?;
            }
            if c.t - self.last_scene >= hitch_sim::log::SCENE_PERIOD - 1e-9 {
                self.last_scene = c.t;
                let p = c.plant.vehicle(x).p_w;
                let color = if x.taut { Color::TAUT } else { Color::SLACK };
                let r = 0.04 + 0.06 * c.plant.params().load_mass.cbrt();
                l.scene(
                    c.t,
                    vec![
                        Entity::new("cable", c.t).line(&[p, load.x_l], 0.015, color),
                        Entity::new("load", c.t).sphere(&load.x_l, r, Color::LOAD),
                    ],
                )?;
            }
        }
        Ok(())
    }

    fn finish(&mut self, _t_end: f64, m: &mut Metrics) {
        let scored: Vec<&(f64, f64, f64)> = self.swing.iter().filter(|s| s.0 >= self.from).collect();
        let n = scored.len() as f64;
        let rms =
            |f: fn(&(f64, f64, f64)) -> f64| (scored.iter().map(|s| f(s).powi(2)).sum::<f64>() / n).sqrt();
        m.insert("rms_swing_rad", if n > 0.0 { rms(|s| s.1) } else { f64::NAN });
        m.insert("rms_q_horizontal", if n > 0.0 { rms(|s| s.2) } else { f64::NAN });
        m.insert("max_swing_rad", scored.iter().map(|s| s.1).fold(f64::NAN, f64::max));
        // The first time from which every later sample is within the band (NaN if never).
        let mut settle = f64::NAN;
        for s in scored.iter().rev() {
            if s.1 > self.swing_band {
                break;
            }
            settle = s.0;
        }
        m.insert("swing_settling_time_s", settle - self.from);
        m.insert("min_tension_n", self.t_min);
        m.insert("max_tension_n", self.t_max);
        m.insert("slack_episodes", self.episodes as f64);
        m.insert("slack_time_s", self.slack_steps as f64 * self.dt.unwrap_or(0.0));
    }
}

/// Step-response metrics of the load's positions `(t, x_L)` for a step from `from` to `to`
/// starting at `t0`: `overshoot_pct` (past `to` along the step), `settling_time_5pct_s` (from
/// `t0` until the load stays within 5 % of the step's length of `to`; NaN if it never does)
/// and `final_load_err_m`.
pub fn load_step_metrics(
    loads: &[(f64, Vector3<f64>)],
    from: &Vector3<f64>,
    to: &Vector3<f64>,
    t0: f64,
) -> Metrics {
    let pos: Vec<Vector3<f64>> = loads.iter().map(|(_, p)| *p).collect();
    let mut m = Metrics::new();
    m.insert("overshoot_pct", 100.0 * hitch_sim::metrics::step_overshoot(&pos, from, to));
    let band = 0.05 * (to - from).norm();
    let mut settle = f64::NAN;
    for (t, p) in loads.iter().rev() {
        if (p - to).norm() > band {
            break;
        }
        settle = *t;
    }
    m.insert("settling_time_5pct_s", settle - t0);
    m.insert("final_load_err_m", loads.last().map_or(f64::NAN, |(_, p)| (p - to).norm()));
    m
}

/// The load's tracking error against the load trajectory `reference` at the recorded
/// positions `(t, x_L)` from `from` (s) on: `rms_load_err_m`, `max_load_err_m` and
/// `final_load_err_m` (NaN when no sample is that late). Any controller's run can be scored
/// so, whatever reference its controller follows (a quadrotor controller flies the load's
/// trajectory raised by the cable).
pub fn load_tracking_metrics<T>(loads: &[(f64, Vector3<f64>)], reference: &T, from: f64) -> Metrics
where
    T: hitch_core::Trajectory<Output = LoadReference>,
{
    let errs: Vec<f64> =
        loads.iter().filter(|(t, _)| *t >= from).map(|(t, p)| (p - reference.eval(*t).x[0]).norm()).collect();
    let mut m = Metrics::new();
    let n = errs.len() as f64;
    let nan_if_empty = |v: f64| if errs.is_empty() { f64::NAN } else { v };
    m.insert("rms_load_err_m", nan_if_empty((errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt()));
    m.insert("max_load_err_m", nan_if_empty(errs.iter().copied().fold(0.0, f64::max)));
    m.insert("final_load_err_m", errs.last().copied().unwrap_or(f64::NAN));
    m
}
