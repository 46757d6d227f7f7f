//! NumPy `.npy` files: a general reader and writer of float arrays (used for grids and for the
//! point lists of `sdfbake query`), and grids as `(nz, ny, nx)` arrays with a JSON sidecar.
//!
//! # Arrays
//!
//! Written: NPY format version 1.0, little-endian `<f4` (or `<f2`), C order, header padded to a
//! multiple of 64 bytes as NumPy does. Read: versions 1.0, 2.0 and 3.0, dtypes `<f2`, `<f4` and
//! `<f8`, C order only (a Fortran-order array is refused with a clear error, since its bytes
//! would be silently transposed otherwise). The declared shape is checked against the file
//! length before anything is allocated. See the NumPy format spec,
//! `numpy.lib.format` ("A Simple File Format for NumPy Arrays", NEP 1).
//!
//! # Grids
//!
//! A grid is stored with shape `(nz, ny, nx)`, x fastest, so in Python
//! `np.load(f)[k, j, i]` is sample `[i, j, k]`, at world position `origin + voxel_size * (i, j, k)`.
//! NPY has no place for the origin and voxel size, so every grid `FILE.npy` comes with a sidecar
//! `FILE.npy.json`:
//!
//! ```json
//! {"format": "sdfbake-npy-grid", "version": 1, "dims": [nx, ny, nz],
//!  "origin": [x, y, z], "voxel_size": h, "sign_convention": "negative inside",
//!  "value_type": "f32", "layout": "...", "source": "...", "sign_method": "...",
//!  "params": [["key", "value"], ...]}
//! ```
//!
//! Origin and voxel size are written as the exact decimal value of their `f32` (through `f64`),
//! so Python's `json` and `np.float32(...)` recover the same bits. [`read_grid`] needs the sidecar
//! and fails, naming it, when it is absent.

use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::path::{Path, PathBuf};

use glam::{UVec3, Vec3};

use super::{
    GridMeta, SIGN_CONVENTION, ValueType, check_no_nan, check_values, file_len, read_up_to,
    spec_from_file,
};
use crate::error::{Error, Result};
use crate::grid::DenseGrid;

/// First six bytes of every NPY file.
pub const MAGIC: &[u8; 6] = b"\x93NUMPY";

/// Largest header a reader accepts. NumPy itself refuses headers over 10 000 bytes by default.
const MAX_HEADER_BYTES: usize = 1 << 16;

/// Element types the reader accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NpyDtype {
    /// `<f2`, IEEE binary16.
    F16,
    /// `<f4`, IEEE binary32.
    F32,
    /// `<f8`, IEEE binary64.
    F64,
}

impl NpyDtype {
    /// Bytes per element.
    #[must_use]
    pub const fn size_bytes(self) -> usize {
        match self {
            NpyDtype::F16 => 2,
            NpyDtype::F32 => 4,
            NpyDtype::F64 => 8,
        }
    }

    /// The NumPy `descr` string.
    #[must_use]
    pub const fn descr(self) -> &'static str {
        match self {
            NpyDtype::F16 => "<f2",
            NpyDtype::F32 => "<f4",
            NpyDtype::F64 => "<f8",
        }
    }
}

/// A float array read from an NPY file. Values are converted to `f32`: exactly for `<f2` and
/// `<f4`, rounded to nearest for `<f8`.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    /// The shape, outermost axis first (C order: the last axis varies fastest in `values`).
    pub shape: Vec<usize>,
    /// The element type in the file.
    pub dtype: NpyDtype,
    /// All elements, C order.
    pub values: Vec<f32>,
}

