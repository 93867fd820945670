//! Tests of the constrained solver: bounds on the fine grid, corridors, infeasibility reports.
use super::*;
use hitch_core::Trajectory;

fn base() -> WaypointProblem {
    WaypointProblem {
        waypoints: vec![
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(2.0, 1.0, 1.5),
            Vector3::new(4.0, 0.0, 2.0),
            Vector3::new(5.0, -2.0, 2.5),
            Vector3::new(3.0, -4.0, 2.0),
            Vector3::new(0.0, -3.0, 1.0),
        ],
        durations: vec![1.6, 1.6, 1.4, 1.9, 1.9],
        order: 4,
        start: EndCondition::Rest,
        end: EndCondition::Rest,
        t0: 0.0,
    }
}

#[test]
fn without_active_bounds_the_qp_equals_the_linear_time_optimum() {
    let fast = base().solve().unwrap();
    let qp = ConstrainedProblem::new(base(), Limits::default()).solve().unwrap();
    let rel = (qp.cost - fast.cost).abs() / fast.cost;
    assert!(rel < 1e-6, "relative cost difference {rel:e}");
    for k in 0..50 {
        let t = 8.4 * k as f64 / 49.0;
        assert!((qp.trajectory.eval(t).p - fast.trajectory.eval(t).p).norm() < 1e-4);
    }
}

#[test]
fn bounds_hold_on_the_10x_grid_and_cost_rises() {
    let free = base().solve().unwrap();
    let vmax_free = free.trajectory.sample(2000).iter().map(|(_, r)| r.v.norm()).fold(0.0, f64::max);
    let amax_free = free.trajectory.sample(2000).iter().map(|(_, r)| r.a.norm()).fold(0.0, f64::max);
    let ax_free = free.trajectory.sample(2000).iter().map(|(_, r)| r.a.x.abs()).fold(0.0, f64::max);
    // Tighten every bound 10 % below what the unconstrained optimum uses.
    let limits = Limits {
        v_norm: Some(0.9 * vmax_free),
        a_norm: Some(0.9 * amax_free),
        v_axis: None,
        a_axis: Some(Vector3::new(0.9 * ax_free, 10.0, 10.0)),
        a_box: None,
    };
    let pb = ConstrainedProblem::new(base(), limits);
    let sol = pb.solve().unwrap();
    assert!(sol.cost > free.cost);
    // Independent check at 50 samples per segment.
    let v = pb.max_violation(&sol.trajectory, 1000);
    assert!(v <= pb.tolerance, "violation {v}");
    assert!(sol.max_violation <= pb.tolerance);
    // Waypoints still interpolated.
    let mut t = 0.0;
    for (i, w) in base().waypoints.iter().enumerate() {
        assert!((sol.trajectory.eval(t).p - w).norm() < 1e-6);
        t += base().durations.get(i).copied().unwrap_or(0.0);
    }
}

#[test]
fn per_axis_velocity_bounds_hold() {
    let free = base().solve().unwrap();
    let vx = free.trajectory.sample(2000).iter().map(|(_, r)| r.v.x.abs()).fold(0.0, f64::max);
    let vy = free.trajectory.sample(2000).iter().map(|(_, r)| r.v.y.abs()).fold(0.0, f64::max);
    let limits = Limits { v_axis: Some(Vector3::new(0.85 * vx, 0.85 * vy, 5.0)), ..Limits::default() };
    let pb = ConstrainedProblem::new(base(), limits);
    let sol = pb.solve().unwrap();
    for (_, r) in sol.trajectory.sample(5000) {
        assert!(
            r.v.x.abs() <= 0.85 * vx * (1.0 + pb.tolerance)
                && r.v.y.abs() <= 0.85 * vy * (1.0 + pb.tolerance)
        );
    }
}

