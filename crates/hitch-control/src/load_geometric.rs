//! The geometric controller for a quadrotor with a cable-suspended load of Sreenath, Lee & Kumar
//! (*Geometric control and differential flatness of a quadrotor UAV with a cable-suspended
//! load*, CDC 2013, Sec. IV; "the paper"): three nested loops on `ℝ³ × S² × SO(3)`, the load's
//! position, the cable's direction and the vehicle's attitude, with the feedforward of the
//! system's differential flatness ([`hitch_core::slung::load_nominal`]).
//!
//! In hitch's ENU frame (`e₃` up, as in the paper; `q` from the vehicle to the load,
//! `M = m_Q + m_L`; the model is that of `hitch-dynamics::slung_load`):
//!
//! ```text
//! A    = M (−k_x e_x − k_v e_v + ẍ_Ld + g e₃) + m_Q l |q̇|² q       load position   (paper's A)
//! q_c  = −A/|A|,  F_n = (A·q) q
//! e_q  = q × (q × q_c),  e_q̇ = q̇ − (q_c × q̇_c) × q                  cable direction
//! F_pd = −m_Q l (k_q e_q + k_ω e_q̇)
//! F_ff = m_Q l ⟨q, q_c × q̇_c⟩ (q × q̇) + m_Q l (q_c × q̈_c) × q
//! F    = F_n − F_pd − F_ff
//! R_c: b₃ = F/|F|, ZYX heading ψ_d;  f = F · R e₃                      vehicle attitude
//! τ    = −J (k_R ⊙ e_R + k_Ω ⊙ e_Ω) + Ω × J Ω − J (Ω̂ Rᵀ R_c Ω_c − Rᵀ R_c Ω̇_c)
//! e_R  = ½ (R_cᵀ R − Rᵀ R_c)^∨,  e_Ω = Ω − Rᵀ R_c Ω_c
//! ```
//!
//! With `q = q_c` the load obeys `ẍ_L = ẍ_Ld − k_x e_x − k_v e_v` exactly (the paper's loop
//! design; `F_pd, F_ff ⊥ q`, so `q·F = A·q`).
//!
//! Our choices where the paper leaves room:
//!
//! - Gains are per unit mass and inertia (`A` has `M k_x`, `F_pd` has `m_Q l k_q`, the torque
//!   `J k_R`), so a set carries across vehicles. The paper's gains are in force units for its
//!   vehicle; [`LoadGeometricGains::udaan`] converts udaan 1.3's defaults (the peer we
//!   cross-check against) to ours for its 0.9 kg vehicle and 0.2 kg load on 1 m.
//! - The feedforward derivatives `q̇_c, q̈_c` and `Ω_c, Ω̇_c` are the flatness map's on the
//!   reference (`q̇_d, q̈_d`, `Ω_d, Ω̇_d`): exact on the reference, and free of the algebraic loop
//!   that differentiating `q_c` and `R_c` through the feedback would create. udaan 1.3 sets
//!   `q̇_c = q̈_c = 0` and `Ω_c = Ω̇_c = 0` (a "TODO" in its code); on a hover both coincide,
//!   which is where we cross-check the two.
//! - `R_c` takes the ZYX heading of the flatness map (`x_b ∝ y_c × b₃`, as the tether
//!   controller's), not the paper's `b₁ ∝ (b₃ × b₁d) × b₃`: with the paper's, `R_c ≠ R_d` on a
//!   tilted reference and the feedforward `Ω_d` would be the rate of another frame.
//! - When the flatness map has no answer (a reference in free fall, a singular heading) the
//!   feedforward is dropped and a `load_flatness` fault is reported; when `|A|` or `|F|`
//!   vanishes the command holds the total weight with zero torque and `load_free_fall` is
//!   reported.

use crate::model::VehicleModel;
use hitch_core::slung::{LoadMeasurement, LoadReference, LoadSignal, LoadVehicle, load_nominal};
use hitch_core::so3::vee;
use hitch_core::{Controller, Diagnostics, Fault, ParamError, RigidBodyState, Sampled, ThrustTorqueCmd};
use nalgebra::{Matrix3, Vector3};

/// Gains of [`LoadGeometric`], per unit mass (positions), per `m_Q l` (cable) and per inertia
/// (attitude).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadGeometricGains {
    /// Load position gain `k_x` per world axis (1/s²).
    pub kx: Vector3<f64>,
    /// Load velocity gain `k_v` per world axis (1/s).
    pub kv: Vector3<f64>,
    /// Cable direction gain `k_q` (1/s²).
    pub kq: f64,
    /// Cable rate gain `k_ω` (1/s).
    pub kw: f64,
    /// Attitude gain `k_R` per body axis (1/s²).
    pub kr: Vector3<f64>,
    /// Body-rate gain `k_Ω` per body axis (1/s).
    pub k_omega: Vector3<f64>,
}

