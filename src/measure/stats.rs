//! Error statistics of a field against a reference field (max, mean, RMS absolute error,
//! wrong-sign count, gradient-norm deviation), the same for rendered hit points (surface error
//! and normal angle), and the least-squares convergence order.

use glam::Vec3;
use serde::Serialize;

use super::samples::{evaluate, gradients};
use crate::sdf::Sdf;

/// Max, mean and root-mean-square of a set of non-negative values (accumulated in f64).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// How many values.
    pub count: usize,
    /// Largest value (0 for none).
    pub max: f64,
    /// Mean (0 for none).
    pub mean: f64,
    /// `sqrt(mean of squares)` (0 for none).
    pub rms: f64,
}

/// Running sums behind a [`Summary`].
#[derive(Clone, Copy, Debug, Default)]
struct Acc {
    count: usize,
    max: f64,
    sum: f64,
    sum2: f64,
}

impl Acc {
    fn add(&mut self, v: f64) {
        self.count += 1;
        self.max = self.max.max(v);
        self.sum += v;
        self.sum2 += v * v;
    }

    fn summary(&self) -> Summary {
        if self.count == 0 {
            return Summary::default();
        }
        let n = self.count as f64;
        Summary {
            count: self.count,
            max: self.max,
            mean: self.sum / n,
            rms: (self.sum2 / n).sqrt(),
        }
    }
}

impl Summary {
    /// Summary of `values` (taken as they are: pass absolute values for errors). Non-finite
    /// values are counted and make `max`, `mean` and `rms` infinite, so they cannot hide.
    #[must_use]
    pub fn of(values: impl IntoIterator<Item = f64>) -> Summary {
        let mut a = Acc::default();
        for v in values {
            a.add(if v.is_finite() { v } else { f64::INFINITY });
        }
        a.summary()
    }
}

/// Gradient-norm deviation `|grad f| - 1` of a field over a sample set (an exact distance field
/// has `|grad f| = 1` almost everywhere: the eikonal equation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct GradientStats {
    /// Points measured.
    pub count: usize,
    /// Mean of `|grad f| - 1` (signed: negative when the field is too flat).
    pub mean: f64,
    /// RMS of `|grad f| - 1`.
    pub rms: f64,
    /// Largest `| |grad f| - 1 |`.
    pub max_abs: f64,
    /// Central-difference step used, world units.
    pub step: f32,
}

/// How a field's values compare with a reference's over one sample set.
///
/// In JSON the sign counts are `null` when [`ErrorStats::signs`] is false (a set on the zero
/// set, where the reference's sign is rounding noise).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
#[serde(into = "ErrorStatsJson")]
pub struct ErrorStats {
    /// Points compared.
    pub count: usize,
    /// Largest `|f(p) - ref(p)|`.
    pub max: f64,
    /// Where the largest error is (`None` for an empty set).
    pub max_at: Option<[f32; 3]>,
    /// Mean `|f(p) - ref(p)|`.
    pub mean: f64,
    /// RMS of `f(p) - ref(p)`.
    pub rms: f64,
    /// Mean signed error `f(p) - ref(p)` (positive: the field overestimates).
    pub bias: f64,
    /// Points where `f` and `ref` have strictly opposite signs (a zero agrees with both):
    /// `lost_inside + false_inside`.
    pub wrong_sign: usize,
    /// Points inside the reference (`ref < 0`) where the field is outside (`f > 0`): volume the
    /// field lost. Features thinner than about a voxel (a sheet between two sample planes) show
    /// up here, since no sample lies inside them.
    pub lost_inside: usize,
    /// Points outside the reference (`ref > 0`) where the field is inside (`f < 0`).
    pub false_inside: usize,
    /// Points inside the reference (`ref < 0`), for the share that [`ErrorStats::lost_inside`]
    /// is of them.
    pub reference_inside: usize,
    /// `|grad f| - 1` over the same points, when asked for.
    pub gradient: Option<GradientStats>,
    /// Whether the sign counts mean something: true from [`ErrorStats::from_values`], false
    /// after [`ErrorStats::without_signs`].
    pub signs: bool,
}

