//! # hitch-scenario
//!
//! Scenario files and the registry of plant families. One TOML file describes a run (plant,
//! vehicle, controller stack, estimator and sensors, disturbances, reference, initial state,
//! rates, duration, seed, limits); a [`Registry`] of families turns it into a run of the
//! harness (`hitch-sim`). hitch's five families (the multirotor, the tethered vehicle, the
//! slung load, the contact tool, cooperative transport) live in [`families`], one folder each,
//! with their sensors and probes, and register exactly as a user's family does.
//!
//! ```
//! use hitch_scenario::{Registry, RunOptions};
//! let text = r#"
//!     name = "hover"
//!     duration = 4.0
//!     [vehicle]
//!     preset = "generic_1kg"
//!     [reference]
//!     type = "hover"
//!     position = [0.0, 0.0, 1.0]
//!     [initial]
//!     position = [0.2, 0.0, 1.0]
//! "#;
//! let scenario = Registry::standard().load(text).unwrap();
//! assert_eq!(scenario.kind(), "multirotor");
//! let out = scenario.run(RunOptions::default()).unwrap();
//! assert!(out.recorder.rms_after(3.0) < 0.01); // back on the target
//! ```
//!
//! Loading is strict: an unknown key, a wrong type or a missing field is an error from the
//! parser (with line and column), and every value is then checked against its valid range;
//! that error names the field (dotted path), the value and the range. Angles may be given in
//! degrees with `*_deg` fields. A minimal file:
//!
//! ```toml
//! name = "hover"
//! duration = 5.0
//! [vehicle]
//! preset = "generic_1kg"
//! [reference]
//! type = "hover"
//! position = [0.0, 0.0, 1.0]
//! ```
//!
//! Everything else has a default: the multirotor plant, RK4 at 1 kHz, control at 100 Hz, log
//! at 50 Hz, the family's default controller (SE(3) with gains for the preset on the
//! multirotor), truth feedback, no disturbances, seed 0, [`DivergenceLimits::default`].
//!
//! **Families.** `[plant] kind` names a family of the [`Registry`] the file is loaded with
//! ([`registry`]): the loader reads the common sections here, hands the family its own section
//! (`[tether]`, `[slung]`, `[contact]`, or a user's), and the family's [`Setup`] builds the runs.
//! [`Scenario::from_toml`] and [`Scenario::load`] load with hitch's families
//! ([`Registry::standard`]); [`Registry::load`] with any registry. The generic controller stacks
//! ([`stacks`]) fly every family's plant; a family adds its own controllers.
//!
//! One module per common section: [`plant`], [`vehicle`], [`controller`], [`estimator`] (with
//! the aiding sensors), [`mod@reference`], [`disturbances`]; hitch's families:
//! [`families::multirotor`], [`families::tether`], [`families::slung`] and
//! [`families::contact`].
//! Where a section's fields are those of a parameter struct, the struct itself is read
//! ([`hitch_sim::sensors::ImuParams`], [`hitch_sim::sensors::MocapParams`], [`hitch_sim::sensors::Gnss`],
//! [`DivergenceLimits`]) and validated by its own `validate`.

pub mod controller;
pub mod disturbances;
pub mod estimator;
pub mod families;
mod fields;
pub mod plant;
pub mod prepared;
pub mod reference;
pub mod registry;
pub mod stacks;
pub mod vehicle;

pub use controller::ControllerSpec;
pub use disturbances::{DrydenSpec, ForceSpec, WindSpec};
pub use estimator::{CompassSpec, EstimatorSpec, GnssSpec};
pub use families::contact::{ContactSetup, ContactSpec};
pub use families::slung::{SlungSetup, SlungSpec};
pub use families::tether::{TetherSetup, TetherSpec};
pub use plant::PlantSpec;
pub use prepared::PreparedRun;
pub use reference::{AnyReference, ReferenceSpec, WaypointPlan};
pub use registry::{
    Bound, CaseSpec, ControllerInfo, Family, LoadContext, MatrixSpec, Registry, Section, Setup,
};
pub use vehicle::VehicleSpec;

