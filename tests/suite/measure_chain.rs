//! The chain analytic -> mesh -> grid on an icosphere: the mesh reference against brute-force
//! oracles, the tessellation / grid split adding up (triangle inequality per sample and on the
//! maxima), the tessellation error under the inscribed-mesh bound, and both parts in the report.

use glam::Vec3;
use sdfbake::Aabb;
use sdfbake::bake::bake_field;
use sdfbake::grid::GridSpec;
use sdfbake::measure::reference::Reference;
use sdfbake::measure::sweep::{Baked, SweepConfig, csv, markdown};
use sdfbake::measure::{SampleSet, split, sweep};
use sdfbake::mesh::TriMesh;
use sdfbake::query::{MeshSdf, SignMethod};
use sdfbake::query::{
    QueryScratch, closest_point_mesh_brute, closest_point_triangle, winding_number_exact,
};
use sdfbake::sdf::Sdf;

struct Ball;
impl Sdf for Ball {
    fn distance(&self, p: Vec3) -> f32 {
        p.length() - 1.0
    }
}

/// An icosphere of the unit sphere (inscribed: every vertex on the sphere), outward.
fn icosphere(subdiv: u32) -> TriMesh {
    sdfbake::mesh::shapes::icosphere(1.0, subdiv).unwrap()
}

/// `1 - (distance from the centre to the nearest point of the mesh)`: for a mesh inscribed
/// in the unit sphere and star-shaped about its centre, no point of the sphere is farther
/// than this from the mesh (follow the ray to the centre until it meets the mesh).
fn inscribed_gap(m: &TriMesh) -> f64 {
    let r_in = (0..m.num_triangles())
        .map(|t| {
            let [a, b, c] = m.triangle(t);
            closest_point_triangle(Vec3::ZERO, a, b, c)
                .distance_squared
                .sqrt()
        })
        .fold(f32::INFINITY, f32::min);
    1.0 - r_in as f64
}

fn cube(r: f32) -> Aabb {
    Aabb::new(Vec3::splat(-r), Vec3::splat(r))
}

#[test]
fn the_mesh_reference_matches_brute_force_distance_and_exact_winding_sign() {
    let m = icosphere(2);
    let r = MeshSdf::new(&m, SignMethod::FastWinding);
    let mut pts = SampleSet::uniform(cube(1.4), 300, 1).points;
    pts.extend(SampleSet::near_surface(&Ball, cube(1.4), 0.05, 300, 2).points);
    let mut scratch = QueryScratch::default();
    for p in pts {
        let exact = closest_point_mesh_brute(&m, p).distance();
        assert!(
            (r.closest_point(p, &mut scratch).distance() - exact).abs() <= 1e-6 * (1.0 + exact)
        );
        let inside = winding_number_exact(&m, p) > 0.5;
        let d = r.distance(p);
        assert_eq!(d < 0.0, inside, "sign at {p} (distance {d})");
        assert!((d.abs() - exact).abs() <= 1e-6 * (1.0 + exact));
    }
}

#[test]
fn tessellation_and_grid_errors_add_up_on_an_icosphere() {
    let mut tess_max = Vec::new();
    for subdiv in [2, 3] {
        let m = icosphere(subdiv);
        let mesh_field = MeshSdf::new(&m, SignMethod::FastWinding);
        let spec = GridSpec::from_bounds_res(cube(1.0), 40, 4.0).unwrap();
        let mesh_grid = bake_field(&mesh_field, &spec, None);
        let analytic_grid = bake_field(&Ball, &spec, None);
        let band = 2.0 * spec.voxel_size;
        let near = SampleSet::near_surface(&mesh_field, cube(1.0).padded(band), band, 6000, 4);
        let surf = SampleSet::on_surface(&Ball, cube(1.0), 0.02, 3000, 5, 1e-6);
        for pts in [&near.points, &surf.points] {
            let s = split(&Ball, &mesh_field, &mesh_grid, &analytic_grid, pts);
            assert_eq!(s.triangle_violations, 0);
            assert!(s.max_bound_holds(), "{s:?}");
            assert!(s.total.max <= s.tessellation.max + s.grid.max + 1e-9);
            assert_eq!(s.total.count, pts.len());
            // Both parts are really there: neither is negligible at this resolution.
            assert!(s.tessellation.max > 0.0 && s.grid.max > 0.0);
        }
        // On the sphere, the tessellation error is the distance to the mesh, bounded by the
        // inscribed gap; at the face centres it comes close to it.
        let on = split(&Ball, &mesh_field, &mesh_grid, &analytic_grid, &surf.points);
        let gap = inscribed_gap(&m);
        assert!(
            on.tessellation.max <= gap + 1e-6,
            "{} > {gap}",
            on.tessellation.max
        );
        assert!(
            on.tessellation.max >= 0.5 * gap,
            "{} << {gap}",
            on.tessellation.max
        );
        tess_max.push(on.tessellation.max);
    }
    // Halving the edges divides the tessellation error by about four (second order).
    let ratio = tess_max[0] / tess_max[1];
    assert!((3.0..5.0).contains(&ratio), "{tess_max:?}");
}

#[test]
fn a_mesh_sweep_with_its_analytic_shape_reports_both_losses() {
    let m = icosphere(3);
    let r = Reference::mesh("icosphere(3)", &m);
    let analytic = Reference::analytic(
        "scene:sphere",
        "unit sphere",
        Box::new(Ball),
        cube(1.0),
        None,
    );
    let field = r.field();
    let mut bake = |res: u32| -> sdfbake::Result<Baked> {
        let spec = GridSpec::from_bounds_res(r.bounds, res, 4.0)?;
        Ok(Baked {
            grid: bake_field(field, &spec, None),
            seconds: 0.0,
            bytes: spec.dense_bytes(),
        })
    };
    let cfg = SweepConfig {
        resolutions: vec![16, 24, 32],
        samples: 3000,
        ..SweepConfig::default()
    };
    let s = sweep(&cfg, &r, Some(&analytic), &mut bake, None, None).unwrap();
    for row in &s.rows {
        let ch = row.chain.unwrap();
        assert_eq!(ch.triangle_violations, 0);
        assert!(ch.max_bound_holds());
        // The grid part is the grid-vs-reference error the row reports near the surface.
        assert_eq!(ch.grid.max, row.near.max);
        assert_eq!(ch.grid.count, row.near.count);
    }
    let md = markdown(&s, "");
    assert!(md.contains("## Tessellation and grid error"));
    assert!(md.contains("| tessellation max |"));
    assert!(!md.contains("| NO |"));
    let head = csv(&s);
    let head = head.lines().next().unwrap();
    for c in [
        "tessellation_max",
        "grid_max",
        "total_max",
        "grid_from_analytic_rms",
    ] {
        assert!(head.split(',').any(|h| h == c), "{c} missing from {head}");
    }
}
