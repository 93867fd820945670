//! `[controller]`: the controller stack and its gains.

use super::Scenario;
use super::fields::{at, v3};
use crate::SimError;
use hitch_control::prelude::*;
use hitch_core::ParamError;
use hitch_core::error::{check_positive, check_range, check_vec3};
use serde::{Deserialize, Serialize};

/// `[controller]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// `"se3"` (geometric SE(3) → allocation) or `"cascade"` (position PD → inversion →
    /// attitude → rate → allocation).
    #[serde(rename = "type")]
    pub kind: String,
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
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: "se3".into(),
            gains: "auto".into(),
            kp: None,
            kv: None,
            kr: None,
            kw: None,
            rate_feedforward: true,
            model_mass: None,
            drag_compensation: true,
            attitude_gain: [8.0, 8.0, 4.0],
            rate_gain: [25.0, 25.0, 12.0],
            max_rate: [6.0, 6.0, 3.0],
            max_tilt_deg: 35.0,
        }
    }
}

impl ControllerSpec {
    /// Check the fields.
    pub fn validate(&self) -> Result<(), SimError> {
        let c = self;
        if c.kind != "se3" && c.kind != "cascade" {
            return Err(ParamError::new(
                "controller.type",
                format!("{:?}", c.kind),
                "\"se3\" or \"cascade\"",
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
