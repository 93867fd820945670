//! `[contact]`: the vehicle with a passive compliant contact tool (`plant.kind = "contact"`,
//! [`hitch_dynamics::contact_tool`]), teleoperated through the haptic master by a scripted
//! operator and flown by the parallel position/force controller (`controller.type =
//! "parallel_force"`, [`hitch_control::force_control`]; Mohammadi et al., Applied Sciences 2021).
//!
//! ```toml
//! [plant]
//! kind = "contact"
//! [vehicle]
//! preset = "generic_1kg"
//! mass = 1.05                     # the quadrotor and its tool
//! [controller]
//! type = "parallel_force"
//! [contact]
//! tip_start = [0.5, 0.0, 0.85]    # the tool's tip at t = 0 (the vehicle hovers a tool's arm behind)
//! [contact.tool]                  # ToolParams::mohammadi2021 unless given
//! d = [0.5, 0.0, 0.2]
//! [[contact.surfaces]]            # boxes: centre, half extents, heading; on_cart rides the cart
//! center = [1.01, 0.0, 0.85]
//! half_extents = [0.01, 0.075, 0.075]
//! [contact.cart]                  # optional: mass, axis, static_friction, rolling_friction
//! [contact.force]                 # the force loop: kpf, kif, integral_limit, epsilon, zero_band,
//! kpf = [0.1, 0.1, 0.1]           # k_position, k_force, max_force, observer_gain (no sensor)
//! [contact.sensor]                # hitch_scenario::families::contact::ForceTorqueSensor
//! force_std = 0.02
//! [contact.device]                # hitch_scenario::families::contact::MasterDevice
//! delay = 0.0                     # s: the master–slave channel's delay, each way
//! [contact.operator]              # hitch_scenario::families::contact::Operator: goal, home, speed, press, ...
//! goal = [1.0, 0.0, 0.85]
//! home = [0.5, 0.0, 0.85]
//! ```
//!
//! The force loop's defaults are `hitch-validation`'s stationary-object case's (PI 0.1 m/N and
//! 0.15, 0.15, 0.3 m/(N·s) on `o, t, n`, 20 N·s of integral, `ε` 0.2 N over a 0.06 N floor, `K_p^f` 3 1/s, `K_f^f` 40 N/m,
//! at most 6 N); the cascade's gains are [`CascadeGains::for_inertia`] of the vehicle. Every run
//! adds the contact probe's metrics ([`crate::families::contact::ContactProbe`]).
//!
//! With `hitch run --live` a person takes the handle from the script: a viewer's Teleop twist
//! (or `hitch.OperatorCommand`) is the tip velocity they ask, held on the handle as `v / K_p^f`
//! (in contact the controller reads that displacement as a force, as it reads a hand), within
//! `[operator]`'s bounds and dead-man timeout ([`Teleoperator::with_operator`]); `--replay LOG`
//! flies the session again. `device.delay` delays the commands to the controller and the
//! force and velocity fed back to the hand alike, scripted or live.

mod probe;
mod sensor;
mod teleop;
pub use probe::ContactProbe;
pub use sensor::ForceTorqueSensor;
pub use teleop::{ForceKey, MasterDevice, Operator, Phase, Teleoperator};

