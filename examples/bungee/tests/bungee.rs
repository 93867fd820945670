//! The bungee family, as a user would test it: the cord's force in closed form, the hover
//! stretch SE(3)'s stiffness predicts, on the truth and on the error-state EKF, from files, and
//! every generic stack on it in the controller × plant matrix.

use hitch_example_bungee::{Bungee, BungeeFamily, BungeeSpec};
use hitch_scenario::{Registry, RunOptions};
use nalgebra::Vector3;

fn registry() -> Registry {
    Registry::standard().with(BungeeFamily)
}

#[test]
fn the_cord_pulls_only_when_stretched_and_never_pushes() {
    let cord = BungeeSpec { anchor: [0.0, 0.0, 0.0], rest_length: 1.0, stiffness: 4.0, damping: 1.0 };
    let quad = hitch_dynamics::Multirotor::new(hitch_dynamics::params::generic_1kg()).unwrap();
    let b = Bungee { quad, cord };
    let still = Vector3::zeros();
    assert_eq!(b.pull(&Vector3::new(0.0, 0.3, 0.9), &still).force, Vector3::zeros(), "slack");
    // 0.5 m stretched along x, at rest: k s toward the anchor.
    let f = b.pull(&Vector3::new(1.5, 0.0, 0.0), &still).force;
    assert!((f - Vector3::new(-2.0, 0.0, 0.0)).norm() < 1e-12, "{f}");
    // Closing fast on a taut cord: the damper would push; the cord goes slack instead.
    assert_eq!(b.pull(&Vector3::new(1.5, 0.0, 0.0), &Vector3::new(-3.0, 0.0, 0.0)).force, Vector3::zeros());
}

#[test]
fn se3_holds_the_stretch_its_stiffness_predicts() {
    let r = registry();
    let sc = r.load(r.scenario("bungee_hover").unwrap()).unwrap();
    let run = sc.run(RunOptions::default()).unwrap();
    // m k_p,z (z_ref − z) = k s with z_ref − z = D − s, D = 1 m: s = 8/12 m, T = k s.
    let s = run.metrics.get("stretch_m").unwrap();
    assert!((s - 2.0 / 3.0).abs() < 1e-4, "stretch {s}");
    assert!((run.metrics.get("tension_n").unwrap() - 4.0 * s).abs() < 1e-6);
    // Under a stiffer cord the vehicle sits lower: the same balance.
    let stiff =
        r.load(&r.scenario("bungee_hover").unwrap().replace("stiffness = 4.0", "stiffness = 8.0")).unwrap();
    let s8 = stiff.run(RunOptions::default()).unwrap().metrics.get("stretch_m").unwrap();
    assert!((s8 - 0.5).abs() < 1e-4, "stretch {s8}");
}

#[test]
fn on_the_error_state_ekf_from_its_file_it_holds_the_same_stretch() {
    let r = registry();
    let text = r
        .scenario("bungee_hover")
        .unwrap()
        .replace("[reference]", "[estimator]\ntype = \"eskf\"\n[estimator.gnss]\nperiod = 0.2\n[reference]");
    let sc = r.load(&text).unwrap();
    assert_eq!(sc.file.estimator.kind, "eskf");
    let run = sc.run(RunOptions::default()).unwrap();
    assert_eq!(run.termination, hitch_sim::Termination::Completed);
    // The IMU feels the cord (its specific force includes the pull), so the filter tracks the
    // vehicle where the cord holds it; RTK fixes (2 cm vertical σ) bound the estimate's error.
    let s = run.metrics.get("stretch_m").unwrap();
    assert!((s - 2.0 / 3.0).abs() < 0.03, "stretch {s} on the ESKF");
}

#[test]
fn a_registry_of_the_bungee_alone_loads_it_and_knows_no_other_kind() {
    let r = Registry::empty().with(BungeeFamily);
    let sc = r.load(r.scenario("bungee_hover").unwrap()).unwrap();
    assert_eq!(sc.kind(), "bungee");
    let tether =
        "name = \"t\"\nduration = 1.0\n[plant]\nkind = \"tether\"\n[vehicle]\npreset = \"generic_1kg\"\n";
    let e = r.load(tether).unwrap_err().to_string();
    assert!(e.contains("\"tether\"") && e.contains("[\"bungee\"]"), "{e}");
    // Every generic stack fits it: it provides the vehicle's state.
    assert_eq!(r.fitting("bungee").unwrap().len(), hitch_scenario::stacks::GENERIC.len());
    // An unknown field in its section is named, with its line.
    let bad = r.scenario("bungee_hover").unwrap().replace("damping = 1.0", "dampign = 1.0");
    let e = r.load(&bad).unwrap_err().to_string();
    assert!(e.contains("dampign") && e.contains("line"), "{e}");
}

#[test]
fn in_the_matrix_every_generic_stack_holds_the_offset_its_stiffness_predicts() {
    let r = registry();
    let cases: Vec<_> =
        hitch_validation::matrix::cases(&r).into_iter().filter(|c| c.id.ends_with(".bungee")).collect();
    let ids: Vec<&str> = cases.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids.len(), 6, "{ids:?}");
    let out = std::env::temp_dir().join(format!("hitch-bungee-matrix-{}", std::process::id()));
    for case in cases.iter().filter(|c| c.id == "matrix.se3.bungee" || c.id == "matrix.freyja.bungee") {
        let res = hitch_validation::run_case(case, &out).unwrap();
        assert!(res.pass, "{}: {:?}", case.id, res.metrics);
        // The offset is checked against its closed form (the cord's pull at rest).
        assert!(case.criteria.iter().any(|c| c.metric == "hover_offset_dev_m"), "{}", case.id);
        let predicted = res.details["predicted_offset_m"]["hover"].as_f64().unwrap();
        if case.id == "matrix.se3.bungee" {
            // 8 e = 4 (1 − e): e = 1/3 m (the stretch 2/3 m of bungee.hover_stretch).
            assert!((predicted - 1.0 / 3.0).abs() < 1e-9, "{predicted}");
        } else {
            // Freyja's bias takes 3 m/s² of the 4 (1 − e) N pull: √10 e = 1 − 4 e.
            assert!((predicted - 1.0 / (10f64.sqrt() + 4.0)).abs() < 1e-9, "{predicted}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}
