//! Minimum-derivative trajectories through waypoints in linear time: minimum acceleration
//! (`r = 2`), jerk (`r = 3`), snap (`r = 4`) or crackle (`r = 5`).
//!
//! Problem (per axis, axes independent): given waypoints `q₀ … qₙ` and segment durations
//! `T₁ … Tₙ`, find the piecewise polynomial minimising `J = Σᵢ ∫ (p⁽ʳ⁾)² dt` that passes every
//! waypoint, with the derivatives `1 … r−1` at each end fixed (e.g. at rest) or free.
//!
//! Method. The optimum is a polynomial of degree `2r − 1` on each segment (Euler–Lagrange:
//! `p⁽²ʳ⁾ = 0`), fully determined by its Hermite data — value and derivatives `1 … r−1` — at its
//! two ends. Writing segment `i` on the unit interval, `J_i = T_i^{1−2r} x̂ᵢᵀ H x̂ᵢ` with the
//! Hermite data scaled by `T_i^k` and one constant matrix `H = M⁻ᵀ Q M⁻¹` (`M` maps unit-interval
//! coefficients to Hermite data, `Q` is the Gram matrix of `p⁽ʳ⁾`). The unknowns are the
//! interior waypoints' derivatives `zₖ ∈ ℝ^{r−1}` (plus the free end derivatives); `∂J/∂zₖ`
//! involves only the two segments meeting at `k`, so the optimality conditions form a
//! symmetric positive-definite **block-tridiagonal** system, solved by block elimination in
//! `O(n r³)` — linear in the number of segments, the same structure MINCO (Wang et al., IEEE
//! T-RO 2022) exploits. The three axes share the matrix and are solved together. The solution is
//! `C^{2r−2}` at interior waypoints, as the optimality conditions require.
//!
//! The blocks are at most 4 × 4, where `nalgebra` is the right tool; faer's strength (large
//! dense factorisations) has nothing to do here.

use crate::polynomial::{PiecewisePolynomial, PiecewisePolynomial1};
use hitch_core::ParamError;
use nalgebra::{DMatrix, SMatrix, SVector, Vector3};

/// Derivative values at an end of the trajectory.
#[derive(Debug, Clone, PartialEq)]
pub enum EndCondition {
    /// Derivatives `1 … r−1` all zero.
    Rest,
    /// Derivatives `1 … r−1` given (velocity first); missing higher ones are zero.
    Fixed(Vec<Vector3<f64>>),
    /// Left to the optimiser (natural boundary conditions).
    Free,
}

/// A minimum-derivative problem through waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct WaypointProblem {
    /// Waypoints (m), at least two.
    pub waypoints: Vec<Vector3<f64>>,
    /// Segment durations (s), one fewer than the waypoints, each > 0.
    pub durations: Vec<f64>,
    /// The derivative whose square is integrated: 2 acceleration, 3 jerk, 4 snap, 5 crackle.
    pub order: usize,
    /// Start condition.
    pub start: EndCondition,
    /// End condition.
    pub end: EndCondition,
    /// Start time (s).
    pub t0: f64,
}

/// The optimum: the trajectory, its cost, and the cost's sensitivity to the durations.
#[derive(Debug, Clone)]
pub struct MinDerivSolution {
    /// The trajectory.
    pub trajectory: PiecewisePolynomial,
    /// `Σ_axes Σᵢ ∫ (p⁽ʳ⁾)² dt`.
    pub cost: f64,
    /// `∂J*/∂Tᵢ` for every segment. By the envelope theorem (the interior derivatives are
    /// optimal) it is the partial derivative of `J_i = Σ_ab H_ab x_a x_b T^{1−2r+k_a+k_b}` at the
    /// optimal Hermite data `x`, in closed form.
    pub cost_gradient: Vec<f64>,
}

/// Falling factorial `k (k−1) … (k−d+1)`: the factor of `τ^{k−d}` in the `d`-th derivative of
/// `τ^k`.
pub(crate) fn fall(k: usize, d: usize) -> f64 {
    (0..d).map(|m| (k - m) as f64).product()
}

/// Unit-interval matrices of order `r`: `M` (Hermite data from coefficients), its inverse, and
/// `H = M⁻ᵀ Q M⁻¹`.
pub(crate) fn unit_matrices(r: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let m = 2 * r;
    let mut mm = DMatrix::zeros(m, m);
    for k in 0..r {
        mm[(k, k)] = fall(k, k);
        for j in k..m {
            mm[(r + k, j)] = fall(j, k);
        }
    }
    let mut q = DMatrix::zeros(m, m);
    for j in r..m {
        for l in r..m {
            q[(j, l)] = fall(j, r) * fall(l, r) / (j + l + 1 - 2 * r) as f64;
        }
    }
    let minv = mm.clone().try_inverse().expect("the Hermite matrix is invertible for every order");
    let h = minv.transpose() * q * &minv;
    (minv, h)
}

