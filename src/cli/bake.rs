//! `sdfbake bake MESH -o OUT [--res N | --dims X,Y,Z | --voxel H] [--pad VOXELS]
//! [--band VOXELS] [--sign METHOD] [--format native|npy|exr|vdb] [--f16] [--threads N] [--json]`:
//! flags, help, progress and the summary.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use glam::UVec3;
use serde_json::json;

use super::Outcome;
use super::common::{DEFAULT_PAD, check_memory, parse_uvec3, with_threads};
use super::convert::{OutFormat, write_grid};
use super::progress::Progress;
use sdfbake::bake::{bake_mesh, bake_mesh_sparse};
use sdfbake::grid::GridSpec;
use sdfbake::grid::io::native::AnyGrid;
use sdfbake::grid::io::{self, GridMeta, ValueType};
use sdfbake::grid::sparse::MIN_BAND;
use sdfbake::mesh;
use sdfbake::query::{MeshSdf, SignMethod, SignOptions};

/// The examples of `sdfbake bake --help`.
const EXAMPLES: &str = "Examples:
  sdfbake bake data/bunny.obj -o bunny.sdfb                  # 128 samples on the longest axis
  sdfbake bake data/bunny.obj -o bunny.npy --res 256 --threads 2
  sdfbake bake data/torus.obj -o torus.sdfb --res 512 --band 3   # narrow band
  sdfbake bake data/box.obj -o box.exr --voxel 0.01 --pad 4 --f16";

#[derive(clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Mesh file (.obj, .gltf, .glb, .stl, .ply).
    pub mesh: PathBuf,
    /// Output grid file (.sdfb native, .npy with a .npy.json sidecar, .exr).
    #[arg(short = 'o', long = "output", alias = "out")]
    pub output: PathBuf,
    /// Samples along the longest axis (default 128 unless --dims or --voxel is given).
    #[arg(long, conflicts_with_all = ["dims", "voxel"])]
    pub res: Option<u32>,
    /// Exact sample counts X,Y,Z; the voxel size is the smallest that fits the mesh.
    #[arg(long, value_parser = parse_uvec3, conflicts_with = "voxel")]
    pub dims: Option<UVec3>,
    /// Voxel size in mesh units.
    #[arg(long)]
    pub voxel: Option<f32>,
    /// Padding around the mesh's bounding box, in voxels.
    #[arg(long, default_value_t = DEFAULT_PAD, value_name = "VOXELS")]
    pub pad: f32,
    /// Narrow band: store exact values only within this many voxels of the surface (at least
    /// 2), signs and distance bounds elsewhere. Native and VDB files keep the band; NPY and
    /// EXR get the densified grid.
    #[arg(long, value_name = "VOXELS")]
    pub band: Option<f32>,
    /// Sign method: fast-winding (default), winding, pseudo-normal, ray-parity.
    #[arg(long, default_value = "fast-winding")]
    pub sign: SignMethod,
    /// Output format: native, npy, exr, vdb (default: from the extension).
    #[arg(long, value_enum, ignore_case = true)]
    pub format: Option<OutFormat>,
    /// Store values as f16 (half the size; relative error up to 2^-11).
    #[arg(long)]
    pub f16: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Refuse bakes whose memory estimate exceeds this many MiB (default: 80% of available).
    #[arg(long)]
    pub max_memory: Option<u64>,
    /// Print one JSON object instead of the summary (and no progress).
    #[arg(long)]
    pub json: bool,
}

/// The grid spec the size flags ask for.
pub fn spec_from_args(
    bounds: sdfbake::Aabb,
    res: Option<u32>,
    dims: Option<UVec3>,
    voxel: Option<f32>,
    pad: f32,
) -> Result<GridSpec> {
    Ok(match (res, dims, voxel) {
        (_, Some(d), _) => GridSpec::from_bounds_dims(bounds, d, pad)?,
        (_, _, Some(h)) => GridSpec::from_bounds_voxel(bounds, h, pad)?,
        (r, None, None) => GridSpec::from_bounds_res(bounds, r.unwrap_or(128), pad)?,
    })
}

