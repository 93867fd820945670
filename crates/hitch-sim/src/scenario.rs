//! Scenario files: one TOML file describes a run (vehicle, controller stack, estimator and
//! sensors, disturbances, reference, initial state, rates, duration, seed, limits).
//!
//! Loading is strict: an unknown key, a wrong type or a missing field is an error from the
//! parser (with line and column), and every value is then checked against its valid range;
//! that error names the field (dotted path), the value and the range. Angles may be given in
//! degrees with `*_deg` fields. A minimal file:
//!
//! ```toml
//! name = "hover"
//! duration = 5.0
//! [vehicle]
//! preset = "generic_1kg"
//! [reference]
//! type = "hover"
//! position = [0.0, 0.0, 1.0]
//! ```
//!
//! Everything else has a default: RK4 at 1 kHz, control at 100 Hz, log at 50 Hz, the SE(3)
//! controller with gains for the preset, truth feedback, no disturbances, seed 0.

use crate::disturbance::{Disturbances, DrydenGust, ForceProfile};
use crate::feedback::{Estimated, Feedback, Truth};
use crate::harness::{DivergenceLimits, Integrator, Rk4, RunResult, SemiImplicitEuler, SimConfig, Simulation};
use crate::sensors::{Imu, ImuParams, Mocap, MocapParams};
use crate::SimError;
use hitch_control::prelude::*;
use hitch_core::error::{check_finite, check_non_negative, check_positive, check_range, check_vec3};
use hitch_core::flatness::flat_attitude;
use hitch_core::{Controller, FlatReference, ParamError, RigidBodyState, ThrustTorqueCmd, Trajectory};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_estimation::mocap_imu::{MocapImuFilter, MocapImuParams};
use hitch_trajectory::{Circle, FigureEight, Hover, SmoothStep};
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Prefix a parameter error with the section it came from.
fn at(section: &str) -> impl Fn(ParamError) -> SimError + '_ {
    move |e| SimError::Param(e.within(section))
}

/// A whole scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name (used for default log file names).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Duration (s).
    pub duration: f64,
    /// RNG seed.
    #[serde(default)]
    pub seed: u64,
    /// Rates and integrator.
    #[serde(default)]
    pub rates: RatesSpec,
    /// The vehicle.
    pub vehicle: VehicleSpec,
    /// The controller stack.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// The estimator and its sensors.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// The reference.
    pub reference: ReferenceSpec,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialSpec,
    /// Wind.
    #[serde(default)]
    pub wind: Option<WindSpec>,
    /// External force profiles.
    #[serde(default)]
    pub forces: Vec<ForceSpec>,
    /// Divergence limits.
    #[serde(default)]
    pub limits: LimitsSpec,
}

/// `[rates]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RatesSpec {
    /// Physics step (s).
    pub physics_dt: f64,
    /// Controller period (s).
    pub control_period: f64,
    /// Log period (s); 0 disables state sampling in the log.
    pub log_period: f64,
    /// `"rk4"` or `"semi_implicit_euler"`.
    pub integrator: String,
}

impl Default for RatesSpec {
    fn default() -> Self {
        Self { physics_dt: 0.001, control_period: 0.01, log_period: 0.02, integrator: "rk4".into() }
    }
}