/// The JSON form of [`ErrorStats`]: the same fields, sign counts `null` where meaningless.
#[derive(Serialize)]
struct ErrorStatsJson {
    count: usize,
    max: f64,
    max_at: Option<[f32; 3]>,
    mean: f64,
    rms: f64,
    bias: f64,
    wrong_sign: Option<usize>,
    lost_inside: Option<usize>,
    false_inside: Option<usize>,
    reference_inside: Option<usize>,
    gradient: Option<GradientStats>,
}

impl From<ErrorStats> for ErrorStatsJson {
    fn from(e: ErrorStats) -> Self {
        let sign = |v: usize| e.signs.then_some(v);
        ErrorStatsJson {
            count: e.count,
            max: e.max,
            max_at: e.max_at,
            mean: e.mean,
            rms: e.rms,
            bias: e.bias,
            wrong_sign: sign(e.wrong_sign),
            lost_inside: sign(e.lost_inside),
            false_inside: sign(e.false_inside),
            reference_inside: sign(e.reference_inside),
            gradient: e.gradient,
        }
    }
}

impl ErrorStats {
    /// Statistics from values already evaluated: `field[i]` and `reference[i]` at `points[i]`.
    /// Extra entries in the longer slices are ignored. A non-finite field value counts as an
    /// infinite error.
    #[must_use]
    pub fn from_values(points: &[Vec3], field: &[f32], reference: &[f32]) -> ErrorStats {
        let mut a = Acc::default();
        let mut bias = 0.0f64;
        let (mut lost_inside, mut false_inside, mut reference_inside) = (0, 0, 0);
        let mut max_at = None;
        for ((&p, &f), &r) in points.iter().zip(field).zip(reference) {
            let d = f as f64 - r as f64;
            let e = if d.is_finite() {
                d.abs()
            } else {
                f64::INFINITY
            };
            if max_at.is_none() || e > a.max {
                max_at = Some(p.to_array());
            }
            a.add(e);
            bias += if d.is_finite() { d } else { 0.0 };
            if r < 0.0 {
                reference_inside += 1;
            }
            if f < 0.0 && r > 0.0 {
                false_inside += 1;
            } else if f > 0.0 && r < 0.0 {
                lost_inside += 1;
            }
        }
        let s = a.summary();
        ErrorStats {
            count: s.count,
            max: s.max,
            max_at,
            mean: s.mean,
            rms: s.rms,
            bias: if s.count > 0 {
                bias / s.count as f64
            } else {
                0.0
            },
            wrong_sign: lost_inside + false_inside,
            lost_inside,
            false_inside,
            reference_inside,
            gradient: None,
            signs: true,
        }
    }

    /// The same statistics with the sign counts cleared and marked meaningless: for points on
    /// the reference's zero set, whose reference values are zero up to rounding, so "the grid
    /// has the other sign" says nothing about the grid.
    #[must_use]
    pub fn without_signs(self) -> ErrorStats {
        ErrorStats {
            wrong_sign: 0,
            lost_inside: 0,
            false_inside: 0,
            reference_inside: 0,
            signs: false,
            ..self
        }
    }
}

/// Options of [`compare`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CompareOptions {
    /// Central-difference step for the gradient-norm statistics of the field; `None` skips
    /// them (they cost six evaluations per point).
    pub gradient_step: Option<f32>,
}

/// Error of `field` against `reference` at `points`.
#[must_use]
pub fn compare(
    field: &dyn Sdf,
    reference: &dyn Sdf,
    points: &[Vec3],
    opts: &CompareOptions,
) -> ErrorStats {
    let f = evaluate(field, points);
    let r = evaluate(reference, points);
    let mut s = ErrorStats::from_values(points, &f, &r);
    if let Some(step) = opts.gradient_step {
        s.gradient = Some(gradient_stats(field, points, step));
    }
    s
}

/// [`compare`] split into groups: `group[i]` (below `groups`) is the group of `points[i]`;
/// points with a larger group index are left out. Returns one [`ErrorStats`] per group.
#[must_use]
pub fn compare_grouped(
    field: &dyn Sdf,
    reference: &dyn Sdf,
    points: &[Vec3],
    group: &[usize],
    groups: usize,
    opts: &CompareOptions,
) -> Vec<ErrorStats> {
    (0..groups)
        .map(|g| {
            let pts: Vec<Vec3> = points
                .iter()
                .zip(group)
                .filter(|&(_, &k)| k == g)
                .map(|(&p, _)| p)
                .collect();
            compare(field, reference, &pts, opts)
        })
        .collect()
}

