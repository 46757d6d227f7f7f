//! Orientation repair before signing: make every consistently connected patch agree with
//! itself, then point closed (or nearly closed) patches outward.
//!
//! The winding number is only a good inside test if triangles face outward. Real meshes break
//! that in two ways: whole parts inside out (a scan exported with inward normals, like the
//! corpus horse), and scattered flipped faces. The repair:
//!
//! 1. Weld exactly equal positions and walk triangles across *manifold* edges (used by exactly
//!    two triangles). Crossing an edge whose two uses run the same direction flips the
//!    neighbour, so each patch becomes consistent. The walk never crosses boundary or
//!    non-manifold edges, where "consistent" has no meaning.
//! 2. Within each patch, keep the orientation most of its triangles already had (a few stray
//!    faces get fixed, the author's choice otherwise stands).
//! 3. If the patch encloses volume it is turned to enclose it positively: always for a closed
//!    patch (every edge manifold and inside the patch), and for an open one when its signed
//!    volume is at least a tenth of that of a sphere of the same area (a scan with a few holes,
//!    a teapot without a bottom). Flat or sheet-like open patches keep their orientation: they
//!    have no inside to point away from.
//!
//! Double-sided sheets (every face present twice, once each way, like the corpus chair) enclose
//! no volume, so nothing is turned; their winding number is 0 everywhere and they bake as
//! all-outside: an unsigned distance field of the sheets.

use super::TriMesh;
use super::topology::{has_no_area, is_degenerate, weld_exact, welded_triangles};
use rayon::slice::ParallelSliceMut;

/// What [`orient_outward`] did.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct OrientReport {
    /// Edge-connected patches found.
    pub patches: usize,
    /// Patches that are closed surfaces on their own.
    pub closed_patches: usize,
    /// Triangles whose winding was reversed.
    pub flipped_triangles: usize,
    /// Patches that were turned inside out as a whole (inverted parts).
    pub inverted_patches: usize,
}

