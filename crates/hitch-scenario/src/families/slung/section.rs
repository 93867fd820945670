//! The `[slung]` section as the file has it: its fields, the load reference's table, the
//! gain tables; see the parent module.

use super::LoadMarkers;
use crate::fields::{at, check_fields, present, v3};
use hitch_control::backstepping::BacksteppingGains;
use hitch_control::hierarchical::{LoadHierarchicalGains, QuadHierarchicalGains};
use hitch_control::load_backstepping::LoadGains;
use hitch_control::load_geometric::LoadGeometricGains;
use hitch_core::error::{check_finite, check_positive, check_vec3};
use hitch_core::slung::LoadReference;
use hitch_core::{ParamError, Trajectory};
use hitch_sim::SimError;
use hitch_trajectory::Hover;
use hitch_trajectory::load::{AsLoad, LoadCircle, LoadFigureEight, LoadStep};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// `[slung]`; see the module docs.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SlungSpec {
    /// Load mass `m_L` (kg).
    pub load_mass: f64,
    /// Cable length `l` (m).
    pub cable_length: f64,
    /// Slack/taut switching (default true); false keeps the cable taut whatever the tension.
    #[serde(default = "yes")]
    pub hybrid: bool,
    /// `"markers"` (default) or `"truth"`: how the load controllers see the load.
    #[serde(default = "markers")]
    pub load_feedback: String,
    /// The markers' noise.
    #[serde(default)]
    pub markers: LoadMarkers,
    /// The markers' period (s), a whole multiple of the physics step; default the control period.
    #[serde(default)]
    pub markers_period: Option<f64>,
    /// The cable's initial tilt from the downward vertical, `[angle, azimuth]` (deg).
    #[serde(default)]
    pub initial_swing_deg: Option<[f64; 2]>,
    /// The load's initial position (m); exclusive with `initial_swing_deg`.
    #[serde(default)]
    pub initial_load_position: Option<[f64; 3]>,
    /// The controller's gains by name (see the module docs).
    #[serde(default)]
    pub gains: toml::Table,
    /// The load's trajectory.
    pub reference: LoadReferenceSpec,
    /// Scoring.
    #[serde(default)]
    pub score: SlungScoreSpec,
}

fn yes() -> bool {
    true
}

fn markers() -> String {
    "markers".into()
}

/// `[slung.reference]`: a flat table whose `type` decides the fields (see the module docs).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LoadReferenceSpec {
    /// `"hover"`, `"step"`, `"circle"` or `"figure_eight"`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Hover position (m).
    pub position: Option<[f64; 3]>,
    /// Step start (m).
    pub from: Option<[f64; 3]>,
    /// Step end (m).
    pub to: Option<[f64; 3]>,
    /// Step onset (s).
    pub t0: Option<f64>,
    /// Step duration (s).
    pub duration: Option<f64>,
    /// Circle or figure-eight centre (m).
    pub center: Option<[f64; 3]>,
    /// Circle radius (m).
    pub radius: Option<f64>,
    /// Circle speed (m/s).
    pub speed: Option<f64>,
    /// Figure-eight period (s).
    pub period: Option<f64>,
    /// Ramp-in (s).
    pub ramp: Option<f64>,
    /// Figure-eight half-length along x (m).
    pub a: Option<f64>,
    /// Figure-eight width along y (m).
    pub b: Option<f64>,
    /// Figure-eight vertical excursion (m).
    pub h: Option<f64>,
    /// Vehicle heading (deg).
    pub yaw_deg: Option<f64>,
}

/// `[slung.score]`.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlungScoreSpec {
    /// The swing and the load error are scored from this time on (s).
    pub from: f64,
    /// The band of `swing_settling_time_s` (deg).
    pub swing_band_deg: f64,
}

impl Default for SlungScoreSpec {
    fn default() -> Self {
        Self { from: 1.0, swing_band_deg: 2.0 }
    }
}

