//! How fast the winding number of an open mesh can change off its surface: a bound from the
//! mesh's boundary alone.
//!
//! The winding number `w = Omega / 4 pi` of a surface `S` is the magnetic scalar potential of a
//! unit current around its boundary: off `S` its gradient is the Biot-Savart field of the
//! boundary 1-cycle (the edges whose uses do not cancel, [`net_boundary_edges`]),
//!
//! ```text
//! grad w(p) = 1 / (4 pi) * sum_e  integral over e of  dl x (x - p) / |x - p|^3,
//! |grad w(p)| <= 1 / (4 pi) * sum_e  m_e len_e / dist(p, e)^2,
//! ```
//!
//! with `m_e` the edge's multiplicity. Across `S` the winding number jumps by exactly one per
//! crossing. So along a segment from `q` to `p`, `w(p)` is `w(q)` less the segment's signed
//! crossings ([`MeshSdf::segment_winding_change`](crate::query::MeshSdf::segment_winding_change))
//! up to the segment's length times the bound over a box holding it. Far from the boundary
//! that is nearly nothing, however close the segment runs to the surface: the lattice path of
//! the dense bake carries signs from its lattice corners that way (issue 13: "the winding
//! number's gradient is the field of the boundary edges"), and where that bound is not tight
//! enough, to second order: the corner's gradient along the segment
//! ([`BoundaryField::gradient`]) within half its squared length times a bound of the field's
//! Jacobian ([`BoundaryField::hessian_bound`]).

use glam::{DVec3, Vec3};

use crate::mesh::TriMesh;
use crate::mesh::topology::net_boundary_edges;

/// A node of the tree over the boundary edges, depth first: the left child follows its
/// parent; `right` is the right child (`u32::MAX` for leaves).
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Sum of multiplicity times length over the node's edges.
    length: f64,
    /// Centre of the ball holding the node's edges (the box centre) and its radius.
    center: DVec3,
    radius: f64,
    /// Net displacement `sum m (b - a)`: zero for closed chains.
    net: DVec3,
    /// Frobenius norm of the first moment `sum m ((a + b) / 2 - center) (b - a)^T`: twice
    /// the vector area for closed chains, zero for chains that retrace themselves (seams).
    moment: f64,
    right: u32,
}

impl Node {
    /// A bound of `|grad w|` over a box at squared distance `d2 > 0` from the node's box: the
    /// smaller of the plain sum `L / d^2` and, when the box is outside the node's ball, the
    /// expansion of the kernel `y / |y|^3` about the ball's centre to first order (net
    /// displacement over `R^2`, moment over `R^3`, a remainder in `r^2 / (R - r)^4`), all over
    /// `4 pi`. The expansion is what lets closed or retraced chains (holes seen from afar,
    /// seams between patches whose edges coincide) cancel.
    fn term(&self, d2: f64, lo: DVec3, hi: DVec3) -> f64 {
        let plain = self.length / d2;
        let big_r = (self.center - self.center.clamp(lo, hi)).length();
        let gap = big_r - self.radius;
        let expanded = if gap > 0.0 {
            let r2 = big_r * big_r;
            self.net.length() / r2
                + 2.0 * std::f64::consts::SQRT_2 * self.moment / (r2 * big_r)
                + REMAINDER * self.length * self.radius * self.radius / (gap * gap * gap * gap)
        } else {
            f64::INFINITY
        };
        plain.min(expanded) / (4.0 * std::f64::consts::PI)
    }
}

/// Bound of the second derivative of the kernel `y / |y|^3` (as a bilinear map, `24 / |y|^4`
/// by the triangle inequality over its terms) halved: the Taylor remainder's constant.
const REMAINDER: f64 = 12.0;

/// Edges per leaf.
const LEAF_EDGES: usize = 4;

/// The boundary edges of a mesh in a tree, for bounds on the winding number's gradient.
#[derive(Clone, Debug)]
pub struct BoundaryField {
    nodes: Vec<Node>,
    /// Edges in tree order: ends and multiplicity.
    edges: Vec<(DVec3, DVec3, f64)>,
}

