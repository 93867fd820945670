//! Tracking metrics: RMS / max / percentile position error, settling time, overshoot.

use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeMap;

/// One error's samples as a running sum of squares, count and largest magnitude: the same sums,
/// in the same order, as [`ErrorSeries::rms_after`] and [`ErrorSeries::max_after`] give over the
/// stored series, without storing it (a probe that scores a long run keeps 24 bytes, not a
/// series).
#[derive(Debug, Clone, Copy)]
pub struct RunningError {
    sum_sq: f64,
    n: usize,
    max: f64,
}

impl Default for RunningError {
    fn default() -> Self {
        Self { sum_sq: 0.0, n: 0, max: f64::NAN }
    }
}

impl RunningError {
    /// Add the error `e`.
    #[inline]
    pub fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.n += 1;
        self.max = self.max.max(e.abs());
    }

    /// Root mean square of the errors added; NaN without any.
    pub fn rms(&self) -> f64 {
        if self.n == 0 { f64::NAN } else { (self.sum_sq / self.n as f64).sqrt() }
    }

    /// Largest magnitude added; NaN without any.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// How many errors were added.
    pub fn count(&self) -> usize {
        self.n
    }
}

/// A time series of one error (norm or component) with its summary statistics.
#[derive(Debug, Clone, Default)]
pub struct ErrorSeries {
    t: Vec<f64>,
    err: Vec<f64>,
}

impl ErrorSeries {
    /// Empty, with room for `n` samples: a run that knows how many it will record allocates
    /// once (no regrowth, no copies).
    pub fn with_capacity(n: usize) -> Self {
        Self { t: Vec::with_capacity(n), err: Vec::with_capacity(n) }
    }

    /// Make room for `additional` more samples.
    pub fn reserve(&mut self, additional: usize) {
        self.t.reserve(additional);
        self.err.reserve(additional);
    }

    /// Append the error `e` at time `t` (times increasing).
    pub fn push(&mut self, t: f64, e: f64) {
        self.t.push(t);
        self.err.push(e);
    }

    /// Recorded times (s).
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// Recorded errors.
    pub fn values(&self) -> &[f64] {
        &self.err
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// RMS of the error over samples with `t >= t_from`; NaN without samples.
    pub fn rms_after(&self, t_from: f64) -> f64 {
        let (mut s, mut n) = (0.0, 0usize);
        for (t, e) in self.t.iter().zip(&self.err) {
            if *t >= t_from - 1e-12 {
                s += e * e;
                n += 1;
            }
        }
        if n == 0 { f64::NAN } else { (s / n as f64).sqrt() }
    }

    /// Largest absolute error over samples with `t >= t_from`; NaN without samples.
    pub fn max_after(&self, t_from: f64) -> f64 {
        self.t
            .iter()
            .zip(&self.err)
            .filter(|(t, _)| **t >= t_from - 1e-12)
            .map(|(_, e)| e.abs())
            .fold(f64::NAN, f64::max)
    }

    /// The `q`-th percentile (0–100, nearest rank) of the absolute error.
    pub fn percentile(&self, q: f64) -> f64 {
        let mut abs: Vec<f64> = self.err.iter().map(|e| e.abs()).collect();
        percentile_in(&mut abs, q)
    }

    /// First time after which the absolute error stays below `band` (s); `None` if it never
    /// settles.
    pub fn settling_time(&self, band: f64) -> Option<f64> {
        let last_out = self.err.iter().rposition(|e| e.abs() > band);
        match last_out {
            None => self.t.first().copied(),
            Some(i) if i + 1 < self.t.len() => Some(self.t[i + 1]),
            Some(_) => None,
        }
    }
}

/// Position-error samples of a run, recorded at the control rate, with the flown positions; the
/// largest speed and acceleration are kept as the samples come (the velocities themselves are
/// not stored: 40 bytes a sample instead of 64).
#[derive(Debug, Clone, Default)]
pub struct TrackingRecorder {
    err: ErrorSeries,
    p: Vec<Vector3<f64>>,
    /// The last sample's time and velocity.
    last_v: Option<(f64, Vector3<f64>)>,
    max_speed: f64,
    max_accel: f64,
}

impl TrackingRecorder {
    /// Empty, with room for `n` samples (a run allocates once).
    pub fn with_capacity(n: usize) -> Self {
        Self { err: ErrorSeries::with_capacity(n), p: Vec::with_capacity(n), ..Self::default() }
    }

    /// Record one sample: time, true position, reference position, true velocity.
    pub fn record(&mut self, t: f64, p: &Vector3<f64>, p_ref: &Vector3<f64>, v: &Vector3<f64>) {
        self.err.push(t, (p - p_ref).norm());
        self.p.push(*p);
        self.max_speed = self.max_speed.max(v.norm());
        if let Some((t0, v0)) = self.last_v {
            self.max_accel = self.max_accel.max((v - v0).norm() / (t - t0));
        }
        self.last_v = Some((t, *v));
    }

