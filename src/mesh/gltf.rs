//! glTF 2.0 loading (`.gltf` and `.glb`): the scene's node hierarchy flattened into one
//! world-space triangle mesh.
//!
//! The JSON is read with the schema types of the `gltf` crate (`gltf::json`) but never through
//! `gltf::import` or its validation: `import` decodes every texture and fails on odd images, and
//! validation refuses files that are fine for geometry (POSITION accessors without min/max, the
//! allowed `KHR_mesh_quantization`, wrong min/max as in real exporters' output). Only the parts
//! that carry geometry are deserialised (accessors, buffer views, buffers, meshes, nodes,
//! scenes); materials, textures, images and animations are skipped unread, so a file with an
//! unusual material still loads. Everything else is done here and checked here:
//!
//! - the GLB container (header, chunks; unknown chunk types are ignored as the spec asks);
//! - buffers, loaded only when a placed primitive needs them: the GLB `BIN` chunk, base64 data
//!   URIs, and external files relative to the `.gltf` (URIs percent-decoded); nothing remote;
//! - accessors: any component type (normalized or not, so `KHR_mesh_quantization` positions
//!   work), `byteStride` and interleaving, unaligned offsets, sparse substitution, and every
//!   byte range checked against its buffer view and buffer *before* anything is allocated, so a
//!   huge declared count costs nothing unless the data is there;
//! - the scene: the default scene, else the first, else every parentless node; node transforms
//!   (matrix, or T * R * S) composed in `f64` from the JSON text parsed with correct rounding;
//!   a mesh used by several nodes is placed once per node; a node whose world transform has a
//!   negative determinant mirrors its mesh, so its triangles' winding is reversed to keep them
//!   facing out (glTF 2.0 spec, "Meshes": "the determinant of the node's global transform
//!   defines the winding order of that primitive"). Cycles, a node with two parents
//!   and absurd depth are errors, found without recursion;
//! - modes: triangle lists, strips (odd triangles flipped to keep one winding) and fans, indexed
//!   or not; points and lines are skipped and counted in the [`LoadReport`].
//!
//! World positions are computed in `f64` and rounded once to the `f32` of a [`TriMesh`]. The
//! rounding can weld vertices that differ by less than one `f32` step (parts that meet to
//! 1e-15); [`load_gltf_f64`] gives the unrounded positions for checking exactly that.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use ::gltf::json as gj;
use gj::accessor::{ComponentType, GenericComponentType, IndexComponentType, Type};
use gj::mesh::{Mode, Semantic};
use gj::validation::Checked;
use glam::{DMat3, DMat4, DVec3, DVec4};
use serde::Deserialize;

use super::{LoadReport, TriMesh};
use crate::error::{Error, Result};

/// Deepest node nesting accepted (root = depth 1). Real files stay below ~20; a deeper chain is
/// refused as malformed rather than walked.
pub const MAX_NODE_DEPTH: usize = 1024;

/// Most elements that the accessors without a `bufferView` that one file decodes may declare
/// together. Such an accessor is all zeros (plus sparse substitutions), so its size is not
/// backed by any data in the file: a hostile count would otherwise allocate without bound, and
/// one accessor read by many primitives would multiply it (each element costs about 70 bytes
/// through decoding and assembly; a 400-byte file naming a 2^24-element accessor from four
/// primitives took 2.9 GB). The budget is for the whole file, so a tiny file costs at most
/// about 70 MB this way.
pub const MAX_UNBACKED_ELEMENTS: u64 = 1 << 20;

/// Required extensions that are read here.
const SUPPORTED_REQUIRED: &[&str] = &["KHR_mesh_quantization"];

/// Prefixes of extensions that only change materials, textures or lights: a required one does
/// not change the geometry, so it is ignored (with a note) instead of refusing the file.
const GEOMETRY_NEUTRAL_PREFIXES: &[&str] = &[
    "KHR_materials_",
    "KHR_texture_",
    "EXT_texture_",
    "KHR_lights_",
    "MSFT_texture_",
];

const DRACO: &str = "KHR_draco_mesh_compression";
const MESHOPT: &[&str] = &["EXT_meshopt_compression", "KHR_meshopt_compression"];

/// A glTF scene flattened to world space in `f64`, before the rounding to `f32` that a
/// [`TriMesh`] stores. Same vertex and triangle order as [`load_gltf`].
#[derive(Clone, Debug)]
pub struct WorldMesh64 {
    /// World-space vertex positions.
    pub positions: Vec<DVec3>,
    /// Triangles as vertex index triples (winding already reversed for mirrored instances).
    pub triangles: Vec<[u32; 3]>,
    /// What was read and skipped.
    pub report: LoadReport,
}

/// Loads a `.gltf` or `.glb` file into one world-space mesh.
pub fn load_gltf(path: &Path) -> Result<(TriMesh, LoadReport)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let scene = Scene::read(path, &bytes)?;
    let (positions, triangles) = scene.assemble(|p| p.as_vec3())?;
    scene.check_not_empty(triangles.len())?;
    let mesh = TriMesh::new(positions, triangles).map_err(|e| e.with_path(path))?;
    Ok((mesh, scene.report))
}

/// Loads a `.gltf` or `.glb` file into world-space `f64` positions (no rounding to `f32`).
///
/// For checking a load against `f64` references and measuring what the `f32` rounding of
/// [`load_gltf`] changes; the baker itself uses [`load_gltf`]. The same checks apply, except
/// that the `f32` range is not checked.
pub fn load_gltf_f64(path: &Path) -> Result<WorldMesh64> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let scene = Scene::read(path, &bytes)?;
    let (positions, triangles) = scene.assemble(|p| p)?;
    scene.check_not_empty(triangles.len())?;
    Ok(WorldMesh64 {
        positions,
        triangles,
        report: scene.report,
    })
}

// ------------------------------------------------------------------------------------- JSON

/// The geometry-carrying subset of a glTF root. Unknown and unneeded members are skipped.
#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct Root {
    asset: Asset,
    #[serde(default)]
    accessors: Vec<gj::Accessor>,
    #[serde(default)]
    buffers: Vec<gj::Buffer>,
    #[serde(default)]
    buffer_views: Vec<gj::buffer::View>,
    #[serde(default)]
    meshes: Vec<gj::Mesh>,
    #[serde(default)]
    nodes: Vec<Node>,
    #[serde(default)]
    scenes: Vec<SceneJson>,
    scene: Option<u32>,
    #[serde(default)]
    extensions_used: Vec<String>,
    #[serde(default)]
    extensions_required: Vec<String>,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct Asset {
    version: String,
    min_version: Option<String>,
}

