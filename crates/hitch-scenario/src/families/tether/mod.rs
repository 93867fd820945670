//! `[tether]`: the vehicle tethered to a moving platform through a passive winch
//! (`plant.kind = "tether"`, [`hitch_dynamics::tether`]), flown by the dynamic feedback
//! linearization (`controller.type = "tether_dfl"`, [`hitch_control::tether_dfl`]).
//!
//! ```toml
//! [plant]
//! kind = "tether"
//! [vehicle]
//! preset = "tognon_tether"      # m = 1 kg, J = 0.25 I (Tognon & Franchi 2017, Sec. 5)
//! actuation = "ideal"            # thrust and torque as commanded ("rotors": through the allocation and motors)
//! [controller]
//! type = "tether_dfl"
//! poles = [-0.5, -1.0, -1.5, -2.0]   # of each of l, φ, δ (the paper's)
//! yaw_poles = [-0.5, -1.0]
//! integral_pole = -0.25          # optional (ours): integral action on l, φ, δ, this pole added
//! [tether]
//! winch_inertia = 0.15           # J_W (kg m²)
//! winch_radius = 0.2             # r_W (m)
//! steady_link_force = 5.0        # designs τ_W = −f* r_W (or give winch_torque, N m)
//! wrench_lag = 0.0               # first-order lag on the thrust and torque (s; the paper's case d: 0.2)
//! initial_offset = [0.5, 10.0, 5.0]   # q(0) − q_d(0): l (m), φ (deg), δ (deg)
//! [tether.platform]
//! type = "patrol"                # "at_rest" | "patrol" | "ship_deck"
//! [tether.reference]
//! type = "patrol"                # "patrol" | "hold" | "plan"
//! [tether.encoders]              # noise of the winch and link-angle encoders (hitch_scenario::families::tether::LinkEncoders)
//! length_std = 0.001
//! [tether.model_error]           # relative errors of the controller's model (the paper's case b)
//! all = 0.05
//! [tether.score]
//! transient = 10.0               # errors are scored after this time (s)
//! ```
//!
//! | `platform.type` | fields (defaults) |
//! |---|---|
//! | `at_rest` | `position` (0), `yaw_deg` (0) |
//! | `patrol` | `corner` ([−2, −1, 0]), `size` ([4, 2]), `speed` (0.25), `corner_time` (6): [`RectanglePatrol`](hitch_dynamics::platform::RectanglePatrol) |
//! | `ship_deck` | `position`, `yaw_deg`, `speed` (0), `heave` ([0.3, 8, 0]: m, s, rad), `roll_deg` ([5, 10, 0.5]), `pitch_deg` ([2, 6, 1]): [`ShipDeck`](hitch_dynamics::platform::ShipDeck) |
//!
//! | `reference.type` | fields |
//! |---|---|
//! | `patrol` | `t_circ` (12), `t_land` (38), `t_end` (50), `takeoff_length` (0.5 m), `landing_length` (0.3 m), `yaw_deg` (0): [`patrol_reference_from`] |
//! | `hold` | `q` ([l, φ_deg, δ_deg]), `yaw_deg` |
//! | `plan` | `waypoints` ([[l, φ_deg, δ_deg], …]), `durations`, `f_min`, `f_max`, `yaw_deg`: [`TensionBoundedPlan`] |
//!
//! The controller sees the vehicle's true attitude and rate (`[estimator] type = "truth"`, the
//! default), the truth with noise (`[tether.state_noise]`, the paper's case c), or the estimate
//! of the IMU + motion-capture filter (`[estimator] type = "mocap_imu"` with `[estimator.imu]`
//! and `[estimator.mocap]`: the vehicle's IMU in the loop). Every run adds the tether probe's
//! metrics ([`crate::families::tether::TetherProbe`]).

mod instruments;
mod section;
pub use instruments::{LinkEncoders, PlatformFeedSensor, TetherProbe};
pub use section::{ModelErrorSpec, PlatformSpec, ScoreSpec, TetherReferenceSpec, TetherSpec};

