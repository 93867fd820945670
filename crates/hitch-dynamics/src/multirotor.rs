//! The multirotor plant: Newton–Euler rigid body, N rotors with first-order motor lag and
//! saturation, body drag relative to the wind, external wrench.
//!
//! Equations (ENU world, FLU body, `R = R_wb`):
//! ```text
//! ṗ = v
//! m v̇ = R (T e₃ + f_d + Σ H_i) − m g e₃ + f_ext   T = Σ k_f ω_i²
//! Ṙ = R ŵ                                        (integrated on SO(3))
//! J ẇ = τ + Σ r_i × H_i − w × J w + τ_ext        τ = Σ (r_i × k_f ω_i² e₃ + σ_i k_m ω_i² e₃)
//! H_i = −ω_i K_r (v_r + w × r_i)                  rotor drag (RotorPy's model), v_r = Rᵀ(v − v_wind)
//! ω̇_i = (ω_cmd,i − ω_i) / τ_m                     ω_cmd,i = √(f_cmd,i / k_f) clamped to [ω_min, ω_max]
//! ```
//! Rotor gyroscopic torques, blade flapping and translational lift are not modelled.
//! [`Actuation::ThrustTorque`] bypasses the rotors (ideal actuators: the wrench acts as
//! commanded, rotor speeds are held).

use crate::params::MultirotorParams;
use hitch_core::manifold::{Manifold, SecondOrderState};
use hitch_core::state::{dexp_inv_rigid_body, retract_rigid_body, rigid_body_is_finite};
use hitch_core::{
    Actuation, DescribeVehicle, Environment, MAX_ROTORS, ParamError, Plant, RigidBodyState, RotorLayout,
    RotorThrusts, ThrustTorqueCmd, VehicleDescription,
};
use nalgebra::{Matrix3, SVector, Vector3};

mod batch;
mod field;
pub use batch::MultirotorBatch;
use field::{FieldInputs, FieldParams, FieldShape, FieldState};

/// Size of the multirotor tangent: 12 rigid-body components + one per rotor slot.
pub const MULTIROTOR_TANGENT: usize = 12 + MAX_ROTORS;

/// Tangent of [`MultirotorState`]: rigid-body tangent, then rotor-speed rates.
pub type MultirotorTangent = SVector<f64, MULTIROTOR_TANGENT>;

/// State of a multirotor: the rigid body and the rotor speeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultirotorState {
    /// Rigid-body state.
    pub body: RigidBodyState,
    /// Rotor speeds (rad/s); entries beyond the rotor count are zero.
    pub rotor_speeds: [f64; MAX_ROTORS],
}

impl Manifold for MultirotorState {
    type Tangent = MultirotorTangent;
    #[inline]
    fn retract(&self, d: &MultirotorTangent) -> Self {
        let mut rotor_speeds = self.rotor_speeds;
        for (i, w) in rotor_speeds.iter_mut().enumerate() {
            *w += d[12 + i];
        }
        Self { body: retract_rigid_body(&self.body, d, 0), rotor_speeds }
    }
    #[inline]
    fn dexp_inv(&self, delta: &MultirotorTangent, v: &MultirotorTangent) -> MultirotorTangent {
        dexp_inv_rigid_body(delta, v, 0)
    }
    #[inline]
    fn is_finite(&self) -> bool {
        rigid_body_is_finite(&self.body) && self.rotor_speeds.iter().all(|w| w.is_finite())
    }
}

impl SecondOrderState for MultirotorState {
    fn kinematic_part(d: &MultirotorTangent) -> MultirotorTangent {
        let mut k = MultirotorTangent::zeros();
        k.fixed_rows_mut::<3>(0).copy_from(&d.fixed_rows::<3>(0));
        k.fixed_rows_mut::<3>(6).copy_from(&d.fixed_rows::<3>(6));
        k
    }
    fn dynamic_part(d: &MultirotorTangent) -> MultirotorTangent {
        d - Self::kinematic_part(d)
    }
}

/// A multirotor plant built from validated [`MultirotorParams`].
#[derive(Debug, Clone)]
pub struct Multirotor {
    params: MultirotorParams,
    layout: RotorLayout,
    // What the vector field reads (reciprocals, the layout per rotor as plain arrays) and which
    // of its terms are present.
    field: FieldParams<f64>,
    shape: FieldShape,
}

