//! Sensor sample types shared by sensors, estimators and logs.

use nalgebra::{UnitQuaternion, Vector3};

/// One IMU sample in the body frame (FLU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Time the sample was taken (s).
    pub t: f64,
    /// Angular rate (rad/s).
    pub gyro_b: Vector3<f64>,
    /// Specific force (m/s²): `Rᵀ(a − g)`, `+g` upward at rest.
    pub accel_b: Vector3<f64>,
}

/// One motion-capture pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// Time the pose was captured (s); with latency, earlier than the time it arrives.
    pub t: f64,
    /// Position (m), world frame.
    pub p_w: Vector3<f64>,
    /// Attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
}

/// One GNSS (e.g. RTK) fix, already in the local ENU frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssSample {
    /// Time of the fix (s).
    pub t: f64,
    /// Antenna position (m), world frame.
    pub p_w: Vector3<f64>,
    /// Velocity (m/s), world frame, when the receiver gives one.
    pub v_w: Option<Vector3<f64>>,
    /// The receiver's reported 1σ accuracy of the position per world axis (m), as its
    /// `hAcc`/`vAcc` (it changes with the fix type); `None`: the estimator's configured σ.
    pub std_p_w: Option<Vector3<f64>>,
    /// The receiver's reported 1σ velocity accuracy per axis (m/s); `None`: configured.
    pub std_v: Option<f64>,
}

/// One heading (magnetometer / compass, or dual-antenna GNSS) measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingSample {
    /// Time of the measurement (s).
    pub t: f64,
    /// Yaw (rad), heading of the body x axis from east, counter-clockwise.
    pub yaw: f64,
}

/// A measurement an estimator corrects with.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Measurement {
    /// Motion-capture pose.
    Mocap(MocapSample),
    /// GNSS fix.
    Gnss(GnssSample),
    /// Heading.
    Heading(HeadingSample),
}

impl Measurement {
    /// Time the measurement was taken (s).
    pub fn t(&self) -> f64 {
        match self {
            Self::Mocap(m) => m.t,
            Self::Gnss(g) => g.t,
            Self::Heading(h) => h.t,
        }
    }
}

impl From<MocapSample> for Measurement {
    fn from(m: MocapSample) -> Self {
        Self::Mocap(m)
    }
}
impl From<GnssSample> for Measurement {
    fn from(g: GnssSample) -> Self {
        Self::Gnss(g)
    }
}
impl From<HeadingSample> for Measurement {
    fn from(h: HeadingSample) -> Self {
        Self::Heading(h)
    }
}
