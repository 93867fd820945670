//! A multirotor with a passive compliant contact tool pushing on surfaces (Mohammadi, Bicego,
//! Franchi, Barcelli & Prattichizzo, *Aerial Tele-Manipulation with Passive Tool via Parallel
//! Position/Force Control*, Applied Sciences 11, 8955, 2021, Sec. 2; "the paper"). The
//! vocabulary (contact frame, friction limits, the contact signal) is [`hitch_core::contact`].
//!
//! ## The tool
//!
//! A rigid, light link carries the end-effector from the centre of mass to `d` (body frame).
//! The end-effector is a massless disk of radius `r_d` joined to the link by a compliant
//! spherical joint (rotational stiffness `K_r`, damping `C_r`) and a shock absorber (linear
//! stiffness `K_t`, damping `C_t`), all diagonal in the contact frame `C = {o, t, n}` and linear
//! (the paper's small-rotation assumption). The link's mass belongs to the vehicle's
//! parameters; we place the joint at the disk (the paper's 2 cm between them is neglected).
//!
//! ## The contact (the paper's eqs. 1–3)
//!
//! Out of contact the disk sits at the link's end `e = p + R d`. When `e` enters a surface the
//! disk stops on it: its centre `a` (the anchor) and its orientation `R_D` stay where they were
//! at touchdown (the springs at rest then, as the paper's Sec. 3.2 has it), and the springs
//! deflect by `δp = Cᵀ (e − a)` and `δη = Cᵀ log(R R_Dᵀ)`. The disk passes their wrench to the
//! surface (`f` on the object, in `C`; the vehicle feels its reaction at `e`, the paper's `w_e`):
//!
//! ```text
//! f_n = max(0, k_tn δp_n + c_tn δṗ_n)                       (unilateral; δp_n > 0 pressing)
//! f_{o,t} = k_t δp_{o,t} + c_t δṗ_{o,t}, limited to |f_{o,t}| ≤ μ_s f_n          (sliding)
//! τ = K_r δη + C_r Cᵀ ω,  |τ_n| ≤ μ_t f_n (twisting),  |τ_{o,t}| ≤ r_d f_n (an edge lifts)
//! F_vehicle = −C f,   τ_vehicle = d × (−Rᵀ C f) − Rᵀ C τ                   (body frame)
//! ```
//!
//! These are the soft-finger limits of the paper's eq. (3) ([`FrictionLimits`]). While a limit
//! holds with margin the disk sticks; when the springs would exceed it, the disk slides (or
//! twists, or rolls onto an edge) just enough to keep the wrench on the limit: after every step
//! the anchor (or the disk's orientation) is moved so that the spring part gives the limited
//! value (a return mapping, as in elasto-plastic friction models), and within a step the wrench
//! is clamped to the limit. The disk leaves the surface when `δp_n ≤ 0` (lift-off) or when the
//! anchor slides past the plate's edge. Before a contact exists, a link end inside a plate
//! feels the normal spring alone (from the penetration the geometry gives), so the normal force
//! is continuous in time and, with the dampers off, the contact conserves energy; the contact
//! is then made with the disk where the tip crossed the face (traced back along its velocity),
//! so the tangential springs too start from rest at the crossing.
//!
//! Transitions are events: `tool_contact` (with the normal speed), `tool_detach` (lift-off or
//! sliding off), `tool_slip`, `tool_twist` and `disk_edge` (once per episode), `cart_breakaway`
//! and `cart_stop`.
//!
//! ## Surfaces and the cart
//!
//! Surfaces are boxes ([`Surface`]: a plate, a wall) queried through parry3d-f64
//! (`contact_tool::geometry` holds the only glam conversions). A surface may ride on the cart
//! ([`Cart`]): a mass on wheels that moves along a horizontal axis once the push along it beats
//! the wheels' static friction (`μ_static m g`), slowed by rolling friction (`μ_roll m g`), and
//! stops when its speed reaches zero under a push below the static limit.

mod geometry;

