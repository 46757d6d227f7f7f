//! `sdfbake demo [--mesh MESH] [--res N] [-o DIR] [--json]`: the whole pipeline on a bundled
//! mesh: bake it, write the grid, render it, and measure the grid against the exact mesh field.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::json;

use super::Outcome;
use sdfbake::bake::bake_mesh;
use sdfbake::grid::GridSpec;
use sdfbake::grid::io::{self, GridFormat, GridMeta, ValueType};
use sdfbake::march::Method;
use sdfbake::measure::{CompareOptions, SampleSet, compare};
use sdfbake::query::{MeshSdf, SignMethod};
use sdfbake::render::{Aov, Field, field::framing_view};

#[derive(clap::Args)]
pub struct Args {
    /// Mesh to bake (default: the bundled low-poly Stanford bunny, data/bunny.obj).
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Samples along the longest axis.
    #[arg(long, default_value_t = 128)]
    res: u32,
    /// Output directory (created if missing).
    #[arg(short = 'o', long = "out", default_value = "out/demo")]
    out: PathBuf,
    /// Print one JSON object instead of the summary.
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
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;
    let stem = mesh_path
        .file_stem()
        .map_or_else(|| "mesh".to_string(), |s| s.to_string_lossy().into_owned());
    let grid_path = args.out.join(format!("{stem}.sdfb"));
    let image_path = args.out.join(format!("{stem}.png"));
    io::check_writable(&grid_path)?;
    io::check_writable(&image_path)?;

    let (mesh, _) = sdfbake::mesh::load(&mesh_path)?;
    let t0 = Instant::now();
    let sdf = MeshSdf::new(&mesh, SignMethod::FastWinding);
    let prepare = t0.elapsed().as_secs_f64();
    let spec = GridSpec::from_bounds_res(mesh.bounds(), args.res, 2.0)?;
    super::common::check_memory(
        spec.dense_bytes() * 2,
        None,
        "the demo grid",
        "use a smaller --res",
    )?;
    let t1 = Instant::now();
    let (grid, stats) = bake_mesh(&sdf, &spec, None);
    let bake_seconds = t1.elapsed().as_secs_f64();
    let meta = GridMeta::new(
        mesh_path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
    )
    .with_sign_method(SignMethod::FastWinding.name())
    .with_param("pad_voxels", 2.0);
    io::save(&grid_path, &grid, &meta, GridFormat::Native, ValueType::F32)?;
    let grid_bytes = std::fs::metadata(&grid_path).map_or(0, |m| m.len());

    // Render the baked grid (not the mesh): what a ray-marching user of the file would see.
    let h = spec.voxel_size;
    let field = Field::Grid(Box::new(grid));
    let view = framing_view(mesh.bounds());
    let t2 = Instant::now();
    let (frame, _) = sdfbake::render::render_view(&field, view, 512, 512, Method::Sphere, true)?;
    let render_seconds = t2.elapsed().as_secs_f64();
    sdfbake::render::write_frame(&image_path, &frame, Aov::Shaded)?;

    // Error of the grid against the exact mesh field, near the surface and everywhere.
    let bounds = mesh.bounds();
    let near = SampleSet::near_surface(&sdf, bounds.padded(2.0 * h), 2.0 * h, 20_000, 1);
    let uniform = SampleSet::uniform(spec.sample_bounds(), 20_000, 2);
    let opts = CompareOptions {
        gradient_step: None,
    };
    let e_near = compare(field.sdf(), &sdf, &near.points, &opts);
    let e_all = compare(field.sdf(), &sdf, &uniform.points, &opts);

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
        println!(
            "          everywhere in the grid ({} points): max {:.2e}, RMS {:.2e}",
            e_all.count, e_all.max, e_all.rms
        );
    }
    Ok(Outcome::Ok)
}
