//! Scenario files: one TOML file describes a run (plant, vehicle, controller stack, estimator and
//! sensors, disturbances, reference, initial state, rates, duration, seed, limits).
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
//! at 50 Hz, the SE(3) controller with gains for the preset, truth feedback, no disturbances,
//! seed 0, [`DivergenceLimits::default`].
//!
//! One module per section: [`plant`] (the plant kinds, registered in one place), [`vehicle`],
//! [`controller`], [`estimator`] (with the aiding sensors), [`mod@reference`], [`disturbances`],
//! and the attached plants' sections, [`tether`], [`slung`] and [`contact`].
//! Where a section's fields are those of a parameter struct, the struct itself is read
//! ([`crate::sensors::ImuParams`], [`crate::sensors::MocapParams`], [`crate::sensors::Gnss`],
//! [`DivergenceLimits`]) and validated by its own `validate`. Plant signals for aux sensors are
//! not in scenario files yet: the multirotor has none; the attached plants add theirs with
//! their kinds.

pub mod contact;
pub mod controller;
pub mod disturbances;
pub mod estimator;
mod fields;
pub mod plant;
pub mod prepared;
pub mod reference;
pub mod slung;
pub mod tether;
pub mod vehicle;

pub use contact::{ContactSetup, ContactSpec};
pub use controller::ControllerSpec;
pub use disturbances::{DrydenSpec, ForceSpec, WindSpec};
pub use estimator::{CompassSpec, EstimatorSpec, GnssSpec};
pub use plant::{PLANT_KINDS, PlantSpec};
pub use prepared::PreparedRun;
pub use reference::{AnyReference, ReferenceSpec, WaypointPlan};
pub use slung::{SlungSetup, SlungSpec};
pub use tether::{TetherSetup, TetherSpec};
pub use vehicle::VehicleSpec;

use crate::SimError;
use crate::disturbance::Disturbances;
use crate::feedback::Feedback;
use crate::harness::{DivergenceLimits, Integrator, Rk4, SemiImplicitEuler, SimConfig, Simulation};
use fields::{at, v3};
use hitch_core::error::{check_finite, check_non_negative, check_positive, check_range, check_vec3};
use hitch_core::flatness::flat_attitude;
use hitch_core::{Controller, FlatReference, ParamError, RigidBodyState, Trajectory};
use hitch_dynamics::{Multirotor, MultirotorParams};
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
    /// The tethered plant (`plant.kind = "tether"`).
    #[serde(default)]
    pub tether: Option<TetherSpec>,
    /// The slung-load plant (`plant.kind = "slung"`).
    #[serde(default)]
    pub slung: Option<SlungSpec>,
    /// The contact-tool plant (`plant.kind = "contact"`).
    #[serde(default)]
    pub contact: Option<ContactSpec>,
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
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file as parsed.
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
    /// The tethered plant's setup (`plant.kind = "tether"`).
    pub tether: Option<TetherSetup>,
    /// The slung-load plant's setup (`plant.kind = "slung"`).
    pub slung: Option<SlungSetup>,
    /// The contact-tool plant's setup (`plant.kind = "contact"`).
    pub contact: Option<ContactSetup>,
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
}

