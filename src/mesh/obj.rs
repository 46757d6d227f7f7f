//! Wavefront OBJ loading through `tobj`.
//!
//! Every `o`/`g`/material group becomes part of one mesh (tobj renumbers vertices per group, so
//! indices are offset while flattening). Polygons are triangulated here by ear clipping in their
//! best-fit plane, which is right for concave polygons where tobj's fan is not. Points (`p`) and
//! lines (`l`) carry no area: they are counted in the [`LoadReport`] and dropped. Materials are
//! never read (geometry only), so a missing `.mtl` is not an error. Bytes that are not UTF-8
//! (Latin-1 comments and names are common) are replaced rather than refused.
//!
//! tobj only ever sees the geometry ([`geometry_only`]): texture coordinates, normals and vertex
//! colours are removed before parsing. sdfbake never uses them, and tobj's handling of them is
//! where hostile files hurt: a face index such as `1/99999999999999999` overflows its `vt * 2`
//! (a panic with overflow checks, a wrong index without), and a file where only some vertices
//! carry colours is refused as "colour index out of bounds" although its geometry is fine.

use std::io::Cursor;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::{LoadReport, TriMesh};
use crate::error::{Error, Result};

/// Loads an OBJ file into one world-space mesh.
pub fn load_obj(path: &Path) -> Result<(TriMesh, LoadReport)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_obj(&bytes).map_err(|e| e.with_path(path))
}

/// Parses OBJ text (the path in errors is `<memory>`).
pub fn parse_obj(bytes: &[u8]) -> Result<(TriMesh, LoadReport)> {
    let text = String::from_utf8_lossy(bytes);
    let mut report = LoadReport {
        format: "obj".into(),
        ..LoadReport::default()
    };
    let (geometry, points, lines) = geometry_and_counts(&text);
    report.skipped_primitives = points + lines;
    if points + lines > 0 {
        report.notes.push(format!(
            "ignored {points} point and {lines} line elements (no surface)"
        ));
    }

    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };
    // Geometry only: every material library is reported as empty, so none is opened.
    let (models, _materials) =
        tobj::load_obj_buf(&mut Cursor::new(geometry.as_bytes()), &options, |_| {
            Ok((Vec::new(), Default::default()))
        })
        .map_err(|e| describe_tobj_error(e, &text))?;

    let mut positions: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut small_polygons = 0usize;
    for model in &models {
        let m = &model.mesh;
        let offset = positions.len() as u32;
        positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        let local = &positions[offset as usize..];
        if m.face_arities.is_empty() {
            for f in m.indices.chunks_exact(3) {
                triangles.push([f[0] + offset, f[1] + offset, f[2] + offset]);
                report.primitives += 1;
            }
        } else {
            let mut start = 0usize;
            for &arity in &m.face_arities {
                let face = &m.indices[start..start + arity as usize];
                start += arity as usize;
                report.primitives += 1;
                match face.len() {
                    0..=2 => small_polygons += 1,
                    3 => triangles.push([face[0] + offset, face[1] + offset, face[2] + offset]),
                    _ => {
                        report.polygons_triangulated += 1;
                        for [a, b, c] in triangulate_polygon(local, face) {
                            triangles.push([a + offset, b + offset, c + offset]);
                        }
                    }
                }
            }
        }
    }
    if small_polygons > 0 {
        report.skipped_primitives += small_polygons;
        report.notes.push(format!(
            "ignored {small_polygons} faces with fewer than 3 corners"
        ));
    }
    let mesh = TriMesh::new(positions, triangles)?;
    Ok((mesh, report))
}

/// The OBJ text with only what a mesh needs, line for line (so line numbers still match the
/// file): `vt`, `vn` and `vp` lines become empty, `v` lines lose their vertex colours (three
/// values after x y z; a single weight `w` is kept), and every face, line and point element
/// keeps only the position index of each corner (`7/3/2` becomes `7`). Text with nothing to
/// remove comes back as it is.
#[must_use]
pub fn geometry_only(text: &str) -> String {
    geometry_and_counts(text).0.into_owned()
}

/// Texts longer than this are prepared in halves side by side.
const SPLIT_ABOVE: usize = 1 << 20;

