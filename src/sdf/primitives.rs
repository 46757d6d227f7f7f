//! Analytic primitives (sphere, cuboid, round box, torus, capsule, cylinder, plane), centred at
//! the origin; move them with the domain ops of [`super::ops`].
//!
//! Formulas follow Inigo Quilez, "distance functions" (iquilezles.org/articles/distfunctions),
//! and the names follow hg_sdf. Every type says whether its value is **Exact** (the Euclidean
//! signed distance) or a **Bound** (never larger in magnitude than the true distance). All of them
//! are 1-Lipschitz.

use glam::{Vec2, Vec3};

use super::Sdf;
use crate::aabb::Aabb;

/// A sphere of `radius` around the origin. **Exact.**
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Radius (positive).
    pub radius: f32,
}

/// A sphere of `radius` around the origin. **Exact.**
#[must_use]
pub fn sphere(radius: f32) -> Sphere {
    Sphere { radius }
}

impl Sdf for Sphere {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        p.length() - self.radius
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::new(
            Vec3::splat(-self.radius),
            Vec3::splat(self.radius),
        ))
    }
}

/// An axis-aligned box with half extents `half` around the origin (IQ's `sdBox`, the seed's
/// `sdBox`). **Exact** inside and outside: the exterior term is the distance to the nearest
/// face, edge or corner, the interior term is minus the distance to the nearest face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    /// Half the edge lengths (each positive).
    pub half: Vec3,
}

/// A box with half extents `half` (so `cuboid(Vec3::ONE)` is the cube `[-1, 1]^3`). **Exact.**
#[must_use]
pub fn cuboid(half: Vec3) -> Cuboid {
    Cuboid { half }
}

impl Sdf for Cuboid {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        let q = p.abs() - self.half;
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::new(-self.half, self.half))
    }
}

/// A box with half extents `half` whose edges and corners are rounded by `radius` (the rounded
/// shape still fits in the `half` box). **Exact.**
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundBox {
    /// Half the edge lengths of the outer box.
    pub half: Vec3,
    /// Rounding radius, at most the smallest half extent.
    pub radius: f32,
}

/// A rounded box: outer half extents `half`, rounding `radius`. **Exact.**
#[must_use]
pub fn round_box(half: Vec3, radius: f32) -> RoundBox {
    RoundBox { half, radius }
}

impl Sdf for RoundBox {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        let q = p.abs() - self.half + Vec3::splat(self.radius);
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0) - self.radius
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::new(-self.half, self.half))
    }
}

/// A torus around the y axis: the circle of radius `major` in the xz plane, thickened by
/// `minor`. **Exact.**
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torus {
    /// Radius of the centre circle.
    pub major: f32,
    /// Radius of the tube.
    pub minor: f32,
}

/// A torus around the y axis (ring radius `major`, tube radius `minor`). **Exact.**
#[must_use]
pub fn torus(major: f32, minor: f32) -> Torus {
    Torus { major, minor }
}

impl Sdf for Torus {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        let q = Vec2::new(Vec2::new(p.x, p.z).length() - self.major, p.y);
        q.length() - self.minor
    }
    fn bounds(&self) -> Option<Aabb> {
        let r = self.major + self.minor;
        Some(Aabb::new(
            Vec3::new(-r, -self.minor, -r),
            Vec3::new(r, self.minor, r),
        ))
    }
}

/// The segment `a..b` thickened by `radius`. **Exact.**
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// One end of the axis.
    pub a: Vec3,
    /// The other end of the axis.
    pub b: Vec3,
    /// Radius around the axis.
    pub radius: f32,
}

/// A capsule around the segment `a..b`. **Exact.**
#[must_use]
pub fn capsule(a: Vec3, b: Vec3, radius: f32) -> Capsule {
    Capsule { a, b, radius }
}

impl Sdf for Capsule {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        let pa = p - self.a;
        let ba = self.b - self.a;
        let len2 = ba.length_squared();
        // A degenerate segment is a sphere around `a`.
        let h = if len2 > 0.0 {
            (pa.dot(ba) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (pa - ba * h).length() - self.radius
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::new(self.a.min(self.b), self.a.max(self.b)).padded(self.radius))
    }
}

/// A capped cylinder around the y axis: `radius` around it, `half_height` above and below the
/// origin (IQ's `sdCappedCylinder`). **Exact.**
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// Radius around the y axis.
    pub radius: f32,
    /// Half the height along y.
    pub half_height: f32,
}