use crate::Scenario;
use crate::fields::{at, v3};
use crate::prepared::PreparedRun;
use crate::registry::{ControllerInfo, Family, LoadContext, MatrixSpec, Section, Setup};
use hitch_control::force_control::{
    CascadeGains, ForceControlParams, ParallelForceControl, PositionCascade, ReleaseAnchor, ReleaseIntegral,
};
use hitch_control::prelude::*;
use hitch_control::wrench_observer::MomentumObserver;
use hitch_core::contact::FrictionLimits;
use hitch_core::error::{check_positive, check_vec3};
use hitch_core::{ParamError, RigidBodyState};
use hitch_dynamics::Multirotor;
use hitch_dynamics::contact_tool::{
    Cart, ContactTool, ContactToolParams, ContactToolState, Surface, ToolParams,
};
use hitch_sim::SimError;
use hitch_sim::harness::{RunResult, Simulation};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// `[contact]`; see the module docs.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// The tool's tip at the start (m, world).
    pub tip_start: [f64; 3],
    /// The tool.
    #[serde(default)]
    pub tool: ToolSpec,
    /// The surfaces.
    pub surfaces: Vec<SurfaceSpec>,
    /// The cart.
    #[serde(default)]
    pub cart: Option<CartSpec>,
    /// The force loop.
    #[serde(default)]
    pub force: ForceSpec,
    /// The force/torque sensor.
    #[serde(default)]
    pub sensor: ForceTorqueSensor,
    /// The haptic master device.
    #[serde(default)]
    pub device: MasterDevice,
    /// The operator's script (the parallel force controller's; its defaults when absent).
    #[serde(default)]
    pub operator: Operator,
}

/// `[contact.tool]`: [`ToolParams`] field by field (defaults [`ToolParams::mohammadi2021`]).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ToolSpec {
    /// Arm (m, body).
    pub d: [f64; 3],
    /// `[k_to, k_tt, k_tn]` (N/m).
    pub stiffness: [f64; 3],
    /// Linear damping (N·s/m).
    pub damping: [f64; 3],
    /// `[k_ro, k_rt, k_rn]` (N·m/rad).
    pub rot_stiffness: [f64; 3],
    /// Rotational damping (N·m·s/rad).
    pub rot_damping: [f64; 3],
    /// `μ_s`.
    pub mu_s: f64,
    /// `μ_t` (m).
    pub mu_t: f64,
    /// Disk radius (m).
    pub disk_radius: f64,
}

impl Default for ToolSpec {
    fn default() -> Self {
        let t = ToolParams::mohammadi2021();
        let a = |v: Vector3<f64>| [v.x, v.y, v.z];
        Self {
            d: a(t.d),
            stiffness: a(t.stiffness),
            damping: a(t.damping),
            rot_stiffness: a(t.rot_stiffness),
            rot_damping: a(t.rot_damping),
            mu_s: t.friction.mu_s,
            mu_t: t.friction.mu_t,
            disk_radius: t.friction.disk_radius,
        }
    }
}

impl ToolSpec {
    fn params(&self) -> ToolParams {
        ToolParams {
            d: v3(self.d),
            stiffness: v3(self.stiffness),
            damping: v3(self.damping),
            rot_stiffness: v3(self.rot_stiffness),
            rot_damping: v3(self.rot_damping),
            friction: FrictionLimits { mu_s: self.mu_s, mu_t: self.mu_t, disk_radius: self.disk_radius },
        }
    }
}

/// `[[contact.surfaces]]`: a box.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    /// Centre (m, world; for a surface on the cart, at the cart's start).
    pub center: [f64; 3],
    /// Half extents (m).
    pub half_extents: [f64; 3],
    /// Heading about the vertical (deg).
    #[serde(default)]
    pub yaw_deg: f64,
    /// Whether it rides on the cart.
    #[serde(default)]
    pub on_cart: bool,
}

/// `[contact.cart]`: [`Cart`].
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CartSpec {
    /// Mass (kg).
    pub mass: f64,
    /// Rolling direction (horizontal).
    pub axis: [f64; 3],
    /// Static friction coefficient of the wheels.
    pub static_friction: f64,
    /// Rolling-friction coefficient.
    pub rolling_friction: f64,
}

