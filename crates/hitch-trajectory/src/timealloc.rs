//! Segment-time allocation: an initial guess from velocity/acceleration limits, and a
//! refinement that trades snap cost against total time.
//!
//! - [`initial_durations`]: each segment as a rest-to-rest trapezoidal (or triangular) velocity
//!   profile along the straight line: `T = d/v + v/a` when `d ≥ v²/a`, else `T = 2√(d/a)`.
//! - [`refine_durations`]: minimises `F(T) = J*(T) + ρ Σ Tᵢ` over the durations, subject to
//!   per-segment bounds and an optional bound on the total, by projected gradient descent on
//!   `log T` with an Armijo backtracking line search. The gradient `∂J*/∂Tᵢ` is the closed-form
//!   sensitivity of [`crate::minsnap::MinDerivSolution::cost_gradient`]. (The same trade-off
//!   as Mellinger & Kumar, ICRA 2011, §IV-B, and Richter, Bry & Roy, ISRR 2013, §3.5.)

use crate::minsnap::{MinDerivSolution, WaypointProblem};
use hitch_core::ParamError;
use hitch_core::error::check_positive;
use nalgebra::Vector3;

/// Rest-to-rest trapezoidal segment times along straight lines (s); each at least `t_min`.
pub fn initial_durations(
    waypoints: &[Vector3<f64>],
    v_max: f64,
    a_max: f64,
    t_min: f64,
) -> Result<Vec<f64>, ParamError> {
    check_positive("v_max", v_max)?;
    check_positive("a_max", a_max)?;
    check_positive("t_min", t_min)?;
    Ok(waypoints
        .windows(2)
        .map(|w| {
            let d = (w[1] - w[0]).norm();
            let t =
                if d >= v_max * v_max / a_max { d / v_max + v_max / a_max } else { 2.0 * (d / a_max).sqrt() };
            t.max(t_min)
        })
        .collect())
}

/// Bounds and weight of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeRefinement {
    /// Weight of the total time, `ρ` (cost units per second).
    pub time_weight: f64,
    /// Shortest segment (s).
    pub t_min: f64,
    /// Longest segment (s).
    pub t_max: f64,
    /// Longest total time (s), if bounded.
    pub total_max: Option<f64>,
    /// Iteration limit.
    pub max_iterations: usize,
}

/// The refined problem and its solution.
#[derive(Debug, Clone)]
pub struct RefinedTimes {
    /// The problem with the refined durations.
    pub problem: WaypointProblem,
    /// Its minimum-derivative solution.
    pub solution: MinDerivSolution,
    /// `F = J + ρ ΣT` at the start and at the end.
    pub objective: (f64, f64),
    /// Iterations taken.
    pub iterations: usize,
}

/// Project durations onto `[t_min, t_max]ⁿ ∩ {Σ T ≤ total_max}` (scaling the part above `t_min`).
fn project(t: &mut [f64], r: &TimeRefinement) {
    for x in t.iter_mut() {
        *x = x.clamp(r.t_min, r.t_max);
    }
    if let Some(total) = r.total_max {
        let sum: f64 = t.iter().sum();
        if sum > total {
            let lo = r.t_min * t.len() as f64;
            let s = ((total - lo) / (sum - lo)).clamp(0.0, 1.0);
            for x in t.iter_mut() {
                *x = r.t_min + (*x - r.t_min) * s;
            }
        }
    }
}

