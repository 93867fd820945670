//! The contact-tool cases (Mohammadi, Bicego, Franchi, Barcelli & Prattichizzo, *Aerial
//! Tele-Manipulation with Passive Tool via Parallel Position/Force Control*, Applied Sciences
//! 11, 8955, 2021, Sec. 5; "the paper"): the operator, through the haptic master, flies the
//! tool to an object, presses with a time-varying force, releases and flies back.
//!
//! Our setup, within the paper's (Sec. 5.1): the 1.0 kg quadrotor with its 0.05 kg tool as the
//! `generic_1kg` vehicle at 1.05 kg (drag off), the tool arm `d = [0.5, 0, 0.2]` m, the tool of
//! [`ToolParams::mohammadi2021`], every loop at 100 Hz (the paper's), physics at 1 kHz. The
//! stationary object is a 0.15 m × 0.15 m plate whose face is 1.0 m ahead of the vehicle's
//! start and 0.85 m up (the paper's `[1.0, 0, −0.85]` in its z-down frame), faced by the tool;
//! the vehicle starts hovering with the tool's tip 0.5 m from it. The propellers' "AC part" is
//! a 0.05 N, 25 Hz force on the vehicle (our choice: the paper names it, not its size).
//!
//! **Scoring.** The force error is the press's: from 1 s after the contact function switches
//! on (the docking transient, reported apart as `docking_*`) to the operator's release command
//! (after it, `release_*` and `release_time_s`); see
//! [`hitch_scenario::families::contact::ContactProbe`].
//!
//! **Towards the paper's 0.11 N.** On the paced press ([`Operator::paced`], hitch's reading of
//! a person: 0.1 N/s with holds) hitch tracks to 0.065 N mean and 0.32 N max over the press
//! (the paper: 0.11 N and 0.51 N); on the default operator's unbroken 0.17–0.33 N/s ramps to
//! 0.22 N and 0.45 N (`contact.stationary_ramps`, not held to the paper). What it took, each
//! measured on the stationary object (`mean / max` over the press):
//!
//! - **The `t` axis through the yaw.** Eq. (14) turns `u_t` into yaw by the tip's lever, but
//!   eq. (6)'s `−R d` with the current `R` moves the position command with every turn so that
//!   the tip stays put: the turn reached `f_t` only through the joint's torsion (`d_o k_rn /
//!   |d|² ≈ 0.17 N/rad`, eq. 13, capped by the disk's torsional friction at about 0.03 N), the
//!   integral wound up, and any press held with a force along the plate lost the contact
//!   within 8 s. The arm in eq. (6) is now taken at the yaw the contact began with
//!   (`hitch_control::force_control`).
//! - **The torque reserve's feedback.** Eq. (10)'s sum of the torque's normal force and the
//!   command's fed back (push, tilt, joint torque, more push: 2 N became 3.7 N); the projection
//!   now takes eq. (3)'s bounds apart (`hitch_core::contact::FrictionLimits::project`).
//! - **The loop's speed.** The normal axis's velocity constant `m k_p k_if / (1 + m k_p
//!   k_pf)` is 0.44 1/s at `k_if = 0.15`; on the paced press `k_if,n` 0.3 (0.89 1/s) gives
//!   0.065 / 0.32 N, 0.45 gives 0.060 / 0.26 N, 0.6 gives 0.086 / 0.24 N (less damped) and
//!   0.75 (2.2 1/s) rocks the docked vehicle off the plate: the shipped 0.3 keeps a factor 2.5
//!   to the loss. The 2.5 1/s is beyond it, and a faster cascade (3 rad/s) lost the
//!   contact with any force gain raised. The tangential axes gain nothing from more (0.3:
//!   0.058 / 0.34 N, 0.45: 0.10 / 0.36 N).
//! - **The operator.** The same gains on the unbroken ramps: 0.22 / 0.45 N, the loop's lag.

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun};
use hitch_control::force_control::{
    CascadeGains, ForceControlParams, ParallelForceControl, PositionCascade, ReleaseAnchor, ReleaseIntegral,
    ToolModel, master_stability,
};
use hitch_control::prelude::*;
use hitch_control::wrench_observer::MomentumObserver;
use hitch_core::contact::FrictionLimits;
use hitch_dynamics::contact_tool::{Cart, ContactTool, ContactToolParams, Surface, ToolParams};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_scenario::families::contact::{
    ContactProbe, ForceTorqueSensor, MasterDevice, Operator, Teleoperator,
};
use hitch_sim::RunResult;
use hitch_sim::disturbance::{Disturbances, ForceProfile};
use hitch_sim::harness::{SimConfig, Simulation};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use serde_json::json;
use std::path::Path;

