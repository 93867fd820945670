//! The vocabulary of a multirotor pushing on surfaces with a passive compliant tool (Mohammadi,
//! Bicego, Franchi, Barcelli & Prattichizzo, *Aerial Tele-Manipulation with Passive Tool via
//! Parallel Position/Force Control*, Applied Sciences 11, 8955, 2021; "the paper"): the contact
//! frame, the soft-finger friction limits of the paper's eq. (3) with the projection of a
//! commanded force into them (eqs. 10–11), and the contact signal a force/torque sensor
//! measures (the contact-tool plant in `hitch-dynamics::contact_tool` provides it).
//!
//! ## The contact frame and signs
//!
//! `C = {o, t, n}` is placed at the contact point: `n` is the surface normal pointing **into**
//! the surface (the direction the tool pushes), `t = n × d / |n × d|` is orthogonal to the tool
//! arm `d` (so that `d` has no `t` component, as the paper's Sec. 3.2 asks), and `o = t × n`.
//! A force `f = [f_o, f_t, f_n]` in `C` is the force the tool applies **to the object**; the
//! vehicle feels `−f`. Pushing is `f_n > 0`.
//!
//! ## The friction limits (the paper's eq. 3)
//!
//! A soft-finger contact transmits the three force components and the torque about the normal;
//! the disk of radius `r_d` also carries a tilting torque until one edge lifts:
//!
//! ```text
//! f_n ≥ 0,   |f_o, f_t| ≤ μ_s f_n,   |τ_n| ≤ μ_t f_n,   |τ_o, τ_t| ≤ r_d f_n
//! ```
//!
//! ([`FrictionLimits::holds`]). [`FrictionLimits::project`] is the paper's `σ`: a commanded
//! force outside the cone is rotated onto it (norm kept) and its normal force raised to what
//! the torque needs, if it is short of it.

use crate::error::{ParamError, check_non_negative, check_positive};
use crate::signals::Signal;
use nalgebra::{Matrix3, Vector3};

/// The friction coefficients and disk radius of a soft-finger contact (the paper's eq. 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionLimits {
    /// Linear (Coulomb) friction coefficient `μ_s` (–).
    pub mu_s: f64,
    /// Torsional friction coefficient `μ_t` (m): `|τ_n| ≤ μ_t f_n`.
    pub mu_t: f64,
    /// Radius of the tool's disk `r_d` (m): `|τ_o, τ_t| ≤ r_d f_n` before an edge lifts.
    pub disk_radius: f64,
}

impl FrictionLimits {
    /// Limits for a disk of radius `r` with friction coefficient `μ` and uniform pressure: the
    /// torsional coefficient of a uniformly pressed disk, `μ_t = 2 μ r / 3` (the integral of
    /// `μ ρ p dA` over the disk).
    pub fn uniform_disk(mu: f64, r: f64) -> Self {
        Self { mu_s: mu, mu_t: 2.0 * mu * r / 3.0, disk_radius: r }
    }

