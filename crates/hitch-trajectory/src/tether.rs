//! References for a vehicle tethered to a moving platform (Tognon & Franchi, IFAC 2017; the
//! vocabulary is [`hitch_core::tether`]): the flatness map of the paper's Sec. 4, trajectories in
//! link coordinates, the patrol task of its Sec. 5, and tension-bounded plans (Sec. 4.1).
//!
//! - [`tether_nominal`]: from `y = [l, φ, δ, ψ]` with derivatives (`y_q` to the 4th order, `ψ` to
//!   the 2nd) and the platform's motion to the nominal state and inputs: the vehicle's position
//!   and velocity, thrust `T` (with `Ṫ, T̈`: the controller's dynamic extension), attitude
//!   (thrust along `z_b`, ZYX yaw `ψ`), body rate and acceleration, torque, link force. The thrust
//!   vector is `Φ` of [`hitch_core::tether::thrust_vector`]; the attitude and its derivatives
//!   follow "the same method as Mellinger & Kumar (2011)" that the paper points to, with the ZYX
//!   yaw the controller tracks (`x_b ∝ y_c × z_b`), differentiated exactly through jets.
//! - [`TetherTrajectory`]: a piecewise polynomial in `q = [l, φ, δ]` (and yaw) as a
//!   [`Trajectory`] of [`TetherReference`]s, with the vehicle's world reference filled in when
//!   the platform's motion is known.
//! - [`patrol_reference`]: take-off from near the platform, a loiter circle above it from
//!   `t_circ`, landing back from `t_land` (the paper's task; its numbers are read off Figs. 3–6
//!   or chosen, as stated there).
//! - [`TensionBoundedPlan`]: minimum snap through link-coordinate waypoints with the link force
//!   kept in `[f_min, f_max]` by bounding `l̈` (paper Sec. 4.1), solved by the constrained solver
//!   ([`crate::constrained`]).
//!
//! ```
//! use hitch_core::tether::{PlatformState, TetherModel, TetherReference};
//! use hitch_trajectory::tether::tether_nominal;
//! use nalgebra::{UnitQuaternion, Vector3};
//!
//! // Holding l = 2 m straight up above a still winch: the thrust carries the weight plus the
//! // steady link force −τ̄_W = 5 N, and the link force is that steady value.
//! let m = TetherModel::paper();
//! let r = TetherReference::hold(Vector3::new(2.0, std::f64::consts::FRAC_PI_2, 0.0), 0.0);
//! let n = tether_nominal(&m, &r, &PlatformState::at_rest(Vector3::zeros(), UnitQuaternion::identity())).unwrap();
//! assert!((n.thrust - (m.mass * m.gravity + 5.0)).abs() < 1e-12);
//! assert!((n.link_force - 5.0).abs() < 1e-12 && n.torque_b.norm() < 1e-12);
//! ```

use crate::minsnap::{EndCondition, WaypointProblem};
use crate::polynomial::PiecewisePolynomial;
use hitch_core::flatness::{FlatnessError, thrust_attitude_jet};
use hitch_core::jet::{Jet, Jet3};
use hitch_core::tether::{PlatformMotion, PlatformState, TetherModel, TetherReference, thrust_vector};
use hitch_core::{ParamError, RigidBodyState, Trajectory};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::sync::Arc;

/// The nominal state and inputs of a tethered vehicle on a reference (paper Sec. 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherNominal {
    /// The vehicle's rigid-body state (world position and velocity, attitude, body rate).
    pub vehicle: RigidBodyState,
    /// Body angular acceleration (rad/s²).
    pub dw_b: Vector3<f64>,
    /// Thrust `T` (N).
    pub thrust: f64,
    /// `Ṫ` (N/s).
    pub thrust_rate: f64,
    /// `T̈` (N/s²).
    pub thrust_acc: f64,
    /// Body torque (N·m).
    pub torque_b: Vector3<f64>,
    /// Link force `f_L = J̄_W l̈ − τ̄_W` (N).
    pub link_force: f64,
    /// Its rate (N/s).
    pub link_force_rate: f64,
}