impl LoadGeometricGains {
    /// Our defaults for a 1 kg-class quadrotor with a light load on a cable of tens of
    /// centimetres: load position at 2 rad/s (`k_x = 4`, `k_v = 3.5`, damping 0.88), the cable
    /// three times faster (`k_q = 36`, `k_ω = 10`, damping 0.83), the attitude loop of
    /// [`crate::geometric::Se3Gains::medium_quad`] (`k_R = 150, 150, 60`, `k_Ω = 22, 22, 14`).
    pub fn default_1kg() -> Self {
        Self {
            kx: Vector3::repeat(4.0),
            kv: Vector3::repeat(3.5),
            kq: 36.0,
            kw: 10.0,
            kr: Vector3::new(150.0, 150.0, 60.0),
            k_omega: Vector3::new(22.0, 22.0, 14.0),
        }
    }

    /// udaan 1.3's default gains (force and torque units, its `core/defaults.py`: payload
    /// position `k_p = [4, 4, 8]`, `k_d = [3, 3, 6]`; cable `24, 8`; attitude `k_R = [2.4, 2.4,
    /// 1.35]`, `k_Ω = [0.35, 0.35, 0.225]`) divided by its masses and inertia (`m_Q = 0.9` kg,
    /// `m_L = 0.2` kg, `l = 1` m, `J = diag(0.0023, 0.0023, 0.004)` kg·m²), so that our law with
    /// these gains is udaan's.
    pub fn udaan() -> Self {
        let (m, mql) = (1.1, 0.9 * 1.0);
        let j = Vector3::new(0.0023, 0.0023, 0.004);
        Self {
            kx: Vector3::new(4.0, 4.0, 8.0) / m,
            kv: Vector3::new(3.0, 3.0, 6.0) / m,
            kq: 24.0 / mql,
            kw: 8.0 / mql,
            kr: Vector3::new(2.4, 2.4, 1.35).component_div(&j),
            k_omega: Vector3::new(0.35, 0.35, 0.225).component_div(&j),
        }
    }

    /// Check that every gain is finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        use hitch_core::error::{check_positive, check_vec3};
        check_vec3("kx", &self.kx, true)?;
        check_vec3("kv", &self.kv, true)?;
        check_positive("kq", self.kq)?;
        check_positive("kw", self.kw)?;
        check_vec3("kr", &self.kr, true)?;
        check_vec3("k_omega", &self.k_omega, true)?;
        Ok(())
    }
}

/// What the controller computed at its last update (for diagnostics and tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadGeometricTerms {
    /// `A` (N).
    pub a: Vector3<f64>,
    /// Commanded cable direction `q_c`.
    pub q_c: Vector3<f64>,
    /// The thrust vector `F = F_n − F_pd − F_ff` (N, world).
    pub force: Vector3<f64>,
    /// Cable direction error `|e_q|`.
    pub e_q: f64,
    /// Attitude error `|e_R|`.
    pub e_r: f64,
}

/// The geometric load controller; see the module docs.
#[derive(Debug, Clone)]
pub struct LoadGeometric {
    /// The vehicle's model (mass, inertia, gravity).
    pub model: VehicleModel,
    /// Load mass the controller assumes (kg).
    pub load_mass: f64,
    /// Cable length the controller assumes (m).
    pub cable_length: f64,
    /// Gains.
    pub gains: LoadGeometricGains,
    /// Use the flatness feedforward (`q̇_c, q̈_c, Ω_c, Ω̇_c`); off, they are zero as in udaan 1.3.
    pub feedforward: bool,
    terms: LoadGeometricTerms,
    fault: Option<Fault>,
}

impl LoadGeometric {
    /// A controller for a vehicle `model` carrying `load_mass` on `cable_length` (validated).
    pub fn new(
        model: VehicleModel,
        load_mass: f64,
        cable_length: f64,
        gains: LoadGeometricGains,
    ) -> Result<Self, ParamError> {
        hitch_core::error::check_positive("load_mass", load_mass)?;
        hitch_core::error::check_positive("cable_length", cable_length)?;
        gains.validate()?;
        Ok(Self {
            model,
            load_mass,
            cable_length,
            gains,
            feedforward: true,
            terms: LoadGeometricTerms::default(),
            fault: None,
        })
    }

    /// The terms of the last update.
    pub fn terms(&self) -> &LoadGeometricTerms {
        &self.terms
    }

