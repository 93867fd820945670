//! The load-position controller by backstepping of Santos (*Load transportation using
//! rotary-wing UAVs*, IST Lisbon, Sec. 4.1, eqs. 51–59; "the paper"): the thrust component
//! along the cable places the load, the component across it steers the cable, and the body
//! rates turn the vehicle's thrust axis onto the resulting force. It needs the plant's
//! [`LoadSignal`] (load position and velocity, cable direction and rate: the paper's Vicon
//! markers on the vehicle and on the load).
//!
//! In hitch's ENU convention (the model is that of `hitch-dynamics::slung_load`:
//! `v̇_L = −g e₃ + (q·F − m_Q l |ω|²) q / M`, `ω̇ = −q × F / (m_Q l)`, `M = m_Q + m_L`):
//!
//! ```text
//! u    = ẍ_Ld − K_p x̃_L − K_v ṽ_L                           load double integrator     (eq. 54)
//! U    = u + g e₃,  q_d = −U/|U|,  α = −|U|                   so that α q_d = U          (eqs. 55–56)
//! F_∥  = q (m_Q l |ω|² + α M)                                 then v̇_L = −g e₃ + α q      (eq. 52)
//! ω_d  = K_q q × q_d + q_d × q̇_d                              (eq. 57, its part ⊥ q)
//! ω̇*   = Π_q (ω̇_d − K_ω (ω − ω_d) + q × q_d)                  (eq. 58: with V = 1 − qᵀq_d + ½|ω − ω_d|²,
//! F_⊥  = m_Q l q × ω̇*                                          V̇ = −K_q |q × q_d|² − K_ω |ω − ω_d|²
//!                                                              when q̇_d, q̈_d are exact; see below)
//! F    = F_∥ + F_⊥,  f = |F|,  r_d = F/|F|
//! Ω    = Rᵀ (K_r r × r_d + r_d × ṙ_d) + (k_ψ (ψ_d − ψ) + ψ̇_d) e₃
//! ```
//!
//! `q̇_d` and `q̈_d` are taken from the reference alone (`u̇ ≈ x⃛_Ld`, `ü ≈ x⁗_Ld`): the error
//! terms' derivatives would need the load's acceleration and jerk under the force being
//! computed, and taking them along the designed error dynamics instead (exact only once the
//! cable tracks) made the cascade diverge from a swinging start in our tests, as the designed
//! acceleration then far exceeds the load's. The paper leaves these terms unexpanded and points
//! out the algebraic loop (its eqs. 60–65); it breaks it with `r ≈ r_d`.
//!
//! `ṙ_d = Π_{r_d} Ḟ / |F|` (eq. 62) is computed exactly along the model: the law is evaluated
//! once more on jets whose first derivatives are the measured state's rates under the thrust
//! about to be applied, `f r` with the measured axis `r` (the model above), and the reference's
//! next order (`x_L⁽⁵⁾` for the derivative of `ü`). No measurement is differenced, so sensor
//! noise is not amplified by the control rate. (The first version took a backward difference of
//! `r_d` between updates; it needed 1 kHz control and diverged with the load markers' noise.)
//! The paper's `r ≈ r_d` in this derivative would drop how `r_d` moves with `r` (through
//! `ω̇ = −q × f r/(m_Q l)`, at a gain of about `K_q + K_ω`): the attitude error then grows at
//! `K_q + K_ω − K_r > 0` with the paper's gains, and the step diverged in our runs. The exact
//! derivative asks the rate loop to follow that gain on top of `K_r` (22 s⁻¹ in all), which a
//! P rate loop over a first-order motor of time constant `τ` does only for `τ · 22 ≪ 1`: with
//! 30 ms motors the attitude rocks at 3.3 Hz, with 15 ms it does not (measured).
//!
//! Gains: the paper's `K_p = 6, K_q = 9, K_r = 7`; the digits of its `K_v` and `K_ω` are lost
//! in the text (".5"), so we choose `K_v = 5` (load error poles at −2 and −3 s⁻¹) and `K_ω = 6`
//! (the cable error's linearization `s² + (K_q + K_ω) s + K_q K_ω + 1` then has its poles at
//! −6.4 and −8.6 s⁻¹); `k_ψ = 2`.

