//! Operations on fields: CSG (union, intersect, subtract), their smooth forms (IQ's polynomial
//! smooth minimum, the seed's `smin`), and domain ops (translate, rotate, uniform scale, round,
//! repetition). Generic structs, built fluently through [`SdfExt`].
//!
//! Every op documents what it does to exactness and keeps [`Sdf::lipschitz`] truthful. A field
//! whose Lipschitz constant is `L` is always a lower bound on `L` times the distance to its own
//! zero set (`|f(p)| = |f(p) - f(q)| <= L |p - q|` for the nearest surface point `q`), so every
//! 1-Lipschitz field below is at least a **Bound**.

use glam::{Quat, Vec3};

use super::Sdf;
use crate::aabb::Aabb;

/// Composition methods for every field, so a scene reads like the shape:
///
/// ```
/// use glam::Vec3;
/// use sdfbake::sdf::{Sdf, SdfExt, cuboid, sphere};
///
/// // The seed's scene: two blended spheres minus a box.
/// let s = sphere(1.0)
///     .translate(Vec3::new(-0.8, 0.0, 0.0))
///     .smooth_union(sphere(1.0).translate(Vec3::new(0.8, 0.0, 0.0)), 0.6)
///     .subtract(cuboid(Vec3::new(0.6, 0.6, 2.0)));
/// assert!(s.distance(Vec3::ZERO) > 0.0); // the box carved out the centre
/// assert!(s.distance(Vec3::new(-1.2, 0.0, 0.0)) < 0.0);
/// ```
pub trait SdfExt: Sdf + Sized {
    /// `min(self, other)`: points in either shape. See [`Union`].
    fn union<B: Sdf>(self, other: B) -> Union<Self, B> {
        Union { a: self, b: other }
    }
    /// `max(self, other)`: points in both shapes. See [`Intersect`].
    fn intersect<B: Sdf>(self, other: B) -> Intersect<Self, B> {
        Intersect { a: self, b: other }
    }
    /// `max(self, -other)`: `self` with `other` carved out. See [`Subtract`].
    fn subtract<B: Sdf>(self, other: B) -> Subtract<Self, B> {
        Subtract { a: self, b: other }
    }
    /// Union with a rounded seam of size `k` (the seed's `smin`). See [`SmoothUnion`].
    fn smooth_union<B: Sdf>(self, other: B, k: f32) -> SmoothUnion<Self, B> {
        SmoothUnion {
            a: self,
            b: other,
            k,
        }
    }
    /// Intersection with a rounded seam of size `k`. See [`SmoothIntersect`].
    fn smooth_intersect<B: Sdf>(self, other: B, k: f32) -> SmoothIntersect<Self, B> {
        SmoothIntersect {
            a: self,
            b: other,
            k,
        }
    }
    /// Subtraction with a rounded seam of size `k`. See [`SmoothSubtract`].
    fn smooth_subtract<B: Sdf>(self, other: B, k: f32) -> SmoothSubtract<Self, B> {
        SmoothSubtract {
            a: self,
            b: other,
            k,
        }
    }
    /// The shape moved by `offset`. See [`Translate`].
    fn translate(self, offset: Vec3) -> Translate<Self> {
        Translate {
            inner: self,
            offset,
        }
    }
    /// The shape rotated by `rotation` about the origin. See [`Rotate`].
    fn rotate(self, rotation: Quat) -> Rotate<Self> {
        let rotation = rotation.normalize();
        Rotate {
            inner: self,
            rotation,
            inverse: rotation.inverse(),
        }
    }
    /// The shape scaled by `factor` about the origin, distances scaled back. `factor` must be
    /// positive and finite. See [`Scale`].
    fn scale(self, factor: f32) -> Scale<Self> {
        Scale {
            inner: self,
            factor,
        }
    }
    /// The shape grown by `radius` (edges rounded). See [`Round`].
    fn round(self, radius: f32) -> Round<Self> {
        Round {
            inner: self,
            radius,
        }
    }
    /// Copies of the shape every `period` along each axis (an axis with a period that is not
    /// positive and finite is not repeated). See [`Repeat`].
    fn repeat(self, period: Vec3) -> Repeat<Self> {
        Repeat::new(self, period)
    }
    /// The field as a boxed trait object, for scenes chosen at run time.
    fn boxed(self) -> Box<dyn Sdf>
    where
        Self: 'static,
    {
        Box::new(self)
    }
}

