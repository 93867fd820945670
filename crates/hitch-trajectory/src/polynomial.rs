//! Piecewise polynomials: per-axis, any degree, any number of segments.
//!
//! Segment `i` covers `[t_i, t_{i+1})` and is stored in local time `τ = t − t_i` as coefficients
//! of `τ^k`. Evaluation finds the segment by binary search (O(log n)) and evaluates the value
//! and derivatives by Horner's rule.

use hitch_core::{FlatReference, ParamError, Trajectory};
use nalgebra::Vector3;

/// One scalar piecewise polynomial.
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewisePolynomial1 {
    /// Segment start times, plus the end time (`len = segments + 1`), strictly increasing.
    knots: Vec<f64>,
    /// Coefficients of `τ^k`, `degree + 1` per segment, segment after segment.
    coeffs: Vec<f64>,
    degree: usize,
}

impl PiecewisePolynomial1 {
    /// From knot times (`n + 1`, strictly increasing) and `n` coefficient rows of equal length.
    pub fn new(knots: Vec<f64>, coeffs: Vec<Vec<f64>>) -> Result<Self, ParamError> {
        let n = coeffs.len();
        if n == 0 || knots.len() != n + 1 {
            return Err(ParamError::new("knots", knots.len(), format!("segments + 1 = {}", n + 1)));
        }
        for (i, w) in knots.windows(2).enumerate() {
            if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
                return Err(ParamError::new(
                    format!("knots[{}]", i + 1),
                    w[1],
                    format!("finite and > knots[{i}] = {}", w[0]),
                ));
            }
        }
        let len = coeffs[0].len();
        if len == 0 {
            return Err(ParamError::new("coeffs[0]", 0, "at least one coefficient"));
        }
        let mut flat = Vec::with_capacity(n * len);
        for (i, c) in coeffs.iter().enumerate() {
            if c.len() != len {
                return Err(ParamError::new(
                    format!("coeffs[{i}]"),
                    c.len(),
                    format!("{len} coefficients like coeffs[0]"),
                ));
            }
            if let Some(v) = c.iter().find(|v| !v.is_finite()) {
                return Err(ParamError::new(format!("coeffs[{i}]"), v, "finite numbers"));
            }
            flat.extend_from_slice(c);
        }
        Ok(Self { knots, coeffs: flat, degree: len - 1 })
    }

    /// Number of segments.
    pub fn segments(&self) -> usize {
        self.knots.len() - 1
    }
    /// Polynomial degree.
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// Knot times.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Coefficients of segment `i` (of `τ^k`).
    pub fn segment_coeffs(&self, i: usize) -> &[f64] {
        let w = self.degree + 1;
        &self.coeffs[i * w..(i + 1) * w]
    }

    /// Segment index and local time for `t`, clamped to the covered interval.
    #[inline]
    pub fn locate(&self, t: f64) -> (usize, f64) {
        let n = self.segments();
        let t = t.clamp(self.knots[0], self.knots[n]);
        // Last knot <= t, at most n − 1.
        let i = self.knots.partition_point(|k| *k <= t).saturating_sub(1).min(n - 1);
        (i, t - self.knots[i])
    }

    /// Value and derivatives `0..=D` at `t` (clamped to the covered interval: the value holds
    /// outside, the derivatives are those of the end segments at their ends).
    #[inline]
    pub fn eval_derivs<const D: usize>(&self, t: f64) -> [f64; D] {
        let (i, tau) = self.locate(t);
        self.eval_segment::<D>(i, tau)
    }

    /// Value and derivatives `0..=D` of segment `i` at local time `tau` (not clamped: used to
    /// compare the two sides of a joint).
    #[inline]
    pub fn eval_segment<const D: usize>(&self, i: usize, tau: f64) -> [f64; D] {
        let c = self.segment_coeffs(i);
        // Horner's rule carried for every derivative at once (as in Numerical Recipes' `ddpoly`):
        // after the sweep, out[j] holds p⁽ʲ⁾(τ)/j!.
        let mut out = [0.0; D];
        if D == 0 {
            return out;
        }
        // Each sweep may run over all D entries: an entry above the derivatives that the
        // coefficients so far reach is 0 and stays 0 (0·τ + 0), so the fixed-length loop gives
        // the same numbers as one that stops there, and unrolls.
        out[0] = c[c.len() - 1];
        for ck in c.iter().rev().skip(1) {
            for j in (1..D).rev() {
                out[j] = out[j] * tau + out[j - 1];
            }
            out[0] = out[0] * tau + ck;
        }
        let mut fact = 1.0;
        for (j, o) in out.iter_mut().enumerate().skip(1) {
            fact *= j as f64;
            *o *= fact;
        }
        out
    }

    /// True when segment `i` of `self` and of `other` span the same interval and both have as
    /// many segments: `locate` then gives both the same segment and local time at any `t`
    /// that it gives `other` segment `i` for.
    #[inline]
    fn shares_segment(&self, other: &Self, i: usize) -> bool {
        let (a, b) = (&self.knots, &other.knots);
        a.len() == b.len() && a[i] == b[i] && a[i + 1] == b[i + 1]
    }

    /// Value at `t`.
    pub fn value(&self, t: f64) -> f64 {
        self.eval_derivs::<1>(t)[0]
    }
}

