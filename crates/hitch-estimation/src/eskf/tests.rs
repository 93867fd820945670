//! Tests of the error-state EKF: Jacobians against finite differences, the blockwise
//! propagation and the Joseph update against dense products, closed forms, gating, latency.

use super::update::spd_inverse;
use super::*;
use hitch_core::{GnssSample, HeadingSample, MocapSample};

fn moving_state() -> Nominal {
    Nominal {
        p: Vector3::new(1.0, -2.0, 3.0),
        v: Vector3::new(0.5, 0.2, -0.1),
        q: UnitQuaternion::from_euler_angles(0.2, -0.3, 1.1),
        b_a: Vector3::new(0.02, -0.01, 0.03),
        b_g: Vector3::new(0.001, 0.002, -0.003),
    }
}

/// Two IMU samples 10 ms apart of a vehicle turning and accelerating (the samples differ,
/// so every term of the interval's average is exercised).
fn two_samples() -> (ImuSample, ImuSample) {
    let s0 =
        ImuSample { t: 1.0, gyro_b: Vector3::new(0.4, -0.7, 1.2), accel_b: Vector3::new(0.3, -0.2, 9.9) };
    let s1 =
        ImuSample { t: 1.01, gyro_b: Vector3::new(0.5, -0.6, 1.3), accel_b: Vector3::new(0.8, 0.1, 10.4) };
    (s0, s1)
}

#[test]
fn transition_matches_finite_differences_of_the_nominal_map() {
    let x = moving_state();
    let (s0, s1) = two_samples();
    let g = GRAVITY;
    let phi = Eskf::transition_matrix(&x, &s0, &s1);
    let y0 = Eskf::propagate_nominal(&x, &s0, &s1, g);
    let eps = 1e-6;
    for j in 0..15 {
        let mut d = SVector::<f64, 15>::zeros();
        d[j] = eps;
        let yp = Eskf::propagate_nominal(&x.plus(&d), &s0, &s1, g);
        d[j] = -eps;
        let ym = Eskf::propagate_nominal(&x.plus(&d), &s0, &s1, g);
        let col = (Nominal::minus(&yp, &y0) - Nominal::minus(&ym, &y0)) / (2.0 * eps);
        for i in 0..15 {
            assert!((col[i] - phi[(i, j)]).abs() < 1e-8, "Φ[{i},{j}] {} vs fd {}", phi[(i, j)], col[i]);
        }
    }
}

#[test]
fn blockwise_propagation_equals_the_dense_product() {
    let x = moving_state();
    let (s0, s1) = two_samples();
    let tr = Eskf::transition(&x, &s0, &s1);
    let a = Cov15::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.01 + if i == j { 1.0 } else { 0.0 });
    let p = a * a.transpose();
    let phi = tr.dense();
    let dense = phi * p * phi.transpose();
    let mut q = p;
    tr.propagate(&mut q);
    assert!((q - dense).norm() < 1e-12 * dense.norm());
}

#[test]
fn measurement_jacobians_match_finite_differences() {
    let x = moving_state();
    let eps = 1e-6;
    // Heading.
    let hj = Eskf::heading_jacobian(&x.q);
    let yaw = |q: &UnitQuaternion<f64>| {
        let r = q.to_rotation_matrix().into_inner();
        r[(1, 0)].atan2(r[(0, 0)])
    };
    for k in 0..3 {
        let mut d = Vector3::zeros();
        d[k] = eps;
        let fd = (yaw(&so3::compose(&x.q, &d)) - yaw(&so3::compose(&x.q, &-d))) / (2.0 * eps);
        assert!((fd - hj[k]).abs() < 1e-8, "heading {k}: {fd} vs {}", hj[k]);
    }
    // GNSS with a lever arm: h(x) = [p + R l, v + R (ω̃ × l)], ω̃ = ω_m − b_g.
    let prm = EskfParams { gnss_lever_arm_b: Vector3::new(0.1, -0.05, 0.2), ..Default::default() };
    let w_m = Vector3::new(0.3, -0.4, 0.8);
    let h_of = |x: &Nominal| {
        let l = prm.gnss_lever_arm_b;
        let p = x.p + x.q * l;
        let v = x.v + x.q * (w_m - x.b_g).cross(&l);
        SVector::<f64, 6>::from_iterator(p.iter().chain(v.iter()).copied())
    };
    let mut f =
        Eskf::new(prm, &RigidBodyState { p_w: x.p, v_w: x.v, q_wb: x.q, w_b: Vector3::zeros() }).unwrap();
    f.x = x;
    f.last_imu = Some(ImuSample { t: 0.0, gyro_b: w_m, accel_b: Vector3::zeros() });
    // The filter's own model and Jacobian (what its update uses), against h and its
    // central differences.
    let (z_hat, h) = f.gnss_model();
    assert!((z_hat - h_of(&x)).norm() < 1e-14);
    for j in 0..15 {
        let mut d = SVector::<f64, 15>::zeros();
        d[j] = eps;
        let col = (h_of(&x.plus(&d)) - h_of(&x.plus(&-d))) / (2.0 * eps);
        for i in 0..6 {
            assert!((col[i] - h[(i, j)]).abs() < 1e-8, "H[{i},{j}] {} vs fd {}", h[(i, j)], col[i]);
        }
    }
}

