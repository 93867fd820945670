//! Parallel position/force control of a multirotor with a passive contact tool (Mohammadi,
//! Bicego, Franchi, Barcelli & Prattichizzo, *Aerial Tele-Manipulation with Passive Tool via
//! Parallel Position/Force Control*, Applied Sciences 11, 8955, 2021, Sec. 3; "the paper").
//!
//! - [`PositionCascade`] is the paper's eq. (5): a gravity-compensated PD on position giving
//!   the thrust and the desired roll and pitch, the yaw commanded on its own, and a PID on the
//!   Euler angles giving the torque. It needs no plant signal: it flies any plant.
//! - [`ContactSwitch`] is the contact function with hysteresis of eq. (7).
//! - [`ParallelForceControl`] is eqs. (6) and (8)–(14): in free flight the master's position
//!   integrates into the end-effector's position command (eq. 8); in contact it is a force
//!   command (eq. 9) projected into the friction limits (eqs. 10–11,
//!   [`hitch_core::contact::FrictionLimits::project`]), tracked by a PI loop with a bounded
//!   integral (eq. 12) whose output moves the position command along `o` and `n` and the yaw
//!   (eq. 14), all fed to the cascade as `p_d = p_p + p_f − R d`, `ψ_d = ψ_p + ψ_f` (eq. 6).
//!
//! Two readings of the text, stated where they are implemented: eq. (14)'s `R^⊤ R_c^b` is read
//! as the map from `C` to the world, `R_c^w`; and the `t` output of the PI loop is a tangential
//! displacement of the tip (m, like the `o` and `n` outputs) turned into yaw by the tip's lever
//! about the vertical, `ψ_f = u_t / (t · (e_z × R d))`, so the three PI axes share units and
//! the sign follows from the geometry rather than from the paper's z-down frame.
//!
//! Where hitch departs from the text (each measured in `hitch_validation::contact`): eq. (6)'s
//! arm is taken, in contact, at the yaw the contact began with, so that the yaw of eq. (14)
//! swings the tip as its lever assumes; a pull (the operator releasing) asks for just past no
//! force rather than for the torque's normal force, so the release takes 1.2–1.5 s, not the
//! paper's sticky 7.6 s; and at the release the free-flight command restarts from the tip
//! ([`ReleaseAnchor::Tip`]; the paper's, [`ReleaseAnchor::ContactStart`], leaves it where the
//! contact began) with the force loop's integral drained ([`ReleaseIntegral::Drain`]; the
//! paper's eq. (12) integrates from 0 to t and is never reset, [`ReleaseIntegral::Keep`], so
//! its output goes on moving the command after the release, where the integral holds the push).
//! Measured on the 1 m cart push (`contact.movable_cart`): the tip anchor undocks with a 4.8 cm
//! error, the frozen anchor with a drained integral jumps back by the push (1.03 m), and the
//! paper's literal pair (frozen anchor, kept integral) by 4.2 cm: the kept integral carries the
//! push the frozen anchor lacks. The paper's 75 cm peak is credited in its text to a false
//! contact detection, which the equations alone do not produce.
//!
//! [`ParallelForceControl::stability_checks`] evaluates the paper's Routh–Hurwitz conditions
//! (34) for the `n` and `o` axes and (39) for `t`; [`master_stability`] the master side's (41).

use crate::wrench_observer::MomentumObserver;
use hitch_core::contact::{ContactMeasurement, ContactSignal, FrictionLimits, MasterCommand};
use hitch_core::error::{check_non_negative, check_positive, check_vec3};
use hitch_core::{
    Controller, Diagnostics, FlatReference, ParamError, RigidBodyState, Sampled, ThrustTorqueCmd,
};
use nalgebra::{Matrix3, Vector3};

/// The contact function of the paper's eq. (7): `u = 1` once the measured normal force is
/// positive after a sample above `ε`; `u = 0` once it is zero while the operator pulls away
/// (`f_{d,n} < −ε`); otherwise `u` holds. The hysteresis keeps a noisy force near zero from
/// switching the controller back and forth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSwitch {
    /// The threshold `ε` (N).
    pub epsilon: f64,
    /// Below this the measured normal force counts as zero (N): a force sensor's noise floor.
    pub zero_band: f64,
    u: bool,
    prev_fn: f64,
}

