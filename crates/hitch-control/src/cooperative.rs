//! The cooperative suspended-payload controller: several multirotors carrying one rigid payload
//! on cables (the plant of `hitch_dynamics::cooperative`), as RotorTM flies it (Li, Liu,
//! Loianno, *RotorTM*, T-RO 2023; its `controller.py`, `cooperative_suspended_payload_controller`
//! and `cooperative_attitude_controller`, after Lee, *Geometric control of quadrotor UAVs
//! transporting a cable-suspended rigid body*, 2014), with hitch's tension-bounded distribution
//! beside RotorTM's.
//!
//! Three layers, run together at each control step from the payload's state and every cable's:
//!
//! 1. **Payload wrench.** A PD on the payload's position and attitude with the reference's
//!    acceleration fed forward: `F = m_L (g e₃ + a_d + K_p e_p + K_d e_v)` (world), and
//!    `M = −K_R e_R − K_Ω e_Ω` (payload frame) with `e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨`,
//!    `e_Ω = Ω − Rᵀ R_d Ω_d`; `R_d` is the reference's yaw about `e₃`, `Ω_d` its yaw rate.
//! 2. **Distribution** of the wrench into one force `μ_i` per cable, the force cable `i` should
//!    pull the payload with (world). The cables' grasp map is `P = [I … I; ρ̂₁ … ρ̂_N]` (6 × 3N,
//!    payload frame), so `Σ Rᵀμ_i = RᵀF` and `Σ ρ_i × Rᵀμ_i = M`.
//!    - [`Distribution::PseudoInverse`] (RotorTM's): `μ = diag(R) P⁺ [RᵀF; M]`, the least-norm
//!      forces, then any negative vertical component set to zero. Nothing bounds the tension
//!      (`|μ_i|`), and the clipped forces no longer make the wrench.
//!    - [`Distribution::Bounded`] (hitch's): the least-norm forces that make the wrench, subject
//!      to each cable pulling up by at least `t_min` (`e₃·μ_i ≥ t_min`: taut), at most `t_max`
//!      in all (`|μ_i| ≤ t_max`) and within `max_angle` of the vertical (`|μ_i,xy| ≤
//!      tan θ e₃·μ_i`); a second-order cone program solved by clarabel (feature `cooperative`).
//!      When no forces within the bounds make the wrench (the program is infeasible), a second
//!      program makes the closest wrench within the bounds, the force first (residuals weighted
//!      10⁸ on the force and 10⁴ on the moment against the forces' norm). For three cables
//!      held at one height the wrench fixes the vertical pulls (the internal forces the split may
//!      choose are horizontal), so where RotorTM's clip slackens a cable this split keeps it
//!      taut and gives up part of the moment; with more cables the bounds also move the load
//!      between them.
//! 3. **Each vehicle** steers its cable to `ξ_d = −μ_i/|μ_i|` (RotorTM's `xi` points from the
//!    vehicle to the payload) with the force
//!
//!    ```text
//!    u_∥ = ξξᵀμ_i + m l |ω|² ξ + m ξξᵀ ä_i
//!    u_⊥ = −m l ξ × (K_ξ e_ξ + K_ω e_ω) − m ξ × (ξ × ä_i)
//!    ```
//!
//!    (`e_ξ = ξ_d × ξ`, `e_ω = ω` with `ξ̇_d = 0` as RotorTM sets it, `ä_i = a_d + g e₃ + R Ω̂² ρ_i`
//!    the attachment point's desired acceleration plus gravity; with the bounded split `a_d` is
//!    the acceleration its forces make, `Σμ_j/m_L − g e₃`, which is less where the bounds bind:
//!    fed the one asked for, every vehicle would pull harder than its cable's bound), thrust `f = u·R e₃`, and a
//!    geometric attitude controller toward the body `z` along `u` and yaw zero:
//!    `τ = ω × Jω − K_R e_R − K_Ω e_Ω`. With [`CableFeedforward::Flatness`] (hitch's) the cable
//!    law also follows the cable's rate and acceleration along the reference, `ω_d`, `ω̇_d` from
//!    the payload–cable flatness map ([`CooperativeController::flat_cables`], module `flat`):
//!    `e_ω = ω − (I − ξξᵀ) ω_d` and `u_⊥` gains `m l ξ × (ω̇_d − (ξ·ω_d) ξ̇)`; the reference's
//!    jerk and snap then reach the cables, which RotorTM's law leaves to its feedback.
//!
//! (RotorTM's `cooperative_attitude_controller` projects `μ_i` on the cable as here.)
//! `hitch-tests`' `rotortm_crosscheck` calls RotorTM's own controller on the same states and
//! references and finds the payload's wrench, the cables' forces and every vehicle's thrust and
//! moment equal to 2e-15.
//!
//! ```
//! use hitch_control::cooperative::*;
//! use hitch_core::{FlatReference, RigidBodyState};
//! use nalgebra::Vector3;
//!
//! let model = CooperativeModel::rotortm_triangle();
//! let mut c = CooperativeController::new(model, PayloadGains::rotortm_triangle(),
//!     CableGains::rotortm_snapdragonfly(), Distribution::PseudoInverse).unwrap();
//! // Hanging still under three vertical cables: every vehicle lifts its own weight and its
//! // share of the payload's.
//! let payload = RigidBodyState::at_rest(Vector3::zeros());
//! let cables: Vec<CableObservation> = model_cables(&c);
//! let u = c.update(0.0, &payload, &cables, &FlatReference::hover(Vector3::zeros(), 0.0));
//! let total: f64 = u.iter().map(|u| u.thrust).sum();
//! assert!((total - (0.278 + 3.0 * 0.25) * 9.81).abs() < 1e-9);
//! # fn model_cables(c: &CooperativeController) -> Vec<CableObservation> {
//! #     c.model().cables.iter().map(|k| CableObservation {
//! #         vehicle: RigidBodyState::at_rest(k.attach + Vector3::z() * k.length),
//! #         xi: -Vector3::z(), w: Vector3::zeros() }).collect()
//! # }
//! ```

