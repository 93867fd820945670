//! The validation crate's tests of its parts, against its public API (here rather than in the
//! library's `#[cfg(test)]` modules: a unit-test build compiles the whole crate again, every
//! simulation its cases instantiate included, which took longer than all of these tests).

mod driver {
    use hitch_validation::driver::select;

    #[test]
    fn a_group_selects_its_cases_and_a_prefix_that_is_not_one_is_an_error() {
        let all = hitch_validation::suite::cases();
        let (controllers, plants) = (hitch_scenario::stacks::GENERIC.len(), 4);
        assert_eq!(select(&all, Some("matrix")).unwrap().len(), controllers * plants);
        assert_eq!(select(&all, Some("matrix.se3")).unwrap().len(), plants);
        assert_eq!(select(&all, Some("matrix.se3.tether")).unwrap().len(), 1);
        assert!(select(&all, Some("matri")).is_err());
    }
}

mod baseline {
    use hitch_validation::baseline::{Baseline, Status, judge};
    use hitch_validation::case::Tolerance;
    use std::collections::BTreeMap;

    fn tol() -> Tolerance {
        Tolerance::noisy(0.1, 1e-6, "test").with_override("max_speed_mps", 0.5)
    }

    #[test]
    fn lower_is_better_metrics_worsen_or_improve_others_change() {
        let t = tol();
        assert_eq!(judge("rms_pos_err_m", 1.0, 1.05, &t).0, Status::Same);
        assert_eq!(judge("rms_pos_err_m", 1.0, 1.2, &t).0, Status::Worse);
        assert_eq!(judge("rms_pos_err_m", 1.0, 0.5, &t).0, Status::Improved);
        assert_eq!(judge("planned_duration_s", 10.0, 12.0, &t).0, Status::Changed);
        assert_eq!(judge("planned_duration_s", 10.0, 8.0, &t).0, Status::Changed);
        // The override widens one metric's tolerance.
        assert_eq!(judge("max_speed_mps", 1.0, 1.4, &t).0, Status::Same);
        // The absolute floor keeps values near zero from failing on noise.
        assert_eq!(judge("max_constraint_violation", 1e-9, 5e-7, &t).0, Status::Same);
        assert_eq!(judge("settling_time_5cm_s", f64::NAN, f64::NAN, &t).0, Status::Same);
        assert_eq!(judge("settling_time_5cm_s", f64::NAN, 1.0, &t).0, Status::Changed);
    }

    #[test]
    fn a_baseline_round_trips_through_its_file_format() {
        let mut b = Baseline::default();
        let mut m = BTreeMap::new();
        m.insert("rms_pos_err_m".to_string(), 0.25);
        m.insert("settling_time_5cm_s".to_string(), f64::NAN);
        b.cases.insert("core.x".into(), m);
        let back = Baseline::parse(&b.to_json()).unwrap();
        assert_eq!(back.cases["core.x"]["rms_pos_err_m"], 0.25);
        assert!(back.cases["core.x"]["settling_time_5cm_s"].is_nan());
    }
}

mod docking {
    use hitch_validation::docking::Zipline;
    use nalgebra::Vector3;

    #[test]
    fn zipline_derivatives_match_finite_differences_and_its_sag() {
        let z = Zipline::case();
        let (p_mid, _, _) = z.state(20.0);
        assert!((p_mid - Vector3::new(0.0, 12.0, 5.0)).norm() < 1e-12, "mid-span 5 m below the anchors");
        let h = 1e-5;
        for t in [1.0, 7.3, 15.0] {
            let (_, v, a) = z.state(t);
            let (pp, vp, _) = z.state(t + h);
            let (pm, vm, _) = z.state(t - h);
            assert!(((pp - pm) / (2.0 * h) - v).norm() < 1e-8);
            assert!(((vp - vm) / (2.0 * h) - a).norm() < 1e-6);
        }
        assert_eq!(z.state(40.0).1, Vector3::zeros(), "stopped at the end anchor");
    }
}

