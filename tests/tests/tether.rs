//! The tethered plant under its dynamic-feedback-linearizing controller: with exact model
//! knowledge the output errors follow the designed linear dynamics (paper: Tognon & Franchi,
//! IFAC 2017, Prop. 1).

use hitch_control::tether_dfl::{TetherDfl, TetherGains};
use hitch_core::integrate::rk4_step;
use hitch_core::tether::{LinkCoordinates, PlatformMotion, TetherReference};
use hitch_core::{Actuation, Environment, Plant};
use hitch_dynamics::platform::RectanglePatrol;
use hitch_dynamics::tether::{TetherParams, TetheredVehicle};
use hitch_dynamics::{Multirotor, params};
use nalgebra::{Matrix4, Vector3, Vector4};
use std::sync::Arc;

/// A smooth reference in link coordinates with analytic derivatives to the 4th order.
fn reference(t: f64) -> TetherReference {
    let amp = Vector3::new(0.3, 0.2, 0.25);
    let w = Vector3::new(0.5, 0.3, 0.4);
    let base = Vector3::new(2.0, 1.0, 0.1);
    let q = std::array::from_fn(|k| {
        let s = |i: usize| {
            let ph = w[i] * t + k as f64 * std::f64::consts::FRAC_PI_2;
            amp[i] * w[i].powi(k as i32) * ph.sin()
        };
        Vector3::new(s(0), s(1), s(2)) + if k == 0 { base } else { Vector3::zeros() }
    });
    let wy = 0.2;
    let yaw = [0.3 * (wy * t).sin(), 0.3 * wy * (wy * t).cos(), -0.3 * wy * wy * (wy * t).sin()];
    TetherReference { q, yaw, platform: None }
}

/// `ξ(t)` of `ξ⁽⁴⁾ + k₃ ξ⁽³⁾ + k₂ ξ̈ + k₁ ξ̇ + k₀ ξ = 0` with distinct real poles `p`, from
/// `[ξ, ξ̇, ξ̈, ξ⃛](0)`: `ξ = Σ c_j e^{p_j t}` with `V c = z₀`, `V_kj = p_jᵏ`.
fn linear_response(p: [f64; 4], z0: Vector4<f64>, t: f64) -> f64 {
    let v = Matrix4::from_fn(|k, j| p[j].powi(k as i32));
    let c = v.lu().solve(&z0).expect("distinct poles");
    (0..4).map(|j| c[j] * (p[j] * t).exp()).sum()
}

#[test]
fn with_exact_model_the_output_errors_follow_the_designed_linear_dynamics() {
    // The paper's system on the patrolling platform, the paper's case-a initial errors
    // (0.5 m, 10°, 5°), controller and physics at 1 kHz.
    let platform: Arc<dyn PlatformMotion> = Arc::new(RectanglePatrol::paper());
    let vehicle = Multirotor::new(params::tognon_tether()).unwrap();
    let plant = TetheredVehicle::new(vehicle, TetherParams::paper(), platform.clone()).unwrap();
    let model = plant.model(hitch_core::GRAVITY);
    let gains = TetherGains::paper();
    let mut ctl = TetherDfl::new(model, gains).unwrap();
    let r0 = reference(0.0);
    let q0 = r0.q[0] - Vector3::new(0.5, 10f64.to_radians(), 5f64.to_radians());
    let mut x = plant.holding_state(q0, 0.2, hitch_core::GRAVITY);
    let env = Environment::default();
    let h = 1e-3;
    let n = 12_000;
    let mut z0: Option<([Vector4<f64>; 3], [f64; 2])> = None;
    let (mut worst, mut scale) = ([0.0f64; 4], [0.0f64; 4]);
    for k in 0..n {
        let t = k as f64 * h;
        let r = reference(t);
        let c = LinkCoordinates { q: x.q, q_dot: x.q_dot };
        let body = plant.vehicle(&x);
        let u = ctl.control(t, &body, &c, &platform.state(t), &r);
        assert!(ctl.fault().is_none(), "fault at t = {t}: {:?}", ctl.fault());
        let s = *ctl.last_step().unwrap();
        let zq = std::array::from_fn(|i| Vector4::new(s.xi[0][i], s.xi[1][i], s.xi[2][i], s.xi[3][i]));
        let z = *z0.get_or_insert((zq, s.xi_yaw));
        // The true errors against the linear prediction from the first update's errors.
        for i in 0..3 {
            let pred = linear_response(gains.poles_q, z.0[i], t);
            let e = r.q[0][i] - x.q[i];
            worst[i] = worst[i].max((e - pred).abs());
            scale[i] = scale[i].max(z.0[i][0].abs());
        }
        let (p1, p2) = (gains.poles_yaw[0], gains.poles_yaw[1]);
        let (e0, e1) = (z.1[0], z.1[1]);
        let c2 = (e1 - p1 * e0) / (p2 - p1);
        let pred = (e0 - c2) * (p1 * t).exp() + c2 * (p2 * t).exp();
        let yaw_err = r.yaw[0] - body.yaw();
        worst[3] = worst[3].max((yaw_err - pred).abs());
        scale[3] = scale[3].max(e0.abs());
        let a = Actuation::ThrustTorque(u);
        x = rk4_step(t, &x, h, |tt, s| plant.derivative(tt, s, &a, &env));
    }
    println!(
        "largest deviation from the linear error dynamics over 12 s: {worst:?} (initial errors {scale:?})"
    );
    // The zero-order hold of the command over each 1 ms period (the extension's thrust ramps,
    // the command holds) is the only departure from the ideal loop: first order in the period
    // (measured 1.1e-4 m, 6.4e-5 rad, 4.6e-5 rad and 5.6e-6 rad at 1 ms; half as much at
    // 0.5 ms), at most 0.04 % of the initial error. A bound of 0.5 %.
    for i in 0..4 {
        assert!(worst[i] < 5e-3 * scale[i], "output {i}: {:e} of {:e}", worst[i], scale[i]);
    }
    // And the errors have decayed: after 12 s the slowest mode (−0.5 s⁻¹, e⁻⁶ = 0.25 %, times a
    // coefficient that the initial ξ̈, ξ⃛ make several times ξ(0)) leaves 1.6 %, 1.8 % and 3.1 %
    // of the initial errors.
    let r = reference(n as f64 * h);
    let e = r.q[0] - x.q;
    for i in 0..3 {
        assert!(e[i].abs() < 0.05 * scale[i], "output {i}: {e:?}");
    }
}

