//! Cooperative transport: `N` multirotors carrying one rigid payload, each on its own massless
//! cable, every cable slack or taut (the system RotorTM simulates: Li, Liu, Loianno, *RotorTM*,
//! IEEE T-RO 2023, and its reference implementation `arplaboratory/RotorTM`; "RotorTM" below).
//! A point-mass payload with `N` cables is the special case [`Payload::point_mass`].
//!
//! ## The state
//!
//! The payload: position `x_L`, velocity `v_L` (world), attitude `R_L` (payload to world) and
//! body rate `Ω` (payload frame). Each vehicle `i`: its attitude `R_i`, body rate `ω_bi` and rotor
//! speeds, and
//! - while its cable is **taut**, the cable direction `ξ_i ∈ S²` (vehicle to attachment point,
//!   RotorTM's `xi`) with its angular velocity `ω_i ⊥ ξ_i`; the vehicle sits at
//!   `x_i = a_i − l_i ξ_i`, `a_i = x_L + R_L ρ_i` the attachment point (`ρ_i` in the payload
//!   frame), so the constraint `|a_i − x_i| = l_i` holds by construction;
//! - while it is **slack**, the vehicle's own position and velocity.
//!
//! The cable is attached at the vehicle's centre of mass (as in RotorTM), so it exerts no moment
//! on the vehicle and each vehicle's rotation is its own Euler equation.
//!
//! ## The equations (Newton–Euler, derived here)
//!
//! With `F_i` the non-gravitational force on vehicle `i` (thrust `f_i R_i e₃`, drag) and `T_i ≥ 0`
//! the tension of a taut cable, pulling the vehicle along `+ξ_i` and the payload along `−ξ_i`:
//!
//! ```text
//! m_i ẍ_i = F_i − m_i g e₃ + T_i ξ_i
//! m_L ẍ_L = F_L − m_L g e₃ − Σ T_j ξ_j
//! J Ω̇     = M_L − Ω × J Ω − Σ T_j ρ_j × (R_Lᵀ ξ_j)
//! ä_j     = ẍ_L − R_L [ρ_j]× Ω̇ + R_L (Ω × (Ω × ρ_j)) = G_j z + c_j,   z = (ẍ_L, Ω̇)
//! ```
//!
//! (`F_L`, `M_L`: an external wrench on the payload). The constraint differentiated twice,
//! `ẍ_i = ä_i − l_i ξ̈_i` with `ξ̈ = ω̇ × ξ − |ω|² ξ`, read along `ξ_i` gives the tension
//!
//! ```text
//! T_i = m_i ξ_i·(ä_i + g e₃) + m_i l_i |ω_i|² − ξ_i·F_i = m_i ξ_iᵀ G_i z + τ_i
//! ```
//!
//! and put into the payload's equations, one symmetric positive definite 6 × 6 system for the
//! payload's accelerations (RotorTM's `ML`, `C`, `D`, `E` terms, assembled at once):
//!
//! ```text
//! (M + Σ m_j G_jᵀ ξ_j ξ_jᵀ G_j) z = h − Σ τ_j G_jᵀ ξ_j,   M = diag(m_L I, J)
//! ```
//!
//! across `ξ_i` the cable's rate `ω̇_i = ξ_i × (ä_i − ẍ_i) / l_i` (⊥ `ξ_i`, so `ξ_i·ω_i` stays 0).
//! A slack cable's vehicle flies free (`m_i ẍ_i = F_i − m_i g e₃`) and adds nothing to the payload.
//! The test `the_reduced_model_agrees_with_newton_euler_in_maximal_coordinates` solves the same
//! system in maximal coordinates (all bodies free, the tensions from the constraints'
//! accelerations, `(A M⁻¹ Aᵀ) λ = …`) and finds the same accelerations and tensions to 1e-10
//! (the test's tolerance).
//!
//! ## The hybrid (after each physics step, [`Cooperative::handle_events`])
//!
//! - **Taut to slack**: a taut cable whose tension would be negative goes slack (the most
//!   negative first, the others solved again without it, until every tension is ≥ 0: a cable
//!   cannot push). RotorTM switches on geometry only (the distance falling below `l`), so a
//!   cable there can push as long as the distance holds.
//! - **Slack to taut**: a slack cable whose distance reaches `l_i`, stretching, becomes taut through a
//!   perfectly inelastic impulse. hitch solves it over every taut cable at once, in maximal
//!   coordinates: the impulses `λ ≥ 0` along the cables make the separating rate of each taut
//!   cable zero (`(A M⁻¹ Aᵀ) λ = A ν⁻`, `ν⁺ = ν⁻ − M⁻¹ Aᵀ λ`), so linear and angular momentum are
//!   conserved and kinetic energy can only fall (the tests hold it). A cable whose impulse comes
//!   out negative is left slack and the impulse solved again. The overshoot within the step is
//!   removed by moving the vehicle back onto the sphere `|a_i − x_i| = l_i` along `ξ_i`. RotorTM
//!   (`rigidbody_quad_inelastic_cable_collision`) solves the impulse with the payload and the
//!   colliding vehicles only, leaving out the cables already taut, which it leaves stretching
//!   (its simulation loop then solves again with them); the two agree when no other cable is
//!   taut. `hitch-tests`' `rotortm_crosscheck` holds the plant to RotorTM's own equations of
//!   motion (2e-14) and impulse (1e-12), and shows where RotorTM departs from its model.
//!
//! ## The ground ([`Cooperative::with_ground`], a point-mass payload)
//!
//! A payload at rest on a level ground (`grounded`) stays there: its acceleration is zero, each
//! taut cable's vehicle swings about the fixed attachment (the tension of the equations above
//! with `ä_i = 0`), and the ground pushes back with `G = m_L g e₃ − F_L + Σ T_j ξ_j`, without
//! sliding (friction enough to hold it: the model has no friction limit). The payload leaves
//! the ground when `G_z` would be negative (the cables pull it up harder than it weighs). A
//! slack cable tightening on a grounded payload, and an airborne payload reaching the ground,
//! are one plastic impulse with three more rows holding the payload still (the ground's normal
//! impulse `≥ 0`, its sticking impulses either sign); where the normal impulse comes out
//! negative the payload leaves the ground in the impulse (a cable jerked taut lifts it), and
//! where a taut cable's comes out negative it goes slack (a vehicle descending with the payload
//! keeps falling when the payload lands). Momentum then changes by the ground's impulse only,
//! and kinetic energy still cannot grow (tests).

