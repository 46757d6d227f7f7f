//! Exact unsigned distance at every sample of a box of grid samples, by 16-lane packet queries
//! (2 x 4 x 2 samples each) seeded with the previous packet's closest triangles.
//!
//! Seeds only tighten the initial bound: each sample's value is the smaller of the exact
//! distances to the seed triangles and to anything strictly closer that the search finds, i.e.
//! the minimum over all triangles, computed by the same lane kernel. Values therefore do not
//! depend on traversal order, seeding, packet grouping or thread count.
//!
//! The box is walked in tiles of [`TILE`] samples. Each tile's packets start their searches
//! from the tile's [`MeshBvh::frontier`](crate::query::bvh::MeshBvh::frontier) rather than the
//! root of the tree; it leaves out only nodes that cannot hold the closest triangle of any of
//! the tile's samples, so the values stay the same.
//!
//! A search within a limit (a closed mesh's band bricks) walks no tree per packet: the
//! triangles whose boxes come within the limit of the box are gathered once, and each packet
//! takes the minimum over them by the same kernel.

use glam::{UVec3, Vec3};

use crate::grid::GridSpec;
use crate::query::closest_point_triangle::closest_point_triangle;
use crate::query::packet::{Candidates, LANES, PacketClosest, PacketScratch, PointPacket};
use crate::query::{MeshSdf, QueryScratch};

/// Packet footprint in samples along x, y, z. Two along x, the direction packets follow one
/// another in, puts each packet's seeds (the previous packet's triangles) two samples away
/// instead of four: 6% to 8% faster distance passes at 128^3 than 4 x 2 x 2 (armadillo, the
/// bunny, the engine; beetle even), the same values.
pub const PACKET: UVec3 = UVec3::new(2, 4, 2);

/// Each lane's offset within its packet along x, y, z: x fastest over [`PACKET`].
const LANE_OFFSETS: [[usize; 3]; LANES] = {
    let mut o = [[0; 3]; LANES];
    let (px, py) = (PACKET.x as usize, PACKET.y as usize);
    let mut l = 0;
    while l < LANES {
        o[l] = [l % px, (l / px) % py, l / (px * py)];
        l += 1;
    }
    o
};

/// Samples per tile along x, y, z (a multiple of [`PACKET`]): one band brick.
pub const TILE: UVec3 = UVec3::new(8, 8, 8);

/// Most nodes a tile's searches start from. At 16, armadillo's band at 512³ computed 37%
/// fewer node bounds per packet (78.6 to 49.5; at 8 52.6, at 32 51.2, at 64 62.9: each start
/// costs every packet a bound).
const FRONTIER: usize = 16;

/// Reusable per-thread state.
#[derive(Default)]
pub struct UnsignedScratch {
    packet: PacketScratch,
    seeds: Vec<u32>,
    roots: Vec<u32>,
    query: QueryScratch,
    cands: Candidates,
    stack: Vec<u32>,
    axes: [Vec<f32>; 3],
}

impl UnsignedScratch {
    /// The triangles the last limited [`unsigned_box`] gathered, with their boxes: every
    /// triangle that comes within the limit of its box of samples.
    pub fn candidate_set(&self) -> &Candidates {
        &self.cands
    }
}

/// Computes the unsigned distance of every sample in the box `lo..hi` (sample coordinates,
/// exclusive upper end) into `out`, laid out x fastest over the box (`(hi - lo)` samples per
/// axis), and, if `tris` is given, the original index of each sample's closest triangle.
/// `lo`/`hi` must lie within the spec's dims.
///
/// With a `limit`, only triangles closer than it are searched for: a sample with none reads
/// `limit` itself (a lower bound of its distance) and, in `tris`, `u32::MAX`. Every sample
/// closer than `limit` gets the same exact distance as without one. Narrow bands need no
/// more (their samples beyond the band half-width are bounds). With a limit there is no tree
/// walk per packet: the triangles whose boxes come within the limit of the box are gathered
/// once ([`MeshBvh::candidates_near_box`](crate::query::bvh::MeshBvh::candidates_near_box))
/// and every packet takes the closest of them by the same lane kernel. Armadillo's band
/// bricks at 1024³ took 18.5 candidates per packet, 7 of them near enough to test.
pub fn unsigned_box(
    sdf: &MeshSdf,
    spec: &GridSpec,
    (lo, hi): (UVec3, UVec3),
    out: &mut [f32],
    mut tris: Option<&mut [u32]>,
    limit: Option<f32>,
    scratch: &mut UnsignedScratch,
) {
    let size = hi - lo;
    debug_assert_eq!(out.len(), (size.x * size.y * size.z) as usize);
    if let Some(limit) = limit {
        return limited_box(sdf, spec, (lo, hi), out, tris, limit, scratch);
    }
    scratch.seeds.clear();
    for tlo in steps(lo, hi, TILE) {
        let thi = (tlo + TILE).min(hi);
        tile_frontier(sdf, spec, tlo, thi, scratch);
        unsigned_tile(
            sdf,
            spec,
            (lo, size),
            (tlo, thi),
            out,
            tris.as_deref_mut(),
            scratch,
        );
    }
}

