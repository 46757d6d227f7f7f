//! The sign policy and the exact signed distance field of a mesh, [`MeshSdf`].
//!
//! Magnitude is always the exact unsigned distance (closest point over the BVH). The sign is
//! chosen by [`SignMethod`]; the default, [`SignMethod::FastWinding`], is the generalized
//! winding number: inside where `w > 0.5`. The distance is never scaled by the winding number
//! (libigl's signed distance does, which distorts magnitudes by up to 2.4x).
//!
//! Before signing, [`crate::mesh::orient::orient_outward`] repairs orientation (consistent per
//! patch, closed parts outward), so inverted meshes and stray flipped faces come out right.

use std::str::FromStr;

use glam::Vec3;
use rayon::prelude::*;

use super::bvh::{MeshBvh, tree_over};
use super::closest_point_mesh::{MeshClosest, QueryScratch};
use super::closest_point_triangle::{Feature, closest_point_triangle};
use super::packet::{LANES, PackedTri, PacketScratch, PointPacket};
use super::winding_number::{CutPlan, FastWinding, winding_number_exact};
use crate::aabb::Aabb;
use crate::bake::caps::Caps;
use crate::error::{Error, Result};
use crate::mesh::orient::{OrientReport, orient_outward};
use crate::mesh::topology::{has_no_area, weld_exact, welded_triangles};
use crate::mesh::{Topology, TriMesh};
use crate::sdf::Sdf;

/// How the inside/outside decision is made; the magnitude is always the exact unsigned distance.
///
/// What each costs and how often it is wrong is measured, not estimated: BENCHMARKS.md,
/// *Sign methods* and *Queries*, has the figures with machine and date (`cargo bench --bench
/// sign` and `--bench query`). "Wrong" there is the share of points whose sign differs from the
/// exact winding number.
///
/// | method | cost | fails on |
/// | --- | --- | --- |
/// | `Winding` | O(triangles) per evaluation: for oracles and small meshes | nothing: the definition |
/// | `FastWinding` | about a closest-point query (closed meshes); more on open ones | only where `w` itself is fractional (the mesh leaves inside undecided) |
/// | `PseudoNormal` | free once the closest point is known | holes, overlaps, double-sided sheets |
/// | `RayParity` | three scanline casts | holes, overlapping parts |
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum SignMethod {
    /// Exact generalized winding number (Jacobson, Kavan and Sorkine-Hornung 2013), `w > 0.5`:
    /// the reference the others are measured against, right by definition for open,
    /// overlapping, non-manifold and double-sided meshes. Cost O(triangles) per evaluation. On
    /// closed meshes, batch queries evaluate it once per 32 points and propagate between them,
    /// and bakes once per free-space region; on open meshes every point pays it, so it is for
    /// small meshes and oracles there.
    Winding,
    /// Hierarchical winding number (Barill et al. 2018, order 2, beta 2), `w > 0.5`. The default.
    /// Its sign differs from [`SignMethod::Winding`] only where the exact `w` is itself
    /// fractional (between 0.25 and 0.75 on the corpus), i.e. where the mesh leaves the inside
    /// undecided; never on the closed, inverted, overlapping and double-sided corpus meshes. On
    /// closed meshes [`MeshSdf::query_batch`] evaluates it only to anchor and check runs of
    /// points in Morton order and propagates the (integer) winding number between neighbours by
    /// watertight segment crossings; on open meshes every query point is evaluated, several
    /// times the closest-point cost on CAD meshes with long thin triangles and big assemblies
    /// (bakes sign such meshes by regions of the mesh closed with cones over its holes, or by a
    /// lattice of evaluations: `bake::sign`).
    #[default]
    FastWinding,
    /// Angle-weighted pseudo-normal at the closest feature (Baerentzen and Aanaes 2005): free once
    /// the closest point is known, the cheapest. Exact for closed, consistently oriented meshes
    /// without self-intersections or folds. Where the feature has no usable normal the fast
    /// winding number decides instead: where the normal nearly cancels (faces folded back onto
    /// each other, as at one spike of horse.obj) and where the feature belongs only to triangles
    /// without a reliable normal (zero area, or slivers whose area is rounding). Wrong near holes
    /// and on open shells, inside overlapping parts, and on double-sided sheets.
    PseudoNormal,
    /// Parity of crossings along the three axis scanlines through the point, from just
    /// outside the mesh's box (see [`MeshSdf::scanline_ray`]; the dense bake casts the same rays
    /// per grid row), majority vote. Right on closed meshes, inverted ones, and doubled sheets
    /// (crossings pair up). Wrong where rays escape through holes and where parts overlap,
    /// since a point inside two parts sees an even count.
    RayParity,
}

impl SignMethod {
    /// Every method, in documentation order.
    pub const ALL: [SignMethod; 4] = [
        SignMethod::Winding,
        SignMethod::FastWinding,
        SignMethod::PseudoNormal,
        SignMethod::RayParity,
    ];

    /// The CLI name (`winding`, `fast-winding`, `pseudo-normal`, `ray-parity`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            SignMethod::Winding => "winding",
            SignMethod::FastWinding => "fast-winding",
            SignMethod::PseudoNormal => "pseudo-normal",
            SignMethod::RayParity => "ray-parity",
        }
    }
}

impl FromStr for SignMethod {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        SignMethod::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "unknown sign method '{s}' (expected one of: winding, fast-winding, pseudo-normal, ray-parity)"
                ))
            })
    }
}

impl std::fmt::Display for SignMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Angle-weighted pseudo-normals of faces, edges and vertices (over the exact weld).
#[derive(Clone, Debug)]
pub struct PseudoNormals {
    face: Vec<Vec3>,
    edge: Vec<[Vec3; 3]>,
    vertex: Vec<[Vec3; 3]>,
}

impl PseudoNormals {
    /// Builds the normals: vertex normals weighted by incident angles, edge normals as the sum of
    /// the adjacent face normals.
    #[must_use]
    pub fn build(mesh: &TriMesh) -> PseudoNormals {
        let (weld, nweld) = weld_exact(mesh);
        let tris = welded_triangles(mesh, &weld);
        let mut vn = vec![glam::DVec3::ZERO; nweld];
        let mut vw = vec![0.0f64; nweld];
        let mut face = Vec::with_capacity(tris.len());
        let mut edge_sum: std::collections::HashMap<(u32, u32), (glam::DVec3, f64)> =
            Default::default();
        for (t, tri) in tris.iter().enumerate() {
            let corners32 = mesh.triangle(t);
            let [a, b, c] = corners32.map(|p| p.as_dvec3());
            // A triangle without area has no normal: it adds nothing to its edges and corners
            // (see `is_inside` for points whose closest feature is only its own).
            let n = if has_no_reliable_normal(corners32) {
                glam::DVec3::ZERO
            } else {
                (b - a).cross(c - a).normalize_or_zero()
            };
            face.push(n.as_vec3());
            let corners = [a, b, c];
            for k in 0..3 {
                let p = corners[k];
                let e1 = (corners[(k + 1) % 3] - p).normalize_or_zero();
                let e2 = (corners[(k + 2) % 3] - p).normalize_or_zero();
                let angle = e1.dot(e2).clamp(-1.0, 1.0).acos();
                vn[tri[k] as usize] += angle * n;
                vw[tri[k] as usize] += angle;
                let (u, v) = (tri[k], tri[(k + 1) % 3]);
                let e = edge_sum.entry((u.min(v), u.max(v))).or_default();
                e.0 += n;
                e.1 += 1.0;
            }
        }
        // A normal that nearly cancels (faces folded back onto each other, as at the corpus
        // horse's spikes) points anywhere: it is stored as zero, and the sign falls back to the
        // winding number there.
        let keep = |n: glam::DVec3, weight: f64| {
            if n.length() > DEGENERATE_NORMAL * weight {
                n.as_vec3()
            } else {
                Vec3::ZERO
            }
        };
        let edge = tris
            .iter()
            .map(|tri| {
                [0, 1, 2].map(|k| {
                    let (u, v) = (tri[k], tri[(k + 1) % 3]);
                    let (n, w) = edge_sum[&(u.min(v), u.max(v))];
                    keep(n, w)
                })
            })
            .collect();
        let vertex = tris
            .iter()
            .map(|tri| tri.map(|v| keep(vn[v as usize], vw[v as usize])))
            .collect();
        PseudoNormals { face, edge, vertex }
    }

