//! The registry from files: generic controllers fly the attached plants from a scenario file,
//! and agree with the same pairing built in Rust by the controller × plant matrix.

use hitch_scenario::{Registry, RunOptions, Scenario, TetherSetup};

/// The final position error of a run.
fn final_error(run: &hitch_sim::RunResult) -> f64 {
    run.recorder.errors().values().last().copied().unwrap()
}

/// `matrix.<ctrl>.<plant>`'s committed figure.
fn baseline(case: &str, metric: &str) -> f64 {
    let b = hitch_validation::baseline::Baseline::embedded().unwrap();
    *b.cases
        .get(case)
        .and_then(|m| m.get(metric))
        .unwrap_or_else(|| panic!("{case}.{metric} in the baseline"))
}

#[test]
fn se3_from_a_file_holds_the_tethered_vehicle_at_the_matrix_offset() {
    // The matrix's tether: the generic 1 kg quad held 2 m out at 60° on a still winch, its
    // steady 5 N pull a disturbance; SE(3) on medium_quad gains over the bare vehicle's model.
    let text = r#"
name = "tether_se3"
duration = 30.0
[plant]
kind = "tether"
[vehicle]
preset = "generic_1kg"
[controller]
type = "se3"
gains = "medium_quad"
drag_compensation = false
[tether]
[tether.reference]
type = "hold"
q = [2.0, 60.0, 0.0]
"#;
    let sc = Registry::standard().load(text).unwrap();
    assert_eq!(sc.kind(), "tether");
    assert!(!sc.setup::<TetherSetup>().unwrap().dfl, "a generic stack flies it");
    let run = sc.run(RunOptions::default()).unwrap();
    assert_eq!(run.termination, hitch_sim::Termination::Completed);
    // Without an integrator the pull holds the vehicle off its start by the closed-form offset
    // the matrix checks (0.675 m); the file's run is the matrix's, built another way.
    let want = baseline("matrix.se3.tether", "hover_final_err_m");
    let e = final_error(&run);
    assert!((e - want).abs() < 1e-6 * want, "{e} vs the matrix's {want}");
}

#[test]
fn cascade_from_a_file_steps_the_contact_vehicle_in_free_flight_as_the_matrix_does() {
    let text = r#"
name = "contact_cascade"
duration = 30.0
[plant]
kind = "contact"
[vehicle]
preset = "generic_1kg"
mass = 1.05
drag_quadratic = [0.0, 0.0, 0.0]
[controller]
type = "cascade"
gains = "medium_quad"
drag_compensation = false
[reference]
type = "step"
from = [0.0, 0.0, 2.0]
to = [1.0, 0.0, 2.0]
t0 = 1.0
duration = 3.0
[contact]
tip_start = [0.5, 0.0, 2.2]
[contact.tool]
d = [0.5, 0.0, 0.2]
[[contact.surfaces]]   # far away: free flight
center = [50.0, 0.0, 2.0]
half_extents = [0.01, 0.1, 0.1]
"#;
    let sc = Scenario::from_toml(text).unwrap();
    let run = sc.run(RunOptions::default()).unwrap();
    assert_eq!(run.termination, hitch_sim::Termination::Completed);
    let want = baseline("matrix.cascade.contact", "step_rms_err_m");
    let rms = run.metrics.get("rms_pos_err_m").unwrap();
    assert!((rms - want).abs() < 1e-6 * want, "{rms} vs the matrix's {want}");
    assert!(final_error(&run) < 1e-9, "settled on the step's end");
    // The contact probe scores the run: never in contact.
    assert_eq!(run.metrics.get("contact_time_s"), Some(0.0), "{:?}", run.metrics);
}
