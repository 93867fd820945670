//! Code a hitch *user* would write, kept outside the hitch crates on purpose: plants written
//! against the traits of `hitch-core` (no change to `hitch-dynamics`), a plant-specific signal
//! with a sensor and a controller that needs it. The integration tests in `tests/` fly them with
//! the existing controller stacks; `tests/ui/` holds the compile-fail cases.

use hitch_core::manifold::Manifold;
use hitch_core::{
    Actuation, Controller, Diagnostics, Environment, Fault, FlatReference, Plant, Provides, RigidBodyState,
    RotorLayout, Sampled, Sensor, SensorContext, SensorOf, Signal, ThrustTorqueCmd,
};
use hitch_dynamics::{Multirotor, MultirotorState};
use nalgebra::{Matrix3, SVector, Vector3};

/// A quadrotor carrying a rigidly attached point mass `m_p` at `r_p` (body frame, from the
/// vehicle's geometric centre): one rigid body with its centre of mass shifted to
/// `c = m_p r_p / (m + m_p)` and inertia by the parallel-axis theorem. Written from scratch
/// against [`Plant`]; ideal rotors (thrusts as commanded, no lag).
#[derive(Debug, Clone)]
pub struct PayloadQuad {
    /// Total mass (kg).
    pub mass: f64,
    /// Inertia about the composite centre of mass (kg·m²).
    pub inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    /// Rotor layout about the geometric centre.
    pub layout: RotorLayout,
    /// Composite centre of mass in the body frame, from the geometric centre (m).
    pub com_b: Vector3<f64>,
}

impl PayloadQuad {
    /// Vehicle of mass `m`, inertia `j`, layout `layout`, with payload `m_p` at `r_p`.
    pub fn new(m: f64, j: Matrix3<f64>, layout: RotorLayout, m_p: f64, r_p: Vector3<f64>) -> Self {
        let mass = m + m_p;
        let c = r_p * (m_p / mass);
        // Parallel axis: body about its CoM (at −c from the new CoM) + payload at r_p − c.
        let pa =
            |mass: f64, d: Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass;
        let inertia = j + pa(m, -c) + pa(m_p, r_p - c);
        Self {
            mass,
            inertia,
            inertia_inv: inertia.try_inverse().expect("positive definite"),
            layout,
            com_b: c,
        }
    }

    fn wrench(&self, u: &Actuation) -> ThrustTorqueCmd {
        match u {
            Actuation::ThrustTorque(c) => *c,
            Actuation::Rotors(f) => {
                let mut w = self.layout.wrench(f.as_slice());
                // Thrust acts at the rotors, whose moment arm about the shifted CoM is r_i − c:
                // τ = Σ (r_i − c) × f_i e₃ = τ_geometric − c × T e₃.
                w.torque_b -= self.com_b.cross(&Vector3::new(0.0, 0.0, w.thrust));
                w
            }
        }
    }
}

impl Plant for PayloadQuad {
    type State = RigidBodyState;
    fn derivative(&self, _t: f64, x: &RigidBodyState, u: &Actuation, env: &Environment) -> SVector<f64, 12> {
        let w = self.wrench(u);
        let a = (x.q_wb * Vector3::new(0.0, 0.0, w.thrust) + env.ext.force) / self.mass
            - Vector3::new(0.0, 0.0, env.gravity);
        let dw = self.inertia_inv * (w.torque_b + env.ext.torque - x.w_b.cross(&(self.inertia * x.w_b)));
        RigidBodyState::tangent(&x.v_w, &a, &x.w_b, &dw)
    }
    fn vehicle(&self, x: &RigidBodyState) -> RigidBodyState {
        *x
    }
    fn specific_force_b(
        &self,
        _t: f64,
        x: &RigidBodyState,
        u: &Actuation,
        env: &Environment,
    ) -> Vector3<f64> {
        let w = self.wrench(u);
        (Vector3::new(0.0, 0.0, w.thrust) + x.q_wb.inverse_transform_vector(&env.ext.force)) / self.mass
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

/// The README, so that its Rust example is compiled and run as a doctest.
#[doc = include_str!("../../README.md")]
pub mod readme {}
