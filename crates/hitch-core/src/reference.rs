//! References: what a controller is asked to follow.

use nalgebra::Vector3;

/// Flat outputs of a multirotor and their derivatives: position up to snap, yaw up to its
/// second derivative (Mellinger & Kumar, ICRA 2011, §III). World frame ENU.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatReference {
    /// Position (m).
    pub p: Vector3<f64>,
    /// Velocity (m/s).
    pub v: Vector3<f64>,
    /// Acceleration (m/s²).
    pub a: Vector3<f64>,
    /// Jerk (m/s³).
    pub j: Vector3<f64>,
    /// Snap (m/s⁴).
    pub s: Vector3<f64>,
    /// Yaw (rad), heading of the body x axis from east, counter-clockwise.
    pub yaw: f64,
    /// Yaw rate (rad/s).
    pub yaw_rate: f64,
    /// Yaw acceleration (rad/s²).
    pub yaw_acc: f64,
}

impl FlatReference {
    /// Hold position `p` with heading `yaw`.
    pub fn hover(p: Vector3<f64>, yaw: f64) -> Self {
        Self { p, yaw, ..Self::default() }
    }

    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        [self.p, self.v, self.a, self.j, self.s].iter().all(|v| v.iter().all(|c| c.is_finite()))
            && self.yaw.is_finite()
            && self.yaw_rate.is_finite()
            && self.yaw_acc.is_finite()
    }
}
