//! `freyja.docking` (Freyja paper, Sec. IV-C, Figs. 6–7): meet a target moving along a zipline,
//! planned and replanned in the loop from intermittent GNSS fixes of the target and, within
//! 3 m, a precise relative sensor on the vehicle.
//!
//! The paper gives the task, not its numbers; the ones chosen here, stated:
//!
//! - **Target**: a motorised trolley on a zipline from (−50, 12, 10) m to (50, 12, 10) m with a
//!   5 m sag at mid-span, at a constant ground speed of 2.5 m/s from t = 0: straight in the
//!   horizontal plane, parabolic in height (the paper: "moves in a straight-line in the lateral
//!   plane, but affects a parabolic sag in the vertical axis"). Its motion model is then exact:
//!   constant velocity horizontally, constant acceleration vertically.
//! - **Target GNSS**: the target's own single-point fixes sent to the vehicle, 5 Hz, 1.5 m
//!   horizontal and 3 m vertical σ ([`hitch_sim::sensors::Gnss::standard`]), 30 % lost
//!   ("intermittent observations of the target ... through its GPS data"). Extrapolated to the
//!   meeting, the fit of these alone errs by 0.3–2 m (`gnss_only_pred_err_m`): the relative
//!   sensor, and replanning on it in the loop, close the rest.
//! - **Relative sensor**: a camera seeing a fiducial on the target, 10 Hz when the target is
//!   within 3 m (the paper: "in close approaches (< 2–3 m)"), σ = 1 cm + 1 % of the range per
//!   axis, 10 % of frames lost; its relative position is added to the vehicle's own estimate
//!   (the ESKF's, on RTK), taken with a further 2 cm σ (the RTK fix's).
//! - **Vehicle**: the shipped `freyja_docking` scenario: the F450 on Freyja's LQG with
//!   feedforward and bias compensation, ESKF on IMU + RTK-GNSS + compass, in a 2 m/s breeze.
//!   It hovers at (0, 5, 5) m collecting fixes for 20 s (as the paper's vehicle collects
//!   observations before starting its path at about 30 s).
//! - **Planner** ([`hitch_trajectory::plan_intercept`], minimum snap, |v| ≤ 5 m/s,
//!   |a| ≤ 4 m/s²): at 20 s the earliest feasible meeting with the weighted fit of all fixes
//!   ([`hitch_trajectory::fit_target_weighted`]); then at every new observation a refit and a
//!   replan to the same meeting time from the current reference state (position to jerk, so
//!   the reference stays C³), or to the earliest feasible time again if that one breaks a bound;
//!   no replanning in the last 0.3 s. After the meeting the vehicle follows the latest fit.
//!
//! Flown over [`SEEDS`]. Metrics: `plan_to_dock_time_s` (first plan to the meeting; paper:
//! "planning and interception occurring in under 8 s"), `dock_pos_err_m`, `dock_vel_err_mps`
//! (vehicle against the true target at the meeting time), `dock_ref_err_m` (the final plan's
//! meeting point against the truth: the estimation's share), and what the relative sensor
//! bought: `gnss_only_pred_err_m`, the error at the meeting time of the fit just before the
//! first relative observation; each for the first seed, and `worst_*`, `median_*` over all.

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun, scenario_details};
use hitch_core::{FlatReference, Trajectory};
use hitch_dynamics::Multirotor;
use hitch_scenario::{RunOptions, Scenario};
use hitch_sim::SimError;
use hitch_sim::log::scene::{Color, Entity};
use hitch_sim::metrics::Metrics;
use hitch_sim::probe::{Probe, ProbeContext, ProbeLog};
use hitch_sim::reference::{ReferenceContext, ReferenceSource};
use hitch_sim::rng::SimRng;
use hitch_trajectory::{
    InterceptOptions, InterceptTrajectory, MotionModel, TargetObservation, TargetPrediction, VehicleStart,
    fit_target_weighted, plan_intercept,
};
use nalgebra::Vector3;
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use serde_json::json;
use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;

/// A target on a zipline: straight between two anchors in the horizontal plane, a parabolic
/// sag in height, at a constant ground speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zipline {
    /// Start anchor (m).
    pub a: Vector3<f64>,
    /// End anchor (m).
    pub b: Vector3<f64>,
    /// Sag at mid-span below the straight chord (m).
    pub sag: f64,
    /// Ground speed (m/s).
    pub speed: f64,
}

