//! Every mesh of `../shared/meshes` loads, and its triangle count, watertightness and bounding
//! box match `facts.json` (counted by an independent parser, see the corpus README).

mod common;

use sdfbake::mesh::{self, Topology};

#[test]
fn corpus_meshes_match_their_facts() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    let facts = common::corpus_facts(&dir);
    let mut checked = 0;
    let mut failures = Vec::new();
    for (name, f) in &facts {
        if !name.ends_with(".obj") {
            continue;
        }
        let (m, _report) = match mesh::load(dir.join(name)) {
            Ok(x) => x,
            Err(e) => {
                failures.push(format!("{name}: failed to load: {e}"));
                continue;
            }
        };
        let topo = Topology::compute(&m);
        let tris = f["triangles"].as_u64().unwrap() as usize;
        if m.num_triangles() != tris {
            failures.push(format!(
                "{name}: {} triangles, facts say {tris}",
                m.num_triangles()
            ));
        }
        let wt = f["watertight"].as_bool().unwrap();
        if topo.watertight != wt {
            failures.push(format!(
                "{name}: watertight {} but facts say {wt}",
                topo.watertight
            ));
        }
        for key in [
            "boundary_edges",
            "nonmanifold_edges",
            "misoriented_edges",
            "components",
        ] {
            let want = f[key].as_u64().unwrap() as usize;
            let got = match key {
                "boundary_edges" => topo.boundary_edges,
                "nonmanifold_edges" => topo.nonmanifold_edges,
                "misoriented_edges" => topo.misoriented_edges,
                _ => topo.components,
            };
            if got != want {
                failures.push(format!("{name}: {key} {got}, facts say {want}"));
            }
        }
        let b = m.bounds();
        let diag = b.diagonal() as f64;
        for (got, key) in [(b.min, "bbox_min"), (b.max, "bbox_max")] {
            let want: Vec<f64> = f[key]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            for a in 0..3 {
                // Positions are f32 in sdfbake; the facts are f64 (glTF transforms in f64).
                if (got[a] as f64 - want[a]).abs() > 1e-6 * diag.max(1e-30) {
                    failures.push(format!(
                        "{name}: {key}[{a}] = {} but facts say {}",
                        got[a], want[a]
                    ));
                }
            }
        }
        checked += 1;
    }
    assert!(
        failures.is_empty(),
        "corpus mismatches:\n{}",
        failures.join("\n")
    );
    assert!(checked > 0);
    eprintln!("checked {checked} corpus meshes against facts.json");
}
