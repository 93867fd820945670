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
//! Plants, all on the generic 1 kg quadrotor and its controller model (the bare vehicle's mass
//! and inertia):
//!
//! - `multirotor`: the vehicle alone;
//! - `tether`: linked to a still winch by the taut link of Tognon & Franchi (2017), held 2 m out
//!   at 60° elevation: the link's steady 5 N pull is the disturbance;
//! - `slung`: a 0.2 kg load on a 0.5 m cable (hybrid model): its weight and swing;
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
//! the offset puts the vehicle (solved by bisection on the link's elevation).
//!
//! Criteria: `stable` (the promise), the final errors within 3 mm of the closed-form offsets
//! (the runs end 29 s after the last reference motion; Freyja's slow bias loop on the tether's
//! 4.75 kg radial inertia is the farthest, 1.5 mm), and on the plants without a steady force
//! the step tracked within 1 cm RMS (ours; measured 0.1–6.6 mm).
//!
//! One pairing loses stability: Santos's hierarchical controller on the tether, where the
//! link's pull takes 73 % of the 1 kg vehicle's thrust at rest ([`saturates`] says why). Its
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

use crate::case::{CaseOutput, CaseRun};
use crate::{Case, Criterion, ValidationError};
use hitch_control::backstepping::{BacksteppingGains, QuadBackstepping};
use hitch_control::force_control::{CascadeGains, PositionCascade};
use hitch_control::freyja::{FreyjaController, FreyjaParams};
use hitch_control::hierarchical::{QuadHierarchical, QuadHierarchicalGains};
use hitch_control::prelude::*;
use hitch_core::Plant;
use hitch_dynamics::contact_tool::{ContactTool, ContactToolParams, ToolParams};
use hitch_dynamics::platform::AtRest;
use hitch_dynamics::slung_load::{SlungLoad, SlungLoadParams};
use hitch_dynamics::tether::{TetherParams, TetheredVehicle};
use hitch_dynamics::{Multirotor, MultirotorParams, params};
use hitch_scenario::ControllerSpec;
use hitch_sim::RunResult;
use hitch_sim::harness::{SimConfig, Simulation, Termination};
use hitch_sim::metrics::Metrics;
use hitch_trajectory::SmoothStep;
use nalgebra::Vector3;
use serde_json::json;
use std::path::Path;
use std::sync::Arc;

/// The generic controllers, in report order.
pub const CONTROLLERS: [&str; 6] =
    ["se3", "freyja", "cascade", "euler_pid", "quad_backstepping", "quad_hierarchical"];
/// The plants, in report order.
pub const PLANTS: [&str; 4] = ["multirotor", "tether", "slung", "contact"];
/// The plant-specific controllers and the case groups that fly them.
pub const SPECIFIC: [(&str, &str, &str); 3] = [
    ("`TetherDfl`", "tether", "tether.*"),
    ("`LoadBackstepping`, `LoadHierarchical`, `LoadGeometric`", "slung", "slung.*"),
    ("`ParallelForceControl`", "contact", "contact.*"),
];

/// Hover duration (s).
const HOVER: f64 = 30.0;
/// Step run duration (s).
const STEP_RUN: f64 = 30.0;
/// Speed below which a run has settled (m/s).
const SETTLED: f64 = 0.02;

fn sim_err(id: &str) -> impl Fn(hitch_sim::SimError) -> ValidationError + '_ {
    move |e| ValidationError::Sim { case: id.into(), source: e }
}

/// The reference of a run: a hover (`to == from`) or the step.
fn reference(from: Vector3<f64>, step: bool) -> SmoothStep {
    let to = if step { from + Vector3::new(1.0, 0.0, 0.0) } else { from };
    SmoothStep { from, to, yaw_from: 0.0, yaw_to: 0.0, t0: 1.0, duration: 3.0 }
}

fn config(step: bool, logged: bool) -> SimConfig {
    SimConfig {
        duration: if step { STEP_RUN } else { HOVER },
        log_period: logged.then_some(0.02),
        trace_period: logged.then_some(0.02),
        ..SimConfig::default()
    }
}

