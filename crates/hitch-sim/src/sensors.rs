//! Sensors: ideal state, IMU, motion capture, GNSS, compass, and plant-signal sensors for the
//! capability mechanism. Every noise draw comes from the RNG the harness hands in (each sensor's
//! own stream, see [`crate::rng`]).

use hitch_core::error::{check_non_negative, check_positive, check_vec3};
use hitch_core::so3;
use hitch_core::{
    GnssSample, HeadingSample, ImuSample, MocapSample, ParamError, Plant, Provides, RigidBodyState, Sensor,
    SensorContext, SensorOf, Signal,
};
use nalgebra::Vector3;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::marker::PhantomData;

/// Three independent standard normal draws.
pub fn normal3<R: Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    Vector3::new(StandardNormal.sample(rng), StandardNormal.sample(rng), StandardNormal.sample(rng))
}

/// The true rigid-body state, without noise.
#[derive(Debug, Clone, Copy, Default)]
pub struct IdealState;

impl<P: Plant> Sensor<P> for IdealState {
    type Out = RigidBodyState;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, _rng: &mut R) -> Option<RigidBodyState> {
        Some(c.plant.vehicle(c.x))
    }
}

/// The true value of a plant-specific signal `S`. Compiles only for plants that provide `S`.
#[derive(Debug, Clone, Copy)]
pub struct TruthSignal<S>(PhantomData<S>);

impl<S> Default for TruthSignal<S> {
    fn default() -> Self {
        Self(PhantomData)
    }
}

impl<S: Signal, P: Provides<S>> Sensor<P> for TruthSignal<S> {
    type Out = S::Data;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, _rng: &mut R) -> Option<S::Data> {
        Some(c.plant.signal(c.t, c.x))
    }
}

impl<S: Signal, P: Provides<S>> SensorOf<P> for TruthSignal<S> {
    type Signal = S;
}

/// IMU noise parameters (continuous-time densities, as on a datasheet / Kalibr config) and the
/// sample period (Kalibr's `update_rate`, inverted). Read from a scenario file's
/// `[estimator.imu]` as they are (`lever_arm` for `lever_arm_b`); missing fields take
/// [`ImuParams::consumer_mems`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "ImuParams::consumer_mems")]
pub struct ImuParams {
    /// Sample period (s).
    pub period: f64,
    /// Gyro white-noise density (rad/s/√Hz).
    pub gyro_noise_density: f64,
    /// Gyro bias random walk (rad/s²/√Hz).
    pub gyro_bias_random_walk: f64,
    /// Accelerometer white-noise density (m/s²/√Hz).
    pub accel_noise_density: f64,
    /// Accelerometer bias random walk (m/s³/√Hz).
    pub accel_bias_random_walk: f64,
    /// IMU position in the body frame relative to the centre of mass (m).
    #[serde(rename = "lever_arm", with = "crate::serde_units::vec3")]
    pub lever_arm_b: Vector3<f64>,
    /// Turn-on gyro bias, 1σ per axis (rad/s), drawn at the first sample; 0: calibrated at
    /// start-up.
    pub gyro_bias_std: f64,
    /// Turn-on accelerometer bias, 1σ per axis (m/s²), drawn at the first sample.
    pub accel_bias_std: f64,
}

impl ImuParams {
    /// A consumer MEMS IMU (ICM-20602 class: gyro 0.004 °/s/√Hz ≈ 7e-5 rad/s/√Hz, accel 100
    /// µg/√Hz ≈ 1e-3 m/s²/√Hz; bias random walks as in typical Kalibr configurations),
    /// sampled at 200 Hz.
    pub fn consumer_mems() -> Self {
        Self {
            period: 0.005,
            gyro_noise_density: 7.0e-5,
            gyro_bias_random_walk: 4.0e-6,
            accel_noise_density: 1.0e-3,
            accel_bias_random_walk: 4.0e-5,
            lever_arm_b: Vector3::zeros(),
            gyro_bias_std: 0.0,
            accel_bias_std: 0.0,
        }
    }

    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("period", self.period)?;
        check_non_negative("gyro_noise_density", self.gyro_noise_density)?;
        check_non_negative("gyro_bias_random_walk", self.gyro_bias_random_walk)?;
        check_non_negative("accel_noise_density", self.accel_noise_density)?;
        check_non_negative("accel_bias_random_walk", self.accel_bias_random_walk)?;
        check_non_negative("gyro_bias_std", self.gyro_bias_std)?;
        check_non_negative("accel_bias_std", self.accel_bias_std)?;
        check_vec3("lever_arm", &self.lever_arm_b, false)
    }
}