#[derive(Deserialize)]
struct SceneJson {
    #[serde(default)]
    nodes: Vec<u32>,
}

/// A node with its transform kept as exact `f64` (the schema type of `gltf::json` stores `f32`).
#[derive(Deserialize)]
struct Node {
    #[serde(default)]
    children: Vec<u32>,
    mesh: Option<u32>,
    matrix: Option<Vec<Exact>>,
    translation: Option<Vec<Exact>>,
    rotation: Option<Vec<Exact>>,
    scale: Option<Vec<Exact>>,
    skin: Option<u32>,
    #[serde(default)]
    extensions: serde_json::Map<String, serde_json::Value>,
}

/// A JSON number parsed from its text with Rust's correctly rounded `str::parse::<f64>`.
/// serde_json's default float parser can be one unit in the last place off for 17-digit
/// numbers, and transforms are composed in `f64` to agree bit for bit with other `f64` loaders.
/// (Needs serde_json's `raw_value` feature, which `gltf-json` enables.)
struct Exact(f64);

impl<'de> Deserialize<'de> for Exact {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let raw: Box<serde_json::value::RawValue> = Deserialize::deserialize(d)?;
        let text = raw.get().trim();
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Exact(v)),
            _ => Err(serde::de::Error::custom(format!(
                "expected a finite number, found {text}"
            ))),
        }
    }
}

// -------------------------------------------------------------------------------- container

/// The JSON text and the optional BIN chunk of a file.
struct Container<'a> {
    json: &'a [u8],
    bin: Option<&'a [u8]>,
    glb: bool,
    notes: Vec<String>,
}

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

fn le_u32(b: &[u8], at: usize) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// Splits a file into JSON and BIN (GLB, chosen by its magic) or takes it as JSON text. A
/// `.glb` name requires the magic.
fn split_container<'a>(path: &Path, bytes: &'a [u8]) -> Result<Container<'a>> {
    let named_glb = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if !bytes.starts_with(GLB_MAGIC) {
        if named_glb {
            let head: Vec<String> = bytes.iter().take(4).map(|b| format!("{b:02x}")).collect();
            return Err(Error::parse(
                path,
                format!(
                    "not a GLB file: it starts with bytes [{}], not the magic 'glTF'",
                    head.join(" ")
                ),
            ));
        }
        // A UTF-8 byte order mark is not allowed by the spec but common; JSON parsers refuse it.
        let json = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        return Ok(Container {
            json,
            bin: None,
            glb: false,
            notes: Vec::new(),
        });
    }
    let truncated = |what: &str| {
        Error::parse(
            path,
            format!("truncated GLB: {what} (the file has {} bytes)", bytes.len()),
        )
    };
    let (Some(version), Some(length)) = (le_u32(bytes, 4), le_u32(bytes, 8)) else {
        return Err(truncated("the 12-byte header is incomplete"));
    };
    if version != 2 {
        return Err(Error::unsupported(
            path,
            format!("GLB container version {version} (sdfbake reads glTF 2.0, GLB version 2)"),
        ));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(truncated(&format!("the header declares {length} bytes")));
    }
    if length < 20 {
        return Err(Error::parse(
            path,
            format!("GLB header declares {length} bytes, too short for a JSON chunk"),
        ));
    }
    let mut notes = Vec::new();
    if length < bytes.len() {
        notes.push(format!(
            "ignored {} bytes after the {length} bytes the GLB header declares",
            bytes.len() - length
        ));
    }
    let body = &bytes[..length];
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    let mut chunk = 0usize;
    while at < length {
        let (Some(clen), Some(ctype)) = (le_u32(body, at), le_u32(body, at + 4)) else {
            return Err(truncated(&format!(
                "chunk {chunk} header at byte {at} is incomplete"
            )));
        };
        let start = at + 8;
        let end = start
            .checked_add(clen as usize)
            .filter(|&e| e <= length)
            .ok_or_else(|| {
                truncated(&format!(
                    "chunk {chunk} declares {clen} bytes from byte {start}, past the end at {length}"
                ))
            })?;
        let data = &body[start..end];
        match (chunk, ctype) {
            (0, CHUNK_JSON) => json = Some(data),
            (0, other) => {
                return Err(Error::parse(
                    path,
                    format!("the first GLB chunk must be JSON, found type 0x{other:08x}"),
                ));
            }
            (_, CHUNK_BIN) if bin.is_none() => bin = Some(data),
            // Unknown chunk types must be ignored (glTF 2.0 spec, "Binary glTF Layout: Chunks").
            _ => {}
        }
        at = end;
        chunk += 1;
    }
    Ok(Container {
        json: json.unwrap_or_default(),
        bin,
        glb: true,
        notes,
    })
}

// ---------------------------------------------------------------------------------- buffers