use hitch_core::{FlatReference, ParamError, RigidBodyState, ThrustTorqueCmd, so3};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// Gravity the RotorTM presets are tuned with (m/s²); the controller takes `g` from its model.
pub const ROTORTM_GRAVITY: f64 = 9.81;

/// One cable of the controller's model: the vehicle at its top and where it holds the payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableModel {
    /// Vehicle mass (kg).
    pub vehicle_mass: f64,
    /// Vehicle inertia, body frame (kg·m²).
    pub vehicle_inertia: Matrix3<f64>,
    /// Attachment point on the payload, payload frame (m).
    pub attach: Vector3<f64>,
    /// Cable length (m).
    pub length: f64,
}

/// What the controller knows of the system.
#[derive(Debug, Clone, PartialEq)]
pub struct CooperativeModel {
    /// Payload mass (kg).
    pub payload_mass: f64,
    /// The cables, one per vehicle.
    pub cables: Vec<CableModel>,
    /// Gravity (m/s²).
    pub gravity: f64,
}

impl CooperativeModel {
    /// RotorTM's three snapdragonfly vehicles (0.25 kg) on its 0.278 kg triangular payload with
    /// 1 m cables (`3_robots_triangular_payload_1m`), its gravity 9.81 m/s².
    pub fn rotortm_triangle() -> Self {
        let cable = |x: f64, y: f64| CableModel {
            vehicle_mass: 0.25,
            vehicle_inertia: Matrix3::from_diagonal(&Vector3::new(0.000601, 0.000589, 0.001076)),
            attach: Vector3::new(x, y, 0.01125),
            length: 1.0,
        };
        Self {
            payload_mass: 0.278,
            cables: vec![cable(-0.1540, -0.267), cable(0.3083, 0.0), cable(-0.1540, 0.267)],
            gravity: ROTORTM_GRAVITY,
        }
    }

