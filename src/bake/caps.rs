//! Caps over the holes of an open mesh, so that open meshes can be signed by free-space regions
//! like closed ones.
//!
//! The boundary of a mesh `S` (its edges whose uses in the two directions do not cancel, with
//! their net direction and multiplicity, over the exact weld) is a 1-cycle: at every vertex as
//! many boundary edges arrive as leave. Seams (T-junctions) are first closed by slivers
//! (`close_seams`); what remains is split into simple cycles, and each cycle is capped by
//! triangles whose boundary is the opposite cycle: a cone from one apex over it (triangle
//! `(apex, v, u)` for every edge `u -> v`), or, where that is less than half the cone's area,
//! the cycle's ears clipped shortest first (`cap_cycle`). Either way `S + C` has no boundary
//! at all and its winding number is an integer off `S` and `C`. Winding numbers add over
//! surfaces, so everywhere off both
//!
//! ```text
//! w_S(p) = k(p) - w_C(p),   k(p) = w_{S+C}(p), an integer, constant in every free-space
//!                           region of S + C.
//! ```
//!
//! `|w_C|` is small away from the caps (a cap of area `A` whose corners lie in a ball of radius
//! `r` around `c` subtends at most `A / (|p - c| - r)^2` steradians), so away from the caps the
//! sign is `k >= 1`; near them `w_C` is evaluated, over the caps only, which are far fewer and
//! simpler triangles than the mesh. This is the capping idea of the issue 3 notes ("cap each
//! hole with a cone and propagate the closed part"); the identity is exact for any surface the
//! cycle bounds, and the choice of surface only decides how far the caps reach: a cone over a
//! long thin gap (the seams between CAD parts) spans the whole part from the gap's middle,
//! where the clipped ears zip it shut with the gap's own area.

use glam::{DVec3, Vec3};

use super::boundary::{Term, bounded_sum, box_gap2};
use crate::mesh::TriMesh;
use crate::mesh::topology::net_boundary_edges;
use crate::query::bvh::{MeshBvh, aabb_distance_squared};
use crate::query::closest_point_triangle::closest_point_triangle;
use crate::query::winding_number::{FastWinding, winding_number_exact};

/// One connected part of the boundary and its caps.
#[derive(Clone, Copy, Debug)]
struct CapPart {
    /// Centre of the ball holding every corner of the part's cap triangles (every apex is a
    /// mean of boundary vertices, inside their hull).
    center: DVec3,
    /// Its radius.
    radius: f64,
    /// Sum of the cap triangles' (unsigned) areas.
    area: f64,
}

/// The caps over a mesh's holes, with a fast winding number over them.
#[derive(Clone, Debug)]
pub struct Caps {
    mesh: TriMesh,
    bvh: MeshBvh,
    fast: FastWinding,
    parts: Vec<CapPart>,
    /// Per BVH node: box of its triangles (f64, from the corners) and their total area.
    node_bounds: Vec<(DVec3, DVec3, f64)>,
}

