//! The harness side of the tethered plant ([`hitch_dynamics::tether`]): its sensors, and the
//! probe that scores it, logs it and draws it.
//!
//! - [`LinkEncoders`]: the winch encoder (`l`) and the link-angle encoders (`φ, δ`), with their
//!   rates, Gaussian noise on each (measures [`TetherCoordinates`]);
//! - [`PlatformFeedSensor`]: the platform's navigation feed (pose, twist, and the planned
//!   higher derivatives), Gaussian noise on position, velocity, attitude and rate (measures
//!   [`PlatformFeed`]);
//! - [`TetherProbe`]: the tether metrics every tether case reports — `max_`/`rms_` of the
//!   errors of `l`, `φ`, `δ`, the yaw and the vehicle's position (its distance from where the
//!   reference's link coordinates put it) after the transient (`max_l_err_m`, `rms_phi_err_rad`,
//!   `max_vehicle_err_m`, …), `min_link_force_n`, `max_link_force_n`, `link_force_at_rest_n` (the link force where
//!   the link's acceleration crosses zero, the paper's "exactly `f_L*` whenever `l̈` is zero"),
//!   `convergence_rate` (a fitted exponential rate of the errors' decay), `link_slack_steps`,
//!   `late_to_early_err_ratio` (the largest length error over the second half of the scored
//!   time over that of the first half: above 1 the errors grow);
//!   a `/tether` channel (coordinates, their references, link force); and the platform, winch
//!   and link in the 3-D scene (the link orange when it would go slack).
//!
//! Both sensors work on any plant that provides their signal.

use hitch_core::tether::{LinkCoordinates, PlatformFeed, PlatformState, TetherCoordinates, TetherReference};
use hitch_core::{ParamError, Plant, Provides, Sensor, SensorContext, SensorOf, so3};
use hitch_dynamics::tether::TetheredVehicle;
use hitch_sim::SimError;
use hitch_sim::log::scene::{Color, Entity};
use hitch_sim::log::schema::{ARR3, ARR4, NUM};
use hitch_sim::metrics::{ErrorSeries, Metrics, RunningError};
use hitch_sim::probe::{ChannelId, Probe, ProbeContext, ProbeLog};
use hitch_sim::sensors::normal3;
use hitch_sim::tracking::wrap_angle;
use nalgebra::Vector3;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The winch and link-angle encoders: `q` and `q̇` with independent Gaussian noise (the rates
/// as an encoder's differentiated counts give them). Defaults: 1 mm, 0.1°, 1 cm/s, 1°/s (our
/// choice: a 4096-count encoder on a 0.2 m drum, differenced at 100 Hz and filtered).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkEncoders {
    /// Standard deviation of `l` (m).
    pub length_std: f64,
    /// Standard deviation of `φ` and `δ` (rad).
    pub angle_std: f64,
    /// Standard deviation of `l̇` (m/s).
    pub length_rate_std: f64,
    /// Standard deviation of `φ̇` and `δ̇` (rad/s).
    pub angle_rate_std: f64,
}

impl Default for LinkEncoders {
    fn default() -> Self {
        Self {
            length_std: 1e-3,
            angle_std: 0.1f64.to_radians(),
            length_rate_std: 0.01,
            angle_rate_std: 1f64.to_radians(),
        }
    }
}

impl LinkEncoders {
    /// Noise-free encoders.
    pub fn ideal() -> Self {
        Self { length_std: 0.0, angle_std: 0.0, length_rate_std: 0.0, angle_rate_std: 0.0 }
    }

    /// Check that every standard deviation is finite and non-negative.
    pub fn validate(&self) -> Result<(), ParamError> {
        hitch_core::error::check_all_non_negative(&[
            ("length_std", self.length_std),
            ("angle_std", self.angle_std),
            ("length_rate_std", self.length_rate_std),
            ("angle_rate_std", self.angle_rate_std),
        ])
    }
}

