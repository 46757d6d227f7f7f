//! Numerical hard cases of queries and bakes, each against an f64 oracle written in the tests
//! (`common::mesh_distance_f64`, brute force over every triangle; `common::winding_f64`, the
//! exact generalized winding number): overlapping parts (winding number 2), open meshes,
//! inverted and mixed orientation, zero-area / collinear / duplicate triangles, meshes far from
//! the origin and tiny ones, queries exactly on vertices, edges and corners, and sheets thinner
//! than a voxel.

use crate::common;

use common::{mesh_distance_f64, winding_f64};
use glam::{DVec3, UVec3, Vec3};
use sdfbake::bake::bake_mesh;
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::measure::{CompareOptions, compare};
use sdfbake::mesh::TriMesh;
use sdfbake::mesh::shapes::{cuboid, icosphere};
use sdfbake::query::{MeshSdf, SignMethod, SignOptions};

fn spec_for(m: &TriMesh, res: u32) -> GridSpec {
    GridSpec::from_bounds_res(m.bounds(), res, 2.0).unwrap()
}

/// Every sample position of a spec, in storage order.
fn positions(spec: &GridSpec) -> Vec<Vec3> {
    (0..spec.num_samples() as usize)
        .map(|n| {
            let c = spec.coords(n);
            spec.position(c.x, c.y, c.z)
        })
        .collect()
}

/// Largest |grid - oracle distance| over the samples, and the samples whose sign disagrees
/// with `inside(w)` for the exact winding number `w`, skipping samples with `|w - 0.5| <
/// margin` (where no sign is robust) and samples on the surface (|d| below `on_surface`).
fn check_against_oracles(
    what: &str,
    m: &TriMesh,
    grid: &DenseGrid,
    inside: impl Fn(f64) -> bool,
    margin: f64,
) -> f64 {
    let spec = grid.spec();
    let mut worst = 0.0f64;
    let mut wrong = Vec::new();
    for (n, p) in positions(spec).into_iter().enumerate() {
        let v = grid.values()[n];
        let q = p.as_dvec3();
        let d = mesh_distance_f64(m, q);
        worst = worst.max((v.abs() as f64 - d).abs());
        let w = winding_f64(m, q);
        if (w - 0.5).abs() < margin || d < 1e-6 {
            continue;
        }
        if (v < 0.0) != inside(w) {
            wrong.push((p, v, w));
        }
    }
    assert!(
        wrong.is_empty(),
        "{what}: {} samples signed against the exact winding number, e.g. {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(5)]
    );
    worst
}

/// The f32 distance of a well-resolved query is the f64 distance to within a few ulp of the
/// mesh's size.
fn distance_tolerance(m: &TriMesh) -> f64 {
    16.0 * f32::EPSILON as f64 * m.bounds().diagonal() as f64
}