impl Caps {
    /// The caps of `mesh`, `None` when it has no boundary (every edge's uses cancel).
    #[must_use]
    pub fn build(mesh: &TriMesh) -> Option<Caps> {
        let (pos, edges) = net_boundary_edges(mesh);
        let nweld = pos.len();
        if edges.is_empty() {
            return None;
        }
        let mut positions = pos.clone();
        let mut cap_tris: Vec<[u32; 3]> = Vec::new();
        let mut parts = Vec::new();
        let edges = close_seams(&pos, edges, &mut cap_tris, &mut parts);
        if edges.is_empty() && cap_tris.is_empty() {
            return None;
        }
        let mut parent: Vec<u32> = (0..nweld as u32).collect();
        for &(u, v, _) in &edges {
            super::sign::union(&mut parent, u, v);
        }
        // Group the edges by part, parts in order of their smallest vertex (deterministic).
        let mut keyed: Vec<(u32, (u32, u32, u32))> = edges
            .iter()
            .map(|&e| (super::sign::find(&mut parent, e.0), e))
            .collect();
        keyed.sort_unstable();
        let mut s = 0;
        while s < keyed.len() {
            let root = keyed[s].0;
            let mut e = s;
            while e < keyed.len() && keyed[e].0 == root {
                e += 1;
            }
            let group: Vec<(u32, u32, u32)> = keyed[s..e].iter().map(|g| g.1).collect();
            let area = simple_cycles(&group)
                .iter()
                .map(|cycle| cap_cycle(&mut positions, cycle, &mut cap_tris))
                .sum();
            let mut verts: Vec<u32> = group.iter().flat_map(|g| [g.0, g.1]).collect();
            verts.sort_unstable();
            verts.dedup();
            let c = verts
                .iter()
                .map(|&v| pos[v as usize].as_dvec3())
                .sum::<DVec3>()
                / verts.len() as f64;
            let mut radius: f64 = 0.0;
            for &v in &verts {
                radius = radius.max((pos[v as usize].as_dvec3() - c).length());
            }
            parts.push(CapPart {
                center: c,
                // Rounding of the corners to f32 is already in `pos`; a relative hair more
                // keeps the ball conservative against the f64 sums above.
                radius: radius * (1.0 + 1e-9) + 1e-30,
                area,
            });
            s = e;
        }
        let mesh = TriMesh::new(positions, cap_tris).ok()?;
        let bvh = MeshBvh::build(&mesh);
        let fast = FastWinding::build(&bvh);
        let node_bounds = bvh
            .nodes
            .iter()
            .map(|n| {
                let (mut lo, mut hi, mut area) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0.0);
                for t in &bvh.tris[n.start as usize..n.end as usize] {
                    let [a, b, c] = t.map(|v| v.as_dvec3());
                    lo = lo.min(a).min(b).min(c);
                    hi = hi.max(a).max(b).max(c);
                    area += 0.5 * (b - a).cross(c - a).length();
                }
                (lo, hi, area)
            })
            .collect();
        Some(Caps {
            mesh,
            bvh,
            fast,
            parts,
            node_bounds,
        })
    }

    /// The cap triangles as a mesh (the mesh's boundary vertices plus one apex per part).
    #[must_use]
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Total (unsigned) area of the cap triangles.
    #[must_use]
    pub fn area(&self) -> f64 {
        self.parts.iter().map(|p| p.area).sum()
    }

    /// Connected parts of the boundary (and seams closed by slivers), one ball bound each.
    #[must_use]
    pub fn num_parts(&self) -> usize {
        self.parts.len()
    }

    /// Fast winding number of the caps at `p` (Barill et al. 2018, as for the mesh).
    #[must_use]
    pub fn winding_number(&self, p: Vec3, stack: &mut Vec<u32>) -> f64 {
        self.fast.winding_number(p, stack)
    }

    /// [`FastWinding::winding_number_about`] over the caps: comparisons with `level +- m`,
    /// `m <= margin`, answer as [`Caps::winding_number`]'s would.
    #[must_use]
    pub fn winding_number_about(
        &self,
        p: Vec3,
        level: f64,
        margin: f64,
        stack: &mut Vec<u32>,
    ) -> f64 {
        self.fast.winding_number_about(p, level, margin, stack)
    }

    /// [`Caps::winding_number_about`] at every point of `ps` into `out`, about `level(i)` for
    /// point `i`, sixteen to a walk of the caps' tree
    /// ([`FastWinding::winding_numbers_about_into`]: the same values).
    pub fn winding_numbers_about_into(
        &self,
        ps: &[Vec3],
        level: impl Fn(usize) -> f64,
        margin: f64,
        out: &mut [f64],
        stack: &mut Vec<(u32, u16)>,
    ) {
        self.fast
            .winding_numbers_about_into(ps, level, margin, out, stack);
    }

    /// `w_C(a) - w_C(b)`: the signed crossings of the caps by the open segment from `a` to `b`
    /// (watertight, as [`MeshSdf::segment_winding_change`](crate::query::MeshSdf::segment_winding_change)
    /// for the mesh). The two together are the change of the integer `w_{S+C}`.
    #[must_use]
    pub fn segment_winding_change(&self, a: Vec3, b: Vec3, stack: &mut Vec<u32>) -> i32 {
        let mut sum = 0;
        self.bvh
            .for_each_crossing(a, b - a, 1.0, stack, |_, s| sum += s);
        sum
    }

    /// The signed crossings of the caps by the ray from `origin` along `dir` (watertight, as
    /// [`MeshSdf::ray_crossings`](crate::query::MeshSdf::ray_crossings) for the mesh): with
    /// the mesh's, the integer `w_{S+C}` at `origin`.
    #[must_use]
    pub fn ray_winding(&self, origin: Vec3, dir: Vec3, stack: &mut Vec<u32>) -> i32 {
        let mut sum = 0;
        self.bvh
            .for_each_crossing(origin, dir, f32::INFINITY, stack, |_, s| sum += s);
        sum
    }

    /// Whether some cap triangle comes within `r` of `p` (the mesh's own winding number, not
    /// `k - w_C`, signs such points: `w_C` jumps by one across a cap and `k` with it, and a
    /// point on a cap can have the `k` of one side with the `w_C` of the other).
    #[must_use]
    pub fn touches(&self, p: Vec3, r: f32, stack: &mut Vec<u32>) -> bool {
        let r2 = r * r;
        stack.clear();
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.bvh.nodes[n as usize];
            if aabb_distance_squared(p, node.min, node.max) > r2 {
                continue;
            }
            if node.is_leaf() {
                let tris = &self.bvh.tris[node.start as usize..node.end as usize];
                if tris
                    .iter()
                    .any(|&[a, b, c]| closest_point_triangle(p, a, b, c).distance_squared <= r2)
                {
                    stack.clear();
                    return true;
                }
            } else {
                stack.push(n + 1);
                stack.push(node.right);
            }
        }
        false
    }

    /// Exact winding number of the caps at `p`.
    #[must_use]
    pub fn winding_number_exact(&self, p: Vec3) -> f64 {
        winding_number_exact(&self.mesh, p)
    }

    /// An upper bound of `|w_C|` over the box `[min, max]`, or infinity once it reaches
    /// `limit` (or the box touches a cap triangle's box): a sum of `A / (4 pi d^2)` over BVH
    /// nodes of the caps, `A` the node's triangle area and `d` the distance between the boxes
    /// (a triangle of area `A` at distance `d` or more subtends at most `A / d^2`), opening
    /// nodes whose term is above `limit / 64`.
    #[must_use]
    pub fn bound_in_box(&self, min: Vec3, max: Vec3, limit: f64) -> f64 {
        let (lo, hi) = (min.as_dvec3(), max.as_dvec3());
        bounded_sum(limit, |n| {
            let (nlo, nhi, area) = self.node_bounds[n as usize];
            if area == 0.0 {
                return None;
            }
            let d2 = box_gap2(nlo, nhi, lo, hi);
            let node = self.bvh.nodes[n as usize];
            Some(Term {
                value: (d2 > 0.0).then(|| area / (4.0 * std::f64::consts::PI * d2)),
                children: (!node.is_leaf()).then_some((n + 1, node.right)),
            })
        })
    }

    /// The same bound by parts (one ball per boundary part), the slow obvious twin of
    /// [`Caps::bound_in_box`] for the tests.
    #[must_use]
    pub fn bound_in_box_by_parts(&self, min: Vec3, max: Vec3) -> f64 {
        let (lo, hi) = (min.as_dvec3(), max.as_dvec3());
        let mut sum = 0.0;
        for part in &self.parts {
            let d = (part.center - part.center.clamp(lo, hi)).length() - part.radius;
            if d <= 0.0 {
                return f64::INFINITY;
            }
            sum += part.area / (4.0 * std::f64::consts::PI * d * d);
        }
        sum
    }
}

