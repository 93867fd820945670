//! `[plant]`: which plant family a scenario flies.
//!
//! `kind` names a family of the registry the file is loaded with ([`crate::Registry`]):
//! hitch's are `"multirotor"` (the default), `"tether"`, `"slung"` and `"contact"`; a user's
//! binary adds its own. An unknown kind is an error that lists the registered ones and the
//! closest match.

use serde::{Deserialize, Serialize};

/// `[plant]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    /// The family's kind (`plant.kind`).
    pub kind: String,
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self { kind: "multirotor".into() }
    }
}
