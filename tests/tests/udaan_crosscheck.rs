//! Cross-check of the slung-load plant, the geometric load controller and the load flatness map
//! against udaan 1.3 (Sreenath, Lee & Kumar's model and controller in Python) on the same
//! states, inputs and trajectory samples. udaan's numbers come from its own code through
//! `xtask/compare_udaan.py` and are committed in `tests/fixtures/udaan_crosscheck.json` (see
//! the script for what each number is and how it is read from udaan).
//!
//! Agreement measured (worst over the samples): the plant's accelerations to 5e-15, the
//! controller's thrust vector to 2e-15 (relative), the flatness map's `q, q̇, q̈`, the vehicle's
//! position, velocity and acceleration and the thrust to rounding (3e-16 relative, 1e-15).
//!
//! Where they differ, udaan is wrong: its hand-expanded 3rd and 4th derivatives of `q` are off
//! by up to 30 and 160 (1/s³, 1/s⁴) from the central differences of its own `q̈`, and its body
//! rate (which it builds from `q⃛`) is off by up to 2.8 rad/s from the central difference of its
//! own attitude. hitch's jets match both of udaan's own differences (to the differences'
//! accuracy). The torque udaan derives from them inherits the error, so it is not compared.

use hitch_control::load_geometric::{LoadGeometric, LoadGeometricGains};
use hitch_control::prelude::*;
use hitch_core::slung::{LoadMeasurement, LoadReference};
use hitch_core::{Actuation, Environment, RigidBodyState, S2, ThrustTorqueCmd};
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams, SlungState};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_trajectory::load::{LoadVehicle, load_nominal};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde_json::Value;

fn fixture() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/udaan_crosscheck.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
}

fn m3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

/// udaan's vehicle: 0.9 kg, J = diag(0.0023, 0.0023, 0.004), with 0.2 kg on 1 m; no drag.
fn udaan_plant() -> (SlungLoad, MultirotorParams) {
    let p = MultirotorParams {
        mass: 0.9,
        inertia: Matrix3::from_diagonal(&Vector3::new(0.0023, 0.0023, 0.004)),
        drag_quadratic: Vector3::zeros(),
        ..params::generic_1kg()
    };
    let plant = SlungLoad::new(
        Multirotor::new(p.clone()).unwrap(),
        SlungLoadParams { load_mass: 0.2, cable_length: 1.0, hybrid: false },
    )
    .unwrap();
    (plant, p)
}

fn state(s: &Value) -> (SlungState, RigidBodyState, LoadMeasurement) {
    let (x_l, v_l, q, w) = (v3(&s["x_l"]), v3(&s["v_l"]), v3(&s["q"]), v3(&s["w"]));
    let rot = m3(&s["rot"]);
    let q_wb = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
    let w_b = v3(&s["w_b"]);
    let x = SlungState {
        x_l,
        v_l,
        q: S2::new(q).unwrap(),
        w,
        x_q: x_l - q,
        v_q: v_l - w.cross(&q),
        q_wb,
        w_b,
        rotor_speeds: [0.0; hitch_core::command::MAX_ROTORS],
        taut: true,
        compression_reported: false,
    };
    let body = RigidBodyState { p_w: x_l - q, v_w: v_l - w.cross(&q), q_wb, w_b };
    (x, body, LoadMeasurement { x_l, v_l, q, w, taut: true })
}

#[test]
fn the_plant_agrees_with_udaan() {
    let d = fixture();
    let (plant, p) = udaan_plant();
    let env = Environment { gravity: 9.81, ..Environment::default() };
    let j = p.inertia;
    let (mut ea, mut ew, mut eb) = (0.0f64, 0.0f64, 0.0f64);
    for s in d["dynamics"].as_array().unwrap() {
        let (x, _, _) = state(s);
        let u = Actuation::ThrustTorque(ThrustTorqueCmd {
            thrust: s["thrust"].as_f64().unwrap(),
            torque_b: v3(&s["torque"]),
        });
        let cd = plant.cable_dynamics(&x, &u, &env);
        let w_b_dot = j.try_inverse().unwrap() * (cd.torque_b - x.w_b.cross(&(j * x.w_b)));
        ea = ea.max((cd.a_l - v3(&s["a_l"])).norm());
        ew = ew.max((cd.w_dot - v3(&s["w_dot"])).norm());
        eb = eb.max((w_b_dot - v3(&s["w_b_dot"])).norm());
    }
    println!(
        "plant vs udaan {}: load acceleration {ea:.2e} m/s^2, cable {ew:.2e} rad/s^2, body {eb:.2e} rad/s^2",
        d["udaan_version"]
    );
    assert!(ea < 1e-12 && ew < 1e-12 && eb < 1e-9, "{ea} {ew} {eb}");
}

