//! # hitch-estimation
//!
//! State estimators for hitch, behind the [`hitch_core::Estimator`] trait. This release has
//! [`mocap_imu::MocapImuFilter`]: a Kalman filter for position and velocity driven by the
//! accelerometer and corrected by motion capture, with a complementary filter on SO(3) for the
//! attitude. (The error-state EKF for IMU + RTK-GNSS + mocap is a later issue.)
//!
//! ```
//! use hitch_core::{Estimator, ImuSample, Measurement, MocapSample, GRAVITY};
//! use hitch_estimation::mocap_imu::{MocapImuFilter, MocapImuParams};
//! use nalgebra::{UnitQuaternion, Vector3};
//!
//! let mut f = MocapImuFilter::new(MocapImuParams::default());
//! for k in 0..200 {
//!     let t = k as f64 * 0.005;
//!     f.predict(&ImuSample { t, gyro_b: Vector3::zeros(), accel_b: Vector3::new(0.0, 0.0, GRAVITY) });
//!     if k % 2 == 0 {
//!         f.correct(&Measurement::Mocap(MocapSample { t, p_w: Vector3::new(1.0, 0.0, 2.0), q_wb: UnitQuaternion::identity() }));
//!     }
//! }
//! assert!((f.estimate().p_w - Vector3::new(1.0, 0.0, 2.0)).norm() < 1e-3);
//! ```

pub mod chi2;
pub mod eskf;
pub mod mocap_imu;