/// The vehicle: `generic_1kg` carrying the tool (1.05 kg), drag off.
pub fn vehicle() -> MultirotorParams {
    MultirotorParams { mass: 1.05, drag_quadratic: Vector3::zeros(), ..params::generic_1kg() }
}

/// The plate's face centre (m): 1.0 m ahead of the start, 0.85 m up.
pub const PLATE_FACE: [f64; 3] = [1.0, 0.0, 0.85];

/// The stationary plate: 0.15 m × 0.15 m, 2 cm thick, its face at [`PLATE_FACE`] facing −x.
pub fn plate() -> Surface {
    Surface {
        half_extents: Vector3::new(0.01, 0.075, 0.075),
        pose: Isometry3::from_parts(
            Translation3::new(PLATE_FACE[0] + 0.01, PLATE_FACE[1], PLATE_FACE[2]),
            UnitQuaternion::identity(),
        ),
        on_cart: false,
    }
}

/// `K_p^f` (1/s per axis) and `K_f^f` (N/m per axis of `C`): 8 cm of handle give 0.24 m/s in
/// free flight and 3.2 N in contact.
pub const K_POSITION: f64 = 3.0;
/// See [`K_POSITION`].
pub const K_FORCE: f64 = 40.0;

/// The force controller's parameters: the PI on the force error, 0.1 m/N on every axis and
/// 0.15, 0.15, 0.3 m/(N·s) on `o, t, n` (the normal axis's velocity constant `m k_p k_if /
/// (1 + m k_p k_pf)` is 0.89 1/s; 0.75 on `n` rocks the docked vehicle off the plate, as
/// pitching to push swings the tip, 0.5 m ahead of the centre of mass, against it, which the
/// paper's decoupled analysis, eqs. 30–34, leaves out: the module docs have the figures), 20 N·s of
/// integral (3 m of position command, for the 6 N the commands may reach through the position
/// loop's 4.2 N/m and for following a pushed cart; the integral is emptied at the release),
/// `ε = 0.2 N` with a 0.06 N noise floor (3 σ of the sensor), the tool's own friction model, at
/// most 6 N.
pub fn force_params(tool: &ToolParams) -> ForceControlParams {
    ForceControlParams {
        k_position: Matrix3::identity() * K_POSITION,
        k_force: Matrix3::identity() * K_FORCE,
        kpf: Vector3::repeat(0.1),
        kif: Vector3::new(0.15, 0.15, 0.3),
        integral_limit: 20.0,
        epsilon: 0.2,
        zero_band: 0.06,
        friction: tool.friction,
        d: tool.d,
        max_force: 6.0,
        release_anchor: ReleaseAnchor::Tip,
        release_integral: ReleaseIntegral::Drain,
    }
}

/// A contact run and the probe's force errors `(t, |f − f_d|)` in contact (N).
pub struct ContactRun {
    /// The run.
    pub run: RunResult,
    /// The force errors.
    pub force_errors: Vec<(f64, f64)>,
    /// The vehicle's position at the end (m).
    pub final_position: Vector3<f64>,
}

/// Fly the stationary-object experiment with `operator` for `duration` seconds.
pub fn stationary_object(
    duration: f64,
    operator: Operator,
    mcap: Option<&Path>,
) -> Result<ContactRun, ValidationError> {
    fly(&Setup::plate(), duration, operator, mcap)
}

/// Everything a contact case flies with but the operator: the scene, the tool, the force
/// controller's parameters, the position cascade's gains, and the wrench observer's gain when
/// the force loop is closed on the observer instead of the force sensor.
#[derive(Debug, Clone)]
pub struct Setup {
    /// What the tool touches.
    pub scene: Scene,
    /// The tool.
    pub tool: ToolParams,
    /// The force controller's parameters.
    pub force: ForceControlParams,
    /// The position cascade's gains.
    pub cascade: CascadeGains,
    /// The wrench observer's gain (1/s), when the force loop runs on it.
    pub observer_gain: Option<f64>,
}

