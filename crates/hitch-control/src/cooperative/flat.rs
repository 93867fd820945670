//! The flatness map of the payload–cable system: from the payload's reference (position and its
//! derivatives to snap, yaw held) to every cable's force, direction, angular velocity and
//! angular acceleration, and every vehicle's position, velocity, acceleration and force.
//!
//! The payload's position and attitude are flat outputs of the team once the split of the
//! payload's wrench among the cables is fixed (Sreenath and Kumar, *Dynamics, control and
//! differential flatness of a quadrotor team with a cable-suspended payload*, RSS 2013; the
//! map below is derived here from the plant's Newton–Euler equations,
//! `hitch_dynamics::cooperative`). With the least-norm split the map is linear up
//! to the cable directions. For a payload whose attitude is held (`R_d = R_z(ψ)`, `ψ̇ = 0`):
//!
//! ```text
//! F = m_L (ẍ_L + g e₃),  M = 0          the wrench the cables make (the payload's Newton–Euler)
//! μ_i = R_d P⁺_i [R_dᵀ F; 0]            the cable's force on the payload (least norm), linear in F
//! μ̇_i, μ̈_i                              the same map on m_L x_L⁽³⁾, m_L x_L⁽⁴⁾
//! T_i = |μ_i|, ξ_i = −μ_i/T_i            tension, and the direction vehicle to attachment
//! ω_i = ξ_i × ξ̇_i,  ω̇_i = ξ_i × ξ̈_i     the cable's angular velocity and acceleration
//! x_i = x_L + R_d ρ_i − l_i ξ_i          the vehicle, and its two derivatives
//! F_i = m_i (ẍ_i + g e₃) − T_i ξ_i        the force its rotors must make (Newton, eq. above)
//! ```
//!
//! with the unit vector's derivatives from `hitch_core::flatness::normalize_d2` (`u = μ/|μ|`). A yaw that turns
//! moves the grasp map in the world and asks a moment `J Ω̇` the controller's model does not know
//! (it has no payload inertia): the map holds the reference's yaw and leaves its rate out.
//! `hitch-tests`' `cooperative` puts the map's states and forces into the plant and finds the
//! plant's payload acceleration, tensions and cable accelerations equal to the map's.

use super::CooperativeController;
use hitch_core::FlatReference;
use hitch_core::flatness::normalize_d2;
use nalgebra::{DVector, Rotation3, Vector3};

/// One cable and its vehicle along a payload reference, by the flatness map (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatCable {
    /// The cable's force on the payload `μ_i` (N, world).
    pub mu: Vector3<f64>,
    /// Its tension `|μ_i|` (N).
    pub tension: f64,
    /// Direction, vehicle to attachment point (unit).
    pub xi: Vector3<f64>,
    /// Its rate `ξ̇_i`.
    pub xi_dot: Vector3<f64>,
    /// The cable's angular velocity `ω_i = ξ × ξ̇` (rad/s, world).
    pub w: Vector3<f64>,
    /// Its angular acceleration `ω̇_i = ξ × ξ̈` (rad/s², world).
    pub w_dot: Vector3<f64>,
    /// The vehicle's position (m).
    pub position: Vector3<f64>,
    /// Its velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Its acceleration (m/s²).
    pub acceleration: Vector3<f64>,
    /// The non-gravitational force on the vehicle, its rotors' thrust (N, world).
    pub force: Vector3<f64>,
}

impl CooperativeController {
    /// The flatness map at the reference `r` (module docs): one [`FlatCable`] per cable, in the
    /// model's order, with the least-norm split of the reference's own wrench (no feedback).
    /// `None` where a cable would have to push or go slack (its least-norm force vanishes).
    pub fn flat_cables(&self, r: &FlatReference) -> Option<Vec<FlatCable>> {
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), r.yaw).into_inner();
        let (ml, g) = (self.model.payload_mass, self.model.gravity);
        let split = |f: &Vector3<f64>| -> DVector<f64> {
            let mut w = DVector::zeros(6);
            w.fixed_rows_mut::<3>(0).copy_from(&(rot.transpose() * f));
            &self.p_pinv * w
        };
        let nu = split(&((r.a + Vector3::z() * g) * ml));
        let nu_d = split(&(r.j * ml));
        let nu_dd = split(&(r.s * ml));
        self.model
            .cables
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let part = |v: &DVector<f64>| rot * v.fixed_rows::<3>(3 * i).into_owned();
                let (mu, mu_d, mu_dd) = (part(&nu), part(&nu_d), part(&nu_dd));
                let tension = mu.norm();
                if tension.is_nan() || tension <= 1e-9 {
                    return None;
                }
                let (u, u_d, u_dd) = normalize_d2(&mu, &mu_d, &mu_dd);
                let (xi, xi_dot, xi_ddot) = (-u, -u_d, -u_dd);
                let l = c.length;
                let acceleration = r.a - xi_ddot * l;
                Some(FlatCable {
                    mu,
                    tension,
                    xi,
                    xi_dot,
                    w: xi.cross(&xi_dot),
                    w_dot: xi.cross(&xi_ddot),
                    position: r.p + rot * c.attach - xi * l,
                    velocity: r.v - xi_dot * l,
                    acceleration,
                    force: (acceleration + Vector3::z() * g) * c.vehicle_mass - xi * tension,
                })
            })
            .collect()
    }
}
