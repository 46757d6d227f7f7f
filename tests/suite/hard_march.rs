//! Numerical hard cases of marching, each against an analytic oracle: grazing rays (the step
//! count sphere tracing needs on a plane is a geometric series, so which rays must hit and
//! which must be capped is known in advance), silhouettes without holes on grids, rays that
//! start inside a surface, and epsilons far too small and far too large.

use glam::{UVec3, Vec3};
use sdfbake::bake::bake_field;
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::march::{
    MarchConfig, Marcher, Ray, TraceKind, dda_march, enhanced_sphere_trace,
    enhanced_sphere_trace_grid, sphere_trace, sphere_trace_grid, sphere_trace_observed,
};
use sdfbake::render::{Camera, RenderConfig, render};
use sdfbake::sdf::{Sdf, plane, sphere};

/// Sphere tracing a plane at height `y0` along a ray `theta` below the horizon: each step is
/// the height `y` over the field's Lipschitz bound `L` (the distance bound `y / L`), and the
/// height drops by the step times `sin(theta)`, so after `i` steps it is
/// `y0 (1 - sin(theta) / L)^i`. The hit is the first `i` where the bound `y / L` is below
/// `eps`.
fn predicted_steps(y0: f64, theta: f64, eps: f64, lipschitz: f64) -> f64 {
    let s = theta.sin() / lipschitz;
    ((eps * lipschitz / y0).ln() / (1.0 - s).ln())
        .ceil()
        .max(0.0)
}

/// Rays from height 0.3 over a ground plane, from 0.05 to 40 degrees below the horizon,
/// spaced evenly in log angle.
fn grazing_rays() -> Vec<(f64, Ray)> {
    (0..240)
        .map(|k| {
            let deg = 0.05f64 * (800.0f64).powf(k as f64 / 239.0);
            let th = deg.to_radians();
            let dir = Vec3::new(0.0, -(th.sin() as f32), th.cos() as f32);
            (th, Ray::new(Vec3::new(0.0, 0.3, 0.0), dir).unwrap())
        })
        .collect()
}

#[test]
fn grazing_rays_hit_when_the_step_budget_allows_and_are_capped_when_it_does_not() {
    let ground = plane(Vec3::Y, 0.0);
    let cfg = MarchConfig {
        eps: 1e-4,
        far: 1e7,
        max_steps: 256,
        ..MarchConfig::SEED
    };
    let (mut hits, mut capped) = (0, 0);
    for (th, ray) in grazing_rays() {
        let n = predicted_steps(0.3, th, cfg.eps as f64, 1.0);
        let mut observed = 0u32;
        let tr = sphere_trace_observed(&ground, &ray, &cfg, |_| observed += 1);
        // Never a step past the cap, whatever the ray.
        assert!(tr.steps <= cfg.max_steps && observed <= cfg.max_steps + 1);
        let t_true = 0.3 / th.sin();
        if n + 2.0 <= cfg.max_steps as f64 {
            // No hole: the budget suffices, so the ray hits, where the plane is.
            assert_eq!(
                tr.kind,
                TraceKind::Hit,
                "{:.3} deg: {tr:?}",
                th.to_degrees()
            );
            assert!((tr.steps as f64 - n).abs() <= 1.0, "{tr:?} vs {n} steps");
            let err = (tr.t as f64 - t_true).abs();
            assert!(
                err <= cfg.eps as f64 / th.sin() + 1e-6 * t_true,
                "{tr:?} vs {t_true}"
            );
            hits += 1;
        } else if n >= cfg.max_steps as f64 + 2.0 {
            // Out of budget: capped, reported apart, not a miss and not a hit.
            assert_eq!(
                tr.kind,
                TraceKind::Capped,
                "{:.3} deg: {tr:?}",
                th.to_degrees()
            );
            assert_eq!(tr.steps, cfg.max_steps);
            capped += 1;
        }
        // Enhanced sphere tracing needs no more steps: every ray plain tracing hits within
        // half the budget, it hits too, at the same point.
        let en = enhanced_sphere_trace(&ground, &ray, &cfg);
        assert!(en.steps <= cfg.max_steps);
        if n * 2.0 <= cfg.max_steps as f64 {
            assert_eq!(
                en.kind,
                TraceKind::Hit,
                "enhanced at {:.3} deg",
                th.to_degrees()
            );
            assert!((en.t as f64 - t_true).abs() <= cfg.eps as f64 / th.sin() + 1e-6 * t_true);
        }
    }
    assert!(hits > 50 && capped > 20, "{hits} hits, {capped} capped");
    // Parallel to the plane: constant steps of 0.3; capped at t = 76.8, or a miss at `far`.
    let flat = Ray::new(Vec3::new(0.0, 0.3, 0.0), Vec3::Z).unwrap();
    let tr = sphere_trace(&ground, &flat, &cfg);
    assert_eq!((tr.kind, tr.steps), (TraceKind::Capped, 256));
    let near = MarchConfig { far: 50.0, ..cfg };
    assert_eq!(sphere_trace(&ground, &flat, &near).kind, TraceKind::Miss);
}

