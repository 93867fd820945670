//! `[slung]`: the vehicle carrying a load on a cable (`plant.kind = "slung"`,
//! [`hitch_dynamics::slung_load`]), flown by a load controller, by a quadrotor controller with
//! the load as a disturbance, or by the geometric SE(3) controller.
//!
//! ```toml
//! [plant]
//! kind = "slung"
//! [vehicle]
//! preset = "generic_1kg"
//! rotor_speed_max = 900.0
//! motor_tau = 0.015
//! [controller]
//! type = "load_backstepping"     # see the table below
//! [slung]
//! load_mass = 0.2                # m_L (kg)
//! cable_length = 0.5             # l (m)
//! hybrid = true                  # slack/taut switching (false: the taut-only model)
//! load_feedback = "markers"      # "markers" (noisy, [slung.markers]) or "truth"
//! initial_swing_deg = [10.0, 0.0]   # the cable off the vertical at t = 0: [angle, azimuth]
//! [slung.markers]                # hitch_scenario::families::slung::LoadMarkers (the defaults: Vicon-class)
//! position_std = 0.001
//! [slung.gains]                  # the controller's gains by name; the rest keep their defaults
//! kp = 6.0
//! [slung.reference]              # the load's trajectory
//! type = "step"
//! from = [0.0, 0.0, 1.5]
//! to = [1.0, 0.0, 1.5]
//! t0 = 1.0
//! duration = 2.0
//! [slung.score]
//! from = 1.0                     # swing and load error scored from this time (s)
//! swing_band_deg = 2.0           # swing_settling_time_s: into this band
//! ```
//!
//! | `controller.type` | law | reference | `[slung.gains]` (defaults) |
//! |---|---|---|---|
//! | `load_backstepping` | Santos Sec. 4.1 ([`LoadBackstepping`]), then the rate loop | the load's | `kp` 6, `kv` 5, `kq` 9, `kw` 6, `kr` 7, `k_yaw` 2, `rate_gain` `[20, 20, 10]` |
//! | `load_hierarchical` | Santos Sec. 4.2 ([`LoadHierarchical`]), then the rate loop | the load's | `kp` 2, `kv` 2.8, `epsilon1` 0.2, `kw` 5, `epsilon2` 0.04, `k_yaw` 2, `rate_gain` |
//! | `load_geometric` | Sreenath, Lee & Kumar 2013 ([`LoadGeometric`]) | the load's | `kx` 4, `kv` 3.5, `kr` `[150, 150, 60]`, `k_omega` `[22, 22, 14]` (per axis: three numbers or one), `kq` 36, `kw` 10, `feedforward` true |
//! | `quad_backstepping` | Santos Sec. 3.1 ([`QuadBackstepping`]), then the rate loop | the load's raised by `l` | `kp` 8, `kv` 4, `k_omega` 7, `k_yaw` 2, `rate_gain` |
//! | `quad_hierarchical` | Santos Sec. 3.2 ([`QuadHierarchical`]), then the rate loop | the load's raised by `l` | `kp` 8, `kv` 4, `epsilon` 0.05, `k_yaw` 2, `rate_gain` |
//! | `se3` | geometric SE(3) ([`Se3Controller`]); gains from `[controller]` | the load's raised by `l` | none |
//!
//! The quadrotor controllers' model mass is the vehicle's plus the load's (they carry its
//! weight); the load controllers' is the vehicle's (they know the load from `[slung]`).
//! `controller.model_mass` overrides either (a model error). The load controllers read the
//! load through the markers (`[slung.markers]`, sampled every `markers_period`, default the
//! control period) or exactly (`load_feedback = "truth"`); every controller reads the
//! vehicle's true state.
//!
//! | `reference.type` | required | optional |
//! |---|---|---|
//! | `hover` | `position` | `yaw_deg` |
//! | `step` | `from`, `to`, `duration` | `t0`, `yaw_deg`: [`LoadStep`](hitch_trajectory::load::LoadStep) (degree-13, at rest to the 6th derivative) |
//! | `circle` | `center`, `radius`, `speed` | `ramp`, `yaw_deg`: [`LoadCircle`](hitch_trajectory::load::LoadCircle) |
//! | `figure_eight` | `center`, `a`, `b`, `period` | `h`, `ramp`, `yaw_deg`: [`LoadFigureEight`](hitch_trajectory::load::LoadFigureEight) |
//!
//! The vehicle starts at the reference's start raised by the cable, hovering with the load
//! hanging still, unless `initial_swing_deg` tilts the cable (the vehicle where it was, the load
//! on the tilted cable) or `initial_load_position` puts the load elsewhere (at the cable's
//! length: taut along the line; nearer: slack; farther: an error). Every run adds the slung
//! probe's metrics ([`crate::families::slung::SlungProbe`]: swing, tension, slack episodes) and the
//! load's tracking metrics from `score.from` on ([`crate::families::slung::load_tracking_metrics`]:
//! `rms_load_err_m`, `max_load_err_m`, `final_load_err_m`); a step adds the load's step
//! response ([`crate::families::slung::load_step_metrics`]: `overshoot_pct`, `settling_time_5pct_s`), and
//! `quad_hierarchical` the eq. (50) bound on `ε` over the thrust it commanded
//! (`epsilon_bound_eq50`, with `epsilon`).

