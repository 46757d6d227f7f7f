//! glTF node rotations and morph targets, on small files built here: rotation quaternions that
//! are not unit length are normalised (with a note past 1e-3), and the default morph weights
//! (node.weights over mesh.weights) are applied to POSITION, dense and sparse targets alike.
//! Oracles: glam's unit-quaternion TRS, and base + sum of w_i * d_i computed here in f64.

use crate::common;

use common::{GltfDoc, TempDir, tetrahedron, tetrahedron_doc};
use glam::{DMat4, DQuat, DVec3, Vec3};
use sdfbake::mesh::{self, LoadReport, TriMesh};
use serde_json::json;

fn load(dir: &TempDir, name: &str, text: String) -> (TriMesh, LoadReport) {
    let p = dir.write(name, text);
    mesh::load(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Every vertex of `m` within 1e-6 of `want`.
fn assert_positions(m: &TriMesh, want: &[DVec3], what: &str) {
    assert_eq!(m.num_vertices(), want.len(), "{what}");
    for (k, (g, w)) in m.positions().iter().zip(want).enumerate() {
        assert!(
            (g.as_dvec3() - *w).length() < 1e-6,
            "{what}: vertex {k} at {g}, expected {w}"
        );
    }
}

fn tet_positions() -> Vec<DVec3> {
    tetrahedron()
        .0
        .iter()
        .map(|&p| Vec3::from_array(p).as_dvec3())
        .collect()
}

#[test]
fn rotation_quaternions_are_normalised_with_a_note_past_1e_3() {
    let dir = TempDir::new("quat");
    let unit = DQuat::from_axis_angle(DVec3::new(1.0, -2.0, 0.5).normalize(), 1.1);
    // (scale of the quaternion, note expected)
    for (k, (s, noted)) in [
        (1.0, false),
        (1.0 + 1e-8, false),
        (1.0 + 1e-4, false),
        (2.0, true),
        (0.25, true),
    ]
    .into_iter()
    .enumerate()
    {
        let mut d = tetrahedron_doc();
        let q = unit.to_array().map(|c| c * s);
        d.json["nodes"][0]["rotation"] = json!(q);
        d.json["nodes"][0]["translation"] = json!([1.0, 2.0, 3.0]);
        let (m, r) = load(&dir, &format!("q{k}.gltf"), d.gltf_embedded());
        // The oracle normalises the quaternion as written (the file holds f64 text).
        let qn = DQuat::from_array(q).normalize();
        let world =
            DMat4::from_scale_rotation_translation(DVec3::ONE, qn, DVec3::new(1.0, 2.0, 3.0));
        let want: Vec<DVec3> = tet_positions()
            .iter()
            .map(|&p| world.transform_point3(p))
            .collect();
        assert_positions(&m, &want, &format!("quaternion scaled by {s}"));
        // Unit rotation keeps the volume: the scale of a non-unit quaternion is gone.
        assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-6, "{s}");
        let note = r.notes.iter().any(|n| n.contains("not unit length"));
        assert_eq!(note, noted, "scale {s}: {:?}", r.notes);
    }
    // A zero quaternion is no rotation (and noted).
    let mut d = tetrahedron_doc();
    d.json["nodes"][0]["rotation"] = json!([0.0, 0.0, 0.0, 0.0]);
    let (m, r) = load(&dir, "zero.gltf", d.gltf_embedded());
    assert_positions(&m, &tet_positions(), "zero quaternion");
    assert!(
        r.notes.iter().any(|n| n.contains("length 0")),
        "{:?}",
        r.notes
    );
}

/// The tetrahedron with two morph targets: target 0 dense, target 1 a sparse accessor without
/// a bufferView (only vertex 3 moves). Returns the document, the mesh and the displacements.
fn morph_doc() -> (GltfDoc, usize, [Vec<DVec3>; 2]) {
    let mut d = GltfDoc::new();
    let (p, i) = tetrahedron();
    let pa = d.positions(&p);
    let ia = d.indices_u32(&i);
    let d0: Vec<[f32; 3]> = vec![
        [0.25, 0.0, 0.0],
        [0.0, 0.5, 0.0],
        [0.0, 0.0, -0.125],
        [0.5, 0.5, 0.5],
    ];
    let t0 = d.positions(&d0);
    let si = d.view(&[3u8, 0, 0, 0]);
    let sv: Vec<u8> = [0.0f32, 0.0, 1.5]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let svv = d.view(&sv);
    let t1 = d.accessor(json!({
        "componentType": 5126, "count": 4, "type": "VEC3",
        "sparse": {"count": 1,
                   "indices": {"bufferView": si, "componentType": 5121},
                   "values": {"bufferView": svv}}
    }));
    let m = d.mesh(json!({
        "primitives": [{"attributes": {"POSITION": pa}, "indices": ia,
                        "targets": [{"POSITION": t0}, {"POSITION": t1}]}],
        "weights": [0.5, 2.0]
    }));
    let dd0 = d0.iter().map(|&v| Vec3::from_array(v).as_dvec3()).collect();
    let mut dd1 = vec![DVec3::ZERO; 4];
    dd1[3] = DVec3::new(0.0, 0.0, 1.5);
    (d, m, [dd0, dd1])
}

fn morphed(w: [f64; 2], d: &[Vec<DVec3>; 2], offset: DVec3) -> Vec<DVec3> {
    tet_positions()
        .iter()
        .enumerate()
        .map(|(k, &p)| p + w[0] * d[0][k] + w[1] * d[1][k] + offset)
        .collect()
}

#[test]
fn default_morph_weights_move_positions_node_weights_override() {
    let dir = TempDir::new("morph");
    let (mut d, m, disp) = morph_doc();
    // Node 0 uses the mesh's weights; node 1 overrides them; node 2 sets them to zero.
    let a = d.node(json!({"mesh": m}));
    let b = d.node(json!({"mesh": m, "weights": [1.0, 0.0], "translation": [10.0, 0.0, 0.0]}));
    let c = d.node(json!({"mesh": m, "weights": [0.0, 0.0], "translation": [20.0, 0.0, 0.0]}));
    for n in [a, b, c] {
        d.root(n);
    }
    for (name, bytes) in [
        ("m.gltf", d.gltf_embedded().into_bytes()),
        ("m.glb", d.glb()),
    ] {
        let p = dir.write(name, bytes);
        let (mesh, r) = mesh::load(&p).unwrap();
        let mut want = morphed([0.5, 2.0], &disp, DVec3::ZERO);
        want.extend(morphed([1.0, 0.0], &disp, DVec3::new(10.0, 0.0, 0.0)));
        want.extend(morphed([0.0, 0.0], &disp, DVec3::new(20.0, 0.0, 0.0)));
        assert_positions(&mesh, &want, name);
        assert!(
            r.notes
                .iter()
                .any(|n| n.contains("morph targets") && n.contains("2 mesh instances")),
            "{name}: {:?}",
            r.notes
        );
        // The f64 path applies them too.
        let w = mesh::gltf::load_gltf_f64(&p).unwrap();
        for (k, (g, e)) in w.positions.iter().zip(&want).enumerate() {
            assert!((*g - *e).length() < 1e-12, "{name} f64 vertex {k}");
        }
    }
}

#[test]
fn morph_edge_cases_note_or_refuse() {
    let dir = TempDir::new("morph-edges");
    // No weights anywhere: the base shape, no note.
    let (mut d, m, disp) = morph_doc();
    d.json["meshes"][m]
        .as_object_mut()
        .unwrap()
        .remove("weights");
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    let (mesh, r) = load(&dir, "none.gltf", d.gltf_embedded());
    assert_positions(&mesh, &tet_positions(), "no weights");
    assert!(
        !r.notes.iter().any(|n| n.contains("morph")),
        "{:?}",
        r.notes
    );

    // Three weights for two targets: the third is ignored, with a note.
    d.json["nodes"][n]["weights"] = json!([0.0, 1.0, 7.0]);
    let (mesh, r) = load(&dir, "extra.gltf", d.gltf_embedded());
    assert_positions(
        &mesh,
        &morphed([0.0, 1.0], &disp, DVec3::ZERO),
        "extra weight",
    );
    assert!(
        r.notes.iter().any(|n| n.contains("3 morph weights for 2")),
        "{:?}",
        r.notes
    );

    // An unweighted target is not read: a target whose buffer view does not exist loads
    // while its weight is 0 and is refused, naming the file, when it is weighted.
    let (mut d, m, _) = morph_doc();
    d.json["accessors"][2]["bufferView"] = json!(99);
    d.json["meshes"][m]["weights"] = json!([0.0, 1.0]);
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    load(&dir, "unread.gltf", d.gltf_embedded());
    d.json["meshes"][m]["weights"] = json!([1.0, 1.0]);
    let p = dir.write("read.gltf", d.gltf_embedded());
    let e = mesh::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("read.gltf") && e.contains("bufferView 99"),
        "{e}"
    );

    // A target with another vertex count than POSITION is refused.
    let (mut d, m, _) = morph_doc();
    d.json["accessors"][2]["count"] = json!(3);
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    let p = dir.write("count.gltf", d.gltf_embedded());
    let e = mesh::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("count.gltf") && e.contains("morph target 0") && e.contains("POSITION has 4"),
        "{e}"
    );
}
