//! Baking fields and meshes into grids.
//!
//! [`bake_field`] samples any [`Sdf`] at every grid sample (the grid of an analytic shape, used to
//! measure pure grid error). [`dense::bake_mesh`] bakes the exact signed distance of a mesh.

#[doc(hidden)] // a kernel of the bake; public for the benches and tests, not an API
pub mod boundary;
pub mod caps;
pub mod dense;
pub mod options;
#[doc(hidden)] // a kernel of the bake; public for the benches and tests, not an API
pub mod sign;
pub mod sparse;
#[doc(hidden)] // a kernel of the bake; public for the benches and tests, not an API
pub mod unsigned;

use rayon::prelude::*;

pub use dense::{BakeStats, bake_mesh};
pub use options::{BakeDetail, BakeOptions, Baked, GridSize, bake, bake_with_progress};
pub use sparse::{SparseBakeStats, bake_mesh_sparse};

use crate::grid::{DenseGrid, GridSpec};
use crate::sdf::Sdf;

/// Progress hook for long operations: called with (work done, total work), from any thread.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Samples `field` at every sample of `spec`, in parallel over z-slices. Deterministic: each
/// value depends only on its own sample position.
#[must_use]
pub fn bake_field(field: &dyn Sdf, spec: &GridSpec, progress: Option<Progress<'_>>) -> DenseGrid {
    let nx = spec.dims.x as usize;
    let ny = spec.dims.y as usize;
    let nz = spec.dims.z as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let mut values = vec![0.0f32; spec.num_samples() as usize];
    values
        .par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(k, slice)| {
            let mut pts = Vec::with_capacity(nx);
            for j in 0..ny {
                pts.clear();
                pts.extend((0..nx).map(|i| spec.position(i as u32, j as u32, k as u32)));
                field.distance_batch(&pts, &mut slice[j * nx..(j + 1) * nx]);
            }
            if let Some(cb) = progress {
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                cb(d, nz);
            }
        });
    DenseGrid::new(*spec, values).expect("values sized from the spec")
}