impl ContactSwitch {
    /// A switch with threshold `epsilon` and zero band `zero_band` (N), starting in free flight.
    pub fn new(epsilon: f64, zero_band: f64) -> Result<Self, ParamError> {
        check_positive("epsilon", epsilon)?;
        check_non_negative("zero_band", zero_band)?;
        Ok(Self { epsilon, zero_band, u: false, prev_fn: 0.0 })
    }

    /// Update with the measured normal force `f_n` and the commanded one `f_dn` (N); the new
    /// `u`.
    pub fn update(&mut self, f_n: f64, f_dn: f64) -> bool {
        let zero = f_n <= self.zero_band;
        if !zero && self.prev_fn > self.epsilon {
            self.u = true;
        } else if zero && f_dn < -self.epsilon {
            self.u = false;
        }
        self.prev_fn = f_n;
        self.u
    }

    /// The current output.
    pub fn in_contact(&self) -> bool {
        self.u
    }
}

/// Parameters of [`ParallelForceControl`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceControlParams {
    /// `K_p^f`: master position to end-effector velocity in free flight (1/s; world from the
    /// device's frame).
    pub k_position: Matrix3<f64>,
    /// `K_f^f`: master position to force command in contact (N/m): the device's axes are the
    /// world's (the operator faces the scene), and in contact its displacement is read in `C`
    /// (`f*_d = K_f^f Cᵀ x_m`), so pushing the handle towards the surface asks for `f_n`.
    pub k_force: Matrix3<f64>,
    /// PI proportional gains `K_pf` on `[o, t, n]` (m/N).
    pub kpf: Vector3<f64>,
    /// PI integral gains `K_if` on `[o, t, n]` (m/(N·s)).
    pub kif: Vector3<f64>,
    /// Bound on each component of the force-error integral (N·s).
    pub integral_limit: f64,
    /// The contact switch's `ε` (N).
    pub epsilon: f64,
    /// The force sensor's noise floor for the switch (N).
    pub zero_band: f64,
    /// The controller's friction model for the projection.
    pub friction: FrictionLimits,
    /// The tool arm `d` (m, body frame).
    pub d: Vector3<f64>,
    /// Largest force command (N): commands beyond are scaled down to it.
    pub max_force: f64,
    /// Where the free-flight command restarts at a release.
    pub release_anchor: ReleaseAnchor,
    /// What the force loop's integral does at a release.
    pub release_integral: ReleaseIntegral,
}

/// What eq. (12)'s integral does when a contact ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReleaseIntegral {
    /// Emptied (hitch's): out of contact the force loop is idle and adds nothing to the
    /// command, so no push outlives the contact (the paper's Sec. 5.3 "sticky effect").
    #[default]
    Drain,
    /// Kept, as eq. (12)'s `∫_0^t` has it (the paper's): in free flight `f = f_d = 0`, the
    /// integral stands still and its output `−K_if ∫f̃` keeps moving the position command
    /// (eqs. 6, 14); the detachment then depends on "the time it takes to deplete the integral
    /// term" (Sec. 5.3).
    Keep,
}

/// Where the free-flight command `p_p` restarts when a contact ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReleaseAnchor {
    /// At the tip (hitch's; see [`ParallelForceControl`]'s update): after pushing a movable
    /// object the vehicle stays where the object left it.
    #[default]
    Tip,
    /// Where the contact began, as eq. (8)'s integral has it frozen in contact (the paper's):
    /// after pushing a cart 1 m, with the force loop's integral drained
    /// ([`ReleaseIntegral::Drain`]), the command jumps back by the push; with it kept
    /// ([`ReleaseIntegral::Keep`], the paper's) the integral carries the push instead.
    ContactStart,
}

