//! Closest-point queries for packets of sixteen nearby points (a 2x4x2 block of grid samples):
//! one traversal of the [`MeshBvh`] serves all sixteen, and every bound and triangle test runs
//! on sixteen lanes at once (plain arrays that the compiler vectorises).
//!
//! For grid bakes this is the far-field workhorse: neighbouring samples open nearly the same
//! nodes, so sharing the traversal divides its cost by up to sixteen, and the branch-free
//! point-triangle distance suits SIMD where Ericson's region walk does not.
//!
//! The kernel is compiled three times and chosen at run time: AVX-512, AVX2, and the baseline
//! target (how much each gains over one scalar query per sample is in BENCHMARKS.md). Rust never fuses
//! multiply-adds on its own, so every build computes the same values. Min, max, clamp and the
//! lane reductions are written so that they compile to single vector instructions; the
//! library versions' NaN handling and ordered folds once took a third of the time.

// Lane loops index several arrays in step; iterator chains would hide that from the vectoriser.
#![allow(clippy::needless_range_loop)]

use glam::Vec3;
use rayon::prelude::*;

use super::bvh::{BOUND_SLACK, MeshBvh};

/// Lanes per packet.
pub const LANES: usize = 16;

/// `a.max(b)` as one `maxps`, where `f32::max` adds a NaN check and a masked move per lane
/// (measured: a quarter of the traversal's time at 128^3). With a NaN operand it returns `b`,
/// deterministically; the kernels' lane points are finite, so only overflowing products
/// (points ~1e19 away, which the callers redo on scaled coordinates) can make one.
#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// `a.min(b)` as one `minps` (see [`max`]).
#[inline(always)]
fn min(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// `x.clamp(0, 1)` without the NaN check (see [`max`]).
#[inline(always)]
fn unit(x: f32) -> f32 {
    min(max(x, 0.0), 1.0)
}

/// Lowers each lane's `best` to its distance to triangle `tri` (tree index `t`) where that is
/// smaller, recording `t` as the lane's closest. With `TIES` a tie goes to the lower tree
/// index, so the closest triangle does not depend on the order the tree is walked in (seeds,
/// box shapes); without, the first found keeps it (2% to 3% faster distance passes).
#[inline(always)]
fn take_closer<const TIES: bool>(
    tri: &PackedTri,
    p: &PointPacket,
    t: u32,
    best: &mut [f32; LANES],
    closest: &mut [u32; LANES],
) {
    let d = tri.distance_squared(p);
    for l in 0..LANES {
        // Non-short-circuit, so that it stays one vector compare-and-select.
        let take = (d[l] < best[l]) | (TIES & (d[l] == best[l]) & (t < closest[l]));
        best[l] = if take { d[l] } else { best[l] };
        closest[l] = if take { t } else { closest[l] };
    }
}

/// Which instruction set the packet kernels run with on this machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdLevel {
    /// AVX-512 F/VL/BW/DQ.
    Avx512,
    /// AVX2 and FMA.
    Avx2,
    /// The compile target's baseline (SSE2 on x86_64).
    Baseline,
}

/// The best instruction set the running CPU supports (detected once, then cached by std).
#[must_use]
pub fn simd_level() -> SimdLevel {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512dq")
        {
            return SimdLevel::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return SimdLevel::Avx2;
        }
    }
    SimdLevel::Baseline
}

/// Eight query points, structure-of-arrays.
#[derive(Clone, Copy, Debug, Default)]
pub struct PointPacket {
    /// x of each lane.
    pub x: [f32; LANES],
    /// y of each lane.
    pub y: [f32; LANES],
    /// z of each lane.
    pub z: [f32; LANES],
}

impl PointPacket {
    /// A packet from eight points.
    #[must_use]
    pub fn from_points(p: &[Vec3; LANES]) -> Self {
        PointPacket {
            x: p.map(|v| v.x),
            y: p.map(|v| v.y),
            z: p.map(|v| v.z),
        }
    }
}

/// Per-lane result of a packet query: squared distance and the tree-order triangle (u32::MAX
/// where nothing was closer than the lane's bound).
#[derive(Clone, Copy, Debug)]
pub struct PacketClosest {
    /// Squared distance of each lane.
    pub distance_squared: [f32; LANES],
    /// Triangle of each lane, in tree order (see [`MeshBvh::tri_ids`]).
    pub tree_triangle: [u32; LANES],
}

