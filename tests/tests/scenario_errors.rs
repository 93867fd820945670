//! Malformed scenario files give a clear error (field, value, valid range) and never panic.

use hitch_core::Trajectory;
use hitch_scenario::Scenario;

const GOOD: &str = r#"
name = "t"
duration = 2.0
[rates]
physics_dt = 0.001
control_period = 0.01
[vehicle]
preset = "generic_1kg"
[reference]
type = "hover"
position = [0.0, 0.0, 1.0]
"#;

fn err(text: &str) -> String {
    match std::panic::catch_unwind(|| Scenario::from_toml(text)) {
        Ok(Ok(_)) => panic!("accepted a bad scenario:\n{text}"),
        Ok(Err(e)) => e.to_string(),
        Err(_) => panic!("panicked on:\n{text}"),
    }
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "error `{msg}` does not mention `{p}`");
    }
}

#[test]
fn the_good_file_loads() {
    let s = Scenario::from_toml(GOOD).unwrap();
    assert_eq!(s.params.mass, 1.0);
}

#[test]
fn missing_field() {
    let m = err(&GOOD.replace("duration = 2.0\n", ""));
    assert_mentions(&m, &["missing field", "duration"]);
}

#[test]
fn negative_mass() {
    let m = err(&GOOD.replace("preset = \"generic_1kg\"", "preset = \"generic_1kg\"\nmass = -1.0"));
    assert_mentions(&m, &["vehicle.mass", "-1", "> 0"]);
}

#[test]
fn nan_value() {
    let m =
        err(&GOOD.replace("radius", "x").replace("position = [0.0, 0.0, 1.0]", "position = [0.0, nan, 1.0]"));
    assert_mentions(&m, &["reference.position[1]", "NaN", "finite"]);
    let m = err(&GOOD.replace("duration = 2.0", "duration = nan"));
    assert_mentions(&m, &["duration", "NaN"]);
}

#[test]
fn control_period_not_dividing_the_physics_step() {
    let m = err(&GOOD.replace("control_period = 0.01", "control_period = 0.0125"));
    assert_mentions(&m, &["rates.control_period", "0.0125", "multiple of the physics step", "0.001"]);
    let m = err(&GOOD.replace("control_period = 0.01", "control_period = 0.0005"));
    assert_mentions(&m, &["rates.control_period", "0.0005"]);
}

#[test]
fn unknown_key() {
    let m = err(&GOOD.replace("preset = \"generic_1kg\"", "preset = \"generic_1kg\"\nmasss = 1.0"));
    assert_mentions(&m, &["unknown field", "masss"]);
    let m = err(&format!("{GOOD}\n[turbo]\nboost = 1\n"));
    assert_mentions(&m, &["unknown field", "turbo"]);
}

#[test]
fn wrong_type() {
    let m = err(&GOOD.replace("duration = 2.0", "duration = \"long\""));
    assert_mentions(&m, &["duration", "invalid type", "string"]);
    let m = err(&GOOD.replace("position = [0.0, 0.0, 1.0]", "position = [0.0, 1.0]"));
    assert_mentions(&m, &["position", "3"]);
}

#[test]
fn bad_enumerations_and_ranges() {
    assert_mentions(&err(&GOOD.replace("generic_1kg", "jumbo")), &["vehicle.preset", "jumbo", "crazyflie"]);
    assert_mentions(&err(&GOOD.replace("type = \"hover\"", "type = \"spiral\"")), &["spiral", "hover"]);
    assert_mentions(
        &err(&GOOD.replace("position = [0.0, 0.0, 1.0]", "position = [0.0, 0.0, 1.0]\nradius = 2.0")),
        &["reference.radius", "hover", "position"],
    );
    assert_mentions(
        &err(&GOOD.replace("position = [0.0, 0.0, 1.0]", "")),
        &["reference.position", "missing"],
    );
    assert_mentions(
        &err(&format!("{GOOD}\n[controller]\ntype = \"pid\"\n")),
        &["controller.type", "pid", "se3"],
    );
    assert_mentions(
        &err(&format!("{GOOD}\n[limits]\nmax_tilt_deg = 500.0\n")),
        &["limits.max_tilt_deg", "500", "[1, 180]"],
    );
    assert_mentions(
        &err(&format!("{GOOD}\n[estimator]\ntype = \"mocap_imu\"\n[estimator.imu]\nperiod = 0.0033\n")),
        &["estimator.imu.period", "0.0033"],
    );
    assert_mentions(
        &err(&GOOD
            .replace("preset = \"generic_1kg\"", "preset = \"generic_1kg\"\ninertia = [0.01, 0.01, 0.5]")),
        &["vehicle.inertia", "I1 + I2 >= I3"],
    );
    assert_mentions(
        &err(&format!(
            "{GOOD}\n[[forces]]\ntype = \"pulse\"\nt0 = 1.0\nduration = -2.0\nforce = [1.0, 0.0, 0.0]\n"
        )),
        &["forces[0].duration", "-2"],
    );
    assert_mentions(
        &err(&format!("{GOOD}\n[wind]\nvelocity = [1.0, 0.0, 0.0]\n[wind.dryden]\nheight = 5.0\n")),
        &["wind.dryden", "sigma + length", "height + wind20"],
    );
}

