//! Grid files: the versioned native format, NPY and EXR, one `save` / `load` over all three, and
//! the atomic-write and output-path helpers every writer in the crate uses.
//!
//! | format | extension | values | spec (origin, voxel size) | read back |
//! |---|---|---|---|---|
//! | [`GridFormat::Native`] ([`native`]) | `.sdfb` | f32 or f16, CRC-32 checked | in the header | bit-exact |
//! | [`GridFormat::Npy`] ([`npy`]) | `.npy` | `<f4` or `<f2`, shape `(nz, ny, nx)` | JSON sidecar `FILE.npy.json` | bit-exact |
//! | [`GridFormat::Exr`] ([`exr`]) | `.exr` | one `sdf` channel, f32 or f16, tall atlas of z-slices | header attributes | bit-exact |
//!
//! "Bit-exact" means: a grid saved as f32 loads with exactly the same `f32` bits; a grid saved
//! as f16 loads with exactly the f16-rounded values ([`ValueType::quantize`]), each as an `f32`.
//!
//! [`load`] finds the format from the file's first bytes (its magic number), not from its name,
//! so a renamed file still loads and a mislabelled one gives a clear error.
//!
//! Every writer goes through [`write_atomic`]: the bytes go to a temporary file in the target's
//! directory, are flushed to disk, and only then renamed over the target. A failed or interrupted
//! write never leaves a half-written file behind and never damages a file already at the path.

pub mod exr;
pub mod native;
pub mod npy;
pub mod vdb;

use std::fmt;
use std::fs::File;
use std::io::Read;
use std::path::Path;
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::grid::{DenseGrid, GridSpec};

/// The crate's atomic write and writability check, here too because every grid writer uses them.
pub use crate::files::{check_writable, write_atomic};

/// The sign convention every sdfbake grid file declares: distances are negative inside the
/// surface, positive outside. Written verbatim into the EXR attributes and the NPY sidecar.
pub const SIGN_CONVENTION: &str = "negative inside";

/// The three grid file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GridFormat {
    /// sdfbake's own versioned format ([`native`]): spec, metadata and a checksum in one file.
    Native,
    /// NumPy `.npy` ([`npy`]), shape `(nz, ny, nx)`, with a JSON sidecar holding the spec.
    Npy,
    /// OpenEXR ([`exr`]): a tall atlas of z-slices, spec in header attributes.
    Exr,
}

impl GridFormat {
    /// Every format, in the order the docs list them.
    pub const ALL: [GridFormat; 3] = [GridFormat::Native, GridFormat::Npy, GridFormat::Exr];

    /// The format a file name asks for, by its extension (case-insensitive): `.sdfb` native,
    /// `.npy`, `.exr`. Any other extension is an error naming the path and the known ones.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("sdfb") => Ok(GridFormat::Native),
            Some("npy") => Ok(GridFormat::Npy),
            Some("exr") => Ok(GridFormat::Exr),
            _ => Err(Error::InvalidArgument(format!(
                "{}: cannot tell the grid format from the file name; use the extension .sdfb \
                 (native), .npy or .exr, or name the format explicitly",
                path.display()
            ))),
        }
    }

    /// The format's usual file extension, without the dot.
    #[must_use]
    pub const fn extension(self) -> &'static str {
        match self {
            GridFormat::Native => "sdfb",
            GridFormat::Npy => "npy",
            GridFormat::Exr => "exr",
        }
    }

    /// The name [`FromStr`] accepts: `native`, `npy` or `exr`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            GridFormat::Native => "native",
            GridFormat::Npy => "npy",
            GridFormat::Exr => "exr",
        }
    }
}

impl fmt::Display for GridFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for GridFormat {
    type Err = Error;

    /// `native`, `npy` or `exr` (case-insensitive).
    fn from_str(s: &str) -> Result<Self> {
        GridFormat::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "unknown grid format '{s}'; expected native, npy or exr"
                ))
            })
    }
}

