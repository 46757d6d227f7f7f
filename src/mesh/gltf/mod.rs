//! glTF 2.0 loading (`.gltf` and `.glb`): the scene's node hierarchy flattened into one
//! world-space triangle mesh.
//!
//! The JSON is read with the schema types of the `gltf` crate (`gltf::json`) but never through
//! `gltf::import` or its validation: `import` decodes every texture and fails on odd images, and
//! validation refuses files that are fine for geometry (POSITION accessors without min/max, the
//! allowed `KHR_mesh_quantization`, wrong min/max as in real exporters' output). Only the parts
//! that carry geometry are deserialised (accessors, buffer views, buffers, meshes, nodes,
//! scenes); materials, textures, images and animations are skipped unread, so a file with an
//! unusual material still loads. Everything else is done here and checked here:
//!
//! - the GLB container (header, chunks; unknown chunk types are ignored as the spec asks);
//! - buffers, loaded only when a placed primitive needs them: the GLB `BIN` chunk, base64 data
//!   URIs, and external files relative to the `.gltf` (URIs percent-decoded); nothing remote;
//! - accessors: any component type (normalized or not, so `KHR_mesh_quantization` positions
//!   work), `byteStride` and interleaving, unaligned offsets, sparse substitution, and every
//!   byte range checked against its buffer view and buffer *before* anything is allocated, so a
//!   huge declared count costs nothing unless the data is there;
//! - the scene: the default scene, else the first, else every parentless node; node transforms
//!   (matrix, or T * R * S) composed in `f64` from the JSON text parsed with correct rounding;
//!   a mesh used by several nodes is placed once per node; a node whose world transform has a
//!   negative determinant mirrors its mesh, so its triangles' winding is reversed to keep them
//!   facing out (glTF 2.0 spec, "Meshes": "the determinant of the node's global transform
//!   defines the winding order of that primitive"). Cycles, a node with two parents
//!   and absurd depth are errors, found without recursion;
//! - modes: triangle lists, strips (odd triangles flipped to keep one winding) and fans, indexed
//!   or not; points and lines are skipped and counted in the [`LoadReport`].
//!
//! World positions are computed in `f64` and rounded once to the `f32` of a [`TriMesh`]. The
//! rounding can weld vertices that differ by less than one `f32` step (parts that meet to
//! 1e-15); [`load_gltf_f64`] gives the unrounded positions for checking exactly that.
//!
//! The code is split by layer: `container` (GLB chunks, the JSON schema subset, versions and
//! extensions), `buffer` (buffers and URIs), `accessor` (typed, strided, sparse and
//! quantized accessor reading) and `scene` (node graph, transforms, primitives, strips and
//! fans, assembly).

mod accessor;
mod buffer;
mod container;
mod scene;

use std::path::Path;

use glam::DVec3;

use super::{LoadReport, TriMesh};
use crate::error::{Error, Result};
use scene::Scene;

/// Deepest node nesting accepted (root = depth 1). Real files stay below ~20; a deeper chain is
/// refused as malformed rather than walked.
pub const MAX_NODE_DEPTH: usize = 1024;

/// Most elements that the accessors without a `bufferView` that one file decodes may declare
/// together. Such an accessor is all zeros (plus sparse substitutions), so its size is not
/// backed by any data in the file: a hostile count would otherwise allocate without bound, and
/// one accessor read by many primitives would multiply it (each element costs about 70 bytes
/// through decoding and assembly; a 400-byte file naming a 2^24-element accessor from four
/// primitives took 2.9 GB). The budget is for the whole file, so a tiny file costs at most
/// about 70 MB this way.
pub const MAX_UNBACKED_ELEMENTS: u64 = 1 << 20;

/// A glTF scene flattened to world space in `f64`, before the rounding to `f32` that a
/// [`TriMesh`] stores. Same vertex and triangle order as [`load_gltf`].
#[derive(Clone, Debug)]
pub struct WorldMesh64 {
    /// World-space vertex positions.
    pub positions: Vec<DVec3>,
    /// Triangles as vertex index triples (winding already reversed for mirrored instances).
    pub triangles: Vec<[u32; 3]>,
    /// What was read and skipped.
    pub report: LoadReport,
}

/// Loads a `.gltf` or `.glb` file into one world-space mesh.
pub fn load_gltf(path: &Path) -> Result<(TriMesh, LoadReport)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let scene = Scene::read(path, &bytes)?;
    let (positions, triangles) = scene.assemble(|p| p.as_vec3())?;
    scene.check_not_empty(triangles.len())?;
    let mesh = TriMesh::new(positions, triangles).map_err(|e| e.with_path(path))?;
    Ok((mesh, scene.report))
}

/// Loads a `.gltf` or `.glb` file into world-space `f64` positions (no rounding to `f32`).
///
/// For checking a load against `f64` references and measuring what the `f32` rounding of
/// [`load_gltf`] changes; the baker itself uses [`load_gltf`]. The same checks apply, except
/// that the `f32` range is not checked.
pub fn load_gltf_f64(path: &Path) -> Result<WorldMesh64> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let scene = Scene::read(path, &bytes)?;
    let (positions, triangles) = scene.assemble(|p| p)?;
    scene.check_not_empty(triangles.len())?;
    Ok(WorldMesh64 {
        positions,
        triangles,
        report: scene.report,
    })
}