impl Zipline {
    /// The case's zipline; see the module docs.
    pub fn case() -> Self {
        Self { a: Vector3::new(-50.0, 12.0, 10.0), b: Vector3::new(50.0, 12.0, 10.0), sag: 5.0, speed: 2.5 }
    }
    /// Position, velocity and acceleration at `t` (s; the trolley leaves `a` at 0 and stops at
    /// `b`): with `s = speed t / L` along the horizontal length `L`,
    /// `p = a + (b − a) s − 4 sag s (1 − s) e₃`.
    pub fn state(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let d = self.b - self.a;
        let len = d.xy().norm();
        let sdot = self.speed / len;
        let s = (sdot * t).clamp(0.0, 1.0);
        let moving = if (0.0..1.0).contains(&(sdot * t)) { 1.0 } else { 0.0 };
        let p = self.a + d * s - Vector3::z() * (4.0 * self.sag * s * (1.0 - s));
        let v = (d - Vector3::z() * (4.0 * self.sag * (1.0 - 2.0 * s))) * (sdot * moving);
        let a = Vector3::z() * (8.0 * self.sag * sdot * sdot * moving);
        (p, v, a)
    }
}

/// Observation and planning settings of the case; see the module docs.
#[derive(Debug, Clone, Copy)]
pub struct DockingParams {
    /// Start of planning (s).
    pub t_plan: f64,
    /// Target GNSS period (s).
    pub gnss_period: f64,
    /// Target GNSS σ (horizontal, vertical) (m).
    pub gnss_std: (f64, f64),
    /// Probability that a target fix is lost.
    pub gnss_loss: f64,
    /// Relative sensor period (s).
    pub rel_period: f64,
    /// Range of the relative sensor (m).
    pub rel_range: f64,
    /// σ of the relative sensor per axis, `rel_std.0 + rel_std.1 · range` (m, m/m).
    pub rel_std: (f64, f64),
    /// Probability that a relative frame is lost.
    pub rel_loss: f64,
    /// σ of the vehicle's own position estimate added to a relative observation (m).
    pub own_std: f64,
    /// Planner bounds and window.
    pub planner: InterceptOptions,
    /// No replanning this close to the meeting (s).
    pub freeze: f64,
}

impl Default for DockingParams {
    fn default() -> Self {
        Self {
            t_plan: 20.0,
            gnss_period: 0.2,
            gnss_std: (1.5, 3.0),
            gnss_loss: 0.3,
            rel_period: 0.1,
            rel_range: 3.0,
            rel_std: (0.01, 0.01),
            rel_loss: 0.1,
            own_std: 0.02,
            planner: InterceptOptions {
                v_max: 5.0,
                a_max: 4.0,
                window: (1.0, 20.0),
                fixed_duration: None,
                order: 4,
            },
            freeze: 0.3,
        }
    }
}

/// What the docking source did, shared with the case (and the probe, for the scene).
#[derive(Debug, Default)]
pub struct DockingRecord {
    /// Time of the first plan (s).
    pub t_first_plan: Option<f64>,
    /// Meeting time of the current plan (s).
    pub t_meet: Option<f64>,
    /// Plans made (the first included).
    pub plans: usize,
    /// Plans that had to search a new meeting time (the first included).
    pub searches: usize,
    /// Target GNSS fixes received.
    pub gnss_obs: usize,
    /// Relative observations received.
    pub rel_obs: usize,
    /// Time of the first relative observation (s).
    pub t_first_rel: Option<f64>,
    /// The fit just before the first relative observation.
    pub gnss_only_fit: Option<TargetPrediction>,
    /// Largest planned speed and acceleration over all plans.
    pub peaks: (f64, f64),
    /// Points of the current plan's approach, for the scene.
    pub path: Vec<Vector3<f64>>,
    /// Why planning failed, if it did.
    pub failure: Option<String>,
}

/// The reference source of the case: hover, observe, plan, replan; see the module docs.
pub struct DockingSource {
    target: Zipline,
    p: DockingParams,
    hover: Vector3<f64>,
    obs: Vec<TargetObservation>,
    next_gnss: f64,
    next_rel: f64,
    plan: Option<InterceptTrajectory>,
    record: Rc<RefCell<DockingRecord>>,
}

