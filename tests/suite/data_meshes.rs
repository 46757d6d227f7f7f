//! The meshes in `data/`: they regenerate byte for byte from `examples/make_data.rs`, load, and
//! have the topology and volume their construction promises.

use crate::common;

#[path = "../../examples/make_data.rs"]
mod make_data;

use std::collections::HashMap;

use glam::{DMat3, DMat4, DVec3, Vec3};
use sdfbake::mesh::{self, Topology, TriMesh};

#[test]
fn generated_files_regenerate_byte_for_byte() {
    let tmp = common::TempDir::new("make-data");
    let names = make_data::write_generated(tmp.path()).unwrap();
    assert!(names.len() >= 5);
    for name in names {
        let fresh = std::fs::read(tmp.path().join(name)).unwrap();
        let committed = std::fs::read(common::data_dir().join(name))
            .unwrap_or_else(|e| panic!("data/{name}: {e}"));
        // Trig functions come from the platform's libm; a last-bit difference there almost never
        // changes the f32 that is printed, but if this fails on a new platform, look there.
        assert!(
            fresh == committed,
            "data/{name} differs from what examples/make_data.rs writes: run \
             `cargo run --example make_data -- data` and review the diff"
        );
    }
}

#[test]
fn fmt_g9_reads_back_to_the_same_f32() {
    // A fixed-seed walk over the f32 bit patterns (all exponents, both signs).
    let mut x = 0x2545_f491_u32;
    for _ in 0..200_000 {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        let v = f32::from_bits(x);
        if !v.is_finite() {
            continue;
        }
        let s = make_data::fmt_g9(f64::from(v));
        let back: f32 = s.parse().unwrap();
        assert_eq!(back.to_bits(), v.to_bits(), "{v:e} printed as {s}");
        let digits = s
            .split('e')
            .next()
            .unwrap()
            .chars()
            .filter(char::is_ascii_digit)
            .collect::<String>();
        assert!(digits.trim_start_matches('0').len() <= 9, "{s}");
        // %g: exponent form exactly when the decimal exponent is < -4 or >= 9.
        let exp = v.abs().log10().floor();
        if (-3.0..8.0).contains(&exp) {
            assert!(!s.contains('e'), "{s}");
        } else if !(-5.0..10.0).contains(&exp) {
            assert!(s.contains('e'), "{s}");
        }
    }
    assert_eq!(make_data::fmt_g9(0.0), "0");
    assert_eq!(make_data::fmt_g9(-0.0), "-0");
}

#[test]
fn shape_objs_load_to_the_generated_meshes() {
    for (name, _, generated) in make_data::shape_meshes() {
        let (m, _) = mesh::load(common::data_dir().join(name)).unwrap();
        // %.9g is f32-exact, so the file holds exactly the generated mesh: every triangle has
        // bit-identical corners (tobj renumbers vertices in order of first use, so compare
        // corners, not vertex lists).
        assert_eq!(m.num_triangles(), generated.num_triangles(), "{name}");
        let bits = |t: [Vec3; 3]| t.map(|p| p.to_array().map(f32::to_bits));
        for k in 0..m.num_triangles() {
            assert_eq!(
                bits(m.triangle(k)),
                bits(generated.triangle(k)),
                "{name}: triangle {k} differs from mesh::shapes"
            );
        }
        let t = Topology::compute(&m);
        assert!(t.watertight && t.components == 1, "{name}: {t:?}");
        assert!(m.signed_volume() > 0.0, "{name}");
        let want_genus = if name == "torus.obj" { 1 } else { 0 };
        assert_eq!(t.genus, Some(want_genus), "{name}");
    }
}

#[test]
fn bunny_is_closed_and_matches_the_corpus_conversion() {
    let path = common::data_dir().join("bunny.obj");
    let (m, _) = mesh::load(&path).unwrap();
    let t = Topology::compute(&m);
    assert!(t.watertight, "{t:?}");
    assert_eq!((t.components, t.genus), (1, Some(0)));
    assert!(m.signed_volume() > 0.0);
    // The converter maps 0-based cells to 1-based faces, same vertex order.
    let tiny = "exports.positions=[[0,0,0],[1,0,0],[0,1.5,0]]\nexports.cells=[[0,1,2]]\n";
    let obj = make_data::bunny_obj(tiny).unwrap();
    assert!(obj.contains("\nv 0 1.5 0\nf 1 2 3\n"), "{obj}");
    // An independent conversion of the same package (the corpus's, by meshfacts' author):
    // identical vertex and face lines.
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    let body = |p: &std::path::Path| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(str::to_string)
            .collect()
    };
    assert!(
        body(&path) == body(&dir.join("bunny_npm.obj")),
        "data/bunny.obj and the corpus bunny_npm.obj differ"
    );
}