use crate::model::VehicleModel;
use hitch_core::jet::{Jet, Jet3};
use hitch_core::slung::{LoadMeasurement, LoadReference, LoadSignal};
use hitch_core::{Controller, Diagnostics, Fault, ParamError, RatesThrustCmd, RigidBodyState, Sampled};
use nalgebra::Vector3;

/// Gains of [`LoadBackstepping`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadGains {
    /// Load position gain `K_p` (1/s²).
    pub kp: f64,
    /// Load velocity gain `K_v` (1/s).
    pub kv: f64,
    /// Cable direction gain `K_q` (1/s²).
    pub kq: f64,
    /// Cable rate gain `K_ω` (1/s).
    pub kw: f64,
    /// Thrust-axis gain `K_r` (1/s).
    pub kr: f64,
    /// Yaw gain `k_ψ` (1/s).
    pub k_yaw: f64,
}

impl LoadGains {
    /// The paper's `K_p = 6, K_q = 9, K_r = 7` with `K_v = 5`, `K_ω = 6` (the paper's digits are
    /// lost; see the module docs) and `k_ψ = 2`.
    pub fn paper() -> Self {
        Self { kp: 6.0, kv: 5.0, kq: 9.0, kw: 6.0, kr: 7.0, k_yaw: 2.0 }
    }

    /// Check that every gain is finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (n, v) in [
            ("kp", self.kp),
            ("kv", self.kv),
            ("kq", self.kq),
            ("kw", self.kw),
            ("kr", self.kr),
            ("k_yaw", self.k_yaw),
        ] {
            hitch_core::error::check_positive(n, v)?;
        }
        Ok(())
    }
}

/// The load-position backstepping controller; see the module docs.
#[derive(Debug, Clone)]
pub struct LoadBackstepping {
    /// The vehicle's model (mass, gravity).
    pub model: VehicleModel,
    /// Load mass the controller assumes (kg).
    pub load_mass: f64,
    /// Cable length the controller assumes (m).
    pub cable_length: f64,
    /// Gains.
    pub gains: LoadGains,
    fault: Option<Fault>,
    swing: f64,
    load_err: Vector3<f64>,
    cable_err: f64,
}

impl LoadBackstepping {
    /// A controller for a vehicle `model` carrying `load_mass` on `cable_length` (validated).
    pub fn new(
        model: VehicleModel,
        load_mass: f64,
        cable_length: f64,
        gains: LoadGains,
    ) -> Result<Self, ParamError> {
        hitch_core::error::check_positive("load_mass", load_mass)?;
        hitch_core::error::check_positive("cable_length", cable_length)?;
        gains.validate()?;
        Ok(Self {
            model,
            load_mass,
            cable_length,
            gains,
            fault: None,
            swing: 0.0,
            load_err: Vector3::zeros(),
            cable_err: 0.0,
        })
    }

