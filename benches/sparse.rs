//! Narrow-band bakes (issue 5): armadillo.obj at 256³, 512³ and 1024³ with a band of 3 voxels,
//! time and memory per size, against the dense f32 grid of the same spec. Run with
//! `cargo bench --bench sparse`.
//!
//! Cases are `sparse/armadillo/<res>`. Each runs in its own child process so that its peak
//! resident memory is its own: after loading and preparing the mesh (BVH, winding data) the
//! peak is reset (`/proc/self/clear_refs`), then the bake runs and `VmHWM` minus the resident
//! size before it is the bake's peak extra memory. "Grid bytes" is the sparse grid's own size
//! (brick samples, one bound per empty brick, the brick table). The growth exponent between
//! sizes is `log(t2/t1) / log(n2/n1)`: 2 for work proportional to the band (N²), 3 for N³.
//! Environment: `SDFBAKE_BENCH_RUNS` (timed runs per case, best kept, default 1),
//! `SDFBAKE_BENCH_RES` (comma-separated resolutions), `RAYON_NUM_THREADS`.

mod common;

use common::*;
use sdfbake::bake::bake_mesh_sparse;
use sdfbake::grid::GridSpec;
use sdfbake::query::{MeshSdf, SignMethod};

const BAND: f32 = 3.0;

fn case(res: u32) {
    let dir = corpus_dir().expect("checked by the parent");
    let mesh = load_corpus(&dir, "armadillo.obj").expect("checked by the parent");
    let sdf = MeshSdf::new(&mesh, SignMethod::FastWinding);
    let spec = GridSpec::from_bounds_res(mesh.bounds(), res, 2.0).unwrap();
    let before = vm_bytes("VmRSS").unwrap_or(0);
    reset_peak_rss();
    let runs = env_num("SDFBAKE_BENCH_RUNS", 1usize);
    let (secs, (grid, stats)) =
        best_of(runs, || bake_mesh_sparse(&sdf, &spec, BAND, None).unwrap());
    let peak = vm_bytes("VmHWM").unwrap_or(0).saturating_sub(before);
    println!(
        "RESULT {} {} {} {} {} {} {} {} {} {} {} {}",
        spec.dims.x,
        spec.dims.y,
        spec.dims.z,
        secs,
        grid.bytes(),
        spec.dense_bytes(),
        peak,
        stats.dense_bricks,
        stats.empty_bricks,
        stats.band_cells,
        stats.distance_seconds,
        stats.sign_seconds
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(pos) = args.iter().position(|a| a == "--case") {
        case(args[pos + 1].parse().expect("resolution"));
        return;
    }
    print_header("sparse bake (issue 5)");
    let Some(dir) = corpus_dir() else { return };
    if load_corpus(&dir, "armadillo.obj").is_none() {
        return;
    }
    let resolutions: Vec<u32> = std::env::var("SDFBAKE_BENCH_RES")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![256, 512, 1024]);
    println!("band {BAND} voxels, brick 8^3, fast-winding signs\n");
    println!(
        "| case | dims | seconds | distances s | signs s | dense bricks | band samples | grid MiB | dense f32 MiB | grid / dense | peak extra MiB | growth vs previous |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut prev: Option<(u32, f64)> = None;
    for res in resolutions {
        let lines = run_child(&["--case".into(), res.to_string()]);
        let line = lines
            .iter()
            .find(|l| l.starts_with("RESULT "))
            .expect("child reports a RESULT line");
        let f: Vec<f64> = line[7..]
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        let (secs, grid_b, dense_b, peak) = (f[3], f[4], f[5], f[6]);
        let growth = prev.map_or("-".to_string(), |(r0, t0)| {
            format!("N^{:.2}", (secs / t0).ln() / (res as f64 / r0 as f64).ln())
        });
        println!(
            "| `sparse/armadillo/{res}` | {}x{}x{} | {:.3} | {:.3} | {:.3} | {} | {} | {:.1} | {:.0} | {:.1}% | {:.1} | {growth} |",
            f[0],
            f[1],
            f[2],
            secs,
            f[10],
            f[11],
            f[7],
            f[9],
            grid_b / 1048576.0,
            dense_b / 1048576.0,
            100.0 * grid_b / dense_b,
            peak / 1048576.0
        );
        prev = Some((res, secs));
    }
}