/// Triangle data laid out for the branch-free distance test.
#[derive(Clone, Copy, Debug)]
pub struct PackedTri {
    a: Vec3,
    ab: Vec3,
    ac: Vec3,
    // Normal (ab x ac) and 1/|n|^2; `face` false for degenerate triangles.
    n: Vec3,
    inv_nn: f32,
    // In-plane inward edge normals n x edge.
    m_ab: Vec3,
    m_bc: Vec3,
    m_ca: Vec3,
    // 1/|edge|^2 (0 for zero-length edges, which then reduce to their start point).
    inv_ab: f32,
    inv_bc: f32,
    inv_ca: f32,
    face: bool,
}

impl PackedTri {
    /// Precomputes the test data of triangle `(a, b, c)`.
    #[must_use]
    pub fn new(a: Vec3, b: Vec3, c: Vec3) -> Self {
        let ab = b - a;
        let ac = c - a;
        let bc = c - b;
        let ca = a - c;
        let n = ab.cross(ac);
        let nn = n.length_squared();
        let scale = ab.length_squared().max(ac.length_squared());
        let face = nn > 1e-12 * scale * scale;
        let inv = |l: f32| if l > 0.0 { 1.0 / l } else { 0.0 };
        PackedTri {
            a,
            ab,
            ac,
            n,
            inv_nn: if face { 1.0 / nn } else { 0.0 },
            m_ab: n.cross(ab),
            m_bc: n.cross(bc),
            m_ca: n.cross(ca),
            inv_ab: inv(ab.length_squared()),
            inv_bc: inv(bc.length_squared()),
            inv_ca: inv(ca.length_squared()),
            face,
        }
    }

    /// Squared distance from each lane's point to the triangle (branch-free per lane: the face
    /// distance where the projection falls inside, else the nearest of the three edges).
    #[must_use]
    #[inline(always)]
    pub fn distance_squared(&self, p: &PointPacket) -> [f32; LANES] {
        let mut out = [0.0f32; LANES];
        let (a, ab, ac) = (self.a, self.ab, self.ac);
        let bc = ac - ab;
        for l in 0..LANES {
            let apx = p.x[l] - a.x;
            let apy = p.y[l] - a.y;
            let apz = p.z[l] - a.z;
            // Edge a-b.
            let t = unit((apx * ab.x + apy * ab.y + apz * ab.z) * self.inv_ab);
            let (ex, ey, ez) = (apx - t * ab.x, apy - t * ab.y, apz - t * ab.z);
            let d_ab = ex * ex + ey * ey + ez * ez;
            // Edge c-a (from c): cp = ap - ac.
            let (cpx, cpy, cpz) = (apx - ac.x, apy - ac.y, apz - ac.z);
            let t = unit(-(cpx * ac.x + cpy * ac.y + cpz * ac.z) * self.inv_ca);
            let (ex, ey, ez) = (cpx + t * ac.x, cpy + t * ac.y, cpz + t * ac.z);
            let d_ca = ex * ex + ey * ey + ez * ez;
            // Edge b-c (from b): bp = ap - ab.
            let (bpx, bpy, bpz) = (apx - ab.x, apy - ab.y, apz - ab.z);
            let t = unit((bpx * bc.x + bpy * bc.y + bpz * bc.z) * self.inv_bc);
            let (ex, ey, ez) = (bpx - t * bc.x, bpy - t * bc.y, bpz - t * bc.z);
            let d_bc = ex * ex + ey * ey + ez * ez;
            let edges = min(min(d_ab, d_bc), d_ca);
            // Face: inside all three edge half-planes.
            let s_ab = apx * self.m_ab.x + apy * self.m_ab.y + apz * self.m_ab.z;
            let s_bc = bpx * self.m_bc.x + bpy * self.m_bc.y + bpz * self.m_bc.z;
            let s_ca = cpx * self.m_ca.x + cpy * self.m_ca.y + cpz * self.m_ca.z;
            let h = apx * self.n.x + apy * self.n.y + apz * self.n.z;
            let face = h * h * self.inv_nn;
            // Bitwise `&`, not `&&`: short-circuits would stop the loop from vectorising.
            let inside = (s_ab >= 0.0) & (s_bc >= 0.0) & (s_ca >= 0.0) & self.face;
            out[l] = if inside { face } else { edges };
        }
        out
    }
}

