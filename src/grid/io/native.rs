//! The native grid format (`.sdfb`): a versioned little-endian header with the grid spec, sign
//! convention, value type and bake metadata, the values, and a CRC-32 over everything.
//!
//! # Byte layout (format version 1)
//!
//! All integers and floats are little-endian. Offsets are in bytes.
//!
//! | offset | size | type | field |
//! |---|---|---|---|
//! | 0 | 8 | bytes | magic `SDFBGRID` (`53 44 46 42 47 52 49 44`) |
//! | 8 | 4 | u32 | format version, `1` |
//! | 12 | 4 | u32 | layout: `0` dense; `1` sparse bricks (narrow band, payload in [`write_sparse`]) |
//! | 16 | 4 | u32 | value type: `0` f32, `1` f16 (IEEE binary16) |
//! | 20 | 4 | u32 | sign convention: `0` = negative inside, positive outside |
//! | 24 | 12 | 3 × u32 | dims `nx, ny, nz` (each 2 ..= [`MAX_DIM`](crate::grid::MAX_DIM)) |
//! | 36 | 12 | 3 × f32 | origin: world position of sample `[0, 0, 0]` |
//! | 48 | 4 | f32 | voxel size (spacing of samples, all axes) |
//! | 52 | 4 | u32 | `M`, length of the metadata block (at most [`MAX_META_BYTES`]) |
//! | 56 | 8 | u64 | `P`, length of the payload |
//! | 64 | `M` | UTF-8 | metadata: JSON `{"source": .., "sign_method": .., "params": [[k, v], ..]}`, padded with spaces so the payload starts at a multiple of 8 |
//! | 64 + `M` | `P` | values | payload; for the dense layout `nx·ny·nz` values of the value type, x fastest (index `i + nx·(j + ny·k)`), so `P = nx·ny·nz·size` |
//! | 64 + `M` + `P` | 4 | u32 | CRC-32 of bytes `0 .. 64 + M + P` |
//!
//! The file is exactly `68 + M + P` bytes. The checksum is CRC-32 as in zlib, gzip and PNG
//! (IEEE 802.3 polynomial, reflected `0xEDB88320`, initial value and final xor `0xFFFFFFFF`;
//! Python's `zlib.crc32`). It catches truncation, any burst error up to 32 bits and all but
//! 2^-32 of other corruptions; it is not a defence against deliberate tampering.
//!
//! # Evolving the format
//!
//! The layout code says how the payload is organised; dims, origin, voxel size, value type and
//! metadata mean the same for every layout. A sparse brick layout for narrow-band grids is a new
//! layout value (`1`, reserved) with its own payload structure, under the same version. The
//! version changes only when the header itself changes; readers refuse versions they do not
//! know. The committed fixtures in `data/fixtures/` and the test that rewrites them byte for
//! byte guard against accidental changes.
//!
//! # f16
//!
//! With value type f16 each value is rounded to the nearest binary16 (ties to even) on writing,
//! and reading returns exactly those rounded values; see [`ValueType::F16`] for the error.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use glam::{UVec3, Vec3};

use super::{
    GridMeta, MetaJson, ValueType, check_no_nan, check_values, file_len, read_up_to, spec_from_file,
};
use crate::error::{Error, Result};
use crate::grid::sparse::{BRICK, BRICK_SAMPLES, SparseGrid, SparseParts, brick_dims};
use crate::grid::{DenseGrid, GridSpec};

/// First eight bytes of every native grid file.
pub const MAGIC: [u8; 8] = *b"SDFBGRID";

/// The format version this build writes and the only one it reads.
pub const VERSION: u32 = 1;

/// Bytes of the fixed header, before the metadata block.
pub const FIXED_HEADER_BYTES: usize = 64;

/// Largest metadata block a reader accepts (1 MiB): a bigger declared length is corruption, and
/// is refused before anything is allocated.
pub const MAX_META_BYTES: u32 = 1 << 20;

