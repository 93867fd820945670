//! `[cooperative]`: several multirotors carrying one payload, each on its own cable
//! (`plant.kind = "cooperative"`, [`hitch_dynamics::cooperative`]), flown by the cooperative
//! controller ([`hitch_control::cooperative`], RotorTM's, with RotorTM's or hitch's
//! tension-bounded split) or by any generic stack on each vehicle with the payload as a
//! disturbance. The family runs its own loop (`run.rs`): a team of vehicles is more than the
//! single-vehicle harness flies, and the registry lets a family bring that without a change to
//! the loader, the CLI, the campaign runner or the validation driver.
//!
//! ```toml
//! [plant]
//! kind = "cooperative"
//! [vehicle]
//! preset = "snapdragonfly"       # every vehicle (or cooperative.vehicles, one preset each)
//! actuation = "ideal"            # RotorTM's vehicles take thrust and moment
//! [controller]
//! type = "cooperative"           # or a generic stack: se3, cascade, … on each vehicle
//! [reference]                    # the payload's trajectory
//! type = "circle"
//! center = [0.0, 0.0, 1.0]
//! radius = 0.5
//! speed = 0.3
//! [cooperative]
//! payload_mass = 0.278                                    # kg
//! payload_inertia = [0.00625019392, 0.00625019392, 0.01245978846]   # diagonal (absent: a point mass)
//! payload_extent = [0.31, 0.27, 0.02]                     # half extents: attachments lie within
//! # model_payload_mass = 0.36                             # the controller's (a model error)
//! # payload_start = [0.0, 0.0, 0.2]                       # below the hanging position: slack cables
//! feedforward = "flatness"       # the cable law's: "none" (RotorTM's, the default) or the
//!                                # payload–cable flatness map's cable rate and acceleration
//! # ground = 0.0                 # a point-mass payload's ground (m): it rests there until lifted
//! [[cooperative.cables]]
//! attach = [-0.1540, -0.267, 0.01125]                     # payload frame (m)
//! length = 1.0
//! [[cooperative.cables]]
//! attach = [0.3083, 0.0, 0.01125]
//! length = 1.0
//! [[cooperative.cables]]
//! attach = [-0.1540, 0.267, 0.01125]
//! length = 1.0
//! [cooperative.distribution]
//! type = "bounded"               # or "pseudo_inverse" (RotorTM's, the default)
//! t_min = 0.3                    # N: least upward pull per cable
//! t_max = 2.0                    # N: largest tension
//! max_angle_deg = 45.0           # largest cable angle from the vertical
//! [cooperative.gains]            # RotorTM's by default (triangular payload, snapdragonfly)
//! payload_kp = [3.08, 3.08, 6.25]
//! [cooperative.score]
//! from = 2.0                     # payload error and tensions scored from this time (s)
//! ```
//!
//! The payload starts hanging still and level at the reference's start under vertical cables,
//! each vehicle over its attachment at its cable's length, its rotors carrying its weight and
//! its cable's static tension; `payload_start` puts the payload elsewhere within the cables'
//! reach (nearer than a cable's length: that cable starts slack). The checks name the field: an
//! attachment outside `payload_extent`, a cable shorter than its vehicle's rotor span (the
//! vehicle would not clear the payload), two vehicles hanging closer than their arm lengths,
//! `vehicles` not one per cable, a point-mass payload held off its centre. (A point mass hangs
//! under one vehicle: several over vertical cables would share one spot, and are refused as too
//! close; the plant itself takes any number, `hitch_dynamics::cooperative`.)
//!
//! A generic stack on each vehicle follows the payload's reference raised to where that vehicle
//! hangs (its attachment plus its cable's length straight up); its model is `[vehicle]`'s, so
//! the cable's pull is a disturbance it does not model. Every controller reads the true states
//! (`[estimator]` must be the truth). Disturbances of `[[forces]]` and `[wind]` act on the
//! payload.
//!
//! Metrics: the payload's tracking (the standard set, and `rms_payload_err_m`,
//! `max_payload_err_m` from `score.from`), `min_tension_n` and `max_tension_n` over the cables
//! (at the control rate from `score.from`; a slack cable counts as 0), `max_payload_tilt_deg`,
//! `slack_events`, `taut_events`, `max_taut_impulse_ns`; under the cooperative controller
//! `max_wrench_residual` (the split's wrench against the one asked) and, with the bounded split,
//! `samples_outside_tension_bounds` and `split_failures` (control steps at which the cone
//! program gave no solution and the unbounded least-norm split was flown instead); with a
//! `ground`, `liftoff_events`, `touchdown_events` and `liftoff_time_s` (the first; NaN if
//! never).