    /// Check that every coefficient is finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("mu_s", self.mu_s)?;
        check_positive("mu_t", self.mu_t)?;
        check_positive("disk_radius", self.disk_radius)?;
        Ok(())
    }

    /// The smallest normal force that carries the torque `tau = [τ_o, τ_t, τ_n]` (in `C`):
    /// `max(|τ_n| / μ_t, |τ_o, τ_t| / r_d)`.
    pub fn torque_normal_force(&self, tau: &Vector3<f64>) -> f64 {
        let tilt = (tau.x * tau.x + tau.y * tau.y).sqrt();
        (tau.z.abs() / self.mu_t).max(tilt / self.disk_radius)
    }

    /// Whether the wrench `f, tau` (in `C`) satisfies the paper's eq. (3), to a relative
    /// tolerance `tol` of the force's size.
    pub fn holds(&self, f: &Vector3<f64>, tau: &Vector3<f64>, tol: f64) -> bool {
        let slack = tol * (1.0 + f.norm());
        let tangential = (f.x * f.x + f.y * f.y).sqrt();
        f.z >= -slack
            && tangential <= self.mu_s * f.z + slack
            && tau.z.abs() <= self.mu_t * f.z + slack
            && (tau.x * tau.x + tau.y * tau.y).sqrt() <= self.disk_radius * f.z + slack
    }

    /// The paper's `σ` (eqs. 10–11): a commanded force `f*` (in `C`) made feasible for the
    /// torque `tau` the contact carries, with the minimum rotation and the minimum increase of
    /// the normal force (the paper's words).
    ///
    /// `f*` is kept when it satisfies eq. (3) for `tau` ([`Self::holds`]). Otherwise, outside
    /// the translational cone it is rotated about `a = f* × n / |f* × n|` by `α = β − γ` (`β`
    /// its angle from `n`, `γ = atan μ_s`) onto the cone's surface, its norm kept; then its
    /// normal component is raised, if need be, to `f_τ` = [`Self::torque_normal_force`], the
    /// least normal force that carries the torque. The result satisfies eq. (3).
    ///
    /// Two departures from the text, both towards eq. (3) itself. The paper's test and
    /// increase, `|f*_o, f*_t| / μ_s + (r_d² + μ_t²)^{-1/2} |τ| ≤ f*_n`, (i) do not imply
    /// eq. (3)'s torsion and tilt bounds (a pure twist `τ_n` needs `|τ_n| / μ_t`, more than
    /// `|τ_n| / (r_d² + μ_t²)^{1/2}`), and (ii) *add* the torque's share to a command that may
    /// already carry it, while eq. (3)'s bounds are separate (the plant's disk slides, twists
    /// and rolls onto its edge each at its own limit, `hitch_dynamics::contact_tool`). The sum
    /// feeds back: pushing tilts the vehicle, the tilt loads the tool's joint, the joint's
    /// torque raised the command, which pushed harder (measured in the stationary-object case
    /// with a 2 N press held with 0.5 N and 0.3 N along the plate: the command rose to 3.7 N
    /// and the contact was lost 8 s into the press; with the bounds taken separately the
    /// command stays the operator's). A command that does not push (`f*_n ≤ 0`) goes to the
    /// apex, `f_τ n`: rotated onto the cone, a pull away from the surface would become a push
    /// into it.
    pub fn project(&self, f: &Vector3<f64>, tau: &Vector3<f64>) -> Vector3<f64> {
        let n = Vector3::z();
        if self.holds(f, tau, 0.0) {
            return *f;
        }
        let f_tau = self.torque_normal_force(tau);
        let norm = f.norm();
        if norm == 0.0 || f.z <= 0.0 {
            return n * f_tau;
        }
        let gamma = self.mu_s.atan();
        let beta = (f.z / norm).clamp(-1.0, 1.0).acos();
        let mut on_cone = if beta <= gamma {
            // Inside the cone already: only the torque's normal force can be missing.
            *f
        } else {
            let axis = f.cross(&n);
            let a = if axis.norm() > 1e-12 * norm { axis.normalize() } else { Vector3::x() };
            let alpha = beta - gamma;
            // Rodrigues' formula; a ⊥ f, so the (1 − cos α)(a·f) a term vanishes.
            f * alpha.cos() + a.cross(f) * alpha.sin()
        };
        on_cone.z = on_cone.z.max(f_tau);
        on_cone
    }
}

/// The contact frame `C` in the world: its axes `o, t, n` as columns (see the module docs).
pub type ContactFrame = Matrix3<f64>;

