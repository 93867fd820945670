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

/// Product states and their tangents, written as tuples: `(RigidBodyState, S2, SVector<f64, 2>)`
/// is a state whose tangent is `(RigidBodyTangent, Vector3<f64>, SVector<f64, 2>)`. Every map
/// acts component by component, so the Munthe-Kaas RK4 keeps its order on each factor.
macro_rules! product_manifold {
    ($($name:ident $idx:tt),+) => {
        impl<$($name: TangentVector),+> TangentVector for ($($name,)+) {
            #[inline]
            fn axpy(&mut self, a: f64, other: &Self) {
                $( self.$idx.axpy(a, &other.$idx); )+
            }
            #[inline]
            fn scaled(&self, a: f64) -> Self {
                ($( self.$idx.scaled(a), )+)
            }
            #[inline]
            fn is_finite(&self) -> bool {
                true $( && self.$idx.is_finite() )+
            }
        }

        impl<$($name: Manifold),+> Manifold for ($($name,)+) {
            type Tangent = ($($name::Tangent,)+);
            #[inline]
            fn retract(&self, d: &Self::Tangent) -> Self {
                ($( self.$idx.retract(&d.$idx), )+)
            }
            #[inline]
            fn dexp_inv(&self, delta: &Self::Tangent, v: &Self::Tangent) -> Self::Tangent {
                ($( self.$idx.dexp_inv(&delta.$idx, &v.$idx), )+)
            }
            #[inline]
            fn is_finite(&self) -> bool {
                true $( && self.$idx.is_finite() )+
            }
        }
    };
}

product_manifold!(A 0, B 1);
product_manifold!(A 0, B 1, C 2);
product_manifold!(A 0, B 1, C 2, D 3);
product_manifold!(A 0, B 1, C 2, D 3, E 4);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RigidBodyState, S2};
    use nalgebra::{Vector2, Vector3};

    #[test]
    fn tuple_state_retracts_component_by_component() {
        // (rigid body, cable direction, 2-vector): every factor moves as it would alone.
        let x = (RigidBodyState::default(), S2::new(Vector3::x()).unwrap(), Vector2::new(1.0, 0.0));
        let mut d =
            (nalgebra::SVector::<f64, 12>::zeros(), Vector3::new(0.0, 0.0, 0.5), Vector2::new(0.0, 1.0));
        d.0[0] = 2.0;
        let y = x.retract(&d);
        assert_eq!(y.0.p_w.x, 2.0);
        assert!((y.1.dir().into_inner() - Vector3::new(0.5f64.cos(), 0.5f64.sin(), 0.0)).norm() < 1e-15);
        assert_eq!(y.2, Vector2::new(1.0, 1.0));
    }
}