/// Code of the "negative inside" sign convention (the only one sdfbake uses).
const SIGN_NEGATIVE_INSIDE: u32 = 0;

/// How the payload is organised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Every sample, x fastest.
    Dense,
    /// Bricks of a narrow-band grid ([`write_sparse`] documents the payload).
    SparseBricks,
}

impl Layout {
    /// The code stored at offset 12.
    #[must_use]
    pub const fn code(self) -> u32 {
        match self {
            Layout::Dense => 0,
            Layout::SparseBricks => 1,
        }
    }
}

/// The header of a native file, as read by [`read_header`]: everything but the payload.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Format version (always [`VERSION`] for a header this build accepts).
    pub version: u32,
    /// Payload layout.
    pub layout: Layout,
    /// Where the samples are.
    pub spec: GridSpec,
    /// Source, sign method, parameters and value type.
    pub meta: GridMeta,
    /// Length of the payload in bytes.
    pub payload_len: u64,
}

fn value_type_code(v: ValueType) -> u32 {
    match v {
        ValueType::F32 => 0,
        ValueType::F16 => 1,
    }
}

/// Bytes written between two starts of writeback ([`crate::files::start_writeback`]).
const WRITEBACK_EVERY: u64 = 8 << 20;

/// A writer that feeds every byte it passes on into a CRC-32, and has the file's pages start
/// on their way to disk every [`WRITEBACK_EVERY`] bytes, so that the atomic write's final sync
/// has little left to wait for.
struct CrcWriter<'a> {
    inner: &'a mut BufWriter<File>,
    crc: crc32fast::Hasher,
    unsynced: u64,
}

impl Write for CrcWriter<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        self.unsynced += n as u64;
        if self.unsynced >= WRITEBACK_EVERY {
            self.inner.flush()?;
            crate::files::start_writeback(self.inner.get_ref());
            self.unsynced = 0;
        }
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The metadata block: compact JSON padded with spaces (valid JSON whitespace) so that
/// `64 + M` is a multiple of 8.
fn meta_block(meta: &GridMeta) -> Vec<u8> {
    let mut m = serde_json::to_vec(&MetaJson::from_meta(meta)).expect("strings always serialise");
    while !m.len().is_multiple_of(8) {
        m.push(b' ');
    }
    m
}

/// Writes a header, a payload produced by `payload` (which must write exactly `payload_len`
/// bytes) and the checksum to `path`, atomically. Every layout writes through this.
fn write_file(
    path: &Path,
    spec: &GridSpec,
    meta: &GridMeta,
    value_type: ValueType,
    layout: Layout,
    payload_len: u64,
    payload: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let meta = meta_block(meta);
    if meta.len() > MAX_META_BYTES as usize {
        return Err(Error::InvalidArgument(format!(
            "{}: metadata is {} bytes, more than the {MAX_META_BYTES} a native file may hold",
            path.display(),
            meta.len()
        )));
    }
    let mut head = Vec::with_capacity(FIXED_HEADER_BYTES);
    head.extend_from_slice(&MAGIC);
    head.extend_from_slice(&VERSION.to_le_bytes());
    head.extend_from_slice(&layout.code().to_le_bytes());
    head.extend_from_slice(&value_type_code(value_type).to_le_bytes());
    head.extend_from_slice(&SIGN_NEGATIVE_INSIDE.to_le_bytes());
    for d in spec.dims.to_array() {
        head.extend_from_slice(&d.to_le_bytes());
    }
    for o in spec.origin.to_array() {
        head.extend_from_slice(&o.to_le_bytes());
    }
    head.extend_from_slice(&spec.voxel_size.to_le_bytes());
    head.extend_from_slice(&(meta.len() as u32).to_le_bytes());
    head.extend_from_slice(&payload_len.to_le_bytes());
    debug_assert_eq!(head.len(), FIXED_HEADER_BYTES);

    super::write_atomic(path, |w| {
        let io = |e| Error::io(path, e);
        let mut cw = CrcWriter {
            inner: w,
            crc: crc32fast::Hasher::new(),
            unsynced: 0,
        };
        cw.write_all(&head).map_err(io)?;
        cw.write_all(&meta).map_err(io)?;
        let mut counted = CountingWriter {
            inner: &mut cw,
            count: 0,
        };
        payload(&mut counted).map_err(io)?;
        if counted.count != payload_len {
            // A bug in a layout writer, caught before a file with a lying header exists.
            return Err(Error::InvalidArgument(format!(
                "{}: payload writer produced {} bytes, header declares {payload_len}",
                path.display(),
                counted.count
            )));
        }
        let crc = cw.crc.finalize();
        w.write_all(&crc.to_le_bytes()).map_err(io)
    })
}

