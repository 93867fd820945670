//! The registry of plant families: what the scenario loader, `hitch run`, `hitch list`,
//! campaigns and the validation suite (for the families' own cases) read to know which plants
//! exist, which controllers fit them and how to build a run; the controller × plant matrix
//! reads it too ([`Family::matrix`]: a family that gives a matrix scenario is flown by every
//! generic stack).
//!
//! A **family** ([`Family`]) is one value: a `plant.kind` id, the TOML section it reads (its
//! own serde struct, strict about unknown fields), the signals its plant provides, the
//! controllers of its own, and how it turns its section into a [`Setup`] that builds runs.
//! Registration is explicit, the way Bevy plugins build into an `App` and Gymnasium registers
//! ids for `make`: [`Registry::standard`] registers hitch's multirotor, tether, slung-load and
//! contact-tool families with exactly the calls a user's crate makes, and
//! `Registry::standard().with(MyFamily)` adds one. There is no global state: a registry is a
//! value handed to the loader, the CLI ([`Registry`] is what `hitch_cli::main_with` takes) and
//! the campaign runner.
//!
//! **Two-phase load** ([`Registry::load`]): the loader parses the file once (keeping spans for
//! line and column in errors), reads `plant.kind`, looks the family up, takes the family's
//! section out and reads the rest as the common sections ([`crate::ScenarioFile`], which
//! refuses any field it does not know, so a field nobody consumed is an error that names it);
//! the family then reads its own section ([`Section::parse`]). Type erasure happens once, when
//! the family's [`Setup`] builds a run: the run itself ([`crate::PreparedRun`]) is a fully
//! monomorphized simulation, so campaigns lose no speed to the registry.
//!
//! **Fit comes from signals.** The generic controller stacks ([`crate::stacks::GENERIC`]) need
//! nothing but the vehicle's state, which every plant provides, so every family offers them:
//! from a scenario file they fly the tether and the contact plants as well as the multirotor.
//! A family's own controllers name the signals they need ([`ControllerInfo::needs`]); a
//! controller a plant cannot fly is refused with the signals it lacks and the list of the
//! controllers that fit. A family may wire a generic controller its own way by listing it
//! among its own (the slung load's `se3` follows the load's reference raised by the cable).

pub use crate::stacks::ControllerInfo;
use crate::{AnyReference, PreparedRun, RunOptions, Scenario, ScenarioFile};
use hitch_core::RigidBodyState;
use hitch_dynamics::MultirotorParams;
use hitch_sim::SimError;
use nalgebra::Vector3;
use serde::de::DeserializeOwned;
use std::any::Any;
use std::fmt;
use std::sync::Arc;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// A plant family: a plant kind with its section, signals, controllers and setup.
///
/// ```
/// use hitch_scenario::registry::Registry;
/// let r = Registry::standard();
/// let kinds: Vec<&str> = r.families().map(|f| f.kind()).collect();
/// assert_eq!(kinds, ["multirotor", "tether", "slung", "contact", "cooperative"]);
/// // Every generic controller fits the tether plant: it needs nothing but the vehicle's state.
/// assert!(r.fitting("tether").unwrap().iter().any(|c| c.name == "cascade"));
/// ```
pub trait Family: Send + Sync + std::panic::RefUnwindSafe + std::panic::UnwindSafe + 'static {
    /// The `plant.kind` id.
    fn kind(&self) -> &'static str;
    /// One line for `hitch list`.
    fn summary(&self) -> &'static str;
    /// The TOML section the family reads (`[tether]`), if any; by default the one named like
    /// its kind.
    fn section(&self) -> Option<&'static str> {
        Some(self.kind())
    }
    /// The signals the plant provides to controllers, by name (the names of its
    /// [`hitch_core::Signal`]s).
    fn signals(&self) -> &'static [&'static str] {
        &[]
    }
    /// The family's own controllers: those that need its signals, and generic ones it wires its
    /// own way (listed under the generic name).
    fn controllers(&self) -> Vec<ControllerInfo> {
        Vec::new()
    }
    /// The controller a file without `controller.type` flies.
    fn default_controller(&self) -> &'static str {
        "se3"
    }
    /// The integrators (`rates.integrator`) its state can take.
    fn integrators(&self) -> &'static [&'static str] {
        &["rk4"]
    }
    /// Read the family's section (`section` is empty when the file has none) against the common
    /// sections; the setup builds the runs.
    fn load(&self, cx: &LoadContext<'_>, section: Section<'_>) -> Result<Box<dyn Setup>, SimError>;
    /// Scenario files the family ships, `(name, TOML text)`: `hitch run <name>` finds them.
    fn scenarios(&self) -> Vec<(&'static str, &'static str)> {
        Vec::new()
    }
    /// Campaign files the family ships, `(name, TOML text)`; their scenarios are shipped names.
    fn campaigns(&self) -> Vec<(&'static str, &'static str)> {
        Vec::new()
    }
    /// Validation cases of the family: a shipped scenario and criteria on its metrics
    /// (`hitch validate` runs them beside the suite).
    fn cases(&self) -> Vec<CaseSpec> {
        Vec::new()
    }
    /// How the family enters the controller × plant matrix (hitch-validation's
    /// `matrix.<controller>.<kind>`: every generic stack flies its plant), or `None` to stay out.
    fn matrix(&self) -> Option<MatrixSpec> {
        None
    }
}

