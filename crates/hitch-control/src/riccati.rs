//! Algebraic Riccati equations and LQR gains, from dense solves with faer (feature `lqr`).
//!
//! - [`care`]: the continuous-time equation `AᵀP + PA − PBR⁻¹BᵀP + Q = 0`, by the matrix sign
//!   function of the Hamiltonian `H = [[A, −BR⁻¹Bᵀ], [−Q, −Aᵀ]]` (Newton iteration
//!   `Z ← (Z/c + cZ⁻¹)/2` with determinant scaling `c = |det Z|^{1/2n}`; Roberts 1980, Byers 1987),
//!   `P` from the stable invariant subspace `[[W₁₂], [W₂₂ + I]] P = −[[W₁₁ + I], [W₂₁]]` of
//!   `W = sign(H)` by least squares, then Newton–Kleinman steps (Kleinman 1968) — each a Lyapunov
//!   equation `A_cᵀX + XA_c = −(Q + KᵀRK)`, `A_c = A − BK`, solved in Kronecker form — until the
//!   residual stops falling.
//! - [`dare`]: the discrete-time equation `P = AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q`, by the
//!   structure-preserving doubling algorithm (Chu, Fan & Lin 2005: `A ← A(I + GH)⁻¹A`,
//!   `G ← G + A(I + GH)⁻¹GAᵀ`, `H ← H + Aᵀ H (I + GH)⁻¹ A`, `H → P` quadratically), then Newton
//!   (Hewer 1971) steps on the Stein equation `X = A_cᵀXA_c + Q + KᵀRK`.
//! - [`lqr`] / [`dlqr`]: the gains `K = R⁻¹BᵀP` and `K = (R + BᵀPB)⁻¹BᵀPA` with the closed-loop
//!   eigenvalues of `A − BK`.
//!
//! Every solution reports its relative residual (‖residual‖_F / (‖Q‖_F + ‖AᵀP + PA‖_F … ) as
//! defined at [`RiccatiSolution::residual`]). Pairs with no stabilising solution — `(A, B)` not
//! stabilisable or `(A, Q)` with an unobservable mode on the imaginary axis (or unit circle) — are
//! rejected with [`RiccatiError::NoStabilizingSolution`]; bad shapes, asymmetric or indefinite
//! weights with errors that name the matrix. Sizes are those of a controller's model (up to a few
//! dozen states): the Kronecker Lyapunov solve costs O(n⁶).
//!
//! ```
//! use hitch_control::riccati::lqr;
//! use nalgebra::{DMatrix, dmatrix};
//! // Double integrator, Q = I, R = 1: P = [[√3, 1], [1, √3]], K = [1, √3].
//! let a = dmatrix![0.0, 1.0; 0.0, 0.0];
//! let b = dmatrix![0.0; 1.0];
//! let g = lqr(&a, &b, &DMatrix::identity(2, 2), &dmatrix![1.0]).unwrap();
//! assert!((g.k[(0, 0)] - 1.0).abs() < 1e-12 && (g.k[(0, 1)] - 3f64.sqrt()).abs() < 1e-12);
//! assert!(g.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
//! ```

use faer::linalg::solvers::{DenseSolveCore, Solve, SolveLstsq};
use faer::{Mat, MatRef};
use nalgebra::DMatrix;

/// A complex number (closed-loop eigenvalues): `num_complex::Complex<f64>`, as faer returns it.
pub use faer::c64;

/// Why a Riccati equation could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// A matrix of the wrong shape.
    #[error("`{name}` is {rows}x{cols}: expected {expected}")]
    Shape {
        /// Which matrix.
        name: &'static str,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// The expected shape.
        expected: String,
    },
    /// A weight that is not symmetric, not finite, or not (semi)definite as required.
    #[error("`{name}` {why}")]
    Weight {
        /// Which matrix.
        name: &'static str,
        /// What is wrong.
        why: String,
    },
    /// No stabilising solution exists.
    #[error(
        "no stabilising solution: {why} ((A, B) must be stabilisable and (A, Q) must have no unobservable mode on the stability boundary)"
    )]
    NoStabilizingSolution {
        /// What showed it.
        why: String,
    },
}

