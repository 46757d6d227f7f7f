//! Signing a grid of exact unsigned distances, using the grid's coherence so that winding
//! numbers are evaluated only where the sign can change.
//!
//! **Closed meshes** (every edge's uses cancel, so the winding number is an integer off the
//! surface): two neighbouring samples `a`, `b` at spacing `h` are on the same side whenever
//! `u(a) + u(b) > h`, because the open balls of radius `u(a)` and `u(b)` around them contain no
//! surface and together cover the segment between them. Samples joined by such free edges form
//! regions of constant winding number; sdfbake labels them (runs along x, joined across y and z
//! by union-find) and signs every sample of a region with the region's winding number. Near the
//! surface most regions are a few samples that no free edge joins to their neighbours, so the
//! integer is not evaluated per region: per block of 8³ samples it is evaluated once, at the
//! block's region farthest from the surface, and every other region of the block takes it less
//! the signed crossings of the segment between the two representatives (exact: a closed
//! surface's winding number changes only there, by one per crossing). Typically a few hundred
//! winding evaluations for a whole grid (the bundled bunny at 64: 153 for 1,209 regions).
//!
//! **Open or messy meshes, fast winding numbers**: the holes are capped by cones and the
//! regions of mesh plus caps are labelled and carried by crossings as above (mesh plus caps is
//! closed), see [`super::caps`] and `sign_capped`;
//! where the caps would reach more than a few bricks of the grid, the lattice below runs
//! instead.
//!
//! **Open or messy meshes, exact winding numbers** (and the fallback): the winding number varies
//! smoothly off the surface and can cross 0.5 in empty space (across a hole), so regions are not
//! enough. The winding number is evaluated on a lattice of every fourth sample; a lattice cell
//! whose samples are all farther than half a voxel diagonal from the surface (so the cell holds
//! no surface) and whose eight corners agree with a margin (`|w - 0.5| > 0.1`) takes their sign.
//! The winding number is harmonic in a surface-free cell, so it cannot dip across 0.5 inside
//! without showing it at the corners unless it bends sharply, which the margin guards against;
//! the tests compare this with per-sample evaluation on the corpus. In every other cell a sample
//! takes its nearest corner's value less the signed crossings of the segment between them,
//! where the cell is far enough from the mesh's boundary that the winding number's smooth drift
//! over the cell is bounded small ([`super::boundary`]) and the result is clear of 0.5 by the
//! corner's error, the drift and a margin; only the samples left over are evaluated on their
//! own.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::boundary::BoundaryField;
use super::caps::Caps;
use crate::grid::GridSpec;
use crate::query::closest_point_triangle::closest_point_triangle;
use crate::query::winding_number::COARSE_CLEAR;
use crate::query::{MeshSdf, SignMethod};

/// How a grid was signed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum SignPath {
    /// Free-space regions, one winding number each (closed meshes).
    Regions,
    /// Winding numbers on a coarse lattice, per sample near the surface (open meshes, exact
    /// winding numbers).
    Lattice,
    /// Holes capped by cones, free-space regions of mesh and caps, and the caps' own winding
    /// number near them (open meshes, fast winding numbers; see [`super::caps`]).
    Capped,
    /// Per-sample decisions made during the distance pass (pseudo-normals) or by scanlines
    /// (ray parity).
    PerSample,
}

/// Counters of the signing pass.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct SignStats {
    /// Which strategy ran.
    pub path: SignPath,
    /// Winding numbers evaluated.
    pub winding_evaluations: u64,
    /// Free-space regions (regions path) or lattice cells signed as a whole (lattice path).
    pub regions: u64,
}

/// Relative margin on the free-edge test, far above f32 rounding of the distances.
const FREE_MARGIN: f32 = 1e-4;

/// The largest distance between neighbouring sample positions along any axis, as the bake
/// evaluates them ([`GridSpec::position`], in f32), rounded up to an f32. It is the voxel size
/// up to rounding near the origin, but far from it the positions snap to the f32 lattice: at
/// 1e5, where that lattice is 2^-7, samples 0.05 apart are 0.047 or 0.055 apart in fact. The
/// free-space tests below reason about the real gaps, so they use this, not the voxel size
/// (with the voxel size, regions leaked across the surface of a mesh placed at 1e5).
#[must_use]
pub fn max_sample_spacing(spec: &GridSpec) -> f32 {
    let mut gap = 0.0f64;
    for a in 0..3 {
        let coord = |i: u32| {
            let mut c = glam::UVec3::ZERO;
            c[a] = i;
            f64::from(spec.position(c.x, c.y, c.z)[a])
        };
        for i in 0..spec.dims[a] - 1 {
            gap = gap.max(coord(i + 1) - coord(i));
        }
    }
    let g = gap as f32;
    if f64::from(g) < gap { g.next_up() } else { g }
}

/// The winding-number evaluator of a sign method (exact or fast), for comparisons with
/// `0.5 +- m`, `m <= margin` ([`MeshSdf::winding_number_for_side`]).
pub(super) fn winding(
    sdf: &MeshSdf,
    method: SignMethod,
    p: glam::Vec3,
    margin: f64,
    stack: &mut Vec<u32>,
) -> f64 {
    match method {
        SignMethod::Winding => sdf.winding_number_exact(p),
        _ => sdf.winding_number_for_side(p, margin, stack),
    }
}

/// [`winding`] at every point of `ps` into `out`; for the fast method sixteen neighbouring points
/// to a walk of the tree ([`MeshSdf::winding_numbers_for_side_into`], the same values).
pub(super) fn windings(
    sdf: &MeshSdf,
    method: SignMethod,
    ps: &[Vec3],
    margin: f64,
    out: &mut [f64],
    lanes: &mut Vec<(u32, u16)>,
) {
    if method == SignMethod::Winding {
        for (o, &p) in out.iter_mut().zip(ps) {
            *o = sdf.winding_number_exact(p);
        }
    } else {
        sdf.winding_numbers_for_side_into(ps, margin, out, lanes);
    }
}

/// [`winding`] at the points `pos(0..n)`, in runs of 64 consecutive points (in parallel), four
/// to a walk of the tree: for lattices of corners numbered x fastest.
pub(super) fn windings_at(
    sdf: &MeshSdf,
    method: SignMethod,
    n: usize,
    pos: impl Fn(usize) -> Vec3 + Sync,
    margin: f64,
) -> Vec<f64> {
    const RUN: usize = 64;
    let mut w = vec![0.0f64; n];
    w.par_chunks_mut(RUN).enumerate().for_each_init(
        || (Vec::new(), Vec::new()),
        |(ps, lanes), (r, out)| {
            ps.clear();
            ps.extend((r * RUN..r * RUN + out.len()).map(&pos));
            windings(sdf, method, ps, margin, out, lanes);
        },
    );
    w
}

/// Negates the unsigned distances in `values` (x fastest over `spec`) where the sample is inside,
/// by the regions path for closed meshes and the lattice path otherwise. `method` must be
/// [`SignMethod::Winding`] or [`SignMethod::FastWinding`].
pub fn sign_by_winding(
    sdf: &MeshSdf,
    spec: &GridSpec,
    values: &mut [f32],
    method: SignMethod,
) -> SignStats {
    if sdf.is_closed() {
        return sign_regions(sdf, spec, values, method);
    }
    if method == SignMethod::FastWinding
        && let Some(caps) = sdf.caps()
    {
        return sign_capped(sdf, spec, values, caps, false);
    }
    let field = BoundaryField::build(sdf.mesh());
    sign_lattice(sdf, spec, values, method, field.as_ref())
}

