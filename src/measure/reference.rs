//! Reference fields to measure against: a small built-in set of exact analytic shapes
//! (`scene:sphere`, `scene:torus`, `scene:box`) and the signed distance of a mesh (exact
//! closest point over the BVH, sign from the fast winding number).
//!
//! LEAD: the analytic shapes here stand in for the `sdf::` primitives and named scenes that
//! land separately; [`scene`] is the one place to point at them. [`MeshReference`] stands in
//! for `MeshSdf`.

use glam::{Vec2, Vec3, Vec3Swizzles};
use serde::Serialize;

use crate::aabb::Aabb;
use crate::mesh::TriMesh;
use crate::query::{FastWinding, MeshBvh, QueryScratch};
use crate::sdf::Sdf;

/// A sphere. **Exact**.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3,
    /// Radius (positive).
    pub radius: f32,
}

impl Sdf for Sphere {
    fn distance(&self, p: Vec3) -> f32 {
        (p - self.center).length() - self.radius
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::new(
            self.center - Vec3::splat(self.radius),
            self.center + Vec3::splat(self.radius),
        ))
    }
}

/// A torus around the y axis through the origin: the ring (radius `major`) lies in the xz
/// plane, the tube has radius `minor`. **Exact** (Quilez's `sdTorus`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torus {
    /// Radius of the ring through the tube centres.
    pub major: f32,
    /// Radius of the tube (below `major`).
    pub minor: f32,
}

impl Sdf for Torus {
    fn distance(&self, p: Vec3) -> f32 {
        Vec2::new(p.xz().length() - self.major, p.y).length() - self.minor
    }
    fn bounds(&self) -> Option<Aabb> {
        let r = self.major + self.minor;
        Some(Aabb::new(
            Vec3::new(-r, -self.minor, -r),
            Vec3::new(r, self.minor, r),
        ))
    }
}

/// An axis-aligned box centred at the origin with half extents `half`. **Exact** (Quilez's
/// `sdBox`): outside it is the distance to the nearest face, edge or corner; inside, minus the
/// distance to the nearest face, so the field has a gradient kink on the medial planes from
/// each edge inwards, and curvature `1/r` around each edge and corner outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    /// Half the edge lengths (each positive).
    pub half: Vec3,
}

impl Sdf for Cuboid {
    fn distance(&self, p: Vec3) -> f32 {
        let q = p.abs() - self.half;
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::new(-self.half, self.half))
    }
}

/// The box feature a point is near, for reporting where a grid's error concentrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Feature {
    /// Farther than the radius from every edge and corner.
    Face,
    /// Within the radius of an edge, farther from every corner.
    Edge,
    /// Within the radius of a corner.
    Corner,
}

impl Feature {
    /// Every feature, in report order.
    pub const ALL: [Feature; 3] = [Feature::Face, Feature::Edge, Feature::Corner];

    /// Lower-case name (`face`, `edge`, `corner`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Feature::Face => "face",
            Feature::Edge => "edge",
            Feature::Corner => "corner",
        }
    }

    /// Position in [`Feature::ALL`].
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }
}

impl Cuboid {
    /// Which feature `p` is near: [`Feature::Corner`] within `radius` of a corner, else
    /// [`Feature::Edge`] within `radius` of an edge, else [`Feature::Face`].
    #[must_use]
    pub fn feature(&self, p: Vec3, radius: f32) -> Feature {
        // By symmetry work in the positive octant: the nearest corner is `half`, and the
        // nearest edge along axis a is the segment {x_a in [0, half_a], others at half}.
        let a = p.abs();
        let b = self.half;
        if (a - b).length() < radius {
            return Feature::Corner;
        }
        let edge = |axis: usize| {
            let mut q = b;
            q[axis] = a[axis].min(b[axis]);
            (a - q).length()
        };
        if (0..3).any(|axis| edge(axis) < radius) {
            Feature::Edge
        } else {
            Feature::Face
        }
    }
}

