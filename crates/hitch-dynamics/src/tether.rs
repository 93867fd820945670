//! A multirotor tethered to an independently moving platform through a passive winch
//! (Tognon & Franchi, IFAC 2017, "the paper"; frames, `d_C(φ, δ)` and the link force in
//! [`hitch_core::tether`]).
//!
//! The vehicle is a [`Multirotor`] (rotors, motor lag, drag, external wrench as usual); its
//! centre of mass is held by a taut, massless link of length `l` that leaves a winch at the
//! platform frame's origin `O_C` in the direction `d_C(φ, δ)`. The winch (inertia `J_W`, drum
//! radius `r_W`) applies the constant torque `τ_W`. The state is `q = [l, φ, δ]`, `q̇`, the
//! vehicle's attitude and body rate, its rotor speeds, an optional first-order lag on an ideal
//! thrust-and-torque command, and the time (the platform's motion is an exogenous function of
//! time, so the plant carries its clock to give the vehicle's world position).
//!
//! ## The equations of motion (the paper's eq. 3, which it omits "for space limitation")
//!
//! Write `s = l d_C` for the vehicle's position in `F_C`, `J_q = ∂s/∂q = [d, l d_φ, l d_δ]` with
//!
//! ```text
//! d    = [cδ cφ, −sδ, cδ sφ]     d_φ  = [−cδ sφ, 0, cδ cφ]     d_δ  = [−sδ cφ, −cδ, −sδ sφ]
//! d_φφ = [−cδ cφ, 0, −cδ sφ]     d_φδ = [sδ sφ, 0, −sδ cφ]     d_δδ = −d
//! ```
//!
//! (`cδ = cos δ`, …). The columns of `J_q` are orthogonal with norms `1, l cδ, l`. The vehicle's
//! world position and velocity are `p_R = p_C + R_C s` and `ṗ_R = ṗ_C + R_C (ω_C × s + J_q q̇)`.
//! The kinetic energy of the vehicle and the winch is `𝒯 = ½ m |ṗ_R|² + ½ J̄_W l̇²` (the drum turns
//! at `l̇ / r_W`); gravity's potential is `𝒱 = m g e₃ᵀ p_R`; the winch torque does the virtual
//! work `τ_W δϑ_W = τ̄_W δl`, and the forces `F` on the vehicle other than gravity and the link
//! (thrust `T R_R e₃`, drag, external force) do `Fᵀ R_C J_q δq`. The link's tension is a
//! constraint force of this taut-link model and does no work. Since `∂ṗ_R/∂q̇ = R_C J_q` and
//! `d/dt ∂𝒯/∂q̇ − ∂𝒯/∂q = m J_qᵀ R_Cᵀ p̈_R + J̄_W l̈ e₁` (the identity for a particle whose position
//! is a function of `q` and `t`), Lagrange's equations are `m J_qᵀ R_Cᵀ (p̈_R + g e₃) + J̄_W l̈ e₁
//! − τ̄_W e₁ = J_qᵀ R_Cᵀ F`. Expanding `p̈_R = p̈_C + R_C (ω̇_C × s + ω_C × (ω_C × s) + 2 ω_C × J_q q̇
//! + J̇_q q̇ + J_q q̈)` gives the paper's form
//!
//! ```text
//! M q̈ + c + g + n + w = Q u
//! M = m J_qᵀ J_q + J̄_W e₁e₁ᵀ = diag(m + J̄_W, m l² cos²δ, m l²)
//! c = m J_qᵀ (J̇_q q̇ + 2 ω_C × J_q q̇ + ω_C × (ω_C × s))           Coriolis and centrifugal
//!     J̇_q q̇ = 2 l̇ (d_φ φ̇ + d_δ δ̇) + l (d_φφ φ̇² + 2 d_φδ φ̇ δ̇ + d_δδ δ̇²)
//! g = m g J_qᵀ R_Cᵀ e₃                                             gravity
//! n = m J_qᵀ (R_Cᵀ p̈_C + ω̇_C × s)                                  the platform's acceleration
//! w = −τ̄_W e₁                                                       the winch torque
//! Q u = J_qᵀ R_Cᵀ F,  F = T R_R e₃ (+ drag, external force)          generalized forces
//! ```
//!
//! and the link force is `f_L = J̄_W l̈ − τ̄_W` (paper eq. 4). The vehicle's attitude follows
//! `Ṙ_R = R_R [ω_R]×`, `J_R ω̇_R = τ − ω_R × J_R ω_R` (paper eqs. 1–2; the link is attached at the
//! centre of mass, so it exerts no moment). The test
//! `lagrangian_model_agrees_with_an_independent_newton_euler_model` integrates a Cartesian
//! model of the same system (a free particle with the link force solved from the constraint
//! `|p_R − p_C| = l` and the winch's balance) and finds the same motion.
//!
//! ## What is reported
//!
//! - `M` is singular at `l = 0` and `cos δ = 0`: [`TetherParams::min_length`] and
//!   [`TetherParams::max_azimuth`] bound the region in which the plant reports
//!   `tether_singularity` (once per approach); the inertia entries are floored there so the state
//!   stays finite. [`TetheredVehicle::check_state`] refuses a start with `l ≤ 0` or `|δ| ≥ π/2`.
//! - A link that would go slack (`f_L ≤ 0`, which the taut model cannot represent) is reported
//!   as `link_slack` with the force (`force_N`), and `link_taut` when it pulls again.
//!
//! ## Four at a time
//!
//! [`TetherBatch`] is the field and the RK4 step of four tethered plants in vector lanes
//! ([`hitch_core::lanes::BatchPlant`]), bit for bit each plant alone: campaigns fly tethered
//! runs four at a time with it.

