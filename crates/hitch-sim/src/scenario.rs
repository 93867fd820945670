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

use crate::SimError;
use crate::disturbance::{Disturbances, DrydenGust, ForceProfile};
use crate::feedback::{Estimated, Feedback, Truth};
use crate::harness::{
    DivergenceLimits, Integrator, Rk4, RunResult, SemiImplicitEuler, SimConfig, Simulation,
};
use crate::metrics::Metrics;
use crate::sensors::{Imu, ImuParams, Mocap, MocapParams};
use hitch_control::prelude::*;
use hitch_core::error::{check_finite, check_non_negative, check_positive, check_range, check_vec3};
use hitch_core::flatness::flat_attitude;
use hitch_core::{Controller, FlatReference, ParamError, RigidBodyState, Trajectory};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_estimation::mocap_imu::{MocapImuFilter, MocapImuParams};
use hitch_trajectory::{
    Circle, ConstrainedError, ConstrainedProblem, EndCondition, FigureEight, Hover, Limits,
    PiecewisePolynomial, PiecewisePolynomial1, SmoothStep, TimeRefinement, WaypointProblem,
    initial_durations, refine_durations,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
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
#[derive(Debug, Clone, Deserialize, Serialize)]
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
#[derive(Debug, Clone, Deserialize, Serialize)]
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
    /// The plant parameters: preset, then overrides; validated.
    pub fn params(&self) -> Result<MultirotorParams, SimError> {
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
        p.validate_flyable(hitch_core::GRAVITY).map_err(at("vehicle"))?;
        Ok(p)
    }
}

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

/// `[estimator]` and its sensors.
#[derive(Debug, Clone, Deserialize, Serialize)]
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
        Self {
            kind: "truth".into(),
            imu: ImuSpec::default(),
            mocap: MocapSpec::default(),
            attitude_gain: 0.05,
        }
    }
}

/// `[estimator.imu]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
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
#[derive(Debug, Clone, Deserialize, Serialize)]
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

/// `[reference]`: `type` is `hover`, `step`, `circle` or `figure_eight`; the fields that apply:
///
/// | type | required | optional |
/// |---|---|---|
/// | `hover` | `position` | `yaw_deg` |
/// | `step` | `from`, `to`, `duration` | `t0`, `yaw_deg` |
/// | `circle` | `center`, `radius`, `period` | `ramp`, `yaw_deg` |
/// | `figure_eight` | `center`, `a`, `b`, `period` | `h`, `ramp`, `yaw_deg` |
/// | `waypoints` | `points`; `durations`, `mean_speed`, or `v_max` + `a_max` | `order` (2–5, default 4: minimum snap), `v_max`, `a_max`, `solver`, `refine_times`, `time_weight`, `t0`, `yaw_deg` |
///
/// `waypoints` flies the minimum-derivative trajectory through `points`, at rest at both ends
/// ([`hitch_trajectory::WaypointProblem`]). Segment times: `durations`; or each segment's
/// straight-line length over `mean_speed`; or rest-to-rest trapezoids within `v_max`, `a_max`
/// ([`hitch_trajectory::initial_durations`]), optionally refined (`refine_times`). With
/// `v_max`/`a_max` the constrained solver ([`hitch_trajectory::ConstrainedProblem`]) bounds the
/// speed and acceleration norms; the run then reports `planned_max_speed_mps`,
/// `planned_max_accel_mps2` and `max_constraint_violation`.
///
/// A flat table (rather than a tagged enum) so that every error names its field.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Kind of reference.
    #[serde(rename = "type")]
    pub kind: String,
    /// Hover position (m).
    pub position: Option<[f64; 3]>,
    /// Step start (m).
    pub from: Option<[f64; 3]>,
    /// Step end (m).
    pub to: Option<[f64; 3]>,
    /// Step onset (s).
    pub t0: Option<f64>,
    /// Step transition time (s).
    pub duration: Option<f64>,
    /// Centre of a circle or figure-eight (m).
    pub center: Option<[f64; 3]>,
    /// Circle radius (m).
    pub radius: Option<f64>,
    /// Period (s).
    pub period: Option<f64>,
    /// Ramp-in time (s).
    pub ramp: Option<f64>,
    /// Figure-eight half-length along x (m).
    pub a: Option<f64>,
    /// Figure-eight width along y (m).
    pub b: Option<f64>,
    /// Figure-eight vertical excursion (m).
    pub h: Option<f64>,
    /// Heading (deg).
    pub yaw_deg: Option<f64>,
    /// Waypoints (m).
    pub points: Option<Vec<[f64; 3]>>,
    /// Segment durations (s).
    pub durations: Option<Vec<f64>>,
    /// Mean speed for the segment durations (m/s).
    pub mean_speed: Option<f64>,
    /// Minimised derivative: 2 acceleration, 3 jerk, 4 snap, 5 crackle.
    pub order: Option<usize>,
    /// Speed bound (m/s) for the constrained solver and the trapezoidal segment times.
    pub v_max: Option<f64>,
    /// Acceleration bound (m/s²), likewise.
    pub a_max: Option<f64>,
    /// `"linear"` (unconstrained, linear time) or `"constrained"` (clarabel, with the bounds);
    /// default: constrained when a bound is given.
    pub solver: Option<String>,
    /// Refine the segment times (snap cost + `time_weight` × total time).
    pub refine_times: Option<bool>,
    /// Weight of the total time in the refinement.
    pub time_weight: Option<f64>,
}

