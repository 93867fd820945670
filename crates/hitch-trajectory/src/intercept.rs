//! Intercepting a moving target: fit its motion from intermittent noisy observations, then plan
//! a smooth trajectory that meets it with matched position, velocity and acceleration.
//!
//! - [`fit_target`]: per-axis linear least squares of a constant-velocity or
//!   constant-acceleration model `p(t) = p₀ + v (t − t_r) [+ ½ a (t − t_r)²]` to `(t, p)`
//!   observations, with the parameter covariance from the residuals (or a given noise level),
//!   so the prediction's uncertainty at any time is known.
//! - [`plan_intercept`]: from the vehicle's current state, the minimum-snap (or -jerk) segment
//!   that ends on the predicted target state at the meeting time `t_m`; `t_m` is the earliest
//!   time in a window at which the plan respects the speed and acceleration bounds (scan, then
//!   bisection), or a time given by the caller. After `t_m` the trajectory follows the
//!   prediction ([`InterceptTrajectory`]), which is what docking needs.

use crate::minsnap::{EndCondition, WaypointProblem};
use crate::polynomial::PiecewisePolynomial;
use hitch_core::{FlatReference, ParamError, Trajectory};
use nalgebra::{DMatrix, DVector, Vector3};

/// Motion model of the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionModel {
    /// Constant velocity.
    ConstantVelocity,
    /// Constant acceleration (parabolic).
    ConstantAcceleration,
}

impl MotionModel {
    /// Number of parameters per axis: 2 (`p₀, v`) or 3 (`p₀, v, a`).
    pub fn parameters(self) -> usize {
        match self {
            Self::ConstantVelocity => 2,
            Self::ConstantAcceleration => 3,
        }
    }
}

/// A predicted target motion (a polynomial in time per axis) with its uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetPrediction {
    /// Reference time of the parameters (s): the mean observation time.
    pub t_ref: f64,
    /// Position at `t_ref` (m).
    pub p: Vector3<f64>,
    /// Velocity (m/s).
    pub v: Vector3<f64>,
    /// Acceleration (m/s², zero on a constant-velocity axis).
    pub a: Vector3<f64>,
    /// Parameter covariance of each axis, over `[p, v]` or `[p, v, a]` (its model's).
    pub covariance: [DMatrix<f64>; 3],
}

/// Regressor of a parameter vector of length `k` at `dt` after the reference time, for the
/// position (`d = 0`) or the velocity (`d = 1`).
fn regressor(k: usize, dt: f64, d: usize) -> DVector<f64> {
    DVector::from_fn(k, |c, _| match (d, c) {
        (0, 0) => 1.0,
        (0, 1) => dt,
        (0, _) => 0.5 * dt * dt,
        (_, 0) => 0.0,
        (_, 1) => 1.0,
        _ => dt,
    })
}

impl TargetPrediction {
    /// Predicted position standard deviation per axis at time `t` (m).
    pub fn position_std(&self, t: f64) -> Vector3<f64> {
        self.std_of(t, 0)
    }
    /// Predicted velocity standard deviation per axis at time `t` (m/s).
    pub fn velocity_std(&self, t: f64) -> Vector3<f64> {
        self.std_of(t, 1)
    }
    fn std_of(&self, t: f64, d: usize) -> Vector3<f64> {
        Vector3::from_fn(|i, _| {
            let c = &self.covariance[i];
            let phi = regressor(c.nrows(), t - self.t_ref, d);
            (phi.transpose() * c * &phi)[0].max(0.0).sqrt()
        })
    }
}

impl Trajectory for TargetPrediction {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        let dt = t - self.t_ref;
        FlatReference {
            p: self.p + self.v * dt + self.a * (0.5 * dt * dt),
            v: self.v + self.a * dt,
            a: self.a,
            ..Default::default()
        }
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
}

/// One observation of the target: its position at `t` with a per-axis noise σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetObservation {
    /// Time (s).
    pub t: f64,
    /// Observed position (m).
    pub p: Vector3<f64>,
    /// Noise, 1σ per axis (m), > 0.
    pub std: Vector3<f64>,
}