/// A solution of a Riccati equation.
#[derive(Debug, Clone, PartialEq)]
pub struct RiccatiSolution {
    /// The stabilising solution `P` (symmetric, positive semidefinite).
    pub p: DMatrix<f64>,
    /// Relative residual: `‖R(P)‖_F / max(‖Q‖_F, ‖AᵀP + PA‖_F, 1e-300)` for the continuous
    /// equation, `‖R(P)‖_F / max(‖Q‖_F, ‖P‖_F, 1e-300)` for the discrete one.
    pub residual: f64,
    /// Iterations of the sign function or doubling, and refinement steps taken.
    pub iterations: (usize, usize),
}

/// An LQR design: gain, Riccati solution and closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrGain {
    /// The state-feedback gain (`u = −K x`).
    pub k: DMatrix<f64>,
    /// The Riccati solution it comes from.
    pub riccati: RiccatiSolution,
    /// Eigenvalues of `A − BK`.
    pub closed_loop_eigenvalues: Vec<c64>,
}

fn to_faer(m: &DMatrix<f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

fn to_na(m: MatRef<'_, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

fn frob(m: &Mat<f64>) -> f64 {
    m.norm_l2()
}

fn sym(m: &Mat<f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]))
}

fn check(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<(), RiccatiError> {
    let (n, m) = (a.nrows(), b.ncols());
    let shape = |name, mat: &DMatrix<f64>, rows, cols| {
        if mat.nrows() == rows && mat.ncols() == cols {
            Ok(())
        } else {
            Err(RiccatiError::Shape {
                name,
                rows: mat.nrows(),
                cols: mat.ncols(),
                expected: format!("{rows}x{cols}"),
            })
        }
    };
    if n == 0 || m == 0 {
        return Err(RiccatiError::Shape {
            name: if n == 0 { "A" } else { "B" },
            rows: if n == 0 { a.nrows() } else { b.nrows() },
            cols: if n == 0 { a.ncols() } else { b.ncols() },
            expected: "at least one state and one input".into(),
        });
    }
    shape("A", a, n, n)?;
    shape("B", b, n, m)?;
    shape("Q", q, n, n)?;
    shape("R", r, m, m)?;
    for (name, mat) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        if mat.iter().any(|v| !v.is_finite()) {
            return Err(RiccatiError::Weight { name, why: "has a non-finite entry".into() });
        }
    }
    for (name, mat) in [("Q", q), ("R", r)] {
        let asym = (mat - mat.transpose()).abs().max();
        if asym > 1e-12 * mat.abs().max().max(1.0) {
            return Err(RiccatiError::Weight {
                name,
                why: format!("is not symmetric (largest |M - Mᵀ| entry {asym:e})"),
            });
        }
    }
    let eq = nalgebra::SymmetricEigen::new(q.clone()).eigenvalues;
    let qmin = eq.min();
    if qmin < -1e-12 * eq.abs().max().max(1.0) {
        return Err(RiccatiError::Weight {
            name: "Q",
            why: format!("is not positive semidefinite (eigenvalue {qmin:e})"),
        });
    }
    if r.clone().cholesky().is_none() {
        let rmin = nalgebra::SymmetricEigen::new(r.clone()).eigenvalues.min();
        return Err(RiccatiError::Weight {
            name: "R",
            why: format!("is not positive definite (eigenvalue {rmin:e})"),
        });
    }
    Ok(())
}

/// Solve the linear matrix equation whose Kronecker form has the entry `op(i, j, k, l)` at
/// row `(i, j)` and column `(k, l)` (column-major vec), with right-hand side `m`: `n²`
/// unknowns, symmetrised result, `None` if not finite.
fn kronecker_solve(
    n: usize,
    op: impl Fn(usize, usize, usize, usize) -> f64,
    m: &Mat<f64>,
) -> Option<Mat<f64>> {
    let big = Mat::from_fn(n * n, n * n, |row, col| op(row % n, row / n, col % n, col / n));
    let rhs = Mat::from_fn(n * n, 1, |row, _| m[(row % n, row / n)]);
    let x = big.full_piv_lu().solve(&rhs);
    let x = Mat::from_fn(n, n, |i, j| x[(i + j * n, 0)]);
    x.norm_l2().is_finite().then(|| sym(&x))
}

