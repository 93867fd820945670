//! The vocabulary of a vehicle tethered to a moving platform through a passive winch (Tognon &
//! Franchi, *Position tracking control for an aerial robot passively tethered to an independently
//! moving platform*, IFAC World Congress 2017; "the paper" below): the platform's motion, the
//! link coordinates and their signals, the model parameters, the tether reference, and the map
//! from the link coordinates' derivatives to the thrust vector that both the controller
//! (`hitch-control::tether_dfl`) and the flatness map (`hitch-trajectory::tether`) are built on.
//! The plant itself is `hitch-dynamics::tether`; these types live here so that control and
//! planning need not depend on the plant models.
//!
//! ## Frames and coordinates
//!
//! The platform frame `F_C` (origin `O_C` at the winch's exit point, `z_C` up) has world pose
//! `(p_C, R_C)`; its angular velocity `ω_C` is expressed in `F_C`. The link leaves the winch in
//! the direction `d_C ∈ S²` (in `F_C`), parametrised by elevation `φ` and azimuth `δ` as in the
//! paper (Sec. 2):
//!
//! ```text
//! d_C(φ, δ) = [cos δ cos φ, −sin δ, cos δ sin φ]         singular at δ = ±π/2 (d_C = ∓y_C)
//! p_R = p_C + R_C l d_C                                    the vehicle's centre of mass
//! ```
//!
//! so `q = [l, φ, δ]`; straight up is `φ = π/2, δ = 0`. In hitch's conventions (ENU/FLU, thrust
//! `T R_R e₃` along `+z_b`, gravity `−g e₃`), Newton's law for the vehicle and the winch's moment
//! balance (paper eq. 4) are
//!
//! ```text
//! m p̈_R = T R_R e₃ − m g e₃ − f_L R_C d_C                  (the link pulls the vehicle to the winch)
//! f_L   = J̄_W l̈ − τ̄_W,   J̄_W = J_W / r_W²,  τ̄_W = τ_W / r_W
//! ```
//!
//! so the thrust vector is a function of `q` and its first two derivatives and of the platform's
//! motion — the paper's flatness relation of Sec. 4:
//!
//! ```text
//! Φ(q, q̇, q̈, t) = m p̈_R(q, q̇, q̈, X²_C) + m g e₃ + (J̄_W l̈ − τ̄_W) R_C d_C = T R_R e₃
//! ∂Φ/∂q̈ = R_C J_q diag(m + J̄_W, m, m),   J_q = ∂(l d_C)/∂q = [d_C, l ∂d_C/∂φ, l ∂d_C/∂δ]
//! ```
//!
//! [`thrust_vector`] evaluates `Φ` and its time derivatives through jets ([`crate::jet`]): its
//! `k`-th derivative needs `q` to order `k + 2` and the platform to order `k + 2`; the dynamic
//! feedback linearisation uses `k ≤ 2`, hence the platform's motion to the 4th order.

use crate::error::ParamError;
use crate::jet::{AttitudeJet, FrameJet, Jet, Jet3, Jet33};
use crate::signals::Signal;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

mod series;
pub use series::{SeriesModel, SeriesPlatform, ThrustSeries, thrust_series};

/// Jets of size 5: a quantity and its derivatives to the 4th order.
pub const ORDER: usize = 5;

/// The platform's pose and its time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformState {
    /// Position of `O_C` (the winch) and its derivatives to the 4th, world frame: `[p, ṗ, p̈,
    /// p⃛, p⁗]` (m, m/s, …).
    pub p_w: [Vector3<f64>; ORDER],
    /// Attitude `R_C` (platform to world).
    pub q_wc: UnitQuaternion<f64>,
    /// Angular velocity of `F_C`, in `F_C`, and its derivatives to the 3rd (rad/s, rad/s², …).
    pub w_c: [Vector3<f64>; ORDER - 1],
}

impl PlatformState {
    /// At rest at `p_w` with attitude `q_wc`.
    pub fn at_rest(p_w: Vector3<f64>, q_wc: UnitQuaternion<f64>) -> Self {
        let mut p = [Vector3::zeros(); ORDER];
        p[0] = p_w;
        Self { p_w: p, q_wc, w_c: [Vector3::zeros(); ORDER - 1] }
    }

    /// The position as a jet.
    pub fn position_jet(&self) -> Jet3<ORDER> {
        Jet::from_derivatives(self.p_w)
    }