mod matrix {
    use hitch_scenario::Registry;
    use hitch_validation::matrix::{
        RunSpec, Stiffness, cases, fly_case, plants, predicted, predicted_offset, scenario,
    };
    use nalgebra::Vector3;

    fn stiff(kp: Vector3<f64>) -> Stiffness {
        Stiffness { kp, clamp: None, lean: None }
    }

    /// The winch's 5 N pull toward the origin, at `p`.
    fn pull(p: &Vector3<f64>) -> Option<Vector3<f64>> {
        Some(-p.normalize() * 5.0)
    }

    #[test]
    fn offsets_agree_with_hand_derivations() {
        let g = hitch_core::GRAVITY;
        let start = Vector3::new(1.0, 0.0, 3f64.sqrt());
        // Isotropic stiffness 4 s⁻² against the 5 N pull: the offset lies along the link, so
        // l + 5/4 = 2.
        let e = predicted_offset(&stiff(Vector3::repeat(4.0)), 1.0, g, pull, start).unwrap();
        assert!((e.norm() - 1.25).abs() < 1e-9, "{e}");
        // SE(3)'s (6, 6, 8): d_x (l + 5/6) = 1, d_z (l + 5/8) = √3 on the unit circle, solved
        // separately (Python bisection on l): l = 1.32860115, |e| = 0.67500190.
        let e = predicted_offset(&stiff(Vector3::new(6.0, 6.0, 8.0)), 1.0, g, pull, start).unwrap();
        assert!((e.norm() - 0.675_001_901_5).abs() < 1e-9, "{e}");
        // The load's weight against k_z = 8 s⁻² on 1 kg; Freyja's bias (1.96 < 3 m/s²) takes it all.
        let load = |_: &Vector3<f64>| Some(Vector3::new(0.0, 0.0, -0.2 * g));
        let e = predicted_offset(&stiff(Vector3::new(6.0, 6.0, 8.0)), 1.0, g, load, start).unwrap();
        assert!((e - Vector3::new(0.0, 0.0, 0.2 * g / 8.0)).norm() < 1e-12, "{e}");
        let freyja = Stiffness { clamp: Some(Vector3::new(2.0, 2.0, 3.0)), ..stiff(Vector3::repeat(1.0)) };
        assert_eq!(predicted_offset(&freyja, 1.0, g, load, start).unwrap().norm(), 0.0);
        // Backstepping with no force across its thrust axis is the PD.
        let bs = Stiffness { lean: Some((7.0, 4.0)), ..stiff(Vector3::repeat(8.0)) };
        let e = predicted_offset(&bs, 1.0, g, load, start).unwrap();
        assert!((e.norm() - 0.2 * g / 8.0).abs() < 1e-9, "{e}");
        // A force across the thrust axis leans it: the planar balance, turned about z by 90°,
        // gives the same offset turned likewise (the lean lies in the plane of thrust and force).
        let fx = |_: &Vector3<f64>| Some(Vector3::new(1.0, 0.0, 0.0));
        let fy = |_: &Vector3<f64>| Some(Vector3::new(0.0, 1.0, 0.0));
        let ex = predicted_offset(&bs, 1.0, g, fx, start).unwrap();
        let ey = predicted_offset(&bs, 1.0, g, fy, start).unwrap();
        assert!((Vector3::new(ey.y, -ey.x, ey.z) - ex).norm() < 1e-12, "{ex} {ey}");
        assert!((ex.x + 1.0 / 8.0).abs() > 1e-3, "the lean moves it off the PD's offset: {ex}");
        // Nothing attached: no offset.
        let none = |_: &Vector3<f64>| Some(Vector3::zeros());
        assert_eq!(
            predicted_offset(&stiff(Vector3::repeat(6.0)), 1.0, g, none, start),
            Some(Vector3::zeros())
        );
        // An unknown force: no prediction.
        assert_eq!(predicted_offset(&stiff(Vector3::repeat(6.0)), 1.0, g, |_| None, start), None);
    }

