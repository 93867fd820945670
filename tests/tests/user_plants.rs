//! Plants written outside hitch-dynamics are flown by the existing controller stack, and the
//! capability mechanism works end to end (signal, sensor, signal-hungry controller).

use hitch_control::prelude::*;
use hitch_core::{GRAVITY, RigidBodyState, RotorLayout};
use hitch_dynamics::{Multirotor, params};
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_sim::sensors::TruthSignal;
use hitch_tests::{ElasticLineQuad, LineForce, LineForceFeedforward, LoadCell, PayloadQuad};
use hitch_trajectory::{Circle, Hover};
use nalgebra::{Matrix3, Vector3};

fn cfg(duration: f64) -> SimConfig {
    SimConfig { duration, log_period: None, ..SimConfig::default() }
}

#[test]
fn payload_quad_written_by_a_user_is_flown_by_the_se3_stack() {
    let layout = RotorLayout::x_quad(0.2, 0.016).unwrap();
    let j = Matrix3::from_diagonal(&Vector3::new(0.025, 0.025, 0.03));
    // 0.3 kg payload 5 cm forward and 10 cm below the centre: CoM shifts, inertia grows.
    let plant = PayloadQuad::new(1.0, j, layout, 0.3, Vector3::new(0.05, 0.0, -0.1));
    assert!((plant.com_b - Vector3::new(0.3 * 0.05 / 1.3, 0.0, -0.3 * 0.1 / 1.3)).norm() < 1e-15);
    // The controller knows the total mass and the new inertia, not the CoM shift.
    let model =
        VehicleModel { mass: plant.mass, inertia: plant.inertia, gravity: GRAVITY, drag_b: Vector3::zeros() };
    let gains = Se3Gains::medium_quad();
    let alloc = Allocator::new(layout, 0.0, 8.0).unwrap();
    let target = Vector3::new(0.0, 0.0, 2.0);
    let (c_x, m, j_yy) = (plant.com_b.x, plant.mass, plant.inertia[(1, 1)]);
    let stack = Se3Controller::new(model, gains).then(alloc);
    let mut sim = Simulation::builder(plant, stack, Hover { p: target, yaw: 0.0 })
        .config(SimConfig { trace_period: Some(0.1), ..cfg(15.0) })
        .build()
        .unwrap();
    let out = sim.run(RigidBodyState::at_rest(target)).unwrap();
    assert_eq!(out.termination, hitch_sim::Termination::Completed);
    // Closed form of the steady offset: the thrust's moment about the shifted CoM,
    // τ_y = c_x m g, is held by an attitude error e_R = τ_y/(J_yy k_R); that tilt of the thrust
    // is balanced by the position loop, g e_R = k_p e_x. So |e_x| = g² c_x m/(J_yy k_R k_p).
    let predicted = GRAVITY * GRAVITY * c_x * m / (j_yy * gains.kr.y * gains.kp.x);
    let last = out.trace.last().unwrap();
    let e = (last.x.p_w - target).norm();
    assert!((e - predicted).abs() < 0.03 * predicted, "offset {e} vs predicted {predicted}");

    // And it flies a circle with the same stack.
    let plant = PayloadQuad::new(1.0, j, layout, 0.3, Vector3::new(0.05, 0.0, -0.1));
    let stack = Se3Controller::new(model, gains).then(alloc);
    let circle = Circle { center: target, radius: 1.0, period: 8.0, ramp: 2.0, yaw: 0.0 };
    let mut sim = Simulation::builder(plant, stack, circle).config(cfg(12.0)).build().unwrap();
    let out = sim.run(RigidBodyState::at_rest(target + Vector3::new(1.0, 0.0, 0.0))).unwrap();
    assert_eq!(out.termination, hitch_sim::Termination::Completed);
    assert!(out.recorder.rms_after(4.0) < 1.5 * predicted, "circle rms {}", out.recorder.rms_after(4.0));
}