impl ForceControlParams {
    /// Check the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, m) in [("k_position", &self.k_position), ("k_force", &self.k_force)] {
            if !m.iter().all(|v| v.is_finite()) {
                return Err(ParamError::new(name, "not finite", "finite entries"));
            }
        }
        for (name, v) in [("kpf", &self.kpf), ("kif", &self.kif)] {
            for (i, k) in v.iter().enumerate() {
                check_non_negative(&format!("{name}[{i}]"), *k)?;
            }
        }
        check_non_negative("integral_limit", self.integral_limit)?;
        check_positive("epsilon", self.epsilon)?;
        check_non_negative("zero_band", self.zero_band)?;
        self.friction.validate().map_err(|e| e.within("friction"))?;
        check_vec3("d", &self.d, false)?;
        check_positive("max_force", self.max_force)?;
        Ok(())
    }
}

/// One of the paper's stability conditions, evaluated: `lhs > rhs` must hold.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityCheck {
    /// Which condition (`"eq. (34), n axis"`).
    pub name: &'static str,
    /// Its left side.
    pub lhs: f64,
    /// Its right side.
    pub rhs: f64,
}

impl StabilityCheck {
    /// Whether it holds.
    pub fn holds(&self) -> bool {
        self.lhs > self.rhs
    }
}

/// The controller's model of the tool for the stability checks: the springs along `C`'s axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolModel {
    /// `[k_to, k_tt, k_tn]` (N/m).
    pub stiffness: Vector3<f64>,
}

/// The parallel position/force controller; see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct ParallelForceControl {
    /// The inner position controller.
    pub cascade: PositionCascade,
    /// Parameters.
    pub params: ForceControlParams,
    switch: ContactSwitch,
    observer: Option<MomentumObserver>,
    p_p: Option<Vector3<f64>>,
    frame: Option<Matrix3<f64>>,
    /// The yaw when the contact began (eq. 6's arm is taken at it in contact).
    yaw0: Option<f64>,
    integral: Vector3<f64>,
    last_t: Option<f64>,
    out: ForceLoopState,
}

/// What the force loop did at its last update (for logs and probes).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceLoopState {
    /// The contact function's output `u`.
    pub in_contact: bool,
    /// The operator's force command `f*_d` (in `C`, N).
    pub force_cmd_raw: Vector3<f64>,
    /// The command after the projection, `f_d` (in `C`, N).
    pub force_cmd: Vector3<f64>,
    /// Whether the projection changed the command.
    pub projected: bool,
    /// The contact torque the projection reserved normal force for (in `C`, N·m).
    pub torque: Vector3<f64>,
    /// The force error `f − f_d` (in `C`, N).
    pub force_err: Vector3<f64>,
    /// `p_f` (m, world).
    pub p_f: Vector3<f64>,
    /// `ψ_f` (rad).
    pub yaw_f: f64,
    /// `p_p`, the end-effector's free-flight command (m, world).
    pub p_p: Vector3<f64>,
    /// The position command `p_d` to the cascade (m, world).
    pub p_d: Vector3<f64>,
}

impl ParallelForceControl {
    /// Build and validate.
    pub fn new(cascade: PositionCascade, params: ForceControlParams) -> Result<Self, ParamError> {
        params.validate()?;
        let switch = ContactSwitch::new(params.epsilon, params.zero_band)?;
        Ok(Self {
            cascade,
            params,
            switch,
            observer: None,
            p_p: None,
            frame: None,
            yaw0: None,
            integral: Vector3::zeros(),
            last_t: None,
            out: ForceLoopState::default(),
        })
    }

    /// Close the force loop on `observer`'s estimate of the contact force instead of the force
    /// sensor's: the force on the object is minus the external force the observer sees on the
    /// vehicle, read in `C` (the contact signal then gives only the frame, as the geometry of a
    /// known surface would); the torque is taken as zero.
    pub fn with_observer(mut self, observer: MomentumObserver) -> Self {
        self.observer = Some(observer);
        self
    }

    /// The observer's last estimate of the force on the object (N, world), when one runs.
    pub fn observed_force(&self) -> Option<Vector3<f64>> {
        self.observer.as_ref().map(|o| -o.estimate().0)
    }

    /// The force loop's last state.
    pub fn state(&self) -> &ForceLoopState {
        &self.out
    }