    /// The position-error norm series (m).
    pub fn errors(&self) -> &ErrorSeries {
        &self.err
    }

    /// Recorded times (s).
    pub fn times(&self) -> &[f64] {
        self.err.times()
    }

    /// Recorded true positions (m).
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.p
    }

    /// Time after `t_from` from which the distance to `target` stays below `band` (s, measured
    /// from `t_from`); `None` if it never settles.
    pub fn settling_time_to(&self, target: &Vector3<f64>, t_from: f64, band: f64) -> Option<f64> {
        let t = self.err.times();
        let idx: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= t_from - 1e-12).collect();
        let last_out = idx.iter().rposition(|&i| (self.p[i] - target).norm() > band);
        match last_out {
            None => idx.first().map(|&i| t[i] - t_from),
            Some(j) if j + 1 < idx.len() => Some(t[idx[j + 1]] - t_from),
            Some(_) => None,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.err.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.err.is_empty()
    }

    /// RMS of the error over samples with `t >= t_from` (m); NaN without samples.
    pub fn rms_after(&self, t_from: f64) -> f64 {
        self.err.rms_after(t_from)
    }

    /// Largest error over samples with `t >= t_from` (m).
    pub fn max_after(&self, t_from: f64) -> f64 {
        self.err.max_after(t_from)
    }

    /// The `q`-th percentile (0–100, nearest rank) of the error (m).
    pub fn percentile(&self, q: f64) -> f64 {
        self.err.percentile(q)
    }

    /// First time after which the error stays below `band` (s); `None` if it never settles.
    pub fn settling_time(&self, band: f64) -> Option<f64> {
        self.err.settling_time(band)
    }

    /// Largest speed (m/s).
    pub fn max_speed(&self) -> f64 {
        self.max_speed
    }

    /// Largest acceleration (m/s²), from differences of consecutive velocity samples.
    pub fn max_accel(&self) -> f64 {
        self.max_accel
    }

    /// The standard metric set every case reports: `rms_pos_err_m`, `rms_pos_err_after_2s_m`,
    /// `max_pos_err_m`, `max_pos_err_after_2s_m`, `p95_pos_err_m`, `settling_time_5cm_s`
    /// (NaN if it never settles), `max_speed_mps`, `max_accel_mps2` (flown, from velocity
    /// differences at the control rate).
    pub fn summary(&self) -> Metrics {
        let mut m = Metrics::new();
        m.insert("rms_pos_err_m", self.rms_after(f64::NEG_INFINITY));
        m.insert("rms_pos_err_after_2s_m", self.rms_after(2.0));
        m.insert("max_pos_err_m", self.max_after(f64::NEG_INFINITY));
        m.insert("max_pos_err_after_2s_m", self.max_after(2.0));
        m.insert("p95_pos_err_m", self.percentile(95.0));
        m.insert("settling_time_5cm_s", self.settling_time(0.05).unwrap_or(f64::NAN));
        m.insert("max_speed_mps", self.max_speed());
        m.insert("max_accel_mps2", self.max_accel());
        m
    }
}

/// Nearest-rank percentile of `v` (`q` in 0–100); NaN when empty.
pub fn percentile(v: &[f64], q: f64) -> f64 {
    percentile_in(&mut v.to_vec(), q)
}

/// [`percentile`] of `s`, reordering it.
fn percentile_in(s: &mut [f64], q: f64) -> f64 {
    if s.is_empty() {
        return f64::NAN;
    }
    let rank = ((q / 100.0) * s.len() as f64).ceil().max(1.0) as usize;
    // The rank-th smallest: a selection, not a sort (the same element, in linear time).
    *s.select_nth_unstable_by(rank.min(s.len()) - 1, |a, b| a.total_cmp(b)).1
}

/// Overshoot of a step from `from` to `to` (fraction of the step length): the largest excursion
/// of `p` beyond `to`, measured along the step direction.
pub fn step_overshoot(positions: &[Vector3<f64>], from: &Vector3<f64>, to: &Vector3<f64>) -> f64 {
    let d = to - from;
    let len = d.norm();
    if len == 0.0 {
        return 0.0;
    }
    let u = d / len;
    positions.iter().map(|p| (p - to).dot(&u)).fold(0.0, f64::max) / len
}

/// Named scalar metrics of a run, in a stable (sorted) order.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Metrics(pub BTreeMap<String, f64>);