    /// The pseudo-normal of a closest-point feature; `None` where it is degenerate (the
    /// feature's faces nearly cancel, or a zero-area face).
    #[must_use]
    #[inline]
    pub fn normal(&self, triangle: u32, feature: Feature) -> Option<Vec3> {
        let t = triangle as usize;
        let n = match feature {
            Feature::Face => self.face[t],
            Feature::Edge(i) => self.edge[t][i as usize],
            Feature::Vertex(i) => self.vertex[t][i as usize],
        };
        (n != Vec3::ZERO).then_some(n)
    }
}

/// True when the triangle's normal says nothing about the surface: no area by
/// [`has_no_area`]'s relative test, or a width (twice the area over the longest edge) within a
/// few f32 roundings of its coordinates. The second case is a collinear sliver whose middle
/// corner was rounded off the line: its area is tiny but not zero, relative to its edges it can
/// be far above `has_no_area`'s threshold when the edges are short against the coordinates
/// (a sliver on a 0.15-long edge at 50 from the origin), and its normal points anywhere in
/// the plane across the edge. Counted in the edge and vertex pseudo-normals, it turned them
/// around and put outside points inside (issue 13).
#[must_use]
pub fn has_no_reliable_normal(corners: [Vec3; 3]) -> bool {
    if has_no_area(corners) {
        return true;
    }
    let [a, b, c] = corners.map(|p| p.as_dvec3());
    let longest = (b - a).length().max((c - a).length()).max((c - b).length());
    let width = (b - a).cross(c - a).length() / longest;
    let scale = corners
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0f32, f32::max);
    width <= SLIVER_ROUNDINGS * f64::from(f32::EPSILON) * f64::from(scale)
}

/// Widths up to this many f32 epsilons of the coordinates' magnitude count as rounding.
const SLIVER_ROUNDINGS: f64 = 8.0;

/// A pseudo-normal shorter than this fraction of its weight (the angle sum of a vertex, the face
/// count of an edge) is treated as degenerate.
const DEGENERATE_NORMAL: f64 = 0.05;

/// How a [`MeshSdf`] was prepared.
#[derive(Clone, Copy, Debug)]
pub struct SignOptions {
    /// The sign method.
    pub method: SignMethod,
    /// Repair orientation first (see [`crate::mesh::orient`]). On by default; turn off only for
    /// meshes known to be outward, to keep the author's orientation exactly.
    pub repair_orientation: bool,
}

impl Default for SignOptions {
    fn default() -> Self {
        SignOptions {
            method: SignMethod::FastWinding,
            repair_orientation: true,
        }
    }
}

/// The exact signed distance field of a triangle mesh: exact unsigned distance, sign by the
/// chosen [`SignMethod`]. **Exact** (up to f32 rounding) wherever the sign is right.
#[derive(Clone, Debug)]
pub struct MeshSdf {
    mesh: TriMesh,
    bvh: MeshBvh,
    packed: Vec<PackedTri>,
    /// The winding tree: the cut one, or, where nothing is long enough to cut or the cut is
    /// deferred ([`MeshSdf::for_bake`]), the mesh tree's. Empty until first use where only the
    /// capped paths are expected to sign (deferred, an open mesh with caps, the fast winding
    /// number): they count mesh plus caps by crossings and need no winding tree of the mesh.
    fast: std::sync::OnceLock<FastWinding>,
    /// A deferred cut tree, once [`MeshSdf::prepare_winding_numbers`] built it (`None` inside:
    /// nothing to cut).
    cut: std::sync::OnceLock<Option<FastWinding>>,
    /// The caps of an open mesh (built beside the mesh tree for the fast winding number, else
    /// on first use; `None` inside: closed, or nothing to cap).
    caps: std::sync::OnceLock<Option<Caps>>,
    /// Whether batch queries sign with the caps ([`MeshSdf::query_caps`]).
    query_caps: std::sync::OnceLock<bool>,
    /// Whether the cut was deferred, and which triangles the repair reversed (empty: none),
    /// to plan it from the mesh as given, exactly as the full preparation does.
    deferred: Option<Vec<bool>>,
    pseudo: Option<PseudoNormals>,
    method: SignMethod,
    orient: OrientReport,
    topology: Topology,
    bounds: Aabb,
}

impl MeshSdf {
    /// Prepares `mesh` for queries with `method` (orientation repair on).
    #[must_use]
    pub fn new(mesh: &TriMesh, method: SignMethod) -> MeshSdf {
        MeshSdf::with_options(
            mesh,
            SignOptions {
                method,
                ..SignOptions::default()
            },
        )
    }

    /// Prepares `mesh` with explicit options.
    #[must_use]
    pub fn with_options(mesh: &TriMesh, options: SignOptions) -> MeshSdf {
        prepare_beside(
            mesh,
            mesh.bounds(),
            options,
            Defer::Nothing,
            true,
            |_, _| (),
        )
        .0
    }

    /// [`MeshSdf::with_options`] for a grid bake or a one-shot batch query, which evaluate few
    /// winding numbers on most paths (one per free-space region of a closed mesh, or of an
    /// open mesh with its caps; a batch query, one per run of 32 points): the cut winding tree, the longest part of a CAD mesh's preparation (on
    /// 2CylinderEngine.glb 0.3 s of 0.35 s), waits until a sign pass that evaluates many asks
    /// for it ([`MeshSdf::prepare_winding_numbers`]). Until then fast winding numbers use the
    /// mesh tree's expansion: the same accuracy, slower only near long triangles.
    #[must_use]
    pub fn for_bake(mesh: &TriMesh, options: SignOptions) -> MeshSdf {
        MeshSdf::for_queries(mesh, options, u64::MAX)
    }

    /// [`MeshSdf::for_bake`] for a job of about `queries` distance queries (a grid's samples,
    /// a batch's points). Where they are fewer than half the triangles, the BVH's boxes stay
    /// axis-aligned: fitting oriented boxes costs about as much per triangle as it saves per
    /// query (2CylinderEngine.glb, 50k points: 45 ms of preparation against 20 ms of queries;
    /// the bunny, 50k points over 69k triangles, a tie). The results are the same either way.
    #[must_use]
    pub fn for_queries(mesh: &TriMesh, options: SignOptions, queries: u64) -> MeshSdf {
        let oriented = oriented_boxes_pay(mesh, queries);
        prepare_beside(
            mesh,
            mesh.bounds(),
            options,
            Defer::Cut,
            oriented,
            |_, _| (),
        )
        .0
    }

    /// [`MeshSdf::for_queries`] for a narrow-band bake
    /// ([`bake_mesh_sparse`](crate::bake::bake_mesh_sparse)). A closed mesh's band evaluates
    /// a handful of winding numbers (one per region of free space: 2 for armadillo at 1024³),
    /// which the bake takes exactly, so no winding tree is built unless it asks for one
    /// ([`MeshSdf::build_winding_tree`]): 21 ms of armadillo's 90 ms preparation. An open
    /// mesh is prepared as [`MeshSdf::for_queries`] prepares it.
    #[must_use]
    pub fn for_band(mesh: &TriMesh, options: SignOptions, queries: u64) -> MeshSdf {
        let oriented = oriented_boxes_pay(mesh, queries);
        prepare_beside(
            mesh,
            mesh.bounds(),
            options,
            Defer::CutAndClosedTree,
            oriented,
            |_, _| (),
        )
        .0
    }

    /// Builds the cut winding tree that [`MeshSdf::for_bake`] deferred (nothing otherwise):
    /// for a sign pass about to evaluate many fast winding numbers. The tree is the one
    /// [`MeshSdf::with_options`] builds, so from here on winding numbers equal its.
    pub fn prepare_winding_numbers(&self) {
        let Some(flipped) = &self.deferred else {
            return;
        };
        self.cut.get_or_init(|| {
            // The mesh as given: the repair reversed `flipped` ([a, b, c] to [a, c, b]).
            let raw: Vec<[Vec3; 3]> = (0..self.mesh.num_triangles())
                .map(|t| {
                    let [a, b, c] = self.mesh.triangle(t);
                    if flipped.get(t).copied().unwrap_or(false) {
                        [a, c, b]
                    } else {
                        [a, b, c]
                    }
                })
                .collect();
            CutPlan::new(&raw).map(|p| p.finish(flipped))
        });
        if let Some(None) = self.cut.get() {
            // Nothing to cut: the mesh tree's expansion, if the capped paths' preparation left
            // it out.
            self.build_winding_tree();
        }
    }

