//! Benchmarks behind `cargo xtask bench`: plant step, each controller layer's update, the LQR
//! solves, Freyja's controller and observer, the ESKF's propagation and GNSS update, the
//! tethered plant's step and its controller's update, the slung-load plant's step and the
//! quadrotor and load backstepping updates, the contact tool's step (free, with its parry
//! query, and pressing) and its force controller's update, and the closed-loop `circle_crazyflie`
//! (log off and on, and four runs side by side in lanes), `freyja_hover_wind` and tether patrol
//! (`tether_case_a`) runs; the multirotor's RK4 step alone and four in lanes; cooperative
//! transport: the plant's step (three vehicles and RotorTM's triangular payload), the
//! cooperative controller's update with RotorTM's and hitch's bounded split, and the 25 s
//! `cooperative_circle` run.

use criterion::{Criterion, criterion_group, criterion_main};
use hitch_control::prelude::*;
use hitch_core::integrate::rk4_step;
use hitch_core::{
    AccelerationCmd, Actuation, AttitudeThrustCmd, Controller, Environment, FlatReference, Plant,
    RatesThrustCmd, ThrustTorqueCmd, Trajectory,
};
use hitch_dynamics::{Multirotor, params};
use hitch_scenario::{RunOptions, Scenario};
use hitch_trajectory::{Circle, ConstrainedProblem, EndCondition, Limits, WaypointProblem, flat_inputs};
use nalgebra::{UnitQuaternion, Vector3};
use std::hint::black_box;

fn plant(c: &mut Criterion) {
    let quad = Multirotor::new(params::crazyflie()).unwrap();
    let x0 = quad.hover_state(Vector3::new(0.0, 0.0, 1.0));
    let u = Actuation::Rotors(quad.hover_thrusts());
    let env = Environment::default();
    let mut g = c.benchmark_group("plant");
    g.bench_function("multirotor_rk4_step", |b| {
        b.iter(|| rk4_step(0.0, black_box(&x0), 1e-3, |t, s| quad.derivative(t, s, &u, &env)))
    });
    g.bench_function("multirotor_derivative", |b| b.iter(|| quad.derivative(0.0, black_box(&x0), &u, &env)));
    // Four vehicles' RK4 step in AVX2 lanes (hitch_core::lanes): compare with four of the above.
    use hitch_core::lanes::{BatchPlant, LANES};
    let quads: [Multirotor; LANES] = std::array::from_fn(|l| {
        let mut p = params::crazyflie();
        p.mass *= 1.0 + 0.01 * l as f64;
        Multirotor::new(p).unwrap()
    });
    let batch = Multirotor::batch(std::array::from_fn(|l| &quads[l])).unwrap();
    let xs = [x0; LANES];
    g.bench_function("multirotor_rk4_step_4_lanes", |b| {
        b.iter(|| {
            Multirotor::rk4_step_lanes(
                &batch,
                std::array::from_fn(|l| &quads[l]),
                0.0,
                black_box(&xs),
                1e-3,
                [&u; LANES],
                [&env; LANES],
            )
        })
    });
    g.finish();
}

