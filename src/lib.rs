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
//! ## Example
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

pub mod aabb;
pub mod bake;
pub mod error;
pub mod grid;
pub mod march;
pub mod measure;
pub mod mesh;
pub mod query;
pub mod render;
pub mod sdf;
pub mod view;

pub use aabb::Aabb;
pub use error::{Error, Result};
