//! Surface error between an extracted mesh and its reference: Chamfer (mean distance, each
//! direction), Hausdorff (max distance, each direction) and normal consistency, the figures
//! learned-SDF papers tabulate (DeepSDF, Park et al. 2019; Occupancy Networks, Mescheder et al.
//! 2019, whose normal consistency is the mean `|n_a . n_b|` at closest points).
//!
//! Both surfaces are sampled area-uniformly from a seed and every sample is measured with an
//! exact closest point on the other surface:
//!
//! - on a **mesh** (the extracted surface, or a mesh reference): triangle by area (binary search
//!   in the cumulative area, `f64`), point by the square-root barycentric map (Osada et al.
//!   2002, "Shape distributions"); closest point by the BVH's exact best-first query;
//! - on an **analytic** reference: the reference's zero set is sampled with
//!   [`SampleSet::on_surface`] in a band of `1e-3` of the box diagonal (area-uniform up to that
//!   band's curvature distortion); the closest point of a point `p` is the projection
//!   `p - f(p) grad f(p)`, so its distance is `|f(p)|`, exact for the exact fields of the
//!   scenes (sphere, torus, box), a lower bound for fields that are only bounds.

use glam::{DVec3, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use super::rng::SplitMix64;
use super::samples::{SampleSet, gradient_at};
use crate::mesh::TriMesh;
use crate::query::bvh::MeshBvh;
use crate::query::closest_point_mesh::QueryScratch;
use crate::sdf::Sdf;

/// The surface an extracted mesh is compared with.
pub enum SurfaceReference<'a> {
    /// A triangle mesh (exact closest points over its BVH).
    Mesh(&'a TriMesh),
    /// An analytic signed distance field (closest point by projection along the gradient),
    /// with a box holding its surface.
    Field(&'a dyn Sdf, crate::aabb::Aabb),
}

impl<'a> SurfaceReference<'a> {
    /// The surface of a sweep/eval [`Reference`](super::Reference): its mesh when it is a mesh reference, else
    /// its analytic field and box.
    #[must_use]
    pub fn of(r: &'a super::Reference) -> SurfaceReference<'a> {
        match r.source_mesh() {
            Some(m) => SurfaceReference::Mesh(m),
            None => SurfaceReference::Field(r.field(), r.bounds),
        }
    }
}

/// Surface error figures, world units.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SurfaceError {
    /// Samples drawn on the extracted surface.
    pub samples_extracted: usize,
    /// Samples drawn on the reference surface.
    pub samples_reference: usize,
    /// Mean distance from extracted samples to the reference (accuracy).
    pub chamfer_to_reference: f64,
    /// Mean distance from reference samples to the extracted surface (completeness).
    pub chamfer_from_reference: f64,
    /// Mean of the two directions.
    pub chamfer: f64,
    /// Largest distance from an extracted sample to the reference.
    pub hausdorff_to_reference: f64,
    /// Largest distance from a reference sample to the extracted surface.
    pub hausdorff_from_reference: f64,
    /// The larger of the two (the symmetric Hausdorff distance, over the samples).
    pub hausdorff: f64,
    /// Mean `|n_a . n_b|` over the samples of both directions (1 = normals agree).
    pub normal_consistency: f64,
    /// Mean `n_a . n_b` with signs: 1 when the extracted orientation agrees everywhere.
    pub normal_agreement_signed: f64,
}

/// `n` area-uniform points on `mesh` from `seed`, with the unit normal of each point's triangle.
/// Triangles without area are never drawn. Empty when the mesh has no area.
#[must_use]
pub fn sample_mesh(mesh: &TriMesh, n: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
    let mut cum = Vec::with_capacity(mesh.num_triangles());
    let mut total = 0.0f64;
    for t in 0..mesh.num_triangles() {
        let [a, b, c] = mesh.triangle(t).map(|p| p.as_dvec3());
        total += 0.5 * (b - a).cross(c - a).length();
        cum.push(total);
    }
    if total.is_nan() || total <= 0.0 {
        return Vec::new();
    }
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let u = rng.next_f64() * total;
            let t = cum.partition_point(|&c| c <= u).min(cum.len() - 1);
            let [a, b, c] = mesh.triangle(t).map(|p| p.as_dvec3());
            let (r1, r2) = (rng.next_f64().sqrt(), rng.next_f64());
            let p: DVec3 = a * (1.0 - r1) + b * (r1 * (1.0 - r2)) + c * (r1 * r2);
            let nrm = (b - a).cross(c - a).normalize_or_zero();
            (p.as_vec3(), nrm.as_vec3())
        })
        .collect()
}