/// A family's entry in the controller × plant matrix: the scenario each generic stack flies
/// and the pairings expected to fail.
///
/// The matrix reads `scenario` with the family's registry and sets, per run, `controller.type`
/// (each generic stack the plant fits), `[reference]` (a hover at the start, or a 1 m smooth
/// step along +x), `duration` and the logging; everything else is the file's. The plant should
/// start at rest, and the controller's model should be the bare vehicle's, so that the
/// attachment is a disturbance the controller does not model. The matrix predicts each
/// controller's steady offset from [`Setup::rest_force`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MatrixSpec {
    /// The scenario's TOML text.
    pub scenario: &'static str,
    /// `(controller, why)`: generic stacks expected to lose stability on this plant, and the
    /// reason (the matrix marks their criteria as known deviations and also flies them on
    /// rotors with thrust to spare: `vehicle.rotor_speed_max = 900` rad/s, thrust-to-weight 3.3
    /// on the generic 1 kg quadrotor).
    pub saturating: Vec<(&'static str, &'static str)>,
}

/// A validation case a family declares: run one of its shipped scenarios and check its metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSpec {
    /// Case id (`bungee.hover_stretch`).
    pub id: String,
    /// One line on what it shows.
    pub title: String,
    /// The shipped scenario it runs ([`Family::scenarios`]).
    pub scenario: &'static str,
    /// `(metric, bound, source)`: each criterion with where its number comes from.
    pub criteria: Vec<(String, Bound, String)>,
}

/// A bound on a metric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// `metric <= value`.
    AtMost(f64),
    /// `metric >= value`.
    AtLeast(f64),
}

/// What a family's loader sees of the common sections, already validated.
#[derive(Debug)]
pub struct LoadContext<'a> {
    /// The common sections as parsed.
    pub file: &'a ScenarioFile,
    /// The vehicle's parameters (`[vehicle]`).
    pub params: &'a MultirotorParams,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// `controller.type`, resolved to the family's default when the file has none.
    pub controller: &'a str,
    /// Whether `controller` is one of the family's own (else a generic stack).
    pub own_controller: bool,
}

/// A loaded family section: builds runs.
pub trait Setup:
    AsAny + Send + Sync + std::panic::RefUnwindSafe + std::panic::UnwindSafe + fmt::Debug
{
    /// The section as loaded with every default written out (what a campaign varies), or
    /// `None` for a family without a section.
    fn section(&self) -> Option<toml::Value>;
    /// Where the vehicle starts, when the family sets it (then `[initial]` does not apply);
    /// `None`: from `[initial]` and the reference.
    fn start(&self) -> Option<RigidBodyState> {
        None
    }
    /// The vehicle reference a run draws when the controller follows a reference of the
    /// family's own (then `[reference]` must be absent), with what it follows (`"[tether.reference]"`,
    /// for the error); `None` when the controller follows `[reference]` (when that is absent
    /// too, the vehicle holds its start).
    fn own_reference(&self) -> Option<(AnyReference, String)> {
        None
    }
    /// Build the run `opts` describes.
    fn prepare(&self, scenario: &Scenario, opts: RunOptions) -> Result<Box<dyn PreparedRun>, SimError>;
    /// Whether runs fly side by side in lanes ([`crate::PreparedRun::run_beside`]).
    fn batches(&self) -> bool {
        false
    }
    /// The steady force (N, world frame) the attachment applies to the vehicle held at rest at
    /// `p`, everything else at rest too: what a controller without an integrator holds with a
    /// position offset (the controller × plant matrix predicts that offset from it). `None`
    /// when the family does not know it; the matrix then checks stability alone.
    fn rest_force(&self, scenario: &Scenario, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        let _ = (scenario, p);
        None
    }
}

