//! Sphere tracing and enhanced sphere tracing against analytic ray-sphere intersection, the
//! step cap on grazing rays, and enhanced versus plain step counts on the grazing scene.

use crate::common;
use glam::Vec3;
use sdfbake::march::{MarchConfig, Marcher, Ray, TraceKind, enhanced_sphere_trace, sphere_trace};
use sdfbake::render::{Camera, RenderConfig, render};
use sdfbake::sdf::scenes;
use sdfbake::sdf::{Sdf, SdfExt, plane, sphere};

/// Analytic ray-sphere: first t >= 0 with |o + t d - c| = r, in f64, and the cosine between the
/// ray and the normal there; also the ray's closest approach to the centre.
fn ray_sphere(o: Vec3, d: Vec3, c: Vec3, r: f32) -> (Option<(f64, f64)>, f64) {
    let (o, d, c, r) = (o.as_dvec3(), d.as_dvec3(), c.as_dvec3(), r as f64);
    let oc = o - c;
    let b = oc.dot(d);
    let closest = (oc - d * b).length();
    let disc = b * b - (oc.length_squared() - r * r);
    if disc < 0.0 {
        return (None, closest);
    }
    let t = -b - disc.sqrt();
    if t < 0.0 {
        return (None, closest);
    }
    let n = (oc + d * t) / r;
    (Some((t, -n.dot(d))), closest)
}

#[test]
fn hits_on_spheres_equal_the_analytic_ray_sphere_t() {
    let mut rng = common::Rng::new(0x9E3779B97F4A7C15);
    let cfg = MarchConfig {
        eps: 1e-4,
        far: 100.0,
        max_steps: 2000,
        ..MarchConfig::SEED
    };
    let (mut hits, mut grazing) = (0, 0);
    for _ in 0..3000 {
        let c = Vec3::new(rng.f(), rng.f(), rng.f()) * 4.0 - Vec3::splat(2.0);
        let r = 0.2 + rng.f() * 1.5;
        let s = sphere(r).translate(c);
        // Aim near the sphere so that about half the rays hit.
        let origin = c + rng.unit() * (r + 1.0 + 5.0 * rng.f());
        let aim = c + rng.unit() * r * 1.3 * rng.f();
        let ray = Ray::new(origin, aim - origin).unwrap();
        let (truth, closest) = ray_sphere(ray.origin, ray.dir, c, r);
        for (name, tr) in [
            ("sphere", sphere_trace(&s, &ray, &cfg)),
            ("enhanced", enhanced_sphere_trace(&s, &ray, &cfg)),
        ] {
            match truth {
                Some((t_true, cos)) => {
                    if tr.kind == TraceKind::Capped {
                        // Only a ray within eps of tangent may grind to the cap.
                        assert!(closest > r as f64 - 1e-2, "{name}: capped head-on");
                        grazing += 1;
                        continue;
                    }
                    let t = tr.hit_t().unwrap_or_else(|| panic!("{name}: missed a hit"));
                    hits += 1;
                    // Stopping at f < eps leaves at most eps / cos(angle) along the ray (plus
                    // f32 rounding of t); plain tracing never passes the surface, enhanced may
                    // end up to eps inside it.
                    let slack = cfg.eps as f64 / cos.max(1e-3) + 1e-5 * t_true;
                    let err = t as f64 - t_true;
                    assert!(
                        err.abs() <= slack,
                        "{name}: t {t} vs {t_true} (slack {slack})"
                    );
                    if name == "sphere" {
                        assert!(err <= 1e-5 * t_true, "{name}: passed the surface");
                    }
                }
                None => {
                    if closest > r as f64 + cfg.eps as f64 {
                        assert_ne!(tr.kind, TraceKind::Hit, "{name}: hit a ray that misses");
                    }
                }
            }
        }
    }
    assert!(
        hits > 2000,
        "too few hits exercised: {hits} (grazing {grazing})"
    );
}

