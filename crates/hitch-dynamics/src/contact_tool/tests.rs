use super::*;
use crate::params;
use hitch_core::integrate::rk4_step;
use hitch_core::{ThrustTorqueCmd, Wrench};
use nalgebra::Translation3;

/// A 2 m × 2 m wall whose face is the plane `x = 1` (facing −x, towards the vehicle).
fn wall() -> Surface {
    Surface {
        half_extents: Vector3::new(0.05, 1.0, 1.0),
        pose: Isometry3::from_parts(Translation3::new(1.05, 0.0, 1.0), UnitQuaternion::identity()),
        on_cart: false,
    }
}

/// The vehicle (drag off) with the tool along its x axis, so contact forces along the arm pass
/// through the centre of mass; isotropic springs and equal damping ratios on every axis.
fn plant(damped: bool, mu: f64, inertia: f64) -> ContactTool {
    let mut p = params::generic_1kg();
    p.drag_quadratic = Vector3::zeros();
    p.drag_linear = Vector3::zeros();
    p.rotor_drag = Vector3::zeros();
    p.inertia = Matrix3::identity() * inertia;
    let c = if damped { 8.0 } else { 0.0 };
    let tool = ToolParams {
        d: Vector3::new(0.5, 0.0, 0.0),
        stiffness: Vector3::repeat(300.0),
        damping: Vector3::repeat(c),
        rot_stiffness: Vector3::repeat(2.0),
        rot_damping: Vector3::repeat(if damped { 0.05 } else { 0.0 }),
        friction: FrictionLimits::uniform_disk(mu, 0.02),
    };
    ContactTool::new(
        Multirotor::new(p).unwrap(),
        ContactToolParams { tool, surfaces: vec![wall()], cart: None },
    )
    .unwrap()
}

struct Run {
    states: Vec<ContactToolState>,
    events: Vec<PlantEvent>,
}

fn run(pl: &ContactTool, x0: ContactToolState, u: Actuation, env: Environment, h: f64, n: usize) -> Run {
    pl.check_state(&x0).unwrap();
    let mut states = vec![x0];
    let mut events = Vec::new();
    let mut x = x0;
    for i in 0..n {
        x = rk4_step(i as f64 * h, &x, h, |t, s| pl.derivative(t, s, &u, &env));
        pl.handle_events((i + 1) as f64 * h, &mut x, &u, &env, &mut events);
        states.push(x);
    }
    Run { states, events }
}

fn weightless() -> Environment {
    Environment { gravity: 0.0, ..Environment::default() }
}

fn idle() -> Actuation {
    Actuation::ThrustTorque(ThrustTorqueCmd::default())
}

/// The vehicle with its tool tip `gap` short of the wall, moving at `v`.
fn approaching(pl: &ContactTool, gap: f64, v: Vector3<f64>) -> ContactToolState {
    let mut x = pl.hover_state(Vector3::new(1.0 - 0.5 - gap, 0.0, 1.0), 0.0);
    x.vehicle.body.v_w = v;
    x
}

