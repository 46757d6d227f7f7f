//! Generalized winding numbers (Jacobson, Kavan and Sorkine-Hornung 2013): exact, as a sum of
//! solid angles (Van Oosterom and Strackee 1983), and fast, by the hierarchical far-field
//! expansion of Barill, Dickson, Schmidt, Levin and Jacobson, "Fast Winding Numbers for Soups
//! and Clouds" (SIGGRAPH 2018).
//!
//! For a closed, outward-oriented mesh the winding number is 1 inside and 0 outside; for an
//! open or messy one it varies smoothly off the surface and jumps by 1 across it, and
//! `w > 0.5` is the robust inside test.
//!
//! The fast version stores, per BVH node, the area-weighted moments of its triangles about
//! their area centroid (order 0, 1 and 2 of the Taylor expansion of the dipole kernel) and the
//! radius of the ball around that centroid holding every corner. A node is replaced by its
//! expansion when the query is farther than `beta * radius` from the centroid; otherwise its
//! children are visited, down to exact solid angles at the leaves. Near the surface it is
//! therefore exactly the exact sum over the nearby triangles.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::bvh::MeshBvh;
use crate::mesh::TriMesh;

const INV_4PI: f64 = 1.0 / (4.0 * std::f64::consts::PI);

/// Signed solid angle of triangle `(a, b, c)` seen from `p`, in steradians (positive when the
/// triangle winds counter-clockwise seen from `p`... i.e. `p` is behind its normal). Van Oosterom
/// and Strackee's formula, in f64; 0 for a point on the triangle's plane outside it, and for
/// degenerate triangles.
#[must_use]
#[inline]
pub fn solid_angle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let a = a.as_dvec3() - p.as_dvec3();
    let b = b.as_dvec3() - p.as_dvec3();
    let c = c.as_dvec3() - p.as_dvec3();
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let det = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    if det == 0.0 && den >= 0.0 {
        return 0.0;
    }
    2.0 * det.atan2(den)
}

/// Exact winding number of `mesh` at `p`: the sum of all solid angles over 4 pi. Cost O(triangles);
/// the oracle for [`FastWinding`].
#[must_use]
pub fn winding_number_exact(mesh: &TriMesh, p: Vec3) -> f64 {
    let mut s = 0.0;
    for t in 0..mesh.num_triangles() {
        let [a, b, c] = mesh.triangle(t);
        s += solid_angle(p, a, b, c);
    }
    s * INV_4PI
}

/// Far-field data of one BVH node.
#[derive(Clone, Copy, Debug)]
struct NodeMoments {
    /// Area-weighted centroid of the node's triangles.
    center: DVec3,
    /// Radius around `center` holding every corner.
    radius: f64,
    /// Order 0: sum of area-weighted normals `sum a_t n_t`.
    n: DVec3,
    /// Order 1: `sum_t a_t n_t (c_t - center)^T`, row i = normal component i.
    m1: [DVec3; 3],
    /// Order 2: `sum_t n_t,i * integral over t of (x - center)(x - center)^T`, symmetric 3x3
    /// per normal component, stored as (xx, yy, zz, xy, xz, yz).
    m2: [[f64; 6]; 3],
}

/// The hierarchical approximation of the winding number (Barill et al. 2018) over a
/// [`MeshBvh`].
#[derive(Clone, Debug)]
pub struct FastWinding {
    moments: Vec<NodeMoments>,
    /// Accuracy parameter: a node is expanded when the query is farther than `beta * radius`.
    pub beta: f64,
    /// Expansion order, 0 to 2.
    pub order: u8,
}

/// Default `beta` (Barill et al. use 2).
pub const DEFAULT_BETA: f64 = 2.0;

impl FastWinding {
    /// Per-node moments for `bvh` (computed in parallel, in f64).
    #[must_use]
    pub fn build(bvh: &MeshBvh) -> FastWinding {
        let moments = bvh
            .nodes
            .par_iter()
            .map(|n| node_moments(&bvh.tris[n.start as usize..n.end as usize]))
            .collect();
        FastWinding {
            moments,
            beta: DEFAULT_BETA,
            order: 2,
        }
    }

    /// Approximate winding number at `p`. Exact (up to rounding) where every node near `p` is
    /// opened down to its triangles, i.e. within `beta * radius` of every leaf centroid.
    #[must_use]
    pub fn winding_number(&self, bvh: &MeshBvh, p: Vec3, stack: &mut Vec<u32>) -> f64 {
        let q = p.as_dvec3();
        let mut sum = 0.0;
        stack.clear();
        stack.push(0);
        while let Some(n) = stack.pop() {
            let m = &self.moments[n as usize];
            let r = m.center - q;
            let d2 = r.length_squared();
            if d2 > (self.beta * m.radius).powi(2) {
                sum += self.expansion(m, r, d2);
                continue;
            }
            let node = bvh.nodes[n as usize];
            if node.is_leaf() {
                for t in node.start..node.end {
                    let [a, b, c] = bvh.tris[t as usize];
                    sum += solid_angle(p, a, b, c) * INV_4PI;
                }
            } else {
                stack.push(node.right);
                stack.push(n + 1);
            }
        }
        sum
    }

