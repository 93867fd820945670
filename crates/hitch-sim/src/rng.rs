//! Seeded random streams, one per component.
//!
//! Every random draw of a run comes from a ChaCha8 generator seeded from the scenario's seed,
//! so runs are reproducible bit for bit across platforms and `rand` versions. Each component
//! draws from its own stream (ChaCha's 64-bit stream id), so runs that differ only in the
//! controller, or in one sensor, see the same gusts and the same noise everywhere else.

use rand::SeedableRng;

/// The RNG of a run component: ChaCha8.
pub type SimRng = rand_chacha::ChaCha8Rng;

/// The components that draw random numbers; each has its own stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The feedback (an estimator's IMU and aiding sensors in [`crate::feedback::Estimated`];
    /// stream 0, the generator `seed_from_u64(seed)` itself).
    Feedback,
    /// Wind gusts and other disturbances.
    Disturbances,
    /// A stateful reference source (a planner's observations).
    Reference,
    /// The estimator's initial error, when drawn from its initial covariance.
    Initial,
    /// The `i`-th auxiliary (plant-signal) sensor.
    Aux(u32),
    /// The `i`-th aiding sensor of [`crate::feedback::Aided`].
    Aiding(u32),
    /// The `i`-th probe that draws random numbers.
    Probe(u32),
}

impl Stream {
    /// The ChaCha stream id.
    pub fn id(self) -> u64 {
        match self {
            Self::Feedback => 0,
            Self::Disturbances => 1,
            Self::Reference => 2,
            Self::Initial => 3,
            Self::Aux(i) => (1 << 32) | i as u64,
            Self::Aiding(i) => (2 << 32) | i as u64,
            Self::Probe(i) => (3 << 32) | i as u64,
        }
    }

    /// The generator of this stream for `seed`.
    pub fn rng(self, seed: u64) -> SimRng {
        let mut r = SimRng::seed_from_u64(seed);
        r.set_stream(self.id());
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_distinct_and_reproducible() {
        let draw = |s: Stream| {
            let mut r = s.rng(9);
            (0..4).map(|_| r.random::<u64>()).collect::<Vec<_>>()
        };
        assert_eq!(draw(Stream::Aux(3)), draw(Stream::Aux(3)));
        assert_ne!(draw(Stream::Aux(3)), draw(Stream::Aux(4)));
        assert_ne!(draw(Stream::Feedback), draw(Stream::Disturbances));
        // The feedback stream is the plain seeded generator.
        let mut plain = SimRng::seed_from_u64(9);
        assert_eq!(draw(Stream::Feedback)[0], plain.random::<u64>());
    }
}