#[test]
fn a_field_with_a_larger_lipschitz_constant_steps_by_f_over_l() {
    // 3 * (distance to a sphere): a 3-Lipschitz field with the same surface. Stepping by f
    // would overshoot; stepping by f / 3 lands on the same hit as the exact field.
    struct Tripled;
    impl Sdf for Tripled {
        fn distance(&self, p: Vec3) -> f32 {
            3.0 * (p.length() - 1.0)
        }
        fn lipschitz(&self) -> f32 {
            3.0
        }
    }
    let ray = Ray::new(Vec3::new(0.3, 0.2, -4.0), Vec3::Z).unwrap();
    let cfg = MarchConfig::SEED;
    let a = sphere_trace(&Tripled, &ray, &cfg).hit_t().unwrap();
    let b = sphere_trace(&sphere(1.0), &ray, &cfg).hit_t().unwrap();
    let (truth, _) = ray_sphere(ray.origin, ray.dir, Vec3::ZERO, 1.0);
    let t_true = truth.unwrap().0 as f32;
    assert!(a <= t_true + 1e-5 && t_true - a < 2e-3, "{a} vs {t_true}");
    assert!((a - b).abs() < 2e-3);
}

#[test]
fn grazing_rays_stop_at_the_cap_and_are_reported() {
    // A ray parallel to the ground, 2 eps above it: every step is 2 eps long, so it can reach
    // neither the surface nor far; it must stop at exactly max_steps and say so.
    let ground = plane(Vec3::Y, 0.0);
    let cfg = MarchConfig::SEED;
    let ray = Ray::new(Vec3::new(0.0, 2.0 * cfg.eps, 0.0), Vec3::X).unwrap();
    for tr in [
        sphere_trace(&ground, &ray, &cfg),
        enhanced_sphere_trace(&ground, &ray, &cfg),
    ] {
        assert_eq!(tr.kind, TraceKind::Capped);
        assert_eq!(tr.steps, cfg.max_steps);
        assert!(tr.t < cfg.far);
    }
    // A render of the grazing scene counts its capped rays in the stats, apart from hits.
    let sc = scenes::scene("grazing").unwrap();
    let v = sc.view;
    let cam = Camera::pinhole(v.eye, v.target, v.up, v.fov_degrees).unwrap();
    let rc = RenderConfig {
        width: 96,
        height: 64,
        march: MarchConfig {
            max_steps: 64,
            ..MarchConfig::SEED
        },
        shading: None,
        normals: None,
    };
    let f = render(&Marcher::Sphere(sc.sdf.as_ref()), &cam, &rc);
    let capped = f
        .traces
        .iter()
        .filter(|t| t.kind == TraceKind::Capped)
        .count() as u64;
    assert!(capped > 0, "the horizon must cap some rays");
    assert_eq!(f.stats.capped, capped);
    assert!(
        f.traces
            .iter()
            .all(|t| t.kind != TraceKind::Capped || t.steps == 64)
    );
    let hits = f.traces.iter().filter(|t| t.is_hit()).count() as u64;
    assert_eq!(f.stats.hits, hits);
}

#[test]
fn enhanced_takes_fewer_steps_than_plain_on_the_grazing_scene() {
    let sc = scenes::scene("grazing").unwrap();
    let v = sc.view;
    let cam = Camera::pinhole(v.eye, v.target, v.up, v.fov_degrees).unwrap();
    let rc = RenderConfig {
        width: 128,
        height: 96,
        march: MarchConfig {
            max_steps: 512,
            ..MarchConfig::SEED
        },
        shading: None,
        normals: None,
    };
    let plain = render(&Marcher::Sphere(sc.sdf.as_ref()), &cam, &rc);
    let enh = render(&Marcher::Enhanced(sc.sdf.as_ref()), &cam, &rc);
    let (p, e) = (plain.stats, enh.stats);
    assert!(
        (e.total_steps as f64) < 0.85 * p.total_steps as f64,
        "enhanced {} steps vs plain {}",
        e.total_steps,
        p.total_steps
    );
    assert!(e.capped <= p.capped);
    // Same picture: where both hit, the hits agree to within the stopping tolerance (eps
    // divided by the grazing angle's cosine, which is small near the horizon: compare depth
    // relative to t); hit masks differ only on rays one of them capped.
    let mut differ = 0;
    for (a, b) in plain.traces.iter().zip(&enh.traces) {
        match (a.hit_t(), b.hit_t()) {
            (Some(x), Some(y)) => assert!((x - y).abs() <= 0.02 * x.max(1.0), "{x} vs {y}"),
            (Some(_), None) | (None, Some(_)) => {
                assert!(a.kind == TraceKind::Capped || b.kind == TraceKind::Capped);
                differ += 1;
            }
            (None, None) => {}
        }
    }
    assert!(differ <= plain.traces.len() / 50, "{differ} masks differ");
}

