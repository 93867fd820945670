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
//! [`Real::min`]) so every lane follows its own.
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
}

/// A 3-vector of lanes (or of one `f64`): what the vector fields written for [`Real`] use.
pub type V3<S> = [S; 3];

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
