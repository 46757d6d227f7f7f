//! Dense mesh bakes: the exact signed distance at every sample of a [`GridSpec`].
//!
//! Two passes. The distance pass computes the exact unsigned distance of every sample with
//! 16-lane packet queries, in parallel over slabs of eight z-layers (one tile). The sign pass
//! then follows the mesh's [`SignMethod`]: for the winding-number methods, by free-space regions (closed
//! meshes) or a winding-number lattice (open meshes), see [`super::sign`]; for pseudo-normals,
//! from each sample's closest feature; for ray parity, by scanlines along x, y and z with a
//! majority vote. Memory beyond the grid itself: nothing per sample for the winding methods on
//! closed meshes, one `f32` per sample for fast winding numbers on open meshes (the capped
//! path's copy of the distances), one `u32` per sample for pseudo-normals, one byte per sample
//! for ray parity.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use glam::{UVec3, Vec3};
use rayon::prelude::*;

use super::Progress;
use super::sign::{SignPath, SignStats, sign_by_winding};
use super::unsigned::{TILE, UnsignedScratch, unsigned_box};
use crate::grid::{DenseGrid, GridSpec, NO_RANGE, join_ranges, range_of};
use crate::query::closest_point_triangle::closest_point_triangle;
use crate::query::{MeshSdf, SignMethod};

/// What a bake did and how long each part took.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct BakeStats {
    /// Seconds in the distance pass.
    pub distance_seconds: f64,
    /// Seconds in the sign pass.
    pub sign_seconds: f64,
    /// The sign pass's counters.
    pub sign: SignStats,
    /// Samples with a negative value.
    pub inside_samples: u64,
    /// Samples whose value is NaN: none, unless a bug let one through.
    pub nan_samples: u64,
    /// The least and the greatest value (NaN ignored): [`crate::grid::min_max`] of the grid's
    /// values, taken as they are counted.
    pub value_range: (f32, f32),
}

/// Bakes the exact signed distance of `sdf`'s mesh at every sample of `spec`. Deterministic:
/// the same bits for any thread count. `progress` is called with (slabs done, slabs).
#[must_use]
pub fn bake_mesh(
    sdf: &MeshSdf,
    spec: &GridSpec,
    progress: Option<Progress<'_>>,
) -> (DenseGrid, BakeStats) {
    let d = spec.dims;
    let (nx, ny) = (d.x as usize, d.y as usize);
    // Slabs one tile thick: each tile's packets share its frontier (`unsigned_box`). Against
    // slabs one packet thick, the distance passes at 128^3 took 5% to 6% less (armadillo,
    // teapot; suzanne at 256^3 even).
    let slab_len = nx * ny * TILE.z as usize;
    let n = spec.num_samples() as usize;
    let mut values = vec![0.0f32; n];
    let want_tris = sdf.method() == SignMethod::PseudoNormal;
    let mut tris = if want_tris { vec![0u32; n] } else { Vec::new() };
    let slabs = n.div_ceil(slab_len) as u64;
    let done = AtomicU64::new(0);
    let t0 = Instant::now();
    let work = |(s, (vals, tr)): (usize, (&mut [f32], Option<&mut [u32]>)),
                scratch: &mut UnsignedScratch| {
        let k0 = s as u32 * TILE.z;
        let k1 = (k0 + TILE.z).min(d.z);
        unsigned_box(
            sdf,
            spec,
            (UVec3::new(0, 0, k0), UVec3::new(d.x, d.y, k1)),
            vals,
            tr,
            None,
            scratch,
        );
        if let Some(cb) = progress {
            cb(done.fetch_add(1, Ordering::Relaxed) + 1, slabs);
        }
    };
    if want_tris {
        values
            .par_chunks_mut(slab_len)
            .zip(tris.par_chunks_mut(slab_len))
            .enumerate()
            .for_each_init(UnsignedScratch::default, |sc, (s, (v, t))| {
                work((s, (v, Some(t))), sc)
            });
    } else {
        values
            .par_chunks_mut(slab_len)
            .enumerate()
            .for_each_init(UnsignedScratch::default, |sc, (s, v)| {
                work((s, (v, None)), sc)
            });
    }
    let distance_seconds = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let sign = match sdf.method() {
        SignMethod::Winding | SignMethod::FastWinding => {
            sign_by_winding(sdf, spec, &mut values, sdf.method())
        }
        SignMethod::PseudoNormal => sign_pseudo_normal(sdf, spec, &mut values, &tris),
        SignMethod::RayParity => sign_ray_parity(sdf, spec, &mut values),
    };
    let sign_seconds = t1.elapsed().as_secs_f64();
    // Counted, checked for NaN and their range taken in one read (which the CLI then need not
    // make again).
    let (inside_samples, nan_samples, value_range) = values
        .par_chunks(1 << 16)
        .map(|c| {
            let inside = c.iter().filter(|&&v| v < 0.0).count() as u64;
            let nan = c.iter().filter(|v| v.is_nan()).count() as u64;
            (inside, nan, range_of(c))
        })
        .reduce(
            || (0, 0, NO_RANGE),
            |a, b| (a.0 + b.0, a.1 + b.1, join_ranges(a.2, b.2)),
        );
    let grid = DenseGrid::new(*spec, values).expect("values sized from the spec");
    (
        grid,
        BakeStats {
            distance_seconds,
            sign_seconds,
            sign,
            inside_samples,
            nan_samples,
            value_range,
        },
    )
}

