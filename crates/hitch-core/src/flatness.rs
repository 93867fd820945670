//! Attitude, body rates and body angular acceleration of a multirotor from its flat outputs.
//!
//! The thrust direction is `z_b = u/|u|` with `u = a + g e₃` (per unit mass, ENU); the heading
//! fixes `y_b ∝ z_b × x_c` with `x_c = [cos ψ, sin ψ, 0]` and `x_b = y_b × z_b` (Mellinger &
//! Kumar, ICRA 2011, eqs. (6)–(8), in a z-up frame). Rather than the usual closed forms for the
//! rates, which assume a particular heading construction, the derivatives of each unit axis are
//! propagated exactly through the normalisations and cross products, and then
//! `ŵ = RᵀṘ`, `ŵ̇ = skew(RᵀR̈)` (since `d/dt(RᵀṘ) = ṘᵀṘ + RᵀR̈` and `ṘᵀṘ` is symmetric).
//! Uses position derivatives to snap and yaw to its second derivative.

use crate::jet::{Jet, Jet3};
use crate::reference::FlatReference;
use crate::so3::vee;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The attitude-level quantities implied by a flat reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatAttitude {
    /// Attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
    /// Collective thrust per unit mass, `|a + g e₃|` (m/s²).
    pub thrust_acc: f64,
    /// Its time derivative (m/s³).
    pub thrust_acc_dot: f64,
    /// Body rate (rad/s).
    pub w_b: Vector3<f64>,
    /// Body angular acceleration (rad/s²).
    pub dw_b: Vector3<f64>,
}

/// Why the flatness map has no answer.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FlatnessError {
    /// The required thrust `|a + g e₃|` is (near) zero: free fall, the thrust direction is undefined.
    #[error("zero thrust: |a + g e3| = {0:.3e} m/s^2, the thrust direction is undefined")]
    ZeroThrust(f64),
    /// The thrust direction is parallel to the heading vector: yaw is undefined.
    #[error("heading singular: thrust direction parallel to the heading direction (|z x x_c| = {0:.3e})")]
    HeadingSingular(f64),
}

/// A unit vector and its first two time derivatives from `u, u̇, ü` (`n = u/|u|`): `ṅ = (u̇ −
/// n ṙ)/r`, `n̈ = (ü − 2 ṅ ṙ − n r̈)/r` with `r = |u|`, `ṙ = n·u̇`, `r̈ = ṅ·u̇ + n·ü`.
#[inline]
pub fn normalize_d2(
    u: &Vector3<f64>,
    du: &Vector3<f64>,
    ddu: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let r = u.norm();
    let n = u / r;
    let dr = n.dot(du);
    let dn = (du - n * dr) / r;
    let ddr = dn.dot(du) + n.dot(ddu);
    let ddn = (ddu - dn * (2.0 * dr) - n * ddr) / r;
    (n, dn, ddn)
}

/// Map a flat reference to attitude, thrust and body rates (see the module docs).
pub fn flat_attitude(r: &FlatReference, gravity: f64) -> Result<FlatAttitude, FlatnessError> {
    let u = r.a + Vector3::new(0.0, 0.0, gravity);
    let c = u.norm();
    if c < 1e-6 {
        return Err(FlatnessError::ZeroThrust(c));
    }
    let (z, dz, ddz) = normalize_d2(&u, &r.j, &r.s);
    let (sy, cy) = r.yaw.sin_cos();
    let xc = Vector3::new(cy, sy, 0.0);
    let yc = Vector3::new(-sy, cy, 0.0);
    let dxc = yc * r.yaw_rate;
    let ddxc = yc * r.yaw_acc - xc * (r.yaw_rate * r.yaw_rate);
    let w = z.cross(&xc);
    if w.norm() < 1e-6 {
        return Err(FlatnessError::HeadingSingular(w.norm()));
    }
    let dw = dz.cross(&xc) + z.cross(&dxc);
    let ddw = ddz.cross(&xc) + dz.cross(&dxc) * 2.0 + z.cross(&ddxc);
    let (y, dy, ddy) = normalize_d2(&w, &dw, &ddw);
    let x = y.cross(&z);
    let dx = dy.cross(&z) + y.cross(&dz);
    let ddx = ddy.cross(&z) + dy.cross(&dz) * 2.0 + y.cross(&ddz);
    let rot = Matrix3::from_columns(&[x, y, z]);
    let drot = Matrix3::from_columns(&[dx, dy, dz]);
    let ddrot = Matrix3::from_columns(&[ddx, ddy, ddz]);
    let w_b = vee(&(rot.transpose() * drot));
    let dw_b = vee(&(rot.transpose() * ddrot));
    let q_wb = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
    Ok(FlatAttitude { q_wb, thrust_acc: c, thrust_acc_dot: z.dot(&r.j), w_b, dw_b })
}

/// The attitude of a thrust-vector trajectory: the axes and their derivatives through exact jets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustAttitude {
    /// Attitude, body to world (thrust along `z_b`).
    pub rot: Matrix3<f64>,
    /// `[T, Ṫ, T̈]`, the thrust's magnitude and its rates (N, N/s, N/s²).
    pub thrust: [f64; 3],
    /// Body rate (rad/s).
    pub w_b: Vector3<f64>,
    /// Body angular acceleration (rad/s²).
    pub dw_b: Vector3<f64>,
}