use fields::{at, v3};
use hitch_core::error::{check_finite, check_non_negative, check_positive, check_range, check_vec3};
use hitch_core::flatness::flat_attitude;
use hitch_core::{ParamError, RigidBodyState, Trajectory};
use hitch_dynamics::MultirotorParams;
use hitch_sim::disturbance::Disturbances;
use hitch_sim::harness::{DivergenceLimits, SimConfig};
use hitch_sim::{RunResult, SimError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// A whole scenario file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name (used for default log file names).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Duration (s).
    pub duration: f64,
    /// RNG seed.
    #[serde(default)]
    pub seed: u64,
    /// Gravity (m/s²) for the plant, the controller's model and the start on the reference;
    /// default standard gravity, 9.80665 (RotorPy uses 9.81).
    #[serde(default)]
    pub gravity: Option<f64>,
    /// Rates and integrator.
    #[serde(default)]
    pub rates: RatesSpec,
    /// The plant kind.
    #[serde(default)]
    pub plant: PlantSpec,
    /// The vehicle.
    pub vehicle: VehicleSpec,
    /// The controller stack.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// The estimator and its sensors.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// The vehicle's reference (required for the multirotor; for the tether plant its
    /// controller follows `[tether.reference]`).
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialSpec,
    /// Wind.
    #[serde(default)]
    pub wind: Option<WindSpec>,
    /// External force profiles.
    #[serde(default)]
    pub forces: Vec<ForceSpec>,
    /// Divergence limits.
    #[serde(default)]
    pub limits: DivergenceLimits,
    /// The operator channel (live or replayed commands steering the setpoint of a run flown
    /// by a generic stack).
    #[serde(default)]
    pub operator: OperatorSpec,
}

/// `[operator]`: the bounds, timeout and delay of an operator's commands
/// ([`hitch_sim::operator`]); they act when a run is steered (`hitch run --live`, `--replay`).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorSpec {
    /// Each command is multiplied by this (a panel's unit to m/s and rad/s).
    pub scale: f64,
    /// Largest setpoint speed (m/s).
    pub max_speed: f64,
    /// Largest yaw rate (deg/s).
    pub max_yaw_rate_deg: f64,
    /// A command holds this long (s of simulated time); then the setpoint holds still.
    pub timeout: f64,
    /// Delay from a command's arrival to its effect (s): the master–slave channel's.
    pub delay: f64,
}

impl Default for OperatorSpec {
    fn default() -> Self {
        let c = hitch_sim::operator::OperatorConfig::default();
        Self {
            scale: c.scale,
            max_speed: c.max_speed,
            max_yaw_rate_deg: c.max_yaw_rate.to_degrees(),
            timeout: c.timeout,
            delay: c.delay,
        }
    }
}

impl OperatorSpec {
    /// The harness's configuration, checked (the field names are the file's).
    pub fn config(&self) -> Result<hitch_sim::operator::OperatorConfig, SimError> {
        let c = hitch_sim::operator::OperatorConfig {
            scale: self.scale,
            max_speed: self.max_speed,
            max_yaw_rate: self.max_yaw_rate_deg.to_radians(),
            timeout: self.timeout,
            delay: self.delay,
        };
        if !(self.max_yaw_rate_deg > 0.0 && self.max_yaw_rate_deg.is_finite()) {
            return Err(
                ParamError::new("operator.max_yaw_rate_deg", self.max_yaw_rate_deg, "> 0 deg/s").into()
            );
        }
        c.validate()?;
        Ok(c)
    }
}

/// `[rates]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RatesSpec {
    /// Physics step (s).
    pub physics_dt: f64,
    /// Controller period (s).
    pub control_period: f64,
    /// Log period (s); 0 disables state sampling in the log.
    pub log_period: f64,
    /// `"rk4"` or `"semi_implicit_euler"`.
    pub integrator: String,
}

