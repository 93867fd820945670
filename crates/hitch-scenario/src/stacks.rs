//! The generic controller stacks: controllers that need nothing but the vehicle's state, built
//! from `[controller]` and `[estimator]` for **any** plant — hitch's or a user's.
//!
//! | `controller.type` | stack |
//! |---|---|
//! | `se3` | geometric SE(3) (Lee et al. 2010) with flatness feedforward → allocation |
//! | `cascade` | position PD → acceleration inversion → attitude → rate → allocation |
//! | `freyja` | Freyja's LQG (Kulkarni et al. 2021) → inversion → attitude → rate → allocation |
//! | `euler_pid` | the Euler-angle position cascade of Mohammadi et al. (2021, eq. 5) → actuation |
//! | `quad_backstepping` | Santos's backstepping position controller (Sec. 3.1, the paper's gains) → rate → allocation |
//! | `quad_hierarchical` | Santos's hierarchical position controller (Sec. 3.2, default gains) → rate → allocation |
//!
//! The allocation is the vehicle's (`[vehicle]`, its rotor layout and thrust bounds) unless
//! `vehicle.actuation = "ideal"`. The controller's model is the vehicle's ([`Scenario::model`]).
//! The feedback is `[estimator]`'s: the truth, the IMU + motion-capture filter (optionally with
//! GNSS), or the error-state EKF on IMU + GNSS (+ compass) — each generic over the plant, since
//! an IMU feels the plant's own specific force ([`hitch_core::Plant::specific_force_b`]).
//!
//! A family builds a run of its plant under one of these with [`Scenario::generic_run`]; the
//! result is a monomorphized simulation, flown alone or side by side in lanes.

use crate::fields::{at, v3};
use crate::prepared::{Armed, Post, PreparedRun, batched_with_post};
use crate::{RunOptions, Scenario};
use hitch_control::backstepping::{BacksteppingGains, QuadBackstepping};
use hitch_control::force_control::{CascadeGains, PositionCascade};
use hitch_control::hierarchical::{QuadHierarchical, QuadHierarchicalGains};
use hitch_control::prelude::*;
use hitch_control::stack::Boxed;
use hitch_core::lanes::BatchPlant;
use hitch_core::{FlatReference, RotorLayout};
use hitch_estimation::eskf::Eskf;
use hitch_estimation::mocap_imu::{MocapImuFilter, MocapImuParams};
use hitch_sim::SimError;
use hitch_sim::feedback::{Aided, Estimated, Feedback, Scheduled, Truth};
use hitch_sim::harness::{Integrator, Rk4, Simulation};
use hitch_sim::operator::Operated;
use hitch_sim::probe::Probe;
use hitch_sim::reference::ReferenceSource;
use hitch_sim::sensors::{Imu, Mocap};

/// A controller a family offers (beyond the generic stacks), or a generic stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControllerInfo {
    /// `controller.type` in a scenario file.
    pub name: &'static str,
    /// The plant signals it reads besides the vehicle's state ([`crate::Family::signals`] names
    /// them).
    pub needs: &'static [&'static str],
    /// One line for `hitch list`.
    pub summary: &'static str,
}

/// The generic stacks, in report order: each needs nothing but the vehicle's state.
pub const GENERIC: &[ControllerInfo] = &[
    ControllerInfo { name: "se3", needs: &[], summary: "geometric SE(3) with flatness feedforward" },
    ControllerInfo {
        name: "freyja",
        needs: &[],
        summary: "Freyja's LQG with its bias observer over the lowering layers",
    },
    ControllerInfo {
        name: "cascade",
        needs: &[],
        summary: "position PD over acceleration inversion, attitude and rate",
    },
    ControllerInfo {
        name: "euler_pid",
        needs: &[],
        summary: "Mohammadi et al.'s Euler-angle position cascade (eq. 5)",
    },
    ControllerInfo {
        name: "quad_backstepping",
        needs: &[],
        summary: "Santos's backstepping position controller over the rate loop",
    },
    ControllerInfo {
        name: "quad_hierarchical",
        needs: &[],
        summary: "Santos's hierarchical position controller over the rate loop",
    },
];

impl Scenario {
    /// The vehicle's rotor layout (`[vehicle]`).
    pub fn layout(&self) -> Result<RotorLayout, SimError> {
        Ok(*hitch_dynamics::Multirotor::new(self.params.clone()).map_err(at("vehicle"))?.layout())
    }