/// Least-squares fit of `model` to observations `(t, p)` on every axis. `noise_std` (m), when
/// given, is the known observation noise for the covariance; otherwise it is estimated from the
/// residuals (pooled over the axes).
pub fn fit_target(
    obs: &[(f64, Vector3<f64>)],
    model: MotionModel,
    noise_std: Option<f64>,
) -> Result<TargetPrediction, ParamError> {
    let weighted: Vec<_> =
        obs.iter().map(|(t, p)| TargetObservation { t: *t, p: *p, std: Vector3::repeat(1.0) }).collect();
    let mut fit = fit_target_weighted(&weighted, [model; 3])?;
    let k = model.parameters();
    let sigma2 = match noise_std {
        Some(s) => s * s,
        None if obs.len() > k => {
            let mut ss = 0.0;
            for (t, p) in obs {
                ss += (fit.eval(*t).p - p).norm_squared();
            }
            ss / (3 * (obs.len() - k)) as f64
        }
        None => 0.0,
    };
    // With unit weights the covariance is (AᵀA)⁻¹; scale it by the noise variance.
    for c in &mut fit.covariance {
        *c *= sigma2;
    }
    Ok(fit)
}

/// Weighted least-squares fit with a motion model per axis (e.g. constant velocity in the
/// horizontal plane and constant acceleration vertically, for a target on a sagging cable):
/// each observation weighs `1/σ²` on each axis, and the parameter covariance of each axis is
/// `(Aᵀ W A)⁻¹` — the estimate and covariance of a Kalman filter on the same model without
/// process noise, so a precise sensor close to the target (2 cm) outweighs a metre-level GNSS.
pub fn fit_target_weighted(
    obs: &[TargetObservation],
    models: [MotionModel; 3],
) -> Result<TargetPrediction, ParamError> {
    let kmax = models.iter().map(|m| m.parameters()).max().unwrap_or(2);
    if obs.len() < kmax {
        return Err(ParamError::new(
            "observations",
            obs.len(),
            format!("at least {kmax} for these motion models"),
        ));
    }
    for (i, o) in obs.iter().enumerate() {
        hitch_core::error::check_finite(&format!("observations[{i}].t"), o.t)?;
        hitch_core::error::check_vec3(&format!("observations[{i}].p"), &o.p, false)?;
        for a in 0..3 {
            hitch_core::error::check_positive(&format!("observations[{i}].std[{a}]"), o.std[a])?;
        }
    }
    let t_ref = obs.iter().map(|o| o.t).sum::<f64>() / obs.len() as f64;
    let mut params = [Vector3::zeros(); 3];
    let mut covariance: [DMatrix<f64>; 3] = Default::default();
    for axis in 0..3 {
        let k = models[axis].parameters();
        let mut info = DMatrix::zeros(k, k);
        let mut rhs = DVector::zeros(k);
        for o in obs {
            let phi = regressor(k, o.t - t_ref, 0);
            let w = 1.0 / (o.std[axis] * o.std[axis]);
            info += &phi * phi.transpose() * w;
            rhs += &phi * (o.p[axis] * w);
        }
        // The information matrix is symmetric positive definite when the times are distinct
        // enough: Cholesky (better conditioned than an explicit inverse when a precise sensor
        // and a metre-level one mix).
        let chol =
            info.cholesky().filter(|c| c.l_dirty().iter().all(|v| v.is_finite())).ok_or_else(|| {
                ParamError::new(
                    "observations",
                    "too few distinct times",
                    format!("at least {k} distinct observation times"),
                )
            })?;
        let x = chol.solve(&rhs);
        let inv = chol.inverse();
        for (c, p) in params.iter_mut().enumerate().take(k) {
            p[axis] = x[c];
        }
        covariance[axis] = inv;
    }
    Ok(TargetPrediction { t_ref, p: params[0], v: params[1], a: params[2], covariance })
}

/// The vehicle's state when planning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleStart {
    /// Time (s).
    pub t: f64,
    /// Position (m).
    pub p: Vector3<f64>,
    /// Velocity (m/s).
    pub v: Vector3<f64>,
    /// Acceleration (m/s²).
    pub a: Vector3<f64>,
    /// Jerk (m/s³); for minimum snap the plan starts with it, so replanning from a reference
    /// state keeps the reference C³.
    pub j: Vector3<f64>,
}

