use super::*;
use approx::assert_relative_eq;

fn controller(d: Distribution) -> CooperativeController {
    CooperativeController::new(
        CooperativeModel::rotortm_triangle(),
        PayloadGains::rotortm_triangle(),
        CableGains::rotortm_snapdragonfly(),
        d,
    )
    .unwrap()
}

/// The wrench `[RᵀF; M]` the forces `mu` make on the payload.
fn wrench(
    c: &CooperativeController,
    rot: &Matrix3<f64>,
    mu: &[Vector3<f64>],
) -> (Vector3<f64>, Vector3<f64>) {
    let mut f = Vector3::zeros();
    let mut m = Vector3::zeros();
    for (k, mu) in c.model().cables.iter().zip(mu) {
        let nu = rot.transpose() * mu;
        f += nu;
        m += k.attach.cross(&nu);
    }
    (rot * f, m)
}

#[test]
fn the_least_norm_split_makes_the_wrench_and_is_orthogonal_to_the_internal_forces() {
    let c = controller(Distribution::PseudoInverse);
    let rot = so3::exp_matrix(&Vector3::new(0.1, -0.2, 0.3));
    let (f, m) = (Vector3::new(0.3, -0.2, 2.9), Vector3::new(0.01, -0.02, 0.005));
    let mu = c.distribute(&rot, &f, &m).unwrap();
    let (f2, m2) = wrench(&c, &rot, &mu);
    assert_relative_eq!(f2, f, epsilon = 1e-12);
    assert_relative_eq!(m2, m, epsilon = 1e-12);
    // Least norm: adding any internal force (one that makes no wrench: the null space of P)
    // only lengthens the split. Two opposite pulls along the line between attachments 0 and 1.
    let d = (c.model().cables[1].attach - c.model().cables[0].attach).normalize();
    let norm = |mu: &[Vector3<f64>]| mu.iter().map(|v| v.norm_squared()).sum::<f64>();
    for s in [-0.3, 0.1, 0.5] {
        let mut other = mu.clone();
        other[0] += rot * (-d * s);
        other[1] += rot * (d * s);
        let (f3, m3) = wrench(&c, &rot, &other);
        assert_relative_eq!(f3, f, epsilon = 1e-12);
        assert_relative_eq!(m3, m, epsilon = 1e-12);
        assert!(norm(&other) > norm(&mu));
    }
}

#[cfg(feature = "cooperative")]
#[test]
fn the_bounded_split_is_the_least_norm_one_when_the_bounds_do_not_bind_and_keeps_them_when_they_do() {
    let loose = TensionBounds { t_min: 0.05, t_max: 10.0, max_angle: 1.2 };
    let (pinv, qp) = (controller(Distribution::PseudoInverse), controller(Distribution::Bounded(loose)));
    let rot = so3::exp_matrix(&Vector3::new(0.05, 0.02, -0.4));
    let (f, m) = (Vector3::new(0.2, 0.1, 2.8), Vector3::new(0.005, -0.01, 0.0));
    let a = pinv.distribute(&rot, &f, &m).unwrap();
    let b = qp.distribute(&rot, &f, &m).unwrap();
    for (a, b) in a.iter().zip(&b) {
        assert_relative_eq!(a, b, epsilon = 1e-6);
    }
    // A wrench whose split pulls one cable down (a large moment about x). Three cables held at
    // one height leave no choice in their vertical pulls (the wrench fixes them), so no split
    // makes this wrench with taut cables: the pseudo-inverse clips the pull to zero (a slack
    // cable) and makes another wrench; the bounded split keeps every cable taut and within its
    // bounds, makes the force and comes as close to the moment as the bounds let.
    let tight = TensionBounds { t_min: 0.2, t_max: 2.5, max_angle: 0.6 };
    let qp = controller(Distribution::Bounded(tight));
    let rot = Matrix3::identity();
    let (f, m) = (Vector3::new(0.0, 0.0, 2.7), Vector3::new(0.6, 0.0, 0.0));
    let raw = &pinv.p_pinv * DVector::from_column_slice(&[f.x, f.y, f.z, m.x, m.y, m.z]);
    assert!((0..3).any(|i| raw[3 * i + 2] < 0.0), "the least-norm split should push: {raw}");
    let clipped = pinv.distribute(&rot, &f, &m).unwrap();
    assert!(clipped.iter().any(|v| v.z == 0.0));
    let mu = qp.distribute(&rot, &f, &m).unwrap();
    for v in &mu {
        assert!(v.z >= tight.t_min - 1e-6, "{v}");
        assert!(v.norm() <= tight.t_max + 1e-6, "{v}");
        assert!(v.xy().norm() <= tight.max_angle.tan() * v.z + 1e-6, "{v}");
    }
    let (f2, m2) = wrench(&qp, &rot, &mu);
    assert_relative_eq!(f2, f, epsilon = 1e-4);
    // The moment is what the taut cable 0 (at y = −0.267) leaves: 0.267 (T₂ − T₀) with T₀ at
    // its bound.
    assert_relative_eq!(mu[0].z, tight.t_min, epsilon = 1e-4);
    assert!(m2.x < m.x && m2.x > 0.3, "{m2}");
    // Past what the bounds allow (three cables of at most 0.5 N cannot lift 2.7 N): the bounds
    // hold and the wrench is made as closely as they let.
    let weak = controller(Distribution::Bounded(TensionBounds { t_min: 0.1, t_max: 0.5, max_angle: 0.6 }));
    let mu = weak.distribute(&rot, &f, &Vector3::zeros()).unwrap();
    for v in &mu {
        assert!(v.norm() <= 0.5 + 1e-6, "{v}");
    }
    let (f3, _) = wrench(&weak, &rot, &mu);
    assert_relative_eq!(f3.z, 1.5, epsilon = 1e-4);
}