use crate::multirotor::{Multirotor, MultirotorState};
use hitch_core::command::MAX_ROTORS;
use hitch_core::manifold::Manifold;
use hitch_core::tether::{
    LinkCoordinates, PlatformFeed, PlatformMotion, PlatformState, TetherCoordinates, TetherModel,
};
use hitch_core::{
    Actuation, DescribeVehicle, Environment, ParamError, Plant, PlantEvent, Provides, RigidBodyState,
    ThrustTorqueCmd, VehicleDescription, Wrench, so3,
};
use nalgebra::{SVector, UnitQuaternion, Vector3, Vector4};
use std::cell::{Ref, RefCell};
use std::sync::Arc;

/// Size of the tethered plant's tangent: time, `q`, `q̇`, attitude, body rate, rotor speeds and the
/// lagged thrust and torque.
pub const TETHER_TANGENT: usize = 1 + 3 + 3 + 3 + 3 + MAX_ROTORS + 4;

/// Tangent of [`TetherState`]: `[ṫ = 1, q̇, q̈, ω_R, ω̇_R, rotor-speed rates, lag rates]`.
pub type TetherTangent = SVector<f64, TETHER_TANGENT>;

const I_T: usize = 0;
const I_Q: usize = 1;
const I_QD: usize = 4;
const I_TH: usize = 7;
const I_W: usize = 10;
const I_ROT: usize = 13;
const I_LAG: usize = 13 + MAX_ROTORS;

/// Flags of the conditions the plant has reported, so each is reported once per occurrence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TetherFlags {
    /// The link force was last seen at or below zero.
    pub slack: bool,
    /// The state was last seen near a singularity of the parametrisation.
    pub near_singularity: bool,
}

/// State of a tethered vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherState {
    /// Time (s): the platform's motion is evaluated at it.
    pub t: f64,
    /// `[l (m), φ (rad), δ (rad)]`.
    pub q: Vector3<f64>,
    /// `q̇`.
    pub q_dot: Vector3<f64>,
    /// Vehicle attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
    /// Vehicle body rate (rad/s).
    pub w_b: Vector3<f64>,
    /// Rotor speeds (rad/s).
    pub rotor_speeds: [f64; MAX_ROTORS],
    /// Thrust (N) and torque (N·m) after the first-order lag on ideal commands
    /// ([`TetherParams::wrench_lag`]); unused without it.
    pub wrench: Vector4<f64>,
    /// Conditions reported.
    pub flags: TetherFlags,
}