#[test]
fn overlapping_closed_parts_are_inside_where_the_winding_number_is_two() {
    // Two closed unit spheres overlapping in a lens around x = 0: the exact winding number is
    // 2 there, 1 in one sphere only, 0 outside. Inside is w > 0.5, so the lens is inside.
    let a = icosphere(1.0, 2)
        .unwrap()
        .map_positions(|p| p - Vec3::X * 0.5)
        .unwrap();
    let b = a.map_positions(|p| p + Vec3::X).unwrap();
    let m = TriMesh::concat(&[&a, &b]).unwrap();
    let spec = spec_for(&m, 24);
    for method in [SignMethod::Winding, SignMethod::FastWinding] {
        let sdf = MeshSdf::new(&m, method);
        assert_eq!(
            sdf.orient_report().flipped_triangles,
            0,
            "both parts face out"
        );
        let (grid, _) = bake_mesh(&sdf, &spec, None);
        let worst = check_against_oracles(&method.to_string(), &m, &grid, |w| w > 0.5, 0.1);
        assert!(worst <= distance_tolerance(&m), "{method}: {worst}");
    }
    // The pseudo-normal sees only the nearest part: a point inside sphere A whose nearest
    // triangle is B's surface (running inside A) is outside B, so it is called outside. That
    // is the documented failure of SignMethod::PseudoNormal inside overlapping parts; its
    // signs are exactly "inside the part of the nearest triangle".
    let (grid, _) = bake_mesh(&MeshSdf::new(&m, SignMethod::PseudoNormal), &spec, None);
    let mut wrong_but_predicted = 0;
    for (n, p) in positions(&spec).into_iter().enumerate() {
        let q = p.as_dvec3();
        let (da, db) = (mesh_distance_f64(&a, q), mesh_distance_f64(&b, q));
        if (da - db).abs() < 1e-6 || da.min(db) < 1e-6 {
            continue;
        }
        let part = if da < db { &a } else { &b };
        let predicted = winding_f64(part, q) > 0.5;
        let v = grid.values()[n];
        assert_eq!(v < 0.0, predicted, "pseudo-normal at {p}: {v}");
        if predicted != (winding_f64(&m, q) > 0.5) {
            wrong_but_predicted += 1;
        }
    }
    assert!(wrong_but_predicted > 0, "the overlap shows the failure");
    // What the user gets in the overlap: the distance to the nearest triangle, and that
    // triangle is the other sphere's surface running *inside* the union. At the centre of the
    // lens that is 0.5 (the spheres' inner surfaces at x = +-0.5), not the 0.87 to the union's
    // outer boundary: sdfbake measures the triangles it is given and does not resolve
    // self-intersections into a union. The sign is still right.
    let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
    let origin = Vec3::ZERO;
    assert!((winding_f64(&m, DVec3::ZERO) - 2.0).abs() < 1e-9);
    let d = sdf.signed_distance(origin);
    let truth = mesh_distance_f64(&m, DVec3::ZERO);
    assert!(
        d < 0.0 && (-d as f64 - truth).abs() < 1e-6,
        "{d} vs {truth}"
    );
    assert!((truth - 0.5).abs() < 0.02, "inner surface at {truth}");
    // Ray parity counts two crossings out of the lens and calls it outside: right for odd
    // overlap counts only, as SignMethod::RayParity documents.
    let parity = MeshSdf::new(&m, SignMethod::RayParity);
    assert!(parity.signed_distance(origin) > 0.0);
    assert!(parity.signed_distance(Vec3::new(-1.0, 0.0, 0.0)) < 0.0);
}

/// An icosphere with its top cap removed (every triangle whose centroid is above y = 0.6):
/// open, with a hole of radius 0.8.
fn open_sphere() -> TriMesh {
    let s = icosphere(1.0, 3).unwrap();
    let tris: Vec<[u32; 3]> = (0..s.num_triangles())
        .filter(|&t| s.triangle(t).iter().map(|p| p.y).sum::<f32>() / 3.0 < 0.6)
        .map(|t| s.triangles()[t])
        .collect();
    TriMesh::new(s.positions().to_vec(), tris).unwrap()
}

#[test]
fn open_mesh_signs_follow_the_exact_winding_number() {
    let m = open_sphere();
    let spec = spec_for(&m, 20);
    for (method, margin) in [(SignMethod::Winding, 1e-3), (SignMethod::FastWinding, 0.02)] {
        let sdf = MeshSdf::new(&m, method);
        assert!(!sdf.is_closed());
        let (grid, stats) = bake_mesh(&sdf, &spec, None);
        // Fast winding numbers take the capped path unless the caps reach much of the grid.
        use sdfbake::bake::sign::SignPath;
        assert!(
            stats.sign.path == SignPath::Lattice
                || (method == SignMethod::FastWinding && stats.sign.path == SignPath::Capped),
            "{:?}",
            stats.sign.path
        );
        let worst = check_against_oracles(&method.to_string(), &m, &grid, |w| w > 0.5, margin);
        assert!(worst <= distance_tolerance(&m), "{method}: {worst}");
        // The mouth of the hole: inside below it (the winding number is close to 1 deep
        // inside, falling towards 0 through the opening), outside well above it.
        assert!(sdf.signed_distance(Vec3::new(0.0, -0.5, 0.0)) < 0.0);
        assert!(sdf.signed_distance(Vec3::new(0.0, 1.5, 0.0)) > 0.0);
    }
}