#[test]
fn every_shipped_scenario_loads() {
    for (name, text) in hitch_validation::scenarios::SHIPPED {
        let s = Scenario::from_toml(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&s.file.name, name);
    }
}

#[test]
fn a_missing_file_is_an_io_error_naming_the_path() {
    let e = Scenario::load(std::path::Path::new("/nonexistent/dir/s.toml")).unwrap_err().to_string();
    assert_mentions(&e, &["/nonexistent/dir/s.toml"]);
}

#[test]
fn a_vehicle_that_cannot_lift_itself_is_rejected_with_its_thrust_to_weight() {
    let text = "name = \"heavy\"\nduration = 1.0\n[vehicle]\npreset = \"generic_1kg\"\nmass = 500.0\n[reference]\ntype = \"hover\"\nposition = [0.0, 0.0, 1.0]\n";
    let e = hitch_scenario::Scenario::from_toml(text).unwrap_err().to_string();
    assert!(
        e.contains("`vehicle.mass` = 500 kg")
            && e.contains("thrust-to-weight 0.")
            && e.contains("cannot lift"),
        "{e}"
    );
}

#[test]
fn a_duration_no_one_means_is_rejected_with_its_step_count() {
    let text = "name = \"long\"\nduration = 1e300\n[vehicle]\npreset = \"generic_1kg\"\n[reference]\ntype = \"hover\"\nposition = [0.0, 0.0, 1.0]\n";
    let sc = hitch_scenario::Scenario::from_toml(text).unwrap();
    let e = sc.run(hitch_scenario::RunOptions::default()).unwrap_err().to_string();
    assert!(e.contains("duration") && e.contains("physics steps") && e.contains("max_steps"), "{e}");
}

const AIDED: &str = "\n[estimator]\ntype = \"mocap_imu\"\n[estimator.mocap]\nperiod = 0.02\n[estimator.gnss]\nperiod = 0.1\nlatency = 0.1\ndropout = 0.1\n[estimator.gnss.receiver]\nhorizontal_std = 0.02\n";

#[test]
fn sensor_sections_are_the_sensors_own_parameters_checked_by_name() {
    // A typo in a sensor section is an unknown field with its line, not a silent default.
    let e =
        err(&format!("{GOOD}\n[estimator]\ntype = \"mocap_imu\"\n[estimator.mocap]\npositon_std = 0.002\n"));
    assert_mentions(&e, &["positon_std", "line", "position_std"]);
    assert_mentions(
        &err(&format!("{GOOD}\n[estimator]\ntype = \"mocap_imu\"\n[estimator.mocap]\nlatency = -0.1\n")),
        &["estimator.mocap.latency", "-0.1"],
    );
    assert_mentions(
        &err(&format!("{GOOD}{}", AIDED.replace("dropout = 0.1", "dropout = 1.5"))),
        &["estimator.gnss.dropout", "1.5"],
    );
    assert_mentions(
        &err(&format!("{GOOD}{}", AIDED.replace("horizontal_std = 0.02", "horizontal_std = -1.0"))),
        &["estimator.gnss.receiver.horizontal_std", "-1"],
    );
    assert_mentions(
        &err(&format!("{GOOD}{}", AIDED.replace("period = 0.1", "period = 0.0005"))),
        &["estimator.gnss.period", "0.0005"],
    );
    // The ESKF needs a GNSS receiver; a compass only works with it.
    assert_mentions(&err(&format!("{GOOD}\n[estimator]\ntype = \"eskf\"\n")), &["estimator.gnss", "eskf"]);
    assert_mentions(
        &err(&format!("{GOOD}\n[estimator]\ntype = \"mocap_imu\"\n[estimator.compass]\nstd = 0.05\n")),
        &["estimator.compass", "eskf"],
    );
    assert_mentions(
        &err(&format!(
            "{GOOD}\n[estimator]\ntype = \"eskf\"\n[estimator.gnss]\n[estimator.imu]\naccel_noise_density = -0.1\n"
        )),
        &["estimator.imu.accel_noise_density", "-0.1"],
    );
    assert_mentions(
        &err(&format!("{GOOD}\n[estimator]\ntype = \"eskf\"\ngate_probability = 1.2\n[estimator.gnss]\n")),
        &["estimator.gate_probability", "1.2"],
    );
    // The ESKF's prior and its drawn initial error; the IMU's turn-on biases; a planted outlier.
    assert_mentions(
        &err(&format!("{GOOD}\n[estimator]\ntype = \"mocap_imu\"\ninitial_error = true\n")),
        &["estimator.initial_error", "eskf"],
    );
    assert_mentions(
        &err(&format!(
            "{GOOD}\n[estimator]\ntype = \"eskf\"\ninitial_std = [0.05, 0.05, 0.0, 0.05, 0.005]\n[estimator.gnss]\n"
        )),
        &["estimator.initial_std[2]", "0"],
    );
    assert_mentions(
        &err(&format!(
            "{GOOD}\n[estimator]\ntype = \"eskf\"\n[estimator.gnss]\n[estimator.imu]\ngyro_bias_std = -0.01\n"
        )),
        &["estimator.imu.gyro_bias_std", "-0.01"],
    );
    assert_mentions(
        &err(&format!(
            "{GOOD}\n[estimator]\ntype = \"eskf\"\n[estimator.gnss]\n[estimator.gnss.receiver]\noutlier_at = nan\n"
        )),
        &["estimator.gnss.receiver.outlier_at", "NaN"],
    );
    // Freyja: a non-positive-definite R, an observer period that is not a multiple of the
    // control period, an unstabilisable design (no weight on the heading integrator).
    assert_mentions(
        &err(&format!("{GOOD}\n[controller]\ntype = \"freyja\"\nr = [0.8, 0.8, 0.0, 1.0]\n")),
        &["controller.r[2]", "R ≻ 0"],
    );
    assert_mentions(
        &err(&format!("{GOOD}\n[controller]\ntype = \"freyja\"\n[controller.observer]\nperiod = 0.015\n")),
        &["controller.observer.period", "0.015", "rates.control_period"],
    );
    assert_mentions(
        &err(&format!(
            "{GOOD}\n[controller]\ntype = \"freyja\"\nq = [1.0, 1.0, 8.0, 0.01, 0.01, 0.1, 0.0]\n"
        )),
        &["controller", "no stabilising solution"],
    );
    assert_mentions(
        &err(&format!(
            "{GOOD}\n[controller]\ntype = \"freyja\"\n[controller.observer]\nmeasurement_noise = [0.2, -0.3]\n"
        )),
        &["controller.observer.measurement_noise[1]", "-0.3"],
    );
    assert_mentions(
        &err(&format!("{GOOD}\n[plant]\nkind = \"blimp\"\n")),
        &["plant.kind", "blimp", "multirotor"],
    );
}