/// How values are stored on disk. Values are always `f32` in memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum ValueType {
    /// IEEE 754 binary32: lossless.
    #[default]
    F32,
    /// IEEE 754 binary16 ([`half::f16`]), rounded to nearest even: half the size.
    ///
    /// Error introduced: f16 keeps 11 significant bits, so a value `v` with
    /// `6.1e-5 <= |v| <= 65504` is stored with a relative error of at most `2^-11`
    /// (about `4.9e-4 * |v|`); smaller values (f16 subnormals) with an absolute error of at most
    /// `2^-25` (about `3e-8`). For distances this means the error grows with the distance from
    /// the surface: near the surface, where sphere tracing and contouring need precision, it is
    /// tiny; a value 10 units away may be off by 0.005. Finite values beyond the f16 range
    /// (`|v| > 65504`) would become infinite, so writers refuse them.
    F16,
}

impl ValueType {
    /// Bytes per value on disk.
    #[must_use]
    pub const fn size_bytes(self) -> usize {
        match self {
            ValueType::F32 => 4,
            ValueType::F16 => 2,
        }
    }

    /// `f32` or `f16`, the name [`FromStr`] accepts.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            ValueType::F32 => "f32",
            ValueType::F16 => "f16",
        }
    }

    /// The value a reader gets back after storing `v` with this type: `v` itself for f32, `v`
    /// rounded to the nearest f16 (ties to even) for f16.
    #[must_use]
    #[inline]
    pub fn quantize(self, v: f32) -> f32 {
        match self {
            ValueType::F32 => v,
            ValueType::F16 => half::f16::from_f32(v).to_f32(),
        }
    }
}

impl fmt::Display for ValueType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ValueType {
    type Err = Error;

    /// `f32` or `f16` (case-insensitive).
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "f32" => Ok(ValueType::F32),
            "f16" => Ok(ValueType::F16),
            _ => Err(Error::InvalidArgument(format!(
                "unknown value type '{s}'; expected f32 or f16"
            ))),
        }
    }
}

/// What a grid file says about where its values came from, carried alongside the grid.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct GridMeta {
    /// Name of the source: usually the mesh file name, or a description of an analytic field.
    pub source: String,
    /// Name of the sign method used by the bake (e.g. `winding-number`); empty when not known.
    pub sign_method: String,
    /// Bake parameters as ordered key/value pairs (e.g. `("res", "128")`). Order is kept.
    pub params: Vec<(String, String)>,
    /// How the values were stored. [`load`] fills it from the file; [`save`] writes with its own
    /// `value_type` argument and ignores this field.
    pub value_type: ValueType,
}

impl GridMeta {
    /// Metadata naming a source, with no sign method and no parameters.
    #[must_use]
    pub fn new(source: impl Into<String>) -> Self {
        GridMeta {
            source: source.into(),
            ..GridMeta::default()
        }
    }

    /// This metadata with a sign method name.
    #[must_use]
    pub fn with_sign_method(mut self, name: impl Into<String>) -> Self {
        self.sign_method = name.into();
        self
    }

    /// This metadata with one more bake parameter appended.
    #[must_use]
    pub fn with_param(mut self, key: impl Into<String>, value: impl ToString) -> Self {
        self.params.push((key.into(), value.to_string()));
        self
    }

