//! # hitch-trajectory
//!
//! Reference trajectories for hitch. Every trajectory implements [`hitch_core::Trajectory`] with
//! `Output = FlatReference`: position with analytic derivatives up to snap, yaw up to its second
//! derivative, ready for flatness feedforward.
//!
//! - [`primitives`]: hover, smoothed step, circle with smooth ramp-in, figure-eight;
//! - [`polynomial`]: piecewise polynomials of any degree, O(log n) evaluation;
//! - [`minsnap`]: minimum acceleration / jerk / snap / crackle through waypoints in linear time
//!   (block-tridiagonal optimality conditions), with the cost's sensitivity to segment times;
//! - [`constrained`] (feature `constrained`, on by default): the same with velocity and
//!   acceleration bounds (per axis and on the norm) and box corridors, solved by clarabel and
//!   verified on a 10× finer grid; infeasible sets are named by constraint and segment;
//! - [`timealloc`]: segment times from velocity/acceleration limits, and their refinement;
//! - [`flatness`]: flat outputs → attitude, rates, angular acceleration, thrust, torques;
//! - [`intercept`]: least-squares fit of a moving target from noisy observations and the
//!   earliest intercept that meets it within bounds;
//! - [`load`]: load references to the 6th derivative and the flatness map of a vehicle with a
//!   cable-slung load (Sreenath, Lee & Kumar, CDC 2013);
//! - [`tether`]: references for a vehicle tethered to a moving platform: the flatness map from
//!   link coordinates to thrust, attitude and torques, the patrol task, tension-bounded plans.
//!
//! ```
//! use hitch_core::Trajectory;
//! use hitch_trajectory::{EndCondition, WaypointProblem};
//! use nalgebra::Vector3;
//!
//! // Minimum snap through three waypoints, at rest at both ends.
//! let pb = WaypointProblem {
//!     waypoints: vec![Vector3::zeros(), Vector3::new(1.0, 1.0, 0.5), Vector3::new(2.0, 0.0, 1.0)],
//!     durations: vec![1.5, 1.5],
//!     order: 4,
//!     start: EndCondition::Rest,
//!     end: EndCondition::Rest,
//!     t0: 0.0,
//! };
//! let sol = pb.solve().unwrap();
//! let r = sol.trajectory.eval(1.5);
//! assert!((r.p - Vector3::new(1.0, 1.0, 0.5)).norm() < 1e-12); // passes the waypoint
//! assert!(r.v.norm() > 0.0); // without stopping
//! ```

#[cfg(feature = "constrained")]
pub mod constrained;
pub mod flatness;
pub mod intercept;
pub mod load;
pub mod minsnap;
pub mod polynomial;
pub mod primitives;
pub mod tether;
pub mod timealloc;

#[cfg(feature = "constrained")]
pub use constrained::{
    BoxCorridor, ConstrainedError, ConstrainedProblem, ConstrainedSolution, Family, Limits,
};
pub use flatness::{FlatInputs, FlatnessError, flat_inputs};
pub use intercept::{
    InterceptError, InterceptOptions, InterceptTrajectory, MotionModel, TargetObservation, TargetPrediction,
    VehicleStart, fit_target, fit_target_weighted, plan_intercept,
};
pub use minsnap::{EndCondition, MinDerivSolution, WaypointProblem};
pub use polynomial::{PiecewisePolynomial, PiecewisePolynomial1};
pub use primitives::{Circle, FigureEight, Hover, SmoothStep};
pub use timealloc::{RefinedTimes, TimeRefinement, initial_durations, refine_durations};
#[cfg(feature = "constrained")]
pub use timealloc::{Stretched, solve_stretching};
