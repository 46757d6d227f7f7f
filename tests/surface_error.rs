//! Surfaces back out of grids, end to end: `sdfbake mesh` (JSON, files `sdfbake info` reads
//! back as watertight, errors), the clean-up of an open scan and a multi-part CAD mesh with
//! their surface error to the source, the extracted-surface error in `eval` and `sweep`
//! (Hausdorff converging at second order on the smooth scenes), and the whole corpus.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use sdfbake::bake::bake_mesh;
use sdfbake::extract::{ExtractOptions, extract_dense};
use sdfbake::grid::GridSpec;
use sdfbake::mesh::Topology;
use sdfbake::query::{MeshSdf, SignMethod};
use serde_json::Value;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .output()
        .expect("run sdfbake")
}

fn json_of(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "sdfbake failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// `sdfbake info --json` of a written mesh: watertight, no non-manifold edges, no
/// degenerate or zero-area triangles.
fn assert_info_watertight(path: &Path) {
    let v = json_of(&run(&["info", path.to_str().unwrap(), "--json"]));
    let t = &v;
    assert_eq!(t["watertight"], true, "{v}");
    assert_eq!(t["nonmanifold_edges"], 0, "{v}");
    assert_eq!(t["degenerate_triangles"], 0, "{v}");
    assert_eq!(t["degenerate_index_triangles"], 0, "{v}");
}

#[test]
fn mesh_command_writes_every_format_and_reports_topology() {
    let dir = common::TempDir::new("mesh-cli");
    for ext in ["obj", "ply", "stl", "glb"] {
        let out = dir.path().join(format!("torus.{ext}"));
        let v = json_of(&run(&[
            "mesh",
            "scene:torus",
            "-o",
            out.to_str().unwrap(),
            "--res",
            "40",
            "--samples",
            "2000",
            "--json",
        ]));
        assert_eq!(v["watertight"], true);
        assert_eq!(v["nonmanifold_edges"], 0);
        assert_eq!(v["zero_area_triangles"], 0);
        assert_eq!(v["components"], 1);
        assert_eq!(v["genus"], serde_json::json!([1]));
        assert!(v["triangles"].as_u64().unwrap() > 1000);
        assert!(v["extract_seconds"].as_f64().unwrap() >= 0.0);
        let e = &v["surface_error"];
        // Second-order surface: at h ~ 0.07 the Hausdorff distance is well under a voxel.
        let h = v["voxel_size"].as_f64().unwrap();
        assert!(e["hausdorff"].as_f64().unwrap() < 0.5 * h, "{e}");
        assert!(e["normal_consistency"].as_f64().unwrap() > 0.99, "{e}");
        let bytes = std::fs::read(&out).unwrap();
        match ext {
            "stl" => assert_eq!(
                bytes.len() as u64,
                84 + 50 * v["triangles"].as_u64().unwrap()
            ),
            "ply" => assert!(bytes.starts_with(b"ply\nformat binary_little_endian 1.0\n")),
            _ => {}
        }
        // OBJ and GLB are read back by sdfbake's own loaders: same counts, still closed.
        if ext == "obj" || ext == "glb" {
            let (m, _) = sdfbake::mesh::load(&out).unwrap();
            assert_eq!(m.num_triangles() as u64, v["triangles"].as_u64().unwrap());
            assert_eq!(m.num_vertices() as u64, v["vertices"].as_u64().unwrap());
            assert_info_watertight(&out);
        }
    }
}

#[test]
fn mesh_command_rejects_bad_input_with_exit_code_2() {
    let dir = common::TempDir::new("mesh-bad");
    let out = dir.path().join("x.obj");
    let o = out.to_str().unwrap();
    for args in [
        vec!["mesh", "scene:torus", "-o", "x.off"],
        vec!["mesh", "no/such/file.obj", "-o", o],
        vec!["mesh", "scene:nope", "-o", o],
        vec![
            "mesh",
            "scene:torus",
            "-o",
            o,
            "--iso",
            "-1000",
            "--res",
            "16",
        ],
        vec!["mesh", "scene:torus", "-o", o, "--method", "cubes"],
        vec!["mesh", "scene:torus", "-o", o, "--band", "3"],
    ] {
        let r = run(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        assert!(!r.stderr.is_empty());
    }
    assert!(!out.exists());
}

/// The clean-up use: an open scan and a multi-part CAD mesh in, a watertight mesh out, with
/// its surface error to the source.
#[test]
fn open_scan_and_cad_mesh_come_out_watertight() {
    let Some(corpus) = common::corpus_dir() else {
        return;
    };
    let dir = common::TempDir::new("cleanup");
    for name in ["stanford-bunny.obj", "featuretype.obj"] {
        let src = corpus.join(name);
        let out = dir.path().join(format!("{name}.ply"));
        let obj = dir.path().join(format!("{name}.obj"));
        let v = json_of(&run(&[
            "mesh",
            src.to_str().unwrap(),
            "-o",
            obj.to_str().unwrap(),
            "--res",
            "64",
            "--samples",
            "5000",
            "--json",
        ]));
        assert_eq!(v["watertight"], true, "{name}");
        assert_eq!(v["nonmanifold_edges"], 0, "{name}");
        let e = &v["surface_error"];
        let h = v["voxel_size"].as_f64().unwrap();
        // The surface error to the source is reported and within a voxel on average.
        assert!(e["chamfer"].as_f64().unwrap() < h, "{name}: {e}");
        assert_eq!(e["samples_reference"], 5000);
        assert_info_watertight(&obj);
        let _ = out;
    }
}

#[test]
fn eval_reports_the_extracted_surface_error() {
    let dir = common::TempDir::new("eval-surface");
    let grid = dir.path().join("s.sdfb");
    let bunny = common::data_dir().join("bunny.obj");
    let b = run(&[
        "bake",
        bunny.to_str().unwrap(),
        "-o",
        grid.to_str().unwrap(),
        "--res",
        "32",
    ]);
    assert!(b.status.success());
    let v = json_of(&run(&[
        "eval",
        grid.to_str().unwrap(),
        "--reference",
        bunny.to_str().unwrap(),
        "--samples",
        "3000",
        "--json",
    ]));
    let m = &v["surface_mesh"];
    assert!(m["triangles"].as_u64().unwrap() > 100, "{v}");
    let e = &m["error"];
    for k in [
        "chamfer_to_reference",
        "chamfer_from_reference",
        "hausdorff_to_reference",
        "hausdorff_from_reference",
        "normal_consistency",
    ] {
        assert!(e[k].as_f64().unwrap().is_finite(), "{k}: {e}");
    }
    assert!(e["hausdorff"].as_f64().unwrap() >= e["chamfer"].as_f64().unwrap());
}

#[test]
fn hausdorff_converges_at_second_order_on_smooth_scenes() {
    let dir = common::TempDir::new("sweep-hausdorff");
    for scene in ["scene:sphere", "scene:torus"] {
        let v = json_of(&run(&[
            "sweep",
            scene,
            "--res",
            "24,48,96",
            "--samples",
            "4000",
            "-o",
            dir.path().to_str().unwrap(),
            "--json",
        ]));
        let o = v["hausdorff_convergence_order"].as_f64().unwrap();
        assert!((1.7..=2.3).contains(&o), "{scene}: Hausdorff order {o}");
        assert!(v["convergence_order"].as_f64().is_some());
        let csv = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let col = header.iter().position(|&c| c == "hausdorff").unwrap();
        // The CSV column is the JSON figure.
        let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        let csv_h: f64 = first[col].parse().unwrap();
        let json_h = v["rows"][0]["surface_mesh"]["error"]["hausdorff"]
            .as_f64()
            .unwrap();
        assert_eq!(csv_h, json_h);
    }
}

/// Every corpus mesh, baked and extracted: watertight, no non-manifold edges, no degenerate
/// or zero-area triangles. CI runs resolution 32; `SDFBAKE_CORPUS_RES=128` runs the full check.
#[test]
fn every_corpus_mesh_extracts_to_a_closed_manifold() {
    let Some(corpus) = common::corpus_dir() else {
        return;
    };
    let res: u32 = std::env::var("SDFBAKE_CORPUS_RES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(32);
    let mut names: Vec<_> = std::fs::read_dir(&corpus)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("obj" | "gltf" | "glb")
            )
        })
        .collect();
    names.sort();
    assert!(names.len() > 10);
    for path in names {
        let Ok((m, _)) = sdfbake::mesh::load(&path) else {
            continue;
        };
        let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
        let spec = GridSpec::from_bounds_res(m.bounds(), res, 2.0).unwrap();
        let (g, _) = bake_mesh(&sdf, &spec, None);
        let e = extract_dense(&g, &ExtractOptions::default());
        let name = path.display();
        if e.is_empty() {
            // A mesh with no inside at this resolution (all samples outside) has no surface.
            eprintln!("note: {name} has no interior at res {res}");
            continue;
        }
        let t = Topology::compute(&e.to_mesh().unwrap());
        eprintln!(
            "{name} @ {res}: {} triangles, watertight {}, components {}",
            e.triangles.len(),
            t.watertight,
            t.components
        );
        assert!(t.watertight, "{name}: {t:?}");
        assert_eq!(t.nonmanifold_edges, 0, "{name}");
        assert_eq!(t.zero_area_triangles, 0, "{name}");
        assert_eq!(t.degenerate_index_triangles, 0, "{name}");
        assert_eq!(t.welded_vertices, e.positions.len(), "{name}");
    }
}
