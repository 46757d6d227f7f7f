//! The BVH closest-point query and the packet query equal brute force over every triangle, on
//! generated meshes and on corpus meshes, including points exactly on vertices and edges.

use crate::common;

use glam::Vec3;
use sdfbake::mesh::TriMesh;
use sdfbake::query::packet::{LANES, PointPacket};
use sdfbake::query::{MeshBvh, QueryScratch, closest_point_mesh_brute};

/// A bumpy closed surface (a sphere with a radial ripple), UV-tessellated, with welded poles.
fn bumpy_sphere(nu: u32, nv: u32) -> TriMesh {
    let mut p = vec![Vec3::new(0.0, 0.0, 1.0)];
    for j in 1..nv {
        let th = std::f32::consts::PI * j as f32 / nv as f32;
        for i in 0..nu {
            let ph = std::f32::consts::TAU * i as f32 / nu as f32;
            let r = 1.0 + 0.2 * (3.0 * ph).sin() * (2.0 * th).sin();
            p.push(r * Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
        }
    }
    p.push(Vec3::new(0.0, 0.0, -1.0));
    let idx = |j: u32, i: u32| 1 + (j - 1) * nu + (i % nu);
    let south = p.len() as u32 - 1;
    let mut t = Vec::new();
    for i in 0..nu {
        t.push([0, idx(1, i), idx(1, i + 1)]);
        t.push([south, idx(nv - 1, i + 1), idx(nv - 1, i)]);
    }
    for j in 1..nv - 1 {
        for i in 0..nu {
            t.push([idx(j, i), idx(j + 1, i), idx(j + 1, i + 1)]);
            t.push([idx(j, i), idx(j + 1, i + 1), idx(j, i + 1)]);
        }
    }
    TriMesh::new(p, t).unwrap()
}

fn check_mesh(name: &str, m: &TriMesh, n: usize, seed: u64) {
    let bvh = MeshBvh::build(m);
    bvh.validate(m).unwrap_or_else(|e| panic!("{name}: {e}"));
    let packed = bvh.packed_triangles();
    let b = m.bounds();
    let tol = 1e-6 * b.diagonal();
    let region = b.padded(0.2 * b.diagonal());
    let mut r = common::Rng::new(seed);
    let mut pts: Vec<Vec3> = (0..n).map(|_| r.in_box(region)).collect();
    // Points exactly on vertices and edge midpoints.
    for t in (0..m.num_triangles()).step_by((m.num_triangles() / 50).max(1)) {
        let [a, b2, c] = m.triangle(t);
        pts.extend([a, (a + b2) * 0.5, (b2 + c) * 0.5]);
    }
    let mut scratch = QueryScratch::default();
    let mut ps = Default::default();
    for chunk in pts.chunks(LANES) {
        let mut lanes = [chunk[0]; LANES];
        lanes[..chunk.len()].copy_from_slice(chunk);
        let pk = bvh.closest_packet(&packed, &PointPacket::from_points(&lanes), &[], &mut ps);
        for (l, &p) in chunk.iter().enumerate() {
            let brute = closest_point_mesh_brute(m, p);
            let fast = bvh.closest_point(p, &mut scratch);
            assert!(
                (fast.distance() - brute.distance()).abs() <= tol,
                "{name}: bvh {} vs brute {} at {p}",
                fast.distance(),
                brute.distance()
            );
            let pd = pk.distance_squared[l].sqrt();
            assert!(
                (pd - brute.distance()).abs() <= tol,
                "{name}: packet {pd} vs brute {} at {p}",
                brute.distance()
            );
            // The reported triangle really is at the reported distance.
            let [a, b2, c] = m.triangle(fast.triangle as usize);
            let d = sdfbake::query::closest_point_triangle(p, a, b2, c)
                .distance_squared
                .sqrt();
            assert!((d - fast.distance()).abs() <= tol);
        }
    }
}

#[test]
fn bvh_equals_brute_force_on_generated_meshes() {
    check_mesh("bumpy sphere", &bumpy_sphere(40, 24), 3000, 1);
    // Far from the origin and tiny: the same relative accuracy.
    let far = bumpy_sphere(24, 12)
        .map_positions(|p| p * 0.01 + Vec3::new(1e4, -2e4, 3e3))
        .unwrap();
    check_mesh("far", &far, 1000, 2);
    let tiny = bumpy_sphere(24, 12).map_positions(|p| p * 1e-4).unwrap();
    check_mesh("tiny", &tiny, 1000, 3);
}

#[test]
fn bvh_equals_brute_force_with_degenerate_and_duplicate_triangles() {
    let base = bumpy_sphere(16, 8);
    let mut p = base.positions().to_vec();
    let mut t = base.triangles().to_vec();
    let n = p.len() as u32;
    p.extend([Vec3::splat(0.3), Vec3::splat(0.3), Vec3::new(0.3, 0.3, 0.9)]);
    t.extend([[n, n, n], [n, n + 1, n + 2], [0, 1, 2], [0, 1, 2]]);
    check_mesh("degenerate", &TriMesh::new(p, t).unwrap(), 2000, 4);
}

#[test]
fn bvh_equals_brute_force_on_corpus_meshes() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    for (name, n) in [
        ("spot.obj", 1500),
        ("suzanne.obj", 1500),
        ("beetle.obj", 1500),
        ("armadillo.obj", 300),
    ] {
        let (m, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        check_mesh(name, &m, n, 5);
    }
}
