//! Image output: 8-bit PNG views of a [`Frame`] (shaded, normals, depth, step-count heat map) and
//! float EXR with every channel, written atomically (temp file in the same folder, then rename).

use std::io::Write;
use std::path::Path;

use glam::Vec3;

use super::{Aov, Frame};
use crate::error::{Error, Result};
use crate::march::TraceKind;

/// Image file formats, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit RGB PNG of one [`Aov`].
    Png,
    /// OpenEXR with float channels `depth`, `normal.x/y/z`, `steps`, `outcome` and, when shaded,
    /// `R`, `G`, `B` (linear).
    Exr,
}

impl ImageFormat {
    /// The format for `path`'s extension (`.png`, `.exr`, any case).
    pub fn from_path(path: &Path) -> Result<ImageFormat> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(ImageFormat::Png),
            Some("exr") => Ok(ImageFormat::Exr),
            _ => Err(Error::InvalidArgument(format!(
                "{}: unknown image format (use .png or .exr)",
                path.display()
            ))),
        }
    }
}

/// Linear to sRGB-ish 8-bit (gamma 2.2).
fn to_u8(c: f32) -> u8 {
    (c.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0 + 0.5) as u8
}

/// Heat map for step counts: black, purple, red, orange, yellow, near-white at `s = 0, 0.2, 0.45,
/// 0.65, 0.85, 1` (an inferno-like ramp, readable in grey scale too).
#[must_use]
pub fn heat(s: f32) -> Vec3 {
    const STOPS: [(f32, [f32; 3]); 6] = [
        (0.0, [0.0, 0.0, 0.02]),
        (0.2, [0.26, 0.04, 0.41]),
        (0.45, [0.64, 0.17, 0.36]),
        (0.65, [0.92, 0.36, 0.16]),
        (0.85, [0.99, 0.68, 0.08]),
        (1.0, [0.99, 0.99, 0.65]),
    ];
    let s = if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) };
    for w in STOPS.windows(2) {
        let (a, ca) = w[0];
        let (b, cb) = w[1];
        if s <= b {
            let u = (s - a) / (b - a);
            return Vec3::from(ca).lerp(Vec3::from(cb), u);
        }
    }
    Vec3::from(STOPS[5].1)
}

/// The 8-bit RGB pixels of one view of `frame`, row by row from the top.
///
/// - `Shaded`: the shaded colour, gamma 2.2.
/// - `Normal`: `0.5 n + 0.5` per channel, black where nothing was hit.
/// - `Depth`: hit distance, white at the nearest hit to dark grey at the farthest, black for
///   misses and capped rays.
/// - `Steps`: [`heat`] of the step count over the frame's largest; capped rays saturate.
#[must_use]
pub fn to_rgb8(frame: &Frame, aov: Aov) -> Vec<u8> {
    let n = frame.traces.len();
    let mut out = Vec::with_capacity(n * 3);
    let (near, far) = frame
        .traces
        .iter()
        .filter_map(|t| t.hit_t())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
    let span = (far - near).max(f32::MIN_POSITIVE);
    let max_steps = frame.stats.max_steps.max(1) as f32;
    for i in 0..n {
        let tr = &frame.traces[i];
        let rgb = match aov {
            Aov::Shaded => frame
                .shaded
                .get(i)
                .copied()
                .unwrap_or(Vec3::ZERO)
                .to_array()
                .map(to_u8),
            Aov::Normal => match frame.normals.get(i) {
                Some(nv) if tr.is_hit() => (*nv * 0.5 + Vec3::splat(0.5))
                    .to_array()
                    .map(|c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8),
                _ => [0, 0, 0],
            },
            Aov::Depth => match tr.hit_t() {
                Some(t) => {
                    let v = 1.0 - 0.8 * (t - near) / span;
                    [(v * 255.0 + 0.5) as u8; 3]
                }
                None => [0, 0, 0],
            },
            Aov::Steps => {
                let s = if tr.kind == TraceKind::Capped {
                    1.0
                } else {
                    tr.steps as f32 / max_steps
                };
                heat(s).to_array().map(|c| (c * 255.0 + 0.5) as u8)
            }
        };
        out.extend_from_slice(&rgb);
    }
    out
}

/// PNG bytes of `width` x `height` 8-bit RGB pixels.
pub fn encode_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    let err = |e: png::EncodingError| Error::parse(path, format!("PNG encoding failed: {e}"));
    {
        let mut enc = png::Encoder::new(&mut buf, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(err)?;
        w.write_image_data(rgb).map_err(err)?;
        w.finish().map_err(err)?;
    }
    Ok(buf)
}

/// EXR bytes of every channel of `frame` (see [`ImageFormat::Exr`]): `depth` is the hit `t`
/// (`+inf` where nothing was hit), `normal.*` the unit normal (0 on misses), `steps` the step
/// count, `outcome` 1 hit / 0 miss / 2 capped.
pub fn encode_exr(path: &Path, frame: &Frame) -> Result<Vec<u8>> {
    use exr::prelude::*;
    let n = frame.traces.len();
    let depth: Vec<f32> = frame
        .traces
        .iter()
        .map(|t| t.hit_t().unwrap_or(f32::INFINITY))
        .collect();
    let steps: Vec<f32> = frame.traces.iter().map(|t| t.steps as f32).collect();
    let outcome: Vec<f32> = frame
        .traces
        .iter()
        .map(|t| match t.kind {
            TraceKind::Hit => 1.0,
            TraceKind::Miss => 0.0,
            TraceKind::Capped => 2.0,
        })
        .collect();
    let mut channels = vec![
        AnyChannel::new("depth", FlatSamples::F32(depth)),
        AnyChannel::new("steps", FlatSamples::F32(steps)),
        AnyChannel::new("outcome", FlatSamples::F32(outcome)),
    ];
    if frame.normals.len() == n {
        for (a, name) in ["normal.x", "normal.y", "normal.z"].into_iter().enumerate() {
            let v = frame
                .traces
                .iter()
                .zip(&frame.normals)
                .map(|(t, nv)| if t.is_hit() { nv[a] } else { 0.0 })
                .collect();
            channels.push(AnyChannel::new(name, FlatSamples::F32(v)));
        }
    }
    if frame.shaded.len() == n {
        for (a, name) in ["R", "G", "B"].into_iter().enumerate() {
            let v = frame.shaded.iter().map(|c| c[a]).collect();
            channels.push(AnyChannel::new(name, FlatSamples::F32(v)));
        }
    }
    let layer = Layer::new(
        (frame.width as usize, frame.height as usize),
        LayerAttributes::named("sdfbake"),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let mut buf = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut buf)
        .map_err(|e| crate::error::Error::parse(path, format!("EXR encoding failed: {e}")))?;
    Ok(buf.into_inner())
}

/// Writes `frame` to `path` (format by extension; `aov` picks the PNG view, EXR holds all)
/// atomically.
pub fn write_frame(path: &Path, frame: &Frame, aov: Aov) -> Result<()> {
    let bytes = match ImageFormat::from_path(path)? {
        ImageFormat::Png => encode_png(path, frame.width, frame.height, &to_rgb8(frame, aov))?,
        ImageFormat::Exr => encode_exr(path, frame)?,
    };
    crate::grid::io::write_atomic(path, |w| {
        w.write_all(&bytes).map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_ramp_is_monotone_in_brightness() {
        let mut prev = -1.0;
        for i in 0..=100 {
            let c = heat(i as f32 / 100.0);
            let y = 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
            assert!(y >= prev - 1e-6, "luma drops at {i}");
            prev = y;
        }
    }
}
