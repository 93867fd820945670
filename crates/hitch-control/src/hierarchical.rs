//! The hierarchical controllers of Santos (*Load transportation using rotary-wing UAVs*, IST
//! Lisbon; "the paper"), designed by time-scale separation: each inner loop is assumed to have
//! converged when the outer one is designed, and the inner loops' gains are large (`1/ε`)
//! instead of carrying the outer loops' derivatives as feedforward. Both actuate on body rates
//! ([`RatesThrustCmd`], lowered by [`crate::layers::RateController`]).
//!
//! **[`QuadHierarchical`]** (Sec. 3.2, eqs. 32–50), in hitch's ENU convention:
//!
//! ```text
//! F_d = m (ẍ_d − K_p x̃ − K_v ṽ + g e₃),  r_d = F_d/|F_d|,  f = |F_d| r_dᵀ r          (eqs. 34–36)
//! Ω   = Rᵀ ((1/ε) r × r_d + (m/|F_d|) r_d × Π_{r_d} x⃛_d) + (k_ψ (ψ_d − ψ) + ψ̇_d) e₃     (eq. 47, + yaw)
//! ```
//!
//! Only the reference's jerk is fed forward; the error terms of `ṙ_d` are left to the fast
//! attitude loop. With `S = Xᵀ P X` for the position error `X = [x̃; ṽ]`
//! (`AᵀP + PA = −Q`, `A = [[0, I], [−K_p I, −K_v I]]`) and `L = ½ |r − r_d|²`, the paper
//! bounds `V̇ = Ṡ + L̇ ≤ −χᵀ Σ χ` with `χ = [|x̃|, |ṽ|, |Π_{r_d} r|]` and shows `Σ ≻ 0` (hence
//! exponential stability) for
//!
//! ```text
//! ε < 4 C₁ / (4 C₁ K_v + (C₂ + C₃)² + (C₂ + C₄)²)                                    (eq. 50)
//! C₁ = λ_min(Q),  C₂ = 2 λ_max(P) f_M / m,  C₃ = m K_p K_v / f_m,  C₄ = m |K_p − K_v²| / f_m
//! ```
//!
//! over a thrust range `[f_m, f_M]` (the paper's text lost the constants' factors; these are
//! ours, from `Ṡ = −XᵀQX + 2 Xᵀ P B ũ`, `|ũ| ≤ (f_M/m) |Π_{r_d} r|` and
//! `ṙ_d = Π_{r_d} Ḟ_d / |F_d|`, `Ḟ_d = m (K_p K_v x̃ + (K_v² − K_p) ṽ − K_v ũ + x⃛_d)`).
//! [`QuadHierarchical::epsilon_bound`] computes it with `Q = I` for a given thrust range; the
//! controller also records the range it commanded ([`QuadHierarchical::thrust_range`]). The
//! bound is sufficient, not necessary: it is far below the `ε` that works in practice (the
//! validation case reports both).
//!
//! **[`LoadHierarchical`]** (Sec. 4.2, eqs. 66–86): the load's position through the thrust
//! along the cable, the cable through the thrust across it, the thrust axis through the rates,
//! each loop assuming the outer ones frozen:
//!
//! ```text
//! U   = ẍ_Ld − K_p x̃_L − K_v ṽ_L + g e₃,  q_d = −U/|U|,  α = −|U|                  (eqs. 69–73)
//! F_∥ = q (m_Q l |ω|² + α M)                                                         (eq. 66)
//! ω_d = (1/ε₁) q × q_d,   ω̇_d = (1/ε₁) q̇ × q_d   (q_d frozen)                       (eq. 74)
//! F_⊥ = m_Q l q × Π_q (ω̇_d − K_ω (ω − ω_d) + q × q_d)                                (eq. 80)
//! F   = F_∥ + F_⊥,  f = F · r,  r_d = F/|F|
//! Ω   = (1/ε₂) Rᵀ (r × r_d) + (k_ψ (ψ_d − ψ) + ψ̇_d) e₃                               (eq. 85, + yaw)
//! ```
//!
//! With `V₂ = ½ |q − q_d|² + ½ |ω − ω_d|²`, `V̇₂ = −(1/ε₁) |q × q_d|² − K_ω |ω − ω_d|²` for a
//! frozen `q_d` (eqs. 76–81), and `L = ½ |r − r_d|²` decays at `1/ε₂` for a frozen `r_d`
//! (eqs. 82–86); the paper argues stability of the whole for small enough `ε₁, ε₂` by singular
//! perturbation and does not quantify it.
//!
//! Default gains: the vehicle's outer loop as in the backstepping controller (`K_p = 8,
//! K_v = 4`); the load's slower, and the inner loops ours, each faster than the loop it serves
//! and slower than the motors (see [`QuadHierarchicalGains::default`],
//! [`LoadHierarchicalGains::default`]).