/// [`unsigned_box`] with a limit: the triangles whose boxes come within the limit of the
/// box are gathered once, and each packet takes the closest of them by the same lane kernel,
/// skipping those whose boxes are beyond the limit from the packet's.
fn limited_box(
    sdf: &MeshSdf,
    spec: &GridSpec,
    (lo, hi): (UVec3, UVec3),
    out: &mut [f32],
    mut tris: Option<&mut [u32]>,
    limit: f32,
    scratch: &mut UnsignedScratch,
) {
    let bvh = sdf.bvh();
    let packed = sdf.packed();
    let size = hi - lo;
    let limit2 = limit * limit;
    let a = spec.position(lo.x, lo.y, lo.z);
    let b = spec.position(hi.x - 1, hi.y - 1, hi.z - 1);
    bvh.candidates_near_box(a, b, limit2, &mut scratch.cands, &mut scratch.stack);
    // Each axis's sample coordinates, once per box: `GridSpec::position` component by
    // component, so the same values.
    for (ax, c) in scratch.axes.iter_mut().enumerate() {
        c.clear();
        c.extend((lo[ax]..hi[ax]).map(|i| spec.origin[ax] + spec.voxel_size * i as f32));
    }
    let last = size - UVec3::ONE;
    let (sx, sxy) = (size.x as usize, (size.x * size.y) as usize);
    let whole: [usize; LANES] = std::array::from_fn(|l| {
        let [x, y, z] = LANE_OFFSETS[l];
        x + sx * y + sxy * z
    });
    for UVec3 { x: i, y: j, z: k } in steps(UVec3::ZERO, size, PACKET) {
        let mut pk = PointPacket::default();
        let mut idx = [0usize; LANES];
        if (UVec3::new(i, j, k) + PACKET).cmple(size).all() {
            // A packet wholly inside the box (every one of a whole brick's): no clamping.
            let base = i as usize + sx * j as usize + sxy * k as usize;
            let (ax, ay, az) = (
                &scratch.axes[0][i as usize..i as usize + PACKET.x as usize],
                &scratch.axes[1][j as usize..j as usize + PACKET.y as usize],
                &scratch.axes[2][k as usize..k as usize + PACKET.z as usize],
            );
            for l in 0..LANES {
                let [x, y, z] = LANE_OFFSETS[l];
                pk.x[l] = ax[x];
                pk.y[l] = ay[y];
                pk.z[l] = az[z];
                idx[l] = base + whole[l];
            }
        } else {
            for (l, ix) in idx.iter_mut().enumerate() {
                let [x, y, z] = LANE_OFFSETS[l];
                let o = UVec3::new(i + x as u32, j + y as u32, k + z as u32);
                let UVec3 { x, y, z } = o.min(last);
                pk.x[l] = scratch.axes[0][x as usize];
                pk.y[l] = scratch.axes[1][y as usize];
                pk.z[l] = scratch.axes[2][z as usize];
                *ix = (x + size.x * (y + size.y * z)) as usize;
            }
        }
        let r = bvh.closest_among(packed, &pk, &scratch.cands, limit2);
        for (l, &i) in idx.iter().enumerate() {
            let t = r.tree_triangle[l];
            out[i] = if t == u32::MAX {
                limit
            } else {
                r.distance_squared[l].sqrt()
            };
        }
        if let Some(tr) = tris.as_deref_mut() {
            for (l, &i) in idx.iter().enumerate() {
                let t = r.tree_triangle[l];
                tr[i] = if t == u32::MAX {
                    u32::MAX
                } else {
                    bvh.tri_ids[t as usize]
                };
            }
        }
    }
}