/// The plane y = 0 sampled on a grid over x in [-2, 2], y in [-0.5, 0.5], z in [0, 20]: the
/// field is linear, so the trilinear interpolant is the plane itself.
fn ground_grid() -> DenseGrid {
    let spec = GridSpec::new(Vec3::new(-2.0, -0.5, 0.0), 0.05, UVec3::new(81, 21, 401)).unwrap();
    bake_field(&plane(Vec3::Y, 0.0), &spec, None)
}

#[test]
fn grid_marchers_have_no_holes_at_grazing_angles() {
    let grid = ground_grid();
    let box_far = 20.0f64;
    let cfg = MarchConfig {
        eps: 1e-4,
        far: 1e3,
        max_steps: 256,
        ..MarchConfig::default()
    };
    let roomy = MarchConfig {
        max_steps: 100_000,
        ..cfg
    };
    let (mut checked, mut capped, mut walked) = (0, 0, 0);
    for (th, ray) in grazing_rays() {
        let t_true = 0.3 / th.sin();
        if t_true * th.cos() > box_far - 0.5 {
            continue; // the plane is met beyond the grid
        }
        checked += 1;
        // DDA finds the exact crossing of the interpolant; with room enough it always hits,
        // and never loops past its cap otherwise.
        let d = dda_march(&grid, &ray, &roomy);
        assert_eq!(
            d.kind,
            TraceKind::Hit,
            "dda at {:.3} deg: {d:?}",
            th.to_degrees()
        );
        assert!(
            (d.t as f64 - t_true).abs() <= 1e-4 * t_true,
            "{d:?} vs {t_true}"
        );
        assert!(dda_march(&grid, &ray, &cfg).steps <= cfg.max_steps);
        // Grid sphere tracing steps by f / sqrt 3 (the same series with L = sqrt 3) until it is
        // within a voxel of the plane, then walks the cells: about 1 / tan(theta) of them
        // before the interpolant drops under eps. Where the budget covers both it must hit,
        // at the plane; otherwise it may be capped, never wrong.
        let h = f64::from(grid.spec().voxel_size);
        let n_near = predicted_steps(0.3, th, h / 3f64.sqrt(), 3f64.sqrt());
        let cells = (1.0 / th.tan()).ceil() + 3.0;
        let n = predicted_steps(0.3, th, cfg.eps as f64, 3f64.sqrt());
        let s = sphere_trace_grid(&grid, &ray, &cfg);
        assert!(s.steps <= cfg.max_steps);
        let on_plane = |t: f32| {
            (t as f64 - t_true).abs() <= 3f64.sqrt() * cfg.eps as f64 / th.sin() + 1e-5 * t_true
        };
        if n_near + cells + 2.0 <= cfg.max_steps as f64 {
            assert_eq!(
                s.kind,
                TraceKind::Hit,
                "grid sphere at {:.3} deg",
                th.to_degrees()
            );
        }
        match s.kind {
            TraceKind::Hit => assert!(
                on_plane(s.t),
                "grid sphere at {:.3} deg: {s:?}",
                th.to_degrees()
            ),
            TraceKind::Capped => capped += 1,
            TraceKind::Miss => panic!("grid sphere at {:.3} deg missed", th.to_degrees()),
        }
        // Plain sphere tracing would have needed n steps: the walk is what saves the rays
        // that used to be capped.
        if n >= cfg.max_steps as f64 + 2.0 && s.kind == TraceKind::Hit {
            walked += 1;
        }
        let e = enhanced_sphere_trace_grid(&grid, &ray, &cfg);
        assert!(e.steps <= cfg.max_steps);
        if n * 2.0 <= cfg.max_steps as f64 || n_near * 2.0 + cells + 2.0 <= cfg.max_steps as f64 {
            assert_eq!(
                e.kind,
                TraceKind::Hit,
                "grid enhanced at {:.3} deg",
                th.to_degrees()
            );
        }
        if e.kind == TraceKind::Hit {
            assert!(
                on_plane(e.t),
                "grid enhanced at {:.3} deg: {e:?}",
                th.to_degrees()
            );
        }
    }
    assert!(
        checked > 100 && walked > 0,
        "{checked} rays checked, {walked} hit by the walk that plain sphere tracing capped, \
         {capped} capped"
    );
}

