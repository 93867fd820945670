//! The cooperative controller flying the cooperative plant: RotorTM's three snapdragonfly
//! vehicles carrying its triangular payload (`hitch_dynamics::cooperative`,
//! `hitch_control::cooperative`), the physics at 1 kHz (RK4 with the slack/taut events after
//! each step), the controller at 100 Hz as in RotorTM.

use hitch_control::cooperative::{
    CableFeedforward, CableGains, CableObservation, CooperativeController, CooperativeModel, Distribution,
    PayloadGains, TensionBounds,
};
use hitch_core::integrate::rk4_step;
use hitch_core::{Actuation, Environment, FlatReference, PlantEvent};
use hitch_dynamics::cooperative::{Cooperative, CooperativeParams, CooperativeState};
use hitch_dynamics::{Multirotor, params};
use nalgebra::Vector3;

fn plant() -> Cooperative {
    let v = Multirotor::new(params::snapdragonfly()).unwrap();
    Cooperative::new(vec![v; 3], CooperativeParams::rotortm_triangle()).unwrap()
}

fn controller(d: Distribution) -> CooperativeController {
    CooperativeController::new(
        CooperativeModel::rotortm_triangle(),
        PayloadGains::rotortm_triangle(),
        CableGains::rotortm_snapdragonfly(),
        d,
    )
    .unwrap()
}

/// Each cable as the controller reads it (`Cooperative::cable_rate`).
fn observe(plant: &Cooperative, x: &CooperativeState) -> Vec<CableObservation> {
    (0..x.vehicles.len())
        .map(|i| {
            let (xi, w) = plant.cable_rate(x, i);
            CableObservation { vehicle: plant.vehicle(x, i), xi, w }
        })
        .collect()
}

struct Flight {
    /// Payload position error after `settle` (m): RMS and max.
    rms: f64,
    max: f64,
    /// Smallest and largest cable tension over the flight after `settle` (N).
    t_min: f64,
    t_max: f64,
    events: Vec<(f64, PlantEvent)>,
}

fn fly(
    mut c: CooperativeController,
    mut x: CooperativeState,
    duration: f64,
    settle: f64,
    reference: impl Fn(f64) -> FlatReference,
) -> Flight {
    let plant = plant();
    let env = Environment { gravity: 9.81, ..Environment::default() };
    let dt = 1e-3;
    let mut u = vec![Actuation::default(); 3];
    let (mut sq, mut n, mut max) = (0.0, 0usize, 0.0f64);
    let (mut t_min, mut t_max) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut events = Vec::new();
    let steps = (duration / dt).round() as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        if k % 10 == 0 {
            let r = reference(t);
            let cmds = c.update(t, &plant.payload(&x), &observe(&plant, &x), &r);
            u = cmds.into_iter().map(Actuation::ThrustTorque).collect();
            if t >= settle {
                let e = (x.x_l - r.p).norm();
                sq += e * e;
                n += 1;
                max = max.max(e);
                for tension in plant.dynamics(&x, &u, &env).tensions {
                    t_min = t_min.min(tension);
                    t_max = t_max.max(tension);
                }
            }
        }
        x = rk4_step(t, &x, dt, |t, s| plant.derivative(t, s, &u, &env));
        let mut ev = Vec::new();
        plant.handle_events(t + dt, &mut x, &u, &env, &mut ev);
        events.extend(ev.into_iter().map(|e| (t + dt, e)));
    }
    Flight { rms: (sq / n as f64).sqrt(), max, t_min, t_max, events }
}

fn circle(t: f64) -> FlatReference {
    // Radius 0.5 m at 0.6 rad/s about (0, 0, 1), started from rest at its edge by easing the
    // rate in over 4 s (ω(t) = Ω s(t), s = smoothstep), so the reference is smooth.
    let (r, om, ramp) = (0.5, 0.6, 4.0);
    let u = (t / ramp).min(1.0);
    let s = 3.0 * u * u - 2.0 * u * u * u;
    let ds = if t < ramp { (6.0 * u - 6.0 * u * u) / ramp } else { 0.0 };
    // Phase θ(t) = Ω ∫ s: integrate the smoothstep in closed form.
    let th =
        if t < ramp { om * ramp * (u.powi(3) - 0.5 * u.powi(4)) } else { om * (ramp * 0.5 + (t - ramp)) };
    let w = om * s;
    let wd = om * ds;
    let (c, sn) = (th.cos(), th.sin());
    FlatReference {
        p: Vector3::new(r * c, r * sn, 1.0),
        v: Vector3::new(-r * w * sn, r * w * c, 0.0),
        a: Vector3::new(-r * (wd * sn + w * w * c), r * (wd * c - w * w * sn), 0.0),
        ..FlatReference::hover(Vector3::zeros(), 0.0)
    }
}

#[test]
fn the_triangle_holds_its_hover_and_no_cable_goes_slack() {
    let x0 = plant().hanging_state(Vector3::new(0.0, 0.0, 1.0)).unwrap();
    let f = fly(controller(Distribution::PseudoInverse), x0, 5.0, 0.0, |_| {
        FlatReference::hover(Vector3::new(0.0, 0.0, 1.0), 0.0)
    });
    eprintln!("hover: rms {:.2e} m, max {:.2e} m, tensions {:.3}..{:.3} N", f.rms, f.max, f.t_min, f.t_max);
    assert!(f.events.is_empty(), "{:?}", f.events);
    assert!(f.max < 1e-3, "payload drifts {} m", f.max);
}