fn elastic_plant() -> ElasticLineQuad {
    let quad = Multirotor::new(params::generic_1kg()).unwrap();
    // Anchor on the ground 1 m west; rest length 1 m; 4 N/m: at the hover point (1.41 m away)
    // the line pulls with ~1.7 N toward the anchor.
    ElasticLineQuad { quad, anchor: Vector3::new(-1.0, 0.0, 0.0), k: 4.0, l0: 1.0 }
}

fn se3_stack() -> hitch_control::stack::Then<Se3Controller, Allocator> {
    let p = params::generic_1kg();
    let quad = Multirotor::new(p.clone()).unwrap();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let alloc = Allocator::new(*quad.layout(), 0.0, p.max_rotor_thrust()).unwrap();
    Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc)
}

#[test]
fn capability_mechanism_end_to_end() {
    let target = Vector3::new(0.0, 0.0, 1.0);
    let plant = elastic_plant();
    let f_hover = plant.line_force(&target);
    assert!(f_hover.norm() > 1.5);
    let x0 = plant.quad.hover_state(target);

    // A generic controller flies the plant: the line is an unmodelled disturbance.
    let mut generic = Simulation::builder(elastic_plant(), se3_stack(), Hover { p: target, yaw: 0.0 })
        .config(cfg(10.0))
        .build()
        .unwrap();
    let e_generic = generic.run(x0).unwrap().recorder.rms_after(6.0);
    // Steady state of a PD loop under a constant force: |f|/(m k_p) ≈ 1.7/6 ≈ 0.28 m, less as the
    // vehicle drifts toward the anchor and the line relaxes.
    assert!(e_generic > 0.1, "generic error {e_generic}");

    // The signal-hungry controller with a load cell on the line: the feedforward cancels it.
    let ff = LineForceFeedforward::new(se3_stack(), 1.0);
    let mut with_ff = Simulation::builder(elastic_plant(), ff, Hover { p: target, yaw: 0.0 })
        .aux(LoadCell::default())
        .config(cfg(10.0))
        .build()
        .unwrap();
    let e_ff = with_ff.run(x0).unwrap().recorder.rms_after(6.0);
    assert!(e_ff < 0.01 * e_generic.max(0.1) + 1e-3, "feedforward error {e_ff} vs generic {e_generic}");

    // The truth-signal sensor from hitch-sim works with any plant that provides the signal.
    let ff = LineForceFeedforward::new(se3_stack(), 1.0);
    let mut truth = Simulation::builder(elastic_plant(), ff, Hover { p: target, yaw: 0.0 })
        .aux(TruthSignal::<LineForce>::default())
        .config(cfg(10.0))
        .build()
        .unwrap();
    let e_truth = truth.run(x0).unwrap().recorder.rms_after(6.0);
    assert!((e_truth - e_ff).abs() < 1e-12, "same measurement, same run");
}

#[test]
fn a_biased_load_cell_leaves_the_predicted_offset() {
    // With a load-cell bias b, the feedforward leaves the PD loop to fight −b: at steady state
    // m k_p e = −b per axis (k_p = 6 in x for medium_quad): a closed-form check of the wiring.
    let target = Vector3::new(0.0, 0.0, 1.0);
    let plant = elastic_plant();
    let x0 = plant.quad.hover_state(target);
    let bias = Vector3::new(0.3, 0.0, 0.0);
    let ff = LineForceFeedforward::new(se3_stack(), 1.0);
    let mut sim = Simulation::builder(elastic_plant(), ff, Hover { p: target, yaw: 0.0 })
        .aux(LoadCell { bias })
        .config(SimConfig { trace_period: Some(0.1), ..cfg(15.0) })
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    let last = out.trace.last().unwrap();
    let ex = last.x.p_w.x - target.x;
    // Commanded force m(−k_p e + a_ref − (f + b)/m) plus the true line force f: the line cancels
    // exactly (measured at the current position), leaving m k_p e_x = −b_x.
    let predicted = -bias.x / (1.0 * 6.0);
    assert!((ex - predicted).abs() < 1e-3, "e_x {ex} vs {predicted}");
}