/// Fly `$plant` from `$x0` under controller `$ctrl` (a name) with the bare vehicle's
/// parameters `$p` and rotor layout `$layout`.
macro_rules! fly {
    ($id:expr, $ctrl:expr, $plant:expr, $x0:expr, $p:expr, $layout:expr, $step:expr, $mcap:expr) => {{
        let id: &str = $id;
        let p: &MultirotorParams = $p;
        let perr = |e: hitch_core::ParamError| sim_err(id)(e.into());
        let model = VehicleModel::new(p.mass, p.inertia.diagonal()).map_err(perr)?;
        let alloc = Allocator::new($layout, p.min_rotor_thrust(), p.max_rotor_thrust()).map_err(perr)?;
        let spec = ControllerSpec::default();
        let v3 = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let start = $x0;
        let r = reference($plant.vehicle(&start).p_w, $step);
        let mcap: Option<&Path> = $mcap;
        macro_rules! go {
            ($stack:expr) => {{
                let mut b = Simulation::builder($plant, $stack, r).config(config($step, mcap.is_some()));
                if let Some(m) = mcap {
                    b = b.log_to(m, p.arm_length);
                }
                b.build().map_err(sim_err(id))?.run(start).map_err(sim_err(id))?
            }};
        }
        let rate = RateController { model, k: v3(spec.rate_gain) };
        let lower = AccelerationInversion::new(model, spec.max_tilt_deg.to_radians())
            .then(AttitudeController { k: v3(spec.attitude_gain), max_rate: v3(spec.max_rate) })
            .then(RateController { model, k: v3(spec.rate_gain) });
        match $ctrl {
            "se3" => go!(Se3Controller::new(model, Se3Gains::medium_quad()).then(alloc)),
            "freyja" => {
                let f = FreyjaController::new(FreyjaParams::default())
                    .map_err(|e| sim_err(id)(hitch_sim::SimError::Scenario(e.to_string())))?;
                go!(f.then(lower).then(alloc))
            }
            "cascade" => {
                let g = Se3Gains::medium_quad();
                go!(PositionPd { kp: g.kp, kv: g.kv }.then(lower).then(alloc))
            }
            "quad_backstepping" => {
                let c = QuadBackstepping::new(model, BacksteppingGains::paper()).map_err(perr)?;
                go!(c.then(rate).then(alloc))
            }
            "quad_hierarchical" => {
                let c = QuadHierarchical::new(model, QuadHierarchicalGains::default()).map_err(perr)?;
                go!(c.then(rate).then(alloc))
            }
            "euler_pid" => {
                let c = PositionCascade::new(model, CascadeGains::for_inertia(&p.inertia.diagonal()))
                    .map_err(perr)?;
                go!(c.then(Actuate::rotors(alloc)))
            }
            other => return Err(ValidationError::UnknownCase(format!("matrix controller {other:?}"))),
        }
    }};
}

/// One run of case `id`.
/// `rotor_speed_max` overrides the vehicle's (rad/s).
fn run(
    id: &str,
    ctrl: &str,
    plant: &str,
    step: bool,
    mcap: Option<&Path>,
    rotor_speed_max: Option<f64>,
) -> Result<RunResult, ValidationError> {
    let mut p = params::generic_1kg();
    if let Some(w) = rotor_speed_max {
        p.rotor_speed_max = w;
    }
    let g = hitch_core::GRAVITY;
    let perr = |e: hitch_core::ParamError| sim_err(id)(e.into());
    let quad = Multirotor::new(p.clone()).map_err(perr)?;
    let layout = *quad.layout();
    Ok(match plant {
        "multirotor" => {
            let x0 = quad.hover_state(Vector3::new(0.0, 0.0, 2.0));
            fly!(id, ctrl, quad.clone(), x0, &p, layout, step, mcap)
        }
        "tether" => {
            let pl = TetheredVehicle::new(quad, TetherParams::paper(), Arc::new(AtRest::default()))
                .map_err(perr)?;
            let x0 = pl.holding_state(Vector3::new(2.0, 60f64.to_radians(), 0.0), 0.0, g);
            fly!(id, ctrl, pl.clone(), x0, &p, layout, step, mcap)
        }
        "slung" => {
            let pl =
                SlungLoad::new(quad, SlungLoadParams { load_mass: 0.2, cable_length: 0.5, hybrid: true })
                    .map_err(perr)?;
            let x0 = pl.hanging_state(Vector3::new(0.0, 0.0, 2.0));
            fly!(id, ctrl, pl.clone(), x0, &p, layout, step, mcap)
        }
        "contact" => {
            let pc = crate::contact::vehicle();
            let v = Multirotor::new(pc.clone()).map_err(perr)?;
            let layout = *v.layout();
            let pl = ContactTool::new(
                v,
                ContactToolParams { tool: ToolParams::mohammadi2021(), surfaces: vec![], cart: None },
            )
            .map_err(perr)?;
            let x0 = pl.hover_state(Vector3::new(0.0, 0.0, 2.0), 0.0);
            fly!(id, ctrl, pl.clone(), x0, &pc, layout, step, mcap)
        }
        other => return Err(ValidationError::UnknownCase(format!("matrix plant {other:?}"))),
    })
}

