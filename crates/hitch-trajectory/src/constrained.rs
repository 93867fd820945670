//! Minimum-derivative trajectories with hard constraints, solved as a conic program by clarabel.
//!
//! Same problem as [`crate::minsnap`] — waypoints, segment durations, the integrated squared
//! `r`-th derivative — plus, on a sampling grid of every segment:
//!
//! - velocity and acceleration bounds per axis (`|v_a| ≤ v_max,a`, linear inequalities),
//! - bounds on their norms (`‖v‖ ≤ v_max`, second-order cones),
//! - an axis-aligned box corridor per segment (`lo ≤ p ≤ hi`).
//!
//! Variables are the unit-interval coefficients of every segment and axis; the pieces join
//! with continuous derivatives `1 … r−1` (the Hermite data of [`crate::minsnap`], so without
//! active inequalities the optimum is exactly the linear-time one). After a solve the
//! constraints are checked on a grid 10× finer; if any is violated by more than the tolerance,
//! the enforcement grid is doubled and the problem solved again, so a returned trajectory meets
//! every bound to the stated tolerance on the 10× grid. An infeasible set of constraints is an
//! error that names the constraint family and the segment, found by pre-checks (a waypoint
//! outside its corridor, a mean speed above the bound) or, after the solver's certificate, by
//! dropping constraint groups until the problem becomes feasible.

use crate::minsnap::{EndCondition, WaypointProblem};
use crate::polynomial::{PiecewisePolynomial, PiecewisePolynomial1};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};
use hitch_core::ParamError;
use nalgebra::Vector3;

/// Kinematic bounds; `None` leaves a bound out.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    /// Largest `|v_a|` per axis (m/s).
    pub v_axis: Option<Vector3<f64>>,
    /// Largest `‖v‖` (m/s).
    pub v_norm: Option<f64>,
    /// Largest `|a_a|` per axis (m/s²).
    pub a_axis: Option<Vector3<f64>>,
    /// Largest `‖a‖` (m/s²).
    pub a_norm: Option<f64>,
}

/// An axis-aligned box the segment must stay in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxCorridor {
    /// Lower corner (m).
    pub lo: Vector3<f64>,
    /// Upper corner (m).
    pub hi: Vector3<f64>,
}

/// A constrained minimum-derivative problem.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstrainedProblem {
    /// Waypoints, durations, order, end conditions, start time.
    pub base: WaypointProblem,
    /// Kinematic bounds.
    pub limits: Limits,
    /// One corridor per segment, or none.
    pub corridors: Option<Vec<BoxCorridor>>,
    /// Initial enforcement grid: samples per segment, endpoints included (≥ 2).
    pub samples_per_segment: usize,
    /// Allowed violation on the 10× verification grid, as a fraction of each bound (corridors:
    /// of the box's smallest side).
    pub tolerance: f64,
}

impl ConstrainedProblem {
    /// A problem with the default grid (12 samples per segment) and tolerance (1e-3).
    pub fn new(base: WaypointProblem, limits: Limits) -> Self {
        Self { base, limits, corridors: None, samples_per_segment: 12, tolerance: 1e-3 }
    }
}

/// Which constraint family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Per-axis velocity bound.
    VelocityAxis,
    /// Velocity norm bound.
    VelocityNorm,
    /// Per-axis acceleration bound.
    AccelerationAxis,
    /// Acceleration norm bound.
    AccelerationNorm,
    /// Box corridor.
    Corridor,
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Family::VelocityAxis => "per-axis velocity bound",
            Family::VelocityNorm => "velocity norm bound",
            Family::AccelerationAxis => "per-axis acceleration bound",
            Family::AccelerationNorm => "acceleration norm bound",
            Family::Corridor => "corridor",
        })
    }
}

/// Why a constrained problem has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConstrainedError {
    /// Bad input.
    #[error(transparent)]
    Invalid(#[from] ParamError),
    /// The constraints cannot all hold.
    #[error("infeasible: the {family} cannot hold on segment {segment}: {detail}")]
    Infeasible {
        /// The constraint family.
        family: Family,
        /// The segment (0-based).
        segment: usize,
        /// What was found.
        detail: String,
    },
    /// The solver stopped without a solution or certificate.
    #[error("solver stopped with status {0}")]
    Solver(String),
}

