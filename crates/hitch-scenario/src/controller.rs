//! `[controller]`: the controller stack and its gains.
//!
//! `type = "freyja"` flies Freyja's LQG controller ([`FreyjaController`]) over the cascade's
//! inversion, attitude, rate and allocation layers. Its fields (defaults: the open-source
//! Freyja's):
//!
//! ```toml
//! [controller]
//! type = "freyja"
//! model_mass = 1.3                 # the inversion's mass (model error when ≠ the vehicle's)
//! q = [1.0, 1.0, 8.0, 0.01, 0.01, 0.1, 1.0]   # LQR state weights [p, v, ψ]
//! r = [0.8, 0.8, 0.8, 1.0]                    # LQR input weights [a, ψ̇]
//! lqr_design = "continuous"        # or "discrete" (for rates.control_period)
//! bias_compensation = true
//! bias_compensation_from = 30.0    # off before 30 s, on after (optional)
//! feedforward = true
//! [controller.observer]
//! period = 0.02                    # a whole multiple of rates.control_period
//! process_noise = [0.1, 0.2, 0.8]  # per-step covariance of p, v, b
//! measurement_noise = [0.2, 0.3]   # covariance of p, v
//! bias_limit = [2.0, 2.0, 3.0]     # m/s²
//! ramp_time = 1.5                  # s
//! always_on = false                # true: observe while compensation is off too
//! ```

use crate::Scenario;
use crate::fields::{at, v3};
use hitch_control::bias_observer::BiasObserverParams;
use hitch_control::freyja::{FreyjaController, FreyjaParams, LqrDesign, Switch};
use hitch_control::prelude::*;
use hitch_core::ParamError;
use hitch_core::error::{check_positive, check_range, check_vec3};
use hitch_sim::SimError;
use serde::{Deserialize, Serialize};

pub use crate::stacks::ControllerInfo;

/// `[controller]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// The controller stack: a generic one ([`crate::stacks::GENERIC`]: `"se3"`, `"cascade"`,
    /// `"freyja"`, `"euler_pid"`, `"quad_backstepping"`, `"quad_hierarchical"`) or one of the
    /// plant family's own (`hitch list` shows which fit each plant); empty: the family's default.
    #[serde(rename = "type")]
    pub kind: String,
    /// `"family"` (the default): `type` as the plant's family wires it; `"generic"`: the generic
    /// stack of that name even where the family wires the name its own way (the slung load's
    /// `se3`, `quad_backstepping` and `quad_hierarchical` follow the load's reference raised by
    /// the cable, on the vehicle's and the load's mass; generic, they follow `[reference]` on
    /// the controller's model, the load a disturbance they do not model).
    #[serde(skip_serializing_if = "is_family_wiring")]
    pub wiring: String,
    /// SE(3) gain preset: `"auto"` (by vehicle), `"crazyflie_100hz"`, `"rotorpy_crazyflie"`,
    /// `"medium_quad"`.
    pub gains: String,
    /// Position gains (1/s²), overriding the preset (SE(3), and the cascade's position PD).
    pub kp: Option<[f64; 3]>,
    /// Velocity gains (1/s) (SE(3), and the cascade's position PD).
    pub kv: Option<[f64; 3]>,
    /// SE(3) attitude gains (1/s²).
    pub kr: Option<[f64; 3]>,
    /// SE(3) rate gains (1/s).
    pub kw: Option<[f64; 3]>,
    /// Use the flatness body-rate feedforward.
    pub rate_feedforward: bool,
    /// Controller's model mass (kg), when it differs from the plant's (model error).
    pub model_mass: Option<f64>,
    /// Compensate rotor drag in the SE(3) controller with the linear drag the vehicle's
    /// `rotor_drag` implies at hover (`n ω_hover k / m` per body axis).
    pub drag_compensation: bool,
    /// Cascade: attitude gain (1/s).
    pub attitude_gain: [f64; 3],
    /// Cascade: body-rate gain (1/s).
    pub rate_gain: [f64; 3],
    /// Cascade: body-rate limit (rad/s).
    pub max_rate: [f64; 3],
    /// Cascade: largest commanded tilt (deg).
    pub max_tilt_deg: f64,
    /// Freyja: LQR state weights `[p (3), v (3), ψ]`.
    pub q: [f64; 7],
    /// Freyja: LQR input weights `[a (3), ψ̇]`.
    pub r: [f64; 4],
    /// Freyja: `"continuous"` or `"discrete"` Riccati equation.
    pub lqr_design: String,
    /// Freyja: bias compensation on.
    pub bias_compensation: bool,
    /// Freyja: bias compensation off before this time (s) and on after it.
    pub bias_compensation_from: Option<f64>,
    /// Freyja: acceleration feedforward on.
    pub feedforward: bool,
    /// Freyja: the bias observer.
    pub observer: ObserverSpec,
    /// Tether DFL: the poles of each of `l, φ, δ` (default the paper's −0.5, −1, −1.5, −2).
    pub poles: Option<[f64; 4]>,
    /// Tether DFL: the yaw poles (default −0.5, −1).
    pub yaw_poles: Option<[f64; 2]>,
    /// Tether DFL: integral action on `l, φ, δ`, adding this pole to their error dynamics
    /// ([`hitch_control::tether_dfl::TetherGains::from_poles_with_integral`]; ours, off by
    /// default as in the paper).
    pub integral_pole: Option<f64>,
}

