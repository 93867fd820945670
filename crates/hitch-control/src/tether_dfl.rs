//! Dynamic feedback linearization of a vehicle tethered to a moving platform through a passive
//! winch (Tognon & Franchi, IFAC 2017, Sec. 3; "the paper"; the vocabulary is in
//! [`hitch_core::tether`]).
//!
//! Outputs `y = [l, φ, δ, ψ]` (the link coordinates and the vehicle's ZYX yaw). The thrust is
//! extended with a double integrator (`T, Ṫ` are controller state, `T̈` the new input), so that
//! with `ū = [T̈, τ]` every output's highest derivative is affine in `ū` (paper eqs. 8–11):
//! `y_q⁽⁴⁾ = b̄ + Ē_q ū`, `ψ̈ = b̄_ψ + ē_ψ ū`. The control law (eq. 11) picks `ū` so that
//! `y⁽⁴⁾ = v`, `ψ̈ = v₄`, and the outer loop (eq. 13) places the poles of the error dynamics:
//! `v_i = y_{i,d}⁽⁴⁾ + k_{i,3} ξ_i⁽³⁾ + k_{i,2} ξ̈_i + k_{i,1} ξ̇_i + k_{i,0} ξ_i` with `ξ = y_d − y`.
//!
//! ## How `b̄` and `Ē` are computed
//!
//! Rather than the paper's route through `M̄ = M⁻¹` and the derivatives of `a = −c − g − n − w`
//! (which the paper leaves unexpanded), the controller uses the equivalent relation between the
//! thrust vector and the outputs (the paper's Sec. 4, [`hitch_core::tether::thrust_vector`]):
//! `T R_R e₃ = Φ(q, q̇, q̈, t)`, where `Φ⁽ᵏ⁾` is affine in `q⁽ᵏ⁺²⁾` with the coefficient
//! `A = ∂Φ/∂q̈ = R_C J_q diag(m + J̄_W, m, m)`. Evaluating `Φ` with jets gives, in turn,
//!
//! ```text
//! q̈  = A⁻¹ (T R_R e₃ − Φ|_{q̈=0})                                 (the model's acceleration)
//! q⃛  = A⁻¹ (d/dt(T R_R e₃) − Φ̇|_{q⃛=0})
//! f̈  = A v + Φ̈|_{q⁽⁴⁾=0}                                          (the thrust vector's 2nd derivative that gives q⁽⁴⁾ = v)
//! f̈  = R_R (T̈ e₃ + 2Ṫ ω × e₃ + T ω × (ω × e₃) + T ω̇ × e₃)        (what T̈ and ω̇ = J⁻¹(τ − ω × Jω) make it)
//! ```
//!
//! The last line is solved for `T̈` and `ω̇_x, ω̇_y` (`ω̇ × e₃ = [ω̇_y, −ω̇_x, 0]`: the paper's matrix
//! `T = [e₃, −(u₁/J₁₁) e₂, (u₁/J₂₂) e₁]` once `ω̇` is written through `τ`); the yaw row
//! `ψ̈ = h(R_R)·ω̇ + ḣ·ω` (`ψ̇ = h·ω`, `h = ∂ψ/∂ω`) gives `ω̇_z`, and `τ = J ω̇ + ω × J ω`. Solving the
//! three steps is the same as inverting the paper's `Ē = [M̄ J_qᵀ R_Cᵀ R_R T, 0; ẽ₂, ẽ₃]`: `Ē`
//! is singular exactly when `A` is (`l = 0` or `cos δ = 0`), when `T = 0`, or when `h_z = 0`
//! (`ẽ₂ = 0`, a quarter-turn roll or pitch); the controller then reports the fault
//! `singular_decoupling` and holds its thrust with zero torque instead of dividing by zero.
//!
//! The platform's motion enters through `Φ` to the 4th order of its position and the 3rd of
//! its angular velocity ([`hitch_core::tether::PlatformFeed`]). The first three lines come
//! from one [`ThrustSeries`]: `Φ`'s jets evaluated once, order by order, solving each line for
//! its top input as its order is reached (one evaluation where three jets of 3, 4 and 5
//! coefficients did the same, to round-off).
//!
//! ```
//! use hitch_control::tether_dfl::{TetherDfl, TetherGains};
//! use hitch_core::tether::{LinkCoordinates, PlatformState, TetherModel, TetherReference};
//! use hitch_core::{Controller, RigidBodyState, Sampled};
//! use nalgebra::{UnitQuaternion, Vector3};
//!
//! let model = TetherModel::paper();
//! let mut c = TetherDfl::new(model, TetherGains::paper()).unwrap();
//! // At the reference on a still platform the thrust carries the weight and the steady pull.
//! let q = Vector3::new(2.0, 1.0, 0.0);
//! let pf = PlatformState::at_rest(Vector3::zeros(), UnitQuaternion::identity());
//! let f = hitch_core::tether::thrust_vector(&model, &hitch_core::jet::Jet::constant(q), &pf.position_jet(), &pf.rotation_jet()).thrust.value();
//! let mut x = RigidBodyState::default();
//! x.q_wb = hitch_core::tether::thrust_attitude(&f, 0.0).unwrap();
//! let aux = (Some(Sampled { t: 0.0, value: LinkCoordinates { q, q_dot: Vector3::zeros() } }), Some(Sampled { t: 0.0, value: pf }));
//! let u = c.update(0.0, &x, &aux, &TetherReference::hold(q, 0.0));
//! assert!((u.thrust - f.norm()).abs() < 1e-9 && u.torque_b.norm() < 1e-9);
//! ```

