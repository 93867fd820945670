//! Cross-check of the cooperative-transport plant against RotorTM (Li, Liu, Loianno, T-RO 2023;
//! `arplaboratory/RotorTM` at commit 069bddf) on the same states and inputs: three snapdragonfly
//! vehicles on RotorTM's triangular payload. RotorTM's numbers come from its own equation-of-
//! motion and impulse methods through `xtask/compare_rotortm.py` and are committed in
//! `tests/fixtures/rotortm_crosscheck.json` (see the script for how each is read).
//!
//! Agreement measured (worst over the samples): the payload's and the vehicles' accelerations
//! and angular accelerations to 2e-14 (cables all taut, some slack, all slack); the impulse when
//! the other cables are slack, the payload's and the vehicles' velocities after it to 1e-12; the
//! controller (`hitch_control::cooperative`, RotorTM's split) to 2e-15: the payload's force and
//! moment, every cable's force, each vehicle's thrust and moment.
//!
//! Where they differ, RotorTM is wrong, and the tests show it:
//! - its vehicles' accelerations on taut cables use the payload's acceleration of the *previous*
//!   call of its equations of motion (`self.pl_accel`), so each solver stage gets the tensions
//!   of the stage before: called twice on one state it agrees with hitch, called once on a new
//!   state its vehicles' accelerations are off by up to 5.4 m/s² on these samples;
//! - its tightening impulse (`rigidbody_quad_inelastic_cable_collision`) leaves out the cables
//!   already taut: the payload's velocity changes under them and they are left stretching at
//!   0.11 m/s, their constraints broken (its simulation loop then finds them stretching and
//!   solves again with them). hitch's one solve over every taut cable keeps each taut cable's
//!   rate at zero, the impulse they carry included; both keep the linear momentum;
//! - (not a number this check reads, noted from its code) `controller.py` at 069bddf does not
//!   import: an unresolved merge conflict in the controller's return; and the controller node's
//!   per-vehicle callback computes the cable rate with the division by the cable's length
//!   commented out, so on cables other than 1 m its cable-rate feedback is scaled by `l`.

use hitch_core::command::ThrustTorqueCmd;
use hitch_core::{Actuation, Environment, S2};
use hitch_dynamics::cooperative::{CableVehicle, Cooperative, CooperativeParams, CooperativeState};
use hitch_dynamics::{Multirotor, params};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;

fn fixture() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/rotortm_crosscheck.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn v3(s: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(s[i], s[i + 1], s[i + 2])
}

fn quat(s: &[f64], i: usize) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(s[i], s[i + 1], s[i + 2], s[i + 3]))
}

fn triangle() -> Cooperative {
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    Cooperative::new(vec![v; 3], CooperativeParams::rotortm_triangle()).unwrap()
}

/// hitch's state from RotorTM's `[payload 13, (vehicle 13) × 3]`; taut cables in reduced
/// coordinates (`ξ` from the positions, `ω = ξ × (ȧ − ẋ)/l`).
fn state(plant: &Cooperative, s: &[f64], slack: &[bool]) -> CooperativeState {
    let mut x = CooperativeState {
        x_l: v3(s, 0),
        v_l: v3(s, 3),
        q_l: quat(s, 6),
        w_l: v3(s, 10),
        vehicles: Vec::new(),
        grounded: false,
    };
    for (i, &sl) in slack.iter().enumerate() {
        let b = 13 * (i + 1);
        let (p, v) = (v3(s, b), v3(s, b + 3));
        x.vehicles.push(CableVehicle {
            xi: S2::down(),
            w: Vector3::zeros(),
            x: p,
            v,
            q_wb: quat(s, b + 6),
            w_b: v3(s, b + 10),
            rotor_speeds: [0.0; hitch_core::command::MAX_ROTORS],
            taut: false,
        });
        if !sl {
            let l = plant.params().cables[i].length;
            let (a, a_dot) = plant.attachment(&x, i);
            let xi = (a - p).normalize();
            x.vehicles[i].xi = S2::new(xi).unwrap();
            x.vehicles[i].w = xi.cross(&(a_dot - v)) / l;
            x.vehicles[i].taut = true;
        }
    }
    x
}

