//! `[vehicle]`: the multirotor's parameters, a preset with overrides.

use crate::fields::{at, v3};
use hitch_core::ParamError;
use hitch_dynamics::{MultirotorParams, params};
use hitch_sim::SimError;
use serde::{Deserialize, Serialize};

/// `[vehicle]`: a preset with optional overrides.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// `crazyflie`, `generic_1kg` or `f450`.
    pub preset: String,
    /// Mass (kg).
    pub mass: Option<f64>,
    /// Diagonal inertia (kg·m²).
    pub inertia: Option<[f64; 3]>,
    /// Arm length (m).
    pub arm_length: Option<f64>,
    /// Rotor count (4, 6 or 8).
    pub rotors: Option<usize>,
    /// Thrust coefficient (N/(rad/s)²).
    pub k_thrust: Option<f64>,
    /// Torque coefficient (N·m/(rad/s)²).
    pub k_torque: Option<f64>,
    /// Motor time constant (s).
    pub motor_tau: Option<f64>,
    /// Min rotor speed (rad/s).
    pub rotor_speed_min: Option<f64>,
    /// Max rotor speed (rad/s).
    pub rotor_speed_max: Option<f64>,
    /// Linear drag (N/(m/s)), body axes.
    pub drag_linear: Option<[f64; 3]>,
    /// Quadratic drag (N/(m/s)²), body axes.
    pub drag_quadratic: Option<[f64; 3]>,
    /// Rotor drag `[k_d, k_d, k_z]` (N/(rad/s · m/s)).
    pub rotor_drag: Option<[f64; 3]>,
    /// `"rotors"` (allocation + motors, default) or `"ideal"` (thrust + torque applied as commanded).
    #[serde(default = "default_actuation")]
    pub actuation: String,
}

fn default_actuation() -> String {
    "rotors".into()
}

impl VehicleSpec {
    /// This spec with every parameter the preset supplies written out (`p` from
    /// [`Self::params`]): the same vehicle, with each field present for a campaign to vary.
    pub fn resolved(&self, p: &MultirotorParams) -> Self {
        let d = p.inertia.diagonal();
        Self {
            preset: self.preset.clone(),
            mass: Some(p.mass),
            inertia: Some([d.x, d.y, d.z]),
            arm_length: Some(p.arm_length),
            rotors: Some(p.rotors),
            k_thrust: Some(p.k_thrust),
            k_torque: Some(p.k_torque),
            motor_tau: Some(p.motor_tau),
            rotor_speed_min: Some(p.rotor_speed_min),
            rotor_speed_max: Some(p.rotor_speed_max),
            drag_linear: Some(p.drag_linear.into()),
            drag_quadratic: Some(p.drag_quadratic.into()),
            rotor_drag: Some(p.rotor_drag.into()),
            actuation: self.actuation.clone(),
        }
    }

    /// The plant parameters: preset, then overrides; validated, and able to lift themselves
    /// under gravity `g`.
    pub fn params(&self, g: f64) -> Result<MultirotorParams, SimError> {
        let mut p = params::by_name(&self.preset).ok_or_else(|| {
            SimError::Param(ParamError::new(
                "vehicle.preset",
                format!("{:?}", self.preset),
                format!("one of {:?}", params::PRESETS),
            ))
        })?;
        macro_rules! set {
            ($($f:ident),*) => {$( if let Some(v) = self.$f { p.$f = v; } )*};
        }
        set!(mass, arm_length, rotors, k_thrust, k_torque, motor_tau, rotor_speed_min, rotor_speed_max);
        if let Some(j) = self.inertia {
            p.inertia = nalgebra::Matrix3::from_diagonal(&v3(j));
        }
        if let Some(d) = self.drag_linear {
            p.drag_linear = v3(d);
        }
        if let Some(d) = self.drag_quadratic {
            p.drag_quadratic = v3(d);
        }
        if let Some(d) = self.rotor_drag {
            p.rotor_drag = v3(d);
        }
        p.validate_flyable(g).map_err(at("vehicle"))?;
        Ok(p)
    }
}
