//! `sdfbake view` and the sweep's `report.html`, checked in a real browser: headless Chromium
//! (Debian package `chromium`, WebGL2 on SwiftShader) screenshots the page, and the screenshot is
//! compared with `sdfbake render` of the same input and camera, or mapped back to the grid's
//! values. Without Chromium those tests print a loud SKIP and pass; the CLI checks run anyway.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{TempDir, corpus_dir};

fn sdfbake(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .output()
        .expect("run sdfbake")
}

fn ok(args: &[&str]) -> String {
    let o = sdfbake(args);
    assert!(
        o.status.success(),
        "sdfbake {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok(args)).expect("one JSON object")
}

/// Chromium, or `None` after a loud SKIP line naming the package.
fn chromium(test: &str) -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("SDFBAKE_CHROMIUM").map(PathBuf::from),
        Some(PathBuf::from("/usr/bin/chromium")),
        Some(PathBuf::from("/usr/bin/chromium-browser")),
    ];
    let found = candidates.into_iter().flatten().find(|p| p.is_file());
    if found.is_none() {
        common::skip(&format!(
            "{test}: needs the Debian package chromium (headless browser for the WebGL viewer tests); install it with apt-get install chromium"
        ));
    }
    found
}

/// What one headless Chromium run printed: the page's console lines and, with `dump_dom`, the
/// DOM after the scripts ran.
struct BrowserRun {
    console: Vec<String>,
    dom: String,
}

/// Opens `url` in headless Chromium at `size` (taking a screenshot to `shot`, or dumping the DOM)
/// and checks with [`assert_clean`] that the page said `marker` and nothing wrong. On a loaded
/// machine a headless run has twice ended with no console line at all (once in CI, once in a
/// local suite run; not reproduced by hand under six busy loops and three browsers at once). A
/// run that printed nothing is repeated, at most three runs, with a loud line saying so; the page
/// still has to say it is ready with no errors.
fn browse(
    chrome: &Path,
    url: &str,
    size: (u32, u32),
    shot: Option<&Path>,
    marker: &str,
) -> BrowserRun {
    const RUNS: usize = 3;
    let mut run = browse_once(chrome, url, size, shot);
    for attempt in 2..=RUNS {
        if !run.console.is_empty() {
            break;
        }
        eprintln!(
            "RETRY {attempt}/{RUNS}: chromium on {url} printed no console line at all (waiting for '{marker}')"
        );
        run = browse_once(chrome, url, size, shot);
    }
    assert_clean(&run, marker);
    run
}

/// One headless Chromium run of `url`.
fn browse_once(chrome: &Path, url: &str, size: (u32, u32), shot: Option<&Path>) -> BrowserRun {
    let profile = TempDir::new("chromium-profile");
    let mut cmd = Command::new(chrome);
    cmd.args([
        "--headless=new",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
        "--virtual-time-budget=4000",
    ])
    .arg(format!("--user-data-dir={}", profile.path().display()))
    .arg(format!("--window-size={},{}", size.0, size.1));
    match shot {
        Some(p) => cmd.arg(format!("--screenshot={}", p.display())),
        None => cmd.arg("--dump-dom"),
    };
    let o = cmd.arg(url).output().expect("run chromium");
    assert!(
        o.status.success(),
        "chromium failed on {url}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    // Console lines look like `[pid:tid:time:INFO:CONSOLE:12] "message", source: URL (12)`.
    let console = stderr
        .lines()
        .filter(|l| l.contains(":CONSOLE"))
        .map(|l| l.split_once("] ").map_or(l, |(_, m)| m).to_string())
        .collect();
    BrowserRun {
        console,
        dom: String::from_utf8_lossy(&o.stdout).into_owned(),
    }
}

/// The page said it was ready with `marker`, and nothing on the console is an error: no
/// uncaught exception, no WebGL error, nothing the page's own error hook reported. (Chromium
/// logs every console level alike, so the page's hook and these patterns are the check; the
/// driver's "GPU stall due to ReadPixels" performance note from taking the screenshot is not an
/// error.)
fn assert_clean(run: &BrowserRun, marker: &str) {
    assert!(
        run.console.iter().any(|l| l.contains(marker)),
        "no '{marker}' on the console: {:#?}",
        run.console
    );
    let bad: Vec<&String> = run
        .console
        .iter()
        .filter(|l| {
            let low = l.to_lowercase();
            (low.contains("error") && !l.contains(marker))
                || low.contains("uncaught")
                || low.contains("webgl: ")
                || low.contains("warning")
        })
        .filter(|l| !l.contains("GPU stall due to ReadPixels"))
        .collect();
    assert!(bad.is_empty(), "console errors: {bad:#?}");
}

/// An 8-bit PNG as (width, height, RGB rows from the top).
fn read_rgb(path: &Path) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(path).expect("open png"),
    ));
    let mut r = dec.read_info().expect("png header");
    let mut buf = vec![0; r.output_buffer_size().expect("png size")];
    let info = r.next_frame(&mut buf).expect("png data");
    let ch = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("{}: unexpected colour type {other:?}", path.display()),
    };
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let rgb = buf[..info.buffer_size()]
        .chunks(ch)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, rgb)
}

