//! Narrow-band sparse bakes: exact values only in bricks near the surface, sign and a lower
//! bound everywhere else, at a cost proportional to the band rather than to the grid.
//!
//! 1. **Activation, driven by triangles.** A brick is dense when some triangle comes within
//!    `band` voxels of its region: each triangle visits only the bricks its padded box touches,
//!    and keeps a brick when the distance from the region's centre to the triangle is at most
//!    `band * h` plus the region's half diagonal. For open meshes, bricks where the winding
//!    number may cross 1/2 away from the surface (across a hole) are made dense too: the winding
//!    number is evaluated at the brick corners, and a brick whose corners do not all agree with
//!    a margin is stored in full.
//! 2. **Distances** of the dense bricks' samples, exactly as the dense bake computes them
//!    (16-lane packets), so band values equal a dense bake's bit for bit. On closed meshes the
//!    searches look only for triangles closer than the clamp ([`band_clamp`], one voxel past
//!    the band): a sample with none reads the clamp itself, a lower bound, as a narrow-band
//!    level set stores it. Those triangles are gathered once per brick and every packet takes
//!    the closest of them, without a tree walk; the same list counts the crossings of each
//!    pocket's way out (step 4) while the brick is at hand. Open meshes
//!    keep every stored sample exact: across a hole their sign jumps where no surface is,
//!    and a clamped value there would move the interpolant's zero (beetle's band at 256³
//!    then rendered 4 false hits).
//! 3. **Bounds of the empty bricks**: the exact distance at the region's centre for empty
//!    bricks within four bricks of the band (renderers' shadow and occlusion samples land there),
//!    and farther out the exact distance at the centre of the group of 4x4x4 bricks less the
//!    distance between the centres (a lower bound by the 1-Lipschitz property); never below what
//!    activation guarantees (the band plus the radius of the ball inscribed in the region). The
//!    centres' distances are packet queries too, sixteen neighbouring centres to a traversal
//!    (scalar queries were a tenth of armadillo's band at 1024).
//! 4. **Signs.** Closed meshes: regions of free space, as in the dense bake, but over bricks:
//!    empty bricks (one node per run of them along x) join their empty neighbours and every
//!    dense-brick region touching them (the edge from a band sample to an empty brick's sample
//!    is always free, since the latter is at least `band >= 2` voxels from the surface); dense
//!    bricks are labelled inside and joined
//!    across their faces. One winding number per region, at its point farthest from the
//!    surface. Open meshes: empty bricks take the sign their agreeing corners gave. Band samples
//!    (fast winding) go through caps over the holes ([`super::caps`]): one winding number of
//!    mesh plus caps per brick, at its region farthest from both, gives that region's integer
//!    `k`; the brick's other free-space regions get theirs from it by the signed crossings of
//!    mesh and caps on the segment between the regions' representatives (mesh plus caps is
//!    closed, so the integer changes only there, by exactly one per crossing). A sample is
//!    inside by `k` alone where the caps' winding number is bounded small over its brick, by
//!    `k - w_caps` where that is clear of 1/2, and by its own winding number elsewhere. Where the
//!    caps reach nearly every band brick (a hole as large as the mesh), or with exact winding
//!    numbers, a band sample takes its brick's nearest corner's winding number (from
//!    activation) less the signed crossings on the way, where the boundary's field bounds the
//!    drift over the brick and the value is clear of 1/2 by the drift, the corner's error and
//!    a margin (the dense lattice path's rule), and is evaluated on its own elsewhere.
//!
//! Nothing touches all N³ samples: the work is the band's samples plus one number per brick.

use std::time::Instant;

use glam::{UVec3, Vec3};
use rayon::prelude::*;

use super::Progress;
use super::boundary::BoundaryField;
use super::caps::Caps;
use super::sign::{
    CapEvals, CapRegion, SecondOrder, caps_bound_fine, caps_bound_over, carry_drift,
    carry_from_farthest, carry_to, fine_index, mostly_near_caps,
};
use super::sign::{corners_unclear, find, union, winding, windings, windings_at};
use super::unsigned::{UnsignedScratch, unsigned_at, unsigned_box};
use crate::aabb::Aabb;
use crate::error::{Error, Result};
use crate::grid::sparse::{
    BRICK, BRICK_SAMPLES, EMPTY_FLAG, MIN_BAND, SparseGrid, SparseParts, band_clamp, brick_dims,
    brick_region,
};
use crate::grid::{GridSpec, NO_RANGE, join_ranges, min_max, range_of};
use crate::query::bvh::BOUND_SLACK;
use crate::query::closest_point_triangle::closest_point_triangle;
use crate::query::packet::Candidates;
use crate::query::ray_triangle::RayShear;
use crate::query::{MeshSdf, SignMethod};

/// What a sparse bake did.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct SparseBakeStats {
    /// Seconds choosing the dense bricks.
    pub activate_seconds: f64,
    /// Seconds computing the dense bricks' distances and the empty bricks' bounds.
    pub distance_seconds: f64,
    /// Seconds signing.
    pub sign_seconds: f64,
    /// Bricks stored in full.
    pub dense_bricks: u64,
    /// Bricks reduced to sign and bound.
    pub empty_bricks: u64,
    /// Samples in dense bricks.
    pub band_cells: u64,
    /// Winding numbers evaluated.
    pub winding_evaluations: u64,
    /// Samples with a negative value among the band cells.
    pub inside_band_cells: u64,
    /// The least and the greatest value the grid stores (band bricks, their padding and the
    /// empty bricks' signed bounds): [`crate::grid::min_max`] of its brick values and of its
    /// empty bounds, taken while the bake reads them anyway.
    pub value_range: (f32, f32),
}

/// Winding-number margin around 1/2 for an empty brick's corners.
const CORNER_MARGIN: f64 = 0.1;
/// Relative margin of the free-edge test (as in the dense bake).
const FREE_MARGIN: f32 = 1e-4;
/// At most this many winding numbers of a closed mesh's band are taken exactly (O(triangles)
/// each) rather than by a winding tree built for them: the tree costs about as much as 16
/// exact evaluations (armadillo: 21 ms against 1.3 ms each), whatever the mesh's size.
const FEW_WINDINGS: usize = 16;
/// Bricks per edge of a bound group.
const GROUP: u32 = 4;
/// Empty bricks within this many bricks of a dense one get an exact centre distance: 32
/// voxels, as far as a renderer's occlusion samples reach at 256 (0.13 of the scene) and
/// beyond the width of its penumbrae. Shading reads these distances
/// ([`SparseGrid::sample_and_estimate`]); with 2 bricks a tenth of the bunny's shaded pixels
/// at 256 differed from the dense grid's, with 4 none do, at no measurable cost to the bake
/// (armadillo 512³: the exact queries are few against the band's samples).
const NEAR: u32 = 4;

/// A region inside the band without empty space in it: its root, its representative sample,
/// and how that sample's winding number is found.
type Pocket = (u32, UVec3, Via);

/// How a pocket's representative gets its winding number.
#[derive(Clone, Copy, Debug)]
enum Via {
    /// Already known: a neighbour's in known space plus the crossings between them, counted
    /// when the brick was baked.
    Known(f64),
    /// From a neighbour sample in known space (its root, its coordinates) and the crossings.
    Through(u32, UVec3),
    /// An evaluation of its own.
    Own,
}

/// A band label's way out, found while its brick is baked (closed meshes): (label, slot of a
/// neighbour in another label of the same brick, that label, the signed crossings of the
/// one-voxel segment from the label's farthest sample to it).
type LabelVia = (u16, u16, u16, i32);

/// A dense brick during the bake: its coordinates and, for closed meshes, the local free-space
/// label of each real sample. Its samples (`BRICK`³ slots) live in the bake's one band buffer,
/// at the brick's slot, so the finished grid takes them without a copy.
struct DenseBrick {
    coords: UVec3,
    labels: Vec<u16>,
    /// Per label: (slot of its sample farthest from the surface, that distance).
    label_best: Vec<(u16, f32)>,
    /// The least distance of its samples (closed meshes).
    nearest: f32,
    /// Closed meshes: the tree-order triangles within the clamp of its samples, from the
    /// distance search (a superset of those any segment between its samples and their
    /// neighbours crosses).
    near_tris: Vec<u32>,
    /// Closed meshes: for labels whose farthest sample is under a voxel from the surface (the
    /// pockets, nearly always), a way out to another label ([`LabelVia`]), in label order.
    vias: Vec<LabelVia>,
}

/// What a bake reports of a dense brick's signed values: its samples, those inside, whether
/// any slot is NaN, and the range over its slots.
#[derive(Clone, Copy)]
struct BrickTally {
    cells: u64,
    inside: u64,
    nan: bool,
    range: (f32, f32),
}

impl BrickTally {
    const NONE: BrickTally = BrickTally {
        cells: 0,
        inside: 0,
        nan: false,
        range: NO_RANGE,
    };

