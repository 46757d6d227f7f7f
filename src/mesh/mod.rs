//! Triangle meshes in world space: the validated [`TriMesh`], its loaders and its topology.
//!
//! Every loader produces the same thing: world-space `f32` positions and `u32` triangles, checked
//! on construction (finite coordinates, indices in range, at least one triangle), plus a
//! [`LoadReport`] saying what was read and what was skipped.

pub mod export;
pub mod gltf;
pub mod obj;
pub mod orient;
pub mod ply;
pub mod shapes;
pub mod stl;
pub mod topology;

use std::path::Path;

use glam::Vec3;

use crate::aabb::Aabb;
use crate::error::{Error, Result};

pub use topology::Topology;

/// A triangle mesh in world space.
///
/// Invariants (checked by [`TriMesh::new`]): at least one triangle, every index `< positions.len()`,
/// every coordinate finite. Degenerate (zero-area) triangles are allowed: real files contain them
/// and every kernel handles them.
#[derive(Clone, Debug)]
pub struct TriMesh {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Builds a mesh, checking the invariants. Errors name the first bad vertex or triangle; the
    /// path in the error is `<memory>` (loaders replace it with [`Error::with_path`]).
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        const SRC: &str = "<memory>";
        if triangles.is_empty() {
            return Err(Error::invalid_mesh(SRC, "the mesh has no triangles"));
        }
        if positions.len() > u32::MAX as usize {
            return Err(Error::invalid_mesh(SRC, "more than 2^32 vertices"));
        }
        for (i, p) in positions.iter().enumerate() {
            if !p.is_finite() {
                let what = if p.is_nan() { "a NaN" } else { "an infinite" };
                return Err(Error::invalid_mesh(
                    SRC,
                    format!(
                        "vertex {i} has {what} coordinate ({}, {}, {})",
                        p.x, p.y, p.z
                    ),
                ));
            }
        }
        let n = positions.len() as u32;
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&v| v >= n) {
                return Err(Error::invalid_mesh(
                    SRC,
                    format!("triangle {t} uses vertex {bad}, but there are only {n} vertices"),
                ));
            }
        }
        Ok(TriMesh {
            positions,
            triangles,
        })
    }

    /// Vertex positions.
    #[must_use]
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Triangles as vertex index triples (counter-clockwise seen from outside for an outward mesh).
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Number of triangles (always at least 1).
    #[must_use]
    pub fn num_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Number of vertices.
    #[must_use]
    pub fn num_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Corner positions of triangle `t`. Panics if `t` is out of range.
    #[must_use]
    pub fn triangle(&self, t: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Corner positions of every triangle, in order.
    #[must_use]
    pub fn triangle_corners(&self) -> Vec<[Vec3; 3]> {
        (0..self.num_triangles())
            .map(|t| self.triangle(t))
            .collect()
    }

    /// Bounding box of the vertices that triangles use (unused vertices do not count).
    #[must_use]
    pub fn bounds(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for tri in &self.triangles {
            for &v in tri {
                b = b.grown(self.positions[v as usize]);
            }
        }
        b
    }

    /// Signed volume enclosed by the triangles (divergence theorem, f64 sums). Positive for a
    /// closed outward-facing mesh, negative for an inside-out one; meaningless for open meshes.
    #[must_use]
    pub fn signed_volume(&self) -> f64 {
        let mut v = 0.0f64;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangle(t).map(|p| p.as_dvec3());
            v += a.dot(b.cross(c));
        }
        v / 6.0
    }

    /// Total surface area (f64 sums).
    #[must_use]
    pub fn surface_area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle(t).map(|p| p.as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// The same mesh with every triangle's winding reversed (normals flipped).
    #[must_use]
    pub fn flipped(&self) -> TriMesh {
        TriMesh {
            positions: self.positions.clone(),
            triangles: self.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect(),
        }
    }

    /// The same mesh with every position mapped by `f`. Fails if `f` produces a non-finite
    /// coordinate.
    pub fn map_positions(&self, f: impl Fn(Vec3) -> Vec3) -> Result<TriMesh> {
        TriMesh::new(
            self.positions.iter().map(|&p| f(p)).collect(),
            self.triangles.clone(),
        )
    }

    /// Concatenates meshes (indices offset), e.g. to build overlapping or multi-part test scenes.
    pub fn concat(meshes: &[&TriMesh]) -> Result<TriMesh> {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for m in meshes {
            let off = positions.len() as u32;
            positions.extend_from_slice(&m.positions);
            triangles.extend(m.triangles.iter().map(|t| t.map(|v| v + off)));
        }
        TriMesh::new(positions, triangles)
    }
}

