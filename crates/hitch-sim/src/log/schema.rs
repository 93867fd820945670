//! JSON-schema pieces for hitch's own JSON log channels and for probes' channels: the common
//! value types a channel is made of. (Foxglove's message types are written protobuf-encoded
//! with the Foxglove SDK's own schemas; see [`super`].)

/// A JSON schema titled `title` for an object with the given `(name, schema)` properties.
pub fn schema_object(title: &str, props: &[(&str, &str)]) -> String {
    let p: Vec<String> = props.iter().map(|(k, v)| format!(r#""{k}":{v}"#)).collect();
    format!(r#"{{"title":"{title}","type":"object","properties":{{{}}}}}"#, p.join(","))
}

/// A 3-vector as a JSON array.
pub const ARR3: &str = r#"{"type":"array","items":{"type":"number"},"minItems":3,"maxItems":3}"#;
/// A 4-vector (quaternion x, y, z, w) as a JSON array.
pub const ARR4: &str = r#"{"type":"array","items":{"type":"number"},"minItems":4,"maxItems":4}"#;
/// A number.
pub const NUM: &str = r#"{"type":"number"}"#;
/// A string.
pub const STR: &str = r#"{"type":"string"}"#;

/// An array of numbers.
pub const NUM_ARRAY: &str = r#"{"type":"array","items":{"type":"number"}}"#;
/// An object of named numbers.
pub const NUM_MAP: &str = r#"{"type":"object","additionalProperties":{"type":"number"}}"#;