/// The capped path of [`sign_by_winding`] (fast winding numbers), run even where the caps
/// reach much of the grid and the lattice path would be chosen: for tests and comparisons.
/// `None` (and `values` untouched) when the mesh has no boundary.
pub fn sign_capped_always(sdf: &MeshSdf, spec: &GridSpec, values: &mut [f32]) -> Option<SignStats> {
    let caps = sdf.caps()?;
    Some(sign_capped(sdf, spec, values, caps, true))
}

/// Root of `x` in a union-find forest (path halving).
pub(crate) fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let g = parent[parent[x as usize] as usize];
        parent[x as usize] = g;
        x = g;
    }
    x
}

/// Joins the sets of `a` and `b`. The smaller root wins, so the labelling does not depend on the
/// order of the unions (bakes are deterministic for any thread count).
pub(crate) fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra < rb {
        parent[rb as usize] = ra;
    } else if rb < ra {
        parent[ra as usize] = rb;
    }
}

/// Runs of one row: start positions, and the (index, u) of each run's farthest sample.
struct RowRuns {
    starts: Vec<u32>,
    best: Vec<(u32, f32)>,
    min_u: f32,
}

/// Free-space regions of a grid: runs along x, joined across y and z by union-find.
struct Regions {
    rows: Vec<RowRuns>,
    /// First run id of every row (and the total at the end).
    offset: Vec<u32>,
    /// Region (index into `reps`) of every run.
    run_region: Vec<u32>,
    /// Per region: (u, sample index) of its sample farthest from the surface.
    reps: Vec<(f32, usize)>,
}

impl Regions {
    /// Calls `f(sample range of the row, region)` for every run of row `r`.
    fn for_each_run(&self, r: usize, nx: usize, mut f: impl FnMut(std::ops::Range<usize>, u32)) {
        let runs = &self.rows[r];
        for (c, &start) in runs.starts.iter().enumerate() {
            let end = runs.starts.get(c + 1).map_or(nx, |&e| e as usize);
            f(
                start as usize..end,
                self.run_region[self.offset[r] as usize + c],
            );
        }
    }
}

/// Labels the free-space regions of `u` (unsigned distances, or lower bounds of them, x
/// fastest over `spec`): neighbours `a`, `b` are joined when `u(a) + u(b) > h`.
fn label_regions(u: &[f32], spec: &GridSpec) -> Regions {
    let d = spec.dims;
    let (nx, ny, nz) = (d.x as usize, d.y as usize, d.z as usize);
    let h = max_sample_spacing(spec);
    let free = |a: f32, b: f32| a + b > h * (1.0 + FREE_MARGIN);
    let rows: Vec<RowRuns> = u
        .par_chunks(nx)
        .map(|row| {
            let mut starts = vec![0u32];
            let mut best = vec![(0u32, row[0])];
            let mut min_u = row[0];
            for i in 1..nx {
                min_u = min_u.min(row[i]);
                if !free(row[i - 1], row[i]) {
                    starts.push(i as u32);
                    best.push((i as u32, row[i]));
                } else if row[i] > best.last().expect("non-empty").1 {
                    *best.last_mut().expect("non-empty") = (i as u32, row[i]);
                }
            }
            RowRuns {
                starts,
                best,
                min_u,
            }
        })
        .collect();
    let mut offset = Vec::with_capacity(rows.len() + 1);
    let mut total = 0u32;
    for r in &rows {
        offset.push(total);
        total += r.starts.len() as u32;
    }
    offset.push(total);
    let mut parent: Vec<u32> = (0..total).collect();
    let all_free = h * 0.5 * (1.0 + FREE_MARGIN);
    // Join each row with its +y and +z neighbours.
    for k in 0..nz {
        for j in 0..ny {
            let r1 = j + ny * k;
            for r2 in [(j + 1 < ny).then(|| r1 + 1), (k + 1 < nz).then(|| r1 + ny)]
                .into_iter()
                .flatten()
            {
                let (a, b) = (&rows[r1], &rows[r2]);
                if a.starts.len() == 1
                    && b.starts.len() == 1
                    && a.min_u > all_free
                    && b.min_u > all_free
                {
                    union(&mut parent, offset[r1], offset[r2]);
                    continue;
                }
                let (ra, rb) = (&u[r1 * nx..(r1 + 1) * nx], &u[r2 * nx..(r2 + 1) * nx]);
                let (mut ca, mut cb) = (0usize, 0usize);
                for i in 0..nx {
                    while ca + 1 < a.starts.len() && a.starts[ca + 1] as usize <= i {
                        ca += 1;
                    }
                    while cb + 1 < b.starts.len() && b.starts[cb + 1] as usize <= i {
                        cb += 1;
                    }
                    if free(ra[i], rb[i]) {
                        union(&mut parent, offset[r1] + ca as u32, offset[r2] + cb as u32);
                    }
                }
            }
        }
    }
    // One representative per region: its run-best sample farthest from the surface (lowest
    // run id on ties, so the choice is deterministic).
    let mut reps: Vec<(f32, usize)> = Vec::new();
    let mut rep_of_root = vec![u32::MAX; total as usize];
    for (r, row) in rows.iter().enumerate() {
        for (c, &(i, ui)) in row.best.iter().enumerate() {
            let root = find(&mut parent, offset[r] + c as u32);
            let sample = r * nx + i as usize;
            match rep_of_root[root as usize] {
                u32::MAX => {
                    rep_of_root[root as usize] = reps.len() as u32;
                    reps.push((ui, sample));
                }
                slot => {
                    let e = &mut reps[slot as usize];
                    if ui > e.0 {
                        *e = (ui, sample);
                    }
                }
            }
        }
    }
    let run_region: Vec<u32> = (0..total)
        .map(|run| rep_of_root[find(&mut parent, run) as usize])
        .collect();
    Regions {
        rows,
        offset,
        run_region,
        reps,
    }
}

fn sign_regions(
    sdf: &MeshSdf,
    spec: &GridSpec,
    values: &mut [f32],
    method: SignMethod,
) -> SignStats {
    let nx = spec.dims.x as usize;
    let regions = label_regions(values, spec);
    // The mesh is closed: its winding number is an integer off the surface, rounded from the
    // evaluation where that is near one.
    let eval = |p: Vec3, _: f32, stack: &mut Vec<u32>| {
        let w = winding(sdf, method, p, 0.0, stack);
        ((w - w.round()).abs() < 0.25).then(|| w.round() as i64)
    };
    let cross = |a: Vec3, b: Vec3, stack: &mut Vec<u32>| sdf.segment_winding_change(a, b, stack);
    let off = 1e-3 * spec.voxel_size;
    let (k, anchors) = anchored(&regions.reps, spec, off, eval, cross);
    let evaluated = AtomicU64::new(0);
    let inside: Vec<bool> = regions
        .reps
        .par_iter()
        .zip(k.par_iter())
        .map_init(Vec::new, |stack, (&(u, s), k)| {
            if u == 0.0 {
                return false; // on the surface: the value is zero either way
            }
            if let Some(k) = k {
                return *k >= 1;
            }
            evaluated.fetch_add(1, Ordering::Relaxed);
            let c = spec.coords(s);
            winding(sdf, method, spec.position(c.x, c.y, c.z), 0.0, stack) > 0.5
        })
        .collect();
    values.par_chunks_mut(nx).enumerate().for_each(|(r, row)| {
        regions.for_each_run(r, nx, |range, region| {
            if inside[region as usize] {
                for v in &mut row[range] {
                    *v = -*v;
                }
            }
        });
    });
    SignStats {
        path: SignPath::Regions,
        winding_evaluations: anchors + evaluated.into_inner(),
        regions: regions.reps.len() as u64,
    }
}

