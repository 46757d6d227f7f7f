//! Grids as OpenEXR images: a tall atlas of z-slices with the grid spec in header attributes.
//!
//! EXR has no 3-D image type, so, as engines do with volume textures, the grid is stored as one
//! scan-line image of width `nx` and height `ny * nz`: slice `k` occupies rows `k*ny .. (k+1)*ny`
//! (top to bottom, row `j` of the slice is image row `k*ny + j`), and pixel `(x, y) = (i, k*ny + j)`
//! is sample `[i, j, k]`. Row-major pixel order is therefore the grid's own x-fastest order. One
//! channel named `sdf`, f32 (lossless) or f16, written uncompressed (ZIP saves little on
//! distance data and costs time; see `../shared/STACK.md`).
//!
//! Header attributes (readable with `exrheader` or OpenEXR's Python bindings):
//!
//! | name | type | content |
//! |---|---|---|
//! | `sdfbakeGridVersion` | int | `1` |
//! | `dims` | v3i | `nx, ny, nz` |
//! | `origin` | v3f | world position of sample `[0, 0, 0]` |
//! | `voxelSize` | float | sample spacing |
//! | `voxelToWorld` | m44f | maps index `(i, j, k)` to world; row-vector convention as OpenEXR's own matrices (`worldToCamera`): the first three rows are `h·I`, the last row is `(origin, 1)`, so the 16 floats are `h,0,0,0, 0,h,0,0, 0,0,h,0, ox,oy,oz,1` |
//! | `signConvention` | string | `negative inside` |
//! | `sourceName` | string | source mesh or field (UTF-8 bytes) |
//! | `signMethod` | string | sign method of the bake |
//! | `bakeParams` | string | JSON array of `[key, value]` pairs |
//!
//! The reader needs `dims`, `origin` and `voxelSize`; it checks `voxelToWorld`, `signConvention`
//! and the version when present, and checks the image size against `dims` and the file length
//! before decoding any pixels.
//!
//! The writer sorts the header's attributes by name. The exr crate keeps custom attributes in a
//! `HashMap` and writes them in its iteration order, which changes from run to run, so the same
//! grid gave different bytes each time; OpenEXR puts no meaning in the order.

use std::io::{Cursor, Seek, SeekFrom, Write};
use std::path::Path;

use ::exr::prelude::traits::*;
use ::exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Compression, Encoding, FlatSamples, Image, Layer,
    LayerAttributes, MetaData, SampleType, Text,
};
use glam::{UVec3, Vec3};

use super::{GridMeta, SIGN_CONVENTION, ValueType, check_no_nan, check_values, spec_from_file};
use crate::error::{Error, Result};
use crate::grid::{DenseGrid, GridSpec};

/// First four bytes of every OpenEXR file.
pub const MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// Name of the one channel.
pub const CHANNEL: &str = "sdf";

const ATTR_VERSION: &str = "sdfbakeGridVersion";
const ATTR_DIMS: &str = "dims";
const ATTR_ORIGIN: &str = "origin";
const ATTR_VOXEL: &str = "voxelSize";
const ATTR_MATRIX: &str = "voxelToWorld";
const ATTR_SIGN: &str = "signConvention";
const ATTR_SOURCE: &str = "sourceName";
const ATTR_METHOD: &str = "signMethod";
const ATTR_PARAMS: &str = "bakeParams";
const VERSION: i32 = 1;

/// Compressed EXR data can expand: zlib (ZIP, PXR24) by at most 1032:1, RLE by 64:1. A file
/// claiming more pixel bytes than this multiple of its length is corrupt, and is refused before
/// the pixel buffer is allocated.
const MAX_EXPANSION: u64 = 1100;

/// The voxel-to-world matrix in OpenEXR's row-vector layout (see the module docs).
#[must_use]
pub fn voxel_to_world(spec: &GridSpec) -> [f32; 16] {
    let h = spec.voxel_size;
    let o = spec.origin;
    [
        h, 0.0, 0.0, 0.0, //
        0.0, h, 0.0, 0.0, //
        0.0, 0.0, h, 0.0, //
        o.x, o.y, o.z, 1.0,
    ]
}

