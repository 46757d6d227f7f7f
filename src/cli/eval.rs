//! `sdfbake eval GRID --reference MESH|scene:NAME [--max-error E] [-o REPORT.json] [--json]`:
//! error metrics of one grid against a reference (the computation `demo` and `sweep` share);
//! exit 1 when the near-surface max error exceeds `E`.

use std::path::PathBuf;

use std::sync::Arc;

use anyhow::{Context, Result, bail};
use serde_json::json;

use super::Outcome;
use super::common::{check_report_output, emit_report, measured_scenes, with_threads};
use super::progress::Progress;
use sdfbake::extract::{ExtractOptions, extract_dense, extract_sparse};
use sdfbake::grid::io::native::AnyGrid;
use sdfbake::march::MarchGrid;
use sdfbake::measure::reference::{self, Reference};
use sdfbake::measure::surface::{SurfaceReference, surface_error};
use sdfbake::measure::sweep::SurfaceRow;
use sdfbake::measure::{ErrorConfig, GridError, SignFlips, grid_error, measure_box};
use sdfbake::query::{MeshSdf, SignMethod};

/// The examples of `sdfbake eval --help`.
const EXAMPLES: &str = "Examples:
  sdfbake eval out/demo/bunny.sdfb --reference data/bunny.obj
  sdfbake eval torus.sdfb --reference scene:torus --max-error 1e-3 -o report.json
  sdfbake eval box.sdfb --reference scene:box --near-band 1 --samples 100000 --threads 2 --json";

fn reference_help() -> String {
    format!(
        "What the grid should be: a mesh file (.obj, .gltf, .glb, .stl, .ply; exact mesh distance) or a scene ({}; analytic)",
        measured_scenes()
    )
}

#[derive(clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Grid file (.sdfb, .npy with its .npy.json sidecar, or .exr).
    grid: PathBuf,
    #[arg(long, value_name = "MESH|scene:NAME", help = reference_help())]
    reference: String,
    /// Exit with code 1 when the near-surface max error exceeds E (world units).
    #[arg(long, value_name = "E")]
    max_error: Option<f64>,
    /// Points per sample set.
    #[arg(long, default_value_t = 20_000)]
    samples: usize,
    /// Half-width of the band the near-surface error is measured in, in voxels of the grid
    /// (a measuring band; not bake's storage --band).
    #[arg(
        long = "near-band",
        alias = "band",
        default_value_t = 2.0,
        value_name = "VOXELS"
    )]
    near_band: f32,
    /// Seed of the sample sets.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write the JSON object to this file.
    #[arg(
        short = 'o',
        long = "output",
        alias = "out",
        value_name = "REPORT.json"
    )]
    output: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of the human summary (and no progress).
    #[arg(long)]
    json: bool,
}

/// Turns `scene:NAME` or a mesh path into a reference field.
pub(super) fn resolve_reference(input: &str) -> Result<Reference> {
    Ok(resolve_reference_with_mesh(input)?.0)
}

