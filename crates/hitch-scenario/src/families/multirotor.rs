//! The multirotor family: `plant.kind = "multirotor"` (the default), the rigid-body vehicle of
//! `[vehicle]` alone, flown by any generic stack ([`crate::stacks`]) on `[reference]`, with
//! either integrator.

use crate::fields::at;
use crate::prepared::PreparedRun;
use crate::registry::{Family, LoadContext, MatrixSpec, Section, Setup};
use crate::{RunOptions, Scenario};
use hitch_core::{FlatReference, ParamError};
use hitch_dynamics::Multirotor;
use hitch_sim::harness::SemiImplicitEuler;
use hitch_sim::probe::Probe;
use hitch_sim::reference::ReferenceSource;
use hitch_sim::{RunResult, SimError};
use nalgebra::Vector3;

/// The multirotor's family.
#[derive(Debug, Clone, Copy, Default)]
pub struct MultirotorFamily;

impl Family for MultirotorFamily {
    fn kind(&self) -> &'static str {
        "multirotor"
    }
    fn summary(&self) -> &'static str {
        "the rigid-body multirotor alone: N rotors, motor lag, saturation, body and rotor drag"
    }
    fn section(&self) -> Option<&'static str> {
        None
    }
    fn integrators(&self) -> &'static [&'static str] {
        &["rk4", "semi_implicit_euler"]
    }
    fn load(&self, _cx: &LoadContext<'_>, _section: Section<'_>) -> Result<Box<dyn Setup>, SimError> {
        Ok(Box::new(MultirotorSetup))
    }
    fn matrix(&self) -> Option<MatrixSpec> {
        Some(MatrixSpec { scenario: include_str!("multirotor_matrix.toml"), saturating: Vec::new() })
    }
}

/// The multirotor's setup: everything is in the common sections.
#[derive(Debug, Clone, Copy, Default)]
pub struct MultirotorSetup;

impl Setup for MultirotorSetup {
    fn section(&self) -> Option<toml::Value> {
        None
    }
    fn prepare(&self, sc: &Scenario, opts: RunOptions) -> Result<Box<dyn PreparedRun>, SimError> {
        multirotor_run(sc, sc.reference.clone(), (), opts)
    }
    fn batches(&self) -> bool {
        true
    }
    fn rest_force(&self, _scenario: &Scenario, _p: &Vector3<f64>) -> Option<Vector3<f64>> {
        // Nothing is attached.
        Some(Vector3::zeros())
    }
}

/// The multirotor from the file's start (rotors spinning at hover) under the generic stack.
fn multirotor_run<R, Q>(
    sc: &Scenario,
    reference: R,
    probe: Q,
    opts: RunOptions,
) -> Result<Box<dyn PreparedRun>, SimError>
where
    R: ReferenceSource<Multirotor, Output = FlatReference> + 'static,
    Q: Probe<Multirotor, FlatReference, ()> + 'static,
{
    let quad = Multirotor::new(sc.params.clone()).map_err(at("vehicle"))?;
    let x0 = quad.state_with_rotors_at_hover_under(sc.initial, sc.gravity);
    if sc.file.rates.integrator == "semi_implicit_euler" {
        sc.generic_run_with::<_, _, _, SemiImplicitEuler>(quad, x0, reference, probe, opts)
    } else {
        sc.generic_run(quad, x0, reference, probe, opts)
    }
}

impl Scenario {
    /// Run the multirotor scenario with `reference` in place of the file's `[reference]` (which
    /// still sets the initial state) and with a probe: a reference source with state, such as a
    /// planner that observes a target from the vehicle and replans in the loop
    /// ([`hitch_sim::reference`]), and a probe that scores it and draws it in the log
    /// ([`hitch_sim::probe`]; `()` for none).
    pub fn run_with<R, Q>(&self, reference: R, probe: Q, opts: RunOptions) -> Result<RunResult, SimError>
    where
        R: ReferenceSource<Multirotor, Output = FlatReference> + 'static,
        Q: Probe<Multirotor, FlatReference, ()> + 'static,
    {
        if self.setup::<MultirotorSetup>().is_none() {
            return Err(ParamError::new(
                "plant.kind",
                format!("{:?} with a multirotor reference source", self.kind()),
                "the multirotor for `run_with`; other plants run with `Scenario::run`",
            )
            .into());
        }
        multirotor_run(self, reference, probe, opts)?.run()
    }
}
