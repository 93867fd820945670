//! Helpers shared by the sections: arrays to vectors, section prefixes on errors, and the field
//! checks of flat tables whose `type` decides which fields apply.

use hitch_core::ParamError;
use hitch_sim::SimError;
use nalgebra::Vector3;

pub(super) fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Prefix a parameter error with the section it came from.
pub(super) fn at(section: &str) -> impl Fn(ParamError) -> SimError + '_ {
    move |e| SimError::Param(e.within(section))
}

/// Fields set in a flat spec table, by name.
pub(super) fn present(pairs: &[(&'static str, bool)]) -> Vec<&'static str> {
    pairs.iter().filter(|(_, set)| *set).map(|(n, _)| *n).collect()
}

/// Check that `set` holds every field in `required` and nothing outside `required ∪ optional`.
pub(super) fn check_fields(
    section: &str,
    kind: &str,
    set: &[&str],
    required: &[&str],
    optional: &[&str],
) -> Result<(), SimError> {
    for r in required {
        if !set.contains(r) {
            return Err(ParamError::new(
                format!("{section}.{r}"),
                "missing",
                format!("a value (required for type {kind:?})"),
            )
            .into());
        }
    }
    for f in set {
        if !required.contains(f) && !optional.contains(f) {
            let mut valid: Vec<&str> = required.to_vec();
            valid.extend_from_slice(optional);
            return Err(ParamError::new(
                format!("{section}.{f}"),
                "given",
                format!("absent: type {kind:?} takes only {valid:?}"),
            )
            .into());
        }
    }
    Ok(())
}
