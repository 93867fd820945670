//! `tether.robustness_table`: how far the paper's "stable showing acceptable tracking errors up
//! to a parametric variation of 50 %" (Tognon & Franchi 2017, Sec. 5) holds, parameter by
//! parameter, direction by direction, from two take-offs, with and without integral action.
//!
//! **Acceptable** (ours, from the paper's Fig. 4, whose case-b position errors reach about
//! 0.8 m at 5 %): a run *holds* when it completes (no divergence), the link never goes slack,
//! the controller reports no fault, and after the 10 s take-off transient the vehicle stays
//! within [`POS_BOUND_M`] of where the reference puts it and the link length within
//! [`L_BOUND_M`] of its reference. Without bounds, a run 7 m off its length at +50 % counted as
//! stable. The elevation and azimuth errors are reported, not bounded: on the landing's 0.3 m
//! link a small position error is a large angle (hitch's case b at 5 %, 0.87 m off at most,
//! has 26° of elevation error there), so the suggested 15° would reject the paper's
//! own case.
//!
//! **The sweep**: the patrol of case b (`tether_case_b`) with one parameter of the controller's
//! model off by `e` (`m = m_true (1 + e)`): the vehicle's mass, its inertia, the winch's inertia,
//! radius and torque, then all five together, then all five with the winch torque off by
//! `(1 + e)²` so that the steady pull `τ̄_W = τ_W / r_W` is off by `e` too (scaling all five
//! alike leaves it exact, which hides it). Each on the paper's patrol (take-off 0.5 m off the
//! winch, landing at 0.3 m) and on one kept 1.5 m off at both ends
//! (`tether.reference.takeoff_length`, `landing_length`: farther from the singular `l = 0`), with
//! the paper's law and with integral action ([`INTEGRAL_POLE`],
//! `hitch_control::tether_dfl::TetherGains::from_poles_with_integral`). In each direction `e`
//! walks [`GRID`] until a run fails; the *limit* is the last `e` that held (0 when the first
//! fails; 0.9, the grid's end, when none did).
//!
//! ## What it finds (measured, stop 31)
//!
//! How far the paper's "acceptable up to 50 %" holds, by these bounds:
//!
//! - **The inertias hold it.** The vehicle's inertia holds to the sweep's end (0.9) heavy and
//!   to 0.7 light (0.8 with the integral); the winch's to 0.9 both ways (0.7 light with the
//!   integral on the paper's patrol).
//! - **The mass does not.** On the paper's patrol it holds +0.05 and fails at +0.10 (1.48 m off)
//!   and at −0.05 (2.28 m off): a mass error biases the controller's `l̈` estimate by about
//!   `Δm g / m`, and eq. 13's poles turn a bias into a static error of `k₂/k₀ = 5.8 s²` times
//!   it. Every "all" line follows the mass. Keeping the patrol 1.5 m off the winch changes
//!   little for the mass (the light model's runs are 2 m off, not diverged), but turns the
//!   divergences at the paper's 0.3 m landing (the radius 5 % heavy, the torque 5 % light)
//!   into bounded errors (the radius holds +0.10, the torque −0.10).
//! - **Integral action** (`INTEGRAL_POLE`) lifts the heavy mass to +0.25 (paper's patrol) and
//!   +0.30 (far patrol), the winch torque to 0.9 heavy and 0.5 light (far), the radius to 0.40
//!   heavy (far); the light mass still fails at −0.10 (on the far patrol it diverges at 15.7 s,
//!   where the take-off's climb meets the bias before the integral has caught it).
//! - Hence: the paper's claim holds for the inertias, not for the mass or the winch's radius
//!   and torque, in either direction; the closest hitch comes is every parameter within ±5 %
//!   (the paper's case b) with the integral on the far patrol, and +30 % / −5 % for the mass.
//!   The paper's Fig. 4 (errors of about 0.8 m at 5 %) matches the heavy direction: hitch's case
//!   b is 0.87 m off at most.

