//! The unit sphere S²: a cable or link direction as a state.
//!
//! A direction `q ∈ S²` moves by rotations: its kinematics is `q̇ = ω × q` with `ω` the angular
//! velocity of the direction (world frame; only the part orthogonal to `q` moves it). S² is
//! treated as a homogeneous space of SO(3) acted on from the left, the setting in which the
//! Runge–Kutta–Munthe-Kaas scheme keeps its classical order (Munthe-Kaas, *Applied Numerical
//! Mathematics* 29, 1999, §3):
//!
//! ```text
//! q ⊕ δ       = Exp(δ) q                      retract: rotate q by the world rotation vector δ
//! dexp⁻¹(δ, ω) = J_l⁻¹(δ) ω = J_r⁻¹(−δ) ω      so that q(t) = Exp(δ(t)) q₀ with δ̇ = dexp⁻¹(δ, ω)
//! ```
//!
//! The tangent is the 3-vector `ω` (not a 2-D chart): a component of `ω` along `q` rotates `q`
//! about itself and leaves it unchanged, so a vector field may return any `ω` with the right
//! orthogonal part. The spherical-pendulum tests show 4th-order convergence and conservation of
//! energy and vertical angular momentum.

use crate::error::ParamError;
use crate::manifold::Manifold;
use crate::so3;
use nalgebra::{Unit, Vector3};

/// A unit vector: a point on the sphere S² (a cable or link direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct S2(Unit<Vector3<f64>>);

impl S2 {
    /// The direction of `v`; an error when `v` is zero or not finite.
    pub fn new(v: Vector3<f64>) -> Result<Self, ParamError> {
        let n = v.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(ParamError::new("direction", format!("{v:?}"), "a finite non-zero vector"));
        }
        Ok(Self(Unit::new_unchecked(v / n)))
    }

    /// From a vector already of unit length (not checked beyond a debug assertion).
    pub fn from_unit(u: Unit<Vector3<f64>>) -> Self {
        Self(u)
    }

    /// Straight down, `−e₃` (a load hanging at rest).
    pub fn down() -> Self {
        Self(Unit::new_unchecked(-Vector3::z()))
    }

    /// The unit vector.
    #[inline]
    pub fn dir(&self) -> Unit<Vector3<f64>> {
        self.0
    }

    /// The unit vector as a plain vector.
    #[inline]
    pub fn vec(&self) -> Vector3<f64> {
        self.0.into_inner()
    }

    /// Angle from `other` (rad, in `[0, π]`).
    pub fn angle_to(&self, other: &S2) -> f64 {
        let c = self.vec().cross(&other.vec()).norm();
        c.atan2(self.vec().dot(&other.vec()))
    }

    /// Project `v` on the tangent plane at `self`: `(I − q qᵀ) v`.
    #[inline]
    pub fn project(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let q = self.vec();
        v - q * q.dot(v)
    }
}

impl Manifold for S2 {
    type Tangent = Vector3<f64>;

    #[inline]
    fn retract(&self, delta: &Vector3<f64>) -> Self {
        let r = so3::exp(delta);
        // A rotation keeps the length; one Newton step of 1/√(|v|²) removes the ~1e-16 round-off
        // per step so it cannot accumulate (no effect on the scheme itself).
        let v = r * self.vec();
        let n2 = v.norm_squared();
        Self(Unit::new_unchecked(v * (1.5 - 0.5 * n2)))
    }

    #[inline]
    fn dexp_inv(&self, delta: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        so3::right_jacobian_inv_mul(&(-delta), v)
    }