fn shape_string(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The complete NPY 1.0 header for an array: magic, version, length, dict, padding to 64.
fn header_bytes(shape: &[usize], value_type: ValueType) -> Vec<u8> {
    let descr = match value_type {
        ValueType::F32 => "<f4",
        ValueType::F16 => "<f2",
    };
    let mut dict = format!(
        "{{'descr': '{descr}', 'fortran_order': False, 'shape': {}, }}",
        shape_string(shape)
    );
    // Magic (6) + version (2) + length (2) + dict + padding + '\n' is a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    let pad = (64 - unpadded % 64) % 64;
    dict.extend(std::iter::repeat_n(' ', pad));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Writes an `f32` array of any shape (C order, `values.len()` must equal the product of
/// `shape`) to `path` atomically, stored as `<f4` or `<f2`.
pub fn write_npy(
    path: impl AsRef<Path>,
    shape: &[usize],
    values: &[f32],
    value_type: ValueType,
) -> Result<()> {
    let path = path.as_ref();
    let n = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .unwrap_or(usize::MAX);
    if n != values.len() {
        return Err(Error::InvalidArgument(format!(
            "{}: {} values do not fill an array of shape {}",
            path.display(),
            values.len(),
            shape_string(shape)
        )));
    }
    let head = header_bytes(shape, value_type);
    super::write_atomic(path, |w| {
        let io = |e| Error::io(path, e);
        w.write_all(&head).map_err(io)?;
        super::native::write_values_le(w, values, value_type).map_err(io)
    })
}

/// Writes a 1-D `<f4` array (e.g. the distances `sdfbake query` returns), atomically.
pub fn write_npy_f32_1d(path: impl AsRef<Path>, values: &[f32]) -> Result<()> {
    write_npy(path, &[values.len()], values, ValueType::F32)
}

/// Reads an NPY float array (`<f2`, `<f4` or `<f8`, C order).
pub fn read_npy(path: impl AsRef<Path>) -> Result<NpyArray> {
    let path = path.as_ref();
    let io = |e| Error::io(path, e);
    let f = File::open(path).map_err(io)?;
    let len = file_len(path, &f)?;
    let mut r = BufReader::with_capacity(1 << 16, f);
    let (header, header_len) = read_header(path, &mut r, len)?;
    let data_len = len - header_len as u64;
    let size = header.dtype.size_bytes();
    let n = header
        .shape
        .iter()
        .try_fold(1u64, |a, &d| a.checked_mul(d as u64))
        .and_then(|n| n.checked_mul(size as u64).map(|b| (n, b)));
    let Some((n, bytes)) = n else {
        return Err(Error::parse(
            path,
            format!("shape {} overflows", shape_string(&header.shape)),
        ));
    };
    if bytes != data_len {
        return Err(Error::parse(
            path,
            format!(
                "{}: shape {} of {} needs {bytes} data bytes, the file has {data_len} after its \
                 header",
                if bytes > data_len {
                    "truncated"
                } else {
                    "wrong length"
                },
                shape_string(&header.shape),
                header.dtype.descr()
            ),
        ));
    }
    let n = usize::try_from(n).map_err(|_| {
        Error::TooLarge(format!(
            "{}: {n} elements do not fit in memory on this platform",
            path.display()
        ))
    })?;
    let mut values = Vec::with_capacity(n);
    // A multiple of 8, hence of every element size: chunks hold whole elements.
    let mut buf = vec![0u8; 1 << 16];
    let mut left = bytes as usize;
    while left > 0 {
        let take = left.min(buf.len());
        r.read_exact(&mut buf[..take]).map_err(io)?;
        let b = &buf[..take];
        match header.dtype {
            NpyDtype::F16 => values.extend(b.chunks_exact(2).map(|c| {
                half::f16::from_bits(u16::from_le_bytes(c.try_into().expect("2 bytes"))).to_f32()
            })),
            NpyDtype::F32 => values.extend(
                b.chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))),
            ),
            NpyDtype::F64 => values.extend(
                b.chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")) as f32),
            ),
        }
        left -= take;
    }
    Ok(NpyArray {
        shape: header.shape,
        dtype: header.dtype,
        values,
    })
}