impl Metrics {
    /// Empty.
    pub fn new() -> Self {
        Self(BTreeMap::new())
    }
    /// Set `name` to `value`.
    pub fn insert(&mut self, name: &str, value: f64) {
        self.0.insert(name.to_string(), value);
    }
    /// Value of `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.get(name).copied()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn running_sums_are_a_stored_series_statistics_bit_for_bit() {
        // Errors of mixed sign and scale, scored from t = 1 s on (a sample 1e-13 s before it
        // counts, as in `ErrorSeries::rms_after`).
        let (mut series, mut running) = (ErrorSeries::default(), RunningError::default());
        let t0 = 1.0;
        assert!(running.rms().is_nan() && running.max().is_nan());
        for k in 0..500 {
            let t = if k == 100 { t0 - 1e-13 } else { k as f64 * 0.01 };
            let e = ((k * 7919) % 1013) as f64 * 1e-3 - 0.5;
            series.push(t, e);
            if t >= t0 - 1e-12 {
                running.add(e);
            }
        }
        assert_eq!(running.count(), 400);
        assert_eq!(running.rms().to_bits(), series.rms_after(t0).to_bits());
        assert_eq!(running.max().to_bits(), series.max_after(t0).to_bits());
    }

    use super::*;

    #[test]
    fn rms_max_percentile_settling_on_known_data() {
        let mut r = TrackingRecorder::default();
        // Error 1.0 for t < 2, then 0.01.
        for k in 0..400 {
            let t = k as f64 * 0.01;
            let e = if t < 2.0 { 1.0 } else { 0.01 };
            r.record(t, &Vector3::new(e, 0.0, 0.0), &Vector3::zeros(), &Vector3::new(0.0, 3.0, 4.0));
        }
        assert!((r.rms_after(2.0) - 0.01).abs() < 1e-12);
        assert!((r.rms_after(f64::NEG_INFINITY) - (0.5f64 * 1.0 + 0.5 * 1e-4).sqrt()).abs() < 1e-12);
        assert_eq!(r.max_after(f64::NEG_INFINITY), 1.0);
        assert_eq!(r.settling_time(0.05), Some(2.0));
        assert_eq!(r.max_speed(), 5.0);
        assert_eq!(percentile(&[1.0, 2.0, 3.0, 4.0], 50.0), 2.0);
        // The selection is the sorted array's nearest-rank element, ties and signs included.
        let v: Vec<f64> = (0..1001).map(|i| (((i * 7919) % 1009) as f64 - 500.0).round() * 0.5).collect();
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        for q in [0.0, 0.1, 5.0, 50.0, 95.0, 99.9, 100.0] {
            let rank = ((q / 100.0) * v.len() as f64).ceil().max(1.0) as usize;
            assert_eq!(percentile(&v, q).to_bits(), sorted[rank - 1].to_bits(), "q = {q}");
        }
        assert_eq!(percentile(&[1.0, 2.0, 3.0, 4.0], 100.0), 4.0);
    }

    #[test]
    fn speed_and_acceleration_maxima_as_the_samples_come() {
        // v = (2 t², 0, 0) sampled every 0.1 s: the largest difference quotient is the last one,
        // 2 (t_k + t_{k−1}) = 2 · 1.9 = 3.8 m/s², the largest speed 2 · 1² = 2 m/s.
        let mut r = TrackingRecorder::with_capacity(11);
        for k in 0..=10 {
            let t = k as f64 * 0.1;
            r.record(t, &Vector3::zeros(), &Vector3::zeros(), &Vector3::new(2.0 * t * t, 0.0, 0.0));
        }
        assert!((r.max_speed() - 2.0).abs() < 1e-12);
        assert!((r.max_accel() - 3.8).abs() < 1e-9, "{}", r.max_accel());
        assert_eq!(r.len(), 11);
        // One sample has no acceleration.
        let mut one = TrackingRecorder::default();
        one.record(0.0, &Vector3::zeros(), &Vector3::zeros(), &Vector3::new(0.0, 0.0, -1.0));
        assert_eq!((one.max_speed(), one.max_accel()), (1.0, 0.0));
    }

    #[test]
    fn settling_to_a_target() {
        let mut r = TrackingRecorder::default();
        for k in 0..100 {
            let t = k as f64 * 0.1;
            // Exponential approach from 0 to 1 with a 1 s time constant, starting at t = 2.
            let x = if t < 2.0 { 0.0 } else { 1.0 - (-(t - 2.0)).exp() };
            r.record(t, &Vector3::new(x, 0.0, 0.0), &Vector3::zeros(), &Vector3::zeros());
        }
        // |1 − x| = e^−(t−2) < 0.05 once t − 2 > ln 20 = 2.996 s: the last sample outside the
        // band is at t − 2 = 2.9 (e^−2.9 = 0.055), so it settles at the next one, 3.0 s.
        let ts = r.settling_time_to(&Vector3::new(1.0, 0.0, 0.0), 2.0, 0.05).unwrap();
        assert!((ts - 3.0).abs() < 1e-9, "{ts}");
    }

    #[test]
    fn overshoot_along_step() {
        let to = Vector3::new(1.0, 0.0, 0.0);
        let ps = [Vector3::zeros(), Vector3::new(1.1, 0.5, 0.0), to];
        assert!((step_overshoot(&ps, &Vector3::zeros(), &to) - 0.1).abs() < 1e-12);
    }
}