/// The first corners of the blocks of `step` samples that tile `lo..hi`, x fastest.
fn steps(lo: UVec3, hi: UVec3, step: UVec3) -> impl Iterator<Item = UVec3> {
    (lo.z..hi.z).step_by(step.z as usize).flat_map(move |k| {
        (lo.y..hi.y).step_by(step.y as usize).flat_map(move |j| {
            (lo.x..hi.x)
                .step_by(step.x as usize)
                .map(move |i| UVec3::new(i, j, k))
        })
    })
}

/// The frontier of the tile `lo..hi` into `scratch.roots`: bounded by the largest distance
/// from the tile's corners to one triangle, the previous packet's first closest triangle
/// (a neighbour's), or for a box's first tile the one closest to the tile's centre. Left
/// empty (searches from the root) where that distance overflows.
fn tile_frontier(
    sdf: &MeshSdf,
    spec: &GridSpec,
    lo: UVec3,
    hi: UVec3,
    scratch: &mut UnsignedScratch,
) {
    let bvh = sdf.bvh();
    let a = spec.position(lo.x, lo.y, lo.z);
    let b = spec.position(hi.x - 1, hi.y - 1, hi.z - 1);
    let tri = match scratch.seeds.first() {
        Some(&t) => bvh.tris[t as usize],
        None => {
            let c = bvh.closest_point(0.5 * (a + b), &mut scratch.query);
            sdf.mesh().triangle(c.triangle as usize)
        }
    };
    let mut u2 = 0.0f32;
    for n in 0..8 {
        let q = Vec3::new(
            if n & 1 == 0 { a.x } else { b.x },
            if n & 2 == 0 { a.y } else { b.y },
            if n & 4 == 0 { a.z } else { b.z },
        );
        u2 = u2.max(closest_point_triangle(q, tri[0], tri[1], tri[2]).distance_squared);
    }
    // Against rounding of the corners' distances (the frontier's own bound is shrunk too).
    let u2 = u2 * (1.0 + 1e-3);
    if u2.is_finite() {
        bvh.frontier(a, b, u2, FRONTIER, &mut scratch.roots);
    } else {
        scratch.roots.clear();
    }
}

