//! `sdfbake view INPUT -o view.html [--reference MESH|scene:NAME] [--res N]`: writes one
//! self-contained HTML page that sphere-traces, slices and (with a reference) paints the error
//! of a grid in the browser ([`sdfbake::view`]).

use std::path::PathBuf;

use anyhow::{Context, Result};
use serde_json::json;

use super::Outcome;
use super::input::{InputOptions, is_mesh_path, load_input};
use sdfbake::grid::DenseGrid;
use sdfbake::grid::io::native::AnyGrid;
use sdfbake::render::Field;
use sdfbake::view::{self, Page, Precision};

/// The examples of `sdfbake view --help`.
const EXAMPLES: &str = "Examples:
  sdfbake view data/bunny.obj -o bunny.html                      # baked at 128, opened in a browser
  sdfbake view bunny.sdfb -o bunny.html --reference data/bunny.obj  # error painted on the surface
  sdfbake view scene:torus -o torus.html --res 96 --threads 2
  sdfbake view arm.sdfb -o arm.html#view=slice&axis=z&pos=0.5     # (then open the page with a hash)";

#[derive(clap::Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// What `render` takes: a grid file (dense or narrow band), a mesh (baked at --res) or
    /// `scene:NAME` (baked at --res).
    input: String,
    /// The page to write (.html).
    #[arg(short = 'o', long = "output", alias = "out")]
    output: PathBuf,
    /// A mesh or `scene:NAME` to measure the grid against: the error view paints
    /// |grid - reference| on the surface (computed now, at samples within --error-band voxels).
    #[arg(long, value_name = "MESH|scene:NAME")]
    reference: Option<String>,
    /// Samples along the longest axis when a mesh or a scene is baked for the page.
    #[arg(long, default_value_t = 128)]
    res: u32,
    /// Embed f32 samples instead of f16 (twice the size; exact values in the readout).
    #[arg(long)]
    f32: bool,
    /// Samples within this many voxels of the surface get an error value.
    #[arg(long, default_value_t = 2.0, value_name = "VOXELS")]
    error_band: f32,
    /// Step limit of the page's marcher (`render`'s default).
    #[arg(long, default_value_t = 256)]
    max_steps: u32,
    /// Worker threads for the bake and the error values (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object with what was written.
    #[arg(long)]
    json: bool,
}

/// The grid the page shows and how it was obtained: grid files load as they are (a narrow-band
/// grid densified), meshes and scenes are baked at `res`. The field before baking decides the
/// view and the march settings, as in `render`.
fn grid_for(input: &str, res: u32) -> Result<(DenseGrid, Field, String)> {
    let is_file_grid = !input.starts_with("scene:") && !is_mesh_path(std::path::Path::new(input));
    if is_file_grid {
        let (grid, _meta) = sdfbake::grid::io::load_any(input)?;
        return Ok(match grid {
            AnyGrid::Dense(g) => {
                view::check_size(g.spec()).with_context(|| input.to_string())?;
                (g.clone(), Field::Grid(Box::new(g)), "dense grid".into())
            }
            AnyGrid::Sparse(g) => {
                // Densified: exact values in the band, the bricks' lower bounds elsewhere
                // (sphere tracing steps through those as the CPU does through the band).
                view::check_size(g.spec()).with_context(|| input.to_string())?;
                let dense = g.to_dense();
                let kind = format!(
                    "narrow-band grid ({} of {} bricks stored, band {} voxels), densified",
                    g.dense_bricks(),
                    g.dense_bricks() + g.empty_bricks(),
                    g.band()
                );
                (dense, Field::Grid(Box::new(g)), kind)
            }
        });
    }
    if is_mesh_path(std::path::Path::new(input)) {
        // The page's size limit before the bake, which at a large --res takes minutes (the
        // mesh is loaded twice; that costs little next to the bake).
        let (mesh, _) = sdfbake::mesh::load(input)?;
        let spec = sdfbake::grid::GridSpec::from_bounds_res(mesh.bounds(), res, 2.0)?;
        view::check_size(&spec).with_context(|| format!("{input} at --res {res}"))?;
    }
    let field = load_input(input, &InputOptions { res })?;
    match field {
        Field::Grid(g) => {
            let dense = g
                .as_dense()
                .cloned()
                .context("a mesh baked on the fly is a dense grid")?;
            let kind = format!("mesh baked at --res {res}");
            Ok((dense, Field::Grid(g), kind))
        }
        analytic => {
            let spec = analytic
                .bake_spec(res)?
                .context("an analytic field bakes to a new grid")?;
            view::check_size(&spec).with_context(|| format!("{input} at --res {res}"))?;
            super::common::check_grid_memory(
                &spec,
                0,
                &format!("baking {input} at --res {res}"),
                "use a smaller --res",
            )?;
            let sdf = analytic.sdf();
            let grid = sdfbake::bake::bake_field(sdf, &spec, None);
            Ok((
                grid,
                analytic,
                format!("analytic scene baked at --res {res}"),
            ))
        }
    }
}

