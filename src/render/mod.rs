//! Rendering a field: cameras ([`camera`]), shading ([`shade`]), the frame loop ([`render`]) and
//! image output ([`image`]). The loop runs rows in parallel (rayon) and allocates nothing per
//! ray.

pub mod camera;
pub mod field;
pub mod image;
pub mod shade;

use glam::Vec3;
use rayon::prelude::*;

use crate::march::{MarchConfig, Marcher, Trace, TraceKind, normal_tetrahedron};

pub use camera::{Camera, Projection};
pub use field::Field;
pub use image::{ImageFormat, write_frame};
pub use shade::{ShadeConfig, Shadows};

/// The views of a frame that can be written as a PNG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Aov {
    /// Lit colour.
    Shaded,
    /// Surface normal as colour.
    Normal,
    /// Hit distance.
    Depth,
    /// Step-count heat map.
    Steps,
}

impl Aov {
    /// Lower-case name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Aov::Shaded => "shaded",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
            Aov::Steps => "steps",
        }
    }
}

/// What to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderConfig {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Primary-ray march settings (shadow rays use them too).
    pub march: MarchConfig,
    /// Shade hits (normals, light, shadows, occlusion); `None` computes only the primary march
    /// (depth and steps), the case the benchmark times.
    pub shading: Option<ShadeConfig>,
    /// Compute normals even without shading (for the normal view); the offset `h`.
    pub normals: Option<f32>,
}

/// Counts over the primary rays of a frame.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RenderStats {
    /// Primary rays (one per pixel).
    pub rays: u64,
    /// Rays that hit.
    pub hits: u64,
    /// Rays stopped by `max_steps` (neither hit nor miss).
    pub capped: u64,
    /// Sum of steps over all rays.
    pub total_steps: u64,
    /// Most steps of one ray.
    pub max_steps: u32,
}

impl RenderStats {
    /// Mean steps per ray.
    #[must_use]
    pub fn mean_steps(&self) -> f64 {
        if self.rays == 0 {
            0.0
        } else {
            self.total_steps as f64 / self.rays as f64
        }
    }

    /// Counts from a set of traces.
    #[must_use]
    pub fn from_traces(traces: &[Trace]) -> Self {
        let mut s = RenderStats::default();
        for t in traces {
            s.rays += 1;
            s.total_steps += u64::from(t.steps);
            s.max_steps = s.max_steps.max(t.steps);
            match t.kind {
                TraceKind::Hit => s.hits += 1,
                TraceKind::Capped => s.capped += 1,
                TraceKind::Miss => {}
            }
        }
        s
    }
}

/// A rendered frame: per-pixel traces, and normals and colours when asked for. Row-major from
/// the top-left pixel.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The primary march of each pixel.
    pub traces: Vec<Trace>,
    /// Unit normals at hits (zero elsewhere); empty when not computed.
    pub normals: Vec<Vec3>,
    /// Linear colours; empty when not shaded.
    pub shaded: Vec<Vec3>,
    /// Counts over the primary rays.
    pub stats: RenderStats,
}

/// Side of the square pixel tiles the frame loop walks.
const TILE: usize = 8;

/// Renders `marcher`'s field through `camera`. Total: every pixel gets a trace; parallel over
/// bands of rows, deterministic (each pixel depends only on its own ray).
#[must_use]
pub fn render(marcher: &Marcher<'_>, camera: &Camera, cfg: &RenderConfig) -> Frame {
    render_observed(marcher, camera, cfg, None)
}

