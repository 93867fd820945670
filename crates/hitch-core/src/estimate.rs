//! The error of a rigid-body estimate and its consistency (NEES).
//!
//! Convention, shared by every estimator's [`crate::Estimator::covariance`]:
//! `e = [δp, δv, δθ]` with `δp = p − p̂`, `δv = v − v̂` (world frame) and
//! `δθ = Log(R̂ᵀ R)` (body frame, the right error of SO(3)): the truth is `R = R̂ Exp(δθ)`.
//! The normalised estimation error squared `NEES = eᵀ P⁻¹ e` of a consistent estimator is
//! χ²-distributed with 9 degrees of freedom (mean 9; Bar-Shalom, Li & Kirubarajan, *Estimation
//! with Applications to Tracking and Navigation*, 2001, §5.4.2).

use crate::so3;
use crate::state::RigidBodyState;
use crate::traits::ErrorCovariance;
use nalgebra::SVector;

/// The error `[δp, δv, δθ]` of `estimate` against `truth`; see the module docs.
pub fn state_error(truth: &RigidBodyState, estimate: &RigidBodyState) -> SVector<f64, 9> {
    let mut e = SVector::<f64, 9>::zeros();
    e.fixed_rows_mut::<3>(0).copy_from(&(truth.p_w - estimate.p_w));
    e.fixed_rows_mut::<3>(3).copy_from(&(truth.v_w - estimate.v_w));
    e.fixed_rows_mut::<3>(6).copy_from(&so3::log(&(estimate.q_wb.inverse() * truth.q_wb)));
    e
}

/// `eᵀ P⁻¹ e` for the error of `estimate` against `truth`; `None` when `cov` is not positive
/// definite.
pub fn nees(truth: &RigidBodyState, estimate: &RigidBodyState, cov: &ErrorCovariance) -> Option<f64> {
    let e = state_error(truth, estimate);
    let chol = cov.cholesky()?;
    Some(e.dot(&chol.solve(&e)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    #[test]
    fn nees_of_a_known_error_is_its_weighted_square() {
        let truth = RigidBodyState::at_rest(Vector3::new(1.0, 2.0, 3.0));
        let mut est = truth;
        est.p_w.x -= 0.2; // δp_x = 0.2
        est.q_wb = truth.q_wb * UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, -0.01)); // δθ_z = 0.01
        let e = state_error(&truth, &est);
        assert!((e[0] - 0.2).abs() < 1e-15 && (e[8] - 0.01).abs() < 1e-12);
        let mut p = ErrorCovariance::identity() * 0.01;
        p[(8, 8)] = 1e-4;
        let n = nees(&truth, &est, &p).unwrap();
        // 0.2²/0.01 + 0.01²/1e-4 = 4 + 1.
        assert!((n - 5.0).abs() < 1e-9, "{n}");
        assert!(nees(&truth, &est, &(-p)).is_none());
    }
}
