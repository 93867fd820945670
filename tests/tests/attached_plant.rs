//! The attached-plant harness end to end on a plant written outside hitch: a quadrotor with a
//! point mass on a rigid rod (an S² state in a tuple state), its energy and integration order,
//! and the SE(3) controller flying it with a probe that logs the swing and draws the rod.

use hitch_control::prelude::*;
use hitch_core::integrate::rk4_step;
use hitch_core::{Actuation, Environment, GRAVITY, Plant, S2, ThrustTorqueCmd, Wrench};
use hitch_dynamics::{Multirotor, params};
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_tests::{RodQuad, RodState, SwingProbe};
use hitch_trajectory::Hover;
use nalgebra::Vector3;

fn plant() -> RodQuad {
    let mut p = params::generic_1kg();
    p.drag_quadratic = Vector3::zeros();
    RodQuad { quad: Multirotor::new(p).unwrap(), m_l: 0.2, l: 0.8 }
}

fn swinging_start(rq: &RodQuad) -> RodState {
    let mut x = rq.quad.hover_state(Vector3::new(0.0, 0.0, 2.0));
    x.body.v_w = Vector3::new(0.3, -0.2, 0.1);
    x.body.w_b = Vector3::new(0.4, -0.3, 0.8);
    let q = S2::new(Vector3::new(0.5, 0.2, -0.8)).unwrap();
    let w = q.project(&Vector3::new(0.5, 1.2, -0.3));
    (x, q, w)
}

fn run(rq: &RodQuad, x0: &RodState, u: &Actuation, env: &Environment, h: f64, t_end: f64) -> RodState {
    let n = (t_end / h).round() as usize;
    let mut x = *x0;
    for i in 0..n {
        x = rk4_step(i as f64 * h, &x, h, |t, s| rq.derivative(t, s, u, env));
    }
    x
}

#[test]
fn uncontrolled_rod_quad_conserves_energy_to_integration_tolerance() {
    // No thrust, no drag; a constant upward force equal to the total weight on the vehicle is
    // conservative (potential −F·x_q), so the pair floats while the load swings and the vehicle
    // spins: E = kinetic (both bodies + rotation) + gravity − F·x_q is invariant.
    let rq = plant();
    let f = Vector3::new(0.0, 0.0, (1.0 + rq.m_l) * GRAVITY);
    let env = Environment { ext: Wrench { force: f, torque: Vector3::zeros() }, ..Environment::default() };
    let u = Actuation::ThrustTorque(ThrustTorqueCmd::default());
    let x0 = swinging_start(&rq);
    let e0 = rq.energy(&x0, GRAVITY, &f);
    let x = run(&rq, &x0, &u, &env, 1e-3, 10.0);
    let drift = (rq.energy(&x, GRAVITY, &f) - e0).abs() / e0.abs();
    println!("energy drift over 10 s at 1 ms: {drift:.2e}");
    assert!(drift < 1e-11, "relative energy drift {drift:e}"); // measured 1.5e-13
    // The load really moved: the rod swept more than a radian.
    assert!(x.1.angle_to(&x0.1) > 0.3, "rod angle change {}", x.1.angle_to(&x0.1));
    // Total momentum with the external force: m_tot v_cm changes by (F − m_tot g) t = 0.
    let (_, v_l0) = rq.load(&x0);
    let (_, v_l) = rq.load(&x);
    let p0 = x0.0.body.v_w + v_l0 * rq.m_l;
    let p1 = x.0.body.v_w + v_l * rq.m_l;
    assert!((p1 - p0).norm() < 1e-10, "momentum change {:e}", (p1 - p0).norm());
    // The rod keeps ω ⊥ q and unit length.
    assert!(x.1.vec().dot(&x.2).abs() < 1e-10 && (x.1.vec().norm() - 1.0).abs() < 1e-15);
}