/// The packets of the tile `tlo..thi` of the box `(lo, size)`, searching from
/// `scratch.roots`.
fn unsigned_tile(
    sdf: &MeshSdf,
    spec: &GridSpec,
    (lo, size): (UVec3, UVec3),
    (tlo, thi): (UVec3, UVec3),
    out: &mut [f32],
    mut tris: Option<&mut [u32]>,
    scratch: &mut UnsignedScratch,
) {
    let bvh = sdf.bvh();
    let packed = sdf.packed();
    for UVec3 { x: i, y: j, z: k } in steps(tlo, thi, PACKET) {
        let mut pts = [Vec3::ZERO; LANES];
        let mut coords = [UVec3::ZERO; LANES];
        for (l, (pt, c)) in pts.iter_mut().zip(coords.iter_mut()).enumerate() {
            let l = l as u32;
            let s = UVec3::new(
                i + l % PACKET.x,
                j + (l / PACKET.x) % PACKET.y,
                k + l / (PACKET.x * PACKET.y),
            )
            .min(thi - UVec3::ONE);
            *c = s;
            *pt = spec.position(s.x, s.y, s.z);
        }
        let pk = PointPacket::from_points(&pts);
        let r = bvh.closest_packet_any_tie(
            packed,
            &pk,
            &scratch.seeds,
            &scratch.roots,
            f32::INFINITY,
            &mut scratch.packet,
        );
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
                    &[],
                    f32::INFINITY,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TriMesh;
    use crate::query::{SignMethod, closest_point_mesh_brute};

    /// The box searched from the root of the tree: one tile, no frontier.
    fn from_root(sdf: &MeshSdf, spec: &GridSpec, lo: UVec3, hi: UVec3) -> Vec<f32> {
        let size = hi - lo;
        let mut out = vec![0.0f32; (size.x * size.y * size.z) as usize];
        let mut scratch = UnsignedScratch::default();
        unsigned_tile(
            sdf,
            spec,
            (lo, size),
            (lo, hi),
            &mut out,
            None,
            &mut scratch,
        );
        out
    }

    #[test]
    fn frontier_tiles_give_the_values_of_searches_from_the_root() {
        let sphere = crate::mesh::shapes::icosphere(1.0, 3).unwrap();
        // Open: every seventh triangle gone; and the bundled bunny scan.
        let open = TriMesh::new(
            sphere.positions().to_vec(),
            sphere
                .triangles()
                .iter()
                .copied()
                .enumerate()
                .filter(|(t, _)| t % 7 != 3)
                .map(|(_, t)| t)
                .collect(),
        )
        .unwrap();
        let bunny = crate::mesh::load(concat!(env!("CARGO_MANIFEST_DIR"), "/data/bunny.obj"))
            .unwrap()
            .0;
        for (name, mesh) in [
            ("sphere", &sphere),
            ("open sphere", &open),
            ("bunny", &bunny),
        ] {
            let sdf = MeshSdf::new(mesh, SignMethod::FastWinding);
            let b = mesh.bounds();
            let h = b.diagonal() / 37.0;
            let spec =
                GridSpec::new(b.min - Vec3::splat(4.0 * h), h, UVec3::new(45, 43, 41)).unwrap();
            // Boxes that cut tiles short on every axis, and one far from the mesh.
            for (lo, hi) in [
                (UVec3::ZERO, UVec3::new(45, 43, 41)),
                (UVec3::new(3, 5, 7), UVec3::new(30, 22, 17)),
                (UVec3::new(40, 0, 38), UVec3::new(45, 43, 41)),
            ] {
                let size = hi - lo;
                let mut out = vec![0.0f32; (size.x * size.y * size.z) as usize];
                unsigned_box(
                    &sdf,
                    &spec,
                    (lo, hi),
                    &mut out,
                    None,
                    None,
                    &mut Default::default(),
                );
                let root = from_root(&sdf, &spec, lo, hi);
                for (s, (&a, &r)) in out.iter().zip(&root).enumerate() {
                    assert_eq!(a.to_bits(), r.to_bits(), "{name} {lo}..{hi} sample {s}");
                }
                // And the brute-force twin, on a subset.
                for s in (0..out.len()).step_by(23) {
                    let o = UVec3::new(
                        s as u32 % size.x,
                        (s as u32 / size.x) % size.y,
                        s as u32 / (size.x * size.y),
                    ) + lo;
                    let p = spec.position(o.x, o.y, o.z);
                    let d = closest_point_mesh_brute(sdf.mesh(), p).distance();
                    assert!(
                        (d - out[s]).abs() <= 1e-5 * b.diagonal(),
                        "{name} at {o}: {} vs {d}",
                        out[s]
                    );
                }
                // Searched within a limit: the same values below it, the limit at or above
                // it (and no closest triangle there).
                let limit = 2.5 * h;
                let mut bounded = vec![0.0f32; out.len()];
                let mut tris = vec![0u32; out.len()];
                unsigned_box(
                    &sdf,
                    &spec,
                    (lo, hi),
                    &mut bounded,
                    Some(&mut tris),
                    Some(limit),
                    &mut Default::default(),
                );
                let mut clamped = 0;
                for (s, (&a, &r)) in bounded.iter().zip(&out).enumerate() {
                    // (Within a rounding of the limit either answer is right.)
                    if tris[s] != u32::MAX {
                        assert_eq!(a.to_bits(), r.to_bits(), "{name} {lo}..{hi} sample {s}");
                        assert!(r <= limit * (1.0 + 1e-6), "{name} {lo}..{hi} sample {s}");
                    } else {
                        assert_eq!(a, limit, "{name} {lo}..{hi} sample {s}: {r}");
                        assert!(
                            r >= limit * (1.0 - 1e-6),
                            "{name} {lo}..{hi} sample {s}: {r}"
                        );
                        clamped += 1;
                    }
                }
                assert!(clamped > 0, "{name} {lo}..{hi}: nothing beyond the limit");
            }
        }
    }
}
