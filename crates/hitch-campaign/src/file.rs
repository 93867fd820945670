//! The campaign file's format as read from TOML (`[[perturb]]`, `[[sweep]]`, the scenario
//! reference) and the validated distributions; [`super::Campaign::new`] checks it.

use serde::{Deserialize, Serialize};
use toml::Value;

/// Where the scenario comes from.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ScenarioRef {
    /// A shipped scenario's name, or a path (relative to the campaign file).
    Named(String),
    /// The scenario itself.
    Inline(toml::Table),
}

/// `[[perturb]]`: one field drawn at random for every run. Exactly one distribution is given.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PerturbSpec {
    /// The field's path in the scenario.
    pub path: String,
    /// Uniform on `[lo, hi]`.
    pub uniform: Option<[f64; 2]>,
    /// Normal with `[mean, std]`.
    pub normal: Option<[f64; 2]>,
    /// Uniform within `value × (1 ± f)` of the scenario's value.
    pub relative: Option<f64>,
    /// `value × (1 + f·N(0, 1))`.
    pub relative_normal: Option<f64>,
}

/// `[[sweep]]`: one field set to each of a list of values. Exactly one of `values`, `range`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The field's path in the scenario.
    pub path: String,
    /// The values (numbers, or strings for a text field such as `controller.type`).
    pub values: Option<Vec<Value>>,
    /// `[start, stop, count]`: `count` evenly spaced values, both ends included.
    pub range: Option<[f64; 3]>,
}

/// A campaign file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignFile {
    /// Name (the default output folder).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The scenario.
    pub scenario: ScenarioRef,
    /// Runs per grid point (default 1).
    #[serde(default = "one")]
    pub runs: u64,
    /// Replicate `r` flies with the scenario seed `seed + r`.
    #[serde(default)]
    pub seed: u64,
    /// The metric columns of the rows; empty: every metric of run 0.
    #[serde(default)]
    pub metrics: Vec<String>,
    /// Random perturbations.
    #[serde(default)]
    pub perturb: Vec<PerturbSpec>,
    /// Grid sweeps.
    #[serde(default)]
    pub sweep: Vec<SweepSpec>,
}

fn one() -> u64 {
    1
}

/// A validated distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Uniform on `[lo, hi]`.
    Uniform(f64, f64),
    /// Normal (mean, standard deviation).
    Normal(f64, f64),
    /// Uniform within `value × (1 ± f)`.
    Relative(f64),
    /// `value × (1 + f·N(0, 1))`.
    RelativeNormal(f64),
}

impl Distribution {
    pub(super) fn relative(self) -> bool {
        matches!(self, Self::Relative(_) | Self::RelativeNormal(_))
    }

    /// The value for a standard uniform `u` and a standard normal `z`, at base value `base`.
    pub(super) fn value(self, base: f64, u: f64, z: f64) -> f64 {
        match self {
            Self::Uniform(lo, hi) => lo + (hi - lo) * u,
            Self::Normal(m, s) => m + s * z,
            Self::Relative(f) => base * (1.0 + f * (2.0 * u - 1.0)),
            Self::RelativeNormal(f) => base * (1.0 + f * z),
        }
    }
}
