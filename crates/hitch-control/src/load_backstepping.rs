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
//! acceleration then far exceeds the load's. `ṙ_d` is the backward difference of `r_d` between
//! updates (the attitude loop's feedforward, as an autopilot forms it); it needs a fast control
//! rate (1 kHz in our tests: at 100 Hz the loop diverges). The paper leaves these terms
//! unexpanded.
//!
//! Gains: the paper's `K_p = 6, K_q = 9, K_r = 7`; the digits of its `K_v` and `K_ω` are lost
//! in the text, so we choose critical damping of each second-order error system:
//! `K_v = 2√K_p ≈ 4.9 → 5`, `K_ω = 2√K_q = 6`; `k_ψ = 2`.

use crate::model::VehicleModel;
use hitch_core::jet::{Jet, Jet3};
use hitch_core::slung::{LoadMeasurement, LoadSignal};
use hitch_core::{
    Controller, Diagnostics, Fault, FlatReference, ParamError, RatesThrustCmd, RigidBodyState, Sampled,
};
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
    /// The paper's `K_p = 6, K_q = 9, K_r = 7` with `K_v = 5`, `K_ω = 6` (critical damping; the
    /// paper's digits are lost) and `k_ψ = 2`.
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
    last: Option<(f64, Vector3<f64>)>,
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
            last: None,
            fault: None,
            swing: 0.0,
            load_err: Vector3::zeros(),
            cable_err: 0.0,
        })
    }

    /// The law for the vehicle state `x`, the load `y` and the load reference `d` at time `t`.
    pub fn control(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        y: &LoadMeasurement,
        d: &FlatReference,
    ) -> RatesThrustCmd {
        let k = &self.gains;
        let (mq, ml, l, g) = (self.model.mass, self.load_mass, self.cable_length, self.model.gravity);
        let m = mq + ml;
        let ge3 = Vector3::new(0.0, 0.0, g);
        // The load error and its rate; the derivatives of u from the reference alone (the error
        // terms' derivatives would need the load's acceleration and jerk under the force being
        // computed: they are left to the feedback, as in a cascade).
        let e0 = y.x_l - d.p;
        let e1 = y.v_l - d.v;
        let u = [d.a - e0 * k.kp - e1 * k.kv + ge3, d.j, d.s];
        let big_u = Jet3::<3>::from_derivatives(u);
        let n = big_u.dot(&big_u).sqrt();
        let nv = n.value();
        if nv.is_nan() || nv < 1e-6 * g {
            self.fault = Some(Fault {
                kind: "load_free_fall",
                detail: format!("|u + g e3| = {nv:.2e}: the load is asked to fall freely, q_d is undefined"),
            });
            return RatesThrustCmd { w_b: Vector3::zeros(), thrust: 0.0 };
        }
        let qd_jet = Jet::constant(-1.0).div(&n).mul::<Vector3<f64>, Vector3<f64>>(&big_u);
        let [qd, qd1, qd2] = qd_jet.derivatives();
        let alpha = -nv;
        let q = y.q;
        let w = y.w;
        // Cable direction: ω_d and its derivative (q̇ = ω × q).
        let q_dot = w.cross(&q);
        let wd_full = q.cross(&qd) * k.kq + qd.cross(&qd1);
        let wd = wd_full - q * q.dot(&wd_full);
        let wd_dot = (q_dot.cross(&qd) + q.cross(&qd1)) * k.kq + qd.cross(&qd2);
        let ew = w - wd;
        let w_star = wd_dot - ew * k.kw + q.cross(&qd);
        let w_star = w_star - q * q.dot(&w_star);
        let f_par = q * (mq * l * w.norm_squared() + alpha * m);
        let f_perp = q.cross(&w_star) * (mq * l);
        let f = f_par + f_perp;
        let thrust = f.norm();
        // Thrust axis by body rates, feedforward by the backward difference of r_d.
        let r_d = f / thrust.max(1e-9);
        let rot = x.q_wb.to_rotation_matrix().into_inner();
        let r = rot.column(2).into_owned();
        let r_d_dot = match self.last {
            Some((t0, r0)) if t > t0 => (r_d - r0) / (t - t0),
            _ => Vector3::zeros(),
        };
        self.last = Some((t, r_d));
        let w_world = r.cross(&r_d) * k.kr + r_d.cross(&r_d_dot);
        let mut w_b = rot.transpose() * w_world;
        let yaw = rot[(1, 0)].atan2(rot[(0, 0)]);
        let e_yaw = (d.yaw - yaw + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        w_b.z += k.k_yaw * e_yaw + d.yaw_rate;
        self.fault = None;
        self.swing = q.dot(&-Vector3::z()).clamp(-1.0, 1.0).acos();
        self.load_err = e0;
        self.cable_err = q.cross(&qd).norm();
        RatesThrustCmd { w_b, thrust }
    }
}

impl Controller for LoadBackstepping {
    type Reference = FlatReference;
    type Aux = LoadSignal;
    type Output = RatesThrustCmd;

    fn update(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        aux: &Option<Sampled<LoadMeasurement>>,
        d: &FlatReference,
    ) -> RatesThrustCmd {
        match aux {
            Some(y) => {
                let y = y.value;
                self.control(t, x, &y, d)
            }
            None => {
                self.fault = Some(Fault {
                    kind: "no_load_signal",
                    detail: "no load sample yet: holding the total weight".into(),
                });
                RatesThrustCmd {
                    w_b: Vector3::zeros(),
                    thrust: (self.model.mass + self.load_mass) * self.model.gravity,
                }
            }
        }
    }

    fn reset(&mut self) {
        self.last = None;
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
        let out = c.control(0.0, &x, &y, &FlatReference::hover(y.x_l, 0.0));
        assert!((out.thrust - 1.2 * model.gravity).abs() < 1e-12 && out.w_b.norm() < 1e-12);
        assert_eq!(
            LoadBackstepping::new(model, 0.0, 0.5, LoadGains::paper()).unwrap_err().field,
            "load_mass"
        );
    }

    #[test]
    fn a_swinging_cable_is_pulled_back_toward_the_vertical() {
        // At the reference with the cable swung to +x and still, the force across the cable
        // accelerates it back (ω̇ = −q × F / (m_Q l) turns q toward −e₃).
        let model = VehicleModel::new(1.0, Vector3::repeat(0.02)).unwrap();
        let mut c = LoadBackstepping::new(model, 0.2, 0.5, LoadGains::paper()).unwrap();
        let th: f64 = 0.3;
        let q = Vector3::new(th.sin(), 0.0, -th.cos());
        let y = LoadMeasurement {
            x_l: Vector3::new(0.0, 0.0, 1.5),
            v_l: Vector3::zeros(),
            q,
            w: Vector3::zeros(),
            taut: true,
        };
        let x = RigidBodyState::at_rest(y.x_l - q * 0.5);
        let out = c.control(0.0, &x, &y, &FlatReference::hover(y.x_l, 0.0));
        // The force the law asks for is F = f r_d; take it as applied.
        let f = c.last.unwrap().1 * out.thrust;
        let w_dot = -q.cross(&f) / (1.0 * 0.5);
        let q_ddot = w_dot.cross(&q);
        assert!(q_ddot.x < 0.0, "{q_ddot:?}");
    }
}
