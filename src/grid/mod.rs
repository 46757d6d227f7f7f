//! Regular sample grids: [`GridSpec`] (where the samples are) and [`DenseGrid`] (a value at every
//! sample), with index-space access and world-space trilinear sampling.
//!
//! Convention: sample `[i, j, k]` sits at `origin + voxel_size * (i, j, k)`. Each sample is the
//! centre of its voxel (the cube of side `voxel_size` around it), so `origin` is the centre of
//! voxel `[0, 0, 0]`, not its corner. Storage is x fastest: index `i + nx * (j + ny * k)`.

mod any;
pub mod io;
pub mod sparse;

pub use any::Grid;

use glam::{UVec3, Vec3};

use crate::aabb::Aabb;
use crate::error::{Error, Result};
use crate::sdf::Sdf;

/// Largest number of samples along one axis that any constructor accepts. Bigger grids are
/// refused with a message, before any allocation.
pub const MAX_DIM: u32 = 1 << 16;

/// Where the samples of a grid are: `dims` samples per axis, spaced `voxel_size` apart (cubic
/// voxels), sample `[0, 0, 0]` at `origin`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    /// World position of sample `[0, 0, 0]` (the centre of voxel `[0, 0, 0]`).
    pub origin: Vec3,
    /// Distance between neighbouring samples, the same on every axis.
    pub voxel_size: f32,
    /// Samples along x, y and z (each at least 2).
    pub dims: UVec3,
}

impl GridSpec {
    /// A spec from its parts, validated: finite origin, finite positive voxel size, 2 to
    /// [`MAX_DIM`] samples per axis.
    pub fn new(origin: Vec3, voxel_size: f32, dims: UVec3) -> Result<Self> {
        if !origin.is_finite() {
            return Err(Error::InvalidArgument(format!(
                "grid origin {origin} is not finite"
            )));
        }
        if !(voxel_size.is_finite() && voxel_size > 0.0) {
            return Err(Error::InvalidArgument(format!(
                "voxel size {voxel_size} must be a positive finite number"
            )));
        }
        if dims.min_element() < 2 || dims.max_element() > MAX_DIM {
            return Err(Error::InvalidArgument(format!(
                "grid dims {}x{}x{} must be between 2 and {MAX_DIM} on every axis",
                dims.x, dims.y, dims.z
            )));
        }
        Ok(GridSpec {
            origin,
            voxel_size,
            dims,
        })
    }

    /// A grid around `bounds` with `res` samples along its longest axis, including `pad` voxels
    /// of padding on every side. The other axes get as many samples as they need to cover the
    /// padded box, and the box is centred in the grid.
    pub fn from_bounds_res(bounds: Aabb, res: u32, pad: f32) -> Result<Self> {
        check_bounds_pad(bounds, pad)?;
        let min = Self::min_res(pad);
        if res > MAX_DIM {
            return Err(Error::InvalidArgument(format!(
                "resolution {res} must be at most {MAX_DIM}"
            )));
        }
        let longest = bounds.size().max_element();
        let free = res as f32 - 1.0 - 2.0 * pad;
        if res < min || free <= 0.0 {
            return Err(Error::InvalidArgument(format!(
                "resolution {res} is too small: with a padding of {pad} voxels per side the smallest resolution is {min} (the padding takes {} voxels of the longest axis, and the box needs at least one)",
                2.0 * pad
            )));
        }
        // A flat or point-like mesh still gets a usable voxel size.
        let h = if longest > 0.0 {
            longest / free
        } else {
            1.0 / free
        };
        let mut spec = Self::from_bounds_voxel(bounds, h, pad)?;
        // `ceil(size / h)` can round up past the exact quotient; the longest axis has exactly
        // `res` samples by definition (its padding is then `pad` voxels up to rounding).
        let axis = (0..3).fold(0, |a, i| {
            if bounds.size()[i] > bounds.size()[a] {
                i
            } else {
                a
            }
        });
        if spec.dims[axis] != res {
            spec.dims[axis] = res;
            let extent = (res - 1) as f32 * h;
            spec.origin[axis] = bounds.center()[axis] - 0.5 * extent;
        }
        Ok(spec)
    }

