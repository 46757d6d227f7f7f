//! `sdfbake demo [--mesh MESH] [--res N] [-o DIR] [--threads N] [--json]`: the whole pipeline
//! on a bundled mesh: bake it, write the grid, render it, and measure the grid against the
//! exact mesh field with the error computation `eval` uses (so `eval` of the written grid
//! against the mesh gives the same figures).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::json;

use super::Outcome;
use super::common::{DEFAULT_PAD, with_threads};
use super::progress::Progress;
use sdfbake::bake::bake_mesh;
use sdfbake::grid::GridSpec;
use sdfbake::grid::io::{self, GridFormat, GridMeta, ValueType};
use sdfbake::march::Method;
use sdfbake::measure::{ErrorConfig, Reference, grid_error};
use sdfbake::query::{MeshSdf, SignMethod};
use sdfbake::render::{Aov, Field, field::framing_view};

/// The examples of `sdfbake demo --help`.
const EXAMPLES: &str = "Examples:
  sdfbake demo                                   # data/bunny.obj at --res 128 into out/demo
  sdfbake demo --res 64 -o /tmp/demo --threads 2
  sdfbake demo --mesh data/torus.obj -o out/torus --json";

#[derive(clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Mesh to bake (default: the bundled low-poly Stanford bunny, data/bunny.obj).
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Samples along the longest axis.
    #[arg(long, default_value_t = 128)]
    res: u32,
    /// Output directory (created if missing).
    #[arg(
        short = 'o',
        long = "output",
        alias = "out",
        default_value = "out/demo"
    )]
    output: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of the summary (and no progress).
    #[arg(long)]
    json: bool,
}

/// The bundled mesh: `data/bunny.obj` under the working directory, else under the source tree
/// this binary was built from.
fn default_mesh() -> PathBuf {
    let local = PathBuf::from("data/bunny.obj");
    if local.is_file() {
        local
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/bunny.obj")
    }
}