/// A capped cylinder around the y axis. **Exact.**
#[must_use]
pub fn cylinder(radius: f32, half_height: f32) -> Cylinder {
    Cylinder {
        radius,
        half_height,
    }
}

impl Sdf for Cylinder {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        let d = Vec2::new(Vec2::new(p.x, p.z).length(), p.y).abs()
            - Vec2::new(self.radius, self.half_height);
        d.max_element().min(0.0) + d.max(Vec2::ZERO).length()
    }
    fn bounds(&self) -> Option<Aabb> {
        let e = Vec3::new(self.radius, self.half_height, self.radius);
        Some(Aabb::new(-e, e))
    }
}

/// The half space `dot(p, normal) <= offset` (inside below the plane). **Exact.** Unbounded:
/// [`Sdf::bounds`] is `None`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal pointing out of the solid.
    pub normal: Vec3,
    /// Signed distance of the plane from the origin along `normal`.
    pub offset: f32,
}

/// The half space below the plane `dot(p, normal) = offset`. `normal` is normalised here (a zero
/// normal gives the plane `y = offset`).
#[must_use]
pub fn plane(normal: Vec3, offset: f32) -> Plane {
    Plane {
        normal: normal.try_normalize().unwrap_or(Vec3::Y),
        offset,
    }
}

impl Sdf for Plane {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        p.dot(self.normal) - self.offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force distance to a surface given as dense samples: the oracle for exactness.
    fn nearest(points: &[Vec3], p: Vec3) -> f32 {
        points
            .iter()
            .map(|q| (*q - p).length())
            .fold(f32::INFINITY, f32::min)
    }

    #[test]
    fn cuboid_is_exact_outside_and_inside() {
        let b = cuboid(Vec3::new(1.0, 0.5, 0.25));
        // Corner region: distance to the corner.
        let p = Vec3::new(2.0, 1.5, 1.25);
        assert!((b.distance(p) - 3f32.sqrt()).abs() < 1e-6);
        // Inside: minus the distance to the nearest face (z face at 0.25).
        assert!((b.distance(Vec3::new(0.1, 0.1, 0.0)) + 0.25).abs() < 1e-6);
    }

    #[test]
    fn torus_and_cylinder_match_a_sampled_surface() {
        // Sample each surface densely and compare the field to the nearest sample.
        let t = torus(1.0, 0.25);
        let c = cylinder(0.5, 0.75);
        let mut ts = Vec::new();
        let mut cs = Vec::new();
        let n = 200;
        for i in 0..n {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            for j in 0..n {
                let b = j as f32 / n as f32 * std::f32::consts::TAU;
                let r = 1.0 + 0.25 * b.cos();
                ts.push(Vec3::new(r * a.cos(), 0.25 * b.sin(), r * a.sin()));
                // Cylinder side, caps.
                let y = -0.75 + 1.5 * j as f32 / (n - 1) as f32;
                cs.push(Vec3::new(0.5 * a.cos(), y, 0.5 * a.sin()));
                let rr = 0.5 * j as f32 / (n - 1) as f32;
                cs.push(Vec3::new(rr * a.cos(), 0.75, rr * a.sin()));
                cs.push(Vec3::new(rr * a.cos(), -0.75, rr * a.sin()));
            }
        }
        for p in [
            Vec3::new(2.0, 0.3, 0.1),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.3, -1.2, 0.8),
        ] {
            assert!(
                (t.distance(p) - nearest(&ts, p)).abs() < 0.01,
                "torus at {p}"
            );
            assert!((c.distance(p) - nearest(&cs, p)).abs() < 0.01, "cyl at {p}");
        }
    }

    #[test]
    fn capsule_round_box_and_plane() {
        let c = capsule(Vec3::ZERO, Vec3::X * 2.0, 0.5);
        assert!((c.distance(Vec3::new(1.0, 1.5, 0.0)) - 1.0).abs() < 1e-6);
        assert!((c.distance(Vec3::new(-1.0, 0.0, 0.0)) - 0.5).abs() < 1e-6);
        let r = round_box(Vec3::ONE, 0.25);
        // Face centre is on the surface; the corner is rounded off.
        assert!(r.distance(Vec3::X).abs() < 1e-6);
        assert!((r.distance(Vec3::ONE) - (0.25 * 3f32.sqrt() - 0.25)).abs() < 1e-6);
        let p = plane(Vec3::new(0.0, 2.0, 0.0), 0.5);
        assert!((p.distance(Vec3::new(3.0, 2.0, -1.0)) - 1.5).abs() < 1e-6);
        assert!(p.bounds().is_none());
    }
}
