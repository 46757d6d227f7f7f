//! Signs of the mesh SDF against oracles on the corpus: on closed meshes, the exact winding
//! number (solid angles) on a subset and the signed ray-crossing count (an exact equivalent for
//! closed meshes, by a separate algorithm) on 100k points; on open and messy meshes, the
//! disagreement rate with the exact winding number is measured and must stay below 0.1%.

use crate::common;

use glam::Vec3;
use rayon::prelude::*;
use sdfbake::mesh::TriMesh;
use sdfbake::query::{MeshSdf, SignMethod, closest_point_mesh_brute};

fn random_points(m: &TriMesh, n: usize, seed: u64) -> Vec<Vec3> {
    let b = m.bounds().padded(0.1 * m.bounds().diagonal());
    let mut r = common::Rng::new(seed);
    (0..n)
        .map(|_| b.min + b.size() * Vec3::new(r.f(), r.f(), r.f()))
        .collect()
}

/// Closed corpus meshes: 100% agreement with the exact winding number.
#[test]
fn closed_corpus_meshes_sign_like_the_exact_winding_number() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    let facts = common::corpus_facts(&dir);
    let mut checked = 0;
    for (name, f) in &facts {
        if !f["watertight"].as_bool().unwrap() {
            continue;
        }
        let (mesh, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        let sdf = MeshSdf::new(&mesh, SignMethod::FastWinding);
        let diag = mesh.bounds().diagonal();
        let pts = random_points(&mesh, 100_000, 11);
        let mut d = vec![0.0f32; pts.len()];
        sdf.query_batch(&pts, &mut d, None);
        // Oracle 1, all points: signed crossings along a ray equal the winding number of a
        // closed mesh; watertight ray-triangle tests count each crossing once.
        let mut stack = Vec::new();
        let mut wrong = 0;
        let mut excluded = 0;
        for (i, &p) in pts.iter().enumerate() {
            if d[i].abs() < 1e-6 * diag {
                excluded += 1;
                continue;
            }
            let (_, w) =
                sdf.ray_crossings(p, Vec3::new(0.3141, 0.9265, 0.3589).normalize(), &mut stack);
            if (w > 0) != (d[i] < 0.0) {
                wrong += 1;
            }
        }
        assert_eq!(
            wrong, 0,
            "{name}: {wrong} signs differ from the crossing count ({excluded} excluded)"
        );
        // Oracle 2, a subset: the exact winding number by solid angles, and brute-force distance.
        let subset = (40_000_000 / mesh.num_triangles()).clamp(200, 5000);
        let idx: Vec<usize> = (0..pts.len()).step_by(pts.len() / subset).collect();
        idx.par_iter().for_each(|&i| {
            let p = pts[i];
            if d[i].abs() < 1e-6 * diag {
                return;
            }
            let w = sdf.winding_number_exact(p);
            assert_eq!(
                w > 0.5,
                d[i] < 0.0,
                "{name}: point {p} has exact w {w} but distance {}",
                d[i]
            );
            if i % 4 == 0 {
                let brute = closest_point_mesh_brute(sdf.mesh(), p).distance();
                assert!(
                    (brute - d[i].abs()).abs() <= 1e-6 * diag,
                    "{name}: |d| {} vs brute {brute}",
                    d[i]
                );
            }
        });
        checked += 1;
    }
    assert!(checked >= 8, "only {checked} closed meshes checked");
}

/// Open and messy corpus meshes: the fast winding number's sign disagrees with the exact one at
/// under 0.1% of random points in the padded box.
#[test]
fn messy_corpus_meshes_disagree_with_exact_winding_below_a_tenth_of_a_percent() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    for name in [
        "stanford-bunny.obj",
        "teapot.obj",
        "suzanne.obj",
        "beetle.obj",
        "featuretype.obj",
        "2CylinderEngine.glb",
        "CesiumMilkTruck.glb",
    ] {
        let (mesh, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        let sdf = MeshSdf::new(&mesh, SignMethod::FastWinding);
        // Enough points to resolve 0.1%, within a budget of exact solid angles.
        let n = (300_000_000 / mesh.num_triangles()).clamp(4000, 20000);
        let pts = random_points(&mesh, n, 23);
        let mut d = vec![0.0f32; n];
        sdf.query_batch(&pts, &mut d, None);
        let diag = mesh.bounds().diagonal();
        let wrong: usize = (0..n)
            .into_par_iter()
            .filter(|&i| {
                d[i].abs() >= 1e-6 * diag
                    && (sdf.winding_number_exact(pts[i]) > 0.5) != (d[i] < 0.0)
            })
            .count();
        let rate = wrong as f64 / n as f64;
        eprintln!(
            "{name}: {wrong} of {n} signs differ from the exact winding number ({:.4}%)",
            100.0 * rate
        );
        assert!(rate < 1e-3, "{name}: disagreement {:.4}%", 100.0 * rate);
    }
}

