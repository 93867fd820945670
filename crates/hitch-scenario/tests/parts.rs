//! The scenario crate's tests of its parts, against its public API (here rather than in the
//! library's `#[cfg(test)]` modules: a unit-test build compiles the whole crate again, every
//! simulation it instantiates included, which took longer than all of these tests together).

mod reference {
    use hitch_core::Trajectory;
    use hitch_scenario::AnyReference;
    use hitch_trajectory::{Circle, Hover};
    use nalgebra::Vector3;

    #[test]
    fn references_share_a_schedule_when_of_one_kind_and_equal() {
        let circle =
            Circle { center: Vector3::new(0.0, 0.0, 1.0), radius: 1.0, period: 4.0, ramp: 0.0, yaw: 0.0 };
        let a = AnyReference::Circle(circle);
        assert!(a.same_as(&AnyReference::Circle(circle)));
        assert!(!a.same_as(&AnyReference::Circle(Circle { radius: 1.5, ..circle })));
        let hover = AnyReference::Hover(Hover { p: circle.center, yaw: 0.0 });
        assert!(hover.same_as(&hover.clone()) && !a.same_as(&hover) && !hover.same_as(&a));
        // Equal values at every time, as the harness relies on.
        let b = AnyReference::Circle(circle);
        for t in [0.0, 0.7, 3.9, 11.0] {
            assert_eq!(a.eval(t), b.eval(t));
        }
    }
}

mod registry {
    use hitch_scenario::registry::closest;

    #[test]
    fn the_closest_kind_is_the_one_fewest_edits_away() {
        let known: Vec<String> = ["multirotor", "tether", "slung", "contact"].map(String::from).into();
        assert_eq!(closest("tehter", &known).as_deref(), Some("tether"));
        assert_eq!(closest("slnug", &known).as_deref(), Some("slung"));
        assert_eq!(closest("multirotr", &known).as_deref(), Some("multirotor"));
        assert_eq!(closest("zeppelin", &known), None, "nothing close");
    }
}

mod estimator {
    use hitch_core::RigidBodyState;
    use hitch_core::estimate::state_error;
    use hitch_scenario::{EstimatorSpec, GnssSpec};
    use nalgebra::{UnitQuaternion, Vector3};

    #[test]
    fn the_drawn_initial_error_follows_the_prior_and_the_error_convention() {
        let spec = EstimatorSpec {
            kind: "eskf".into(),
            gnss: Some(GnssSpec::default()),
            initial_std: Some([0.1, 0.2, 0.03, 0.05, 0.005]),
            initial_error: true,
            ..Default::default()
        };
        spec.validate().unwrap();
        let mut truth = RigidBodyState::at_rest(Vector3::new(1.0, -2.0, 3.0));
        truth.q_wb = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7);
        // Reproducible per seed, different across seeds.
        assert_eq!(spec.initial_estimate(&truth, 4), spec.initial_estimate(&truth, 4));
        assert_ne!(spec.initial_estimate(&truth, 4), spec.initial_estimate(&truth, 5));
        // The error `state_error(truth, estimate)` has the prior's σ per block.
        let n = 3000;
        let mut s2 = [0.0; 3];
        for seed in 0..n {
            let e = state_error(&truth, &spec.initial_estimate(&truth, seed));
            for (b, acc) in s2.iter_mut().enumerate() {
                *acc += e.fixed_rows::<3>(3 * b).norm_squared() / (3 * n) as f64;
            }
        }
        for (b, want) in [0.1, 0.2, 0.03].iter().enumerate() {
            assert!((s2[b].sqrt() / want - 1.0).abs() < 0.05, "block {b}: σ {} vs {want}", s2[b].sqrt());
        }
        // Without `initial_error` the filter starts on the truth.
        let on = EstimatorSpec { initial_error: false, ..spec };
        assert_eq!(on.initial_estimate(&truth, 4), truth);
    }
}

mod families {
    use hitch_scenario::Registry;
    use hitch_scenario::families::TetherFamily;
    use hitch_scenario::registry::{Family, LoadContext, RegistryError, Section, Setup};
    use hitch_sim::SimError;

    #[test]
    fn a_kind_or_a_section_registered_twice_is_refused() {
        let mut r = Registry::standard();
        assert_eq!(r.register(TetherFamily), Err(RegistryError::DuplicateKind("tether".into())));
        struct Squatter;
        impl Family for Squatter {
            fn kind(&self) -> &'static str {
                "squatter"
            }
            fn summary(&self) -> &'static str {
                "reads a section that is taken"
            }
            fn section(&self) -> Option<&'static str> {
                Some("slung")
            }
            fn load(&self, _: &LoadContext<'_>, _: Section<'_>) -> Result<Box<dyn Setup>, SimError> {
                unreachable!("never registered")
            }
        }
        assert!(matches!(r.register(Squatter), Err(RegistryError::DuplicateSection { .. })));
        assert_eq!(r.families().count(), 5);
    }
}