/// Decodes `%XX` escapes of a URI (invalid escapes stay as they are).
fn percent_decode_bytes(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push(h * 16 + l);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

/// A percent-decoded URI as a path string (bytes that are not UTF-8 are replaced).
fn percent_decode(s: &str) -> String {
    String::from_utf8_lossy(&percent_decode_bytes(s)).into_owned()
}

fn hex(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// The URI scheme (`data`, `http`, ...) if `uri` has one. One letter before `:` is taken as a
/// Windows drive, not a scheme.
fn uri_scheme(uri: &str) -> Option<&str> {
    let (scheme, _) = uri.split_once(':')?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (scheme.len() > 1
        && first.is_ascii_alphabetic()
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
    .then_some(scheme)
}

/// Loads buffer `bi` (whole `byteLength`), checking that the data is really there.
fn load_buffer<'a>(
    path: &Path,
    root: &Root,
    container: &Container<'a>,
    bi: usize,
) -> Result<Cow<'a, [u8]>> {
    let buf = &root.buffers[bi];
    let declared = buf.byte_length.0;
    let compressed = buf
        .extensions
        .as_ref()
        .and_then(|e| MESHOPT.iter().find(|m| e.others.contains_key(**m)));
    let (data, what): (Cow<'a, [u8]>, String) = match buf.uri.as_deref() {
        None => {
            if let Some(ext) = compressed {
                return Err(Error::unsupported(
                    path,
                    format!(
                        "buffer {bi} is a {ext} fallback without data; sdfbake has no meshopt decoder"
                    ),
                ));
            }
            match (container.glb, bi, container.bin) {
                (true, 0, Some(bin)) => (Cow::Borrowed(bin), "the GLB BIN chunk".into()),
                (true, 0, None) => {
                    return Err(Error::parse(
                        path,
                        "buffer 0 refers to the GLB BIN chunk, but the file has none",
                    ));
                }
                _ => {
                    return Err(Error::parse(
                        path,
                        format!("buffer {bi} has no uri (only buffer 0 of a .glb may omit it)"),
                    ));
                }
            }
        }
        Some(uri) if uri_scheme(uri).is_some_and(|s| s.eq_ignore_ascii_case("data")) => {
            (decode_data_uri(path, bi, uri)?, "its data URI".into())
        }
        Some(uri) if uri_scheme(uri).is_some() => {
            return Err(Error::unsupported(
                path,
                format!("buffer {bi} refers to '{uri}'; sdfbake reads only local files"),
            ));
        }
        Some(uri) => {
            let rel = percent_decode(uri);
            if rel.is_empty() {
                return Err(Error::parse(path, format!("buffer {bi} has an empty uri")));
            }
            let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
            let file: PathBuf = base.join(&rel);
            let d = read_external_buffer(path, bi, uri, &file, declared)?;
            (Cow::Owned(d), format!("'{}'", file.display()))
        }
    };
    if (data.len() as u64) < declared {
        return Err(Error::parse(
            path,
            format!(
                "buffer {bi}: {what} holds {} bytes, but byteLength is {declared}",
                data.len()
            ),
        ));
    }
    Ok(match data {
        Cow::Borrowed(b) => Cow::Borrowed(&b[..declared as usize]),
        Cow::Owned(mut v) => {
            v.truncate(declared as usize);
            Cow::Owned(v)
        }
    })
}

/// Reads the first `declared` bytes of the external buffer file `file` (buffer `bi` of the
/// glTF at `path`, named `uri` there). Only a regular file is read, and never more than
/// `declared` bytes of it: a URI naming a directory, a device (`/dev/zero`) or a FIFO would
/// otherwise fail oddly, block, or be read without end. Errors name the glTF and the buffer.
fn read_external_buffer(
    path: &Path,
    bi: usize,
    uri: &str,
    file: &Path,
    declared: u64,
) -> Result<Vec<u8>> {
    use std::io::Read as _;
    let io_err = |e: std::io::Error| {
        Error::io(
            path,
            std::io::Error::new(
                e.kind(),
                format!("buffer {bi} file '{uri}' ({}): {e}", file.display()),
            ),
        )
    };
    let f = match std::fs::File::open(file) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(Error::missing(
                path,
                format!(
                    "buffer {bi} file '{uri}' not found (looked for {})",
                    file.display()
                ),
            ));
        }
        Err(e) => return Err(io_err(e)),
    };
    let meta = f.metadata().map_err(io_err)?;
    if !meta.is_file() {
        return Err(Error::parse(
            path,
            format!(
                "buffer {bi} file '{uri}' ({}) is not a regular file",
                file.display()
            ),
        ));
    }
    if meta.len() < declared {
        return Err(Error::parse(
            path,
            format!(
                "buffer {bi}: '{}' holds {} bytes, but byteLength is {declared}",
                file.display(),
                meta.len()
            ),
        ));
    }
    let mut data = Vec::new();
    let want = usize::try_from(declared).map_err(|_| {
        Error::TooLarge(format!(
            "{}: buffer {bi} declares {declared} bytes",
            path.display()
        ))
    })?;
    data.try_reserve_exact(want).map_err(|_| {
        Error::TooLarge(format!(
            "{}: buffer {bi} declares {declared} bytes, more than memory allows",
            path.display()
        ))
    })?;
    f.take(declared).read_to_end(&mut data).map_err(io_err)?;
    Ok(data)
}

/// Decodes `data:[<mediatype>][;base64],<data>`.
fn decode_data_uri<'a>(path: &Path, bi: usize, uri: &str) -> Result<Cow<'a, [u8]>> {
    use base64::Engine as _;
    let Some((header, payload)) = uri.split_once(',') else {
        return Err(Error::parse(
            path,
            format!("buffer {bi}: data URI without a ','"),
        ));
    };
    if header.to_ascii_lowercase().ends_with(";base64") {
        // Padding is optional in practice; whitespace is not allowed in data URIs but appears.
        let clean: Vec<u8> = payload
            .bytes()
            .filter(|b| !b.is_ascii_whitespace())
            .collect();
        let engine = base64::engine::GeneralPurpose::new(
            &base64::alphabet::STANDARD,
            base64::engine::GeneralPurposeConfig::new()
                .with_decode_padding_mode(base64::engine::DecodePaddingMode::Indifferent),
        );
        engine
            .decode(&clean)
            .map(Cow::Owned)
            .map_err(|e| Error::parse(path, format!("buffer {bi}: bad base64 data URI: {e}")))
    } else {
        Ok(Cow::Owned(percent_decode_bytes(payload)))
    }
}

// -------------------------------------------------------------------------------- accessors

/// Reads accessors from loaded buffers, every range checked before use.
struct Reader<'r, 'a> {
    path: &'r Path,
    root: &'r Root,
    buffers: &'r [Option<Cow<'a, [u8]>>],
    /// Elements of bufferless accessors decoded so far (see [`MAX_UNBACKED_ELEMENTS`]).
    unbacked: std::cell::Cell<u64>,
}

/// What an accessor is read for: decides the types it may have.
#[derive(Clone, Copy)]
enum Purpose {
    Positions,
    Indices,
}

impl Reader<'_, '_> {
    fn bad(&self, detail: String) -> Error {
        Error::parse(self.path, detail)
    }

    /// The bytes of buffer view `vi` and its stride.
    fn view(&self, vi: usize, who: &str) -> Result<(&[u8], Option<usize>)> {
        let v = self.root.buffer_views.get(vi).ok_or_else(|| {
            self.bad(format!(
                "{who} uses bufferView {vi}, but there are only {}",
                self.root.buffer_views.len()
            ))
        })?;
        let bi = v.buffer.value();
        let Some(Some(buf)) = self.buffers.get(bi) else {
            return Err(self.bad(format!(
                "bufferView {vi} uses buffer {bi}, but there are only {}",
                self.root.buffers.len()
            )));
        };
        let off = v.byte_offset.map_or(0, |o| o.0);
        let len = v.byte_length.0;
        let end = off.checked_add(len).filter(|&e| e <= buf.len() as u64);
        let Some(end) = end else {
            return Err(self.bad(format!(
                "bufferView {vi} covers bytes {off}..{} of buffer {bi}, which has {} bytes",
                off as u128 + len as u128,
                buf.len()
            )));
        };
        Ok((&buf[off as usize..end as usize], v.byte_stride.map(|s| s.0)))
    }

