//! Render benchmark: primary rays per second and mean steps for each marching method on baked
//! grids, at 1024x1024. Run with `cargo bench --bench render`.
//!
//! Cases are `render/<case>/<method>/<width>x<height>`. Each case is a grid plus a view:
//! analytic scenes baked with `bake_field` at 256 samples on the longest axis, and the issue's
//! target case, armadillo.obj baked with `bake_mesh` at 256 samples on its longest axis
//! ([`mesh_cases`]; skipped when `../shared/meshes` is absent). Environment:
//! `SDFBAKE_BENCH_RES` (grid samples on the longest axis, default 256), `SDFBAKE_BENCH_SIZE`
//! (image side, default 1024), `SDFBAKE_BENCH_RUNS` (timed runs per case, best kept, default 3).
//! Only primary rays are timed (no shading), with rayon's default thread count.

use std::time::Instant;

use sdfbake::bake::{bake_field, bake_mesh};
use sdfbake::grid::GridSpec;
use sdfbake::march::Method;
use sdfbake::mesh;
use sdfbake::query::{MeshSdf, SignOptions};
use sdfbake::render::{Camera, Field, RenderConfig, render};
use sdfbake::sdf::scenes::{self, SceneView};

/// One benchmark case: a field to march and the view to render it from.
struct Case {
    name: String,
    field: Field,
    view: SceneView,
}

fn env_u32(name: &str, default: u32) -> u32 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Named analytic scenes baked into dense grids (the grid is what DDA needs; all methods march
/// the same grid).
fn analytic_cases(res: u32) -> Vec<Case> {
    ["seed", "csg"]
        .iter()
        .map(|&n| {
            let s = scenes::scene(n).expect("built-in scene");
            let spec = GridSpec::from_bounds_res(s.sdf.bounds().expect("bounded"), res, 2.0)
                .expect("valid spec");
            let t0 = Instant::now();
            let grid = bake_field(s.sdf.as_ref(), &spec, None);
            eprintln!(
                "bake/{n}/{}x{}x{}: {:.2} s",
                spec.dims.x,
                spec.dims.y,
                spec.dims.z,
                t0.elapsed().as_secs_f64()
            );
            Case {
                name: format!("{n}-grid{res}"),
                field: Field::Grid(Box::new(grid)),
                view: s.view,
            }
        })
        .collect()
}

/// Mesh cases: the baked armadillo (`../shared/meshes/armadillo.obj`, skipped with a
/// message when absent), `bake_mesh` with the default sign method at `res` samples on the
/// longest axis and 2 voxels of padding, viewed from `Field::default_view()`.
fn mesh_cases(res: u32) -> Vec<Case> {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes/armadillo.obj");
    if !path.is_file() {
        println!("SKIP: ../shared/meshes/armadillo.obj not found; no armadillo case");
        return Vec::new();
    }
    let (mesh, _) = mesh::load(&path).expect("armadillo loads");
    let sdf = MeshSdf::with_options(&mesh, SignOptions::default());
    let spec = GridSpec::from_bounds_res(mesh.bounds(), res, 2.0).expect("valid spec");
    let t0 = Instant::now();
    let (grid, _) = bake_mesh(&sdf, &spec, None);
    eprintln!(
        "bake/armadillo.obj/{}x{}x{}: {:.2} s",
        spec.dims.x,
        spec.dims.y,
        spec.dims.z,
        t0.elapsed().as_secs_f64()
    );
    let field = Field::Grid(Box::new(grid));
    let view = field.default_view().expect("a grid is bounded");
    vec![Case {
        name: format!("armadillo-grid{res}"),
        field,
        view,
    }]
}

fn main() {
    let res = env_u32("SDFBAKE_BENCH_RES", 256);
    let side = env_u32("SDFBAKE_BENCH_SIZE", 1024);
    let runs = env_u32("SDFBAKE_BENCH_RUNS", 3).max(1);
    eprintln!(
        "render bench: {side}x{side} primary rays, grids of {res} samples on the longest axis, {} threads, best of {runs}",
        rayon::current_num_threads()
    );
    let mut cases = analytic_cases(res);
    cases.extend(mesh_cases(res));
    for case in &cases {
        let cam = Camera::pinhole(
            case.view.eye,
            case.view.target,
            case.view.up,
            case.view.fov_degrees,
        )
        .expect("valid view");
        let cfg = RenderConfig {
            width: side,
            height: side,
            march: case.field.march_config(case.view.eye),
            shading: None,
            normals: None,
        };
        for method in [Method::Sphere, Method::Enhanced, Method::Dda] {
            let marcher = case
                .field
                .marcher(method)
                .expect("grid supports every method");
            // Warm-up (page in the grid, spin up the pool).
            let _ = render(
                &marcher,
                &cam,
                &RenderConfig {
                    width: 128,
                    height: 128,
                    ..cfg
                },
            );
            let mut best = f64::INFINITY;
            let mut stats = None;
            for _ in 0..runs {
                let t0 = Instant::now();
                let frame = render(&marcher, &cam, &cfg);
                best = best.min(t0.elapsed().as_secs_f64());
                stats = Some(frame.stats);
            }
            let s = stats.expect("at least one run");
            println!(
                "render/{}/{}/{side}x{side}: {:.2} M rays/s, mean {:.2} steps (max {}), {} hits, {} capped, {:.3} s",
                case.name,
                method.name(),
                s.rays as f64 / best / 1e6,
                s.mean_steps(),
                s.max_steps,
                s.hits,
                s.capped,
                best
            );
        }
    }
    // For scale: the analytic seed scene itself, sphere-traced (no grid).
    let s = scenes::scene("seed").expect("built-in");
    let field = Field::Analytic {
        sdf: s.sdf,
        view: Some(s.view),
    };
    let cam = Camera::pinhole(s.view.eye, s.view.target, s.view.up, s.view.fov_degrees)
        .expect("valid view");
    let cfg = RenderConfig {
        width: side,
        height: side,
        march: field.march_config(s.view.eye),
        shading: None,
        normals: None,
    };
    let marcher = field.marcher(Method::Sphere).expect("sphere tracing");
    let t0 = Instant::now();
    let frame = render(&marcher, &cam, &cfg);
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "render/seed-analytic/sphere/{side}x{side}: {:.2} M rays/s, mean {:.2} steps, {:.3} s",
        frame.stats.rays as f64 / secs / 1e6,
        frame.stats.mean_steps(),
        secs
    );
}