mod tether {
    use hitch_core::RigidBodyState;
    use hitch_core::Trajectory;
    use hitch_core::tether::PlatformMotion;
    use hitch_dynamics::Multirotor;
    use hitch_dynamics::platform::RectanglePatrol;
    use hitch_dynamics::tether::{TetherParams, TetheredVehicle};
    use hitch_scenario::families::tether::OnPlantPlatform;
    use hitch_sim::reference::{ReferenceContext, ReferenceSource};
    use hitch_sim::rng::SimRng;
    use hitch_trajectory::tether::{PatrolTimes, patrol_reference};
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use std::sync::Arc;

    #[test]
    fn a_reference_on_the_plants_platform_is_the_trajectorys_with_the_plants_platform_state() {
        let platform: Arc<dyn PlatformMotion> = Arc::new(RectanglePatrol::paper());
        let quad = Multirotor::new(hitch_dynamics::params::tognon_tether()).unwrap();
        let plant = TetheredVehicle::new(quad, TetherParams::paper(), platform.clone()).unwrap();
        let traj = patrol_reference(PatrolTimes::paper(), 0.3, Some(platform.clone())).unwrap();
        let mut rng = SimRng::seed_from_u64(7);
        let estimate = RigidBodyState::default();
        let mut x = plant.holding_state(Vector3::new(1.0, 1.2, 0.1), 0.3, 9.81);
        for t in [0.0, 3.7, 12.25, 27.0, 41.5] {
            // The plant's clock is the step's time up to the rounding of its sums.
            x.t = t * (1.0 + 1e-15);
            let c = ReferenceContext { t, plant: &plant, x: &x, estimate: &estimate };
            let r = OnPlantPlatform(traj.clone()).reference(&c, &mut rng);
            let e = traj.eval(t);
            assert_eq!((r.q, r.yaw), (e.q, e.yaw), "t = {t}");
            assert_eq!(r.platform, Some(plant.platform_state(x.t)));
            let (pr, pe) = (r.vehicle_position().unwrap(), e.vehicle_position().unwrap());
            assert!((pr - pe).norm() < 1e-12, "t = {t}: {:e}", (pr - pe).norm());
            // On another platform than the plant's (even an equal motion), the trajectory's own.
            let other = patrol_reference(PatrolTimes::paper(), 0.3, Some(Arc::new(RectanglePatrol::paper())))
                .unwrap();
            assert_eq!(OnPlantPlatform(other.clone()).reference(&c, &mut rng), other.eval(t));
        }
    }

    #[test]
    fn a_reference_handed_over_is_the_one_each_source_gives() {
        // Sources on the same link path share a schedule; what one gives at a time, handed to
        // another, is exactly what that one gives (its own platform's state on its own plant's,
        // the trajectory's on another or none).
        let mk = |slower: f64| -> Arc<dyn PlatformMotion> {
            let p = RectanglePatrol::paper();
            let speed = p.speed * slower;
            Arc::new(RectanglePatrol::new(p.corner, p.length_x, p.length_y, speed, p.corner_time).unwrap())
        };
        let quad = Multirotor::new(hitch_dynamics::params::tognon_tether()).unwrap();
        let (pa, pb) = (mk(1.0), mk(1.0));
        let plant = TetheredVehicle::new(quad, TetherParams::paper(), pa.clone()).unwrap();
        let path =
            |p: Option<Arc<dyn PlatformMotion>>| patrol_reference(PatrolTimes::paper(), 0.3, p).unwrap();
        let lead = OnPlantPlatform(path(Some(pa.clone())));
        let mut rng = SimRng::seed_from_u64(3);
        let estimate = RigidBodyState::default();
        let mut x = plant.holding_state(Vector3::new(1.0, 1.2, 0.1), 0.3, 9.81);
        let others = [path(Some(pa.clone())), path(Some(pb.clone())), path(Some(mk(0.9))), path(None)];
        for t in [0.0, 6.1, 12.25, 30.0, 47.9] {
            x.t = t * (1.0 + 1e-15);
            let c = ReferenceContext { t, plant: &plant, x: &x, estimate: &estimate };
            let shared = lead.clone().reference(&c, &mut rng);
            for o in &others {
                let mut src = OnPlantPlatform(o.clone());
                assert!(lead.same_schedule(&src), "one link path");
                assert_eq!(src.reference_from(&c, &shared), src.reference(&c, &mut rng), "t = {t}");
            }
        }
        let yawed = OnPlantPlatform(patrol_reference(PatrolTimes::paper(), 0.4, Some(pa)).unwrap());
        assert!(!lead.same_schedule(&yawed), "another yaw, another path");
    }
}

