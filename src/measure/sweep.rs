//! Resolution sweeps: bake a field at several resolutions, measure each grid against a
//! reference (near the surface, uniformly, on the surface, by sharp feature, optionally
//! through the analytic -> mesh -> grid chain and through a renderer), fit convergence orders,
//! and write `sweep.csv` and `sweep.md`.
//!
//! The driver takes the bake and the renderer as closures, so any bake (analytic field, mesh,
//! narrow band) and any marcher plug in without this module knowing them.

use std::io::Write;
use std::path::Path;

use glam::Vec3;
use serde::Serialize;

use super::chain::{ChainSplit, split};
use super::evaluation::{ErrorConfig, ErrorSets};
use super::reference::{Feature, Reference, ReferenceKind};
use super::stats::{
    CompareOptions, ErrorStats, OrderFit, Summary, compare_grouped, convergence_order,
    normal_angle_error, surface_error,
};
use super::surface::{SurfaceError, SurfaceReference, surface_error as mesh_surface_error};
use crate::bake::bake_field;
use crate::error::{Error, Result};
use crate::extract::{ExtractOptions, extract_dense};
use crate::grid::io::write_atomic;
use crate::grid::{DenseGrid, MAX_DIM};

/// What to sweep and how densely to measure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepConfig {
    /// Resolutions (samples along the longest axis of each grid), in the order given.
    pub resolutions: Vec<u32>,
    /// Points per sample set.
    pub samples: usize,
    /// Half-width of the near-surface band, in voxels of each grid.
    pub band_voxels: f32,
    /// Seed of every sample set.
    pub seed: u64,
    /// Measure `|grad| - 1` of each grid on the near-surface set (six evaluations per point).
    pub gradient: bool,
    /// Bakes per resolution at least; the row's time is their median.
    pub repeats: u32,
    /// Small bakes repeat beyond `repeats` until their total time reaches this many seconds
    /// (at most [`MAX_REPEATS`] bakes), so a bake of a few milliseconds is timed as well as a
    /// long one.
    pub min_bake_seconds: f64,
}

/// Most bakes of one resolution.
pub const MAX_REPEATS: u32 = 25;

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            resolutions: vec![16, 32, 64, 128, 256],
            samples: 20_000,
            band_voxels: 2.0,
            seed: 1,
            gradient: true,
            repeats: 3,
            min_bake_seconds: 0.25,
        }
    }
}

impl SweepConfig {
    /// Checks the configuration: at least one resolution, each in `2..=MAX_DIM`, no repeats,
    /// at least one sample, a positive finite band.
    pub fn validate(&self) -> Result<()> {
        if self.resolutions.is_empty() {
            return Err(Error::InvalidArgument(
                "a sweep needs at least one resolution".into(),
            ));
        }
        for (i, &r) in self.resolutions.iter().enumerate() {
            if !(2..=MAX_DIM).contains(&r) {
                return Err(Error::InvalidArgument(format!(
                    "resolution {r} must be between 2 and {MAX_DIM}"
                )));
            }
            if self.resolutions[..i].contains(&r) {
                return Err(Error::InvalidArgument(format!(
                    "resolution {r} is listed twice"
                )));
            }
        }
        if self.samples == 0 {
            return Err(Error::InvalidArgument(
                "the number of samples must be at least 1".into(),
            ));
        }
        if !(1..=MAX_REPEATS).contains(&self.repeats) {
            return Err(Error::InvalidArgument(format!(
                "repeats {} must be between 1 and {MAX_REPEATS}",
                self.repeats
            )));
        }
        if !(self.min_bake_seconds >= 0.0 && self.min_bake_seconds.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "minimum bake time {} must be a non-negative number of seconds",
                self.min_bake_seconds
            )));
        }
        if !(self.band_voxels > 0.0 && self.band_voxels.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "band {} must be a positive number of voxels",
                self.band_voxels
            )));
        }
        Ok(())
    }
}

/// One bake, as the sweep's bake closure returns it.
#[derive(Clone, Debug)]
pub struct Baked {
    /// The grid.
    pub grid: DenseGrid,
    /// Wall-clock seconds the bake took.
    pub seconds: f64,
    /// Bytes the baked representation takes (for a dense grid, 4 per sample).
    pub bytes: u64,
}

/// What a renderer reports about one image of a grid; the sweep measures the hits against the
/// reference.
#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    /// Wall-clock seconds for the image.
    pub seconds: f64,
    /// Rays traced.
    pub rays: usize,
    /// Mean march steps per ray.
    pub mean_steps: f64,
    /// World-space hit points.
    pub hits: Vec<Vec3>,
    /// The renderer's normal at each hit (same order as `hits`).
    pub normals: Vec<Vec3>,
}

