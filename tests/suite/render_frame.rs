//! The frame loop: deterministic across thread counts, and its statistics match its traces.

use sdfbake::march::Method;
use sdfbake::render::{Camera, Field, RenderConfig, RenderStats, ShadeConfig, render};
use sdfbake::sdf::scenes;

#[test]
fn one_thread_and_many_threads_render_the_same_frame() {
    let s = scenes::scene("csg").unwrap();
    let field = Field::Analytic {
        sdf: s.sdf,
        view: Some(s.view),
    }
    .baked(40)
    .unwrap();
    let v = s.view;
    let cam = Camera::pinhole(v.eye, v.target, v.up, v.fov_degrees).unwrap();
    let cfg = RenderConfig {
        width: 61, // not a multiple of the tile size
        height: 37,
        march: field.march_config(v.eye),
        shading: Some(ShadeConfig::headlight(
            cam.right,
            cam.up,
            cam.forward,
            field.scale(),
            field.normal_h(),
        )),
        normals: None,
    };
    for method in [Method::Sphere, Method::Enhanced, Method::Dda] {
        let m = field.marcher(method).unwrap();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| render(&m, &cam, &cfg));
        let many = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap()
            .install(|| render(&m, &cam, &cfg));
        assert_eq!(one.traces, many.traces, "{method:?}");
        assert_eq!(one.normals, many.normals);
        assert_eq!(one.shaded, many.shaded);
        assert_eq!(one.stats, RenderStats::from_traces(&one.traces));
        assert!(one.stats.hits > 0 && one.stats.hits < one.stats.rays);
        // Every pixel was traced: a hit's normal is unit length, a miss's colour is the sky.
        for (t, n) in one.traces.iter().zip(&one.normals) {
            if t.is_hit() {
                assert!((n.length() - 1.0).abs() < 1e-4);
            }
        }
    }
    // The analytic field refuses DDA rather than marching something else.
    let a = scenes::scene("sphere").unwrap();
    let f = Field::Analytic {
        sdf: a.sdf,
        view: None,
    };
    assert!(f.marcher(Method::Dda).is_err());
}

#[test]
fn soft_shadows_on_a_grid_match_the_analytic_field_near_the_box_boundary() {
    // Regression: shadow rays sampled the grid just past its sample box, where its field is only
    // a floor of about a voxel, and lit faces near the boundary came out speckled and banded.
    // Oracle: the same shadow computed on the analytic sphere the grid was baked from.
    use glam::Vec3;
    use sdfbake::march::MarchConfig;
    use sdfbake::render::shade::shadow;
    use sdfbake::sdf::{Sdf, sphere};
    let s = sphere(1.0);
    let grid = Field::Analytic {
        sdf: Box::new(s),
        view: None,
    }
    .baked(64)
    .unwrap();
    let march = MarchConfig::default();
    let mut worst = 0.0f32;
    for i in 0..40 {
        let a = i as f32 * 0.157;
        let n = Vec3::new(a.cos(), 0.3 * (a * 1.7).sin(), a.sin()).normalize();
        let p = n; // on the unit sphere
        for light in [
            Vec3::Y,
            Vec3::new(0.2, 0.98, 0.0),
            Vec3::new(-0.5, 0.7, 0.5),
        ] {
            let light = light.normalize();
            if n.dot(light) <= 0.05 {
                continue;
            }
            let cfg = |f: &dyn Sdf, h: f32| ShadeConfig {
                light_dir: light,
                shadows: sdfbake::render::Shadows::Soft { k: 12.0 },
                ambient_occlusion: false,
                ambient: 0.0,
                albedo: Vec3::ONE,
                scale: 0.25 * f.bounds().unwrap().diagonal(),
                normal_h: h,
            };
            let g = grid.sdf();
            let sg = shadow(g, p, n, &cfg(g, grid.normal_h()), &march);
            let sa = shadow(&s, p, n, &cfg(&s, grid.normal_h()), &march);
            worst = worst.max((sg - sa).abs());
        }
    }
    assert!(
        worst < 0.15,
        "grid soft shadow differs from the analytic one by {worst}"
    );
}
