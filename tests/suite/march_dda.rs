//! DDA with exact cell roots against the analytic sphere (hit mask, no holes, hit distance) and
//! against a slow twin (fine uniform sampling of the trilinear interpolant plus bisection).

use crate::common;
use glam::{UVec3, Vec3};
use sdfbake::bake::bake_field;
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::march::{MarchConfig, Marcher, Ray, TraceKind, dda_march, sphere_trace};
use sdfbake::render::{Camera, RenderConfig, render};
use sdfbake::sdf::scenes;
use sdfbake::sdf::{Sdf, sphere};

fn baked(f: &dyn Sdf, res: u32) -> DenseGrid {
    let spec = GridSpec::from_bounds_res(f.bounds().unwrap(), res, 2.0).unwrap();
    bake_field(f, &spec, None)
}

#[test]
fn dda_render_of_a_baked_sphere_matches_the_analytic_mask_without_holes() {
    let r = 1.0f32;
    let grid = baked(&sphere(r), 48);
    let h = grid.spec().voxel_size;
    let cam = Camera::pinhole(Vec3::new(0.3, 0.4, -3.5), Vec3::ZERO, Vec3::Y, 45.0).unwrap();
    let (w, hh) = (160, 160);
    let rc = RenderConfig {
        width: w,
        height: hh,
        march: MarchConfig::default(),
        shading: None,
        normals: None,
    };
    let frame = render(&Marcher::Dda(&grid), &cam, &rc);
    let (mut silhouette, mut differ, mut inside) = (0, 0, 0);
    for j in 0..hh {
        for i in 0..w {
            let ray = cam.pixel_ray(i, j, w, hh);
            let tr = frame.traces[(j * w + i) as usize];
            // Closest approach of the ray to the centre decides the analytic mask.
            let b = (ray.origin - ray.dir * ray.origin.dot(ray.dir)).length();
            let analytic = b < r;
            // Where the ray passes within a voxel of the silhouette, trilinear interpolation
            // may move the crossing by less than that; elsewhere the masks must agree: every
            // ray clearly inside hits (no holes), every ray clearly outside misses.
            if (b - r).abs() < h {
                silhouette += 1;
                differ += usize::from(tr.is_hit() != analytic);
                continue;
            }
            assert_ne!(tr.kind, TraceKind::Capped);
            assert_eq!(tr.is_hit(), analytic, "pixel {i},{j}: b = {b}");
            if analytic {
                inside += 1;
                // The hit is the interpolant's crossing: close to the true sphere, the
                // difference shrinking with h^2 (curvature times h^2 / 8 per axis).
                let oc = ray.origin;
                let bb = oc.dot(ray.dir);
                let t_true = -bb - (bb * bb - (oc.length_squared() - r * r)).sqrt();
                let cos = -(oc + ray.dir * t_true).dot(ray.dir) / r;
                assert!(
                    (tr.t - t_true).abs() <= 0.5 * h * h / cos.max(0.05) + 1e-5,
                    "pixel {i},{j}: t {} vs {t_true}",
                    tr.t
                );
            }
        }
    }
    assert!(inside > 3000 && silhouette > 0);
    assert!(differ <= silhouette, "{differ} of {silhouette}");
}

/// The slow twin: walk the clipped ray in steps of h / 50 evaluating the trilinear interpolant,
/// then bisect the first sign change. Returns the crossing and whether a coarse step could have
/// stepped over a shallow dip (the smallest value seen was within 1e-4 h of zero).
fn reference(grid: &DenseGrid, ray: &Ray, far: f32) -> Option<f32> {
    let b = grid.spec().sample_bounds();
    let (t0, t1) = sdfbake::march::ray_box(ray, &b)?;
    let (t0, t1) = (t0.max(0.0), t1.min(far));
    if t0 > t1 {
        return None;
    }
    let h = grid.spec().voxel_size;
    let dt = h / 50.0;
    let f = |t: f32| grid.trilinear(ray.at(t));
    if f(t0) <= 0.0 {
        return Some(t0);
    }
    let mut prev = t0;
    let mut t = t0;
    while t < t1 {
        t = (t + dt).min(t1);
        if f(t) <= 0.0 {
            let (mut lo, mut hi) = (prev, t);
            for _ in 0..40 {
                let m = 0.5 * (lo + hi);
                if f(m) > 0.0 { lo = m } else { hi = m }
            }
            return Some(hi);
        }
        prev = t;
    }
    None
}

#[test]
fn dda_hits_equal_the_slow_twin_on_a_baked_scene() {
    let seed = scenes::seed();
    let grid = baked(&seed, 40);
    let h = grid.spec().voxel_size;
    let cfg = MarchConfig {
        max_steps: 10_000,
        ..MarchConfig::default()
    };
    let mut rng = common::Rng::new(12345);
    let (mut hits, mut missed_dips) = (0, 0);
    for _ in 0..1500 {
        let origin = Vec3::new(rng.f() - 0.5, rng.f() - 0.5, rng.f() - 0.5).normalize() * 5.0;
        let aim = Vec3::new(
            rng.f() * 4.0 - 2.0,
            rng.f() * 2.4 - 1.2,
            rng.f() * 2.4 - 1.2,
        );
        let ray = Ray::new(origin, aim - origin).unwrap();
        let fast = dda_march(&grid, &ray, &cfg);
        assert_ne!(fast.kind, TraceKind::Capped);
        match (fast.hit_t(), reference(&grid, &ray, cfg.far)) {
            (Some(a), Some(b)) => {
                hits += 1;
                assert!((a - b).abs() <= 1e-4 * h + 2e-6 * a, "dda {a} vs twin {b}");
            }
            (None, None) => {}
            // The twin samples every h / 50 and can step over a dip narrower than that; the
            // exact solver must not, and must never miss what the twin finds.
            (Some(a), None) => {
                let v = grid.trilinear(ray.at(a));
                assert!(v.abs() < 1e-4 * h, "dda root at {a} is not a root: {v}");
                missed_dips += 1;
            }
            (None, Some(b)) => panic!("dda missed the crossing at {b}"),
        }
    }
    assert!(hits > 500, "too few hits exercised: {hits}");
    assert!(missed_dips < 20);
}

