//! States that live on manifolds, and the tangent vectors that move them.
//!
//! A plant's state is a product of vector spaces, SO(3) and (later) S² cable directions. One
//! integrator serves all of them through [`Manifold`]: a state is moved only by
//! [`Manifold::retract`] (`x ⊕ δ`), so invariants such as a unit quaternion hold by construction,
//! never by renormalising afterwards.

use nalgebra::SVector;

/// A tangent vector: the plant's derivative and the increments the integrator combines.
///
/// Implemented for fixed-size `nalgebra` vectors; a plant with a plain vector state can use
/// `SVector<f64, N>` for both state and tangent.
pub trait TangentVector: Clone {
    /// `self ← self + a·other`.
    fn axpy(&mut self, a: f64, other: &Self);
    /// `self·a`, returned.
    fn scaled(&self, a: f64) -> Self;
    /// True when every component is finite (used by divergence detection).
    fn is_finite(&self) -> bool;
}

impl<const N: usize> TangentVector for SVector<f64, N> {
    #[inline]
    fn axpy(&mut self, a: f64, other: &Self) {
        *self += other * a;
    }
    #[inline]
    fn scaled(&self, a: f64) -> Self {
        self * a
    }
    #[inline]
    fn is_finite(&self) -> bool {
        self.iter().all(|v| v.is_finite())
    }
}

/// A state that is moved along tangent vectors.
///
/// The integrators use the Runge–Kutta–Munthe-Kaas construction (Munthe-Kaas, *BIT* 38, 1998):
/// every stage is written as `x₀ ⊕ δ` from the step's base point, and the velocity `v` found at
/// `x₀ ⊕ δ` is mapped back to the base point's chart by [`Manifold::dexp_inv`]. For a vector space
/// both maps are trivial and the scheme is classical RK4; for SO(3) with body rates,
/// `dexp_inv` is the inverse right Jacobian, which keeps the 4th order on the group.
pub trait Manifold: Clone {
    /// The tangent (velocity / increment) type.
    type Tangent: TangentVector;

    /// `x ⊕ δ`: the state reached from `self` by the increment `delta`.
    fn retract(&self, delta: &Self::Tangent) -> Self;

    /// Map a velocity `v` observed at `self ⊕ delta` to the rate of change of `delta` in the chart
    /// centred at `self`. The default (identity) is exact for vector-space components.
    #[inline]
    fn dexp_inv(&self, delta: &Self::Tangent, v: &Self::Tangent) -> Self::Tangent {
        let _ = delta;
        v.clone()
    }

    /// True when every component of the state is finite.
    fn is_finite(&self) -> bool;
}

impl<const N: usize> Manifold for SVector<f64, N> {
    type Tangent = SVector<f64, N>;
    #[inline]
    fn retract(&self, delta: &Self::Tangent) -> Self {
        self + delta
    }
    #[inline]
    fn is_finite(&self) -> bool {
        self.iter().all(|v| v.is_finite())
    }
}

/// A state whose tangent splits into a kinematic part (positions, attitude: driven by the
/// velocities) and a dynamic part (velocities, rates, actuator states: driven by forces), as the
/// semi-implicit (symplectic) Euler scheme needs.
pub trait SecondOrderState: Manifold {
    /// Keep only the kinematic components of a tangent (zero the rest).
    fn kinematic_part(delta: &Self::Tangent) -> Self::Tangent;
    /// Keep only the dynamic components of a tangent (zero the rest).
    fn dynamic_part(delta: &Self::Tangent) -> Self::Tangent;
}