use crate::multirotor::{Multirotor, MultirotorState, MultirotorTangent};
use geometry::Plate;
use hitch_core::contact::{ContactFrame, ContactMeasurement, ContactSignal, FrictionLimits, contact_frame};
use hitch_core::error::{check_non_negative, check_positive, check_vec3};
use hitch_core::manifold::Manifold;
use hitch_core::{
    Actuation, DescribeVehicle, Environment, ParamError, Plant, PlantEvent, Provides, RigidBodyState,
    VehicleDescription, Wrench, so3,
};
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector2, Vector3};

/// The tool: arm, springs, dampers and friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolParams {
    /// The end-effector's position from the centre of mass, body frame (m).
    pub d: Vector3<f64>,
    /// Linear stiffness `K_t = [k_to, k_tt, k_tn]` in `C` (N/m).
    pub stiffness: Vector3<f64>,
    /// Linear damping `[c_to, c_tt, c_tn]` in `C` (N·s/m): the shock absorber.
    pub damping: Vector3<f64>,
    /// Rotational stiffness `K_r = [k_ro, k_rt, k_rn]` in `C` (N·m/rad).
    pub rot_stiffness: Vector3<f64>,
    /// Rotational damping in `C` (N·m·s/rad).
    pub rot_damping: Vector3<f64>,
    /// Friction and disk radius.
    pub friction: FrictionLimits,
}

impl ToolParams {
    /// The paper's tool (Sec. 5.1): `d = [0.5, 0, 0.2]` m (forward and up; the text's "0 m,
    /// 0.5 m and 0.2 m" in its z-down frame, the arm forward to the object ahead), with our
    /// choices for what it does not give: a shock absorber of 200 N/m along the arm (1 N at
    /// 5 mm) damped at 12 N·s/m (ζ ≈ 0.4 on the 1.05 kg vehicle), 500 N/m and 10 N·s/m across
    /// it, a joint of 0.1 N·m/rad per axis damped at 0.005 N·m·s/rad (three times the vehicle's
    /// largest `M` eigenvalue, 0.03 kg·m², as the paper's `σ_min(K_r) > γ_M` asks, and soft
    /// enough that 1 N of push holds the 2 cm disk flat through 11° of the vehicle's tilt), and
    /// a 2 cm disk with high friction (`μ_s = 0.8`, `μ_t` of a uniformly pressed disk).
    pub fn mohammadi2021() -> Self {
        Self {
            d: Vector3::new(0.5, 0.0, 0.2),
            stiffness: Vector3::new(500.0, 500.0, 200.0),
            damping: Vector3::new(10.0, 10.0, 12.0),
            rot_stiffness: Vector3::repeat(0.1),
            rot_damping: Vector3::repeat(0.005),
            friction: FrictionLimits::uniform_disk(0.8, 0.02),
        }
    }

    /// Check the fields; errors name the field, the value and the range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec3("d", &self.d, false)?;
        if self.d.norm() == 0.0 {
            return Err(ParamError::new("d", "[0, 0, 0]", "a non-zero arm (m)"));
        }
        check_vec3("stiffness", &self.stiffness, true)?;
        check_vec3("rot_stiffness", &self.rot_stiffness, true)?;
        for (name, v) in [("damping", &self.damping), ("rot_damping", &self.rot_damping)] {
            for (i, c) in v.iter().enumerate() {
                check_non_negative(&format!("{name}[{i}]"), *c)?;
            }
        }
        self.friction.validate().map_err(|e| e.within("friction"))
    }
}

/// A box-shaped surface: a plate, a wall, the cart's push plate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// Half extents along its local axes (m).
    pub half_extents: Vector3<f64>,
    /// Its pose in the world (for a surface on the cart: with the cart at its start).
    pub pose: Isometry3<f64>,
    /// Whether it rides on the cart.
    pub on_cart: bool,
}

impl Surface {
    /// Check the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec3("half_extents", &self.half_extents, true)?;
        let t = self.pose.translation.vector;
        check_vec3("pose.translation", &t, false)?;
        if !self.pose.rotation.coords.iter().all(|c| c.is_finite()) {
            return Err(ParamError::new("pose.rotation", "not finite", "a unit quaternion"));
        }
        Ok(())
    }
}

