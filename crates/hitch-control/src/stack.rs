//! Composition of controller layers into a stack.
//!
//! `outer.then(inner)` feeds the outer layer's output to the inner layer as its reference. The
//! types must line up (`inner::Reference == outer::Output`), so a stack that skips a level does
//! not compile. Each layer names the plant signals it needs; the stack needs both sets, joined
//! ([`hitch_core::signals::Join`]: a stack of generic layers needs `()`, a stack with one
//! signal-using layer needs that layer's signals) and hands each layer its own part. The outer layer's last
//! command is kept and reported in [`Diagnostics::commands`], so probes and wrench observers see
//! the command at every level.

use hitch_core::signals::Join;
use hitch_core::{Actuation, Controller, Diagnostics, RigidBodyState, SignalSet, VehicleCommand};

/// Two layers in series; see the module docs.
#[derive(Debug, Clone)]
pub struct Then<A, B> {
    /// The outer (higher-level) layer.
    pub outer: A,
    /// The inner (lower-level) layer.
    pub inner: B,
    mid: Option<VehicleCommand>,
}

impl<A, B> Then<A, B> {
    /// `outer` then `inner`.
    pub fn new(outer: A, inner: B) -> Self {
        Self { outer, inner, mid: None }
    }
}

impl<A, B> Controller for Then<A, B>
where
    A: Controller,
    A::Aux: Join<B::Aux>,
    A::Output: Copy + Into<VehicleCommand>,
    B: Controller<Reference = A::Output>,
{
    type Reference = A::Reference;
    type Aux = <A::Aux as Join<B::Aux>>::Out;
    type Output = B::Output;

    #[inline]
    fn update(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        aux: &<Self::Aux as SignalSet>::Data,
        r: &A::Reference,
    ) -> B::Output {
        let (a, b) = <A::Aux as Join<B::Aux>>::split(aux);
        let mid = self.outer.update(t, x, &a, r);
        self.mid = Some(mid.into());
        self.inner.update(t, x, &b, &mid)
    }

    fn reset(&mut self) {
        self.outer.reset();
        self.inner.reset();
        self.mid = None;
    }

    fn parameters(&self, out: &mut Vec<(String, f64)>) {
        self.outer.parameters(out);
        self.inner.parameters(out);
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<bool, hitch_core::ParamError> {
        Ok(self.outer.set_parameter(name, value)? || self.inner.set_parameter(name, value)?)
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        self.outer.diagnostics(d);
        if let Some(m) = self.mid {
            d.commands.push(m);
        }
        self.inner.diagnostics(d);
    }
}

/// `.then(...)` on every controller.
pub trait ControllerExt: Controller + Sized {
    /// Put `inner` after `self`.
    fn then<B>(self, inner: B) -> Then<Self, B>
    where
        B: Controller<Reference = Self::Output>,
    {
        Then::new(self, inner)
    }
}

impl<C: Controller> ControllerExt for C {}

/// A whole stack behind one box, its command lifted to the plant's [`Actuation`].
///
/// Stacks of different layers are different types; a simulation generic over its controller is
/// compiled once per stack. Where many stacks fly the same plants (a scenario file may name any
/// generic stack, under any feedback, on any plant), boxing the stack compiles the simulation
/// once for all of them, at the price of one indirect call per control tick (the layers inside
/// stay monomorphized and inlined into each other). The commands, diagnostics and results are
/// exactly the boxed stack's: [`Actuation`] holds the thrust–torque or rotor command as it was,
/// and converts to the same [`VehicleCommand`] the stack's own output does.
pub struct Boxed<R> {
    inner: Box<dyn Controller<Reference = R, Aux = (), Output = Actuation>>,
}

impl<R: 'static> Boxed<R> {
    /// Box `stack`, a stack of generic layers (it needs no plant signals) ending at the
    /// thrust–torque or rotor level.
    pub fn new<C>(stack: C) -> Self
    where
        C: Controller<Reference = R, Aux = ()> + 'static,
        C::Output: Into<Actuation>,
    {
        Self { inner: Box::new(Lift(stack)) }
    }
}

impl<R> std::fmt::Debug for Boxed<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Boxed(..)")
    }
}

impl<R> Controller for Boxed<R> {
    type Reference = R;
    type Aux = ();
    type Output = Actuation;