impl WaypointProblem {
    fn validate(&self) -> Result<(), ParamError> {
        let n = self.waypoints.len();
        if n < 2 {
            return Err(ParamError::new("waypoints", n, "at least 2 waypoints"));
        }
        if self.durations.len() != n - 1 {
            return Err(ParamError::new(
                "durations",
                self.durations.len(),
                format!("one per segment ({})", n - 1),
            ));
        }
        if !(2..=5).contains(&self.order) {
            return Err(ParamError::new("order", self.order, "2 (acceleration) to 5 (crackle)"));
        }
        for (i, w) in self.waypoints.iter().enumerate() {
            hitch_core::error::check_vec3(&format!("waypoints[{i}]"), w, false)?;
        }
        for (i, t) in self.durations.iter().enumerate() {
            hitch_core::error::check_positive(&format!("durations[{i}]"), *t)?;
        }
        hitch_core::error::check_finite("t0", self.t0)?;
        for (name, c) in [("start", &self.start), ("end", &self.end)] {
            if let EndCondition::Fixed(d) = c {
                if d.len() > self.order - 1 {
                    return Err(ParamError::new(
                        name,
                        d.len(),
                        format!("at most {} derivatives", self.order - 1),
                    ));
                }
                for (k, v) in d.iter().enumerate() {
                    hitch_core::error::check_vec3(&format!("{name}[{k}]"), v, false)?;
                }
            }
        }
        Ok(())
    }

    /// Segment start times and the end time: `t0`, `t0 + T₁`, ….
    pub fn knots(&self) -> Vec<f64> {
        std::iter::once(self.t0)
            .chain(self.durations.iter().scan(self.t0, |acc, t| {
                *acc += t;
                Some(*acc)
            }))
            .collect()
    }

    /// Solve in linear time (see the module docs).
    pub fn solve(&self) -> Result<MinDerivSolution, ParamError> {
        self.validate()?;
        // Fixed-size blocks per order: no allocation in the per-waypoint work.
        match self.order {
            2 => self.solve_fixed::<2, 1, 4>(),
            3 => self.solve_fixed::<3, 2, 6>(),
            4 => self.solve_fixed::<4, 3, 8>(),
            _ => self.solve_fixed::<5, 4, 10>(),
        }
    }