#[test]
fn hanging_still_each_vehicle_lifts_its_weight_and_its_cable_and_holds_level() {
    let mut c = controller(Distribution::PseudoInverse);
    let payload = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0));
    let cables: Vec<CableObservation> = c
        .model()
        .cables
        .iter()
        .map(|k| CableObservation {
            vehicle: RigidBodyState::at_rest(payload.p_w + k.attach + Vector3::z() * k.length),
            xi: -Vector3::z(),
            w: Vector3::zeros(),
        })
        .collect();
    let u = c.update(0.0, &payload, &cables, &FlatReference::hover(payload.p_w, 0.0));
    let g = ROTORTM_GRAVITY;
    let mu = c.diagnostics().mu.clone();
    for (i, u) in u.iter().enumerate() {
        assert_relative_eq!(u.thrust, 0.25 * g + mu[i].z, epsilon = 1e-12);
        assert_relative_eq!(u.torque_b, Vector3::zeros(), epsilon = 1e-12);
    }
    let total: f64 = mu.iter().map(|m| m.z).sum();
    assert_relative_eq!(total, 0.278 * g, epsilon = 1e-12);
    assert!(c.diagnostics().wrench_residual < 1e-12);
}

#[test]
fn a_bad_model_or_bound_names_the_field() {
    let mut m = CooperativeModel::rotortm_triangle();
    m.cables[1].length = 0.0;
    let e = CooperativeController::new(
        m,
        PayloadGains::rotortm_triangle(),
        CableGains::rotortm_snapdragonfly(),
        Distribution::PseudoInverse,
    )
    .unwrap_err();
    assert_eq!(e.field, "cables[1].length");
    let b = TensionBounds { t_min: 1.0, t_max: 0.5, max_angle: 0.5 };
    let e = CooperativeController::new(
        CooperativeModel::rotortm_triangle(),
        PayloadGains::rotortm_triangle(),
        CableGains::rotortm_snapdragonfly(),
        Distribution::Bounded(b),
    )
    .unwrap_err();
    assert_eq!(e.field, "distribution.t_max");
}

/// A reference from one polynomial per axis, every derivative exact (degree 6: its snap moves).
fn poly_reference(t: f64) -> FlatReference {
    let c = [
        [0.1, 0.4, -0.3, 0.2, -0.05, 0.01, -0.001],
        [-0.2, 0.1, 0.25, -0.1, 0.03, -0.004, 0.0005],
        [1.0, 0.05, 0.1, -0.04, 0.01, -0.002, 0.0002],
    ];
    let d = |k: usize| {
        Vector3::from_fn(|axis, _| {
            (k..7)
                .map(|n| {
                    let f: f64 = ((n - k + 1)..=n).map(|m| m as f64).product();
                    c[axis][n] * f * t.powi((n - k) as i32)
                })
                .sum()
        })
    };
    FlatReference { p: d(0), v: d(1), a: d(2), j: d(3), s: d(4), yaw: 0.4, ..FlatReference::default() }
}

