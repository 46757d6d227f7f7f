//! Helpers shared by the bench binaries: the corpus, the machine header, seeded point sets,
//! peak-memory probes from `/proc/self/status`, child processes per case, and the peer crate's
//! mesh format.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use glam::Vec3;
use sdfbake::Aabb;
use sdfbake::measure::rng::SplitMix64;
use sdfbake::mesh::TriMesh;

/// `../shared/meshes` next to the checkout, if it holds the corpus; otherwise prints why the
/// corpus cases are skipped.
pub fn corpus_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
    if dir.join("facts.json").is_file() {
        Some(dir)
    } else {
        println!("SKIP: ../shared/meshes not found; corpus cases not run");
        None
    }
}

/// Loads a corpus mesh, or prints a SKIP line and returns `None` when the file is absent.
pub fn load_corpus(dir: &Path, name: &str) -> Option<TriMesh> {
    let path = dir.join(name);
    if !path.is_file() {
        println!("SKIP: {name} not in the corpus");
        return None;
    }
    match sdfbake::mesh::load(&path) {
        Ok((m, _)) => Some(m),
        Err(e) => {
            println!("SKIP: {name} did not load: {e}");
            None
        }
    }
}

/// An environment variable parsed as a number, or `default`.
pub fn env_num<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn command_line(cmd: &str, args: &[&str]) -> String {
    Command::new(cmd)
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// The CPU model from `/proc/cpuinfo` (what `lscpu` calls "Model name").
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// The 1, 5 and 15 minute load averages, as `/proc/loadavg` gives them.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// Prints what the figures depend on: machine, threads, load, compiler, date, profile.
pub fn print_header(bench: &str) {
    println!("# {bench}");
    println!(
        "machine: {} | {} logical CPUs | rayon threads {} | load average {}",
        cpu_model(),
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        rayon::current_num_threads(),
        load_average()
    );
    println!(
        "{} | {} | profile {}",
        command_line("rustc", &["-V"]),
        command_line("date", &["-u", "+%Y-%m-%d %H:%M UTC"]),
        if cfg!(debug_assertions) {
            "debug (figures meaningless)"
        } else {
            "release"
        }
    );
}

/// The box grown by `frac` of its own extent on every side, per axis (`0.1` = "10%-padded").
pub fn padded_box(b: Aabb, frac: f32) -> Aabb {
    let pad = b.size() * frac;
    Aabb::new(b.min - pad, b.max + pad)
}

/// `n` points uniform in `b`, fixed by `seed`.
pub fn uniform_points(b: Aabb, n: usize, seed: u64) -> Vec<Vec3> {
    let mut rng = SplitMix64::new(seed);
    (0..n).map(|_| rng.point_in(&b)).collect()
}

/// `n` points near the surface: a point uniform on the surface (area-weighted triangle, uniform
/// barycentrics) plus an offset uniform in the cube of half side `r`. Fixed by `seed`.
pub fn near_surface_points(mesh: &TriMesh, n: usize, r: f32, seed: u64) -> Vec<Vec3> {
    let mut cum = Vec::with_capacity(mesh.num_triangles());
    let mut total = 0.0f64;
    for t in 0..mesh.num_triangles() {
        let [a, b, c] = mesh.triangle(t);
        total += 0.5 * f64::from((b - a).cross(c - a).length());
        cum.push(total);
    }
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let x = rng.next_f64() * total;
            let t = cum.partition_point(|&c| c <= x).min(cum.len() - 1);
            let [a, b, c] = mesh.triangle(t);
            let (mut u, mut v) = (rng.next_f64() as f32, rng.next_f64() as f32);
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let s = a + u * (b - a) + v * (c - a);
            let mut off = || (2.0 * rng.next_f64() as f32 - 1.0) * r;
            s + Vec3::new(off(), off(), off())
        })
        .collect()
}

/// Seconds taken by `f`, and its result.
pub fn timed<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let t0 = Instant::now();
    let out = f();
    (t0.elapsed().as_secs_f64(), out)
}

/// The smallest wall time of `runs` calls of `f` (at least one), and the last result.
pub fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..runs.max(1) {
        let (s, o) = timed(&mut f);
        best = best.min(s);
        out = Some(o);
    }
    (best, out.expect("at least one run"))
}

/// A field of `/proc/self/status` in bytes (`VmRSS`, `VmHWM`, ...), when the kernel gives it.
pub fn vm_bytes(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets the process's peak resident set (`VmHWM`) to its current size: writing `5` to
/// `/proc/self/clear_refs` (Linux 4.0+). Returns false where that is not possible, and the
/// peak then includes everything before.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Runs this bench binary again with `args` (one case per process, so that peak memory and
/// allocator state belong to that case alone) and returns its stdout lines. Panics with the
/// child's stderr if it fails: a bench that cannot run its case has nothing to report.
pub fn run_child(args: &[String]) -> Vec<String> {
    let exe = std::env::current_exe().expect("own executable");
    let out = Command::new(exe)
        .args(args)
        .output()
        .expect("spawn child case");
    if !out.status.success() {
        panic!(
            "child case {args:?} failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

/// The mesh in the peer crate's input form: `[f32; 3]` positions and a flat triangle list.
pub fn to_peer(mesh: &TriMesh) -> (Vec<[f32; 3]>, Vec<u32>) {
    (
        mesh.positions().iter().map(|p| p.to_array()).collect(),
        mesh.triangles().iter().flatten().copied().collect(),
    )
}

/// Sign disagreements and the largest difference of magnitudes between two signed fields
/// over the same points. Zero counts as outside on both sides (`< 0.0` is inside).
pub fn compare(a: &[f32], b: &[f32]) -> (usize, f32) {
    assert_eq!(a.len(), b.len());
    let mut wrong = 0;
    let mut max_diff = 0.0f32;
    for (&x, &y) in a.iter().zip(b) {
        if (x < 0.0) != (y < 0.0) {
            wrong += 1;
        }
        max_diff = max_diff.max((x.abs() - y.abs()).abs());
    }
    (wrong, max_diff)
}

/// Mebibytes.
pub fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1024.0 * 1024.0)
}
