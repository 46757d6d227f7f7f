//! STL and PLY input against OBJ: every OBJ of `data/` and of the corpus (up to 1 MB) is
//! written here as binary STL (plain and with a header starting with "solid"), ASCII STL, ASCII
//! PLY and both binary PLY byte orders, by small writers in this file; `sdfbake info --json`
//! of each must report the OBJ's triangles, bounds and topology. Hostile STL and PLY files
//! (truncated, huge counts, NaN, bad index) exit with code 2 and name the file; `render`,
//! `bake`, `query`, `eval` and `sweep` read STL/PLY and refuse other extensions by name.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sdfbake::mesh::{self, TriMesh};
use serde_json::Value;

fn sdfbake(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .output()
        .expect("run sdfbake")
}

fn info_json(path: &Path) -> Value {
    let out = sdfbake(&["info", path.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

// --------------------------------------------------------------------------- the writers

fn corners(m: &TriMesh) -> impl Iterator<Item = [glam::Vec3; 3]> + '_ {
    (0..m.num_triangles()).map(|t| m.triangle(t))
}

fn stl_binary(m: &TriMesh, header: &str) -> Vec<u8> {
    let mut b = vec![b' '; 80];
    b[..header.len()].copy_from_slice(header.as_bytes());
    b.extend((m.num_triangles() as u32).to_le_bytes());
    for tri in corners(m) {
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or_zero();
        for v in std::iter::once(n).chain(tri) {
            for c in v.to_array() {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

fn stl_ascii(m: &TriMesh) -> Vec<u8> {
    // `{}` prints the shortest decimal that reads back as the same f32.
    let mut s = String::from("solid test\n");
    for tri in corners(m) {
        s += "facet normal 0 0 0\n outer loop\n";
        for p in tri {
            s += &format!("  vertex {} {} {}\n", p.x, p.y, p.z);
        }
        s += " endloop\nendfacet\n";
    }
    s += "endsolid test\n";
    s.into_bytes()
}

/// A PLY with a colour per vertex and a flag per face (skipped by the reader) and an extra
/// element, so "other properties are skipped" is exercised too.
fn ply(m: &TriMesh, format: &str) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat {format} 1.0\ncomment written by tests/mesh_stl_ply.rs\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nelement face {}\nproperty list uchar int vertex_indices\n\
         property short flags\nelement material 1\nproperty double shine\nend_header\n",
        m.num_vertices(),
        m.num_triangles()
    )
    .into_bytes();
    let big = format == "binary_big_endian";
    let put = |b: &mut Vec<u8>, le: &[u8]| {
        let mut v = le.to_vec();
        if big {
            v.reverse();
        }
        b.extend(v);
    };
    if format == "ascii" {
        let mut s = String::new();
        for p in m.positions() {
            s += &format!("{} {} {} 7\n", p.x, p.y, p.z);
        }
        for t in m.triangles() {
            s += &format!("3 {} {} {} -1\n", t[0], t[1], t[2]);
        }
        s += "0.5\n";
        b.extend(s.bytes());
        return b;
    }
    for p in m.positions() {
        for c in p.to_array() {
            put(&mut b, &c.to_le_bytes());
        }
        b.push(7);
    }
    for t in m.triangles() {
        b.push(3);
        for &v in t {
            put(&mut b, &(v as i32).to_le_bytes());
        }
        put(&mut b, &(-1i16).to_le_bytes());
    }
    put(&mut b, &0.5f64.to_le_bytes());
    b
}

// ----------------------------------------------------------------------------- the checks

/// The OBJ files to convert: `data/*.obj` always, and the corpus OBJs up to 1 MB.
fn objs() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(common::data_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .collect();
    if let Some(dir) = common::corpus_dir() {
        v.extend(
            std::fs::read_dir(dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| {
                    p.extension().is_some_and(|e| e == "obj")
                        && std::fs::metadata(p).unwrap().len() <= 1 << 20
                }),
        );
    }
    v.sort();
    v
}

/// Fields of `info --json` that must be equal for the OBJ and every conversion. `vertices`
/// is not among them for STL (which has no indices: it is the OBJ's `welded_vertices` once the
/// unused vertices are gone), nor `format`, `file`, `primitives` (OBJ polygons vs triangles),
/// `polygons_triangulated`, `notes` and `load_seconds`.
const SAME: &[&str] = &[
    "triangles",
    "welded_vertices",
    "bbox_min",
    "bbox_max",
    "watertight",
    "boundary_edges",
    "nonmanifold_edges",
    "misoriented_edges",
    "unbalanced_edges",
    "components",
    "degenerate_triangles",
    "degenerate_index_triangles",
    "duplicate_triangles",
    "euler_characteristic",
    "genus",
    "signed_volume",
    "surface_area",
];

#[test]
fn info_of_stl_and_ply_conversions_matches_the_obj() {
    let dir = common::TempDir::new("stl-ply");
    let files = objs();
    assert!(files.len() >= 5, "data/ has OBJ files: {files:?}");
    for obj in &files {
        let (m, _) = mesh::load(obj).unwrap();
        let want = info_json(obj);
        let stem = obj.file_stem().unwrap().to_str().unwrap();
        let variants: [(&str, Vec<u8>); 6] = [
            ("bin.stl", stl_binary(&m, "binary STL from sdfbake tests")),
            ("solid.stl", stl_binary(&m, "solid but binary")),
            ("ascii.stl", stl_ascii(&m)),
            ("ascii.ply", ply(&m, "ascii")),
            ("le.ply", ply(&m, "binary_little_endian")),
            ("be.ply", ply(&m, "binary_big_endian")),
        ];
        for (suffix, bytes) in variants {
            let p = dir.write(&format!("{stem}.{suffix}"), &bytes);
            let got = info_json(&p);
            for k in SAME {
                assert_eq!(
                    got[k],
                    want[k],
                    "{}: '{k}' differs from {}",
                    p.display(),
                    obj.display()
                );
            }
            let format = if suffix.ends_with("stl") {
                "stl"
            } else {
                "ply"
            };
            assert_eq!(got["format"], format);
            if format == "ply" {
                // Indices kept: the same vertex list, used vertices or not.
                assert_eq!(got["vertices"], want["vertices"], "{}", p.display());
            } else {
                // STL welds bit-identical corners: at least the exactly welded count (which
                // also merges -0.0 with 0.0), at most the OBJ's vertices.
                let v = got["vertices"].as_u64().unwrap();
                assert!(
                    v >= want["welded_vertices"].as_u64().unwrap()
                        && v <= want["vertices"].as_u64().unwrap(),
                    "{}: {v} vertices",
                    p.display()
                );
            }
            // And the geometry itself, corner by corner.
            let (c, _) = mesh::load(&p).unwrap();
            assert!(
                corners(&c).eq(corners(&m)),
                "{}: corners differ",
                p.display()
            );
        }
    }
}

#[test]
fn ply_polygons_triangulate_like_obj() {
    // A concave pentagon (fan from 0 would leave the polygon) and a quad, as OBJ and as PLY.
    let dir = common::TempDir::new("ply-poly");
    let v = "0 0 0\n4 0 0\n4 4 0\n2 1 0\n0 4 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n";
    let obj: String =
        v.lines().map(|l| format!("v {l}\n")).collect::<String>() + "f 1 2 3 4 5\nf 6 7 8 9\n";
    let ply = format!(
        "ply\nformat ascii 1.0\nelement vertex 9\nproperty float x\nproperty float y\n\
         property float z\nelement face 2\nproperty list uchar uint vertex_index\nend_header\n\
         {v}5 0 1 2 3 4\n4 5 6 7 8\n"
    );
    let (a, ra) = mesh::load(dir.write("p.obj", obj)).unwrap();
    let (b, rb) = mesh::load(dir.write("p.ply", ply)).unwrap();
    assert_eq!(a.triangles(), b.triangles());
    assert_eq!(a.positions(), b.positions());
    assert_eq!(rb.polygons_triangulated, 2);
    assert_eq!(ra.polygons_triangulated, rb.polygons_triangulated);
    assert_eq!(ra.primitives, rb.primitives);
}

/// Runs `info` on `bytes` named `name` and checks exit code 2 and a message naming the file
/// and containing `what`.
fn refused(dir: &common::TempDir, name: &str, bytes: &[u8], what: &str) {
    let p = dir.write(name, bytes);
    let out = sdfbake(&["info", p.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert!(
        err.contains(name),
        "{name}: the error does not name the file: {err}"
    );
    assert!(err.contains(what), "{name}: expected '{what}' in: {err}");
    assert!(!err.contains("panicked"), "{name}: {err}");
}

#[test]
fn hostile_stl_and_ply_exit_2_naming_the_file() {
    let dir = common::TempDir::new("stl-ply-hostile");
    let (m, _) = mesh::load(common::data_dir().join("box.obj")).unwrap();
    let stl = stl_binary(&m, "");
    refused(
        &dir,
        "cut.stl",
        &stl[..stl.len() - 7],
        "truncated binary STL",
    );
    refused(&dir, "short.stl", &stl[..50], "too short");
    let mut huge = stl.clone();
    huge[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    refused(&dir, "huge.stl", &huge, "declares 4294967295 triangles");
    let mut nan = stl.clone();
    nan[84 + 50 + 12..84 + 50 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
    refused(&dir, "nan.stl", &nan, "facet 1 corner 0 has a NaN");
    let ascii = String::from_utf8(stl_ascii(&m)).unwrap();
    refused(
        &dir,
        "cut_ascii.stl",
        &ascii.as_bytes()[..ascii.len() / 2],
        "",
    );
    refused(
        &dir,
        "word.stl",
        ascii.replacen("vertex", "vortex", 1).as_bytes(),
        "line 4",
    );
    refused(&dir, "empty.stl", b"", "too short");

    let ply_le = ply(&m, "binary_little_endian");
    refused(
        &dir,
        "cut.ply",
        &ply_le[..ply_le.len() - 20],
        "truncated PLY data",
    );
    let ply_a = String::from_utf8(ply(&m, "ascii")).unwrap();
    let n = m.num_vertices();
    refused(
        &dir,
        "huge.ply",
        ply_a
            .replace(&format!("vertex {n}\n"), "vertex 99999999999\n")
            .as_bytes(),
        "truncated PLY data",
    );
    refused(
        &dir,
        "huge_bin.ply",
        &{
            let cut = ply_le.windows(10).position(|w| w == b"end_header").unwrap();
            let head = String::from_utf8(ply_le[..cut].to_vec()).unwrap();
            let mut b = head
                .replace(&format!("vertex {n}\n"), "vertex 4000000000\n")
                .into_bytes();
            b.extend(&ply_le[cut..]);
            b
        },
        "truncated PLY data",
    );
    let body = ply_a.find("end_header\n").unwrap() + 11;
    let (head, data) = ply_a.split_at(body);
    refused(
        &dir,
        "nan.ply",
        format!("{head}nan {}", data.split_once(' ').unwrap().1).as_bytes(),
        "vertex 0 has a NaN coordinate",
    );
    refused(
        &dir,
        "index.ply",
        ply_a
            .replace("\n3 0 ", &format!("\n3 {} ", n + 5))
            .as_bytes(),
        &format!("uses vertex {}", n + 5),
    );
    refused(
        &dir,
        "noheader.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\n",
        "end_header",
    );
    refused(&dir, "notply.ply", b"solid x\n", "not a PLY file");
}

#[test]
fn every_mesh_command_reads_stl_and_ply_and_refuses_other_extensions() {
    let dir = common::TempDir::new("stl-ply-cli");
    let (m, _) = mesh::load(common::data_dir().join("icosphere.obj")).unwrap();
    let stl = dir.write("s.stl", stl_binary(&m, "solid"));
    let ply = dir.write("s.ply", ply(&m, "binary_little_endian"));
    let fbx = dir.write("s.fbx", b"Kaydara FBX Binary  \0");
    let pts = dir.path().join("pts.npy");
    sdfbake::grid::io::npy::write_npy(
        &pts,
        &[2, 3],
        &[0.0, 0.0, 0.0, 2.0, 0.0, 0.0],
        sdfbake::grid::io::ValueType::F32,
    )
    .unwrap();
    let o = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let cases = |mesh: &str| -> Vec<Vec<String>> {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect();
        vec![
            s(&["bake", mesh, "--res", "12", "-o", &o("g.sdfb")]),
            s(&[
                "query",
                mesh,
                "--points",
                pts.to_str().unwrap(),
                "-o",
                &o("q.npy"),
            ]),
            s(&[
                "render",
                mesh,
                "--res",
                "12",
                "--size",
                "8x8",
                "-o",
                &o("r.png"),
            ]),
            s(&[
                "eval",
                &o("g.sdfb"),
                "--reference",
                mesh,
                "--samples",
                "200",
            ]),
            s(&[
                "sweep",
                mesh,
                "--res",
                "16",
                "--samples",
                "200",
                "-o",
                &o("sweep"),
            ]),
        ]
    };
    for mesh in [&stl, &ply] {
        for args in cases(mesh.to_str().unwrap()) {
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            let out = sdfbake(&a);
            assert!(
                out.status.success(),
                "{a:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
    // eval's GRID argument is a grid; its --reference is where a mesh goes.
    for args in cases(fbx.to_str().unwrap()) {
        if args[0] == "eval" {
            continue;
        }
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = sdfbake(&a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{a:?}: {err}");
        assert!(
            err.contains("unsupported mesh format .fbx (supported: .obj .gltf .glb .stl .ply)")
                && err.contains("s.fbx"),
            "{a:?}: {err}"
        );
    }
    let out = sdfbake(&["eval", &o("g.sdfb"), "--reference", fbx.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unsupported mesh format .fbx"));
}
