//! The `[tether]` section as the file has it: its fields, their defaults, and the pieces that
//! need no plant (the platform's motion, the controller's model errors); see the parent module.

use super::{LinkEncoders, PlatformFeedSensor};
use crate::fields::{at, v3};
use hitch_core::ParamError;
use hitch_core::tether::{PlatformMotion, TetherModel};
use hitch_dynamics::platform::{AtRest, Oscillation, RectanglePatrol, ShipDeck};
use hitch_sim::SimError;
use hitch_sim::feedback::NoisyTruth;
use hitch_trajectory::tether::PatrolTimes;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// `[tether]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TetherSpec {
    /// Winch inertia `J_W` (kg·m²).
    pub winch_inertia: f64,
    /// Winch drum radius `r_W` (m).
    pub winch_radius: f64,
    /// Winch torque `τ_W` (N·m); exclusive with `steady_link_force`.
    pub winch_torque: Option<f64>,
    /// The steady link force `f_L*` the winch is designed for (N): `τ_W = −f* r_W`.
    pub steady_link_force: Option<f64>,
    /// First-order lag on the ideal thrust and torque (s).
    pub wrench_lag: f64,
    /// Below this length the plant reports `tether_singularity` (m).
    pub min_length: f64,
    /// Beyond this azimuth the plant reports `tether_singularity` (deg).
    pub max_azimuth_deg: f64,
    /// `q(0) − q_d(0)`: `[l (m), φ (deg), δ (deg)]`.
    pub initial_offset: [f64; 3],
    /// The platform.
    pub platform: PlatformSpec,
    /// The link-coordinate reference.
    pub reference: TetherReferenceSpec,
    /// Encoder noise.
    pub encoders: LinkEncoders,
    /// Encoder period (s), a whole multiple of the physics step; default the control period.
    pub encoder_period: Option<f64>,
    /// Noise of the platform's feed.
    pub platform_feed: PlatformFeedSensor,
    /// Noise on the vehicle state the controller sees (position, velocity, attitude, rate).
    pub state_noise: Option<NoisyTruth>,
    /// Relative errors of the controller's model.
    pub model_error: ModelErrorSpec,
    /// Scoring.
    pub score: ScoreSpec,
}

impl Default for TetherSpec {
    fn default() -> Self {
        Self {
            winch_inertia: 0.15,
            winch_radius: 0.2,
            winch_torque: None,
            steady_link_force: None,
            wrench_lag: 0.0,
            min_length: 0.05,
            max_azimuth_deg: 80.0,
            initial_offset: [0.0; 3],
            platform: PlatformSpec::default(),
            reference: TetherReferenceSpec::default(),
            encoders: LinkEncoders::ideal(),
            encoder_period: None,
            platform_feed: PlatformFeedSensor::default(),
            state_noise: None,
            model_error: ModelErrorSpec::default(),
            score: ScoreSpec::default(),
        }
    }
}

/// `[tether.platform]`; see the module docs.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlatformSpec {
    /// `"at_rest"`, `"patrol"` or `"ship_deck"`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Position (m): the resting platform's, the ship's at `t = 0`.
    pub position: [f64; 3],
    /// Heading (deg).
    pub yaw_deg: f64,
    /// Patrol: the rectangle's first corner (m).
    pub corner: [f64; 3],
    /// Patrol: sides along x and y (m).
    pub size: [f64; 2],
    /// Speed (m/s): the patrol's; the ship's forward speed.
    pub speed: Option<f64>,
    /// Patrol: duration of a quarter turn (s).
    pub corner_time: f64,
    /// Ship: heave `[amplitude (m), period (s), phase (rad)]`.
    pub heave: [f64; 3],
    /// Ship: roll `[amplitude (deg), period (s), phase (rad)]`.
    pub roll_deg: [f64; 3],
    /// Ship: pitch `[amplitude (deg), period (s), phase (rad)]`.
    pub pitch_deg: [f64; 3],
}

impl Default for PlatformSpec {
    fn default() -> Self {
        let sea = ShipDeck::moderate_sea();
        let osc = |o: Oscillation, k: f64| [o.amplitude * k, o.period, o.phase];
        Self {
            kind: "at_rest".into(),
            position: [0.0; 3],
            yaw_deg: 0.0,
            corner: [-2.0, -1.0, 0.0],
            size: [4.0, 2.0],
            speed: None,
            corner_time: 6.0,
            heave: osc(sea.heave, 1.0),
            roll_deg: osc(sea.roll, 180.0 / std::f64::consts::PI),
            pitch_deg: osc(sea.pitch, 180.0 / std::f64::consts::PI),
        }
    }
}

