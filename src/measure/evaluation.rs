//! The one error computation of a grid against a reference, shared by `demo`, `eval` and
//! `sweep`: the same three seeded sample sets, drawn in the same box, compared the same way, so
//! the same grid gets the same figures from every command.
//!
//! - **uniform**: `samples` points uniform in the box (seed `seed`);
//! - **surface**: points on the reference's zero set (seed `seed + 1`; band `0.01` of the box
//!   diagonal, tolerance `1e-6` of it). These have no sign: their wrong-sign counts are
//!   cleared ([`ErrorStats::without_signs`]);
//! - **near**: points uniform within `band_voxels` voxels of the surface (seed `seed + 2`),
//!   with `|grad| - 1` when asked for.
//!
//! The box is the reference's box clipped to the grid's sample box ([`measure_box`]). The
//! uniform and surface sets do not depend on the grid, so a sweep draws them once
//! ([`ErrorSets::new`]) and measures every grid against them ([`ErrorSets::measure`]).

use glam::Vec3;
use serde::Serialize;

use super::reference::Reference;
use super::samples::{SampleSet, evaluate};
use super::stats::{ErrorStats, gradient_stats};
use crate::aabb::Aabb;
use crate::bake::Progress;
use crate::grid::GridSpec;
use crate::sdf::Sdf;

/// How densely and where to measure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorConfig {
    /// Points per sample set.
    pub samples: usize,
    /// Half-width of the near-surface band, in voxels of the grid.
    pub band_voxels: f32,
    /// Seed of the uniform set; the surface and near sets use `seed + 1` and `seed + 2`.
    pub seed: u64,
    /// Measure `|grad| - 1` on the near set (central differences, step `h / 10`).
    pub gradient: bool,
}

impl Default for ErrorConfig {
    /// 20 000 points per set, a band of 2 voxels, seed 1, with gradients: what `eval`,
    /// `demo` and `sweep` use unless told otherwise.
    fn default() -> Self {
        ErrorConfig {
            samples: 20_000,
            band_voxels: 2.0,
            seed: 1,
            gradient: true,
        }
    }
}

/// Wrong signs split by how far the point is from the reference surface. Trilinear
/// interpolation moves the zero crossing inside a cell, so a point within a voxel of the
/// surface can land on the other side of the grid's surface: those flips are expected, and
/// shrink with the voxel. A flip farther than a voxel is a wrong sign of the grid's samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SignFlips {
    /// Opposite signs with `|reference| <= voxel_size`.
    pub within_voxel: usize,
    /// Opposite signs with `|reference| > voxel_size`.
    pub beyond_voxel: usize,
}

/// The figures of one grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridError {
    /// Within the band.
    pub near: ErrorStats,
    /// Uniform in the box.
    pub uniform: ErrorStats,
    /// On the zero set (no sign counts).
    pub surface: ErrorStats,
    /// Band half-width in world units (`band_voxels * voxel_size`).
    pub band: f32,
    /// The near set's wrong signs by distance from the surface.
    pub near_flips: SignFlips,
    /// The uniform set's wrong signs by distance from the surface.
    pub uniform_flips: SignFlips,
    /// The near set's points (the sweep splits them by feature and through the chain).
    pub near_points: Vec<Vec3>,
}

/// The box measured in: the reference's box clipped to the grid's sample box (empty when they
/// do not overlap).
#[must_use]
pub fn measure_box(reference: &Reference, spec: &GridSpec) -> Aabb {
    let sb = spec.sample_bounds();
    let r = reference.bounds;
    Aabb::new(r.min.max(sb.min), r.max.min(sb.max))
}

/// The grid-independent sample sets: uniform and on-surface points in one box.
#[derive(Clone, Debug)]
pub struct ErrorSets {
    /// The box the sets are drawn in.
    pub bounds: Aabb,
    /// Uniform in `bounds`.
    pub uniform: SampleSet,
    /// On the zero set.
    pub surface: SampleSet,
    cfg: ErrorConfig,
}

/// Stats of `field` against `reference` at `points`, with the wrong signs split at one voxel
/// `h`.
fn compare_split(
    field: &dyn Sdf,
    reference: &dyn Sdf,
    points: &[Vec3],
    h: f32,
) -> (ErrorStats, SignFlips) {
    let f = evaluate(field, points);
    let r = evaluate(reference, points);
    let stats = ErrorStats::from_values(points, &f, &r);
    let mut flips = SignFlips::default();
    for (&a, &b) in f.iter().zip(&r) {
        if (a < 0.0 && b > 0.0) || (a > 0.0 && b < 0.0) {
            if b.abs() <= h {
                flips.within_voxel += 1;
            } else {
                flips.beyond_voxel += 1;
            }
        }
    }
    (stats, flips)
}

impl ErrorSets {
    /// Draws the uniform and surface sets of `reference` in `bounds` (see the module docs).
    /// `progress(done, 2)` after each set.
    #[must_use]
    pub fn new(
        reference: &Reference,
        bounds: Aabb,
        cfg: &ErrorConfig,
        progress: Option<Progress<'_>>,
    ) -> ErrorSets {
        let rf = reference.field();
        let diag = bounds.diagonal().max(f32::MIN_POSITIVE);
        let uniform = SampleSet::uniform(bounds, cfg.samples, cfg.seed);
        if let Some(p) = progress {
            p(1, 2);
        }
        let surface = SampleSet::on_surface(
            rf,
            bounds,
            0.01 * diag,
            cfg.samples,
            cfg.seed.wrapping_add(1),
            1e-6 * diag,
        );
        if let Some(p) = progress {
            p(2, 2);
        }
        ErrorSets {
            bounds,
            uniform,
            surface,
            cfg: *cfg,
        }
    }