/// A renderer's figures and the error of its hits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RenderRow {
    /// Wall-clock seconds for the image.
    pub seconds: f64,
    /// Rays traced.
    pub rays: usize,
    /// Rays that hit.
    pub hits: usize,
    /// Mean march steps per ray.
    pub mean_steps: f64,
    /// `|reference(hit)|`, world units.
    pub surface_error: Summary,
    /// Angle between the rendered normal and the reference gradient, degrees.
    pub normal_error_deg: Summary,
}

/// Error by sharp feature for references that have them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FeatureErrors {
    /// A point is an edge (corner) point when within this distance of an edge (corner):
    /// `2 * band + 4 * voxel_size`, wide enough that every near-surface point whose cell
    /// meets an edge, a corner or the medial planes running inwards from the edges is in
    /// the edge or corner group.
    pub radius: f32,
    /// Near-surface error away from edges and corners.
    pub face: ErrorStats,
    /// Near-surface error near edges.
    pub edge: ErrorStats,
    /// Near-surface error near corners.
    pub corner: ErrorStats,
}

impl FeatureErrors {
    /// The stats of one feature.
    #[must_use]
    pub fn get(&self, f: Feature) -> &ErrorStats {
        match f {
            Feature::Face => &self.face,
            Feature::Edge => &self.edge,
            Feature::Corner => &self.corner,
        }
    }
}

/// The iso-surface extracted from one grid ([`crate::extract`]) and its surface error against
/// the reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SurfaceRow {
    /// Triangles of the extracted mesh.
    pub triangles: usize,
    /// Wall-clock seconds of the extraction.
    pub extract_seconds: f64,
    /// Chamfer, Hausdorff and normal consistency against the reference.
    pub error: SurfaceError,
}

/// The measurements of one resolution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRow {
    /// Requested resolution.
    pub res: u32,
    /// Grid samples per axis.
    pub dims: [u32; 3],
    /// Voxel size (the `h` of the convergence fits), world units.
    pub voxel_size: f32,
    /// Bake wall-clock seconds: the median of `bake_repeats` bakes.
    pub bake_seconds: f64,
    /// Fastest of the bakes.
    pub bake_seconds_min: f64,
    /// Slowest of the bakes.
    pub bake_seconds_max: f64,
    /// Bakes timed.
    pub bake_repeats: u32,
    /// Bytes of the baked grid.
    pub bytes: u64,
    /// Near-surface band half-width, world units (`band_voxels * voxel_size`).
    pub band: f32,
    /// Error within the band (with `|grad| - 1` when configured).
    pub near: ErrorStats,
    /// Error over points uniform in the reference's box.
    pub uniform: ErrorStats,
    /// Error on the reference's zero set.
    pub surface: ErrorStats,
    /// Near-surface error by sharp feature, when the reference has them.
    pub features: Option<FeatureErrors>,
    /// Tessellation / grid split of the near-surface error, when an analytic field behind a
    /// mesh reference was given.
    pub chain: Option<ChainSplit>,
    /// Renderer figures, when a renderer was given.
    pub render: Option<RenderRow>,
    /// The extracted surface's error (`None` when the grid has no surface).
    pub surface_mesh: Option<SurfaceRow>,
}

/// Fitted convergence orders (slope of log error against log voxel size).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Orders {
    /// Near-surface RMS error: the sweep's `convergence_order`.
    pub near_rms: Option<OrderFit>,
    /// Near-surface max error.
    pub near_max: Option<OrderFit>,
    /// Uniform RMS error.
    pub uniform_rms: Option<OrderFit>,
    /// On-surface RMS error.
    pub surface_rms: Option<OrderFit>,
    /// Near-surface RMS error near faces, edges and corners.
    pub face_rms: Option<OrderFit>,
    /// See `face_rms`.
    pub edge_rms: Option<OrderFit>,
    /// See `face_rms`.
    pub corner_rms: Option<OrderFit>,
    /// Symmetric Hausdorff distance of the extracted surface: the sweep's
    /// `hausdorff_convergence_order`.
    pub hausdorff: Option<OrderFit>,
    /// Symmetric Chamfer distance of the extracted surface.
    pub chamfer: Option<OrderFit>,
}

/// A finished sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sweep {
    /// The reference's name (`scene:box`, a mesh path).
    pub reference: String,
    /// Analytic or mesh.
    pub reference_kind: ReferenceKind,
    /// The reference's description.
    pub description: String,
    /// The analytic field behind a mesh reference, when given.
    pub analytic: Option<String>,
    /// How it was measured.
    pub config: SweepConfig,
    /// Sample points on the surface that every row shares.
    pub surface_samples: usize,
    /// Largest coordinate magnitude of the reference's box: f32 rounding of positions and
    /// distances is relative to it.
    pub scale: f32,
    /// One row per resolution.
    pub rows: Vec<SweepRow>,
    /// Fitted orders.
    pub orders: Orders,
}