    #[test]
    fn the_matrix_is_every_generic_stack_on_every_family_with_a_matrix_scenario() {
        let r = Registry::standard();
        let ids: Vec<String> = cases(&r).into_iter().map(|c| c.id).collect();
        assert_eq!(ids.len(), hitch_scenario::stacks::GENERIC.len() * 4);
        assert_eq!(ids[0], "matrix.se3.multirotor");
        assert!(ids.contains(&"matrix.freyja.slung".to_string()));
        assert_eq!(plants(&r), ["multirotor", "tether", "slung", "contact"]);
        assert!(cases(&Registry::empty()).is_empty());
    }

    #[test]
    fn the_files_predict_the_offsets_of_the_hand_derivations() {
        // The matrix's tether file: 2 m out at 60°, the 5 N pull; SE(3)'s gains from the file.
        let r = Registry::standard();
        let sc = scenario(&r, "tether", "se3", RunSpec { step: false, roomy: false }).unwrap();
        assert!((sc.initial.p_w - Vector3::new(1.0, 0.0, 3f64.sqrt())).norm() < 1e-12, "{}", sc.initial.p_w);
        let e = predicted(&sc, "se3", sc.initial.p_w).unwrap();
        assert!((e - 0.675_001_901_5).abs() < 1e-9, "{e}");
        let sc = scenario(&r, "tether", "euler_pid", RunSpec { step: false, roomy: false }).unwrap();
        assert!((predicted(&sc, "euler_pid", sc.initial.p_w).unwrap() - 1.25).abs() < 1e-9);
        // The slung file: the load's weight on the bare 1 kg model (the generic wiring).
        let sc = scenario(&r, "slung", "se3", RunSpec { step: false, roomy: false }).unwrap();
        assert_eq!(sc.model().unwrap().mass, 1.0);
        let e = predicted(&sc, "se3", sc.initial.p_w).unwrap();
        assert!((e - 0.2 * hitch_core::GRAVITY / 8.0).abs() < 1e-12, "{e}");
        assert_eq!(predicted(&sc, "freyja", sc.initial.p_w), Some(0.0));
        // The contact tool 48 m from its one surface, and the multirotor: no force.
        let sc = scenario(&r, "contact", "cascade", RunSpec { step: true, roomy: false }).unwrap();
        assert_eq!(sc.rest_force(&sc.initial.p_w), Some(Vector3::zeros()));
    }

    #[test]
    fn a_plant_or_controller_the_matrix_does_not_know_is_an_error_not_another_plant() {
        let (r, out) = (Registry::standard(), std::env::temp_dir().join("hitch-matrix-unknown.mcap"));
        let e = fly_case("matrix.se3.zeppelin", &r, "zeppelin", "se3", &out).unwrap_err();
        assert!(e.to_string().contains("zeppelin"), "{e}");
        let e = fly_case("matrix.pid.multirotor", &r, "multirotor", "pid", &out).unwrap_err();
        assert!(e.to_string().contains("pid"), "{e}");
        // A family whose matrix file has `controller` as a value, not a table: an error that
        // names it, not a panic.
        #[derive(Debug)]
        struct Odd;
        impl hitch_scenario::Family for Odd {
            fn kind(&self) -> &'static str {
                "odd"
            }
            fn summary(&self) -> &'static str {
                "a matrix file the matrix cannot edit"
            }
            fn section(&self) -> Option<&'static str> {
                None
            }
            fn load(
                &self,
                _: &hitch_scenario::LoadContext<'_>,
                _: hitch_scenario::Section<'_>,
            ) -> Result<Box<dyn hitch_scenario::Setup>, hitch_sim::SimError> {
                Ok(Box::new(hitch_scenario::families::MultirotorSetup))
            }
            fn matrix(&self) -> Option<hitch_scenario::MatrixSpec> {
                Some(hitch_scenario::MatrixSpec { scenario: "controller = 5", saturating: Vec::new() })
            }
        }
        let odd = Registry::empty().with(Odd);
        let e = fly_case("matrix.se3.odd", &odd, "odd", "se3", &out).unwrap_err();
        assert!(e.to_string().contains("`controller` is not a table"), "{e}");
        // A registry without the tether: no tether column.
        let r = Registry::empty().with(hitch_scenario::families::MultirotorFamily);
        let e = fly_case("matrix.se3.tether", &r, "tether", "se3", &out).unwrap_err();
        assert!(e.to_string().contains("tether"), "{e}");
    }
}