/// A solution and how well it meets the bounds.
#[derive(Debug, Clone)]
pub struct ConstrainedSolution {
    /// The trajectory.
    pub trajectory: PiecewisePolynomial,
    /// `Σ_axes Σᵢ ∫ (p⁽ʳ⁾)² dt`.
    pub cost: f64,
    /// Largest violation found on the 10× verification grid, relative to the bound (≤ 0: none).
    pub max_violation: f64,
    /// Samples per segment of the final enforcement grid.
    pub samples_per_segment: usize,
    /// Conic solves performed.
    pub solves: usize,
}

fn fall(k: usize, d: usize) -> f64 {
    (0..d).map(|m| (k - m) as f64).product()
}

/// Row of `p⁽ᵈ⁾(s)` (physical units) over the `m` unit-interval coefficients, for duration `t`.
fn deriv_row(m: usize, d: usize, s: f64, t: f64) -> Vec<(usize, f64)> {
    (d..m).map(|j| (j, fall(j, d) * s.powi((j - d) as i32) / t.powi(d as i32))).collect()
}

/// Sparse rows under construction, with their cone layout.
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    fn push(&mut self, entries: &[(usize, f64)], b: f64) {
        let r = self.b.len();
        for &(j, v) in entries {
            self.i.push(r);
            self.j.push(j);
            self.v.push(v);
        }
        self.b.push(b);
    }
}

/// Which constraint groups a solve includes: `(family, segment)` pairs to leave out.
type Dropped = Vec<(Family, Option<usize>)>;

impl ConstrainedProblem {
    fn validate(&self) -> Result<(), ConstrainedError> {
        // The unconstrained solve validates the base problem.
        let l = &self.limits;
        let pos = |name: &str, v: f64| hitch_core::error::check_positive(name, v).map(|_| ());
        if let Some(v) = l.v_axis {
            hitch_core::error::check_vec3("limits.v_axis", &v, true)?;
        }
        if let Some(v) = l.a_axis {
            hitch_core::error::check_vec3("limits.a_axis", &v, true)?;
        }
        if let Some(v) = l.v_norm {
            pos("limits.v_norm", v)?;
        }
        if let Some(v) = l.a_norm {
            pos("limits.a_norm", v)?;
        }
        if self.samples_per_segment < 2 {
            return Err(ParamError::new("samples_per_segment", self.samples_per_segment, ">= 2").into());
        }
        hitch_core::error::check_range("tolerance", self.tolerance, 1e-9, 0.5)?;
        let n = self.base.durations.len();
        if let Some(c) = &self.corridors {
            if c.len() != n {
                return Err(ParamError::new("corridors", c.len(), format!("one per segment ({n})")).into());
            }
            for (i, b) in c.iter().enumerate() {
                for a in 0..3 {
                    if !(b.lo[a].is_finite() && b.hi[a].is_finite() && b.hi[a] > b.lo[a]) {
                        return Err(ParamError::new(
                            format!("corridors[{i}]"),
                            format!("{:?}..{:?}", b.lo, b.hi),
                            "finite with hi > lo",
                        )
                        .into());
                    }
                }
            }
        }
        Ok(())
    }

