//! Truncated Taylor series in time ("jets"): exact time derivatives of composed expressions.
//!
//! A [`Jet`] of size `N` holds the Taylor coefficients `c_k = x⁽ᵏ⁾(t₀) / k!`, `k < N`, of a
//! quantity along time: a scalar, a 3-vector, a 3 × 3 matrix. Arithmetic on jets is arithmetic on
//! the series truncated after `N` terms (Griewank & Walther, *Evaluating Derivatives*, 2nd ed.,
//! SIAM 2008, ch. 13, "Taylor and Tensor Coefficients"):
//!
//! ```text
//! (a b)_k   = Σ_{i ≤ k} a_i b_{k−i}                         products of any coefficient types
//! (a / b)_k = (a_k − Σ_{1 ≤ j ≤ k} b_j (a/b)_{k−j}) / b₀
//! s = sin u, c = cos u:  s_k = (1/k) Σ_{1 ≤ j ≤ k} j u_j c_{k−j},  c_k = −(1/k) Σ j u_j s_{k−j}
//! ẋ:  (ẋ)_k = (k + 1) c_{k+1}                              the top coefficient is lost
//! ```
//!
//! Differentiation loses the highest coefficient; it is set to NaN, and since every recurrence
//! computes `c_k` from coefficients of order `≤ k` only, the NaN stays where the information is
//! missing and never reaches a lower order. This is what the tether's dynamic feedback
//! linearisation and flatness need: the thrust vector's first and second time derivatives from the
//! platform's motion to the 4th order and the link coordinates' derivatives, without a page of
//! hand-expanded chain rules (and checked against finite differences in the tests).
//!
//! ```
//! use hitch_core::jet::Jet;
//! // x(t) = t² + 1 at t₀ = 1: x = 2, ẋ = 2, ẍ = 2. sin(x) to the second derivative:
//! let x = Jet::<f64, 3>::from_derivatives([2.0, 2.0, 2.0]);
//! let s = x.sin();
//! let d = s.derivatives();
//! assert!((d[0] - 2f64.sin()).abs() < 1e-15);
//! assert!((d[1] - 2.0 * 2f64.cos()).abs() < 1e-15); // cos x · ẋ
//! assert!((d[2] - (2.0 * 2f64.cos() - 4.0 * 2f64.sin())).abs() < 1e-14); // cos x ẍ − sin x ẋ²
//! ```

// The recurrences index coefficients by order, as the textbook formulas do.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3};
use std::ops::{Add, Mul, Neg, Sub};

/// What a jet's coefficients may be: a scalar, a vector, a matrix.
pub trait Coefficient: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<f64, Output = Self> {
    /// The additive identity.
    fn zero() -> Self;
    /// All components NaN: the marker of a lost coefficient.
    fn nan() -> Self;
}

impl Coefficient for f64 {
    #[inline]
    fn zero() -> Self {
        0.0
    }
    #[inline]
    fn nan() -> Self {
        f64::NAN
    }
}

impl Coefficient for Vector3<f64> {
    #[inline]
    fn zero() -> Self {
        Vector3::zeros()
    }
    #[inline]
    fn nan() -> Self {
        Vector3::repeat(f64::NAN)
    }
}

impl Coefficient for Matrix3<f64> {
    #[inline]
    fn zero() -> Self {
        Matrix3::zeros()
    }
    #[inline]
    fn nan() -> Self {
        Matrix3::repeat(f64::NAN)
    }
}

