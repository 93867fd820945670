//! Slung-load scenario files: the shipped files reproduce the validation cases flown through
//! the Rust API, the initial-state options do what they say, and each controller type flies.

use hitch_scenario::{RunOptions, Scenario};
use hitch_validation::scenarios::shipped;
use hitch_validation::slung::{Flown, fly};

fn load(name: &str) -> Scenario {
    Scenario::from_toml(shipped(name).unwrap()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn with(name: &str, from: &str, to: &str) -> Scenario {
    let text = shipped(name).unwrap().replace(from, to);
    assert_ne!(text, shipped(name).unwrap(), "{from:?} not in {name}");
    Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn metric(run: &hitch_sim::RunResult, k: &str) -> f64 {
    run.metrics.get(k).unwrap_or_else(|| panic!("no metric {k}"))
}

#[test]
fn the_step_files_reproduce_the_validation_cases_exactly() {
    // The same plant, controller stack, markers, seed and rates, built from the file by the
    // scenario loader and by hand in hitch-validation: the same run, to the last bit.
    for (file, which) in [("slung_step_load", Flown::Load), ("slung_step_quad", Flown::Quad)] {
        let run = load(file).run(RunOptions::default()).unwrap();
        let (case, loads) = fly(which, None).unwrap();
        for k in
            ["rms_swing_rad", "max_swing_rad", "rms_q_horizontal", "swing_settling_time_s", "min_tension_n"]
        {
            assert_eq!(metric(&run, k), metric(&case, k), "{file}: {k}");
        }
        let end = loads.last().unwrap().1;
        let final_err = (end - nalgebra::Vector3::new(1.0, 0.0, 1.5)).norm();
        assert_eq!(metric(&run, "final_load_err_m"), final_err, "{file}: final_load_err_m");
        assert!(metric(&run, "settling_time_5pct_s").is_finite(), "{file}: settles");
    }
}

#[test]
fn a_released_swing_dies_out_under_either_controller_and_the_load_comes_to_its_point() {
    // 20° of swing at t = 0 below a vehicle told to hold the load (or itself above it). The
    // load controller acts on the cable direction; the quadrotor controller holds the vehicle,
    // and its reaction to the cable damps the swing too (the load has no drag).
    let s = load("slung_swing_release");
    let q0 = s.setup::<hitch_scenario::SlungSetup>().unwrap().x0.q.vec();
    assert!((q0.z + 20f64.to_radians().cos()).abs() < 1e-12);
    assert!((q0.y.atan2(q0.x) - 30f64.to_radians()).abs() < 1e-12);
    let load_ctrl = s.run(RunOptions::default()).unwrap();
    let quad_ctrl =
        with("slung_swing_release", "type = \"load_backstepping\"", "type = \"quad_backstepping\"")
            .run(RunOptions::default())
            .unwrap();
    for (who, run) in [("load", &load_ctrl), ("quadrotor", &quad_ctrl)] {
        let max = metric(run, "max_swing_rad");
        assert!((max - 20f64.to_radians()).abs() < 1e-12, "{who}: the initial swing is the largest ({max})");
        let settle = metric(run, "swing_settling_time_s");
        assert!(settle < 4.5, "{who} controller: the swing settles into 2 deg at {settle} s");
        let err = metric(run, "final_load_err_m");
        assert!(err < 0.01, "{who} controller: the load ends {err} m from its point");
    }
    // The load controller's runs carry no vehicle-tracking metrics: its reference is the load's.
    assert!(load_ctrl.metrics.get("rms_pos_err_m").is_none());
    assert!(quad_ctrl.metrics.get("rms_pos_err_m").is_some());
}

#[test]
fn a_load_placed_nearer_than_the_cable_starts_slack_and_snaps_taut() {
    // The load 0.3 m below the vehicle on a 0.5 m cable: it falls freely while the vehicle,
    // its rotors set for both bodies, climbs; the gap closes no slower than the load's free fall
    // over 0.2 m and no faster than free fall plus the vehicle's largest climb acceleration.
    let s = with(
        "slung_swing_release",
        "initial_swing_deg = [20.0, 30.0]   # 20 deg off the vertical, towards 30 deg azimuth",
        "initial_load_position = [0.0, 0.0, 1.7]",
    );
    let x0 = s.setup::<hitch_scenario::SlungSetup>().unwrap().x0;
    assert!(!x0.taut);
    assert_eq!(x0.x_l, nalgebra::Vector3::new(0.0, 0.0, 1.7));
    let run = s.run(RunOptions::default()).unwrap();
    let taut: Vec<_> = run.events.iter().filter(|(_, e)| e.kind == "cable_taut").collect();
    assert!(!taut.is_empty(), "{:?}", run.events);
    let (t, e) = taut[0];
    let g = hitch_core::GRAVITY;
    let a_climb = s.params.max_rotor_thrust() * 4.0 / s.params.mass - g;
    let (t_slow, t_fast) = ((2.0 * 0.2 / g).sqrt(), (2.0 * 0.2 / (g + a_climb)).sqrt());
    assert!(t_fast <= *t && *t <= t_slow + 1e-3, "taut at {t} s, outside [{t_fast}, {t_slow}]");
    // The impulse: the reduced mass times the closing speed, which lies within the same bounds.
    let mu = 0.2 * 1.0 / 1.2;
    let j = e.payload.iter().find(|(k, _)| *k == "impulse_Ns").unwrap().1;
    let (j_lo, j_hi) = (mu * g * t, mu * (g + a_climb) * t);
    assert!(j_lo <= j && j <= j_hi, "impulse {j} N s, outside [{j_lo}, {j_hi}]");
    assert!(metric(&run, "slack_episodes") >= 1.0);
}

#[test]
fn every_slung_controller_type_flies_the_step_from_a_file() {
    // Each controller type the file names carries the load to the step's end (the geometric
    // controller on its own gains, the SE(3) controller on the medium-quad gains).
    for (kind, tol) in [
        ("load_backstepping", 0.01),
        ("load_hierarchical", 0.02),
        ("load_geometric", 0.02),
        ("quad_backstepping", 0.02),
        ("quad_hierarchical", 0.02),
        ("se3", 0.02),
    ] {
        let mut text = shipped("slung_step_load")
            .unwrap()
            .replace("type = \"load_backstepping\"", &format!("type = \"{kind}\""))
            .replace("load_feedback = \"markers\"", "load_feedback = \"truth\"");
        if kind == "load_geometric" {
            text = text.replace("control_period = 0.01", "control_period = 0.002");
        }
        let s = Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{kind}: {e}"));
        let run = s.run(RunOptions::default()).unwrap();
        let err = metric(&run, "final_load_err_m");
        assert!(err < tol, "{kind}: final load error {err} m ({:?})", run.metrics);
        if kind == "quad_hierarchical" {
            let (eps, bound) = (metric(&run, "epsilon"), metric(&run, "epsilon_bound_eq50"));
            assert!(bound > 0.0 && bound.is_finite(), "{bound}");
            assert_eq!(eps, 0.05);
        }
    }
}

#[test]
fn the_generic_wiring_flies_the_bare_vehicle_on_its_reference_and_holds_the_weight_with_an_offset() {
    let r = hitch_scenario::Registry::standard();
    let text = r.family("slung").unwrap().matrix().unwrap().scenario;
    assert!(text.contains("wiring = \"generic\""));
    let text = text.replace("duration = 30.0", "duration = 15.0");
    let fly = |text: &str| {
        let sc = r.load(&text.replace("[controller]", "[controller]\ntype = \"se3\"")).unwrap();
        let run = sc.run(RunOptions::default()).unwrap();
        *run.recorder.errors().values().last().unwrap()
    };
    // Generic: SE(3) on the bare 1 kg model, k_p,z = 8 s⁻², holds the 0.2 kg load's weight
    // 0.2 g / 8 = 0.245 m low.
    let generic = fly(&text);
    assert!((generic - 0.2 * hitch_core::GRAVITY / 8.0).abs() < 3e-3, "{generic}");
    // The family's own se3 carries the load's weight (model mass 1.2 kg): no offset.
    let family = fly(&text.replace("wiring = \"generic\"", ""));
    assert!(family < 3e-3, "{family}");
    // Only a generic stack has a generic wiring; the field takes two values.
    let e = r.load(&text.replace("[controller]", "[controller]\ntype = \"load_backstepping\"")).unwrap_err();
    assert!(e.to_string().contains("controller.wiring"), "{e}");
    assert!(e.to_string().contains("not a generic stack"), "{e}");
    let e = r
        .load(
            &text
                .replace("wiring = \"generic\"", "wiring = \"sideways\"")
                .replace("[controller]", "[controller]\ntype = \"se3\""),
        )
        .unwrap_err();
    assert!(e.to_string().contains("controller.wiring") && e.to_string().contains("sideways"), "{e}");
}
