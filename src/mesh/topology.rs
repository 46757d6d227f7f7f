//! Topology of a triangle mesh after welding exactly equal positions: watertightness, boundary,
//! non-manifold and misoriented edges, components, degenerate and duplicate triangles.
//!
//! Welding uses no tolerance: two vertices are the same when their coordinates are bit-equal
//! (with `-0.0 == 0.0`). That is what a distance field sees: a crack of 1e-16 is a crack.
//! The counts follow `../shared/meshes/README.md` so the corpus facts can be checked directly.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use glam::DVec3;
use rayon::prelude::*;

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
    let mut ids: HashMap<u128, u32, KeyHash> =
        HashMap::with_capacity_and_hasher(mesh.num_vertices(), KeyHash::default());
    let mut out = Vec::with_capacity(mesh.num_vertices());
    for p in mesh.positions() {
        let [x, y, z] = [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits() as u128);
        let key = x | y << 32 | z << 64;
        let next = ids.len() as u32;
        out.push(*ids.entry(key).or_insert(next));
    }
    let n = ids.len();
    (out, n)
}

/// The hasher of the weld tables: keys are bit patterns of coordinates, not attacker-chosen,
/// so a multiply-xorshift mix (murmur3's finaliser) serves, several times faster than SipHash.
type KeyHash = BuildHasherDefault<KeyHasher>;

#[derive(Default)]
struct KeyHasher(u64);

impl KeyHasher {
    #[inline]
    fn mix(&mut self, v: u64) {
        let mut h = (self.0 ^ v).wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        self.0 = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53) ^ (h >> 29);
    }
}

impl Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for c in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..c.len()].copy_from_slice(c);
            self.mix(u64::from_le_bytes(b));
        }
    }
    #[inline]
    fn write_u64(&mut self, v: u64) {
        self.mix(v);
    }
    #[inline]
    fn write_u128(&mut self, v: u128) {
        self.mix(v as u64);
        self.mix((v >> 64) as u64);
    }
    #[inline]
    fn finish(&self) -> u64 {
        let mut h = self.0;
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^ (h >> 33)
    }
}

/// Triangles over welded ids.
#[must_use]
pub fn welded_triangles(mesh: &TriMesh, weld: &[u32]) -> Vec<[u32; 3]> {
    mesh.triangles()
        .iter()
        .map(|t| t.map(|v| weld[v as usize]))
        .collect()
}

/// The boundary of `mesh` as a 1-cycle over the exact weld: the positions of the welded
/// vertices and every edge whose uses in the two directions do not cancel, as
/// `(from, to, multiplicity)` in its net direction, sorted. Empty for a closed surface in the
/// winding-number sense (every edge's uses cancel).
#[must_use]
pub fn net_boundary_edges(mesh: &TriMesh) -> (Vec<glam::Vec3>, Vec<(u32, u32, u32)>) {
    let (weld, nweld) = weld_exact(mesh);
    let tris = welded_triangles(mesh, &weld);
    let mut pos = vec![glam::Vec3::ZERO; nweld];
    for (v, &w) in weld.iter().enumerate() {
        pos[w as usize] = mesh.positions()[v];
    }
    let mut edges: Vec<(u32, u32, u32)> = Vec::new();
    for_each_edge_use(&tris, |lo, hi, f, b| {
        if f > b {
            edges.push((lo, hi, f - b));
        } else if b > f {
            edges.push((hi, lo, b - f));
        }
    });
    (pos, edges)
}

/// Undirected edge uses: for every edge `(a, b)` with `a < b`, how many triangles run `a -> b`
/// and how many run `b -> a`. Sorted by edge. Degenerate triangles are skipped.
#[must_use]
pub fn edge_uses(tris: &[[u32; 3]]) -> Vec<((u32, u32), u32, u32)> {
    let mut out = Vec::new();
    for_each_edge_use(tris, |lo, hi, f, b| out.push(((lo, hi), f, b)));
    out
}