/// A small corpus grid: the low-resolution bunny baked at 64, dense or with a 3-voxel band.
fn bake_bunny(dir: &TempDir, band: bool) -> Option<PathBuf> {
    let mesh = corpus_dir()?.join("bunny_npm.obj");
    let out = dir
        .path()
        .join(if band { "band.sdfb" } else { "dense.sdfb" });
    let (m, o) = (mesh.to_str().unwrap(), out.to_str().unwrap());
    if band {
        ok(&["bake", m, "-o", o, "--res", "64", "--band", "3"]);
    } else {
        ok(&["bake", m, "-o", o, "--res", "64"]);
    }
    Some(out)
}

const SIDE: u32 = 160;

/// Screenshot of the viewer's initial view against `sdfbake render` of the same grid, camera
/// and size: silhouettes (normal views, black where nothing is hit) and shaded colours.
fn initial_view_matches_the_cpu_render(band: bool) {
    let Some(chrome) = chromium("viewer initial view vs sdfbake render") else {
        return;
    };
    let dir = TempDir::new(if band { "view-band" } else { "view-dense" });
    let Some(grid) = bake_bunny(&dir, band) else {
        return;
    };
    let g = grid.to_str().unwrap();
    let page = dir.path().join("view.html");
    let view = json(&["view", g, "-o", page.to_str().unwrap(), "--json"]);
    let size = format!("{SIDE}x{SIDE}");
    let url = format!("file://{}", page.display());
    let mut results = Vec::new();
    for aov in ["normal", "shaded"] {
        let cpu = dir.path().join(format!("cpu-{aov}.png"));
        let render = json(&[
            "render",
            g,
            "-o",
            cpu.to_str().unwrap(),
            "--size",
            &size,
            "--aov",
            aov,
            "--json",
        ]);
        // The page starts where render's default camera is, with render's march settings.
        for k in ["eye", "target", "up", "fov_degrees"] {
            assert_eq!(view["camera"][k], render["camera"][k], "camera {k}");
        }
        assert_eq!(view["eps"], render["eps"]);
        let gpu = dir.path().join(format!("gpu-{aov}.png"));
        let mode = if aov == "normal" { "normals" } else { "shaded" };
        browse(
            &chrome,
            &format!("{url}#ui=0&view={mode}"),
            (SIDE, SIDE),
            Some(&gpu),
            "sdfbake-view: ready errors=0",
        );
        let (w, h, a) = read_rgb(&cpu);
        let (w2, h2, b) = read_rgb(&gpu);
        assert_eq!((w, h), (w2, h2), "screenshot size");
        results.push((aov, a, b));
    }
    // Silhouette: a normal-view pixel is a hit unless black (a unit normal is never black).
    let (_, a, b) = &results[0];
    let hit = |p: &[u8]| p.iter().any(|&c| c > 4);
    let (mut both, mut either, mut ndiff, mut nboth) = (0usize, 0usize, 0u64, 0u64);
    for (pa, pb) in a.chunks(3).zip(b.chunks(3)) {
        let (ha, hb) = (hit(pa), hit(pb));
        either += usize::from(ha || hb);
        both += usize::from(ha && hb);
        if ha && hb {
            nboth += 3;
            ndiff += pa
                .iter()
                .zip(pb)
                .map(|(x, y)| u64::from(x.abs_diff(*y)))
                .sum::<u64>();
        }
    }
    let agreement = both as f64 / either as f64;
    let normal_mad = ndiff as f64 / nboth as f64;
    eprintln!(
        "{}: silhouette agreement {agreement:.4} ({both} of {either} pixels), normal colour mean |diff| {normal_mad:.2}/255",
        if band { "band" } else { "dense" }
    );
    assert!(
        either > 2000,
        "the bunny fills a good part of the view ({either})"
    );
    assert!(agreement >= 0.98, "silhouette agreement {agreement}");
    assert!(
        normal_mad < 3.0,
        "normal colours differ by {normal_mad}/255"
    );
    // Shaded: same light, shadows and occlusion; colours close everywhere, background included.
    let (_, a, b) = &results[1];
    let diffs: Vec<u8> = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).collect();
    let mad = diffs.iter().map(|&d| f64::from(d)).sum::<f64>() / diffs.len() as f64;
    let far = diffs
        .chunks(3)
        .filter(|p| p.iter().any(|&d| d > 24))
        .count() as f64
        / (diffs.len() / 3) as f64;
    eprintln!("shaded colour mean |diff| {mad:.2}/255, pixels off by more than 24: {far:.4}");
    assert!(mad < 2.0, "shaded colours differ by {mad}/255 on average");
    assert!(far < 0.01, "{far} of the pixels differ by more than 24/255");
}

