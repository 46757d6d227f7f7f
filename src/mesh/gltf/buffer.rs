//! glTF buffers: the GLB BIN chunk, data URIs and external files, each checked against its
//! declared `byteLength`, and only those that placed triangle primitives read.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use ::gltf::json::mesh::Semantic;
use ::gltf::json::validation::Checked;

use super::container::{Container, MESHOPT, Root};
use super::scene::is_triangles;
use crate::error::{Error, Result};

// ---------------------------------------------------------------------------------- buffers

/// Decodes `%XX` escapes of a URI (invalid escapes stay as they are).
pub(super) fn percent_decode_bytes(s: &str) -> Vec<u8> {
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
pub(super) fn percent_decode(s: &str) -> String {
    String::from_utf8_lossy(&percent_decode_bytes(s)).into_owned()
}

pub(super) fn hex(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// The URI scheme (`data`, `http`, ...) if `uri` has one. One letter before `:` is taken as a
/// Windows drive, not a scheme.
pub(super) fn uri_scheme(uri: &str) -> Option<&str> {
    let (scheme, _) = uri.split_once(':')?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (scheme.len() > 1
        && first.is_ascii_alphabetic()
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
    .then_some(scheme)
}

/// Loads buffer `bi` (whole `byteLength`), checking that the data is really there.
pub(super) fn load_buffer<'a>(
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
pub(super) fn read_external_buffer(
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
pub(super) fn decode_data_uri<'a>(path: &Path, bi: usize, uri: &str) -> Result<Cow<'a, [u8]>> {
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

/// Loads the buffers that the triangle primitives of the used meshes read (POSITION, indices,
/// and the POSITION of the morph targets in `wanted_targets`); the others stay unread (a
/// missing texture buffer does not stop a geometry load).
pub(super) fn load_needed_buffers<'a>(
    path: &Path,
    root: &Root,
    container: &Container<'a>,
    used_mesh: &[bool],
    wanted_targets: &[Vec<bool>],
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
        .zip(wanted_targets)
        .filter(|((_, u), _)| **u)
        .flat_map(|((m, _), w)| m.primitives.iter().map(move |p| (p, w)))
        .filter(|(p, _)| is_triangles(p.mode));
    for (prim, wanted) in prims {
        let position = prim.attributes.get(&Checked::Valid(Semantic::Positions));
        let targets = prim
            .targets
            .iter()
            .flatten()
            .enumerate()
            .filter(|(ti, _)| wanted.get(*ti).copied().unwrap_or(false))
            .filter_map(|(_, t)| t.positions.as_ref());
        for ai in position
            .into_iter()
            .chain(prim.indices.as_ref())
            .chain(targets)
        {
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
}