    /// The law's force `F = F_∥ + F_⊥` as a jet: with `N = 1` its value; with `N = 2` also its
    /// rate along the model's flow (the inputs carry their time derivatives). `None` when
    /// `|u + g e₃|` vanishes (`q_d` undefined); with it `|u + g e₃|` and `q_d`.
    fn law<const N: usize>(&self, i: &LawInputs<N>) -> Result<(Jet3<N>, Vector3<f64>), f64> {
        let k = &self.gains;
        let (mq, ml, l, g) = (self.model.mass, self.load_mass, self.cable_length, self.model.gravity);
        let m = mq + ml;
        let e0 = i.xl - i.p;
        let e1 = i.vl - i.v;
        // u + g e₃ (eq. 54) and the reference-only derivatives U₁ ≈ x⃛_Ld, U₂ ≈ x⁗_Ld.
        let u = i.a - e0.scale(k.kp) - e1.scale(k.kv) + Jet::constant(Vector3::new(0.0, 0.0, g));
        let (u1, u2) = (i.j, i.s);
        let n2 = u.dot(&u);
        let n = n2.sqrt();
        let nv = n.value();
        if nv.is_nan() || nv < 1e-6 * g {
            return Err(nv);
        }
        // q_d = −U/|U| (eq. 55) and its derivatives in U, U₁, U₂.
        let inv_n = Jet::constant(1.0).div(&n);
        let inv_n3 = inv_n.mul::<f64, f64>(&inv_n).mul::<f64, f64>(&inv_n);
        let uu1 = u.dot(&u1);
        let qd = -sv(&inv_n, &u);
        let qd1 = -(sv(&inv_n, &u1) - sv(&uu1.mul::<f64, f64>(&inv_n3), &u));
        let c2 = u1.dot(&u1) + u.dot(&u2)
            - uu1.mul::<f64, f64>(&uu1).mul::<f64, f64>(&inv_n).mul(&inv_n).scale(3.0);
        let qd2 = -(sv(&inv_n, &u2)
            - sv(&uu1.mul::<f64, f64>(&inv_n3).scale(2.0), &u1)
            - sv(&c2.mul::<f64, f64>(&inv_n3), &u));
        let alpha = -n;
        let (q, w) = (i.q, i.w);
        // Cable direction (eqs. 57–58): ω_d, its derivative (q̇ = ω × q), ω̇*.
        let q_dot = w.cross(&q);
        let wd_full = q.cross(&qd).scale(k.kq) + qd.cross(&qd1);
        let wd = wd_full - sv(&q.dot(&wd_full), &q);
        let wd_dot = (q_dot.cross(&qd) + q.cross(&qd1)).scale(k.kq) + qd.cross(&qd2);
        let ew = w - wd;
        let w_star = wd_dot - ew.scale(k.kw) + q.cross(&qd);
        let w_star = w_star - sv(&q.dot(&w_star), &q);
        // F_∥ (eq. 52) and F_⊥.
        let f_par = sv(&(w.dot(&w).scale(mq * l) + alpha.scale(m)), &q);
        let f_perp = q.cross(&w_star).scale(mq * l);
        Ok((f_par + f_perp, qd.value()))
    }

    /// The law for the vehicle state `x`, the load `y` and the load reference `d` at time `t`.
    pub fn control(
        &mut self,
        _t: f64,
        x: &RigidBodyState,
        y: &LoadMeasurement,
        d: &LoadReference,
    ) -> RatesThrustCmd {
        let k = &self.gains;
        let (mq, ml, l, g) = (self.model.mass, self.load_mass, self.cable_length, self.model.gravity);
        let inputs = LawInputs::values(y, d);
        let f = match self.law(&inputs) {
            Ok((f, _)) => f.value(),
            Err(nv) => {
                self.fault = Some(Fault {
                    kind: "load_free_fall",
                    detail: format!(
                        "|u + g e3| = {nv:.2e}: the load is asked to fall freely, q_d is undefined"
                    ),
                });
                return RatesThrustCmd { w_b: Vector3::zeros(), thrust: 0.0 };
            }
        };
        let thrust = f.norm();
        let r_d = f / thrust.max(1e-9);
        let rot = x.q_wb.to_rotation_matrix().into_inner();
        let r = rot.column(2).into_owned();
        // The rate of F along the model's flow under the thrust about to be applied, f r with
        // the measured axis r (v̇_L = −g e₃ + (q·f r − m_Q l |ω|²) q / M, ω̇ = −q × f r / (m_Q l)),
        // and of the reference: ṙ_d = Π_{r_d} Ḟ / |F|.
        let f_app = r * thrust;
        let a_l =
            Vector3::new(0.0, 0.0, -g) + y.q * ((y.q.dot(&f_app) - mq * l * y.w.norm_squared()) / (mq + ml));
        let w_dot = -y.q.cross(&f_app) / (mq * l);
        let jet = |v: Vector3<f64>, dv: Vector3<f64>| Jet3::<2>::from_derivatives([v, dv]);
        let inputs = LawInputs {
            xl: jet(y.x_l, y.v_l),
            vl: jet(y.v_l, a_l),
            q: jet(y.q, y.w.cross(&y.q)),
            w: jet(y.w, w_dot),
            p: jet(d.x[0], d.x[1]),
            v: jet(d.x[1], d.x[2]),
            a: jet(d.x[2], d.x[3]),
            j: jet(d.x[3], d.x[4]),
            s: jet(d.x[4], d.x[5]),
        };
        let (fj, qd) = self.law(&inputs).unwrap_or((Jet3::constant(f), Vector3::zeros()));
        let f_dot = fj.derivative(1);
        let r_d_dot = (f_dot - r_d * r_d.dot(&f_dot)) / thrust.max(1e-9);
        let w_world = r.cross(&r_d) * k.kr + r_d.cross(&r_d_dot);
        let mut w_b = rot.transpose() * w_world;
        w_b.z += crate::model::yaw_rate_command(&rot, d.yaw[0], d.yaw[1], k.k_yaw);
        self.fault = None;
        self.swing = y.q.dot(&-Vector3::z()).clamp(-1.0, 1.0).acos();
        self.load_err = y.x_l - d.x[0];
        self.cable_err = y.q.cross(&qd).norm();
        RatesThrustCmd { w_b, thrust }
    }
}

