use super::*;
use crate::params;
use crate::platform::{AtRest, Oscillation, ShipDeck};
use hitch_core::integrate::rk4_step;
use hitch_core::tether::link_angles;
use nalgebra::Quaternion;

fn vehicle() -> Multirotor {
    Multirotor::new(params::tognon_tether()).unwrap()
}

fn ship() -> Arc<dyn PlatformMotion> {
    Arc::new(ShipDeck {
        speed: 1.0,
        heading: 0.3,
        heave: Oscillation { amplitude: 0.4, period: 3.0, phase: 0.0 },
        roll: Oscillation { amplitude: 0.2, period: 2.5, phase: 0.3 },
        pitch: Oscillation { amplitude: 0.1, period: 2.0, phase: 1.0 },
        ..ShipDeck::moderate_sea()
    })
}

fn run(
    plant: &TetheredVehicle,
    x0: TetherState,
    u: Actuation,
    env: Environment,
    h: f64,
    n: usize,
) -> Vec<TetherState> {
    let mut xs = vec![x0];
    let mut x = x0;
    for i in 0..n {
        x = rk4_step(i as f64 * h, &x, h, |t, s| plant.derivative(t, s, &u, &env));
        xs.push(x);
    }
    xs
}

/// The Newton–Euler model of the same system in Cartesian coordinates: a free particle of mass
/// `m` under the force `F` (here a constant thrust vector), gravity and the link force `−f_L n`
/// (`n` from the winch to the vehicle). The link force follows from the constraint
/// `l = |r|, r = p − p_C`: `l̈ = n·r̈ + (|ṙ|² − (n·ṙ)²)/l` with `r̈ = F/m − g e₃ − f_L n/m − p̈_C`,
/// and from the winch, `J̄ l̈ = τ̄ + f_L`; together
/// `f_L (1/J̄ + 1/m) = n·F/m − g n_z − n·p̈_C + |ṙ_⊥|²/l − τ̄/J̄`.
#[allow(clippy::too_many_arguments)]
fn newton_euler_force(
    m: f64,
    jbar: f64,
    taubar: f64,
    g: f64,
    f: &Vector3<f64>,
    p: &Vector3<f64>,
    v: &Vector3<f64>,
    pf: &PlatformState,
) -> (f64, Vector3<f64>) {
    let r = p - pf.p_w[0];
    let rd = v - pf.p_w[1];
    let l = r.norm();
    let n = r / l;
    let perp2 = rd.norm_squared() - n.dot(&rd).powi(2);
    let f_l =
        (n.dot(f) / m - g * n.z - n.dot(&pf.p_w[2]) + perp2 / l - taubar / jbar) / (1.0 / jbar + 1.0 / m);
    (f_l, n)
}

#[test]
fn lagrangian_model_agrees_with_an_independent_newton_euler_model() {
    // A rolling, pitching, heaving ship moving ahead; the vehicle pushes with a constant thrust
    // at a fixed tilt (no torque, no rate: the thrust direction is constant). 3 s at 1 ms.
    let platform = ship();
    let plant = TetheredVehicle::new(vehicle(), TetherParams::paper(), platform.clone()).unwrap();
    let q_wb = UnitQuaternion::from_euler_angles(0.15, -0.1, 0.4);
    let thrust = 14.0;
    let x0 = plant.state(Vector3::new(2.0, 1.0, 0.3), Vector3::new(0.1, 0.2, -0.1), q_wb, thrust);
    let u = Actuation::ThrustTorque(ThrustTorqueCmd { thrust, torque_b: Vector3::zeros() });
    let env = Environment::default();
    let (h, n) = (1e-3, 3000);
    let xs = run(&plant, x0, u, env, h, n);
    // Newton–Euler: (p, v) of the particle, RK4 with the same step.
    let m = 1.0;
    let (jbar, taubar) = (0.15 / 0.04, -1.0 / 0.2);
    let f = q_wb * Vector3::new(0.0, 0.0, thrust);
    let b0 = plant.vehicle(&x0);
    let mut y = nalgebra::SVector::<f64, 6>::from_iterator(b0.p_w.iter().chain(b0.v_w.iter()).copied());
    let rhs = |t: f64, y: &nalgebra::SVector<f64, 6>| {
        let pf = platform.state(t);
        let p = Vector3::new(y[0], y[1], y[2]);
        let v = Vector3::new(y[3], y[4], y[5]);
        let (f_l, nn) = newton_euler_force(m, jbar, taubar, env.gravity, &f, &p, &v, &pf);
        let a = f / m - Vector3::new(0.0, 0.0, env.gravity) - nn * (f_l / m);
        nalgebra::SVector::<f64, 6>::from_iterator(v.iter().chain(a.iter()).copied())
    };
    let mut worst_p: f64 = 0.0;
    let mut worst_f: f64 = 0.0;
    for (i, x) in xs.iter().enumerate() {
        let t = i as f64 * h;
        let b = plant.vehicle(x);
        let p = Vector3::new(y[0], y[1], y[2]);
        worst_p = worst_p.max((b.p_w - p).norm());
        let v = Vector3::new(y[3], y[4], y[5]);
        let (f_ne, _) = newton_euler_force(m, jbar, taubar, env.gravity, &f, &p, &v, &platform.state(t));
        worst_f = worst_f.max((plant.link_dynamics(x, &u, &env).link_force - f_ne).abs());
        if i < n {
            y = rk4_step(t, &y, h, rhs);
        }
    }
    println!("Lagrangian vs Newton-Euler over 3 s: position {worst_p:.2e} m, link force {worst_f:.2e} N");
    assert!(worst_p < 1e-8, "position differs by {worst_p:e} m");
    assert!(worst_f < 1e-6, "link force differs by {worst_f:e} N");
    // The motion is not trivial: the link turned and changed length.
    let xe = xs.last().unwrap();
    assert!((xe.q - x0.q).norm() > 0.3, "{:?}", xe.q);
}