use hitch_core::jet::Jet;
use hitch_core::tether::{
    LinkCoordinates, LinkTrig, ORDER, PlatformFeed, PlatformState, TetherCoordinates, TetherModel,
    TetherReference, ThrustSeries, thrust_sensitivity_at, thrust_vector_at,
};
use hitch_core::{Controller, Diagnostics, Fault, ParamError, RigidBodyState, Sampled, ThrustTorqueCmd};
use nalgebra::{Matrix3, Vector3};

/// The coefficients `[k₀, k₁, k₂, k₃]` of `s⁴ + k₃ s³ + k₂ s² + k₁ s + k₀ = Π (s − pᵢ)` (real poles).
fn quartic(p: [f64; 4]) -> [f64; 4] {
    // Expand (s − p₁)(s − p₂)(s − p₃)(s − p₄) coefficient by coefficient.
    let mut c = [1.0, 0.0, 0.0, 0.0, 0.0]; // c[i] multiplies s^(4−i) as the product grows
    for (n, pi) in p.iter().enumerate() {
        for i in (1..=n + 1).rev() {
            c[i] -= pi * c[i - 1];
        }
    }
    [c[4], c[3], c[2], c[1]]
}

/// Gains of the outer loop (paper eq. 13), set by the poles of the error dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherGains {
    /// `[k₀, k₁, k₂, k₃]` for each of `l, φ, δ`.
    pub k_q: [[f64; 4]; 3],
    /// `[k₀, k₁]` for the yaw.
    pub k_yaw: [f64; 2],
    /// The poles they place (for reports).
    pub poles_q: [f64; 4],
    /// The yaw poles.
    pub poles_yaw: [f64; 2],
}

impl TetherGains {
    /// Gains that place the poles of every link-coordinate error at `poles_q` and of the yaw
    /// error at `poles_yaw`. The poles must be real, finite and negative (open left half-plane):
    /// an error names the offending pole.
    pub fn from_poles(poles_q: [f64; 4], poles_yaw: [f64; 2]) -> Result<Self, ParamError> {
        for (i, p) in poles_q.iter().enumerate() {
            if !(p.is_finite() && *p < 0.0) {
                return Err(ParamError::new(
                    format!("poles[{i}]"),
                    *p,
                    "a finite number < 0 (open left half-plane)",
                ));
            }
        }
        for (i, p) in poles_yaw.iter().enumerate() {
            if !(p.is_finite() && *p < 0.0) {
                return Err(ParamError::new(
                    format!("yaw_poles[{i}]"),
                    *p,
                    "a finite number < 0 (open left half-plane)",
                ));
            }
        }
        let k = quartic(poles_q);
        let k_yaw = [poles_yaw[0] * poles_yaw[1], -(poles_yaw[0] + poles_yaw[1])];
        Ok(Self { k_q: [k; 3], k_yaw, poles_q, poles_yaw })
    }

