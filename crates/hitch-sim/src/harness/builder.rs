//! The builder of a [`Simulation`].

use super::{Common, LOG_BYTES_PER_SAMPLE, Rk4, SimConfig, Simulation};
use crate::SimError;
use crate::disturbance::Disturbances;
use crate::feedback::{Feedback, Truth};
use crate::signal_sensors::{AuxCons, AuxSensor, AuxSet, Gather, NoAux};
use crate::timing::steps_per_period;
use hitch_core::{Controller, ParamError, Plant, ProvidesAll, SensorOf};
use std::marker::PhantomData;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The builder after adding the signal sensor `S` to the aux set `A`.
pub type WithAux<P, C, T, F, S, A, I, Q> =
    SimulationBuilder<P, C, T, F, AuxCons<AuxSensor<S, <S as SensorOf<P>>::Signal>, A>, I, Q>;

/// What [`SimulationBuilder::build`] returns.
pub type Built<P, C, T, F, A, I, Q, X> = Result<Simulation<P, C, T, F, A, I, Q, X>, SimError>;

/// Builder of a [`Simulation`]; see [`Simulation::builder`].
pub struct SimulationBuilder<P, C, T, F = Truth, A = NoAux, I = Rk4, Q = ()> {
    plant: P,
    controller: C,
    reference: T,
    feedback: F,
    aux: A,
    probes: Q,
    common: Common,
    _i: PhantomData<I>,
}

impl<P, C, T> SimulationBuilder<P, C, T> {
    pub(crate) fn new(plant: P, controller: C, reference: T) -> Self {
        SimulationBuilder {
            plant,
            controller,
            reference,
            feedback: Truth::default(),
            aux: NoAux,
            probes: (),
            common: Common {
                disturbances: Disturbances::default(),
                config: SimConfig::default(),
                log_path: None,
                vehicle_size: 0.2,
                interrupt: None,
                progress: None,
                live: None,
                parameters: None,
            },
            _i: PhantomData,
        }
    }
}

impl<P, C, T, F, A, I, Q> SimulationBuilder<P, C, T, F, A, I, Q> {
    /// Use `feedback` for the controller's state (default: [`Truth`]).
    pub fn feedback<F2>(self, feedback: F2) -> SimulationBuilder<P, C, T, F2, A, I, Q> {
        let Self { plant, controller, reference, aux, probes, common, .. } = self;
        SimulationBuilder { plant, controller, reference, feedback, aux, probes, common, _i: PhantomData }
    }

    /// Add `sensor` as the source of the plant signal it measures, sampled at the control rate.
    pub fn aux<S>(self, sensor: S) -> WithAux<P, C, T, F, S, A, I, Q>
    where
        P: Plant,
        S: SensorOf<P>,
    {
        self.add_aux(sensor, None)
    }

    /// Add `sensor`, sampled every `period` seconds (a whole number of physics steps). The
    /// controller sees its latest sample and the sample's age.
    pub fn aux_every<S>(self, sensor: S, period: f64) -> WithAux<P, C, T, F, S, A, I, Q>
    where
        P: Plant,
        S: SensorOf<P>,
    {
        self.add_aux(sensor, Some(period))
    }

    fn add_aux<S>(self, sensor: S, period: Option<f64>) -> WithAux<P, C, T, F, S, A, I, Q>
    where
        P: Plant,
        S: SensorOf<P>,
    {
        let Self { plant, controller, reference, feedback, aux, probes, common, .. } = self;
        let aux = AuxCons { head: AuxSensor::new(sensor, period), tail: aux };
        SimulationBuilder { plant, controller, reference, feedback, aux, probes, common, _i: PhantomData }
    }

    /// Add a probe ([`crate::probe::Probe`]): plant-specific metrics, log channels, scene
    /// entities and limits.
    pub fn probe<Q2>(self, probe: Q2) -> SimulationBuilder<P, C, T, F, A, I, (Q, Q2)> {
        let Self { plant, controller, reference, feedback, aux, probes, common, .. } = self;
        let probes = (probes, probe);
        SimulationBuilder { plant, controller, reference, feedback, aux, probes, common, _i: PhantomData }
    }

