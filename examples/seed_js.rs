//! The seed page's JavaScript program, written with sdfbake: one ray sphere-traced against two
//! blended spheres minus a box. Prints the line the seed's `console.log` prints.
//!
//! Run with `cargo run --example seed_js`.

use glam::Vec3;
use sdfbake::march::{MarchConfig, Ray, Trace, normal_tetrahedron, sphere_trace};
use sdfbake::sdf::{Sdf, SdfExt, cuboid, sphere};

/// The seed's `scene(p)`, composed the way it reads: two unit spheres at x = -0.8 and 0.8,
/// blended by `smin(k = 0.6)`, minus the box of half extents (0.6, 0.6, 2).
pub fn scene() -> impl Sdf {
    sphere(1.0)
        .translate(Vec3::new(-0.8, 0.0, 0.0))
        .smooth_union(sphere(1.0).translate(Vec3::new(0.8, 0.0, 0.0)), 0.6)
        .subtract(cuboid(Vec3::new(0.6, 0.6, 2.0)))
}

/// The seed's `rayMarch([-0.8, 0, -5], norm([0, 0, 1]))` with its defaults (eps 1e-3, far 50,
/// 128 steps: [`MarchConfig::SEED`]), and the normal at the hit.
pub fn seed_js_trace() -> (Trace, Option<Vec3>) {
    let s = scene();
    let ray = Ray::new(Vec3::new(-0.8, 0.0, -5.0), Vec3::new(0.0, 0.0, 1.0)).expect("unit z");
    let hit = sphere_trace(&s, &ray, &MarchConfig::SEED);
    let normal = hit.hit_t().map(|t| normal_tetrahedron(&s, ray.at(t), 5e-4));
    (hit, normal)
}

/// The line the seed prints: `hit at t=4.000 in 2 steps` (or `miss`).
pub fn seed_js_line() -> String {
    let (hit, _) = seed_js_trace();
    match hit.hit_t() {
        // JavaScript's toFixed(3) and Rust's {:.3} both round to three decimals.
        Some(t) => format!("hit at t={t:.3} in {} steps", hit.steps),
        None => "miss".to_string(),
    }
}

fn main() {
    println!("{}", seed_js_line());
}
