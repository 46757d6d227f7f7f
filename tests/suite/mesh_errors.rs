//! Bad input gives the right kind of error, naming the file and what is wrong; never a panic,
//! never a huge allocation. The inputs are built in a temporary folder (`common::hostile_inputs`).

use crate::common;

use common::{Kind, TempDir, hostile_inputs, kind_of};
use sdfbake::mesh::{self, gltf::load_gltf_f64};

#[test]
fn every_hostile_input_gives_its_error_kind() {
    let dir = TempDir::new("mesh-errors");
    let mut failures = Vec::new();
    for h in hostile_inputs() {
        let path = dir.write(h.name, &h.bytes);
        let t0 = std::time::Instant::now();
        let result = std::panic::catch_unwind(|| mesh::load(&path));
        let seconds = t0.elapsed().as_secs_f64();
        let e = match result {
            Err(_) => {
                failures.push(format!("{}: panicked", h.name));
                continue;
            }
            Ok(Ok((m, _))) => {
                failures.push(format!(
                    "{}: loaded {} triangles",
                    h.name,
                    m.num_triangles()
                ));
                continue;
            }
            Ok(Err(e)) => e,
        };
        let msg = e.to_string();
        if kind_of(&e) != h.kind {
            failures.push(format!(
                "{}: {:?} instead of {:?}: {msg}",
                h.name,
                kind_of(&e),
                h.kind
            ));
        }
        if !msg.contains(h.name) {
            failures.push(format!("{}: message does not name the file: {msg}", h.name));
        }
        if !msg.contains(h.says) {
            failures.push(format!("{}: message lacks '{}': {msg}", h.name, h.says));
        }
        // Refusals are cheap: nothing is allocated or walked before the checks.
        if seconds > 2.0 {
            failures.push(format!("{}: took {seconds:.1} s to refuse", h.name));
        }
        // The f64 path of the glTF loader refuses the same files the same way.
        if h.name.ends_with(".gltf") || h.name.ends_with(".glb") {
            match load_gltf_f64(&path) {
                Err(e64) if kind_of(&e64) == h.kind => {}
                other => failures.push(format!("{}: f64 load gave {other:?}", h.name)),
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let dir = TempDir::new("missing-file");
    for name in ["absent.obj", "absent.gltf", "absent.glb"] {
        let e = mesh::load(dir.path().join(name)).unwrap_err();
        assert_eq!(kind_of(&e), Kind::Io, "{e}");
        assert!(e.to_string().contains(name), "{e}");
    }
}

#[test]
fn missing_bin_names_where_it_looked() {
    let dir = TempDir::new("missing-bin");
    let d = common::tetrahedron_doc();
    let path = dir.write("scene.gltf", d.gltf_external("sub%20dir/mesh.bin"));
    let e = mesh::load(&path).unwrap_err();
    assert_eq!(kind_of(&e), Kind::MissingResource);
    // The URI is percent-decoded and resolved next to the .gltf.
    let looked = dir.path().join("sub dir/mesh.bin");
    assert!(e.to_string().contains(&looked.display().to_string()), "{e}");
}
