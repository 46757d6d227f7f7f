//! Exact unsigned distance at every sample of a box of grid samples, by 16-lane packet queries
//! (2 x 4 x 2 samples each) seeded with the previous packet's closest triangles.
//!
//! Seeds only tighten the initial bound: each sample's value is the smaller of the exact
//! distances to the seed triangles and to anything strictly closer that the search finds, i.e.
//! the minimum over all triangles, computed by the same lane kernel. Values therefore do not
//! depend on traversal order, seeding, packet grouping or thread count.

use glam::{UVec3, Vec3};

use crate::grid::GridSpec;
use crate::query::MeshSdf;
use crate::query::packet::{LANES, PacketClosest, PacketScratch, PointPacket};

/// Packet footprint in samples along x, y, z. Two along x, the direction packets follow one
/// another in, puts each packet's seeds (the previous packet's triangles) two samples away
/// instead of four: 6% to 8% faster distance passes at 128^3 than 4 x 2 x 2 (armadillo, the
/// bunny, the engine; beetle even), the same values.
pub const PACKET: UVec3 = UVec3::new(2, 4, 2);

/// Reusable per-thread state.
#[derive(Default)]
pub struct UnsignedScratch {
    packet: PacketScratch,
    seeds: Vec<u32>,
}

/// Computes the unsigned distance of every sample in the box `lo..hi` (sample coordinates,
/// exclusive upper end) into `out`, laid out x fastest over the box (`(hi - lo)` samples per
/// axis), and, if `tris` is given, the original index of each sample's closest triangle.
/// `lo`/`hi` must lie within the spec's dims.
pub fn unsigned_box(
    sdf: &MeshSdf,
    spec: &GridSpec,
    lo: UVec3,
    hi: UVec3,
    out: &mut [f32],
    mut tris: Option<&mut [u32]>,
    scratch: &mut UnsignedScratch,
) {
    let size = hi - lo;
    debug_assert_eq!(out.len(), (size.x * size.y * size.z) as usize);
    let bvh = sdf.bvh();
    let packed = sdf.packed();
    scratch.seeds.clear();
    let mut k = lo.z;
    while k < hi.z {
        let mut j = lo.y;
        while j < hi.y {
            let mut i = lo.x;
            while i < hi.x {
                let mut pts = [Vec3::ZERO; LANES];
                let mut coords = [UVec3::ZERO; LANES];
                for (l, (pt, c)) in pts.iter_mut().zip(coords.iter_mut()).enumerate() {
                    let l = l as u32;
                    let s = UVec3::new(
                        i + l % PACKET.x,
                        j + (l / PACKET.x) % PACKET.y,
                        k + l / (PACKET.x * PACKET.y),
                    )
                    .min(hi - UVec3::ONE);
                    *c = s;
                    *pt = spec.position(s.x, s.y, s.z);
                }
                let pk = PointPacket::from_points(&pts);
                let r =
                    bvh.closest_packet_any_tie(packed, &pk, &scratch.seeds, &mut scratch.packet);
                scratch.seeds.clear();
                for l in 0..LANES {
                    let c = coords[l] - lo;
                    let idx = (c.x + size.x * (c.y + size.y * c.z)) as usize;
                    let (d, t) = lane_result(sdf, &r, l, pts[l], &mut scratch.seeds);
                    out[idx] = d;
                    if let Some(tr) = tris.as_deref_mut() {
                        tr[idx] = t;
                    }
                }
                i += PACKET.x;
            }
            j += PACKET.y;
        }
        k += PACKET.z;
    }
}

/// Lane `l` of a packet result at point `p`: its exact distance and the original index of its
/// closest triangle, which joins `seeds` (the next packet's). Where nothing was closer than
/// infinity the squared distances overflowed f32 (points ~1e19 from the mesh): the closest
/// triangle is found on scaled coordinates, and seeds nothing (seeding triangle u32::MAX once
/// panicked, `sdfbake bake --voxel 1e30`).
fn lane_result(
    sdf: &MeshSdf,
    r: &PacketClosest,
    l: usize,
    p: Vec3,
    seeds: &mut Vec<u32>,
) -> (f32, u32) {
    let bvh = sdf.bvh();
    let (d2, t) = (r.distance_squared[l], r.tree_triangle[l]);
    if t == u32::MAX {
        let far = bvh.closest_point_far(p);
        return (far.distance_from(p), far.triangle);
    }
    if !seeds.contains(&t) {
        seeds.push(t);
    }
    (d2.sqrt(), bvh.tri_ids[t as usize])
}

/// Exact unsigned distances at scattered `points` (brick or group centres), sixteen
/// consecutive points to a packet query seeded with the previous packet's triangles, chunks
/// of packets in parallel: the same minimum over all triangles as [`unsigned_box`] computes
/// for grid samples, whatever the grouping. Consecutive points should be near each other.
#[must_use]
pub fn unsigned_at(sdf: &MeshSdf, points: &[Vec3]) -> Vec<f32> {
    use rayon::prelude::*;
    const CHUNK: usize = 64 * LANES;
    let bvh = sdf.bvh();
    let packed = sdf.packed();
    let mut out = vec![0.0f32; points.len()];
    out.par_chunks_mut(CHUNK)
        .zip(points.par_chunks(CHUNK))
        .for_each_init(UnsignedScratch::default, |scratch, (out, points)| {
            scratch.seeds.clear();
            for (o, p) in out.chunks_mut(LANES).zip(points.chunks(LANES)) {
                // A short last packet repeats its last point.
                let pts: [Vec3; LANES] = std::array::from_fn(|l| p[l.min(p.len() - 1)]);
                let r = bvh.closest_packet_any_tie(
                    packed,
                    &PointPacket::from_points(&pts),
                    &scratch.seeds,
                    &mut scratch.packet,
                );
                scratch.seeds.clear();
                for (l, o) in o.iter_mut().enumerate() {
                    *o = lane_result(sdf, &r, l, pts[l], &mut scratch.seeds).0;
                }
            }
        });
    out
}