use crate::Scenario;
use crate::fields::at;
use crate::prepared::{PreparedRun, batched};
use crate::registry::{ControllerInfo, Family, LoadContext, MatrixSpec, Section, Setup};
use hitch_control::prelude::*;
use hitch_control::tether_dfl::TetherDfl;
use hitch_core::error::{check_non_negative, check_positive};
use hitch_core::tether::{PlatformMotion, TetherModel, TetherReference, winch_torque_for};
use hitch_core::{ParamError, RigidBodyState, Trajectory};
use hitch_dynamics::Multirotor;
use hitch_dynamics::tether::{TetherParams, TetherState, TetheredVehicle};
use hitch_sim::SimError;
use hitch_sim::feedback::{Feedback, Truth};
use hitch_sim::harness::Simulation;
use hitch_sim::reference::{ReferenceContext, ReferenceSource};
use hitch_sim::rng::SimRng;
use hitch_trajectory::tether::{PatrolTimes, TensionBoundedPlan, TetherTrajectory, patrol_reference_from};
use nalgebra::Vector3;
use std::sync::Arc;

/// A [`TetherTrajectory`] as the reference of a [`TetheredVehicle`] on the same platform: each
/// reference carries the platform's state that the plant holds at its own clock (`x.t`, the
/// step's time up to the rounding of the clock's sums) instead of evaluating the platform's
/// motion a second time at the step's time; a moving platform's state costs about as much as the
/// plant's derivative. Only the world-frame reference that the harness scores, checks and draws
/// reads it (the controller has its own platform feed). On another platform than the plant's it
/// is the trajectory itself.
#[derive(Debug, Clone)]
pub struct OnPlantPlatform(pub TetherTrajectory);

impl ReferenceSource<TetheredVehicle> for OnPlantPlatform {
    type Output = TetherReference;
    fn reference(&mut self, c: &ReferenceContext<'_, TetheredVehicle>, _rng: &mut SimRng) -> TetherReference {
        match &self.0.platform {
            Some(p) if Arc::ptr_eq(p, c.plant.platform()) => TetherReference {
                platform: Some(c.plant.platform_state(c.x.t)),
                ..self.0.link_reference(c.t)
            },
            _ => self.0.eval(c.t),
        }
    }
    fn preview(&self, t: f64) -> Option<TetherReference> {
        Some(self.0.eval(t))
    }
    fn duration(&self) -> f64 {
        Trajectory::duration(&self.0)
    }
    /// The same link path: the link part of the reference is then the same at every time, and
    /// [`Self::reference_from`] adds this source's own platform state.
    fn same_schedule(&self, other: &Self) -> bool {
        self.0.path == other.0.path
    }
    fn reference_from(
        &mut self,
        c: &ReferenceContext<'_, TetheredVehicle>,
        shared: &TetherReference,
    ) -> TetherReference {
        // `link_reference(c.t)` is `shared`'s link part: the same path at the same time.
        let link = TetherReference { platform: None, ..*shared };
        match &self.0.platform {
            Some(p) if Arc::ptr_eq(p, c.plant.platform()) => {
                TetherReference { platform: Some(c.plant.platform_state(c.x.t)), ..link }
            }
            Some(p) => TetherReference { platform: Some(p.state(c.t)), ..link },
            None => link,
        }
    }
}

/// A validated `[tether]` section: what a run needs.
#[derive(Debug, Clone)]
pub struct TetherSetup {
    /// The winch and link parameters.
    pub params: TetherParams,
    /// The platform's motion.
    pub platform: Arc<dyn PlatformMotion>,
    /// The link-coordinate reference.
    pub reference: TetherTrajectory,
    /// `q(0)`.
    pub q0: Vector3<f64>,
    /// The vehicle's initial rigid-body state.
    pub initial: RigidBodyState,
    /// The section as loaded.
    pub spec: TetherSpec,
    /// Whether the tether controller flies it (else a generic stack on the vehicle).
    pub dfl: bool,
}