/// [`render`], calling `progress(bands done, bands)` after each band of 8 rows (from any
/// thread). The frame is the same with or without the hook.
#[must_use]
pub fn render_observed(
    marcher: &Marcher<'_>,
    camera: &Camera,
    cfg: &RenderConfig,
    progress: Option<crate::bake::Progress<'_>>,
) -> Frame {
    let (w, h) = (cfg.width, cfg.height);
    let n = w as usize * h as usize;
    let field = marcher.field();
    let normal_h = cfg.shading.map(|s| s.normal_h).or(cfg.normals);
    let mut traces = vec![Trace::miss(0.0, 0); n];
    let mut normals = vec![Vec3::ZERO; if normal_h.is_some() { n } else { 0 }];
    let mut shaded = vec![Vec3::ZERO; if cfg.shading.is_some() { n } else { 0 }];
    let row = w as usize;
    if row > 0 {
        // Work in bands of TILE rows, and inside a band in TILE x TILE tiles: neighbouring rays
        // then walk the same cells, so a grid's samples stay in cache.
        let band = row * TILE;
        let bands = (h as usize).div_ceil(TILE);
        fn split(v: &mut [Vec3], band: usize, bands: usize) -> Vec<&mut [Vec3]> {
            if v.is_empty() {
                (0..bands).map(|_| &mut [][..]).collect()
            } else {
                v.chunks_mut(band).collect()
            }
        }
        let normal_bands = split(&mut normals, band, bands);
        let done = std::sync::atomic::AtomicU64::new(0);
        let shaded_bands = split(&mut shaded, band, bands);
        traces
            .par_chunks_mut(band)
            .zip(normal_bands)
            .zip(shaded_bands)
            .enumerate()
            .for_each(|(b, ((tr, nr), sr))| {
                let rows = tr.len() / row;
                for x0 in (0..row).step_by(TILE) {
                    for y in 0..rows {
                        let j = (b * TILE + y) as u32;
                        for i in x0..(x0 + TILE).min(row) {
                            let k = y * row + i;
                            let ray = camera.pixel_ray(i as u32, j, w, h);
                            let t = marcher.trace(&ray, &cfg.march);
                            tr[k] = t;
                            if let (Some(nh), true) = (normal_h, t.is_hit()) {
                                let p = ray.at(t.t);
                                let nv = normal_tetrahedron(field, p, nh);
                                if !nr.is_empty() {
                                    nr[k] = nv;
                                }
                                if let Some(sc) = &cfg.shading {
                                    sr[k] = shade::shade_point(field, p, nv, sc, &cfg.march);
                                }
                            } else if !sr.is_empty() {
                                sr[k] = shade::background(ray.dir, camera.up);
                            }
                        }
                    }
                }
                if let Some(cb) = progress {
                    let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                    cb(d, bands as u64);
                }
            });
    }
    let stats = RenderStats::from_traces(&traces);
    Frame {
        width: w,
        height: h,
        traces,
        normals,
        shaded,
        stats,
    }
}

/// Renders `field` through a pinhole camera at `view` with the field's own march settings
/// ([`Field::march_config`]) and, when `shade` is set, the headlight shading with soft shadows
/// and occlusion (normals are computed either way). The one-call form the report commands use;
/// `sdfbake render` exposes every knob.
pub fn render_view(
    field: &Field,
    view: crate::sdf::scenes::SceneView,
    width: u32,
    height: u32,
    method: crate::march::Method,
    shade: bool,
) -> crate::Result<(Frame, Camera)> {
    render_view_observed(field, view, width, height, method, shade, None)
}

/// [`render_view`] with a progress hook (see [`render_observed`]).
pub fn render_view_observed(
    field: &Field,
    view: crate::sdf::scenes::SceneView,
    width: u32,
    height: u32,
    method: crate::march::Method,
    shade: bool,
    progress: Option<crate::bake::Progress<'_>>,
) -> crate::Result<(Frame, Camera)> {
    let camera = Camera::pinhole(view.eye, view.target, view.up, view.fov_degrees)?;
    let marcher = field.marcher(method)?;
    let shading = shade.then(|| {
        ShadeConfig::headlight(
            camera.right,
            camera.up,
            camera.forward,
            field.scale(),
            field.normal_h(),
        )
    });
    let cfg = RenderConfig {
        width,
        height,
        march: field.march_config(view.eye),
        shading,
        normals: Some(field.normal_h()),
    };
    Ok((render_observed(&marcher, &camera, &cfg, progress), camera))
}