    /// The attitude `R_C(t)` as a jet (from `Ṙ_C = R_C [ω_C]×`).
    pub fn rotation_jet(&self) -> Jet33<ORDER> {
        let mut w = [Vector3::zeros(); ORDER];
        w[..ORDER - 1].copy_from_slice(&self.w_c);
        // ω's 4th derivative would only enter R's 5th: a zero there changes nothing kept.
        Jet33::rotation(&self.q_wc.to_rotation_matrix().into_inner(), &Jet::from_derivatives(w))
    }

    /// The attitude along time as an [`AttitudeJet`] of `N` coefficients: what carries a jet
    /// of vectors in `F_C` to the world at a fraction of the cost of [`Self::rotation_jet`].
    pub fn attitude_jet<const N: usize>(&self) -> AttitudeJet<N> {
        let mut w = [Vector3::zeros(); N];
        let mut f = 1.0;
        for (k, wk) in w.iter_mut().enumerate().take(ORDER - 1) {
            if k > 0 {
                f *= k as f64;
            }
            *wk = self.w_c[k] * (1.0 / f);
        }
        AttitudeJet { r0: self.q_wc.to_rotation_matrix().into_inner(), w }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.p_w.iter().chain(self.w_c.iter()).all(|v| v.iter().all(|c| c.is_finite()))
            && self.q_wc.coords.iter().all(|c| c.is_finite())
    }
}

/// A platform's motion: an exogenous input the tethered plant, its sensors and its controller
/// read. Implementations must be smooth to the 4th order (the controller differentiates the
/// thrust vector twice, which needs the platform's 4th derivatives). `RefUnwindSafe`, so that
/// a simulation holding one can run under `catch_unwind`.
pub trait PlatformMotion: std::fmt::Debug + Send + Sync + std::panic::RefUnwindSafe {
    /// Pose and derivatives at time `t` (s).
    fn state(&self, t: f64) -> PlatformState;
    /// Short name for logs (`"at_rest"`, `"patrol"`, `"ship_deck"`).
    fn name(&self) -> &'static str;
    /// This motion as [`std::any::Any`], for [`Self::same_as`]; `None` (the default) for a
    /// motion that does not compare.
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }
    /// Whether `other` is the same motion: then both give the same state, bit for bit, at every
    /// time, and plants flown side by side on them evaluate it once per time (the tethered
    /// vehicle's batch). `false` by default; [`same_motion`] implements it for a motion that is
    /// `PartialEq` and gives [`Self::as_any`].
    fn same_as(&self, other: &dyn PlatformMotion) -> bool {
        let _ = other;
        false
    }
}

/// [`PlatformMotion::same_as`] for a motion that compares by value: `other` is of the same type
/// and equal (parameters equal give states equal bit for bit: `state` is a function of them and
/// the time alone).
pub fn same_motion<M: PlatformMotion + PartialEq + 'static>(this: &M, other: &dyn PlatformMotion) -> bool {
    other.as_any().and_then(|o| o.downcast_ref::<M>()).is_some_and(|o| o == this)
}

/// The link coordinates `q = [l, φ, δ]` and their rates: what the winch encoder (`l`) and the
/// link-angle encoders (`φ`, `δ`) measure.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkCoordinates {
    /// `[l (m), φ (rad), δ (rad)]`.
    pub q: Vector3<f64>,
    /// `[l̇, φ̇, δ̇]`.
    pub q_dot: Vector3<f64>,
}

/// The signal "link coordinates and rates" of a tethered plant.
#[derive(Debug, Clone, Copy)]
pub struct TetherCoordinates;
impl Signal for TetherCoordinates {
    type Data = LinkCoordinates;
    const NAME: &'static str = "tether_coordinates";
}

/// The signal "platform pose, twist and derivatives" (the platform's own navigation feed).
#[derive(Debug, Clone, Copy)]
pub struct PlatformFeed;
impl Signal for PlatformFeed {
    type Data = PlatformState;
    const NAME: &'static str = "platform_feed";
}

/// The link direction `d_C(φ, δ)` (paper, Sec. 2).
#[inline]
pub fn link_direction(phi: f64, delta: f64) -> Vector3<f64> {
    let ((sp, cp), (sd, cd)) = crate::lanes::sin_cos2(phi, delta);
    Vector3::new(cd * cp, -sd, cd * sp)
}

/// `(φ, δ)` of a direction `d` in `F_C` (the inverse of [`link_direction`]; `φ ∈ (−π, π]`).
#[inline]
pub fn link_angles(d: &Vector3<f64>) -> (f64, f64) {
    let delta = (-d.y).clamp(-1.0, 1.0).asin();
    (d.z.atan2(d.x), delta)
}