impl BoundaryField {
    /// The field of `mesh`'s boundary; `None` when it has none (every edge's uses cancel).
    #[must_use]
    pub fn build(mesh: &TriMesh) -> Option<BoundaryField> {
        let (pos, net) = net_boundary_edges(mesh);
        if net.is_empty() {
            return None;
        }
        let mut edges: Vec<(DVec3, DVec3, f64)> = net
            .iter()
            .map(|&(u, v, m)| {
                (
                    pos[u as usize].as_dvec3(),
                    pos[v as usize].as_dvec3(),
                    f64::from(m),
                )
            })
            .collect();
        let mut nodes = Vec::with_capacity(2 * edges.len() / LEAF_EDGES + 1);
        split(&mut nodes, &mut edges);
        Some(BoundaryField { nodes, edges })
    }

    /// Boundary edges (with multiplicity).
    #[must_use]
    pub fn num_edges(&self) -> usize {
        self.edges.len()
    }

    /// An upper bound of `|grad w|` at every point of the box `[min, max]` off the surface, or
    /// infinity once it reaches `limit` or the box touches a boundary edge's box: a sum of
    /// `L / (4 pi d^2)` over tree nodes, `L` the node's edge length (times multiplicity) and `d`
    /// the distance between the boxes, opening nodes whose term is above `limit / 64`.
    #[must_use]
    pub fn gradient_bound(&self, min: Vec3, max: Vec3, limit: f64) -> f64 {
        let (lo, hi) = (min.as_dvec3(), max.as_dvec3());
        bounded_sum(limit, |n| {
            let node = self.nodes[n as usize];
            let d2 = box_gap2(node.lo, node.hi, lo, hi);
            Some(Term {
                value: (d2 > 0.0).then(|| node.term(d2, lo, hi)),
                children: (node.right != u32::MAX).then_some((n + 1, node.right)),
            })
        })
    }

    /// The winding number's gradient at `p` off the surface: the Biot-Savart field of the
    /// boundary edges, summed edge by edge in f64 (a straight segment's field in closed form).
    /// Zero on an edge's line; callers keep `p` off the boundary.
    #[must_use]
    pub fn gradient(&self, p: Vec3) -> DVec3 {
        let p = p.as_dvec3();
        let mut g = DVec3::ZERO;
        for &(a, b, m) in &self.edges {
            let (u, v) = (a - p, b - p);
            let (lu, lv) = (u.length(), v.length());
            let den = lu * lv * (lu * lv + u.dot(v));
            if den > 0.0 {
                g += u.cross(v) * (m * (lu + lv) / den);
            }
        }
        g * (1.0 / (4.0 * std::f64::consts::PI))
    }

    /// An upper bound of the operator norm of the winding number's Hessian (the field's
    /// Jacobian) at every point of the box `[min, max]` off the surface, or infinity once it
    /// reaches `limit` or the box touches a boundary edge's box: the Jacobian of the kernel
    /// `y / |y|^3` is `(I - 3 y y^T / |y|^2) / |y|^3`, of norm `2 / |y|^3`, so a sum of
    /// `2 L / (4 pi d^3)` over tree nodes (`L` the node's edge length times multiplicity, `d`
    /// the distance between the boxes), opening nodes whose term is above `limit / 64`. With
    /// [`BoundaryField::gradient`] at a corner it bounds the remainder of the corner's
    /// first-order Taylor expansion along a segment in the box: half the squared length times
    /// this.
    #[must_use]
    pub fn hessian_bound(&self, min: Vec3, max: Vec3, limit: f64) -> f64 {
        let (lo, hi) = (min.as_dvec3(), max.as_dvec3());
        bounded_sum(limit, |n| {
            let node = self.nodes[n as usize];
            let d2 = box_gap2(node.lo, node.hi, lo, hi);
            Some(Term {
                value: (d2 > 0.0)
                    .then(|| 2.0 * node.length / (4.0 * std::f64::consts::PI * d2 * d2.sqrt())),
                children: (node.right != u32::MAX).then_some((n + 1, node.right)),
            })
        })
    }

