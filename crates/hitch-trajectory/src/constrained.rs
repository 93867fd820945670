//! Minimum-derivative trajectories with hard constraints, solved as a conic program by clarabel.
//!
//! Same problem as [`crate::minsnap`] — waypoints, segment durations, the integrated squared
//! `r`-th derivative — plus, on a sampling grid of every segment:
//!
//! - velocity and acceleration bounds per axis (`|v_a| ≤ v_max,a`, linear inequalities), and
//!   one-sided or asymmetric acceleration bounds per axis (`lo_a ≤ a_a ≤ hi_a`: a tethered
//!   vehicle's link force keeps `l̈` in such an interval),
//! - bounds on their norms (`‖v‖ ≤ v_max`, second-order cones),
//! - an axis-aligned box corridor per segment (`lo ≤ p ≤ hi`).
//!
//! The decision variables are the Hermite data of [`crate::minsnap`]: the derivatives `1 … r−1`
//! at every waypoint not fixed by an end condition. Positions and the continuity of those
//! derivatives are thus built in (no equality constraints), the cost is the same
//! block-tridiagonal quadratic, and without active inequalities the optimum is exactly the
//! linear-time one. After a solve the
//! constraints are checked on a grid 10× finer; if any is violated by more than the tolerance,
//! the points where the violation peaks join the enforcement grid and the problem is solved
//! again, so a returned trajectory meets every bound to the stated tolerance on the 10× grid.
//! On the enforcement grid the bounds are tightened by the tolerance (a relative margin of
//! 1e-3 by default), which absorbs the overshoot between grid points in most cases. An infeasible set of constraints is an
//! error that names the constraint family and the segment, found by pre-checks (a waypoint
//! outside its corridor, a mean speed above the bound) or, after the solver's certificate, by
//! dropping constraint groups until the problem becomes feasible.
//!
//! One algorithm (formulation, solve, verification and refinement, diagnosis) kept in one file
//! of about 700 lines because it reads best whole; its tests are in `constrained/tests.rs`.