/// `[controller.observer]`: Freyja's bias observer ([`BiasObserverParams`]) and the fade-in of
/// its compensation.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverSpec {
    /// Observer period (s), a whole multiple of `rates.control_period`.
    pub period: f64,
    /// Per-step process-noise covariance of `[p, v, b]`.
    pub process_noise: [f64; 3],
    /// Measurement-noise covariance of `[p, v]`.
    pub measurement_noise: [f64; 2],
    /// Bias clamp per axis (m/s²).
    pub bias_limit: [f64; 3],
    /// Compensation fade-in time (s).
    pub ramp_time: f64,
    /// Run the observer while compensation is off too (default off, as Freyja).
    pub always_on: bool,
}

impl Default for ObserverSpec {
    fn default() -> Self {
        let p = BiasObserverParams::freyja();
        Self {
            period: p.period,
            process_noise: p.process_noise,
            measurement_noise: p.measurement_noise,
            bias_limit: p.bias_limit.into(),
            ramp_time: FreyjaParams::default().ramp_time,
            always_on: false,
        }
    }
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: String::new(),
            wiring: "family".into(),
            gains: "auto".into(),
            kp: None,
            kv: None,
            kr: None,
            kw: None,
            rate_feedforward: true,
            model_mass: None,
            drag_compensation: true,
            // The lowering layers' defaults: `hitch_control::layers::LoweringGains::default()`
            // (tests/parts.rs holds them equal).
            attitude_gain: [8.0, 8.0, 4.0],
            rate_gain: [25.0, 25.0, 12.0],
            max_rate: [6.0, 6.0, 3.0],
            max_tilt_deg: 35.0,
            q: FreyjaParams::default().q,
            r: FreyjaParams::default().r,
            lqr_design: "continuous".into(),
            bias_compensation: true,
            bias_compensation_from: None,
            feedforward: true,
            observer: ObserverSpec::default(),
            poles: None,
            yaw_poles: None,
            integral_pole: None,
        }
    }
}

fn is_family_wiring(w: &str) -> bool {
    w == "family"
}

impl ControllerSpec {
    /// The tether DFL's gains: `poles` (default the paper's), `yaw_poles`, and integral action
    /// with `integral_pole` when given; errors name the field.
    pub fn tether_gains(&self) -> Result<hitch_control::tether_dfl::TetherGains, SimError> {
        use hitch_control::tether_dfl::TetherGains;
        let (poles, yaw) =
            (self.poles.unwrap_or([-0.5, -1.0, -1.5, -2.0]), self.yaw_poles.unwrap_or([-0.5, -1.0]));
        match self.integral_pole {
            None => TetherGains::from_poles(poles, yaw),
            Some(p) => TetherGains::from_poles_with_integral(poles, p, yaw),
        }
        .map_err(at("controller"))
    }

    /// Check the fields.
    pub fn validate(&self) -> Result<(), SimError> {
        let c = self;
        match c.wiring.as_str() {
            "family" => {}
            "generic" if crate::stacks::GENERIC.iter().any(|g| g.name == c.kind) => {}
            "generic" => {
                return Err(ParamError::new(
                    "controller.wiring",
                    "\"generic\"",
                    format!("\"family\" for controller.type {:?}, which is not a generic stack", c.kind),
                )
                .into());
            }
            other => {
                return Err(ParamError::new(
                    "controller.wiring",
                    format!("{other:?}"),
                    "\"family\" or \"generic\"",
                )
                .into());
            }
        }
        if c.poles.is_some() || c.yaw_poles.is_some() || c.integral_pole.is_some() {
            c.tether_gains()?;
        }
        if c.lqr_design != "continuous" && c.lqr_design != "discrete" {
            return Err(ParamError::new(
                "controller.lqr_design",
                format!("{:?}", c.lqr_design),
                "\"continuous\" or \"discrete\"",
            )
            .into());
        }
        for (name, k) in [("kp", c.kp), ("kv", c.kv), ("kr", c.kr), ("kw", c.kw)] {
            if let Some(k) = k {
                check_vec3(&format!("controller.{name}"), &v3(k), true)?;
            }
        }
        if let Some(m) = c.model_mass {
            check_positive("controller.model_mass", m)?;
        }
        check_vec3("controller.attitude_gain", &v3(c.attitude_gain), true)?;
        check_vec3("controller.rate_gain", &v3(c.rate_gain), true)?;
        check_vec3("controller.max_rate", &v3(c.max_rate), true)?;
        check_range("controller.max_tilt_deg", c.max_tilt_deg, 1.0, 89.0)?;
        Ok(())
    }
}

