//! `sdfbake sweep INPUT --res 16,32,64,128,256 -o DIR [--repeats N] [--json]`: bake INPUT at
//! each resolution (timing the median of several bakes), measure each grid against the
//! reference, and write `sweep.csv`, `sweep.md`, two PNG plots and `report.html` (with each
//! grid's render and viewer page) into DIR.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde_json::json;

use super::Outcome;
use super::common::{DEFAULT_PAD, measured_scenes, with_threads};
use super::progress::Progress;
use sdfbake::bake::{bake_field, bake_mesh};
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::march::Method;
use sdfbake::measure::sweep::RenderStats;
use sdfbake::measure::sweep::{self as sw, Baked, SweepConfig};
use sdfbake::measure::{ReferenceKind, plot};
use sdfbake::render::Field;
use sdfbake::sdf::scenes::{self, SceneView};

/// The examples of `sdfbake sweep --help`.
const EXAMPLES: &str = "Examples:
  sdfbake sweep scene:torus --res 16,32,64,128 -o sweeps/torus
  sdfbake sweep data/icosphere.obj --analytic scene:sphere --res 16,32,64 -o sweeps/ico
  sdfbake sweep data/bunny.obj --res 32,64 --repeats 5 --threads 2 -o sweeps/bunny --json";

fn input_help() -> String {
    format!(
        "A mesh file (.obj, .gltf, .glb, .stl, .ply; reference = exact mesh distance) or a scene ({}; reference = the analytic field)",
        measured_scenes()
    )
}

#[derive(clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    #[arg(help = input_help())]
    input: String,
    /// Resolutions: samples along the longest axis of each grid, comma-separated (the same
    /// voxel size as `bake --res` with the same --pad).
    #[arg(long, value_delimiter = ',', default_value = "16,32,64,128,256")]
    res: Vec<u32>,
    /// Output directory (created if missing).
    #[arg(short = 'o', long = "output", alias = "out", value_name = "DIR")]
    output: PathBuf,
    /// Points per sample set.
    #[arg(long, default_value_t = 20_000)]
    samples: usize,
    /// Half-width of the band the near-surface error is measured in, in voxels of each grid
    /// (a measuring band; not bake's storage --band).
    #[arg(
        long = "near-band",
        alias = "band",
        default_value_t = 2.0,
        value_name = "VOXELS"
    )]
    near_band: f32,
    /// Padding around the input's box, in voxels of each grid.
    #[arg(long, default_value_t = DEFAULT_PAD, value_name = "VOXELS")]
    pad: f32,
    /// Bakes per resolution at least; the reported bake time is their median, with min and max
    /// (bakes under a quarter second repeat more, up to 25).
    #[arg(long, default_value_t = 3, value_name = "N")]
    repeats: u32,
    /// Worker threads for the bakes, measurements and renders (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of the sample sets.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// For a mesh of an analytic shape: that shape (scene:NAME), to split the error into
    /// tessellation and grid parts.
    #[arg(long, value_name = "scene:NAME")]
    analytic: Option<String>,
    /// Print the rows and `convergence_order` as one JSON object instead of the human summary
    /// (and no progress).
    #[arg(long)]
    json: bool,
}

/// Today's date (UTC) as `YYYY-MM-DD`, from the system clock (Hinnant's `civil_from_days`).
fn today_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let z = secs.div_euclid(86_400) + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