    #[inline]
    fn is_finite(&self) -> bool {
        self.0.iter().all(|c| c.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::rk4_step;
    use nalgebra::SVector;

    const G: f64 = 9.80665;

    /// Spherical pendulum of length `l`: direction `q` from the pivot to the bob and angular
    /// velocity `ω ⊥ q`. Newton on the bob `l(ω̇ × q + ω × (ω × q)) = −g e₃ − (T/m) q`, crossed
    /// with `q`, gives `ω̇ = −(g/l) q × e₃` (which keeps `q·ω = 0`).
    type Pendulum = (S2, SVector<f64, 3>);
    type PendulumRate = (Vector3<f64>, SVector<f64, 3>);

    fn pendulum(l: f64) -> impl Fn(f64, &Pendulum) -> PendulumRate {
        move |_, (q, w)| (*w, -(G / l) * q.vec().cross(&Vector3::z()))
    }

    /// The conical pendulum: the bob circles at a fixed angle `θ` from the downward vertical with
    /// `Ω² = g / (l cos θ)`, a closed-form solution of the spherical pendulum.
    fn conical(l: f64, theta: f64, t: f64) -> (S2, SVector<f64, 3>, f64) {
        let om = (G / (l * theta.cos())).sqrt();
        let (s, c) = theta.sin_cos();
        let q = Vector3::new(s * (om * t).cos(), s * (om * t).sin(), -c);
        // ω = Ω e₃ moves q correctly; its part along q is removed so ω ⊥ q.
        let w = Vector3::new(0.0, 0.0, om);
        let w = w - q * q.dot(&w);
        (S2::new(q).unwrap(), w, om)
    }

    fn conical_error(n: usize) -> f64 {
        let (l, theta) = (0.8, 0.6);
        let (q0, w0, om) = conical(l, theta, 0.0);
        let t_end = 2.0 * std::f64::consts::PI / om;
        let h = t_end / n as f64;
        let f = pendulum(l);
        let mut x = (q0, w0);
        for i in 0..n {
            x = rk4_step(i as f64 * h, &x, h, &f);
        }
        let (q_exact, _, _) = conical(l, theta, t_end);
        x.0.angle_to(&q_exact)
    }

    #[test]
    fn rk4_is_fourth_order_on_the_sphere_conical_pendulum() {
        // One revolution of the conical pendulum: halving h must cut the error by 2⁴ = 16.
        let (e1, e2, e3) = (conical_error(50), conical_error(100), conical_error(200));
        let (r1, r2) = (e1 / e2, e2 / e3);
        assert!(
            (r1 - 16.0).abs() < 2.0 && (r2 - 16.0).abs() < 2.0,
            "ratios {r1} {r2} ({e1:e} {e2:e} {e3:e})"
        );
        assert!(e3 < 1e-6, "error {e3:e}");
    }

    #[test]
    fn spherical_pendulum_conserves_energy_and_vertical_momentum() {
        // A general (non-conical) swing for 10 s at 1 ms: E = ½ l² |ω|² + g l q_z per unit mass and
        // L_z = l² (q × (ω × q))_z are invariants; RK4's drift is O(h⁴).
        let l = 1.0;
        let q0 = S2::new(Vector3::new(0.7, 0.0, -0.7)).unwrap();
        let w0 = q0.project(&Vector3::new(0.3, 1.1, 0.4));
        let energy = |q: &S2, w: &SVector<f64, 3>| 0.5 * l * l * w.norm_squared() + G * l * q.vec().z;
        let lz = |q: &S2, w: &SVector<f64, 3>| (l * l * q.vec().cross(&w.cross(&q.vec()))).z;
        let (e0, l0) = (energy(&q0, &w0), lz(&q0, &w0));
        let f = pendulum(l);
        let mut x = (q0, w0);
        let h = 1e-3;
        for i in 0..10_000 {
            x = rk4_step(i as f64 * h, &x, h, &f);
        }
        let de = (energy(&x.0, &x.1) - e0).abs() / e0.abs();
        let dl = (lz(&x.0, &x.1) - l0).abs() / l0.abs();
        assert!(de < 1e-10 && dl < 1e-10, "energy drift {de:e}, L_z drift {dl:e}");
        assert!((x.0.vec().norm() - 1.0).abs() < 1e-15);
        assert!(x.0.vec().dot(&x.1).abs() < 1e-10, "q·ω = {}", x.0.vec().dot(&x.1));
    }

    #[test]
    fn zero_vector_is_not_a_direction() {
        let e = S2::new(Vector3::zeros()).unwrap_err();
        assert_eq!(e.field, "direction");
    }
}
