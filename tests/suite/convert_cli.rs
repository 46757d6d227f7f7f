//! `sdfbake convert` and `bake --band` with every output format, through the real binary:
//! band -> dense keeps every band sample and gives the empty bricks' bounds elsewhere; dense
//! -> band keeps every sample below the band floor bit for bit; the second round trip is a
//! fixed point; NPY and EXR get the densified grid and say so; bad requests exit 2 with one
//! line.

use crate::common;

use std::path::Path;
use std::process::Command;

use sdfbake::grid::io::{self, native::AnyGrid};
use sdfbake::grid::sparse::SparseGrid;

fn sdfbake(args: &[&str]) -> (i32, serde_json::Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json = stdout
        .lines()
        .last()
        .and_then(|l| serde_json::from_str(l).ok())
        .unwrap_or(serde_json::Value::Null);
    (
        out.status.code().unwrap_or(-1),
        json,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn sparse(p: &Path) -> SparseGrid {
    match io::load_any(p).unwrap().0 {
        AnyGrid::Sparse(s) => s,
        AnyGrid::Dense(_) => panic!("{}: dense", p.display()),
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn band_dense_band_round_trips() {
    let dir = common::TempDir::new("convert-cli");
    let mesh = common::data_dir().join("bunny.obj");
    let band = dir.path().join("band.sdfb");
    let (code, j, err) = sdfbake(&[
        "bake",
        s(&mesh),
        "--res",
        "56",
        "--band",
        "3",
        "-o",
        s(&band),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["layout"], "sparse");
    let original = sparse(&band);

    // Band -> dense, in each dense format: the band's samples exactly, bounds elsewhere.
    let want = original.to_dense();
    for ext in ["sdfb", "npy", "exr"] {
        let out = dir.path().join(format!("dense.{ext}"));
        let mut args = vec!["convert", s(&band), "-o", s(&out), "--json"];
        if ext == "sdfb" {
            args.push("--dense");
        }
        let (code, j, err) = sdfbake(&args);
        assert_eq!(code, 0, "{ext}: {err}");
        assert_eq!(j["layout"], "dense", "{ext}");
        assert_eq!(j["densified"], ext != "sdfb", "{ext}: {j}");
        let (g, meta) = io::load(&out).unwrap();
        assert_eq!(g.spec(), want.spec());
        assert!(
            g.values()
                .iter()
                .zip(want.values())
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{ext}: values differ from SparseGrid::to_dense"
        );
        assert_eq!(meta.param("converted_from"), Some("band.sdfb"));
    }

    // Dense -> band: every sample below the floor comes back stored, bit for bit; nothing
    // that was not stored before is stored now.
    let back = dir.path().join("back.sdfb");
    let dense = dir.path().join("dense.npy");
    let (code, j, err) = sdfbake(&[
        "convert",
        s(&dense),
        "-o",
        s(&back),
        "--band",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["layout"], "sparse");
    let round = sparse(&back);
    let d = original.spec().dims;
    let mut band_samples = 0;
    for k in 0..d.z {
        for j in 0..d.y {
            for i in 0..d.x {
                let o = original.stored(i, j, k);
                let r = round.stored(i, j, k);
                if let Some(v) = o
                    && v.abs() < original.floor()
                {
                    assert_eq!(r.map(f32::to_bits), Some(v.to_bits()), "[{i},{j},{k}]");
                    band_samples += 1;
                }
                if let Some(v) = r {
                    assert_eq!(o.map(f32::to_bits), Some(v.to_bits()), "[{i},{j},{k}]");
                }
            }
        }
    }
    assert!(band_samples > 1000, "{band_samples}");

    // The second round trip is a fixed point in the band: the same bricks and samples (the
    // empty bricks' centre bounds are recomputed from the densified samples: same sign, never
    // larger).
    let again = dir.path().join("again.sdfb");
    let dense2 = dir.path().join("dense2.sdfb");
    assert_eq!(
        sdfbake(&["convert", s(&back), "-o", s(&dense2), "--dense"]).0,
        0
    );
    assert_eq!(
        sdfbake(&["convert", s(&dense2), "-o", s(&again), "--band", "3"]).0,
        0
    );
    let (a, b) = (round.parts(), sparse(&again).parts());
    assert_eq!(a.table, b.table);
    assert!(
        a.values
            .iter()
            .zip(&b.values)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    for (n, (x, y)) in a.empty.iter().zip(&b.empty).enumerate() {
        assert!(
            y.abs() <= x.abs() && x.is_sign_negative() == y.is_sign_negative(),
            "empty brick {n}: bound {x} became {y}"
        );
    }

    // A narrower band from a band grid; a wider one is refused.
    let narrow = dir.path().join("narrow.sdfb");
    let (code, j, err) = sdfbake(&[
        "convert",
        s(&band),
        "-o",
        s(&narrow),
        "--band",
        "2",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["band"], 2.0);
    let (code, _, err) = sdfbake(&["convert", s(&band), "-o", s(&narrow), "--band", "5"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("new bake") && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn bake_band_to_dense_formats_writes_the_densified_grid() {
    let dir = common::TempDir::new("convert-bake");
    let mesh = common::data_dir().join("bunny.obj");
    let band = dir.path().join("band.sdfb");
    assert_eq!(
        sdfbake(&[
            "bake",
            s(&mesh),
            "--res",
            "40",
            "--band",
            "3",
            "-o",
            s(&band)
        ])
        .0,
        0
    );
    let want = sparse(&band).to_dense();
    for ext in ["npy", "exr"] {
        let out = dir.path().join(format!("b.{ext}"));
        let (code, j, err) = sdfbake(&[
            "bake",
            s(&mesh),
            "--res",
            "40",
            "--band",
            "3",
            "-o",
            s(&out),
            "--json",
        ]);
        assert_eq!(code, 0, "{ext}: {err}");
        assert_eq!(
            (j["layout"].as_str(), j["densified"].as_bool()),
            (Some("dense"), Some(true))
        );
        let (g, _) = io::load(&out).unwrap();
        assert!(
            g.values()
                .iter()
                .zip(want.values())
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{ext}"
        );
    }
    // The summary says what was written.
    let out = dir.path().join("b.npy");
    let o = Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args([
            "bake",
            s(&mesh),
            "--res",
            "40",
            "--band",
            "3",
            "-o",
            s(&out),
        ])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("densified"));
}

#[test]
fn convert_refuses_bad_requests_in_one_line() {
    let dir = common::TempDir::new("convert-bad");
    let mesh = common::data_dir().join("bunny.obj");
    let band = dir.path().join("band.sdfb");
    assert_eq!(
        sdfbake(&[
            "bake",
            s(&mesh),
            "--res",
            "24",
            "--band",
            "3",
            "-o",
            s(&band)
        ])
        .0,
        0
    );
    for (args, needle) in [
        (vec!["--band", "3", "-o", "x.npy"], "dense grids"),
        (vec!["--band", "1", "-o", "x.sdfb"], "at least"),
        (vec!["-o", "x.txt"], "cannot tell"),
        (vec!["-o", "x.vdb", "--f16"], "f16"),
    ] {
        let out: Vec<String> = args
            .iter()
            .map(|a| {
                if a.starts_with("x.") {
                    dir.path().join(a).display().to_string()
                } else {
                    a.to_string()
                }
            })
            .collect();
        let mut full = vec!["convert", s(&band)];
        full.extend(out.iter().map(String::as_str));
        let (code, _, err) = sdfbake(&full);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(needle) && err.trim().lines().count() == 1,
            "{args:?}: {err}"
        );
    }
    let missing = dir.path().join("missing.sdfb");
    let (code, _, err) = sdfbake(&["convert", s(&missing), "-o", s(&band)]);
    assert_eq!(code, 2);
    assert!(err.contains("missing.sdfb"), "{err}");
}
