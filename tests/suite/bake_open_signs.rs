//! The capped sign path of open meshes (`bake::caps`, `SignPath::Capped`) against its slow
//! twins: the fast winding number evaluated at every sample on its own, and the exact winding
//! number (all solid angles, written here in f64) on a subset.

use crate::common;

use glam::Vec3;
use sdfbake::bake::bake_mesh;
use sdfbake::bake::sign::{SignPath, sign_capped_always};
use sdfbake::grid::GridSpec;
use sdfbake::mesh::TriMesh;
use sdfbake::query::{MeshSdf, SignMethod};

/// Bakes `m` at `res` and checks every sample's sign against the per-sample fast winding number
/// (where it is 0.02 or more from 1/2), and `exact` evenly spread samples against the exact
/// winding number (same margin). Returns the number of samples checked against each.
fn check(name: &str, m: &TriMesh, res: u32, exact: usize) -> (usize, usize, SignPath) {
    let sdf = MeshSdf::new(m, SignMethod::FastWinding);
    assert!(!sdf.is_closed(), "{name}");
    let spec = GridSpec::from_bounds_res(m.bounds(), res, 2.0).unwrap();
    let (g, stats) = bake_mesh(&sdf, &spec, None);
    // The capped path on its own, on the same exact distances, whatever path the bake chose.
    let mut capped: Vec<f32> = g.values().iter().map(|v| v.abs()).collect();
    let cs = sign_capped_always(&sdf, &spec, &mut capped).expect("open");
    assert_eq!(cs.path, SignPath::Capped);
    let mut stack = Vec::new();
    let (mut fast_checked, mut exact_checked) = (0, 0);
    let n = g.values().len();
    let every = (n / exact.max(1)).max(1);
    for (s, (&v, &vc)) in g.values().iter().zip(&capped).enumerate() {
        if v == 0.0 {
            continue;
        }
        assert_eq!(v.abs(), vc.abs());
        let c = spec.coords(s);
        let p = spec.position(c.x, c.y, c.z);
        let w = sdf.winding_number(p, &mut stack);
        if (w - 0.5).abs() > 0.02 {
            fast_checked += 1;
            assert_eq!(
                v < 0.0,
                w > 0.5,
                "{name}: sample {c} at {p}: {v} but fast w = {w}"
            );
            assert_eq!(
                vc < 0.0,
                w > 0.5,
                "{name} capped: sample {c}: {vc}, w = {w}"
            );
        }
        if s % every == 0 {
            let we = common::winding_f64(sdf.mesh(), p.as_dvec3());
            if (we - 0.5).abs() > 0.02 {
                exact_checked += 1;
                assert_eq!(
                    v < 0.0,
                    we > 0.5,
                    "{name}: sample {c} at {p}: {v} but exact w = {we}"
                );
                assert_eq!(
                    vc < 0.0,
                    we > 0.5,
                    "{name} capped: sample {c}: {vc}, w = {we}"
                );
            }
        }
    }
    (fast_checked, exact_checked, stats.sign.path)
}

#[test]
fn capped_signs_of_open_spheres_match_the_winding_number() {
    // An icosphere with a top hole and a side window, and a hemisphere cup.
    let keep = |f: &dyn Fn(Vec3) -> bool| common::sphere_part(3, f);
    // Small holes (the capped path), and the cup's mouth, as wide as the mesh (the lattice
    // path: the caps would reach most of the grid).
    let holed = keep(&|c| c.y < 0.9 && !(c.x > 0.9 && c.z.abs() < 0.2 && c.y.abs() < 0.2));
    let cup = keep(&|c| c.y < 0.05);
    for (name, m, path) in [
        ("holed sphere", holed, SignPath::Capped),
        ("cup", cup, SignPath::Lattice),
    ] {
        for res in [17, 32] {
            let (f, e, p) = check(name, &m, res, 2000);
            assert!(f > 1000 && e > 200, "{name}: {f} {e}");
            // The bake's own choice; the capped path was checked above either way.
            assert!(
                p == path || p == SignPath::Lattice,
                "{name} at {res}: {p:?}"
            );
        }
    }
}

