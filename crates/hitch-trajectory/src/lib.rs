//! # hitch-trajectory
//!
//! Reference trajectories for hitch. Every trajectory implements [`hitch_core::Trajectory`] with
//! `Output = FlatReference`: position with analytic derivatives up to snap, yaw up to its second
//! derivative, ready for flatness feedforward. This release has the analytic primitives
//! ([`primitives`]): hover, smoothed step, circle with smooth ramp-in, figure-eight.
//!
//! ```
//! use hitch_core::Trajectory;
//! use hitch_trajectory::primitives::Circle;
//! use nalgebra::Vector3;
//!
//! let c = Circle { center: Vector3::new(0.0, 0.0, 1.0), radius: 1.5, period: 6.0, ramp: 2.0, yaw: 0.0 };
//! let r = c.eval(0.0);
//! assert_eq!(r.v.norm(), 0.0); // ramps in from rest
//! let r = c.eval(10.0);
//! assert!((r.v.norm() - 1.5 * std::f64::consts::TAU / 6.0).abs() < 1e-12);
//! ```

#[cfg(feature = "constrained")]
pub mod constrained;
pub mod flatness;
pub mod intercept;
pub mod minsnap;
pub mod polynomial;
pub mod primitives;
pub mod timealloc;

#[cfg(feature = "constrained")]
pub use constrained::{
    BoxCorridor, ConstrainedError, ConstrainedProblem, ConstrainedSolution, Family, Limits,
};
pub use flatness::{FlatInputs, FlatnessError, flat_inputs};
pub use intercept::{
    InterceptError, InterceptOptions, InterceptTrajectory, MotionModel, TargetPrediction, VehicleStart,
    fit_target, plan_intercept,
};
pub use minsnap::{EndCondition, MinDerivSolution, WaypointProblem};
pub use polynomial::{PiecewisePolynomial, PiecewisePolynomial1};
pub use primitives::{Circle, FigureEight, Hover, SmoothStep};
pub use timealloc::{RefinedTimes, TimeRefinement, initial_durations, refine_durations};