/// Edge, in samples, of the blocks whose free-space regions share one winding number
/// ([`anchored`]).
const ANCHOR_BLOCK: u32 = 8;

/// The integer winding numbers of the free-space regions with representatives `reps` (as
/// [`Regions::reps`]) of a closed surface (the mesh, or mesh plus caps), with one evaluation per
/// block of [`ANCHOR_BLOCK`]³ samples instead of one per region: `eval(p, u)` gives the
/// integer at the block's representative farthest from the surface (or `None`), and every other
/// region of the block gets it less the signed crossings (`crossings(a, b)`, `w(a) - w(b)`) of
/// the segment from there to its own representative. Exact where the surface is closed (its
/// integer changes only at crossings, by one each); both ends must be `off` clear of it.
/// `None` for the regions left to their own evaluation; also the number of evaluations made.
fn anchored(
    reps: &[(f32, usize)],
    spec: &GridSpec,
    off: f32,
    eval: impl Fn(Vec3, f32, &mut Vec<u32>) -> Option<i64> + Sync,
    crossings: impl Fn(Vec3, Vec3, &mut Vec<u32>) -> i32 + Sync,
) -> (Vec<Option<i64>>, u64) {
    let bd = (spec.dims + (ANCHOR_BLOCK - 1)) / ANCHOR_BLOCK;
    let block = |s: usize| {
        let c = spec.coords(s) / ANCHOR_BLOCK;
        c.x as usize + bd.x as usize * (c.y as usize + bd.y as usize * c.z as usize)
    };
    let mut order: Vec<u32> = (0..reps.len() as u32).collect();
    order.par_sort_unstable_by_key(|&r| (block(reps[r as usize].1), r));
    let mut groups: Vec<&[u32]> = Vec::new();
    let mut rest = &order[..];
    while let Some(&first) = rest.first() {
        let b = block(reps[first as usize].1);
        let n = rest.partition_point(|&r| block(reps[r as usize].1) == b);
        let (g, r) = rest.split_at(n);
        groups.push(g);
        rest = r;
    }
    let position = |s: usize| {
        let c = spec.coords(s);
        spec.position(c.x, c.y, c.z)
    };
    let evaluations = AtomicU64::new(0);
    let solved: Vec<Vec<(u32, Option<i64>)>> = groups
        .par_iter()
        .map_init(Vec::new, |stack, g| {
            let group: Vec<(f32, Vec3)> = g
                .iter()
                .map(|&r| {
                    let (u, s) = reps[r as usize];
                    (u, position(s))
                })
                .collect();
            let (k, evaluated) = carry_from_farthest(&group, off, &eval, &crossings, stack);
            evaluations.fetch_add(u64::from(evaluated), Ordering::Relaxed);
            g.iter().copied().zip(k).collect()
        })
        .collect();
    let mut out = vec![None; reps.len()];
    for (r, v) in solved.into_iter().flatten() {
        out[r as usize] = v;
    }
    (out, evaluations.into_inner())
}

/// One group of free-space regions of a closed surface, as `(distance from the surface,
/// representative)`: the integer winding number `eval` gives at the representative farthest
/// from the surface (the last of equals), and for every other region that integer less the
/// signed crossings (`crossings(a, b)`, `w(a) - w(b)`) of the segment between the two
/// representatives; `None` where either end is within `off` of the surface or `eval` gave
/// none. Also whether `eval` ran. The shared step of [`anchored`] and of the band's bricks.
pub(super) fn carry_from_farthest(
    group: &[(f32, Vec3)],
    off: f32,
    eval: impl Fn(Vec3, f32, &mut Vec<u32>) -> Option<i64>,
    crossings: impl Fn(Vec3, Vec3, &mut Vec<u32>) -> i32,
    stack: &mut Vec<u32>,
) -> (Vec<Option<i64>>, bool) {
    let Some((a, &(ua, q))) = group
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.0.total_cmp(&y.1.0))
    else {
        return (Vec::new(), false);
    };
    let k = (ua > off).then(|| eval(q, ua, stack)).flatten();
    let carried = group
        .iter()
        .enumerate()
        .map(|(r, &(u, p))| match k {
            _ if r == a => k,
            Some(k) if u > off => Some(k - i64::from(crossings(q, p, stack))),
            _ => None,
        })
        .collect();
    (carried, ua > off)
}

/// Lattice step of the open-mesh path, in samples.
const LATTICE: u32 = 4;
/// Winding-number margin around 0.5 for signing a lattice cell from its corners.
const LATTICE_MARGIN: f64 = 0.1;

/// Largest drift of the winding number (crossings aside) over a lattice cell for which its
/// samples take their nearest corner's value less the crossings on the way
/// ([`super::boundary`]). A carried value still decides only where it is clear of 1/2 by the
/// drift and more, so a larger limit costs nothing where the drift is large, and it carries
/// the clear side of an open sheet nearer its rim (at 0.15, `TestScene.gltf` at 256^3
/// evaluated 16% more samples). It also bounds the drift in the capped path's choice of the
/// lattice ([`lattice_carries`]); on the corpus both limits choose the same paths.
const CARRY_DRIFT: f64 = 0.3;
/// A carried value decides a sample's side only when it is this much farther from 1/2 than the
/// corner's error and the drift together: the exact winding number is then at least this far
/// from 1/2, so per-sample evaluation (exact, or fast within 0.02) gives the same side. (It
/// was 0.05; 0.03 still leaves half again the fast winding numbers' guarantee, whose worst
/// measured error on the corpus is 0.013, and on `TestScene.gltf`, whose ground sheet keeps
/// `w` just under 1/2 for several voxels beneath it, it evaluates 12% fewer samples.)
const CARRY_MARGIN: f64 = 0.03;

/// How far a lattice corner's value (from [`winding`] with [`LATTICE_MARGIN`]) may be from the
/// exact winding number: rounding for exact values; for fast ones the coarse pass's half
/// clearance where the value is that clear of 1/2 (the coarse estimate may have decided it),
/// else the fast winding number's guarantee.
fn corner_error(method: SignMethod, w: f64) -> f64 {
    if method == SignMethod::Winding {
        1e-6
    } else if (w - 0.5).abs() > COARSE_CLEAR + LATTICE_MARGIN {
        0.5 * COARSE_CLEAR
    } else {
        0.02
    }
}

/// How far a corner's winding number can drift, crossings aside, on the way to any point of
/// the box `lo..hi` nearer it than the other corners (a segment in the box at most half its
/// diagonal long), by `field`'s bound; `None` where there is no field or the bound reaches
/// [`CARRY_DRIFT`].
pub(super) fn carry_drift(field: Option<&BoundaryField>, lo: Vec3, hi: Vec3) -> Option<f64> {
    let half = 0.5 * f64::from((hi - lo).length()) * (1.0 + 1e-6);
    field
        .map(|f| f.gradient_bound(lo, hi, CARRY_DRIFT / half) * half)
        .filter(|e| e.is_finite())
}