impl Manifold for TetherState {
    type Tangent = TetherTangent;
    #[inline]
    fn retract(&self, d: &TetherTangent) -> Self {
        let v3 = |i: usize| Vector3::new(d[i], d[i + 1], d[i + 2]);
        let mut rotor_speeds = self.rotor_speeds;
        for (i, w) in rotor_speeds.iter_mut().enumerate() {
            *w += d[I_ROT + i];
        }
        Self {
            t: self.t + d[I_T],
            q: self.q + v3(I_Q),
            q_dot: self.q_dot + v3(I_QD),
            q_wb: so3::compose(&self.q_wb, &v3(I_TH)),
            w_b: self.w_b + v3(I_W),
            rotor_speeds,
            wrench: self.wrench + d.fixed_rows::<4>(I_LAG),
            flags: self.flags,
        }
    }
    #[inline]
    fn dexp_inv(&self, delta: &TetherTangent, v: &TetherTangent) -> TetherTangent {
        let th = Vector3::new(delta[I_TH], delta[I_TH + 1], delta[I_TH + 2]);
        let w = Vector3::new(v[I_TH], v[I_TH + 1], v[I_TH + 2]);
        let mut out = *v;
        out.fixed_rows_mut::<3>(I_TH).copy_from(&so3::right_jacobian_inv_mul(&th, &w));
        out
    }
    fn is_finite(&self) -> bool {
        // `f64::is_finite` of every component (the exponent short of all ones), without a
        // branch per component: the harness asks after every step.
        const EXP: u64 = 0x7ff0_0000_0000_0000;
        std::iter::once(&self.t)
            .chain(self.q.iter())
            .chain(self.q_dot.iter())
            .chain(self.w_b.iter())
            .chain(self.q_wb.coords.iter())
            .chain(self.rotor_speeds.iter())
            .chain(self.wrench.iter())
            .fold(true, |ok, v| ok & (v.to_bits() & EXP != EXP))
    }
}

/// The winch and link parameters of a [`TetheredVehicle`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherParams {
    /// Winch inertia `J_W` (kg·m²).
    pub winch_inertia: f64,
    /// Winch drum radius `r_W` (m).
    pub winch_radius: f64,
    /// Winch torque `τ_W` (N·m); negative pulls the link in.
    pub winch_torque: f64,
    /// Time constant of a first-order lag on ideal thrust-and-torque commands (s; 0: none). The
    /// paper's case d uses 0.2 s. Rotor commands go through the vehicle's motor model instead.
    pub wrench_lag: f64,
    /// Below this length the plant reports `tether_singularity` (m).
    pub min_length: f64,
    /// Beyond this `|δ|` the plant reports `tether_singularity` (rad, < π/2).
    pub max_azimuth: f64,
}

impl TetherParams {
    /// The paper's winch (Sec. 5): `J_W = 0.15 kg·m²`, `r_W = 0.2 m`, `τ_W = −1 N·m` (a steady
    /// link force of 5 N); no lag; singularity warnings below 5 cm and beyond 80° of azimuth
    /// (our choice).
    pub fn paper() -> Self {
        Self {
            winch_inertia: 0.15,
            winch_radius: 0.2,
            winch_torque: -1.0,
            wrench_lag: 0.0,
            min_length: 0.05,
            max_azimuth: 80f64.to_radians(),
        }
    }

    /// Check every field; errors name it, its value and the valid range.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, v, unit) in [
            ("winch_inertia", self.winch_inertia, "kg m^2"),
            ("winch_radius", self.winch_radius, "m"),
            ("min_length", self.min_length, "m"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamError::new(name, v, format!("a finite number > 0 ({unit})")));
            }
        }
        if !self.winch_torque.is_finite() {
            return Err(ParamError::new("winch_torque", self.winch_torque, "a finite number (N m)"));
        }
        if !(self.wrench_lag.is_finite() && self.wrench_lag >= 0.0) {
            return Err(ParamError::new("wrench_lag", self.wrench_lag, "a finite number >= 0 (s)"));
        }
        if !(self.max_azimuth > 0.0 && self.max_azimuth < std::f64::consts::FRAC_PI_2) {
            return Err(ParamError::new("max_azimuth", self.max_azimuth, "in (0, pi/2) rad"));
        }
        Ok(())
    }
}