#[test]
fn rk4_keeps_fourth_order_on_the_composite_state() {
    // Thrust 12 N with the body spinning: the thrust direction turns, the load swings, every
    // factor of (rigid body, S², ω) is coupled. Errors against a fine solution shrink 16× per
    // halving of the step.
    let rq = plant();
    let env = Environment::default();
    let u = Actuation::ThrustTorque(ThrustTorqueCmd {
        thrust: 12.0,
        torque_b: Vector3::new(0.001, -0.002, 0.0005),
    });
    let x0 = swinging_start(&rq);
    let fine = run(&rq, &x0, &u, &env, 0.02 / 64.0, 2.0);
    let err = |h: f64| {
        let x = run(&rq, &x0, &u, &env, h, 2.0);
        (x.0.body.p_w - fine.0.body.p_w).norm() + x.1.angle_to(&fine.1) + (x.2 - fine.2).norm()
    };
    let (e1, e2, e3) = (err(0.02), err(0.01), err(0.005));
    let (r1, r2) = (e1 / e2, e2 / e3);
    println!("errors {e1:.2e} {e2:.2e} {e3:.2e}, ratios {r1:.2} {r2:.2}");
    assert!((r1 - 16.0).abs() < 2.5 && (r2 - 16.0).abs() < 2.5, "ratios {r1} {r2}");
}

#[test]
fn se3_flies_the_rod_quad_with_a_probe_logging_the_swing_and_the_scene() {
    let rq = plant();
    let p = rq.quad.params().clone();
    // The controller knows the vehicle only; the load is a disturbance (it sags by
    // m_l g / (m kp_z) = 0.25 m, a known steady error without integral action).
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let alloc = Allocator::new(*rq.quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
    let target = Vector3::new(0.0, 0.0, 2.0);
    let mut x0 = swinging_start(&rq);
    x0.0.body = hitch_core::RigidBodyState::at_rest(target);
    let dir = std::env::temp_dir().join(format!("hitch_rod_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rod.mcap");
    let mut sim = Simulation::builder(rq.clone(), stack, Hover { p: target, yaw: 0.0 })
        .config(SimConfig { duration: 8.0, ..SimConfig::default() })
        .probe(SwingProbe::new(80f64.to_radians()))
        .log_to(&path, p.arm_length)
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    assert_eq!(out.termination, hitch_sim::Termination::Completed);
    let m = &out.metrics;
    // In equilibrium the rod carries the load's weight.
    let t = m.get("mean_tension_after_2s_N").unwrap();
    assert!((t / (rq.m_l * GRAVITY) - 1.0).abs() < 0.05, "mean tension {t} N vs {}", rq.m_l * GRAVITY);
    let sag = target.z - out.recorder.positions().last().unwrap().z;
    let predicted = rq.m_l * GRAVITY / (p.mass * Se3Gains::medium_quad().kp.z);
    assert!((sag - predicted).abs() < 0.2 * predicted, "sag {sag} vs {predicted}");
    assert!(m.get("max_swing_deg").unwrap() < 80.0);
    // The log holds the probe's channel and the rod in the scene.
    let bytes = std::fs::read(&path).unwrap();
    let (mut rod_msgs, mut rod_scene, mut scenes) = (0, 0, 0);
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        match msg.channel.topic.as_str() {
            "/rod" => rod_msgs += 1,
            "/scene" => {
                use foxglove::Decode;
                let u = foxglove::messages::SceneUpdate::decode(&msg.data[..]).unwrap();
                scenes += 1;
                if u.entities.iter().any(|e| e.id == "rod" && e.lines.len() == 1 && e.spheres.len() == 1) {
                    rod_scene += 1;
                }
            }
            _ => {}
        }
    }
    assert_eq!(rod_msgs, 400, "one /rod message per 20 ms log tick over 8 s");
    // The rod is in every /scene message (10 Hz: t = 0, 0.1, …, 8.0).
    assert_eq!((rod_scene, scenes), (81, 81));
    // HITCH_KEEP_LOGS=1 keeps the log to open in a viewer.
    if std::env::var_os("HITCH_KEEP_LOGS").is_some() {
        eprintln!("rod log kept: {}", path.display());
    } else {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn a_rod_state_with_omega_along_the_rod_is_rejected_before_the_run() {
    let rq = plant();
    let p = rq.quad.params().clone();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let stack = Se3Controller::new(model, Se3Gains::medium_quad());
    let (x, q, _) = swinging_start(&rq);
    let bad = (x, q, q.vec() * 0.5);
    let mut sim = Simulation::builder(rq, stack, Hover { p: Vector3::zeros(), yaw: 0.0 })
        .config(SimConfig { duration: 1.0, log_period: None, ..SimConfig::default() })
        .build()
        .unwrap();
    let e = sim.run(bad).unwrap_err().to_string();
    assert!(e.contains("rod angular velocity") && e.contains("0.49999") && e.contains("(ω ⊥ q)"), "{e}");
}
