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
//! from one [`ThrustSeries`](hitch_core::tether::ThrustSeries): `Φ`'s jets evaluated once, order by order, solving each line for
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

mod lanes;
mod law;

use hitch_core::jet::Jet;
use hitch_core::lanes::{LANES, Real, rotation};
use hitch_core::tether::{
    LinkCoordinates, LinkTrig, ORDER, PlatformFeed, PlatformState, SeriesModel, SeriesPlatform,
    TetherCoordinates, TetherModel, TetherReference, thrust_vector_at,
};
use hitch_core::{
    Controller, Diagnostics, Fault, ParamError, RigidBodyState, Sampled, SignalSet, ThrustTorqueCmd,
};
use law::{LawIn, LawOut};
use nalgebra::Vector3;

/// The coefficients `[k₀, k₁, k₂, k₃]` of `s⁴ + k₃ s³ + k₂ s² + k₁ s + k₀ = Π (s − pᵢ)` (real poles).
fn quartic(p: [f64; 4]) -> [f64; 4] {
    monic(p)
}

/// The coefficients `[c₀, …, c_{n−1}]` of the monic `Π (s − pᵢ)` of degree `n` (real poles).
fn monic<const N: usize>(p: [f64; N]) -> [f64; N] {
    // c[i] multiplies s^(N−i) as the product grows.
    let mut c = vec![0.0; N + 1];
    c[0] = 1.0;
    for (n, pi) in p.iter().enumerate() {
        for i in (1..=n + 1).rev() {
            c[i] -= pi * c[i - 1];
        }
    }
    std::array::from_fn(|k| c[N - k])
}

