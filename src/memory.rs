//! Memory estimates made before large allocations, next to the limit they are checked against,
//! so a bake, render or sample set that would not fit is refused with what to change instead of
//! being killed by the system half way.

use crate::error::{Error, Result};
use crate::grid::GridSpec;
use crate::grid::sparse::brick_dims;
use crate::mesh::TriMesh;
use crate::query::SignMethod;

/// Bytes per triangle of the structures a mesh query builds (BVH, oriented boxes, packed
/// triangles, winding-number moments, orientation repair), rounded up.
pub const BYTES_PER_TRIANGLE: u64 = 600;

/// Bytes of memory the system reports as available (Linux `MemAvailable`), if known.
#[must_use]
pub fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// The limit work is held to: `max_bytes` when given, else 80% of the available memory (no
/// limit where the system does not say).
#[must_use]
pub fn limit(max_bytes: Option<u64>) -> u64 {
    max_bytes.unwrap_or_else(|| available().map_or(u64::MAX, |a| a / 10 * 8))
}

/// Refuses work that needs more than [`limit`]`(max_bytes)`: an [`Error::TooLarge`] naming
/// `what`, both sizes in MiB, and `hint` (what to change), if given.
pub fn check(needed: u64, max_bytes: Option<u64>, what: &str, hint: &str) -> Result<()> {
    let limit = limit(max_bytes);
    if needed > limit {
        let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
        return Err(Error::TooLarge(format!(
            "{what} needs about {:.1} MiB, more than the limit of {:.1} MiB{}",
            mib(needed),
            mib(limit),
            if hint.is_empty() {
                String::new()
            } else {
                format!("; {hint}")
            }
        )));
    }
    Ok(())
}

/// Peak bytes of a dense mesh bake of `spec`: the grid, the per-sample extras of the sign
/// method (nearest-triangle ids for pseudo-normals, a parity byte for ray parity, the capped
/// sign path's copy of the distances for the fast winding number), the EXR
/// writer's copy of the values when `exr_copy`, the sign pass's per-row region labels, and the
/// mesh's own structures.
#[must_use]
pub fn dense_bake_bytes(spec: &GridSpec, mesh: &TriMesh, sign: SignMethod, exr_copy: bool) -> u64 {
    let extra = match sign {
        SignMethod::PseudoNormal => 4,
        SignMethod::RayParity => 1,
        // The capped path of open meshes works on a copy of the distances.
        SignMethod::FastWinding => 4,
        SignMethod::Winding => 0,
    };
    let writer = if exr_copy { 4 } else { 0 };
    let rows = spec.dims.y as u64 * spec.dims.z as u64;
    spec.num_samples().saturating_mul(4 + extra + writer)
        + rows * 64
        + mesh.num_triangles() as u64 * BYTES_PER_TRIANGLE
}

/// Peak bytes of a narrow-band bake of `spec` with a band of `band` voxels: band samples
/// (about the surface area over h², times the band's width and the bricks' rounding, never more
/// than the grid), one entry per brick elsewhere, and the mesh's structures.
#[must_use]
pub fn sparse_bake_bytes(spec: &GridSpec, mesh: &TriMesh, band: f32) -> u64 {
    let h = spec.voxel_size as f64;
    let band_samples = ((mesh.surface_area() / (h * h)) * (2.0 * band as f64 + 8.0) * 2.0)
        .min(spec.num_samples() as f64) as u64;
    let b = brick_dims(spec.dims);
    let bricks = b.x as u64 * b.y as u64 * b.z as u64;
    band_samples * 5 + bricks * 16 + mesh.num_triangles() as u64 * BYTES_PER_TRIANGLE
}