    /// The smallest `res` [`GridSpec::from_bounds_res`] accepts with `pad` voxels of padding:
    /// the padding takes `2 pad` voxel spans of the `res - 1` along the longest axis, and at
    /// least one span must be left for the box itself, so `res > 1 + 2 pad` (and `res >= 2`).
    /// Saturates at `u32::MAX` for a padding too large for any resolution.
    #[must_use]
    pub fn min_res(pad: f32) -> u32 {
        let need = (1.0 + 2.0 * pad.max(0.0) as f64).floor() + 1.0;
        if need.is_finite() && need < u32::MAX as f64 {
            (need as u32).max(2)
        } else {
            u32::MAX
        }
    }

    /// A grid with exactly `dims` samples whose voxel size is the smallest that fits `bounds`
    /// plus `pad` voxels on every side; the box is centred in the grid.
    pub fn from_bounds_dims(bounds: Aabb, dims: UVec3, pad: f32) -> Result<Self> {
        check_bounds_pad(bounds, pad)?;
        if dims.min_element() < 2 || dims.max_element() > MAX_DIM {
            return Err(Error::InvalidArgument(format!(
                "grid dims {}x{}x{} must be between 2 and {MAX_DIM} on every axis",
                dims.x, dims.y, dims.z
            )));
        }
        let size = bounds.size();
        let mut h = 0.0f32;
        for a in 0..3 {
            let free = dims[a] as f32 - 1.0 - 2.0 * pad;
            if free <= 0.0 {
                return Err(Error::InvalidArgument(format!(
                    "{} samples on axis {a} leave no room inside a padding of {pad} voxels",
                    dims[a]
                )));
            }
            h = h.max(size[a] / free);
        }
        if h == 0.0 {
            h = 1.0 / (dims.min_element() as f32 - 1.0 - 2.0 * pad);
        }
        let extent = (dims - UVec3::ONE).as_vec3() * h;
        let origin = bounds.center() - extent * 0.5;
        GridSpec::new(origin, h, dims)
    }

    /// A grid of voxel size `h` covering `bounds` plus `pad` voxels on every side, centred.
    pub fn from_bounds_voxel(bounds: Aabb, h: f32, pad: f32) -> Result<Self> {
        check_bounds_pad(bounds, pad)?;
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::InvalidArgument(format!(
                "voxel size {h} must be a positive finite number"
            )));
        }
        let need = (bounds.size() / h + Vec3::splat(2.0 * pad)).ceil() + Vec3::ONE;
        if need.max_element() > MAX_DIM as f32 {
            return Err(Error::InvalidArgument(format!(
                "voxel size {h} needs {} samples on one axis (at most {MAX_DIM}); use a larger voxel",
                need.max_element()
            )));
        }
        let dims = need.as_uvec3().max(UVec3::splat(2));
        let extent = (dims - UVec3::ONE).as_vec3() * h;
        let origin = bounds.center() - extent * 0.5;
        GridSpec::new(origin, h, dims)
    }

    /// World position of sample `[i, j, k]`: `origin + voxel_size * (i, j, k)`.
    #[must_use]
    #[inline]
    pub fn position(&self, i: u32, j: u32, k: u32) -> Vec3 {
        self.origin + self.voxel_size * Vec3::new(i as f32, j as f32, k as f32)
    }

    /// Linear storage index of sample `[i, j, k]` (x fastest).
    #[must_use]
    #[inline]
    pub fn index(&self, i: u32, j: u32, k: u32) -> usize {
        i as usize + self.dims.x as usize * (j as usize + self.dims.y as usize * k as usize)
    }

    /// Sample coordinates of a linear index (inverse of [`GridSpec::index`]).
    #[must_use]
    #[inline]
    pub fn coords(&self, index: usize) -> UVec3 {
        let nx = self.dims.x as usize;
        let ny = self.dims.y as usize;
        UVec3::new(
            (index % nx) as u32,
            ((index / nx) % ny) as u32,
            (index / (nx * ny)) as u32,
        )
    }

    /// Number of samples (`nx * ny * nz`).
    #[must_use]
    pub fn num_samples(&self) -> u64 {
        self.dims.x as u64 * self.dims.y as u64 * self.dims.z as u64
    }

    /// Bytes a dense `f32` grid of this spec needs.
    #[must_use]
    pub fn dense_bytes(&self) -> u64 {
        self.num_samples() * 4
    }

    /// The box spanned by the samples, `[origin, origin + voxel_size * (dims - 1)]`.
    #[must_use]
    pub fn sample_bounds(&self) -> Aabb {
        Aabb::new(
            self.origin,
            self.origin + (self.dims - UVec3::ONE).as_vec3() * self.voxel_size,
        )
    }

    /// World position to continuous index space (sample `[i, j, k]` maps to `(i, j, k)`).
    #[must_use]
    #[inline]
    pub fn to_index_space(&self, p: Vec3) -> Vec3 {
        (p - self.origin) / self.voxel_size
    }
}

