//! JSON-schema pieces for log channels: Foxglove's well-known schemas and the common value
//! types a probe's channel is made of.

pub(crate) const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}}"#;
pub(crate) const VEC3: &str =
    r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;
pub(crate) const QUAT: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#;
pub(crate) const COLOR: &str = r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}"#;

pub(crate) fn pose_schema() -> String {
    format!(r#"{{"type":"object","properties":{{"position":{VEC3},"orientation":{QUAT}}}}}"#)
}

pub(crate) fn schema_pose_in_frame() -> String {
    format!(
        r#"{{"title":"foxglove.PoseInFrame","type":"object","properties":{{"timestamp":{TIME},"frame_id":{{"type":"string"}},"pose":{}}}}}"#,
        pose_schema()
    )
}

pub(crate) fn schema_frame_transform() -> String {
    format!(
        r#"{{"title":"foxglove.FrameTransform","type":"object","properties":{{"timestamp":{TIME},"parent_frame_id":{{"type":"string"}},"child_frame_id":{{"type":"string"}},"translation":{VEC3},"rotation":{QUAT}}}}}"#
    )
}

pub(crate) fn schema_scene_update() -> String {
    let pose = pose_schema();
    let cube = format!(r#"{{"type":"object","properties":{{"pose":{pose},"size":{VEC3},"color":{COLOR}}}}}"#);
    let arrow = format!(
        r#"{{"type":"object","properties":{{"pose":{pose},"shaft_length":{{"type":"number"}},"shaft_diameter":{{"type":"number"}},"head_length":{{"type":"number"}},"head_diameter":{{"type":"number"}},"color":{COLOR}}}}}"#
    );
    let line = format!(
        r#"{{"type":"object","properties":{{"type":{{"type":"integer"}},"pose":{pose},"thickness":{{"type":"number"}},"scale_invariant":{{"type":"boolean"}},"points":{{"type":"array","items":{VEC3}}},"color":{COLOR},"colors":{{"type":"array","items":{COLOR}}},"indices":{{"type":"array","items":{{"type":"integer"}}}}}}}}"#
    );
    let entity = format!(
        r#"{{"type":"object","properties":{{"timestamp":{TIME},"frame_id":{{"type":"string"}},"id":{{"type":"string"}},"lifetime":{TIME},"frame_locked":{{"type":"boolean"}},"metadata":{{"type":"array"}},"arrows":{{"type":"array","items":{arrow}}},"cubes":{{"type":"array","items":{cube}}},"spheres":{{"type":"array"}},"cylinders":{{"type":"array"}},"lines":{{"type":"array","items":{line}}},"triangles":{{"type":"array"}},"texts":{{"type":"array"}},"models":{{"type":"array"}}}}}}"#
    );
    format!(
        r#"{{"title":"foxglove.SceneUpdate","type":"object","properties":{{"deletions":{{"type":"array"}},"entities":{{"type":"array","items":{entity}}}}}}}"#
    )
}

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