use crate::model::{VehicleModel, yaw_rate_command};
use hitch_core::slung::{LoadMeasurement, LoadReference, LoadSignal};
use hitch_core::{
    Controller, Diagnostics, Fault, FlatReference, ParamError, RatesThrustCmd, RigidBodyState, Sampled,
};
use nalgebra::{Matrix2, Matrix3, Vector3};

/// Gains of [`QuadHierarchical`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadHierarchicalGains {
    /// Position gain `K_p` (1/s²).
    pub kp: f64,
    /// Velocity gain `K_v` (1/s).
    pub kv: f64,
    /// Time-scale parameter `ε` of the attitude loop (s): its gain is `1/ε`.
    pub epsilon: f64,
    /// Yaw gain `k_ψ` (1/s).
    pub k_yaw: f64,
}

impl Default for QuadHierarchicalGains {
    /// `K_p = 8, K_v = 4` (the paper's, Sec. 6), `ε = 0.05 s` (an attitude loop at 20 s⁻¹, three
    /// times the backstepping's `K_Ω = 7`; ours), `k_ψ = 2`.
    fn default() -> Self {
        Self { kp: 8.0, kv: 4.0, epsilon: 0.05, k_yaw: 2.0 }
    }
}

impl QuadHierarchicalGains {
    /// Check that every gain is finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (n, v) in [("kp", self.kp), ("kv", self.kv), ("epsilon", self.epsilon), ("k_yaw", self.k_yaw)] {
            hitch_core::error::check_positive(n, v)?;
        }
        Ok(())
    }
}

/// The hierarchical quadrotor controller; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadHierarchical {
    /// The controller's model (mass, gravity).
    pub model: VehicleModel,
    /// Gains.
    pub gains: QuadHierarchicalGains,
    range: Option<(f64, f64)>,
}

impl QuadHierarchical {
    /// A controller on `model` with `gains` (validated).
    pub fn new(model: VehicleModel, gains: QuadHierarchicalGains) -> Result<Self, ParamError> {
        gains.validate()?;
        Ok(Self { model, gains, range: None })
    }

    /// The range `[f_m, f_M]` of `|F_d|` commanded so far (N), `None` before the first update.
    pub fn thrust_range(&self) -> Option<(f64, f64)> {
        self.range
    }

    /// The paper's eq. (50) bound on `ε` for this controller's gains and mass over the thrust
    /// range `[f_min, f_max]` (N), with `Q = I`; `0` when `f_min ≤ 0` (no bound holds), and an
    /// error naming the field for a range that is not `0 ≤ f_min ≤ f_max`, finite.
    pub fn epsilon_bound(&self, f_min: f64, f_max: f64) -> Result<f64, ParamError> {
        if !(f_min.is_finite() && f_min >= 0.0) {
            return Err(ParamError::new("f_min", f_min, "a finite number >= 0 (N)"));
        }
        if !(f_max.is_finite() && f_max >= f_min) {
            return Err(ParamError::new("f_max", f_max, "a finite number >= f_min (N)"));
        }
        if f_min == 0.0 {
            return Ok(0.0);
        }
        let (kp, kv, m) = (self.gains.kp, self.gains.kv, self.model.mass);
        let p = lyapunov_p(kp, kv);
        let lam_max = p.symmetric_eigenvalues().max();
        let c1 = 1.0;
        let c2 = 2.0 * lam_max * f_max / m;
        let c3 = m * kp * kv / f_min;
        let c4 = m * (kp - kv * kv).abs() / f_min;
        Ok(4.0 * c1 / (4.0 * c1 * kv + (c2 + c3).powi(2) + (c2 + c4).powi(2)))
    }
}

/// The solution `P` of `AᵀP + PA = −I` for one axis of the position error,
/// `A = [[0, 1], [−K_p, −K_v]]` (the three axes decouple, so `P ⊗ I₃` is the 6×6 one and has
/// the same eigenvalues).
pub fn lyapunov_p(kp: f64, kv: f64) -> Matrix2<f64> {
    // P = [[a, b], [b, c]]: the (1,1), (1,2) and (2,2) entries of AᵀP + PA = −I give
    // −2 K_p b = −1, a − K_v b − K_p c = 0, 2 b − 2 K_v c = −1.
    let b = 1.0 / (2.0 * kp);
    let c = (2.0 * b + 1.0) / (2.0 * kv);
    let a = kv * b + kp * c;
    Matrix2::new(a, b, b, c)
}