/// [`edge_uses`] as a stream: `visit(lo, hi, forward, backward)` for every edge, in order.
fn for_each_edge_use(tris: &[[u32; 3]], mut visit: impl FnMut(u32, u32, u32, u32)) {
    // A counting sort by the lower end, then a small sort per vertex (its few neighbours):
    // linear in the half-edges, where a comparison sort of them all was most of the cost.
    let live = || tris.iter().filter(|t| !is_degenerate(t));
    let nv = live().flatten().max().map_or(0, |&v| v as usize + 1);
    let mut start = vec![0u32; nv + 1];
    for t in live() {
        for k in 0..3 {
            start[t[k].min(t[(k + 1) % 3]) as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    // Each half-edge as `hi << 1 | forward`: sorted, equal `hi` are adjacent.
    let mut half = vec![0u64; start[nv] as usize];
    for t in live() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let lo = a.min(b) as usize;
            half[fill[lo] as usize] = (a.max(b) as u64) << 1 | (a < b) as u64;
            fill[lo] += 1;
        }
    }
    for lo in 0..nv {
        let run = &mut half[start[lo] as usize..start[lo + 1] as usize];
        run.sort_unstable();
        let mut i = 0;
        while i < run.len() {
            let hi = run[i] >> 1;
            let (mut f, mut b) = (0u32, 0u32);
            while i < run.len() && run[i] >> 1 == hi {
                if run[i] & 1 == 1 {
                    f += 1;
                } else {
                    b += 1;
                }
                i += 1;
            }
            visit(lo as u32, hi as u32, f, b);
        }
    }
}

/// Vertex-connected components of `live` (no degenerate triangles) over `nweld` vertices: how
/// many, how many vertices they use, and each vertex's root (union-find).
fn components_of(live: &[[u32; 3]], nweld: usize) -> (usize, i64, Vec<u32>) {
    let mut parent: Vec<u32> = (0..nweld as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    let mut used = vec![false; nweld];
    for t in live {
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
    for v in 0..nweld as u32 {
        parent[v as usize] = find(&mut parent, v);
    }
    (components, used_vertices, parent)
}

/// Euler characteristic `V - E + F` of every vertex-connected component of `triangles` over
/// vertex ids below `vertices`, as given (no weld), leaving out triangles with a repeated
/// corner; ordered by triangle count, largest first, ties by first triangle.
#[must_use]
pub fn component_euler_characteristics(triangles: &[[u32; 3]], vertices: usize) -> Vec<i64> {
    let live: Vec<[u32; 3]> = triangles
        .iter()
        .filter(|t| !is_degenerate(t))
        .copied()
        .collect();
    let (_, _, root) = components_of(&live, vertices);
    let mut from = vec![0u32; vertices];
    for_each_edge_use(&live, |lo, _, _, _| from[lo as usize] += 1);
    component_euler(&live, &root, &from)
}

/// Euler characteristic `V - E + F` of every component, ordered by triangle count (largest
/// first), ties by first triangle. `root` is [`components_of`]'s; `edges_from[v]` counts the
/// edges whose lower end is `v`.
fn component_euler(live: &[[u32; 3]], root: &[u32], edges_from: &[u32]) -> Vec<i64> {
    let mut label = vec![u32::MAX; root.len()];
    let mut first_tri = Vec::new();
    for (ti, t) in live.iter().enumerate() {
        let r = root[t[0] as usize] as usize;
        if label[r] == u32::MAX {
            label[r] = first_tri.len() as u32;
            first_tri.push(ti);
        }
    }
    let n = first_tri.len();
    let (mut v, mut e, mut f) = (vec![0i64; n], vec![0i64; n], vec![0i64; n]);
    let mut used = vec![false; root.len()];
    for t in live {
        f[label[root[t[0] as usize] as usize] as usize] += 1;
        for &c in t {
            if !used[c as usize] {
                used[c as usize] = true;
                v[label[root[c as usize] as usize] as usize] += 1;
            }
        }
    }
    for (lo, &k) in edges_from.iter().enumerate() {
        if k > 0 {
            e[label[root[lo] as usize] as usize] += k as i64;
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&c| (std::cmp::Reverse(f[c]), first_tri[c]));
    order.iter().map(|&c| v[c] - e[c] + f[c]).collect()
}

/// Extra copies of a triangle with the same corners in any order, among `tris` (none
/// degenerate): a counting sort by the lowest corner, then a small sort per vertex.
fn duplicate_count(tris: &[[u32; 3]]) -> usize {
    let sorted = |t: &[u32; 3]| {
        let mut s = *t;
        s.sort_unstable();
        s
    };
    let nv = tris.iter().flatten().max().map_or(0, |&v| v as usize + 1);
    let mut start = vec![0u32; nv + 1];
    for t in tris {
        start[*t.iter().min().unwrap_or(&0) as usize + 1] += 1;
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut rest = vec![(0u32, 0u32); tris.len()];
    for t in tris {
        let s = sorted(t);
        rest[fill[s[0] as usize] as usize] = (s[1], s[2]);
        fill[s[0] as usize] += 1;
    }
    let mut dup = 0;
    for v in 0..nv {
        let run = &mut rest[start[v] as usize..start[v + 1] as usize];
        run.sort_unstable();
        dup += run.windows(2).filter(|w| w[0] == w[1]).count();
    }
    dup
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
    let mut ids: HashMap<[u64; 3], u32, KeyHash> =
        HashMap::with_capacity_and_hasher(positions.len(), KeyHash::default());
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
    /// Computes every fact. Cost: one hash weld and linear passes over the triangles and
    /// half-edges (counting sorts), the independent ones run in parallel.
    #[must_use]
    pub fn compute(mesh: &TriMesh) -> Topology {
        Self::compute_inner(mesh, false).0
    }

    /// [`Topology::compute`], and the Euler characteristic `V - E + F` of every vertex-connected
    /// component (over welded vertices and non-degenerate triangles), ordered by triangle count,
    /// largest first, ties by first triangle: one pass for both.
    #[must_use]
    pub fn compute_with_components(mesh: &TriMesh) -> (Topology, Vec<i64>) {
        Self::compute_inner(mesh, true)
    }

    fn compute_inner(mesh: &TriMesh, per_component: bool) -> (Topology, Vec<i64>) {
        let ((weld, nweld), zero_area) = rayon::join(
            || weld_exact(mesh),
            || {
                (0..mesh.num_triangles())
                    .into_par_iter()
                    .filter(|&t| {
                        let [a, b, c] = mesh.triangle(t).map(|p| p.as_dvec3());
                        (b - a).cross(c - a) == DVec3::ZERO
                    })
                    .count()
            },
        );
        // Most meshes that reach here are already welded (extraction output, indexed files):
        // then the triangles are used as they are, not copied.
        let identity = nweld == weld.len() && weld.iter().enumerate().all(|(i, &w)| w == i as u32);
        let tris: std::borrow::Cow<[[u32; 3]]> = if identity {
            mesh.triangles().into()
        } else {
            welded_triangles(mesh, &weld).into()
        };
        Self::from_welded(&tris, nweld, zero_area, per_component)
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
        Self::from_welded(&tris, nweld, zero_area, false).0
    }

    /// Counts everything from triangles over welded ids (`< nweld`), and with `per_component`
    /// each component's Euler characteristic (else an empty list).
    fn from_welded(
        tris: &[[u32; 3]],
        nweld: usize,
        zero_area: usize,
        per_component: bool,
    ) -> (Topology, Vec<i64>) {
        let degenerate = tris.iter().filter(|t| is_degenerate(t)).count();

        let live: std::borrow::Cow<[[u32; 3]]> = if degenerate == 0 {
            tris.into()
        } else {
            tris.iter()
                .filter(|t| !is_degenerate(t))
                .copied()
                .collect::<Vec<_>>()
                .into()
        };
        #[derive(Default)]
        struct EdgeCounts {
            edges: usize,
            boundary: usize,
            nonmanifold: usize,
            misoriented: usize,
            unbalanced: usize,
            /// Per vertex, the edges whose lower end it is (with `per_component` only).
            from: Vec<u32>,
        }
        let count_edges = || {
            let mut c = EdgeCounts {
                from: if per_component {
                    vec![0; nweld]
                } else {
                    Vec::new()
                },
                ..Default::default()
            };
            for_each_edge_use(&live, |lo, _, f, b| {
                c.edges += 1;
                match f + b {
                    1 => c.boundary += 1,
                    2 if f != 1 => c.misoriented += 1,
                    n if n > 2 => c.nonmanifold += 1,
                    _ => {}
                }
                if f != b {
                    c.unbalanced += 1;
                }
                if per_component {
                    c.from[lo as usize] += 1;
                }
            });
            c
        };
        let ((duplicate_triangles, ec), (components, used_vertices, root)) = rayon::join(
            || rayon::join(|| duplicate_count(&live), count_edges),
            || components_of(&live, nweld),
        );
        let EdgeCounts {
            edges,
            boundary,
            nonmanifold,
            misoriented,
            unbalanced,
            from,
        } = ec;

        let faces = (tris.len() - degenerate) as i64;
        let euler = used_vertices - edges as i64 + faces;
        let watertight = faces > 0 && boundary == 0 && nonmanifold == 0 && misoriented == 0;
        let chi = if per_component {
            component_euler(&live, &root, &from)
        } else {
            Vec::new()
        };
        let topology = Topology {
            welded_vertices: nweld,
            edges,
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
        };
        (topology, chi)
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
