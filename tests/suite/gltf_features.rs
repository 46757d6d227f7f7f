//! glTF features, each checked against a plainer encoding of the same geometry or against an
//! independent computation: strips and fans keep one winding, strided / unaligned / sparse /
//! quantized accessors decode to what the tightly packed float file holds, node transforms
//! agree with glam's composition, mirrored instances are turned outward, and the three buffer
//! kinds (GLB BIN, data URI, external file) give the same mesh.

use crate::common;

use common::{GltfDoc, TempDir, tetrahedron, tetrahedron_doc};
use glam::{DMat4, DQuat, DVec3, Vec3};
use sdfbake::mesh::{self, LoadReport, Topology, TriMesh};
use serde_json::json;

fn load_text(dir: &TempDir, name: &str, text: impl AsRef<[u8]>) -> (TriMesh, LoadReport) {
    let path = dir.write(name, text);
    mesh::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Corner positions of every triangle, as bits: equal when two files describe the same
/// triangles in the same order, whatever their vertex lists.
fn corners(m: &TriMesh) -> Vec<[[u32; 3]; 3]> {
    (0..m.num_triangles())
        .map(|t| m.triangle(t).map(|p| p.to_array().map(f32::to_bits)))
        .collect()
}

fn normal(t: [Vec3; 3]) -> Vec3 {
    (t[1] - t[0]).cross(t[2] - t[0])
}

#[test]
fn strip_keeps_one_winding_over_a_row_of_quads() {
    let dir = TempDir::new("strip");
    // Vertices (k, 0) and (k, 1) alternate: a strip of 2n triangles over n unit quads.
    let n = 7;
    let p: Vec<[f32; 3]> = (0..=n)
        .flat_map(|k| [[k as f32, 0.0, 0.0], [k as f32, 1.0, 0.0]])
        .collect();
    let mut d = GltfDoc::new();
    let pa = d.positions(&p);
    let m = d.mesh1(pa, None, 5);
    let node = d.node(json!({"mesh": m}));
    d.root(node);
    let (mesh, _) = load_text(&dir, "strip.gltf", d.gltf_embedded());
    assert_eq!(mesh.num_triangles(), 2 * n);
    let first = normal(mesh.triangle(0)).z.signum();
    let mut area = 0.0;
    for t in 0..mesh.num_triangles() {
        let z = normal(mesh.triangle(t)).z;
        assert_eq!(z.signum(), first, "triangle {t} flipped");
        area += 0.5 * z.abs();
    }
    assert_eq!(area, n as f32);
    // The row is a disc: one boundary loop, no misoriented edge.
    let topo = Topology::compute(&mesh);
    assert_eq!(
        (topo.misoriented_edges, topo.boundary_edges),
        (0, 2 * n + 2)
    );
}

#[test]
fn fan_covers_a_convex_polygon_with_one_winding() {
    let dir = TempDir::new("fan");
    let corners_xy = [
        (2.0f32, 0.0f32),
        (3.0, 1.0),
        (3.0, 3.0),
        (1.0, 4.0),
        (0.0, 2.0),
        (0.5, 0.5),
    ];
    let p: Vec<[f32; 3]> = corners_xy.iter().map(|&(x, y)| [x, y, 1.0]).collect();
    let mut d = GltfDoc::new();
    let pa = d.positions(&p);
    let m = d.mesh1(pa, None, 6);
    let node = d.node(json!({"mesh": m}));
    d.root(node);
    let (mesh, _) = load_text(&dir, "fan.gltf", d.gltf_embedded());
    assert_eq!(mesh.num_triangles(), p.len() - 2);
    // Shoelace area of the (counter-clockwise) polygon.
    let n = corners_xy.len();
    let shoelace: f32 = (0..n)
        .map(|i| {
            let (a, b) = (corners_xy[i], corners_xy[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum::<f32>()
        / 2.0;
    let mut area = 0.0;
    for t in 0..mesh.num_triangles() {
        let z = normal(mesh.triangle(t)).z;
        assert!(
            z > 0.0,
            "triangle {t} does not keep the polygon's counter-clockwise winding"
        );
        area += 0.5 * z;
    }
    assert!((area - shoelace).abs() < 1e-5, "{area} vs {shoelace}");
}

#[test]
fn non_indexed_strided_unaligned_and_sparse_decode_like_packed_floats() {
    let dir = TempDir::new("accessors");
    let (p, idx) = tetrahedron();
    let reference = load_text(&dir, "packed.gltf", tetrahedron_doc().gltf_embedded()).0;

    // Non-indexed: the corners written out in triangle order.
    let soup: Vec<[f32; 3]> = idx.iter().map(|&i| p[i as usize]).collect();
    let mut d = GltfDoc::new();
    let pa = d.positions(&soup);
    let m = d.mesh1(pa, None, 4);
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    assert_eq!(
        corners(&load_text(&dir, "soup.gltf", d.gltf_embedded()).0),
        corners(&reference)
    );

    // Interleaved with a 16-byte attribute, stride 28, the view starting at an odd offset
    // and the accessor 16 bytes into each element (byteOffset not a multiple of 4 overall).
    let mut bytes = Vec::new();
    for q in &p {
        bytes.extend([0xEEu8; 16]);
        bytes.extend(q.iter().flat_map(|c| c.to_le_bytes()));
    }
    let mut d = GltfDoc::new();
    let v = d.view_padded(&bytes, Some(28), 1);
    let pa = d.accessor(json!({"bufferView": v, "byteOffset": 16, "componentType": 5126, "count": p.len(), "type": "VEC3"}));
    // u8 indices at an odd offset too.
    let ib: Vec<u8> = idx.iter().map(|&i| i as u8).collect();
    let iv = d.view_padded(&ib, None, 3);
    let ia = d.accessor(
        json!({"bufferView": iv, "componentType": 5121, "count": ib.len(), "type": "SCALAR"}),
    );
    let m = d.mesh1(pa, Some(ia), 4);
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    assert_eq!(
        corners(&load_text(&dir, "strided.gltf", d.gltf_embedded()).0),
        corners(&reference)
    );

    // Sparse: a base with two wrong vertices, corrected by a sparse substitution (u16 indices).
    let mut wrong = p.clone();
    wrong[1] = [9.0, 9.0, 9.0];
    wrong[3] = [-9.0, 0.0, 4.0];
    let mut d = GltfDoc::new();
    let base = d.positions(&wrong);
    d.json["accessors"][base]["sparse"] = {
        let si: Vec<u8> = [1u16, 3].iter().flat_map(|i| i.to_le_bytes()).collect();
        let sv: Vec<u8> = [p[1], p[3]]
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect();
        let iv = d.view(&si);
        let vv = d.view(&sv);
        json!({"count": 2, "indices": {"bufferView": iv, "componentType": 5123}, "values": {"bufferView": vv}})
    };
    let ia = d.indices_u32(&idx);
    let m = d.mesh1(base, Some(ia), 4);
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    assert_eq!(
        corners(&load_text(&dir, "sparse.gltf", d.gltf_embedded()).0),
        corners(&reference)
    );

    // Sparse over no bufferView: zeros, then the three non-zero corners substituted.
    let mut d = GltfDoc::new();
    let si: Vec<u8> = vec![1, 2, 3];
    let sv: Vec<u8> = p[1..]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let iv = d.view(&si);
    let vv = d.view(&sv);
    let pa = d.accessor(json!({"componentType": 5126, "count": 4, "type": "VEC3",
        "sparse": {"count": 3, "indices": {"bufferView": iv, "componentType": 5121}, "values": {"bufferView": vv}}}));
    let ia = d.indices_u32(&idx);
    let m = d.mesh1(pa, Some(ia), 4);
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    assert_eq!(
        corners(&load_text(&dir, "sparse_zero.gltf", d.gltf_embedded()).0),
        corners(&reference)
    );
}

#[test]
fn quantized_positions_dequantize_by_the_spec() {
    let dir = TempDir::new("quantized");
    let (_, idx) = tetrahedron();
    // (component type, normalized, the spec's dequantization)
    type Deq = fn(f64) -> f64;
    let cases: [(u32, bool, Deq); 5] = [
        (5123, true, |c| c / 65535.0),
        (5121, true, |c| c / 255.0),
        (5120, true, |c| (c / 127.0).max(-1.0)),
        (5122, true, |c| (c / 32767.0).max(-1.0)),
        (5122, false, |c| c),
    ];
    for (ct, normalized, deq) in cases {
        let size = match ct {
            5120 | 5121 => 1,
            _ => 2,
        };
        // Raw corner values spanning the type, including the most negative code (-128 / -32768
        // dequantizes to -1, like -127 / -32767).
        let (lo, hi): (i64, i64) = match ct {
            5120 => (-128, 127),
            5121 => (0, 255),
            5122 => (-32768, 32767),
            _ => (0, 65535),
        };
        let raw: [[i64; 3]; 4] = [[lo, lo, lo], [hi, lo, 3], [lo, hi, 7], [lo / 2, 5, hi]];
        // Elements padded to 4 bytes, as the spec asks for vertex attributes.
        let stride = 4 * size;
        let mut bytes = Vec::new();
        for v in &raw {
            for &c in v {
                match size {
                    1 => bytes.push(c as u8),
                    _ => bytes.extend((c as u16).to_le_bytes()),
                }
            }
            bytes.resize(bytes.len() + stride - 3 * size, 0);
        }
        let mut d = GltfDoc::new();
        d.json["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
        d.json["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
        let v = d.view_padded(&bytes, Some(stride), 0);
        let pa = d.accessor(json!({"bufferView": v, "componentType": ct, "normalized": normalized, "count": 4, "type": "VEC3"}));
        let ia = d.indices_u32(&idx);
        let m = d.mesh1(pa, Some(ia), 4);
        let n = d.node(json!({"mesh": m}));
        d.root(n);
        let (got, report) = load_text(&dir, "q.gltf", d.gltf_embedded());
        assert!(
            report
                .notes
                .iter()
                .any(|n| n.contains("KHR_mesh_quantization"))
        );
        // The same positions as floats, dequantized here in f64 and rounded once.
        let fp: Vec<[f32; 3]> = raw
            .iter()
            .map(|v| v.map(|c| deq(c as f64) as f32))
            .collect();
        let mut f = GltfDoc::new();
        let pa = f.positions(&fp);
        let ia = f.indices_u32(&idx);
        let m = f.mesh1(pa, Some(ia), 4);
        let n = f.node(json!({"mesh": m}));
        f.root(n);
        let (want, _) = load_text(&dir, "f.gltf", f.gltf_embedded());
        assert_eq!(
            corners(&got),
            corners(&want),
            "componentType {ct} normalized {normalized}"
        );
    }
}

#[test]
fn transforms_follow_glam_and_instances_count_once_per_node() {
    let dir = TempDir::new("transforms");
    let mut d = tetrahedron_doc();
    // Node 0 (the root holding the mesh) gets a TRS parent chain and a matrix sibling.
    let rot = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 2.0).normalize(), 0.7);
    let trs_parent = (DVec3::new(0.5, -1.0, 2.0), rot, DVec3::new(2.0, 0.5, 1.5));
    let child_matrix = DMat4::from_cols_array(&[
        0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 3.0, 0.0, -1.0, 1.0,
    ]);
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    d.json["nodes"] = json!([
        {"mesh": 0},
        {"translation": f32s(&trs_parent.0.to_array()), "rotation": f32s(&trs_parent.1.to_array()),
         "scale": f32s(&trs_parent.2.to_array()), "children": [2]},
        {"matrix": child_matrix.to_cols_array(), "children": [3]},
        {"mesh": 0, "scale": [1.0, 1.0, 3.0]},
        {"name": "camera-like node without mesh"},
    ]);
    d.json["scenes"] = json!([{"nodes": [0, 1, 4]}]);
    let (m, report) = load_text(&dir, "t.gltf", d.gltf_embedded());
    assert_eq!(report.instances, 2);
    assert_eq!(m.num_triangles(), 8);
    // The oracle: glam's own TRS composition, from the f32 values the file holds.
    let f = |v: DVec3| v.as_vec3().as_dvec3();
    let q = DQuat::from_array(rot.to_array().map(|x| x as f32 as f64));
    let world1 = DMat4::from_scale_rotation_translation(f(trs_parent.2), q, f(trs_parent.0))
        * child_matrix
        * DMat4::from_scale(DVec3::new(1.0, 1.0, 3.0));
    let (p, idx) = tetrahedron();
    let mut k = 0;
    for world in [DMat4::IDENTITY, world1] {
        for tri in idx.chunks_exact(3) {
            let tri = [tri[0], tri[1], tri[2]];
            let want =
                tri.map(|i| world.transform_point3(Vec3::from_array(p[i as usize]).as_dvec3()));
            let got = m.triangle(k);
            for c in 0..3 {
                assert!(
                    (got[c].as_dvec3() - want[c]).length() < 1e-5,
                    "triangle {k}"
                );
            }
            k += 1;
        }
    }
}

#[test]
fn mirrored_instances_are_turned_outward() {
    let dir = TempDir::new("mirror");
    for (scale, mirrored) in [
        ([-1.0, 1.0, 1.0], true),
        ([-1.0, -1.0, 1.0], false), // a rotation by 180 degrees, not a mirror
        ([2.0, -0.5, 3.0], true),
        ([2.0, -0.5, -3.0], false),
    ] {
        let mut d = tetrahedron_doc();
        d.json["nodes"][0]["scale"] = json!(scale);
        let (m, report) = load_text(&dir, "m.gltf", d.gltf_embedded());
        let det: f64 = scale[0] * scale[1] * scale[2];
        assert!(
            (m.signed_volume() - det.abs() / 6.0).abs() < 1e-9,
            "scale {scale:?}: volume {}",
            m.signed_volume()
        );
        assert!(Topology::compute(&m).watertight);
        assert_eq!(
            report.notes.iter().any(|n| n.contains("mirrored")),
            mirrored
        );
    }
}

#[test]
fn scene_choice_default_first_or_parentless() {
    let dir = TempDir::new("scenes");
    let mut d = tetrahedron_doc();
    d.json["nodes"] =
        json!([{"mesh": 0}, {"mesh": 0, "translation": [5, 0, 0]}, {"children": [1]}]);
    d.json["scenes"] = json!([{"nodes": [0]}, {"nodes": [2, 0]}]);
    d.json["scene"] = json!(1);
    assert_eq!(load_text(&dir, "s1.gltf", d.gltf_embedded()).1.instances, 2);
    d.json.as_object_mut().unwrap().remove("scene");
    assert_eq!(load_text(&dir, "s0.gltf", d.gltf_embedded()).1.instances, 1);
    // No scenes: every node without a parent is a root (node 1 only through node 2).
    d.json.as_object_mut().unwrap().remove("scenes");
    let (m, r) = load_text(&dir, "none.gltf", d.gltf_embedded());
    assert_eq!(r.instances, 2);
    assert!(m.bounds().max.x >= 5.0);
}

#[test]
fn points_and_lines_are_skipped_and_counted() {
    let dir = TempDir::new("lines");
    let mut d = tetrahedron_doc();
    let prim = d.json["meshes"][0]["primitives"][0].clone();
    let mut prims = vec![prim];
    for mode in [0, 1, 2, 3] {
        let mut p = prims[0].clone();
        p["mode"] = json!(mode);
        prims.push(p);
    }
    d.json["meshes"][0]["primitives"] = json!(prims);
    // Placed twice: skipped primitives count per instance, like triangles.
    d.json["nodes"] = json!([{"mesh": 0}, {"mesh": 0, "translation": [3, 0, 0]}]);
    d.json["scenes"] = json!([{"nodes": [0, 1]}]);
    let (m, r) = load_text(&dir, "lines.gltf", d.gltf_embedded());
    assert_eq!(m.num_triangles(), 8);
    assert_eq!((r.primitives, r.skipped_primitives, r.instances), (2, 8, 2));
    assert!(
        r.notes.iter().any(|n| n.contains("skipped 8")),
        "{:?}",
        r.notes
    );
}

#[test]
fn trailing_list_indices_are_dropped_with_a_note() {
    let dir = TempDir::new("trailing");
    let (p, mut idx) = tetrahedron();
    idx.push(0);
    let mut d = GltfDoc::new();
    let pa = d.positions(&p);
    let ia = d.indices_u32(&idx);
    let m = d.mesh1(pa, Some(ia), 4);
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    let (m, r) = load_text(&dir, "t.gltf", d.gltf_embedded());
    assert_eq!(m.num_triangles(), 4);
    assert!(r.notes.iter().any(|n| n.contains("trailing")));
}

#[test]
fn glb_data_uri_and_external_buffers_give_the_same_mesh() {
    let dir = TempDir::new("buffers");
    let d = tetrahedron_doc();
    let (glb, rg) = load_text(&dir, "t.glb", d.glb());
    let (emb, re) = load_text(&dir, "t.gltf", d.gltf_embedded());
    // External file with a space in its name, written percent-encoded in the URI, one folder down.
    std::fs::create_dir_all(dir.path().join("bin files")).unwrap();
    dir.write("bin files/my mesh.bin", &d.bin);
    let (ext, _) = load_text(
        &dir,
        "ext.gltf",
        d.gltf_external("bin%20files/my%20mesh.bin"),
    );
    // A data URI without ";base64": the bytes percent-encoded.
    let pct: String = d.bin.iter().map(|b| format!("%{b:02X}")).collect();
    let mut j = d.json.clone();
    j["buffers"] =
        json!([{"byteLength": d.bin.len(), "uri": format!("data:application/octet-stream,{pct}")}]);
    let (pct_mesh, _) = load_text(&dir, "pct.gltf", j.to_string());
    assert_eq!(corners(&pct_mesh), corners(&emb));
    assert_eq!((rg.format.as_str(), re.format.as_str()), ("glb", "gltf"));
    assert_eq!(corners(&glb), corners(&emb));
    assert_eq!(corners(&ext), corners(&emb));
    assert!((emb.signed_volume() - 1.0 / 6.0).abs() < 1e-12);

    // Unknown chunk types after BIN are ignored; bytes after the declared length are noted.
    let json = {
        let mut j = d.json.clone();
        j["buffers"] = json!([{"byteLength": d.bin.len()}]);
        j.to_string()
    };
    let mut odd = common::glb_from_parts(json.as_bytes(), Some(&d.bin), &[(0x1234_5678, b"????")]);
    odd.extend(b"trailing");
    let (m, r) = load_text(&dir, "odd.glb", odd);
    assert_eq!(corners(&m), corners(&emb));
    assert!(r.notes.iter().any(|n| n.contains("after")), "{:?}", r.notes);
}

#[test]
fn unused_parts_are_never_read() {
    let dir = TempDir::new("unused");
    let d = tetrahedron_doc();
    // A second buffer nobody uses points at a missing file; materials and textures are odd
    // (a texture without a source, an unknown material extension): none of it is read.
    let text = {
        let mut j: serde_json::Value = serde_json::from_str(&d.gltf_embedded()).unwrap();
        j["buffers"]
            .as_array_mut()
            .unwrap()
            .push(json!({"byteLength": 10, "uri": "gone.bin"}));
        j["materials"] = json!([{"extensions": {"VENDOR_odd": {"x": [1, "y"]}}, "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
        j["textures"] = json!([{"extensions": {"KHR_texture_basisu": {"source": 0}}}]);
        j["images"] = json!([{"uri": "missing.png"}]);
        j["extensionsUsed"] = json!(["KHR_texture_basisu", "KHR_materials_emissive_strength"]);
        j["extensionsRequired"] = json!(["KHR_texture_basisu"]);
        j.to_string()
    };
    let (m, r) = load_text(&dir, "u.gltf", text);
    assert_eq!(m.num_triangles(), 4);
    assert!(
        r.notes.iter().any(|n| n.contains("KHR_texture_basisu")),
        "{:?}",
        r.notes
    );
}
