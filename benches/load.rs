//! Mesh loading speed: `cargo bench --bench load`.
//!
//! Loads corpus meshes from `../shared/meshes` (skipped with a message when absent) several
//! times and prints one line per file, `load/<file>/<triangles>`, with the median wall time and
//! triangles per second. For OBJ files it also times tobj's parse alone (same options as the
//! loader) to show how much of the load is tobj, and for every file the exact-weld topology
//! (`Topology::compute`), which `sdfbake info` runs after loading.

use std::path::Path;
use std::time::{Duration, Instant};

use sdfbake::mesh::{self, Topology};

const FILES: &[(&str, usize)] = &[
    ("igea.obj", 5),
    ("armadillo.obj", 7),
    ("2CylinderEngine.glb", 9),
    ("mode5.gltf", 9),
    ("CesiumMilkTruck.glb", 15),
];

fn median(mut t: Vec<Duration>) -> Duration {
    t.sort();
    t[t.len() / 2]
}

fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> Duration {
    // One untimed run warms the page cache and the allocator.
    std::hint::black_box(f());
    median(
        (0..reps)
            .map(|_| {
                let t0 = Instant::now();
                std::hint::black_box(f());
                t0.elapsed()
            })
            .collect(),
    )
}

fn tobj_only(path: &Path) -> usize {
    let bytes = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _) =
        tobj::load_obj_buf(&mut std::io::Cursor::new(text.as_bytes()), &options, |_| {
            Ok((Vec::new(), Default::default()))
        })
        .unwrap();
    models.iter().map(|m| m.mesh.indices.len()).sum()
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
    if !dir.join("facts.json").is_file() {
        println!("SKIP: ../shared/meshes not found; no load benchmark run");
        return;
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    for &(name, reps) in FILES {
        let path = dir.join(name);
        if !path.is_file() {
            println!("SKIP: {name} not in the corpus");
            continue;
        }
        let (m, _) = mesh::load(&path).unwrap();
        let tris = m.num_triangles();
        let load = time(reps, || mesh::load(&path).unwrap());
        let mtri = tris as f64 / load.as_secs_f64() / 1e6;
        let mut line = format!(
            "load/{name}/{tris}  median {:8.2} ms  {mtri:6.2} Mtri/s  ({reps} runs)",
            ms(load)
        );
        if name.ends_with(".obj") {
            let parse = time(reps, || tobj_only(&path));
            line += &format!(
                "  tobj parse alone {:.2} ms ({:.0}% of the load)",
                ms(parse),
                100.0 * parse.as_secs_f64() / load.as_secs_f64()
            );
        }
        let topo = time(reps, || Topology::compute(&m));
        line += &format!("  topology {:.2} ms", ms(topo));
        println!("{line}");
    }
}
