//! Hostile files and absurd requests through the real `sdfbake` binary, in temporary folders:
//! every bad mesh through `bake`, `render`, `eval` and `query` (`info` is in `cli_info.rs`),
//! bad grid files through `render` and `eval`, bad point files through `query`; absurd
//! resolutions and sample counts refused before any allocation, with a hint; unwritable outputs
//! refused before the work starts; failed and interrupted runs leave the previous output
//! byte-identical. Each gives exit code 2 and a message naming the file, never a panic.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use common::TempDir;
use glam::{UVec3, Vec3};
use sdfbake::bake::bake_field;
use sdfbake::grid::GridSpec;
use sdfbake::grid::io::{self, GridFormat, GridMeta, ValueType, npy};
use sdfbake::sdf::Sdf;

fn sdfbake(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .output()
        .expect("run sdfbake")
}

fn os<S: AsRef<std::ffi::OsStr> + ?Sized>(s: &S) -> &std::ffi::OsStr {
    s.as_ref()
}

/// Checks a refusal: exit code 2, stderr holds every word of `says` and no panic report,
/// nothing on stdout. Returns stderr.
fn refused(out: &Output, what: &str, says: &[&str]) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{what}: exit code; stderr: {err}"
    );
    for w in says {
        assert!(err.contains(w), "{what}: stderr lacks '{w}': {err}");
    }
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "{what}: {err}"
    );
    assert!(
        out.stdout.is_empty(),
        "{what}: printed {}",
        String::from_utf8_lossy(&out.stdout)
    );
    err
}

struct Ball(f32);
impl Sdf for Ball {
    fn distance(&self, p: Vec3) -> f32 {
        p.length() - self.0
    }
}

/// A small valid grid file of the unit-ish ball.
fn good_grid(dir: &Path) -> PathBuf {
    let spec = GridSpec::new(Vec3::splat(-1.0), 0.125, UVec3::splat(17)).unwrap();
    let g = bake_field(&Ball(0.6), &spec, None);
    let p = dir.join("good.sdfb");
    io::save(
        &p,
        &g,
        &GridMeta::new("ball"),
        GridFormat::Native,
        ValueType::F32,
    )
    .unwrap();
    p
}

/// A valid `(n, 3)` points file.
fn good_points(dir: &Path) -> PathBuf {
    let p = dir.join("points.npy");
    let v: Vec<f32> = (0..12).map(|k| k as f32 * 0.1 - 0.5).collect();
    npy::write_npy(&p, &[4, 3], &v, ValueType::F32).unwrap();
    p
}

/// Files in `dir` whose names start with '.' (the writers' temporary files).
fn temp_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn every_hostile_mesh_fails_cleanly_in_bake_render_eval_and_query() {
    let dir = TempDir::new("hostile-cli-mesh");
    let grid = good_grid(dir.path());
    let points = good_points(dir.path());
    let out_grid = dir.path().join("out.sdfb");
    let out_png = dir.path().join("out.png");
    let out_npy = dir.path().join("out.npy");
    for h in common::hostile_inputs() {
        let mesh = dir.write(h.name, &h.bytes);
        let m = mesh.as_os_str();
        let runs: [(&str, Vec<&std::ffi::OsStr>); 4] = [
            (
                "bake",
                vec![
                    os("bake"),
                    m,
                    os("-o"),
                    out_grid.as_os_str(),
                    os("--res"),
                    os("8"),
                ],
            ),
            (
                "render",
                vec![
                    os("render"),
                    m,
                    os("-o"),
                    out_png.as_os_str(),
                    os("--res"),
                    os("8"),
                    os("--size"),
                    os("8x8"),
                ],
            ),
            (
                "eval",
                vec![
                    os("eval"),
                    grid.as_os_str(),
                    os("--reference"),
                    m,
                    os("--samples"),
                    os("100"),
                ],
            ),
            (
                "query",
                vec![
                    os("query"),
                    m,
                    os("--points"),
                    points.as_os_str(),
                    os("-o"),
                    out_npy.as_os_str(),
                ],
            ),
        ];
        for (cmd, args) in runs {
            let t0 = Instant::now();
            let out = sdfbake(&args);
            refused(&out, &format!("{cmd} {}", h.name), &[h.name]);
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "{cmd} {}: {:?} to refuse",
                h.name,
                t0.elapsed()
            );
        }
        for o in [&out_grid, &out_png, &out_npy] {
            assert!(!o.exists(), "{}: {} was written", h.name, o.display());
        }
    }
    assert!(
        temp_files(dir.path()).is_empty(),
        "{:?}",
        temp_files(dir.path())
    );
}

