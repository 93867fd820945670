//! The slung-load plant in the harness: a generic controller carries the load; the probe
//! measures the swing and the tension and draws the cable.

use hitch_control::prelude::*;
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
use hitch_dynamics::{Multirotor, params};
use hitch_scenario::families::slung::SlungProbe;
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_trajectory::{Hover, SmoothStep};
use nalgebra::Vector3;

/// The 1 kg quad with rotors up to 900 rad/s (32 N in all: thrust-to-weight 2.8 with the load)
/// and 15 ms motors, carrying 0.2 kg on 0.5 m of cable (the validation cases' vehicle).
fn vehicle_params() -> hitch_dynamics::MultirotorParams {
    hitch_dynamics::MultirotorParams { rotor_speed_max: 900.0, motor_tau: 0.015, ..params::generic_1kg() }
}

fn plant() -> (SlungLoad, VehicleModel, Allocator) {
    let p = vehicle_params();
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

/// The same load step flown by the quadrotor controller (load as a disturbance, its reference
/// the load's shifted up by the cable) and by the load controller; `(rms swing, max swing,
/// swing settling time, final load error)`.
fn step_both(duration: f64) -> [(f64, f64, f64, f64); 2] {
    use hitch_control::backstepping::{BacksteppingGains, QuadBackstepping};
    use hitch_control::load_backstepping::{LoadBackstepping, LoadGains};
    use hitch_core::slung::LoadSignal;
    use hitch_sim::sensors::TruthSignal;
    let rate = |model| RateController { model, k: Vector3::new(20.0, 20.0, 10.0) };
    let load_from = Vector3::new(0.0, 0.0, 1.5);
    let load_to = Vector3::new(1.0, 0.0, 1.5);
    let up = Vector3::new(0.0, 0.0, 0.5);
    // Control at 1 kHz, as in the validation case.
    let cfg = SimConfig { duration: 10.0, log_period: None, control_period: 0.001, ..SimConfig::default() };
    let metrics = |out: &hitch_sim::RunResult, x_l_end: Vector3<f64>| {
        let m = &out.metrics;
        (
            m.get("rms_swing_rad").unwrap(),
            m.get("max_swing_rad").unwrap(),
            m.get("swing_settling_time_s").unwrap(),
            (x_l_end - load_to).norm(),
        )
    };
    // Quadrotor controller.
    let (pl, model, alloc) = plant();
    let x0 = pl.hanging_state(load_from + up);
    let stack =
        QuadBackstepping::new(model, BacksteppingGains::paper()).unwrap().then(rate(model)).then(alloc);
    let step = hitch_trajectory::load::AsFlat {
        load: hitch_trajectory::load::LoadStep { from: load_from, to: load_to, t0: 1.0, duration, yaw: 0.0 },
        offset: up,
    };
    let mut sim = Simulation::builder(pl, stack, step)
        .probe(SlungProbe::new(1.0, 2f64.to_radians()))
        .config(SimConfig { trace_period: None, ..cfg })
        .build()
        .unwrap();
    let out_q = sim.run(x0).unwrap();
    assert!(matches!(out_q.termination, hitch_sim::Termination::Completed), "{:?}", out_q.termination);
    // Load controller (the vehicle model without the load: the controller knows the load).
    let (pl, _, alloc) = plant();
    let p = vehicle_params();
    let vmodel = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let stack =
        LoadBackstepping::new(vmodel, 0.2, 0.5, LoadGains::paper()).unwrap().then(rate(vmodel)).then(alloc);
    let step = hitch_trajectory::load::LoadStep { from: load_from, to: load_to, t0: 1.0, duration, yaw: 0.0 };
    let mut sim = Simulation::builder(pl, stack, step)
        .aux(TruthSignal::<LoadSignal>::default())
        .probe(SlungProbe::new(1.0, 2f64.to_radians()))
        .config(cfg)
        .build()
        .unwrap();
    let out_l = sim.run(x0).unwrap();
    let load_end = sim.probes.1.load_positions().last().unwrap().1;
    assert!(matches!(out_l.termination, hitch_sim::Termination::Completed), "{:?}", out_l.termination);
    // The load's final positions: the vehicle's, less the cable hanging still (the swing has
    // died out by then in both runs).
    let end_q = *out_q.recorder.positions().last().unwrap() - up;
    let end_l = load_end;
    [metrics(&out_q, end_q), metrics(&out_l, end_l)]
}

#[test]
fn the_load_controller_swings_less_than_the_quadrotor_controller() {
    // The paper's finding (Sec. 6, Figs. 8-9): on the same step the load controller swings the
    // load less and its swing dies out faster.
    let [quad, load] = step_both(2.0);
    println!(
        "quad controller: rms swing {:.4} rad, max {:.4}, settles {:.2} s, final load error {:.4} m",
        quad.0, quad.1, quad.2, quad.3
    );
    println!(
        "load controller: rms swing {:.4} rad, max {:.4}, settles {:.2} s, final load error {:.4} m",
        load.0, load.1, load.2, load.3
    );
    assert!(load.0 < quad.0, "rms swing: load {} vs quad {}", load.0, quad.0);
    assert!(load.2 < quad.2, "swing settling: load {} vs quad {}", load.2, quad.2);
    assert!(load.3 < 0.02 && quad.3 < 0.05, "{} {}", load.3, quad.3);
}

/// The flatness map's round trip: the load's figure-eight (flat outputs) → the nominal thrust
/// and torque → an open-loop simulation of the plant from the nominal state → the load's
/// position, which must come back as the figure-eight.
#[test]
fn flatness_round_trip_through_an_open_loop_simulation() {
    use hitch_core::integrate::rk4_step;
    use hitch_core::{Environment, Plant, S2, ThrustTorqueCmd, Trajectory};
    use hitch_dynamics::slung_load::SlungState;
    use hitch_trajectory::load::{LoadFigureEight, LoadVehicle, load_nominal};
    let (pl, _, _) = plant();
    let p = vehicle_params();
    // Drag off: the flatness map has none.
    let pl = SlungLoad::new(
        Multirotor::new(hitch_dynamics::MultirotorParams { drag_quadratic: Vector3::zeros(), ..p.clone() })
            .unwrap(),
        *pl.params(),
    )
    .unwrap();
    let v = LoadVehicle {
        quad_mass: p.mass,
        load_mass: 0.2,
        cable_length: 0.5,
        gravity: hitch_core::GRAVITY,
        inertia: p.inertia.diagonal(),
    };
    let eight = LoadFigureEight {
        center: Vector3::new(0.0, 0.0, 1.5),
        a: 1.5,
        b: 1.0,
        h: 0.2,
        period: 4.0,
        ramp: 2.0,
        yaw: 0.3,
    };
    let t0 = 1.0;
    let n0 = load_nominal(&v, &eight.eval(t0)).unwrap();
    let r0 = eight.eval(t0);
    let mut x = SlungState {
        x_l: r0.x[0],
        v_l: r0.x[1],
        q: S2::new(n0.q[0]).unwrap(),
        w: n0.w,
        x_q: n0.vehicle.p_w,
        v_q: n0.vehicle.v_w,
        q_wb: n0.vehicle.q_wb,
        w_b: n0.vehicle.w_b,
        rotor_speeds: [0.0; hitch_core::command::MAX_ROTORS],
        taut: true,
        compression_reported: false,
    };
    let env = Environment { gravity: hitch_core::GRAVITY, ..Environment::default() };
    let u = |t: f64| {
        let n = load_nominal(&v, &eight.eval(t)).unwrap();
        hitch_core::Actuation::ThrustTorque(ThrustTorqueCmd { thrust: n.thrust, torque_b: n.torque_b })
    };
    let h = 1e-3;
    let mut worst: f64 = 0.0;
    let steps = 2000; // 2 s, past the end of the ramp and through half an eight
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        x = rk4_step(t, &x, h, |s, xs| pl.derivative(s, xs, &u(s), &env));
        let want = eight.eval(t + h).x[0];
        worst = worst.max((x.x_l - want).norm());
    }
    println!("flatness round trip: worst load position error over 2 s open loop {worst:.3e} m");
    // RK4 at 1 ms on an open-loop (marginally stable) system: the error is the integrator's.
    assert!(worst < 1e-6, "{worst}");
    assert!(x.taut);
}

