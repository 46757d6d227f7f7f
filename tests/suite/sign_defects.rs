//! Regression tests for two sign defects found by an outside check (issue 13): pseudo-normals
//! misled by collinear slivers whose area rounds to a tiny non-zero value, and ray-parity signs
//! that differed between `bake` and `query` at the same points of an open mesh.

use crate::common;
use glam::Vec3;
use sdfbake::bake::bake_mesh;
use sdfbake::grid::GridSpec;
use sdfbake::mesh::TriMesh;
use sdfbake::mesh::shapes::icosphere;
use sdfbake::query::{MeshSdf, SignMethod};

/// An icosphere far from the origin mixed with collinear slivers: for every third triangle
/// `(a, b, c)` the extra triangle `(a, b, m)`, `m` the midpoint of `ab` rounded to f32, so the
/// sliver's area is tiny but not zero and its "normal" points anywhere in the plane across `ab`. Returns the mesh, its centre and the slivers' corners.
fn sphere_with_slivers() -> (TriMesh, Vec3, Vec<[Vec3; 3]>) {
    let centre = Vec3::new(30.0, -20.0, 50.0);
    let s = icosphere(1.0, 3).unwrap();
    let mut pos: Vec<Vec3> = s.positions().iter().map(|&p| p + centre).collect();
    let (mut tris, mut slivers) = (Vec::new(), Vec::new());
    for (n, &[a, b, c]) in s.triangles().iter().enumerate() {
        tris.push([a, b, c]);
        if n % 3 != 0 {
            continue;
        }
        let mid = ((pos[a as usize].as_dvec3() + pos[b as usize].as_dvec3()) * 0.5).as_vec3();
        let m = pos.len() as u32;
        pos.push(mid);
        tris.push([a, b, m]);
        slivers.push([pos[a as usize], pos[b as usize], mid]);
    }
    (TriMesh::new(pos, tris).unwrap(), centre, slivers)
}

#[test]
fn pseudo_normals_ignore_slivers_with_rounded_area() {
    let (m, centre, slivers) = sphere_with_slivers();
    let sdf = MeshSdf::new(&m, SignMethod::PseudoNormal);
    // The slivers do have a (rounded) area: the zero-area test alone does not catch them.
    assert!(
        slivers
            .iter()
            .any(|&t| !sdfbake::mesh::topology::has_no_area(t))
    );
    // Points just off the sliver edges, outside and inside, where the closest feature is the
    // sliver's middle corner or one of the edges along it.
    let mut wrong = Vec::new();
    let mut checked = 0;
    for &[a, b, mid] in &slivers {
        for t in [0.5f32, 0.2, 0.8, 0.45] {
            let on = if t == 0.5 { mid } else { a + (b - a) * t };
            let out = (on - centre).normalize();
            for off in [0.01f32, -0.01, 0.002, -0.002] {
                let p = on + out * off;
                let w = common::winding_f64(&m, p.as_dvec3());
                assert!((w - 0.5).abs() > 0.45, "{w}");
                checked += 1;
                if (sdf.signed_distance(p) < 0.0) != (w > 0.5) {
                    wrong.push((p, w));
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {checked} points signed against the exact winding number, e.g. {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(3)]
    );
}

/// A hemisphere cup: the lower half of an icosphere, open at the top.
fn cup() -> TriMesh {
    let s = icosphere(1.0, 3).unwrap();
    let tris: Vec<[u32; 3]> = (0..s.num_triangles())
        .filter(|&t| s.triangle(t).iter().map(|p| p.y).sum::<f32>() / 3.0 < 0.05)
        .map(|t| s.triangles()[t])
        .collect();
    TriMesh::new(s.positions().to_vec(), tris).unwrap()
}

#[test]
fn ray_parity_signs_agree_between_bake_and_query() {
    let m = cup();
    let sdf = MeshSdf::new(&m, SignMethod::RayParity);
    assert!(!sdf.is_closed());
    for res in [24, 41] {
        let spec = GridSpec::from_bounds_res(m.bounds(), res, 3.0).unwrap();
        let (g, _) = bake_mesh(&sdf, &spec, None);
        let pts: Vec<Vec3> = (0..spec.num_samples() as usize)
            .map(|n| {
                let c = spec.coords(n);
                spec.position(c.x, c.y, c.z)
            })
            .collect();
        let mut q = vec![0.0f32; pts.len()];
        sdf.query_batch(&pts, &mut q, None);
        let mut differ = 0;
        let mut inside = 0;
        for (n, (&b, &a)) in g.values().iter().zip(&q).enumerate() {
            assert_eq!(b.abs(), a.abs(), "sample {n}: distances differ");
            inside += usize::from(b < 0.0);
            if (b < 0.0) != (a < 0.0) {
                differ += 1;
            }
            // The single-point query is the same decision.
            if n % 97 == 0 {
                assert_eq!(sdf.signed_distance(pts[n]) < 0.0, a < 0.0, "sample {n}");
            }
        }
        assert!(inside > 0, "the cup holds no inside sample at all");
        assert_eq!(
            differ, 0,
            "res {res}: bake and query signs differ at {differ} samples"
        );
    }
}
