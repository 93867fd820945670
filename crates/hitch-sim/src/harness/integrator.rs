//! Fixed-step integration schemes the harness can use.

use hitch_core::integrate::{rk4_step, semi_implicit_euler_step};
use hitch_core::lanes::{BatchPlant, LANES};
use hitch_core::{Actuation, Environment};
use hitch_core::{Manifold, SecondOrderState};

/// A fixed-step integration scheme usable by the harness.
pub trait Integrator<X: Manifold> {
    /// One step of `h` from `(t, x)` along `f`.
    fn step<F: FnMut(f64, &X) -> X::Tangent>(t: f64, x: &X, h: f64, f: F) -> X;
    /// One step of a batch of plants ([`BatchPlant`]), each lane bit for bit [`Integrator::step`]
    /// of its plant alone; `None` when the scheme has no batched form or the plants decline.
    /// The default has none.
    fn step_lanes<P: BatchPlant<State = X>>(
        batch: &P::Batch,
        plants: [&P; LANES],
        t: f64,
        xs: &[X; LANES],
        h: f64,
        us: [&Actuation; LANES],
        envs: [&Environment; LANES],
    ) -> Option<[X; LANES]> {
        let _ = (batch, plants, t, xs, h, us, envs);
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
    fn step_lanes<P: BatchPlant<State = X>>(
        batch: &P::Batch,
        plants: [&P; LANES],
        t: f64,
        xs: &[X; LANES],
        h: f64,
        us: [&Actuation; LANES],
        envs: [&Environment; LANES],
    ) -> Option<[X; LANES]> {
        P::rk4_step_lanes(batch, plants, t, xs, h, us, envs)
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
