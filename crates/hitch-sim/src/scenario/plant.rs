//! `[plant]`: which plant a scenario flies, and the one place a new plant registers.
//!
//! `kind = "multirotor"` (the default) flies the rigid-body multirotor of `[vehicle]`;
//! `kind = "tether"` flies it tethered to a moving platform ([`super::tether`]);
//! `kind = "slung"` flies it carrying a load on a cable ([`super::slung`]); `kind = "contact"`
//! flies it with a contact tool, teleoperated ([`super::contact`]). A new
//! plant adds its kind to [`PLANT_KINDS`] and an arm to [`Scenario::run`] that builds the plant
//! and its controller stack from the file (the multirotor's goes through
//! [`Scenario::run_with`] and `Scenario::with_feedback`; every plant's run takes its
//! configuration and log, interrupt and progress options from `Scenario::run_config` and
//! `Scenario::with_options`), adding its own sections to [`super::ScenarioFile`] as it needs.

use super::Scenario;
use super::fields::{at, v3};
use super::prepared::{Launch, RunNow};
use crate::probe::Probe;
use crate::reference::ReferenceSource;
use crate::{RunResult, SimError};
use hitch_control::prelude::*;
use hitch_core::{FlatReference, ParamError};
use hitch_dynamics::Multirotor;
use serde::{Deserialize, Serialize};

/// Every plant kind a scenario file can name.
pub const PLANT_KINDS: &[&str] = &["multirotor", "tether", "slung", "contact"];

/// `[plant]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    /// One of [`PLANT_KINDS`].
    pub kind: String,
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self { kind: "multirotor".into() }
    }
}

impl PlantSpec {
    /// Check the kind.
    pub fn validate(&self) -> Result<(), SimError> {
        if PLANT_KINDS.contains(&self.kind.as_str()) {
            Ok(())
        } else {
            Err(ParamError::new("plant.kind", format!("{:?}", self.kind), format!("one of {PLANT_KINDS:?}"))
                .into())
        }
    }
}

impl Scenario {
    /// Run the scenario.
    pub fn run(&self, opts: super::RunOptions) -> Result<RunResult, SimError> {
        match self.file.plant.kind.as_str() {
            "tether" => self.run_tether(opts, super::prepared::RunNow),
            "slung" => self.run_slung(opts),
            "contact" => self.run_contact(opts),
            _ => self.run_with(self.reference.clone(), (), opts),
        }
    }

    /// Run the scenario with `reference` in place of the file's `[reference]` (which still sets
    /// the initial state) and with a probe: a reference source with state, such as a planner
    /// that observes a target from the vehicle and replans in the loop ([`crate::reference`]),
    /// and a probe that scores it and draws it in the log ([`crate::probe`]; `()` for none).
    pub fn run_with<R, Q>(
        &self,
        reference: R,
        probe: Q,
        opts: super::RunOptions,
    ) -> Result<RunResult, SimError>
    where
        R: ReferenceSource<Multirotor, Output = FlatReference> + 'static,
        Q: Probe<Multirotor, FlatReference, ()> + 'static,
    {
        match self.file.plant.kind.as_str() {
            "multirotor" => self.run_multirotor(reference, probe, opts, RunNow),
            kind @ ("tether" | "slung" | "contact") => Err(ParamError::new(
                "plant.kind",
                format!("{kind:?} with a multirotor reference source"),
                "the multirotor for `run_with`; the attached plants run with `Scenario::run`",
            )
            .into()),
            other => {
                Err(ParamError::new("plant.kind", format!("{other:?}"), format!("one of {PLANT_KINDS:?}"))
                    .into())
            }
        }
    }

    /// The multirotor with the controller stack of `[controller]`: SE(3), the cascade
    /// (position PD → acceleration inversion → attitude → rate), or Freyja's LQG over the same
    /// inversion, attitude and rate layers; then the allocation unless
    /// `vehicle.actuation = "ideal"`.
    pub(super) fn run_multirotor<R, Q, K: Launch>(
        &self,
        reference: R,
        probe: Q,
        opts: super::RunOptions,
        k: K,
    ) -> Result<K::Out, SimError>
    where
        R: ReferenceSource<Multirotor, Output = FlatReference> + 'static,
        Q: Probe<Multirotor, FlatReference, ()> + 'static,
    {
        let quad = Multirotor::new(self.params.clone()).map_err(at("vehicle"))?;
        let x0 = quad.state_with_rotors_at_hover_under(self.initial, self.gravity);
        let model = self.model()?;
        let c = &self.file.controller;
        let alloc =
            Allocator::new(*quad.layout(), self.params.min_rotor_thrust(), self.params.max_rotor_thrust())
                .map_err(at("vehicle"))?;
        let ideal = self.file.vehicle.actuation == "ideal";
        match c.kind.as_str() {
            "se3" => {
                let mut se3 = Se3Controller::new(model, self.se3_gains()?);
                se3.rate_feedforward = c.rate_feedforward;
                if ideal {
                    self.with_feedback(quad, x0, se3, reference, probe, opts, k)
                } else {
                    self.with_feedback(quad, x0, se3.then(alloc), reference, probe, opts, k)
                }
            }
            "freyja" => {
                let freyja = self
                    .freyja()?
                    .then(AccelerationInversion::new(model, c.max_tilt_deg.to_radians()))
                    .then(AttitudeController { k: v3(c.attitude_gain), max_rate: v3(c.max_rate) })
                    .then(RateController { model, k: v3(c.rate_gain) });
                if ideal {
                    self.with_feedback(quad, x0, freyja, reference, probe, opts, k)
                } else {
                    self.with_feedback(quad, x0, freyja.then(alloc), reference, probe, opts, k)
                }
            }
            _ => {
                let g = self.se3_gains()?;
                let cascade = PositionPd { kp: g.kp, kv: g.kv }
                    .then(AccelerationInversion::new(model, c.max_tilt_deg.to_radians()))
                    .then(AttitudeController { k: v3(c.attitude_gain), max_rate: v3(c.max_rate) })
                    .then(RateController { model, k: v3(c.rate_gain) });
                if ideal {
                    self.with_feedback(quad, x0, cascade, reference, probe, opts, k)
                } else {
                    self.with_feedback(quad, x0, cascade.then(alloc), reference, probe, opts, k)
                }
            }
        }
    }
}
