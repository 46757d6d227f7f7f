//! Dense bake speed and memory (issue 4): `bake_mesh` at 128^3 and 256^3 for each sign method,
//! beside the peer crate mesh_to_sdf's `generate_grid_sdf` on the same sample positions, in the
//! same run. Run with `cargo bench --bench bake`.
//!
//! Cases are `bake/<mesh>/<impl>/<nx>x<ny>x<nz>`: armadillo.obj (86,482 triangles, from
//! `../shared/meshes`, skipped when absent) and an icosphere of 5 subdivisions (20,480
//! triangles, radius 1). Each grid has exactly `res^3` samples around the mesh's bounds with 2
//! voxels of padding (`GridSpec::from_bounds_dims`). The peer's grid is `Grid::new(origin,
//! [h; 3], dims)`: its cell `[i, j, k]` is at `first_cell + cell_size * (i, j, k)`, the same f32
//! operations as `GridSpec::position`, so both sample identical positions; its storage is z
//! fastest and is reordered before comparing. The peer uses `SignMethod::Raycast` (three
//! axis-aligned scanline rays with a majority vote), its robust sign.
//!
//! Each case runs in its own child process, so that its peak memory is its own: after setup
//! (mesh loaded; for sdfbake the `MeshSdf` built) the child notes `VmRSS`, resets the peak
//! (`/proc/self/clear_refs`), bakes, and reads `VmHWM`. "bake extra" is that peak minus the
//! resident size before the bake, compared with the grid's own `4 * cells` bytes. The children
//! write their grids (x fastest) to a temporary folder so that the parent can compare them with
//! the exact-winding bake.
//!
//! Environment: `SDFBAKE_BENCH_RES` (comma-separated resolutions, default `128,256`),
//! `SDFBAKE_BENCH_RUNS` (timed bakes per case, best kept; default 1: the first bake is timed,
//! and memory is measured on it), `RAYON_NUM_THREADS`.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use glam::UVec3;
use sdfbake::bake::bake_mesh;
use sdfbake::grid::GridSpec;
use sdfbake::mesh::{TriMesh, shapes};
use sdfbake::query::{MeshSdf, SignMethod};

const SPHERE: &str = "icosphere5";
const IMPLS: &[&str] = &[
    "winding",
    "fast-winding",
    "pseudo-normal",
    "ray-parity",
    "mesh_to_sdf-raycast",
];

fn load_mesh(name: &str) -> Option<TriMesh> {
    if name == SPHERE {
        return Some(shapes::icosphere(1.0, 5).expect("valid icosphere"));
    }
    load_corpus(&corpus_dir()?, name)
}

fn spec_for(mesh: &TriMesh, res: u32) -> GridSpec {
    GridSpec::from_bounds_dims(mesh.bounds(), UVec3::splat(res), 2.0).expect("valid spec")
}

fn grid_path(dir: &Path, mesh: &str, imp: &str, res: u32) -> PathBuf {
    dir.join(format!("{mesh}-{imp}-{res}.f32"))
}

fn write_f32(path: &Path, v: &[f32]) {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).expect("write grid to the temporary folder");
}

