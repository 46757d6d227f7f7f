//! `sdfbake bake` and `sdfbake query` through the real binary: output files read back equal to
//! the library's own results, JSON fields, and exit code 2 with a message for bad input.

use crate::common;

use std::process::Command;

use glam::Vec3;
use sdfbake::bake::{bake_mesh, bake_mesh_sparse};
use sdfbake::grid::GridSpec;
use sdfbake::grid::io::{self, npy};
use sdfbake::query::{MeshSdf, SignMethod};

fn sdfbake(args: &[&str]) -> (i32, serde_json::Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    let json = serde_json::from_str(stdout.trim()).unwrap_or(serde_json::Value::Null);
    (out.status.code().unwrap_or(-1), json, stderr)
}

/// `pts` as an (n, 3) float32 NPY file, the input of `sdfbake query --points`.
fn write_points(path: &std::path::Path, pts: &[Vec3]) {
    let flat: Vec<f32> = pts.iter().flat_map(|p| p.to_array()).collect();
    npy::write_npy(path, &[pts.len(), 3], &flat, io::ValueType::F32).unwrap();
}

#[test]
fn bake_writes_every_format_equal_to_the_library_bake() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = common::data_dir().join("bunny.obj");
    let (m, _) = sdfbake::mesh::load(&mesh).unwrap();
    let spec = GridSpec::from_bounds_res(m.bounds(), 40, 2.0).unwrap();
    let (want, _) = bake_mesh(&MeshSdf::new(&m, SignMethod::FastWinding), &spec, None);
    for ext in ["sdfb", "npy", "exr"] {
        let out = dir.path().join(format!("b.{ext}"));
        let (code, j, err) = sdfbake(&[
            "bake",
            mesh.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--res",
            "40",
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        for key in [
            "dims",
            "origin",
            "voxel_size",
            "seconds",
            "cells_per_second",
            "bytes",
            "format",
            "sign_method",
            "min",
            "max",
            "inside_cells",
        ] {
            assert!(!j[key].is_null(), "{ext}: missing {key} in {j}");
        }
        assert_eq!(j["dims"], serde_json::json!(spec.dims.to_array()));
        let (got, meta) = io::load(&out).unwrap();
        assert_eq!(meta.source, "bunny.obj");
        assert_eq!(got.spec(), &spec);
        assert!(
            got.values()
                .iter()
                .zip(want.values())
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{ext} differs"
        );
        assert_eq!(
            j["inside_cells"].as_u64().unwrap(),
            want.values().iter().filter(|v| **v < 0.0).count() as u64
        );
    }
}

#[test]
fn band_bake_writes_a_sparse_native_file_equal_to_the_library_bake() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = common::data_dir().join("torus.obj");
    let out = dir.path().join("t.sdfb");
    let (code, j, err) = sdfbake(&[
        "bake",
        mesh.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--res",
        "64",
        "--band",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    for key in ["bricks", "band_cells", "bytes"] {
        assert!(j[key].as_u64().is_some(), "missing {key} in {j}");
    }
    let (m, _) = sdfbake::mesh::load(&mesh).unwrap();
    let spec = GridSpec::from_bounds_res(m.bounds(), 64, 2.0).unwrap();
    let (want, stats) =
        bake_mesh_sparse(&MeshSdf::new(&m, SignMethod::FastWinding), &spec, 3.0, None).unwrap();
    assert_eq!(j["bricks"].as_u64().unwrap(), stats.dense_bricks);
    assert_eq!(j["band_cells"].as_u64().unwrap(), stats.band_cells);
    let (got, _) = io::load_any(&out).unwrap();
    let io::native::AnyGrid::Sparse(got) = got else {
        panic!("expected a sparse grid")
    };
    assert_eq!(got.parts().table, want.parts().table);
    let (lo, hi) = sdfbake::grid::min_max(got.brick_values());
    let (elo, ehi) = sdfbake::grid::min_max(got.empty_bounds());
    assert_eq!(j["min"].as_f64().unwrap(), f64::from(lo.min(elo)));
    assert_eq!(j["max"].as_f64().unwrap(), f64::from(hi.max(ehi)));
    assert!(
        got.parts()
            .values
            .iter()
            .zip(&want.parts().values)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    // A band asked for as NPY is written densified, and the JSON says so (tests/convert_cli.rs
    // checks the values); too thin a band is refused.
    let (code, j, err) = sdfbake(&[
        "bake",
        mesh.to_str().unwrap(),
        "-o",
        dir.path().join("t.npy").to_str().unwrap(),
        "--band",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["densified"], true, "{j}");
    let (code, _, err) = sdfbake(&[
        "bake",
        mesh.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--band",
        "1",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("at least 2"), "{err}");
}

#[test]
fn query_writes_signed_distances_and_winding_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = common::data_dir().join("icosphere.obj");
    let pts: Vec<Vec3> = (0..500)
        .map(|i| {
            let t = i as f32 * 0.7;
            Vec3::new(t.sin(), (1.3 * t).cos(), (0.7 * t).sin()) * 1.5
        })
        .collect();
    let input = dir.path().join("p.npy");
    write_points(&input, &pts);
    let (out, wout) = (dir.path().join("d.npy"), dir.path().join("w.npy"));
    for sign in ["fast-winding", "winding", "pseudo-normal", "ray-parity"] {
        let (code, j, err) = sdfbake(&[
            "query",
            mesh.to_str().unwrap(),
            "--points",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--winding",
            wout.to_str().unwrap(),
            "--sign",
            sign,
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        assert_eq!(j["points"], 500);
        assert_eq!(j["sign_method"], sign);
        assert!(j["points_per_second"].as_f64().unwrap() > 0.0 && j["seconds"].as_f64().is_some());
        let d = npy::read_npy(&out).unwrap();
        assert_eq!(d.shape, vec![500]);
        let w = npy::read_npy(&wout).unwrap();
        let (m, _) = sdfbake::mesh::load(&mesh).unwrap();
        let sdf = MeshSdf::new(&m, SignMethod::Winding);
        for (i, &p) in pts.iter().enumerate() {
            let want = sdf.signed_distance(p);
            assert!(
                (d.values[i] - want).abs() <= 1e-6,
                "{sign} point {i}: {} vs {want}",
                d.values[i]
            );
            assert!((w.values[i] as f64 - sdf.winding_number_exact(p)).abs() < 0.01);
        }
    }
    // Bad input: points of the wrong shape, a missing mesh, an unknown sign method.
    let bad = dir.path().join("bad.npy");
    npy::write_npy(&bad, &[4, 2], &[0.0; 8], sdfbake::grid::io::ValueType::F32).unwrap();
    let (code, _, err) = sdfbake(&[
        "query",
        mesh.to_str().unwrap(),
        "--points",
        bad.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.npy") && err.contains("(n, 3)"), "{err}");
    let (code, _, err) = sdfbake(&[
        "query",
        "missing.obj",
        "--points",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("missing.obj"), "{err}");
    let (code, _, _) = sdfbake(&[
        "query",
        mesh.to_str().unwrap(),
        "--points",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--sign",
        "nope",
    ]);
    assert_eq!(code, 2);
}

#[test]
fn absurd_bakes_are_refused_before_work_starts() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = common::data_dir().join("box.obj");
    let out = dir.path().join("x.sdfb");
    let (code, _, err) = sdfbake(&[
        "bake",
        mesh.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--res",
        "60000",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--band") && err.contains("MiB"), "{err}");
    let (code, _, err) = sdfbake(&[
        "bake",
        mesh.to_str().unwrap(),
        "-o",
        dir.path().join("no/such/dir/x.sdfb").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("does not exist"), "{err}");
    assert!(!out.exists());
}

/// `query --json` reports how the batch was signed (`sign_path`): `Propagated` on a closed
/// mesh, `Capped` on an open one with small caps under the default sign and no `--winding`
/// (its signs those of the exact winding number wherever that is 0.02 or more from 1/2),
/// `PerPoint` otherwise.
#[test]
fn query_reports_its_sign_path() {
    let dir = tempfile::tempdir().unwrap();
    let closed = common::data_dir().join("icosphere.obj");
    // An icosphere with a hole at its top, as an OBJ file.
    let holed = common::sphere_part(3, &|c| c.y < 0.9);
    let whole = sdfbake::mesh::shapes::icosphere(1.0, 3).unwrap();
    assert!(holed.num_triangles() < whole.num_triangles(), "no hole cut");
    let open = dir.path().join("holed.obj");
    sdfbake::mesh::export::save(&holed, &open).unwrap();
    let mut r = common::Rng::new(61);
    let pts: Vec<Vec3> = (0..3000).map(|_| r.v(1.3)).collect();
    let input = dir.path().join("p.npy");
    write_points(&input, &pts);
    let (out, wout) = (dir.path().join("d.npy"), dir.path().join("w.npy"));
    let run = |mesh: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "query",
            mesh.to_str().unwrap(),
            "--points",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        let (code, j, err) = sdfbake(&args);
        assert_eq!(code, 0, "{err}");
        j["sign_path"].as_str().unwrap().to_string()
    };
    assert_eq!(run(&closed, &[]), "Propagated");
    assert_eq!(run(&closed, &["--sign", "pseudo-normal"]), "PerPoint");
    assert_eq!(
        run(&open, &["--winding", wout.to_str().unwrap()]),
        "PerPoint"
    );
    assert_eq!(run(&open, &[]), "Capped");
    let d = npy::read_npy(&out).unwrap();
    let mut checked = 0;
    for (i, &p) in pts.iter().enumerate() {
        let w = common::winding_f64(&holed, p.as_dvec3());
        if (w - 0.5).abs() > 0.02 {
            checked += 1;
            assert_eq!(
                d.values[i] < 0.0,
                w > 0.5,
                "point {p}: {} but w = {w}",
                d.values[i]
            );
        }
    }
    assert!(checked > 2500, "only {checked} checked");
}