const MODELS: [MotionModel; 3] =
    [MotionModel::ConstantVelocity, MotionModel::ConstantVelocity, MotionModel::ConstantAcceleration];

fn normal3(rng: &mut SimRng) -> Vector3<f64> {
    Vector3::from_fn(|_, _| StandardNormal.sample(rng))
}

impl DockingSource {
    /// A source hovering at `hover` until planning starts.
    pub fn new(target: Zipline, p: DockingParams, hover: Vector3<f64>) -> (Self, Rc<RefCell<DockingRecord>>) {
        let record = Rc::new(RefCell::new(DockingRecord::default()));
        let s = Self {
            target,
            p,
            hover,
            obs: Vec::new(),
            next_gnss: 0.0,
            next_rel: 0.0,
            plan: None,
            record: record.clone(),
        };
        (s, record)
    }

    /// Take the observations due at `t`; true when there is a new one.
    fn observe(&mut self, t: f64, own: &Vector3<f64>, truth: &Vector3<f64>, rng: &mut SimRng) -> bool {
        let mut new = false;
        let (tp, _, _) = self.target.state(t);
        if t >= self.next_gnss - 1e-9 {
            self.next_gnss += self.p.gnss_period;
            let n = normal3(rng);
            let lost = rng.random::<f64>() < self.p.gnss_loss;
            if !lost {
                let (h, v) = self.p.gnss_std;
                let std = Vector3::new(h, h, v);
                self.obs.push(TargetObservation { t, p: tp + n.component_mul(&std), std });
                self.record.borrow_mut().gnss_obs += 1;
                new = true;
            }
        }
        if t >= self.next_rel - 1e-9 {
            self.next_rel += self.p.rel_period;
            let n = normal3(rng);
            let lost = rng.random::<f64>() < self.p.rel_loss;
            let range = (tp - truth).norm();
            if !lost && range <= self.p.rel_range {
                // The sensor measures the target relative to the vehicle's true position; the
                // vehicle adds its own estimate.
                let s_rel = self.p.rel_std.0 + self.p.rel_std.1 * range;
                let std = Vector3::repeat((s_rel * s_rel + self.p.own_std * self.p.own_std).sqrt());
                let z = tp - truth + n * s_rel;
                let mut r = self.record.borrow_mut();
                if r.t_first_rel.is_none() {
                    r.t_first_rel = Some(t);
                    r.gnss_only_fit = fit_target_weighted(&self.obs, MODELS).ok();
                }
                r.rel_obs += 1;
                drop(r);
                self.obs.push(TargetObservation { t, p: own + z, std });
                new = true;
            }
        }
        new
    }

    /// Refit and (re)plan at `t`.
    fn replan(&mut self, t: f64) {
        let fit = match fit_target_weighted(&self.obs, MODELS) {
            Ok(f) => f,
            Err(e) => {
                self.record.borrow_mut().failure = Some(e.to_string());
                return;
            }
        };
        let (start, t_meet) = match &self.plan {
            None => (
                VehicleStart {
                    t,
                    p: self.hover,
                    v: Vector3::zeros(),
                    a: Vector3::zeros(),
                    j: Vector3::zeros(),
                },
                None,
            ),
            Some(plan) => {
                let r = plan.eval(t);
                (VehicleStart { t, p: r.p, v: r.v, a: r.a, j: r.j }, Some(plan.t_meet))
            }
        };
        if let Some(tm) = t_meet
            && tm - t <= self.p.freeze
        {
            // Too close to replan the approach: keep it, follow the latest fit after meeting.
            if let Some(plan) = self.plan.as_mut() {
                plan.target = fit;
            }
            return;
        }
        let ok = |pl: &InterceptTrajectory| {
            pl.peaks.0 <= self.p.planner.v_max && pl.peaks.1 <= self.p.planner.a_max
        };
        let fixed = t_meet.and_then(|tm| {
            let o = InterceptOptions { fixed_duration: Some(tm - t), ..self.p.planner };
            plan_intercept(&start, &fit, &o).ok().filter(ok)
        });
        let mut rec = self.record.borrow_mut();
        let plan = match fixed {
            Some(p) => p,
            None => match plan_intercept(&start, &fit, &self.p.planner) {
                Ok(p) => {
                    rec.searches += 1;
                    p
                }
                Err(e) => {
                    rec.failure = Some(format!("at {t:.2} s: {e}"));
                    return;
                }
            },
        };
        rec.plans += 1;
        rec.t_first_plan.get_or_insert(t);
        rec.t_meet = Some(plan.t_meet);
        rec.peaks = (rec.peaks.0.max(plan.peaks.0), rec.peaks.1.max(plan.peaks.1));
        rec.path = (0..=40).map(|k| plan.eval(t + (plan.t_meet - t) * k as f64 / 40.0).p).collect();
        self.plan = Some(plan);
    }
}

