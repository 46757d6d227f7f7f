//! The marching-tetrahedra kernel: blocks of 8³ cells of the padded lattice in parallel, one
//! vertex per crossed lattice edge, merged by edge key (see the module docs of
//! [`crate::extract`] for why it is watertight, manifold and deterministic).

use glam::{DVec3, IVec3, UVec3, Vec3};
use rayon::prelude::*;

use super::Extraction;
use crate::grid::sparse::{BRICK, SparseGrid, brick_dims};
use crate::grid::{DenseGrid, GridSpec};

/// Cells per block edge.
const B: u32 = 8;
/// Samples per block edge (the cells' far corners included).
const S: usize = B as usize + 1;

/// What the kernel needs of a grid.
pub(super) trait Lattice: Sync {
    fn spec(&self) -> &GridSpec;
    /// Value of real sample `[i, j, k]` (in range). Its class (`< iso` or not) must be right;
    /// its magnitude only matters where a neighbour has the other class.
    fn value(&self, i: u32, j: u32, k: u32) -> f32;
    /// Samples `[i0 + m, j, k]` for `m < out.len()` (all in range), as [`Lattice::value`].
    #[inline]
    fn row(&self, i0: u32, j: u32, k: u32, out: &mut [f32]) {
        for (m, o) in out.iter_mut().enumerate() {
            *o = self.value(i0 + m as u32, j, k);
        }
    }
    /// False only when no cell of padded block `b` can have a sign change.
    fn block_may_cross(&self, b: UVec3) -> bool;
}

pub(super) struct DenseLattice<'a> {
    grid: &'a DenseGrid,
}

impl<'a> DenseLattice<'a> {
    pub(super) fn new(grid: &'a DenseGrid, _iso: f32) -> Self {
        DenseLattice { grid }
    }
}

impl Lattice for DenseLattice<'_> {
    fn spec(&self) -> &GridSpec {
        self.grid.spec()
    }
    #[inline]
    fn value(&self, i: u32, j: u32, k: u32) -> f32 {
        self.grid.value_at_index(i, j, k)
    }
    #[inline]
    fn row(&self, i0: u32, j: u32, k: u32, out: &mut [f32]) {
        let at = self.grid.spec().index(i0, j, k);
        let src = &self.grid.values()[at..at + out.len()];
        // Rows are at most S long: a fixed-size copy where the row is whole, not a memmove call.
        match (
            <&mut [f32; S]>::try_from(&mut *out),
            <&[f32; S]>::try_from(src),
        ) {
            (Ok(o), Ok(s)) => *o = *s,
            _ => out.copy_from_slice(src),
        }
    }
    fn block_may_cross(&self, _b: UVec3) -> bool {
        true
    }
}

pub(super) struct SparseLattice<'a> {
    grid: &'a SparseGrid,
    iso: f32,
    /// Per brick (x fastest): `None` for a dense brick, else whether its samples are inside.
    empty_inside: Vec<Option<bool>>,
    bdims: UVec3,
}

impl<'a> SparseLattice<'a> {
    pub(super) fn new(grid: &'a SparseGrid, iso: f32) -> Self {
        let bdims = brick_dims(grid.spec().dims);
        let mut empty_inside = Vec::with_capacity((bdims.x * bdims.y * bdims.z) as usize);
        for bz in 0..bdims.z {
            for by in 0..bdims.y {
                for bx in 0..bdims.x {
                    let s = UVec3::new(bx, by, bz) * BRICK;
                    empty_inside.push(
                        grid.empty_bound(s.x, s.y, s.z)
                            .map(|v| v.is_sign_negative()),
                    );
                }
            }
        }
        SparseLattice {
            grid,
            iso,
            empty_inside,
            bdims,
        }
    }
}