/// Rotor speed limit of the "roomy" variant (rad/s): thrust-to-weight 3.3 instead of 2.
const ROOMY_ROTOR_SPEED: f64 = 900.0;

/// Why pairing `ctrl` with `plant` is expected to lose stability on the rotors' thrust limit,
/// when it is; see the module docs.
pub fn saturates(ctrl: &str, plant: &str) -> Option<&'static str> {
    (ctrl == "quad_hierarchical" && plant == "tether").then_some(
        "the link's 5 N pull takes 73 % of the rotors' thrust at rest (14.4 of 19.6 N, \
         thrust-to-weight 2): while the winch reels the vehicle in, the hierarchical law (which \
         assumes its thrust is delivered) swings into an over-tilt at 2.45 s (hover) and \
         diverges in the step; on rotors with thrust to spare (ω_max 900 rad/s, \
         thrust-to-weight 3.3) the same law holds the closed-form offsets (`roomy_*`), so the \
         loss is the thrust limit's",
    )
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

/// The position gains and the bias clamp (`None`: no compensation) of controller `ctrl`.
fn stiffness(ctrl: &str) -> (Vector3<f64>, Option<Vector3<f64>>) {
    match ctrl {
        "se3" | "cascade" => (Se3Gains::medium_quad().kp, None),
        "freyja" => {
            let f = FreyjaParams::default();
            let kp = Vector3::new(f.q[0] / f.r[0], f.q[1] / f.r[1], f.q[2] / f.r[2]).map(f64::sqrt);
            (kp, Some(f.observer.bias_limit))
        }
        "quad_backstepping" => (Vector3::repeat(BacksteppingGains::paper().kp), None),
        "quad_hierarchical" => (Vector3::repeat(QuadHierarchicalGains::default().kp), None),
        _ => (CascadeGains::for_inertia(&Vector3::repeat(0.01)).kp, None),
    }
}

