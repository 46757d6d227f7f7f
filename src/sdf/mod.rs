//! Signed distance fields: the [`Sdf`] trait every field implements (analytic shapes, baked
//! grids, exact mesh distance), so renderers and metrics take any of them.
//!
//! Analytic fields: [`primitives`] (sphere, cuboid, round box, torus, capsule, cylinder, plane),
//! [`ops`] (CSG, smooth blends, domain ops, composed through [`SdfExt`]) and named [`scenes`].

pub mod ops;
pub mod primitives;
pub mod scenes;

pub use ops::{SdfExt, smin};
pub use primitives::{capsule, cuboid, cylinder, plane, round_box, sphere, torus};

use glam::Vec3;

use crate::aabb::Aabb;

/// A signed distance field: negative inside, positive outside, zero on the surface, in world
/// units.
///
/// Implementations are either **Exact** (the value is the Euclidean distance to the surface) or a
/// **Bound** (the magnitude never exceeds the true distance), and say which in their docs.
/// [`Sdf::lipschitz`] tells a sphere tracer how far it may step: a step of `|f(p)| / L` never
/// crosses the surface of the field as evaluated.
pub trait Sdf: Send + Sync {
    /// Signed distance at `p`.
    fn distance(&self, p: Vec3) -> f32;

    /// Signed distances at many points (`out[i]` for `points[i]`). Panics if the lengths differ.
    /// Implementations override this where batching is faster.
    fn distance_batch(&self, points: &[Vec3], out: &mut [f32]) {
        assert_eq!(points.len(), out.len(), "distance_batch: length mismatch");
        for (o, &p) in out.iter_mut().zip(points) {
            *o = self.distance(p);
        }
    }

    /// A box that holds the whole surface (and every point where the field is negative), when
    /// the field has one. Cameras, grid specs and sample sets are built from it.
    fn bounds(&self) -> Option<Aabb> {
        None
    }

    /// An upper bound on `|f(a) - f(b)| / |a - b|` for the field as evaluated. 1 for exact
    /// distances and bounds built with 1-Lipschitz operations.
    fn lipschitz(&self) -> f32 {
        1.0
    }

    /// The value to march by and the best estimate of the distance, for shading: `(lower,
    /// estimate)`. Marchers step and stop by `lower` ([`Sdf::distance`]); soft shadows and
    /// ambient occlusion measure how near a surface passes by `estimate`. They differ only
    /// for fields that store bounds instead of distances somewhere (a narrow-band grid
    /// outside its band, where the lower bound says nothing of how far the surface really
    /// is).
    fn distance_and_estimate(&self, p: Vec3) -> (f32, f32) {
        let d = self.distance(p);
        (d, d)
    }
}

impl<T: Sdf + ?Sized> Sdf for &T {
    fn distance(&self, p: Vec3) -> f32 {
        (**self).distance(p)
    }
    fn distance_batch(&self, points: &[Vec3], out: &mut [f32]) {
        (**self).distance_batch(points, out)
    }
    fn bounds(&self) -> Option<Aabb> {
        (**self).bounds()
    }
    fn lipschitz(&self) -> f32 {
        (**self).lipschitz()
    }
    fn distance_and_estimate(&self, p: Vec3) -> (f32, f32) {
        (**self).distance_and_estimate(p)
    }
}

impl<T: Sdf + ?Sized> Sdf for Box<T> {
    fn distance(&self, p: Vec3) -> f32 {
        (**self).distance(p)
    }
    fn distance_batch(&self, points: &[Vec3], out: &mut [f32]) {
        (**self).distance_batch(points, out)
    }
    fn bounds(&self) -> Option<Aabb> {
        (**self).bounds()
    }
    fn lipschitz(&self) -> f32 {
        (**self).lipschitz()
    }
    fn distance_and_estimate(&self, p: Vec3) -> (f32, f32) {
        (**self).distance_and_estimate(p)
    }
}

impl<T: Sdf + ?Sized> Sdf for std::sync::Arc<T> {
    fn distance(&self, p: Vec3) -> f32 {
        (**self).distance(p)
    }
    fn distance_batch(&self, points: &[Vec3], out: &mut [f32]) {
        (**self).distance_batch(points, out)
    }
    fn bounds(&self) -> Option<Aabb> {
        (**self).bounds()
    }
    fn lipschitz(&self) -> f32 {
        (**self).lipschitz()
    }
    fn distance_and_estimate(&self, p: Vec3) -> (f32, f32) {
        (**self).distance_and_estimate(p)
    }
}