impl TetherSpec {
    /// Validate the section against the vehicle and gravity.
    pub fn build(
        &self,
        vehicle: &hitch_dynamics::MultirotorParams,
        gravity: f64,
    ) -> Result<TetherSetup, SimError> {
        let winch_torque = match (self.winch_torque, self.steady_link_force) {
            (Some(_), Some(_)) => {
                return Err(ParamError::new(
                    "tether.winch_torque",
                    "given with tether.steady_link_force",
                    "one of the two (steady_link_force designs the torque)",
                )
                .into());
            }
            (Some(t), None) => t,
            (None, Some(f)) => winch_torque_for(f, self.winch_radius).map_err(at("tether"))?,
            (None, None) => -1.0,
        };
        check_non_negative("tether.wrench_lag", self.wrench_lag)?;
        // In the file's own unit (the plant checks its radians, a name the file does not have).
        if !(self.max_azimuth_deg > 0.0 && self.max_azimuth_deg < 90.0) {
            return Err(
                ParamError::new("tether.max_azimuth_deg", self.max_azimuth_deg, "in (0, 90) deg").into()
            );
        }
        let params = TetherParams {
            winch_inertia: self.winch_inertia,
            winch_radius: self.winch_radius,
            winch_torque,
            wrench_lag: self.wrench_lag,
            min_length: self.min_length,
            max_azimuth: self.max_azimuth_deg.to_radians(),
        };
        params.validate().map_err(at("tether"))?;
        self.encoders.validate().map_err(at("tether.encoders"))?;
        self.platform_feed.validate().map_err(at("tether.platform_feed"))?;
        if let Some(n) = &self.state_noise {
            n.validate().map_err(at("tether.state_noise"))?;
        }
        if let Some(p) = self.encoder_period {
            check_positive("tether.encoder_period", p)?;
        }
        check_non_negative("tether.score.transient", self.score.transient)?;
        let [a, b] = self.score.fit_window;
        if !(a.is_finite() && b.is_finite() && 0.0 <= a && a < b) {
            return Err(ParamError::new(
                "tether.score.fit_window",
                format!("[{a}, {b}]"),
                "0 <= start < end (s)",
            )
            .into());
        }
        let platform = self.platform.build()?;
        let r = &self.reference;
        hitch_core::error::check_finite("tether.reference.yaw_deg", r.yaw_deg)?;
        let yaw = r.yaw_deg.to_radians();
        let deg = |q: [f64; 3]| Vector3::new(q[0], q[1].to_radians(), q[2].to_radians());
        let model = TetherModel {
            mass: vehicle.mass,
            inertia: vehicle.inertia.diagonal(),
            winch_inertia: params.winch_inertia,
            winch_radius: params.winch_radius,
            winch_torque,
            gravity,
        };
        let reference = match r.kind.as_str() {
            "patrol" => patrol_reference_from(
                PatrolTimes { t_circ: r.t_circ, t_land: r.t_land, t_end: r.t_end },
                r.takeoff_length,
                r.landing_length,
                yaw,
                Some(platform.clone()),
            )
            .map_err(at("tether.reference"))?,
            "hold" => {
                let q = deg(r.q);
                check_link("tether.reference.q", &q)?;
                let path = hitch_trajectory::WaypointProblem {
                    waypoints: vec![q, q],
                    durations: vec![1.0],
                    order: 4,
                    start: hitch_trajectory::EndCondition::Rest,
                    end: hitch_trajectory::EndCondition::Rest,
                    t0: 0.0,
                }
                .solve()
                .map_err(at("tether.reference"))?
                .trajectory;
                let mut path = path;
                path.yaw = Some(
                    hitch_trajectory::PiecewisePolynomial1::new(vec![0.0, 1.0], vec![vec![yaw]])
                        .map_err(at("tether.reference"))?,
                );
                TetherTrajectory { path, platform: Some(platform.clone()) }
            }
            "plan" => {
                let waypoints: Vec<Vector3<f64>> = r.waypoints.iter().map(|w| deg(*w)).collect();
                for (i, w) in waypoints.iter().enumerate() {
                    check_link(&format!("tether.reference.waypoints[{i}]"), w)?;
                }
                let plan = TensionBoundedPlan {
                    waypoints,
                    durations: r.durations.clone(),
                    model,
                    f_min: r.f_min,
                    f_max: r.f_max,
                    yaw,
                };
                plan.solve(Some(platform.clone())).map_err(|e| match e {
                    hitch_trajectory::ConstrainedError::Invalid(p) => {
                        SimError::Param(p.within("tether.reference"))
                    }
                    other => SimError::Scenario(format!("tether.reference: {other}")),
                })?
            }
            other => {
                return Err(ParamError::new(
                    "tether.reference.type",
                    format!("{other:?}"),
                    "\"patrol\", \"hold\" or \"plan\"",
                )
                .into());
            }
        };
        let r0 = reference.eval(0.0);
        let off = deg(self.initial_offset);
        let q0 = r0.q[0] + off;
        check_link("tether.initial_offset", &q0).map_err(|e| match e {
            SimError::Param(mut p) => {
                p.expected = format!("a start q_d(0) + offset with {} ([l, φ, δ] at t = 0)", p.expected);
                SimError::Param(p)
            }
            other => other,
        })?;
        let quad = Multirotor::new(vehicle.clone()).map_err(at("vehicle"))?;
        let plant = TetheredVehicle::new(quad, params, platform.clone()).map_err(at("tether"))?;
        // Held at the start against gravity and the winch's steady pull f_L = −τ_W / r_W
        // (Tognon & Franchi eq. 4 at l'' = 0), along the link toward the winch.
        let f_l = -params.winch_torque / params.winch_radius;
        let d_w = platform.state(0.0).q_wc * hitch_core::tether::link_direction(q0.y, q0.z);
        let need = (Vector3::z() * vehicle.mass * gravity + d_w * f_l).norm();
        let (field, value) = match (self.winch_torque, self.steady_link_force) {
            (Some(t), _) => ("tether.winch_torque", format!("{t} N m")),
            (None, Some(f)) => ("tether.steady_link_force", format!("{f} N")),
            (None, None) => ("tether.steady_link_force", format!("{f_l} N (the default)")),
        };
        crate::check_lift(field, value, "holding the start against the link's pull", need, vehicle)?;
        let x0 = plant.holding_state(q0, yaw, gravity);
        use hitch_core::Plant;
        let initial = plant.vehicle(&x0);
        Ok(TetherSetup { params, platform, reference, q0, initial, spec: self.clone(), dfl: true })
    }
}

