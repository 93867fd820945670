// Indices name the cables, as in the module docs.
#![allow(clippy::needless_range_loop)]

use super::*;
use crate::params;
use approx::assert_relative_eq;
use hitch_core::command::ThrustTorqueCmd;
use hitch_core::integrate::rk4_step;
use hitch_core::{GRAVITY, Wrench, so3};

/// A deterministic stream in [−1, 1) (a 64-bit LCG).
fn stream(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn vec(r: &mut impl FnMut() -> f64, scale: f64) -> Vector3<f64> {
    Vector3::new(r(), r(), r()) * scale
}

fn triangle() -> Cooperative {
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    Cooperative::new(vec![v.clone(), v.clone(), v], CooperativeParams::rotortm_triangle()).unwrap()
}

/// A random state of `plant`: the cables `taut` taut (random directions, rates ⊥), the others
/// slack (the vehicle within reach), random payload motion and vehicle attitudes.
fn random_state(plant: &Cooperative, taut: &[bool], seed: u64) -> CooperativeState {
    let mut r = stream(seed);
    let mut x = plant.hanging_state(Vector3::new(0.3, -0.2, 1.0)).unwrap();
    x.v_l = vec(&mut r, 1.0);
    if !plant.params().payload.is_point_mass() {
        x.q_l = so3::exp(&vec(&mut r, 0.5));
        x.w_l = vec(&mut r, 2.0);
    }
    for (i, s) in x.vehicles.iter_mut().enumerate() {
        let xi = (Vector3::new(0.0, 0.0, -1.0) + vec(&mut r, 0.5)).normalize();
        s.xi = S2::new(xi).unwrap();
        s.w = s.xi.project(&vec(&mut r, 1.5));
        s.q_wb = so3::exp(&vec(&mut r, 0.3));
        s.w_b = vec(&mut r, 1.0);
        s.taut = taut[i];
    }
    for i in 0..taut.len() {
        if !taut[i] {
            let a = plant.attachment(&x, i).0;
            let l = plant.params().cables[i].length;
            x.vehicles[i].x = a - x.vehicles[i].xi.vec() * (0.8 * l);
            x.vehicles[i].v = vec(&mut r, 1.0);
        }
    }
    x
}

/// Each vehicle's thrust: its weight and its cable's tension `t[i]`, level, no torque.
fn hover_thrusts(plant: &Cooperative, t: &[f64]) -> Vec<Actuation> {
    plant
        .vehicle_models()
        .iter()
        .zip(t)
        .map(|(v, ti)| {
            Actuation::ThrustTorque(ThrustTorqueCmd {
                thrust: v.params().mass * GRAVITY + ti,
                torque_b: Vector3::zeros(),
            })
        })
        .collect()
}

fn thrusts(plant: &Cooperative, seed: u64) -> Vec<Actuation> {
    let mut r = stream(seed ^ 0xabcdef);
    plant
        .vehicle_models()
        .iter()
        .map(|v| {
            let w = v.params().mass * GRAVITY;
            Actuation::ThrustTorque(ThrustTorqueCmd {
                thrust: w * (1.5 + 0.5 * r()),
                torque_b: vec(&mut r, 0.01),
            })
        })
        .collect()
}

/// The same system in maximal coordinates: payload `(ẍ_L, Ω̇)` and every vehicle's `ẍ_i` as
/// unknowns with the tensions `λ_j` of the taut cables, from Newton–Euler on each body and the
/// constraints `½|a_j − x_j|² = ½ l_j²` differentiated twice (no reduced coordinates, no cable
/// rates): `(K M⁻¹ B) λ = −|ȧ − ẋ|² − rᵀ c − K M⁻¹ f`.
struct Maximal {
    a_l: Vector3<f64>,
    w_l_dot: Vector3<f64>,
    a: Vec<Vector3<f64>>,
    tensions: Vec<f64>,
}

fn maximal(plant: &Cooperative, x: &CooperativeState, u: &[Actuation], env: &Environment) -> Maximal {
    let n = plant.vehicle_models().len();
    let g = Vector3::new(0.0, 0.0, env.gravity);
    let p = plant.params();
    let (ml, j) = (p.payload.mass, p.payload.inertia);
    let point = p.payload.is_point_mass();
    let rot = x.q_l.to_rotation_matrix().into_inner();
    let w = x.w_l;
    let dim = 6 + 3 * n;
    // Generalised forces f and the inverse mass matrix.
    let mut f = DVector::zeros(dim);
    f.fixed_rows_mut::<3>(0).copy_from(&(env.ext.force - g * ml));
    f.fixed_rows_mut::<3>(3).copy_from(&(env.ext.torque - w.cross(&(j * w))));
    let mut m_inv = DMatrix::zeros(dim, dim);
    for k in 0..3 {
        m_inv[(k, k)] = 1.0 / ml;
    }
    if !point {
        m_inv.view_mut((3, 3), (3, 3)).copy_from(&j.try_inverse().unwrap());
    }
    let venv = Environment { ext: Wrench::default(), ..*env };
    let mut pos = Vec::new();
    let mut vel = Vec::new();
    for i in 0..n {
        let veh = &plant.vehicle_models()[i];
        let (pi, vi) = plant.vehicle_pv(x, i);
        pos.push(pi);
        vel.push(vi);
        let body = RigidBodyState { p_w: pi, v_w: vi, q_wb: x.vehicles[i].q_wb, w_b: x.vehicles[i].w_b };
        let mr = MultirotorState { body, rotor_speeds: x.vehicles[i].rotor_speeds };
        let (fi, _) = veh.loads(&mr, &u[i], &venv);
        let mi = veh.params().mass;
        f.fixed_rows_mut::<3>(6 + 3 * i).copy_from(&(fi - g * mi));
        for k in 0..3 {
            m_inv[(6 + 3 * i + k, 6 + 3 * i + k)] = 1.0 / mi;
        }
    }
    let taut: Vec<usize> = (0..n).filter(|&i| x.vehicles[i].taut).collect();
    let mut bmat = DMatrix::zeros(dim, taut.len());
    let mut kmat = DMatrix::zeros(taut.len(), dim);
    let mut rhs = DVector::zeros(taut.len());
    for (c, &i) in taut.iter().enumerate() {
        let rho = p.cables[i].attach;
        let a = x.x_l + rot * rho;
        let a_dot = x.v_l + rot * w.cross(&rho);
        let r = a - pos[i];
        let xi = r / r.norm();
        // Force T ξ on the vehicle, −T ξ on the payload at ρ.
        for k in 0..3 {
            bmat[(6 + 3 * i + k, c)] = xi[k];
            bmat[(k, c)] = -xi[k];
        }
        let torque = rho.cross(&(rot.transpose() * (-xi)));
        for k in 0..3 {
            bmat[(3 + k, c)] = torque[k];
        }
        // rᵀ(ä − ẍ_i), ä = ẍ_L + R (Ω̇ × ρ) + R (Ω × (Ω × ρ)).
        let rot_row = (r.transpose() * rot * (-so3::hat(&rho))).transpose();
        for k in 0..3 {
            kmat[(c, k)] = r[k];
            kmat[(c, 3 + k)] = rot_row[k];
            kmat[(c, 6 + 3 * i + k)] = -r[k];
        }
        let cterm = rot * w.cross(&w.cross(&rho));
        rhs[c] = -(a_dot - vel[i]).norm_squared() - r.dot(&cterm);
    }
    let lhs = &kmat * &m_inv * &bmat;
    let lambda = if taut.is_empty() {
        DVector::zeros(0)
    } else {
        lhs.lu().solve(&(rhs - &kmat * &m_inv * &f)).unwrap()
    };
    let acc = &m_inv * (f + &bmat * &lambda);
    let mut tensions = vec![0.0; n];
    for (c, &i) in taut.iter().enumerate() {
        tensions[i] = lambda[c];
    }
    Maximal {
        a_l: acc.fixed_rows::<3>(0).into_owned(),
        w_l_dot: acc.fixed_rows::<3>(3).into_owned(),
        a: (0..n).map(|i| acc.fixed_rows::<3>(6 + 3 * i).into_owned()).collect(),
        tensions,
    }
}

#[test]
fn the_reduced_model_agrees_with_newton_euler_in_maximal_coordinates() {
    let plant = triangle();
    let env = Environment {
        ext: Wrench { force: Vector3::new(0.1, -0.2, 0.05), torque: Vector3::new(0.01, 0.0, -0.02) },
        ..Environment::default()
    };
    for (seed, taut) in [[true, true, true], [true, false, true], [false, true, false], [false, false, false]]
        .iter()
        .enumerate()
    {
        let x = random_state(&plant, taut, seed as u64);
        let u = thrusts(&plant, seed as u64);
        let d = plant.dynamics(&x, &u, &env);
        let m = maximal(&plant, &x, &u, &env);
        assert_relative_eq!(d.a_l, m.a_l, epsilon = 1e-10);
        assert_relative_eq!(d.w_l_dot, m.w_l_dot, epsilon = 1e-10);
        for i in 0..3 {
            assert_relative_eq!(d.tensions[i], m.tensions[i], epsilon = 1e-10);
            assert_relative_eq!(d.a[i], m.a[i], epsilon = 1e-10);
            if taut[i] {
                // ξ̈ = (ä − ẍ)/l from the maximal accelerations; its part across ξ is ω̇ × ξ.
                let s = &x.vehicles[i];
                let rho = plant.params().cables[i].attach;
                let rot = x.q_l.to_rotation_matrix();
                let a_att = m.a_l + rot * m.w_l_dot.cross(&rho) + rot * x.w_l.cross(&x.w_l.cross(&rho));
                let xi_dd = (a_att - m.a[i]) / plant.params().cables[i].length;
                assert_relative_eq!(d.w_dot[i], s.xi.vec().cross(&xi_dd), epsilon = 1e-10);
            }
        }
    }
}

#[test]
fn the_cables_do_no_work_power_is_what_the_thrusts_and_the_payload_wrench_put_in() {
    let plant = triangle();
    let env = Environment {
        ext: Wrench { force: Vector3::new(0.3, 0.1, -0.2), torque: Vector3::new(0.0, 0.02, 0.01) },
        ..Environment::default()
    };
    let venv = Environment { ext: Wrench::default(), ..env };
    for seed in 0..8 {
        let taut = [seed % 2 == 0, seed % 3 != 0, true];
        let x = random_state(&plant, &taut, 100 + seed);
        let u = thrusts(&plant, 100 + seed);
        let d = plant.dynamics(&x, &u, &env);
        let p = plant.params();
        let (ml, j) = (p.payload.mass, p.payload.inertia);
        let mut de = ml * x.v_l.dot(&(d.a_l + Vector3::z() * GRAVITY)) + x.w_l.dot(&(j * d.w_l_dot));
        let mut power = env.ext.force.dot(&x.v_l) + env.ext.torque.dot(&x.w_l);
        for i in 0..3 {
            let veh = &plant.vehicle_models()[i];
            let (_, v) = plant.vehicle_pv(&x, i);
            de += veh.params().mass * v.dot(&(d.a[i] + Vector3::z() * GRAVITY));
            let mr = MultirotorState { body: plant.vehicle(&x, i), rotor_speeds: x.vehicles[i].rotor_speeds };
            power += veh.loads(&mr, &u[i], &venv).0.dot(&v);
        }
        assert_relative_eq!(de, power, epsilon = 1e-10 * (1.0 + power.abs()));
    }
}

#[test]
fn the_triangle_hangs_in_hover_with_the_static_tensions_of_the_closed_form() {
    let plant = triangle();
    let t = plant.static_tensions(GRAVITY).unwrap();
    // Σ T = m_L g and no moment: with ρ₂ on the x axis and ρ₁, ρ₃ mirrored in y, T₁ = T₃ and
    // T₂ ρ₂ₓ + 2 T₁ ρ₁ₓ = 0, so T₂ = m_L g · 0.154 / (0.3083 + 0.154) and T₁ = T₃ the rest halved.
    let w = 0.278 * GRAVITY;
    let t2 = w * 0.1540 / (0.3083 + 0.1540);
    assert_relative_eq!(t[1], t2, epsilon = 1e-12);
    assert_relative_eq!(t[0], (w - t2) / 2.0, epsilon = 1e-12);
    assert_relative_eq!(t[2], t[0], epsilon = 1e-12);
    // The hanging state is an equilibrium: the tensions of the dynamics are the static ones, and
    // nothing moves over 2 s with each vehicle's thrust its weight plus its cable's tension.
    let mut x = plant.hanging_state(Vector3::new(0.0, 0.0, 1.0)).unwrap();
    let u = hover_thrusts(&plant, &t);
    let env = Environment::default();
    let d = plant.dynamics(&x, &u, &env);
    for i in 0..3 {
        assert_relative_eq!(d.tensions[i], t[i], epsilon = 1e-12);
    }
    let x0 = x.clone();
    let mut events = Vec::new();
    for k in 0..2000 {
        x = rk4_step(k as f64 * 1e-3, &x, 1e-3, |t, s| plant.derivative(t, s, &u, &env));
        plant.handle_events(k as f64 * 1e-3, &mut x, &u, &env, &mut events);
    }
    assert!(events.is_empty(), "{events:?}");
    assert_relative_eq!(x.x_l, x0.x_l, epsilon = 1e-9);
    for i in 0..3 {
        assert_relative_eq!(plant.vehicle_pv(&x, i).0, plant.vehicle_pv(&x0, i).0, epsilon = 1e-9);
    }
}

#[test]
fn a_tightening_cable_conserves_momentum_and_loses_energy_and_stops_stretching() {
    let plant = triangle();
    for (seed, taut) in [[false, false, false], [true, false, true], [true, true, false]].iter().enumerate() {
        let mut x = random_state(&plant, taut, 200 + seed as u64);
        // Put every slack vehicle just past its cable's length, flying away from the payload.
        for i in 0..3 {
            if !taut[i] {
                let (a, a_dot) = plant.attachment(&x, i);
                let xi = x.vehicles[i].xi.vec();
                let l = plant.params().cables[i].length;
                x.vehicles[i].x = a - xi * (l * (1.0 + 1e-6));
                x.vehicles[i].v = a_dot - xi * 0.8 + x.vehicles[i].xi.project(&Vector3::new(0.2, -0.1, 0.3));
            }
        }
        let (p0, h0, e0) = (plant.linear_momentum(&x), plant.angular_momentum(&x), plant.kinetic_energy(&x));
        let mut events = Vec::new();
        // Zero thrust, no gravity: only the impulse acts.
        let env = Environment { gravity: 0.0, ..Environment::default() };
        let u = vec![Actuation::default(); 3];
        let before = x.clone();
        plant.handle_events(0.0, &mut x, &u, &env, &mut events);
        let tightened = events.iter().filter(|e| e.kind == "cable_taut").count();
        assert_eq!(tightened, taut.iter().filter(|t| !**t).count(), "{events:?}");
        assert!(x.vehicles.iter().all(|s| s.taut));
        // Momentum: the overshoot removed moves the vehicles by 1e-6 l, so h to that order.
        assert_relative_eq!(plant.linear_momentum(&x), p0, epsilon = 1e-12);
        assert_relative_eq!(plant.angular_momentum(&x), h0, epsilon = 1e-5);
        let e1 = plant.kinetic_energy(&x);
        assert!(e1 < e0, "kinetic energy {e0} -> {e1}");
        for i in 0..3 {
            let (_, d, rate) = plant.separation(&x, i);
            assert_relative_eq!(d, plant.params().cables[i].length, epsilon = 1e-12);
            assert!(rate.abs() < 1e-10, "cable {i} still stretching at {rate}");
            if !taut[i] {
                let j = events.iter().find(|e| e.value("cable") == Some(i as f64)).unwrap();
                assert!(j.value("impulse_Ns").unwrap() > 0.0);
            }
        }
        // The vehicles' attitudes are untouched.
        for (a, b) in x.vehicles.iter().zip(&before.vehicles) {
            assert_eq!(a.q_wb, b.q_wb);
            assert_eq!(a.w_b, b.w_b);
        }
    }
}

#[test]
fn a_cable_that_would_push_goes_slack_and_the_others_hold_the_payload() {
    let plant = triangle();
    let mut x = plant.hanging_state(Vector3::new(0.0, 0.0, 1.0)).unwrap();
    // Vehicle 1 flips over and thrusts down: it dives toward the payload faster than the
    // payload can fall, so its cable would push. (Cutting its thrust alone keeps the cable taut:
    // the payload pivots about the other two attachments and its tip falls faster than g, like
    // the free end of a pivoted rod.)
    let t = plant.static_tensions(GRAVITY).unwrap();
    let mut u = hover_thrusts(&plant, &t);
    x.vehicles[1].q_wb = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    u[1] = Actuation::ThrustTorque(ThrustTorqueCmd { thrust: 3.0, torque_b: Vector3::zeros() });
    let env = Environment::default();
    let d = plant.dynamics(&x, &u, &env);
    assert!(d.tensions[1] < 0.0, "{:?}", d.tensions);
    let mut events = Vec::new();
    plant.handle_events(0.0, &mut x, &u, &env, &mut events);
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(events[0].kind, "cable_slack");
    assert_eq!(events[0].value("cable"), Some(1.0));
    assert!(!x.vehicles[1].taut);
    let d = plant.dynamics(&x, &u, &env);
    assert!(d.tensions.iter().all(|t| *t >= 0.0), "{:?}", d.tensions);
    // The slack vehicle flies free: its thrust down and its weight.
    assert_relative_eq!(d.a[1], Vector3::new(0.0, 0.0, -3.0 / 0.25 - GRAVITY), epsilon = 1e-12);
}

#[test]
fn a_point_mass_on_three_cables_is_the_point_mass_case() {
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    let cable = Cable { attach: Vector3::zeros(), length: 1.0 };
    let params = CooperativeParams { payload: Payload::point_mass(0.2), cables: vec![cable; 3] };
    let plant = Cooperative::new(vec![v.clone(), v.clone(), v], params).unwrap();
    let env = Environment::default();
    for seed in 0..4 {
        let x = random_state(&plant, &[true, seed % 2 == 0, true], 300 + seed);
        let u = thrusts(&plant, 300 + seed);
        let d = plant.dynamics(&x, &u, &env);
        let m = maximal(&plant, &x, &u, &env);
        assert_relative_eq!(d.a_l, m.a_l, epsilon = 1e-10);
        assert_eq!(d.w_l_dot, Vector3::zeros());
        for i in 0..3 {
            assert_relative_eq!(d.tensions[i], m.tensions[i], epsilon = 1e-10);
        }
    }
    // One cable: the slung load's tension, T = m_L (m_Q l |ω|² − q·F)/(m_Q + m_L) at rest in ω.
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    let one = CooperativeParams { payload: Payload::point_mass(0.2), cables: vec![cable] };
    let plant = Cooperative::new(vec![v], one).unwrap();
    let x = plant.hanging_state(Vector3::new(0.0, 0.0, 1.0)).unwrap();
    let f = 4.0;
    let u = [Actuation::ThrustTorque(ThrustTorqueCmd { thrust: f, torque_b: Vector3::zeros() })];
    let d = plant.dynamics(&x, &u, &env);
    // q (vehicle to load) is down: q·F = −f.
    assert_relative_eq!(d.tensions[0], 0.2 * f / (0.25 + 0.2), epsilon = 1e-12);
}

#[test]
fn bad_parameters_and_states_name_the_field() {
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    let mut p = CooperativeParams::rotortm_triangle();
    p.cables[2].length = -1.0;
    let e = Cooperative::new(vec![v.clone(); 3], p).unwrap_err();
    assert_eq!(e.field, "cables[2].length");
    let e = Cooperative::new(vec![v.clone(); 2], CooperativeParams::rotortm_triangle()).unwrap_err();
    assert_eq!(e.field, "vehicles");
    let mut p =
        CooperativeParams { payload: Payload::point_mass(0.1), ..CooperativeParams::rotortm_triangle() };
    let e = Cooperative::new(vec![v.clone(); 3], p.clone()).unwrap_err();
    assert_eq!(e.field, "cables[0].attach");
    p.payload = Payload { mass: 0.1, inertia: Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0)) };
    assert_eq!(Cooperative::new(vec![v; 3], p).unwrap_err().field, "payload.inertia");
    let plant = triangle();
    let mut x = plant.hanging_state(Vector3::zeros()).unwrap();
    x.vehicles[1].taut = false;
    x.vehicles[1].x = Vector3::new(0.0, 0.0, 5.0);
    assert!(plant.check_state(&x).unwrap_err().field.contains("vehicles[1]"));
}

