use super::*;
use crate::params;
use hitch_core::ThrustTorqueCmd;
use hitch_core::integrate::rk4_step;

fn plant(hybrid: bool) -> SlungLoad {
    let mut p = params::generic_1kg();
    p.drag_quadratic = Vector3::zeros();
    SlungLoad::new(Multirotor::new(p).unwrap(), SlungLoadParams { load_mass: 0.2, cable_length: 0.5, hybrid })
        .unwrap()
}

fn run(pl: &SlungLoad, x0: SlungState, u: Actuation, env: Environment, h: f64, n: usize) -> Vec<SlungState> {
    let mut xs = vec![x0];
    let mut x = x0;
    let mut ev = Vec::new();
    for i in 0..n {
        x = rk4_step(i as f64 * h, &x, h, |t, s| pl.derivative(t, s, &u, &env));
        pl.handle_events((i + 1) as f64 * h, &mut x, &u, &env, &mut ev);
        xs.push(x);
    }
    xs
}

/// A swinging start: the cable 0.5 rad off the vertical, turning, the load moving.
fn swinging(pl: &SlungLoad) -> SlungState {
    let mut x = pl.hanging_state(Vector3::new(0.0, 0.0, 2.0));
    let q = Vector3::new(0.5f64.sin(), 0.0, -0.5f64.cos());
    x.q = S2::new(q).unwrap();
    x.w = x.q.project(&Vector3::new(0.3, 1.5, -0.4));
    x.x_l = x.x_q + q * 0.5;
    x.v_l = Vector3::new(0.2, -0.1, 0.3);
    x
}

#[test]
fn reduced_model_agrees_with_newton_on_both_bodies() {
    // Newton on the two bodies in Cartesian coordinates, the tension the unknown that keeps
    // |r| = l, r = x_L − x_Q: r·r̈ + |ṙ|² = 0 with r̈ = −T q (1/m_L + 1/m_Q) − F/m_Q gives
    // T = (|ṙ|² − r·F/m_Q) / (l (1/m_L + 1/m_Q)). A constant thrust at a fixed tilt, 3 s at 1 ms.
    let pl = plant(false);
    let mut x0 = swinging(&pl);
    x0.q_wb = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.3);
    let thrust = 13.0;
    let u = Actuation::ThrustTorque(ThrustTorqueCmd { thrust, torque_b: Vector3::zeros() });
    let env = Environment::default();
    let (mq, ml, l) = (1.0, 0.2, 0.5);
    let f = x0.q_wb * Vector3::new(0.0, 0.0, thrust);
    let b0 = pl.vehicle(&x0);
    let mut y = SVector::<f64, 12>::from_iterator(
        b0.p_w.iter().chain(b0.v_w.iter()).chain(x0.x_l.iter()).chain(x0.v_l.iter()).copied(),
    );
    let g = Vector3::new(0.0, 0.0, env.gravity);
    let rhs = |_t: f64, y: &SVector<f64, 12>| {
        let v3 = |i: usize| Vector3::new(y[i], y[i + 1], y[i + 2]);
        let (vq, xl, xq, vl) = (v3(3), v3(6), v3(0), v3(9));
        let r = xl - xq;
        let rd = vl - vq;
        let q = r.normalize();
        let t = (rd.norm_squared() - r.dot(&f) / mq) / (r.norm() * (1.0 / ml + 1.0 / mq));
        let aq = (f + q * t) / mq - g;
        let al = -g - q * (t / ml);
        SVector::<f64, 12>::from_iterator(
            vq.iter().chain(aq.iter()).chain(vl.iter()).chain(al.iter()).copied(),
        )
    };
    let (h, n) = (1e-3, 3000);
    let xs = run(&pl, x0, u, env, h, n);
    let mut worst: f64 = 0.0;
    for (i, x) in xs.iter().enumerate() {
        let b = pl.vehicle(x);
        let d =
            (b.p_w - Vector3::new(y[0], y[1], y[2])).norm() + (x.x_l - Vector3::new(y[6], y[7], y[8])).norm();
        worst = worst.max(d);
        if i < n {
            y = rk4_step(i as f64 * h, &y, h, rhs);
        }
    }
    println!("reduced vs Newton on both bodies over 3 s: {worst:.2e} m");
    assert!(worst < 1e-9, "{worst:e}");
    assert!((xs[n].q.vec() - x0.q.vec()).norm() > 0.2, "the cable swung");
    let _ = l;
}

