//! The validation cases and their criteria.

use crate::ValidationError;
use crate::scenarios::shipped;
use hitch_sim::metrics::Metrics;
use hitch_sim::scenario::{RunOptions, Scenario};
use hitch_sim::{RunResult, Termination};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Comparison of a criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Op {
    /// metric ≤ value
    #[serde(rename = "<=")]
    Le,
    /// metric ≥ value
    #[serde(rename = ">=")]
    Ge,
}

impl Op {
    /// As written in reports.
    pub fn symbol(&self) -> &'static str {
        match self {
            Op::Le => "<=",
            Op::Ge => ">=",
        }
    }
}

/// One pass criterion with the source of its number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Criterion {
    /// Metric name.
    pub metric: &'static str,
    /// Comparison.
    pub op: Op,
    /// Threshold.
    pub value: f64,
    /// Where the number comes from.
    pub source: &'static str,
}

impl Criterion {
    /// Does `v` meet the criterion? NaN never does.
    pub fn holds(&self, v: f64) -> bool {
        match self.op {
            Op::Le => v <= self.value,
            Op::Ge => v >= self.value,
        }
    }
}

/// What a case runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CaseKind {
    /// A shipped scenario, by name.
    Scenario(&'static str),
    /// The intercept case ([`crate::intercept`]): observations, fit, plan, flight.
    Intercept,
}

/// A validation case: what it runs and its criteria.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    /// Stable id, e.g. `core.circle_crazyflie`.
    pub id: &'static str,
    /// One line on what it shows.
    pub title: &'static str,
    /// What it runs.
    pub kind: CaseKind,
    /// Pass criteria.
    pub criteria: &'static [Criterion],
}

/// Every case of the suite.
pub const CASES: &[Case] = &[
    Case {
        id: "core.hover",
        title: "1 kg quad hovering at 1 m on an IMU + mocap filter (IMU 200 Hz, mocap 100 Hz, 1 mm noise)",
        kind: CaseKind::Scenario("hover"),
        criteria: &[
            Criterion {
                metric: "rms_pos_err_after_2s_m",
                op: Op::Le,
                value: 0.005,
                source: "hitch requirement: within 5x the 1 mm mocap position noise (no paper figure for this case)",
            },
            Criterion {
                metric: "max_pos_err_m",
                op: Op::Le,
                value: 0.02,
                source: "hitch requirement: no excursion beyond 2 cm while hovering on mocap",
            },
        ],
    },
    Case {
        id: "core.circle_crazyflie",
        title: "Crazyflie on a 1.5 m / 6 s circle, SE(3) at 100 Hz, started on the reference (RotorPy 3.0's example case)",
        kind: CaseKind::Scenario("circle_crazyflie"),
        criteria: &[Criterion {
            metric: "rms_pos_err_after_2s_m",
            op: Op::Le,
            value: 0.014,
            source: "RotorPy 3.0 SE3 on the same case: 0.014 m (issue #2)",
        }],
    },
    Case {
        id: "core.figure8",
        title: "F450-class quad on a 4 m x 2 m figure-eight with 0.5 m climb, 10 s period, SE(3) with flatness feedforward",
        kind: CaseKind::Scenario("figure8"),
        criteria: &[
            Criterion {
                metric: "rms_pos_err_after_2s_m",
                op: Op::Le,
                value: 0.05,
                source: "hitch requirement: 5 cm RMS at up to 1.5 m/s on a 1.2 kg vehicle with 50 ms motors (no paper figure)",
            },
            Criterion {
                metric: "max_pos_err_m",
                op: Op::Le,
                value: 0.15,
                source: "hitch requirement: 15 cm worst case including the ramp-in",
            },
        ],
    },
    Case {
        id: "trajectory.minsnap_waypoints",
        title: "10-waypoint 3-D course, minimum snap within |v| <= 2 m/s, |a| <= 3 m/s^2 (clarabel), flown by SE(3) on the 1 kg quad",
        kind: CaseKind::Scenario("minsnap_waypoints"),
        criteria: &[
            Criterion {
                metric: "max_constraint_violation",
                op: Op::Le,
                value: 1e-3,
                source: "hitch requirement (issue #3): bounds hold on a 10x finer grid to the solver's stated tolerance, 1e-3 of the bound",
            },
            Criterion {
                metric: "planned_max_speed_mps",
                op: Op::Le,
                value: 2.002,
                source: "the scenario's speed bound, 2 m/s, within the 1e-3 tolerance",
            },
            Criterion {
                metric: "planned_max_accel_mps2",
                op: Op::Le,
                value: 3.003,
                source: "the scenario's acceleration bound, 3 m/s^2, within the 1e-3 tolerance",
            },
            Criterion {
                metric: "max_speed_mps",
                op: Op::Le,
                value: 2.1,
                source: "hitch requirement: the flown speed stays within 5 % of the planned bound",
            },
            Criterion {
                metric: "rms_pos_err_m",
                op: Op::Le,
                value: 0.03,
                source: "hitch requirement: 3 cm RMS tracking of a 2 m/s minimum-snap course on a 1 kg quad (no paper figure)",
            },
        ],
    },
    Case {
        id: "trajectory.intercept",
        title: "Meet a target moving at 0.94 m/s known from 2 Hz observations with 0.1 m noise: fit, minimum-snap intercept within 3 m/s and 3 m/s^2, SE(3) flight",
        kind: CaseKind::Intercept,
        criteria: &[
            Criterion {
                metric: "meet_pos_err_over_budget",
                op: Op::Le,
                value: 1.0,
                source: "budget = 3x the last fit's predicted 3-D position error at the meeting time (predicted_pos_std_m, from 0.1 m noise at 2 Hz) + 5 cm tracking (hitch requirement)",
            },
            Criterion {
                metric: "meet_vel_err_over_budget",
                op: Op::Le,
                value: 1.0,
                source: "budget = 3x the last fit's predicted 3-D velocity error (predicted_vel_std_mps) + 0.1 m/s tracking (hitch requirement)",
            },
            Criterion {
                metric: "planned_max_speed_mps",
                op: Op::Le,
                value: 3.0,
                source: "the planner's speed bound",
            },
            Criterion {
                metric: "planned_max_accel_mps2",
                op: Op::Le,
                value: 3.0,
                source: "the planner's acceleration bound",
            },
        ],
    },
];