impl Lattice for SparseLattice<'_> {
    fn spec(&self) -> &GridSpec {
        self.grid.spec()
    }
    #[inline]
    fn value(&self, i: u32, j: u32, k: u32) -> f32 {
        if let Some(v) = self.grid.stored(i, j, k) {
            return v;
        }
        // An empty brick's samples take its sign: a lower bound of -0.0 would otherwise read
        // as outside.
        let b = self.grid.empty_bound(i, j, k).unwrap_or(0.0);
        if b.is_sign_negative() {
            b.min(next_toward(self.iso, f32::NEG_INFINITY))
        } else {
            b.max(self.iso)
        }
    }
    fn block_may_cross(&self, b: UVec3) -> bool {
        // Padded block `b` covers real samples `8b - 1 ..= 8b + 7`: bricks `b - 1` and `b` per
        // axis, or the virtual outside layer past either end of the grid.
        let n = self.grid.spec().dims;
        let mut class: Option<bool> = None;
        let mut same = |c: bool| match class {
            None => {
                class = Some(c);
                true
            }
            Some(x) => x == c,
        };
        let mut ranges = [(0u32, 0u32); 3];
        let mut touches_outside = false;
        for a in 0..3 {
            let lo = (b[a] * B) as i64 - 1;
            let hi = (b[a] * B + B - 1) as i64;
            if lo < 0 || hi >= n[a] as i64 {
                touches_outside = true;
            }
            let lo = lo.max(0) as u32;
            let hi = (hi as u32).min(n[a] - 1);
            ranges[a] = (lo / BRICK, hi / BRICK);
        }
        if touches_outside && !same(false) {
            return true;
        }
        for bz in ranges[2].0..=ranges[2].1 {
            for by in ranges[1].0..=ranges[1].1 {
                for bx in ranges[0].0..=ranges[0].1 {
                    let i = bx + self.bdims.x * (by + self.bdims.y * bz);
                    match self.empty_inside[i as usize] {
                        None => return true,
                        Some(c) => {
                            if !same(c) {
                                return true;
                            }
                        }
                    }
                }
            }
        }
        false
    }
}

/// The next `f32` after `x` in the direction of `toward` (`x` itself when equal or NaN).
#[inline]
fn next_toward(x: f32, toward: f32) -> f32 {
    if x.is_nan() || toward.is_nan() || x == toward {
        return x;
    }
    if x == 0.0 {
        let tiny = f32::from_bits(1);
        return if toward > 0.0 { tiny } else { -tiny };
    }
    let bits = x.to_bits();
    let up = (toward > x) == (x > 0.0);
    f32::from_bits(if up { bits + 1 } else { bits - 1 })
}