    /// The paper's poles (Sec. 5): `(−0.5, −1, −1.5, −2)` for `l, φ, δ` and `(−0.5, −1)` for yaw.
    pub fn paper() -> Self {
        Self::from_poles([-0.5, -1.0, -1.5, -2.0], [-0.5, -1.0]).expect("valid poles")
    }
}

/// The tether controller: see the module docs. Output: ideal thrust and body torque.
#[derive(Debug, Clone)]
pub struct TetherDfl {
    model: TetherModel,
    gains: TetherGains,
    /// Dynamic extension: thrust `T`, `Ṫ`, and the `T̈` of the last update.
    thrust: f64,
    thrust_rate: f64,
    thrust_acc: f64,
    last_t: Option<f64>,
    last: Option<Step>,
    fault: Option<Fault>,
}

/// What the last update computed (for diagnostics and tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Tracking errors `ξ = y_d − y` of `l, φ, δ` and their derivatives to the 3rd (model's).
    pub xi: [Vector3<f64>; 4],
    /// Yaw error and its rate.
    pub xi_yaw: [f64; 2],
    /// The model's `q̈` and `q⃛` at the update.
    pub q_ddot: Vector3<f64>,
    /// The model's `q⃛`.
    pub q_dddot: Vector3<f64>,
    /// The virtual input `v = y_q⁽⁴⁾` commanded.
    pub v: Vector3<f64>,
    /// The link force the model predicts, `J̄_W l̈ − τ̄_W` (N).
    pub link_force: f64,
}

impl TetherDfl {
    /// A controller on `model` with `gains`; the model is validated.
    pub fn new(model: TetherModel, gains: TetherGains) -> Result<Self, ParamError> {
        model.validate()?;
        Ok(Self {
            model,
            gains,
            thrust: 0.0,
            thrust_rate: 0.0,
            thrust_acc: 0.0,
            last_t: None,
            last: None,
            fault: None,
        })
    }

    /// The model.
    pub fn model(&self) -> &TetherModel {
        &self.model
    }

    /// The dynamic extension's state `(T, Ṫ)`.
    pub fn thrust_state(&self) -> (f64, f64) {
        (self.thrust, self.thrust_rate)
    }

    /// What the last update computed.
    pub fn last_step(&self) -> Option<&Step> {
        self.last.as_ref()
    }

    /// The fault now in force, if any.
    pub fn fault(&self) -> Option<&Fault> {
        self.fault.as_ref()
    }

    fn singular(&mut self, why: String) -> ThrustTorqueCmd {
        self.fault = Some(Fault { kind: "singular_decoupling", detail: why });
        self.thrust_acc = 0.0;
        ThrustTorqueCmd { thrust: self.thrust.max(0.0), torque_b: Vector3::zeros() }
    }