/// The link's Jacobian `J_q = ∂(l d_C)/∂q = [d_C, l ∂d_C/∂φ, l ∂d_C/∂δ]`: orthogonal columns of
/// norms `1, l cos δ, l`.
pub fn link_jacobian(q: &Vector3<f64>) -> Matrix3<f64> {
    LinkTrig::new(q).jacobian(q.x)
}

/// The sines and cosines of the link angles at one `q`: computed once where several jets and
/// Jacobians are evaluated at the same link coordinates (a step of the tether controller
/// evaluates four, and a `sin_cos` costs more than the rest of a Jacobian).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkTrig {
    /// `(sin φ, cos φ)`.
    pub phi: (f64, f64),
    /// `(sin δ, cos δ)`.
    pub delta: (f64, f64),
}

impl LinkTrig {
    /// At `q = [l, φ, δ]`.
    #[inline]
    pub fn new(q: &Vector3<f64>) -> Self {
        let (phi, delta) = crate::lanes::sin_cos2(q.y, q.z);
        Self { phi, delta }
    }

    /// [`link_jacobian`] at the link length `l`.
    #[inline]
    pub fn jacobian(&self, l: f64) -> Matrix3<f64> {
        let ((sp, cp), (sd, cd)) = (self.phi, self.delta);
        Matrix3::from_columns(&[
            Vector3::new(cd * cp, -sd, cd * sp),
            Vector3::new(-cd * sp, 0.0, cd * cp) * l,
            Vector3::new(-sd * cp, -cd, -sd * sp) * l,
        ])
    }
}

/// Mass and inertia of the vehicle and the passive winch: what the model-based tether
/// controller and the flatness map use (they may differ from the plant's, as in the paper's
/// case b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherModel {
    /// Vehicle mass `m_R` (kg).
    pub mass: f64,
    /// Vehicle principal inertia `diag(J_R)` (kg·m²).
    pub inertia: Vector3<f64>,
    /// Winch inertia `J_W` about its axis (kg·m²).
    pub winch_inertia: f64,
    /// Winch drum radius `r_W` (m).
    pub winch_radius: f64,
    /// Winch torque `τ_W` (N·m); negative pulls the link in.
    pub winch_torque: f64,
    /// Gravitational acceleration (m/s²).
    pub gravity: f64,
}

impl TetherModel {
    /// The paper's system (Sec. 5): `m_R = 1 kg`, `J_R = 0.25 I₃ kg·m²`, `r_W = 0.2 m`,
    /// `J_W = 0.15 kg·m²`, `τ_W = −1 N·m` (steady link force 5 N).
    pub fn paper() -> Self {
        Self {
            mass: 1.0,
            inertia: Vector3::repeat(0.25),
            winch_inertia: 0.15,
            winch_radius: 0.2,
            winch_torque: -1.0,
            gravity: crate::GRAVITY,
        }
    }

    /// Check every field: positive mass, inertias and radius, finite torque and gravity.
    pub fn validate(&self) -> Result<(), ParamError> {
        let pos = |name: &'static str, v: f64, unit: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ParamError::new(name, v, format!("a finite number > 0 ({unit})")))
            }
        };
        pos("mass", self.mass, "kg")?;
        for (i, name) in ["inertia[0]", "inertia[1]", "inertia[2]"].iter().enumerate() {
            pos(name, self.inertia[i], "kg m^2")?;
        }
        pos("winch_inertia", self.winch_inertia, "kg m^2")?;
        pos("winch_radius", self.winch_radius, "m")?;
        if !self.winch_torque.is_finite() {
            return Err(ParamError::new("winch_torque", self.winch_torque, "a finite number (N m)"));
        }
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(ParamError::new("gravity", self.gravity, "a finite number >= 0 (m/s^2)"));
        }
        Ok(())
    }

    /// `J̄_W = J_W / r_W²` (kg): the winch's inertia seen along the link.
    #[inline]
    pub fn jbar(&self) -> f64 {
        self.winch_inertia / (self.winch_radius * self.winch_radius)
    }

    /// `τ̄_W = τ_W / r_W` (N): the winch's pull seen along the link (negative pulls in).
    #[inline]
    pub fn taubar(&self) -> f64 {
        self.winch_torque / self.winch_radius
    }

    /// The link force for a link acceleration `l̈` (paper eq. 4): `f_L = J̄_W l̈ − τ̄_W` (N).
    #[inline]
    pub fn link_force(&self, l_ddot: f64) -> f64 {
        self.jbar() * l_ddot - self.taubar()
    }

    /// The steady link force, at `l̈ = 0`: `f_L* = −τ̄_W` (N).
    #[inline]
    pub fn steady_link_force(&self) -> f64 {
        -self.taubar()
    }

    /// The bounds on `l̈` that keep `f_L ∈ [f_min, f_max]` (paper Sec. 4.1):
    /// `l̈ ∈ [(τ̄_W + f_min)/J̄_W, (τ̄_W + f_max)/J̄_W]`.
    pub fn l_ddot_bounds(&self, f_min: f64, f_max: f64) -> (f64, f64) {
        ((self.taubar() + f_min) / self.jbar(), (self.taubar() + f_max) / self.jbar())
    }

    /// The inertia matrix of the link coordinates, `M(q) = m J_qᵀ J_q + J̄_W e₁e₁ᵀ =
    /// diag(m + J̄_W, m l² cos²δ, m l²)`.
    pub fn mass_matrix(&self, q: &Vector3<f64>) -> Vector3<f64> {
        let (l, cd) = (q.x, q.z.cos());
        Vector3::new(self.mass + self.jbar(), self.mass * l * l * cd * cd, self.mass * l * l)
    }
}

