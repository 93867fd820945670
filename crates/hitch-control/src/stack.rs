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
use hitch_core::{Controller, Diagnostics, RigidBodyState, SignalSet, VehicleCommand};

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
}