#[test]
fn renders_of_a_baked_sphere_have_no_holes_with_any_method() {
    // Every pixel whose ray passes more than two voxels inside the silhouette hits, every one
    // more than two voxels outside misses, and none is capped, for all three marchers (the
    // DDA alone is checked more finely in march_dda.rs).
    let r = 1.0f32;
    let spec = GridSpec::from_bounds_res(sphere(r).bounds().unwrap(), 40, 2.0).unwrap();
    let grid = bake_field(&sphere(r), &spec, None);
    let h = spec.voxel_size;
    let cam = Camera::pinhole(Vec3::new(0.4, 0.3, -3.5), Vec3::ZERO, Vec3::Y, 40.0).unwrap();
    let (w, hh) = (96, 96);
    let rc = RenderConfig {
        width: w,
        height: hh,
        march: MarchConfig::default(),
        shading: None,
        normals: None,
    };
    for (name, m) in [
        ("sphere", Marcher::SphereGrid(&grid)),
        ("enhanced", Marcher::EnhancedGrid(&grid)),
        ("dda", Marcher::Dda(&grid)),
    ] {
        let frame = render(&m, &cam, &rc);
        let mut inside = 0;
        for j in 0..hh {
            for i in 0..w {
                let ray = cam.pixel_ray(i, j, w, hh);
                let tr = frame.traces[(j * w + i) as usize];
                let b = (ray.origin - ray.dir * ray.origin.dot(ray.dir)).length();
                if (b - r).abs() < 2.0 * h {
                    continue;
                }
                assert_ne!(tr.kind, TraceKind::Capped, "{name} pixel {i},{j}");
                assert_eq!(tr.is_hit(), b < r, "{name} pixel {i},{j}: b = {b}");
                inside += usize::from(b < r);
            }
        }
        assert!(inside > 1000, "{name}: {inside}");
    }
}

#[test]
fn a_ray_that_starts_inside_hits_at_once() {
    // The seed's rule, kept by every marcher: a ray whose start is inside (value below eps, so
    // any negative value) is a hit at its start, in 0 steps for the sphere tracers and in its
    // first cell for DDA, whichever way it points. A camera inside a solid therefore sees every
    // pixel hit at t = 0: sdfbake renders solids, not shells.
    let ball = sphere(1.0);
    let spec = GridSpec::from_bounds_res(ball.bounds().unwrap(), 32, 2.0).unwrap();
    let grid = bake_field(&ball, &spec, None);
    let cfg = MarchConfig::default();
    for o in [
        Vec3::ZERO,
        Vec3::new(0.3, -0.2, 0.5),
        Vec3::new(0.0, 0.0, -0.9),
    ] {
        for d in [Vec3::Z, -Vec3::Z, Vec3::new(1.0, 1.0, 0.0)] {
            let ray = Ray::new(o, d).unwrap();
            for (name, tr) in [
                ("sphere", sphere_trace(&ball, &ray, &cfg)),
                ("enhanced", enhanced_sphere_trace(&ball, &ray, &cfg)),
                ("grid sphere", sphere_trace_grid(&grid, &ray, &cfg)),
                (
                    "grid enhanced",
                    enhanced_sphere_trace_grid(&grid, &ray, &cfg),
                ),
                ("dda", dda_march(&grid, &ray, &cfg)),
            ] {
                assert_eq!(tr.kind, TraceKind::Hit, "{name} from {o} along {d}");
                assert_eq!(tr.t, 0.0, "{name} from {o} along {d}");
                assert!(tr.steps <= 1, "{name}: {tr:?}");
            }
        }
    }
    // Without clipping, as the seed marches, the same.
    let seed = MarchConfig::SEED;
    let tr = sphere_trace(&ball, &Ray::new(Vec3::ZERO, Vec3::X).unwrap(), &seed);
    assert_eq!((tr.kind, tr.t, tr.steps), (TraceKind::Hit, 0.0, 0));
    // A camera inside: every pixel a hit at 0.
    let cam = Camera::pinhole(Vec3::new(0.1, 0.0, -0.5), Vec3::ZERO, Vec3::Y, 60.0).unwrap();
    let rc = RenderConfig {
        width: 16,
        height: 16,
        march: cfg,
        shading: None,
        normals: None,
    };
    for m in [
        Marcher::Sphere(&ball),
        Marcher::SphereGrid(&grid),
        Marcher::Dda(&grid),
    ] {
        let f = render(&m, &cam, &rc);
        assert!(f.traces.iter().all(|t| t.is_hit() && t.t == 0.0));
    }
}