/// The offset `e = p_ref − p` at which controller `ctrl` (mass `m`) holds the vehicle at rest
/// against the steady force `f` (planar: `f` in the x–z plane).
fn offset_for(ctrl: &str, f: &Vector3<f64>, m: f64) -> Vector3<f64> {
    let (kp, clamp) = stiffness(ctrl);
    // At rest the thrust balances gravity and `f`: thrust/m = g e₃ + a with a = −f/m, which is
    // also the acceleration the controllers' thrust model sees.
    let a = -f / m;
    if ctrl == "quad_backstepping" {
        // Its r_d rate carries −K_v a (eq. 31): at rest Ω = K_Ω r × r_d + r_d × ṙ_d = 0 with
        // ṙ_d = −K_v Π_{r_d} a / n, so r_d leans off the thrust axis r. Angles β from +z
        // toward +x: K_Ω sin(β_d − β) = (K_v/n)(cos β_d a_x − sin β_d a_z).
        let b = BacksteppingGains::paper();
        let t = Vector3::new(0.0, 0.0, hitch_core::GRAVITY) + a;
        let (n, beta) = (t.norm(), t.x.atan2(t.z));
        let h = |bd: f64| b.k_omega * (bd - beta).sin() - b.kv / n * (bd.cos() * a.x - bd.sin() * a.z);
        let bd = bisect(h, beta - 1.0, beta + 1.0);
        let u = Vector3::new(bd.sin(), 0.0, bd.cos()) * n;
        return (u - Vector3::new(0.0, 0.0, hitch_core::GRAVITY)).component_div(&kp);
    }
    let c = clamp.map_or(Vector3::zeros(), |l| (-a).zip_map(&l, |ai, li| ai.clamp(-li, li)));
    (a + c).component_div(&kp)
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

/// The closed-form steady offset |e| of `ctrl` on `plant` for the reference `p_ref` (the
/// module docs derive it).
pub fn predicted_offset(ctrl: &str, plant: &str, p_ref: Vector3<f64>) -> f64 {
    let m = params::generic_1kg().mass;
    match plant {
        "slung" => offset_for(ctrl, &Vector3::new(0.0, 0.0, -0.2 * hitch_core::GRAVITY), m).norm(),
        "tether" => {
            let t = TetherParams::paper();
            let pull = -t.winch_torque / t.winch_radius;
            // The link's elevation θ at rest: the vehicle p = p_ref − e(θ) lies along d(θ).
            let e = |th: f64| offset_for(ctrl, &(-pull * Vector3::new(th.cos(), 0.0, th.sin())), m);
            let r = |th: f64| {
                let p = p_ref - e(th);
                p.z.atan2(p.x) - th
            };
            e(bisect(r, 1e-6, std::f64::consts::FRAC_PI_2 - 1e-6)).norm()
        }
        _ => 0.0,
    }
}

/// `matrix.<ctrl>.<plant>`; see the module docs.
pub fn fly_case(id: &str, ctrl: &str, plant: &str, mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let saturating = saturates(ctrl, plant).is_some();
    // A pairing expected to lose stability logs its step beside the case's log, which then
    // holds the same step on the roomy rotors (a case's logged runs must complete).
    let aside = mcap.with_extension("saturating.mcap");
    let hover = run(id, ctrl, plant, false, None, None)?;
    let step = run(id, ctrl, plant, true, Some(if saturating { &aside } else { mcap }), None)?;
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
    let start = hover.recorder.positions().first().copied().unwrap_or_default();
    let hover_pred = predicted_offset(ctrl, plant, start);
    let step_pred = predicted_offset(ctrl, plant, start + Vector3::new(1.0, 0.0, 0.0));
    m.insert("hover_offset_dev_m", (final_error(&hover) - hover_pred).abs());
    m.insert("step_offset_dev_m", (final_error(&step) - step_pred).abs());
    let (hover_end, step_end) = (hover.termination.kind(), step.termination.kind());
    let mut logged = CaseRun { label: "1 m step".into(), result: step };
    if saturating {
        // The same runs on rotors with thrust to spare: the closed-form offsets, when the loss
        // of stability is the rotors' saturation.
        let hover = run(id, ctrl, plant, false, None, Some(ROOMY_ROTOR_SPEED))?;
        let step = run(id, ctrl, plant, true, Some(mcap), Some(ROOMY_ROTOR_SPEED))?;
        let speed = settle_speed(&hover).max(settle_speed(&step));
        let ok = done(&hover) && done(&step) && speed < SETTLED;
        m.insert("roomy_stable", f64::from(u8::from(ok)));
        m.insert("roomy_hover_offset_dev_m", (final_error(&hover) - hover_pred).abs());
        m.insert("roomy_step_offset_dev_m", (final_error(&step) - step_pred).abs());
        logged = CaseRun { label: "1 m step, ω_max 900 rad/s".into(), result: step };
    }
    let details = json!({
        "controller": ctrl, "plant": plant,
        "predicted_offset_m": {"hover": hover_pred, "step": step_pred},
        "hover": {"termination": hover_end, "duration_s": HOVER},
        "step": {"termination": step_end, "duration_s": STEP_RUN, "length_m": 1.0, "rise_s": 3.0},
        "saturating_log": saturating.then(|| aside.file_name().map(|n| n.to_string_lossy().into_owned())),
    });
    Ok(CaseOutput { metrics: m, runs: vec![logged], details })
}

/// The matrix's cases, in report order (controller-major).
pub fn cases() -> Vec<Case> {
    let promise = "issue #12: any controller runs on any plant — both runs complete and settle (speed < 2 cm/s over the last 2 s)";
    let offset = "closed form (module docs): the controller's stiffness holds the attachment's steady force, less its bias compensation";
    let tracked = "ours: a 1 m smooth step over 3 s, no steady force, controller tuned for the vehicle (measured 0.1–6.6 mm)";
    let mut out = Vec::new();
    for ctrl in CONTROLLERS {
        for plant in PLANTS {
            let id = format!("matrix.{ctrl}.{plant}");
            let title = format!(
                "The {ctrl} stack on the {plant} plant: a 30 s hover and a 1 m step from the plant's equilibrium, the attachment as an unmodelled disturbance"
            );
            let mut criteria = vec![
                Criterion::ge("stable", 1.0, promise),
                Criterion::le("hover_offset_dev_m", 0.003, offset),
                Criterion::le("step_offset_dev_m", 0.003, offset),
            ];
            if let Some(why) = saturates(ctrl, plant) {
                for c in &mut criteria {
                    *c = c.clone().known_deviation(why);
                }
                criteria.push(Criterion::ge("roomy_stable", 1.0, promise));
                criteria.push(Criterion::le("roomy_hover_offset_dev_m", 0.003, offset));
                criteria.push(Criterion::le("roomy_step_offset_dev_m", 0.003, offset));
            }
            if matches!(plant, "multirotor" | "contact") {
                criteria.push(Criterion::le("step_rms_err_m", 0.01, tracked));
            }
            let case_id = id.clone();
            out.push(Case::code(id, title, criteria, move |c| fly_case(&case_id, ctrl, plant, &c.mcap)));
        }
    }
    out
}

/// The matrix as a Markdown table (rows: controllers, columns: plants; each cell: stable or
/// not, the step's RMS error and the steady offset), followed by the plant-specific
/// controllers; `None` when `results` holds no matrix case.
pub fn table(results: &[crate::CaseResult]) -> Option<String> {
    use std::fmt::Write as _;
    let cell = |ctrl: &str, plant: &str| {
        let r = results.iter().find(|r| r.id == format!("matrix.{ctrl}.{plant}"))?;
        let m = |k: &str| r.metrics.get(k).unwrap_or(f64::NAN);
        let mark = match (m("stable") >= 1.0, saturates(ctrl, plant).is_some()) {
            (true, _) => "stable",
            (false, true) => "**not stable** (thrust limit, see below)",
            (false, false) => "**not stable**",
        };
        let len = |v: f64| if v < 0.01 { format!("{:.1} mm", v * 1e3) } else { format!("{v:.3} m") };
        Some(format!("{mark}, RMS {}, offset {}", len(m("step_rms_err_m")), len(m("hover_final_err_m"))))
    };
    if !CONTROLLERS.iter().any(|c| PLANTS.iter().any(|p| cell(c, p).is_some())) {
        return None;
    }
    let mut s = String::from("| controller \\ plant |");
    for p in PLANTS {
        let _ = write!(s, " {p} |");
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(PLANTS.len()));
    s.push('\n');
    for c in CONTROLLERS {
        let _ = write!(s, "| `{c}` |");
        for p in PLANTS {
            let _ = write!(s, " {} |", cell(c, p).unwrap_or_else(|| "not run".into()));
        }
        s.push('\n');
    }
    s.push_str("| plant-specific |");
    for p in PLANTS {
        let v: Vec<String> =
            SPECIFIC.iter().filter(|x| x.1 == p).map(|x| format!("{} (`{}`)", x.0, x.2)).collect();
        let _ = write!(s, " {} |", if v.is_empty() { "— (generic only)".into() } else { v.join("; ") });
    }
    s.push_str(
        "\n\nCells: the 1 m step's RMS position error and the hover's final error (the steady offset \
         each controller without a position integrator holds against the link's pull or the \
         load's weight; see `hitch_validation::matrix`). A plant-specific controller on a plant \
         without its signals does not compile: `tests/signals/ui/`.\n",
    );
    for c in CONTROLLERS {
        for p in PLANTS {
            if let Some(why) = saturates(c, p) {
                let _ = writeln!(s, "\n`{c}` on `{p}`: {why}.");
            }
        }
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_agree_with_hand_derivations() {
        let start = Vector3::new(1.0, 0.0, 3f64.sqrt());
        // Isotropic stiffness 4 s⁻² against the 5 N pull: the offset lies along the link, so
        // l + 5/4 = 2.
        assert!((predicted_offset("euler_pid", "tether", start) - 1.25).abs() < 1e-9);
        // SE(3)'s (6, 6, 8): d_x (l + 5/6) = 1, d_z (l + 5/8) = √3 on the unit circle, solved
        // separately (Python bisection on l): l = 1.32860115, |e| = 0.67500190.
        assert!((predicted_offset("se3", "tether", start) - 0.675_001_901_5).abs() < 1e-9);
        // The load's weight against k_z = 8 s⁻² on 1 kg; Freyja's bias (1.96 < 3 m/s²) takes it all.
        assert!((predicted_offset("se3", "slung", start) - 0.2 * hitch_core::GRAVITY / 8.0).abs() < 1e-12);
        assert_eq!(predicted_offset("freyja", "slung", start), 0.0);
        // Backstepping with no force across its thrust axis is the PD.
        let bs = predicted_offset("quad_backstepping", "slung", start);
        assert!((bs - 0.2 * hitch_core::GRAVITY / 8.0).abs() < 1e-9, "{bs}");
        assert_eq!(predicted_offset("se3", "multirotor", start), 0.0);
    }

    #[test]
    fn every_pairing_is_a_case() {
        let ids: Vec<String> = cases().into_iter().map(|c| c.id).collect();
        assert_eq!(ids.len(), CONTROLLERS.len() * PLANTS.len());
        assert!(ids.contains(&"matrix.freyja.slung".to_string()));
    }

    #[test]
    fn a_plant_or_controller_the_matrix_does_not_know_is_an_error_not_another_plant() {
        let e = run("matrix.se3.zeppelin", "se3", "zeppelin", false, None, None).unwrap_err();
        assert!(e.to_string().contains("zeppelin"), "{e}");
        let e = run("matrix.pid.multirotor", "pid", "multirotor", false, None, None).unwrap_err();
        assert!(e.to_string().contains("pid"), "{e}");
    }
}
