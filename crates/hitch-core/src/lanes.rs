//! Lanes: one vector field written once, evaluated for one vehicle (`f64`) or for four vehicles
//! at a time ([`Lanes`]), lane by lane with the same IEEE operations in the same order.
//!
//! A campaign flies many runs of the same scenario with different parameters and seeds. Their
//! vector fields are the same arithmetic on different numbers, which a CPU's vector unit does
//! four at a time (AVX2, `f64`). A plant writes its vector field once, generic over [`Real`];
//! `f64` is one vehicle, [`Lanes`] is [`LANES`] vehicles in structure-of-arrays form, one vehicle
//! per lane. Every operation of `Lanes` is the `f64` operation applied lane by lane (one vector
//! instruction for the four), so lane `i` of a batched evaluation is
//! bit-for-bit the `f64` evaluation of vehicle `i`: batching changes how fast runs go, never
//! what they give. Branches become selects ([`Real::select_positive`], [`Real::max`],
//! [`Real::min`]) so every lane follows its own. The sine and cosine are the one function libm
//! cannot give four at a time: [`Real::sin_cos`] is one algorithm for both (within 2 ulp of
//! libm's), so a field that uses it agrees with itself alone and in lanes.
//!
//! Plants that batch: the multirotor (`hitch-dynamics`'s `MultirotorBatch`, rotor commands) and
//! the tethered vehicle (`TetherBatch`, ideal commands); [`BatchPlant`] is the slot for others.
//!
//! ```
//! use hitch_core::lanes::{Lanes, Real};
//!
//! // One formula, for one value and for four.
//! fn speed<S: Real>(f: S, inv_k: S) -> S {
//!     S::select_positive(f, (f * inv_k).sqrt(), S::splat(0.0))
//! }
//! let f = [1.0, -1.0, 4.0, 0.25];
//! let w = speed(Lanes::new(f), Lanes::splat(2.0)).to_array();
//! for i in 0..4 {
//!     assert_eq!(w[i].to_bits(), speed(f[i], 2.0).to_bits());
//! }
//! ```

use crate::{Actuation, Environment, Manifold, Plant};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// The arithmetic a vector field written for lanes may use: `f64` and [`Lanes`].
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Square root, lane by lane.
    fn sqrt(self) -> Self;
    /// The larger of the two, lane by lane: a NaN operand gives the other, and of two equal
    /// values (`±0`) the second (the x86 vector instruction's rule, which `f64` follows too;
    /// other architectures' vector units may pick `+0` of `±0`, which the vector fields here
    /// never compare).
    fn max(self, o: Self) -> Self;
    /// The smaller of the two, by the same rules as [`Real::max`].
    fn min(self, o: Self) -> Self;
    /// `if c > 0 { a } else { b }`, lane by lane (a NaN `c` picks `b`).
    fn select_positive(c: Self, a: Self, b: Self) -> Self;
    /// The largest integer not above, lane by lane (IEEE's, exact).
    fn floor(self) -> Self;
    /// `(sin x, cos x)`, lane by lane, by one algorithm for one value and for lanes
    /// ([`sin_cos_reduced`]), so that a vector field written once gives the same bits both
    /// ways; beyond [`SIN_COS_RANGE`] (and for NaN and infinities) libm's, lane by lane.
    /// On a [`Lanes`] value outside generic code, call it as `Real::sin_cos(x)`: `wide`'s
    /// `f64x4` has an inherent `sin_cos` of its own (another algorithm, other bits), which
    /// `x.sin_cos()` would pick.
    fn sin_cos(self) -> (Self, Self);
    /// `f` of every lane: for the functions written for one `f64` only (libm's `atan2`, a
    /// remainder), which then give each lane exactly its `f64` value.
    fn each(self, f: impl Fn(f64) -> f64) -> Self;
    /// `f` of every lane of `self` and `o`, as [`Real::each`].
    fn each2(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self;
}

/// [`Real::sin_cos`] of two values at once, in one vector operation: `((sin a, cos a), (sin b,
/// cos b))`, the bits of each alone.
#[inline(always)]
pub fn sin_cos2(a: f64, b: f64) -> ((f64, f64), (f64, f64)) {
    let (s, c) = Real::sin_cos(Lanes::new([a, b, 0.0, 0.0]));
    let (s, c) = (s.to_array(), c.to_array());
    ((s[0], c[0]), (s[1], c[1]))
}