/// The winch torque that gives the steady link force `f_star` (N) with drum radius `r_w` (m):
/// `τ_W = −f* r_W` (paper Sec. 4.1). An error when `f_star` is not positive (a slack link) or
/// `r_w` not positive.
pub fn winch_torque_for(f_star: f64, r_w: f64) -> Result<f64, ParamError> {
    if !(f_star.is_finite() && f_star > 0.0) {
        return Err(ParamError::new(
            "steady_link_force",
            f_star,
            "a finite number > 0 (N): the link must stay taut",
        ));
    }
    if !(r_w.is_finite() && r_w > 0.0) {
        return Err(ParamError::new("winch_radius", r_w, "a finite number > 0 (m)"));
    }
    Ok(-f_star * r_w)
}

/// The attitude whose thrust axis `z_b` is along `f` and whose yaw (ZYX Euler, the heading of
/// `x_b` projected on the horizontal plane: the tether controller's output `y₄`) is `yaw`:
/// `x_b = (y_c × z_b)/|y_c × z_b|` with `y_c = [−sin ψ, cos ψ, 0]`, `y_b = z_b × x_b`. `None` when
/// `f` is zero or along `±y_c` (rolled a quarter turn: the yaw is undefined).
pub fn thrust_attitude(f: &Vector3<f64>, yaw: f64) -> Option<UnitQuaternion<f64>> {
    let n = f.norm();
    if !(n > 1e-9 && n.is_finite()) {
        return None;
    }
    let z = f / n;
    let yc = Vector3::new(-yaw.sin(), yaw.cos(), 0.0);
    let x = yc.cross(&z);
    let nx = x.norm();
    if nx < 1e-9 {
        return None;
    }
    let x = x / nx;
    let y = z.cross(&x);
    let r = nalgebra::Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Some(UnitQuaternion::from_rotation_matrix(&r))
}

/// The thrust vector `Φ` and the link force along time, as jets of `N` coefficients (see the
/// module docs; [`ORDER`] unless asked for fewer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustJets<const N: usize = ORDER> {
    /// `Φ = T R_R e₃` (N, world) and its derivatives; valid to order `k` when `q` is given to
    /// order `k + 2` (the higher coefficients are NaN or meaningless).
    pub thrust: Jet3<N>,
    /// The link force `f_L = J̄_W l̈ − τ̄_W` (N), valid to the same order.
    pub link_force: Jet<f64, N>,
    /// The link direction in the world, `R_C d_C`, valid to order `N − 1`.
    pub direction_w: Jet3<N>,
    /// The vehicle's position `p_R`, valid to order `N − 1`.
    pub position_w: Jet3<N>,
}

/// The link direction `d_C(φ(t), δ(t))` (in `F_C`), the same direction in the world `R_C d_C`
/// and the vehicle's world position `p_R = p_C + l R_C d_C` as jets, from the jets of `q` and
/// of the platform.
fn link_jets<const N: usize>(
    q: &Jet3<N>,
    trig: &LinkTrig,
    p_c: &Jet3<N>,
    r_c: &impl FrameJet<N>,
) -> (Jet3<N>, Jet3<N>, Jet3<N>) {
    let l = q.component(0);
    let (sp, cp) = q.component(1).sin_cos_from(trig.phi);
    let (sd, cd) = q.component(2).sin_cos_from(trig.delta);
    let d = Jet3::from_components(&cd.mul(&cp), &(-sd), &cd.mul(&sp));
    // One product with the rotation's jet (the costly one) serves both outputs.
    let d_w = r_c.to_world(&d);
    let p_r = *p_c + l.mul::<Vector3<f64>, Vector3<f64>>(&d_w);
    (d, d_w, p_r)
}