#[test]
fn viewer_initial_view_matches_cpu_render_dense() {
    initial_view_matches_the_cpu_render(false);
}

#[test]
fn viewer_initial_view_matches_cpu_render_band() {
    initial_view_matches_the_cpu_render(true);
}

#[test]
fn viewer_slice_colours_map_back_to_the_grid_values() {
    let Some(chrome) = chromium("viewer slice colours") else {
        return;
    };
    let dir = TempDir::new("view-slice");
    let Some(path) = bake_bunny(&dir, false) else {
        return;
    };
    let sdfbake::grid::io::native::AnyGrid::Dense(grid) =
        sdfbake::grid::io::load_any(&path).unwrap().0
    else {
        panic!("a dense bake loads dense")
    };
    let page = dir.path().join("view.html");
    ok(&["view", path.to_str().unwrap(), "-o", page.to_str().unwrap()]);
    let (lo, hi) = grid.min_max();
    // Half the value range, so both ends saturate somewhere and the middle has detail.
    let range = 0.5 * lo.abs().max(hi.abs());
    let (axis, pos) = (2usize, 0.43f32);
    let (w, h) = (200u32, 150u32);
    let shot = dir.path().join("slice.png");
    browse(
        &chrome,
        &format!(
            "file://{}#ui=0&view=slice&axis=z&pos={pos}&contours=0&range={range}",
            page.display()
        ),
        (w, h),
        Some(&shot),
        "sdfbake-view: ready errors=0 mode=slice",
    );
    let (sw, sh, rgb) = read_rgb(&shot);
    assert_eq!((sw, sh), (w, h));
    let lut = sdfbake::view::diverging_lut();
    let step = 2.0 * range / (lut.len() - 1) as f32;
    let (mut checked, mut off_map, mut worst) = (0usize, 0usize, 0.0f32);
    for py in 0..h {
        for px in 0..w {
            let Some(x) = sdfbake::view::slice_index(axis, pos, grid.spec().dims, (w, h), (px, py))
            else {
                continue;
            };
            let expected = grid.trilinear_index(x);
            if expected.abs() >= range - 2.0 * step {
                continue; // saturated: any value past the end shows the end colour
            }
            let k = 3 * (py * w + px) as usize;
            let c = [rgb[k], rgb[k + 1], rgb[k + 2]];
            let (idx, d2) = lut
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    let d: i32 = (0..3)
                        .map(|j| (i32::from(l[j]) - i32::from(c[j])).pow(2))
                        .sum();
                    (i, d)
                })
                .min_by_key(|&(_, d)| d)
                .unwrap();
            if d2 > 12 {
                // Not a colour of the map: the rectangle's edge pixel, drawn as background.
                off_map += 1;
                continue;
            }
            let value = (idx as f32 / (lut.len() - 1) as f32 * 2.0 - 1.0) * range;
            worst = worst.max((value - expected).abs() / step);
            checked += 1;
        }
    }
    eprintln!(
        "slice: {checked} pixels checked, worst {worst:.2} colour-map steps, {off_map} off the map"
    );
    assert!(checked > 10_000, "{checked} pixels checked");
    assert!(
        off_map * 100 < checked,
        "{off_map} pixels off the colour map"
    );
    // Rounding to the nearest entry is half a step; filtering precision and f16 add a little.
    assert!(
        worst <= 1.5,
        "a slice colour is {worst} colour-map steps from the grid's value"
    );

    // With contours: the zero set is drawn bold (near black) wherever the grid's value changes
    // sign between two neighbouring pixels.
    let shot = dir.path().join("contours.png");
    browse(
        &chrome,
        &format!(
            "file://{}#ui=0&view=slice&axis=z&pos={pos}&contours=1&range={range}",
            page.display()
        ),
        (w, h),
        Some(&shot),
        "sdfbake-view: ready errors=0 mode=slice",
    );
    let (_, _, rgb) = read_rgb(&shot);
    let luma = |px: u32, py: u32| {
        let k = 3 * (py * w + px) as usize;
        (u32::from(rgb[k]) + u32::from(rgb[k + 1]) + u32::from(rgb[k + 2])) / 3
    };
    let value = |px, py| {
        sdfbake::view::slice_index(axis, pos, grid.spec().dims, (w, h), (px, py))
            .map(|x| grid.trilinear_index(x))
    };
    let (mut crossings, mut dark) = (0usize, 0usize);
    for py in 0..h {
        for px in 1..w - 1 {
            let (Some(a), Some(b)) = (value(px, py), value(px + 1, py)) else {
                continue;
            };
            if (a < 0.0) != (b < 0.0) {
                crossings += 1;
                if [px - 1, px, px + 1].iter().any(|&x| luma(x, py) < 60) {
                    dark += 1;
                }
            }
        }
    }
    eprintln!("slice zero set: {dark} of {crossings} sign changes drawn dark");
    assert!(crossings > 50, "{crossings} crossings");
    assert!(
        dark * 100 >= crossings * 95,
        "{dark} of {crossings} zero crossings drawn"
    );
}

