//! Entities of the 3-D scene (`foxglove.SceneUpdate` on `/scene`), for probes and plants to draw
//! cables, platforms, links, tools, surfaces, force arrows and friction cones.
//!
//! ```
//! use hitch_sim::log::scene::{Color, Entity};
//! use nalgebra::Vector3;
//! let rod = Entity::new("rod", 1.0)
//!     .line(&[Vector3::zeros(), Vector3::new(0.0, 0.0, -1.0)], 0.01, Color::TAUT)
//!     .sphere(&Vector3::new(0.0, 0.0, -1.0), 0.05, Color::LOAD)
//!     .arrow(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 0.5), 0.02, Color::FORCE);
//! let json = rod.into_json();
//! assert_eq!(json["id"], "rod");
//! ```

use nalgebra::{UnitQuaternion, Vector3};
use serde_json::{Value, json};

/// An RGBA colour (components in 0–1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Color(pub f64, pub f64, pub f64, pub f64);

impl Color {
    /// A taut cable or rigid link (dark grey).
    pub const TAUT: Color = Color(0.15, 0.15, 0.15, 1.0);
    /// A slack cable (orange, translucent).
    pub const SLACK: Color = Color(1.0, 0.55, 0.0, 0.8);
    /// A load or payload (red).
    pub const LOAD: Color = Color(0.85, 0.15, 0.15, 1.0);
    /// A force arrow (magenta).
    pub const FORCE: Color = Color(0.8, 0.1, 0.8, 1.0);
    /// A surface or platform (light grey, translucent).
    pub const SURFACE: Color = Color(0.7, 0.7, 0.7, 0.5);

    fn json(&self) -> Value {
        json!({"r": self.0, "g": self.1, "b": self.2, "a": self.3})
    }
}

fn v3(v: &Vector3<f64>) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}
fn pose(p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Value {
    json!({"position": v3(p), "orientation": {"x": q.i, "y": q.j, "z": q.k, "w": q.w}})
}

/// One scene entity in the `world` frame: a named group of primitives that replaces the entity
/// of the same id from earlier messages.
#[derive(Debug, Clone)]
pub struct Entity {
    id: String,
    t: f64,
    lines: Vec<Value>,
    spheres: Vec<Value>,
    arrows: Vec<Value>,
    cubes: Vec<Value>,
}

impl Entity {
    /// An empty entity `id` at time `t`.
    pub fn new(id: impl Into<String>, t: f64) -> Self {
        Self { id: id.into(), t, lines: vec![], spheres: vec![], arrows: vec![], cubes: vec![] }
    }

    /// A polyline through `points` (world frame), `thickness` in metres.
    pub fn line(mut self, points: &[Vector3<f64>], thickness: f64, color: Color) -> Self {
        let pts: Vec<Value> = points.iter().map(v3).collect();
        self.lines.push(json!({"type": 0, "pose": pose(&Vector3::zeros(), &UnitQuaternion::identity()), "thickness": thickness, "scale_invariant": false, "points": pts, "color": color.json(), "colors": [], "indices": []}));
        self
    }

    /// A sphere of `radius` at `center`.
    pub fn sphere(mut self, center: &Vector3<f64>, radius: f64, color: Color) -> Self {
        let d = 2.0 * radius;
        self.spheres.push(json!({"pose": pose(center, &UnitQuaternion::identity()), "size": {"x": d, "y": d, "z": d}, "color": color.json()}));
        self
    }

    /// An arrow from `from` along `vector` (its length is the arrow's length, in metres).
    pub fn arrow(mut self, from: &Vector3<f64>, vector: &Vector3<f64>, diameter: f64, color: Color) -> Self {
        let len = vector.norm();
        if len > 0.0 && len.is_finite() {
            // Foxglove arrows point along their pose's +x.
            let q = UnitQuaternion::rotation_between(&Vector3::x(), vector)
                .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI));
            let head = (0.25 * len).min(4.0 * diameter);
            self.arrows.push(json!({"pose": pose(from, &q), "shaft_length": len - head, "shaft_diameter": diameter, "head_length": head, "head_diameter": 2.0 * diameter, "color": color.json()}));
        }
        self
    }

    /// A box of `size` centred at `center` with attitude `q`.
    pub fn cube(
        mut self,
        center: &Vector3<f64>,
        q: &UnitQuaternion<f64>,
        size: &Vector3<f64>,
        color: Color,
    ) -> Self {
        self.cubes.push(json!({"pose": pose(center, q), "size": v3(size), "color": color.json()}));
        self
    }

    /// The `foxglove.SceneEntity` JSON.
    pub fn into_json(self) -> Value {
        let ns = (self.t.max(0.0) * 1e9).round() as u64;
        json!({
            "timestamp": {"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000},
            "frame_id": "world", "id": self.id, "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false,
            "metadata": [], "arrows": self.arrows, "cubes": self.cubes, "spheres": self.spheres,
            "cylinders": [], "lines": self.lines, "triangles": [], "texts": [], "models": []
        })
    }
}
