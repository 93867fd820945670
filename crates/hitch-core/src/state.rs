//! The rigid-body state every controller understands.

use crate::manifold::{Manifold, SecondOrderState};
use crate::so3;
use nalgebra::{SVector, UnitQuaternion, Vector3};

/// Tangent of [`RigidBodyState`]: `[ṗ_w (3), v̇_w (3), w_b (3, attitude rate in body), ẇ_b (3)]`.
pub type RigidBodyTangent = SVector<f64, 12>;

/// Position, velocity, attitude and body rate of a rigid body.
///
/// ENU world frame, FLU body frame: `q_wb` rotates body vectors into the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBodyState {
    /// Position of the centre of mass in the world frame (m).
    pub p_w: Vector3<f64>,
    /// Velocity of the centre of mass in the world frame (m/s).
    pub v_w: Vector3<f64>,
    /// Attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
    /// Angular velocity in the body frame (rad/s).
    pub w_b: Vector3<f64>,
}

impl Default for RigidBodyState {
    fn default() -> Self {
        Self::at_rest(Vector3::zeros())
    }
}

impl RigidBodyState {
    /// At rest at `p_w`, level, facing +x (east).
    pub fn at_rest(p_w: Vector3<f64>) -> Self {
        Self { p_w, v_w: Vector3::zeros(), q_wb: UnitQuaternion::identity(), w_b: Vector3::zeros() }
    }

    /// Yaw angle (rad) of the body x axis projected on the horizontal plane.
    pub fn yaw(&self) -> f64 {
        let x = self.q_wb * Vector3::x();
        x.y.atan2(x.x)
    }

    /// Pack a tangent from its four parts.
    #[inline]
    pub fn tangent(
        dp: &Vector3<f64>,
        dv: &Vector3<f64>,
        dth: &Vector3<f64>,
        dw: &Vector3<f64>,
    ) -> RigidBodyTangent {
        let mut t = RigidBodyTangent::zeros();
        t.fixed_rows_mut::<3>(0).copy_from(dp);
        t.fixed_rows_mut::<3>(3).copy_from(dv);
        t.fixed_rows_mut::<3>(6).copy_from(dth);
        t.fixed_rows_mut::<3>(9).copy_from(dw);
        t
    }
}

/// Retract a rigid body by the first 12 components of `d` (offset `o`): used by composite states.
#[inline]
pub fn retract_rigid_body<const N: usize>(
    x: &RigidBodyState,
    d: &SVector<f64, N>,
    o: usize,
) -> RigidBodyState {
    let v3 = |i: usize| Vector3::new(d[o + i], d[o + i + 1], d[o + i + 2]);
    RigidBodyState {
        p_w: x.p_w + v3(0),
        v_w: x.v_w + v3(3),
        q_wb: so3::compose(&x.q_wb, &v3(6)),
        w_b: x.w_b + v3(9),
    }
}

/// Apply the SO(3) `dexp⁻¹` to the attitude block (components `o+6..o+9`) of a tangent.
#[inline]
pub fn dexp_inv_rigid_body<const N: usize>(
    delta: &SVector<f64, N>,
    v: &SVector<f64, N>,
    o: usize,
) -> SVector<f64, N> {
    let th = Vector3::new(delta[o + 6], delta[o + 7], delta[o + 8]);
    let w = Vector3::new(v[o + 6], v[o + 7], v[o + 8]);
    let mut out = *v;
    out.fixed_rows_mut::<3>(o + 6).copy_from(&so3::right_jacobian_inv_mul(&th, &w));
    out
}

/// True when every component of the rigid body is finite.
#[inline]
pub fn rigid_body_is_finite(x: &RigidBodyState) -> bool {
    x.p_w.iter().chain(x.v_w.iter()).chain(x.w_b.iter()).all(|v| v.is_finite())
        && x.q_wb.coords.iter().all(|v| v.is_finite())
}

impl Manifold for RigidBodyState {
    type Tangent = RigidBodyTangent;
    #[inline]
    fn retract(&self, d: &RigidBodyTangent) -> Self {
        retract_rigid_body(self, d, 0)
    }
    #[inline]
    fn dexp_inv(&self, delta: &RigidBodyTangent, v: &RigidBodyTangent) -> RigidBodyTangent {
        dexp_inv_rigid_body(delta, v, 0)
    }
    fn is_finite(&self) -> bool {
        rigid_body_is_finite(self)
    }
}

impl SecondOrderState for RigidBodyState {
    fn kinematic_part(d: &RigidBodyTangent) -> RigidBodyTangent {
        let mut k = RigidBodyTangent::zeros();
        k.fixed_rows_mut::<3>(0).copy_from(&d.fixed_rows::<3>(0));
        k.fixed_rows_mut::<3>(6).copy_from(&d.fixed_rows::<3>(6));
        k
    }
    fn dynamic_part(d: &RigidBodyTangent) -> RigidBodyTangent {
        d - Self::kinematic_part(d)
    }
}
