//! # hitch
//!
//! Multirotors physically attached to something — tethered to a moving platform through a
//! passive winch, carrying a cable-slung load, pushing on surfaces with a compliant contact
//! tool — in one dependency. This crate re-exports hitch's layered crates, one feature per
//! layer, the way `bevy` re-exports its own:
//!
//! | module | crate | feature |
//! |---|---|---|
//! | `core` | `hitch-core`: conventions, traits, signals, manifolds | always |
//! | `dynamics` | `hitch-dynamics`: the plant models | `dynamics` (`contact` adds the contact tool and parry3d-f64) |
//! | `estimation` | `hitch-estimation`: the IMU + mocap filter, the error-state EKF | `estimation` |
//! | `control` | `hitch-control`: the control laws | `control` (`lqr` adds the Riccati solvers on faer) |
//! | `trajectory` | `hitch-trajectory`: minimum snap, flatness maps, planners | `trajectory` |
//! | `sim` | `hitch-sim`: the harness | `sim` |
//! | `scenario` | `hitch-scenario`: scenario files, the registry of plant families | `scenario` |
//! | `campaign` | `hitch-campaign`: many runs on all cores | `campaign` (default) |
//! | `validation` | `hitch-validation`: the validation suite | `validation` |
//!
//! Each feature brings the layers it needs: `scenario` brings every layer under it, `campaign`
//! brings `scenario`. With `default-features = false` and only the features named, nothing
//! else is built: `features = ["sim", "dynamics", "control", "trajectory"]` flies a plant in
//! the harness without faer, parry3d-f64, TOML, rayon or plotters (CI checks it). What each costs, in crates counted with
//! `cargo tree -e normal` (2026-12-25): `hitch-core` 24, `dynamics` 45 with `contact` (without,
//! no parry3d-f64), `control` 60 with `lqr`, `sim` 83, `scenario` 155, `campaign` 167.
//!
//! ```
//! # #[cfg(feature = "campaign")] {
//! use hitch::scenario::{Registry, RunOptions};
//! let text = r#"
//!     name = "hover"
//!     duration = 3.0
//!     [vehicle]
//!     preset = "generic_1kg"
//!     [reference]
//!     type = "hover"
//!     position = [0.0, 0.0, 1.0]
//!     [initial]
//!     position = [0.2, 0.0, 1.0]
//! "#;
//! let run = Registry::standard().load(text).unwrap().run(RunOptions::default()).unwrap();
//! assert!(run.recorder.rms_after(2.5) < 0.02);
//! # }
//! ```
//!
//! The harness alone, from Rust (`default-features = false, features = ["sim", "dynamics",
//! "control", "trajectory"]`):
//!
//! ```
//! # #[cfg(all(feature = "sim", feature = "dynamics", feature = "control", feature = "trajectory"))] {
//! use hitch::control::prelude::*;
//! use hitch::dynamics::{Multirotor, params};
//! use hitch::sim::harness::{SimConfig, Simulation};
//! use nalgebra::Vector3;
//!
//! let quad = Multirotor::new(params::generic_1kg()).unwrap();
//! let p = quad.params().clone();
//! let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
//! let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
//! let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
//! let hover = hitch::trajectory::Hover { p: Vector3::new(0.0, 0.0, 1.0), yaw: 0.0 };
//! let x0 = quad.hover_state(Vector3::new(0.3, 0.0, 0.8));
//! let config = SimConfig { duration: 5.0, log_period: None, ..SimConfig::default() };
//! let out = Simulation::builder(quad, stack, hover).config(config).build().unwrap().run(x0).unwrap();
//! assert!(out.recorder.rms_after(4.0) < 1e-3);
//! # }
//! ```

#[cfg(feature = "campaign")]
pub use hitch_campaign as campaign;
#[cfg(feature = "control")]
pub use hitch_control as control;
pub use hitch_core as core;
#[cfg(feature = "dynamics")]
pub use hitch_dynamics as dynamics;
#[cfg(feature = "estimation")]
pub use hitch_estimation as estimation;
#[cfg(feature = "scenario")]
pub use hitch_scenario as scenario;
#[cfg(feature = "sim")]
pub use hitch_sim as sim;
#[cfg(feature = "trajectory")]
pub use hitch_trajectory as trajectory;
#[cfg(feature = "validation")]
pub use hitch_validation as validation;
