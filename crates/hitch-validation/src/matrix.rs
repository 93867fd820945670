//! The controller × plant matrix, `matrix.<controller>.<plant>`: every generic controller stack
//! (one that needs nothing but the vehicle's state) flies every plant, the attachment acting on
//! it as a disturbance the controller does not model.
//!
//! Controllers (each over the rotor allocation of the plant's vehicle, with its default gains):
//!
//! - `se3`: the geometric SE(3) controller (Lee et al. 2010), `Se3Gains::medium_quad`;
//! - `freyja`: Freyja's LQG (Kulkarni et al. 2021) over the acceleration inversion, attitude
//!   and rate layers, with its bias observer and compensation on;
//! - `cascade`: a position PD over the same lowering layers (the SE(3) gains);
//! - `euler_pid`: the position cascade of Mohammadi et al. (2021, eq. 5), Euler-angle PID;
//! - `quad_backstepping`: Santos's backstepping position controller (Sec. 3.1, the paper's
//!   gains) over the rate loop;
//! - `quad_hierarchical`: Santos's hierarchical position controller (Sec. 3.2, default gains)
//!   over the rate loop.
//!
//! **Plants come from the registry.** Every family that gives a matrix scenario
//! ([`hitch_scenario::Family::matrix`]) is a column, flown by every generic stack that fits it:
//! [`cases`] takes the registry, so a user's family enters the matrix the way hitch's do. Each
//! run is that scenario file with `controller.type`, `[reference]` (a hover at the start, or the
//! step), `duration` and the logging set by the matrix; the case's details carry the file as
//! flown, which `hitch run` reproduces. hitch's four, all on the generic 1 kg quadrotor and its
//! controller model (the bare vehicle's mass and inertia):
//!
//! - `multirotor`: the vehicle alone;
//! - `tether`: linked to a still winch by the taut link of Tognon & Franchi (2017), held 2 m out
//!   at 60° elevation: the link's steady 5 N pull is the disturbance;
//! - `slung`: a 0.2 kg load on a 0.5 m cable (hybrid model): its weight and swing; the file asks
//!   for the generic wiring (`controller.wiring = "generic"`), since the slung family's own
//!   `se3` and Santos's quadrotor laws would carry the load's weight;
//! - `contact`: the contact tool's vehicle (1.05 kg) in free flight, far from any surface.
//!
//! Each case flies two runs from the plant's equilibrium at the start point: a hover of 30 s and
//! a smooth 1 m step along x (3 s long, from t = 1 s, 30 s in all; the winch's inertia adds
//! `J_W / r_W² = 3.75 kg` along the link, so the controllers tuned for 1 kg settle slowly
//! there). Metrics: the RMS and final position errors of each (`hover_rms_err_m`,
//! `hover_final_err_m`, `step_rms_err_m`, `step_final_err_m`), the largest speed over the last
//! 2 s of either (`settle_speed_mps`), and `stable`: 1 when both runs complete (no divergence)
//! and settle (speed below 2 cm/s at the end).
//!
//! ## The steady offsets, in closed form
//!
//! None of these controllers integrates the position error, so each holds the attachment's
//! steady force `F` with a position offset; the final errors are checked against it
//! (`hover_offset_dev_m`, `step_offset_dev_m`: |final error − predicted|). At rest, the
//! controller's stiffness balances `F` less what the controller compensates:
//! `m̂ k_p ∘ e = −(F − m̂ c(F/m̂))`, with `m̂` the controller's mass, `k_p` its position gains
//! (SE(3) and the PD: `(6, 6, 8)` s⁻²; the Euler cascade: 4 s⁻²; Santos's two: 8 s⁻²;
//! Freyja's LQR on a double integrator: `√(q_p / r)` per axis = `(1.118, 1.118, 3.162)` s⁻²)
//! and `c` Freyja's bias estimate, which converges to the disturbance acceleration clamped to
//! its limits `±(2, 2, 3)` m/s² (zero for the others). The backstepping law also feeds its
//! thrust model's acceleration into `ṙ_d` (eq. 31), which at rest under a force across the
//! thrust axis leans `r_d` off the thrust axis: its offset solves that balance too
//! (`K_Ω r × r_d = (K_v/n) r_d × a`). `F` is zero on the multirotor and the contact tool in free
//! flight, the load's weight `−m_L g e₃` under the slung load, and the winch's steady pull
//! `−(−τ_W / r_W) d` = 5 N toward the winch on the tether, whose direction `d` depends on where
//! the offset puts the vehicle. Each family gives `F` at a point
//! ([`hitch_scenario::Setup::rest_force`]); the matrix solves `e = offset(F(p_ref − e))` by
//! Newton's method, and checks only stability where a family does not know `F`.
//!
//! Criteria: `stable` (the promise), the final errors within 3 mm of the closed-form offsets
//! (the runs end 29 s after the last reference motion; Freyja's slow bias loop on the tether's
//! 4.75 kg radial inertia is the farthest, 1.5 mm), and on the plants without a steady force
//! the step tracked within 1 cm RMS (ours; measured 0.1–6.6 mm).
//!
//! One pairing loses stability: Santos's hierarchical controller on the tether, where the
//! link's pull takes 73 % of the 1 kg vehicle's thrust at rest (the tether family's
//! [`hitch_scenario::MatrixSpec::saturating`] says why). Its
//! criteria are marked as a known deviation, and the case also flies the same runs on rotors
//! with thrust to spare (`roomy_*` metrics, logged as the case's run; the failing step is
//! logged beside it as `<case>.saturating.mcap`), where the law holds the closed-form offsets.
//!
//! The plant-specific controllers fly where their plant's signals allow: the tether's
//! linearising controller on the tether (`tether.*`), the load controllers on the slung load
//! (`slung.*`), the parallel force controller on the contact tool (`contact.*`). Elsewhere the
//! types refuse them at compile time: `tests/signals/ui/` holds the compile-fail tests and
//! their error messages (`tether_dfl_on_multirotor`, `load_controller_on_tether`,
//! `force_control_on_slung_load`, `controller_needs_signal_on_multirotor`).

