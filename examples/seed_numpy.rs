//! The seed page's NumPy program, written with sdfbake: a 128x128 bundle of parallel rays along
//! +z through the seed's scene. Prints the line the seed's `print` prints.
//!
//! Run with `cargo run --example seed_numpy`.

use glam::Vec3;
use sdfbake::march::{MarchConfig, Marcher};
use sdfbake::render::{Camera, Frame, RenderConfig, render};
use sdfbake::sdf::{Sdf, SdfExt, cuboid, sphere};

/// Rays per side of the bundle.
pub const N: u32 = 128;

/// The seed's `scene(p)`: two blended unit spheres minus a box.
pub fn scene() -> impl Sdf {
    sphere(1.0)
        .translate(Vec3::new(-0.8, 0.0, 0.0))
        .smooth_union(sphere(1.0).translate(Vec3::new(0.8, 0.0, 0.0)), 0.6)
        .subtract(cuboid(Vec3::new(0.6, 0.6, 2.0)))
}

/// The seed's ray bundle: origins on `np.linspace(-2, 2, 128)` squared at z = -5, all along +z.
/// An orthographic camera puts pixel centres at `(i + 0.5) / N` of its height `H` from the
/// edge; `H = 4 N / (N - 1)` makes them land on the linspace points `-2 + 4 i / (N - 1)`.
pub fn camera() -> Camera {
    let height = 4.0 * N as f32 / (N - 1) as f32;
    Camera::orthographic(Vec3::new(0.0, 0.0, -5.0), Vec3::ZERO, Vec3::Y, height)
        .expect("valid camera")
}

/// Marches the bundle with the seed's settings (eps 1e-3, far 50, 128 steps).
pub fn seed_numpy_frame() -> Frame {
    let s = scene();
    let cfg = RenderConfig {
        width: N,
        height: N,
        march: MarchConfig::SEED,
        shading: None,
        normals: None,
    };
    render(&Marcher::Sphere(&s), &camera(), &cfg)
}

/// The line the seed prints: `rays that hit: H / 16384`.
///
/// The seed counts `t < 50`, not hits: besides the rays that reached `d < eps`, that includes the
/// rays still marching when the 128 steps ran out short of `far` (grazing the blob's silhouette).
/// sdfbake reports those as capped ([`sdfbake::render::RenderStats::capped`]); to print the seed's
/// line this counts what the seed counts.
pub fn seed_numpy_line() -> String {
    let f = seed_numpy_frame();
    let counted = f
        .traces
        .iter()
        .filter(|t| t.t < MarchConfig::SEED.far)
        .count();
    format!("rays that hit: {counted} / {}", f.traces.len())
}

fn main() {
    println!("{}", seed_numpy_line());
}
