//! Where the controller's state comes from: the truth, or an estimator fed by sensors.
//!
//! - [`Truth`]: the true rigid-body state at the physics rate.
//! - [`NoisyTruth`]: the true state with white Gaussian noise on position, velocity, attitude
//!   and body rate (what an estimator's output looks like to a controller, without modelling
//!   the estimator; the tether paper's case c).
//! - [`Estimated`]: an estimator fed by an IMU and motion capture (the shipped `mocap_imu`
//!   scenarios). Both sensors draw from the feedback stream in a fixed order (IMU, then mocap),
//!   which keeps the shipped hover case's numbers.
//! - [`Aided`]: an estimator fed by an IMU and any set of aiding sensors ([`Scheduled`]: each
//!   with its own period, latency and dropout, and its own random stream), e.g. RTK-GNSS plus
//!   motion capture plus a compass.
//!
//! A `Box<dyn Feedback<P>>` is a feedback too (one simulation type for every boxed one).
//!
//! Every feedback exposes the estimator's covariance and health, so probes compute consistency
//! (NEES) per step ([`crate::probe::NeesProbe`]).

use crate::SimError;
use crate::rng::{SimRng, Stream};
use crate::sensors::{Imu, Mocap};
use crate::timing::{due, steps_per_period};
use hitch_core::{
    ErrorCovariance, Estimator, Health, Measurement, ParamError, Plant, RigidBodyState, Sensor, SensorContext,
};
use rand::RngExt;
use std::collections::VecDeque;

