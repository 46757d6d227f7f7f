//! The bounding volume hierarchy every mesh query runs on.
//!
//! The tree *topology* comes from `obvhs` (PLOC build); sdfbake re-lays it out in depth-first
//! order, so that every subtree covers one contiguous range of triangles (which makes per-node
//! aggregates such as the fast-winding-number moments cheap to compute) and adds a tight
//! oriented box per node. For closest-point queries far from the surface the axis-aligned boxes
//! of curved patches reach much closer to the query than the triangles do; the oriented box of
//! the same triangles (axes from their covariance) does not, so far queries visit far fewer
//! nodes. A scalar query's node bound is the larger of the two box distances; the 16-lane
//! packets use the oriented box alone (see `packet.rs`).

use glam::{DMat3, DVec3, Vec3};
use rayon::prelude::*;

use super::ray_triangle::RayShear;
use crate::mesh::TriMesh;

/// Sentinel in [`Node::right`] for leaves.
pub(crate) const LEAF: u32 = u32::MAX;

/// One node in depth-first order. An inner node's left child is the next node; its right child
/// is `right`. Every node covers triangles `start..end` of [`MeshBvh::tris`].
#[derive(Clone, Copy, Debug)]
pub struct Node {
    /// Axis-aligned box of the node's triangles.
    pub min: Vec3,
    /// Axis-aligned box of the node's triangles.
    pub max: Vec3,
    /// Right child, or `LEAF`.
    pub right: u32,
    /// First triangle (in tree order).
    pub start: u32,
    /// One past the last triangle (in tree order).
    pub end: u32,
}

impl Node {
    /// True for leaves.
    #[must_use]
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.right == LEAF
    }
}

/// An oriented box: `center + sum(axis[i] * s_i)` with `|s_i| <= half[i]`.
#[derive(Clone, Copy, Debug)]
pub struct Obb {
    /// Centre.
    pub center: Vec3,
    /// Orthonormal axes.
    pub axes: [Vec3; 3],
    /// Half extents along the axes (slightly inflated so rounding never makes the bound exceed
    /// the true distance).
    pub half: Vec3,
}

impl Obb {
    /// A node's axis-aligned box as an oriented one (inflated as [`fit_obb`] inflates).
    fn of_node(node: &Node) -> Obb {
        Obb {
            center: (node.min + node.max) * 0.5,
            axes: [Vec3::X, Vec3::Y, Vec3::Z],
            half: (node.max - node.min) * 0.5 + Vec3::splat(box_scale(node) * OBB_SLACK as f32),
        }
    }

    /// Squared distance from `p` to the box (0 inside).
    #[must_use]
    #[inline]
    pub fn distance_squared(&self, p: Vec3) -> f32 {
        let d = p - self.center;
        let local = Vec3::new(
            d.dot(self.axes[0]),
            d.dot(self.axes[1]),
            d.dot(self.axes[2]),
        );
        (local.abs() - self.half).max(Vec3::ZERO).length_squared()
    }
}

/// A mesh's BVH with triangles stored in tree order.
#[derive(Clone, Debug)]
pub struct MeshBvh {
    /// Nodes in depth-first order; `nodes[0]` is the root.
    pub nodes: Vec<Node>,
    /// Oriented box of every node (same index as `nodes`).
    pub obbs: Vec<Obb>,
    /// Triangle corners in tree order.
    pub tris: Vec<[Vec3; 3]>,
    /// Original triangle index of every tree-order triangle.
    pub tri_ids: Vec<u32>,
}

/// Factor applied to every node bound. The bound and a triangle's distance are computed by
/// different f32 formulas, so a triangle can come out a few ulps closer than its node's bound;
/// shrinking bounds by 2^-16 (far more than that rounding) means a node is only pruned when none
/// of its triangles can beat or tie the best distance as computed. Every query then returns the
/// minimum over *all* triangles of the same per-triangle formula, whatever the traversal order,
/// seeding or packet grouping: the bit-identical results the bakes promise rest on this.
pub const BOUND_SLACK: f32 = 1.0 - 1.0 / 65536.0;

/// Squared distance from `p` to the box `[min, max]`.
#[must_use]
#[inline]
pub fn aabb_distance_squared(p: Vec3, min: Vec3, max: Vec3) -> f32 {
    (min - p).max(p - max).max(Vec3::ZERO).length_squared()
}

