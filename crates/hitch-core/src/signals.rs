//! Plant-specific signals as compile-time capabilities.
//!
//! A [`Signal`] is a marker type naming a measurable quantity a plant may have (a tether's
//! length, a cable's tension, a contact force). A plant that has it implements
//! [`crate::Provides`] (with the plant traits, [`crate::traits`]).
//! A controller names the signals it needs as its [`crate::Controller::Aux`]: `()` (none), one
//! signal, or a tuple of them (a [`SignalSet`]). It then receives, for each signal, the latest
//! [`Sampled`] value with the time it was taken, so it can see how old it is; stale data is never
//! silently held without its age.
//!
//! Pairing a controller with a plant that lacks one of its signals is a compile error from
//! [`crate::ProvidesAll`] that names the controller, the signals and the plant.

/// A kind of plant-specific measurement: a marker type naming the signal and its data.
pub trait Signal: 'static {
    /// What the signal carries.
    type Data: Clone + std::fmt::Debug;
    /// Name used in logs and error messages.
    const NAME: &'static str;
}

/// The latest sample of a signal and the time it was taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampled<T> {
    /// Time the sample was taken (s).
    pub t: f64,
    /// The value.
    pub value: T,
}

impl<T> Sampled<T> {
    /// Age of the sample at time `now` (s).
    #[inline]
    pub fn age(&self, now: f64) -> f64 {
        now - self.t
    }
}

/// The signals a controller needs: `()`, one [`Signal`], or a tuple of signal sets.
///
/// `Data` is what the controller receives: `()` for `()`, `Option<Sampled<S::Data>>` for a signal
/// (`None` until the first sample arrives), a tuple of those for a tuple.
pub trait SignalSet: 'static {
    /// What the controller receives each update.
    type Data: Clone + Default + std::fmt::Debug;
    /// The names of the signals, for logs and messages.
    fn names(out: &mut Vec<&'static str>);
}

impl SignalSet for () {
    type Data = ();
    fn names(_: &mut Vec<&'static str>) {}
}

impl<S: Signal> SignalSet for S {
    type Data = Option<Sampled<S::Data>>;
    fn names(out: &mut Vec<&'static str>) {
        out.push(S::NAME);
    }
}

macro_rules! tuple_signal_set {
    ($($n:ident),+) => {
        impl<$($n: SignalSet),+> SignalSet for ($($n,)+) {
            type Data = ($($n::Data,)+);
            fn names(out: &mut Vec<&'static str>) {
                $( $n::names(out); )+
            }
        }
    };
}
tuple_signal_set!(A, B);
tuple_signal_set!(A, B, C);
tuple_signal_set!(A, B, C, D);

/// The signals of two controller layers together, flattened where possible so that a stack of
/// generic layers needs `()` and a stack with one signal-using layer needs just that layer's
/// signals. [`Join::split`] hands each layer its part of the data.
pub trait Join<B: SignalSet>: SignalSet {
    /// The joined set.
    type Out: SignalSet;
    /// Each layer's part of the joined data.
    fn split(d: &<Self::Out as SignalSet>::Data) -> (Self::Data, B::Data);
}

impl<B: SignalSet> Join<B> for () {
    type Out = B;
    #[inline]
    fn split(d: &B::Data) -> ((), B::Data) {
        ((), d.clone())
    }
}

macro_rules! join_flat {
    // Self × (): Self unchanged.
    (unit; $($a:ident),+; $self_ty:ty) => {
        impl<$($a: SignalSet),+> Join<()> for $self_ty where $self_ty: SignalSet {
            type Out = $self_ty;
            #[inline]
            fn split(d: &<$self_ty as SignalSet>::Data) -> (<$self_ty as SignalSet>::Data, ()) {
                (d.clone(), ())
            }
        }
    };
}

impl<A: Signal> Join<()> for A {
    type Out = A;
    #[inline]
    fn split(d: &<A as SignalSet>::Data) -> (<A as SignalSet>::Data, ()) {
        (d.clone(), ())
    }
}
join_flat!(unit; A1, A2; (A1, A2));
join_flat!(unit; A1, A2, A3; (A1, A2, A3));

impl<A: Signal, B: Signal> Join<B> for A {
    type Out = (A, B);
    #[inline]
    fn split(d: &<(A, B) as SignalSet>::Data) -> (<A as SignalSet>::Data, <B as SignalSet>::Data) {
        d.clone()
    }
}

impl<A1: SignalSet, A2: SignalSet, B: Signal> Join<B> for (A1, A2) {
    type Out = (A1, A2, B);
    #[inline]
    fn split(d: &<(A1, A2, B) as SignalSet>::Data) -> ((A1::Data, A2::Data), <B as SignalSet>::Data) {
        ((d.0.clone(), d.1.clone()), d.2.clone())
    }
}

macro_rules! join_nested {
    ($($g:ident),*; $self_ty:ty; $b_ty:ty) => {
        impl<$($g: SignalSet),*> Join<$b_ty> for $self_ty
        where
            $self_ty: SignalSet,
            $b_ty: SignalSet,
        {
            type Out = ($self_ty, $b_ty);
            #[inline]
            fn split(d: &<($self_ty, $b_ty) as SignalSet>::Data) -> (<$self_ty as SignalSet>::Data, <$b_ty as SignalSet>::Data) {
                d.clone()
            }
        }
    };
}
join_nested!(A1, A2, A3, B1, B2; (A1, A2, A3); (B1, B2));

macro_rules! join_signal_nested {
    // A signal with a tuple, or a 3-tuple with a signal: kept as a pair.
    (signal_self; $($g:ident),*; $b_ty:ty) => {
        impl<A: Signal, $($g: SignalSet),*> Join<$b_ty> for A {
            type Out = (A, $b_ty);
            #[inline]
            fn split(d: &<(A, $b_ty) as SignalSet>::Data) -> (<A as SignalSet>::Data, <$b_ty as SignalSet>::Data) {
                d.clone()
            }
        }
    };
}
join_signal_nested!(signal_self; B1, B2; (B1, B2));
join_signal_nested!(signal_self; B1, B2, B3; (B1, B2, B3));

impl<A1: SignalSet, A2: SignalSet, A3: SignalSet, B: Signal> Join<B> for (A1, A2, A3) {
    type Out = ((A1, A2, A3), B);
    #[inline]
    fn split(
        d: &<((A1, A2, A3), B) as SignalSet>::Data,
    ) -> ((A1::Data, A2::Data, A3::Data), <B as SignalSet>::Data) {
        d.clone()
    }
}
join_nested!(A1, A2, B1, B2; (A1, A2); (B1, B2));
join_nested!(A1, A2, B1, B2, B3; (A1, A2); (B1, B2, B3));
join_nested!(A1, A2, A3, B1, B2, B3; (A1, A2, A3); (B1, B2, B3));