#[test]
fn the_flatness_map_reproduces_the_closed_loop_inputs() {
    // Start on the patrol's nominal state (on the patrolling platform) and fly the controller
    // with the exact model: its thrust and torque are the flatness map's nominal inputs, to the
    // first-order effect of the 1 ms command hold.
    use hitch_trajectory::tether::{PatrolTimes, patrol_reference, tether_nominal};
    let platform: Arc<dyn PlatformMotion> = Arc::new(RectanglePatrol::paper());
    let vehicle = Multirotor::new(params::tognon_tether()).unwrap();
    let plant = TetheredVehicle::new(vehicle, TetherParams::paper(), platform.clone()).unwrap();
    let model = plant.model(hitch_core::GRAVITY);
    let traj = patrol_reference(PatrolTimes::paper(), 0.2, Some(platform.clone())).unwrap();
    let mut ctl = TetherDfl::new(model, TetherGains::paper()).unwrap();
    use hitch_core::Trajectory;
    let r0 = traj.eval(0.0);
    let n0 = tether_nominal(&model, &r0, &platform.state(0.0)).unwrap();
    let mut x = plant.state(r0.q[0], r0.q[1], n0.vehicle.q_wb, n0.thrust);
    x.w_b = n0.vehicle.w_b;
    let env = Environment::default();
    let h = 1e-3;
    let (mut dt_max, mut dtau_max, mut t_max, mut tau_max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in 0..50_000 {
        let t = k as f64 * h;
        let r = traj.eval(t);
        let c = LinkCoordinates { q: x.q, q_dot: x.q_dot };
        let u = ctl.control(t, &plant.vehicle(&x), &c, &platform.state(t), &r);
        let n = tether_nominal(&model, &r, &platform.state(t)).unwrap();
        dt_max = dt_max.max((u.thrust - n.thrust).abs());
        dtau_max = dtau_max.max((u.torque_b - n.torque_b).norm());
        t_max = t_max.max(n.thrust);
        tau_max = tau_max.max(n.torque_b.norm());
        let a = Actuation::ThrustTorque(u);
        x = rk4_step(t, &x, h, |tt, s| plant.derivative(tt, s, &a, &env));
    }
    println!(
        "50 s patrol from the nominal state: |T - T_nom| <= {dt_max:.2e} N (T up to {t_max:.2} N), |tau - tau_nom| <= {dtau_max:.2e} N m (up to {tau_max:.3})"
    );
    assert!(dt_max < 1e-3 * t_max, "thrust differs by {dt_max:e} N");
    assert!(dtau_max < 2e-2 * tau_max, "torque differs by {dtau_max:e} N m of {tau_max:e}");
    // And the vehicle is on the reference at the end (it landed on the moving platform).
    let r = traj.eval(50.0);
    assert!((x.q - r.q[0]).norm() < 1e-3, "{:?} vs {:?}", x.q, r.q[0]);
}

#[test]
fn the_vehicle_imu_in_the_loop_through_the_mocap_filter() {
    // The ship-deck hold with the controller on the IMU + motion-capture filter's attitude and
    // rate (default IMU: consumer MEMS at 200 Hz; mocap 1 mm at 100 Hz) instead of the truth.
    let text = hitch_validation::scenarios::shipped("tether_ship_deck")
        .unwrap()
        .replace("[plant]", "[estimator]\ntype = \"mocap_imu\"\n\n[plant]");
    let s = hitch_scenario::Scenario::from_toml(&text).unwrap();
    let opts = hitch_scenario::RunOptions { trace_period: Some(0.1), ..Default::default() };
    let out = s.run(opts).unwrap();
    assert!(matches!(out.termination, hitch_sim::Termination::Completed), "{:?}", out.termination);
    let m = &out.metrics;
    // The controller flew on the estimate, not the truth: their attitudes differ (by the
    // filter's error, a fraction of a degree).
    let att_err = out.trace.iter().map(|r| r.x.q_wb.angle_to(&r.x_hat.q_wb)).fold(0.0, f64::max);
    println!(
        "ship deck on the mocap filter: max attitude estimate error {att_err:.2e} rad, max length error after 10 s {:.4} m",
        m.get("max_l_err_m").unwrap()
    );
    assert!(att_err > 1e-5 && att_err < 0.02, "{att_err}");
    // And it still holds the link to a centimetre, taut.
    assert!(m.get("max_l_err_m").unwrap() < 0.01);
    assert!(m.get("min_link_force_n").unwrap() > 4.0);
}

#[test]
fn a_generic_controller_flies_the_tethered_plant_and_settles_where_the_link_pull_puts_it() {
    // Any controller on any plant: the SE(3) stack (with allocation and rotors) holding a point
    // 2 m out at 60° elevation above a still winch. It knows nothing of the tether, so the link's
    // steady pull −τ̄_W = 5 N acts as a disturbance and its PD settles where k_p e balances it:
    // e = −(f_L*/m) K_p⁻¹ n(p), n the link direction at the settled point (a fixed point).
    use hitch_control::prelude::*;
    use hitch_dynamics::platform::AtRest;
    use hitch_sim::harness::{SimConfig, Simulation};
    use hitch_trajectory::Hover;
    let p = params::generic_1kg();
    let plant = TetheredVehicle::new(
        Multirotor::new(p.clone()).unwrap(),
        TetherParams::paper(),
        Arc::new(AtRest::default()),
    )
    .unwrap();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let alloc =
        Allocator::new(*plant.vehicle_model().layout(), p.min_rotor_thrust(), p.max_rotor_thrust()).unwrap();
    let gains = Se3Gains::medium_quad();
    let stack = Se3Controller::new(model, gains).then(alloc);
    let q = Vector3::new(2.0, 60f64.to_radians(), 0.0);
    let target = hitch_core::tether::link_direction(q.y, q.z) * q.x;
    let x0 = plant.holding_state(q, 0.0, hitch_core::GRAVITY);
    let mut sim = Simulation::builder(plant, stack, Hover { p: target, yaw: 0.0 })
        .config(SimConfig { duration: 15.0, log_period: None, ..SimConfig::default() })
        .build()
        .unwrap();
    let out = sim.run(x0).unwrap();
    assert!(matches!(out.termination, hitch_sim::Termination::Completed), "{:?}", out.termination);
    let xe = out.recorder.positions().last().copied().unwrap();
    let mut pe = target;
    for _ in 0..200 {
        let n = pe.normalize();
        pe = target - (5.0 / p.mass) * n.component_div(&gains.kp);
    }
    println!("SE(3) on the tether: settled at {xe:?}, predicted {pe:?} ({:.2e} m apart)", (xe - pe).norm());
    assert!((xe - pe).norm() < 2e-3, "settled {xe:?}, predicted {pe:?}");
    assert!((xe - target).norm() > 0.3, "the pull must show: {:?}", xe - target);
}

#[test]
fn integral_action_removes_the_static_error_a_model_error_leaves() {
    // Holding the link with the controller's mass 30 % heavy: the paper's eq. 13 turns the
    // model's bias on l̈ into a static length error (k₂/k₀ Δl̈, the module docs of
    // hitch_control::tether_dfl); with the integral pole added (−0.25, ours) the error decays to
    // nothing, at the same poles otherwise.
    let text = |integral: &str| {
        format!(
            "name = \"hold\"\nduration = 80.0\n[rates]\nphysics_dt = 0.001\ncontrol_period = 0.001\n\
             [plant]\nkind = \"tether\"\n[vehicle]\npreset = \"tognon_tether\"\nactuation = \"ideal\"\n\
             [controller]\ntype = \"tether_dfl\"\n{integral}\n\
             [tether]\nwinch_inertia = 0.15\nwinch_radius = 0.2\nsteady_link_force = 5.0\n\
             [tether.reference]\ntype = \"hold\"\nq = [2.0, 60.0, 0.0]\n\
             [tether.model_error]\nmass = 0.3\n[tether.score]\ntransient = 60.0\nfit_window = [3.0, 10.0]\n"
        )
    };
    let late = |integral: &str| {
        let s = hitch_scenario::Scenario::from_toml(&text(integral)).unwrap();
        let out = s.run(hitch_scenario::RunOptions::default()).unwrap();
        assert!(matches!(out.termination, hitch_sim::Termination::Completed), "{:?}", out.termination);
        (out.metrics.get("max_l_err_m").unwrap(), out.metrics.get("max_phi_err_rad").unwrap())
    };
    let (without, phi_without) = late("");
    let (with, phi_with) = late("integral_pole = -0.25");
    println!(
        "length error over 60-80 s: {without:.4} m without integral, {with:.2e} m with; elevation {phi_without:.2e} / {phi_with:.2e} rad"
    );
    assert!(without > 0.05, "{without}");
    assert!(with < 0.02 * without, "{with} vs {without}");
    assert!(phi_with <= phi_without.max(1e-3), "{phi_with} vs {phi_without}");
}

#[test]
fn the_vehicle_error_from_link_coordinates_is_the_recorders_position_error() {
    // Two derivations of how far the vehicle is from its reference: the tether probe's, from
    // the link coordinates (‖l d(φ, δ) − l_r d(φ_r, δ_r)‖, after the 10 s transient), and the
    // harness recorder's, from the vehicle's state and the reference's vehicle position (after
    // 2 s). In case b the largest error comes after 10 s, so the two maxima are one sample.
    let s =
        hitch_scenario::Scenario::from_toml(hitch_validation::scenarios::shipped("tether_case_b").unwrap())
            .unwrap();
    let m = s.run(hitch_scenario::RunOptions::default()).unwrap().metrics;
    let (probe, recorder) = (m.get("max_vehicle_err_m").unwrap(), m.get("max_pos_err_after_2s_m").unwrap());
    assert!(probe > 0.5, "{probe}");
    assert!((probe - recorder).abs() < 1e-9 * recorder, "{probe} vs {recorder}");
    assert!(m.get("rms_vehicle_err_m").unwrap() < probe);
}

#[test]
fn the_log_holds_the_moving_platform_its_frame_and_its_twist() {
    // The ship deck heaves and rolls: its frame in /tf and its pose and twist in /platform,
    // so a replay of the log sees it move. The logged velocity is the logged position's rate.
    let text = hitch_validation::scenarios::shipped("tether_ship_deck")
        .unwrap()
        .replace("duration = 40.0", "duration = 4.0");
    let s = hitch_scenario::Scenario::from_toml(&text).unwrap();
    let path = std::env::temp_dir().join(format!("hitch_platform_{}.mcap", std::process::id()));
    s.run(hitch_scenario::RunOptions { out: Some(path.clone()), ..Default::default() }).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let (mut frames, mut poses) = (0, Vec::new());
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/tf" => {
                use foxglove::Decode;
                let tf = foxglove::messages::FrameTransform::decode(&m.data[..]).unwrap();
                if tf.child_frame_id == "platform" {
                    frames += 1;
                }
            }
            "/platform" => {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                let a = |k: &str| {
                    Vector3::from_iterator(v[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
                };
                poses.push((v["t"].as_f64().unwrap(), a("p_w"), a("v_w")));
            }
            _ => {}
        }
    }
    let _ = std::fs::remove_file(path);
    assert!(poses.len() >= 100 && frames == poses.len(), "{frames} frames, {} poses", poses.len());
    let moved = poses.iter().map(|(_, p, _)| (p - poses[0].1).norm()).fold(0.0, f64::max);
    assert!(moved > 1e-3, "the deck moves: {moved}");
    for w in poses.windows(3) {
        let rate = (w[2].1 - w[0].1) / (w[2].0 - w[0].0);
        assert!((rate - w[1].2).norm() < 1e-3 * (1.0 + w[1].2.norm()), "{rate:?} against {:?}", w[1].2);
    }
}