/// The link direction `d_C(φ(t), δ(t))` (in `F_C`) and the vehicle's world position
/// `p_R = p_C + R_C l d_C` as jets, from the jets of `q` and of the platform.
pub fn link_position_jets<const N: usize>(
    q: &Jet3<N>,
    p_c: &Jet3<N>,
    r_c: &impl FrameJet<N>,
) -> (Jet3<N>, Jet3<N>) {
    let (d, _, p_r) = link_jets(q, &LinkTrig::new(&q.value()), p_c, r_c);
    (d, p_r)
}

/// `Φ(q, q̇, q̈, t)` and its derivatives from the jet of `q` (coefficients beyond what is known
/// set to zero: the result then holds with those derivatives zero, which is how the controller
/// separates the part that does not depend on the highest derivative) and the platform's jets.
/// `N` is the number of coefficients: `Φ` is valid to order `N − 3` (a controller that needs
/// only `Φ` itself asks for 3, which costs under half of the full [`ORDER`]).
pub fn thrust_vector<const N: usize>(
    model: &TetherModel,
    q: &Jet3<N>,
    p_c: &Jet3<N>,
    r_c: &impl FrameJet<N>,
) -> ThrustJets<N> {
    thrust_vector_at(model, q, &LinkTrig::new(&q.value()), p_c, r_c)
}

/// [`thrust_vector`] with the sines and cosines of `q`'s angles given (`trig` must be
/// [`LinkTrig::new`] of `q.value()`): for several jets at the same link coordinates.
pub fn thrust_vector_at<const N: usize>(
    model: &TetherModel,
    q: &Jet3<N>,
    trig: &LinkTrig,
    p_c: &Jet3<N>,
    r_c: &impl FrameJet<N>,
) -> ThrustJets<N> {
    let (_, d_w, p_r) = link_jets(q, trig, p_c, r_c);
    let acc = p_r.dt().dt();
    let f_l = q.component(0).dt().dt().scale(model.jbar()) - Jet::constant(model.taubar());
    let thrust = acc.scale(model.mass)
        + Jet::constant(Vector3::new(0.0, 0.0, model.mass * model.gravity))
        + f_l.mul::<Vector3<f64>, Vector3<f64>>(&d_w);
    ThrustJets { thrust, link_force: f_l, direction_w: d_w, position_w: p_r }
}

/// `∂Φ/∂q̈ = R_C J_q diag(m + J̄_W, m, m)`: the coefficient of the highest derivative of `q` in
/// every derivative of `Φ` (invertible unless `l = 0` or `cos δ = 0`).
pub fn thrust_sensitivity(model: &TetherModel, q: &Vector3<f64>, r_c: &Matrix3<f64>) -> Matrix3<f64> {
    thrust_sensitivity_at(model, q.x, &LinkTrig::new(q), r_c)
}

/// [`thrust_sensitivity`] at the link length `l` with the angles' sines and cosines given.
pub fn thrust_sensitivity_at(
    model: &TetherModel,
    l: f64,
    trig: &LinkTrig,
    r_c: &Matrix3<f64>,
) -> Matrix3<f64> {
    let m = model.mass;
    r_c * trig.jacobian(l) * Matrix3::from_diagonal(&Vector3::new(m + model.jbar(), m, m))
}

/// What a tether controller tracks: the link coordinates `y_q = [l, φ, δ]` with derivatives to
/// the 4th order and the vehicle's yaw `ψ` to the 2nd (paper eq. 13 needs `y_q` in `C⁴` for its
/// feedforward and `ψ` in `C²`), plus, when the source knows the platform's motion, the
/// platform's state at the reference's time, from which the vehicle's world reference follows
/// ([`Self::vehicle`], [`Self::vehicle_position`]: for logs and the standard metrics, computed
/// when asked, since a run without a log needs only the position).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherReference {
    /// `[y_q, ẏ_q, ÿ_q, y_q⁽³⁾, y_q⁽⁴⁾]`.
    pub q: [Vector3<f64>; ORDER],
    /// `[ψ, ψ̇, ψ̈]` (rad, rad/s, rad/s²).
    pub yaw: [f64; 3],
    /// The platform's state at the reference's time, if the source knows its motion.
    pub platform: Option<PlatformState>,
}