/// A 3-D piecewise polynomial position with an optional yaw polynomial on the same knots; a
/// [`Trajectory`] of flat references (position to snap, yaw to its second derivative).
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewisePolynomial {
    /// x, y, z.
    pub axes: [PiecewisePolynomial1; 3],
    /// Yaw (rad); constant 0 when `None`.
    pub yaw: Option<PiecewisePolynomial1>,
}

impl PiecewisePolynomial {
    /// Start time (s).
    pub fn start(&self) -> f64 {
        self.axes[0].knots()[0]
    }
    /// End time (s).
    pub fn end(&self) -> f64 {
        *self.axes[0].knots().last().expect("at least two knots")
    }
    /// `n` samples evenly spaced over `[start, end]` (`n ≥ 2`).
    pub fn sample(&self, n: usize) -> Vec<(f64, FlatReference)> {
        let n = n.max(2);
        let (a, b) = (self.start(), self.end());
        (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).map(|t| (t, self.eval(t))).collect()
    }
}

impl Trajectory for PiecewisePolynomial {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        // The axes (and the yaw) of one trajectory usually share their knots: the segment found
        // for the first serves them all (the same segment and local time `locate` would give).
        let (i0, tau0) = self.axes[0].locate(t);
        let first = &self.axes[0];
        let d: [[f64; 5]; 3] = std::array::from_fn(|k| {
            let a = &self.axes[k];
            if a.shares_segment(first, i0) { a.eval_segment::<5>(i0, tau0) } else { a.eval_derivs::<5>(t) }
        });
        let v = |i: usize| Vector3::new(d[0][i], d[1][i], d[2][i]);
        let mut r = FlatReference { p: v(0), v: v(1), a: v(2), j: v(3), s: v(4), ..Default::default() };
        if t < self.start() || t > self.end() {
            // Outside the covered interval the position holds: no motion.
            r.v = Vector3::zeros();
            r.a = Vector3::zeros();
            r.j = Vector3::zeros();
            r.s = Vector3::zeros();
        }
        if let Some(y) = &self.yaw {
            let yd = if y.shares_segment(first, i0) {
                y.eval_segment::<3>(i0, tau0)
            } else {
                y.eval_derivs::<3>(t)
            };
            r.yaw = yd[0];
            if t >= self.start() && t <= self.end() {
                r.yaw_rate = yd[1];
                r.yaw_acc = yd[2];
            }
        }
        r
    }
    fn duration(&self) -> f64 {
        self.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_and_differentiates_a_known_polynomial() {
        // p(τ) = 1 + 2τ − τ³ on [0, 2), then 3 + τ² on [2, 3).
        let p = PiecewisePolynomial1::new(
            vec![0.0, 2.0, 3.0],
            vec![vec![1.0, 2.0, 0.0, -1.0], vec![3.0, 0.0, 1.0, 0.0]],
        )
        .unwrap();
        let d = p.eval_derivs::<4>(1.5);
        assert_eq!(d, [1.0 + 3.0 - 3.375, 2.0 - 3.0 * 2.25, -9.0, -6.0]);
        let d = p.eval_derivs::<3>(2.5);
        assert_eq!(d, [3.25, 1.0, 2.0]);
        assert_eq!(p.locate(2.0), (1, 0.0));
        assert_eq!(p.locate(-1.0), (0, 0.0));
        assert_eq!(p.locate(9.0).0, 1);
    }

    #[test]
    fn axes_sharing_their_knots_evaluate_as_each_alone() {
        // The axes share knots (one segment search serves them); the yaw has its own knots.
        let knots = vec![0.0, 1.0, 2.5];
        let axis = |c: f64| {
            PiecewisePolynomial1::new(
                knots.clone(),
                vec![vec![c, 1.0, -2.0, 0.5, 0.1], vec![c + 1.0, 0.5, 0.2, -0.1, 0.03]],
            )
            .unwrap()
        };
        let yaw =
            PiecewisePolynomial1::new(vec![0.0, 0.7, 2.5], vec![vec![0.1, 0.2, 0.3], vec![0.4, -0.2, 0.1]])
                .unwrap();
        let p = PiecewisePolynomial { axes: [axis(1.0), axis(2.0), axis(-1.0)], yaw: Some(yaw.clone()) };
        for t in [-0.5, 0.0, 0.3, 0.7, 1.0, 1.7, 2.5, 3.0] {
            let r = p.eval(t);
            let inside = (0.0..=2.5).contains(&t);
            for (k, a) in p.axes.iter().enumerate() {
                let d = a.eval_derivs::<5>(t);
                assert_eq!(r.p[k], d[0], "t = {t}");
                if inside {
                    assert_eq!([r.v[k], r.a[k], r.j[k], r.s[k]], [d[1], d[2], d[3], d[4]], "t = {t}");
                }
            }
            let y = yaw.eval_derivs::<3>(t);
            assert_eq!(r.yaw, y[0], "t = {t}");
            if inside {
                assert_eq!([r.yaw_rate, r.yaw_acc], [y[1], y[2]], "t = {t}");
            }
        }
    }

    #[test]
    fn bad_knots_and_coefficients_are_rejected() {
        assert!(PiecewisePolynomial1::new(vec![0.0, 0.0], vec![vec![1.0]]).is_err());
        assert!(PiecewisePolynomial1::new(vec![0.0, 1.0, 2.0], vec![vec![1.0]]).is_err());
        assert!(PiecewisePolynomial1::new(vec![0.0, 1.0], vec![vec![f64::NAN]]).is_err());
    }
}
