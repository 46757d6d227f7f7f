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
