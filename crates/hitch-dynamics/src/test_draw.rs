//! The tests' only randomness: a small deterministic generator.

use nalgebra::Vector3;

/// xorshift64*, in `[-1, 1)`.
pub(crate) struct Draw(pub(crate) u64);

impl Draw {
    pub(crate) fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        2.0 * (v as f64 / (1u64 << 53) as f64) - 1.0
    }

    /// A vector of three draws scaled by `s`.
    pub(crate) fn v3(&mut self, s: f64) -> Vector3<f64> {
        Vector3::new(self.next() * s, self.next() * s, self.next() * s)
    }
}
