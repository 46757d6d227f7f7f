//! Dense mesh bakes against oracles: every sample's magnitude equals the scalar BVH closest
//! point (itself proven equal to brute force in `query_closest`) and brute force on a subset;
//! every sign equals the exact winding number where it is cheap to compute (a subset) and the
//! signed ray-crossing count (its exact equivalent on closed meshes) everywhere; bakes are
//! bit-identical for 1 and N threads; all sign methods agree on a clean closed mesh.

use crate::common;

use glam::Vec3;
use rayon::prelude::*;
use sdfbake::bake::bake_mesh;
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::mesh::TriMesh;
use sdfbake::query::{MeshSdf, QueryScratch, SignMethod, closest_point_mesh_brute};

fn spec_for(m: &TriMesh, res: u32) -> GridSpec {
    GridSpec::from_bounds_res(m.bounds(), res, 2.0).unwrap()
}

/// Checks every sample of `grid` baked from `sdf`: magnitude against the scalar BVH query
/// (brute force on every 97th sample), sign against crossings (closed meshes) or the fast
/// winding number (open meshes), and the exact winding number on every 211th sample. With
/// `full`, brute force checks every 5th sample and the exact winding number every 29th (small
/// meshes; the BVH check of every sample is tied to brute force by query_closest, and on closed
/// meshes the crossing count, exact there, checks every sign).
fn check_grid(name: &str, sdf: &MeshSdf, grid: &DenseGrid, full: bool) {
    let spec = grid.spec();
    let diag = sdf.mesh().bounds().diagonal();
    let tol = 1e-6 * diag;
    let dir = Vec3::new(0.3141, 0.9265, 0.3589).normalize();
    let closed = sdf.is_closed();
    let failures: Vec<String> = (0..spec.num_samples() as usize)
        .into_par_iter()
        .map_init(
            || (QueryScratch::default(), Vec::new()),
            |(scratch, stack), s| {
                let c = spec.coords(s);
                let p = spec.position(c.x, c.y, c.z);
                let v = grid.values()[s];
                let u = sdf.closest_point(p, scratch).distance();
                if (u - v.abs()).abs() > tol {
                    return Some(format!(
                        "{name} sample {c}: |value| {} but BVH distance {u}",
                        v.abs()
                    ));
                }
                if s % (if full { 5 } else { 97 }) == 0 {
                    let b = closest_point_mesh_brute(sdf.mesh(), p).distance();
                    if (b - v.abs()).abs() > tol {
                        return Some(format!(
                            "{name} sample {c}: |value| {} but brute force {b}",
                            v.abs()
                        ));
                    }
                }
                if u < tol {
                    return None; // on the surface: either sign is right
                }
                let inside = if closed {
                    sdf.ray_crossings(p, dir, stack).1 > 0
                } else {
                    sdf.winding_number(p, stack) > 0.5
                };
                if inside != (v < 0.0) {
                    return Some(format!(
                        "{name} sample {c}: value {v} but inside = {inside}"
                    ));
                }
                if s % (if full { 29 } else { 211 }) == 0
                    && (sdf.winding_number_exact(p) > 0.5) != inside
                {
                    return Some(format!("{name} sample {c}: exact winding disagrees"));
                }
                None
            },
        )
        .flatten()
        .collect();
    assert!(
        failures.is_empty(),
        "{} failures, first: {:?}",
        failures.len(),
        &failures[..failures.len().min(5)]
    );
}