/// The attitude that points `z_b` along a thrust vector `F(t)` given to its 2nd derivative, with
/// the ZYX heading `ψ(t)` (`x_b ∝ y_c × z_b`, `y_c = [−sin ψ, cos ψ, 0]`, so the body x axis's
/// horizontal projection points at `ψ`), and its body rate and acceleration
/// (`ŵ = RᵀṘ`, `ŵ̇ = d/dt(RᵀṘ)`), differentiated exactly through jets.
///
/// `mass` only scales the [`FlatnessError::ZeroThrust`] value to m/s². Errors when `|F|`
/// vanishes or `z_b` is along `±y_c`.
pub fn thrust_attitude_jet(f: &Jet3<3>, yaw: [f64; 3], mass: f64) -> Result<ThrustAttitude, FlatnessError> {
    let t = f.dot(f).sqrt();
    if t.value().is_nan() || t.value() <= 1e-9 {
        return Err(FlatnessError::ZeroThrust(t.value() / mass));
    }
    let z = Jet::constant(1.0).div(&t).mul::<Vector3<f64>, Vector3<f64>>(f);
    let (sy, cy) = Jet::<f64, 3>::from_derivatives(yaw).sin_cos();
    let yc = Jet3::from_components(&(-sy), &cy, &Jet::constant(0.0));
    let xv = yc.cross(&z);
    let xn = xv.dot(&xv).sqrt();
    if xn.value().is_nan() || xn.value() <= 1e-9 {
        return Err(FlatnessError::HeadingSingular(xn.value()));
    }
    let x = Jet::constant(1.0).div(&xn).mul::<Vector3<f64>, Vector3<f64>>(&xv);
    let y = z.cross(&x);
    let rot =
        Jet::<Matrix3<f64>, 3>(std::array::from_fn(|k| Matrix3::from_columns(&[x.0[k], y.0[k], z.0[k]])));
    let w = rot.transpose().mul::<Matrix3<f64>, Matrix3<f64>>(&rot.dt());
    Ok(ThrustAttitude {
        rot: rot.value(),
        thrust: t.derivatives(),
        w_b: vee(&w.derivative(0)),
        dw_b: vee(&w.derivative(1)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::so3::log;
    use approx::assert_relative_eq;

    /// A smooth 3-D curve with analytic derivatives up to snap, and a moving yaw.
    fn reference(t: f64) -> FlatReference {
        let (w1, w2) = (1.3, 0.7);
        let p = Vector3::new((w1 * t).sin(), (w2 * t).cos() * 0.5, 0.3 * (w1 * t).cos());
        let d = |k: i32| {
            // k-th derivative of [sin(w1 t), 0.5 cos(w2 t), 0.3 cos(w1 t)]
            let s = |w: f64, ph: f64| w.powi(k) * (w * t + ph + k as f64 * std::f64::consts::FRAC_PI_2).sin();
            let c = |w: f64, ph: f64| w.powi(k) * (w * t + ph + k as f64 * std::f64::consts::FRAC_PI_2).cos();
            Vector3::new(s(w1, 0.0), 0.5 * c(w2, 0.0), 0.3 * c(w1, 0.0))
        };
        assert_relative_eq!(d(0), p, epsilon = 1e-12);
        FlatReference {
            p,
            v: d(1),
            a: d(2),
            j: d(3),
            s: d(4),
            yaw: 0.4 * t + 0.2 * (t).sin(),
            yaw_rate: 0.4 + 0.2 * t.cos(),
            yaw_acc: -0.2 * t.sin(),
        }
    }

    #[test]
    fn rates_match_finite_differences() {
        let g = crate::frames::GRAVITY;
        let h = 1e-5;
        for &t in &[0.0, 0.7, 2.1, 3.9] {
            let f0 = flat_attitude(&reference(t), g).unwrap();
            let fp = flat_attitude(&reference(t + h), g).unwrap();
            let fm = flat_attitude(&reference(t - h), g).unwrap();
            // w_b = log(q(t)^-1 q(t+h)) / h, central form.
            let w_fd =
                (log(&(f0.q_wb.inverse() * fp.q_wb)) - log(&(f0.q_wb.inverse() * fm.q_wb))) / (2.0 * h);
            assert_relative_eq!(f0.w_b, w_fd, epsilon = 1e-7);
            let dw_fd = (fp.w_b - fm.w_b) / (2.0 * h);
            assert_relative_eq!(f0.dw_b, dw_fd, epsilon = 1e-6);
            let dc_fd = (fp.thrust_acc - fm.thrust_acc) / (2.0 * h);
            assert_relative_eq!(f0.thrust_acc_dot, dc_fd, epsilon = 1e-7);
            // Thrust direction and heading are honoured.
            let zb = f0.q_wb * Vector3::z();
            let u = reference(t).a + Vector3::new(0.0, 0.0, g);
            assert_relative_eq!(zb, u.normalize(), epsilon = 1e-12);
            let yb = f0.q_wb * Vector3::y();
            let yaw = reference(t).yaw;
            // y_b is perpendicular to the heading vector x_c, so x_b lies in span(z_b, x_c).
            assert_relative_eq!(yb.dot(&Vector3::new(yaw.cos(), yaw.sin(), 0.0)), 0.0, epsilon = 1e-12);
        }
    }

    #[test]
    fn hover_is_level_and_free_fall_is_reported() {
        let g = crate::frames::GRAVITY;
        let f = flat_attitude(&FlatReference::hover(Vector3::zeros(), 0.3), g).unwrap();
        assert_relative_eq!(f.thrust_acc, g);
        assert_relative_eq!(crate::so3::tilt(&f.q_wb), 0.0, epsilon = 1e-12);
        let r = FlatReference { a: Vector3::new(0.0, 0.0, -g), ..Default::default() };
        assert!(matches!(flat_attitude(&r, g), Err(FlatnessError::ZeroThrust(_))));
    }
}