pub fn run(args: Args) -> Result<Outcome> {
    let cfg = SweepConfig {
        resolutions: args.res.clone(),
        samples: args.samples,
        band_voxels: args.near_band,
        seed: args.seed,
        gradient: true,
        repeats: args.repeats,
        ..SweepConfig::default()
    };
    if !(args.pad >= 0.0 && args.pad.is_finite()) {
        bail!("--pad {} must be a non-negative number of voxels", args.pad);
    }
    // The real minimum first: the library's generic range check would say "2".
    let min_res = GridSpec::min_res(args.pad);
    if let Some(r) = args.res.iter().find(|&&r| r < min_res) {
        bail!(sdfbake::Error::InvalidArgument(format!(
            "--res: resolution {r} is too small: with a padding of {} voxels per side (--pad) the smallest resolution is {min_res}",
            args.pad
        )));
    }
    cfg.validate()?;
    // The outputs first: a folder that cannot be made or written fails before any loading.
    std::fs::create_dir_all(&args.output).with_context(|| {
        format!(
            "{}: cannot create the output directory",
            args.output.display()
        )
    })?;
    let csv_path = args.output.join("sweep.csv");
    let md_path = args.output.join("sweep.md");
    let res_png = args.output.join("error_vs_resolution.png");
    let time_png = args.output.join("error_vs_bake_time.png");
    for p in [&csv_path, &md_path, &res_png, &time_png] {
        sdfbake::grid::io::check_writable(p)?;
    }
    super::eval::check_sample_memory(args.samples)?;
    let (reference, mesh_sdf) = super::eval::resolve_reference_with_mesh(&args.input)?;
    let analytic = match &args.analytic {
        Some(a) if a.starts_with("scene:") => Some(super::eval::resolve_reference(a)?),
        Some(a) => bail!("--analytic {a}: expected scene:NAME"),
        None => None,
    };
    if analytic.is_some() && reference.kind != ReferenceKind::Mesh {
        bail!("--analytic only applies to a mesh INPUT (the tessellation of that shape)");
    }
    // Every grid of the sweep is checked before the first is baked: a sweep that would fail
    // at its last resolution fails at once.
    let triangles = mesh_sdf.as_ref().map_or(0, |m| m.mesh().num_triangles());
    for &res in &args.res {
        let spec = GridSpec::from_bounds_res(reference.bounds, res, args.pad)?;
        super::common::check_grid_memory(
            &spec,
            triangles,
            &format!("the sweep's grid at --res {res}"),
            "leave out the largest resolutions",
        )?;
    }

    // A mesh INPUT is baked by the real dense mesh bake (exact distances, region signs) on the
    // very field the reference uses; an analytic INPUT is sampled straight from the field.
    let bounds = reference.bounds;
    let field = reference.field();
    let mesh_sdf = mesh_sdf.clone();
    let pad = args.pad;
    let progress = Progress::new(!args.json, "sweep");
    let n_res = args.res.len();
    let mut row = 0usize;
    let mut last_res = None;
    let view = view_for(&args.input, bounds);
    let (out_dir, input) = (args.output.clone(), args.input.clone());
    let mut report_grids = Vec::new();
    let mut bake = |res: u32| -> sdfbake::Result<Baked> {
        if last_res != Some(res) {
            row += 1;
            last_res = Some(res);
        }
        let spec = GridSpec::from_bounds_res(bounds, res, pad)?;
        progress.phase(&format!(
            "res {res} ({row} of {n_res}): baking {}x{}x{}",
            spec.dims.x, spec.dims.y, spec.dims.z
        ));
        let t0 = Instant::now();
        let grid = match &mesh_sdf {
            Some(m) => bake_mesh(m, &spec, Some(&progress.callback())).0,
            None => bake_field(field, &spec, Some(&progress.callback())),
        };
        let seconds = t0.elapsed().as_secs_f64();
        progress.phase(&format!(
            "res {res} ({row} of {n_res}): measuring and rendering"
        ));
        // For report.html: this grid's render and viewer page, once per resolution (the
        // repeats that time the bake make the same grid again), while the grid is at hand.
        if report_grids.len() < row {
            report_grids.push(super::sweep_report::grid_extras(
                &out_dir, &input, res, &grid, view, field,
            )?);
        }
        Ok(Baked {
            bytes: spec.dense_bytes(),
            grid,
            seconds,
        })
    };
    let render = |g: &DenseGrid| render_grid(g, view);
    let sweep = with_threads(args.threads, || {
        sw::sweep(
            &cfg,
            &reference,
            analytic.as_ref(),
            &mut bake,
            Some(&render),
            None,
        )
    })??;
    progress.finish();

    let bake_note = match reference.kind {
        ReferenceKind::Analytic => "the analytic field sampled at every grid sample",
        ReferenceKind::Mesh => "the dense mesh bake (exact distances, fast-winding region signs)",
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let note = format!(
        "Bake: {bake_note}, padding {pad} voxels; bake time = median of at least {} bakes per resolution. Measured {} on {} {} with {cores} threads available (sdfbake {}). Render: {RENDER_SIZE}x{RENDER_SIZE} sphere-traced primary rays of each grid (step d/sqrt 3), hits measured against the reference.",
        cfg.repeats,
        today_utc(),
        std::env::consts::OS,
        std::env::consts::ARCH,
        env!("CARGO_PKG_VERSION")
    );
    sw::write_text(&csv_path, &sw::csv(&sweep))?;
    sw::write_text(
        &md_path,
        &format!(
            "{}\n![error vs resolution](error_vs_resolution.png)\n\n![error vs bake time](error_vs_bake_time.png)\n",
            sw::markdown(&sweep, &note)
        ),
    )?;
    plot::error_vs_resolution(&sweep, &res_png)?;
    plot::error_vs_bake_time(&sweep, &time_png)?;
    let report_path = super::sweep_report::write(
        &args.output,
        &sweep,
        &note,
        &[
            ("error vs resolution", &res_png),
            ("error vs bake time", &time_png),
        ],
        &report_grids,
    )?;

    let files: Vec<String> = [&csv_path, &md_path, &res_png, &time_png, &report_path]
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    if args.json {
        super::print_json(&json!({
            "input": args.input,
            "reference_kind": sweep.reference_kind,
            "analytic": sweep.analytic,
            "config": sweep.config,
            "pad_voxels": pad,
            "repeats": cfg.repeats,
            "rows": sweep.rows,
            "convergence_order": sweep.convergence_order(),
            "hausdorff_convergence_order": sweep.hausdorff_convergence_order(),
            "orders": sweep.orders,
            "files": files,
        }));
    } else {
        println!("{} against {}", args.input, sweep.reference);
        println!(
            "  {:>5} {:>9} {:>9} {:>19} {:>10} {:>10} {:>10}",
            "res", "h", "bake s", "(min-max, bakes)", "near max", "near RMS", "surf RMS"
        );
        for r in &sweep.rows {
            println!(
                "  {:>5} {:>9.5} {:>9.4} {:>19} {:>10.3e} {:>10.3e} {:>10.3e}",
                r.res,
                r.voxel_size,
                r.bake_seconds,
                format!(
                    "({:.4}-{:.4}, {})",
                    r.bake_seconds_min, r.bake_seconds_max, r.bake_repeats
                ),
                r.near.max,
                r.near.rms,
                r.surface.rms
            );
        }
        println!(
            "  bake s: median of each resolution's bakes (a grid's error does not change between repeats)"
        );
        match sweep.convergence_order() {
            Some(o) => println!("  convergence order (near-surface RMS): {o:.2}"),
            None => println!("  convergence order: needs two resolutions with non-zero error"),
        }
        if let Some(o) = sweep.hausdorff_convergence_order() {
            println!("  Hausdorff convergence order (extracted surface): {o:.2}");
        }
        if let Some(v) = sw::feature_verdict(&sweep) {
            println!("  {v}");
        }
        for f in &files {
            println!("  wrote {f}");
        }
    }
    Ok(Outcome::Ok)
}

/// Side of the square image each grid is rendered at.
const RENDER_SIZE: u32 = 256;

/// The camera for the sweep's renders: the scene's own view for `scene:NAME`, else a view that
/// frames the input's box.
fn view_for(input: &str, bounds: sdfbake::Aabb) -> SceneView {
    input
        .strip_prefix("scene:")
        .and_then(scenes::scene)
        .map_or_else(|| sdfbake::render::field::framing_view(bounds), |s| s.view)
}

/// Sphere-traces `grid` (primary rays only) and reports time, steps, hit points and normals.
fn render_grid(grid: &DenseGrid, view: SceneView) -> RenderStats {
    let field = Field::Grid(Box::new(grid.clone()));
    let t0 = Instant::now();
    let (frame, camera) = sdfbake::render::render_view(
        &field,
        view,
        RENDER_SIZE,
        RENDER_SIZE,
        Method::Sphere,
        false,
    )
    .expect("a view built from a finite box is a valid camera, and sphere tracing takes any field");
    let seconds = t0.elapsed().as_secs_f64();
    let (mut hits, mut normals) = (Vec::new(), Vec::new());
    for (k, t) in frame.traces.iter().enumerate() {
        if t.is_hit() {
            let (i, j) = ((k as u32) % RENDER_SIZE, (k as u32) / RENDER_SIZE);
            hits.push(camera.pixel_ray(i, j, RENDER_SIZE, RENDER_SIZE).at(t.t));
            normals.push(frame.normals[k]);
        }
    }
    RenderStats {
        seconds,
        rays: frame.traces.len(),
        mean_steps: frame.stats.mean_steps(),
        hits,
        normals,
    }
}