/// A value as [`Any`] (for [`Scenario::setup`]); every `'static` type is one.
pub trait AsAny: Any {
    /// `self` as [`Any`].
    fn as_any(&self) -> &dyn Any;
}

impl<T: Any> AsAny for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// A family's section of a scenario file, read into the family's own type by [`Section::parse`].
pub struct Section<'a> {
    name: &'a str,
    inner: SectionInner<'a>,
}

enum SectionInner<'a> {
    Absent,
    /// From text, with spans for errors.
    Text {
        value: Spanned<DeValue<'a>>,
        text: &'a str,
    },
    /// From a value (a campaign's varied file).
    Value(toml::Value),
}

impl<'a> Section<'a> {
    /// No section in the file.
    pub fn absent(name: &'a str) -> Self {
        Self { name, inner: SectionInner::Absent }
    }

    /// A section given as a value.
    pub fn from_value(name: &'a str, value: toml::Value) -> Self {
        Self { name, inner: SectionInner::Value(value) }
    }

    /// The section's name (`tether`).
    pub fn name(&self) -> &str {
        self.name
    }

    /// Whether the file has the section.
    pub fn is_present(&self) -> bool {
        !matches!(self.inner, SectionInner::Absent)
    }

    /// Read the section into `T`; an error naming the section when the file has none.
    pub fn require<T: DeserializeOwned>(&self, kind: &str) -> Result<T, SimError> {
        self.parse()?.ok_or_else(|| {
            hitch_core::ParamError::new(
                self.name,
                "missing",
                format!("a [{}] section (plant.kind = {kind:?})", self.name),
            )
            .into()
        })
    }

    /// Read the section into `T` (`None` when absent). Errors name the section and the field,
    /// with line and column when read from text; an unknown field is an error when `T` denies
    /// unknown fields, as every shipped section does.
    pub fn parse<T: DeserializeOwned>(&self) -> Result<Option<T>, SimError> {
        let err = |m: String| SimError::Scenario(format!("[{}]: {m}", self.name));
        match &self.inner {
            SectionInner::Absent => Ok(None),
            SectionInner::Value(v) => T::deserialize(v.clone()).map(Some).map_err(|e| err(e.to_string())),
            SectionInner::Text { value, text } => {
                let span = value.span();
                let table = match value.get_ref() {
                    DeValue::Table(t) => t.clone(),
                    _ => return Err(err("a table, `[section]`".into())),
                };
                let de = toml::de::Deserializer::from(Spanned::new(span, table));
                T::deserialize(de).map(Some).map_err(|mut e| {
                    e.set_input(Some(text));
                    SimError::Scenario(e.to_string())
                })
            }
        }
    }
}

/// The families a loader, the CLI and campaigns know. Cheap to clone.
#[derive(Clone, Default)]
pub struct Registry {
    families: Vec<Arc<dyn Family>>,
}

impl fmt::Debug for Registry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.families.iter().map(|x| x.kind())).finish()
    }
}

/// Why a registry refused a family.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RegistryError {
    /// Two families with one kind.
    #[error("plant kind {0:?} is registered twice")]
    DuplicateKind(String),
    /// Two families reading one section.
    #[error("section [{section}] is read by both {first:?} and {second:?}")]
    DuplicateSection {
        /// The section.
        section: String,
        /// The family registered first.
        first: String,
        /// The family registered second.
        second: String,
    },
    /// A section named like a common one.
    #[error("family {kind:?} reads section [{section}], which is a common section of every scenario")]
    CommonSection {
        /// The family.
        kind: String,
        /// The section.
        section: String,
    },
}

/// The common sections and top-level fields of every scenario file.
pub const COMMON_FIELDS: &[&str] = &[
    "name",
    "description",
    "duration",
    "seed",
    "gravity",
    "rates",
    "plant",
    "vehicle",
    "controller",
    "estimator",
    "reference",
    "initial",
    "wind",
    "forces",
    "limits",
];

impl Registry {
    /// A registry with no family.
    pub fn empty() -> Self {
        Self::default()
    }

    /// This registry with `family` added.
    ///
    /// # Panics
    /// When the family's kind or section is taken ([`Registry::register`] returns the error
    /// instead): a programming error, found the first time the binary starts.
    pub fn with(mut self, family: impl Family) -> Self {
        if let Err(e) = self.register(family) {
            panic!("Registry::with: {e}");
        }
        self
    }