    /// Integrate with scheme `I2` (default: [`Rk4`]).
    pub fn integrator<I2>(self) -> SimulationBuilder<P, C, T, F, A, I2, Q> {
        let Self { plant, controller, reference, feedback, aux, probes, common, .. } = self;
        SimulationBuilder { plant, controller, reference, feedback, aux, probes, common, _i: PhantomData }
    }
    /// Set the disturbances.
    pub fn disturbances(mut self, d: Disturbances) -> Self {
        self.common.disturbances = d;
        self
    }
    /// Set the configuration.
    pub fn config(mut self, c: SimConfig) -> Self {
        self.common.config = c;
        self
    }
    /// Write an MCAP log to `path`; `vehicle_size` (m, e.g. the arm length) scales the 3-D view.
    pub fn log_to(mut self, path: impl Into<PathBuf>, vehicle_size: f64) -> Self {
        self.common.log_path = Some(path.into());
        self.common.vehicle_size = vehicle_size;
        self
    }
    /// Mirror the log to `sink` as the run writes it (a live viewer: [`crate::log::live`]);
    /// only with [`Self::log_to`], whose file stays the same.
    pub fn live(mut self, sink: Box<dyn crate::log::live::LiveSink>) -> Self {
        self.common.live = Some(sink);
        self
    }
    /// Take changes of the controller's parameters from `link` while the run flies (a live
    /// viewer's, a replayed log's: [`crate::operator::ParameterLink`]).
    pub fn parameters(mut self, link: Box<dyn crate::operator::ParameterLink>) -> Self {
        self.common.parameters = Some(link);
        self
    }
    /// Stop cleanly when `flag` becomes true (e.g. set by a Ctrl-C handler).
    pub fn interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.common.interrupt = Some(flag);
        self
    }
    /// Call `f(fraction_done)` about every 1 % of the run.
    pub fn progress(mut self, f: impl FnMut(f64) + 'static) -> Self {
        self.common.progress = Some(Box::new(f));
        self
    }

    /// Check the rates against the physics step, the run's size, and that the plant and the aux
    /// sensors provide every signal the controller needs; then build.
    pub fn build<X>(self) -> Built<P, C, T, F, A, I, Q, X>
    where
        P: Plant + ProvidesAll<C::Aux, C>,
        F: Feedback<P>,
        C: Controller,
        A: AuxSet<P> + Gather<C::Aux, X>,
    {
        let Self { plant, controller, reference, mut feedback, mut aux, probes, common, .. } = self;
        let c = &common.config;
        if !(c.dt.is_finite() && c.dt > 0.0) {
            return Err(ParamError::new("dt", c.dt, "a finite number > 0 (s)").into());
        }
        if !(c.duration.is_finite() && c.duration > 0.0) {
            return Err(ParamError::new("duration", c.duration, "a finite number > 0 (s)").into());
        }
        let steps = (c.duration / c.dt).round();
        if steps > c.max_steps as f64 {
            return Err(ParamError::new(
                "duration",
                format!("{} s ({steps:.3e} physics steps of {} s)", c.duration, c.dt),
                format!("at most {} steps (`SimConfig::max_steps`)", c.max_steps),
            )
            .into());
        }
        let control_every = steps_per_period("control_period", c.control_period, c.dt)?;
        let log_every = c.log_period.map(|p| steps_per_period("log_period", p, c.dt)).transpose()?;
        let trace_every = c.trace_period.map(|p| steps_per_period("trace_period", p, c.dt)).transpose()?;
        if let (Some(n), Some(_)) = (log_every, &common.log_path) {
            let bytes = (steps / n as f64) * LOG_BYTES_PER_SAMPLE as f64;
            if bytes > c.max_log_bytes as f64 {
                return Err(ParamError::new(
                    "duration",
                    format!("{} s (a log of about {:.1} GB at one sample per {} s)", c.duration, bytes / 1e9, n as f64 * c.dt),
                    format!("a log of at most {:.1} GB (`SimConfig::max_log_bytes`; raise the log period or the limit)", c.max_log_bytes as f64 / 1e9),
                )
                .into());
            }
        }
        feedback.bind(c.dt, c.seed)?;
        aux.bind(c.dt, control_every, c.seed, 0)?;
        Ok(Simulation {
            plant,
            controller,
            reference,
            feedback,
            aux,
            probes,
            common,
            control_every,
            log_every,
            trace_every,
            n_steps: steps as u64,
            _i: PhantomData,
        })
    }
}