#[test]
fn the_flatness_map_hangs_the_static_tensions_at_a_hover() {
    let c = controller(Distribution::PseudoInverse);
    let r = FlatReference::hover(Vector3::new(0.3, -0.1, 1.0), 0.0);
    let flat = c.flat_cables(&r).unwrap();
    let w = 0.278 * 9.81;
    let t1 = w * 0.1540 / (0.3083 + 0.1540);
    for (k, f) in flat.iter().enumerate() {
        let cable = &c.model().cables[k];
        assert_relative_eq!(f.tension, if k == 1 { t1 } else { (w - t1) / 2.0 }, epsilon = 1e-12);
        assert_relative_eq!(f.xi, -Vector3::z(), epsilon = 1e-12);
        assert_relative_eq!(f.w.norm() + f.w_dot.norm() + f.velocity.norm(), 0.0, epsilon = 1e-12);
        assert_relative_eq!(f.position, r.p + cable.attach + Vector3::z() * cable.length, epsilon = 1e-12);
        // The rotors carry the vehicle and its cable's pull.
        assert_relative_eq!(f.force, Vector3::z() * (0.25 * 9.81 + f.tension), epsilon = 1e-12);
    }
}

#[test]
fn the_flatness_maps_derivatives_agree_with_finite_differences() {
    let c = controller(Distribution::PseudoInverse);
    let h = 1e-5;
    for t in [0.3, 1.7, 3.1] {
        let at = |t: f64| c.flat_cables(&poly_reference(t)).unwrap();
        let (m, f0, p) = (at(t - h), at(t), at(t + h));
        for k in 0..3 {
            let fd = |g: fn(&FlatCable) -> Vector3<f64>| (g(&p[k]) - g(&m[k])) / (2.0 * h);
            assert_relative_eq!(fd(|f| f.xi), f0[k].xi_dot, epsilon = 1e-8);
            assert_relative_eq!(fd(|f| f.w), f0[k].w_dot, epsilon = 1e-8);
            assert_relative_eq!(fd(|f| f.position), f0[k].velocity, epsilon = 1e-8);
            assert_relative_eq!(fd(|f| f.velocity), f0[k].acceleration, epsilon = 1e-8);
            assert_relative_eq!(f0[k].xi.dot(&f0[k].w), 0.0, epsilon = 1e-14);
        }
        // The cables' forces make the payload's wrench: m_L (a + g e₃) and no moment.
        let r = poly_reference(t);
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), r.yaw).into_inner();
        let mu: Vec<Vector3<f64>> = f0.iter().map(|f| f.mu).collect();
        let (f, mm) = wrench(&c, &rot, &mu);
        assert_relative_eq!(f, (r.a + Vector3::z() * 9.81) * 0.278, epsilon = 1e-12);
        assert_relative_eq!(mm, Vector3::zeros(), epsilon = 1e-12);
    }
}

#[test]
fn the_flatness_feedforward_vanishes_at_a_hover_and_rotortms_law_is_the_default() {
    let r = FlatReference::hover(Vector3::new(0.0, 0.0, 1.0), 0.0);
    let payload = RigidBodyState::at_rest(Vector3::new(0.05, -0.02, 0.97));
    let cables: Vec<CableObservation> = CooperativeModel::rotortm_triangle()
        .cables
        .iter()
        .map(|k| CableObservation {
            vehicle: RigidBodyState::at_rest(payload.p_w + k.attach + Vector3::new(0.1, 0.0, 1.0)),
            xi: Vector3::new(-0.1, 0.0, -1.0).normalize(),
            w: Vector3::new(0.0, 0.2, 0.0),
        })
        .collect();
    let mut a = controller(Distribution::PseudoInverse);
    let mut b = controller(Distribution::PseudoInverse).with_feedforward(CableFeedforward::Flatness);
    // Still reference: ω_d = 0 and ω̇_d = 0, the two laws the same.
    assert_eq!(a.update(0.0, &payload, &cables, &r), b.update(0.0, &payload, &cables, &r));
    // A moving one: they part.
    let r = poly_reference(1.0);
    assert_ne!(a.update(0.0, &payload, &cables, &r), b.update(0.0, &payload, &cables, &r));
}
