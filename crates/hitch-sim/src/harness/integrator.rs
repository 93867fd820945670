//! Fixed-step integration schemes the harness can use.

use hitch_core::integrate::{rk4_step, rk4_step_lanes, semi_implicit_euler_step};
use hitch_core::{Manifold, SecondOrderState};

/// A fixed-step integration scheme usable by the harness.
pub trait Integrator<X: Manifold> {
    /// One step of `h` from `(t, x)` along `f`.
    fn step<F: FnMut(f64, &X) -> X::Tangent>(t: f64, x: &X, h: f64, f: F) -> X;
    /// One step of `L` states at once along a batched field, each lane bit for bit
    /// [`Integrator::step`] of its state alone when the field is lane-exact; `None` when the
    /// scheme has no batched form or the field declines. The default has none.
    fn step_lanes<F, const L: usize>(t: f64, xs: &[X; L], h: f64, f: F) -> Option<[X; L]>
    where
        F: FnMut(f64, &[X; L]) -> Option<[X::Tangent; L]>,
    {
        let _ = (t, xs, h, f);
        None
    }
}

/// RK4 (Munthe-Kaas), the default: 4th order on the manifold.
#[derive(Debug, Clone, Copy, Default)]
pub struct Rk4;
impl<X: Manifold> Integrator<X> for Rk4 {
    #[inline]
    fn step<F: FnMut(f64, &X) -> X::Tangent>(t: f64, x: &X, h: f64, f: F) -> X {
        rk4_step(t, x, h, f)
    }
    #[inline]
    fn step_lanes<F, const L: usize>(t: f64, xs: &[X; L], h: f64, f: F) -> Option<[X; L]>
    where
        F: FnMut(f64, &[X; L]) -> Option<[X::Tangent; L]>,
    {
        rk4_step_lanes(t, xs, h, f)
    }
}

/// Semi-implicit Euler, for comparison (needs a [`SecondOrderState`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct SemiImplicitEuler;
impl<X: SecondOrderState> Integrator<X> for SemiImplicitEuler {
    #[inline]
    fn step<F: FnMut(f64, &X) -> X::Tangent>(t: f64, x: &X, h: f64, f: F) -> X {
        semi_implicit_euler_step(t, x, h, f)
    }
}