    /// [`BoundaryField::hessian_bound`] edge by edge, with each edge's exact distance to the
    /// box: its slow obvious twin for the tests (never larger).
    #[must_use]
    pub fn hessian_bound_by_edges(&self, min: Vec3, max: Vec3) -> f64 {
        let (lo, hi) = (min.as_dvec3(), max.as_dvec3());
        let mut sum = 0.0;
        for &(a, b, m) in &self.edges {
            let d = segment_box_distance(a, b, lo, hi);
            if d <= 0.0 {
                return f64::INFINITY;
            }
            sum += 2.0 * m * (b - a).length() / (4.0 * std::f64::consts::PI * d * d * d);
        }
        sum
    }

    /// The same bound edge by edge, with each edge's exact distance to the box: the slow
    /// obvious twin of [`BoundaryField::gradient_bound`] for the tests (never larger).
    #[must_use]
    pub fn gradient_bound_by_edges(&self, min: Vec3, max: Vec3) -> f64 {
        let (lo, hi) = (min.as_dvec3(), max.as_dvec3());
        let mut sum = 0.0;
        for &(a, b, m) in &self.edges {
            let d = segment_box_distance(a, b, lo, hi);
            if d <= 0.0 {
                return f64::INFINITY;
            }
            sum += m * (b - a).length() / (4.0 * std::f64::consts::PI * d * d);
        }
        sum
    }
}

/// What [`bounded_sum`] reads of one tree node.
pub(super) struct Term {
    /// The node's term, when the query box is clear of the node's box (`None` when they touch).
    pub value: Option<f64>,
    /// Left and right child (`None` for a leaf).
    pub children: Option<(u32, u32)>,
}

/// A sum of node terms over a tree (root 0) bounding a quantity over a query box: a node's
/// term is taken when it is at most `limit / 64` or the node is a leaf, else its children are
/// opened; infinity once the sum reaches `limit` or the box touches a leaf. `node(n)` is
/// `None` for nodes that contribute nothing.
pub(super) fn bounded_sum(limit: f64, node: impl Fn(u32) -> Option<Term>) -> f64 {
    let mut sum = 0.0;
    let mut stack = vec![0u32];
    while let Some(n) = stack.pop() {
        let Some(t) = node(n) else { continue };
        match (t.value, t.children) {
            (Some(c), None) => sum += c,
            (Some(c), Some(_)) if c <= limit / 64.0 => sum += c,
            (None, None) => return f64::INFINITY,
            (_, Some((left, right))) => {
                stack.push(right);
                stack.push(left);
                continue;
            }
        }
        if sum >= limit {
            return f64::INFINITY;
        }
    }
    sum
}

/// Squared distance between the boxes `[alo, ahi]` and `[blo, bhi]` (0 when they meet).
pub(super) fn box_gap2(alo: DVec3, ahi: DVec3, blo: DVec3, bhi: DVec3) -> f64 {
    (alo - bhi).max(blo - ahi).max(DVec3::ZERO).length_squared()
}

