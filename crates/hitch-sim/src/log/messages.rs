//! The JSON messages of a run log (`/state`, `/estimate`, `/command`, `/controller`,
//! `/estimator`, `/reference`, `/environment`), as serialised on their channels.

use hitch_core::{RigidBodyState, VehicleCommand};
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeMap;

pub(super) fn arr3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}
/// JSON form of a rigid-body state (`/state`, `/estimate`).
#[derive(Serialize)]
pub(super) struct StateMsg {
    pub(super) t: f64,
    pub(super) p_w: [f64; 3],
    pub(super) v_w: [f64; 3],
    pub(super) q_wb_xyzw: [f64; 4],
    pub(super) w_b: [f64; 3],
    pub(super) roll_pitch_yaw_deg: [f64; 3],
}

impl StateMsg {
    pub(super) fn new(t: f64, x: &RigidBodyState) -> Self {
        let (r, p, y) = x.q_wb.euler_angles();
        Self {
            t,
            p_w: arr3(&x.p_w),
            v_w: arr3(&x.v_w),
            q_wb_xyzw: [x.q_wb.i, x.q_wb.j, x.q_wb.k, x.q_wb.w],
            w_b: arr3(&x.w_b),
            roll_pitch_yaw_deg: [r.to_degrees(), p.to_degrees(), y.to_degrees()],
        }
    }
}

/// JSON form of a command (`/command`, and each entry of `/controller.commands`): the level and
/// the fields of that level.
#[derive(Serialize, Default)]
pub(super) struct CommandMsg<'a> {
    pub(super) t: f64,
    pub(super) level: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) a_w: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) yaw: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) yaw_rate: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) q_wb_xyzw: Option<[f64; 4]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) thrust: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) w_ff_b: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) w_b: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) torque_b: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) rotor_thrusts: Option<&'a [f64]>,
}

impl<'a> CommandMsg<'a> {
    pub(super) fn new(t: f64, c: &'a VehicleCommand) -> Self {
        let m = Self { t, level: c.level(), ..Default::default() };
        match c {
            VehicleCommand::Acceleration(a) => {
                Self { a_w: Some(arr3(&a.a_w)), yaw: Some(a.yaw), yaw_rate: Some(a.yaw_rate), ..m }
            }
            VehicleCommand::AttitudeThrust(a) => Self {
                q_wb_xyzw: Some([a.q_wb.i, a.q_wb.j, a.q_wb.k, a.q_wb.w]),
                thrust: Some(a.thrust),
                w_ff_b: Some(arr3(&a.w_ff_b)),
                ..m
            },
            VehicleCommand::RatesThrust(a) => Self { w_b: Some(arr3(&a.w_b)), thrust: Some(a.thrust), ..m },
            VehicleCommand::ThrustTorque(a) => {
                Self { thrust: Some(a.thrust), torque_b: Some(arr3(&a.torque_b)), ..m }
            }
            VehicleCommand::RotorThrusts(f) => Self { rotor_thrusts: Some(f.as_slice()), ..m },
            #[allow(unreachable_patterns)]
            _ => m,
        }
    }
}

/// A number, or `null` when not finite (JSON has no NaN).
pub(super) fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// JSON form of the controller's diagnostics (`/controller`).
#[derive(Serialize)]
pub(super) struct ControllerMsg<'a> {
    pub(super) t: f64,
    pub(super) values: BTreeMap<&'a str, Option<f64>>,
    pub(super) faults: Vec<FaultMsg<'a>>,
    pub(super) commands: Vec<CommandMsg<'a>>,
}

#[derive(Serialize)]
pub(super) struct EstimatorMsg<'a> {
    pub(super) t: f64,
    pub(super) std_p_w: Option<[Option<f64>; 3]>,
    pub(super) std_v_w: Option<[Option<f64>; 3]>,
    pub(super) std_att_b: Option<[Option<f64>; 3]>,
    pub(super) nees: Option<f64>,
    pub(super) values: BTreeMap<&'a str, Option<f64>>,
}

#[derive(Serialize)]
pub(super) struct FaultMsg<'a> {
    pub(super) kind: &'a str,
    pub(super) detail: &'a str,
}

/// JSON form of a flat reference (`/reference`).
#[derive(Serialize)]
pub(super) struct RefMsg {
    pub(super) t: f64,
    pub(super) p: [f64; 3],
    pub(super) v: [f64; 3],
    pub(super) a: [f64; 3],
    pub(super) j: [f64; 3],
    pub(super) s: [f64; 3],
    pub(super) yaw: f64,
    pub(super) yaw_rate: f64,
    pub(super) yaw_acc: f64,
}

/// JSON form of the attachment's wrench on the vehicle (`/attachment`).
#[derive(Serialize)]
pub(super) struct AttachmentMsg {
    pub(super) t: f64,
    pub(super) force_w: [f64; 3],
    pub(super) torque_b: [f64; 3],
}

/// JSON form of the environment (`/environment`).
#[derive(Serialize)]
pub(super) struct EnvMsg {
    pub(super) t: f64,
    pub(super) wind_w: [f64; 3],
    pub(super) ext_force_w: [f64; 3],
    pub(super) ext_torque_b: [f64; 3],
    pub(super) gravity: f64,
}
