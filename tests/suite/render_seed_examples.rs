//! The two seed programs rewritten with sdfbake (`examples/seed_js.rs`, `examples/seed_numpy.rs`)
//! print what the seed's own programs print, and agree with analytic oracles.

#[path = "../../examples/seed_js.rs"]
#[allow(dead_code)]
mod seed_js;
#[path = "../../examples/seed_numpy.rs"]
#[allow(dead_code)]
mod seed_numpy;

use glam::Vec3;
use sdfbake::march::{MarchConfig, TraceKind};

// These two strings are the seed programs' own output, obtained by running them: the page's
// JavaScript under node 20.20 and its Python under CPython 3 with NumPy 2.4.6 (which is f64
// throughout; a float32 rerun of it prints the same count). They are the specification the
// examples reproduce, not numbers read off sdfbake.
const SEED_JS_OUTPUT: &str = "hit at t=4.000 in 2 steps";
const SEED_NUMPY_OUTPUT: &str = "rays that hit: 4708 / 16384";

#[test]
fn seed_js_example_prints_the_seed_line() {
    assert_eq!(seed_js::seed_js_line(), SEED_JS_OUTPUT);
}

#[test]
fn seed_js_hit_is_the_analytic_sphere_hit() {
    // The ray x = -0.8, y = 0 passes through the centre of the left sphere, meeting it at
    // z = -1 (t = 4). There the right sphere is sqrt(1.6^2 + 1) - 1 = 0.887 away, more than the
    // blend k = 0.6, so smin is exactly the left sphere; the box (|x| <= 0.6) is not reached.
    let (hit, normal) = seed_js::seed_js_trace();
    let t = hit.hit_t().expect("the seed ray hits");
    let eps = MarchConfig::SEED.eps;
    assert!(t <= 4.0 + 1e-6 && 4.0 - t < eps, "t = {t}");
    // Head-on at the sphere's pole: the normal points back along the ray.
    let n = normal.unwrap();
    assert!(
        (n - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-3,
        "normal {n}"
    );
}

#[test]
fn seed_numpy_example_prints_the_seed_line() {
    assert_eq!(seed_numpy::seed_numpy_line(), SEED_NUMPY_OUTPUT);
}

/// The seed's blob at z = 0, in f64: the minimum of the blob along a ray parallel to z (both
/// sphere distances grow with |z| and smin is non-decreasing in each argument).
fn blob_at_z0(x: f64, y: f64) -> f64 {
    let s1 = ((x + 0.8).powi(2) + y * y).sqrt() - 1.0;
    let s2 = ((x - 0.8).powi(2) + y * y).sqrt() - 1.0;
    let k = 0.6;
    let h = (k - (s1 - s2).abs()).max(0.0) / k;
    s1.min(s2) - h * h * k * 0.25
}

#[test]
fn seed_numpy_bundle_agrees_with_the_analytic_silhouette() {
    let frame = seed_numpy::seed_numpy_frame();
    let cam = seed_numpy::camera();
    let n = seed_numpy::N;
    let eps = MarchConfig::SEED.eps as f64;
    // Oracle: outside the tunnel (|x| or |y| >= 0.6, where the box is never entered) the minimum
    // of the scene along the ray is the blob at z = 0, so a ray must reach the surface if that is
    // negative and cannot hit if it is at least eps. Inside the tunnel the walls are more than
    // eps away for every ray of this bundle (nearest: |x| = 0.583), so no ray there hits.
    let (mut must, mut may) = (0, 0);
    let mut linspace_err = 0.0f32;
    for j in 0..n {
        for i in 0..n {
            let r = cam.pixel_ray(i, j, n, n);
            let o = r.origin;
            // The bundle is the seed's linspace grid (in some order).
            let g = |v: f32| (v + 2.0) * (n - 1) as f32 / 4.0;
            linspace_err = linspace_err.max((g(o.x) - g(o.x).round()).abs());
            linspace_err = linspace_err.max((g(o.y) - g(o.y).round()).abs());
            let (x, y) = (o.x as f64, o.y as f64);
            let in_tunnel = x.abs() < 0.6 && y.abs() < 0.6;
            let b = blob_at_z0(x, y);
            let tr = frame.traces[(j * n + i) as usize];
            if in_tunnel || b >= eps {
                assert_ne!(tr.kind, TraceKind::Hit, "ray at ({x}, {y}) cannot hit");
            } else {
                may += 1;
                if b < 0.0 {
                    must += 1;
                    assert_ne!(tr.kind, TraceKind::Miss, "ray at ({x}, {y}) must not miss");
                }
            }
        }
    }
    assert!(
        linspace_err < 1e-3,
        "bundle is off the linspace grid by {linspace_err}"
    );
    let s = frame.stats;
    assert!(
        must as u64 <= s.hits + s.capped && s.hits <= may,
        "{must} <= {s:?} <= {may}"
    );
    // The seed's count is hits plus the capped rays that stopped short of far.
    let capped_short = frame
        .traces
        .iter()
        .filter(|t| t.kind == TraceKind::Capped && t.t < MarchConfig::SEED.far)
        .count() as u64;
    let printed: u64 = SEED_NUMPY_OUTPUT
        .trim_start_matches("rays that hit: ")
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(s.hits + capped_short, printed);
}
