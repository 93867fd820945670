//! Frame and unit conventions, and conversions at the edges.
//!
//! - World frame **ENU** (x east, y north, z up); gravity is `−g e₃`.
//! - Body frame **FLU** (x forward, y left, z up); rotor thrust acts along `+z_b`.
//! - SI units, radians, `f64`, time in seconds from the start of a run.
//!
//! The papers and PX4 use NED / FRD. Both conversions are the same proper rotation
//! (swap x and y, negate z), an involution: `enu_to_ned(enu_to_ned(v)) = v`.

use nalgebra::{UnitQuaternion, Vector3};

/// Standard gravity (m/s²), ISO 80000-3.
pub const GRAVITY: f64 = 9.80665;

/// World up axis `e₃`.
#[inline]
pub fn e3() -> Vector3<f64> {
    Vector3::z()
}

/// A world vector from ENU to NED (or back: the map is its own inverse).
#[inline]
pub fn enu_to_ned(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.y, v.x, -v.z)
}

/// A body vector from FLU to FRD (or back).
#[inline]
pub fn flu_to_frd(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, -v.z)
}

/// Attitude `q_wb` (FLU body → ENU world) to `q_ned_frd` (FRD body → NED world), or back.
pub fn q_enu_flu_to_ned_frd(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    // R_ned_frd = C_ned_enu · R_enu_flu · C_flu_frd, with C_ned_enu the ENU→NED map and
    // C_flu_frd = diag(1, -1, -1) (a rotation by π about x).
    let c_ned_enu =
        UnitQuaternion::from_matrix(&nalgebra::Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0));
    let c_flu_frd = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    c_ned_enu * q * c_flu_frd
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn conversions_are_involutions_and_consistent() {
        let v = Vector3::new(1.0, 2.0, 3.0);
        assert_relative_eq!(enu_to_ned(&enu_to_ned(&v)), v);
        assert_relative_eq!(flu_to_frd(&flu_to_frd(&v)), v);
        let q = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7);
        let q2 = q_enu_flu_to_ned_frd(&q);
        // A body vector mapped either way lands on the same physical world vector.
        let vb = Vector3::new(0.3, -0.4, 1.2);
        assert_relative_eq!(enu_to_ned(&(q * vb)), q2 * flu_to_frd(&vb), epsilon = 1e-12);
        assert_relative_eq!(q_enu_flu_to_ned_frd(&q2).angle_to(&q), 0.0, epsilon = 1e-7);
        // Level, facing east in ENU is level, yaw 90° (east) in NED.
        let q_level = q_enu_flu_to_ned_frd(&UnitQuaternion::identity());
        let (r, p, y) = q_level.euler_angles();
        assert_relative_eq!(r, 0.0, epsilon = 1e-12);
        assert_relative_eq!(p, 0.0, epsilon = 1e-12);
        assert_relative_eq!(y, std::f64::consts::FRAC_PI_2, epsilon = 1e-12);
    }
}