/// `k!` for the small orders jets use.
#[inline]
fn factorial(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

/// A truncated Taylor series in time of size `N` (derivatives `0 ..= N − 1`); see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<T, const N: usize>(pub [T; N]);

impl<T: Coefficient, const N: usize> Jet<T, N> {
    /// A constant (all derivatives zero).
    #[inline]
    pub fn constant(x: T) -> Self {
        let mut c = [T::zero(); N];
        c[0] = x;
        Self(c)
    }

    /// From the value and its time derivatives `[x, ẋ, ẍ, …]`.
    #[inline]
    pub fn from_derivatives(d: [T; N]) -> Self {
        let mut c = d;
        let mut f = 1.0;
        for (k, ck) in c.iter_mut().enumerate().skip(1) {
            f *= k as f64;
            *ck = *ck * (1.0 / f);
        }
        Self(c)
    }

    /// The value and its time derivatives `[x, ẋ, ẍ, …]`.
    #[inline]
    pub fn derivatives(&self) -> [T; N] {
        let mut d = self.0;
        let mut f = 1.0;
        for (k, dk) in d.iter_mut().enumerate().skip(1) {
            f *= k as f64;
            *dk = *dk * f;
        }
        d
    }

    /// The `k`-th time derivative.
    #[inline]
    pub fn derivative(&self, k: usize) -> T {
        self.0[k] * factorial(k)
    }

    /// The value (`k = 0`).
    #[inline]
    pub fn value(&self) -> T {
        self.0[0]
    }

    /// The time derivative as a jet; its top coefficient is lost (NaN).
    #[inline]
    pub fn dt(&self) -> Self {
        let mut c = [T::nan(); N];
        for k in 0..N.saturating_sub(1) {
            c[k] = self.0[k + 1] * (k + 1) as f64;
        }
        Self(c)
    }

    /// The first `M ≤ N` coefficients (a shorter jet of the same quantity). Panics if `M > N`.
    #[inline]
    pub fn truncate<const M: usize>(&self) -> Jet<T, M> {
        assert!(M <= N, "a jet of size {N} cannot be truncated to {M}");
        Jet(std::array::from_fn(|k| self.0[k]))
    }

    /// `self · a` for a scalar constant `a`.
    #[inline]
    pub fn scale(&self, a: f64) -> Self {
        Self(self.0.map(|c| c * a))
    }

    /// The product with another jet (Cauchy product of the series), for any coefficient types
    /// whose product is defined: scalar × vector, matrix × vector, vector · vector.
    #[inline]
    pub fn mul<U: Copy, V: Coefficient>(&self, other: &Jet<U, N>) -> Jet<V, N>
    where
        T: Mul<U, Output = V>,
    {
        let mut c = [V::zero(); N];
        for (k, ck) in c.iter_mut().enumerate() {
            let mut s = V::zero();
            for i in 0..=k {
                s = s + self.0[i] * other.0[k - i];
            }
            *ck = s;
        }
        Jet(c)
    }
}

impl<T: Coefficient, const N: usize> Add for Jet<T, N> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        let mut c = self.0;
        for (a, b) in c.iter_mut().zip(o.0) {
            *a = *a + b;
        }
        Self(c)
    }
}

impl<T: Coefficient, const N: usize> Sub for Jet<T, N> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        let mut c = self.0;
        for (a, b) in c.iter_mut().zip(o.0) {
            *a = *a - b;
        }
        Self(c)
    }
}

impl<T: Coefficient, const N: usize> Neg for Jet<T, N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.scale(-1.0)
    }
}

/// A scalar jet.
pub type Jet1<const N: usize> = Jet<f64, N>;
/// A 3-vector jet.
pub type Jet3<const N: usize> = Jet<Vector3<f64>, N>;
/// A 3 × 3 matrix jet.
pub type Jet33<const N: usize> = Jet<Matrix3<f64>, N>;

impl<const N: usize> Jet<f64, N> {
    /// `sin` and `cos` together (one recurrence).
    pub fn sin_cos(&self) -> (Self, Self) {
        self.sin_cos_from(self.0[0].sin_cos())
    }

    /// [`Self::sin_cos`] with the value's sine and cosine given (`sc` must be
    /// `self.value().sin_cos()`): for several jets sharing a value, whose `sin_cos` then runs
    /// once.
    pub fn sin_cos_from(&self, sc: (f64, f64)) -> (Self, Self) {
        let u = &self.0;
        let (mut s, mut c) = ([0.0; N], [0.0; N]);
        (s[0], c[0]) = sc;
        for k in 1..N {
            let (mut a, mut b) = (0.0, 0.0);
            for j in 1..=k {
                let ju = j as f64 * u[j];
                a += ju * c[k - j];
                b += ju * s[k - j];
            }
            s[k] = a / k as f64;
            c[k] = -b / k as f64;
        }
        (Self(s), Self(c))
    }

    /// `sin`.
    pub fn sin(&self) -> Self {
        self.sin_cos().0
    }

    /// `cos`.
    pub fn cos(&self) -> Self {
        self.sin_cos().1
    }

    /// `self / b`; the value of `b` must not be zero (the result is then not finite).
    pub fn div(&self, b: &Self) -> Self {
        let mut q = [0.0; N];
        let inv = 1.0 / b.0[0];
        for k in 0..N {
            let mut s = self.0[k];
            for j in 1..=k {
                s -= b.0[j] * q[k - j];
            }
            q[k] = s * inv;
        }
        Self(q)
    }

