//! The scenario loader on arbitrary text: `Scenario::from_toml` returns a scenario or an error,
//! never panics, whatever the bytes (TOML syntax, unknown fields, out-of-range values, NaN,
//! huge numbers, wrong types).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = hitch_scenario::Scenario::from_toml(text);
    }
});