/// A load trajectory of a scenario file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyLoadTrajectory {
    /// Hold the load still.
    Hover(AsLoad<Hover>),
    /// [`LoadStep`].
    Step(LoadStep),
    /// [`LoadCircle`].
    Circle(LoadCircle),
    /// [`LoadFigureEight`].
    FigureEight(LoadFigureEight),
}

impl Trajectory for AnyLoadTrajectory {
    type Output = LoadReference;
    #[inline]
    fn eval(&self, t: f64) -> LoadReference {
        match self {
            Self::Hover(r) => r.eval(t),
            Self::Step(r) => r.eval(t),
            Self::Circle(r) => r.eval(t),
            Self::FigureEight(r) => r.eval(t),
        }
    }
    fn duration(&self) -> f64 {
        match self {
            Self::Hover(r) => r.duration(),
            Self::Step(r) => r.duration(),
            Self::Circle(r) => r.duration(),
            Self::FigureEight(r) => r.duration(),
        }
    }
}

impl LoadReferenceSpec {
    /// Build and validate.
    pub fn build(&self) -> Result<AnyLoadTrajectory, SimError> {
        const S: &str = "slung.reference";
        let set = present(&[
            ("position", self.position.is_some()),
            ("from", self.from.is_some()),
            ("to", self.to.is_some()),
            ("t0", self.t0.is_some()),
            ("duration", self.duration.is_some()),
            ("center", self.center.is_some()),
            ("radius", self.radius.is_some()),
            ("speed", self.speed.is_some()),
            ("period", self.period.is_some()),
            ("ramp", self.ramp.is_some()),
            ("a", self.a.is_some()),
            ("b", self.b.is_some()),
            ("h", self.h.is_some()),
            ("yaw_deg", self.yaw_deg.is_some()),
        ]);
        let k = self.kind.as_str();
        let yaw = self.yaw_deg.unwrap_or(0.0);
        check_finite("slung.reference.yaw_deg", yaw)?;
        let yaw = yaw.to_radians();
        let z = [0.0; 3];
        Ok(match k {
            "hover" => {
                check_fields(S, k, &set, &["position"], &["yaw_deg"])?;
                let p = v3(self.position.unwrap_or(z));
                check_vec3("position", &p, false).map_err(at(S))?;
                AnyLoadTrajectory::Hover(AsLoad(Hover { p, yaw }))
            }
            "step" => {
                check_fields(S, k, &set, &["from", "to", "duration"], &["t0", "yaw_deg"])?;
                let s = LoadStep {
                    from: v3(self.from.unwrap_or(z)),
                    to: v3(self.to.unwrap_or(z)),
                    t0: self.t0.unwrap_or(0.0),
                    duration: self.duration.unwrap_or(0.0),
                    yaw,
                };
                s.validate().map_err(at(S))?;
                AnyLoadTrajectory::Step(s)
            }
            "circle" => {
                check_fields(S, k, &set, &["center", "radius", "speed"], &["ramp", "yaw_deg"])?;
                let c = LoadCircle {
                    center: v3(self.center.unwrap_or(z)),
                    radius: self.radius.unwrap_or(0.0),
                    speed: self.speed.unwrap_or(0.0),
                    ramp: self.ramp.unwrap_or(0.0),
                    yaw,
                };
                c.validate().map_err(at(S))?;
                AnyLoadTrajectory::Circle(c)
            }
            "figure_eight" => {
                check_fields(S, k, &set, &["center", "a", "b", "period"], &["h", "ramp", "yaw_deg"])?;
                let e = LoadFigureEight {
                    center: v3(self.center.unwrap_or(z)),
                    a: self.a.unwrap_or(0.0),
                    b: self.b.unwrap_or(0.0),
                    h: self.h.unwrap_or(0.0),
                    period: self.period.unwrap_or(0.0),
                    ramp: self.ramp.unwrap_or(0.0),
                    yaw,
                };
                e.validate().map_err(at(S))?;
                AnyLoadTrajectory::FigureEight(e)
            }
            other => {
                return Err(ParamError::new(
                    "slung.reference.type",
                    format!("{other:?}"),
                    "\"hover\", \"step\", \"circle\" or \"figure_eight\"",
                )
                .into());
            }
        })
    }
}