impl Multirotor {
    /// Validate the parameters and build the plant.
    pub fn new(params: MultirotorParams) -> Result<Self, ParamError> {
        params.validate()?;
        let layout = params.layout()?;
        let inertia_inv = params
            .inertia
            .try_inverse()
            .ok_or_else(|| ParamError::new("inertia", "singular", "an invertible matrix"))?;
        let a = layout.allocation_matrix();
        let pos = |i: usize| layout.positions_b().get(i).copied().unwrap_or_else(Vector3::zeros);
        let rows = |m: &Matrix3<f64>| std::array::from_fn(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]]);
        let field = FieldParams {
            inv_mass: 1.0 / params.mass,
            k_thrust: params.k_thrust,
            inv_k_thrust: 1.0 / params.k_thrust,
            rotor_speed_min: params.rotor_speed_min,
            rotor_speed_max: params.rotor_speed_max,
            inv_motor_tau: if params.motor_tau > 0.0 { 1.0 / params.motor_tau } else { 0.0 },
            rotor_drag: params.rotor_drag.into(),
            drag_linear: params.drag_linear.into(),
            drag_quadratic: params.drag_quadratic.into(),
            inertia: rows(&params.inertia),
            inertia_inv: rows(&inertia_inv),
            r: std::array::from_fn(|i| pos(i).into()),
            torque: std::array::from_fn(|i| [a[(1, i)], a[(2, i)], a[(3, i)]]),
        };
        let nonzero = |v: &Vector3<f64>| v.iter().any(|c| *c != 0.0);
        let shape = FieldShape {
            rotors: layout.len(),
            lag: params.motor_tau > 0.0,
            body_drag: nonzero(&params.drag_linear) || nonzero(&params.drag_quadratic),
            rotor_drag: nonzero(&params.rotor_drag),
        };
        Ok(Self { params, layout, field, shape })
    }

    /// The parameters.
    pub fn params(&self) -> &MultirotorParams {
        &self.params
    }

    /// The rotor layout (what an allocation layer needs).
    pub fn layout(&self) -> &RotorLayout {
        &self.layout
    }

    /// Per-rotor thrust that balances gravity with equal rotors (N).
    pub fn hover_rotor_thrust(&self, gravity: f64) -> f64 {
        self.params.mass * gravity / self.layout.len() as f64
    }

    /// Equal hover thrusts under standard gravity.
    pub fn hover_thrusts(&self) -> RotorThrusts {
        let mut f = RotorThrusts::zeros(self.layout.len());
        f.as_mut_slice().fill(self.hover_rotor_thrust(hitch_core::GRAVITY));
        f
    }

    /// At rest at `p_w`, level, rotors spinning at hover speed (standard gravity).
    pub fn hover_state(&self, p_w: Vector3<f64>) -> MultirotorState {
        self.state_with_rotors_at_hover(RigidBodyState::at_rest(p_w))
    }

    /// The given rigid-body state with the rotors spinning at hover speed (standard gravity).
    pub fn state_with_rotors_at_hover(&self, body: RigidBodyState) -> MultirotorState {
        self.state_with_rotors_at_hover_under(body, hitch_core::GRAVITY)
    }

    /// The given rigid-body state with the rotors spinning at hover speed under gravity `g`.
    pub fn state_with_rotors_at_hover_under(&self, body: RigidBodyState, g: f64) -> MultirotorState {
        let w = self.params.hover_rotor_speed(g);
        let mut rotor_speeds = [0.0; MAX_ROTORS];
        rotor_speeds[..self.layout.len()]
            .fill(w.clamp(self.params.rotor_speed_min, self.params.rotor_speed_max));
        MultirotorState { body, rotor_speeds }
    }

    /// Rotor speed that a thrust command asks for, after saturation (rad/s).
    #[inline]
    fn commanded_speed(&self, f: f64) -> f64 {
        // NaN commands map to the minimum speed rather than poisoning the state.
        field::commanded_speed(&self.field, f)
    }

    /// Propulsive thrust and torque in the state `x` under actuation `u`.
    #[inline]
    pub fn propulsion(&self, x: &MultirotorState, u: &Actuation) -> ThrustTorqueCmd {
        match u {
            Actuation::ThrustTorque(c) => *c,
            Actuation::Rotors(cmd) => {
                let n = self.layout.len();
                let mut f = [0.0; MAX_ROTORS];
                let kf = self.params.k_thrust;
                if self.params.motor_tau > 0.0 {
                    for (fi, w) in f.iter_mut().zip(&x.rotor_speeds[..n]) {
                        *fi = kf * w * w;
                    }
                } else {
                    for (fi, c) in f.iter_mut().zip(cmd.as_slice().iter().take(n)) {
                        let w = self.commanded_speed(*c);
                        *fi = kf * w * w;
                    }
                }
                self.layout.wrench(&f[..n])
            }
        }
    }

    /// Aerodynamic drag force in the body frame (N) for the body-frame airspeed `v_r`.
    #[inline]
    fn drag_b(&self, v_r: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.params;
        -p.drag_linear.component_mul(v_r) - p.drag_quadratic.component_mul(v_r) * v_r.norm()
    }

    /// Rotor drag force and its moment about the centre of mass, body frame: `Σ H_i` and
    /// `Σ r_i × H_i` with `H_i = −ω_i K_r (v_r + w × r_i)`, for body-frame airspeed `v_r`.
    /// Zero with ideal actuation.
    #[inline]
    pub fn rotor_drag_b(
        &self,
        x: &MultirotorState,
        u: &Actuation,
        v_r: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let k = &self.params.rotor_drag;
        if matches!(u, Actuation::ThrustTorque(_)) || (k.x == 0.0 && k.y == 0.0 && k.z == 0.0) {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let w = &x.body.w_b;
        let (mut f, mut m) = (Vector3::zeros(), Vector3::zeros());
        for (i, r) in self.layout.positions_b().iter().enumerate() {
            let h = -(v_r + w.cross(r)).component_mul(k) * x.rotor_speeds[i];
            f += h;
            m += r.cross(&h);
        }
        (f, m)
    }

    /// Non-gravitational force in the body frame (N) and the rotor-drag moment (N·m).
    #[inline]
    fn body_loads(
        &self,
        x: &MultirotorState,
        u: &Actuation,
        prop: &ThrustTorqueCmd,
        v_r: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let (h, mh) = self.rotor_drag_b(x, u, v_r);
        (Vector3::new(0.0, 0.0, prop.thrust) + self.drag_b(v_r) + h, mh)
    }
}