impl Scenario {
    /// Read and validate a scenario file.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text =
            std::fs::read_to_string(path).map_err(|e| SimError::Io(format!("{}: {e}", path.display())))?;
        Self::from_toml(&text).map_err(|e| match e {
            SimError::Scenario(m) => SimError::Scenario(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parse and validate scenario text.
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| SimError::Scenario(e.to_string()))?;
        Self::from_file(file)
    }

    /// Validate a parsed file.
    pub fn from_file(file: ScenarioFile) -> Result<Self, SimError> {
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
        file.plant.validate()?;
        let params = file.vehicle.params(gravity)?;
        if file.vehicle.actuation != "rotors" && file.vehicle.actuation != "ideal" {
            return Err(ParamError::new(
                "vehicle.actuation",
                format!("{:?}", file.vehicle.actuation),
                "\"rotors\" or \"ideal\"",
            )
            .into());
        }
        file.controller.validate()?;
        file.estimator.validate()?;
        let tether_kind = file.plant.kind == "tether";
        let tether = match (&file.tether, tether_kind) {
            (Some(t), true) => Some(t.build(&params, gravity)?),
            (None, true) => {
                return Err(ParamError::new(
                    "tether",
                    "missing",
                    "a [tether] section (plant.kind = \"tether\")",
                )
                .into());
            }
            (Some(_), false) => {
                return Err(
                    ParamError::new("tether", "given", "absent unless plant.kind = \"tether\"").into()
                );
            }
            (None, false) => None,
        };
        if tether_kind != (file.controller.kind == "tether_dfl") {
            return Err(ParamError::new(
                "controller.type",
                format!("{:?}", file.controller.kind),
                if tether_kind {
                    "\"tether_dfl\" on the tether plant (generic controllers fly it through the Rust API)"
                } else {
                    "a controller of the multirotor (\"tether_dfl\" needs plant.kind = \"tether\")"
                },
            )
            .into());
        }
        if tether_kind {
            let e = &file.estimator;
            if !(e.kind == "truth" || (e.kind == "mocap_imu" && e.gnss.is_none())) {
                return Err(ParamError::new(
                    "estimator.type",
                    format!("{:?}{}", e.kind, if e.gnss.is_some() { " with [estimator.gnss]" } else { "" }),
                    "\"truth\" or \"mocap_imu\" (without GNSS) for the tether plant",
                )
                .into());
            }
            if e.kind != "truth" && file.tether.as_ref().is_some_and(|t| t.state_noise.is_some()) {
                return Err(ParamError::new(
                    "tether.state_noise",
                    "given with an estimator",
                    "only with estimator.type = \"truth\" (the noise stands in for an estimator)",
                )
                .into());
            }
        }
        let slung_kind = file.plant.kind == "slung";
        let slung = slung_setup(&file, &params, slung_kind)?;
        let contact_kind = file.plant.kind == "contact";
        let contact = contact_setup(&file, &params, contact_kind)?;
        if (tether_kind || slung_kind || contact_kind) && r.integrator != "rk4" {
            return Err(ParamError::new(
                "rates.integrator",
                format!("{:?}", r.integrator),
                format!("\"rk4\" for the {} plant", file.plant.kind),
            )
            .into());
        }
        let reference = match (&tether, &slung) {
            // The tether controller follows [tether.reference]; the vehicle reference is where
            // the vehicle starts (what the log draws before the first update). Likewise the
            // slung plant's controllers follow [slung.reference].
            (Some(t), _) if file.reference.kind.is_empty() => {
                AnyReference::Hover(hitch_trajectory::Hover { p: t.initial.p_w, yaw: t.initial.yaw() })
            }
            (_, Some(s)) if file.reference.kind.is_empty() => {
                let r0 = s.reference.eval(0.0);
                let up = nalgebra::Vector3::new(0.0, 0.0, s.plant.params().cable_length);
                AnyReference::Hover(hitch_trajectory::Hover { p: r0.x[0] + up, yaw: r0.yaw[0] })
            }
            (None, None) if contact_kind && file.reference.kind.is_empty() => {
                let c = contact.as_ref().expect("built for the contact kind");
                AnyReference::Hover(hitch_trajectory::Hover { p: c.x0.vehicle.body.p_w, yaw: 0.0 })
            }
            (None, None) if contact_kind => {
                return Err(ParamError::new(
                    "reference",
                    "given",
                    "absent for the contact plant: its controller follows the operator ([contact.operator])",
                )
                .into());
            }
            (Some(_), _) | (_, Some(_)) => {
                return Err(ParamError::new(
                    "reference",
                    "given",
                    format!(
                        "absent for the {} plant: its controller follows [{}.reference]",
                        file.plant.kind, file.plant.kind
                    ),
                )
                .into());
            }
            (None, None) => file.reference.build()?,
        };
        file.limits.validate().map_err(at("limits"))?;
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
        crate::harness::steps_per_period("rates.control_period", config.control_period, config.dt)?;
        if let Some(p) = config.log_period {
            crate::harness::steps_per_period("rates.log_period", p, config.dt)?;
        }
        for (name, p) in file.estimator.periods() {
            crate::harness::steps_per_period(name, p, config.dt)?;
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
        let initial = match (&tether, &slung, &contact) {
            (Some(t), _, _) => t.initial,
            (_, Some(s), _) => {
                use hitch_core::Plant;
                s.plant.vehicle(&s.x0)
            }
            (_, _, Some(c)) => c.x0.vehicle.body,
            (None, None, None) => initial_state(&file.initial, &reference, gravity)?,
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
        let scenario =
            Self { file, params, reference, config, disturbances, initial, gravity, tether, slung, contact };
        if scenario.file.controller.kind == "freyja" {
            // Design the gain now, so a bad weight fails on load.
            scenario.freyja()?;
        }
        Ok(scenario)
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn with_integrator<C, F, R, Q, K: prepared::Launch>(
        &self,
        quad: Multirotor,
        x0: hitch_dynamics::MultirotorState,
        ctrl: C,
        fb: F,
        reference: R,
        probe: Q,
        opts: RunOptions,
        k: K,
    ) -> Result<K::Out, SimError>
    where
        C: Controller<Reference = FlatReference, Aux = ()> + 'static,
        C::Output: Into<hitch_core::Actuation> + Into<hitch_core::VehicleCommand> + Copy,
        F: Feedback<Multirotor> + 'static,
        R: crate::reference::ReferenceSource<Multirotor, Output = FlatReference> + 'static,
        Q: crate::probe::Probe<Multirotor, FlatReference, ()> + 'static,
    {
        if self.file.rates.integrator == "semi_implicit_euler" {
            self.finish::<C, F, R, Q, SemiImplicitEuler, K>(quad, x0, ctrl, fb, reference, probe, opts, k)
        } else {
            self.finish::<C, F, R, Q, Rk4, K>(quad, x0, ctrl, fb, reference, probe, opts, k)
        }
    }

    /// Build the simulation and hand it to `k` (fly it now, or prepare it for a campaign).
    #[allow(clippy::too_many_arguments)]
    fn finish<C, F, R, Q, I, K: prepared::Launch>(
        &self,
        quad: Multirotor,
        x0: hitch_dynamics::MultirotorState,
        ctrl: C,
        fb: F,
        reference: R,
        probe: Q,
        opts: RunOptions,
        k: K,
    ) -> Result<K::Out, SimError>
    where
        C: Controller<Reference = FlatReference, Aux = ()> + 'static,
        C::Output: Into<hitch_core::Actuation> + Into<hitch_core::VehicleCommand> + Copy,
        F: Feedback<Multirotor> + 'static,
        R: crate::reference::ReferenceSource<Multirotor, Output = FlatReference> + 'static,
        Q: crate::probe::Probe<Multirotor, FlatReference, ()> + 'static,
        I: Integrator<hitch_dynamics::MultirotorState> + 'static,
    {
        let cfg = self.run_config(&opts);
        let b = Simulation::builder(quad, ctrl, reference)
            .feedback(fb)
            .integrator::<I>()
            .probe(probe)
            .disturbances(self.disturbances.clone())
            .config(cfg);
        let sim = self.with_options(b, opts).build()?;
        k.launch(prepared::Armed { sim, x0 }, prepared::Post::of(&self.reference))
    }
}

impl Scenario {
    /// The harness configuration of one run: the file's, with the run's seed and trace period,
    /// and no log sampling when nothing is logged.
    pub(super) fn run_config(&self, opts: &RunOptions) -> SimConfig {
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
    pub(super) fn actuate(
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
    pub(super) fn with_options<P, C, T, F, A, I, Q>(
        &self,
        mut b: crate::harness::SimulationBuilder<P, C, T, F, A, I, Q>,
        opts: RunOptions,
    ) -> crate::harness::SimulationBuilder<P, C, T, F, A, I, Q> {
        if let Some(out) = opts.out {
            b = b.log_to(out, self.params.arm_length);
        }
        if let Some(f) = opts.interrupt {
            b = b.interrupt(f);
        }
        if let Some(p) = opts.progress {
            b = b.progress(p);
        }
        b
    }
}

/// The `[slung]` section checked against the plant kind, the controller, the estimator and the
/// sections that do not apply to it; built when `slung_kind`.
fn slung_setup(
    file: &ScenarioFile,
    params: &MultirotorParams,
    slung_kind: bool,
) -> Result<Option<SlungSetup>, SimError> {
    let c = file.controller.kind.as_str();
    let slung_only = slung::SLUNG_CONTROLLERS.contains(&c) && c != "se3";
    if !slung_kind {
        if file.slung.is_some() {
            return Err(ParamError::new("slung", "given", "absent unless plant.kind = \"slung\"").into());
        }
        if slung_only {
            return Err(ParamError::new(
                "controller.type",
                format!("{c:?}"),
                "a controller of the multirotor (the load and quadrotor backstepping and hierarchical controllers need plant.kind = \"slung\")",
            )
            .into());
        }
        return Ok(None);
    }
    let Some(spec) = &file.slung else {
        return Err(ParamError::new("slung", "missing", "a [slung] section (plant.kind = \"slung\")").into());
    };
    if !slung::SLUNG_CONTROLLERS.contains(&c) {
        return Err(ParamError::new(
            "controller.type",
            format!("{c:?}"),
            format!(
                "one of {:?} on the slung plant (other controllers fly it through the Rust API)",
                slung::SLUNG_CONTROLLERS
            ),
        )
        .into());
    }
    truth_and_own_start(
        file,
        "the load controllers read the load through [slung.markers]",
        "the vehicle starts above the load's reference (slung.initial_swing_deg, slung.initial_load_position)",
    )?;
    spec.build(params, c).map(Some)
}

/// The `[contact]` section checked against the plant kind, the controller, the estimator and the
/// sections that do not apply to it; built when `contact_kind`.
fn contact_setup(
    file: &ScenarioFile,
    params: &MultirotorParams,
    contact_kind: bool,
) -> Result<Option<ContactSetup>, SimError> {
    let c = file.controller.kind.as_str();
    if !contact_kind {
        if file.contact.is_some() {
            return Err(ParamError::new("contact", "given", "absent unless plant.kind = \"contact\"").into());
        }
        if c == "parallel_force" {
            return Err(ParamError::new(
                "controller.type",
                format!("{c:?}"),
                "a controller of the multirotor (\"parallel_force\" needs plant.kind = \"contact\")",
            )
            .into());
        }
        return Ok(None);
    }
    let Some(spec) = &file.contact else {
        return Err(
            ParamError::new("contact", "missing", "a [contact] section (plant.kind = \"contact\")").into()
        );
    };
    if c != "parallel_force" {
        return Err(ParamError::new(
            "controller.type",
            format!("{c:?}"),
            "\"parallel_force\" on the contact plant (other controllers fly it through the Rust API)",
        )
        .into());
    }
    truth_and_own_start(file, "the paper's Vicon", "the vehicle starts behind contact.tip_start")?;
    spec.build(params).map(Some)
}

/// An attached plant whose section sets the start and whose controller reads the true state:
/// `estimator.type` must be `"truth"` and `[initial]` absent (`why_truth`, `start` say why).
fn truth_and_own_start(file: &ScenarioFile, why_truth: &str, start: &str) -> Result<(), SimError> {
    let kind = &file.plant.kind;
    if file.estimator.kind != "truth" {
        return Err(ParamError::new(
            "estimator.type",
            format!("{:?}", file.estimator.kind),
            format!("\"truth\" for the {kind} plant ({why_truth})"),
        )
        .into());
    }
    let i = &file.initial;
    if i.start_on_reference || i.position.is_some() || i.velocity != [0.0; 3] || i.yaw_deg != 0.0 {
        return Err(
            ParamError::new("initial", "given", format!("absent for the {kind} plant: {start}")).into()
        );
    }
    Ok(())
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