/// A multirotor tethered to a moving platform through a passive winch; see the module docs.
#[derive(Debug, Clone)]
pub struct TetheredVehicle {
    vehicle: Multirotor,
    params: TetherParams,
    platform: Arc<dyn PlatformMotion>,
    jbar: f64,
    taubar: f64,
    /// The platform's state at the last time asked for: a physics step asks for it at two
    /// distinct times (the RK4 stages at `t + h/2` and `t + h`, then the end state's geometry and
    /// the platform feed at `t + h`), and a platform's state can cost as much as the plant's own
    /// derivative. The same time gives the same state, so the cache changes no result.
    cache: RefCell<Option<(f64, PlatformState)>>,
    /// The link geometry at the last state asked for ([`Self::link_dynamics`]).
    geometry: RefCell<LinkGeometry>,
    /// What the last batched step computed at its start and end states
    /// ([`Self::link_acceleration`], [`Self::link_force`], the vehicle's pose).
    noted: RefCell<batch::Noted>,
}

impl TetheredVehicle {
    /// Validate and build.
    pub fn new(
        vehicle: Multirotor,
        params: TetherParams,
        platform: Arc<dyn PlatformMotion>,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        let jbar = params.winch_inertia / (params.winch_radius * params.winch_radius);
        let taubar = params.winch_torque / params.winch_radius;
        Ok(Self {
            vehicle,
            params,
            platform,
            jbar,
            taubar,
            cache: RefCell::new(None),
            geometry: RefCell::new(LinkGeometry::default()),
            noted: RefCell::new(batch::Noted::default()),
        })
    }

    /// The vehicle.
    pub fn vehicle_model(&self) -> &Multirotor {
        &self.vehicle
    }

    /// The winch and link parameters.
    pub fn params(&self) -> &TetherParams {
        &self.params
    }

    /// The platform's motion.
    pub fn platform(&self) -> &Arc<dyn PlatformMotion> {
        &self.platform
    }

    /// The platform's state at time `t` (cached for the last time asked).
    pub fn platform_state(&self, t: f64) -> PlatformState {
        *self.platform_at(t)
    }

