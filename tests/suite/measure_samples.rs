//! Sample sets: near-surface points lie in the band and are uniform there (the octree-culled
//! sampler against its brute-force twin and the analytic distribution of a spherical shell),
//! on-surface points lie on the zero set, and every set is a pure function of its seed.

use glam::{DVec3, Vec2, Vec3, Vec3Swizzles};
use sdfbake::Aabb;
use sdfbake::measure::{SampleSet, gradients};
use sdfbake::sdf::Sdf;

/// Exact distance to the unit sphere.
struct Ball;
impl Sdf for Ball {
    fn distance(&self, p: Vec3) -> f32 {
        p.length() - 1.0
    }
}

/// Exact distance to a torus around y (ring 1, tube 0.35).
struct Ring;
impl Sdf for Ring {
    fn distance(&self, p: Vec3) -> f32 {
        Vec2::new(p.xz().length() - 1.0, p.y).length() - 0.35
    }
}
fn ring_f64(p: Vec3) -> f64 {
    let p = p.as_dvec3();
    let q = (p.x * p.x + p.z * p.z).sqrt() - 1.0;
    (q * q + p.y * p.y).sqrt() - 0.35
}

/// Exact distance to the box with half extents (0.8, 0.6, 0.4).
struct Brick;
const HALF: Vec3 = Vec3::new(0.8, 0.6, 0.4);
impl Sdf for Brick {
    fn distance(&self, p: Vec3) -> f32 {
        let q = p.abs() - HALF;
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
    }
}
fn brick_f64(p: Vec3) -> f64 {
    let q = p.as_dvec3().abs() - HALF.as_dvec3();
    q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
}

fn cube(r: f32) -> Aabb {
    Aabb::new(Vec3::splat(-r), Vec3::splat(r))
}