/// Options of [`plan_intercept`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterceptOptions {
    /// Speed bound (m/s).
    pub v_max: f64,
    /// Acceleration bound (m/s²).
    pub a_max: f64,
    /// Earliest and latest meeting time after the start (s).
    pub window: (f64, f64),
    /// Meet at exactly this time after the start instead of the earliest feasible one.
    pub fixed_duration: Option<f64>,
    /// 3 minimum jerk, 4 minimum snap.
    pub order: usize,
}

/// A planned intercept: the approach, then the target's predicted motion.
#[derive(Debug, Clone)]
pub struct InterceptTrajectory<T = TargetPrediction> {
    /// The approach segment.
    pub approach: PiecewisePolynomial,
    /// The target's predicted path, followed after the meeting.
    pub target: T,
    /// Meeting time (s, absolute).
    pub t_meet: f64,
    /// Largest speed and acceleration of the approach (m/s, m/s²).
    pub peaks: (f64, f64),
}

impl<T: Trajectory<Output = FlatReference>> Trajectory for InterceptTrajectory<T> {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        if t < self.t_meet { self.approach.eval(t) } else { self.target.eval(t) }
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
}

/// Why there is no intercept.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InterceptError {
    /// Bad input.
    #[error(transparent)]
    Invalid(#[from] ParamError),
    /// No meeting time in the window respects the bounds.
    #[error(
        "no intercept within {window:?} s respects |v| <= {v_max} m/s and |a| <= {a_max} m/s^2 (best peaks at the window's end: {peaks:?})"
    )]
    Unreachable {
        /// The window searched.
        window: (f64, f64),
        /// Speed bound.
        v_max: f64,
        /// Acceleration bound.
        a_max: f64,
        /// Peak speed and acceleration of the plan at the end of the window.
        peaks: (f64, f64),
    },
}

fn approach<T: Trajectory<Output = FlatReference>>(
    start: &VehicleStart,
    target: &T,
    duration: f64,
    order: usize,
) -> Result<(PiecewisePolynomial, (f64, f64)), ParamError> {
    let tm = start.t + duration;
    let goal = target.eval(tm);
    let pb = WaypointProblem {
        waypoints: vec![start.p, goal.p],
        durations: vec![duration],
        order,
        start: EndCondition::Fixed([start.v, start.a, start.j].into_iter().take(order - 1).collect()),
        end: EndCondition::Fixed([goal.v, goal.a, goal.j].into_iter().take(order - 1).collect()),
        t0: start.t,
    };
    let tr = pb.solve()?.trajectory;
    let n = 400;
    let (mut vm, mut am) = (0.0f64, 0.0f64);
    for k in 0..=n {
        let r = tr.eval(start.t + duration * k as f64 / n as f64);
        vm = vm.max(r.v.norm());
        am = am.max(r.a.norm());
    }
    Ok((tr, (vm, am)))
}