    /// Add `family`, unless its kind or section is taken.
    pub fn register(&mut self, family: impl Family) -> Result<(), RegistryError> {
        let kind = family.kind();
        if self.families.iter().any(|f| f.kind() == kind) {
            return Err(RegistryError::DuplicateKind(kind.into()));
        }
        if let Some(s) = family.section() {
            if COMMON_FIELDS.contains(&s) {
                return Err(RegistryError::CommonSection { kind: kind.into(), section: s.into() });
            }
            if let Some(f) = self.families.iter().find(|f| f.section() == Some(s)) {
                return Err(RegistryError::DuplicateSection {
                    section: s.into(),
                    first: f.kind().into(),
                    second: kind.into(),
                });
            }
        }
        self.families.push(Arc::new(family));
        Ok(())
    }

    /// The families, in registration order.
    pub fn families(&self) -> impl Iterator<Item = &dyn Family> {
        self.families.iter().map(|f| f.as_ref())
    }

    /// The text of a scenario some family ships, by name.
    pub fn scenario(&self, name: &str) -> Option<&'static str> {
        self.families().flat_map(|f| f.scenarios()).find(|(n, _)| *n == name).map(|(_, t)| t)
    }

    /// The text of a campaign some family ships, by name.
    pub fn campaign(&self, name: &str) -> Option<&'static str> {
        self.families().flat_map(|f| f.campaigns()).find(|(n, _)| *n == name).map(|(_, t)| t)
    }

    /// Every family's validation cases, in registration order.
    pub fn cases(&self) -> Vec<CaseSpec> {
        self.families().flat_map(|f| f.cases()).collect()
    }

    /// The family of `kind`, or an error listing the registered kinds and the closest match.
    pub fn family(&self, kind: &str) -> Result<Arc<dyn Family>, SimError> {
        self.families.iter().find(|f| f.kind() == kind).cloned().ok_or_else(|| {
            let known: Vec<String> = self.families().map(|f| f.kind().to_string()).collect();
            hitch_sim::RegistryMiss::UnknownKind { closest: closest(kind, &known), kind: kind.into(), known }
                .into()
        })
    }

    /// The controllers that fit the plant of `kind`: its own, then every generic stack whose
    /// needs its signals meet and that it does not wire its own way.
    pub fn fitting(&self, kind: &str) -> Result<Vec<ControllerInfo>, SimError> {
        let f = self.family(kind)?;
        Ok(fitting(f.as_ref()))
    }

    /// Check that controller `name` fits family `f`: `Ok(true)` for one of the family's own,
    /// `Ok(false)` for a generic stack, else an error naming what is missing.
    pub fn check_fit(&self, f: &dyn Family, name: &str) -> Result<bool, SimError> {
        if f.controllers().iter().any(|c| c.name == name) {
            return Ok(true);
        }
        let fits: Vec<String> = fitting(f).iter().map(|c| c.name.to_string()).collect();
        if fits.iter().any(|c| c == name) {
            return Ok(false);
        }
        // Where does it come from, and what does it need that this plant lacks?
        let known = crate::stacks::GENERIC
            .iter()
            .map(|c| (*c, "generic"))
            .chain(self.families().flat_map(|g| g.controllers().into_iter().map(move |c| (c, g.kind()))))
            .find(|(c, _)| c.name == name);
        let err = match known {
            Some((c, owner)) => hitch_sim::RegistryMiss::UnfitController {
                controller: name.into(),
                owner: owner.into(),
                kind: f.kind().into(),
                missing: c.needs.iter().filter(|s| !f.signals().contains(s)).map(|s| s.to_string()).collect(),
                fitting: fits,
            },
            None => {
                let mut all: Vec<String> =
                    crate::stacks::GENERIC.iter().map(|c| c.name.to_string()).collect();
                for c in self.families().flat_map(|g| g.controllers()) {
                    if !all.iter().any(|n| n == c.name) {
                        all.push(c.name.into());
                    }
                }
                hitch_sim::RegistryMiss::UnknownController {
                    closest: closest(name, &all),
                    controller: name.into(),
                    kind: f.kind().into(),
                    fitting: fits,
                }
            }
        };
        Err(err.into())
    }

    /// Parse and validate scenario text.
    pub fn load(&self, text: &str) -> Result<Scenario, SimError> {
        let root = DeTable::parse(text).map_err(|e| SimError::Scenario(e.to_string()))?;
        let span = root.span();
        let mut root = root.into_inner();
        let kind = plant_kind(&root)?;
        let family = self.family(&kind)?;
        let section = match family.section() {
            Some(name) => {
                let key = root.keys().find(|k| k.get_ref().as_ref() == name).cloned();
                match key.and_then(|k| root.remove(&k)) {
                    Some(value) => Section { name, inner: SectionInner::Text { value, text } },
                    None => Section::absent(name),
                }
            }
            None => Section::absent(""),
        };
        self.refuse_other_sections(root.keys().map(|k| k.get_ref().as_ref()), family.as_ref())?;
        let de = toml::de::Deserializer::from(Spanned::new(span, root));
        let file = <ScenarioFile as serde::Deserialize>::deserialize(de).map_err(|mut e| {
            e.set_input(Some(text));
            SimError::Scenario(e.to_string())
        })?;
        Scenario::build(self, family, file, section)
    }

    /// Validate a scenario given as a value (the whole file, the family's section included).
    pub fn load_value(&self, value: toml::Value) -> Result<Scenario, SimError> {
        let toml::Value::Table(mut root) = value else {
            return Err(SimError::Scenario("a scenario is a table".into()));
        };
        let kind = match root.get("plant").and_then(|p| p.get("kind")) {
            None => "multirotor".to_string(),
            Some(toml::Value::String(s)) => s.clone(),
            Some(other) => return Err(hitch_core::ParamError::new("plant.kind", other, "a string").into()),
        };
        let family = self.family(&kind)?;
        let section = match family.section() {
            Some(name) => match root.remove(name) {
                Some(v) => Section::from_value(name, v),
                None => Section::absent(name),
            },
            None => Section::absent(""),
        };
        self.refuse_other_sections(root.keys().map(|k| k.as_str()), family.as_ref())?;
        let file: ScenarioFile = toml::Value::Table(root)
            .try_into()
            .map_err(|e: toml::de::Error| SimError::Scenario(e.to_string()))?;
        Scenario::build(self, family, file, section)
    }

    /// A section another family reads, given with this kind: say whose it is.
    fn refuse_other_sections<'k>(
        &self,
        keys: impl Iterator<Item = &'k str>,
        family: &dyn Family,
    ) -> Result<(), SimError> {
        for k in keys {
            if let Some(owner) = self.families().find(|f| f.section() == Some(k)) {
                return Err(hitch_core::ParamError::new(
                    k,
                    "given",
                    format!(
                        "absent for plant.kind = {:?}: [{k}] is read by plant.kind = {:?}",
                        family.kind(),
                        owner.kind()
                    ),
                )
                .into());
            }
        }
        Ok(())
    }
}

