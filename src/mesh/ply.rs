//! PLY loading: `ascii`, `binary_little_endian` and `binary_big_endian`, vertex positions and
//! polygon faces, everything else skipped.
//!
//! The format is Greg Turk's (Stanford, 1994; the header grammar as in Paul Bourke's "PLY -
//! Polygon File Format" page): a text header of `element NAME COUNT` lines, each followed by its
//! `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME` lines, then the elements'
//! data in order. Read here: `x`, `y`, `z` of the `vertex` element (any numeric type) and the
//! `vertex_indices` (or `vertex_index`) list of the `face` element (any integer types).
//! Polygons are triangulated by the OBJ loader's ear clipping; faces with fewer than three
//! corners are counted and skipped. Other elements (edges, materials, ...) and properties
//! (normals, colours, texture coordinates) are parsed over and dropped. Indices are kept as
//! written (no weld), as for OBJ.
//!
//! No count from the header is believed before the data is there: a binary element's declared
//! count times its smallest possible size is checked against the bytes left before anything is
//! reserved, and every list length against the bytes left before it is read.

use std::path::Path;

use glam::Vec3;

use super::obj::triangulate_polygon;
use super::{LoadReport, TriMesh};
use crate::error::{Error, Result};

/// Loads a PLY file.
pub fn load_ply(path: &Path) -> Result<(TriMesh, LoadReport)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_ply(&bytes).map_err(|e| e.with_path(path))
}

fn bad(detail: impl Into<String>) -> Error {
    Error::parse("<memory>", detail)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// A scalar property type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_int(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

impl Element {
    /// Fewest bytes one binary element can take (a list at least its count).
    fn min_binary_size(&self) -> u64 {
        self.props
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(s) => s.size() as u64,
                Kind::List { count, .. } => count.size() as u64,
            })
            .sum()
    }
}

/// The header: encoding, elements, and where the data starts.
struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    data_start: usize,
}

fn parse_header(bytes: &[u8]) -> Result<Header> {
    let magic_len = if bytes.starts_with(b"ply\n") {
        4
    } else if bytes.starts_with(b"ply\r\n") {
        5
    } else {
        let head: Vec<String> = bytes.iter().take(4).map(|b| format!("{b:02x}")).collect();
        return Err(bad(format!(
            "not a PLY file: it starts with bytes [{}], not the line 'ply'",
            head.join(" ")
        )));
    };
    let mut at = magic_len;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut ln = 1usize;
    loop {
        ln += 1;
        let Some(nl) = bytes[at..].iter().position(|&b| b == b'\n') else {
            return Err(bad("truncated PLY header: no 'end_header' line"));
        };
        let raw = &bytes[at..at + nl];
        at += nl + 1;
        let line = String::from_utf8_lossy(raw);
        let mut tok = line.split_ascii_whitespace();
        let Some(word) = tok.next() else { continue };
        let err = |what: String| bad(format!("header line {ln}: {what}"));
        match word {
            "end_header" => break,
            "comment" | "obj_info" => {}
            "format" => {
                let e = match tok.next() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    other => {
                        return Err(err(format!(
                            "unknown format {other:?} (expected ascii, binary_little_endian or \
                             binary_big_endian)"
                        )));
                    }
                };
                if !tok.next().is_some_and(|v| v.starts_with("1.")) {
                    return Err(err("only PLY version 1.x is read".into()));
                }
                encoding = Some(e);
            }
            "element" => {
                let (Some(name), Some(count)) = (tok.next(), tok.next()) else {
                    return Err(err("'element' needs a name and a count".into()));
                };
                let count = count
                    .parse::<u64>()
                    .map_err(|_| err(format!("element count '{count}' is not a number")))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            "property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(err("'property' before any 'element'".into()));
                };
                let ty = |s: Option<&str>| {
                    s.and_then(Scalar::parse)
                        .ok_or_else(|| err(format!("unknown property type {s:?}")))
                };
                let kind = match tok.next() {
                    Some("list") => {
                        let count = ty(tok.next())?;
                        let item = ty(tok.next())?;
                        if !count.is_int() {
                            return Err(err(format!(
                                "a list count must be an integer type, not {count:?}"
                            )));
                        }
                        Kind::List { count, item }
                    }
                    t => Kind::Scalar(ty(t)?),
                };
                let Some(name) = tok.next() else {
                    return Err(err("'property' without a name".into()));
                };
                el.props.push(Property {
                    name: name.to_string(),
                    kind,
                });
            }
            other => {
                let shown: String = other.chars().take(40).collect();
                return Err(err(format!("unknown header keyword '{shown}'")));
            }
        }
    }
    let Some(encoding) = encoding else {
        return Err(bad("the PLY header has no 'format' line"));
    };
    Ok(Header {
        encoding,
        elements,
        data_start: at,
    })
}