/// [`geometry_only`] and the counts of `p` and `l` element lines (which tobj drops silently
/// when told to ignore them), in one pass over the text, its halves side by side (split after
/// a newline, so both see whole lines). Text that is geometry already ([`is_geometry`]: most
/// scans) is passed on as it is: copying armadillo's 4 MB line by line took 12 to 20 ms.
fn geometry_and_counts(text: &str) -> (std::borrow::Cow<'_, str>, usize, usize) {
    if is_geometry(text, SPLIT_ABOVE) {
        return (std::borrow::Cow::Borrowed(text), 0, 0);
    }
    let (g, points, lines) = geometry_and_counts_above(text, SPLIT_ABOVE);
    (std::borrow::Cow::Owned(g), points, lines)
}

/// Whether [`geometry_only`] would keep every line's words as they are (it may only change
/// the spaces between them and the line ends, which tobj splits away): no texture coordinate,
/// normal or parameter line, no point or line element, no vertex with a colour and no face
/// corner with more than a position. Halves side by side above `split_above` bytes.
fn is_geometry(text: &str, split_above: usize) -> bool {
    let mid = text.len() / 2;
    if text.len() > split_above
        && let Some(nl) = text.as_bytes()[mid..].iter().position(|&b| b == b'\n')
        && mid + nl + 1 < text.len()
    {
        let (a, b) = text.split_at(mid + nl + 1);
        let (x, y) = rayon::join(
            || is_geometry(a, split_above),
            || is_geometry(b, split_above),
        );
        return x && y;
    }
    text.lines().all(|line| {
        // A point or line element (what the preparation counts) begins with the word `p` or
        // `l`: refused below with the rest.
        let mut words = line.split_whitespace();
        match words.next() {
            Some("vt" | "vn" | "vp" | "p" | "l") => false,
            Some("v") => words.count() != 6,
            Some("f") => !line.contains('/'),
            _ => true,
        }
    })
}