/// A lattice corner's winding number carried to a sample: `(q, wq, uq)` the corner's position,
/// winding number (from [`winding`] with [`LATTICE_MARGIN`]) and distance to the surface,
/// `(p, up)` the sample's. Returns `wq` less the signed crossings of the segment, and whether
/// that decides the sample's side (clear of 1/2 by the corner's error, `drift` and
/// [`CARRY_MARGIN`]); `None` where either end lies within `off` of the surface (far more
/// than the rounding of a crossing's place on the segment).
#[allow(clippy::too_many_arguments)]
pub(super) fn carry_to(
    sdf: &MeshSdf,
    method: SignMethod,
    (q, wq, uq): (Vec3, f64, f32),
    (p, up): (Vec3, f32),
    drift: f64,
    off: f32,
    stack: &mut Vec<u32>,
) -> Option<(f64, bool)> {
    if uq <= off || up <= off {
        return None;
    }
    let w = wq - f64::from(sdf.segment_winding_change(q, p, stack));
    let clear = corner_error(method, wq) + drift + CARRY_MARGIN;
    Some((w, (w - 0.5).abs() > clear))
}

/// Most boundary edges for which the lattice carries its corners' values to second order
/// ([`SecondOrder`]): each corner's gradient is a sum over every edge.
const SECOND_ORDER_EDGES: usize = 2048;

/// The second-order carry over one lattice cell (or band brick), for samples whose
/// first-order carry did not decide: the corner's winding number less the crossings plus its
/// gradient along the way
/// ([`BoundaryField::gradient`]), within the corner's error and half the squared length
/// times the Hessian bound over the cell ([`BoundaryField::hessian_bound`]). Under an open
/// sheet far from its rim the first-order drift is a few hundredths, the second-order
/// remainder thousandths. The bound and the corners' gradients are computed on first use.
pub(super) struct SecondOrder<'a> {
    field: Option<&'a BoundaryField>,
    lo: Vec3,
    hi: Vec3,
    /// Above this the remainder would exceed the first-order drift over the cell.
    limit: f64,
    hessian: Option<f64>,
    gradients: [Option<DVec3>; 8],
}

impl<'a> SecondOrder<'a> {
    pub(super) fn new(
        field: Option<&'a BoundaryField>,
        drift: Option<f64>,
        lo: Vec3,
        hi: Vec3,
    ) -> Self {
        let half = 0.5 * f64::from((hi - lo).length()) * (1.0 + 1e-6);
        let field = field.filter(|f| f.num_edges() <= SECOND_ORDER_EDGES);
        SecondOrder {
            field: field.filter(|_| drift.is_some()),
            lo,
            hi,
            limit: 2.0 * drift.unwrap_or(0.0) / (half * half),
            hessian: None,
            gradients: [None; 8],
        }
    }

    /// `first`: the first-order carry of [`carry_to`] to the sample `p` from the cell's
    /// corner `k` (x, y, z bits) at `q` with winding number `wq`. Where it did not decide, the
    /// value carried to second order and whether that decides the side (`first` unchanged
    /// where the cell has no finite bound); `first` itself where it decided or is `None`.
    pub(super) fn carry(
        &mut self,
        method: SignMethod,
        first: Option<(f64, bool)>,
        (k, q, wq): (usize, Vec3, f64),
        p: Vec3,
    ) -> Option<(f64, bool)> {
        let (w, false) = first? else {
            return first;
        };
        let Some(field) = self.field else {
            return first;
        };
        let (lo, hi, limit) = (self.lo, self.hi, self.limit);
        let h = *self
            .hessian
            .get_or_insert_with(|| field.hessian_bound(lo, hi, limit));
        if !h.is_finite() {
            return first;
        }
        let g = *self.gradients[k].get_or_insert_with(|| field.gradient(q));
        let d = (p - q).as_dvec3();
        let w2 = w + g.dot(d);
        let clear = corner_error(method, wq) + 0.5 * d.length_squared() * h + 1e-9 + CARRY_MARGIN;
        Some((w2, (w2 - 0.5).abs() > clear))
    }
}

fn lattice_coords(n: u32) -> Vec<u32> {
    let mut v: Vec<u32> = (0..n).step_by(LATTICE as usize).collect();
    if *v.last().expect("n >= 2") != n - 1 {
        v.push(n - 1);
    }
    v
}

/// A lattice task's samples left to evaluate (their slots in the slab and positions), with
/// its scratch.
#[derive(Default)]
struct Pending {
    stack: Vec<u32>,
    lanes: Vec<(u32, u16)>,
    slots: Vec<usize>,
    points: Vec<Vec3>,
    /// Samples whose carried value came within [`NEAR_HALF`] of 1/2 (fast method only): the
    /// full evaluation alone, no coarse pass.
    near_slots: Vec<usize>,
    near_points: Vec<Vec3>,
    values: Vec<f64>,
}

/// A sample whose carried value is this near 1/2 is evaluated in full at once (fast method):
/// the coarse pass decides only beyond [`COARSE_CLEAR`] of 1/2, and its error, the corner's
/// and the drift are together far below the difference.
const NEAR_HALF: f64 = 0.15;

/// Corners of a lattice cell within the coarse pass's clearance of 1/2 from which the cell's
/// samples left to evaluation skip that pass too, as those carried near 1/2 do: by an open
/// mesh's boundary the coarse pass rarely decides, and walking it first cost beetle's signs
/// 15% (0.058 to 0.049 s at 128³, 0.395 to 0.341 s at 256³; `TestScene.gltf` 0.070 to 0.057 s
/// at 128³; the teapot even; 1 corner instead of 4 the same). The values decide alike either
/// way.
const UNCLEAR_CORNERS: usize = 4;

/// Whether [`UNCLEAR_CORNERS`] of a cell's or brick's corner winding numbers `ws` are within
/// the coarse pass's clearance of 1/2: its samples left to evaluation then skip that pass.
pub(super) fn corners_unclear(ws: impl IntoIterator<Item = f64>) -> bool {
    ws.into_iter()
        .filter(|w| (w - 0.5).abs() < COARSE_CLEAR)
        .count()
        >= UNCLEAR_CORNERS
}