/// The flatness map; see the module docs. Errors when the thrust vanishes (`ZeroThrust`) or the
/// thrust axis is along `±y_c` (`HeadingSingular`: the yaw is undefined).
pub fn tether_nominal(
    model: &TetherModel,
    r: &TetherReference,
    pf: &PlatformState,
) -> Result<TetherNominal, FlatnessError> {
    let tj = thrust_vector(model, &Jet::from_derivatives(r.q), &pf.position_jet(), &pf.rotation_jet());
    // Φ to the 2nd derivative: the attitude to its 2nd, the rate to its 1st.
    let f: Jet3<3> = tj.thrust.truncate();
    let att = thrust_attitude_jet(&f, r.yaw, model.mass)?;
    let (w_b, dw_b) = (att.w_b, att.dw_b);
    let j = Matrix3::from_diagonal(&model.inertia);
    let torque_b = j * dw_b + w_b.cross(&(j * w_b));
    let p = tj.position_w.derivatives();
    let q_wb = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(att.rot));
    let td = att.thrust;
    Ok(TetherNominal {
        vehicle: RigidBodyState { p_w: p[0], v_w: p[1], q_wb, w_b },
        dw_b,
        thrust: td[0],
        thrust_rate: td[1],
        thrust_acc: td[2],
        torque_b,
        link_force: tj.link_force.value(),
        link_force_rate: tj.link_force.derivative(1),
    })
}

/// A trajectory in link coordinates: `path` is a piecewise polynomial whose three "position"
/// axes are `l, φ, δ` (m, rad, rad) and whose yaw is the vehicle's ZYX yaw; with the platform's
/// motion, each reference also carries the vehicle's world reference.
#[derive(Debug, Clone)]
pub struct TetherTrajectory {
    /// The polynomial in `[l, φ, δ]` and yaw.
    pub path: PiecewisePolynomial,
    /// The platform's motion, to fill [`TetherReference::vehicle`].
    pub platform: Option<Arc<dyn PlatformMotion>>,
}

impl TetherTrajectory {
    /// The reference at `t` without the platform's state ([`TetherReference::platform`] `None`):
    /// [`Trajectory::eval`] for a caller that holds the platform's state already.
    pub fn link_reference(&self, t: f64) -> TetherReference {
        let f = self.path.eval(t);
        TetherReference { q: [f.p, f.v, f.a, f.j, f.s], yaw: [f.yaw, f.yaw_rate, f.yaw_acc], platform: None }
    }
}

impl Trajectory for TetherTrajectory {
    type Output = TetherReference;
    fn eval(&self, t: f64) -> TetherReference {
        TetherReference { platform: self.platform.as_ref().map(|p| p.state(t)), ..self.link_reference(t) }
    }
    fn duration(&self) -> f64 {
        self.path.end()
    }
    fn same_as(&self, other: &Self) -> bool {
        self.path == other.path
            && match (&self.platform, &other.platform) {
                (None, None) => true,
                (Some(a), Some(b)) => Arc::ptr_eq(a, b) || a.same_as(&**b),
                _ => false,
            }
    }
}

/// The times of the patrol task (s): take-off until `t_circ`, loiter until `t_land`, landing
/// until `t_end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatrolTimes {
    /// End of the take-off (s).
    pub t_circ: f64,
    /// Start of the landing (s).
    pub t_land: f64,
    /// End (s).
    pub t_end: f64,
}

impl PatrolTimes {
    /// The paper's figures span 50 s with `t_circ` and `t_land` marked near 12 s and 38 s (read
    /// off Figs. 3–6; the text gives no values).
    pub fn paper() -> Self {
        Self { t_circ: 12.0, t_land: 38.0, t_end: 50.0 }
    }
}

/// The patrol task in link coordinates (our numbers where the paper gives none, stated here):
/// start at `l = 0.5 m`, `φ = 40°`, `δ = 0` (just off the platform), at rest; take off to a
/// loiter circle of radius 1 m, 1.5 m above the winch in the platform frame (`l = 1.80 m`,
/// `φ` from 56° to 124°, `δ` within ±34°), flown once between `t_circ` and `t_land` through ten
/// waypoints; land to `l = 0.3 m`, `φ = 50°`, `δ = 0`, at rest at `t_end`. Minimum snap through
/// the waypoints (C⁶ at the inner ones), constant yaw `yaw`.
pub fn patrol_reference(
    times: PatrolTimes,
    yaw: f64,
    platform: Option<Arc<dyn PlatformMotion>>,
) -> Result<TetherTrajectory, ParamError> {
    patrol_reference_from(times, PATROL_TAKEOFF_LENGTH, PATROL_LANDING_LENGTH, yaw, platform)
}