    /// Taylor expansion of `sum_t integral_t F(x - q) . n_t dA` about the node centre, with
    /// `F(r) = r / (4 pi |r|^3)` and `r = center - q`.
    #[inline]
    fn expansion(&self, m: &NodeMoments, r: DVec3, d2: f64) -> f64 {
        let inv = 1.0 / d2.sqrt();
        let inv2 = inv * inv;
        let inv3 = inv2 * inv;
        // Order 0: F(r) . N.
        let mut w = r.dot(m.n) * inv3;
        if self.order >= 1 {
            // Order 1: J : M1 with J_ij = (delta_ij - 3 r_i r_j / |r|^2) / |r|^3.
            let mut s = 0.0;
            for i in 0..3 {
                s += m.m1[i][i];
                s -= 3.0 * r[i] * r.dot(m.m1[i]) * inv2;
            }
            w += s * inv3;
        }
        if self.order >= 2 {
            // Order 2: 1/2 H : M2 with
            // H_ijk = -3 (d_ij r_k + d_ik r_j + d_jk r_i) / |r|^5 + 15 r_i r_j r_k / |r|^7.
            let inv5 = inv3 * inv2;
            let mut lin = 0.0; // sum_i [2 (M2_i r)_i + r_i tr(M2_i)]
            let mut cub = 0.0; // sum_i r_i r^T M2_i r
            for i in 0..3 {
                let s = &m.m2[i];
                let mr = DVec3::new(
                    s[0] * r.x + s[3] * r.y + s[4] * r.z,
                    s[3] * r.x + s[1] * r.y + s[5] * r.z,
                    s[4] * r.x + s[5] * r.y + s[2] * r.z,
                );
                lin += 2.0 * mr[i] + r[i] * (s[0] + s[1] + s[2]);
                cub += r[i] * r.dot(mr);
            }
            w += 0.5 * (-3.0 * lin * inv5 + 15.0 * cub * inv5 * inv2);
        }
        w * INV_4PI
    }
}

fn node_moments(tris: &[[Vec3; 3]]) -> NodeMoments {
    let mut area_sum = 0.0;
    let mut centroid = DVec3::ZERO;
    let mut n = DVec3::ZERO;
    for t in tris {
        let [a, b, c] = t.map(|v| v.as_dvec3());
        let an = 0.5 * (b - a).cross(c - a); // area-weighted normal
        let area = an.length();
        area_sum += area;
        centroid += area * (a + b + c) / 3.0;
        n += an;
    }
    let center = if area_sum > 0.0 {
        centroid / area_sum
    } else {
        // All degenerate: any point of the set works; the moments are all zero.
        tris[0][0].as_dvec3()
    };
    let mut radius: f64 = 0.0;
    let mut m1 = [DVec3::ZERO; 3];
    let mut m2 = [[0.0f64; 6]; 3];
    for t in tris {
        let [a, b, c] = t.map(|v| v.as_dvec3() - center);
        radius = radius.max(a.length()).max(b.length()).max(c.length());
        let an = 0.5 * (b - a).cross(c - a);
        let area = an.length();
        if area == 0.0 {
            continue;
        }
        let ct = (a + b + c) / 3.0;
        // integral over the triangle of x x^T = area / 12 * (sum_v v v^T + 9 c c^T).
        let outer = |u: DVec3| {
            [
                u.x * u.x,
                u.y * u.y,
                u.z * u.z,
                u.x * u.y,
                u.x * u.z,
                u.y * u.z,
            ]
        };
        let (oa, ob, oc, occ) = (outer(a), outer(b), outer(c), outer(ct));
        let mut sxx = [0.0; 6];
        for k in 0..6 {
            sxx[k] = (oa[k] + ob[k] + oc[k] + 9.0 * occ[k]) / 12.0;
        }
        for i in 0..3 {
            m1[i] += an[i] * ct;
            for k in 0..6 {
                // an[i] = area * n_i, and the integral carries the area factor.
                m2[i][k] += an[i] * sxx[k];
            }
        }
    }
    NodeMoments {
        center,
        radius,
        n,
        m1,
        m2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::mesh::test_octahedron as octahedron;

    #[test]
    fn closed_mesh_winding_is_one_inside_zero_outside() {
        let m = octahedron();
        assert!(m.signed_volume() > 0.0);
        assert!((winding_number_exact(&m, Vec3::splat(0.1)) - 1.0).abs() < 1e-12);
        assert!(winding_number_exact(&m, Vec3::splat(2.0)).abs() < 1e-12);
        assert!((winding_number_exact(&m.flipped(), Vec3::ZERO) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn solid_angle_of_a_face_seen_from_the_centre_of_a_cube_is_a_sixth_of_the_sphere() {
        let (a, b, c, d) = (
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(-1.0, 1.0, 1.0),
        );
        let s = solid_angle(Vec3::ZERO, a, b, c) + solid_angle(Vec3::ZERO, a, c, d);
        assert!(
            (s.abs() - 4.0 * std::f64::consts::PI / 6.0).abs() < 1e-12,
            "{s}"
        );
    }
}