/// Text attribute from UTF-8: OpenEXR strings are byte strings, and UTF-8 is what its own
/// tools assume. (`Text::from(&str)` would panic on non-Latin-1 characters.)
fn text(s: &str) -> AttributeValue {
    AttributeValue::Text(Text::from_bytes_unchecked(s.as_bytes().into()))
}

/// Writes `grid` as an EXR atlas at `path`, the channel stored as `value_type`, atomically.
/// `meta.value_type` is ignored. Refuses NaN values and, for f16, finite values beyond its range.
pub fn write(
    path: impl AsRef<Path>,
    grid: &DenseGrid,
    meta: &GridMeta,
    value_type: ValueType,
) -> Result<()> {
    let path = path.as_ref();
    check_values(path, grid, value_type)?;
    let spec = grid.spec();
    let d = spec.dims;
    let height = d.y as u64 * d.z as u64;
    if height > i32::MAX as u64 / 2 {
        return Err(Error::TooLarge(format!(
            "{}: an atlas of {} rows is beyond what EXR can address",
            path.display(),
            height
        )));
    }
    let samples = match value_type {
        ValueType::F32 => FlatSamples::F32(grid.values().to_vec()),
        ValueType::F16 => FlatSamples::F16(
            grid.values()
                .iter()
                .map(|&v| half::f16::from_f32(v))
                .collect(),
        ),
    };
    let mut attrs = LayerAttributes::default();
    let o = spec.origin;
    let params = serde_json::to_string(&meta.params).expect("strings always serialise");
    for (name, value) in [
        (ATTR_VERSION, AttributeValue::I32(VERSION)),
        (
            ATTR_DIMS,
            AttributeValue::IntVec3((d.x as i32, d.y as i32, d.z as i32)),
        ),
        (ATTR_ORIGIN, AttributeValue::FloatVec3((o.x, o.y, o.z))),
        (ATTR_VOXEL, AttributeValue::F32(spec.voxel_size)),
        (ATTR_MATRIX, AttributeValue::Matrix4x4(voxel_to_world(spec))),
        (ATTR_SIGN, text(SIGN_CONVENTION)),
        (ATTR_SOURCE, text(&meta.source)),
        (ATTR_METHOD, text(&meta.sign_method)),
        (ATTR_PARAMS, text(&params)),
    ] {
        attrs.other.insert(Text::from(name), value);
    }
    let channels = AnyChannels::sort(vec![AnyChannel::new(CHANNEL, samples)].into());
    let layer = Layer::new(
        (d.x as usize, height as usize),
        attrs,
        Encoding::UNCOMPRESSED,
        channels,
    );
    let image = Image::from_layer(layer);
    super::write_atomic(path, |w| {
        let mut cap = HeaderCapture {
            inner: &mut *w,
            pos: 0,
            head: Vec::new(),
        };
        image
            .write()
            .non_parallel()
            .to_buffered(&mut cap)
            .map_err(|e| exr_error(path, e, false))?;
        let head = cap.head;
        // Same attributes, same length, sorted: the offset table and pixels stay valid.
        if let Some(sorted) = sorted_header(&head) {
            let io = |e| Error::io(path, e);
            w.seek(SeekFrom::Start(0)).map_err(io)?;
            w.write_all(&sorted).map_err(io)?;
            w.seek(SeekFrom::End(0)).map_err(io)?;
        }
        Ok(())
    })
}

/// Bytes of the file's start that [`HeaderCapture`] keeps: far more than any header sdfbake
/// writes (the attributes are a few hundred bytes plus the source name).
const HEADER_CAPTURE: u64 = 1 << 20;

/// Passes writes and seeks through, keeping a copy of the bytes written in the first
/// [`HEADER_CAPTURE`] bytes of the file.
struct HeaderCapture<'a, W: Write + Seek> {
    inner: &'a mut W,
    pos: u64,
    head: Vec<u8>,
}