/// An IMU sampled every `params.period` seconds: white noise `σ_d = σ_c/√Δt`, biases that random-walk
/// with `σ_b √Δt` per sample, and the lever-arm terms `ẇ × r + w × (w × r)` of the specific
/// force (with `ẇ` from the difference of consecutive rate samples).
#[derive(Debug, Clone)]
pub struct Imu {
    params: ImuParams,
    period: f64,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    last_w: Option<Vector3<f64>>,
}

impl Imu {
    /// An IMU sampled every `params.period` seconds, biases starting at zero.
    pub fn new(params: ImuParams) -> Result<Self, ParamError> {
        params.validate()?;
        let period = params.period;
        Ok(Self { params, period, gyro_bias: Vector3::zeros(), accel_bias: Vector3::zeros(), last_w: None })
    }
    /// Sample period (s).
    pub fn period(&self) -> f64 {
        self.period
    }
    /// The current true gyro bias (rad/s), for estimator tests.
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.gyro_bias
    }
    /// The current true accelerometer bias (m/s²).
    pub fn accel_bias(&self) -> Vector3<f64> {
        self.accel_bias
    }
}

impl<P: Plant> Sensor<P> for Imu {
    type Out = ImuSample;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, rng: &mut R) -> Option<ImuSample> {
        let p = &self.params;
        let dt = self.period;
        let body = c.plant.vehicle(c.x);
        let w = body.w_b;
        if self.last_w.is_none() && (p.gyro_bias_std > 0.0 || p.accel_bias_std > 0.0) {
            // Turn-on biases, drawn only when asked for so that the noise sequence of an IMU
            // without them stays as it was.
            self.gyro_bias += normal3(rng) * p.gyro_bias_std;
            self.accel_bias += normal3(rng) * p.accel_bias_std;
        }
        let dw = self.last_w.map(|w0| (w - w0) / dt).unwrap_or_else(Vector3::zeros);
        self.last_w = Some(w);
        let r = p.lever_arm_b;
        let f = c.plant.specific_force_b(c.t, c.x, c.u, c.env) + dw.cross(&r) + w.cross(&w.cross(&r));
        self.gyro_bias += normal3(rng) * (p.gyro_bias_random_walk * dt.sqrt());
        self.accel_bias += normal3(rng) * (p.accel_bias_random_walk * dt.sqrt());
        let gyro_b = w + self.gyro_bias + normal3(rng) * (p.gyro_noise_density / dt.sqrt());
        let accel_b = f + self.accel_bias + normal3(rng) * (p.accel_noise_density / dt.sqrt());
        Some(ImuSample { t: c.t, gyro_b, accel_b })
    }
}

/// Motion-capture rate, noise and latency. Read from a scenario file's `[estimator.mocap]` as
/// they are; missing fields take [`MocapParams::optical`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "MocapParams::optical")]
pub struct MocapParams {
    /// Sample period (s).
    pub period: f64,
    /// Position noise standard deviation per axis (m).
    pub position_std: f64,
    /// Attitude noise standard deviation per axis of the rotation vector (rad).
    pub attitude_std: f64,
    /// Latency from capture to delivery (s), ≥ 0.
    pub latency: f64,
}

impl MocapParams {
    /// A typical optical system (Vicon/OptiTrack class): 100 Hz, 1 mm, 0.5 mrad, no latency.
    pub fn optical() -> Self {
        Self { period: 0.01, position_std: 1e-3, attitude_std: 5e-4, latency: 0.0 }
    }
    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("period", self.period)?;
        check_non_negative("position_std", self.position_std)?;
        check_non_negative("attitude_std", self.attitude_std)?;
        check_non_negative("latency", self.latency)?;
        Ok(())
    }
}

/// Motion capture: noisy pose captured at the sampling instant and delivered `latency` later.
#[derive(Debug, Clone)]
pub struct Mocap {
    params: MocapParams,
    queue: VecDeque<MocapSample>,
}

