//! hitch's own plant families, one folder each, registered into [`Registry::standard`] exactly
//! as a user's family is registered with [`Registry::with`]:
//!
//! - [`multirotor`]: the free-flying rigid body (`plant.kind = "multirotor"`, the default);
//! - [`tether`]: the vehicle tethered to a moving platform through a passive winch, with its
//!   encoders, platform feed and probe;
//! - [`slung`]: the vehicle carrying a cable-slung load, with its load markers and probe;
//! - [`contact`]: the vehicle with a passive compliant contact tool, with its force/torque
//!   sensor, the haptic master and its scripted operator, and its probe;
//! - [`cooperative`]: several vehicles carrying one payload on cables, with a run loop of its
//!   own for the team.
//!
//! Nothing outside this folder names a family: the loader, the CLI and campaigns read the
//! [`Registry`].
//!
//! Why the families live in this crate and not one above it (DESIGN.md sketched a crate of
//! their own): [`Scenario::from_toml`](crate::Scenario::from_toml) and
//! [`Scenario::load`](crate::Scenario::load) load with hitch's families, so the default registry
//! has to be reachable from the loader's crate; a families crate above it would leave the
//! loader with no default, or bring the arrow back down. Inside the crate the folder is the
//! boundary instead: the loader's modules never import it (`cargo xtask house` finds no circle),
//! and [`Registry::standard`] is defined here, with the families, not in the registry.

pub mod contact;
pub mod cooperative;
pub mod multirotor;
pub mod slung;
pub mod tether;

pub use contact::ContactFamily;
pub use cooperative::CooperativeFamily;
pub use multirotor::{MultirotorFamily, MultirotorSetup};
pub use slung::SlungFamily;
pub use tether::TetherFamily;

use crate::Registry;

impl Registry {
    /// hitch's five families, registered as a user's would be: the multirotor, the tethered
    /// vehicle, the slung load, the contact tool and cooperative transport.
    pub fn standard() -> Self {
        Self::empty()
            .with(MultirotorFamily)
            .with(TetherFamily)
            .with(SlungFamily)
            .with(ContactFamily)
            .with(CooperativeFamily)
    }
}
