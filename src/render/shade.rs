//! Shading from the field itself: Lambert diffuse, hard shadows (a shadow ray sphere-traced to the
//! light), soft shadows (I. Quilez's penumbra estimate `k d / t`, iquilezles.org/articles/rmshadows)
//! and ambient occlusion (Quilez's five samples along the normal, as in his "Rendering worlds
//! with two triangles", 2008).

use glam::Vec3;

use crate::march::{MarchConfig, Ray, ray_box, sphere_trace};
use crate::sdf::Sdf;

/// Shadow model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shadows {
    /// No shadows.
    None,
    /// A shadow ray to the light: lit or not.
    Hard,
    /// Penumbrae from the closest approach of the shadow ray: `k` sets the sharpness (8 is a
    /// soft pencil, 32 nearly hard).
    Soft {
        /// Sharpness.
        k: f32,
    },
}

/// How surfaces are lit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadeConfig {
    /// Unit direction towards a directional light.
    pub light_dir: Vec3,
    /// Shadow model.
    pub shadows: Shadows,
    /// Darken creases by ambient occlusion.
    pub ambient_occlusion: bool,
    /// Ambient light level (0..1).
    pub ambient: f32,
    /// Surface colour (linear RGB).
    pub albedo: Vec3,
    /// Length scale of the scene (occlusion sample spacing and shadow-ray offsets scale with
    /// it): about a quarter of the scene's size.
    pub scale: f32,
    /// Offset `h` of the tetrahedron normal ([`crate::march::normal_tetrahedron`]).
    pub normal_h: f32,
}

impl ShadeConfig {
    /// A light from above-right behind the camera (`right`, `up`, `forward` the camera frame),
    /// soft shadows, occlusion on.
    #[must_use]
    pub fn headlight(right: Vec3, up: Vec3, forward: Vec3, scale: f32, normal_h: f32) -> Self {
        ShadeConfig {
            light_dir: (right * 0.45 + up * 0.8 - forward * 0.4).normalize(),
            shadows: Shadows::Soft { k: 12.0 },
            ambient_occlusion: true,
            ambient: 0.18,
            albedo: Vec3::new(0.78, 0.74, 0.68),
            scale,
            normal_h,
        }
    }
}

/// Linear colour of a surface point `p` with unit normal `n`.
#[must_use]
pub fn shade_point(
    field: &dyn Sdf,
    p: Vec3,
    n: Vec3,
    cfg: &ShadeConfig,
    march: &MarchConfig,
) -> Vec3 {
    let l = cfg.light_dir;
    let lambert = n.dot(l).max(0.0);
    let lit = if lambert > 0.0 {
        lambert * shadow(field, p, n, cfg, march)
    } else {
        0.0
    };
    let ao = if cfg.ambient_occlusion {
        ambient_occlusion(field, p, n, cfg.scale)
    } else {
        1.0
    };
    cfg.albedo * (cfg.ambient * ao + (1.0 - cfg.ambient) * lit)
}

/// Light visibility in `[0, 1]` from `p` towards the light.
#[must_use]
pub fn shadow(field: &dyn Sdf, p: Vec3, n: Vec3, cfg: &ShadeConfig, march: &MarchConfig) -> f32 {
    // Leave the surface first: the shadow ray would otherwise hit its own start point. On a
    // grid the interpolant wobbles within about a voxel of the surface (normal_h is half a
    // voxel there), which would otherwise shadow flat faces in stripes.
    let start = p + n
        * (4.0 * march.eps)
            .max(1e-3 * cfg.scale)
            .max(2.0 * cfg.normal_h);
    match cfg.shadows {
        Shadows::None => 1.0,
        Shadows::Hard => {
            let ray = Ray {
                origin: start,
                dir: cfg.light_dir,
            };
            let cfg = MarchConfig {
                pixel_eps: None,
                ..*march
            };
            if sphere_trace(field, &ray, &cfg).is_hit() {
                0.0
            } else {
                1.0
            }
        }
        Shadows::Soft { k } => {
            // The penumbra ratio k d / t magnifies field error near the start; on a grid, skip
            // the first two voxels (4 normal_h), where interpolation error bands it.
            let t0 = (0.01 * cfg.scale).max(4.0 * cfg.normal_h);
            // Nothing occludes outside the field's bounds, and there a grid's field is only a
            // loose lower bound (a few voxels near its box) that would read as a near miss.
            let ray = Ray {
                origin: start,
                dir: cfg.light_dir,
            };
            let t_max = match field.bounds() {
                Some(b) => match ray_box(&ray, &b) {
                    Some((_, t1)) => t1.min(march.far),
                    None => return 1.0,
                },
                None => march.far,
            };
            soft_shadow(field, &ray, k, (t0, t_max), cfg.scale, march)
        }
    }
}