#[test]
fn corridors_are_respected() {
    let b = base();
    let corridors: Vec<BoxCorridor> = b
        .waypoints
        .windows(2)
        .map(|w| BoxCorridor {
            lo: w[0].inf(&w[1]) - Vector3::repeat(0.15),
            hi: w[0].sup(&w[1]) + Vector3::repeat(0.15),
        })
        .collect();
    let pb =
        ConstrainedProblem { corridors: Some(corridors), ..ConstrainedProblem::new(b, Limits::default()) };
    let sol = pb.solve().unwrap();
    assert!(pb.max_violation(&sol.trajectory, 1000) <= pb.tolerance);
}

#[test]
fn infeasible_sets_name_the_constraint_and_segment() {
    // Mean speed of segment 3 is 2.0/... above the bound: caught by the pre-check.
    let pb = ConstrainedProblem::new(base(), Limits { v_norm: Some(1.2), ..Limits::default() });
    match pb.solve() {
        Err(ConstrainedError::Infeasible { family: Family::VelocityNorm, segment, .. }) => {
            assert_eq!(segment, 0)
        }
        other => panic!("{other:?}"),
    }
    // An acceleration bound too low for the rest-to-rest start: found by the solver.
    let pb =
        ConstrainedProblem::new(base(), Limits { a_axis: Some(Vector3::repeat(0.3)), ..Limits::default() });
    match pb.solve() {
        Err(e @ ConstrainedError::Infeasible { family: Family::AccelerationAxis, .. }) => {
            assert!(e.to_string().contains("per-axis acceleration bound"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // Waypoint outside its corridor.
    let mut c = vec![BoxCorridor { lo: Vector3::repeat(-10.0), hi: Vector3::repeat(10.0) }; 5];
    c[2].hi.x = 3.0;
    let pb = ConstrainedProblem { corridors: Some(c), ..ConstrainedProblem::new(base(), Limits::default()) };
    match pb.solve() {
        Err(ConstrainedError::Infeasible { family: Family::Corridor, segment: 2, detail }) => {
            assert!(detail.contains("waypoint 2"))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn one_sided_and_two_sided_acceleration_intervals_hold_on_the_10x_grid() {
    // Intervals on a_z tighter than the free optimum's range: only a lower side (90 % of its
    // lowest value), and both sides (95 % of its lowest, 90 % of its highest). The constrained
    // optimum keeps a_z inside on the 10× grid.
    let az = |tr: &PiecewisePolynomial| {
        tr.sample(4000)
            .iter()
            .map(|(_, r)| r.a.z)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
    };
    let mut b = base();
    b.durations = vec![2.5; 5];
    let free = b.solve().unwrap();
    let (lo_f, hi_f) = az(&free.trajectory);
    for (lo, hi) in [(0.9 * lo_f, f64::INFINITY), (0.95 * lo_f, 0.9 * hi_f)] {
        let limits = Limits {
            a_box: Some((
                Vector3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, lo),
                Vector3::new(f64::INFINITY, f64::INFINITY, hi),
            )),
            ..Limits::default()
        };
        let sol = ConstrainedProblem::new(b.clone(), limits).solve().unwrap();
        let (lo_c, hi_c) = az(&sol.trajectory);
        let w = if hi.is_finite() { 0.5 * (hi - lo) } else { lo.abs() };
        assert!(
            lo_c >= lo - 1e-3 * w && (hi_c <= hi + 1e-3 * w),
            "[{lo_c}, {hi_c}] in [{lo}, {hi}] (free: [{lo_f}, {hi_f}])"
        );
        assert!(sol.max_violation <= 1e-3, "{}", sol.max_violation);
        // It passes the waypoints and costs more than the free optimum on the same times.
        assert!(sol.cost > free.cost);
        assert!((sol.trajectory.eval(2.5).p - b.waypoints[1]).norm() < 1e-9);
    }
    // A reversed interval is a clear error.
    let bad = Limits { a_box: Some((Vector3::repeat(1.0), Vector3::repeat(-1.0))), ..Limits::default() };
    match ConstrainedProblem::new(base(), bad).solve() {
        Err(ConstrainedError::Invalid(e)) => assert_eq!(e.field, "limits.a_box[0]"),
        other => panic!("{other:?}"),
    }
}