#[test]
fn a_scenario_with_an_rtk_gnss_aiding_the_mocap_filter_flies() {
    let s = Scenario::from_toml(&format!("{GOOD}{AIDED}")).unwrap();
    assert_eq!(s.file.estimator.gnss.as_ref().unwrap().receiver.horizontal_std, 0.02);
    // Unset receiver fields take the RTK defaults (the Freyja paper's 2 cm / 3 cm).
    assert_eq!(s.file.estimator.gnss.as_ref().unwrap().receiver.vertical_std, 0.03);
    let out = s.run(hitch_scenario::RunOptions::default()).unwrap();
    assert_eq!(out.termination, hitch_sim::Termination::Completed);
    // Hovering on 1 mm mocap at 50 Hz and 2 cm GNSS at 10 Hz, 100 ms late, 10 % lost: measured
    // 0.5 mm RMS over 10 s (`hitch run`), the mocap-only hover 0.4 mm; 1.5 mm is 3x that.
    let rms = out.metrics.get("rms_pos_err_m").unwrap();
    assert!(rms < 1.5e-3, "{rms}");
}

const TETHER: &str = r#"
name = "t"
duration = 2.0
[rates]
physics_dt = 0.001
control_period = 0.001
[plant]
kind = "tether"
[vehicle]
preset = "tognon_tether"
actuation = "ideal"
[controller]
type = "tether_dfl"
[tether]
winch_inertia = 0.15
winch_radius = 0.2
steady_link_force = 5.0
[tether.reference]
type = "hold"
q = [2.0, 60.0, 0.0]
[tether.score]
transient = 0.5
fit_window = [0.0, 1.0]
"#;