impl Controller for QuadHierarchical {
    type Reference = FlatReference;
    type Aux = ();
    type Output = RatesThrustCmd;

    fn update(&mut self, _t: f64, x: &RigidBodyState, _: &(), d: &FlatReference) -> RatesThrustCmd {
        let (m, g) = (self.model.mass, self.model.gravity);
        let k = &self.gains;
        let rot = x.q_wb.to_rotation_matrix().into_inner();
        let r = rot.column(2).into_owned();
        let f_d = (d.a - (x.p_w - d.p) * k.kp - (x.v_w - d.v) * k.kv + Vector3::new(0.0, 0.0, g)) * m;
        let n = f_d.norm().max(1e-6 * m * g);
        let r_d = f_d / n;
        self.range = Some(match self.range {
            Some((lo, hi)) => (lo.min(n), hi.max(n)),
            None => (n, n),
        });
        let thrust = (n * r_d.dot(&r)).max(0.0);
        let jerk_ff = (Matrix3::identity() - r_d * r_d.transpose()) * d.j * (m / n);
        let w_world = r.cross(&r_d) / k.epsilon + r_d.cross(&jerk_ff);
        let mut w_b = rot.transpose() * w_world;
        w_b.z += yaw_rate_command(&rot, d.yaw, d.yaw_rate, k.k_yaw);
        RatesThrustCmd { w_b, thrust }
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        if let Some((lo, hi)) = self.range {
            d.values.push(("thrust_min_n", lo));
            d.values.push(("thrust_max_n", hi));
        }
    }
}

/// Gains of [`LoadHierarchical`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadHierarchicalGains {
    /// Load position gain `K_p` (1/s²).
    pub kp: f64,
    /// Load velocity gain `K_v` (1/s).
    pub kv: f64,
    /// Time-scale parameter `ε₁` of the cable loop (s).
    pub epsilon1: f64,
    /// Cable rate gain `K_ω` (1/s).
    pub kw: f64,
    /// Time-scale parameter `ε₂` of the attitude loop (s).
    pub epsilon2: f64,
    /// Yaw gain `k_ψ` (1/s).
    pub k_yaw: f64,
}

impl Default for LoadHierarchicalGains {
    /// Ours (the paper gives none), one time scale apart from loop to loop: the load at
    /// `K_p = 2, K_v = 2.8` (1.4 rad/s, damping 1), the cable at `ε₁ = 0.2 s`, `K_ω = 5`
    /// (poles at 5 s⁻¹), the thrust axis at `ε₂ = 0.04 s` (25 s⁻¹, as fast as 15 ms motors
    /// allow), `k_ψ = 2`. Without the feedforward the attitude loop must beat the cable loop's
    /// pull on it (`r_d` moves with `r` through `ω̇ = −q × F/(m_Q l)` at a gain of about
    /// `1/ε₁ + K_ω`): with the backstepping's outer gains (`K_p = 6, K_v = 5`) and a cable
    /// loop fast enough for them, the vehicle over-tilts on the step (we measured it).
    fn default() -> Self {
        Self { kp: 2.0, kv: 2.8, epsilon1: 0.2, kw: 5.0, epsilon2: 0.04, k_yaw: 2.0 }
    }
}

impl LoadHierarchicalGains {
    /// Check that every gain is finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (n, v) in [
            ("kp", self.kp),
            ("kv", self.kv),
            ("epsilon1", self.epsilon1),
            ("kw", self.kw),
            ("epsilon2", self.epsilon2),
            ("k_yaw", self.k_yaw),
        ] {
            hitch_core::error::check_positive(n, v)?;
        }
        Ok(())
    }
}

/// The hierarchical load controller; see the module docs.
#[derive(Debug, Clone)]
pub struct LoadHierarchical {
    /// The vehicle's model (mass, gravity).
    pub model: VehicleModel,
    /// Load mass the controller assumes (kg).
    pub load_mass: f64,
    /// Cable length the controller assumes (m).
    pub cable_length: f64,
    /// Gains.
    pub gains: LoadHierarchicalGains,
    fault: Option<Fault>,
    cable_err: f64,
}

impl LoadHierarchical {
    /// A controller for a vehicle `model` carrying `load_mass` on `cable_length` (validated).
    pub fn new(
        model: VehicleModel,
        load_mass: f64,
        cable_length: f64,
        gains: LoadHierarchicalGains,
    ) -> Result<Self, ParamError> {
        hitch_core::error::check_positive("load_mass", load_mass)?;
        hitch_core::error::check_positive("cable_length", cable_length)?;
        gains.validate()?;
        Ok(Self { model, load_mass, cable_length, gains, fault: None, cable_err: 0.0 })
    }