impl Multirotor {
    /// The non-gravitational force on the vehicle (world frame: thrust, body and rotor drag, the
    /// external force) and the torque about its centre of mass (body frame: propulsion, rotor
    /// drag, the external torque) in state `x` under `u` and `env`. Plants that contain a
    /// multirotor (a tethered vehicle) add their own constraint forces to these.
    #[inline]
    pub fn loads(
        &self,
        x: &MultirotorState,
        u: &Actuation,
        env: &Environment,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let prop = self.propulsion(x, u);
        let b = &x.body;
        let rot = b.q_wb.to_rotation_matrix();
        let v_r = rot.inverse_transform_vector(&(b.v_w - env.wind_w));
        let (f_b, m_h) = self.body_loads(x, u, &prop, &v_r);
        (rot * f_b + env.ext.force, prop.torque_b + m_h + env.ext.torque)
    }

    /// [`Self::loads`] and [`Self::rotor_rates`] in one pass over the rotors: the force (world
    /// frame), the torque (body frame) and the rotor-speed rates, skipping the drag terms whose
    /// coefficients are zero. The vector field's hot path; the test
    /// `fused_loads_agree_with_their_parts` holds it to the separate functions.
    #[inline]
    pub fn loads_and_rates(
        &self,
        x: &MultirotorState,
        u: &Actuation,
        env: &Environment,
    ) -> (Vector3<f64>, Vector3<f64>, [f64; MAX_ROTORS]) {
        if let Actuation::Rotors(cmd) = u {
            let c = cmd.as_slice();
            match (self.layout.len(), c.len()) {
                (4, 4) => return self.rotor_field::<4>(x, c, env),
                (6, 6) => return self.rotor_field::<6>(x, c, env),
                (8, 8) => return self.rotor_field::<8>(x, c, env),
                _ => {}
            }
        }
        // Ideal actuation, or a command count other than the rotor count: the separate
        // functions (rotors without a command have no lag rate, and no thrust without lag).
        let b = &x.body;
        let rot = b.q_wb.to_rotation_matrix();
        let drag = self.shape.rotor_drag && matches!(u, Actuation::Rotors(_));
        let v_r = if self.shape.body_drag || drag {
            rot.inverse_transform_vector(&(b.v_w - env.wind_w))
        } else {
            Vector3::zeros()
        };
        let (mut f_b, tau, rates) = match u {
            Actuation::ThrustTorque(c) => (Vector3::new(0.0, 0.0, c.thrust), c.torque_b, [0.0; MAX_ROTORS]),
            Actuation::Rotors(_) => {
                let prop = self.propulsion(x, u);
                let (drag_f, drag_m) = self.rotor_drag_b(x, u, &v_r);
                (Vector3::new(0.0, 0.0, prop.thrust) + drag_f, prop.torque_b + drag_m, self.rotor_rates(x, u))
            }
        };
        if self.shape.body_drag {
            f_b += self.drag_b(&v_r);
        }
        (rot * f_b + env.ext.force, tau + env.ext.torque, rates)
    }