pub fn run(args: Args) -> Result<Outcome> {
    let format = match args.format {
        Some(f) => f,
        None => OutFormat::from_path(&args.output)?,
    };
    io::check_writable(&args.output)?;
    // From the start: loading a large mesh takes seconds too, and a piped run shows it.
    let progress = Progress::new(!args.json, "loading the mesh");
    let (m, _) = mesh::load(&args.mesh)?;
    let spec = spec_from_args(m.bounds(), args.res, args.dims, args.voxel, args.pad)?;
    if let Some(band) = args.band {
        if !(band.is_finite() && band >= MIN_BAND) {
            bail!(sdfbake::Error::InvalidArgument(format!(
                "--band {band}: a narrow band must be at least {MIN_BAND} voxels wide"
            )));
        }
        // NPY and EXR get the densified grid (EXR's writer copies it once more).
        let densified = match format {
            OutFormat::Npy => spec.num_samples() * 4,
            OutFormat::Exr => spec.num_samples() * 8,
            _ => 0,
        };
        check_memory(
            sdfbake::memory::sparse_bake_bytes(&spec, &m, band) + densified,
            args.max_memory,
            &format!(
                "a narrow-band {}x{}x{} grid",
                spec.dims.x, spec.dims.y, spec.dims.z
            ),
            "use a coarser --res or --voxel",
        )?;
        return run_sparse(&args, &m, &spec, band, format, progress);
    }
    let needed = sdfbake::memory::dense_bake_bytes(&spec, &m, args.sign, format == OutFormat::Exr);
    check_memory(
        needed,
        args.max_memory,
        &format!(
            "a dense {}x{}x{} grid",
            spec.dims.x, spec.dims.y, spec.dims.z
        ),
        "use a coarser --res or --voxel, or a narrow band (--band)",
    )?;
    let value_type = if args.f16 {
        ValueType::F16
    } else {
        ValueType::F32
    };

    let t0 = Instant::now();
    progress.phase("building the BVH and winding data");
    let (grid, stats, prepare) = with_threads(args.threads, || {
        let tp = Instant::now();
        // The cut winding tree waits for a sign pass that needs it, and the BVH's boxes are
        // fitted for the grid's samples (`MeshSdf::for_queries`).
        let sdf = MeshSdf::for_queries(
            &m,
            SignOptions {
                method: args.sign,
                ..SignOptions::default()
            },
            spec.num_samples(),
        );
        let prepare = tp.elapsed().as_secs_f64();
        progress.phase("baking distances (slabs), then signs");
        let (g, s) = bake_mesh(&sdf, &spec, Some(&progress.callback()));
        (g, s, prepare)
    })?;
    let seconds = t0.elapsed().as_secs_f64();
    progress.phase("writing the grid");

    let (min, max) = stats.value_range;
    // Distances beyond the f32 range are legitimately infinite (meshes ~1e19 away); NaN would
    // be a bug, and is caught before anything is written.
    if stats.nan_samples > 0 {
        bail!("the bake produced NaN values (a bug, please report it)");
    }
    let meta = grid_meta(&args, &m);
    let grid = AnyGrid::Dense(grid);
    let bytes = write_grid(&args.output, &grid, &meta, format, value_type)?.bytes;
    progress.finish();
    let cells = spec.num_samples();
    let cps = cells as f64 / seconds.max(1e-12);
    if args.json {
        super::print_json(&json!({
            "dims": spec.dims.to_array(),
            "origin": spec.origin.to_array(),
            "voxel_size": spec.voxel_size,
            "seconds": seconds,
            "prepare_seconds": prepare,
            "distance_seconds": stats.distance_seconds,
            "sign_seconds": stats.sign_seconds,
            "cells": cells,
            "cells_per_second": cps,
            "bytes": bytes,
            "format": format.name(),
            "value_type": if args.f16 { "f16" } else { "f32" },
            "sign_method": args.sign.name(),
            "sign_path": stats.sign.path,
            "winding_evaluations": stats.sign.winding_evaluations,
            "min": min,
            "max": max,
            "inside_cells": stats.inside_samples,
            "triangles": m.num_triangles(),
            "output": args.output.display().to_string(),
        }));
    } else {
        println!(
            "baked {} ({} triangles) into {}x{}x{} = {} samples, voxel {:.6}, in {:.3} s ({:.2} M samples/s)",
            args.mesh.display(),
            m.num_triangles(),
            spec.dims.x,
            spec.dims.y,
            spec.dims.z,
            cells,
            spec.voxel_size,
            seconds,
            cps / 1e6
        );
        println!(
            "  distances {:.3} s, signs {:.3} s ({:?}, {} winding evaluations), {} samples inside, range [{:.6}, {:.6}]",
            stats.distance_seconds,
            stats.sign_seconds,
            stats.sign.path,
            stats.sign.winding_evaluations,
            stats.inside_samples,
            min,
            max
        );
        println!(
            "  wrote {} ({}, {} bytes)",
            args.output.display(),
            format.name(),
            bytes
        );
    }
    Ok(Outcome::Ok)
}