fn controllers(c: &mut Criterion) {
    let p = params::crazyflie();
    let quad = Multirotor::new(p.clone()).unwrap();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let circle =
        Circle { center: Vector3::new(0.0, 0.0, 1.0), radius: 1.5, period: 6.0, ramp: 0.0, yaw: 0.0 };
    let r: FlatReference = circle.eval(1.3);
    let mut x = quad.hover_state(r.p + Vector3::new(0.01, -0.02, 0.005)).body;
    x.v_w = r.v;
    x.q_wb = UnitQuaternion::from_euler_angles(0.05, -0.1, 0.2);
    let mut se3 = Se3Controller::new(model, Se3Gains::crazyflie_100hz());
    let mut c = c.benchmark_group("control");
    c.bench_function("se3_update", |b| b.iter(|| se3.update(1.3, black_box(&x), &(), black_box(&r))));
    let mut pd = PositionPd { kp: Vector3::repeat(6.0), kv: Vector3::repeat(4.0) };
    c.bench_function("position_pd_update", |b| b.iter(|| pd.update(1.3, black_box(&x), &(), black_box(&r))));
    let mut inv = AccelerationInversion::new(model, 0.6);
    let acc = AccelerationCmd { a_w: Vector3::new(1.0, 0.5, 0.2), yaw: 0.3, yaw_rate: 0.1 };
    c.bench_function("acceleration_inversion_update", |b| {
        b.iter(|| inv.update(1.3, black_box(&x), &(), black_box(&acc)))
    });
    let mut att = AttitudeController { k: Vector3::repeat(8.0), max_rate: Vector3::repeat(6.0) };
    let at = AttitudeThrustCmd {
        q_wb: UnitQuaternion::from_euler_angles(0.1, 0.0, 0.3),
        thrust: 0.3,
        w_ff_b: Vector3::zeros(),
    };
    c.bench_function("attitude_update", |b| b.iter(|| att.update(1.3, black_box(&x), &(), black_box(&at))));
    let mut rate = RateController { model, k: Vector3::repeat(20.0) };
    let rt = RatesThrustCmd { w_b: Vector3::new(0.1, -0.2, 0.05), thrust: 0.3 };
    c.bench_function("rate_update", |b| b.iter(|| rate.update(1.3, black_box(&x), &(), black_box(&rt))));
    let mut alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    let tt = ThrustTorqueCmd { thrust: 0.32, torque_b: Vector3::new(1e-4, -2e-4, 1e-5) };
    c.bench_function("allocation_update", |b| {
        b.iter(|| alloc.update(1.3, black_box(&x), &(), black_box(&tt)))
    });
    // The feedback-linearised translational model of the Freyja paper: state [p, v, ψ], input
    // [a, ψ̇], with the open-source Freyja's default weights.
    let mut a = nalgebra::DMatrix::zeros(7, 7);
    let mut bm = nalgebra::DMatrix::zeros(7, 4);
    for i in 0..3 {
        a[(i, i + 3)] = 1.0;
        bm[(i + 3, i)] = 1.0;
    }
    bm[(6, 3)] = 1.0;
    let q = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        1.0, 1.0, 8.0, 0.01, 0.01, 0.1, 1.0,
    ]));
    let rr = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.8, 0.8, 0.8, 1.0]));
    c.bench_function("lqr_7_states", |b| {
        b.iter(|| hitch_control::riccati::lqr(black_box(&a), &bm, &q, &rr).unwrap())
    });
    // The same sampled at 20 ms (exact zero-order hold of the integrators).
    let h = 0.02;
    let ad = nalgebra::DMatrix::identity(7, 7) + &a * h;
    let bd = &bm * h + &a * &bm * (h * h / 2.0);
    c.bench_function("dlqr_7_states", |b| {
        b.iter(|| hitch_control::riccati::dlqr(black_box(&ad), &bd, &q, &rr).unwrap())
    });
    // Freyja's LQG update (feedback, compensation, feedforward; the observer's mean every
    // update and its covariance and fusion every other update at 100 Hz / 50 Hz).
    let mut freyja = hitch_control::freyja::FreyjaController::new(Default::default()).unwrap();
    let mut t = 0.0;
    c.bench_function("freyja_update", |b| {
        b.iter(|| {
            t += 0.01;
            freyja.update(t, black_box(&x), &(), black_box(&r))
        })
    });
    let mut obs = hitch_control::bias_observer::BiasObserver::new(Default::default()).unwrap();
    obs.initialise(&Vector3::zeros(), &Vector3::zeros());
    let (p, v, u) =
        (Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.01, 0.0, -0.02), Vector3::new(0.1, 0.0, 0.2));
    c.bench_function("bias_observer_step", |b| {
        b.iter(|| {
            obs.propagate_mean(0.02, black_box(&u));
            obs.update(black_box(&p), black_box(&v));
        })
    });
}