use crate::multirotor::{Multirotor, MultirotorState};
use hitch_core::command::MAX_ROTORS;
use hitch_core::error::{check_positive, check_vec3};
use hitch_core::{Actuation, Environment, ParamError, RigidBodyState, S2};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};

/// The payload: a rigid body, or a point mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload {
    /// Mass `m_L` (kg).
    pub mass: f64,
    /// Inertia about the centre of mass, payload frame (kg·m²); zero for a point mass.
    pub inertia: Matrix3<f64>,
}

impl Payload {
    /// A point mass: no inertia, every cable attached at the centre of mass.
    pub fn point_mass(mass: f64) -> Self {
        Self { mass, inertia: Matrix3::zeros() }
    }

    /// RotorTM's triangular payload (`load_params/triangular_payload.yaml`): 0.278 kg,
    /// `diag(0.00625019392, 0.00625019392, 0.01245978846)` kg·m².
    pub fn rotortm_triangle() -> Self {
        Self {
            mass: 0.278,
            inertia: Matrix3::from_diagonal(&Vector3::new(0.00625019392, 0.00625019392, 0.01245978846)),
        }
    }

    /// Whether this is a point mass (zero inertia).
    pub fn is_point_mass(&self) -> bool {
        self.inertia == Matrix3::zeros()
    }
}

/// One cable: where it holds the payload and how long it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cable {
    /// Attachment point `ρ_i` on the payload, payload frame (m).
    pub attach: Vector3<f64>,
    /// Length `l_i` (m).
    pub length: f64,
}

/// The payload and its cables; cable `i` holds vehicle `i`.
#[derive(Debug, Clone, PartialEq)]
pub struct CooperativeParams {
    /// The payload.
    pub payload: Payload,
    /// The cables, one per vehicle.
    pub cables: Vec<Cable>,
}

impl CooperativeParams {
    /// RotorTM's three vehicles on the triangular payload
    /// (`attach_mechanism/cable/3_robots_triangular_payload_1m.yaml`): attachment points
    /// `(−0.1540, −0.267, 0.01125)`, `(0.3083, 0, 0.01125)`, `(−0.1540, 0.267, 0.01125)` m, 1 m
    /// cables.
    pub fn rotortm_triangle() -> Self {
        let cable = |x: f64, y: f64| Cable { attach: Vector3::new(x, y, 0.01125), length: 1.0 };
        Self {
            payload: Payload::rotortm_triangle(),
            cables: vec![cable(-0.1540, -0.267), cable(0.3083, 0.0), cable(-0.1540, 0.267)],
        }
    }