/// Solve the Lyapunov equation `Acᵀ X + X Ac = −M`: `vec(AᵀX + XA) = (I ⊗ Aᵀ + Aᵀ ⊗ I) vec X`.
fn lyapunov(ac: &Mat<f64>, m: &Mat<f64>) -> Option<Mat<f64>> {
    let op = |i, j, k, l| {
        let a = if j == l { ac[(k, i)] } else { 0.0 };
        let b = if i == k { ac[(l, j)] } else { 0.0 };
        -(a + b)
    };
    kronecker_solve(ac.nrows(), op, m)
}

/// Solve the Stein equation `X = Acᵀ X Ac + M`: `(I − Aᵀ ⊗ Aᵀ) vec X = vec M`.
fn stein(ac: &Mat<f64>, m: &Mat<f64>) -> Option<Mat<f64>> {
    let op = |i, j, k, l| if (i, j) == (k, l) { 1.0 } else { 0.0 } - ac[(k, i)] * ac[(l, j)];
    kronecker_solve(ac.nrows(), op, m)
}

/// Newton refinement shared by both equations: from `p`, each step takes the gain `gain(P)`,
/// solves the closed-loop Lyapunov/Stein equation `step(A − BK, Q + KᵀRK)` and keeps the result
/// while the residual falls (at most 10 steps). Returns `P`, its residual and the steps taken.
#[allow(clippy::too_many_arguments)]
fn refine(
    mut p: Mat<f64>,
    af: &Mat<f64>,
    bf: &Mat<f64>,
    qf: &Mat<f64>,
    rf: &Mat<f64>,
    gain: impl Fn(&Mat<f64>) -> Mat<f64>,
    residual: impl Fn(&Mat<f64>) -> f64,
    step: fn(&Mat<f64>, &Mat<f64>) -> Option<Mat<f64>>,
) -> (Mat<f64>, f64, usize) {
    let mut res = residual(&p);
    let mut steps = 0;
    while steps < 10 && res > 1e-15 {
        let k = gain(&p);
        let ac = af - bf * &k;
        let m = qf + k.transpose() * rf * &k;
        let Some(x) = step(&ac, &m) else { break };
        let rx = residual(&x);
        // Stop when a step no longer improves (NaN included).
        if rx.is_nan() || rx >= res {
            break;
        }
        p = x;
        res = rx;
        steps += 1;
    }
    (p, res, steps)
}

/// The solution with its gain and closed loop, or the reason it is not stabilising:
/// `measure` is the largest real part (continuous) or modulus (discrete) of the eigenvalues,
/// which must be below `bound`.
#[allow(clippy::too_many_arguments)]
fn finish(
    p: Mat<f64>,
    res: f64,
    iterations: (usize, usize),
    k: Mat<f64>,
    af: &Mat<f64>,
    bf: &Mat<f64>,
    measure: (&str, fn(&c64) -> f64, f64),
) -> Result<LqrGain, RiccatiError> {
    let (what, of, bound) = measure;
    let eig = eigenvalues(&(af - bf * &k))?;
    let worst = eig.iter().map(of).fold(f64::NEG_INFINITY, f64::max);
    if !(worst < bound && res.is_finite() && res <= 1e-6) {
        return Err(RiccatiError::NoStabilizingSolution {
            why: format!("the solution found does not stabilise A - BK ({what} {worst:e}, residual {res:e})"),
        });
    }
    Ok(LqrGain {
        k: to_na(k.as_ref()),
        riccati: RiccatiSolution { p: to_na(p.as_ref()), residual: res, iterations },
        closed_loop_eigenvalues: eig,
    })
}

fn eigenvalues(m: &Mat<f64>) -> Result<Vec<c64>, RiccatiError> {
    m.eigenvalues().map_err(|e| RiccatiError::NoStabilizingSolution {
        why: format!("eigenvalues of A - BK failed: {e:?}"),
    })
}

/// The continuous-time algebraic Riccati equation; see the module docs.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    care_lqr(a, b, q, r).map(|g| g.riccati)
}

