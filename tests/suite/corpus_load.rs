//! Every mesh of `../shared/meshes` loads, and its triangle count, topology and bounding box
//! match `facts.json` (counted by an independent parser, `meshfacts.py`, see the corpus README).
//!
//! glTF files are checked twice. The facts are counted on `f64` world positions (node transforms
//! in `f64`), so [`load_gltf_f64`] must reproduce them *exactly*: same triangles, same exact weld,
//! same edge counts. sdfbake then stores `f32`; the `f32` mesh must be that `f64` mesh rounded,
//! and its topology must match the facts too, unless the rounding welds vertices that are
//! distinct in `f64`. Those files are listed in [`F32_WELDS`] with the reason; a new disagreement
//! fails until someone looks at it.
//!
//! What is right for a distance-field baker: the `f32` topology. Distances, grids and every
//! kernel are `f32`, so two vertices that round to the same `f32` are the same point for
//! everything downstream; a crack narrower than one `f32` step cannot be seen by a sign test or
//! a closest-point query. In `mode5.gltf` the parts were meant to meet and differ only by the
//! rounding of a 1000x transform (about 7e-15): welding them is a repair, the scene is closed.
//! In `2CylinderEngine.glb` one pair of vertices 7.6e-6 apart at x = -341 (where the `f32` step is
//! 3e-5) rounds together: two parts now touch at one point, which changes the component count
//! but no edge and nothing a distance field can resolve.

use crate::common;

use std::collections::HashMap;

use glam::DVec3;
use sdfbake::mesh::{self, Topology, gltf::load_gltf_f64};
use serde_json::Value;

/// Files whose `f32` topology differs from the `f64` facts because `f32` rounding welds
/// vertices. `max_gap` bounds the distance between welded `f64` vertices relative to the bbox
/// diagonal; `watertight` is the expected `f32` watertightness.
struct F32Weld {
    file: &'static str,
    reason: &'static str,
    watertight: bool,
    max_gap: f64,
}

const F32_WELDS: &[F32Weld] = &[
    F32Weld {
        file: "mode5.gltf",
        reason: "parts meet up to the f64 rounding of their 1000x transforms; welded, the cracks close",
        watertight: true,
        // f64 noise: a few units in the last place of f64 coordinates.
        max_gap: 1e-14,
    },
    F32Weld {
        file: "2CylinderEngine.glb",
        reason: "one vertex pair closer than the f32 step rounds together: two parts touch at a point",
        watertight: false,
        // Below the f32 resolution of the model (2^-24 of its size), not noise.
        max_gap: 1.0 / (1u64 << 24) as f64,
    },
];

fn num(f: &Value, key: &str) -> usize {
    f[key]
        .as_u64()
        .unwrap_or_else(|| panic!("facts lack {key}")) as usize
}