/// `l > 0` and `|δ| < π/2`.
fn check_link(field: &str, q: &Vector3<f64>) -> Result<(), SimError> {
    if !(q.x.is_finite() && q.x > 0.0) {
        return Err(ParamError::new(format!("{field}[0]"), q.x, "a link length > 0 (m)").into());
    }
    if !(q.z.is_finite() && q.z.abs() < std::f64::consts::FRAC_PI_2) {
        return Err(
            ParamError::new(format!("{field}[2]"), q.z.to_degrees(), "an azimuth in (-90, 90) deg").into()
        );
    }
    if !q.y.is_finite() {
        return Err(ParamError::new(format!("{field}[1]"), q.y, "a finite elevation").into());
    }
    Ok(())
}

impl TetherSetup {
    /// The tethered vehicle under the tether controller, with its encoders and platform feed,
    /// truth or noisy feedback, and the tether probe.
    /// Built, then handed to `k` (flown now, or prepared for a campaign).
    fn run_tether(&self, sc: &Scenario, opts: crate::RunOptions) -> Result<Box<dyn PreparedRun>, SimError> {
        let (setup, spec) = (self, &self.spec);
        let quad = Multirotor::new(sc.params.clone()).map_err(at("vehicle"))?;
        let plant = TetheredVehicle::new(quad, setup.params, setup.platform.clone()).map_err(at("tether"))?;
        let yaw0 = setup.reference.eval(0.0).yaw[0];
        let x0 = plant.holding_state(setup.q0, yaw0, sc.gravity);
        let true_model = plant.model(sc.gravity);
        let model = spec.model_error.apply(&true_model)?;
        let c = &sc.file.controller;
        let gains = c.tether_gains()?;
        let dfl = TetherDfl::new(model, gains).map_err(at("controller"))?;
        let probe = TetherProbe::new(
            spec.score.transient,
            (spec.score.fit_window[0], spec.score.fit_window[1]),
            true_model.steady_link_force(),
        );
        let e = &sc.file.estimator;
        match e.kind.as_str() {
            "mocap_imu" => {
                // The vehicle's IMU and a motion-capture system feed the IMU + mocap filter,
                // whose attitude and rate the controller uses ([estimator.imu], [estimator.mocap]).
                let imu = hitch_sim::sensors::Imu::new(e.imu).map_err(at("estimator.imu"))?;
                let mocap = hitch_sim::sensors::Mocap::new(e.mocap).map_err(at("estimator.mocap"))?;
                let params = hitch_estimation::mocap_imu::MocapImuParams {
                    mocap_position_std: e.mocap.position_std.max(1e-4),
                    attitude_gain: e.attitude_gain,
                    ..Default::default()
                };
                let filter = hitch_estimation::mocap_imu::MocapImuFilter::with_initial(params, &sc.initial);
                let fb = hitch_sim::feedback::Estimated::new(filter, imu, mocap);
                self.tether_stack(sc, plant, x0, dfl, fb, probe, opts)
            }
            _ => match &spec.state_noise {
                Some(n) => self.tether_stack(sc, plant, x0, dfl, *n, probe, opts),
                None => self.tether_stack(sc, plant, x0, dfl, Truth::default(), probe, opts),
            },
        }
    }