    /// The flatness parameters of the controller's model.
    pub fn load_vehicle(&self) -> LoadVehicle {
        LoadVehicle {
            quad_mass: self.model.mass,
            load_mass: self.load_mass,
            cable_length: self.cable_length,
            gravity: self.model.gravity,
            inertia: self.model.inertia.diagonal(),
        }
    }

    /// The law for the vehicle state `x`, the load `y` and the load reference `d`.
    pub fn control(&mut self, x: &RigidBodyState, y: &LoadMeasurement, d: &LoadReference) -> ThrustTorqueCmd {
        let k = &self.gains;
        let (mq, l, g) = (self.model.mass, self.cable_length, self.model.gravity);
        let m = mq + self.load_mass;
        let mql = mq * l;
        let hold = ThrustTorqueCmd { thrust: m * g, torque_b: Vector3::zeros() };
        self.fault = None;
        // Feedforward from the flatness map.
        let (qd1, qd2, w_c, dw_c) = if self.feedforward {
            match load_nominal(&self.load_vehicle(), d) {
                Ok(n) => (n.q[1], n.q[2], n.vehicle.w_b, n.dw_b),
                Err(e) => {
                    self.fault =
                        Some(Fault { kind: "load_flatness", detail: format!("no feedforward: {e}") });
                    (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), Vector3::zeros())
                }
            }
        } else {
            (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), Vector3::zeros())
        };
        // Load position.
        let (q, q_dot) = (y.q, y.w.cross(&y.q));
        let e_x = y.x_l - d.x[0];
        let e_v = y.v_l - d.x[1];
        let a = (-k.kx.component_mul(&e_x) - k.kv.component_mul(&e_v) + d.x[2] + Vector3::new(0.0, 0.0, g))
            * m
            + q * (mql * q_dot.norm_squared());
        let an = a.norm();
        if an.is_nan() || an <= 1e-6 * m * g {
            self.fault = Some(Fault {
                kind: "load_free_fall",
                detail: format!("|A| = {an:.2e} N: the load is asked to fall freely, q_c is undefined"),
            });
            return hold;
        }
        let q_c = -a / an;
        let f_n = q * a.dot(&q);
        // Cable direction.
        let e_q = q.cross(&q.cross(&q_c));
        let qc_x_qc1 = q_c.cross(&qd1);
        let e_qdot = q_dot - qc_x_qc1.cross(&q);
        let f_pd = -(e_q * k.kq + e_qdot * k.kw) * mql;
        let f_ff = q.cross(&q_dot) * (mql * q.dot(&qc_x_qc1)) + q_c.cross(&qd2).cross(&q) * mql;
        let f = f_n - f_pd - f_ff;
        // Vehicle attitude.
        let rot = x.q_wb.to_rotation_matrix().into_inner();
        let thrust = f.dot(&rot.column(2));
        if f.norm().is_nan() || f.norm() <= 1e-9 {
            self.fault = Some(Fault { kind: "load_free_fall", detail: "the thrust vector vanishes".into() });
            return hold;
        }
        // The flatness map's heading construction (ZYX yaw), so that R_c is R_d on the reference.
        let r_c = match hitch_core::tether::thrust_attitude(&f, d.yaw[0]) {
            Some(q) => q.to_rotation_matrix().into_inner(),
            None => crate::geometric::Se3Controller::desired_rotation(&f, d.yaw[0]),
        };
        let e_r = vee(&(r_c.transpose() * rot - rot.transpose() * r_c)) * 0.5;
        let rtrc: Matrix3<f64> = rot.transpose() * r_c;
        let w_c_b = rtrc * w_c;
        let e_w = x.w_b - w_c_b;
        let j = &self.model.inertia;
        let torque_b = -(j * (k.kr.component_mul(&e_r) + k.k_omega.component_mul(&e_w)))
            + x.w_b.cross(&(j * x.w_b))
            - j * (x.w_b.cross(&w_c_b) - rtrc * dw_c);
        self.terms = LoadGeometricTerms { a, q_c, force: f, e_q: e_q.norm(), e_r: e_r.norm() };
        ThrustTorqueCmd { thrust, torque_b }
    }
}

impl Controller for LoadGeometric {
    type Reference = LoadReference;
    type Aux = LoadSignal;
    type Output = ThrustTorqueCmd;

    fn update(
        &mut self,
        _t: f64,
        x: &RigidBodyState,
        aux: &Option<Sampled<LoadMeasurement>>,
        d: &LoadReference,
    ) -> ThrustTorqueCmd {
        match aux {
            Some(y) => {
                let y = y.value;
                self.control(x, &y, d)
            }
            None => {
                self.fault = Some(crate::model::no_load_signal());
                ThrustTorqueCmd {
                    thrust: (self.model.mass + self.load_mass) * self.model.gravity,
                    torque_b: Vector3::zeros(),
                }
            }
        }
    }