mod instruments;
mod section;
pub use instruments::{LoadMarkers, LoadPosition, SlungProbe, load_step_metrics, load_tracking_metrics};
use section::GainTable;
pub use section::{
    AnyLoadTrajectory, LoadReferenceSpec, SLUNG_RATE_GAIN, SlungGains, SlungScoreSpec, SlungSpec,
};

use crate::Scenario;
use crate::fields::{at, v3};
use crate::prepared::PreparedRun;
use crate::registry::{ControllerInfo, Family, LoadContext, MatrixSpec, Section, Setup};
use hitch_control::backstepping::{BacksteppingGains, QuadBackstepping};
use hitch_control::hierarchical::{
    LoadHierarchical, LoadHierarchicalGains, QuadHierarchical, QuadHierarchicalGains,
};
use hitch_control::load_backstepping::{LoadBackstepping, LoadGains};
use hitch_control::load_geometric::{LoadGeometric, LoadGeometricGains};
use hitch_control::prelude::*;
use hitch_core::error::{check_finite, check_non_negative, check_positive, check_vec3};
use hitch_core::{ParamError, RigidBodyState, S2, Trajectory};
use hitch_dynamics::Multirotor;
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams, SlungState};
use hitch_sim::SimError;
use hitch_sim::harness::{RunResult, Simulation};
use hitch_trajectory::Hover;
use hitch_trajectory::load::AsFlat;
use nalgebra::Vector3;

/// The controller types of the slung plant.
pub const SLUNG_CONTROLLERS: &[&str] = &[
    "load_backstepping",
    "load_hierarchical",
    "load_geometric",
    "quad_backstepping",
    "quad_hierarchical",
    "se3",
];