/// The 1-cycle `edges` (`(from, to, multiplicity)`, as many edges into every vertex as out of
/// it) as simple cycles `[v0, v1, ...]` (edges `v0 -> v1 -> ... -> v0`), each copy of a
/// multiple edge in one of them, in an order fixed by the vertex numbers. A walk along unused
/// edges closes a cycle whenever it returns to a vertex on its path; in a 1-cycle it can only
/// stop where it started.
fn simple_cycles(edges: &[(u32, u32, u32)]) -> Vec<Vec<u32>> {
    let mut copies: Vec<(u32, u32)> = edges
        .iter()
        .flat_map(|&(u, v, m)| std::iter::repeat_n((u, v), m as usize))
        .collect();
    copies.sort_unstable();
    // Out-edges of vertex `copies[i].0` from `i`; `first[v]` the next unused one.
    let mut first: std::collections::BTreeMap<u32, usize> = std::collections::BTreeMap::new();
    for (i, &(u, _)) in copies.iter().enumerate().rev() {
        first.insert(u, i);
    }
    let take = |first: &mut std::collections::BTreeMap<u32, usize>, u: u32| {
        let i = first.get_mut(&u)?;
        if *i >= copies.len() || copies[*i].0 != u {
            return None;
        }
        *i += 1;
        Some(copies[*i - 1].1)
    };
    let starts: Vec<u32> = first.keys().copied().collect();
    let mut cycles = Vec::new();
    let mut on_path: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    let mut path: Vec<u32> = Vec::new();
    for start in starts {
        while let Some(w) = take(&mut first, start) {
            path.clear();
            on_path.clear();
            path.push(start);
            on_path.insert(start, 0);
            let mut next = Some(w);
            while let Some(w) = next {
                if let Some(&i) = on_path.get(&w) {
                    cycles.push(path[i..].to_vec());
                    for x in path.drain(i + 1..) {
                        on_path.remove(&x);
                    }
                } else {
                    on_path.insert(w, path.len());
                    path.push(w);
                }
                next = take(&mut first, w);
            }
            debug_assert_eq!(path.len(), 1, "a 1-cycle's walk stops where it started");
        }
    }
    cycles
}

