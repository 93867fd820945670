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
    // A period of one step is the common case at 1 kHz control: no division.
    every == 1 || k.is_multiple_of(every)
}

/// [`due`] for steps `0, 1, 2, …` in turn, by counting down instead of dividing (the harness
/// asks three times per physics step).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ticker {
    every: u64,
    left: u64,
}

impl Ticker {
    /// A ticker due at step 0 and every `every` steps after (`every ≥ 1`).
    pub(crate) fn new(every: u64) -> Self {
        Self { every: every.max(1), left: 0 }
    }
    /// Whether the next step is due, and advance.
    #[inline]
    pub(crate) fn tick(&mut self) -> bool {
        let due = self.left == 0;
        self.left = if due { self.every - 1 } else { self.left - 1 };
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticker_counts_like_due() {
        for every in [1, 2, 7, 10, 50] {
            let mut t = Ticker::new(every);
            for k in 0..500 {
                assert_eq!(t.tick(), due(k, every), "every {every}, step {k}");
            }
        }
    }
}