/// Where [`Real::sin_cos`] reduces its argument itself (rad): the reduction's products
/// `y·C₁`, `y·C₂` are exact there.
pub const SIN_COS_RANGE: f64 = 1.0e6;

/// `(sin x, cos x)` for `|x| ≤` [`SIN_COS_RANGE`], with additions, subtractions,
/// multiplications and `floor` only (no fused multiply-add, so every x86-64 target computes the
/// same bits): `x` reduced by `y π/2` (`y` the nearest integer to `2x/π`) in the three parts of
/// Cody & Waite (*Software Manual for the Elementary Functions*, 1980), `π/2 ≈ C₁ + C₂ + C₃`
/// with `C₁`, `C₂` of 23 and 21 significant bits (so `y·C₁`, `y·C₂` are exact for the `y` of at
/// most 20 bits in range); on `|r| ≤ π/4` the minimax polynomials of
/// Moshier's Cephes library (`sin.c`: `sin r = r + r³ P(r²)`, `cos r = 1 − r²/2 + r⁴ Q(r²)`);
/// the quadrant `y mod 4` picks and signs them. Within two units in the last place of libm's on
/// the tested ranges, mostly one (`the_sine_and_cosine_are_libms_to_two_units_in_the_last_place`);
/// no tables and no branches but the range check, and four at once in lanes.
#[inline(always)]
pub fn sin_cos_reduced<S: Real>(x: S) -> (S, S) {
    const C: [f64; 3] = [2.0 * 0.7853981256484985, 2.0 * 3.774894707930798e-08, 2.0 * 2.6951514290790595e-15];
    const SIN: [f64; 6] = [
        1.5896230157654656e-10,
        -2.5050747762857807e-08,
        2.7557313621385722e-06,
        -0.0001984126982958954,
        0.008333333333322118,
        -0.1666666666666663,
    ];
    const COS: [f64; 6] = [
        -1.1358536521387682e-11,
        2.087570084197473e-09,
        -2.755731417929674e-07,
        2.4801587288851704e-05,
        -0.0013888888888873056,
        0.041666666666666595,
    ];
    let k = S::splat;
    let y = (x * k(std::f64::consts::FRAC_2_PI) + k(0.5)).floor();
    let r = ((x - y * k(C[0])) - y * k(C[1])) - y * k(C[2]);
    let z = r * r;
    let horner = |c: &[f64; 6]| c[1..].iter().fold(k(c[0]), |acc, &ci| acc * z + k(ci));
    let sn = r + r * z * horner(&SIN);
    let cs = k(1.0) - k(0.5) * z + z * z * horner(&COS);
    // The quadrant j = y mod 4 (exact): sin x = (sin r, cos r, −sin r, −cos r)[j], cos x =
    // (cos r, −sin r, −cos r, sin r)[j].
    let j = y - k(4.0) * (y * k(0.25)).floor();
    let odd = j - k(2.0) * (j * k(0.5)).floor();
    let (s1, c1) = (S::select_positive(odd - k(0.5), cs, sn), S::select_positive(odd - k(0.5), sn, cs));
    let sign_s = S::select_positive(j - k(1.5), k(-1.0), k(1.0));
    let sign_c = S::select_positive((j - k(0.5)) * (k(2.5) - j), k(-1.0), k(1.0));
    // sin(±0) = ±0 (the sum above gives +0 for −0).
    let s1 = S::select_positive(x.max(-x), s1 * sign_s, x);
    (s1, c1 * sign_c)
}