fn check_bounds_pad(bounds: Aabb, pad: f32) -> Result<()> {
    if bounds.is_empty() || !bounds.min.is_finite() || !bounds.max.is_finite() {
        return Err(Error::InvalidArgument(format!(
            "bounds {:?}..{:?} are empty or not finite",
            bounds.min, bounds.max
        )));
    }
    if !(pad.is_finite() && pad >= 0.0) {
        return Err(Error::InvalidArgument(format!(
            "padding {pad} must be a non-negative number of voxels"
        )));
    }
    Ok(())
}

/// A value at every sample of a [`GridSpec`]; usually signed distances baked from a mesh or a field.
///
/// As an [`Sdf`] it is the trilinear interpolant of its samples inside the sample box. Outside,
/// it returns `|p - q| + floor`, with `q` the nearest point of the sample box and `floor` a lower
/// bound on the distance from the box boundary to the surface (the smallest boundary sample minus
/// `voxel_size / sqrt(2)`, the farthest a boundary point can be from a boundary sample, and never
/// below zero). When the grid encloses the surface, as every bake from bounds does, that value
/// never overestimates the true distance: any path from `p` to the surface crosses the boundary.
#[derive(Clone, Debug)]
pub struct DenseGrid {
    spec: GridSpec,
    values: Vec<f32>,
    outside_floor: f32,
}

impl DenseGrid {
    /// A grid from its spec and values (x fastest). Fails if the length does not match.
    pub fn new(spec: GridSpec, values: Vec<f32>) -> Result<Self> {
        if values.len() as u64 != spec.num_samples() {
            return Err(Error::InvalidArgument(format!(
                "{} values for a {}x{}x{} grid",
                values.len(),
                spec.dims.x,
                spec.dims.y,
                spec.dims.z
            )));
        }
        let outside_floor = dense_boundary_floor(&spec, &values);
        Ok(DenseGrid {
            spec,
            values,
            outside_floor,
        })
    }

    /// Where the samples are.
    #[must_use]
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// All values, x fastest.
    #[must_use]
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// `max(0, min boundary sample - h / sqrt 2)`: what [`DenseGrid::sample`] adds to the box
    /// distance outside the sample box.
    #[must_use]
    pub fn outside_floor(&self) -> f32 {
        self.outside_floor
    }

    /// Takes the values out.
    #[must_use]
    pub fn into_values(self) -> Vec<f32> {
        self.values
    }

    /// Value of sample `[i, j, k]` (index space). Panics if out of range.
    #[must_use]
    #[inline]
    pub fn value_at_index(&self, i: u32, j: u32, k: u32) -> f32 {
        self.values[self.spec.index(i, j, k)]
    }

    /// Smallest and largest value.
    #[must_use]
    pub fn min_max(&self) -> (f32, f32) {
        min_max(&self.values)
    }

    /// The eight samples of the cell whose lowest corner is sample `base`, ordered
    /// `[i + 2 j + 4 k]` for corner offset `(i, j, k)`. `base + 1` must be within the dims.
    #[must_use]
    #[inline]
    pub fn corners(&self, base: UVec3) -> [f32; 8] {
        let d = self.spec.dims;
        let sy = d.x as usize;
        let sz = sy * d.y as usize;
        let i0 = self.spec.index(base.x, base.y, base.z);
        let v = &self.values[i0..i0 + sz + sy + 2];
        [
            v[0],
            v[1],
            v[sy],
            v[sy + 1],
            v[sz],
            v[sz + 1],
            v[sz + sy],
            v[sz + sy + 1],
        ]
    }