    /// Checks that `count` elements of `elem` bytes, `stride` apart from `offset`, fit in `len`
    /// bytes (before anything is allocated).
    fn check_fits(
        &self,
        who: &str,
        offset: u64,
        stride: u64,
        elem: u64,
        count: u64,
        len: usize,
    ) -> Result<()> {
        if count == 0 {
            return Ok(());
        }
        let need = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(elem));
        match need {
            Some(n) if n <= len as u64 => Ok(()),
            _ => Err(self.bad(format!(
                "{who}: {count} elements of {elem} bytes, {stride} apart from byte {offset}, \
                 need {} bytes, but its bufferView has {len}",
                (count as u128 - 1) * stride as u128 + offset as u128 + elem as u128
            ))),
        }
    }

    /// Reads accessor `ai` as `f64` components (`count * components` values), with sparse
    /// substitution and normalization applied.
    fn read(&self, ai: usize, purpose: Purpose, who: &str) -> Result<Vec<f64>> {
        let a = self.root.accessors.get(ai).ok_or_else(|| {
            self.bad(format!(
                "{who} uses accessor {ai}, but there are only {}",
                self.root.accessors.len()
            ))
        })?;
        let who = format!("accessor {ai} ({who})");
        let Checked::Valid(ty) = a.type_ else {
            return Err(self.bad(format!("{who} has an unknown type")));
        };
        let Checked::Valid(GenericComponentType(ct)) = a.component_type else {
            return Err(self.bad(format!("{who} has an unknown componentType")));
        };
        match purpose {
            Purpose::Positions if ty != Type::Vec3 => {
                return Err(self.bad(format!("{who} is {ty:?}, POSITION must be VEC3")));
            }
            Purpose::Indices
                if ty != Type::Scalar
                    || !matches!(
                        ct,
                        ComponentType::U8 | ComponentType::U16 | ComponentType::U32
                    )
                    || a.normalized =>
            {
                return Err(self.bad(format!(
                    "{who} is {ty:?} of {ct:?}{}; indices must be unsigned integer scalars",
                    if a.normalized { " normalized" } else { "" }
                )));
            }
            _ => {}
        }
        if a.normalized && matches!(ct, ComponentType::F32 | ComponentType::U32) {
            return Err(self.bad(format!(
                "{who} is normalized {ct:?}, which glTF does not allow"
            )));
        }
        let n = ty.multiplicity();
        let size = ct.size();
        let elem = (n * size) as u64;
        let count = a.count.0;
        let mut vals: Vec<f64>;
        match a.buffer_view {
            Some(vi) => {
                let (bytes, stride) = self.view(vi.value(), &who)?;
                let stride = stride.map_or(elem, |s| s as u64);
                if stride < elem {
                    return Err(self.bad(format!(
                        "{who}: byteStride {stride} is smaller than its {elem}-byte element"
                    )));
                }
                let offset = a.byte_offset.map_or(0, |o| o.0);
                self.check_fits(&who, offset, stride, elem, count, bytes.len())?;
                // The check bounds count by the data length, so this allocation is backed.
                vals = Vec::with_capacity(count as usize * n);
                decode(
                    bytes,
                    offset as usize,
                    stride as usize,
                    count as usize,
                    n,
                    ct,
                    &mut vals,
                );
            }
            None => {
                let total = self.unbacked.get().saturating_add(count);
                if total > MAX_UNBACKED_ELEMENTS {
                    return Err(Error::unsupported(
                        self.path,
                        format!(
                            "{who} declares {count} elements without a bufferView; more than \
                             {MAX_UNBACKED_ELEMENTS} elements not backed by data (in all such \
                             accessors the file's primitives read, together: {total}) are refused"
                        ),
                    ));
                }
                self.unbacked.set(total);
                vals = vec![0.0; count as usize * n];
            }
        }
        if let Some(sp) = &a.sparse {
            let sc = sp.count.0;
            if sc > count {
                return Err(self.bad(format!(
                    "{who}: sparse count {sc} exceeds the accessor count {count}"
                )));
            }
            let Checked::Valid(IndexComponentType(ict)) = sp.indices.component_type else {
                return Err(self.bad(format!(
                    "{who}: sparse indices have an unknown componentType"
                )));
            };
            let (ib, _) = self.view(sp.indices.buffer_view.value(), &who)?;
            let ioff = sp.indices.byte_offset.0;
            let isize = ict.size() as u64;
            self.check_fits(
                &format!("{who} sparse indices"),
                ioff,
                isize,
                isize,
                sc,
                ib.len(),
            )?;
            let mut idx = Vec::with_capacity(sc as usize);
            decode(
                ib,
                ioff as usize,
                isize as usize,
                sc as usize,
                1,
                ict,
                &mut idx,
            );
            let (vb, _) = self.view(sp.values.buffer_view.value(), &who)?;
            let voff = sp.values.byte_offset.0;
            self.check_fits(
                &format!("{who} sparse values"),
                voff,
                elem,
                elem,
                sc,
                vb.len(),
            )?;
            let mut sv = Vec::with_capacity(sc as usize * n);
            decode(
                vb,
                voff as usize,
                elem as usize,
                sc as usize,
                n,
                ct,
                &mut sv,
            );
            for (k, &i) in idx.iter().enumerate() {
                if i >= count as f64 {
                    return Err(self.bad(format!(
                        "{who}: sparse index {i} (entry {k}) is not below the count {count}"
                    )));
                }
                let i = i as usize;
                vals[i * n..(i + 1) * n].copy_from_slice(&sv[k * n..(k + 1) * n]);
            }
        }
        if a.normalized {
            // The normalized-integer conversions of the glTF 2.0 spec ("Animations") and of
            // KHR_mesh_quantization, the same as OpenGL's.
            let f: fn(f64) -> f64 = match ct {
                ComponentType::I8 => |c| (c / 127.0).max(-1.0),
                ComponentType::U8 => |c| c / 255.0,
                ComponentType::I16 => |c| (c / 32767.0).max(-1.0),
                _ => |c| c / 65535.0,
            };
            vals.iter_mut().for_each(|v| *v = f(*v));
        }
        Ok(vals)
    }
}

