//! The shipped scenario files, embedded so the `hitch` binary carries them.

/// `(name, TOML text)` of every shipped scenario (files in `crates/hitch-validation/scenarios/`).
pub const SHIPPED: &[(&str, &str)] = &[
    ("hover", include_str!("../scenarios/hover.toml")),
    ("hover_wind", include_str!("../scenarios/hover_wind.toml")),
    ("circle", include_str!("../scenarios/circle.toml")),
    ("circle_crazyflie", include_str!("../scenarios/circle_crazyflie.toml")),
    ("circle_crazyflie_rotorpy", include_str!("../scenarios/circle_crazyflie_rotorpy.toml")),
    ("figure8", include_str!("../scenarios/figure8.toml")),
    ("step_cascade", include_str!("../scenarios/step_cascade.toml")),
    ("waypoints", include_str!("../scenarios/waypoints.toml")),
    ("minsnap_waypoints", include_str!("../scenarios/minsnap_waypoints.toml")),
    ("freyja_hover_wind", include_str!("../scenarios/freyja_hover_wind.toml")),
    ("freyja_circles", include_str!("../scenarios/freyja_circles.toml")),
    ("ekf_consistency", include_str!("../scenarios/ekf_consistency.toml")),
    ("freyja_docking", include_str!("../scenarios/freyja_docking.toml")),
    ("tether_case_a", include_str!("../scenarios/tether_case_a.toml")),
    ("tether_case_b", include_str!("../scenarios/tether_case_b.toml")),
    ("tether_case_c", include_str!("../scenarios/tether_case_c.toml")),
    ("tether_case_d", include_str!("../scenarios/tether_case_d.toml")),
    ("tether_plan", include_str!("../scenarios/tether_plan.toml")),
    ("tether_ship_deck", include_str!("../scenarios/tether_ship_deck.toml")),
    ("slung_step_load", include_str!("../scenarios/slung_step_load.toml")),
    ("slung_step_quad", include_str!("../scenarios/slung_step_quad.toml")),
    ("slung_circle", include_str!("../scenarios/slung_circle.toml")),
    ("slung_eight_geometric", include_str!("../scenarios/slung_eight_geometric.toml")),
    ("slung_swing_release", include_str!("../scenarios/slung_swing_release.toml")),
    ("contact_stationary", include_str!("../scenarios/contact_stationary.toml")),
    ("contact_cart", include_str!("../scenarios/contact_cart.toml")),
];

/// The text of a shipped scenario by name.
pub fn shipped(name: &str) -> Option<&'static str> {
    SHIPPED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// `(name, TOML text)` of every shipped campaign (files in `crates/hitch-validation/campaigns/`;
/// their scenarios are shipped names).
pub const CAMPAIGNS: &[(&str, &str)] = &[
    ("crazyflie_seeds", include_str!("../campaigns/crazyflie_seeds.toml")),
    ("tether_patrol", include_str!("../campaigns/tether_patrol.toml")),
    ("tether_robustness", include_str!("../campaigns/tether_robustness.toml")),
    ("hover_mass_wind", include_str!("../campaigns/hover_mass_wind.toml")),
];

/// The text of a shipped campaign by name.
pub fn campaign(name: &str) -> Option<&'static str> {
    CAMPAIGNS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}