#[test]
fn without_thrust_winch_torque_and_gravity_energy_is_conserved() {
    // E = ½ m |ṗ_R|² + ½ J̄_W l̇² on a still platform; 10 s at 1 ms with RK4.
    let plant = TetheredVehicle::new(
        vehicle(),
        TetherParams { winch_torque: 0.0, ..TetherParams::paper() },
        Arc::new(AtRest::default()),
    )
    .unwrap();
    let x0 = plant.state(
        Vector3::new(1.5, 0.8, 0.2),
        Vector3::new(0.3, 0.6, -0.4),
        UnitQuaternion::identity(),
        0.0,
    );
    let u = Actuation::ThrustTorque(ThrustTorqueCmd::default());
    let env = Environment { gravity: 0.0, ..Environment::default() };
    let jbar = 0.15 / 0.04;
    let energy = |x: &TetherState| 0.5 * plant.vehicle(x).v_w.norm_squared() + 0.5 * jbar * x.q_dot.x.powi(2);
    let xs = run(&plant, x0, u, env, 1e-3, 10_000);
    let e0 = energy(&x0);
    let drift = xs.iter().map(|x| (energy(x) - e0).abs() / e0).fold(0.0, f64::max);
    println!("energy drift over 10 s at 1 ms: {drift:.2e} (relative)");
    assert!(drift < 1e-9, "relative energy drift {drift:e}");
    assert!((xs.last().unwrap().q - x0.q).norm() > 1.0);
}

#[test]
fn link_force_equals_the_winch_balance_along_a_run() {
    // f_L seen by the vehicle (Newton: n·(F − m g e₃ − m p̈_R), p̈_R by finite differences of the
    // simulated positions) against J̄ l̈ − τ̄ (l̈ by finite differences of the simulated length).
    let platform = ship();
    let plant = TetheredVehicle::new(vehicle(), TetherParams::paper(), platform.clone()).unwrap();
    let q_wb = UnitQuaternion::from_euler_angles(-0.1, 0.2, 0.0);
    let thrust = 13.0;
    let x0 = plant.state(Vector3::new(1.8, 1.2, -0.2), Vector3::new(-0.1, 0.0, 0.3), q_wb, thrust);
    let u = Actuation::ThrustTorque(ThrustTorqueCmd { thrust, torque_b: Vector3::zeros() });
    let env = Environment::default();
    let h = 1e-3;
    let xs = run(&plant, x0, u, env, h, 2000);
    let f = q_wb * Vector3::new(0.0, 0.0, thrust);
    let mut worst: f64 = 0.0;
    for i in (10..1990).step_by(50) {
        let (a, b, c) = (&xs[i - 1], &xs[i], &xs[i + 1]);
        let l_dd = (c.q.x - 2.0 * b.q.x + a.q.x) / (h * h);
        let (pa, pb, pc) = (plant.vehicle(a).p_w, plant.vehicle(b).p_w, plant.vehicle(c).p_w);
        let acc = (pc - 2.0 * pb + pa) / (h * h);
        let n = (pb - platform.state(b.t).p_w[0]).normalize();
        let f_vehicle = n.dot(&(f - Vector3::new(0.0, 0.0, env.gravity) - acc));
        let f_winch = (0.15 / 0.04) * l_dd - (-1.0 / 0.2);
        worst = worst.max((f_vehicle - f_winch).abs());
    }
    assert!(worst < 1e-3, "the two link forces differ by {worst:e} N");
}