    /// The thrust vector `F = F_∥ + F_⊥` and the desired cable direction `q_d` for the load `y`
    /// and the reference `d`; `Err(|U|)` when `|U|` vanishes (`q_d` undefined).
    pub fn force(&self, y: &LoadMeasurement, d: &LoadReference) -> Result<(Vector3<f64>, Vector3<f64>), f64> {
        let k = &self.gains;
        let (mq, l, g) = (self.model.mass, self.cable_length, self.model.gravity);
        let m = mq + self.load_mass;
        let u = d.x[2] - (y.x_l - d.x[0]) * k.kp - (y.v_l - d.x[1]) * k.kv + Vector3::new(0.0, 0.0, g);
        let n = u.norm();
        if n.is_nan() || n <= 1e-6 * g {
            return Err(n);
        }
        let q_d = -u / n;
        let (q, w) = (y.q, y.w);
        let q_dot = w.cross(&q);
        let w_d = q.cross(&q_d) / k.epsilon1;
        let w_d_dot = q_dot.cross(&q_d) / k.epsilon1;
        let w_star = w_d_dot - (w - w_d) * k.kw + q.cross(&q_d);
        let w_star = w_star - q * q.dot(&w_star);
        Ok((q * (mq * l * w.norm_squared() - n * m) + q.cross(&w_star) * (mq * l), q_d))
    }

    /// The law for the vehicle state `x`, the load `y` and the load reference `d`.
    pub fn control(&mut self, x: &RigidBodyState, y: &LoadMeasurement, d: &LoadReference) -> RatesThrustCmd {
        let k = self.gains;
        let (f, q_d) = match self.force(y, d) {
            Ok(fq) => fq,
            Err(n) => {
                self.fault = Some(Fault {
                    kind: "load_free_fall",
                    detail: format!(
                        "|u + g e3| = {n:.2e}: the load is asked to fall freely, q_d is undefined"
                    ),
                });
                return RatesThrustCmd { w_b: Vector3::zeros(), thrust: 0.0 };
            }
        };
        self.fault = None;
        let q = y.q;
        let fn_ = f.norm().max(1e-9);
        let r_d = f / fn_;
        let rot = x.q_wb.to_rotation_matrix().into_inner();
        let r = rot.column(2).into_owned();
        let mut w_b = rot.transpose() * (r.cross(&r_d) / k.epsilon2);
        w_b.z += yaw_rate_command(&rot, d.yaw[0], d.yaw[1], k.k_yaw);
        self.cable_err = q.cross(&q_d).norm();
        RatesThrustCmd { w_b, thrust: f.dot(&r).max(0.0) }
    }
}

impl Controller for LoadHierarchical {
    type Reference = LoadReference;
    type Aux = LoadSignal;
    type Output = RatesThrustCmd;

    fn update(
        &mut self,
        _t: f64,
        x: &RigidBodyState,
        aux: &Option<Sampled<LoadMeasurement>>,
        d: &LoadReference,
    ) -> RatesThrustCmd {
        match aux {
            Some(y) => {
                let y = y.value;
                self.control(x, &y, d)
            }
            None => {
                self.fault = Some(crate::model::no_load_signal());
                RatesThrustCmd {
                    w_b: Vector3::zeros(),
                    thrust: (self.model.mass + self.load_mass) * self.model.gravity,
                }
            }
        }
    }