impl Mocap {
    /// A motion-capture sensor.
    pub fn new(params: MocapParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { params, queue: VecDeque::new() })
    }
    /// Sample period (s).
    pub fn period(&self) -> f64 {
        self.params.period
    }
}

impl<P: Plant> Sensor<P> for Mocap {
    type Out = MocapSample;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, rng: &mut R) -> Option<MocapSample> {
        let t = c.t;
        let b = c.plant.vehicle(c.x);
        let p_w = b.p_w + normal3(rng) * self.params.position_std;
        let q_wb = so3::compose(&b.q_wb, &(normal3(rng) * self.params.attitude_std));
        self.queue.push_back(MocapSample { t, p_w, q_wb });
        // Deliver the newest sample whose latency has elapsed; older ones are superseded.
        let mut out = None;
        while let Some(front) = self.queue.front() {
            if front.t + self.params.latency <= t + 1e-12 {
                out = self.queue.pop_front();
            } else {
                break;
            }
        }
        out
    }
}

/// GNSS position and velocity in the local ENU frame, with white noise per axis: the antenna
/// at `lever_arm_b` from the centre of mass. The fix type sets the accuracy ([`Gnss::rtk`],
/// [`Gnss::standard`]); the receiver reports it with each fix (`std_p_w`, like u-blox's
/// `hAcc`/`vAcc`) unless `report_accuracy` is off. Outliers (a jump of `outlier_magnitude` in a
/// random direction, with probability `outlier_probability` per fix) and an outage window are
/// modelled here; latency and random dropout are the [`crate::feedback::Scheduled`] wrapper's.
/// Read from a scenario file as it is (`lever_arm` for `lever_arm_b`); missing fields take
/// [`Gnss::rtk`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "Gnss::rtk")]
pub struct Gnss {
    /// Horizontal position noise, 1σ per axis (m); RTK fixed: ~0.01–0.02 m.
    pub horizontal_std: f64,
    /// Vertical position noise, 1σ (m); RTK fixed: ~0.02–0.03 m.
    pub vertical_std: f64,
    /// Velocity noise, 1σ per axis (m/s); `None`: no velocity output.
    pub velocity_std: Option<f64>,
    /// Antenna position in the body frame (m).
    #[serde(rename = "lever_arm", with = "crate::serde_units::vec3")]
    pub lever_arm_b: Vector3<f64>,
    /// Report the accuracy with each fix (`GnssSample::std_p_w`, `std_v`).
    pub report_accuracy: bool,
    /// Probability that a fix is an outlier, in [0, 1).
    pub outlier_probability: f64,
    /// Size of an outlier's jump (m).
    pub outlier_magnitude: f64,
    /// No fix in `[start, end)` (s): an outage (a bridge, an urban canyon).
    pub outage: Option<[f64; 2]>,
    /// Plant one outlier: the first fix taken at or after this time (s) jumps by
    /// `outlier_magnitude` in a random direction (then this is cleared).
    pub outlier_at: Option<f64>,
    /// Outliers planted so far (not read from files).
    #[serde(skip)]
    pub outliers_planted: u64,
}

impl Gnss {
    /// An RTK-fixed receiver as in the Freyja paper (Sec. IV, u-blox ZED-F9P: "about 2 cm
    /// horizontal and 3 cm vertical"); velocity 0.05 m/s (the ZED-F9P datasheet's speed
    /// accuracy).
    pub fn rtk() -> Self {
        Self {
            horizontal_std: 0.02,
            vertical_std: 0.03,
            velocity_std: Some(0.05),
            lever_arm_b: Vector3::zeros(),
            report_accuracy: true,
            outlier_probability: 0.0,
            outlier_magnitude: 10.0,
            outage: None,
            outlier_at: None,
            outliers_planted: 0,
        }
    }
    /// A standard (single-point, no corrections) fix: 1.5 m horizontal, 3 m vertical, 0.1 m/s
    /// (typical u-blox M8/M9 CEP-class accuracy, stated as 1σ).
    pub fn standard() -> Self {
        Self { horizontal_std: 1.5, vertical_std: 3.0, velocity_std: Some(0.1), ..Self::rtk() }
    }
    /// Validate the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_non_negative("horizontal_std", self.horizontal_std)?;
        check_non_negative("vertical_std", self.vertical_std)?;
        if let Some(v) = self.velocity_std {
            check_non_negative("velocity_std", v)?;
        }
        if !(0.0..1.0).contains(&self.outlier_probability) {
            return Err(ParamError::new(
                "outlier_probability",
                self.outlier_probability,
                "a probability in [0, 1)",
            ));
        }
        check_non_negative("outlier_magnitude", self.outlier_magnitude)?;
        if let Some([a, b]) = self.outage
            && !(a.is_finite() && b.is_finite() && a <= b)
        {
            return Err(ParamError::new(
                "outage",
                format!("[{a}, {b}]"),
                "[start, end] with start <= end (s)",
            ));
        }
        if let Some(t) = self.outlier_at {
            hitch_core::error::check_finite("outlier_at", t)?;
        }
        check_vec3("lever_arm", &self.lever_arm_b, false)
    }
}