    /// `√self`; the value must be positive (the result is otherwise not finite):
    /// `s_k = (a_k − Σ_{1 ≤ j < k} s_j s_{k−j}) / (2 s₀)`.
    pub fn sqrt(&self) -> Self {
        let mut s = [0.0; N];
        s[0] = self.0[0].sqrt();
        let inv = 0.5 / s[0];
        for k in 1..N {
            let mut v = self.0[k];
            for j in 1..k {
                v -= s[j] * s[k - j];
            }
            s[k] = v * inv;
        }
        Self(s)
    }

    /// `atan2(self, x)`, through its derivative `(x ẏ − y ẋ) / (x² + y²)`: the value from
    /// `f64::atan2`, the higher coefficients from the series of the derivative.
    pub fn atan2(&self, x: &Self) -> Self {
        let y = self;
        let num = x.mul::<f64, f64>(&y.dt()) - y.mul::<f64, f64>(&x.dt());
        let den = x.mul::<f64, f64>(x) + y.mul::<f64, f64>(y);
        let rate = num.div(&den);
        let mut c = [0.0; N];
        c[0] = y.0[0].atan2(x.0[0]);
        for k in 1..N {
            c[k] = rate.0[k - 1] / k as f64;
        }
        Self(c)
    }
}

impl<const N: usize> Jet<Vector3<f64>, N> {
    /// The component `i` as a scalar jet.
    #[inline]
    pub fn component(&self, i: usize) -> Jet<f64, N> {
        Jet(self.0.map(|c| c[i]))
    }

    /// A vector jet from three scalar jets.
    #[inline]
    pub fn from_components(x: &Jet<f64, N>, y: &Jet<f64, N>, z: &Jet<f64, N>) -> Self {
        Jet(std::array::from_fn(|k| Vector3::new(x.0[k], y.0[k], z.0[k])))
    }

    /// The dot product with another vector jet.
    #[inline]
    pub fn dot(&self, o: &Self) -> Jet<f64, N> {
        let mut c = [0.0; N];
        for (k, ck) in c.iter_mut().enumerate() {
            *ck = (0..=k).map(|i| self.0[i].dot(&o.0[k - i])).sum();
        }
        Jet(c)
    }

    /// The cross product with another vector jet.
    #[inline]
    pub fn cross(&self, o: &Self) -> Self {
        let mut c = [Vector3::zeros(); N];
        for (k, ck) in c.iter_mut().enumerate() {
            for i in 0..=k {
                *ck += self.0[i].cross(&o.0[k - i]);
            }
        }
        Jet(c)
    }
}

impl<const N: usize> Jet<Matrix3<f64>, N> {
    /// The rotation `R(t)` with `Ṙ = R [ω]×` (body-frame angular velocity `ω(t)`, given as a jet of
    /// its components): the Taylor coefficients from `(k + 1) R_{k+1} = Σ_{j ≤ k} R_j [ω]×_{k−j}`.
    pub fn rotation(r0: &Matrix3<f64>, w_b: &Jet<Vector3<f64>, N>) -> Self {
        let mut c = [Matrix3::zeros(); N];
        c[0] = *r0;
        let w: [Matrix3<f64>; N] = w_b.0.map(|v| crate::so3::hat(&v));
        for k in 0..N.saturating_sub(1) {
            let mut s = Matrix3::zeros();
            for j in 0..=k {
                s += c[j] * w[k - j];
            }
            c[k + 1] = s / (k + 1) as f64;
        }
        Jet(c)
    }

    /// The transpose.
    #[inline]
    pub fn transpose(&self) -> Self {
        Jet(self.0.map(|m| m.transpose()))
    }
}

/// A frame's attitude along time as jets use it: what turns the jet of a vector `v(t)` given in
/// the frame into the jet of `R(t) v(t)` in the world (the tether's platform frame:
/// `crate::tether::PlatformState::attitude_jet`).
pub trait FrameJet<const N: usize> {
    /// The attitude `R` at the jet's time.
    fn value(&self) -> Matrix3<f64>;
    /// The jet of `R(t) v(t)` from the jet of `v(t)`.
    fn to_world(&self, v: &Jet3<N>) -> Jet3<N>;
}

/// The attitude's own jet (its coefficients `R⁽ᵏ⁾/k!`): the product of two jets.
impl<const N: usize> FrameJet<N> for Jet33<N> {
    #[inline]
    fn value(&self) -> Matrix3<f64> {
        self.0[0]
    }
    #[inline]
    fn to_world(&self, v: &Jet3<N>) -> Jet3<N> {
        self.mul::<Vector3<f64>, Vector3<f64>>(v)
    }
}