impl<T: Sdf> SdfExt for T {}

fn union_bounds(a: Option<Aabb>, b: Option<Aabb>) -> Option<Aabb> {
    Some(a?.union(&b?))
}

fn intersect_bounds(a: Option<Aabb>, b: Option<Aabb>) -> Option<Aabb> {
    match (a, b) {
        (Some(a), Some(b)) => Some(Aabb::new(a.min.max(b.min), a.max.min(b.max))),
        (a, None) => a,
        (None, b) => b,
    }
}

/// `min(a, b)`. **Bound**: exact outside both shapes when both are exact, a bound inside (the
/// nearer of two interior surfaces may be covered by the other shape). Lipschitz `max(La, Lb)`.
#[derive(Clone, Copy, Debug)]
pub struct Union<A, B> {
    /// First operand.
    pub a: A,
    /// Second operand.
    pub b: B,
}

impl<A: Sdf, B: Sdf> Sdf for Union<A, B> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        self.a.distance(p).min(self.b.distance(p))
    }
    fn bounds(&self) -> Option<Aabb> {
        union_bounds(self.a.bounds(), self.b.bounds())
    }
    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }
}

/// `max(a, b)`. **Bound**: exact inside both when both are exact, a bound outside. Lipschitz
/// `max(La, Lb)`.
#[derive(Clone, Copy, Debug)]
pub struct Intersect<A, B> {
    /// First operand.
    pub a: A,
    /// Second operand.
    pub b: B,
}

impl<A: Sdf, B: Sdf> Sdf for Intersect<A, B> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        self.a.distance(p).max(self.b.distance(p))
    }
    fn bounds(&self) -> Option<Aabb> {
        intersect_bounds(self.a.bounds(), self.b.bounds())
    }
    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }
}

/// `a` minus `b`: `max(a, -b)` (the seed's `Math.max(blob, -cut)`; the receiver is kept, the
/// argument is carved out, the reverse of IQ's `opSubtraction(d1, d2)` which removes `d1` from
/// `d2`). **Bound**. Lipschitz `max(La, Lb)`.
#[derive(Clone, Copy, Debug)]
pub struct Subtract<A, B> {
    /// The shape kept.
    pub a: A,
    /// The shape carved out of `a`.
    pub b: B,
}

impl<A: Sdf, B: Sdf> Sdf for Subtract<A, B> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        self.a.distance(p).max(-self.b.distance(p))
    }
    fn bounds(&self) -> Option<Aabb> {
        self.a.bounds()
    }
    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }
}

/// Polynomial smooth minimum of IQ (the seed's `smin`): `min(a, b) - h^2 k / 4` with
/// `h = max(k - |a - b|, 0) / k`. Equal to `min` once `|a - b| >= k`, and never more than `k / 4`
/// below it. A non-positive `k` is the plain minimum.
#[must_use]
#[inline]
pub fn smin(a: f32, b: f32, k: f32) -> f32 {
    if k > 0.0 {
        let h = (k - (a - b).abs()).max(0.0) / k;
        a.min(b) - h * h * k * 0.25
    } else {
        a.min(b)
    }
}

/// Union with a rounded seam: [`smin`]`(a, b, k)`. **Bound** (not exact near the seam).
///
/// Lipschitz `max(La, Lb)`: inside the blend, with `u = a - b`, the partial derivatives of the
/// polynomial are `1 - w` and `w` with `w = (k - |u|) / 2k` in `[0, 1/2]`, so the gradient is a
/// convex combination of the operands' gradients. Bounds are the operands' union padded by
/// `k / 4`, which holds when each operand is at least its distance to its own box outside that
/// box (true of exact fields and their CSG).
#[derive(Clone, Copy, Debug)]
pub struct SmoothUnion<A, B> {
    /// First operand.
    pub a: A,
    /// Second operand.
    pub b: B,
    /// Blend size, in world units.
    pub k: f32,
}