    /// [`Self::platform_state`] without copying it out of the cache.
    fn platform_at(&self, t: f64) -> Ref<'_, PlatformState> {
        let hit = self.cache.borrow().as_ref().is_some_and(|(tc, _)| tc.to_bits() == t.to_bits());
        if !hit {
            *self.cache.borrow_mut() = Some((t, self.platform.state(t)));
        }
        Ref::map(self.cache.borrow(), |c| &c.as_ref().expect("filled above").1)
    }

    /// Keep `pf` as the platform's state at `t`, unless already kept: the state another plant
    /// on the same motion found at `t` (a batch's, `batch::TetherBatch`).
    fn keep_platform(&self, t: f64, pf: &PlatformState) {
        let mut c = self.cache.borrow_mut();
        if c.as_ref().is_none_or(|(tc, _)| tc.to_bits() != t.to_bits()) {
            *c = Some((t, *pf));
        }
    }

    /// The model the tether controller and flatness map use, with this plant's true values.
    pub fn model(&self, gravity: f64) -> TetherModel {
        let p = self.vehicle.params();
        TetherModel {
            mass: p.mass,
            inertia: p.inertia.diagonal(),
            winch_inertia: self.params.winch_inertia,
            winch_radius: self.params.winch_radius,
            winch_torque: self.params.winch_torque,
            gravity,
        }
    }

    /// A state at time 0 with link coordinates `q`, rates `q_dot`, the vehicle's attitude
    /// `q_wb` and body rate zero; rotors at the speed for `thrust` (N, shared equally) and the lag
    /// state at `thrust`.
    pub fn state(
        &self,
        q: Vector3<f64>,
        q_dot: Vector3<f64>,
        q_wb: UnitQuaternion<f64>,
        thrust: f64,
    ) -> TetherState {
        let n = self.vehicle.layout().len();
        let kf = self.vehicle.params().k_thrust;
        let w = (thrust.max(0.0) / (n as f64 * kf)).sqrt();
        let mut rotor_speeds = [0.0; MAX_ROTORS];
        rotor_speeds[..n].fill(w);
        TetherState {
            t: 0.0,
            q,
            q_dot,
            q_wb,
            w_b: Vector3::zeros(),
            rotor_speeds,
            wrench: Vector4::new(thrust, 0.0, 0.0, 0.0),
            flags: TetherFlags::default(),
        }
    }

    /// The state at time 0 holding `q` still on the platform with yaw `yaw`: the thrust that
    /// balances gravity and the steady link force on the platform's motion at time 0 (exact
    /// equilibrium on a platform at rest), the attitude that points the thrust along it.
    pub fn holding_state(&self, q: Vector3<f64>, yaw: f64, gravity: f64) -> TetherState {
        let pf = self.platform_state(0.0);
        let model = self.model(gravity);
        let tj = hitch_core::tether::thrust_vector(
            &model,
            &hitch_core::jet::Jet::constant(q),
            &pf.position_jet(),
            &pf.rotation_jet(),
        );
        let f = tj.thrust.value();
        let q_wb = hitch_core::tether::thrust_attitude(&f, yaw).unwrap_or_default();
        self.state(q, Vector3::zeros(), q_wb, f.norm())
    }

    /// The vehicle's rigid-body state at `x` (world position and velocity from the link): from
    /// the last batched step when `x` is the state it ended at (its lanes computed them
    /// operation for operation as the geometry does), else from the geometry.
    fn body(&self, x: &TetherState) -> RigidBodyState {
        let key = LinkGeometry::key_of(x);
        if let Some((_, p_w, v_w)) = self.noted.borrow().body.iter().flatten().find(|b| b.0 == key) {
            return RigidBodyState { p_w: *p_w, v_w: *v_w, q_wb: x.q_wb, w_b: x.w_b };
        }
        let g = self.geometry(x);
        RigidBodyState { p_w: g.p_w, v_w: g.v_w, q_wb: x.q_wb, w_b: x.w_b }
    }

    /// The actuation the vehicle sees: rotor commands as given, ideal commands through the lag.
    fn effective(&self, x: &TetherState, u: &Actuation) -> Actuation {
        match (u, self.params.wrench_lag > 0.0) {
            (Actuation::ThrustTorque(_), true) => Actuation::ThrustTorque(ThrustTorqueCmd {
                thrust: x.wrench[0],
                torque_b: Vector3::new(x.wrench[1], x.wrench[2], x.wrench[3]),
            }),
            _ => *u,
        }
    }

    /// The part of the link dynamics that depends on `(t, q, q̇)` alone: the link's
    /// trigonometry and Jacobian, the platform's terms, the vehicle's world position and
    /// velocity. A physics step asks for it at the same state up to four times (the slack check
    /// and the probes at the end of a step, the next step's first integrator stage, the vehicle's
    /// view), so the last one is kept; the same state gives the same geometry, so the cache
    /// changes no result.
    fn geometry(&self, x: &TetherState) -> Ref<'_, LinkGeometry> {
        let key = LinkGeometry::key_of(x);
        {
            let mut g = self.geometry.borrow_mut();
            if g.key != Some(key) {
                self.fill_geometry(x, key, &mut g);
            }
        }
        self.geometry.borrow()
    }

    /// Compute the geometry at `x` into `g` (in place: it is a few hundred bytes).
    fn fill_geometry(&self, x: &TetherState, key: [u64; 7], g: &mut LinkGeometry) {
        let pf = self.platform_at(x.t);
        let m = self.vehicle.params().mass;
        let (l, phi, delta) = (x.q.x, x.q.y, x.q.z);
        let (ld, phid, deltad) = (x.q_dot.x, x.q_dot.y, x.q_dot.z);
        // The sine and cosine the batch computes in lanes (hitch_core::lanes::Real::sin_cos).
        let ((sp, cp), (sd, cd)) = hitch_core::lanes::sin_cos2(phi, delta);
        let d = Vector3::new(cd * cp, -sd, cd * sp);
        let d_phi = Vector3::new(-cd * sp, 0.0, cd * cp);
        let d_delta = Vector3::new(-sd * cp, -cd, -sd * sp);
        let d_pp = Vector3::new(-cd * cp, 0.0, -cd * sp);
        let d_pd = Vector3::new(sd * sp, 0.0, -sd * cp);
        let d_dd = -d;
        let jq = nalgebra::Matrix3::from_columns(&[d, d_phi * l, d_delta * l]);
        let s = d * l;
        let s_dot = jq * x.q_dot;
        let r_c = pf.q_wc.to_rotation_matrix();
        let jdot_qdot = (d_phi * phid + d_delta * deltad) * (2.0 * ld)
            + (d_pp * (phid * phid) + d_pd * (2.0 * phid * deltad) + d_dd * (deltad * deltad)) * l;
        let (w_c, wd_c) = (pf.w_c[0], pf.w_c[1]);
        let jt = jq.transpose();
        let c = jt * (jdot_qdot + w_c.cross(&s_dot) * 2.0 + w_c.cross(&w_c.cross(&s))) * m;
        let up = jt * r_c.inverse_transform_vector(&Vector3::z());
        let n = jt * (r_c.inverse_transform_vector(&pf.p_w[2]) + wd_c.cross(&s)) * m;
        // M, with the entries that vanish at the singularities floored (never a division by 0).
        let floor = m * self.params.min_length * self.params.min_length * 1e-6;
        let mm = Vector3::new(m + self.jbar, (m * l * l * cd * cd).max(floor), (m * l * l).max(floor));
        let acc_c = wd_c.cross(&s) + w_c.cross(&w_c.cross(&s)) + w_c.cross(&s_dot) * 2.0 + jdot_qdot;
        g.key = Some(key);
        g.p_w = pf.p_w[0] + r_c * s;
        g.v_w = pf.p_w[1] + r_c * (pf.w_c[0].cross(&s) + s_dot);
        g.a_c = pf.p_w[2];
        g.jq = jq;
        g.r_c = r_c.into_inner();
        g.c = c;
        g.up = up;
        g.n = n;
        g.mm = mm;
        g.acc_c = acc_c;
    }

    /// `q̈`, the vehicle's force (world) and torque (body) and its rotor-speed rates at `x` under
    /// the actuation `ua` the vehicle sees, from the geometry `g` at `x`: what the vector field
    /// needs of [`Self::link_dynamics`].
    #[inline]
    fn accelerations(
        &self,
        g: &LinkGeometry,
        x: &TetherState,
        ua: &Actuation,
        env: &Environment,
    ) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, [f64; MAX_ROTORS]) {
        let m = self.vehicle.params().mass;
        let body = RigidBodyState { p_w: g.p_w, v_w: g.v_w, q_wb: x.q_wb, w_b: x.w_b };
        let mr = MultirotorState { body, rotor_speeds: x.rotor_speeds };
        let (f_w, tau_b, rates) = self.vehicle.loads_and_rates(&mr, ua, env);
        let gr = g.up * (m * env.gravity);
        let w = Vector3::new(-self.taubar, 0.0, 0.0);
        let qu = g.jq.tr_mul(&g.r_c.tr_mul(&f_w));
        let q_ddot = (qu - g.c - gr - g.n - w).component_div(&g.mm);
        (q_ddot, f_w, tau_b, rates)
    }

    /// `(l̈, f_L)` at `x` under `u` and `env`: [`Self::link_dynamics`]'s, taken from the last
    /// batched step ([`hitch_core::lanes::BatchPlant`]) when it evaluated the field at exactly
    /// these (its start, or its end state under its command; the same bits: a batched field is
    /// its plant's field bit for bit), else computed. What a per-step probe of the link and the
    /// slack check ask for without paying for the field again.
    pub fn link_acceleration(&self, x: &TetherState, u: &Actuation, env: &Environment) -> (f64, f64) {
        let hit = {
            let noted = self.noted.borrow();
            match (&noted.start, &noted.end) {
                (None, None) => None,
                (a, b) => batch::field_key(x, u, env)
                    .and_then(|key| [a, b].into_iter().flatten().find(|n| n.key == key))
                    .map(|n| n.l_ddot),
            }
        };
        let l_ddot = hit.unwrap_or_else(|| {
            let g = self.geometry(x);
            self.accelerations(&g, x, &self.effective(x, u), env).0.x
        });
        (l_ddot, self.jbar * l_ddot - self.taubar)
    }

    /// Keep what a batched step computed in lanes: `l̈` at its start and end, the vehicle's
    /// pose at its end (the pose at its start, the last step's end, kept beside it).
    fn note(&self, start: Option<batch::NotedAccel>, end: Option<batch::NotedAccel>, body: batch::NotedBody) {
        let mut n = self.noted.borrow_mut();
        let before = n.body[1];
        *n = batch::Noted { start, end, body: [before, Some(body)] };
    }

    /// `q̈`, the forces and the link force at `x`: the Lagrangian model of the module docs.
    pub fn link_dynamics(&self, x: &TetherState, u: &Actuation, env: &Environment) -> LinkDynamics {
        let g = self.geometry(x);
        let ua = self.effective(x, u);
        let (q_ddot, f_w, tau_b, _) = self.accelerations(&g, x, &ua, env);
        let link_force = self.jbar * q_ddot.x - self.taubar;
        // The vehicle's world acceleration, for the accelerometer.
        let a_w = g.a_c + g.r_c * (g.acc_c + g.jq * q_ddot);
        let body = RigidBodyState { p_w: g.p_w, v_w: g.v_w, q_wb: x.q_wb, w_b: x.w_b };
        LinkDynamics { q_ddot, link_force, force_w: f_w, torque_b: tau_b, accel_w: a_w, actuation: ua, body }
    }

    /// The link force `f_L = J̄_W l̈ − τ̄_W` at `x` under `u` (N); from the last batched step
    /// when it evaluated the field there ([`Self::link_acceleration`]).
    pub fn link_force(&self, x: &TetherState, u: &Actuation, env: &Environment) -> f64 {
        self.link_acceleration(x, u, env).1
    }
}

