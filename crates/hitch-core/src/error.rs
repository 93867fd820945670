//! Errors shared across hitch.

use std::fmt::Display;

/// A parameter outside its valid range: names the field, the value and the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid `{field}` = {value}: expected {expected}")]
pub struct ParamError {
    /// Field name, dotted path for nested fields (e.g. `vehicle.mass`).
    pub field: String,
    /// The offending value, as text.
    pub value: String,
    /// The valid range or form.
    pub expected: String,
}

impl ParamError {
    /// A new error for `field` with `value`, expected `expected`.
    pub fn new(field: impl Into<String>, value: impl Display, expected: impl Into<String>) -> Self {
        Self { field: field.into(), value: value.to_string(), expected: expected.into() }
    }

    /// Prefix the field with a parent path (`vehicle` + `mass` → `vehicle.mass`).
    pub fn within(mut self, parent: &str) -> Self {
        self.field = format!("{parent}.{}", self.field);
        self
    }
}

/// `value` must be finite and strictly positive.
pub fn check_positive(field: &str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError::new(field, value, "a finite number > 0"))
    }
}

/// `value` must be finite and non-negative.
pub fn check_non_negative(field: &str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ParamError::new(field, value, "a finite number >= 0"))
    }
}

/// Every `(field, value)` must be finite and non-negative (a set of noise standard deviations).
pub fn check_all_non_negative(fields: &[(&str, f64)]) -> Result<(), ParamError> {
    for (name, v) in fields {
        check_non_negative(name, *v)?;
    }
    Ok(())
}

/// `value` must be finite.
pub fn check_finite(field: &str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() { Ok(value) } else { Err(ParamError::new(field, value, "a finite number")) }
}

/// `value` must lie in `[lo, hi]`.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<f64, ParamError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(ParamError::new(field, value, format!("a number in [{lo}, {hi}]")))
    }
}

/// Every component of a vector must be finite (and positive when `positive`).
pub fn check_vec3(field: &str, v: &nalgebra::Vector3<f64>, positive: bool) -> Result<(), ParamError> {
    for (i, c) in v.iter().enumerate() {
        let ok = c.is_finite() && (!positive || *c > 0.0);
        if !ok {
            let expected = if positive { "finite numbers > 0" } else { "finite numbers" };
            return Err(ParamError::new(format!("{field}[{i}]"), c, expected));
        }
    }
    Ok(())
}