    /// A run of `plant` from `x0` under the generic stack of `[controller]`, fed back as
    /// `[estimator]` says, following `reference`, scored by `probe` (`()` for none), integrated
    /// by RK4.
    pub fn generic_run<P, R, Q>(
        &self,
        plant: P,
        x0: P::State,
        reference: R,
        probe: Q,
        opts: RunOptions,
    ) -> Result<Box<dyn PreparedRun>, SimError>
    where
        P: BatchPlant + 'static,
        P::State: 'static,
        R: ReferenceSource<P, Output = FlatReference> + 'static,
        Q: Probe<P, FlatReference, ()> + 'static,
    {
        self.generic_run_with::<P, R, Q, Rk4>(plant, x0, reference, probe, opts)
    }

    /// [`Scenario::generic_run`] with the integrator `I`.
    pub fn generic_run_with<P, R, Q, I>(
        &self,
        plant: P,
        x0: P::State,
        reference: R,
        probe: Q,
        opts: RunOptions,
    ) -> Result<Box<dyn PreparedRun>, SimError>
    where
        P: BatchPlant + 'static,
        P::State: 'static,
        R: ReferenceSource<P, Output = FlatReference> + 'static,
        Q: Probe<P, FlatReference, ()> + 'static,
        I: Integrator<P::State> + 'static,
    {
        let run = Run::<P, R, Q, I> { plant, x0, reference, probe, opts, _i: std::marker::PhantomData };
        self.with_feedback(run, self.generic_stack()?)
    }

    /// The generic stack of `[controller]` for the vehicle of `[vehicle]`, boxed: what
    /// [`Scenario::generic_run`] flies, for a family that runs its own loop (several vehicles,
    /// each with a stack of its own). Its input is the vehicle's state as it is (no estimator).
    pub fn generic_stack(&self) -> Result<GenericStack, SimError> {
        let model = self.model()?;
        let c = &self.file.controller;
        let p = &self.params;
        let layout = self.layout()?;
        let alloc =
            Allocator::new(layout, p.min_rotor_thrust(), p.max_rotor_thrust()).map_err(at("vehicle"))?;
        let ideal = self.file.vehicle.actuation == "ideal";
        let lowering_gains = LoweringGains {
            attitude: v3(c.attitude_gain),
            max_rate: v3(c.max_rate),
            rate: v3(c.rate_gain),
            max_tilt: c.max_tilt_deg.to_radians(),
        };
        let lower = || lowering(model, lowering_gains);
        let rate = RateController { model, k: v3(c.rate_gain) };
        macro_rules! fly {
            ($stack:expr) => {{
                let stack = $stack;
                if ideal { Ok(Boxed::new(stack)) } else { Ok(Boxed::new(stack.then(alloc))) }
            }};
        }
        match c.kind.as_str() {
            "se3" => {
                let mut se3 = Se3Controller::new(model, self.se3_gains()?);
                se3.rate_feedforward = c.rate_feedforward;
                fly!(se3)
            }
            "freyja" => fly!(self.freyja()?.then(lower())),
            "cascade" => {
                let g = self.se3_gains()?;
                fly!(cascade(model, g.kp, g.kv, lowering_gains))
            }
            "quad_backstepping" => {
                let law =
                    QuadBackstepping::new(model, BacksteppingGains::paper()).map_err(at("controller"))?;
                fly!(law.then(rate))
            }
            "quad_hierarchical" => {
                let law = QuadHierarchical::new(model, QuadHierarchicalGains::default())
                    .map_err(at("controller"))?;
                fly!(law.then(rate))
            }
            "euler_pid" => {
                let law = PositionCascade::new(model, CascadeGains::for_inertia(&p.inertia.diagonal()))
                    .map_err(at("controller"))?;
                Ok(Boxed::new(law.then(self.actuate(&layout)?)))
            }
            other => Err(hitch_core::ParamError::new(
                "controller.type",
                format!("{other:?}"),
                format!("a generic stack, one of {:?}", GENERIC.iter().map(|c| c.name).collect::<Vec<_>>()),
            )
            .into()),
        }
    }