use crate::ValidationError;
use crate::case::{CaseOutput, CaseRun};
use crate::scenarios::shipped;
use hitch_campaign::{Outcome, Runner, Runs};
use hitch_scenario::{RunOptions, Scenario};
use hitch_sim::Termination;
use hitch_sim::metrics::Metrics;
use serde_json::json;
use std::path::Path;
use toml::Value;

/// Largest link length error after the transient for a run to hold (m).
pub const L_BOUND_M: f64 = 1.0;
/// Largest distance of the vehicle from its reference after the transient for a run to hold
/// (m).
pub const POS_BOUND_M: f64 = 1.0;
/// The integral pole of the sweep's integral variant (1/s): a second pole at the paper's −1
/// (measured on the patrol with the mass 20 % heavy, the largest length error after 10 s:
/// 2.28 m without integral, 0.60 m with −0.25, 0.20 m with −0.5, 0.062 m with −1, 0.053 m with
/// −2, which diverges with the mass 20 % light).
pub const INTEGRAL_POLE: f64 = -1.0;
/// The errors walked in each direction: every 0.05 to the paper's 0.5, then every 0.1.
pub const GRID: [f64; 14] = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.7, 0.8, 0.9];
/// The parameters varied, by their `tether.model_error` field (`all_tau_bar`: all five, the
/// torque by `(1 + e)²`).
pub const PARAMS: [&str; 7] =
    ["mass", "inertia", "winch_inertia", "winch_radius", "winch_torque", "all", "all_tau_bar"];
/// The take-off lengths (m): the paper's, and one farther from `l = 0` (that patrol also
/// lands there, not at the paper's 0.3 m).
pub const TAKEOFFS: [f64; 2] = [0.5, 1.5];

/// One line of the table: a parameter, a direction, a take-off, with or without the integral.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// The parameter ([`PARAMS`]).
    pub param: &'static str,
    /// +1 (the model heavier, larger) or −1.
    pub sign: f64,
    /// The take-off length (m).
    pub takeoff: f64,
    /// Integral action on.
    pub integral: bool,
}

impl Variant {
    /// Every line, in table order.
    pub fn all() -> Vec<Variant> {
        let mut v = Vec::new();
        for integral in [false, true] {
            for takeoff in TAKEOFFS {
                for param in PARAMS {
                    for sign in [1.0, -1.0] {
                        v.push(Variant { param, sign, takeoff, integral });
                    }
                }
            }
        }
        v
    }

    /// The metric of this line's limit: `lim_<param>_<pos|neg>_t<05|15>[_int]`.
    pub fn metric(&self) -> String {
        format!(
            "lim_{}_{}_t{:02.0}{}",
            self.param,
            if self.sign > 0.0 { "pos" } else { "neg" },
            self.takeoff * 10.0,
            if self.integral { "_int" } else { "" }
        )
    }
}

/// How one run went against the bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    /// It holds (module docs).
    pub holds: bool,
    /// Why not (empty when it holds).
    pub why: String,
    /// Largest errors after the transient: the vehicle's position (m), the length (m), the
    /// elevation and the azimuth (deg).
    pub errors: [f64; 4],
}

/// Judge a run by the module's bounds.
pub fn judge(termination: &Termination, metrics: &Metrics, faults: usize) -> Judged {
    let ended = match termination {
        Termination::Completed => Ok(()),
        Termination::Diverged { t, reason } => Err(format!("diverged at {t:.1} s: {reason}")),
        other => Err(format!("{other:?}")),
    };
    judge_parts(ended, metrics, faults)
}

/// [`judge`] of a campaign's row (its exit and reason for the termination).
pub fn judge_row(r: &hitch_campaign::Row) -> Judged {
    let ended = match r.exit {
        hitch_campaign::Exit::Completed => Ok(()),
        e => Err(format!("{}: {}", e.as_str(), r.reason)),
    };
    judge_parts(ended, &r.metrics, r.faults as usize)
}