/// Refine the durations of `problem`; see the module docs.
pub fn refine_durations(problem: &WaypointProblem, r: &TimeRefinement) -> Result<RefinedTimes, ParamError> {
    hitch_core::error::check_non_negative("time_weight", r.time_weight)?;
    check_positive("t_min", r.t_min)?;
    if !(r.t_max.is_finite() && r.t_max >= r.t_min) {
        return Err(ParamError::new("t_max", r.t_max, format!(">= t_min ({})", r.t_min)));
    }
    if let Some(total) = r.total_max {
        let least = r.t_min * problem.durations.len() as f64;
        if !(total.is_finite() && total >= least) {
            return Err(ParamError::new("total_max", total, format!(">= segments × t_min = {least}")));
        }
    }
    let objective = |s: &MinDerivSolution, t: &[f64]| s.cost + r.time_weight * t.iter().sum::<f64>();
    let mut pb = problem.clone();
    project(&mut pb.durations, r);
    let mut sol = pb.solve()?;
    let f0 = objective(&sol, &pb.durations);
    let mut f = f0;
    let mut step = 0.1;
    let mut iterations = 0;
    for _ in 0..r.max_iterations {
        iterations += 1;
        // Gradient in log T: T ⊙ (∂J/∂T + ρ).
        let g: Vec<f64> =
            pb.durations.iter().zip(&sol.cost_gradient).map(|(t, dj)| t * (dj + r.time_weight)).collect();
        let gnorm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        if gnorm < 1e-9 * (1.0 + f.abs()) {
            break;
        }
        let mut accepted = false;
        while step > 1e-8 {
            let mut cand = pb.clone();
            for (t, gi) in cand.durations.iter_mut().zip(&g) {
                *t *= (-step * gi / gnorm).exp();
            }
            project(&mut cand.durations, r);
            let cs = cand.solve()?;
            let fc = objective(&cs, &cand.durations);
            // Armijo on the projected step.
            let decrease: f64 = g
                .iter()
                .zip(cand.durations.iter().zip(&pb.durations))
                .map(|(gi, (a, b))| gi * (a / b).ln())
                .sum();
            if fc <= f + 1e-4 * decrease.min(0.0) && fc < f {
                pb = cand;
                sol = cs;
                f = fc;
                step *= 1.5;
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    Ok(RefinedTimes { problem: pb, solution: sol, objective: (f0, f), iterations })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minsnap::EndCondition;

    fn problem() -> WaypointProblem {
        let waypoints = vec![
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(3.0, 0.0, 1.0),
            Vector3::new(3.5, 0.5, 1.2),
            Vector3::new(6.0, 3.0, 2.0),
            Vector3::new(6.0, 3.2, 2.0),
        ];
        let durations = initial_durations(&waypoints, 2.0, 2.0, 0.2).unwrap();
        WaypointProblem {
            waypoints,
            durations,
            order: 4,
            start: EndCondition::Rest,
            end: EndCondition::Rest,
            t0: 0.0,
        }
    }

    #[test]
    fn trapezoid_times() {
        let w = [Vector3::zeros(), Vector3::new(4.0, 0.0, 0.0), Vector3::new(4.5, 0.0, 0.0)];
        let t = initial_durations(&w, 2.0, 1.0, 0.1).unwrap();
        // 4 m ≥ v²/a = 4 m: trapezoid d/v + v/a = 2 + 2; 0.5 m: triangle 2√(0.5).
        assert!((t[0] - 4.0).abs() < 1e-12 && (t[1] - 2.0 * 0.5f64.sqrt()).abs() < 1e-12);
        assert!(initial_durations(&w, -1.0, 1.0, 0.1).is_err());
    }

    #[test]
    fn refinement_lowers_the_objective_within_bounds() {
        let pb = problem();
        let r = TimeRefinement {
            time_weight: 50.0,
            t_min: 0.3,
            t_max: 10.0,
            total_max: None,
            max_iterations: 200,
        };
        let out = refine_durations(&pb, &r).unwrap();
        assert!(out.objective.1 < 0.9 * out.objective.0, "{:?}", out.objective);
        assert!(out.problem.durations.iter().all(|t| (0.3..=10.0).contains(t)));
        // At the optimum the projected gradient vanishes: for segments strictly inside their
        // bounds, ∂J/∂T = −ρ.
        for (t, g) in out.problem.durations.iter().zip(&out.solution.cost_gradient) {
            if *t > 0.31 && *t < 9.9 {
                assert!((g + 50.0).abs() < 0.05 * 50.0, "dJ/dT = {g} at T = {t}");
            }
        }
        // A total-time bound binds.
        let total = 0.8 * pb.durations.iter().sum::<f64>();
        let out =
            refine_durations(&pb, &TimeRefinement { time_weight: 0.0, total_max: Some(total), ..r }).unwrap();
        assert!(out.problem.durations.iter().sum::<f64>() <= total + 1e-9);
    }
}

/// A constrained plan whose segment times had to be stretched to be feasible.
#[cfg(feature = "constrained")]
#[derive(Debug, Clone)]
pub struct Stretched {
    /// The problem as solved (durations stretched).
    pub problem: crate::constrained::ConstrainedProblem,
    /// Its solution.
    pub solution: crate::constrained::ConstrainedSolution,
    /// The factor the durations were multiplied by (1 when the first try was feasible).
    pub stretch: f64,
}

/// Solve the constrained problem on `problem`'s waypoints within `limits`, multiplying every
/// segment time by `factor` (> 1) after each infeasible try while the stretch so far is below
/// `max_stretch`. For segment times from [`initial_durations`], which ignore the smoothness the
/// polynomial needs and so can be slightly too short for the bounds to hold.
#[cfg(feature = "constrained")]
pub fn solve_stretching(
    problem: &WaypointProblem,
    limits: crate::constrained::Limits,
    factor: f64,
    max_stretch: f64,
) -> Result<Stretched, crate::constrained::ConstrainedError> {
    use crate::constrained::{ConstrainedError, ConstrainedProblem};
    if !(factor > 1.0 && factor.is_finite()) {
        return Err(ParamError::new("factor", factor, "a finite number > 1").into());
    }
    let mut stretch = 1.0;
    loop {
        let mut p = problem.clone();
        p.durations.iter_mut().for_each(|t| *t *= stretch);
        let cp = ConstrainedProblem::new(p, limits);
        match cp.solve() {
            Ok(solution) => return Ok(Stretched { problem: cp, solution, stretch }),
            Err(ConstrainedError::Infeasible { .. }) if stretch < max_stretch => stretch *= factor,
            Err(e) => return Err(e),
        }
    }
}