impl Sweep {
    /// The headline figure: order of the near-surface RMS error.
    #[must_use]
    pub fn convergence_order(&self) -> Option<f64> {
        self.orders.near_rms.map(|f| f.order)
    }

    /// Order of the extracted surface's Hausdorff distance to the reference.
    #[must_use]
    pub fn hausdorff_convergence_order(&self) -> Option<f64> {
        self.orders.hausdorff.map(|f| f.order)
    }
}

/// Runs a sweep: for each resolution, `bake(res)` makes a grid; the grid is compared with
/// `reference` on three seeded sample sets (near the surface within `band_voxels` of that
/// grid's voxels, uniform in the reference's box, on the surface); when the reference has
/// sharp features the near-surface error is also split by feature; when `analytic` is given
/// (the exact field a mesh reference tessellates), the near-surface error is split into
/// tessellation and grid parts (with a grid baked from `analytic` on the same spec); when
/// `render` is given, its hits are measured against the reference. `progress(done, total)` is
/// called after each resolution.
///
/// Errors come only from the configuration and from `bake`.
pub fn sweep(
    cfg: &SweepConfig,
    reference: &Reference,
    analytic: Option<&Reference>,
    bake: &mut dyn FnMut(u32) -> Result<Baked>,
    render: Option<&dyn Fn(&DenseGrid) -> RenderStats>,
    progress: Option<&dyn Fn(u64, u64)>,
) -> Result<Sweep> {
    cfg.validate()?;
    let rf = reference.field();
    let b = reference.bounds;
    // The grids are baked around the reference's box with non-negative padding, so the shared
    // error computation's box (the reference's box clipped to the grid) is that box for all.
    let ecfg = ErrorConfig {
        samples: cfg.samples,
        band_voxels: cfg.band_voxels,
        seed: cfg.seed,
        gradient: cfg.gradient,
    };
    let sets = ErrorSets::new(reference, b, &ecfg, None);
    let mut rows = Vec::with_capacity(cfg.resolutions.len());
    for (i, &res) in cfg.resolutions.iter().enumerate() {
        let (baked, timing) = bake_repeated(cfg, res, bake)?;
        let grid = &baked.grid;
        let spec = *grid.spec();
        let h = spec.voxel_size;
        let plain = CompareOptions::default();
        let measured = sets.measure(grid, &spec, reference, None);
        let band = measured.band;
        let near_points = &measured.near_points;
        let features = reference.has_features().then(|| {
            let radius = 2.0 * band + 4.0 * h;
            let groups: Vec<usize> = near_points
                .iter()
                .map(|&p| reference.feature(p, radius).map_or(3, Feature::index))
                .collect();
            let s = compare_grouped(grid, rf, near_points, &groups, 3, &plain);
            FeatureErrors {
                radius,
                face: s[0],
                edge: s[1],
                corner: s[2],
            }
        });
        let chain = analytic.map(|a| {
            let ag = bake_field(a.field(), &spec, None);
            split(a.field(), rf, grid, &ag, near_points)
        });
        let render = render.map(|r| {
            let st = r(grid);
            RenderRow {
                seconds: st.seconds,
                rays: st.rays,
                hits: st.hits.len(),
                mean_steps: st.mean_steps,
                surface_error: surface_error(rf, &st.hits),
                normal_error_deg: normal_angle_error(rf, &st.hits, &st.normals, 0.1 * h),
            }
        });
        // The surface back out of the grid, measured against the reference surface (seeded
        // area-uniform samples both ways, exact closest points).
        let surface_mesh = {
            let t = std::time::Instant::now();
            let e = extract_dense(grid, &ExtractOptions::default());
            let extract_seconds = t.elapsed().as_secs_f64();
            e.to_mesh().ok().map(|m| SurfaceRow {
                triangles: m.num_triangles(),
                extract_seconds,
                error: mesh_surface_error(
                    &m,
                    &SurfaceReference::of(reference),
                    cfg.samples,
                    cfg.seed.wrapping_add(3),
                ),
            })
        };
        rows.push(SweepRow {
            res,
            dims: spec.dims.to_array(),
            voxel_size: h,
            bake_seconds: timing.median,
            bake_seconds_min: timing.min,
            bake_seconds_max: timing.max,
            bake_repeats: timing.count,
            bytes: baked.bytes,
            band,
            near: measured.near,
            uniform: measured.uniform,
            surface: measured.surface,
            features,
            chain,
            render,
            surface_mesh,
        });
        if let Some(p) = progress {
            p(i as u64 + 1, cfg.resolutions.len() as u64);
        }
    }
    let orders = fit_orders(&rows);
    Ok(Sweep {
        reference: reference.name.clone(),
        reference_kind: reference.kind,
        description: reference.description.clone(),
        analytic: analytic.map(|a| a.name.clone()),
        config: cfg.clone(),
        surface_samples: sets.surface.points.len(),
        scale: b.min.abs().max(b.max.abs()).max_element(),
        rows,
        orders,
    })
}

