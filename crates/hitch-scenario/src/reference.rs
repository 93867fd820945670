//! `[reference]`: what the vehicle flies — a primitive or a minimum-derivative trajectory
//! through waypoints.

use crate::fields::{at, check_fields, present, v3};
use hitch_core::error::{check_finite, check_positive, check_vec3};
use hitch_core::{FlatReference, ParamError, Trajectory};
use hitch_sim::SimError;
use hitch_sim::metrics::Metrics;
use hitch_trajectory::{
    Circle, ConstrainedError, EndCondition, FigureEight, Hover, Limits, PiecewisePolynomial,
    PiecewisePolynomial1, SmoothStep, Stretched, TimeRefinement, WaypointProblem, initial_durations,
    refine_durations, solve_stretching,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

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
    fn same_as(&self, other: &Self) -> bool {
        match (self, other) {
            (Self::Hover(a), Self::Hover(b)) => a.same_as(b),
            (Self::Step(a), Self::Step(b)) => a.same_as(b),
            (Self::Circle(a), Self::Circle(b)) => a.same_as(b),
            (Self::FigureEight(a), Self::FigureEight(b)) => a.same_as(b),
            (Self::Waypoints(a), Self::Waypoints(b)) => a.trajectory.same_as(&b.trajectory),
            _ => false,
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
                        let max_stretch = if timing == "v_max" { 5.0 } else { 1.0 };
                        let Stretched { problem: cp, solution: sol, stretch } =
                            solve_stretching(&problem, limits, 1.2, max_stretch).map_err(|e| match e {
                                ConstrainedError::Invalid(p) => SimError::Param(p.within("reference")),
                                other => SimError::Scenario(format!("reference: {other}")),
                            })?;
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