mod run;
mod section;

pub use section::{CableSpec, CooperativeSetup, CooperativeSpec, DistributionSpec, GainsSpec, ScoreSpec};

use crate::Scenario;
use crate::prepared::PreparedRun;
use crate::registry::{Bound, CaseSpec, ControllerInfo, Family, LoadContext, Section, Setup};
use hitch_core::{ParamError, RigidBodyState};
use hitch_sim::SimError;

/// The cooperative-transport family: `plant.kind = "cooperative"`, `[cooperative]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct CooperativeFamily;

impl Family for CooperativeFamily {
    fn kind(&self) -> &'static str {
        "cooperative"
    }
    fn summary(&self) -> &'static str {
        "several multirotors carrying one payload on cables, slack or taut (RotorTM's system)"
    }
    fn signals(&self) -> &'static [&'static str] {
        &["cooperative"]
    }
    fn controllers(&self) -> Vec<ControllerInfo> {
        vec![ControllerInfo {
            name: "cooperative",
            needs: &["cooperative"],
            summary: "RotorTM's cooperative payload controller: payload wrench, cable forces, each vehicle's cable and attitude",
        }]
    }
    fn default_controller(&self) -> &'static str {
        "cooperative"
    }
    fn scenarios(&self) -> Vec<(&'static str, &'static str)> {
        vec![
            ("cooperative_hover", include_str!("scenarios/cooperative_hover.toml")),
            ("cooperative_circle", include_str!("scenarios/cooperative_circle.toml")),
            ("cooperative_circle_bounded", include_str!("scenarios/cooperative_circle_bounded.toml")),
            ("cooperative_figure_eight", include_str!("scenarios/cooperative_figure_eight.toml")),
            ("cooperative_mass_error", include_str!("scenarios/cooperative_mass_error.toml")),
            ("cooperative_snap", include_str!("scenarios/cooperative_snap.toml")),
            ("cooperative_lift", include_str!("scenarios/cooperative_lift.toml")),
            ("cooperative_climb", include_str!("scenarios/cooperative_climb.toml")),
            ("cooperative_climb_bounded", include_str!("scenarios/cooperative_climb_bounded.toml")),
            ("cooperative_minsnap", include_str!("scenarios/cooperative_minsnap.toml")),
        ]
    }
    fn cases(&self) -> Vec<CaseSpec> {
        let c = |m: &str, b: Bound, src: &str| (m.to_string(), b, src.to_string());
        // RotorTM's triangle under vertical cables, g = 9.81: Σ T = m_L g, no moment; with
        // attachment 1 on the x axis and 0, 2 mirrored, T₁ = m_L g · 0.154/(0.3083 + 0.154).
        let w = 0.278 * 9.81;
        let t1 = w * 0.1540 / (0.3083 + 0.1540);
        let t0 = (w - t1) / 2.0;
        let hang = "closed form: the payload's static tensions under vertical cables (Σ T = m_L g, no moment), 1e-6 N";
        // +30 %: the payload's PD and every vehicle's share of its acceleration command add
        // (m_model + Σ m_i) k_p,z e = Δm g at rest.
        let sag = (0.3614 - 0.278) * 9.81 / ((0.278 + 3.0 * 0.25) * 6.25);
        // The snap: 0.3 m of free fall, then the plastic impulse μ v with μ = m_Q m_L/(m_Q + m_L).
        let j = 0.25 * 0.1 / 0.35 * (2.0 * 9.81 * 0.3f64).sqrt();
        // The lift: the vehicle climbs 0.7 → 2 m on the rest-to-rest minimum-snap segment
        // z = 0.7 + 1.3 s(τ), s = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷, τ = (t − 1)/4; the cable tightens
        // where s = 0.3/1.3, at the speed 1.3/4 s'(τ), and the impulse is μ times it.
        let s = |t: f64| t.powi(4) * (35.0 + t * (-84.0 + t * (70.0 - 20.0 * t)));
        let (mut lo, mut hi) = (0.0f64, 0.5f64);
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            if s(m) < 0.3 / 1.3 { lo = m } else { hi = m }
        }
        let t_lift = 1.0 + 4.0 * lo;
        let v_lift = 1.3 / 4.0 * 140.0 * lo.powi(3) * (1.0 - lo).powi(3);
        let j_lift = 0.25 * 0.1 / 0.35 * v_lift;
        // Lifted and hanging still under SE(3) (no model of the load): k_p,z m_Q e = m_L g.
        let sag_lift = 0.1 * 9.81 / (0.25 * 8.0);
        vec![
            CaseSpec {
                id: "cooperative.hover".into(),
                title: "three vehicles hold RotorTM's triangular payload still: the hanging state is the controller's equilibrium, the tensions the closed form's".into(),
                scenario: "cooperative_hover",
                criteria: vec![
                    c("max_payload_err_m", Bound::AtMost(1e-9), "closed form: the payload hanging still at the reference is an equilibrium of the plant under the controller"),
                    c("min_tension_n", Bound::AtLeast(t1 - 1e-6), hang),
                    c("min_tension_n", Bound::AtMost(t1 + 1e-6), hang),
                    c("max_tension_n", Bound::AtLeast(t0 - 1e-6), hang),
                    c("max_tension_n", Bound::AtMost(t0 + 1e-6), hang),
                ],
            },
            CaseSpec {
                id: "cooperative.circle".into(),
                title: "the triangular payload around a 0.5 m circle every 8 s under RotorTM's controller and split".into(),
                scenario: "cooperative_circle",
                criteria: vec![
                    c("rms_payload_err_m", Bound::AtMost(0.03), "hitch requirement: the payload within 3 cm RMS once on the circle (2.58 cm measured; RotorTM's controller has no feedforward of the cables' own dynamics)"),
                    c("slack_events", Bound::AtMost(0.0), "hitch requirement: every cable stays taut"),
                ],
            },
            CaseSpec {
                id: "cooperative.circle_bounded".into(),
                title: "the same circle with hitch's tension-bounded split: every cable within [0.3, 1.5] N at every control step".into(),
                scenario: "cooperative_circle_bounded",
                criteria: vec![
                    c("samples_outside_tension_bounds", Bound::AtMost(0.0), "hitch requirement: the bounded split's bounds hold on the plant's tensions at every control step (RotorTM's split stays within them on this circle too: 0.907-0.912 N in cooperative.circle)"),
                    c("rms_payload_err_m", Bound::AtMost(0.03), "hitch requirement: as cooperative.circle"),
                ],
            },
            CaseSpec {
                id: "cooperative.figure_eight".into(),
                title: "the triangular payload along a 2 m × 1 m figure-eight rising and falling 0.2 m every 12 s".into(),
                scenario: "cooperative_figure_eight",
                criteria: vec![
                    c("rms_payload_err_m", Bound::AtMost(0.06), "hitch requirement: the payload within 6 cm RMS once on the eight (4.71 cm measured, 0.83 m/s at most; RotorTM's controller feeds forward the reference's acceleration only)"),
                    c("slack_events", Bound::AtMost(0.0), "hitch requirement: every cable stays taut"),
                ],
            },
            CaseSpec {
                id: "cooperative.minsnap".into(),
                title: "the triangular payload through five waypoints on a minimum-snap path, the cable law fed forward by the payload–cable flatness map".into(),
                scenario: "cooperative_minsnap",
                criteria: vec![
                    c("rms_payload_err_m", Bound::AtMost(0.02), "hitch requirement: within 2 cm RMS with the flatness feedforward (1.06 cm measured; the same run with RotorTM's cable law, cooperative.feedforward = \"none\", has 7.23 cm)"),
                    c("max_payload_err_m", Bound::AtMost(0.04), "hitch requirement: within 4 cm at worst (2.15 cm measured; 15.1 cm with RotorTM's cable law)"),
                    c("slack_events", Bound::AtMost(0.0), "hitch requirement: every cable stays taut"),
                ],
            },
            CaseSpec {
                id: "cooperative.climb".into(),
                title: "the triangular payload lifted 1.5 m in 2 s with RotorTM's split: the cables pull past the bound hitch's split keeps in cooperative.climb_bounded".into(),
                scenario: "cooperative_climb",
                criteria: vec![
                    c("max_tension_n", Bound::AtLeast(1.05), "RotorTM's split bounds no tension: on this climb it asks up to 1.173 N, over cooperative.climb_bounded's t_max = 1.05 N (the hanging tensions 0.908 N plus the climb's 2.9 m/s²)"),
                    c("rms_payload_err_m", Bound::AtMost(0.003), "hitch requirement: RotorTM's controller tracks the climb within 3 mm RMS (1.2 mm measured)"),
                    c("slack_events", Bound::AtMost(0.0), "hitch requirement: every cable stays taut"),
                ],
            },
            CaseSpec {
                id: "cooperative.climb_bounded".into(),
                title: "the same climb with hitch's tension-bounded split: every cable within [0.3, 1.05] N, the climb slowed where the bound binds".into(),
                scenario: "cooperative_climb_bounded",
                criteria: vec![
                    c("max_tension_n", Bound::AtMost(1.05 * 1.005), "hitch requirement: the plant's tensions within t_max = 1.05 N to 0.5 % (the split commands within it; the tension departs from the command over the 10 ms hold: 0.03 % measured, against 1.173 N under RotorTM's split)"),
                    c("min_tension_n", Bound::AtLeast(0.3), "hitch requirement: within t_min = 0.3 N"),
                    c("slack_events", Bound::AtMost(0.0), "hitch requirement: every cable stays taut"),
                    c("rms_payload_err_m", Bound::AtMost(0.09), "hitch requirement: the bounded climb lags, within 9 cm RMS (7.4 cm measured: the cables' 3.15 N cannot give the payload the climb's 3.5 N)"),
                ],
            },
            CaseSpec {
                id: "cooperative.mass_error".into(),
                title: "the payload 30 % heavier than the controller believes: the sag RotorTM's PD predicts".into(),
                scenario: "cooperative_mass_error",
                criteria: vec![
                    c("rms_payload_err_m", Bound::AtLeast(sag * 0.99), "closed form: Δm g / ((m_model + Σ m_i) k_p,z) = 0.1273 m at rest (the payload's PD and each vehicle's share of the acceleration command), within 1 %"),
                    c("rms_payload_err_m", Bound::AtMost(sag * 1.01), "closed form, as above"),
                    c("slack_events", Bound::AtMost(0.0), "hitch requirement: every cable stays taut"),
                ],
            },
            CaseSpec {
                id: "cooperative.snap".into(),
                title: "a point mass falls 0.3 m on its slack cable and is caught: the plastic impulse of the closed form".into(),
                scenario: "cooperative_snap",
                criteria: vec![
                    c("taut_events", Bound::AtLeast(1.0), "the cable tightens once the payload has fallen its slack"),
                    c("max_taut_impulse_ns", Bound::AtLeast(j), "closed form: μ √(2 g h), μ = m_Q m_L/(m_Q + m_L), h = 0.3 m (0.1733 N s), the vehicle held still by SE(3)"),
                    c("max_taut_impulse_ns", Bound::AtMost(j * 1.005), "closed form, plus at most one physics step's fall past the cable's length (0.4 %)"),
                ],
            },
            CaseSpec {
                id: "cooperative.lift".into(),
                title: "a vehicle climbing on a minimum-snap path lifts a point mass off the ground: the cable jerks taut when and as hard as the closed form says, and the load hangs at SE(3)'s sag".into(),
                scenario: "cooperative_lift",
                criteria: vec![
                    c("liftoff_events", Bound::AtLeast(1.0), "hitch requirement: the payload leaves the ground once"),
                    c("liftoff_events", Bound::AtMost(1.0), "hitch requirement: once (no hop back onto the ground)"),
                    c("touchdown_events", Bound::AtMost(0.0), "hitch requirement: never dropped"),
                    c("liftoff_time_s", Bound::AtLeast(t_lift - 0.002), "closed form: the minimum-snap climb reaches the cable's length at 2.4725 s (s(τ) = 0.3/1.3), within two physics steps"),
                    c("liftoff_time_s", Bound::AtMost(t_lift + 0.002), "closed form, as above"),
                    c("max_taut_impulse_ns", Bound::AtLeast(j_lift * 0.995), "closed form: μ v, μ = m_Q m_L/(m_Q + m_L), v = 0.5727 m/s the climb's speed there (0.04090 N s), within 0.5 % (SE(3)'s tracking and one physics step)"),
                    c("max_taut_impulse_ns", Bound::AtMost(j_lift * 1.005), "closed form, as above"),
                    c("rms_payload_err_m", Bound::AtLeast(sag_lift * 0.99), "closed form: SE(3) without the load in its model hangs it m_L g/(m_Q k_p,z) = 0.4905 m low (medium_quad k_p,z = 8), within 1 %"),
                    c("rms_payload_err_m", Bound::AtMost(sag_lift * 1.01), "closed form, as above"),
                ],
            },
        ]
    }
    fn campaigns(&self) -> Vec<(&'static str, &'static str)> {
        vec![("cooperative_circle_mc", include_str!("campaigns/cooperative_circle_mc.toml"))]
    }
    fn load(&self, cx: &LoadContext<'_>, section: Section<'_>) -> Result<Box<dyn Setup>, SimError> {
        let spec: CooperativeSpec = section.require(self.kind())?;
        if cx.file.estimator.kind != "truth" {
            return Err(ParamError::new(
                "estimator.type",
                format!("{:?}", cx.file.estimator.kind),
                "\"truth\" for the cooperative plant (its controllers read the true states)",
            )
            .into());
        }
        let i = &cx.file.initial;
        if i.start_on_reference || i.position.is_some() || i.velocity != [0.0; 3] || i.yaw_deg != 0.0 {
            return Err(ParamError::new(
                "initial",
                "given",
                "absent for the cooperative plant: the payload starts hanging at the reference's start (or at cooperative.payload_start)",
            )
            .into());
        }
        let mut setup = spec.build(cx.params, cx.gravity)?;
        for (k, v) in setup.plant.vehicle_models().iter().enumerate() {
            let share = setup.plant.static_tensions(cx.gravity).map(|t| t[k]).unwrap_or(0.0);
            crate::check_lift(
                &format!("cooperative.cables[{k}]"),
                format!("{share:.3} N of the payload's weight"),
                "hovering with its share of the payload",
                v.params().mass * cx.gravity + share,
                v.params(),
            )?;
        }
        // The start, checked now (the payload within every cable's reach): at the reference's
        // start, or over cooperative.payload_start when there is no [reference].
        let p0 = if cx.file.reference.kind.is_empty() {
            spec.payload_start.map(nalgebra::Vector3::from)
        } else {
            use hitch_core::Trajectory;
            Some(cx.file.reference.build()?.eval(0.0).p)
        };
        if let Some(p0) = p0 {
            setup.initial_state(&p0)?;
        }
        setup.own = cx.own_controller;
        if !setup.own && setup.feedforward != hitch_control::cooperative::CableFeedforward::None {
            return Err(ParamError::new(
                "cooperative.feedforward",
                format!("{:?} with controller.type = {:?}", spec.feedforward, cx.file.controller.kind),
                "\"none\" unless the cooperative controller flies (the feedforward is its cable law's)",
            )
            .into());
        }
        Ok(Box::new(setup))
    }
}

impl Setup for CooperativeSetup {
    fn section(&self) -> Option<toml::Value> {
        toml::Value::try_from(&self.spec).ok()
    }
    fn start(&self) -> Option<RigidBodyState> {
        let p = self.spec.payload_start?;
        Some(RigidBodyState::at_rest(nalgebra::Vector3::new(p[0], p[1], p[2])))
    }
    fn prepare(&self, sc: &Scenario, opts: crate::RunOptions) -> Result<Box<dyn PreparedRun>, SimError> {
        // Fail on a bad start now, not inside the run.
        use hitch_core::Trajectory;
        self.initial_state(&sc.reference.eval(0.0).p)?;
        let (me, sc) = (self.clone(), sc.clone());
        Ok(crate::prepared::lazy(move || run::run(&me, &sc, opts)))
    }
}
