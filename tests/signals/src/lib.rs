//! A plant-specific signal as a hitch *user* would write it, and the compile-fail tests that
//! pair controllers and plants by their signals.
//!
//! [`LineForce`] is a signal only [`ElasticLineQuad`] provides; [`LoadCell`] measures it and
//! [`LineForceFeedforward`] needs it. `tests/compile_fail.rs` (`cargo test -p hitch-signal-tests
//! --features compile-fail`, as CI runs it) checks with trybuild that flying
//! that controller on a plant without the signal, or forgetting its sensor, does not compile and
//! that the error names the controller, the signal and the plant (`ui/*.stderr`).
//!
//! This crate depends on as little as possible on purpose: trybuild compiles its dependencies
//! once more under its own configuration, so they are the core, the multirotor, the control
//! layers and the harness without scenario files (no trajectory generators, clarabel or TOML).
//! The integration tests in `tests/` (crate `hitch-tests`) fly these types too.
//!
//! ```
//! use hitch_signal_tests::{ElasticLineQuad, LineForce};
//! use hitch_core::Provides;
//! use hitch_dynamics::{Multirotor, params};
//! use nalgebra::Vector3;
//!
//! let quad = Multirotor::new(params::generic_1kg()).unwrap();
//! let plant = ElasticLineQuad { quad, anchor: Vector3::zeros(), k: 20.0, l0: 1.0 };
//! // 1.5 m from the anchor: the line is stretched by 0.5 m and pulls back with 10 N.
//! let f = plant.line_force(&Vector3::new(1.5, 0.0, 0.0));
//! assert!((f - Vector3::new(-10.0, 0.0, 0.0)).norm() < 1e-12);
//! let _ = <ElasticLineQuad as Provides<LineForce>>::signal;
//! ```

use hitch_core::manifold::Manifold;
use hitch_core::{
    Actuation, Controller, Diagnostics, Environment, Fault, FlatReference, Plant, Provides, RigidBodyState,
    Sampled, Sensor, SensorContext, SensorOf, Signal, Trajectory,
};
use hitch_dynamics::{Multirotor, MultirotorState};
use nalgebra::Vector3;

/// A constant reference: hold position `p` with heading `yaw` (a stand-in for
/// `hitch_trajectory::Hover`, so this crate needs no trajectory generators).
#[derive(Debug, Clone, Copy)]
pub struct Hold {
    /// Position (m).
    pub p: Vector3<f64>,
    /// Heading (rad).
    pub yaw: f64,
}

impl Trajectory for Hold {
    type Output = FlatReference;
    fn eval(&self, _t: f64) -> FlatReference {
        FlatReference::hover(self.p, self.yaw)
    }
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
}

/// The signal "force of the elastic line on the vehicle" (world frame, N).
#[derive(Debug, Clone, Copy)]
pub struct LineForce;
impl Signal for LineForce {
    type Data = Vector3<f64>;
    const NAME: &'static str = "line_force";
}

/// A multirotor tied to a fixed anchor by an elastic line (spring `k`, rest length `l0`, slack
/// when shorter). Wraps hitch's [`Multirotor`] and adds the line force as an external force;
/// it provides the [`LineForce`] signal.
#[derive(Debug, Clone)]
pub struct ElasticLineQuad {
    /// The vehicle.
    pub quad: Multirotor,
    /// Anchor (m, world).
    pub anchor: Vector3<f64>,
    /// Stiffness (N/m).
    pub k: f64,
    /// Rest length (m).
    pub l0: f64,
}

impl ElasticLineQuad {
    /// Line force on the vehicle at position `p` (zero when slack).
    pub fn line_force(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let d = p - self.anchor;
        let l = d.norm();
        if l <= self.l0 || l == 0.0 { Vector3::zeros() } else { -d / l * (self.k * (l - self.l0)) }
    }
    fn env_with_line(&self, x: &MultirotorState, env: &Environment) -> Environment {
        let mut e = *env;
        e.ext.force += self.line_force(&x.body.p_w);
        e
    }
}

impl Plant for ElasticLineQuad {
    type State = MultirotorState;
    fn derivative(
        &self,
        t: f64,
        x: &MultirotorState,
        u: &Actuation,
        env: &Environment,
    ) -> <MultirotorState as Manifold>::Tangent {
        self.quad.derivative(t, x, u, &self.env_with_line(x, env))
    }
    fn vehicle(&self, x: &MultirotorState) -> RigidBodyState {
        x.body
    }
    fn specific_force_b(
        &self,
        t: f64,
        x: &MultirotorState,
        u: &Actuation,
        env: &Environment,
    ) -> Vector3<f64> {
        self.quad.specific_force_b(t, x, u, &self.env_with_line(x, env))
    }
}

impl Provides<LineForce> for ElasticLineQuad {
    fn signal(&self, _t: f64, x: &MultirotorState) -> Vector3<f64> {
        self.line_force(&x.body.p_w)
    }
}

/// A load cell on the line: the true line force plus a fixed bias (N). Compiles only for plants
/// that provide [`LineForce`].
#[derive(Debug, Clone, Copy, Default)]
pub struct LoadCell {
    /// Measurement bias (N).
    pub bias: Vector3<f64>,
}

impl<P: Provides<LineForce>> Sensor<P> for LoadCell {
    type Out = Vector3<f64>;
    fn sample<R: rand::Rng + ?Sized>(
        &mut self,
        c: &SensorContext<'_, P>,
        _r: &mut R,
    ) -> Option<Vector3<f64>> {
        Some(c.plant.signal(c.t, c.x) + self.bias)
    }
}

impl<P: Provides<LineForce>> SensorOf<P> for LoadCell {
    type Signal = LineForce;
}

/// A controller that needs the line force: it feeds the measured force forward by asking the
/// inner flat-reference controller for `a_ref − f/m`. A sample older than `max_age` is not
/// used (the feedforward drops to zero and the controller reports a `stale_line_force` fault).
#[derive(Debug, Clone)]
pub struct LineForceFeedforward<C> {
    /// Inner controller.
    pub inner: C,
    /// Vehicle mass the feedforward divides by (kg).
    pub mass: f64,
    /// Oldest sample used (s).
    pub max_age: f64,
    /// Age of the sample at the last update (s); infinite before the first.
    pub last_age: f64,
}

impl<C> LineForceFeedforward<C> {
    /// `inner` with a feedforward over `mass`, using samples up to 0.1 s old.
    pub fn new(inner: C, mass: f64) -> Self {
        Self { inner, mass, max_age: 0.1, last_age: f64::INFINITY }
    }
}

impl<C: Controller<Reference = FlatReference, Aux = ()>> Controller for LineForceFeedforward<C> {
    type Reference = FlatReference;
    type Aux = LineForce;
    type Output = C::Output;
    fn update(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        f_line: &Option<Sampled<Vector3<f64>>>,
        r: &FlatReference,
    ) -> C::Output {
        let mut r2 = *r;
        self.last_age = f_line.as_ref().map_or(f64::INFINITY, |s| s.age(t));
        if let Some(s) = f_line.as_ref().filter(|s| s.age(t) <= self.max_age) {
            r2.a -= s.value / self.mass;
        }
        self.inner.update(t, x, &(), &r2)
    }
    fn diagnostics(&self, d: &mut Diagnostics) {
        d.values.push(("line_force_age_s", self.last_age));
        if self.last_age > self.max_age {
            d.faults.push(Fault {
                kind: "stale_line_force",
                detail: format!("line force sample {:.3} s old (limit {} s)", self.last_age, self.max_age),
            });
        }
        self.inner.diagnostics(d);
    }
}