#[test]
fn tether_files_name_the_bad_field_value_and_range() {
    let s = Scenario::from_toml(TETHER).unwrap();
    let out = s.run(Default::default()).unwrap();
    // Held still on a resting platform: on the reference, with the designed steady link force.
    assert!(out.metrics.get("max_l_err_m").unwrap() < 1e-9);
    assert!((out.metrics.get("min_link_force_n").unwrap() - 5.0).abs() < 1e-9);
    // A start at l <= 0 (through the offset from the reference's start).
    let m = err(&TETHER
        .replace("steady_link_force = 5.0", "steady_link_force = 5.0\ninitial_offset = [-2.5, 0.0, 0.0]"));
    assert_mentions(&m, &["tether.initial_offset", "[0]", "-0.5", "> 0"]);
    // |δ| >= 90° at the start.
    let m = err(&TETHER.replace("q = [2.0, 60.0, 0.0]", "q = [2.0, 60.0, 95.0]"));
    assert_mentions(&m, &["tether.reference.q[2]", "95", "(-90, 90) deg"]);
    // Non-positive winch inertia and radius.
    let m = err(&TETHER.replace("winch_inertia = 0.15", "winch_inertia = 0.0"));
    assert_mentions(&m, &["winch_inertia", "0", "> 0"]);
    let m = err(&TETHER.replace("winch_radius = 0.2", "winch_radius = -0.2"));
    assert_mentions(&m, &["winch_radius", "-0.2", "> 0"]);
    // Poles outside the open left half-plane.
    let m =
        err(&TETHER
            .replace("type = \"tether_dfl\"", "type = \"tether_dfl\"\npoles = [-0.5, -1.0, 0.5, -2.0]"));
    assert_mentions(&m, &["controller.poles[2]", "0.5", "< 0"]);
    let m = err(&TETHER.replace("type = \"tether_dfl\"", "type = \"tether_dfl\"\nyaw_poles = [-0.5, 0.0]"));
    assert_mentions(&m, &["controller.yaw_poles[1]", "open left half-plane"]);
    // A tether controller on the multirotor, a multirotor controller on the tether.
    let m = err(&TETHER.replace("kind = \"tether\"", "kind = \"multirotor\""));
    assert_mentions(
        &m,
        &["tether", "absent for plant.kind = \"multirotor\"", "read by plant.kind = \"tether\""],
    );
    // A generic controller flies the tethered vehicle from a file (on its [reference], or
    // holding its start); the tether controller's own options are then refused by name.
    let generic = TETHER.replace("type = \"tether_dfl\"", "type = \"se3\"");
    let sc = Scenario::from_toml(&generic).unwrap();
    assert!(!sc.setup::<hitch_scenario::TetherSetup>().unwrap().dfl);
    assert_eq!(sc.reference.eval(0.0).p, sc.initial.p_w, "it holds where the link starts it");
    let m = err(&format!("{generic}\n[tether.state_noise]\nposition_std = 0.01\n"));
    assert_mentions(&m, &["tether.state_noise", "tether_dfl", "\"se3\""]);
    // The winch torque and its design target are exclusive; a plan whose winch cannot hold
    // still inside the force bounds is refused.
    let m = err(&TETHER.replace("steady_link_force = 5.0", "steady_link_force = 5.0\nwinch_torque = -1.0"));
    assert_mentions(&m, &["tether.winch_torque", "steady_link_force"]);
    let plan = TETHER.replace(
        "type = \"hold\"\nq = [2.0, 60.0, 0.0]",
        "type = \"plan\"\nwaypoints = [[0.5, 40.0, 0.0], [2.0, 60.0, 0.0]]\ndurations = [4.0]\nf_min = 6.0\nf_max = 8.0",
    );
    let m = err(&plan);
    assert_mentions(&m, &["winch_torque", "[6, 8] N"]);
    let m =
        err(&TETHER.replace("[tether.reference]", "[tether.platform]\ntype = \"ship\"\n[tether.reference]"));
    assert_mentions(&m, &["tether.platform.type", "\"ship\"", "ship_deck"]);
}

const SLUNG: &str = r#"
name = "s"
duration = 1.0
[plant]
kind = "slung"
[vehicle]
preset = "generic_1kg"
[controller]
type = "load_backstepping"
[slung]
load_mass = 0.2
cable_length = 0.5
[slung.reference]
type = "hover"
position = [0.0, 0.0, 1.5]
"#;