/// The take-off length of [`patrol_reference`] (m).
pub const PATROL_TAKEOFF_LENGTH: f64 = 0.5;
/// The landing length of [`patrol_reference`] (m).
pub const PATROL_LANDING_LENGTH: f64 = 0.3;

/// [`patrol_reference`] starting at `l = takeoff_length` and ending at `l = landing_length`
/// (m, each at most the circle's 1.80 m) instead of 0.5 m and 0.3 m: farther from the singular
/// `l = 0` of the link coordinates.
pub fn patrol_reference_from(
    times: PatrolTimes,
    takeoff_length: f64,
    landing_length: f64,
    yaw: f64,
    platform: Option<Arc<dyn PlatformMotion>>,
) -> Result<TetherTrajectory, ParamError> {
    for (name, l) in [("takeoff_length", takeoff_length), ("landing_length", landing_length)] {
        if !(l > 0.0 && l <= 1.8) {
            return Err(ParamError::new(
                name,
                l,
                "in (0, 1.8] (m: off the winch, at most the loiter circle's link length)",
            ));
        }
    }
    let PatrolTimes { t_circ, t_land, t_end } = times;
    // Each time named by its field (PatrolTimes'), with the one it must follow.
    if t_circ.is_nan() || t_circ <= 0.0 {
        return Err(ParamError::new("t_circ", t_circ, "> 0 (s)"));
    }
    if t_land.is_nan() || t_land <= t_circ {
        return Err(ParamError::new("t_land", t_land, format!("> t_circ = {t_circ} (s)")));
    }
    if t_end.is_nan() || t_end <= t_land {
        return Err(ParamError::new("t_end", t_end, format!("> t_land = {t_land} (s)")));
    }
    let q_of = |s: Vector3<f64>| {
        let l = s.norm();
        let d = s / l;
        let (phi, delta) = hitch_core::tether::link_angles(&d);
        Vector3::new(l, phi, delta)
    };
    let (rho, h) = (1.0, 1.5);
    let n_circle = 10;
    let mut waypoints = vec![Vector3::new(takeoff_length, 40f64.to_radians(), 0.0)];
    let mut durations = vec![t_circ];
    for k in 0..=n_circle {
        let th = 2.0 * std::f64::consts::PI * k as f64 / n_circle as f64;
        waypoints.push(q_of(Vector3::new(rho * th.cos(), rho * th.sin(), h)));
        if k > 0 {
            durations.push((t_land - t_circ) / n_circle as f64);
        }
    }
    waypoints.push(Vector3::new(landing_length, 50f64.to_radians(), 0.0));
    durations.push(t_end - t_land);
    let pb = WaypointProblem {
        waypoints,
        durations,
        order: 4,
        start: EndCondition::Rest,
        end: EndCondition::Rest,
        t0: 0.0,
    };
    let mut path = pb.solve()?.trajectory;
    path.yaw = Some(crate::polynomial::PiecewisePolynomial1::new(
        path.axes[0].knots().to_vec(),
        vec![vec![yaw]; path.axes[0].segments()],
    )?);
    Ok(TetherTrajectory { path, platform })
}

/// Minimum snap through link-coordinate waypoints with the link force in `[f_min, f_max]`
/// (paper Sec. 4.1): since `f_L = J̄_W l̈ − τ̄_W`, the force bound is the interval
/// `l̈ ∈ [(τ̄_W + f_min)/J̄_W, (τ̄_W + f_max)/J̄_W]` on the `l` axis, enforced by the constrained
/// solver on its grid and verified 10× finer. The steady state `l̈ = 0` is inside the interval
/// only when `−f_max ≤ τ̄_W ≤ −f_min`; otherwise the plan cannot hold still and the problem is
/// refused.
#[cfg(feature = "constrained")]
#[derive(Debug, Clone, PartialEq)]
pub struct TensionBoundedPlan {
    /// Waypoints `[l, φ, δ]` (m, rad, rad), at least two.
    pub waypoints: Vec<Vector3<f64>>,
    /// Segment durations (s).
    pub durations: Vec<f64>,
    /// The model (its winch sets the `l̈` interval).
    pub model: TetherModel,
    /// Smallest link force (N, ≥ 0).
    pub f_min: f64,
    /// Largest link force (N).
    pub f_max: f64,
    /// Constant yaw (rad).
    pub yaw: f64,
}

