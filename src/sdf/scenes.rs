//! Built-in analytic scenes by name (`scene:seed`, `scene:sphere`, ...), each with a view that
//! frames it, for the CLI, the examples, the tests and the benchmarks.

use glam::{Quat, Vec3};

use super::Sdf;
use super::ops::SdfExt;
use super::primitives::{capsule, cuboid, cylinder, plane, round_box, sphere, torus};

/// Where a camera looks at a scene from: a pinhole at `eye` looking at `target`, `up` roughly
/// up, vertical field of view `fov_degrees`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneView {
    /// Camera position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up direction (need not be orthogonal to the view direction).
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_degrees: f32,
}

/// A named analytic scene and the view that frames it.
pub struct Scene {
    /// The name after `scene:`.
    pub name: &'static str,
    /// One line saying what it shows.
    pub description: &'static str,
    /// The field.
    pub sdf: Box<dyn Sdf>,
    /// A view that frames it.
    pub view: SceneView,
}

/// Names of the built-in scenes, in the order [`scene`] knows them.
pub const SCENE_NAMES: &[&str] = &["seed", "sphere", "torus", "box", "csg", "grazing"];

/// The box of `scene:box`: unequal half extents, so no two edge families coincide.
pub const BOX: super::primitives::Cuboid = super::primitives::Cuboid {
    half: Vec3::new(0.8, 0.6, 0.4),
};

/// The seed page's scene: two unit spheres at `x = -0.8` and `x = 0.8` blended with `smin(k =
/// 0.6)`, minus the box of half extents `(0.6, 0.6, 2)` (a square tunnel along z).
#[must_use]
pub fn seed() -> impl Sdf + Clone {
    sphere(1.0)
        .translate(Vec3::new(-0.8, 0.0, 0.0))
        .smooth_union(sphere(1.0).translate(Vec3::new(0.8, 0.0, 0.0)), 0.6)
        .subtract(cuboid(Vec3::new(0.6, 0.6, 2.0)))
}

/// The classic CSG tree: a rounded cube intersected with a sphere, minus three crossing
/// cylinders.
#[must_use]
pub fn csg() -> impl Sdf + Clone {
    let x = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
    let z = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
    round_box(Vec3::splat(1.0), 0.05)
        .intersect(sphere(1.35))
        .subtract(
            cylinder(0.55, 2.0)
                .union(cylinder(0.55, 2.0).rotate(x))
                .union(cylinder(0.55, 2.0).rotate(z)),
        )
}

/// A ground plane `y = 0` with a few objects, seen from just above it: most rays graze the
/// plane near the horizon, the case where plain sphere tracing needs the most steps.
#[must_use]
pub fn grazing() -> impl Sdf + Clone {
    plane(Vec3::Y, 0.0)
        .union(sphere(0.5).translate(Vec3::new(-1.0, 0.5, 4.0)))
        .union(torus(0.6, 0.2).translate(Vec3::new(1.2, 0.2, 6.0)))
        .union(capsule(
            Vec3::new(-2.0, 0.3, 9.0),
            Vec3::new(2.0, 0.3, 10.0),
            0.3,
        ))
}

/// The scene called `name`, or `None` for an unknown name (see [`SCENE_NAMES`]).
#[must_use]
pub fn scene(name: &str) -> Option<Scene> {
    let front = |eye: Vec3| SceneView {
        eye,
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_degrees: 40.0,
    };
    Some(match name {
        "seed" => Scene {
            name: "seed",
            description: "the seed page's two blended spheres minus a box",
            sdf: seed().boxed(),
            view: front(Vec3::new(2.5, 2.0, -5.0)),
        },
        "sphere" => Scene {
            name: "sphere",
            description: "a unit sphere at the origin",
            sdf: sphere(1.0).boxed(),
            view: front(Vec3::new(0.0, 0.0, -4.0)),
        },
        "torus" => Scene {
            name: "torus",
            description: "a torus (ring radius 1, tube 0.35) tilted towards the camera",
            sdf: torus(1.0, 0.35).rotate(Quat::from_rotation_x(-0.6)).boxed(),
            view: front(Vec3::new(0.0, 1.0, -4.5)),
        },
        "box" => Scene {
            name: "box",
            description: "a box with half extents 0.8 x 0.6 x 0.4 (sharp edges and corners)",
            sdf: BOX.boxed(),
            view: front(Vec3::new(1.6, 1.3, -3.2)),
        },
        "csg" => Scene {
            name: "csg",
            description: "rounded cube intersected with a sphere minus three cylinders",
            sdf: csg().boxed(),
            view: front(Vec3::new(2.6, 2.2, -3.4)),
        },
        "grazing" => Scene {
            name: "grazing",
            description: "a ground plane and three objects seen from 0.3 above the plane",
            sdf: grazing().boxed(),
            view: SceneView {
                eye: Vec3::new(0.0, 0.3, 0.0),
                target: Vec3::new(0.0, 0.25, 10.0),
                up: Vec3::Y,
                fov_degrees: 50.0,
            },
        },
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_name_resolves_and_unknown_names_do_not() {
        for n in SCENE_NAMES {
            let s = scene(n).unwrap();
            assert_eq!(s.name, *n);
            assert!(
                s.sdf.distance(s.view.eye) > 0.0,
                "{n}: eye inside the shape"
            );
        }
        assert!(scene("nope").is_none());
    }

    #[test]
    fn seed_scene_matches_the_seed_formula() {
        // The seed's scene() written out with plain arithmetic, as the page has it.
        let len = |p: Vec3| p.length();
        let sd_box = |p: Vec3, b: Vec3| {
            let q = p.abs() - b;
            q.max(Vec3::ZERO).length() + q.x.max(q.y.max(q.z)).min(0.0)
        };
        let smin = |a: f32, b: f32, k: f32| {
            let h = (k - (a - b).abs()).max(0.0) / k;
            a.min(b) - h * h * k * 0.25
        };
        let reference = |p: Vec3| {
            let s1 = len(p - Vec3::new(-0.8, 0.0, 0.0)) - 1.0;
            let s2 = len(p - Vec3::new(0.8, 0.0, 0.0)) - 1.0;
            let blob = smin(s1, s2, 0.6);
            blob.max(-sd_box(p, Vec3::new(0.6, 0.6, 2.0)))
        };
        let s = seed();
        for i in 0..1000 {
            let a = i as f32 * 0.37;
            let p = Vec3::new(a.sin() * 2.0, (a * 1.3).cos() * 1.5, (a * 0.7).sin() * 3.0);
            assert_eq!(s.distance(p), reference(p), "at {p}");
        }
    }
}