    /// Builds the mesh tree's winding expansion (in parallel) if the preparation left it for
    /// first use ([`MeshSdf::winding_tree_built`]): for a pass about to evaluate winding
    /// numbers, so that its first evaluation does not build it on one thread. Call it outside
    /// parallel passes over this field.
    pub fn build_winding_tree(&self) {
        if self.cut_tree().is_none() {
            self.fast
                .get_or_init(|| FastWinding::over_mesh_tree(&self.bvh));
        }
    }

    /// The deferred cut tree, once built with something cut.
    fn cut_tree(&self) -> Option<&FastWinding> {
        self.cut.get().and_then(Option::as_ref)
    }

    /// Whether the winding tree is built: always, except after [`MeshSdf::for_bake`] of an open
    /// mesh with caps (fast winding number), until a sign path needs it. The capped paths
    /// (dense, and batch queries) need it only where a point lies on the surface or its
    /// crossings cannot be trusted.
    #[must_use]
    pub fn winding_tree_built(&self) -> bool {
        self.cut_tree().is_some() || self.fast.get().is_some()
    }

    /// The winding tree in use (built on first use, on the calling thread, where the
    /// preparation left it out).
    fn fast(&self) -> &FastWinding {
        self.cut_tree().unwrap_or_else(|| {
            self.fast
                .get_or_init(|| FastWinding::over_mesh_tree_serial(&self.bvh))
        })
    }

    /// The mesh's bounds (the repair keeps the positions).
    pub(crate) fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The (orientation-repaired) mesh the queries run on.
    #[must_use]
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// The BVH.
    #[must_use]
    pub fn bvh(&self) -> &MeshBvh {
        &self.bvh
    }

    /// Packed triangles for packet queries.
    #[must_use]
    pub fn packed(&self) -> &[PackedTri] {
        &self.packed
    }

    /// The sign method.
    #[must_use]
    pub fn method(&self) -> SignMethod {
        self.method
    }

    /// What the orientation repair changed.
    #[must_use]
    pub fn orient_report(&self) -> &OrientReport {
        &self.orient
    }

    /// Topology of the repaired mesh.
    #[must_use]
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// True when every edge's uses cancel (closed, possibly non-manifold): the winding number
    /// is then an integer off the surface.
    #[must_use]
    pub fn is_closed(&self) -> bool {
        self.topology.unbalanced_edges == 0
    }

    /// Exact closest point.
    #[must_use]
    pub fn closest_point(&self, p: Vec3, scratch: &mut QueryScratch) -> MeshClosest {
        self.bvh.closest_point(p, scratch)
    }

    /// Fast winding number at `p` (exact near the surface).
    #[must_use]
    pub fn winding_number(&self, p: Vec3, stack: &mut Vec<u32>) -> f64 {
        self.fast().winding_number(p, stack)
    }

    /// [`FastWinding::winding_number_for_side`]: a fast winding number that answers every
    /// comparison with `0.5 +- m`, `m <= margin`, as [`MeshSdf::winding_number`] would, at a
    /// fraction of its cost away from 1/2.
    #[must_use]
    pub fn winding_number_for_side(&self, p: Vec3, margin: f64, stack: &mut Vec<u32>) -> f64 {
        self.fast().winding_number_for_side(p, margin, stack)
    }

    /// [`MeshSdf::winding_number_for_side`] at every point of `ps` into `out` (the same
    /// values), sixteen neighbouring points to a walk of the tree
    /// ([`FastWinding::winding_numbers_about_into`]): pass points in spatial order.
    pub fn winding_numbers_for_side_into(
        &self,
        ps: &[Vec3],
        margin: f64,
        out: &mut [f64],
        lanes: &mut Vec<(u32, u16)>,
    ) {
        self.fast()
            .winding_numbers_about_into(ps, |_| 0.5, margin, out, lanes);
    }

    /// The fast winding number in full ([`FastWinding::winding_number`]) at every point of
    /// `ps` into `out`, sixteen neighbouring points to a walk ([`FastWinding::winding_numbers_into`]):
    /// for points known to be near 1/2, where [`MeshSdf::winding_numbers_for_side_into`] would
    /// walk its coarse pass for nothing. Compared with 1/2 these values decide as that method's.
    pub fn winding_numbers_into(&self, ps: &[Vec3], out: &mut [f64], lanes: &mut Vec<(u32, u16)>) {
        self.fast().winding_numbers_into(ps, out, lanes);
    }

    /// Exact winding number at `p` (O(triangles)).
    #[must_use]
    pub fn winding_number_exact(&self, p: Vec3) -> f64 {
        winding_number_exact(&self.mesh, p)
    }

    /// [`MeshBvh::for_each_crossing`] over the mesh's tree: `f(t, contribution)` for every
    /// watertight crossing of the ray from `origin` along `dir` with parameter `0 < t < t_max`.
    pub fn for_each_crossing(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        stack: &mut Vec<u32>,
        f: impl FnMut(f32, i32),
    ) {
        self.bvh.for_each_crossing(origin, dir, t_max, stack, f);
    }

    /// Crossings along the ray from `origin` along `dir`: (number of hits, signed sum). For a
    /// closed mesh the signed sum is the winding number at `origin`.
    #[must_use]
    pub fn ray_crossings(&self, origin: Vec3, dir: Vec3, stack: &mut Vec<u32>) -> (u32, i32) {
        let (mut hits, mut sum) = (0u32, 0i32);
        self.for_each_crossing(origin, dir, f32::INFINITY, stack, |_, s| {
            hits += 1;
            sum += s;
        });
        (hits, sum)
    }

    /// Every crossing of the ray from `origin` along `dir` (parameter `t > 0` in units of
    /// `dir`, and its winding contribution), in no particular order, into `hits`.
    pub fn ray_hits(&self, origin: Vec3, dir: Vec3, hits: &mut Vec<(f32, i32)>) {
        hits.clear();
        self.for_each_crossing(origin, dir, f32::INFINITY, &mut Vec::new(), |t, s| {
            hits.push((t, s))
        });
    }

    /// `w(a) - w(b)` for a closed mesh: the signed crossings of the open segment from `a` to
    /// `b`. Exact (watertight) unless the segment runs inside a triangle's plane or an end lies
    /// on the surface; callers keep both ends off the surface.
    #[must_use]
    pub fn segment_winding_change(&self, a: Vec3, b: Vec3, stack: &mut Vec<u32>) -> i32 {
        let mut sum = 0;
        self.for_each_crossing(a, b - a, 1.0, stack, |_, s| sum += s);
        sum
    }

    /// The scanline of [`SignMethod::RayParity`] through `p` along `axis` (0, 1, 2 for x, y,
    /// z): the ray's origin and the parameter of `p` on it (along the unit axis). The ray starts
    /// just outside the mesh's box, half its size before it along `axis` (at least 1e-3 of its
    /// diagonal), with `p`'s other two coordinates, so ray parameters keep the precision of the
    /// mesh's own size (a 1e30 grid around a unit box put every hit at t = 3e30 +- 1, which f32
    /// cannot tell apart). `p`'s parity is that of the crossings with parameter below its own;
    /// a point before the start has none, as it should. The dense bake casts one such ray per
    /// grid row and the point queries one per point and axis: the same origins, so the same
    /// watertight crossing decisions and the same signs (they once used different rays, and
    /// disagreed on thousands of samples of an open cup, issue 13).
    #[must_use]
    pub fn scanline_ray(&self, p: Vec3, axis: usize) -> (Vec3, f32) {
        let mb = self.bounds;
        let start = mb.min[axis] - (0.5 * mb.size()[axis]).max(1e-3 * mb.diagonal());
        let mut origin = p;
        origin[axis] = start;
        (origin, p[axis] - start)
    }

