//! Rotor layouts and the allocation (mixer) matrix shared by plants and controllers.
//!
//! Rotor `i` sits at `r_i` in the body frame (FLU) and produces thrust `f_i ≥ 0` along `+z_b` and
//! a yaw reaction torque `σ_i κ f_i`, with `κ = k_m / k_f` (m) and `σ_i = −1` for a rotor that
//! turns counter-clockwise seen from above (its drag torque pushes the body clockwise), `+1` for
//! clockwise. The collective wrench is `[T, τ_x, τ_y, τ_z]ᵀ = A f` with the columns
//! `A_i = [1, y_i, −x_i, σ_i κ]ᵀ` (from `τ = r_i × f_i e₃`).

use crate::command::{MAX_ROTORS, RotorThrusts, ThrustTorqueCmd};
use crate::error::ParamError;
use nalgebra::{Matrix4, SMatrix, Vector3, Vector4};

/// Geometry of the rotors and the pseudo-inverse mixer it implies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorLayout {
    n: usize,
    positions_b: [Vector3<f64>; MAX_ROTORS],
    yaw_sign: [f64; MAX_ROTORS],
    kappa: f64,
    a: SMatrix<f64, 4, MAX_ROTORS>,
    a_pinv: SMatrix<f64, MAX_ROTORS, 4>,
}

impl RotorLayout {
    /// A layout from rotor positions (body frame, m), yaw signs (`±1`) and `κ = k_m/k_f` (m).
    ///
    /// Errors if there are fewer than 4 or more than [`MAX_ROTORS`] rotors, if a value is not
    /// finite, if a yaw sign is not ±1, or if the layout cannot produce all four of thrust, roll,
    /// pitch and yaw torque independently (rank of `A` below 4).
    pub fn new(positions_b: &[Vector3<f64>], yaw_sign: &[f64], kappa: f64) -> Result<Self, ParamError> {
        let n = positions_b.len();
        if !(4..=MAX_ROTORS).contains(&n) {
            return Err(ParamError::new("rotors", n, format!("4 to {MAX_ROTORS} rotors")));
        }
        if yaw_sign.len() != n {
            return Err(ParamError::new("yaw_sign", yaw_sign.len(), format!("one per rotor ({n})")));
        }
        if !(kappa.is_finite() && kappa > 0.0) {
            return Err(ParamError::new("kappa", kappa, "finite and > 0 (m)"));
        }
        let mut pos = [Vector3::zeros(); MAX_ROTORS];
        let mut sig = [0.0; MAX_ROTORS];
        let mut a = SMatrix::<f64, 4, MAX_ROTORS>::zeros();
        for i in 0..n {
            let r = positions_b[i];
            if !r.iter().all(|c| c.is_finite()) {
                return Err(ParamError::new(format!("rotor[{i}].position"), format!("{r:?}"), "finite (m)"));
            }
            if yaw_sign[i] != 1.0 && yaw_sign[i] != -1.0 {
                return Err(ParamError::new(format!("yaw_sign[{i}]"), yaw_sign[i], "+1 or -1"));
            }
            pos[i] = r;
            sig[i] = yaw_sign[i];
            a.set_column(i, &Vector4::new(1.0, r.y, -r.x, sig[i] * kappa));
        }
        let aat: Matrix4<f64> = a * a.transpose();
        let inv = aat
            .try_inverse()
            .filter(|m| m.iter().all(|v| v.is_finite()) && aat.determinant().abs() > 1e-18)
            .ok_or_else(|| {
                ParamError::new(
                    "rotors",
                    "rank-deficient layout",
                    "a layout that controls thrust, roll, pitch and yaw",
                )
            })?;
        let a_pinv = a.transpose() * inv;
        Ok(Self { n, positions_b: pos, yaw_sign: sig, kappa, a, a_pinv })
    }

    /// Quadrotor in X configuration, arm length `arm` (m). Rotor order and spin:
    /// 0 front-left (CCW, σ = −1), 1 rear-left (CW), 2 rear-right (CCW), 3 front-right (CW).
    pub fn x_quad(arm: f64, kappa: f64) -> Result<Self, ParamError> {
        Self::radial(4, arm, std::f64::consts::FRAC_PI_4, kappa)
    }

    /// Hexarotor in X configuration (rotors at 30° + k·60°), alternating spin starting CCW.
    pub fn hexa_x(arm: f64, kappa: f64) -> Result<Self, ParamError> {
        Self::radial(6, arm, std::f64::consts::FRAC_PI_6, kappa)
    }

