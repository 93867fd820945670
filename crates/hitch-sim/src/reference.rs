//! What the controller is asked to follow: a fixed trajectory, or a reference source with state
//! that the harness steps (a planner that replans in the loop).
//!
//! Every [`Trajectory`] is a [`ReferenceSource`] (blanket impl). A source with state sees the
//! time, the plant and its true state (to make its own observations, with noise from its own
//! random stream) and the controller's estimate, so it can replan from what the vehicle knows:
//! docking on observations that depend on the vehicle's position, receding-horizon intercept,
//! a scripted teleoperation operator acting on a haptic master. The harness steps it at the
//! control rate, just before the controller.

use crate::rng::SimRng;
use hitch_core::{FlatReference, Plant, RigidBodyState, Trajectory};
use nalgebra::Vector3;

/// What a reference source sees when the harness steps it.
#[derive(Debug)]
pub struct ReferenceContext<'a, P: Plant> {
    /// Time (s).
    pub t: f64,
    /// The plant.
    pub plant: &'a P,
    /// Its true state.
    pub x: &'a P::State,
    /// The controller's state (truth or estimate).
    pub estimate: &'a RigidBodyState,
}

/// A reference stepped by the harness at the control rate.
pub trait ReferenceSource<P: Plant> {
    /// What it gives the controller.
    type Output;
    /// The reference at `c.t`. Randomness only from `rng` (the reference's own stream).
    fn reference(&mut self, c: &ReferenceContext<'_, P>, rng: &mut SimRng) -> Self::Output;
    /// The reference that would be given at `t`, if known in advance (a fixed trajectory):
    /// used to draw the planned path in the log. `None` for sources that replan.
    fn preview(&self, t: f64) -> Option<Self::Output> {
        let _ = t;
        None
    }
    /// Duration (s); `f64::INFINITY` when open-ended.
    fn duration(&self) -> f64 {
        f64::INFINITY
    }
    /// Clear internal state before a new run.
    fn reset(&mut self) {}
    /// Move the events of the last [`Self::reference`] call into `out` (an operator's
    /// commands: [`crate::operator::Operated`]); the harness logs them at that call's time.
    /// None by default.
    fn take_events(&mut self, out: &mut Vec<hitch_core::PlantEvent>) {
        let _ = out;
    }
    /// Whether `other` follows the same schedule as `self`: at the same time both give the same
    /// reference, bit for bit, whatever the state, the estimate and the random stream, up to
    /// what [`Self::reference_from`] adds of each source's own (two equal fixed trajectories;
    /// a tether reference's platform state). Runs flown side by side
    /// ([`crate::Simulation::run_lanes`]) then evaluate the first one's at each control tick
    /// and hand it to the others. `false` by default.
    fn same_schedule(&self, other: &Self) -> bool
    where
        Self: Sized,
    {
        let _ = other;
        false
    }
    /// What [`Self::reference`] gives at `c.t` when a source with the same schedule
    /// ([`Self::same_schedule`]) gave `shared` at the same time (the same bits of `t`), without
    /// evaluating the schedule again. By default `shared` itself.
    fn reference_from(&mut self, c: &ReferenceContext<'_, P>, shared: &Self::Output) -> Self::Output
    where
        Self::Output: Clone,
    {
        let _ = c;
        shared.clone()
    }
}

impl<P: Plant, T: Trajectory> ReferenceSource<P> for T {
    type Output = T::Output;
    #[inline]
    fn reference(&mut self, c: &ReferenceContext<'_, P>, _rng: &mut SimRng) -> T::Output {
        self.eval(c.t)
    }
    fn same_schedule(&self, other: &Self) -> bool {
        self.same_as(other)
    }
    fn preview(&self, t: f64) -> Option<T::Output> {
        Some(self.eval(t))
    }
    fn duration(&self) -> f64 {
        Trajectory::duration(self)
    }
}

/// A reference the harness can log and score: the vehicle's flat reference when it has one.
///
/// Plant-specific references (a load trajectory, tether coordinates on a moving platform)
/// return `None` when they do not fix the vehicle's position; the vehicle-position metrics and
/// the position-error divergence limit then do not apply, and a probe scores what is tracked.
pub trait LoggableReference {
    /// The vehicle's flat reference (position to snap, yaw), if this reference gives one.
    fn flat(&self) -> Option<FlatReference>;

    /// What the log's `/reference`, `/reference/pose` and the planned path show: by default the
    /// vehicle's flat reference; a reference for another body (a slung load) shows that body's.
    fn logged(&self) -> Option<FlatReference> {
        self.flat()
    }

    /// The position of [`Self::flat`], all that the harness's tracking metrics and divergence
    /// limit need: a reference whose flat reference costs more than its position (the tether's,
    /// a jet through the platform's motion) gives it directly.
    #[inline]
    fn position(&self) -> Option<Vector3<f64>> {
        self.flat().map(|f| f.p)
    }

    /// The yaw of [`Self::flat`] (rad).
    #[inline]
    fn heading(&self) -> Option<f64> {
        self.flat().map(|f| f.yaw)
    }
}

impl LoggableReference for FlatReference {
    #[inline]
    fn flat(&self) -> Option<FlatReference> {
        Some(*self)
    }
}

impl LoggableReference for hitch_core::tether::TetherReference {
    /// The vehicle's world reference, when the source knows the platform's motion.
    #[inline]
    fn flat(&self) -> Option<FlatReference> {
        self.vehicle()
    }

    #[inline]
    fn position(&self) -> Option<Vector3<f64>> {
        self.vehicle_position()
    }

    #[inline]
    fn heading(&self) -> Option<f64> {
        self.platform.map(|_| self.yaw[0])
    }
}

impl LoggableReference for hitch_core::slung::LoadReference {
    /// `None`: a load reference does not fix the vehicle's position (the cable's direction
    /// depends on the load's acceleration and the swing); the load is scored by
    /// `LoadPosition` of hitch-scenario's slung family.
    #[inline]
    fn flat(&self) -> Option<FlatReference> {
        None
    }

    /// The load's reference: the log shows where the load should be.
    fn logged(&self) -> Option<FlatReference> {
        Some(hitch_core::slung::LoadReference::flat(self))
    }
}

impl LoggableReference for hitch_core::contact::MasterCommand {
    /// `None`: the master commands a velocity or a force, not the vehicle's position.
    fn flat(&self) -> Option<FlatReference> {
        None
    }
    /// The operator's goal for the tip, when the source gives one.
    fn logged(&self) -> Option<FlatReference> {
        self.goal_w.map(|p| FlatReference::hover(p, self.yaw))
    }
}