/// `[vehicle]`: a preset with optional overrides.
#[derive(Debug, Clone, Deserialize)]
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
    /// The plant parameters: preset, then overrides; validated.
    pub fn params(&self) -> Result<MultirotorParams, SimError> {
        let mut p = params::by_name(&self.preset).ok_or_else(|| {
            SimError::Param(ParamError::new("vehicle.preset", format!("{:?}", self.preset), format!("one of {:?}", params::PRESETS)))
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
        p.validate().map_err(at("vehicle"))?;
        Ok(p)
    }
}

/// `[controller]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSpec {
    /// `"se3"` (geometric SE(3) → allocation) or `"cascade"` (position PD → inversion →
    /// attitude → rate → allocation).
    #[serde(rename = "type")]
    pub kind: String,
    /// SE(3) gain preset: `"auto"` (by vehicle), `"crazyflie_100hz"`, `"rotorpy_crazyflie"`,
    /// `"medium_quad"`.
    pub gains: String,
    /// SE(3) position gains (1/s²), overriding the preset.
    pub kp: Option<[f64; 3]>,
    /// SE(3) velocity gains (1/s).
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

/// `[estimator]` and its sensors.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSpec {
    /// `"truth"` (ideal state) or `"mocap_imu"` ([`MocapImuFilter`] fed by IMU + mocap).
    #[serde(rename = "type")]
    pub kind: String,
    /// IMU.
    pub imu: ImuSpec,
    /// Motion capture.
    pub mocap: MocapSpec,
    /// Attitude complementary gain per mocap sample.
    pub attitude_gain: f64,
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self { kind: "truth".into(), imu: ImuSpec::default(), mocap: MocapSpec::default(), attitude_gain: 0.05 }
    }
}

/// `[estimator.imu]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuSpec {
    /// Sample period (s).
    pub period: f64,
    /// Gyro noise density (rad/s/√Hz).
    pub gyro_noise_density: f64,
    /// Gyro bias random walk (rad/s²/√Hz).
    pub gyro_bias_random_walk: f64,
    /// Accelerometer noise density (m/s²/√Hz).
    pub accel_noise_density: f64,
    /// Accelerometer bias random walk (m/s³/√Hz).
    pub accel_bias_random_walk: f64,
    /// Lever arm in the body frame (m).
    pub lever_arm: [f64; 3],
}

impl Default for ImuSpec {
    fn default() -> Self {
        let p = ImuParams::consumer_mems();
        Self {
            period: 0.005,
            gyro_noise_density: p.gyro_noise_density,
            gyro_bias_random_walk: p.gyro_bias_random_walk,
            accel_noise_density: p.accel_noise_density,
            accel_bias_random_walk: p.accel_bias_random_walk,
            lever_arm: [0.0; 3],
        }
    }
}

/// `[estimator.mocap]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MocapSpec {
    /// Sample period (s).
    pub period: f64,
    /// Position noise std (m).
    pub position_std: f64,
    /// Attitude noise std (rad).
    pub attitude_std: f64,
    /// Latency (s).
    pub latency: f64,
}

impl Default for MocapSpec {
    fn default() -> Self {
        let m = MocapParams::optical();
        Self { period: 0.01, position_std: m.position_std, attitude_std: m.attitude_std, latency: m.latency }
    }
}

/// `[reference]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "snake_case")]
pub enum ReferenceSpec {
    /// Hold a point.
    Hover {
        /// Position (m).
        position: [f64; 3],
        /// Heading (deg).
        #[serde(default)]
        yaw_deg: f64,
    },
    /// Smoothed step.
    Step {
        /// Start (m).
        from: [f64; 3],
        /// End (m).
        to: [f64; 3],
        /// Onset (s).
        #[serde(default)]
        t0: f64,
        /// Transition time (s).
        duration: f64,
        /// Heading (deg).
        #[serde(default)]
        yaw_deg: f64,
    },
    /// Circle.
    Circle {
        /// Centre (m).
        center: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Period (s).
        period: f64,
        /// Ramp-in (s).
        #[serde(default)]
        ramp: f64,
        /// Heading (deg).
        #[serde(default)]
        yaw_deg: f64,
    },
    /// Figure-eight.
    FigureEight {
        /// Centre (m).
        center: [f64; 3],
        /// Half-length along x (m).
        a: f64,
        /// Width along y (m).
        b: f64,
        /// Vertical excursion (m).
        #[serde(default)]
        h: f64,
        /// Period (s).
        period: f64,
        /// Ramp-in (s).
        #[serde(default)]
        ramp: f64,
        /// Heading (deg).
        #[serde(default)]
        yaw_deg: f64,
    },
}