/// The lattice path; `field` is the mesh's [`BoundaryField`] (`None`: no boundary, nothing is
/// carried).
fn sign_lattice(
    sdf: &MeshSdf,
    spec: &GridSpec,
    values: &mut [f32],
    method: SignMethod,
    field: Option<&BoundaryField>,
) -> SignStats {
    // Winding numbers near the whole surface: the cut tree pays for itself.
    if method == SignMethod::FastWinding {
        sdf.prepare_winding_numbers();
    }
    let d = spec.dims;
    let (lx, ly, lz) = (
        lattice_coords(d.x),
        lattice_coords(d.y),
        lattice_coords(d.z),
    );
    let (cx, cy, cz) = (lx.len(), ly.len(), lz.len());
    let corner = |n: usize| {
        let (a, b, c) = (n % cx, (n / cx) % cy, n / (cx * cy));
        spec.position(lx[a], ly[b], lz[c])
    };
    let lat = windings_at(sdf, method, cx * cy * cz, corner, LATTICE_MARGIN);
    let threshold = max_sample_spacing(spec) * 0.5 * 3f32.sqrt() * (1.0 + FREE_MARGIN);
    let nx = d.x as usize;
    let ny = d.y as usize;
    // The lattice samples' unsigned distances (the slabs below split `values`), and the
    // boundary's field for carrying corner values to the samples of cells that hold surface.
    let lat_u: Vec<f32> = (0..cx * cy * cz)
        .map(|n| {
            let (a, b, c) = (n % cx, (n / cx) % cy, n / (cx * cy));
            values[lx[a] as usize + nx * (ly[b] as usize + ny * lz[c] as usize)]
        })
        .collect();
    // One task per z-range of lattice cells: it owns samples k in [lz[c], lz[c+1]) (the last
    // range also owns the final layer), so tasks write disjoint slices.
    let ranges: Vec<(usize, usize)> = (0..cz - 1)
        .map(|c| {
            (
                lz[c] as usize,
                if c + 2 == cz {
                    d.z as usize
                } else {
                    lz[c + 1] as usize
                },
            )
        })
        .collect();
    let mut slabs: Vec<&mut [f32]> = Vec::with_capacity(ranges.len());
    let mut rest = &mut values[..];
    for &(k0, k1) in &ranges {
        let (a, b) = rest.split_at_mut((k1 - k0) * nx * ny);
        slabs.push(a);
        rest = b;
    }
    let counts: Vec<(u64, u64)> = slabs
        .into_par_iter()
        .zip(ranges.par_iter())
        .enumerate()
        .map_init(Pending::default, |pending, (c, (slab, &(k0, k1)))| {
            let Pending {
                stack,
                lanes,
                slots,
                points,
                near_slots,
                near_points,
                values: evaluated,
            } = pending;
            slots.clear();
            points.clear();
            near_slots.clear();
            near_points.clear();
            let (mut evals, mut whole) = (0u64, 0u64);
            let cell_ranges = |l: &[u32], n: u32| -> Vec<(u32, u32)> {
                (0..l.len() - 1)
                    .map(|a| (l[a], if a + 2 == l.len() { n } else { l[a + 1] }))
                    .collect()
            };
            for (b, &(j0, j1)) in cell_ranges(&ly, d.y).iter().enumerate() {
                for (a, &(i0, i1)) in cell_ranges(&lx, d.x).iter().enumerate() {
                    let corner = |da: usize, db: usize, dc: usize| {
                        lat[(a + da) + cx * ((b + db) + cy * (c + dc))]
                    };
                    let ws = [
                        corner(0, 0, 0),
                        corner(1, 0, 0),
                        corner(0, 1, 0),
                        corner(1, 1, 0),
                        corner(0, 0, 1),
                        corner(1, 0, 1),
                        corner(0, 1, 1),
                        corner(1, 1, 1),
                    ];
                    let all_in = ws.iter().all(|&w| w > 0.5 + LATTICE_MARGIN);
                    let unclear = corners_unclear(ws);
                    let all_out = ws.iter().all(|&w| w < 0.5 - LATTICE_MARGIN);
                    let mut surface_free = true;
                    'scan: for k in k0..k1 {
                        for j in j0..j1 {
                            for i in i0..i1 {
                                let v = slab[(k - k0) * nx * ny + j as usize * nx + i as usize];
                                if v <= threshold {
                                    surface_free = false;
                                    break 'scan;
                                }
                            }
                        }
                    }
                    let uniform = surface_free && (all_in || all_out);
                    if uniform {
                        whole += 1;
                    }
                    let (cell_lo, cell_hi) = (
                        spec.position(lx[a], ly[b], lz[c]),
                        spec.position(lx[a + 1], ly[b + 1], lz[c + 1]),
                    );
                    let drift = if uniform {
                        None
                    } else {
                        carry_drift(field, cell_lo, cell_hi)
                    };
                    let mut second = SecondOrder::new(field, drift, cell_lo, cell_hi);
                    let nearest =
                        |i: u32, l: &[u32], a: usize| usize::from(l[a + 1] - i < i - l[a]);
                    let off = 1e-3 * spec.voxel_size;
                    for k in k0..k1 {
                        for j in j0..j1 {
                            for i in i0..i1 {
                                let idx = (k - k0) * nx * ny + j as usize * nx + i as usize;
                                let inside = if uniform {
                                    all_in
                                } else {
                                    let p = spec.position(i, j, k as u32);
                                    let on_lattice = lx
                                        .binary_search(&i)
                                        .ok()
                                        .zip(ly.binary_search(&j).ok())
                                        .zip(lz.binary_search(&(k as u32)).ok());
                                    let mut carried = |stack: &mut Vec<u32>| {
                                        let drift = drift?;
                                        let (da, db, dc) = (
                                            nearest(i, &lx, a),
                                            nearest(j, &ly, b),
                                            nearest(k as u32, &lz, c),
                                        );
                                        let n = (a + da) + cx * ((b + db) + cy * (c + dc));
                                        let q = spec.position(lx[a + da], ly[b + db], lz[c + dc]);
                                        let first = carry_to(
                                            sdf,
                                            method,
                                            (q, lat[n], lat_u[n]),
                                            (p, slab[idx]),
                                            drift,
                                            off,
                                            stack,
                                        );
                                        second.carry(
                                            method,
                                            first,
                                            (da + 2 * db + 4 * dc, q, lat[n]),
                                            p,
                                        )
                                    };
                                    let w = match on_lattice {
                                        Some(((ia, ib), ic)) => lat[ia + cx * (ib + cy * ic)],
                                        None => match carried(stack) {
                                            Some((w, true)) => w,
                                            // Carried near 1/2, or in a cell whose corners
                                            // are: the full evaluation alone.
                                            c if method == SignMethod::FastWinding
                                                && (unclear
                                                    || c.is_some_and(|(w, _)| {
                                                        (w - 0.5).abs() < NEAR_HALF
                                                    })) =>
                                            {
                                                near_slots.push(idx);
                                                near_points.push(p);
                                                continue;
                                            }
                                            _ => {
                                                // Evaluated with the slab's others below.
                                                slots.push(idx);
                                                points.push(p);
                                                continue;
                                            }
                                        },
                                    };
                                    w > 0.5 && slab[idx] > 0.0
                                };
                                if inside {
                                    slab[idx] = -slab[idx];
                                }
                            }
                        }
                    }
                }
            }
            // The samples left, sixteen neighbours to a walk of the winding tree.
            let mut sign_from = |slots: &[usize], ws: &[f64]| {
                for (&idx, &w) in slots.iter().zip(ws) {
                    if w > 0.5 && slab[idx] > 0.0 {
                        slab[idx] = -slab[idx];
                    }
                }
            };
            evaluated.clear();
            evaluated.resize(points.len(), 0.0);
            windings(sdf, method, points, 0.0, evaluated, lanes);
            sign_from(slots, evaluated);
            evaluated.clear();
            evaluated.resize(near_points.len(), 0.0);
            sdf.winding_numbers_into(near_points, evaluated, lanes);
            sign_from(near_slots, evaluated);
            evals += (points.len() + near_points.len()) as u64;
            (evals, whole)
        })
        .collect();
    SignStats {
        path: SignPath::Lattice,
        winding_evaluations: lat.len() as u64 + counts.iter().map(|c| c.0).sum::<u64>(),
        regions: counts.iter().map(|c| c.1).sum(),
    }
}

/// What a region of mesh plus caps tells about its samples.
#[derive(Clone, Copy)]
pub(crate) enum CapRegion {
    /// The integer winding number `k` of mesh plus caps: `w = k - w_caps` in the region.
    K(i64),
    /// No reliable `k` (the representative lies on the caps, or its winding number was not
    /// near an integer): every sample is evaluated on its own.
    Direct,
}