#[cfg(feature = "constrained")]
impl TensionBoundedPlan {
    /// The `l̈` interval the force bounds give.
    pub fn l_ddot_bounds(&self) -> (f64, f64) {
        self.model.l_ddot_bounds(self.f_min, self.f_max)
    }

    /// Solve; the result's link force (from the flatness map) stays in `[f_min, f_max]` to the
    /// solver's tolerance.
    pub fn solve(
        &self,
        platform: Option<Arc<dyn PlatformMotion>>,
    ) -> Result<TetherTrajectory, crate::constrained::ConstrainedError> {
        if !(self.f_min.is_finite() && self.f_min >= 0.0) {
            return Err(
                ParamError::new("f_min", self.f_min, "a finite number >= 0 (N): the link must pull").into()
            );
        }
        if !(self.f_max.is_finite() && self.f_max > self.f_min) {
            return Err(ParamError::new(
                "f_max",
                self.f_max,
                format!("a finite number > f_min = {} (N)", self.f_min),
            )
            .into());
        }
        self.model.validate()?;
        let tb = self.model.taubar();
        if !(-self.f_max <= tb && tb <= -self.f_min) {
            return Err(ParamError::new(
                "winch_torque",
                self.model.winch_torque,
                format!(
                    "a steady link force -tau_W/r_W within [{}, {}] N, so the vehicle can hold still (paper Sec. 4.1; `winch_torque_for` designs it)",
                    self.f_min, self.f_max
                ),
            )
            .into());
        }
        let (lo, hi) = self.l_ddot_bounds();
        let base = WaypointProblem {
            waypoints: self.waypoints.clone(),
            durations: self.durations.clone(),
            order: 4,
            start: EndCondition::Rest,
            end: EndCondition::Rest,
            t0: 0.0,
        };
        let limits = crate::constrained::Limits {
            a_box: Some((
                Vector3::new(lo, f64::NEG_INFINITY, f64::NEG_INFINITY),
                Vector3::new(hi, f64::INFINITY, f64::INFINITY),
            )),
            ..Default::default()
        };
        let sol = crate::constrained::ConstrainedProblem::new(base, limits).solve()?;
        let mut path = sol.trajectory;
        path.yaw = Some(crate::polynomial::PiecewisePolynomial1::new(
            path.axes[0].knots().to_vec(),
            vec![vec![self.yaw]; path.axes[0].segments()],
        )?);
        Ok(TetherTrajectory { path, platform })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hitch_core::tether::link_direction;

    fn moving_platform() -> PlatformState {
        PlatformState {
            p_w: [
                Vector3::new(1.0, -2.0, 0.5),
                Vector3::new(0.3, 0.1, 0.0),
                Vector3::new(-0.2, 0.05, 0.1),
                Vector3::new(0.01, 0.02, -0.03),
                Vector3::new(0.001, -0.002, 0.003),
            ],
            q_wc: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.7),
            w_c: [
                Vector3::new(0.02, -0.01, 0.3),
                Vector3::new(0.01, 0.0, -0.05),
                Vector3::new(0.0, 0.002, 0.01),
                Vector3::new(0.001, 0.0, 0.0),
            ],
        }
    }