/// The signed distance to a triangle mesh. The magnitude is **Exact** (closest point over the
/// BVH, [`MeshBvh::closest_point`]); the sign is minus where the fast winding number
/// ([`FastWinding`], order 2, beta 2) exceeds 1/2. Near the surface the winding number sums
/// exact solid angles of the nearby triangles, so the sign is right except within rounding of
/// the surface; on a mesh that is not closed, "inside" is the winding-number inside.
///
/// LEAD: stands in for `MeshSdf`; swap it in [`Reference::mesh`] when that lands.
#[derive(Clone, Debug)]
pub struct MeshReference {
    bvh: MeshBvh,
    winding: FastWinding,
    bounds: Aabb,
}

impl MeshReference {
    /// Builds the BVH and the winding-number moments.
    #[must_use]
    pub fn new(mesh: &TriMesh) -> MeshReference {
        let bvh = MeshBvh::build(mesh);
        let winding = FastWinding::build(&bvh);
        MeshReference {
            bvh,
            winding,
            bounds: mesh.bounds(),
        }
    }

    /// Unsigned distance to the mesh at `p`.
    #[must_use]
    pub fn unsigned_distance(&self, p: Vec3, scratch: &mut QueryScratch) -> f32 {
        self.bvh.closest_point(p, scratch).distance()
    }

    /// Fast winding number at `p`.
    #[must_use]
    pub fn winding_number(&self, p: Vec3, stack: &mut Vec<u32>) -> f64 {
        self.winding.winding_number(&self.bvh, p, stack)
    }

    fn signed(&self, p: Vec3, scratch: &mut QueryScratch, stack: &mut Vec<u32>) -> f32 {
        let d = self.unsigned_distance(p, scratch);
        if self.winding_number(p, stack) > 0.5 {
            -d
        } else {
            d
        }
    }
}

impl Sdf for MeshReference {
    fn distance(&self, p: Vec3) -> f32 {
        self.signed(p, &mut QueryScratch::default(), &mut Vec::new())
    }
    fn distance_batch(&self, points: &[Vec3], out: &mut [f32]) {
        assert_eq!(points.len(), out.len(), "distance_batch: length mismatch");
        let mut scratch = QueryScratch::default();
        let mut stack = Vec::new();
        for (o, &p) in out.iter_mut().zip(points) {
            *o = self.signed(p, &mut scratch, &mut stack);
        }
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(self.bounds)
    }
}

/// Whether a reference is an analytic field or a mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceKind {
    /// An exact analytic field.
    Analytic,
    /// The signed distance to a mesh.
    Mesh,
}

type Classifier = Box<dyn Fn(Vec3, f32) -> Feature + Send + Sync>;

/// A field to measure against, with a name, the box to sample in and, for shapes with sharp
/// features, a classifier that says which feature a point is near.
pub struct Reference {
    /// How the user named it (`scene:box`, a mesh path).
    pub name: String,
    /// Analytic or mesh.
    pub kind: ReferenceKind,
    /// One line saying what it is.
    pub description: String,
    /// A box holding the surface; sample sets are drawn in it.
    pub bounds: Aabb,
    field: Box<dyn Sdf>,
    classifier: Option<Classifier>,
}

impl std::fmt::Debug for Reference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reference")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .field("bounds", &self.bounds)
            .field("features", &self.classifier.is_some())
            .finish()
    }
}

impl Reference {
    /// An analytic reference. `classifier(p, radius)`, when given, says which sharp feature `p`
    /// is within `radius` of.
    #[must_use]
    pub fn analytic(
        name: impl Into<String>,
        description: impl Into<String>,
        field: Box<dyn Sdf>,
        bounds: Aabb,
        classifier: Option<Classifier>,
    ) -> Reference {
        Reference {
            name: name.into(),
            kind: ReferenceKind::Analytic,
            description: description.into(),
            bounds,
            field,
            classifier,
        }
    }

    /// The signed distance to `mesh` (see [`MeshReference`]).
    #[must_use]
    pub fn mesh(name: impl Into<String>, mesh: &TriMesh) -> Reference {
        let r = MeshReference::new(mesh);
        Reference {
            name: name.into(),
            kind: ReferenceKind::Mesh,
            description: format!(
                "exact distance to a mesh of {} triangles (BVH closest point; sign from the fast winding number)",
                mesh.num_triangles()
            ),
            bounds: mesh.bounds(),
            field: Box::new(r),
            classifier: None,
        }
    }