/// Appends `count` elements of `n` components of type `ct`, `stride` bytes apart from `offset`.
/// The caller has checked that every byte is inside `bytes`.
fn decode(
    bytes: &[u8],
    offset: usize,
    stride: usize,
    count: usize,
    n: usize,
    ct: ComponentType,
    out: &mut Vec<f64>,
) {
    fn run<const S: usize>(
        bytes: &[u8],
        offset: usize,
        stride: usize,
        count: usize,
        n: usize,
        out: &mut Vec<f64>,
        conv: fn([u8; S]) -> f64,
    ) {
        for i in 0..count {
            let base = offset + i * stride;
            for c in 0..n {
                let at = base + c * S;
                let mut b = [0u8; S];
                b.copy_from_slice(&bytes[at..at + S]);
                out.push(conv(b));
            }
        }
    }
    match ct {
        ComponentType::I8 => run::<1>(bytes, offset, stride, count, n, out, |b| {
            f64::from(b[0] as i8)
        }),
        ComponentType::U8 => run::<1>(bytes, offset, stride, count, n, out, |b| f64::from(b[0])),
        ComponentType::I16 => run::<2>(bytes, offset, stride, count, n, out, |b| {
            f64::from(i16::from_le_bytes(b))
        }),
        ComponentType::U16 => run::<2>(bytes, offset, stride, count, n, out, |b| {
            f64::from(u16::from_le_bytes(b))
        }),
        ComponentType::U32 => run::<4>(bytes, offset, stride, count, n, out, |b| {
            f64::from(u32::from_le_bytes(b))
        }),
        ComponentType::F32 => run::<4>(bytes, offset, stride, count, n, out, |b| {
            f64::from(f32::from_le_bytes(b))
        }),
    }
}

// ------------------------------------------------------------------------------------ scene

/// A mesh placed by a node.
struct Instance {
    node: usize,
    mesh: usize,
    world: DMat4,
    mirrored: bool,
}

/// One primitive's local geometry, triangles expanded.
struct PrimGeom {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
}

/// A parsed, checked scene: instances and the decoded geometry of every mesh they use.
struct Scene {
    instances: Vec<Instance>,
    /// Per mesh: decoded triangle primitives (`None` for meshes no instance uses).
    meshes: Vec<Option<Vec<PrimGeom>>>,
    report: LoadReport,
    path: PathBuf,
}