/// A source of values: ASCII tokens or binary numbers of either byte order.
struct Data<'a> {
    bytes: &'a [u8],
    at: usize,
    encoding: Encoding,
}

impl Data<'_> {
    fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// The next value, as `f64` (every PLY type converts exactly).
    fn value(&mut self, ty: Scalar, what: &dyn Fn() -> String) -> Result<f64> {
        if self.encoding == Encoding::Ascii {
            let rest = &self.bytes[self.at..];
            let start = rest
                .iter()
                .position(|b| !b.is_ascii_whitespace())
                .ok_or_else(|| bad(format!("truncated PLY data: {} is missing", what())))?;
            let len = rest[start..]
                .iter()
                .position(|b| b.is_ascii_whitespace())
                .unwrap_or(rest.len() - start);
            let tok = &rest[start..start + len];
            self.at += start + len;
            let text = String::from_utf8_lossy(tok);
            let v = if ty.is_int() {
                text.parse::<i64>().map(|v| v as f64).ok()
            } else {
                text.parse::<f64>().ok()
            };
            let shown: String = text.chars().take(40).collect();
            return v.ok_or_else(|| bad(format!("{}: '{shown}' is not a {ty:?}", what())));
        }
        let n = ty.size();
        let Some(b) = self.bytes.get(self.at..self.at + n) else {
            return Err(bad(format!("truncated PLY data: {} is missing", what())));
        };
        self.at += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.encoding == Encoding::Big {
            a[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => f64::from(a[0] as i8),
            Scalar::U8 => f64::from(a[0]),
            Scalar::I16 => f64::from(i16::from_le_bytes([a[0], a[1]])),
            Scalar::U16 => f64::from(u16::from_le_bytes([a[0], a[1]])),
            Scalar::I32 => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::U32 => f64::from(u32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::F32 => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }
}

/// Parses PLY bytes (the path in errors is `<memory>`).
pub fn parse_ply(bytes: &[u8]) -> Result<(TriMesh, LoadReport)> {
    let header = parse_header(bytes)?;
    let mut data = Data {
        bytes,
        at: header.data_start,
        encoding: header.encoding,
    };
    let mut report = LoadReport {
        format: "ply".into(),
        ..LoadReport::default()
    };
    let mut positions: Option<Vec<Vec3>> = None;
    // Faces as flat corner lists with their lengths: triangulated once all vertices are known.
    let mut corners: Vec<u32> = Vec::new();
    let mut arity: Vec<u32> = Vec::new();
    let mut faces_seen = false;
    let mut skipped_elements: Vec<String> = Vec::new();
    for el in &header.elements {
        let is_vertex = el.name == "vertex";
        let is_face = el.name == "face";
        let xyz = ["x", "y", "z"].map(|n| {
            el.props
                .iter()
                .position(|p| p.name == n && matches!(p.kind, Kind::Scalar(_)))
        });
        let list = el.props.iter().position(|p| {
            (p.name == "vertex_indices" || p.name == "vertex_index")
                && matches!(p.kind, Kind::List { item, .. } if item.is_int())
        });
        if is_vertex && positions.is_some() || is_face && faces_seen {
            return Err(bad(format!("two '{}' elements in the header", el.name)));
        }
        if is_vertex && xyz.iter().any(Option::is_none) {
            return Err(bad(
                "the 'vertex' element lacks a scalar x, y or z property",
            ));
        }
        if is_face && list.is_none() {
            return Err(bad(
                "the 'face' element has no integer 'vertex_indices' (or 'vertex_index') list",
            ));
        }
        if el.props.is_empty() {
            // Takes no bytes at all: nothing to read, however large the count.
            continue;
        }
        let min = el.min_binary_size();
        if header.encoding != Encoding::Ascii
            && el
                .count
                .checked_mul(min)
                .is_none_or(|n| n > data.left() as u64)
        {
            return Err(bad(format!(
                "truncated PLY data: {} '{}' elements of at least {min} bytes need more than \
                 the {} bytes left",
                el.count,
                el.name,
                data.left()
            )));
        }
        // In ASCII every property is at least one character and a separator.
        if header.encoding == Encoding::Ascii && el.count > data.left() as u64 / 2 + 1 {
            return Err(bad(format!(
                "truncated PLY data: {} '{}' elements cannot fit in the {} bytes left",
                el.count,
                el.name,
                data.left()
            )));
        }
        // The checks above bound the count by the data, so reserving is backed by bytes.
        let count = el.count as usize;
        let mut pos = Vec::new();
        if is_vertex {
            pos.reserve_exact(count);
        }
        let mut vals = [0f64; 3];
        for i in 0..count {
            for (pi, p) in el.props.iter().enumerate() {
                let what = || format!("{} {i} property '{}'", el.name, p.name);
                match p.kind {
                    Kind::Scalar(ty) => {
                        let v = data.value(ty, &what)?;
                        if let Some(k) = xyz.iter().position(|&x| x == Some(pi)) {
                            vals[k] = v;
                        }
                    }
                    Kind::List { count: cty, item } => {
                        let n = data.value(cty, &what)?;
                        if n < 0.0 {
                            return Err(bad(format!("{}: negative list length {n}", what())));
                        }
                        let n = n as u64;
                        let min_item = if header.encoding == Encoding::Ascii {
                            2
                        } else {
                            item.size() as u64
                        };
                        if n.saturating_mul(min_item) > data.left() as u64 + 1 {
                            return Err(bad(format!(
                                "truncated PLY data: {} declares {n} items, more than the {} \
                                 bytes left hold",
                                what(),
                                data.left()
                            )));
                        }
                        let take = is_face && Some(pi) == list;
                        for k in 0..n {
                            let v = data.value(item, &|| format!("{} item {k}", what()))?;
                            if take {
                                if v < 0.0 || v > f64::from(u32::MAX) {
                                    return Err(Error::invalid_mesh(
                                        "<memory>",
                                        format!("face {i} corner {k} has the vertex index {v}"),
                                    ));
                                }
                                corners.push(v as u32);
                            }
                        }
                        if take {
                            arity.push(n as u32);
                        }
                    }
                }
            }
            if is_vertex {
                let p = Vec3::new(vals[0] as f32, vals[1] as f32, vals[2] as f32);
                pos.push(p);
            }
        }
        if is_vertex {
            positions = Some(pos);
        } else if is_face {
            faces_seen = true;
        } else if el.count > 0 {
            skipped_elements.push(format!("{} '{}'", el.count, el.name));
        }
    }
    let positions = positions.ok_or_else(|| bad("the PLY file has no 'vertex' element"))?;
    if data.left() > 0 && header.encoding != Encoding::Ascii {
        report.notes.push(format!(
            "ignored {} bytes after the elements the header declares",
            data.left()
        ));
    }
    if !skipped_elements.is_empty() {
        report.notes.push(format!(
            "ignored elements without triangles: {}",
            skipped_elements.join(", ")
        ));
    }

    let nv = positions.len();
    let mut triangles = Vec::new();
    let mut start = 0usize;
    let mut small = 0usize;
    for (f, &n) in arity.iter().enumerate() {
        let face = &corners[start..start + n as usize];
        start += n as usize;
        report.primitives += 1;
        // Checked before triangulating: the ear clipper indexes positions.
        if let Some(&v) = face.iter().find(|&&v| v as usize >= nv) {
            return Err(Error::invalid_mesh(
                "<memory>",
                format!("face {f} uses vertex {v}, but there are only {nv} vertices"),
            ));
        }
        match face.len() {
            0..=2 => small += 1,
            3 => triangles.push([face[0], face[1], face[2]]),
            _ => {
                report.polygons_triangulated += 1;
                triangles.extend(triangulate_polygon(&positions, face));
            }
        }
    }
    if small > 0 {
        report.skipped_primitives = small;
        report
            .notes
            .push(format!("ignored {small} faces with fewer than 3 corners"));
    }
    let mesh = TriMesh::new(positions, triangles)?;
    Ok((mesh, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE_ASCII: &str = "ply\nformat ascii 1.0\ncomment made by hand\n\
        element vertex 5\nproperty float x\nproperty float y\nproperty float z\n\
        property uchar red\nelement face 2\nproperty list uchar int vertex_indices\n\
        property int flags\nelement edge 1\nproperty int vertex1\nproperty int vertex2\n\
        end_header\n0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n9 9 9 5\n4 0 1 2 3 7\n2 0 1 0\n0 1\n";

    #[test]
    fn ascii_quads_are_triangulated_and_extras_skipped() {
        let (m, r) = parse_ply(SQUARE_ASCII.as_bytes()).unwrap();
        assert_eq!(m.num_vertices(), 5);
        assert_eq!(m.triangles(), &[[0, 1, 2], [0, 2, 3]]);
        assert_eq!((r.primitives, r.polygons_triangulated), (2, 1));
        assert_eq!(r.skipped_primitives, 1);
        assert!(
            r.notes.iter().any(|n| n.contains("1 'edge'")),
            "{:?}",
            r.notes
        );
    }

    /// The same mesh in binary, the given byte order, with other types.
    fn binary(big: bool) -> Vec<u8> {
        let order = if big { "big" } else { "little" };
        let mut b = format!(
            "ply\r\nformat binary_{order}_endian 1.0\nelement vertex 4\nproperty double x\n\
             property int16 y\nproperty float z\nelement face 1\n\
             property list ushort uint vertex_index\nend_header\n"
        )
        .into_bytes();
        let put = |b: &mut Vec<u8>, le: &[u8]| {
            let mut v = le.to_vec();
            if big {
                v.reverse();
            }
            b.extend(v);
        };
        for (x, y) in [(0.0f64, 0i16), (1.0, 0), (1.0, 1), (0.0, 1)] {
            put(&mut b, &x.to_le_bytes());
            put(&mut b, &y.to_le_bytes());
            put(&mut b, &0f32.to_le_bytes());
        }
        put(&mut b, &4u16.to_le_bytes());
        for i in 0..4u32 {
            put(&mut b, &i.to_le_bytes());
        }
        b
    }

    #[test]
    fn both_binary_orders_match_ascii() {
        let (a, _) = parse_ply(SQUARE_ASCII.as_bytes()).unwrap();
        for big in [false, true] {
            let (m, _) = parse_ply(&binary(big)).unwrap();
            assert_eq!(m.triangles(), a.triangles());
            assert_eq!(m.positions(), &a.positions()[..4]);
        }
    }

    #[test]
    fn hostile_files_are_refused_with_reasons() {
        let e = |b: &[u8]| parse_ply(b).unwrap_err().to_string();
        assert!(e(b"solid").contains("not a PLY file"));
        assert!(e(b"ply\nformat ascii 1.0\n").contains("no 'end_header'"));
        let orig = binary(false);
        let cut = orig.windows(10).position(|w| w == b"end_header").unwrap();
        let head = String::from_utf8(orig[..cut].to_vec()).unwrap();
        let mut huge = head.replace("vertex 4", "vertex 4000000000").into_bytes();
        huge.extend(&orig[cut..]);
        let h = e(&huge);
        assert!(h.contains("truncated PLY data"), "{h}");
        let bad_index = SQUARE_ASCII.replace("4 0 1 2 3 7", "4 0 1 2 30 7");
        assert!(e(bad_index.as_bytes()).contains("face 0 uses vertex 30"));
        let nan = SQUARE_ASCII.replace("1 1 0 3", "1 nan 0 3");
        assert!(e(nan.as_bytes()).contains("NaN"), "{}", e(nan.as_bytes()));
        let neg = SQUARE_ASCII.replace("4 0 1 2 3 7", "4 0 -1 2 3 7");
        assert!(e(neg.as_bytes()).contains("face 0 corner 1"));
        let cut = &SQUARE_ASCII[..SQUARE_ASCII.len() - 12];
        assert!(
            e(cut.as_bytes()).contains("truncated PLY data"),
            "{}",
            e(cut.as_bytes())
        );
    }
}