    /// Check the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        hitch_core::error::check_positive("payload_mass", self.payload_mass)?;
        hitch_core::error::check_positive("gravity", self.gravity)?;
        if self.cables.is_empty() {
            return Err(ParamError::new("cables", 0, "at least one cable"));
        }
        for (i, c) in self.cables.iter().enumerate() {
            let at = |e: ParamError| e.within(&format!("cables[{i}]"));
            hitch_core::error::check_positive("vehicle_mass", c.vehicle_mass).map_err(at)?;
            hitch_core::error::check_positive("length", c.length).map_err(at)?;
            hitch_core::error::check_vec3("attach", &c.attach, false).map_err(at)?;
        }
        Ok(())
    }
}

/// Payload gains (diagonal): position, velocity, attitude, rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadGains {
    /// `K_p` (1/s²).
    pub kp: Vector3<f64>,
    /// `K_d` (1/s).
    pub kd: Vector3<f64>,
    /// `K_R` (N·m/rad).
    pub kr: Vector3<f64>,
    /// `K_Ω` (N·m·s/rad).
    pub kw: Vector3<f64>,
}

impl PayloadGains {
    /// RotorTM's gains for the triangular payload
    /// (`control_params/triangular_payload_cooperative_cable_gains.yaml`).
    pub fn rotortm_triangle() -> Self {
        Self {
            kp: Vector3::new(3.08, 3.08, 6.25),
            kd: Vector3::new(2.15, 2.15, 3.42),
            kr: Vector3::new(0.55, 0.50, 0.16),
            kw: Vector3::new(0.162, 0.162, 0.068),
        }
    }
}

/// Per-vehicle gains (diagonal): cable direction and rate, attitude and rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableGains {
    /// `K_ξ` (1/s²).
    pub kxi: Vector3<f64>,
    /// `K_ω` (1/s).
    pub kw: Vector3<f64>,
    /// Attitude `K_R` (N·m/rad).
    pub kr: Vector3<f64>,
    /// Attitude `K_Ω` (N·m·s/rad).
    pub kom: Vector3<f64>,
}

impl CableGains {
    /// RotorTM's snapdragonfly gains (`control_params/snapdragonfly_control_gains.yaml`: `xi`,
    /// `omg`, `rot`, `ang`).
    pub fn rotortm_snapdragonfly() -> Self {
        Self {
            kxi: Vector3::repeat(16.0),
            kw: Vector3::new(6.7, 6.7, 3.1),
            kr: Vector3::new(0.25, 0.25, 0.08),
            kom: Vector3::new(0.025, 0.025, 0.005),
        }
    }
}

/// How the payload's wrench is split among the cables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// RotorTM's least-norm split with negative vertical components clipped to zero.
    PseudoInverse,
    /// hitch's: least-norm forces within tension bounds (a cone program; feature `cooperative`).
    Bounded(TensionBounds),
}

/// What each vehicle's cable law feeds forward of the cable's own motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CableFeedforward {
    /// Nothing: `ω_d = 0`, `ω̇_d = 0`, as RotorTM (the default).
    #[default]
    None,
    /// The reference's cable rate and acceleration by the payload–cable flatness map
    /// ([`CooperativeController::flat_cables`]): `e_ω = ω − (I − ξξᵀ) ω_d` and the term
    /// `m l ξ × (ω̇_d − (ξ·ω_d) ξ̇)` of the cable-direction law of Lee, Sreenath, Kumar (*Geometric control of
    /// cooperating multiple quadrotor UAVs with a suspended payload*, CDC 2013).
    Flatness,
}

/// Bounds on each cable's force for [`Distribution::Bounded`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionBounds {
    /// Least upward pull (N): the cable stays taut.
    pub t_min: f64,
    /// Largest tension (N).
    pub t_max: f64,
    /// Largest angle of the cable force from the vertical (rad, below π/2).
    pub max_angle: f64,
}

