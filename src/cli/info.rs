//! `sdfbake info MESH [--json]`: size, bounds and topology of a mesh.

use std::path::PathBuf;

use anyhow::Result;

use super::Outcome;
use super::common::{check_report_output, emit_report};
use sdfbake::mesh::{self, Topology};

/// The examples of `sdfbake info --help`.
const EXAMPLES: &str = "Examples:
  sdfbake info data/bunny.obj
  sdfbake info data/scene.gltf --json
  sdfbake info data/torus.obj -o torus-info.json";

#[derive(clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Mesh file (.obj, .gltf, .glb, .stl, .ply).
    mesh: PathBuf,
    /// Also write the JSON object to this file.
    #[arg(short = 'o', long = "output", alias = "out", value_name = "INFO.json")]
    output: Option<PathBuf>,
    /// Print one JSON object instead of the human summary.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<Outcome> {
    check_report_output(args.output.as_deref())?;
    let t0 = std::time::Instant::now();
    let (m, report) = mesh::load(&args.mesh)?;
    let load_seconds = t0.elapsed().as_secs_f64();
    let topo = Topology::compute(&m);
    let b = m.bounds();
    let volume = m.signed_volume();
    let file = args.mesh.display().to_string();
    let summary = sdfbake::mesh::topology::info_json(&m, &topo, Some(&file), &report, load_seconds);
    if emit_report(&summary, args.json, args.output.as_deref())? {
        println!("{}", args.mesh.display());
        println!(
            "  {} triangles, {} vertices ({} after exact weld), format {}",
            m.num_triangles(),
            m.num_vertices(),
            topo.welded_vertices,
            report.format
        );
        println!(
            "  bbox [{:.6}, {:.6}, {:.6}] .. [{:.6}, {:.6}, {:.6}]",
            b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
        );
        println!(
            "  watertight: {}   boundary / non-manifold / misoriented edges: {} / {} / {}",
            if topo.watertight { "yes" } else { "no" },
            topo.boundary_edges,
            topo.nonmanifold_edges,
            topo.misoriented_edges
        );
        println!(
            "  components: {}   zero-area triangles: {}   duplicates: {}   signed volume: {:.6e}{}",
            topo.components,
            topo.zero_area_triangles,
            topo.duplicate_triangles,
            volume,
            if volume < 0.0 && topo.watertight {
                " (inside-out)"
            } else {
                ""
            }
        );
        if let Some(g) = topo.genus {
            println!("  genus: {g}");
        }
        for n in &report.notes {
            println!("  note: {n}");
        }
        println!("  loaded in {:.3} s", load_seconds);
    }
    Ok(Outcome::Ok)
}
