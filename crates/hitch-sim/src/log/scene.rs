//! Entities of the 3-D scene (`foxglove.SceneUpdate` on `/scene`), for probes and plants to draw
//! cables, platforms, links, tools, surfaces, force arrows and friction cones.
//!
//! An [`Entity`] is built from primitives in the `world` frame and becomes a Foxglove
//! `SceneEntity` (the SDK's own protobuf type, so the schema in the log is Foxglove's complete
//! definition). An entity replaces the entity of the same id from earlier messages.
//!
//! ```
//! use hitch_sim::log::scene::{Color, Entity};
//! use nalgebra::Vector3;
//! let rod = Entity::new("rod", 1.0)
//!     .line(&[Vector3::zeros(), Vector3::new(0.0, 0.0, -1.0)], 0.01, Color::TAUT)
//!     .sphere(&Vector3::new(0.0, 0.0, -1.0), 0.05, Color::LOAD)
//!     .arrow(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 0.5), 0.02, Color::FORCE);
//! let e = rod.into_entity(0);
//! assert_eq!(e.id, "rod");
//! assert_eq!((e.lines.len(), e.spheres.len(), e.arrows.len()), (1, 1, 1));
//! ```

use foxglove::messages as fg;
use nalgebra::{UnitQuaternion, Vector3};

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

    pub(crate) fn fg(&self) -> Option<fg::Color> {
        Some(fg::Color { r: self.0, g: self.1, b: self.2, a: self.3 })
    }
}

pub(crate) fn point(v: &Vector3<f64>) -> fg::Point3 {
    fg::Point3 { x: v.x, y: v.y, z: v.z }
}

pub(crate) fn vec3(v: &Vector3<f64>) -> fg::Vector3 {
    fg::Vector3 { x: v.x, y: v.y, z: v.z }
}

pub(crate) fn quat(q: &UnitQuaternion<f64>) -> fg::Quaternion {
    fg::Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }
}

pub(crate) fn pose(p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Option<fg::Pose> {
    Some(fg::Pose { position: Some(vec3(p)), orientation: Some(quat(q)) })
}

/// `epoch_ns` plus `t` seconds (clamped at 0), in nanoseconds: log times and message stamps.
pub(crate) fn time_ns(epoch_ns: u64, t: f64) -> u64 {
    epoch_ns + (t.max(0.0) * 1e9).round() as u64
}

/// A Foxglove timestamp `epoch_ns + t` (t in seconds, clamped at 0).
pub(crate) fn stamp(epoch_ns: u64, t: f64) -> fg::Timestamp {
    let ns = time_ns(epoch_ns, t);
    fg::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// One scene entity in the `world` frame; see the module docs.
#[derive(Debug, Clone)]
pub struct Entity {
    id: String,
    t: f64,
    lines: Vec<fg::LinePrimitive>,
    spheres: Vec<fg::SpherePrimitive>,
    arrows: Vec<fg::ArrowPrimitive>,
    cubes: Vec<fg::CubePrimitive>,
}

impl Entity {
    /// An empty entity `id` at time `t` (s).
    pub fn new(id: impl Into<String>, t: f64) -> Self {
        Self { id: id.into(), t, lines: vec![], spheres: vec![], arrows: vec![], cubes: vec![] }
    }

    /// A polyline through `points` (world frame), `thickness` in metres.
    pub fn line(mut self, points: &[Vector3<f64>], thickness: f64, color: Color) -> Self {
        self.lines.push(fg::LinePrimitive {
            r#type: fg::line_primitive::Type::LineStrip as i32,
            pose: pose(&Vector3::zeros(), &UnitQuaternion::identity()),
            thickness,
            scale_invariant: false,
            points: points.iter().map(point).collect(),
            color: color.fg(),
            colors: vec![],
            indices: vec![],
        });
        self
    }

    /// A sphere of `radius` at `center`.
    pub fn sphere(mut self, center: &Vector3<f64>, radius: f64, color: Color) -> Self {
        let d = 2.0 * radius;
        self.spheres.push(fg::SpherePrimitive {
            pose: pose(center, &UnitQuaternion::identity()),
            size: Some(fg::Vector3 { x: d, y: d, z: d }),
            color: color.fg(),
        });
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
            self.arrows.push(fg::ArrowPrimitive {
                pose: pose(from, &q),
                shaft_length: len - head,
                shaft_diameter: diameter,
                head_length: head,
                head_diameter: 2.0 * diameter,
                color: color.fg(),
            });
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
        self.cubes.push(fg::CubePrimitive {
            pose: pose(center, q),
            size: Some(vec3(size)),
            color: color.fg(),
        });
        self
    }

    /// The Foxglove `SceneEntity`, stamped `epoch_ns` + its time.
    pub fn into_entity(self, epoch_ns: u64) -> fg::SceneEntity {
        fg::SceneEntity {
            timestamp: Some(stamp(epoch_ns, self.t)),
            frame_id: "world".into(),
            id: self.id,
            lifetime: None,
            frame_locked: false,
            metadata: vec![],
            arrows: self.arrows,
            cubes: self.cubes,
            spheres: self.spheres,
            cylinders: vec![],
            lines: self.lines,
            triangles: vec![],
            texts: vec![],
            models: vec![],
        }
    }
}