/// `[contact.force]`: the force loop ([`ForceControlParams`], per-axis gains).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceSpec {
    /// PI proportional gains on `[o, t, n]` (m/N).
    pub kpf: [f64; 3],
    /// PI integral gains (m/(N·s)).
    pub kif: [f64; 3],
    /// Integral bound (N·s).
    pub integral_limit: f64,
    /// The contact switch's `ε` (N).
    pub epsilon: f64,
    /// The switch's zero band (N).
    pub zero_band: f64,
    /// `K_p^f` (1/s).
    pub k_position: f64,
    /// `K_f^f` (N/m).
    pub k_force: f64,
    /// Largest force command (N).
    pub max_force: f64,
    /// Close the loop on a wrench observer of this gain (1/s) instead of the sensor.
    pub observer_gain: Option<f64>,
    /// Where the free-flight command restarts at a release: `"tip"` (hitch's) or
    /// `"contact_start"` (the paper's eq. 8; [`hitch_control::force_control::ReleaseAnchor`]).
    pub release_anchor: AnchorSpec,
    /// What the force loop's integral does at a release: `"drain"` (hitch's) or `"keep"` (the
    /// paper's eq. 12; [`hitch_control::force_control::ReleaseIntegral`]).
    pub release_integral: IntegralSpec,
}

/// `contact.force.release_integral`; see [`hitch_control::force_control::ReleaseIntegral`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegralSpec {
    /// Emptied at the release (hitch's).
    Drain,
    /// Kept (the paper's eq. 12).
    Keep,
}

/// `contact.force.release_anchor`; see [`hitch_control::force_control::ReleaseAnchor`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AnchorSpec {
    /// At the tip (hitch's).
    Tip,
    /// Where the contact began (the paper's eq. 8).
    ContactStart,
}

impl Default for ForceSpec {
    fn default() -> Self {
        Self {
            kpf: [0.1; 3],
            kif: [0.15, 0.15, 0.3],
            integral_limit: 20.0,
            epsilon: 0.2,
            zero_band: 0.06,
            k_position: 3.0,
            k_force: 40.0,
            max_force: 6.0,
            observer_gain: None,
            release_anchor: AnchorSpec::Tip,
            release_integral: IntegralSpec::Drain,
        }
    }
}

/// A validated `[contact]` section.
#[derive(Debug, Clone)]
pub struct ContactSetup {
    /// The plant.
    pub plant: ContactTool,
    /// The initial state.
    pub x0: ContactToolState,
    /// The force loop.
    pub force: ForceControlParams,
    /// The section as loaded.
    pub spec: ContactSpec,
    /// Whether the parallel force controller flies it (else a generic stack on the vehicle,
    /// following `[reference]`).
    pub own: bool,
}

