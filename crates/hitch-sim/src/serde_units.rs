//! Field codecs for parameter structs read from scenario files: 3-vectors as `[x, y, z]` arrays
//! and angles stored in radians but written in degrees (`*_deg` fields).

/// `Vector3<f64>` as a `[x, y, z]` array.
pub mod vec3 {
    use nalgebra::Vector3;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Write `[x, y, z]`.
    pub fn serialize<S: Serializer>(v: &Vector3<f64>, s: S) -> Result<S::Ok, S::Error> {
        [v.x, v.y, v.z].serialize(s)
    }
    /// Read `[x, y, z]`.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vector3<f64>, D::Error> {
        let a = <[f64; 3]>::deserialize(d)?;
        Ok(Vector3::new(a[0], a[1], a[2]))
    }
}

/// An angle in radians, written in degrees.
pub mod degrees {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Write degrees.
    pub fn serialize<S: Serializer>(rad: &f64, s: S) -> Result<S::Ok, S::Error> {
        rad.to_degrees().serialize(s)
    }
    /// Read degrees.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(f64::deserialize(d)?.to_radians())
    }
}