/// A cart on wheels that carries the surfaces marked `on_cart`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cart {
    /// Mass (kg).
    pub mass: f64,
    /// The horizontal direction its wheels roll along (world; normalised on use).
    pub axis: Vector3<f64>,
    /// Static friction coefficient of the wheels: it breaks away above `μ_static m g` along `axis`.
    pub static_friction: f64,
    /// Rolling-friction coefficient while it moves: `μ_roll m g` against the motion.
    pub rolling_friction: f64,
}

impl Cart {
    /// Check the fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("mass", self.mass)?;
        check_vec3("axis", &self.axis, false)?;
        if self.axis.norm() == 0.0 || self.axis.z.abs() > 1e-9 * self.axis.norm() {
            return Err(ParamError::new(
                "axis",
                format!("{:?}", self.axis.as_slice()),
                "a non-zero horizontal direction (z = 0)",
            ));
        }
        check_non_negative("static_friction", self.static_friction)?;
        check_non_negative("rolling_friction", self.rolling_friction)?;
        if self.rolling_friction > self.static_friction {
            return Err(ParamError::new(
                "rolling_friction",
                self.rolling_friction,
                format!("at most static_friction ({})", self.static_friction),
            ));
        }
        Ok(())
    }
}

/// The tool and the environment it touches.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactToolParams {
    /// The tool.
    pub tool: ToolParams,
    /// The surfaces.
    pub surfaces: Vec<Surface>,
    /// The cart, if a surface rides on one.
    pub cart: Option<Cart>,
}

impl ContactToolParams {
    /// Check the fields; errors name the field (`surfaces[1].half_extents[2]`).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.tool.validate().map_err(|e| e.within("tool"))?;
        for (i, s) in self.surfaces.iter().enumerate() {
            s.validate().map_err(|e| e.within(&format!("surfaces[{i}]")))?;
            if s.on_cart && self.cart.is_none() {
                return Err(ParamError::new(
                    format!("surfaces[{i}].on_cart"),
                    "true",
                    "false unless a cart is given",
                ));
            }
        }
        if let Some(c) = &self.cart {
            c.validate().map_err(|e| e.within("cart"))?;
        }
        Ok(())
    }
}

/// A contact in progress: where the disk stands on which surface (in that surface's frame, so
/// it rides along on the cart).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Index of the surface.
    pub surface: usize,
    /// `C` in the surface's frame (columns `o, t, n`).
    pub frame_s: Matrix3<f64>,
    /// The disk's centre on the surface (surface frame).
    pub anchor_s: Vector3<f64>,
    /// The disk's orientation (surface frame).
    pub disk_s: UnitQuaternion<f64>,
    /// Whether the disk is sliding (the tangential limit active at the last step).
    pub slipping: bool,
    /// Whether the disk is twisting (the torsional limit active).
    pub twisting: bool,
    /// Whether the disk rides on an edge (the tilt limit active).
    pub on_edge: bool,
    /// Distance the disk has slid over this contact (m).
    pub slip_distance: f64,
}

/// State of the vehicle with its tool: the vehicle, the cart `[s, ṡ]` along its axis, the
/// contact, and whether the cart moves (with the direction it broke away in).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactToolState {
    /// The vehicle.
    pub vehicle: MultirotorState,
    /// The cart's displacement and speed along its axis (m, m/s).
    pub cart: Vector2<f64>,
    /// The contact, if the disk stands on a surface.
    pub contact: Option<Contact>,
    /// `0` while the cart stands; the sign of its motion while it moves.
    pub cart_moving: f64,
}

impl Manifold for ContactToolState {
    type Tangent = (MultirotorTangent, Vector2<f64>);
    #[inline]
    fn retract(&self, d: &Self::Tangent) -> Self {
        Self { vehicle: self.vehicle.retract(&d.0), cart: self.cart + d.1, ..*self }
    }
    #[inline]
    fn dexp_inv(&self, delta: &Self::Tangent, v: &Self::Tangent) -> Self::Tangent {
        (self.vehicle.dexp_inv(&delta.0, &v.0), v.1)
    }
    fn is_finite(&self) -> bool {
        self.vehicle.is_finite() && self.cart.iter().all(|c| c.is_finite())
    }
}