impl<W: Write + Seek> Write for HeaderCapture<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        if self.pos < HEADER_CAPTURE {
            let end = (self.pos + n as u64).min(HEADER_CAPTURE);
            let (start, end) = (self.pos as usize, end as usize);
            if self.head.len() < end {
                self.head.resize(end, 0);
            }
            self.head[start..end].copy_from_slice(&buf[..end - start]);
        }
        self.pos += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<W: Write + Seek> Seek for HeaderCapture<'_, W> {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.inner.seek(to)?;
        Ok(self.pos)
    }
}

/// The magic, version and header of a single-part EXR file starting with `b`, with the
/// attributes sorted by name; `None` when `b` does not hold a whole single-part header (then
/// the file is left as the crate wrote it). Each attribute is `name \0 type \0 size value`,
/// the list ends with an empty name.
fn sorted_header(b: &[u8]) -> Option<Vec<u8>> {
    if b.len() < 8 || b[..4] != MAGIC || b[5] & 0x10 != 0 {
        return None; // not EXR, or multi-part (bit 12 of the version field)
    }
    let cstr =
        |at: usize| -> Option<usize> { Some(at + b.get(at..)?.iter().position(|&c| c == 0)?) };
    let mut attrs: Vec<&[u8]> = Vec::new();
    let mut at = 8;
    loop {
        let name_end = cstr(at)?;
        if name_end == at {
            break;
        }
        let type_end = cstr(name_end + 1)?;
        let size = i32::from_le_bytes(b.get(type_end + 1..type_end + 5)?.try_into().ok()?);
        let end = type_end + 5 + usize::try_from(size).ok()?;
        attrs.push(b.get(at..end)?);
        at = end;
    }
    let name = |a: &&[u8]| a[..a.iter().position(|&c| c == 0).unwrap_or(a.len())].to_vec();
    attrs.sort_by_key(name);
    let mut out = b[..8].to_vec();
    for a in attrs {
        out.extend_from_slice(a);
    }
    out.push(0);
    debug_assert_eq!(out.len(), at + 1);
    Some(out)
}

/// Maps an exr crate error to ours. While reading, an "invalid" error means the bytes are
/// wrong; while writing it means sdfbake built a bad image, which is a bug worth reporting.
fn exr_error(path: &Path, e: ::exr::error::Error, reading: bool) -> Error {
    match e {
        ::exr::error::Error::Io(io) => Error::io(path, io),
        ::exr::error::Error::NotSupported(m) => Error::unsupported(path, format!("EXR: {m}")),
        other if reading => Error::parse(path, format!("EXR file truncated or corrupt: {other}")),
        other => Error::InvalidArgument(format!(
            "{}: the EXR encoder refused the image: {other}",
            path.display()
        )),
    }
}

fn attr<'a>(attrs: &'a LayerAttributes, name: &str) -> Option<&'a AttributeValue> {
    attrs.other.get(&Text::from(name))
}

fn text_attr(path: &Path, attrs: &LayerAttributes, name: &str) -> Result<Option<String>> {
    match attr(attrs, name) {
        None => Ok(None),
        Some(AttributeValue::Text(t)) => String::from_utf8(t.bytes().to_vec())
            .map(Some)
            .map_err(|_| Error::parse(path, format!("attribute {name} is not UTF-8 text"))),
        Some(_) => Err(Error::parse(
            path,
            format!("attribute {name} has the wrong type (expected string)"),
        )),
    }
}

fn missing_attr(path: &Path, name: &str, ty: &str) -> Error {
    Error::parse(
        path,
        format!(
            "not an sdfbake grid atlas: the {ty} header attribute '{name}' is missing or has \
             the wrong type"
        ),
    )
}