/// A bad grid file: name, bytes, sidecar bytes (NPY), a word the message must hold.
type BadGrid = (String, Vec<u8>, Option<Vec<u8>>, &'static str);

fn hostile_grids(dir: &Path) -> Vec<BadGrid> {
    let spec = GridSpec::new(Vec3::splat(-1.0), 0.125, UVec3::splat(17)).unwrap();
    let g = bake_field(&Ball(0.6), &spec, None);
    let meta = GridMeta::new("ball");
    let bytes = |format: GridFormat| {
        let p = dir.join(format!("seed.{}", format.extension()));
        io::save(&p, &g, &meta, format, ValueType::F32).unwrap();
        let side =
            (format == GridFormat::Npy).then(|| std::fs::read(npy::sidecar_path(&p)).unwrap());
        (std::fs::read(&p).unwrap(), side)
    };
    let (native, _) = bytes(GridFormat::Native);
    let (npyb, side) = bytes(GridFormat::Npy);
    let (exr, _) = bytes(GridFormat::Exr);
    let mut out = vec![
        ("empty.sdfb".into(), Vec::new(), None, "empty"),
        (
            "junk.sdfb".into(),
            b"this is not a grid at all".to_vec(),
            None,
            "not a grid file",
        ),
        (
            "truncated.sdfb".into(),
            native[..native.len() / 2].to_vec(),
            None,
            "truncated",
        ),
        (
            "truncated.exr".into(),
            exr[..exr.len() / 2].to_vec(),
            None,
            "truncated.exr",
        ),
        (
            "truncated.npy".into(),
            npyb[..npyb.len() - 7].to_vec(),
            side.clone(),
            "truncated",
        ),
        ("no_sidecar.npy".into(), npyb.clone(), None, "sidecar"),
    ];
    let mut bad_magic = native.clone();
    bad_magic[0] = b'X';
    out.push(("bad_magic.sdfb".into(), bad_magic, None, "not a grid file"));
    let mut huge = native.clone();
    for a in 0..3 {
        huge[24 + 4 * a..28 + 4 * a].copy_from_slice(&65_536u32.to_le_bytes());
    }
    huge[56..64].copy_from_slice(&(65_536u64.pow(3) * 4).to_le_bytes());
    out.push(("huge_dims.sdfb".into(), huge, None, "truncated"));
    let mut crc = native.clone();
    let last = crc.len() - 10;
    crc[last] ^= 1;
    out.push(("corrupt.sdfb".into(), crc, None, "checksum"));
    // NaN samples, in NPY (no checksum to fix up).
    let mut nan = npyb.clone();
    let at = nan.len() - 4 * 100;
    nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    out.push(("nan.npy".into(), nan, side.clone(), "NaN"));
    // A declared shape whose product overflows.
    let dict =
        "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 4294967296), }";
    let mut over = b"\x93NUMPY\x01\x00".to_vec();
    over.extend((dict.len() as u16 + 1).to_le_bytes());
    over.extend(dict.bytes());
    over.push(b'\n');
    out.push(("overflow.npy".into(), over, side.clone(), "overflows"));
    let mut bad_side = side.clone().unwrap();
    bad_side.truncate(bad_side.len() / 2);
    out.push(("bad_sidecar.npy".into(), npyb, Some(bad_side), "sidecar"));
    out
}

#[test]
fn hostile_grid_files_fail_cleanly_in_render_and_eval() {
    let dir = TempDir::new("hostile-cli-grid");
    let out_png = dir.path().join("out.png");
    for (name, bytes, side, says) in hostile_grids(dir.path()) {
        let p = dir.write(&name, &bytes);
        if let Some(s) = &side {
            std::fs::write(npy::sidecar_path(&p), s).unwrap();
        }
        let render = sdfbake(&[
            os("render"),
            p.as_os_str(),
            os("-o"),
            out_png.as_os_str(),
            os("--size"),
            os("8x8"),
        ]);
        refused(&render, &format!("render {name}"), &[&name, says]);
        let eval = sdfbake(&[
            os("eval"),
            p.as_os_str(),
            os("--reference"),
            os("scene:sphere"),
            os("--samples"),
            os("100"),
        ]);
        refused(&eval, &format!("eval {name}"), &[&name, says]);
        assert!(!out_png.exists());
    }
}

#[test]
fn hostile_point_files_fail_cleanly_in_query() {
    let dir = TempDir::new("hostile-cli-points");
    let mesh = common::data_dir().join("box.obj");
    let out = dir.path().join("d.npy");
    let hand_order = |descr: &str, fortran: &str, shape: &str, data: &[u8]| {
        let dict =
            format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape}, }}");
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend((dict.len() as u16 + 1).to_le_bytes());
        b.extend(dict.bytes());
        b.push(b'\n');
        b.extend_from_slice(data);
        b
    };
    let hand = |descr: &str, shape: &str, data: &[u8]| hand_order(descr, "False", shape, data);
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "two_columns.npy",
            hand("<f4", "(3, 2)", &f32s(&[0.0; 6])),
            "shape (n, 3)",
        ),
        (
            "nan_point.npy",
            hand("<f4", "(2, 3)", &f32s(&[0.0, 0.0, 0.0, 1.0, f32::NAN, 0.0])),
            "point 1",
        ),
        (
            "inf_point.npy",
            hand("<f4", "(1, 3)", &f32s(&[0.0, f32::INFINITY, 0.0])),
            "point 0",
        ),
        (
            "f8_overflow.npy",
            hand(
                "<f8",
                "(1, 3)",
                &[1e300f64, 0.0, 0.0]
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect::<Vec<u8>>(),
            ),
            "f32 range",
        ),
        (
            "short.npy",
            hand("<f4", "(1000, 3)", &f32s(&[0.0; 9])),
            "truncated",
        ),
        (
            "huge.npy",
            hand("<f4", "(18446744073709551615, 3)", &[]),
            "overflows",
        ),
        (
            "fortran.npy",
            hand_order("<f4", "True", "(1, 3)", &f32s(&[0.0; 3])),
            "Fortran",
        ),
        ("ints.npy", hand("<i4", "(1, 3)", &[0; 12]), "dtype"),
        ("text.npy", b"0 0 0\n1 1 1\n".to_vec(), "NPY"),
    ];
    for (name, bytes, says) in cases {
        let p = dir.write(name, &bytes);
        let o = sdfbake(&[
            os("query"),
            mesh.as_os_str(),
            os("--points"),
            p.as_os_str(),
            os("-o"),
            out.as_os_str(),
        ]);
        refused(&o, &format!("query --points {name}"), &[name, says]);
        assert!(!out.exists(), "{name}: output written");
    }
}