/// Gains of the outer loop (paper eq. 13), set by the poles of the error dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherGains {
    /// `[k₀, k₁, k₂, k₃]` for each of `l, φ, δ`.
    pub k_q: [[f64; 4]; 3],
    /// `[k₀, k₁]` for the yaw.
    pub k_yaw: [f64; 2],
    /// `k_I` of each of `l, φ, δ` on the integral of its error (0: none, the paper's law).
    pub k_int: [f64; 3],
    /// The poles they place (for reports).
    pub poles_q: [f64; 4],
    /// The pole the integral adds, if any.
    pub integral_pole: Option<f64>,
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
        Ok(Self { k_q: [k; 3], k_yaw, k_int: [0.0; 3], poles_q, integral_pole: None, poles_yaw })
    }

    /// [`Self::from_poles`] with integral action on `l, φ, δ` (ours: the paper's eq. 13 has
    /// none; its Fig. 4 caption suggests one): `v_i` gains `k_I ∫ξ_i`, and the error dynamics,
    /// `s⁵ + k₃ s⁴ + k₂ s³ + k₁ s² + k₀ s + k_I` in `∫ξ`, have the poles `poles_q` and
    /// `integral_pole`. A model error's bias on `q̈`, which eq. 13 turns into the static error
    /// `Δq̈ k₂ / k₀` (the module docs), then leaves none.
    pub fn from_poles_with_integral(
        poles_q: [f64; 4],
        integral_pole: f64,
        poles_yaw: [f64; 2],
    ) -> Result<Self, ParamError> {
        let mut g = Self::from_poles(poles_q, poles_yaw)?;
        if !(integral_pole.is_finite() && integral_pole < 0.0) {
            return Err(ParamError::new(
                "integral_pole",
                integral_pole,
                "a finite number < 0 (open left half-plane)",
            ));
        }
        let [p0, p1, p2, p3] = poles_q;
        let [c0, c1, c2, c3, c4] = monic([p0, p1, p2, p3, integral_pole]);
        g.k_q = [[c1, c2, c3, c4]; 3];
        g.k_int = [c0; 3];
        g.integral_pole = Some(integral_pole);
        Ok(g)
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
    /// `∫ξ` of `l, φ, δ` (with integral action), and the period it advances by at the next
    /// [`Self::finish`].
    integral: Vector3<f64>,
    step: f64,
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
            integral: Vector3::zeros(),
            step: 0.0,
        })
    }

    /// `∫ξ` of `l, φ, δ` so far (zero without integral action).
    pub fn integral(&self) -> Vector3<f64> {
        self.integral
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
        // φ's and δ's sines and cosines, shared by the sensitivity and every jet below.
        let trig = LinkTrig::new(&c.q);
        if !conditioned(c.q.x, trig.delta.1) {
            return self.singular(format!(
                "dPhi/dq'' singular at l = {:.3} m, delta = {:.1} deg (l = 0 or |delta| = 90 deg)",
                c.q.x,
                c.q.z.to_degrees()
            ));
        }
        let m = &self.model;
        // The dynamic extension: advance (T, Ṫ) over the last period with its T̈.
        self.step = 0.0;
        match self.last_t {
            Some(t0) if t > t0 => {
                (self.thrust, self.thrust_rate) =
                    advance(self.thrust, self.thrust_rate, self.thrust_acc, t - t0);
                self.step = t - t0;
            }
            Some(_) => {}
            None => {
                // Start on the thrust that gives the reference's acceleration along the current
                // thrust axis, and its rate.
                let q = Jet::from_derivatives([c.q, c.q_dot, r.q[2], r.q[3], Vector3::zeros()]);
                let f =
                    thrust_vector_at(m, &q, &trig, &pf.position_jet(), &pf.attitude_jet::<ORDER>()).thrust;
                let zb = x.q_wb * Vector3::z();
                self.thrust = zb.dot(&f.value());
                self.thrust_rate = zb.dot(&f.derivative(1));
            }
        }
        self.last_t = Some(t);
        let tt = self.thrust;
        if thrust_too_small(tt, m) {
            return self.singular(format!("thrust {tt:.3e} N: the thrust direction cannot be steered"));
        }
        let out = law::law(&LawIn {
            model: SeriesModel::of(m),
            inertia: m.inertia.into(),
            k_q: self.gains.k_q,
            k_yaw: self.gains.k_yaw,
            integral: self.gains.integral_pole.map(|_| (self.gains.k_int, self.integral.into())),
            thrust: tt,
            thrust_rate: self.thrust_rate,
            rot: rotation(&x.q_wb.coords.into()),
            w: x.w_b.into(),
            q: c.q.into(),
            q_dot: c.q_dot.into(),
            trig: (trig.phi, trig.delta),
            pf: SeriesPlatform::of(pf),
            r_q: r.q.map(Into::into),
            r_yaw: r.yaw,
        });
        self.finish(out)
    }

    /// The step's outputs taken: the yaw row's check, the diagnostics, the command.
    fn finish(&mut self, out: LawOut<f64>) -> ThrustTorqueCmd {
        if !(out.thrust_acc.is_finite() && out.torque.iter().all(|v| v.is_finite())) {
            return self.singular(format!(
                "the decoupling gave a non-finite command (T'' = {:.3e}): a non-finite signal or platform state",
                out.thrust_acc
            ));
        }
        if out.h_z.abs() < YAW_ROW_MIN {
            return self.singular(format!(
                "yaw row singular: dpsi/dw_z = {:.2e} (roll or pitch at a quarter turn)",
                out.h_z
            ));
        }
        self.thrust_acc = out.thrust_acc;
        self.fault = None;
        if self.gains.integral_pole.is_some() {
            // Forward Euler: this step used the integral of the errors before it.
            self.integral += Vector3::from(out.xi[0]) * self.step;
        }
        self.last = Some(Step {
            xi: out.xi.map(Into::into),
            xi_yaw: out.xi_yaw,
            q_ddot: out.q_dd.into(),
            q_dddot: out.q_ddd.into(),
            v: out.v.into(),
            link_force: out.link_force,
        });
        ThrustTorqueCmd { thrust: self.thrust, torque_b: out.torque.into() }
    }
}

/// Below this `|∂ψ̇/∂ω_z|` the yaw row is singular.
const YAW_ROW_MIN: f64 = 1e-6;

/// `J_q`'s columns have norms 1, l cos δ, l: singular (in any useful sense) when l cos δ or l is
/// tiny (and for a NaN length).
fn conditioned(l: f64, cos_delta: f64) -> bool {
    l > 1e-6 && (l * cos_delta).abs() > 1e-6
}

/// Too small a thrust to steer its direction.
fn thrust_too_small(tt: f64, m: &TetherModel) -> bool {
    tt.abs() < 1e-6 * m.mass * m.gravity.max(1.0)
}