#[test]
fn inverted_meshes_bake_like_outward_ones_and_keep_their_inside_when_repair_is_off() {
    let (torus, _) = sdfbake::mesh::load(common::data_dir().join("torus.obj")).unwrap();
    let spec = spec_for(&torus, 24);
    let inverted = torus.flipped();
    assert!(inverted.signed_volume() < 0.0);
    for method in SignMethod::ALL {
        let good = bake_mesh(&MeshSdf::new(&torus, method), &spec, None).0;
        let sdf = MeshSdf::new(&inverted, method);
        assert_eq!(sdf.orient_report().inverted_patches, 1, "{method}");
        assert_eq!(sdf.orient_report().flipped_triangles, torus.num_triangles());
        let back = bake_mesh(&sdf, &spec, None).0;
        let same = good
            .values()
            .iter()
            .zip(back.values())
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(
            same,
            "{method}: the repaired inverted torus bakes differently"
        );
    }
    // With the repair off the winding number is -1 inside, below 0.5: the user asked for the
    // file's orientation and gets an inside-out torus, i.e. everything outside.
    let raw = MeshSdf::with_options(
        &inverted,
        SignOptions {
            method: SignMethod::FastWinding,
            repair_orientation: false,
        },
    );
    let g = bake_mesh(&raw, &spec, None).0;
    assert!(g.values().iter().all(|&v| v >= 0.0));
    let good = bake_mesh(&MeshSdf::new(&torus, SignMethod::FastWinding), &spec, None).0;
    // The same magnitudes (up to rounding: the corners come in the other order).
    let tol = distance_tolerance(&torus) as f32;
    assert!(
        good.values()
            .iter()
            .zip(g.values())
            .all(|(a, b)| (a.abs() - b).abs() <= tol)
    );
    assert!(good.values().iter().any(|&v| v < 0.0));
}

#[test]
fn one_part_flipped_and_stray_flipped_faces_bake_like_the_clean_mesh() {
    let (torus, _) = sdfbake::mesh::load(common::data_dir().join("torus.obj")).unwrap();
    let ball = icosphere(0.4, 2)
        .unwrap()
        .map_positions(|p| p + Vec3::new(0.0, 0.0, 2.0))
        .unwrap();
    let clean = TriMesh::concat(&[&torus, &ball]).unwrap();
    // The ball inside out, and every 17th torus face flipped (a deterministic 6%).
    let nt = torus.num_triangles();
    let mut tris = clean.triangles().to_vec();
    let mut flipped = 0;
    for (t, tri) in tris.iter_mut().enumerate() {
        if t >= nt || t % 17 == 0 {
            *tri = [tri[0], tri[2], tri[1]];
            flipped += 1;
        }
    }
    let messy = TriMesh::new(clean.positions().to_vec(), tris).unwrap();
    let spec = spec_for(&clean, 24);
    for method in SignMethod::ALL {
        let sdf = MeshSdf::new(&messy, method);
        assert_eq!(sdf.orient_report().flipped_triangles, flipped, "{method}");
        let a = bake_mesh(&MeshSdf::new(&clean, method), &spec, None).0;
        let b = bake_mesh(&sdf, &spec, None).0;
        assert!(
            a.values()
                .iter()
                .zip(b.values())
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{method}: the repaired mesh bakes differently"
        );
    }
}

#[test]
fn zero_area_collinear_and_duplicate_triangles_change_no_distance_or_sign() {
    let (torus, _) = sdfbake::mesh::load(common::data_dir().join("torus.obj")).unwrap();
    let mut pos = torus.positions().to_vec();
    let mut tris = torus.triangles().to_vec();
    let n0 = tris.len();
    for t in (0..n0).step_by(7) {
        let [a, b, c] = torus.triangles()[t];
        // Repeated corner, a point triangle, and a collinear sliver through an edge midpoint.
        tris.push([a, a, b]);
        tris.push([c, c, c]);
        pos.push((pos[a as usize] + pos[b as usize]) * 0.5);
        let mid = (pos.len() - 1) as u32;
        tris.push([a, mid, b]);
    }
    let degenerate = TriMesh::new(pos, tris.clone()).unwrap();
    // The same plus every 11th triangle listed twice (same orientation): the mesh is no longer
    // closed (those edges are used three times), so the open-mesh path signs it; the winding
    // number is 1.5 just inside a doubled face and -0.5 just outside, still on the right side
    // of 0.5.
    let mut with_dups = tris;
    with_dups.extend((0..n0).step_by(11).map(|t| torus.triangles()[t]));
    let duplicated = TriMesh::new(degenerate.positions().to_vec(), with_dups).unwrap();

    let spec = spec_for(&torus, 24);
    let tol = distance_tolerance(&torus) as f32;
    let check = |name: &str, m: &TriMesh, methods: &[SignMethod]| {
        for &method in methods {
            let clean = bake_mesh(&MeshSdf::new(&torus, method), &spec, None).0;
            let got = bake_mesh(&MeshSdf::new(m, method), &spec, None).0;
            for (n, (a, b)) in clean.values().iter().zip(got.values()).enumerate() {
                assert!(
                    (a - b).abs() <= tol,
                    "{name} {method}: sample {n}: {a} vs {b}"
                );
                assert!(
                    (*a < 0.0) == (*b < 0.0) || a.abs() < tol,
                    "{name} {method}: sample {n} changed sign: {a} vs {b}"
                );
            }
        }
    };
    check("degenerate", &degenerate, &SignMethod::ALL);
    // Ray parity counts a doubled face twice and flips the parity of every ray through it:
    // it is right only for single-layer closed meshes, so it is left out here.
    check(
        "duplicated",
        &duplicated,
        &[
            SignMethod::Winding,
            SignMethod::FastWinding,
            SignMethod::PseudoNormal,
        ],
    );
}