/// The six tetrahedra of the Kuhn split: corners (as cell-corner indices `i + 2j + 4k`)
/// `0, e_a, e_a + e_b, 7` for each ordering `(a, b, c)` of the axes.
const TETS: [[u8; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

#[inline]
fn corner_offset(c: u8) -> IVec3 {
    IVec3::new((c & 1) as i32, ((c >> 1) & 1) as i32, ((c >> 2) & 1) as i32)
}

/// Sign of `det(b - a, c - a, d - a)` for lattice corners.
#[inline]
fn orient(a: u8, b: u8, c: u8, d: u8) -> bool {
    let (a, b, c, d) = (
        corner_offset(a),
        corner_offset(b),
        corner_offset(c),
        corner_offset(d),
    );
    (b - a).dot((c - a).cross(d - a)) > 0
}

/// One block's output: vertices keyed by lattice edge, triangles over local vertex indices.
#[derive(Default)]
struct BlockOut {
    keys: Vec<u64>,
    positions: Vec<Vec3>,
    caps: Vec<bool>,
    /// Flat index of the block that owns each vertex (see [`Ctx::owner`]).
    owner: Vec<u32>,
    /// Local indices of the vertices this block owns, by key.
    owned: Vec<u32>,
    triangles: Vec<[u32; 3]>,
}

/// Index step in a block's sample array to cell corner `c` (`i + 2j + 4k`).
const CORNER_STEP: [usize; 8] = [0, 1, S, 1 + S, S * S, 1 + S * S, S + S * S, 1 + S + S * S];

/// A thread's vertex-id cache (see [`Ctx::block`]).
#[derive(Default)]
struct Cache {
    slots: Vec<u64>,
    stamp: u32,
}

struct Ctx<'a, L: Lattice> {
    lattice: &'a L,
    iso: f32,
    /// Real dims.
    n: UVec3,
    origin: DVec3,
    h: f64,
    /// Blocks per axis.
    nb: UVec3,
}

impl<L: Lattice> Ctx<'_, L> {
    /// The block that owns the vertex on an edge from padded sample `q`: the one holding cell
    /// `min(q, n)`. That cell has the edge (cells run from 0 to n; where `q` is on the far
    /// outside layer, `q = n + 1` on an axis the edge does not run along, and the cell one step
    /// down has it), so the owner makes every vertex it owns, and two blocks making one
    /// vertex agree on whose it is.
    fn owner(&self, q: UVec3) -> u32 {
        let c = q.min(self.n) / B;
        c.x + self.nb.x * (c.y + self.nb.y * c.z)
    }

    fn padded_key(&self, q: UVec3, d: u8) -> u64 {
        let (px, py) = (self.n.x as u64 + 2, self.n.y as u64 + 2);
        ((q.x as u64 + px * (q.y as u64 + py * q.z as u64)) << 3) | d as u64
    }

    fn world(&self, q: DVec3) -> Vec3 {
        (self.origin + (q - DVec3::ONE) * self.h).as_vec3()
    }

    /// `cache` is the calling thread's: vertex ids by lattice-edge slot, tagged with the block
    /// that made them (`stamp`, in the high half), so no block has to clear it.
    fn block(&self, b: UVec3, cache: &mut Cache) -> BlockOut {
        let out = BlockOut::default();
        if !self.lattice.block_may_cross(b) {
            return out;
        }
        let n = self.n;
        let base = b * B;
        // Padded cells go from 0 to n (n + 1 per axis).
        let cells = (n + UVec3::ONE - base).min(UVec3::splat(B));
        let samples = cells + UVec3::ONE;
        let mut vals = [0.0f32; S * S * S];
        let mut virt = [false; S * S * S];
        let outside = self.iso + self.h as f32;
        let (mut any_in, mut any_out) = (false, false);
        // Padded sample q is virtual (the outside layer) where q = 0 or q > n on some axis; the
        // real samples of a row are x in [x_lo, x_hi), read as one run.
        let x_lo = (base.x == 0) as u32;
        let x_hi = samples.x.min(n.x + 1 - base.x);
        for z in 0..samples.z {
            let qz = base.z + z;
            for y in 0..samples.y {
                let qy = base.y + y;
                let li = S * (y as usize + S * z as usize);
                let row = &mut vals[li..li + samples.x as usize];
                let vrow = &mut virt[li..li + samples.x as usize];
                if qy == 0 || qy > n.y || qz == 0 || qz > n.z || x_lo >= x_hi {
                    row.fill(outside);
                    vrow.fill(true);
                } else {
                    let (lo, hi) = (x_lo as usize, x_hi as usize);
                    row[..lo].fill(outside);
                    row[hi..].fill(outside);
                    vrow[..lo].fill(true);
                    vrow[lo..hi].fill(false);
                    vrow[hi..].fill(true);
                    self.lattice
                        .row(base.x + x_lo - 1, qy - 1, qz - 1, &mut row[lo..hi]);
                }
                let inside = row.iter().filter(|&&v| v < self.iso).count();
                any_in |= inside > 0;
                any_out |= inside < row.len();
            }
        }
        if !(any_in && any_out) {
            return out;
        }
        if cache.slots.is_empty() {
            cache.slots = vec![0; S * S * S * 8];
        }
        cache.stamp += 1;
        let tag = (cache.stamp as u64) << 32;
        let slots = &mut cache.slots;
        // Inside bit of every sample, once (each is a corner of up to eight cells).
        let mut ins_bits = [0u8; S * S * S];
        for (bit, v) in ins_bits.iter_mut().zip(vals.iter()) {
            *bit = (*v < self.iso) as u8;
        }
        let lidx = |p: UVec3| p.x as usize + S * (p.y as usize + S * p.z as usize);
        // Room for the output up front, from the cells the surface crosses (a few vertices and
        // triangles each): growing the buffers by copying was a tenth of the time.
        let mut crossing = 0usize;
        for z in 0..cells.z {
            for y in 0..cells.y {
                for x in 0..cells.x {
                    let at = lidx(UVec3::new(x, y, z));
                    let k: u8 = CORNER_STEP.iter().map(|&o| ins_bits[at + o]).sum();
                    crossing += (k != 0 && k != 8) as usize;
                }
            }
        }
        let (mut keys, mut positions, mut caps, mut owner) = (
            Vec::with_capacity(4 * crossing),
            Vec::with_capacity(4 * crossing),
            Vec::with_capacity(4 * crossing),
            Vec::with_capacity(4 * crossing),
        );
        let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(6 * crossing);
        for z in 0..cells.z {
            for y in 0..cells.y {
                for x in 0..cells.x {
                    let l = UVec3::new(x, y, z);
                    let mut inside = [false; 8];
                    let mut mask = 0u8;
                    let at = lidx(l);
                    for (c, ins) in inside.iter_mut().enumerate() {
                        let bit = ins_bits[at + CORNER_STEP[c]];
                        *ins = bit != 0;
                        mask |= bit << c;
                    }
                    if mask == 0 || mask == 255 {
                        continue;
                    }
                    for tet in &TETS {
                        let tin = tet.map(|c| inside[c as usize]);
                        let count = tin.iter().filter(|&&x| x).count();
                        if count == 0 || count == 4 {
                            continue;
                        }
                        let mut vert = |u: u8, v: u8| -> u32 {
                            let (lo, hi) = if u & v == u { (u, v) } else { (v, u) };
                            let d = lo ^ hi;
                            let lo_local = l + corner_offset(lo).as_uvec3();
                            let slot = lidx(lo_local) * 8 + d as usize;
                            if slots[slot] >> 32 != tag >> 32 {
                                let (p, cap) = self.vertex(&vals, &virt, lo_local, d, base);
                                slots[slot] = tag | positions.len() as u64;
                                keys.push(self.padded_key(base + lo_local, d));
                                owner.push(self.owner(base + lo_local));
                                positions.push(p);
                                caps.push(cap);
                            }
                            slots[slot] as u32
                        };
                        if count == 1 || count == 3 {
                            // The corner on its own side: a triangle around it.
                            let lone_inside = count == 1;
                            let i = (0..4).find(|&k| tin[k] == lone_inside).unwrap_or(0);
                            let ci = tet[i];
                            let [cj, ck, cl] = [1, 2, 3].map(|k| tet[(i + k) % 4]);
                            let a = vert(ci, cj);
                            let bb = vert(ci, ck);
                            let c = vert(ci, cl);
                            // Normal away from `ci` when it is inside, towards it when outside.
                            let away = orient(ci, cj, ck, cl);
                            if away == lone_inside {
                                triangles.push([a, bb, c]);
                            } else {
                                triangles.push([a, c, bb]);
                            }
                        } else {
                            let (mut ins, mut outs) = ([0u8; 2], [0u8; 2]);
                            let (mut ni, mut no) = (0, 0);
                            for k in 0..4 {
                                if tin[k] {
                                    ins[ni] = tet[k];
                                    ni += 1;
                                } else {
                                    outs[no] = tet[k];
                                    no += 1;
                                }
                            }
                            let ([a, b2], [c, d]) = (ins, outs);
                            let ac = vert(a, c);
                            let ad = vert(a, d);
                            let bd = vert(b2, d);
                            let bc = vert(b2, c);
                            // Both triangles point away from the inside corners; the two
                            // orientation tests are the same determinant (-orient(a, b, d, c)).
                            if orient(a, c, d, b2) {
                                triangles.push([ac, ad, bd]);
                                triangles.push([ac, bd, bc]);
                            } else {
                                triangles.push([ac, bd, ad]);
                                triangles.push([ac, bc, bd]);
                            }
                        }
                    }
                }
            }
        }
        let me = self.owner(base);
        let mut owned: Vec<u32> = (0..keys.len() as u32)
            .filter(|&li| owner[li as usize] == me)
            .collect();
        owned.sort_unstable_by_key(|&li| keys[li as usize]);
        BlockOut {
            keys,
            positions,
            caps,
            owner,
            owned,
            triangles,
        }
    }

    /// The vertex on lattice edge `lo -> lo + d` (block-local lower sample `lo`, direction bits
    /// `d`): the root of the trilinear interpolant along the edge, moved off the end samples
    /// when it rounds onto them. Also says whether it is a cap vertex (a virtual sample is
    /// involved).
    fn vertex(
        &self,
        vals: &[f32; S * S * S],
        virt: &[bool; S * S * S],
        lo: UVec3,
        d: u8,
        base: UVec3,
    ) -> (Vec3, bool) {
        let lidx = |p: UVec3| p.x as usize + S * (p.y as usize + S * p.z as usize);
        let dv = corner_offset(d).as_uvec3();
        let a = vals[lidx(lo)];
        let bv = vals[lidx(lo + dv)];
        // The samples the interpolant along this segment depends on: the corners lo + s for
        // every subset s of d (two on a cell edge, four on a face diagonal, eight on the main
        // diagonal).
        let mut subsets = [0u8; 8];
        let mut ns = 0;
        for s in 0..8u8 {
            if s & !d == 0 {
                subsets[ns] = s;
                ns += 1;
            }
        }
        let subsets = &subsets[..ns];
        let mut cap = false;
        let mut finite = true;
        for &s in subsets {
            let i = lidx(lo + corner_offset(s).as_uvec3());
            cap |= virt[i];
            finite &= vals[i].is_finite();
        }
        let iso = self.iso as f64;
        let a_in = a < self.iso;
        let t = if cap || !finite || subsets.len() == 2 {
            let (a64, b64) = (a as f64, bv as f64);
            if a.is_finite() && bv.is_finite() {
                ((iso - a64) / (b64 - a64)).clamp(0.0, 1.0)
            } else if a.is_finite() && bv.is_infinite() {
                0.0
            } else if a.is_infinite() && bv.is_finite() {
                1.0
            } else {
                0.5
            }
        } else {
            // The multilinear interpolant along a diagonal of k = 2 or 3 axes is, in Bernstein
            // form, f(t) = sum_m S_m t^m (1 - t)^(k - m) with S_m the sum of the corners that
            // are m steps up. f(0) and f(1) are on opposite sides, so a root is bracketed:
            // Newton steps, falling back to bisection whenever a step leaves the bracket.
            let k = ns.trailing_zeros() as i32;
            let mut sm = [0.0f64; 4];
            for &s in subsets {
                sm[s.count_ones() as usize] += vals[lidx(lo + corner_offset(s).as_uvec3())] as f64;
            }
            let f = |t: f64| {
                let u = 1.0 - t;
                if k == 2 {
                    let v = sm[0] * u * u + sm[1] * t * u + sm[2] * t * t - iso;
                    let dv = -2.0 * sm[0] * u + sm[1] * (u - t) + 2.0 * sm[2] * t;
                    (v, dv)
                } else {
                    let v = sm[0] * u * u * u
                        + sm[1] * t * u * u
                        + sm[2] * t * t * u
                        + sm[3] * t * t * t
                        - iso;
                    let dv = -3.0 * sm[0] * u * u
                        + sm[1] * (u * u - 2.0 * t * u)
                        + sm[2] * (2.0 * t * u - t * t)
                        + 3.0 * sm[3] * t * t;
                    (v, dv)
                }
            };
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            let (a64, b64) = (a as f64, bv as f64);
            let mut t = ((iso - a64) / (b64 - a64)).clamp(0.0, 1.0);
            if k == 2 {
                // A quadratic, A t^2 + B t + C, with f(0) = C and f(1) on opposite sides: one
                // root in [0, 1], from the cancellation-free form of the formula.
                let (qa, qb, qc) = (sm[0] - sm[1] + sm[2], sm[1] - 2.0 * sm[0], sm[0] - iso);
                let disc = (qb * qb - 4.0 * qa * qc).max(0.0);
                let q = -0.5 * (qb + disc.sqrt().copysign(qb));
                let r = [qc / q, q / qa]
                    .into_iter()
                    .filter(|r| r.is_finite())
                    .min_by(|x, y| {
                        let off = |r: f64| (r - r.clamp(0.0, 1.0)).abs();
                        off(*x).total_cmp(&off(*y))
                    });
                if let Some(r) = r {
                    t = r.clamp(0.0, 1.0);
                }
                // One Newton step polishes the rounding of the formula.
                let (v, dv) = f(t);
                let next = t - v / dv;
                if v != 0.0 && next.is_finite() && (0.0..=1.0).contains(&next) {
                    t = next;
                }
                t0 = t;
                t1 = t;
            }
            // Newton from the linear guess (only the cubic gets here with an open bracket);
            // 1e-12 in t is far below an f32 step of the position.
            for _ in 0..if t1 > t0 { 100 } else { 0 } {
                let (v, dv) = f(t);
                if v == 0.0 {
                    break;
                }
                if (v < 0.0) == a_in {
                    t0 = t;
                } else {
                    t1 = t;
                }
                let newton = t - v / dv;
                let next = if newton > t0 && newton < t1 {
                    newton
                } else {
                    0.5 * (t0 + t1)
                };
                if (next - t).abs() <= 1e-12 || t1 - t0 <= 1e-12 {
                    t = next;
                    break;
                }
                t = next;
            }
            t
        };
        let q = (base + lo).as_dvec3();
        let dd = corner_offset(d).as_dvec3();
        let mut p = self.world(q + dd * t);
        let pl = self.world(q);
        let pu = self.world(q + dd);
        for axis in 0..3 {
            if d >> axis & 1 == 1 {
                if p[axis] == pl[axis] {
                    p[axis] = next_toward(pl[axis], pu[axis]);
                } else if p[axis] == pu[axis] {
                    p[axis] = next_toward(pu[axis], pl[axis]);
                }
            }
        }
        (p, cap)
    }
}