#[test]
fn absurd_sizes_are_refused_at_once_with_a_hint() {
    let dir = TempDir::new("hostile-cli-absurd");
    let grid = good_grid(dir.path());
    let g = grid.to_str().unwrap();
    let mesh = common::data_dir().join("box.obj");
    let m = mesh.to_str().unwrap();
    let png = dir.path().join("x.png");
    let p = png.to_str().unwrap();
    let sdfb = dir.path().join("x.sdfb");
    let s = sdfb.to_str().unwrap();
    let sweep_dir = dir.path().join("sweep");
    let sw = sweep_dir.to_str().unwrap();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        // Past the per-axis limit: the message gives the limit.
        (
            vec!["bake", m, "-o", s, "--res", "100000"],
            vec!["100000", "65536"],
        ),
        (
            vec!["render", m, "-o", p, "--res", "100000"],
            vec!["100000", "65536"],
        ),
        // Within the per-axis limit, but terabytes: refused by the memory estimate, with what
        // to change.
        (
            vec!["bake", m, "-o", s, "--res", "60000"],
            vec!["too large", "MiB", "coarser --res"],
        ),
        (
            vec!["bake", m, "-o", s, "--res", "256", "--max-memory", "1"],
            vec!["too large", "limit of 1.0 MiB"],
        ),
        (
            vec!["render", m, "-o", p, "--res", "60000", "--size", "8x8"],
            vec!["too large", "box.obj", "smaller --res"],
        ),
        (
            vec![
                "render",
                "scene:torus",
                "--method",
                "dda",
                "--res",
                "60000",
                "-o",
                p,
                "--size",
                "8x8",
            ],
            vec!["too large", "smaller --res"],
        ),
        // Thousands of OS threads: refused, not created.
        (
            vec!["bake", m, "-o", s, "--threads", "100000"],
            vec!["--threads 100000", "at most"],
        ),
        // A sweep whose last grid is absurd fails before its first bake.
        (
            vec![
                "sweep",
                "scene:sphere",
                "--res",
                "16,60000",
                "-o",
                sw,
                "--samples",
                "100",
            ],
            vec!["too large", "--res 60000", "largest resolutions"],
        ),
        (
            vec![
                "eval",
                g,
                "--reference",
                "scene:sphere",
                "--samples",
                "1000000000",
            ],
            vec!["too large", "fewer --samples"],
        ),
        (
            vec![
                "sweep",
                "scene:sphere",
                "--res",
                "16",
                "-o",
                sw,
                "--samples",
                "1000000000",
            ],
            vec!["too large", "fewer --samples"],
        ),
        (
            vec!["render", "scene:sphere", "-o", p, "--size", "100000x100000"],
            vec!["size"],
        ),
    ];
    for (args, says) in cases {
        let t0 = Instant::now();
        let out = sdfbake(&args.iter().map(os).collect::<Vec<_>>());
        let err = refused(&out, &args.join(" "), &says);
        // Refused from the estimate, not after trying: a failed allocation would abort
        // (signal 6, no exit code 2), a started bake would take far longer.
        assert!(
            t0.elapsed() < Duration::from_secs(3),
            "{args:?}: {:?}",
            t0.elapsed()
        );
        assert!(!err.contains("baked in"), "{args:?} baked first: {err}");
    }
    assert!(!png.exists() && !sdfb.exists());
    // The refused sweeps wrote nothing into their folder.
    let left: Vec<_> = std::fs::read_dir(&sweep_dir)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "{left:?}");
}