    /// Inside test for `p` whose closest point is `c`, by the configured method.
    ///
    /// A point outside the mesh's bounding box is outside for every method: a face of the box
    /// separates it from every triangle, so their solid angles sum to less than a hemisphere
    /// (winding number below 0.5) and a ray away from the box crosses nothing. Saying so first
    /// is also what keeps the pseudo-normal right far away: at 1e7 times the mesh's size, f32
    /// distances no longer tell its triangles apart, and a tie could pick a face on the far
    /// side whose normal points the wrong way.
    #[must_use]
    pub fn is_inside(&self, p: Vec3, c: &MeshClosest, stack: &mut Vec<u32>) -> bool {
        if !self.bounds.contains(p) {
            return false;
        }
        match self.method {
            SignMethod::Winding => self.winding_number_exact(p) > 0.5,
            SignMethod::FastWinding => self.winding_number_for_side(p, 0.0, stack) > 0.5,
            SignMethod::PseudoNormal => {
                match self
                    .pseudo
                    .as_ref()
                    .expect("pseudo-normals are built for this method")
                    .normal(c.triangle, c.feature)
                {
                    // No usable normal (folded faces, or a feature only zero-area triangles use):
                    // the winding number decides.
                    None => self.winding_number_for_side(p, 0.0, stack) > 0.5,
                    Some(n) => {
                        // `p - c.point` would subtract an absolute closest point, which far from
                        // the origin is rounded to the f32 lattice (0.004 at 1e5): more than the
                        // distances it must tell apart there. Relative to the triangle's first
                        // corner every difference is exact and the offset keeps its precision.
                        let [a, b, cc] = self.mesh.triangle(c.triangle as usize);
                        // Beyond ~1e19 the kernel's squares overflow: scale by a power of two
                        // (exact, and the sign of the dot product does not change).
                        let s = if c.distance_squared.is_finite() {
                            1.0
                        } else {
                            let m = (p - a).abs().max_element().max(1.0);
                            2f32.powi(-(m.log2().ceil() as i32).clamp(0, 126))
                        };
                        let q = (p - a) * s;
                        let rel = closest_point_triangle(q, Vec3::ZERO, (b - a) * s, (cc - a) * s);
                        (q - rel.point).dot(n) < 0.0
                    }
                }
            }
            SignMethod::RayParity => {
                let mut hits = Vec::new();
                let odd = (0..3)
                    .filter(|&axis| {
                        let (origin, t) = self.scanline_ray(p, axis);
                        self.ray_hits(origin, Vec3::AXES[axis], &mut hits);
                        hits.iter().filter(|h| h.0 < t).count() % 2 == 1
                    })
                    .count();
                odd >= 2
            }
        }
    }

    /// Signed distance at `p` (negative inside).
    #[must_use]
    pub fn signed_distance(&self, p: Vec3) -> f32 {
        let mut scratch = QueryScratch::default();
        let mut stack = Vec::new();
        let c = self.closest_point(p, &mut scratch);
        let d = if c.distance_squared.is_finite() {
            c.distance()
        } else {
            c.distance_from(p)
        };
        if self.is_inside(p, &c, &mut stack) {
            -d
        } else {
            d
        }
    }

    /// Signed distances (and, if asked, winding numbers: exact for [`SignMethod::Winding`], fast
    /// otherwise) for many points, in parallel. Points are processed in Morton order in packets
    /// of 16 for coherence; results come back in input order. Non-finite points give NaN.
    pub fn query_batch(&self, points: &[Vec3], distances: &mut [f32], winding: Option<&mut [f32]>) {
        check_batch(points, distances, winding.as_deref());
        let order = batch_order(points, self.bounds);
        let blocks = distance_blocks(&self.bvh, &self.packed, self.bounds, points, &order);
        self.sign_blocks(points, blocks, distances, winding);
    }

    /// [`MeshSdf::for_queries`] (`points.len()` queries) then [`MeshSdf::query_batch`] on
    /// `points`, with the same results, but the batch's distance pass (which needs only the mesh tree) runs beside the
    /// rest of the preparation: what a one-shot query (Python's `sdfbake.query`, the CLI's
    /// `query`) waits for. The cut winding tree is built only if the signs evaluate a winding
    /// number per point. Returns the prepared field for further queries.
    pub fn prepare_and_query(
        mesh: &TriMesh,
        options: SignOptions,
        points: &[Vec3],
        distances: &mut [f32],
        winding: Option<&mut [f32]>,
    ) -> MeshSdf {
        check_batch(points, distances, winding.as_deref());
        // The repair keeps the positions, so the bounds and the batch order are the given mesh's.
        let bounds = mesh.bounds();
        let order = batch_order(points, bounds);
        let oriented = oriented_boxes_pay(mesh, points.len() as u64);
        let (sdf, blocks) = prepare_beside(
            mesh,
            bounds,
            options,
            Defer::Cut,
            oriented,
            |bvh, packed| distance_blocks(bvh, packed, bounds, points, &order),
        );
        sdf.sign_blocks(points, blocks, distances, winding);
        sdf
    }

    /// The signs of a batch's distance blocks ([`distance_blocks`]), written in input order.
    fn sign_blocks(
        &self,
        points: &[Vec3],
        mut blocks: Vec<DistanceBlock>,
        distances: &mut [f32],
        mut winding: Option<&mut [f32]>,
    ) {
        let want_w = winding.is_some();
        let path = self.batch_sign_path(want_w);
        let propagate = path == BatchSignPath::Propagated;
        let capped = if path == BatchSignPath::Capped {
            self.query_caps()
        } else {
            None
        };
        // Everything else evaluates a winding number per point: on the cut tree.
        if path == BatchSignPath::PerPoint && (self.method == SignMethod::FastWinding || want_w) {
            self.prepare_winding_numbers();
        }
        let results: Vec<Vec<(u32, f32, f32)>> = blocks
            .par_iter_mut()
            .map(|(out, closest)| {
                let mut stack = Vec::new();
                let mut out = std::mem::take(out);
                if propagate {
                    self.sign_by_propagation(points, &mut out, &mut stack);
                } else if let Some(caps) = capped {
                    self.sign_capped_run(caps, points, &mut out, &mut stack);
                } else if self.method == SignMethod::FastWinding && !want_w {
                    // Sixteen Morton neighbours to a walk of the winding tree.
                    let (slots, ps): (Vec<usize>, Vec<Vec3>) = out
                        .iter()
                        .zip(closest.iter())
                        .enumerate()
                        .filter(|(_, (_, c))| c.is_some())
                        .map(|(k, (o, _))| (k, points[o.0 as usize]))
                        .unzip();
                    let mut ws = vec![0.0; ps.len()];
                    self.winding_numbers_for_side_into(&ps, 0.0, &mut ws, &mut Vec::new());
                    for (&k, &w) in slots.iter().zip(&ws) {
                        out[k].2 = w as f32;
                        if w > 0.5 {
                            out[k].1 = -out[k].1;
                        }
                    }
                } else {
                    for (o, c) in out.iter_mut().zip(closest.iter()) {
                        let Some(mc) = c else { continue };
                        let p = points[o.0 as usize];
                        let (inside, w) = match self.method {
                            SignMethod::Winding => {
                                let w = self.winding_number_exact(p);
                                (w > 0.5, w as f32)
                            }
                            SignMethod::FastWinding => {
                                let w = if want_w {
                                    self.winding_number(p, &mut stack)
                                } else {
                                    self.winding_number_for_side(p, 0.0, &mut stack)
                                };
                                (w > 0.5, w as f32)
                            }
                            _ => {
                                let inside = self.is_inside(p, mc, &mut stack);
                                let w = if want_w {
                                    self.winding_number(p, &mut stack) as f32
                                } else {
                                    0.0
                                };
                                (inside, w)
                            }
                        };
                        o.2 = w;
                        if inside {
                            o.1 = -o.1;
                        }
                    }
                }
                out
            })
            .collect();
        for block in results {
            for (i, d, w) in block {
                distances[i as usize] = d;
                if let Some(ws) = winding.as_deref_mut() {
                    ws[i as usize] = w;
                }
            }
        }
    }
}

/// What a preparation leaves for first use.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Defer {
    /// Nothing: every winding tree is built.
    Nothing,
    /// The cut winding tree ([`MeshSdf::for_bake`]).
    Cut,
    /// The cut tree, and a closed mesh's winding tree too ([`MeshSdf::for_band`]).
    CutAndClosedTree,
}