/// A built reference: any of the primitives.
#[derive(Debug, Clone, Copy)]
pub enum AnyReference {
    /// Hover.
    Hover(Hover),
    /// Step.
    Step(SmoothStep),
    /// Circle.
    Circle(Circle),
    /// Figure-eight.
    FigureEight(FigureEight),
}

impl Trajectory for AnyReference {
    type Output = FlatReference;
    #[inline]
    fn eval(&self, t: f64) -> FlatReference {
        match self {
            Self::Hover(r) => r.eval(t),
            Self::Step(r) => r.eval(t),
            Self::Circle(r) => r.eval(t),
            Self::FigureEight(r) => r.eval(t),
        }
    }
    fn duration(&self) -> f64 {
        match self {
            Self::Hover(r) => r.duration(),
            Self::Step(r) => r.duration(),
            Self::Circle(r) => r.duration(),
            Self::FigureEight(r) => r.duration(),
        }
    }
}

impl ReferenceSpec {
    /// Build and validate.
    pub fn build(&self) -> Result<AnyReference, SimError> {
        let r = match *self {
            Self::Hover { position, yaw_deg } => {
                check_vec3("position", &v3(position), false).map_err(at("reference"))?;
                check_finite("yaw_deg", yaw_deg).map_err(at("reference"))?;
                AnyReference::Hover(Hover { p: v3(position), yaw: yaw_deg.to_radians() })
            }
            Self::Step { from, to, t0, duration, yaw_deg } => {
                let s = SmoothStep { from: v3(from), to: v3(to), yaw_from: yaw_deg.to_radians(), yaw_to: yaw_deg.to_radians(), t0, duration };
                s.validate().map_err(at("reference"))?;
                AnyReference::Step(s)
            }
            Self::Circle { center, radius, period, ramp, yaw_deg } => {
                let c = Circle { center: v3(center), radius, period, ramp, yaw: yaw_deg.to_radians() };
                c.validate().map_err(at("reference"))?;
                AnyReference::Circle(c)
            }
            Self::FigureEight { center, a, b, h, period, ramp, yaw_deg } => {
                let e = FigureEight { center: v3(center), a, b, h, period, ramp, yaw: yaw_deg.to_radians() };
                e.validate().map_err(at("reference"))?;
                AnyReference::FigureEight(e)
            }
        };
        Ok(r)
    }
}

/// `[initial]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSpec {
    /// Start exactly on the reference: position, velocity, and the attitude and body rate the
    /// flatness map gives for it.
    pub start_on_reference: bool,
    /// Position (m); default: the reference position at t = 0.
    pub position: Option<[f64; 3]>,
    /// Velocity (m/s).
    pub velocity: [f64; 3],
    /// Heading (deg).
    pub yaw_deg: f64,
}

impl Default for InitialSpec {
    fn default() -> Self {
        Self { start_on_reference: false, position: None, velocity: [0.0; 3], yaw_deg: 0.0 }
    }
}

/// `[wind]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSpec {
    /// Steady wind (m/s), world frame.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Dryden gusts.
    pub dryden: Option<DrydenSpec>,
}

/// `[wind.dryden]`: explicit intensities and scales, or MIL-HDBK-1797 low-altitude values.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrydenSpec {
    /// Intensities (m/s); with `length`.
    pub sigma: Option<[f64; 3]>,
    /// Scale lengths (m); with `sigma`.
    pub length: Option<[f64; 3]>,
    /// Height for the low-altitude model (m); with `wind20`.
    pub height: Option<f64>,
    /// Wind speed at 20 ft for the low-altitude model (m/s).
    pub wind20: Option<f64>,
    /// Airspeed for the time scale (m/s); default max(|steady wind|, 1).
    pub airspeed: Option<f64>,
}

/// `[[forces]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "snake_case")]
pub enum ForceSpec {
    /// Always on.
    Constant {
        /// Force (N).
        force: [f64; 3],
    },
    /// From `t0` on.
    Step {
        /// Onset (s).
        t0: f64,
        /// Force (N).
        force: [f64; 3],
    },
    /// During `[t0, t0 + duration)`.
    Pulse {
        /// Onset (s).
        t0: f64,
        /// Duration (s).
        duration: f64,
        /// Force (N).
        force: [f64; 3],
    },
    /// Sinusoid.
    Sine {
        /// Amplitude (N).
        amplitude: [f64; 3],
        /// Frequency (Hz).
        frequency: f64,
        /// Phase (deg).
        #[serde(default)]
        phase_deg: f64,
    },
}

