//! # hitch-control
//!
//! Control laws for hitch. Every controller implements [`hitch_core::Controller`] and knows the
//! vehicle only through the state and command types of `hitch-core` (this crate never imports a
//! plant), so it runs on any plant. The layers compose into stacks whose command levels are
//! checked at compile time ([`stack`]):
//!
//! - [`geometric::Se3Controller`]: Lee, Leok & McClamroch (CDC 2010) on SE(3), flat reference →
//!   thrust + torque, with flatness feedforward of body rate and angular acceleration and
//!   rotor-drag compensation (Faessler, Franchi & Scaramuzza, RA-L 2018);
//! - [`layers`]: position PD → acceleration; acceleration inversion → attitude + thrust;
//!   geometric attitude → body rates; body-rate → thrust + torque;
//! - [`allocation::Allocator`]: thrust + torque → rotor thrusts with saturation that keeps
//!   thrust priority;
//! - [`riccati`] (feature `lqr`, on by default; the only part that needs faer): continuous and
//!   discrete algebraic Riccati solvers with their residuals, and the LQR gains `lqr`, `dlqr`;
//! - [`freyja::FreyjaController`] (feature `lqr`): Freyja's LQG translational controller (Kulkarni
//!   et al., ICRA 2021) on the feedback-linearized model `[p, v, ψ]`, `u = u_fb + u_bc + u_ff`,
//!   an acceleration command for [`layers::AccelerationInversion`]; its disturbance observer is
//!   [`bias_observer::BiasObserver`];
//! - [`backstepping::QuadBackstepping`] and [`load_backstepping::LoadBackstepping`]: Santos'
//!   backstepping position controllers for a vehicle with a slung load (the load a disturbance;
//!   the load's position controlled through the cable), on body rates;
//! - [`hierarchical::QuadHierarchical`] and [`hierarchical::LoadHierarchical`]: Santos'
//!   hierarchical controllers by time-scale separation, with the `ε` bound of its eq. (50);
//! - [`load_geometric::LoadGeometric`]: the geometric controller of a quadrotor with a
//!   cable-suspended load (Sreenath, Lee & Kumar, CDC 2013) on `ℝ³ × S² × SO(3)`, with the
//!   system's flatness feedforward; thrust and torque;
//! - [`tether_dfl::TetherDfl`]: dynamic feedback linearization of a vehicle tethered to a
//!   moving platform through a passive winch (Tognon & Franchi, IFAC 2017): thrust and torque
//!   from the link coordinates and the platform's motion; it needs the plant's tether signals;
//! - [`force_control`]: the position cascade of Mohammadi et al. (Applied Sciences 2021, eq. 5),
//!   which flies any plant, and their parallel position/force controller for a passive contact
//!   tool (eqs. 6–14: the contact switch, the friction-cone projection, the PI force loop), with
//!   the paper's stability conditions; it needs the plant's contact-wrench signal;
//! - [`wrench_observer::MomentumObserver`]: the external wrench from the state and the commanded
//!   thrust and torque (a generalised-momentum observer), in place of a force sensor;
//! - [`cooperative::CooperativeController`]: several vehicles carrying one payload on cables
//!   (RotorTM's controller: payload wrench → cable forces → each vehicle's cable and attitude),
//!   with hitch's tension-bounded distribution (a cone program; feature `cooperative`).
//!
//! ```
//! use hitch_control::prelude::*;
//! use hitch_core::{Controller, FlatReference, RigidBodyState, RotorLayout};
//! use nalgebra::Vector3;
//!
//! let model = VehicleModel::new(1.0, Vector3::new(0.025, 0.025, 0.03)).unwrap();
//! let alloc = Allocator::new(RotorLayout::x_quad(0.2, 0.016).unwrap(), 0.0, 4.9).unwrap();
//! let mut stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
//! let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
//! let f = stack.update(0.0, &x, &(), &FlatReference::hover(x.p_w, 0.0)); // no plant signals
//! // On the reference at hover, each rotor carries a quarter of the weight.
//! assert!(f.as_slice().iter().all(|fi| (fi - 9.80665 / 4.0).abs() < 1e-12));
//! ```

pub mod allocation;
pub mod backstepping;
pub mod bias_observer;
pub mod cooperative;
pub mod force_control;
#[cfg(feature = "lqr")]
pub mod freyja;
pub mod geometric;
pub mod hierarchical;
pub mod layers;
pub mod load_backstepping;
pub mod load_geometric;
pub mod model;
#[cfg(feature = "lqr")]
pub mod riccati;
pub mod stack;
pub mod tether_dfl;
pub mod wrench_observer;

/// The controllers and the composition trait in one import.
pub mod prelude {
    pub use crate::allocation::{Actuate, Allocator};
    pub use crate::geometric::{Se3Controller, Se3Gains};
    pub use crate::layers::{
        AccelerationInversion, AttitudeController, Lowering, LoweringGains, PositionPd, RateController,
        cascade, lowering,
    };
    pub use crate::model::VehicleModel;
    pub use crate::stack::{ControllerExt, Then};
}