use crate::minsnap::{EndCondition, WaypointProblem, fall};
use crate::polynomial::{PiecewisePolynomial, PiecewisePolynomial1};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT,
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
    /// An interval per axis, `lo ≤ a ≤ hi` (m/s²; `lo < hi`, either sign, ±∞ leaves a side
    /// free).
    pub a_box: Option<(Vector3<f64>, Vector3<f64>)>,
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
    /// A problem with the default grid (8 samples per segment) and tolerance (1e-3).
    pub fn new(base: WaypointProblem, limits: Limits) -> Self {
        Self { base, limits, corridors: None, samples_per_segment: 8, tolerance: 1e-3 }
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
    /// Per-axis acceleration interval.
    AccelerationBox,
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
            Family::AccelerationBox => "per-axis acceleration interval",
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
    /// Points per segment of the verification grid (10× the initial enforcement grid).
    pub verification_samples: usize,
    /// Enforcement points over all segments in the final solve (the initial grid plus the
    /// points added where the verification grid found violations).
    pub constraint_points: usize,
    /// Conic solves performed.
    pub solves: usize,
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

/// One Hermite datum of a segment: a decision variable or a known value.
#[derive(Debug, Clone, Copy)]
enum Entry {
    Var(usize),
    Known(f64),
}

/// The decision variables: the derivatives `1 … r−1` at every waypoint whose derivatives are
/// not fixed (the interior ones, and free ends); positions are always known.
struct Hermite {
    r: usize,
    base: Vec<Option<usize>>,
    known: Vec<Option<Vec<Vector3<f64>>>>,
    nv: usize,
    minv: nalgebra::DMatrix<f64>,
    h1: nalgebra::DMatrix<f64>,
}

impl Hermite {
    /// Hermite data `[q_i, d¹…d^{r−1} at i, q_{i+1}, d¹…d^{r−1} at i+1]` of segment `i`, axis `a`.
    fn entries(&self, pb: &WaypointProblem, i: usize, a: usize) -> Vec<Entry> {
        let r = self.r;
        let mut e = Vec::with_capacity(2 * r);
        for k in [i, i + 1] {
            e.push(Entry::Known(pb.waypoints[k][a]));
            for d in 0..r - 1 {
                e.push(match (&self.known[k], self.base[k]) {
                    (Some(v), _) => Entry::Known(v[d][a]),
                    (None, Some(b)) => Entry::Var(b + a * (r - 1) + d),
                    (None, None) => unreachable!("every waypoint is known or has variables"),
                });
            }
        }
        e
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
        if let Some((lo, hi)) = l.a_box {
            for a in 0..3 {
                if lo[a].is_nan()
                    || hi[a].is_nan()
                    || lo[a] >= hi[a]
                    || lo[a] == f64::INFINITY
                    || hi[a] == f64::NEG_INFINITY
                {
                    return Err(ParamError::new(
                        format!("limits.a_box[{a}]"),
                        format!("[{}, {}]", lo[a], hi[a]),
                        "an interval lo < hi (m/s^2)",
                    )
                    .into());
                }
            }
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
        let unconstrained = self.base.solve()?.trajectory;
        self.prechecks()?;
        let m0 = self.samples_per_segment;
        let mut grids: Vec<Vec<f64>> =
            vec![(0..m0).map(|k| k as f64 / (m0 - 1) as f64).collect(); self.base.durations.len()];
        let fine = 10 * (m0 - 1) + 1;
        // Seed the grid with the peaks of the unconstrained optimum's violation profile: active
        // bounds of the constrained optimum sit near them.
        self.add_peaks(&unconstrained, &mut grids, fine, -0.3);
        for solves in 1..=8 {
            let (x, cost, status) = self.solve_once(&grids, &Vec::new())?;
            match status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => {
                    let trajectory = self.to_trajectory(&x)?;
                    let max_violation = self.max_violation(&trajectory, fine);
                    if max_violation <= self.tolerance {
                        return Ok(ConstrainedSolution {
                            trajectory,
                            cost,
                            max_violation,
                            verification_samples: fine,
                            constraint_points: grids.iter().map(Vec::len).sum(),
                            solves,
                        });
                    }
                    // Enforce the bounds also where the verification grid found the local
                    // maxima of the violation.
                    self.add_peaks(&trajectory, &mut grids, fine, 0.25 * self.tolerance);
                }
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    return Err(self.diagnose(&grids));
                }
                other => return Err(ConstrainedError::Solver(format!("{other:?}"))),
            }
        }
        Err(ConstrainedError::Solver(format!(
            "violations above the tolerance {} remain after 8 refinements of the enforcement grid",
            self.tolerance
        )))
    }

    /// The Hermite parametrisation: which waypoint derivatives are decision variables, the known
    /// ones, and the unit-interval matrices.
    fn layout(&self) -> Hermite {
        let pb = &self.base;
        let r = pb.order;
        let n = pb.durations.len();
        let rm = r - 1;
        let known_end = |c: &EndCondition| -> Option<Vec<Vector3<f64>>> {
            match c {
                EndCondition::Rest => Some(vec![Vector3::zeros(); rm]),
                EndCondition::Fixed(d) => {
                    Some((0..rm).map(|k| d.get(k).copied().unwrap_or_else(Vector3::zeros)).collect())
                }
                EndCondition::Free => None,
            }
        };
        let mut known: Vec<Option<Vec<Vector3<f64>>>> = vec![None; n + 1];
        known[0] = known_end(&pb.start);
        known[n] = known_end(&pb.end);
        let mut base = vec![None; n + 1];
        let mut nv = 0;
        for (k, b) in base.iter_mut().enumerate() {
            if known[k].is_none() {
                *b = Some(nv);
                nv += 3 * rm;
            }
        }
        let (minv, h1) = crate::minsnap::unit_matrices(r);
        Hermite { r, base, known, nv, minv, h1 }
    }

    fn solve_once(
        &self,
        grids: &[Vec<f64>],
        dropped: &Dropped,
    ) -> Result<(Vec<f64>, f64, SolverStatus), ConstrainedError> {
        let pb = &self.base;
        let h = self.layout();
        let r = h.r;
        let m = 2 * r;
        let n = pb.durations.len();
        let nv = h.nv;
        // Cost Σ xᵢᵀ Hᵢ xᵢ over segments and axes, split into variable–variable (P), variable–known
        // (q) and known–known (constant) parts; clarabel minimises ½ zᵀ P z + qᵀ z.
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        let mut q = vec![0.0; nv];
        let mut constant = 0.0;
        for i in 0..n {
            let t = pb.durations[i];
            for a in 0..3 {
                let ent = h.entries(pb, i, a);
                for ja in 0..m {
                    for jb in 0..m {
                        let e = (1 + ja % r + jb % r) as i32 - 2 * r as i32;
                        let hab = h.h1[(ja, jb)] * t.powi(e);
                        match (ent[ja], ent[jb]) {
                            (Entry::Var(u), Entry::Var(v)) => {
                                if u <= v {
                                    pi.push(u);
                                    pj.push(v);
                                    pv.push(2.0 * hab);
                                }
                            }
                            (Entry::Var(u), Entry::Known(c)) | (Entry::Known(c), Entry::Var(u)) => {
                                q[u] += hab * c
                            }
                            (Entry::Known(c1), Entry::Known(c2)) => constant += hab * c1 * c2,
                        }
                    }
                }
            }
        }
        // P = 2 Σ H restricted to the variables, upper triangle: a pair u < v is met from both
        // (ja, jb) orders but pushed once (the u ≤ v test), and every segment touching it adds.
        let p = CscMatrix::new_from_triplets(nv, nv, pi, pj, pv);
        let mut rows = Rows { i: Vec::new(), j: Vec::new(), v: Vec::new(), b: Vec::new() };
        // A row "value of p_a^(d)(s) on segment i" as (sparse entries over z, constant).
        let value_row = |i: usize, a: usize, d: usize, s: f64| -> (Vec<(usize, f64)>, f64) {
            let t = pb.durations[i];
            let ent = h.entries(pb, i, a);
            // p^(d)(s) = Σ_j fall(j,d) s^(j−d)/T^d ĉ_j and ĉ = M⁻¹ (D ⊙ x).
            let mut w = vec![0.0; m];
            for j in d..m {
                let cj = fall(j, d) * s.powi((j - d) as i32) / t.powi(d as i32);
                for (col, wc) in w.iter_mut().enumerate() {
                    *wc += cj * h.minv[(j, col)];
                }
            }
            let mut e = Vec::new();
            let mut c0 = 0.0;
            for (col, wc) in w.iter().enumerate() {
                let scaled = wc * t.powi((col % r) as i32);
                match ent[col] {
                    Entry::Var(u) => e.push((u, scaled)),
                    Entry::Known(c) => c0 += scaled * c,
                }
            }
            (e, c0)
        };
        let keep =
            |f: Family, i: usize| !dropped.iter().any(|(df, ds)| *df == f && ds.is_none_or(|s| s == i));
        let l = &self.limits;
        // On the enforcement grid the bounds are tightened by the tolerance, which absorbs the
        // overshoot between grid points in most cases and saves a refinement solve.
        let shrink = 1.0 - self.tolerance;
        // Linear inequalities b − A z ≥ 0, for ±(value) ≤ bound: A = ±e, b = bound ∓ c0.
        let two_sided = |rows: &mut Rows, (e, c0): (Vec<(usize, f64)>, f64), lo: f64, hi: f64| {
            rows.push(&e, hi - c0);
            let neg: Vec<(usize, f64)> = e.iter().map(|(j, v)| (*j, -v)).collect();
            rows.push(&neg, c0 - lo);
        };
        for i in 0..n {
            for &s in &grids[i] {
                for (fam, bound, d) in
                    [(Family::VelocityAxis, l.v_axis, 1), (Family::AccelerationAxis, l.a_axis, 2)]
                {
                    if let (Some(bnd), true) = (bound, keep(fam, i)) {
                        for a in 0..3 {
                            two_sided(&mut rows, value_row(i, a, d, s), -bnd[a] * shrink, bnd[a] * shrink);
                        }
                    }
                }
                if let (Some((lo, hi)), true) = (l.a_box, keep(Family::AccelerationBox, i)) {
                    for a in 0..3 {
                        // Tightened by the tolerance on each finite side (relative to the
                        // interval's half-width when both are finite, else to the bound).
                        let margin = |b: f64| {
                            let w = if (hi[a] - lo[a]).is_finite() {
                                0.5 * (hi[a] - lo[a])
                            } else {
                                b.abs().max(1e-9)
                            };
                            (1.0 - shrink) * w
                        };
                        let (l_a, h_a) = (lo[a] + margin(lo[a]), hi[a] - margin(hi[a]));
                        let (e, c0) = value_row(i, a, 2, s);
                        if h_a.is_finite() {
                            rows.push(&e, h_a - c0);
                        }
                        if l_a.is_finite() {
                            let neg: Vec<(usize, f64)> = e.iter().map(|(j, v)| (*j, -v)).collect();
                            rows.push(&neg, c0 - l_a);
                        }
                    }
                }
                if let (Some(c), true) = (&self.corridors, keep(Family::Corridor, i)) {
                    for a in 0..3 {
                        let inset = (1.0 - shrink) * (c[i].hi - c[i].lo).min();
                        two_sided(&mut rows, value_row(i, a, 0, s), c[i].lo[a] + inset, c[i].hi[a] - inset);
                    }
                }
            }
        }
        let n_ineq = rows.b.len();
        // Second-order cones (bound, value): bound ≥ ‖value‖, value = e·z + c0 → A = −e, b = c0.
        let mut n_soc = 0;
        for (i, grid) in grids.iter().enumerate() {
            for &s in grid {
                for (fam, bound, d) in
                    [(Family::VelocityNorm, l.v_norm, 1), (Family::AccelerationNorm, l.a_norm, 2)]
                {
                    if let (Some(bnd), true) = (bound, keep(fam, i)) {
                        rows.push(&[], bnd * shrink);
                        for a in 0..3 {
                            let (e, c0) = value_row(i, a, d, s);
                            let neg: Vec<(usize, f64)> = e.iter().map(|(j, v)| (*j, -v)).collect();
                            rows.push(&neg, c0);
                        }
                        n_soc += 1;
                    }
                }
            }
        }
        if rows.b.is_empty() {
            // No inequality at all: one trivially true row keeps the conic form well defined.
            rows.push(&[], 1.0);
        }
        let n_ineq = if n_ineq == 0 && n_soc == 0 { 1 } else { n_ineq };
        let nrows = rows.b.len();
        let a = CscMatrix::new_from_triplets(nrows, nv, rows.i, rows.j, rows.v);
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        if n_ineq > 0 {
            cones.push(NonnegativeConeT(n_ineq));
        }
        cones.extend((0..n_soc).map(|_| SecondOrderConeT(4)));
        let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
        let mut solver = DefaultSolver::new(&p, &q, &a, &rows.b, &cones, settings)
            .map_err(|e| ConstrainedError::Solver(format!("{e:?}")))?;
        solver.solve();
        let sol = &solver.solution;
        Ok((sol.x.clone(), sol.obj_val + constant, sol.status))
    }

    fn to_trajectory(&self, z: &[f64]) -> Result<PiecewisePolynomial, ConstrainedError> {
        let pb = &self.base;
        let h = self.layout();
        let r = h.r;
        let m = 2 * r;
        let knots = pb.knots();
        let axis = |a: usize| -> Result<PiecewisePolynomial1, ParamError> {
            let rows = (0..pb.durations.len())
                .map(|i| {
                    let t = pb.durations[i];
                    let ent = h.entries(pb, i, a);
                    let xs: Vec<f64> = (0..m)
                        .map(|col| {
                            let x = match ent[col] {
                                Entry::Var(u) => z[u],
                                Entry::Known(c) => c,
                            };
                            x * t.powi((col % r) as i32)
                        })
                        .collect();
                    (0..m)
                        .map(|j| (0..m).map(|col| h.minv[(j, col)] * xs[col]).sum::<f64>() / t.powi(j as i32))
                        .collect()
                })
                .collect();
            PiecewisePolynomial1::new(knots.clone(), rows)
        };
        Ok(PiecewisePolynomial { axes: [axis(0)?, axis(1)?, axis(2)?], yaw: None })
    }

    /// Add to each segment's grid the local maxima (on `fine` samples) of the violation profile
    /// of `tr` that exceed `threshold`.
    fn add_peaks(&self, tr: &PiecewisePolynomial, grids: &mut [Vec<f64>], fine: usize, threshold: f64) {
        for (i, g) in grids.iter_mut().enumerate() {
            let v: Vec<f64> =
                (0..fine).map(|k| self.violation_at(tr, i, k as f64 / (fine - 1) as f64)).collect();
            for k in 0..fine {
                let left = if k > 0 { v[k - 1] } else { f64::NEG_INFINITY };
                let right = if k + 1 < fine { v[k + 1] } else { f64::NEG_INFINITY };
                if v[k] > threshold && v[k] >= left && v[k] >= right && (k > 0 && k + 1 < fine) {
                    g.push(k as f64 / (fine - 1) as f64);
                }
            }
        }
    }

    /// Largest relative violation of any bound on segment `i` at unit time `s` (≤ 0: none).
    pub fn violation_at(&self, tr: &PiecewisePolynomial, i: usize, s: f64) -> f64 {
        let l = &self.limits;
        let tau = self.base.durations[i] * s;
        let d: [[f64; 3]; 3] = std::array::from_fn(|a| tr.axes[a].eval_segment::<3>(i, tau));
        let p = Vector3::new(d[0][0], d[1][0], d[2][0]);
        let v = Vector3::new(d[0][1], d[1][1], d[2][1]);
        let acc = Vector3::new(d[0][2], d[1][2], d[2][2]);
        let mut worst = -1.0f64;
        if let Some(b) = l.v_axis {
            worst = (0..3).map(|a| v[a].abs() / b[a] - 1.0).fold(worst, f64::max);
        }
        if let Some(b) = l.a_axis {
            worst = (0..3).map(|a| acc[a].abs() / b[a] - 1.0).fold(worst, f64::max);
        }
        if let Some((lo, hi)) = l.a_box {
            for a in 0..3 {
                let w = |b: f64| {
                    if (hi[a] - lo[a]).is_finite() { 0.5 * (hi[a] - lo[a]) } else { b.abs().max(1e-9) }
                };
                if hi[a].is_finite() {
                    worst = worst.max((acc[a] - hi[a]) / w(hi[a]));
                }
                if lo[a].is_finite() {
                    worst = worst.max((lo[a] - acc[a]) / w(lo[a]));
                }
            }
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
        worst
    }

    /// Largest relative violation of any bound at `k` evenly spaced samples per segment.
    pub fn max_violation(&self, tr: &PiecewisePolynomial, k: usize) -> f64 {
        let k = k.max(2);
        (0..self.base.durations.len())
            .flat_map(|i| (0..k).map(move |j| (i, j as f64 / (k - 1) as f64)))
            .map(|(i, s)| self.violation_at(tr, i, s))
            .fold(-1.0, f64::max)
    }

    /// After an infeasibility certificate: find a constraint group whose removal restores
    /// feasibility — first the family, then the segment.
    fn diagnose(&self, grids: &[Vec<f64>]) -> ConstrainedError {
        let feasible = |dropped: &Dropped| {
            matches!(
                self.solve_once(grids, dropped).map(|r| r.2),
                Ok(SolverStatus::Solved | SolverStatus::AlmostSolved)
            )
        };
        let families = [
            Family::VelocityAxis,
            Family::VelocityNorm,
            Family::AccelerationAxis,
            Family::AccelerationNorm,
            Family::AccelerationBox,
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
mod tests;