struct CountingWriter<'a, W: Write + ?Sized> {
    inner: &'a mut W,
    count: u64,
}

impl<W: Write + ?Sized> Write for CountingWriter<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.count += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes `grid` as a dense native file at `path`, values stored as `value_type`, atomically.
/// `meta.value_type` is ignored. Refuses NaN values and, for f16, finite values beyond its range.
pub fn write(
    path: impl AsRef<Path>,
    grid: &DenseGrid,
    meta: &GridMeta,
    value_type: ValueType,
) -> Result<()> {
    let path = path.as_ref();
    check_values(path, grid, value_type)?;
    let values = grid.values();
    let payload_len = values.len() as u64 * value_type.size_bytes() as u64;
    write_file(
        path,
        grid.spec(),
        meta,
        value_type,
        Layout::Dense,
        payload_len,
        |w| write_values_le(w, values, value_type),
    )
}

/// Writes values little-endian in the given type, in chunks (no copy of the whole grid).
pub(crate) fn write_values_le(
    w: &mut dyn Write,
    values: &[f32],
    value_type: ValueType,
) -> std::io::Result<()> {
    #[cfg(target_endian = "little")]
    if value_type == ValueType::F32 {
        // The values' own bytes are the file's: no conversion (a tenth of a second for the
        // 33 M values of armadillo's band at 1024).
        for chunk in values.chunks(1 << 18) {
            // SAFETY: `f32` has no padding and every byte of it is initialised; `u8` has
            // alignment 1, and the slice covers exactly the chunk's memory.
            let bytes = unsafe {
                std::slice::from_raw_parts(chunk.as_ptr().cast::<u8>(), size_of_val(chunk))
            };
            w.write_all(bytes)?;
        }
        return Ok(());
    }
    const CHUNK: usize = 8192;
    let mut buf = Vec::with_capacity(CHUNK * 4);
    for chunk in values.chunks(CHUNK) {
        buf.clear();
        match value_type {
            ValueType::F32 => {
                for v in chunk {
                    buf.extend_from_slice(&v.to_le_bytes());
                }
            }
            ValueType::F16 => {
                for v in chunk {
                    buf.extend_from_slice(&half::f16::from_f32(*v).to_bits().to_le_bytes());
                }
            }
        }
        w.write_all(&buf)?;
    }
    Ok(())
}

/// A reader that feeds every byte it passes on into a CRC-32.
struct CrcReader<R: Read> {
    inner: R,
    crc: crc32fast::Hasher,
}

impl<R: Read> Read for CrcReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }
}

fn u32_at(b: &[u8], off: usize) -> u32 {
    u32::from_le_bytes(b[off..off + 4].try_into().expect("4 bytes"))
}

fn f32_at(b: &[u8], off: usize) -> f32 {
    f32::from_le_bytes(b[off..off + 4].try_into().expect("4 bytes"))
}

/// What the fixed header says, validated against the file length before anything is allocated.
struct Fixed {
    layout: Layout,
    value_type: ValueType,
    spec: GridSpec,
    meta_len: usize,
    payload_len: u64,
}