/// Median, fastest and slowest of a resolution's bakes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Median seconds (the mean of the middle two for an even count).
    pub median: f64,
    /// Fastest.
    pub min: f64,
    /// Slowest.
    pub max: f64,
    /// Bakes timed.
    pub count: u32,
}

impl Timing {
    /// The timing of `seconds` (at least one value).
    #[must_use]
    pub fn of(seconds: &[f64]) -> Timing {
        let mut v = seconds.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = match n {
            0 => 0.0,
            _ if n % 2 == 1 => v[n / 2],
            _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
        };
        Timing {
            median,
            min: v.first().copied().unwrap_or(0.0),
            max: v.last().copied().unwrap_or(0.0),
            count: n as u32,
        }
    }
}

/// Bakes `res` `cfg.repeats` times, and more while the total stays under
/// `cfg.min_bake_seconds` (up to [`MAX_REPEATS`]); keeps the last grid (bakes are
/// deterministic, so every repeat gives the same grid).
fn bake_repeated(
    cfg: &SweepConfig,
    res: u32,
    bake: &mut dyn FnMut(u32) -> Result<Baked>,
) -> Result<(Baked, Timing)> {
    let mut times = Vec::new();
    loop {
        let baked = bake(res)?;
        times.push(baked.seconds);
        let total: f64 = times.iter().sum();
        let n = times.len() as u32;
        if n >= MAX_REPEATS || (n >= cfg.repeats && total >= cfg.min_bake_seconds) {
            return Ok((baked, Timing::of(&times)));
        }
    }
}

fn fit_orders(rows: &[SweepRow]) -> Orders {
    let hs: Vec<f64> = rows.iter().map(|r| r.voxel_size as f64).collect();
    let fit = |f: &dyn Fn(&SweepRow) -> Option<f64>| {
        let (h, e): (Vec<f64>, Vec<f64>) = rows
            .iter()
            .zip(&hs)
            .filter_map(|(r, &h)| f(r).map(|e| (h, e)))
            .unzip();
        convergence_order(&h, &e)
    };
    let feat = |k: Feature| {
        fit(&move |r: &SweepRow| {
            r.features
                .as_ref()
                .map(|f| f.get(k))
                .filter(|s| s.count > 0)
                .map(|s| s.rms)
        })
    };
    let nonempty = |s: &ErrorStats, v: f64| (s.count > 0).then_some(v);
    Orders {
        near_rms: fit(&|r| nonempty(&r.near, r.near.rms)),
        near_max: fit(&|r| nonempty(&r.near, r.near.max)),
        uniform_rms: fit(&|r| nonempty(&r.uniform, r.uniform.rms)),
        surface_rms: fit(&|r| nonempty(&r.surface, r.surface.rms)),
        face_rms: feat(Feature::Face),
        edge_rms: feat(Feature::Edge),
        corner_rms: feat(Feature::Corner),
        hausdorff: fit(&|r| r.surface_mesh.map(|m| m.error.hausdorff)),
        chamfer: fit(&|r| r.surface_mesh.map(|m| m.error.chamfer)),
    }
}

/// Below this many units in the last place of the reference box's size, an error is f32
/// rounding rather than a property of the grid.
const ROUNDING_ULPS: f64 = 16.0;

