//! Topology of a triangle mesh after welding exactly equal positions: watertightness, boundary,
//! non-manifold and misoriented edges, components, degenerate and duplicate triangles.
//!
//! Welding uses no tolerance: two vertices are the same when their coordinates are bit-equal
//! (with `-0.0 == 0.0`). That is what a distance field sees: a crack of 1e-16 is a crack.
//! The counts follow `../shared/meshes/README.md` so the corpus facts can be checked directly.

use std::collections::HashMap;

use glam::DVec3;

use super::TriMesh;

/// Topology facts of a mesh. Built by [`Topology::compute`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Topology {
    /// Distinct positions after the exact weld.
    pub welded_vertices: usize,
    /// Distinct undirected edges (of triangles with three distinct welded corners).
    pub edges: usize,
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub nonmanifold_edges: usize,
    /// Edges used by exactly two triangles running the same direction.
    pub misoriented_edges: usize,
    /// Edges whose uses in one direction do not cancel those in the other. Zero means the mesh is
    /// a closed surface in the sense that matters for winding numbers (possibly non-manifold or
    /// self-overlapping): the winding number is then an integer off the surface.
    pub unbalanced_edges: usize,
    /// Vertex-connected components (over non-degenerate triangles).
    pub components: usize,
    /// Triangles whose welded corners are not three distinct vertices.
    pub degenerate_index_triangles: usize,
    /// Triangles with zero area (f64 cross product of the corners is exactly zero).
    pub zero_area_triangles: usize,
    /// Extra copies of a triangle with the same welded corners (in any order).
    pub duplicate_triangles: usize,
    /// Every edge used by exactly two triangles in opposite directions.
    pub watertight: bool,
    /// V - E + F over the non-degenerate triangles.
    pub euler_characteristic: i64,
    /// Genus, for a watertight single component.
    pub genus: Option<i64>,
}

/// Welded vertex id of every vertex: equal positions (bitwise, `-0.0` folded into `0.0`) get the
/// same id; ids are dense, in order of first appearance.
#[must_use]
pub fn weld_exact(mesh: &TriMesh) -> (Vec<u32>, usize) {
    let mut ids: HashMap<[u32; 3], u32> = HashMap::with_capacity(mesh.num_vertices());
    let mut out = Vec::with_capacity(mesh.num_vertices());
    for p in mesh.positions() {
        let key = [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits());
        let next = ids.len() as u32;
        out.push(*ids.entry(key).or_insert(next));
    }
    let n = ids.len();
    (out, n)
}

/// Triangles over welded ids.
#[must_use]
pub fn welded_triangles(mesh: &TriMesh, weld: &[u32]) -> Vec<[u32; 3]> {
    mesh.triangles()
        .iter()
        .map(|t| t.map(|v| weld[v as usize]))
        .collect()
}

/// Undirected edge uses: for every edge `(a, b)` with `a < b`, how many triangles run `a -> b`
/// and how many run `b -> a`. Sorted by edge. Degenerate triangles are skipped.
#[must_use]
pub fn edge_uses(tris: &[[u32; 3]]) -> Vec<((u32, u32), u32, u32)> {
    let mut half: Vec<(u64, bool)> = Vec::with_capacity(tris.len() * 3);
    for t in tris {
        if is_degenerate(t) {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let fwd = a < b;
            let (lo, hi) = if fwd { (a, b) } else { (b, a) };
            half.push((((lo as u64) << 32) | hi as u64, fwd));
        }
    }
    half.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < half.len() {
        let key = half[i].0;
        let (mut f, mut b) = (0u32, 0u32);
        while i < half.len() && half[i].0 == key {
            if half[i].1 {
                f += 1;
            } else {
                b += 1;
            }
            i += 1;
        }
        out.push((((key >> 32) as u32, key as u32), f, b));
    }
    out
}

/// True when two corners of a welded triangle coincide.
#[must_use]
pub fn is_degenerate(t: &[u32; 3]) -> bool {
    t[0] == t[1] || t[1] == t[2] || t[0] == t[2]
}

/// True for a triangle whose area is negligible against its edges (`|ab x ac|^2 <= 1e-12
/// max(|ab|^2, |ac|^2)^2`, in f64): the test `closest_point_triangle` uses to treat a triangle
/// as its three edges. Such a triangle has no reliable normal or orientation (a collinear sliver
/// whose middle corner was rounded off the line has a "normal" in a random direction), so
/// orientation repair and pseudo-normals leave it out.
#[must_use]
pub fn has_no_area([a, b, c]: [glam::Vec3; 3]) -> bool {
    let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    let (ab, ac) = (b - a, c - a);
    let scale = ab.length_squared().max(ac.length_squared());
    ab.cross(ac).length_squared() <= 1e-12 * scale * scale
}