impl CapRegion {
    /// The region whose sample farthest from mesh and caps is `p`, `far` from them (0: on
    /// them). Mesh plus caps is closed, so its winding number at `p` is the signed crossings
    /// of any ray from `p` to infinity: where the two opposite [`CAP_RAYS`] agree, that is `k`,
    /// with no winding tree of the mesh. Else, or within [`ray_clearance`] of mesh and caps,
    /// one winding number of mesh plus caps, rounded where it is near an integer; but where
    /// the winding tree was left for first use ([`MeshSdf::winding_tree_built`]) the region is
    /// left to its samples' own winding numbers, so that no pass builds the tree on one thread
    /// (the capped bake builds it in parallel first, if any region needs it).
    pub(crate) fn at(sdf: &MeshSdf, caps: &Caps, p: Vec3, far: f32, stack: &mut Vec<u32>) -> Self {
        if far <= 0.0 {
            return CapRegion::Direct;
        }
        if far > ray_clearance(sdf, p) {
            let k = ray_k(sdf, caps, p, CAP_RAYS[0], stack);
            if k == ray_k(sdf, caps, p, CAP_RAYS[1], stack) {
                return CapRegion::K(k);
            }
        }
        if !sdf.winding_tree_built() {
            return CapRegion::Direct;
        }
        let w = sdf.winding_number(p, stack) + caps.winding_number(p, stack);
        let k = w.round();
        if (w - k).abs() > 0.25 {
            CapRegion::Direct
        } else {
            CapRegion::K(k as i64)
        }
    }

    /// Whether sample `p` of this region is inside, with `bound` the caps' winding number
    /// bounded over the sample's brick ([`Caps::bound_in_box`]): by `k` alone where that bound
    /// is small, else by `w = k - w_caps`. The caps' fast winding number is the mesh's method
    /// on the caps' own tree, as accurate, so `w` decides as the mesh's own fast winding number
    /// would within the same guarantee; it is evaluated in full within [`CAP_MARGIN`] of 1/2.
    /// `p` must be off the caps (a region's sample: the free-space test counts the caps).
    /// Counts the winding numbers evaluated in `evals`.
    pub(crate) fn inside(
        self,
        sdf: &MeshSdf,
        caps: &Caps,
        bound: f64,
        p: Vec3,
        stack: &mut Vec<u32>,
        evals: &mut u64,
    ) -> bool {
        match self {
            CapRegion::Direct => {
                *evals += 1;
                sdf.winding_number_for_side(p, 0.0, stack) > 0.5
            }
            CapRegion::K(k) if bound < CAP_BOUND => k >= 1,
            CapRegion::K(k) => {
                *evals += 1;
                // w = k - w_caps is compared with 0.5 +- CAP_MARGIN: w_caps with k - 0.5.
                let level = k as f64 - 0.5;
                k as f64 - caps.winding_number_about(p, level, CAP_MARGIN, stack) > 0.5
            }
        }
    }
}

/// Samples whose side a capped path leaves to a winding number, queued so that four at a time
/// share a walk of a tree: the mesh's ([`CapRegion::Direct`]) or the caps' about `k - 1/2`.
/// [`CapEvals::flush`] decides each exactly as [`CapRegion::inside`] would.
#[derive(Default)]
pub(crate) struct CapEvals {
    direct: Vec<(usize, Vec3)>,
    caps: Vec<(usize, Vec3, i64)>,
    points: Vec<Vec3>,
    values: Vec<f64>,
    lanes: Vec<(u32, u16)>,
}

impl CapEvals {
    /// [`CapRegion::inside`] where no winding number is needed (`Some`); else the sample is
    /// queued under `slot` and `None` returned.
    pub(crate) fn inside_or_queue(
        &mut self,
        region: CapRegion,
        bound: f64,
        p: Vec3,
        slot: usize,
    ) -> Option<bool> {
        match region {
            CapRegion::K(k) if bound < CAP_BOUND => Some(k >= 1),
            CapRegion::K(k) => {
                self.caps.push((slot, p, k));
                None
            }
            CapRegion::Direct => {
                self.direct.push((slot, p));
                None
            }
        }
    }

    /// Decides the queued samples (`decide(slot, inside)` for each, queue order within each
    /// kind), empties the queue and returns how many winding numbers it evaluated.
    pub(crate) fn flush(
        &mut self,
        sdf: &MeshSdf,
        caps: &Caps,
        mut decide: impl FnMut(usize, bool),
    ) -> u64 {
        let n = (self.direct.len() + self.caps.len()) as u64;
        self.points.clear();
        self.points.extend(self.direct.iter().map(|d| d.1));
        self.values.clear();
        self.values.resize(self.points.len(), 0.0);
        sdf.winding_numbers_for_side_into(&self.points, 0.0, &mut self.values, &mut self.lanes);
        for (&(slot, _), &w) in self.direct.iter().zip(&self.values) {
            decide(slot, w > 0.5);
        }
        self.points.clear();
        self.points.extend(self.caps.iter().map(|c| c.1));
        self.values.clear();
        self.values.resize(self.points.len(), 0.0);
        // w = k - w_caps is compared with 0.5 +- CAP_MARGIN: w_caps with k - 0.5.
        let queued = &self.caps;
        let level = |i: usize| queued[i].2 as f64 - 0.5;
        caps.winding_numbers_about_into(
            &self.points,
            level,
            CAP_MARGIN,
            &mut self.values,
            &mut self.lanes,
        );
        for (&(slot, _, k), &w) in self.caps.iter().zip(&self.values) {
            decide(slot, k as f64 - w > 0.5);
        }
        self.direct.clear();
        self.caps.clear();
        n
    }
}

/// Directions of the rays that count mesh plus caps ([`CapRegion::at`], and the anchors of
/// capped batch queries): off every axis and diagonal, so that rays along grid rows and mesh
/// edges are rare. The two are opposite: a crossing of either is exact unless it passes
/// through an edge or lies at its start (within rounding), and at the start of one it is at
/// the start of the other too, counted by exactly one of them only if the two agree on the
/// point's side; a miscounted edge is rarely on both.
pub(crate) const CAP_RAYS: [Vec3; 2] = [
    Vec3::new(0.30142, 0.88911, 0.34442),
    Vec3::new(-0.30142, -0.88911, -0.34442),
];

/// The signed crossings of mesh and caps by the ray from `p` along `dir`: the integer winding
/// number of mesh plus caps at `p`, where the ray misses every edge.
pub(crate) fn ray_k(sdf: &MeshSdf, caps: &Caps, p: Vec3, dir: Vec3, stack: &mut Vec<u32>) -> i64 {
    i64::from(sdf.ray_crossings(p, dir, stack).1 + caps.ray_winding(p, dir, stack))
}

/// How far from mesh and caps a point must be for crossings from it to count: the rounding of
/// f32 coordinates of that magnitude (mesh and point, 2^-24 relative) by a wide margin. Nearer,
/// a crossing at the ray's start may fall on the wrong side of it for both rays at once, and
/// `k` be the other side's while the caps' winding number (f64) is this side's.
pub(crate) fn ray_clearance(sdf: &MeshSdf, p: Vec3) -> f32 {
    let b = sdf.bounds();
    RAY_CLEAR * p.abs().max(b.min.abs()).max(b.max.abs()).max_element()
}

/// [`ray_clearance`] relative to the coordinates' magnitude: about 17 f32 ulps.
const RAY_CLEAR: f32 = 1e-6;

/// The bound on `|w_caps|` below which a sample's sign is `k`'s (the `limit` to pass to
/// [`Caps::bound_in_box`]).
pub(crate) const CAP_BOUND: f64 = 0.5 - CAP_MARGIN;

/// The caps' winding number bounded over the samples `lo..=hi` of `spec`
/// ([`Caps::bound_in_box`] up to [`CAP_BOUND`]): the per-brick test of both capped paths.
pub(super) fn caps_bound_over(
    caps: &Caps,
    spec: &GridSpec,
    lo: glam::UVec3,
    hi: glam::UVec3,
) -> f64 {
    caps.bound_in_box(
        spec.position(lo.x, lo.y, lo.z),
        spec.position(hi.x, hi.y, hi.z),
        CAP_BOUND,
    )
}

