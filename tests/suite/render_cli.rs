//! The `render` and `ray` subcommands, run as the real binary in a temporary folder: outputs,
//! JSON fields, and exit code 2 on bad input.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sdfbake"))
}

/// A fresh temporary folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sdfbake-render-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run sdfbake")
}

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// Width and height from a PNG header (the IHDR chunk right after the signature).
fn png_size(path: &std::path::Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&b[12..16], b"IHDR");
    let be = |s: &[u8]| u32::from_be_bytes([s[0], s[1], s[2], s[3]]);
    (be(&b[16..20]), be(&b[20..24]))
}

#[test]
fn render_writes_a_png_and_reports_counts() {
    let d = temp_dir("png");
    for (method, aov) in [
        ("sphere", "shaded"),
        ("enhanced", "normal"),
        ("dda", "depth"),
        ("sphere", "steps"),
    ] {
        let out = d.join(format!("{method}-{aov}.png"));
        let o = run(&[
            "render",
            "scene:sphere",
            "-o",
            out.to_str().unwrap(),
            "--method",
            method,
            "--aov",
            aov,
            "--size",
            "64x48",
            "--res",
            "32",
            "--json",
        ]);
        let j = json(&o);
        assert_eq!(png_size(&out), (64, 48));
        for k in [
            "rays",
            "hits",
            "capped",
            "mean_steps",
            "max_steps",
            "seconds",
            "rays_per_second",
        ] {
            assert!(j[k].is_number(), "{k} missing in {j}");
        }
        assert_eq!(j["rays"], 64 * 48);
        assert_eq!(j["method"], method);
        // The default view of scene:sphere looks straight at it: the centre pixel hits.
        let hits = j["hits"].as_u64().unwrap();
        assert!(hits > 0 && hits < 64 * 48, "{hits}");
        assert!(j["max_steps"].as_u64().unwrap() as f64 >= j["mean_steps"].as_f64().unwrap());
    }
    // No temporary files left behind by the atomic writes.
    for e in std::fs::read_dir(&d).unwrap() {
        let n = e.unwrap().file_name();
        assert!(!n.to_string_lossy().starts_with('.'), "left {n:?}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn render_writes_float_channels_to_exr() {
    let d = temp_dir("exr");
    let out = d.join("view.exr");
    let o = run(&[
        "render",
        "scene:sphere",
        "-o",
        out.to_str().unwrap(),
        "--size",
        "32x32",
        "--eye",
        "0,0,-4",
        "--target",
        "0,0,0",
        "--fov",
        "30",
        "--json",
    ]);
    let j = json(&o);
    let img = exr::prelude::read_all_flat_layers_from_file(&out).unwrap();
    let layer = &img.layer_data[0];
    let names: Vec<String> = layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    for n in [
        "depth", "normal.x", "normal.y", "normal.z", "steps", "outcome", "R", "G", "B",
    ] {
        assert!(
            names.iter().any(|c| c == n),
            "channel {n} missing: {names:?}"
        );
    }
    let depth = layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == "depth")
        .unwrap();
    let values: Vec<f32> = depth.sample_data.values_as_f32().collect();
    // Centre pixels look straight at the unit sphere from 4 away: depth 3 (analytic).
    let centre = values[16 * 32 + 16];
    assert!((centre - 3.0).abs() < 2e-3, "centre depth {centre}");
    let hit_pixels = values.iter().filter(|v| v.is_finite()).count() as u64;
    assert_eq!(hit_pixels, j["hits"].as_u64().unwrap());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let d = temp_dir("bad");
    let ok_out = d.join("x.png");
    let ok = ok_out.to_str().unwrap();
    let missing_dir = d.join("no/such/folder/x.png");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", "scene:nope", "-o", ok], "unknown scene"),
        (
            vec!["render", "scene:sphere", "-o", ok, "--size", "0x10"],
            "size",
        ),
        (
            vec!["render", "scene:sphere", "-o", ok, "--size", "12"],
            "WxH",
        ),
        (
            vec![
                "render",
                "scene:sphere",
                "-o",
                missing_dir.to_str().unwrap(),
            ],
            "does not exist",
        ),
        (
            vec!["render", "scene:sphere", "-o", "x.bmp"],
            "unknown image format",
        ),
        (
            vec!["render", "no-such-file.grid", "-o", ok],
            "no-such-file.grid",
        ),
        (
            vec!["render", "scene:grazing", "-o", ok, "--method", "dda"],
            "unbounded",
        ),
        (
            vec!["render", "scene:sphere", "-o", ok, "--fov", "200"],
            "field of view",
        ),
        (
            vec!["render", "scene:sphere", "-o", ok, "--relaxation", "2.5"],
            "relaxation",
        ),
        (
            vec![
                "ray",
                "scene:sphere",
                "--origin",
                "0,0,-4",
                "--dir",
                "0,0,0",
            ],
            "non-zero",
        ),
        (
            vec!["ray", "scene:sphere", "--origin", "0,0", "--dir", "0,0,1"],
            "three numbers",
        ),
    ];
    for (args, needle) in cases {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(needle),
            "{args:?}: stderr lacks '{needle}': {err}"
        );
        assert!(!err.contains("panicked"), "{args:?} panicked");
    }
    // An existing file that is neither a scene nor a readable grid or mesh is refused, not
    // rendered as something else.
    let junk = d.join("junk.bin");
    std::fs::write(&junk, b"junk").unwrap();
    let o = run(&["render", junk.to_str().unwrap(), "-o", ok]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("junk.bin"));
    assert!(!ok_out.exists(), "no image may be written on error");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn ray_prints_the_march_and_the_analytic_hit() {
    // From (0.3, 0.2, -4) along +z the unit sphere is met at z = -sqrt(1 - 0.13).
    let o = run(&[
        "ray",
        "scene:sphere",
        "--origin",
        "0.3,0.2,-4",
        "--dir",
        "0,0,2",
        "--json",
    ]);
    let j = json(&o);
    assert_eq!(j["outcome"], "hit");
    let t = j["t"].as_f64().unwrap();
    let t_true = 4.0 - (1.0f64 - 0.13).sqrt();
    assert!((t - t_true).abs() < 1e-3, "{t} vs {t_true}");
    let n: Vec<f64> = j["normal"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let p = [0.3, 0.2, -(1.0f64 - 0.13).sqrt()];
    for a in 0..3 {
        assert!((n[a] - p[a]).abs() < 1e-2, "normal {n:?} vs {p:?}");
    }
    let steps = j["trace"].as_array().unwrap();
    assert_eq!(steps.len() as u64, j["steps"].as_u64().unwrap() + 1);
    assert_eq!(steps.last().unwrap()["kind"], "hit");
    // DDA shows its cells and the cubic it solved.
    let o = run(&[
        "ray",
        "scene:sphere",
        "--origin",
        "0.3,0.2,-4",
        "--dir",
        "0,0,1",
        "--method",
        "dda",
        "--res",
        "48",
        "--json",
    ]);
    let j = json(&o);
    assert_eq!(j["outcome"], "hit");
    assert!((j["t"].as_f64().unwrap() - t_true).abs() < 1e-2);
    let kinds: Vec<&str> = j["trace"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds.last(), Some(&"solve"));
    // Text mode ends with the hit line.
    let o = run(&[
        "ray",
        "scene:seed",
        "--origin",
        "-0.8,0,-5",
        "--dir",
        "0,0,1",
    ]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.lines().last().unwrap().starts_with("hit at t="),
        "{text}"
    );
}