/// Reads an `(n, 3)` float array of points (`<f4` or `<f8`; `<f8` is rounded to `f32`), e.g.
/// the `--points` input of `sdfbake query`. Refuses other shapes and non-finite coordinates,
/// naming the row.
pub fn read_npy_points(path: impl AsRef<Path>) -> Result<Vec<Vec3>> {
    let path = path.as_ref();
    let a = read_npy(path)?;
    if a.shape.len() != 2 || a.shape[1] != 3 {
        return Err(Error::parse(
            path,
            format!(
                "points must be an array of shape (n, 3); this one has shape {}",
                shape_string(&a.shape)
            ),
        ));
    }
    let pts: Vec<Vec3> = a
        .values
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect();
    if let Some(row) = pts.iter().position(|p| !p.is_finite()) {
        return Err(Error::parse(
            path,
            format!(
                "point {row} is {} (not finite{})",
                pts[row],
                if a.dtype == NpyDtype::F64 {
                    ", or beyond the f32 range"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(pts)
}

/// What the NPY header dict says.
struct Header {
    dtype: NpyDtype,
    shape: Vec<usize>,
}

/// Reads and parses the header; returns it with its total length (where the data starts).
fn read_header(path: &Path, r: &mut impl Read, len: u64) -> Result<(Header, usize)> {
    let io = |e| Error::io(path, e);
    let mut pre = [0u8; 8];
    let got = read_up_to(r, &mut pre).map_err(io)?;
    if got < 6 && MAGIC.starts_with(&pre[..got]) && got > 0 {
        return Err(Error::parse(
            path,
            format!("truncated: {len} bytes, too short for an NPY header"),
        ));
    }
    if !pre[..got].starts_with(MAGIC) {
        return Err(Error::parse(
            path,
            "not an NPY file (the magic bytes \\x93NUMPY are missing)",
        ));
    }
    if got < 8 {
        return Err(Error::parse(
            path,
            format!("truncated: {len} bytes, too short for an NPY header"),
        ));
    }
    let (major, minor) = (pre[6], pre[7]);
    let len_bytes = match major {
        1 => 2,
        2 | 3 => 4,
        _ => {
            return Err(Error::unsupported(
                path,
                format!("NPY format version {major}.{minor} (known: 1.0, 2.0, 3.0)"),
            ));
        }
    };
    let mut lb = [0u8; 4];
    if read_up_to(r, &mut lb[..len_bytes]).map_err(io)? < len_bytes {
        return Err(Error::parse(
            path,
            format!("truncated: {len} bytes, too short for an NPY header"),
        ));
    }
    let hlen = if len_bytes == 2 {
        u16::from_le_bytes([lb[0], lb[1]]) as usize
    } else {
        u32::from_le_bytes(lb) as usize
    };
    let start = 8 + len_bytes;
    if hlen > MAX_HEADER_BYTES {
        return Err(Error::parse(
            path,
            format!("header length {hlen} exceeds the limit of {MAX_HEADER_BYTES} bytes"),
        ));
    }
    if (start + hlen) as u64 > len {
        return Err(Error::parse(
            path,
            format!(
                "truncated: the header declares {hlen} bytes, the file has {} after the preamble",
                len.saturating_sub(start as u64)
            ),
        ));
    }
    let mut hb = vec![0u8; hlen];
    r.read_exact(&mut hb).map_err(io)?;
    // Version 1 and 2 headers are latin-1 (in practice ASCII); version 3 is UTF-8.
    let text =
        std::str::from_utf8(&hb).map_err(|_| Error::parse(path, "NPY header is not text"))?;
    let header = parse_dict(text).map_err(|d| Error::parse(path, format!("NPY header: {d}")))?;
    Ok((header, start + hlen))
}

/// A value of the Python literal subset NPY headers use.
#[derive(Debug, PartialEq)]
enum Lit {
    Str(String),
    Bool(bool),
    Tuple(Vec<u64>),
}

/// Parses `{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }` (any key order, single
/// or double quotes, optional trailing commas, surrounding whitespace). Exactly the three keys
/// NumPy writes are accepted, as NumPy itself does.
fn parse_dict(text: &str) -> std::result::Result<Header, String> {
    let mut p = Lexer {
        s: text.as_bytes(),
        i: 0,
    };
    p.ws();
    p.expect(b'{')?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        p.ws();
        if p.eat(b'}') {
            break;
        }
        let key = p.string()?;
        p.ws();
        p.expect(b':')?;
        p.ws();
        let val = p.literal()?;
        match (key.as_str(), val) {
            ("descr", Lit::Str(s)) => descr = Some(s),
            ("fortran_order", Lit::Bool(b)) => fortran = Some(b),
            ("shape", Lit::Tuple(t)) => shape = Some(t),
            (k @ ("descr" | "fortran_order" | "shape"), v) => {
                return Err(format!("key '{k}' has an unexpected value {v:?}"));
            }
            (k, _) => return Err(format!("unexpected key '{k}'")),
        }
        p.ws();
        if !p.eat(b',') {
            p.ws();
            p.expect(b'}')?;
            break;
        }
    }
    p.ws();
    if p.i != p.s.len() {
        return Err("unexpected text after the header dict".into());
    }
    let descr = descr.ok_or("missing 'descr'")?;
    let fortran = fortran.ok_or("missing 'fortran_order'")?;
    let shape = shape.ok_or("missing 'shape'")?;
    if fortran {
        return Err(
            "the array is in Fortran (column-major) order; save it in C order \
                    (np.ascontiguousarray) and try again"
                .into(),
        );
    }
    let dtype = match descr.as_str() {
        "<f2" => NpyDtype::F16,
        "<f4" => NpyDtype::F32,
        "<f8" => NpyDtype::F64,
        d if d.starts_with('>') => {
            return Err(format!(
                "big-endian dtype '{d}' is not supported; use little-endian ('<f4')"
            ));
        }
        d => {
            return Err(format!(
                "dtype '{d}' is not supported; use float32 ('<f4'), float64 ('<f8') or \
                 float16 ('<f2')"
            ));
        }
    };
    let shape = shape
        .into_iter()
        .map(|d| usize::try_from(d).map_err(|_| format!("dimension {d} is too large")))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    Ok(Header { dtype, shape })
}

struct Lexer<'a> {
    s: &'a [u8],
    i: usize,
}

impl Lexer<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> bool {
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }
    fn expect(&mut self, c: u8) -> std::result::Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!(
                "expected '{}' at byte {} of the header dict",
                c as char, self.i
            ))
        }
    }
    fn string(&mut self) -> std::result::Result<String, String> {
        let q = match self.s.get(self.i) {
            Some(&q @ (b'\'' | b'"')) => q,
            _ => return Err(format!("expected a quoted string at byte {}", self.i)),
        };
        self.i += 1;
        let start = self.i;
        while self.i < self.s.len() && self.s[self.i] != q {
            if self.s[self.i] == b'\\' {
                return Err("escapes in header strings are not supported".into());
            }
            self.i += 1;
        }
        if self.i == self.s.len() {
            return Err("unterminated string in the header dict".into());
        }
        let out = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
        self.i += 1;
        Ok(out)
    }
    fn literal(&mut self) -> std::result::Result<Lit, String> {
        if self.s[self.i..].starts_with(b"True") {
            self.i += 4;
            return Ok(Lit::Bool(true));
        }
        if self.s[self.i..].starts_with(b"False") {
            self.i += 5;
            return Ok(Lit::Bool(false));
        }
        if self.eat(b'(') {
            let mut dims = Vec::new();
            loop {
                self.ws();
                if self.eat(b')') {
                    break;
                }
                let start = self.i;
                while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                    self.i += 1;
                }
                let digits = std::str::from_utf8(&self.s[start..self.i]).expect("ascii digits");
                let d: u64 = digits
                    .parse()
                    .map_err(|_| format!("bad shape dimension at byte {start}"))?;
                dims.push(d);
                self.ws();
                if !self.eat(b',') {
                    self.ws();
                    self.expect(b')')?;
                    break;
                }
            }
            return Ok(Lit::Tuple(dims));
        }
        self.string().map(Lit::Str)
    }
}