/// `(T, Ṫ)` advanced by `h` with `T̈` held.
#[inline(always)]
fn advance<S: Real>(thrust: S, rate: S, acc: S, h: S) -> (S, S) {
    (thrust + (rate * h + S::splat(0.5) * acc * h * h), rate + acc * h)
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

    fn update_lanes(
        ctrls: [&mut Self; LANES],
        t: [f64; LANES],
        x: [&RigidBodyState; LANES],
        aux: [&<Self::Aux as SignalSet>::Data; LANES],
        r: [&TetherReference; LANES],
    ) -> [ThrustTorqueCmd; LANES] {
        let [a, b, c, d] = ctrls;
        if let Some(out) = Self::control_lanes([&mut *a, &mut *b, &mut *c, &mut *d], t, x, aux, r) {
            return out;
        }
        let mut it = [a, b, c, d].into_iter().enumerate();
        std::array::from_fn(|_| {
            let (l, ctl) = it.next().expect("one controller per lane");
            ctl.update(t[l], x[l], aux[l], r[l])
        })
    }

    fn reset(&mut self) {
        self.thrust = 0.0;
        self.thrust_rate = 0.0;
        self.thrust_acc = 0.0;
        self.last_t = None;
        self.last = None;
        self.fault = None;
        self.integral = Vector3::zeros();
        self.step = 0.0;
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
    use nalgebra::Matrix3;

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
    fn integral_gains_place_five_poles() {
        let poles = [-0.5, -1.0, -1.5, -2.0];
        let g = TetherGains::from_poles_with_integral(poles, -0.25, [-0.5, -1.0]).unwrap();
        let [k0, k1, k2, k3] = g.k_q[1];
        let ki = g.k_int[1];
        // s⁵ + k₃ s⁴ + k₂ s³ + k₁ s² + k₀ s + k_I vanishes at each of the five poles.
        for p in [-0.5f64, -1.0, -1.5, -2.0, -0.25] {
            let v = p.powi(5) + k3 * p.powi(4) + k2 * p.powi(3) + k1 * p * p + k0 * p + ki;
            assert!(v.abs() < 1e-12, "{p}: {v}");
        }
        // The product of the poles' magnitudes is k_I; without integral, none.
        assert!((ki - 0.5 * 1.0 * 1.5 * 2.0 * 0.25).abs() < 1e-12);
        assert_eq!(TetherGains::paper().k_int, [0.0; 3]);
        assert_eq!(
            TetherGains::from_poles_with_integral(poles, 0.1, [-1.0, -1.0]).unwrap_err().field,
            "integral_pole"
        );
    }

    #[test]
    fn yaw_terms_match_the_attitude_jet_and_finite_differences() {
        let rot = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1).into_inner();
        let w = Vector3::new(0.4, -0.7, 0.9);
        let rows = std::array::from_fn(|i| [rot[(i, 0)], rot[(i, 1)], rot[(i, 2)]]);
        let (psi, rate, acc, h_y, h_z) = law::yaw_terms(&rows, &w.into());
        let h = Vector3::new(0.0, h_y, h_z);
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
        // A platform state with a NaN: a fault and a finite command, not a NaN torque.
        c.reset();
        let mut bad = pf;
        bad.w_c[1].x = f64::NAN;
        let r = TetherReference::hold(lc.q, 0.0);
        let _ = c.control(0.0, &x, &lc, &pf, &r);
        let u = c.control(0.001, &x, &lc, &bad, &r);
        assert!(u.thrust.is_finite() && u.torque_b == Vector3::zeros(), "{u:?}");
        assert!(c.fault().unwrap().detail.contains("non-finite"), "{:?}", c.fault());
    }

    /// A small deterministic sequence in [−1, 1).
    struct Seq(f64);
    impl Seq {
        fn r(&mut self) -> f64 {
            self.0 = (self.0 * 9301.0 + 0.49297).fract();
            2.0 * self.0 - 1.0
        }
        fn v(&mut self, a: f64) -> Vector3<f64> {
            Vector3::new(a * self.r(), a * self.r(), a * self.r())
        }
    }

    pub(super) type Case = (
        TetherDfl,
        f64,
        RigidBodyState,
        (Option<Sampled<LinkCoordinates>>, Option<Sampled<PlatformState>>),
        TetherReference,
    );

    /// Four controllers mid-run (their own models, states, signals, references), every input of
    /// the law varied.
    pub(super) fn four(seed: usize) -> Vec<Case> {
        let mut g = Seq(0.3141 + seed as f64 * 0.577);
        (0..LANES)
            .map(|_| {
                let mut m = TetherModel::paper();
                m.mass *= 1.0 + 0.05 * g.r();
                m.inertia *= 1.0 + 0.05 * g.r();
                let gains =
                    TetherGains::from_poles([-0.5, -1.0, -1.5, -2.0 + 0.1 * g.r()], [-0.5, -1.0]).unwrap();
                let mut c = TetherDfl::new(m, gains).unwrap();
                c.thrust = m.mass * m.gravity * (1.0 + 0.1 * g.r());
                c.thrust_rate = 0.3 * g.r();
                c.thrust_acc = 0.2 * g.r();
                let t0 = 2.0 + g.r();
                c.last_t = Some(t0);
                let q_wb = nalgebra::UnitQuaternion::from_euler_angles(0.2 * g.r(), 0.2 * g.r(), 3.0 * g.r());
                let x = RigidBodyState { q_wb, w_b: g.v(0.3), ..Default::default() };
                let q = Vector3::new(2.0 + g.r(), 1.0 + 0.3 * g.r(), 0.3 * g.r());
                let lc = LinkCoordinates { q, q_dot: g.v(0.2) };
                let pf = PlatformState {
                    p_w: [g.v(3.0), g.v(1.0), g.v(0.5), g.v(0.2), g.v(0.1)],
                    q_wc: nalgebra::UnitQuaternion::from_euler_angles(0.1 * g.r(), 0.1 * g.r(), 3.0 * g.r()),
                    w_c: [g.v(0.3), g.v(0.1), g.v(0.05), g.v(0.01)],
                };
                let mut rf = TetherReference::hold(q + g.v(0.05), 0.5 * g.r());
                for k in 1..ORDER {
                    rf.q[k] = g.v(0.1);
                }
                rf.yaw = [3.0 * g.r(), 0.1 * g.r(), 0.05 * g.r()];
                let t = t0 + 0.001 * (1.0 + g.r().abs());
                let aux = (Some(Sampled { t, value: lc }), Some(Sampled { t, value: pf }));
                (c, t, x, aux, rf)
            })
            .collect()
    }

    #[test]
    fn four_controllers_in_lanes_are_each_the_controller_alone_bit_for_bit() {
        let mut fell_back = 0;
        for seed in 0..100 {
            let mut cases = four(seed);
            if seed % 10 == 9 {
                // A singular lane: the four fall back to their own updates, still each its own.
                cases[seed % LANES].3.0.as_mut().unwrap().value.q.z = std::f64::consts::FRAC_PI_2;
                fell_back += 1;
            }
            let alone: Vec<_> = cases
                .iter()
                .map(|(c, t, x, aux, r)| {
                    let mut c = c.clone();
                    let u = c.update(*t, x, aux, r);
                    (u, c)
                })
                .collect();
            let [a, b, c, d] = &mut cases[..] else { unreachable!() };
            let (t, x, aux, r) = (
                [a.1, b.1, c.1, d.1],
                [&a.2, &b.2, &c.2, &d.2],
                [&a.3, &b.3, &c.3, &d.3],
                [&a.4, &b.4, &c.4, &d.4],
            );
            // The lanes path itself runs unless a lane is singular (not only the fallback).
            let mut probe = [a.0.clone(), b.0.clone(), c.0.clone(), d.0.clone()];
            let [pa, pb, pc, pd] = &mut probe;
            let in_lanes = TetherDfl::control_lanes([pa, pb, pc, pd], t, x, aux, r).is_some();
            assert_eq!(in_lanes, seed % 10 != 9, "seed {seed}: lanes taken");
            let (mut ca, mut cb, mut cc, mut cd) = (a.0.clone(), b.0.clone(), c.0.clone(), d.0.clone());
            let out = TetherDfl::update_lanes([&mut ca, &mut cb, &mut cc, &mut cd], t, x, aux, r);
            for (l, ctl) in [ca, cb, cc, cd].iter().enumerate() {
                let (u, c) = &alone[l];
                let bits = |v: &Vector3<f64>| v.map(f64::to_bits);
                assert_eq!(out[l].thrust.to_bits(), u.thrust.to_bits(), "seed {seed}, lane {l}: thrust");
                assert_eq!(format!("{:?}", ctl.last), format!("{:?}", c.last), "seed {seed}, lane {l}: step");
                assert_eq!(bits(&out[l].torque_b), bits(&u.torque_b), "seed {seed}, lane {l}: torque");
                assert_eq!(
                    (ctl.thrust_rate.to_bits(), ctl.thrust_acc.to_bits(), ctl.last_t, &ctl.fault),
                    (c.thrust_rate.to_bits(), c.thrust_acc.to_bits(), c.last_t, &c.fault),
                    "seed {seed}, lane {l}: state"
                );
            }
        }
        assert_eq!(fell_back, 10);
    }
}
