//! hitch's own plant families, each registered into [`super::Registry::standard`] exactly as a
//! user's family is registered with [`super::Registry::with`].

pub use super::contact::ContactFamily;
pub use super::multirotor::{MultirotorFamily, MultirotorSetup};
pub use super::slung::SlungFamily;
pub use super::tether::TetherFamily;