/// The local transform of a node, in `f64`: `matrix` (column-major) or `T * R * S`.
fn local_transform(path: &Path, ni: usize, node: &Node) -> Result<DMat4> {
    let get = |v: &Option<Vec<Exact>>, name: &str, len: usize| -> Result<Option<Vec<f64>>> {
        match v {
            None => Ok(None),
            Some(v) if v.len() == len => Ok(Some(v.iter().map(|e| e.0).collect())),
            Some(v) => Err(Error::parse(
                path,
                format!(
                    "node {ni}: '{name}' has {} numbers, expected {len}",
                    v.len()
                ),
            )),
        }
    };
    if let Some(m) = get(&node.matrix, "matrix", 16)? {
        let mut a = [0.0; 16];
        a.copy_from_slice(&m);
        return Ok(DMat4::from_cols_array(&a));
    }
    let t = get(&node.translation, "translation", 3)?.unwrap_or_else(|| vec![0.0; 3]);
    let q = get(&node.rotation, "rotation", 4)?.unwrap_or_else(|| vec![0.0, 0.0, 0.0, 1.0]);
    let s = get(&node.scale, "scale", 3)?.unwrap_or_else(|| vec![1.0; 3]);
    // The rotation matrix of the quaternion (x, y, z, w) as written (glTF requires unit length;
    // it is not renormalised, like other loaders). T * R * S is then exact: the columns of R
    // scaled, with the translation as the last column.
    let (x, y, z, w) = (q[0], q[1], q[2], q[3]);
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + z * w),
            2.0 * (x * z - y * w),
        ],
        [
            2.0 * (x * y - z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + x * w),
        ],
        [
            2.0 * (x * z + y * w),
            2.0 * (y * z - x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    Ok(DMat4::from_cols(
        DVec4::new(r[0][0] * s[0], r[0][1] * s[0], r[0][2] * s[0], 0.0),
        DVec4::new(r[1][0] * s[1], r[1][1] * s[1], r[1][2] * s[1], 0.0),
        DVec4::new(r[2][0] * s[2], r[2][1] * s[2], r[2][2] * s[2], 0.0),
        DVec4::new(t[0], t[1], t[2], 1.0),
    ))
}

/// Checks that the node graph is a forest: children exist, no node has two parents, no cycle.
fn check_forest(path: &Path, nodes: &[Node]) -> Result<Vec<Option<u32>>> {
    let mut parent: Vec<Option<u32>> = vec![None; nodes.len()];
    for (ni, node) in nodes.iter().enumerate() {
        for &c in &node.children {
            let Some(slot) = parent.get_mut(c as usize) else {
                return Err(Error::parse(
                    path,
                    format!(
                        "node {ni} has child {c}, but there are only {} nodes",
                        nodes.len()
                    ),
                ));
            };
            if let Some(p) = *slot {
                return Err(Error::parse(
                    path,
                    format!(
                        "node {c} is a child of both node {p} and node {ni}; glTF node \
                         hierarchies are trees (instance a mesh by naming it in several nodes)"
                    ),
                ));
            }
            *slot = Some(ni as u32);
        }
    }
    // Every node has at most one parent, so a cycle is found by following parents upward.
    // 0 = not seen, 1 = on the current upward path, 2 = known to reach a root.
    let mut state = vec![0u8; nodes.len()];
    let mut chain = Vec::new();
    for start in 0..nodes.len() {
        chain.clear();
        let mut x = start;
        loop {
            match state[x] {
                2 => break,
                1 => {
                    return Err(Error::parse(
                        path,
                        format!("the node graph has a cycle: node {x} is its own ancestor"),
                    ));
                }
                _ => {}
            }
            state[x] = 1;
            chain.push(x);
            match parent[x] {
                Some(p) => x = p as usize,
                None => break,
            }
        }
        for &v in &chain {
            state[v] = 2;
        }
    }
    Ok(parent)
}

/// Everything decoded from one mesh: its triangle primitives and what was skipped.
struct DecodedMesh {
    prims: Vec<PrimGeom>,
    /// Primitives without a surface (points, lines) or without POSITION.
    skipped: usize,
    no_position: usize,
    /// Trailing indices of triangle lists whose length is not a multiple of 3.
    dropped_indices: usize,
}

impl Scene {
    fn read(path: &Path, bytes: &[u8]) -> Result<Scene> {
        let container = split_container(path, bytes)?;
        let root: Root = serde_json::from_slice(container.json)
            .map_err(|e| Error::parse(path, format!("glTF JSON: {e}")))?;
        let mut report = LoadReport {
            format: if container.glb { "glb" } else { "gltf" }.into(),
            notes: container.notes.clone(),
            ..LoadReport::default()
        };
        check_version(path, &root.asset)?;
        check_extensions(path, &root, &mut report)?;
        let instances = walk_scene(path, &root, &mut report)?;

        let mut used_mesh = vec![false; root.meshes.len()];
        for inst in &instances {
            used_mesh[inst.mesh] = true;
        }
        let buffers = load_needed_buffers(path, &root, &container, &used_mesh)?;
        let reader = Reader {
            path,
            root: &root,
            buffers: &buffers,
            unbacked: std::cell::Cell::new(0),
        };
        let mut meshes = Vec::with_capacity(root.meshes.len());
        for (mi, used) in used_mesh.iter().enumerate() {
            meshes.push(if *used {
                Some(decode_mesh(&reader, mi)?)
            } else {
                None
            });
        }

        let (mut mirrored, mut no_position, mut dropped) = (0, 0, 0);
        for inst in &instances {
            let m = meshes[inst.mesh]
                .as_ref()
                .expect("decoded: used by an instance");
            report.instances += 1;
            report.primitives += m.prims.len();
            report.skipped_primitives += m.skipped;
            no_position += m.no_position;
            dropped += m.dropped_indices;
            mirrored += usize::from(inst.mirrored);
        }
        if report.skipped_primitives > 0 {
            report.notes.push(format!(
                "skipped {} placed primitives without a surface (points, lines{})",
                report.skipped_primitives,
                if no_position > 0 { ", no POSITION" } else { "" }
            ));
        }
        if mirrored > 0 {
            report.notes.push(format!(
                "{mirrored} instances are mirrored (negative determinant): their winding was reversed"
            ));
        }
        if dropped > 0 {
            report.notes.push(format!(
                "ignored {dropped} trailing indices of triangle lists whose length is not a multiple of 3"
            ));
        }
        Ok(Scene {
            instances,
            meshes: meshes.into_iter().map(|m| m.map(|d| d.prims)).collect(),
            report,
            path: path.to_path_buf(),
        })
    }

    /// An error saying why a scene placed no triangles.
    fn check_not_empty(&self, triangles: usize) -> Result<()> {
        if triangles > 0 {
            return Ok(());
        }
        Err(Error::invalid_mesh(
            &self.path,
            format!(
                "the scene places no triangles ({} mesh instances, {} primitives without a surface skipped)",
                self.report.instances, self.report.skipped_primitives
            ),
        ))
    }

    /// Flattens the instances into one vertex and triangle list, converting each world
    /// position with `conv`.
    fn assemble<P>(&self, conv: impl Fn(DVec3) -> P) -> Result<(Vec<P>, Vec<[u32; 3]>)> {
        let mut nverts = 0u64;
        let mut ntris = 0u64;
        for inst in &self.instances {
            for p in self.meshes[inst.mesh].iter().flatten() {
                nverts += p.positions.len() as u64;
                ntris += p.triangles.len() as u64;
            }
        }
        if nverts > u64::from(u32::MAX) {
            return Err(Error::unsupported(
                &self.path,
                format!("the scene places {nverts} vertices; a mesh holds at most 2^32 - 1"),
            ));
        }
        // Instancing multiplies data that was checked, so this can still be more memory than
        // the machine has: ask for it without aborting on failure.
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        if positions.try_reserve_exact(nverts as usize).is_err()
            || triangles.try_reserve_exact(ntris as usize).is_err()
        {
            return Err(Error::TooLarge(format!(
                "{}: the scene places {nverts} vertices and {ntris} triangles, more than memory allows",
                self.path.display()
            )));
        }
        for inst in &self.instances {
            let m = inst.world;
            let (cx, cy, cz, t) = (m.x_axis, m.y_axis, m.z_axis, m.w_axis);
            for prim in self.meshes[inst.mesh].iter().flatten() {
                let off = positions.len() as u32;
                for (k, p) in prim.positions.iter().enumerate() {
                    // ((x * c0 + y * c1) + z * c2) + t per component, in this order: a fixed
                    // summation order keeps the result reproducible across loaders.
                    let w = DVec3::new(
                        ((p.x * cx.x + p.y * cy.x) + p.z * cz.x) + t.x,
                        ((p.x * cx.y + p.y * cy.y) + p.z * cz.y) + t.y,
                        ((p.x * cx.z + p.y * cy.z) + p.z * cz.z) + t.z,
                    );
                    if !w.is_finite() {
                        return Err(Error::invalid_mesh(
                            &self.path,
                            format!(
                                "node {} places vertex {k} of mesh {} at a non-finite position ({}, {}, {})",
                                inst.node, inst.mesh, w.x, w.y, w.z
                            ),
                        ));
                    }
                    positions.push(conv(w));
                }
                triangles.extend(prim.triangles.iter().map(|&[a, b, c]| {
                    if inst.mirrored {
                        [a + off, c + off, b + off]
                    } else {
                        [a + off, b + off, c + off]
                    }
                }));
            }
        }
        Ok((positions, triangles))
    }
}

/// Walks the chosen scene depth first (iteratively: no depth can overflow the stack) and
/// returns every mesh instance with its world transform.
fn walk_scene(path: &Path, root: &Root, report: &mut LoadReport) -> Result<Vec<Instance>> {
    let nodes = &root.nodes;
    let parent = check_forest(path, nodes)?;
    let (roots, scene_name) = if root.scenes.is_empty() {
        let r: Vec<u32> = (0..nodes.len() as u32)
            .filter(|&n| parent[n as usize].is_none())
            .collect();
        (r, "the parentless nodes".to_string())
    } else {
        let si = root.scene.unwrap_or(0) as usize;
        let s = root.scenes.get(si).ok_or_else(|| {
            Error::parse(
                path,
                format!(
                    "the default scene is {si}, but there are only {} scenes",
                    root.scenes.len()
                ),
            )
        })?;
        (s.nodes.clone(), format!("scene {si}"))
    };
    let mut instances = Vec::new();
    let mut placed = vec![false; nodes.len()];
    let mut stack: Vec<(usize, DMat4, usize)> = Vec::new();
    for &r in roots.iter().rev() {
        if r as usize >= nodes.len() {
            return Err(Error::parse(
                path,
                format!(
                    "{scene_name} names node {r}, but there are only {} nodes",
                    nodes.len()
                ),
            ));
        }
        stack.push((r as usize, DMat4::IDENTITY, 1));
    }
    let (mut skinned, mut gpu_instanced) = (0usize, 0usize);
    while let Some((ni, parent_world, depth)) = stack.pop() {
        if placed[ni] {
            return Err(Error::parse(
                path,
                format!(
                    "node {ni} is placed twice in {scene_name} (listed twice, or listed as a \
                     root although it has a parent)"
                ),
            ));
        }
        placed[ni] = true;
        if depth > MAX_NODE_DEPTH {
            return Err(Error::parse(
                path,
                format!(
                    "node {ni} is nested {depth} levels deep; more than {MAX_NODE_DEPTH} levels \
                     are refused"
                ),
            ));
        }
        let node = &nodes[ni];
        let world = parent_world * local_transform(path, ni, node)?;
        if let Some(mi) = node.mesh {
            let mi = mi as usize;
            if mi >= root.meshes.len() {
                return Err(Error::parse(
                    path,
                    format!(
                        "node {ni} uses mesh {mi}, but there are only {} meshes",
                        root.meshes.len()
                    ),
                ));
            }
            skinned += usize::from(node.skin.is_some());
            gpu_instanced += usize::from(node.extensions.contains_key("EXT_mesh_gpu_instancing"));
            instances.push(Instance {
                node: ni,
                mesh: mi,
                world,
                mirrored: DMat3::from_mat4(world).determinant() < 0.0,
            });
        }
        for &c in node.children.iter().rev() {
            stack.push((c as usize, world, depth + 1));
        }
    }
    if skinned > 0 {
        report.notes.push(format!(
            "{skinned} skinned mesh instances placed by their node transform (bind pose; joints ignored)"
        ));
    }
    if gpu_instanced > 0 {
        report.notes.push(format!(
            "EXT_mesh_gpu_instancing on {gpu_instanced} nodes ignored (not required): one instance per node"
        ));
    }
    Ok(instances)
}

/// True for the modes that have a surface.
fn is_triangles(mode: Checked<Mode>) -> bool {
    matches!(
        mode,
        Checked::Valid(Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)
    )
}

/// Loads the buffers that the triangle primitives of the used meshes read; the others stay
/// unread (a missing texture buffer does not stop a geometry load).
fn load_needed_buffers<'a>(
    path: &Path,
    root: &Root,
    container: &Container<'a>,
    used_mesh: &[bool],
) -> Result<Vec<Option<Cow<'a, [u8]>>>> {
    let mut need = vec![false; root.buffers.len()];
    let mut mark_view = |vi: usize| {
        if let Some(v) = root.buffer_views.get(vi)
            && let Some(slot) = need.get_mut(v.buffer.value())
        {
            *slot = true;
        }
    };
    let prims = root
        .meshes
        .iter()
        .zip(used_mesh)
        .filter(|(_, u)| **u)
        .flat_map(|(m, _)| &m.primitives)
        .filter(|p| is_triangles(p.mode));
    for prim in prims {
        let position = prim.attributes.get(&Checked::Valid(Semantic::Positions));
        for ai in position.into_iter().chain(prim.indices.as_ref()) {
            if let Some(a) = root.accessors.get(ai.value()) {
                if let Some(v) = a.buffer_view {
                    mark_view(v.value());
                }
                if let Some(sp) = &a.sparse {
                    mark_view(sp.indices.buffer_view.value());
                    mark_view(sp.values.buffer_view.value());
                }
            }
        }
    }
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (bi, &needed) in need.iter().enumerate() {
        buffers.push(if needed {
            Some(load_buffer(path, root, container, bi)?)
        } else {
            None
        });
    }
    Ok(buffers)
}