/// `[limits]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsSpec {
    /// Largest speed (m/s).
    pub max_speed: f64,
    /// Largest tilt (deg).
    pub max_tilt_deg: f64,
    /// Ground height (m); `nan` or absent: no ground.
    pub ground_z: Option<f64>,
    /// Largest distance from the reference (m).
    pub max_pos_err: f64,
}

impl Default for LimitsSpec {
    fn default() -> Self {
        let d = DivergenceLimits::default();
        Self { max_speed: d.max_speed, max_tilt_deg: d.max_tilt.to_degrees(), ground_z: None, max_pos_err: d.max_pos_err }
    }
}

/// A loaded, validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file as parsed.
    pub file: ScenarioFile,
    /// The plant parameters.
    pub params: MultirotorParams,
    /// The reference.
    pub reference: AnyReference,
    /// Harness configuration.
    pub config: SimConfig,
    /// Disturbances.
    pub disturbances: Disturbances,
    /// Initial rigid-body state.
    pub initial: RigidBodyState,
}

/// Options of one run.
#[derive(Default)]
pub struct RunOptions {
    /// Write an MCAP log here.
    pub out: Option<PathBuf>,
    /// Override the scenario's seed.
    pub seed: Option<u64>,
    /// Keep a trace for plots, sampled at this period (s).
    pub trace_period: Option<f64>,
    /// Stop cleanly when set.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Progress callback (fraction done).
    pub progress: Option<Box<dyn FnMut(f64)>>,
}