/// `|grad f| - 1` at `points`, by central differences with step `step`.
#[must_use]
pub fn gradient_stats(field: &dyn Sdf, points: &[Vec3], step: f32) -> GradientStats {
    let g = gradients(field, points, step);
    let mut a = Acc::default();
    let mut signed = 0.0f64;
    for v in &g {
        let d = v.length() as f64 - 1.0;
        let d = if d.is_finite() { d } else { f64::INFINITY };
        signed += d;
        a.add(d.abs());
    }
    let s = a.summary();
    GradientStats {
        count: s.count,
        mean: if s.count > 0 {
            signed / s.count as f64
        } else {
            0.0
        },
        rms: s.rms,
        max_abs: s.max,
        step,
    }
}

/// Surface error of rendered hit points: `|reference(hit)|`, the distance (for an exact
/// reference) from each hit to the true surface.
#[must_use]
pub fn surface_error(reference: &dyn Sdf, hits: &[Vec3]) -> Summary {
    let v = evaluate(reference, hits);
    Summary::of(v.iter().map(|&x| (x as f64).abs()))
}

/// Angle in degrees between each rendered normal and the reference's gradient direction at the
/// hit point (central differences, step `gradient_step`). Pairs where either direction is zero
/// or not finite are skipped; `count` says how many were measured. `normals` need not be unit
/// length. Extra entries in the longer slice are ignored.
#[must_use]
pub fn normal_angle_error(
    reference: &dyn Sdf,
    hits: &[Vec3],
    normals: &[Vec3],
    gradient_step: f32,
) -> Summary {
    let m = hits.len().min(normals.len());
    let g = gradients(reference, &hits[..m], gradient_step);
    Summary::of(g.iter().zip(&normals[..m]).filter_map(|(a, b)| {
        let a = a.as_dvec3().try_normalize()?;
        let b = b.as_dvec3().try_normalize()?;
        // atan2 of |cross| and dot is accurate at small angles, where acos is not.
        Some(a.cross(b).length().atan2(a.dot(b)).to_degrees())
    }))
}

/// A least-squares fit of `ln error = order * ln h + ln constant`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct OrderFit {
    /// The slope: error shrinks like `h^order`.
    pub order: f64,
    /// `ln constant`.
    pub ln_constant: f64,
    /// Coefficient of determination of the fit in log-log space (1 = a perfect power law).
    pub r_squared: f64,
    /// Points used (pairs with `h > 0` and `error > 0`, both finite).
    pub points: usize,
}

impl OrderFit {
    /// The fitted error at voxel size `h`.
    #[must_use]
    pub fn predict(&self, h: f64) -> f64 {
        (self.ln_constant + self.order * h.ln()).exp()
    }
}

