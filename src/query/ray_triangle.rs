//! Watertight ray-triangle intersection (Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2013), used for crossing counts: a ray through a shared edge or vertex of
//! a closed mesh is counted exactly once, never zero or two times.
//!
//! Watertightness alone only rules out zero: a ray exactly through an edge makes an edge
//! function zero in both triangles, and both report the hit. Ties are therefore broken by a
//! top-left rule, as rasterisers do: a point on an edge belongs to the triangle for which that
//! edge, in the triangle's own winding as seen along the ray, points into a fixed half-plane of
//! directions. Two triangles sharing the edge with consistent orientation run it in opposite
//! directions, so exactly one owns it; around a vertex the owned directions switch once, so
//! exactly one triangle of a fan owns the vertex. At a fold (the ray grazing a silhouette edge)
//! both triangles or neither own it, an even count, as a tangent touch should be. Rays exactly
//! through edges are rare near the origin but common far from it, where sample and vertex
//! coordinates share the coarse f32 lattice (at 1e5, one in eight scanlines of a bake ran
//! through a vertex or edge and was counted twice).

use glam::Vec3;

/// Precomputed shear for one ray direction.
#[derive(Clone, Copy, Debug)]
pub struct RayShear {
    origin: Vec3,
    dir: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl RayShear {
    /// Shear for a ray from `origin` along `dir` (any non-zero length).
    #[must_use]
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        let a = dir.abs();
        // The longest axis, the first of equals (x before y before z).
        let kz = a.max_position();
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        RayShear {
            origin,
            dir,
            kx,
            ky,
            kz,
            sx: dir[kx] / dir[kz],
            sy: dir[ky] / dir[kz],
            sz: 1.0 / dir[kz],
        }
    }

    /// Crossing of the triangle by the ray at a parameter `t > 0` (in units of `dir`), with its
    /// contribution to the winding number *at the ray origin*: `+1` when the ray runs along the
    /// normal `(b-a)x(c-a)` (leaving an outward mesh, so the origin is one level further in),
    /// `-1` against it. `None` for no hit, a hit at `t <= 0`, or a ray in the triangle's plane.
    /// Summed over a whole ray to infinity, the contributions are the winding number of a
    /// closed mesh at the origin.
    #[must_use]
    #[inline]
    pub fn crossing(&self, a: Vec3, b: Vec3, c: Vec3) -> Option<(f32, i32)> {
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let (pa, pb, pc) = (a - self.origin, b - self.origin, c - self.origin);
        let ax = pa[kx] - self.sx * pa[kz];
        let ay = pa[ky] - self.sy * pa[kz];
        let bx = pb[kx] - self.sx * pb[kz];
        let by = pb[ky] - self.sy * pb[kz];
        let cx = pc[kx] - self.sx * pc[kz];
        let cy = pc[ky] - self.sy * pc[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // Edge cases are decided in double precision, as the paper prescribes.
            let d = |x: f32| x as f64;
            u = (d(cx) * d(by) - d(cy) * d(bx)) as f32;
            v = (d(ax) * d(cy) - d(ay) * d(cx)) as f32;
            w = (d(bx) * d(ay) - d(by) * d(ax)) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // On an edge or a vertex: keep the hit only where this triangle owns every edge
            // through the ray (see the module docs). u, v and w belong to the edges b -> c,
            // c -> a and a -> b; a triangle seen the other way round (det < 0) runs them
            // backwards.
            let s = if det > 0.0 { 1.0 } else { -1.0 };
            let owned = |px: f32, py: f32, qx: f32, qy: f32| {
                // Differences of two f32 are exact in f64.
                let dx = s * (f64::from(qx) - f64::from(px));
                let dy = s * (f64::from(qy) - f64::from(py));
                dy > 0.0 || (dy == 0.0 && dx > 0.0)
            };
            if (u == 0.0 && !owned(bx, by, cx, cy))
                || (v == 0.0 && !owned(cx, cy, ax, ay))
                || (w == 0.0 && !owned(ax, ay, bx, by))
            {
                return None;
            }
        }
        let az = self.sz * pa[kz];
        let bz = self.sz * pb[kz];
        let cz = self.sz * pc[kz];
        let t = u * az + v * bz + w * cz;
        let t = t / det;
        if t.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let n_dot_d = (b - a)
            .as_dvec3()
            .cross((c - a).as_dvec3())
            .dot(self.dir.as_dvec3());
        Some((t, if n_dot_d > 0.0 { 1 } else { -1 }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Crossings of the ray from `o` along `d` with every triangle of a fan of `n` triangles
    /// around a vertex at `v` (a flat or folded cone, consistently wound).
    fn fan_hits(o: Vec3, d: Vec3, centre: Vec3, rim: &[Vec3]) -> Vec<(f32, i32)> {
        let r = RayShear::new(o, d);
        (0..rim.len())
            .filter_map(|i| r.crossing(centre, rim[i], rim[(i + 1) % rim.len()]))
            .collect()
    }

    #[test]
    fn rays_through_shared_edges_and_vertices_count_once() {
        // A square fan around the origin in the z = 0 plane, with coordinates that make the
        // ray along z pass exactly through the vertex, and through edge midpoints.
        let rim = [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
        ];
        for d in [Vec3::Z, -Vec3::Z] {
            let o = -d;
            // Through the vertex: once, whichever way the ray runs.
            assert_eq!(fan_hits(o, d, Vec3::ZERO, &rim).len(), 1, "vertex, dir {d}");
            // Through the inner edges (x = 0.5 on the edge to (1, 0, 0), and the others).
            for p in [
                Vec3::new(0.5, 0.0, 0.0),
                Vec3::new(0.0, 0.5, 0.0),
                Vec3::new(-0.5, 0.0, 0.0),
                Vec3::new(0.0, -0.5, 0.0),
            ] {
                assert_eq!(
                    fan_hits(p + o, d, Vec3::ZERO, &rim).len(),
                    1,
                    "edge at {p}, dir {d}"
                );
            }
            // Inside a triangle and outside the fan as before.
            assert_eq!(
                fan_hits(Vec3::new(0.2, 0.3, 0.0) + o, d, Vec3::ZERO, &rim).len(),
                1
            );
            assert_eq!(
                fan_hits(Vec3::new(2.0, 0.3, 0.0) + o, d, Vec3::ZERO, &rim).len(),
                0
            );
        }
        // A fold: a tent whose ridge (along y at x = 0, z = 1) the ray along x grazes from
        // above the slopes. Both faces lie on the same side of the ridge as the ray sees them,
        // so the ray touches the surface without crossing it: 0 or 2 hits, never 1.
        let (p, q) = (Vec3::new(0.0, -1.0, 1.0), Vec3::new(0.0, 1.0, 1.0));
        let left = Vec3::new(1.0, 0.0, 0.0);
        let right = Vec3::new(-1.0, 0.0, 0.0);
        let r = RayShear::new(Vec3::new(-2.0, 0.0, 1.0), Vec3::X);
        let n = [r.crossing(p, q, left), r.crossing(q, p, right)]
            .iter()
            .flatten()
            .count();
        assert!(n.is_multiple_of(2), "{n} hits at a fold");
        // The same tent crossed through its ridge (slopes on opposite sides): once.
        let up = Vec3::new(1.0, 0.0, 2.0);
        let n = [r.crossing(p, q, left), r.crossing(q, p, up)]
            .iter()
            .flatten()
            .count();
        assert_eq!(n, 1, "through a ridge");
    }
}