impl Scenario {
    /// Freyja's parameters from `[controller]` (its LQR weights, design, switches and observer);
    /// `control_period` is the period a discrete design is made for.
    pub fn freyja_params(&self) -> Result<FreyjaParams, SimError> {
        let c = &self.file.controller;
        let o = &c.observer;
        let design = if c.lqr_design == "discrete" {
            LqrDesign::Discrete { period: self.config.control_period }
        } else {
            LqrDesign::Continuous
        };
        let bias_compensation = match c.bias_compensation_from {
            Some(t) if c.bias_compensation => Switch::on_from(t),
            _ => Switch::constant(c.bias_compensation),
        };
        Ok(FreyjaParams {
            q: c.q,
            r: c.r,
            design,
            observer: BiasObserverParams {
                period: o.period,
                process_noise: o.process_noise,
                measurement_noise: o.measurement_noise,
                bias_limit: v3(o.bias_limit),
                ..BiasObserverParams::freyja()
            },
            bias_compensation,
            feedforward: Switch::constant(c.feedforward),
            ramp_time: o.ramp_time,
            observer_always_on: o.always_on,
        })
    }

    /// Freyja's controller from `[controller]`; errors name the field (`controller.r[1]`).
    pub fn freyja(&self) -> Result<FreyjaController, SimError> {
        FreyjaController::new(self.freyja_params()?).map_err(|e| match e {
            hitch_control::freyja::FreyjaError::Param(mut p) => {
                // Name the fields as the file does.
                p.field = match p.field.as_str() {
                    "ramp_time" => "observer.ramp_time".into(),
                    "bias_compensation[0]" => "bias_compensation_from".into(),
                    _ => p.field,
                };
                SimError::Param(p.within("controller"))
            }
            other => SimError::Scenario(format!("controller: {other}")),
        })
    }

    /// The controller's vehicle model (plant mass unless `controller.model_mass` is set), with
    /// the rotor-drag compensation when `controller.drag_compensation` is on: the linear drag
    /// the vehicle's `rotor_drag` implies at hover, `n ω_hover k / m` per body axis.
    pub fn model(&self) -> Result<VehicleModel, SimError> {
        let c = &self.file.controller;
        let m = c.model_mass.unwrap_or(self.params.mass);
        let mut model = VehicleModel::new(m, self.params.inertia.diagonal()).map_err(at("controller"))?;
        model.gravity = self.gravity;
        if !c.drag_compensation {
            return Ok(model);
        }
        let p = &self.params;
        let d = p.rotor_drag * (p.rotors as f64 * p.hover_rotor_speed(self.gravity) / m);
        model.with_drag(d).map_err(at("controller"))
    }

    /// The SE(3) gains: the preset ([`Se3Gains::preset`]; `"auto"` picks one by vehicle) with
    /// the overrides.
    pub fn se3_gains(&self) -> Result<Se3Gains, SimError> {
        let c = &self.file.controller;
        let name = match c.gains.as_str() {
            "auto" if self.file.vehicle.preset == "crazyflie" => "rotorpy_crazyflie",
            "auto" => "medium_quad",
            other => other,
        };
        let mut g = Se3Gains::preset(name).ok_or_else(|| {
            let mut valid = vec!["auto"];
            valid.extend_from_slice(Se3Gains::PRESETS);
            SimError::from(ParamError::new(
                "controller.gains",
                format!("{:?}", c.gains),
                format!("one of {valid:?}"),
            ))
        })?;
        if let Some(k) = c.kp {
            g.kp = v3(k);
        }
        if let Some(k) = c.kv {
            g.kv = v3(k);
        }
        if let Some(k) = c.kr {
            g.kr = v3(k);
        }
        if let Some(k) = c.kw {
            g.kw = v3(k);
        }
        Ok(g)
    }
}