/// The parts of a [`MeshSdf`], built side by side from the mesh as given:
/// - the orientation repair, then the topology and, for [`SignMethod::PseudoNormal`], the
///   pseudo-normals of the repaired mesh;
/// - beside the repair, the shapes of the mesh tree and of the cut winding tree: neither
///   depends on the triangles' orientation (the trees on boxes, the cuts on edge lengths), so
///   they need not wait for it;
/// - the mesh tree over the repaired corners, its packed triangles and `after_tree` with both
///   (for a one-shot batch, its distances) as soon as the repair and the tree's shape are done;
/// - last the winding tree's moments: over the cut pieces, each turned with its triangle, or
///   over the mesh tree when nothing was cut.
///
/// `bounds` are the given mesh's (the repair keeps the positions); `oriented` fits the mesh
/// tree's oriented boxes ([`MeshBvh::from_tree`]); `defer` says which winding trees wait for
/// first use.
fn prepare_beside<T: Send>(
    given: &TriMesh,
    bounds: Aabb,
    options: SignOptions,
    defer: Defer,
    oriented: bool,
    after_tree: impl FnOnce(&MeshBvh, &[PackedTri]) -> T + Send,
) -> (MeshSdf, T) {
    let defer_cut = defer != Defer::Nothing;
    let raw = given.triangle_corners();
    let (((mesh, orient, topology, pseudo, caps), flipped, bvh, packed, (after, mesh_fast)), plan) =
        rayon::join(
            || {
                let ((mesh, orient, topology, pseudo, caps), tree) = rayon::join(
                    || {
                        let (mesh, orient) = repaired(given, options);
                        let (topology, pseudo) = rayon::join(
                            || Topology::compute(&mesh),
                            || {
                                (options.method == SignMethod::PseudoNormal)
                                    .then(|| PseudoNormals::build(&mesh))
                            },
                        );
                        // The caps of an open mesh, for the fast winding number's capped
                        // paths: on this side, beside the mesh tree's (serial) build.
                        let caps = (options.method == SignMethod::FastWinding).then(|| {
                            (topology.unbalanced_edges > 0)
                                .then(|| Caps::build(&mesh))
                                .flatten()
                        });
                        (mesh, orient, topology, pseudo, caps)
                    },
                    || tree_over(&raw),
                );
                // The repair only reverses windings ([a, b, c] to [a, c, b]); positions and order
                // stay.
                let flipped: Vec<bool> = if orient.flipped_triangles == 0 {
                    Vec::new()
                } else {
                    given
                        .triangles()
                        .iter()
                        .zip(mesh.triangles())
                        .map(|(a, b)| a != b)
                        .collect()
                };
                let bvh = if flipped.is_empty() {
                    MeshBvh::from_tree(tree, &raw, oriented)
                } else {
                    MeshBvh::from_tree(tree, &mesh.triangle_corners(), oriented)
                };
                let packed = bvh.packed_triangles();
                // A deferred cut leaves the mesh tree's expansion as the winding tree: its moments
                // (serial merges up the tree among them) beside `after_tree`'s work. Not where
                // the capped paths will sign (they need no winding tree of the mesh).
                let capped = matches!(caps, Some(Some(_)));
                let closed_later =
                    defer == Defer::CutAndClosedTree && topology.unbalanced_edges == 0;
                let (after, mesh_fast) = if defer_cut && !capped && !closed_later {
                    let (a, f) = rayon::join(
                        || after_tree(&bvh, &packed),
                        || FastWinding::over_mesh_tree(&bvh),
                    );
                    (a, Some(f))
                } else {
                    (after_tree(&bvh, &packed), None)
                };
                (
                    (mesh, orient, topology, pseudo, caps),
                    flipped,
                    bvh,
                    packed,
                    (after, mesh_fast),
                )
            },
            // The cut tree's shape, beside all of that: the longest part of a CAD mesh's
            // preparation.
            || if defer_cut { None } else { CutPlan::new(&raw) },
        );
    let fast = match mesh_fast {
        Some(fast) => std::sync::OnceLock::from(fast),
        // Deferred for the capped paths: built on first use.
        None if defer_cut => std::sync::OnceLock::new(),
        None => std::sync::OnceLock::from(
            plan.map(|p| p.finish(&flipped))
                .unwrap_or_else(|| FastWinding::over_mesh_tree(&bvh)),
        ),
    };
    let sdf = MeshSdf {
        mesh,
        bvh,
        packed,
        fast,
        cut: std::sync::OnceLock::new(),
        caps: caps.map(std::sync::OnceLock::from).unwrap_or_default(),
        query_caps: std::sync::OnceLock::new(),
        deferred: defer_cut.then_some(flipped),
        pseudo,
        method: options.method,
        orient,
        topology,
        bounds,
    };
    (sdf, after)
}

/// Whether a job of `queries` distance queries on `mesh` pays for the BVH's oriented boxes
/// ([`MeshSdf::for_queries`]): at least half as many queries as triangles.
fn oriented_boxes_pay(mesh: &TriMesh, queries: u64) -> bool {
    queries.saturating_mul(2) >= mesh.num_triangles() as u64
}

/// The mesh the queries run on: `mesh` with its orientation repaired when `options` ask for
/// it, and what the repair changed.
fn repaired(mesh: &TriMesh, options: SignOptions) -> (TriMesh, OrientReport) {
    if options.repair_orientation {
        orient_outward(mesh)
    } else {
        (mesh.clone(), OrientReport::default())
    }
}

/// The lengths a batch query needs: one distance (and winding number, if asked) per point.
fn check_batch(points: &[Vec3], distances: &[f32], winding: Option<&[f32]>) {
    assert_eq!(
        points.len(),
        distances.len(),
        "query_batch: length mismatch"
    );
    if let Some(w) = winding {
        assert_eq!(
            points.len(),
            w.len(),
            "query_batch: winding length mismatch"
        );
    }
}

/// The order a batch is queried in: Morton order over the mesh's bounds, padded.
fn batch_order(points: &[Vec3], bounds: Aabb) -> Vec<u32> {
    morton_order(points, bounds.padded(bounds.diagonal() * 0.5 + 1e-30))
}

/// One block of a batch in Morton order: `(input index, unsigned distance, 0)` per point and
/// its closest point (`None` for a non-finite point, whose distance is NaN).
type DistanceBlock = (Vec<(u32, f32, f32)>, Vec<Option<MeshClosest>>);

/// Points per block of a batch.
const BLOCK: usize = 1024;

/// The exact unsigned distances of `points` in Morton `order`, in blocks of [`BLOCK`], in
/// parallel (packets of 16 points).
fn distance_blocks(
    bvh: &MeshBvh,
    packed: &[PackedTri],
    bounds: Aabb,
    points: &[Vec3],
    order: &[u32],
) -> Vec<DistanceBlock> {
    order
        .par_chunks(BLOCK)
        .map(|block| {
            let mut ps = PacketScratch::default();
            let mut out: Vec<(u32, f32, f32)> = Vec::with_capacity(block.len());
            let mut closest: Vec<Option<MeshClosest>> = Vec::with_capacity(block.len());
            for chunk in block.chunks(LANES) {
                let mut lanes = [Vec3::ZERO; LANES];
                for (l, &i) in chunk.iter().enumerate() {
                    let p = points[i as usize];
                    lanes[l] = if p.is_finite() { p } else { bounds.min };
                }
                for l in chunk.len()..LANES {
                    lanes[l] = lanes[0];
                }
                let pk =
                    bvh.closest_packet(packed, &PointPacket::from_points(&lanes), &[], &mut ps);
                for (l, &i) in chunk.iter().enumerate() {
                    let p = points[i as usize];
                    if !p.is_finite() {
                        out.push((i, f32::NAN, f32::NAN));
                        closest.push(None);
                        continue;
                    }
                    let (mc, d) = match pk.tree_triangle[l] {
                        // Squared distances overflowed: nothing was closer than infinity.
                        u32::MAX => {
                            let mc = bvh.closest_point_far(p);
                            (mc, mc.distance_from(p))
                        }
                        t => {
                            let [a, b, c] = bvh.tris[t as usize];
                            let tc = closest_point_triangle(p, a, b, c);
                            let mc = MeshClosest {
                                point: tc.point,
                                distance_squared: tc.distance_squared,
                                triangle: bvh.tri_ids[t as usize],
                                feature: tc.feature,
                            };
                            (mc, pk.distance_squared[l].sqrt())
                        }
                    };
                    closest.push(Some(mc));
                    out.push((i, d, 0.0));
                }
            }
            (out, closest)
        })
        .collect()
}

