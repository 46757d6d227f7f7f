//! Mesh writers: OBJ (text), PLY (binary little-endian), STL (binary) and GLB (glTF 2.0
//! binary), chosen by extension. Every write is atomic ([`write_atomic`]).
//!
//! Vertices are shared in OBJ, PLY and GLB; STL has no index buffer and repeats them per
//! triangle with the same bits, so a reader that welds exact positions (as
//! [`super::topology`] does) gets the same mesh back. OBJ coordinates are written with the
//! shortest decimal that parses back to the same `f32` (Rust's `Display`), so every format
//! round-trips bit-exactly.

use std::io::Write;
use std::path::Path;

use glam::Vec3;

use super::TriMesh;
use crate::error::{Error, Result};
use crate::grid::io::write_atomic;

/// The output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ, text.
    Obj,
    /// PLY, binary little-endian, `float` positions and `int` indices.
    Ply,
    /// STL, binary, with per-triangle normals.
    Stl,
    /// glTF 2.0 binary container, one mesh, `u32` indices.
    Glb,
}

impl MeshFormat {
    /// The format named by `path`'s extension (`.obj`, `.ply`, `.stl`, `.glb`, any case).
    pub fn from_path(path: &Path) -> Result<MeshFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        Ok(match ext.as_str() {
            "obj" => MeshFormat::Obj,
            "ply" => MeshFormat::Ply,
            "stl" => MeshFormat::Stl,
            "glb" => MeshFormat::Glb,
            _ => {
                return Err(Error::InvalidArgument(format!(
                    "{}: unknown mesh output extension '.{ext}' (expected .obj, .ply, .stl or .glb)",
                    path.display()
                )));
            }
        })
    }

    /// Lower-case name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            MeshFormat::Obj => "obj",
            MeshFormat::Ply => "ply",
            MeshFormat::Stl => "stl",
            MeshFormat::Glb => "glb",
        }
    }
}

/// Writes `mesh` to `path` in the format its extension names.
pub fn save(mesh: &TriMesh, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    save_as(mesh, path, MeshFormat::from_path(path)?)
}

/// Writes `mesh` to `path` in `format`.
pub fn save_as(mesh: &TriMesh, path: impl AsRef<Path>, format: MeshFormat) -> Result<()> {
    let path = path.as_ref();
    write_atomic(path, |w| {
        let written = match format {
            // Binary PLY is streamed: the largest outputs skip a second copy in memory.
            MeshFormat::Ply => write_ply(mesh, w),
            _ => w.write_all(&encode(mesh, format)),
        };
        written.map_err(|e| Error::io(path, e))
    })
}

/// The file contents of `mesh` in `format`.
#[must_use]
pub fn encode(mesh: &TriMesh, format: MeshFormat) -> Vec<u8> {
    match format {
        MeshFormat::Obj => obj(mesh),
        MeshFormat::Ply => ply(mesh),
        MeshFormat::Stl => stl(mesh),
        MeshFormat::Glb => glb(mesh),
    }
}

fn obj(mesh: &TriMesh) -> Vec<u8> {
    let mut s = String::with_capacity(mesh.num_vertices() * 40 + mesh.num_triangles() * 30);
    s.push_str("# written by sdfbake\n");
    for p in mesh.positions() {
        s.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
    }
    for t in mesh.triangles() {
        s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    s.into_bytes()
}

fn ply(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(300 + mesh.num_vertices() * 12 + mesh.num_triangles() * 13);
    write_ply(mesh, &mut out).expect("writing to a Vec cannot fail");
    out
}

/// Binary little-endian PLY: `float` x, y, z per vertex, a `uchar`-counted `int` list per face.
fn write_ply(mesh: &TriMesh, w: &mut impl Write) -> std::io::Result<()> {
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment written by sdfbake\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.num_vertices(),
        mesh.num_triangles()
    )?;
    let mut buf = Vec::with_capacity(1 << 16);
    for chunk in mesh.positions().chunks(4096) {
        buf.clear();
        for p in chunk {
            for c in p.to_array() {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
        w.write_all(&buf)?;
    }
    for chunk in mesh.triangles().chunks(4096) {
        buf.clear();
        for t in chunk {
            buf.push(3);
            for &v in t {
                buf.extend_from_slice(&(v as i32).to_le_bytes());
            }
        }
        w.write_all(&buf)?;
    }
    Ok(())
}

fn face_normal([a, b, c]: [Vec3; 3]) -> Vec3 {
    (b - a).cross(c - a).normalize_or_zero()
}

fn stl(mesh: &TriMesh) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    let head = b"binary STL written by sdfbake";
    out[..head.len()].copy_from_slice(head);
    out.extend_from_slice(&(mesh.num_triangles() as u32).to_le_bytes());
    out.reserve(mesh.num_triangles() * 50);
    for t in 0..mesh.num_triangles() {
        let tri = mesh.triangle(t);
        for v in std::iter::once(face_normal(tri)).chain(tri) {
            for c in v.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        out.extend_from_slice(&0u16.to_le_bytes());
    }
    out
}

fn glb(mesh: &TriMesh) -> Vec<u8> {
    let nv = mesh.num_vertices();
    let nt = mesh.num_triangles();
    let mut bin = Vec::with_capacity(nv * 12 + nt * 12);
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in mesh.positions() {
        lo = lo.min(*p);
        hi = hi.max(*p);
        for c in p.to_array() {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let pos_len = bin.len();
    for t in mesh.triangles() {
        for &v in t {
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    let idx_len = bin.len() - pos_len;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": "sdfbake"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos_len, "target": 34962},
            {"buffer": 0, "byteOffset": pos_len, "byteLength": idx_len, "target": 34963}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": nv, "type": "VEC3",
             "min": lo.to_array(), "max": hi.to_array()},
            {"bufferView": 1, "componentType": 5125, "count": nt * 3, "type": "SCALAR"}
        ]
    });
    let mut json = json.to_string().into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        assert_eq!(
            MeshFormat::from_path(Path::new("a.PLY")).unwrap(),
            MeshFormat::Ply
        );
        assert!(MeshFormat::from_path(Path::new("a.off")).is_err());
    }

    #[test]
    fn ply_and_stl_sizes_follow_their_layouts() {
        let m = crate::mesh::test_octahedron();
        let stl = encode(&m, MeshFormat::Stl);
        assert_eq!(stl.len(), 84 + 50 * m.num_triangles());
        assert_eq!(u32::from_le_bytes(stl[80..84].try_into().unwrap()), 8);
        let ply = encode(&m, MeshFormat::Ply);
        let end = ply.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        assert_eq!(ply.len() - end, 12 * 6 + 13 * 8);
    }
}