impl<P: Provides<TetherCoordinates>> Sensor<P> for LinkEncoders {
    type Out = LinkCoordinates;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, rng: &mut R) -> Option<LinkCoordinates> {
        let mut y = c.plant.signal(c.t, c.x);
        let n = normal3(rng);
        let nd = normal3(rng);
        y.q += Vector3::new(n.x * self.length_std, n.y * self.angle_std, n.z * self.angle_std);
        y.q_dot +=
            Vector3::new(nd.x * self.length_rate_std, nd.y * self.angle_rate_std, nd.z * self.angle_rate_std);
        Some(y)
    }
}

impl<P: Provides<TetherCoordinates>> SensorOf<P> for LinkEncoders {
    type Signal = TetherCoordinates;
}

/// The platform's navigation feed: its pose and twist with Gaussian noise, its planned higher
/// derivatives as they are. Default: noise-free (the paper assumes the platform's motion known).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PlatformFeedSensor {
    /// Position noise (m).
    pub position_std: f64,
    /// Velocity noise (m/s).
    pub velocity_std: f64,
    /// Attitude noise (rad, a rotation vector per axis).
    pub attitude_std: f64,
    /// Angular-velocity noise (rad/s).
    pub rate_std: f64,
}

impl PlatformFeedSensor {
    /// Check that every standard deviation is finite and non-negative.
    pub fn validate(&self) -> Result<(), ParamError> {
        hitch_core::error::check_all_non_negative(&[
            ("position_std", self.position_std),
            ("velocity_std", self.velocity_std),
            ("attitude_std", self.attitude_std),
            ("rate_std", self.rate_std),
        ])
    }
}

impl<P: Provides<PlatformFeed>> Sensor<P> for PlatformFeedSensor {
    type Out = PlatformState;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, rng: &mut R) -> Option<PlatformState> {
        let mut s = c.plant.signal(c.t, c.x);
        if self.position_std > 0.0
            || self.velocity_std > 0.0
            || self.attitude_std > 0.0
            || self.rate_std > 0.0
        {
            s.p_w[0] += normal3(rng) * self.position_std;
            s.p_w[1] += normal3(rng) * self.velocity_std;
            s.q_wc = so3::compose(&s.q_wc, &(normal3(rng) * self.attitude_std));
            s.w_c[0] += normal3(rng) * self.rate_std;
        }
        Some(s)
    }
}

impl<P: Provides<PlatformFeed>> SensorOf<P> for PlatformFeedSensor {
    type Signal = PlatformFeed;
}

/// The tether probe; see the module docs.
#[derive(Debug, Clone)]
pub struct TetherProbe {
    /// Errors are scored from this time on (s): the transient before it is left out.
    pub transient: f64,
    /// The window over which the convergence rate is fitted (s).
    pub fit_window: (f64, f64),
    /// The steady link force of the plant's winch, `−τ̄_W` (N).
    pub steady_force: f64,
    /// The scored (`t ≥ transient`) errors of `l`, `φ`, `δ`, yaw and the vehicle's position,
    /// summed as they come.
    scored: [RunningError; 5],
    /// The scored length errors, kept for the growth ratio (its midpoint is known at the end).
    l_err: ErrorSeries,
    fit: Vec<(f64, f64)>,
    scale0: Option<[f64; 3]>,
    f_min: f64,
    f_max: f64,
    last_ldd: Option<(f64, f64)>,
    at_rest: Vec<f64>,
    slack_steps: u64,
    ch: Option<ChannelId>,
    platform_ch: Option<ChannelId>,
    last_scene: f64,
}

impl TetherProbe {
    /// A probe scoring from `transient` on, fitting the convergence rate over `fit_window`, for
    /// a winch of steady force `steady_force`.
    pub fn new(transient: f64, fit_window: (f64, f64), steady_force: f64) -> Self {
        Self {
            transient,
            fit_window,
            steady_force,
            scored: Default::default(),
            l_err: ErrorSeries::default(),
            fit: Vec::new(),
            scale0: None,
            f_min: f64::INFINITY,
            f_max: f64::NEG_INFINITY,
            last_ldd: None,
            at_rest: Vec::new(),
            slack_steps: 0,
            ch: None,
            platform_ch: None,
            last_scene: f64::NEG_INFINITY,
        }
    }
}