/// One snapdragonfly over a 0.1 kg point mass on a 1 m cable, a ground at `z = 0`.
fn lifter() -> Cooperative {
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    let params = CooperativeParams {
        payload: Payload::point_mass(0.1),
        cables: vec![Cable { attach: Vector3::zeros(), length: 1.0 }],
    };
    Cooperative::new(vec![v], params).unwrap().with_ground(0.0).unwrap()
}

/// The point mass resting on the ground, the vehicle `h` over it (taut when `h = 1`), moving
/// at `v`.
fn on_ground(plant: &Cooperative, h: f64, v: Vector3<f64>) -> CooperativeState {
    let mut x = plant.hanging_state(Vector3::zeros()).unwrap();
    x.grounded = true;
    let s = &mut x.vehicles[0];
    s.x = Vector3::new(0.0, 0.0, h);
    s.v = v;
    s.taut = false;
    if h >= 1.0 {
        let mut t = x.clone();
        plant.tighten(&mut t, &[0]);
        return t;
    }
    x
}

fn thrust(f: f64) -> Vec<Actuation> {
    vec![Actuation::ThrustTorque(ThrustTorqueCmd { thrust: f, torque_b: Vector3::zeros() })]
}

#[test]
fn a_grounded_payload_rests_until_the_cable_pulls_more_than_it_weighs() {
    let plant = lifter();
    let env = Environment::default();
    let x = on_ground(&plant, 1.0, Vector3::zeros());
    assert!(x.grounded && x.vehicles[0].taut);
    plant.check_state(&x).unwrap();
    // Closed form, still and vertical: T = f − m_Q g, G = m_L g − T = (m_L + m_Q) g − f.
    let (mq, ml) = (0.25, 0.1);
    for f in [0.5 * mq * GRAVITY, 1.2 * mq * GRAVITY, (mq + ml) * GRAVITY * 1.01] {
        let d = plant.dynamics(&x, &thrust(f), &env);
        assert_relative_eq!(d.tensions[0], f - mq * GRAVITY, epsilon = 1e-12);
        assert_relative_eq!(d.ground_force.z, (ml + mq) * GRAVITY - f, epsilon = 1e-12);
        assert_relative_eq!(d.a_l, Vector3::zeros());
        let mut y = x.clone();
        let mut events = Vec::new();
        plant.handle_events(0.0, &mut y, &thrust(f), &env, &mut events);
        let kinds: Vec<&str> = events.iter().map(|e| e.kind).collect();
        let expect: &[&str] = if f < mq * GRAVITY {
            &["cable_slack"]
        } else if f > (mq + ml) * GRAVITY {
            &["payload_liftoff"]
        } else {
            &[]
        };
        assert_eq!(kinds, expect, "thrust {f}");
        assert_eq!(y.grounded, f <= (mq + ml) * GRAVITY);
    }
    // Lifted, the pair accelerates together: (f − (m_Q + m_L) g)/(m_Q + m_L).
    let f = (mq + ml) * GRAVITY * 1.2;
    let mut y = x.clone();
    y.grounded = false;
    let d = plant.dynamics(&y, &thrust(f), &env);
    assert_relative_eq!(d.a_l.z, f / (mq + ml) - GRAVITY, epsilon = 1e-12);
    // Nothing moves a resting payload with no cable pulling: its derivative is zero.
    let x = on_ground(&plant, 0.5, Vector3::zeros());
    let dx = plant.derivative(0.0, &x, &thrust(mq * GRAVITY), &env);
    assert_eq!(dx.payload, nalgebra::SVector::<f64, 12>::zeros());
}