/// Points between two full winding-number evaluations when propagating along a run.
const ANCHOR_EVERY: usize = 32;

impl MeshSdf {
    /// The winding number by the configured evaluator, rounded (closed meshes: an integer).
    fn anchor_winding(&self, p: Vec3, stack: &mut Vec<u32>) -> f64 {
        match self.method {
            SignMethod::Winding => self.winding_number_exact(p),
            _ => self.winding_number_for_side(p, 0.0, stack),
        }
        .round()
    }

    /// How [`MeshSdf::query_batch`] signs its points, with or without winding numbers asked
    /// for (on an open mesh this builds the caps, if not yet built, to see their size).
    #[must_use]
    pub fn batch_sign_path(&self, winding: bool) -> BatchSignPath {
        if self.is_closed() && matches!(self.method, SignMethod::Winding | SignMethod::FastWinding)
        {
            BatchSignPath::Propagated
        } else if !winding && self.method == SignMethod::FastWinding && self.query_caps().is_some()
        {
            BatchSignPath::Capped
        } else {
            BatchSignPath::PerPoint
        }
    }

    /// The caps a batch query signs with ([`MeshSdf::sign_capped_run`]), built on first use:
    /// `None` for a closed mesh, one with nothing to cap, or caps of more than
    /// [`CAP_QUERY_AREA`] of the mesh's area. Large caps (holes as large as the mesh:
    /// beetle.obj's 92% of its area, TestScene.gltf's 69%, teapot.obj's 24%) put most points
    /// near them, where their winding number is evaluated besides the crossings: on those,
    /// per-point winding numbers were faster (50,000 points: beetle 0.050 s against 0.112 s);
    /// on small ones (2CylinderEngine.glb 1.3%, featuretype.obj 1.6%, stanford-bunny.obj 2.2%,
    /// suzanne.obj 4.9%) as fast or faster, and the cut winding tree is never built.
    fn query_caps(&self) -> Option<&Caps> {
        let caps = self.caps()?;
        let small = *self.query_caps.get_or_init(|| {
            let area: f64 = (0..self.mesh.num_triangles())
                .into_par_iter()
                .map(|t| {
                    let [a, b, c] = self.mesh.triangle(t).map(Vec3::as_dvec3);
                    0.5 * (b - a).cross(c - a).length()
                })
                .sum();
            caps.area() <= CAP_QUERY_AREA * area
        });
        small.then_some(caps)
    }

    /// The caps over the holes of the (repaired) mesh ([`Caps::build`]): `None` when it is
    /// closed or nothing is left to cap. Built beside the mesh tree when the sign method is the
    /// fast winding number (its capped paths use them), else on first use.
    #[must_use]
    pub fn caps(&self) -> Option<&Caps> {
        self.caps.get_or_init(|| Caps::build(&self.mesh)).as_ref()
    }

    /// Signs of a run of `(index, unsigned distance, _)` entries of an open mesh with its
    /// `caps`. Mesh plus caps is closed, so its winding number is an integer `k` off both:
    /// - `k` propagates along the run by the signed crossings of mesh and caps between
    ///   successive points, from anchors every `ANCHOR_EVERY` points: the signed crossings of a
    ///   ray to infinity. Each anchor checks the run before it (and [`CapRegion::at`] the last
    ///   run's end); where they disagree (a segment or ray through an edge, an end on a cap)
    ///   the run's points take `k` each from their own pair of opposite rays
    ///   ([`CapRegion::at`]); on a cap, or where those disagree too, they have none.
    /// - The mesh's winding number is `k - w_caps`: `k` alone decides where the caps are far,
    ///   else the caps' winding number ([`CapRegion::inside`]), as the dense bake's capped path
    ///   does.
    ///
    /// Points on the surface or on a cap (within [`ray_clearance`](crate::bake::sign::ray_clearance)), or without a `k`, evaluate
    /// the mesh's winding number, the only use of its winding tree here, so a preparation for
    /// the capped paths leaves that tree for first use ([`MeshSdf::winding_tree_built`]). Where
    /// |w - 1/2| is under about 0.01 the sign may differ from a per-point query's (both are
    /// within the fast winding number's guarantee).
    fn sign_capped_run(
        &self,
        caps: &Caps,
        points: &[Vec3],
        run: &mut [(u32, f32, f32)],
        stack: &mut Vec<u32>,
    ) {
        use crate::bake::sign::{CAP_BOUND, CAP_RAYS, CapRegion, ray_clearance, ray_k};
        let on_cap = |p: Vec3, stack: &mut Vec<u32>| caps.touches(p, ray_clearance(self, p), stack);
        let robust = |p: Vec3, u: f32, stack: &mut Vec<u32>| {
            if on_cap(p, stack) {
                return None;
            }
            match CapRegion::at(self, caps, p, u, stack) {
                CapRegion::K(k) => Some(k),
                CapRegion::Direct => None,
            }
        };
        // Anchors: the signed crossings of a ray to infinity through mesh and caps (exact where
        // the ray misses every edge; the checks below catch the rest).
        let anchor = |p: Vec3, stack: &mut Vec<u32>| ray_k(self, caps, p, CAP_RAYS[0], stack);
        let at = |e: &(u32, f32, f32)| points[e.0 as usize];
        // Between two entries: the mesh's crossings none where the balls of their distances
        // cover the segment (free space), else counted; the caps' always.
        let crossings = |a: &(u32, f32, f32), b: &(u32, f32, f32), stack: &mut Vec<u32>| {
            let (p, q) = (at(a), at(b));
            let on_mesh = if free_between(p, a.1, q, b.1) {
                0
            } else {
                self.segment_winding_change(p, q, stack)
            };
            i64::from(on_mesh + caps.segment_winding_change(p, q, stack))
        };
        let mut k: Vec<Option<i64>> = vec![None; run.len()];
        // The last entry with a `k` and the anchor its run started from.
        let mut prev: Option<usize> = None;
        let mut start = 0usize;
        let mut since = 0usize;
        for i in 0..run.len() {
            let u = run[i].1;
            // On the surface (0) or not a point (NaN): evaluated on its own below.
            if u.is_nan() || u <= 0.0 {
                continue;
            }
            let p = at(&run[i]);
            match prev {
                Some(j) if since < ANCHOR_EVERY => {
                    k[i] = k[j].map(|kj| kj + crossings(&run[i], &run[j], stack));
                    since += 1;
                    prev = Some(i);
                }
                _ => {
                    let a = anchor(p, stack);
                    if let Some(j) = prev {
                        let propagated = k[j].map(|kj| kj + crossings(&run[i], &run[j], stack));
                        if propagated != Some(a) {
                            for m in start..i {
                                if k[m].is_some() {
                                    k[m] = robust(at(&run[m]), run[m].1, stack);
                                }
                            }
                        }
                    }
                    k[i] = Some(a);
                    prev = Some(i);
                    start = i;
                    since = 0;
                }
            }
        }
        // The last run has no anchor after it: check its end by its own rays.
        if let Some(j) = prev
            && robust(at(&run[j]), run[j].1, stack) != k[j]
        {
            for m in start..=j {
                if k[m].is_some() {
                    k[m] = robust(at(&run[m]), run[m].1, stack);
                }
            }
        }
        let mut evals = 0u64;
        // The caps' bound over the box of a few successive points first (near one another in
        // Morton order), each point's own only where that box comes near the caps: the same
        // decisions, a tenth of the bounds where the caps are far.
        for (entries, ks) in run.chunks_mut(CAP_GROUP).zip(k.chunks(CAP_GROUP)) {
            let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
            for (e, k) in entries.iter().zip(ks) {
                if k.is_some() {
                    let p = points[e.0 as usize];
                    (lo, hi) = (lo.min(p), hi.max(p));
                }
            }
            let group = if lo.cmple(hi).all() {
                caps.bound_in_box(lo, hi, CAP_BOUND)
            } else {
                f64::INFINITY
            };
            for (e, k) in entries.iter_mut().zip(ks) {
                if e.1.is_nan() {
                    continue;
                }
                let p = points[e.0 as usize];
                let bound = match k {
                    Some(_) if group < CAP_BOUND => group,
                    Some(_) => caps.bound_in_box(p, p, CAP_BOUND),
                    None => f64::INFINITY,
                };
                let inside = match k {
                    Some(k) if bound < CAP_BOUND || !on_cap(p, stack) => {
                        CapRegion::K(*k).inside(self, caps, bound, p, stack, &mut evals)
                    }
                    _ => self.winding_number_for_side(p, 0.0, stack) > 0.5,
                };
                if inside {
                    e.1 = -e.1;
                }
            }
        }
    }

