//! Convergence of trilinear grids baked straight from exact fields: second order near the
//! surface for the sphere and the torus (with the sphere's error under the interpolation
//! bound implied by the voxel size), first order at the edges and corners of a box (exact
//! near its faces), and a renderer's hits measured through the sweep.

use glam::{Vec2, Vec3, Vec3Swizzles};
use sdfbake::Aabb;
use sdfbake::bake::bake_field;
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::measure::reference::{Feature, Reference, cuboid_feature};
use sdfbake::measure::sweep::{Baked, RenderStats, SweepConfig, feature_verdict, markdown};
use sdfbake::measure::{gradient_at, sweep};
use sdfbake::query::closest_point_triangle::closest_point_segment;
use sdfbake::sdf::Sdf;
use sdfbake::sdf::primitives::Cuboid;

struct Ball;
impl Sdf for Ball {
    fn distance(&self, p: Vec3) -> f32 {
        p.length() - 1.0
    }
}

struct Ring;
impl Sdf for Ring {
    fn distance(&self, p: Vec3) -> f32 {
        Vec2::new(p.xz().length() - 1.0, p.y).length() - 0.35
    }
}

const HALF: Vec3 = Vec3::new(0.8, 0.6, 0.4);
struct Brick;
impl Sdf for Brick {
    fn distance(&self, p: Vec3) -> f32 {
        let q = p.abs() - HALF;
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
    }
}

/// The box's feature near `p`, by brute force over its 8 corners and 12 edge segments.
fn brick_feature(p: Vec3, radius: f32) -> Feature {
    let corners: Vec<Vec3> = (0..8)
        .map(|o: u32| {
            Vec3::new(
                if o & 1 == 0 { -HALF.x } else { HALF.x },
                if o & 2 == 0 { -HALF.y } else { HALF.y },
                if o & 4 == 0 { -HALF.z } else { HALF.z },
            )
        })
        .collect();
    if corners.iter().any(|c| (p - *c).length() < radius) {
        return Feature::Corner;
    }
    for a in 0..8u32 {
        for b in a + 1..8 {
            // Corners differing in one coordinate span an edge.
            if (a ^ b).count_ones() == 1 {
                let (q, _) = closest_point_segment(p, corners[a as usize], corners[b as usize]);
                if (p - q).length() < radius {
                    return Feature::Edge;
                }
            }
        }
    }
    Feature::Face
}

fn bounds_of(r: f32, y: f32) -> Aabb {
    Aabb::new(Vec3::new(-r, -y, -r), Vec3::new(r, y, r))
}

fn reference(name: &str, f: Box<dyn Sdf>, b: Aabb, features: bool) -> Reference {
    Reference::analytic(
        name,
        "test field",
        f,
        b,
        features
            .then(|| Box::new(brick_feature) as Box<dyn Fn(Vec3, f32) -> Feature + Send + Sync>),
    )
}

fn field_bake<'a>(f: &'a dyn Sdf, b: Aabb) -> impl FnMut(u32) -> sdfbake::Result<Baked> + 'a {
    move |res| {
        let spec = GridSpec::from_bounds_res(b, res, 4.0)?;
        let t = std::time::Instant::now();
        let grid = bake_field(f, &spec, None);
        Ok(Baked {
            seconds: t.elapsed().as_secs_f64(),
            bytes: spec.dense_bytes(),
            grid,
        })
    }
}

fn config(res: &[u32]) -> SweepConfig {
    SweepConfig {
        resolutions: res.to_vec(),
        samples: 8000,
        band_voxels: 2.0,
        seed: 3,
        gradient: true,
        repeats: 1,
        min_bake_seconds: 0.0,
    }
}

