//! `sdfbake mesh INPUT -o OUT.obj|.ply|.stl|.glb [--iso V] [--method tetra] [--res N]
//! [--band VOXELS] [--reference MESH|scene:NAME] [--samples N] [--threads N] [--json]`:
//! extracts the iso-surface of a grid (a mesh or `scene:NAME` is baked first at `--res`),
//! writes it, reports its topology and, when there is a source to compare with, its surface
//! error (Chamfer, Hausdorff, normal consistency).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use serde_json::json;

use super::Outcome;
use super::common::with_threads;
use sdfbake::bake::{bake_field, bake_mesh, bake_mesh_sparse};
use sdfbake::extract::{
    ComponentTopology, ExtractOptions, Extraction, Method, extract_dense, extract_sparse,
};
use sdfbake::grid::GridSpec;
use sdfbake::grid::io::native::AnyGrid;
use sdfbake::measure::Reference;
use sdfbake::measure::surface::{SurfaceReference, surface_error};
use sdfbake::mesh::Topology;
use sdfbake::mesh::export::{MeshFormat, save_as};

fn parse_method(s: &str) -> Result<Method, String> {
    Method::ALL
        .iter()
        .find(|(n, _)| *n == s)
        .map(|&(_, m)| m)
        .ok_or_else(|| {
            format!(
                "unknown method '{s}' (known: {})",
                Method::ALL.map(|(n, _)| n).join(", ")
            )
        })
}

/// The examples of `sdfbake mesh --help`.
const EXAMPLES: &str = "Examples:
  sdfbake mesh ../shared/meshes/stanford-bunny.obj -o bunny-closed.obj --res 128 --json  # a watertight scan
  sdfbake mesh bunny.sdfb -o bunny.ply --reference data/bunny.obj    # with its surface error
  sdfbake mesh arm.sdfb -o arm.glb --iso 0.002 --threads 2           # an offset surface
  sdfbake mesh scene:torus -o torus.stl --res 96";

#[derive(clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// A grid file (.sdfb dense or narrow band, .npy + sidecar, .exr), a mesh (.obj, .gltf,
    /// .glb; baked at --res) or scene:NAME (baked at --res).
    input: String,
    /// Output mesh: .obj, .ply (binary), .stl (binary) or .glb.
    #[arg(short = 'o', long = "output", alias = "out")]
    output: PathBuf,
    /// Iso value to extract (0: the zero set of a signed distance grid).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    iso: f32,
    /// Extraction method: tetra (marching tetrahedra on the Kuhn split; watertight, manifold).
    #[arg(long, default_value = "tetra", value_parser = parse_method)]
    method: Method,
    /// Samples along the longest axis when a mesh or scene is baked first.
    #[arg(long, default_value_t = 128)]
    res: u32,
    /// Bake a mesh input as a narrow band of this many voxels (at least 2) instead of densely;
    /// extraction then visits only the band.
    #[arg(long, value_name = "VOXELS")]
    band: Option<f32>,
    /// Measure the surface error against this (default: the mesh or scene INPUT itself; grid
    /// inputs have none unless given).
    #[arg(long, value_name = "MESH|scene:NAME")]
    reference: Option<String>,
    /// Samples on each surface for the surface error (0: do not measure).
    #[arg(long, default_value_t = 20_000)]
    samples: usize,
    /// Seed of the surface samples.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<Outcome> {
    let threads = args.threads;
    with_threads(threads, move || run_inner(args))?
}