impl Default for RatesSpec {
    fn default() -> Self {
        Self { physics_dt: 0.001, control_period: 0.01, log_period: 0.02, integrator: "rk4".into() }
    }
}

/// `[initial]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSpec {
    /// Start exactly on the reference: position, velocity, and the attitude and body rate the
    /// flatness map gives for it.
    pub start_on_reference: bool,
    /// Position (m); default: the reference position at t = 0.
    pub position: Option<[f64; 3]>,
    /// Velocity (m/s).
    pub velocity: [f64; 3],
    /// Heading (deg).
    pub yaw_deg: f64,
}

impl Default for InitialSpec {
    fn default() -> Self {
        Self { start_on_reference: false, position: None, velocity: [0.0; 3], yaw_deg: 0.0 }
    }
}

/// A loaded, validated scenario.
#[derive(Clone)]
pub struct Scenario {
    /// The common sections as parsed (`controller.type` resolved to the family's default when
    /// the file has none).
    pub file: ScenarioFile,
    /// The plant parameters.
    pub params: MultirotorParams,
    /// The reference.
    pub reference: AnyReference,
    /// Harness configuration.
    pub config: SimConfig,
    /// Disturbances.
    pub disturbances: Disturbances,
    /// Initial rigid-body state.
    pub initial: RigidBodyState,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// The plant's family.
    pub family: Arc<dyn Family>,
    /// The family's section, loaded: it builds the runs.
    pub setup: Arc<dyn Setup>,
    /// The registry it was loaded with (to validate a changed copy).
    registry: Registry,
}

impl std::fmt::Debug for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scenario")
            .field("file", &self.file)
            .field("kind", &self.family.kind())
            .field("setup", &self.setup)
            .finish_non_exhaustive()
    }
}

/// Options of one run.
#[derive(Default)]
pub struct RunOptions {
    /// Write an MCAP log here.
    pub out: Option<PathBuf>,
    /// Override the scenario's seed.
    pub seed: Option<u64>,
    /// Keep a trace for plots, sampled at this period (s).
    pub trace_period: Option<f64>,
    /// Stop cleanly when set.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Progress callback (fraction done).
    pub progress: Option<Box<dyn FnMut(f64)>>,
    /// Mirror the log to a live viewer as the run writes it (with `out` only: the file is the
    /// same; `hitch-live`'s server, `hitch run --live`).
    pub live: Option<Box<dyn hitch_sim::log::live::LiveSink>>,
    /// Commands steering the setpoint, within `[operator]`'s bounds (a live viewer's, or a
    /// log's replayed); runs flown by a generic stack take them.
    pub operator: Option<Box<dyn hitch_sim::operator::OperatorSource>>,
    /// Changes of the controller's parameters while the run flies (a live viewer's, or a log's
    /// replayed); runs in the harness take them.
    pub parameters: Option<Box<dyn hitch_sim::operator::ParameterLink>>,
}

impl Scenario {
    /// Read and validate a scenario file (hitch's families: [`Registry::standard`]).
    pub fn load(path: &Path) -> Result<Self, SimError> {
        Self::load_in(&Registry::standard(), path)
    }