/// Like [`resolve_reference`], also handing back the prepared mesh field of a mesh input (the
/// sweep bakes the same field it measures against).
pub(super) fn resolve_reference_with_mesh(
    input: &str,
) -> Result<(Reference, Option<Arc<MeshSdf>>)> {
    if let Some(name) = input.strip_prefix("scene:") {
        let r = reference::scene(name).with_context(|| {
            let why = if sdfbake::sdf::scenes::scene(name).is_some() {
                format!("scene '{name}' is unbounded, so there is no box to sample it in")
            } else {
                format!("unknown scene '{name}'")
            };
            format!(
                "{why}; scenes that can be measured: {}",
                reference::scene_names()
                    .iter()
                    .map(|n| format!("scene:{n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
        return Ok((r, None));
    }
    let (mesh, _) = sdfbake::mesh::load(input)?;
    let sdf = Arc::new(MeshSdf::new(&mesh, SignMethod::FastWinding));
    Ok((Reference::mesh_sdf(input, sdf.clone()), Some(sdf)))
}

/// Refuses a `--samples` count whose three sample sets (points, values, gradients and the
/// on-surface projection, about 128 bytes per point and set) would not fit in memory.
pub(super) fn check_sample_memory(samples: usize) -> Result<()> {
    super::common::check_memory(
        (samples as u64).saturating_mul(3 * 128),
        None,
        &format!("--samples {samples} (three sample sets)"),
        "use fewer --samples",
    )
}

/// The shared error computation ([`grid_error`]) of `grid` against `r`, after the checks that
/// make its figures meaningful (an overlapping box, a near set that is not empty).
fn evaluate(
    grid: &dyn MarchGrid,
    r: &Reference,
    args: &Args,
    progress: &Progress,
) -> Result<GridError> {
    let spec = grid.spec();
    let b = measure_box(r, spec);
    if b.is_empty() {
        let sb = spec.sample_bounds();
        bail!(
            "{}: the grid's box does not overlap the reference {} (grid {:?}..{:?}, reference {:?}..{:?})",
            args.grid.display(),
            r.name,
            sb.min,
            sb.max,
            r.bounds.min,
            r.bounds.max
        );
    }
    if !(args.near_band > 0.0 && args.near_band.is_finite()) || args.samples == 0 {
        bail!("--near-band must be a positive number of voxels and --samples at least 1");
    }
    let cfg = ErrorConfig {
        samples: args.samples,
        band_voxels: args.near_band,
        seed: args.seed,
        gradient: true,
    };
    progress.phase("measuring (sample sets, then comparisons)");
    let ev = grid_error(grid, spec, r, &cfg, Some(&progress.callback()));
    if ev.near.count == 0 {
        bail!(
            "{}: no point within {} voxels of the surface of {} lies in the grid; is it the grid of that shape?",
            args.grid.display(),
            args.near_band,
            r.name
        );
    }
    Ok(ev)
}

/// The one-line reading of a set's wrong signs, when it has any: flips within a voxel of the
/// surface are what trilinear interpolation does; flips beyond are wrong sample signs.
pub(super) fn sign_note(set: &str, wrong: usize, count: usize, flips: SignFlips) -> Option<String> {
    if wrong == 0 {
        return None;
    }
    Some(if flips.beyond_voxel == 0 {
        format!(
            "{set}: {wrong} wrong signs (of {count}), all within a voxel of the surface: trilinear interpolation moves the zero crossing inside a cell, so points that close flip (expected; fewer at finer resolution)"
        )
    } else {
        format!(
            "{set}: {} of {count} points farther than a voxel from the surface have the wrong sign (a wrong sample sign; {} more flip within a voxel, as trilinear interpolation does)",
            flips.beyond_voxel, flips.within_voxel
        )
    })
}

pub fn run(args: Args) -> Result<Outcome> {
    if let Some(e) = args.max_error
        && !(e >= 0.0 && e.is_finite())
    {
        bail!("--max-error {e} must be a non-negative number");
    }
    check_sample_memory(args.samples)?;
    check_report_output(args.output.as_deref())?;
    // A narrow-band grid is measured as itself (exact in the band, its bounds elsewhere), not
    // expanded to a dense one.
    let (grid, meta) = sdfbake::grid::io::load_any(&args.grid)?;
    // The zero set back out of the grid, for the surface error (Chamfer, Hausdorff, normals).
    let t = std::time::Instant::now();
    let extracted = match &grid {
        AnyGrid::Dense(g) => Some(extract_dense(g, &ExtractOptions::default())),
        AnyGrid::Sparse(g) => extract_sparse(g, &ExtractOptions::default()).ok(),
    };
    let extract_seconds = t.elapsed().as_secs_f64();
    let grid: Box<dyn MarchGrid> = match grid {
        AnyGrid::Dense(g) => Box::new(g),
        AnyGrid::Sparse(g) => Box::new(g),
    };
    let progress = Progress::new(!args.json, "preparing the reference");
    let (r, ev, surface_mesh) = with_threads(args.threads, || -> Result<_> {
        let r = resolve_reference(&args.reference)?;
        let ev = evaluate(grid.as_ref(), &r, &args, &progress)?;
        let surface_mesh = extracted
            .and_then(|e| e.to_mesh().ok())
            .map(|m| SurfaceRow {
                triangles: m.num_triangles(),
                extract_seconds,
                error: surface_error(&m, &SurfaceReference::of(&r), args.samples, args.seed + 3),
            });
        Ok((r, ev, surface_mesh))
    })??;
    progress.finish();
    let exceeded = args.max_error.is_some_and(|e| ev.near.max > e);
    let spec = grid.spec();
    let report = json!({
            "grid": args.grid.display().to_string(),
            "source": meta.source,
            "reference": r.name,
            "reference_kind": r.kind,
            "dims": spec.dims.to_array(),
            "voxel_size": spec.voxel_size,
            "band": ev.band,
            "band_voxels": args.near_band,
            "seed": args.seed,
            "near": ev.near,
            "uniform": ev.uniform,
            "surface": ev.surface,
            // Without the extraction time, so the JSON is the same for any thread count.
            "surface_mesh": surface_mesh.map(|m| json!({"triangles": m.triangles, "error": m.error})),
            "max_error": args.max_error,
            "checked": "near.max",
            "exceeded": exceeded,
            "near_sign_flips": ev.near_flips,
            "uniform_sign_flips": ev.uniform_flips,
    });
    if emit_report(&report, args.json, args.output.as_deref())? {
        println!(
            "{} ({}x{}x{}, h = {}) against {}",
            args.grid.display(),
            spec.dims.x,
            spec.dims.y,
            spec.dims.z,
            spec.voxel_size,
            r.name
        );
        println!(
            "  {:<34} {:>7} {:>10} {:>10} {:>10} {:>11}",
            "set", "points", "max", "mean", "RMS", "wrong sign"
        );
        for (name, s) in [
            (
                format!("near surface (|ref| < {} vox)", args.near_band),
                &ev.near,
            ),
            ("uniform in box".to_string(), &ev.uniform),
            ("on surface".to_string(), &ev.surface),
        ] {
            // On the zero set the reference has no sign to disagree with.
            let wrong = if s.signs {
                s.wrong_sign.to_string()
            } else {
                "n/a".to_string()
            };
            println!(
                "  {:<34} {:>7} {:>10.3e} {:>10.3e} {:>10.3e} {:>11}",
                name, s.count, s.max, s.mean, s.rms, wrong
            );
        }
        for (set, s, f) in [
            ("near surface", &ev.near, ev.near_flips),
            ("uniform", &ev.uniform, ev.uniform_flips),
        ] {
            if let Some(n) = sign_note(set, s.wrong_sign, s.count, f) {
                println!("  note: {n}");
            }
        }
        match &surface_mesh {
            Some(m) => println!(
                "  extracted surface ({} triangles): Chamfer {:.3e} (to {:.3e}, from {:.3e}), Hausdorff {:.3e} (to {:.3e}, from {:.3e}), normal consistency {:.4}",
                m.triangles,
                m.error.chamfer,
                m.error.chamfer_to_reference,
                m.error.chamfer_from_reference,
                m.error.hausdorff,
                m.error.hausdorff_to_reference,
                m.error.hausdorff_from_reference,
                m.error.normal_consistency
            ),
            None => println!("  extracted surface: none (the grid has no zero crossing)"),
        }
        if ev.near.lost_inside > 0 {
            println!(
                "  note: {} of the {} near-surface points inside the reference are outside in \
                 the grid: trilinear flips at the surface, or parts thinner than about a voxel \
                 (h = {}) that the grid loses (a large share means the latter)",
                ev.near.lost_inside, ev.near.reference_inside, spec.voxel_size
            );
        }
        if let Some(g) = ev.near.gradient {
            println!(
                "  |grad| - 1 near the surface: mean {:.3e}, RMS {:.3e}, max {:.3e}",
                g.mean, g.rms, g.max_abs
            );
        }
        if let Some(e) = args.max_error {
            println!(
                "  near-surface max error {:.3e} {} --max-error {e}",
                ev.near.max,
                if exceeded { "EXCEEDS" } else { "within" }
            );
        }
    }
    Ok(if exceeded {
        Outcome::ThresholdExceeded
    } else {
        Outcome::Ok
    })
}
