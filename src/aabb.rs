//! Axis-aligned bounding boxes in world space.

use glam::Vec3;

/// An axis-aligned box `[min, max]`. A box with `min > max` on any axis is empty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// The empty box: growing it by a point gives that point.
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// A box from its corners.
    #[must_use]
    pub const fn new(min: Vec3, max: Vec3) -> Self {
        Aabb { min, max }
    }

    /// The smallest box holding every point (empty for no points).
    #[must_use]
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points.into_iter().fold(Aabb::EMPTY, |b, p| b.grown(p))
    }

    /// True when the box holds no point.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// This box grown to hold `p`.
    #[must_use]
    pub fn grown(&self, p: Vec3) -> Self {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The smallest box holding both boxes.
    #[must_use]
    pub fn union(&self, other: &Aabb) -> Self {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// This box with every face moved outward by `r` (inward for negative `r`).
    #[must_use]
    pub fn padded(&self, r: f32) -> Self {
        Aabb {
            min: self.min - Vec3::splat(r),
            max: self.max + Vec3::splat(r),
        }
    }

    /// Edge lengths (`max - min`).
    #[must_use]
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }

    /// Centre point.
    #[must_use]
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Length of the diagonal.
    #[must_use]
    pub fn diagonal(&self) -> f32 {
        self.size().length()
    }

    /// True when `p` lies in the closed box.
    #[must_use]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The point of the box nearest to `p` (`p` itself when inside).
    #[must_use]
    pub fn clamp(&self, p: Vec3) -> Vec3 {
        p.clamp(self.min, self.max)
    }

    /// Euclidean distance from `p` to the box (0 inside).
    #[must_use]
    pub fn distance(&self, p: Vec3) -> f32 {
        (p - self.clamp(p)).length()
    }

    /// Distance from `p` to the farthest point of the box: an upper bound on the distance to
    /// anything inside it.
    #[must_use]
    pub fn max_distance(&self, p: Vec3) -> f32 {
        (p - self.min).abs().max((p - self.max).abs()).length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_is_zero_inside_and_euclidean_outside() {
        let b = Aabb::new(Vec3::ZERO, Vec3::ONE);
        assert_eq!(b.distance(Vec3::splat(0.5)), 0.0);
        assert!((b.distance(Vec3::new(2.0, 2.0, 0.5)) - 2f32.sqrt()).abs() < 1e-6);
        assert!((b.max_distance(Vec3::ZERO) - 3f32.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn empty_box_grows_to_a_point() {
        assert!(Aabb::EMPTY.is_empty());
        let b = Aabb::EMPTY.grown(Vec3::X);
        assert_eq!(b, Aabb::new(Vec3::X, Vec3::X));
        assert!(!b.is_empty());
    }
}