fn estimation(c: &mut Criterion) {
    use hitch_core::{Estimator, GnssSample, ImuSample, Measurement};
    use hitch_estimation::eskf::{Eskf, EskfParams};
    let x0 = hitch_core::RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 2.0));
    let mut g = c.benchmark_group("estimation");
    let mut f = Eskf::new(EskfParams { history: 0.0, ..Default::default() }, &x0).unwrap();
    let mut t = 0.0;
    let gyro = Vector3::new(0.01, -0.02, 0.03);
    let accel = Vector3::new(0.1, 0.0, 9.81);
    g.bench_function("eskf_propagate", |b| {
        b.iter(|| {
            t += 0.005;
            f.predict(black_box(&ImuSample { t, gyro_b: gyro, accel_b: accel }))
        })
    });
    // The position-and-velocity fix at the filter's time (no re-propagation), fused again and
    // again into a filter propagated for 1 s: the arithmetic does not depend on the values
    // (copying a fresh filter per iteration would time its first-touch page faults instead).
    let mut f = Eskf::new(EskfParams { history: 0.0, ..Default::default() }, &x0).unwrap();
    let level = Vector3::new(0.0, 0.0, 9.80665);
    for k in 0..=200 {
        f.predict(&ImuSample { t: k as f64 * 0.005, gyro_b: Vector3::zeros(), accel_b: level });
    }
    let fix = Measurement::Gnss(GnssSample {
        t: 1.0,
        p_w: x0.p_w + Vector3::new(0.01, -0.02, 0.01),
        v_w: Some(Vector3::new(0.01, 0.0, -0.01)),
        std_p_w: None,
        std_v: None,
    });
    g.bench_function("eskf_gnss_update", |b| b.iter(|| f.correct(black_box(&fix))));
    // One IMU propagation and one fix, as at every GNSS period in flight.
    let mut f = Eskf::new(EskfParams { history: 0.0, ..Default::default() }, &x0).unwrap();
    let mut t = 0.0;
    g.bench_function("eskf_propagate_and_gnss_update", |b| {
        b.iter(|| {
            t += 0.005;
            f.predict(&ImuSample { t, gyro_b: Vector3::zeros(), accel_b: level });
            f.correct(black_box(&Measurement::Gnss(GnssSample {
                t,
                p_w: x0.p_w,
                v_w: Some(Vector3::zeros()),
                std_p_w: None,
                std_v: None,
            })))
        })
    });
    g.finish();
}

/// A pseudo-random 3-D course of `n` waypoints (deterministic).
fn course(n: usize) -> WaypointProblem {
    let waypoints: Vec<Vector3<f64>> = (0..n)
        .map(|i| {
            let t = i as f64;
            Vector3::new(3.0 * (0.7 * t).sin(), 2.0 * (1.3 * t).cos(), 1.5 + 0.5 * (0.4 * t).sin())
        })
        .collect();
    let durations = vec![1.2; n - 1];
    WaypointProblem {
        waypoints,
        durations,
        order: 4,
        start: EndCondition::Rest,
        end: EndCondition::Rest,
        t0: 0.0,
    }
}

fn trajectory(c: &mut Criterion) {
    let mut g = c.benchmark_group("trajectory");
    for n in [10usize, 100, 1500] {
        let pb = course(n);
        g.bench_function(format!("minsnap_{n}_waypoints"), |b| b.iter(|| black_box(&pb).solve().unwrap()));
    }
    let pb10 = course(11);
    let free = pb10.solve().unwrap().trajectory;
    let vmax = free.sample(4000).iter().map(|(_, r)| r.v.norm()).fold(0.0, f64::max);
    let cp = ConstrainedProblem::new(
        pb10,
        Limits { v_norm: Some(0.9 * vmax), a_norm: Some(6.0), ..Limits::default() },
    );
    cp.solve().expect("the benchmark's constrained problem is feasible");
    g.bench_function("constrained_10_segments", |b| b.iter(|| black_box(&cp).solve().unwrap()));
    let j = nalgebra::Matrix3::from_diagonal(&Vector3::new(0.025, 0.025, 0.03));
    let r = free.eval(3.3);
    g.bench_function("flatness_map", |b| b.iter(|| flat_inputs(black_box(&r), 1.0, &j, 9.80665).unwrap()));
    let sol = course(100).solve().unwrap().trajectory;
    g.bench_function("piecewise_eval_100_segments", |b| b.iter(|| sol.eval(black_box(57.3))));
    g.finish();
}