impl ReferenceSource<Multirotor> for DockingSource {
    type Output = FlatReference;
    fn reference(&mut self, c: &ReferenceContext<'_, Multirotor>, rng: &mut SimRng) -> FlatReference {
        let truth = c.x.body.p_w;
        let new = self.observe(c.t, &c.estimate.p_w, &truth, rng);
        if c.t >= self.p.t_plan - 1e-9 && (self.plan.is_none() || new) {
            self.replan(c.t);
        }
        match &self.plan {
            Some(plan) => plan.eval(c.t),
            None => FlatReference { p: self.hover, ..Default::default() },
        }
    }
}

/// Draws the zipline, the target, the relative sensor's range and the current plan.
pub struct DockingScene {
    target: Zipline,
    range: f64,
    record: Rc<RefCell<DockingRecord>>,
}

impl<R, D> Probe<Multirotor, R, D> for DockingScene {
    fn step(
        &mut self,
        c: &ProbeContext<'_, Multirotor, R, D>,
        log: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        let Some(log) = log else { return Ok(()) };
        let z = &self.target;
        let t_end = (z.b - z.a).xy().norm() / z.speed;
        let line: Vec<_> = (0..=80).map(|k| z.state(k as f64 * t_end / 80.0).0).collect();
        let (tp, _, _) = z.state(c.t);
        let mut e = vec![
            Entity::new("zipline", c.t).line(&line, 0.03, Color::TAUT),
            Entity::new("target", c.t).sphere(&tp, 0.25, Color::LOAD),
            Entity::new("relative_sensor_range", c.t).sphere(&tp, self.range, Color(0.2, 0.6, 1.0, 0.12)),
        ];
        let path = self.record.borrow().path.clone();
        if path.len() > 1 {
            e.push(Entity::new("plan", c.t).line(&path, 0.04, Color(0.1, 0.7, 0.2, 1.0)));
        }
        log.scene(c.t, e)
    }
}

/// Seeds of the case: the docking is flown with each (its own target fixes, relative frames,
/// IMU and GNSS noise and gusts); the first is logged. Ten runs show the worst case of a
/// stochastic mission rather than one lucky draw, at a cost of about a second.
pub const SEEDS: [u64; 10] = [5, 6, 7, 8, 9, 10, 11, 12, 13, 14];

/// One docking flight with `seed`: its metrics, the run, the record.
fn fly(
    scenario: &Scenario,
    seed: u64,
    mcap: Option<&Path>,
) -> Result<(Metrics, hitch_sim::RunResult, DockingRecord), ValidationError> {
    let case = "freyja.docking";
    let sim_err = |e| ValidationError::Sim { case: case.into(), source: e };
    let target = Zipline::case();
    let params = DockingParams::default();
    let (source, record) = DockingSource::new(target, params, scenario.initial.p_w);
    let scene = DockingScene { target, range: params.rel_range, record: record.clone() };
    let opts = RunOptions {
        out: mcap.map(Path::to_path_buf),
        seed: Some(seed),
        trace_period: Some(0.01),
        ..Default::default()
    };
    let run = scenario.run_with(source, scene, opts).map_err(sim_err)?;
    let rec = std::mem::take(&mut *record.borrow_mut());
    let failed = |why: String| ValidationError::Sim {
        case: case.into(),
        source: SimError::Scenario(format!("seed {seed}: {why}")),
    };
    if let Some(f) = &rec.failure {
        return Err(failed(format!("planning failed: {f}")));
    }
    let (t0, tm) = match (rec.t_first_plan, rec.t_meet) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(failed("no plan was made".into())),
    };
    let row = run
        .trace
        .iter()
        .find(|r| r.t >= tm - 1e-9)
        .ok_or_else(|| failed("the run ended before the meeting".into()))?;
    let (tp, tv, _) = target.state(row.t);
    let mut m = Metrics::new();
    m.insert("plan_to_dock_time_s", tm - t0);
    m.insert("dock_time_s", tm);
    m.insert("dock_pos_err_m", (row.x.p_w - tp).norm());
    m.insert("dock_vel_err_mps", (row.x.v_w - tv).norm());
    // What the vehicle's reference asked for at the meeting, against the truth: the planner's
    // share of the error (the rest is tracking).
    m.insert("dock_ref_err_m", (row.p_ref - tp).norm());
    let gnss_only =
        rec.gnss_only_fit.as_ref().map_or(f64::NAN, |f| (f.eval(tm).p - target.state(tm).0).norm());
    m.insert("gnss_only_pred_err_m", gnss_only);
    m.insert("plans", rec.plans as f64);
    m.insert("meeting_searches", rec.searches as f64);
    m.insert("target_gnss_fixes", rec.gnss_obs as f64);
    m.insert("relative_observations", rec.rel_obs as f64);
    m.insert("planned_max_speed_mps", rec.peaks.0);
    m.insert("planned_max_accel_mps2", rec.peaks.1);
    let track: Vec<f64> =
        run.trace.iter().filter(|r| r.t >= t0 && r.t <= tm).map(|r| (r.x.p_w - r.p_ref).norm()).collect();
    m.insert("approach_max_track_err_m", track.iter().copied().fold(0.0, f64::max));
    Ok((m, run, rec))
}