impl TensionBounds {
    /// Check the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        hitch_core::error::check_positive("t_min", self.t_min)?;
        if self.t_max.is_nan() || self.t_max <= self.t_min {
            return Err(ParamError::new("t_max", self.t_max, format!("> t_min ({})", self.t_min)));
        }
        hitch_core::error::check_range(
            "max_angle",
            self.max_angle,
            1e-3,
            std::f64::consts::FRAC_PI_2 - 1e-3,
        )?;
        Ok(())
    }
}

/// One vehicle and its cable as the controller sees them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableObservation {
    /// The vehicle's state.
    pub vehicle: RigidBodyState,
    /// Cable direction, vehicle to attachment point (unit).
    pub xi: Vector3<f64>,
    /// Its angular velocity (rad/s, world, ⊥ `xi`).
    pub w: Vector3<f64>,
}

/// What the controller computed at its last update (for logs and tests).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CooperativeDiagnostics {
    /// The payload force `F` (N, world).
    pub force: Vector3<f64>,
    /// The payload moment `M` (N·m, payload frame).
    pub moment: Vector3<f64>,
    /// Each cable's commanded force on the payload `μ_i` (N, world).
    pub mu: Vec<Vector3<f64>>,
    /// The wrench the commanded forces make, minus the one asked for (norm, N and N·m).
    pub wrench_residual: f64,
    /// The bounded split's solver gave no solution at this update, and the least-norm split
    /// (unbounded) was flown instead.
    pub split_failed: bool,
}

/// Why a distribution failed.
#[derive(Debug, Clone, PartialEq)]
pub enum DistributionError {
    /// The solver gave no solution.
    Solver(String),
}

/// The cooperative controller; see the module docs.
#[derive(Debug, Clone)]
pub struct CooperativeController {
    model: CooperativeModel,
    payload_gains: PayloadGains,
    cable_gains: CableGains,
    distribution: Distribution,
    feedforward: CableFeedforward,
    /// The grasp map `P` and its pseudo-inverse (fixed by the model).
    grasp: DMatrix<f64>,
    p_pinv: DMatrix<f64>,
    last: CooperativeDiagnostics,
}

fn diag(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_diagonal(v)
}

/// `½ (R_dᵀ R − Rᵀ R_d)^∨`.
fn attitude_error(r: &Matrix3<f64>, r_d: &Matrix3<f64>) -> Vector3<f64> {
    so3::vee(&(r_d.transpose() * r - r.transpose() * r_d)) * 0.5
}

impl CooperativeController {
    /// Validate and build.
    pub fn new(
        model: CooperativeModel,
        payload_gains: PayloadGains,
        cable_gains: CableGains,
        distribution: Distribution,
    ) -> Result<Self, ParamError> {
        model.validate()?;
        if let Distribution::Bounded(b) = distribution {
            b.validate().map_err(|e| e.within("distribution"))?;
            if cfg!(not(feature = "cooperative")) {
                return Err(ParamError::new(
                    "distribution",
                    "bounded",
                    "pseudo_inverse (hitch-control was built without its `cooperative` feature)",
                ));
            }
        }
        let grasp = Self::grasp(&model);
        let p_pinv = grasp
            .clone()
            .pseudo_inverse(1e-12)
            .map_err(|e| ParamError::new("cables", e, "attachments that span the wrench"))?;
        Ok(Self {
            model,
            payload_gains,
            cable_gains,
            distribution,
            feedforward: CableFeedforward::None,
            grasp,
            p_pinv,
            last: CooperativeDiagnostics::default(),
        })
    }

    /// Feed forward the cables' motion (default [`CableFeedforward::None`], RotorTM's law).
    pub fn with_feedforward(mut self, feedforward: CableFeedforward) -> Self {
        self.feedforward = feedforward;
        self
    }

    /// The grasp map `P = [I … I; ρ̂₁ … ρ̂_N]` (6 × 3N).
    fn grasp(model: &CooperativeModel) -> DMatrix<f64> {
        let n = model.cables.len();
        let mut p = DMatrix::zeros(6, 3 * n);
        for (i, c) in model.cables.iter().enumerate() {
            p.view_mut((0, 3 * i), (3, 3)).copy_from(&Matrix3::identity());
            p.view_mut((3, 3 * i), (3, 3)).copy_from(&so3::hat(&c.attach));
        }
        p
    }