#[test]
fn sphere_and_torus_grids_converge_at_second_order_near_the_surface() {
    let res = [24, 32, 48, 64, 96, 128];
    let cases: [(&str, Box<dyn Sdf>, Aabb); 2] = [
        ("sphere", Box::new(Ball), bounds_of(1.0, 1.0)),
        ("torus", Box::new(Ring), bounds_of(1.35, 0.35)),
    ];
    for (name, f, b) in cases {
        let field: &dyn Sdf = if name == "sphere" { &Ball } else { &Ring };
        let r = reference(name, f, b, false);
        let s = sweep(
            &config(&res),
            &r,
            None,
            &mut field_bake(field, b),
            None,
            None,
        )
        .unwrap();
        let order = s.convergence_order().unwrap();
        assert!((1.7..=2.3).contains(&order), "{name}: order {order}");
        assert_eq!(s.rows.len(), res.len());
        for row in &s.rows {
            assert_eq!(row.near.count, 8000, "{name} res {}", row.res);
        }
        // The gradient of a trilinear interpolant is first-order accurate, so |grad| - 1
        // shrinks like h.
        let hs: Vec<f64> = s.rows.iter().map(|r| r.voxel_size as f64).collect();
        let g: Vec<f64> = s
            .rows
            .iter()
            .map(|r| r.near.gradient.unwrap().rms)
            .collect();
        let go = sdfbake::measure::convergence_order(&hs, &g).unwrap().order;
        assert!(go > 0.8, "{name}: gradient order {go} ({g:?})");
        if name == "sphere" {
            // Trilinear interpolation of a C2 field errs by at most h^2/8 times the sum of the
            // largest |second derivatives| on the cell. For |p| - 1 the diagonal of the
            // Hessian sums to 2/r, so near the surface the error is below h^2 / (4 r_min),
            // r_min = 1 - band - sqrt(3) h the smallest radius in any cell the band touches.
            for row in &s.rows {
                let h = row.voxel_size as f64;
                let r_min = 1.0 - row.band as f64 - 3f64.sqrt() * h;
                let bound = h * h / (4.0 * r_min);
                assert!(
                    row.near.max <= bound * 1.001 + 1e-6,
                    "res {}: {} > {bound}",
                    row.res,
                    row.near.max
                );
                // Trilinear interpolation of a convex field never underestimates it: no
                // negative error beyond rounding.
                assert!(row.near.bias > 0.0);
            }
        }
    }
}

#[test]
fn the_box_degrades_at_edges_and_corners_and_the_report_says_so() {
    let b = Aabb::new(-HALF, HALF);
    // The library's classifier agrees with the brute-force one used here.
    let probe = sdfbake::measure::SampleSet::uniform(b.padded(0.2), 5000, 8);
    let lib = Cuboid { half: HALF };
    for p in &probe.points {
        assert_eq!(
            cuboid_feature(&lib, *p, 0.07),
            brick_feature(*p, 0.07),
            "at {p}"
        );
    }
    let r = reference("box", Box::new(Brick), b, true);
    let res = [32, 48, 64, 96, 128, 192];
    let s = sweep(
        &config(&res),
        &r,
        None,
        &mut field_bake(&Brick, b),
        None,
        None,
    )
    .unwrap();
    let rounding = 16.0 * f32::EPSILON as f64;
    for row in &s.rows {
        let f = row.features.unwrap();
        assert_eq!(f.face.count + f.edge.count + f.corner.count, row.near.count);
        // Away from edges the field is linear in every cell: exact up to rounding.
        assert!(
            f.face.max <= rounding,
            "res {}: face {}",
            row.res,
            f.face.max
        );
        // At edges it is not: orders of magnitude more.
        assert!(
            f.edge.max > 1e3 * rounding,
            "res {}: edge {}",
            row.res,
            f.edge.max
        );
    }
    assert!(s.rows.last().unwrap().features.unwrap().face.count > 1000);
    let edge = s.orders.edge_rms.unwrap().order;
    let corner = s.orders.corner_rms.unwrap().order;
    assert!((0.5..1.7).contains(&edge), "edge order {edge}");
    assert!((0.5..1.7).contains(&corner), "corner order {corner}");
    assert!(s.convergence_order().unwrap() < 1.7);
    let verdict = feature_verdict(&s).unwrap();
    assert!(
        verdict.contains("degrades at edges and corners"),
        "{verdict}"
    );
    assert!(verdict.contains("f32 rounding"), "{verdict}");
    let md = markdown(&s, "");
    assert!(md.contains("## Where the error is"));
    assert!(md.contains(&verdict));
    // A smooth shape gets no such verdict.
    let ball = reference("sphere", Box::new(Ball), bounds_of(1.0, 1.0), false);
    let s = sweep(
        &config(&[16, 24]),
        &ball,
        None,
        &mut field_bake(&Ball, bounds_of(1.0, 1.0)),
        None,
        None,
    )
    .unwrap();
    assert!(feature_verdict(&s).is_none());
    assert!(!markdown(&s, "").contains("Where the error is"));
}