/// Kolmogorov-Smirnov distance between the sample radii and the radius distribution of points
/// uniform in the shell `1 - b < r < 1 + b`: `P(r < x) = (x^3 - lo^3) / (hi^3 - lo^3)`.
fn ks_shell(points: &[Vec3], b: f64) -> f64 {
    let (lo, hi) = (1.0 - b, 1.0 + b);
    let mut r: Vec<f64> = points.iter().map(|p| p.as_dvec3().length()).collect();
    r.sort_by(f64::total_cmp);
    let n = r.len() as f64;
    r.iter()
        .enumerate()
        .map(|(i, &x)| {
            let cdf = (x.powi(3) - lo.powi(3)) / (hi.powi(3) - lo.powi(3));
            (cdf - i as f64 / n)
                .abs()
                .max((cdf - (i + 1) as f64 / n).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn near_surface_sets_are_uniform_in_the_band_like_their_brute_force_twin() {
    let band = 0.05;
    let n = 20_000;
    let fast = SampleSet::near_surface(&Ball, cube(1.5), band, n, 11);
    let slow = SampleSet::near_surface_brute(&Ball, cube(1.5), band, n, 12);
    for s in [&fast, &slow] {
        assert_eq!(s.points.len(), n);
        assert!(s.points.iter().all(|&p| Ball.distance(p).abs() < band));
        // KS critical value at significance 1e-6 for n = 20000 is sqrt(ln(2e6) / 2n) = 0.019.
        let d = ks_shell(&s.points, band as f64);
        assert!(d < 0.019, "KS distance {d}");
        // No octant is favoured: each holds an eighth, within 6 standard deviations.
        let mut oct = [0usize; 8];
        for p in &s.points {
            oct[(p.x > 0.0) as usize
                | ((p.y > 0.0) as usize) << 1
                | ((p.z > 0.0) as usize) << 2] += 1;
        }
        let (mean, sd) = (n as f64 / 8.0, (n as f64 * 7.0 / 64.0).sqrt());
        assert!(
            oct.iter().all(|&c| (c as f64 - mean).abs() < 6.0 * sd),
            "{oct:?}"
        );
    }
    // The octree culls most of the box: far fewer rejected candidates.
    assert!(
        fast.attempts * 4 < slow.attempts,
        "{} vs {}",
        fast.attempts,
        slow.attempts
    );
}

#[test]
fn near_surface_sets_of_torus_and_box_stay_in_the_band() {
    for (f, bounds, band) in [
        (
            &Ring as &dyn Sdf,
            Aabb::new(Vec3::new(-1.5, -0.5, -1.5), Vec3::new(1.5, 0.5, 1.5)),
            0.01,
        ),
        (
            &Brick as &dyn Sdf,
            Aabb::new(-HALF - 0.1, HALF + 0.1),
            0.004,
        ),
    ] {
        let s = SampleSet::near_surface(f, bounds, band, 5000, 3);
        assert_eq!(s.points.len(), 5000);
        for p in &s.points {
            assert!(bounds.contains(*p));
            assert!(f.distance(*p).abs() < band);
        }
    }
}

#[test]
fn on_surface_points_are_on_the_zero_set() {
    let tol = 1e-6;
    type Case<'a> = (&'a dyn Sdf, &'a dyn Fn(Vec3) -> f64, Aabb);
    let cases: [Case; 3] = [
        (&Ball, &|p: Vec3| p.as_dvec3().length() - 1.0, cube(1.5)),
        (
            &Ring,
            &ring_f64,
            Aabb::new(Vec3::new(-1.5, -0.5, -1.5), Vec3::new(1.5, 0.5, 1.5)),
        ),
        (&Brick, &brick_f64, Aabb::new(-HALF - 0.1, HALF + 0.1)),
    ];
    for (f, exact, bounds) in cases {
        let s = SampleSet::on_surface(f, bounds, 0.03, 4000, 5, tol);
        assert!(
            s.points.len() >= 3960,
            "{} of 4000 projected",
            s.points.len()
        );
        for p in &s.points {
            // The f32 field said |f| <= tol; the f64 formula agrees up to f32 rounding.
            assert!(exact(*p).abs() <= tol as f64 + 1e-6, "{p}: {}", exact(*p));
        }
    }
    // The projected sphere points spread over the whole sphere.
    let s = SampleSet::on_surface(&Ball, cube(1.5), 0.03, 4000, 5, tol);
    let mean = s.points.iter().fold(DVec3::ZERO, |a, p| a + p.as_dvec3()) / 4000.0;
    assert!(mean.length() < 0.05, "{mean}");
}

#[test]
fn sets_depend_only_on_their_seed() {
    let a = SampleSet::near_surface(&Ring, cube(1.5), 0.02, 3000, 9);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| SampleSet::near_surface(&Ring, cube(1.5), 0.02, 3000, 9));
    assert_eq!(a.points, one.points);
    assert_eq!(a.attempts, one.attempts);
    let b = SampleSet::near_surface(&Ring, cube(1.5), 0.02, 3000, 10);
    assert_ne!(a.points, b.points);
    let u = SampleSet::uniform(cube(1.0), 100, 4);
    assert_eq!(u.points, SampleSet::uniform(cube(1.0), 100, 4).points);
    assert!(u.points.iter().all(|p| cube(1.0).contains(*p)));
}

#[test]
fn a_band_that_misses_the_surface_gives_an_empty_set_not_a_hang() {
    let far = Aabb::new(Vec3::splat(5.0), Vec3::splat(6.0));
    let s = SampleSet::near_surface(&Ball, far, 0.01, 100, 1);
    assert!(s.points.is_empty());
    assert_eq!(s.requested, 100);
    let s = SampleSet::near_surface_brute(&Ball, far, 0.01, 10, 1);
    assert!(s.points.is_empty());
    assert_eq!(s.attempts, 1000 * 10 + 100_000);
    assert!(
        SampleSet::on_surface(&Ball, far, 0.01, 10, 1, 1e-6)
            .points
            .is_empty()
    );
    assert!(SampleSet::uniform(Aabb::EMPTY, 10, 1).points.is_empty());
    assert!(
        SampleSet::near_surface(&Ball, cube(1.5), f32::NAN, 10, 1)
            .points
            .is_empty()
    );
}

#[test]
fn central_difference_gradients_of_an_exact_field_are_unit_and_radial() {
    let s = SampleSet::uniform(cube(1.5), 500, 2);
    let pts: Vec<Vec3> = s.points.into_iter().filter(|p| p.length() > 0.1).collect();
    for (p, g) in pts.iter().zip(gradients(&Ball, &pts, 1e-3)) {
        assert!((g.length() - 1.0).abs() < 1e-3, "{p}: {g}");
        assert!(g.normalize().dot(p.normalize()) > 0.9999);
    }
}