/// The corpus chair is a double-sided soup: every face is there twice, once each way, so the
/// winding number is 0 everywhere and nothing is inside. sdfbake's documented behaviour: such a
/// mesh bakes as a thin shell, every distance positive and exact (an unsigned distance field of
/// the sheets), rather than guessing a solid that the file does not describe.
#[test]
fn double_sided_chair_is_a_thin_shell_with_positive_exact_distances() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    let (mesh, _) = sdfbake::mesh::load(dir.join("chair_model.obj")).unwrap();
    let sdf = MeshSdf::new(&mesh, SignMethod::FastWinding);
    let pts = random_points(&mesh, 5000, 29);
    let mut d = vec![0.0f32; pts.len()];
    sdf.query_batch(&pts, &mut d, None);
    let max_w = pts
        .par_iter()
        .step_by(10)
        .map(|&p| sdf.winding_number_exact(p).abs())
        .reduce(|| 0.0, f64::max);
    assert!(max_w < 0.01, "chair winding number reaches {max_w}");
    assert!(d.iter().all(|&x| x >= 0.0), "a chair point came out inside");
    for (i, &p) in pts.iter().enumerate().step_by(50) {
        let brute = closest_point_mesh_brute(sdf.mesh(), p).distance();
        assert!((brute - d[i]).abs() <= 1e-6 * mesh.bounds().diagonal());
    }
}

/// Regression: horse.obj has a folded spike whose angle-weighted vertex normal nearly cancels,
/// and pseudo-normal signs were wrong on 0.6% of the points around it. Degenerate pseudo-normals
/// now fall back to the winding number, so pseudo-normal signs on clean closed meshes agree with
/// the crossing count everywhere.
#[test]
fn pseudo_normal_signs_survive_folded_spikes_on_closed_meshes() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    for name in ["horse.obj", "spot.obj", "fandisk.obj"] {
        let (mesh, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        let sdf = MeshSdf::new(&mesh, SignMethod::PseudoNormal);
        let pts = random_points(&mesh, 30_000, 31);
        let mut d = vec![0.0f32; pts.len()];
        sdf.query_batch(&pts, &mut d, None);
        let diag = mesh.bounds().diagonal();
        let dir_ray = Vec3::new(0.3141, 0.9265, 0.3589).normalize();
        let wrong = pts
            .par_iter()
            .zip(&d)
            .filter(|&(&p, &v)| {
                v.abs() >= 1e-6 * diag
                    && (sdf.ray_crossings(p, dir_ray, &mut Vec::new()).1 > 0) != (v < 0.0)
            })
            .count();
        assert_eq!(
            wrong, 0,
            "{name}: {wrong} pseudo-normal signs differ from the crossing count"
        );
    }
}

/// Points half uniform in the padded box, half within about 1% of the diagonal of the surface.
fn near_and_far_points(m: &TriMesh, n: usize, seed: u64) -> Vec<Vec3> {
    let mut pts = random_points(m, n / 2, seed);
    let mut r = common::Rng::new(seed + 1);
    let reach = 0.01 * m.bounds().diagonal();
    for _ in 0..n - n / 2 {
        let t = ((r.f() * m.num_triangles() as f32) as usize).min(m.num_triangles() - 1);
        let [a, b, c] = m.triangle(t);
        let (u, v) = (r.f().sqrt(), r.f());
        let s = a * (1.0 - u) + b * (u * (1.0 - v)) + c * (u * v);
        pts.push(s + r.v(reach));
    }
    pts
}