    /// The control law at time `t` for the vehicle's attitude and rate in `x`, the link
    /// coordinates `c`, the platform `pf` and the reference `r`.
    pub fn control(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        c: &LinkCoordinates,
        pf: &PlatformState,
        r: &TetherReference,
    ) -> ThrustTorqueCmd {
        let m = &self.model;
        let rot = x.q_wb.to_rotation_matrix().into_inner();
        let w = x.w_b;
        let e3 = Vector3::z();
        // φ's and δ's sines and cosines, shared by the sensitivity and every jet below.
        let trig = LinkTrig::new(&c.q);
        let a = thrust_sensitivity_at(m, c.q.x, &trig, &pf.q_wc.to_rotation_matrix().into_inner());
        // J_q's columns have norms 1, l cos δ, l: singular (in any useful sense) when l cos δ or l
        // is tiny.
        let conditioned = c.q.x > 1e-6 && (c.q.x * trig.delta.1).abs() > 1e-6;
        let Some(a_inv) = a.try_inverse().filter(|ai| conditioned && ai.iter().all(|v| v.is_finite())) else {
            return self.singular(format!(
                "dPhi/dq'' singular at l = {:.3} m, delta = {:.1} deg (l = 0 or |delta| = 90 deg)",
                c.q.x,
                c.q.z.to_degrees()
            ));
        };
        let z = Vector3::zeros();
        // The dynamic extension: advance (T, Ṫ) over the last period with its T̈.
        match self.last_t {
            Some(t0) if t > t0 => {
                let h = t - t0;
                self.thrust += self.thrust_rate * h + 0.5 * self.thrust_acc * h * h;
                self.thrust_rate += self.thrust_acc * h;
            }
            Some(_) => {}
            None => {
                // Start on the thrust that gives the reference's acceleration along the current
                // thrust axis, and its rate.
                let q = Jet::from_derivatives([c.q, c.q_dot, r.q[2], r.q[3], z]);
                let f =
                    thrust_vector_at(m, &q, &trig, &pf.position_jet(), &pf.attitude_jet::<ORDER>()).thrust;
                let zb = rot * e3;
                self.thrust = zb.dot(&f.value());
                self.thrust_rate = zb.dot(&f.derivative(1));
            }
        }
        self.last_t = Some(t);
        let (tt, td) = (self.thrust, self.thrust_rate);
        if tt.abs() < 1e-6 * m.mass * m.gravity.max(1.0) {
            return self.singular(format!("thrust {tt:.3e} N: the thrust direction cannot be steered"));
        }
        // q̈ and q⃛ of the model at the current state, from Φ = f and Φ̇ = ḟ, each affine in its
        // top input through A: one series of Φ's jets, solved order by order.
        let mut series = ThrustSeries::new(m, &c.q, &c.q_dot, &trig, pf);
        let f = rot * e3 * tt;
        let q_dd = a_inv * (f - series.without_top());
        series.set_top(&q_dd);
        let wxe3 = w.cross(&e3);
        let f_dot = rot * (e3 * td + wxe3 * tt);
        let q_ddd = a_inv * (f_dot - series.without_top());
        series.set_top(&q_ddd);
        let f_dd0 = series.without_top();
        // Outer loop (eq. 13).
        let xi = [r.q[0] - c.q, r.q[1] - c.q_dot, r.q[2] - q_dd, r.q[3] - q_ddd];
        let mut v = r.q[4];
        for i in 0..3 {
            let k = &self.gains.k_q[i];
            v[i] += k[0] * xi[0][i] + k[1] * xi[1][i] + k[2] * xi[2][i] + k[3] * xi[3][i];
        }
        // The thrust vector's second derivative that gives q⁽⁴⁾ = v, in the body frame, less the
        // terms without ū: c_b = T̈ e₃ + T ω̇ × e₃.
        let f_dd = a * v + f_dd0;
        let cb = rot.transpose() * f_dd - wxe3 * (2.0 * td) - w.cross(&wxe3) * tt;
        let t_acc = cb.z;
        let (wd_x, wd_y) = (-cb.y / tt, cb.x / tt);
        // Yaw (ZYX): ψ̇ = h·ω, ψ̈ = h·ω̇ + ψ̈|_{ω̇=0}.
        let (psi, psi_rate, psi_acc0, h) = yaw_terms(&rot, &w);
        if h.z.abs() < 1e-6 {
            return self.singular(format!(
                "yaw row singular: dpsi/dw_z = {:.2e} (roll or pitch at a quarter turn)",
                h.z
            ));
        }
        let xi_yaw = [wrap(r.yaw[0] - psi), r.yaw[1] - psi_rate];
        let v4 = r.yaw[2] + self.gains.k_yaw[0] * xi_yaw[0] + self.gains.k_yaw[1] * xi_yaw[1];
        let wd_z = (v4 - psi_acc0 - h.y * wd_y) / h.z;
        let wd = Vector3::new(wd_x, wd_y, wd_z);
        let j = Matrix3::from_diagonal(&m.inertia);
        let tau = j * wd + w.cross(&(j * w));
        self.thrust_acc = t_acc;
        self.fault = None;
        self.last =
            Some(Step { xi, xi_yaw, q_ddot: q_dd, q_dddot: q_ddd, v, link_force: m.link_force(q_dd.x) });
        ThrustTorqueCmd { thrust: tt, torque_b: tau }
    }
}