/// The contact frame for an inward surface normal `n` and a tool arm `d` (both world): `t ⊥
/// n, d`, `o = t × n`. When `d ∥ n`, `t` is taken horizontal (`n × e_z`), or `e_y` when `n` is
/// vertical too.
pub fn contact_frame(n: &Vector3<f64>, d: &Vector3<f64>) -> ContactFrame {
    let n = n.normalize();
    let mut t = n.cross(d);
    if t.norm() < 1e-9 * d.norm().max(1e-300) || t.norm() < 1e-12 {
        t = n.cross(&Vector3::z());
        if t.norm() < 1e-9 {
            t = Vector3::y();
        }
    }
    let t = t.normalize();
    let o = t.cross(&n);
    Matrix3::from_columns(&[o, t, n])
}

/// What a force/torque sensor between the tool and the object reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactMeasurement {
    /// Whether the tool touches a surface.
    pub in_contact: bool,
    /// The force on the object in `C`, `[f_o, f_t, f_n]` (N); zero out of contact.
    pub force_c: Vector3<f64>,
    /// The torque on the object about the contact point in `C`, `[τ_o, τ_t, τ_n]` (N·m).
    pub torque_c: Vector3<f64>,
    /// `C` in the world (columns `o, t, n`); out of contact, the frame the tool would touch the
    /// nearest surface in.
    pub frame: ContactFrame,
    /// The contact point (m, world); out of contact, the tool's tip.
    pub point_w: Vector3<f64>,
}

impl Default for ContactMeasurement {
    fn default() -> Self {
        Self {
            in_contact: false,
            force_c: Vector3::zeros(),
            torque_c: Vector3::zeros(),
            frame: Matrix3::identity(),
            point_w: Vector3::zeros(),
        }
    }
}

/// The signal "contact wrench at the tool" of a contact-tool plant.
#[derive(Debug, Clone, Copy)]
pub struct ContactSignal;
impl Signal for ContactSignal {
    type Data = ContactMeasurement;
    const NAME: &'static str = "contact_wrench";
}

/// What a haptic master device commands (the paper's Sec. 3.2): the position of its handle
/// from the centre of its workspace, read as a velocity command in free flight (eq. 8) and as a
/// force command in contact (eq. 9), and the heading the operator asks for.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MasterCommand {
    /// The handle's position `x_m` from the workspace centre (m, in the device's frame).
    pub x_m: Vector3<f64>,
    /// The operator's heading command `ψ_p` (rad).
    pub yaw: f64,
    /// Where the vehicle would be with the tool's tip at the operator's goal, when the source
    /// knows it (m, world): for logs and viewers; the controller does not read it.
    pub goal_w: Option<Vector3<f64>>,
}