    /// Signs (and integer winding numbers) of a run of `(index, unsigned distance, _)` entries
    /// on a closed mesh by propagation along the run: each value is the previous one plus the
    /// signed crossings between the two points. Every `ANCHOR_EVERY` points the propagated value
    /// is checked against a full evaluation; if they disagree (a segment through a triangle's
    /// plane, or an end on the surface, can miscount) the points since the last agreeing anchor
    /// are evaluated one by one. Points on the surface (distance 0) restart the run.
    fn sign_by_propagation(
        &self,
        points: &[Vec3],
        run: &mut [(u32, f32, f32)],
        stack: &mut Vec<u32>,
    ) {
        let mut w = vec![0.0f64; run.len()];
        let mut last_anchor: Option<usize> = None;
        let mut since = 0usize;
        for k in 0..run.len() {
            let (i, u, _) = run[k];
            if u.is_nan() {
                continue;
            }
            let p = points[i as usize];
            let prev = last_anchor.and_then(|_| (0..k).rev().find(|&j| !run[j].1.is_nan()));
            match prev {
                Some(j) if since < ANCHOR_EVERY && run[j].1 > 0.0 && u > 0.0 => {
                    let q = points[run[j].0 as usize];
                    w[k] = w[j] + self.segment_winding_change(p, q, stack) as f64;
                    since += 1;
                }
                _ => {
                    let a = self.anchor_winding(p, stack);
                    if let (Some(start), true) = (last_anchor, since >= ANCHOR_EVERY) {
                        // Check the propagated value at this anchor.
                        let propagated = prev.map(|j| {
                            w[j] + self.segment_winding_change(p, points[run[j].0 as usize], stack)
                                as f64
                        });
                        if propagated != Some(a) {
                            for m in start + 1..k {
                                if !run[m].1.is_nan() {
                                    w[m] = self.anchor_winding(points[run[m].0 as usize], stack);
                                }
                            }
                        }
                    }
                    w[k] = a;
                    last_anchor = Some(k);
                    since = 0;
                }
            }
        }
        for (o, &wk) in run.iter_mut().zip(&w) {
            if o.1.is_nan() {
                continue;
            }
            o.2 = wk as f32;
            if wk > 0.5 && o.1 > 0.0 {
                o.1 = -o.1;
            }
        }
    }
}

/// How a batch query ([`MeshSdf::query_batch`]) signs its points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BatchSignPath {
    /// A closed mesh (winding methods): the integer winding number is carried along the points
    /// in Morton order by the signed crossings between them, from an evaluation every 32.
    Propagated,
    /// An open mesh with small caps (fast winding, no winding numbers asked for): the integer of
    /// mesh plus caps carried the same way, less the caps' winding number where they are near.
    Capped,
    /// Every point on its own by the sign method.
    PerPoint,
}

impl BatchSignPath {
    /// The name the CLI reports (`sign_path` in `sdfbake query --json`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            BatchSignPath::Propagated => "Propagated",
            BatchSignPath::Capped => "Capped",
            BatchSignPath::PerPoint => "PerPoint",
        }
    }
}

/// Caps of at most this fraction of the mesh's area sign batch queries ([`MeshSdf::query_caps`]).
const CAP_QUERY_AREA: f64 = 0.1;

/// Whether the segment from `p` to `q`, `up` and `uq` from the surface, lies in the union of
/// the two open balls of those radii (which no triangle enters): then no triangle crosses it.
/// Exact distances carry f32 rounding, far below the margin.
fn free_between(p: Vec3, up: f32, q: Vec3, uq: f32) -> bool {
    (p - q).length() * (1.0 + FREE_SEGMENT_MARGIN) < up + uq
}

/// Relative margin of [`free_between`].
const FREE_SEGMENT_MARGIN: f32 = 1e-4;

/// Successive points whose box the caps' bound is tried on first ([`MeshSdf::sign_capped_run`]).
const CAP_GROUP: usize = 16;