/// Fields set in a flat spec table, by name.
fn present(pairs: &[(&'static str, bool)]) -> Vec<&'static str> {
    pairs.iter().filter(|(_, set)| *set).map(|(n, _)| *n).collect()
}

/// Check that `set` holds every field in `required` and nothing outside `required ∪ optional`.
fn check_fields(
    section: &str,
    kind: &str,
    set: &[&str],
    required: &[&str],
    optional: &[&str],
) -> Result<(), SimError> {
    for r in required {
        if !set.contains(r) {
            return Err(ParamError::new(
                format!("{section}.{r}"),
                "missing",
                format!("a value (required for type {kind:?})"),
            )
            .into());
        }
    }
    for f in set {
        if !required.contains(f) && !optional.contains(f) {
            let mut valid: Vec<&str> = required.to_vec();
            valid.extend_from_slice(optional);
            return Err(ParamError::new(
                format!("{section}.{f}"),
                "given",
                format!("absent: type {kind:?} takes only {valid:?}"),
            )
            .into());
        }
    }
    Ok(())
}

/// A built reference: any of the primitives, or a waypoint trajectory.
#[derive(Debug, Clone)]
pub enum AnyReference {
    /// Hover.
    Hover(Hover),
    /// Step.
    Step(SmoothStep),
    /// Circle.
    Circle(Circle),
    /// Figure-eight.
    FigureEight(FigureEight),
    /// Minimum-derivative trajectory through waypoints.
    Waypoints(Box<WaypointPlan>),
}

/// A planned waypoint trajectory and the metrics of the plan (planned extremes, constraint
/// violation on the verification grid), which runs report alongside the tracking metrics.
#[derive(Debug, Clone)]
pub struct WaypointPlan {
    /// The trajectory.
    pub trajectory: PiecewisePolynomial,
    /// Plan metrics.
    pub metrics: Metrics,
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
            Self::Waypoints(r) => r.trajectory.eval(t),
        }
    }
    fn duration(&self) -> f64 {
        match self {
            Self::Hover(r) => r.duration(),
            Self::Step(r) => r.duration(),
            Self::Circle(r) => r.duration(),
            Self::FigureEight(r) => r.duration(),
            Self::Waypoints(r) => r.trajectory.duration(),
        }
    }
}

impl ReferenceSpec {
    /// Build and validate.
    pub fn build(&self) -> Result<AnyReference, SimError> {
        let set = present(&[
            ("position", self.position.is_some()),
            ("from", self.from.is_some()),
            ("to", self.to.is_some()),
            ("t0", self.t0.is_some()),
            ("duration", self.duration.is_some()),
            ("center", self.center.is_some()),
            ("radius", self.radius.is_some()),
            ("period", self.period.is_some()),
            ("ramp", self.ramp.is_some()),
            ("a", self.a.is_some()),
            ("b", self.b.is_some()),
            ("h", self.h.is_some()),
            ("yaw_deg", self.yaw_deg.is_some()),
            ("points", self.points.is_some()),
            ("durations", self.durations.is_some()),
            ("mean_speed", self.mean_speed.is_some()),
            ("order", self.order.is_some()),
            ("v_max", self.v_max.is_some()),
            ("a_max", self.a_max.is_some()),
            ("solver", self.solver.is_some()),
            ("refine_times", self.refine_times.is_some()),
            ("time_weight", self.time_weight.is_some()),
        ]);
        let k = self.kind.as_str();
        let yaw = self.yaw_deg.unwrap_or(0.0);
        check_finite("reference.yaw_deg", yaw)?;
        let yaw = yaw.to_radians();
        let z = [0.0; 3];
        let r = match k {
            "hover" => {
                check_fields("reference", k, &set, &["position"], &["yaw_deg"])?;
                let p = v3(self.position.unwrap_or(z));
                check_vec3("position", &p, false).map_err(at("reference"))?;
                AnyReference::Hover(Hover { p, yaw })
            }
            "step" => {
                check_fields("reference", k, &set, &["from", "to", "duration"], &["t0", "yaw_deg"])?;
                let s = SmoothStep {
                    from: v3(self.from.unwrap_or(z)),
                    to: v3(self.to.unwrap_or(z)),
                    yaw_from: yaw,
                    yaw_to: yaw,
                    t0: self.t0.unwrap_or(0.0),
                    duration: self.duration.unwrap_or(0.0),
                };
                s.validate().map_err(at("reference"))?;
                AnyReference::Step(s)
            }
            "circle" => {
                check_fields("reference", k, &set, &["center", "radius", "period"], &["ramp", "yaw_deg"])?;
                let c = Circle {
                    center: v3(self.center.unwrap_or(z)),
                    radius: self.radius.unwrap_or(0.0),
                    period: self.period.unwrap_or(0.0),
                    ramp: self.ramp.unwrap_or(0.0),
                    yaw,
                };
                c.validate().map_err(at("reference"))?;
                AnyReference::Circle(c)
            }
            "figure_eight" => {
                check_fields(
                    "reference",
                    k,
                    &set,
                    &["center", "a", "b", "period"],
                    &["h", "ramp", "yaw_deg"],
                )?;
                let e = FigureEight {
                    center: v3(self.center.unwrap_or(z)),
                    a: self.a.unwrap_or(0.0),
                    b: self.b.unwrap_or(0.0),
                    h: self.h.unwrap_or(0.0),
                    period: self.period.unwrap_or(0.0),
                    ramp: self.ramp.unwrap_or(0.0),
                    yaw,
                };
                e.validate().map_err(at("reference"))?;
                AnyReference::FigureEight(e)
            }
            "waypoints" => {
                let timing = if self.durations.is_some() {
                    "durations"
                } else if self.mean_speed.is_some() {
                    "mean_speed"
                } else {
                    "v_max"
                };
                let mut required = vec!["points", timing];
                if timing == "v_max" {
                    required.push("a_max");
                }
                check_fields(
                    "reference",
                    k,
                    &set,
                    &required,
                    &["order", "t0", "yaw_deg", "v_max", "a_max", "solver", "refine_times", "time_weight"],
                )?;
                let points: Vec<Vector3<f64>> = self.points.iter().flatten().map(|p| v3(*p)).collect();
                let durations = match (&self.durations, self.mean_speed) {
                    (Some(d), None) => d.clone(),
                    (None, Some(s)) => {
                        check_positive("reference.mean_speed", s)?;
                        points.windows(2).map(|w| ((w[1] - w[0]).norm() / s).max(1e-3)).collect()
                    }
                    (None, None) => initial_durations(
                        &points,
                        self.v_max.unwrap_or(f64::NAN),
                        self.a_max.unwrap_or(f64::NAN),
                        0.1,
                    )
                    .map_err(at("reference"))?,
                    _ => {
                        return Err(ParamError::new(
                            "reference.mean_speed",
                            "given with durations",
                            "one of durations or mean_speed",
                        )
                        .into());
                    }
                };
                let mut problem = WaypointProblem {
                    waypoints: points,
                    durations,
                    order: self.order.unwrap_or(4),
                    start: EndCondition::Rest,
                    end: EndCondition::Rest,
                    t0: self.t0.unwrap_or(0.0),
                };
                if self.refine_times.unwrap_or(false) {
                    let total: f64 = problem.durations.iter().sum();
                    let r = TimeRefinement {
                        time_weight: self.time_weight.unwrap_or(1.0),
                        t_min: 0.1,
                        t_max: 10.0 * total,
                        total_max: None,
                        max_iterations: 100,
                    };
                    problem = refine_durations(&problem, &r).map_err(at("reference"))?.problem;
                }
                let limits = Limits { v_norm: self.v_max, a_norm: self.a_max, ..Limits::default() };
                let solver = self.solver.clone().unwrap_or_else(|| {
                    if self.v_max.is_some() || self.a_max.is_some() { "constrained" } else { "linear" }
                        .to_string()
                });
                let mut plan = Metrics::new();
                let mut tr = match solver.as_str() {
                    "linear" => problem.solve().map_err(at("reference"))?.trajectory,
                    "constrained" => {
                        // With automatic (trapezoidal) times, stretch them by 1.2× until the bounds
                        // can hold; given durations are used as they are.
                        let auto_times = timing == "v_max";
                        let mut stretch = 1.0;
                        let (cp, sol) = loop {
                            let mut p = problem.clone();
                            p.durations.iter_mut().for_each(|t| *t *= stretch);
                            let cp = ConstrainedProblem::new(p, limits);
                            match cp.solve() {
                                Ok(sol) => break (cp, sol),
                                Err(ConstrainedError::Infeasible { .. }) if auto_times && stretch < 5.0 => {
                                    stretch *= 1.2
                                }
                                Err(ConstrainedError::Invalid(p)) => {
                                    return Err(SimError::Param(p.within("reference")));
                                }
                                Err(other) => return Err(SimError::Scenario(format!("reference: {other}"))),
                            }
                        };
                        let n = sol.verification_samples;
                        plan.insert(
                            "max_constraint_violation",
                            cp.max_violation(&sol.trajectory, n).max(0.0),
                        );
                        plan.insert("time_stretch", stretch);
                        sol.trajectory
                    }
                    other => {
                        return Err(ParamError::new(
                            "reference.solver",
                            format!("{other:?}"),
                            "\"linear\" or \"constrained\"",
                        )
                        .into());
                    }
                };
                // Planned extremes, sampled at 1 ms.
                let n = ((tr.end() - tr.start()) / 1e-3).ceil() as usize + 1;
                let samples = tr.sample(n);
                plan.insert(
                    "planned_max_speed_mps",
                    samples.iter().map(|(_, r)| r.v.norm()).fold(0.0, f64::max),
                );
                plan.insert(
                    "planned_max_accel_mps2",
                    samples.iter().map(|(_, r)| r.a.norm()).fold(0.0, f64::max),
                );
                plan.insert("planned_duration_s", tr.end() - tr.start());
                if yaw != 0.0 {
                    let knots = tr.axes[0].knots().to_vec();
                    let rows = vec![vec![yaw]; knots.len() - 1];
                    tr.yaw = Some(PiecewisePolynomial1::new(knots, rows).map_err(at("reference"))?);
                }
                AnyReference::Waypoints(Box::new(WaypointPlan { trajectory: tr, metrics: plan }))
            }
            other => {
                return Err(ParamError::new(
                    "reference.type",
                    format!("{other:?}"),
                    "\"hover\", \"step\", \"circle\", \"figure_eight\" or \"waypoints\"",
                )
                .into());
            }
        };
        Ok(r)
    }
}

/// `[initial]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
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
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WindSpec {
    /// Steady wind (m/s), world frame.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Dryden gusts.
    pub dryden: Option<DrydenSpec>,
}

/// `[wind.dryden]`: explicit intensities and scales, or MIL-HDBK-1797 low-altitude values.
#[derive(Debug, Clone, Deserialize, Serialize)]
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

/// `[[forces]]`: an external force on the centre of mass, world frame. `type` is `constant`
/// (`force`), `step` (`t0`, `force`), `pulse` (`t0`, `duration`, `force`) or `sine`
/// (`amplitude`, `frequency`, optional `phase_deg`).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    /// Kind of profile.
    #[serde(rename = "type")]
    pub kind: String,
    /// Force (N).
    pub force: Option<[f64; 3]>,
    /// Onset (s).
    pub t0: Option<f64>,
    /// Pulse duration (s).
    pub duration: Option<f64>,
    /// Sine amplitude (N).
    pub amplitude: Option<[f64; 3]>,
    /// Sine frequency (Hz).
    pub frequency: Option<f64>,
    /// Sine phase (deg).
    pub phase_deg: Option<f64>,
}