impl<P: Plant> Sensor<P> for Gnss {
    type Out = GnssSample;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, rng: &mut R) -> Option<GnssSample> {
        let b = c.plant.vehicle(c.x);
        // Every draw happens on every fix, so the noise sequence does not depend on outliers
        // or outages.
        let n = normal3(rng);
        let nv = normal3(rng);
        let mut outlier = rng.random::<f64>() < self.outlier_probability;
        let dir = normal3(rng);
        if let Some([a, e]) = self.outage
            && c.t >= a
            && c.t < e
        {
            return None;
        }
        if self.outlier_at.is_some_and(|t0| c.t >= t0) {
            outlier = true;
            self.outlier_at = None;
        }
        let (h, v) = (self.horizontal_std, self.vertical_std);
        let mut p = b.p_w + b.q_wb * self.lever_arm_b + Vector3::new(n.x * h, n.y * h, n.z * v);
        if outlier && dir.norm() > 0.0 {
            p += dir.normalize() * self.outlier_magnitude;
            self.outliers_planted += 1;
        }
        let v_w = self.velocity_std.map(|s| b.v_w + b.q_wb * b.w_b.cross(&self.lever_arm_b) + nv * s);
        let (std_p_w, std_v) = if self.report_accuracy {
            (Some(Vector3::new(h, h, v)), self.velocity_std)
        } else {
            (None, None)
        };
        Some(GnssSample { t: c.t, p_w: p, v_w, std_p_w, std_v })
    }
}

/// A compass (magnetometer heading, or dual-antenna GNSS heading) with white noise. Read from
/// a scenario file's `[estimator.compass]` with its schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Compass {
    /// Heading noise, 1σ (rad).
    pub std: f64,
}

