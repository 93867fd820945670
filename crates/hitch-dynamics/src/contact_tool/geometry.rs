//! The boundary to parry3d-f64, which is built on glam: the plates the tool touches as parry
//! cuboids, queried in their local frames. Every conversion between nalgebra and glam is here.

use nalgebra::Vector3;
use parry3d_f64::math::Vector as GVec;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Cuboid;

fn to_glam(v: &Vector3<f64>) -> GVec {
    GVec::new(v.x, v.y, v.z)
}

fn from_glam(v: GVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// A point inside a plate: how deep, where the nearest face is, and that face's normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Penetration {
    /// Distance to the nearest face (m, > 0).
    pub depth: f64,
    /// The nearest point on that face (local frame).
    pub on_face: Vector3<f64>,
    /// The face's normal pointing into the plate (local frame, unit).
    pub inward: Vector3<f64>,
}

/// A box-shaped surface (a plate, a wall, a cart's push plate) as a parry cuboid.
#[derive(Debug, Clone)]
pub(crate) struct Plate {
    cuboid: Cuboid,
}

impl Plate {
    /// A plate of the given half extents (m).
    pub fn new(half_extents: &Vector3<f64>) -> Self {
        Self { cuboid: Cuboid::new(to_glam(half_extents)) }
    }

    /// Where the local point `p` is inside the plate (`None` outside or on the boundary).
    pub fn penetration(&self, p: &Vector3<f64>) -> Option<Penetration> {
        let q = to_glam(p);
        if !self.cuboid.contains_local_point(q) {
            return None;
        }
        let (proj, feature) = self.cuboid.project_local_point_and_get_feature(q);
        let on_face = from_glam(proj.point);
        let depth = (on_face - p).norm();
        if depth <= 0.0 {
            return None;
        }
        // The face's outward normal; at an edge or corner, the direction to the nearest point.
        let inward = match self.cuboid.feature_normal(feature) {
            Some(n) => -from_glam(n),
            None => (p - on_face) / depth,
        };
        Some(Penetration { depth, on_face, inward })
    }

    /// Whether the local point `p`, lying on the face whose inward normal is `inward`, is within
    /// that face (not past one of its edges), to `tol` (m).
    pub fn on_face(&self, p: &Vector3<f64>, inward: &Vector3<f64>, tol: f64) -> bool {
        self.cuboid.contains_local_point(to_glam(&(p + inward * tol)))
    }
}