impl Setup {
    /// The stationary plate with the paper's tool, [`force_params`] and
    /// [`CascadeGains::for_inertia`] of the vehicle, on the force sensor.
    pub fn plate() -> Self {
        let tool = ToolParams::mohammadi2021();
        Self {
            scene: Scene::plate(),
            tool,
            force: force_params(&tool),
            cascade: CascadeGains::for_inertia(&vehicle().inertia.diagonal()),
            observer_gain: None,
        }
    }
}

/// What the tool touches: the surfaces, the cart, and where the tip starts (m).
#[derive(Debug, Clone)]
pub struct Scene {
    /// The surfaces.
    pub surfaces: Vec<Surface>,
    /// The cart, if one carries a surface.
    pub cart: Option<Cart>,
    /// The tool's tip at the start (m, world); the vehicle hovers a tool's arm behind it.
    pub tip_start: Vector3<f64>,
}

impl Scene {
    /// The stationary plate, the tip starting 0.5 m short of it.
    pub fn plate() -> Self {
        Self {
            surfaces: vec![plate()],
            cart: None,
            tip_start: Vector3::from(PLATE_FACE) - Vector3::new(0.5, 0.0, 0.0),
        }
    }
}

/// Fly `operator`'s script with `setup` for `duration` seconds (a log at `mcap`).
pub fn fly(
    setup: &Setup,
    duration: f64,
    operator: Operator,
    mcap: Option<&Path>,
) -> Result<ContactRun, ValidationError> {
    let err = |e: hitch_sim::SimError| ValidationError::Sim { case: "contact".into(), source: e };
    let perr = |e: hitch_core::ParamError| err(e.into());
    let p = vehicle();
    let (scene, tool, fp) = (&setup.scene, setup.tool, &setup.force);
    let quad = Multirotor::new(p.clone()).map_err(perr)?;
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).map_err(perr)?;
    let plant = ContactTool::new(
        quad,
        ContactToolParams { tool, surfaces: scene.surfaces.clone(), cart: scene.cart },
    )
    .map_err(perr)?;
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).map_err(perr)?;
    let cascade = PositionCascade::new(model, setup.cascade).map_err(perr)?;
    let fp = *fp;
    let mut pfc = ParallelForceControl::new(cascade, fp).map_err(perr)?;
    if let Some(k) = setup.observer_gain {
        pfc = pfc.with_observer(MomentumObserver::new(model, k, k).map_err(perr)?);
    }
    let ctrl = pfc.then(Actuate::rotors(alloc));
    let teleop = Teleoperator::new(
        MasterDevice::default(),
        operator,
        Vector3::repeat(K_POSITION),
        Vector3::repeat(K_FORCE),
        fp.max_force,
    )
    .map_err(perr)?;
    let start = scene.tip_start - tool.d;
    let x0 = plant.hover_state(start, 0.0);
    let disturbances = Disturbances {
        forces: vec![ForceProfile::Sine {
            amplitude: Vector3::new(0.05, 0.05, 0.05),
            frequency: 25.0,
            phase: 0.0,
        }],
        ..Disturbances::default()
    };
    let cfg =
        SimConfig { duration, control_period: 0.01, log_period: mcap.map(|_| 0.02), ..SimConfig::default() };
    let mut b = Simulation::builder(plant, ctrl, teleop)
        .aux(ForceTorqueSensor::default())
        .probe(ContactProbe::new(fp.friction))
        .disturbances(disturbances)
        .config(cfg);
    if let Some(m) = mcap {
        b = b.log_to(m, p.arm_length);
    }
    let mut sim = b.build().map_err(err)?;
    let run = sim.run(x0).map_err(err)?;
    let probe = &sim.probes.1;
    Ok(ContactRun {
        run,
        force_errors: probe.force_errors().to_vec(),
        final_position: probe.vehicle_position(),
    })
}

/// The friction model the cases use (the tool's).
pub fn friction() -> FrictionLimits {
    ToolParams::mohammadi2021().friction
}