/// Largest |signed distance - oracle| relative to the mesh's size, for the mesh as stored (f32
/// positions) at the sample positions as stored: the bake of every sign method, batch queries
/// (fast winding) and scalar queries (every method) at points between the samples.
fn relative_errors(m: &TriMesh, res: u32) -> Vec<(String, f64)> {
    use rayon::prelude::*;
    let spec = spec_for(m, res);
    let size = m.bounds().diagonal() as f64;
    let pts = positions(&spec);
    let off: Vec<Vec3> = pts
        .iter()
        .map(|&p| p + Vec3::new(0.37, 0.11, 0.23) * spec.voxel_size)
        .collect();
    let oracle = |p: &Vec3| {
        let x = p.as_dvec3();
        let d = mesh_distance_f64(m, x);
        if winding_f64(m, x) > 0.5 { -d } else { d }
    };
    let truth: Vec<f64> = pts.par_iter().map(oracle).collect();
    let truth_off: Vec<f64> = off.par_iter().map(oracle).collect();
    let worst = |vals: &[f32], truth: &[f64]| {
        vals.iter()
            .zip(truth)
            .map(|(&v, &t)| (v as f64 - t).abs() / size)
            .fold(0.0, f64::max)
    };
    let mut out = Vec::new();
    for method in SignMethod::ALL {
        let sdf = MeshSdf::new(m, method);
        let (grid, _) = bake_mesh(&sdf, &spec, None);
        out.push((format!("{method} bake"), worst(grid.values(), &truth)));
        let scalar: Vec<f32> = off.iter().map(|&p| sdf.signed_distance(p)).collect();
        out.push((
            format!("{method} scalar queries"),
            worst(&scalar, &truth_off),
        ));
        if method == SignMethod::FastWinding {
            let mut q = vec![0.0f32; off.len()];
            sdf.query_batch(&off, &mut q, None);
            out.push(("batch queries".into(), worst(&q, &truth_off)));
        }
    }
    out
}

#[test]
fn far_from_the_origin_and_tiny_meshes_keep_the_relative_precision_of_the_origin() {
    // The bunny of data/, scaled to unit size at the origin, then moved to 1e5 and shrunk to
    // 1e-4. At 1e5 the f32 positions themselves lie on a lattice of 2^-7 = 0.0078 (0.4% of
    // the bunny): the mesh and the samples are *rounded* there, and no f32 program can undo
    // that. What sdfbake promises is that the distances are right for the mesh and sample
    // positions as stored: the oracle is f64 brute force on those rounded values. Every
    // kernel works on differences of nearby coordinates, which are exact in f32 (Sterbenz),
    // so the error relative to the mesh's size stays what it is at the origin. (On the
    // lattice, rays and sample rows run exactly through vertices and edges, and sample gaps
    // differ from the voxel size by up to 16%: each broke a sign method before; see the
    // regression tests in src/query and src/bake.)
    let (bunny, _) = sdfbake::mesh::load(common::data_dir().join("bunny.obj")).unwrap();
    let b = bunny.bounds();
    let s = 1.0 / b.size().max_element();
    let unit = bunny.map_positions(|p| (p - b.center()) * s).unwrap();
    let far = unit
        .map_positions(|p| p + Vec3::new(1e5, -1e5, 1e5))
        .unwrap();
    let tiny = unit.map_positions(|p| p * 1e-4).unwrap();
    let far_small = unit
        .map_positions(|p| p * 1e-3 + Vec3::splat(30.0))
        .unwrap();
    // The promise, checked: a few f32 ulps of the mesh's size, everywhere, for every path.
    let promise = 8.0 * f32::EPSILON as f64;
    for (name, m) in [
        ("at the origin", &unit),
        ("at 1e5", &far),
        ("scaled 1e-4", &tiny),
        ("1e-3 at 30", &far_small),
    ] {
        for (what, e) in relative_errors(m, 14) {
            assert!(e <= promise, "{name}, {what}: {e:e} of the size");
        }
    }
}

