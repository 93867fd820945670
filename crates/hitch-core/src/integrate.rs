//! Fixed-step integrators on manifolds: RK4 (Runge–Kutta–Munthe-Kaas) and semi-implicit Euler.
//!
//! Both take the vector field as a closure `f(t, x) -> ẋ` so they serve any [`crate::Plant`]
//! (with actuation and environment held over the step, the zero-order hold of the harness).
//! RK4 is the default everywhere; semi-implicit (symplectic) Euler — velocities first, then
//! positions with the new velocities, first order — is kept for comparison.

use crate::manifold::{Manifold, SecondOrderState, TangentVector};

/// One RK4 step of `h` seconds from `(t, x)`.
///
/// Stages (Munthe-Kaas): `δ₁ = 0`, `k₁ = f(x)`; `δ₂ = h/2 k₁`, `k₂ = dexp⁻¹(δ₂, f(x ⊕ δ₂))`;
/// `δ₃ = h/2 k₂`, `k₃ = …`; `δ₄ = h k₃`, `k₄ = …`; `x₁ = x ⊕ h/6 (k₁ + 2k₂ + 2k₃ + k₄)`.
pub fn rk4_step<X, F>(t: f64, x: &X, h: f64, mut f: F) -> X
where
    X: Manifold,
    F: FnMut(f64, &X) -> X::Tangent,
{
    let k1 = f(t, x);
    let d2 = k1.scaled(0.5 * h);
    let k2 = x.dexp_inv(&d2, &f(t + 0.5 * h, &x.retract(&d2)));
    let d3 = k2.scaled(0.5 * h);
    let k3 = x.dexp_inv(&d3, &f(t + 0.5 * h, &x.retract(&d3)));
    let d4 = k3.scaled(h);
    let k4 = x.dexp_inv(&d4, &f(t + h, &x.retract(&d4)));
    let mut sum = k1;
    sum.axpy(2.0, &k2);
    sum.axpy(2.0, &k3);
    sum.axpy(1.0, &k4);
    x.retract(&sum.scaled(h / 6.0))
}

/// [`rk4_step`] for `L` states at once, with a vector field that evaluates all of them together
/// (a batched plant, [`crate::lanes`]). Lane `l`'s stages, maps and sums are [`rk4_step`]'s
/// for `xs[l]` alone, operation for operation, so when `f` is lane-exact so is the step. `None`
/// when `f` declines (an actuation its batch cannot take); `f` decides at the first stage.
pub fn rk4_step_lanes<X, F, const L: usize>(t: f64, xs: &[X; L], h: f64, mut f: F) -> Option<[X; L]>
where
    X: Manifold,
    F: FnMut(f64, &[X; L]) -> Option<[X::Tangent; L]>,
{
    let stage = |k: &[X::Tangent; L], a: f64| -> ([X::Tangent; L], [X; L]) {
        let d: [X::Tangent; L] = std::array::from_fn(|l| k[l].scaled(a));
        let x = std::array::from_fn(|l| xs[l].retract(&d[l]));
        (d, x)
    };
    let back = |d: &[X::Tangent; L], v: [X::Tangent; L]| -> [X::Tangent; L] {
        std::array::from_fn(|l| xs[l].dexp_inv(&d[l], &v[l]))
    };
    let k1 = f(t, xs)?;
    let (d2, x2) = stage(&k1, 0.5 * h);
    let k2 = back(&d2, f(t + 0.5 * h, &x2)?);
    let (d3, x3) = stage(&k2, 0.5 * h);
    let k3 = back(&d3, f(t + 0.5 * h, &x3)?);
    let (d4, x4) = stage(&k3, h);
    let k4 = back(&d4, f(t + h, &x4)?);
    Some(std::array::from_fn(|l| {
        let mut sum = k1[l].clone();
        sum.axpy(2.0, &k2[l]);
        sum.axpy(2.0, &k3[l]);
        sum.axpy(1.0, &k4[l]);
        xs[l].retract(&sum.scaled(h / 6.0))
    }))
}