/// Reusable stack for packet traversals.
#[derive(Default, Debug)]
pub struct PacketScratch {
    stack: Vec<(u32, [f32; LANES])>,
}

impl MeshBvh {
    /// Packed copies of the tree-order triangles for [`MeshBvh::closest_packet`].
    #[must_use]
    pub fn packed_triangles(&self) -> Vec<PackedTri> {
        self.tris
            .par_iter()
            .map(|&[a, b, c]| PackedTri::new(a, b, c))
            .collect()
    }

    /// Each lane's lower bound of its squared distance to node `n`'s triangles: the node's
    /// oriented box alone (exact extents, inflated against rounding; where a job keeps the
    /// boxes axis-aligned it is the axis-aligned box). The larger of both boxes, as the scalar
    /// query takes, cost a third more per node than it saved in pruning: without it the
    /// distance passes at 128^3 were 7% to 14% faster on an AVX2 machine, the engine's even.
    #[inline(always)]
    fn node_lb8(&self, n: usize, p: &PointPacket) -> [f32; LANES] {
        let obb = &self.obbs[n];
        let mut out = [0.0f32; LANES];
        for l in 0..LANES {
            let qx = p.x[l] - obb.center.x;
            let qy = p.y[l] - obb.center.y;
            let qz = p.z[l] - obb.center.z;
            let mut o = 0.0;
            for a in 0..3 {
                let ax = obb.axes[a];
                let s = max((qx * ax.x + qy * ax.y + qz * ax.z).abs() - obb.half[a], 0.0);
                o += s * s;
            }
            out[l] = o * BOUND_SLACK;
        }
        out
    }

    /// The nodes where a search for the closest triangle of any point of the box `lo..=hi` may
    /// start, into `out`, given `u2`, the square of a distance that no point of the box is
    /// farther than from the mesh (e.g. the largest distance from the box's corners to one
    /// triangle: distance to a triangle is convex, so the corners bound it over the box). The
    /// tree is opened level by level from the root while the nodes left number at most `max`;
    /// a node is left out when its box is farther than `sqrt(u2)` from the box (by the
    /// shrunk bound every traversal uses), so none of its triangles can be closest, or tie,
    /// for any point of the box. The nodes left hold every other triangle.
    ///
    /// A packet of neighbouring samples then skips the top of the tree, which every packet
    /// of the box would otherwise open again: at 512³, armadillo's band computes 37% fewer
    /// node bounds per packet.
    pub fn frontier(&self, lo: Vec3, hi: Vec3, u2: f32, max: usize, out: &mut Vec<u32>) {
        let lb = |n: u32| {
            let node = &self.nodes[n as usize];
            (node.min - hi)
                .max(lo - node.max)
                .max(Vec3::ZERO)
                .length_squared()
                * BOUND_SLACK
        };
        out.clear();
        out.push(0);
        let mut next = Vec::with_capacity(2 * max + 2);
        loop {
            next.clear();
            let mut inner = false;
            for &n in out.iter() {
                let node = &self.nodes[n as usize];
                if node.is_leaf() {
                    next.push(n);
                    continue;
                }
                inner = true;
                for c in [n + 1, node.right] {
                    if lb(c) <= u2 {
                        next.push(c);
                    }
                }
            }
            if !inner || next.len() > max {
                return;
            }
            std::mem::swap(out, &mut next);
        }
    }

    /// Closest triangles for sixteen points at once. `seeds` are tree-order triangles tested
    /// first (e.g. the previous packet's answers): they only tighten the search's initial bound,
    /// so the result is the minimum over all triangles whatever they are. Lanes farther than
    /// f32 can square (about 1.8e19) report infinity and `u32::MAX`. `packed` must come from
    /// [`MeshBvh::packed_triangles`]. Among triangles at the same distance the lowest tree
    /// index is reported (as [`MeshBvh::closest_point`] does), so the closest triangle does not
    /// depend on the seeds or the shape of the tree's boxes either.
    #[must_use]
    pub fn closest_packet(
        &self,
        packed: &[PackedTri],
        p: &PointPacket,
        seeds: &[u32],
        scratch: &mut PacketScratch,
    ) -> PacketClosest {
        self.closest_packet_dispatch::<true>(packed, p, seeds, &[], f32::INFINITY, scratch)
    }