#[test]
fn queries_on_vertices_edges_and_corners_are_zero_and_signs_just_off_them_are_right() {
    // The box of data/ has exact coordinates (half extents 1, 0.5, 0.25): corners, edge
    // midpoints and face centres are exact in f32, and so are points 2^-k off them.
    let (bx, _) = sdfbake::mesh::load(common::data_dir().join("box.obj")).unwrap();
    let h = Vec3::new(1.0, 0.5, 0.25);
    let exact = |p: Vec3| {
        // The exact box distance in f64.
        let q = p.abs().as_dvec3() - h.as_dvec3();
        q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
    };
    let mut on = Vec::new();
    for sx in [-1.0f32, 0.0, 1.0] {
        for sy in [-1.0f32, 0.0, 1.0] {
            for sz in [-1.0f32, 0.0, 1.0] {
                let dir = Vec3::new(sx, sy, sz);
                if dir != Vec3::ZERO {
                    // Corners (3 non-zero), edge midpoints (2), face centres (1).
                    on.push(dir * h);
                }
            }
        }
    }
    for method in SignMethod::ALL {
        let sdf = MeshSdf::new(&bx, method);
        for &p in &on {
            assert_eq!(sdf.signed_distance(p), 0.0, "{method} at {p}");
            let mut d = [1.0f32];
            sdf.query_batch(&[p], &mut d, None);
            assert_eq!(d[0], 0.0, "{method} batch at {p}");
            // Just off the feature along every direction that leaves or enters the box.
            for step in [1.0f32 / 64.0, 1.0 / 65536.0] {
                for dx in [-1.0f32, 0.0, 1.0] {
                    for dy in [-1.0f32, 0.0, 1.0] {
                        for dz in [-1.0f32, 0.0, 1.0] {
                            let x = p + Vec3::new(dx, dy, dz) * step;
                            let truth = exact(x);
                            if truth.abs() < 1e-12 {
                                continue;
                            }
                            let v = sdf.signed_distance(x);
                            assert!(
                                (v as f64 - truth).abs() <= 4.0 * f32::EPSILON as f64,
                                "{method} at {x}: {v} vs {truth}"
                            );
                            assert_eq!(v < 0.0, truth < 0.0, "{method} at {x}: {v} vs {truth}");
                        }
                    }
                }
            }
        }
    }
    // Vertices of a curved mesh: zero at every vertex, for the scalar and the batch path.
    let ico = icosphere(1.0, 2).unwrap();
    let sdf = MeshSdf::new(&ico, SignMethod::FastWinding);
    let mut d = vec![1.0f32; ico.num_vertices()];
    sdf.query_batch(ico.positions(), &mut d, None);
    assert!(d.iter().all(|&v| v == 0.0));
    assert!(
        ico.positions()
            .iter()
            .all(|&p| sdf.signed_distance(p) == 0.0)
    );
}