/// Vertex-connected components (over exactly welded positions) and the signed volume of each.
fn component_volumes(m: &TriMesh) -> Vec<f64> {
    let mut id: HashMap<[u32; 3], usize> = HashMap::new();
    let weld: Vec<usize> = m
        .positions()
        .iter()
        .map(|p| {
            let n = id.len();
            *id.entry(p.to_array().map(|c| (c + 0.0).to_bits()))
                .or_insert(n)
        })
        .collect();
    let mut parent: Vec<usize> = (0..id.len()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in m.triangles() {
        let a = find(&mut parent, weld[t[0] as usize]);
        for &v in &t[1..] {
            let b = find(&mut parent, weld[v as usize]);
            parent[b] = a;
        }
    }
    let mut vol: HashMap<usize, f64> = HashMap::new();
    for (k, t) in m.triangles().iter().enumerate() {
        let root = find(&mut parent, weld[t[0] as usize]);
        let [a, b, c] = m.triangle(k).map(Vec3::as_dvec3);
        *vol.entry(root).or_default() += a.dot(b.cross(c)) / 6.0;
    }
    let mut v: Vec<f64> = vol.into_values().collect();
    v.sort_by(f64::total_cmp);
    v
}

#[test]
fn scene_places_every_instance_outward() {
    let (m, report) = mesh::load(common::data_dir().join("scene.gltf")).unwrap();
    assert_eq!(report.format, "gltf");

    // The oracle: the scene's own node list, composed with glam (not the loader's arithmetic).
    let nodes = make_data::scene_nodes();
    let mut placed: Vec<(usize, DMat4)> = Vec::new();
    let mut stack = vec![(0usize, DMat4::IDENTITY)];
    while let Some((n, parent)) = stack.pop() {
        let world = parent * nodes[n].xform.matrix();
        if let Some(mesh) = nodes[n].mesh {
            placed.push((mesh, world));
        }
        stack.extend(nodes[n].children.iter().map(|&c| (c, world)));
    }
    let (strip, bottom, top, _line) = make_data::prism_index_lists();
    let box_tris = 12;
    let prism_tris = (strip.len() - 2) + (bottom.len() - 2) + (top.len() - 2);
    let h = Vec3::from_array(make_data::BOX_HALF).as_dvec3();
    let box_volume = 8.0 * h.x * h.y * h.z;
    // A regular octagon of circumradius R has area 2 sqrt(2) R^2.
    let prism_volume =
        2.0 * 2f64.sqrt() * make_data::PRISM_RADIUS.powi(2) * 2.0 * make_data::PRISM_HALF_HEIGHT;
    let local = |mesh: usize| {
        if mesh == 0 {
            (box_tris, box_volume)
        } else {
            (prism_tris, prism_volume)
        }
    };

    let want_tris: usize = placed.iter().map(|(k, _)| local(*k).0).sum();
    assert_eq!(m.num_triangles(), want_tris);
    assert_eq!(report.instances, placed.len());
    let mirrored = placed
        .iter()
        .filter(|(_, w)| DMat3::from_mat4(*w).determinant() < 0.0)
        .count();
    assert_eq!(
        mirrored, 2,
        "the scene is meant to hold two mirrored instances"
    );
    let prisms = placed.iter().filter(|(k, _)| *k == 1).count();
    assert_eq!(report.primitives, placed.len() - prisms + 3 * prisms);
    assert_eq!(
        report.skipped_primitives, prisms,
        "one line primitive per prism"
    );

    let t = Topology::compute(&m);
    assert!(t.watertight, "{t:?}");
    assert_eq!(t.components, placed.len());
    let mut want: Vec<f64> = placed
        .iter()
        .map(|(k, w)| DMat3::from_mat4(*w).determinant().abs() * local(*k).1)
        .collect();
    want.sort_by(f64::total_cmp);
    let got = component_volumes(&m);
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        // Positive: mirrored instances had their winding reversed. Equal up to f32 positions.
        assert!(
            *g > 0.0 && (g - w).abs() <= 1e-6 * w,
            "volumes {got:?}, expected {want:?}"
        );
    }

    // Bounds: every local corner through glam's world matrices.
    let prism_p = make_data::prism_positions();
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    for (k, w) in &placed {
        let corners: Vec<DVec3> = if *k == 0 {
            (0..8)
                .map(|i| {
                    DVec3::new(
                        if i & 1 == 1 { h.x } else { -h.x },
                        if i & 2 == 2 { h.y } else { -h.y },
                        if i & 4 == 4 { h.z } else { -h.z },
                    )
                })
                .collect()
        } else {
            prism_p
                .iter()
                .map(|p| Vec3::from_array(*p).as_dvec3())
                .collect()
        };
        for c in corners {
            let q = w.transform_point3(c);
            lo = lo.min(q);
            hi = hi.max(q);
        }
    }
    let b = m.bounds();
    assert!(
        (b.min.as_dvec3() - lo).abs().max_element() < 1e-6,
        "{b:?} vs {lo} {hi}"
    );
    assert!(
        (b.max.as_dvec3() - hi).abs().max_element() < 1e-6,
        "{b:?} vs {lo} {hi}"
    );
}