#[test]
fn dda_and_sphere_tracing_of_the_same_grid_agree() {
    // Sphere tracing the interpolant with steps f / sqrt 3 stops within eps (along the normal)
    // before the crossing that DDA solves exactly.
    let grid = baked(&scenes::csg(), 48);
    let cfg = MarchConfig {
        eps: 1e-5,
        max_steps: 4000,
        ..MarchConfig::default()
    };
    let mut rng = common::Rng::new(777);
    let mut both = 0;
    for _ in 0..800 {
        let origin = Vec3::new(rng.f() - 0.5, rng.f() - 0.5, rng.f() - 0.5).normalize() * 4.0;
        let aim = Vec3::new(rng.f(), rng.f(), rng.f()) * 2.0 - Vec3::ONE;
        let ray = Ray::new(origin, aim - origin).unwrap();
        let a = dda_march(&grid, &ray, &cfg);
        let b = sphere_trace(&grid, &ray, &cfg);
        if let (Some(x), Some(y)) = (a.hit_t(), b.hit_t()) {
            both += 1;
            // The sphere tracer never passes the interpolated surface.
            assert!(
                y <= x + 1e-5,
                "sphere trace {y} passed the dda crossing {x}"
            );
            assert!(x - y < 0.05 * grid.spec().voxel_size, "{x} vs {y}");
        } else if a.is_hit() != b.is_hit() {
            // Only grazing rays, which reach eps without crossing or cap, may disagree.
            let t = a.hit_t().or(b.hit_t()).unwrap();
            assert!(grid.sample(ray.at(t)).abs() < 1e-3, "{a:?} vs {b:?}");
        }
    }
    assert!(both > 200);
}

#[test]
fn empty_space_skipping_takes_fewer_steps_than_cells_crossed() {
    // A small sphere in a big grid: the ray crosses about 60 cells to reach it, but the stored
    // distances let DDA jump most of the way.
    let s = sphere(0.25);
    let spec = GridSpec::new(Vec3::splat(-2.0), 4.0 / 63.0, UVec3::splat(64)).unwrap();
    let grid = bake_field(&s, &spec, None);
    let ray = Ray::new(Vec3::new(0.0, 0.01, -3.0), Vec3::Z).unwrap();
    let tr = dda_march(&grid, &ray, &MarchConfig::default());
    let t = tr.hit_t().unwrap();
    assert!((t - 2.75).abs() < 0.01, "{t}");
    let cells_crossed = ((t - 1.0) / spec.voxel_size) as u32;
    assert!(
        tr.steps * 2 < cells_crossed,
        "{} steps for {cells_crossed} cells",
        tr.steps
    );
    // And a step cap is honoured and reported.
    let capped = dda_march(
        &grid,
        &ray,
        &MarchConfig {
            max_steps: 2,
            ..MarchConfig::default()
        },
    );
    assert_eq!(capped.kind, TraceKind::Capped);
    assert_eq!(capped.steps, 2);
}

#[test]
fn grid_sphere_tracers_equal_the_generic_ones_on_the_same_grid() {
    // The specialised grid loops (clip to the sample box, sample in index space, dense fast
    // path) against the generic sphere tracers marching the grid as a plain Sdf.
    use sdfbake::march::{enhanced_sphere_trace, enhanced_sphere_trace_grid, sphere_trace_grid};
    let grid = baked(&scenes::seed(), 40);
    let h = grid.spec().voxel_size;
    let cfg = MarchConfig {
        max_steps: 2000,
        ..MarchConfig::default()
    };
    let mut rng = common::Rng::new(4242);
    let mut hits = 0;
    for _ in 0..1000 {
        let origin = Vec3::new(rng.f() - 0.5, rng.f() - 0.5, rng.f() - 0.5).normalize() * 5.0;
        let aim = Vec3::new(
            rng.f() * 4.0 - 2.0,
            rng.f() * 2.4 - 1.2,
            rng.f() * 2.4 - 1.2,
        );
        let ray = Ray::new(origin, aim - origin).unwrap();
        for (fast, slow) in [
            (
                sphere_trace_grid(&grid, &ray, &cfg),
                sphere_trace(&grid, &ray, &cfg),
            ),
            (
                enhanced_sphere_trace_grid(&grid, &ray, &cfg),
                enhanced_sphere_trace(&grid, &ray, &cfg),
            ),
        ] {
            assert_eq!(fast.is_hit(), slow.is_hit(), "{fast:?} vs {slow:?}");
            if let (Some(a), Some(b)) = (fast.hit_t(), slow.hit_t()) {
                hits += 1;
                // Both stop within eps of the same surface (they start the march at slightly
                // different points: the sample box versus the padded bounds).
                assert!((a - b).abs() < 0.05 * h, "{a} vs {b}");
            }
        }
    }
    assert!(hits > 300);
}