/// The law's inputs as jets: measurements and reference terms with their time derivatives.
struct LawInputs<const N: usize> {
    xl: Jet3<N>,
    vl: Jet3<N>,
    q: Jet3<N>,
    w: Jet3<N>,
    p: Jet3<N>,
    v: Jet3<N>,
    a: Jet3<N>,
    j: Jet3<N>,
    s: Jet3<N>,
}

impl LawInputs<1> {
    /// The measurement and the reference as values (no derivatives).
    fn values(y: &LoadMeasurement, d: &LoadReference) -> Self {
        let value = |v: Vector3<f64>| Jet3::<1>::from_derivatives([v]);
        Self {
            xl: value(y.x_l),
            vl: value(y.v_l),
            q: value(y.q),
            w: value(y.w),
            p: value(d.x[0]),
            v: value(d.x[1]),
            a: value(d.x[2]),
            j: value(d.x[3]),
            s: value(d.x[4]),
        }
    }
}

/// A scalar jet times a vector jet.
#[inline]
fn sv<const N: usize>(s: &Jet<f64, N>, v: &Jet3<N>) -> Jet3<N> {
    s.mul::<Vector3<f64>, Vector3<f64>>(v)
}

impl Controller for LoadBackstepping {
    type Reference = LoadReference;
    type Aux = LoadSignal;
    type Output = RatesThrustCmd;

