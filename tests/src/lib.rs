//! Code a hitch *user* would write, kept outside the hitch crates on purpose: plants written
//! against the traits of `hitch-core` (no change to `hitch-dynamics`) and a probe. The
//! integration tests in `tests/` fly them with the existing controller stacks. The line-force
//! signal, its sensor and the controller that needs it live in `hitch-signal-tests`
//! (`tests/signals/`, with the compile-fail cases) and are re-exported here.

use hitch_core::manifold::Manifold;
use hitch_core::{Actuation, Environment, Plant, RigidBodyState, RotorLayout, ThrustTorqueCmd};
use hitch_core::{ParamError, S2};
use hitch_dynamics::multirotor::MultirotorTangent;
use hitch_dynamics::{Multirotor, MultirotorState};
use hitch_sim::SimError;
use hitch_sim::log::scene::{Color, Entity};
use hitch_sim::metrics::Metrics;
use hitch_sim::probe::{Probe, ProbeContext, ProbeLog};
use nalgebra::{Matrix3, SVector, Vector3};

pub use hitch_signal_tests::{ElasticLineQuad, Hold, LineForce, LineForceFeedforward, LoadCell};

/// A quadrotor carrying a rigidly attached point mass `m_p` at `r_p` (body frame, from the
/// vehicle's geometric centre): one rigid body with its centre of mass shifted to
/// `c = m_p r_p / (m + m_p)` and inertia by the parallel-axis theorem. Written from scratch
/// against [`Plant`]; ideal rotors (thrusts as commanded, no lag).
#[derive(Debug, Clone)]
pub struct PayloadQuad {
    /// Total mass (kg).
    pub mass: f64,
    /// Inertia about the composite centre of mass (kg·m²).
    pub inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    /// Rotor layout about the geometric centre.
    pub layout: RotorLayout,
    /// Composite centre of mass in the body frame, from the geometric centre (m).
    pub com_b: Vector3<f64>,
}

impl PayloadQuad {
    /// Vehicle of mass `m`, inertia `j`, layout `layout`, with payload `m_p` at `r_p`.
    pub fn new(m: f64, j: Matrix3<f64>, layout: RotorLayout, m_p: f64, r_p: Vector3<f64>) -> Self {
        let mass = m + m_p;
        let c = r_p * (m_p / mass);
        // Parallel axis: body about its CoM (at −c from the new CoM) + payload at r_p − c.
        let pa =
            |mass: f64, d: Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass;
        let inertia = j + pa(m, -c) + pa(m_p, r_p - c);
        Self {
            mass,
            inertia,
            inertia_inv: inertia.try_inverse().expect("positive definite"),
            layout,
            com_b: c,
        }
    }

    fn wrench(&self, u: &Actuation) -> ThrustTorqueCmd {
        match u {
            Actuation::ThrustTorque(c) => *c,
            Actuation::Rotors(f) => {
                let mut w = self.layout.wrench(f.as_slice());
                // Thrust acts at the rotors, whose moment arm about the shifted CoM is r_i − c:
                // τ = Σ (r_i − c) × f_i e₃ = τ_geometric − c × T e₃.
                w.torque_b -= self.com_b.cross(&Vector3::new(0.0, 0.0, w.thrust));
                w
            }
        }
    }
}

impl Plant for PayloadQuad {
    type State = RigidBodyState;
    fn derivative(&self, _t: f64, x: &RigidBodyState, u: &Actuation, env: &Environment) -> SVector<f64, 12> {
        let w = self.wrench(u);
        let a = (x.q_wb * Vector3::new(0.0, 0.0, w.thrust) + env.ext.force) / self.mass
            - Vector3::new(0.0, 0.0, env.gravity);
        let dw = self.inertia_inv * (w.torque_b + env.ext.torque - x.w_b.cross(&(self.inertia * x.w_b)));
        RigidBodyState::tangent(&x.v_w, &a, &x.w_b, &dw)
    }
    fn vehicle(&self, x: &RigidBodyState) -> RigidBodyState {
        *x
    }
    fn specific_force_b(
        &self,
        _t: f64,
        x: &RigidBodyState,
        u: &Actuation,
        env: &Environment,
    ) -> Vector3<f64> {
        let w = self.wrench(u);
        (Vector3::new(0.0, 0.0, w.thrust) + x.q_wb.inverse_transform_vector(&env.ext.force)) / self.mass
    }
}