#[test]
fn a_sheet_thinner_than_a_voxel_keeps_consistent_signs_and_eval_counts_what_is_lost() {
    // A closed slab 2 x 2 x h/4 baked at voxel h. Placed between two sample planes, no sample
    // lies inside it: every sample is outside, which is what the exact winding number says at
    // each sample, so the bake is right sample by sample, but the trilinear interpolant is
    // positive everywhere and the slab has vanished from the zero set. Placed on a sample plane,
    // the samples inside are negative and the sheet survives.
    let h = 0.1f32;
    let spec = GridSpec::new(Vec3::new(-1.5, -1.5, -0.5), h, UVec3::new(31, 31, 11)).unwrap();
    let z_between = spec.origin.z + 5.5 * h;
    let z_on = spec.origin.z + 5.0 * h;
    for (name, zc, vanishes) in [
        ("between samples", z_between, true),
        ("on a sample plane", z_on, false),
    ] {
        let slab = cuboid(Vec3::new(1.0, 1.0, h / 8.0))
            .unwrap()
            .map_positions(|p| p + Vec3::new(0.0, 0.0, zc))
            .unwrap();
        for method in SignMethod::ALL {
            let sdf = MeshSdf::new(&slab, method);
            let (grid, stats) = bake_mesh(&sdf, &spec, None);
            // Sample by sample, the signs are those of the exact winding number.
            check_against_oracles(&format!("{name} {method}"), &slab, &grid, |w| w > 0.5, 0.1);
            assert_eq!(stats.inside_samples == 0, vanishes, "{name} {method}");
        }
        // What is lost, as `eval` measures it: near-surface points inside the slab where the
        // grid is outside. The oracle counts them directly.
        let sdf = MeshSdf::new(&slab, SignMethod::FastWinding);
        let (grid, _) = bake_mesh(&sdf, &spec, None);
        let pts: Vec<Vec3> = (0..4000)
            .map(|k| {
                let t = k as f32 / 4000.0;
                Vec3::new(
                    1.8 * (t * 37.0).fract() - 0.9,
                    1.8 * (t * 61.0).fract() - 0.9,
                    zc + h * (0.5 * (t * 11.0).fract() - 0.25),
                )
            })
            // Points on the slab's faces have no side.
            .filter(|p| mesh_distance_f64(&slab, p.as_dvec3()) > 1e-6)
            .collect();
        let stats = compare(&grid, &sdf, &pts, &CompareOptions::default());
        let inside: Vec<&Vec3> = pts
            .iter()
            .filter(|p| winding_f64(&slab, p.as_dvec3()) > 0.5)
            .collect();
        let lost = inside.iter().filter(|p| grid.sample(***p) > 0.0).count();
        assert_eq!(stats.reference_inside, inside.len(), "{name}");
        assert_eq!(stats.lost_inside, lost, "{name}");
        if vanishes {
            assert_eq!(lost, inside.len(), "{name}: the whole slab is lost");
            assert!(lost > 0);
        } else {
            // The samples on the slab's plane are inside: the linear interpolant between
            // -h/8 there and +7h/8 a voxel away crosses zero h/8 out, so the sheet keeps its
            // thickness h/4 and nothing is lost.
            assert_eq!(lost, 0, "{name}");
        }
    }
}

#[test]
fn points_whose_squared_distances_overflow_f32_get_answers_not_panics() {
    // Beyond ~1.8e19 from the mesh, squared distances overflow f32 and the BVH searches found
    // "nothing closer than infinity": query_batch and the bake indexed triangle u32::MAX (a
    // panic), the scalar query expected a triangle. Now the distance is exact where f32 can
    // hold it (f64 oracle), infinite where it cannot, and every method says outside.
    let (bx, _) = sdfbake::mesh::load(common::data_dir().join("box.obj")).unwrap();
    let pts = [
        Vec3::new(1e20, 0.0, 0.0),
        Vec3::new(-3e25, 2e25, 1.0),
        Vec3::new(0.0, 0.0, -3e38),
        Vec3::splat(3e38), // 5.2e38 away: beyond f32
    ];
    for method in SignMethod::ALL {
        let sdf = MeshSdf::new(&bx, method);
        let mut d = vec![0.0f32; pts.len()];
        sdf.query_batch(&pts, &mut d, None);
        for (k, &p) in pts.iter().enumerate() {
            let truth = mesh_distance_f64(&bx, p.as_dvec3());
            for v in [d[k], sdf.signed_distance(p)] {
                if truth > f32::MAX as f64 {
                    assert_eq!(v, f32::INFINITY, "{method} at {p}");
                } else {
                    assert!(v > 0.0, "{method} at {p}: {v}");
                    assert!(
                        ((v as f64) - truth).abs() <= 1e-6 * truth,
                        "{method} at {p}: {v} vs {truth}"
                    );
                }
            }
        }
        // A bake whose samples are 1e30 apart: the box is a speck at the centre sample.
        let spec = GridSpec::from_bounds_voxel(bx.bounds(), 1e30, 2.0).unwrap();
        let (g, stats) = bake_mesh(&sdf, &spec, None);
        assert_eq!(stats.inside_samples, 1, "{method}");
        for (n, p) in positions(&spec).into_iter().enumerate() {
            let truth = mesh_distance_f64(&bx, p.as_dvec3());
            let v = g.values()[n];
            if p == Vec3::ZERO {
                assert_eq!(v, -0.25, "{method}");
            } else {
                assert!(
                    v > 0.0 && ((v as f64) - truth).abs() <= 1e-6 * truth,
                    "{method} at {p}: {v}"
                );
            }
        }
    }
}