impl<A: Sdf, B: Sdf> Sdf for SmoothUnion<A, B> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        smin(self.a.distance(p), self.b.distance(p), self.k)
    }
    fn bounds(&self) -> Option<Aabb> {
        union_bounds(self.a.bounds(), self.b.bounds()).map(|b| b.padded(self.k.max(0.0) * 0.25))
    }
    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }
}

/// Intersection with a rounded seam: `-smin(-a, -b, k)`. **Bound**; Lipschitz `max(La, Lb)` (as
/// [`SmoothUnion`]). The result is at least `max(a, b)`, so the bounds of [`Intersect`] hold.
#[derive(Clone, Copy, Debug)]
pub struct SmoothIntersect<A, B> {
    /// First operand.
    pub a: A,
    /// Second operand.
    pub b: B,
    /// Blend size, in world units.
    pub k: f32,
}

impl<A: Sdf, B: Sdf> Sdf for SmoothIntersect<A, B> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        -smin(-self.a.distance(p), -self.b.distance(p), self.k)
    }
    fn bounds(&self) -> Option<Aabb> {
        intersect_bounds(self.a.bounds(), self.b.bounds())
    }
    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }
}

/// `a` minus `b` with a rounded seam: `-smin(-a, b, k)`, at least `max(a, -b)`. **Bound**;
/// Lipschitz `max(La, Lb)`; bounds of `a`.
#[derive(Clone, Copy, Debug)]
pub struct SmoothSubtract<A, B> {
    /// The shape kept.
    pub a: A,
    /// The shape carved out of `a`.
    pub b: B,
    /// Blend size, in world units.
    pub k: f32,
}

impl<A: Sdf, B: Sdf> Sdf for SmoothSubtract<A, B> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        -smin(-self.a.distance(p), self.b.distance(p), self.k)
    }
    fn bounds(&self) -> Option<Aabb> {
        self.a.bounds()
    }
    fn lipschitz(&self) -> f32 {
        self.a.lipschitz().max(self.b.lipschitz())
    }
}

/// The shape moved by `offset`: `f(p - offset)`. Keeps exactness and the Lipschitz constant.
#[derive(Clone, Copy, Debug)]
pub struct Translate<A> {
    /// The shape.
    pub inner: A,
    /// How far it moves.
    pub offset: Vec3,
}

impl<A: Sdf> Sdf for Translate<A> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        self.inner.distance(p - self.offset)
    }
    fn bounds(&self) -> Option<Aabb> {
        let b = self.inner.bounds()?;
        Some(Aabb::new(b.min + self.offset, b.max + self.offset))
    }
    fn lipschitz(&self) -> f32 {
        self.inner.lipschitz()
    }
}

/// The shape rotated about the origin: `f(R^-1 p)`. A rotation is an isometry, so exactness and
/// the Lipschitz constant are kept.
#[derive(Clone, Copy, Debug)]
pub struct Rotate<A> {
    /// The shape.
    pub inner: A,
    /// The rotation applied to the shape (unit quaternion).
    pub rotation: Quat,
    /// Its inverse, applied to the query point.
    pub inverse: Quat,
}

impl<A: Sdf> Sdf for Rotate<A> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        self.inner.distance(self.inverse * p)
    }
    fn bounds(&self) -> Option<Aabb> {
        let b = self.inner.bounds()?;
        if b.is_empty() {
            return Some(b);
        }
        let corners = (0..8).map(|c| {
            self.rotation
                * Vec3::new(
                    if c & 1 == 0 { b.min.x } else { b.max.x },
                    if c & 2 == 0 { b.min.y } else { b.max.y },
                    if c & 4 == 0 { b.min.z } else { b.max.z },
                )
        });
        Some(Aabb::from_points(corners))
    }
    fn lipschitz(&self) -> f32 {
        self.inner.lipschitz()
    }
}

