//! `[estimator]`: where the controller's state comes from, and the sensors that feed it.
//!
//! `type = "truth"` (default) gives the controller the true state. `type = "mocap_imu"` runs the
//! IMU + motion-capture filter ([`MocapImuFilter`](hitch_estimation::mocap_imu::MocapImuFilter)) on `[estimator.imu]` ([`ImuParams`]) and
//! `[estimator.mocap]` ([`MocapParams`]), each read as the sensor's own parameter struct. An
//! optional `[estimator.gnss]` adds an RTK-GNSS receiver as a second aiding sensor with its own
//! period, latency and dropout (`[estimator.gnss.receiver]` is a [`Gnss`]):
//!
//! ```toml
//! [estimator]
//! type = "mocap_imu"
//! [estimator.imu]
//! period = 0.005
//! [estimator.mocap]
//! period = 0.02
//! latency = 0.02
//! [estimator.gnss]
//! period = 0.1
//! latency = 0.1
//! dropout = 0.1
//! [estimator.gnss.receiver]
//! horizontal_std = 0.02
//! vertical_std = 0.03
//! ```
//!
//! `type = "eskf"` runs the error-state EKF ([`Eskf`](hitch_estimation::eskf::Eskf)) on the IMU, the GNSS receiver of
//! `[estimator.gnss]` (required; default RTK at 5 Hz as in the Freyja paper) and an optional
//! `[estimator.compass]` (period, latency, `std` in rad). The filter is told the IMU's noise
//! densities and the compass σ; the GNSS σ comes with each fix (the receiver reports it). Late
//! fixes are fused at their capture time (`history` s are kept); `gate_probability` sets the
//! chi-square innovation gate; `initial_std` the initial covariance, and `initial_error = true`
//! starts the filter off the truth by an error drawn from it (for Monte Carlo consistency):
//!
//! ```toml
//! [estimator]
//! type = "eskf"
//! gate_probability = 0.999
//! [estimator.gnss]
//! period = 0.2
//! latency = 0.08
//! [estimator.gnss.receiver]
//! outlier_probability = 0.01
//! [estimator.compass]
//! period = 0.1
//! std = 0.03
//! ```

use crate::fields::at;
use hitch_core::ParamError;
use hitch_core::error::check_range;
use hitch_estimation::eskf::EskfParams;
use hitch_sim::SimError;
use hitch_sim::feedback::Scheduled;
use hitch_sim::sensors::{Compass, Gnss, ImuParams, MocapParams};
use serde::{Deserialize, Serialize};

/// `[estimator]` and its sensors.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSpec {
    /// `"truth"` (ideal state), `"mocap_imu"` ([`MocapImuFilter`](hitch_estimation::mocap_imu::MocapImuFilter) fed by IMU + mocap) or
    /// `"eskf"` ([`Eskf`](hitch_estimation::eskf::Eskf) fed by IMU + GNSS + optional compass).
    #[serde(rename = "type")]
    pub kind: String,
    /// IMU.
    pub imu: ImuParams,
    /// Motion capture.
    pub mocap: MocapParams,
    /// Attitude complementary gain per mocap sample.
    pub attitude_gain: f64,
    /// A GNSS receiver aiding the filter (beside the mocap for `mocap_imu`).
    pub gnss: Option<GnssSpec>,
    /// A compass (`eskf`).
    pub compass: Option<CompassSpec>,
    /// `eskf`: probability of the chi-square innovation gate, in (0, 1).
    pub gate_probability: f64,
    /// `eskf`: history kept for late measurements (s).
    pub history: f64,
    /// `eskf`: initial σ of `[δp, δv, δθ, δb_a, δb_g]` (m, m/s, rad, m/s², rad/s); default
    /// [`EskfParams::default`]'s.
    pub initial_std: Option<[f64; 5]>,
    /// `eskf`: start the filter off the true state by an error drawn from its initial
    /// covariance (position, velocity, attitude; the biases start at zero, so their error is
    /// the IMU's turn-on bias, `imu.gyro_bias_std`, `imu.accel_bias_std`), from its own random
    /// stream. What a Monte Carlo consistency check needs: the truth then follows the filter's
    /// prior. Default false: the filter starts on the truth.
    pub initial_error: bool,
}

/// `[estimator.compass]`: a heading sensor ([`Compass`]) on a schedule.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CompassSpec {
    /// Sample period (s).
    pub period: f64,
    /// Delivery latency (s).
    pub latency: f64,
    /// Heading noise, 1σ (rad).
    pub std: f64,
}

impl CompassSpec {
    /// The compass on its schedule; validated.
    pub fn scheduled(&self) -> Result<Scheduled<Compass, hitch_core::HeadingSample>, ParamError> {
        Scheduled::new(Compass { std: self.std }, "estimator.compass", self.period, self.latency, 0.0)
    }
}

impl Default for CompassSpec {
    /// 10 Hz, no latency, 0.05 rad (≈3°, a calibrated magnetometer away from iron).
    fn default() -> Self {
        Self { period: 0.1, latency: 0.0, std: 0.05 }
    }
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self {
            kind: "truth".into(),
            imu: ImuParams::consumer_mems(),
            mocap: MocapParams::optical(),
            attitude_gain: 0.05,
            gnss: None,
            compass: None,
            gate_probability: 0.999,
            history: 0.5,
            initial_std: None,
            initial_error: false,
        }
    }
}

/// `[estimator.gnss]`: when the receiver's fixes are taken, how late they arrive and how many
/// are lost; `[estimator.gnss.receiver]` is the receiver ([`Gnss`], default [`Gnss::rtk`]).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GnssSpec {
    /// Sample period (s).
    pub period: f64,
    /// Delivery latency (s).
    pub latency: f64,
    /// Probability that a fix is lost, in [0, 1).
    pub dropout: f64,
    /// The receiver.
    pub receiver: Gnss,
}