fn closed_loop(c: &mut Criterion) {
    let text = hitch_validation::scenarios::shipped("circle_crazyflie").unwrap();
    let sc = Scenario::from_toml(text).unwrap();
    let mut g = c.benchmark_group("loop");
    g.sample_size(20);
    g.bench_function("circle_crazyflie_10s_log_off", |b| b.iter(|| sc.run(RunOptions::default()).unwrap()));
    // Four runs of it side by side in lanes, as a campaign flies them: compare with four of the
    // above.
    let prep = || sc.clone().prepare(RunOptions::default()).unwrap();
    g.bench_function("circle_crazyflie_10s_4_runs_in_lanes", |b| {
        b.iter(|| prep().run_beside((1..4).map(|_| prep()).collect()))
    });
    let out = std::env::temp_dir().join("hitch_bench_circle_crazyflie.mcap");
    g.bench_function("circle_crazyflie_10s_log_on", |b| {
        b.iter(|| sc.run(RunOptions { out: Some(out.clone()), ..Default::default() }).unwrap())
    });
    // The full Freyja pipeline: 60 s hover in gusty wind, ESKF on IMU + RTK-GNSS + compass,
    // LQG, inversion, attitude, rate, allocation, rotor plant at 1 kHz; log off.
    let hw = Scenario::from_toml(hitch_validation::scenarios::shipped("freyja_hover_wind").unwrap()).unwrap();
    g.bench_function("freyja_hover_wind_60s_log_off", |b| b.iter(|| hw.run(RunOptions::default()).unwrap()));
    // The 50 s tether patrol: tethered plant on the patrolling platform, encoders and feed,
    // the DFL at 1 kHz, the tether probe; log off.
    let tp = Scenario::from_toml(hitch_validation::scenarios::shipped("tether_case_a").unwrap()).unwrap();
    g.bench_function("tether_patrol_50s_log_off", |b| b.iter(|| tp.run(RunOptions::default()).unwrap()));
    g.finish();
}