/// `ψ = atan2(R₁₀, R₀₀)`, `ψ̇ = h·ω`, `ψ̈` with `ω̇ = 0`, and `h = ∂ψ̇/∂ω` (body rates). With
/// `a = R₀₀`, `b = R₁₀` and a constant rate, `Ṙe₁ = R (ω × e₁)` and `R̈e₁ = R (ω × (ω × e₁))` give
/// `ȧ, ḃ, ä, b̈`; then `ψ̇ = (a ḃ − b ȧ)/n` and `ψ̈ = (a b̈ − b ä)/n − ψ̇ ṅ/n` with `n = a² + b²`,
/// `ṅ = 2 (a ȧ + b ḃ)` (the test holds this to the attitude's jet and to finite differences).
fn yaw_terms(rot: &Matrix3<f64>, w: &Vector3<f64>) -> (f64, f64, f64, Vector3<f64>) {
    let (a, b) = (rot[(0, 0)], rot[(1, 0)]);
    let we1 = Vector3::new(0.0, w.z, -w.y);
    let wwe1 = Vector3::new(-(w.y * w.y + w.z * w.z), w.x * w.y, w.x * w.z);
    let (ad, bd) = (rot.row(0).dot(&we1.transpose()), rot.row(1).dot(&we1.transpose()));
    let (add, bdd) = (rot.row(0).dot(&wwe1.transpose()), rot.row(1).dot(&wwe1.transpose()));
    let n = a * a + b * b;
    let rate = (a * bd - b * ad) / n;
    let acc = (a * bdd - b * add) / n - rate * 2.0 * (a * ad + b * bd) / n;
    let h = Vector3::new(
        0.0,
        (rot[(1, 0)] * rot[(0, 2)] - rot[(0, 0)] * rot[(1, 2)]) / n,
        (rot[(0, 0)] * rot[(1, 1)] - rot[(1, 0)] * rot[(0, 1)]) / n,
    );
    (b.atan2(a), rate, acc, h)
}