mod consistency {
    use hitch_validation::consistency::{poisson_interval, poisson_p_value};

    #[test]
    fn poisson_interval_matches_tables() {
        // Poisson mean 10: P(K <= 2) = 0.00277, P(K <= 3) = 0.0103; P(K >= 19) = 0.00719,
        // P(K >= 20) = 0.00345 (scipy.stats.poisson). So the 99 % interval is [3, 19].
        assert_eq!(poisson_interval(10.0, 0.01), (3.0, 19.0));
        // Mean 0: nothing but zero.
        assert_eq!(poisson_interval(0.0, 0.01), (0.0, 0.0));
        // p-values: 2 P(K <= 3) = 0.0207 and 2 P(K >= 20) = 0.00690 for mean 10; the mean
        // itself is not unusual.
        assert!((poisson_p_value(10.0, 3) - 0.020_67).abs() < 1e-4);
        assert!((poisson_p_value(10.0, 20) - 0.006_90).abs() < 1e-4);
        assert_eq!(poisson_p_value(10.0, 10), 1.0);
    }
}

mod plot {
    use hitch_scenario::{Registry, RunOptions};
    use hitch_validation::plot::{Panel, log_figure, log_series};

    #[test]
    fn a_log_figure_plots_exactly_what_the_log_holds_and_names_what_it_lacks() {
        // A short hover logged at 20 ms and traced at the same period: the figure's series of
        // `/state.p_w[2]` is the trace's altitude, sample for sample, bit for bit (JSON keeps
        // the shortest decimal that reads back as the same double).
        let dir = std::env::temp_dir().join("hitch-log-figure");
        std::fs::create_dir_all(&dir).unwrap();
        let mcap = dir.join("hover.mcap");
        let text = r#"
            name = "hover"
            duration = 2.0
            [rates]
            log_period = 0.02
            [vehicle]
            preset = "generic_1kg"
            [reference]
            type = "hover"
            position = [0.0, 0.0, 1.0]
            [initial]
            position = [0.1, 0.0, 0.8]
        "#;
        let sc = Registry::standard().load(text).unwrap();
        let run = sc
            .run(RunOptions { out: Some(mcap.clone()), trace_period: Some(0.02), ..Default::default() })
            .unwrap();
        let panels =
            vec![Panel::new("z [m]", &[("/state", "p_w/2", "z"), ("/reference", "p/2", "reference z")])];
        let series = log_series(&mcap, &panels).unwrap();
        let (z, z_ref) = (&series[0][0], &series[0][1]);
        assert!(z.len() >= run.trace.len() && !run.trace.is_empty(), "{} vs {}", z.len(), run.trace.len());
        let mut matched = 0;
        for row in &run.trace {
            let (_, v) = z
                .iter()
                .find(|(t, _)| (t - row.t).abs() < 1e-9)
                .expect("a logged sample at every traced time");
            assert_eq!(v.to_bits(), row.x.p_w.z.to_bits(), "t = {}", row.t);
            matched += 1;
        }
        assert_eq!(matched, run.trace.len());
        assert!(z_ref.iter().all(|(_, v)| *v == 1.0), "the hover's reference altitude");
        // The figure is written; a field the log lacks is an error that names it.
        let svg = dir.join("hover.svg");
        log_figure(&svg, "hover", &mcap, &panels).unwrap();
        assert!(std::fs::metadata(&svg).unwrap().len() > 1000);
        let bad = vec![Panel::new("m", &[("/state", "p_w/7", "nothing")])];
        let e = log_series(&mcap, &bad).unwrap_err();
        assert!(e.contains("p_w/7") && e.contains("/state"), "{e}");
    }
}