    /// Trilinear interpolation at index-space position `x` (sample `[i, j, k]` at `(i, j, k)`),
    /// clamped to the sample box. Infinite samples are replaced by their 1-Lipschitz limit
    /// ([`finite_corners`]) so the value is never NaN.
    #[must_use]
    #[inline]
    pub fn trilinear_index(&self, x: Vec3) -> f32 {
        let d = self.spec.dims;
        let x = x.clamp(Vec3::ZERO, (d - UVec3::ONE).as_vec3());
        // x >= 0, so truncation is floor (and needs no libm call without SSE4.1).
        let base = x.as_uvec3().min(d - UVec3::splat(2));
        let t = x - base.as_vec3();
        let c = self.corners(base);
        let v = trilinear_corners(&c, t);
        if v.is_finite() {
            v
        } else {
            trilinear_corners(&finite_corners(c, self.spec.voxel_size), t)
        }
    }

    /// Trilinear interpolation at a world position inside the sample box (clamped to it).
    #[must_use]
    #[inline]
    pub fn trilinear(&self, p: Vec3) -> f32 {
        self.trilinear_index(self.spec.to_index_space(p))
    }

    /// World-space sample: trilinear inside the sample box, the documented lower bound outside.
    #[must_use]
    #[inline]
    pub fn sample(&self, p: Vec3) -> f32 {
        let b = self.spec.sample_bounds();
        if b.contains(p) {
            self.trilinear(p)
        } else {
            b.distance(p) + self.outside_floor
        }
    }
}

/// Trilinear blend of a cell's corner values, ordered `[i + 2 j + 4 k]` for corner offset
/// `(i, j, k)`, at fractional position `t` in `[0, 1]^3`. Every grid type interpolates through
/// this one function, so equal samples give bit-identical values.
#[must_use]
#[inline]
pub fn trilinear_corners(c: &[f32; 8], t: Vec3) -> f32 {
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let c00 = lerp(c[0], c[1], t.x);
    let c10 = lerp(c[2], c[3], t.x);
    let c01 = lerp(c[4], c[5], t.x);
    let c11 = lerp(c[6], c[7], t.x);
    lerp(lerp(c00, c10, t.y), lerp(c01, c11, t.y), t.z)
}

/// The eight corners of a cell (ordered `[i + 2 j + 4 k]`, as [`trilinear_corners`] takes them) with every infinite
/// value replaced by the value a 1-Lipschitz field allows next to the finite corners: `+inf`
/// by the smallest `v_i + h |c_i - c|` over the finite corners `i` (the most a distance can
/// grow over that gap), `-inf` by the largest `v_i - h |c_i - c|`. A cell with no finite
/// corner becomes `+-h sqrt 3` (plus if any corner is `+inf`): one voxel of safe step.
///
/// Readers accept infinite samples as "far away", but the trilinear blend of an infinite
/// corner is infinite inside the cell and NaN (`0 * inf`) on the faces where its weight is
/// zero, so a sphere tracer stepped by NaN or infinity and every ray through such a cell was
/// capped or missed whatever lay behind it. `h` is the voxel size (`1` in index units).
#[must_use]
#[cold]
pub fn finite_corners(c: [f32; 8], h: f32) -> [f32; 8] {
    let finite: Vec<usize> = (0..8).filter(|&i| c[i].is_finite()).collect();
    let mut out = c;
    for (j, v) in out.iter_mut().enumerate() {
        if v.is_finite() {
            continue;
        }
        let gap = |i: usize| h * ((i ^ j).count_ones() as f32).sqrt();
        *v = if finite.is_empty() {
            let up = c.contains(&f32::INFINITY);
            if up {
                h * 3f32.sqrt()
            } else {
                -h * 3f32.sqrt()
            }
        } else if *v > 0.0 || v.is_nan() {
            finite
                .iter()
                .map(|&i| c[i] + gap(i))
                .fold(f32::INFINITY, f32::min)
        } else {
            finite
                .iter()
                .map(|&i| c[i] - gap(i))
                .fold(f32::NEG_INFINITY, f32::max)
        };
    }
    out
}

/// The range of no values: [`join_ranges`] with it changes nothing.
pub(crate) const NO_RANGE: (f32, f32) = (f32::INFINITY, f32::NEG_INFINITY);

/// The range covering two ranges (NaN ignored, as [`min_max`] ignores it).
pub(crate) fn join_ranges((lo, hi): (f32, f32), (l, h): (f32, f32)) -> (f32, f32) {
    (if l < lo { l } else { lo }, if h > hi { h } else { hi })
}

/// The least and the greatest of `values` (NaN ignored; infinities for none), in parallel
/// chunks that compile to vector compares: a serial fold over armadillo's band at 1024
/// (33 M values) took a quarter of a second after the bake.
#[must_use]
pub fn min_max(values: &[f32]) -> (f32, f32) {
    use rayon::prelude::*;
    values
        .par_chunks(1 << 16)
        .map(range_of)
        .reduce(|| NO_RANGE, join_ranges)
}