/// The tool's wrench at a state: what the disk does to the surface and the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolWrench {
    /// Whether the tool pushes on a surface (a contact, or a link end inside a plate before the
    /// contact is made).
    pub touching: bool,
    /// The surface touched.
    pub surface: Option<usize>,
    /// `C` in the world.
    pub frame: ContactFrame,
    /// Force on the object in `C` (N), limited.
    pub force_c: Vector3<f64>,
    /// Torque on the object about the disk's centre in `C` (N·m), limited.
    pub torque_c: Vector3<f64>,
    /// The spring deflections `δp` (m) and `δη` (rad) in `C`.
    pub deflection: (Vector3<f64>, Vector3<f64>),
    /// The unlimited (trial) force and torque in `C`.
    pub trial: (Vector3<f64>, Vector3<f64>),
    /// The disk's centre (m, world).
    pub point_w: Vector3<f64>,
    /// Force on the vehicle (N, world).
    pub vehicle_force_w: Vector3<f64>,
    /// Torque on the vehicle about its centre of mass (N·m, body).
    pub vehicle_torque_b: Vector3<f64>,
}

/// The vehicle with its contact tool; see the module docs.
#[derive(Debug, Clone)]
pub struct ContactTool {
    vehicle: Multirotor,
    params: ContactToolParams,
    plates: Vec<Plate>,
    cart_axis: Vector3<f64>,
}

impl ContactTool {
    /// Validate and build.
    pub fn new(vehicle: Multirotor, params: ContactToolParams) -> Result<Self, ParamError> {
        params.validate()?;
        let plates = params.surfaces.iter().map(|s| Plate::new(&s.half_extents)).collect();
        let cart_axis = params.cart.map_or(Vector3::x(), |c| c.axis.normalize());
        Ok(Self { vehicle, params, plates, cart_axis })
    }

    /// The vehicle.
    pub fn vehicle_model(&self) -> &Multirotor {
        &self.vehicle
    }

    /// The tool, surfaces and cart.
    pub fn params(&self) -> &ContactToolParams {
        &self.params
    }

    /// A state hovering at `p` with heading `yaw`, out of contact, the cart at rest.
    pub fn hover_state(&self, p: Vector3<f64>, yaw: f64) -> ContactToolState {
        let mut body = RigidBodyState::at_rest(p);
        body.q_wb = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        ContactToolState {
            vehicle: self.vehicle.state_with_rotors_at_hover(body),
            cart: Vector2::zeros(),
            contact: None,
            cart_moving: 0.0,
        }
    }

    /// The pose of surface `i` at the cart displacement `s`.
    pub fn surface_pose(&self, i: usize, s: f64) -> Isometry3<f64> {
        let surf = &self.params.surfaces[i];
        if surf.on_cart {
            let mut p = surf.pose;
            p.translation.vector += self.cart_axis * s;
            p
        } else {
            surf.pose
        }
    }

    /// The velocity of surface `i` (world) at the cart speed `ṡ`.
    fn surface_velocity(&self, i: usize, s_dot: f64) -> Vector3<f64> {
        if self.params.surfaces[i].on_cart { self.cart_axis * s_dot } else { Vector3::zeros() }
    }

    /// The link's end `e = p + R d` and its velocity (world).
    pub fn tool_point(&self, body: &RigidBodyState) -> (Vector3<f64>, Vector3<f64>) {
        let r = body.q_wb.to_rotation_matrix();
        let d = &self.params.tool.d;
        (body.p_w + r * d, body.v_w + r * body.w_b.cross(d))
    }

    /// The first surface the link's end `e` is inside, with the penetration (surface frame).
    fn penetrating(&self, e: &Vector3<f64>, s: f64) -> Option<(usize, geometry::Penetration)> {
        (0..self.plates.len()).find_map(|i| {
            let local = self.surface_pose(i, s).inverse_transform_point(&(*e).into()).coords;
            self.plates[i].penetration(&local).map(|p| (i, p))
        })
    }