#[test]
fn the_geometric_controller_agrees_with_udaan_on_a_set_point() {
    let d = fixture();
    let model = VehicleModel::new(0.9, Vector3::new(0.0023, 0.0023, 0.004)).unwrap();
    let model = VehicleModel { gravity: 9.81, ..model };
    let mut c = LoadGeometric::new(model, 0.2, 1.0, LoadGeometricGains::udaan()).unwrap();
    let (mut ef, mut et) = (0.0f64, 0.0f64);
    for s in d["controller"].as_array().unwrap() {
        let (_, body, y) = state(s);
        let r = LoadReference::hover(v3(&s["setpoint"]), 0.0);
        let out = c.control(&body, &y, &r);
        let f = v3(&s["force"]);
        ef = ef.max((c.terms().force - f).norm() / f.norm());
        et = et.max((out.thrust - s["thrust"].as_f64().unwrap()).abs());
    }
    println!("geometric controller vs udaan: thrust vector {ef:.2e} (relative), thrust {et:.2e} N");
    assert!(ef < 1e-12 && et < 1e-11, "{ef} {et}");
}

#[test]
fn the_flatness_map_agrees_with_udaan() {
    let d = fixture();
    let v = LoadVehicle {
        quad_mass: 0.9,
        load_mass: 0.2,
        cable_length: 1.0,
        gravity: 9.81,
        inertia: Vector3::new(0.0023, 0.0023, 0.004),
    };
    let mut eq = [0.0f64; 3];
    let (mut ex, mut ef, mut ew) = (0.0f64, 0.0f64, 0.0f64);
    // hitch vs udaan's own differences; udaan's analytic vs its own differences.
    let (mut e3, mut e4, mut u3, mut uw) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for s in d["flatness"].as_array().unwrap() {
        let x: [Vector3<f64>; 7] = std::array::from_fn(|k| v3(&s["x"][k]));
        let r = LoadReference { x, yaw: [0.0; 3] };
        let n = load_nominal(&v, &r).unwrap();
        // hitch's q jet to the 4th order, from the same construction as the map.
        let q4 = q_derivatives(&v, &r);
        for k in 0..3 {
            eq[k] = eq[k].max((q4[k] - v3(&s["q"][k])).norm() / (1.0 + q4[k].norm()));
        }
        e3 = e3.max((q4[3] - v3(&s["d3q_fd"])).norm() / (1.0 + q4[3].norm()));
        e4 = e4.max((q4[4] - v3(&s["d4q_fd"])).norm() / (1.0 + q4[4].norm()));
        u3 = u3.max((v3(&s["q"][3]) - v3(&s["d3q_fd"])).norm() / (1.0 + q4[3].norm()));
        uw = uw.max((v3(&s["omega"]) - v3(&s["omega_fd"])).norm());
        // The body rate depends on the heading construction: compared in the x-z plane only.
        if s["planar"].as_bool().unwrap() {
            ew = ew.max((n.vehicle.w_b - v3(&s["omega_fd"])).norm());
        }
        assert!((n.q[0] - q4[0]).norm() < 1e-14 && (n.q[2] - q4[2]).norm() < 1e-12);
        ex = ex
            .max((n.vehicle.p_w - v3(&s["x_q"])).norm())
            .max((n.vehicle.v_w - v3(&s["v_q"])).norm())
            .max((n.vehicle_acc - v3(&s["a_q"])).norm());
        ef = ef.max((n.thrust - s["thrust"].as_f64().unwrap()).abs());
    }
    println!(
        "flatness vs udaan: q, q', q'' (relative) {eq:?}; vehicle position, velocity, acceleration {ex:.2e}; thrust {ef:.2e} N"
    );
    println!(
        "against udaan's own central differences: hitch's q''' {e3:.1e}, q'''' {e4:.1e} (relative), body rate in the x-z plane {ew:.1e} rad/s; \
         udaan's analytic q''' {u3:.1e} (relative), body rate {uw:.1e} rad/s"
    );
    assert!(eq[0] < 1e-14 && eq[1] < 1e-13 && eq[2] < 1e-13, "{eq:?}");
    assert!(ex < 1e-12 && ef < 1e-12, "{ex} {ef}");
    // The differences' own error (h = 1e-4: h² q⁽⁵⁾/6 and rounding ε/h²) bounds these.
    assert!(e3 < 1e-6 && e4 < 1e-4 && ew < 1e-6, "{e3} {e4} {ew}");
    // udaan's are wrong by far more than that.
    assert!(u3 > 1e-2 && uw > 1e-1, "{u3} {uw}");
}

/// `q` and its first four derivatives by jets (the map's own construction, exposed here).
fn q_derivatives(v: &LoadVehicle, r: &LoadReference) -> [Vector3<f64>; 5] {
    use hitch_core::jet::{Jet, Jet3};
    let u = Jet3::<5>::from_derivatives([
        r.x[2] + Vector3::new(0.0, 0.0, v.gravity),
        r.x[3],
        r.x[4],
        r.x[5],
        r.x[6],
    ]);
    let n = u.dot(&u).sqrt();
    Jet::constant(-1.0).div(&n).mul::<Vector3<f64>, Vector3<f64>>(&u).derivatives()
}