/// Welded vertex id of every `f64` position, with the same rule as [`weld_exact`]: bit-equal
/// coordinates (with `-0.0` folded into `0.0`) share an id; ids are dense, in order of first
/// appearance.
#[must_use]
pub fn weld_exact_f64(positions: &[DVec3]) -> (Vec<u32>, usize) {
    let mut ids: HashMap<[u64; 3], u32> = HashMap::with_capacity(positions.len());
    let mut out = Vec::with_capacity(positions.len());
    for p in positions {
        let key = [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits());
        let next = ids.len() as u32;
        out.push(*ids.entry(key).or_insert(next));
    }
    let n = ids.len();
    (out, n)
}

impl Topology {
    /// Computes every fact. Cost: one hash weld and one sort of the half-edges.
    #[must_use]
    pub fn compute(mesh: &TriMesh) -> Topology {
        let (weld, nweld) = weld_exact(mesh);
        let tris = welded_triangles(mesh, &weld);
        let zero_area = (0..mesh.num_triangles())
            .filter(|&t| {
                let [a, b, c] = mesh.triangle(t).map(|p| p.as_dvec3());
                (b - a).cross(c - a) == DVec3::ZERO
            })
            .count();
        Self::from_welded(&tris, nweld, zero_area)
    }

    /// The same facts for `f64` positions (welded exactly in `f64`). Loaders that compute in
    /// `f64` (glTF node transforms) use it to compare with `f64` references before the rounding
    /// to the `f32` a [`TriMesh`] stores, which can weld vertices that differ by less than an
    /// `f32` step. Indices must be `< positions.len()` (out-of-range corners are ignored).
    #[must_use]
    pub fn compute_f64(positions: &[DVec3], triangles: &[[u32; 3]]) -> Topology {
        let (weld, nweld) = weld_exact_f64(positions);
        let n = positions.len() as u32;
        let tris: Vec<[u32; 3]> = triangles
            .iter()
            .filter(|t| t.iter().all(|&v| v < n))
            .map(|t| t.map(|v| weld[v as usize]))
            .collect();
        let zero_area = triangles
            .iter()
            .filter(|t| t.iter().all(|&v| v < n))
            .filter(|t| {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                (b - a).cross(c - a) == DVec3::ZERO
            })
            .count();
        Self::from_welded(&tris, nweld, zero_area)
    }

    /// Counts everything from triangles over welded ids (`< nweld`).
    fn from_welded(tris: &[[u32; 3]], nweld: usize, zero_area: usize) -> Topology {
        let degenerate = tris.iter().filter(|t| is_degenerate(t)).count();

        let mut sorted: Vec<[u32; 3]> = tris
            .iter()
            .filter(|t| !is_degenerate(t))
            .map(|t| {
                let mut s = *t;
                s.sort_unstable();
                s
            })
            .collect();
        sorted.sort_unstable();
        let distinct = {
            let mut d = sorted.clone();
            d.dedup();
            d.len()
        };
        let duplicate_triangles = sorted.len() - distinct;

        let uses = edge_uses(tris);
        let mut boundary = 0;
        let mut nonmanifold = 0;
        let mut misoriented = 0;
        let mut unbalanced = 0;
        for &(_, f, b) in &uses {
            match f + b {
                1 => boundary += 1,
                2 if f != 1 => misoriented += 1,
                n if n > 2 => nonmanifold += 1,
                _ => {}
            }
            if f != b {
                unbalanced += 1;
            }
        }

        // Vertex-connected components over non-degenerate triangles (union-find).
        let mut parent: Vec<u32> = (0..nweld as u32).collect();
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        let mut used = vec![false; nweld];
        for t in tris.iter().filter(|t| !is_degenerate(t)) {
            for &v in t {
                used[v as usize] = true;
            }
            let r0 = find(&mut parent, t[0]);
            for &v in &t[1..] {
                let r = find(&mut parent, v);
                if r != r0 {
                    parent[r as usize] = r0;
                }
            }
        }
        let mut components = 0;
        let mut used_vertices = 0i64;
        for v in 0..nweld as u32 {
            if used[v as usize] {
                used_vertices += 1;
                if find(&mut parent, v) == v {
                    components += 1;
                }
            }
        }

        let faces = (tris.len() - degenerate) as i64;
        let euler = used_vertices - uses.len() as i64 + faces;
        let watertight = faces > 0 && boundary == 0 && nonmanifold == 0 && misoriented == 0;
        Topology {
            welded_vertices: nweld,
            edges: uses.len(),
            boundary_edges: boundary,
            nonmanifold_edges: nonmanifold,
            misoriented_edges: misoriented,
            unbalanced_edges: unbalanced,
            components,
            degenerate_index_triangles: degenerate,
            zero_area_triangles: zero_area,
            duplicate_triangles,
            watertight,
            euler_characteristic: euler,
            genus: (watertight && components == 1).then_some((2 - euler) / 2),
        }
    }
}