/// `contact.stationary_object`: the paper's Sec. 5.2.1 with the paced operator
/// ([`Operator::paced`]: fly in at up to 0.15 m/s, press for 34 s from 0.5 N to 1.5 N at 0.1
/// N/s with holds and 0.3 N along the plate, pull away with 1 N, fly back), 60 s.
pub fn stationary_case(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    pressed_case(Operator::paced(), 60.0, mcap)
}

/// `contact.stationary_ramps`: the stationary object with the default operator's unbroken ramps
/// (0.5 N to 2 N and back with up to 0.5 N along the plate in 12 s, 0.17–0.33 N/s), 40 s.
pub fn ramps_case(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    pressed_case(Operator::default(), 40.0, mcap)
}

/// The long press of `contact.long_press`: up to 2 N over 15 s, then 0.5 N and 0.3 N along
/// the plate, held to 50 s (30 s at 2 N along the normal with the tangential load on: what the
/// torque reserve's feedback raised to 3.7 N and lost within 8 s).
pub fn long_press_operator() -> Operator {
    let key = |t: f64, force: [f64; 3]| hitch_scenario::families::contact::ForceKey { t, force };
    Operator {
        press: vec![
            key(0.0, [0.0, 0.0, 0.5]),
            key(5.0, [0.0, 0.0, 1.0]),
            key(10.0, [0.0, 0.0, 1.5]),
            key(15.0, [0.0, 0.0, 2.0]),
            key(20.0, [0.5, 0.3, 2.0]),
            key(50.0, [0.5, 0.3, 2.0]),
        ],
        ..Operator::default()
    }
}

/// `contact.long_press`: [`long_press_operator`] on the stationary object, 75 s.
pub fn long_press_case(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    pressed_case(long_press_operator(), 75.0, mcap)
}

/// The stationary object pressed by `op` for `duration` seconds, with the paper's stability
/// conditions for the gains in the details.
fn pressed_case(op: Operator, duration: f64, mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let out = stationary_object(duration, op.clone(), Some(mcap))?;
    let m = out.run.metrics.clone();
    let tool = ToolParams::mohammadi2021();
    let fp = force_params(&tool);
    let keys: Vec<_> = op.press.iter().map(|k| json!({"t_s": k.t, "force_c_N": k.force})).collect();
    // The paper's stability conditions for these gains and this tool (eqs. 34, 39, 41).
    let p = vehicle();
    let perr = |e: hitch_core::ParamError| ValidationError::Sim { case: "contact".into(), source: e.into() };
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).map_err(perr)?;
    let cascade =
        PositionCascade::new(model, CascadeGains::for_inertia(&p.inertia.diagonal())).map_err(perr)?;
    let pfc = ParallelForceControl::new(cascade, fp).map_err(perr)?;
    let d = MasterDevice::default();
    let mut checks = pfc.stability_checks(&ToolModel { stiffness: tool.stiffness }, &Vector3::x());
    checks.push(master_stability(d.k_p, d.k_d, d.k_hp, d.k_hd, d.mass, d.mass));
    let stability: Vec<_> = checks
        .iter()
        .map(|c| json!({"condition": c.name, "lhs": c.lhs, "rhs": c.rhs, "holds": c.holds()}))
        .collect();
    Ok(CaseOutput {
        metrics: m,
        runs: vec![CaseRun { label: "teleoperated press".into(), result: out.run }],
        details: json!({
            "vehicle": {"preset": "generic_1kg", "mass_kg": vehicle().mass, "drag": "none"},
            "tool": {"d_m": tool.d.as_slice(), "stiffness_N_m": tool.stiffness.as_slice(), "damping_Ns_m": tool.damping.as_slice(),
                     "rot_stiffness_Nm_rad": tool.rot_stiffness.as_slice(), "mu_s": tool.friction.mu_s, "mu_t_m": tool.friction.mu_t, "disk_radius_m": tool.friction.disk_radius},
            "plate": {"face_center_m": PLATE_FACE, "size_m": [0.15, 0.15]},
            "force_loop": {"kpf_m_N": fp.kpf.as_slice(), "kif_m_Ns": fp.kif.as_slice(), "integral_limit_Ns": fp.integral_limit, "epsilon_N": fp.epsilon, "k_position_1_s": K_POSITION, "k_force_N_m": K_FORCE},
            "operator": {"speed_m_s": op.speed, "press": keys, "release_force_N": op.release_force},
            "propeller_ripple": {"amplitude_N": 0.05, "frequency_Hz": 25.0},
            "rates_hz": {"control": 100, "physics": 1000},
            "stability_conditions": stability,
        }),
    })
}

