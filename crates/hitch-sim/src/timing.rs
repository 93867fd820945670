//! Periods as whole numbers of physics steps.

use crate::SimError;

/// How many physics steps of `dt` make `period`; an error naming `field` unless the period is a
/// positive whole multiple of `dt` (to 1e-9 relative).
pub fn steps_per_period(field: &str, period: f64, dt: f64) -> Result<u64, SimError> {
    if !(period.is_finite() && period > 0.0) {
        return Err(SimError::Rate { field: field.into(), period, dt });
    }
    let n = (period / dt).round();
    if n < 1.0 || ((n * dt) - period).abs() > 1e-9 * period.max(dt) {
        return Err(SimError::Rate { field: field.into(), period, dt });
    }
    Ok(n as u64)
}

/// True when step `k` falls on a period of `every` steps.
#[inline]
pub fn due(k: u64, every: u64) -> bool {
    k.is_multiple_of(every)
}