/// One semi-implicit Euler step: `x' = x ⊕ h·dyn(f(x))`, then `x₁ = x' ⊕ h·kin(f(x'))`.
pub fn semi_implicit_euler_step<X, F>(t: f64, x: &X, h: f64, mut f: F) -> X
where
    X: SecondOrderState,
    F: FnMut(f64, &X) -> X::Tangent,
{
    let k = f(t, x);
    let x_half = x.retract(&X::dynamic_part(&k).scaled(h));
    let k2 = f(t + h, &x_half);
    x_half.retract(&X::kinematic_part(&k2).scaled(h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn rk4_is_fourth_order_on_linear_ode() {
        // ẋ = -x, x(0) = 1 → e^{-1} at t = 1. Halving h must cut the error ~16×.
        let err = |n: usize| {
            let h = 1.0 / n as f64;
            let mut x = nalgebra::Vector1::new(1.0);
            for i in 0..n {
                x = rk4_step(i as f64 * h, &x, h, |_, x| -x);
            }
            (x[0] - (-1.0f64).exp()).abs()
        };
        let ratio = err(20) / err(40);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }

    #[test]
    fn rk4_integrates_a_product_state_factor_by_factor() {
        // ż = −z on the 2-vector factor of (rigid body, cable direction, 2-vector) only: RK4
        // gives e^{−1} to 1e-9 at h = 0.01, and the other factors stay as they were.
        use crate::{RigidBodyState, S2};
        use nalgebra::Vector3;
        let x = (RigidBodyState::default(), S2::new(Vector3::x()).unwrap(), Vector2::new(1.0, 0.0));
        let mut s = x;
        for i in 0..100 {
            s = rk4_step(i as f64 * 0.01, &s, 0.01, |_, s| {
                (nalgebra::SVector::<f64, 12>::zeros(), Vector3::zeros(), -s.2)
            });
        }
        assert!((s.2[0] - (-1.0f64).exp()).abs() < 1e-9);
        assert!(s.is_finite());
    }

    #[test]
    fn rk4_in_lanes_is_rk4_lane_by_lane_bit_for_bit() {
        // A nonlinear field on SO(3) × R³ (a spinning, tumbling body with a position-dependent
        // force), evaluated per lane inside the batched step.
        use crate::RigidBodyState;
        use nalgebra::{UnitQuaternion, Vector3};
        let field = |t: f64, s: &RigidBodyState| {
            let a = Vector3::new(-s.p_w.x.sin(), t.cos(), -s.v_w.z * s.v_w.z.abs());
            let dw = s.w_b.cross(&Vector3::new(0.3, -0.2, 0.1)) + Vector3::new(0.0, 0.0, t);
            RigidBodyState::tangent(&s.v_w, &a, &s.w_b, &dw)
        };
        let xs: [RigidBodyState; 3] = std::array::from_fn(|l| RigidBodyState {
            p_w: Vector3::new(l as f64, 1.0, -0.5),
            v_w: Vector3::new(0.2, -(l as f64), 3.0),
            q_wb: UnitQuaternion::from_euler_angles(0.1 * l as f64, -0.4, 2.0),
            w_b: Vector3::new(1.0, -2.0, 0.5 * l as f64),
        });
        let h = 0.01;
        let batched =
            rk4_step_lanes(0.3, &xs, h, |t, s| Some(std::array::from_fn(|l| field(t, &s[l])))).unwrap();
        for (l, x) in xs.iter().enumerate() {
            assert_eq!(batched[l], rk4_step(0.3, x, h, field), "lane {l}");
        }
        assert!(rk4_step_lanes(0.3, &xs, h, |_, _| None::<[crate::RigidBodyTangent; 3]>).is_none());
    }

    #[test]
    fn rk4_harmonic_oscillator_energy() {
        // ẍ = -x over one period with h = 1e-3: energy error of RK4 is O(h⁴ T).
        let mut x = Vector2::new(1.0, 0.0);
        let h = 1e-3;
        let n = (2.0 * std::f64::consts::PI / h) as usize;
        for i in 0..n {
            x = rk4_step(i as f64 * h, &x, h, |_, x| Vector2::new(x[1], -x[0]));
        }
        let e = 0.5 * (x[0] * x[0] + x[1] * x[1]);
        assert!((e - 0.5).abs() < 1e-12, "energy {e}");
    }
}