/// The part of the link dynamics that depends on the time, `q` and `q̇` alone (see
/// [`TetheredVehicle::link_dynamics`]).
#[derive(Debug, Clone, Copy, Default)]
struct LinkGeometry {
    /// The bits of `t`, `q`, `q̇` it was computed for (`None`: not computed yet).
    key: Option<[u64; 7]>,
    /// The vehicle's world position and velocity.
    p_w: Vector3<f64>,
    v_w: Vector3<f64>,
    /// The platform's acceleration `p̈_C` (world).
    a_c: Vector3<f64>,
    /// `J_q`.
    jq: nalgebra::Matrix3<f64>,
    /// `R_C`.
    r_c: nalgebra::Matrix3<f64>,
    /// The Coriolis and centrifugal term `c`.
    c: Vector3<f64>,
    /// `J_qᵀ R_Cᵀ e₃` (times `m g`: the gravity term).
    up: Vector3<f64>,
    /// The platform-acceleration term `n`.
    n: Vector3<f64>,
    /// `M`'s diagonal (floored at the singularities).
    mm: Vector3<f64>,
    /// The vehicle's acceleration in `F_C` less `J_q q̈`.
    acc_c: Vector3<f64>,
}

impl LinkGeometry {
    fn key_of(x: &TetherState) -> [u64; 7] {
        [
            x.t.to_bits(),
            x.q.x.to_bits(),
            x.q.y.to_bits(),
            x.q.z.to_bits(),
            x.q_dot.x.to_bits(),
            x.q_dot.y.to_bits(),
            x.q_dot.z.to_bits(),
        ]
    }
}