/// [`care`] with the gain `K = R⁻¹BᵀP` and the closed loop it checks.
fn care_lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<LqrGain, RiccatiError> {
    check(a, b, q, r)?;
    let n = a.nrows();
    let (af, bf, qf, rf) = (to_faer(a), to_faer(b), to_faer(q), to_faer(r));
    let r_inv = rf.full_piv_lu().inverse();
    let g = &bf * &r_inv * bf.transpose();
    let mut z = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => af[(i, j)],
        (true, false) => -g[(i, j - n)],
        (false, true) => -qf[(i - n, j)],
        (false, false) => -af[(j - n, i - n)],
    });
    let scale = frob(&z).max(1.0);
    let mut sign_iters = 0;
    loop {
        sign_iters += 1;
        let lu = z.full_piv_lu();
        let det = z.determinant();
        if !(det.is_finite() && det != 0.0) {
            return Err(RiccatiError::NoStabilizingSolution {
                why: "the Hamiltonian has eigenvalues on the imaginary axis (the sign iteration became singular)".into(),
            });
        }
        let c = det.abs().powf(1.0 / (2 * n) as f64);
        let zi = lu.inverse();
        let next = Mat::from_fn(2 * n, 2 * n, |i, j| 0.5 * (z[(i, j)] / c + c * zi[(i, j)]));
        let change = frob(&(&next - &z)) / frob(&next).max(1e-300);
        z = next;
        if change < 1e-13 {
            break;
        }
        if sign_iters >= 100 || !frob(&z).is_finite() || frob(&z) > 1e12 * scale {
            return Err(RiccatiError::NoStabilizingSolution {
                why: format!(
                    "the sign iteration of the Hamiltonian did not converge in {sign_iters} steps (eigenvalues on or near the imaginary axis)"
                ),
            });
        }
    }
    // [[W12], [W22 + I]] P = -[[W11 + I], [W21]]
    let lhs = Mat::from_fn(2 * n, n, |i, j| {
        if i < n { z[(i, j + n)] } else { z[(i, j + n)] + if i - n == j { 1.0 } else { 0.0 } }
    });
    let rhs = Mat::from_fn(2 * n, n, |i, j| {
        if i < n { -(z[(i, j)] + if i == j { 1.0 } else { 0.0 }) } else { -z[(i, j)] }
    });
    let p = sym(&lhs.qr().solve_lstsq(&rhs));
    let residual = |p: &Mat<f64>| {
        let atp = af.transpose() * p;
        let lin = &atp + atp.transpose();
        let res = &lin - p * &g * p + &qf;
        frob(&res) / frob(&qf).max(frob(&lin)).max(1e-300)
    };
    // Newton–Kleinman: K = R⁻¹BᵀP, (A − BK)ᵀX + X(A − BK) = −(Q + KᵀRK).
    let gain = |p: &Mat<f64>| &r_inv * bf.transpose() * p;
    let (p, res, steps) = refine(p, &af, &bf, &qf, &rf, gain, residual, lyapunov);
    let k = gain(&p);
    finish(p, res, (sign_iters, steps), k, &af, &bf, ("largest real part", |l| l.re, 0.0))
}

/// The discrete-time algebraic Riccati equation; see the module docs.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    dare_lqr(a, b, q, r).map(|g| g.riccati)
}

