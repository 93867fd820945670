//! The campaign loader on arbitrary text: `Campaign::from_toml` (against the shipped scenarios
//! that the seed corpus, the shipped campaigns, names) returns a campaign or an error, never
//! panics; when it loads, the first runs' scenarios (the draws and grid values written into the
//! base scenario by field path, then validated) are built or refused with an error, never a
//! panic.
#![no_main]

use hitch_campaign::Campaign;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

const HOVER: &str = include_str!("../../crates/hitch-validation/scenarios/hover.toml");
const HOVER_WIND: &str = include_str!("../../crates/hitch-validation/scenarios/hover_wind.toml");
const TETHER_B: &str = include_str!("../../crates/hitch-validation/scenarios/tether_case_b.toml");
const TETHER_C: &str = include_str!("../../crates/hitch-validation/scenarios/tether_case_c.toml");
const CRAZYFLIE: &str = include_str!("../../crates/hitch-validation/scenarios/circle_crazyflie.toml");

fn shipped(name: &str) -> Option<&'static str> {
    match name {
        "hover" => Some(HOVER),
        "hover_wind" => Some(HOVER_WIND),
        "tether_case_b" => Some(TETHER_B),
        "tether_case_c" => Some(TETHER_C),
        "circle_crazyflie" => Some(CRAZYFLIE),
        _ => None,
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(c) = Campaign::from_toml(text, Path::new("/nonexistent"), shipped) else { return };
    for i in 0..c.len().min(4) {
        let _ = c.scenario(i);
    }
});