/// The shape scaled uniformly about the origin: `s f(p / s)`. Multiplying by `s` scales the
/// distance back (without it the field would overestimate by `1 / s` for `s < 1` and rays would
/// tunnel), so exactness and the Lipschitz constant are kept. `factor` must be positive.
#[derive(Clone, Copy, Debug)]
pub struct Scale<A> {
    /// The shape.
    pub inner: A,
    /// Scale factor (positive).
    pub factor: f32,
}

impl<A: Sdf> Sdf for Scale<A> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        self.inner.distance(p / self.factor) * self.factor
    }
    fn bounds(&self) -> Option<Aabb> {
        let b = self.inner.bounds()?;
        Some(Aabb::new(b.min * self.factor, b.max * self.factor))
    }
    fn lipschitz(&self) -> f32 {
        // d/dp [s f(p / s)] = grad f(p / s): the factor cancels.
        self.inner.lipschitz()
    }
}

/// The shape grown by `radius`: `f(p) - radius`. Exact outside when the shape is exact (the
/// offset surface of a set is at exactly `radius` farther); a bound inside. Lipschitz unchanged.
#[derive(Clone, Copy, Debug)]
pub struct Round<A> {
    /// The shape.
    pub inner: A,
    /// How much it grows.
    pub radius: f32,
}

impl<A: Sdf> Sdf for Round<A> {
    #[inline]
    fn distance(&self, p: Vec3) -> f32 {
        self.inner.distance(p) - self.radius
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(self.inner.bounds()?.padded(self.radius.max(0.0)))
    }
    fn lipschitz(&self) -> f32 {
        self.inner.lipschitz()
    }
}

/// Most copies per axis a [`Repeat`] evaluates (a shape much bigger than its period would
/// otherwise need unbounded work per query).
const MAX_COPIES_PER_AXIS: i32 = 4;

/// Copies of a shape at every multiple of `period` (infinite domain repetition, IQ's `opRep`
/// done safely). **Bound**, exact where the nearest copy is one of those evaluated (always
/// within half a period of the surface).
///
/// The naive fold `f(p - period round(p / period))` only sees the copy of `p`'s own cell, so it
/// overestimates wherever a neighbouring copy is nearer and is discontinuous at cell faces. Here
/// each query evaluates every copy whose box (the child's bounds, moved) comes within half a
/// period of `p` along each axis, and clamps the result at `R`, half the smallest repeated
/// period. Every copy left out is at least `R` away (its box is half a period away along some
/// axis), so the result is a lower bound on the distance to all copies. The clamp also keeps the
/// field continuous: a copy enters or leaves the evaluated set where its box is half a period
/// away, where (for a child that is at least its box distance outside its box, as exact fields
/// are) its value is already at least `R`. With such 1-Lipschitz children the result is
/// 1-Lipschitz (tested against the explicit minimum over many copies).
///
/// The child's [`Sdf::bounds`] tell where a copy is; a child without bounds is assumed to fit in
/// one cell (`[-period / 2, period / 2]`). If it does not, the field is not a bound.
#[derive(Clone, Copy, Debug)]
pub struct Repeat<A> {
    inner: A,
    period: Vec3,
    repeated: [bool; 3],
    lo: Vec3,
    hi: Vec3,
    clamp: f32,
}

impl<A: Sdf> Repeat<A> {
    /// Repeats `inner` every `period` (axes whose period is not positive and finite are not
    /// repeated).
    #[must_use]
    pub fn new(inner: A, period: Vec3) -> Self {
        let repeated = [0, 1, 2].map(|a| period[a].is_finite() && period[a] > 0.0);
        let half = period * 0.5;
        let (lo, hi) = match inner.bounds() {
            Some(b) if !b.is_empty() => (b.min, b.max),
            _ => (-half, half),
        };
        let clamp = (0..3)
            .filter(|&a| repeated[a])
            .map(|a| half[a])
            .fold(f32::INFINITY, f32::min);
        Repeat {
            inner,
            period,
            repeated,
            lo,
            hi,
            clamp,
        }
    }

