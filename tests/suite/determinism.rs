//! Determinism: bakes (every sign method, closed / open / overlapping meshes, so every sign
//! path) and renders (sphere, enhanced and DDA marching, shaded, of analytic fields and of
//! grids) are bit-identical for 1, 2 and 3 threads and across two runs; and the files the
//! binary writes (`bake` in every format, `render` PNG and EXR, `query`, `eval` output) are
//! byte-identical whatever `--threads` or `RAYON_NUM_THREADS` says.

use crate::common;

use std::path::Path;
use std::process::Command;

use glam::Vec3;
use sdfbake::bake::bake_mesh;
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::march::Method;
use sdfbake::mesh::TriMesh;
use sdfbake::mesh::shapes::icosphere;
use sdfbake::query::{MeshSdf, SignMethod};
use sdfbake::render::{Camera, Field, Frame, RenderConfig, ShadeConfig, Shadows, render};
use sdfbake::sdf::scenes;

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Closed (regions path), open (lattice path) and overlapping meshes.
fn meshes() -> Vec<(&'static str, TriMesh)> {
    let (torus, _) = sdfbake::mesh::load(common::data_dir().join("torus.obj")).unwrap();
    let ball = icosphere(1.0, 3).unwrap();
    let open = TriMesh::new(
        ball.positions().to_vec(),
        (0..ball.num_triangles())
            .filter(|&t| ball.triangle(t).iter().map(|p| p.y).sum::<f32>() < 1.5)
            .map(|t| ball.triangles()[t])
            .collect(),
    )
    .unwrap();
    let other = ball.map_positions(|p| p * 0.7 + Vec3::X * 0.8).unwrap();
    let overlap = TriMesh::concat(&[&ball, &other]).unwrap();
    vec![
        ("torus", torus),
        ("open sphere", open),
        ("overlapping spheres", overlap),
    ]
}

#[test]
fn bakes_are_bit_identical_for_any_thread_count_and_across_runs() {
    for (name, m) in meshes() {
        let spec = GridSpec::from_bounds_res(m.bounds(), 28, 2.0).unwrap();
        for method in SignMethod::ALL {
            let sdf = MeshSdf::new(&m, method);
            let reference = bits(pool(1).install(|| bake_mesh(&sdf, &spec, None)).0.values());
            for threads in [2, 3, 1] {
                // A fresh MeshSdf each run: preparation (orientation repair, BVH, winding
                // moments) must be deterministic too.
                let again = MeshSdf::new(&m, method);
                let got = bits(
                    pool(threads)
                        .install(|| bake_mesh(&again, &spec, None))
                        .0
                        .values(),
                );
                assert!(
                    got == reference,
                    "{name}, {method}: {threads} threads bake differently"
                );
            }
            // Batch queries likewise.
            let pts: Vec<Vec3> = (0..500)
                .map(|k| {
                    let a = k as f32 * 0.61;
                    Vec3::new(a.sin(), (a * 1.7).cos(), (a * 0.3).sin()) * 1.6
                })
                .collect();
            let query = |threads: usize| {
                let mut d = vec![0.0f32; pts.len()];
                let mut w = vec![0.0f32; pts.len()];
                pool(threads).install(|| sdf.query_batch(&pts, &mut d, Some(&mut w)));
                (bits(&d), bits(&w))
            };
            assert!(query(1) == query(3), "{name}, {method}: queries differ");
        }
    }
}

/// A frame as bits: (kind, t, steps) per trace, then normals, then colours.
type FrameBits = (Vec<(u32, u32, u32)>, Vec<[u32; 3]>, Vec<[u32; 3]>);

fn frame_bits(f: &Frame) -> FrameBits {
    let v3 = |v: &Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    (
        f.traces
            .iter()
            .map(|t| (t.kind as u32, t.t.to_bits(), t.steps))
            .collect(),
        f.normals.iter().map(v3).collect(),
        f.shaded.iter().map(v3).collect(),
    )
}