#[test]
fn slung_files_name_the_bad_field_value_and_range() {
    let s = Scenario::from_toml(SLUNG).unwrap();
    // The vehicle starts a cable's length above the load's point, the load hanging still.
    assert_eq!(s.initial.p_w, nalgebra::Vector3::new(0.0, 0.0, 2.0));
    // Non-positive cable length and load mass.
    let m = err(&SLUNG.replace("cable_length = 0.5", "cable_length = -0.5"));
    assert_mentions(&m, &["slung.cable_length", "-0.5", "> 0"]);
    let m = err(&SLUNG.replace("load_mass = 0.2", "load_mass = 0.0"));
    assert_mentions(&m, &["slung.load_mass", "0", "> 0"]);
    // A vehicle mass that is not positive is the vehicle's error.
    let m = err(&SLUNG.replace("preset = \"generic_1kg\"", "preset = \"generic_1kg\"\nmass = 0.0"));
    assert_mentions(&m, &["vehicle.mass", "> 0"]);
    // A load farther from the vehicle than the cable is long.
    let m =
        err(&SLUNG
            .replace("cable_length = 0.5", "cable_length = 0.5\ninitial_load_position = [0.0, 0.0, 1.4]"));
    assert_mentions(
        &m,
        &["slung.initial_load_position", "0.6000 m from the vehicle", "within the cable length, 0.5 m"],
    );
    // A slack start on the taut-only model; a tilt and a position together; a tilt of 95°.
    let m = err(&SLUNG.replace(
        "cable_length = 0.5",
        "cable_length = 0.5\nhybrid = false\ninitial_load_position = [0.0, 0.0, 1.7]",
    ));
    assert_mentions(&m, &["slung.initial_load_position", "hybrid = false"]);
    let m = err(&SLUNG.replace(
        "cable_length = 0.5",
        "cable_length = 0.5\ninitial_swing_deg = [10.0, 0.0]\ninitial_load_position = [0.0, 0.0, 1.5]",
    ));
    assert_mentions(&m, &["slung.initial_load_position", "initial_swing_deg"]);
    let m = err(&SLUNG.replace("cable_length = 0.5", "cable_length = 0.5\ninitial_swing_deg = [95.0, 0.0]"));
    assert_mentions(&m, &["slung.initial_swing_deg[0]", "95", "[0, 90) deg"]);
    // Gains: a name the controller does not have, a negative gain, a vector for a scalar.
    let m = err(&format!("{SLUNG}[slung.gains]\nepsilon = 0.1\n"));
    assert_mentions(&m, &["slung.gains.epsilon", "\"kp\"", "load_backstepping"]);
    let m = err(&format!("{SLUNG}[slung.gains]\nkp = -6.0\n"));
    assert_mentions(&m, &["slung.gains.kp", "-6", "> 0"]);
    let m = err(&format!("{SLUNG}[slung.gains]\nkp = [1.0, 2.0, 3.0]\n"));
    assert_mentions(&m, &["slung.gains.kp", "a number"]);
    let m = err(&format!("{SLUNG}[slung.gains]\nrate_gain = [20.0, 0.0, 10.0]\n"));
    assert_mentions(&m, &["slung.gains.rate_gain[1]", "> 0"]);
    // The markers' noise and feedback kind.
    let m = err(&format!("{SLUNG}[slung.markers]\nposition_std = -0.001\n"));
    assert_mentions(&m, &["slung.markers.position_std", "-0.001"]);
    let m = err(&SLUNG.replace("cable_length = 0.5", "cable_length = 0.5\nload_feedback = \"vicon\""));
    assert_mentions(&m, &["slung.load_feedback", "\"vicon\"", "\"markers\" or \"truth\""]);
    // The load's trajectory.
    let m = err(&SLUNG.replace("type = \"hover\"", "type = \"lemniscate\""));
    assert_mentions(&m, &["slung.reference.type", "\"lemniscate\"", "figure_eight"]);
    let m = err(&SLUNG.replace(
        "type = \"hover\"\nposition = [0.0, 0.0, 1.5]",
        "type = \"circle\"\ncenter = [0.0, 0.0, 1.5]\nradius = 1.0",
    ));
    assert_mentions(&m, &["slung.reference.speed", "missing", "circle"]);
    // Controller and plant pairings, and sections that do not apply.
    let m = err(&SLUNG.replace("kind = \"slung\"", "kind = \"multirotor\""));
    assert_mentions(&m, &["slung", "read by plant.kind = \"slung\""]);
    let no_slung =
        SLUNG.split("[slung]").next().unwrap().replace("kind = \"slung\"", "kind = \"multirotor\"");
    let m = err(&format!("{no_slung}[reference]\ntype = \"hover\"\nposition = [0.0, 0.0, 1.0]\n"));
    assert_mentions(&m, &["controller.type", "\"load_backstepping\"", "slung_load", "multirotor", "\"se3\""]);
    let m = err(SLUNG.split("[slung]").next().unwrap());
    assert_mentions(&m, &["slung", "missing", "[slung] section"]);
    // A generic stack the slung family does not wire its own way flies the vehicle on its
    // [reference] (here: holding its start), the load a disturbance.
    let sc =
        Scenario::from_toml(&SLUNG.replace("type = \"load_backstepping\"", "type = \"cascade\"")).unwrap();
    assert_eq!(sc.reference.eval(0.0).p, sc.initial.p_w);
    let m = err(&SLUNG.replace("type = \"load_backstepping\"", "type = \"tether_dfl\""));
    assert_mentions(&m, &["controller.type", "\"tether_dfl\""]);
    let m = err(&format!("{SLUNG}[reference]\ntype = \"hover\"\nposition = [0.0, 0.0, 1.0]\n"));
    assert_mentions(&m, &["reference", "absent for the slung plant", "[slung.reference]"]);
    let m = err(&format!("{SLUNG}[initial]\nposition = [0.0, 0.0, 1.0]\n"));
    assert_mentions(&m, &["initial", "absent for the slung plant"]);
    let m = err(&format!("{SLUNG}[estimator]\ntype = \"mocap_imu\"\n"));
    assert_mentions(&m, &["estimator.type", "\"truth\" for the slung plant"]);
    let m = err(
        &SLUNG.replace("duration = 1.0", "duration = 1.0\n[rates]\nintegrator = \"semi_implicit_euler\"")
    );
    assert_mentions(&m, &["rates.integrator", "\"rk4\" for the slung plant"]);
}

