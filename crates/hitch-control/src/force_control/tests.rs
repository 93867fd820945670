use super::*;
use crate::model::VehicleModel;
use approx::assert_relative_eq;
use cascade::euler;
use nalgebra::UnitQuaternion;

fn model() -> VehicleModel {
    VehicleModel::new(1.05, Vector3::new(0.025, 0.025, 0.03)).unwrap()
}

fn cascade() -> PositionCascade {
    PositionCascade::new(model(), CascadeGains::for_inertia(&Vector3::new(0.025, 0.025, 0.03))).unwrap()
}

fn params() -> ForceControlParams {
    ForceControlParams {
        k_position: Matrix3::identity(),
        k_force: Matrix3::identity() * 20.0,
        kpf: Vector3::new(0.05, 0.05, 0.05),
        kif: Vector3::new(0.2, 0.2, 0.2),
        integral_limit: 2.0,
        epsilon: 0.2,
        zero_band: 0.02,
        friction: FrictionLimits::uniform_disk(0.8, 0.02),
        d: Vector3::new(0.5, 0.0, 0.2),
        max_force: 8.0,
        release_anchor: ReleaseAnchor::Tip,
        release_integral: ReleaseIntegral::Drain,
    }
}

/// A deterministic stream in [−1, 1) (a 64-bit LCG).
fn stream(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

#[test]
fn the_switch_does_not_chatter_on_a_noisy_force_near_zero() {
    // ±0.15 N of sensor noise around zero (clipped at zero: the plate cannot pull), ε = 0.2 N.
    let mut r = stream(3);
    let noise = |r: &mut dyn FnMut() -> f64| (0.15 * r()).max(0.0);
    let mut sw = ContactSwitch::new(0.2, 0.02).unwrap();
    // Free flight: the noise never closes the switch.
    for _ in 0..10_000 {
        assert!(!sw.update(noise(&mut r), 0.0));
    }
    // A press: one sample above ε, then a positive force: contact from that sample on.
    assert!(!sw.update(0.5, 1.0));
    assert!(sw.update(0.6, 1.0));
    // In contact with the force dropping into the noise (even to zero) while the operator does
    // not pull away (f_dn > −ε): it never opens.
    for _ in 0..10_000 {
        assert!(sw.update(noise(&mut r), 0.1 * r()), "opened while the operator did not pull away");
    }
    // The release: zero force while the operator pulls away opens it, and the noise that
    // follows does not close it again.
    assert!(!sw.update(0.0, -0.5));
    for _ in 0..10_000 {
        assert!(!sw.update(noise(&mut r), -0.5 + 0.1 * r()));
    }
}

#[test]
fn the_cascade_holds_hover_and_its_tilt_command_is_the_flatness_tilt_at_its_fixed_point() {
    let mut c = cascade();
    let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
    let out = c.update(0.0, &x, &(), &FlatReference::hover(x.p_w, 0.0));
    assert_relative_eq!(out.thrust, 1.05 * hitch_core::GRAVITY, epsilon = 1e-12);
    assert_relative_eq!(out.torque_b, Vector3::zeros(), epsilon = 1e-12);
    // Asked for 3 m/s² forward (as feedforward) while already pitched at atan(3/g), heading
    // 40°: the thrust carries the weight through the tilt and the command keeps the tilt.
    let (a, yaw) = (3.0, 0.7);
    let pitch = (a / hitch_core::GRAVITY).atan();
    let mut x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
    x.q_wb = UnitQuaternion::from_euler_angles(0.0, pitch, yaw);
    let r = FlatReference {
        p: x.p_w,
        a: Vector3::new(a * yaw.cos(), a * yaw.sin(), 0.0),
        yaw,
        ..FlatReference::default()
    };
    let mut c = cascade();
    let out = c.update(0.0, &x, &(), &r);
    let (phi_d, theta_d) = c.tilt_command();
    assert_relative_eq!(theta_d, pitch, epsilon = 1e-12);
    assert_relative_eq!(phi_d, 0.0, epsilon = 1e-12);
    assert_relative_eq!(out.thrust, 1.05 * (a * a + hitch_core::GRAVITY.powi(2)).sqrt(), epsilon = 1e-9);
    assert_relative_eq!(out.torque_b, Vector3::zeros(), epsilon = 1e-9);
}

#[test]
fn the_attitude_pid_is_a_generalised_force_in_the_euler_angles() {
    // u_η = Eᵀ τ: the torque's power on the body rate equals u_η's on the Euler rates.
    let mut c = cascade();
    let mut x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
    x.q_wb = UnitQuaternion::from_euler_angles(0.2, -0.15, 0.4);
    x.w_b = Vector3::new(0.3, -0.2, 0.5);
    let out = c.update(0.0, &x, &(), &FlatReference::hover(x.p_w, 0.0));
    let (eta, eta_dot, e) = euler(&x);
    assert_relative_eq!(e * eta_dot, x.w_b, epsilon = 1e-12);
    let (phi_d, theta_d) = c.tilt_command();
    let g = &c.gains;
    let err = Vector3::new(eta.x - phi_d, eta.y - theta_d, eta.z);
    let u_eta = -g.att_kd.component_mul(&eta_dot) - g.att_kp.component_mul(&err);
    assert_relative_eq!(e.transpose() * out.torque_b, u_eta, epsilon = 1e-12);
    assert_relative_eq!(out.torque_b.dot(&x.w_b), u_eta.dot(&eta_dot), epsilon = 1e-12);
}

fn sampled(m: ContactMeasurement) -> Option<Sampled<ContactMeasurement>> {
    Some(Sampled { t: 0.0, value: m })
}

fn in_contact(f: Vector3<f64>) -> ContactMeasurement {
    // The wall ahead (n = +x): C = {o = z, t = −y, n = x} for the arm [0.5, 0, 0.2].
    let frame = hitch_core::contact::contact_frame(&Vector3::x(), &Vector3::new(0.5, 0.0, 0.2));
    ContactMeasurement {
        in_contact: true,
        force_c: f,
        torque_c: Vector3::zeros(),
        frame,
        point_w: Vector3::zeros(),
    }
}

#[test]
fn free_flight_integrates_the_master_and_contact_moves_the_command_the_right_way() {
    let mut c = ParallelForceControl::new(cascade(), params()).unwrap();
    let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
    let free = ContactMeasurement::default();
    let cmd = MasterCommand { x_m: Vector3::new(0.1, 0.0, 0.0), yaw: 0.0, goal_w: None };
    for k in 0..=100 {
        c.update(k as f64 * 0.01, &x, &sampled(free), &cmd);
    }
    // Eq. (8): 1 s at 0.1 m/s from the tip's start.
    assert_relative_eq!(c.state().p_p, Vector3::new(0.6, 0.0, 1.2), epsilon = 1e-12);
    assert!(!c.state().in_contact);
    // In contact the master asks for 2 N along n (world x) and 0.5 N along t (world −y); the
    // plate measures less.
    let cmd = MasterCommand { x_m: Vector3::new(0.1, -0.025, 0.0), yaw: 0.0, goal_w: None };
    let weak = in_contact(Vector3::new(0.0, 0.0, 0.5));
    c.update(1.01, &x, &sampled(weak), &cmd);
    c.update(1.02, &x, &sampled(weak), &cmd);
    let s = *c.state();
    assert!(s.in_contact);
    assert_relative_eq!(s.force_cmd, Vector3::new(0.0, 0.5, 2.0), epsilon = 1e-12);
    // n: the command moves into the surface; t: the yaw turns the tip along +t.
    assert!(s.p_f.dot(&Vector3::x()) > 0.0, "p_f {:?}", s.p_f);
    let frame = weak.frame;
    let tip_shift = Vector3::z().cross(&Vector3::new(0.5, 0.0, 0.2)) * s.yaw_f;
    assert!(tip_shift.dot(&frame.column(1)) > 0.0, "yaw_f {} moves the tip against t", s.yaw_f);
    // Eq. (6): p_d = p_p + p_f − R d.
    assert_relative_eq!(s.p_d, s.p_p + s.p_f - Vector3::new(0.5, 0.0, 0.2), epsilon = 1e-12);
}

#[test]
fn at_a_release_the_integral_drains_or_keeps_moving_the_command_as_eq_12_reads() {
    let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
    let press = MasterCommand { x_m: Vector3::new(0.1, 0.0, 0.0), yaw: 0.0, goal_w: None };
    let pull = MasterCommand { x_m: Vector3::new(-0.1, 0.0, 0.0), yaw: 0.0, goal_w: None };
    let weak = in_contact(Vector3::new(0.0, 0.0, 0.5));
    let free = ContactMeasurement { frame: weak.frame, ..ContactMeasurement::default() };
    for keep in [false, true] {
        let release_integral = if keep { ReleaseIntegral::Keep } else { ReleaseIntegral::Drain };
        let mut c = ParallelForceControl::new(cascade(), ForceControlParams { release_integral, ..params() })
            .unwrap();
        // One second pressing 2 N against a plate that measures 0.5 N: the integral builds.
        for k in 0..=100 {
            c.update(k as f64 * 0.01, &x, &sampled(weak), &press);
        }
        let pressed = *c.state();
        assert!(pressed.in_contact);
        // The operator pulls and the force is gone: eq. (7) opens the switch.
        c.update(1.01, &x, &sampled(free), &pull);
        assert!(!c.state().in_contact);
        let kpf = params().kpf;
        let e = pressed.force_err;
        // Without the proportional term, what the integral alone was adding (o and n move the
        // position, eq. 14).
        let integral_part = pressed.p_f - weak.frame * Vector3::new(-kpf.x * e.x, 0.0, -kpf.z * e.z);
        assert!(integral_part.norm() > 0.05, "the integral holds {integral_part:?}");
        for k in 2..=50 {
            c.update(1.0 + k as f64 * 0.01, &x, &sampled(free), &pull);
            let s = *c.state();
            let expected = if keep { integral_part } else { Vector3::zeros() };
            assert_relative_eq!(s.p_f, expected, epsilon = 1e-12);
            assert_relative_eq!(s.p_d, s.p_p + s.p_f - Vector3::new(0.5, 0.0, 0.2), epsilon = 1e-12);
        }
    }
}

#[test]
fn commands_outside_the_cone_are_projected_and_the_norm_is_kept() {
    let mut c = ParallelForceControl::new(cascade(), params()).unwrap();
    let x = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
    // 2 N along n (world x) and 2.5 N along o (world z): past μ_s = 0.8.
    let cmd = MasterCommand { x_m: Vector3::new(0.1, 0.0, 0.125), yaw: 0.0, goal_w: None };
    let m = in_contact(Vector3::new(0.0, 0.0, 1.0));
    c.update(0.0, &x, &sampled(m), &cmd);
    c.update(0.01, &x, &sampled(m), &cmd);
    let s = *c.state();
    assert!(s.projected);
    assert_relative_eq!(s.force_cmd.norm(), s.force_cmd_raw.norm(), epsilon = 1e-12);
    assert!(params().friction.holds(&s.force_cmd, &Vector3::zeros(), 1e-12));
}

#[test]
fn the_stability_conditions_flag_an_integral_gain_past_the_routh_hurwitz_bound() {
    let tool = ToolModel { stiffness: Vector3::new(500.0, 500.0, 200.0) };
    let n = Vector3::x();
    let c = ParallelForceControl::new(cascade(), params()).unwrap();
    for ch in c.stability_checks(&tool, &n) {
        assert!(ch.holds(), "{ch:?}");
    }
    // Eq. (34) on n: k_if < k_D (k_pf + 1/k_P + 1/k_tn) / m. Just past it, the check fails.
    let (m, g) = (1.05, CascadeGains::for_inertia(&Vector3::new(0.025, 0.025, 0.03)));
    let bound = m * g.kd.x * (0.05 + 1.0 / (m * g.kp.x) + 1.0 / 200.0) / m;
    let mut p = params();
    p.kif.z = bound * 1.01;
    let c = ParallelForceControl::new(cascade(), p).unwrap();
    let ch = c.stability_checks(&tool, &n);
    assert!(!ch[0].holds() && ch[1].holds() && ch[2].holds(), "{ch:?}");
    p.kif.z = bound * 0.99;
    let c = ParallelForceControl::new(cascade(), p).unwrap();
    assert!(c.stability_checks(&tool, &n)[0].holds());
    // Eq. (41) as printed.
    let ok = master_stability(50.0, 5.0, 1.0, 0.1, 0.1, 0.2);
    assert!(ok.holds(), "{ok:?}");
}