    /// The controller alone (ideal actuation) or followed by the allocation (rotors).
    #[allow(clippy::too_many_arguments)]
    fn tether_stack<F: Feedback<TetheredVehicle> + 'static>(
        &self,
        sc: &Scenario,
        plant: TetheredVehicle,
        x0: TetherState,
        dfl: TetherDfl,
        fb: F,
        probe: TetherProbe,
        opts: crate::RunOptions,
    ) -> Result<Box<dyn PreparedRun>, SimError> {
        if sc.file.vehicle.actuation == "ideal" {
            return self.tether_sim(sc, plant, x0, dfl, fb, probe, opts);
        }
        let alloc = Allocator::new(
            *plant.vehicle_model().layout(),
            sc.params.min_rotor_thrust(),
            sc.params.max_rotor_thrust(),
        )
        .map_err(at("vehicle"))?;
        self.tether_sim(sc, plant, x0, dfl.then(alloc), fb, probe, opts)
    }

    #[allow(clippy::too_many_arguments)]
    fn tether_sim<C, F>(
        &self,
        sc: &Scenario,
        plant: TetheredVehicle,
        x0: TetherState,
        ctrl: C,
        fb: F,
        probe: TetherProbe,
        opts: crate::RunOptions,
    ) -> Result<Box<dyn PreparedRun>, SimError>
    where
        C: hitch_core::Controller<
                Reference = TetherReference,
                Aux = (hitch_core::tether::TetherCoordinates, hitch_core::tether::PlatformFeed),
            > + 'static,
        C::Output: Into<hitch_core::Actuation> + Into<hitch_core::VehicleCommand> + Copy,
        F: Feedback<TetheredVehicle> + 'static,
    {
        let (setup, spec) = (self, &self.spec);
        let cfg = sc.run_config(&opts);
        let enc_period = spec.encoder_period.unwrap_or(cfg.control_period);
        let reference = OnPlantPlatform(setup.reference.clone());
        let b = Simulation::builder(plant, ctrl, reference)
            .feedback(fb)
            .aux_every(spec.platform_feed, cfg.control_period)
            .aux_every(spec.encoders, enc_period)
            .probe(probe)
            .disturbances(sc.disturbances.clone())
            .config(cfg);
        let sim = sc.with_options(b, opts).build()?;
        Ok(batched(sim, x0))
    }
}

/// The tethered vehicle's family: `plant.kind = "tether"`, `[tether]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct TetherFamily;