/// Check a force command (N) against the largest force the vehicle can push with, `f_max`: an
/// error names `field`, the command's size and the bound.
pub fn check_force_command(field: &str, f: &Vector3<f64>, f_max: f64) -> Result<(), ParamError> {
    check_non_negative("f_max", f_max)?;
    if !f.iter().all(|c| c.is_finite()) {
        return Err(ParamError::new(field, format!("{:?}", f.as_slice()), "finite components (N)"));
    }
    if f.norm() > f_max {
        return Err(ParamError::new(
            field,
            format!("|f| = {:.3} N", f.norm()),
            format!("at most {f_max:.3} N (the vehicle's thrust beyond its weight)"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn limits() -> FrictionLimits {
        FrictionLimits::uniform_disk(0.6, 0.02)
    }

    /// A deterministic stream of numbers in [−1, 1) (a 64-bit LCG), for property checks
    /// without a test-only dependency.
    fn stream(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    #[test]
    fn the_projection_lands_in_the_limits_keeps_feasible_forces_and_the_norm() {
        let l = limits();
        let mut r = stream(7);
        let (mut kept, mut moved) = (0, 0);
        for _ in 0..20_000 {
            // Biased towards the surface, so that both branches are exercised.
            let f = Vector3::new(r(), r(), r() + 0.7) * 5.0;
            let tau = Vector3::new(r(), r(), r()) * 0.02 * if r() > 0.0 { 1.0 } else { 0.0 };
            let p = l.project(&f, &tau);
            assert!(l.holds(&p, &tau, 1e-12), "f {f:?} tau {tau:?} -> {p:?}");
            let f_tau = l.torque_normal_force(&tau);
            if l.holds(&f, &tau, 0.0) {
                assert_eq!(p, f);
                kept += 1;
            } else if f.z <= 0.0 {
                // A pull goes to the apex.
                assert_eq!(p, Vector3::z() * f_tau);
                moved += 1;
            } else {
                // Rotated onto the cone (norm kept) when outside it, then the normal raised to
                // the torque's need, never beyond: the least normal force eq. (3) allows.
                let tangential = (f.x * f.x + f.y * f.y).sqrt();
                let outside = (f.z / f.norm()).acos() > l.mu_s.atan();
                let pt = (p.x * p.x + p.y * p.y).sqrt();
                if outside {
                    let rotated_z = (f.norm().powi(2) - pt * pt).sqrt();
                    assert_relative_eq!(p.z, rotated_z.max(f_tau), epsilon = 1e-9 * (1.0 + f.norm()));
                    assert_relative_eq!(pt, l.mu_s * rotated_z, epsilon = 1e-9 * (1.0 + f.norm()));
                    // The rotation stays in the plane of f and n: the tangential direction is kept.
                    if tangential > 1e-9 {
                        assert_relative_eq!(p.x * f.y - p.y * f.x, 0.0, epsilon = 1e-9);
                    }
                } else {
                    assert_eq!((p.x, p.y), (f.x, f.y));
                    assert_eq!(p.z, f_tau);
                }
                moved += 1;
            }
        }
        assert!(kept > 1000 && moved > 1000, "kept {kept}, moved {moved}");
    }

    #[test]
    fn the_projection_of_special_commands() {
        let l = limits();
        let z = Vector3::zeros();
        // Straight out of the surface, or along it: no push.
        assert_eq!(l.project(&Vector3::new(0.0, 0.0, -2.0), &z), z);
        assert_eq!(l.project(&Vector3::new(0.3, -2.0, 0.0), &z), z);
        // Zero with a twist: the normal force the twist needs, nothing else.
        let tau = Vector3::new(0.0, 0.0, 0.01);
        assert_relative_eq!(l.project(&z, &tau), Vector3::new(0.0, 0.0, 0.01 / l.mu_t), epsilon = 1e-15);
        // A pure twist needs more than the paper's (r_d² + μ_t²)^{-1/2} |τ| reserve.
        assert!(l.torque_normal_force(&tau) > 0.01 / (l.disk_radius.powi(2) + l.mu_t.powi(2)).sqrt());
    }

    #[test]
    fn the_contact_frame_is_right_handed_with_d_in_the_o_n_plane() {
        let n = Vector3::new(1.0, 0.0, 0.0);
        let d = Vector3::new(0.5, 0.0, 0.2);
        let c = contact_frame(&n, &d);
        assert_relative_eq!(c.determinant(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(c.transpose() * c, Matrix3::identity(), epsilon = 1e-12);
        assert_relative_eq!(c.column(2).into_owned(), n, epsilon = 1e-15);
        assert_relative_eq!(c.column(1).dot(&d), 0.0, epsilon = 1e-15);
        // The paper's case: o is up, t lateral.
        assert_relative_eq!(c.column(0).into_owned(), Vector3::z(), epsilon = 1e-12);
        // Degenerate arm along the normal.
        let c = contact_frame(&n, &n);
        assert_relative_eq!(c.determinant(), 1.0, epsilon = 1e-12);
    }

    #[test]
    fn force_commands_beyond_the_vehicle_are_refused_by_name() {
        let e = check_force_command("operator.force", &Vector3::new(30.0, 0.0, 0.0), 12.0).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("operator.force") && m.contains("30.000") && m.contains("12.000"), "{m}");
        assert!(check_force_command("f", &Vector3::new(3.0, 0.0, 0.0), 12.0).is_ok());
    }
}
