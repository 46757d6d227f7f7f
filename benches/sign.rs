//! Sign-method costs and failure modes (issue 3): for each `SignMethod`, the cost per point of a
//! signed query and how often its sign disagrees with the exact generalized winding number
//! (`w > 0.5`), on closed, inverted, open, messy, overlapping and double-sided corpus meshes.
//! Run with `cargo bench --bench sign`.
//!
//! Cases are `sign/<mesh>/<method>/<points>`. Two point sets per mesh, from fixed seeds:
//! **uniform** in the bounding box grown by 10% of its extent on every side, and **near**: a
//! point uniform on the surface plus an offset uniform in a cube of half side 1% of the box
//! diagonal. The reference is `MeshSdf::winding_number_exact` on the orientation-repaired mesh
//! (the mesh every method queries), evaluated in parallel; it costs O(triangles) per point, so
//! the uniform set has `min(100,000, SDFBAKE_SIGN_BUDGET / triangles)` points (budget 1e9
//! triangle-point pairs, about 30 s on two cores at 60 ns per triangle and point) and the near set a quarter of that. Each
//! method's cost is the wall time of `query_batch` (closest point and sign) over the uniform set,
//! given per point over all threads; setup is `MeshSdf::new` with that method.
//!
//! Disagreements are split into **near** (within 1% of the diagonal of the surface) and **far**,
//! and into **fractional** (the exact winding number is between 0.25 and 0.75, where the inside
//! is ill-defined: holes, sheets) and **integral** (a clear inside or outside that the method got
//! wrong).

mod common;

use common::*;
use glam::Vec3;
use rayon::prelude::*;
use sdfbake::query::{MeshSdf, SignMethod};

const MESHES: &[(&str, &str)] = &[
    ("spot.obj", "closed"),
    ("armadillo.obj", "closed"),
    ("horse.obj", "inverted"),
    ("stanford-bunny.obj", "open"),
    ("teapot.obj", "open"),
    ("suzanne.obj", "open"),
    ("beetle.obj", "messy"),
    ("featuretype.obj", "cracked"),
    ("2CylinderEngine.glb", "messy"),
    ("CesiumMilkTruck.glb", "open"),
    ("cycloidal.obj", "overlapping"),
    ("chair_model.obj", "double-sided"),
];
const SEED: u64 = 0x5DFB_A4E0_0005;
const METHODS: [SignMethod; 3] = [
    SignMethod::FastWinding,
    SignMethod::PseudoNormal,
    SignMethod::RayParity,
];

/// Disagreement counts of one method on one point set.
#[derive(Default)]
struct Tally {
    wrong: usize,
    near: usize,
    fractional: usize,
}

fn tally(d: &[f32], w_exact: &[f64], near_dist: f32) -> Tally {
    let mut t = Tally::default();
    for (&x, &w) in d.iter().zip(w_exact) {
        if (x < 0.0) != (w > 0.5) {
            t.wrong += 1;
            if x.abs() < near_dist {
                t.near += 1;
            }
            if (0.25..=0.75).contains(&w) {
                t.fractional += 1;
            }
        }
    }
    t
}

fn main() {
    print_header("sign-method bench (issue 3)");
    let Some(dir) = corpus_dir() else { return };
    let budget: f64 = env_num("SDFBAKE_SIGN_BUDGET", 1e9);
    println!(
        "reference: exact winding number > 0.5 on the orientation-repaired mesh; uniform set min(100000, {budget:.0e} / triangles) points, near set a quarter of it\n"
    );
    println!(
        "| case | kind | tris | points | setup ms | us/point (wall, all threads) | uniform: disagree | rate | near/far | fractional | near-surface set: disagree | rate |"
    );
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |");
    for &(name, kind) in MESHES {
        let Some(mesh) = load_corpus(&dir, name) else {
            continue;
        };
        let tris = mesh.num_triangles();
        let n = ((budget / tris as f64) as usize).clamp(1000, 100_000);
        let n_near = (n / 4).max(250);
        let bounds = mesh.bounds();
        let diag = bounds.diagonal();
        let uniform = uniform_points(padded_box(bounds, 0.1), n, SEED);
        let near = near_surface_points(&mesh, n_near, 0.01 * diag, SEED + 1);

        // Reference, in parallel over points (the exact winding number is a plain loop).
        let reference = MeshSdf::new(&mesh, SignMethod::Winding);
        let exact = |pts: &[Vec3]| -> Vec<f64> {
            pts.par_iter()
                .map(|&p| reference.winding_number_exact(p))
                .collect()
        };
        let (t_ref, w_uniform) = timed(|| exact(&uniform));
        let w_near = exact(&near);
        let inside = w_uniform.iter().filter(|&&w| w > 0.5).count();
        let frac = w_uniform
            .iter()
            .filter(|&&w| (0.25..=0.75).contains(&w))
            .count();
        println!(
            "| sign/{name}/winding/{n} | {kind} | {tris} | {n} | - | {:.1} | reference | {:.1}% inside | | {frac} points fractional | | |",
            t_ref / n as f64 * 1e6,
            100.0 * inside as f64 / n as f64
        );
        for method in METHODS {
            let (t_setup, sdf) = timed(|| MeshSdf::new(&mesh, method));
            let mut d = vec![0.0f32; n];
            let mut w = vec![0.0f32; n];
            let want_w = method == SignMethod::FastWinding;
            sdf.query_batch(&uniform[..n.min(1000)], &mut d[..n.min(1000)], None);
            let (t, ()) = timed(|| {
                sdf.query_batch(&uniform, &mut d, want_w.then_some(&mut w[..]));
            });
            let u = tally(&d, &w_uniform, 0.01 * diag);
            let mut dn = vec![0.0f32; n_near];
            sdf.query_batch(&near, &mut dn, None);
            let v = tally(&dn, &w_near, 0.01 * diag);
            println!(
                "| sign/{name}/{}/{n} | {kind} | {tris} | {n} | {:.1} | {:.3} | {} | {:.4}% | {}/{} | {} | {} of {n_near} | {:.4}% |",
                method.name(),
                t_setup * 1e3,
                t / n as f64 * 1e6,
                u.wrong,
                100.0 * u.wrong as f64 / n as f64,
                u.near,
                u.wrong - u.near,
                u.fractional,
                v.wrong,
                100.0 * v.wrong as f64 / n_near as f64
            );
            if want_w {
                let max_dw = w
                    .iter()
                    .zip(&w_uniform)
                    .map(|(&a, &b)| (f64::from(a) - b).abs())
                    .fold(0.0f64, f64::max);
                println!("  fast-winding: max |w_fast - w_exact| on the uniform set {max_dw:.2e}");
            }
        }
    }
}