#[test]
fn a_cable_jerked_taut_lifts_the_payload_off_the_ground_with_the_plastic_impulse() {
    let plant = lifter();
    let (mq, ml) = (0.25, 0.1);
    // The vehicle climbing at 0.8 m/s (and drifting 0.1 m/s) reaches the cable's length.
    let v = Vector3::new(0.1, 0.0, 0.8);
    let mut x = on_ground(&plant, 0.5, v);
    x.vehicles[0].x.z = 1.0;
    let (p0, e0) = (plant.linear_momentum(&x), plant.kinetic_energy(&x));
    let mut events = Vec::new();
    plant.handle_events(0.0, &mut x, &thrust(mq * GRAVITY), &Environment::default(), &mut events);
    let kinds: Vec<&str> = events.iter().map(|e| e.kind).collect();
    assert_eq!(kinds, ["cable_taut", "payload_liftoff"]);
    assert!(!x.grounded && x.vehicles[0].taut);
    // Along the cable (vertical) the two share the vehicle's momentum, μ v_z the impulse.
    let lambda = events[0].value("impulse_Ns").unwrap();
    assert_relative_eq!(lambda, mq * ml / (mq + ml) * v.z, epsilon = 1e-12);
    assert_relative_eq!(x.v_l, Vector3::new(0.0, 0.0, mq * v.z / (mq + ml)), epsilon = 1e-12);
    // The ground took nothing: momentum kept, energy lost (never gained).
    assert_relative_eq!(plant.linear_momentum(&x), p0, epsilon = 1e-12);
    assert!(plant.kinetic_energy(&x) < e0);
    assert!(plant.separation(&x, 0).2.abs() < 1e-12);
}