/// The caps' bounds over the boxes of [`FINE_BRICK`]³ samples that tile `lo..lo + size` (a
/// brick of [`CAP_BRICK`]³ samples or less, clipped to the grid), x fastest, given the
/// brick's own bound `coarse`: the brick's bound where it is below [`CAP_BOUND`], the fine
/// boxes' own where it is not. Near the caps most of a brick's samples are still far from them
/// (the caps pass one corner): on 2CylinderEngine.glb at 256 the winding evaluations fell
/// from 648,006 to 189,598.
pub(super) fn caps_bound_fine(
    caps: &Caps,
    spec: &GridSpec,
    lo: glam::UVec3,
    size: glam::UVec3,
    coarse: f64,
) -> [f64; FINE_PER * FINE_PER * FINE_PER] {
    let mut out = [coarse; FINE_PER * FINE_PER * FINE_PER];
    if coarse < CAP_BOUND {
        return out;
    }
    let per = FINE_PER as u32;
    for (f, b) in out.iter_mut().enumerate() {
        let f = f as u32;
        let o = glam::UVec3::new(f % per, (f / per) % per, f / (per * per)) * FINE_BRICK;
        if o.cmpge(size).any() {
            continue;
        }
        let hi = (o + FINE_BRICK - 1).min(size - 1);
        *b = caps_bound_over(caps, spec, lo + o, lo + hi);
    }
    out
}

/// The index in [`caps_bound_fine`]'s array of the sample at `o` within its brick.
pub(super) fn fine_index(o: glam::UVec3) -> usize {
    let f = o / FINE_BRICK;
    (f.x as usize) + FINE_PER * (f.y as usize + FINE_PER * f.z as usize)
}

/// Whether more than `fraction` of the boxes bounded by [`caps_bound_over`] are near the caps
/// (their bound reached [`CAP_BOUND`]): where the capped paths step aside.
pub(super) fn mostly_near_caps(bounds: &[f64], fraction: f64) -> bool {
    let near = bounds.iter().filter(|&&b| b >= CAP_BOUND).count();
    near as f64 > fraction * bounds.len() as f64
}

/// Largest share of bricks near the caps for which the capped path is used.
const CAP_MAX_NEAR: f64 = 0.12;

/// Most samples in bricks near the caps ([`near_caps_samples`]) per sample by the surface for
/// which the capped path is used beyond [`CAP_MAX_NEAR`] of the bricks.
const CAP_MAX_WORK: usize = 2;

/// Samples in the bricks of [`CAP_BRICK`]³ samples whose bound reached [`CAP_BOUND`]: at most
/// the samples that evaluate the caps (the fine boxes let some off), and cheap to count
/// before choosing a path.
fn near_caps_samples(bounds: &[f64], spec: &GridSpec) -> usize {
    bounds
        .par_iter()
        .enumerate()
        .filter(|(_, b)| **b >= CAP_BOUND)
        .map(|(n, _)| {
            let (lo, hi) = cap_brick(n, spec.dims);
            let size = hi - lo + 1;
            (size.x * size.y * size.z) as usize
        })
        .sum()
}

/// Largest share of bricks near the caps for which the capped path is used when the lattice
/// could carry few signs ([`lattice_carries`]).
const CAP_MAX_NEAR_UNCARRIED: f64 = 0.5;