/// True when this process can create files in a folder with mode 0555 (root, or a file system
/// that ignores permissions): read-only checks cannot bite then.
#[cfg(unix)]
fn permissions_ignored(dir: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    let ro = dir.join("probe-ro");
    std::fs::create_dir_all(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let ignored = std::fs::write(ro.join("x"), b"x").is_ok();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::remove_dir_all(&ro).unwrap();
    ignored
}

#[test]
fn unwritable_outputs_fail_before_any_loading_or_baking() {
    let dir = TempDir::new("hostile-cli-unwritable");
    let absent = dir.path().join("absent.obj");
    let points = good_points(dir.path());
    let missing = dir.path().join("no/such/folder");
    let a_dir = dir.path().join("taken");
    std::fs::create_dir_all(a_dir.join("out.sdfb")).unwrap();
    std::fs::create_dir_all(a_dir.join("out.png")).unwrap();
    std::fs::create_dir_all(a_dir.join("out.npy")).unwrap();
    let a_file = dir.path().join("a_file");
    std::fs::write(&a_file, b"x").unwrap();
    let mut targets: Vec<(PathBuf, &str)> = vec![
        (missing.clone(), "does not exist"),
        (a_dir.clone(), "directory"),
    ];
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        if permissions_ignored(dir.path()) {
            common::skip(
                "running with permission checks off (root?); read-only folder case not run",
            );
        } else {
            let ro = dir.path().join("readonly");
            std::fs::create_dir_all(&ro).unwrap();
            std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
            targets.push((ro, "ermission"));
        }
    }
    let fine = dir.path().join("fine.npy");
    for (folder, says) in &targets {
        let g = folder.join("out.sdfb");
        let png = folder.join("out.png");
        let npy = folder.join("out.npy");
        // The input does not exist: an error about the output proves the output is checked
        // before the input is even opened, let alone baked.
        let runs: Vec<Vec<&std::ffi::OsStr>> = vec![
            vec![os("bake"), absent.as_os_str(), os("-o"), g.as_os_str()],
            vec![os("render"), absent.as_os_str(), os("-o"), png.as_os_str()],
            vec![os("render"), os("scene:sphere"), os("-o"), png.as_os_str()],
            vec![
                os("query"),
                absent.as_os_str(),
                os("--points"),
                points.as_os_str(),
                os("-o"),
                npy.as_os_str(),
            ],
            vec![
                os("query"),
                absent.as_os_str(),
                os("--points"),
                points.as_os_str(),
                os("-o"),
                fine.as_os_str(),
                os("--winding"),
                npy.as_os_str(),
            ],
        ];
        for args in runs {
            let out = sdfbake(&args);
            let err = refused(&out, &format!("{args:?}"), &[says]);
            assert!(
                !err.contains("absent.obj"),
                "{args:?}: the input was read first: {err}"
            );
        }
    }
    // A sweep into a path that is a file, or a folder that cannot be written, fails before
    // the reference is loaded.
    let mut sweep_targets = vec![(a_file.clone(), "cannot create")];
    #[cfg(unix)]
    if !permissions_ignored(dir.path()) {
        sweep_targets.push((dir.path().join("readonly"), "ermission"));
    }
    for (out_dir, says) in sweep_targets {
        let out = sdfbake(&[
            os("sweep"),
            absent.as_os_str(),
            os("--res"),
            os("8"),
            os("-o"),
            out_dir.as_os_str(),
        ]);
        let err = refused(&out, "sweep", &[says]);
        assert!(
            !err.contains("absent.obj"),
            "sweep read its input first: {err}"
        );
    }
    // With a real mesh and a bake of seconds, the refusal still comes at once.
    let bunny = common::data_dir().join("bunny.obj");
    let t0 = Instant::now();
    let out = sdfbake(&[
        os("bake"),
        bunny.as_os_str(),
        os("-o"),
        a_dir.join("out.sdfb").as_os_str(),
        os("--res"),
        os("256"),
    ]);
    refused(&out, "bake bunny into a directory", &["directory"]);
    assert!(t0.elapsed() < Duration::from_secs(1), "{:?}", t0.elapsed());
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let ro = dir.path().join("readonly");
        if ro.exists() {
            std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
    }
}