fn slung(c: &mut Criterion) {
    use hitch_control::backstepping::{BacksteppingGains, QuadBackstepping};
    use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
    let p = params::generic_1kg();
    let plant = SlungLoad::new(
        Multirotor::new(p.clone()).unwrap(),
        SlungLoadParams { load_mass: 0.2, cable_length: 0.5, hybrid: true },
    )
    .unwrap();
    let mut x = plant.hanging_state(Vector3::new(0.0, 0.0, 2.0));
    let q = Vector3::new(0.3f64.sin(), 0.0, -0.3f64.cos());
    x.q = hitch_core::S2::new(q).unwrap();
    x.w = x.q.project(&Vector3::new(0.2, 1.0, 0.0));
    x.x_l = x.x_q + q * 0.5;
    let u = Actuation::Rotors(plant.vehicle_model().hover_thrusts());
    let env = Environment::default();
    let mut g = c.benchmark_group("slung");
    g.bench_function("plant_rk4_step", |b| {
        b.iter(|| rk4_step(0.0, black_box(&x), 1e-3, |t, s| plant.derivative(t, s, &u, &env)))
    });
    let model = VehicleModel::new(p.mass + 0.2, p.inertia.diagonal()).unwrap();
    let mut bs = QuadBackstepping::new(model, BacksteppingGains::paper()).unwrap();
    let body = plant.vehicle(&x);
    let r = FlatReference::hover(Vector3::new(0.5, 0.0, 2.0), 0.0);
    g.bench_function("quad_backstepping_update", |b| {
        b.iter(|| bs.update(0.0, black_box(&body), &(), black_box(&r)))
    });
    use hitch_control::load_backstepping::{LoadBackstepping, LoadGains};
    let vmodel = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let mut lb = LoadBackstepping::new(vmodel, 0.2, 0.5, LoadGains::paper()).unwrap();
    let y = plant.load(&x);
    let rl = hitch_core::slung::LoadReference::hover(Vector3::new(0.5, 0.0, 1.5), 0.0);
    let mut tl = 0.0;
    g.bench_function("load_backstepping_update", |b| {
        b.iter(|| {
            tl += 1e-3;
            lb.control(tl, black_box(&body), black_box(&y), black_box(&rl))
        })
    });
    // The geometric controller on a moving load reference (the flatness feedforward evaluated
    // at every update), and the hierarchical ones.
    use hitch_control::hierarchical::{
        LoadHierarchical, LoadHierarchicalGains, QuadHierarchical, QuadHierarchicalGains,
    };
    use hitch_control::load_geometric::{LoadGeometric, LoadGeometricGains};
    use hitch_core::Trajectory;
    let eight = hitch_trajectory::load::LoadFigureEight {
        center: Vector3::new(0.0, 0.0, 1.5),
        a: 1.5,
        b: 1.0,
        h: 0.2,
        period: 4.0,
        ramp: 0.0,
        yaw: 0.0,
    };
    let re = eight.eval(0.7);
    let mut geo = LoadGeometric::new(vmodel, 0.2, 0.5, LoadGeometricGains::default_1kg()).unwrap();
    g.bench_function("load_geometric_update", |b| {
        b.iter(|| geo.control(black_box(&body), black_box(&y), black_box(&re)))
    });
    let mut lh = LoadHierarchical::new(vmodel, 0.2, 0.5, LoadHierarchicalGains::default()).unwrap();
    g.bench_function("load_hierarchical_update", |b| {
        b.iter(|| lh.control(black_box(&body), black_box(&y), black_box(&rl)))
    });
    let mut qh = QuadHierarchical::new(model, QuadHierarchicalGains::default()).unwrap();
    g.bench_function("quad_hierarchical_update", |b| {
        b.iter(|| qh.update(0.0, black_box(&body), &(), black_box(&r)))
    });
    g.finish();
}

fn contact(c: &mut Criterion) {
    use hitch_control::force_control::{CascadeGains, ParallelForceControl, PositionCascade};
    use hitch_core::Sampled;
    use hitch_core::contact::{ContactSignal, MasterCommand};
    use hitch_core::{Provides, Wrench};
    use hitch_dynamics::contact_tool::{ContactTool, ContactToolParams, ToolParams};
    use hitch_validation::contact::{force_params, plate, vehicle};
    let p = vehicle();
    let tool = ToolParams::mohammadi2021();
    let plant = ContactTool::new(
        Multirotor::new(p.clone()).unwrap(),
        ContactToolParams { tool, surfaces: vec![plate()], cart: None },
    )
    .unwrap();
    let u = Actuation::Rotors(plant.vehicle_model().hover_thrusts());
    // Out of contact, 10 cm short of the plate: the step queries the plate through parry.
    let free = plant.hover_state(Vector3::new(0.4, 0.0, 0.65), 0.0);
    let mut g = c.benchmark_group("contact");
    let env = Environment::default();
    g.bench_function("plant_rk4_step_free", |b| {
        b.iter(|| rk4_step(0.0, black_box(&free), 1e-3, |t, s| plant.derivative(t, s, &u, &env)))
    });
    // Pressing: the vehicle pushed into the plate until 20 ms after the touch (uncontrolled,
    // so no longer: the contact's moment would turn it away).
    let push =
        Environment { ext: Wrench { force: Vector3::new(1.5, 0.0, 0.0), torque: Vector3::zeros() }, ..env };
    let mut x = plant.hover_state(Vector3::new(0.5 - 1e-4, 0.0, 0.65), 0.0);
    let mut ev = Vec::new();
    let mut touched = None;
    for i in 0..1000 {
        x = rk4_step(i as f64 * 1e-3, &x, 1e-3, |t, s| plant.derivative(t, s, &u, &push));
        plant.handle_events((i + 1) as f64 * 1e-3, &mut x, &u, &push, &mut ev);
        if x.contact.is_some() && touched.is_none() {
            touched = Some(i);
        }
        if touched.is_some_and(|k| i >= k + 20) {
            break;
        }
    }
    assert!(x.contact.is_some(), "the bench's press did not touch");
    g.bench_function("plant_rk4_step_pressing", |b| {
        b.iter(|| {
            let mut y = rk4_step(0.0, black_box(&x), 1e-3, |t, s| plant.derivative(t, s, &u, &push));
            plant.handle_events(1e-3, &mut y, &u, &push, &mut ev);
            ev.clear();
            y
        })
    });
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let cascade = PositionCascade::new(model, CascadeGains::for_inertia(&p.inertia.diagonal())).unwrap();
    let mut pfc = ParallelForceControl::new(cascade, force_params(&tool)).unwrap();
    let y =
        Some(Sampled { t: 0.0, value: <ContactTool as Provides<ContactSignal>>::signal(&plant, 0.0, &x) });
    let body = plant.vehicle(&x);
    let cmd = MasterCommand { x_m: Vector3::new(0.04, 0.01, 0.0), yaw: 0.0, goal_w: None };
    let mut t = 0.0;
    g.bench_function("parallel_force_control_update", |b| {
        b.iter(|| {
            t += 0.01;
            pfc.update(t, black_box(&body), black_box(&y), black_box(&cmd))
        })
    });
    g.finish();
}