fn env() -> Environment {
    Environment { gravity: fixture()["gravity"].as_f64().unwrap(), ..Environment::default() }
}

#[test]
fn the_plant_agrees_with_rotortm_and_rotortm_lags_the_payload_acceleration_by_one_call() {
    let d = fixture();
    let plant = triangle();
    let env = env();
    let (mut worst, mut worst_first) = (0.0f64, 0.0f64);
    for case in d["dynamics"].as_array().unwrap() {
        let s = floats(&case["state"]);
        let slack: Vec<bool> = floats(&case["slack"]).iter().map(|v| *v != 0.0).collect();
        let x = state(&plant, &s, &slack);
        let thrust = floats(&case["thrust"]);
        let moment: Vec<Vec<f64>> = case["moment"].as_array().unwrap().iter().map(floats).collect();
        let u: Vec<Actuation> = (0..3)
            .map(|i| {
                Actuation::ThrustTorque(ThrustTorqueCmd { thrust: thrust[i], torque_b: v3(&moment[i], 0) })
            })
            .collect();
        let dyn_ = plant.dynamics(&x, &u, &env);
        let theirs = floats(&case["sdot"]);
        let first = floats(&case["sdot_first_call"]);
        let mut err = (dyn_.a_l - v3(&theirs, 3)).norm().max((dyn_.w_l_dot - v3(&theirs, 10)).norm());
        let mut err_first = 0.0f64;
        for i in 0..3 {
            let b = 13 * (i + 1);
            err = err.max((dyn_.a[i] - v3(&theirs, b + 3)).norm());
            let w_dot = plant.vehicle_models()[i].angular_acceleration(&x.vehicles[i].w_b, &dyn_.torque_b[i]);
            err = err.max((w_dot - v3(&theirs, b + 10)).norm());
            err_first = err_first.max((dyn_.a[i] - v3(&first, b + 3)).norm());
        }
        assert!(err < 1e-9, "hitch and RotorTM differ by {err:e} (slack {slack:?})");
        worst = worst.max(err);
        if slack.iter().all(|s| !s) {
            worst_first = worst_first.max(err_first);
        }
    }
    // RotorTM's first call on a state uses the payload acceleration of the call before (none:
    // zero), so its vehicles' accelerations are off by the payload's.
    assert!(worst_first > 0.5, "RotorTM's first call agrees ({worst_first}): has it been fixed?");
    eprintln!("worst difference {worst:e} m/s²; RotorTM's first call off by {worst_first:.2} m/s²");
}