#[test]
fn bundled_bunny_bakes_exactly_at_64() {
    let (m, _) = sdfbake::mesh::load(common::data_dir().join("bunny.obj")).unwrap();
    let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
    let (grid, stats) = bake_mesh(&sdf, &spec_for(&m, 64), None);
    assert!(stats.inside_samples > 0);
    // The counts and range taken on the way, against a fresh read of the values.
    let v = grid.values();
    assert_eq!(
        stats.inside_samples,
        v.iter().filter(|&&x| x < 0.0).count() as u64
    );
    assert_eq!(stats.nan_samples, 0);
    let serial = v
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    assert_eq!(stats.value_range, serial);
    // A closed mesh: free-space regions, one winding number per block of them (the others by
    // crossings from it): 153 for 1,209 regions; before, one per region.
    assert!(sdf.is_closed());
    assert_eq!(stats.sign.path, sdfbake::bake::sign::SignPath::Regions);
    assert!(
        stats.sign.winding_evaluations * 4 < stats.sign.regions,
        "{} winding numbers for {} regions",
        stats.sign.winding_evaluations,
        stats.sign.regions
    );
    check_grid("bunny.obj", &sdf, &grid, true);
}

#[test]
fn corpus_meshes_bake_exactly_at_64() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    // Closed (regions path), inside out (repaired), and open (lattice path): every sample
    // against the BVH (itself equal to brute force, see query_closest) and crossings or the
    // fast winding number; brute force and the exact winding number on subsets.
    for name in [
        "spot.obj",
        "armadillo.obj",
        "horse.obj",
        "stanford-bunny.obj",
        "teapot.obj",
    ] {
        let (m, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
        let (grid, _) = bake_mesh(&sdf, &spec_for(&m, 64), None);
        check_grid(name, &sdf, &grid, false);
    }
}

#[test]
fn bakes_are_bit_identical_for_one_and_many_threads() {
    let (m, _) = sdfbake::mesh::load(common::data_dir().join("torus.obj")).unwrap();
    for method in SignMethod::ALL {
        if method == SignMethod::Winding {
            continue; // same code path as FastWinding with a slower evaluator
        }
        let sdf = MeshSdf::new(&m, method);
        let spec = spec_for(&m, 48);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let many = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        let (a, _) = one.install(|| bake_mesh(&sdf, &spec, None));
        let (b, _) = many.install(|| bake_mesh(&sdf, &spec, None));
        let same = a
            .values()
            .iter()
            .zip(b.values())
            .all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(same, "{method}: 1-thread and 4-thread bakes differ");
    }
}

#[test]
fn sign_methods_agree_on_clean_closed_meshes() {
    // The box has faces in grid planes: rows run inside a face's plane, the hard case for
    // scanline parity.
    for name in ["torus.obj", "box.obj", "capsule.obj"] {
        let (m, _) = sdfbake::mesh::load(common::data_dir().join(name)).unwrap();
        let spec = spec_for(&m, 40);
        let reference = bake_mesh(&MeshSdf::new(&m, SignMethod::Winding), &spec, None).0;
        for method in [
            SignMethod::FastWinding,
            SignMethod::PseudoNormal,
            SignMethod::RayParity,
        ] {
            let (g, _) = bake_mesh(&MeshSdf::new(&m, method), &spec, None);
            let differ = g
                .values()
                .iter()
                .zip(reference.values())
                .filter(|(a, b)| (**a < 0.0) != (**b < 0.0))
                .count();
            assert_eq!(
                differ, 0,
                "{name}: {method} signs differ from exact winding at {differ} samples"
            );
            assert!(
                g.values()
                    .iter()
                    .zip(reference.values())
                    .all(|(a, b)| a.abs() == b.abs())
            );
        }
    }
}

#[test]
fn progress_reaches_the_total() {
    let (m, _) = sdfbake::mesh::load(common::data_dir().join("box.obj")).unwrap();
    let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
    let last = std::sync::Mutex::new((0u64, 0u64));
    let cb = |d: u64, t: u64| {
        let mut l = last.lock().unwrap();
        if d > l.0 {
            *l = (d, t);
        }
    };
    let _ = bake_mesh(&sdf, &spec_for(&m, 20), Some(&cb));
    let (d, t) = *last.lock().unwrap();
    assert!(t > 0 && d == t, "progress ended at {d} of {t}");
}
