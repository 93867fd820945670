//! The slung-load plant in the harness: a generic controller carries the load; the probe
//! measures the swing and the tension and draws the cable.

use hitch_control::prelude::*;
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
use hitch_dynamics::{Multirotor, params};
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_sim::slung::SlungProbe;
use hitch_trajectory::{Hover, SmoothStep};
use nalgebra::Vector3;

fn plant() -> (SlungLoad, VehicleModel, Allocator) {
    let p = params::generic_1kg();
    let quad = Multirotor::new(p.clone()).unwrap();
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    // The controller's model carries the load's weight (an engineer's first guess: total mass).
    let model = VehicleModel::new(p.mass + 0.2, p.inertia.diagonal()).unwrap();
    let pl =
        SlungLoad::new(quad, SlungLoadParams { load_mass: 0.2, cable_length: 0.5, hybrid: true }).unwrap();
    (pl, model, alloc)
}

#[test]
fn a_generic_controller_hovers_with_the_load_hanging_still() {
    // SE(3) with the total mass as its model: the hanging load is an exact equilibrium, so the
    // vehicle holds its point, the cable stays vertical and the tension is the load's weight.
    let (pl, model, alloc) = plant();
    let target = Vector3::new(0.0, 0.0, 2.0);
    let x0 = pl.hanging_state(target);
    let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
    let mut sim = Simulation::builder(pl, stack, Hover { p: target, yaw: 0.0 })
        .probe(SlungProbe::new(0.0, 0.01))
        .config(SimConfig { duration: 5.0, log_period: None, ..SimConfig::default() })
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    let m = &out.metrics;
    assert!(m.get("max_pos_err_m").unwrap() < 1e-9, "{:?}", m.get("max_pos_err_m"));
    assert!(m.get("max_swing_rad").unwrap() < 1e-7);
    let w = 0.2 * hitch_core::GRAVITY;
    assert!(
        (m.get("min_tension_n").unwrap() - w).abs() < 1e-6
            && (m.get("max_tension_n").unwrap() - w).abs() < 1e-6
    );
    assert_eq!(m.get("slack_episodes"), Some(0.0));
}

#[test]
fn a_step_swings_the_load_and_the_log_draws_the_cable() {
    let (pl, model, alloc) = plant();
    let from = Vector3::new(0.0, 0.0, 2.0);
    let to = Vector3::new(1.0, 0.0, 2.0);
    let x0 = pl.hanging_state(from);
    let stack = Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc);
    // 1 m in 3 s (a 1 s step asks this 1.7 thrust-to-weight vehicle for more than it has once
    // the load swings: it tilts past 60° and diverges).
    let step = SmoothStep { from, to, yaw_from: 0.0, yaw_to: 0.0, t0: 1.0, duration: 3.0 };
    let path = std::env::temp_dir().join("hitch_slung_step.mcap");
    let mut sim = Simulation::builder(pl, stack, step)
        .probe(SlungProbe::new(1.0, 2f64.to_radians()))
        .config(SimConfig { duration: 8.0, ..SimConfig::default() })
        .log_to(&path, 0.2)
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    assert!(
        matches!(out.termination, hitch_sim::Termination::Completed),
        "{:?} {:?}",
        out.termination,
        out.events
    );
    let m = &out.metrics;
    println!(
        "max swing {:.3} rad, tension {:.3}..{:.3} N",
        m.get("max_swing_rad").unwrap(),
        m.get("min_tension_n").unwrap(),
        m.get("max_tension_n").unwrap()
    );
    // The load swings (the controller does not know of it) and the cable stays taut.
    assert!(m.get("max_swing_rad").unwrap() > 0.05, "{:?}", m.get("max_swing_rad"));
    assert!(m.get("min_tension_n").unwrap() > 0.0);
    // The vehicle ends near its target (the swing moves it by centimetres).
    let p_end = *out.recorder.positions().last().unwrap();
    assert!((p_end - to).norm() < 0.1, "{p_end:?}");
    // The log has the load channel and the scene's cable and load.
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let topics: Vec<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
    assert!(topics.iter().any(|t| t == "/load"), "{topics:?}");
}

#[test]
fn the_backstepping_controller_carries_the_load_through_a_step() {
    // Santos' quadrotor backstepping (Sec. 3.1) on body rates, lowered by the rate loop and the
    // allocation, with the load as a disturbance: it holds the hanging equilibrium exactly and
    // takes the vehicle through a 1 m step in 3 s to within a centimetre.
    use hitch_control::backstepping::{BacksteppingGains, QuadBackstepping};
    let (pl, model, alloc) = plant();
    let from = Vector3::new(0.0, 0.0, 2.0);
    let to = Vector3::new(1.0, 0.0, 2.0);
    let stack = QuadBackstepping::new(model, BacksteppingGains::paper())
        .unwrap()
        .then(RateController { model, k: Vector3::new(20.0, 20.0, 10.0) })
        .then(alloc);
    let step = SmoothStep { from, to, yaw_from: 0.0, yaw_to: 0.0, t0: 1.0, duration: 3.0 };
    let x0 = pl.hanging_state(from);
    let mut sim = Simulation::builder(pl, stack, step)
        .probe(SlungProbe::new(1.0, 2f64.to_radians()))
        .config(SimConfig { duration: 10.0, log_period: None, ..SimConfig::default() })
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    assert!(matches!(out.termination, hitch_sim::Termination::Completed), "{:?}", out.termination);
    let pos = out.recorder.positions();
    let before = out.recorder.times().iter().position(|t| *t >= 0.99).unwrap();
    assert!((pos[before] - from).norm() < 1e-9, "held the equilibrium: {:?}", pos[before] - from);
    assert!((pos.last().unwrap() - to).norm() < 0.01, "{:?}", pos.last());
    assert!(out.metrics.get("max_swing_rad").unwrap() > 0.02);
}