/// Indices of `points` sorted along a Morton (Z-order) curve over `bounds` (points outside are
/// clamped; non-finite points go last). Stable for equal keys, so the order is deterministic.
#[must_use]
pub fn morton_order(points: &[Vec3], bounds: Aabb) -> Vec<u32> {
    let size = bounds.size().max(Vec3::splat(1e-30));
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            if !p.is_finite() {
                return (u64::MAX, i as u32);
            }
            let q = ((p - bounds.min) / size).clamp(Vec3::ZERO, Vec3::ONE) * 1_048_575.0;
            (morton3(q.x as u64, q.y as u64, q.z as u64), i as u32)
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

fn morton3(x: u64, y: u64, z: u64) -> u64 {
    fn spread(mut v: u64) -> u64 {
        v &= 0x1f_ffff;
        v = (v | v << 32) & 0x001f_0000_0000_ffff;
        v = (v | v << 16) & 0x001f_0000_ff00_00ff;
        v = (v | v << 8) & 0x100f_00f0_0f00_f00f;
        v = (v | v << 4) & 0x10c3_0c30_c30c_30c3;
        v = (v | v << 2) & 0x1249_2492_4924_9249;
        v
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

impl Sdf for MeshSdf {
    fn distance(&self, p: Vec3) -> f32 {
        self.signed_distance(p)
    }

    fn distance_batch(&self, points: &[Vec3], out: &mut [f32]) {
        self.query_batch(points, out, None);
    }

    fn bounds(&self) -> Option<Aabb> {
        Some(self.bounds)
    }
}

#[cfg(test)]
mod tests {
    use super::super::bvh::ray_hits_box;
    use super::*;

    fn hits_box(o: Vec3, inv: Vec3, min: Vec3, max: Vec3) -> bool {
        ray_hits_box(o, inv, min, max, f32::INFINITY)
    }

    #[test]
    fn a_ray_in_a_box_face_plane_meets_the_box() {
        let (min, max) = (Vec3::ZERO, Vec3::ONE);
        // Along +y with x exactly on the box's min-x plane (and z inside): the ray runs in the
        // face x = 0, which belongs to the closed box. This was culled (0 * inf = NaN).
        let o = Vec3::new(0.0, -1.0, 0.5);
        assert!(hits_box(o, Vec3::Y.recip(), min, max));
        assert!(hits_box(
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::Y.recip(),
            min,
            max
        ));
        // Outside the slab, or the box behind the origin: missed.
        assert!(!hits_box(
            Vec3::new(-1e-3, -1.0, 0.5),
            Vec3::Y.recip(),
            min,
            max
        ));
        assert!(!hits_box(
            Vec3::new(0.5, 2.0, 0.5),
            Vec3::Y.recip(),
            min,
            max
        ));
        // A skew ray through the corner region.
        let d = Vec3::new(1.0, 1.0, 0.0).normalize();
        assert!(hits_box(Vec3::new(-0.5, -0.5, 0.0), d.recip(), min, max));
        assert!(!hits_box(Vec3::new(-0.5, -0.5, 1.5), d.recip(), min, max));
    }

    /// An icosphere and, beside it (at y = 2), a long thin bar whose triangles the cut tree
    /// bisects; every seventh triangle reversed, for the orientation repair to turn back.
    fn sphere_and_bar_partly_reversed() -> TriMesh {
        use crate::mesh::shapes::{cuboid, icosphere};
        let sphere = icosphere(1.0, 3).unwrap();
        let bar = cuboid(Vec3::new(6.0, 0.05, 0.05)).unwrap();
        let bar = TriMesh::new(
            bar.positions()
                .iter()
                .map(|p| *p + Vec3::new(0.0, 2.0, 0.0))
                .collect(),
            bar.triangles().to_vec(),
        )
        .unwrap();
        let both = TriMesh::concat(&[&sphere, &bar]).unwrap();
        let tris: Vec<[u32; 3]> = both
            .triangles()
            .iter()
            .enumerate()
            .map(|(i, &[a, b, c])| if i % 7 == 3 { [a, c, b] } else { [a, b, c] })
            .collect();
        TriMesh::new(both.positions().to_vec(), tris).unwrap()
    }

    /// The preparation plans the cut winding tree from the mesh as given and turns the pieces
    /// of the triangles the repair reversed. On a mesh with long triangles (a long thin box
    /// beside a fine sphere, so the box's faces are cut) and faces flipped in both parts, the
    /// winding numbers must match the exact winding number of the repaired mesh as closely as
    /// those of the repaired mesh prepared directly (a piece left unturned is off by its solid
    /// angle: up to 1/2 beside the bar). The two trees need not be equal: where two edges of a
    /// triangle are equally long, the cut takes the first, and the corners' order differs.
    #[test]
    fn cut_tree_planned_before_the_repair_turns_the_flipped_pieces() {
        let mixed = sphere_and_bar_partly_reversed();
        let sdf = MeshSdf::new(&mixed, SignMethod::FastWinding);
        assert!(sdf.orient_report().flipped_triangles > 0);
        assert!(
            sdf.fast().triangle_counts().1 > mixed.num_triangles(),
            "the bar's triangles are cut"
        );
        let direct = MeshSdf::with_options(
            sdf.mesh(),
            SignOptions {
                method: SignMethod::FastWinding,
                repair_orientation: false,
            },
        );
        let mut stack = Vec::new();
        let mut rng = crate::measure::rng::SplitMix64::new(5);
        for i in 0..400 {
            let u = Vec3::new(
                rng.next_f64() as f32,
                rng.next_f64() as f32,
                rng.next_f64() as f32,
            );
            // Around the sphere, and along the bar (inside it every fourth point).
            let p = if i % 2 == 0 {
                (u - 0.5) * 3.0
            } else if i % 4 == 1 {
                Vec3::new(
                    (u.x - 0.5) * 11.0,
                    2.0 + (u.y - 0.5) * 0.09,
                    (u.z - 0.5) * 0.09,
                )
            } else {
                Vec3::new(
                    (u.x - 0.5) * 14.0,
                    2.0 + (u.y - 0.5) * 1.0,
                    (u.z - 0.5) * 1.0,
                )
            };
            let w = sdf.winding_number(p, &mut stack);
            let wd = direct.winding_number(p, &mut stack);
            let we = winding_number_exact(sdf.mesh(), p);
            assert!((w - we).abs() < 0.02, "{p}: {w} vs exact {we}");
            assert!(
                (wd - we).abs() < 0.02,
                "{p}: {wd} prepared directly vs exact {we}"
            );
        }
    }

    /// `n` random points (seeded) in the box of size `size` centred on the sphere-and-bar
    /// mesh's middle, `(0, 0.75, 0)`.
    fn box_points(seed: u64, n: usize, size: Vec3) -> Vec<Vec3> {
        let mut rng = crate::measure::rng::SplitMix64::new(seed);
        (0..n)
            .map(|_| {
                let u = Vec3::new(
                    rng.next_f64() as f32,
                    rng.next_f64() as f32,
                    rng.next_f64() as f32,
                );
                (u - 0.5) * size + Vec3::new(0.0, 0.75, 0.0)
            })
            .collect()
    }

    /// A bake's preparation defers the cut tree: until a sign pass asks for it, winding
    /// numbers come from the mesh tree (as accurate); once asked, they equal the full
    /// preparation's bit for bit, flipped pieces turned as there.
    #[test]
    fn a_deferred_cut_tree_is_the_full_preparations() {
        let mixed = sphere_and_bar_partly_reversed();
        let options = SignOptions {
            method: SignMethod::FastWinding,
            ..SignOptions::default()
        };
        let full = MeshSdf::with_options(&mixed, options);
        let bake = MeshSdf::for_bake(&mixed, options);
        assert!(full.orient_report().flipped_triangles > 0);
        assert_eq!(bake.mesh().triangles(), full.mesh().triangles());
        let cut = full.fast().triangle_counts().1;
        assert!(cut > mixed.num_triangles(), "the bar's triangles are cut");
        assert_eq!(bake.fast().triangle_counts().1, 0, "nothing cut yet");
        // Around the sphere and along the bar.
        let points = box_points(9, 300, Vec3::new(7.0, 4.5, 3.0));
        let mut stack = Vec::new();
        for &p in &points {
            let we = winding_number_exact(full.mesh(), p);
            let w = bake.winding_number(p, &mut stack);
            assert!((w - we).abs() < 0.02, "{p}: deferred {w} vs exact {we}");
        }
        bake.prepare_winding_numbers();
        assert_eq!(bake.fast().triangle_counts().1, cut);
        for &p in &points {
            let (w, wf) = (
                bake.winding_number(p, &mut stack),
                full.winding_number(p, &mut stack),
            );
            assert_eq!(w.to_bits(), wf.to_bits(), "{p}: {w} vs {wf}");
        }
    }

    /// A job of few queries keeps the BVH's boxes axis-aligned (no oriented fit): the same
    /// distances and signs, bit for bit, as the fitted tree's, on a mesh partly reversed and
    /// cut, for a batch and through a one-shot query; and the tree still holds its triangles.
    #[test]
    fn few_queries_skip_the_oriented_boxes_and_change_nothing() {
        let mixed = sphere_and_bar_partly_reversed();
        let options = SignOptions::default();
        let fitted = MeshSdf::for_bake(&mixed, options);
        let few = MeshSdf::for_queries(&mixed, options, 1);
        let axis = |b: &MeshBvh| b.obbs.iter().all(|o| o.axes == [Vec3::X, Vec3::Y, Vec3::Z]);
        assert!(axis(few.bvh()), "axis-aligned");
        assert!(!axis(fitted.bvh()), "fitted");
        few.bvh().validate(few.mesh()).unwrap();
        let points = box_points(4, 2000, Vec3::new(9.0, 6.0, 4.0));
        let (mut a, mut b, mut c) = (vec![0.0f32; 2000], vec![0.0f32; 2000], vec![0.0f32; 2000]);
        fitted.query_batch(&points, &mut a, None);
        few.query_batch(&points, &mut b, None);
        // 2000 points over far more triangles: the one-shot query skips the fit too.
        let big = crate::mesh::shapes::icosphere(1.0, 6).unwrap();
        assert!(2 * 2000 < big.num_triangles());
        let one_shot = MeshSdf::prepare_and_query(&mixed, options, &points, &mut c, None);
        assert!(!axis(one_shot.bvh()), "as many points as triangles: fitted");
        let mut d = vec![0.0f32; 2000];
        let lean = MeshSdf::prepare_and_query(&big, options, &points, &mut d, None);
        assert!(axis(lean.bvh()));
        let mut e = vec![0.0f32; 2000];
        MeshSdf::for_bake(&big, options).query_batch(&points, &mut e, None);
        for i in 0..points.len() {
            assert_eq!(a[i].to_bits(), b[i].to_bits(), "{}", points[i]);
            assert_eq!(a[i].to_bits(), c[i].to_bits(), "{}", points[i]);
            assert_eq!(d[i].to_bits(), e[i].to_bits(), "{}", points[i]);
        }
        // The closest triangle too, where several tie (out from a vertex, every triangle
        // around it is as near): ties go to the lowest tree index, however the tree is walked,
        // in the scalar query and in the packets.
        let fitted = MeshSdf::for_bake(&big, options);
        let ties: Vec<Vec3> = big.positions()[..512].iter().map(|&v| v * 1.5).collect();
        let mut s = QueryScratch::default();
        for &p in ties.iter().chain(&points) {
            let (x, y) = (
                fitted.closest_point(p, &mut s),
                lean.closest_point(p, &mut s),
            );
            assert_eq!((x.triangle, x.point), (y.triangle, y.point), "{p}");
        }
        let mut ps = PacketScratch::default();
        for chunk in ties.chunks_exact(LANES) {
            let lanes: [Vec3; LANES] = chunk.try_into().unwrap();
            let pk = PointPacket::from_points(&lanes);
            let x = fitted
                .bvh()
                .closest_packet(fitted.packed(), &pk, &[], &mut ps);
            let seeds = [x.tree_triangle[3], x.tree_triangle[9]];
            let y = lean
                .bvh()
                .closest_packet(lean.packed(), &pk, &seeds, &mut ps);
            assert_eq!(x.tree_triangle, y.tree_triangle);
        }
    }
}