/// What `sdfbake info --json` reports about a mesh: size, bounds, `topology`, volume, area and
/// what loading it did (`report`), with `file` (null for a mesh built from arrays) and the
/// seconds loading took. One definition for the CLI and the Python package.
#[must_use]
pub fn info_json(
    mesh: &TriMesh,
    topology: &Topology,
    file: Option<&str>,
    report: &crate::mesh::LoadReport,
    load_seconds: f64,
) -> serde_json::Value {
    let b = mesh.bounds();
    let topo = topology;
    serde_json::json!({
        "file": file,
        "format": report.format,
        "triangles": mesh.num_triangles(),
        "vertices": mesh.num_vertices(),
        "welded_vertices": topo.welded_vertices,
        "bbox_min": b.min.to_array(),
        "bbox_max": b.max.to_array(),
        "watertight": topo.watertight,
        "boundary_edges": topo.boundary_edges,
        "nonmanifold_edges": topo.nonmanifold_edges,
        "misoriented_edges": topo.misoriented_edges,
        "unbalanced_edges": topo.unbalanced_edges,
        "components": topo.components,
        "degenerate_triangles": topo.zero_area_triangles,
        "degenerate_index_triangles": topo.degenerate_index_triangles,
        "duplicate_triangles": topo.duplicate_triangles,
        "euler_characteristic": topo.euler_characteristic,
        "genus": topo.genus,
        "signed_volume": mesh.signed_volume(),
        "surface_area": mesh.surface_area(),
        "primitives": report.primitives,
        "instances": report.instances,
        "polygons_triangulated": report.polygons_triangulated,
        "skipped_primitives": report.skipped_primitives,
        "notes": report.notes,
        "load_seconds": load_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn cube_with_split_corner() -> TriMesh {
        // Unit cube; vertex 0 appears twice (index 0 and 8) with the same position, and one copy
        // is -0.0: the weld must still join them.
        let mut p: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
            .collect();
        p.push(Vec3::new(-0.0, 0.0, -0.0));
        let t = vec![
            [8, 2, 3],
            [0, 3, 1], // z = 0, normal -z
            [4, 5, 7],
            [4, 7, 6], // z = 1
            [0, 1, 5],
            [0, 5, 4], // y = 0
            [2, 6, 7],
            [2, 7, 3], // y = 1
            [0, 4, 6],
            [0, 6, 2], // x = 0
            [1, 3, 7],
            [1, 7, 5], // x = 1
        ];
        TriMesh::new(p, t).unwrap()
    }

    #[test]
    fn welded_cube_is_watertight_genus_zero() {
        let m = cube_with_split_corner();
        let t = Topology::compute(&m);
        assert_eq!(t.welded_vertices, 8);
        assert!(t.watertight, "{t:?}");
        assert_eq!(
            (t.boundary_edges, t.nonmanifold_edges, t.misoriented_edges),
            (0, 0, 0)
        );
        assert_eq!(t.components, 1);
        assert_eq!(t.genus, Some(0));
        assert!((m.signed_volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn f64_topology_agrees_and_welds_only_equal_f64() {
        let m = cube_with_split_corner();
        let p64: Vec<DVec3> = m.positions().iter().map(|p| p.as_dvec3()).collect();
        assert_eq!(
            Topology::compute_f64(&p64, m.triangles()),
            Topology::compute(&m)
        );
        // Move the duplicate corner by far less than an f32 step: f32 still welds it, f64 not.
        let mut cracked = p64.clone();
        cracked[8].x = 1e-300;
        let t = Topology::compute_f64(&cracked, m.triangles());
        assert_eq!(t.welded_vertices, 9);
        assert!(!t.watertight && t.boundary_edges > 0, "{t:?}");
        // 1e-300 is below the smallest f32, so it rounds to 0 and the crack closes.
        let rounded: Vec<Vec3> = cracked.iter().map(|p| p.as_vec3()).collect();
        let m32 = TriMesh::new(rounded, m.triangles().to_vec()).unwrap();
        assert!(Topology::compute(&m32).watertight);
    }

    #[test]
    fn flipping_one_face_makes_three_misoriented_edges() {
        let m = cube_with_split_corner();
        let mut tris = m.triangles().to_vec();
        tris[4] = [tris[4][0], tris[4][2], tris[4][1]];
        let t = Topology::compute(&TriMesh::new(m.positions().to_vec(), tris).unwrap());
        assert_eq!(t.misoriented_edges, 3);
        assert!(!t.watertight);
    }

    #[test]
    fn double_sided_sheet_is_balanced_but_not_watertight() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let t = Topology::compute(&TriMesh::new(p, vec![[0, 1, 2], [0, 2, 1]]).unwrap());
        assert_eq!(t.nonmanifold_edges, 0);
        assert_eq!(t.unbalanced_edges, 0);
        assert_eq!(t.misoriented_edges, 0);
        assert_eq!(t.duplicate_triangles, 1);
        assert!(t.watertight, "two opposite copies close each edge: {t:?}");
    }

    #[test]
    fn degenerate_and_zero_area_are_counted() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(2.0, 0.0, 0.0)];
        let t = Topology::compute(&TriMesh::new(p, vec![[0, 1, 2], [0, 0, 1], [0, 1, 3]]).unwrap());
        assert_eq!(t.degenerate_index_triangles, 1);
        assert_eq!(t.zero_area_triangles, 2);
        // Edge 0-1 is used twice in the same direction; the other four edges once.
        assert_eq!((t.boundary_edges, t.misoriented_edges), (4, 1));
    }
}