#[test]
fn pixel_scaled_epsilon_stops_earlier_but_within_its_own_tolerance() {
    // A far sphere seen through a pinhole: with eps(t) = max(eps, t * slope) rays stop once
    // within a pixel's footprint, in fewer steps, and still within eps(t) / cos of the truth.
    let c = Vec3::new(0.0, 0.0, 40.0);
    let s = sphere(1.0).translate(c);
    let cam = Camera::pinhole(Vec3::ZERO, c, Vec3::Y, 4.0).unwrap();
    let (w, h) = (64, 64);
    let base = MarchConfig {
        eps: 1e-6,
        far: 100.0,
        max_steps: 1000,
        ..MarchConfig::SEED
    };
    let slope = cam.pixel_slope(h).unwrap();
    let scaled = MarchConfig {
        pixel_eps: Some(slope),
        ..base
    };
    let (mut steps_plain, mut steps_scaled, mut hits) = (0u64, 0u64, 0);
    for j in 0..h {
        for i in 0..w {
            let ray = cam.pixel_ray(i, j, w, h);
            let (truth, closest) = ray_sphere(ray.origin, ray.dir, c, 1.0);
            let a = sphere_trace(&s, &ray, &base);
            let b = sphere_trace(&s, &ray, &scaled);
            steps_plain += u64::from(a.steps);
            steps_scaled += u64::from(b.steps);
            match truth {
                Some((t_true, cos)) if closest < 0.99 => {
                    hits += 1;
                    let t = b.hit_t().expect("scaled eps must still hit");
                    let err = t_true - t as f64;
                    // Never past the surface (up to f32 rounding of t near 40), and short of it
                    // by at most eps(t) / cos.
                    let tol = scaled.eps_at(t) as f64 / cos.max(0.05) + 1e-4;
                    assert!(err >= -1e-4 && err <= tol, "err {err} tol {tol}");
                }
                _ => {}
            }
        }
    }
    assert!(hits > 500);
    assert!(
        steps_scaled < steps_plain,
        "{steps_scaled} vs {steps_plain}"
    );
}

#[test]
fn orthographic_render_of_a_sphere_has_the_analytic_disc() {
    let s = sphere(1.0);
    let cam = Camera::orthographic(Vec3::new(0.0, 0.0, -3.0), Vec3::ZERO, Vec3::Y, 2.5).unwrap();
    let (w, h) = (80, 80);
    let rc = RenderConfig {
        width: w,
        height: h,
        march: MarchConfig::default(),
        shading: None,
        normals: Some(1e-3),
    };
    let f = render(&Marcher::Sphere(&s), &cam, &rc);
    for j in 0..h {
        for i in 0..w {
            let ray = cam.pixel_ray(i, j, w, h);
            let rr = (ray.origin.x.powi(2) + ray.origin.y.powi(2)).sqrt();
            let k = (j * w + i) as usize;
            let tr = f.traces[k];
            if rr < 0.98 {
                let t_true = 3.0 - (1.0 - rr * rr).sqrt();
                assert!((tr.hit_t().unwrap() - t_true).abs() < 0.01, "pixel {i},{j}");
                // Tetrahedron normal of the exact sphere: radial.
                let p = ray.at(tr.t);
                assert!((f.normals[k] - p.normalize()).length() < 1e-2);
            } else if rr > 1.0 + rc.march.eps {
                assert!(!tr.is_hit(), "pixel {i},{j} at radius {rr}");
            }
        }
    }
}