/// A plain sphere tracer over a grid (the test's own, until the marchers land): rays from
/// (0, 0, 3) through a 24 x 24 image of the unit sphere, stepping by `|G| / sqrt 3` (the grid's
/// Lipschitz bound) until `|G| < 1e-5`.
fn trace(grid: &DenseGrid) -> RenderStats {
    let t = std::time::Instant::now();
    let eye = Vec3::new(0.0, 0.0, 3.0);
    let (mut hits, mut normals, mut steps, mut rays) = (Vec::new(), Vec::new(), 0u64, 0usize);
    for j in 0..24 {
        for i in 0..24 {
            let target = Vec3::new(
                -1.2 + 2.4 * (i as f32 + 0.5) / 24.0,
                -1.2 + 2.4 * (j as f32 + 0.5) / 24.0,
                0.0,
            );
            let dir = (target - eye).normalize();
            rays += 1;
            let mut tt = 0.0;
            for _ in 0..400 {
                steps += 1;
                let p = eye + dir * tt;
                let d = grid.sample(p);
                if d.abs() < 1e-5 {
                    hits.push(p);
                    normals.push(gradient_at(grid, p, grid.spec().voxel_size * 0.1));
                    break;
                }
                tt += d / 3f32.sqrt();
                if tt > 6.0 {
                    break;
                }
            }
        }
    }
    RenderStats {
        seconds: t.elapsed().as_secs_f64(),
        rays,
        mean_steps: steps as f64 / rays as f64,
        hits,
        normals,
    }
}

#[test]
fn rendered_hits_of_a_sphere_grid_are_measured_against_the_field() {
    let b = bounds_of(1.0, 1.0);
    let r = reference("sphere", Box::new(Ball), b, false);
    let res = [16, 32, 64];
    let s = sweep(
        &config(&res),
        &r,
        None,
        &mut field_bake(&Ball, b),
        Some(&trace),
        None,
    )
    .unwrap();
    for row in &s.rows {
        let x = row.render.unwrap();
        assert_eq!(x.rays, 576);
        // The image centre region sees the sphere: about pi/4 * (2/2.4)^2 of the pixels less
        // perspective; at least a third.
        assert!(x.hits > 192, "{x:?}");
        assert_eq!(x.surface_error.count, x.hits);
        // At a hit |G| < 1e-5, so |f| <= 1e-5 + the grid's interpolation error there, which is
        // below h^2 / (4 r_min) (see the convergence test).
        let h = row.voxel_size as f64;
        let bound = h * h / (4.0 * (1.0 - 3f64.sqrt() * h)) + 1e-5;
        assert!(
            x.surface_error.max <= bound * 1.001,
            "res {}: {:?} > {bound}",
            row.res,
            x.surface_error
        );
        assert!(x.mean_steps > 1.0);
    }
    let n = |i: usize| s.rows[i].render.unwrap().normal_error_deg.mean;
    assert!(n(2) < n(0) / 4.0, "normal error {} -> {}", n(0), n(2));
    let md = markdown(&s, "");
    assert!(md.contains("## Rendering"));
    let csv = sdfbake::measure::sweep::csv(&s);
    assert!(csv.lines().next().unwrap().contains("mean_steps"));
}