/// A static vehicle: IMU reads gravity (with the given biases), GNSS at 5 Hz.
fn static_run(f: &mut Eskf, seconds: f64, gnss: impl Fn(f64) -> Option<Vector3<f64>>) {
    let n = (seconds / 0.005).round() as usize;
    let t0 = f.time().unwrap_or(0.0);
    for k in 0..=n {
        let t = t0 + k as f64 * 0.005;
        f.predict(&ImuSample { t, gyro_b: Vector3::zeros(), accel_b: Vector3::new(0.0, 0.0, GRAVITY) });
        if k % 40 == 0
            && let Some(p) = gnss(t)
        {
            f.correct(&Measurement::Gnss(GnssSample {
                t,
                p_w: p,
                v_w: Some(Vector3::zeros()),
                std_p_w: None,
                std_v: None,
            }));
        }
    }
}

#[test]
fn gate_rejects_a_planted_outlier_and_counts_it() {
    let x0 = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 2.0));
    let mut f = Eskf::new(EskfParams::default(), &x0).unwrap();
    static_run(&mut f, 5.0, |_| Some(x0.p_w));
    let before = f.nominal().p;
    f.correct(&Measurement::Gnss(GnssSample {
        t: f.time().unwrap(),
        p_w: x0.p_w + Vector3::new(10.0, 0.0, 0.0),
        v_w: Some(Vector3::zeros()),
        std_p_w: None,
        std_v: None,
    }));
    assert_eq!(f.counters().gnss_rejected, 1);
    assert_eq!(f.nominal().p, before);
    assert!(matches!(f.health(), Health::Degraded(_)));
    static_run(&mut f, 0.5, |_| Some(x0.p_w));
    assert_eq!(f.health(), Health::Ok);
    assert_eq!(f.counters().gnss_rejected, 1);
}

#[test]
fn spd_inverse_matches_the_general_inverse_and_rejects_indefinite() {
    let a = SMatrix::<f64, 6, 6>::from_fn(|i, j| {
        ((i * 5 + j * 2) % 7) as f64 * 0.1 + if i == j { 0.5 } else { 0.0 }
    });
    let s = a * a.transpose();
    let inv = spd_inverse(&s).unwrap();
    assert!((inv - s.try_inverse().unwrap()).norm() < 1e-10 * inv.norm());
    assert!((inv * s - SMatrix::<f64, 6, 6>::identity()).norm() < 1e-10);
    let mut bad = s;
    bad[(3, 3)] = -1.0;
    assert!(spd_inverse(&bad).is_none());
    assert!(spd_inverse(&SMatrix::<f64, 1, 1>::new(f64::NAN)).is_none());
}

#[test]
fn the_update_equals_the_factored_joseph_form() {
    // A dense SPD covariance and a GNSS model with a lever arm (H has p, v, θ and b_g blocks).
    let prm = EskfParams {
        gnss_lever_arm_b: Vector3::new(0.1, -0.05, 0.2),
        gate_probability: None,
        ..Default::default()
    };
    let mut f = Eskf::new(prm, &RigidBodyState::at_rest(Vector3::zeros())).unwrap();
    f.x = moving_state();
    f.last_imu = Some(ImuSample { t: 0.0, gyro_b: Vector3::new(0.3, -0.4, 0.8), accel_b: Vector3::zeros() });
    let a = Cov15::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.01 + if i == j { 0.2 } else { 0.0 });
    f.p = a * a.transpose();
    let (_, h) = f.gnss_model();
    let rdiag = SVector::<f64, 6>::from_column_slice(&[4e-4, 4e-4, 9e-4, 2.5e-3, 2.5e-3, 2.5e-3]);
    let r = SVector::<f64, 6>::from_column_slice(&[0.01, -0.02, 0.03, 0.01, 0.0, -0.01]);
    let p0 = f.p;
    let rm = SMatrix::<f64, 6, 6>::from_diagonal(&rdiag);
    let s = h * p0 * h.transpose() + rm;
    let k = p0 * h.transpose() * s.try_inverse().unwrap();
    let l = Cov15::identity() - k * h;
    let joseph = l * p0 * l.transpose() + k * rm * k.transpose();
    assert!(f.update(&r, &h, &rdiag));
    assert!((f.p - joseph).norm() < 1e-12 * joseph.norm(), "{:e}", (f.p - joseph).norm());
    assert_eq!(f.p, f.p.transpose());
}