    /// Necessary conditions that name the culprit directly.
    fn prechecks(&self) -> Result<(), ConstrainedError> {
        let w = &self.base.waypoints;
        for (i, t) in self.base.durations.iter().enumerate() {
            let d = w[i + 1] - w[i];
            if let Some(v) = self.limits.v_norm
                && d.norm() / t > v * (1.0 + 1e-12)
            {
                return Err(ConstrainedError::Infeasible {
                    family: Family::VelocityNorm,
                    segment: i,
                    detail: format!(
                        "the mean speed {:.3} m/s over {t} s exceeds the bound {v} m/s",
                        d.norm() / t
                    ),
                });
            }
            if let Some(v) = self.limits.v_axis {
                for a in 0..3 {
                    if d[a].abs() / t > v[a] * (1.0 + 1e-12) {
                        return Err(ConstrainedError::Infeasible {
                            family: Family::VelocityAxis,
                            segment: i,
                            detail: format!(
                                "axis {a} needs a mean {:.3} m/s above the bound {} m/s",
                                d[a].abs() / t,
                                v[a]
                            ),
                        });
                    }
                }
            }
            if let Some(c) = &self.corridors {
                for (k, p) in [(i, w[i]), (i + 1, w[i + 1])] {
                    if (0..3).any(|a| p[a] < c[i].lo[a] || p[a] > c[i].hi[a]) {
                        return Err(ConstrainedError::Infeasible {
                            family: Family::Corridor,
                            segment: i,
                            detail: format!(
                                "waypoint {k} {p:?} lies outside the corridor {:?}..{:?}",
                                c[i].lo, c[i].hi
                            ),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Solve; see the module docs.
    pub fn solve(&self) -> Result<ConstrainedSolution, ConstrainedError> {
        self.validate()?;
        // Validates the base problem (and gives the unconstrained cost as a sanity bound).
        self.base.solve()?;
        self.prechecks()?;
        let mut samples = self.samples_per_segment;
        for solves in 1..=4 {
            let (x, cost, status) = self.solve_once(samples, &Vec::new())?;
            match status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => {
                    let trajectory = self.to_trajectory(&x)?;
                    let max_violation = self.max_violation(&trajectory, 10 * (samples - 1) + 1);
                    if max_violation <= self.tolerance {
                        return Ok(ConstrainedSolution {
                            trajectory,
                            cost,
                            max_violation,
                            samples_per_segment: samples,
                            solves,
                        });
                    }
                    samples = 2 * samples - 1;
                }
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    return Err(self.diagnose(samples));
                }
                other => return Err(ConstrainedError::Solver(format!("{other:?}"))),
            }
        }
        Err(ConstrainedError::Solver(format!(
            "violations above the tolerance {} remain after refining the grid to {samples} samples per segment",
            self.tolerance
        )))
    }

    fn n_vars(&self) -> usize {
        3 * self.base.durations.len() * 2 * self.base.order
    }

    fn var(&self, seg: usize, axis: usize, j: usize) -> usize {
        (seg * 3 + axis) * 2 * self.base.order + j
    }

    fn solve_once(
        &self,
        samples: usize,
        dropped: &Dropped,
    ) -> Result<(Vec<f64>, f64, SolverStatus), ConstrainedError> {
        let pb = &self.base;
        let r = pb.order;
        let m = 2 * r;
        let n = pb.durations.len();
        let nv = self.n_vars();
        // Cost: T^{1−2r} ĉᵀ Q ĉ per segment and axis; clarabel minimises ½ xᵀ P x.
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        for (i, &t) in pb.durations.iter().enumerate() {
            let scale = 2.0 * t.powi(1 - 2 * r as i32);
            for a in 0..3 {
                for j in r..m {
                    for l in j..m {
                        let q = fall(j, r) * fall(l, r) / (j + l + 1 - 2 * r) as f64;
                        pi.push(self.var(i, a, j));
                        pj.push(self.var(i, a, l));
                        pv.push(scale * q);
                    }
                }
            }
        }
        let p = CscMatrix::new_from_triplets(nv, nv, pi, pj, pv);
        let q = vec![0.0; nv];
        let mut rows = Rows { i: Vec::new(), j: Vec::new(), v: Vec::new(), b: Vec::new() };
        let shift = |e: Vec<(usize, f64)>, i: usize, a: usize, sign: f64| -> Vec<(usize, f64)> {
            e.into_iter().map(|(j, v)| (self.var(i, a, j), sign * v)).collect()
        };
        // Equalities: positions, end derivatives, continuity of derivatives 1..r−1.
        for i in 0..n {
            let t = pb.durations[i];
            for a in 0..3 {
                rows.push(&shift(deriv_row(m, 0, 0.0, t), i, a, 1.0), pb.waypoints[i][a]);
                rows.push(&shift(deriv_row(m, 0, 1.0, t), i, a, 1.0), pb.waypoints[i + 1][a]);
            }
        }
        let end_values = |c: &EndCondition| -> Option<Vec<Vector3<f64>>> {
            match c {
                EndCondition::Rest => Some(vec![Vector3::zeros(); r - 1]),
                EndCondition::Fixed(d) => {
                    Some((0..r - 1).map(|k| d.get(k).copied().unwrap_or_else(Vector3::zeros)).collect())
                }
                EndCondition::Free => None,
            }
        };
        if let Some(d) = end_values(&pb.start) {
            for (k, dk) in d.iter().enumerate() {
                for (a, val) in dk.iter().enumerate() {
                    rows.push(&shift(deriv_row(m, k + 1, 0.0, pb.durations[0]), 0, a, 1.0), *val);
                }
            }
        }
        if let Some(d) = end_values(&pb.end) {
            for (k, dk) in d.iter().enumerate() {
                for (a, val) in dk.iter().enumerate() {
                    rows.push(&shift(deriv_row(m, k + 1, 1.0, pb.durations[n - 1]), n - 1, a, 1.0), *val);
                }
            }
        }
        for i in 1..n {
            for k in 1..r {
                for a in 0..3 {
                    let mut e = shift(deriv_row(m, k, 1.0, pb.durations[i - 1]), i - 1, a, 1.0);
                    e.extend(shift(deriv_row(m, k, 0.0, pb.durations[i]), i, a, -1.0));
                    rows.push(&e, 0.0);
                }
            }
        }
        let n_eq = rows.b.len();
        let keep =
            |f: Family, i: usize| !dropped.iter().any(|(df, ds)| *df == f && ds.is_none_or(|s| s == i));
        // Linear inequalities (b − A x ≥ 0).
        let grid: Vec<f64> = (0..samples).map(|k| k as f64 / (samples - 1) as f64).collect();
        let l = &self.limits;
        for i in 0..n {
            let t = pb.durations[i];
            for &s in &grid {
                for (fam, bound, d) in
                    [(Family::VelocityAxis, l.v_axis, 1), (Family::AccelerationAxis, l.a_axis, 2)]
                {
                    if let (Some(bnd), true) = (bound, keep(fam, i)) {
                        for a in 0..3 {
                            let e = shift(deriv_row(m, d, s, t), i, a, 1.0);
                            rows.push(&e, bnd[a]);
                            let neg: Vec<(usize, f64)> = e.iter().map(|(j, v)| (*j, -v)).collect();
                            rows.push(&neg, bnd[a]);
                        }
                    }
                }
                if let (Some(c), true) = (&self.corridors, keep(Family::Corridor, i)) {
                    for a in 0..3 {
                        let e = shift(deriv_row(m, 0, s, t), i, a, 1.0);
                        rows.push(&e, c[i].hi[a]);
                        let neg: Vec<(usize, f64)> = e.iter().map(|(j, v)| (*j, -v)).collect();
                        rows.push(&neg, -c[i].lo[a]);
                    }
                }
            }
        }
        let n_ineq = rows.b.len() - n_eq;
        // Second-order cones: (bound, −A_v x) with bound − 0 ≥ ‖A_v x‖.
        let mut n_soc = 0;
        for i in 0..n {
            let t = pb.durations[i];
            for &s in &grid {
                for (fam, bound, d) in
                    [(Family::VelocityNorm, l.v_norm, 1), (Family::AccelerationNorm, l.a_norm, 2)]
                {
                    if let (Some(bnd), true) = (bound, keep(fam, i)) {
                        rows.push(&[], bnd);
                        for a in 0..3 {
                            let neg: Vec<(usize, f64)> = shift(deriv_row(m, d, s, t), i, a, -1.0);
                            rows.push(&neg, 0.0);
                        }
                        n_soc += 1;
                    }
                }
            }
        }
        let nrows = rows.b.len();
        let a = CscMatrix::new_from_triplets(nrows, nv, rows.i, rows.j, rows.v);
        let mut cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(n_eq)];
        if n_ineq > 0 {
            cones.push(NonnegativeConeT(n_ineq));
        }
        cones.extend((0..n_soc).map(|_| SecondOrderConeT(4)));
        let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
        let mut solver = DefaultSolver::new(&p, &q, &a, &rows.b, &cones, settings)
            .map_err(|e| ConstrainedError::Solver(format!("{e:?}")))?;
        solver.solve();
        let sol = &solver.solution;
        Ok((sol.x.clone(), sol.obj_val, sol.status))
    }

    fn to_trajectory(&self, x: &[f64]) -> Result<PiecewisePolynomial, ConstrainedError> {
        let pb = &self.base;
        let m = 2 * pb.order;
        let mut knots = vec![pb.t0];
        for t in &pb.durations {
            knots.push(knots.last().expect("non-empty") + t);
        }
        let axis = |a: usize| -> Result<PiecewisePolynomial1, ParamError> {
            let rows = (0..pb.durations.len())
                .map(|i| (0..m).map(|j| x[self.var(i, a, j)] / pb.durations[i].powi(j as i32)).collect())
                .collect();
            PiecewisePolynomial1::new(knots.clone(), rows)
        };
        Ok(PiecewisePolynomial { axes: [axis(0)?, axis(1)?, axis(2)?], yaw: None })
    }

    /// Largest relative violation of any bound at `k` evenly spaced samples per segment.
    pub fn max_violation(&self, tr: &PiecewisePolynomial, k: usize) -> f64 {
        let l = &self.limits;
        let mut worst = f64::NEG_INFINITY;
        for (i, &t) in self.base.durations.iter().enumerate() {
            for s in 0..k {
                let tau = t * s as f64 / (k - 1) as f64;
                let d: [[f64; 3]; 3] = std::array::from_fn(|a| tr.axes[a].eval_segment::<3>(i, tau));
                let p = Vector3::new(d[0][0], d[1][0], d[2][0]);
                let v = Vector3::new(d[0][1], d[1][1], d[2][1]);
                let acc = Vector3::new(d[0][2], d[1][2], d[2][2]);
                if let Some(b) = l.v_axis {
                    worst =
                        worst.max((0..3).map(|a| v[a].abs() / b[a] - 1.0).fold(f64::NEG_INFINITY, f64::max));
                }
                if let Some(b) = l.a_axis {
                    worst = worst
                        .max((0..3).map(|a| acc[a].abs() / b[a] - 1.0).fold(f64::NEG_INFINITY, f64::max));
                }
                if let Some(b) = l.v_norm {
                    worst = worst.max(v.norm() / b - 1.0);
                }
                if let Some(b) = l.a_norm {
                    worst = worst.max(acc.norm() / b - 1.0);
                }
                if let Some(c) = &self.corridors {
                    let side = (c[i].hi - c[i].lo).min();
                    for a in 0..3 {
                        worst = worst.max((p[a] - c[i].hi[a]) / side).max((c[i].lo[a] - p[a]) / side);
                    }
                }
            }
        }
        worst.max(-1.0)
    }

    /// After an infeasibility certificate: find a constraint group whose removal restores
    /// feasibility — first the family, then the segment.
    fn diagnose(&self, samples: usize) -> ConstrainedError {
        let feasible = |dropped: &Dropped| {
            matches!(
                self.solve_once(samples, dropped).map(|r| r.2),
                Ok(SolverStatus::Solved | SolverStatus::AlmostSolved)
            )
        };
        let families = [
            Family::VelocityAxis,
            Family::VelocityNorm,
            Family::AccelerationAxis,
            Family::AccelerationNorm,
            Family::Corridor,
        ];
        for fam in families {
            if feasible(&vec![(fam, None)]) {
                for seg in 0..self.base.durations.len() {
                    if feasible(&vec![(fam, Some(seg))]) {
                        return ConstrainedError::Infeasible {
                            family: fam,
                            segment: seg,
                            detail: "the problem becomes feasible when this segment's bound is dropped; allow more time or relax the bound".into(),
                        };
                    }
                }
                return ConstrainedError::Infeasible {
                    family: fam,
                    segment: 0,
                    detail: "no single segment is to blame: the bound cannot hold over the whole course; allow more time".into(),
                };
            }
        }
        ConstrainedError::Infeasible {
            family: families[0],
            segment: 0,
            detail: "the bounds conflict jointly (no single family's removal restores feasibility)".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hitch_core::Trajectory;

    fn base() -> WaypointProblem {
        WaypointProblem {
            waypoints: vec![
                Vector3::new(0.0, 0.0, 1.0),
                Vector3::new(2.0, 1.0, 1.5),
                Vector3::new(4.0, 0.0, 2.0),
                Vector3::new(5.0, -2.0, 2.5),
                Vector3::new(3.0, -4.0, 2.0),
                Vector3::new(0.0, -3.0, 1.0),
            ],
            durations: vec![1.6, 1.6, 1.4, 1.9, 1.9],
            order: 4,
            start: EndCondition::Rest,
            end: EndCondition::Rest,
            t0: 0.0,
        }
    }

    #[test]
    fn without_active_bounds_the_qp_equals_the_linear_time_optimum() {
        let fast = base().solve().unwrap();
        let qp = ConstrainedProblem::new(base(), Limits::default()).solve().unwrap();
        let rel = (qp.cost - fast.cost).abs() / fast.cost;
        assert!(rel < 1e-6, "relative cost difference {rel:e}");
        for k in 0..50 {
            let t = 8.4 * k as f64 / 49.0;
            assert!((qp.trajectory.eval(t).p - fast.trajectory.eval(t).p).norm() < 1e-4);
        }
    }

    #[test]
    fn bounds_hold_on_the_10x_grid_and_cost_rises() {
        let free = base().solve().unwrap();
        let vmax_free = free.trajectory.sample(2000).iter().map(|(_, r)| r.v.norm()).fold(0.0, f64::max);
        let amax_free = free.trajectory.sample(2000).iter().map(|(_, r)| r.a.norm()).fold(0.0, f64::max);
        let ax_free = free.trajectory.sample(2000).iter().map(|(_, r)| r.a.x.abs()).fold(0.0, f64::max);
        // Tighten every bound 10 % below what the unconstrained optimum uses.
        let limits = Limits {
            v_norm: Some(0.9 * vmax_free),
            a_norm: Some(0.9 * amax_free),
            v_axis: None,
            a_axis: Some(Vector3::new(0.9 * ax_free, 10.0, 10.0)),
        };
        let pb = ConstrainedProblem::new(base(), limits);
        let sol = pb.solve().unwrap();
        assert!(sol.cost > free.cost);
        // Independent check at 50 samples per segment.
        let v = pb.max_violation(&sol.trajectory, 1000);
        assert!(v <= pb.tolerance, "violation {v}");
        assert!(sol.max_violation <= pb.tolerance);
        // Waypoints still interpolated.
        let mut t = 0.0;
        for (i, w) in base().waypoints.iter().enumerate() {
            assert!((sol.trajectory.eval(t).p - w).norm() < 1e-6);
            t += base().durations.get(i).copied().unwrap_or(0.0);
        }
    }

    #[test]
    fn corridors_are_respected() {
        let b = base();
        let corridors: Vec<BoxCorridor> = b
            .waypoints
            .windows(2)
            .map(|w| BoxCorridor {
                lo: w[0].inf(&w[1]) - Vector3::repeat(0.15),
                hi: w[0].sup(&w[1]) + Vector3::repeat(0.15),
            })
            .collect();
        let pb = ConstrainedProblem {
            corridors: Some(corridors),
            ..ConstrainedProblem::new(b, Limits::default())
        };
        let sol = pb.solve().unwrap();
        assert!(pb.max_violation(&sol.trajectory, 1000) <= pb.tolerance);
    }

    #[test]
    fn infeasible_sets_name_the_constraint_and_segment() {
        // Mean speed of segment 3 is 2.0/... above the bound: caught by the pre-check.
        let pb = ConstrainedProblem::new(base(), Limits { v_norm: Some(1.2), ..Limits::default() });
        match pb.solve() {
            Err(ConstrainedError::Infeasible { family: Family::VelocityNorm, segment, .. }) => {
                assert_eq!(segment, 0)
            }
            other => panic!("{other:?}"),
        }
        // An acceleration bound too low for the rest-to-rest start: found by the solver.
        let pb = ConstrainedProblem::new(
            base(),
            Limits { a_axis: Some(Vector3::repeat(0.3)), ..Limits::default() },
        );
        match pb.solve() {
            Err(e @ ConstrainedError::Infeasible { family: Family::AccelerationAxis, .. }) => {
                assert!(e.to_string().contains("per-axis acceleration bound"), "{e}")
            }
            other => panic!("{other:?}"),
        }
        // Waypoint outside its corridor.
        let mut c = vec![BoxCorridor { lo: Vector3::repeat(-10.0), hi: Vector3::repeat(10.0) }; 5];
        c[2].hi.x = 3.0;
        let pb =
            ConstrainedProblem { corridors: Some(c), ..ConstrainedProblem::new(base(), Limits::default()) };
        match pb.solve() {
            Err(ConstrainedError::Infeasible { family: Family::Corridor, segment: 2, detail }) => {
                assert!(detail.contains("waypoint 2"))
            }
            other => panic!("{other:?}"),
        }
    }
}