#[test]
fn capped_signs_of_open_corpus_meshes_match_the_winding_number() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    let mut capped = Vec::new();
    for name in [
        "stanford-bunny.obj",
        "beetle.obj",
        "featuretype.obj",
        "teapot.obj",
        "suzanne.obj",
        "2CylinderEngine.glb",
    ] {
        let (m, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        let exact = if m.num_triangles() > 50_000 { 40 } else { 400 };
        let (f, e, path) = check(name, &m, 24, exact);
        assert!(f > 2000 && e > exact / 4, "{name}: {f} {e}");
        if path == SignPath::Capped {
            capped.push(name);
        }
    }
    // The scans and CAD meshes with small holes take the capped path.
    for name in ["stanford-bunny.obj", "suzanne.obj"] {
        assert!(capped.contains(&name), "{name} was not capped: {capped:?}");
    }
}

/// The capped path steps aside where the caps' work would dwarf the lattice's: beetle's holes
/// are as large as the mesh, so at 128³ (under half its bricks near the caps, and a lattice
/// that carries nothing) 841,904 samples lie near its caps against 21,348 by its surface. It
/// once took the capped path there, 3 times slower than the lattice. The engine at 128³, whose
/// gaps are zipped shut, stays capped. Either way the signs equal the capped path's wherever
/// the fast winding number is clear of 1/2.
#[test]
fn the_capped_path_steps_aside_where_the_caps_outweigh_the_surface() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    for (name, want) in [
        ("beetle.obj", SignPath::Lattice),
        ("2CylinderEngine.glb", SignPath::Capped),
    ] {
        let (m, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
        let spec = GridSpec::from_bounds_dims(m.bounds(), glam::UVec3::splat(128), 2.0).unwrap();
        let (g, stats) = bake_mesh(&sdf, &spec, None);
        assert_eq!(stats.sign.path, want, "{name}");
        if want == SignPath::Lattice {
            let mut capped: Vec<f32> = g.values().iter().map(|v| v.abs()).collect();
            let cs = sign_capped_always(&sdf, &spec, &mut capped).expect("open");
            assert!(
                stats.sign.winding_evaluations < cs.winding_evaluations,
                "{name}: lattice {} against capped {} winding numbers",
                stats.sign.winding_evaluations,
                cs.winding_evaluations
            );
            let mut stack = Vec::new();
            for (s, (&v, &vc)) in g.values().iter().zip(&capped).enumerate().step_by(7) {
                let c = spec.coords(s);
                let w = sdf.winding_number(spec.position(c.x, c.y, c.z), &mut stack);
                if v != 0.0 && (w - 0.5).abs() > 0.02 {
                    assert_eq!(v < 0.0, vc < 0.0, "{name}: sample {c}, w = {w}");
                }
            }
        }
    }
}

/// 2CylinderEngine.glb's 13,308 boundary edges are mostly seams (T-junctions between CAD
/// patches). Closed by slivers (`Caps::build`), its caps reach under half the grid, and since
/// its boundary runs beside nearly every surface cell (the lattice could carry nothing) the
/// capped path signs it: the signs still equal the per-sample fast winding number and, on a
/// subset, the exact one. Before the seams were closed its caps reached nearly every brick
/// and the lattice path ran.
#[test]
fn the_engine_with_its_seams_closed_takes_the_capped_path() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    let (m, _) = sdfbake::mesh::load(dir.join("2CylinderEngine.glb")).unwrap();
    let (f, e, path) = check("2CylinderEngine.glb", &m, 64, 40);
    assert_eq!(path, SignPath::Capped);
    assert!(f > 20_000 && e > 10, "{f} {e}");
}