    /// `n` rotors evenly spaced on a circle of radius `arm`, the first at azimuth `phase` from
    /// the body x axis, counter-clockwise, with alternating spin starting CCW.
    pub fn radial(n: usize, arm: f64, phase: f64, kappa: f64) -> Result<Self, ParamError> {
        if !(arm.is_finite() && arm > 0.0) {
            return Err(ParamError::new("arm_length", arm, "finite and > 0 (m)"));
        }
        let mut pos = Vec::with_capacity(n);
        let mut sig = Vec::with_capacity(n);
        for i in 0..n {
            let az = phase + i as f64 * std::f64::consts::TAU / n as f64;
            pos.push(Vector3::new(arm * az.cos(), arm * az.sin(), 0.0));
            sig.push(if i % 2 == 0 { -1.0 } else { 1.0 });
        }
        Self::new(&pos, &sig, kappa)
    }

    /// Number of rotors.
    #[inline]
    pub fn len(&self) -> usize {
        self.n
    }
    /// Always false: a layout has at least four rotors.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Rotor positions in the body frame (m).
    #[inline]
    pub fn positions_b(&self) -> &[Vector3<f64>] {
        &self.positions_b[..self.n]
    }
    /// Yaw signs `σ_i`.
    pub fn yaw_signs(&self) -> &[f64] {
        &self.yaw_sign[..self.n]
    }
    /// Torque-to-thrust ratio `κ` (m).
    pub fn kappa(&self) -> f64 {
        self.kappa
    }
    /// The allocation matrix `A` (columns beyond [`Self::len`] are zero).
    pub fn allocation_matrix(&self) -> &SMatrix<f64, 4, MAX_ROTORS> {
        &self.a
    }

    /// Collective thrust and torque produced by rotor thrusts `f` (N): `A f`.
    #[inline]
    pub fn wrench(&self, f: &[f64]) -> ThrustTorqueCmd {
        let mut w = Vector4::zeros();
        for (i, fi) in f.iter().enumerate().take(self.n) {
            w += self.a.column(i) * *fi;
        }
        ThrustTorqueCmd { thrust: w[0], torque_b: Vector3::new(w[1], w[2], w[3]) }
    }

    /// Minimum-norm rotor thrusts for a wrench, `A⁺ [T, τ]`, with no bounds applied.
    #[inline]
    pub fn allocate_unbounded(&self, c: &ThrustTorqueCmd) -> RotorThrusts {
        let w = Vector4::new(c.thrust, c.torque_b.x, c.torque_b.y, c.torque_b.z);
        let f = self.a_pinv * w;
        let mut out = RotorThrusts::zeros(self.n);
        out.as_mut_slice().copy_from_slice(&f.as_slice()[..self.n]);
        out
    }

    /// Per-rotor thrusts `A⁺ w` for a wrench vector, into a fixed array (helper for mixers).
    #[inline]
    pub fn pinv_times(&self, w: &Vector4<f64>) -> [f64; MAX_ROTORS] {
        let f = self.a_pinv * w;
        let mut out = [0.0; MAX_ROTORS];
        out[..self.n].copy_from_slice(&f.as_slice()[..self.n]);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn allocation_round_trips() {
        for layout in [RotorLayout::x_quad(0.2, 0.016).unwrap(), RotorLayout::hexa_x(0.3, 0.02).unwrap()] {
            let c = ThrustTorqueCmd { thrust: 12.0, torque_b: Vector3::new(0.3, -0.2, 0.05) };
            let f = layout.allocate_unbounded(&c);
            let back = layout.wrench(f.as_slice());
            assert_relative_eq!(back.thrust, c.thrust, epsilon = 1e-12);
            assert_relative_eq!(back.torque_b, c.torque_b, epsilon = 1e-12);
        }
    }

    #[test]
    fn x_quad_geometry_signs() {
        let l = RotorLayout::x_quad(0.1, 0.01).unwrap();
        // Front-left rotor alone: positive roll torque (y > 0), negative pitch torque (x > 0),
        // negative yaw (CCW rotor).
        let w = l.wrench(&[1.0, 0.0, 0.0, 0.0]);
        assert!(w.torque_b.x > 0.0 && w.torque_b.y < 0.0 && w.torque_b.z < 0.0);
        // Equal thrusts: pure thrust, no torque.
        let w = l.wrench(&[1.0; 4]);
        assert_relative_eq!(w.thrust, 4.0);
        assert_relative_eq!(w.torque_b.norm(), 0.0, epsilon = 1e-15);
    }

    #[test]
    fn bad_layouts_are_rejected() {
        assert!(RotorLayout::x_quad(-1.0, 0.01).is_err());
        assert!(RotorLayout::x_quad(0.1, f64::NAN).is_err());
        // All rotors on one line: no roll authority.
        let line: Vec<_> = (0..4).map(|i| Vector3::new(i as f64 - 1.5, 0.0, 0.0)).collect();
        let e = RotorLayout::new(&line, &[1.0, -1.0, 1.0, -1.0], 0.01).unwrap_err();
        assert!(e.to_string().contains("rotors"));
    }
}