/// The coarse pass of `winding_number_for_side` decides a side only where it is
/// `COARSE_CLEAR` from 1/2; its error against the exact winding number must stay under half
/// of that, near the surface and away from it, on open, messy, CAD and closed meshes.
#[test]
fn coarse_estimates_stay_within_half_the_clearance() {
    use sdfbake::query::winding_number::{COARSE_BETA, COARSE_CLEAR};
    use sdfbake::query::{FastWinding, MeshBvh, winding_number_exact};
    let mut meshes: Vec<(String, TriMesh)> = ["bunny.obj", "torus.obj", "scene.gltf"]
        .iter()
        .map(|n| {
            let m = sdfbake::mesh::load(common::data_dir().join(n)).unwrap().0;
            (n.to_string(), m)
        })
        .collect();
    match common::corpus_dir() {
        Some(dir) => {
            for n in [
                "2CylinderEngine.glb",
                "featuretype.obj",
                "beetle.obj",
                "mode5.gltf",
                "cycloidal.obj",
                "CesiumMilkTruck.glb",
                "stanford-bunny.obj",
                "armadillo.obj",
            ] {
                meshes.push((n.to_string(), sdfbake::mesh::load(dir.join(n)).unwrap().0));
            }
        }
        None => common::skip("coarse winding estimates on the corpus meshes"),
    }
    for (name, mesh) in &meshes {
        let mut fast = FastWinding::build(&MeshBvh::build(mesh));
        fast.beta = COARSE_BETA;
        let n = (100_000_000 / mesh.num_triangles()).clamp(500, 4000);
        let pts = near_and_far_points(mesh, n, 41);
        let worst = pts
            .par_iter()
            .map_init(Vec::new, |stack, &p| {
                (fast.winding_number(p, stack) - winding_number_exact(mesh, p)).abs()
            })
            .reduce(|| 0.0, f64::max);
        eprintln!("{name}: coarse winding number off by at most {worst:.4} at {n} points");
        assert!(worst < 0.5 * COARSE_CLEAR, "{name}: coarse error {worst}");
    }
}

/// `winding_number_for_side` answers every comparison with 1/2 as the full fast winding number
/// does (the bakes' signs depend on it, not on the values).
#[test]
fn winding_for_side_agrees_with_the_fast_winding_number_about_one_half() {
    let mut meshes = vec![
        sdfbake::mesh::load(common::data_dir().join("bunny.obj"))
            .unwrap()
            .0,
    ];
    if let Some(dir) = common::corpus_dir() {
        meshes.push(sdfbake::mesh::load(dir.join("beetle.obj")).unwrap().0);
    }
    for mesh in &meshes {
        let sdf = MeshSdf::new(mesh, SignMethod::FastWinding);
        let pts = near_and_far_points(mesh, 20_000, 43);
        let mut stack = Vec::new();
        let mut coarse_taken = 0;
        for &p in &pts {
            let full = sdf.winding_number(p, &mut stack);
            for margin in [0.0, 0.1] {
                let w = sdf.winding_number_for_side(p, margin, &mut stack);
                coarse_taken += usize::from(w != full);
                assert_eq!(w > 0.5 + margin, full > 0.5 + margin, "at {p}");
                assert_eq!(w < 0.5 - margin, full < 0.5 - margin, "at {p}");
            }
        }
        assert!(coarse_taken > 0, "the coarse pass never answered");
    }
}

/// `MeshSdf::prepare_and_query` (distances beside the winding tree's build) gives the very
/// bits of `MeshSdf::new` then `query_batch`, distances and winding numbers, on a closed, an
/// open and a CAD mesh with cut triangles.
#[test]
fn prepare_and_query_equals_new_then_query_batch() {
    use sdfbake::query::SignOptions;
    let mut meshes: Vec<TriMesh> = ["bunny.obj", "torus.obj", "scene.gltf"]
        .iter()
        .map(|n| sdfbake::mesh::load(common::data_dir().join(n)).unwrap().0)
        .collect();
    match common::corpus_dir() {
        Some(dir) => meshes.push(
            sdfbake::mesh::load(dir.join("2CylinderEngine.glb"))
                .unwrap()
                .0,
        ),
        None => common::skip("prepare_and_query on 2CylinderEngine.glb"),
    }
    for mesh in &meshes {
        let mut pts = near_and_far_points(mesh, 5000, 47);
        pts.push(Vec3::NAN);
        // (The exact winding number only where it is cheap.)
        let methods: &[SignMethod] = if mesh.num_triangles() > 20_000 {
            &[SignMethod::FastWinding]
        } else {
            &[SignMethod::FastWinding, SignMethod::Winding]
        };
        for &method in methods {
            let sdf = MeshSdf::new(mesh, method);
            let (mut d0, mut w0) = (vec![0.0f32; pts.len()], vec![0.0f32; pts.len()]);
            sdf.query_batch(&pts, &mut d0, Some(&mut w0));
            let (mut d1, mut w1) = (vec![0.0f32; pts.len()], vec![0.0f32; pts.len()]);
            let options = SignOptions {
                method,
                ..Default::default()
            };
            MeshSdf::prepare_and_query(mesh, options, &pts, &mut d1, Some(&mut w1));
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&d0), bits(&d1), "{method:?}");
            assert_eq!(bits(&w0), bits(&w1), "{method:?}");
        }
    }
}