#[test]
fn renders_are_bit_identical_for_any_thread_count_and_across_runs() {
    // An analytic scene, the same scene baked, and a mesh bake; shaded with soft shadows and
    // ambient occlusion, which march many secondary rays per pixel.
    let seed = scenes::scene("seed").unwrap();
    let analytic = || Field::Analytic {
        sdf: scenes::scene("seed").unwrap().sdf,
        view: Some(seed.view),
    };
    let (bunny, _) = sdfbake::mesh::load(common::data_dir().join("bunny.obj")).unwrap();
    let bunny_sdf = MeshSdf::new(&bunny, SignMethod::FastWinding);
    let bunny_grid: DenseGrid = bake_mesh(
        &bunny_sdf,
        &GridSpec::from_bounds_res(bunny.bounds(), 40, 2.0).unwrap(),
        None,
    )
    .0;
    let fields: Vec<(&str, Field)> = vec![
        ("seed analytic", analytic()),
        ("seed baked", analytic().baked(36).unwrap()),
        ("bunny grid", Field::Grid(Box::new(bunny_grid))),
    ];
    for (name, field) in &fields {
        let v = field.default_view().unwrap();
        let cam = Camera::pinhole(v.eye, v.target, v.up, v.fov_degrees).unwrap();
        let mut shading = ShadeConfig::headlight(
            cam.right,
            cam.up,
            cam.forward,
            field.scale(),
            field.normal_h(),
        );
        shading.shadows = Shadows::Soft { k: 12.0 };
        shading.ambient_occlusion = true;
        let cfg = RenderConfig {
            width: 45, // not a multiple of the tile size
            height: 29,
            march: field.march_config(v.eye),
            shading: Some(shading),
            normals: None,
        };
        for method in [Method::Sphere, Method::Enhanced, Method::Dda] {
            let Ok(m) = field.marcher(method) else {
                continue; // DDA of the analytic field: refused, see render_frame.rs
            };
            let reference = frame_bits(&pool(1).install(|| render(&m, &cam, &cfg)));
            assert!(
                reference.0.iter().any(|t| t.0 == 0),
                "{name}: no hit at all"
            );
            for threads in [3, 2, 1] {
                let got = frame_bits(&pool(threads).install(|| render(&m, &cam, &cfg)));
                assert!(
                    got == reference,
                    "{name}, {method:?}: {threads} threads differ"
                );
            }
        }
    }
}

fn sdfbake(args: &[&str], threads: usize) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .expect("run sdfbake");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn files_the_binary_writes_are_byte_identical_for_any_thread_count() {
    let dir = common::TempDir::new("determinism-cli");
    let d = dir.path();
    let bunny = common::data_dir().join("bunny.obj");
    let b = bunny.to_str().unwrap();
    // bake: every format, every sign method, --threads 1 against 2 (and the environment's
    // thread count against both).
    for method in ["fast-winding", "winding", "pseudo-normal", "ray-parity"] {
        let res = if method == "winding" { "16" } else { "32" };
        for ext in ["sdfb", "npy", "exr"] {
            let mut outs = Vec::new();
            for threads in ["1", "2"] {
                let o = d.join(format!("{method}-{threads}.{ext}"));
                let os = o.to_str().unwrap();
                sdfbake(
                    &[
                        "bake",
                        b,
                        "-o",
                        os,
                        "--res",
                        res,
                        "--sign",
                        method,
                        "--threads",
                        threads,
                    ],
                    2,
                );
                let mut bytes = read(&o);
                if ext == "npy" {
                    bytes.extend(read(&sdfbake::grid::io::npy::sidecar_path(&o)));
                }
                outs.push(bytes);
            }
            assert!(
                outs[0] == outs[1],
                "bake {method} .{ext}: 1 and 2 threads differ"
            );
        }
    }
    // render: PNG and EXR, every method, 1 against 2 threads.
    for method in ["sphere", "enhanced", "dda"] {
        for ext in ["png", "exr"] {
            let mut outs = Vec::new();
            for threads in [1, 2] {
                let o = d.join(format!("r-{method}-{threads}.{ext}"));
                let args = [
                    "render",
                    "scene:seed",
                    "-o",
                    o.to_str().unwrap(),
                    "--size",
                    "40x30",
                    "--method",
                    method,
                    "--res",
                    "32",
                ];
                sdfbake(&args, threads);
                outs.push(read(&o));
            }
            assert!(
                outs[0] == outs[1],
                "render {method} .{ext}: 1 and 2 threads differ"
            );
        }
    }
    // query and eval.
    let pts = d.join("pts.npy");
    let v: Vec<f32> = (0..300).map(|k| ((k as f32) * 0.37).sin() * 0.2).collect();
    sdfbake::grid::io::npy::write_npy(&pts, &[100, 3], &v, sdfbake::grid::io::ValueType::F32)
        .unwrap();
    let mut q = Vec::new();
    for threads in [1, 2] {
        let o = d.join(format!("q{threads}.npy"));
        let w = d.join(format!("w{threads}.npy"));
        sdfbake(
            &[
                "query",
                b,
                "--points",
                pts.to_str().unwrap(),
                "-o",
                o.to_str().unwrap(),
                "--winding",
                w.to_str().unwrap(),
            ],
            threads,
        );
        q.push((read(&o), read(&w)));
    }
    assert!(q[0] == q[1], "query: 1 and 2 threads differ");
    let grid = d.join("fast-winding-1.sdfb");
    let eval: Vec<Vec<u8>> = [1, 2]
        .iter()
        .map(|&t| {
            sdfbake(
                &[
                    "eval",
                    grid.to_str().unwrap(),
                    "--reference",
                    b,
                    "--samples",
                    "3000",
                    "--json",
                ],
                t,
            )
            .stdout
        })
        .collect();
    assert!(eval[0] == eval[1], "eval: 1 and 2 threads differ");
}