    /// [`MeshBvh::closest_packet`] where a tie may go to any of the tied triangles (the first
    /// found): the same distances, 2% to 3% faster; for grid bakes, whose values are the
    /// distances. The search starts from `roots` where it is not empty: nodes that together
    /// hold every triangle that can be closest for any of the points, such as a
    /// [`MeshBvh::frontier`] of a box around them (from the root of the tree otherwise).
    /// Only triangles with squared distance below `limit2` are taken (`f32::INFINITY`: all):
    /// a lane with none keeps `limit2` and `u32::MAX`.
    #[must_use]
    pub fn closest_packet_any_tie(
        &self,
        packed: &[PackedTri],
        p: &PointPacket,
        seeds: &[u32],
        roots: &[u32],
        limit2: f32,
        scratch: &mut PacketScratch,
    ) -> PacketClosest {
        self.closest_packet_dispatch::<false>(packed, p, seeds, roots, limit2, scratch)
    }

    fn closest_packet_dispatch<const TIES: bool>(
        &self,
        packed: &[PackedTri],
        p: &PointPacket,
        seeds: &[u32],
        roots: &[u32],
        limit2: f32,
        scratch: &mut PacketScratch,
    ) -> PacketClosest {
        #[cfg(target_arch = "x86_64")]
        match simd_level() {
            // SAFETY: `simd_level` checked that the CPU supports the enabled features.
            SimdLevel::Avx512 => {
                return unsafe {
                    self.closest_packet_avx512::<TIES>(packed, p, seeds, roots, limit2, scratch)
                };
            }
            // SAFETY: as above.
            SimdLevel::Avx2 => {
                return unsafe {
                    self.closest_packet_avx2::<TIES>(packed, p, seeds, roots, limit2, scratch)
                };
            }
            SimdLevel::Baseline => {}
        }
        self.closest_packet_impl::<TIES>(packed, p, seeds, roots, limit2, scratch)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma")]
    fn closest_packet_avx512<const TIES: bool>(
        &self,
        packed: &[PackedTri],
        p: &PointPacket,
        seeds: &[u32],
        roots: &[u32],
        limit2: f32,
        scratch: &mut PacketScratch,
    ) -> PacketClosest {
        self.closest_packet_impl::<TIES>(packed, p, seeds, roots, limit2, scratch)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn closest_packet_avx2<const TIES: bool>(
        &self,
        packed: &[PackedTri],
        p: &PointPacket,
        seeds: &[u32],
        roots: &[u32],
        limit2: f32,
        scratch: &mut PacketScratch,
    ) -> PacketClosest {
        self.closest_packet_impl::<TIES>(packed, p, seeds, roots, limit2, scratch)
    }

    #[inline(always)]
    fn closest_packet_impl<const TIES: bool>(
        &self,
        packed: &[PackedTri],
        p: &PointPacket,
        seeds: &[u32],
        roots: &[u32],
        limit2: f32,
        scratch: &mut PacketScratch,
    ) -> PacketClosest {
        let mut best = [limit2; LANES];
        let mut tri = [u32::MAX; LANES];
        for &t in seeds {
            take_closer::<TIES>(&packed[t as usize], p, t, &mut best, &mut tri);
        }
        let stack = &mut scratch.stack;
        stack.clear();
        // Both reductions are written branch-free and pairwise, so that they compile to one
        // vector compare and a short shuffle tree; the short-circuiting `any` and an ordered
        // fold were a sixth of the traversal's time.
        let any_below = |lb: &[f32; LANES], best: &[f32; LANES]| {
            let mut m = 0u32;
            for l in 0..LANES {
                m |= u32::from(lb[l] < best[l]) << l;
            }
            m != 0
        };
        if roots.is_empty() {
            let root = self.node_lb8(0, p);
            if any_below(&root, &best) {
                stack.push((0, root));
            }
        }
        // In reverse, so that they are taken in their order.
        for &n in roots.iter().rev() {
            let lb = self.node_lb8(n as usize, p);
            if any_below(&lb, &best) {
                stack.push((n, lb));
            }
        }
        while let Some((n, lb)) = stack.pop() {
            if !any_below(&lb, &best) {
                continue;
            }
            let node = self.nodes[n as usize];
            if node.is_leaf() {
                for t in node.start..node.end {
                    take_closer::<TIES>(&packed[t as usize], p, t, &mut best, &mut tri);
                }
            } else {
                let (l, r) = (n + 1, node.right);
                let dl = self.node_lb8(l as usize, p);
                let dr = self.node_lb8(r as usize, p);
                let score = |d: &[f32; LANES]| {
                    let mut m = *d;
                    let mut w = LANES / 2;
                    while w > 0 {
                        for i in 0..w {
                            m[i] = min(m[i], m[i + w]);
                        }
                        w /= 2;
                    }
                    m[0]
                };
                let (near, dn, far, df) = if score(&dl) <= score(&dr) {
                    (l, dl, r, dr)
                } else {
                    (r, dr, l, dl)
                };
                if any_below(&df, &best) {
                    stack.push((far, df));
                }
                if any_below(&dn, &best) {
                    stack.push((near, dn));
                }
            }
        }
        PacketClosest {
            distance_squared: best,
            tree_triangle: tri,
        }
    }
}

/// Tree-order triangles with their axis-aligned boxes, structure-of-arrays and padded to a
/// multiple of [`LANES`] with empty boxes, for [`MeshBvh::closest_among`].
#[derive(Clone, Debug, Default)]
pub struct Candidates {
    t: Vec<u32>,
    min: [Vec<f32>; 3],
    max: [Vec<f32>; 3],
}

impl Candidates {
    fn clear(&mut self) {
        self.t.clear();
        for a in 0..3 {
            self.min[a].clear();
            self.max[a].clear();
        }
    }

    fn push(&mut self, t: u32, min: Vec3, max: Vec3) {
        self.t.push(t);
        for a in 0..3 {
            self.min[a].push(min[a]);
            self.max[a].push(max[a]);
        }
    }

    /// Pads to a whole number of lanes with boxes no bound can reach.
    fn pad(&mut self) {
        while !self.t.len().is_multiple_of(LANES) {
            self.push(u32::MAX, Vec3::INFINITY, Vec3::NEG_INFINITY);
        }
    }

    /// Number of candidates, padding included.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The candidates' tree-order indices, padding left out.
    pub fn triangles(&self) -> impl Iterator<Item = u32> + '_ {
        self.t.iter().copied().filter(|&t| t != u32::MAX)
    }

    /// Calls `f` with each candidate (tree order, in order) whose box meets the box `lo..=hi`:
    /// none of its minima above `hi` and none of its maxima below `lo` (touching counts).
    /// Sixteen boxes to a vector test; padding never meets anything.
    pub fn meeting(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32)) {
        for base in (0..self.t.len()).step_by(LANES) {
            // How far apart along the worst axis: positive exactly when some minimum is above
            // `hi` or some maximum below `lo` (a difference of floats is 0 only when they are
            // equal, and padding's infinities give +inf), in a form that vectorises.
            let mut gap = [f32::NEG_INFINITY; LANES];
            for a in 0..3 {
                let (cmin, cmax) = (
                    &self.min[a][base..base + LANES],
                    &self.max[a][base..base + LANES],
                );
                for l in 0..LANES {
                    gap[l] = max(gap[l], max(cmin[l] - hi[a], lo[a] - cmax[l]));
                }
            }
            let mut meet = 0u32;
            for (l, &g) in gap.iter().enumerate() {
                meet |= u32::from(g <= 0.0) << l;
            }
            while meet != 0 {
                f(self.t[base + meet.trailing_zeros() as usize]);
                meet &= meet - 1;
            }
        }
    }
}