/// [`dare`] with the gain `K = (R + BᵀPB)⁻¹BᵀPA` and the closed loop it checks.
fn dare_lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<LqrGain, RiccatiError> {
    check(a, b, q, r)?;
    let n = a.nrows();
    let (af, bf, qf, rf) = (to_faer(a), to_faer(b), to_faer(q), to_faer(r));
    let id = Mat::<f64>::identity(n, n);
    let mut ak = af.clone();
    let mut gk = &bf * rf.full_piv_lu().inverse() * bf.transpose();
    let mut hk = qf.clone();
    let mut iters = 0;
    loop {
        iters += 1;
        let ighk = &id + &gk * &hk;
        let det = ighk.determinant();
        let w = ighk.full_piv_lu();
        if !(det.is_finite() && det != 0.0) {
            return Err(RiccatiError::NoStabilizingSolution {
                why: "I + GH became singular in the doubling".into(),
            });
        }
        let wa = w.solve(&ak); // (I + GH)⁻¹ A
        let wg = w.solve(&gk); // (I + GH)⁻¹ G
        let a_next = &ak * &wa;
        let g_next = sym(&(&gk + &ak * &wg * ak.transpose()));
        let h_next = sym(&(&hk + ak.transpose() * &hk * &wa));
        let change = frob(&(&h_next - &hk)) / frob(&h_next).max(1e-300);
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if change < 1e-14 {
            break;
        }
        if iters >= 100 || !frob(&hk).is_finite() {
            return Err(RiccatiError::NoStabilizingSolution {
                why: format!(
                    "the doubling did not converge in {iters} steps (eigenvalues on or near the unit circle)"
                ),
            });
        }
    }
    let gain = |p: &Mat<f64>| {
        let s = &rf + bf.transpose() * p * &bf;
        s.full_piv_lu().solve(bf.transpose() * p * &af)
    };
    let residual = |p: &Mat<f64>| {
        let k = gain(p);
        let res = af.transpose() * p * &af - af.transpose() * p * &bf * &k + &qf - p;
        frob(&res) / frob(&qf).max(frob(p)).max(1e-300)
    };
    let (p, res, steps) = refine(hk, &af, &bf, &qf, &rf, gain, residual, stein);
    let k = gain(&p);
    finish(p, res, (iters, steps), k, &af, &bf, ("spectral radius", |l| l.norm(), 1.0))
}

/// Continuous-time LQR: `K = R⁻¹BᵀP` with `P` from [`care`], and the eigenvalues of `A − BK`.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<LqrGain, RiccatiError> {
    care_lqr(a, b, q, r)
}