    /// The tool's wrench at `x` (see the module docs).
    pub fn tool_wrench(&self, x: &ContactToolState) -> ToolWrench {
        let tool = &self.params.tool;
        let body = &x.vehicle.body;
        let r = body.q_wb.to_rotation_matrix();
        let (e, e_dot) = self.tool_point(body);
        let none = ToolWrench {
            touching: false,
            surface: None,
            frame: Matrix3::identity(),
            force_c: Vector3::zeros(),
            torque_c: Vector3::zeros(),
            deflection: (Vector3::zeros(), Vector3::zeros()),
            trial: (Vector3::zeros(), Vector3::zeros()),
            point_w: e,
            vehicle_force_w: Vector3::zeros(),
            vehicle_torque_b: Vector3::zeros(),
        };
        let (surface, frame, dp, dp_dot, deta, w_c, point_w) = match &x.contact {
            Some(c) => {
                let pose = self.surface_pose(c.surface, x.cart.x);
                let rs = pose.rotation.to_rotation_matrix();
                let frame = rs.matrix() * c.frame_s;
                let a = pose.transform_point(&c.anchor_s.into()).coords;
                let v_s = self.surface_velocity(c.surface, x.cart.y);
                let disk = pose.rotation * c.disk_s;
                let deta_w = so3::log(&(body.q_wb * disk.inverse()));
                let w_w = r * body.w_b;
                (
                    c.surface,
                    frame,
                    frame.tr_mul(&(e - a)),
                    frame.tr_mul(&(e_dot - v_s)),
                    frame.tr_mul(&deta_w),
                    frame.tr_mul(&w_w),
                    a,
                )
            }
            None => match self.penetrating(&e, x.cart.x) {
                // Before the contact is made: the normal spring alone, from the penetration.
                Some((i, pen)) => {
                    let pose = self.surface_pose(i, x.cart.x);
                    let n = pose.rotation * pen.inward;
                    let frame = contact_frame(&n, &(r * tool.d));
                    let v_s = self.surface_velocity(i, x.cart.y);
                    let dp = Vector3::new(0.0, 0.0, pen.depth);
                    let dp_dot = Vector3::new(0.0, 0.0, n.dot(&(e_dot - v_s)));
                    let a = pose.transform_point(&pen.on_face.into()).coords;
                    (i, frame, dp, dp_dot, Vector3::zeros(), Vector3::zeros(), a)
                }
                None => return none,
            },
        };
        if dp.z <= 0.0 {
            return ToolWrench { surface: Some(surface), frame, deflection: (dp, deta), ..none };
        }
        let (k, c, kr, cr) = (&tool.stiffness, &tool.damping, &tool.rot_stiffness, &tool.rot_damping);
        let f_trial = k.component_mul(&dp) + c.component_mul(&dp_dot);
        let tau_trial = kr.component_mul(&deta) + cr.component_mul(&w_c);
        let fl = &tool.friction;
        let f_n = f_trial.z.max(0.0);
        let limit2 = |v: Vector2<f64>, lim: f64| {
            let m = v.norm();
            if m > lim { v * (lim / m) } else { v }
        };
        let ft = limit2(Vector2::new(f_trial.x, f_trial.y), fl.mu_s * f_n);
        let tt = limit2(Vector2::new(tau_trial.x, tau_trial.y), fl.disk_radius * f_n);
        let tn = tau_trial.z.clamp(-fl.mu_t * f_n, fl.mu_t * f_n);
        let force_c = Vector3::new(ft.x, ft.y, f_n);
        let torque_c = Vector3::new(tt.x, tt.y, tn);
        let f_w = frame * force_c;
        let t_w = frame * torque_c;
        let f_b = r.inverse_transform_vector(&f_w);
        let vehicle_torque_b = -tool.d.cross(&f_b) - r.inverse_transform_vector(&t_w);
        ToolWrench {
            touching: true,
            surface: Some(surface),
            frame,
            force_c,
            torque_c,
            deflection: (dp, deta),
            trial: (f_trial, tau_trial),
            point_w,
            vehicle_force_w: -f_w,
            vehicle_torque_b,
        }
    }