use crate::case::{CaseOutput, CaseRun, scenario_details};
use crate::{Case, Criterion, ValidationError};
use hitch_control::backstepping::BacksteppingGains;
use hitch_control::force_control::CascadeGains;
use hitch_control::hierarchical::QuadHierarchicalGains;
use hitch_scenario::{Registry, RunOptions, Scenario};
use hitch_sim::RunResult;
use hitch_sim::harness::Termination;
use hitch_sim::metrics::Metrics;
use nalgebra::{Matrix3, Vector3};
use serde_json::json;
use std::path::Path;

/// Hover duration (s).
const HOVER: f64 = 30.0;
/// Step run duration (s).
const STEP_RUN: f64 = 30.0;
/// The step: length along +x (m), onset (s), rise time (s).
const STEP: (f64, f64, f64) = (1.0, 1.0, 3.0);
/// Speed below which a run has settled (m/s).
const SETTLED: f64 = 0.02;
/// Rotor speed limit of the "roomy" variant (rad/s): thrust-to-weight 3.3 instead of 2 on the
/// generic 1 kg quadrotor.
const ROOMY_ROTOR_SPEED: f64 = 900.0;

fn sim_err(id: &str) -> impl Fn(hitch_sim::SimError) -> ValidationError + '_ {
    move |e| ValidationError::Sim { case: id.into(), source: e }
}

/// The generic stacks that fly the plant of `kind` (all of them on a registered plant: they
/// need nothing but the vehicle's state), in report order.
pub fn controllers(registry: &Registry, kind: &str) -> Vec<&'static str> {
    let fit = registry.fitting(kind).unwrap_or_default();
    hitch_scenario::stacks::GENERIC
        .iter()
        .map(|c| c.name)
        .filter(|n| fit.iter().any(|f| f.name == *n))
        .collect()
}

/// The plant kinds in the matrix: the families of `registry` that give a matrix scenario, in
/// registration order.
pub fn plants(registry: &Registry) -> Vec<&'static str> {
    registry.families().filter(|f| f.matrix().is_some()).map(|f| f.kind()).collect()
}

/// One run of the matrix: what the matrix sets in the family's scenario.
#[derive(Debug, Clone, Copy)]
pub struct RunSpec {
    /// The smooth 1 m step (else the hover).
    pub step: bool,
    /// The family's saturating rotors given room (`MatrixSpec::saturating`).
    pub roomy: bool,
}