    /// The field.
    #[must_use]
    pub fn field(&self) -> &dyn Sdf {
        self.field.as_ref()
    }

    /// True when the reference can classify points by sharp feature.
    #[must_use]
    pub fn has_features(&self) -> bool {
        self.classifier.is_some()
    }

    /// Which feature `p` is within `radius` of, for shapes with sharp features.
    #[must_use]
    pub fn feature(&self, p: Vec3, radius: f32) -> Option<Feature> {
        self.classifier.as_ref().map(|c| c(p, radius))
    }
}

/// The built-in analytic scenes, by the name after `scene:`.
pub const SCENE_NAMES: &[&str] = &["sphere", "torus", "box"];

/// The unit sphere (`scene:sphere`).
pub const SPHERE: Sphere = Sphere {
    center: Vec3::ZERO,
    radius: 1.0,
};
/// Ring radius 1, tube 0.35, around the y axis (`scene:torus`).
pub const TORUS: Torus = Torus {
    major: 1.0,
    minor: 0.35,
};
/// Half extents 0.8 x 0.6 x 0.4 (`scene:box`): unequal, so no two edge families coincide.
pub const BOX: Cuboid = Cuboid {
    half: Vec3::new(0.8, 0.6, 0.4),
};

/// The built-in scene called `name` (without the `scene:` prefix), or `None`.
#[must_use]
pub fn scene(name: &str) -> Option<Reference> {
    let full = format!("scene:{name}");
    let bounds_of = |f: &dyn Sdf| f.bounds().expect("built-in shapes have bounds");
    match name {
        "sphere" => Some(Reference::analytic(
            full,
            "unit sphere at the origin (exact)",
            Box::new(SPHERE),
            bounds_of(&SPHERE),
            None,
        )),
        "torus" => Some(Reference::analytic(
            full,
            "torus around the y axis, ring radius 1, tube radius 0.35 (exact)",
            Box::new(TORUS),
            bounds_of(&TORUS),
            None,
        )),
        "box" => Some(Reference::analytic(
            full,
            "box with half extents 0.8 x 0.6 x 0.4 at the origin (exact)",
            Box::new(BOX),
            bounds_of(&BOX),
            Some(Box::new(|p, r| BOX.feature(p, r))),
        )),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analytic_shapes_are_exact_at_known_points() {
        assert_eq!(SPHERE.distance(Vec3::new(0.0, 3.0, 0.0)), 2.0);
        assert_eq!(TORUS.distance(Vec3::new(1.0, 0.0, 0.0)), -0.35);
        assert!((TORUS.distance(Vec3::new(0.0, 1.0, 0.0)) - (2f32.sqrt() - 0.35)).abs() < 1e-6);
        // Outside a corner: the Euclidean distance to the corner; inside: to the nearest face.
        let c = BOX.distance(Vec3::new(1.8, 1.6, 1.4));
        assert!((c - 3f32.sqrt()).abs() < 1e-6);
        assert!((BOX.distance(Vec3::new(0.0, 0.0, 0.3)) + 0.1).abs() < 1e-6);
        assert!((BOX.distance(Vec3::new(0.0, 0.7, 0.5)) - 0.02f32.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn box_features_by_distance_to_edges_and_corners() {
        let r = 0.05;
        assert_eq!(BOX.feature(Vec3::new(0.0, 0.0, 0.41), r), Feature::Face);
        assert_eq!(BOX.feature(Vec3::new(0.0, -0.58, 0.39), r), Feature::Edge);
        assert_eq!(
            BOX.feature(Vec3::new(-0.79, 0.61, -0.4), r),
            Feature::Corner
        );
        // Beyond the end of an edge, near the corner it ends at.
        assert_eq!(BOX.feature(Vec3::new(0.83, 0.6, 0.4), r), Feature::Corner);
        assert!(scene("box").unwrap().has_features());
        assert!(!scene("sphere").unwrap().has_features());
        assert!(scene("nope").is_none());
        for n in SCENE_NAMES {
            assert_eq!(scene(n).unwrap().name, format!("scene:{n}"));
        }
    }
}