fn read_f32(path: &Path) -> Vec<f32> {
    std::fs::read(path)
        .expect("read grid")
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// One case in this process: prints `key=value` pairs on one line.
fn child(mesh_name: &str, imp: &str, res: u32, out: &Path, runs: usize) {
    let mesh = load_mesh(mesh_name).expect("parent checked the mesh");
    let spec = spec_for(&mesh, res);
    let cells = spec.num_samples();
    let (setup, secs, values, extra) = if imp.starts_with("mesh_to_sdf") {
        let (verts, idx) = to_peer(&mesh);
        let d = spec.dims;
        let h = spec.voxel_size;
        let grid = mesh_to_sdf::Grid::new(
            spec.origin.to_array(),
            [h, h, h],
            [d.x as usize, d.y as usize, d.z as usize],
        );
        let setup_peak = vm_bytes("VmHWM").unwrap_or(0);
        let before = vm_bytes("VmRSS").unwrap_or(0);
        let reset = reset_peak_rss();
        let (secs, peer) = best_of(runs, || {
            mesh_to_sdf::generate_grid_sdf(
                &verts,
                mesh_to_sdf::Topology::TriangleList(Some(&idx)),
                &grid,
                mesh_to_sdf::SignMethod::Raycast,
            )
        });
        let peak = vm_bytes("VmHWM").unwrap_or(0);
        // z fastest -> x fastest.
        let mut values = vec![0.0f32; peer.len()];
        for (s, v) in values.iter_mut().enumerate() {
            let c = spec.coords(s);
            *v = peer[grid.get_cell_idx(&[c.x as usize, c.y as usize, c.z as usize])];
        }
        let extra =
            format!("setup_peak={setup_peak} before={before} peak={peak} reset={reset} stats=-");
        (0.0, secs, values, extra)
    } else {
        let method: SignMethod = imp.parse().expect("sign method name");
        let (setup, sdf) = timed(|| MeshSdf::new(&mesh, method));
        let setup_peak = vm_bytes("VmHWM").unwrap_or(0);
        let before = vm_bytes("VmRSS").unwrap_or(0);
        let reset = reset_peak_rss();
        let (secs, (grid, stats)) = best_of(runs, || bake_mesh(&sdf, &spec, None));
        let peak = vm_bytes("VmHWM").unwrap_or(0);
        let extra = format!(
            "setup_peak={setup_peak} before={before} peak={peak} reset={reset} stats=distance:{:.3}s,sign:{:.3}s,path:{:?},windings:{},regions:{}",
            stats.distance_seconds,
            stats.sign_seconds,
            stats.sign.path,
            stats.sign.winding_evaluations,
            stats.sign.regions
        );
        (setup, secs, grid.into_values(), extra)
    };
    write_f32(&grid_path(out, mesh_name, imp, res), &values);
    println!("case setup={setup} secs={secs} cells={cells} {extra}");
}

fn field<'a>(line: &'a str, key: &str) -> &'a str {
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
        .unwrap_or("")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = env_num("SDFBAKE_BENCH_RUNS", 1);
    if let Some(pos) = args.iter().position(|a| a == "--case") {
        let a = &args[pos + 1..];
        child(
            &a[0],
            &a[1],
            a[2].parse().expect("resolution"),
            Path::new(&a[3]),
            runs,
        );
        return;
    }
    print_header("dense bake bench (issue 4)");
    let resolutions: Vec<u32> = std::env::var("SDFBAKE_BENCH_RES")
        .unwrap_or_else(|_| "128,256".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let tmp = std::env::temp_dir().join(format!("sdfbake-bench-bake-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).expect("temporary folder");
    println!(
        "one child process per case; best of {runs} bake(s); memory: VmHWM after a reset minus VmRSS before the bake\n"
    );
    println!(
        "| case | tris | setup ms | bake s | M cells/s | M cells/s incl. setup | grid MiB | bake extra MiB | extra / grid | process peak MiB | vs exact: sign diff | max abs diff | sign pass |"
    );
    println!(
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"
    );
    for mesh_name in ["armadillo.obj", SPHERE] {
        let Some(mesh) = load_mesh(mesh_name) else {
            continue;
        };
        let tris = mesh.num_triangles();
        for &res in &resolutions {
            let spec = spec_for(&mesh, res);
            let d = spec.dims;
            let grid_bytes = spec.dense_bytes();
            let mut rates = Vec::new();
            for &imp in IMPLS {
                let lines = run_child(&[
                    "--case".into(),
                    mesh_name.into(),
                    imp.into(),
                    res.to_string(),
                    tmp.display().to_string(),
                ]);
                let line = lines
                    .iter()
                    .find(|l| l.starts_with("case "))
                    .expect("child prints its case line");
                let num = |k: &str| field(line, k).parse::<f64>().unwrap_or(f64::NAN);
                let (setup, secs, cells) = (num("setup"), num("secs"), num("cells"));
                let (before, peak, setup_peak) = (num("before"), num("peak"), num("setup_peak"));
                let extra = (peak - before).max(0.0);
                let reference = read_f32(&grid_path(&tmp, mesh_name, "winding", res));
                let values = read_f32(&grid_path(&tmp, mesh_name, imp, res));
                let (wrong, max_diff) = compare(&values, &reference);
                rates.push((imp, cells / secs / 1e6, cells / (secs + setup) / 1e6));
                println!(
                    "| bake/{mesh_name}/{imp}/{}x{}x{} | {tris} | {:.1} | {secs:.3} | {:.2} | {:.2} | {:.1} | {:.1} | {:.2} | {:.1} | {wrong} ({:.4}%) | {max_diff:.2e} | {} |",
                    d.x,
                    d.y,
                    d.z,
                    setup * 1e3,
                    cells / secs / 1e6,
                    cells / (secs + setup) / 1e6,
                    mib(grid_bytes),
                    mib(extra as u64),
                    extra / grid_bytes as f64,
                    mib(peak.max(setup_peak) as u64),
                    100.0 * wrong as f64 / cells,
                    field(line, "stats"),
                );
                if field(line, "reset") != "true" {
                    println!("  (peak reset unavailable: the peak includes setup)");
                }
            }
            let peer = rates
                .iter()
                .find(|r| r.0.starts_with("mesh_to_sdf"))
                .map_or(f64::NAN, |r| r.2);
            let ratios: Vec<String> = rates
                .iter()
                .filter(|r| !r.0.starts_with("mesh_to_sdf"))
                .map(|r| format!("{} {:.2}x", r.0, r.2 / peer))
                .collect();
            println!(
                "  ratio to mesh_to_sdf at {res}^3 (cells/s incl. setup; the peer builds its trees inside the call): {}",
                ratios.join(", ")
            );
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