fn sign_pseudo_normal(
    sdf: &MeshSdf,
    spec: &GridSpec,
    values: &mut [f32],
    tris: &[u32],
) -> SignStats {
    values
        .par_iter_mut()
        .zip(tris.par_iter())
        .enumerate()
        .for_each(|(s, (v, &t))| {
            let c = spec.coords(s);
            let p = spec.position(c.x, c.y, c.z);
            let [a, b, cc] = sdf.mesh().triangle(t as usize);
            let tc = closest_point_triangle(p, a, b, cc);
            let mc = crate::query::MeshClosest {
                point: tc.point,
                distance_squared: tc.distance_squared,
                triangle: t,
                feature: tc.feature,
            };
            if sdf.is_inside(p, &mc, &mut Vec::new()) {
                *v = -*v;
            }
        });
    SignStats {
        path: SignPath::PerSample,
        winding_evaluations: 0,
        regions: 0,
    }
}

/// Ray parity by scanlines: one ray per grid row along each axis, from outside the grid; each
/// sample's parity is the number of crossings before it. Majority of the three axes.
fn sign_ray_parity(sdf: &MeshSdf, spec: &GridSpec, values: &mut [f32]) -> SignStats {
    let d = spec.dims;
    let mut votes = vec![0u8; values.len()];
    for axis in 0..3 {
        // One ray per row, the row's scanline as `MeshSdf::scanline_ray` defines it, so that
        // point queries cast the very same rays and agree with the bake.
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let (nu, nv, na) = (d[u], d[v], d[axis]);
        let row_votes: Vec<Vec<u32>> = (0..nu * nv)
            .into_par_iter()
            .map_init(Vec::new, |hits, r| {
                let (iu, iv) = (r % nu, r / nu);
                let mut start = UVec3::ZERO;
                start[u] = iu;
                start[v] = iv;
                let (origin, _) = sdf.scanline_ray(spec.position(start.x, start.y, start.z), axis);
                sdf.ray_hits(origin, Vec3::AXES[axis], hits);
                hits.sort_by(|a: &(f32, i32), b| a.0.total_cmp(&b.0));
                let mut odd = Vec::new();
                let mut h_i = 0;
                for ia in 0..na {
                    // The sample's real offset along the ray: the positions are rounded to
                    // f32 (coarsely far from the origin), so not `(ia + 1) * h`. Both
                    // coordinates are close, so the difference is exact.
                    let mut s = start;
                    s[axis] = ia;
                    let (_, t) = sdf.scanline_ray(spec.position(s.x, s.y, s.z), axis);
                    while h_i < hits.len() && hits[h_i].0 < t {
                        h_i += 1;
                    }
                    if h_i % 2 == 1 {
                        odd.push(spec.index(s.x, s.y, s.z) as u32);
                    }
                }
                odd
            })
            .collect();
        for idx in row_votes.into_iter().flatten() {
            votes[idx as usize] += 1;
        }
    }
    values
        .par_iter_mut()
        .zip(votes.par_iter())
        .for_each(|(x, &n)| {
            if n >= 2 {
                *x = -*x;
            }
        });
    SignStats {
        path: SignPath::PerSample,
        winding_evaluations: 0,
        regions: 0,
    }
}