/// `plant.kind` of a parsed file (default `"multirotor"`).
fn plant_kind(root: &DeTable<'_>) -> Result<String, SimError> {
    let Some(plant) = root.iter().find(|(k, _)| k.get_ref().as_ref() == "plant").map(|(_, v)| v) else {
        return Ok("multirotor".into());
    };
    let DeValue::Table(t) = plant.get_ref() else {
        return Err(hitch_core::ParamError::new("plant", "not a table", "a table `[plant]`").into());
    };
    match t.iter().find(|(k, _)| k.get_ref().as_ref() == "kind").map(|(_, v)| v.get_ref()) {
        None => Ok("multirotor".into()),
        Some(DeValue::String(s)) => Ok(s.to_string()),
        Some(_) => Err(hitch_core::ParamError::new("plant.kind", "not a string", "a string").into()),
    }
}

fn fitting(f: &dyn Family) -> Vec<ControllerInfo> {
    let own = f.controllers();
    let mut out = own.clone();
    for g in crate::stacks::GENERIC {
        if !own.iter().any(|c| c.name == g.name) && g.needs.iter().all(|s| f.signals().contains(s)) {
            out.push(*g);
        }
    }
    out
}

/// The entry of `known` closest to `word` (Levenshtein distance, at most half its length).
pub fn closest(word: &str, known: &[String]) -> Option<String> {
    let d = |a: &str, b: &str| -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut prev = row[0];
            row[0] = i + 1;
            for j in 0..b.len() {
                let cur = row[j + 1];
                row[j + 1] = (prev + usize::from(ca != b[j])).min(row[j] + 1).min(cur + 1);
                prev = cur;
            }
        }
        row[b.len()]
    };
    known
        .iter()
        .map(|k| (d(word, k), k))
        .filter(|(n, k)| *n <= k.chars().count().max(word.chars().count()) / 2)
        .min_by_key(|(n, _)| *n)
        .map(|(_, k)| k.clone())
}