/// Decodes the triangle primitives of mesh `mi` in local coordinates.
fn decode_mesh(reader: &Reader, mi: usize) -> Result<DecodedMesh> {
    let path = reader.path;
    let root = reader.root;
    let mut out = DecodedMesh {
        prims: Vec::new(),
        skipped: 0,
        no_position: 0,
        dropped_indices: 0,
    };
    for (pi, prim) in root.meshes[mi].primitives.iter().enumerate() {
        let who = format!("mesh {mi} primitive {pi}");
        let mode = match prim.mode {
            Checked::Valid(m) => m,
            Checked::Invalid => {
                return Err(Error::parse(path, format!("{who} has an unknown mode")));
            }
        };
        if !is_triangles(prim.mode) {
            out.skipped += 1;
            continue;
        }
        let Some(pos) = prim.attributes.get(&Checked::Valid(Semantic::Positions)) else {
            out.skipped += 1;
            out.no_position += 1;
            continue;
        };
        let draco = prim
            .extensions
            .as_ref()
            .is_some_and(|e| e.others.contains_key(DRACO));
        if draco
            && root
                .accessors
                .get(pos.value())
                .is_some_and(|a| a.buffer_view.is_none())
        {
            return Err(Error::unsupported(
                path,
                format!(
                    "{who} is {DRACO}-compressed without uncompressed fallback data; sdfbake \
                     has no Draco decoder (re-export the file without Draco)"
                ),
            ));
        }
        let flat = reader.read(
            pos.value(),
            Purpose::Positions,
            &format!("POSITION of {who}"),
        )?;
        let positions: Vec<DVec3> = flat
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect();
        if let Some(k) = positions.iter().position(|p| !p.is_finite()) {
            let p = positions[k];
            return Err(Error::invalid_mesh(
                path,
                format!(
                    "{who}: vertex {k} has a non-finite coordinate ({}, {}, {})",
                    p.x, p.y, p.z
                ),
            ));
        }
        let nv = u32::try_from(positions.len()).map_err(|_| {
            Error::unsupported(path, format!("{who} has more than 2^32 - 1 vertices"))
        })?;
        let indices: Vec<u32> = match &prim.indices {
            None => (0..nv).collect(),
            Some(ia) => {
                let raw =
                    reader.read(ia.value(), Purpose::Indices, &format!("indices of {who}"))?;
                if let Some(k) = raw.iter().position(|&i| i >= f64::from(nv)) {
                    return Err(Error::invalid_mesh(
                        path,
                        format!(
                            "{who}: index {} (entry {k}) is out of range: POSITION has {nv} vertices",
                            raw[k]
                        ),
                    ));
                }
                raw.iter().map(|&i| i as u32).collect()
            }
        };
        if mode == Mode::Triangles {
            out.dropped_indices += indices.len() % 3;
        }
        out.prims.push(PrimGeom {
            triangles: expand(mode, &indices),
            positions,
        });
    }
    Ok(out)
}