pub fn run(args: Args) -> Result<Outcome> {
    let mesh_path = args.mesh.clone().unwrap_or_else(default_mesh);
    std::fs::create_dir_all(&args.output).with_context(|| {
        format!(
            "{}: cannot create the output directory",
            args.output.display()
        )
    })?;
    let stem = mesh_path
        .file_stem()
        .map_or_else(|| "mesh".to_string(), |s| s.to_string_lossy().into_owned());
    let grid_path = args.output.join(format!("{stem}.sdfb"));
    let image_path = args.output.join(format!("{stem}.png"));
    io::check_writable(&grid_path)?;
    io::check_writable(&image_path)?;

    let (mesh, _) = sdfbake::mesh::load(&mesh_path)?;
    let spec = GridSpec::from_bounds_res(mesh.bounds(), args.res, DEFAULT_PAD)?;
    super::common::check_memory(
        spec.dense_bytes() * 2,
        None,
        "the demo grid",
        "use a smaller --res",
    )?;
    let progress = Progress::new(!args.json, "building the BVH and winding data");
    let run = || -> Result<_> {
        let t0 = Instant::now();
        let sdf = Arc::new(MeshSdf::new(&mesh, SignMethod::FastWinding));
        let prepare = t0.elapsed().as_secs_f64();
        progress.phase("baking");
        let t1 = Instant::now();
        let (grid, stats) = bake_mesh(&sdf, &spec, Some(&progress.callback()));
        let bake_seconds = t1.elapsed().as_secs_f64();
        let meta = GridMeta::new(
            mesh_path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        )
        .with_sign_method(SignMethod::FastWinding.name())
        .with_param("pad_voxels", DEFAULT_PAD);
        io::save(&grid_path, &grid, &meta, GridFormat::Native, ValueType::F32)?;

        // Render the baked grid (not the mesh): what a ray-marching user of the file would see.
        progress.phase("rendering 512x512");
        let field = Field::Grid(Box::new(grid));
        let view = framing_view(mesh.bounds());
        let t2 = Instant::now();
        let (frame, _) = sdfbake::render::render_view_observed(
            &field,
            view,
            512,
            512,
            Method::Sphere,
            true,
            Some(&progress.callback()),
        )?;
        let render_seconds = t2.elapsed().as_secs_f64();
        sdfbake::render::write_frame(&image_path, &frame, Aov::Shaded)?;

        // Error of the grid against the exact mesh field: the computation `eval` runs, with
        // its defaults, so `sdfbake eval GRID --reference MESH` prints the same figures.
        progress.phase("measuring");
        let reference = Reference::mesh_sdf(mesh_path.display().to_string(), sdf);
        let err = grid_error(
            field.sdf(),
            &spec,
            &reference,
            &ErrorConfig::default(),
            Some(&progress.callback()),
        );
        Ok((prepare, stats, bake_seconds, frame, render_seconds, err))
    };
    let (prepare, stats, bake_seconds, frame, render_seconds, err) =
        with_threads(args.threads, run)??;
    progress.finish();
    let grid_bytes = std::fs::metadata(&grid_path).map_or(0, |m| m.len());
    let h = spec.voxel_size;
    let (e_near, e_all) = (&err.near, &err.uniform);
    let cells = spec.num_samples();
    let s = frame.stats;
    if args.json {
        super::print_json(&json!({
            "mesh": mesh_path.display().to_string(),
            "triangles": mesh.num_triangles(),
            "dims": spec.dims.to_array(),
            "voxel_size": h,
            "prepare_seconds": prepare,
            "bake_seconds": bake_seconds,
            "cells_per_second": cells as f64 / bake_seconds.max(1e-12),
            "sign_path": stats.sign.path,
            "grid": grid_path.display().to_string(),
            "grid_bytes": grid_bytes,
            "image": image_path.display().to_string(),
            "render_seconds": render_seconds,
            "rays": s.rays,
            "hits": s.hits,
            "mean_steps": s.mean_steps(),
            "near_surface": e_near,
            "uniform": e_all,
            "surface": err.surface,
            "near_sign_flips": err.near_flips,
        }));
    } else {
        println!(
            "sdfbake demo: {} ({} triangles)",
            mesh_path.display(),
            mesh.num_triangles()
        );
        println!(
            "  bake    {}x{}x{} samples, voxel {:.4}: {:.3} s ({:.1} M samples/s; BVH and winding data {:.3} s), {} samples inside",
            spec.dims.x,
            spec.dims.y,
            spec.dims.z,
            h,
            bake_seconds,
            cells as f64 / bake_seconds.max(1e-12) / 1e6,
            prepare,
            stats.inside_samples
        );
        println!(
            "  grid    {} ({:.1} MiB)",
            grid_path.display(),
            grid_bytes as f64 / (1u64 << 20) as f64
        );
        println!(
            "  render  {} 512x512 sphere-traced: {:.3} s ({:.1} M rays/s, {:.1} mean steps, {} hits)",
            image_path.display(),
            render_seconds,
            s.rays as f64 / render_seconds.max(1e-12) / 1e6,
            s.mean_steps(),
            s.hits
        );
        println!(
            "  error   grid vs exact mesh distance, within 2 voxels of the surface ({} points): max {:.2e} ({:.3} voxels), RMS {:.2e}, {} wrong signs",
            e_near.count,
            e_near.max,
            e_near.max / h as f64,
            e_near.rms,
            e_near.wrong_sign
        );
        if let Some(n) = super::eval::sign_note(
            "near surface",
            e_near.wrong_sign,
            e_near.count,
            err.near_flips,
        ) {
            println!("          {n}");
        }
        println!(
            "          uniform in the mesh's box ({} points): max {:.2e}, RMS {:.2e}; on the surface ({} points): max {:.2e}",
            e_all.count, e_all.max, e_all.rms, err.surface.count, err.surface.max
        );
        println!(
            "          (the figures of: sdfbake eval {} --reference {})",
            grid_path.display(),
            mesh_path.display()
        );
    }
    Ok(Outcome::Ok)
}