#[test]
fn cable_length_and_orthogonality_are_kept_along_a_swinging_run() {
    // |x_L − x_Q| = l holds by construction (x_Q = x_L − l q with |q| = 1 kept by the S²
    // retraction); qᵀω = 0 is kept by ω̇ ⊥ q up to the integrator: 10 s at 1 ms.
    let pl = plant(false);
    let mut x0 = swinging(&pl);
    x0.q_wb = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0);
    let u =
        Actuation::ThrustTorque(ThrustTorqueCmd { thrust: 11.8, torque_b: Vector3::new(0.001, 0.0, 0.0) });
    let xs = run(&pl, x0, u, Environment::default(), 1e-3, 10_000);
    let (mut dl, mut dw): (f64, f64) = (0.0, 0.0);
    for x in &xs {
        dl = dl.max(((x.x_l - pl.vehicle(x).p_w).norm() - 0.5).abs());
        dw = dw.max(x.q.vec().dot(&x.w).abs() / (1.0 + x.w.norm()));
    }
    println!("over 10 s: length drift {dl:.1e} m, q.w drift {dw:.1e}");
    assert!(dl < 1e-12 && dw < 1e-10, "{dl:e} {dw:e}");
}

#[test]
fn without_gravity_and_thrust_energy_and_momenta_are_conserved() {
    let pl = plant(false);
    let x0 = swinging(&pl);
    let u = Actuation::ThrustTorque(ThrustTorqueCmd::default());
    let env = Environment { gravity: 0.0, ..Environment::default() };
    let (mq, ml) = (1.0, 0.2);
    let invariants = |x: &SlungState| {
        let b = pl.vehicle(x);
        let e = 0.5 * mq * b.v_w.norm_squared() + 0.5 * ml * x.v_l.norm_squared();
        let p = b.v_w * mq + x.v_l * ml;
        let l = b.p_w.cross(&b.v_w) * mq + x.x_l.cross(&x.v_l) * ml;
        (e, p, l)
    };
    let (e0, p0, l0) = invariants(&x0);
    let xs = run(&pl, x0, u, env, 1e-3, 10_000);
    let (mut de, mut dp, mut dl): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for x in &xs {
        let (e, p, l) = invariants(x);
        de = de.max((e - e0).abs() / e0);
        dp = dp.max((p - p0).norm());
        dl = dl.max((l - l0).norm());
    }
    println!(
        "10 s without gravity and thrust: energy {de:.1e} (relative), momentum {dp:.1e} kg m/s, angular momentum {dl:.1e}"
    );
    assert!(de < 1e-9 && dp < 1e-12 && dl < 1e-9, "{de:e} {dp:e} {dl:e}");
}