    /// The repeated shape.
    #[must_use]
    pub fn inner(&self) -> &A {
        &self.inner
    }

    /// Copy range `[i0, i1]` along axis `a` for coordinate `x`, and the distance along the axis
    /// to the nearest copy outside it.
    #[inline]
    fn range(&self, a: usize, x: f32) -> (i32, i32, f32) {
        if !self.repeated[a] {
            return (0, 0, f32::INFINITY);
        }
        let c = self.period[a];
        let (lo, hi) = (self.lo[a], self.hi[a]);
        // Copy i spans [i c + lo, i c + hi]; keep those within c / 2 of x.
        let mut i0 = ((x - 0.5 * c - hi) / c).ceil() as i32;
        let mut i1 = ((x + 0.5 * c - lo) / c).floor() as i32;
        if i1 < i0 {
            // Cannot happen for lo <= hi; keep the own cell rather than nothing.
            let own = (x / c).round() as i32;
            i0 = own;
            i1 = own;
        }
        if i1 - i0 + 1 > MAX_COPIES_PER_AXIS {
            let own = (x / c).round() as i32;
            i0 = i0.max(own - MAX_COPIES_PER_AXIS / 2);
            i1 = i0 + MAX_COPIES_PER_AXIS - 1;
        }
        let left = x - ((i0 - 1) as f32 * c + hi);
        let right = ((i1 + 1) as f32 * c + lo) - x;
        (i0, i1, left.min(right).max(0.0))
    }
}