fn run_inner(args: Args) -> Result<Outcome> {
    let start = Instant::now();
    if !args.iso.is_finite() {
        bail!(sdfbake::Error::InvalidArgument(format!(
            "--iso {} must be a finite number",
            args.iso
        )));
    }
    let format = MeshFormat::from_path(&args.output)?;
    sdfbake::grid::io::check_writable(&args.output)?;
    let opts = ExtractOptions {
        iso: args.iso,
        method: args.method,
    };
    let input = args.input.as_str();
    let mut reference: Option<Reference> = None;
    let bake_start = Instant::now();
    let (spec, kind, extract_run): (GridSpec, &str, Box<dyn FnOnce() -> Result<Extraction>>);
    let mut bake_seconds = 0.0;
    if input.strip_prefix("scene:").is_some() || super::input::is_mesh_path(input.as_ref()) {
        let (r, mesh_sdf) = super::eval::resolve_reference_with_mesh(input)?;
        let s = GridSpec::from_bounds_res(r.bounds, args.res, 2.0)?;
        super::common::check_grid_memory(
            &s,
            mesh_sdf.as_ref().map_or(0, |m| m.mesh().num_triangles()),
            &format!("baking {input} at --res {}", args.res),
            "use a smaller --res",
        )?;
        spec = s;
        match (mesh_sdf, args.band) {
            (Some(m), Some(band)) => {
                let (g, _) = bake_mesh_sparse(&m, &spec, band, None)?;
                bake_seconds = bake_start.elapsed().as_secs_f64();
                kind = "sparse";
                extract_run = Box::new(move || Ok(extract_sparse(&g, &opts)?));
            }
            (Some(m), None) => {
                let (g, _) = bake_mesh(&m, &spec, None);
                bake_seconds = bake_start.elapsed().as_secs_f64();
                kind = "dense";
                extract_run = Box::new(move || Ok(extract_dense(&g, &opts)));
            }
            (None, band) => {
                if band.is_some() {
                    bail!(sdfbake::Error::InvalidArgument(
                        "--band applies to mesh inputs only; a scene is baked densely".into()
                    ));
                }
                let g = bake_field(r.field(), &spec, None);
                bake_seconds = bake_start.elapsed().as_secs_f64();
                kind = "dense";
                extract_run = Box::new(move || Ok(extract_dense(&g, &opts)));
            }
        }
        reference = Some(r);
    } else {
        if args.band.is_some() {
            bail!(sdfbake::Error::InvalidArgument(
                "--band applies to mesh inputs; a grid file is extracted as it is stored".into()
            ));
        }
        let (g, _) = sdfbake::grid::io::load_any(input)?;
        match g {
            AnyGrid::Dense(g) => {
                spec = *g.spec();
                kind = "dense";
                extract_run = Box::new(move || Ok(extract_dense(&g, &opts)));
            }
            AnyGrid::Sparse(g) => {
                spec = *g.spec();
                kind = "sparse";
                extract_run = Box::new(move || Ok(extract_sparse(&g, &opts)?));
            }
        }
    }
    if let Some(r) = &args.reference {
        reference = Some(super::eval::resolve_reference_with_mesh(r)?.0);
    }
    let t = Instant::now();
    let e = extract_run()?;
    let extract_seconds = t.elapsed().as_secs_f64();
    if e.is_empty() {
        bail!(sdfbake::Error::InvalidArgument(format!(
            "{input}: no surface at iso value {} (every sample is on one side of it)",
            args.iso
        )));
    }
    let (cap_vertices, blocks_visited) = (e.cap_vertices, e.blocks_visited);
    let mesh = e.into_mesh()?;
    // Writing and the topology pass are independent: run them side by side.
    let (written, (topo, chi)) = rayon::join(
        || {
            let t = Instant::now();
            save_as(&mesh, &args.output, format).map(|()| t.elapsed().as_secs_f64())
        },
        || Topology::compute_with_components(&mesh),
    );
    let write_seconds = written?;
    let comps = ComponentTopology::from_euler(chi, topo.watertight);
    let err = match (&reference, args.samples) {
        (Some(r), n) if n > 0 => {
            let t = Instant::now();
            let s = surface_error(&mesh, &SurfaceReference::of(r), n, args.seed);
            Some((s, t.elapsed().as_secs_f64()))
        }
        _ => None,
    };
    if args.json {
        super::print_json(&json!({
            "input": input,
            "output": args.output.display().to_string(),
            "format": format.name(),
            "method": args.method.name(),
            "iso": args.iso,
            "grid": kind,
            "dims": spec.dims.to_array(),
            "voxel_size": spec.voxel_size,
            "triangles": mesh.num_triangles(),
            "vertices": mesh.num_vertices(),
            "cap_vertices": cap_vertices,
            "blocks_visited": blocks_visited,
            "watertight": topo.watertight,
            "boundary_edges": topo.boundary_edges,
            "nonmanifold_edges": topo.nonmanifold_edges,
            "misoriented_edges": topo.misoriented_edges,
            "zero_area_triangles": topo.zero_area_triangles,
            "degenerate_triangles": topo.degenerate_index_triangles,
            "components": comps.components,
            "euler_characteristics": comps.euler_characteristics,
            "genus": comps.genus,
            "bake_seconds": bake_seconds,
            "extract_seconds": extract_seconds,
            "write_seconds": write_seconds,
            "reference": reference.as_ref().map(|r| r.name.clone()),
            "surface_error": err.map(|(s, _)| s),
            "surface_error_seconds": err.map(|(_, t)| t),
            "seconds": start.elapsed().as_secs_f64(),
        }));
    } else {
        println!(
            "{input} ({kind} {}x{}x{}, h = {}) -> {} ({}): {} triangles, {} vertices in {:.3} s",
            spec.dims.x,
            spec.dims.y,
            spec.dims.z,
            spec.voxel_size,
            args.output.display(),
            format.name(),
            mesh.num_triangles(),
            mesh.num_vertices(),
            extract_seconds
        );
        println!(
            "  watertight: {}, non-manifold edges: {}, zero-area triangles: {}, components: {}, genus: {}",
            if topo.watertight { "yes" } else { "NO" },
            topo.nonmanifold_edges,
            topo.zero_area_triangles,
            comps.components,
            comps
                .genus
                .as_ref()
                .map_or("n/a".into(), |g| format!("{g:?}"))
        );
        if cap_vertices > 0 {
            println!(
                "  {} vertices close the surface where the grid box cuts it (not on the zero set)",
                cap_vertices
            );
        }
        if let (Some((s, _)), Some(r)) = (err, &reference) {
            println!(
                "  surface error to {}: Chamfer {:.3e} (to {:.3e}, from {:.3e}), Hausdorff {:.3e} (to {:.3e}, from {:.3e}), normal consistency {:.4}",
                r.name,
                s.chamfer,
                s.chamfer_to_reference,
                s.chamfer_from_reference,
                s.hausdorff,
                s.hausdorff_to_reference,
                s.hausdorff_from_reference,
                s.normal_consistency
            );
        }
    }
    Ok(Outcome::Ok)
}