impl Scenario {
    /// Read and validate a scenario file.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
        Self::from_toml(&text).map_err(|e| match e {
            SimError::Scenario(m) => SimError::Scenario(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parse and validate scenario text.
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| SimError::Scenario(e.to_string()))?;
        Self::from_file(file)
    }

    /// Validate a parsed file.
    pub fn from_file(file: ScenarioFile) -> Result<Self, SimError> {
        check_positive("duration", file.duration)?;
        let r = &file.rates;
        check_positive("rates.physics_dt", r.physics_dt)?;
        check_range("rates.physics_dt", r.physics_dt, 1e-6, 0.1)?;
        check_positive("rates.control_period", r.control_period)?;
        check_non_negative("rates.log_period", r.log_period)?;
        if r.integrator != "rk4" && r.integrator != "semi_implicit_euler" {
            return Err(ParamError::new("rates.integrator", format!("{:?}", r.integrator), "\"rk4\" or \"semi_implicit_euler\"").into());
        }
        let params = file.vehicle.params()?;
        if file.vehicle.actuation != "rotors" && file.vehicle.actuation != "ideal" {
            return Err(ParamError::new("vehicle.actuation", format!("{:?}", file.vehicle.actuation), "\"rotors\" or \"ideal\"").into());
        }
        validate_controller(&file.controller)?;
        validate_estimator(&file.estimator)?;
        let reference = file.reference.build()?;
        let l = &file.limits;
        check_positive("limits.max_speed", l.max_speed)?;
        check_range("limits.max_tilt_deg", l.max_tilt_deg, 1.0, 180.0)?;
        check_positive("limits.max_pos_err", l.max_pos_err)?;
        if let Some(g) = l.ground_z {
            check_finite("limits.ground_z", g)?;
        }
        let mut disturbances = Disturbances::default();
        if let Some(w) = &file.wind {
            check_vec3("wind.velocity", &v3(w.velocity), false)?;
            disturbances.wind_w = v3(w.velocity);
            if let Some(d) = &w.dryden {
                let airspeed = d.airspeed.unwrap_or_else(|| disturbances.wind_w.norm().max(1.0));
                let g = match (d.sigma, d.length, d.height, d.wind20) {
                    (Some(s), Some(len), None, None) => DrydenGust::new(v3(s), v3(len), airspeed),
                    (None, None, Some(h), Some(w20)) => DrydenGust::low_altitude(h, w20, airspeed),
                    _ => {
                        return Err(ParamError::new("wind.dryden", "an incomplete set", "either sigma + length, or height + wind20").into());
                    }
                }
                .map_err(at("wind.dryden"))?;
                disturbances.gust = Some(g);
            }
        }
        for (i, f) in file.forces.iter().enumerate() {
            let p = match *f {
                ForceSpec::Constant { force } => ForceProfile::Constant { force: v3(force) },
                ForceSpec::Step { t0, force } => ForceProfile::Step { t0, force: v3(force) },
                ForceSpec::Pulse { t0, duration, force } => ForceProfile::Pulse { t0, duration, force: v3(force) },
                ForceSpec::Sine { amplitude, frequency, phase_deg } => {
                    ForceProfile::Sine { amplitude: v3(amplitude), frequency, phase: phase_deg.to_radians() }
                }
            };
            p.validate().map_err(|e| SimError::Param(e.within(&format!("forces[{i}]"))))?;
            disturbances.forces.push(p);
        }
        let config = SimConfig {
            dt: r.physics_dt,
            duration: file.duration,
            control_period: r.control_period,
            log_period: if r.log_period > 0.0 { Some(r.log_period) } else { None },
            trace_period: None,
            seed: file.seed,
            limits: DivergenceLimits {
                max_speed: l.max_speed,
                max_tilt: l.max_tilt_deg.to_radians(),
                ground_z: l.ground_z,
                max_pos_err: l.max_pos_err,
            },
        };
        // Check every period against the physics step now, so a bad file fails on load.
        crate::harness::steps_per_period("rates.control_period", config.control_period, config.dt)?;
        if let Some(p) = config.log_period {
            crate::harness::steps_per_period("rates.log_period", p, config.dt)?;
        }
        if file.estimator.kind == "mocap_imu" {
            crate::harness::steps_per_period("estimator.imu.period", file.estimator.imu.period, config.dt)?;
            crate::harness::steps_per_period("estimator.mocap.period", file.estimator.mocap.period, config.dt)?;
        }
        let initial = initial_state(&file.initial, &reference)?;
        if let Some(g) = config.limits.ground_z {
            if initial.p_w.z < g {
                return Err(ParamError::new("initial.position[2]", initial.p_w.z, format!(">= limits.ground_z ({g})")).into());
            }
        }
        Ok(Self { file, params, reference, config, disturbances, initial })
    }

    /// The controller's vehicle model (plant mass unless `controller.model_mass` is set).
    pub fn model(&self) -> Result<VehicleModel, SimError> {
        let c = &self.file.controller;
        let m = c.model_mass.unwrap_or(self.params.mass);
        let model = VehicleModel::new(m, self.params.inertia.diagonal()).map_err(at("controller"))?;
        if !c.drag_compensation {
            return Ok(model);
        }
        let p = &self.params;
        let w_hover = (p.mass * hitch_core::GRAVITY / (p.rotors as f64 * p.k_thrust)).sqrt();
        let d = p.rotor_drag * (p.rotors as f64 * w_hover / m);
        model.with_drag(d).map_err(at("controller"))
    }

    /// The SE(3) gains: the preset (by vehicle when `"auto"`) with overrides.
    pub fn se3_gains(&self) -> Result<Se3Gains, SimError> {
        let c = &self.file.controller;
        let mut g = match c.gains.as_str() {
            "auto" if self.file.vehicle.preset == "crazyflie" => Se3Gains::crazyflie_100hz(),
            "auto" | "medium_quad" => Se3Gains::medium_quad(),
            "rotorpy_crazyflie" => Se3Gains::rotorpy_crazyflie(),
            "crazyflie_100hz" => Se3Gains::crazyflie_100hz(),
            other => {
                return Err(ParamError::new(
                    "controller.gains",
                    format!("{other:?}"),
                    "\"auto\", \"crazyflie_100hz\", \"rotorpy_crazyflie\" or \"medium_quad\"",
                )
                .into());
            }
        };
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

    /// Run the scenario.
    pub fn run(&self, opts: RunOptions) -> Result<RunResult, SimError> {
        let quad = Multirotor::new(self.params.clone()).map_err(at("vehicle"))?;
        let x0 = quad.state_with_rotors_at_hover(self.initial);
        let model = self.model()?;
        let c = &self.file.controller;
        let alloc = Allocator::new(*quad.layout(), self.params.min_rotor_thrust(), self.params.max_rotor_thrust())
            .map_err(at("vehicle"))?;
        let ideal = self.file.vehicle.actuation == "ideal";
        match c.kind.as_str() {
            "se3" => {
                let mut se3 = Se3Controller::new(model, self.se3_gains()?);
                se3.rate_feedforward = c.rate_feedforward;
                if ideal { self.with_feedback(quad, x0, se3, opts) } else { self.with_feedback(quad, x0, se3.then(alloc), opts) }
            }
            _ => {
                let g = self.se3_gains()?;
                let cascade = PositionPd { kp: g.kp, kv: g.kv }
                    .then(AccelerationInversion { model, max_tilt: c.max_tilt_deg.to_radians() })
                    .then(AttitudeController { k: v3(c.attitude_gain), max_rate: v3(c.max_rate) })
                    .then(RateController { model, k: v3(c.rate_gain) });
                if ideal { self.with_feedback(quad, x0, cascade, opts) } else { self.with_feedback(quad, x0, cascade.then(alloc), opts) }
            }
        }
    }

    fn with_feedback<C>(&self, quad: Multirotor, x0: hitch_dynamics::MultirotorState, ctrl: C, opts: RunOptions) -> Result<RunResult, SimError>
    where
        C: Controller<Reference = FlatReference, Aux = ()>,
        C::Output: Into<hitch_core::Actuation> + Into<hitch_core::VehicleCommand> + Copy,
    {
        let e = &self.file.estimator;
        if e.kind == "mocap_imu" {
            let imu = Imu::new(
                ImuParams {
                    gyro_noise_density: e.imu.gyro_noise_density,
                    gyro_bias_random_walk: e.imu.gyro_bias_random_walk,
                    accel_noise_density: e.imu.accel_noise_density,
                    accel_bias_random_walk: e.imu.accel_bias_random_walk,
                    lever_arm_b: v3(e.imu.lever_arm),
                },
                e.imu.period,
            )
            .map_err(at("estimator.imu"))?;
            let mocap = Mocap::new(MocapParams { position_std: e.mocap.position_std, attitude_std: e.mocap.attitude_std, latency: e.mocap.latency })
                .map_err(at("estimator.mocap"))?;
            let filter = MocapImuFilter::with_initial(
                MocapImuParams { mocap_position_std: e.mocap.position_std.max(1e-4), attitude_gain: e.attitude_gain, ..Default::default() },
                &self.initial,
            );
            let fb = Estimated::new(filter, imu, e.imu.period, mocap, e.mocap.period);
            self.with_integrator(quad, x0, ctrl, fb, opts)
        } else {
            self.with_integrator(quad, x0, ctrl, Truth::default(), opts)
        }
    }

    fn with_integrator<C, F>(&self, quad: Multirotor, x0: hitch_dynamics::MultirotorState, ctrl: C, fb: F, opts: RunOptions) -> Result<RunResult, SimError>
    where
        C: Controller<Reference = FlatReference, Aux = ()>,
        C::Output: Into<hitch_core::Actuation> + Into<hitch_core::VehicleCommand> + Copy,
        F: Feedback<Multirotor>,
    {
        if self.file.rates.integrator == "semi_implicit_euler" {
            self.finish::<C, F, SemiImplicitEuler>(quad, x0, ctrl, fb, opts)
        } else {
            self.finish::<C, F, Rk4>(quad, x0, ctrl, fb, opts)
        }
    }

    fn finish<C, F, I>(&self, quad: Multirotor, x0: hitch_dynamics::MultirotorState, ctrl: C, fb: F, opts: RunOptions) -> Result<RunResult, SimError>
    where
        C: Controller<Reference = FlatReference, Aux = ()>,
        C::Output: Into<hitch_core::Actuation> + Into<hitch_core::VehicleCommand> + Copy,
        F: Feedback<Multirotor>,
        I: Integrator<hitch_dynamics::MultirotorState>,
    {
        let mut cfg = self.config;
        if let Some(s) = opts.seed {
            cfg.seed = s;
        }
        cfg.trace_period = opts.trace_period;
        if opts.out.is_none() {
            cfg.log_period = None;
        }
        let arm = self.params.arm_length;
        let mut b = Simulation::builder(quad, ctrl, self.reference)
            .feedback(fb)
            .integrator::<I>()
            .disturbances(self.disturbances.clone())
            .config(cfg);
        if let Some(out) = opts.out {
            b = b.log_to(out, arm);
        }
        if let Some(f) = opts.interrupt {
            b = b.interrupt(f);
        }
        if let Some(p) = opts.progress {
            b = b.progress(p);
        }
        b.build()?.run(x0)
    }
}

fn validate_controller(c: &ControllerSpec) -> Result<(), SimError> {
    if c.kind != "se3" && c.kind != "cascade" {
        return Err(ParamError::new("controller.type", format!("{:?}", c.kind), "\"se3\" or \"cascade\"").into());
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

fn validate_estimator(e: &EstimatorSpec) -> Result<(), SimError> {
    if e.kind != "truth" && e.kind != "mocap_imu" {
        return Err(ParamError::new("estimator.type", format!("{:?}", e.kind), "\"truth\" or \"mocap_imu\"").into());
    }
    check_range("estimator.attitude_gain", e.attitude_gain, 1e-6, 1.0)?;
    let i = &e.imu;
    check_positive("estimator.imu.period", i.period)?;
    check_non_negative("estimator.imu.gyro_noise_density", i.gyro_noise_density)?;
    check_non_negative("estimator.imu.gyro_bias_random_walk", i.gyro_bias_random_walk)?;
    check_non_negative("estimator.imu.accel_noise_density", i.accel_noise_density)?;
    check_non_negative("estimator.imu.accel_bias_random_walk", i.accel_bias_random_walk)?;
    check_vec3("estimator.imu.lever_arm", &v3(i.lever_arm), false)?;
    let m = &e.mocap;
    check_positive("estimator.mocap.period", m.period)?;
    check_non_negative("estimator.mocap.position_std", m.position_std)?;
    check_non_negative("estimator.mocap.attitude_std", m.attitude_std)?;
    check_non_negative("estimator.mocap.latency", m.latency)?;
    Ok(())
}

fn initial_state(i: &InitialSpec, r: &AnyReference) -> Result<RigidBodyState, SimError> {
    let r0 = r.eval(0.0);
    if i.start_on_reference {
        let fa = flat_attitude(&r0, hitch_core::GRAVITY)
            .map_err(|e| SimError::Scenario(format!("initial.start_on_reference: {e}")))?;
        return Ok(RigidBodyState { p_w: r0.p, v_w: r0.v, q_wb: fa.q_wb, w_b: fa.w_b });
    }
    let p = i.position.map(v3).unwrap_or(r0.p);
    check_vec3("initial.position", &p, false)?;
    check_vec3("initial.velocity", &v3(i.velocity), false)?;
    check_finite("initial.yaw_deg", i.yaw_deg)?;
    let mut x = RigidBodyState::at_rest(p);
    x.v_w = v3(i.velocity);
    x.q_wb = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, i.yaw_deg.to_radians());
    Ok(x)
}

/// Unused-import guard for `ThrustTorqueCmd` in docs.
#[doc(hidden)]
pub type _IdealOutput = ThrustTorqueCmd;