fn judge_parts(ended: Result<(), String>, metrics: &Metrics, faults: usize) -> Judged {
    let get = |k: &str| metrics.get(k).unwrap_or(f64::NAN);
    let errors = [
        get("max_vehicle_err_m"),
        get("max_l_err_m"),
        get("max_phi_err_rad").to_degrees(),
        get("max_delta_err_rad").to_degrees(),
    ];
    let why = if let Err(why) = ended {
        why
    } else if get("link_slack_steps") != 0.0 {
        "the link went slack".into()
    } else if faults > 0 {
        "a controller fault".into()
    } else if errors[0].is_nan() || errors[0] > POS_BOUND_M {
        format!("{:.2} m off its reference", errors[0])
    } else if errors[1].is_nan() || errors[1] > L_BOUND_M {
        format!("length error {:.2} m", errors[1])
    } else {
        String::new()
    };
    Judged { holds: why.is_empty(), why, errors }
}

fn sim(e: hitch_sim::SimError) -> ValidationError {
    ValidationError::Sim { case: "tether.robustness_table".into(), source: e }
}

/// The case-b scenario with `v`'s parameter off by `e` (in `v`'s direction).
fn scenario_of(base: &Scenario, v: &Variant, e: f64) -> Result<Scenario, ValidationError> {
    let mut f = base.to_value().map_err(sim)?;
    let mut set = |path: &str, value: Value| -> Result<(), ValidationError> {
        let p = hitch_campaign::FieldPath::parse(path).expect("a field path");
        p.set(&mut f, value).map_err(|e| sim(hitch_sim::SimError::Scenario(e.0)))
    };
    let e = v.sign * e;
    // The shipped case b sets every error to 5 %: none here but the swept one.
    set("tether.model_error", Value::Table(Default::default()))?;
    match v.param {
        "all_tau_bar" => {
            set("tether.model_error.all", Value::Float(e))?;
            set("tether.model_error.winch_torque", Value::Float((1.0 + e) * (1.0 + e) - 1.0))?;
        }
        p => set(&format!("tether.model_error.{p}"), Value::Float(e))?,
    }
    set("tether.reference.takeoff_length", Value::Float(v.takeoff))?;
    // The far patrol lands as far off the winch as it took off (the paper's lands at 0.3 m).
    if v.takeoff > hitch_trajectory::tether::PATROL_TAKEOFF_LENGTH {
        set("tether.reference.landing_length", Value::Float(v.takeoff))?;
    }
    if v.integral {
        set("controller.integral_pole", Value::Float(INTEGRAL_POLE))?;
    }
    base.registry().load_value(f).map_err(sim)
}

/// Fly `v` at error `e` (a log at `mcap` when given) and judge it.
fn fly(
    base: &Scenario,
    v: &Variant,
    e: f64,
    mcap: Option<&Path>,
) -> Result<(Judged, hitch_sim::RunResult), ValidationError> {
    let s = scenario_of(base, v, e)?;
    let run = s.run(RunOptions { out: mcap.map(Path::to_path_buf), ..Default::default() }).map_err(sim)?;
    Ok((judge(&run.termination, &run.metrics, run.faults.len()), run))
}

/// One line walked: the limit, and the first error that failed with why.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// The line.
    pub variant: Variant,
    /// The last error that held (0 if none).
    pub limit: f64,
    /// The first that failed, and how.
    pub failed: Option<(f64, Judged)>,
    /// The runs flown.
    pub runs: usize,
}

fn walk(base: &Scenario, v: &Variant) -> Result<Line, ValidationError> {
    let mut line = Line { variant: *v, limit: 0.0, failed: None, runs: 0 };
    for e in GRID {
        let (j, _) = fly(base, v, e, None)?;
        line.runs += 1;
        if !j.holds {
            line.failed = Some((e, j));
            return Ok(line);
        }
        line.limit = e;
    }
    Ok(line)
}

/// Every line of the table, walked on all cores.
pub fn table() -> Result<Vec<Line>, ValidationError> {
    let base = Scenario::from_toml(shipped("tether_case_b").expect("shipped")).map_err(sim)?;
    let variants = Variant::all();
    let mut lines = Vec::new();
    let mut first_err = None;
    Runner::new(0)
        .run(
            &Runs::range(0..variants.len() as u64),
            |i| Outcome::Done(walk(&base, &variants[i as usize])),
            |_, r| {
                match r {
                    Ok(l) => lines.push(l),
                    Err(e) => {
                        first_err.get_or_insert(e);
                    }
                }
                Ok::<(), ()>(())
            },
        )
        .expect("the sink does not fail");
    match first_err {
        Some(e) => Err(e),
        None => Ok(lines),
    }
}