/// The spec from the header attributes of the first layer, validated.
fn spec_from_attrs(path: &Path, attrs: &LayerAttributes) -> Result<GridSpec> {
    if let Some(v) = attr(attrs, ATTR_VERSION) {
        match v {
            AttributeValue::I32(VERSION) => {}
            AttributeValue::I32(other) => {
                return Err(Error::unsupported(
                    path,
                    format!("sdfbake EXR grid version {other}; this build reads version {VERSION}"),
                ));
            }
            _ => return Err(missing_attr(path, ATTR_VERSION, "int")),
        }
    }
    let Some(&AttributeValue::IntVec3((nx, ny, nz))) = attr(attrs, ATTR_DIMS) else {
        return Err(missing_attr(path, ATTR_DIMS, "v3i"));
    };
    let Some(&AttributeValue::FloatVec3((ox, oy, oz))) = attr(attrs, ATTR_ORIGIN) else {
        return Err(missing_attr(path, ATTR_ORIGIN, "v3f"));
    };
    let Some(&AttributeValue::F32(h)) = attr(attrs, ATTR_VOXEL) else {
        return Err(missing_attr(path, ATTR_VOXEL, "float"));
    };
    if nx < 0 || ny < 0 || nz < 0 {
        return Err(Error::parse(
            path,
            format!("bad grid header: dims {nx}x{ny}x{nz} are negative"),
        ));
    }
    let spec = spec_from_file(
        path,
        Vec3::new(ox, oy, oz),
        h,
        UVec3::new(nx as u32, ny as u32, nz as u32),
    )?;
    if let Some(m) = attr(attrs, ATTR_MATRIX) {
        let AttributeValue::Matrix4x4(m) = m else {
            return Err(missing_attr(path, ATTR_MATRIX, "m44f"));
        };
        let want = voxel_to_world(&spec);
        if m.iter().zip(&want).any(|(a, b)| a.to_bits() != b.to_bits()) {
            return Err(Error::parse(
                path,
                format!(
                    "attribute {ATTR_MATRIX} {m:?} contradicts origin {} and voxel size {h}",
                    spec.origin
                ),
            ));
        }
    }
    if let Some(s) = text_attr(path, attrs, ATTR_SIGN)?
        && s != SIGN_CONVENTION
    {
        return Err(Error::unsupported(
            path,
            format!("sign convention '{s}'; sdfbake grids are '{SIGN_CONVENTION}'"),
        ));
    }
    Ok(spec)
}

