//! STL loading, binary and ASCII, with the corners welded into shared vertices.
//!
//! STL stores every triangle as three corner positions and no indices. Corners whose positions
//! are bit-identical are merged into one vertex (first occurrence order), which is the same
//! exact weld [`super::topology`] applies, so an STL written from a mesh has that mesh's
//! topology, watertightness and counts. Facet normals and the attribute word are ignored: the
//! winding gives the orientation (counter-clockwise seen from outside, as the format asks).
//!
//! The format has no reliable signature: many binary files begin their 80-byte header with
//! `solid` (SolidWorks, among others). So a file is binary when its size is exactly
//! `84 + 50 * count` for the count at byte 80 (the test of most readers, e.g. Assimp's and
//! numpy-stl's), ASCII when it starts with `solid` otherwise, and binary with a wrong size else
//! (an error: truncated, or a note for trailing bytes). Layouts: the "STL format" chapter of
//! 3D Systems' *StereoLithography Interface Specification* (1989/1996).

use std::collections::HashMap;
use std::path::Path;

use glam::Vec3;

use super::obj::triangulate_polygon;
use super::{LoadReport, TriMesh};
use crate::error::{Error, Result};

/// Size of the binary header plus the triangle count.
const BINARY_HEAD: usize = 84;
/// Size of one binary facet: normal, three corners (12 `f32`), attribute word.
const BINARY_FACET: usize = 50;

/// Loads an STL file (binary or ASCII, found from its size and first bytes).
pub fn load_stl(path: &Path) -> Result<(TriMesh, LoadReport)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_stl(&bytes).map_err(|e| e.with_path(path))
}

/// Parses STL bytes (the path in errors is `<memory>`).
pub fn parse_stl(bytes: &[u8]) -> Result<(TriMesh, LoadReport)> {
    let declared = (bytes.len() >= BINARY_HEAD)
        .then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64);
    let exact_binary = declared
        .is_some_and(|n| n * BINARY_FACET as u64 + BINARY_HEAD as u64 == bytes.len() as u64);
    let starts_solid = {
        let t = bytes.trim_ascii_start();
        t.len() >= 5 && t[..5].eq_ignore_ascii_case(b"solid")
    };
    if exact_binary || !starts_solid {
        parse_binary(bytes, starts_solid)
    } else {
        parse_ascii(bytes)
    }
}

/// Merges bit-identical corner positions into shared vertices, in first-occurrence order.
struct Welder {
    positions: Vec<Vec3>,
    index: HashMap<[u32; 3], u32>,
}

impl Welder {
    fn new() -> Self {
        Welder {
            positions: Vec::new(),
            index: HashMap::new(),
        }
    }

    fn vertex(&mut self, p: Vec3) -> u32 {
        let key = p.to_array().map(f32::to_bits);
        *self.index.entry(key).or_insert_with(|| {
            self.positions.push(p);
            (self.positions.len() - 1) as u32
        })
    }
}

/// A corner position, refused when not finite (naming the facet and corner).
fn finite(p: Vec3, facet: usize, corner: usize, line: Option<usize>) -> Result<Vec3> {
    if p.is_finite() {
        return Ok(p);
    }
    let what = if p.is_nan() { "a NaN" } else { "an infinite" };
    let at = line.map_or(String::new(), |l| format!(" (line {l})"));
    Err(Error::invalid_mesh(
        "<memory>",
        format!(
            "facet {facet} corner {corner}{at} has {what} coordinate ({}, {}, {})",
            p.x, p.y, p.z
        ),
    ))
}