/// A frame's attitude along time held as `R(t₀)` and the Taylor coefficients of its angular
/// velocity `ω` (in the frame): [`FrameJet::to_world`] then differentiates `R v` without
/// forming `R`'s jet. With `u = R v`, `u̇ = R (ω × v + v̇)`, so `u⁽ᵏ⁾ = R vₖ` with `v₀ = v`,
/// `vₖ₊₁ = ω × vₖ + v̇ₖ`: the recursion runs on jets of decreasing length (20 cross products for
/// 5 coefficients, against 10 products of 3 × 3 matrices for [`Jet::rotation`] and 15
/// matrix-vector products for the product). Both give the same derivatives (a test holds them
/// to each other).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeJet<const N: usize> {
    /// `R(t₀)`.
    pub r0: Matrix3<f64>,
    /// Taylor coefficients of `ω(t)` (rad/s, in the frame); the last is unused.
    pub w: [Vector3<f64>; N],
}

impl<const N: usize> FrameJet<N> for AttitudeJet<N> {
    #[inline]
    fn value(&self) -> Matrix3<f64> {
        self.r0
    }

    fn to_world(&self, v: &Jet3<N>) -> Jet3<N> {
        // `c` holds the Taylor coefficients of vₖ (the first N − k are valid).
        let mut c = v.0;
        let mut out = [Vector3::zeros(); N];
        let mut fact = 1.0;
        for (k, ok) in out.iter_mut().enumerate() {
            if k > 0 {
                fact *= k as f64;
            }
            *ok = self.r0 * c[0] * (1.0 / fact);
            // vₖ₊₁'s coefficient i: Σⱼ ωⱼ × vₖ,ᵢ₋ⱼ + (i + 1) vₖ,ᵢ₊₁, for i < N − k − 1.
            let mut next = [Vector3::zeros(); N];
            for i in 0..N - k - 1 {
                let mut s = c[i + 1] * (i + 1) as f64;
                for j in 0..=i {
                    s += self.w[j].cross(&c[i - j]);
                }
                next[i] = s;
            }
            c = next;
        }
        Jet(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central finite differences of `f` at `t` for derivatives 1..=4 (step h), for checks.
    fn fd(f: &dyn Fn(f64) -> f64, t: f64, h: f64) -> [f64; 5] {
        let v: Vec<f64> = (-3..=3).map(|i| f(t + i as f64 * h)).collect();
        [
            v[3],
            (v[4] - v[2]) / (2.0 * h),
            (v[4] - 2.0 * v[3] + v[2]) / (h * h),
            (v[5] - 2.0 * v[4] + 2.0 * v[2] - v[1]) / (2.0 * h * h * h),
            (v[5] - 4.0 * v[4] + 6.0 * v[3] - 4.0 * v[2] + v[1]) / (h * h * h * h),
        ]
    }

    fn time_jet(t: f64) -> Jet1<5> {
        Jet::from_derivatives([t, 1.0, 0.0, 0.0, 0.0])
    }

    #[test]
    fn composed_scalar_expressions_match_closed_form_derivatives() {
        // f(t) = sin(t²) / (1 + t²): derivatives to the 4th order against finite differences,
        // and the first two against the hand-derived closed form.
        let f = |t: f64| (t * t).sin() / (1.0 + t * t);
        let t0 = 0.7;
        let t = time_jet(t0);
        let t2 = t.mul::<f64, f64>(&t);
        let j = t2.sin().div(&(Jet::constant(1.0) + t2));
        let d = j.derivatives();
        let r = fd(&f, t0, 1e-2);
        for k in 0..5 {
            let tol = [1e-15, 1e-4, 1e-3, 1e-2, 1e-1][k];
            assert!((d[k] - r[k]).abs() < tol, "order {k}: {} vs {}", d[k], r[k]);
        }
        let (s, c) = (t0 * t0).sin_cos();
        let den = 1.0 + t0 * t0;
        let d1 = 2.0 * t0 * c / den - s * 2.0 * t0 / (den * den);
        assert!((d[1] - d1).abs() < 1e-14);
    }

    #[test]
    fn sqrt_squares_back_and_truncation_keeps_the_low_orders() {
        let t = time_jet(0.8);
        let x = t.mul::<f64, f64>(&t).sin() + Jet::constant(2.0);
        let r = x.sqrt();
        let back = r.mul::<f64, f64>(&r);
        for k in 0..5 {
            assert!((back.0[k] - x.0[k]).abs() < 1e-14, "order {k}");
        }
        let short: Jet1<3> = x.truncate();
        assert_eq!(short.0, [x.0[0], x.0[1], x.0[2]]);
    }

    #[test]
    fn atan2_of_a_circle_is_the_angle() {
        // (cos θ(t), sin θ(t)) with θ = 0.3 t³ − t: atan2 returns θ with all its derivatives.
        let t0 = 0.9;
        let t = time_jet(t0);
        let t3 = t.mul::<f64, f64>(&t).mul::<f64, f64>(&t);
        let th = t3.scale(0.3) - t;
        let (s, c) = th.sin_cos();
        let a = s.atan2(&c).derivatives();
        let e = th.derivatives();
        for k in 0..5 {
            assert!((a[k] - e[k]).abs() < 1e-13, "order {k}: {} vs {}", a[k], e[k]);
        }
    }

    #[test]
    fn differentiation_loses_only_the_top_coefficient() {
        let t = time_jet(0.4);
        let x = t.sin();
        let dx = x.dt();
        let c = t.cos();
        for k in 0..4 {
            assert!((dx.derivative(k) - c.derivative(k)).abs() < 1e-14);
        }
        assert!(dx.0[4].is_nan());
        // A product with the lost coefficient keeps the lower orders finite.
        let p = dx.mul::<f64, f64>(&x);
        assert!(p.0[..4].iter().all(|v| v.is_finite()) && p.0[4].is_nan());
    }

    #[test]
    fn rotation_series_matches_the_exponential_for_a_constant_rate() {
        // ω constant: R(t) = R₀ Exp(ω t); its derivatives at 0 are R₀ [ω]×ᵏ.
        let w = Vector3::new(0.3, -0.5, 0.8);
        let r0 = crate::so3::exp_matrix(&Vector3::new(0.1, 0.2, -0.3));
        let r = Jet33::<5>::rotation(&r0, &Jet::constant(w));
        let wh = crate::so3::hat(&w);
        let mut p = r0;
        for k in 0..5 {
            assert!((r.derivative(k) - p).norm() < 1e-14, "order {k}");
            p *= wh;
        }
    }

    #[test]
    fn rotation_series_matches_finite_differences_for_a_varying_rate() {
        // ω(t) = (sin t, t², 1): integrate Ṙ = R [ω]× finely and compare R's derivatives.
        let t0 = 0.5;
        let t = time_jet(t0);
        let w = Jet3::from_components(&t.sin(), &t.mul::<f64, f64>(&t), &Jet::constant(1.0));
        let r = Jet33::<5>::rotation(&Matrix3::identity(), &w);
        // R(t₀ + s) from RK4 of the quaternion kinematics on [t₀, t₀ + s], both signs of s.
        let rot = |s: f64| {
            let n = 2000;
            let h = s / n as f64;
            let wf = |tt: f64| Vector3::new(tt.sin(), tt * tt, 1.0);
            let mut q = nalgebra::UnitQuaternion::identity();
            for i in 0..n {
                let ta = t0 + i as f64 * h;
                // Magnus to 4th order (two-point Gauss): exact enough for the check.
                let (c1, c2) = (0.5 - 3f64.sqrt() / 6.0, 0.5 + 3f64.sqrt() / 6.0);
                let (w1, w2) = (wf(ta + c1 * h), wf(ta + c2 * h));
                let om = (w1 + w2) * (0.5 * h) + w1.cross(&w2) * (3f64.sqrt() / 12.0 * h * h);
                q *= crate::so3::exp(&om);
            }
            q.to_rotation_matrix().into_inner()
        };
        let h = 2e-3;
        let samples: Vec<Matrix3<f64>> = (-2..=2).map(|i| rot(i as f64 * h)).collect();
        let d1 = (samples[3] - samples[1]) / (2.0 * h);
        let d2 = (samples[3] - 2.0 * samples[2] + samples[1]) / (h * h);
        // Central differences err by O(h²) ≈ 1e-6 here.
        assert!((r.derivative(1) - d1).norm() < 1e-5, "{}", (r.derivative(1) - d1).norm());
        assert!((r.derivative(2) - d2).norm() < 1e-5, "{}", (r.derivative(2) - d2).norm());
    }
}
