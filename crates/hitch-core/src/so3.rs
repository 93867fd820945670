//! SO(3) helpers: hat/vee, exponential and logarithm maps, the right Jacobian and its inverse,
//! and quaternion integration on the manifold.
//!
//! Conventions: a rotation vector `θ` (axis × angle, radians) maps to a rotation by
//! `exp(θ^)`. Body angular velocity `w_b` drives `q̇_wb = ½ q_wb ⊗ [0, w_b]`, so over a step of
//! constant `w_b` the exact update is `q ← q ⊗ exp(w_b h)` ([`integrate_body_rate`]).
//! Formulas: Barfoot, *State Estimation for Robotics* (2017), §7.1; Solà, Deray & Atchuthan,
//! *A micro Lie theory for state estimation in robotics* (2018), eqs. (143)–(146).

use crate::lanes::Real;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Below this angle (rad) the closed forms switch to their Taylor series.
const SMALL_ANGLE: f64 = 1e-5;

/// The skew-symmetric matrix `v^` with `v^ u = v × u`.
#[inline]
pub fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The inverse of [`hat`]: the vector of the skew-symmetric part of `m`,
/// `vee(m) = ½ [m32 − m23, m13 − m31, m21 − m12]`. Exact for skew-symmetric input.
#[inline]
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(0.5 * (m[(2, 1)] - m[(1, 2)]), 0.5 * (m[(0, 2)] - m[(2, 0)]), 0.5 * (m[(1, 0)] - m[(0, 1)]))
}

/// Below this angle (rad) [`exp`] and [`right_jacobian_inv_mul`] use truncated series whose first
/// omitted term is below 1e-17 relative (integrator steps rotate by ~1e-3 rad, so this is the
/// hot path).
pub const SERIES_ANGLE: f64 = 0.02;