    /// The vector field's loads for `N` rotors, each with a command (`cmd.len() == N`): the
    /// field written for lanes ([`field::loads`]), evaluated for this one vehicle.
    #[inline(always)]
    fn rotor_field<const N: usize>(
        &self,
        x: &MultirotorState,
        cmd: &[f64],
        env: &Environment,
    ) -> (Vector3<f64>, Vector3<f64>, [f64; MAX_ROTORS]) {
        let b = &x.body;
        let speeds: [f64; N] = std::array::from_fn(|i| x.rotor_speeds[i]);
        let cmd: [f64; N] = std::array::from_fn(|i| cmd[i]);
        let xs = FieldState {
            q: b.q_wb.coords.into(),
            v_w: b.v_w.into(),
            w_b: b.w_b.into(),
            rotor_speeds: &speeds,
        };
        let us = FieldInputs {
            cmd: &cmd,
            wind_w: env.wind_w.into(),
            f_ext: env.ext.force.into(),
            tau_ext: env.ext.torque.into(),
        };
        let (f_w, tau, r) = field::loads(&self.field, self.shape, &xs, &us);
        let mut rates = [0.0; MAX_ROTORS];
        rates[..N].copy_from_slice(&r);
        (f_w.into(), tau.into(), rates)
    }

    /// Euler's equation `J ẇ = τ − w × J w`, solved for `ẇ`.
    #[inline]
    pub fn angular_acceleration(&self, w_b: &Vector3<f64>, tau_b: &Vector3<f64>) -> Vector3<f64> {
        field::angular_acceleration(&self.field, &(*w_b).into(), &(*tau_b).into()).into()
    }

    /// Rotor-speed rates of the first-order motor model (zero with ideal actuation or without
    /// motor lag).
    #[inline]
    pub fn rotor_rates(&self, x: &MultirotorState, u: &Actuation) -> [f64; MAX_ROTORS] {
        let mut d = [0.0; MAX_ROTORS];
        if let (Actuation::Rotors(cmd), true) = (u, self.params.motor_tau > 0.0) {
            let n = self.layout.len().min(cmd.len());
            for ((o, c), w) in d.iter_mut().zip(&cmd.as_slice()[..n]).zip(&x.rotor_speeds) {
                *o = (self.commanded_speed(*c) - w) * self.field.inv_motor_tau;
            }
        }
        d
    }
}

impl DescribeVehicle for Multirotor {
    fn description(&self) -> VehicleDescription {
        let p = &self.params;
        VehicleDescription {
            mass: p.mass,
            inertia: p.inertia,
            layout: self.layout,
            rotor_thrust_min: p.min_rotor_thrust(),
            rotor_thrust_max: p.max_rotor_thrust(),
            size: p.arm_length,
        }
    }
}

impl Plant for Multirotor {
    type State = MultirotorState;

    #[inline]
    fn derivative(
        &self,
        _t: f64,
        x: &MultirotorState,
        u: &Actuation,
        env: &Environment,
    ) -> MultirotorTangent {
        let (f_w, tau, rates) = self.loads_and_rates(x, u, env);
        let (a_w, dw) =
            field::accelerations(&self.field, &f_w.into(), &tau.into(), &x.body.w_b.into(), env.gravity);
        field::tangent(x, &a_w, &dw, &rates)
    }