/// Caps the simple cycle `cycle` (edges `v0 -> v1 -> ... -> v0` of the mesh's boundary,
/// vertices in `positions`) with the smaller of two surfaces: a cone from the mean of its
/// vertices (an apex appended to `positions`), or [`clip_ears`]' triangles where their area is
/// under half the cone's. Planar holes keep the cone (the same area, and well-shaped
/// triangles); long thin gaps, which a cone spans from their middle, are zipped shut. Returns
/// the area of the triangles added.
fn cap_cycle(positions: &mut Vec<Vec3>, cycle: &[u32], out: &mut Vec<[u32; 3]>) -> f64 {
    if cycle.len() < 3 {
        return 0.0;
    }
    let area = |positions: &[Vec3], tris: &[[u32; 3]]| -> f64 {
        tris.iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| positions[v as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    };
    let mut ears = Vec::with_capacity(cycle.len() - 2);
    clip_ears(positions, cycle, &mut ears);
    let apex = (cycle
        .iter()
        .map(|&v| positions[v as usize].as_dvec3())
        .sum::<DVec3>()
        / cycle.len() as f64)
        .as_vec3();
    let apex_id = positions.len() as u32;
    positions.push(apex);
    let n = cycle.len();
    let cone: Vec<[u32; 3]> = (0..n)
        .map(|i| [apex_id, cycle[(i + 1) % n], cycle[i]])
        .collect();
    let (ears_area, cone_area) = (area(positions, &ears), area(positions, &cone));
    if ears_area < 0.5 * cone_area {
        positions.pop();
        out.extend(ears);
        ears_area
    } else {
        out.extend(cone);
        cone_area
    }
}

/// Triangulates the simple cycle `cycle` (edges `v0 -> v1 -> ... -> v0` of the mesh's
/// boundary) by clipping ears, the ear with the shortest new edge first: triangle
/// `(a, b, v)` for the ear `a -> v -> b`, whose boundary `a -> b -> v -> a` cancels the
/// cycle's two edges and leaves it `a -> b` (a cone from `a`, one triangle at a time). The
/// triangles' boundary is the opposite of the cycle whatever the geometry; the order only
/// keeps the surface small: a long thin gap is zipped shut from its ends instead of being
/// coned from its middle, across the whole part.
fn clip_ears(pos: &[Vec3], cycle: &[u32], out: &mut Vec<[u32; 3]>) {
    let n = cycle.len();
    if n < 3 {
        return;
    }
    let p = |i: usize| pos[cycle[i] as usize].as_dvec3();
    let mut prev: Vec<usize> = (0..n).map(|i| (i + n - 1) % n).collect();
    let mut next: Vec<usize> = (0..n).map(|i| (i + 1) % n).collect();
    let mut version = vec![0u32; n];
    let mut alive = vec![true; n];
    // Squared lengths are finite and non-negative: their bits order as the values do.
    let key = |prev: &[usize], next: &[usize], i: usize| {
        (p(prev[i]) - p(next[i])).length_squared().to_bits()
    };
    let mut heap: std::collections::BinaryHeap<std::cmp::Reverse<(u64, usize, u32)>> = (0..n)
        .map(|i| std::cmp::Reverse((key(&prev, &next, i), i, 0)))
        .collect();
    let mut remaining = n;
    while remaining > 2 {
        let Some(std::cmp::Reverse((_, i, v))) = heap.pop() else {
            break;
        };
        if !alive[i] || v != version[i] {
            continue;
        }
        let (a, b) = (prev[i], next[i]);
        out.push([cycle[a], cycle[b], cycle[i]]);
        alive[i] = false;
        next[a] = b;
        prev[b] = a;
        remaining -= 1;
        if remaining > 2 {
            for x in [a, b] {
                version[x] += 1;
                heap.push(std::cmp::Reverse((key(&prev, &next, x), x, version[x])));
            }
        }
    }
}

/// A boundary vertex lying within this fraction of an edge's length of its interior splits it
/// ([`close_seams`]).
const SEAM_TOLERANCE: f64 = 1e-4;

/// Closes the seams of the boundary 1-cycle `edges` (`(from, to, multiplicity)` over `pos`):
/// where boundary vertices lie on a boundary edge `u -> v` (a T-junction: one patch's long edge
/// against another's short ones, as CAD exports are full of), the edge is replaced by the chain
/// through them, `u -> w1 -> ... -> v`, and the fan `(v, w_i, w_i+1)` (from `u`) joins the caps:
/// its boundary is the chain less `u -> v`, so the cycle's class is unchanged and `S + C` stays
/// closed, exactly, whatever the tolerance. The chains then cancel against the other patch's
/// edges, and only the real holes remain to be coned. The fans are slivers (their area is the
/// seam's gap times its length), so they reach nowhere. Returns the remaining net edges; each
/// split edge's fan becomes one part of `parts`.
fn close_seams(
    pos: &[Vec3],
    edges: Vec<(u32, u32, u32)>,
    cap_tris: &mut Vec<[u32; 3]>,
    parts: &mut Vec<CapPart>,
) -> Vec<(u32, u32, u32)> {
    let p = |v: u32| pos[v as usize].as_dvec3();
    let mut verts: Vec<u32> = edges.iter().flat_map(|e| [e.0, e.1]).collect();
    verts.sort_unstable();
    verts.dedup();
    let tree = PointTree::new(verts.iter().map(|&v| (p(v), v)).collect());
    let mut net: std::collections::BTreeMap<(u32, u32), i64> = std::collections::BTreeMap::new();
    let mut add = |a: u32, b: u32, m: i64| {
        let (key, m) = if a < b { ((a, b), m) } else { ((b, a), -m) };
        *net.entry(key).or_insert(0) += m;
    };
    let mut on = Vec::new();
    for &(u, v, m) in &edges {
        let (a, b) = (p(u), p(v));
        let len2 = (b - a).length_squared();
        on.clear();
        tree.near_segment(a, b, SEAM_TOLERANCE * len2.sqrt(), &mut on);
        on.retain(|&(t, w)| w != u && w != v && t > 0.0 && t < 1.0);
        if on.is_empty() {
            add(u, v, i64::from(m));
            continue;
        }
        on.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        on.dedup_by_key(|x| x.1);
        let mut prev = u;
        let mut area = 0.0;
        for &(_, w) in on.iter() {
            add(prev, w, i64::from(m));
            for _ in 0..m {
                cap_tris.push([v, prev, w]);
            }
            area += f64::from(m) * 0.5 * (p(prev) - p(v)).cross(p(w) - p(v)).length();
            prev = w;
        }
        add(prev, v, i64::from(m));
        let center = (a + b) * 0.5;
        let mut radius: f64 = (a - center).length().max((b - center).length());
        for &(_, w) in on.iter() {
            radius = radius.max((p(w) - center).length());
        }
        parts.push(CapPart {
            center,
            radius: radius * (1.0 + 1e-9) + 1e-30,
            area,
        });
    }
    net.into_iter()
        .filter(|&(_, m)| m != 0)
        .map(|((a, b), m)| {
            if m > 0 {
                (a, b, m as u32)
            } else {
                (b, a, (-m) as u32)
            }
        })
        .collect()
}

/// Points in a tree of boxes, for the points near a segment.
struct PointTree {
    /// Depth first: `(lo, hi, right child or u32::MAX for a leaf, start, end)`.
    nodes: Vec<(DVec3, DVec3, u32, u32, u32)>,
    points: Vec<(DVec3, u32)>,
}

impl PointTree {
    fn new(mut points: Vec<(DVec3, u32)>) -> PointTree {
        let mut nodes = Vec::new();
        fn split(
            nodes: &mut Vec<(DVec3, DVec3, u32, u32, u32)>,
            pts: &mut [(DVec3, u32)],
            first: u32,
        ) {
            let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            for &(q, _) in pts.iter() {
                lo = lo.min(q);
                hi = hi.max(q);
            }
            let me = nodes.len();
            nodes.push((lo, hi, u32::MAX, first, first + pts.len() as u32));
            if pts.len() <= 8 {
                return;
            }
            let axis = (hi - lo).max_position();
            let mid = pts.len() / 2;
            pts.select_nth_unstable_by(mid, |x, y| {
                x.0[axis].total_cmp(&y.0[axis]).then(x.1.cmp(&y.1))
            });
            let (l, r) = pts.split_at_mut(mid);
            split(nodes, l, first);
            nodes[me].2 = nodes.len() as u32;
            split(nodes, r, first + mid as u32);
        }
        split(&mut nodes, &mut points, 0);
        PointTree { nodes, points }
    }

    /// Appends `(t, id)` for every point within `tol` of the segment `a b` (`t` its parameter
    /// on the line through them).
    fn near_segment(&self, a: DVec3, b: DVec3, tol: f64, out: &mut Vec<(f64, u32)>) {
        if self.nodes.is_empty() {
            return;
        }
        let (slo, shi) = (a.min(b) - DVec3::splat(tol), a.max(b) + DVec3::splat(tol));
        let d = b - a;
        let len2 = d.length_squared();
        if len2 == 0.0 {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let (lo, hi, right, start, end) = self.nodes[n as usize];
            if lo.cmpgt(shi).any() || hi.cmplt(slo).any() {
                continue;
            }
            if right == u32::MAX {
                for &(q, id) in &self.points[start as usize..end as usize] {
                    let t = (q - a).dot(d) / len2;
                    if (q - (a + d * t)).length() <= tol {
                        out.push((t, id));
                    }
                }
            } else {
                stack.push(right);
                stack.push(n + 1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::icosphere;

    /// An icosphere with its top and a side window cut away: two holes.
    fn holed_sphere() -> TriMesh {
        let s = icosphere(1.0, 3).unwrap();
        let tris: Vec<[u32; 3]> = (0..s.num_triangles())
            .filter(|&t| {
                let c = s.triangle(t).iter().copied().sum::<Vec3>() / 3.0;
                c.y < 0.6 && !(c.x > 0.7 && c.z.abs() < 0.3 && c.y < 0.2)
            })
            .map(|t| s.triangles()[t])
            .collect();
        TriMesh::new(s.positions().to_vec(), tris).unwrap()
    }

    #[test]
    fn mesh_plus_caps_has_integer_winding_numbers() {
        let m = holed_sphere();
        let caps = Caps::build(&m).expect("open");
        assert_eq!(caps.num_parts(), 2);
        let both = TriMesh::concat(&[&m, caps.mesh()]).unwrap();
        let mut fractional = 0;
        for i in 0..400 {
            let f = |k: f32| ((i as f32 * k).fract() - 0.5) * 3.0;
            let p = Vec3::new(f(0.618_034), f(0.414_214), f(0.732_051));
            let w = winding_number_exact(&both, p);
            assert!((w - w.round()).abs() < 1e-9, "{p}: {w}");
            let ws = winding_number_exact(&m, p);
            if (ws - ws.round()).abs() > 1e-3 {
                fractional += 1;
            }
            // The bound holds where it is finite.
            let wc = caps.winding_number_exact(p).abs();
            assert!(wc <= caps.bound_in_box(p, p, 0.45) + 1e-12);
            assert!(wc <= caps.bound_in_box_by_parts(p, p) + 1e-12);
            let q = p + Vec3::splat(0.05);
            for t in [0.0f32, 0.3, 1.0] {
                let x = p + (q - p) * t;
                assert!(
                    caps.winding_number_exact(x).abs() <= caps.bound_in_box(p, q, 0.45) + 1e-12
                );
            }
        }
        assert!(fractional > 100, "{fractional}");
        assert!(Caps::build(&icosphere(1.0, 1).unwrap()).is_none());
    }

    /// A figure eight with a doubled edge: every copy of every edge lands in exactly one
    /// simple cycle, and each cycle is closed.
    #[test]
    fn a_one_cycle_splits_into_simple_cycles() {
        // 0 -> 1 -> 2 -> 0 and 0 -> 3 -> 4 -> 0 share vertex 0; 5 -> 6 twice, 6 -> 5 via 7 twice.
        let edges = [
            (0, 1, 1),
            (1, 2, 1),
            (2, 0, 1),
            (0, 3, 1),
            (3, 4, 1),
            (4, 0, 1),
            (5, 6, 2),
            (6, 7, 2),
            (7, 5, 2),
        ];
        let cycles = simple_cycles(&edges);
        let mut used: Vec<(u32, u32)> = Vec::new();
        for c in &cycles {
            let mut seen = c.clone();
            seen.sort_unstable();
            seen.dedup();
            assert_eq!(seen.len(), c.len(), "simple: {c:?}");
            used.extend((0..c.len()).map(|i| (c[i], c[(i + 1) % c.len()])));
        }
        used.sort_unstable();
        let mut want: Vec<(u32, u32)> = edges
            .iter()
            .flat_map(|&(u, v, m)| std::iter::repeat_n((u, v), m as usize))
            .collect();
        want.sort_unstable();
        assert_eq!(used, want);
        assert_eq!(cycles.len(), 4);
    }

    /// A sphere with a long thin slit along half a meridian: a cone from the middle of the
    /// slit's loop (inside the sphere) would span the half disc; the caps zip the slit shut
    /// instead, with about the slit's own area, and mesh plus caps is still closed.
    #[test]
    fn long_thin_gaps_are_zipped_not_coned() {
        let s = icosphere(1.0, 4).unwrap();
        let slit = |t: usize| {
            let c = s.triangle(t).iter().copied().sum::<Vec3>() / 3.0;
            c.z.abs() < 0.04 && c.x > 0.0
        };
        let (mut kept, mut removed) = (Vec::new(), 0.0);
        for t in 0..s.num_triangles() {
            if slit(t) {
                let [a, b, c] = s.triangle(t).map(Vec3::as_dvec3);
                removed += 0.5 * (b - a).cross(c - a).length();
            } else {
                kept.push(s.triangles()[t]);
            }
        }
        let m = TriMesh::new(s.positions().to_vec(), kept).unwrap();
        let caps = Caps::build(&m).expect("open");
        assert_eq!(caps.num_parts(), 1);
        let area = caps.mesh().surface_area();
        // The half disc a cone would take is pi / 2; the slit itself about 0.25.
        assert!(
            area < 1.5 * removed,
            "caps {area} against the slit's {removed}"
        );
        let both = TriMesh::concat(&[&m, caps.mesh()]).unwrap();
        for i in 0..300 {
            let f = |k: f32| ((i as f32 * k).fract() - 0.5) * 2.6;
            let p = Vec3::new(f(0.618_034), f(0.414_214), f(0.732_051));
            let w = winding_number_exact(&both, p);
            assert!((w - w.round()).abs() < 1e-9, "{p}: {w}");
            let wc = caps.winding_number_exact(p).abs();
            assert!(wc <= caps.bound_in_box(p, p, 0.45) + 1e-12);
        }
        // Half a unit from the slit the caps are bounded small: the cone reached there.
        let far = Vec3::new(0.3, 0.0, 0.5);
        assert!(caps.bound_in_box(far, far, 0.45) < 0.05);
    }

    /// The fine bounds within a brick near the caps hold the caps' exact winding number at
    /// every sample of their boxes, and they let some samples of such bricks off.
    #[test]
    fn fine_bounds_hold_and_refine_the_bricks_near_the_caps() {
        use crate::bake::sign::{CAP_BOUND, caps_bound_fine, caps_bound_over, fine_index};
        use crate::grid::GridSpec;
        use glam::UVec3;
        let m = holed_sphere();
        let caps = Caps::build(&m).expect("open");
        let spec = GridSpec::from_bounds_res(m.bounds(), 40, 2.0).unwrap();
        let d = spec.dims;
        let (mut near, mut freed) = (0, 0);
        for bz in 0..d.z.div_ceil(8) {
            for by in 0..d.y.div_ceil(8) {
                for bx in 0..d.x.div_ceil(8) {
                    let lo = UVec3::new(bx, by, bz) * 8;
                    let size = (lo + 8).min(d) - lo;
                    let coarse = caps_bound_over(&caps, &spec, lo, lo + size - 1);
                    if coarse < CAP_BOUND {
                        continue;
                    }
                    near += 1;
                    let fine = caps_bound_fine(&caps, &spec, lo, size, coarse);
                    for z in 0..size.z {
                        for y in 0..size.y {
                            for x in 0..size.x {
                                let o = UVec3::new(x, y, z);
                                let s = lo + o;
                                let p = spec.position(s.x, s.y, s.z);
                                let b = fine[fine_index(o)];
                                let w = caps.winding_number_exact(p).abs();
                                assert!(w <= b + 1e-12, "{p}: |w_caps| {w} above {b}");
                                freed += usize::from(b < CAP_BOUND);
                            }
                        }
                    }
                }
            }
        }
        assert!(near > 10, "{near} bricks near the caps");
        assert!(freed > 1000, "{freed} samples freed");
    }

    /// The band path's propagation between free-space regions: the integer `w_{S+C}` changes
    /// along a segment by exactly the signed crossings of mesh and caps. Checked against exact
    /// winding numbers on segments that cross the sphere, the caps, both or neither.
    #[test]
    fn crossings_of_mesh_and_caps_are_the_change_of_the_integer_winding_number() {
        let sdf = crate::query::MeshSdf::new(&holed_sphere(), crate::query::SignMethod::Winding);
        let caps = Caps::build(sdf.mesh()).expect("open");
        let both = TriMesh::concat(&[sdf.mesh(), caps.mesh()]).unwrap();
        let mut stack = Vec::new();
        let mut crossed = 0;
        for i in 0..300 {
            let f = |k: f32| ((i as f32 * k).fract() - 0.5) * 2.6;
            let a = Vec3::new(f(0.618_034), f(0.414_214), f(0.732_051));
            let b = Vec3::new(f(0.302_776), f(0.845_723), f(0.171_573));
            let c = sdf.segment_winding_change(a, b, &mut stack)
                + caps.segment_winding_change(a, b, &mut stack);
            let (wa, wb) = (
                winding_number_exact(&both, a).round(),
                winding_number_exact(&both, b).round(),
            );
            assert_eq!(wa - wb, f64::from(c), "{a} -> {b}");
            crossed += usize::from(c != 0);
        }
        assert!(crossed > 50, "{crossed}");
    }

    /// A unit cube whose front face has a vertex a hair off the middle of its bottom edge,
    /// which the bottom face does not share: a T-junction, the seam CAD exports are full of.
    fn cube_with_seam() -> TriMesh {
        let mut v: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
            .collect();
        // Corners 0..8 as x + 2y + 4z; the seam vertex 8 on edge 0-1.
        v.push(Vec3::new(0.5, 5e-5, 0.0));
        let quad = |a: u32, b: u32, c: u32, d: u32| [[a, b, c], [a, c, d]];
        let mut t: Vec<[u32; 3]> = Vec::new();
        for q in [
            quad(0, 2, 3, 1), // z = 0
            quad(4, 5, 7, 6), // z = 1
            quad(2, 6, 7, 3), // y = 1
            quad(0, 4, 6, 2), // x = 0
            quad(1, 3, 7, 5), // x = 1
        ] {
            t.extend(q);
        }
        // y = 0 through the seam vertex.
        t.extend([[0, 8, 4], [8, 5, 4], [8, 1, 5]]);
        TriMesh::new(v, t).unwrap()
    }

    #[test]
    fn seams_close_with_slivers_and_no_cone() {
        let m = cube_with_seam();
        let sdf = crate::query::MeshSdf::new(&m, crate::query::SignMethod::FastWinding);
        assert!(!sdf.is_closed(), "the seam leaves boundary edges");
        let caps = Caps::build(sdf.mesh()).expect("a seam is a boundary");
        // The seam's edge split at the T-vertex cancels against the front face's two edges:
        // one sliver, no apex (before, a cone over the three edges).
        assert_eq!(caps.num_parts(), 1);
        assert_eq!(caps.mesh().num_vertices(), 9);
        assert_eq!(caps.mesh().num_triangles(), 1);
        assert!(caps.mesh().surface_area() < 1e-4);
        let both = TriMesh::concat(&[sdf.mesh(), caps.mesh()]).unwrap();
        for i in 0..300 {
            let f = |k: f32| ((i as f32 * k).fract() - 0.5) * 1.6 + 0.5;
            let p = Vec3::new(f(0.618_034), f(0.414_214), f(0.732_051));
            let w = winding_number_exact(&both, p);
            assert!((w - w.round()).abs() < 1e-9, "{p}: {w}");
            // Away from the seam the caps reach nowhere.
            if (p - Vec3::new(0.5, 0.0, 0.0)).length() > 0.1 {
                assert!(caps.bound_in_box(p, p, 0.45) < 1e-3, "{p}");
            }
        }
    }

    #[test]
    fn touches_is_the_caps_distance_within_a_radius() {
        let m = holed_sphere();
        let caps = Caps::build(&m).expect("open");
        let cm = caps.mesh();
        let mut stack = Vec::new();
        let (mut near, mut far) = (0, 0);
        for i in 0..600 {
            let f = |k: f32| ((i as f32 * k).fract() - 0.5) * 2.4;
            let p = Vec3::new(f(0.618_034), f(0.414_214), f(0.732_051));
            // The slow twin: every cap triangle.
            let d2 = (0..cm.num_triangles())
                .map(|t| {
                    let [a, b, c] = cm.triangle(t);
                    closest_point_triangle(p, a, b, c).distance_squared
                })
                .fold(f32::INFINITY, f32::min);
            let r = 0.2;
            assert_eq!(caps.touches(p, r, &mut stack), d2 <= r * r, "{p}: {d2}");
            if d2 <= r * r { near += 1 } else { far += 1 }
        }
        assert!(near > 20 && far > 20, "{near} {far}");
        // On a cap: a corner of a cap triangle, and its centroid.
        let [a, b, c] = cm.triangle(0);
        assert!(caps.touches(a, 0.0, &mut stack));
        assert!(caps.touches((a + b + c) / 3.0, 1e-6, &mut stack));
    }

    /// The regions' `k` by opposite rays, with no winding tree of the mesh: the exact winding
    /// number of mesh plus caps, at points on and around both (on a cap, or nearer either than
    /// the rays' clearance, the region is left to its samples).
    #[test]
    fn regions_counted_by_rays_have_the_winding_number_of_mesh_plus_caps() {
        use crate::bake::sign::{CapRegion, ray_clearance};
        use crate::query::{MeshSdf, SignOptions};
        let m = holed_sphere();
        let sdf = MeshSdf::for_bake(&m, SignOptions::default());
        let caps = sdf.caps().expect("open");
        assert!(!sdf.winding_tree_built(), "left for first use");
        let both = TriMesh::concat(&[sdf.mesh(), caps.mesh()]).unwrap();
        let mut stack = Vec::new();
        let mut scratch = crate::query::QueryScratch::default();
        let (mut counted, mut left) = (0, 0);
        let cm = caps.mesh();
        let mut points: Vec<Vec3> = (0..500)
            .map(|i| {
                let f = |k: f32| ((i as f32 * k).fract() - 0.5) * 2.6;
                Vec3::new(f(0.618_034), f(0.414_214), f(0.732_051))
            })
            .collect();
        // On the caps, and a hair off them.
        let on = cm.num_triangles().min(40);
        for t in 0..on {
            let [a, b, c] = cm.triangle(t);
            let g = (a + b + c) / 3.0;
            points.extend([g, g * (1.0 + 1e-7), g * 1.01]);
        }
        for p in points {
            let mesh_d = sdf.closest_point(p, &mut scratch).distance_squared.sqrt();
            let cap_d = (0..cm.num_triangles())
                .map(|t| {
                    let [a, b, c] = cm.triangle(t);
                    closest_point_triangle(p, a, b, c).distance_squared.sqrt()
                })
                .fold(f32::INFINITY, f32::min);
            match CapRegion::at(&sdf, caps, p, mesh_d.min(cap_d), &mut stack) {
                CapRegion::K(k) => {
                    counted += 1;
                    let w = winding_number_exact(&both, p);
                    assert_eq!(k as f64, w.round(), "{p}: w = {w}");
                    assert!(mesh_d.min(cap_d) > ray_clearance(&sdf, p));
                }
                CapRegion::Direct => left += 1,
            }
        }
        assert!(counted > 450 && left >= 2 * on, "{counted} {left}");
        assert!(!sdf.winding_tree_built(), "no region needed it");
    }
}
