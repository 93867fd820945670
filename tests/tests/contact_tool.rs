//! The contact tool in the harness: the operator flies the tool to the plate, presses, releases
//! and flies back, through the haptic master and the parallel position/force controller.

use hitch_scenario::families::contact::{ForceKey, Operator};
use hitch_validation::contact::stationary_object;

fn metric(run: &hitch_sim::RunResult, k: &str) -> f64 {
    run.metrics.get(k).unwrap_or_else(|| panic!("no metric {k}"))
}

#[test]
fn a_steady_press_is_tracked_without_error_and_the_release_lets_go() {
    // A constant 1 N press for 10 s: the PI loop leaves no steady error (what remains is the
    // sensor's 0.02 N noise and the propellers' 0.05 N ripple); every command stays in the
    // friction cone; the pull releases the plate and the operator flies the tip home.
    let op = Operator {
        press: vec![
            ForceKey { t: 0.0, force: [0.0, 0.0, 1.0] },
            ForceKey { t: 10.0, force: [0.0, 0.0, 1.0] },
        ],
        ..Operator::default()
    };
    let out = stationary_object(30.0, op, None).unwrap();
    let run = &out.run;
    assert_eq!(metric(run, "cone_violations"), 0.0);
    assert_eq!(metric(run, "contact_losses"), 0.0);
    assert_eq!(metric(run, "touchdowns"), 1.0, "{:?}", run.metrics);
    let detached = run.events.iter().filter(|(_, e)| e.kind == "tool_detach").count();
    assert_eq!(detached, 1, "{:?}", run.events);
    let t_c = run.events.iter().find(|(_, e)| e.kind == "tool_contact").unwrap().0;
    let late: Vec<f64> =
        out.force_errors.iter().filter(|(t, _)| *t > t_c + 6.0 && *t < t_c + 10.0).map(|e| e.1).collect();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    // Measured: 0.021 N over the 400 updates from 6 s to 10 s after touchdown.
    assert!(mean < 0.04, "settled force error {mean} N over {} updates", late.len());
    // Home: the tip at (0.5, 0, 0.85), the vehicle a tool's arm behind it.
    let end = out.final_position;
    let home = nalgebra::Vector3::new(0.0, 0.0, 0.65);
    assert!((end - home).norm() < 0.05, "ended at {end:?}");
}

#[test]
fn the_shipped_files_reproduce_the_validation_cases_exactly() {
    // The same plant, controller, operator, sensor, ripple and seed, built from the file by the
    // scenario loader and by hand in hitch-validation: the same run, to the last bit.
    use hitch_scenario::{RunOptions, Scenario};
    use hitch_validation::contact::{Setup, cart_operator, cart_scene, fly};
    let cart = Setup { scene: cart_scene(), ..Setup::plate() };
    let by_hand = [
        ("contact_stationary", stationary_object(60.0, Operator::paced(), None).unwrap().run),
        ("contact_cart", fly(&cart, 40.0, cart_operator(), None).unwrap().run),
    ];
    for (name, case) in by_hand {
        let s = Scenario::from_toml(hitch_validation::scenarios::shipped(name).unwrap()).unwrap();
        let run = s.run(RunOptions::default()).unwrap();
        for k in [
            "mean_abs_force_err_n",
            "max_abs_force_err_n",
            "max_free_flight_pos_err_m",
            "slip_distance_m",
            "cart_displacement_m",
            "touchdowns",
        ] {
            assert_eq!(metric(&run, k), metric(&case, k), "{name}: {k}");
        }
    }
}

#[test]
fn the_cases_gains_satisfy_the_papers_stability_conditions() {
    // Eqs. (34) and (39) for the force loop with the case's cascade and tool, and (41) for the
    // master device, as the case's report lists them.
    use hitch_control::force_control::{
        CascadeGains, ParallelForceControl, PositionCascade, ToolModel, master_stability,
    };
    use hitch_control::prelude::VehicleModel;
    use hitch_scenario::families::contact::MasterDevice;
    use hitch_validation::contact::{force_params, vehicle};
    let p = vehicle();
    let tool = hitch_dynamics::contact_tool::ToolParams::mohammadi2021();
    let model = VehicleModel::new(p.mass, p.inertia.diagonal()).unwrap();
    let cascade = PositionCascade::new(model, CascadeGains::for_inertia(&p.inertia.diagonal())).unwrap();
    let pfc = ParallelForceControl::new(cascade, force_params(&tool)).unwrap();
    for c in pfc.stability_checks(&ToolModel { stiffness: tool.stiffness }, &nalgebra::Vector3::x()) {
        assert!(c.holds(), "{c:?}");
    }
    let d = MasterDevice::default();
    let m = master_stability(d.k_p, d.k_d, d.k_hp, d.k_hd, d.mass, d.mass);
    assert!(m.holds(), "{m:?}");
}