/// Extracts the iso-surface of `lattice` (see [`crate::extract`]).
pub(super) fn extract<L: Lattice>(lattice: &L, iso: f32) -> Extraction {
    let spec = *lattice.spec();
    let ctx = Ctx {
        lattice,
        iso,
        n: spec.dims,
        origin: spec.origin.as_dvec3(),
        h: spec.voxel_size as f64,
        nb: (spec.dims + UVec3::ONE).map(|c| c.div_ceil(B)),
    };
    let nb = ctx.nb;
    let total = nb.x as usize * nb.y as usize * nb.z as usize;
    let blocks: Vec<BlockOut> = (0..total)
        .into_par_iter()
        .map_init(Cache::default, |cache, i| {
            let b = UVec3::new(
                (i % nb.x as usize) as u32,
                ((i / nb.x as usize) % nb.y as usize) as u32,
                (i / (nb.x as usize * nb.y as usize)) as u32,
            );
            ctx.block(b, cache)
        })
        .collect();
    let blocks_visited = (0..total)
        .filter(|&i| {
            let b = UVec3::new(
                (i % nb.x as usize) as u32,
                ((i / nb.x as usize) % nb.y as usize) as u32,
                (i / (nb.x as usize * nb.y as usize)) as u32,
            );
            lattice.block_may_cross(b)
        })
        .count();
    // Merge: every vertex gets its owner block's id for it. Ids run block by block, by key
    // within a block, so they depend on the grid alone, not on scheduling.
    // Both outputs are filled in place, block by block (their sizes are known).
    let first_id = prefix_sums(blocks.iter().map(|b| b.owned.len()));
    let mut positions = vec![Vec3::ZERO; first_id[blocks.len()]];
    let tri_start = prefix_sums(blocks.iter().map(|b| b.triangles.len()));
    let mut triangles = vec![[0u32; 3]; tri_start[blocks.len()]];
    let cap_vertices: usize = blocks
        .par_iter()
        .zip(split_at_starts(&mut positions, &first_id))
        .map(|(b, out)| {
            for (o, &li) in out.iter_mut().zip(&b.owned) {
                *o = b.positions[li as usize];
            }
            b.owned.iter().filter(|&&li| b.caps[li as usize]).count()
        })
        .sum();
    blocks
        .par_iter()
        .zip(split_at_starts(&mut triangles, &tri_start))
        .for_each(|(b, out)| {
            let ids: Vec<u32> = b
                .keys
                .iter()
                .zip(&b.owner)
                .map(|(&k, &o)| {
                    let owner = &blocks[o as usize];
                    let at = owner
                        .owned
                        .binary_search_by_key(&k, |&li| owner.keys[li as usize])
                        .expect("the owner block makes every vertex it owns");
                    (first_id[o as usize] + at) as u32
                })
                .collect();
            for (o, t) in out.iter_mut().zip(&b.triangles) {
                *o = t.map(|v| ids[v as usize]);
            }
        });
    repair_zero_area(&mut positions, &triangles);
    Extraction {
        positions,
        triangles,
        cap_vertices,
        blocks_visited,
    }
}

