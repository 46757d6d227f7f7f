//! Iso-surface extraction: triangle meshes back out of dense and narrow-band grids, watertight
//! and manifold by construction.
//!
//! The method ([`Method::Tetra`]) is marching tetrahedra on the Kuhn (Freudenthal) split of
//! every cell into six tetrahedra around its main diagonal (Kuhn 1960; the iso-surface use is
//! Doi & Koide 1991, "An efficient method of triangulating equi-valued surfaces by using
//! tetrahedral cells"). Why this and not the marching cubes table:
//!
//! - **Manifold by construction.** The split is the same in every cell, so neighbouring cells
//!   split their shared face along the same diagonal and the tetrahedra tile space. In each
//!   tetrahedron the sign pattern of its four samples has exactly one surface piece (a triangle
//!   or a quad); each face of a tetrahedron with mixed signs holds exactly one segment of it,
//!   shared with the one tetrahedron on the other side. So every edge of the output has exactly
//!   two triangles, in opposite directions, and every vertex a disk of triangles around it.
//!   No ambiguity table is needed (the marching cubes ambiguities are exactly what the
//!   tetrahedra resolve).
//! - **Vertices on the trilinear zero set.** A vertex lies on a lattice edge of the split: a
//!   cell edge (the trilinear interpolant is linear there: the root is exact), a face diagonal
//!   (quadratic along it) or the main diagonal (cubic). The vertex is the root of the grid's own
//!   trilinear interpolant along that segment, found by bisection in `f64`, so
//!   `grid.sample(vertex) == iso` up to `f32` rounding of the position.
//! - **Signs.** A sample is *inside* when `value < iso` and *outside* otherwise (a value equal
//!   to the iso value counts as outside; NaN too). A root that rounds onto a sample (a value at
//!   or within rounding of the iso value) is moved off it by one unit in the last place along
//!   the edge, so vertices are distinct and no triangle has zero area.
//! - **Orientation.** Every triangle is ordered so its normal points from the inside samples to
//!   the outside ones (outward for a field negative inside), decided from the integer lattice
//!   positions of the tetrahedron's corners, never from rounded vertex positions.
//! - **Closed at the grid box.** The lattice is padded by one virtual layer of outside samples
//!   (value `iso + voxel_size`), so a surface the box cuts is closed by a cap just outside the
//!   box. Vertices of such caps are not on any zero set; [`Extraction::cap_vertices`] counts
//!   them (none for a bake from a mesh's bounds, which pads the box).
//! - **Narrow band.** A sparse grid is a full lattice whose empty-brick samples carry only the
//!   brick's sign: cells are visited in blocks of 8³, and a block whose eight surrounding
//!   bricks are all empty with one sign (and, at the box, the same sign as the virtual layer)
//!   has no sign change and is skipped. Every other cell is extracted with the stored values,
//!   so a band grid gives the same triangles as the dense grid of the same samples and never a
//!   crack at a brick border.
//! - **Deterministic.** Blocks run in parallel (rayon); each vertex is keyed by its lattice
//!   edge and is a pure function of that edge's samples. The block holding cell `min(lo, n)` of
//!   an edge from padded sample `lo` owns its vertex (that cell has the edge, so the owner
//!   always makes it); ids run block by block, by key within a block, and triangles in block
//!   order, so the output is bit-identical for any thread count.

mod tetra;

use glam::Vec3;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::grid::DenseGrid;
use crate::grid::sparse::SparseGrid;
use crate::mesh::TriMesh;

/// How the surface is extracted. One method today; the enum leaves room for others (dual
/// contouring) without changing callers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Marching tetrahedra on the Kuhn split (see the module docs). Watertight and manifold on
    /// any grid; about twice the triangles of marching cubes.
    #[default]
    Tetra,
}

impl Method {
    /// Every method, by its command-line name.
    pub const ALL: [(&'static str, Method); 1] = [("tetra", Method::Tetra)];

    /// The command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Method::Tetra => "tetra",
        }
    }
}

/// What to extract.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ExtractOptions {
    /// The iso value (0 for the zero set of a signed distance grid).
    pub iso: f32,
    /// The method.
    pub method: Method,
}

impl Default for ExtractOptions {
    fn default() -> Self {
        ExtractOptions {
            iso: 0.0,
            method: Method::Tetra,
        }
    }
}