/// [`min_max`] on one thread, for short slices and the chunks of long ones.
pub(crate) fn range_of(values: &[f32]) -> (f32, f32) {
    values.iter().fold(NO_RANGE, |a, &v| join_ranges(a, (v, v)))
}

/// `max(0, min boundary value - h / sqrt 2)`: a lower bound on the distance from any point of
/// the sample box's boundary to the surface, valid when the surface lies inside the box (`h /
/// sqrt 2` is the farthest a boundary point can be from a boundary sample). `value(i, j, k)` is
/// the grid's value at a sample and `row_min(j, k)` the least value of the row `(.., j, k)`
/// (a grid reads a whole row faster than sample by sample); only boundary samples are visited.
pub(crate) fn boundary_floor(
    spec: &GridSpec,
    value: impl Fn(u32, u32, u32) -> f32 + Sync,
    row_min: impl Fn(u32, u32) -> f32 + Sync,
) -> f32 {
    use rayon::prelude::*;
    let d = spec.dims;
    // Layers in parallel: 6 M samples on the faces of a 1024^3 band were 40 ms on one thread.
    let m = (0..d.z)
        .into_par_iter()
        .map(|k| {
            let mut m = f32::INFINITY;
            for j in 0..d.y {
                if k == 0 || k == d.z - 1 || j == 0 || j == d.y - 1 {
                    m = m.min(row_min(j, k));
                } else {
                    m = m.min(value(0, j, k)).min(value(d.x - 1, j, k));
                }
            }
            m
        })
        .reduce(|| f32::INFINITY, f32::min);
    (m - spec.voxel_size * std::f32::consts::FRAC_1_SQRT_2).max(0.0)
}

/// [`boundary_floor`] of dense `values` (x fastest) on `spec`.
fn dense_boundary_floor(spec: &GridSpec, values: &[f32]) -> f32 {
    boundary_floor(
        spec,
        |i, j, k| values[spec.index(i, j, k)],
        |j, k| {
            let row = spec.index(0, j, k);
            values[row..row + spec.dims.x as usize]
                .iter()
                .fold(f32::INFINITY, |m, &v| m.min(v))
        },
    )
}

impl Sdf for DenseGrid {
    fn distance(&self, p: Vec3) -> f32 {
        self.sample(p)
    }

    fn bounds(&self) -> Option<Aabb> {
        Some(self.spec.sample_bounds())
    }

