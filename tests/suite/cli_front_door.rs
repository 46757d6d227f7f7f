//! The CLI as a newcomer meets it (issue 14), through the real binary: every subcommand's
//! `--help` has an example and `-o/--output`; old flag spellings still work; scene lists in
//! the help are the lists the commands accept; progress lines appear on a piped stderr and not
//! under `--json` or `--quiet`; an error is printed once; `--res` below the real minimum names
//! it; `demo` and `eval` give the same figures for the same grid; `sweep` reports median bake
//! times with their range.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs the binary with `env` set; returns (exit code, stdout, stderr).
fn run_env(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sdfbake"));
    c.args(args).env_remove("SDFBAKE_PROGRESS_INTERVAL");
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().expect("run sdfbake");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn run(args: &[&str]) -> (i32, String, String) {
    run_env(args, &[])
}

fn data(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
        .display()
        .to_string()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// The subcommands `sdfbake --help` lists (so a new subcommand is checked too).
fn subcommands() -> Vec<String> {
    let (code, out, err) = run(&["--help"]);
    assert_eq!(code, 0, "{err}");
    let mut names = Vec::new();
    let mut in_list = false;
    for line in out.lines() {
        if line.starts_with("Commands:") {
            in_list = true;
            continue;
        }
        if in_list {
            if !line.starts_with("  ") {
                break;
            }
            let name = line.split_whitespace().next().unwrap().to_string();
            if name != "help" {
                names.push(name);
            }
        }
    }
    names
}

#[test]
fn every_subcommand_help_has_an_example_and_output_flag() {
    let names = subcommands();
    for want in [
        "demo", "info", "query", "bake", "render", "ray", "eval", "sweep",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} not in {names:?}");
    }
    let computing = [
        "bake", "query", "render", "sweep", "eval", "demo", "mesh", "view",
    ];
    for name in &names {
        let (code, out, err) = run(&[name, "--help"]);
        assert_eq!(code, 0, "{name}: {err}");
        let examples = out
            .split("Examples:")
            .nth(1)
            .unwrap_or_else(|| panic!("{name} --help has no Examples section:\n{out}"));
        assert!(
            examples
                .lines()
                .any(|l| l.trim_start().starts_with(&format!("sdfbake {name} "))),
            "{name}: no example line runs `sdfbake {name}`:\n{examples}"
        );
        assert!(
            out.contains("-o, --output"),
            "{name} --help lacks -o/--output:\n{out}"
        );
        // The old spelling is not advertised.
        assert!(!out.contains("--out "), "{name} --help shows --out:\n{out}");
        if computing.contains(&name.as_str()) {
            assert!(out.contains("--threads"), "{name} --help lacks --threads");
        }
    }
}

#[test]
fn help_scene_lists_are_the_accepted_lists() {
    let all: Vec<String> = sdfbake::sdf::scenes::SCENE_NAMES
        .iter()
        .map(|n| format!("scene:{n}"))
        .collect();
    let measured: Vec<String> = sdfbake::measure::reference::scene_names()
        .iter()
        .map(|n| format!("scene:{n}"))
        .collect();
    for cmd in ["render", "ray"] {
        let (_, out, _) = run(&[cmd, "--help"]);
        assert!(out.contains(&all.join(", ")), "{cmd}: {out}");
    }
    for cmd in ["eval", "sweep"] {
        let (_, out, _) = run(&[cmd, "--help"]);
        let flat = out.split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(flat.contains(&measured.join(", ")), "{cmd}: {out}");
        // A scene left out of the list is refused by the command, naming the list.
        for unlisted in all.iter().filter(|n| !measured.contains(n)) {
            let d = tempfile::tempdir().unwrap();
            let (code, _, err) = run(&["sweep", unlisted, "--res", "8", "-o", &s(d.path())]);
            assert_eq!(code, 2, "{unlisted}: {err}");
            assert!(err.contains(&measured.join(", ")), "{err}");
        }
    }
}

#[test]
fn old_flag_spellings_are_still_accepted() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("sw");
    let (code, _, err) = run(&[
        "sweep",
        "scene:sphere",
        "--res",
        "8",
        "--samples",
        "200",
        "--band",
        "1.5",
        "--out",
        &s(&out),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.join("sweep.csv").is_file());
    let grid = d.path().join("b.sdfb");
    let (code, _, err) = run(&[
        "bake",
        &data("icosphere.obj"),
        "--res",
        "16",
        "--out",
        &s(&grid),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, old, err) = run(&[
        "eval",
        &s(&grid),
        "--reference",
        &data("icosphere.obj"),
        "--samples",
        "500",
        "--band",
        "1.5",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let (_, new, _) = run(&[
        "eval",
        &s(&grid),
        "--reference",
        &data("icosphere.obj"),
        "--samples",
        "500",
        "--near-band",
        "1.5",
        "--json",
    ]);
    let (a, b): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&old).unwrap(),
        serde_json::from_str(&new).unwrap(),
    );
    assert_eq!(a["band_voxels"], 1.5);
    assert_eq!(a["near"], b["near"]);
}

/// Progress is on stderr, one `sdfbake: ...` line per tick when piped; the interval is
/// shortened so that short test runs tick.
#[test]
fn progress_lines_appear_when_piped_and_not_with_json_or_quiet() {
    let d = tempfile::tempdir().unwrap();
    let grid = d.path().join("g.sdfb");
    let fast = [("SDFBAKE_PROGRESS_INTERVAL", "0.01")];
    let bunny = data("bunny.obj");
    let grid_s = s(&grid);
    let bake = ["bake", bunny.as_str(), "--res", "96", "-o", grid_s.as_str()];
    let (code, stdout, err) = run_env(&bake, &fast);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("sdfbake: ")).collect();
    assert!(!lines.is_empty(), "no progress lines:\n{err}");
    assert!(
        lines.iter().any(|l| l.contains("elapsed")),
        "no elapsed time:\n{err}"
    );
    assert!(
        lines.last().unwrap().starts_with("sdfbake: done in"),
        "{err}"
    );
    // Progress never goes to stdout.
    assert!(!stdout.contains("elapsed"), "{stdout}");
    for extra in ["--json", "--quiet"] {
        let mut a = bake.to_vec();
        a.push(extra);
        let (code, _, err) = run_env(&a, &fast);
        assert_eq!(code, 0, "{err}");
        assert!(err.is_empty(), "{extra}: stderr not empty:\n{err}");
    }
    // The default interval (2 s): a short bake prints nothing.
    let (_, _, err) = run(&["bake", bunny.as_str(), "--res", "24", "-o", grid_s.as_str()]);
    assert!(err.is_empty(), "{err}");

    // The other long commands tick too.
    let png = s(&d.path().join("r.png"));
    let sweep_dir = s(&d.path().join("sw"));
    let demo_dir = s(&d.path().join("demo"));
    let points = d.path().join("p.npy");
    write_points(&points, 300_000);
    let dist = s(&d.path().join("d.npy"));
    let commands: Vec<Vec<&str>> = vec![
        vec![
            "render",
            grid_s.as_str(),
            "-o",
            png.as_str(),
            "--size",
            "256x256",
        ],
        vec![
            "eval",
            grid_s.as_str(),
            "--reference",
            bunny.as_str(),
            "--samples",
            "5000",
        ],
        vec![
            "sweep",
            "scene:torus",
            "--res",
            "16,32",
            "--samples",
            "2000",
            "-o",
            sweep_dir.as_str(),
        ],
        vec!["demo", "--res", "32", "-o", demo_dir.as_str()],
    ];
    let pts = s(&points);
    let query = vec![
        "query",
        bunny.as_str(),
        "--points",
        pts.as_str(),
        "-o",
        dist.as_str(),
    ];
    for a in commands.iter().chain(std::iter::once(&query)) {
        let (code, _, err) = run_env(a, &fast);
        assert_eq!(code, 0, "{a:?}: {err}");
        assert!(
            err.lines()
                .any(|l| l.starts_with("sdfbake: ") && l.contains("elapsed")),
            "{a:?}: no progress line:\n{err}"
        );
        let mut j = a.clone();
        j.push("--json");
        let (code, _, err) = run_env(&j, &fast);
        assert_eq!(code, 0, "{j:?}: {err}");
        assert!(err.is_empty(), "{j:?}: stderr not empty:\n{err}");
    }
}

/// `n` points as an (n, 3) float32 NPY array, spread over the bunny's box.
fn write_points(path: &Path, n: usize) {
    let header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({n}, 3), }}");
    let mut h = header.into_bytes();
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(b' ');
    }
    h.push(b'\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((h.len() as u16).to_le_bytes());
    bytes.extend(h);
    for i in 0..n {
        let t = i as f32 / n as f32;
        for v in [
            -1.0 + 2.0 * t,
            (t * 37.0).fract() * 2.0 - 1.0,
            (t * 91.0).fract() * 2.0 - 1.0,
        ] {
            bytes.extend(v.to_le_bytes());
        }
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_missing_file_prints_its_error_once() {
    let d = tempfile::tempdir().unwrap();
    let missing = s(&d.path().join("nope.obj"));
    let out = s(&d.path().join("o.sdfb"));
    let grid = s(&d.path().join("nope.sdfb"));
    let png = s(&d.path().join("x.png"));
    for a in [
        vec!["info", missing.as_str()],
        vec!["bake", missing.as_str(), "-o", out.as_str()],
        vec!["render", grid.as_str(), "-o", png.as_str()],
        vec!["eval", grid.as_str(), "--reference", "scene:sphere"],
    ] {
        let (code, _, err) = run(&a);
        assert_eq!(code, 2, "{a:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{a:?}: {err}");
        let name = if a[1] == missing {
            "nope.obj"
        } else {
            "nope.sdfb"
        };
        assert!(err.contains(name), "{err}");
        // The OS's words once, whatever they are: no part of the `a: b: c` chain repeats.
        let parts: Vec<&str> = err.trim().split(": ").collect();
        for (i, p) in parts.iter().enumerate() {
            assert!(!parts[..i].contains(p), "{a:?}: '{p}' repeated: {err}");
        }
    }
}

#[test]
fn res_below_the_real_minimum_names_it() {
    let d = tempfile::tempdir().unwrap();
    let out = s(&d.path().join("o.sdfb"));
    let ico = data("icosphere.obj");
    for pad in ["0", "1", "2", "2.5"] {
        // The oracle: the smallest --res that bake accepts with this --pad, found by trying.
        let accepted = (1..12)
            .find(|r| {
                let r = r.to_string();
                run(&["bake", &ico, "--res", &r, "--pad", pad, "-o", &out]).0 == 0
            })
            .unwrap();
        let below = (accepted - 1).to_string();
        let (code, _, err) = run(&["bake", &ico, "--res", &below, "--pad", pad, "-o", &out]);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains(&format!("smallest resolution is {accepted}")),
            "pad {pad}: {err}"
        );
    }
    // The default --pad is 2 in bake and sweep alike.
    let (_, _, err) = run(&["bake", &ico, "--res", "2", "-o", &out]);
    assert!(err.contains("smallest resolution is 6"), "{err}");
    let (code, _, err) = run(&["sweep", "scene:sphere", "--res", "2", "-o", &s(d.path())]);
    assert_eq!(code, 2);
    assert!(err.contains("smallest resolution is 6"), "{err}");
}

#[test]
fn demo_and_eval_agree_on_the_same_grid() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("demo");
    let (code, out, err) = run(&["demo", "--res", "40", "-o", &s(&dir), "--json"]);
    assert_eq!(code, 0, "{err}");
    let demo: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (code, out, err) = run(&[
        "eval",
        &s(&dir.join("bunny.sdfb")),
        "--reference",
        &data("bunny.obj"),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let eval: serde_json::Value = serde_json::from_str(&out).unwrap();
    for (a, b) in [
        ("near_surface", "near"),
        ("uniform", "uniform"),
        ("surface", "surface"),
    ] {
        for k in ["count", "max", "rms", "mean", "wrong_sign", "max_at"] {
            assert_eq!(demo[a][k], eval[b][k], "{a}.{k} vs {b}.{k}");
        }
    }
    assert!(demo["near_surface"]["max"].as_f64().unwrap() > 0.0);
    // On the zero set there is no sign to count.
    assert!(
        eval["surface"]["wrong_sign"].is_null(),
        "{}",
        eval["surface"]
    );
    assert!(eval["near"]["wrong_sign"].is_number());
    let (_, text, _) = run(&[
        "eval",
        &s(&dir.join("bunny.sdfb")),
        "--reference",
        &data("bunny.obj"),
    ]);
    let surface_line = text.lines().find(|l| l.contains("on surface")).unwrap();
    assert!(surface_line.trim_end().ends_with("n/a"), "{text}");
    // The near set's flips are explained when there are any.
    let near = eval["near_sign_flips"].clone();
    let flips = near["within_voxel"].as_u64().unwrap() + near["beyond_voxel"].as_u64().unwrap();
    assert_eq!(Some(flips), eval["near"]["wrong_sign"].as_u64());
    if flips > 0 {
        assert!(text.contains("trilinear interpolation"), "{text}");
    }
}

#[test]
fn sweep_reports_median_bake_times_with_their_range() {
    let d = tempfile::tempdir().unwrap();
    let (code, out, err) = run(&[
        "sweep",
        "scene:sphere",
        "--res",
        "8,12",
        "--samples",
        "500",
        "--repeats",
        "4",
        "-o",
        &s(d.path()),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["repeats"], 4);
    assert_eq!(j["pad_voxels"], 2.0);
    for r in j["rows"].as_array().unwrap() {
        let n = r["bake_repeats"].as_u64().unwrap();
        assert!((4..=25).contains(&n), "{r}");
        let (lo, med, hi) = (
            r["bake_seconds_min"].as_f64().unwrap(),
            r["bake_seconds"].as_f64().unwrap(),
            r["bake_seconds_max"].as_f64().unwrap(),
        );
        assert!(lo <= med && med <= hi, "{lo} {med} {hi}");
    }
    // sweep's res 12 is bake's res 12: the same dims.
    let row = &j["rows"][1];
    let spec = sdfbake::grid::GridSpec::from_bounds_res(
        sdfbake::measure::reference::scene("sphere").unwrap().bounds,
        12,
        2.0,
    )
    .unwrap();
    assert_eq!(row["dims"], serde_json::json!(spec.dims.to_array()));
    let csv = std::fs::read_to_string(d.path().join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for c in [
        "bake_seconds",
        "bake_seconds_min",
        "bake_seconds_max",
        "bake_repeats",
    ] {
        assert!(header.contains(&c), "{c} not in {header:?}");
    }
    let md = std::fs::read_to_string(d.path().join("sweep.md")).unwrap();
    assert!(md.contains("median"), "{md}");
    let (code, _, err) = run(&[
        "sweep",
        "scene:sphere",
        "--res",
        "8",
        "--repeats",
        "0",
        "-o",
        &s(d.path()),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("repeats"), "{err}");
}