/// Discrete-time LQR for a controller at a fixed period: `K = (R + BᵀPB)⁻¹BᵀPA` with `P` from
/// [`dare`], and the eigenvalues of `A − BK` (inside the unit circle).
pub fn dlqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<LqrGain, RiccatiError> {
    dare_lqr(a, b, q, r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    /// A deterministic pseudo-random matrix (entries in [−1, 1]).
    fn pseudo(rows: usize, cols: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        DMatrix::from_fn(rows, cols, |_, _| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
    }

    #[test]
    fn double_integrator_matches_the_closed_form() {
        // Q = I, R = 1: P = [[√3, 1], [1, √3]], K = [1, √3], poles (−√3 ± i)/2.
        let a = dmatrix![0.0, 1.0; 0.0, 0.0];
        let b = dmatrix![0.0; 1.0];
        let g = lqr(&a, &b, &DMatrix::identity(2, 2), &dmatrix![1.0]).unwrap();
        let s3 = 3f64.sqrt();
        assert!((&g.riccati.p - dmatrix![s3, 1.0; 1.0, s3]).abs().max() < 1e-12, "{}", g.riccati.p);
        assert!((g.k[(0, 0)] - 1.0).abs() < 1e-12 && (g.k[(0, 1)] - s3).abs() < 1e-12);
        for l in &g.closed_loop_eigenvalues {
            assert!((l.re + s3 / 2.0).abs() < 1e-10 && (l.im.abs() - 0.5).abs() < 1e-10, "{l}");
        }
        assert!(g.riccati.residual < 1e-14, "{}", g.riccati.residual);
    }

    #[test]
    fn scalar_equations_match_their_roots() {
        let (a, b, q, r): (f64, f64, f64, f64) = (0.7, 2.0, 3.0, 0.5);
        // Continuous: 2ap − b²p²/r + q = 0, the positive root.
        let p = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        let s = care(&dmatrix![a], &dmatrix![b], &dmatrix![q], &dmatrix![r]).unwrap();
        assert!((s.p[(0, 0)] - p).abs() < 1e-12 * p);
        // Discrete: b²p² + (r − a²r − qb²)p − qr = 0, the positive root.
        let (a, b): (f64, f64) = (1.2, 0.4);
        let c = r - a * a * r - q * b * b;
        let p = (-c + (c * c + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b);
        let s = dare(&dmatrix![a], &dmatrix![b], &dmatrix![q], &dmatrix![r]).unwrap();
        assert!((s.p[(0, 0)] - p).abs() < 1e-12 * p, "{} vs {p}", s.p[(0, 0)]);
    }

    #[test]
    fn random_seven_state_systems_solve_to_round_off() {
        for seed in 0..5 {
            let a = pseudo(7, 7, seed) * 2.0;
            let b = pseudo(7, 4, seed + 100);
            let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
                1.0, 1.0, 8.0, 0.01, 0.01, 0.1, 1.0,
            ]));
            let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.8, 0.8, 0.8, 1.0]));
            let g = lqr(&a, &b, &q, &r).unwrap();
            assert!(g.riccati.residual < 1e-12, "seed {seed}: CARE residual {}", g.riccati.residual);
            assert!(g.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
            // P is symmetric positive definite here (Q > 0).
            assert!(g.riccati.p.clone().cholesky().is_some());
            // The discrete design on the same matrices as a discrete system.
            let ad = pseudo(7, 7, seed + 200) * 0.9;
            let d = dlqr(&ad, &b, &q, &r).unwrap();
            assert!(d.riccati.residual < 1e-12, "seed {seed}: DARE residual {}", d.riccati.residual);
            assert!(d.closed_loop_eigenvalues.iter().all(|l| l.norm() < 1.0));
        }
    }

    #[test]
    fn the_discrete_gain_approaches_the_continuous_one_as_the_period_shrinks() {
        // Double integrator sampled at h (exact ZOH): A = [[1, h], [0, 1]], B = [h²/2, h];
        // weights scaled by h (Q h, R h) the DARE gain tends to the CARE gain, error O(h).
        let kc =
            lqr(&dmatrix![0.0, 1.0; 0.0, 0.0], &dmatrix![0.0; 1.0], &DMatrix::identity(2, 2), &dmatrix![1.0])
                .unwrap()
                .k;
        let mut errs = vec![];
        for h in [0.01, 0.005] {
            let a = dmatrix![1.0, h; 0.0, 1.0];
            let b = dmatrix![h * h / 2.0; h];
            let kd = dlqr(&a, &b, &(DMatrix::identity(2, 2) * h), &dmatrix![h]).unwrap().k;
            errs.push((&kd - &kc).abs().max());
        }
        assert!(errs[0] < 0.02, "{errs:?}");
        assert!((errs[0] / errs[1] - 2.0).abs() < 0.2, "first order in h: {errs:?}");
    }

    #[test]
    fn bad_pairs_and_weights_are_rejected_with_the_reason() {
        // The unstable mode (+1) has no input: not stabilisable.
        let a = dmatrix![1.0, 0.0; 0.0, -1.0];
        let b = dmatrix![0.0; 1.0];
        let e = care(&a, &b, &DMatrix::identity(2, 2), &dmatrix![1.0]).unwrap_err();
        assert!(matches!(e, RiccatiError::NoStabilizingSolution { .. }), "{e}");
        assert!(e.to_string().contains("stabilisable"), "{e}");
        let e =
            dare(&dmatrix![2.0, 0.0; 0.0, 0.5], &b, &DMatrix::identity(2, 2), &dmatrix![1.0]).unwrap_err();
        assert!(matches!(e, RiccatiError::NoStabilizingSolution { .. }), "{e}");
        // Undetectable: an undamped oscillator whose motion Q does not see, with no input.
        let osc = dmatrix![0.0, 1.0; -1.0, 0.0];
        let e = care(&osc, &dmatrix![0.0; 0.0], &DMatrix::zeros(2, 2), &dmatrix![1.0]).unwrap_err();
        assert!(matches!(e, RiccatiError::NoStabilizingSolution { .. }), "{e}");
        let e = care(&a, &b, &DMatrix::identity(2, 2), &dmatrix![-1.0]).unwrap_err();
        assert!(e.to_string().contains("`R` is not positive definite"), "{e}");
        let e = care(&a, &b, &dmatrix![1.0, 2.0; 0.0, 1.0], &dmatrix![1.0]).unwrap_err();
        assert!(e.to_string().contains("`Q` is not symmetric"), "{e}");
        let e = care(&a, &dmatrix![0.0; 1.0; 2.0], &DMatrix::identity(2, 2), &dmatrix![1.0]).unwrap_err();
        assert!(e.to_string().contains("`B` is 3x1: expected 2x1"), "{e}");
    }
}