    /// The cart's acceleration along its axis under the tool's force on it `f_w` (world).
    fn cart_acceleration(&self, x: &ContactToolState, f_w: &Vector3<f64>, g: f64) -> f64 {
        let Some(cart) = &self.params.cart else { return 0.0 };
        if x.cart_moving == 0.0 {
            return 0.0;
        }
        let push = self.cart_axis.dot(f_w);
        (push - cart.rolling_friction * cart.mass * g * x.cart_moving) / cart.mass
    }

    /// The tool's push on the cart along its axis (N): the force on the object when the contact
    /// surface rides on the cart.
    fn cart_push(&self, w: &ToolWrench) -> f64 {
        match w.surface {
            Some(i) if w.touching && self.params.surfaces[i].on_cart => {
                self.cart_axis.dot(&(w.frame * w.force_c))
            }
            _ => 0.0,
        }
    }

    /// The energy of the vehicle and the springs (J): kinetic, gravitational (`g`), and the
    /// springs' `½ δpᵀ K_t δp` (normal part only while pressing) and `½ δηᵀ K_r δη`; the cart's
    /// kinetic energy. With the dampers off and the disk sticking, it is conserved.
    pub fn energy(&self, x: &ContactToolState, g: f64) -> f64 {
        let b = &x.vehicle.body;
        let p = self.vehicle.params();
        let mut e = 0.5 * p.mass * b.v_w.norm_squared()
            + 0.5 * b.w_b.dot(&(p.inertia * b.w_b))
            + p.mass * g * b.p_w.z;
        let w = self.tool_wrench(x);
        if w.touching {
            let (dp, deta) = w.deflection;
            let k = &self.params.tool.stiffness;
            e += 0.5 * (k.x * dp.x * dp.x + k.y * dp.y * dp.y + k.z * dp.z.max(0.0).powi(2));
            if x.contact.is_some() {
                e += 0.5 * deta.dot(&self.params.tool.rot_stiffness.component_mul(&deta));
            }
        }
        if let Some(c) = &self.params.cart {
            e += 0.5 * c.mass * x.cart.y * x.cart.y;
        }
        e
    }
}

impl Plant for ContactTool {
    type State = ContactToolState;

    fn derivative(
        &self,
        t: f64,
        x: &ContactToolState,
        u: &Actuation,
        env: &Environment,
    ) -> (MultirotorTangent, Vector2<f64>) {
        let w = self.tool_wrench(x);
        let mut env2 = *env;
        env2.ext.force += w.vehicle_force_w;
        env2.ext.torque += w.vehicle_torque_b;
        let dv = self.vehicle.derivative(t, &x.vehicle, u, &env2);
        let push = self.cart_push(&w) * self.cart_axis;
        let s_ddot = self.cart_acceleration(x, &push, env.gravity);
        let ds = if x.cart_moving == 0.0 { Vector2::zeros() } else { Vector2::new(x.cart.y, s_ddot) };
        (dv, ds)
    }

    fn vehicle(&self, x: &ContactToolState) -> RigidBodyState {
        x.vehicle.body
    }

    /// What the tool passes to the vehicle from the surface it touches (zero in free flight).
    fn attachment_wrench(
        &self,
        _t: f64,
        x: &ContactToolState,
        _: &Actuation,
        _: &Environment,
    ) -> Option<Wrench> {
        let w = self.tool_wrench(x);
        Some(Wrench { force: w.vehicle_force_w, torque: w.vehicle_torque_b })
    }

    fn specific_force_b(
        &self,
        t: f64,
        x: &ContactToolState,
        u: &Actuation,
        env: &Environment,
    ) -> Vector3<f64> {
        let w = self.tool_wrench(x);
        let mut env2 = *env;
        env2.ext.force += w.vehicle_force_w;
        env2.ext.torque += w.vehicle_torque_b;
        self.vehicle.specific_force_b(t, &x.vehicle, u, &env2)
    }