impl MeshBvh {
    /// Builds the tree (obvhs `fast_build` preset with up to 4 triangles per leaf, no spatial
    /// splits: splits would put a triangle in several leaves, which per-node aggregates such as
    /// winding-number moments must not see).
    #[must_use]
    pub fn build(mesh: &TriMesh) -> MeshBvh {
        MeshBvh::over_corners(&mesh.triangle_corners())
    }

    /// [`MeshBvh::build`] from the mesh's triangle corners, in the mesh's order.
    pub(crate) fn over_corners(corners: &[[Vec3; 3]]) -> MeshBvh {
        MeshBvh::from_tree(tree_over(corners), corners, true)
    }

    /// The BVH over `corners` with the tree [`tree_over`] made of them, or of the same
    /// triangles in another orientation (the tree depends only on their boxes). Without
    /// `oriented`, every node's oriented box is its axis-aligned one: the same results (every
    /// query is the minimum over all triangles), more nodes opened per query, none of the
    /// fitting (each node projects all its corners: on 2CylinderEngine.glb's 121k triangles
    /// about 45 ms of a one-shot query's preparation, against 20 ms more in its 50k queries).
    pub(crate) fn from_tree(
        (nodes, order): (Vec<Node>, Vec<u32>),
        corners: &[[Vec3; 3]],
        oriented: bool,
    ) -> MeshBvh {
        let tri_corners: Vec<[Vec3; 3]> = order.iter().map(|&t| corners[t as usize]).collect();
        let obbs = if oriented {
            fit_obbs(&nodes, &tri_corners)
        } else {
            nodes.par_iter().map(Obb::of_node).collect()
        };
        MeshBvh {
            nodes,
            obbs,
            tris: tri_corners,
            tri_ids: order,
        }
    }

    /// Lower bound on the squared distance from `p` to any triangle of node `n`.
    #[must_use]
    #[inline]
    pub fn node_distance_squared(&self, n: usize, p: Vec3) -> f32 {
        let node = &self.nodes[n];
        aabb_distance_squared(p, node.min, node.max).max(self.obbs[n].distance_squared(p))
            * BOUND_SLACK
    }

    /// Checks the structural invariants; tests call it after every build. Returns a description
    /// of the first violation.
    pub fn validate(&self, mesh: &TriMesh) -> Result<(), String> {
        if self.tris.len() != mesh.num_triangles() {
            return Err(format!(
                "{} triangles in tree, mesh has {}",
                self.tris.len(),
                mesh.num_triangles()
            ));
        }
        let mut seen = vec![false; mesh.num_triangles()];
        for &t in &self.tri_ids {
            if std::mem::replace(&mut seen[t as usize], true) {
                return Err(format!("triangle {t} appears twice"));
            }
        }
        for (i, n) in self.nodes.iter().enumerate() {
            if n.start >= n.end {
                return Err(format!("node {i} covers no triangles"));
            }
            for t in n.start..n.end {
                for &v in &self.tris[t as usize] {
                    if !(v.cmpge(n.min).all() && v.cmple(n.max).all()) {
                        return Err(format!("node {i}: triangle {t} outside its box"));
                    }
                    if self.obbs[i].distance_squared(v) > 0.0 {
                        return Err(format!("node {i}: triangle {t} outside its oriented box"));
                    }
                }
            }
            if !n.is_leaf() {
                let (l, r) = (&self.nodes[i + 1], &self.nodes[n.right as usize]);
                if l.start != n.start || l.end != r.start || r.end != n.end {
                    return Err(format!("node {i}: children do not partition its range"));
                }
            }
        }
        Ok(())
    }
}