impl ContactSpec {
    /// Validate against the vehicle.
    pub fn build(&self, vehicle: &hitch_dynamics::MultirotorParams) -> Result<ContactSetup, SimError> {
        let tool = self.tool.params();
        tool.validate().map_err(|mut e| {
            // The file gives the friction's fields beside the others.
            if let Some(f) = e.field.strip_prefix("friction.") {
                e.field = f.to_string();
            }
            SimError::Param(e.within("contact.tool"))
        })?;
        for (i, s) in self.surfaces.iter().enumerate() {
            // Named as the file names it (the geometry would name its pose's rotation).
            hitch_core::error::check_vec3(&format!("contact.surfaces[{i}].center"), &v3(s.center), false)?;
            hitch_core::error::check_finite(&format!("contact.surfaces[{i}].yaw_deg"), s.yaw_deg)?;
        }
        let surfaces: Vec<Surface> = self
            .surfaces
            .iter()
            .map(|s| Surface {
                half_extents: v3(s.half_extents),
                pose: Isometry3::from_parts(
                    Translation3::from(v3(s.center)),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, s.yaw_deg.to_radians()),
                ),
                on_cart: s.on_cart,
            })
            .collect();
        if surfaces.is_empty() {
            return Err(
                ParamError::new("contact.surfaces", "empty", "at least one [[contact.surfaces]]").into()
            );
        }
        let cart = self.cart.map(|c| Cart {
            mass: c.mass,
            axis: v3(c.axis),
            static_friction: c.static_friction,
            rolling_friction: c.rolling_friction,
        });
        let params = ContactToolParams { tool, surfaces, cart };
        let quad = Multirotor::new(vehicle.clone()).map_err(at("vehicle"))?;
        let plant = ContactTool::new(quad, params).map_err(at("contact"))?;
        let tip = v3(self.tip_start);
        check_vec3("contact.tip_start", &tip, false)?;
        let x0 = plant.hover_state(tip - tool.d, 0.0);
        use hitch_core::Plant;
        plant.check_state(&x0).map_err(|e| {
            // The tip's start is the file's `tip_start`; the plant's check names its own words.
            SimError::Param(ParamError::new(
                "contact.tip_start",
                format!("{:?}: {}", self.tip_start, e.value),
                e.expected,
            ))
        })?;
        self.sensor.validate().map_err(at("contact.sensor"))?;
        let f = &self.force;
        check_positive("contact.force.k_position", f.k_position)?;
        check_positive("contact.force.k_force", f.k_force)?;
        let force = ForceControlParams {
            k_position: Matrix3::identity() * f.k_position,
            k_force: Matrix3::identity() * f.k_force,
            kpf: v3(f.kpf),
            kif: v3(f.kif),
            integral_limit: f.integral_limit,
            epsilon: f.epsilon,
            zero_band: f.zero_band,
            friction: tool.friction,
            d: tool.d,
            max_force: f.max_force,
            release_anchor: match f.release_anchor {
                AnchorSpec::Tip => ReleaseAnchor::Tip,
                AnchorSpec::ContactStart => ReleaseAnchor::ContactStart,
            },
            release_integral: match f.release_integral {
                IntegralSpec::Drain => ReleaseIntegral::Drain,
                IntegralSpec::Keep => ReleaseIntegral::Keep,
            },
        };
        force.validate().map_err(at("contact.force"))?;
        if let Some(k) = f.observer_gain {
            check_positive("contact.force.observer_gain", k)?;
        }
        // The device and the script (a press beyond the controller's bound is refused by name).
        Teleoperator::new(
            self.device,
            self.operator.clone(),
            Vector3::repeat(f.k_position),
            Vector3::repeat(f.k_force),
            f.max_force,
        )
        .map_err(at("contact"))?;
        Ok(ContactSetup { plant, x0, force, spec: self.clone(), own: true })
    }
}

impl ContactSetup {
    /// The contact tool under the parallel position/force controller, teleoperated.
    fn run_contact(&self, sc: &Scenario, mut opts: crate::RunOptions) -> Result<RunResult, SimError> {
        let (setup, spec) = (self, &self.spec);
        let p = &sc.params;
        let quad = setup.plant.vehicle_model();
        let actuate = sc.actuate(quad.layout())?;
        let mut model =
            VehicleModel::new(sc.file.controller.model_mass.unwrap_or(p.mass), p.inertia.diagonal())
                .map_err(at("controller"))?;
        model.gravity = sc.gravity;
        let cascade = PositionCascade::new(model, CascadeGains::for_inertia(&p.inertia.diagonal()))
            .map_err(at("controller"))?;
        let mut pfc = ParallelForceControl::new(cascade, setup.force).map_err(at("contact.force"))?;
        if let Some(k) = spec.force.observer_gain {
            pfc = pfc.with_observer(MomentumObserver::new(model, k, k).map_err(at("contact.force"))?);
        }
        let f = &spec.force;
        let teleop = Teleoperator::new(
            spec.device,
            spec.operator.clone(),
            Vector3::repeat(f.k_position),
            Vector3::repeat(f.k_force),
            f.max_force,
        )
        .map_err(at("contact"))?;
        // A person at the handle (a live viewer's commands, a log's replayed), or the script.
        let teleop = match opts.operator.take() {
            Some(source) => teleop.with_operator(source, sc.file.operator.config()?),
            None => teleop,
        };
        let cfg = sc.run_config(&opts);
        let b = Simulation::builder(setup.plant.clone(), pfc.then(actuate), teleop)
            .aux(spec.sensor)
            .probe(ContactProbe::new(setup.force.friction))
            .disturbances(sc.disturbances.clone())
            .config(cfg);
        sc.with_options(b, opts).build()?.run(setup.x0)
    }
}