/// The family's matrix scenario as a value, with `controller.type = ctrl`.
fn base(registry: &Registry, kind: &str, ctrl: &str) -> Result<toml::Value, ValidationError> {
    let family =
        registry.family(kind).map_err(|e| ValidationError::UnknownCase(format!("matrix plant: {e}")))?;
    let spec = family.matrix().ok_or_else(|| {
        ValidationError::UnknownCase(format!("matrix plant {kind:?}: its family gives no matrix scenario"))
    })?;
    let bad = |e: String| ValidationError::Io(format!("the {kind} family's matrix scenario: {e}"));
    let mut v: toml::Value = toml::from_str(spec.scenario).map_err(|e| bad(e.to_string()))?;
    set(&mut v, &["controller", "type"], ctrl.into()).map_err(bad)?;
    Ok(v)
}

/// Set `path` in the table `v`, making the tables on the way; an error naming the field on the
/// way that is not a table (`controller = 5` in a family's file).
fn set(v: &mut toml::Value, path: &[&str], value: toml::Value) -> Result<(), String> {
    let mut t = v;
    for (i, k) in path.iter().enumerate() {
        let table = t.as_table_mut().ok_or_else(|| {
            format!("`{}` is not a table, which the matrix sets `{}` in", path[..i].join("."), path.join("."))
        })?;
        if i + 1 == path.len() {
            table.insert((*k).into(), value);
            return Ok(());
        }
        t = table.entry(*k).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    }
    Ok(())
}

fn array(p: Vector3<f64>) -> toml::Value {
    toml::Value::Array(p.iter().map(|x| toml::Value::Float(*x)).collect())
}

/// The scenario of one run of `ctrl` on `kind`: the family's file with the matrix's reference,
/// duration, logging and (roomy) rotor limit.
pub fn scenario(
    registry: &Registry,
    kind: &str,
    ctrl: &str,
    run: RunSpec,
) -> Result<Scenario, hitch_sim::SimError> {
    let bad = |e: String| hitch_sim::SimError::Scenario(format!("the {kind} family's matrix scenario: {e}"));
    let mut v = base(registry, kind, ctrl).map_err(|e| hitch_sim::SimError::Scenario(e.to_string()))?;
    if run.roomy {
        set(&mut v, &["vehicle", "rotor_speed_max"], ROOMY_ROTOR_SPEED.into()).map_err(bad)?;
    }
    // Where the plant starts: as the family sets it, or at `[initial] position` (held there,
    // for the file without a reference to load).
    let mut probe = v.clone();
    let held = probe.get("initial").and_then(|i| i.get("position")).cloned();
    if let (None, Some(p)) = (probe.get("reference"), held) {
        set(&mut probe, &["reference", "type"], "hover".into()).map_err(bad)?;
        set(&mut probe, &["reference", "position"], p).map_err(bad)?;
    }
    let start = registry.load_value(probe)?.initial.p_w;
    let mut r = toml::Table::new();
    if run.step {
        let (len, t0, rise) = STEP;
        r.insert("type".into(), "step".into());
        r.insert("from".into(), array(start));
        r.insert("to".into(), array(start + Vector3::new(len, 0.0, 0.0)));
        r.insert("t0".into(), t0.into());
        r.insert("duration".into(), rise.into());
    } else {
        r.insert("type".into(), "hover".into());
        r.insert("position".into(), array(start));
    }
    set(&mut v, &["reference"], toml::Value::Table(r)).map_err(bad)?;
    set(&mut v, &["duration"], (if run.step { STEP_RUN } else { HOVER }).into()).map_err(bad)?;
    set(&mut v, &["rates", "log_period"], 0.02.into()).map_err(bad)?;
    registry.load_value(v)
}

/// The largest speed over the last 2 s of a run (from its control-rate positions).
fn settle_speed(run: &RunResult) -> f64 {
    let (t, p) = (run.recorder.times(), run.recorder.positions());
    let end = t.last().copied().unwrap_or(0.0);
    (1..t.len())
        .filter(|&k| t[k] > end - 2.0)
        .map(|k| (p[k] - p[k - 1]).norm() / (t[k] - t[k - 1]).max(1e-9))
        .fold(0.0, f64::max)
}