fn tether(c: &mut Criterion) {
    use hitch_control::tether_dfl::{TetherDfl, TetherGains};
    use hitch_core::tether::{LinkCoordinates, PlatformMotion};
    use hitch_dynamics::platform::RectanglePatrol;
    use hitch_dynamics::tether::{TetherParams, TetheredVehicle};
    use hitch_trajectory::tether::{PatrolTimes, patrol_reference};
    use std::sync::Arc;
    let platform: Arc<dyn PlatformMotion> = Arc::new(RectanglePatrol::paper());
    let plant = TetheredVehicle::new(
        Multirotor::new(params::tognon_tether()).unwrap(),
        TetherParams::paper(),
        platform.clone(),
    )
    .unwrap();
    let traj = patrol_reference(PatrolTimes::paper(), 0.0, Some(platform.clone())).unwrap();
    // Mid-turn on the platform (its second quarter turn, 10.5-16.5 s), early in the loiter,
    // slightly off the reference.
    let t = 13.0;
    let r = traj.eval(t);
    let mut x = plant.holding_state(r.q[0] + Vector3::new(0.05, 0.02, -0.03), 0.0, hitch_core::GRAVITY);
    x.t = t;
    x.q_dot = r.q[1];
    let u = Actuation::ThrustTorque(ThrustTorqueCmd {
        thrust: x.wrench[0],
        torque_b: Vector3::new(0.01, 0.0, 0.0),
    });
    let env = Environment::default();
    let mut g = c.benchmark_group("tether");
    g.bench_function("plant_rk4_step", |b| {
        b.iter(|| rk4_step(t, black_box(&x), 1e-3, |tt, s| plant.derivative(tt, s, &u, &env)))
    });
    // Four tethered plants' RK4 step in lanes (hitch_core::lanes): compare with four of the above.
    {
        use hitch_core::lanes::{BatchPlant, LANES};
        let plants: [TetheredVehicle; LANES] = std::array::from_fn(|l| {
            let mut p = params::tognon_tether();
            p.mass *= 1.0 + 0.01 * l as f64;
            TetheredVehicle::new(Multirotor::new(p).unwrap(), TetherParams::paper(), platform.clone())
                .unwrap()
        });
        let refs: [&TetheredVehicle; LANES] = std::array::from_fn(|l| &plants[l]);
        let batch = TetheredVehicle::batch(refs).unwrap();
        let xs = [x; LANES];
        g.bench_function("plant_rk4_step_4_lanes", |b| {
            b.iter(|| {
                TetheredVehicle::rk4_step_lanes(
                    &batch,
                    refs,
                    t,
                    black_box(&xs),
                    1e-3,
                    [&u; LANES],
                    [&env; LANES],
                )
            })
        });
    }
    g.bench_function("platform_patrol_state", |b| b.iter(|| platform.state(black_box(t))));
    let mut dfl = TetherDfl::new(plant.model(hitch_core::GRAVITY), TetherGains::paper()).unwrap();
    let body = plant.vehicle(&x);
    let lc = LinkCoordinates { q: x.q, q_dot: x.q_dot };
    let pf = platform.state(t);
    let mut tc = t;
    g.bench_function("dfl_update", |b| {
        b.iter(|| {
            tc += 1e-3;
            dfl.control(tc, black_box(&body), black_box(&lc), black_box(&pf), black_box(&r))
        })
    });
    g.finish();
}

