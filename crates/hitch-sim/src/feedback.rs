//! Where the controller's state comes from: the truth, or an estimator fed by sensors.

use crate::SimError;
use crate::harness::{SimRng, steps_per_period};
use crate::sensors::{Imu, Mocap};
use hitch_core::{Actuation, Environment, Estimator, Measurement, Plant, RigidBodyState, Sensor};

/// What a feedback source sees at one physics step.
#[derive(Debug)]
pub struct StepContext<'a, P: Plant> {
    /// Physics step index.
    pub k: u64,
    /// Time (s).
    pub t: f64,
    /// The plant.
    pub plant: &'a P,
    /// Its true state.
    pub x: &'a P::State,
    /// The actuation being applied.
    pub u: &'a Actuation,
    /// The environment of the step.
    pub env: &'a Environment,
}

/// The state the controller sees. Called every physics step; samples its sensors when due.
pub trait Feedback<P: Plant> {
    /// Convert the sensor periods to physics steps of `dt` seconds; errors if a period does not
    /// divide into whole steps.
    fn bind(&mut self, dt: f64) -> Result<(), SimError> {
        let _ = dt;
        Ok(())
    }
    /// One physics step.
    fn on_step(&mut self, c: &StepContext<'_, P>, rng: &mut SimRng);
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
    fn on_step(&mut self, c: &StepContext<'_, P>, _rng: &mut SimRng) {
        self.x = c.plant.vehicle(c.x);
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
    fn on_step(&mut self, c: &StepContext<'_, P>, rng: &mut SimRng) {
        if c.k.is_multiple_of(self.imu_every)
            && let Some(s) = self.imu.sample(c.t, c.plant, c.x, c.u, c.env, rng)
        {
            self.estimator.predict(&s);
        }
        if c.k.is_multiple_of(self.mocap_every)
            && let Some(m) = self.mocap.sample(c.t, c.plant, c.x, c.u, c.env, rng)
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
}