/// The gains of one slung controller as a file gives them: the defaults, then the file's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SlungGains {
    /// `load_backstepping`, with the rate loop's gains.
    LoadBackstepping(LoadGains, Vector3<f64>),
    /// `load_hierarchical`, with the rate loop's gains.
    LoadHierarchical(LoadHierarchicalGains, Vector3<f64>),
    /// `load_geometric`, with the feedforward switch.
    LoadGeometric(LoadGeometricGains, bool),
    /// `quad_backstepping`, with the rate loop's gains.
    QuadBackstepping(BacksteppingGains, Vector3<f64>),
    /// `quad_hierarchical`, with the rate loop's gains.
    QuadHierarchical(QuadHierarchicalGains, Vector3<f64>),
    /// `se3`: its gains are `[controller]`'s.
    Se3,
}

/// The rate loop's default gains under the slung controllers that command body rates (1/s):
/// roll and pitch at 20, yaw at 10, under the 1/τ = 67 s⁻¹ of 15 ms motors.
pub const SLUNG_RATE_GAIN: [f64; 3] = [20.0, 20.0, 10.0];

/// The scalar and 3-vector fields a gain table may set, for one controller.
pub(super) struct GainTable<'a> {
    pub(super) table: &'a toml::Table,
    pub(super) kind: &'a str,
    pub(super) valid: &'a [&'a str],
}

impl GainTable<'_> {
    pub(super) fn check_names(&self) -> Result<(), SimError> {
        for key in self.table.keys() {
            if !self.valid.contains(&key.as_str()) {
                return Err(ParamError::new(
                    format!("slung.gains.{key}"),
                    "given",
                    format!("one of {:?} (the gains of controller.type {:?})", self.valid, self.kind),
                )
                .into());
            }
        }
        Ok(())
    }

    pub(super) fn number(v: &toml::Value) -> Option<f64> {
        match v {
            toml::Value::Float(x) => Some(*x),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// A positive scalar gain, or `default`.
    pub(super) fn scalar(&self, name: &str, default: f64) -> Result<f64, SimError> {
        let field = format!("slung.gains.{name}");
        let Some(v) = self.table.get(name) else { return Ok(default) };
        let x = Self::number(v)
            .ok_or_else(|| SimError::from(ParamError::new(&field, v.to_string(), "a number")))?;
        check_positive(&field, x)?;
        Ok(x)
    }

    /// A gain per axis (three positive numbers, or one for all three), or `default`.
    pub(super) fn vector(&self, name: &str, default: Vector3<f64>) -> Result<Vector3<f64>, SimError> {
        let field = format!("slung.gains.{name}");
        let Some(v) = self.table.get(name) else { return Ok(default) };
        let bad = || SimError::from(ParamError::new(&field, v.to_string(), "a number or three numbers"));
        let k = match v {
            toml::Value::Array(a) if a.len() == 3 => {
                let c: Option<Vec<f64>> = a.iter().map(Self::number).collect();
                let c = c.ok_or_else(bad)?;
                Vector3::new(c[0], c[1], c[2])
            }
            other => Vector3::repeat(Self::number(other).ok_or_else(bad)?),
        };
        check_vec3(&field, &k, true)?;
        Ok(k)
    }

    pub(super) fn flag(&self, name: &str, default: bool) -> Result<bool, SimError> {
        match self.table.get(name) {
            None => Ok(default),
            Some(toml::Value::Boolean(b)) => Ok(*b),
            Some(v) => {
                Err(ParamError::new(format!("slung.gains.{name}"), v.to_string(), "true or false").into())
            }
        }
    }
}
