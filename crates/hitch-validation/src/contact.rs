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

use crate::ValidationError;
use hitch_control::force_control::{CascadeGains, ForceControlParams, ParallelForceControl, PositionCascade};
use hitch_control::prelude::*;
use hitch_core::contact::FrictionLimits;
use hitch_dynamics::contact_tool::{ContactTool, ContactToolParams, Surface, ToolParams};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_sim::RunResult;
use hitch_sim::contact::{ContactProbe, ForceTorqueSensor, MasterDevice, Operator, Teleoperator};
use hitch_sim::disturbance::{Disturbances, ForceProfile};
use hitch_sim::harness::{SimConfig, Simulation};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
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

/// The force controller's parameters: the PI on the force error (0.05 m/N, 0.3 m/(N·s), 1 N·s
/// of integral; twice these make the docked vehicle rock: pitching to push swings the tip,
/// 0.5 m ahead, down against the friction), `ε = 0.2 N` with a 0.06 N noise floor (3 σ of the sensor), the tool's own
/// friction model, at most 6 N.
pub fn force_params(tool: &ToolParams) -> ForceControlParams {
    ForceControlParams {
        k_position: Matrix3::identity() * K_POSITION,
        k_force: Matrix3::identity() * K_FORCE,
        kpf: Vector3::repeat(0.05),
        kif: Vector3::repeat(0.3),
        integral_limit: 1.0,
        epsilon: 0.2,
        zero_band: 0.06,
        friction: tool.friction,
        d: tool.d,
        max_force: 6.0,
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
    let err = |e: hitch_sim::SimError| ValidationError::Sim { case: "contact".into(), source: e };
    let perr = |e: hitch_core::ParamError| err(e.into());
    let p = vehicle();
    let tool = ToolParams::mohammadi2021();
    let quad = Multirotor::new(p.clone()).map_err(perr)?;
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).map_err(perr)?;
    let plant = ContactTool::new(quad, ContactToolParams { tool, surfaces: vec![plate()], cart: None })
        .map_err(perr)?;
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).map_err(perr)?;
    let cascade =
        PositionCascade::new(model, CascadeGains::for_inertia(&p.inertia.diagonal())).map_err(perr)?;
    let fp = force_params(&tool);
    let ctrl = ParallelForceControl::new(cascade, fp).map_err(perr)?.then(Actuate::rotors(alloc));
    let teleop = Teleoperator::new(
        MasterDevice::default(),
        operator,
        Vector3::repeat(K_POSITION),
        Vector3::repeat(K_FORCE),
        fp.max_force,
    )
    .map_err(perr)?;
    let start = Vector3::from(PLATE_FACE) - tool.d - Vector3::new(0.5, 0.0, 0.0);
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