fn parse_binary(bytes: &[u8], starts_solid: bool) -> Result<(TriMesh, LoadReport)> {
    let Some(head) = bytes.get(..BINARY_HEAD) else {
        return Err(Error::parse(
            "<memory>",
            format!(
                "not an STL file: {} bytes, too short for a binary STL header (84 bytes) and not \
                 ASCII STL (which starts with 'solid')",
                bytes.len()
            ),
        ));
    };
    let count = u32::from_le_bytes([head[80], head[81], head[82], head[83]]) as usize;
    let need = BINARY_HEAD as u64 + count as u64 * BINARY_FACET as u64;
    let have = bytes.len() as u64;
    if need > have {
        // Checked before anything is allocated: the count is only believed when the bytes are there.
        return Err(Error::parse(
            "<memory>",
            format!(
                "truncated binary STL: the header declares {count} triangles ({need} bytes), but \
                 the file has {have} bytes{}",
                if starts_solid {
                    " (it starts with 'solid' but is not valid ASCII STL either)"
                } else {
                    ""
                }
            ),
        ));
    }
    let mut report = LoadReport {
        format: "stl".into(),
        primitives: count,
        ..LoadReport::default()
    };
    if need < have {
        report.notes.push(format!(
            "ignored {} bytes after the {count} triangles the binary STL header declares",
            have - need
        ));
    }
    if starts_solid {
        report.notes.push(
            "binary STL whose header starts with 'solid' (recognised by its size)".to_string(),
        );
    }
    let mut w = Welder::new();
    let mut triangles = Vec::with_capacity(count);
    let f =
        |at: usize| f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    for t in 0..count {
        // Skip the 12-byte normal; the three corners follow.
        let base = BINARY_HEAD + t * BINARY_FACET + 12;
        let mut tri = [0u32; 3];
        for (c, slot) in tri.iter_mut().enumerate() {
            let at = base + c * 12;
            let p = finite(Vec3::new(f(at), f(at + 4), f(at + 8)), t, c, None)?;
            *slot = w.vertex(p);
        }
        triangles.push(tri);
    }
    finish(w, triangles, report)
}

fn parse_ascii(bytes: &[u8]) -> Result<(TriMesh, LoadReport)> {
    let text = String::from_utf8_lossy(bytes);
    let mut report = LoadReport {
        format: "stl".into(),
        ..LoadReport::default()
    };
    let bad = |line: usize, what: String| Error::parse("<memory>", format!("line {line}: {what}"));
    let mut w = Welder::new();
    let mut triangles = Vec::new();
    // Corners of the current `outer loop` (`None` outside a loop) and the facet count.
    let mut corners: Option<Vec<u32>> = None;
    let mut facet = 0usize;
    let mut small = 0usize;
    for (k, line) in text.lines().enumerate() {
        let ln = k + 1;
        let mut tok = line.split_ascii_whitespace();
        let Some(word) = tok.next() else { continue };
        match word.to_ascii_lowercase().as_str() {
            "vertex" => {
                let Some(c) = corners.as_mut() else {
                    return Err(bad(ln, "'vertex' outside an 'outer loop'".into()));
                };
                let mut xyz = [0f32; 3];
                for v in &mut xyz {
                    let s = tok
                        .next()
                        .ok_or_else(|| bad(ln, "'vertex' needs three coordinates".into()))?;
                    *v = s
                        .parse::<f32>()
                        .map_err(|_| bad(ln, format!("'{s}' is not a number")))?;
                }
                let p = finite(Vec3::from_array(xyz), facet, c.len(), Some(ln))?;
                c.push(w.vertex(p));
            }
            "outer" => {
                if corners.is_some() {
                    return Err(bad(ln, "'outer loop' inside another loop".into()));
                }
                corners = Some(Vec::new());
            }
            "endloop" => {
                let Some(c) = corners.take() else {
                    return Err(bad(ln, "'endloop' without 'outer loop'".into()));
                };
                report.primitives += 1;
                match c.len() {
                    0..=2 => small += 1,
                    3 => triangles.push([c[0], c[1], c[2]]),
                    _ => {
                        // Not in the specification, but some writers emit polygons.
                        report.polygons_triangulated += 1;
                        triangles.extend(triangulate_polygon(&w.positions, &c));
                    }
                }
                facet += 1;
            }
            "solid" | "endsolid" | "facet" | "endfacet" => {}
            other => {
                let shown: String = other.chars().take(40).collect();
                return Err(bad(
                    ln,
                    format!("unexpected '{shown}' in ASCII STL (expected facet, vertex, ...)"),
                ));
            }
        }
    }
    if corners.is_some() {
        return Err(Error::parse(
            "<memory>",
            "truncated ASCII STL: the last 'outer loop' has no 'endloop'",
        ));
    }
    if small > 0 {
        report.skipped_primitives = small;
        report
            .notes
            .push(format!("ignored {small} facets with fewer than 3 corners"));
    }
    finish(w, triangles, report)
}