#[test]
fn the_triangle_follows_a_circle_within_two_centimetres_with_either_split() {
    let x0 = plant().hanging_state(Vector3::new(0.5, 0.0, 1.0)).unwrap();
    let f = fly(controller(Distribution::PseudoInverse), x0.clone(), 20.0, 8.0, circle);
    eprintln!(
        "circle, RotorTM's split: rms {:.3} m, max {:.3} m, tensions {:.3}..{:.3} N, {} events",
        f.rms,
        f.max,
        f.t_min,
        f.t_max,
        f.events.len()
    );
    let b = TensionBounds { t_min: 0.5, t_max: 1.5, max_angle: 0.5 };
    let g = fly(controller(Distribution::Bounded(b)), x0, 20.0, 8.0, circle);
    eprintln!(
        "circle, bounded split: rms {:.3} m, max {:.3} m, tensions {:.3}..{:.3} N, {} events",
        g.rms,
        g.max,
        g.t_min,
        g.t_max,
        g.events.len()
    );
    assert!(f.events.is_empty() && g.events.is_empty());
    // Measured: 1.2 cm with either split (the circle's 0.18 m/s² leaves the bounds slack).
    assert!(f.max < 0.02 && g.max < 0.02, "{} {}", f.max, g.max);
    assert!(g.t_min >= b.t_min && g.t_max <= b.t_max);
}

/// A smooth payload path with every derivative to snap exact: a Lissajous in the plane and a
/// bob in height (amplitudes small enough for every cable to stay taut).
fn lissajous(t: f64) -> FlatReference {
    let (w1, w2, w3) = (1.1, 0.7, 1.9);
    let (a, b, h) = (0.6, 0.4, 0.15);
    let d = |k: i32| {
        // dᵏ/dtᵏ of (a sin w1 t, b sin w2 t, h cos w3 t).
        let s = |amp: f64, w: f64, cos: bool| {
            let ph = t * w
                + f64::from(k) * std::f64::consts::FRAC_PI_2
                + if cos { std::f64::consts::FRAC_PI_2 } else { 0.0 };
            amp * w.powi(k) * ph.sin()
        };
        Vector3::new(s(a, w1, false), s(b, w2, false), s(h, w3, true))
    };
    FlatReference {
        p: d(0) + Vector3::z(),
        v: d(1),
        a: d(2),
        j: d(3),
        s: d(4),
        yaw: 0.3,
        ..FlatReference::default()
    }
}

#[test]
fn the_flatness_maps_states_and_forces_put_into_the_plant_give_the_maps_accelerations() {
    // Two derivations of the same motion: the map (from the payload's reference down, the
    // controller crate) and the plant's reduced Newton–Euler equations (from the forces up).
    let plant = plant();
    let c = controller(Distribution::PseudoInverse);
    let env = Environment { gravity: 9.81, ..Environment::default() };
    for t in [0.0, 0.8, 2.3, 4.1, 6.6] {
        let r = lissajous(t);
        let flat = c.flat_cables(&r).unwrap();
        let q_l = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), r.yaw);
        let mut x = plant.hanging_state(r.p).unwrap();
        x.v_l = r.v;
        x.q_l = q_l;
        let mut u = Vec::new();
        for (s, f) in x.vehicles.iter_mut().zip(&flat) {
            s.xi = hitch_core::S2::new(f.xi).unwrap();
            s.w = f.w;
            // Body z along the rotors' force, which the ideal actuation makes exactly.
            let z = f.force.normalize();
            s.q_wb = nalgebra::UnitQuaternion::rotation_between(&Vector3::z(), &z).unwrap();
            s.w_b = Vector3::zeros();
            u.push(Actuation::ThrustTorque(hitch_core::ThrustTorqueCmd {
                thrust: f.force.norm(),
                torque_b: Vector3::zeros(),
            }));
        }
        for (i, f) in flat.iter().enumerate() {
            let (p, v) = plant.vehicle_pv(&x, i);
            assert!((p - f.position).norm() < 1e-12 && (v - f.velocity).norm() < 1e-12);
        }
        let d = plant.dynamics(&x, &u, &env);
        assert!((d.a_l - r.a).norm() < 1e-9, "t = {t}: payload {:?} against {:?}", d.a_l, r.a);
        assert!(d.w_l_dot.norm() < 1e-9, "t = {t}: the payload turns: {:?}", d.w_l_dot);
        for (i, f) in flat.iter().enumerate() {
            assert!(
                (d.tensions[i] - f.tension).abs() < 1e-9,
                "t = {t}, cable {i}: {} against {}",
                d.tensions[i],
                f.tension
            );
            assert!(
                (d.w_dot[i] - f.w_dot).norm() < 1e-9,
                "t = {t}, cable {i}: ω̇ {:?} against {:?}",
                d.w_dot[i],
                f.w_dot
            );
            assert!((d.a[i] - f.acceleration).norm() < 1e-9, "t = {t}, vehicle {i}");
        }
    }
}

#[test]
fn the_flatness_feedforward_tracks_a_fast_lissajous_closer_than_rotortms_law() {
    let start = plant().hanging_state(lissajous(0.0).p).unwrap();
    let none = fly(controller(Distribution::PseudoInverse), start.clone(), 20.0, 5.0, lissajous);
    let flat = fly(
        controller(Distribution::PseudoInverse).with_feedforward(CableFeedforward::Flatness),
        start,
        20.0,
        5.0,
        lissajous,
    );
    eprintln!(
        "RotorTM's law: rms {:.4} max {:.4}; with the flatness feedforward: rms {:.4} max {:.4}",
        none.rms, none.max, flat.rms, flat.max
    );
    assert!(none.events.is_empty() && flat.events.is_empty());
    assert!(flat.rms < 0.3 * none.rms, "{} against {}", flat.rms, none.rms);
}