/// Checks batch signs `d` against the per-point fast winding numbers `w` of a second batch
/// `dw` (which asked for them): the same distances everywhere, and the winding number's side
/// wherever it is 0.02 or more from 1/2 and the point is off the surface. Returns how many
/// signs were checked.
fn signs_like_fast_winding(name: &str, pts: &[Vec3], d: &[f32], dw: &[f32], w: &[f32]) -> usize {
    let mut checked = 0;
    for i in 0..pts.len() {
        assert_eq!(d[i].abs(), dw[i].abs(), "{name}: point {}", pts[i]);
        if d[i] != 0.0 && (w[i] - 0.5).abs() > 0.02 {
            checked += 1;
            assert_eq!(
                d[i] < 0.0,
                w[i] > 0.5,
                "{name}: point {} has {} but fast w = {}",
                pts[i],
                d[i],
                w[i]
            );
        }
    }
    checked
}

/// Batch queries of open meshes with small caps sign by mesh plus caps
/// (`BatchSignPath::Capped`: crossings, ray anchors, the caps' winding number near them). Its
/// slow twins: the per-point fast winding number (a batch that asks for winding numbers signs
/// every point on its own), at every point where that is 0.02 or more from 1/2, and the exact
/// winding number (f64 solid angles) on a subset, same margin. Large caps (the cup's mouth,
/// beetle's holes) keep per-point signs. Distances are the same either way.
#[test]
fn capped_batch_queries_sign_like_the_winding_number() {
    use sdfbake::query::BatchSignPath::{Capped, PerPoint};
    let holed = common::sphere_part(3, &|c| {
        c.y < 0.9 && !(c.x > 0.9 && c.z.abs() < 0.2 && c.y.abs() < 0.2)
    });
    let cup = common::sphere_part(3, &|c| c.y < 0.05);
    let mut cases = vec![
        ("holed sphere".to_string(), holed, Capped, 20_000),
        ("cup".to_string(), cup, PerPoint, 5_000),
    ];
    match common::corpus_dir() {
        Some(dir) => {
            for (name, path) in [
                ("stanford-bunny.obj", Capped),
                ("featuretype.obj", Capped),
                ("2CylinderEngine.glb", Capped),
                ("beetle.obj", PerPoint),
            ] {
                let (m, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
                cases.push((name.to_string(), m, path, 5_000));
            }
        }
        None => common::skip("capped batch queries of corpus meshes"),
    }
    for (name, mesh, path, n) in &cases {
        let sdf = MeshSdf::new(mesh, SignMethod::FastWinding);
        assert_eq!(sdf.batch_sign_path(false), *path, "{name}");
        assert_eq!(sdf.batch_sign_path(true), PerPoint, "{name}");
        let pts = near_and_far_points(mesh, *n, 53);
        let mut d = vec![0.0f32; pts.len()];
        sdf.query_batch(&pts, &mut d, None);
        let (mut dw, mut w) = (vec![0.0f32; pts.len()], vec![0.0f32; pts.len()]);
        sdf.query_batch(&pts, &mut dw, Some(&mut w));
        let checked = signs_like_fast_winding(name, &pts, &d, &dw, &w);
        assert!(checked > pts.len() / 2, "{name}: only {checked} checked");
        // The exact winding number within a budget of solid angles (debug builds).
        let subset = (4_000_000 / mesh.num_triangles()).clamp(20, 500);
        let exact: usize = (0..pts.len())
            .into_par_iter()
            .step_by(pts.len() / subset)
            .filter(|&i| {
                let we = common::winding_f64(sdf.mesh(), pts[i].as_dvec3());
                if d[i] == 0.0 || (we - 0.5).abs() <= 0.02 {
                    return false;
                }
                assert_eq!(
                    d[i] < 0.0,
                    we > 0.5,
                    "{name}: point {} has {} but exact w = {we}",
                    pts[i],
                    d[i]
                );
                true
            })
            .count();
        assert!(exact >= subset / 2, "{name}: only {exact} exact checks");
    }
}

/// A preparation for the capped paths (`MeshSdf::for_bake` of an open mesh with small caps)
/// leaves the mesh's winding tree out: capped batch queries and dense bakes count mesh plus
/// caps by rays and crossings instead, and take the caps' winding number near them. Their
/// slow twin is the fully prepared field (with the tree): the same distances, and the same
/// signs wherever its fast winding number is 0.02 or more from 1/2. A point on the surface
/// builds the tree on first use.
#[test]
fn capped_paths_need_no_winding_tree_of_the_mesh() {
    use sdfbake::bake::bake_mesh;
    use sdfbake::bake::sign::{SignPath, sign_capped_always};
    use sdfbake::grid::GridSpec;
    use sdfbake::query::{BatchSignPath, SignOptions};
    let holed = common::sphere_part(3, &|c| {
        c.y < 0.9 && !(c.x > 0.9 && c.z.abs() < 0.2 && c.y.abs() < 0.2)
    });
    let mut cases = vec![("holed sphere".to_string(), holed)];
    match common::corpus_dir() {
        Some(dir) => {
            let (m, _) = sdfbake::mesh::load(dir.join("stanford-bunny.obj")).unwrap();
            cases.push(("stanford-bunny.obj".to_string(), m));
        }
        None => common::skip("the capped paths without a winding tree, on the bunny"),
    }
    for (name, mesh) in &cases {
        let full = MeshSdf::new(mesh, SignMethod::FastWinding);
        let lean = MeshSdf::for_bake(mesh, SignOptions::default());
        assert!(full.winding_tree_built(), "{name}");
        assert!(!lean.winding_tree_built(), "{name}: left for first use");
        assert_eq!(lean.batch_sign_path(false), BatchSignPath::Capped, "{name}");
        let pts = near_and_far_points(mesh, 20_000, 71);
        let mut d = vec![0.0f32; pts.len()];
        lean.query_batch(&pts, &mut d, None);
        assert!(
            !lean.winding_tree_built(),
            "{name}: the capped query built it"
        );
        let (mut df, mut w) = (vec![0.0f32; pts.len()], vec![0.0f32; pts.len()]);
        full.query_batch(&pts, &mut df, Some(&mut w));
        let checked = signs_like_fast_winding(name, &pts, &d, &df, &w);
        assert!(
            checked > pts.len() * 9 / 10,
            "{name}: only {checked} checked"
        );
        // The dense capped path on the lean field, on the bake's distances (whatever path the
        // bake chose).
        let spec = GridSpec::from_bounds_res(mesh.bounds(), 32, 2.0).unwrap();
        let (g, _) = bake_mesh(&lean, &spec, None);
        let mut capped: Vec<f32> = g.values().iter().map(|v| v.abs()).collect();
        let cs = sign_capped_always(&lean, &spec, &mut capped).expect("open");
        assert_eq!(cs.path, SignPath::Capped);
        let mut stack = Vec::new();
        let mut checked = 0;
        for (s, &v) in capped.iter().enumerate() {
            let c = spec.coords(s);
            let p = spec.position(c.x, c.y, c.z);
            let w = full.winding_number(p, &mut stack);
            if v != 0.0 && (w - 0.5).abs() > 0.02 {
                checked += 1;
                assert_eq!(v < 0.0, w > 0.5, "{name}: sample {c} has {v}, w = {w}");
            }
        }
        assert!(
            checked > g.values().len() / 2,
            "{name}: only {checked} checked"
        );
        // A vertex: on the surface, signed by the mesh's own winding number.
        let v = mesh.positions()[mesh.triangles()[0][0] as usize];
        let mut dv = [1.0f32];
        lean.query_batch(&[v], &mut dv, None);
        assert_eq!(dv[0].abs(), 0.0, "{name}");
        assert!(lean.winding_tree_built(), "{name}: built on first use");
    }
}