fn parse_fixed(path: &Path, head: &[u8], got: usize, len: u64) -> Result<Fixed> {
    let have = &head[..got];
    if !MAGIC.starts_with(&have[..got.min(8)]) || got == 0 {
        return Err(Error::parse(
            path,
            "not a native sdfbake grid file (the magic bytes SDFBGRID are missing)",
        ));
    }
    if got < FIXED_HEADER_BYTES {
        return Err(Error::parse(
            path,
            format!(
                "truncated: the file is {len} bytes, shorter than the {FIXED_HEADER_BYTES}-byte header"
            ),
        ));
    }
    let version = u32_at(head, 8);
    if version != VERSION {
        return Err(Error::unsupported(
            path,
            format!("native grid format version {version}; this build reads version {VERSION}"),
        ));
    }
    let layout = match u32_at(head, 12) {
        0 => Layout::Dense,
        1 => Layout::SparseBricks,
        c => {
            return Err(Error::unsupported(
                path,
                format!("unknown grid layout code {c}"),
            ));
        }
    };
    let value_type = match u32_at(head, 16) {
        0 => ValueType::F32,
        1 => ValueType::F16,
        c => {
            return Err(Error::unsupported(
                path,
                format!("unknown value type code {c} (0 is f32, 1 is f16)"),
            ));
        }
    };
    let sign = u32_at(head, 20);
    if sign != SIGN_NEGATIVE_INSIDE {
        return Err(Error::unsupported(
            path,
            format!("unknown sign convention code {sign} (0 is negative inside)"),
        ));
    }
    let dims = UVec3::new(u32_at(head, 24), u32_at(head, 28), u32_at(head, 32));
    let origin = Vec3::new(f32_at(head, 36), f32_at(head, 40), f32_at(head, 44));
    let voxel = f32_at(head, 48);
    let spec = spec_from_file(path, origin, voxel, dims)?;
    let meta_len = u32_at(head, 52);
    if meta_len > MAX_META_BYTES {
        return Err(Error::parse(
            path,
            format!("metadata length {meta_len} exceeds the limit of {MAX_META_BYTES} bytes"),
        ));
    }
    let payload_len = u64::from_le_bytes(head[56..64].try_into().expect("8 bytes"));
    let expected_payload = spec
        .num_samples()
        .checked_mul(value_type.size_bytes() as u64)
        .expect("dims <= 2^16 per axis: at most 2^51 bytes");
    if layout == Layout::SparseBricks {
        // The brick counts are in the payload; here only its smallest possible size is known.
        let b = brick_dims(spec.dims);
        let nb = b.x as u64 * b.y as u64 * b.z as u64;
        let min = SPARSE_HEADER_BYTES as u64 + 4 * nb;
        let max = min + nb * (BRICK_SAMPLES as u64 * value_type.size_bytes() as u64).max(4);
        if payload_len < min || payload_len > max {
            return Err(Error::parse(
                path,
                format!(
                    "payload length {payload_len} is impossible for a sparse {}x{}x{} grid",
                    dims.x, dims.y, dims.z
                ),
            ));
        }
    } else if payload_len != expected_payload {
        return Err(Error::parse(
            path,
            format!(
                "payload length {payload_len} does not match a dense {}x{}x{} {value_type} grid \
                 ({expected_payload} bytes)",
                dims.x, dims.y, dims.z
            ),
        ));
    }
    let total = (FIXED_HEADER_BYTES as u64 + meta_len as u64 + 4)
        .checked_add(payload_len)
        .expect("bounded above");
    if len < total {
        return Err(Error::parse(
            path,
            format!(
                "truncated: the header declares {total} bytes ({}x{}x{} {value_type} values), \
                 the file has {len}",
                dims.x, dims.y, dims.z
            ),
        ));
    }
    if len > total {
        return Err(Error::parse(
            path,
            format!(
                "{} unexpected bytes after the checksum (header declares {total} bytes)",
                len - total
            ),
        ));
    }
    if usize::try_from(payload_len).is_err() {
        return Err(Error::TooLarge(format!(
            "{}: {payload_len} bytes of grid values do not fit in memory on this platform",
            path.display()
        )));
    }
    Ok(Fixed {
        layout,
        value_type,
        spec,
        meta_len: meta_len as usize,
        payload_len,
    })
}