/// The tree topology over `tris` (obvhs `fast_build` preset with up to 4 triangles per leaf,
/// no spatial splits) laid out depth first: the nodes, and the triangle indices in tree order.
pub(crate) fn tree_over(corners: &[[Vec3; 3]]) -> (Vec<Node>, Vec<u32>) {
    let tris: Vec<obvhs::triangle::Triangle> = corners
        .iter()
        .map(|&[a, b, c]| obvhs::triangle::Triangle {
            v0: a.into(),
            v1: b.into(),
            v2: c.into(),
        })
        .collect();
    let mut params = obvhs::BvhBuildParams::fast_build();
    params.max_prims_per_leaf = 4;
    params.pre_split = false;
    let mut t = std::time::Duration::ZERO;
    let bvh2 = obvhs::bvh2::builder::build_bvh2_from_tris(&tris, params, &mut t);

    // Depth-first relayout with an explicit stack: degenerate inputs can make trees
    // hundreds of levels deep.
    let mut nodes: Vec<Node> = Vec::with_capacity(bvh2.nodes.len());
    let mut order: Vec<u32> = Vec::with_capacity(corners.len());
    // (obvhs node, parent slot to patch with our index as right child, or none)
    enum Step {
        Enter(usize, Option<usize>),
        Close(usize),
    }
    let mut stack = vec![Step::Enter(0, None)];
    while let Some(step) = stack.pop() {
        match step {
            Step::Enter(src, patch) => {
                let n = &bvh2.nodes[src];
                let me = nodes.len();
                if let Some(parent) = patch {
                    nodes[parent].right = me as u32;
                }
                nodes.push(Node {
                    min: n.aabb.min.into(),
                    max: n.aabb.max.into(),
                    right: LEAF,
                    start: order.len() as u32,
                    end: 0,
                });
                if n.prim_count > 0 {
                    let f = n.first_index as usize;
                    order.extend_from_slice(&bvh2.primitive_indices[f..f + n.prim_count as usize]);
                    nodes[me].end = order.len() as u32;
                } else {
                    let l = n.first_index as usize;
                    // Mark inner (patched to the real index when the right child is entered).
                    nodes[me].right = 0;
                    stack.push(Step::Close(me));
                    stack.push(Step::Enter(l + 1, Some(me)));
                    stack.push(Step::Enter(l, None));
                }
            }
            Step::Close(me) => nodes[me].end = order.len() as u32,
        }
    }

    (nodes, order)
}

/// A node's corners as a count, a sum and a sum of outer products about the centre of the
/// node's box, in f64: what a parent adds up, so that every node's covariance costs one pass
/// over the leaves instead of two over each node's corners.
#[derive(Clone, Copy, Debug, Default)]
struct CornerSums {
    reference: DVec3,
    n: f64,
    s1: DVec3,
    s2: [[f64; 3]; 3],
}

impl CornerSums {
    fn reference(node: &Node) -> DVec3 {
        (node.min.as_dvec3() + node.max.as_dvec3()) * 0.5
    }

    /// The sums of `tris` (a leaf's triangles).
    fn of(tris: &[[Vec3; 3]], node: &Node) -> CornerSums {
        let reference = CornerSums::reference(node);
        let mut s = CornerSums {
            reference,
            ..CornerSums::default()
        };
        for t in tris {
            for v in t {
                s.add(v.as_dvec3() - reference);
            }
        }
        s
    }

    /// Adds a corner at `d` (from the reference) to the sums.
    fn add(&mut self, d: DVec3) {
        self.n += 1.0;
        self.s1 += d;
        for (r, row) in self.s2.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                *x += d[r] * d[c];
            }
        }
    }

    /// The sums of an inner node from its children's: each child's sums moved to the parent's
    /// reference (`d = r_child - r_parent`: `S1 += n d`, `S2 += d S1^T + S1 d^T + n d d^T`).
    fn merge(node: &Node, a: &CornerSums, b: &CornerSums) -> CornerSums {
        let reference = CornerSums::reference(node);
        let mut s = CornerSums {
            reference,
            ..CornerSums::default()
        };
        for k in [a, b] {
            let d = k.reference - reference;
            s.n += k.n;
            s.s1 += k.s1 + k.n * d;
            for r in 0..3 {
                for c in 0..3 {
                    s.s2[r][c] += k.s2[r][c] + d[r] * k.s1[c] + k.s1[r] * d[c] + k.n * d[r] * d[c];
                }
            }
        }
        s
    }

    /// The corners' mean and scatter matrix (`sum (v - mean)(v - mean)^T`).
    fn mean_and_scatter(&self) -> (DVec3, [[f64; 3]; 3]) {
        let m = self.s1 / self.n;
        let mut cov = self.s2;
        for (r, row) in cov.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                *x -= self.s1[r] * m[c];
            }
        }
        (self.reference + m, cov)
    }
}

