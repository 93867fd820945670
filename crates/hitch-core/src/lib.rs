//! # hitch-core
//!
//! The shared vocabulary of hitch, a library for multirotors that are physically attached to
//! something (a tether to a moving platform, a slung load, a contact tool). Every other hitch
//! crate speaks in these types:
//!
//! - conventions ([`frames`]): ENU world, FLU body, thrust along `+z_b`, gravity `−g e₃`,
//!   `g = 9.80665`, SI units, `f64`; NED/FRD conversions for the edges (PX4, the papers);
//! - states and references: [`RigidBodyState`], [`FlatReference`]; the unit sphere [`S2`] for
//!   cable and link directions; tuples of states are states ([`manifold`]);
//! - command levels ([`command`]) from acceleration down to rotor thrusts, one type per level so
//!   controller stacks are checked at compile time, and the [`Actuation`] a plant consumes;
//! - the traits [`Plant`], [`Controller`], [`Sensor`], [`Estimator`], [`Trajectory`],
//!   [`DescribeVehicle`], and the capability mechanism [`Signal`] + [`Provides`] for
//!   plant-specific measurements ([`signals`]); estimate errors and NEES ([`estimate`]);
//! - Lie-group helpers ([`so3`]), manifold states ([`Manifold`]) and integrators ([`integrate`]):
//!   RK4 in Runge–Kutta–Munthe-Kaas form (4th order on SO(3)) and semi-implicit Euler;
//! - rotor layouts and the allocation matrix ([`rotors`]), the quadrotor flatness map
//!   ([`flatness`]) and parameter errors that name field, value and range ([`ParamError`]);
//! - lanes ([`lanes`]): a vector field written once over [`lanes::Real`], evaluated for one
//!   vehicle or for four at a time in vector lanes, bit for bit the same (campaigns);
//! - jets ([`jet`]): truncated Taylor series in time, for exact time derivatives of composed
//!   expressions (the tether controller's and flatness maps' chain rules);
//! - the tethered vehicle's vocabulary ([`tether`]): platform motion, link coordinates and their
//!   signals, the model, the thrust-vector map, the tether reference;
//! - the slung load's ([`slung`]): the load signal and reference, the load flatness map;
//! - the contact tool's ([`contact`]): the contact frame, the soft-finger friction limits and
//!   the projection of a force command into them, the contact-wrench signal.
//!
//! ```
//! use hitch_core::{integrate::rk4_step, so3, RigidBodyState, Manifold};
//! use nalgebra::Vector3;
//!
//! // A torque-free body spinning about z at 1 rad/s for 1 s, integrated with RK4 on SO(3).
//! let mut x = RigidBodyState::default();
//! x.w_b = Vector3::new(0.0, 0.0, 1.0);
//! for i in 0..1000 {
//!     x = rk4_step(i as f64 * 1e-3, &x, 1e-3, |_, s| {
//!         RigidBodyState::tangent(&s.v_w, &Vector3::zeros(), &s.w_b, &Vector3::zeros())
//!     });
//! }
//! assert!((x.yaw() - 1.0).abs() < 1e-12);
//! assert!((x.q_wb.norm() - 1.0).abs() < 1e-15); // unit by construction
//! # let _ = so3::hat(&x.w_b);
//! ```

pub mod command;
pub mod contact;
pub mod error;
pub mod estimate;
pub mod flatness;
pub mod frames;
pub mod integrate;
pub mod jet;
pub mod lanes;
pub mod manifold;
pub mod reference;
pub mod rotors;
pub mod s2;
pub mod samples;
pub mod signals;
pub mod slung;
pub mod so3;
pub mod state;
pub mod tether;
pub mod traits;
pub mod wrench;

pub use command::{
    AccelerationCmd, Actuation, AttitudeThrustCmd, MAX_ROTORS, RatesThrustCmd, RotorThrusts, ThrustTorqueCmd,
    VehicleCommand,
};
pub use error::ParamError;
pub use frames::GRAVITY;
pub use manifold::{Manifold, SecondOrderState, TangentVector};
pub use reference::FlatReference;
pub use rotors::RotorLayout;
pub use s2::S2;
pub use samples::{GnssSample, HeadingSample, ImuSample, Measurement, MocapSample};
pub use signals::{Sampled, Signal, SignalSet};
pub use state::{RigidBodyState, RigidBodyTangent};
pub use traits::{
    Controller, DescribeVehicle, Diagnostics, Environment, ErrorCovariance, Estimator, Fault, Health, Plant,
    PlantEvent, Provides, ProvidesAll, Sensor, SensorContext, SensorOf, Trajectory, VehicleDescription,
};
pub use wrench::Wrench;
