//! IMU + motion-capture filter.
//!
//! - Translation: per axis, a linear Kalman filter on `[p, v]` with the world-frame acceleration
//!   `a = R f_b − g e₃` from the accelerometer as the input, process noise from the accelerometer
//!   noise density, and motion-capture position as the measurement. The three axes share one
//!   2 × 2 covariance (isotropic noise), so the update is exact and cheap.
//! - Attitude: propagated with the gyro on SO(3) (`q ← q exp(w h)`), pulled toward the mocap
//!   attitude by `q ← q exp(k log(q⁻¹ q_m))` — a complementary filter with gain `k ∈ (0, 1]`.
//! - Body rate: the latest gyro sample.
//!
//! - Position aiding from GNSS too ([`Measurement::Gnss`], its own noise), and measurements that
//!   arrive late: the innovation is taken against the estimate moved back to the capture time
//!   along the estimated velocity, `p̂ − v̂ (t − t_c)` (exact for constant velocity).
//! - Covariance ([`Estimator::covariance`]): the shared `[p, v]` block per axis, and the attitude
//!   error variance of the complementary filter, propagated as `σ² ← σ² + σ_g² Δt` with the gyro
//!   noise and `σ² ← (1 − k)² σ² + k² σ_m²` at each mocap correction — the exact linearised
//!   covariance of what this filter does, so NEES checks it honestly.
//!
//! Not modelled (left to the error-state EKF): IMU biases and the cross-covariance between
//! attitude and translation.

use hitch_core::so3;
use hitch_core::{ErrorCovariance, Estimator, GRAVITY, ImuSample, Measurement, RigidBodyState};
use nalgebra::{Matrix2, UnitQuaternion, Vector2, Vector3};

/// Tuning of [`MocapImuFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapImuParams {
    /// Accelerometer white-noise density (m/s²/√Hz) used as process noise, inflated for
    /// unmodelled bias.
    pub accel_noise_density: f64,
    /// Motion-capture position standard deviation (m).
    pub mocap_position_std: f64,
    /// Attitude complementary gain per mocap sample, in (0, 1].
    pub attitude_gain: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// GNSS position standard deviation per axis (m).
    pub gnss_position_std: f64,
    /// Gyro white-noise density (rad/s/√Hz), for the attitude variance.
    pub gyro_noise_density: f64,
    /// Motion-capture attitude standard deviation per axis (rad), for the attitude variance.
    pub mocap_attitude_std: f64,
}

impl Default for MocapImuParams {
    fn default() -> Self {
        Self {
            accel_noise_density: 0.05,
            mocap_position_std: 1e-3,
            attitude_gain: 0.05,
            gravity: GRAVITY,
            gnss_position_std: 0.02,
            gyro_noise_density: 7e-5,
            mocap_attitude_std: 5e-4,
        }
    }
}

/// IMU + motion-capture filter; see the module docs.
#[derive(Debug, Clone)]
pub struct MocapImuFilter {
    params: MocapImuParams,
    p: Vector3<f64>,
    v: Vector3<f64>,
    q: UnitQuaternion<f64>,
    w: Vector3<f64>,
    /// Shared per-axis covariance of `[p, v]`.
    cov: Matrix2<f64>,
    /// Attitude error variance per axis (rad²).
    att_var: f64,
    t: Option<f64>,
    initialised: bool,
}

impl MocapImuFilter {
    /// A filter that initialises itself on the first mocap sample.
    pub fn new(params: MocapImuParams) -> Self {
        Self {
            params,
            p: Vector3::zeros(),
            v: Vector3::zeros(),
            q: UnitQuaternion::identity(),
            w: Vector3::zeros(),
            cov: Matrix2::new(1.0, 0.0, 0.0, 1.0),
            att_var: 0.1,
            t: None,
            initialised: false,
        }
    }

    /// A filter started at a known state with small covariance.
    pub fn with_initial(params: MocapImuParams, x: &RigidBodyState) -> Self {
        let mut f = Self::new(params);
        f.p = x.p_w;
        f.v = x.v_w;
        f.q = x.q_wb;
        f.w = x.w_b;
        f.cov = Matrix2::new(1e-6, 0.0, 0.0, 1e-6);
        f.att_var = 1e-6;
        f.initialised = true;
        f
    }

    /// Kalman update of `[p, v]` with a position `z` of standard deviation `std` captured at
    /// `t_c` (compared with the estimate moved back to `t_c`).
    fn position_update(&mut self, z: &Vector3<f64>, std: f64, t_c: f64) {
        let r = std.powi(2).max(1e-12);
        let age = self.t.map_or(0.0, |t| (t - t_c).max(0.0));
        let predicted = if age > 0.0 { self.p - self.v * age } else { self.p };
        let s = self.cov[(0, 0)] + r;
        let k = Vector2::new(self.cov[(0, 0)] / s, self.cov[(1, 0)] / s);
        let innov = z - predicted;
        self.p += innov * k[0];
        self.v += innov * k[1];
        // Joseph form for the shared covariance: (I − K H) P (I − K H)ᵀ + K R Kᵀ.
        let ikh = Matrix2::new(1.0 - k[0], 0.0, -k[1], 1.0);
        self.cov = ikh * self.cov * ikh.transpose() + (k * k.transpose()) * r;
    }

    /// Position/velocity standard deviations per axis (m, m/s).
    pub fn std(&self) -> (f64, f64) {
        (self.cov[(0, 0)].sqrt(), self.cov[(1, 1)].sqrt())
    }
}