    fn reset(&mut self) {
        self.fault = None;
        self.terms = LoadGeometricTerms::default();
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        d.values.push(("cable_dir_err", self.terms.e_q));
        d.values.push(("attitude_err", self.terms.e_r));
        d.values.push(("thrust_vector_x_n", self.terms.force.x));
        d.values.push(("thrust_vector_y_n", self.terms.force.y));
        d.values.push(("thrust_vector_z_n", self.terms.force.z));
        if let Some(f) = &self.fault {
            d.faults.push(f.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn controller() -> LoadGeometric {
        let model = VehicleModel::new(1.0, Vector3::new(0.01, 0.012, 0.02)).unwrap();
        LoadGeometric::new(model, 0.2, 0.5, LoadGeometricGains::default_1kg()).unwrap()
    }

    /// On the reference, in the nominal state, the law commands the flatness map's thrust and
    /// torque (the feedback terms vanish and the feedforward is exact).
    #[test]
    fn on_the_reference_it_commands_the_nominal_inputs() {
        let mut c = controller();
        // A load reference with every derivative non-zero (a polynomial in t at t = 0).
        let mut r = LoadReference::hover(Vector3::new(0.2, -0.1, 1.5), 0.3);
        r.x[1] = Vector3::new(0.5, 0.2, 0.1);
        r.x[2] = Vector3::new(1.0, -0.8, 0.4);
        r.x[3] = Vector3::new(-2.0, 1.0, 0.5);
        r.x[4] = Vector3::new(3.0, 2.0, -1.0);
        r.x[5] = Vector3::new(-4.0, 1.0, 2.0);
        r.x[6] = Vector3::new(5.0, -3.0, 1.0);
        r.yaw = [0.3, 0.2, -0.1];
        let n = load_nominal(&c.load_vehicle(), &r).unwrap();
        let y = LoadMeasurement { x_l: r.x[0], v_l: r.x[1], q: n.q[0], w: n.w, taut: true };
        let u = c.control(&n.vehicle, &y, &r);
        assert_relative_eq!(u.thrust, n.thrust, epsilon = 1e-10);
        assert_relative_eq!(u.torque_b, n.torque_b, epsilon = 1e-9);
        assert!(c.terms().e_q < 1e-12 && c.terms().e_r < 1e-12);
        assert!(n.torque_b.norm() > 1e-3, "the case exercises the torque feedforward");
    }

    /// With `q = q_c` the load's acceleration under the commanded thrust vector is the designed
    /// one, `ẍ_Ld − k_x e_x − k_v e_v` (paper's loop design).
    #[test]
    fn aligned_cable_gives_the_designed_load_acceleration() {
        let mut c = controller();
        let r = LoadReference::hover(Vector3::new(0.0, 0.0, 1.5), 0.0);
        let (x_l, v_l) = (Vector3::new(0.1, -0.05, 1.4), Vector3::new(-0.2, 0.1, 0.05));
        let g = c.model.gravity;
        let m = 1.2;
        let k = c.gains;
        let want = -k.kx.component_mul(&(x_l - r.x[0])) - k.kv.component_mul(&v_l);
        // q_c depends on q only through the |q̇|² q term; with ω = 0 it is the direction of A.
        let a = (want + Vector3::new(0.0, 0.0, g)) * m;
        let q = -a.normalize();
        let y = LoadMeasurement { x_l, v_l, q, w: Vector3::zeros(), taut: true };
        let q_wb = hitch_core::tether::thrust_attitude(&a, 0.0).unwrap();
        let rot = q_wb.to_rotation_matrix().into_inner();
        let x = RigidBodyState { p_w: x_l - q * 0.5, v_w: v_l, q_wb, w_b: Vector3::zeros() };
        let u = c.control(&x, &y, &r);
        let f = rot.column(2) * u.thrust;
        // Load: v̇_L = −g e₃ + (q·F − m_Q l |ω|²) q / M.
        let acc = Vector3::new(0.0, 0.0, -g) + q * (q.dot(&f) / m);
        assert_relative_eq!(acc, want, epsilon = 1e-12);
    }

    #[test]
    fn bad_gains_are_named() {
        let model = VehicleModel::new(1.0, Vector3::repeat(0.01)).unwrap();
        let mut g = LoadGeometricGains::default_1kg();
        g.kq = -1.0;
        assert_eq!(LoadGeometric::new(model, 0.2, 0.5, g).unwrap_err().field, "kq");
        assert_eq!(
            LoadGeometric::new(model, 0.2, 0.0, LoadGeometricGains::default_1kg()).unwrap_err().field,
            "cable_length"
        );
    }
}
