//! Property tests of the geometry kernels against slow obvious oracles: the closest point on a
//! triangle against an f64 projection-or-edges reference, BVH and batch queries against brute
//! force on random triangle soups, the fast winding number against the exact one, and trilinear
//! sampling against the affine fields it must reproduce.
//!
//! Seeds are fixed (proptest's ChaCha stream from a constant), so a run is repeatable; a failure
//! is shrunk and its seed saved to `tests/suite/prop_kernels.regressions` (committed), which
//! later runs replay first.

use glam::{DVec3, UVec3, Vec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::mesh::TriMesh;
use sdfbake::query::{
    MeshSdf, QueryScratch, SignMethod, closest_point_mesh_brute, closest_point_triangle,
    winding_number_exact,
};

fn config(cases: u32) -> Config {
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/suite/prop_kernels.regressions",
        ))),
        rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
        ..Config::default()
    }
}

fn coord() -> impl Strategy<Value = f32> {
    -4.0f32..4.0
}

fn point() -> impl Strategy<Value = Vec3> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Distance from `p` to segment `ab`, in f64.
fn segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).length()
}

/// The distance from `p` to triangle `abc` by the textbook route, in f64: the projection onto
/// the plane when it falls inside the triangle, else the nearest of the three edges.
fn triangle_distance_f64(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let (p, a, b, c) = (p.as_dvec3(), a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    let n = (b - a).cross(c - a);
    let edges = segment_distance(p, a, b)
        .min(segment_distance(p, b, c))
        .min(segment_distance(p, c, a));
    let n2 = n.length_squared();
    if n2 == 0.0 {
        return edges;
    }
    let q = p - n * ((p - a).dot(n) / n2);
    let inside = [(a, b), (b, c), (c, a)]
        .iter()
        .all(|&(u, v)| (v - u).cross(q - u).dot(n) >= 0.0);
    if inside { (p - q).length() } else { edges }
}

/// A soup of `n` random triangles (not a closed surface: the queries do not care).
fn soup(coords: &[f32]) -> TriMesh {
    let positions: Vec<Vec3> = coords
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect();
    let triangles = (0..positions.len() as u32 / 3)
        .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
        .collect();
    TriMesh::new(positions, triangles).expect("a finite soup is a valid mesh")
}

proptest! {
    #![proptest_config(config(400))]

    /// Ericson's closest point on a triangle equals the f64 projection-or-edges distance, to
    /// f32 rounding of the triangle's size, and lies on the triangle.
    #[test]
    fn closest_point_on_a_triangle_matches_the_f64_reference(
        p in point(), a in point(), b in point(), c in point()
    ) {
        let got = closest_point_triangle(p, a, b, c);
        let want = triangle_distance_f64(p, a, b, c);
        let scale = (a - p).abs().max((b - p).abs()).max((c - p).abs()).max_element() as f64;
        let tol = 4e-6 * scale.max(1.0);
        prop_assert!(
            ((got.distance_squared as f64).sqrt() - want).abs() <= tol,
            "got {} want {want}", got.distance_squared.sqrt()
        );
        // The point returned is that far from p, and on the triangle's closure.
        prop_assert!((((got.point - p).length()) as f64 - want).abs() <= tol);
        prop_assert!(triangle_distance_f64(got.point, a, b, c) <= tol);
    }

    /// The BVH's closest point is the brute-force minimum, bit for bit, on random soups.
    #[test]
    fn bvh_closest_point_is_the_brute_force_minimum(
        coords in proptest::collection::vec(coord(), 9..=9 * 40),
        queries in proptest::collection::vec(point(), 1..16),
    ) {
        let n = coords.len() / 9 * 9;
        let mesh = soup(&coords[..n]);
        let sdf = MeshSdf::new(&mesh, SignMethod::Winding);
        let mut scratch = QueryScratch::default();
        for &q in &queries {
            let fast = sdf.closest_point(q, &mut scratch);
            let slow = closest_point_mesh_brute(&mesh, q);
            prop_assert_eq!(fast.distance_squared.to_bits(), slow.distance_squared.to_bits());
        }
        // The batch path (packets, Morton order, its own rounding) gives the same magnitudes
        // within README's promise: 16 f32 ulps of the problem's size. (Not bit for bit: the
        // committed regression case differs by one ulp.)
        let mut d = vec![0.0f32; queries.len()];
        sdf.query_batch(&queries, &mut d, None);
        for (&q, &v) in queries.iter().zip(&d) {
            let slow = closest_point_mesh_brute(&mesh, q).distance_squared.sqrt();
            let size = mesh.bounds().diagonal().max(q.abs().max_element()).max(1.0);
            prop_assert!((v.abs() - slow).abs() <= 16.0 * f32::EPSILON * size, "{} vs {}", v, slow);
        }
    }

    /// The fast winding number decides the same side as the exact one wherever the exact value
    /// is clearly away from 1/2, on a closed sphere and on the same sphere with a cap removed.
    #[test]
    fn fast_winding_sign_matches_the_exact_winding_number(
        queries in proptest::collection::vec(point(), 1..32),
        open in any::<bool>(),
    ) {
        let sphere = sdfbake::mesh::shapes::icosphere(1.5, 2).expect("icosphere");
        let mesh = if open {
            // Drop every triangle whose centroid is above z = 1.2: an open cup.
            let keep: Vec<[u32; 3]> = sphere
                .triangles()
                .iter()
                .copied()
                .filter(|t| t.iter().map(|&v| sphere.positions()[v as usize].z).sum::<f32>() / 3.0 < 1.2)
                .collect();
            TriMesh::new(sphere.positions().to_vec(), keep).expect("cup")
        } else {
            sphere
        };
        let sdf = MeshSdf::new(&mesh, SignMethod::FastWinding);
        let mut d = vec![0.0f32; queries.len()];
        sdf.query_batch(&queries, &mut d, None);
        for (&q, &v) in queries.iter().zip(&d) {
            let w = winding_number_exact(&mesh, q);
            if (w - 0.5).abs() > 0.02 && v != 0.0 {
                prop_assert_eq!(v < 0.0, w > 0.5, "point {} w {} value {}", q, w, v);
            }
        }
    }

    /// Trilinear interpolation reproduces every affine field exactly (to rounding) anywhere
    /// inside the sample box.
    #[test]
    fn trilinear_sampling_reproduces_affine_fields(
        g in point(), c in -2.0f32..2.0, x in 0.0f32..1.0, y in 0.0f32..1.0, z in 0.0f32..1.0,
    ) {
        let spec = GridSpec::new(Vec3::splat(-1.0), 0.25, UVec3::new(9, 7, 5)).unwrap();
        let f = |p: Vec3| g.dot(p) + c;
        let values = (0..spec.num_samples() as usize)
            .map(|n| {
                let ijk = spec.coords(n);
                f(spec.position(ijk.x, ijk.y, ijk.z))
            })
            .collect();
        let grid = DenseGrid::new(spec, values).unwrap();
        let b = spec.sample_bounds();
        let p = b.min + b.size() * Vec3::new(x, y, z);
        let tol = 1e-5 * (g.abs().element_sum() * 4.0 + c.abs() + 1.0);
        prop_assert!((grid.trilinear(p) - f(p)).abs() <= tol);
    }
}