impl SlungSpec {
    /// The controller's gains from `[slung.gains]` for `controller.type = kind`.
    pub fn gains(&self, kind: &str) -> Result<SlungGains, SimError> {
        let valid: &[&str] = match kind {
            "load_backstepping" => &["kp", "kv", "kq", "kw", "kr", "k_yaw", "rate_gain"],
            "load_hierarchical" => &["kp", "kv", "epsilon1", "kw", "epsilon2", "k_yaw", "rate_gain"],
            "load_geometric" => &["kx", "kv", "kq", "kw", "kr", "k_omega", "feedforward"],
            "quad_backstepping" => &["kp", "kv", "k_omega", "k_yaw", "rate_gain"],
            "quad_hierarchical" => &["kp", "kv", "epsilon", "k_yaw", "rate_gain"],
            _ => &[],
        };
        let g = GainTable { table: &self.gains, kind, valid };
        g.check_names()?;
        let rate = || g.vector("rate_gain", v3(SLUNG_RATE_GAIN));
        Ok(match kind {
            "load_backstepping" => {
                let d = LoadGains::paper();
                let k = LoadGains {
                    kp: g.scalar("kp", d.kp)?,
                    kv: g.scalar("kv", d.kv)?,
                    kq: g.scalar("kq", d.kq)?,
                    kw: g.scalar("kw", d.kw)?,
                    kr: g.scalar("kr", d.kr)?,
                    k_yaw: g.scalar("k_yaw", d.k_yaw)?,
                };
                SlungGains::LoadBackstepping(k, rate()?)
            }
            "load_hierarchical" => {
                let d = LoadHierarchicalGains::default();
                let k = LoadHierarchicalGains {
                    kp: g.scalar("kp", d.kp)?,
                    kv: g.scalar("kv", d.kv)?,
                    epsilon1: g.scalar("epsilon1", d.epsilon1)?,
                    kw: g.scalar("kw", d.kw)?,
                    epsilon2: g.scalar("epsilon2", d.epsilon2)?,
                    k_yaw: g.scalar("k_yaw", d.k_yaw)?,
                };
                k.validate().map_err(at("slung.gains"))?;
                SlungGains::LoadHierarchical(k, rate()?)
            }
            "load_geometric" => {
                let d = LoadGeometricGains::default_1kg();
                let k = LoadGeometricGains {
                    kx: g.vector("kx", d.kx)?,
                    kv: g.vector("kv", d.kv)?,
                    kq: g.scalar("kq", d.kq)?,
                    kw: g.scalar("kw", d.kw)?,
                    kr: g.vector("kr", d.kr)?,
                    k_omega: g.vector("k_omega", d.k_omega)?,
                };
                SlungGains::LoadGeometric(k, g.flag("feedforward", true)?)
            }
            "quad_backstepping" => {
                let d = BacksteppingGains::paper();
                let k = BacksteppingGains {
                    kp: g.scalar("kp", d.kp)?,
                    kv: g.scalar("kv", d.kv)?,
                    k_omega: g.scalar("k_omega", d.k_omega)?,
                    k_yaw: g.scalar("k_yaw", d.k_yaw)?,
                };
                SlungGains::QuadBackstepping(k, rate()?)
            }
            "quad_hierarchical" => {
                let d = QuadHierarchicalGains::default();
                let k = QuadHierarchicalGains {
                    kp: g.scalar("kp", d.kp)?,
                    kv: g.scalar("kv", d.kv)?,
                    epsilon: g.scalar("epsilon", d.epsilon)?,
                    k_yaw: g.scalar("k_yaw", d.k_yaw)?,
                };
                k.validate().map_err(at("slung.gains"))?;
                SlungGains::QuadHierarchical(k, rate()?)
            }
            _ => SlungGains::Se3,
        })
    }

