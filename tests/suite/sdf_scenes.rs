//! Every built-in scene keeps the promises of the `Sdf` trait: its values change no faster than
//! its Lipschitz constant says, and its bounds hold every point where it is negative.

use crate::common;
use glam::Vec3;
use sdfbake::sdf::scenes::{SCENE_NAMES, scene};
use sdfbake::sdf::{Sdf, SdfExt, cuboid, sphere, torus};

fn check(name: &str, f: &dyn Sdf) {
    let mut rng = common::Rng::new(0xDEADBEEF);
    let l = f.lipschitz();
    let b = f.bounds();
    let mut negative = 0;
    for _ in 0..20_000 {
        let p = rng.v(4.0);
        let q = p + rng.v(0.2);
        let (fp, fq) = (f.distance(p), f.distance(q));
        assert!(
            (fp - fq).abs() <= l * (p - q).length() * (1.0 + 1e-4) + 1e-5,
            "{name}: |f({p}) - f({q})| = {} > {l} * {}",
            (fp - fq).abs(),
            (p - q).length()
        );
        if fp < 0.0 {
            negative += 1;
            if let Some(b) = b {
                assert!(
                    b.contains(p),
                    "{name}: negative at {p} outside its bounds {b:?}"
                );
            }
        }
    }
    assert!(negative > 0, "{name}: never negative in the sampled box");
}

#[test]
fn named_scenes_are_lipschitz_and_bounded() {
    for n in SCENE_NAMES {
        let s = scene(n).unwrap();
        check(n, s.sdf.as_ref());
    }
}

#[test]
fn composed_ops_keep_their_promises() {
    let shapes: Vec<(&str, Box<dyn Sdf>)> = vec![
        (
            "smooth subtract",
            cuboid(Vec3::splat(1.0))
                .smooth_subtract(sphere(1.2), 0.3)
                .boxed(),
        ),
        (
            "smooth intersect",
            sphere(1.3)
                .smooth_intersect(cuboid(Vec3::splat(1.0)), 0.4)
                .boxed(),
        ),
        (
            "scaled rotated torus",
            torus(1.0, 0.3)
                .rotate(glam::Quat::from_rotation_x(0.7))
                .scale(1.7)
                .translate(Vec3::new(0.5, 0.0, 0.0))
                .boxed(),
        ),
        (
            "repeated spheres",
            sphere(0.3)
                .translate(Vec3::new(0.2, 0.0, 0.0))
                .repeat(Vec3::new(1.0, 1.0, 0.0))
                .boxed(),
        ),
        (
            "rounded box",
            cuboid(Vec3::new(1.0, 0.5, 0.3)).round(0.2).boxed(),
        ),
    ];
    for (n, s) in &shapes {
        check(n, s.as_ref());
    }
}