/// The caps' coarse-then-full winding number (`Caps::winding_number_about`) answers every
/// comparison with `level +- CAP_MARGIN`-sized margins as the full evaluation does, near the
/// caps and away from them, and its coarse pass stays within half the clearance of the exact
/// value.
#[test]
fn caps_winding_about_a_level_agrees_with_the_full_evaluation() {
    use sdfbake::bake::caps::Caps;
    use sdfbake::query::winding_number::{COARSE_BETA, COARSE_CLEAR};
    use sdfbake::query::{FastWinding, MeshBvh};
    let mut meshes = vec![
        sdfbake::mesh::load(common::data_dir().join("bunny.obj"))
            .unwrap()
            .0,
    ];
    match common::corpus_dir() {
        Some(dir) => {
            for n in [
                "stanford-bunny.obj",
                "suzanne.obj",
                "featuretype.obj",
                "teapot.obj",
            ] {
                meshes.push(sdfbake::mesh::load(dir.join(n)).unwrap().0);
            }
        }
        None => common::skip("caps of the open corpus meshes"),
    }
    let mut tested = 0;
    for mesh in &meshes {
        let Some(caps) = Caps::build(mesh) else {
            continue;
        };
        tested += 1;
        let cm = caps.mesh();
        let mut coarse = FastWinding::build(&MeshBvh::build(cm));
        coarse.beta = COARSE_BETA;
        // Points around the caps: their corners jittered by up to 2% of the mesh's diagonal,
        // and uniform ones in the mesh's box.
        let reach = 0.02 * mesh.bounds().diagonal();
        let mut r = common::Rng::new(57);
        let b = mesh.bounds();
        let mut pts: Vec<Vec3> = (0..2000)
            .map(|i| {
                let t = cm.triangle(i % cm.num_triangles());
                t[i % 3] + r.v(reach)
            })
            .collect();
        pts.extend((0..1000).map(|_| r.in_box(b)));
        let mut stack = Vec::new();
        for &p in &pts {
            let exact = caps.winding_number_exact(p);
            let err = (coarse.winding_number(p, &mut stack) - exact).abs();
            assert!(err < 0.5 * COARSE_CLEAR, "coarse caps error {err} at {p}");
            let full = caps.winding_number(p, &mut stack);
            for k in [0.0f64, 1.0, 2.0] {
                let level = k - 0.5;
                let w = caps.winding_number_about(p, level, 0.05, &mut stack);
                for m in [0.0, 0.05] {
                    assert_eq!(w > level + m, full > level + m, "at {p}");
                    assert_eq!(w < level - m, full < level - m, "at {p}");
                }
            }
        }
    }
    assert!(tested > 0, "no mesh with caps");
}

/// The lattice path carries its corners' winding numbers to the samples of cells that hold
/// surface, by the crossings of the segment between them, where the boundary's field bounds
/// the drift (`bake::boundary`). Signs equal per-sample evaluation: exact winding numbers for
/// `--sign winding` (always the lattice path on open meshes), fast ones for the default (a cup
/// whose mouth is as wide as the mesh, so its caps would reach the whole grid). On a sphere
/// with a small hole at 40, fewer winding numbers are evaluated (lattice included) than there
/// are samples next to the surface: 6,103 for 6,592; before, every sample of a cell holding
/// surface was evaluated on its own (26,916).
#[test]
fn lattice_signs_carried_from_the_corners_match_per_sample_winding_numbers() {
    use sdfbake::bake::boundary::BoundaryField;
    let keep = |f: &dyn Fn(Vec3) -> bool| common::sphere_part(4, f);
    let cup = keep(&|c| c.y < 0.05);
    let holed = keep(&|c| c.y < 0.95);
    for (name, m, method) in [
        ("cup", &cup, SignMethod::FastWinding),
        ("holed sphere", &holed, SignMethod::Winding),
    ] {
        assert!(BoundaryField::build(m).is_some());
        let sdf = MeshSdf::new(m, method);
        let spec = GridSpec::from_bounds_res(m.bounds(), 40, 2.0).unwrap();
        let (g, stats) = bake_mesh(&sdf, &spec, None);
        assert_eq!(stats.sign.path, SignPath::Lattice, "{name}");
        if method == SignMethod::Winding {
            let near = g
                .values()
                .iter()
                .filter(|v| v.abs() <= 0.87 * spec.voxel_size)
                .count();
            assert!(
                (stats.sign.winding_evaluations as usize) < near,
                "{name}: {} winding numbers for {near} samples next to the surface",
                stats.sign.winding_evaluations
            );
        }
        let mut stack = Vec::new();
        let mut checked = 0;
        for (n, &v) in g.values().iter().enumerate() {
            if v == 0.0 || (method == SignMethod::Winding && n % 5 != 0) {
                continue;
            }
            let c = spec.coords(n);
            let p = spec.position(c.x, c.y, c.z);
            let w = match method {
                SignMethod::Winding => common::winding_f64(sdf.mesh(), p.as_dvec3()),
                _ => sdf.winding_number(p, &mut stack),
            };
            if (w - 0.5).abs() > 0.02 {
                checked += 1;
                assert_eq!(v < 0.0, w > 0.5, "{name}: sample {c} at {p}: {v}, w = {w}");
            }
        }
        assert!(checked > 5000, "{name}: {checked}");
    }
}
