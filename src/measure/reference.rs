//! Reference fields to measure against: the bounded analytic scenes of [`crate::sdf::scenes`]
//! (`scene:sphere`, `scene:torus`, `scene:box`, ...) and the exact signed distance of a mesh
//! ([`MeshSdf`]).

use std::sync::Arc;

use glam::Vec3;
use serde::Serialize;

use crate::aabb::Aabb;
use crate::mesh::TriMesh;
use crate::query::{MeshSdf, SignMethod};
use crate::sdf::Sdf;
use crate::sdf::primitives::Cuboid;
use crate::sdf::scenes;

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

/// Which feature of the box `c` the point `p` is near: [`Feature::Corner`] within `radius` of a
/// corner, else [`Feature::Edge`] within `radius` of an edge, else [`Feature::Face`].
#[must_use]
pub fn cuboid_feature(c: &Cuboid, p: Vec3, radius: f32) -> Feature {
    {
        // By symmetry work in the positive octant: the nearest corner is `half`, and the
        // nearest edge along axis a is the segment {x_a in [0, half_a], others at half}.
        let a = p.abs();
        let b = c.half;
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
    mesh: Option<Arc<MeshSdf>>,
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
            mesh: None,
        }
    }

    /// The exact signed distance to `mesh` ([`MeshSdf`] with fast-winding signs).
    #[must_use]
    pub fn mesh(name: impl Into<String>, mesh: &TriMesh) -> Reference {
        Reference::mesh_sdf(name, Arc::new(MeshSdf::new(mesh, SignMethod::FastWinding)))
    }

    /// A prepared mesh field as the reference; the caller may keep sharing it (to bake the
    /// same mesh, say).
    #[must_use]
    pub fn mesh_sdf(name: impl Into<String>, sdf: Arc<MeshSdf>) -> Reference {
        Reference {
            name: name.into(),
            kind: ReferenceKind::Mesh,
            description: format!(
                "exact distance to a mesh of {} triangles (BVH closest point; sign from the {} winding number)",
                sdf.mesh().num_triangles(),
                if sdf.method() == SignMethod::Winding {
                    "exact"
                } else {
                    "fast"
                }
            ),
            bounds: sdf.mesh().bounds(),
            field: Box::new(sdf.clone()),
            classifier: None,
            mesh: Some(sdf),
        }
    }

    /// The mesh behind a mesh reference (surface error measures against its triangles).
    #[must_use]
    pub fn source_mesh(&self) -> Option<&crate::mesh::TriMesh> {
        self.mesh.as_ref().map(|m| m.mesh())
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

/// The analytic scenes, by the name after `scene:`: the bounded scenes of [`crate::sdf::scenes`]
/// (the unbounded `grazing` plane has no box to sample in).
#[must_use]
pub fn scene_names() -> Vec<&'static str> {
    scenes::SCENE_NAMES
        .iter()
        .copied()
        .filter(|n| scenes::scene(n).is_some_and(|s| s.sdf.bounds().is_some()))
        .collect()
}

/// The scene called `name` (without the `scene:` prefix) as a reference, or `None`. The box
/// scene also classifies points by the box feature they are near.
#[must_use]
pub fn scene(name: &str) -> Option<Reference> {
    let s = scenes::scene(name)?;
    let bounds = s.sdf.bounds()?;
    let classifier: Option<Classifier> = (name == "box").then(|| {
        let c = scenes::BOX;
        Box::new(move |p: Vec3, r: f32| cuboid_feature(&c, p, r)) as Classifier
    });
    Some(Reference::analytic(
        format!("scene:{name}"),
        format!("{} (analytic)", s.description),
        s.sdf,
        bounds,
        classifier,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_features_by_distance_to_edges_and_corners() {
        let r = 0.05;
        let b = scenes::BOX;
        assert_eq!(
            cuboid_feature(&b, Vec3::new(0.0, 0.0, 0.41), r),
            Feature::Face
        );
        assert_eq!(
            cuboid_feature(&b, Vec3::new(0.0, -0.58, 0.39), r),
            Feature::Edge
        );
        assert_eq!(
            cuboid_feature(&b, Vec3::new(-0.79, 0.61, -0.4), r),
            Feature::Corner
        );
        // Beyond the end of an edge, near the corner it ends at.
        assert_eq!(
            cuboid_feature(&b, Vec3::new(0.83, 0.6, 0.4), r),
            Feature::Corner
        );
        assert!(scene("box").unwrap().has_features());
        assert!(!scene("sphere").unwrap().has_features());
        assert!(scene("nope").is_none());
        assert!(
            scene("grazing").is_none(),
            "unbounded scenes cannot be sampled"
        );
        for n in scene_names() {
            assert_eq!(scene(n).unwrap().name, format!("scene:{n}"));
        }
    }
}
