//! Where the controller's state comes from: the truth, or an estimator fed by sensors.

use crate::harness::{SimRng, steps_per_period};
use crate::sensors::{Imu, Mocap};
use crate::SimError;
use hitch_core::{Actuation, Environment, Estimator, Measurement, Plant, RigidBodyState, Sensor};

/// The state the controller sees. Called every physics step; samples its sensors when due.
pub trait Feedback<P: Plant> {
    /// Convert the sensor periods to physics steps of `dt` seconds; errors if a period does not
    /// divide into whole steps.
    fn bind(&mut self, dt: f64) -> Result<(), SimError> {
        let _ = dt;
        Ok(())
    }
    /// One physics step `k` at time `t`.
    fn on_step(&mut self, k: u64, t: f64, plant: &P, x: &P::State, u: &Actuation, env: &Environment, rng: &mut SimRng);
    /// The state handed to the controller.
    fn state(&self) -> RigidBodyState;
    /// True when [`Feedback::state`] is an estimate (it is then logged on `/estimate`).
    fn is_estimate(&self) -> bool {
        false
    }
}

/// The true rigid-body state (an ideal state sensor at the physics rate).
#[derive(Debug, Clone, Copy, Default)]
pub struct Truth {
    x: RigidBodyState,
}

impl<P: Plant> Feedback<P> for Truth {
    #[inline]
    fn on_step(&mut self, _k: u64, _t: f64, plant: &P, x: &P::State, _u: &Actuation, _e: &Environment, _r: &mut SimRng) {
        self.x = plant.vehicle(x);
    }
    fn state(&self) -> RigidBodyState {
        self.x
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
    /// IMU every `imu_period` s, mocap every `mocap_period` s.
    pub fn new(estimator: E, imu: Imu, imu_period: f64, mocap: Mocap, mocap_period: f64) -> Self {
        Self { estimator, imu, imu_period, mocap, mocap_period, imu_every: 1, mocap_every: 1 }
    }
}

impl<P: Plant, E: Estimator> Feedback<P> for Estimated<E> {
    fn bind(&mut self, dt: f64) -> Result<(), SimError> {
        self.imu_every = steps_per_period("sensors.imu.period", self.imu_period, dt)?;
        self.mocap_every = steps_per_period("sensors.mocap.period", self.mocap_period, dt)?;
        Ok(())
    }
    fn on_step(&mut self, k: u64, t: f64, plant: &P, x: &P::State, u: &Actuation, env: &Environment, rng: &mut SimRng) {
        if k.is_multiple_of(self.imu_every) {
            if let Some(s) = self.imu.sample(t, plant, x, u, env, rng) {
                self.estimator.predict(&s);
            }
        }
        if k.is_multiple_of(self.mocap_every) {
            if let Some(m) = self.mocap.sample(t, plant, x, u, env, rng) {
                self.estimator.correct(&Measurement::Mocap(m));
            }
        }
    }
    fn state(&self) -> RigidBodyState {
        self.estimator.estimate()
    }
    fn is_estimate(&self) -> bool {
        true
    }
}
