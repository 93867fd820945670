//! The cooperative controller flying the cooperative plant: RotorTM's three snapdragonfly
//! vehicles carrying its triangular payload (`hitch_dynamics::cooperative`,
//! `hitch_control::cooperative`), the physics at 1 kHz (RK4 with the slack/taut events after
//! each step), the controller at 100 Hz as in RotorTM.

use hitch_control::cooperative::{
    CableGains, CableObservation, CooperativeController, CooperativeModel, Distribution, PayloadGains,
    TensionBounds,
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
