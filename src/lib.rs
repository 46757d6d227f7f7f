//! # sdfbake
//!
//! Turns triangle meshes into signed distance fields on voxel grids, renders those grids, and
//! measures how much truth each step loses.
//!
//! ## Pipeline
//!
//! ```text
//! mesh   -> query (closest point, winding number, over an obvhs BVH) -> bake -> grid -> march -> render
//!                                         sdf (analytic fields)  ----^            ^
//!                                         measure (error, speed) reads grid, sdf, march
//! ```
//!
//! ## Conventions
//!
//! - Distances are `f32` in mesh units, **negative inside**, positive outside.
//! - Grid sample `[i, j, k]` sits at `origin + voxel_size * (i, j, k)`: samples are voxel
//!   centres. Storage is x fastest ([`grid::GridSpec::index`]).
//! - Kernels never fail and never do IO; errors ([`Error`]) come only from loading, file IO and
//!   configuration checks. The library never prints: long work reports through a progress hook.
//!
//! ## The everyday path
//!
//! Load a mesh (OBJ, glTF, GLB), bake it, save the grid; the file name picks the format
//! (`.sdfb` native, `.npy` with a `.npy.json` sidecar, `.exr`):
//!
//! ```
//! # fn main() -> sdfbake::Result<()> {
//! # let dir = tempfile::tempdir().unwrap();
//! let mesh = sdfbake::load_mesh("data/bunny.obj")?;
//! let baked = sdfbake::bake(&mesh, &sdfbake::BakeOptions::res(32))?;
//! baked.save(dir.path().join("bunny.sdfb"))?;
//!
//! // The grid reads back bit for bit; sampling is trilinear, negative inside.
//! let grid = sdfbake::load_grid(dir.path().join("bunny.sdfb"))?;
//! assert_eq!(grid.to_dense().values(), baked.grid.to_dense().values());
//! let centre = mesh.bounds().center();
//! println!("distance at the box centre: {}", grid.sample(centre));
//! # Ok(()) }
//! ```
//!
//! [`BakeOptions`] holds every default in one place (128 samples on the longest axis, two
//! voxels of padding, a dense grid, [`SignMethod::FastWinding`], every core); a narrow band is
//! `BakeOptions::res(512).band(3.0)`. Signed distances at arbitrary points are [`query()`], or
//! [`MeshSdf`] for repeated queries against one mesh.
//!
//! ## Any field
//!
//! ```
//! use glam::{UVec3, Vec3};
//! use sdfbake::grid::GridSpec;
//! use sdfbake::sdf::Sdf;
//!
//! // Any field can be baked; here, the exact distance to a unit sphere.
//! struct Ball;
//! impl Sdf for Ball {
//!     fn distance(&self, p: Vec3) -> f32 { p.length() - 1.0 }
//! }
//! let spec = GridSpec::new(Vec3::splat(-1.5), 0.1, UVec3::splat(31)).unwrap();
//! let grid = sdfbake::bake::bake_field(&Ball, &spec, None);
//! // Trilinear sampling of the grid is close to the field near the surface.
//! assert!((grid.sample(Vec3::new(1.02, 0.0, 0.0)) - 0.02).abs() < 0.01);
//! ```
//!
//! ## Features
//!
//! `cli` (default) builds the `sdfbake` binary and its dependencies (clap, indicatif, anyhow);
//! `plot` (default, implied by `cli`) the PNG plots of [`measure::plot`]. A library-only user
//! takes `default-features = false`.

pub mod aabb;
pub mod bake;
pub mod error;
pub mod extract;
pub mod files;
pub mod grid;
pub mod march;
pub mod measure;
pub mod memory;
pub mod mesh;
pub mod query;
pub mod render;
pub mod sdf;
pub mod view;

pub use aabb::Aabb;
pub use bake::{BakeOptions, Baked, GridSize, bake};
pub use error::{Error, Result};
pub use files::{check_writable, write_atomic};
pub use grid::io::{GridFormat, GridMeta, ValueType};
pub use grid::sparse::SparseGrid;
pub use grid::{DenseGrid, Grid, GridSpec};
pub use mesh::TriMesh;
pub use query::{MeshSdf, SignMethod};
pub use sdf::Sdf;

use std::path::Path;

/// Loads a mesh file (`.obj`, `.gltf`, `.glb`) as one world-space triangle mesh, validated
/// (finite coordinates, indices in range, at least one triangle). [`mesh::load`] also returns
/// what was skipped and noted on the way.
pub fn load_mesh(path: impl AsRef<Path>) -> Result<TriMesh> {
    mesh::load(path).map(|(m, _)| m)
}

/// Reads a grid file of any format (recognised by its first bytes, not its name), keeping a
/// narrow-band grid sparse.
pub fn load_grid(path: impl AsRef<Path>) -> Result<Grid> {
    grid::io::load_any(path).map(|(g, _)| g)
}

/// Signed distances (negative inside) from `mesh` at `points`, signed by `sign`: one
/// [`MeshSdf`] built for the batch, then queried in parallel. Points must be finite.
///
/// ```
/// use glam::Vec3;
/// let mesh = sdfbake::mesh::shapes::icosphere(1.0, 3)?;
/// let d = sdfbake::query(&mesh, &[Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0)], Default::default())?;
/// assert!(d[0] < 0.0 && (d[1] - 1.0).abs() < 0.01);
/// # Ok::<(), sdfbake::Error>(())
/// ```
pub fn query(mesh: &TriMesh, points: &[glam::Vec3], sign: SignMethod) -> Result<Vec<f32>> {
    if let Some(i) = points.iter().position(|p| !p.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "query point {i} is not finite: {}",
            points[i]
        )));
    }
    let mut out = vec![0.0f32; points.len()];
    let options = query::SignOptions {
        method: sign,
        ..Default::default()
    };
    MeshSdf::prepare_and_query(mesh, options, points, &mut out, None);
    Ok(out)
}

/// README.md's Rust examples, compiled and run as doctests so the README cannot drift from the
/// API.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