/// The geometric controller (Sreenath, Lee & Kumar) flies the load through an aggressive
/// figure-eight: the error stays at centimetres, and the flatness feedforward is what keeps it
/// there (without it the error is several times larger).
#[test]
fn the_geometric_controller_tracks_an_aggressive_load_eight() {
    use hitch_control::load_geometric::{LoadGeometric, LoadGeometricGains};
    use hitch_core::slung::LoadSignal;
    use hitch_scenario::families::slung::LoadPosition;
    use hitch_sim::sensors::TruthSignal;
    use hitch_sim::tracking::Track;
    use hitch_trajectory::load::LoadFigureEight;
    let eight = LoadFigureEight {
        center: Vector3::new(0.0, 0.0, 1.5),
        a: 1.5,
        b: 1.0,
        h: 0.2,
        period: 4.0,
        ramp: 2.0,
        yaw: 0.0,
    };
    let fly = |ff: bool| {
        let (pl, _, alloc) = plant();
        let p = vehicle_params();
        let vmodel = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
        let mut c = LoadGeometric::new(vmodel, 0.2, 0.5, LoadGeometricGains::default_1kg()).unwrap();
        c.feedforward = ff;
        let x0 = pl.hanging_state(eight.center + Vector3::new(0.0, 0.0, 0.5));
        let mut sim = Simulation::builder(pl, c.then(alloc), eight)
            .aux(TruthSignal::<LoadSignal>::default())
            .probe(SlungProbe::new(0.0, 0.01))
            .probe(Track::new(LoadPosition).after(3.0))
            .config(SimConfig {
                duration: 11.0,
                log_period: None,
                control_period: 0.002,
                ..SimConfig::default()
            })
            .build()
            .unwrap();
        let out = sim.run(x0).unwrap();
        assert!(matches!(out.termination, hitch_sim::Termination::Completed), "{:?}", out.termination);
        out.metrics
    };
    let with = fly(true);
    let without = fly(false);
    let (e1, e0) =
        (with.get("rms_load_err_after_3s_m").unwrap(), without.get("rms_load_err_after_3s_m").unwrap());
    println!(
        "geometric: rms load error after 3 s {e1:.4} m with feedforward, {e0:.4} m without; min tension {:.3} N",
        with.get("min_tension_n").unwrap()
    );
    assert!(e1 < 0.05, "{e1}");
    assert!(e1 < 0.5 * e0, "{e1} vs {e0}");
    assert!(with.get("min_tension_n").unwrap() > 0.0 && with.get("slack_episodes") == Some(0.0));
}