/// The fitted oriented box of every node ([`fit_obb`]) over `tris` in tree order.
fn fit_obbs(nodes: &[Node], tris: &[[Vec3; 3]]) -> Vec<Obb> {
    // Corner sums of the leaves directly, in parallel; of inner nodes from their children,
    // children first (depth-first order puts them after their parent).
    let mut sums: Vec<CornerSums> = nodes
        .par_iter()
        .map(|n| {
            if n.is_leaf() {
                CornerSums::of(&tris[n.start as usize..n.end as usize], n)
            } else {
                CornerSums::default()
            }
        })
        .collect();
    for i in (0..nodes.len()).rev() {
        let n = &nodes[i];
        if !n.is_leaf() {
            sums[i] = CornerSums::merge(n, &sums[i + 1], &sums[n.right as usize]);
        }
    }
    nodes
        .par_iter()
        .zip(sums.par_iter())
        .map(|(n, s)| fit_obb(&tris[n.start as usize..n.end as usize], n, s))
        .collect()
}

/// A node's size and distance from the origin, whichever is larger: what the rounding of its
/// corners' projections scales with.
fn box_scale(node: &Node) -> f32 {
    (node.max - node.min)
        .max_element()
        .max(node.max.abs().max(node.min.abs()).max_element())
}

/// Oriented boxes are inflated by this times [`box_scale`], a little more than f32 rounding of
/// the projections, so the bound stays a bound.
const OBB_SLACK: f64 = 4e-7;

/// Oriented box of a set of triangles: axes are the eigenvectors of the covariance of their
/// corners (Jacobi rotations, f64; the covariance from [`CornerSums`]), extents the exact
/// projections of the corners.
fn fit_obb(tris: &[[Vec3; 3]], node: &Node, sums: &CornerSums) -> Obb {
    let (mean, cov) = sums.mean_and_scatter();
    let axes = if tris.len() <= SURFACE_FRAME {
        surface_frame(tris, &cov).unwrap_or_else(|| symmetric_eigenvectors(cov))
    } else {
        symmetric_eigenvectors(cov)
    };
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for t in tris {
        for v in t {
            let d = v.as_dvec3() - mean;
            let l = DVec3::new(d.dot(axes.x_axis), d.dot(axes.y_axis), d.dot(axes.z_axis));
            lo = lo.min(l);
            hi = hi.max(l);
        }
    }
    let mid = (lo + hi) * 0.5;
    let center = mean + axes.x_axis * mid.x + axes.y_axis * mid.y + axes.z_axis * mid.z;
    let half = (hi - lo) * 0.5;
    let half = half + DVec3::splat(f64::from(box_scale(node)) * OBB_SLACK);
    Obb {
        center: center.as_vec3(),
        axes: [
            axes.x_axis.as_vec3(),
            axes.y_axis.as_vec3(),
            axes.z_axis.as_vec3(),
        ],
        half: half.as_vec3(),
    }
}

/// Nodes with up to this many triangles (the leaves) take their box's frame from their
/// surface ([`surface_frame`]): as tight as the covariance's eigenvectors on the near-flat
/// patches leaves hold (distance passes unchanged), without the Jacobi rotations, which were a
/// tenth of a 120k-triangle mesh's preparation. (Closed-form frames for larger nodes, or
/// boxes of larger nodes fitted to their children's boxes instead of their corners, made the
/// distance passes slower by more than they saved.)
const SURFACE_FRAME: usize = 4;

/// A box frame for a few triangles, in closed form: the normal of their area-weighted sum
/// (each turned to agree with the largest, so a fold does not cancel), then across it the
/// principal axes of the corners' covariance `cov` within the plane. `None` when the normals
/// sum to nothing (no area).
fn surface_frame(tris: &[[Vec3; 3]], cov: &[[f64; 3]; 3]) -> Option<DMat3> {
    let cross = |t: &[Vec3; 3]| {
        let [a, b, c] = t.map(Vec3::as_dvec3);
        (b - a).cross(c - a)
    };
    let largest = tris
        .iter()
        .map(cross)
        .max_by(|m, n| m.length_squared().total_cmp(&n.length_squared()))?;
    let normal = tris
        .iter()
        .map(|t| {
            let n = cross(t);
            if n.dot(largest) < 0.0 { -n } else { n }
        })
        .sum::<DVec3>()
        .try_normalize()?;
    let (e1, e2) = normal.any_orthonormal_pair();
    let c = DMat3::from_cols_array_2d(cov);
    let (a, b, d) = (e1.dot(c * e1), e1.dot(c * e2), e2.dot(c * e2));
    let angle = 0.5 * (2.0 * b).atan2(a - d);
    let x = e1 * angle.cos() + e2 * angle.sin();
    let y = normal.cross(x);
    Some(DMat3::from_cols(x, y, normal))
}