#[test]
fn a_head_on_impact_conserves_energy_without_damping_and_loses_it_with() {
    // Weightless, no thrust: the vehicle flies into the wall at 0.3 m/s, compresses the
    // absorber and rebounds. Without damping the energy stays put through contact (RK4 at
    // 1 ms) and the rebound speed equals the impact speed; with it, energy only decreases.
    let env = weightless();
    let v0 = Vector3::new(0.3, 0.0, 0.0);
    let pl = plant(false, 0.8, 0.02);
    let drift = |h: f64| {
        let r = run(&pl, approaching(&pl, 0.01, v0), idle(), env, h, (0.6 / h) as usize);
        let e0 = pl.energy(&r.states[0], 0.0);
        r.states.iter().map(|x| (pl.energy(x, 0.0) - e0).abs() / e0).fold(0.0, f64::max)
    };
    // The force has a kink where the tip meets and leaves the wall, so RK4's error there is of
    // a lower order (about h², its constant set by where in a step the kink falls): small at
    // 1 ms and falling with the step (measured: 4.0e-6, 3.0e-6, 5.1e-7, 5.4e-8 at 1, 0.5,
    // 0.25, 0.125 ms).
    let (d1, d8) = (drift(1e-3), drift(1.25e-4));
    assert!(d1 < 1e-5, "relative energy drift {d1} at 1 ms");
    assert!(d8 < d1 / 20.0, "drift {d8} at 0.125 ms against {d1} at 1 ms");
    let r = run(&pl, approaching(&pl, 0.01, v0), idle(), env, 1e-3, 600);
    assert!(r.events.iter().any(|e| e.kind == "tool_contact"));
    assert!(r.events.iter().any(|e| e.kind == "tool_detach"));
    let v_end = r.states.last().unwrap().vehicle.body.v_w;
    assert!((v_end.x + 0.3).abs() < 1e-3, "rebound {v_end:?}");
    // The contact lasts half the absorber's period, π sqrt(m / k).
    let t_in = r.states.iter().position(|x| x.contact.is_some()).unwrap();
    let t_out = r.states.iter().rposition(|x| x.contact.is_some()).unwrap();
    let half = std::f64::consts::PI * (1.0f64 / 300.0).sqrt();
    assert!(((t_out - t_in) as f64 * 1e-3 - half).abs() < 3e-3, "contact {} ms, {half} s", t_out - t_in);

    let pl = plant(true, 0.8, 0.02);
    let r = run(&pl, approaching(&pl, 0.01, v0), idle(), env, 1e-3, 600);
    let es: Vec<f64> = r.states.iter().map(|x| pl.energy(x, 0.0)).collect();
    assert!(es.windows(2).all(|w| w[1] <= w[0] + 1e-12), "energy rose with the dampers on");
    let v_end = r.states.last().unwrap().vehicle.body.v_w.x;
    assert!(v_end < 0.0 && v_end > -0.3 * 0.9, "damped rebound {v_end}");
}

#[test]
fn an_oblique_impact_sticks_and_conserves_energy_while_in_contact() {
    // At 0.3 m/s in, 0.05 m/s along the wall, the tangential-to-normal ratio stays 1/6 (the
    // springs are isotropic), under μ_s = 0.8: the disk sticks, and without damping the energy
    // (kinetic, absorber, joint) is conserved while the contact lasts. (The vehicle is made too
    // inert to turn: with its own inertia the tangential force's moment tilts it by 0.08 rad,
    // the joint's torque exceeds what the 2 cm disk holds, and it rolls onto its edge, which
    // dissipates.)
    let pl = plant(false, 0.8, 1e4);
    let x0 = approaching(&pl, 0.005, Vector3::new(0.3, 0.05, 0.0));
    let r = run(&pl, x0, idle(), weightless(), 1e-3, 400);
    let e0 = pl.energy(&r.states[0], 0.0);
    let mut touching = 0;
    for x in r.states.iter().filter(|x| x.contact.is_some()) {
        touching += 1;
        let c = x.contact.unwrap();
        assert!(!c.slipping && !c.on_edge && !c.twisting);
        let e = pl.energy(x, 0.0);
        assert!((e - e0).abs() < 1e-6 * e0, "energy {e} vs {e0}");
    }
    assert!(touching > 50, "{touching} steps in contact");
    assert!(!r.events.iter().any(|e| e.kind == "tool_slip"));
}

#[test]
fn an_inclined_push_sticks_below_the_friction_limit_and_slides_above_it() {
    // A constant 2 N push into the wall at an angle θ from its normal (the vehicle too inert to
    // turn, weightless): the disk sticks while tan θ < μ_s; above, it slides and the vehicle
    // accelerates along the wall at (F sin θ − μ_s F cos θ) / m.
    let mu = 0.5;
    let pl = plant(true, mu, 1e4);
    let push = |theta: f64| {
        let f = Vector3::new(theta.cos(), theta.sin(), 0.0) * 2.0;
        let env = Environment { ext: Wrench { force: f, torque: Vector3::zeros() }, ..weightless() };
        run(&pl, approaching(&pl, 1e-6, Vector3::zeros()), idle(), env, 1e-3, 3000)
    };
    let stick = push((0.9 * mu).atan());
    let c = stick.states.last().unwrap().contact.expect("in contact");
    assert!(c.slip_distance < 1e-9 && !c.slipping, "slid {} m below the limit", c.slip_distance);
    assert!(stick.states.last().unwrap().vehicle.body.v_w.norm() < 1e-3);

    let theta = (1.1 * mu).atan();
    let slide = push(theta);
    assert!(slide.events.iter().any(|e| e.kind == "tool_slip"));
    let c = slide.states.last().unwrap().contact.expect("in contact");
    assert!(c.slipping && c.slip_distance > 0.05, "slid {} m above the limit", c.slip_distance);
    // Steady sliding: the tangential acceleration over the last second.
    let m = pl.vehicle_model().params().mass;
    let a_expect = 2.0 * (theta.sin() - mu * theta.cos()) / m;
    let (v1, v2) = (slide.states[2000].vehicle.body.v_w.y, slide.states[3000].vehicle.body.v_w.y);
    let a = (v2 - v1) / 1.0;
    assert!((a - a_expect).abs() < 0.02 * a_expect, "sliding acceleration {a}, expected {a_expect}");
}