    /// Check the fields; errors name the field, the value and the range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("payload.mass", self.payload.mass)?;
        let j = &self.payload.inertia;
        if !j.iter().all(|v| v.is_finite()) {
            return Err(ParamError::new("payload.inertia", format!("{:?}", j.as_slice()), "finite entries"));
        }
        if !self.payload.is_point_mass() {
            if (j - j.transpose()).abs().max() > 1e-12 * j.abs().max() {
                return Err(ParamError::new(
                    "payload.inertia",
                    format!("{:?}", j.as_slice()),
                    "a symmetric matrix",
                ));
            }
            let e = j.symmetric_eigenvalues();
            if e.min() <= 0.0 {
                return Err(ParamError::new(
                    "payload.inertia",
                    format!("eigenvalues {:?}", e.as_slice()),
                    "positive definite (or all zero: a point mass)",
                ));
            }
        }
        if self.cables.is_empty() {
            return Err(ParamError::new("cables", 0, "at least one cable"));
        }
        for (i, c) in self.cables.iter().enumerate() {
            let at = |e: ParamError| e.within(&format!("cables[{i}]"));
            check_vec3("attach", &c.attach, false).map_err(at)?;
            check_positive("length", c.length).map_err(at)?;
            if self.payload.is_point_mass() && c.attach != Vector3::zeros() {
                return Err(at(ParamError::new(
                    "attach",
                    format!("{:?}", c.attach.as_slice()),
                    "[0, 0, 0] on a point-mass payload (its cables hold its centre)",
                )));
            }
        }
        Ok(())
    }
}

/// What [`Cooperative::dynamics`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct CooperativeDynamics {
    /// Payload acceleration (m/s², world).
    pub a_l: Vector3<f64>,
    /// Payload angular acceleration (rad/s², payload frame).
    pub w_l_dot: Vector3<f64>,
    /// Per vehicle: the cable's tension (N; zero while slack, negative where a taut cable would
    /// have to push).
    pub tensions: Vec<f64>,
    /// Per vehicle: its acceleration (m/s², world).
    pub a: Vec<Vector3<f64>>,
    /// Per vehicle: `ω̇` of its cable (rad/s², zero while slack).
    pub w_dot: Vec<Vector3<f64>>,
    /// Per vehicle: the torque on it (N·m, body).
    pub torque_b: Vec<Vector3<f64>>,
    /// Per vehicle: rotor-speed rates (rad/s²).
    pub rotor_rates: Vec<[f64; MAX_ROTORS]>,
    /// Per vehicle: its rigid-body state.
    pub bodies: Vec<RigidBodyState>,
    /// The ground's force on a grounded payload (N, world: its `z` the normal force, negative
    /// where the cables would lift the payload off); zero while airborne.
    pub ground_force: Vector3<f64>,
}

/// `N` multirotors carrying a payload on `N` cables; see the module docs.
#[derive(Debug, Clone)]
pub struct Cooperative {
    vehicles: Vec<Multirotor>,
    params: CooperativeParams,
    inertia_inv: Matrix3<f64>,
    ground: Option<f64>,
}

impl Cooperative {
    /// Validate and build: one vehicle per cable.
    pub fn new(vehicles: Vec<Multirotor>, params: CooperativeParams) -> Result<Self, ParamError> {
        params.validate()?;
        if vehicles.len() != params.cables.len() {
            return Err(ParamError::new(
                "vehicles",
                format!("{} vehicles", vehicles.len()),
                format!("one per cable: {}", params.cables.len()),
            ));
        }
        let inertia_inv = if params.payload.is_point_mass() {
            Matrix3::zeros()
        } else {
            params.payload.inertia.try_inverse().unwrap_or_else(Matrix3::zeros)
        };
        Ok(Self { vehicles, params, inertia_inv, ground: None })
    }

    /// A level ground under the payload at height `z` (m): the payload cannot go below it; it
    /// lands plastically and rests there, held without sliding, until its cables lift it (module
    /// docs, "The ground"). A point-mass payload only: a rigid one would tip about its edges
    /// before it lifts, which this model does not hold.
    pub fn with_ground(mut self, z: f64) -> Result<Self, ParamError> {
        if !z.is_finite() {
            return Err(ParamError::new("ground", z, "a finite height (m)"));
        }
        if !self.params.payload.is_point_mass() {
            return Err(ParamError::new(
                "ground",
                z,
                "absent for a rigid payload (a point-mass payload only: a rigid one tips about its edges)",
            ));
        }
        self.ground = Some(z);
        Ok(self)
    }