/// Builds the subtree over `edges` into `nodes`: median splits along the longest axis of the midpoints' box.
fn split(nodes: &mut Vec<Node>, edges: &mut [(DVec3, DVec3, f64)]) {
    let (mut lo, mut hi, mut length) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0.0);
    let (mut mlo, mut mhi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for &(a, b, m) in edges.iter() {
        lo = lo.min(a).min(b);
        hi = hi.max(a).max(b);
        length += m * (b - a).length();
        let mid = (a + b) * 0.5;
        mlo = mlo.min(mid);
        mhi = mhi.max(mid);
    }
    let center = (lo + hi) * 0.5;
    let (mut radius, mut net, mut q) = (0.0f64, DVec3::ZERO, [[0.0f64; 3]; 3]);
    for &(a, b, m) in edges.iter() {
        radius = radius.max((a - center).length()).max((b - center).length());
        let (d, mid) = ((b - a) * m, (a + b) * 0.5 - center);
        net += d;
        for (r, row) in q.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                *x += mid[r] * d[c];
            }
        }
    }
    let moment = q.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    let me = nodes.len();
    nodes.push(Node {
        lo,
        hi,
        length,
        center,
        radius: radius * (1.0 + 1e-12),
        net,
        moment,
        right: u32::MAX,
    });
    if edges.len() <= LEAF_EDGES {
        return;
    }
    let axis = (mhi - mlo).max_position();
    let mid = edges.len() / 2;
    edges.select_nth_unstable_by(mid, |p, q| {
        (p.0[axis] + p.1[axis]).total_cmp(&(q.0[axis] + q.1[axis]))
    });
    let (l, r) = edges.split_at_mut(mid);
    split(nodes, l);
    nodes[me].right = nodes.len() as u32;
    split(nodes, r);
}