    /// The feedback `[estimator]` asks for, then the simulation.
    fn with_feedback<P, R, Q, I>(
        &self,
        run: Run<P, R, Q, I>,
        ctrl: Stack,
    ) -> Result<Box<dyn PreparedRun>, SimError>
    where
        P: BatchPlant + 'static,
        P::State: 'static,
        R: ReferenceSource<P, Output = FlatReference> + 'static,
        Q: Probe<P, FlatReference, ()> + 'static,
        I: Integrator<P::State> + 'static,
    {
        let e = &self.file.estimator;
        if e.kind == "truth" {
            return self.finish(run, ctrl, Truth::default());
        }
        if e.kind == "eskf" {
            let imu = Imu::new(e.imu).map_err(at("estimator.imu"))?;
            let seed = run.opts.seed.unwrap_or(self.config.seed);
            let filter = Eskf::new(e.eskf_params(), &e.initial_estimate(&self.initial, seed))
                .map_err(at("estimator"))?;
            let g = e.gnss.as_ref().expect("validated: eskf has a GNSS section");
            let gnss = Scheduled::new(g.receiver, "estimator.gnss", g.period, g.latency, g.dropout)?;
            return match &e.compass {
                None => self.finish(run, ctrl, boxed(Aided::new(filter, imu, gnss))),
                Some(c) => {
                    let compass = c.scheduled()?;
                    self.finish(run, ctrl, boxed(Aided::new(filter, imu, (gnss, compass))))
                }
            };
        }
        let imu = Imu::new(e.imu).map_err(at("estimator.imu"))?;
        let mocap = Mocap::new(e.mocap).map_err(at("estimator.mocap"))?;
        let mut params = MocapImuParams {
            mocap_position_std: e.mocap.position_std.max(1e-4),
            attitude_gain: e.attitude_gain,
            ..Default::default()
        };
        match &e.gnss {
            None => {
                let filter = MocapImuFilter::with_initial(params, &self.initial);
                self.finish(run, ctrl, boxed(Estimated::new(filter, imu, mocap)))
            }
            Some(g) => {
                // Each aiding sensor on its own stream; the mocap keeps its own latency queue.
                let r = &g.receiver;
                params.gnss_position_std = r.horizontal_std.max(r.vertical_std).max(1e-3);
                params.gyro_noise_density = e.imu.gyro_noise_density;
                params.mocap_attitude_std = e.mocap.attitude_std;
                let period = e.mocap.period;
                let aiding = (
                    Scheduled::new(mocap, "estimator.mocap", period, 0.0, 0.0)?,
                    Scheduled::new(*r, "estimator.gnss", g.period, g.latency, g.dropout)?,
                );
                let filter = MocapImuFilter::with_initial(params, &self.initial);
                self.finish(run, ctrl, boxed(Aided::new(filter, imu, aiding)))
            }
        }
    }

    /// Build the simulation, ready to fly alone or in lanes.
    fn finish<P, R, Q, I, F>(
        &self,
        run: Run<P, R, Q, I>,
        ctrl: Stack,
        fb: F,
    ) -> Result<Box<dyn PreparedRun>, SimError>
    where
        P: BatchPlant + 'static,
        P::State: 'static,
        R: ReferenceSource<P, Output = FlatReference> + 'static,
        Q: Probe<P, FlatReference, ()> + 'static,
        I: Integrator<P::State> + 'static,
        F: Feedback<P> + 'static,
    {
        let Run { plant, x0, reference, probe, mut opts, .. } = run;
        let cfg = self.run_config(&opts);
        // Steered by an operator, or as it is (one type either way: one simulation compiled).
        let reference = match opts.operator.take() {
            Some(source) => Operated::with_operator(reference, source, self.file.operator.config()?),
            None => Operated::new(reference),
        };
        let b = Simulation::builder(plant, ctrl, reference)
            .feedback(fb)
            .integrator::<I>()
            .probe(probe)
            .disturbances(self.disturbances.clone())
            .config(cfg);
        let sim = self.with_options(b, opts).build()?;
        Ok(batched_with_post(Armed { sim, x0 }, Post::of(&self.reference)))
    }
}

/// Every generic stack, boxed: the simulation is compiled once per plant, reference, probe,
/// integrator and feedback (the truth, or any estimator boxed), not once more for each of the
/// stacks' types (eleven with and without the allocation) and each estimator's wiring (four),
/// for one indirect call per control tick ([`Boxed`]). Before the boxes, `hitch-scenario`'s
/// library took 206 s to build alone on 2 cores (48 s with the stacks boxed).
/// A generic stack, boxed: flat reference in, actuation out ([`Scenario::generic_stack`]).
pub type GenericStack = Boxed<FlatReference>;
type Stack = GenericStack;

/// An estimator's feedback, boxed: the truth flies monomorphized (the campaigns' usual case, at
/// a few thousand instructions a step), every estimator under one simulation type (its IMU
/// draws and prediction dwarf the indirect call).
fn boxed<P: hitch_core::Plant + 'static>(f: impl Feedback<P> + 'static) -> Box<dyn Feedback<P>> {
    Box::new(f)
}

/// A run's plant, start, reference, probe and options on their way through the stack's layers.
struct Run<P: hitch_core::Plant, R, Q, I> {
    plant: P,
    x0: P::State,
    reference: R,
    probe: Q,
    opts: RunOptions,
    _i: std::marker::PhantomData<I>,
}