    /// The tally of the brick at brick coordinates `coords` of a grid of `dims` samples.
    fn of(values: &[f32], coords: UVec3, dims: UVec3) -> BrickTally {
        let lo = coords * BRICK;
        let size = (((coords + UVec3::ONE) * BRICK).min(dims)) - lo;
        let inside = if size == UVec3::splat(BRICK) {
            values.iter().filter(|&&v| v < 0.0).count() as u64
        } else {
            // A brick at the grid's end: its padding slots are not samples.
            (0..BRICK_SAMPLES as u32)
                .filter(|&l| slot_coords(l as usize).cmplt(size).all() && values[l as usize] < 0.0)
                .count() as u64
        };
        BrickTally {
            cells: (size.x * size.y * size.z) as u64,
            inside,
            nan: values.iter().any(|v| v.is_nan()),
            range: range_of(values),
        }
    }

    fn join(self, o: BrickTally) -> BrickTally {
        BrickTally {
            cells: self.cells + o.cells,
            inside: self.inside + o.inside,
            nan: self.nan || o.nan,
            range: join_ranges(self.range, o.range),
        }
    }
}

/// Bakes `sdf`'s mesh into a narrow-band grid on `spec` with a band of `band` voxels (at least
/// [`MIN_BAND`]). Deterministic for any thread count. Signs by the mesh's method when it is a
/// winding-number method; pseudo-normal and ray-parity signs are for dense bakes and are refused.
pub fn bake_mesh_sparse(
    sdf: &MeshSdf,
    spec: &GridSpec,
    band: f32,
    progress: Option<Progress<'_>>,
) -> Result<(SparseGrid, SparseBakeStats)> {
    if !(band.is_finite() && band >= MIN_BAND) {
        return Err(Error::InvalidArgument(format!(
            "--band {band}: a narrow band must be at least {MIN_BAND} voxels wide"
        )));
    }
    let method = sdf.method();
    if !matches!(method, SignMethod::Winding | SignMethod::FastWinding) {
        return Err(Error::InvalidArgument(format!(
            "narrow-band bakes sign by winding numbers; --sign {method} is available for dense bakes"
        )));
    }
    let report = |d: u64| {
        if let Some(cb) = progress {
            cb(d, 4);
        }
    };
    let dims = spec.dims;
    let h = spec.voxel_size;
    let bdims = brick_dims(dims);
    let nb = (bdims.x * bdims.y * bdims.z) as usize;
    let bidx = |c: UVec3| {
        c.x as usize + bdims.x as usize * (c.y as usize + bdims.y as usize * c.z as usize)
    };
    let bcoords = |b: usize| {
        let (bx, by) = (bdims.x as usize, bdims.y as usize);
        UVec3::new(
            (b % bx) as u32,
            ((b / bx) % by) as u32,
            (b / (bx * by)) as u32,
        )
    };
    let region_box = |c: UVec3| {
        let (lo, hi) = brick_region(dims, c);
        Aabb::new(
            spec.origin + lo.as_vec3() * h,
            spec.origin + hi.as_vec3() * h,
        )
    };
    let closed = sdf.is_closed();
    if !closed {
        // The corners' winding numbers below are many: the tree a field prepared for few
        // deferred (`MeshSdf::for_bake`) is built now. A closed mesh's band evaluates one per
        // region of free space and needs none.
        sdf.prepare_winding_numbers();
    }
    // Brick corners (open meshes): `cd` per axis, x fastest; corner `c` is the sample at the
    // lowest corner of brick `c`'s region, clamped to the grid.
    let cd = bdims + UVec3::ONE;
    let corner_coords = |n: usize| {
        UVec3::new(
            n as u32 % cd.x,
            (n as u32 / cd.x) % cd.y,
            n as u32 / (cd.x * cd.y),
        )
    };
    let corner_sample = |c: UVec3| (c * BRICK).min(dims - UVec3::ONE);

    // 1. Activation.
    let t0 = Instant::now();
    let reach = band * h;
    let words = nb.div_ceil(64);
    let tris = &sdf.bvh().tris;
    let mut active = tris
        .par_chunks(2048)
        .map(|chunk| {
            let mut bits = vec![0u64; words];
            for &[a, b, c] in chunk {
                let tb = Aabb::from_points([a, b, c]);
                let lo = ((tb.min - spec.origin) / h - Vec3::splat(band)).max(Vec3::ZERO);
                let hi = ((tb.max - spec.origin) / h + Vec3::splat(band))
                    .min((dims - UVec3::ONE).as_vec3());
                if lo.cmpgt(hi).any() {
                    continue; // the triangle's band lies outside the grid
                }
                let bmin = ((lo / BRICK as f32).ceil() - Vec3::ONE)
                    .max(Vec3::ZERO)
                    .as_uvec3();
                let bmax = (hi / BRICK as f32)
                    .floor()
                    .as_uvec3()
                    .min(bdims - UVec3::ONE);
                for bz in bmin.z..=bmax.z {
                    for by in bmin.y..=bmax.y {
                        for bx in bmin.x..=bmax.x {
                            let bc = UVec3::new(bx, by, bz);
                            let i = bidx(bc);
                            if bits[i / 64] & (1 << (i % 64)) != 0 {
                                continue;
                            }
                            let r = region_box(bc);
                            let lim = reach + 0.5 * r.diagonal();
                            if closest_point_triangle(r.center(), a, b, c).distance_squared
                                <= lim * lim
                            {
                                bits[i / 64] |= 1 << (i % 64);
                            }
                        }
                    }
                }
            }
            bits
        })
        .reduce(
            || vec![0u64; words],
            |mut x, y| {
                for (a, b) in x.iter_mut().zip(y) {
                    *a |= b;
                }
                x
            },
        );
    let is_active = |bits: &[u64], i: usize| bits[i / 64] & (1 << (i % 64)) != 0;
    let mut evaluations = 0u64;
    // Open meshes: winding numbers at the brick corners; bricks that may straddle 1/2 are dense,
    // the others take their corners' sign.
    let mut corner_inside: Vec<bool> = Vec::new();
    // The corners' winding numbers, kept for carrying to band samples (open meshes).
    let mut corner_w: Vec<f64> = Vec::new();
    if !closed {
        let ncorner = (cd.x * cd.y * cd.z) as usize;
        let corner = |n: usize| {
            let s = corner_sample(corner_coords(n));
            spec.position(s.x, s.y, s.z)
        };
        let w = windings_at(sdf, method, ncorner, corner, CORNER_MARGIN);
        evaluations += ncorner as u64;
        corner_inside = vec![false; nb];
        corner_w = w;
        let w = &corner_w;
        for b in 0..nb {
            let c = bcoords(b);
            let ws: Vec<f64> = (0..8u32)
                .map(|n| {
                    let o = c + UVec3::new(n & 1, (n >> 1) & 1, (n >> 2) & 1);
                    w[(o.x + cd.x * (o.y + cd.y * o.z)) as usize]
                })
                .collect();
            let all_in = ws.iter().all(|&x| x > 0.5 + CORNER_MARGIN);
            let all_out = ws.iter().all(|&x| x < 0.5 - CORNER_MARGIN);
            if all_in || all_out {
                corner_inside[b] = all_in;
            } else {
                active[b / 64] |= 1 << (b % 64);
            }
        }
    }
    let dense_ids: Vec<usize> = (0..nb).filter(|&b| is_active(&active, b)).collect();
    let mut slot_of = vec![u32::MAX; nb];
    for (s, &b) in dense_ids.iter().enumerate() {
        slot_of[b] = s as u32;
    }
    let activate_seconds = t0.elapsed().as_secs_f64();
    report(1);

    // 2. Distances of the dense bricks, and their local free-space labels.
    let t1 = Instant::now();
    let free = |a: f32, b: f32| a + b > h * (1.0 + FREE_MARGIN);
    // Closed meshes: samples beyond the band read the floor (see the module docs).
    let limit = closed.then(|| band_clamp(band, h));
    let mut band_values = vec![0.0f32; dense_ids.len() * BRICK_SAMPLES];
    let mut dense: Vec<DenseBrick> = band_values
        .par_chunks_mut(BRICK_SAMPLES)
        .zip(dense_ids.par_iter())
        .map_init(UnsignedScratch::default, |scratch, (values, &b)| {
            let c = bcoords(b);
            let lo = c * BRICK;
            let hi = ((c + UVec3::ONE) * BRICK).min(dims);
            let size = hi - lo;
            if size == UVec3::splat(BRICK) {
                unsigned_box(sdf, spec, (lo, hi), values, None, limit, scratch);
            } else {
                // A brick cut by the grid's end: padding slots repeat the last sample.
                let mut boxv = vec![0.0f32; (size.x * size.y * size.z) as usize];
                unsigned_box(sdf, spec, (lo, hi), &mut boxv, None, limit, scratch);
                for l in 0..BRICK_SAMPLES as u32 {
                    let o = slot_coords(l as usize).min(size - UVec3::ONE);
                    values[l as usize] = boxv[(o.x + size.x * (o.y + size.y * o.z)) as usize];
                }
            }
            let (labels, label_best, nearest) = if closed {
                local_labels(values, size, &free)
            } else {
                (Vec::new(), Vec::new(), f32::INFINITY)
            };
            let near_tris: Vec<u32> = if closed {
                scratch.candidate_set().triangles().collect()
            } else {
                Vec::new()
            };
            let vias = if closed {
                label_vias(
                    sdf,
                    spec,
                    (lo, size),
                    values,
                    &labels,
                    &label_best,
                    scratch.candidate_set(),
                )
            } else {
                Vec::new()
            };
            DenseBrick {
                coords: c,
                labels,
                label_best,
                nearest,
                near_tris,
                vias,
            }
        })
        .collect();
    // Bounds of the empty bricks from one exact distance per group of bricks.
    let gdims = (bdims + UVec3::splat(GROUP - 1)) / GROUP;
    let ngroups = (gdims.x * gdims.y * gdims.z) as usize;
    let group_center = |g: usize| {
        let gc = UVec3::new(
            g as u32 % gdims.x,
            (g as u32 / gdims.x) % gdims.y,
            g as u32 / (gdims.x * gdims.y),
        );
        let lo = region_box(gc * GROUP);
        let hi = region_box(((gc + UVec3::ONE) * GROUP).min(bdims) - UVec3::ONE);
        lo.union(&hi).center()
    };
    // Queried in blocks of 4 x 2 x 2 groups, as the near bricks below: sixteen consecutive
    // groups along x spanned the whole grid, and packets that spread pay for it.
    let group_order = block_order(ngroups, |g| {
        UVec3::new(
            g as u32 % gdims.x,
            (g as u32 / gdims.x) % gdims.y,
            g as u32 / (gdims.x * gdims.y),
        )
    });
    let centres: Vec<Vec3> = group_order
        .par_iter()
        .map(|&g| group_center(g as usize))
        .collect();
    let ordered_d = unsigned_at(sdf, &centres);
    let mut group_d = vec![0.0f32; ngroups];
    for (&g, &d) in group_order.iter().zip(&ordered_d) {
        group_d[g as usize] = d;
    }
    drop((centres, ordered_d, group_order));
    // Centre bounds: exact for empty bricks within NEAR bricks of a dense one (where renderers'
    // shadow and occlusion samples land), from the group's exact distance farther out; never
    // below what activation guarantees (no triangle within band + half diagonal of the centre).
    let near = dilate(&active, bdims, NEAR);
    // The near empty bricks' exact centre distances, in brick order (neighbours along x share
    // packets).
    let near_ids: Vec<u32> = (0..nb as u32)
        .filter(|&b| near[b as usize] && slot_of[b as usize] == u32::MAX)
        .collect();
    // Queried in blocks of 4 x 2 x 2 bricks, so that a packet's centres lie together.
    let order = block_order(near_ids.len(), |i| bcoords(near_ids[i] as usize));
    let near_centres: Vec<Vec3> = order
        .par_iter()
        .map(|&i| region_box(bcoords(near_ids[i as usize] as usize)).center())
        .collect();
    let ordered_d = unsigned_at(sdf, &near_centres);
    let mut near_d = vec![0.0f32; near_ids.len()];
    for (&i, &d) in order.iter().zip(&ordered_d) {
        near_d[i as usize] = d;
    }
    drop(near_centres);
    let empty_bound: Vec<f32> = (0..nb)
        .into_par_iter()
        .map(|b| {
            if slot_of[b] != u32::MAX {
                return 0.0;
            }
            let c = bcoords(b);
            let r = region_box(c);
            let centre = r.center();
            // Activation leaves every triangle farther than the band from the region, so the
            // ball inscribed in the region, grown by the band, is empty.
            let guaranteed = reach + 0.5 * r.size().min_element();
            // Shrunk by 2^-16 so that f32 rounding of `bound - |p - centre|` never lifts a
            // sample's bound above its exact distance.
            let exact = if near[b] {
                near_d[near_ids
                    .binary_search(&(b as u32))
                    .expect("a near empty brick")]
            } else {
                let gc = c / GROUP;
                let g = gc.x as usize
                    + gdims.x as usize * (gc.y as usize + gdims.y as usize * gc.z as usize);
                group_d[g] - (centre - group_center(g)).length()
            };
            exact.max(guaranteed) * BOUND_SLACK
        })
        .collect();
    let distance_seconds = t1.elapsed().as_secs_f64();
    report(2);

    // 3. Signs.
    let t2 = Instant::now();
    let mut empty_inside = vec![false; nb];
    // The band's tally, where the sign pass takes it (the closed path).
    let tallied = if closed {
        // Nodes: one per run of empty bricks along x, then every local label of every dense
        // brick. (One node per brick made armadillo's band at 1024³ join 4.5 M pairs, nearly
        // all of them between empty neighbours.)
        let mut run_of = vec![u32::MAX; nb];
        // The first brick of each run.
        let mut run_first: Vec<u32> = Vec::new();
        for (b, r) in run_of.iter_mut().enumerate() {
            if slot_of[b] == u32::MAX {
                if b % bdims.x as usize == 0 || slot_of[b - 1] != u32::MAX {
                    run_first.push(b as u32);
                }
                *r = run_first.len() as u32 - 1;
            }
        }
        let run_of = run_of;
        let runs = run_first.len() as u32;
        let mut label_base = Vec::with_capacity(dense.len());
        let mut total = runs;
        for d in &dense {
            label_base.push(total);
            total += d.label_best.len() as u32;
        }
        let mut parent: Vec<u32> = (0..total).collect();
        // The joins, found in parallel brick by brick (a face's samples mostly join the same
        // two labels: each run of equal pairs is kept once), then made in order. The smaller
        // root wins every union, so the partition and its roots do not depend on the order.
        const CHUNK: usize = 4096;
        let joins: Vec<Vec<(u32, u32)>> = (0..nb.div_ceil(CHUNK))
            .into_par_iter()
            .map(|chunk| {
                let mut out: Vec<(u32, u32)> = Vec::new();
                // The last pair of runs joined across y and across z: runs side by side join
                // once per brick of overlap, kept once per stretch.
                let mut last = [(u32::MAX, u32::MAX); 3];
                for b in chunk * CHUNK..((chunk + 1) * CHUNK).min(nb) {
                    let c = bcoords(b);
                    for axis in 0..3 {
                        let mut nc = c;
                        nc[axis] += 1;
                        if nc[axis] >= bdims[axis] {
                            continue;
                        }
                        let nbi = bidx(nc);
                        match (slot_of[b], slot_of[nbi]) {
                            // Along x they are one run already.
                            (u32::MAX, u32::MAX) if axis == 0 => {}
                            (u32::MAX, u32::MAX) => {
                                let pair = (run_of[b], run_of[nbi]);
                                if last[axis] != pair {
                                    out.push(pair);
                                    last[axis] = pair;
                                }
                            }
                            (sa, sb) => {
                                // One label each side, and every edge across free: one join
                                // (the walk below would find the same one pair).
                                let single = |s: u32, b: usize| {
                                    if s == u32::MAX {
                                        return Some((run_of[b], f32::INFINITY));
                                    }
                                    let d = &dense[s as usize];
                                    (d.label_best.len() == 1)
                                        .then(|| (label_base[s as usize], d.nearest))
                                };
                                if let (Some((na, ma)), Some((nb2, mb))) =
                                    (single(sa, b), single(sb, nbi))
                                    && free(ma, mb)
                                {
                                    out.push((na, nb2));
                                    continue;
                                }
                                // Walk the shared face: sample at local index BRICK-1 in `b`,
                                // 0 in `nbi`.
                                let lo_b = c * BRICK;
                                let size_b = (((c + UVec3::ONE) * BRICK).min(dims)) - lo_b;
                                let size_n = (((nc + UVec3::ONE) * BRICK).min(dims)) - nc * BRICK;
                                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                                let stride = [1usize, BRICK as usize, (BRICK * BRICK) as usize];
                                let top = (BRICK as usize - 1) * stride[axis];
                                let (nu, nv) = (
                                    size_b[u].min(size_n[u]) as usize,
                                    size_b[v].min(size_n[v]) as usize,
                                );
                                if sa == u32::MAX || sb == u32::MAX {
                                    // One side empty: every edge to an empty brick's samples
                                    // is free (they lie at least the band from the surface),
                                    // so each label on the dense side's face joins the run,
                                    // once per stretch of equal labels.
                                    let (s, off, run) = if sa == u32::MAX {
                                        (sb, 0, run_of[b])
                                    } else {
                                        (sa, top, run_of[nbi])
                                    };
                                    let (labels, base) =
                                        (&dense[s as usize].labels, label_base[s as usize]);
                                    let mut last = u16::MAX;
                                    for iv in 0..nv {
                                        for iu in 0..nu {
                                            let l = labels[off + iu * stride[u] + iv * stride[v]];
                                            if l != u16::MAX && l != last {
                                                let n = base + u32::from(l);
                                                out.push(if sa == u32::MAX {
                                                    (run, n)
                                                } else {
                                                    (n, run)
                                                });
                                                last = l;
                                            }
                                        }
                                    }
                                    continue;
                                }
                                // Two dense bricks (nearly every walk): both as brick arrays,
                                // slots masked into range (which they always are) so that no
                                // lookup is checked.
                                const M: usize = BRICK_SAMPLES - 1;
                                let brick = |s: u32| {
                                    let at = s as usize * BRICK_SAMPLES;
                                    let xs: &[f32; BRICK_SAMPLES] = band_values
                                        [at..at + BRICK_SAMPLES]
                                        .try_into()
                                        .expect("a brick");
                                    let ls: &[u16; BRICK_SAMPLES] =
                                        dense[s as usize].labels[..].try_into().expect("a brick");
                                    (xs, ls, label_base[s as usize])
                                };
                                let ((xa, la, ba), (xb, lb, bb)) = (brick(sa), brick(sb));
                                let mut last = (u16::MAX, u16::MAX);
                                for iv in 0..nv {
                                    for iu in 0..nu {
                                        let sb = (iu * stride[u] + iv * stride[v]) & M;
                                        let sa = (top + sb) & M;
                                        let pair = (la[sa], lb[sb]);
                                        if pair != last
                                            && pair.0 != u16::MAX
                                            && pair.1 != u16::MAX
                                            && free(xa[sa], xb[sb])
                                        {
                                            out.push((
                                                ba + u32::from(pair.0),
                                                bb + u32::from(pair.1),
                                            ));
                                            last = pair;
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
                out
            })
            .collect();
        for &(a, b) in joins.iter().flatten() {
            union(&mut parent, a, b);
        }
        drop(joins);
        // Flatten: every node's root, read-only from here on.
        let root_of: Vec<u32> = (0..total).map(|n| find(&mut parent, n)).collect();
        // One representative per root: its first empty brick (in brick order: the first brick
        // of its first run), else the label sample farthest from the surface; ties go to the
        // lowest node. An empty brick is at least the band from the surface, where a closed
        // mesh's winding number rounds safely.
        let mut rep: Vec<(f32, Vec3, Option<UVec3>)> =
            vec![(f32::NEG_INFINITY, Vec3::ZERO, None); total as usize];
        for (run, &b) in run_first.iter().enumerate() {
            let r = root_of[run] as usize;
            if rep[r].0 == f32::NEG_INFINITY {
                // Preferred over any band sample.
                rep[r] = (
                    f32::INFINITY,
                    region_box(bcoords(b as usize)).center(),
                    None,
                );
            }
        }
        for (s, d) in dense.iter().enumerate() {
            let lo = d.coords * BRICK;
            for (l, &(slot, u)) in d.label_best.iter().enumerate() {
                let r = root_of[(label_base[s] + l as u32) as usize] as usize;
                if u > rep[r].0 {
                    let p = lo + slot_coords(usize::from(slot));
                    rep[r] = (u, spec.position(p.x, p.y, p.z), Some(p));
                }
            }
        }
        // Every root is a region: of runs of empty bricks, of band labels, or of both.
        let roots: Vec<u32> = (0..total).filter(|&n| root_of[n as usize] == n).collect();
        // Regions that reach empty space: a winding number at their far representative, which
        // for a closed mesh is an integer (rounded: the fast estimate is far better than 1/2).
        let open_space: Vec<u32> = roots
            .iter()
            .copied()
            .filter(|&r| rep[r as usize].2.is_none())
            .collect();
        // A few winding numbers are taken exactly (a field prepared for a band,
        // `MeshSdf::for_band`, has no winding tree for a closed mesh); more, by the tree, built
        // for them in parallel first.
        let wind = |p: Vec3, stack: &mut Vec<u32>| {
            if method == SignMethod::FastWinding && !sdf.winding_tree_built() {
                sdf.winding_number_exact(p)
            } else {
                winding(sdf, method, p, 0.0, stack)
            }
        };
        if open_space.len() > FEW_WINDINGS {
            sdf.build_winding_tree();
        }
        let w_open: Vec<f64> = open_space
            .par_iter()
            .map_init(Vec::new, |stack, &r| wind(rep[r as usize].1, stack).round())
            .collect();
        evaluations += open_space.len() as u64;
        let mut root_w: Vec<Option<f64>> = vec![None; total as usize];
        for (&r, &w) in open_space.iter().zip(&w_open) {
            root_w[r as usize] = Some(w);
        }
        // Pockets inside the band (typically single samples a hair from the surface): the winding
        // number of a neighbouring sample in known space plus the signed crossings of the short
        // segment between them (exact on closed meshes), else an evaluation of their own.
        let sample_node = |p: UVec3| -> Option<(u32, f32)> {
            let b = bidx(p / BRICK);
            let l = p % BRICK;
            let slot = (l.x + BRICK * (l.y + BRICK * l.z)) as usize;
            match slot_of[b] {
                u32::MAX => Some((run_of[b], f32::INFINITY)),
                s => {
                    let d = &dense[s as usize];
                    let lab = d.labels[slot];
                    (lab != u16::MAX).then(|| {
                        (
                            label_base[s as usize] + lab as u32,
                            band_values[s as usize * BRICK_SAMPLES + slot],
                        )
                    })
                }
            }
        };
        let pockets: Vec<Pocket> = roots
            .par_iter()
            .filter_map(|&r| {
                let (u, _, sample) = rep[r as usize];
                let s = sample?;
                if u <= 0.0 {
                    return Some((r, s, Via::Own));
                }
                // The way out its brick found, when the representative is its root label's own
                // farthest sample: no sample of the band is read again.
                let si = slot_of[bidx(s / BRICK)] as usize;
                let d = &dense[si];
                let o = s % BRICK;
                let slot = (o.x + BRICK * (o.y + BRICK * o.z)) as u16;
                if let Some(l) = r.checked_sub(label_base[si])
                    && d.label_best.get(l as usize).is_some_and(|b| b.0 == slot)
                    && let Ok(i) = d.vias.binary_search_by_key(&(l as u16), |v| v.0)
                {
                    let (_, _, tl, crossings) = d.vias[i];
                    let rt = root_of[(label_base[si] + u32::from(tl)) as usize];
                    if let Some(w) = root_w[rt as usize] {
                        return Some((r, s, Via::Known(w + f64::from(crossings))));
                    }
                }
                let mut via = Via::Own;
                for t in face_neighbours(s, dims) {
                    if let Some((n, ut)) = sample_node(t)
                        && ut > 0.0
                    {
                        let rt = root_of[n as usize];
                        if root_w[rt as usize].is_some() {
                            via = Via::Through(rt, t);
                            break;
                        }
                    }
                }
                Some((r, s, via))
            })
            .collect();
        // Pockets on the surface (their representative's distance is 0) are outside whatever
        // their winding number: none is evaluated.
        let own = |&(r, _, via): &Pocket| matches!(via, Via::Own) && rep[r as usize].0 > 0.0;
        if pockets.iter().filter(|p| own(p)).count() > FEW_WINDINGS {
            sdf.build_winding_tree();
        }
        let w_pocket: Vec<f64> = pockets
            .par_iter()
            .map_init(Vec::new, |stack, &(r, s, via)| {
                let ps = spec.position(s.x, s.y, s.z);
                match via {
                    Via::Known(w) => w,
                    Via::Through(rt, t) => {
                        let pt = spec.position(t.x, t.y, t.z);
                        // Every triangle the segment (one voxel, from a sample of `s`'s brick)
                        // crosses is within the clamp of the brick: its candidates hold them.
                        let d = &dense[slot_of[bidx(s / BRICK)] as usize];
                        root_w[rt as usize].expect("known")
                            + segment_change_among(sdf, &d.near_tris, ps, pt) as f64
                    }
                    Via::Own if rep[r as usize].0 > 0.0 => wind(ps, stack),
                    Via::Own => 0.0,
                }
            })
            .collect();
        evaluations += pockets.iter().filter(|p| own(p)).count() as u64;
        let mut root_inside = vec![false; total as usize];
        for (&r, &w) in open_space.iter().zip(&w_open) {
            root_inside[r as usize] = w > 0.5;
        }
        for (&(r, _, _), &w) in pockets.iter().zip(&w_pocket) {
            // The representative's own distance.
            let u = rep[r as usize].0;
            root_inside[r as usize] = u > 0.0 && w > 0.5;
        }
        empty_inside
            .par_iter_mut()
            .enumerate()
            .filter(|&(b, _)| slot_of[b] == u32::MAX)
            .for_each(|(b, e)| *e = root_inside[root_of[run_of[b] as usize] as usize]);
        // Flipped, then tallied while the brick is at hand (its padding slots are final: the
        // closed path leaves them as signed here).
        let tally = band_values
            .par_chunks_mut(BRICK_SAMPLES)
            .zip(dense.par_iter_mut())
            .zip(label_base.par_iter())
            .map(|((values, d), &base)| {
                let inside = |l: u16| root_inside[root_of[(base + u32::from(l)) as usize] as usize];
                let lo = d.coords * BRICK;
                let full = ((d.coords + UVec3::ONE) * BRICK).min(dims) - lo == UVec3::splat(BRICK);
                if d.label_best.len() == 1 && full {
                    // One label over a whole brick: all or nothing.
                    if inside(0) {
                        values.iter_mut().for_each(|v| *v = -*v);
                    }
                } else {
                    let ins: Vec<bool> = (0..d.label_best.len() as u16).map(inside).collect();
                    for (v, &l) in values.iter_mut().zip(&d.labels) {
                        if l != u16::MAX && ins[l as usize] {
                            *v = -*v;
                        }
                    }
                }
                // Labels are done with: free them before the grid is assembled.
                d.labels = Vec::new();
                BrickTally::of(values, d.coords, dims)
            })
            .reduce(|| BrickTally::NONE, BrickTally::join);
        Some(tally)
    } else if let Some(n) = (method == SignMethod::FastWinding)
        .then(|| sdf.caps())
        .flatten()
        .and_then(|caps| {
            sign_band_capped(
                sdf,
                spec,
                caps,
                &mut band_values,
                &dense,
                &slot_of,
                bdims,
                &free,
            )
        })
    {
        empty_inside = corner_inside;
        evaluations += n;
        fix_padding(&mut band_values, &dense, dims);
        None
    } else {
        empty_inside = corner_inside;
        // Carried from the brick's nearest corner where that decides (as the dense bake's
        // lattice path carries): the corner's winding number less the signed crossings of the
        // segment to the sample, within the corner's error and the drift the boundary's field
        // allows over the brick, clear of 1/2 by `CARRY_MARGIN` more, so that the sample's own
        // winding number would give the same side. Beetle's band at 256 evaluated every one of
        // its 1.7 M samples.
        let field = BoundaryField::build(sdf.mesh());
        // The corners' unsigned distances (a dense brick's sample, else at least the band).
        let corner_u: Vec<f32> = (0..corner_w.len())
            .into_par_iter()
            .map(|n| {
                let s = corner_sample(corner_coords(n));
                match slot_of[bidx(s / BRICK)] {
                    u32::MAX => f32::INFINITY,
                    slot => {
                        let o = s % BRICK;
                        band_values[slot as usize * BRICK_SAMPLES
                            + (o.x + BRICK * (o.y + BRICK * o.z)) as usize]
                    }
                }
            })
            .collect();
        let off = 1e-3 * h;
        let counts: Vec<u64> = band_values
            .par_chunks_mut(BRICK_SAMPLES)
            .zip(dense.par_iter())
            .map_init(
                || (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()),
                |(slots, points, ws, lanes, stack), (values, d)| {
                    let lo = d.coords * BRICK;
                    let (rlo, rhi) = brick_region(dims, d.coords);
                    let (blo, bhi) = (
                        spec.position(rlo.x, rlo.y, rlo.z),
                        spec.position(rhi.x, rhi.y, rhi.z),
                    );
                    let drift = carry_drift(field.as_ref(), blo, bhi);
                    let mut second = SecondOrder::new(field.as_ref(), drift, blo, bhi);
                    // Leftovers skip the coarse pass where the brick's corners sit near 1/2
                    // (as the dense lattice's do).
                    let unclear = corners_unclear((0..8u32).map(|k| {
                        let c = d.coords + UVec3::new(k & 1, (k >> 1) & 1, k >> 2);
                        corner_w[(c.x + cd.x * (c.y + cd.y * c.z)) as usize]
                    }));
                    slots.clear();
                    points.clear();
                    for (l, v) in values.iter_mut().enumerate() {
                        let o = slot_coords(l);
                        let s = lo + o;
                        if s.cmpge(dims).any() || *v == 0.0 {
                            continue;
                        }
                        if let Some(drift) = drift {
                            let near =
                                UVec3::select((rhi - s).cmplt(s - rlo), UVec3::ONE, UVec3::ZERO);
                            let c = d.coords + near;
                            let n = (c.x + cd.x * (c.y + cd.y * c.z)) as usize;
                            let q = corner_sample(c);
                            let w = if q == s {
                                Some(corner_w[n])
                            } else {
                                let (qp, sp) =
                                    (spec.position(q.x, q.y, q.z), spec.position(s.x, s.y, s.z));
                                let first = carry_to(
                                    sdf,
                                    method,
                                    (qp, corner_w[n], corner_u[n]),
                                    (sp, *v),
                                    drift,
                                    off,
                                    stack,
                                );
                                // To second order where the drift did not decide.
                                let k = (near.x + 2 * near.y + 4 * near.z) as usize;
                                second
                                    .carry(method, first, (k, qp, corner_w[n]), sp)
                                    .and_then(|(w, clear)| clear.then_some(w))
                            };
                            if let Some(w) = w {
                                if w > 0.5 {
                                    *v = -*v;
                                }
                                continue;
                            }
                        }
                        slots.push(l);
                        points.push(spec.position(s.x, s.y, s.z));
                    }
                    // Sixteen neighbouring samples to a walk of the winding tree.
                    ws.clear();
                    ws.resize(points.len(), 0.0);
                    if unclear && method == SignMethod::FastWinding {
                        sdf.winding_numbers_into(points, ws, lanes);
                    } else {
                        windings(sdf, method, points, 0.0, ws, lanes);
                    }
                    for (&l, &w) in slots.iter().zip(ws.iter()) {
                        if w > 0.5 {
                            values[l] = -values[l];
                        }
                    }
                    points.len() as u64
                },
            )
            .collect();
        evaluations += counts.iter().sum::<u64>();
        fix_padding(&mut band_values, &dense, dims);
        None
    };
    let sign_seconds = t2.elapsed().as_secs_f64();
    report(3);

    // Counted, checked for NaN (which `SparseGrid::from_parts_nan_checked` then need not scan
    // for) and their range taken (which the CLI then need not scan for: 14 to 20 ms at
    // 1024³): in the closed path's flips, else as every value is read once more.
    let BrickTally {
        cells: band_cells,
        inside: inside_band_cells,
        nan,
        range: (lo, hi),
    } = tallied.unwrap_or_else(|| {
        dense
            .par_iter()
            .zip(band_values.par_chunks(BRICK_SAMPLES))
            .map(|(d, values)| BrickTally::of(values, d.coords, dims))
            .reduce(|| BrickTally::NONE, BrickTally::join)
    });
    if nan {
        return Err(Error::InvalidArgument(
            "the baked band holds a NaN distance: the mesh's coordinates are beyond what f32 \
             arithmetic can measure"
                .into(),
        ));
    }
    let ndense = dense.len() as u64;
    // Each brick's vectors freed beside the assembly and whatever the caller does next (on
    // both cores they were 12 to 16 ms at 1024³, one by one 20 ms).
    rayon::spawn(move || drop(dense));
    let mut empty = Vec::with_capacity(nb - ndense as usize);
    let table: Vec<u32> = (0..nb)
        .map(|b| match slot_of[b] {
            u32::MAX => {
                let e = empty_bound[b];
                empty.push(if empty_inside[b] { -e } else { e });
                EMPTY_FLAG | (empty.len() as u32 - 1)
            }
            s => s,
        })
        .collect();
    let value_range = join_ranges((lo, hi), min_max(&empty));
    let grid = SparseGrid::from_parts_nan_checked(SparseParts {
        spec: *spec,
        band,
        table,
        values: band_values,
        empty,
    })?;
    report(4);
    Ok((
        grid,
        SparseBakeStats {
            activate_seconds,
            distance_seconds,
            sign_seconds,
            dense_bricks: ndense,
            empty_bricks: nb as u64 - ndense,
            band_cells,
            winding_evaluations: evaluations,
            inside_band_cells,
            value_range,
        },
    ))
}

/// Above this fraction of the dense bricks near the caps, [`sign_band_capped`] leaves the signs
/// to the per-sample path. Measured at 512³, band 3: teapot (50% of its band bricks near its
/// caps) signs 5.7x faster capped, suzanne (24%) 13x, the bunny (6%) 17x; beetle (100%: its
/// hole is as large as the mesh) 1.6x slower.
const CAP_NEAR_DIRECT: f64 = 0.9;

/// Padding slots past the grid's end copy their clamped neighbour, sign included.
fn fix_padding(band_values: &mut [f32], dense: &[DenseBrick], dims: UVec3) {
    band_values
        .par_chunks_mut(BRICK_SAMPLES)
        .zip(dense.par_iter())
        .for_each(|(values, d)| {
            let lo = d.coords * BRICK;
            let size = (((d.coords + UVec3::ONE) * BRICK).min(dims)) - lo;
            for l in 0..BRICK_SAMPLES as u32 {
                let o = slot_coords(l as usize);
                let c = o.min(size - UVec3::ONE);
                if c != o {
                    values[l as usize] = values[(c.x + BRICK * (c.y + BRICK * c.z)) as usize];
                }
            }
        });
}

/// Signs the band samples of an open mesh (fast winding numbers) with caps over its holes
/// ([`super::caps`]): `w = k - w_caps`, where `k`, the winding number of mesh plus caps, is an
/// integer constant over each free-space region of both. Per dense brick, the regions of its
/// samples (edges whose ends are farther apart than their distances to mesh and caps allow
/// a crossing) get one winding number each at their sample farthest from both; a sample then
/// takes `k >= 1` where the caps' winding number is bounded small over its brick, `k - w_caps`
/// where that is clear of 1/2, and its own winding number only where neither decides, the
/// rules of the dense capped path ([`CapRegion::inside`]). Returns the winding numbers evaluated, or
/// `None` (values untouched) where the caps reach more than [`CAP_NEAR_DIRECT`] of the dense
/// bricks. `band_values` holds unsigned distances on entry; padding slots are fixed up
/// afterwards by the caller.
#[allow(clippy::too_many_arguments)]
fn sign_band_capped(
    sdf: &MeshSdf,
    spec: &GridSpec,
    caps: &Caps,
    band_values: &mut [f32],
    dense: &[DenseBrick],
    slot_of: &[u32],
    bdims: UVec3,
    free: &(dyn Fn(f32, f32) -> bool + Sync),
) -> Option<u64> {
    let dims = spec.dims;
    let h = spec.voxel_size;
    // The caps' winding number bounded over each dense brick. Where the caps reach many of
    // the band's bricks (a hole as large as the mesh), evaluating them costs more than it
    // saves: leave the signs to the caller's per-sample path, as the dense bake leaves them to
    // its lattice path.
    let bounds: Vec<f64> = dense
        .par_iter()
        .map(|d| {
            let lo = d.coords * BRICK;
            let hi = ((d.coords + UVec3::ONE) * BRICK).min(dims) - UVec3::ONE;
            caps_bound_over(caps, spec, lo, hi)
        })
        .collect();
    if mostly_near_caps(&bounds, CAP_NEAR_DIRECT) {
        return None;
    }
    // Distances to the caps matter only where they could let an edge cross them.
    let reach = 2.0 * h;
    let cm = caps.mesh();
    let cap_tris: Vec<[Vec3; 3]> = (0..cm.num_triangles()).map(|t| cm.triangle(t)).collect();
    // Cap triangles per dense brick, by their boxes grown by `reach`.
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); dense.len()];
    let inv = 1.0 / h;
    let brick_of = |x: f32, a: usize| -> i64 {
        (((x - spec.origin[a]) * inv).floor() as i64 / BRICK as i64).clamp(0, bdims[a] as i64 - 1)
    };
    for (t, tri) in cap_tris.iter().enumerate() {
        let lo = tri[0].min(tri[1]).min(tri[2]) - Vec3::splat(reach + h);
        let hi = tri[0].max(tri[1]).max(tri[2]) + Vec3::splat(reach + h);
        for bz in brick_of(lo.z, 2)..=brick_of(hi.z, 2) {
            for by in brick_of(lo.y, 1)..=brick_of(hi.y, 1) {
                for bx in brick_of(lo.x, 0)..=brick_of(hi.x, 0) {
                    let b = bx as usize
                        + bdims.x as usize * (by as usize + bdims.y as usize * bz as usize);
                    if slot_of[b] != u32::MAX {
                        bins[slot_of[b] as usize].push(t as u32);
                    }
                }
            }
        }
    }
    let counts: Vec<u64> = band_values
        .par_chunks_mut(BRICK_SAMPLES)
        .zip(dense.par_iter().zip(bins.par_iter().zip(bounds.par_iter())))
        .map_init(
            || (Vec::new(), CapEvals::default()),
            |(stack, queue), (values, (d, (bin, &bound)))| {
                let lo = d.coords * BRICK;
                let size = (((d.coords + UVec3::ONE) * BRICK).min(dims)) - lo;
                let slot_pos = |l: usize| {
                    let o = slot_coords(l);
                    (o, lo + o)
                };
                // Distance to mesh or caps, clamped at `reach` (clamping keeps free edges free).
                let mut u = [0.0f32; BRICK_SAMPLES];
                for (l, x) in u.iter_mut().enumerate() {
                    let (o, s) = slot_pos(l);
                    if o.cmpge(size).any() {
                        continue;
                    }
                    let mut v = values[l].min(reach);
                    if !bin.is_empty() {
                        let p = spec.position(s.x, s.y, s.z);
                        for &t in bin {
                            let [a, b, c] = cap_tris[t as usize];
                            v = v.min(closest_point_triangle(p, a, b, c).distance_squared.sqrt());
                        }
                    }
                    *x = v;
                }
                let (labels, best, _) = local_labels(&u, size, free);
                let mut n = 0u64;
                let rep = |slot: u16| {
                    let (_, s) = slot_pos(slot as usize);
                    spec.position(s.x, s.y, s.z)
                };
                // One winding number of mesh plus caps per brick, at the region farthest from
                // both; the other regions' integers differ from it by the signed crossings of mesh
                // and caps on the segment between the representatives (mesh plus caps is closed:
                // exact, with both ends clear of the surface).
                let group: Vec<(f32, Vec3)> =
                    best.iter().map(|&(slot, far)| (far, rep(slot))).collect();
                let eval = |p: Vec3, far: f32, stack: &mut Vec<u32>| match CapRegion::at(
                    sdf, caps, p, far, stack,
                ) {
                    CapRegion::K(k) => Some(k),
                    CapRegion::Direct => None,
                };
                let cross = |a: Vec3, b: Vec3, stack: &mut Vec<u32>| {
                    sdf.segment_winding_change(a, b, stack)
                        + caps.segment_winding_change(a, b, stack)
                };
                let (k, evaluated) = carry_from_farthest(&group, 1e-3 * h, eval, cross, stack);
                n += u64::from(evaluated);
                let regions: Vec<CapRegion> = group
                    .iter()
                    .zip(k)
                    .map(|(&(far, p), k)| match k {
                        Some(k) => CapRegion::K(k),
                        None => {
                            n += u64::from(far > 0.0);
                            CapRegion::at(sdf, caps, p, far, stack)
                        }
                    })
                    .collect();
                let fine = caps_bound_fine(caps, spec, lo, size, bound);
                for (l, v) in values.iter_mut().enumerate() {
                    let (o, s) = slot_pos(l);
                    if o.cmpge(size).any() || *v == 0.0 {
                        continue;
                    }
                    let region = match labels[l] {
                        u16::MAX => CapRegion::Direct,
                        lab => regions[lab as usize],
                    };
                    let p = spec.position(s.x, s.y, s.z);
                    if queue.inside_or_queue(region, fine[fine_index(o)], p, l) == Some(true) {
                        *v = -*v;
                    }
                }
                // The brick's samples left to winding numbers, sixteen neighbours to a walk.
                n += queue.flush(sdf, caps, |l, inside| {
                    if inside {
                        values[l] = -values[l];
                    }
                });
                n
            },
        )
        .collect();
    Some(counts.iter().sum())
}

/// The ways out of one brick's labels whose farthest sample is within a voxel of the surface:
/// for each, the first of its six neighbours (+x, -x, +y, -y, +z, -z) inside the brick that
/// lies in another label, off the surface, and the signed crossings of the segment to it
/// among `near` (every triangle within the clamp of the brick). A pocket is nearly
/// always such a label alone; counting its crossings here, while the brick is at hand,
/// spared the sign pass a second read of the band (armadillo at 1024³: 286,006 pockets).
fn label_vias(
    sdf: &MeshSdf,
    spec: &GridSpec,
    (lo, size): (UVec3, UVec3),
    values: &[f32],
    labels: &[u16],
    label_best: &[(u16, f32)],
    near: &Candidates,
) -> Vec<LabelVia> {
    let mut out = Vec::new();
    let h = spec.voxel_size;
    for (l, &(slot, u)) in label_best.iter().enumerate() {
        if !(u > 0.0 && u < h) {
            continue;
        }
        let o = slot_coords(usize::from(slot));
        for t in face_neighbours(o, size) {
            let ts = (t.x + BRICK * (t.y + BRICK * t.z)) as usize;
            let lt = labels[ts];
            if lt == u16::MAX || usize::from(lt) == l || values[ts] <= 0.0 {
                continue;
            }
            let (ps, pt) = (lo + o, lo + t);
            let crossings = segment_change_in(
                sdf,
                near,
                spec.position(ps.x, ps.y, ps.z),
                spec.position(pt.x, pt.y, pt.z),
            );
            out.push((l as u16, ts as u16, lt, crossings));
            break;
        }
    }
    out
}

/// The six face neighbours of `p` (+x, -x, +y, -y, +z, -z, in that order) that lie in
/// `0..size`.
fn face_neighbours(p: UVec3, size: UVec3) -> impl Iterator<Item = UVec3> {
    [(0usize, 1i32), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)]
        .into_iter()
        .filter_map(move |(axis, dir)| {
            let mut t = p.as_ivec3();
            t[axis] += dir;
            (t.cmpge(glam::IVec3::ZERO).all() && t.cmplt(size.as_ivec3()).all())
                .then(|| t.as_uvec3())
        })
}

/// The coordinates within its brick of slot `l` (x fastest).
fn slot_coords(l: usize) -> UVec3 {
    let l = l as u32;
    UVec3::new(l % BRICK, (l / BRICK) % BRICK, l / (BRICK * BRICK))
}

/// The signed crossings of the segment `a..b` with the tree-order triangles `tris`, as
/// [`MeshSdf::segment_winding_change`] counts them over the whole mesh: the same sum wherever
/// `tris` holds every triangle the segment crosses. Triangles whose boxes miss the segment's
/// are passed over.
fn segment_change_among(sdf: &MeshSdf, tris: &[u32], a: Vec3, b: Vec3) -> i32 {
    let bvh = sdf.bvh();
    let shear = RayShear::new(a, b - a);
    let (lo, hi) = (a.min(b), a.max(b));
    let mut sum = 0;
    for &t in tris {
        let [p, q, r] = bvh.tris[t as usize];
        if p.min(q).min(r).cmpgt(hi).any() || p.max(q).max(r).cmplt(lo).any() {
            continue;
        }
        if let Some((tt, s)) = shear.crossing(p, q, r)
            && tt < 1.0
        {
            sum += s;
        }
    }
    sum
}

/// [`segment_change_among`] over candidates with their boxes
/// ([`Candidates::meeting`]): the same triangles crossed, so the same sum.
fn segment_change_in(sdf: &MeshSdf, near: &Candidates, a: Vec3, b: Vec3) -> i32 {
    let bvh = sdf.bvh();
    let shear = RayShear::new(a, b - a);
    let mut sum = 0;
    near.meeting(a.min(b), a.max(b), |t| {
        let [p, q, r] = bvh.tris[t as usize];
        if let Some((tt, s)) = shear.crossing(p, q, r)
            && tt < 1.0
        {
            sum += s;
        }
    });
    sum
}

/// The indices `0..n` of lattice cells at `coords(i)` (in lattice order, x fastest) ordered by
/// blocks of 4 x 2 x 2 cells, the blocks and the cells in each in lattice order: sixteen
/// consecutive ones lie together, as a packet query wants its points.
fn block_order(n: usize, coords: impl Fn(usize) -> UVec3 + Sync) -> Vec<u32> {
    let mut keyed: Vec<(u64, u32)> = (0..n as u32)
        .into_par_iter()
        .map(|i| {
            let c = coords(i as usize);
            let block = u64::from(c.z / 2) << 42 | u64::from(c.y / 2) << 21 | u64::from(c.x / 4);
            (block << 3 | u64::from(c.z % 2 * 2 + c.y % 2), i)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The bricks within `r` bricks (per axis, a cube) of a brick set in `bits`, in brick order:
/// three separable passes, each a running count of set bricks in a window of `2r + 1` along
/// one axis (marking the cube around each of armadillo's 64,690 band bricks at 1024³ one by
/// one took 60 ms on one core).
fn dilate(bits: &[u64], bdims: UVec3, r: u32) -> Vec<bool> {
    let n = (bdims.x * bdims.y * bdims.z) as usize;
    let mut cur: Vec<bool> = (0..n)
        .map(|i| bits[i / 64] & (1 << (i % 64)) != 0)
        .collect();
    let dims = [bdims.x as usize, bdims.y as usize, bdims.z as usize];
    let strides = [1, dims[0], dims[0] * dims[1]];
    let r = r as usize;
    for axis in 0..3 {
        let (len, stride) = (dims[axis], strides[axis]);
        let mut next = vec![false; n];
        // Every line along `axis`: its first element (those whose coordinate along `axis` is
        // 0: `stride` consecutive ones in every block of `stride * len`), then a running
        // window count.
        let starts = (0..n)
            .step_by(stride * len)
            .flat_map(|block| block..block + stride);
        for start in starts {
            let at = |i: usize| start + i * stride;
            let mut count = 0usize;
            for i in 0..len.min(r) {
                count += usize::from(cur[at(i)]);
            }
            for i in 0..len {
                if i + r < len {
                    count += usize::from(cur[at(i + r)]);
                }
                if i > r {
                    count -= usize::from(cur[at(i - r - 1)]);
                }
                next[at(i)] = count > 0;
            }
        }
        cur = next;
    }
    cur
}

/// Free-space labels of one brick's real samples (`size` per axis; padding slots get
/// `u16::MAX`), numbered in the order they first appear (x fastest), and each label's sample
/// farthest from the surface (its first in that order where several tie). Two neighbouring
/// samples share a label when `free` says the edge between them is; `free` must not decrease
/// in either argument. Last, the least of the real samples.
///
/// A brick whose nearest sample is free of itself is one label. Otherwise the samples are
/// joined in runs along x first and the runs across y and z, one union per change of the pair
/// of runs: armadillo's band at 1024³ spent a quarter of its distance stage here with one union
/// per free edge.
fn local_labels<F: Fn(f32, f32) -> bool + ?Sized>(
    values: &[f32],
    size: UVec3,
    free: &F,
) -> (Vec<u16>, Vec<(u16, f32)>, f32) {
    let slot = |x: u32, y: u32, z: u32| (x + BRICK * (y + BRICK * z)) as usize;
    let mut labels = vec![u16::MAX; BRICK_SAMPLES];
    let mut nearest = f32::INFINITY;
    let mut far = (0u16, f32::NEG_INFINITY);
    if size == UVec3::splat(BRICK) {
        // Whole bricks in one pass that vectorises (samples are never NaN).
        nearest = values
            .iter()
            .fold(nearest, |m, &v| if v < m { v } else { m });
        let top = values.iter().fold(far.1, |m, &v| if v > m { v } else { m });
        let a = values.iter().position(|&v| v == top).unwrap_or(0);
        far = (a as u16, top);
    } else {
        for z in 0..size.z {
            for y in 0..size.y {
                for x in 0..size.x {
                    let a = slot(x, y, z);
                    nearest = nearest.min(values[a]);
                    if values[a] > far.1 {
                        far = (a as u16, values[a]);
                    }
                }
            }
        }
    }
    if free(nearest, nearest) {
        for z in 0..size.z {
            for y in 0..size.y {
                let a = slot(0, y, z);
                labels[a..a + size.x as usize].fill(0);
            }
        }
        return (labels, vec![far], nearest);
    }
    // Runs along x: `run[a]` is the run of sample `a`, numbered in scan order.
    let mut run = [0u16; BRICK_SAMPLES];
    let mut runs = 0u16;
    for z in 0..size.z {
        for y in 0..size.y {
            let a = slot(0, y, z);
            run[a] = runs;
            for x in 1..size.x {
                if !free(values[a + x as usize - 1], values[a + x as usize]) {
                    runs += 1;
                }
                run[a + x as usize] = runs;
            }
            runs += 1;
        }
    }
    let mut parent: Vec<u32> = (0..u32::from(runs)).collect();
    for z in 0..size.z {
        for y in 0..size.y {
            for (dy, dz, step) in [(1, 0, BRICK as usize), (0, 1, (BRICK * BRICK) as usize)] {
                if y + dy >= size.y || z + dz >= size.z {
                    continue;
                }
                let a0 = slot(0, y, z);
                let mut last = (u16::MAX, u16::MAX);
                for a in a0..a0 + size.x as usize {
                    let b = a + step;
                    let pair = (run[a], run[b]);
                    if pair != last && free(values[a], values[b]) {
                        union(&mut parent, u32::from(pair.0), u32::from(pair.1));
                        last = pair;
                    }
                }
            }
        }
    }
    let mut best: Vec<(u16, f32)> = Vec::new();
    let mut label_of_root = vec![u16::MAX; usize::from(runs)];
    for z in 0..size.z {
        for y in 0..size.y {
            for x in 0..size.x {
                let a = slot(x, y, z);
                let r = find(&mut parent, u32::from(run[a])) as usize;
                if label_of_root[r] == u16::MAX {
                    label_of_root[r] = best.len() as u16;
                    best.push((a as u16, values[a]));
                }
                let l = label_of_root[r];
                labels[a] = l;
                if values[a] > best[l as usize].1 {
                    best[l as usize] = (a as u16, values[a]);
                }
            }
        }
    }
    (labels, best, nearest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::rng::SplitMix64 as Rng;

    /// The obvious twin of [`local_labels`]: one union per free edge.
    fn labels_one_edge_at_a_time(
        values: &[f32],
        size: UVec3,
        free: &dyn Fn(f32, f32) -> bool,
    ) -> (Vec<u16>, Vec<(u16, f32)>) {
        let slot = |x: u32, y: u32, z: u32| (x + BRICK * (y + BRICK * z)) as usize;
        let mut parent: Vec<u32> = (0..BRICK_SAMPLES as u32).collect();
        for z in 0..size.z {
            for y in 0..size.y {
                for x in 0..size.x {
                    let a = slot(x, y, z);
                    for (nx, ny, nz) in [(x + 1, y, z), (x, y + 1, z), (x, y, z + 1)] {
                        if nx < size.x && ny < size.y && nz < size.z {
                            let b = slot(nx, ny, nz);
                            if free(values[a], values[b]) {
                                union(&mut parent, a as u32, b as u32);
                            }
                        }
                    }
                }
            }
        }
        let mut labels = vec![u16::MAX; BRICK_SAMPLES];
        let mut best: Vec<(u16, f32)> = Vec::new();
        let mut label_of_root = vec![u16::MAX; BRICK_SAMPLES];
        for z in 0..size.z {
            for y in 0..size.y {
                for x in 0..size.x {
                    let a = slot(x, y, z);
                    let r = find(&mut parent, a as u32) as usize;
                    if label_of_root[r] == u16::MAX {
                        label_of_root[r] = best.len() as u16;
                        best.push((a as u16, values[a]));
                    }
                    let l = label_of_root[r];
                    labels[a] = l;
                    if values[a] > best[l as usize].1 {
                        best[l as usize] = (a as u16, values[a]);
                    }
                }
            }
        }
        (labels, best)
    }

    #[test]
    fn brick_labels_by_runs_equal_labels_by_single_edges() {
        let mut rng = Rng::new(11);
        let free = |a: f32, b: f32| a + b > 1.0;
        let mut many = 0;
        for case in 0..400 {
            // Whole bricks and bricks cut short; distances around a plane, with ties and
            // noise, so that labels split and merge; every fourth brick clear of the surface.
            let size = if case % 3 == 0 {
                UVec3::new(
                    1 + rng.below(8) as u32,
                    1 + rng.below(8) as u32,
                    1 + rng.below(8) as u32,
                )
            } else {
                UVec3::splat(BRICK)
            };
            let n = Vec3::new(
                (rng.next_f64() as f32) - 0.5,
                (rng.next_f64() as f32) - 0.5,
                (rng.next_f64() as f32) - 0.5,
            );
            let offset = if case % 4 == 0 {
                20.0
            } else {
                4.0 * (rng.next_f64() as f32)
            };
            let mut values = vec![0.0f32; BRICK_SAMPLES];
            for (l, v) in values.iter_mut().enumerate() {
                let o = UVec3::new(l as u32 % BRICK, (l as u32 / BRICK) % BRICK, l as u32 / 64)
                    .min(size - UVec3::ONE);
                let p = o.as_vec3();
                let d = (p.dot(n) - offset).abs() + 0.6 * (rng.next_f64() as f32);
                *v = (d * 4.0).round() / 4.0;
            }
            // Padding repeats the last real sample, as bakes lay bricks out.
            for l in 0..BRICK_SAMPLES {
                let o = UVec3::new(l as u32 % BRICK, (l as u32 / BRICK) % BRICK, l as u32 / 64)
                    .min(size - UVec3::ONE);
                values[l] = values[(o.x + BRICK * (o.y + BRICK * o.z)) as usize];
            }
            let (labels, best, nearest) = local_labels(&values, size, &free);
            let slow = labels_one_edge_at_a_time(&values, size, &free);
            assert_eq!((labels, best.clone()), slow, "case {case}, size {size}");
            // Padding repeats real samples: the least of all slots is the least real one.
            let least = values.iter().copied().fold(f32::INFINITY, f32::min);
            assert_eq!(nearest, least, "case {case}, size {size}");
            many += usize::from(best.len() > 1);
        }
        assert!(many > 100, "only {many} bricks had several labels");
    }

    #[test]
    fn crossings_among_a_bricks_candidates_equal_the_tree_walks() {
        let mesh = crate::mesh::shapes::icosphere(1.0, 3).unwrap();
        let sdf = MeshSdf::new(&mesh, SignMethod::FastWinding);
        let h = 0.05;
        let spec = GridSpec::new(Vec3::splat(-1.3), h, UVec3::splat(53)).unwrap();
        let mut scratch = UnsignedScratch::default();
        let mut rng = Rng::new(3);
        let (mut crossing, mut segments) = (0, 0);
        for _ in 0..60 {
            // A brick by the surface: its candidates within the clamp, then one-voxel segments
            // between its samples.
            let lo = UVec3::new(
                rng.below(46) as u32,
                rng.below(46) as u32,
                rng.below(46) as u32,
            );
            let hi = lo + UVec3::splat(BRICK);
            let mut values = vec![0.0f32; BRICK_SAMPLES];
            let limit = band_clamp(3.0, h);
            unsigned_box(
                &sdf,
                &spec,
                (lo, hi),
                &mut values,
                None,
                Some(limit),
                &mut scratch,
            );
            let cands: Vec<u32> = scratch.candidate_set().triangles().collect();
            let mut stack = Vec::new();
            for l in 0..BRICK_SAMPLES as u32 {
                let o = UVec3::new(l % BRICK, (l / BRICK) % BRICK, l / (BRICK * BRICK));
                for t in [o + UVec3::X, o + UVec3::Y, o + UVec3::Z] {
                    if t.cmpge(UVec3::splat(BRICK)).any() {
                        continue;
                    }
                    let (a, b) = (lo + o, lo + t);
                    let (pa, pb) = (spec.position(a.x, a.y, a.z), spec.position(b.x, b.y, b.z));
                    let among = segment_change_among(&sdf, &cands, pa, pb);
                    assert_eq!(among, sdf.segment_winding_change(pa, pb, &mut stack));
                    let boxed = segment_change_in(&sdf, scratch.candidate_set(), pa, pb);
                    assert_eq!(boxed, among, "by the candidates' boxes");
                    crossing += usize::from(among != 0);
                    segments += 1;
                }
            }
        }
        assert!(
            crossing > 100,
            "{crossing} of {segments} segments crossed the sphere"
        );
    }

    #[test]
    fn dilation_by_passes_equals_marking_each_cube() {
        let mut rng = Rng::new(5);
        for (bdims, r) in [
            (UVec3::new(13, 7, 9), 2),
            (UVec3::new(5, 11, 3), 4),
            (UVec3::new(1, 1, 6), 1),
        ] {
            let nb = (bdims.x * bdims.y * bdims.z) as usize;
            let mut bits = vec![0u64; nb.div_ceil(64)];
            for i in 0..nb {
                if rng.below(17) == 0 {
                    bits[i / 64] |= 1 << (i % 64);
                }
            }
            let fast = dilate(&bits, bdims, r);
            let mut slow = vec![false; nb];
            for i in (0..nb).filter(|&i| bits[i / 64] & (1 << (i % 64)) != 0) {
                let c = UVec3::new(
                    i as u32 % bdims.x,
                    (i as u32 / bdims.x) % bdims.y,
                    i as u32 / (bdims.x * bdims.y),
                )
                .as_ivec3();
                for (j, s) in slow.iter_mut().enumerate() {
                    let o = UVec3::new(
                        j as u32 % bdims.x,
                        (j as u32 / bdims.x) % bdims.y,
                        j as u32 / (bdims.x * bdims.y),
                    )
                    .as_ivec3();
                    if (o - c).abs().max_element() <= r as i32 {
                        *s = true;
                    }
                }
            }
            assert_eq!(fast, slow, "{bdims} r {r}");
        }
    }

    /// A band baked from [`MeshSdf::for_band`] against one from [`MeshSdf::for_queries`] (whose
    /// winding tree is built): the same grid, bit for bit.
    fn band_as_with_a_tree(mesh: &crate::mesh::TriMesh, spec: &GridSpec) -> MeshSdf {
        let options = crate::query::SignOptions::default();
        let band = MeshSdf::for_band(mesh, options, spec.num_samples());
        let tree = MeshSdf::for_queries(mesh, options, spec.num_samples());
        assert!(tree.winding_tree_built());
        let (a, sa) = bake_mesh_sparse(&band, spec, 3.0, None).unwrap();
        let (b, sb) = bake_mesh_sparse(&tree, spec, 3.0, None).unwrap();
        assert_eq!(sa.winding_evaluations, sb.winding_evaluations);
        let bits = |g: &SparseGrid| {
            let v = g.brick_values().iter().chain(g.empty_bounds());
            v.map(|x| x.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(a.brick_table(), b.brick_table());
        assert_eq!(bits(&a), bits(&b));
        band
    }

    #[test]
    fn a_closed_band_takes_its_few_winding_numbers_exactly_and_builds_no_tree() {
        let mesh = crate::mesh::shapes::icosphere(1.0, 3).unwrap();
        let spec = GridSpec::new(Vec3::splat(-1.5), 0.02, UVec3::splat(151)).unwrap();
        let sdf = band_as_with_a_tree(&mesh, &spec);
        assert!(!sdf.winding_tree_built(), "two regions need no tree");
    }

    #[test]
    fn a_closed_band_with_many_regions_builds_its_tree_first() {
        // 27 balls, each hollow enough to hold empty bricks: 28 regions of free space.
        let ball = crate::mesh::shapes::icosphere(0.4, 2).unwrap();
        let balls: Vec<_> = (0..27)
            .map(|i| {
                let o = Vec3::new((i % 3) as f32, (i / 3 % 3) as f32, (i / 9) as f32);
                ball.map_positions(|p| p + o).unwrap()
            })
            .collect();
        let mesh = crate::mesh::TriMesh::concat(&balls.iter().collect::<Vec<_>>()).unwrap();
        let spec = GridSpec::new(Vec3::splat(-0.6), 0.02, UVec3::splat(161)).unwrap();
        let sdf = band_as_with_a_tree(&mesh, &spec);
        assert!(sdf.is_closed());
        assert!(sdf.winding_tree_built(), "more than {FEW_WINDINGS} regions");
    }
}
