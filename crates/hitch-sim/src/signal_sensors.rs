//! Auxiliary sensors: the plant-signal measurements a controller needs, each at its own rate.
//!
//! A controller names the signals it needs ([`hitch_core::Controller::Aux`]); the simulation
//! holds one sensor per signal ([`hitch_core::SensorOf`]), added with
//! [`crate::harness::SimulationBuilder::aux`] (sampled at the control rate) or
//! [`crate::harness::SimulationBuilder::aux_every`] (its own period). Each sensor keeps its latest
//! sample with the time it was taken, and the controller receives those samples: it sees their
//! age, and a sensor that stops delivering shows as an ageing sample, never as fresh data.
//!
//! The set is a type-level list ([`NoAux`], [`AuxCons`]); [`Gather`] picks, at compile time, the
//! sample of each signal the controller needs. A missing sensor is a compile error:
//! "no aux sensor of this simulation measures the signal `S` …".

use crate::SimError;
use crate::rng::{SimRng, Stream};
use crate::timing::{due, steps_per_period};
use hitch_core::{Plant, Sampled, SensorContext, SensorOf, Signal, SignalSet};
use std::marker::PhantomData;

/// The empty sensor set: what generic controllers (`Aux = ()`) need.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoAux;

/// One scheduled sensor `S` of the signal `G` and its latest sample.
#[derive(Debug, Clone)]
pub struct AuxSensor<S, G: Signal> {
    /// The sensor.
    pub sensor: S,
    period: Option<f64>,
    every: u64,
    latest: Option<Sampled<G::Data>>,
    rng: Option<SimRng>,
}

/// A sensor set: `head`, then the rest.
#[derive(Debug, Clone)]
pub struct AuxCons<H, T> {
    /// The newest sensor.
    pub head: H,
    /// The others.
    pub tail: T,
}

impl<S, G: Signal> AuxSensor<S, G> {
    /// `sensor`, sampled every `period` seconds (`None`: at the control rate).
    pub fn new(sensor: S, period: Option<f64>) -> Self {
        Self { sensor, period, every: 1, latest: None, rng: None }
    }
    /// The latest sample.
    pub fn latest(&self) -> Option<&Sampled<G::Data>> {
        self.latest.as_ref()
    }
}

/// A set of auxiliary sensors of plant `P`, sampled by the harness.
pub trait AuxSet<P: Plant> {
    /// Resolve periods to physics steps and seed each sensor's stream (`index` counts from the
    /// newest sensor).
    fn bind(&mut self, dt: f64, control_every: u64, seed: u64, index: u32) -> Result<(), SimError>;
    /// Sample the sensors that are due at step `k`.
    fn step<R: rand::Rng + ?Sized>(&mut self, k: u64, c: &SensorContext<'_, P>, fallback: &mut R);
    /// Number of sensors.
    fn len(&self) -> usize;
    /// True when there is no sensor.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl<P: Plant> AuxSet<P> for NoAux {
    fn bind(&mut self, _: f64, _: u64, _: u64, _: u32) -> Result<(), SimError> {
        Ok(())
    }
    #[inline]
    fn step<R: rand::Rng + ?Sized>(&mut self, _: u64, _: &SensorContext<'_, P>, _: &mut R) {}
    fn len(&self) -> usize {
        0
    }
}

impl<P, S, G, T> AuxSet<P> for AuxCons<AuxSensor<S, G>, T>
where
    P: Plant,
    G: Signal,
    S: SensorOf<P, Signal = G>,
    T: AuxSet<P>,
{
    fn bind(&mut self, dt: f64, control_every: u64, seed: u64, index: u32) -> Result<(), SimError> {
        let h = &mut self.head;
        h.every = match h.period {
            Some(p) => steps_per_period(&format!("aux.{}.period", G::NAME), p, dt)?,
            None => control_every,
        };
        h.rng = Some(Stream::Aux(index).rng(seed));
        self.tail.bind(dt, control_every, seed, index + 1)
    }
    #[inline]
    fn step<R: rand::Rng + ?Sized>(&mut self, k: u64, c: &SensorContext<'_, P>, fallback: &mut R) {
        let h = &mut self.head;
        if due(k, h.every) {
            let v = match h.rng.as_mut() {
                Some(r) => h.sensor.sample(c, r),
                None => h.sensor.sample(c, fallback),
            };
            if let Some(value) = v {
                h.latest = Some(Sampled { t: c.t, value });
            }
        }
        self.tail.step(k, c, fallback);
    }
    fn len(&self) -> usize {
        1 + self.tail.len()
    }
}

/// Index of a signal's sensor in the list: the head.
#[derive(Debug)]
pub struct Here;
/// Index of a signal's sensor in the list: somewhere in the tail.
#[derive(Debug)]
pub struct There<I>(PhantomData<I>);

/// A sensor set that measures the signal `S` (found at list position `I`, inferred).
#[diagnostic::on_unimplemented(
    message = "no aux sensor of this simulation measures the signal `{S}`",
    label = "the sensors given with `.aux(...)` are these",
    note = "add a sensor for `{S}` with `.aux(sensor)` (e.g. `TruthSignal::<{S}>::default()` for its true value)"
)]
pub trait Measures<S: Signal, I> {
    /// The latest sample of `S`.
    fn latest_of(&self) -> Option<Sampled<S::Data>>;
}

impl<S: Signal, Sen, T> Measures<S, Here> for AuxCons<AuxSensor<Sen, S>, T> {
    #[inline]
    fn latest_of(&self) -> Option<Sampled<S::Data>> {
        self.head.latest.clone()
    }
}

impl<S: Signal, H, T: Measures<S, I>, I> Measures<S, There<I>> for AuxCons<H, T> {
    #[inline]
    fn latest_of(&self) -> Option<Sampled<S::Data>> {
        self.tail.latest_of()
    }
}

/// Picks the data of every signal in `N` out of a sensor set (indices `I` inferred); what the
/// harness hands the controller each update.
#[diagnostic::on_unimplemented(
    message = "the controller needs the signal(s) `{N}`, but no aux sensor of this simulation measures them",
    label = "these are the simulation's aux sensors",
    note = "add a sensor for each signal with `.aux(sensor)` (e.g. `TruthSignal::<Signal>::default()` for its true value)"
)]
pub trait Gather<N: SignalSet, I> {
    /// The controller's aux data.
    fn gather(&self) -> N::Data;
}

impl<A> Gather<(), ()> for A {
    #[inline]
    fn gather(&self) {}
}

/// Index of a single signal in [`Gather`] (keeps the impls for `()`, a signal and tuples apart).
#[derive(Debug)]
pub struct One<I>(PhantomData<I>);

impl<A: Measures<S, I>, S: Signal, I> Gather<S, One<I>> for A {
    #[inline]
    fn gather(&self) -> Option<Sampled<S::Data>> {
        self.latest_of()
    }
}

macro_rules! tuple_gather {
    ($($n:ident $i:ident $idx:tt),+) => {
        impl<Store, $($n: SignalSet, $i),+> Gather<($($n,)+), ($($i,)+)> for Store
        where
            $(Store: Gather<$n, $i>),+
        {
            #[inline]
            fn gather(&self) -> ($($n::Data,)+) {
                ($(<Store as Gather<$n, $i>>::gather(self),)+)
            }
        }
    };
}
tuple_gather!(A IA 0, B IB 1);
tuple_gather!(A IA 0, B IB 1, C IC 2);
tuple_gather!(A IA 0, B IB 1, C IC 2, D ID 3);