mod tether_instruments {
    use hitch_core::Sensor;
    use hitch_core::SensorContext;
    use hitch_dynamics::platform::AtRest;
    use hitch_dynamics::tether::TetherParams;
    use hitch_dynamics::tether::TetheredVehicle;
    use hitch_dynamics::{Multirotor, params};
    use hitch_scenario::families::tether::LinkEncoders;
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use std::sync::Arc;

    #[test]
    fn encoder_noise_has_the_stated_spread() {
        let plant = TetheredVehicle::new(
            Multirotor::new(params::tognon_tether()).unwrap(),
            TetherParams::paper(),
            Arc::new(AtRest::default()),
        )
        .unwrap();
        let x = plant.holding_state(Vector3::new(2.0, 1.0, 0.2), 0.0, hitch_core::GRAVITY);
        let u = hitch_core::Actuation::default();
        let env = hitch_core::Environment::default();
        let c = SensorContext { t: 0.0, plant: &plant, x: &x, u: &u, env: &env };
        let mut enc = LinkEncoders::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 4000;
        let (mut s_l, mut s_phi) = (0.0, 0.0);
        for _ in 0..n {
            let y = enc.sample(&c, &mut rng).unwrap();
            s_l += (y.q.x - 2.0).powi(2);
            s_phi += (y.q.y - 1.0).powi(2);
        }
        let (sd_l, sd_phi) = ((s_l / n as f64).sqrt(), (s_phi / n as f64).sqrt());
        // Within 5 % (the standard error of a standard deviation from 4000 draws is 1.1 %).
        assert!((sd_l / enc.length_std - 1.0).abs() < 0.05, "{sd_l}");
        assert!((sd_phi / enc.angle_std - 1.0).abs() < 0.05, "{sd_phi}");
        assert_eq!(LinkEncoders { angle_std: -1.0, ..enc }.validate().unwrap_err().field, "angle_std");
        let mut ideal = LinkEncoders::ideal();
        assert_eq!(ideal.sample(&c, &mut rng).unwrap().q, x.q);
    }
}

mod slung_instruments {
    use hitch_core::{Sensor, SensorContext};
    use hitch_dynamics::slung_load::SlungLoad;
    use hitch_dynamics::slung_load::SlungLoadParams;
    use hitch_dynamics::{Multirotor, params};
    use hitch_scenario::families::slung::LoadMarkers;
    use nalgebra::Vector3;
    use rand::SeedableRng;

    #[test]
    fn markers_keep_the_direction_unit_and_the_rate_orthogonal_with_the_stated_noise() {
        let pl = SlungLoad::new(
            Multirotor::new(params::generic_1kg()).unwrap(),
            SlungLoadParams { load_mass: 0.2, cable_length: 0.5, hybrid: true },
        )
        .unwrap();
        let mut x = pl.hanging_state(Vector3::new(0.0, 0.0, 2.0));
        x.w = Vector3::new(0.3, -0.2, 0.0);
        let (u, env) = (hitch_core::Actuation::default(), hitch_core::Environment::default());
        let c = SensorContext { t: 0.0, plant: &pl, x: &x, u: &u, env: &env };
        let mut s = LoadMarkers::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 4000;
        let (mut sp, mut sa) = (0.0, 0.0);
        for _ in 0..n {
            let y = s.sample(&c, &mut rng).unwrap();
            assert!((y.q.norm() - 1.0).abs() < 1e-14 && y.q.dot(&y.w).abs() < 1e-14);
            sp += (y.x_l - x.x_l).x.powi(2);
            sa += y.q.dot(&x.q.vec()).clamp(-1.0, 1.0).acos().powi(2);
        }
        // Position: per axis σ; direction: the angle of a 2-D normal, E[θ²] = 2σ².
        let (sd_p, sd_a) = ((sp / n as f64).sqrt(), (sa / (2.0 * n as f64)).sqrt());
        assert!((sd_p / s.position_std - 1.0).abs() < 0.05, "{sd_p}");
        assert!((sd_a / s.direction_std - 1.0).abs() < 0.05, "{sd_a}");
        assert_eq!(LoadMarkers { rate_std: -1.0, ..s }.validate().unwrap_err().field, "rate_std");
    }
}

mod controller {
    use hitch_control::prelude::LoweringGains;
    use hitch_scenario::ControllerSpec;
    use nalgebra::Vector3;

    #[test]
    fn the_files_lowering_defaults_are_the_public_stacks() {
        // A cascade built in Rust with `LoweringGains::default()` flies the gains a scenario
        // file's `[controller]` defaults to.
        let (c, g) = (ControllerSpec::default(), LoweringGains::default());
        assert_eq!(Vector3::from(c.attitude_gain), g.attitude);
        assert_eq!(Vector3::from(c.max_rate), g.max_rate);
        assert_eq!(Vector3::from(c.rate_gain), g.rate);
        assert_eq!(c.max_tilt_deg.to_radians().to_bits(), g.max_tilt.to_bits());
    }
}
