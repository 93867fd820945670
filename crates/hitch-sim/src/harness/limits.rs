//! Divergence limits and the reasons a run is stopped.

use hitch_core::ParamError;
use hitch_core::RigidBodyState;
use hitch_core::error::{check_finite, check_positive, check_range};
use hitch_core::so3::tilt;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Limits beyond which a run is declared diverged and stopped. Read from a scenario file's
/// `[limits]` as they are, with the tilt in degrees (`max_tilt_deg`); missing fields take the
/// defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DivergenceLimits {
    /// Largest speed (m/s).
    pub max_speed: f64,
    /// Largest tilt of the body z axis from vertical (rad; `max_tilt_deg` in files).
    #[serde(rename = "max_tilt_deg", with = "crate::serde_units::degrees")]
    pub max_tilt: f64,
    /// Ground height (m): going below it is an impact. `None`: no ground.
    pub ground_z: Option<f64>,
    /// Largest distance from the reference (m).
    pub max_pos_err: f64,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        Self { max_speed: 50.0, max_tilt: 80f64.to_radians(), ground_z: None, max_pos_err: 20.0 }
    }
}

/// Why a run was declared diverged.
#[derive(Debug, Clone, PartialEq)]
pub enum DivergenceReason {
    /// A state component became NaN or infinite.
    NonFinite,
    /// Speed above the limit.
    OverSpeed {
        /// Speed (m/s).
        speed: f64,
        /// Limit (m/s).
        limit: f64,
    },
    /// Tilt above the limit.
    OverTilt {
        /// Tilt (rad).
        tilt: f64,
        /// Limit (rad).
        limit: f64,
    },
    /// Below the ground.
    GroundImpact {
        /// Height (m).
        z: f64,
        /// Ground (m).
        ground: f64,
    },
    /// Too far from the reference.
    PositionError {
        /// Distance (m).
        err: f64,
        /// Limit (m).
        limit: f64,
    },
    /// A probe's own limit (a cable angle, a link force, an estimator that failed).
    Probe(String),
}

impl std::fmt::Display for DivergenceReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NonFinite => write!(f, "non-finite state"),
            Self::OverSpeed { speed, limit } => write!(f, "over-speed: {speed:.2} m/s > {limit} m/s"),
            Self::OverTilt { tilt, limit } => {
                write!(f, "over-tilt: {:.1} deg > {:.1} deg", tilt.to_degrees(), limit.to_degrees())
            }
            Self::GroundImpact { z, ground } => write!(f, "ground impact: z = {z:.3} m < {ground} m"),
            Self::PositionError { err, limit } => write!(f, "position error {err:.2} m > {limit} m"),
            Self::Probe(why) => write!(f, "{why}"),
        }
    }
}

impl DivergenceLimits {
    /// Validate the fields (names as in a scenario file's `[limits]`).
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("max_speed", self.max_speed)?;
        check_range("max_tilt_deg", self.max_tilt.to_degrees(), 1.0, 180.0)?;
        check_positive("max_pos_err", self.max_pos_err)?;
        if let Some(g) = self.ground_z {
            check_finite("ground_z", g)?;
        }
        Ok(())
    }

    /// Check a state against the limits; `p_ref` is the reference position, when there is one.
    pub fn check(
        &self,
        x: &RigidBodyState,
        finite: bool,
        p_ref: Option<&Vector3<f64>>,
    ) -> Option<DivergenceReason> {
        self.check_with_cos(x, finite, p_ref, self.max_tilt.cos())
    }

    /// [`DivergenceLimits::check`] with `cos(max_tilt)` computed once by the caller (hot path).
    #[inline]
    pub(crate) fn check_with_cos(
        &self,
        x: &RigidBodyState,
        finite: bool,
        p_ref: Option<&Vector3<f64>>,
        cos_max_tilt: f64,
    ) -> Option<DivergenceReason> {
        if !finite {
            return Some(DivergenceReason::NonFinite);
        }
        // Squared norms on every step; the square root only for the report.
        if x.v_w.norm_squared() > self.max_speed * self.max_speed {
            return Some(DivergenceReason::OverSpeed { speed: x.v_w.norm(), limit: self.max_speed });
        }
        // cos(tilt) = R₃₃ = 1 − 2(q_x² + q_y²): compare without an acos on every step.
        let q = x.q_wb.quaternion();
        let r33 = 1.0 - 2.0 * (q.i * q.i + q.j * q.j);
        if r33 < cos_max_tilt {
            return Some(DivergenceReason::OverTilt { tilt: tilt(&x.q_wb), limit: self.max_tilt });
        }
        if let Some(g) = self.ground_z
            && x.p_w.z < g
        {
            return Some(DivergenceReason::GroundImpact { z: x.p_w.z, ground: g });
        }
        if let Some(p_ref) = p_ref {
            let e = x.p_w - p_ref;
            if e.norm_squared() > self.max_pos_err * self.max_pos_err {
                return Some(DivergenceReason::PositionError { err: e.norm(), limit: self.max_pos_err });
            }
        }
        None
    }
}