    /// The paper's eq. (34) for the `n` and `o` axes and eq. (39) for `t` with this
    /// controller's gains, the vehicle model and `tool` (the absorber's damping is left out, as
    /// in the paper). The position gains enter as forces per unit error (`k_P = m k_p`, `k_D =
    /// m k_d`, the paper's units); the `t` axis's force per yaw angle is `k_o = k_tt |d_n|` for
    /// the arm's reach `d_n` along the normal `n_w` (world, pointing into the surface), and the
    /// yaw loop's `K_D` with `m_33 = J_zz`, `c_33 = 0` near hover.
    pub fn stability_checks(&self, tool: &ToolModel, n_w: &Vector3<f64>) -> Vec<StabilityCheck> {
        let g = &self.cascade.gains;
        let m = self.cascade.model.mass;
        let p = &self.params;
        // The world axis the normal mostly lies along picks the position gains.
        let axis = n_w.iamax();
        let (kp_n, kd_n) = (m * g.kp[axis], m * g.kd[axis]);
        let up = if axis == 2 { 0 } else { 2 };
        let (kp_o, kd_o) = (m * g.kp[up], m * g.kd[up]);
        let eq34 = |name, kpf: f64, kif: f64, kp: f64, kd: f64, kt: f64| StabilityCheck {
            name,
            lhs: kpf + 1.0 / kp + 1.0 / kt,
            rhs: m / kd * kif,
        };
        let d_n = n_w.normalize().dot(&p.d).abs().max(1e-9);
        let k_o = tool.stiffness.y * d_n;
        let jzz = self.cascade.model.inertia[(2, 2)];
        // In the paper's units the t loop's gains are per yaw angle: K_pf / k_ψ with k_ψ ≈ d_n.
        let (kpf_t, kif_t) = (p.kpf.y / d_n, p.kif.y / d_n);
        vec![
            eq34("eq. (34), n axis", p.kpf.z, p.kif.z, kp_n, kd_n, tool.stiffness.z),
            eq34("eq. (34), o axis", p.kpf.x, p.kif.x, kp_o, kd_o, tool.stiffness.x),
            StabilityCheck {
                name: "eq. (39), t axis",
                lhs: kpf_t + 1.0 / k_o,
                rhs: jzz / g.att_kd.z * kif_t,
            },
        ]
    }
}

impl Controller for ParallelForceControl {
    type Reference = MasterCommand;
    type Aux = ContactSignal;
    type Output = ThrustTorqueCmd;