fn finish(
    w: Welder,
    triangles: Vec<[u32; 3]>,
    mut report: LoadReport,
) -> Result<(TriMesh, LoadReport)> {
    let corners = triangles.len() * 3;
    if !triangles.is_empty() {
        report.notes.push(format!(
            "welded {corners} triangle corners into {} vertices (bit-identical positions)",
            w.positions.len()
        ));
    }
    let mesh = TriMesh::new(w.positions, triangles)?;
    Ok((mesh, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary(header: &[u8; 80], tris: &[[f32; 9]]) -> Vec<u8> {
        let mut b = header.to_vec();
        b.extend((tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend([0u8; 12]);
            for v in t {
                b.extend(v.to_le_bytes());
            }
            b.extend([0u8; 2]);
        }
        b
    }

    const TWO: [[f32; 9]; 2] = [
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0],
    ];

    #[test]
    fn binary_corners_are_welded_bit_exactly() {
        let (m, r) = parse_stl(&binary(&[b' '; 80], &TWO)).unwrap();
        assert_eq!((m.num_triangles(), m.num_vertices()), (2, 4));
        assert_eq!(m.triangles(), &[[0, 1, 2], [1, 3, 2]]);
        assert_eq!(r.format, "stl");
        // -0.0 and 0.0 differ in bits: two vertices (topology welds them, the loader does not).
        let mut t = TWO;
        t[1][7] = -0.0;
        let (m, _) = parse_stl(&binary(&[b' '; 80], &t)).unwrap();
        assert_eq!(m.num_vertices(), 5);
    }

    #[test]
    fn binary_with_a_solid_header_is_found_by_its_size() {
        let mut h = [b' '; 80];
        h[..11].copy_from_slice(b"solid part1");
        let (m, r) = parse_stl(&binary(&h, &TWO)).unwrap();
        assert_eq!(m.num_triangles(), 2);
        assert!(r.notes.iter().any(|n| n.contains("starts with 'solid'")));
    }

    #[test]
    fn ascii_matches_binary() {
        let mut s = String::from("solid t\n");
        for t in TWO {
            s += "  facet normal 0 0 1\n    outer loop\n";
            for c in t.chunks(3) {
                s += &format!("      vertex {} {} {}\n", c[0], c[1], c[2]);
            }
            s += "    endloop\n  endfacet\n";
        }
        s += "endsolid t\n";
        let (a, _) = parse_stl(s.as_bytes()).unwrap();
        let (b, _) = parse_stl(&binary(&[0; 80], &TWO)).unwrap();
        assert_eq!(a.triangles(), b.triangles());
        assert_eq!(a.positions(), b.positions());
    }

    #[test]
    fn hostile_files_are_refused_with_reasons() {
        let mut huge = binary(&[0; 80], &TWO);
        huge[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = parse_stl(&huge).unwrap_err().to_string();
        assert!(e.contains("truncated binary STL"), "{e}");
        let e = parse_stl(b"abc").unwrap_err().to_string();
        assert!(e.contains("too short"), "{e}");
        let mut nan = TWO;
        nan[1][4] = f32::NAN;
        let e = parse_stl(&binary(&[0; 80], &nan)).unwrap_err().to_string();
        assert!(e.contains("facet 1 corner 1") && e.contains("NaN"), "{e}");
        let e = parse_stl(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 1 2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 4"), "{e}");
        let e = parse_stl(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no 'endloop'"), "{e}");
        let e = parse_stl(b"solid x\nendsolid x\n").unwrap_err().to_string();
        assert!(e.contains("no triangles"), "{e}");
    }
}