#[test]
fn the_gnss_update_by_blocks_equals_the_dense_update() {
    // The GNSS fusion hands the update H by its blocks; with a lever arm (p, v, θ, b_g blocks),
    // with and without the velocity rows, it must give the dense update's result exactly.
    for with_velocity in [true, false] {
        let prm = EskfParams {
            gnss_lever_arm_b: Vector3::new(0.1, -0.05, 0.2),
            gate_probability: None,
            ..Default::default()
        };
        let mut f = Eskf::new(prm, &RigidBodyState::at_rest(Vector3::zeros())).unwrap();
        f.x = moving_state();
        f.last_imu =
            Some(ImuSample { t: 0.0, gyro_b: Vector3::new(0.3, -0.4, 0.8), accel_b: Vector3::zeros() });
        let a = Cov15::from_fn(|i, j| ((i * 5 + j * 2) % 13) as f64 * 0.01 + if i == j { 0.3 } else { 0.0 });
        f.p = a * a.transpose();
        let mut dense = f.clone();
        let (z, h) = f.gnss_model();
        let r = SVector::<f64, 6>::from_column_slice(&[0.01, -0.02, 0.03, 0.01, 0.0, -0.01]);
        let fix = GnssSample {
            t: 0.0,
            p_w: z.fixed_rows::<3>(0) + r.fixed_rows::<3>(0),
            v_w: with_velocity.then(|| z.fixed_rows::<3>(3) + r.fixed_rows::<3>(3)),
            std_p_w: Some(Vector3::new(0.02, 0.02, 0.03)),
            std_v: Some(0.05),
        };
        assert!(f.fuse(&Measurement::Gnss(fix)));
        if with_velocity {
            let rdiag = SVector::<f64, 6>::from_column_slice(&[4e-4, 4e-4, 9e-4, 2.5e-3, 2.5e-3, 2.5e-3]);
            assert!(dense.update(&r, &h, &rdiag));
        } else {
            let h3 = h.fixed_rows::<3>(0).into_owned();
            let r3 = r.fixed_rows::<3>(0).into_owned();
            assert!(dense.update(&r3, &h3, &Vector3::new(4e-4, 4e-4, 9e-4)));
        }
        assert!((f.p - dense.p).norm() < 1e-15 * dense.p.norm(), "{:e}", (f.p - dense.p).norm());
        assert!((f.x.p - dense.x.p).norm() < 1e-15 && (f.x.b_g - dense.x.b_g).norm() < 1e-15);
    }
}

#[test]
fn dead_reckoning_of_a_turning_vehicle_matches_the_closed_form() {
    // Yawing at ω with a constant body-frame specific force (a, 0, g): the world-frame
    // acceleration a·(cos ωt, sin ωt, 0) integrates to v = (a/ω)(sin ωt, 1 − cos ωt, 0),
    // p = (a/ω²)(1 − cos ωt, ωt − sin ωt, 0). Noise-free samples at 200 Hz for 2 s.
    let (w, a, h) = (1.5, 2.0, 0.005);
    let params = EskfParams { gate_probability: None, ..EskfParams::default() };
    let mut f = Eskf::new(params, &RigidBodyState::at_rest(Vector3::zeros())).unwrap();
    let sample = |k: u32| ImuSample {
        t: k as f64 * h,
        gyro_b: Vector3::new(0.0, 0.0, w),
        accel_b: Vector3::new(a, 0.0, params.gravity),
    };
    for k in 0..=400 {
        f.predict(&sample(k));
    }
    let t = 2.0;
    let v = Vector3::new((w * t).sin(), 1.0 - (w * t).cos(), 0.0) * (a / w);
    let p = Vector3::new(1.0 - (w * t).cos(), w * t - (w * t).sin(), 0.0) * (a / (w * w));
    let x = f.nominal();
    // Second order in h: the errors are O(h²) (1.2e-5 m/s and 2.0e-5 m here); holding the
    // start-of-interval attitude would leave ½ ω h a t ≈ 1.5e-2 m/s in velocity.
    assert!((x.v - v).norm() < 3e-5, "velocity error {:e}", (x.v - v).norm());
    assert!((x.p - p).norm() < 4e-5, "position error {:e}", (x.p - p).norm());
    assert!((x.q.angle() - w * t).abs() < 1e-12);
}