#[test]
fn failed_and_interrupted_runs_leave_the_previous_output_byte_identical() {
    let dir = TempDir::new("hostile-cli-previous");
    let out = dir.path().join("grid.sdfb");
    let box_obj = common::data_dir().join("box.obj");
    let ok = sdfbake(&[
        os("bake"),
        box_obj.as_os_str(),
        os("-o"),
        out.as_os_str(),
        os("--res"),
        os("16"),
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let good = std::fs::read(&out).unwrap();

    // A bake that fails at the write: a box a million times larger stored as f16, whose inner
    // distances are beyond the f16 range.
    let (m, _) = sdfbake::mesh::load(&box_obj).unwrap();
    let big = m.map_positions(|p| p * 1e6).unwrap();
    let big_obj = dir.path().join("big box.obj");
    let mut text = String::new();
    for p in big.positions() {
        text.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
    }
    for t in big.triangles() {
        text.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    std::fs::write(&big_obj, text).unwrap();
    let fail = sdfbake(&[
        os("bake"),
        big_obj.as_os_str(),
        os("-o"),
        out.as_os_str(),
        os("--res"),
        os("16"),
        os("--f16"),
    ]);
    refused(&fail, "f16 overflow bake", &["f16", "grid.sdfb"]);
    assert_eq!(
        std::fs::read(&out).unwrap(),
        good,
        "a failed bake changed the previous file"
    );
    assert!(
        temp_files(dir.path()).is_empty(),
        "{:?}",
        temp_files(dir.path())
    );

    // A query whose second output is unwritable leaves the first output as it was.
    let points = good_points(dir.path());
    let d = dir.path().join("d.npy");
    let q = sdfbake(&[
        os("query"),
        box_obj.as_os_str(),
        os("--points"),
        points.as_os_str(),
        os("-o"),
        d.as_os_str(),
    ]);
    assert!(q.status.success());
    let d_good = std::fs::read(&d).unwrap();
    std::fs::create_dir_all(dir.path().join("w.npy")).unwrap();
    let q = sdfbake(&[
        os("query"),
        box_obj.as_os_str(),
        os("--points"),
        points.as_os_str(),
        os("-o"),
        d.as_os_str(),
        os("--winding"),
        dir.path().join("w.npy").as_os_str(),
    ]);
    refused(&q, "query with an unwritable --winding", &["directory"]);
    assert_eq!(std::fs::read(&d).unwrap(), d_good);

    // A bake killed while it works: the previous file stays, and no temporary file is left.
    let bunny = common::data_dir().join("bunny.obj");
    let mut child = Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args([
            os("bake"),
            bunny.as_os_str(),
            os("-o"),
            out.as_os_str(),
            os("--res"),
            os("256"),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(400));
    if child.try_wait().unwrap().is_some() {
        common::skip("the bake finished before it could be interrupted");
    } else {
        child.kill().unwrap();
        child.wait().unwrap();
        assert_eq!(
            std::fs::read(&out).unwrap(),
            good,
            "an interrupted bake changed the file"
        );
        assert!(
            temp_files(dir.path()).is_empty(),
            "{:?}",
            temp_files(dir.path())
        );
    }
}

#[test]
fn non_utf8_comments_and_names_still_bake_the_same_grid() {
    // Latin-1 comments and group names are common; only a non-number in a coordinate is an
    // error (that case is in common::hostile_inputs).
    let dir = TempDir::new("hostile-cli-latin1");
    let clean = std::fs::read(common::data_dir().join("box.obj")).unwrap();
    let mut latin1 = b"# caf\xe9 cr\xe8me\ng \xff\xfe bo\xeete\n".to_vec();
    latin1.extend_from_slice(&clean);
    let a = dir.write("clean.obj", &clean);
    let b = dir.write("latin1.obj", &latin1);
    let (ga, gb) = (dir.path().join("a.npy"), dir.path().join("b.npy"));
    for (m, g) in [(&a, &ga), (&b, &gb)] {
        let o = sdfbake(&[
            os("bake"),
            m.as_os_str(),
            os("-o"),
            g.as_os_str(),
            os("--res"),
            os("12"),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read(&ga).unwrap(), std::fs::read(&gb).unwrap());
}
