//! Exact closest point on a mesh: best-first descent of the [`MeshBvh`], nearer child first,
//! pruned by the best distance found so far (obvhs ships no nearest query). The brute-force
//! twin [`closest_point_mesh_brute`] is the oracle the tests compare against.

use glam::Vec3;

use super::bvh::MeshBvh;
use super::closest_point_triangle::{Feature, closest_point_triangle};
use crate::mesh::TriMesh;

/// The closest point of a mesh to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshClosest {
    /// The closest point on the surface.
    pub point: Vec3,
    /// Squared distance from the query point to `point`.
    pub distance_squared: f32,
    /// Index of the triangle `point` lies on (in the mesh's own numbering).
    pub triangle: u32,
    /// Which feature of that triangle.
    pub feature: Feature,
}

impl MeshClosest {
    /// Distance from the query point to `point` (infinite when `distance_squared` overflowed,
    /// beyond about 1.8e19; [`MeshClosest::distance_from`] has the finite value there).
    #[must_use]
    pub fn distance(&self) -> f32 {
        self.distance_squared.sqrt()
    }

    /// Distance from `p` (the query point) to `point`, computed in f64: finite wherever the
    /// distance itself is, also where its square overflows f32.
    #[must_use]
    pub fn distance_from(&self, p: Vec3) -> f32 {
        (p.as_dvec3() - self.point.as_dvec3()).length() as f32
    }
}

/// Reusable traversal stack, so repeated queries do not allocate. It grows as needed: degenerate
/// inputs can make trees very deep.
#[derive(Default, Debug)]
pub struct QueryScratch {
    stack: Vec<(u32, f32)>,
}

/// Counters for one query (for measuring traversal cost).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QueryStats {
    /// Nodes whose bounds were tested.
    pub nodes: u32,
    /// Triangles tested exactly.
    pub triangles: u32,
}

impl MeshBvh {
    /// Closest point of the mesh to `p`.
    ///
    /// Squared distances are f32, so beyond about 1.8e19 (`sqrt(f32::MAX)`) from the mesh they
    /// overflow and no triangle is "closer than infinity": the closest triangle is then found
    /// on coordinates scaled by a power of two ([`MeshBvh::closest_point_far`]), with an
    /// infinite `distance_squared` (use [`MeshClosest::distance_from`]). This once panicked:
    /// `sdfbake query` with a point at 1e20.
    #[must_use]
    pub fn closest_point(&self, p: Vec3, scratch: &mut QueryScratch) -> MeshClosest {
        self.closest_point_within(p, f32::INFINITY, scratch, &mut QueryStats::default())
            .unwrap_or_else(|| self.closest_point_far(p))
    }

    /// Closest point for a `p` whose squared distances to the mesh overflow f32: every
    /// triangle is tested (this path is only taken that far out) on coordinates scaled by a
    /// power of two, which is exact, so the nearest triangle and its feature are right. The
    /// point is scaled back; `distance_squared` is the true value rounded to f32, i.e.
    /// infinite when it is beyond the f32 range ([`MeshClosest::distance_from`] gives the
    /// distance).
    #[cold]
    #[must_use]
    pub fn closest_point_far(&self, p: Vec3) -> MeshClosest {
        let m = self
            .tris
            .iter()
            .flatten()
            .fold(p.abs().max_element(), |m, v| m.max(v.abs().max_element()));
        // m * s is at most 2: coordinates scaled into a range where squares cannot overflow.
        let e = (m.log2().ceil() as i32).clamp(0, 126);
        let s = 2f32.powi(-e);
        let mut best: Option<(usize, super::closest_point_triangle::TriangleClosest)> = None;
        for (t, &[a, b, c]) in self.tris.iter().enumerate() {
            let r = closest_point_triangle(p * s, a * s, b * s, c * s);
            if best.is_none_or(|(_, b)| r.distance_squared < b.distance_squared) {
                best = Some((t, r));
            }
        }
        let (t, r) = best.expect("a mesh has at least one triangle");
        let d = f64::from(r.distance_squared).sqrt() / f64::from(s);
        MeshClosest {
            point: r.point / s,
            distance_squared: (d * d) as f32,
            triangle: self.tri_ids[t],
            feature: r.feature,
        }
    }

    /// Closest point of the mesh to `p` if one is strictly closer than `sqrt(max_d2)`, else
    /// `None`. A good bound (e.g. a neighbour's distance plus the spacing) prunes most of the
    /// tree. `stats` accumulates traversal counts.
    #[must_use]
    pub fn closest_point_within(
        &self,
        p: Vec3,
        max_d2: f32,
        scratch: &mut QueryScratch,
        stats: &mut QueryStats,
    ) -> Option<MeshClosest> {
        let mut best_d2 = max_d2;
        let mut best: Option<(u32, super::closest_point_triangle::TriangleClosest)> = None;
        let stack = &mut scratch.stack;
        stack.clear();
        stats.nodes += 1;
        let root_lb = self.node_distance_squared(0, p);
        if root_lb < best_d2 {
            stack.push((0, root_lb));
        }
        while let Some((n, lb)) = stack.pop() {
            if lb >= best_d2 {
                continue;
            }
            let node = self.nodes[n as usize];
            if node.is_leaf() {
                for t in node.start..node.end {
                    let [a, b, c] = self.tris[t as usize];
                    stats.triangles += 1;
                    let r = closest_point_triangle(p, a, b, c);
                    // Ties go to the lowest tree index: the closest triangle (and point) then
                    // does not depend on the order the tree is walked in.
                    let tie = r.distance_squared == best_d2 && best.is_some_and(|(bt, _)| t < bt);
                    if r.distance_squared < best_d2 || tie {
                        best_d2 = r.distance_squared;
                        best = Some((t, r));
                    }
                }
            } else {
                let (l, r) = (n + 1, node.right);
                stats.nodes += 2;
                let dl = self.node_distance_squared(l as usize, p);
                let dr = self.node_distance_squared(r as usize, p);
                // Push the farther child first so the nearer one is popped next.
                let (near, dn, far, df) = if dl <= dr {
                    (l, dl, r, dr)
                } else {
                    (r, dr, l, dl)
                };
                if df < best_d2 {
                    stack.push((far, df));
                }
                if dn < best_d2 {
                    stack.push((near, dn));
                }
            }
        }
        best.map(|(t, r)| MeshClosest {
            point: r.point,
            distance_squared: r.distance_squared,
            triangle: self.tri_ids[t as usize],
            feature: r.feature,
        })
    }
}

/// Closest point by testing every triangle: the slow, obviously right twin of
/// [`MeshBvh::closest_point`]. Ties go to the lowest triangle index.
#[must_use]
pub fn closest_point_mesh_brute(mesh: &TriMesh, p: Vec3) -> MeshClosest {
    let mut best = MeshClosest {
        point: Vec3::ZERO,
        distance_squared: f32::INFINITY,
        triangle: 0,
        feature: Feature::Face,
    };
    for t in 0..mesh.num_triangles() {
        let [a, b, c] = mesh.triangle(t);
        let r = closest_point_triangle(p, a, b, c);
        if r.distance_squared < best.distance_squared {
            best = MeshClosest {
                point: r.point,
                distance_squared: r.distance_squared,
                triangle: t as u32,
                feature: r.feature,
            };
        }
    }
    best
}