/// [`geometry_and_counts`] splitting texts longer than `split_above`.
fn geometry_and_counts_above(text: &str, split_above: usize) -> (String, usize, usize) {
    // Bytes, not `str` slicing: the middle need not be a character boundary (a newline is).
    // Both halves non-empty: a newline only at the very end splits nothing.
    let mid = text.len() / 2;
    if text.len() > split_above
        && let Some(nl) = text.as_bytes()[mid..].iter().position(|&b| b == b'\n')
        && mid + nl + 1 < text.len()
    {
        let (a, b) = text.split_at(mid + nl + 1);
        let ((mut ga, pa, la), (gb, pb, lb)) = rayon::join(
            || geometry_and_counts_above(a, split_above),
            || geometry_and_counts_above(b, split_above),
        );
        ga.push_str(&gb);
        return (ga, pa + pb, la + lb);
    }
    let mut out = String::with_capacity(text.len());
    let (mut points, mut lines) = (0, 0);
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with("p ") || t.starts_with("p\t") {
            points += 1;
        } else if t.starts_with("l ") || t.starts_with("l\t") {
            lines += 1;
        }
        let mut words = line.split_whitespace();
        match words.next() {
            Some("vt" | "vn" | "vp") => {}
            Some("v") => {
                // x y z, or x y z w; x y z r g b loses its colour; anything else is left for
                // tobj to refuse.
                let keep = match words.clone().count() {
                    6 => 3,
                    n => n,
                };
                out.push('v');
                for w in words.take(keep) {
                    out.push(' ');
                    out.push_str(w);
                }
            }
            Some(head @ ("f" | "l" | "p")) => {
                out.push_str(head);
                for w in words {
                    out.push(' ');
                    // A corner without a position (`/2/3`) is passed on whole for tobj to refuse.
                    match w.split('/').next() {
                        Some(v) if !v.is_empty() => out.push_str(v),
                        _ => out.push_str(w),
                    }
                }
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    (out, points, lines)
}

/// Turns a tobj error (which carries no line number) into a message that points at the line,
/// found by a second, cheap scan that only runs on failure.
fn describe_tobj_error(e: tobj::LoadError, text: &str) -> Error {
    use tobj::LoadError as L;
    let find = |pred: &dyn Fn(&str, usize) -> bool| -> Option<(usize, String)> {
        let mut nv = 0usize;
        for (no, line) in text.lines().enumerate() {
            let t = line.trim();
            if t.starts_with("v ") || t.starts_with("v\t") {
                nv += 1;
            }
            if pred(t, nv) {
                return Some((no + 1, t.chars().take(80).collect()));
            }
        }
        None
    };
    let at = |hit: Option<(usize, String)>| match hit {
        Some((no, l)) => format!(" (line {no}: '{l}')"),
        None => String::new(),
    };
    match e {
        L::FaceVertexOutOfBounds => {
            let hit = find(&|t, nv| {
                t.starts_with("f ")
                    && t.split_whitespace().skip(1).any(|tok| {
                        let v = tok.split('/').next().unwrap_or("");
                        match v.parse::<i64>() {
                            Ok(i) if i > 0 => i as usize > nv,
                            Ok(i) if i < 0 => i.unsigned_abs() > nv as u64,
                            _ => true,
                        }
                    })
            });
            Error::invalid_mesh(
                "<memory>",
                format!("a face uses a vertex index that does not exist{}", at(hit)),
            )
        }
        L::PositionParseError => {
            let hit = find(&|t, _| {
                (t.starts_with("v ") || t.starts_with("v\t"))
                    && t.split_whitespace()
                        .skip(1)
                        .take(3)
                        .filter(|s| s.parse::<f32>().is_ok())
                        .count()
                        < 3
            });
            Error::parse(
                "<memory>",
                format!("a vertex position is not three numbers{}", at(hit)),
            )
        }
        L::FaceParseError => {
            // tobj's rule: every corner is up to three '/'-separated integers, the first
            // present, each fitting an isize.
            let hit = find(&|t, _| {
                (t.starts_with("f ") || t.starts_with("l ") || t.starts_with("f\t"))
                    && t.split_whitespace().skip(1).any(|tok| {
                        let parts: Vec<&str> = tok.split('/').collect();
                        parts.len() > 3
                            || parts
                                .iter()
                                .any(|p| !p.is_empty() && p.parse::<isize>().is_err())
                    })
            });
            Error::parse(
                "<memory>",
                format!(
                    "a face corner is not a vertex index (up to three '/'-separated integers){}",
                    at(hit)
                ),
            )
        }
        other => Error::parse("<memory>", format!("OBJ parser: {other}")),
    }
}

/// Triangulates one polygon (indices into `positions`) by ear clipping in the plane of its
/// Newell normal. Always returns `n - 2` triangles, the fan from corner 0 when that is valid; if no ear can be found (self-overlapping or
/// degenerate polygon) the rest is fanned, which is what other tools do with such input.
#[must_use]
pub fn triangulate_polygon(positions: &[Vec3], face: &[u32]) -> Vec<[u32; 3]> {
    let n = face.len();
    let p3: Vec<Vec3> = face.iter().map(|&i| positions[i as usize]).collect();
    let mut normal = Vec3::ZERO;
    for i in 0..n {
        let a = p3[i];
        let b = p3[(i + 1) % n];
        normal += Vec3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    let mut out = Vec::with_capacity(n - 2);
    let Some(nrm) = normal.try_normalize() else {
        fan(face, &mut out);
        return out;
    };
    let u = nrm.any_orthonormal_vector();
    let v = nrm.cross(u);
    let centroid = p3.iter().copied().sum::<Vec3>() / n as f32;
    let p2: Vec<Vec2> = p3
        .iter()
        .map(|&p| Vec2::new((p - centroid).dot(u), (p - centroid).dot(v)))
        .collect();
    let cross = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp_dot(b - o);
    let mut ring: Vec<usize> = (0..n).collect();
    while ring.len() > 3 {
        let m = ring.len();
        let mut clipped = false;
        // Trying corner 1 first, then 2, ... makes the result the fan (0, k, k+1) whenever the fan
        // is valid (every convex polygon), so convex input triangulates like every other tool.
        for k in (1..m).chain(0..1) {
            let (ia, ib, ic) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
            let (a, b, c) = (p2[ia], p2[ib], p2[ic]);
            if cross(a, b, c) <= 0.0 {
                continue; // reflex or flat corner: not an ear
            }
            let blocked = ring.iter().any(|&j| {
                j != ia
                    && j != ib
                    && j != ic
                    && cross(a, b, p2[j]) >= 0.0
                    && cross(b, c, p2[j]) >= 0.0
                    && cross(c, a, p2[j]) >= 0.0
            });
            if !blocked {
                out.push([face[ia], face[ib], face[ic]]);
                ring.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            let rest: Vec<u32> = ring.iter().map(|&j| face[j]).collect();
            fan(&rest, &mut out);
            return out;
        }
    }
    out.push([face[ring[0]], face[ring[1]], face[ring[2]]]);
    out
}

fn fan(face: &[u32], out: &mut Vec<[u32; 3]>) {
    for k in 1..face.len() - 1 {
        out.push([face[0], face[k], face[k + 1]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text prepared in halves (down to pieces of a few lines) is the text prepared whole:
    /// every split falls after a newline, whatever character sits at the middle.
    #[test]
    fn halves_prepare_as_the_whole_text() {
        let mut text = String::new();
        for i in 0..200 {
            text.push_str(&format!(
                "v {i} 0.5 -1 0.1 0.2 0.3\r\nvt 0.1 0.2\n# caf\u{e9} \u{1F600}\n"
            ));
            text.push_str(&format!(
                "vn 0 0 1\nf {}/1/1 {}//2 {}\np 1\nl 1 2\n",
                i + 1,
                i + 2,
                i + 3
            ));
        }
        text.push_str("f 1 2 3\n");
        // A long last line: the only newline after its text's middle ends the text.
        text.push_str(&"# long".repeat(400));
        text.push('\n');
        let whole = geometry_and_counts_above(&text, usize::MAX);
        assert_eq!((whole.1, whole.2), (200, 200));
        for split in [16, 61, 100, 1000] {
            assert_eq!(
                geometry_and_counts_above(&text, split),
                whole,
                "split above {split}"
            );
        }
    }

    /// Text taken as geometry already is what the preparation makes of it, word for word on
    /// every line (tobj splits the spaces away), with no points or lines to count; each thing
    /// the preparation removes makes the text not geometry. Whole and in halves alike.
    #[test]
    fn text_passed_on_as_it_is_reads_as_its_prepared_geometry() {
        let words = |t: &str| -> Vec<Vec<String>> {
            t.lines()
                .map(|l| l.split_whitespace().map(str::to_owned).collect())
                .collect()
        };
        let plain = "# a scan\r\nmtllib x.mtl\no part\nv 0 0 0\nv\t1  0 0 1\nv 0 1 0\n\
                     usemtl m\ns off\nf 1 2 3\nf  3 2 1 \ng\nv 2 2 2 \u{a0}\n";
        let mut text = String::new();
        for _ in 0..50 {
            text.push_str(plain);
        }
        for split in [usize::MAX, 64, 500] {
            assert!(is_geometry(&text, split), "split above {split}");
        }
        let (g, points, lines) = geometry_and_counts_above(&text, usize::MAX);
        assert_eq!((points, lines), (0, 0));
        assert_eq!(words(&g), words(&text));
        for extra in [
            "vt 0.5 0.5\n",
            "vn 0 0 1\n",
            "vp 0.5\n",
            "v 0 0 0 1 0 0\n",
            "f 1/1 2/2 3/3\n",
            "f 1//1 2//2 3//3\n",
            "p 1\n",
            "l 1 2\n",
            "  l\t1 2\n",
        ] {
            let mut t = text.clone();
            let at = t.len() / 3 * 2;
            let at = at + t[at..].find('\n').unwrap() + 1;
            t.insert_str(at, extra);
            for split in [usize::MAX, 64] {
                assert!(!is_geometry(&t, split), "{extra:?}, split above {split}");
            }
        }
        // And the corpus's OBJ files, where present: prepared or passed on, the same words.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
        let Ok(entries) = std::fs::read_dir(&dir) else {
            eprintln!("skipped the corpus part: {} is missing", dir.display());
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "obj") {
                let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned();
                if is_geometry(&text, SPLIT_ABOVE) {
                    let (g, points, lines) = geometry_and_counts_above(&text, SPLIT_ABOVE);
                    assert_eq!((points, lines), (0, 0), "{}", p.display());
                    assert_eq!(words(&g), words(&text), "{}", p.display());
                }
            }
        }
    }

    #[test]
    fn groups_are_flattened_with_offsets() {
        let src =
            b"o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 4 5 6\n";
        let (m, r) = parse_obj(src).unwrap();
        assert_eq!(m.num_triangles(), 2);
        assert_eq!(m.triangle(1)[0], Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(r.primitives, 2);
    }

    #[test]
    fn points_and_lines_are_counted_not_triangulated() {
        let src = b"v 0 0 0\nv 1 0 0\nv 0 1 0\np 1\nl 1 2\nf 1 2 3\n";
        let (m, r) = parse_obj(src).unwrap();
        assert_eq!(m.num_triangles(), 1);
        assert_eq!(r.skipped_primitives, 2);
    }

    #[test]
    fn concave_polygon_is_ear_clipped_not_fanned() {
        // An arrow-head (concave at vertex 3): a fan from vertex 1 would leave the polygon.
        let src = b"v 0 0 0\nv 2 1 0\nv 0 2 0\nv 1 1 0\nf 1 2 3 4\n";
        let (m, r) = parse_obj(src).unwrap();
        assert_eq!(r.polygons_triangulated, 1);
        assert_eq!(m.num_triangles(), 2);
        // Both triangles keep the polygon's orientation (+z) and together cover its area, 1.
        let mut area = 0.0;
        for t in 0..2 {
            let [a, b, c] = m.triangle(t);
            let z = (b - a).cross(c - a).z;
            assert!(z > 0.0, "triangle {t} flipped");
            area += 0.5 * z;
        }
        assert!((area - 1.0).abs() < 1e-6, "area {area}");
    }

    #[test]
    fn bad_index_names_the_line() {
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap_err();
        assert!(matches!(e, Error::InvalidMesh { .. }), "{e}");
        assert!(e.to_string().contains("line 4"), "{e}");
    }

    #[test]
    fn nan_vertex_is_refused() {
        let e = parse_obj(b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap_err();
        assert!(e.to_string().contains("vertex 1 has a NaN"), "{e}");
    }

    #[test]
    fn empty_file_has_no_triangles() {
        let e = parse_obj(b"").unwrap_err();
        assert!(matches!(e, Error::InvalidMesh { .. }));
    }

    #[test]
    fn huge_texcoord_and_normal_indices_do_not_overflow_the_parser() {
        // Found by tests/suite/fuzz_loaders.rs: tobj computed `vt * 2` and `vn * 3` unchecked.
        for f in [
            "f 1/99999999999999999 2/1 3/1",
            "f 1//4611686018427387904 2//1 3//1",
            "f 1/-9223372036854775807/1 2 3",
        ] {
            let src = format!("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n{f}\n");
            let (m, _) = parse_obj(src.as_bytes()).unwrap();
            assert_eq!(m.num_triangles(), 1, "{f}");
        }
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999\n").unwrap_err();
        assert!(matches!(e, Error::InvalidMesh { .. }), "{e}");
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 /2/3 2\n").unwrap_err();
        assert!(e.to_string().contains("line 4"), "{e}");
    }

    #[test]
    fn unparsable_and_extreme_face_indices_name_the_line() {
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n").unwrap_err();
        assert!(e.to_string().contains("line 4"), "{e}");
        // The error path's own scan once negated i64::MIN (an overflow panic in debug builds).
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -9223372036854775808\n").unwrap_err();
        assert!(matches!(e, Error::InvalidMesh { .. }), "{e}");
        assert!(e.to_string().contains("line 4"), "{e}");
    }

    #[test]
    fn vertex_colours_on_some_vertices_do_not_refuse_the_file() {
        // tobj refused this as "colour index out of bounds": only vertex 1 has a colour.
        let src = b"v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1 2\nf 1 2 3\nf 1 2 4\n";
        let (m, _) = parse_obj(src).unwrap();
        assert_eq!(m.num_triangles(), 2);
        // The weight w of `v x y z w` still divides.
        assert_eq!(m.triangle(1)[2], Vec3::new(0.0, 0.0, 0.5));
    }

    #[test]
    fn non_utf8_bytes_do_not_stop_the_load() {
        let mut src = b"# caf\xe9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec();
        src.extend_from_slice(b"g \xff\xfe\n");
        assert_eq!(parse_obj(&src).unwrap().0.num_triangles(), 1);
    }
}