    #[test]
    fn the_vehicle_reference_follows_the_platform_and_its_position_alone_agrees() {
        // On a patrolling platform the trajectory's reference carries the platform's state; the
        // vehicle's world reference from it (jets to the snap) and the position computed alone
        // are the same point, p_C + R_C l d_C, and the velocity is the derivative of the position.
        /// Moving ahead at 0.4 m/s and turning at 0.2 rad/s about its z axis.
        #[derive(Debug)]
        struct Turning;
        impl PlatformMotion for Turning {
            fn state(&self, t: f64) -> PlatformState {
                let mut s = PlatformState::at_rest(
                    Vector3::new(0.4 * t, 1.0, 0.2),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2 * t),
                );
                s.p_w[1] = Vector3::new(0.4, 0.0, 0.0);
                s.w_c[0] = Vector3::new(0.0, 0.0, 0.2);
                s
            }
            fn name(&self) -> &'static str {
                "turning"
            }
        }
        let patrol: Arc<dyn PlatformMotion> = Arc::new(Turning);
        let traj = patrol_reference(PatrolTimes::paper(), 0.3, Some(patrol.clone())).unwrap();
        for t in [3.0, 15.5, 27.0, 44.0] {
            let r = traj.eval(t);
            let pf = r.platform.expect("the trajectory knows the platform");
            assert_eq!(pf, patrol.state(t));
            let v = r.vehicle().unwrap();
            let p = r.vehicle_position().unwrap();
            let q = r.q[0];
            let expect = pf.p_w[0] + pf.q_wc * (link_direction(q.y, q.z) * q.x);
            assert!((v.p - expect).norm() < 1e-12 && (p - expect).norm() < 1e-12, "t = {t}");
            let h = 1e-5;
            let fd = (traj.eval(t + h).vehicle_position().unwrap()
                - traj.eval(t - h).vehicle_position().unwrap())
                / (2.0 * h);
            assert!((fd - v.v).norm() < 1e-7, "t = {t}: {:e}", (fd - v.v).norm());
        }
        assert!(patrol_reference(PatrolTimes::paper(), 0.3, None).unwrap().eval(3.0).vehicle().is_none());
    }

    #[test]
    fn nominal_thrust_attitude_and_rates_are_consistent() {
        let m = TetherModel::paper();
        let traj = patrol_reference(PatrolTimes::paper(), 0.3, None).unwrap();
        let pf = moving_platform();
        for t in [3.0, 15.5, 27.0, 44.0] {
            let r = traj.eval(t);
            let n = tether_nominal(&m, &r, &pf).unwrap();
            // Thrust vector = Φ; the link force = J̄ l̈ − τ̄; ZYX yaw as asked.
            let tj = thrust_vector(&m, &Jet::from_derivatives(r.q), &pf.position_jet(), &pf.rotation_jet());
            assert!((n.vehicle.q_wb * Vector3::z() * n.thrust - tj.thrust.value()).norm() < 1e-12);
            assert!((n.link_force - m.link_force(r.q[2].x)).abs() < 1e-12);
            assert!((n.vehicle.yaw() - 0.3).abs() < 1e-12);
        }
        // Rates and their derivatives against finite differences of the map along time, on a
        // still (tilted, turned) platform, where the reference is all that moves.
        let still = PlatformState::at_rest(
            Vector3::new(0.5, 0.2, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4),
        );
        for t in [3.0, 15.5, 27.0, 44.0] {
            let n = tether_nominal(&m, &traj.eval(t), &still).unwrap();
            let h = 1e-5;
            let (a, b) = (
                tether_nominal(&m, &traj.eval(t - h), &still).unwrap(),
                tether_nominal(&m, &traj.eval(t + h), &still).unwrap(),
            );
            let w_fd = hitch_core::so3::log(&(a.vehicle.q_wb.inverse() * b.vehicle.q_wb)) / (2.0 * h);
            assert!((w_fd - n.vehicle.w_b).norm() < 1e-7, "t = {t}: ω {:?} vs {:?}", n.vehicle.w_b, w_fd);
            assert!(((b.vehicle.w_b - a.vehicle.w_b) / (2.0 * h) - n.dw_b).norm() < 1e-6);
            assert!(((b.thrust - a.thrust) / (2.0 * h) - n.thrust_rate).abs() < 1e-6);
            assert!(((b.thrust_rate - a.thrust_rate) / (2.0 * h) - n.thrust_acc).abs() < 1e-5);
            assert!(((b.vehicle.p_w - a.vehicle.p_w) / (2.0 * h) - n.vehicle.v_w).norm() < 1e-8);
            // The vehicle is where the link puts it.
            let q = traj.eval(t).q[0];
            let p = still.p_w[0] + still.q_wc * (link_direction(q.y, q.z) * q.x);
            assert!((n.vehicle.p_w - p).norm() < 1e-12);
        }
    }

    #[test]
    fn patrol_starts_and_ends_at_rest_and_loiters_on_its_circle() {
        let tr = patrol_reference(PatrolTimes::paper(), 0.0, None).unwrap();
        let r0 = tr.eval(0.0);
        assert!((r0.q[0] - Vector3::new(0.5, 40f64.to_radians(), 0.0)).norm() < 1e-12);
        assert!(r0.q[1].norm() < 1e-12);
        let re = tr.eval(50.0);
        assert!((re.q[0].x - 0.3).abs() < 1e-12 && re.q[1].norm() < 1e-12);
        // On the loiter waypoints the vehicle is 1.5 m above the winch, 1 m off its axis.
        let t = 12.0 + 2.6 * 3.0;
        let q = tr.eval(t).q[0];
        let s = link_direction(q.y, q.z) * q.x;
        assert!((s.z - 1.5).abs() < 1e-9 && ((s.x * s.x + s.y * s.y).sqrt() - 1.0).abs() < 1e-9);
        assert!(patrol_reference(PatrolTimes { t_circ: 10.0, t_land: 5.0, t_end: 50.0 }, 0.0, None).is_err());
        // From a longer take-off: the same circle from then on (its waypoints do not move).
        let far = patrol_reference_from(PatrolTimes::paper(), 1.5, 1.4, 0.0, None).unwrap();
        assert!((far.eval(0.0).q[0] - Vector3::new(1.5, 40f64.to_radians(), 0.0)).norm() < 1e-12);
        assert!((far.eval(50.0).q[0] - Vector3::new(1.4, 50f64.to_radians(), 0.0)).norm() < 1e-12);
        let on_circle = |tr: &TetherTrajectory| {
            let q = tr.eval(t).q[0];
            link_direction(q.y, q.z) * q.x
        };
        assert!((on_circle(&far) - on_circle(&tr)).norm() < 1e-9);
        for bad in [0.0, -1.0, 2.0, f64::NAN] {
            let e = patrol_reference_from(PatrolTimes::paper(), bad, 0.3, 0.0, None).unwrap_err();
            assert_eq!(e.field, "takeoff_length");
            let e = patrol_reference_from(PatrolTimes::paper(), 0.5, bad, 0.0, None).unwrap_err();
            assert_eq!(e.field, "landing_length");
        }
    }

    #[cfg(feature = "constrained")]
    #[test]
    fn tension_bounded_plan_keeps_the_link_force_in_its_bounds() {
        let m = TetherModel::paper();
        let plan = TensionBoundedPlan {
            waypoints: vec![
                Vector3::new(0.5, 0.7, 0.0),
                Vector3::new(2.2, 1.2, 0.3),
                Vector3::new(1.2, 1.0, -0.3),
                Vector3::new(2.0, 0.8, 0.0),
            ],
            durations: vec![3.5, 2.8, 3.0],
            model: m,
            f_min: 2.0,
            f_max: 8.0,
            yaw: 0.0,
        };
        // The free minimum-snap plan breaks the bounds (so the constraint is doing work).
        let free = WaypointProblem {
            waypoints: plan.waypoints.clone(),
            durations: plan.durations.clone(),
            order: 4,
            start: EndCondition::Rest,
            end: EndCondition::Rest,
            t0: 0.0,
        }
        .solve()
        .unwrap();
        let pf = PlatformState::at_rest(Vector3::zeros(), UnitQuaternion::identity());
        let force_range = |tr: &TetherTrajectory| {
            (0..=2000)
                .map(|i| tr.eval(10.0 * i as f64 / 2000.0))
                .map(|r| tether_nominal(&m, &r, &pf).unwrap().link_force)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), f| (a.min(f), b.max(f)))
        };
        let (flo, fhi) = force_range(&TetherTrajectory { path: free.trajectory, platform: None });
        // (measured: the free plan's link force dips to 1.44 N)
        assert!(flo < 1.6, "free plan [{flo}, {fhi}]");
        let tr = plan.solve(None).unwrap();
        let (lo, hi) = force_range(&tr);
        // The solver's tolerance: 1e-3 of the l̈ interval's half-width, J̄ × that in force.
        let tol = 1e-3 * 0.5 * 6.0;
        assert!(lo >= 2.0 - tol && hi <= 8.0 + tol, "[{lo}, {hi}]");
        // Bad inputs name the field; a winch that cannot hold still inside the bounds is refused.
        let bad = TensionBoundedPlan { f_min: -1.0, ..plan.clone() };
        assert!(bad.solve(None).unwrap_err().to_string().contains("f_min"));
        let bad = TensionBoundedPlan { f_min: 6.0, ..plan.clone() };
        assert!(bad.solve(None).unwrap_err().to_string().contains("winch_torque"));
    }
}
