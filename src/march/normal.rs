//! Surface normals from any field by the tetrahedron technique: four evaluations at the corners
//! of a tetrahedron instead of the six of central differences (I. Quilez, "normals for an SDF",
//! iquilezles.org/articles/normalsSDF; the seed's `normal`).

use glam::Vec3;

use crate::sdf::Sdf;

/// The unit gradient direction of `field` at `p`, from four samples at `p + h k` with
/// `k` the tetrahedron corners `(1,-1,-1), (-1,-1,1), (-1,1,-1), (1,1,1)`:
/// `sum k f(p + h k)` is `4 h grad f + O(h^2)` because the corners sum to zero and their outer
/// products sum to `4 I` (the third-order sums do not cancel: the mixed second derivatives leak
/// in with weight `h`, so the error is `O(h)` where central differences give `O(h^2)`). Returns `Vec3::ZERO` where the samples are all equal (no gradient).
///
/// `h` should be small against the features but above the field's noise: about `1e-3` of the
/// scene size for analytic fields, half a voxel for grids (the trilinear gradient jumps at cell
/// faces; a wider stencil averages it).
#[must_use]
pub fn normal_tetrahedron<S: Sdf + ?Sized>(field: &S, p: Vec3, h: f32) -> Vec3 {
    const K: [Vec3; 4] = [
        Vec3::new(1.0, -1.0, -1.0),
        Vec3::new(-1.0, -1.0, 1.0),
        Vec3::new(-1.0, 1.0, -1.0),
        Vec3::new(1.0, 1.0, 1.0),
    ];
    K.iter()
        .map(|&k| k * field.distance(p + k * h))
        .sum::<Vec3>()
        .normalize_or_zero()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::{SdfExt, cuboid, sphere, torus};

    /// Central differences: the six-sample twin.
    fn central(f: &dyn Sdf, p: Vec3, h: f32) -> Vec3 {
        Vec3::new(
            f.distance(p + Vec3::X * h) - f.distance(p - Vec3::X * h),
            f.distance(p + Vec3::Y * h) - f.distance(p - Vec3::Y * h),
            f.distance(p + Vec3::Z * h) - f.distance(p - Vec3::Z * h),
        )
        .normalize()
    }

    #[test]
    fn sphere_normal_is_radial_and_agrees_with_central_differences() {
        let s = sphere(1.0).translate(Vec3::new(0.2, -0.1, 0.3));
        let t = torus(1.0, 0.3);
        let b = cuboid(Vec3::new(1.0, 0.5, 0.7));
        for i in 0..50 {
            let a = i as f32 * 0.7;
            let dir = Vec3::new(
                a.cos() * (a * 0.3).sin(),
                (a * 0.3).cos(),
                a.sin() * (a * 0.3).sin(),
            )
            .normalize();
            let p = Vec3::new(0.2, -0.1, 0.3) + dir;
            let n = normal_tetrahedron(&s, p, 1e-3);
            assert!((n - dir).length() < 1e-3, "{n} vs {dir}");
            let q = dir * 1.7;
            if glam::Vec2::new(q.x, q.z).length() < 0.1 {
                // The torus field has no gradient on its axis.
                continue;
            }
            for f in [&t as &dyn Sdf, &b] {
                // The tetrahedron's error is first order: the mixed second derivative f_xz
                // leaks into the y component as h f_xz / |grad f| (about 1e-3 here, near the
                // box's edges), while central differences are second order.
                let a = normal_tetrahedron(f, q, 1e-3);
                assert!((a - central(f, q, 1e-3)).length() < 3e-3, "{q} {a}");
            }
        }
    }
}