/// Convergence order of `errors` against voxel sizes `hs`: the least-squares slope of
/// `ln error` against `ln h`. Pairs with a non-positive or non-finite value are skipped (a zero
/// error has no logarithm); `None` when fewer than two distinct `h` remain.
#[must_use]
pub fn convergence_order(hs: &[f64], errors: &[f64]) -> Option<OrderFit> {
    let pts: Vec<(f64, f64)> = hs
        .iter()
        .zip(errors)
        .filter(|&(&h, &e)| h > 0.0 && e > 0.0 && h.is_finite() && e.is_finite())
        .map(|(&h, &e)| (h.ln(), e.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx.is_nan() || sxx <= 1e-24 {
        return None;
    }
    let order = sxy / sxx;
    let ln_constant = my - order * mx;
    let r_squared = if syy > 0.0 {
        (sxy * sxy / (sxx * syy)).min(1.0)
    } else {
        1.0
    };
    Some(OrderFit {
        order,
        ln_constant,
        r_squared,
        points: pts.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Plane(f32);
    impl Sdf for Plane {
        fn distance(&self, p: Vec3) -> f32 {
            p.x - self.0
        }
    }

    #[test]
    fn order_of_an_exact_power_law_is_recovered() {
        let hs = [0.1, 0.05, 0.025, 0.0125];
        for p in [1.0, 2.0, 1.5] {
            let es: Vec<f64> = hs.iter().map(|h: &f64| 3.0 * h.powf(p)).collect();
            let fit = convergence_order(&hs, &es).unwrap();
            assert!((fit.order - p).abs() < 1e-12, "{fit:?}");
            assert!((fit.predict(0.2) - 3.0 * 0.2f64.powf(p)).abs() < 1e-12);
            assert!((fit.r_squared - 1.0).abs() < 1e-12);
        }
        // Zeros and single points are skipped, not logged.
        assert!(convergence_order(&[0.1, 0.05], &[0.0, 1.0]).is_none());
        assert!(convergence_order(&[0.1, 0.1], &[1.0, 2.0]).is_none());
        assert_eq!(
            convergence_order(&[0.1, 0.05, 0.02], &[1.0, 0.0, 0.04])
                .unwrap()
                .points,
            2
        );
    }

    #[test]
    fn stats_match_a_hand_computed_example() {
        let pts = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let f = [0.5f32, -1.0, 2.0, 0.0];
        let r = [0.25f32, 1.0, 2.0, 3.0];
        let s = ErrorStats::from_values(&pts, &f, &r);
        // errors 0.25, 2, 0, 3
        assert_eq!(s.count, 4);
        assert_eq!(s.max, 3.0);
        assert_eq!(s.max_at, Some([0.0, 0.0, 1.0]));
        assert!((s.mean - 5.25 / 4.0).abs() < 1e-12);
        assert!((s.rms - ((0.0625 + 4.0 + 9.0) / 4.0f64).sqrt()).abs() < 1e-12);
        assert!((s.bias - (0.25 - 2.0 - 3.0) / 4.0).abs() < 1e-12);
        // -1 vs 1 is wrong (a false inside); 0 vs 3 is not.
        assert_eq!(s.wrong_sign, 1);
        assert_eq!(
            (s.false_inside, s.lost_inside, s.reference_inside),
            (1, 0, 0)
        );
        // Inside points the field puts outside are lost; a zero keeps its point.
        let s = ErrorStats::from_values(&pts, &[0.1, -0.2, 0.0, 1.0], &[-0.1, -0.3, -0.2, 1.0]);
        assert_eq!(
            (s.lost_inside, s.false_inside, s.reference_inside),
            (1, 0, 3)
        );
        assert_eq!(s.wrong_sign, 1);
        let e = ErrorStats::from_values(&[], &[], &[]);
        assert_eq!((e.count, e.max, e.max_at), (0, 0.0, None));
        let nan = ErrorStats::from_values(&pts[..1], &[f32::NAN], &[0.0]);
        assert!(nan.max.is_infinite());
    }

    #[test]
    fn a_field_against_itself_has_no_error_and_a_unit_gradient() {
        let pts: Vec<Vec3> = (0..50)
            .map(|i| Vec3::new(i as f32 * 0.1, 0.3, -0.2))
            .collect();
        let s = compare(
            &Plane(0.2),
            &Plane(0.2),
            &pts,
            &CompareOptions {
                gradient_step: Some(1e-2),
            },
        );
        assert_eq!((s.max, s.wrong_sign), (0.0, 0));
        let g = s.gradient.unwrap();
        assert!(g.max_abs < 1e-4, "{g:?}");
        // A shifted plane is off by the shift everywhere.
        let s = compare(&Plane(0.0), &Plane(0.2), &pts, &CompareOptions::default());
        assert!((s.max - 0.2).abs() < 1e-6 && (s.mean - 0.2).abs() < 1e-6);
        assert!(s.gradient.is_none());
    }

    #[test]
    fn normal_angles_are_measured_against_the_reference_gradient() {
        let hits = [Vec3::new(0.2, 0.0, 0.0); 3];
        let tilt = 10f32.to_radians();
        let normals = [
            Vec3::X * 3.0,
            Vec3::new(tilt.cos(), tilt.sin(), 0.0),
            Vec3::ZERO,
        ];
        let s = normal_angle_error(&Plane(0.2), &hits, &normals, 1e-3);
        assert_eq!(s.count, 2);
        assert!((s.max - 10.0).abs() < 1e-3, "{s:?}");
        assert!((s.mean - 5.0).abs() < 1e-3);
        let e = surface_error(&Plane(0.0), &hits);
        assert!((e.max - 0.2).abs() < 1e-6);
    }
}