impl PlatformSpec {
    /// The platform's motion.
    pub fn build(&self) -> Result<Arc<dyn PlatformMotion>, SimError> {
        let p = v3(self.position);
        hitch_core::error::check_vec3("tether.platform.position", &p, false)?;
        hitch_core::error::check_finite("tether.platform.yaw_deg", self.yaw_deg)?;
        let yaw = self.yaw_deg.to_radians();
        Ok(match self.kind.as_str() {
            "at_rest" => {
                Arc::new(AtRest { p_w: p, q_wc: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) })
            }
            "patrol" => Arc::new(
                RectanglePatrol::new(
                    v3(self.corner),
                    self.size[0],
                    self.size[1],
                    self.speed.unwrap_or(0.25),
                    self.corner_time,
                )
                .map_err(|mut e| {
                    // The file gives the sides as `size = [x, y]`.
                    e.field = match e.field.as_str() {
                        "length_x" => "size[0]".into(),
                        "length_y" => "size[1]".into(),
                        _ => e.field,
                    };
                    SimError::Param(e.within("tether.platform"))
                })?,
            ),
            "ship_deck" => {
                let osc =
                    |a: [f64; 3], k: f64| Oscillation { amplitude: a[0] * k, period: a[1], phase: a[2] };
                let deg = std::f64::consts::PI / 180.0;
                let s = ShipDeck {
                    p0: p,
                    heading: yaw,
                    speed: self.speed.unwrap_or(0.0),
                    heave: osc(self.heave, 1.0),
                    roll: osc(self.roll_deg, deg),
                    pitch: osc(self.pitch_deg, deg),
                };
                s.validate().map_err(at("tether.platform"))?;
                Arc::new(s)
            }
            other => {
                return Err(ParamError::new(
                    "tether.platform.type",
                    format!("{other:?}"),
                    "\"at_rest\", \"patrol\" or \"ship_deck\"",
                )
                .into());
            }
        })
    }
}

/// `[tether.reference]`; see the module docs.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TetherReferenceSpec {
    /// `"patrol"`, `"hold"` or `"plan"`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Yaw (deg).
    pub yaw_deg: f64,
    /// Hold: `[l (m), φ (deg), δ (deg)]`.
    pub q: [f64; 3],
    /// Patrol: end of the take-off (s).
    pub t_circ: f64,
    /// Patrol: the link length the take-off starts from (m; the paper's figures: 0.5).
    pub takeoff_length: f64,
    /// Patrol: the link length the landing ends at (m; the paper's figures: 0.3).
    pub landing_length: f64,
    /// Patrol: start of the landing (s).
    pub t_land: f64,
    /// Patrol: end (s).
    pub t_end: f64,
    /// Plan: waypoints `[l (m), φ (deg), δ (deg)]`.
    pub waypoints: Vec<[f64; 3]>,
    /// Plan: segment durations (s).
    pub durations: Vec<f64>,
    /// Plan: smallest link force (N).
    pub f_min: f64,
    /// Plan: largest link force (N).
    pub f_max: f64,
}

impl Default for TetherReferenceSpec {
    fn default() -> Self {
        let p = PatrolTimes::paper();
        Self {
            kind: "hold".into(),
            yaw_deg: 0.0,
            q: [2.0, 60.0, 0.0],
            t_circ: p.t_circ,
            takeoff_length: hitch_trajectory::tether::PATROL_TAKEOFF_LENGTH,
            landing_length: hitch_trajectory::tether::PATROL_LANDING_LENGTH,
            t_land: p.t_land,
            t_end: p.t_end,
            waypoints: Vec::new(),
            durations: Vec::new(),
            f_min: 2.0,
            f_max: 8.0,
        }
    }
}

/// `[tether.model_error]`: relative errors of the controller's model parameters (`m = m_true
/// (1 + e)`); `all` sets every one not given.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ModelErrorSpec {
    /// Every parameter's error (when its own is not given).
    pub all: Option<f64>,
    /// Vehicle mass.
    pub mass: Option<f64>,
    /// Vehicle inertia (every axis).
    pub inertia: Option<f64>,
    /// Winch inertia.
    pub winch_inertia: Option<f64>,
    /// Winch radius.
    pub winch_radius: Option<f64>,
    /// Winch torque.
    pub winch_torque: Option<f64>,
}

impl ModelErrorSpec {
    /// The controller's model from the true one.
    pub fn apply(&self, m: &TetherModel) -> Result<TetherModel, SimError> {
        let e = |name: &str, v: Option<f64>| -> Result<f64, SimError> {
            let x = v.or(self.all).unwrap_or(0.0);
            if !(x.is_finite() && x > -1.0) {
                return Err(ParamError::new(
                    format!("tether.model_error.{name}"),
                    x,
                    "a finite number > -1 (relative)",
                )
                .into());
            }
            Ok(1.0 + x)
        };
        let out = TetherModel {
            mass: m.mass * e("mass", self.mass)?,
            inertia: m.inertia * e("inertia", self.inertia)?,
            winch_inertia: m.winch_inertia * e("winch_inertia", self.winch_inertia)?,
            winch_radius: m.winch_radius * e("winch_radius", self.winch_radius)?,
            winch_torque: m.winch_torque * e("winch_torque", self.winch_torque)?,
            gravity: m.gravity,
        };
        out.validate().map_err(at("tether.model_error"))?;
        Ok(out)
    }
}

/// `[tether.score]`.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreSpec {
    /// Errors are scored from this time on (s).
    pub transient: f64,
    /// The window of the convergence-rate fit (s).
    pub fit_window: [f64; 2],
}

impl Default for ScoreSpec {
    fn default() -> Self {
        Self { transient: 10.0, fit_window: [3.0, 10.0] }
    }
}