    /// The model.
    pub fn model(&self) -> &CooperativeModel {
        &self.model
    }

    /// What the last update computed.
    pub fn diagnostics(&self) -> &CooperativeDiagnostics {
        &self.last
    }

    /// The payload's wrench (layer 1): `F` (world) and `M` (payload frame).
    pub fn payload_wrench(
        &self,
        payload: &RigidBodyState,
        r: &FlatReference,
    ) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let g = &self.payload_gains;
        let e3 = Vector3::z();
        let a_d = r.a + diag(&g.kp) * (r.p - payload.p_w) + diag(&g.kd) * (r.v - payload.v_w);
        let force = (e3 * self.model.gravity + a_d) * self.model.payload_mass;
        let rot = payload.q_wb.to_rotation_matrix().into_inner();
        let r_d = Rotation3::from_axis_angle(&Vector3::z_axis(), r.yaw).into_inner();
        let w_d = Vector3::new(0.0, 0.0, r.yaw_rate);
        let e_r = attitude_error(&rot, &r_d);
        let e_w = payload.w_b - rot.transpose() * r_d * w_d;
        let moment = -diag(&g.kr) * e_r - diag(&g.kw) * e_w;
        (force, moment, a_d)
    }

    /// Split the wrench into the cables' forces on the payload (layer 2, world frame).
    pub fn distribute(
        &self,
        rot: &Matrix3<f64>,
        force: &Vector3<f64>,
        moment: &Vector3<f64>,
    ) -> Result<Vec<Vector3<f64>>, DistributionError> {
        let w = wrench(rot, force, moment);
        match self.distribution {
            Distribution::PseudoInverse => Ok(self
                .least_norm(rot, &w)
                .into_iter()
                .map(|mut mu| {
                    if mu.z < 0.0 {
                        mu.z = 0.0;
                    }
                    mu
                })
                .collect()),
            Distribution::Bounded(b) => bounded(&self.grasp, rot, &w, &b),
        }
    }

    /// The least-norm split of the wrench `w = [RᵀF; M]`, unclipped (world frame).
    fn least_norm(&self, rot: &Matrix3<f64>, w: &DVector<f64>) -> Vec<Vector3<f64>> {
        let nu = &self.p_pinv * w;
        (0..self.model.cables.len()).map(|i| rot * nu.fixed_rows::<3>(3 * i).into_owned()).collect()
    }

    /// One control step: thrust and torque for every vehicle, in the order of the model's
    /// cables.
    pub fn update(
        &mut self,
        _t: f64,
        payload: &RigidBodyState,
        cables: &[CableObservation],
        r: &FlatReference,
    ) -> Vec<ThrustTorqueCmd> {
        let (force, moment, a_d) = self.payload_wrench(payload, r);
        let rot = payload.q_wb.to_rotation_matrix().into_inner();
        let split = self.distribute(&rot, &force, &moment);
        let split_failed = split.is_err();
        // No solution from the solver: the least-norm split, unbounded.
        let mu = split.unwrap_or_else(|_| self.least_norm(&rot, &wrench(&rot, &force, &moment)));
        // The wrench the forces make, against the one asked for.
        let mut nu = DVector::zeros(3 * mu.len());
        for (i, m) in mu.iter().enumerate() {
            nu.fixed_rows_mut::<3>(3 * i).copy_from(&(rot.transpose() * m));
        }
        let residual = (&self.grasp * nu - wrench(&rot, &force, &moment)).norm();
        let w = payload.w_b;
        let g = &self.cable_gains;
        let e3 = Vector3::z();
        // The payload's acceleration the cable law feeds forward: the one asked for, or with
        // the bounded split the one its forces make (where the bounds bind they make less: the
        // vehicles must not pull harder than the split allows, module docs).
        let a_att = match self.distribution {
            Distribution::PseudoInverse => a_d,
            Distribution::Bounded(_) => {
                mu.iter().fold(Vector3::zeros(), |acc, m| acc + m) / self.model.payload_mass
                    - e3 * self.model.gravity
            }
        };
        let flat = match self.feedforward {
            CableFeedforward::None => None,
            CableFeedforward::Flatness => self.flat_cables(r),
        };
        let out = self
            .model
            .cables
            .iter()
            .zip(cables)
            .zip(&mu)
            .enumerate()
            .map(|(i, ((c, obs), mu_i))| {
                let (m, l) = (c.vehicle_mass, c.length);
                let xi = obs.xi;
                let xixt = xi * xi.transpose();
                let n = mu_i.norm();
                let xi_d = if n > 1e-9 { -mu_i / n } else { -e3 };
                let att_acc = a_att + e3 * self.model.gravity + rot * w.cross(&w.cross(&c.attach));
                let e_xi = xi_d.cross(&xi);
                let (w_d, w_dot_d) =
                    flat.as_ref().map_or((Vector3::zeros(), Vector3::zeros()), |f| (f[i].w, f[i].w_dot));
                let e_w = obs.w - (w_d - xi * xi.dot(&w_d));
                let xi_dot = obs.w.cross(&xi);
                let u_par = xixt * mu_i + xi * (m * l * obs.w.norm_squared()) + xixt * att_acc * m;
                let u_perp = xi
                    .cross(&(w_dot_d - xi_dot * xi.dot(&w_d) - diag(&g.kxi) * e_xi - diag(&g.kw) * e_w))
                    * (m * l)
                    - xi.cross(&xi.cross(&att_acc)) * m;
                let u = u_par + u_perp;
                let r_v = obs.vehicle.q_wb.to_rotation_matrix().into_inner();
                let thrust = u.dot(&(r_v * e3));
                // Body z along u, yaw zero (RotorTM: x = y₀ × z with y₀ = (−sin ψ, cos ψ, 0)).
                let z = u.try_normalize(1e-9).unwrap_or(e3);
                let x = Vector3::y().cross(&z).try_normalize(1e-9).unwrap_or(Vector3::x());
                let y = z.cross(&x);
                let r_d = Matrix3::from_columns(&[x, y, z]);
                let om = obs.vehicle.w_b;
                let e_r = attitude_error(&r_v, &r_d);
                let torque = om.cross(&(c.vehicle_inertia * om)) - diag(&g.kr) * e_r - diag(&g.kom) * om;
                ThrustTorqueCmd { thrust, torque_b: torque }
            })
            .collect();
        self.last = CooperativeDiagnostics { force, moment, mu, wrench_residual: residual, split_failed };
        out
    }

    /// Clear the diagnostics (the controller has no other memory).
    pub fn reset(&mut self) {
        self.last = CooperativeDiagnostics::default();
    }
}