#[test]
fn a_cart_breaks_away_above_its_static_friction_and_rolls_with_the_vehicle() {
    // A 2 kg cart with its push plate 0.5 m ahead; the vehicle hovers (thrust = weight, level)
    // and an external force pushes it in. Below μ_static m g the cart stands; above, it rolls
    // and the two accelerate together at (F − μ_roll m_c g) / (m_c + m).
    let mut pl = plant(true, 0.8, 1e4);
    let cart = Cart { mass: 2.0, axis: Vector3::x(), static_friction: 0.1, rolling_friction: 0.02 };
    let mut plate = wall();
    plate.on_cart = true;
    pl = ContactTool::new(
        pl.vehicle_model().clone(),
        ContactToolParams { tool: pl.params().tool, surfaces: vec![plate], cart: Some(cart) },
    )
    .unwrap();
    let g = hitch_core::GRAVITY;
    let m = pl.vehicle_model().params().mass;
    let hover = Actuation::ThrustTorque(ThrustTorqueCmd { thrust: m * g, torque_b: Vector3::zeros() });
    let push = |f: f64| {
        let env = Environment {
            ext: Wrench { force: Vector3::new(f, 0.0, 0.0), torque: Vector3::zeros() },
            ..Environment::default()
        };
        run(&pl, approaching(&pl, 1e-6, Vector3::zeros()), hover, env, 1e-3, 3000)
    };
    let hold = 0.1 * 2.0 * g;
    // A force applied at once overshoots on the absorber (up to twice the static value, less
    // with its damping): 0.45 of the hold stays below it.
    let r = push(0.45 * hold);
    assert_eq!(r.states.last().unwrap().cart, Vector2::zeros());
    assert!(!r.events.iter().any(|e| e.kind == "cart_breakaway"));
    let f = 1.5 * hold;
    let r = push(f);
    assert!(r.events.iter().any(|e| e.kind == "cart_breakaway"));
    let (s1, s2) = (r.states[2000].cart, r.states[3000].cart);
    let a = s2.y - s1.y;
    let a_expect = (f - 0.02 * 2.0 * g) / (2.0 + m);
    assert!((a - a_expect).abs() < 0.02 * a_expect, "cart acceleration {a}, expected {a_expect}");
    // The tool stays on the plate as it rolls away.
    assert!(r.states.last().unwrap().contact.is_some());
}

#[test]
fn a_tip_inside_a_surface_at_the_start_is_refused() {
    let pl = plant(true, 0.8, 0.02);
    let x = pl.hover_state(Vector3::new(0.52, 0.0, 1.0), 0.0);
    let e = pl.check_state(&x).unwrap_err().to_string();
    assert!(e.contains("initial tool tip") && e.contains("0.0200 m inside surface 0"), "{e}");
}

#[test]
fn bad_tool_parameters_name_the_field() {
    let mut t = ToolParams::mohammadi2021();
    t.stiffness.y = -1.0;
    let e = t.validate().unwrap_err().to_string();
    assert!(e.contains("stiffness[1]") && e.contains("-1"), "{e}");
    let mut t = ToolParams::mohammadi2021();
    t.friction.mu_s = -0.2;
    let e = t.validate().unwrap_err().to_string();
    assert!(e.contains("friction.mu_s") && e.contains("-0.2"), "{e}");
    let mut t = ToolParams::mohammadi2021();
    t.damping.z = -3.0;
    assert!(t.validate().unwrap_err().to_string().contains("damping[2]"));
    let cart =
        Cart { mass: 1.0, axis: Vector3::new(1.0, 0.0, 0.5), static_friction: 0.1, rolling_friction: 0.02 };
    assert!(cart.validate().unwrap_err().to_string().contains("horizontal"));
    let p = ContactToolParams {
        tool: ToolParams::mohammadi2021(),
        surfaces: vec![Surface { on_cart: true, ..wall() }],
        cart: None,
    };
    assert!(p.validate().unwrap_err().to_string().contains("surfaces[0].on_cart"));
}