/// An extracted surface: shared vertices and outward triangles. May be empty (no sample on one
/// side of the iso value).
#[derive(Clone, Debug, PartialEq)]
pub struct Extraction {
    /// Vertex positions, world space; no two are equal.
    pub positions: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from the outside (`value >= iso`).
    pub triangles: Vec<[u32; 3]>,
    /// Vertices on the cap that closes the surface just outside the grid box (not on the zero
    /// set); 0 when the surface stays inside the box.
    pub cap_vertices: usize,
    /// Blocks of 8³ cells visited (the rest were skipped as sign-constant).
    pub blocks_visited: usize,
}

impl Extraction {
    /// True when there is no triangle.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The surface as a [`TriMesh`]; an error when it is empty (no surface at that iso value).
    pub fn to_mesh(&self) -> Result<TriMesh> {
        if self.triangles.is_empty() {
            return Err(Error::InvalidArgument(
                "the grid has no surface at this iso value (every sample is on one side)".into(),
            ));
        }
        TriMesh::new(self.positions.clone(), self.triangles.clone())
    }

    /// [`Extraction::to_mesh`], keeping the buffers instead of copying them.
    pub fn into_mesh(self) -> Result<TriMesh> {
        if self.triangles.is_empty() {
            return Err(Error::InvalidArgument(
                "the grid has no surface at this iso value (every sample is on one side)".into(),
            ));
        }
        TriMesh::new(self.positions, self.triangles)
    }
}

/// Extracts the iso-surface of a dense grid.
#[must_use]
pub fn extract_dense(grid: &DenseGrid, opts: &ExtractOptions) -> Extraction {
    let Method::Tetra = opts.method;
    tetra::extract(&tetra::DenseLattice::new(grid, opts.iso), opts.iso)
}

/// Extracts the iso-surface of a narrow-band grid, visiting only blocks near dense bricks.
/// Fails when `|iso|` exceeds `(band - sqrt 3) * voxel_size`, where the empty bricks' signs
/// no longer say on which side of the iso value their samples are.
pub fn extract_sparse(grid: &SparseGrid, opts: &ExtractOptions) -> Result<Extraction> {
    let Method::Tetra = opts.method;
    // A cell with a corner in an empty brick has every corner farther than
    // `(band - sqrt 3) * h` from the zero set, so iso values within that stay inside the band.
    let limit = (grid.band() - 3f32.sqrt()).max(0.0) * grid.spec().voxel_size;
    if opts.iso.is_nan() || opts.iso.abs() > limit {
        return Err(Error::InvalidArgument(format!(
            "iso value {} is outside the narrow band of this grid (|iso| must be at most {limit}, \
             band - sqrt(3) voxels): the band holds no samples there; extract from a dense grid",
            opts.iso
        )));
    }
    Ok(tetra::extract(
        &tetra::SparseLattice::new(grid, opts.iso),
        opts.iso,
    ))
}

/// Per-component topology of a closed surface, for reports.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ComponentTopology {
    /// Vertex-connected components.
    pub components: usize,
    /// Euler characteristic `V - E + F` of each component, largest component first.
    pub euler_characteristics: Vec<i64>,
    /// Genus `(2 - chi) / 2` of each component (same order), when every component is closed.
    pub genus: Option<Vec<i64>>,
}

impl ComponentTopology {
    /// From each component's Euler characteristic (largest component first); the genus when
    /// `closed` (every edge used twice).
    #[must_use]
    pub fn from_euler(euler_characteristics: Vec<i64>, closed: bool) -> Self {
        ComponentTopology {
            components: euler_characteristics.len(),
            genus: closed.then(|| euler_characteristics.iter().map(|x| (2 - x) / 2).collect()),
            euler_characteristics,
        }
    }
}

/// Splits a mesh into vertex-connected components and gives each one's Euler characteristic
/// and, when `closed` (every edge used twice), its genus. Components are ordered by triangle
/// count, largest first, ties by first triangle. Triangles with a repeated corner index are left
/// out, as [`crate::mesh::Topology`] leaves them out.
#[must_use]
pub fn component_topology(
    triangles: &[[u32; 3]],
    vertices: usize,
    closed: bool,
) -> ComponentTopology {
    ComponentTopology::from_euler(
        crate::mesh::topology::component_euler_characteristics(triangles, vertices),
        closed,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn component_topology_of_two_octahedra() {
        let o = crate::mesh::test_octahedron();
        let shifted = o.map_positions(|p| p + Vec3::splat(5.0)).unwrap();
        let m = TriMesh::concat(&[&o, &shifted]).unwrap();
        let t = component_topology(m.triangles(), m.num_vertices(), true);
        assert_eq!(t.components, 2);
        assert_eq!(t.euler_characteristics, vec![2, 2]);
        assert_eq!(t.genus, Some(vec![0, 0]));
    }
}