impl ForceSpec {
    fn build(&self, section: &str) -> Result<ForceProfile, SimError> {
        let set = present(&[
            ("force", self.force.is_some()),
            ("t0", self.t0.is_some()),
            ("duration", self.duration.is_some()),
            ("amplitude", self.amplitude.is_some()),
            ("frequency", self.frequency.is_some()),
            ("phase_deg", self.phase_deg.is_some()),
        ]);
        let k = self.kind.as_str();
        let f = v3(self.force.unwrap_or([0.0; 3]));
        let p = match k {
            "constant" => {
                check_fields(section, k, &set, &["force"], &[])?;
                ForceProfile::Constant { force: f }
            }
            "step" => {
                check_fields(section, k, &set, &["t0", "force"], &[])?;
                ForceProfile::Step { t0: self.t0.unwrap_or(0.0), force: f }
            }
            "pulse" => {
                check_fields(section, k, &set, &["t0", "duration", "force"], &[])?;
                ForceProfile::Pulse {
                    t0: self.t0.unwrap_or(0.0),
                    duration: self.duration.unwrap_or(0.0),
                    force: f,
                }
            }
            "sine" => {
                check_fields(section, k, &set, &["amplitude", "frequency"], &["phase_deg"])?;
                ForceProfile::Sine {
                    amplitude: v3(self.amplitude.unwrap_or([0.0; 3])),
                    frequency: self.frequency.unwrap_or(0.0),
                    phase: self.phase_deg.unwrap_or(0.0).to_radians(),
                }
            }
            other => {
                return Err(ParamError::new(
                    format!("{section}.type"),
                    format!("{other:?}"),
                    "\"constant\", \"step\", \"pulse\" or \"sine\"",
                )
                .into());
            }
        };
        p.validate().map_err(at(section))?;
        Ok(p)
    }
}