#[test]
fn a_payload_landing_stops_and_its_descending_vehicle_slackens_the_cable() {
    let plant = lifter();
    let (mq, ml) = (0.25, 0.1);
    // Hanging taut, both descending at 0.6 m/s, the payload just below the ground.
    let mut x = on_ground(&plant, 1.0, Vector3::zeros());
    x.grounded = false;
    x.x_l.z = -1e-4;
    x.v_l = Vector3::new(0.2, 0.0, -0.6);
    let (p0, e0) = (plant.linear_momentum(&x), plant.kinetic_energy(&x));
    let (_, v_vehicle) = plant.vehicle_pv(&x, 0);
    let mut events = Vec::new();
    plant.handle_events(0.0, &mut x, &thrust(mq * GRAVITY), &Environment::default(), &mut events);
    let kinds: Vec<&str> = events.iter().map(|e| e.kind).collect();
    assert_eq!(kinds, ["payload_touchdown", "cable_slack"]);
    assert!(x.grounded && !x.vehicles[0].taut);
    assert_eq!((x.x_l.z, x.v_l), (0.0, Vector3::zeros()));
    // The vehicle keeps its velocity (a cable cannot push); the ground took the payload's
    // momentum, and its energy.
    assert_relative_eq!(x.vehicles[0].v, v_vehicle, epsilon = 1e-12);
    assert_relative_eq!(plant.linear_momentum(&x), p0 - Vector3::new(0.2, 0.0, -0.6) * ml, epsilon = 1e-12);
    assert_relative_eq!(plant.kinetic_energy(&x), e0 - 0.5 * ml * 0.4, epsilon = 1e-12);
    plant.check_state(&x).unwrap();
}

#[test]
fn a_ground_is_for_a_point_mass_and_a_state_below_it_is_refused() {
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    let rigid = Cooperative::new(vec![v; 3], CooperativeParams::rotortm_triangle()).unwrap();
    assert!(rigid.with_ground(0.0).unwrap_err().to_string().contains("point-mass"));
    let plant = lifter();
    let mut x = on_ground(&plant, 0.5, Vector3::zeros());
    x.grounded = false;
    x.x_l.z = -0.2;
    assert!(plant.check_state(&x).unwrap_err().to_string().contains("ground"));
}