#[test]
fn contact_files_name_the_bad_field_value_and_range() {
    let good = hitch_validation::scenarios::shipped("contact_stationary").unwrap();
    assert!(Scenario::from_toml(good).is_ok());
    // A tool tip inside the plate at the start.
    let m = err(&good.replace("tip_start = [0.5, 0.0, 0.85]", "tip_start = [1.005, 0.0, 0.85]"));
    assert_mentions(
        &m,
        &["`contact.tip_start` = [1.005, 0.0, 0.85]", "0.0050 m inside surface 0", "outside every surface"],
    );
    // Negative stiffness and friction.
    let m =
        err(&good.replace("d = [0.5, 0.0, 0.2]", "d = [0.5, 0.0, 0.2]\nstiffness = [500.0, -1.0, 200.0]"));
    assert_mentions(&m, &["contact.tool.stiffness[1]", "-1", "> 0"]);
    let m = err(&good.replace("d = [0.5, 0.0, 0.2]", "d = [0.5, 0.0, 0.2]\nmu_s = -0.3"));
    assert_mentions(&m, &["contact.tool.mu_s", "-0.3", "> 0"]);
    // A press beyond what the controller may command.
    let m =
        err(&good.replace("{ t = 5.0, force = [0.0, 0.0, 1.0] }", "{ t = 5.0, force = [0.0, 0.0, 30.0] }"));
    assert_mentions(&m, &["contact.operator.press[1].force", "30.000 N", "at most 6.000 N"]);
    // A negative integral gain, a cart-mounted plate without a cart.
    let m = err(&good.replace("kif = [0.15, 0.15, 0.3]", "kif = [0.15, -0.15, 0.3]"));
    assert_mentions(&m, &["contact.force.kif[1]", "-0.15"]);
    let m = err(&good.replace(
        "half_extents = [0.01, 0.075, 0.075]",
        "half_extents = [0.01, 0.075, 0.075]\non_cart = true",
    ));
    assert_mentions(&m, &["contact.surfaces[0].on_cart", "unless a cart is given"]);
    // Pairings.
    // A generic stack flies the contact vehicle from a file; the force controller is the
    // contact plant's alone.
    let sc = Scenario::from_toml(&good.replace("type = \"parallel_force\"", "type = \"se3\"")).unwrap();
    assert_eq!(sc.reference.eval(0.0).p, sc.initial.p_w);
    let m = err(&good.replace("kind = \"contact\"", "kind = \"multirotor\""));
    assert_mentions(&m, &["contact", "read by plant.kind = \"contact\""]);
    let m = err(&format!("{good}\n[reference]\ntype = \"hover\"\nposition = [0.0, 0.0, 1.0]\n"));
    assert_mentions(&m, &["reference", "absent for the contact plant"]);
}

/// Every field path of `v` (tables and leaves, array indices dropped: `contact.surfaces.yaw_deg`).
fn paths(v: &toml::Value, prefix: &str, out: &mut std::collections::BTreeSet<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                out.insert(p.clone());
                paths(x, &p, out);
            }
        }
        toml::Value::Array(a) => a.iter().for_each(|x| paths(x, prefix, out)),
        _ => {}
    }
}

/// Every numeric leaf of `v` as a path of keys and indices.
fn numeric_leaves(v: &toml::Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                at.push(k.clone());
                numeric_leaves(x, at, out);
                at.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                at.push(format!("[{i}]"));
                numeric_leaves(x, at, out);
                at.pop();
            }
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => out.push(at.clone()),
        _ => {}
    }
}

fn set_leaf(v: &mut toml::Value, path: &[String], x: toml::Value) {
    let mut cur = v;
    for k in path {
        cur = match k.strip_prefix('[').and_then(|k| k.strip_suffix(']')) {
            Some(i) => &mut cur.as_array_mut().unwrap()[i.parse::<usize>().unwrap()],
            None => cur.get_mut(k).unwrap(),
        };
    }
    *cur = x;
}

/// The fields an error names (`invalid `tether.max_azimuth_deg` = …`), indices dropped.
fn named_fields(msg: &str) -> Vec<String> {
    msg.match_indices("invalid `")
        .filter_map(|(i, m)| {
            let rest = &msg[i + m.len()..];
            rest.find('`').map(|j| {
                let mut f = rest[..j].to_string();
                while let (Some(a), Some(b)) = (f.find('['), f.find(']')) {
                    f.replace_range(a..=b, "");
                }
                f
            })
        })
        .collect()
}