    /// The solver for order `R` with `RM = R − 1` unknown derivatives per waypoint and `M = 2R`
    /// Hermite data per segment.
    fn solve_fixed<const R: usize, const RM: usize, const M: usize>(
        &self,
    ) -> Result<MinDerivSolution, ParamError> {
        debug_assert!(RM + 1 == R && M == 2 * R && self.order == R);
        let n = self.durations.len();
        let (minv_d, h1_d) = unit_matrices(R);
        let minv = SMatrix::<f64, M, M>::from_fn(|i, j| minv_d[(i, j)]);
        let h1 = SMatrix::<f64, M, M>::from_fn(|i, j| h1_d[(i, j)]);
        // (H_i)_ab = H_ab T^{e_ab}, e_ab = 1 + (a mod r) + (b mod r) − 2r: the per-segment
        // Hessian in physical units (H_i = T^{1−2r} D H D with D = diag(T^k, T^k)).
        let lo = 1 - 2 * R as i32;
        let expo = SMatrix::<i32, M, M>::from_fn(|a, b| (1 + a % R + b % R) as i32 - 2 * R as i32);
        let seg_h: Vec<SMatrix<f64, M, M>> = self
            .durations
            .iter()
            .map(|&t| {
                let mut pw = [0.0; 24];
                pw[0] = t.powi(lo);
                for k in 1..(4 * R - 1) {
                    pw[k] = pw[k - 1] * t;
                }
                SMatrix::<f64, M, M>::from_fn(|a, b| h1[(a, b)] * pw[(expo[(a, b)] - lo) as usize])
            })
            .collect();
        // Index sets: Z_a = 1..R (derivatives at the start), Z_b = R+1..2R (at the end).
        let blk = |h: &SMatrix<f64, M, M>, ro: usize, co: usize| {
            SMatrix::<f64, RM, RM>::from_fn(|i, j| h[(ro + i, co + j)])
        };
        let col =
            |h: &SMatrix<f64, M, M>, ro: usize, c: usize| SVector::<f64, RM>::from_fn(|i, _| h[(ro + i, c)]);
        let fixed = |c: &EndCondition| -> Option<SMatrix<f64, RM, 3>> {
            match c {
                EndCondition::Rest => Some(SMatrix::zeros()),
                EndCondition::Fixed(d) => {
                    Some(SMatrix::from_fn(|k, a| d.get(k).map(|v| v[a]).unwrap_or(0.0)))
                }
                EndCondition::Free => None,
            }
        };
        let z0 = fixed(&self.start);
        let zn = fixed(&self.end);
        let first = usize::from(z0.is_some());
        let last = if zn.is_some() { n as isize - 1 } else { n as isize };
        let q = |k: usize| self.waypoints[k].transpose();
        let mut z: Vec<SMatrix<f64, RM, 3>> = vec![SMatrix::zeros(); n + 1];
        if let Some(v) = z0 {
            z[0] = v;
        }
        if let Some(v) = zn {
            z[n] = v;
        }
        if last >= first as isize {
            let last = last as usize;
            let m = last - first + 1;
            let mut diag: Vec<SMatrix<f64, RM, RM>> = Vec::with_capacity(m);
            let mut upper: Vec<SMatrix<f64, RM, RM>> = Vec::with_capacity(m);
            let mut lower: Vec<SMatrix<f64, RM, RM>> = Vec::with_capacity(m);
            let mut rhs: Vec<SMatrix<f64, RM, 3>> = Vec::with_capacity(m);
            for k in first..=last {
                let mut d = SMatrix::<f64, RM, RM>::zeros();
                let mut b = SMatrix::<f64, RM, 3>::zeros();
                let mut l = SMatrix::<f64, RM, RM>::zeros();
                let mut u = SMatrix::<f64, RM, RM>::zeros();
                if k >= 1 {
                    // Segment k−1 ends at waypoint k: z_k is its Z_b block.
                    let h = &seg_h[k - 1];
                    d += blk(h, R + 1, R + 1);
                    l = blk(h, R + 1, 1);
                    b -= col(h, R + 1, 0) * q(k - 1) + col(h, R + 1, R) * q(k);
                }
                if k < n {
                    // Segment k starts at waypoint k: z_k is its Z_a block.
                    let h = &seg_h[k];
                    d += blk(h, 1, 1);
                    u = blk(h, 1, R + 1);
                    b -= col(h, 1, 0) * q(k) + col(h, 1, R) * q(k + 1);
                }
                // Known neighbours move to the right-hand side.
                if k == first && k >= 1 {
                    b -= l * z[k - 1];
                }
                if k == last && k < n {
                    b -= u * z[k + 1];
                }
                diag.push(d);
                lower.push(l);
                upper.push(u);
                rhs.push(b);
            }
            // Block elimination (block Thomas); the system is SPD, so no pivoting is needed.
            let singular = || {
                ParamError::new("durations", "a degenerate set", "durations that give a well-posed problem")
            };
            let mut dinv: Vec<SMatrix<f64, RM, RM>> = Vec::with_capacity(m);
            for i in 0..m {
                if i > 0 {
                    let li_dinv = lower[i] * dinv[i - 1];
                    diag[i] -= li_dinv * upper[i - 1];
                    let prev = rhs[i - 1];
                    rhs[i] -= li_dinv * prev;
                }
                dinv.push(diag[i].cholesky().ok_or_else(singular)?.inverse());
            }
            let mut sol = vec![SMatrix::<f64, RM, 3>::zeros(); m];
            sol[m - 1] = dinv[m - 1] * rhs[m - 1];
            for i in (0..m - 1).rev() {
                sol[i] = dinv[i] * (rhs[i] - upper[i] * sol[i + 1]);
            }
            for (i, s) in sol.into_iter().enumerate() {
                z[first + i] = s;
            }
        }
        // Coefficients, cost and its gradient.
        let knots = self.knots();
        let mut coeffs: [Vec<Vec<f64>>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        let mut cost = 0.0;
        let mut cost_gradient = vec![0.0; n];
        for i in 0..n {
            let t = self.durations[i];
            let mut tk = [1.0; 12];
            for k in 1..M {
                tk[k] = tk[k - 1] * t;
            }
            for (a, c_axis) in coeffs.iter_mut().enumerate() {
                let mut x = SVector::<f64, M>::zeros();
                x[0] = self.waypoints[i][a];
                x[R] = self.waypoints[i + 1][a];
                for k in 0..RM {
                    x[1 + k] = z[i][(k, a)];
                    x[R + 1 + k] = z[i + 1][(k, a)];
                }
                let hx = seg_h[i] * x;
                cost += x.dot(&hx);
                // ∂/∂T of Σ H_ab T^{e_ab} x_a x_b = Σ (H_i)_ab e_ab x_a x_b / T.
                let mut g = 0.0;
                for ia in 0..M {
                    for ib in 0..M {
                        g += seg_h[i][(ia, ib)] * expo[(ia, ib)] as f64 * x[ia] * x[ib];
                    }
                }
                cost_gradient[i] += g / t;
                let xs = SVector::<f64, M>::from_fn(|j, _| x[j] * tk[j % R]);
                let c_unit = minv * xs;
                c_axis.push((0..M).map(|j| c_unit[j] / tk[j]).collect());
            }
        }
        let [cx, cy, cz] = coeffs;
        let axes = [
            PiecewisePolynomial1::new(knots.clone(), cx)?,
            PiecewisePolynomial1::new(knots.clone(), cy)?,
            PiecewisePolynomial1::new(knots, cz)?,
        ];
        Ok(MinDerivSolution { trajectory: PiecewisePolynomial { axes, yaw: None }, cost, cost_gradient })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use hitch_core::Trajectory;
    use nalgebra::DVector;

    fn course() -> WaypointProblem {
        WaypointProblem {
            waypoints: vec![
                Vector3::new(0.0, 0.0, 1.0),
                Vector3::new(1.0, 2.0, 1.5),
                Vector3::new(3.0, 1.0, 2.0),
                Vector3::new(4.0, -1.0, 1.0),
                Vector3::new(2.0, -2.0, 1.2),
                Vector3::new(0.0, 0.0, 1.0),
            ],
            durations: vec![1.5, 2.0, 1.0, 2.5, 1.8],
            order: 4,
            start: EndCondition::Rest,
            end: EndCondition::Rest,
            t0: 0.5,
        }
    }

    #[test]
    fn min_jerk_between_two_points_is_the_known_quintic() {
        let pb = WaypointProblem {
            waypoints: vec![Vector3::new(1.0, 0.0, 0.0), Vector3::new(3.0, -1.0, 2.0)],
            durations: vec![2.0],
            order: 3,
            start: EndCondition::Rest,
            end: EndCondition::Rest,
            t0: 0.0,
        };
        let sol = pb.solve().unwrap();
        let d = Vector3::new(2.0, -1.0, 2.0);
        for &t in &[0.0, 0.3, 1.0, 1.7, 2.0] {
            let s: f64 = t / 2.0;
            let want =
                Vector3::new(1.0, 0.0, 0.0) + d * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
            assert_relative_eq!(sol.trajectory.eval(t).p, want, epsilon = 1e-12);
        }
        // Its cost, ∫ jerk² = 720 |Δ|² / T⁵ (closed form of the quintic).
        assert_relative_eq!(sol.cost, 720.0 * d.norm_squared() / 32.0, max_relative = 1e-12);
    }

    #[test]
    fn interpolates_waypoints_and_is_c6_at_joints() {
        let pb = course();
        let sol = pb.solve().unwrap();
        let tr = &sol.trajectory;
        let mut t = pb.t0;
        for (i, w) in pb.waypoints.iter().enumerate() {
            assert_relative_eq!(tr.eval(t).p, *w, epsilon = 1e-10);
            if i < pb.durations.len() {
                t += pb.durations[i];
            }
        }
        // Rest at both ends.
        let r0 = tr.eval(pb.t0);
        assert!(r0.v.norm() < 1e-12 && r0.a.norm() < 1e-12 && r0.j.norm() < 1e-12);
        // Derivatives 1..6 continuous across interior joints (the optimality conditions).
        for axis in &tr.axes {
            for k in 1..pb.durations.len() {
                let left = axis.eval_segment::<7>(k - 1, pb.durations[k - 1]);
                let right = axis.eval_segment::<7>(k, 0.0);
                for d in 0..7 {
                    let scale = 1.0 + left[d].abs();
                    assert!(
                        (left[d] - right[d]).abs() < 1e-8 * scale,
                        "joint {k} derivative {d}: {} vs {}",
                        left[d],
                        right[d]
                    );
                }
            }
        }
    }

    /// The same problem as a dense equality-constrained QP over all coefficients, solved through
    /// its KKT system: an independent derivation of the optimum.
    fn dense_qp_cost(pb: &WaypointProblem) -> f64 {
        let r = pb.order;
        let m = 2 * r;
        let n = pb.durations.len();
        let mut total = 0.0;
        for a in 0..3 {
            let nv = m * n;
            let mut q = DMatrix::zeros(nv, nv);
            for (i, &t) in pb.durations.iter().enumerate() {
                for j in r..m {
                    for l in r..m {
                        let e = (j + l + 1 - 2 * r) as i32;
                        q[(i * m + j, i * m + l)] = fall(j, r) * fall(l, r) * t.powi(e) / e as f64;
                    }
                }
            }
            let mut rows: Vec<(DVector<f64>, f64)> = Vec::new();
            let deriv_row = |seg: usize, tau: f64, d: usize| {
                let mut row = DVector::zeros(nv);
                for j in d..m {
                    row[seg * m + j] = fall(j, d) * tau.powi((j - d) as i32);
                }
                row
            };
            for i in 0..n {
                rows.push((deriv_row(i, 0.0, 0), pb.waypoints[i][a]));
                rows.push((deriv_row(i, pb.durations[i], 0), pb.waypoints[i + 1][a]));
            }
            for k in 1..n {
                for d in 1..r {
                    rows.push((deriv_row(k - 1, pb.durations[k - 1], d) - deriv_row(k, 0.0, d), 0.0));
                }
            }
            for d in 1..r {
                rows.push((deriv_row(0, 0.0, d), 0.0));
                rows.push((deriv_row(n - 1, pb.durations[n - 1], d), 0.0));
            }
            let nc = rows.len();
            let mut kkt = DMatrix::zeros(nv + nc, nv + nc);
            let mut rhs = DVector::zeros(nv + nc);
            kkt.view_mut((0, 0), (nv, nv)).copy_from(&(&q * 2.0));
            for (c, (row, b)) in rows.iter().enumerate() {
                for j in 0..nv {
                    kkt[(nv + c, j)] = row[j];
                    kkt[(j, nv + c)] = row[j];
                }
                rhs[nv + c] = *b;
            }
            let x = kkt.lu().solve(&rhs).expect("KKT solvable");
            let c = x.rows(0, nv).into_owned();
            total += (c.transpose() * &q * &c)[0];
        }
        total
    }

    #[test]
    fn linear_time_solution_equals_the_dense_qp_optimum() {
        for order in [2, 3, 4] {
            let pb = WaypointProblem { order, ..course() };
            let fast = pb.solve().unwrap().cost;
            let dense = dense_qp_cost(&pb);
            assert!(((fast - dense) / dense).abs() < 1e-9, "order {order}: {fast} vs {dense}");
        }
    }

    #[test]
    fn cost_gradient_matches_finite_differences() {
        for order in [3, 4] {
            let pb = WaypointProblem { order, ..course() };
            let sol = pb.solve().unwrap();
            for i in 0..pb.durations.len() {
                let h = 1e-6 * pb.durations[i];
                let mut p = pb.clone();
                p.durations[i] += h;
                let mut m = pb.clone();
                m.durations[i] -= h;
                let fd = (p.solve().unwrap().cost - m.solve().unwrap().cost) / (2.0 * h);
                let g = sol.cost_gradient[i];
                assert!((g - fd).abs() < 1e-6 * (1.0 + g.abs()), "order {order} segment {i}: {g} vs {fd}");
            }
        }
    }

    #[test]
    fn free_ends_lower_the_cost_and_bad_input_is_rejected() {
        let fixed = course().solve().unwrap().cost;
        let free = WaypointProblem { start: EndCondition::Free, end: EndCondition::Free, ..course() }
            .solve()
            .unwrap()
            .cost;
        assert!(free < fixed);
        // Natural boundary condition at a free end: derivatives r..2r−2 vanish (here snap..).
        let pb = WaypointProblem { start: EndCondition::Free, ..course() };
        let tr = pb.solve().unwrap().trajectory;
        let d = tr.axes[0].eval_segment::<7>(0, 0.0);
        for k in 4..7 {
            assert!(d[k].abs() < 1e-7 * (1.0 + d[3].abs()), "derivative {k} = {}", d[k]);
        }
        assert_eq!(
            WaypointProblem { durations: vec![1.0], ..course() }.solve().unwrap_err().field,
            "durations"
        );
        assert_eq!(WaypointProblem { order: 7, ..course() }.solve().unwrap_err().field, "order");
        let mut bad = course();
        bad.durations[2] = -1.0;
        assert_eq!(bad.solve().unwrap_err().field, "durations[2]");
    }
}