/// Wrap an angle to `(−π, π]`.
fn wrap(a: f64) -> f64 {
    let t = (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    if t == -std::f64::consts::PI { std::f64::consts::PI } else { t }
}

impl Controller for TetherDfl {
    type Reference = TetherReference;
    type Aux = (TetherCoordinates, PlatformFeed);
    type Output = ThrustTorqueCmd;

    fn update(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        aux: &(Option<Sampled<LinkCoordinates>>, Option<Sampled<PlatformState>>),
        r: &TetherReference,
    ) -> ThrustTorqueCmd {
        match aux {
            (Some(c), Some(pf)) => {
                let (c, pf) = (c.value, pf.value);
                self.control(t, x, &c, &pf, r)
            }
            _ => {
                self.fault = Some(Fault {
                    kind: "no_tether_signal",
                    detail: "no link-coordinate or platform sample yet: holding the model's weight".into(),
                });
                ThrustTorqueCmd { thrust: self.model.mass * self.model.gravity, torque_b: Vector3::zeros() }
            }
        }
    }

    fn reset(&mut self) {
        self.thrust = 0.0;
        self.thrust_rate = 0.0;
        self.thrust_acc = 0.0;
        self.last_t = None;
        self.last = None;
        self.fault = None;
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        d.values.push(("thrust_N", self.thrust));
        d.values.push(("thrust_rate_Nps", self.thrust_rate));
        d.values.push(("thrust_acc_Nps2", self.thrust_acc));
        if let Some(s) = &self.last {
            d.values.push(("xi_l_m", s.xi[0].x));
            d.values.push(("xi_phi_rad", s.xi[0].y));
            d.values.push(("xi_delta_rad", s.xi[0].z));
            d.values.push(("xi_yaw_rad", s.xi_yaw[0]));
            d.values.push(("model_link_force_N", s.link_force));
        }
        if let Some(f) = &self.fault {
            d.faults.push(f.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_place_the_poles() {
        let g = TetherGains::paper();
        // (s + 0.5)(s + 1)(s + 1.5)(s + 2) = s⁴ + 5 s³ + 8.75 s² + 6.25 s + 1.5.
        let k = g.k_q[0];
        for (a, b) in k.iter().zip([1.5, 6.25, 8.75, 5.0]) {
            assert!((a - b).abs() < 1e-12, "{k:?}");
        }
        assert_eq!(g.k_yaw, [0.5, 1.5]);
        assert_eq!(
            TetherGains::from_poles([-1.0, 0.0, -1.0, -1.0], [-1.0, -1.0]).unwrap_err().field,
            "poles[1]"
        );
        assert_eq!(TetherGains::from_poles([-1.0; 4], [-1.0, 2.0]).unwrap_err().field, "yaw_poles[1]");
    }

    #[test]
    fn yaw_terms_match_the_attitude_jet_and_finite_differences() {
        let rot = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1).into_inner();
        let w = Vector3::new(0.4, -0.7, 0.9);
        let (psi, rate, acc, h) = yaw_terms(&rot, &w);
        let yaw = |r: &Matrix3<f64>| r[(1, 0)].atan2(r[(0, 0)]);
        let at = |s: f64| rot * hitch_core::so3::exp_matrix(&(w * s));
        let dt = 1e-4;
        assert!((psi - yaw(&rot)).abs() < 1e-15);
        assert!((rate - (yaw(&at(dt)) - yaw(&at(-dt))) / (2.0 * dt)).abs() < 1e-7);
        assert!((acc - (yaw(&at(dt)) - 2.0 * psi + yaw(&at(-dt))) / (dt * dt)).abs() < 1e-5);
        assert!((h.dot(&w) - rate).abs() < 1e-14);
        // The same from the attitude's jet (Ṙ = R [ω]×) through the jet of atan2.
        let rj = Jet::<Matrix3<f64>, 3>::rotation(&rot, &Jet::constant(w));
        let r10 = Jet::<f64, 3>(rj.0.map(|m| m[(1, 0)]));
        let r00 = Jet::<f64, 3>(rj.0.map(|m| m[(0, 0)]));
        let by_jet = r10.atan2(&r00).derivatives();
        assert!((psi - by_jet[0]).abs() < 1e-15);
        assert!((rate - by_jet[1]).abs() < 1e-14 && (acc - by_jet[2]).abs() < 1e-13, "{acc} {}", by_jet[2]);
    }

    #[test]
    fn a_singular_decoupling_is_a_fault_not_a_nan() {
        let mut c = TetherDfl::new(TetherModel::paper(), TetherGains::paper()).unwrap();
        let pf = PlatformState::at_rest(Vector3::zeros(), nalgebra::UnitQuaternion::identity());
        let x = RigidBodyState::default();
        // At |δ| = 90°.
        let lc = LinkCoordinates {
            q: Vector3::new(1.0, 0.5, std::f64::consts::FRAC_PI_2),
            q_dot: Vector3::zeros(),
        };
        let u = c.control(0.0, &x, &lc, &pf, &TetherReference::hold(lc.q, 0.0));
        assert!(u.thrust.is_finite() && u.torque_b == Vector3::zeros());
        assert_eq!(c.fault().unwrap().kind, "singular_decoupling");
        // Zero thrust: a reference that asks for free fall of the vehicle (link force cancels).
        c.reset();
        let lc = LinkCoordinates { q: Vector3::new(1.0, 0.5, 0.0), q_dot: Vector3::zeros() };
        let mut r = TetherReference::hold(lc.q, 0.0);
        // l̈ = −g along the upward-tilted link is not enough to cancel everything, so force T = 0
        // through the controller's state instead.
        c.thrust = 0.0;
        c.last_t = Some(0.0);
        r.q[2] = Vector3::zeros();
        let u = c.control(0.0, &x, &lc, &pf, &r);
        assert!(u.thrust.is_finite() && u.torque_b.iter().all(|v| v.is_finite()));
        assert_eq!(c.fault().unwrap().kind, "singular_decoupling");
    }
}
