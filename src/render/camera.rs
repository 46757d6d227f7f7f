//! Cameras: pinhole (eye, target, up, vertical field of view) and orthographic (eye, target, up,
//! view height). Both map a pixel to a [`Ray`]; pixel `(0, 0)` is the top-left corner.

use glam::Vec3;

use crate::error::{Error, Result};
use crate::march::Ray;

/// How the image plane maps to rays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// All rays start at the eye; `tan_half_fov` is `tan(fov_y / 2)`.
    Pinhole {
        /// Tangent of half the vertical field of view.
        tan_half_fov: f32,
    },
    /// All rays are parallel to the view direction; the image spans `height` world units
    /// vertically.
    Orthographic {
        /// World height of the image.
        height: f32,
    },
}

/// A camera with an orthonormal frame (`right`, `up`, `forward`), right-handed:
/// `right = forward x up_hint`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position (the centre of the image plane for an orthographic camera).
    pub eye: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit image-right direction.
    pub right: Vec3,
    /// Unit image-up direction.
    pub up: Vec3,
    /// Pinhole or orthographic.
    pub projection: Projection,
}

fn frame(eye: Vec3, target: Vec3, up: Vec3) -> Result<(Vec3, Vec3, Vec3)> {
    if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "camera eye {eye}, target {target} and up {up} must be finite"
        )));
    }
    // In f64: the f32 length of target - eye overflows beyond ~1e19, which said "the same
    // point" about an eye at 1e38 and a target at the origin.
    let forward = (target.as_dvec3() - eye.as_dvec3())
        .try_normalize()
        .map(|f| f.as_vec3())
        .ok_or_else(|| {
            Error::InvalidArgument(format!("camera eye and target are the same point {eye}"))
        })?;
    let right = forward.cross(up).try_normalize().ok_or_else(|| {
        Error::InvalidArgument(format!(
            "camera up {up} is zero or parallel to the view direction {forward}"
        ))
    })?;
    Ok((forward, right, right.cross(forward)))
}

impl Camera {
    /// A pinhole camera at `eye` looking at `target`, `up` roughly up, vertical field of view
    /// `fov_degrees` in `(0, 180)`.
    pub fn pinhole(eye: Vec3, target: Vec3, up: Vec3, fov_degrees: f32) -> Result<Camera> {
        if !(fov_degrees > 0.0 && fov_degrees < 180.0) {
            return Err(Error::InvalidArgument(format!(
                "field of view {fov_degrees} degrees must be between 0 and 180"
            )));
        }
        let (forward, right, up) = frame(eye, target, up)?;
        Ok(Camera {
            eye,
            forward,
            right,
            up,
            projection: Projection::Pinhole {
                tan_half_fov: (fov_degrees.to_radians() * 0.5).tan(),
            },
        })
    }

    /// An orthographic camera: parallel rays along `target - eye`, the image centred on `eye`
    /// and `height` world units tall.
    pub fn orthographic(eye: Vec3, target: Vec3, up: Vec3, height: f32) -> Result<Camera> {
        if !(height.is_finite() && height > 0.0) {
            return Err(Error::InvalidArgument(format!(
                "orthographic view height {height} must be a positive number"
            )));
        }
        let (forward, right, up) = frame(eye, target, up)?;
        Ok(Camera {
            eye,
            forward,
            right,
            up,
            projection: Projection::Orthographic { height },
        })
    }

    /// The ray through image position `(x, y)` in pixels (`(0, 0)` the top-left corner, pixel
    /// centres at `+0.5`) of a `width` x `height` image. Square pixels: the vertical extent is
    /// fixed by the projection, the horizontal one follows the aspect ratio.
    #[must_use]
    #[inline]
    pub fn ray(&self, x: f32, y: f32, width: u32, height: u32) -> Ray {
        let h = height as f32;
        // Image-plane coordinates in units of half the image height.
        let u = (2.0 * x - width as f32) / h;
        let v = (h - 2.0 * y) / h;
        match self.projection {
            Projection::Pinhole { tan_half_fov } => {
                let d = self.forward + (self.right * u + self.up * v) * tan_half_fov;
                Ray {
                    origin: self.eye,
                    dir: d.normalize(),
                }
            }
            Projection::Orthographic { height } => Ray {
                origin: self.eye + (self.right * u + self.up * v) * (0.5 * height),
                dir: self.forward,
            },
        }
    }

    /// The ray through the centre of pixel `(i, j)`.
    #[must_use]
    #[inline]
    pub fn pixel_ray(&self, i: u32, j: u32, width: u32, height: u32) -> Ray {
        self.ray(i as f32 + 0.5, j as f32 + 0.5, width, height)
    }

    /// Size of a pixel at unit distance along the axis, for a pinhole camera (the slope of a
    /// pixel's cone, [`crate::march::MarchConfig::pixel_eps`]); `None` for an orthographic
    /// camera, whose pixels have the constant size [`Camera::ortho_pixel_size`].
    #[must_use]
    pub fn pixel_slope(&self, image_height: u32) -> Option<f32> {
        match self.projection {
            Projection::Pinhole { tan_half_fov } => {
                Some(2.0 * tan_half_fov / image_height.max(1) as f32)
            }
            Projection::Orthographic { .. } => None,
        }
    }

    /// World size of a pixel of an orthographic camera (`None` for a pinhole).
    #[must_use]
    pub fn ortho_pixel_size(&self, image_height: u32) -> Option<f32> {
        match self.projection {
            Projection::Orthographic { height } => Some(height / image_height.max(1) as f32),
            Projection::Pinhole { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_at_the_target_and_corners_span_the_fov() {
        let c = Camera::pinhole(Vec3::new(0.0, 0.0, -5.0), Vec3::ZERO, Vec3::Y, 90.0).unwrap();
        let r = c.ray(50.0, 50.0, 100, 100);
        assert!((r.dir - Vec3::Z).length() < 1e-6);
        // Top edge centre: 45 degrees up.
        let top = c.ray(50.0, 0.0, 100, 100);
        assert!((top.dir.y - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
        // Right-handed: right = forward x up = -x for this view.
        assert!(c.ray(100.0, 50.0, 100, 100).dir.x < 0.0);
    }

    #[test]
    fn orthographic_rays_are_parallel_and_span_the_height() {
        let c = Camera::orthographic(Vec3::new(0.0, 0.0, -5.0), Vec3::ZERO, Vec3::Y, 4.0).unwrap();
        let a = c.ray(0.0, 0.0, 200, 100);
        let b = c.ray(200.0, 100.0, 200, 100);
        assert_eq!(a.dir, Vec3::Z);
        assert!((a.origin.y - 2.0).abs() < 1e-6 && (b.origin.y + 2.0).abs() < 1e-6);
        assert!(
            (a.origin.x - 4.0).abs() < 1e-6,
            "aspect 2 doubles the width"
        );
    }

    #[test]
    fn degenerate_cameras_are_refused() {
        assert!(Camera::pinhole(Vec3::ZERO, Vec3::ZERO, Vec3::Y, 40.0).is_err());
        assert!(Camera::pinhole(Vec3::ZERO, Vec3::Y, Vec3::Y, 40.0).is_err());
        assert!(Camera::pinhole(Vec3::ZERO, Vec3::Z, Vec3::Y, 180.0).is_err());
        assert!(Camera::orthographic(Vec3::ZERO, Vec3::Z, Vec3::Y, 0.0).is_err());
    }
}