/// One paragraph on where the error concentrates, computed from the finest row that has
/// per-feature figures, or `None` when the reference has no sharp features.
#[must_use]
pub fn feature_verdict(s: &Sweep) -> Option<String> {
    let row = s.rows.iter().rev().find(|r| r.features.is_some())?;
    let f = row.features.as_ref()?;
    let rounding = ROUNDING_ULPS * f32::EPSILON as f64 * (s.scale as f64).max(1.0);
    let mut out = format!("At resolution {} (h = {:.4}): ", row.res, row.voxel_size);
    let face = &f.face;
    if face.count == 0 {
        out.push_str("no near-surface point is away from the edges at this resolution; ");
    } else if face.max <= rounding {
        out.push_str(&format!(
            "near faces the max error is {:.2e}, f32 rounding: the field is linear there and trilinear interpolation reproduces it exactly; ",
            face.max
        ));
    } else {
        out.push_str(&format!(
            "near faces the max error is {:.2e} (RMS {:.2e}); ",
            face.max, face.rms
        ));
    }
    let mut worse = Vec::new();
    for (k, stats, order) in [
        (Feature::Edge, &f.edge, s.orders.edge_rms),
        (Feature::Corner, &f.corner, s.orders.corner_rms),
    ] {
        if stats.count == 0 {
            continue;
        }
        let ord = order.map_or("no fit".to_string(), |o| format!("order {:.2}", o.order));
        out.push_str(&format!(
            "near {}s it is {:.2e} (RMS {:.2e}, RMS converging at {ord}); ",
            k.name(),
            stats.max,
            stats.rms
        ));
        let degraded = stats.max > 10.0 * face.max.max(rounding)
            || order.is_some_and(|o| o.order < SMOOTH_ORDER_LOW);
        if degraded {
            worse.push(k.name());
        }
    }
    if worse.is_empty() {
        out.push_str("the error does not concentrate at edges or corners.");
    } else {
        out.push_str(&format!(
            "the grid degrades at {}: the distance field is not smooth there (curvature 1/r around edges and corners outside, a gradient kink on the medial planes inside), so trilinear interpolation loses its second order.",
            worse
                .iter()
                .map(|w| format!("{w}s"))
                .collect::<Vec<_>>()
                .join(" and ")
        ));
    }
    Some(out)
}

/// Trilinear interpolation of a smooth field converges at order 2; fitted orders from 1.7 up
/// count as that.
pub const SMOOTH_ORDER_LOW: f64 = 1.7;

/// `0.012 (0.011–0.014, 9×)`: median bake time, its range and the number of bakes.
fn bake_time_text(r: &SweepRow) -> String {
    if r.bake_repeats <= 1 {
        format!("{:.3}", r.bake_seconds)
    } else {
        format!(
            "{:.3} ({:.3}–{:.3}, {}×)",
            r.bake_seconds, r.bake_seconds_min, r.bake_seconds_max, r.bake_repeats
        )
    }
}

fn fit_text(f: Option<OrderFit>) -> String {
    f.map_or("n/a".into(), |f| format!("{:.2}", f.order))
}