/// `|v|²` in nalgebra's order of operations (`Vector3::norm_squared`), for one value or lanes.
#[inline(always)]
pub fn norm_squared3<S: Real>(v: &[S; 3]) -> S {
    S::splat(0.0) + (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
}

/// `cos(|θ|/2)` and `sin(|θ|/2)/|θ|` by their Taylor series to `x⁶` (`x = |θ|/2`; next terms
/// ~1e-20 below [`SERIES_ANGLE`]), from `a2 = |θ|²`: [`exp`]'s hot path, for one value or lanes.
#[inline(always)]
fn exp_series<S: Real>(a2: S) -> (S, S) {
    // In Horner form with the reciprocals folded into constants: multiplications only (a chain
    // of six divisions cost about a quarter of the closed-loop simulation).
    const C: [f64; 3] = [1.0 / 2.0, 1.0 / 12.0, 1.0 / 30.0];
    const S_: [f64; 3] = [1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0];
    let one = S::splat(1.0);
    let k = |c: f64| S::splat(c);
    let x2 = k(0.25) * a2;
    let c = one - x2 * k(C[0]) * (one - x2 * k(C[1]) * (one - x2 * k(C[2])));
    let sinc = one - x2 * k(S_[0]) * (one - x2 * k(S_[1]) * (one - x2 * k(S_[2])));
    (c, k(0.5) * sinc)
}

/// [`compose`] for a rotation vector below [`SERIES_ANGLE`] (`a2 = |θ|²`), on quaternions as
/// `[i, j, k, w]`: for one value or lanes, the same operations as [`compose`].
#[inline(always)]
pub fn compose_series<S: Real>(q: &[S; 4], theta: &[S; 3], a2: S) -> [S; 4] {
    let (w, s) = exp_series(a2);
    let e = [theta[0] * s, theta[1] * s, theta[2] * s, w];
    // nalgebra's quaternion product, term by term.
    let p = [
        q[3] * e[0] + q[0] * e[3] + q[1] * e[2] - q[2] * e[1],
        q[3] * e[1] - q[0] * e[2] + q[1] * e[3] + q[2] * e[0],
        q[3] * e[2] + q[0] * e[1] - q[1] * e[0] + q[2] * e[3],
        q[3] * e[3] - q[0] * e[0] - q[1] * e[1] - q[2] * e[2],
    ];
    // |p|² as nalgebra sums four terms: (p₀² + p₂²) + (p₁² + p₃²).
    let n2 = S::splat(0.0) + ((p[0] * p[0] + p[2] * p[2]) + (p[1] * p[1] + p[3] * p[3]));
    let f = S::splat(1.5) - S::splat(0.5) * n2;
    [p[0] * f, p[1] * f, p[2] * f, p[3] * f]
}

/// [`right_jacobian_inv_mul`] for `θ` below [`SERIES_ANGLE`] (`a2 = |θ|²`): for one value or
/// lanes, the same operations.
#[inline(always)]
pub fn right_jacobian_inv_mul_series<S: Real>(theta: &[S; 3], w: &[S; 3], a2: S) -> [S; 3] {
    let tw = crate::lanes::cross(theta, w);
    let ttw = crate::lanes::cross(theta, &tw);
    // 1/a² − (1 + cos a)/(2a sin a) = 1/12 + a²/720 + a⁴/30240 + O(a⁶).
    let c = S::splat(1.0 / 12.0) + a2 * (S::splat(1.0 / 720.0) + a2 * S::splat(1.0 / 30240.0));
    let h = S::splat(0.5);
    [w[0] + h * tw[0] + c * ttw[0], w[1] + h * tw[1] + c * ttw[1], w[2] + h * tw[2] + c * ttw[2]]
}

/// True when every lane of `|θ|²` takes the series branch of the SO(3) maps.
#[inline(always)]
fn all_series(a2: crate::lanes::Lanes) -> bool {
    a2.to_array().iter().all(|&v| v < SERIES_ANGLE * SERIES_ANGLE)
}

/// [`compose`] of [`crate::lanes::LANES`] attitudes (quaternions as `[i, j, k, w]`) by their
/// rotation vectors: the series in lanes when every rotation is below [`SERIES_ANGLE`] (an
/// integrator's stages), else each lane by [`compose`]. Lane by lane bit for bit [`compose`].
#[inline(always)]
pub fn compose_lanes(
    q: &[crate::lanes::Lanes; 4],
    theta: &[crate::lanes::Lanes; 3],
) -> [crate::lanes::Lanes; 4] {
    use crate::lanes::{self, LANES};
    let a2 = norm_squared3(theta);
    if all_series(a2) {
        return compose_series(q, theta, a2);
    }
    let (q, th) = (lanes::scatter(q), lanes::scatter(theta));
    let out: [[f64; 4]; LANES] = std::array::from_fn(|l| {
        let q = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(q[l][3], q[l][0], q[l][1], q[l][2]));
        compose(&q, &th[l].into()).coords.into()
    });
    lanes::gather(|l| out[l])
}

/// [`right_jacobian_inv_mul`] of [`crate::lanes::LANES`] pairs: the series in lanes when every
/// `θ` is below [`SERIES_ANGLE`], else each lane alone. Lane by lane bit for bit.
#[inline(always)]
pub fn right_jacobian_inv_mul_lanes(
    theta: &[crate::lanes::Lanes; 3],
    w: &[crate::lanes::Lanes; 3],
) -> [crate::lanes::Lanes; 3] {
    use crate::lanes::{self, LANES};
    let a2 = norm_squared3(theta);
    if all_series(a2) {
        return right_jacobian_inv_mul_series(theta, w, a2);
    }
    let (th, w) = (lanes::scatter(theta), lanes::scatter(w));
    let out: [[f64; 3]; LANES] =
        std::array::from_fn(|l| right_jacobian_inv_mul(&th[l].into(), &w[l].into()).into());
    lanes::gather(|l| out[l])
}

/// Exponential map from a rotation vector to a unit quaternion:
/// `exp(θ) = [cos(|θ|/2), sin(|θ|/2) θ/|θ|]`.
#[inline]
pub fn exp(theta: &Vector3<f64>) -> UnitQuaternion<f64> {
    let a2 = theta.norm_squared();
    let (w, s) = if a2 < SERIES_ANGLE * SERIES_ANGLE {
        exp_series(a2)
    } else {
        let a = a2.sqrt();
        let (sn, cs) = (0.5 * a).sin_cos();
        (cs, sn / a)
    };
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, theta.x * s, theta.y * s, theta.z * s))
}

