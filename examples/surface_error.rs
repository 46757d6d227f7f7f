//! Surface error of any mesh file against a reference (a mesh or `scene:NAME`): Chamfer,
//! Hausdorff and normal consistency as one JSON line, for comparing other extractors' output
//! (`benches/peers/extract_same_run.py`) with the same measure `sdfbake mesh` reports.
//!
//! `cargo run --release --example surface_error -- MESH.obj REFERENCE [SAMPLES] [SEED]`

use sdfbake::measure::reference;
use sdfbake::measure::surface::{SurfaceReference, surface_error};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        return Err("usage: surface_error MESH REFERENCE(mesh|scene:NAME) [SAMPLES] [SEED]".into());
    }
    let samples: usize = args.get(2).map_or(Ok(20_000), |s| s.parse())?;
    let seed: u64 = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let (mesh, _) = sdfbake::mesh::load(&args[0])?;
    let r = match args[1].strip_prefix("scene:") {
        Some(name) => reference::scene(name).ok_or("unknown or unbounded scene")?,
        None => sdfbake::measure::Reference::mesh(&args[1], &sdfbake::mesh::load(&args[1])?.0),
    };
    let e = surface_error(&mesh, &SurfaceReference::of(&r), samples, seed);
    println!(
        "{}",
        serde_json::json!({"mesh": args[0], "reference": r.name, "triangles": mesh.num_triangles(), "surface_error": e})
    );
    Ok(())
}