fn csv_header(s: &Sweep) -> Vec<String> {
    let mut h: Vec<String> = [
        "res",
        "nx",
        "ny",
        "nz",
        "voxel_size",
        "bake_seconds",
        "grid_bytes",
        "bake_seconds_min",
        "bake_seconds_max",
        "bake_repeats",
        "band",
        "near_count",
        "near_max",
        "near_mean",
        "near_rms",
        "near_bias",
        "near_wrong_sign",
        "grad_norm_mean",
        "grad_norm_rms",
        "grad_norm_max_abs",
        "uniform_count",
        "uniform_max",
        "uniform_mean",
        "uniform_rms",
        "uniform_wrong_sign",
        "surface_count",
        "surface_max",
        "surface_mean",
        "surface_rms",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if s.rows.iter().any(|r| r.features.is_some()) {
        h.push("feature_radius".into());
        for f in Feature::ALL {
            for m in ["count", "max", "rms"] {
                h.push(format!("{}_{m}", f.name()));
            }
        }
    }
    if s.rows.iter().any(|r| r.chain.is_some()) {
        for part in ["tessellation", "grid", "total", "grid_from_analytic"] {
            h.push(format!("{part}_max"));
            h.push(format!("{part}_rms"));
        }
    }
    if s.rows.iter().any(|r| r.render.is_some()) {
        for c in [
            "render_seconds",
            "rays",
            "hits",
            "mean_steps",
            "hit_surface_max",
            "hit_surface_rms",
            "normal_deg_max",
            "normal_deg_mean",
        ] {
            h.push(c.into());
        }
    }
    if s.rows.iter().any(|r| r.surface_mesh.is_some()) {
        for c in SURFACE_COLUMNS {
            h.push(c.into());
        }
    }
    h
}

fn csv_row(s: &Sweep, r: &SweepRow) -> Vec<String> {
    let g = r.near.gradient;
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:e}"));
    let mut c = vec![
        r.res.to_string(),
        r.dims[0].to_string(),
        r.dims[1].to_string(),
        r.dims[2].to_string(),
        format!("{:e}", r.voxel_size),
        format!("{:e}", r.bake_seconds),
        r.bytes.to_string(),
        format!("{:e}", r.bake_seconds_min),
        format!("{:e}", r.bake_seconds_max),
        r.bake_repeats.to_string(),
        format!("{:e}", r.band),
        r.near.count.to_string(),
        format!("{:e}", r.near.max),
        format!("{:e}", r.near.mean),
        format!("{:e}", r.near.rms),
        format!("{:e}", r.near.bias),
        r.near.wrong_sign.to_string(),
        opt(g.map(|g| g.mean)),
        opt(g.map(|g| g.rms)),
        opt(g.map(|g| g.max_abs)),
        r.uniform.count.to_string(),
        format!("{:e}", r.uniform.max),
        format!("{:e}", r.uniform.mean),
        format!("{:e}", r.uniform.rms),
        r.uniform.wrong_sign.to_string(),
        r.surface.count.to_string(),
        format!("{:e}", r.surface.max),
        format!("{:e}", r.surface.mean),
        format!("{:e}", r.surface.rms),
    ];
    if s.rows.iter().any(|r| r.features.is_some()) {
        match &r.features {
            Some(f) => {
                c.push(format!("{:e}", f.radius));
                for k in Feature::ALL {
                    let e = f.get(k);
                    c.push(e.count.to_string());
                    c.push(format!("{:e}", e.max));
                    c.push(format!("{:e}", e.rms));
                }
            }
            None => c.extend(std::iter::repeat_n(String::new(), 10)),
        }
    }
    if s.rows.iter().any(|r| r.chain.is_some()) {
        match &r.chain {
            Some(ch) => {
                for e in [
                    &ch.tessellation,
                    &ch.grid,
                    &ch.total,
                    &ch.grid_from_analytic,
                ] {
                    c.push(format!("{:e}", e.max));
                    c.push(format!("{:e}", e.rms));
                }
            }
            None => c.extend(std::iter::repeat_n(String::new(), 8)),
        }
    }
    if s.rows.iter().any(|r| r.render.is_some()) {
        match &r.render {
            Some(x) => c.extend([
                format!("{:e}", x.seconds),
                x.rays.to_string(),
                x.hits.to_string(),
                format!("{:e}", x.mean_steps),
                format!("{:e}", x.surface_error.max),
                format!("{:e}", x.surface_error.rms),
                format!("{:e}", x.normal_error_deg.max),
                format!("{:e}", x.normal_error_deg.mean),
            ]),
            None => c.extend(std::iter::repeat_n(String::new(), 8)),
        }
    }
    if s.rows.iter().any(|r| r.surface_mesh.is_some()) {
        match &r.surface_mesh {
            Some(m) => {
                let e = &m.error;
                c.extend([
                    m.triangles.to_string(),
                    format!("{:e}", m.extract_seconds),
                    format!("{:e}", e.chamfer),
                    format!("{:e}", e.chamfer_to_reference),
                    format!("{:e}", e.chamfer_from_reference),
                    format!("{:e}", e.hausdorff),
                    format!("{:e}", e.hausdorff_to_reference),
                    format!("{:e}", e.hausdorff_from_reference),
                    format!("{:e}", e.normal_consistency),
                ]);
            }
            None => c.extend(std::iter::repeat_n(String::new(), SURFACE_COLUMNS.len())),
        }
    }
    c
}

/// CSV columns of the extracted surface's figures.
const SURFACE_COLUMNS: [&str; 9] = [
    "mesh_triangles",
    "extract_seconds",
    "chamfer",
    "chamfer_to_reference",
    "chamfer_from_reference",
    "hausdorff",
    "hausdorff_to_reference",
    "hausdorff_from_reference",
    "normal_consistency",
];

/// The sweep as CSV text: a header line, then one line per resolution. Numbers are plain
/// (`1.5e-3` style for reals); no field needs quoting. Absent optional figures are empty.
#[must_use]
pub fn csv(s: &Sweep) -> String {
    let mut out = csv_header(s).join(",");
    out.push('\n');
    for r in &s.rows {
        out.push_str(&csv_row(s, r).join(","));
        out.push('\n');
    }
    out
}