impl<D> Probe<TetheredVehicle, TetherReference, D> for TetherProbe {
    fn open(&mut self, log: &mut ProbeLog<'_>) -> Result<(), SimError> {
        let props: Vec<(&str, &str)> = [
            "t",
            "l",
            "phi",
            "delta",
            "yaw",
            "l_ref",
            "phi_ref",
            "delta_ref",
            "yaw_ref",
            "link_force",
            "l_ddot",
        ]
        .iter()
        .map(|n| (*n, NUM))
        .collect();
        self.ch = Some(log.channel("/tether", "hitch.Tether", &props)?);
        self.platform_ch = Some(log.channel(
            "/platform",
            "hitch.Platform",
            &[("t", NUM), ("p_w", ARR3), ("v_w", ARR3), ("a_w", ARR3), ("q_wc_xyzw", ARR4), ("w_c", ARR3)],
        )?);
        Ok(())
    }

    fn reserve(&mut self, control_ticks: usize) {
        self.l_err.reserve(control_ticks);
    }

    fn step(
        &mut self,
        c: &ProbeContext<'_, TetheredVehicle, TetherReference, D>,
        log: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        let x = c.x;
        let r = c.reference;
        // The batched step's own l̈ at this state when it has it (the probe runs after it).
        let (l_dd, f) = c.plant.link_acceleration(x, c.u, c.env);
        self.f_min = self.f_min.min(f);
        self.f_max = self.f_max.max(f);
        if f <= 0.0 {
            self.slack_steps += 1;
        }
        // The link force where l̈ crosses zero, interpolated between physics steps.
        if let Some((f0, a0)) = self.last_ldd
            && a0 != 0.0
            && (a0 < 0.0) != (l_dd < 0.0)
        {
            let s = a0 / (a0 - l_dd);
            self.at_rest.push(f0 + s * (f - f0));
        }
        self.last_ldd = Some((f, l_dd));
        let body = c.plant.vehicle(x);
        let e = r.q[0] - x.q;
        let e_yaw = wrap_angle(r.yaw[0] - body.yaw());
        if c.control_tick {
            let s0 = *self.scale0.get_or_insert([
                e.x.abs().max(1e-12),
                e.y.abs().max(1e-12),
                e.z.abs().max(1e-12),
            ]);
            if c.t >= self.transient - 1e-12 {
                // The vehicle's distance from where the reference puts it: the link vectors in
                // the platform's frame (both rooted at the winch; the frame's turn keeps it).
                let at = |q: &Vector3<f64>| hitch_core::tether::link_direction(q.y, q.z) * q.x;
                let e_pos = (at(&x.q) - at(&r.q[0])).norm();
                for (s, v) in self.scored.iter_mut().zip([e.x, e.y, e.z, e_yaw, e_pos]) {
                    s.add(v);
                }
                self.l_err.push(c.t, e.x);
            }
            if c.t >= self.fit_window.0 && c.t <= self.fit_window.1 {
                let n = (0..3).map(|i| (e[i] / s0[i]).abs()).fold(0.0, f64::max);
                if n > 0.0 {
                    self.fit.push((c.t, n.ln()));
                }
            }
        }
        if let Some(l) = log {
            if let Some(ch) = self.ch {
                l.write(
                    ch,
                    c.t,
                    &serde_json::json!({
                        "t": c.t, "l": x.q.x, "phi": x.q.y, "delta": x.q.z, "yaw": body.yaw(),
                        "l_ref": r.q[0].x, "phi_ref": r.q[0].y, "delta_ref": r.q[0].z, "yaw_ref": r.yaw[0],
                        "link_force": f, "l_ddot": l_dd,
                    }),
                )?;
            }
            // The platform: its frame in /tf and its pose and twist, so a replay sees it move.
            let pf = c.plant.platform_state(x.t);
            l.transform(c.t, "platform", &pf.p_w[0], &pf.q_wc)?;
            if let Some(ch) = self.platform_ch {
                let a = |v: &Vector3<f64>| [v.x, v.y, v.z];
                let q = pf.q_wc.quaternion();
                l.write(
                    ch,
                    c.t,
                    &serde_json::json!({
                        "t": c.t, "p_w": a(&pf.p_w[0]), "v_w": a(&pf.p_w[1]), "a_w": a(&pf.p_w[2]),
                        "q_wc_xyzw": [q.i, q.j, q.k, q.w], "w_c": a(&pf.w_c[0]),
                    }),
                )?;
            }
            if c.t - self.last_scene >= hitch_sim::log::SCENE_PERIOD - 1e-9 {
                self.last_scene = c.t;
                let pf = c.plant.platform_state(x.t);
                let winch = pf.p_w[0];
                let link_color = if f > 0.0 { Color::TAUT } else { Color::SLACK };
                let deck = pf.p_w[0] + pf.q_wc * Vector3::new(0.0, 0.0, -0.05);
                let mut ents = vec![
                    Entity::new("platform", c.t).cube(
                        &deck,
                        &pf.q_wc,
                        &Vector3::new(0.8, 0.5, 0.1),
                        Color::SURFACE,
                    ),
                    Entity::new("winch", c.t).sphere(&winch, 0.06, Color(0.2, 0.3, 0.8, 1.0)),
                    Entity::new("link", c.t).line(&[winch, body.p_w], 0.015, link_color),
                ];
                if let Some(p) = r.vehicle_position() {
                    ents.push(Entity::new("tether_reference", c.t).sphere(
                        &p,
                        0.05,
                        Color(0.1, 0.7, 0.2, 0.8),
                    ));
                }
                l.scene(c.t, ents)?;
            }
        }
        Ok(())
    }