/// The wrench `[RᵀF; M]` in the payload frame, as the grasp map takes it.
fn wrench(rot: &Matrix3<f64>, force: &Vector3<f64>, moment: &Vector3<f64>) -> DVector<f64> {
    let mut w = DVector::zeros(6);
    w.fixed_rows_mut::<3>(0).copy_from(&(rot.transpose() * force));
    w.fixed_rows_mut::<3>(3).copy_from(moment);
    w
}

#[cfg(feature = "cooperative")]
fn bounded(
    p: &DMatrix<f64>,
    rot: &Matrix3<f64>,
    w: &DVector<f64>,
    b: &TensionBounds,
) -> Result<Vec<Vector3<f64>>, DistributionError> {
    use clarabel::solver::SolverStatus;
    // The wrench exactly, if the bounds allow it; else the closest wrench, the force first.
    let (status, x) = cone_program(p, rot, w, b, None)?;
    let x = match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => x,
        _ => match cone_program(p, rot, w, b, Some((1e8, 1e4)))? {
            (SolverStatus::Solved | SolverStatus::AlmostSolved, x) => x,
            (s, _) => return Err(DistributionError::Solver(format!("{s:?}"))),
        },
    };
    let n = p.ncols() / 3;
    Ok((0..n).map(|i| rot * Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2])).collect())
}