    /// The ground's height under the payload (m), if there is one.
    pub fn ground(&self) -> Option<f64> {
        self.ground
    }

    /// The vehicles' models.
    pub fn vehicle_models(&self) -> &[Multirotor] {
        &self.vehicles
    }

    /// The payload and cables.
    pub fn params(&self) -> &CooperativeParams {
        &self.params
    }

    /// Attachment point `a_i` and its velocity (world).
    #[inline]
    pub fn attachment(&self, x: &CooperativeState, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        let rho = self.params.cables[i].attach;
        let r_rho = x.q_l * rho;
        (x.x_l + r_rho, x.v_l + x.q_l * x.w_l.cross(&rho))
    }

    /// Vehicle `i`'s position and velocity.
    #[inline]
    pub fn vehicle_pv(&self, x: &CooperativeState, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        let s = &x.vehicles[i];
        if s.taut {
            let l = self.params.cables[i].length;
            let (a, a_dot) = self.attachment(x, i);
            let xi = s.xi.vec();
            (a - xi * l, a_dot - s.w.cross(&xi) * l)
        } else {
            (s.x, s.v)
        }
    }

    /// Vehicle `i`'s rigid-body state.
    pub fn vehicle(&self, x: &CooperativeState, i: usize) -> RigidBodyState {
        let (p, v) = self.vehicle_pv(x, i);
        let s = &x.vehicles[i];
        RigidBodyState { p_w: p, v_w: v, q_wb: s.q_wb, w_b: s.w_b }
    }

    /// The payload's pose and twist as a rigid-body state (`q_wb`: payload to world).
    pub fn payload(&self, x: &CooperativeState) -> RigidBodyState {
        RigidBodyState { p_w: x.x_l, v_w: x.v_l, q_wb: x.q_l, w_b: x.w_l }
    }

