//! `sdfbake info` run as a real binary: on good files its JSON reports what the library
//! computes; on every bad file it exits with code 2 and a message naming the file, never a
//! panic.

use crate::common;

use std::path::Path;
use std::process::Command;

use sdfbake::mesh::{self, Topology};
use serde_json::Value;

fn info(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .arg("info")
        .args(args)
        .output()
        .expect("run sdfbake")
}

fn info_json(path: &Path) -> Value {
    let out = info(&[path.as_os_str(), "--json".as_ref()]);
    assert!(
        out.status.success(),
        "{}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// The JSON fields against the library's own load and topology (the oracle is the library; the
/// test checks that the CLI reports it faithfully).
fn check_against_library(path: &Path) {
    let j = info_json(path);
    let (m, report) = mesh::load(path).unwrap();
    let t = Topology::compute(&m);
    let b = m.bounds();
    let n = |k: &str| j[k].as_u64().unwrap_or_else(|| panic!("{k} missing")) as usize;
    let name = path.display();
    assert_eq!(n("triangles"), m.num_triangles(), "{name}");
    assert_eq!(n("vertices"), m.num_vertices(), "{name}");
    assert_eq!(j["watertight"].as_bool(), Some(t.watertight), "{name}");
    assert_eq!(n("boundary_edges"), t.boundary_edges, "{name}");
    assert_eq!(n("nonmanifold_edges"), t.nonmanifold_edges, "{name}");
    assert_eq!(n("misoriented_edges"), t.misoriented_edges, "{name}");
    assert_eq!(n("components"), t.components, "{name}");
    assert_eq!(n("degenerate_triangles"), t.zero_area_triangles, "{name}");
    assert_eq!(n("skipped_primitives"), report.skipped_primitives, "{name}");
    let v = j["signed_volume"].as_f64().unwrap();
    assert!(
        (v - m.signed_volume()).abs() <= 1e-12 * v.abs().max(1e-30),
        "{name}"
    );
    for (key, want) in [("bbox_min", b.min), ("bbox_max", b.max)] {
        // Printed as the shortest text that reads back to the same f32.
        let got: Vec<f32> = j[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        assert_eq!(got, want.to_array(), "{name} {key}");
    }
}

#[test]
fn json_reports_what_the_library_computes() {
    let data = common::data_dir();
    for name in [
        "box.obj",
        "icosphere.obj",
        "torus.obj",
        "capsule.obj",
        "bunny.obj",
        "scene.gltf",
    ] {
        check_against_library(&data.join(name));
    }
    // The scene's line primitives are reported as skipped.
    assert!(info_json(&data.join("scene.gltf"))["skipped_primitives"].as_u64() > Some(0));
    // A GLB built here, since data/ has none.
    let dir = common::TempDir::new("cli-glb");
    check_against_library(&dir.write("t.glb", common::tetrahedron_doc().glb()));
    if let Some(corpus) = common::corpus_dir() {
        for name in ["2CylinderEngine.glb", "TestScene.gltf", "suzanne.obj"] {
            check_against_library(&corpus.join(name));
        }
    }
}

#[test]
fn human_summary_on_a_good_file() {
    let out = info(&[common::data_dir().join("torus.obj").as_os_str()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("2304 triangles") && text.contains("genus: 1"),
        "{text}"
    );
}

#[test]
fn bad_files_exit_2_with_a_message_naming_them() {
    let dir = common::TempDir::new("cli-bad");
    let mut files: Vec<std::path::PathBuf> = common::hostile_inputs()
        .into_iter()
        .map(|h| dir.write(h.name, &h.bytes))
        .collect();
    files.push(dir.path().join("does_not_exist.glb"));
    for path in files {
        for json in [false, true] {
            let mut args = vec![path.as_os_str()];
            if json {
                args.push("--json".as_ref());
            }
            let out = info(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            let name = path.file_name().unwrap().to_string_lossy();
            assert_eq!(out.status.code(), Some(2), "{name}: {err}");
            assert!(
                err.contains(name.as_ref()),
                "{name}: stderr does not name it: {err}"
            );
            assert!(
                !err.contains("panicked") && !err.contains("internal error"),
                "{name}: {err}"
            );
            assert!(out.stdout.is_empty(), "{name}: printed on stdout");
        }
    }
}