    /// Validate the section against the vehicle and the controller type: the plant, the load's
    /// trajectory and the initial state.
    pub fn build(
        &self,
        vehicle: &hitch_dynamics::MultirotorParams,
        controller: &str,
    ) -> Result<SlungSetup, SimError> {
        let params = SlungLoadParams {
            load_mass: self.load_mass,
            cable_length: self.cable_length,
            hybrid: self.hybrid,
        };
        params.validate().map_err(at("slung"))?;
        if self.load_feedback != "markers" && self.load_feedback != "truth" {
            return Err(ParamError::new(
                "slung.load_feedback",
                format!("{:?}", self.load_feedback),
                "\"markers\" or \"truth\"",
            )
            .into());
        }
        self.markers.validate().map_err(at("slung.markers"))?;
        if let Some(p) = self.markers_period {
            check_positive("slung.markers_period", p)?;
        }
        check_non_negative("slung.score.from", self.score.from)?;
        check_positive("slung.score.swing_band_deg", self.score.swing_band_deg)?;
        let gains = self.gains(controller)?;
        let reference = self.reference.build()?;
        let quad = Multirotor::new(vehicle.clone()).map_err(at("vehicle"))?;
        let plant = SlungLoad::new(quad, params).map_err(at("slung"))?;
        let l = self.cable_length;
        let mut x0 = plant.hanging_state(reference.eval(0.0).x[0] + Vector3::new(0.0, 0.0, l));
        match (self.initial_swing_deg, self.initial_load_position) {
            (Some(_), Some(_)) => {
                return Err(ParamError::new(
                    "slung.initial_load_position",
                    "given with slung.initial_swing_deg",
                    "one of the two",
                )
                .into());
            }
            (Some([angle, azimuth]), None) => {
                if !(angle.is_finite() && (0.0..90.0).contains(&angle)) {
                    return Err(ParamError::new(
                        "slung.initial_swing_deg[0]",
                        angle,
                        "an angle from the vertical in [0, 90) deg",
                    )
                    .into());
                }
                check_finite("slung.initial_swing_deg[1]", azimuth)?;
                let (a, z) = (angle.to_radians(), azimuth.to_radians());
                let q = Vector3::new(a.sin() * z.cos(), a.sin() * z.sin(), -a.cos());
                x0.q = S2::new(q).map_err(at("slung.initial_swing_deg"))?;
                x0.x_l = x0.x_q + q * l;
            }
            (None, Some(p)) => {
                let p = v3(p);
                check_vec3("slung.initial_load_position", &p, false)?;
                let d = p - x0.x_q;
                let n = d.norm();
                if n > l * (1.0 + 1e-9) {
                    return Err(ParamError::new(
                        "slung.initial_load_position",
                        format!("{:?} ({n:.4} m from the vehicle)", p.as_slice()),
                        format!("within the cable length, {l} m, of the vehicle at {:?}", x0.x_q.as_slice()),
                    )
                    .into());
                }
                if n >= l * (1.0 - 1e-9) {
                    x0.q = S2::new(d).map_err(at("slung.initial_load_position"))?;
                    x0.x_l = x0.x_q + x0.q.vec() * l;
                } else {
                    x0.x_l = p;
                    x0.taut = false;
                    if !self.hybrid {
                        return Err(ParamError::new(
                            "slung.initial_load_position",
                            format!("{n:.4} m from the vehicle"),
                            format!("at the cable length ({l} m): the taut-only model (hybrid = false) has no slack cable"),
                        )
                        .into());
                    }
                }
            }
            (None, None) => {}
        }
        Ok(SlungSetup { plant, reference, x0, gains, spec: self.clone(), own: true })
    }
}

/// A validated `[slung]` section: what a run needs.
#[derive(Debug, Clone)]
pub struct SlungSetup {
    /// The plant.
    pub plant: SlungLoad,
    /// The load's trajectory.
    pub reference: AnyLoadTrajectory,
    /// The initial state.
    pub x0: SlungState,
    /// The controller's gains.
    pub gains: SlungGains,
    /// The section as loaded.
    pub spec: SlungSpec,
    /// Whether one of the family's own controllers flies it (else a generic stack on the
    /// vehicle, following `[reference]`, with the load as a disturbance).
    pub own: bool,
}

/// Build the simulation of `$stack` on the slung plant following `$reference` (with the load
/// markers when `markers = …` is given), run it and add the load's metrics; `$sim` and `$run`
/// name the simulation and its result in `$post`, run after it.
macro_rules! fly {
    ($self:ident, $sc:ident, $stack:expr, $reference:expr, $opts:ident $(, markers = $markers:expr)?, |$sim:ident, $run:ident| $post:block) => {{
        let (setup, spec) = ($self, &$self.spec);
        let cfg = $sc.run_config(&$opts);
        let probe = SlungProbe::new(spec.score.from, spec.score.swing_band_deg.to_radians());
        let b = Simulation::builder(setup.plant.clone(), $stack, $reference)
            .probe(probe)
            .disturbances($sc.disturbances.clone())
            .config(cfg);
        $( let b = b.aux_every($markers, spec.markers_period.unwrap_or(cfg.control_period)); )?
        let mut $sim = $sc.with_options(b, $opts).build()?;
        let mut $run = $sim.run(setup.x0)?;
        $self.load_metrics(&mut $run, $sim.probes.1.load_positions());
        $post
        Ok($run)
    }};
}

