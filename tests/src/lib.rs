//! Cross-crate integration tests of hitch live in `tests/`; benchmarks in `benches/`.