fn cooperative(c: &mut Criterion) {
    use hitch_control::cooperative::{
        CableGains, CableObservation, CooperativeController, CooperativeModel, Distribution, PayloadGains,
        TensionBounds,
    };
    use hitch_dynamics::cooperative::{Cooperative, CooperativeParams};
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    let plant = Cooperative::new(vec![v; 3], CooperativeParams::rotortm_triangle()).unwrap();
    let mut x = plant.hanging_state(Vector3::new(0.0, 0.0, 1.0)).unwrap();
    x.v_l = Vector3::new(0.2, -0.1, 0.05);
    x.w_l = Vector3::new(0.1, 0.2, -0.1);
    let t = plant.static_tensions(9.81).unwrap();
    let u: Vec<Actuation> = t
        .iter()
        .map(|ti| {
            Actuation::ThrustTorque(ThrustTorqueCmd { thrust: 0.25 * 9.81 + ti, torque_b: Vector3::zeros() })
        })
        .collect();
    let env = Environment { gravity: 9.81, ..Environment::default() };
    let mut g = c.benchmark_group("cooperative");
    g.bench_function("plant_rk4_step_3_vehicles", |b| {
        b.iter(|| rk4_step(0.0, black_box(&x), 1e-3, |t, s| plant.derivative(t, s, &u, &env)))
    });
    let cables: Vec<CableObservation> = (0..3)
        .map(|i| {
            let (xi, w) = plant.cable_rate(&x, i);
            CableObservation { vehicle: plant.vehicle(&x, i), xi, w }
        })
        .collect();
    let payload = plant.payload(&x);
    let r = FlatReference::hover(Vector3::new(0.1, 0.0, 1.0), 0.0);
    for (name, d) in [
        ("controller_update_pseudo_inverse", Distribution::PseudoInverse),
        (
            "controller_update_bounded",
            Distribution::Bounded(TensionBounds { t_min: 0.3, t_max: 1.5, max_angle: 0.5 }),
        ),
    ] {
        let mut ctrl = CooperativeController::new(
            CooperativeModel::rotortm_triangle(),
            PayloadGains::rotortm_triangle(),
            CableGains::rotortm_snapdragonfly(),
            d,
        )
        .unwrap();
        g.bench_function(name, |b| {
            b.iter(|| ctrl.update(0.0, black_box(&payload), black_box(&cables), black_box(&r)))
        });
    }
    let sc =
        Scenario::from_toml(hitch_scenario::Registry::standard().scenario("cooperative_circle").unwrap())
            .unwrap();
    g.sample_size(10);
    g.bench_function("cooperative_circle_25s_log_off", |b| b.iter(|| sc.run(RunOptions::default()).unwrap()));
    g.finish();
}

#[allow(missing_docs)]
mod groups {
    use super::*;
    criterion_group!(
        benches,
        plant,
        controllers,
        estimation,
        tether,
        slung,
        contact,
        cooperative,
        closed_loop,
        trajectory
    );
}
use groups::benches;
criterion_main!(benches);