impl Default for GnssSpec {
    /// 5 Hz (the Freyja paper's RTK rate), no latency, no dropout, [`Gnss::rtk`].
    fn default() -> Self {
        Self { period: 0.2, latency: 0.0, dropout: 0.0, receiver: Gnss::rtk() }
    }
}

impl EstimatorSpec {
    /// Check the fields (errors name them as in the file: `estimator.imu.period`).
    pub fn validate(&self) -> Result<(), SimError> {
        if !["truth", "mocap_imu", "eskf"].contains(&self.kind.as_str()) {
            return Err(ParamError::new(
                "estimator.type",
                format!("{:?}", self.kind),
                "\"truth\", \"mocap_imu\" or \"eskf\"",
            )
            .into());
        }
        if self.kind == "eskf" && self.gnss.is_none() {
            return Err(ParamError::new(
                "estimator.gnss",
                "missing",
                "a [estimator.gnss] section (type \"eskf\")",
            )
            .into());
        }
        if let Some(c) = &self.compass {
            if self.kind != "eskf" {
                return Err(ParamError::new("estimator.compass", "given", "only with type \"eskf\"").into());
            }
            hitch_core::error::check_positive("estimator.compass.std", c.std)?;
            c.scheduled()?;
        }
        check_range("estimator.attitude_gain", self.attitude_gain, 1e-6, 1.0)?;
        self.imu.validate().map_err(at("estimator.imu"))?;
        self.mocap.validate().map_err(at("estimator.mocap"))?;
        if let Some(g) = &self.gnss {
            if self.kind == "truth" {
                return Err(ParamError::new(
                    "estimator.gnss",
                    "given",
                    "only with type \"mocap_imu\" or \"eskf\"",
                )
                .into());
            }
            g.receiver.validate().map_err(at("estimator.gnss.receiver"))?;
            Scheduled::<Gnss, ()>::new(g.receiver, "estimator.gnss", g.period, g.latency, g.dropout)?;
        }
        if self.kind == "eskf" {
            self.eskf_params().validate().map_err(at("estimator"))?;
        } else if self.initial_std.is_some() || self.initial_error {
            let field = if self.initial_error { "estimator.initial_error" } else { "estimator.initial_std" };
            return Err(ParamError::new(field, "given", "only with type \"eskf\"").into());
        }
        Ok(())
    }

    /// The periods of the sensors in use, named as in the file, to check against the physics step.
    pub fn periods(&self) -> Vec<(&'static str, f64)> {
        let mut v = Vec::new();
        if self.kind != "truth" {
            v.push(("estimator.imu.period", self.imu.period));
            if self.kind == "mocap_imu" {
                v.push(("estimator.mocap.period", self.mocap.period));
            }
            if let Some(g) = &self.gnss {
                v.push(("estimator.gnss.period", g.period));
            }
            if let Some(c) = &self.compass {
                v.push(("estimator.compass.period", c.period));
            }
        }
        v
    }

    /// The ESKF's tuning: the IMU's noise as configured, the receiver's σ (used when a fix
    /// reports none), the compass σ, the gate and the history.
    pub fn eskf_params(&self) -> EskfParams {
        let mut p = EskfParams {
            accel_noise_density: self.imu.accel_noise_density,
            gyro_noise_density: self.imu.gyro_noise_density,
            accel_bias_random_walk: self.imu.accel_bias_random_walk,
            gyro_bias_random_walk: self.imu.gyro_bias_random_walk,
            gate_probability: Some(self.gate_probability),
            history: self.history,
            ..EskfParams::default()
        };
        if let Some(g) = &self.gnss {
            let r = &g.receiver;
            p.gnss_horizontal_std = r.horizontal_std.max(1e-4);
            p.gnss_vertical_std = r.vertical_std.max(1e-4);
            p.gnss_velocity_std = r.velocity_std.unwrap_or(0.1).max(1e-4);
            p.gnss_lever_arm_b = r.lever_arm_b;
        }
        if let Some(c) = &self.compass {
            p.heading_std = c.std;
        }
        if let Some(s) = self.initial_std {
            p.initial_std = s;
        }
        p
    }

    /// The state the ESKF starts from: `truth`, or with [`EstimatorSpec::initial_error`] the
    /// truth offset by `[δp, δv, δθ]` drawn from the initial covariance on the
    /// [`hitch_sim::rng::Stream::Initial`] stream of `seed` (`p̂ = p − δp`, `R̂ = R Exp(−δθ)`: the
    /// error convention of [`hitch_core::estimate::state_error`]).
    pub fn initial_estimate(
        &self,
        truth: &hitch_core::RigidBodyState,
        seed: u64,
    ) -> hitch_core::RigidBodyState {
        if !self.initial_error {
            return *truth;
        }
        use rand_distr::{Distribution, StandardNormal};
        let s = self.eskf_params().initial_std;
        let mut rng = hitch_sim::rng::Stream::Initial.rng(seed);
        let mut draw = |sigma: f64| {
            let n: nalgebra::Vector3<f64> =
                nalgebra::Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng));
            n * sigma
        };
        let (dp, dv, dth) = (draw(s[0]), draw(s[1]), draw(s[2]));
        let mut x = *truth;
        x.p_w -= dp;
        x.v_w -= dv;
        x.q_wb = truth.q_wb * nalgebra::UnitQuaternion::from_scaled_axis(-dth);
        x
    }
}