/// A quadrotor carrying a point mass `m_l` on a massless rigid rod of length `l` hinged at the
/// vehicle's centre of mass: state `(MultirotorState, S2, ω)` with `q` the rod direction from
/// vehicle to load and `ω ⊥ q` its angular velocity. Written against the traits, with hitch's
/// [`Multirotor`] for the vehicle.
///
/// With `a_f = f/m_q − g e₃` the acceleration the vehicle's own forces `f` (thrust, drag,
/// external) would give it alone, Newton on both bodies with the rod force `T q` on the vehicle
/// and `−T q` on the load (`x_l = x_q + l q`, `q̈ = ω̇ × q − |ω|² q`) gives
/// ```text
/// ẍ_q = (I − q qᵀ) a_f + q [ m_q q·(a_f + g e₃)/(m_q + m_l) − g q_z + m_l l |ω|²/(m_q + m_l) ]
/// ω̇   = −(1/l) q × (ẍ_q + g e₃)
/// T   = m_l (l |ω|² − q·(ẍ_q + g e₃))
/// ```
/// The rod passes through the centre of mass, so it exerts no torque on the vehicle.
#[derive(Debug, Clone)]
pub struct RodQuad {
    /// The vehicle.
    pub quad: Multirotor,
    /// Load mass (kg).
    pub m_l: f64,
    /// Rod length (m).
    pub l: f64,
}

/// State of [`RodQuad`]: vehicle, rod direction, rod angular velocity (world frame).
pub type RodState = (MultirotorState, S2, Vector3<f64>);

impl RodQuad {
    /// Vehicle acceleration, rod angular acceleration and tension.
    pub fn accelerations(
        &self,
        x: &RodState,
        a_f: &Vector3<f64>,
        g: f64,
    ) -> (Vector3<f64>, Vector3<f64>, f64) {
        let (q, w) = (x.1.vec(), x.2);
        let m_q = self.quad.params().mass;
        let m = m_q + self.m_l;
        let ge3 = Vector3::new(0.0, 0.0, g);
        let along = m_q * q.dot(&(a_f + ge3)) / m - g * q.z + self.m_l * self.l * w.norm_squared() / m;
        let a_q = x.1.project(a_f) + q * along;
        let dw = -q.cross(&(a_q + ge3)) / self.l;
        let tension = self.m_l * (self.l * w.norm_squared() - q.dot(&(a_q + ge3)));
        (a_q, dw, tension)
    }
    /// Load position and velocity (m, m/s).
    pub fn load(&self, x: &RodState) -> (Vector3<f64>, Vector3<f64>) {
        let q = x.1.vec();
        (x.0.body.p_w + q * self.l, x.0.body.v_w + x.2.cross(&q) * self.l)
    }
    /// Total energy with gravity `g` and a constant external force `f_ext` on the vehicle (J).
    pub fn energy(&self, x: &RodState, g: f64, f_ext: &Vector3<f64>) -> f64 {
        let b = &x.0.body;
        let m_q = self.quad.params().mass;
        let (p_l, v_l) = self.load(x);
        let j = self.quad.params().inertia;
        0.5 * m_q * b.v_w.norm_squared()
            + 0.5 * self.m_l * v_l.norm_squared()
            + 0.5 * b.w_b.dot(&(j * b.w_b))
            + g * (m_q * b.p_w.z + self.m_l * p_l.z)
            - f_ext.dot(&b.p_w)
    }
    fn split(
        &self,
        t: f64,
        x: &RodState,
        u: &Actuation,
        env: &Environment,
    ) -> (MultirotorTangent, Vector3<f64>, f64) {
        let d = self.quad.derivative(t, &x.0, u, env);
        let a_f = Vector3::new(d[3], d[4], d[5]);
        let (a_q, dw, tension) = self.accelerations(x, &a_f, env.gravity);
        let mut d = d;
        d.fixed_rows_mut::<3>(3).copy_from(&a_q);
        (d, dw, tension)
    }
}