    fn handle_events(
        &self,
        t: f64,
        x: &mut ContactToolState,
        _u: &Actuation,
        env: &Environment,
        events: &mut Vec<PlantEvent>,
    ) {
        self.update_contact(t, x, events);
        self.update_cart(t, x, env.gravity, events);
    }

    fn check_state(&self, x: &ContactToolState) -> Result<(), ParamError> {
        if !x.is_finite() {
            return Err(ParamError::new("initial state", "not finite", "finite components"));
        }
        if x.contact.is_none() {
            let (e, _) = self.tool_point(&x.vehicle.body);
            if let Some((i, pen)) = self.penetrating(&e, x.cart.x) {
                return Err(ParamError::new(
                    "initial tool tip",
                    format!("{:.4} m inside surface {i} at {:?}", pen.depth, e.as_slice()),
                    "outside every surface (start the vehicle clear of them)",
                ));
            }
        }
        Ok(())
    }
}

impl ContactTool {
    /// Touchdown, detachment and the return mapping of the friction limits (after a step).
    fn update_contact(&self, t: f64, x: &mut ContactToolState, events: &mut Vec<PlantEvent>) {
        let body = x.vehicle.body;
        let (e, e_dot) = self.tool_point(&body);
        let Some(mut c) = x.contact else {
            if let Some((i, pen)) = self.penetrating(&e, x.cart.x) {
                let pose = self.surface_pose(i, x.cart.x);
                let r = body.q_wb.to_rotation_matrix();
                let n_w = pose.rotation * pen.inward;
                let frame_w = contact_frame(&n_w, &(r * self.params.tool.d));
                let rel = e_dot - self.surface_velocity(i, x.cart.y);
                let speed = n_w.dot(&rel);
                // The tip crossed the face during the step: put the disk where it crossed
                // (back along the tip's path by depth / speed), so the tangential springs start
                // from rest at the crossing, as the normal one did (capped at 10 depths for
                // grazing arrivals).
                let back = if speed > 0.0 {
                    let along = (rel - n_w * speed) * (pen.depth / speed);
                    let cap = 10.0 * pen.depth;
                    if along.norm() > cap { along * (cap / along.norm()) } else { along }
                } else {
                    Vector3::zeros()
                };
                x.contact = Some(Contact {
                    surface: i,
                    frame_s: pose.rotation.to_rotation_matrix().matrix().tr_mul(&frame_w),
                    anchor_s: pen.on_face - pose.rotation.inverse() * back,
                    disk_s: pose.rotation.inverse() * body.q_wb,
                    slipping: false,
                    twisting: false,
                    on_edge: false,
                    slip_distance: 0.0,
                });
                events.push(
                    PlantEvent::new(
                        "tool_contact",
                        format!("the tool touched surface {i} at t = {t:.3} s at {speed:.3} m/s"),
                    )
                    .with("surface", i as f64)
                    .with("normal_speed_mps", speed),
                );
            }
            return;
        };
        let w = self.tool_wrench(x);
        let pose = self.surface_pose(c.surface, x.cart.x);
        let (dp, deta) = w.deflection;
        let n_s = c.frame_s.column(2).into_owned();
        let on_face = self.plates[c.surface].on_face(&c.anchor_s, &n_s, 1e-9);
        if dp.z <= 0.0 || !on_face {
            let why = if on_face { "lifted off" } else { "slid off the edge" };
            x.contact = None;
            events.push(
                PlantEvent::new(
                    "tool_detach",
                    format!("the tool {why} of surface {} at t = {t:.3} s", c.surface),
                )
                .with("surface", c.surface as f64)
                .with("slip_distance_m", c.slip_distance),
            );
            return;
        }
        let tool = &self.params.tool;
        let (f_trial, tau_trial) = w.trial;
        let fl = &tool.friction;
        let f_n = w.force_c.z;
        let frame_w = w.frame;
        // Sliding: move the anchor so that the tangential springs give the limited force.
        let ft_trial = Vector2::new(f_trial.x, f_trial.y);
        let slipping = ft_trial.norm() > fl.mu_s * f_n;
        if slipping {
            let k = &tool.stiffness;
            let damping = Vector2::new(f_trial.x - k.x * dp.x, f_trial.y - k.y * dp.y);
            let target = Vector2::new((w.force_c.x - damping.x) / k.x, (w.force_c.y - damping.y) / k.y);
            let shift_c = Vector3::new(dp.x - target.x, dp.y - target.y, 0.0);
            let shift_s = pose.rotation.inverse() * (frame_w * shift_c);
            c.anchor_s += shift_s;
            c.slip_distance += shift_c.norm();
            if !c.slipping {
                events.push(
                    PlantEvent::new("tool_slip", format!("the tool started sliding at t = {t:.3} s"))
                        .with("tangential_N", ft_trial.norm())
                        .with("normal_N", f_n),
                );
            }
        }
        c.slipping = slipping;
        // Twisting and rolling onto an edge: turn the disk so that the joint's springs give the
        // limited torque.
        let twisting = tau_trial.z.abs() > fl.mu_t * f_n;
        let tt_trial = Vector2::new(tau_trial.x, tau_trial.y);
        let on_edge = tt_trial.norm() > fl.disk_radius * f_n;
        if twisting || on_edge {
            let kr = &tool.rot_stiffness;
            let damping = tau_trial - kr.component_mul(&deta);
            let target = (w.torque_c - damping).component_div(kr);
            let mut deta_new = deta;
            if on_edge {
                deta_new.x = target.x;
                deta_new.y = target.y;
            }
            if twisting {
                deta_new.z = target.z;
            }
            // R = Exp(δη_w) R_D, so the disk that gives δη' is Exp(−δη'_w) R.
            let disk_w = so3::exp(&(-(frame_w * deta_new))) * body.q_wb;
            c.disk_s = pose.rotation.inverse() * disk_w;
            if twisting && !c.twisting {
                events.push(PlantEvent::new(
                    "tool_twist",
                    format!("the disk started twisting at t = {t:.3} s"),
                ));
            }
            if on_edge && !c.on_edge {
                events.push(
                    PlantEvent::new("disk_edge", format!("the disk rolled onto its edge at t = {t:.3} s"))
                        .with("tilt_torque_Nm", tt_trial.norm())
                        .with("normal_N", f_n),
                );
            }
        }
        c.twisting = twisting;
        c.on_edge = on_edge;
        x.contact = Some(c);
    }

