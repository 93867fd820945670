//! `[wind]` and `[[forces]]`: the disturbances of a run.

use crate::ScenarioFile;
use crate::fields::{at, check_fields, present, v3};
use hitch_core::ParamError;
use hitch_core::error::check_vec3;
use hitch_sim::SimError;
use hitch_sim::disturbance::{Disturbances, DrydenGust, ForceProfile};
use serde::{Deserialize, Serialize};

/// `[wind]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WindSpec {
    /// Steady wind (m/s), world frame.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Dryden gusts.
    pub dryden: Option<DrydenSpec>,
}

/// `[wind.dryden]`: explicit intensities and scales, or MIL-HDBK-1797 low-altitude values.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DrydenSpec {
    /// Intensities (m/s); with `length`.
    pub sigma: Option<[f64; 3]>,
    /// Scale lengths (m); with `sigma`.
    pub length: Option<[f64; 3]>,
    /// Height for the low-altitude model (m); with `wind20`.
    pub height: Option<f64>,
    /// Wind speed at 20 ft for the low-altitude model (m/s).
    pub wind20: Option<f64>,
    /// Airspeed for the time scale (m/s); default max(|steady wind|, 1).
    pub airspeed: Option<f64>,
}

/// `[[forces]]`: an external force on the centre of mass, world frame. `type` is `constant`
/// (`force`), `step` (`t0`, `force`), `pulse` (`t0`, `duration`, `force`) or `sine`
/// (`amplitude`, `frequency`, optional `phase_deg`).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    /// Kind of profile.
    #[serde(rename = "type")]
    pub kind: String,
    /// Force (N).
    pub force: Option<[f64; 3]>,
    /// Onset (s).
    pub t0: Option<f64>,
    /// Pulse duration (s).
    pub duration: Option<f64>,
    /// Sine amplitude (N).
    pub amplitude: Option<[f64; 3]>,
    /// Sine frequency (Hz).
    pub frequency: Option<f64>,
    /// Sine phase (deg).
    pub phase_deg: Option<f64>,
}

impl ForceSpec {
    fn build(&self, section: &str) -> Result<ForceProfile, SimError> {
        let set = present(&[
            ("force", self.force.is_some()),
            ("t0", self.t0.is_some()),
            ("duration", self.duration.is_some()),
            ("amplitude", self.amplitude.is_some()),
            ("frequency", self.frequency.is_some()),
            ("phase_deg", self.phase_deg.is_some()),
        ]);
        let k = self.kind.as_str();
        let f = v3(self.force.unwrap_or([0.0; 3]));
        let p = match k {
            "constant" => {
                check_fields(section, k, &set, &["force"], &[])?;
                ForceProfile::Constant { force: f }
            }
            "step" => {
                check_fields(section, k, &set, &["t0", "force"], &[])?;
                ForceProfile::Step { t0: self.t0.unwrap_or(0.0), force: f }
            }
            "pulse" => {
                check_fields(section, k, &set, &["t0", "duration", "force"], &[])?;
                ForceProfile::Pulse {
                    t0: self.t0.unwrap_or(0.0),
                    duration: self.duration.unwrap_or(0.0),
                    force: f,
                }
            }
            "sine" => {
                check_fields(section, k, &set, &["amplitude", "frequency"], &["phase_deg"])?;
                ForceProfile::Sine {
                    amplitude: v3(self.amplitude.unwrap_or([0.0; 3])),
                    frequency: self.frequency.unwrap_or(0.0),
                    phase: self.phase_deg.unwrap_or(0.0).to_radians(),
                }
            }
            other => {
                return Err(ParamError::new(
                    format!("{section}.type"),
                    format!("{other:?}"),
                    "\"constant\", \"step\", \"pulse\" or \"sine\"",
                )
                .into());
            }
        };
        p.validate().map_err(at(section))?;
        Ok(p)
    }
}

/// The disturbances of `file`: steady wind, gusts, force profiles; validated.
pub(super) fn build(file: &ScenarioFile) -> Result<Disturbances, SimError> {
    let mut disturbances = Disturbances::default();
    if let Some(w) = &file.wind {
        check_vec3("wind.velocity", &v3(w.velocity), false)?;
        disturbances.wind_w = v3(w.velocity);
        if let Some(d) = &w.dryden {
            let airspeed = d.airspeed.unwrap_or_else(|| disturbances.wind_w.norm().max(1.0));
            let g = match (d.sigma, d.length, d.height, d.wind20) {
                (Some(s), Some(len), None, None) => DrydenGust::new(v3(s), v3(len), airspeed),
                (None, None, Some(h), Some(w20)) => DrydenGust::low_altitude(h, w20, airspeed),
                _ => {
                    return Err(ParamError::new(
                        "wind.dryden",
                        "an incomplete set",
                        "either sigma + length, or height + wind20",
                    )
                    .into());
                }
            }
            .map_err(at("wind.dryden"))?;
            disturbances.gust = Some(g);
        }
    }
    for (i, f) in file.forces.iter().enumerate() {
        disturbances.forces.push(f.build(&format!("forces[{i}]"))?);
    }
    Ok(disturbances)
}