fn final_error(run: &RunResult) -> f64 {
    run.recorder.errors().values().last().copied().unwrap_or(f64::NAN)
}

/// What sets a controller's steady offset: its position gains `k_p` (s⁻²), the clamp of its
/// bias compensation (`None`: none), and whether its `r_d` rate leans (the backstepping law).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffness {
    /// Position gains per axis (s⁻²).
    pub kp: Vector3<f64>,
    /// The bias estimate's clamp per axis (m/s²), when the controller compensates.
    pub clamp: Option<Vector3<f64>>,
    /// Santos's backstepping: `(K_Ω, K_v)` of its `r_d` rate (eq. 31).
    pub lean: Option<(f64, f64)>,
}

/// The stiffness of generic stack `ctrl` as scenario `sc` configures it; `None` for a stack
/// whose offset has no closed form here (Freyja with the discrete LQR design).
pub fn stiffness(sc: &Scenario, ctrl: &str) -> Option<Stiffness> {
    let plain = |kp| Some(Stiffness { kp, clamp: None, lean: None });
    match ctrl {
        "se3" | "cascade" => plain(sc.se3_gains().ok()?.kp),
        "freyja" => {
            let c = &sc.file.controller;
            if c.lqr_design != "continuous" {
                return None;
            }
            // The continuous LQR on a double integrator: k_p = √(q_p / r) per axis.
            let kp = Vector3::new(c.q[0] / c.r[0], c.q[1] / c.r[1], c.q[2] / c.r[2]).map(f64::sqrt);
            let clamp = c.bias_compensation.then(|| Vector3::from(c.observer.bias_limit));
            Some(Stiffness { kp, clamp, lean: None })
        }
        "quad_backstepping" => {
            let b = BacksteppingGains::paper();
            Some(Stiffness { kp: Vector3::repeat(b.kp), clamp: None, lean: Some((b.k_omega, b.kv)) })
        }
        "quad_hierarchical" => plain(Vector3::repeat(QuadHierarchicalGains::default().kp)),
        "euler_pid" => plain(CascadeGains::for_inertia(&sc.params.inertia.diagonal()).kp),
        _ => None,
    }
}

/// The offset `e = p_ref − p` at which a controller of stiffness `k` and model mass `m` holds
/// the vehicle at rest against the steady force `f`, under gravity `g`.
pub fn offset_for(k: &Stiffness, f: &Vector3<f64>, m: f64, g: f64) -> Vector3<f64> {
    // At rest the thrust balances gravity and `f`: thrust/m = g e₃ + a with a = −f/m, which is
    // also the acceleration the controllers' thrust model sees.
    let a = -f / m;
    let up = Vector3::new(0.0, 0.0, g);
    if let Some((k_omega, kv)) = k.lean {
        // Its r_d rate carries −K_v a (eq. 31): at rest Ω = K_Ω r × r_d + r_d × ṙ_d = 0 with
        // ṙ_d = −K_v Π_{r_d} a / n, so r_d leans off the thrust axis r, in the plane of r and
        // a: r_d = cos γ r + sin γ u and K_Ω sin γ = (K_v/n)(cos γ a·u − sin γ a·r).
        let t = up + a;
        let (n, r) = (t.norm(), t.normalize());
        let across = a - r * a.dot(&r);
        let Some(u) = across.try_normalize(1e-12) else {
            return a.component_div(&k.kp);
        };
        let (ar, au) = (a.dot(&r), a.dot(&u));
        let h = |gm: f64| k_omega * gm.sin() - kv / n * (gm.cos() * au - gm.sin() * ar);
        let gm = bisect(h, -1.0, 1.0);
        let rd = r * gm.cos() + u * gm.sin();
        return (rd * n - up).component_div(&k.kp);
    }
    let c = k.clamp.map_or(Vector3::zeros(), |l| (-a).zip_map(&l, |ai, li| ai.clamp(-li, li)));
    (a + c).component_div(&k.kp)
}