/// Quilez's soft shadow: march towards the light (up to `t_max`) and keep `min(k d / t)`, the narrowest angle
/// (relative to `k`) at which the ray passed a surface. With S. Aaltonen's refinement (GDC 2018,
/// in Quilez's article): the spheres of two successive samples locate the closest approach
/// between them, so the estimate does not band with the sample spacing (visible on grids, whose
/// interpolated distances make the spacing irregular).
fn soft_shadow(
    field: &dyn Sdf,
    ray: &Ray,
    k: f32,
    (t0, t_max): (f32, f32),
    scale: f32,
    march: &MarchConfig,
) -> f32 {
    let inv_l = 1.0 / field.lipschitz().max(1.0);
    let mut res = 1.0f32;
    let mut t = t0;
    // Radius of the previous sample's sphere and the step taken since (0: no previous sample).
    let mut prev = 0.0f32;
    let mut step = 0.0f32;
    for _ in 0..march.max_steps.min(128) {
        // Stop before sampling past the bounds: a grid's value just outside its box is a
        // conservative floor (about a voxel), which would read as a near miss.
        if t > t_max {
            break;
        }
        // March by the lower bound; measure the closest approach by the estimate (the same
        // number except outside a narrow band, see `Sdf::distance_and_estimate`).
        let (lower, estimate) = field.distance_and_estimate(ray.at(t));
        if lower * inv_l < march.eps {
            return 0.0;
        }
        let d = estimate * inv_l;
        // Closest approach between this sample and the previous one: the spheres of radius
        // `prev` (a step `step` back) and `d` meet in a circle `y` back from t, of radius dd.
        // (Quilez's form y = d^2 / 2 prev assumes the step equals prev; ours is clamped.) Only
        // a circle between the two samples is a closest approach; otherwise (one sphere inside
        // the other, the ray moving straight away) the sample itself is used.
        let y = if step > 0.0 {
            (d * d - prev * prev + step * step) / (2.0 * step)
        } else {
            0.0
        };
        let (y, dd) = if y > 0.0 && y < step && y < d {
            (y, (d * d - y * y).sqrt())
        } else {
            (0.0, d)
        };
        res = res.min(k * dd / (t - y).max(1e-6));
        prev = d;
        step = (lower * inv_l).clamp(0.005 * scale, 0.5 * scale);
        t += step;
        if res < 1e-3 {
            break;
        }
    }
    res.clamp(0.0, 1.0)
}

/// Quilez's ambient occlusion: at five heights `h` along the normal, an unoccluded exact field
/// would read `h`; the shortfall `h - f`, weighted down with height, darkens the point.
#[must_use]
pub fn ambient_occlusion(field: &dyn Sdf, p: Vec3, n: Vec3, scale: f32) -> f32 {
    let mut occ = 0.0;
    let mut weight = 1.0;
    for i in 0..5 {
        let h = scale * (0.01 + 0.12 * i as f32 / 4.0);
        let (_, d) = field.distance_and_estimate(p + n * h);
        occ += (h - d) * weight;
        weight *= 0.95;
    }
    (1.0 - 3.0 * occ / scale).clamp(0.0, 1.0)
}

/// Background colour for a ray that hit nothing: a vertical gradient.
#[must_use]
pub fn background(dir: Vec3, up: Vec3) -> Vec3 {
    let s = 0.5 * (dir.dot(up) + 1.0);
    Vec3::new(0.28, 0.30, 0.34).lerp(Vec3::new(0.62, 0.70, 0.82), s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::{SdfExt, plane, sphere};

    #[test]
    fn a_sphere_on_a_plane_shadows_the_plane_below_it() {
        let scene = plane(Vec3::Y, 0.0).union(sphere(0.5).translate(Vec3::new(0.0, 0.6, 0.0)));
        let march = MarchConfig::default();
        for shadows in [Shadows::Hard, Shadows::Soft { k: 16.0 }] {
            let cfg = ShadeConfig {
                light_dir: Vec3::Y,
                shadows,
                ambient_occlusion: false,
                ambient: 0.0,
                albedo: Vec3::ONE,
                scale: 1.0,
                normal_h: 1e-3,
            };
            let under = shade_point(&scene, Vec3::ZERO, Vec3::Y, &cfg, &march);
            let open = shade_point(&scene, Vec3::new(3.0, 0.0, 0.0), Vec3::Y, &cfg, &march);
            assert!(under.x < 0.05, "{shadows:?}: {under}");
            assert!(open.x > 0.95, "{shadows:?}: {open}");
        }
    }

    #[test]
    fn occlusion_is_one_on_an_open_plane_and_less_in_a_crease() {
        let floor = plane(Vec3::Y, 0.0);
        assert!((ambient_occlusion(&floor, Vec3::ZERO, Vec3::Y, 1.0) - 1.0).abs() < 1e-5);
        // Floor meeting a wall (solid where x < 0): a point on the floor next to the wall.
        let crease = floor.union(plane(Vec3::X, 0.0));
        assert!(ambient_occlusion(&crease, Vec3::new(0.05, 0.0, 0.0), Vec3::Y, 1.0) < 0.9);
    }
}