fn parse_meta(path: &Path, bytes: &[u8], value_type: ValueType) -> Result<GridMeta> {
    let json: MetaJson = serde_json::from_slice(bytes)
        .map_err(|e| Error::parse(path, format!("metadata block is not valid JSON: {e}")))?;
    Ok(json.into_meta(value_type))
}

/// Reads only the header (fixed part and metadata) of a native file: cheap, for inspecting big
/// grids. The checksum is **not** verified (that needs the whole file); [`read()`] verifies it.
pub fn read_header(path: impl AsRef<Path>) -> Result<Header> {
    let path = path.as_ref();
    let f = File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file_len(path, &f)?;
    let mut r = BufReader::new(f);
    let mut head = [0u8; FIXED_HEADER_BYTES];
    let got = read_up_to(&mut r, &mut head).map_err(|e| Error::io(path, e))?;
    let fx = parse_fixed(path, &head, got, len)?;
    let mut meta = vec![0u8; fx.meta_len];
    r.read_exact(&mut meta).map_err(|e| Error::io(path, e))?;
    Ok(Header {
        version: VERSION,
        layout: fx.layout,
        spec: fx.spec,
        meta: parse_meta(path, &meta, fx.value_type)?,
        payload_len: fx.payload_len,
    })
}

/// A grid of either layout, as read from a native file: the crate's [`crate::grid::Grid`], under the name
/// this module first gave it.
pub type AnyGrid = crate::grid::Grid;

/// Reads a native grid file of either layout, verifying every header field against the file
/// length before allocating, and the checksum over the whole file before trusting any of it.
pub fn read_any(path: impl AsRef<Path>) -> Result<(AnyGrid, GridMeta)> {
    let path = path.as_ref();
    let io = |e| Error::io(path, e);
    let f = File::open(path).map_err(io)?;
    let len = file_len(path, &f)?;
    let mut r = CrcReader {
        inner: BufReader::with_capacity(1 << 16, f),
        crc: crc32fast::Hasher::new(),
    };
    let mut head = [0u8; FIXED_HEADER_BYTES];
    let got = read_up_to(&mut r, &mut head).map_err(io)?;
    let fx = parse_fixed(path, &head, got, len)?;
    let mut meta = vec![0u8; fx.meta_len];
    r.read_exact(&mut meta).map_err(io)?;
    // The payload length was checked against the file length: reading it whole is bounded by
    // what is on disk.
    let mut payload = vec![0u8; fx.payload_len as usize];
    r.read_exact(&mut payload).map_err(io)?;
    let computed = r.crc.clone().finalize();
    let mut stored = [0u8; 4];
    r.inner.read_exact(&mut stored).map_err(io)?;
    let stored = u32::from_le_bytes(stored);
    if stored != computed {
        return Err(Error::parse(
            path,
            format!(
                "checksum mismatch (stored CRC-32 {stored:08x}, computed {computed:08x}): the file \
                 is corrupted"
            ),
        ));
    }
    let meta = parse_meta(path, &meta, fx.value_type)?;
    let grid = match fx.layout {
        Layout::Dense => {
            let values = decode_values(&payload, fx.value_type);
            check_no_nan(path, &fx.spec, &values)?;
            AnyGrid::Dense(
                DenseGrid::new(fx.spec, values).expect("payload length checked against the spec"),
            )
        }
        Layout::SparseBricks => AnyGrid::Sparse(parse_sparse(path, &fx, &payload)?),
    };
    Ok((grid, meta))
}

/// Reads a native grid file as a dense grid (a sparse file is expanded: exact values in its
/// band, its empty bricks' signed lower bounds elsewhere). See [`read_any`].
pub fn read(path: impl AsRef<Path>) -> Result<(DenseGrid, GridMeta)> {
    let (g, meta) = read_any(path)?;
    Ok((
        match g {
            AnyGrid::Dense(d) => d,
            AnyGrid::Sparse(s) => s.to_dense(),
        },
        meta,
    ))
}