    fn update(
        &mut self,
        t: f64,
        x: &RigidBodyState,
        aux: &Option<Sampled<ContactMeasurement>>,
        r: &MasterCommand,
    ) -> ThrustTorqueCmd {
        // Before the force sensor's first sample: free flight.
        let mut c = aux.map(|s| s.value).unwrap_or_default();
        if let Some(obs) = self.observer.as_mut() {
            // The force from the observer, in the frame of the surface (the current contact's,
            // else the last one's).
            let (f_ext, _) = obs.observe(t, x);
            let frame = if c.in_contact { c.frame } else { self.frame.unwrap_or(c.frame) };
            c.force_c = frame.tr_mul(&(-f_ext));
            c.torque_c = Vector3::zeros();
            c.frame = frame;
        }
        let p = self.params;
        let dt = self.last_t.map_or(0.0, |t0| (t - t0).max(0.0));
        self.last_t = Some(t);
        let rot = x.q_wb.to_rotation_matrix();
        let arm = rot * p.d;
        let tip = x.p_w + arm;
        let p_p = *self.p_p.get_or_insert(tip);
        // The contact frame: the measured one in contact, else the last one seen (a release is
        // judged in the frame of the contact being left).
        if c.in_contact {
            self.frame = Some(c.frame);
        }
        let frame = self.frame.unwrap_or(c.frame);
        // Eq. (9), the master's displacement read in C (and, for the switch, the command the
        // operator would give in contact).
        let mut f_star = p.k_force * frame.tr_mul(&r.x_m);
        if f_star.norm() > p.max_force {
            f_star *= p.max_force / f_star.norm();
        }
        let was_in_contact = self.switch.in_contact();
        let u = self.switch.update(c.force_c.z, f_star.z);
        // Eq. (8): the free-flight command integrates the master's position. Its integral is
        // frozen in contact, at where the contact began; after pushing a movable object that
        // is far behind the tip, so at the release the command starts again from the tip (the
        // paper's 75 cm undocking error, Sec. 5.2.2, came from the frozen command): from the
        // tip along the surface, and along the normal from the tip the force loop was
        // commanding if that is off the surface (the release follows a pull the loop tracks by
        // backing the command off; a command put back on the surface flew the tool into it
        // again; one left where the loop pushed along the surface, 12 cm up for 0.5 N, jumped).
        let p_p = if was_in_contact && !u && p.release_anchor == ReleaseAnchor::Tip {
            let n = frame.column(2).into_owned();
            let back = (self.out.p_p + self.out.p_f - tip).dot(&n).min(0.0);
            tip + n * back
        } else {
            p_p
        };
        let p_p = if u { p_p } else { p_p + p.k_position * r.x_m * dt };
        self.p_p = Some(p_p);
        let (mut p_f, mut yaw_f) = (Vector3::zeros(), 0.0);
        let mut out = ForceLoopState { in_contact: u, p_p, ..ForceLoopState::default() };
        if u {
            // Eqs. (10)–(11): the command made feasible for the torque the contact carries. A
            // pull (the operator releasing, f*_n < 0; the paper's σ is not defined for it) asks
            // for just past no force, −ε along the normal: the loop backs the tool off until the
            // measured force is zero and eq. (7) switches off (1.2–1.5 s in the stationary
            // cases). Projected to the cone's apex, the pull became the normal force that holds
            // the disk against its torque and the tool stayed pressed (the paper's "sticky"
            // release, Sec. 5.3: 7.6 s); tracked as it is (−1 N), the release took 0.1–0.7 s
            // but threw the vehicle, still pitched from pushing, back onto the plate.
            let f_d = if f_star.z < 0.0 {
                Vector3::new(0.0, 0.0, -p.epsilon)
            } else {
                p.friction.project(&f_star, &c.torque_c)
            };
            // Eq. (12): PI on the force error with a bounded integral.
            let err = c.force_c - f_d;
            let lim = p.integral_limit;
            self.integral = (self.integral + err * dt).map(|v| v.clamp(-lim, lim));
            let u_f = -p.kpf.component_mul(&err) - p.kif.component_mul(&self.integral);
            // Eq. (14): o and n move the position command (R_c^w maps C to the world); t turns
            // the yaw by the tip's lever about the vertical.
            p_f = frame * Vector3::new(u_f.x, 0.0, u_f.z);
            let t_axis = frame.column(1).into_owned();
            let lever = t_axis.dot(&Vector3::z().cross(&arm));
            if lever.abs() > 1e-3 {
                yaw_f = u_f.y / lever;
            }
            out.force_cmd_raw = f_star;
            out.force_cmd = f_d;
            out.projected = f_d != f_star;
            out.torque = c.torque_c;
            out.force_err = err;
        } else if p.release_integral == ReleaseIntegral::Keep {
            // Eq. (12) read literally: out of contact `f = 0` and `f_d = 0` (eq. 9 with
            // `u = 0`), the integral stands and its output still moves the command.
            let u_f = -p.kif.component_mul(&self.integral);
            p_f = frame * Vector3::new(u_f.x, 0.0, u_f.z);
            let t_axis = frame.column(1).into_owned();
            let lever = t_axis.dot(&Vector3::z().cross(&arm));
            if lever.abs() > 1e-3 {
                yaw_f = u_f.y / lever;
            }
        } else {
            // Out of contact the force loop is idle and its integral drains at once: no sticky
            // push after the release (the paper's Sec. 5.3 "sticky effect").
            self.integral = Vector3::zeros();
        }
        // Eq. (6), with the arm in contact taken at the yaw the contact began with (its tilt
        // the current one): the yaw the force loop commands (eq. 14) then swings the tip along
        // `t` by the lever, as `ψ_f = u_t / lever` assumes. With the current yaw, the position
        // command moves with every turn so that the tip stays put, the turn reaches `f_t` only
        // through the joint's torsion (`d_o k_rn / |d|²`, eq. 13, capped by the disk's torsional
        // friction `μ_t f_n`: 0.03 N on the shipped tool), the integral winds up, and a 2 N
        // press held with 0.3 N along `t` lost the contact after 8 s.
        // (The yaw is read in contact only: free flight keeps its cost.)
        let arm_d = if u {
            let yaw_now = x.q_wb.euler_angles().2;
            let y0 = *self.yaw0.get_or_insert(yaw_now);
            nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), y0 - yaw_now) * arm
        } else {
            self.yaw0 = None;
            arm
        };
        let p_d = p_p + p_f - arm_d;
        out.p_f = p_f;
        out.yaw_f = yaw_f;
        out.p_d = p_d;
        self.out = out;
        // Eq. (5)'s PD acts on the error's derivative: in free flight p_d moves at eq. (8)'s
        // rate K_p^f x_m (the arm's turn and p_f's drift are left out).
        let v_d = if u { Vector3::zeros() } else { p.k_position * r.x_m };
        let reference = FlatReference { p: p_d, v: v_d, yaw: r.yaw + yaw_f, ..FlatReference::default() };
        let out = self.cascade.update(t, x, &(), &reference);
        if let Some(obs) = self.observer.as_mut() {
            obs.commanded(t, x, &out);
        }
        out
    }

    fn reset(&mut self) {
        self.cascade.reset();
        if let Some(o) = self.observer.as_mut() {
            o.reset();
        }
        self.switch.u = false;
        self.switch.prev_fn = 0.0;
        self.p_p = None;
        self.frame = None;
        self.yaw0 = None;
        self.integral = Vector3::zeros();
        self.last_t = None;
        self.out = ForceLoopState::default();
    }

    fn diagnostics(&self, d: &mut Diagnostics) {
        let o = &self.out;
        d.values.push(("contact_u", if o.in_contact { 1.0 } else { 0.0 }));
        for (name, v) in [
            ("force_cmd_o_N", o.force_cmd.x),
            ("force_cmd_t_N", o.force_cmd.y),
            ("force_cmd_n_N", o.force_cmd.z),
            ("force_cmd_raw_o_N", o.force_cmd_raw.x),
            ("force_cmd_raw_t_N", o.force_cmd_raw.y),
            ("force_cmd_raw_n_N", o.force_cmd_raw.z),
            ("p_d_x_m", o.p_d.x),
            ("p_d_y_m", o.p_d.y),
            ("p_d_z_m", o.p_d.z),
            ("torque_o_Nm", o.torque.x),
            ("torque_t_Nm", o.torque.y),
            ("torque_n_Nm", o.torque.z),
        ] {
            d.values.push((name, v));
        }
        d.values.push(("force_projected", if o.projected { 1.0 } else { 0.0 }));
        if let Some(f) = self.observed_force() {
            d.values.push(("observed_force_x_N", f.x));
            d.values.push(("observed_force_y_N", f.y));
            d.values.push(("observed_force_z_N", f.z));
        }
        self.cascade.diagnostics(d);
    }
}

/// The master side's stability condition, the paper's eq. (41): `k_mD k_mP k_hP + k_mD² >
/// σ_max(M_m) k_hP / (σ_min(M_m)(1 + k_hP) + k_mD k_hD)`, for the device's PD gains `k_mP,
/// k_mD`, the haptic feedback's `k_hP, k_hD` (eq. 15) and the extreme inertias of `M_m` (the
/// text prints `k_mD k_mD`; we read it as written).
pub fn master_stability(
    k_mp: f64,
    k_md: f64,
    k_hp: f64,
    k_hd: f64,
    m_min: f64,
    m_max: f64,
) -> StabilityCheck {
    StabilityCheck {
        name: "eq. (41), master",
        lhs: k_md * k_mp * k_hp + k_md * k_md,
        rhs: m_max * k_hp / (m_min * (1.0 + k_hp) + k_md * k_hd),
    }
}

mod cascade;
pub use cascade::{CascadeGains, PositionCascade};

#[cfg(test)]
mod tests;
