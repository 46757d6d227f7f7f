//! Exact closest point on one triangle (Ericson, *Real-Time Collision Detection*, 5.1.5).
//!
//! Everything is computed relative to the triangle's first corner, so points and triangles far
//! from the origin lose no more precision than the triangle's own size allows. Degenerate
//! triangles (repeated corners, collinear corners, zero area) are handled explicitly: their
//! closest point is the closest point of their three edges.

use glam::Vec3;

/// Which part of a triangle the closest point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Feature {
    /// Corner `0`, `1` or `2`.
    Vertex(u8),
    /// Edge `i` runs from corner `i` to corner `(i + 1) % 3`.
    Edge(u8),
    /// The interior of the face.
    Face,
}

/// The closest point of a triangle to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleClosest {
    /// The closest point on the triangle.
    pub point: Vec3,
    /// Squared distance from the query point to `point`.
    pub distance_squared: f32,
    /// The feature `point` lies on.
    pub feature: Feature,
}

/// Closest point on triangle `(a, b, c)` to `p`. Total: any finite input gives a finite answer,
/// including degenerate triangles.
#[must_use]
#[inline]
pub fn closest_point_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> TriangleClosest {
    let ab = b - a;
    let ac = c - a;
    let n = ab.cross(ac);
    // A triangle whose area is tiny compared with its edges has no reliable face region: the
    // barycentric divisions below would amplify rounding. Its closest point is on an edge.
    let scale = ab.length_squared().max(ac.length_squared());
    if n.length_squared() <= 1e-12 * scale * scale {
        return closest_point_degenerate(p, a, b, c);
    }
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return at(a, ap, Vec3::ZERO, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return at(b, bp, Vec3::ZERO, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return at(a, ap, v * ab, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return at(c, cp, Vec3::ZERO, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return at(a, ap, w * ac, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return at(b, bp, w * (c - b), Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    // Distance to the face: project on the normal, which is better conditioned than
    // |p - (a + v ab + w ac)| for points far above a small triangle.
    let h = ap.dot(n);
    TriangleClosest {
        point: a + (ab * v + ac * w),
        distance_squared: h * h / n.length_squared(),
        feature: Feature::Face,
    }
}

/// A result from a corner `origin`, the query relative to it (`rel = p - origin`) and the
/// closest point relative to it (`off`). The distance comes from the relative vectors, so it
/// keeps full precision even where the absolute closest point rounds (far from the origin).
#[inline]
fn at(origin: Vec3, rel: Vec3, off: Vec3, feature: Feature) -> TriangleClosest {
    TriangleClosest {
        point: origin + off,
        distance_squared: (rel - off).length_squared(),
        feature,
    }
}

/// Closest point on segment `[a, b]` and its parameter in `[0, 1]` (0 for a zero-length segment).
#[must_use]
#[inline]
pub fn closest_point_segment(p: Vec3, a: Vec3, b: Vec3) -> (Vec3, f32) {
    let ab = b - a;
    let l2 = ab.length_squared();
    if l2 <= 0.0 {
        return (a, 0.0);
    }
    let t = ((p - a).dot(ab) / l2).clamp(0.0, 1.0);
    (a + t * ab, t)
}

#[cold]
fn closest_point_degenerate(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> TriangleClosest {
    let corners = [a, b, c];
    let mut best = at(a, p - a, Vec3::ZERO, Feature::Vertex(0));
    for i in 0..3u8 {
        let (s, e) = (corners[i as usize], corners[(i as usize + 1) % 3]);
        let (off, t) = closest_point_segment(p - s, Vec3::ZERO, e - s);
        let feature = if t <= 0.0 {
            Feature::Vertex(i)
        } else if t >= 1.0 {
            Feature::Vertex((i + 1) % 3)
        } else {
            Feature::Edge(i)
        };
        let cand = at(s, p - s, off, feature);
        if cand.distance_squared < best.distance_squared {
            best = cand;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The obvious oracle, in f64: project on the plane; if the projection is inside, that is the
    /// answer, else the best of the three edges.
    fn oracle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f64 {
        let (p, a, b, c) = (p.as_dvec3(), a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
        let seg = |s: DVec3, e: DVec3| {
            let d = e - s;
            let t = if d.length_squared() > 0.0 {
                ((p - s).dot(d) / d.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p - (s + t * d)).length()
        };
        let edges = seg(a, b).min(seg(b, c)).min(seg(c, a));
        let n = (b - a).cross(c - a);
        if n.length_squared() == 0.0 {
            return edges;
        }
        let q = p - n * ((p - a).dot(n) / n.length_squared());
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(s, e)| (e - s).cross(q - s).dot(n) >= 0.0);
        if inside { (p - q).length() } else { edges }
    }

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        }
        fn v(&mut self) -> Vec3 {
            Vec3::new(self.next(), self.next(), self.next())
        }
    }

    #[test]
    fn matches_projection_oracle_on_random_triangles() {
        let mut r = Lcg(7);
        for _ in 0..20000 {
            let (a, b, c, p) = (r.v(), r.v(), r.v(), r.v() * 2.0);
            let got = closest_point_triangle(p, a, b, c);
            let want = oracle(p, a, b, c);
            assert!(
                (got.distance_squared.sqrt() as f64 - want).abs() < 1e-5,
                "p {p} tri {a} {b} {c}: {} vs {want}",
                got.distance_squared.sqrt()
            );
            // The reported point is on the triangle's plane region and at the reported distance.
            assert!(((got.point - p).length_squared() - got.distance_squared).abs() < 1e-4);
        }
    }

    #[test]
    fn features_are_reported() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        assert_eq!(
            closest_point_triangle(Vec3::new(-1.0, -1.0, 0.0), a, b, c).feature,
            Feature::Vertex(0)
        );
        assert_eq!(
            closest_point_triangle(Vec3::new(2.0, -0.1, 0.0), a, b, c).feature,
            Feature::Vertex(1)
        );
        assert_eq!(
            closest_point_triangle(Vec3::new(-0.1, 2.0, 1.0), a, b, c).feature,
            Feature::Vertex(2)
        );
        assert_eq!(
            closest_point_triangle(Vec3::new(0.5, -1.0, 0.0), a, b, c).feature,
            Feature::Edge(0)
        );
        assert_eq!(
            closest_point_triangle(Vec3::new(1.0, 1.0, 0.0), a, b, c).feature,
            Feature::Edge(1)
        );
        assert_eq!(
            closest_point_triangle(Vec3::new(-1.0, 0.5, 0.0), a, b, c).feature,
            Feature::Edge(2)
        );
        let f = closest_point_triangle(Vec3::new(0.2, 0.2, 3.0), a, b, c);
        assert_eq!(f.feature, Feature::Face);
        assert_eq!(f.distance_squared, 9.0);
    }

    #[test]
    fn points_exactly_on_vertices_and_edges_have_zero_distance() {
        let (a, b, c) = (
            Vec3::new(0.1, 0.2, 0.3),
            Vec3::new(1.3, 0.1, -0.2),
            Vec3::new(0.4, 1.1, 0.6),
        );
        for p in [
            a,
            b,
            c,
            (a + b) * 0.5,
            (b + c) * 0.5,
            (c + a) * 0.5,
            (a + b + c) / 3.0,
        ] {
            let d = closest_point_triangle(p, a, b, c).distance_squared;
            assert!(d < 1e-12, "{p}: {d}");
        }
    }

    #[test]
    fn degenerate_triangles_are_total_and_exact() {
        let p = Vec3::new(0.3, 2.0, -1.0);
        let cases = [
            (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO),            // a point
            (Vec3::ZERO, Vec3::X, Vec3::X),                  // repeated corner
            (Vec3::ZERO, Vec3::X, Vec3::new(2.0, 0.0, 0.0)), // collinear
            (
                Vec3::ZERO,
                Vec3::new(1.0, 1e-9, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
            ), // sliver
        ];
        for (a, b, c) in cases {
            let got = closest_point_triangle(p, a, b, c);
            assert!(got.distance_squared.is_finite() && got.point.is_finite());
            assert!((got.distance_squared.sqrt() as f64 - oracle(p, a, b, c)).abs() < 1e-6);
        }
    }

    #[test]
    fn far_from_origin_keeps_relative_precision() {
        // Coordinates on the f32 lattice at 1e5 (multiples of 1/128), so the translation itself
        // is exact and any difference would come from the computation.
        let off = Vec3::new(1e5, -1e5, 1e5);
        let (a, b, c) = (
            Vec3::ZERO,
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(0.0, 0.5, 0.125),
        );
        for p in [
            Vec3::new(0.25, 0.375, 0.625),
            Vec3::new(-0.5, 0.0078125, 0.0),
            Vec3::new(0.1875, 0.0625, 0.0),
        ] {
            let near = closest_point_triangle(p, a, b, c).distance_squared.sqrt();
            let far = closest_point_triangle(p + off, a + off, b + off, c + off);
            assert_eq!((p + off) - off, p, "test point must be exact at the offset");
            assert!(
                (near - far.distance_squared.sqrt()).abs() <= 1e-6 * (1.0 + near),
                "{near} vs {far:?}"
            );
        }
    }
}
