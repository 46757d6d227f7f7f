//! The viewer page: one self-contained HTML file that sphere-traces a grid in the browser
//! (WebGL2, the grid as a 3D texture with hardware trilinear filtering), slices it with a
//! diverging colour map and paints the error against a reference on the surface.
//!
//! The page is the template `viewer.html` with `viewer.js` and the GLSL of `march.frag` and
//! `slice.frag` pasted in, plus a JSON configuration and the samples in base64. Nothing is
//! fetched: a `file://` page works offline. The marcher in `march.frag` is the CPU grid
//! sphere tracer ([`crate::march::sphere_trace_grid`]) line for line: clip to the sample box,
//! step `d / sqrt 3`, hit below `eps`, miss past the box or `far`, capped after `max_steps`; the
//! shading is [`crate::render::shade`] (headlight, Quilez soft shadows with Aaltonen's
//! refinement, five-sample occlusion). So the initial view and `sdfbake render` of the same
//! input agree pixel for pixel up to the texture unit's filtering precision and f16 rounding.
//!
//! Samples are stored in voxel units (value / voxel size): f16 then has the same relative
//! precision (2^-11) at every grid resolution, and no distance of a grid up to 2^15 samples a
//! side leaves its range. f16 halves the page against f32 and filters natively (`R16F`); f32
//! (`R32F`) needs `OES_texture_float_linear` for linear filtering, and the page falls back to
//! uploading it as `R16F` where that is missing.

use glam::{UVec3, Vec3};
use rayon::prelude::*;
use serde_json::json;

use crate::error::{Error, Result};
use crate::grid::{DenseGrid, GridSpec};
use crate::sdf::Sdf;
use crate::sdf::scenes::SceneView;

/// Most samples a page embeds (`256^3`): 32 MiB of f16, a 45 MB page. Larger grids are
/// refused ([`check_size`]); browsers handle such a page, but it is slow to open.
pub const MAX_SAMPLES: u64 = 1 << 24;

/// Longest axis a page embeds. WebGL2 promises 3D textures of 256 a side; desktop GPUs and
/// SwiftShader give 2048. The page checks `MAX_3D_TEXTURE_SIZE` and says so when it is smaller.
pub const MAX_AXIS: u32 = 2048;

/// Entries of the slice colour map ([`diverging`]).
pub const LUT_SIZE: usize = 256;

const TEMPLATE: &str = include_str!("viewer.html");
const SCRIPT: &str = include_str!("viewer.js");
const MARCH_FS: &str = include_str!("march.frag");
const SLICE_FS: &str = include_str!("slice.frag");

/// How samples are embedded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// IEEE half floats: half the size, relative error up to 2^-11 (in voxel units, so at most
    /// `2^-11` voxels per voxel of distance).
    F16,
    /// IEEE single floats: the grid's own values.
    F32,
}

impl Precision {
    /// `"f16"` or `"f32"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Precision::F16 => "f16",
            Precision::F32 => "f32",
        }
    }
}

/// Everything a page shows.
pub struct Page<'a> {
    /// The samples (a narrow-band grid is densified first: [`crate::grid::sparse::SparseGrid::to_dense`]).
    pub grid: &'a DenseGrid,
    /// The initial camera (pinhole), `sdfbake render`'s default for the input.
    pub view: SceneView,
    /// Hit threshold of the march, `sdfbake render`'s default for the input.
    pub eps: f32,
    /// Step limit of the march.
    pub max_steps: u32,
    /// Page title (the input's name).
    pub title: String,
    /// What the grid is, in words ("dense grid", "narrow-band grid, densified", ...).
    pub kind: String,
    /// Per-cell error against a reference ([`error_samples`]), in mesh units, and the
    /// reference's name.
    pub error: Option<(&'a [f32], String)>,
    /// How the samples are embedded.
    pub precision: Precision,
}

