//! `sdfbake query MESH --points IN.npy -o OUT.npy [--sign METHOD] [--winding W.npy] [--json]`:
//! signed distances (negative inside) at arbitrary points.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::json;

use super::Outcome;
use super::common::with_threads;
use super::progress::Progress;
use sdfbake::grid::io::{check_writable, npy};
use sdfbake::mesh;
use sdfbake::query::{MeshSdf, SignMethod, SignOptions};

/// The examples of `sdfbake query --help`.
const EXAMPLES: &str = "Examples:
  sdfbake query data/bunny.obj --points points.npy -o distances.npy
  sdfbake query data/torus.obj --points p.npy -o d.npy --sign winding --winding w.npy --threads 2 --json";

/// Points per progress report (and per batch handed to the BVH queries): large, because a
/// batch is sorted in Morton order and walked coherently, so smaller batches would be slower;
/// up to this many points the query is one batch, as before progress existed.
const CHUNK: usize = 1 << 20;

#[derive(clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Mesh file (.obj, .gltf, .glb, .stl, .ply).
    mesh: PathBuf,
    /// Query points: an (n, 3) float32 or float64 NPY array.
    #[arg(long)]
    points: PathBuf,
    /// Output: an (n,) float32 NPY array of signed distances.
    #[arg(short = 'o', long = "output", alias = "out")]
    output: PathBuf,
    /// Sign method: fast-winding (default), winding, pseudo-normal, ray-parity.
    #[arg(long, default_value = "fast-winding")]
    sign: SignMethod,
    /// Also write the winding numbers (n,) float32 here.
    #[arg(long)]
    winding: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object with timings (and no progress).
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<Outcome> {
    // Fail on unwritable outputs before any work.
    check_writable(&args.output)?;
    if let Some(w) = &args.winding {
        check_writable(w)?;
    }
    let (m, _) = mesh::load(&args.mesh)?;
    let points = npy::read_npy_points(&args.points)?;
    let progress = Progress::new(!args.json, "building the BVH and winding data");
    let t0 = Instant::now();
    let (sdf, prepare, d, w, seconds) = with_threads(args.threads, || {
        // The cut winding tree waits until a per-point sign pass needs it, and the BVH's boxes
        // are fitted for this many points (`MeshSdf::for_queries`), exactly as in the library's
        // one-shot `query`: the same results, bit for bit.
        let options = SignOptions {
            method: args.sign,
            ..SignOptions::default()
        };
        let sdf = MeshSdf::for_queries(&m, options, points.len() as u64);
        let prepare = t0.elapsed().as_secs_f64();
        progress.phase("querying points");
        let t1 = Instant::now();
        let mut d = vec![0.0f32; points.len()];
        let mut w = args.winding.as_ref().map(|_| vec![0.0f32; points.len()]);
        // In chunks, for progress; each chunk is still a parallel batch.
        let total = points.len() as u64;
        for (c, (pts, out)) in points.chunks(CHUNK).zip(d.chunks_mut(CHUNK)).enumerate() {
            let wn = w
                .as_deref_mut()
                .map(|w| &mut w[c * CHUNK..c * CHUNK + pts.len()]);
            sdf.query_batch(pts, out, wn);
            progress.update((c * CHUNK + pts.len()) as u64, total);
        }
        (sdf, prepare, d, w, t1.elapsed().as_secs_f64())
    })?;
    progress.finish();
    npy::write_npy_f32_1d(&args.output, &d)
        .with_context(|| format!("writing {}", args.output.display()))?;
    if let (Some(path), Some(w)) = (&args.winding, &w) {
        npy::write_npy_f32_1d(path, w).with_context(|| format!("writing {}", path.display()))?;
    }
    let inside = d.iter().filter(|&&x| x < 0.0).count();
    let pps = points.len() as f64 / seconds.max(1e-12);
    if args.json {
        super::print_json(&json!({
            "points": points.len(),
            "inside": inside,
            "seconds": seconds,
            "prepare_seconds": prepare,
            "points_per_second": pps,
            "sign_method": args.sign.name(),
            "sign_path": sdf.batch_sign_path(args.winding.is_some()).name(),
            "triangles": m.num_triangles(),
            "flipped_triangles": sdf.orient_report().flipped_triangles,
        }));
    } else {
        println!(
            "{} points ({} inside) against {} triangles in {:.3} s ({:.2} M points/s; BVH and winding data built in {:.3} s), sign: {} ({})",
            points.len(),
            inside,
            m.num_triangles(),
            seconds,
            pps / 1e6,
            prepare,
            args.sign,
            sdf.batch_sign_path(args.winding.is_some()).name()
        );
        if sdf.orient_report().flipped_triangles > 0 {
            println!(
                "note: orientation repaired, {} triangles flipped ({} parts were inside out)",
                sdf.orient_report().flipped_triangles,
                sdf.orient_report().inverted_patches
            );
        }
    }
    Ok(Outcome::Ok)
}