#[test]
fn every_numeric_field_of_every_family_when_bad_is_named_as_the_file_names_it() {
    // Each family's scenario with every default written out (the common sections and the
    // family's own), each number in turn made NaN, infinite, negative, zero or huge: whatever
    // the loader refuses, it names a field the file format has (never the plant's or the
    // harness's internal name, in the file's units), and it never panics.
    let registry = hitch_scenario::Registry::standard();
    let (mut checked, mut wrong) = (0, std::collections::BTreeSet::<String>::new());
    for name in ["hover", "tether_case_a", "slung_step_load", "contact_stationary"] {
        let sc = registry.load(hitch_validation::scenarios::shipped(name).unwrap()).unwrap();
        let mut full = toml::Value::try_from(&sc.file).unwrap();
        if let (Some(section), Some(value)) = (sc.family.section(), sc.setup.section()) {
            full.as_table_mut().unwrap().insert(section.to_string(), value);
        }
        let mut known = std::collections::BTreeSet::new();
        paths(&full, "", &mut known);
        let mut leaves = Vec::new();
        numeric_leaves(&full, &mut Vec::new(), &mut leaves);
        assert!(leaves.len() > 40, "{name}: {} numbers", leaves.len());
        for leaf in &leaves {
            for bad in [f64::NAN, f64::INFINITY, -1.0, 0.0, 1e12] {
                let mut v = full.clone();
                let is_int = matches!(
                    leaf.iter().try_fold(&full, |c, k| {
                        match k.strip_prefix('[').and_then(|k| k.strip_suffix(']')) {
                            Some(i) => c.as_array().and_then(|a| a.get(i.parse::<usize>().ok()?)),
                            None => c.get(k),
                        }
                    }),
                    Some(toml::Value::Integer(_))
                );
                if is_int && !bad.is_finite() {
                    continue;
                }
                let x = if is_int { toml::Value::Integer(bad as i64) } else { toml::Value::Float(bad) };
                set_leaf(&mut v, leaf, x);
                let text = toml::to_string(&v).unwrap();
                let r = std::panic::catch_unwind(|| registry.load(&text).map(|_| ()));
                let at = leaf.join(".").replace(".[", "[");
                match r {
                    Err(_) => panic!("{name}: `{at}` = {bad} panicked"),
                    Ok(Ok(())) => {}
                    Ok(Err(e)) => {
                        let msg = e.to_string();
                        for f in named_fields(&msg) {
                            if !known.contains(&f) {
                                wrong.insert(format!("{name}: `{at}` = {bad}: names `{f}`: {msg}"));
                            }
                        }
                    }
                }
                checked += 1;
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "errors naming fields the file does not have:\n{}",
        wrong.into_iter().collect::<Vec<_>>().join("\n")
    );
    assert!(checked > 1000, "{checked} files checked");
}

#[test]
fn the_fields_an_error_names_are_the_files_in_the_files_units() {
    // Issue "Campaigns and files that never lie": each of these was reported by an internal
    // name (`aux.tether_coordinates.period`, `aux.slung_load.period`,
    // `contact.surfaces[0].pose.rotation`, `tether.max_azimuth = 3.49 rad`).
    let dt = "whole multiple of the physics step dt = 0.001 s";
    let m =
        err(&TETHER.replace("steady_link_force = 5.0", "steady_link_force = 5.0\nencoder_period = 0.0015"));
    assert_mentions(&m, &["`tether.encoder_period` = 0.0015 s", dt]);
    let m = err(&SLUNG.replace("cable_length = 0.5", "cable_length = 0.5\nmarkers_period = 0.0015"));
    assert_mentions(&m, &["`slung.markers_period` = 0.0015 s", dt]);
    let m =
        err(&TETHER.replace("steady_link_force = 5.0", "steady_link_force = 5.0\nmax_azimuth_deg = 200.0"));
    assert_mentions(&m, &["`tether.max_azimuth_deg` = 200", "(0, 90) deg"]);
    let contact = hitch_validation::scenarios::shipped("contact_stationary").unwrap();
    let at = contact.find("[[contact.surfaces]]").expect("a surface");
    let nan_yaw = format!("{}[[contact.surfaces]]\nyaw_deg = nan{}", &contact[..at], &contact[at + 20..]);
    let m = err(&nan_yaw);
    assert_mentions(&m, &["`contact.surfaces[0].yaw_deg` = NaN", "a finite number"]);
}

#[test]
fn a_load_or_a_pull_the_vehicle_cannot_hold_with_room_to_steer_is_refused_with_its_figures() {
    // Issue "Campaigns and files that never lie": load_mass = 1e6 flew (and "completed").
    // The 1 kg vehicle's four rotors give 19.6 N at most; hovering may take 90 % of it.
    let m = err(&SLUNG.replace("load_mass = 0.2", "load_mass = 1e6"));
    assert_mentions(
        &m,
        &[
            "`slung.load_mass` = 1000000 kg",
            "hovering with the load needs",
            "of the vehicle's 19.6",
            "at most 90 %",
        ],
    );
    // 0.8 kg: (1 + 0.8) 9.80665 = 17.65 N = 90.06 % of 19.6 N, just over.
    let m = err(&SLUNG.replace("load_mass = 0.2", "load_mass = 0.8"));
    assert_mentions(&m, &["17.65 N", "90 %"]);
    assert!(Scenario::from_toml(&SLUNG.replace("load_mass = 0.2", "load_mass = 0.75")).is_ok());
    // The tether's steady pull on top of the weight, along the link toward the winch.
    // The contact tool's largest force command, on top of the weight (a surface may face down).
    let contact = hitch_validation::scenarios::shipped("contact_stationary").unwrap();
    let m = err(&contact.replace("[contact.force]           #", "[contact.force]\nmax_force = 60.0 #"));
    assert_mentions(
        &m,
        &["`contact.force.max_force` = 60 N", "pressing with the largest force command", "at most 90 %"],
    );
    let m = err(&TETHER.replace("steady_link_force = 5.0", "steady_link_force = 500.0"));
    assert_mentions(
        &m,
        &["`tether.steady_link_force` = 500 N", "holding the start against the link's pull", "at most 90 %"],
    );
}

/// The cooperative family's checks, each naming its field.
mod cooperative {
    use super::{assert_mentions, err};

    fn circle() -> String {
        hitch_scenario::Registry::standard().scenario("cooperative_circle").unwrap().to_string()
    }

    #[test]
    fn an_attachment_off_the_payload_names_the_cable() {
        let m = err(&circle().replace("attach = [0.3083, 0.0, 0.01125]", "attach = [0.5, 0.0, 0.01125]"));
        assert_mentions(&m, &["cooperative.cables[1].attach", "0.5", "payload_extent"]);
    }

    #[test]
    fn a_cable_shorter_than_its_vehicle_names_its_length() {
        let text = circle();
        let i = text.find("length = 1.0").unwrap();
        let short = format!("{}length = 0.1{}", &text[..i], &text[i + "length = 1.0".len()..]);
        let m = err(&short);
        assert_mentions(&m, &["cooperative.cables[0].length", "0.1", "rotor span"]);
    }

    #[test]
    fn vehicles_hanging_too_close_name_the_cable() {
        // Attachment 2 moved next to attachment 0: their vehicles would touch.
        let m =
            err(&circle().replace("attach = [-0.1540, 0.267, 0.01125]", "attach = [-0.1540, -0.2, 0.01125]"));
        assert_mentions(&m, &["cooperative.cables[2]", "vehicle 0", "arm lengths"]);
    }

    #[test]
    fn a_vehicle_list_not_one_per_cable_names_it() {
        let m = err(&circle().replace(
            "[cooperative]\n",
            "[cooperative]\nvehicles = [\"snapdragonfly\", \"snapdragonfly\"]\n",
        ));
        assert_mentions(&m, &["cooperative.vehicles", "2 presets", "one per cable: 3"]);
    }

    #[test]
    fn a_point_mass_held_off_its_centre_names_the_attachment() {
        let text = circle();
        let i = text.find("payload_inertia").unwrap();
        let j = i + text[i..].find('\n').unwrap() + 1;
        let m = err(&format!("{}{}", &text[..i], &text[j..]));
        assert_mentions(&m, &["cooperative.cables[0].attach", "point-mass"]);
    }

    #[test]
    fn a_payload_out_of_reach_names_the_start() {
        let m =
            err(&circle().replace("[cooperative]\n", "[cooperative]\npayload_start = [0.5, 0.0, -1.0]\n"));
        assert_mentions(&m, &["cooperative.payload_start", "within every cable's reach"]);
    }

    #[test]
    fn an_unknown_split_and_bad_bounds_name_their_fields() {
        let m = err(&format!("{}\n[cooperative.distribution]\ntype = \"even\"\n", circle()));
        assert_mentions(&m, &["cooperative.distribution.type", "even", "bounded"]);
        let m = err(&format!(
            "{}\n[cooperative.distribution]\ntype = \"bounded\"\nt_min = 2.0\nt_max = 1.0\n",
            circle()
        ));
        assert_mentions(&m, &["cooperative.distribution.t_max", "t_min"]);
    }

    #[test]
    fn an_unknown_feedforward_or_one_without_the_cooperative_controller_names_it() {
        let m = err(&circle().replace("[cooperative]\n", "[cooperative]\nfeedforward = \"full\"\n"));
        assert_mentions(&m, &["cooperative.feedforward", "full", "flatness"]);
        let se3 = circle()
            .replace("[cooperative]\n", "[cooperative]\nfeedforward = \"flatness\"\n")
            .replace("type = \"cooperative\"", "type = \"se3\"");
        assert_mentions(&err(&se3), &["cooperative.feedforward", "se3", "cooperative controller"]);
    }

    #[test]
    fn a_ground_under_a_rigid_payload_or_a_start_below_it_names_the_field() {
        let m = err(&circle().replace("[cooperative]\n", "[cooperative]\nground = 0.0\n"));
        assert_mentions(&m, &["cooperative.ground", "point-mass"]);
        let lift = hitch_scenario::Registry::standard().scenario("cooperative_lift").unwrap().to_string();
        let m = err(&lift.replace("payload_start = [0.0, 0.0, 0.0]", "payload_start = [0.0, 0.0, -0.1]"));
        assert_mentions(&m, &["cooperative.payload_start", "-0.1", "cooperative.ground (0 m)"]);
        let m = err(&lift.replace("payload_start = [0.0, 0.0, 0.0]   #", "#"));
        assert_mentions(&m, &["reference", "-0.3", "cooperative.ground"]);
    }

    #[test]
    fn an_estimator_other_than_the_truth_is_refused() {
        let m =
            err(&circle().replace("[controller]\n", "[estimator]\ntype = \"mocap_imu\"\n\n[controller]\n"));
        assert_mentions(&m, &["estimator.type", "truth"]);
    }
}