/// Run the case over [`SEEDS`], logging the first to `mcap`: the first seed's metrics, and
/// `worst_*` / `median_*` of the docking metrics over the seeds.
pub fn run(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let name = "freyja_docking";
    let text = crate::scenarios::shipped(name).ok_or_else(|| ValidationError::UnknownCase(name.into()))?;
    let scenario = Scenario::from_toml(text)
        .map_err(|e| ValidationError::Sim { case: "freyja.docking".into(), source: e })?;
    let mut first = None;
    let mut all = Vec::new();
    for (i, &seed) in SEEDS.iter().enumerate() {
        let (m, run, rec) = fly(&scenario, seed, (i == 0).then_some(mcap))?;
        if i == 0 {
            first = Some((m.clone(), run, rec));
        }
        all.push(m);
    }
    let (mut m, run, rec) = first.expect("at least one seed");
    let keys = [
        "plan_to_dock_time_s",
        "dock_pos_err_m",
        "dock_vel_err_mps",
        "dock_ref_err_m",
        "gnss_only_pred_err_m",
        "planned_max_speed_mps",
        "planned_max_accel_mps2",
    ];
    let mut per_seed = serde_json::Map::new();
    for k in keys {
        let v: Vec<f64> = all.iter().map(|x| x.get(k).unwrap_or(f64::NAN)).collect();
        m.insert(&format!("worst_{k}"), v.iter().copied().fold(f64::NAN, f64::max));
        m.insert(&format!("median_{k}"), hitch_sim::metrics::percentile(&v, 50.0));
        per_seed.insert(k.into(), json!(v));
    }
    let target = Zipline::case();
    let p = DockingParams::default();
    let details = json!({
        "scenario": scenario_details(name, &scenario),
        "lqr": crate::freyja::lqr_details(&scenario)?,
        "seeds": SEEDS,
        "per_seed": per_seed,
        "zipline": {"a": [target.a.x, target.a.y, target.a.z], "b": [target.b.x, target.b.y, target.b.z], "sag_m": target.sag, "ground_speed_mps": target.speed},
        "target_gnss": {"period_s": p.gnss_period, "std_h_m": p.gnss_std.0, "std_v_m": p.gnss_std.1, "loss": p.gnss_loss},
        "relative_sensor": {"period_s": p.rel_period, "range_m": p.rel_range, "std_m": [p.rel_std.0, p.rel_std.1], "loss": p.rel_loss, "own_std_m": p.own_std},
        "planner": {"v_max_mps": p.planner.v_max, "a_max_mps2": p.planner.a_max, "window_s": [p.planner.window.0, p.planner.window.1], "order": p.planner.order, "freeze_s": p.freeze},
        "t_plan_s": p.t_plan, "first_seed_t_first_relative_s": rec.t_first_rel,
    });
    Ok(CaseOutput {
        metrics: m,
        runs: vec![CaseRun { label: format!("seed {}", SEEDS[0]), result: run }],
        details,
    })
}