impl TetherReference {
    /// Hold the link coordinates `q` and yaw `yaw`.
    pub fn hold(q: Vector3<f64>, yaw: f64) -> Self {
        let mut qq = [Vector3::zeros(); ORDER];
        qq[0] = q;
        Self { q: qq, yaw: [yaw, 0.0, 0.0], platform: None }
    }

    /// The vehicle's world reference on the platform's motion, if known
    /// ([`Self::vehicle_reference`] on [`Self::platform`]).
    pub fn vehicle(&self) -> Option<crate::FlatReference> {
        self.platform.as_ref().map(|p| self.vehicle_reference(p))
    }

    /// The vehicle's reference position `p_C + R_C l d_C(φ, δ)` on the platform's motion, if
    /// known: the value of [`Self::vehicle`]'s position without its derivatives.
    pub fn vehicle_position(&self) -> Option<Vector3<f64>> {
        let p = self.platform.as_ref()?;
        let q = &self.q[0];
        Some(p.p_w[0] + p.q_wc.to_rotation_matrix() * (link_direction(q.y, q.z) * q.x))
    }

    /// The vehicle's flat reference (position to snap, yaw to its second derivative) that this
    /// reference gives on a platform in state `platform`.
    pub fn vehicle_reference(&self, platform: &PlatformState) -> crate::FlatReference {
        let (_, p) = link_position_jets(
            &Jet::from_derivatives(self.q),
            &platform.position_jet(),
            &platform.attitude_jet::<ORDER>(),
        );
        let p = p.derivatives();
        crate::FlatReference {
            p: p[0],
            v: p[1],
            a: p[2],
            j: p[3],
            s: p[4],
            yaw: self.yaw[0],
            yaw_rate: self.yaw[1],
            yaw_acc: self.yaw[2],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn platform_moving() -> PlatformState {
        PlatformState {
            p_w: [
                Vector3::new(1.0, -2.0, 0.5),
                Vector3::new(0.3, 0.1, 0.0),
                Vector3::new(-0.2, 0.05, 0.1),
                Vector3::new(0.01, 0.02, -0.03),
                Vector3::new(0.001, -0.002, 0.003),
            ],
            q_wc: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.7),
            w_c: [
                Vector3::new(0.02, -0.01, 0.3),
                Vector3::new(0.01, 0.0, -0.05),
                Vector3::new(0.0, 0.002, 0.01),
                Vector3::new(0.001, 0.0, 0.0),
            ],
        }
    }

    /// `[q, q̇, q̈, q⃛, q⁗]` of a link in motion.
    fn q_moving() -> [Vector3<f64>; ORDER] {
        [
            Vector3::new(2.0, 1.1, 0.3),
            Vector3::new(0.2, -0.1, 0.05),
            Vector3::new(-0.1, 0.2, 0.1),
            Vector3::new(0.05, -0.3, 0.02),
            Vector3::new(0.3, 0.1, -0.2),
        ]
    }

    #[test]
    fn direction_is_unit_its_angles_invert_and_the_jacobian_is_its_derivative() {
        let q = Vector3::new(1.7, 0.9, -0.4);
        let d = link_direction(q.y, q.z);
        assert!((d.norm() - 1.0).abs() < 1e-15);
        let (phi, delta) = link_angles(&d);
        assert!((phi - q.y).abs() < 1e-14 && (delta - q.z).abs() < 1e-14);
        assert!((link_direction(std::f64::consts::FRAC_PI_2, 0.0) - Vector3::z()).norm() < 1e-15);
        let j = link_jacobian(&q);
        let s = |q: &Vector3<f64>| link_direction(q.y, q.z) * q.x;
        for c in 0..3 {
            let h = 1e-6;
            let mut dq = Vector3::zeros();
            dq[c] = h;
            let fd = (s(&(q + dq)) - s(&(q - dq))) / (2.0 * h);
            assert!((j.column(c) - fd).norm() < 1e-9, "column {c}");
        }
        // Orthogonal columns of norms 1, l cos δ, l: M = m JᵀJ + J̄ e₁e₁ᵀ is diagonal.
        let jtj = j.transpose() * j;
        let m = TetherModel::paper();
        let mm = jtj * m.mass + Matrix3::from_diagonal(&Vector3::new(m.jbar(), 0.0, 0.0));
        assert!((mm - Matrix3::from_diagonal(&m.mass_matrix(&q))).norm() < 1e-13);
    }

    #[test]
    fn at_rest_on_a_still_platform_the_thrust_carries_weight_and_steady_link_force() {
        // l̈ = 0 and a still platform: Φ = m g e₃ + f_L* d_w with f_L* = −τ̄_W = 5 N.
        let m = TetherModel::paper();
        assert!((m.steady_link_force() - 5.0).abs() < 1e-15);
        let pf = PlatformState::at_rest(Vector3::new(1.0, 2.0, 0.0), UnitQuaternion::identity());
        let q = Jet::constant(Vector3::new(2.0, 1.0, 0.2));
        let tj = thrust_vector(&m, &q, &pf.position_jet(), &pf.rotation_jet());
        let d = link_direction(1.0, 0.2);
        let expect = Vector3::new(0.0, 0.0, m.mass * m.gravity) + d * 5.0;
        assert!((tj.thrust.value() - expect).norm() < 1e-13);
        assert!(tj.thrust.derivative(1).norm() < 1e-13 && tj.thrust.derivative(2).norm() < 1e-13);
        assert!((tj.position_w.value() - (Vector3::new(1.0, 2.0, 0.0) + d * 2.0)).norm() < 1e-14);
    }

    #[test]
    fn thrust_vector_derivatives_match_finite_differences_on_a_moving_platform() {
        // q(t) = q₀ + q₁ t + … and a platform moving with all its derivatives: Φ's first two
        // derivatives from the jets against central differences of Φ evaluated at nearby times.
        let m = TetherModel::paper();
        let pf0 = platform_moving();
        let qd = q_moving();
        let at = |s: f64| {
            // Shift every jet by s (Taylor), then evaluate Φ at order 0.
            let shift = |c: &[Vector3<f64>; ORDER]| -> [Vector3<f64>; ORDER] {
                std::array::from_fn(|k| {
                    (k..ORDER).fold(Vector3::zeros(), |acc, j| {
                        acc + c[j] * s.powi((j - k) as i32) / (1..=(j - k)).map(|i| i as f64).product::<f64>()
                    })
                })
            };
            let q = Jet::from_derivatives(shift(&qd));
            let p = Jet::from_derivatives(shift(&pf0.p_w));
            let r = pf0.rotation_jet();
            // R(t₀ + s) and its derivatives from the series of R about t₀ (degree 4, exact
            // enough for s ~ 1e-3).
            let rs: [Matrix3<f64>; ORDER] = std::array::from_fn(|k| {
                (k..ORDER).fold(Matrix3::zeros(), |acc, j| {
                    acc + r.derivative(j) * s.powi((j - k) as i32)
                        / (1..=(j - k)).map(|i| i as f64).product::<f64>()
                })
            });
            thrust_vector(&m, &q, &p, &Jet::from_derivatives(rs)).thrust.value()
        };
        let tj = thrust_vector(&m, &Jet::from_derivatives(qd), &pf0.position_jet(), &pf0.rotation_jet());
        let h = 1e-3;
        let d1 = (at(h) - at(-h)) / (2.0 * h);
        let d2 = (at(h) - 2.0 * at(0.0) + at(-h)) / (h * h);
        assert!((tj.thrust.value() - at(0.0)).norm() < 1e-12);
        assert!((tj.thrust.derivative(1) - d1).norm() < 1e-5, "{:e}", (tj.thrust.derivative(1) - d1).norm());
        assert!((tj.thrust.derivative(2) - d2).norm() < 1e-4, "{:e}", (tj.thrust.derivative(2) - d2).norm());
    }

    #[test]
    fn the_attitude_jet_carries_vectors_to_the_world_like_the_rotations_own_jet() {
        // Two derivations of the jet of R_C(t) v(t): the product with R_C's jet (built from
        // Ṙ = R [ω]×) and the recursion u⁽ᵏ⁾ = R vₖ, vₖ₊₁ = ω × vₖ + v̇ₖ. Then Φ through either,
        // and Φ from fewer coefficients: the same to round-off.
        let pf = platform_moving();
        let v = Jet3::from_derivatives([
            Vector3::new(0.4, -1.2, 2.0),
            Vector3::new(0.3, 0.2, -0.1),
            Vector3::new(-0.5, 0.1, 0.2),
            Vector3::new(0.2, -0.4, 0.6),
            Vector3::new(-0.3, 0.7, 0.1),
        ]);
        let by_matrix = pf.rotation_jet().to_world(&v).derivatives();
        let by_recursion = pf.attitude_jet::<ORDER>().to_world(&v).derivatives();
        for k in 0..ORDER {
            let e = (by_matrix[k] - by_recursion[k]).norm();
            assert!(e < 1e-13 * (1.0 + by_matrix[k].norm()), "order {k}: {e:e}");
        }
        assert_eq!(pf.attitude_jet::<ORDER>().value(), pf.rotation_jet().value());
        let m = TetherModel::paper();
        let q = q_moving();
        let full = thrust_vector(&m, &Jet::from_derivatives(q), &pf.position_jet(), &pf.rotation_jet());
        let fast = thrust_vector(&m, &Jet::from_derivatives(q), &pf.position_jet(), &pf.attitude_jet());
        let three = thrust_vector(
            &m,
            &Jet::from_derivatives([q[0], q[1], q[2]]),
            &pf.position_jet().truncate::<3>(),
            &pf.attitude_jet::<3>(),
        );
        let four = thrust_vector(
            &m,
            &Jet::from_derivatives([q[0], q[1], q[2], q[3]]),
            &pf.position_jet().truncate::<4>(),
            &pf.attitude_jet::<4>(),
        );
        for k in 0..3 {
            let e = (full.thrust.derivative(k) - fast.thrust.derivative(k)).norm();
            assert!(e < 1e-12, "order {k}: {e:e}");
        }
        assert!((full.thrust.value() - three.thrust.value()).norm() < 1e-12);
        assert!((full.thrust.derivative(1) - four.thrust.derivative(1)).norm() < 1e-12);
        assert!((full.position_w.derivative(4) - fast.position_w.derivative(4)).norm() < 1e-12);
    }

    #[test]
    fn the_highest_derivative_enters_through_the_sensitivity() {
        // Φ⁽ᵏ⁾ is affine in q⁽ᵏ⁺²⁾ with the coefficient ∂Φ/∂q̈, for k = 0, 1, 2.
        let m = TetherModel::paper();
        let pf = platform_moving();
        let base = q_moving();
        let a = thrust_sensitivity(&m, &base[0], &pf.q_wc.to_rotation_matrix().into_inner());
        let eval = |q: [Vector3<f64>; ORDER]| {
            thrust_vector(&m, &Jet::from_derivatives(q), &pf.position_jet(), &pf.rotation_jet()).thrust
        };
        let f0 = eval(base);
        for k in 0..3 {
            let mut q = base;
            let dq = Vector3::new(0.3, -0.2, 0.1);
            q[k + 2] += dq;
            let f1 = eval(q);
            let got = f1.derivative(k) - f0.derivative(k);
            assert!((got - a * dq).norm() < 1e-12, "order {k}: {:e}", (got - a * dq).norm());
        }
    }

    #[test]
    fn thrust_attitude_has_the_thrust_axis_and_the_zyx_yaw() {
        let f = Vector3::new(3.0, -2.0, 9.0);
        let q = thrust_attitude(&f, 0.7).unwrap();
        assert!((q * Vector3::z() - f.normalize()).norm() < 1e-14);
        let x = q * Vector3::x();
        assert!((x.y.atan2(x.x) - 0.7).abs() < 1e-14);
        assert!(thrust_attitude(&Vector3::zeros(), 0.0).is_none());
        assert!(thrust_attitude(&Vector3::y(), 0.0).is_none());
    }

    #[test]
    fn winch_design_and_bounds_follow_section_4_1() {
        let m = TetherModel::paper();
        assert!((winch_torque_for(5.0, 0.2).unwrap() - m.winch_torque).abs() < 1e-15);
        assert_eq!(winch_torque_for(0.0, 0.2).unwrap_err().field, "steady_link_force");
        let (lo, hi) = m.l_ddot_bounds(2.0, 8.0);
        assert!((m.link_force(lo) - 2.0).abs() < 1e-12 && (m.link_force(hi) - 8.0).abs() < 1e-12);
        assert!(lo < 0.0 && hi > 0.0); // the steady state is inside: −f_max ≤ τ̄_W ≤ −f_min
        let bad = TetherModel { winch_radius: 0.0, ..m };
        assert_eq!(bad.validate().unwrap_err().field, "winch_radius");
        let bad = TetherModel { winch_inertia: -1.0, ..m };
        assert_eq!(bad.validate().unwrap_err().field, "winch_inertia");
    }
}