impl<A: Sdf> Sdf for Repeat<A> {
    fn distance(&self, p: Vec3) -> f32 {
        let (x0, x1, lx) = self.range(0, p.x);
        let (y0, y1, ly) = self.range(1, p.y);
        let (z0, z1, lz) = self.range(2, p.z);
        // lx, ly, lz only bind when a huge child hit the per-axis copy limit.
        let mut best = self.clamp.min(lx).min(ly).min(lz);
        for k in z0..=z1 {
            for j in y0..=y1 {
                for i in x0..=x1 {
                    let shift = Vec3::new(i as f32, j as f32, k as f32) * self.period;
                    // Unrepeated axes have index 0, so an infinite period never multiplies.
                    let shift = Vec3::select(
                        glam::BVec3::new(self.repeated[0], self.repeated[1], self.repeated[2]),
                        shift,
                        Vec3::ZERO,
                    );
                    best = best.min(self.inner.distance(p - shift));
                }
            }
        }
        best
    }
    fn bounds(&self) -> Option<Aabb> {
        if self.repeated.iter().any(|&r| r) {
            None
        } else {
            self.inner.bounds()
        }
    }
    fn lipschitz(&self) -> f32 {
        self.inner.lipschitz()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::primitives::{cuboid, sphere};

    #[test]
    fn subtract_keeps_the_receiver_and_carves_the_argument() {
        // A big sphere minus a small one: the small sphere's centre is empty, the big sphere's
        // shell is solid. The reversed order (IQ's opSubtraction(d1, d2)) would give the opposite.
        let big = sphere(2.0);
        let small = sphere(1.0);
        let s = big.subtract(small);
        assert!(s.distance(Vec3::ZERO) > 0.0, "centre must be carved out");
        assert!(
            s.distance(Vec3::new(1.5, 0.0, 0.0)) < 0.0,
            "shell must be solid"
        );
        assert_eq!(
            s.distance(Vec3::new(0.5, 0.0, 0.0)),
            big.distance(Vec3::new(0.5, 0.0, 0.0))
                .max(-small.distance(Vec3::new(0.5, 0.0, 0.0)))
        );
        let reversed = small.subtract(big);
        assert!(reversed.distance(Vec3::new(1.5, 0.0, 0.0)) > 0.0);
    }

    #[test]
    fn union_and_intersect_are_min_and_max() {
        let a = sphere(1.0);
        let b = cuboid(Vec3::splat(0.5)).translate(Vec3::X);
        for p in [
            Vec3::ZERO,
            Vec3::new(1.2, 0.3, 0.0),
            Vec3::new(-2.0, 1.0, 3.0),
        ] {
            assert_eq!(a.union(b).distance(p), a.distance(p).min(b.distance(p)));
            assert_eq!(a.intersect(b).distance(p), a.distance(p).max(b.distance(p)));
        }
    }

    #[test]
    fn smin_matches_min_far_apart_and_stays_within_k_over_4() {
        assert_eq!(smin(0.0, 1.0, 0.6), 0.0);
        assert!((smin(0.3, 0.3, 0.6) - (0.3 - 0.15)).abs() < 1e-7);
        assert_eq!(smin(0.2, 0.5, 0.0), 0.2);
        for i in 0..100 {
            let a = i as f32 * 0.01 - 0.5;
            let b = 0.1;
            let s = smin(a, b, 0.6);
            assert!(s <= a.min(b) && s >= a.min(b) - 0.15);
        }
    }

    #[test]
    fn scale_scales_the_distance_back() {
        let s = sphere(1.0).scale(0.25);
        // A sphere of radius 0.25: exact distance, not the 4x overestimate of f(p / s).
        assert!((s.distance(Vec3::new(1.0, 0.0, 0.0)) - 0.75).abs() < 1e-6);
        assert_eq!(s.lipschitz(), 1.0);
    }

    #[test]
    fn rotate_is_an_isometry() {
        let b = cuboid(Vec3::new(2.0, 0.5, 0.5));
        let r = b.rotate(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
        // The long axis now points along y.
        assert!(r.distance(Vec3::new(0.0, 1.9, 0.0)) < 0.0);
        assert!(r.distance(Vec3::new(1.9, 0.0, 0.0)) > 0.0);
        let rb = r.bounds().unwrap();
        assert!((rb.max.y - 2.0).abs() < 1e-5 && (rb.max.x - 0.5).abs() < 1e-5);
    }

    /// Oracle for repetition: the minimum over a wide block of explicit copies.
    fn brute_repeat(f: &dyn Sdf, period: Vec3, p: Vec3) -> f32 {
        let mut best = f32::INFINITY;
        for k in -6..=6 {
            for j in -6..=6 {
                for i in -6..=6 {
                    let s = Vec3::new(i as f32, j as f32, k as f32) * period;
                    best = best.min(f.distance(p - s));
                }
            }
        }
        best
    }

    #[test]
    fn repeat_is_a_lower_bound_exact_near_the_surface_and_1_lipschitz() {
        // An off-centre shape (the naive own-cell fold overestimates for it) and one wider than
        // its cell.
        let period = Vec3::new(1.0, 1.5, 2.0);
        let shapes: Vec<Box<dyn Sdf>> = vec![
            sphere(0.3).translate(Vec3::new(0.35, 0.0, 0.2)).boxed(),
            cuboid(Vec3::new(0.7, 0.2, 0.3)).boxed(),
        ];
        let mut rng = 0x2545F4914F6CDD1Du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 40) as f32 / (1u64 << 24) as f32
        };
        for shape in &shapes {
            let rep = Repeat::new(shape, period);
            let mut prev: Option<(Vec3, f32)> = None;
            for _ in 0..2000 {
                let p = Vec3::new(next(), next(), next()) * 8.0 - Vec3::splat(4.0);
                let got = rep.distance(p);
                let truth = brute_repeat(shape, period, p);
                assert!(got <= truth + 1e-5, "overestimate at {p}: {got} > {truth}");
                if truth < 0.5 * period.min_element() {
                    assert!((got - truth).abs() < 1e-5, "not exact near surface at {p}");
                }
                if let Some((q, fq)) = prev {
                    assert!((got - fq).abs() <= (p - q).length() + 1e-5);
                }
                // Pairs of nearby points probe the cell faces.
                let q = p + Vec3::new(next(), next(), next()) * 0.05;
                assert!(
                    (rep.distance(q) - got).abs() <= (q - p).length() + 1e-5,
                    "{p} {q} {got} {}",
                    rep.distance(q)
                );
                prev = Some((p, got));
            }
        }
    }
}