impl Real for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        if o.is_nan() || self > o { self } else { o }
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        if o.is_nan() || self < o { self } else { o }
    }
    #[inline(always)]
    fn select_positive(c: Self, a: Self, b: Self) -> Self {
        if c > 0.0 { a } else { b }
    }
    #[inline(always)]
    fn floor(self) -> Self {
        f64::floor(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        if self.abs() <= SIN_COS_RANGE { sin_cos_reduced(self) } else { f64::sin_cos(self) }
    }
    #[inline(always)]
    fn each(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    #[inline(always)]
    fn each2(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        f(self, o)
    }
}

/// Four `f64` lanes, one vehicle each: `wide`'s `f64x4` (one AVX register on x86-64-v3, two
/// SSE registers on the baseline, four scalars elsewhere; `wide` is already in the build through
/// nalgebra's `simba`). Its arithmetic and square root are IEEE's, lane by lane.
pub type Lanes = wide::f64x4;

impl Real for Lanes {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        wide::f64x4::splat(v)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        wide::f64x4::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        wide::f64x4::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        wide::f64x4::min(self, o)
    }
    #[inline(always)]
    fn select_positive(c: Self, a: Self, b: Self) -> Self {
        c.simd_gt(wide::f64x4::ZERO).select(a, b)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        wide::f64x4::floor(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        if self.to_array().iter().all(|v| v.abs() <= SIN_COS_RANGE) {
            return sin_cos_reduced(self);
        }
        let sc = self.to_array().map(Real::sin_cos);
        (Lanes::new(sc.map(|v| v.0)), Lanes::new(sc.map(|v| v.1)))
    }
    #[inline(always)]
    fn each(self, f: impl Fn(f64) -> f64) -> Self {
        Lanes::new(self.to_array().map(f))
    }
    #[inline(always)]
    fn each2(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let (a, b) = (self.to_array(), o.to_array());
        Lanes::new(std::array::from_fn(|l| f(a[l], b[l])))
    }
}

/// A 3-vector of lanes (or of one `f64`): what the vector fields written for [`Real`] use.
pub type V3<S> = [S; 3];

/// `a + b`, component by component (nalgebra's vector sum).
#[inline(always)]
pub fn add<S: Real, const M: usize>(a: &[S; M], b: &[S; M]) -> [S; M] {
    std::array::from_fn(|i| a[i] + b[i])
}

/// `a − b`, component by component.
#[inline(always)]
pub fn sub<S: Real, const M: usize>(a: &[S; M], b: &[S; M]) -> [S; M] {
    std::array::from_fn(|i| a[i] - b[i])
}

/// `a k`, component by component.
#[inline(always)]
pub fn scale<S: Real, const M: usize>(a: &[S; M], k: S) -> [S; M] {
    a.map(|x| x * k)
}

/// `x + k y` as `TangentVector::axpy` computes it (`x + (y k)`).
#[inline(always)]
pub fn axpy<S: Real, const M: usize>(x: &[S; M], k: S, y: &[S; M]) -> [S; M] {
    std::array::from_fn(|i| x[i] + y[i] * k)
}

/// A batch's tangent in lanes (structure of arrays): what [`rk4_in_lanes`] combines.
pub trait LaneTangent: Copy {
    /// `self k`, as `TangentVector::scaled`.
    fn scaled(&self, k: Lanes) -> Self;
    /// `self + k o`, as `TangentVector::axpy`.
    fn axpy(&self, k: Lanes, o: &Self) -> Self;
    /// `dexp⁻¹` at the step `self`: `v`, found at `x ⊕ self`, mapped back to `x`'s tangent, as
    /// the state's `Manifold::dexp_inv`.
    fn dexp_inv(&self, v: Self) -> Self;
}

/// A batch's state in lanes: what [`rk4_in_lanes`] steps.
pub trait LaneState {
    /// Its tangent in lanes.
    type Tangent: LaneTangent;
    /// `self ⊕ d`, as the state's `Manifold::retract`.
    fn retract(&self, d: &Self::Tangent) -> Self;
}

/// `integrate::rk4_step` on a state kept in lanes throughout: the same stages, maps and sums,
/// operation for operation, so lane `l` is the lone step of lane `l` when `f`, the retraction
/// and `dexp⁻¹` are lane-exact.
#[inline(always)]
pub fn rk4_in_lanes<X: LaneState>(x: &X, h: f64, mut f: impl FnMut(&X) -> X::Tangent) -> X {
    let (half, full) = (Lanes::splat(0.5 * h), Lanes::splat(h));
    let k1 = f(x);
    let d2 = k1.scaled(half);
    let k2 = d2.dexp_inv(f(&x.retract(&d2)));
    let d3 = k2.scaled(half);
    let k3 = d3.dexp_inv(f(&x.retract(&d3)));
    let d4 = k3.scaled(full);
    let k4 = d4.dexp_inv(f(&x.retract(&d4)));
    let (two, one) = (Lanes::splat(2.0), Lanes::splat(1.0));
    let sum = k1.axpy(two, &k2).axpy(two, &k3).axpy(one, &k4);
    x.retract(&sum.scaled(Lanes::splat(h / 6.0)))
}

/// `a × b`, in nalgebra's order of operations (`Vector3::cross`).
#[inline(always)]
pub fn cross<S: Real>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// `M v` for a row-major 3×3 `m`, in nalgebra's order (`(m₀v₀ + m₁v₁) + m₂v₂` per row).
#[inline(always)]
pub fn mat_vec<S: Real>(m: &[V3<S>; 3], v: &V3<S>) -> V3<S> {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// `Mᵀ v` for a row-major 3×3 `m`, in nalgebra's order (`Matrix::tr_mul`).
#[inline(always)]
pub fn mat_tr_vec<S: Real>(m: &[V3<S>; 3], v: &V3<S>) -> V3<S> {
    std::array::from_fn(|c| m[0][c] * v[0] + m[1][c] * v[1] + m[2][c] * v[2])
}

/// The rotation matrix (row-major) of the unit quaternion `[i, j, k, w]`, in nalgebra's order of
/// operations (`UnitQuaternion::to_rotation_matrix`).
#[inline(always)]
pub fn rotation<S: Real>(q: &[S; 4]) -> [V3<S>; 3] {
    let [i, j, k, w] = *q;
    let two = S::splat(2.0);
    let (ww, ii, jj, kk) = (w * w, i * i, j * j, k * k);
    let (ij, wk, wj) = (i * j * two, w * k * two, w * j * two);
    let (ik, jk, wi) = (i * k * two, j * k * two, w * i * two);
    [
        [ww + ii - jj - kk, ij - wk, wj + ik],
        [wk + ij, ww - ii + jj - kk, jk - wi],
        [ik - wj, wi + jk, ww - ii - jj + kk],
    ]
}

/// Every lane of every component: `out[l][i]` is lane `l` of `v[i]` (an array of structures
/// from a structure of arrays).
#[inline(always)]
pub fn scatter<const N: usize>(v: &[Lanes; N]) -> [[f64; N]; LANES] {
    let cols: [[f64; LANES]; N] = v.map(|x| x.to_array());
    std::array::from_fn(|l| std::array::from_fn(|i| cols[i][l]))
}

/// Lanes from [`LANES`] values of `N` components each (a structure of arrays from an array of
/// structures).
#[inline(always)]
pub fn gather<const N: usize>(f: impl Fn(usize) -> [f64; N]) -> [Lanes; N] {
    let rows: [[f64; N]; LANES] = std::array::from_fn(f);
    std::array::from_fn(|i| Lanes::new(std::array::from_fn(|l| rows[l][i])))
}

/// How many vehicles a batch flies side by side: four `f64` lanes fill an AVX2 register.
pub const LANES: usize = 4;

/// Implement [`BatchPlant`] for a plant without a batched vector field: its `batch` declines,
/// so runs of it beside others fly one by one, each exactly as alone. A plant needs a
/// `BatchPlant` impl to fly from a scenario file ([`Plant`] is enough from Rust); this is the
/// one line a plant without lanes writes:
///
/// ```ignore
/// hitch_core::unbatched!(MyPlant);
/// ```
#[macro_export]
macro_rules! unbatched {
    ($plant:ty) => {
        impl $crate::lanes::BatchPlant for $plant {
            type Batch = ();
            fn batch(_: [&Self; $crate::lanes::LANES]) -> Option<()> {
                None
            }
            fn derivative_lanes(
                _: &(),
                _: [&Self; $crate::lanes::LANES],
                _: f64,
                _: &[<Self as $crate::Plant>::State; $crate::lanes::LANES],
                _: [&$crate::Actuation; $crate::lanes::LANES],
                _: [&$crate::Environment; $crate::lanes::LANES],
            ) -> Option<[<<Self as $crate::Plant>::State as $crate::Manifold>::Tangent; $crate::lanes::LANES]>
            {
                None
            }
        }
    };
}

/// A plant whose vector field evaluates [`LANES`] vehicles at once, each lane bit for bit its
/// own [`Plant::derivative`]. The harness flies such plants in batches (`hitch-sim`'s
/// `Simulation::run_lanes`, a campaign's runs four at a time); everything else about a run
/// (control, sensing, metrics, events, logs) stays per vehicle.
pub trait BatchPlant: Plant {
    /// The lanes' parameters, gathered once for a batch.
    type Batch;
    /// Gather `plants` into one batch; `None` when their vector fields differ in shape (another
    /// rotor count, a drag term one has and another lacks): they then fly one by one.
    fn batch(plants: [&Self; LANES]) -> Option<Self::Batch>;
    /// Lane `l` is `plants[l].derivative(t, &xs[l], us[l], envs[l])`, bit for bit; `None` when
    /// an actuation is one the batch does not take (the step then runs one vehicle at a time).
    /// `plants` are the batch's plants, for what they keep between calls (the tethered plant's
    /// platform state); a plant whose parameters are all in the batch ignores them.
    fn derivative_lanes(
        batch: &Self::Batch,
        plants: [&Self; LANES],
        t: f64,
        xs: &[Self::State; LANES],
        us: [&Actuation; LANES],
        envs: [&Environment; LANES],
    ) -> Option<[<Self::State as Manifold>::Tangent; LANES]>;

    /// One RK4 step of every lane with its actuation and environment held: lane `l` is
    /// `rk4_step(t, &xs[l], h, |t, x| plants[l].derivative(t, x, us[l], envs[l]))` bit for bit; `None`
    /// when [`BatchPlant::derivative_lanes`] declines. The default is
    /// [`crate::integrate::rk4_step_lanes`] over the batched field; a plant may keep the whole
    /// step in lanes (the multirotor does: its stages never leave them).
    fn rk4_step_lanes(
        batch: &Self::Batch,
        plants: [&Self; LANES],
        t: f64,
        xs: &[Self::State; LANES],
        h: f64,
        us: [&Actuation; LANES],
        envs: [&Environment; LANES],
    ) -> Option<[Self::State; LANES]> {
        crate::integrate::rk4_step_lanes(t, xs, h, |tt, x| {
            Self::derivative_lanes(batch, plants, tt, x, us, envs)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};

    fn bits<const N: usize>(v: [f64; N]) -> [u64; N] {
        v.map(f64::to_bits)
    }

    #[test]
    fn the_helpers_are_nalgebras_operations_bit_for_bit() {
        let q = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.7);
        let (a, b) = (Vector3::new(0.7, -1.3, 2.9), Vector3::new(-0.11, 5.3, 0.37));
        let m = Matrix3::new(1.1, -0.2, 0.03, 0.4, 2.5, -0.6, 0.07, 0.8, -3.9);
        let rows = |m: &Matrix3<f64>| -> [[f64; 3]; 3] {
            std::array::from_fn(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
        };
        let r = q.to_rotation_matrix().into_inner();
        assert_eq!(rows(&r).map(bits), rotation(&[q.i, q.j, q.k, q.w]).map(bits));
        assert_eq!(bits((m * a).into()), bits(mat_vec(&rows(&m), &a.into())));
        assert_eq!(bits(m.tr_mul(&a).into()), bits(mat_tr_vec(&rows(&m), &a.into())));
        assert_eq!(bits(a.cross(&b).into()), bits(cross(&a.into(), &b.into())));
    }

    #[test]
    fn the_sine_and_cosine_are_libms_to_two_units_in_the_last_place() {
        // Against libm on a dense grid of [-50, 50] rad, near the multiples of π/4 (the
        // reduction's and the polynomials' edges) and at large arguments: the difference in
        // units of ε·max(|sin x|, |cos x|) (both are computed to that absolute precision), and
        // one value and lanes alike bit for bit.
        let ulp = |v: f64| f64::EPSILON * v.abs().max(f64::MIN_POSITIVE);
        let mut xs: Vec<f64> = (0..200_001).map(|i| -50.0 + 5e-4 * i as f64).collect();
        for k in -64..=64 {
            let c = k as f64 * std::f64::consts::FRAC_PI_4;
            xs.extend([-1e-9, -1e-15, 0.0, 1e-15, 1e-9].map(|d| c + d));
        }
        xs.extend([1e-300, -0.0, 1234.5678, -98765.4321, 999_999.0, 0.5 * SIN_COS_RANGE]);
        let mut worst: f64 = 0.0;
        for &x in &xs {
            let (s, c) = Real::sin_cos(x);
            let (sl, cl) = x.sin_cos();
            let scale = ulp(sl.abs().max(cl.abs()));
            worst = worst.max((s - sl).abs() / scale).max((c - cl).abs() / scale);
            let (sv, cv) = Real::sin_cos(Lanes::splat(x));
            assert_eq!(
                (sv.to_array()[3].to_bits(), cv.to_array()[3].to_bits()),
                (s.to_bits(), c.to_bits()),
                "x = {x}"
            );
        }
        // Measured: 1.39 (two units in the last place of a cosine near 0.72, at 3 of the
        // 200 000 grid points; the others within one).
        assert!(worst <= 1.5, "worst {worst}");
        // Signed zero, beyond the range, and non-finite arguments.
        assert_eq!(Real::sin_cos(-0.0f64).0.to_bits(), (-0.0f64).to_bits());
        assert_eq!(Real::sin_cos(3e7f64), 3e7f64.sin_cos());
        assert!(Real::sin_cos(f64::NAN).0.is_nan() && Real::sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin_cos2(0.3, -2.0), (Real::sin_cos(0.3), Real::sin_cos(-2.0)));
        let v = Real::sin_cos(Lanes::new([0.3, 3e7, f64::NAN, -2.0]));
        assert_eq!(v.0.to_array()[1], 3e7f64.sin());
        assert_eq!(v.1.to_array()[3], Real::sin_cos(-2.0f64).1);
    }

    #[test]
    fn each_lane_is_the_scalar_operation_bit_for_bit() {
        // Values that exercise signed zeros, NaN, infinities and the select's edge.
        let xs = [0.0, -0.0, 1.5, -2.25, f64::NAN, f64::INFINITY, 1e-300, -7.0];
        let ys = [-0.0, 0.0, f64::NAN, 3.0, 2.0, -1.0, 1e300, -7.0];
        // Bit for bit, but a NaN is any NaN: its sign and payload are the hardware's (and the
        // constant folder's) choice, not arithmetic.
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        for half in [0, 4] {
            let (xa, ya): ([f64; 4], [f64; 4]) =
                (std::array::from_fn(|i| xs[half + i]), std::array::from_fn(|i| ys[half + i]));
            let (x, y) = (Lanes::new(xa), Lanes::new(ya));
            type Op = fn(f64, f64) -> f64;
            let checks: [(Lanes, Op); 9] = [
                (x + y, |a, b| a + b),
                (x - y, |a, b| a - b),
                (x * y, |a, b| a * b),
                (x / y, |a, b| a / b),
                (-x, |a, _| -a),
                (Real::sqrt(x), |a, _| a.sqrt()),
                (Real::max(x, y), Real::max),
                (Real::min(x, y), Real::min),
                (Lanes::select_positive(x, y, Lanes::splat(9.0)), |a, b| f64::select_positive(a, b, 9.0)),
            ];
            for (n, (got, f)) in checks.into_iter().enumerate() {
                let got = got.to_array();
                for i in 0..4 {
                    let want = f(xa[i], ya[i]);
                    assert!(same(got[i], want), "operation {n}, lane {}: {} vs {want}", half + i, got[i]);
                }
            }
        }
        // max and min: NaN gives the other operand; of equal values, the second.
        assert_eq!(Real::max(f64::NAN, 1.0), 1.0);
        assert_eq!(Real::max(1.0, f64::NAN), 1.0);
        assert_eq!(Real::min(2.0, f64::NAN), 2.0);
        assert!(Real::max(0.0, -0.0).is_sign_negative() && Real::min(-0.0, 0.0).is_sign_positive());
        let g: [Lanes; 2] = gather(|l| [xs[l + 2], ys[l + 2]]);
        assert_eq!(scatter(&g)[1].map(f64::to_bits), [xs[3], ys[3]].map(f64::to_bits));
    }
}
