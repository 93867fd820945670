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

impl PiecewisePolynomial {
    /// The flat reference at `t` from the axes' value and four derivatives (`d[j][k]`: the
    /// `j`-th derivative of axis `k`, the yaw's in `k = 3`).
    #[inline]
    fn flat(&self, t: f64, d: [[f64; 4]; 5]) -> FlatReference {
        let v = |j: usize| Vector3::new(d[j][0], d[j][1], d[j][2]);
        let inside = t >= self.start() && t <= self.end();
        let mut r = FlatReference { p: v(0), ..Default::default() };
        if inside {
            (r.v, r.a, r.j, r.s) = (v(1), v(2), v(3), v(4));
        }
        if self.yaw.is_some() {
            r.yaw = d[0][3];
            if inside {
                (r.yaw_rate, r.yaw_acc) = (d[1][3], d[2][3]);
            }
        }
        r
    }
}

/// The most coefficients the yaw row of [`eval_segments3_1`] may have.
const MAX_YAW_COEFFS: usize = 16;

/// [`PiecewisePolynomial1::eval_segment`] with `D = 5` of three axis rows of one length and a
/// yaw row of at most that many coefficients, at one local time, in lanes
/// (`hitch_core::lanes`): `out[j][l]` is derivative `j` of row `l` (the yaw's in lane 3), each
/// lane the same operations as its row alone. The shorter yaw row is padded with leading zero
/// coefficients, which change nothing (`0·τ + c = c` and `0·τ + 0 = 0` for `τ ≥ 0`).
#[inline]
fn eval_segments3_1(axes: [&[f64]; 3], yaw: &[f64], tau: f64) -> [[f64; 4]; 5] {
    use hitch_core::lanes::Lanes;
    let n = axes[0].len();
    debug_assert!(axes.iter().all(|r| r.len() == n) && yaw.len() <= n && n >= 1);
    // The yaw's coefficients in Horner's order (highest power first), padded to n.
    let mut yv = [0.0; MAX_YAW_COEFFS];
    for (p, v) in yv[n - yaw.len()..n].iter_mut().zip(yaw.iter().rev()) {
        *p = *v;
    }
    let (x, y, z) = (&axes[0][..n], &axes[1][..n], &axes[2][..n]);
    let mut rows = x.iter().rev().zip(y.iter().rev()).zip(z.iter().rev()).zip(yv.iter());
    let mut next = || rows.next().map(|(((a, b), c), d)| Lanes::new([*a, *b, *c, *d]));
    let tau = Lanes::splat(tau);
    let mut out = [Lanes::splat(0.0); 5];
    out[0] = next().expect("at least one coefficient");
    while let Some(c) = next() {
        for j in (1..5).rev() {
            out[j] = out[j] * tau + out[j - 1];
        }
        out[0] = out[0] * tau + c;
    }
    let mut fact = 1.0;
    for (j, o) in out.iter_mut().enumerate().skip(1) {
        fact *= j as f64;
        *o *= Lanes::splat(fact);
    }
    out.map(|o| o.to_array())
}

impl Trajectory for PiecewisePolynomial {
    type Output = FlatReference;
    fn eval(&self, t: f64) -> FlatReference {
        // The axes (and the yaw) of one trajectory usually share their knots: the segment found
        // for the first serves them all (the same segment and local time `locate` would give).
        let (i0, tau0) = self.axes[0].locate(t);
        let first = &self.axes[0];
        let n = first.degree();
        let shared = self.axes[1..].iter().chain(self.yaw.as_ref()).all(|a| a.shares_segment(first, i0))
            && self.axes.iter().all(|a| a.degree() == n)
            && self.yaw.as_ref().is_none_or(|y| y.degree() <= n && y.degree() < MAX_YAW_COEFFS);
        if shared && n < MAX_YAW_COEFFS {
            // The axes and the yaw in lanes, one per lane, each bit for bit its own Horner sweep.
            let yaw = self.yaw.as_ref().map_or(&[0.0][..], |y| y.segment_coeffs(i0));
            let c = [0, 1, 2].map(|k| self.axes[k].segment_coeffs(i0));
            return self.flat(t, eval_segments3_1(c, yaw, tau0));
        }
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
    fn same_as(&self, other: &Self) -> bool {
        self == other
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
    fn axes_and_yaw_in_lanes_are_each_polynomial_alone_bit_for_bit() {
        // Axes of degree 9 and a yaw of degree 4 on the same knots (the lanes path, the yaw
        // padded), against each polynomial's own eval_segment, inside and outside the interval.
        let knots = vec![0.0, 0.8, 2.0, 3.5];
        let mut s = 0.377f64;
        let mut r = move || {
            s = (s * 9301.0 + 0.49297).fract();
            2.0 * s - 1.0
        };
        let mut rows =
            |n: usize| -> Vec<Vec<f64>> { (0..3).map(|_| (0..n).map(|_| r()).collect()).collect() };
        let axes = [0, 1, 2].map(|_| PiecewisePolynomial1::new(knots.clone(), rows(10)).unwrap());
        let yaw = PiecewisePolynomial1::new(knots.clone(), rows(5)).unwrap();
        // The lanes sweep itself, row by row against each row's own sweep.
        for i in 0..3 {
            for tau in [0.0, 0.3, 1.1] {
                let c = [0, 1, 2].map(|k| axes[k].segment_coeffs(i));
                let got = eval_segments3_1(c, yaw.segment_coeffs(i), tau);
                for (l, p) in axes.iter().chain([&yaw]).enumerate() {
                    let want = p.eval_segment::<5>(i, tau);
                    for j in 0..5 {
                        assert_eq!(
                            got[j][l].to_bits(),
                            want[j].to_bits(),
                            "segment {i}, row {l}, derivative {j}"
                        );
                    }
                }
            }
        }
        for with_yaw in [true, false] {
            let p = PiecewisePolynomial { axes: axes.clone(), yaw: with_yaw.then(|| yaw.clone()) };
            for i in 0..=400 {
                let t = -0.3 + 4.1 * i as f64 / 400.0;
                let got = p.eval(t);
                let inside = (0.0..=3.5).contains(&t);
                let d: [[f64; 5]; 3] = std::array::from_fn(|k| p.axes[k].eval_derivs::<5>(t));
                let v = |j: usize| Vector3::new(d[0][j], d[1][j], d[2][j]).map(f64::to_bits);
                let z = Vector3::zeros().map(f64::to_bits);
                assert_eq!(got.p.map(f64::to_bits), v(0), "t = {t}");
                for (j, g) in [got.v, got.a, got.j, got.s].iter().enumerate() {
                    assert_eq!(
                        g.map(f64::to_bits),
                        if inside { v(j + 1) } else { z },
                        "t = {t}, derivative {}",
                        j + 1
                    );
                }
                let y = if with_yaw { yaw.eval_derivs::<3>(t) } else { [0.0; 3] };
                assert_eq!(got.yaw.to_bits(), y[0].to_bits(), "t = {t}: yaw");
                let (yr, ya) = if inside { (y[1], y[2]) } else { (0.0, 0.0) };
                assert_eq!(
                    (got.yaw_rate.to_bits(), got.yaw_acc.to_bits()),
                    (yr.to_bits(), ya.to_bits()),
                    "t = {t}"
                );
            }
        }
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