/// The cart of `contact.movable_cart` (ours: the paper gives none): 2 kg on wheels rolling
/// along x with a static friction of 0.14 and a rolling friction of 0.12, so that the paper's
/// push of about 2.5 N (Sec. 5.2.2: a 0.5 N error, "a 20 % relative error") is what moves it:
/// it breaks away above 2.75 N and rolls against 2.35 N. Its push plate (0.15 m × 0.15 m)
/// faces the vehicle 0.5 m ahead of the tip and 0.9 m up (the paper's cart at 0.5 m and 0.9 m
/// in its z-down frame).
pub fn cart_scene() -> Scene {
    let face = Vector3::new(1.0, 0.0, 0.9);
    Scene {
        surfaces: vec![Surface {
            half_extents: Vector3::new(0.01, 0.075, 0.075),
            pose: Isometry3::from_parts(
                Translation3::new(face.x + 0.01, face.y, face.z),
                UnitQuaternion::identity(),
            ),
            on_cart: true,
        }],
        cart: Some(Cart { mass: 2.0, axis: Vector3::x(), static_friction: 0.14, rolling_friction: 0.12 }),
        tip_start: face - Vector3::new(0.5, 0.0, 0.0),
    }
}

/// The operator of `contact.movable_cart`: in at 0.15 m/s to the cart's plate, a push rising
/// from 0.5 N to 3.0 N over 8 s (0.31 N/s) until the cart rolls, easing off to 2.5 N once it
/// has moved 5 cm (as a person lets up on a rolling cart), the release once the plate has
/// travelled `travel` metres, home to the start.
pub fn cart_operator_for(travel: f64) -> Operator {
    let s = cart_scene();
    let face = s.tip_start + Vector3::new(0.5, 0.0, 0.0);
    Operator {
        goal: face.into(),
        home: s.tip_start.into(),
        press: vec![
            hitch_scenario::families::contact::ForceKey { t: 0.0, force: [0.0, 0.0, 0.5] },
            hitch_scenario::families::contact::ForceKey { t: 8.0, force: [0.0, 0.0, 3.0] },
        ],
        ease_after: Some(0.05),
        ease_force: [0.0, 0.0, 2.5],
        release_travel: Some(travel),
        ..Operator::default()
    }
}

/// [`cart_operator_for`] 1 m: the push of the paper's Fig. 8 caption ("push it 1 m away").
pub fn cart_operator() -> Operator {
    cart_operator_for(1.0)
}