/// Refuses grids the page does not embed: more than [`MAX_SAMPLES`] samples or an axis
/// longer than [`MAX_AXIS`]. The message says what to do instead.
pub fn check_size(spec: &GridSpec) -> Result<()> {
    let n = spec.num_samples();
    let d = spec.dims;
    if n > MAX_SAMPLES || d.max_element() > MAX_AXIS {
        return Err(Error::TooLarge(format!(
            "the grid has {}x{}x{} = {n} samples; the viewer embeds at most {MAX_SAMPLES} \
             (256^3) with at most {MAX_AXIS} along an axis (bake at a lower --res, e.g. \
             `sdfbake bake MESH --res 256`, or view a mesh with `--res 256` or less)",
            d.x, d.y, d.z
        )));
    }
    Ok(())
}

/// `|grid - reference|` at the centre of every cell within `band_voxels` voxels of the surface
/// (by the grid's value there), 0 elsewhere: what the error view paints on the surface. One
/// value per cell, `dims - 1` along each axis, x fastest.
///
/// Cell centres, not samples: a bake is exact at its samples (the error there is rounding), and
/// the trilinear interpolant is farthest from the truth between them, at the centre of a cell
/// for a smooth surface. The page samples this lattice with hardware trilinear filtering at
/// texel centres `i + 0.5` of the grid's index space. The reference is evaluated in batches in
/// parallel ([`Sdf::distance_batch`]).
#[must_use]
pub fn error_samples(grid: &DenseGrid, reference: &dyn Sdf, band_voxels: f32) -> Vec<f32> {
    let spec = *grid.spec();
    let cells = spec.dims.saturating_sub(UVec3::ONE);
    let n = (cells.x * cells.y * cells.z) as usize;
    let limit = band_voxels * spec.voxel_size;
    let cell = |c: usize| {
        let (cx, cy) = (cells.x as usize, cells.y as usize);
        UVec3::new(
            (c % cx) as u32,
            ((c / cx) % cy) as u32,
            (c / (cx * cy)) as u32,
        )
    };
    let centre_value = |c: UVec3| grid.corners(c).iter().sum::<f32>() * 0.125;
    let near: Vec<usize> = (0..n)
        .into_par_iter()
        .filter(|&c| centre_value(cell(c)).abs() <= limit)
        .collect();
    let errs: Vec<f32> = near
        .par_chunks(4096)
        .flat_map_iter(|chunk| {
            let pts: Vec<Vec3> = chunk
                .iter()
                .map(|&c| spec.origin + (cell(c).as_vec3() + 0.5) * spec.voxel_size)
                .collect();
            let mut out = vec![0.0f32; pts.len()];
            reference.distance_batch(&pts, &mut out);
            chunk
                .iter()
                .zip(out)
                .map(|(&c, r)| {
                    let e = (centre_value(cell(c)) - r).abs();
                    if e.is_finite() { e } else { 0.0 }
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let mut all = vec![0.0f32; n];
    for (&c, e) in near.iter().zip(errs) {
        all[c] = e;
    }
    all
}

/// The slice colour map at `t` in `[0, 1]` (`0.5` is the zero set): K. Moreland's cool-warm
/// diverging map ("Diverging Color Maps for Scientific Visualization", 2009), blue inside,
/// light grey at zero, red outside, as 8-bit sRGB. Piecewise linear through his
/// published control points, so it is injective and a colour maps back to one value.
#[must_use]
pub fn diverging(t: f32) -> [u8; 3] {
    // Moreland's table at 0, 1/8, ..., 1.
    const STOPS: [[f32; 3]; 9] = [
        [59.0, 76.0, 192.0],
        [98.0, 130.0, 234.0],
        [141.0, 176.0, 254.0],
        [184.0, 208.0, 249.0],
        [221.0, 221.0, 221.0],
        [245.0, 196.0, 173.0],
        [244.0, 154.0, 123.0],
        [222.0, 96.0, 77.0],
        [180.0, 4.0, 38.0],
    ];
    let t = if t.is_nan() { 0.5 } else { t.clamp(0.0, 1.0) };
    let x = t * 8.0;
    let i = (x.floor() as usize).min(7);
    let u = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| (a[c] + (b[c] - a[c]) * u + 0.5) as u8)
}

/// The colour map as [`LUT_SIZE`] entries, entry `i` at `t = i / (LUT_SIZE - 1)`: what the page
/// uploads, and what a value `v` on a slice of range `r` shows as (entry
/// `round((0.5 + 0.5 v / r) * (LUT_SIZE - 1))`).
#[must_use]
pub fn diverging_lut() -> Vec<[u8; 3]> {
    (0..LUT_SIZE)
        .map(|i| diverging(i as f32 / (LUT_SIZE - 1) as f32))
        .collect()
}

/// The two in-plane axes of a slice across `axis` (0 = x, 1 = y, 2 = z), the first one
/// horizontal on screen, the second vertical (up).
#[must_use]
pub fn slice_axes(axis: usize) -> (usize, usize) {
    match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// Where pixel `(px, py)` (`(0, 0)` top-left, centres at `+0.5`) of a `width` x `height` slice
/// view lands in the grid's index space: the slice across `axis` at fraction `pos` of the sample
/// box, its rectangle fitted into the image and centred. `None` off the rectangle. The page's
/// `slice.frag` computes the same.
#[must_use]
pub fn slice_index(
    axis: usize,
    pos: f32,
    dims: UVec3,
    (width, height): (u32, u32),
    (px, py): (u32, u32),
) -> Option<Vec3> {
    let (ua, va) = slice_axes(axis);
    let ext = (dims - UVec3::ONE).as_vec3();
    let (du, dv) = (ext[ua].max(1e-6), ext[va].max(1e-6));
    let (w, h) = (width as f32, height as f32);
    let scale = (w / du).min(h / dv);
    let fx = px as f32 + 0.5;
    let fy = h - (py as f32 + 0.5);
    let u = (fx - 0.5 * w) / scale + 0.5 * du;
    let v = (fy - 0.5 * h) / scale + 0.5 * dv;
    if !(0.0..=ext[ua]).contains(&u) || !(0.0..=ext[va]).contains(&v) {
        return None;
    }
    let mut x = Vec3::ZERO;
    x[ua] = u;
    x[va] = v;
    x[axis] = pos.clamp(0.0, 1.0) * ext[axis];
    Some(x)
}

/// Little-endian base64 of `values / scale` in `precision` (non-finite values clamped to the
/// largest finite value of that precision, with their sign).
fn encode(values: &[f32], scale: f32, precision: Precision) -> String {
    use base64::Engine as _;
    let mut bytes = Vec::with_capacity(values.len() * 4);
    match precision {
        Precision::F16 => {
            for &v in values {
                let x = (v / scale).clamp(-65504.0, 65504.0);
                let x = if x.is_nan() { 0.0 } else { x };
                bytes.extend_from_slice(&half::f16::from_f32(x).to_le_bytes());
            }
        }
        Precision::F32 => {
            for &v in values {
                let x = (v / scale).clamp(f32::MIN, f32::MAX);
                let x = if x.is_nan() { 0.0 } else { x };
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// JSON made safe to paste inside `<script>`: `<` escaped, so no `</script>` can end it.
fn script_json(v: &serde_json::Value) -> String {
    v.to_string().replace('<', "\\u003c")
}

/// HTML text escaping for the title.
fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The page's configuration object (everything but the samples), as the page reads it.
#[must_use]
pub fn config_json(page: &Page<'_>) -> serde_json::Value {
    let spec = page.grid.spec();
    let v3 = |v: Vec3| json!([v.x, v.y, v.z]);
    let (lo, hi) = page.grid.min_max();
    let bounds = spec.sample_bounds();
    let error_max = page
        .error
        .as_ref()
        .map(|(e, _)| e.iter().copied().fold(0.0f32, f32::max));
    // The error view's default colour scale: the 99th percentile of the non-zero errors, so a
    // few bad cells (a sharp crease) do not leave everything else black.
    let error_p99 = page.error.as_ref().map(|(e, _)| {
        let mut nz: Vec<f32> = e.iter().copied().filter(|&x| x > 0.0).collect();
        nz.sort_by(f32::total_cmp);
        nz.get((nz.len() * 99 / 100).min(nz.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0)
    });
    json!({
        "title": page.title,
        "kind": page.kind,
        "dims": [spec.dims.x, spec.dims.y, spec.dims.z],
        "origin": v3(spec.origin),
        "voxel_size": spec.voxel_size,
        "box_min": v3(bounds.min),
        "box_max": v3(bounds.max),
        "precision": page.precision.name(),
        "value_min": lo,
        "value_max": hi,
        "outside_floor": page.grid.outside_floor(),
        "scale": 0.25 * bounds.diagonal(),
        "normal_h": 0.5 * spec.voxel_size,
        "eps": page.eps,
        "max_steps": page.max_steps,
        "camera": {
            "eye": v3(page.view.eye),
            "target": v3(page.view.target),
            "up": v3(page.view.up),
            "fov_degrees": page.view.fov_degrees,
        },
        "error_reference": page.error.as_ref().map(|(_, r)| r.clone()),
        "error_dims": page.error.as_ref().map(|_| {
            let c = spec.dims.saturating_sub(UVec3::ONE);
            [c.x, c.y, c.z]
        }),
        "error_max": error_max,
        "error_p99": error_p99,
        "lut": diverging_lut(),
        "version": env!("CARGO_PKG_VERSION"),
    })
}

/// The page as HTML text. Fails when the grid is over the size limit ([`check_size`]) or the
/// error samples do not match it.
pub fn html(page: &Page<'_>) -> Result<String> {
    let spec = page.grid.spec();
    check_size(spec)?;
    let cells = spec.dims.saturating_sub(UVec3::ONE);
    if let Some((e, _)) = &page.error
        && e.len() as u64 != u64::from(cells.x) * u64::from(cells.y) * u64::from(cells.z)
    {
        return Err(Error::InvalidArgument(format!(
            "{} error values for a grid of {}x{}x{} cells",
            e.len(),
            cells.x,
            cells.y,
            cells.z
        )));
    }
    let h = spec.voxel_size;
    let grid_b64 = encode(page.grid.values(), h, page.precision);
    let err_b64 = page
        .error
        .as_ref()
        .map(|(e, _)| encode(e, h, Precision::F16))
        .unwrap_or_default();
    // One pass over the template: every `{{NAME}}` is replaced once, and replaced text (base64,
    // JSON, GLSL) is never searched again.
    let mut out = String::with_capacity(TEMPLATE.len() + grid_b64.len() + err_b64.len() + 65536);
    let mut rest = TEMPLATE;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let Some(end) = after.find("}}") else {
            out.push_str(&rest[start..]);
            rest = "";
            break;
        };
        match &after[..end] {
            "TITLE" => out.push_str(&html_escape(&page.title)),
            "CONFIG" => out.push_str(&script_json(&config_json(page))),
            "GRID" => out.push_str(&grid_b64),
            "ERROR" => out.push_str(&err_b64),
            "SCRIPT" => out.push_str(SCRIPT),
            "MARCH_FS" => out.push_str(MARCH_FS),
            "SLICE_FS" => out.push_str(SLICE_FS),
            other => {
                out.push_str("{{");
                out.push_str(other);
                out.push_str("}}");
            }
        }
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Writes the page to `path` atomically.
pub fn write(path: &std::path::Path, page: &Page<'_>) -> Result<()> {
    let text = html(page)?;
    crate::grid::io::write_atomic(path, |w| {
        use std::io::Write as _;
        w.write_all(text.as_bytes()).map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_colour_map_is_injective_and_grey_at_zero() {
        let lut = diverging_lut();
        for (i, a) in lut.iter().enumerate() {
            for b in &lut[i + 1..] {
                assert_ne!(a, b, "entry {i} repeats");
            }
        }
        // 0.5 is halfway between entries 127 and 128: both near Moreland's grey.
        assert_eq!(diverging(0.5), [221, 221, 221]);
        assert!(lut[0][2] > lut[0][0], "blue inside");
        assert!(lut[255][0] > lut[255][2], "red outside");
    }

    #[test]
    fn slice_pixels_cover_the_slice_rectangle_centred() {
        let dims = UVec3::new(11, 21, 5);
        // A z slice of a 10 x 20 (index units) rectangle in a 100 x 100 image: scale 5, so it
        // spans x pixels 25..75 and every row.
        let w = (100, 100);
        assert!(slice_index(2, 0.5, dims, w, (24, 50)).is_none());
        let x = slice_index(2, 0.5, dims, w, (25, 0)).unwrap();
        assert!((x.x - 0.1).abs() < 1e-5 && (x.y - 19.9).abs() < 1e-5, "{x}");
        assert!((x.z - 2.0).abs() < 1e-6);
        let x = slice_index(2, 1.0, dims, w, (74, 99)).unwrap();
        assert!(
            (x.x - 9.9).abs() < 1e-5 && (x.y - 0.1).abs() < 1e-5 && x.z == 4.0,
            "{x}"
        );
        assert!(slice_index(2, 0.5, dims, w, (75, 50)).is_none());
    }

    #[test]
    fn f16_encoding_is_in_voxel_units_and_rounds_to_nearest() {
        use base64::Engine as _;
        let vals = [0.0f32, 0.05, -0.3, 1e30, f32::NEG_INFINITY];
        let b = base64::engine::general_purpose::STANDARD
            .decode(encode(&vals, 0.1, Precision::F16))
            .unwrap();
        let back: Vec<f32> = b
            .chunks(2)
            .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
            .collect();
        assert_eq!(back[0], 0.0);
        assert!((back[1] - 0.5).abs() <= 0.5 * 2f32.powi(-11));
        assert!((back[2] + 3.0).abs() <= 3.0 * 2f32.powi(-11));
        assert_eq!(back[3], 65504.0);
        assert_eq!(back[4], -65504.0);
    }

    #[test]
    fn the_page_refuses_grids_over_the_limit_with_a_hint() {
        let spec = GridSpec::new(Vec3::ZERO, 1.0, UVec3::new(257, 256, 256)).unwrap();
        let e = check_size(&spec).unwrap_err().to_string();
        assert!(e.contains("257x256x256") && e.contains("--res"), "{e}");
        let ok = GridSpec::new(Vec3::ZERO, 1.0, UVec3::splat(256)).unwrap();
        assert!(check_size(&ok).is_ok());
    }

    #[test]
    fn the_template_is_filled_and_the_error_samples_are_exact_on_an_exact_field() {
        struct Ball;
        impl Sdf for Ball {
            fn distance(&self, p: Vec3) -> f32 {
                p.length() - 1.0
            }
        }
        let spec = GridSpec::new(Vec3::splat(-1.5), 0.25, UVec3::splat(13)).unwrap();
        let grid = crate::bake::bake_field(&Ball, &spec, None);
        let err = error_samples(&grid, &Ball, 2.0);
        assert_eq!(err.len(), 12 * 12 * 12);
        // The oracle: the interpolant at a cell centre is the mean of its corners.
        let c = UVec3::new(9, 6, 6);
        let centre = spec.origin + (c.as_vec3() + 0.5) * spec.voxel_size;
        let i = (c.x + 12 * (c.y + 12 * c.z)) as usize;
        assert!((err[i] - (grid.trilinear(centre) - Ball.distance(centre)).abs()).abs() < 1e-6);
        assert!(
            err[i] > 0.0,
            "a sphere is curved: the interpolant is off between samples"
        );
        assert_eq!(err[0], 0.0, "a corner cell is far from the surface");
        let view = crate::render::field::framing_view(spec.sample_bounds());
        let page = Page {
            grid: &grid,
            view,
            eps: 1e-4,
            max_steps: 256,
            title: "a <ball> & co".into(),
            kind: "dense grid".into(),
            error: Some((&err, "scene:ball".into())),
            precision: Precision::F16,
        };
        let text = html(&page).unwrap();
        assert!(!text.contains("{{"), "every placeholder filled");
        assert!(text.contains("a &lt;ball&gt; &amp; co"));
        assert!(!text.contains("<ball>"));
        assert!(text.contains("#version 300 es"));
    }
}