    /// Each partial derivative of the trilinear interpolant is a blend of sample differences
    /// along that axis divided by `h`; for 1-Lipschitz samples each is at most 1, so the gradient
    /// is at most `sqrt(3)`.
    fn lipschitz(&self) -> f32 {
        3f32.sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_equals_a_serial_fold_across_chunks() {
        // Three parallel chunks and a short one, the extremes placed in different chunks.
        let mut v: Vec<f32> = (0..200_003)
            .map(|i| ((i * 7919) % 1000) as f32 - 400.0)
            .collect();
        v[150_001] = -1e6;
        v[70_000] = 3e5;
        v[5] = f32::NAN;
        let serial = v
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        assert_eq!(min_max(&v), serial);
        assert_eq!(min_max(&v), (-1e6, 3e5));
        assert_eq!(min_max(&[]), (f32::INFINITY, f32::NEG_INFINITY));
        assert_eq!(min_max(&[f32::NAN, 2.0]), (2.0, 2.0));
    }

    #[test]
    fn sample_ijk_sits_at_origin_plus_h_ijk() {
        let s = GridSpec::new(Vec3::new(1.0, 2.0, 3.0), 0.5, UVec3::new(4, 5, 6)).unwrap();
        assert_eq!(s.position(0, 0, 0), s.origin);
        assert_eq!(s.position(3, 4, 5), Vec3::new(2.5, 4.0, 5.5));
        assert_eq!(s.index(1, 2, 3), 1 + 4 * (2 + 5 * 3));
        assert_eq!(s.coords(s.index(1, 2, 3)), UVec3::new(1, 2, 3));
    }

    #[test]
    fn min_res_is_the_smallest_accepted_resolution() {
        let b = Aabb::new(Vec3::ZERO, Vec3::new(2.0, 1.0, 0.5));
        for pad in [0.0f32, 0.5, 1.0, 2.0, 2.5, 4.0, 7.3] {
            // The oracle: try every resolution from 0 up.
            let first = (0..64u32)
                .find(|&r| GridSpec::from_bounds_res(b, r, pad).is_ok())
                .unwrap();
            assert_eq!(GridSpec::min_res(pad), first, "pad {pad}");
            let e = GridSpec::from_bounds_res(b, first - 1, pad).unwrap_err();
            assert!(
                e.to_string()
                    .contains(&format!("smallest resolution is {first}")),
                "{e}"
            );
        }
        assert_eq!(GridSpec::min_res(f32::MAX), u32::MAX);
    }

    #[test]
    fn res_puts_n_samples_on_the_longest_axis_with_padding() {
        let b = Aabb::new(Vec3::ZERO, Vec3::new(2.0, 1.0, 0.5));
        let s = GridSpec::from_bounds_res(b, 64, 2.0).unwrap();
        assert_eq!(s.dims.x, 64);
        let sb = s.sample_bounds();
        // Every side of the box has at least `pad` voxels of room.
        assert!(
            sb.min
                .cmple(b.min - Vec3::splat(2.0 * s.voxel_size - 1e-5))
                .all()
        );
        assert!(
            sb.max
                .cmpge(b.max + Vec3::splat(2.0 * s.voxel_size - 1e-5))
                .all()
        );
    }

    #[test]
    fn res_is_exactly_the_sample_count_of_the_longest_axis() {
        // f32 rounding in ceil(size / h) used to give res + 1 samples in ~7% of cases.
        let mut x = 0.37f32;
        for n in 0..3000u32 {
            x = (x * 3.7 + 0.123).fract();
            let size = Vec3::new(0.1 + 5.0 * x, 0.2 + x, 0.05 + 2.0 * (1.0 - x));
            let b = Aabb::new(Vec3::splat(-0.3 * x), Vec3::splat(-0.3 * x) + size);
            let res = 8 + n % 300;
            let s = GridSpec::from_bounds_res(b, res, 2.0).unwrap();
            assert_eq!(s.dims.max_element(), res, "size {size}, res {res}");
            let sb = s.sample_bounds();
            let tol = 1e-3 * s.voxel_size;
            assert!(
                sb.min
                    .cmple(b.min - Vec3::splat(2.0 * s.voxel_size - tol))
                    .all(),
                "padding below at {size}"
            );
            assert!(
                sb.max
                    .cmpge(b.max + Vec3::splat(2.0 * s.voxel_size - tol))
                    .all(),
                "padding above at {size}"
            );
        }
    }

    #[test]
    fn absurd_specs_are_refused() {
        let b = Aabb::new(Vec3::ZERO, Vec3::ONE);
        assert!(GridSpec::from_bounds_res(b, 1, 0.0).is_err());
        assert!(GridSpec::from_bounds_res(b, 4, 2.0).is_err());
        assert!(GridSpec::from_bounds_res(b, MAX_DIM + 1, 0.0).is_err());
        assert!(GridSpec::from_bounds_voxel(b, 0.0, 0.0).is_err());
        assert!(GridSpec::from_bounds_voxel(b, 1e-9, 0.0).is_err());
        assert!(GridSpec::new(Vec3::NAN, 1.0, UVec3::splat(2)).is_err());
    }

    #[test]
    fn trilinear_reproduces_linear_fields_and_outside_is_a_lower_bound() {
        let s = GridSpec::new(Vec3::splat(-1.0), 0.25, UVec3::splat(9)).unwrap();
        // f = distance to the plane x = 0.1 (exact and linear).
        let f = |p: Vec3| p.x - 0.1;
        let vals: Vec<f32> = (0..s.num_samples() as usize)
            .map(|n| {
                let c = s.coords(n);
                f(s.position(c.x, c.y, c.z))
            })
            .collect();
        let g = DenseGrid::new(s, vals).unwrap();
        for p in [Vec3::new(0.33, -0.2, 0.7), Vec3::new(-0.9, 0.9, 0.0)] {
            assert!((g.sample(p) - f(p)).abs() < 1e-6);
        }
        // The plane crosses the boundary, so the floor is 0 and outside is the box distance.
        assert_eq!(g.sample(Vec3::new(3.0, 0.0, 0.0)), 2.0);
    }
}