/// `contact.movable_cart`: the paper's Sec. 5.2.2, 60 s, with hitch's release anchor (the tip)
/// and, beside it, the paper's (eq. 8: where the contact began) after the 1 m push and after
/// 0.5 m (the text's other reading: the cart at 0.5 m pushed "until it passed 1.0 m"), both
/// with the force loop's integral drained at the release as hitch does; and the paper's
/// literal pair, the anchor frozen and eq. (12)'s integral kept, after the 1 m push.
pub fn cart_case(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let setup = Setup { scene: cart_scene(), ..Setup::plate() };
    let out = fly(&setup, 60.0, cart_operator(), Some(mcap))?;
    let paper = Setup {
        force: ForceControlParams { release_anchor: ReleaseAnchor::ContactStart, ..setup.force },
        ..setup.clone()
    };
    let frozen = fly(&paper, 60.0, cart_operator(), None)?;
    let frozen_half = fly(&paper, 60.0, cart_operator_for(0.5), None)?;
    let literal = Setup {
        force: ForceControlParams { release_integral: ReleaseIntegral::Keep, ..paper.force },
        ..setup.clone()
    };
    let literal = fly(&literal, 60.0, cart_operator(), None)?;
    let mut m = out.run.metrics.clone();
    let get = |r: &hitch_sim::RunResult, k: &str| r.metrics.get(k).unwrap_or(f64::NAN);
    m.insert(
        "force_err_share_of_push",
        get(&out.run, "mean_abs_force_err_n") / get(&out.run, "mean_press_force_n"),
    );
    m.insert("paper_anchor_undock_err_m", get(&frozen.run, "peak_undock_pos_err_m"));
    m.insert("paper_anchor_undock_err_half_push_m", get(&frozen_half.run, "peak_undock_pos_err_m"));
    m.insert("paper_anchor_cart_displacement_half_push_m", get(&frozen_half.run, "cart_displacement_m"));
    m.insert("paper_literal_undock_err_m", get(&literal.run, "peak_undock_pos_err_m"));
    let c = setup.scene.cart.expect("a cart");
    Ok(CaseOutput {
        metrics: m,
        runs: vec![
            CaseRun { label: "teleoperated push".into(), result: out.run },
            CaseRun { label: "the paper's release anchor, 1 m push".into(), result: frozen.run },
            CaseRun { label: "the paper's release anchor, 0.5 m push".into(), result: frozen_half.run },
            CaseRun { label: "the paper's anchor and kept integral, 1 m push".into(), result: literal.run },
        ],
        details: json!({
            "cart": {"mass_kg": c.mass, "static_friction": c.static_friction, "rolling_friction": c.rolling_friction,
                     "breakaway_N": c.static_friction * c.mass * 9.81, "rolling_N": c.rolling_friction * c.mass * 9.81, "plate_face_m": [1.0, 0.0, 0.9]},
            "operator": {"push_N": [0.5, 3.0], "ramp_s": 8.0, "ease_after_m": 0.05, "ease_to_N": 2.5, "release_after_m": 1.0},
            "release_anchor": "tip (hitch's); the paper's (contact start, eq. 8) in the second, third and fourth runs",
            "release_integral": "drained (hitch's); kept (the paper's eq. 12) in the fourth run",
            "otherwise": "as contact.stationary_object",
        }),
    })
}

/// The wrench observer's gain in `contact.wrench_observer` (1/s): a 0.1 s time constant.
pub const OBSERVER_GAIN: f64 = 10.0;

/// `contact.wrench_observer`: the stationary-object case with the force loop closed on the
/// momentum observer (no force sensor in the loop).
pub fn observer_case(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let setup = Setup { observer_gain: Some(OBSERVER_GAIN), ..Setup::plate() };
    let out = fly(&setup, 60.0, Operator::paced(), Some(mcap))?;
    Ok(CaseOutput {
        metrics: out.run.metrics.clone(),
        runs: vec![CaseRun { label: "force loop on the wrench observer".into(), result: out.run }],
        details: json!({
            "observer": {"kind": "generalised momentum (De Luca & Mattone 2005)", "k_force_1_s": OBSERVER_GAIN, "k_torque_1_s": OBSERVER_GAIN, "inputs": "state and commanded thrust and torque"},
            "otherwise": "as contact.stationary_object",
        }),
    })
}