/// The load controller on the paper's Vicon-class measurements: the load markers' noise
/// (1 mm, 1 cm/s, 0.5°, 0.05 rad/s) sampled at the 100 Hz control rate. Its attitude feedforward
/// is computed, not differenced, so the noise is not amplified: the load lands within 1 cm and
/// swings as much as on clean measurements.
#[test]
fn the_load_controller_flies_on_noisy_markers_at_100_hz() {
    use hitch_control::load_backstepping::{LoadBackstepping, LoadGains};
    use hitch_scenario::families::slung::LoadMarkers;
    use hitch_trajectory::load::LoadStep;
    let fly = |markers: LoadMarkers| {
        let (pl, _, alloc) = plant();
        let p = vehicle_params();
        let vmodel = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
        let stack = LoadBackstepping::new(vmodel, 0.2, 0.5, LoadGains::paper())
            .unwrap()
            .then(RateController { model: vmodel, k: Vector3::new(20.0, 20.0, 10.0) })
            .then(alloc);
        let to = Vector3::new(1.0, 0.0, 1.5);
        let step = LoadStep { from: Vector3::new(0.0, 0.0, 1.5), to, t0: 1.0, duration: 2.0, yaw: 0.0 };
        let mut sim = Simulation::builder(pl, stack, step)
            .aux(markers)
            .probe(SlungProbe::new(1.0, 2f64.to_radians()))
            .config(SimConfig {
                duration: 10.0,
                log_period: None,
                control_period: 0.01,
                ..SimConfig::default()
            })
            .build()
            .unwrap();
        let out = sim.run(pl_start()).unwrap();
        assert!(matches!(out.termination, hitch_sim::Termination::Completed), "{:?}", out.termination);
        let end = sim.probes.1.load_positions().last().unwrap().1;
        (out.metrics.get("rms_swing_rad").unwrap(), (end - to).norm())
    };
    let clean = fly(LoadMarkers { position_std: 0.0, velocity_std: 0.0, direction_std: 0.0, rate_std: 0.0 });
    let noisy = fly(LoadMarkers::default());
    println!(
        "load controller at 100 Hz: clean rms swing {:.4} rad, final {:.4} m; noisy {:.4} rad, {:.4} m",
        clean.0, clean.1, noisy.0, noisy.1
    );
    assert!(clean.1 < 1e-3 && noisy.1 < 0.01, "{clean:?} {noisy:?}");
    assert!((noisy.0 - clean.0).abs() < 0.05 * clean.0, "{clean:?} {noisy:?}");
}

fn pl_start() -> hitch_dynamics::slung_load::SlungState {
    plant().0.hanging_state(Vector3::new(0.0, 0.0, 2.0))
}
