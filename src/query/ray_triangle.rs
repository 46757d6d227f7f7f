//! Watertight ray-triangle intersection (Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2013), used for crossing counts: a ray through a shared edge or vertex of
//! a closed mesh is counted exactly once, never zero or two times.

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
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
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