fn decode_values(bytes: &[u8], value_type: ValueType) -> Vec<f32> {
    match value_type {
        ValueType::F32 => bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
            .collect(),
        ValueType::F16 => bytes
            .chunks_exact(2)
            .map(|b| {
                half::f16::from_bits(u16::from_le_bytes(b.try_into().expect("2 bytes"))).to_f32()
            })
            .collect(),
    }
}

/// Bytes of the sparse layout's own header at the start of its payload.
pub const SPARSE_HEADER_BYTES: usize = 32;

/// Writes a narrow-band grid as a native file with the sparse brick layout (code 1):
///
/// | payload offset | size | field |
/// |---|---|---|
/// | 0 | 4 | u32 brick edge in samples (8) |
/// | 4 | 4 | f32 band half-width in voxels |
/// | 8 | 12 | u32 × 3 bricks per axis (`ceil(dims / 8)`) |
/// | 20 | 4 | u32 `D`: dense bricks |
/// | 24 | 4 | u32 `E`: empty bricks (`D + E` = bricks) |
/// | 28 | 4 | u32 reserved, 0 |
/// | 32 | 4 × bricks | u32 brick table, x fastest: a dense brick's slot, or `2^31 + slot` of an empty one |
/// | .. | `D` × 512 × value size | dense bricks' samples, x fastest within each brick |
/// | .. | 4 × `E` | f32 signed lower bound of each empty brick |
pub fn write_sparse(
    path: impl AsRef<Path>,
    grid: &SparseGrid,
    meta: &GridMeta,
    value_type: ValueType,
) -> Result<()> {
    let path = path.as_ref();
    let (table, values, empty) = (grid.brick_table(), grid.brick_values(), grid.empty_bounds());
    if value_type == ValueType::F16
        && let Some(v) = values.iter().find(|v| v.is_finite() && v.abs() > 65504.0)
    {
        return Err(Error::InvalidArgument(format!(
            "{}: value {v} is beyond the f16 range; store it as f32",
            path.display()
        )));
    }
    let nb = table.len() as u64;
    let nd = (values.len() / BRICK_SAMPLES) as u64;
    let ne = empty.len() as u64;
    let payload_len = SPARSE_HEADER_BYTES as u64
        + 4 * nb
        + values.len() as u64 * value_type.size_bytes() as u64
        + 4 * ne;
    let b = grid.brick_dims();
    write_file(
        path,
        grid.spec(),
        meta,
        value_type,
        Layout::SparseBricks,
        payload_len,
        |w| {
            let mut head = Vec::with_capacity(SPARSE_HEADER_BYTES);
            head.extend_from_slice(&BRICK.to_le_bytes());
            head.extend_from_slice(&grid.band().to_le_bytes());
            for d in b.to_array() {
                head.extend_from_slice(&d.to_le_bytes());
            }
            head.extend_from_slice(&(nd as u32).to_le_bytes());
            head.extend_from_slice(&(ne as u32).to_le_bytes());
            head.extend_from_slice(&0u32.to_le_bytes());
            w.write_all(&head)?;
            let mut bytes = Vec::with_capacity(table.len() * 4);
            for t in table {
                bytes.extend_from_slice(&t.to_le_bytes());
            }
            w.write_all(&bytes)?;
            write_values_le(w, values, value_type)?;
            write_values_le(w, empty, ValueType::F32)
        },
    )
}