/// Rays from (0, 0, -4) towards the unit sphere, through a fan of offsets: each with its
/// closest approach to the surface (`|b| - 1`, b the closest approach to the centre).
fn fan_of_rays() -> Vec<(Ray, f32)> {
    let o = Vec3::new(0.0, 0.0, -4.0);
    (0..400)
        .map(|k| {
            // Offsets at the far end of a 4-unit run, from 0 to 1.6 (beyond the silhouette).
            let y = 1.6 * k as f32 / 399.0;
            let x = 0.37 * (k as f32 * 0.7).sin();
            let ray = Ray::new(o, Vec3::new(x, y, 4.0)).unwrap();
            let b = (ray.origin - ray.dir * ray.origin.dot(ray.dir)).length();
            (ray, b - 1.0)
        })
        .collect()
}

#[test]
fn an_epsilon_too_small_caps_rays_and_never_loops_on() {
    // eps far below f32 resolution: a ray converging on the surface may stall with a positive
    // distance too small to move t (below half an ulp of t). It must stop at the cap and be
    // counted as capped; the rest hit (exactly, d <= 0) or miss as before.
    let ball = sphere(1.0);
    let tiny = MarchConfig {
        eps: 1e-30,
        far: 10.0,
        max_steps: 512,
        ..MarchConfig::SEED
    };
    let normal = MarchConfig { eps: 1e-4, ..tiny };
    let (mut capped_tiny, mut capped_normal) = (0, 0);
    for (ray, c) in fan_of_rays() {
        let a = sphere_trace(&ball, &ray, &tiny);
        let b = sphere_trace(&ball, &ray, &normal);
        assert!(a.steps <= tiny.max_steps);
        if c > 1e-3 {
            assert_eq!(a.kind, TraceKind::Miss, "{ray:?}");
        }
        if c < -1e-2 {
            // Clearly inside the silhouette: a hit or capped, never a miss, and a hit is on
            // the surface to f32 precision.
            assert_ne!(a.kind, TraceKind::Miss);
            assert!(ball.distance(ray.at(a.t)).abs() < 1e-5, "{a:?}");
            assert!(b.is_hit());
        }
        capped_tiny += usize::from(a.kind == TraceKind::Capped);
        capped_normal += usize::from(b.kind == TraceKind::Capped);
    }
    // Some rays do stall (at the surface to f32 precision, checked above), and only with the
    // tiny eps.
    assert!(
        capped_tiny > capped_normal,
        "{capped_tiny} vs {capped_normal}"
    );
    // The renderer counts them apart.
    let cam = Camera::pinhole(Vec3::new(0.0, 0.0, -4.0), Vec3::ZERO, Vec3::Y, 40.0).unwrap();
    let rc = RenderConfig {
        width: 48,
        height: 48,
        march: tiny,
        shading: None,
        normals: None,
    };
    let f = render(&Marcher::Sphere(&ball), &cam, &rc);
    let capped = f
        .traces
        .iter()
        .filter(|t| t.kind == TraceKind::Capped)
        .count() as u64;
    assert_eq!(f.stats.capped, capped);
    assert!(f.traces.iter().all(|t| t.steps <= tiny.max_steps));
}

