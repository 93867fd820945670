//! `[estimator]`: where the controller's state comes from, and the sensors that feed it.
//!
//! `type = "truth"` (default) gives the controller the true state. `type = "mocap_imu"` runs the
//! IMU + motion-capture filter ([`MocapImuFilter`]) on `[estimator.imu]` ([`ImuParams`]) and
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

use super::Scenario;
use super::fields::at;
use crate::SimError;
use crate::feedback::{Aided, Estimated, Scheduled, Truth};
use crate::sensors::{Gnss, Imu, ImuParams, Mocap, MocapParams};
use hitch_core::error::check_range;
use hitch_core::{Controller, FlatReference, ParamError};
use hitch_dynamics::{Multirotor, MultirotorState};
use hitch_estimation::mocap_imu::{MocapImuFilter, MocapImuParams};
use serde::{Deserialize, Serialize};

/// `[estimator]` and its sensors.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSpec {
    /// `"truth"` (ideal state) or `"mocap_imu"` ([`MocapImuFilter`] fed by IMU + mocap).
    #[serde(rename = "type")]
    pub kind: String,
    /// IMU.
    pub imu: ImuParams,
    /// Motion capture.
    pub mocap: MocapParams,
    /// Attitude complementary gain per mocap sample.
    pub attitude_gain: f64,
    /// An RTK-GNSS receiver aiding the filter beside the mocap.
    pub gnss: Option<GnssSpec>,
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self {
            kind: "truth".into(),
            imu: ImuParams::consumer_mems(),
            mocap: MocapParams::optical(),
            attitude_gain: 0.05,
            gnss: None,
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
    fn default() -> Self {
        Self { period: 0.1, latency: 0.0, dropout: 0.0, receiver: Gnss::rtk() }
    }
}

impl EstimatorSpec {
    /// Check the fields (errors name them as in the file: `estimator.imu.period`).
    pub fn validate(&self) -> Result<(), SimError> {
        if self.kind != "truth" && self.kind != "mocap_imu" {
            return Err(ParamError::new(
                "estimator.type",
                format!("{:?}", self.kind),
                "\"truth\" or \"mocap_imu\"",
            )
            .into());
        }
        check_range("estimator.attitude_gain", self.attitude_gain, 1e-6, 1.0)?;
        self.imu.validate().map_err(at("estimator.imu"))?;
        self.mocap.validate().map_err(at("estimator.mocap"))?;
        if let Some(g) = &self.gnss {
            if self.kind != "mocap_imu" {
                return Err(ParamError::new("estimator.gnss", "given", "only with type \"mocap_imu\"").into());
            }
            g.receiver.validate().map_err(at("estimator.gnss.receiver"))?;
            Scheduled::<Gnss, ()>::new(g.receiver, "estimator.gnss", g.period, g.latency, g.dropout)?;
        }
        Ok(())
    }

    /// The periods of the sensors in use, named as in the file, to check against the physics step.
    pub fn periods(&self) -> Vec<(&'static str, f64)> {
        let mut v = Vec::new();
        if self.kind == "mocap_imu" {
            v.push(("estimator.imu.period", self.imu.period));
            v.push(("estimator.mocap.period", self.mocap.period));
            if let Some(g) = &self.gnss {
                v.push(("estimator.gnss.period", g.period));
            }
        }
        v
    }
}

impl Scenario {
    /// Build the feedback the file asks for and go on to the integrator.
    pub(super) fn with_feedback<C>(
        &self,
        quad: Multirotor,
        x0: MultirotorState,
        ctrl: C,
        opts: super::RunOptions,
    ) -> Result<crate::RunResult, SimError>
    where
        C: Controller<Reference = FlatReference, Aux = ()>,
        C::Output: Into<hitch_core::Actuation> + Into<hitch_core::VehicleCommand> + Copy,
    {
        let e = &self.file.estimator;
        if e.kind != "mocap_imu" {
            return self.with_integrator(quad, x0, ctrl, Truth::default(), opts);
        }
        let imu = Imu::new(e.imu).map_err(at("estimator.imu"))?;
        let mocap = Mocap::new(e.mocap).map_err(at("estimator.mocap"))?;
        let mut params = MocapImuParams {
            mocap_position_std: e.mocap.position_std.max(1e-4),
            attitude_gain: e.attitude_gain,
            ..Default::default()
        };
        match &e.gnss {
            None => {
                let filter = MocapImuFilter::with_initial(params, &self.initial);
                self.with_integrator(quad, x0, ctrl, Estimated::new(filter, imu, mocap), opts)
            }
            Some(g) => {
                // Each aiding sensor on its own stream; the mocap keeps its own latency queue.
                let r = &g.receiver;
                params.gnss_position_std = r.horizontal_std.max(r.vertical_std).max(1e-3);
                params.gyro_noise_density = e.imu.gyro_noise_density;
                params.mocap_attitude_std = e.mocap.attitude_std;
                let period = e.mocap.period;
                let aiding = (
                    Scheduled::new(mocap, "estimator.mocap", period, 0.0, 0.0)?,
                    Scheduled::new(*r, "estimator.gnss", g.period, g.latency, g.dropout)?,
                );
                let filter = MocapImuFilter::with_initial(params, &self.initial);
                self.with_integrator(quad, x0, ctrl, Aided::new(filter, imu, aiding), opts)
            }
        }
    }
}