impl SlungSetup {
    /// The slung plant under the controller of `[controller]`, with the load markers for the
    /// load controllers and the slung probe.
    fn run_slung(&self, sc: &Scenario, opts: crate::RunOptions) -> Result<RunResult, SimError> {
        let (setup, spec) = (self, &self.spec);
        let p = &sc.params;
        let c = &sc.file.controller;
        let quad = setup.plant.vehicle_model();
        let actuate = sc.actuate(quad.layout())?;
        let (ml, l) = (spec.load_mass, spec.cable_length);
        let model = |default_mass: f64| -> Result<VehicleModel, SimError> {
            let mut m = VehicleModel::new(c.model_mass.unwrap_or(default_mass), p.inertia.diagonal())
                .map_err(at("controller"))?;
            m.gravity = sc.gravity;
            Ok(m)
        };
        let vehicle = model(p.mass)?;
        let total = model(p.mass + ml)?;
        let rate = |k: Vector3<f64>| RateController { model: vehicle, k };
        let markers = if spec.load_feedback == "truth" { LoadMarkers::exact() } else { spec.markers };
        let load = setup.reference;
        let raised = AsFlat { load, offset: Vector3::new(0.0, 0.0, l) };
        match setup.gains {
            SlungGains::LoadBackstepping(g, k) => {
                let law = LoadBackstepping::new(vehicle, ml, l, g).map_err(at("slung.gains"))?;
                fly!(self, sc, law.then(rate(k)).then(actuate), load, opts, markers = markers, |sim, run| {})
            }
            SlungGains::LoadHierarchical(g, k) => {
                let law = LoadHierarchical::new(vehicle, ml, l, g).map_err(at("slung.gains"))?;
                fly!(self, sc, law.then(rate(k)).then(actuate), load, opts, markers = markers, |sim, run| {})
            }
            SlungGains::LoadGeometric(g, ff) => {
                let mut law = LoadGeometric::new(vehicle, ml, l, g).map_err(at("slung.gains"))?;
                law.feedforward = ff;
                fly!(self, sc, law.then(actuate), load, opts, markers = markers, |sim, run| {})
            }
            SlungGains::QuadBackstepping(g, k) => {
                let law = QuadBackstepping::new(total, g).map_err(at("slung.gains"))?;
                fly!(self, sc, law.then(rate(k)).then(actuate), raised, opts, |sim, run| {})
            }
            SlungGains::QuadHierarchical(g, k) => {
                let law = QuadHierarchical::new(total, g).map_err(at("slung.gains"))?;
                fly!(self, sc, law.then(rate(k)).then(actuate), raised, opts, |sim, run| {
                    // Santos eq. (50): the bound on ε over the thrust the controller commanded.
                    let quad = &sim.controller.outer.outer;
                    if let Some((lo, hi)) = quad.thrust_range() {
                        let bound = quad.epsilon_bound(lo, hi).map_err(at("slung.gains"))?;
                        run.metrics.insert("epsilon_bound_eq50", bound);
                        run.metrics.insert("epsilon", g.epsilon);
                    }
                })
            }
            SlungGains::Se3 => {
                let mut se3 = Se3Controller::new(total, sc.se3_gains()?);
                se3.rate_feedforward = c.rate_feedforward;
                fly!(self, sc, se3.then(actuate), raised, opts, |sim, run| {})
            }
        }
    }

    /// The load's tracking metrics, and its step response when the reference is a step.
    fn load_metrics(&self, run: &mut RunResult, loads: &[(f64, Vector3<f64>)]) {
        let (setup, spec) = (self, &self.spec);
        let mut m = load_tracking_metrics(loads, &setup.reference, spec.score.from);
        if let AnyLoadTrajectory::Step(s) = setup.reference {
            m.0.extend(load_step_metrics(loads, &s.from, &s.to, s.t0).0);
        }
        run.metrics.0.extend(m.0);
    }
}

/// The slung-load family: `plant.kind = "slung"`, `[slung]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct SlungFamily;