/// `min ½ Σ|ν_i|²` (plus `½ w_F |s_F|² + ½ w_M |s_M|²` with `weights`) subject to `P ν = w` (or
/// `P ν − s = w`) and each cable's bounds, in the payload frame `ν_i = Rᵀ μ_i`.
#[cfg(feature = "cooperative")]
fn cone_program(
    p: &DMatrix<f64>,
    rot: &Matrix3<f64>,
    w: &DVector<f64>,
    b: &TensionBounds,
    weights: Option<(f64, f64)>,
) -> Result<(clarabel::solver::SolverStatus, Vec<f64>), DistributionError> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, ZeroConeT,
    };
    let n = p.ncols() / 3;
    let nv = 3 * n + if weights.is_some() { 6 } else { 0 };
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..nv {
        pi.push(k);
        pj.push(k);
        pv.push(match weights {
            Some((wf, wm)) if k >= 3 * n => {
                if k < 3 * n + 3 {
                    wf
                } else {
                    wm
                }
            }
            _ => 1.0,
        });
    }
    let pm = CscMatrix::new_from_triplets(nv, nv, pi, pj, pv);
    let q = vec![0.0; nv];
    // Rows: P ν (− s) = w (zero cone); per cable e₃ᵀRν ≥ t_min (nonnegative); then the cones.
    let (mut ai, mut aj, mut av, mut rhs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut row = 0;
    for r in 0..6 {
        for c in 0..3 * n {
            if p[(r, c)] != 0.0 {
                ai.push(row);
                aj.push(c);
                av.push(p[(r, c)]);
            }
        }
        if weights.is_some() {
            ai.push(row);
            aj.push(3 * n + r);
            av.push(-1.0);
        }
        rhs.push(w[r]);
        row += 1;
    }
    let rz = rot.row(2).into_owned();
    for i in 0..n {
        for k in 0..3 {
            ai.push(row);
            aj.push(3 * i + k);
            av.push(-rz[k]);
        }
        rhs.push(-b.t_min);
        row += 1;
    }
    let tan = b.max_angle.tan();
    for i in 0..n {
        // [t_max; ν] in SOC(4).
        rhs.push(b.t_max);
        row += 1;
        for k in 0..3 {
            ai.push(row);
            aj.push(3 * i + k);
            av.push(-1.0);
            rhs.push(0.0);
            row += 1;
        }
        // [tan θ e₃ᵀRν; e₁ᵀRν; e₂ᵀRν] in SOC(3).
        for (scale, axis) in [(tan, 2), (1.0, 0), (1.0, 1)] {
            for k in 0..3 {
                ai.push(row);
                aj.push(3 * i + k);
                av.push(-scale * rot[(axis, k)]);
            }
            rhs.push(0.0);
            row += 1;
        }
    }
    let a = CscMatrix::new_from_triplets(row, nv, ai, aj, av);
    let mut cones = vec![ZeroConeT(6), NonnegativeConeT(n)];
    for _ in 0..n {
        cones.push(SecondOrderConeT(4));
        cones.push(SecondOrderConeT(3));
    }
    let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
    let mut solver = DefaultSolver::new(&pm, &q, &a, &rhs, &cones, settings)
        .map_err(|e| DistributionError::Solver(format!("{e:?}")))?;
    solver.solve();
    Ok((solver.solution.status, solver.solution.x.clone()))
}

#[cfg(not(feature = "cooperative"))]
fn bounded(
    _: &DMatrix<f64>,
    _: &Matrix3<f64>,
    _: &DVector<f64>,
    _: &TensionBounds,
) -> Result<Vec<Vector3<f64>>, DistributionError> {
    Err(DistributionError::Solver("hitch-control was built without its `cooperative` feature".into()))
}

mod flat;
pub use flat::FlatCable;

#[cfg(test)]
mod tests;