#[test]
fn an_epsilon_too_large_inflates_the_surface_by_up_to_epsilon() {
    // A hit is declared where the distance drops below eps: the rendered surface is the level
    // set at most eps out. Rays passing within eps / 2 of the sphere hit, rays farther than eps
    // miss, and the hit error (the true distance at the hit) lies in [0, eps) and grows with
    // eps: a large eps measurably fattens the object.
    let ball = sphere(1.0);
    let mut worst_prev = 0.0f32;
    let mut hits_prev = 0;
    for eps in [1e-4f32, 1e-3, 1e-2, 1e-1, 0.3] {
        let cfg = MarchConfig {
            eps,
            far: 10.0,
            max_steps: 256,
            ..MarchConfig::SEED
        };
        let (mut worst, mut hits) = (0.0f32, 0);
        for (ray, c) in fan_of_rays() {
            for tr in [
                sphere_trace(&ball, &ray, &cfg),
                enhanced_sphere_trace(&ball, &ray, &cfg),
            ] {
                if c > eps * 1.001 {
                    assert!(!tr.is_hit(), "eps {eps}: hit a ray {c} away");
                }
                if c < eps * 0.5 {
                    assert!(tr.is_hit(), "eps {eps}: missed a ray {c} away: {tr:?}");
                }
                if tr.is_hit() {
                    let e = ball.distance(ray.at(tr.t));
                    assert!(e > -1e-5 && e < eps, "eps {eps}: hit error {e}");
                    worst = worst.max(e);
                }
            }
            hits += usize::from(sphere_trace(&ball, &ray, &cfg).is_hit());
        }
        assert!(worst >= worst_prev && hits >= hits_prev, "eps {eps}");
        if eps >= 1e-2 {
            assert!(worst > 0.5 * eps, "eps {eps}: worst hit error {worst}");
        }
        worst_prev = worst;
        hits_prev = hits;
    }
}

#[test]
fn a_grid_with_infinite_far_samples_renders_like_the_finite_grid() {
    // Readers accept +inf samples as "far away" (grid_io.rs). A sphere's grid with every sample
    // farther than 3.5 voxels from the surface set to +inf must show the same sphere: same hit
    // mask, same hits to within the sphere tracer's tolerance, exactly the same for DDA (whose
    // hit is the cubic root of a surface cell, and surface cells keep their samples). Before,
    // the blend of an infinite corner gave NaN or infinite steps: every sphere-traced ray was
    // capped, and DDA jumped to infinity past the first such cell.
    let spec = GridSpec::new(Vec3::splat(-1.5), 0.1, UVec3::splat(31)).unwrap();
    let grid = bake_field(&sphere(1.0), &spec, None);
    let far: Vec<f32> = grid
        .values()
        .iter()
        .map(|&v| if v > 0.35 { f32::INFINITY } else { v })
        .collect();
    assert!(far.iter().filter(|v| v.is_infinite()).count() > 10_000);
    let inf = DenseGrid::new(spec, far).unwrap();
    let cam = Camera::pinhole(Vec3::new(0.3, 0.2, -4.0), Vec3::ZERO, Vec3::Y, 40.0).unwrap();
    let rc = RenderConfig {
        width: 40,
        height: 40,
        march: MarchConfig::default(),
        shading: None,
        normals: None,
    };
    for (name, a, b) in [
        (
            "sphere",
            Marcher::SphereGrid(&grid),
            Marcher::SphereGrid(&inf),
        ),
        (
            "enhanced",
            Marcher::EnhancedGrid(&grid),
            Marcher::EnhancedGrid(&inf),
        ),
        ("dda", Marcher::Dda(&grid), Marcher::Dda(&inf)),
    ] {
        let (fa, fb) = (render(&a, &cam, &rc), render(&b, &cam, &rc));
        assert_eq!(fb.stats.capped, 0, "{name}");
        assert!(fa.stats.hits > 300, "{name}");
        for (k, (x, y)) in fa.traces.iter().zip(&fb.traces).enumerate() {
            assert_eq!(x.is_hit(), y.is_hit(), "{name} pixel {k}: {x:?} vs {y:?}");
            if x.is_hit() {
                let tol = if name == "dda" {
                    1e-5
                } else {
                    4.0 * rc.march.eps
                };
                assert!((x.t - y.t).abs() <= tol, "{name} pixel {k}: {x:?} vs {y:?}");
            }
        }
    }
}

