//! # hitch-dynamics
//!
//! Plant models for hitch. Each implements [`hitch_core::Plant`], so every hitch controller can
//! fly it:
//!
//! - [`multirotor`]: Newton–Euler rigid body with an N-rotor layout, per-rotor first-order motor
//!   lag on rotor speed, rotor-speed saturation, linear + quadratic body drag relative to the
//!   wind, and an external wrench input; parameter sets with their sources in [`params`]. The
//!   base every attached-vehicle plant contains.
//! - [`tether`]: the multirotor linked to an independently moving platform by a taut link and a
//!   passive winch (Tognon & Franchi, IFAC 2017), in the link coordinates `[l, φ, δ]`, with the
//!   Lagrangian model derived in its docs and the link force as an output; [`platform`]: the
//!   platforms it rides on (at rest, a patrolling ground vehicle, a ship deck).
//! - [`slung_load`]: the multirotor carrying a point-mass load on a cable (Santos), taut-only or
//!   as a slack/taut hybrid with the inelastic taut impulse.
//! - [`cooperative`]: `N` multirotors carrying one rigid (or point-mass) payload on `N` cables,
//!   each slack or taut, with the inelastic impulse when cables tighten (RotorTM's system).
//! - `contact_tool` (feature `contact`, on by default; it brings parry3d-f64): the multirotor
//!   with a passive compliant tool pushing on box-shaped surfaces, soft-finger friction with
//!   sliding, twisting and edge lift, detachment, and a cart on wheels (Mohammadi et al. 2021).
//!
//! ```
//! use hitch_core::{integrate::rk4_step, Actuation, Environment, Plant};
//! use hitch_dynamics::{multirotor::Multirotor, params};
//! use nalgebra::Vector3;
//!
//! let quad = Multirotor::new(params::generic_1kg()).unwrap();
//! let mut x = quad.hover_state(Vector3::new(0.0, 0.0, 1.0));
//! let u = Actuation::Rotors(quad.hover_thrusts());
//! let env = Environment::default();
//! for i in 0..1000 {
//!     x = rk4_step(i as f64 * 1e-3, &x, 1e-3, |t, s| quad.derivative(t, s, &u, &env));
//! }
//! // Hover thrust holds the equilibrium.
//! assert!((quad.vehicle(&x).p_w - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-9);
//! ```

#[cfg(feature = "contact")]
pub mod contact_tool;
pub mod cooperative;
pub mod multirotor;
pub mod params;
pub mod platform;
pub mod slung_load;
#[cfg(test)]
mod test_draw;
pub mod tether;

pub use multirotor::{Multirotor, MultirotorBatch, MultirotorState};
pub use params::MultirotorParams;
