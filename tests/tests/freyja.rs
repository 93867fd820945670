//! Freyja's LQG controller on the full multirotor (rotors, motor lag, drag): the steady offsets
//! a wrong model mass and a steady wind cause without bias compensation match their closed
//! forms, and compensation removes them.

use hitch_control::freyja::{FreyjaController, FreyjaParams, Switch};
use hitch_control::prelude::*;
use hitch_core::GRAVITY;
use hitch_dynamics::{Multirotor, params};
use hitch_sim::disturbance::Disturbances;
use hitch_sim::harness::{SimConfig, Simulation};
use hitch_trajectory::Hover;
use nalgebra::Vector3;

const TARGET: Vector3<f64> = Vector3::new(0.0, 0.0, 3.0);

/// Fly the F450 preset on Freyja → inversion (model mass `m_model`) → attitude → rate →
/// allocation for `duration` s in a steady `wind`; the final position error.
fn hover(m_model: f64, wind: Vector3<f64>, compensation: bool, duration: f64) -> Vector3<f64> {
    let p = params::f450();
    let quad = Multirotor::new(p.clone()).unwrap();
    let model = VehicleModel::new(m_model, p.inertia.diagonal()).unwrap();
    let freyja = FreyjaController::new(FreyjaParams {
        bias_compensation: Switch::constant(compensation),
        ..Default::default()
    })
    .unwrap();
    let alloc = Allocator::new(*quad.layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    let stack = freyja.then(lowering(model, LoweringGains::default())).then(alloc);
    let x0 = quad.hover_state(TARGET);
    let mut sim = Simulation::builder(quad, stack, Hover { p: TARGET, yaw: 0.0 })
        .disturbances(Disturbances { wind_w: wind, ..Default::default() })
        .config(SimConfig { duration, log_period: None, trace_period: Some(0.5), ..SimConfig::default() })
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    assert_eq!(out.termination, hitch_sim::Termination::Completed);
    out.trace.last().unwrap().x.p_w - TARGET
}

/// Freyja's LQR position gain per axis, `k_p = √(q_p / r)` (double integrator, closed form).
fn kp(axis: usize) -> f64 {
    let q = [1.0, 1.0, 8.0];
    (q[axis] / 0.8f64).sqrt()
}

#[test]
fn a_model_mass_error_shows_as_a_vertical_offset_and_compensation_removes_it() {
    // Model 1.3 kg, vehicle 1.2 kg: the inversion's thrust m_model (g + u) holds the vehicle
    // when u = g (m/m_model − 1), reached at the offset e_z = −u / k_p,z.
    let (m, m_model) = (1.2, 1.3);
    let predicted = GRAVITY * (1.0 - m / m_model) / kp(2);
    let e = hover(m_model, Vector3::zeros(), false, 20.0);
    assert!((e.z - predicted).abs() < 0.01 * predicted, "offset {} vs {predicted}", e.z);
    assert!(e.xy().norm() < 1e-6, "{e:?}");
    let e = hover(m_model, Vector3::zeros(), true, 20.0);
    assert!(e.norm() < 1e-3, "compensated offset {e:?}");
}

#[test]
fn five_metres_per_second_of_wind_moves_the_f450_about_half_a_metre() {
    // Quadratic body drag (params::f450: 0.03 N/(m/s)² side-on, an estimate from ½ ρ C_d A for
    // a 0.45 m frame): 0.03 × 5² = 0.75 N on 1.2 kg is 0.625 m/s², held at e = a / k_p =
    // 0.56 m by Freyja's LQR (the paper, Sec. IV-A: "typically over 0.5 m" without
    // compensation in ~5 m/s). The tilt (3.6°) turns a little of the airspeed onto the body z
    // axis, whose coefficient is twice as large: hence the 3 % band.
    let p = params::f450();
    let wind = Vector3::new(5.0, 0.0, 0.0);
    let predicted = p.drag_quadratic.x * 25.0 / p.mass / kp(0);
    let e = hover(p.mass, wind, false, 30.0);
    assert!((e.x - predicted).abs() < 0.03 * predicted, "offset {} vs {predicted}", e.x);
    assert!((0.45..0.7).contains(&e.norm()), "{e:?}");
    let e = hover(p.mass, wind, true, 30.0);
    assert!(e.norm() < 2e-3, "compensated offset {e:?}");
}