fn parse_sparse(path: &Path, fx: &Fixed, payload: &[u8]) -> Result<SparseGrid> {
    let bad = |m: String| Error::parse(path, m);
    let brick = u32_at(payload, 0);
    if brick != BRICK {
        return Err(Error::unsupported(
            path,
            format!("brick edge {brick}; this build reads {BRICK}"),
        ));
    }
    let band = f32_at(payload, 4);
    let bd = UVec3::new(u32_at(payload, 8), u32_at(payload, 12), u32_at(payload, 16));
    if bd != brick_dims(fx.spec.dims) {
        return Err(bad(format!(
            "{}x{}x{} bricks do not tile the grid's dims",
            bd.x, bd.y, bd.z
        )));
    }
    let nb = bd.x as u64 * bd.y as u64 * bd.z as u64;
    let (nd, ne) = (u32_at(payload, 20) as u64, u32_at(payload, 24) as u64);
    if nd + ne != nb {
        return Err(bad(format!(
            "{nd} dense and {ne} empty bricks, but the grid has {nb}"
        )));
    }
    let vs = fx.value_type.size_bytes() as u64;
    let want = SPARSE_HEADER_BYTES as u64 + 4 * nb + nd * BRICK_SAMPLES as u64 * vs + 4 * ne;
    if want != payload.len() as u64 {
        return Err(bad(format!(
            "sparse payload is {} bytes, its counts need {want}",
            payload.len()
        )));
    }
    let mut off = SPARSE_HEADER_BYTES;
    let table: Vec<u32> = (0..nb as usize)
        .map(|i| u32_at(payload, off + 4 * i))
        .collect();
    off += 4 * nb as usize;
    let vbytes = nd as usize * BRICK_SAMPLES * vs as usize;
    let values = decode_values(&payload[off..off + vbytes], fx.value_type);
    off += vbytes;
    let empty = decode_values(&payload[off..], ValueType::F32);
    SparseGrid::from_parts(SparseParts {
        spec: fx.spec,
        band,
        table,
        values,
        empty,
    })
    .map_err(|e| bad(format!("inconsistent sparse grid: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_values_are_written_as_their_little_endian_bytes() {
        // Longer than one piece of the direct path, with the special values.
        let mut v: Vec<f32> = (0..(1 << 18) + 5).map(|i| i as f32 * -0.37).collect();
        v[..5].copy_from_slice(&[
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            f32::MIN_POSITIVE,
            1e-45,
        ]);
        let mut out = Vec::new();
        write_values_le(&mut out, &v, ValueType::F32).unwrap();
        let slow: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        assert_eq!(out, slow);
    }

    #[test]
    fn a_file_larger_than_a_writeback_step_has_every_byte_and_its_crc() {
        // Three writeback steps and a bit: the flushes between them must lose nothing.
        let rows = (3 * WRITEBACK_EVERY as usize / 4 + 1000).div_ceil(2000);
        let spec = GridSpec::new(Vec3::ZERO, 0.5, UVec3::new(1000, rows as u32, 2)).unwrap();
        let n = 2000 * rows;
        let values: Vec<f32> = (0..n).map(|i| (i as f32).sin()).collect();
        let grid = DenseGrid::new(spec, values.clone()).unwrap();
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("big.sdfb");
        write(&p, &grid, &GridMeta::default(), ValueType::F32).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let (body, crc) = bytes.split_at(bytes.len() - 4);
        assert_eq!(crc, crc32_bitwise(body).to_le_bytes());
        let (back, _) = read(&p).unwrap();
        assert!(
            back.values()
                .iter()
                .zip(&values)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    }

    /// The CRC-32 of the zlib / PNG family, bit by bit: the slow twin of crc32fast.
    fn crc32_bitwise(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    (c >> 1) ^ 0xEDB8_8320
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn crc32fast_is_the_documented_crc() {
        // The standard check value of CRC-32/ISO-HDLC.
        assert_eq!(crc32_bitwise(b"123456789"), 0xCBF4_3926);
        let data: Vec<u8> = (0..10_000u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
            .collect();
        let mut h = crc32fast::Hasher::new();
        h.update(&data);
        assert_eq!(h.finalize(), crc32_bitwise(&data));
    }

    fn small_grid() -> DenseGrid {
        let spec = GridSpec::new(Vec3::new(-1.0, 0.5, 2.0), 0.25, UVec3::new(3, 4, 2)).unwrap();
        let v = (0..spec.num_samples())
            .map(|n| n as f32 * 0.37 - 2.0)
            .collect();
        DenseGrid::new(spec, v).unwrap()
    }

    #[test]
    fn header_fields_sit_at_the_documented_offsets_and_the_crc_covers_the_rest() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("g.sdfb");
        let g = small_grid();
        let meta = GridMeta::new("src").with_param("a", "b");
        write(&p, &g, &meta, ValueType::F16).unwrap();
        let b = std::fs::read(&p).unwrap();
        assert_eq!(&b[..8], b"SDFBGRID");
        assert_eq!(u32_at(&b, 8), 1);
        assert_eq!(u32_at(&b, 12), 0);
        assert_eq!(u32_at(&b, 16), 1);
        assert_eq!(u32_at(&b, 20), 0);
        assert_eq!([u32_at(&b, 24), u32_at(&b, 28), u32_at(&b, 32)], [3, 4, 2]);
        assert_eq!(f32_at(&b, 36), -1.0);
        assert_eq!(f32_at(&b, 48), 0.25);
        let m = u32_at(&b, 52) as usize;
        assert_eq!((FIXED_HEADER_BYTES + m) % 8, 0);
        let p_len = u64::from_le_bytes(b[56..64].try_into().unwrap()) as usize;
        assert_eq!(p_len, 24 * 2);
        assert_eq!(b.len(), 68 + m + p_len);
        let json: serde_json::Value = serde_json::from_slice(&b[64..64 + m]).unwrap();
        assert_eq!(json["source"], "src");
        assert_eq!(json["params"][0][1], "b");
        let body = &b[..b.len() - 4];
        assert_eq!(
            u32::from_le_bytes(b[b.len() - 4..].try_into().unwrap()),
            crc32_bitwise(body)
        );
        // The payload holds the f16 bits of the values, x fastest.
        let v5 = u16::from_le_bytes(b[64 + m + 10..64 + m + 12].try_into().unwrap());
        assert_eq!(v5, half::f16::from_f32(g.values()[5]).to_bits());
        let h = read_header(&p).unwrap();
        assert_eq!(h.spec, *g.spec());
        assert_eq!(h.meta.value_type, ValueType::F16);
    }

    #[test]
    fn sparse_layout_round_trips_and_its_counts_are_checked() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("s.sdfb");
        let spec = GridSpec::new(Vec3::splat(-1.2), 0.1, UVec3::splat(25)).unwrap();
        let v = (0..spec.num_samples() as usize)
            .map(|n| {
                let c = spec.coords(n);
                spec.position(c.x, c.y, c.z).length() - 0.8
            })
            .collect();
        let dense = DenseGrid::new(spec, v).unwrap();
        let sparse = SparseGrid::from_dense(&dense, 2.0).unwrap();
        write_sparse(&p, &sparse, &GridMeta::new("sphere"), ValueType::F32).unwrap();
        let (back, meta) = read_any(&p).unwrap();
        assert_eq!(meta.source, "sphere");
        let AnyGrid::Sparse(back) = back else {
            panic!("layout lost")
        };
        let (a, b) = (sparse.parts(), back.parts());
        assert_eq!(a.table, b.table);
        assert!(
            a.values
                .iter()
                .zip(&b.values)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
        assert!(
            a.empty
                .iter()
                .zip(&b.empty)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
        // Corrupt the dense-brick count (and fix the CRC so only the count check can catch it).
        let mut bytes = std::fs::read(&p).unwrap();
        let meta_len = u32::from_le_bytes(bytes[52..56].try_into().unwrap()) as usize;
        let at = FIXED_HEADER_BYTES + meta_len + 20;
        bytes[at] = bytes[at].wrapping_add(1);
        let n = bytes.len() - 4;
        let crc = crc32_bitwise(&bytes[..n]);
        bytes[n..].copy_from_slice(&crc.to_le_bytes());
        std::fs::write(&p, &bytes).unwrap();
        let e = read_any(&p).unwrap_err();
        assert!(matches!(e, Error::Parse { .. }), "{e}");
    }
}