/// Logarithm map from a unit quaternion to the rotation vector of angle in `[0, π]`.
#[inline]
pub fn log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    // Pick the representative with w >= 0 so the angle is in [0, π].
    let qq = if q.w < 0.0 { UnitQuaternion::new_unchecked(-q.into_inner()) } else { *q };
    let v = qq.imag();
    let s = v.norm();
    if s < SMALL_ANGLE {
        // angle ≈ 2 s, θ ≈ 2 v (1 + s²/(6 w²)...)
        return v * (2.0 / qq.w) * (1.0 - s * s / (3.0 * qq.w * qq.w));
    }
    let angle = 2.0 * s.atan2(qq.w);
    v * (angle / s)
}

/// Exponential map to a rotation matrix (Rodrigues' formula).
#[inline]
pub fn exp_matrix(theta: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::new(*theta).into_inner()
}

/// Right Jacobian of SO(3): `exp(θ + δ) ≈ exp(θ) exp(J_r(θ) δ)`.
pub fn right_jacobian(theta: &Vector3<f64>) -> Matrix3<f64> {
    let a = theta.norm();
    let k = hat(theta);
    if a < SMALL_ANGLE {
        return Matrix3::identity() - 0.5 * k + (1.0 / 6.0) * k * k;
    }
    let a2 = a * a;
    Matrix3::identity() - ((1.0 - a.cos()) / a2) * k + ((a - a.sin()) / (a2 * a)) * k * k
}

/// Inverse of the right Jacobian: if `q(t) = q0 ⊗ exp(θ(t))` moves with body rate `w`, then
/// `θ̇ = J_r⁻¹(θ) w`. This is the `dexp⁻¹` map that makes Runge–Kutta–Munthe-Kaas integration
/// on SO(3) keep its classical order.
pub fn right_jacobian_inv(theta: &Vector3<f64>) -> Matrix3<f64> {
    let a = theta.norm();
    let k = hat(theta);
    if a < SMALL_ANGLE {
        return Matrix3::identity() + 0.5 * k + (1.0 / 12.0) * k * k;
    }
    let c = 1.0 / (a * a) - (1.0 + a.cos()) / (2.0 * a * a.sin());
    Matrix3::identity() + 0.5 * k + c * k * k
}

/// Apply `J_r⁻¹(θ)` to `w` without forming the matrix (hot path of the integrator).
#[inline]
pub fn right_jacobian_inv_mul(theta: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    let a2 = theta.norm_squared();
    if a2 < SERIES_ANGLE * SERIES_ANGLE {
        return right_jacobian_inv_mul_series(&(*theta).into(), &(*w).into(), a2).into();
    }
    let tw = theta.cross(w);
    let ttw = theta.cross(&tw);
    let a = a2.sqrt();
    let (sn, cs) = a.sin_cos();
    let c = 1.0 / a2 - (1.0 + cs) / (2.0 * a * sn);
    w + 0.5 * tw + c * ttw
}

/// Integrate a constant body rate over `h` seconds: `q ⊗ exp(w_b h)`; see [`compose`].
#[inline]
pub fn integrate_body_rate(q_wb: &UnitQuaternion<f64>, w_b: &Vector3<f64>, h: f64) -> UnitQuaternion<f64> {
    compose(q_wb, &(w_b * h))
}

/// `q ⊗ exp(θ)`: the attitude reached by the body-frame rotation vector `θ`.
///
/// The product of two unit quaternions is a unit quaternion; in floating point it drifts by
/// ~1e-16 per product, which over 10⁶ steps would grow to ~1e-13. That round-off is removed by
/// one Newton step of `1/√(|q|²)` about 1, `q ← q (3 − |q|²)/2`, exact to O(ε²) for
/// `|q|² = 1 + ε` and free of square roots and divisions. This removes round-off only; the
/// integration scheme itself never leaves the group.
#[inline]
pub fn compose(q: &UnitQuaternion<f64>, theta: &Vector3<f64>) -> UnitQuaternion<f64> {
    let a2 = theta.norm_squared();
    if a2 < SERIES_ANGLE * SERIES_ANGLE {
        let c = compose_series(&q.coords.into(), &(*theta).into(), a2);
        return UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(c[3], c[0], c[1], c[2]));
    }
    let p = q.quaternion() * exp(theta).quaternion();
    let n2 = p.norm_squared();
    UnitQuaternion::new_unchecked(p * (1.5 - 0.5 * n2))
}