/// Distance from the segment `a b` to the box `[lo, hi]` (0 when they meet), by ternary
/// search on the convex distance along the segment, rounded down by a relative hair.
fn segment_box_distance(a: DVec3, b: DVec3, lo: DVec3, hi: DVec3) -> f64 {
    let at = |t: f64| {
        let p = a + (b - a) * t;
        (p - p.clamp(lo, hi)).length()
    };
    let (mut l, mut r) = (0.0f64, 1.0f64);
    for _ in 0..100 {
        let (m1, m2) = (l + (r - l) / 3.0, r - (r - l) / 3.0);
        if at(m1) <= at(m2) {
            r = m2;
        } else {
            l = m1;
        }
    }
    at(0.5 * (l + r)).min(at(0.0)).min(at(1.0)) * (1.0 - 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::icosphere;

    /// An icosphere with the triangles above `cut` removed: one hole at the top.
    fn cup(cut: f32) -> TriMesh {
        let s = icosphere(1.0, 3).unwrap();
        let tris: Vec<[u32; 3]> = s
            .triangles()
            .iter()
            .copied()
            .filter(|t| t.iter().all(|&v| s.positions()[v as usize].z < cut))
            .collect();
        TriMesh::new(s.positions().to_vec(), tris).unwrap()
    }

    #[test]
    fn closed_meshes_have_no_boundary_field() {
        assert!(BoundaryField::build(&icosphere(1.0, 2).unwrap()).is_none());
    }

    #[test]
    fn tree_bound_is_never_below_the_edge_by_edge_bound() {
        let f = BoundaryField::build(&cup(0.5)).unwrap();
        assert!(f.num_edges() > 8);
        for (i, c) in [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.3, -0.2, 0.1),
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(1.5, 1.5, -1.5),
            Vec3::new(0.0, 0.0, -0.9),
        ]
        .into_iter()
        .enumerate()
        {
            let r = Vec3::splat(0.05 * (i + 1) as f32);
            let slow = f.gradient_bound_by_edges(c - r, c + r);
            let fast = f.gradient_bound(c - r, c + r, f64::INFINITY);
            assert!(
                fast >= slow,
                "box {i}: tree {fast} below edge by edge {slow}"
            );
            assert!(slow.is_finite() && slow > 0.0, "box {i}: {slow}");
        }
        // A box on the rim touches the boundary.
        let rim = f.edges[0].0.as_vec3();
        assert!(f.gradient_bound(rim - 0.01, rim + 0.01, 1e9).is_infinite());
    }

    /// 400 pairs of points `(q, p)` around the cup of [`cup`]: half short segments in all
    /// directions, half radial ones through the sphere in either direction.
    fn segment_pairs() -> impl Iterator<Item = (Vec3, Vec3)> {
        (0..400).map(|i| {
            let t = i as f32 * 0.7371;
            let q = Vec3::new(
                t.sin() * 1.3,
                (1.7 * t).cos() * 1.3,
                (0.9 * t).sin() * 1.2 - 0.2,
            );
            if i % 2 == 0 {
                (
                    q,
                    q + Vec3::new((3.1 * t).cos(), (2.3 * t).sin(), (1.3 * t).cos()) * 0.15,
                )
            } else {
                // Through the sphere, radially, in either direction.
                let u = q.normalize();
                let s = if i % 4 == 1 { 1.0 } else { -1.0 };
                (
                    u * (1.0 - 0.08 * s),
                    u * (1.0 + 0.08 * s) + Vec3::new(0.01, -0.02, 0.0),
                )
            }
        })
    }

    #[test]
    fn the_bound_holds_the_winding_numbers_change_off_the_surface() {
        // Pairs of points on straight paths that cross the cup's surface or pass near it: the
        // exact winding numbers differ by the crossings up to length times the box's bound.
        let m = cup(0.3);
        let sdf = crate::query::MeshSdf::new(&m, crate::query::SignMethod::Winding);
        let f = BoundaryField::build(sdf.mesh()).unwrap();
        let mut stack = Vec::new();
        let (mut checked, mut crossed) = (0, 0);
        for (q, p) in segment_pairs() {
            let (lo, hi) = (q.min(p), q.max(p));
            let g = f.gradient_bound(lo, hi, f64::INFINITY);
            if !g.is_finite() {
                continue;
            }
            let k = sdf.segment_winding_change(q, p, &mut stack);
            let (wq, wp) = (sdf.winding_number_exact(q), sdf.winding_number_exact(p));
            let slack = g * f64::from((p - q).length());
            assert!(
                (wp - (wq - f64::from(k))).abs() <= slack + 1e-9,
                "w({p}) = {wp}, w({q}) = {wq}, crossings {k}, bound {slack}"
            );
            checked += 1;
            crossed += usize::from(k != 0);
        }
        assert!(checked > 200, "only {checked} pairs clear of the rim");
        assert!(crossed > 20, "only {crossed} pairs cross the surface");
    }

    #[test]
    fn the_gradient_and_the_hessian_bound_carry_winding_numbers_to_second_order() {
        // The pairs of the test above: the exact winding number at `p` is the one at `q` less
        // the crossings plus the gradient at `q` along `p - q`, up to half the squared length
        // times the Hessian bound over a box holding both; and the tree bound is never below
        // the edge-by-edge one.
        let m = cup(0.3);
        let sdf = crate::query::MeshSdf::new(&m, crate::query::SignMethod::Winding);
        let f = BoundaryField::build(sdf.mesh()).unwrap();
        let mut stack = Vec::new();
        let (mut checked, mut tighter) = (0, 0);
        for (i, (q, p)) in segment_pairs().enumerate() {
            let (lo, hi) = (q.min(p), q.max(p));
            let h = f.hessian_bound(lo, hi, f64::INFINITY);
            if !h.is_finite() {
                continue;
            }
            assert!(h >= f.hessian_bound_by_edges(lo, hi), "pair {i}");
            let k = sdf.segment_winding_change(q, p, &mut stack);
            let (wq, wp) = (sdf.winding_number_exact(q), sdf.winding_number_exact(p));
            let d = (p - q).as_dvec3();
            let second = wq - f64::from(k) + f.gradient(q).dot(d);
            let slack = 0.5 * d.length_squared() * h;
            assert!(
                (wp - second).abs() <= slack + 1e-9,
                "w({p}) = {wp}, second-order {second} from w({q}) = {wq}, bound {slack}"
            );
            let first = f.gradient_bound(lo, hi, f64::INFINITY) * d.length();
            tighter += usize::from(slack < first);
            checked += 1;
        }
        assert!(checked > 200, "only {checked} pairs clear of the rim");
        assert!(
            tighter > checked / 2,
            "{tighter} of {checked} tighter than first order"
        );
    }
}