/// What a grid file records about its bake.
fn grid_meta(args: &Args, m: &sdfbake::mesh::TriMesh) -> GridMeta {
    let source = args.mesh.file_name().map_or_else(
        || args.mesh.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut meta = GridMeta::new(source)
        .with_sign_method(args.sign.name())
        .with_param("pad_voxels", args.pad)
        .with_param("triangles", m.num_triangles())
        .with_param("sdfbake_version", env!("CARGO_PKG_VERSION"));
    if let Some(b) = args.band {
        meta = meta.with_param("band_voxels", b);
    }
    meta
}

fn run_sparse(
    args: &Args,
    m: &sdfbake::mesh::TriMesh,
    spec: &GridSpec,
    band: f32,
    format: OutFormat,
    progress: Progress,
) -> Result<Outcome> {
    let value_type = if args.f16 {
        ValueType::F16
    } else {
        ValueType::F32
    };
    let t0 = Instant::now();
    progress.phase("building the BVH and winding data");
    let (grid, stats, prepare) = with_threads(args.threads, || -> sdfbake::Result<_> {
        let tp = Instant::now();
        // The cut winding tree waits for a sign pass that needs it (an open mesh's band
        // corners); a closed mesh's band evaluates a handful exactly, and builds none.
        let sdf = MeshSdf::for_band(
            m,
            SignOptions {
                method: args.sign,
                ..SignOptions::default()
            },
            spec.num_samples(),
        );
        let prepare = tp.elapsed().as_secs_f64();
        progress.phase("baking the band (steps: activate, distances, signs, bricks)");
        let (g, s) = bake_mesh_sparse(&sdf, spec, band, Some(&progress.callback()))?;
        Ok((g, s, prepare))
    })??;
    let seconds = t0.elapsed().as_secs_f64();
    progress.phase("writing the grid");
    let (min, max) = stats.value_range;
    let memory_bytes = grid.bytes();
    let grid = AnyGrid::Sparse(grid);
    let written = write_grid(&args.output, &grid, &grid_meta(args, m), format, value_type)?;
    progress.finish();
    let bytes = written.bytes;
    let cells = spec.num_samples();
    let cps = cells as f64 / seconds.max(1e-12);
    if args.json {
        super::print_json(&json!({
            "dims": spec.dims.to_array(),
            "origin": spec.origin.to_array(),
            "voxel_size": spec.voxel_size,
            "band": band,
            "seconds": seconds,
            "prepare_seconds": prepare,
            "activate_seconds": stats.activate_seconds,
            "distance_seconds": stats.distance_seconds,
            "sign_seconds": stats.sign_seconds,
            "cells": cells,
            "cells_per_second": cps,
            "bricks": stats.dense_bricks,
            "empty_bricks": stats.empty_bricks,
            "band_cells": stats.band_cells,
            "bytes": bytes,
            "memory_bytes": memory_bytes,
            "dense_bytes": spec.dense_bytes(),
            "format": format.name(),
            "layout": written.layout,
            "densified": written.densified,
            "value_type": if args.f16 { "f16" } else { "f32" },
            "sign_method": args.sign.name(),
            "winding_evaluations": stats.winding_evaluations,
            "min": min,
            "max": max,
            "inside_cells": stats.inside_band_cells,
            "triangles": m.num_triangles(),
            "output": args.output.display().to_string(),
        }));
    } else {
        println!(
            "baked {} ({} triangles) into a {}-voxel band of {}x{}x{} samples, voxel {:.6}, in {:.3} s",
            args.mesh.display(),
            m.num_triangles(),
            band,
            spec.dims.x,
            spec.dims.y,
            spec.dims.z,
            spec.voxel_size,
            seconds
        );
        println!(
            "  {} dense bricks ({} band samples), {} empty bricks; {:.1} MiB in memory, {:.1}% of the dense grid",
            stats.dense_bricks,
            stats.band_cells,
            stats.empty_bricks,
            memory_bytes as f64 / (1u64 << 20) as f64,
            100.0 * memory_bytes as f64 / spec.dense_bytes() as f64
        );
        println!(
            "  activation {:.3} s, distances {:.3} s, signs {:.3} s ({} winding evaluations)",
            stats.activate_seconds,
            stats.distance_seconds,
            stats.sign_seconds,
            stats.winding_evaluations
        );
        let layout = match (written.layout, written.densified) {
            ("sparse", _) => "sparse bricks",
            (_, true) => "densified: the band's exact values, signed lower bounds elsewhere",
            _ => "dense",
        };
        println!(
            "  wrote {} ({}, {layout}, {} bytes)",
            args.output.display(),
            format.name(),
            bytes
        );
    }
    Ok(Outcome::Ok)
}