/// Returns the mesh with consistent, outward orientation per patch (see the module docs), and
/// what changed. Positions and triangle order are kept; only windings change.
#[must_use]
pub fn orient_outward(mesh: &TriMesh) -> (TriMesh, OrientReport) {
    let (weld, _) = weld_exact(mesh);
    let tris = welded_triangles(mesh, &weld);
    let nt = tris.len();
    // Triangles without area have no orientation to repair and must not count as uses of their
    // edges: a sliver [a, midpoint, b] lying on a real edge made that edge non-manifold (three
    // uses), which cut the walk there, split a closed mesh into open pieces and turned some of
    // them over. The threshold is the closest-point kernels' own test for degeneracy.
    let flat: Vec<bool> = (0..nt)
        .map(|t| is_degenerate(&tris[t]) || has_no_area(mesh.triangle(t)))
        .collect();

    // Half-edges sorted by undirected edge: every edge's uses are one contiguous run.
    let mut half: Vec<(u64, u32)> = Vec::with_capacity(nt * 3);
    for (t, tri) in tris.iter().enumerate() {
        if flat[t] {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let key = ((a.min(b) as u64) << 32) | a.max(b) as u64;
            half.push((key, (t * 3 + k) as u32));
        }
    }
    half.par_sort_unstable();
    // For each half-edge id (t * 3 + k): the run [lo, hi) of its edge in `half`.
    let mut run = vec![(0u32, 0u32); nt * 3];
    let mut i = 0;
    while i < half.len() {
        let mut j = i;
        while j < half.len() && half[j].0 == half[i].0 {
            j += 1;
        }
        for e in &half[i..j] {
            run[e.1 as usize] = (i as u32, j as u32);
        }
        i = j;
    }

    let mut patch = vec![u32::MAX; nt];
    let mut flip = vec![false; nt];
    let mut report = OrientReport::default();
    let mut out_tris = mesh.triangles().to_vec();
    let mut queue = Vec::new();
    for seed in 0..nt {
        if patch[seed] != u32::MAX {
            continue;
        }
        let pid = report.patches as u32;
        report.patches += 1;
        patch[seed] = pid;
        queue.clear();
        queue.push(seed as u32);
        let mut members = vec![seed as u32];
        let mut closed = !flat[seed];
        while let Some(t) = queue.pop() {
            let tri = tris[t as usize];
            if flat[t as usize] {
                continue;
            }
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let (lo, hi) = run[t as usize * 3 + k];
                if hi - lo != 2 {
                    closed = false;
                    continue;
                }
                let me = t * 3 + k as u32;
                let other_half = if half[lo as usize].1 == me {
                    half[lo as usize + 1].1
                } else {
                    half[lo as usize].1
                };
                let (other, ok) = (other_half / 3, (other_half % 3) as usize);
                let ot = tris[other as usize];
                let other_fwd = ot[ok] < ot[(ok + 1) % 3];
                let my_fwd = a < b;
                // Consistent neighbours run the shared edge in opposite directions.
                let consistent = my_fwd != other_fwd;
                let want = flip[t as usize] ^ !consistent;
                if patch[other as usize] == u32::MAX {
                    patch[other as usize] = pid;
                    flip[other as usize] = want;
                    members.push(other);
                    queue.push(other);
                }
            }
        }
        if flat[seed] {
            // A triangle without area is a patch of its own with nothing to orient.
            continue;
        }
        // Keep the majority orientation.
        let flipped = members.iter().filter(|&&t| flip[t as usize]).count();
        let invert_flags = flipped * 2 > members.len();
        if invert_flags {
            for &t in &members {
                flip[t as usize] = !flip[t as usize];
            }
        }
        // Signed volume (about the patch's own centroid) after the flags.
        let mut centroid = glam::DVec3::ZERO;
        for &t in &members {
            let [a, b, c] = mesh.triangle(t as usize).map(|p| p.as_dvec3());
            centroid += a + b + c;
        }
        centroid /= (3 * members.len()) as f64;
        let (mut vol, mut area) = (0.0f64, 0.0f64);
        for &t in &members {
            let [a, b, c] = mesh.triangle(t as usize).map(|p| p.as_dvec3() - centroid);
            let v = a.dot(b.cross(c)) / 6.0;
            vol += if flip[t as usize] { -v } else { v };
            area += 0.5 * (b - a).cross(c - a).length();
        }
        let sphere_volume = area.powf(1.5) / (6.0 * std::f64::consts::PI.sqrt());
        let encloses = closed || vol.abs() >= 0.1 * sphere_volume;
        if closed {
            report.closed_patches += 1;
        }
        if encloses && vol < 0.0 {
            report.inverted_patches += 1;
            for &t in &members {
                flip[t as usize] = !flip[t as usize];
            }
        }
        for &t in &members {
            if flip[t as usize] {
                let [a, b, c] = out_tris[t as usize];
                out_tris[t as usize] = [a, c, b];
                report.flipped_triangles += 1;
            }
        }
    }
    let repaired = TriMesh::new(mesh.positions().to_vec(), out_tris)
        .expect("same positions and indices as a valid mesh");
    (repaired, report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    use crate::mesh::test_octahedron as octahedron;

    #[test]
    fn inverted_closed_mesh_is_turned_outward() {
        let inv = octahedron().flipped();
        let (fixed, r) = orient_outward(&inv);
        assert!(fixed.signed_volume() > 0.0);
        assert_eq!(
            (
                r.patches,
                r.closed_patches,
                r.inverted_patches,
                r.flipped_triangles
            ),
            (1, 1, 1, 8)
        );
    }

    #[test]
    fn scattered_flipped_faces_are_repaired() {
        let m = octahedron();
        let mut t = m.triangles().to_vec();
        for i in [1, 6] {
            t[i] = [t[i][0], t[i][2], t[i][1]];
        }
        let (fixed, r) = orient_outward(&TriMesh::new(m.positions().to_vec(), t).unwrap());
        assert_eq!(fixed.triangles(), m.triangles());
        assert_eq!(r.flipped_triangles, 2);
        assert_eq!(crate::mesh::Topology::compute(&fixed).misoriented_edges, 0);
    }

    #[test]
    fn slivers_on_edges_do_not_split_or_turn_a_closed_mesh() {
        // A collinear triangle along every edge of vertex 4 (through the edge's midpoint):
        // they once made those edges non-manifold, so the octahedron fell into open pieces.
        let m = octahedron();
        let mut p = m.positions().to_vec();
        let mut t = m.triangles().to_vec();
        for v in [0u32, 1, 2, 3] {
            p.push((p[v as usize] + p[4]) * 0.5);
            t.push([v, (p.len() - 1) as u32, 4]);
        }
        let (fixed, r) = orient_outward(&TriMesh::new(p, t.clone()).unwrap());
        assert_eq!(fixed.triangles(), &t[..]);
        assert_eq!((r.flipped_triangles, r.inverted_patches), (0, 0));
        assert_eq!((r.patches, r.closed_patches), (5, 1));
        // Inverted, the octahedron is still turned as one closed part; the slivers stay.
        let inv: Vec<[u32; 3]> = t
            .iter()
            .enumerate()
            .map(|(k, &[a, b, c])| if k < 8 { [a, c, b] } else { [a, b, c] })
            .collect();
        let (fixed, r) = orient_outward(&TriMesh::new(fixed.positions().to_vec(), inv).unwrap());
        assert_eq!(fixed.triangles(), &t[..]);
        assert_eq!((r.inverted_patches, r.flipped_triangles), (1, 8));
    }

    #[test]
    fn outward_mesh_is_left_alone_and_double_sided_sheet_too() {
        let m = octahedron();
        let (same, r) = orient_outward(&m);
        assert_eq!(same.triangles(), m.triangles());
        assert_eq!(r.flipped_triangles, 0);
        let sheet = TriMesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            vec![[0, 1, 2], [0, 2, 1]],
        )
        .unwrap();
        let (s2, r2) = orient_outward(&sheet);
        // The two copies are each other's manifold neighbour on every edge: one patch, closed,
        // with zero volume, so nothing to turn.
        assert_eq!(s2.triangles(), sheet.triangles());
        assert_eq!(r2.inverted_patches, 0);
    }
}