impl Plant for RodQuad {
    type State = RodState;
    fn derivative(
        &self,
        t: f64,
        x: &RodState,
        u: &Actuation,
        env: &Environment,
    ) -> (MultirotorTangent, Vector3<f64>, Vector3<f64>) {
        let (d, dw, _) = self.split(t, x, u, env);
        (d, x.2, dw)
    }
    fn vehicle(&self, x: &RodState) -> RigidBodyState {
        x.0.body
    }
    fn specific_force_b(&self, t: f64, x: &RodState, u: &Actuation, env: &Environment) -> Vector3<f64> {
        let (d, _, _) = self.split(t, x, u, env);
        let a = Vector3::new(d[3], d[4], d[5]) + Vector3::new(0.0, 0.0, env.gravity);
        x.0.body.q_wb.inverse_transform_vector(&a)
    }
    fn check_state(&self, x: &RodState) -> Result<(), ParamError> {
        let dot = x.1.vec().dot(&x.2);
        if dot.abs() > 1e-9 * (1.0 + x.2.norm()) {
            return Err(ParamError::new("rod angular velocity · rod direction", dot, "0 (ω ⊥ q)"));
        }
        if !x.is_finite() {
            return Err(ParamError::new("initial state", "not finite", "finite components"));
        }
        Ok(())
    }
}

/// A probe for [`RodQuad`]: the swing angle (from the downward vertical) and the rod tension on
/// `/rod` (`t`, `swing_deg`, `tension_N`), the rod and load in the 3-D scene, the metrics
/// `max_swing_deg`, `final_swing_deg`, `mean_tension_after_2s_N`, and a divergence limit on the
/// swing.
#[derive(Debug, Clone, Default)]
pub struct SwingProbe {
    ch: Option<hitch_sim::probe::ChannelId>,
    /// `(t, swing angle rad, tension N)` at every control update.
    pub samples: Vec<(f64, f64, f64)>,
    /// Swing angle beyond which the run is stopped (rad); 0: no limit.
    pub max_swing: f64,
}

impl SwingProbe {
    /// A probe that stops the run when the swing exceeds `max_swing` (rad; 0: never).
    pub fn new(max_swing: f64) -> Self {
        Self { max_swing, ..Self::default() }
    }
}

impl<R, D> Probe<RodQuad, R, D> for SwingProbe {
    fn open(&mut self, log: &mut ProbeLog<'_>) -> Result<(), SimError> {
        let n = hitch_sim::log::schema::NUM;
        self.ch =
            Some(log.channel("/rod", "hitch_tests.Rod", &[("t", n), ("swing_deg", n), ("tension_N", n)])?);
        Ok(())
    }
    fn step(
        &mut self,
        c: &ProbeContext<'_, RodQuad, R, D>,
        log: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        if !c.control_tick && log.is_none() {
            return Ok(());
        }
        let swing = c.x.1.angle_to(&S2::down());
        let (_, _, tension) = c.plant.split(c.t, c.x, c.u, c.env);
        if c.control_tick {
            self.samples.push((c.t, swing, tension));
        }
        if let (Some(l), Some(ch)) = (log, self.ch) {
            l.write(
                ch,
                c.t,
                &serde_json::json!({"t": c.t, "swing_deg": swing.to_degrees(), "tension_N": tension}),
            )?;
            let (p_l, _) = c.plant.load(c.x);
            let rod = Entity::new("rod", c.t)
                .line(&[c.x.0.body.p_w, p_l], 0.01, Color::TAUT)
                .sphere(&p_l, 0.04, Color::LOAD)
                .arrow(&c.x.0.body.p_w, &(c.x.1.vec() * (0.05 * tension)), 0.01, Color::FORCE);
            l.scene(c.t, vec![rod])?;
        }
        Ok(())
    }
    fn limit(&mut self, t: f64, _plant: &RodQuad, x: &RodState) -> Option<String> {
        let swing = x.1.angle_to(&S2::down());
        (self.max_swing > 0.0 && swing > self.max_swing).then(|| {
            format!(
                "rod swing {:.1} deg > {:.1} deg at t = {t:.3} s",
                swing.to_degrees(),
                self.max_swing.to_degrees()
            )
        })
    }
    fn finish(&mut self, _t_end: f64, m: &mut Metrics) {
        let max = self.samples.iter().map(|s| s.1).fold(0.0, f64::max);
        m.insert("max_swing_deg", max.to_degrees());
        m.insert("final_swing_deg", self.samples.last().map_or(f64::NAN, |s| s.1.to_degrees()));
        let late: Vec<f64> = self.samples.iter().filter(|s| s.0 >= 2.0).map(|s| s.2).collect();
        m.insert("mean_tension_after_2s_N", late.iter().sum::<f64>() / late.len() as f64);
    }
}

/// The README, so that its Rust example is compiled and run as a doctest.
#[doc = include_str!("../../README.md")]
pub mod readme {}

/// `docs/plants.md`, so that its Rust example is compiled and run as a doctest.
#[doc = include_str!("../../docs/plants.md")]
pub mod plants_guide {}