impl<P: Plant> Sensor<P> for Compass {
    type Out = HeadingSample;
    fn sample<R: Rng + ?Sized>(&mut self, c: &SensorContext<'_, P>, rng: &mut R) -> Option<HeadingSample> {
        let n: f64 = StandardNormal.sample(rng);
        Some(HeadingSample { t: c.t, yaw: c.plant.vehicle(c.x).yaw() + n * self.std })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hitch_core::{Actuation, Environment};
    use hitch_dynamics::{Multirotor, params};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn imu_noise_statistics_match_the_densities() {
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let x = quad.hover_state(Vector3::zeros());
        let u = Actuation::Rotors(quad.hover_thrusts());
        let mut p = ImuParams::consumer_mems();
        p.gyro_bias_random_walk = 0.0;
        p.accel_bias_random_walk = 0.0;
        let dt = 0.005;
        p.period = dt;
        let mut imu = Imu::new(p).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 20_000;
        let (mut s2g, mut s2a) = (0.0, 0.0);
        for i in 0..n {
            let env = Environment::default();
            let c = SensorContext { t: i as f64 * dt, plant: &quad, x: &x, u: &u, env: &env };
            let s = Sensor::<Multirotor>::sample(&mut imu, &c, &mut rng).unwrap();
            s2g += s.gyro_b.x * s.gyro_b.x;
            s2a += (s.accel_b.z - hitch_core::GRAVITY).powi(2);
        }
        let (sg, sa) = ((s2g / n as f64).sqrt(), (s2a / n as f64).sqrt());
        // Expected σ_c/√Δt; 20 000 samples give a ~0.5 % standard error on σ.
        assert!((sg / (7e-5 / dt.sqrt()) - 1.0).abs() < 0.03, "gyro σ {sg}");
        assert!((sa / (1e-3 / dt.sqrt()) - 1.0).abs() < 0.03, "accel σ {sa}");
    }

    #[test]
    fn turn_on_biases_are_drawn_once_with_their_sigma() {
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let x = quad.hover_state(Vector3::zeros());
        let (u, env) = (Actuation::Rotors(quad.hover_thrusts()), Environment::default());
        let p = ImuParams {
            gyro_bias_random_walk: 0.0,
            accel_bias_random_walk: 0.0,
            gyro_bias_std: 0.005,
            accel_bias_std: 0.05,
            ..ImuParams::consumer_mems()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 4000;
        let (mut sg, mut sa) = (0.0, 0.0);
        for _ in 0..n {
            let mut imu = Imu::new(p).unwrap();
            for k in 0..3 {
                let c = SensorContext { t: k as f64 * p.period, plant: &quad, x: &x, u: &u, env: &env };
                Sensor::<Multirotor>::sample(&mut imu, &c, &mut rng).unwrap();
                if k == 0 {
                    sg += imu.gyro_bias().norm_squared();
                    sa += imu.accel_bias().norm_squared();
                }
            }
            // Drawn at the first sample only: without a random walk the bias then stays.
            let b0 = imu.gyro_bias();
            let c = SensorContext { t: 1.0, plant: &quad, x: &x, u: &u, env: &env };
            Sensor::<Multirotor>::sample(&mut imu, &c, &mut rng).unwrap();
            assert_eq!(imu.gyro_bias(), b0);
        }
        // E|b|² = 3σ²; 4000 draws of 3 axes: 1.3 % standard error on σ.
        let (sg, sa) = ((sg / (3.0 * n as f64)).sqrt(), (sa / (3.0 * n as f64)).sqrt());
        assert!((sg / 0.005 - 1.0).abs() < 0.05, "gyro turn-on σ {sg}");
        assert!((sa / 0.05 - 1.0).abs() < 0.05, "accel turn-on σ {sa}");
    }

    #[test]
    fn a_planted_outlier_jumps_by_its_magnitude_once() {
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let x = quad.hover_state(Vector3::new(1.0, 2.0, 3.0));
        let (u, env) = (Actuation::default(), Environment::default());
        let mut g = Gnss { horizontal_std: 0.0, vertical_std: 0.0, outlier_at: Some(0.45), ..Gnss::rtk() };
        g.validate().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut jumps = Vec::new();
        for k in 0..20 {
            let c = SensorContext { t: k as f64 * 0.1, plant: &quad, x: &x, u: &u, env: &env };
            let s = Sensor::<Multirotor>::sample(&mut g, &c, &mut rng).unwrap();
            jumps.push((c.t, (s.p_w - x.body.p_w).norm()));
        }
        let big: Vec<_> = jumps.iter().filter(|(_, d)| *d > 1e-9).collect();
        assert_eq!(big.len(), 1, "{jumps:?}");
        assert!((big[0].0 - 0.5).abs() < 1e-12 && (big[0].1 - 10.0).abs() < 1e-9, "{big:?}");
        assert_eq!(g.outliers_planted, 1);
    }

    #[test]
    fn mocap_latency_delays_delivery() {
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let mut x = quad.hover_state(Vector3::zeros());
        let mut m =
            Mocap::new(MocapParams { period: 0.01, position_std: 0.0, attitude_std: 0.0, latency: 0.02 })
                .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let u = Actuation::default();
        let env = Environment::default();
        let mut got = vec![];
        for k in 0..10 {
            let t = k as f64 * 0.01;
            x.body.p_w.x = t; // position encodes the capture time
            let c = SensorContext { t, plant: &quad, x: &x, u: &u, env: &env };
            if let Some(s) = Sensor::<Multirotor>::sample(&mut m, &c, &mut rng) {
                got.push((t, s.t, s.p_w.x));
            }
        }
        assert_eq!(got.first().map(|g| g.0), Some(0.02));
        for (t_arrive, t_cap, px) in got {
            assert!((t_arrive - t_cap - 0.02).abs() < 1e-12);
            assert!((px - t_cap).abs() < 1e-12);
        }
    }
}