/// Whether the lattice path could carry the signs of at least a fifth of the bricks of
/// [`CAP_BRICK`]³ samples that hold surface: the boundary's field bounds the drift over the
/// brick below [`CARRY_DRIFT`] over the half diagonal of a lattice cell (a bound over the brick
/// holds over its cells).
fn lattice_carries(field: Option<&BoundaryField>, spec: &GridSpec, values: &[f32]) -> bool {
    let Some(field) = field else {
        return true;
    };
    let d = spec.dims;
    let (nx, ny) = (d.x as usize, d.y as usize);
    let bd = (d + (CAP_BRICK - 1)) / CAP_BRICK;
    let h = max_sample_spacing(spec);
    let half = 0.5 * f64::from(LATTICE) * f64::from(h) * 3f64.sqrt() * (1.0 + 1e-6);
    let (surface, carried) = (0..bd.x as usize * bd.y as usize * bd.z as usize)
        .into_par_iter()
        .map(|n| {
            let (lo, hi) = cap_brick(n, d);
            let holds = (lo.z..=hi.z).any(|k| {
                (lo.y..=hi.y).any(|j| {
                    let row = (k as usize * ny + j as usize) * nx;
                    values[row + lo.x as usize..=row + hi.x as usize]
                        .iter()
                        .any(|&v| v <= h)
                })
            });
            if !holds {
                return (0u64, 0u64);
            }
            let g = field.gradient_bound(
                spec.position(lo.x, lo.y, lo.z),
                spec.position(hi.x, hi.y, hi.z),
                CARRY_DRIFT / half,
            );
            (1, u64::from(g.is_finite()))
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    carried * 5 >= surface
}

/// Brick edge, in samples, of the grid of cap bounds.
const CAP_BRICK: u32 = 8;

/// Brick `n` (x fastest) of the bricks of [`CAP_BRICK`]³ samples over `dims`: its first and
/// last samples (the last brick of a row may be smaller).
fn cap_brick(n: usize, dims: glam::UVec3) -> (glam::UVec3, glam::UVec3) {
    let bd = (dims + (CAP_BRICK - 1)) / CAP_BRICK;
    let n = n as u32;
    let lo = glam::UVec3::new(n % bd.x, (n / bd.x) % bd.y, n / (bd.x * bd.y)) * CAP_BRICK;
    (lo, (lo + CAP_BRICK - 1).min(dims - 1))
}
/// Box edge, in samples, of the finer cap bounds within the bricks near the caps (divides
/// [`CAP_BRICK`] and the band's bricks).
const FINE_BRICK: u32 = 2;
// The band's bricks use the fine bounds too.
const _: () = assert!(CAP_BRICK == crate::grid::sparse::BRICK);
/// Fine boxes per brick edge.
const FINE_PER: usize = (CAP_BRICK / FINE_BRICK) as usize;
/// Samples decide by `k` alone where `|w_caps|` is bounded below `0.5 - CAP_MARGIN` (the fast
/// winding numbers' error is below 0.02), else by `k - w_caps`, the caps' winding number in full
/// where the coarse estimate comes within `CAP_MARGIN` of deciding.
const CAP_MARGIN: f64 = 0.05;

/// The open-mesh path of the fast winding method: regions of mesh plus caps (see
/// [`super::caps`]). Distances to the caps enter the free-space test only within two voxels of
/// the caps (exact there, bounded below by two voxels elsewhere), on a copy of the distances.
fn sign_capped(
    sdf: &MeshSdf,
    spec: &GridSpec,
    values: &mut [f32],
    caps: &Caps,
    always: bool,
) -> SignStats {
    let d = spec.dims;
    let (nx, ny) = (d.x as usize, d.y as usize);
    let bd = (d + (CAP_BRICK - 1)) / CAP_BRICK;
    let bounds: Vec<f64> = (0..bd.x as usize * bd.y as usize * bd.z as usize)
        .into_par_iter()
        .map(|n| {
            let (lo, hi) = cap_brick(n, d);
            caps_bound_over(caps, spec, lo, hi)
        })
        .collect();
    // Where the caps reach much of the grid (a hole as big as the mesh, holes all through an
    // assembly), evaluating them there costs more than the lattice path: measured on the
    // corpus at 128^3 (before the lattice carried signs), beetle (nearly all bricks near its
    // caps) was 2 to 5 times slower capped, the bunny (3%) and suzanne (9%) 4 to 12 times
    // faster. Up to half the grid the capped path still wins where the lattice could carry
    // nothing (the boundary beside nearly every surface cell, as 2CylinderEngine's 42%: signs
    // at 256 0.90 s capped against 2.06 s), and loses where it can (teapot, also 42%: 0.59 s
    // against 0.19 s). Since the caps zip gaps shut and are bounded over 2^3 boxes, the
    // engine's caps reach 4% to 7% of its bricks at 128 and 256, but still 38% at 64; beetle's
    // and SimpleSparseAccessor's (holes as large as the mesh) 41% to 48%. What tells them
    // apart is the work: samples in bricks near the caps (each may evaluate them) against
    // samples by the surface (what the lattice evaluates where it carries nothing): beetle at
    // 128^3 about a million against 21,348 (capped 0.72 s, lattice 0.25 s), the engine at 64
    // 16,000 against 14,984. Counted before the lattice's carry test, which costs more.
    let h = max_sample_spacing(spec);
    if !always && mostly_near_caps(&bounds, CAP_MAX_NEAR) {
        let field = BoundaryField::build(sdf.mesh());
        if mostly_near_caps(&bounds, CAP_MAX_NEAR_UNCARRIED)
            || near_caps_samples(&bounds, spec)
                > CAP_MAX_WORK * values.par_iter().filter(|&&v| v <= h).count()
            || lattice_carries(field.as_ref(), spec, values)
        {
            return sign_lattice(sdf, spec, values, SignMethod::FastWinding, field.as_ref());
        }
    }
    // Within the bricks near the caps (only there: a box per brick would be a gigabyte at
    // 1024^3), the bound again over boxes of FINE_BRICK^3 samples.
    type Fine = Option<Box<[f64; FINE_PER * FINE_PER * FINE_PER]>>;
    let fine: Vec<Fine> = bounds
        .par_iter()
        .enumerate()
        .map(|(n, &coarse)| {
            (coarse >= CAP_BOUND).then(|| {
                let (lo, hi) = cap_brick(n, d);
                Box::new(caps_bound_fine(caps, spec, lo, hi - lo + 1, coarse))
            })
        })
        .collect();
    let reach = 2.0 * h;
    let mut u: Vec<f32> = values.par_iter().map(|&v| v.min(reach)).collect();
    let cm = caps.mesh();
    let cap_tris: Vec<[Vec3; 3]> = (0..cm.num_triangles()).map(|t| cm.triangle(t)).collect();
    // Each triangle's own box (exact: its corners' coordinates) and that box `reach` wider.
    let boxes: Vec<(Vec3, Vec3, Vec3, Vec3)> = cap_tris
        .iter()
        .map(|t| {
            let (tlo, thi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
            (tlo - Vec3::splat(reach), thi + Vec3::splat(reach), tlo, thi)
        })
        .collect();
    let inv = 1.0 / spec.voxel_size;
    // Index ranges one sample wider than the box on each side: rounding of the positions
    // cannot drop a sample within `reach` (any sample's exact cap distance is a valid value).
    let lo_idx = |x: f32, a: usize| (((x - spec.origin[a]) * inv).floor() - 1.0).max(0.0) as u32;
    let hi_idx = |x: f32, a: usize| {
        (((x - spec.origin[a]) * inv).ceil() + 1.0)
            .min((d[a] - 1) as f32)
            .max(0.0) as u32
    };
    u.par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(k, layer)| {
            let z = spec.position(0, 0, k as u32).z;
            for (&[a, b, c], &(lo, hi, tlo, thi)) in cap_tris.iter().zip(&boxes) {
                if z < lo.z || z > hi.z {
                    continue;
                }
                let (i0, i1, j0, j1) = (
                    lo_idx(lo.x, 0),
                    hi_idx(hi.x, 0),
                    lo_idx(lo.y, 1),
                    hi_idx(hi.y, 1),
                );
                // The triangle's box bounds its distance from below (to a rounding, which
                // FREE_MARGIN covers): samples already that near the mesh or another cap skip
                // the exact distance. Near the seams of a CAD mesh that is most of them
                // (2CylinderEngine.glb at 128^3: signs 0.160 s to 0.139 s).
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        let x = &mut layer[j as usize * nx + i as usize];
                        let p = spec.position(i, j, k as u32);
                        let gap = (tlo - p).max(p - thi).max(Vec3::ZERO);
                        if gap.length_squared() >= *x * *x {
                            continue;
                        }
                        let dist = closest_point_triangle(p, a, b, c).distance_squared.sqrt();
                        if dist < *x {
                            *x = dist;
                        }
                    }
                }
            }
        });
    let regions = label_regions(&u, spec);
    drop(u);
    let position = |s: usize| {
        let c = spec.coords(s);
        spec.position(c.x, c.y, c.z)
    };
    // Mesh plus caps is closed: one integer per block of regions, carried by crossings.
    let eval = |p: Vec3, ur: f32, stack: &mut Vec<u32>| match CapRegion::at(sdf, caps, p, ur, stack)
    {
        CapRegion::K(k) => Some(k),
        CapRegion::Direct => None,
    };
    let cross = |a: Vec3, b: Vec3, stack: &mut Vec<u32>| {
        sdf.segment_winding_change(a, b, stack) + caps.segment_winding_change(a, b, stack)
    };
    let (k, anchors) = anchored(&regions.reps, spec, 1e-3 * spec.voxel_size, eval, cross);
    let evals = AtomicU64::new(anchors);
    let status: Vec<CapRegion> = regions
        .reps
        .par_iter()
        .zip(k.par_iter())
        .map_init(Vec::new, |stack, (&(ur, s), k)| match k {
            Some(k) => CapRegion::K(*k),
            None => {
                evals.fetch_add(u64::from(ur > 0.0), Ordering::Relaxed);
                CapRegion::at(sdf, caps, position(s), ur, stack)
            }
        })
        .collect();
    // Regions left to their samples' own winding numbers: the mesh's winding tree, if the
    // preparation left it out, in parallel before the pass that evaluates them.
    if status.iter().any(|s| matches!(s, CapRegion::Direct)) {
        sdf.build_winding_tree();
    }
    values
        .par_chunks_mut(nx)
        .enumerate()
        .for_each_init(CapEvals::default, |queue, (r, row)| {
            let (j, k) = ((r % ny) as u32, (r / ny) as u32);
            let brick_row = (j / CAP_BRICK + bd.y * (k / CAP_BRICK)) * bd.x;
            let inner = glam::UVec3::new(0, j % CAP_BRICK, k % CAP_BRICK);
            regions.for_each_run(r, nx, |range, region| {
                let st = status[region as usize];
                for i in range {
                    if row[i] == 0.0 {
                        continue;
                    }
                    let p = spec.position(i as u32, j, k);
                    let b = (brick_row + i as u32 / CAP_BRICK) as usize;
                    let bound = match &fine[b] {
                        None => bounds[b],
                        Some(f) => {
                            f[fine_index(inner + glam::UVec3::new(i as u32 % CAP_BRICK, 0, 0))]
                        }
                    };
                    if queue.inside_or_queue(st, bound, p, i) == Some(true) {
                        row[i] = -row[i];
                    }
                }
            });
            // The row's samples left to winding numbers, sixteen neighbours to a walk.
            let e = queue.flush(sdf, caps, |i, inside| {
                if inside {
                    row[i] = -row[i];
                }
            });
            evals.fetch_add(e, Ordering::Relaxed);
        });
    SignStats {
        path: SignPath::Capped,
        winding_evaluations: evals.load(Ordering::Relaxed),
        regions: regions.reps.len() as u64,
    }
}