/// What a loader read and what it skipped.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct LoadReport {
    /// File format: `obj`, `gltf`, `glb`, `stl` or `ply`.
    pub format: String,
    /// Polygons (OBJ and PLY faces, STL facets) or triangle primitives (glTF) that were read.
    pub primitives: usize,
    /// Polygons with more than three corners that were triangulated (OBJ, PLY, ASCII STL).
    pub polygons_triangulated: usize,
    /// Mesh instances placed by the scene graph (glTF; 0 for OBJ).
    pub instances: usize,
    /// Point and line elements or primitives that were ignored (no area, no distance field).
    pub skipped_primitives: usize,
    /// Human-readable notes about what was skipped or repaired.
    pub notes: Vec<String>,
}

/// The mesh file extensions [`load`] reads (lower case, without the dot).
pub const MESH_EXTENSIONS: &[&str] = &["obj", "gltf", "glb", "stl", "ply"];

/// True for a path whose extension is one of [`MESH_EXTENSIONS`] (any case).
#[must_use]
pub fn is_mesh_path(path: impl AsRef<Path>) -> bool {
    path.as_ref()
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| MESH_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// The error for a file whose extension is not a mesh format, naming the file:
/// "unsupported mesh format .fbx (supported: .obj .gltf .glb .stl .ply)".
#[must_use]
pub fn unsupported_format(path: impl AsRef<Path>) -> Error {
    Error::unsupported(&path, unsupported_format_detail(&path))
}

/// The detail of [`unsupported_format`], for callers that add to it.
#[must_use]
pub fn unsupported_format_detail(path: impl AsRef<Path>) -> String {
    let ext = match path.as_ref().extension() {
        Some(e) => format!(".{}", e.to_string_lossy()),
        None => "(no extension)".into(),
    };
    let list: Vec<String> = MESH_EXTENSIONS.iter().map(|e| format!(".{e}")).collect();
    format!(
        "unsupported mesh format {ext} (supported: {})",
        list.join(" ")
    )
}

/// Loads a mesh file, choosing the loader by extension (`.obj`, `.gltf`, `.glb`, `.stl`,
/// `.ply`, any case). Any other extension is refused by [`unsupported_format`].
pub fn load(path: impl AsRef<Path>) -> Result<(TriMesh, LoadReport)> {
    let path = path.as_ref();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "obj" => obj::load_obj(path),
        "gltf" | "glb" => gltf::load_gltf(path),
        "stl" => stl::load_stl(path),
        "ply" => ply::load_ply(path),
        _ => Err(unsupported_format(path)),
    }
}

/// The octahedron |x| + |y| + |z| = 1, outward: the unit tests' small closed mesh.
#[cfg(test)]
pub(crate) fn test_octahedron() -> TriMesh {
    let p = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let t = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    TriMesh::new(p, t).expect("valid octahedron")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tet() -> TriMesh {
        TriMesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
        .unwrap()
    }

    #[test]
    fn new_rejects_nan_out_of_range_and_empty() {
        let e = TriMesh::new(
            vec![Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y],
            vec![[0, 1, 2]],
        )
        .unwrap_err();
        assert!(matches!(e, Error::InvalidMesh { .. }));
        assert!(
            e.to_string().contains("vertex 1 has a NaN coordinate"),
            "{e}"
        );
        let e = TriMesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 3]]).unwrap_err();
        assert!(e.to_string().contains("triangle 0 uses vertex 3"), "{e}");
        let e = TriMesh::new(vec![Vec3::ZERO], vec![]).unwrap_err();
        assert!(e.to_string().contains("no triangles"), "{e}");
    }

    #[test]
    fn tetrahedron_volume_sign_follows_orientation() {
        let m = tet();
        assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-12);
        assert!((m.flipped().signed_volume() + 1.0 / 6.0).abs() < 1e-12);
    }
}