#[test]
fn hanging_at_hover_is_an_equilibrium_with_the_load_weight_as_tension() {
    let pl = plant(true);
    let x0 = pl.hanging_state(Vector3::new(1.0, 2.0, 3.0));
    let u = Actuation::ThrustTorque(ThrustTorqueCmd {
        thrust: 1.2 * hitch_core::GRAVITY,
        torque_b: Vector3::zeros(),
    });
    let cd = pl.cable_dynamics(&x0, &u, &Environment::default());
    assert!((cd.tension - 0.2 * hitch_core::GRAVITY).abs() < 1e-12);
    assert!(cd.a_l.norm() < 1e-12 && cd.a_q.norm() < 1e-12);
    let x = *run(&pl, x0, u, Environment::default(), 1e-3, 2000).last().unwrap();
    assert!((pl.vehicle(&x).p_w - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-10 && x.taut);
}

#[test]
fn the_cable_slackens_the_load_flies_ballistic_and_the_taut_impulse_conserves_momentum() {
    let pl = plant(true);
    let (mq, ml) = (1.0, 0.2);
    let x0 = pl.hanging_state(Vector3::new(0.0, 0.0, 5.0));
    // Push the vehicle down (15 N against 11.8 N of thrust): it would fall faster than the load,
    // so the cable would push.
    let down = Environment {
        ext: hitch_core::Wrench { force: Vector3::new(0.0, 0.0, -15.0), torque: Vector3::zeros() },
        ..Environment::default()
    };
    let hover = Actuation::ThrustTorque(ThrustTorqueCmd {
        thrust: 1.2 * hitch_core::GRAVITY,
        torque_b: Vector3::zeros(),
    });
    let mut x = x0;
    let mut ev = Vec::new();
    pl.handle_events(0.0, &mut x, &hover, &down, &mut ev);
    assert_eq!(ev[0].kind, "cable_slack");
    assert!(ev[0].value("tension_N").unwrap() < 0.0 && !x.taut);
    // Slack: the load falls freely.
    let xs = run(&pl, x, hover, down, 1e-3, 100);
    let xe = xs.last().unwrap();
    assert!(!xe.taut);
    let t = 0.1;
    let expect = x.x_l.z + x.v_l.z * t - 0.5 * hitch_core::GRAVITY * t * t;
    assert!((xe.x_l.z - expect).abs() < 1e-12, "{} vs {expect}", xe.x_l.z);
    // Now separate them: the vehicle climbs, the load falls; the cable snaps taut.
    let mut y = *xe;
    y.v_q = Vector3::new(0.3, 0.0, 2.0);
    y.v_l = Vector3::new(-0.1, 0.2, -1.0);
    y.x_q = y.x_l + Vector3::new(0.0, 0.0, 0.5); // exactly at the cable's length
    let p_before = y.v_q * mq + y.v_l * ml;
    let e_before = 0.5 * mq * y.v_q.norm_squared() + 0.5 * ml * y.v_l.norm_squared();
    let mut ev = Vec::new();
    pl.handle_events(0.2, &mut y, &hover, &Environment::default(), &mut ev);
    assert_eq!(ev[0].kind, "cable_taut");
    let j = ev[0].value("impulse_Ns").unwrap();
    let b = pl.vehicle(&y);
    let p_after = b.v_w * mq + y.v_l * ml;
    let e_after = 0.5 * mq * b.v_w.norm_squared() + 0.5 * ml * y.v_l.norm_squared();
    assert!((p_after - p_before).norm() < 1e-14, "momentum {:e}", (p_after - p_before).norm());
    // Inelastic along the cable: the energy lost is ½ μ v_rel², the impulse μ v_rel.
    let (mu, v_rel) = (mq * ml / (mq + ml), 3.0);
    assert!((j - mu * v_rel).abs() < 1e-12, "{j}");
    assert!((e_before - e_after - 0.5 * mu * v_rel * v_rel).abs() < 1e-12);
    // No separating speed left along the cable; the state is consistent.
    assert!(y.q.vec().dot(&(y.v_l - b.v_w)).abs() < 1e-14);
    assert!(y.taut && y.q.vec().dot(&y.w).abs() < 1e-14 && ((y.x_l - b.p_w).norm() - 0.5).abs() < 1e-14);
}

#[test]
fn the_taut_only_model_reports_compression_once() {
    let pl = plant(false);
    let mut x = pl.hanging_state(Vector3::new(0.0, 0.0, 5.0));
    let down = Environment {
        ext: hitch_core::Wrench { force: Vector3::new(0.0, 0.0, -15.0), torque: Vector3::zeros() },
        ..Environment::default()
    };
    let hover = Actuation::ThrustTorque(ThrustTorqueCmd {
        thrust: 1.2 * hitch_core::GRAVITY,
        torque_b: Vector3::zeros(),
    });
    let mut ev = Vec::new();
    pl.handle_events(0.0, &mut x, &hover, &down, &mut ev);
    pl.handle_events(0.001, &mut x, &hover, &down, &mut ev);
    assert_eq!(ev.len(), 1);
    assert_eq!(ev[0].kind, "cable_compression");
    assert!(x.taut);
}

#[test]
fn bad_parameters_and_states_are_named() {
    let v = Multirotor::new(params::generic_1kg()).unwrap();
    let e = SlungLoad::new(v.clone(), SlungLoadParams { load_mass: 0.0, cable_length: 0.5, hybrid: true })
        .unwrap_err();
    assert_eq!(e.field, "load_mass");
    let e =
        SlungLoad::new(v, SlungLoadParams { load_mass: 0.2, cable_length: -0.5, hybrid: true }).unwrap_err();
    assert_eq!(e.field, "cable_length");
    let pl = plant(true);
    let mut x = pl.hanging_state(Vector3::zeros());
    x.taut = false;
    x.x_l = x.x_q + Vector3::new(0.0, 0.0, -0.8);
    assert_eq!(pl.check_state(&x).unwrap_err().field, "initial load distance");
    let mut x = pl.hanging_state(Vector3::zeros());
    x.w = Vector3::new(0.0, 0.0, 1.0); // along q: not a cable rate
    assert!(pl.check_state(&x).unwrap_err().field.contains("cable rate"));
}
