//! `sdfbake sweep` and `sdfbake eval`, run as the real binary in temporary folders: the
//! artefacts are written and decode, the JSON carries its fields, exit codes are 0 / 1 / 2.

use std::path::Path;
use std::process::Command;

use glam::{UVec3, Vec3};
use sdfbake::bake::bake_field;
use sdfbake::grid::GridSpec;
use sdfbake::grid::io::{GridFormat, GridMeta, ValueType, save};
use sdfbake::measure::plot::PLOT_SIZE;
use sdfbake::sdf::Sdf;

struct Ball;
impl Sdf for Ball {
    fn distance(&self, p: Vec3) -> f32 {
        p.length() - 1.0
    }
}

fn sdfbake(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .output()
        .expect("run sdfbake");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn png_size(path: &Path) -> (u32, u32, png::ColorType) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    (info.width, info.height, info.color_type)
}

/// An octahedron |x| + |y| + |z| = 1 as OBJ text (outward winding).
fn octahedron_obj() -> String {
    let v = "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n";
    let f = "f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
    format!("{v}{f}")
}

#[test]
fn sweep_of_a_scene_writes_csv_markdown_and_two_pngs_and_prints_json() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let (code, stdout, stderr) = sdfbake(&[
        "sweep",
        "scene:sphere",
        "--res",
        "12,16,24",
        "--samples",
        "2000",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for (row, res) in rows.iter().zip([12, 16, 24]) {
        assert_eq!(row["res"], res);
        for k in ["max", "mean", "rms", "wrong_sign", "count"] {
            assert!(row["near"][k].is_number(), "near.{k} in {row}");
        }
        assert!(row["near"]["gradient"]["rms"].is_number());
        assert!(row["bake_seconds"].is_number() && row["bytes"].is_number());
        assert!(row["surface"]["rms"].is_number() && row["uniform"]["max"].is_number());
    }
    let order = j["convergence_order"].as_f64().unwrap();
    assert!(order > 1.0, "{order}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    assert!(csv.starts_with("res,nx,ny,nz,voxel_size,bake_seconds,grid_bytes"));
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(md.contains("| res | dims | h |") && md.contains("**Convergence order**"));
    assert!(md.contains("error_vs_resolution.png"));
    for png in ["error_vs_resolution.png", "error_vs_bake_time.png"] {
        let (w, h, c) = png_size(&out.join(png));
        assert_eq!((w, h), PLOT_SIZE);
        assert_eq!(c, png::ColorType::Rgb);
    }
    // Only the artefacts (the four above, report.html, and each grid's render and viewer
    // page): no temporary files left behind.
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut expected = vec![
        "error_vs_bake_time.png".to_string(),
        "error_vs_resolution.png".into(),
        "report.html".into(),
        "sweep.csv".into(),
        "sweep.md".into(),
    ];
    for r in rows {
        let res = r["res"].as_u64().unwrap();
        expected.push(format!("render_{res}.png"));
        expected.push(format!("view_{res}.html"));
    }
    expected.sort();
    assert_eq!(names, expected);
}

#[test]
fn sweep_refuses_bad_input_with_code_2() {
    let d = tempfile::tempdir().unwrap();
    let o = d.path().to_str().unwrap();
    let (code, _, err) = sdfbake(&["sweep", "scene:nope", "--res", "8", "-o", o]);
    assert_eq!(code, 2);
    assert!(
        err.contains("unknown scene 'nope'") && err.contains("scene:sphere"),
        "{err}"
    );
    let (code, _, err) = sdfbake(&["sweep", "scene:box", "--res", "1", "-o", o]);
    assert_eq!(code, 2);
    assert!(err.contains("resolution 1"), "{err}");
    let (code, _, err) = sdfbake(&["sweep", "missing.obj", "--res", "8", "-o", o]);
    assert_eq!(code, 2);
    assert!(err.contains("missing.obj"), "{err}");
    let (code, _, err) = sdfbake(&[
        "sweep",
        "scene:box",
        "--res",
        "8",
        "--analytic",
        "scene:box",
        "-o",
        o,
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--analytic"), "{err}");
}

#[test]
fn sweep_of_a_mesh_measures_against_the_mesh_and_splits_with_analytic() {
    let d = tempfile::tempdir().unwrap();
    let obj = d.path().join("oct.obj");
    std::fs::write(&obj, octahedron_obj()).unwrap();
    let out = d.path().join("o");
    let (code, stdout, stderr) = sdfbake(&[
        "sweep",
        obj.to_str().unwrap(),
        "--res",
        "10,14",
        "--samples",
        "500",
        "--analytic",
        "scene:sphere",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(j["reference_kind"], "mesh");
    assert!(j["rows"][0]["chain"]["tessellation"]["max"].is_number());
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(md.contains("## Tessellation and grid error"));
}

#[test]
fn eval_exit_codes_follow_the_threshold_and_errors() {
    let d = tempfile::tempdir().unwrap();
    let spec = GridSpec::new(Vec3::splat(-1.5), 0.1, UVec3::splat(31)).unwrap();
    let grid = bake_field(&Ball, &spec, None);
    let g = d.path().join("ball.sdfb");
    save(
        &g,
        &grid,
        &GridMeta::new("test ball"),
        GridFormat::Native,
        ValueType::F32,
    )
    .unwrap();
    let gs = g.to_str().unwrap();

    let (code, stdout, err) = sdfbake(&["eval", gs, "--reference", "scene:sphere", "--json"]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let near_max = j["near"]["max"].as_f64().unwrap();
    // The trilinear error bound of the unit sphere at h = 0.1 (see measure_convergence).
    assert!(near_max > 0.0 && near_max < 0.1 * 0.1 / (4.0 * (1.0 - 0.2 - 0.1 * 3f64.sqrt())));
    for k in ["near", "uniform", "surface"] {
        assert!(j[k]["rms"].is_number(), "{k}");
    }
    assert_eq!(j["exceeded"], false);

    let above = format!("{}", near_max * 1.01);
    let below = format!("{}", near_max * 0.99);
    let (code, _, _) = sdfbake(&[
        "eval",
        gs,
        "--reference",
        "scene:sphere",
        "--max-error",
        &above,
    ]);
    assert_eq!(code, 0);
    let (code, out, _) = sdfbake(&[
        "eval",
        gs,
        "--reference",
        "scene:sphere",
        "--max-error",
        &below,
    ]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("EXCEEDS"));

    // A mesh reference: the octahedron, against which the sphere's grid is far off.
    let obj = d.path().join("oct.obj");
    std::fs::write(&obj, octahedron_obj()).unwrap();
    let (code, out, err) = sdfbake(&[
        "eval",
        gs,
        "--reference",
        obj.to_str().unwrap(),
        "--max-error",
        "0.05",
    ]);
    assert_eq!(code, 1, "{out}{err}");

    let (code, _, err) = sdfbake(&["eval", "nope.sdfb", "--reference", "scene:sphere"]);
    assert_eq!(code, 2);
    assert!(err.contains("nope.sdfb"), "{err}");
    let (code, _, err) = sdfbake(&["eval", gs, "--reference", "scene:cone"]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown scene"), "{err}");
    let (code, _, _) = sdfbake(&[
        "eval",
        gs,
        "--reference",
        "scene:sphere",
        "--max-error",
        "-1",
    ]);
    assert_eq!(code, 2);
}