/// Reads an EXR atlas written by [`write()`] (or by anyone following its layout).
///
/// The whole file is read into memory; its header is checked (attributes, image size against
/// `dims`, pixel bytes against the file length) before the pixels are decoded. `meta.value_type`
/// is F16 for a half channel and F32 for a float channel; a `uint` channel is refused.
pub fn read(path: impl AsRef<Path>) -> Result<(DenseGrid, GridMeta)> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if !bytes.starts_with(&MAGIC) {
        return Err(Error::parse(
            path,
            "not an EXR file (the magic bytes 76 2f 31 01 are missing)",
        ));
    }
    let meta = MetaData::read_from_buffered(Cursor::new(&bytes), false)
        .map_err(|e| exr_error(path, e, true))?;
    let Some(header) = meta.headers.first() else {
        return Err(Error::parse(path, "EXR file has no layer"));
    };
    if header.deep {
        return Err(Error::unsupported(path, "deep EXR data"));
    }
    let spec = spec_from_attrs(path, &header.own_attributes)?;
    let d = spec.dims;
    let want = (d.x as usize, d.y as usize * d.z as usize);
    if (header.layer_size.0, header.layer_size.1) != want {
        return Err(Error::parse(
            path,
            format!(
                "image is {}x{} pixels, but an atlas of a {}x{}x{} grid is {}x{}",
                header.layer_size.0, header.layer_size.1, d.x, d.y, d.z, want.0, want.1
            ),
        ));
    }
    let Some(ch) = header.channels.list.iter().find(|c| c.name.eq(CHANNEL)) else {
        return Err(Error::parse(
            path,
            format!("no channel named '{CHANNEL}' in the atlas"),
        ));
    };
    let value_type = match ch.sample_type {
        SampleType::F32 => ValueType::F32,
        SampleType::F16 => ValueType::F16,
        SampleType::U32 => {
            return Err(Error::unsupported(
                path,
                format!("channel '{CHANNEL}' holds integers; expected half or float"),
            ));
        }
    };
    // Every channel is decoded, so all of them count against the file length.
    let pixel_bytes = spec.num_samples() * header.channels.bytes_per_pixel as u64;
    let limit = if header.compression == Compression::Uncompressed {
        bytes.len() as u64
    } else {
        bytes.len() as u64 * MAX_EXPANSION
    };
    if pixel_bytes > limit {
        return Err(Error::parse(
            path,
            format!(
                "truncated or corrupt: the header declares {pixel_bytes} bytes of pixels, more \
                 than a {}-byte file can hold",
                bytes.len()
            ),
        ));
    }
    let source = text_attr(path, &header.own_attributes, ATTR_SOURCE)?.unwrap_or_default();
    let sign_method = text_attr(path, &header.own_attributes, ATTR_METHOD)?.unwrap_or_default();
    let params = match text_attr(path, &header.own_attributes, ATTR_PARAMS)? {
        None => Vec::new(),
        Some(s) => serde_json::from_str::<Vec<(String, String)>>(&s).map_err(|e| {
            Error::parse(
                path,
                format!("attribute {ATTR_PARAMS} is not a JSON list of pairs: {e}"),
            )
        })?,
    };

    let image = ::exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(Cursor::new(&bytes))
        .map_err(|e| exr_error(path, e, true))?;
    drop(bytes);
    let layer = image.layer_data;
    let Some(channel) = layer
        .channel_data
        .list
        .into_iter()
        .find(|c| c.name.eq(CHANNEL))
    else {
        return Err(Error::parse(
            path,
            format!("no channel named '{CHANNEL}' in the atlas"),
        ));
    };
    let values: Vec<f32> = match channel.sample_data {
        FlatSamples::F32(v) => v,
        FlatSamples::F16(v) => v.into_iter().map(half::f16::to_f32).collect(),
        FlatSamples::U32(_) => {
            return Err(Error::unsupported(
                path,
                format!("channel '{CHANNEL}' holds integers; expected half or float"),
            ));
        }
    };
    if values.len() as u64 != spec.num_samples() {
        return Err(Error::parse(
            path,
            format!(
                "decoded {} samples, expected {} (channel subsampling is not supported)",
                values.len(),
                spec.num_samples()
            ),
        ));
    }
    check_no_nan(path, &spec, &values)?;
    let grid = DenseGrid::new(spec, values).expect("length checked");
    Ok((
        grid,
        GridMeta {
            source,
            sign_method,
            params,
            value_type,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_grid_gives_the_same_bytes_every_time() {
        // The exr crate wrote custom attributes in HashMap order: a new order per map, so two
        // writes of one grid differed (and every run of `sdfbake bake -o x.exr`).
        let d = tempfile::tempdir().unwrap();
        let spec = GridSpec::new(Vec3::splat(-1.0), 0.5, UVec3::new(5, 4, 3)).unwrap();
        let vals: Vec<f32> = (0..60).map(|n| n as f32 * 0.25 - 3.0).collect();
        let g = DenseGrid::new(spec, vals).unwrap();
        let meta = GridMeta::new("ball")
            .with_sign_method("analytic")
            .with_param("r", 1);
        let bytes: Vec<Vec<u8>> = (0..6)
            .map(|k| {
                let p = d.path().join(format!("g{k}.exr"));
                write(&p, &g, &meta, ValueType::F32).unwrap();
                std::fs::read(&p).unwrap()
            })
            .collect();
        assert!(bytes.iter().all(|b| *b == bytes[0]));
        // Sorted by name, and still read back.
        let h = sorted_header(&bytes[0]).unwrap();
        assert_eq!(h, bytes[0][..h.len()]);
        let (back, m) = read(d.path().join("g0.exr")).unwrap();
        assert_eq!(back.values(), g.values());
        assert_eq!(m.params, meta.params);
    }
}