#[test]
fn the_impulse_agrees_with_rotortm_when_the_other_cables_are_slack_and_keeps_the_taut_ones() {
    let d = fixture();
    let plant = triangle();
    for case in d["impulse"].as_array().unwrap() {
        let s = floats(&case["state"]);
        let collide: Vec<bool> = floats(&case["collide"]).iter().map(|v| *v != 0.0).collect();
        let taut_before: Vec<usize> = floats(&case["taut_before"]).iter().map(|v| *v as usize).collect();
        let slack: Vec<bool> = (0..3).map(|i| !taut_before.contains(&i)).collect();
        let mut x = state(&plant, &s, &slack);
        let reached: Vec<usize> = (0..3).filter(|&i| collide[i]).collect();
        let p0 = plant.linear_momentum(&x);
        let out = plant.tighten(&mut x, &reached);
        assert_eq!(out.tightened.iter().map(|(i, _)| *i).collect::<Vec<_>>(), reached, "{out:?}");
        assert!(out.tightened.iter().all(|(_, l)| *l > 0.0), "{out:?}");
        // hitch: momentum kept, every taut cable at rest along itself.
        assert!((plant.linear_momentum(&x) - p0).norm() < 1e-12);
        for i in 0..3 {
            if x.vehicles[i].taut {
                assert!(plant.separation(&x, i).2.abs() < 1e-12);
            }
        }
        // RotorTM's result, read back as a state (its taut and collided cables as taut).
        let after = floats(&case["after"]);
        let theirs = state(&plant, &after, &[false; 3]);
        if taut_before.is_empty() {
            assert!((theirs.v_l - x.v_l).norm() < 1e-12, "payload velocity {} vs {}", theirs.v_l, x.v_l);
            assert!((theirs.w_l - x.w_l).norm() < 1e-12, "payload rate {} vs {}", theirs.w_l, x.w_l);
            for &i in &reached {
                let (a, b) = (plant.vehicle_pv(&theirs, i).1, plant.vehicle_pv(&x, i).1);
                assert!((a - b).norm() < 1e-12, "vehicle {i}: {a} vs {b}");
            }
        } else {
            // RotorTM left the taut cables out: the payload's velocity changed under them, so
            // they now stretch or close (their constraints broken; momentum is kept, the impulse
            // being internal to the payload and the colliding vehicles).
            let mut raw = theirs.clone();
            for (i, v) in raw.vehicles.iter_mut().enumerate() {
                v.taut = false;
                v.x = v3(&after, 13 * (i + 1));
                v.v = v3(&after, 13 * (i + 1) + 3);
            }
            let rates: Vec<f64> = taut_before.iter().map(|&i| plant.separation(&raw, i).2).collect();
            let broken = rates.iter().fold(0.0f64, |m, r| m.max(r.abs()));
            assert!(broken > 1e-3, "RotorTM kept the taut cables ({rates:?}): has it been fixed?");
            assert!((plant.linear_momentum(&raw) - p0).norm() < 1e-12);
            let carried: Vec<String> =
                out.carried.iter().map(|(i, l)| format!("cable {i}: {l:.4} N s")).collect();
            eprintln!(
                "RotorTM's impulse leaves the taut cables at rates {rates:?} m/s; hitch's carries {carried:?}"
            );
        }
    }
}

#[test]
fn the_controller_agrees_with_rotortm() {
    use hitch_control::cooperative::{
        CableGains, CableObservation, CooperativeController, CooperativeModel, Distribution, PayloadGains,
    };
    use hitch_core::FlatReference;
    let d = fixture();
    let plant = triangle();
    let mut worst = 0.0f64;
    for case in d["controller"].as_array().unwrap() {
        let s = floats(&case["state"]);
        let x = state(&plant, &s, &[false; 3]);
        let mut c = CooperativeController::new(
            CooperativeModel::rotortm_triangle(),
            PayloadGains::rotortm_triangle(),
            CableGains::rotortm_snapdragonfly(),
            Distribution::PseudoInverse,
        )
        .unwrap();
        let r = &case["reference"];
        let reference = FlatReference {
            p: v3(&floats(&r["pos_des"]), 0),
            v: v3(&floats(&r["vel_des"]), 0),
            a: v3(&floats(&r["acc_des"]), 0),
            ..FlatReference::hover(Vector3::zeros(), 0.0)
        };
        let cables: Vec<CableObservation> = (0..3)
            .map(|i| CableObservation {
                vehicle: plant.vehicle(&x, i),
                xi: x.vehicles[i].xi.vec(),
                w: x.vehicles[i].w,
            })
            .collect();
        let u = c.update(0.0, &plant.payload(&x), &cables, &reference);
        let diag = c.diagnostics();
        let mu = floats(&case["mu"]);
        let thrust = floats(&case["thrust"]);
        let moment: Vec<Vec<f64>> = case["moment"].as_array().unwrap().iter().map(floats).collect();
        let mut err = (diag.force - v3(&floats(&case["payload_force"]), 0)).norm();
        err = err.max((diag.moment - v3(&floats(&case["payload_moment"]), 0)).norm());
        for i in 0..3 {
            err = err.max((diag.mu[i] - v3(&mu, 3 * i)).norm());
            err = err.max((u[i].thrust - thrust[i]).abs());
            err = err.max((u[i].torque_b - v3(&moment[i], 0)).norm());
        }
        assert!(err < 1e-12, "hitch's controller and RotorTM's differ by {err:e}");
        worst = worst.max(err);
    }
    eprintln!("controller: worst difference {worst:e}");
}