/// The state the controller sees. Called every physics step; samples its sensors when due.
pub trait Feedback<P: Plant> {
    /// Convert the sensor periods to physics steps of `dt` seconds (an error if a period does
    /// not divide into whole steps) and seed the sensors' own streams from `seed`.
    fn bind(&mut self, dt: f64, seed: u64) -> Result<(), SimError> {
        let _ = (dt, seed);
        Ok(())
    }
    /// One physics step `k`; `rng` is the feedback stream.
    fn on_step(&mut self, k: u64, c: &SensorContext<'_, P>, rng: &mut SimRng);
    /// The state handed to the controller.
    fn state(&self) -> RigidBodyState;
    /// True when [`Feedback::state`] is an estimate (it is then logged on `/estimate`).
    fn is_estimate(&self) -> bool {
        false
    }
    /// The estimator's error covariance, when it keeps one.
    fn covariance(&self) -> Option<ErrorCovariance> {
        None
    }
    /// The estimator's health.
    fn health(&self) -> Health {
        Health::Ok
    }
    /// The estimator's named values ([`Estimator::diagnostics`]).
    fn diagnostics(&self, out: &mut Vec<(&'static str, f64)>) {
        let _ = out;
    }
}

/// Any feedback behind a box: a simulation generic over its feedback is compiled once for all
/// the boxed ones (hitch's scenario files box their estimators, which then cost one indirect
/// call per physics step beside the IMU's draws and the filter's prediction).
impl<P: Plant> Feedback<P> for Box<dyn Feedback<P>> {
    fn bind(&mut self, dt: f64, seed: u64) -> Result<(), SimError> {
        (**self).bind(dt, seed)
    }
    #[inline]
    fn on_step(&mut self, k: u64, c: &SensorContext<'_, P>, rng: &mut SimRng) {
        (**self).on_step(k, c, rng);
    }
    #[inline]
    fn state(&self) -> RigidBodyState {
        (**self).state()
    }
    fn is_estimate(&self) -> bool {
        (**self).is_estimate()
    }
    fn covariance(&self) -> Option<ErrorCovariance> {
        (**self).covariance()
    }
    fn health(&self) -> Health {
        (**self).health()
    }
    fn diagnostics(&self, out: &mut Vec<(&'static str, f64)>) {
        (**self).diagnostics(out);
    }
}

/// The true rigid-body state (an ideal state sensor at the physics rate).
#[derive(Debug, Clone, Copy, Default)]
pub struct Truth {
    x: RigidBodyState,
}

impl<P: Plant> Feedback<P> for Truth {
    #[inline]
    fn on_step(&mut self, _k: u64, c: &SensorContext<'_, P>, _rng: &mut SimRng) {
        self.x = c.plant.vehicle(c.x);
    }
    fn state(&self) -> RigidBodyState {
        self.x
    }
}

/// The true rigid-body state with independent white Gaussian noise on each part, drawn from
/// the feedback stream at every physics step (the controller sees the draw of its update's
/// step).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoisyTruth {
    /// Position noise (m).
    pub position_std: f64,
    /// Velocity noise (m/s).
    pub velocity_std: f64,
    /// Attitude noise (rad per axis, a body-frame rotation vector).
    pub attitude_std: f64,
    /// Body-rate noise (rad/s).
    pub rate_std: f64,
    #[serde(skip)]
    x: Option<RigidBodyState>,
}

impl NoisyTruth {
    /// Noise of the given standard deviations.
    pub fn new(position_std: f64, velocity_std: f64, attitude_std: f64, rate_std: f64) -> Self {
        Self { position_std, velocity_std, attitude_std, rate_std, x: None }
    }
    /// Check that every standard deviation is finite and non-negative.
    pub fn validate(&self) -> Result<(), ParamError> {
        hitch_core::error::check_all_non_negative(&[
            ("position_std", self.position_std),
            ("velocity_std", self.velocity_std),
            ("attitude_std", self.attitude_std),
            ("rate_std", self.rate_std),
        ])
    }
}

impl<P: Plant> Feedback<P> for NoisyTruth {
    fn on_step(&mut self, _k: u64, c: &SensorContext<'_, P>, rng: &mut SimRng) {
        use crate::sensors::normal3;
        let mut x = c.plant.vehicle(c.x);
        x.p_w += normal3(rng) * self.position_std;
        x.v_w += normal3(rng) * self.velocity_std;
        x.q_wb = hitch_core::so3::compose(&x.q_wb, &(normal3(rng) * self.attitude_std));
        x.w_b += normal3(rng) * self.rate_std;
        self.x = Some(x);
    }
    fn state(&self) -> RigidBodyState {
        self.x.unwrap_or_default()
    }
}

/// An estimator fed by an IMU and motion capture at their own periods.
#[derive(Debug, Clone)]
pub struct Estimated<E> {
    /// The estimator.
    pub estimator: E,
    imu: Imu,
    imu_period: f64,
    mocap: Mocap,
    mocap_period: f64,
    imu_every: u64,
    mocap_every: u64,
}

impl<E: Estimator> Estimated<E> {
    /// The IMU and the mocap, each at its own period ([`crate::sensors::ImuParams::period`],
    /// [`crate::sensors::MocapParams::period`]).
    pub fn new(estimator: E, imu: Imu, mocap: Mocap) -> Self {
        let (imu_period, mocap_period) = (imu.period(), mocap.period());
        Self { estimator, imu, imu_period, mocap, mocap_period, imu_every: 1, mocap_every: 1 }
    }
}

impl<P: Plant, E: Estimator> Feedback<P> for Estimated<E> {
    fn bind(&mut self, dt: f64, _seed: u64) -> Result<(), SimError> {
        self.imu_every = steps_per_period("estimator.imu.period", self.imu_period, dt)?;
        self.mocap_every = steps_per_period("estimator.mocap.period", self.mocap_period, dt)?;
        Ok(())
    }
    fn on_step(&mut self, k: u64, c: &SensorContext<'_, P>, rng: &mut SimRng) {
        if due(k, self.imu_every)
            && let Some(s) = self.imu.sample(c, rng)
        {
            self.estimator.predict(&s);
        }
        if due(k, self.mocap_every)
            && let Some(m) = self.mocap.sample(c, rng)
        {
            self.estimator.correct(&Measurement::Mocap(m));
        }
    }
    fn state(&self) -> RigidBodyState {
        self.estimator.estimate()
    }
    fn is_estimate(&self) -> bool {
        true
    }
    fn covariance(&self) -> Option<ErrorCovariance> {
        self.estimator.covariance()
    }
    fn health(&self) -> Health {
        self.estimator.health()
    }
    fn diagnostics(&self, out: &mut Vec<(&'static str, f64)>) {
        self.estimator.diagnostics(out);
    }
}

/// An aiding sensor on a schedule: sampled every `period`, delivered `latency` later, lost with
/// probability `dropout`. Its noise and its dropouts come from its own random stream.
#[derive(Debug, Clone)]
pub struct Scheduled<S, M> {
    /// The sensor.
    pub sensor: S,
    /// Name for errors and logs (`"gnss"`, `"mocap"`).
    pub name: &'static str,
    /// Sample period (s).
    pub period: f64,
    /// Delivery delay after sampling (s), ≥ 0.
    pub latency: f64,
    /// Probability that a sample is lost, in [0, 1).
    pub dropout: f64,
    every: u64,
    queue: VecDeque<(f64, M)>,
    rng: Option<SimRng>,
    /// Samples delivered so far.
    pub delivered: u64,
    /// Samples lost to dropout so far.
    pub dropped: u64,
}

impl<S, M> Scheduled<S, M> {
    /// `sensor` named `name` every `period` s, delivered after `latency` s, lost with probability
    /// `dropout`; validated.
    pub fn new(
        sensor: S,
        name: &'static str,
        period: f64,
        latency: f64,
        dropout: f64,
    ) -> Result<Self, ParamError> {
        hitch_core::error::check_positive(&format!("{name}.period"), period)?;
        hitch_core::error::check_non_negative(&format!("{name}.latency"), latency)?;
        if !(0.0..1.0).contains(&dropout) {
            return Err(ParamError::new(format!("{name}.dropout"), dropout, "a probability in [0, 1)"));
        }
        Ok(Self {
            sensor,
            name,
            period,
            latency,
            dropout,
            every: 1,
            queue: VecDeque::new(),
            rng: None,
            delivered: 0,
            dropped: 0,
        })
    }
}

/// A set of aiding sensors (a [`Scheduled`] sensor, or a tuple of them).
pub trait AidingSet<P: Plant> {
    /// Resolve periods and seed each sensor's stream (`index` numbers the sensors).
    fn bind(&mut self, dt: f64, seed: u64, index: u32) -> Result<(), SimError>;
    /// Sample what is due at step `k` and hand every measurement that has arrived to `correct`.
    fn step(&mut self, k: u64, c: &SensorContext<'_, P>, correct: &mut dyn FnMut(&Measurement));
}

impl<P, S> AidingSet<P> for Scheduled<S, S::Out>
where
    P: Plant,
    S: Sensor<P>,
    S::Out: Into<Measurement> + Clone,
{
    fn bind(&mut self, dt: f64, seed: u64, index: u32) -> Result<(), SimError> {
        self.every = steps_per_period(&format!("{}.period", self.name), self.period, dt)?;
        self.rng = Some(Stream::Aiding(index).rng(seed));
        Ok(())
    }
    fn step(&mut self, k: u64, c: &SensorContext<'_, P>, correct: &mut dyn FnMut(&Measurement)) {
        if due(k, self.every) {
            let rng = self.rng.get_or_insert_with(|| Stream::Aiding(u32::MAX).rng(0));
            // The dropout draw comes first and always happens, so the noise sequence does not
            // depend on which samples were lost.
            let lost = self.dropout > 0.0 && rng.random::<f64>() < self.dropout;
            if let Some(m) = self.sensor.sample(c, rng) {
                if lost {
                    self.dropped += 1;
                } else {
                    self.queue.push_back((c.t + self.latency, m));
                }
            }
        }
        while let Some((arrive, _)) = self.queue.front() {
            if *arrive > c.t + 1e-12 {
                break;
            }
            let (_, m) = self.queue.pop_front().expect("front exists");
            self.delivered += 1;
            correct(&m.into());
        }
    }
}

macro_rules! tuple_aiding {
    ($($n:ident $idx:tt),+) => {
        impl<P: Plant, $($n: AidingSet<P>),+> AidingSet<P> for ($($n,)+) {
            fn bind(&mut self, dt: f64, seed: u64, index: u32) -> Result<(), SimError> {
                $( self.$idx.bind(dt, seed, index + $idx)?; )+
                Ok(())
            }
            fn step(&mut self, k: u64, c: &SensorContext<'_, P>, correct: &mut dyn FnMut(&Measurement)) {
                $( self.$idx.step(k, c, correct); )+
            }
        }
    };
}
tuple_aiding!(A 0, B 1);
tuple_aiding!(A 0, B 1, C 2);
tuple_aiding!(A 0, B 1, C 2, D 3);

/// An estimator fed by an IMU (the feedback stream) and aiding sensors `A` (each on its own
/// stream); see the module docs.
#[derive(Debug, Clone)]
pub struct Aided<E, A> {
    /// The estimator.
    pub estimator: E,
    imu: Imu,
    imu_period: f64,
    imu_every: u64,
    /// The aiding sensors.
    pub aiding: A,
}

impl<E: Estimator, A> Aided<E, A> {
    /// The IMU at its period ([`crate::sensors::ImuParams::period`]), plus the aiding sensors.
    pub fn new(estimator: E, imu: Imu, aiding: A) -> Self {
        let imu_period = imu.period();
        Self { estimator, imu, imu_period, imu_every: 1, aiding }
    }
}

impl<P: Plant, E: Estimator, A: AidingSet<P>> Feedback<P> for Aided<E, A> {
    fn bind(&mut self, dt: f64, seed: u64) -> Result<(), SimError> {
        self.imu_every = steps_per_period("estimator.imu.period", self.imu_period, dt)?;
        self.aiding.bind(dt, seed, 0)
    }
    fn on_step(&mut self, k: u64, c: &SensorContext<'_, P>, rng: &mut SimRng) {
        if due(k, self.imu_every)
            && let Some(s) = self.imu.sample(c, rng)
        {
            self.estimator.predict(&s);
        }
        let est = &mut self.estimator;
        self.aiding.step(k, c, &mut |m| est.correct(m));
    }
    fn state(&self) -> RigidBodyState {
        self.estimator.estimate()
    }
    fn is_estimate(&self) -> bool {
        true
    }
    fn covariance(&self) -> Option<ErrorCovariance> {
        self.estimator.covariance()
    }
    fn health(&self) -> Health {
        self.estimator.health()
    }
    fn diagnostics(&self, out: &mut Vec<(&'static str, f64)>) {
        self.estimator.diagnostics(out);
    }
}
