//! Statistics over a campaign's rows: for every metric its mean, standard deviation and
//! percentiles over the runs that completed, the count of each exit, and the failure rate
//! (the share of runs that did not complete), overall and per grid point.
//!
//! Percentiles interpolate linearly between order statistics (NumPy's default, so
//! `numpy.percentile` on the CSV column gives the same numbers); the standard deviation is the
//! sample one (n − 1). Non-finite values are left out and counted.

use super::rows::{Columns, Exit, LAST, LEAD, MIDDLE};
use serde::Serialize;
use std::collections::BTreeMap;

/// The distribution of one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Finite values.
    pub n: usize,
    /// Values left out as NaN or infinite.
    pub non_finite: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (NaN for fewer than two values).
    pub std: f64,
    /// Smallest.
    pub min: f64,
    /// 5th percentile.
    pub p5: f64,
    /// 25th percentile.
    pub p25: f64,
    /// Median.
    pub p50: f64,
    /// 75th percentile.
    pub p75: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

/// Linearly interpolated percentile of sorted `s` (`q` in 0–100).
pub fn percentile_sorted(s: &[f64], q: f64) -> f64 {
    if s.is_empty() {
        return f64::NAN;
    }
    let h = (s.len() - 1) as f64 * q / 100.0;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    s[lo] + (h - lo as f64) * (s[hi] - s[lo])
}

/// The summary of `values` (non-finite ones left out).
pub fn summarize(values: impl IntoIterator<Item = f64>) -> Summary {
    let mut non_finite = 0;
    let mut s: Vec<f64> = values
        .into_iter()
        .filter(|v| {
            let f = v.is_finite();
            non_finite += usize::from(!f);
            f
        })
        .collect();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    // Two-pass mean and variance: exact enough for any campaign size.
    let mean = if n > 0 { s.iter().sum::<f64>() / n as f64 } else { f64::NAN };
    let std = if n > 1 {
        (s.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    let q = |p| percentile_sorted(&s, p);
    Summary {
        n,
        non_finite,
        mean,
        std,
        min: s.first().copied().unwrap_or(f64::NAN),
        p5: q(5.0),
        p25: q(25.0),
        p50: q(50.0),
        p75: q(75.0),
        p95: q(95.0),
        max: s.last().copied().unwrap_or(f64::NAN),
    }
}

/// Exits and metric summaries of a set of rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Group {
    /// Rows.
    pub runs: usize,
    /// Rows per exit (`completed`, `diverged`, …).
    pub exits: BTreeMap<String, usize>,
    /// Share of rows that did not complete.
    pub failure_rate: f64,
    /// Per metric, over the rows that completed.
    pub metrics: BTreeMap<String, Summary>,
}

/// One grid point's statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridPoint {
    /// Grid index.
    pub grid: u64,
    /// The swept fields' values here (as written in the rows).
    pub inputs: BTreeMap<String, String>,
    /// Its rows' statistics.
    #[serde(flatten)]
    pub stats: Group,
}

/// A campaign's statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    /// Over every row.
    pub overall: Group,
    /// Per grid point (empty without sweeps).
    pub grid: Vec<GridPoint>,
}

/// The metric columns of a rows file: everything between `faults` and `reason`.
pub fn metric_names(c: &Columns) -> Vec<String> {
    let start = c.names.iter().position(|n| n == MIDDLE[MIDDLE.len() - 1]).map_or(c.names.len(), |i| i + 1);
    c.names[start..].iter().filter(|n| n.as_str() != LAST).cloned().collect()
}

/// The input columns of a rows file: everything between `seed` and `exit`.
pub fn input_names(c: &Columns) -> Vec<String> {
    let start = c.names.iter().position(|n| n == LEAD[LEAD.len() - 1]).map_or(0, |i| i + 1);
    let end = c.names.iter().position(|n| n == MIDDLE[0]).unwrap_or(start);
    c.names[start..end].to_vec()
}

fn group(c: &Columns, rows: &[usize], metrics: &[String]) -> Group {
    let mut exits = BTreeMap::new();
    for &i in rows {
        *exits.entry(c.exit[i].map_or("unknown", Exit::as_str).to_string()).or_insert(0) += 1;
    }
    let completed: Vec<usize> =
        rows.iter().copied().filter(|&i| c.exit[i] == Some(Exit::Completed)).collect();
    let failure_rate =
        if rows.is_empty() { f64::NAN } else { 1.0 - completed.len() as f64 / rows.len() as f64 };
    let metrics = metrics
        .iter()
        .filter_map(|m| c.column(m).map(|col| (m.clone(), summarize(completed.iter().map(|&i| col[i])))))
        .collect();
    Group { runs: rows.len(), exits, failure_rate, metrics }
}

/// The statistics of the rows in `c`; `swept` names the swept input columns (their text must
/// have been kept when reading, for the grid points' labels).
pub fn stats(c: &Columns, swept: &[String]) -> Stats {
    let metrics = metric_names(c);
    let all: Vec<usize> = (0..c.len()).collect();
    let overall = group(c, &all, &metrics);
    let mut grid = Vec::new();
    if !swept.is_empty()
        && let Some(g) = c.column("grid")
    {
        let mut by: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
        for (i, v) in g.iter().enumerate() {
            if v.is_finite() {
                by.entry(*v as u64).or_default().push(i);
            }
        }
        for (k, rows) in by {
            let inputs =
                swept.iter().filter_map(|s| c.text.get(s).map(|t| (s.clone(), t[rows[0]].clone()))).collect();
            grid.push(GridPoint { grid: k, inputs, stats: group(c, &rows, &metrics) });
        }
    }
    Stats { overall, grid }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_matches_numpy() {
        // numpy: mean 5.5, std(ddof=1) 3.0276503540974917, percentile(5) 1.45, (25) 3.25,
        // (50) 5.5, (75) 7.75, (95) 9.55 for 1..=10.
        let s = summarize((1..=10).map(f64::from).chain([f64::NAN, f64::INFINITY]));
        assert_eq!((s.n, s.non_finite), (10, 2));
        assert_eq!(s.mean, 5.5);
        assert!((s.std - 3.027_650_354_097_491_7).abs() < 1e-12);
        for (got, want) in [(s.p5, 1.45), (s.p25, 3.25), (s.p50, 5.5), (s.p75, 7.75), (s.p95, 9.55)] {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert_eq!((s.min, s.max), (1.0, 10.0));
        let e = summarize([]);
        assert!(e.mean.is_nan() && e.p50.is_nan() && e.n == 0);
        assert!(summarize([2.0]).std.is_nan());
    }
}