/// `0` and the running sums of `counts`: where each part starts, and the total last.
fn prefix_sums(counts: impl Iterator<Item = usize>) -> Vec<usize> {
    let mut out = vec![0];
    for c in counts {
        out.push(out[out.len() - 1] + c);
    }
    out
}

/// `rest` cut at `starts` (ascending, from 0): part `i` is `starts[i]..starts[i + 1]`.
fn split_at_starts<'a, T>(mut rest: &'a mut [T], starts: &[usize]) -> Vec<&'a mut [T]> {
    let mut parts = Vec::with_capacity(starts.len());
    for w in starts.windows(2) {
        let (part, tail) = std::mem::take(&mut rest).split_at_mut(w[1] - w[0]);
        parts.push(part);
        rest = tail;
    }
    parts
}

/// Exactly zero area in `f64` (the test [`crate::mesh::Topology`] counts).
fn zero_area(p: &[Vec3], t: &[u32; 3]) -> bool {
    let [a, b, c] = t.map(|v| p[v as usize].as_dvec3());
    (b - a).cross(c - a) == DVec3::ZERO
}

/// Where a sample sits exactly (or within rounding) on the iso value, the vertices of its
/// edges are all within an ulp of it, and three of them can be collinear: a triangle that is
/// degenerate in exact arithmetic too (the surface passes through the sample). Such triangles
/// (found by the exact test) get one of their vertices moved by one ulp on one axis, choosing
/// the first move (vertex, axis, direction, in that order) that gives every triangle around
/// that vertex non-zero area and keeps positions distinct. The vertex stays within ulps of the
/// zero set; the topology is untouched.
fn repair_zero_area(positions: &mut [Vec3], triangles: &[[u32; 3]]) {
    let bad: Vec<usize> = triangles
        .par_iter()
        .enumerate()
        .filter(|(_, t)| zero_area(positions, t))
        .map(|(i, _)| i)
        .collect();
    if bad.is_empty() {
        return;
    }
    let involved: std::collections::BTreeSet<u32> =
        bad.iter().flat_map(|&i| triangles[i]).collect();
    let mut around: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
    for (i, t) in triangles.iter().enumerate() {
        for v in t {
            if involved.contains(v) {
                around.entry(*v).or_default().push(i);
            }
        }
    }
    let mut taken: std::collections::HashSet<[u32; 3]> = positions
        .iter()
        .map(|p| p.to_array().map(|c| (c + 0.0).to_bits()))
        .collect();
    for &ti in &bad {
        if !zero_area(positions, &triangles[ti]) {
            continue;
        }
        'search: for &v in &triangles[ti] {
            let old = positions[v as usize];
            for axis in 0..3 {
                for toward in [f32::INFINITY, f32::NEG_INFINITY] {
                    let mut p = old;
                    p[axis] = next_toward(p[axis], toward);
                    let key = p.to_array().map(|c| (c + 0.0).to_bits());
                    if taken.contains(&key) {
                        continue;
                    }
                    positions[v as usize] = p;
                    if around[&v]
                        .iter()
                        .all(|&t| !zero_area(positions, &triangles[t]))
                    {
                        taken.insert(key);
                        break 'search;
                    }
                    positions[v as usize] = old;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_toward_steps_one_ulp() {
        assert_eq!(next_toward(1.0, 2.0), 1.0 + f32::EPSILON);
        assert!(next_toward(1.0, 0.0) < 1.0);
        assert!(next_toward(-1.0, 0.0) > -1.0);
        assert!(next_toward(0.0, -1.0) < 0.0);
        assert_eq!(next_toward(3.0, 3.0), 3.0);
    }

    #[test]
    fn kuhn_tets_tile_the_cube_with_nonzero_volume() {
        // Six tetrahedra of volume 1/6 each: |det| = 1 for every one.
        for t in TETS {
            let [a, b, c, d] = t.map(corner_offset);
            assert_eq!((b - a).dot((c - a).cross(d - a)).abs(), 1);
            // Kuhn edges join comparable corners only (lower is a subset of upper).
            for i in 0..4 {
                for j in i + 1..4 {
                    assert_eq!(t[i] & t[j], t[i]);
                }
            }
        }
    }
}