    #[inline]
    fn update(&mut self, t: f64, x: &RigidBodyState, aux: &(), r: &R) -> Actuation {
        self.inner.update(t, x, aux, r)
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn parameters(&self, out: &mut Vec<(String, f64)>) {
        self.inner.parameters(out);
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<bool, hitch_core::ParamError> {
        self.inner.set_parameter(name, value)
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        self.inner.diagnostics(d);
    }
}

/// A stack whose command is lifted to [`Actuation`].
struct Lift<C>(C);

impl<C> Controller for Lift<C>
where
    C: Controller<Aux = ()>,
    C::Output: Into<Actuation>,
{
    type Reference = C::Reference;
    type Aux = ();
    type Output = Actuation;

    #[inline]
    fn update(&mut self, t: f64, x: &RigidBodyState, aux: &(), r: &C::Reference) -> Actuation {
        self.0.update(t, x, aux, r).into()
    }

    fn reset(&mut self) {
        self.0.reset();
    }

    fn parameters(&self, out: &mut Vec<(String, f64)>) {
        self.0.parameters(out);
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<bool, hitch_core::ParamError> {
        self.0.set_parameter(name, value)
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        self.0.diagnostics(d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prelude::*;
    use hitch_core::{FlatReference, RotorLayout};
    use nalgebra::Vector3;

    #[test]
    fn a_stack_reports_the_command_of_every_upper_layer() {
        let model = VehicleModel::new(1.0, Vector3::new(0.01, 0.01, 0.02)).unwrap();
        let alloc = Allocator::new(RotorLayout::x_quad(0.2, 0.016).unwrap(), 0.0, 10.0).unwrap();
        let mut stack = PositionPd { kp: Vector3::repeat(4.0), kv: Vector3::repeat(3.0) }
            .then(AccelerationInversion::new(model, 0.6))
            .then(AttitudeController { k: Vector3::repeat(8.0), max_rate: Vector3::repeat(6.0) })
            .then(RateController { model, k: Vector3::repeat(20.0) })
            .then(alloc);
        let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
        let r = FlatReference::hover(Vector3::new(0.5, 0.0, 1.0), 0.0);
        let _ = stack.update(0.0, &x, &Default::default(), &r);
        let mut d = Diagnostics::default();
        stack.diagnostics(&mut d);
        let levels: Vec<&str> = d.commands.iter().map(|c| c.level()).collect();
        assert_eq!(
            levels,
            ["acceleration", "attitude_thrust", "rates_thrust", "thrust_torque"],
            "{levels:?}"
        );
        // The PD layer asks for kp·e = 4 × 0.5 = 2 m/s² towards the target.
        match d.commands[0] {
            VehicleCommand::Acceleration(a) => assert!((a.a_w.x - 2.0).abs() < 1e-12),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_boxed_stack_commands_and_reports_exactly_what_the_stack_does() {
        let model = VehicleModel::new(1.0, Vector3::new(0.01, 0.01, 0.02)).unwrap();
        let alloc = Allocator::new(RotorLayout::x_quad(0.2, 0.016).unwrap(), 0.0, 10.0).unwrap();
        let stack = || {
            PositionPd { kp: Vector3::repeat(4.0), kv: Vector3::repeat(3.0) }
                .then(AccelerationInversion::new(model, 0.6))
                .then(AttitudeController { k: Vector3::repeat(8.0), max_rate: Vector3::repeat(6.0) })
                .then(RateController { model, k: Vector3::repeat(20.0) })
        };
        let mut plain = stack().then(alloc);
        let mut boxed = Boxed::new(stack().then(alloc));
        let mut ideal = stack();
        let mut boxed_ideal = Boxed::new(stack());
        let r = FlatReference::hover(Vector3::new(0.5, -0.2, 1.0), 0.3);
        for k in 0..50 {
            let t = 0.01 * k as f64;
            let mut x = RigidBodyState::at_rest(Vector3::new(0.01 * t, 0.0, 1.0 - t));
            x.v_w = Vector3::new(0.2, -0.1 * t, 0.05);
            let a = plain.update(t, &x, &(), &r);
            let b = boxed.update(t, &x, &(), &r);
            assert_eq!(Actuation::from(a), b, "t = {t}");
            assert_eq!(VehicleCommand::from(a), VehicleCommand::from(b));
            let c = ideal.update(t, &x, &(), &r);
            let e = boxed_ideal.update(t, &x, &(), &r);
            assert_eq!(VehicleCommand::from(c), VehicleCommand::from(e));
            let (mut d1, mut d2) = (Diagnostics::default(), Diagnostics::default());
            plain.diagnostics(&mut d1);
            boxed.diagnostics(&mut d2);
            assert_eq!(d1.commands, d2.commands);
        }
    }
}