/// What [`TetheredVehicle::link_dynamics`] returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkDynamics {
    /// `q̈`.
    pub q_ddot: Vector3<f64>,
    /// The link force `f_L = J̄_W l̈ − τ̄_W` (N).
    pub link_force: f64,
    /// Non-gravitational, non-link force on the vehicle (N, world).
    pub force_w: Vector3<f64>,
    /// Torque on the vehicle (N·m, body).
    pub torque_b: Vector3<f64>,
    /// The vehicle's acceleration (m/s², world).
    pub accel_w: Vector3<f64>,
    /// The actuation the vehicle saw (after the lag).
    pub actuation: Actuation,
    /// The vehicle's rigid-body state.
    pub body: RigidBodyState,
}

impl Plant for TetheredVehicle {
    type State = TetherState;

    fn derivative(&self, _t: f64, x: &TetherState, u: &Actuation, env: &Environment) -> TetherTangent {
        // The rotor-speed rates come with the loads: rotor commands reach the vehicle as given
        // (the lag is on ideal commands only, whose rotor rates are zero).
        let (q_ddot, _, tau_b, rates) = self.accelerations(&self.geometry(x), x, &self.effective(x, u), env);
        let mut d = TetherTangent::zeros();
        d[I_T] = 1.0;
        d.fixed_rows_mut::<3>(I_Q).copy_from(&x.q_dot);
        d.fixed_rows_mut::<3>(I_QD).copy_from(&q_ddot);
        d.fixed_rows_mut::<3>(I_TH).copy_from(&x.w_b);
        d.fixed_rows_mut::<3>(I_W).copy_from(&self.vehicle.angular_acceleration(&x.w_b, &tau_b));
        for (i, r) in rates.iter().enumerate() {
            d[I_ROT + i] = *r;
        }
        if let (Actuation::ThrustTorque(c), true) = (u, self.params.wrench_lag > 0.0) {
            let cmd = Vector4::new(c.thrust, c.torque_b.x, c.torque_b.y, c.torque_b.z);
            d.fixed_rows_mut::<4>(I_LAG).copy_from(&((cmd - x.wrench) / self.params.wrench_lag));
        }
        d
    }

