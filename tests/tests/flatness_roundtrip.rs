//! Flatness round trip: flat outputs → attitude, rates, thrust and torques → the multirotor
//! simulated open loop with exactly those inputs → it tracks the flat outputs.

use hitch_core::integrate::rk4_step;
use hitch_core::{Actuation, Environment, GRAVITY, Plant, RigidBodyState, Trajectory, so3};
use hitch_dynamics::{Multirotor, params};
use hitch_trajectory::{EndCondition, FigureEight, WaypointProblem, flat_inputs};
use nalgebra::Vector3;

fn open_loop_drift<T: Trajectory<Output = hitch_core::FlatReference>>(
    tr: &T,
    t0: f64,
    duration: f64,
) -> (f64, f64) {
    let mut p = params::generic_1kg();
    p.drag_quadratic = Vector3::zeros(); // the map has no drag model
    let quad = Multirotor::new(p.clone()).unwrap();
    let inputs = |t: f64| flat_inputs(&tr.eval(t), p.mass, &p.inertia, GRAVITY).unwrap();
    let r0 = tr.eval(t0);
    let f0 = inputs(t0);
    let mut x =
        quad.state_with_rotors_at_hover(RigidBodyState { p_w: r0.p, v_w: r0.v, q_wb: f0.q_wb, w_b: f0.w_b });
    let env = Environment::default();
    let h = 1e-3;
    let n = (duration / h).round() as usize;
    let (mut e_p, mut e_r) = (0.0f64, 0.0f64);
    for k in 0..n {
        let t = t0 + k as f64 * h;
        // Ideal actuation evaluated at every RK4 stage time: no zero-order-hold error.
        x = rk4_step(t, &x, h, |tt, s| {
            quad.derivative(tt, s, &Actuation::ThrustTorque(inputs(tt).command()), &env)
        });
        let t1 = t + h;
        e_p = e_p.max((x.body.p_w - tr.eval(t1).p).norm());
        e_r = e_r.max(so3::angle_between(&x.body.q_wb, &inputs(t1).q_wb));
    }
    (e_p, e_r)
}

#[test]
fn figure_eight_round_trip_drift_over_2s() {
    let e = FigureEight {
        center: Vector3::new(0.0, 0.0, 2.0),
        a: 2.0,
        b: 2.0,
        h: 0.5,
        period: 6.0,
        ramp: 0.0,
        yaw: 0.3,
    };
    let (e_p, e_r) = open_loop_drift(&e, 0.7, 2.0);
    println!("figure-eight open loop, 2 s: position drift {e_p:.2e} m, attitude drift {e_r:.2e} rad");
    assert!(e_p < 1e-6 && e_r < 1e-6, "drift {e_p:e} m, {e_r:e} rad");
}

#[test]
fn minimum_snap_round_trip_drift_over_2s() {
    let pb = WaypointProblem {
        waypoints: vec![
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(1.0, 1.0, 1.5),
            Vector3::new(2.5, 0.0, 2.0),
            Vector3::new(3.0, -1.0, 1.0),
        ],
        durations: vec![1.0, 0.8, 1.2],
        order: 4,
        start: EndCondition::Rest,
        end: EndCondition::Rest,
        t0: 0.0,
    };
    let tr = pb.solve().unwrap().trajectory;
    // Across two joints: the trajectory is C⁶ there, so the torques (which need snap) are
    // continuous.
    let (e_p, e_r) = open_loop_drift(&tr, 0.5, 2.0);
    println!("minimum-snap open loop, 2 s: position drift {e_p:.2e} m, attitude drift {e_r:.2e} rad");
    assert!(e_p < 1e-6 && e_r < 1e-6, "drift {e_p:e} m, {e_r:e} rad");
}