    fn reset(&mut self) {
        self.fault = None;
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        d.values.push(("cable_dir_err", self.cable_err));
        if let Some(f) = &self.fault {
            d.faults.push(f.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn the_lyapunov_matrix_solves_its_equation() {
        let (kp, kv) = (8.0, 4.0);
        let p = lyapunov_p(kp, kv);
        let a = Matrix2::new(0.0, 1.0, -kp, -kv);
        assert_relative_eq!(a.transpose() * p + p * a, -Matrix2::identity(), epsilon = 1e-12);
        assert!(p.symmetric_eigenvalues().min() > 0.0);
    }

    #[test]
    fn the_epsilon_bound_shrinks_with_the_thrust_range() {
        let model = VehicleModel::new(1.2, Vector3::repeat(0.02)).unwrap();
        let c = QuadHierarchical::new(model, QuadHierarchicalGains::default()).unwrap();
        let narrow = c.epsilon_bound(10.0, 14.0).unwrap();
        let wide = c.epsilon_bound(5.0, 30.0).unwrap();
        assert!(narrow > wide && wide > 0.0, "{narrow} {wide}");
        // At the bound Σ is singular: its Schur complement vanishes (the bound is eq. 50's).
        let (kp, kv, m, fm, fmx) = (8.0, 4.0, 1.2, 10.0, 14.0);
        let lam = lyapunov_p(kp, kv).symmetric_eigenvalues().max();
        let (c2, c3, c4) = (2.0 * lam * fmx / m, m * kp * kv / fm, m * (kp - kv * kv).abs() / fm);
        let s = nalgebra::Matrix3::new(
            1.0,
            0.0,
            -(c2 + c3) / 2.0,
            0.0,
            1.0,
            -(c2 + c4) / 2.0,
            -(c2 + c3) / 2.0,
            -(c2 + c4) / 2.0,
            1.0 / narrow - kv,
        );
        assert!(s.determinant().abs() < 1e-9 * (1.0 / narrow), "{}", s.determinant());
        assert_eq!(c.epsilon_bound(-1.0, 3.0).unwrap_err().field, "f_min");
        assert_eq!(c.epsilon_bound(0.0, 3.0).unwrap(), 0.0);
    }

    #[test]
    fn on_a_hover_both_hold_the_weight() {
        let model = VehicleModel::new(1.0, Vector3::repeat(0.02)).unwrap();
        let mut q = QuadHierarchical::new(model, QuadHierarchicalGains::default()).unwrap();
        let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 2.0));
        let out = q.update(0.0, &x, &(), &FlatReference::hover(x.p_w, 0.0));
        assert_relative_eq!(out.thrust, model.gravity, epsilon = 1e-12);
        assert!(out.w_b.norm() < 1e-12);
        let mut l = LoadHierarchical::new(model, 0.2, 0.5, LoadHierarchicalGains::default()).unwrap();
        let y = LoadMeasurement {
            x_l: Vector3::new(0.0, 0.0, 1.5),
            v_l: Vector3::zeros(),
            q: -Vector3::z(),
            w: Vector3::zeros(),
            taut: true,
        };
        let out = l.control(&x, &y, &LoadReference::hover(y.x_l, 0.0));
        assert_relative_eq!(out.thrust, 1.2 * model.gravity, epsilon = 1e-12);
        assert!(out.w_b.norm() < 1e-12);
    }

    /// The cable loop's Lyapunov function decreases as the paper's eq. (81) says when the thrust
    /// vector is applied (`ω̇ = −q × F/(m_Q l)`) with `q_d` frozen.
    #[test]
    fn the_cable_lyapunov_function_decreases() {
        let model = VehicleModel::new(1.0, Vector3::repeat(0.02)).unwrap();
        let k = LoadHierarchicalGains::default();
        let c = LoadHierarchical::new(model, 0.2, 0.5, k).unwrap();
        let th: f64 = 0.3;
        let q = Vector3::new(th.sin(), 0.0, -th.cos());
        let w = Vector3::new(0.0, 0.4, 0.0);
        let y = LoadMeasurement { x_l: Vector3::new(0.0, 0.0, 1.5), v_l: Vector3::zeros(), q, w, taut: true };
        let d = LoadReference::hover(y.x_l, 0.0);
        let u = d.x[2] + Vector3::new(0.0, 0.0, model.gravity);
        let q_d = -u.normalize();
        // The law's F = F_∥ + F_⊥ (as in `control`), applied.
        let w_d = q.cross(&q_d) / k.epsilon1;
        let w_d_dot = w.cross(&q).cross(&q_d) / k.epsilon1;
        let w_star = w_d_dot - (w - w_d) * k.kw + q.cross(&q_d);
        let w_star = w_star - q * q.dot(&w_star);
        let big_f = c.force(&y, &d).unwrap().0;
        assert_relative_eq!(
            big_f,
            q * (0.5 * w.norm_squared() - 1.2 * u.norm()) + q.cross(&w_star) * 0.5,
            epsilon = 1e-12
        );
        let w_dot = -q.cross(&big_f) / 0.5;
        let q_dot = w.cross(&q);
        let v_dot = (q - q_d).dot(&q_dot) + (w - w_d).dot(&(w_dot - w_d_dot));
        let want = -(q.cross(&q_d).norm_squared()) / k.epsilon1 - k.kw * (w - w_d).norm_squared();
        assert_relative_eq!(v_dot, want, epsilon = 1e-12);
        assert!(v_dot < 0.0);
    }
}