/// A root of `h` in `[lo, hi]` (where it changes sign) by bisection.
fn bisect(h: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if h(lo) * h(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The closed-form steady offset `e` of a controller of stiffness `k` (model mass `m`, gravity
/// `g`) holding the reference `p_ref` against the attachment's force `force(p)` at the
/// vehicle's position `p = p_ref − e`: the root of `e − offset(force(p_ref − e))`, by Newton's
/// method with a finite-difference Jacobian; `None` where `force` is unknown or the iteration
/// does not converge.
pub fn predicted_offset(
    k: &Stiffness,
    m: f64,
    g: f64,
    force: impl Fn(&Vector3<f64>) -> Option<Vector3<f64>>,
    p_ref: Vector3<f64>,
) -> Option<Vector3<f64>> {
    let res = |e: &Vector3<f64>| force(&(p_ref - e)).map(|f| e - offset_for(k, &f, m, g));
    let mut e = Vector3::zeros();
    for _ in 0..50 {
        let r = res(&e)?;
        if r.norm() < 1e-13 {
            return Some(e);
        }
        let h = 1e-7;
        let mut jac = Matrix3::zeros();
        for i in 0..3 {
            let mut d = e;
            d[i] += h;
            jac.set_column(i, &((res(&d)? - r) / h));
        }
        e -= jac.try_inverse()? * r;
    }
    (res(&e)?.norm() < 1e-10).then_some(e)
}

/// The predicted |e| of the run of `sc` (its controller, model and attachment) at `p_ref`.
pub fn predicted(sc: &Scenario, ctrl: &str, p_ref: Vector3<f64>) -> Option<f64> {
    let k = stiffness(sc, ctrl)?;
    let m = sc.model().ok()?.mass;
    predicted_offset(&k, m, sc.gravity, |p| sc.rest_force(p), p_ref).map(|e| e.norm())
}

/// `matrix.<ctrl>.<kind>`: the generic stack `ctrl` on the plant of family `kind` of
/// `registry`; see the module docs.
pub fn fly_case(
    id: &str,
    registry: &Registry,
    kind: &str,
    ctrl: &str,
    mcap: &Path,
) -> Result<CaseOutput, ValidationError> {
    let family = registry.family(kind).map_err(sim_err(id))?;
    let spec = family
        .matrix()
        .ok_or_else(|| ValidationError::UnknownCase(format!("matrix plant {kind:?}: no matrix scenario")))?;
    if !controllers(registry, kind).contains(&ctrl) {
        return Err(ValidationError::UnknownCase(format!(
            "matrix controller {ctrl:?} on {kind:?}: the generic stacks that fit it are {:?}",
            controllers(registry, kind)
        )));
    }
    let saturating = spec.saturating.iter().find(|(c, _)| *c == ctrl).map(|(_, why)| *why);
    // A pairing expected to lose stability logs its step beside the case's log, which then
    // holds the same step on the roomy rotors (a case's logged runs must complete).
    let aside = mcap.with_extension("saturating.mcap");
    let fly = |run: RunSpec, log: Option<&Path>| -> Result<(Scenario, RunResult), ValidationError> {
        let sc = scenario(registry, kind, ctrl, run).map_err(sim_err(id))?;
        let opts = RunOptions {
            out: log.map(Path::to_path_buf),
            trace_period: log.map(|_| 0.02),
            ..Default::default()
        };
        let result = sc.run(opts).map_err(sim_err(id))?;
        Ok((sc, result))
    };
    let plain = RunSpec { step: false, roomy: false };
    let (hover_sc, hover) = fly(plain, None)?;
    let (step_sc, step) =
        fly(RunSpec { step: true, ..plain }, Some(if saturating.is_some() { &aside } else { mcap }))?;
    let done = |r: &RunResult| matches!(r.termination, Termination::Completed);
    let speed = settle_speed(&hover).max(settle_speed(&step));
    let stable = done(&hover) && done(&step) && speed < SETTLED;
    let mut m = Metrics::new();
    m.insert("stable", f64::from(u8::from(stable)));
    m.insert("hover_rms_err_m", hover.recorder.rms_after(f64::NEG_INFINITY));
    m.insert("hover_final_err_m", final_error(&hover));
    m.insert("step_rms_err_m", step.recorder.rms_after(f64::NEG_INFINITY));
    m.insert("step_final_err_m", final_error(&step));
    m.insert("settle_speed_mps", speed);
    let start = hover_sc.initial.p_w;
    let hover_pred = predicted(&hover_sc, ctrl, start);
    let step_pred = predicted(&step_sc, ctrl, start + Vector3::new(STEP.0, 0.0, 0.0));
    if let (Some(h), Some(s)) = (hover_pred, step_pred) {
        m.insert("hover_offset_dev_m", (final_error(&hover) - h).abs());
        m.insert("step_offset_dev_m", (final_error(&step) - s).abs());
    }
    let (hover_end, step_end) = (hover.termination.kind(), step.termination.kind());
    let mut details = scenario_details(&format!("{kind} matrix scenario"), &step_sc);
    let mut logged = CaseRun { label: "1 m step".into(), result: step };
    if saturating.is_some() {
        // The same runs on rotors with thrust to spare: the closed-form offsets, when the loss
        // of stability is the rotors' saturation.
        let roomy = RunSpec { step: false, roomy: true };
        let (_, hover) = fly(roomy, None)?;
        let (_, step) = fly(RunSpec { step: true, ..roomy }, Some(mcap))?;
        let speed = settle_speed(&hover).max(settle_speed(&step));
        let ok = done(&hover) && done(&step) && speed < SETTLED;
        m.insert("roomy_stable", f64::from(u8::from(ok)));
        if let (Some(h), Some(s)) = (hover_pred, step_pred) {
            m.insert("roomy_hover_offset_dev_m", (final_error(&hover) - h).abs());
            m.insert("roomy_step_offset_dev_m", (final_error(&step) - s).abs());
        }
        logged = CaseRun { label: "1 m step, ω_max 900 rad/s".into(), result: step };
    }
    let own: Vec<&str> =
        family.controllers().iter().filter(|c| !c.needs.is_empty()).map(|c| c.name).collect();
    let extra = json!({
        "controller": ctrl, "plant": kind,
        "predicted_offset_m": {"hover": hover_pred, "step": step_pred},
        "hover": {"termination": hover_end, "duration_s": HOVER},
        "step": {"termination": step_end, "duration_s": STEP_RUN, "length_m": STEP.0, "rise_s": STEP.2},
        "saturating": saturating,
        "saturating_log": saturating.map(|_| aside.file_name().map(|n| n.to_string_lossy().into_owned())),
        "plant_controllers": own,
    });
    if let (Some(d), Some(e)) = (details.as_object_mut(), extra.as_object()) {
        d.extend(e.clone());
    }
    Ok(CaseOutput { metrics: m, runs: vec![logged], details })
}

/// The matrix's cases for the families of `registry`, in report order (controller-major): each
/// generic stack on each family that gives a matrix scenario.
pub fn cases(registry: &Registry) -> Vec<Case> {
    let promise = "issue #12: any controller runs on any plant — both runs complete and settle (speed < 2 cm/s over the last 2 s)";
    let offset = "closed form (module docs): the controller's stiffness holds the attachment's steady force, less its bias compensation";
    let tracked = "ours: a 1 m smooth step over 3 s, no steady force, controller tuned for the vehicle (measured 0.1–6.6 mm)";
    let plants = plants(registry);
    let mut out = Vec::new();
    for ctrl in hitch_scenario::stacks::GENERIC.iter().map(|c| c.name) {
        for &kind in &plants {
            if !controllers(registry, kind).contains(&ctrl) {
                continue;
            }
            // The family's scenario tells whether the offsets have a closed form.
            let saturating = registry
                .family(kind)
                .ok()
                .and_then(|f| f.matrix())
                .and_then(|s| s.saturating.iter().find(|(c, _)| *c == ctrl).map(|(_, w)| *w));
            let hover = scenario(registry, kind, ctrl, RunSpec { step: false, roomy: false }).ok();
            let known_force = hover.as_ref().is_some_and(|sc| predicted(sc, ctrl, sc.initial.p_w).is_some());
            let at_rest = known_force
                && hover.as_ref().and_then(|sc| sc.rest_force(&sc.initial.p_w)) == Some(Vector3::zeros());
            let id = format!("matrix.{ctrl}.{kind}");
            let title = format!(
                "The {ctrl} stack on the {kind} plant: a 30 s hover and a 1 m step from the plant's equilibrium, the attachment as an unmodelled disturbance"
            );
            let mut criteria = vec![Criterion::ge("stable", 1.0, promise)];
            if known_force {
                criteria.push(Criterion::le("hover_offset_dev_m", 0.003, offset));
                criteria.push(Criterion::le("step_offset_dev_m", 0.003, offset));
            }
            if let Some(why) = saturating {
                for c in &mut criteria {
                    *c = c.clone().known_deviation(why);
                }
                criteria.push(Criterion::ge("roomy_stable", 1.0, promise));
                if known_force {
                    criteria.push(Criterion::le("roomy_hover_offset_dev_m", 0.003, offset));
                    criteria.push(Criterion::le("roomy_step_offset_dev_m", 0.003, offset));
                }
            }
            if at_rest {
                criteria.push(Criterion::le("step_rms_err_m", 0.01, tracked));
            }
            let (case_id, registry) = (id.clone(), registry.clone());
            out.push(Case::code(id, title, criteria, move |c| {
                fly_case(&case_id, &registry, kind, ctrl, &c.mcap)
            }));
        }
    }
    out
}

/// The matrix as a Markdown table (rows: controllers, columns: plants, as they appear in
/// `results`; each cell: stable or not, the step's RMS error and the steady offset), followed by
/// the plant-specific controllers; `None` when `results` holds no matrix case.
pub fn table(results: &[crate::CaseResult]) -> Option<String> {
    use std::fmt::Write as _;
    let matrix: Vec<(&str, &str, &crate::CaseResult)> = results
        .iter()
        .filter_map(|r| {
            let rest = r.id.strip_prefix("matrix.")?;
            let (c, p) = rest.split_once('.')?;
            Some((c, p, r))
        })
        .collect();
    if matrix.is_empty() {
        return None;
    }
    let mut ctrls: Vec<&str> = Vec::new();
    let mut plants: Vec<&str> = Vec::new();
    for (c, p, _) in &matrix {
        if !ctrls.contains(c) {
            ctrls.push(c);
        }
        if !plants.contains(p) {
            plants.push(p);
        }
    }
    let find = |c: &str, p: &str| matrix.iter().find(|(x, y, _)| *x == c && *y == p).map(|t| t.2);
    let saturating =
        |r: &crate::CaseResult| r.details.get("saturating").and_then(|s| s.as_str()).map(String::from);
    let cell = |c: &str, p: &str| {
        let r = find(c, p)?;
        let m = |k: &str| r.metrics.get(k).unwrap_or(f64::NAN);
        let mark = match (m("stable") >= 1.0, saturating(r).is_some()) {
            (true, _) => "stable",
            (false, true) => "**not stable** (thrust limit, see below)",
            (false, false) => "**not stable**",
        };
        let len = |v: f64| if v < 0.01 { format!("{:.1} mm", v * 1e3) } else { format!("{v:.3} m") };
        Some(format!("{mark}, RMS {}, offset {}", len(m("step_rms_err_m")), len(m("hover_final_err_m"))))
    };
    let mut s = String::from("| controller \\ plant |");
    for p in &plants {
        let _ = write!(s, " {p} |");
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(plants.len()));
    s.push('\n');
    for c in &ctrls {
        let _ = write!(s, "| `{c}` |");
        for p in &plants {
            let _ = write!(s, " {} |", cell(c, p).unwrap_or_else(|| "not run".into()));
        }
        s.push('\n');
    }
    s.push_str("| plant-specific |");
    for p in &plants {
        let own: Vec<String> = matrix
            .iter()
            .find(|(_, y, _)| y == p)
            .and_then(|(_, _, r)| r.details.get("plant_controllers")?.as_array().cloned())
            .unwrap_or_default()
            .iter()
            .filter_map(|v| v.as_str().map(|n| format!("`{n}`")))
            .collect();
        let v = if own.is_empty() {
            "— (generic only)".into()
        } else {
            format!("{} (`{p}.*`)", own.join(", "))
        };
        let _ = write!(s, " {v} |");
    }
    s.push_str(
        "\n\nCells: the 1 m step's RMS position error and the hover's final error (the steady offset \
         each controller without a position integrator holds against the link's pull or the \
         load's weight; see `hitch_validation::matrix`). A plant-specific controller on a plant \
         without its signals does not compile: `tests/signals/ui/`.\n",
    );
    for (c, p, r) in &matrix {
        if let Some(why) = saturating(r) {
            let _ = writeln!(s, "\n`{c}` on `{p}`: {why}.");
        }
    }
    Some(s)
}