impl Family for TetherFamily {
    fn kind(&self) -> &'static str {
        "tether"
    }
    fn summary(&self) -> &'static str {
        "a multirotor tethered to a moving platform through a passive winch (Tognon & Franchi 2017)"
    }
    fn signals(&self) -> &'static [&'static str] {
        &["tether_coordinates", "platform_feed"]
    }
    fn controllers(&self) -> Vec<ControllerInfo> {
        vec![ControllerInfo {
            name: "tether_dfl",
            needs: &["tether_coordinates", "platform_feed"],
            summary: "the paper's dynamic feedback linearization on the link coordinates",
        }]
    }
    fn default_controller(&self) -> &'static str {
        "tether_dfl"
    }
    fn load(&self, cx: &LoadContext<'_>, section: Section<'_>) -> Result<Box<dyn Setup>, SimError> {
        let spec: TetherSpec = section.require(self.kind())?;
        let e = &cx.file.estimator;
        if cx.own_controller {
            if !(e.kind == "truth" || (e.kind == "mocap_imu" && e.gnss.is_none())) {
                return Err(ParamError::new(
                    "estimator.type",
                    format!("{:?}{}", e.kind, if e.gnss.is_some() { " with [estimator.gnss]" } else { "" }),
                    "\"truth\" or \"mocap_imu\" (without GNSS) under the tether controller",
                )
                .into());
            }
            if e.kind != "truth" && spec.state_noise.is_some() {
                return Err(ParamError::new(
                    "tether.state_noise",
                    "given with an estimator",
                    "only with estimator.type = \"truth\" (the noise stands in for an estimator)",
                )
                .into());
            }
        } else if spec.state_noise.is_some() {
            return Err(ParamError::new(
                "tether.state_noise",
                "given",
                format!(
                    "only under controller.type = \"tether_dfl\" ({:?} takes its state from [estimator])",
                    cx.controller
                ),
            )
            .into());
        }
        // A whole number of physics steps, named as the file names it (the harness would name
        // its own sensor's period).
        if let Some(p) = spec.encoder_period {
            hitch_sim::timing::steps_per_period("tether.encoder_period", p, cx.file.rates.physics_dt)?;
        }
        let mut setup = spec.build(cx.params, cx.gravity)?;
        setup.dfl = cx.own_controller;
        Ok(Box::new(setup))
    }
    fn matrix(&self) -> Option<MatrixSpec> {
        Some(MatrixSpec {
            scenario: include_str!("matrix.toml"),
            saturating: vec![("quad_hierarchical", HIERARCHICAL_SATURATES)],
        })
    }
}

/// Why Santos's hierarchical quadrotor controller loses the matrix's tethered vehicle
/// (`matrix.quad_hierarchical.tether`, measured with hitch-validation's matrix).
const HIERARCHICAL_SATURATES: &str = "the link's 5 N pull takes 73 % of the rotors' thrust at rest \
     (14.4 of 19.6 N, thrust-to-weight 2): while the winch reels the vehicle in, the hierarchical \
     law (which assumes its thrust is delivered) swings into an over-tilt at 2.45 s (hover) and \
     diverges in the step; on rotors with thrust to spare (ω_max 900 rad/s, thrust-to-weight 3.3) \
     the same law holds the closed-form offsets (`roomy_*`), so the loss is the thrust limit's";

impl Setup for TetherSetup {
    fn section(&self) -> Option<toml::Value> {
        toml::Value::try_from(&self.spec).ok()
    }
    fn start(&self) -> Option<RigidBodyState> {
        Some(self.initial)
    }
    fn own_reference(&self) -> Option<(crate::AnyReference, String)> {
        // The tether controller follows [tether.reference]; the vehicle reference is where the
        // vehicle starts (what the log draws before the first update).
        self.dfl.then(|| {
            let hover = hitch_trajectory::Hover { p: self.initial.p_w, yaw: self.initial.yaw() };
            (crate::AnyReference::Hover(hover), "[tether.reference]".to_string())
        })
    }
    fn prepare(&self, sc: &Scenario, opts: crate::RunOptions) -> Result<Box<dyn PreparedRun>, SimError> {
        if self.dfl {
            return self.run_tether(sc, opts);
        }
        // A generic stack flies the vehicle on its [reference]; the link is a disturbance it
        // does not model.
        let quad = Multirotor::new(sc.params.clone()).map_err(at("vehicle"))?;
        let plant = TetheredVehicle::new(quad, self.params, self.platform.clone()).map_err(at("tether"))?;
        let yaw0 = self.reference.eval(0.0).yaw[0];
        let x0 = plant.holding_state(self.q0, yaw0, sc.gravity);
        sc.generic_run(plant, x0, sc.reference.clone(), (), opts)
    }
    fn batches(&self) -> bool {
        true
    }
    /// The link's steady pull on the vehicle: at rest the link force is `f_L = −τ_W / r_W`
    /// (Tognon & Franchi 2017, eq. 4 with `l̈ = 0`), toward the winch; `None` on a platform
    /// that moves at t = 0.
    fn rest_force(&self, _scenario: &Scenario, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        let c = self.platform.state(0.0);
        let still = c.p_w[1..].iter().all(|d| d.norm() == 0.0) && c.w_c.iter().all(|w| w.norm() == 0.0);
        let d = (p - c.p_w[0]).try_normalize(1e-9)?;
        still.then(|| d * (self.params.winch_torque / self.params.winch_radius))
    }
}