    fn update(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        aux: &Option<Sampled<LoadMeasurement>>,
        d: &LoadReference,
    ) -> RatesThrustCmd {
        match aux {
            Some(y) => {
                let y = y.value;
                self.control(t, x, &y, d)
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
        d.values.push(("swing_rad", self.swing));
        d.values.push(("load_err_x_m", self.load_err.x));
        d.values.push(("load_err_y_m", self.load_err.y));
        d.values.push(("load_err_z_m", self.load_err.z));
        d.values.push(("cable_dir_err", self.cable_err));
        if let Some(f) = &self.fault {
            d.faults.push(f.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_rest_on_the_reference_it_holds_the_total_weight() {
        let model = VehicleModel::new(1.0, Vector3::repeat(0.02)).unwrap();
        let mut c = LoadBackstepping::new(model, 0.2, 0.5, LoadGains::paper()).unwrap();
        let y = LoadMeasurement {
            x_l: Vector3::new(0.0, 0.0, 1.5),
            v_l: Vector3::zeros(),
            q: -Vector3::z(),
            w: Vector3::zeros(),
            taut: true,
        };
        let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 2.0));
        let out = c.control(0.0, &x, &y, &LoadReference::hover(y.x_l, 0.0));
        assert!((out.thrust - 1.2 * model.gravity).abs() < 1e-12 && out.w_b.norm() < 1e-12);
        assert_eq!(
            LoadBackstepping::new(model, 0.0, 0.5, LoadGains::paper()).unwrap_err().field,
            "load_mass"
        );
    }

    /// The jet rate of F equals the central difference of F along the model's flow and the
    /// reference's Taylor expansion.
    #[test]
    fn the_force_rate_is_the_derivative_along_the_flow() {
        let model = VehicleModel::new(1.0, Vector3::repeat(0.02)).unwrap();
        let c = LoadBackstepping::new(model, 0.2, 0.5, LoadGains::paper()).unwrap();
        // A reference x(t) = Σ c_k t^k / k! (c_k = the k-th derivative at 0).
        let ck: [Vector3<f64>; 7] = std::array::from_fn(|k| {
            Vector3::new(0.3 / (k + 1) as f64, -0.2 * (k % 2) as f64, 0.1 * k as f64)
                + Vector3::z() * 1.5 * (k == 0) as u8 as f64
        });
        let refat = |t: f64| -> [Vector3<f64>; 6] {
            std::array::from_fn(|d| {
                (d..7).fold(Vector3::zeros(), |acc, k| {
                    acc + ck[k] * (t.powi((k - d) as i32) / (1..=k - d).product::<usize>() as f64)
                })
            })
        };
        let th: f64 = 0.25;
        let q = Vector3::new(th.sin() * 0.6, th.sin() * 0.8, -th.cos());
        let w = q.cross(&Vector3::new(0.3, -0.7, 0.2));
        let (x_l, v_l) = (Vector3::new(0.1, -0.1, 1.45), Vector3::new(0.2, 0.1, -0.05));
        let f_app = Vector3::new(0.5, -0.3, 11.0);
        let (mq, l, m) = (1.0, 0.5, 1.2);
        let a_l = Vector3::new(0.0, 0.0, -9.81) + q * ((q.dot(&f_app) - mq * l * w.norm_squared()) / m);
        let w_dot = -q.cross(&f_app) / (mq * l);
        let eval = |h: f64| {
            // The state moved along its rates (second order in h for x, v; q on the sphere).
            let r = refat(h);
            let qh = (q + w.cross(&q) * h).normalize();
            let wh = w + w_dot * h;
            let wh = wh - qh * qh.dot(&wh);
            let i = LawInputs::<1> {
                xl: Jet3::constant(x_l + v_l * h),
                vl: Jet3::constant(v_l + a_l * h),
                q: Jet3::constant(qh),
                w: Jet3::constant(wh),
                p: Jet3::constant(r[0]),
                v: Jet3::constant(r[1]),
                a: Jet3::constant(r[2]),
                j: Jet3::constant(r[3]),
                s: Jet3::constant(r[4]),
            };
            c.law(&i).unwrap().0.value()
        };
        let r = refat(0.0);
        let jet = |v: Vector3<f64>, dv: Vector3<f64>| Jet3::<2>::from_derivatives([v, dv]);
        let i = LawInputs {
            xl: jet(x_l, v_l),
            vl: jet(v_l, a_l),
            q: jet(q, w.cross(&q)),
            w: jet(w, w_dot),
            p: jet(r[0], r[1]),
            v: jet(r[1], r[2]),
            a: jet(r[2], r[3]),
            j: jet(r[3], r[4]),
            s: jet(r[4], r[5]),
        };
        let f_dot = c.law(&i).unwrap().0.derivative(1);
        let h = 1e-6;
        let fd = (eval(h) - eval(-h)) / (2.0 * h);
        assert!((fd - f_dot).norm() < 1e-5 * (1.0 + f_dot.norm()), "{fd:?} vs {f_dot:?}");
        assert!(f_dot.norm() > 1.0);
    }

    #[test]
    fn a_swinging_cable_is_pulled_back_toward_the_vertical() {
        // At the reference with the cable swung to +x and still, the force across the cable
        // accelerates it back (ω̇ = −q × F / (m_Q l) turns q toward −e₃).
        let model = VehicleModel::new(1.0, Vector3::repeat(0.02)).unwrap();
        let c = LoadBackstepping::new(model, 0.2, 0.5, LoadGains::paper()).unwrap();
        let th: f64 = 0.3;
        let q = Vector3::new(th.sin(), 0.0, -th.cos());
        let y = LoadMeasurement {
            x_l: Vector3::new(0.0, 0.0, 1.5),
            v_l: Vector3::zeros(),
            q,
            w: Vector3::zeros(),
            taut: true,
        };
        // The force the law asks for, taken as applied.
        let f = c.law(&LawInputs::values(&y, &LoadReference::hover(y.x_l, 0.0))).unwrap().0.value();
        let w_dot = -q.cross(&f) / (1.0 * 0.5);
        let q_ddot = w_dot.cross(&q);
        assert!(q_ddot.x < 0.0, "{q_ddot:?}");
    }
}