/// `[limits]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsSpec {
    /// Largest speed (m/s).
    pub max_speed: f64,
    /// Largest tilt (deg).
    pub max_tilt_deg: f64,
    /// Ground height (m); absent: no ground.
    pub ground_z: Option<f64>,
    /// Largest distance from the reference (m).
    pub max_pos_err: f64,
}

impl Default for LimitsSpec {
    fn default() -> Self {
        let d = DivergenceLimits::default();
        Self {
            max_speed: d.max_speed,
            max_tilt_deg: d.max_tilt.to_degrees(),
            ground_z: None,
            max_pos_err: d.max_pos_err,
        }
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
        let text =
            std::fs::read_to_string(path).map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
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
            return Err(ParamError::new(
                "rates.integrator",
                format!("{:?}", r.integrator),
                "\"rk4\" or \"semi_implicit_euler\"",
            )
            .into());
        }
        let params = file.vehicle.params()?;
        if file.vehicle.actuation != "rotors" && file.vehicle.actuation != "ideal" {
            return Err(ParamError::new(
                "vehicle.actuation",
                format!("{:?}", file.vehicle.actuation),
                "\"rotors\" or \"ideal\"",
            )
            .into());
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
                        return Err(ParamError::new(
                            "wind.dryden",
                            "an incomplete set",
                            "either sigma + length, or height + wind20",
                        )
                        .into());
                    }
                }
                .map_err(at("wind.dryden"))?;
                disturbances.gust = Some(g);
            }
        }
        for (i, f) in file.forces.iter().enumerate() {
            disturbances.forces.push(f.build(&format!("forces[{i}]"))?);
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
            ..SimConfig::default()
        };
        // Check every period against the physics step now, so a bad file fails on load.
        crate::harness::steps_per_period("rates.control_period", config.control_period, config.dt)?;
        if let Some(p) = config.log_period {
            crate::harness::steps_per_period("rates.log_period", p, config.dt)?;
        }
        if file.estimator.kind == "mocap_imu" {
            crate::harness::steps_per_period("estimator.imu.period", file.estimator.imu.period, config.dt)?;
            crate::harness::steps_per_period(
                "estimator.mocap.period",
                file.estimator.mocap.period,
                config.dt,
            )?;
        }
        let initial = initial_state(&file.initial, &reference)?;
        if let Some(g) = config.limits.ground_z
            && initial.p_w.z < g
        {
            return Err(ParamError::new(
                "initial.position[2]",
                initial.p_w.z,
                format!(">= limits.ground_z ({g})"),
            )
            .into());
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
        let alloc =
            Allocator::new(*quad.layout(), self.params.min_rotor_thrust(), self.params.max_rotor_thrust())
                .map_err(at("vehicle"))?;
        let ideal = self.file.vehicle.actuation == "ideal";
        match c.kind.as_str() {
            "se3" => {
                let mut se3 = Se3Controller::new(model, self.se3_gains()?);
                se3.rate_feedforward = c.rate_feedforward;
                if ideal {
                    self.with_feedback(quad, x0, se3, opts)
                } else {
                    self.with_feedback(quad, x0, se3.then(alloc), opts)
                }
            }
            _ => {
                let g = self.se3_gains()?;
                let cascade = PositionPd { kp: g.kp, kv: g.kv }
                    .then(AccelerationInversion { model, max_tilt: c.max_tilt_deg.to_radians() })
                    .then(AttitudeController { k: v3(c.attitude_gain), max_rate: v3(c.max_rate) })
                    .then(RateController { model, k: v3(c.rate_gain) });
                if ideal {
                    self.with_feedback(quad, x0, cascade, opts)
                } else {
                    self.with_feedback(quad, x0, cascade.then(alloc), opts)
                }
            }
        }
    }

    fn with_feedback<C>(
        &self,
        quad: Multirotor,
        x0: hitch_dynamics::MultirotorState,
        ctrl: C,
        opts: RunOptions,
    ) -> Result<RunResult, SimError>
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
            let mocap = Mocap::new(MocapParams {
                position_std: e.mocap.position_std,
                attitude_std: e.mocap.attitude_std,
                latency: e.mocap.latency,
            })
            .map_err(at("estimator.mocap"))?;
            let filter = MocapImuFilter::with_initial(
                MocapImuParams {
                    mocap_position_std: e.mocap.position_std.max(1e-4),
                    attitude_gain: e.attitude_gain,
                    ..Default::default()
                },
                &self.initial,
            );
            let fb = Estimated::new(filter, imu, e.imu.period, mocap, e.mocap.period);
            self.with_integrator(quad, x0, ctrl, fb, opts)
        } else {
            self.with_integrator(quad, x0, ctrl, Truth::default(), opts)
        }
    }

    fn with_integrator<C, F>(
        &self,
        quad: Multirotor,
        x0: hitch_dynamics::MultirotorState,
        ctrl: C,
        fb: F,
        opts: RunOptions,
    ) -> Result<RunResult, SimError>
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

    fn finish<C, F, I>(
        &self,
        quad: Multirotor,
        x0: hitch_dynamics::MultirotorState,
        ctrl: C,
        fb: F,
        opts: RunOptions,
    ) -> Result<RunResult, SimError>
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
        let mut b = Simulation::builder(quad, ctrl, self.reference.clone())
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
        let mut out = b.build()?.run(x0)?;
        if let AnyReference::Waypoints(plan) = &self.reference {
            for (k, v) in &plan.metrics.0 {
                out.metrics.insert(k, *v);
            }
        }
        if let AnyReference::Step(s) = &self.reference {
            // Step-response metrics against the step's end point, from the step's onset.
            let p = out.recorder.positions();
            let overshoot = crate::metrics::step_overshoot(p, &s.from, &s.to);
            out.metrics.insert("overshoot_pct", 100.0 * overshoot);
            let band = 0.05 * (s.to - s.from).norm().max(1e-9);
            let ts = out.recorder.settling_time_to(&s.to, s.t0, band).unwrap_or(f64::NAN);
            out.metrics.insert("settling_time_5pct_s", ts);
        }
        Ok(out)
    }
}

fn validate_controller(c: &ControllerSpec) -> Result<(), SimError> {
    if c.kind != "se3" && c.kind != "cascade" {
        return Err(
            ParamError::new("controller.type", format!("{:?}", c.kind), "\"se3\" or \"cascade\"").into()
        );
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
        return Err(
            ParamError::new("estimator.type", format!("{:?}", e.kind), "\"truth\" or \"mocap_imu\"").into()
        );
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