/// Geodesic angle (rad, in `[0, π]`) between two attitudes.
#[inline]
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    log(&(a.inverse() * b)).norm()
}

/// Tilt angle (rad) of the body z axis from the world z axis.
#[inline]
pub fn tilt(q_wb: &UnitQuaternion<f64>) -> f64 {
    let z = q_wb * Vector3::z();
    z.z.clamp(-1.0, 1.0).acos()
}

/// Heading (rad) of an attitude in the convention of the geometric controllers' desired
/// attitude (Lee et al. 2010; `Se3Controller::desired_rotation` in `hitch-control`): the
/// heading `ψ` whose direction `(cos ψ, sin ψ, 0)`, projected onto the plane normal to the body
/// z axis, is the body x axis. It equals the ZYX yaw in level flight and differs from it when
/// tilted (by up to ~10° at 45° of tilt), so a controller that holds this heading must read
/// it back with this function, not with the Euler yaw. Undefined when the body y axis is
/// vertical; the Euler yaw is returned then.
pub fn heading(q_wb: &UnitQuaternion<f64>) -> f64 {
    // b1c ⟂ b2 and horizontal: b1c ∝ b2 × e_z = (b2_y, −b2_x, 0).
    let b2 = q_wb * Vector3::y();
    if b2.x.hypot(b2.y) < 1e-9 {
        let x = q_wb * Vector3::x();
        return x.y.atan2(x.x);
    }
    (-b2.x).atan2(b2.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn the_series_forms_are_the_nalgebra_expressions_bit_for_bit() {
        // What `compose` and `right_jacobian_inv_mul` computed before their series branches were
        // written over `Real` (for lanes): the quaternion product of nalgebra, its norm, and the
        // vector expression.
        let q = UnitQuaternion::from_euler_angles(0.4, -1.2, 2.5);
        for k in 0..200 {
            let a = 0.019 * (k as f64 / 200.0);
            let th = Vector3::new(a * (k as f64).sin(), -a * 0.6, a * 0.3 * (k as f64).cos());
            let w = Vector3::new(1.3, -0.7, 2.9 - k as f64 * 0.01);
            if th.norm_squared() >= SERIES_ANGLE * SERIES_ANGLE {
                continue;
            }
            let p = q.quaternion() * exp(&th).quaternion();
            let old = p * (1.5 - 0.5 * p.norm_squared());
            assert_eq!(
                compose(&q, &th).coords.map(f64::to_bits),
                old.coords.map(f64::to_bits),
                "compose {k}"
            );
            let (tw, c) = (
                th.cross(&w),
                1.0 / 12.0 + th.norm_squared() * (1.0 / 720.0 + th.norm_squared() * (1.0 / 30240.0)),
            );
            let old = w + 0.5 * tw + c * th.cross(&tw);
            assert_eq!(right_jacobian_inv_mul(&th, &w).map(f64::to_bits), old.map(f64::to_bits), "J⁻¹ {k}");
        }
    }

    #[test]
    fn heading_inverts_the_projected_heading_construction() {
        // The desired-attitude construction: b3 given, b2 = b3 × (cos ψ, sin ψ, 0) normalised,
        // b1 = b2 × b3.
        for (k, psi) in [-3.0f64, -1.2, 0.0, 0.4, 2.9].iter().enumerate() {
            let b3 = Vector3::new(0.6 * (k as f64).sin(), -0.5 + 0.2 * k as f64, 0.8).normalize();
            let b2 = b3.cross(&Vector3::new(psi.cos(), psi.sin(), 0.0)).normalize();
            let r = Matrix3::from_columns(&[b2.cross(&b3), b2, b3]);
            let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
            assert_relative_eq!(heading(&q), *psi, epsilon = 1e-12);
        }
        // Level: the Euler yaw. Tilted 45° about a diagonal: they differ.
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7);
        assert_relative_eq!(heading(&q), 0.7, epsilon = 1e-12);
        let tilted = UnitQuaternion::from_scaled_axis(Vector3::new(1.0, 1.0, 0.0).normalize() * 0.785) * q;
        let x = tilted * Vector3::x();
        assert!((heading(&tilted) - x.y.atan2(x.x)).abs() > 0.05);
    }

    fn samples() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(0.3, -0.2, 0.9),
            Vector3::new(1e-7, 2e-7, -3e-8),
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(-2.0, 1.0, 0.5),
            Vector3::new(0.0, 3.1, 0.0),
            Vector3::new(0.011, -0.012, 0.003),
            Vector3::new(0.0199, 0.0, 0.0),
            Vector3::new(0.0201, 0.0, 0.0),
        ]
    }

    #[test]
    fn hat_vee_roundtrip_and_cross_product() {
        let v = Vector3::new(1.0, -2.0, 3.0);
        let u = Vector3::new(0.5, 0.25, -1.0);
        assert_relative_eq!(vee(&hat(&v)), v);
        assert_relative_eq!(hat(&v) * u, v.cross(&u));
        assert_relative_eq!(hat(&v).transpose(), -hat(&v));
    }

    #[test]
    fn exp_log_roundtrip() {
        for th in samples() {
            assert_relative_eq!(log(&exp(&th)), th, epsilon = 1e-12);
            // exp agrees with Rodrigues' formula.
            assert_relative_eq!(exp(&th).to_rotation_matrix().into_inner(), exp_matrix(&th), epsilon = 1e-12);
        }
        // log of q and -q are the same rotation vector.
        let q = exp(&Vector3::new(0.4, 0.1, -0.3));
        let mq = UnitQuaternion::new_unchecked(-q.into_inner());
        assert_relative_eq!(log(&q), log(&mq), epsilon = 1e-14);
    }

    #[test]
    fn series_branches_agree_with_closed_forms() {
        // Either side of the series threshold, against nalgebra's closed-form exp and the
        // closed-form J_r⁻¹ coefficient evaluated in extended form.
        for a in [1e-4, 5e-3, 0.0199, 0.0201] {
            let th = Vector3::new(a * 0.6, -a * 0.8, 0.0);
            let q = exp(&th);
            let q_ref = UnitQuaternion::from_scaled_axis(th);
            assert!((q.coords - q_ref.coords).norm() < 1e-16, "exp at {a}");
            let w = Vector3::new(0.3, 0.1, -2.0);
            let c = 1.0 / (a * a) - (1.0 + a.cos()) / (2.0 * a * a.sin());
            let want = w + 0.5 * th.cross(&w) + c * th.cross(&th.cross(&w));
            // The closed form loses ~1e-9 to cancellation at these angles; the series does not.
            assert_relative_eq!(right_jacobian_inv_mul(&th, &w), want, epsilon = 1e-8);
        }
    }

    #[test]
    fn exp_is_matrix_exponential_of_hat() {
        // Compare with a truncated power series of the matrix exponential.
        let th = Vector3::new(0.3, -0.5, 0.2);
        let k = hat(&th);
        let mut term = Matrix3::identity();
        let mut sum = Matrix3::identity();
        for n in 1..30 {
            term = term * k / n as f64;
            sum += term;
        }
        assert_relative_eq!(sum, exp_matrix(&th), epsilon = 1e-14);
    }

    #[test]
    fn right_jacobian_first_order_property_and_inverse() {
        for th in samples() {
            let jr = right_jacobian(&th);
            let jri = right_jacobian_inv(&th);
            assert_relative_eq!(jr * jri, Matrix3::identity(), epsilon = 1e-9);
            let w = Vector3::new(0.2, -0.7, 0.4);
            assert_relative_eq!(right_jacobian_inv_mul(&th, &w), jri * w, epsilon = 1e-12);
            // exp(θ + εδ) ≈ exp(θ) exp(ε J_r δ) to second order in ε.
            let d = Vector3::new(0.1, 0.3, -0.2);
            let eps = 1e-6;
            let lhs = exp(&(th + d * eps));
            let rhs = exp(&th) * exp(&(jr * d * eps));
            assert!(angle_between(&lhs, &rhs) < 1e-11);
        }
    }

    #[test]
    fn body_rate_integration_stays_unit_and_composes() {
        let mut q = UnitQuaternion::identity();
        let w = Vector3::new(0.0, 0.0, 1.0);
        for _ in 0..1000 {
            q = integrate_body_rate(&q, &w, 1e-3);
        }
        assert_relative_eq!(q.norm(), 1.0, epsilon = 1e-14);
        assert_relative_eq!(q.angle(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(tilt(&q), 0.0, epsilon = 1e-12);
    }
}