/// Triangles of a primitive from its index list (glTF 2.0 spec, "Meshes: Topology Types").
/// Strips flip every odd triangle so all keep the first one's winding; fans pivot on index 0.
fn expand(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|k| {
                if k % 2 == 0 {
                    [idx[k], idx[k + 1], idx[k + 2]]
                } else {
                    [idx[k + 1], idx[k], idx[k + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan => (0..idx.len().saturating_sub(2))
            .map(|k| [idx[k + 1], idx[k + 2], idx[0]])
            .collect(),
        _ => Vec::new(),
    }
}

fn check_version(path: &Path, asset: &Asset) -> Result<()> {
    let major = |v: &str| {
        v.split('.')
            .next()
            .and_then(|m| m.trim().parse::<u32>().ok())
    };
    match major(&asset.version) {
        Some(2) => {}
        _ => {
            return Err(Error::unsupported(
                path,
                format!("glTF version '{}' (sdfbake reads glTF 2.x)", asset.version),
            ));
        }
    }
    if let Some(min) = &asset.min_version {
        let ok = min
            .split_once('.')
            .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
            .is_some_and(|v| v <= (2, 0));
        if !ok {
            return Err(Error::unsupported(
                path,
                format!("the file needs glTF {min} (sdfbake reads glTF 2.0)"),
            ));
        }
    }
    Ok(())
}

fn check_extensions(path: &Path, root: &Root, report: &mut LoadReport) -> Result<()> {
    let mut refused = Vec::new();
    let mut ignored = Vec::new();
    for ext in &root.extensions_required {
        let e = ext.as_str();
        if e == DRACO {
            refused.push(format!(
                "{DRACO} (Draco-compressed geometry; sdfbake has no Draco decoder)"
            ));
        } else if MESHOPT.contains(&e) {
            refused.push(format!(
                "{e} (meshopt-compressed buffers; sdfbake has no meshopt decoder)"
            ));
        } else if SUPPORTED_REQUIRED.contains(&e) {
            report.notes.push(format!("reads required extension {e}"));
        } else if GEOMETRY_NEUTRAL_PREFIXES.iter().any(|p| e.starts_with(p)) {
            ignored.push(e.to_string());
        } else {
            refused.push(format!("{e} (unknown to sdfbake)"));
        }
    }
    if !refused.is_empty() {
        return Err(Error::unsupported(
            path,
            format!("required glTF extension {}", refused.join(", ")),
        ));
    }
    if !ignored.is_empty() {
        report.notes.push(format!(
            "required extensions that do not change geometry were ignored: {}",
            ignored.join(", ")
        ));
    }
    for e in &root.extensions_used {
        if !root.extensions_required.contains(e) && (e == DRACO || MESHOPT.contains(&e.as_str())) {
            report.notes.push(format!(
                "{e} is used but not required: read the uncompressed fallback data"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding_and_schemes() {
        assert_eq!(percent_decode("a%20b%2Fc%zz%4"), "a b/c%zz%4");
        assert_eq!(
            uri_scheme("data:application/gltf-buffer;base64,AAAA"),
            Some("data")
        );
        assert_eq!(uri_scheme("https://x/y.bin"), Some("https"));
        assert_eq!(
            uri_scheme("C:/models/a.bin"),
            None,
            "a drive letter is not a scheme"
        );
        assert_eq!(uri_scheme("dir/a:b.bin"), None);
        assert_eq!(uri_scheme("mesh.bin"), None);
    }

    /// In a strip or fan, neighbouring triangles share an edge; one winding means they use it
    /// in opposite directions.
    fn shared_edges_run_opposite(tris: &[[u32; 3]]) -> bool {
        tris.windows(2).all(|w| {
            let edges = |t: [u32; 3]| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])];
            let a = edges(w[0]);
            edges(w[1]).iter().any(|&(x, y)| a.contains(&(y, x)))
                && !edges(w[1]).iter().any(|e| a.contains(e))
        })
    }

    #[test]
    fn strips_and_fans_expand_with_one_winding() {
        let idx: Vec<u32> = (0..9).collect();
        let strip = expand(Mode::TriangleStrip, &idx);
        assert_eq!(strip.len(), 7);
        assert!(shared_edges_run_opposite(&strip));
        let fan = expand(Mode::TriangleFan, &idx);
        assert_eq!(fan.len(), 7);
        assert!(shared_edges_run_opposite(&fan));
        assert!(fan.iter().all(|t| t.contains(&0)));
        assert_eq!(expand(Mode::Triangles, &idx).len(), 3);
        assert!(expand(Mode::TriangleStrip, &idx[..2]).is_empty());
    }

    #[test]
    fn glb_chunks_are_checked() {
        let p = Path::new("x.glb");
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(28u32.to_le_bytes());
        glb.extend(8u32.to_le_bytes());
        glb.extend(CHUNK_JSON.to_le_bytes());
        glb.extend(b"{}      ");
        let c = split_container(p, &glb).unwrap();
        assert_eq!((c.json, c.bin, c.glb), (&b"{}      "[..], None, true));
        // Version 1 is refused as unsupported, a BIN chunk first as malformed.
        let mut v1 = glb.clone();
        v1[4] = 1;
        assert!(matches!(
            split_container(p, &v1),
            Err(Error::Unsupported { .. })
        ));
        let mut bin_first = glb.clone();
        bin_first[16..20].copy_from_slice(&CHUNK_BIN.to_le_bytes());
        assert!(matches!(
            split_container(p, &bin_first),
            Err(Error::Parse { .. })
        ));
        // A length below the header is malformed, not an underflow.
        let mut short = glb.clone();
        short[8..12].copy_from_slice(&4u32.to_le_bytes());
        assert!(matches!(
            split_container(p, &short),
            Err(Error::Parse { .. })
        ));
        // JSON text with a byte order mark under a .gltf name.
        let c = split_container(Path::new("x.gltf"), b"\xEF\xBB\xBF{}").unwrap();
        assert_eq!(c.json, b"{}");
    }
}