#[test]
fn holding_state_on_a_still_platform_is_an_equilibrium_with_the_steady_link_force() {
    let plant = TetheredVehicle::new(vehicle(), TetherParams::paper(), Arc::new(AtRest::default())).unwrap();
    let q = Vector3::new(2.0, 1.0, 0.3);
    let x0 = plant.holding_state(q, 0.4, hitch_core::GRAVITY);
    let u = Actuation::ThrustTorque(ThrustTorqueCmd { thrust: x0.wrench[0], torque_b: Vector3::zeros() });
    let env = Environment::default();
    let ld = plant.link_dynamics(&x0, &u, &env);
    assert!(ld.q_ddot.norm() < 1e-12, "{:?}", ld.q_ddot);
    assert!((ld.link_force - 5.0).abs() < 1e-12);
    let x = *run(&plant, x0, u, env, 1e-3, 3000).last().unwrap();
    assert!((x.q - q).norm() < 1e-10);
    assert!((plant.vehicle(&x).yaw() - 0.4).abs() < 1e-12);
    // At rest the accelerometer reads −g in the body frame (thrust minus the link's pull,
    // per unit mass): Rᵀ g e₃, not the thrust alone.
    let sf = plant.specific_force_b(0.0, &x0, &u, &env);
    let up = x0.q_wb.inverse_transform_vector(&Vector3::new(0.0, 0.0, env.gravity));
    assert!((sf - up).norm() < 1e-12, "{sf:?} vs {up:?}");
    // The vehicle sits where the link puts it.
    let (phi, delta) = link_angles(&(plant.vehicle(&x0).p_w / 2.0));
    assert!((phi - 1.0).abs() < 1e-14 && (delta - 0.3).abs() < 1e-14);
}

#[test]
fn a_link_that_would_go_slack_is_reported_with_its_force() {
    // Straight up, no thrust: the vehicle falls faster than the winch can reel in.
    let plant = TetheredVehicle::new(vehicle(), TetherParams::paper(), Arc::new(AtRest::default())).unwrap();
    let mut x = plant.state(
        Vector3::new(2.0, std::f64::consts::FRAC_PI_2, 0.0),
        Vector3::zeros(),
        UnitQuaternion::identity(),
        0.0,
    );
    let u = Actuation::ThrustTorque(ThrustTorqueCmd::default());
    let mut events = Vec::new();
    plant.handle_events(0.0, &mut x, &u, &Environment::default(), &mut events);
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].kind, "link_slack");
    // (m + J̄) l̈ = −m g + τ̄: f_L = J̄ l̈ − τ̄.
    let (m, jbar, taubar) = (1.0, 3.75, -5.0);
    let l_dd = (-m * hitch_core::GRAVITY + taubar) / (m + jbar);
    let f = jbar * l_dd - taubar;
    assert!((events[0].value("force_N").unwrap() - f).abs() < 1e-12 && f < 0.0);
    // Once only; and taut again when thrust pulls.
    plant.handle_events(0.0, &mut x, &u, &Environment::default(), &mut events);
    assert_eq!(events.len(), 1);
    let up = Actuation::ThrustTorque(ThrustTorqueCmd { thrust: 15.0, torque_b: Vector3::zeros() });
    plant.handle_events(0.0, &mut x, &up, &Environment::default(), &mut events);
    assert_eq!(events[1].kind, "link_taut");
}