/// A candidate is skipped for a packet only when its box lies this much (squared, relative)
/// beyond the limit: far more than the rounding of either the box distance or the kernel's.
const CULL_SLACK: f32 = 0.99;

impl MeshBvh {
    /// Tree-order triangles whose boxes come within `sqrt(u2)` of the box `lo..=hi` (by the
    /// shrunk bound every traversal uses), with their boxes, into `out`: every triangle
    /// that is closer than `sqrt(u2)` to some point of the box, and a few more.
    pub fn candidates_near_box(
        &self,
        lo: Vec3,
        hi: Vec3,
        u2: f32,
        out: &mut Candidates,
        stack: &mut Vec<u32>,
    ) {
        let lb = |min: Vec3, max: Vec3| {
            (min - hi).max(lo - max).max(Vec3::ZERO).length_squared() * BOUND_SLACK
        };
        out.clear();
        stack.clear();
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if lb(node.min, node.max) > u2 {
                continue;
            }
            if node.is_leaf() {
                for t in node.start..node.end {
                    let [a, b, c] = self.tris[t as usize];
                    let (min, max) = (a.min(b).min(c), a.max(b).max(c));
                    if lb(min, max) <= u2 {
                        out.push(t, min, max);
                    }
                }
            } else {
                stack.push(node.right);
                stack.push(n + 1);
            }
        }
        out.pad();
    }

    /// The closest of `cands` (from [`MeshBvh::candidates_near_box`] for a box holding the
    /// packet's points) closer than `sqrt(limit2)` for each lane, as
    /// [`MeshBvh::closest_packet_any_tie`] with `limit2` finds it: the same distances, by the
    /// same lane kernel, without a tree walk. A candidate whose box is farther than the limit
    /// from the packet's own box is skipped (sixteen candidates to a vector test).
    #[must_use]
    pub fn closest_among(
        &self,
        packed: &[PackedTri],
        p: &PointPacket,
        cands: &Candidates,
        limit2: f32,
    ) -> PacketClosest {
        #[cfg(target_arch = "x86_64")]
        match simd_level() {
            // SAFETY: `simd_level` checked that the CPU supports the enabled features.
            SimdLevel::Avx512 => return unsafe { closest_among_avx512(packed, p, cands, limit2) },
            // SAFETY: as above.
            SimdLevel::Avx2 => return unsafe { closest_among_avx2(packed, p, cands, limit2) },
            SimdLevel::Baseline => {}
        }
        closest_among_impl(packed, p, cands, limit2)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma")]
fn closest_among_avx512(
    packed: &[PackedTri],
    p: &PointPacket,
    cands: &Candidates,
    limit2: f32,
) -> PacketClosest {
    closest_among_impl(packed, p, cands, limit2)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn closest_among_avx2(
    packed: &[PackedTri],
    p: &PointPacket,
    cands: &Candidates,
    limit2: f32,
) -> PacketClosest {
    closest_among_impl(packed, p, cands, limit2)
}

#[inline(always)]
fn closest_among_impl(
    packed: &[PackedTri],
    p: &PointPacket,
    cands: &Candidates,
    limit2: f32,
) -> PacketClosest {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for l in 0..LANES {
        for (a, c) in [p.x[l], p.y[l], p.z[l]].into_iter().enumerate() {
            lo[a] = min(lo[a], c);
            hi[a] = max(hi[a], c);
        }
    }
    let mut best = [limit2; LANES];
    let mut tri = [u32::MAX; LANES];
    for base in (0..cands.t.len()).step_by(LANES) {
        let mut lb = [0.0f32; LANES];
        for a in 0..3 {
            let (cmin, cmax) = (
                &cands.min[a][base..base + LANES],
                &cands.max[a][base..base + LANES],
            );
            for l in 0..LANES {
                let g = max(max(cmin[l] - hi[a], lo[a] - cmax[l]), 0.0);
                lb[l] += g * g;
            }
        }
        let mut near = 0u32;
        for l in 0..LANES {
            near |= u32::from(lb[l] * CULL_SLACK < limit2) << l;
        }
        while near != 0 {
            let t = cands.t[base + near.trailing_zeros() as usize];
            near &= near - 1;
            take_closer::<false>(&packed[t as usize], p, t, &mut best, &mut tri);
        }
    }
    PacketClosest {
        distance_squared: best,
        tree_triangle: tri,
    }
}