/// The sweep as a Markdown report: what was measured, the main table, the fitted orders, and
/// the per-feature, chain and render tables when present. `title_note` (e.g. machine and
/// date, from the CLI) is printed under the title when not empty.
#[must_use]
pub fn markdown(s: &Sweep, title_note: &str) -> String {
    let c = &s.config;
    let mut o = String::new();
    o.push_str(&format!("# Resolution sweep: `{}`\n\n", s.reference));
    if !title_note.is_empty() {
        o.push_str(&format!("{title_note}\n\n"));
    }
    o.push_str(&format!(
        "Reference ({}): {}.{}\n\n",
        match s.reference_kind {
            ReferenceKind::Analytic => "analytic",
            ReferenceKind::Mesh => "mesh",
        },
        s.description,
        s.analytic.as_ref().map_or(String::new(), |a| format!(
            " Analytic field behind it: `{a}`."
        ))
    ));
    o.push_str(&format!(
        "Errors are absolute, in world units, of the trilinear grid against the reference: **near** = {} points uniform within {} voxels of the surface (`|ref| < band`), **uniform** = {} points in the reference's box, **surface** = {} points on the zero set (shared by all rows). Seed {}. ‖∇‖−1 RMS is the RMS over the near set of the grid’s gradient norm minus 1 (central differences, step h/10; 0 for an exact distance field). Order = least-squares slope of log error against log h. Bake s = median of the row's bakes (at least {} each, more while a resolution's bakes total under {} s), with the fastest and slowest in brackets.\n\n",
        s.rows.first().map_or(c.samples, |r| r.near.count),
        c.band_voxels,
        s.rows.first().map_or(c.samples, |r| r.uniform.count),
        s.surface_samples,
        c.seed,
        c.repeats,
        c.min_bake_seconds
    ));
    o.push_str("| res | dims | h | bake s | MiB | near max | near mean | near RMS | wrong sign | ‖∇‖−1 RMS | uniform max | uniform RMS | surface max | surface RMS |\n");
    o.push_str("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in &s.rows {
        o.push_str(&format!(
            "| {} | {}×{}×{} | {:.4} | {} | {:.2} | {:.2e} | {:.2e} | {:.2e} | {} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |\n",
            r.res,
            r.dims[0],
            r.dims[1],
            r.dims[2],
            r.voxel_size,
            bake_time_text(r),
            r.bytes as f64 / (1024.0 * 1024.0),
            r.near.max,
            r.near.mean,
            r.near.rms,
            r.near.wrong_sign,
            r.near
                .gradient
                .map_or("n/a".into(), |g| format!("{:.2e}", g.rms)),
            r.uniform.max,
            r.uniform.rms,
            r.surface.max,
            r.surface.rms,
        ));
    }
    let ord = &s.orders;
    o.push_str(&format!(
        "\n**Convergence order** (near-surface RMS): **{}**{}. Near-surface max: {}; uniform RMS: {}; surface RMS: {}.\n",
        fit_text(ord.near_rms),
        ord.near_rms
            .map_or(String::new(), |f| format!(" (R² = {:.4}, {} points)", f.r_squared, f.points)),
        fit_text(ord.near_max),
        fit_text(ord.uniform_rms),
        fit_text(ord.surface_rms),
    ));
    if s.rows.iter().any(|r| r.features.is_some()) {
        o.push_str("\n## Where the error is\n\n");
        o.push_str("Near-surface points grouped by the box feature they are near (within `radius = 2·band + 4h` of an edge or corner).\n\n");
        o.push_str("| res | radius | face n | face max | face RMS | edge n | edge max | edge RMS | corner n | corner max | corner RMS |\n");
        o.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for r in &s.rows {
            if let Some(f) = &r.features {
                o.push_str(&format!(
                    "| {} | {:.4} | {} | {:.2e} | {:.2e} | {} | {:.2e} | {:.2e} | {} | {:.2e} | {:.2e} |\n",
                    r.res, f.radius, f.face.count, f.face.max, f.face.rms, f.edge.count, f.edge.max,
                    f.edge.rms, f.corner.count, f.corner.max, f.corner.rms
                ));
            }
        }
        let rounding = ROUNDING_ULPS * f32::EPSILON as f64 * (s.scale as f64).max(1.0);
        let face_rounding = s
            .rows
            .iter()
            .filter_map(|r| r.features.as_ref())
            .all(|f| f.face.max <= rounding);
        o.push_str(&format!(
            "\nRMS orders: face {}, edge {}, corner {}.\n",
            if face_rounding {
                "none (f32 rounding only)".to_string()
            } else {
                fit_text(ord.face_rms)
            },
            fit_text(ord.edge_rms),
            fit_text(ord.corner_rms)
        ));
        if let Some(v) = feature_verdict(s) {
            o.push_str(&format!("\n{v}\n"));
        }
    }
    if s.rows.iter().any(|r| r.chain.is_some()) {
        o.push_str("\n## Tessellation and grid error\n\n");
        o.push_str("On the near-surface set: **tessellation** = mesh distance vs analytic field, **grid** = grid of the mesh vs mesh distance, **total** = grid of the mesh vs analytic field (at most the sum of the two, point by point), **grid from analytic** = a grid baked straight from the analytic field on the same spec.\n\n");
        o.push_str("| res | tessellation max | tessellation RMS | grid max | grid RMS | total max | total RMS | grid from analytic max | grid from analytic RMS | bound holds |\n");
        o.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
        for r in &s.rows {
            if let Some(ch) = &r.chain {
                o.push_str(&format!(
                    "| {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {} |\n",
                    r.res,
                    ch.tessellation.max,
                    ch.tessellation.rms,
                    ch.grid.max,
                    ch.grid.rms,
                    ch.total.max,
                    ch.total.rms,
                    ch.grid_from_analytic.max,
                    ch.grid_from_analytic.rms,
                    if ch.max_bound_holds() && ch.triangle_violations == 0 {
                        "yes"
                    } else {
                        "NO"
                    }
                ));
            }
        }
    }
    if s.rows.iter().any(|r| r.surface_mesh.is_some()) {
        o.push_str("\n## Surface back out of the grid\n\n");
        o.push_str("The zero set extracted from each grid (marching tetrahedra, `sdfbake mesh`) against the reference surface: **Chamfer** = mean distance, **Hausdorff** = max distance, over seeded area-uniform samples on each surface with exact closest points on the other (*to* = from the extracted samples to the reference, *from* = the reverse); **normals** = mean |n·n'| at closest points.\n\n");
        o.push_str("| res | triangles | extract s | Chamfer | Chamfer to | Chamfer from | Hausdorff | Hausdorff to | Hausdorff from | normals |\n");
        o.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for r in &s.rows {
            if let Some(m) = &r.surface_mesh {
                let e = &m.error;
                o.push_str(&format!(
                    "| {} | {} | {:.3} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.5} |\n",
                    r.res,
                    m.triangles,
                    m.extract_seconds,
                    e.chamfer,
                    e.chamfer_to_reference,
                    e.chamfer_from_reference,
                    e.hausdorff,
                    e.hausdorff_to_reference,
                    e.hausdorff_from_reference,
                    e.normal_consistency
                ));
            }
        }
        o.push_str(&format!(
            "\n**Hausdorff convergence order**: **{}**; Chamfer: {}.\n",
            fit_text(ord.hausdorff),
            fit_text(ord.chamfer)
        ));
    }
    if s.rows.iter().any(|r| r.render.is_some()) {
        o.push_str("\n## Rendering\n\n");
        o.push_str("| res | render s | rays | hits | mean steps | hit surface max | hit surface RMS | normal max ° | normal mean ° |\n");
        o.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for r in &s.rows {
            if let Some(x) = &r.render {
                o.push_str(&format!(
                    "| {} | {:.3} | {} | {} | {:.1} | {:.2e} | {:.2e} | {:.2} | {:.2} |\n",
                    r.res,
                    x.seconds,
                    x.rays,
                    x.hits,
                    x.mean_steps,
                    x.surface_error.max,
                    x.surface_error.rms,
                    x.normal_error_deg.max,
                    x.normal_error_deg.mean
                ));
            }
        }
    }
    o
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, |w| {
        w.write_all(text.as_bytes()).map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timing_is_the_median_with_its_range() {
        let t = Timing::of(&[0.3, 0.1, 0.2]);
        assert_eq!((t.median, t.min, t.max, t.count), (0.2, 0.1, 0.3, 3));
        assert_eq!(Timing::of(&[0.4, 0.1, 0.2, 0.3]).median, 0.25);
    }

    #[test]
    fn small_bakes_repeat_until_the_time_floor() {
        let spec =
            crate::grid::GridSpec::new(glam::Vec3::ZERO, 1.0, glam::UVec3::splat(2)).unwrap();
        let grid = DenseGrid::new(spec, vec![1.0; 8]).unwrap();
        let mut calls = 0u32;
        let mut bake = |_res: u32| -> Result<Baked> {
            calls += 1;
            Ok(Baked {
                grid: grid.clone(),
                seconds: 0.01,
                bytes: 32,
            })
        };
        let cfg = SweepConfig {
            repeats: 3,
            min_bake_seconds: 0.1,
            ..SweepConfig::default()
        };
        // 0.01 s bakes: ten reach the 0.1 s floor (more than the 3 asked for).
        let (_, t) = bake_repeated(&cfg, 8, &mut bake).unwrap();
        assert!((10..=11).contains(&t.count), "{t:?}");
        let cfg = SweepConfig {
            repeats: 3,
            min_bake_seconds: 0.0,
            ..SweepConfig::default()
        };
        assert_eq!(bake_repeated(&cfg, 8, &mut bake).unwrap().1.count, 3);
        let cfg = SweepConfig {
            repeats: 1,
            min_bake_seconds: 1e9,
            ..SweepConfig::default()
        };
        assert_eq!(
            bake_repeated(&cfg, 8, &mut bake).unwrap().1.count,
            MAX_REPEATS
        );
        // Every counted bake was a call of the closure.
        assert!(calls >= 10 + 3 + MAX_REPEATS, "{calls}");
    }
}