#[test]
fn sweep_writes_a_report_that_opens_with_every_plot_and_render() {
    let Some(meshes) = corpus_dir() else {
        return;
    };
    let dir = TempDir::new("sweep-report");
    let out = dir.path().join("out");
    let mesh = meshes.join("bunny_npm.obj");
    let v = json(&[
        "sweep",
        mesh.to_str().unwrap(),
        "--res",
        "16,24",
        "--samples",
        "2000",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    let report = out.join("report.html");
    assert!(
        v["files"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f.as_str() == Some(report.to_str().unwrap())),
        "{v}"
    );
    for f in [
        "render_16.png",
        "render_24.png",
        "view_16.html",
        "view_24.html",
    ] {
        assert!(out.join(f).is_file(), "{f} written");
    }
    let html = std::fs::read_to_string(&report).unwrap();
    assert_eq!(html.matches("<img class=\"plot\"").count(), 2);
    assert_eq!(html.matches("<img class=\"render\"").count(), 2);
    assert!(html.contains("href=\"view_24.html\""));
    let Some(chrome) = chromium("sweep report in a browser") else {
        return;
    };
    let run = browse(
        &chrome,
        &format!("file://{}", report.display()),
        (900, 700),
        None,
        "sdfbake-report: ready images=4/4 errors=0",
    );
    assert!(
        run.dom.contains("data-images=\"4/4\""),
        "every image decoded"
    );
    // The linked viewer pages open too (with the error view, which has a reference here). The
    // viewer draws on an animation frame: a screenshot waits for a frame, `--dump-dom` need not.
    browse(
        &chrome,
        &format!(
            "file://{}#ui=1&view=error",
            out.join("view_24.html").display()
        ),
        (200, 200),
        Some(&dir.path().join("view_24.png")),
        "sdfbake-view: ready errors=0 mode=error",
    );
}

#[test]
fn view_refuses_grids_over_the_limit_with_a_hint() {
    let dir = TempDir::new("view-limit");
    let page = dir.path().join("v.html");
    let o = sdfbake(&[
        "view",
        "scene:sphere",
        "--res",
        "300",
        "-o",
        page.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("at most 16777216") && err.contains("--res"),
        "{err}"
    );
    assert!(!page.exists(), "nothing written");
}

#[test]
fn default_camera_looks_at_the_front_and_render_json_reports_it() {
    let Some(meshes) = corpus_dir() else {
        return;
    };
    let dir = TempDir::new("front");
    // glTF: +z is the front (glTF 2.0, 3.4); the corpus y-up scans face +z too.
    for m in ["Duck.glb", "armadillo.obj", "bunny_npm.obj"] {
        let img = dir.path().join("f.png");
        let v = json(&[
            "render",
            meshes.join(m).to_str().unwrap(),
            "-o",
            img.to_str().unwrap(),
            "--size",
            "16x16",
            "--res",
            "24",
            "--json",
        ]);
        let cam = &v["camera"];
        let (eye, target) = (&cam["eye"], &cam["target"]);
        let dz = eye[2].as_f64().unwrap() - target[2].as_f64().unwrap();
        let dx = (eye[0].as_f64().unwrap() - target[0].as_f64().unwrap()).abs();
        assert!(
            dz > 2.0 * dx,
            "{m}: the eye is in front (+z) of the target: {cam}"
        );
        assert_eq!(cam["projection"], "pinhole");
        assert_eq!(cam["up"], serde_json::json!([0.0, 1.0, 0.0]));
        // The frame is orthonormal and right-handed: right = forward x up.
        let f = |k: &str| {
            glam::Vec3::from_slice(
                &cam[k]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap() as f32)
                    .collect::<Vec<_>>(),
            )
        };
        assert!((f("forward").cross(f("up_frame")) - f("right")).length() < 1e-5);
        // Keep the existing fields.
        for k in ["rays", "hits", "eps", "far", "mean_steps"] {
            assert!(v.get(k).is_some(), "{k}");
        }
    }
}

/// `view --json` says what it wrote: the page's size holds the embedded f16 samples, and the
/// error against the analytic sphere is positive (the interpolant is off between samples) but
/// a fraction of a voxel.
#[test]
fn view_json_reports_the_page_it_wrote() {
    let dir = TempDir::new("view-json");
    let page = dir.path().join("v.html");
    let v = json(&[
        "view",
        "scene:sphere",
        "--res",
        "24",
        "--reference",
        "scene:sphere",
        "-o",
        page.to_str().unwrap(),
        "--json",
    ]);
    let dims: Vec<u32> = v["dims"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as u32)
        .collect();
    let text = std::fs::read_to_string(&page).unwrap();
    assert!(text.len() as u64 == v["bytes"].as_u64().unwrap());
    let samples: u64 = dims.iter().map(|&d| u64::from(d)).product();
    // f16 in base64: 4 characters per 3 bytes, 2 bytes a sample.
    assert!(text.len() as u64 > samples * 2 * 4 / 3);
    let e = v["error_max"].as_f64().unwrap();
    assert!(e > 0.0, "a baked sphere is off between samples");
    let h = v["voxel_size"].as_f64().unwrap();
    assert!(
        e < 0.5 * h,
        "the error is a fraction of a voxel: {e} (voxel {h})"
    );
}
