//! The glTF container: GLB chunks or JSON text, the geometry-carrying subset of the JSON
//! schema, and the version and extension checks.

use std::path::Path;

use ::gltf::json as gj;
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::mesh::LoadReport;

/// Required extensions that are read here.
pub(super) const SUPPORTED_REQUIRED: &[&str] = &["KHR_mesh_quantization"];

/// Prefixes of extensions that only change materials, textures or lights: a required one does
/// not change the geometry, so it is ignored (with a note) instead of refusing the file.
pub(super) const GEOMETRY_NEUTRAL_PREFIXES: &[&str] = &[
    "KHR_materials_",
    "KHR_texture_",
    "EXT_texture_",
    "KHR_lights_",
    "MSFT_texture_",
];

pub(super) const DRACO: &str = "KHR_draco_mesh_compression";
pub(super) const MESHOPT: &[&str] = &["EXT_meshopt_compression", "KHR_meshopt_compression"];

// ------------------------------------------------------------------------------------- JSON

/// The geometry-carrying subset of a glTF root. Unknown and unneeded members are skipped.
#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
pub(super) struct Root {
    pub(super) asset: Asset,
    #[serde(default)]
    pub(super) accessors: Vec<gj::Accessor>,
    #[serde(default)]
    pub(super) buffers: Vec<gj::Buffer>,
    #[serde(default)]
    pub(super) buffer_views: Vec<gj::buffer::View>,
    #[serde(default)]
    pub(super) meshes: Vec<gj::Mesh>,
    #[serde(default)]
    pub(super) nodes: Vec<Node>,
    #[serde(default)]
    pub(super) scenes: Vec<SceneJson>,
    pub(super) scene: Option<u32>,
    #[serde(default)]
    pub(super) extensions_used: Vec<String>,
    #[serde(default)]
    pub(super) extensions_required: Vec<String>,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
pub(super) struct Asset {
    pub(super) version: String,
    pub(super) min_version: Option<String>,
}

#[derive(Deserialize)]
pub(super) struct SceneJson {
    #[serde(default)]
    pub(super) nodes: Vec<u32>,
}

/// A node with its transform kept as exact `f64` (the schema type of `gltf::json` stores `f32`).
#[derive(Deserialize)]
pub(super) struct Node {
    #[serde(default)]
    pub(super) children: Vec<u32>,
    pub(super) mesh: Option<u32>,
    pub(super) matrix: Option<Vec<Exact>>,
    pub(super) translation: Option<Vec<Exact>>,
    pub(super) rotation: Option<Vec<Exact>>,
    pub(super) scale: Option<Vec<Exact>>,
    pub(super) skin: Option<u32>,
    /// Morph target weights of this node's mesh, overriding the mesh's `weights`.
    pub(super) weights: Option<Vec<Exact>>,
    #[serde(default)]
    pub(super) extensions: serde_json::Map<String, serde_json::Value>,
}

/// A JSON number parsed from its text with Rust's correctly rounded `str::parse::<f64>`.
/// serde_json's default float parser can be one unit in the last place off for 17-digit
/// numbers, and transforms are composed in `f64` to agree bit for bit with other `f64` loaders.
/// (Needs serde_json's `raw_value` feature, which `gltf-json` enables.)
pub(super) struct Exact(pub(super) f64);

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
pub(super) struct Container<'a> {
    pub(super) json: &'a [u8],
    pub(super) bin: Option<&'a [u8]>,
    pub(super) glb: bool,
    pub(super) notes: Vec<String>,
}

pub(super) const GLB_MAGIC: &[u8; 4] = b"glTF";
pub(super) const CHUNK_JSON: u32 = 0x4E4F_534A;
pub(super) const CHUNK_BIN: u32 = 0x004E_4942;

pub(super) fn le_u32(b: &[u8], at: usize) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// Splits a file into JSON and BIN (GLB, chosen by its magic) or takes it as JSON text. A
/// `.glb` name requires the magic.
pub(super) fn split_container<'a>(path: &Path, bytes: &'a [u8]) -> Result<Container<'a>> {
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

pub(super) fn check_version(path: &Path, asset: &Asset) -> Result<()> {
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

pub(super) fn check_extensions(path: &Path, root: &Root, report: &mut LoadReport) -> Result<()> {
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
