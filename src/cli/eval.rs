//! `sdfbake eval GRID --reference MESH|scene:NAME [--max-error E] [--json]`: error metrics of
//! one grid against a reference; exit 1 when the near-surface max error exceeds `E`.

use std::path::PathBuf;

use std::sync::Arc;

use anyhow::{Context, Result, bail};
use serde_json::json;

use super::Outcome;
use sdfbake::Aabb;
use sdfbake::extract::{ExtractOptions, extract_dense, extract_sparse};
use sdfbake::grid::io::native::AnyGrid;
use sdfbake::march::MarchGrid;
use sdfbake::measure::reference::{self, Reference};
use sdfbake::measure::surface::{SurfaceReference, surface_error};
use sdfbake::measure::sweep::SurfaceRow;
use sdfbake::measure::{CompareOptions, ErrorStats, SampleSet, compare};
use sdfbake::query::{MeshSdf, SignMethod};

#[derive(clap::Args)]
pub struct Args {
    /// Grid file (.sdfb, .npy with its .npy.json sidecar, or .exr).
    grid: PathBuf,
    /// What the grid should be: a mesh file (.obj, .gltf, .glb; exact mesh distance) or
    /// scene:NAME (sphere, torus, box; analytic).
    #[arg(long, value_name = "MESH|scene:NAME")]
    reference: String,
    /// Exit with code 1 when the near-surface max error exceeds E (world units).
    #[arg(long, value_name = "E")]
    max_error: Option<f64>,
    /// Points per sample set.
    #[arg(long, default_value_t = 20_000)]
    samples: usize,
    /// Near-surface band half-width, in voxels of the grid.
    #[arg(long, default_value_t = 2.0, value_name = "VOXELS")]
    band: f32,
    /// Seed of the sample sets.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object instead of the human summary.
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

/// The three sets of one evaluation.
struct Evaluation {
    near: ErrorStats,
    uniform: ErrorStats,
    surface: ErrorStats,
    band: f32,
}

fn evaluate(grid: &dyn MarchGrid, r: &Reference, args: &Args) -> Result<Evaluation> {
    let sb = grid.spec().sample_bounds();
    let b = Aabb::new(r.bounds.min.max(sb.min), r.bounds.max.min(sb.max));
    if b.is_empty() {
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
    if !(args.band > 0.0 && args.band.is_finite()) || args.samples == 0 {
        bail!("--band must be a positive number of voxels and --samples at least 1");
    }
    let h = grid.spec().voxel_size;
    let band = args.band * h;
    let rf = r.field();
    let nb = b.padded(band);
    let near_box = Aabb::new(nb.min.max(sb.min), nb.max.min(sb.max));
    let near = SampleSet::near_surface(rf, near_box, band, args.samples, args.seed + 2);
    if near.points.is_empty() {
        bail!(
            "{}: no point within {} voxels of the surface of {} lies in the grid; is it the grid of that shape?",
            args.grid.display(),
            args.band,
            r.name
        );
    }
    let diag = b.diagonal();
    let uniform = SampleSet::uniform(b, args.samples, args.seed);
    let surface =
        SampleSet::on_surface(rf, b, 0.01 * diag, args.samples, args.seed + 1, 1e-6 * diag);
    let plain = CompareOptions::default();
    Ok(Evaluation {
        near: compare(
            grid,
            rf,
            &near.points,
            &CompareOptions {
                gradient_step: Some(0.1 * h),
            },
        ),
        uniform: compare(grid, rf, &uniform.points, &plain),
        surface: compare(grid, rf, &surface.points, &plain),
        band,
    })
}

pub fn run(args: Args) -> Result<Outcome> {
    if let Some(e) = args.max_error
        && !(e >= 0.0 && e.is_finite())
    {
        bail!("--max-error {e} must be a non-negative number");
    }
    check_sample_memory(args.samples)?;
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
    let r = resolve_reference(&args.reference)?;
    let ev = evaluate(grid.as_ref(), &r, &args)?;
    let surface_mesh = extracted
        .and_then(|e| e.to_mesh().ok())
        .map(|m| SurfaceRow {
            triangles: m.num_triangles(),
            extract_seconds,
            error: surface_error(&m, &SurfaceReference::of(&r), args.samples, args.seed + 3),
        });
    let exceeded = args.max_error.is_some_and(|e| ev.near.max > e);
    let spec = grid.spec();
    if args.json {
        super::print_json(&json!({
            "grid": args.grid.display().to_string(),
            "source": meta.source,
            "reference": r.name,
            "reference_kind": r.kind,
            "dims": spec.dims.to_array(),
            "voxel_size": spec.voxel_size,
            "band": ev.band,
            "band_voxels": args.band,
            "seed": args.seed,
            "near": ev.near,
            "uniform": ev.uniform,
            "surface": ev.surface,
            // Without the extraction time, so the JSON is the same for any thread count.
            "surface_mesh": surface_mesh.map(|m| json!({"triangles": m.triangles, "error": m.error})),
            "max_error": args.max_error,
            "checked": "near.max",
            "exceeded": exceeded,
        }));
    } else {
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
                format!("near surface (|ref| < {} vox)", args.band),
                &ev.near,
            ),
            ("uniform in box".to_string(), &ev.uniform),
            ("on surface".to_string(), &ev.surface),
        ] {
            println!(
                "  {:<34} {:>7} {:>10.3e} {:>10.3e} {:>10.3e} {:>11}",
                name, s.count, s.max, s.mean, s.rms, s.wrong_sign
            );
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
                 the grid: parts thinner than about a voxel (h = {}) are lost",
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