#[test]
fn singularities_are_refused_at_start_and_reported_when_approached() {
    let plant = TetheredVehicle::new(vehicle(), TetherParams::paper(), Arc::new(AtRest::default())).unwrap();
    let x = plant.state(Vector3::new(0.0, 1.0, 0.0), Vector3::zeros(), UnitQuaternion::identity(), 0.0);
    assert!(plant.check_state(&x).unwrap_err().field.contains("length"));
    let x = plant.state(Vector3::new(1.0, 1.0, 1.6), Vector3::zeros(), UnitQuaternion::identity(), 0.0);
    assert!(plant.check_state(&x).unwrap_err().field.contains("azimuth"));
    // At 85° of azimuth the model is still defined (finite), and the approach is reported.
    let mut x = plant.state(
        Vector3::new(1.0, 1.0, 85f64.to_radians()),
        Vector3::zeros(),
        UnitQuaternion::identity(),
        12.0,
    );
    plant.check_state(&x).unwrap();
    let u = Actuation::ThrustTorque(ThrustTorqueCmd { thrust: 12.0, torque_b: Vector3::zeros() });
    let mut ev = Vec::new();
    plant.handle_events(0.0, &mut x, &u, &Environment::default(), &mut ev);
    assert!(ev.iter().any(|e| e.kind == "tether_singularity"));
    // Exactly at δ = π/2 and at l = 0 the derivative stays finite.
    for q in [Vector3::new(1.0, 1.0, std::f64::consts::FRAC_PI_2), Vector3::new(0.0, 1.0, 0.2)] {
        let x = plant.state(q, Vector3::new(0.1, 0.1, 0.1), UnitQuaternion::identity(), 12.0);
        assert!(plant.derivative(0.0, &x, &u, &Environment::default()).iter().all(|v| v.is_finite()));
    }
    let bad = TetherParams { winch_radius: -0.2, ..TetherParams::paper() };
    assert_eq!(
        TetheredVehicle::new(vehicle(), bad, Arc::new(AtRest::default())).unwrap_err().field,
        "winch_radius"
    );
    let bad = TetherParams { winch_inertia: 0.0, ..TetherParams::paper() };
    assert_eq!(bad.validate().unwrap_err().field, "winch_inertia");
}

#[test]
fn the_wrench_lag_is_first_order() {
    let plant = TetheredVehicle::new(
        vehicle(),
        TetherParams { wrench_lag: 0.2, ..TetherParams::paper() },
        Arc::new(AtRest::default()),
    )
    .unwrap();
    let x0 = plant.holding_state(Vector3::new(2.0, 1.0, 0.0), 0.0, hitch_core::GRAVITY);
    let t0 = x0.wrench[0];
    let u =
        Actuation::ThrustTorque(ThrustTorqueCmd { thrust: t0 + 1.0, torque_b: Vector3::new(0.01, 0.0, 0.0) });
    let x = *run(&plant, x0, u, Environment::default(), 1e-3, 200).last().unwrap();
    let k = 1.0 - (-1.0f64).exp();
    assert!((x.wrench[0] - (t0 + k)).abs() < 1e-9, "{}", x.wrench[0]);
    assert!((x.wrench[1] - 0.01 * k).abs() < 1e-12);
}

#[test]
fn signals_are_the_link_coordinates_and_the_platform_state() {
    let platform = ship();
    let plant = TetheredVehicle::new(vehicle(), TetherParams::paper(), platform.clone()).unwrap();
    let mut x = plant.state(
        Vector3::new(2.0, 1.0, 0.3),
        Vector3::new(0.1, 0.0, 0.0),
        UnitQuaternion::identity(),
        0.0,
    );
    x.t = 1.7;
    let c = <TetheredVehicle as Provides<TetherCoordinates>>::signal(&plant, 1.7, &x);
    assert_eq!((c.q, c.q_dot), (x.q, x.q_dot));
    let pf = <TetheredVehicle as Provides<PlatformFeed>>::signal(&plant, 1.7, &x);
    assert_eq!(pf, platform.state(1.7));
}

#[test]
fn a_state_is_finite_unless_one_of_its_components_is_not() {
    let plant = TetheredVehicle::new(vehicle(), TetherParams::paper(), ship()).unwrap();
    let x = plant.holding_state(Vector3::new(2.0, 0.7, 0.2), 0.3, 9.81);
    assert!(x.is_finite());
    // Every component, one at a time, each of NaN, +inf and −inf; the largest finite number is
    // finite.
    let n = 1 + 3 + 3 + 3 + 4 + MAX_ROTORS + 4;
    for i in 0..n {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX] {
            let mut y = x;
            let (mut k, mut visited) = (i, 0);
            let mut set = |v: &mut f64| {
                if k == 0 {
                    *v = bad;
                }
                k = k.wrapping_sub(1);
                visited += 1;
            };
            set(&mut y.t);
            y.q.iter_mut().for_each(&mut set);
            y.q_dot.iter_mut().for_each(&mut set);
            y.w_b.iter_mut().for_each(&mut set);
            let mut c = y.q_wb.into_inner().coords;
            c.iter_mut().for_each(&mut set);
            y.q_wb = UnitQuaternion::new_unchecked(Quaternion::from(c));
            y.rotor_speeds.iter_mut().for_each(&mut set);
            y.wrench.iter_mut().for_each(&mut set);
            // Every component was visited: `n` counts them all.
            assert_eq!(visited, n);
            assert_eq!(y.is_finite(), bad.is_finite(), "component {i} = {bad}");
        }
    }
}