    /// The value of the first parameter named `key`.
    #[must_use]
    pub fn param(&self, key: &str) -> Option<&str> {
        self.params
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// The JSON form of the descriptive part of [`GridMeta`], shared by the native header and the
/// NPY sidecar. Parameters are an array of `[key, value]` pairs so their order survives.
#[derive(serde::Serialize, serde::Deserialize)]
struct MetaJson {
    source: String,
    sign_method: String,
    params: Vec<(String, String)>,
}

impl MetaJson {
    fn from_meta(m: &GridMeta) -> Self {
        MetaJson {
            source: m.source.clone(),
            sign_method: m.sign_method.clone(),
            params: m.params.clone(),
        }
    }

    fn into_meta(self, value_type: ValueType) -> GridMeta {
        GridMeta {
            source: self.source,
            sign_method: self.sign_method,
            params: self.params,
            value_type,
        }
    }
}

/// Writes `grid` to `path` in `format`, values stored as `value_type`, atomically. For NPY it
/// also writes the sidecar `path.json` ([`npy::sidecar_path`]).
///
/// Refused before anything is written: NaN values (a grid nobody can use) and, for f16, finite
/// values beyond the f16 range.
pub fn save(
    path: impl AsRef<Path>,
    grid: &DenseGrid,
    meta: &GridMeta,
    format: GridFormat,
    value_type: ValueType,
) -> Result<()> {
    let path = path.as_ref();
    match format {
        GridFormat::Native => native::write(path, grid, meta, value_type),
        GridFormat::Npy => npy::write_grid(path, grid, meta, value_type),
        GridFormat::Exr => exr::write(path, grid, meta, value_type),
    }
}

/// Reads a grid file of any of the three formats, found from its magic bytes, as a dense grid (a
/// native narrow-band file is expanded; see [`load_any`] to keep it sparse). An NPY grid needs
/// its sidecar `path.json`; loading fails with an error naming it when it is absent.
pub fn load(path: impl AsRef<Path>) -> Result<(DenseGrid, GridMeta)> {
    let path = path.as_ref();
    match detect_format(path)? {
        GridFormat::Native => native::read(path),
        GridFormat::Npy => npy::read_grid(path),
        GridFormat::Exr => exr::read(path),
    }
}

/// Reads a grid file of any format, keeping a native narrow-band grid sparse (NPY and EXR
/// always hold dense grids).
pub fn load_any(path: impl AsRef<Path>) -> Result<(native::AnyGrid, GridMeta)> {
    let path = path.as_ref();
    match detect_format(path)? {
        GridFormat::Native => native::read_any(path),
        GridFormat::Npy => npy::read_grid(path).map(|(g, m)| (native::AnyGrid::Dense(g), m)),
        GridFormat::Exr => exr::read(path).map(|(g, m)| (native::AnyGrid::Dense(g), m)),
    }
}

/// Writes a narrow-band grid. Only the native format stores the sparse layout; NPY and EXR hold
/// dense arrays, so asking for them is an error that says so (expand with
/// [`crate::grid::sparse::SparseGrid::to_dense`] and [`save`] if a dense file is wanted).
pub fn save_sparse(
    path: impl AsRef<Path>,
    grid: &crate::grid::sparse::SparseGrid,
    meta: &GridMeta,
    format: GridFormat,
    value_type: ValueType,
) -> Result<()> {
    let path = path.as_ref();
    match format {
        GridFormat::Native => native::write_sparse(path, grid, meta, value_type),
        other => Err(Error::InvalidArgument(format!(
            "{}: narrow-band grids are stored in the native format (.sdfb) only, not {}; drop --band for a dense {} file",
            path.display(),
            other.name(),
            other.name()
        ))),
    }
}

/// Reads as many bytes as the reader has, up to `buf.len()` (retrying interrupted reads);
/// returns how many. Every reader uses it for headers that may be cut short.
pub(crate) fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// The format of an existing file, from its first bytes: `SDFBGRID` native, `\x93NUMPY` NPY,
/// `76 2f 31 01` EXR.
pub fn detect_format(path: impl AsRef<Path>) -> Result<GridFormat> {
    let path = path.as_ref();
    let mut head = [0u8; 8];
    let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
    let n = read_up_to(&mut f, &mut head).map_err(|e| Error::io(path, e))?;
    let head = &head[..n];
    if head.starts_with(&native::MAGIC) {
        Ok(GridFormat::Native)
    } else if head.starts_with(npy::MAGIC) {
        Ok(GridFormat::Npy)
    } else if head.starts_with(&exr::MAGIC) {
        Ok(GridFormat::Exr)
    } else if head.is_empty() {
        Err(Error::parse(path, "not a grid file: the file is empty"))
    } else if head.len() < 8
        && (native::MAGIC.starts_with(head)
            || npy::MAGIC.starts_with(head)
            || exr::MAGIC.starts_with(head))
    {
        Err(Error::parse(
            path,
            format!(
                "truncated: the file is {} bytes, too short to be a grid file",
                head.len()
            ),
        ))
    } else {
        Err(Error::parse(
            path,
            format!(
                "not a grid file: the first bytes {} are not the magic of a native (SDFBGRID), \
                 NPY or EXR file",
                hex(head)
            ),
        ))
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Checks that every value can be stored as `value_type` and read back as a usable grid: no
/// NaN, and for f16 no finite value beyond the f16 range. Names the first bad sample.
fn check_values(path: &Path, grid: &DenseGrid, value_type: ValueType) -> Result<()> {
    use rayon::prelude::*;
    let spec = grid.spec();
    let f16_max = half::f16::MAX.to_f32();
    let is_bad =
        |v: f32| v.is_nan() || (value_type == ValueType::F16 && v.is_finite() && v.abs() > f16_max);
    // In parallel chunks, each a fold without early exit (vector compares); the sample is
    // found and named only if there is one.
    let any_bad = grid
        .values()
        .par_chunks(1 << 16)
        .any(|c| c.iter().fold(false, |bad, &v| bad | is_bad(v)));
    if !any_bad {
        return Ok(());
    }
    // The first bad sample, named.
    let Some(n) = grid.values().iter().position(|&v| is_bad(v)) else {
        return Ok(());
    };
    let v = grid.values()[n];
    let why = if v.is_nan() {
        "is NaN".to_string()
    } else {
        format!("is {v}, beyond the f16 range (±65504); store as f32")
    };
    let c = spec.coords(n);
    Err(Error::InvalidArgument(format!(
        "{}: cannot write the grid: sample [{}, {}, {}] {why}",
        path.display(),
        c.x,
        c.y,
        c.z
    )))
}

/// Readers call this on decoded values: a NaN sample makes a file unusable, so it is refused with
/// the sample named rather than handed on to kernels.
fn check_no_nan(path: &Path, spec: &GridSpec, values: &[f32]) -> Result<()> {
    match values.iter().position(|v| v.is_nan()) {
        None => Ok(()),
        Some(n) => {
            let c = spec.coords(n);
            Err(Error::parse(
                path,
                format!("sample [{}, {}, {}] is NaN", c.x, c.y, c.z),
            ))
        }
    }
}

/// Validates a spec read from a file, turning the constructor's argument error into a parse
/// error that names the file.
fn spec_from_file(
    path: &Path,
    origin: glam::Vec3,
    voxel_size: f32,
    dims: glam::UVec3,
) -> Result<GridSpec> {
    GridSpec::new(origin, voxel_size, dims).map_err(|e| match e {
        Error::InvalidArgument(msg) => Error::parse(path, format!("bad grid header: {msg}")),
        other => other,
    })
}

/// Length of an open file, as a `u64`.
fn file_len(path: &Path, f: &File) -> Result<u64> {
    Ok(f.metadata().map_err(|e| Error::io(path, e))?.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_names_and_extensions_round_trip() {
        for f in GridFormat::ALL {
            assert_eq!(f.name().parse::<GridFormat>().unwrap(), f);
            assert_eq!(
                GridFormat::from_path(format!("a/b.{}", f.extension())).unwrap(),
                f
            );
            assert_eq!(
                GridFormat::from_path(format!("B.{}", f.extension().to_uppercase())).unwrap(),
                f
            );
        }
        assert!("vdb".parse::<GridFormat>().is_err());
        let e = GridFormat::from_path("grid.vdb").unwrap_err().to_string();
        assert!(e.contains("grid.vdb"), "{e}");
        assert!(GridFormat::from_path("noext").is_err());
        assert_eq!("F16".parse::<ValueType>().unwrap(), ValueType::F16);
        assert!("f64".parse::<ValueType>().is_err());
    }

    #[test]
    fn f16_quantize_matches_half_round_trip_and_bounds_its_error() {
        for &v in &[0.0f32, -0.0, 1.0, 0.1, -3.7, 1e-6, 65504.0, 1234.567] {
            let q = ValueType::F16.quantize(v);
            assert_eq!(q, half::f16::from_f32(v).to_f32());
            // The documented error bound: relative 2^-11 for normals, absolute 2^-25 below.
            let bound = (v.abs() * 2f32.powi(-11)).max(2f32.powi(-25));
            assert!((q - v).abs() <= bound, "{v} -> {q}");
            assert_eq!(ValueType::F32.quantize(v).to_bits(), v.to_bits());
        }
    }

    #[test]
    fn meta_params_keep_order_and_are_found_by_key() {
        let m = GridMeta::new("bunny.obj")
            .with_sign_method("winding-number")
            .with_param("res", 64)
            .with_param("pad", 2.5);
        assert_eq!(m.param("pad"), Some("2.5"));
        assert_eq!(m.param("nope"), None);
        assert_eq!(m.params[0].0, "res");
    }
}