    #[inline]
    fn vehicle(&self, x: &MultirotorState) -> RigidBodyState {
        x.body
    }

    fn specific_force_b(
        &self,
        _t: f64,
        x: &MultirotorState,
        u: &Actuation,
        env: &Environment,
    ) -> Vector3<f64> {
        let prop = self.propulsion(x, u);
        let rot = x.body.q_wb.to_rotation_matrix();
        let v_r = rot.inverse_transform_vector(&(x.body.v_w - env.wind_w));
        let f_b = self.body_loads(x, u, &prop, &v_r).0 + rot.inverse_transform_vector(&env.ext.force);
        f_b / self.params.mass
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params;
    use approx::assert_relative_eq;
    use hitch_core::integrate::{rk4_step, semi_implicit_euler_step};
    use hitch_core::{GRAVITY, RotorThrusts, Wrench};
    use nalgebra::UnitQuaternion;

    fn simulate(
        quad: &Multirotor,
        x0: MultirotorState,
        u: Actuation,
        env: Environment,
        h: f64,
        n: usize,
    ) -> MultirotorState {
        let mut x = x0;
        for i in 0..n {
            x = rk4_step(i as f64 * h, &x, h, |t, s| quad.derivative(t, s, &u, &env));
        }
        x
    }

    #[test]
    fn free_fall_matches_closed_form() {
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let x0 = quad.hover_state(Vector3::new(1.0, 2.0, 100.0));
        let u = Actuation::ThrustTorque(ThrustTorqueCmd::default());
        let x = simulate(&quad, x0, u, Environment::default(), 1e-3, 3000);
        let t: f64 = 3.0;
        // The closed form holds without drag: switch it off for the comparison.
        let mut p = params::generic_1kg();
        p.drag_quadratic = Vector3::zeros();
        let quad0 = Multirotor::new(p).unwrap();
        let x_nodrag = simulate(&quad0, x0, u, Environment::default(), 1e-3, 3000);
        assert_relative_eq!(x_nodrag.body.p_w.z, 100.0 - 0.5 * GRAVITY * t * t, epsilon = 1e-9);
        assert_relative_eq!(x_nodrag.body.v_w.z, -GRAVITY * t, epsilon = 1e-9);
        assert_relative_eq!(x_nodrag.body.p_w.x, 1.0, epsilon = 1e-12);
        // With drag the fall is slower, and the accelerometer reads the drag only.
        assert!(x.body.p_w.z > x_nodrag.body.p_w.z);
        let sf = quad0.specific_force_b(0.0, &x_nodrag, &u, &Environment::default());
        assert_relative_eq!(sf.norm(), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn hover_thrust_holds_equilibrium_and_accelerometer_reads_g() {
        let quad = Multirotor::new(params::crazyflie()).unwrap();
        let x0 = quad.hover_state(Vector3::new(0.0, 0.0, 1.0));
        let u = Actuation::Rotors(quad.hover_thrusts());
        let x = simulate(&quad, x0, u, Environment::default(), 1e-3, 10_000);
        assert!((x.body.p_w - x0.body.p_w).norm() < 1e-9, "drift {}", (x.body.p_w - x0.body.p_w).norm());
        assert!(x.body.w_b.norm() < 1e-9);
        let sf = quad.specific_force_b(0.0, &x, &u, &Environment::default());
        assert_relative_eq!(sf, Vector3::new(0.0, 0.0, GRAVITY), epsilon = 1e-9);
    }

    /// Angular momentum in the world frame `L = R J w` and energy `½ wᵀ J w` of a torque-free
    /// body are invariants. With RK4 (Munthe-Kaas) at h = 1 ms over 10 s, starting near the
    /// unstable intermediate axis of an asymmetric body, both drift by less than 1e-10 relative;
    /// semi-implicit Euler drifts by orders of magnitude more (the comparison is asserted).
    #[test]
    fn torque_free_body_conserves_momentum_and_energy() {
        let mut p = params::generic_1kg();
        p.inertia = Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.045));
        p.drag_quadratic = Vector3::zeros();
        let quad = Multirotor::new(p.clone()).unwrap();
        let mut x0 = quad.hover_state(Vector3::zeros());
        x0.body.w_b = Vector3::new(0.1, 3.0, 0.2);
        x0.body.q_wb = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let u = Actuation::ThrustTorque(ThrustTorqueCmd::default());
        let env = Environment { gravity: 0.0, ..Environment::default() };
        let l = |x: &MultirotorState| x.body.q_wb * (p.inertia * x.body.w_b);
        let e = |x: &MultirotorState| 0.5 * x.body.w_b.dot(&(p.inertia * x.body.w_b));
        let (l0, e0) = (l(&x0), e(&x0));
        let x_rk = simulate(&quad, x0, u, env, 1e-3, 10_000);
        let dl_rk = (l(&x_rk) - l0).norm() / l0.norm();
        let de_rk = (e(&x_rk) - e0).abs() / e0;
        println!("RK4 10 s @ 1 ms: momentum drift {dl_rk:.2e}, energy drift {de_rk:.2e}");
        assert!(dl_rk < 1e-10, "RK4 momentum drift {dl_rk:e}");
        assert!(de_rk < 1e-10, "RK4 energy drift {de_rk:e}");
        let mut x = x0;
        for i in 0..10_000 {
            x = semi_implicit_euler_step(i as f64 * 1e-3, &x, 1e-3, |t, s| quad.derivative(t, s, &u, &env));
        }
        let dl_se = (l(&x) - l0).norm() / l0.norm();
        println!("semi-implicit Euler 10 s @ 1 ms: momentum drift {dl_se:.2e}");
        assert!(dl_se > 100.0 * dl_rk, "semi-implicit Euler {dl_se:e} vs RK4 {dl_rk:e}");
    }

    #[test]
    fn motor_lag_is_first_order_and_saturates() {
        let quad = Multirotor::new(params::crazyflie()).unwrap();
        let p = quad.params().clone();
        let mut x0 = quad.hover_state(Vector3::zeros());
        x0.rotor_speeds = [0.0; MAX_ROTORS];
        let w_cmd = 2000.0;
        let mut cmd = RotorThrusts::zeros(4);
        cmd.as_mut_slice().fill(p.k_thrust * w_cmd * w_cmd);
        let env = Environment { gravity: 0.0, ..Environment::default() };
        let n = (p.motor_tau / 1e-4).round() as usize;
        let x = simulate(&quad, x0, Actuation::Rotors(cmd), env, 1e-4, n);
        assert_relative_eq!(x.rotor_speeds[0], w_cmd * (1.0 - (-1.0f64).exp()), max_relative = 1e-6);
        // Saturation: asking for 10× the max thrust gives ω_max.
        cmd.as_mut_slice().fill(10.0 * p.max_rotor_thrust());
        let x = simulate(&quad, x0, Actuation::Rotors(cmd), env, 1e-3, 2000);
        assert_relative_eq!(x.rotor_speeds[2], p.rotor_speed_max, max_relative = 1e-9);
    }

    #[test]
    fn drag_and_external_wrench_act_as_modelled() {
        // Hovering in a steady wind: the drag force is D |v_w| v_w along the wind.
        let quad = Multirotor::new(params::generic_1kg()).unwrap();
        let x0 = quad.hover_state(Vector3::zeros());
        let wind = Vector3::new(5.0, 0.0, 0.0);
        let env = Environment { wind_w: wind, ..Environment::default() };
        let u = Actuation::Rotors(quad.hover_thrusts());
        let d = quad.derivative(0.0, &x0, &u, &env);
        assert_relative_eq!(d[3], 0.0245 * 25.0 / 1.0, epsilon = 1e-12);
        // A pure external force accelerates the centre of mass by F/m, a torque spins it up.
        let env = Environment {
            ext: Wrench { force: Vector3::new(0.0, 2.0, 0.0), torque: Vector3::new(0.0, 0.0, 0.3) },
            ..Environment::default()
        };
        let d = quad.derivative(0.0, &x0, &u, &env);
        assert_relative_eq!(d[4], 2.0, epsilon = 1e-12);
        assert_relative_eq!(d[11], 0.3 / 0.03, epsilon = 1e-12);
    }

    /// The fused vector field (one pass over the rotors, drag terms only when present) against
    /// the separate, per-rotor functions, for 4, 6 and 8 rotors, with and without motor lag, with
    /// every drag term, and ideal actuation; a command list shorter than the layout takes the
    /// fallback through the separate functions (checked here to reach it).
    #[test]
    fn fused_loads_agree_with_their_parts() {
        let mut cases = Vec::new();
        for (n, lag) in [(4, 0.05), (6, 0.02), (8, 0.0), (4, 0.0)] {
            let mut p = params::crazyflie();
            p.rotors = n;
            p.motor_tau = lag;
            p.drag_linear = Vector3::new(0.01, 0.02, 0.03);
            p.drag_quadratic = Vector3::new(0.001, 0.002, 0.004);
            p.rotor_drag = Vector3::new(9e-7, 1.1e-6, 7e-7);
            cases.push(p);
        }
        let env = Environment {
            wind_w: Vector3::new(1.0, -2.0, 0.5),
            ext: Wrench { force: Vector3::new(0.1, 0.0, -0.2), torque: Vector3::new(0.0, 1e-3, 0.0) },
            ..Environment::default()
        };
        for p in cases {
            let quad = Multirotor::new(p.clone()).unwrap();
            let n = quad.layout().len();
            let mut x = quad.hover_state(Vector3::new(0.0, 0.0, 1.0));
            x.body.v_w = Vector3::new(2.0, -1.0, 0.3);
            x.body.w_b = Vector3::new(0.7, -1.3, 2.1);
            x.body.q_wb = UnitQuaternion::from_euler_angles(0.2, -0.3, 0.9);
            for (i, w) in x.rotor_speeds[..n].iter_mut().enumerate() {
                *w = 1500.0 + 100.0 * i as f64;
            }
            let f: Vec<f64> = (0..n).map(|i| 0.1 + 0.02 * i as f64).collect();
            for u in [
                Actuation::Rotors(RotorThrusts::from_slice(&f).unwrap()),
                Actuation::Rotors(RotorThrusts::from_slice(&f[..3]).unwrap()),
                Actuation::ThrustTorque(ThrustTorqueCmd {
                    thrust: 0.3,
                    torque_b: Vector3::new(1e-3, 0.0, -2e-3),
                }),
            ] {
                let (fw, tau, rates) = quad.loads_and_rates(&x, &u, &env);
                let (fw0, tau0) = quad.loads(&x, &u, &env);
                assert_relative_eq!(fw, fw0, max_relative = 1e-13, epsilon = 1e-15);
                assert_relative_eq!(tau, tau0, max_relative = 1e-12, epsilon = 1e-15);
                assert_eq!(rates, quad.rotor_rates(&x, &u), "{n} rotors, lag {}", p.motor_tau);
            }
        }
    }

    #[test]
    fn rotor_drag_opposes_airspeed_and_damps_roll() {
        let quad = Multirotor::new(params::crazyflie()).unwrap();
        let p = quad.params().clone();
        let mut x = quad.hover_state(Vector3::zeros());
        let w0 = x.rotor_speeds[0];
        x.body.v_w = Vector3::new(1.0, 0.0, 0.0);
        let u = Actuation::Rotors(quad.hover_thrusts());
        let env = Environment::default();
        let d = quad.derivative(0.0, &x, &u, &env);
        // Four rotors at ω0: a = −4 ω0 k_d v / m along x.
        assert_relative_eq!(d[3], -4.0 * w0 * p.rotor_drag.x / p.mass, max_relative = 1e-12);
        // A roll rate meets a restoring moment −ω0 k_z Σ y_i² p (induced inflow).
        let mut x = quad.hover_state(Vector3::zeros());
        x.body.w_b = Vector3::new(2.0, 0.0, 0.0);
        let (_, m) = quad.rotor_drag_b(&x, &u, &Vector3::zeros());
        let _ = &env;
        let sum_y2: f64 = quad.layout().positions_b().iter().map(|r| r.y * r.y).sum();
        assert_relative_eq!(m.x, -w0 * p.rotor_drag.z * sum_y2 * 2.0, max_relative = 1e-12);
        // Ideal actuation bypasses the rotors, and their drag.
        let (f, _) =
            quad.rotor_drag_b(&x, &Actuation::ThrustTorque(ThrustTorqueCmd::default()), &Vector3::zeros());
        assert_eq!(f, Vector3::zeros());
    }
}