    /// Accelerations, tensions and torques at `x`: the model of the module docs. `u[i]` flies
    /// vehicle `i`; `env`'s gravity and wind act on every body, its external wrench on the
    /// payload (force world, torque payload frame).
    pub fn dynamics(&self, x: &CooperativeState, u: &[Actuation], env: &Environment) -> CooperativeDynamics {
        let n = self.vehicles.len();
        let g = Vector3::new(0.0, 0.0, env.gravity);
        let venv = Environment { ext: Default::default(), ..*env };
        let (ml, j) = (self.params.payload.mass, self.params.payload.inertia);
        let point = self.params.payload.is_point_mass();
        let rot = x.q_l.to_rotation_matrix().into_inner();
        let w = x.w_l;
        let mut forces = Vec::with_capacity(n);
        let mut torque_b = Vec::with_capacity(n);
        let mut rotor_rates = Vec::with_capacity(n);
        let mut bodies = Vec::with_capacity(n);
        for (i, veh) in self.vehicles.iter().enumerate() {
            let body = self.vehicle(x, i);
            let mr = MultirotorState { body, rotor_speeds: x.vehicles[i].rotor_speeds };
            let ui = u.get(i).copied().unwrap_or_default();
            let (f, tau, rates) = veh.loads_and_rates(&mr, &ui, &venv);
            forces.push(f);
            torque_b.push(tau);
            rotor_rates.push(rates);
            bodies.push(body);
        }
        // The payload's system (module docs): A z = b, z = (ẍ_L, Ω̇).
        let mut a = Matrix6::zeros();
        a.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * ml));
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&j);
        let mut b = Vector6::zeros();
        b.fixed_rows_mut::<3>(0).copy_from(&(env.ext.force - g * ml));
        b.fixed_rows_mut::<3>(3).copy_from(&(env.ext.torque - w.cross(&(j * w))));
        // Per taut cable: G_jᵀ ξ_j, c_j and τ_j.
        let mut gx = Vec::with_capacity(n);
        let mut cs = Vec::with_capacity(n);
        let mut taus = Vec::with_capacity(n);
        for (i, s) in x.vehicles.iter().enumerate() {
            if !s.taut {
                gx.push(Vector6::zeros());
                cs.push(Vector3::zeros());
                taus.push(0.0);
                continue;
            }
            let (mi, l) = (self.vehicles[i].params().mass, self.params.cables[i].length);
            let rho = self.params.cables[i].attach;
            let xi = s.xi.vec();
            let c = rot * w.cross(&w.cross(&rho));
            let tau = mi * xi.dot(&(c + g)) + mi * l * s.w.norm_squared() - xi.dot(&forces[i]);
            let mut gtx = Vector6::zeros();
            gtx.fixed_rows_mut::<3>(0).copy_from(&xi);
            gtx.fixed_rows_mut::<3>(3).copy_from(&rho.cross(&(rot.transpose() * xi)));
            a += gtx * gtx.transpose() * mi;
            b -= gtx * tau;
            gx.push(gtx);
            cs.push(c);
            taus.push(tau);
        }
        let z = if x.grounded {
            Vector6::zeros()
        } else if point {
            let a3 = a.fixed_view::<3, 3>(0, 0).into_owned();
            let z3 = a3.cholesky().map(|c| c.solve(&b.fixed_rows::<3>(0).into_owned())).unwrap_or_default();
            Vector6::new(z3.x, z3.y, z3.z, 0.0, 0.0, 0.0)
        } else {
            a.cholesky().map(|c| c.solve(&b)).unwrap_or_default()
        };
        let a_l = z.fixed_rows::<3>(0).into_owned();
        let w_l_dot = z.fixed_rows::<3>(3).into_owned();
        let mut tensions = vec![0.0; n];
        let mut acc = Vec::with_capacity(n);
        let mut w_dot = Vec::with_capacity(n);
        for (i, s) in x.vehicles.iter().enumerate() {
            let mi = self.vehicles[i].params().mass;
            if !s.taut {
                acc.push(forces[i] / mi - g);
                w_dot.push(Vector3::zeros());
                continue;
            }
            let l = self.params.cables[i].length;
            let xi = s.xi.vec();
            let t = mi * gx[i].dot(&z) + taus[i];
            tensions[i] = t;
            // ä_i = G_i z + c_i (world).
            let rho = self.params.cables[i].attach;
            let a_att = a_l + rot * w_l_dot.cross(&rho) + cs[i];
            let ai = (forces[i] + xi * t) / mi - g;
            acc.push(ai);
            w_dot.push(xi.cross(&(a_att - ai)) / l);
        }
        // Resting: 0 = F_L − m_L g e₃ − Σ T_j ξ_j + G.
        let ground_force = if x.grounded {
            x.vehicles.iter().zip(&tensions).fold(g * ml - env.ext.force, |acc, (s, t)| acc + s.xi.vec() * *t)
        } else {
            Vector3::zeros()
        };
        CooperativeDynamics {
            a_l,
            w_l_dot,
            tensions,
            a: acc,
            w_dot,
            torque_b,
            rotor_rates,
            bodies,
            ground_force,
        }
    }

    /// Time derivative of the state (a tangent at `x`).
    pub fn derivative(
        &self,
        _t: f64,
        x: &CooperativeState,
        u: &[Actuation],
        env: &Environment,
    ) -> CooperativeTangent {
        let d = self.dynamics(x, u, env);
        let mut out = CooperativeTangent::zeros(self.vehicles.len());
        out.payload.fixed_rows_mut::<3>(0).copy_from(&x.v_l);
        out.payload.fixed_rows_mut::<3>(3).copy_from(&d.a_l);
        out.payload.fixed_rows_mut::<3>(6).copy_from(&x.w_l);
        out.payload.fixed_rows_mut::<3>(9).copy_from(&d.w_l_dot);
        for (i, (o, s)) in out.vehicles.iter_mut().zip(&x.vehicles).enumerate() {
            if s.taut {
                o.fixed_rows_mut::<3>(I_XI).copy_from(&s.w);
                o.fixed_rows_mut::<3>(I_W).copy_from(&d.w_dot[i]);
            } else {
                o.fixed_rows_mut::<3>(I_X).copy_from(&s.v);
                o.fixed_rows_mut::<3>(I_V).copy_from(&d.a[i]);
            }
            o.fixed_rows_mut::<3>(I_TH).copy_from(&s.w_b);
            o.fixed_rows_mut::<3>(I_WB)
                .copy_from(&self.vehicles[i].angular_acceleration(&s.w_b, &d.torque_b[i]));
            for (k, r) in d.rotor_rates[i].iter().enumerate() {
                o[I_ROT + k] = *r;
            }
        }
        out
    }

    /// The static tensions that hold the payload hanging level under its cables, each cable
    /// vertical (least norm when more cables than needed): `Σ T_j = m_L g` and no moment about
    /// the centre of mass. `None` when vertical cables cannot hold it level (its centre of mass
    /// off the attachments' span).
    pub fn static_tensions(&self, gravity: f64) -> Option<Vec<f64>> {
        let n = self.params.cables.len();
        let w = self.params.payload.mass * gravity;
        if self.params.payload.is_point_mass() {
            return Some(vec![w / n as f64; n]);
        }
        // Rows: vertical force, moment about x (ρ_y T), moment about y (−ρ_x T).
        let p = DMatrix::from_fn(3, n, |r, c| {
            let rho = self.params.cables[c].attach;
            [1.0, rho.y, -rho.x][r]
        });
        let rhs = DVector::from_column_slice(&[w, 0.0, 0.0]);
        let t = p.clone().svd(true, true).solve(&rhs, 1e-12).ok()?;
        ((&p * &t - &rhs).norm() <= 1e-9 * w).then(|| t.iter().copied().collect())
    }

    /// The payload hanging still and level at `x_l` below its vehicles, every cable taut and
    /// vertical, each vehicle level and its rotors at the speed that carries its weight and its
    /// cable's static tension ([`Self::static_tensions`], standard gravity). `None` when
    /// vertical cables cannot hold the payload level.
    pub fn hanging_state(&self, x_l: Vector3<f64>) -> Option<CooperativeState> {
        let t = self.static_tensions(hitch_core::GRAVITY)?;
        let vehicles = self
            .vehicles
            .iter()
            .zip(&t)
            .map(|(veh, ti)| {
                let p = veh.params();
                let nr = veh.layout().len();
                let thrust = p.mass * hitch_core::GRAVITY + ti;
                let speed = (thrust / (nr as f64 * p.k_thrust)).sqrt();
                let mut rotor_speeds = [0.0; MAX_ROTORS];
                rotor_speeds[..nr].fill(speed);
                CableVehicle {
                    xi: S2::down(),
                    w: Vector3::zeros(),
                    x: Vector3::zeros(),
                    v: Vector3::zeros(),
                    q_wb: UnitQuaternion::identity(),
                    w_b: Vector3::zeros(),
                    rotor_speeds,
                    taut: true,
                }
            })
            .collect();
        let mut x = CooperativeState {
            x_l,
            v_l: Vector3::zeros(),
            q_l: UnitQuaternion::identity(),
            w_l: Vector3::zeros(),
            vehicles,
            grounded: false,
        };
        for i in 0..x.vehicles.len() {
            let (p, v) = self.vehicle_pv(&x, i);
            x.vehicles[i].x = p;
            x.vehicles[i].v = v;
        }
        Some(x)
    }

    /// Cable `i`'s direction `ξ_i` (vehicle to attachment point), the distance it spans (m) and
    /// its separating rate `ξ_i·(ȧ_i − ẋ_i)` (m/s; positive: stretching).
    pub fn separation(&self, x: &CooperativeState, i: usize) -> (Vector3<f64>, f64, f64) {
        let (a, a_dot) = self.attachment(x, i);
        let (p, v) = self.vehicle_pv(x, i);
        let r = a - p;
        let d = r.norm();
        let xi = if d > 1e-12 { r / d } else { x.vehicles[i].xi.vec() };
        (xi, d, xi.dot(&(a_dot - v)))
    }

    /// Cable `i`'s direction `ξ_i` (vehicle to attachment point) and its angular velocity
    /// `ω_i = ξ_i × (ȧ_i − ẋ_i)/l_i` (rad/s, world): the state's own while taut, what the
    /// geometry gives while slack (what a controller reads of the cable).
    pub fn cable_rate(&self, x: &CooperativeState, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        let (xi, _, _) = self.separation(x, i);
        let (_, a_dot) = self.attachment(x, i);
        let (_, v) = self.vehicle_pv(x, i);
        (xi, xi.cross(&(a_dot - v)) / self.params.cables[i].length)
    }
}

mod events;
mod state;
pub use events::Tightening;
pub use state::{CableVehicle, CooperativeState, CooperativeTangent, VEHICLE_TANGENT};
use state::{I_ROT, I_TH, I_V, I_W, I_WB, I_X, I_XI};

#[cfg(test)]
mod tests;