/// The outcome of one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Case id.
    pub id: String,
    /// All criteria hold and the run completed.
    pub pass: bool,
    /// How the run ended (`completed`, `diverged`, `interrupted`).
    pub termination: String,
    /// Metrics (NaN serialised as null).
    pub metrics: Metrics,
    /// The criteria, as checked.
    pub criteria: Vec<Criterion>,
    /// Path of the MCAP log.
    pub mcap: Option<PathBuf>,
    /// Path of the figure.
    pub figure: Option<PathBuf>,
    /// Wall time of the simulation loop (s).
    pub wall_time_s: f64,
}

/// Run one case, writing its log and figure into `out_dir`.
pub fn run_case(case: &Case, out_dir: &Path) -> Result<CaseResult, ValidationError> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| ValidationError::Io(format!("{}: {e}", out_dir.display())))?;
    let mcap = out_dir.join(format!("{}.mcap", case.id));
    let (run, metrics): (RunResult, Metrics) = match case.kind {
        CaseKind::Scenario(name) => {
            let text = shipped(name).ok_or_else(|| ValidationError::UnknownCase(name.into()))?;
            let sim_err = |e| ValidationError::Sim { case: case.id.into(), source: e };
            let scenario = Scenario::from_toml(text).map_err(sim_err)?;
            let run = scenario
                .run(RunOptions { out: Some(mcap.clone()), trace_period: Some(0.01), ..Default::default() })
                .map_err(sim_err)?;
            let m = run.metrics.clone();
            (run, m)
        }
        CaseKind::Intercept => crate::intercept::run(&mcap)?,
    };
    let completed = run.termination == Termination::Completed;
    let pass = completed && case.criteria.iter().all(|c| metrics.get(c.metric).is_some_and(|v| c.holds(v)));
    let figure = out_dir.join(format!("{}.svg", case.id));
    crate::plot::tracking_figure(&figure, case.id, &run).map_err(ValidationError::Io)?;
    Ok(CaseResult {
        id: case.id.into(),
        pass,
        termination: run.termination.kind().into(),
        metrics,
        criteria: case.criteria.to_vec(),
        mcap: Some(mcap),
        figure: Some(figure),
        wall_time_s: run.wall_time.as_secs_f64(),
    })
}

/// Run every case (or only `only`), then write `summary.json` and `report.md` into `out_dir`.
pub fn run_all(out_dir: &Path, only: Option<&str>) -> Result<Vec<CaseResult>, ValidationError> {
    run_all_with(out_dir, only, |_| {})
}

/// [`run_all`], calling `on_case` after each case (for progress display).
pub fn run_all_with(
    out_dir: &Path,
    only: Option<&str>,
    mut on_case: impl FnMut(&CaseResult),
) -> Result<Vec<CaseResult>, ValidationError> {
    let selected: Vec<&Case> = match only {
        Some(id) => {
            let c =
                CASES.iter().find(|c| c.id == id).ok_or_else(|| ValidationError::UnknownCase(id.into()))?;
            vec![c]
        }
        None => CASES.iter().collect(),
    };
    let mut results = Vec::new();
    for c in selected {
        let r = run_case(c, out_dir)?;
        on_case(&r);
        results.push(r);
    }
    crate::report::write_summary(out_dir, &results)?;
    crate::report::write_markdown(out_dir, &results)?;
    Ok(results)
}