impl Family for SlungFamily {
    fn kind(&self) -> &'static str {
        "slung"
    }
    fn summary(&self) -> &'static str {
        "a multirotor carrying a point load on a cable, taut or slack (Santos; Sreenath, Lee & Kumar 2013)"
    }
    fn signals(&self) -> &'static [&'static str] {
        &["slung_load"]
    }
    fn controllers(&self) -> Vec<ControllerInfo> {
        let load = &["slung_load"];
        vec![
            ControllerInfo {
                name: "load_backstepping",
                needs: load,
                summary: "Santos's load-position backstepping (Sec. 3.3)",
            },
            ControllerInfo {
                name: "load_hierarchical",
                needs: load,
                summary: "Santos's hierarchical load controller with the ε bound (Sec. 3.4)",
            },
            ControllerInfo {
                name: "load_geometric",
                needs: load,
                summary: "the geometric load controller with flatness feedforward (Sreenath et al. 2013)",
            },
            ControllerInfo {
                name: "quad_backstepping",
                needs: &[],
                summary: "Santos's quadrotor backstepping on the load's reference raised by the cable, load as a disturbance",
            },
            ControllerInfo {
                name: "quad_hierarchical",
                needs: &[],
                summary: "Santos's hierarchical quadrotor controller on the raised load reference",
            },
            ControllerInfo {
                name: "se3",
                needs: &[],
                summary: "geometric SE(3) on the raised load reference with the total mass",
            },
        ]
    }
    fn load(&self, cx: &LoadContext<'_>, section: Section<'_>) -> Result<Box<dyn Setup>, SimError> {
        let spec: SlungSpec = section.require(self.kind())?;
        if cx.own_controller && cx.file.estimator.kind != "truth" {
            return Err(ParamError::new(
                "estimator.type",
                format!("{:?}", cx.file.estimator.kind),
                "\"truth\" for the slung plant (the load controllers read the load through [slung.markers])",
            )
            .into());
        }
        // A whole number of physics steps, named as the file names it.
        if let Some(p) = spec.markers_period {
            hitch_sim::timing::steps_per_period("slung.markers_period", p, cx.file.rates.physics_dt)?;
        }
        let mut setup = spec.build(cx.params, cx.controller)?;
        crate::check_lift(
            "slung.load_mass",
            format!("{} kg", spec.load_mass),
            "hovering with the load",
            (cx.params.mass + spec.load_mass) * cx.gravity,
            cx.params,
        )?;
        setup.own = cx.own_controller;
        Ok(Box::new(setup))
    }
    fn matrix(&self) -> Option<MatrixSpec> {
        Some(MatrixSpec { scenario: include_str!("matrix.toml"), saturating: Vec::new() })
    }
}

impl Setup for SlungSetup {
    fn section(&self) -> Option<toml::Value> {
        toml::Value::try_from(&self.spec).ok()
    }
    fn start(&self) -> Option<RigidBodyState> {
        use hitch_core::Plant;
        Some(self.plant.vehicle(&self.x0))
    }
    fn own_reference(&self) -> Option<(crate::AnyReference, String)> {
        if !self.own {
            return None;
        }
        let r0 = self.reference.eval(0.0);
        let up = Vector3::new(0.0, 0.0, self.plant.params().cable_length);
        let hover = Hover { p: r0.x[0] + up, yaw: r0.yaw[0] };
        Some((crate::AnyReference::Hover(hover), "[slung.reference]".into()))
    }
    fn prepare(&self, sc: &Scenario, opts: crate::RunOptions) -> Result<Box<dyn PreparedRun>, SimError> {
        if !self.own {
            let probe = SlungProbe::new(self.spec.score.from, self.spec.score.swing_band_deg.to_radians());
            return sc.generic_run(self.plant.clone(), self.x0, sc.reference.clone(), probe, opts);
        }
        let (me, sc) = (self.clone(), sc.clone());
        Ok(crate::prepared::lazy(move || me.run_slung(&sc, opts)))
    }
    /// The load's weight, hanging still under the vehicle on the taut cable.
    fn rest_force(&self, scenario: &Scenario, _p: &Vector3<f64>) -> Option<Vector3<f64>> {
        Some(Vector3::new(0.0, 0.0, -self.spec.load_mass * scenario.gravity))
    }
}