/// The sign jump over an open mesh's hole: samples of +6 and -6 voxels side by side, where the
/// field is no distance bound at all. A step or a jump from outside can land far beyond that
/// surface; every marcher must report its first crossing (x = 20.5 here, where the
/// interpolant is zero), the same wherever the ray starts and on the band grid of the same
/// samples, not wherever its last step happened to land.
#[test]
fn a_sign_jump_is_hit_at_its_crossing_whatever_the_steps() {
    use sdfbake::grid::sparse::SparseGrid;
    let spec = GridSpec::new(Vec3::ZERO, 1.0, UVec3::new(40, 8, 8)).unwrap();
    let values = (0..spec.num_samples() as usize)
        .map(|s| if spec.coords(s).x <= 20 { 6.0 } else { -6.0 })
        .collect();
    let dense = DenseGrid::new(spec, values).unwrap();
    let band = SparseGrid::from_dense(&dense, 3.0).unwrap();
    let cfg = MarchConfig::default();
    for x0 in [0.5f32, 1.0, 1.3, 2.7, 4.1, 9.9] {
        let ray = Ray::new(Vec3::new(x0, 3.5, 3.25), Vec3::X).unwrap();
        let dense_traces = [
            sphere_trace_grid(&dense, &ray, &cfg),
            enhanced_sphere_trace_grid(&dense, &ray, &cfg),
            dda_march(&dense, &ray, &cfg),
        ];
        let band_traces = [
            sphere_trace_grid(&band, &ray, &cfg),
            enhanced_sphere_trace_grid(&band, &ray, &cfg),
            dda_march(&band, &ray, &cfg),
        ];
        for (m, tr) in dense_traces.iter().chain(&band_traces).enumerate() {
            assert_eq!(tr.kind, TraceKind::Hit, "marcher {m} from x = {x0}: {tr:?}");
            let x = x0 + tr.t;
            assert!(
                (x - 20.5).abs() < 1e-3,
                "marcher {m} from x = {x0}: hit at x = {x}"
            );
        }
    }
}

/// A sheet thinner than a voxel with no inside (a double-sided soup, like the corpus chair):
/// the samples are the unsigned distance to an oblique plane, so along a ray the interpolant
/// dips towards zero between samples without crossing it. Whether a ray stops there must not
/// depend on where its steps land: from any start along the same line, and on the band grid of
/// the same samples, the sphere and enhanced marchers give the same answer at the same point.
#[test]
fn a_sheet_without_inside_is_hit_or_missed_the_same_from_any_start() {
    use sdfbake::grid::sparse::SparseGrid;
    let spec = GridSpec::new(Vec3::ZERO, 1.0, UVec3::new(48, 24, 24)).unwrap();
    let n = Vec3::new(1.0, 0.37, 0.21).normalize();
    let values = (0..spec.num_samples() as usize)
        .map(|s| {
            let c = spec.coords(s);
            (n.dot(spec.position(c.x, c.y, c.z)) - 24.3).abs()
        })
        .collect();
    let dense = DenseGrid::new(spec, values).unwrap();
    let band = SparseGrid::from_dense(&dense, 3.0).unwrap();
    let cfg = MarchConfig {
        eps: 0.15,
        ..MarchConfig::default()
    };
    let (mut hits, mut misses) = (0, 0);
    for k in 0..200 {
        // Lines along x through a spread of (y, z); starts spread along each line.
        let (y, z) = (4.0 + 0.077 * k as f32, 5.0 + 0.061 * ((k * 7) % 200) as f32);
        let dir = Vec3::new(1.0, 0.02, -0.01).normalize();
        let answers: Vec<Option<f32>> = [0.5f32, 2.3, 4.9, 7.7, 11.1]
            .iter()
            .flat_map(|&x0| {
                let o = Vec3::new(0.5, y, z) + dir * (x0 - 0.5);
                let ray = Ray::new(o, dir).unwrap();
                let at = |t: sdfbake::march::Trace| {
                    (t.kind == TraceKind::Hit).then(|| n.dot(ray.at(t.t)))
                };
                [
                    at(sphere_trace_grid(&dense, &ray, &cfg)),
                    at(enhanced_sphere_trace_grid(&dense, &ray, &cfg)),
                    at(sphere_trace_grid(&band, &ray, &cfg)),
                    at(enhanced_sphere_trace_grid(&band, &ray, &cfg)),
                ]
            })
            .collect();
        match answers[0] {
            Some(h) => {
                hits += 1;
                for a in &answers {
                    let a = a.unwrap_or_else(|| panic!("line {k}: hit and missed: {answers:?}"));
                    assert!((a - h).abs() < 1e-4, "line {k}: hits at {answers:?}");
                }
            }
            None => {
                misses += 1;
                assert!(answers.iter().all(Option::is_none), "line {k}: {answers:?}");
            }
        }
    }
    assert!(
        hits > 10 && misses > 10,
        "{hits} lines hit, {misses} missed"
    );
}