    /// Read and validate a scenario file with the families of `registry`.
    pub fn load_in(registry: &Registry, path: &Path) -> Result<Self, SimError> {
        let text =
            std::fs::read_to_string(path).map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
        registry.load(&text).map_err(|e| match e {
            SimError::Scenario(m) => SimError::Scenario(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parse and validate scenario text (hitch's families: [`Registry::standard`]).
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        Registry::standard().load(text)
    }

    /// The scenario as one value: the common sections with the vehicle's preset values written
    /// out and the family's section with its defaults (what a campaign varies); loads back
    /// with [`Registry::load_value`] to the same scenario.
    pub fn to_value(&self) -> Result<toml::Value, SimError> {
        let mut f = self.file.clone();
        f.vehicle = f.vehicle.resolved(&self.params);
        let mut v = toml::Value::try_from(&f).map_err(|e| SimError::Scenario(format!("scenario: {e}")))?;
        if let (Some(name), Some(section), toml::Value::Table(t)) =
            (self.family.section(), self.setup.section(), &mut v)
        {
            t.insert(name.into(), section);
        }
        Ok(v)
    }

    /// The registry the scenario was loaded with.
    pub fn registry(&self) -> &Registry {
        &self.registry
    }

    /// This scenario with its common sections replaced by `file` (the family's section kept),
    /// validated again.
    pub fn with_file(&self, file: ScenarioFile) -> Result<Self, SimError> {
        let section = match (self.family.section(), self.setup.section()) {
            (Some(name), Some(v)) => Section::from_value(name, v),
            (name, _) => Section::absent(name.unwrap_or("")),
        };
        Self::build(&self.registry, self.family.clone(), file, section)
    }

    /// The family's setup as its concrete type (`scenario.setup::<SlungSetup>()`).
    pub fn setup<T: 'static>(&self) -> Option<&T> {
        (*self.setup).as_any().downcast_ref()
    }

    /// The plant kind.
    pub fn kind(&self) -> &'static str {
        self.family.kind()
    }

    /// Validate the common sections of `file`, then hand the family its section.
    pub(crate) fn build(
        registry: &Registry,
        family: Arc<dyn Family>,
        mut file: ScenarioFile,
        section: Section<'_>,
    ) -> Result<Self, SimError> {
        check_positive("duration", file.duration)?;
        let gravity = file.gravity.unwrap_or(hitch_core::GRAVITY);
        check_range("gravity", gravity, 0.1, 100.0)?;
        let r = &file.rates;
        check_positive("rates.physics_dt", r.physics_dt)?;
        check_range("rates.physics_dt", r.physics_dt, 1e-6, 0.1)?;
        check_positive("rates.control_period", r.control_period)?;
        check_non_negative("rates.log_period", r.log_period)?;
        if r.integrator != "rk4" && r.integrator != "semi_implicit_euler" {
            return Err(ParamError::new(
                "rates.integrator",
                format!("{:?}", r.integrator),
                "\"rk4\" or \"semi_implicit_euler\"",
            )
            .into());
        }
        let kind = family.kind();
        if !family.integrators().contains(&r.integrator.as_str()) {
            let valid: Vec<String> = family.integrators().iter().map(|i| format!("{i:?}")).collect();
            return Err(ParamError::new(
                "rates.integrator",
                format!("{:?}", r.integrator),
                format!("{} for the {kind} plant", valid.join(" or ")),
            )
            .into());
        }
        let params = file.vehicle.params(gravity)?;
        if file.vehicle.actuation != "rotors" && file.vehicle.actuation != "ideal" {
            return Err(ParamError::new(
                "vehicle.actuation",
                format!("{:?}", file.vehicle.actuation),
                "\"rotors\" or \"ideal\"",
            )
            .into());
        }
        if file.controller.kind.is_empty() {
            file.controller.kind = family.default_controller().into();
        }
        let own_controller = registry.check_fit(family.as_ref(), &file.controller.kind)?;
        file.controller.validate()?;
        let own_controller = own_controller && file.controller.wiring == "family";
        file.estimator.validate()?;
        let setup: Arc<dyn Setup> = {
            let cx = LoadContext {
                file: &file,
                params: &params,
                gravity,
                controller: &file.controller.kind,
                own_controller,
            };
            family.load(&cx, section)?.into()
        };
        let start = setup.start();
        let reference = match (setup.own_reference(), file.reference.kind.is_empty()) {
            (Some((r, _)), true) => r,
            (Some((_, follows)), false) => {
                return Err(ParamError::new(
                    "reference",
                    "given",
                    format!("absent for the {kind} plant: its controller follows {follows}"),
                )
                .into());
            }
            // The vehicle holds where the family starts it.
            (None, true) if start.is_some() => {
                let s = start.expect("checked");
                AnyReference::Hover(hitch_trajectory::Hover { p: s.p_w, yaw: s.yaw() })
            }
            (None, _) => file.reference.build()?,
        };
        if start.is_some() {
            let i = &file.initial;
            if i.start_on_reference || i.position.is_some() || i.velocity != [0.0; 3] || i.yaw_deg != 0.0 {
                return Err(ParamError::new(
                    "initial",
                    "given",
                    format!(
                        "absent for the {kind} plant: [{}] sets the start",
                        family.section().unwrap_or(kind)
                    ),
                )
                .into());
            }
        }
        let r = &file.rates;
        file.limits.validate().map_err(at("limits"))?;
        file.operator.config()?;
        let mut disturbances = disturbances::build(&file)?;
        disturbances.gravity = file.gravity;
        let config = SimConfig {
            dt: r.physics_dt,
            duration: file.duration,
            control_period: r.control_period,
            log_period: if r.log_period > 0.0 { Some(r.log_period) } else { None },
            trace_period: None,
            seed: file.seed,
            limits: file.limits,
            ..SimConfig::default()
        };
        // Check every period against the physics step now, so a bad file fails on load.
        hitch_sim::harness::steps_per_period("rates.control_period", config.control_period, config.dt)?;
        if let Some(p) = config.log_period {
            hitch_sim::harness::steps_per_period("rates.log_period", p, config.dt)?;
        }
        for (name, p) in file.estimator.periods() {
            hitch_sim::harness::steps_per_period(name, p, config.dt)?;
        }
        if file.controller.kind == "freyja" {
            let (op, cp) = (file.controller.observer.period, config.control_period);
            let n = (op / cp).round();
            if !(op.is_finite() && n >= 1.0 && (n * cp - op).abs() <= 1e-9 * op.max(cp)) {
                return Err(ParamError::new(
                    "controller.observer.period",
                    op,
                    format!("a whole multiple of rates.control_period ({cp} s)"),
                )
                .into());
            }
        }
        let initial = match start {
            Some(s) => s,
            None => initial_state(&file.initial, &reference, gravity)?,
        };
        if let Some(g) = config.limits.ground_z
            && initial.p_w.z < g
        {
            return Err(ParamError::new(
                "initial.position[2]",
                initial.p_w.z,
                format!(">= limits.ground_z ({g})"),
            )
            .into());
        }
        let registry = registry.clone();
        let scenario =
            Self { file, params, reference, config, disturbances, initial, gravity, family, setup, registry };
        if scenario.file.controller.kind == "freyja" {
            // Design the gain now, so a bad weight fails on load.
            scenario.freyja()?;
        }
        Ok(scenario)
    }

    /// Run the scenario.
    pub fn run(&self, opts: RunOptions) -> Result<RunResult, SimError> {
        self.setup.prepare(self, opts)?.run()
    }

    /// Whether runs of this scenario can fly side by side in lanes.
    pub fn batches(&self) -> bool {
        self.setup.batches()
    }

    /// The attachment's steady force on the vehicle held at rest at `p` (N, world), when the
    /// family knows it ([`Setup::rest_force`]).
    pub fn rest_force(&self, p: &nalgebra::Vector3<f64>) -> Option<nalgebra::Vector3<f64>> {
        self.setup.rest_force(self, p)
    }

    /// Build the run `opts` describes without flying it: to fly it alone or beside others of
    /// its kind ([`PreparedRun`]). The errors are [`Scenario::run`]'s, found when building.
    pub fn prepare(self, opts: RunOptions) -> Result<Box<dyn PreparedRun>, SimError> {
        self.setup.prepare(&self, opts)
    }
}

impl Scenario {
    /// The harness configuration of one run: the file's, with the run's seed and trace period,
    /// and no log sampling when nothing is logged.
    pub fn run_config(&self, opts: &RunOptions) -> SimConfig {
        let mut cfg = self.config;
        if let Some(s) = opts.seed {
            cfg.seed = s;
        }
        cfg.trace_period = opts.trace_period;
        if opts.out.is_none() {
            cfg.log_period = None;
        }
        cfg
    }

    /// The stack's last layer for `vehicle.actuation`: ideal, or the allocation to the rotors of
    /// `layout` within the vehicle's thrust bounds.
    pub fn actuate(
        &self,
        layout: &hitch_core::RotorLayout,
    ) -> Result<hitch_control::prelude::Actuate, SimError> {
        use hitch_control::prelude::{Actuate, Allocator};
        if self.file.vehicle.actuation == "ideal" {
            return Ok(Actuate::ideal());
        }
        let p = &self.params;
        Ok(Actuate::rotors(
            Allocator::new(*layout, p.min_rotor_thrust(), p.max_rotor_thrust()).map_err(at("vehicle"))?,
        ))
    }

    /// The run's log file, interrupt flag and progress callback on a builder of any plant.
    pub fn with_options<P, C, T, F, A, I, Q>(
        &self,
        mut b: hitch_sim::harness::SimulationBuilder<P, C, T, F, A, I, Q>,
        opts: RunOptions,
    ) -> hitch_sim::harness::SimulationBuilder<P, C, T, F, A, I, Q> {
        if let Some(out) = opts.out {
            b = b.log_to(out, self.params.arm_length);
            if let Some(sink) = opts.live {
                b = b.live(sink);
            }
        }
        if let Some(f) = opts.interrupt {
            b = b.interrupt(f);
        }
        if let Some(link) = opts.parameters {
            b = b.parameters(link);
        }
        if let Some(p) = opts.progress {
            b = b.progress(p);
        }
        b
    }
}

fn initial_state(i: &InitialSpec, r: &AnyReference, gravity: f64) -> Result<RigidBodyState, SimError> {
    let r0 = r.eval(0.0);
    if i.start_on_reference {
        let fa = flat_attitude(&r0, gravity)
            .map_err(|e| SimError::Scenario(format!("initial.start_on_reference: {e}")))?;
        return Ok(RigidBodyState { p_w: r0.p, v_w: r0.v, q_wb: fa.q_wb, w_b: fa.w_b });
    }
    let p = i.position.map(v3).unwrap_or(r0.p);
    check_vec3("initial.position", &p, false)?;
    check_vec3("initial.velocity", &v3(i.velocity), false)?;
    check_finite("initial.yaw_deg", i.yaw_deg)?;
    let mut x = RigidBodyState::at_rest(p);
    x.v_w = v3(i.velocity);
    x.q_wb = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, i.yaw_deg.to_radians());
    Ok(x)
}

/// The largest share of the vehicle's thrust a steady hover may take with everything it carries
/// or is pulled by: the rest is the room its controller needs to steer (hitch's margin; a
/// vehicle at 90 % of its thrust in hover has about 0.1 g of vertical authority left).
pub const HOVER_THRUST_SHARE: f64 = 0.9;

/// Refuse, by `field` (the file's name of what adds the force, with its `value` as the file
/// gave it), a steady hover that needs `need` newtons of thrust when the vehicle of `params`
/// gives at most [`HOVER_THRUST_SHARE`] of its maximum.
pub fn check_lift(
    field: &str,
    value: impl std::fmt::Display,
    what: &str,
    need: f64,
    params: &MultirotorParams,
) -> Result<(), SimError> {
    let max = params.rotors as f64 * params.max_rotor_thrust();
    if need.is_finite() && need <= HOVER_THRUST_SHARE * max {
        return Ok(());
    }
    Err(hitch_core::ParamError::new(
        field,
        format!(
            "{value}: {what} needs {need:.2} N of thrust, {:.0} % of the vehicle's {max:.2} N",
            100.0 * need / max
        ),
        format!("at most {:.0} % of the vehicle's thrust (room to steer)", 100.0 * HOVER_THRUST_SHARE),
    )
    .into())
}