/// Distances and normals from `points` to `mesh` (exact closest point; normal of the closest
/// triangle).
fn to_mesh(bvh: &MeshBvh, mesh: &TriMesh, points: &[(Vec3, Vec3)]) -> Vec<(f64, f64, f64)> {
    points
        .par_chunks(1024)
        .flat_map_iter(|chunk| {
            let mut scratch = QueryScratch::default();
            chunk
                .iter()
                .map(|&(p, n)| {
                    let c = bvh.closest_point(p, &mut scratch);
                    let [a, b, cc] = mesh.triangle(c.triangle as usize).map(|q| q.as_dvec3());
                    let m = (b - a).cross(cc - a).normalize_or_zero().as_vec3();
                    let dot = n.dot(m) as f64;
                    (c.distance_from(p) as f64, dot.abs(), dot)
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Distances and normals from `points` to the zero set of an analytic field.
fn to_field(f: &dyn Sdf, step: f32, points: &[(Vec3, Vec3)]) -> Vec<(f64, f64, f64)> {
    points
        .par_iter()
        .map(|&(p, n)| {
            let g = gradient_at(f, p, step).normalize_or_zero();
            let dot = n.dot(g) as f64;
            (f.distance(p).abs() as f64, dot.abs(), dot)
        })
        .collect()
}

/// Surface error of `extracted` against `reference` from `samples` points on each surface
/// (seed `seed` for the extracted surface, `seed + 1` for the reference).
#[must_use]
pub fn surface_error(
    extracted: &TriMesh,
    reference: &SurfaceReference<'_>,
    samples: usize,
    seed: u64,
) -> SurfaceError {
    let ext_pts = sample_mesh(extracted, samples, seed);
    let ext_bvh = MeshBvh::build(extracted);
    let (forward, backward) = match reference {
        SurfaceReference::Mesh(m) => {
            let bvh = MeshBvh::build(m);
            let ref_pts = sample_mesh(m, samples, seed.wrapping_add(1));
            (
                to_mesh(&bvh, m, &ext_pts),
                to_mesh(&ext_bvh, extracted, &ref_pts),
            )
        }
        SurfaceReference::Field(f, bounds) => {
            let diag = bounds.diagonal().max(f32::MIN_POSITIVE);
            let band = 1e-3 * diag;
            let s = SampleSet::on_surface(
                *f,
                *bounds,
                band,
                samples,
                seed.wrapping_add(1),
                1e-6 * diag,
            );
            let step = band / 8.0;
            let ref_pts: Vec<(Vec3, Vec3)> = s
                .points
                .iter()
                .map(|&p| (p, gradient_at(*f, p, step).normalize_or_zero()))
                .collect();
            // Gradient step for normals at extracted points: small against the shape.
            (
                to_field(*f, step, &ext_pts),
                to_mesh(&ext_bvh, extracted, &ref_pts),
            )
        }
    };
    let mean = |v: &[(f64, f64, f64)], k: usize| {
        if v.is_empty() {
            return f64::NAN;
        }
        v.iter().map(|x| [x.0, x.1, x.2][k]).sum::<f64>() / v.len() as f64
    };
    let max = |v: &[(f64, f64, f64)]| v.iter().map(|x| x.0).fold(f64::NAN, f64::max);
    let (cf, cb) = (mean(&forward, 0), mean(&backward, 0));
    let (hf, hb) = (max(&forward), max(&backward));
    let nall = (forward.len() + backward.len()).max(1) as f64;
    let nc = (mean(&forward, 1) * forward.len() as f64
        + mean(&backward, 1) * backward.len() as f64)
        / nall;
    let ns = (mean(&forward, 2) * forward.len() as f64
        + mean(&backward, 2) * backward.len() as f64)
        / nall;
    SurfaceError {
        samples_extracted: forward.len(),
        samples_reference: backward.len(),
        chamfer_to_reference: cf,
        chamfer_from_reference: cb,
        chamfer: 0.5 * (cf + cb),
        hausdorff_to_reference: hf,
        hausdorff_from_reference: hb,
        hausdorff: hf.max(hb),
        normal_consistency: nc,
        normal_agreement_signed: ns,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::query::closest_point_mesh::closest_point_mesh_brute;

    #[test]
    fn mesh_samples_lie_on_the_mesh_and_follow_area() {
        let m = crate::mesh::test_octahedron();
        let pts = sample_mesh(&m, 2000, 7);
        assert_eq!(pts.len(), 2000);
        for &(p, n) in &pts {
            assert!((p.abs().element_sum() - 1.0).abs() < 1e-5);
            assert!((n.length() - 1.0).abs() < 1e-5);
            // Outward octahedron: the normal points the way of the octant.
            assert!(n.dot(p) > 0.0);
        }
        // Equal-area faces: each octant gets about 1/8 of the points.
        let pos_x = pts.iter().filter(|(p, _)| p.x > 0.0).count();
        assert!((pos_x as i64 - 1000).abs() < 120, "{pos_x}");
    }

    #[test]
    fn identical_meshes_have_zero_error_and_bvh_matches_brute_force() {
        let m = crate::mesh::shapes::icosphere(1.0, 2).unwrap();
        let e = surface_error(&m, &SurfaceReference::Mesh(&m), 500, 3);
        assert!(e.hausdorff < 1e-6, "{e:?}");
        assert!((e.normal_agreement_signed - 1.0).abs() < 1e-6);
        // A scaled copy: every distance is checked against the brute-force closest point.
        let big = m.map_positions(|p| p * 1.1).unwrap();
        let e = surface_error(&big, &SurfaceReference::Mesh(&m), 300, 5);
        let pts = sample_mesh(&big, 300, 5);
        let brute = pts
            .iter()
            .map(|&(p, _)| closest_point_mesh_brute(&m, p).distance_from(p) as f64)
            .fold(0.0, f64::max);
        assert!(
            (e.hausdorff_to_reference - brute).abs() < 1e-6,
            "{e:?} {brute}"
        );
    }

    #[test]
    fn analytic_sphere_distance_is_the_radius_gap() {
        struct Ball;
        impl Sdf for Ball {
            fn distance(&self, p: Vec3) -> f32 {
                p.length() - 1.0
            }
        }
        let m = crate::mesh::shapes::icosphere(1.0, 3).unwrap();
        let b = crate::aabb::Aabb::new(Vec3::splat(-1.2), Vec3::splat(1.2));
        let e = surface_error(&m, &SurfaceReference::Field(&Ball, b), 2000, 1);
        // Samples on the extracted mesh: distance 1 - |p| (the mesh is inscribed), checked
        // against the formula directly.
        let pts = sample_mesh(&m, 2000, 1);
        let want = pts
            .iter()
            .map(|(p, _)| (1.0 - p.length()) as f64)
            .fold(0.0, f64::max);
        assert!((e.hausdorff_to_reference - want).abs() < 1e-6);
        assert!(e.samples_reference > 1500);
        assert!(e.normal_consistency > 0.99);
    }
}