    /// Measures `grid` (with sample layout `spec`) against `reference` on these sets and on a
    /// near-surface set drawn for this grid's voxel size. `progress(done, 4)` after each step.
    #[must_use]
    pub fn measure(
        &self,
        grid: &dyn Sdf,
        spec: &GridSpec,
        reference: &Reference,
        progress: Option<Progress<'_>>,
    ) -> GridError {
        let step = |k| {
            if let Some(p) = progress {
                p(k, 4);
            }
        };
        let rf = reference.field();
        let h = spec.voxel_size;
        let band = self.cfg.band_voxels * h;
        let sb = spec.sample_bounds();
        let pb = self.bounds.padded(band);
        let near_box = Aabb::new(pb.min.max(sb.min), pb.max.min(sb.max));
        let near = SampleSet::near_surface(
            rf,
            near_box,
            band,
            self.cfg.samples,
            self.cfg.seed.wrapping_add(2),
        );
        step(1);
        let (mut near_stats, near_flips) = compare_split(grid, rf, &near.points, h);
        if self.cfg.gradient {
            near_stats.gradient = Some(gradient_stats(grid, &near.points, 0.1 * h));
        }
        step(2);
        let (uniform, uniform_flips) = compare_split(grid, rf, &self.uniform.points, h);
        step(3);
        let (surface, _) = compare_split(grid, rf, &self.surface.points, h);
        step(4);
        GridError {
            near: near_stats,
            uniform,
            surface: surface.without_signs(),
            band,
            near_flips,
            uniform_flips,
            near_points: near.points,
        }
    }
}

/// One grid against `reference` with `cfg`: [`ErrorSets::new`] in [`measure_box`], then
/// [`ErrorSets::measure`]. `progress(done, 6)` after each of the six steps.
#[must_use]
pub fn grid_error(
    grid: &dyn Sdf,
    spec: &GridSpec,
    reference: &Reference,
    cfg: &ErrorConfig,
    progress: Option<Progress<'_>>,
) -> GridError {
    let sets_progress = |d: u64, _t: u64| {
        if let Some(p) = progress {
            p(d, 6);
        }
    };
    let measure_progress = |d: u64, _t: u64| {
        if let Some(p) = progress {
            p(2 + d, 6);
        }
    };
    let sets = ErrorSets::new(
        reference,
        measure_box(reference, spec),
        cfg,
        Some(&sets_progress),
    );
    sets.measure(grid, spec, reference, Some(&measure_progress))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::bake_field;
    use crate::measure::compare;
    use crate::measure::stats::CompareOptions;

    #[test]
    fn the_shared_computation_equals_compare_on_the_same_sets() {
        let r = crate::measure::reference::scene("sphere").unwrap();
        let spec = GridSpec::from_bounds_res(r.bounds, 24, 2.0).unwrap();
        let grid = bake_field(r.field(), &spec, None);
        let cfg = ErrorConfig {
            samples: 3000,
            ..ErrorConfig::default()
        };
        let e = grid_error(&grid, &spec, &r, &cfg, None);
        // The oracle: the sets drawn by hand and measured with plain `compare`.
        let b = measure_box(&r, &spec);
        assert_eq!(b, r.bounds, "a padded grid covers its reference");
        let uniform = SampleSet::uniform(b, 3000, 1);
        let plain = CompareOptions::default();
        let u = compare(&grid, r.field(), &uniform.points, &plain);
        assert_eq!(e.uniform, u);
        let h = spec.voxel_size;
        let (pb, sb) = (b.padded(2.0 * h), spec.sample_bounds());
        let near_box = Aabb::new(pb.min.max(sb.min), pb.max.min(sb.max));
        let near = SampleSet::near_surface(r.field(), near_box, 2.0 * h, 3000, 3);
        let n = compare(
            &grid,
            r.field(),
            &near.points,
            &CompareOptions {
                gradient_step: Some(0.1 * h),
            },
        );
        assert_eq!(e.near, n);
        assert_eq!(
            e.near_flips.within_voxel + e.near_flips.beyond_voxel,
            n.wrong_sign
        );
        // On the zero set there are no sign counts, and JSON says so with nulls.
        assert!(!e.surface.signs && e.surface.count > 0);
        let j = serde_json::to_value(e.surface).unwrap();
        assert!(j["wrong_sign"].is_null() && j["rms"].is_number(), "{j}");
        let j = serde_json::to_value(e.near).unwrap();
        assert!(j["wrong_sign"].is_number());
    }

    #[test]
    fn flips_are_split_at_one_voxel() {
        struct Plane(f32);
        impl Sdf for Plane {
            fn distance(&self, p: Vec3) -> f32 {
                p.x - self.0
            }
        }
        // The field's surface at x = 0.5, the reference's at x = 0: points with x in (0, 0.5)
        // flip; with h = 0.2 those with x <= 0.2 are within a voxel.
        let pts: Vec<Vec3> = (0..10)
            .map(|i| Vec3::new(0.05 + 0.1 * i as f32, 0.0, 0.0))
            .collect();
        let (s, f) = compare_split(&Plane(0.5), &Plane(0.0), &pts, 0.2);
        assert_eq!(s.wrong_sign, 5);
        assert_eq!((f.within_voxel, f.beyond_voxel), (2, 3));
    }
}
