//! Composition of controller layers into a stack.
//!
//! `outer.then(inner)` feeds the outer layer's output to the inner layer as its reference. The
//! types must line up (`inner::Reference == outer::Output`), so a stack that skips a level does
//! not compile. The inner layers take no auxiliary measurements; the outer one may.

use hitch_core::{Controller, RigidBodyState};

/// Two layers in series; see the module docs.
#[derive(Debug, Clone)]
pub struct Then<A, B> {
    /// The outer (higher-level) layer.
    pub outer: A,
    /// The inner (lower-level) layer.
    pub inner: B,
}

impl<A, B> Controller for Then<A, B>
where
    A: Controller,
    B: Controller<Reference = A::Output, Aux = ()>,
{
    type Reference = A::Reference;
    type Aux = A::Aux;
    type Output = B::Output;

    #[inline]
    fn update(&mut self, t: f64, x: &RigidBodyState, aux: &A::Aux, r: &A::Reference) -> B::Output {
        let mid = self.outer.update(t, x, aux, r);
        self.inner.update(t, x, &(), &mid)
    }

    fn reset(&mut self) {
        self.outer.reset();
        self.inner.reset();
    }
}

/// `.then(...)` on every controller.
pub trait ControllerExt: Controller + Sized {
    /// Put `inner` after `self`.
    fn then<B>(self, inner: B) -> Then<Self, B>
    where
        B: Controller<Reference = Self::Output, Aux = ()>,
    {
        Then { outer: self, inner }
    }
}

impl<C: Controller> ControllerExt for C {}