/// The contact-tool family: `plant.kind = "contact"`, `[contact]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactFamily;

impl Family for ContactFamily {
    fn kind(&self) -> &'static str {
        "contact"
    }
    fn summary(&self) -> &'static str {
        "a multirotor with a passive compliant tool pushing on surfaces, teleoperated (Mohammadi et al. 2021)"
    }
    fn signals(&self) -> &'static [&'static str] {
        &["contact_wrench"]
    }
    fn controllers(&self) -> Vec<ControllerInfo> {
        vec![ControllerInfo {
            name: "parallel_force",
            needs: &["contact_wrench"],
            summary: "the paper's parallel position/force control with the friction-cone projection, teleoperated",
        }]
    }
    fn default_controller(&self) -> &'static str {
        "parallel_force"
    }
    fn load(&self, cx: &LoadContext<'_>, section: Section<'_>) -> Result<Box<dyn Setup>, SimError> {
        let spec: ContactSpec = section.require(self.kind())?;
        if cx.own_controller && cx.file.estimator.kind != "truth" {
            return Err(ParamError::new(
                "estimator.type",
                format!("{:?}", cx.file.estimator.kind),
                "\"truth\" for the contact plant (the paper's Vicon)",
            )
            .into());
        }
        let mut setup = spec.build(cx.params)?;
        if cx.own_controller {
            // The force loop may press with up to `max_force` against a surface facing any way:
            // at worst (a ceiling) on top of the weight.
            crate::check_lift(
                "contact.force.max_force",
                format!("{} N", spec.force.max_force),
                "hovering while pressing with the largest force command",
                cx.params.mass * cx.gravity + spec.force.max_force,
                cx.params,
            )?;
        }
        setup.own = cx.own_controller;
        Ok(Box::new(setup))
    }
    fn matrix(&self) -> Option<MatrixSpec> {
        Some(MatrixSpec { scenario: include_str!("matrix.toml"), saturating: Vec::new() })
    }
}

impl Setup for ContactSetup {
    fn section(&self) -> Option<toml::Value> {
        toml::Value::try_from(&self.spec).ok()
    }
    fn start(&self) -> Option<RigidBodyState> {
        Some(self.x0.vehicle.body)
    }
    fn own_reference(&self) -> Option<(crate::AnyReference, String)> {
        self.own.then(|| {
            let hover = hitch_trajectory::Hover { p: self.x0.vehicle.body.p_w, yaw: 0.0 };
            (crate::AnyReference::Hover(hover), "the operator ([contact.operator])".to_string())
        })
    }
    fn prepare(&self, sc: &Scenario, opts: crate::RunOptions) -> Result<Box<dyn PreparedRun>, SimError> {
        if !self.own {
            // A generic stack flies the vehicle on its [reference]; the tool touches what it
            // meets on the way, and the contact probe scores it.
            let probe = ContactProbe::new(self.force.friction);
            return sc.generic_run(self.plant.clone(), self.x0, sc.reference.clone(), probe, opts);
        }
        let (me, sc) = (self.clone(), sc.clone());
        Ok(crate::prepared::lazy(move || me.run_contact(&sc, opts)))
    }
    /// Zero in free flight (the tool's link is massless); `None` when the tool touches a
    /// surface with the vehicle level at `p` (the steady force then depends on the contact).
    fn rest_force(&self, _scenario: &Scenario, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        let touching = self.plant.tool_wrench(&self.plant.hover_state(*p, 0.0)).touching;
        (!touching).then(Vector3::zeros)
    }
}