#[test]
fn a_late_fix_is_fused_at_its_capture_time() {
    // Two filters see the same IMU data and the same fixes (5 Hz); one fuses each fix when
    // it is taken, the other receives it 100 ms later. Fusing at the capture time and
    // re-propagating with the stored IMU samples gives the same state and covariance.
    let truth_p = |t: f64| Vector3::new(0.3 * t * t, -0.1 * t, 2.0);
    let acc = Vector3::new(0.6, 0.0, GRAVITY);
    let x0 = RigidBodyState::at_rest(truth_p(0.0));
    let mut on_time = Eskf::new(EskfParams::default(), &x0).unwrap();
    let mut late = on_time.clone();
    let mut queue: VecDeque<(f64, Measurement)> = VecDeque::new();
    let t_end = 3.0;
    for k in 0..=600 {
        let t = k as f64 * 0.005;
        let imu = ImuSample { t, gyro_b: Vector3::new(0.0, 0.0, 0.02), accel_b: acc };
        on_time.predict(&imu);
        late.predict(&imu);
        if k % 40 == 0 {
            let m = Measurement::Gnss(GnssSample {
                t,
                p_w: truth_p(t) + Vector3::new(0.01, -0.02, 0.005) * (k as f64).sin(),
                v_w: Some(Vector3::new(0.6 * t, -0.1, 0.0)),
                std_p_w: None,
                std_v: None,
            });
            // Only the fixes the late filter will have received by the end.
            if t + 0.1 <= t_end + 1e-12 {
                on_time.correct(&m);
            }
            queue.push_back((t + 0.1, m));
        }
        while queue.front().is_some_and(|(a, _)| *a <= t + 1e-12) {
            let (_, m) = queue.pop_front().unwrap();
            late.correct(&m);
        }
    }
    assert_eq!(late.counters().late_fused, 15, "{:?}", late.counters());
    assert_eq!(late.counters().gnss_fused, on_time.counters().gnss_fused);
    let d = Nominal::minus(late.nominal(), on_time.nominal()).norm();
    let dp = (late.covariance15() - on_time.covariance15()).norm() / on_time.covariance15().norm();
    assert!(d < 1e-12 && dp < 1e-12, "state {d}, covariance {dp}");
}

#[test]
fn mocap_and_heading_updates_correct_attitude_and_biases() {
    // Gyro bias 0.01 rad/s on z, accel bias 0.05 on x: mocap at 50 Hz estimates both.
    let x0 = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
    let mut f = Eskf::new(EskfParams::default(), &x0).unwrap();
    let bg = Vector3::new(0.0, 0.0, 0.01);
    let ba = Vector3::new(0.05, 0.0, 0.0);
    for k in 0..=6000 {
        let t = k as f64 * 0.005;
        f.predict(&ImuSample { t, gyro_b: bg, accel_b: Vector3::new(0.0, 0.0, GRAVITY) + ba });
        if k % 4 == 0 {
            f.correct(&Measurement::Mocap(MocapSample { t, p_w: x0.p_w, q_wb: x0.q_wb }));
        }
        if k % 20 == 0 {
            f.correct(&Measurement::Heading(HeadingSample { t, yaw: 0.0 }));
        }
    }
    let n = f.nominal();
    assert!((n.b_g - bg).norm() < 1e-3, "b_g {:?}", n.b_g);
    assert!((n.b_a - ba).norm() < 5e-3, "b_a {:?}", n.b_a);
    assert!(f.counters().heading_fused > 0 && f.counters().mocap_rejected == 0);
    // Covariance symmetric and positive definite.
    let p = f.covariance15();
    assert!((p - p.transpose()).norm() == 0.0 && p.cholesky().is_some());
}

#[test]
fn bad_parameters_name_the_field() {
    let p = EskfParams { accel_noise_density: -1.0, ..Default::default() };
    let e = Eskf::new(p, &RigidBodyState::default()).unwrap_err().to_string();
    assert!(e.contains("accel_noise_density") && e.contains("-1"), "{e}");
    let p = EskfParams { gate_probability: Some(1.5), ..Default::default() };
    assert!(Eskf::new(p, &RigidBodyState::default()).unwrap_err().to_string().contains("gate_probability"));
}