impl Estimator for MocapImuFilter {
    fn predict(&mut self, imu: &ImuSample) {
        let dt = match self.t {
            Some(t0) if imu.t > t0 => imu.t - t0,
            Some(_) => return,
            None => {
                self.t = Some(imu.t);
                self.w = imu.gyro_b;
                return;
            }
        };
        self.t = Some(imu.t);
        let a = self.q * imu.accel_b - Vector3::new(0.0, 0.0, self.params.gravity);
        self.p += self.v * dt + a * (0.5 * dt * dt);
        self.v += a * dt;
        // Attitude with the mean of the previous and current rate (trapezoid on the body rate).
        self.q = so3::compose(&self.q, &((self.w + imu.gyro_b) * (0.5 * dt)));
        self.w = imu.gyro_b;
        let f = Matrix2::new(1.0, dt, 0.0, 1.0);
        let s = self.params.accel_noise_density.powi(2);
        // Discrete white-acceleration process noise (continuous intensity s).
        let qd = Matrix2::new(s * dt.powi(3) / 3.0, s * dt * dt / 2.0, s * dt * dt / 2.0, s * dt);
        self.cov = f * self.cov * f.transpose() + qd;
        self.att_var += self.params.gyro_noise_density.powi(2) * dt;
    }

    fn correct(&mut self, y: &Measurement) {
        match y {
            Measurement::Mocap(m) => {
                if !self.initialised {
                    self.p = m.p_w;
                    self.q = m.q_wb;
                    self.cov = Matrix2::new(self.params.mocap_position_std.powi(2), 0.0, 0.0, 1.0);
                    self.att_var = self.params.mocap_attitude_std.powi(2);
                    self.initialised = true;
                    return;
                }
                self.position_update(&m.p_w, self.params.mocap_position_std, m.t);
                let k = self.params.attitude_gain;
                let e = so3::log(&(self.q.inverse() * m.q_wb));
                self.q = so3::compose(&self.q, &(e * k));
                self.att_var =
                    (1.0 - k).powi(2) * self.att_var + k * k * self.params.mocap_attitude_std.powi(2);
            }
            Measurement::Gnss(g) if self.initialised => {
                self.position_update(&g.p_w, self.params.gnss_position_std, g.t);
            }
            _ => {}
        }
    }

    fn covariance(&self) -> Option<ErrorCovariance> {
        let mut p = ErrorCovariance::zeros();
        for i in 0..3 {
            p[(i, i)] = self.cov[(0, 0)];
            p[(i, i + 3)] = self.cov[(0, 1)];
            p[(i + 3, i)] = self.cov[(1, 0)];
            p[(i + 3, i + 3)] = self.cov[(1, 1)];
            p[(i + 6, i + 6)] = self.att_var;
        }
        Some(p)
    }

    fn estimate(&self) -> RigidBodyState {
        RigidBodyState { p_w: self.p, v_w: self.v, q_wb: self.q, w_b: self.w }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hitch_core::MocapSample;

    #[test]
    fn tracks_constant_acceleration_without_lag() {
        // Truth: p = ½ a t² along x; IMU reads it exactly, mocap with no noise at 100 Hz.
        let a = 0.8;
        let mut f = MocapImuFilter::with_initial(MocapImuParams::default(), &RigidBodyState::default());
        f.predict(&ImuSample { t: 0.0, gyro_b: Vector3::zeros(), accel_b: Vector3::new(a, 0.0, GRAVITY) });
        for k in 1..=400 {
            let t = k as f64 * 0.005;
            f.predict(&ImuSample { t, gyro_b: Vector3::zeros(), accel_b: Vector3::new(a, 0.0, GRAVITY) });
            if k % 2 == 0 {
                let p = Vector3::new(0.5 * a * t * t, 0.0, 0.0);
                f.correct(&Measurement::Mocap(MocapSample { t, p_w: p, q_wb: UnitQuaternion::identity() }));
            }
        }
        let e = f.estimate();
        assert!((e.v_w.x - a * 2.0).abs() < 1e-9, "v {}", e.v_w.x);
        assert!((e.p_w.x - 0.5 * a * 4.0).abs() < 1e-9);
    }

    #[test]
    fn attitude_converges_to_mocap_and_covariance_stays_consistent() {
        let mut f = MocapImuFilter::new(MocapImuParams { attitude_gain: 0.2, ..Default::default() });
        let q_true = UnitQuaternion::from_euler_angles(0.1, -0.05, 1.0);
        f.correct(&Measurement::Mocap(MocapSample {
            t: 0.0,
            p_w: Vector3::zeros(),
            q_wb: UnitQuaternion::identity(),
        }));
        for k in 1..200 {
            let t = k as f64 * 0.01;
            f.predict(&ImuSample {
                t,
                gyro_b: Vector3::zeros(),
                accel_b: q_true.inverse() * Vector3::new(0.0, 0.0, GRAVITY),
            });
            f.correct(&Measurement::Mocap(MocapSample { t, p_w: Vector3::zeros(), q_wb: q_true }));
        }
        assert!(so3::angle_between(&f.estimate().q_wb, &q_true) < 1e-9);
        let (sp, sv) = f.std();
        assert!(sp > 0.0 && sp < 1e-3 && sv > 0.0 && sv.is_finite());
    }
}