pub fn run(args: Args) -> Result<Outcome> {
    let threads = args.threads;
    super::common::with_threads(threads, move || run_in_pool(args))?
}

fn run_in_pool(args: Args) -> Result<Outcome> {
    sdfbake::grid::io::check_writable(&args.output)?;
    if !(args.error_band > 0.0 && args.error_band.is_finite()) {
        anyhow::bail!(
            "--error-band {} must be a positive number of voxels",
            args.error_band
        );
    }
    if args.max_steps == 0 {
        anyhow::bail!("--max-steps must be at least 1");
    }
    // The reference first: a wrong name fails before the bake.
    let reference = args
        .reference
        .as_deref()
        .map(super::eval::resolve_reference)
        .transpose()?;
    let (grid, field, kind) = grid_for(&args.input, args.res)?;
    let view = field
        .default_view()
        .context("the input has no bounds to frame")?;
    let march = field.march_config(view.eye);
    let errors = reference
        .as_ref()
        .map(|r| view::error_samples(&grid, r.field(), args.error_band));
    let page = Page {
        grid: &grid,
        view,
        eps: march.eps,
        max_steps: args.max_steps,
        title: args.input.clone(),
        kind: kind.clone(),
        error: errors
            .as_deref()
            .zip(reference.as_ref().map(|r| r.name.clone())),
        precision: if args.f32 {
            Precision::F32
        } else {
            Precision::F16
        },
    };
    view::write(&args.output, &page)?;
    let bytes = std::fs::metadata(&args.output).map_or(0, |m| m.len());
    let d = grid.spec().dims;
    let error_max = errors
        .as_ref()
        .map(|e| e.iter().copied().fold(0.0f32, f32::max));
    if args.json {
        super::print_json(&json!({
            "input": args.input,
            "output": args.output.display().to_string(),
            "kind": kind,
            "dims": [d.x, d.y, d.z],
            "voxel_size": grid.spec().voxel_size,
            "precision": page.precision.name(),
            "bytes": bytes,
            "eps": march.eps,
            "max_steps": args.max_steps,
            "camera": {
                "eye": view.eye.to_array(),
                "target": view.target.to_array(),
                "up": view.up.to_array(),
                "fov_degrees": view.fov_degrees,
            },
            "reference": args.reference,
            "error_max": error_max,
        }));
    } else {
        println!(
            "wrote {} ({kind}, {}x{}x{} {} samples, {:.1} MB)",
            args.output.display(),
            d.x,
            d.y,
            d.z,
            page.precision.name(),
            bytes as f64 / 1e6
        );
        if let (Some(r), Some(e)) = (&args.reference, error_max) {
            println!("  error against {r}: up to {e:.3e} near the surface (view 4)");
        }
        println!("  open it in a browser; keys 1-5 switch views, F fits, X/Y/Z slice");
    }
    Ok(Outcome::Ok)
}