/// The contact-tool cases.
pub fn cases() -> Vec<crate::Case> {
    use crate::{Case, Criterion};
    let cases = vec![
        Case::code(
            "contact.stationary_object",
            "Mohammadi et al. 2021 Sec. 5.2.1 / Figs. 8-10 (left): teleoperated docking on a 0.15 m plate 1 m ahead and 0.85 m up, a paced 3-D press (Operator::paced: 0.1 N/s with holds, 34 s, 1.3 N on average, hitch's reading of a person), release and return, through the haptic master, the parallel position/force controller and the friction-cone projection",
            vec![
                Criterion::le(
                    "cone_violations",
                    0.0,
                    "Mohammadi et al., eqs. (10)-(11) and Fig. 8b: every command after the projection respects eq. (3)",
                ),
                Criterion::le(
                    "max_free_flight_pos_err_m",
                    0.07,
                    "Mohammadi et al., Sec. 5.2.1: the free-flight position error stays below 7 cm (5.5 cm measured, in the second after the release as the vehicle backs off the plate)",
                ),
                Criterion::le(
                    "contact_bounces",
                    1.0,
                    "Mohammadi et al., Sec. 5.2.1: \"only a small single bouncing event\" at docking (none measured)",
                ),
                Criterion::le(
                    "contact_losses",
                    0.0,
                    "the contact holds through the press (the paper's Fig. 8c)",
                ),
                Criterion::le(
                    "mean_abs_force_err_n",
                    0.15,
                    "Mohammadi et al., Sec. 5.2.1: 0.11 N on average, over the press (from 1 s after the contact function switches on to 0.2 s before the operator's pull; the docking second and the release reported apart); 0.065 N measured",
                ),
                Criterion::le(
                    "max_abs_force_err_n",
                    0.6,
                    "Mohammadi et al., Sec. 5.2.1: at most 0.51 N, over the press (0.32 N measured)",
                ),
                Criterion::ge(
                    "mean_press_force_n",
                    1.1,
                    "Mohammadi et al., Sec. 5.2.1: the 0.11 N error is \"less than 10 %\" of the force, so the press averages above 1.1 N (1.30 N measured)",
                ),
                Criterion::le(
                    "release_time_s",
                    2.0,
                    "hitch requirement: from the operator's release command to the release (eq. 7) within 2 s (1.54 s measured; 7.6 s when the projection turned the pull into the normal force that held the disk against its torque, the paper's sticky effect, Sec. 5.3)",
                ),
            ],
            |c| stationary_case(&c.mcap),
        ),
        Case::code(
            "contact.long_press",
            "A 50 s press on the stationary object: up to 2 N, then 0.5 N and 0.3 N along the plate held for 30 s (the torque reserve's feedback once raised such a command to 3.7 N and lost the contact within 8 s; so did the yaw channel's windup)",
            vec![
                Criterion::le("contact_losses", 0.0, "the contact holds through the press"),
                Criterion::le(
                    "cone_violations",
                    0.0,
                    "Mohammadi et al., eqs. (10)-(11): commands respect eq. (3)",
                ),
                Criterion::le(
                    "mean_abs_force_err_n",
                    0.15,
                    "as contact.stationary_object (Mohammadi et al.: 0.11 N), over 49 s of press: no drift (0.051 N measured)",
                ),
                Criterion::le(
                    "max_abs_force_err_n",
                    0.6,
                    "as contact.stationary_object (Mohammadi et al.: 0.51 N); 0.32 N measured",
                ),
                Criterion::le(
                    "mean_press_force_n",
                    1.85,
                    "hitch requirement: the press's mean normal force stays the command's, about 1.79 N over the window, +3 % (1.77 N measured): the projection raises nothing (its torque reserve once drove a 2 N command to 3.7 N)",
                ),
            ],
            |c| long_press_case(&c.mcap),
        ),
        Case::code(
            "contact.stationary_ramps",
            "The stationary object with the default operator's unbroken ramps (0.5 N to 2 N and back with up to 0.5 N along the plate in 12 s, 0.17-0.33 N/s): harder than a person presses, reported beside the paper's figure, not held to it",
            vec![
                Criterion::le("contact_losses", 0.0, "the contact holds through the press"),
                Criterion::le(
                    "cone_violations",
                    0.0,
                    "Mohammadi et al., eqs. (10)-(11): commands respect eq. (3)",
                ),
                Criterion::le(
                    "mean_abs_force_err_n",
                    0.3,
                    "hitch requirement: 0.225 N measured over the press (the loop's 0.89 1/s lags ramps of 0.3 N/s by about 0.3 N; the paper's 0.11 N is held on the paced press), +33 %",
                ),
                Criterion::le(
                    "max_abs_force_err_n",
                    0.6,
                    "hitch requirement: 0.45 N measured, at the profile's turns (the paper: 0.51 N)",
                ),
            ],
            |c| ramps_case(&c.mcap),
        ),
        Case::code(
            "contact.wrench_observer",
            "Mohammadi et al. 2021 Sec. 5.2.1 (the paced press) with the force loop closed on a momentum-based wrench observer (state and commanded thrust and torque, 10 1/s) instead of the force sensor",
            vec![
                Criterion::le(
                    "rms_observer_err_n",
                    0.1,
                    "hitch requirement: the observer's error against the true contact force in contact (0.082 N measured; its 0.1 s lag on the operator's ramps and on the release, and the propellers' ripple)",
                ),
                Criterion::le(
                    "mean_abs_force_err_n",
                    0.2,
                    "hitch requirement: force tracking over the press without a sensor within about twice the sensor's (0.135 N measured; 0.065 N with the sensor), +50 %",
                ),
                Criterion::le(
                    "cone_violations",
                    0.0,
                    "Mohammadi et al., eqs. (10)-(11): commands respect eq. (3)",
                ),
                Criterion::le("contact_losses", 0.0, "the contact holds through the press"),
            ],
            |c| observer_case(&c.mcap),
        ),
        Case::code(
            "contact.movable_cart",
            "Mohammadi et al. 2021 Sec. 5.2.2 / Figs. 8-10 (right): teleoperated docking on a wheeled cart's plate (2 kg, breaking away at 2.75 N, rolling against 2.35 N: the paper's 2.5 N push moves it), a push rising until the cart rolls and eased off then, the release once it has moved 1 m, and the return; beside it the paper's release anchor (eq. 8) after a 1 m and a 0.5 m push",
            vec![
                Criterion::ge(
                    "cart_displacement_m",
                    1.0,
                    "Mohammadi et al., Sec. 5.2.2: the operator pushes the cart until it passes 1 m",
                ),
                Criterion::le(
                    "contact_losses",
                    0.0,
                    "Mohammadi et al., Fig. 8c': the contact is kept during the push",
                ),
                Criterion::le(
                    "force_err_share_of_push",
                    0.25,
                    "Mohammadi et al., Sec. 5.2.2: \"the average of the absolute force error norm is 0.5 N, that is a 20 % relative error\"; the force error over the push against its mean normal force (0.227 N / 2.16 N = 0.105 measured)",
                ),
                Criterion::le(
                    "peak_undock_pos_err_m",
                    0.1,
                    "hitch requirement: hitch re-anchors the free-flight command at the release on the tip (off the surface by what the loop was backing off) and requires under 10 cm (4.8 cm measured); the paper's anchor, below, leaves it a push behind",
                ),
                Criterion::ge(
                    "paper_anchor_undock_err_m",
                    0.525,
                    "Mohammadi et al., Sec. 5.2.2: a peak of about 75 cm at the undocking, -30 %, with eq. (8)'s anchor frozen where the contact began (1.03 m measured after the 1 m push: the anchor is a push behind)",
                ),
                Criterion::le(
                    "paper_anchor_undock_err_m",
                    0.975,
                    "Mohammadi et al., Sec. 5.2.2: about 75 cm, +30 %",
                )
                .known_deviation("1.03 m measured: with the anchor frozen the undocking error is the push's length (0.535 m after a 0.5 m push, paper_anchor_undock_err_half_push_m, within the bounds); the paper's 75 cm lies between its caption's 1 m push and its text's reading, a cart at 0.5 m pushed until it passed 1.0 m, and it credits part of it to a false contact detection. The paper's literal pair, the anchor frozen and eq. (12)'s integral kept (never reset), undocks with paper_literal_undock_err_m (4 cm): the kept integral carries the push, so the equations give either the push or nearly nothing, and the 75 cm needs the false detection the text names, which hitch does not invent"),
                Criterion::le(
                    "cone_violations",
                    0.0,
                    "Mohammadi et al., eqs. (10)-(11): commands respect eq. (3)",
                ),
            ],
            |c| cart_case(&c.mcap),
        ),
    ];
    cases.into_iter().map(|c| c.with_figure(figure())).collect()
}

/// The contact cases' figure, from each case's log: the force on the object along the surface
/// normal against the commands, the tangential forces, the tool tip's position and the cart's
/// travel, and whether the tool touches.
fn figure() -> Vec<crate::plot::Panel> {
    use crate::plot::Panel;
    vec![
        Panel::new(
            "normal force [N]",
            &[
                ("/contact", "fd_raw_n", "operator's command"),
                ("/contact", "fd_n", "command after the cone projection"),
                ("/contact", "f_n", "force on the object"),
            ],
        ),
        Panel::new(
            "tangential force [N]",
            &[("/contact", "f_o", "f_o on the object"), ("/contact", "f_t", "f_t on the object")],
        ),
        Panel::new(
            "position [m]",
            &[
                ("/contact", "tip_x", "tool tip x"),
                ("/contact", "tip_z", "tool tip z"),
                ("/contact", "cart_m", "cart travel"),
            ],
        ),
        Panel::new("in contact", &[("/contact", "in_contact", "in contact (1) or free (0)")]),
    ]
}