fn vec3(f: &Value, key: &str) -> DVec3 {
    let a: Vec<f64> = f[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    DVec3::new(a[0], a[1], a[2])
}

/// Differences between a topology and the facts, as messages.
fn topology_mismatches(name: &str, what: &str, t: &Topology, f: &Value, full: bool) -> Vec<String> {
    let mut out = Vec::new();
    let mut check = |key: &str, got: usize| {
        let want = num(f, key);
        if got != want {
            out.push(format!("{name} ({what}): {key} {got}, facts say {want}"));
        }
    };
    check("boundary_edges", t.boundary_edges);
    check("nonmanifold_edges", t.nonmanifold_edges);
    check("misoriented_edges", t.misoriented_edges);
    check("components", t.components);
    if full {
        check("welded_vertices", t.welded_vertices);
        check("edges", t.edges);
        check("zero_area_tris", t.zero_area_triangles);
        check("degenerate_index_tris", t.degenerate_index_triangles);
        check("duplicate_tris", t.duplicate_triangles);
    }
    let wt = f["watertight"].as_bool().unwrap();
    if t.watertight != wt {
        out.push(format!(
            "{name} ({what}): watertight {} but facts say {wt}",
            t.watertight
        ));
    }
    if full && f["euler_characteristic"].as_i64() != Some(t.euler_characteristic) {
        out.push(format!(
            "{name} ({what}): Euler characteristic {}, facts say {}",
            t.euler_characteristic, f["euler_characteristic"]
        ));
    }
    out
}

/// Groups of `f64`-distinct positions that round to one `f32` position, and the largest
/// coordinate gap inside a group.
fn f32_merges(p64: &[DVec3]) -> (usize, f64) {
    let mut groups: HashMap<[u32; 3], Vec<[u64; 3]>> = HashMap::new();
    for p in p64 {
        let q = p.as_vec3();
        groups
            .entry([q.x, q.y, q.z].map(|c| (c + 0.0).to_bits()))
            .or_default()
            .push([p.x, p.y, p.z].map(|c| (c + 0.0).to_bits()));
    }
    let mut merged = 0;
    let mut gap = 0.0f64;
    for g in groups.values_mut() {
        g.sort_unstable();
        g.dedup();
        if g.len() > 1 {
            merged += 1;
            let pts: Vec<DVec3> = g
                .iter()
                .map(|b| DVec3::from_array(b.map(f64::from_bits)))
                .collect();
            for a in &pts {
                for b in &pts {
                    gap = gap.max((*a - *b).abs().max_element());
                }
            }
        }
    }
    (merged, gap)
}

#[test]
fn corpus_meshes_match_their_facts() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    let facts = common::corpus_facts(&dir);
    let mut checked = 0;
    let mut failures = Vec::new();
    for (name, f) in &facts {
        let (m, report) = match mesh::load(dir.join(name)) {
            Ok(x) => x,
            Err(e) => {
                failures.push(format!("{name}: failed to load: {e}"));
                continue;
            }
        };
        let is_gltf = name.ends_with(".gltf") || name.ends_with(".glb");
        let topo = Topology::compute(&m);
        let tris = num(f, "triangles");
        if m.num_triangles() != tris {
            failures.push(format!(
                "{name}: {} triangles, facts say {tris}",
                m.num_triangles()
            ));
        }
        let b = m.bounds();
        let diag = b.diagonal() as f64;

        if is_gltf {
            failures.extend(check_gltf_f64(&dir, name, f, &m, &report));
            let weld = F32_WELDS.iter().find(|w| w.file == name.as_str());
            let mism = topology_mismatches(name, "f32", &topo, f, false);
            match weld {
                None => failures.extend(mism),
                Some(w) => {
                    // Documented f32 welds: the rounding must merge vertices, only by less than
                    // the stated gap, and give the stated watertightness.
                    let w64 = load_gltf_f64(&dir.join(name)).unwrap();
                    let (merged, gap) = f32_merges(&w64.positions);
                    eprintln!(
                        "{name}: f32 rounding welds {merged} vertex groups (largest gap {gap:e}): {}",
                        w.reason
                    );
                    if merged == 0 || mism.is_empty() {
                        failures.push(format!(
                            "{name}: listed in F32_WELDS but f32 welds {merged} groups and the topology mismatches are {mism:?}"
                        ));
                    }
                    if gap > w.max_gap * diag {
                        failures.push(format!(
                            "{name}: f32 welds vertices {gap:e} apart, more than {:e} of the diagonal",
                            w.max_gap
                        ));
                    }
                    if topo.watertight != w.watertight {
                        failures.push(format!("{name}: f32 watertight {}", topo.watertight));
                    }
                    if topo.welded_vertices >= num(f, "welded_vertices") {
                        failures.push(format!("{name}: f32 weld did not merge vertices"));
                    }
                }
            }
        } else {
            failures.extend(topology_mismatches(name, "f32", &topo, f, false));
        }

        for (got, key) in [(b.min, "bbox_min"), (b.max, "bbox_max")] {
            let want = vec3(f, key);
            for a in 0..3 {
                // OBJ coordinates are parsed straight to f32; the facts parse them to f64.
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
    assert_eq!(checked, facts.len());
    eprintln!("checked {checked} corpus meshes against facts.json");
}

/// The `f64` load of a glTF file reproduces every fact exactly, and the `f32` mesh is its
/// rounding.
fn check_gltf_f64(
    dir: &std::path::Path,
    name: &str,
    f: &Value,
    m: &mesh::TriMesh,
    report: &mesh::LoadReport,
) -> Vec<String> {
    let mut out = Vec::new();
    let w = match load_gltf_f64(&dir.join(name)) {
        Ok(w) => w,
        Err(e) => return vec![format!("{name}: f64 load failed: {e}")],
    };
    if w.triangles.len() != num(f, "triangles") {
        out.push(format!("{name} (f64): {} triangles", w.triangles.len()));
    }
    let t64 = Topology::compute_f64(&w.positions, &w.triangles);
    out.extend(topology_mismatches(name, "f64", &t64, f, true));
    for (got, key) in [
        (report.instances, "mesh_instances"),
        (report.primitives, "primitives_drawn"),
        (report.skipped_primitives, "non_triangle_primitives"),
    ] {
        if got != num(f, key) {
            out.push(format!(
                "{name}: report {key} {got}, facts say {}",
                num(f, key)
            ));
        }
    }

    // Bounds: the facts are f64 printed by Python's repr (round-trip exact); allow a few units
    // in the last place for the JSON parse of facts.json.
    let used: Vec<DVec3> = {
        let mut u = vec![false; w.positions.len()];
        w.triangles
            .iter()
            .flatten()
            .for_each(|&v| u[v as usize] = true);
        w.positions
            .iter()
            .zip(&u)
            .filter(|(_, u)| **u)
            .map(|(p, _)| *p)
            .collect()
    };
    let lo = used.iter().fold(DVec3::INFINITY, |a, p| a.min(*p));
    let hi = used.iter().fold(DVec3::NEG_INFINITY, |a, p| a.max(*p));
    for (got, key) in [(lo, "bbox_min"), (hi, "bbox_max")] {
        let want = vec3(f, key);
        for a in 0..3 {
            if (got[a] - want[a]).abs() > 4.0 * f64::EPSILON * want[a].abs().max(1e-300) {
                out.push(format!(
                    "{name} (f64): {key}[{a}] = {:e}, facts {:e}",
                    got[a], want[a]
                ));
            }
        }
    }
    let scale = (hi - lo).length();
    let (mut vol, mut area) = (0.0f64, 0.0f64);
    for t in &w.triangles {
        let [a, b, c] = t.map(|v| w.positions[v as usize]);
        vol += a.dot(b.cross(c)) / 6.0;
        area += 0.5 * (b - a).cross(c - a).length();
    }
    let want_vol = f["signed_volume"].as_f64().unwrap();
    if (vol - want_vol).abs() > 1e-12 * scale.powi(3) {
        out.push(format!(
            "{name} (f64): signed volume {vol}, facts {want_vol}"
        ));
    }
    let want_area = f["surface_area"].as_f64().unwrap();
    if (area - want_area).abs() > 1e-12 * want_area {
        out.push(format!(
            "{name} (f64): surface area {area}, facts {want_area}"
        ));
    }

    // The f32 mesh is the f64 mesh rounded once, in the same order.
    let rounded = m.positions().len() == w.positions.len()
        && m.positions().iter().zip(&w.positions).all(|(p, q)| {
            p.to_array().map(f32::to_bits) == q.as_vec3().to_array().map(f32::to_bits)
        });
    if !rounded || m.triangles() != w.triangles.as_slice() {
        out.push(format!("{name}: the f32 mesh is not the rounded f64 mesh"));
    }
    out
}