/// The sidecar of a grid `FILE.npy`: `FILE.npy.json`.
#[must_use]
pub fn sidecar_path(path: impl AsRef<Path>) -> PathBuf {
    let mut s = path.as_ref().as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// What the reader promises about axis order, written into every sidecar for a human reader.
const LAYOUT_NOTE: &str = "array shape (nz, ny, nx), x fastest: arr[k, j, i] is sample [i, j, k] at origin + voxel_size * (i, j, k)";

/// The sidecar's fields. `format`, `version`, `dims`, `origin`, `voxel_size` and
/// `sign_convention` are required; the rest are informational (`value_type` and `layout`
/// describe the array, whose own header is what the reader trusts) or optional metadata, so a
/// sidecar written by hand next to `np.save` output needs only the six required keys.
#[derive(serde::Serialize, serde::Deserialize)]
struct Sidecar {
    format: String,
    version: u32,
    dims: [u32; 3],
    origin: [f64; 3],
    voxel_size: f64,
    sign_convention: String,
    #[serde(default)]
    value_type: String,
    #[serde(default)]
    layout: String,
    #[serde(default)]
    source: String,
    #[serde(default)]
    sign_method: String,
    #[serde(default)]
    params: Vec<(String, String)>,
}

const SIDECAR_FORMAT: &str = "sdfbake-npy-grid";
const SIDECAR_VERSION: u32 = 1;

/// Writes `grid` as `path` (shape `(nz, ny, nx)`, `<f4` or `<f2`) and its sidecar
/// `path.json`, each atomically (the array first, then the sidecar).
pub fn write_grid(
    path: impl AsRef<Path>,
    grid: &DenseGrid,
    meta: &GridMeta,
    value_type: ValueType,
) -> Result<()> {
    let path = path.as_ref();
    check_values(path, grid, value_type)?;
    let s = grid.spec();
    let d = s.dims;
    write_npy(
        path,
        &[d.z as usize, d.y as usize, d.x as usize],
        grid.values(),
        value_type,
    )?;
    let car = Sidecar {
        format: SIDECAR_FORMAT.into(),
        version: SIDECAR_VERSION,
        dims: d.to_array(),
        // Through f64: the shortest decimal of the f64 is the exact f32 value, which every JSON
        // reader parses back to the same f64 and hence the same f32.
        origin: s.origin.to_array().map(f64::from),
        voxel_size: f64::from(s.voxel_size),
        sign_convention: SIGN_CONVENTION.into(),
        value_type: value_type.name().into(),
        layout: LAYOUT_NOTE.into(),
        source: meta.source.clone(),
        sign_method: meta.sign_method.clone(),
        params: meta.params.clone(),
    };
    let car_path = sidecar_path(path);
    let mut text = serde_json::to_string_pretty(&car).expect("plain data serialises");
    text.push('\n');
    super::write_atomic(&car_path, |w| {
        w.write_all(text.as_bytes())
            .map_err(|e| Error::io(&car_path, e))
    })
}

/// Reads a grid `path` written by [`write_grid`] (or by anyone following its layout), with the
/// spec from its sidecar `path.json`. The array must be 3-D with shape `(nz, ny, nx)` matching
/// the sidecar's dims. `meta.value_type` is F16 for `<f2` and F32 otherwise (`<f8` values are
/// rounded to `f32`).
pub fn read_grid(path: impl AsRef<Path>) -> Result<(DenseGrid, GridMeta)> {
    let path = path.as_ref();
    let car_path = sidecar_path(path);
    let text = match std::fs::read_to_string(&car_path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(Error::missing(
                path,
                format!(
                    "the sidecar {} with the grid's dims, origin and voxel size (an .npy file \
                     holds only values)",
                    car_path.display()
                ),
            ));
        }
        Err(e) => return Err(Error::io(&car_path, e)),
    };
    let car: Sidecar = serde_json::from_str(&text)
        .map_err(|e| Error::parse(&car_path, format!("not a grid sidecar: {e}")))?;
    if car.format != SIDECAR_FORMAT {
        return Err(Error::parse(
            &car_path,
            format!("format is '{}', expected '{SIDECAR_FORMAT}'", car.format),
        ));
    }
    if car.version != SIDECAR_VERSION {
        return Err(Error::unsupported(
            &car_path,
            format!(
                "sidecar version {}; this build reads version {SIDECAR_VERSION}",
                car.version
            ),
        ));
    }
    if car.sign_convention != SIGN_CONVENTION {
        return Err(Error::unsupported(
            &car_path,
            format!(
                "sign convention '{}'; sdfbake grids are '{SIGN_CONVENTION}'",
                car.sign_convention
            ),
        ));
    }
    let origin = Vec3::from_array(car.origin.map(|v| v as f32));
    let spec = spec_from_file(
        &car_path,
        origin,
        car.voxel_size as f32,
        UVec3::from_array(car.dims),
    )?;
    // Check the array header against the sidecar before reading the data: a huge declared
    // shape is refused by `read_npy` against the file length, a mismatched one here.
    let a = read_npy(path)?;
    let want = [
        spec.dims.z as usize,
        spec.dims.y as usize,
        spec.dims.x as usize,
    ];
    if a.shape != want {
        return Err(Error::parse(
            path,
            format!(
                "array shape {} does not match the sidecar's dims {}x{}x{} (expected shape {})",
                shape_string(&a.shape),
                spec.dims.x,
                spec.dims.y,
                spec.dims.z,
                shape_string(&want)
            ),
        ));
    }
    check_no_nan(path, &spec, &a.values)?;
    let value_type = if a.dtype == NpyDtype::F16 {
        ValueType::F16
    } else {
        ValueType::F32
    };
    let meta = GridMeta {
        source: car.source,
        sign_method: car.sign_method,
        params: car.params,
        value_type,
    };
    let grid = DenseGrid::new(spec, a.values).expect("shape checked against the spec");
    Ok((grid, meta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_dicts_numpy_writes_parse() {
        let h = parse_dict("{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4, 5), }   \n")
            .unwrap();
        assert_eq!((h.dtype, h.shape), (NpyDtype::F32, vec![3, 4, 5]));
        let h =
            parse_dict("{\"shape\": (7,), \"descr\": \"<f8\", \"fortran_order\": False}").unwrap();
        assert_eq!((h.dtype, h.shape), (NpyDtype::F64, vec![7]));
        let h = parse_dict("{'descr': '<f2', 'fortran_order': False, 'shape': ()}").unwrap();
        assert!(h.shape.is_empty());
    }

    #[test]
    fn bad_header_dicts_are_refused_with_reasons() {
        let e = parse_dict("{'descr': '<f4', 'fortran_order': True, 'shape': (3,), }")
            .err()
            .unwrap();
        assert!(e.contains("Fortran"), "{e}");
        let e = parse_dict("{'descr': '>f4', 'fortran_order': False, 'shape': (3,), }")
            .err()
            .unwrap();
        assert!(e.contains("big-endian"), "{e}");
        let e = parse_dict("{'descr': '<i4', 'fortran_order': False, 'shape': (3,), }")
            .err()
            .unwrap();
        assert!(e.contains("not supported"), "{e}");
        for bad in [
            "",
            "{",
            "{'descr': '<f4'",
            "{'descr': '<f4', 'fortran_order': False}",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (3, -1), }",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (3,), 'x': 1}",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999999,), }",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (3,), } junk",
        ] {
            assert!(parse_dict(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn written_headers_are_aligned_and_terminated_like_numpys() {
        for shape in [&[5usize][..], &[3, 4, 5], &[100_000, 3], &[]] {
            let h = header_bytes(shape, ValueType::F32);
            assert_eq!(h.len() % 64, 0);
            assert_eq!(*h.last().unwrap(), b'\n');
            let hlen = u16::from_le_bytes([h[8], h[9]]) as usize;
            assert_eq!(hlen + 10, h.len());
            let parsed = parse_dict(std::str::from_utf8(&h[10..]).unwrap()).unwrap();
            assert_eq!(parsed.shape, shape);
        }
        // NumPy writes a one-element tuple with a trailing comma.
        let h = header_bytes(&[5], ValueType::F32);
        assert!(String::from_utf8_lossy(&h).contains("'shape': (5,)"));
    }

    #[test]
    fn sidecar_sits_next_to_the_array() {
        assert_eq!(sidecar_path("a/b.npy"), PathBuf::from("a/b.npy.json"));
    }
}