    fn finish(&mut self, _t_end: f64, m: &mut Metrics) {
        let t0 = self.transient;
        for (i, (name, unit)) in
            [("l", "m"), ("phi", "rad"), ("delta", "rad"), ("yaw", "rad"), ("vehicle", "m")]
                .iter()
                .enumerate()
        {
            // Both statistics are of |e| already (the RMS squares it, the max takes it).
            let s = &self.scored[i];
            m.insert(&format!("max_{name}_err_{unit}"), s.max());
            m.insert(&format!("rms_{name}_err_{unit}"), s.rms());
        }
        // Growth: the largest length error over the second half of the scored time against the
        // first half's (≤ 1 for decaying or steady errors; a loop losing stability grows).
        let times = self.l_err.times();
        if let (Some(&t_end), true) = (times.last(), t_end_after(times, t0)) {
            let mid = 0.5 * (t0 + t_end);
            let (mut early, mut late) = (0.0f64, 0.0f64);
            for (t, v) in times.iter().zip(self.l_err.values()) {
                if *t >= t0 && *t < mid {
                    early = early.max(v.abs());
                } else if *t >= mid {
                    late = late.max(v.abs());
                }
            }
            m.insert("late_to_early_err_ratio", if early > 0.0 { late / early } else { f64::NAN });
        } else {
            m.insert("late_to_early_err_ratio", f64::NAN);
        }
        m.insert("min_link_force_n", self.f_min);
        m.insert("max_link_force_n", self.f_max);
        m.insert("link_slack_steps", self.slack_steps as f64);
        // The crossing farthest from the steady force (NaN when l̈ never crossed zero).
        let worst = self
            .at_rest
            .iter()
            .copied()
            .max_by(|a, b| (a - self.steady_force).abs().total_cmp(&(b - self.steady_force).abs()))
            .unwrap_or(f64::NAN);
        m.insert("link_force_at_rest_n", worst);
        m.insert("link_force_at_rest_samples", self.at_rest.len() as f64);
        // Least-squares slope of ln(max_i |ξ_i| / |ξ_i(0)|) over the fit window: −rate.
        let n = self.fit.len() as f64;
        let rate = if n >= 2.0 {
            let (st, sy) = self.fit.iter().fold((0.0, 0.0), |(a, b), (t, y)| (a + t, b + y));
            let (mt, my) = (st / n, sy / n);
            let (num, den) = self
                .fit
                .iter()
                .fold((0.0, 0.0), |(a, b), (t, y)| (a + (t - mt) * (y - my), b + (t - mt).powi(2)));
            -num / den
        } else {
            f64::NAN
        };
        m.insert("convergence_rate", rate);
    }
}

/// True when the series runs past `t0`.
fn t_end_after(times: &[f64], t0: f64) -> bool {
    times.last().is_some_and(|t| *t > t0)
}