/// Plan an intercept of a predicted target path — a [`TargetPrediction`] from [`fit_target`], or
/// any trajectory with derivatives; see the module docs.
pub fn plan_intercept<T: Trajectory<Output = FlatReference> + Clone>(
    start: &VehicleStart,
    target: &T,
    o: &InterceptOptions,
) -> Result<InterceptTrajectory<T>, InterceptError> {
    hitch_core::error::check_positive("v_max", o.v_max)?;
    hitch_core::error::check_positive("a_max", o.a_max)?;
    hitch_core::error::check_positive("window.0", o.window.0)?;
    if !(o.window.1.is_finite() && o.window.1 > o.window.0) {
        return Err(ParamError::new("window.1", o.window.1, format!("> window.0 ({})", o.window.0)).into());
    }
    if o.order != 3 && o.order != 4 {
        return Err(ParamError::new("order", o.order, "3 (minimum jerk) or 4 (minimum snap)").into());
    }
    let ok = |peaks: (f64, f64)| peaks.0 <= o.v_max && peaks.1 <= o.a_max;
    let done = |d: f64| -> Result<InterceptTrajectory<T>, InterceptError> {
        let (tr, peaks) = approach(start, target, d, o.order)?;
        Ok(InterceptTrajectory { approach: tr, target: target.clone(), t_meet: start.t + d, peaks })
    };
    if let Some(d) = o.fixed_duration {
        hitch_core::error::check_positive("fixed_duration", d)?;
        return done(d);
    }
    let (lo, hi) = o.window;
    let steps = 60;
    let mut prev = lo;
    for k in 0..=steps {
        let d = lo + (hi - lo) * k as f64 / steps as f64;
        let (_, peaks) = approach(start, target, d, o.order)?;
        if ok(peaks) {
            if k == 0 {
                return done(d);
            }
            // Bisection between the last infeasible and the first feasible duration.
            let (mut a, mut b) = (prev, d);
            for _ in 0..40 {
                let mid = 0.5 * (a + b);
                if ok(approach(start, target, mid, o.order)?.1) { b = mid } else { a = mid }
            }
            return done(b);
        }
        prev = d;
    }
    let (_, peaks) = approach(start, target, hi, o.order)?;
    Err(InterceptError::Unreachable { window: o.window, v_max: o.v_max, a_max: o.a_max, peaks })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_exact_motion_and_its_uncertainty_shrinks_with_data() {
        let truth = |t: f64| Vector3::new(1.0 + 0.5 * t, -2.0 + 0.2 * t * t, 3.0);
        let obs: Vec<_> = (0..8).map(|k| (0.5 * k as f64, truth(0.5 * k as f64))).collect();
        let f = fit_target(&obs, MotionModel::ConstantAcceleration, None).unwrap();
        for t in [0.0, 5.0, 10.0] {
            assert!((f.eval(t).p - truth(t)).norm() < 1e-9);
        }
        assert!(f.position_std(5.0).norm() < 1e-6, "exact data: zero residual variance");
        // Known noise: the extrapolation variance grows away from the data, as σ² φᵀ(AᵀA)⁻¹φ.
        let g = fit_target(&obs, MotionModel::ConstantVelocity, Some(0.1)).unwrap();
        assert!(g.position_std(g.t_ref).x < g.position_std(g.t_ref + 5.0).x);
        assert!((g.position_std(g.t_ref) - Vector3::repeat(0.1 / 8f64.sqrt())).norm() < 1e-12);
        assert!(fit_target(&obs[..1], MotionModel::ConstantVelocity, None).is_err());
        let same_time = vec![(1.0, Vector3::zeros()), (1.0, Vector3::x())];
        assert!(fit_target(&same_time, MotionModel::ConstantVelocity, None).is_err());
    }

    #[test]
    fn weighted_fit_with_a_model_per_axis() {
        // A trolley on a sagging cable: constant ground velocity, parabolic height.
        let truth = |t: f64| Vector3::new(-30.0 + 2.0 * t, 10.0 + 0.1 * t, 10.0 - 0.8 * t + 0.04 * t * t);
        let models =
            [MotionModel::ConstantVelocity, MotionModel::ConstantVelocity, MotionModel::ConstantAcceleration];
        let mut obs: Vec<_> = (0..10)
            .map(|k| TargetObservation { t: k as f64, p: truth(k as f64), std: Vector3::new(1.5, 1.5, 3.0) })
            .collect();
        // Exact data: exact fit, per-axis covariance sizes follow the models.
        let f = fit_target_weighted(&obs, models).unwrap();
        assert!((f.eval(25.0).p - truth(25.0)).norm() < 1e-9);
        assert_eq!(f.covariance.map(|c| c.nrows()), [2, 2, 3]);
        // Noisy data: the estimate zeroes the weighted cost's gradient, Σ w φ (y − φᵀx) = 0,
        // and adding a precise observation shrinks the uncertainty where it is taken.
        for (k, o) in obs.iter_mut().enumerate() {
            o.p += Vector3::new(0.7, -1.1, 2.3) * ((k as f64 * 1.7).sin());
        }
        obs.push(TargetObservation { t: 12.0, p: truth(12.0), std: Vector3::repeat(0.02) });
        let g = fit_target_weighted(&obs, models).unwrap();
        for (axis, model) in models.iter().enumerate() {
            let k = model.parameters();
            let x = DVector::from_fn(k, |c, _| [g.p[axis], g.v[axis], g.a[axis]][c]);
            let (mut grad, mut scale) = (DVector::zeros(k), 0.0);
            for o in &obs {
                let phi = regressor(k, o.t - g.t_ref, 0);
                let w = 1.0 / (o.std[axis] * o.std[axis]);
                grad += &phi * ((o.p[axis] - phi.dot(&x)) * w);
                scale += phi.norm() * o.p[axis].abs() * w;
            }
            assert!(grad.norm() < 1e-11 * scale, "axis {axis}: gradient {grad} (scale {scale})");
        }
        let before = fit_target_weighted(&obs[..10], models).unwrap();
        assert!(g.position_std(12.0).x < 0.03 && before.position_std(12.0).x > 0.5);
        // Scaling every σ by c scales the covariance by c².
        let scaled: Vec<_> = obs.iter().map(|o| TargetObservation { std: o.std * 3.0, ..*o }).collect();
        let h = fit_target_weighted(&scaled, models).unwrap();
        assert!((&h.covariance[2] - &g.covariance[2] * 9.0).norm() < 1e-9 * h.covariance[2].norm());
        // Bad σ: named.
        obs[0].std.y = 0.0;
        let e = fit_target_weighted(&obs, models).unwrap_err().to_string();
        assert!(e.contains("observations[0].std[1]"), "{e}");
    }

    #[test]
    fn intercept_meets_the_target_within_limits() {
        let target = TargetPrediction {
            t_ref: 0.0,
            p: Vector3::new(6.0, -3.0, 1.5),
            v: Vector3::new(0.5, 0.8, 0.0),
            a: Vector3::zeros(),
            covariance: [DMatrix::zeros(2, 2), DMatrix::zeros(2, 2), DMatrix::zeros(2, 2)],
        };
        let start = VehicleStart {
            t: 2.0,
            p: Vector3::new(0.0, 0.0, 1.5),
            v: Vector3::zeros(),
            a: Vector3::zeros(),
            j: Vector3::zeros(),
        };
        let o =
            InterceptOptions { v_max: 3.0, a_max: 3.0, window: (0.5, 20.0), fixed_duration: None, order: 4 };
        let plan = plan_intercept(&start, &target, &o).unwrap();
        let (r_meet, tg) = (plan.approach.eval(plan.t_meet), target.eval(plan.t_meet));
        assert!(
            (r_meet.p - tg.p).norm() < 1e-9
                && (r_meet.v - tg.v).norm() < 1e-9
                && (r_meet.a - tg.a).norm() < 1e-9
        );
        assert!(plan.peaks.0 <= 3.0 && plan.peaks.1 <= 3.0);
        // The earliest feasible time: a little earlier violates a bound.
        let (_, peaks) = approach(&start, &target, plan.t_meet - start.t - 0.01, 4).unwrap();
        assert!(peaks.0 > 3.0 || peaks.1 > 3.0, "{peaks:?}");
        // A chosen meeting time is honoured as given.
        let fixed =
            plan_intercept(&start, &target, &InterceptOptions { fixed_duration: Some(9.0), ..o }).unwrap();
        assert!((fixed.t_meet - 11.0).abs() < 1e-12);
        assert!((fixed.eval(11.0).p - target.eval(11.0).p).norm() < 1e-9);
        // After the meeting the trajectory follows the target.
        assert!((plan.eval(plan.t_meet + 3.0).p - target.eval(plan.t_meet + 3.0).p).norm() < 1e-12);
        // A target too fast to catch within the window.
        let fast = TargetPrediction { v: Vector3::new(5.0, 0.0, 0.0), ..target };
        assert!(matches!(plan_intercept(&start, &fast, &o), Err(InterceptError::Unreachable { .. })));
    }

    #[test]
    fn intercepts_any_target_path_such_as_a_circle() {
        let circle = crate::Circle {
            center: Vector3::new(4.0, 0.0, 2.0),
            radius: 1.5,
            period: 8.0,
            ramp: 0.0,
            yaw: 0.0,
        };
        let start = VehicleStart {
            t: 0.0,
            p: Vector3::new(0.0, 0.0, 1.0),
            v: Vector3::zeros(),
            a: Vector3::zeros(),
            j: Vector3::zeros(),
        };
        let o =
            InterceptOptions { v_max: 4.0, a_max: 4.0, window: (0.5, 15.0), fixed_duration: None, order: 4 };
        let plan = plan_intercept(&start, &circle, &o).unwrap();
        let (a, b) = (plan.approach.eval(plan.t_meet), circle.eval(plan.t_meet));
        // Matched up to jerk, so the reference is C³ across the meeting.
        for (x, y) in [(a.p, b.p), (a.v, b.v), (a.a, b.a), (a.j, b.j)] {
            assert!((x - y).norm() < 1e-8, "{x:?} vs {y:?}");
        }
        assert!(plan.peaks.0 <= 4.0 && plan.peaks.1 <= 4.0);
    }
}