/// The table as Markdown (the validation report shows it).
pub fn markdown(lines: &[Line]) -> String {
    let mut s = String::from(
        "| parameter | patrol: take-off / landing | integral | +e holds to | first failure | −e holds to | first failure |\n|---|---|---|---|---|---|---|\n",
    );
    let cell = |l: &Line| {
        let lim = if l.failed.is_none() { format!("≥ {:.2}", l.limit) } else { format!("{:.2}", l.limit) };
        let why = l.failed.as_ref().map_or("—".to_string(), |(e, j)| format!("{e:.2}: {}", j.why));
        (lim, why)
    };
    for pair in lines.chunks(2) {
        let [p, n] = pair else { continue };
        let v = p.variant;
        let ((lp, wp), (ln, wn)) = (cell(p), cell(n));
        let landing = if v.takeoff > hitch_trajectory::tether::PATROL_TAKEOFF_LENGTH {
            v.takeoff
        } else {
            hitch_trajectory::tether::PATROL_LANDING_LENGTH
        };
        s += &format!(
            "| {} | {} / {landing} m | {} | {lp} | {wp} | {ln} | {wn} |\n",
            v.param,
            v.takeoff,
            if v.integral { "yes" } else { "no" }
        );
    }
    s
}

/// `tether.robustness_table`; see the module docs. The logged run is all five parameters
/// +50 % from the 1.5 m take-off with the integral.
pub fn robustness_table(mcap: &Path) -> Result<CaseOutput, ValidationError> {
    let mut lines = table()?;
    let order = Variant::all();
    lines.sort_by_key(|l| order.iter().position(|v| *v == l.variant));
    let mut m = Metrics::new();
    for l in &lines {
        m.insert(&l.variant.metric(), l.limit);
    }
    // The smallest limit over every parameter and direction, per take-off and law.
    for takeoff in TAKEOFFS {
        for integral in [false, true] {
            let min = lines
                .iter()
                .filter(|l| l.variant.takeoff == takeoff && l.variant.integral == integral)
                .map(|l| l.limit)
                .fold(f64::INFINITY, f64::min);
            m.insert(&format!("min_lim_t{:02.0}{}", takeoff * 10.0, if integral { "_int" } else { "" }), min);
        }
    }
    let runs: usize = lines.iter().map(|l| l.runs).sum();
    m.insert("runs", (runs + 1) as f64);
    let base = Scenario::from_toml(shipped("tether_case_b").expect("shipped")).map_err(sim)?;
    let shown = Variant { param: "all", sign: 1.0, takeoff: 1.5, integral: true };
    let (j, run) = fly(&base, &shown, 0.5, Some(mcap))?;
    let rows: Vec<_> = lines
        .iter()
        .map(|l| {
            json!({"param": l.variant.param, "sign": l.variant.sign, "takeoff_m": l.variant.takeoff,
                   "integral": l.variant.integral, "limit": l.limit,
                   "first_failure": l.failed.as_ref().map(|(e, j)| json!({"e": e, "why": j.why, "errors": j.errors}))})
        })
        .collect();
    let details = json!({
        "scenario": "tether_case_b with one model error at a time (tether.model_error), tether.reference.takeoff_length, controller.integral_pole",
        "bounds": {"vehicle_err_m": POS_BOUND_M, "l_err_m": L_BOUND_M, "after_s": 10.0},
        "errors": "[vehicle position (m), length (m), elevation (deg), azimuth (deg)], largest after 10 s",
        "grid": GRID, "integral_pole": INTEGRAL_POLE,
        "shown_run": {"variant": "all +50 %, take-off 1.5 m, integral", "holds": j.holds, "why": j.why, "errors": j.errors},
        "lines": rows,
        "table_md": markdown(&lines),
    });
    Ok(CaseOutput {
        metrics: m,
        runs: vec![CaseRun { label: "all +50 %, take-off 1.5 m, integral".into(), result: run }],
        details,
    })
}