/// Off-diagonal size, relative to the diagonal, at which [`symmetric_eigenvectors`] stops: a
/// box's axes need only be close to the principal ones (any frame bounds the corners).
const EIGEN_TOLERANCE: f64 = 1e-6;

/// Orthonormal eigenvectors (as matrix columns) of a symmetric 3x3 matrix, by cyclic Jacobi
/// rotations. Any orthonormal basis is a valid box frame, so accuracy only affects tightness.
#[allow(clippy::needless_range_loop)] // textbook index form of the rotation
fn symmetric_eigenvectors(m: [[f64; 3]; 3]) -> DMat3 {
    let mut a = m;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..16 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let diag = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off <= EIGEN_TOLERANCE * diag || off == 0.0 {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let x = DVec3::new(v[0][0], v[1][0], v[2][0]).normalize_or(DVec3::X);
    let y0 = DVec3::new(v[0][1], v[1][1], v[2][1]);
    let y = (y0 - x * x.dot(y0))
        .try_normalize()
        .unwrap_or_else(|| x.any_orthonormal_vector());
    let z = x.cross(y);
    DMat3::from_cols(x, y, z)
}

impl MeshBvh {
    /// Calls `f(t, contribution)` for every crossing of the ray from `origin` along `dir` with
    /// the tree's triangles at parameter `0 < t < t_max` (in units of `dir`), in no particular
    /// order. Crossings are watertight ([`RayShear::crossing`]); `contribution` is the
    /// crossing's share of the winding number at `origin`.
    pub fn for_each_crossing(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        stack: &mut Vec<u32>,
        mut f: impl FnMut(f32, i32),
    ) {
        let shear = RayShear::new(origin, dir);
        let inv = dir.recip();
        stack.clear();
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = self.nodes[n as usize];
            if !ray_hits_box(origin, inv, node.min, node.max, t_max) {
                continue;
            }
            if node.is_leaf() {
                for t in node.start..node.end {
                    let [a, b, c] = self.tris[t as usize];
                    if let Some((tt, s)) = shear.crossing(a, b, c)
                        && tt < t_max
                    {
                        f(tt, s);
                    }
                }
            } else {
                stack.push(node.right);
                stack.push(n + 1);
            }
        }
    }
}

/// Whether the ray from `o` with inverse direction `inv` meets the closed box `[min, max]` at
/// some `t >= 0` (slab method).
///
/// An axis the ray runs parallel to (`inv` infinite) is decided by the origin alone, boundary
/// included. Folding it into the slab arithmetic went wrong when the origin lay exactly on
/// the box's plane: `(min - o) * inv` is then `0 * inf = NaN`, and `min(NaN, inf) = inf`
/// culled the box, so rays running exactly through a vertex missed the triangles there.
/// Common far from the origin, where sample and vertex coordinates share the coarse f32
/// lattice (scanline parity at 1e5 got one sample in seventy wrong).
#[inline]
pub(crate) fn ray_hits_box(o: Vec3, inv: Vec3, min: Vec3, max: Vec3, t_max: f32) -> bool {
    let t1 = (min - o) * inv;
    let t2 = (max - o) * inv;
    // Branch-free: a parallel axis contributes (-inf, inf) when the origin is in its slab and
    // an empty interval otherwise, in place of its NaN-prone slab values.
    let parallel = inv.abs().cmpeq(Vec3::INFINITY);
    let in_slab = o.cmpge(min) & o.cmple(max);
    let lo = Vec3::select(
        parallel,
        Vec3::select(in_slab, Vec3::NEG_INFINITY, Vec3::INFINITY),
        t1.min(t2),
    );
    let hi = Vec3::select(parallel, Vec3::INFINITY, t1.max(t2));
    lo.max_element().max(0.0) <= hi.min_element().min(t_max)
}