    /// The cart's breakaway and stop (after a step).
    fn update_cart(&self, t: f64, x: &mut ContactToolState, g: f64, events: &mut Vec<PlantEvent>) {
        let Some(cart) = &self.params.cart else { return };
        let push = self.cart_push(&self.tool_wrench(x));
        let hold = cart.static_friction * cart.mass * g;
        if x.cart_moving == 0.0 {
            if push.abs() > hold {
                x.cart_moving = push.signum();
                events.push(
                    PlantEvent::new("cart_breakaway", format!("the cart broke away at t = {t:.3} s"))
                        .with("push_N", push),
                );
            }
        } else if x.cart.y * x.cart_moving <= 0.0 && push.abs() <= hold {
            x.cart_moving = 0.0;
            x.cart.y = 0.0;
            events.push(
                PlantEvent::new(
                    "cart_stop",
                    format!("the cart stopped at t = {t:.3} s at {:.3} m", x.cart.x),
                )
                .with("displacement_m", x.cart.x),
            );
        }
    }
}

impl DescribeVehicle for ContactTool {
    fn description(&self) -> VehicleDescription {
        self.vehicle.description()
    }
}

impl Provides<ContactSignal> for ContactTool {
    fn signal(&self, _t: f64, x: &ContactToolState) -> ContactMeasurement {
        let w = self.tool_wrench(x);
        ContactMeasurement {
            in_contact: x.contact.is_some() && w.touching,
            force_c: w.force_c,
            torque_c: w.torque_c,
            frame: w.frame,
            point_w: w.point_w,
        }
    }
}

// No batched field yet: in a campaign its runs fly one by one.
hitch_core::unbatched!(ContactTool);

#[cfg(test)]
mod tests;