    fn vehicle(&self, x: &TetherState) -> RigidBodyState {
        self.body(x)
    }

    /// The link's pull: `f_L` (eq. 4) along the link, from the vehicle toward the winch; no
    /// torque (the link holds the centre of mass).
    fn attachment_wrench(
        &self,
        _t: f64,
        x: &TetherState,
        u: &Actuation,
        env: &Environment,
    ) -> Option<Wrench> {
        let winch = self.platform.state(x.t).p_w[0];
        let along = (self.body(x).p_w - winch).try_normalize(1e-12)?;
        Some(Wrench { force: -self.link_force(x, u, env) * along, torque: Vector3::zeros() })
    }

    fn specific_force_b(&self, _t: f64, x: &TetherState, u: &Actuation, env: &Environment) -> Vector3<f64> {
        let ld = self.link_dynamics(x, u, env);
        x.q_wb.inverse_transform_vector(&(ld.accel_w + Vector3::new(0.0, 0.0, env.gravity)))
    }

    fn handle_events(
        &self,
        t: f64,
        x: &mut TetherState,
        u: &Actuation,
        env: &Environment,
        events: &mut Vec<PlantEvent>,
    ) {
        let f = self.link_force(x, u, env);
        if f <= 0.0 && !x.flags.slack {
            x.flags.slack = true;
            events.push(
                PlantEvent::new(
                    "link_slack",
                    format!(
                        "the link force fell to {f:.3} N at t = {t:.3} s: the taut model no longer holds"
                    ),
                )
                .with("force_N", f),
            );
        } else if f > 0.0 && x.flags.slack {
            x.flags.slack = false;
            events.push(
                PlantEvent::new("link_taut", format!("the link pulls again ({f:.3} N)")).with("force_N", f),
            );
        }
        let near = x.q.x < self.params.min_length || x.q.z.abs() > self.params.max_azimuth;
        if near && !x.flags.near_singularity {
            x.flags.near_singularity = true;
            events.push(
                PlantEvent::new(
                    "tether_singularity",
                    format!(
                        "l = {:.3} m, δ = {:.1}°: near a singularity of the link parametrisation (l = 0 or |δ| = 90°)",
                        x.q.x,
                        x.q.z.to_degrees()
                    ),
                )
                .with("l_m", x.q.x)
                .with("delta_rad", x.q.z),
            );
        } else if !near {
            x.flags.near_singularity = false;
        }
    }

    fn check_state(&self, x: &TetherState) -> Result<(), ParamError> {
        if !x.is_finite() {
            return Err(ParamError::new("initial state", "not finite", "finite components"));
        }
        if x.q.x <= 0.0 {
            return Err(ParamError::new("initial link length l", x.q.x, "> 0 m (l = 0 is singular)"));
        }
        if x.q.z.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(ParamError::new(
                "initial azimuth delta",
                x.q.z,
                "|delta| < pi/2 rad (the parametrisation is singular at +-pi/2)",
            ));
        }
        Ok(())
    }
}

impl DescribeVehicle for TetheredVehicle {
    fn description(&self) -> VehicleDescription {
        self.vehicle.description()
    }
}

impl Provides<TetherCoordinates> for TetheredVehicle {
    fn signal(&self, _t: f64, x: &TetherState) -> LinkCoordinates {
        LinkCoordinates { q: x.q, q_dot: x.q_dot }
    }
}

impl Provides<PlatformFeed> for TetheredVehicle {
    fn signal(&self, _t: f64, x: &TetherState) -> PlatformState {
        self.platform_state(x.t)
    }
}

mod batch;
pub use batch::TetherBatch;

#[cfg(test)]
mod tests;
