//! Generalized winding numbers (Jacobson, Kavan and Sorkine-Hornung 2013): exact, as a sum of
//! solid angles (Van Oosterom and Strackee 1983), and fast, by the hierarchical far-field
//! expansion of Barill, Dickson, Schmidt, Levin and Jacobson, "Fast Winding Numbers for Soups
//! and Clouds" (SIGGRAPH 2018).
//!
//! For a closed, outward-oriented mesh the winding number is 1 inside and 0 outside; for an
//! open or messy one it varies smoothly off the surface and jumps by 1 across it, and
//! `w > 0.5` is the robust inside test.
//!
//! The fast version stores, per BVH node, the area-weighted moments of its triangles about
//! their area centroid (order 0, 1 and 2 of the Taylor expansion of the dipole kernel) and the
//! radius of the ball around that centroid holding every corner. A node is replaced by its
//! expansion when the query is farther than `beta * radius` from the centroid; otherwise its
//! children are visited, down to exact solid angles at the leaves. Near the surface it is
//! therefore exactly the exact sum over the nearby triangles.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::bvh::{LEAF, MeshBvh, Node, tree_over};
use crate::mesh::TriMesh;

const INV_4PI: f64 = 1.0 / (4.0 * std::f64::consts::PI);

/// Signed solid angle of triangle `(a, b, c)` seen from `p`, in steradians (positive when the
/// triangle winds counter-clockwise seen from `p`... i.e. `p` is behind its normal). Van Oosterom
/// and Strackee's formula, in f64; 0 for a point on the triangle's plane outside it, and for
/// degenerate triangles.
#[must_use]
#[inline]
pub fn solid_angle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let (den, det) = solid_angle_half(p.as_dvec3(), [a, b, c].map(Vec3::as_dvec3));
    if det == 0.0 && den >= 0.0 {
        return 0.0;
    }
    2.0 * det.atan2(den)
}

/// Half the solid angle of triangle `(a, b, c)` seen from `q`, as the complex number whose
/// argument it is: `(den, det)` of Van Oosterom and Strackee's formula ([`solid_angle`] is
/// `2 * atan2(det, den)`), unnormalised.
#[inline(always)]
fn solid_angle_half(q: DVec3, [a, b, c]: [DVec3; 3]) -> (f64, f64) {
    let (a, b, c) = (a - q, b - q, c - q);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let det = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    (den, det)
}

/// Fills `out` (one value per point of `n`) by groups of [`WALK_LANES`] consecutive points:
/// `walk` gets each group's point indices (a short last group repeats its last point) and
/// returns their values.
fn in_walks(
    n: usize,
    out: &mut [f64],
    mut walk: impl FnMut([usize; WALK_LANES]) -> [f64; WALK_LANES],
) {
    assert_eq!(n, out.len(), "one value per point");
    for (g, o) in out.chunks_mut(WALK_LANES).enumerate() {
        let at = std::array::from_fn(|l| g * WALK_LANES + l.min(o.len() - 1));
        let w = walk(at);
        o.copy_from_slice(&w[..o.len()]);
    }
}

/// Adds triangle `t`'s half solid angle seen from each lane of `q` set in `open` to that
/// lane's sum: [`solid_angle_half`] for all lanes at once (the same operations lane by lane,
/// laid out for the vectoriser), then the pushes.
#[inline(always)]
fn push_angles<const L: usize>(
    near: &mut [AngleSum; L],
    open: u16,
    q: &[[f64; L]; 3],
    [a, b, c]: [DVec3; 3],
) {
    let mut den = [0.0; L];
    let mut det = [0.0; L];
    for l in 0..L {
        let (qx, qy, qz) = (q[0][l], q[1][l], q[2][l]);
        let (ax, ay, az) = (a.x - qx, a.y - qy, a.z - qz);
        let (bx, by, bz) = (b.x - qx, b.y - qy, b.z - qz);
        let (cx, cy, cz) = (c.x - qx, c.y - qy, c.z - qz);
        // `DVec3::length`, `dot` and `cross` as glam computes them.
        let la = (ax * ax + ay * ay + az * az).sqrt();
        let lb = (bx * bx + by * by + bz * bz).sqrt();
        let lc = (cx * cx + cy * cy + cz * cz).sqrt();
        let (kx, ky, kz) = (by * cz - cy * bz, bz * cx - cz * bx, bx * cy - cx * by);
        det[l] = ax * kx + ay * ky + az * kz;
        let ab = ax * bx + ay * by + az * bz;
        let bc = bx * cx + by * cy + bz * cz;
        let ca = cx * ax + cy * ay + cz * az;
        den[l] = la * lb * lc + ab * lc + bc * la + ca * lb;
    }
    for l in 0..L {
        if open & (1 << l) != 0 {
            near[l].push((den[l], det[l]));
        }
    }
}

/// Which half of the complex plane an argument lies in: 1 for `(0, pi]` (the negative real
/// axis included), 0 for exactly 0 (the positive real axis, and 0 itself), -1 for `(-pi, 0)`.
#[inline(always)]
fn half(re: f64, im: f64) -> i8 {
    let upper = im > 0.0 || (im == 0.0 && re < 0.0);
    i8::from(upper) - i8::from(im < 0.0)
}

/// A sum of arguments of complex numbers kept as their product and a count of whole turns:
/// the sum of many triangles' solid angles with one `atan2` at the end instead of one per
/// triangle (`atan2` was a third of the fast winding number's time on CAD meshes).
///
/// Multiplying by `z` adds `arg z` in `(-pi, pi]` to the running argument, which lands in
/// `(-2 pi, 2 pi]`; the turn count takes the wrap. It is read off the half planes of the two
/// factors and of the *computed* product, so it agrees with whatever side of the real axis
/// rounding put the product on: two upper factors wrap (+1) when their product is not upper,
/// two lower ones (-1) when it is not lower, and mixed factors never do (their sum is inside
/// `(-pi, pi)`, and near the negative axis both terms of the product's imaginary part have
/// the sign that keeps it on the right side). The product is rescaled by its size when that
/// leaves `[1e-150, 1e150]`, so it neither overflows nor loses precision.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AngleSum {
    re: f64,
    im: f64,
    turns: i64,
}

impl Default for AngleSum {
    fn default() -> Self {
        AngleSum {
            re: 1.0,
            im: 0.0,
            turns: 0,
        }
    }
}

impl AngleSum {
    /// Adds `arg(re + i im)`; `0` (a degenerate triangle, or a point on one's corner) adds
    /// nothing. Branch-free but for the rare rescale: the half planes of solid angles are
    /// unpredictable.
    #[inline(always)]
    pub(crate) fn push(&mut self, (re, im): (f64, f64)) {
        // 0 would zero the product: make it 1 (no angle, like every positive real).
        let re = if re == 0.0 && im == 0.0 { 1.0 } else { re };
        let hz = half(re, im);
        let hu = half(self.re, self.im);
        let pr = self.re * re - self.im * im;
        let pi = self.re * im + self.im * re;
        let hp = half(pr, pi);
        // Two upper factors wrap (+1) unless the product is upper, two lower ones (-1) unless
        // it is lower; `hu` is that wrap's sign, and a zero factor never wraps.
        self.turns += i64::from((hu == hz) & (hp != hu)) * hu as i64;
        let m = pr.abs() + pi.abs();
        if (1e-150..=1e150).contains(&m) || m == 0.0 {
            self.re = pr;
            self.im = pi;
        } else {
            self.re = pr / m;
            self.im = pi / m;
        }
    }

    /// The sum of the arguments, in turns (radians over 2 pi): with arguments that are half
    /// solid angles, the winding number.
    #[inline]
    pub(crate) fn turns(&self) -> f64 {
        let arg = if self.im == 0.0 && self.re < 0.0 {
            std::f64::consts::PI
        } else {
            self.im.atan2(self.re)
        };
        self.turns as f64 + arg * (0.5 * std::f64::consts::FRAC_1_PI)
    }
}

/// Exact winding number of `mesh` at `p`: the sum of all solid angles over 4 pi. Cost O(triangles);
/// the oracle for [`FastWinding`].
#[must_use]
pub fn winding_number_exact(mesh: &TriMesh, p: Vec3) -> f64 {
    let mut s = 0.0;
    for t in 0..mesh.num_triangles() {
        let [a, b, c] = mesh.triangle(t);
        s += solid_angle(p, a, b, c);
    }
    s * INV_4PI
}

/// The part of a BVH node the traversal reads at every visit, 32 bytes: where the node's
/// expansion is centred, how far it reaches, and the node's links.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
struct Far {
    /// Area-weighted centroid of the node's triangles, rounded to f32 (the moments are taken
    /// about the rounded point, so the rounding loses nothing).
    center: Vec3,
    /// Squared radius around `center` holding every corner (rounded up).
    radius2: f32,
    /// Right child, or `LEAF`.
    right: u32,
    /// A leaf's triangles: `start..end` of [`FastWinding`]'s `tris`, or of its `pieces` when
    /// `pieces` is 1.
    start: u32,
    end: u32,
    pieces: u32,
}

impl Far {
    /// The links of tree node `n` (centre and radius come with the moments).
    fn of(n: &Node, pieces: u32) -> Far {
        Far {
            center: Vec3::ZERO,
            radius2: 0.0,
            right: n.right,
            start: n.start,
            end: n.end,
            pieces,
        }
    }
}

/// The node's far-field expansion, read only where it is used: the moments of the node's
/// triangles about `center` reduced to the polynomial in `r = center - q` that the expansion
/// contracts them with. In f32: the expansion's own error (order 3 in `radius / distance`)
/// is far larger than the rounding.
#[derive(Clone, Copy, Debug)]
struct Coefficients {
    /// Order 0: `N = sum_t a_t n_t`, the area-weighted normal.
    n: [f32; 3],
    /// Order 1: the first moment `M1_ij = sum_t a_t n_t,i (c_t - center)_j` as the quadratic
    /// form `r^T M1 r` (xx, yy, zz, xy, xz, yz; its trace is the sum of the first three).
    q: [f32; 6],
    /// Order 2, linear part: `v_k = 2 sum_i M2_i,ik + tr M2_k` with
    /// `M2_i = sum_t n_t,i * integral over t of (x - center)(x - center)^T dA`.
    v: [f32; 3],
    /// Order 2, cubic part: `sum_ijk M2_i,jk r_i r_j r_k` as a cubic polynomial (xxx, yyy, zzz,
    /// xxy, xxz, yyx, yyz, zzx, zzy, xyz).
    c: [f32; 10],
}

/// The hierarchical approximation of the winding number (Barill et al. 2018) over a
/// [`MeshBvh`].
#[derive(Clone, Debug)]
pub struct FastWinding {
    far: Vec<Far>,
    coefficients: Vec<Coefficients>,
    /// The mesh's triangles in the tree's order, where a leaf keeps them whole.
    tris: Vec<[Vec3; 3]>,
    /// Pieces of the long triangles, in f64 so that they tile their triangle exactly.
    pieces: Vec<[DVec3; 3]>,
    /// Accuracy parameter: a node is expanded when the query is farther than `beta * radius`.
    pub beta: f64,
    /// Expansion order, 0 to 2.
    pub order: u8,
}

/// Default `beta` (Barill et al. use 2).
pub const DEFAULT_BETA: f64 = 2.0;

/// `beta` of the coarse pass of [`FastWinding::winding_number_for_side`]. Its worst error
/// against the exact winding number, over 4,000 points per corpus mesh (half of them near the
/// surface), is 0.108 (2CylinderEngine.glb, featuretype.obj), against 0.013 at `beta` 2.
pub const COARSE_BETA: f64 = 1.25;

/// How far from 1/2 a coarse estimate must be to decide a side: nearly three times its worst
/// error (the test `coarse_estimates_stay_within_half_the_clearance` holds it under half).
pub const COARSE_CLEAR: f64 = 0.3;

/// Points per call of [`FastWinding::winding_numbers_for_side`].
pub const WINDING_LANES: usize = 4;

/// Points per walk of the batch methods ([`FastWinding::winding_numbers_about_into`],
/// [`FastWinding::winding_numbers_into`]; at most 16, the lane masks' bits). Eight rather than
/// four: the points a bake leaves to a winding number lie by a surface, side by side, and walk
/// nearly the same nodes (signs at 128³: beetle 0.143 to 0.108 s, `TestScene.gltf` 0.160 to
/// 0.145 s, the bunny 0.065 to 0.060 s; the engine and the teapot even). Sixteen rather than
/// eight (AVX-512 EPYC, the walk in its AVX2 build; min of 3 alternated runs at 256³):
/// `TestScene.gltf` 0.534 to 0.468 s, beetle 0.617 to 0.567 s; the bunny, the engine, suzanne
/// and the teapot at 128³ even, and `query` of 500k points no slower.
pub const WALK_LANES: usize = 16;

impl FastWinding {
    /// The tree of `bvh` with its long triangles cut into pieces, and per-node moments
    /// (computed in parallel, in f64).
    ///
    /// A node's expansion is only good beyond `beta` times its radius, and a leaf holding one
    /// long triangle has the radius of that triangle: every query within twice its length
    /// sums it exactly, with its leaf mates. CAD meshes are full of such slivers (cylinders
    /// of full-length strips): on 2CylinderEngine.glb a query summed 789 triangles exactly.
    /// Triangles longer than [`CUT_FACTOR`] times the mesh's median longest edge are
    /// therefore cut by longest-edge bisection, and their leaf becomes a small tree over the
    /// pieces, so far pieces are expanded like any other node. The pieces' corners are exact
    /// midpoints in f64 (sums of two f32 or of two earlier midpoints), so they tile the
    /// triangle and the winding number is the same sum of solid angles.
    #[must_use]
    pub fn build(bvh: &MeshBvh) -> FastWinding {
        FastWinding::build_cut(&bvh.tris).unwrap_or_else(|| FastWinding::over_mesh_tree(bvh))
    }

    /// The fast winding number over the mesh tree as it is, nothing cut.
    pub(crate) fn over_mesh_tree(bvh: &MeshBvh) -> FastWinding {
        FastWinding::over_mesh_tree_in(bvh, 1)
    }

    /// [`FastWinding::over_mesh_tree`] on the calling thread alone: for a build on first use
    /// from inside a parallel pass, which must not wait on rayon jobs (the waiting thread could
    /// take another job of the same pass, which would wait on the same build).
    pub(crate) fn over_mesh_tree_serial(bvh: &MeshBvh) -> FastWinding {
        FastWinding::over_mesh_tree_in(bvh, usize::MAX)
    }

    /// The mesh tree's expansion, its parallel passes split no finer than `min_len` nodes.
    fn over_mesh_tree_in(bvh: &MeshBvh, min_len: usize) -> FastWinding {
        let far = bvh.nodes.iter().map(|n| Far::of(n, 0)).collect();
        let ranges = bvh.nodes.iter().map(|n| [n.start, n.end, 0, 0]).collect();
        FastWinding::finish(far, ranges, bvh.tris.clone(), Vec::new(), min_len)
    }

    /// [`FastWinding::build`] for triangles with some to cut, from the triangles alone (so it
    /// can run beside the mesh tree's build); `None` when nothing is long enough to cut, and
    /// the mesh tree serves as it is.
    #[must_use]
    pub fn build_cut(triangles: &[[Vec3; 3]]) -> Option<FastWinding> {
        CutPlan::new(triangles).map(|plan| plan.finish(&[]))
    }

    /// Moments of every node (in parallel, in f64) for a laid-out tree; parallel passes split
    /// no finer than `min_len` nodes (`usize::MAX`: all on the calling thread).
    fn finish(
        mut far: Vec<Far>,
        ranges: Vec<[u32; 4]>,
        tris: Vec<[Vec3; 3]>,
        pieces: Vec<[DVec3; 3]>,
        min_len: usize,
    ) -> FastWinding {
        // Leaves directly, in parallel; inner nodes from their children, children first
        // (depth-first order puts them after their parent).
        let mut moments: Vec<Moments> = far
            .par_iter()
            .zip(ranges.par_iter())
            .with_min_len(min_len)
            .map(|(f, &[s, e, ps, pe])| {
                if f.right == LEAF {
                    leaf_moments(
                        &tris[s as usize..e as usize],
                        &pieces[ps as usize..pe as usize],
                    )
                } else {
                    Moments::default()
                }
            })
            .collect();
        for i in (0..far.len()).rev() {
            if far[i].right != LEAF {
                moments[i] = merge_moments(&moments[i + 1], &moments[far[i].right as usize]);
            }
        }
        let coefficients: Vec<Coefficients> = moments
            .par_iter()
            .with_min_len(min_len)
            .map(reduce)
            .collect();
        far.par_iter_mut()
            .zip(ranges.par_iter())
            .zip(moments.par_iter())
            .with_min_len(min_len)
            .for_each(|((f, &[s, e, ps, pe]), m)| {
                f.center = m.center;
                f.radius2 = radius2(
                    m.center,
                    &tris[s as usize..e as usize],
                    &pieces[ps as usize..pe as usize],
                );
            });
        FastWinding {
            far,
            coefficients,
            tris,
            pieces,
            beta: DEFAULT_BETA,
            order: 2,
        }
    }

    /// Triangles whole and cut (the second count includes each cut triangle's pieces).
    #[must_use]
    pub fn triangle_counts(&self) -> (usize, usize) {
        (self.tris.len(), self.pieces.len())
    }

    /// Approximate winding number at `p`. Exact (up to rounding) where every node near `p` is
    /// opened down to its triangles, i.e. within `beta * radius` of every leaf centroid.
    ///
    /// The exact near field is summed as one complex product (one `atan2` per query), the far
    /// field as the nodes' expansions.
    #[must_use]
    pub fn winding_number(&self, p: Vec3, stack: &mut Vec<u32>) -> f64 {
        self.sum(p, self.beta * self.beta, stack)
    }

    /// A winding number for deciding sides of 1/2: the coarse estimate (`beta` =
    /// [`COARSE_BETA`]) where it is farther than [`COARSE_CLEAR`]` + margin` from 1/2, else
    /// [`FastWinding::winding_number`].
    ///
    /// Compared with `0.5 + m` or `0.5 - m` for any `m <= margin`, or rounded where the winding
    /// number is an integer (closed meshes), the value gives the same answers as
    /// [`FastWinding::winding_number`]: the coarse estimate is only taken where its error
    /// (at most 0.11 over the corpus, 0.3 allowed) cannot carry it across. Most of a mesh's
    /// queries are far from 1/2 (0 or 1, away from holes), and the coarse pass opens far fewer
    /// nodes: 3.2 times less work on 2CylinderEngine.glb, 2.6 on the bunny (200k points).
    #[must_use]
    pub fn winding_number_for_side(&self, p: Vec3, margin: f64, stack: &mut Vec<u32>) -> f64 {
        self.winding_number_about(p, 0.5, margin, stack)
    }

    /// [`FastWinding::winding_number_for_side`] about any `level`: the coarse estimate where it
    /// is farther than [`COARSE_CLEAR`]` + margin` from `level`, else the full evaluation.
    /// Comparisons with `level +- m`, `m <= margin`, answer as the full value's would.
    #[must_use]
    pub fn winding_number_about(
        &self,
        p: Vec3,
        level: f64,
        margin: f64,
        stack: &mut Vec<u32>,
    ) -> f64 {
        if self.beta > COARSE_BETA {
            let w = self.sum(p, COARSE_BETA * COARSE_BETA, stack);
            if (w - level).abs() > COARSE_CLEAR + margin {
                return w;
            }
        }
        self.winding_number(p, stack)
    }

    /// [`FastWinding::winding_number_for_side`] at [`WINDING_LANES`] points at once: lane `l`
    /// of the result is bit for bit `winding_number_for_side(ps[l], margin, ..)`. One walk of
    /// the tree serves all four (each lane leaves it where the scalar walk would: its own
    /// expansions and leaves, in the same order), so nearby points share the node loads and
    /// the branches.
    #[must_use]
    pub fn winding_numbers_for_side(
        &self,
        ps: &[Vec3; WINDING_LANES],
        margin: f64,
        stack: &mut Vec<(u32, u16)>,
    ) -> [f64; WINDING_LANES] {
        self.winding_numbers_about(ps, &[0.5; WINDING_LANES], margin, stack)
    }

    /// [`FastWinding::winding_number_about`] at [`WINDING_LANES`] points at once, each about
    /// its own level: lane `l` is bit for bit `winding_number_about(ps[l], levels[l], margin,
    /// ..)` (one walk for all four, as [`FastWinding::winding_numbers_for_side`]).
    #[must_use]
    pub fn winding_numbers_about(
        &self,
        ps: &[Vec3; WINDING_LANES],
        levels: &[f64; WINDING_LANES],
        margin: f64,
        stack: &mut Vec<(u32, u16)>,
    ) -> [f64; WINDING_LANES] {
        self.about_lanes(ps, levels, margin, stack)
    }

    /// [`FastWinding::winding_numbers_about`] for `L` lanes (at most 8).
    fn about_lanes<const L: usize>(
        &self,
        ps: &[Vec3; L],
        levels: &[f64; L],
        margin: f64,
        stack: &mut Vec<(u32, u16)>,
    ) -> [f64; L] {
        let all = u16::MAX >> (16 - L);
        let mut w = [0.0; L];
        let mut rest = all;
        if self.beta > COARSE_BETA {
            w = self.sum_lanes(ps, all, COARSE_BETA * COARSE_BETA, stack);
            rest = 0;
            for (l, (&v, &level)) in w.iter().zip(levels).enumerate() {
                rest |= u16::from((v - level).abs() <= COARSE_CLEAR + margin) << l;
            }
        }
        if rest != 0 {
            let full = self.sum_lanes(ps, rest, self.beta * self.beta, stack);
            for l in 0..L {
                if rest & (1 << l) != 0 {
                    w[l] = full[l];
                }
            }
        }
        w
    }

    /// [`FastWinding::winding_number_about`] at every point of `ps` into `out`, about
    /// `level(i)` for point `i`, [`WALK_LANES`] consecutive points to a walk of the tree (pass
    /// points in spatial order): the same values.
    pub fn winding_numbers_about_into(
        &self,
        ps: &[Vec3],
        level: impl Fn(usize) -> f64,
        margin: f64,
        out: &mut [f64],
        stack: &mut Vec<(u32, u16)>,
    ) {
        in_walks(ps.len(), out, |at| {
            let levels = at.map(&level);
            self.about_lanes(&at.map(|i| ps[i]), &levels, margin, stack)
        });
    }

    /// [`FastWinding::winding_number`] (the full evaluation, no coarse pass) at every point of
    /// `ps` into `out`, [`WALK_LANES`] consecutive points to a walk of the tree: the same
    /// values. For points known to be near 1/2, where the coarse pass of
    /// [`FastWinding::winding_numbers_about_into`] would be walked for nothing; compared with
    /// 1/2 the values decide as that method's do.
    pub fn winding_numbers_into(&self, ps: &[Vec3], out: &mut [f64], stack: &mut Vec<(u32, u16)>) {
        let all = u16::MAX >> (16 - WALK_LANES);
        in_walks(ps.len(), out, |at| {
            self.sum_lanes(&at.map(|i| ps[i]), all, self.beta * self.beta, stack)
        });
    }

    /// [`FastWinding::sum`] for the lanes of `ps` set in `active` (the others come back 0).
    fn sum_lanes<const L: usize>(
        &self,
        ps: &[Vec3; L],
        active: u16,
        beta2: f64,
        stack: &mut Vec<(u32, u16)>,
    ) -> [f64; L] {
        #[cfg(target_arch = "x86_64")]
        match crate::query::packet::simd_level() {
            // SAFETY: `simd_level` checked that the CPU supports the enabled features.
            crate::query::packet::SimdLevel::Avx512 => {
                return unsafe { self.sum_lanes_avx512(ps, active, beta2, stack) };
            }
            // SAFETY: `simd_level` checked that the CPU has AVX2 and FMA.
            crate::query::packet::SimdLevel::Avx2 => {
                return unsafe { self.sum_lanes_avx2(ps, active, beta2, stack) };
            }
            crate::query::packet::SimdLevel::Baseline => {}
        }
        self.sum_lanes_impl(ps, active, beta2, stack)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma")]
    fn sum_lanes_avx512<const L: usize>(
        &self,
        ps: &[Vec3; L],
        active: u16,
        beta2: f64,
        stack: &mut Vec<(u32, u16)>,
    ) -> [f64; L] {
        self.sum_lanes_impl(ps, active, beta2, stack)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn sum_lanes_avx2<const L: usize>(
        &self,
        ps: &[Vec3; L],
        active: u16,
        beta2: f64,
        stack: &mut Vec<(u32, u16)>,
    ) -> [f64; L] {
        self.sum_lanes_impl(ps, active, beta2, stack)
    }

    /// The walk of [`FastWinding::sum`] for several points: a node's far lanes take its
    /// expansion, its near lanes go on to its children (or its triangles), each lane visiting
    /// exactly the nodes its own walk would, in the same order, so every lane's sums are the
    /// scalar walk's, operation for operation (Rust does not fuse multiply-adds, whatever the
    /// target features).
    #[inline(always)]
    fn sum_lanes_impl<const L: usize>(
        &self,
        ps: &[Vec3; L],
        active: u16,
        beta2: f64,
        stack: &mut Vec<(u32, u16)>,
    ) -> [f64; L] {
        let q = ps.map(Vec3::as_dvec3);
        let qs = [q.map(|v| v.x), q.map(|v| v.y), q.map(|v| v.z)];
        let [qx, qy, qz] = qs;
        let mut sum = [0.0; L];
        let mut near = [AngleSum::default(); L];
        stack.clear();
        stack.push((0, active));
        while let Some((n, mask)) = stack.pop() {
            let f = &self.far[n as usize];
            let c = f.center.as_dvec3();
            let limit = beta2 * f64::from(f.radius2);
            let mut r = [[0.0; L]; 3];
            let mut d2 = [0.0; L];
            let mut far = 0u16;
            for l in 0..L {
                // `DVec3::length_squared` of `c - q`, term by term.
                let (x, y, z) = (c.x - qx[l], c.y - qy[l], c.z - qz[l]);
                (r[0][l], r[1][l], r[2][l]) = (x, y, z);
                d2[l] = x * x + y * y + z * z;
                far |= u16::from(d2[l] > limit) << l;
            }
            far &= mask;
            if far != 0 {
                // Every lane's expansion, kept where it is far.
                let e = self.expansions(&self.coefficients[n as usize], &r, &d2);
                for l in 0..L {
                    sum[l] += if far & (1 << l) != 0 { e[l] } else { 0.0 };
                }
            }
            let open = mask & !far;
            if open == 0 {
                continue;
            }
            if f.right == LEAF {
                let range = f.start as usize..f.end as usize;
                if f.pieces == 0 {
                    for &t in &self.tris[range] {
                        push_angles(&mut near, open, &qs, t.map(Vec3::as_dvec3));
                    }
                } else {
                    for &t in &self.pieces[range] {
                        push_angles(&mut near, open, &qs, t);
                    }
                }
            } else {
                stack.push((f.right, open));
                stack.push((n + 1, open));
            }
        }
        let mut out = [0.0; L];
        for l in 0..L {
            if active & (1 << l) != 0 {
                out[l] = sum[l] * INV_4PI + near[l].turns();
            }
        }
        out
    }

    /// The tree walk of [`FastWinding::winding_number`] with `beta^2 = beta2`.
    fn sum(&self, p: Vec3, beta2: f64, stack: &mut Vec<u32>) -> f64 {
        let q = p.as_dvec3();
        let mut sum = 0.0;
        let mut near = AngleSum::default();
        stack.clear();
        stack.push(0);
        while let Some(n) = stack.pop() {
            let f = &self.far[n as usize];
            let r = f.center.as_dvec3() - q;
            let d2 = r.length_squared();
            if d2 > beta2 * f64::from(f.radius2) {
                sum += self.expansion(&self.coefficients[n as usize], r, d2);
                continue;
            }
            if f.right == LEAF {
                let range = f.start as usize..f.end as usize;
                if f.pieces == 0 {
                    for &t in &self.tris[range] {
                        near.push(solid_angle_half(q, t.map(Vec3::as_dvec3)));
                    }
                } else {
                    for &t in &self.pieces[range] {
                        near.push(solid_angle_half(q, t));
                    }
                }
            } else {
                stack.push(f.right);
                stack.push(n + 1);
            }
        }
        sum * INV_4PI + near.turns()
    }

    /// [`FastWinding::expansion`] for every lane of `r = (x, y, z)` (lanes of coordinates),
    /// in the same operations lane by lane (so each lane's value is the scalar one's, bit for
    /// bit), one loop per term so that each is four lanes to a vector. A lane at the centre
    /// gives infinity or NaN; the caller drops it.
    #[inline(always)]
    fn expansions<const L: usize>(
        &self,
        m: &Coefficients,
        r: &[[f64; L]; 3],
        d2: &[f64; L],
    ) -> [f64; L] {
        let f = |a: f32| f64::from(a);
        let [x, y, z] = r;
        let (n, q, v, c) = (m.n.map(f), m.q.map(f), m.v.map(f), m.c.map(f));
        let mut inv2 = [0.0; L];
        let mut inv3 = [0.0; L];
        let mut w = [0.0; L];
        for l in 0..L {
            let inv = 1.0 / d2[l].sqrt();
            inv2[l] = inv * inv;
            inv3[l] = inv2[l] * inv;
            w[l] = x[l] * n[0] + y[l] * n[1] + z[l] * n[2];
        }
        if self.order >= 1 {
            let trace = q[0] + q[1] + q[2];
            for l in 0..L {
                let (x, y, z) = (x[l], y[l], z[l]);
                let form =
                    x * (x * q[0] + y * q[3] + z * q[4]) + y * (y * q[1] + z * q[5]) + z * z * q[2];
                w[l] += trace - 3.0 * form * inv2[l];
            }
        }
        if self.order >= 2 {
            for l in 0..L {
                let (x, y, z) = (x[l], y[l], z[l]);
                let lin = x * v[0] + y * v[1] + z * v[2];
                let cub = x * x * (x * c[0] + y * c[3] + z * c[4])
                    + y * y * (y * c[1] + x * c[5] + z * c[6])
                    + z * z * (z * c[2] + x * c[7] + y * c[8])
                    + x * y * z * c[9];
                w[l] += inv2[l] * (-1.5 * lin + 7.5 * cub * inv2[l]);
            }
        }
        for l in 0..L {
            w[l] *= inv3[l];
        }
        w
    }

    /// Taylor expansion of `sum_t integral_t F(x - q) . n_t dA` about the node centre, with
    /// `F(r) = r / (4 pi |r|^3)` and `r = center - q`, without the `1 / (4 pi)`:
    /// - order 0, `F(r) . N`;
    /// - order 1, `J : M1` with `J_ij = (delta_ij - 3 r_i r_j / |r|^2) / |r|^3`;
    /// - order 2, `1/2 H : M2` with
    ///   `H_ijk = -3 (d_ij r_k + d_ik r_j + d_jk r_i) / |r|^5 + 15 r_i r_j r_k / |r|^7`.
    #[inline]
    fn expansion(&self, m: &Coefficients, r: DVec3, d2: f64) -> f64 {
        let inv = 1.0 / d2.sqrt();
        let inv2 = inv * inv;
        let inv3 = inv2 * inv;
        let f = |a: f32| f64::from(a);
        let (x, y, z) = (r.x, r.y, r.z);
        let mut w = x * f(m.n[0]) + y * f(m.n[1]) + z * f(m.n[2]);
        if self.order >= 1 {
            let q = &m.q;
            let trace = f(q[0]) + f(q[1]) + f(q[2]);
            let form = x * (x * f(q[0]) + y * f(q[3]) + z * f(q[4]))
                + y * (y * f(q[1]) + z * f(q[5]))
                + z * z * f(q[2]);
            w += trace - 3.0 * form * inv2;
        }
        if self.order >= 2 {
            let c = &m.c;
            let lin = x * f(m.v[0]) + y * f(m.v[1]) + z * f(m.v[2]);
            let cub = x * x * (x * f(c[0]) + y * f(c[3]) + z * f(c[4]))
                + y * y * (y * f(c[1]) + x * f(c[5]) + z * f(c[6]))
                + z * z * (z * f(c[2]) + x * f(c[7]) + y * f(c[8]))
                + x * y * z * f(c[9]);
            w += inv2 * (-1.5 * lin + 7.5 * cub * inv2);
        }
        w * inv3
    }
}

/// The cut winding tree's shape: the pieces of every triangle (longest-edge bisection) and
/// their tree. Nothing in it depends on the triangles' orientation (the cuts depend on edge
/// lengths, the tree on boxes), so it is planned from the mesh as given, beside the
/// orientation repair, and [`CutPlan::finish`] turns the pieces of the repaired triangles.
pub(crate) struct CutPlan {
    nodes: Vec<Node>,
    /// Pieces in tree order, with the triangle each tiles.
    pieces: Vec<([DVec3; 3], u32)>,
}

impl CutPlan {
    /// The plan for `triangles`, or `None` when none is long enough to cut.
    pub(crate) fn new(triangles: &[[Vec3; 3]]) -> Option<CutPlan> {
        let limit2 = cut_length(triangles).powi(2);
        let long = |t: &[Vec3; 3]| longest_edge2(&t.map(Vec3::as_dvec3)) > limit2;
        if !triangles.iter().any(long) {
            return None;
        }
        // Everything goes into one soup with its own tree, so that pieces of different long
        // triangles near each other share nodes. Cut in parallel, in the triangles' order
        // (rayon's collect keeps it).
        const CHUNK: usize = 4096;
        let soup: Vec<([DVec3; 3], u32)> = triangles
            .par_chunks(CHUNK)
            .enumerate()
            .flat_map_iter(|(c, chunk)| {
                let mut out = Vec::with_capacity(chunk.len() * 2);
                let mut cut = Vec::new();
                for (i, t) in chunk.iter().enumerate() {
                    cut.clear();
                    cut_triangle(t.map(Vec3::as_dvec3), limit2, &mut cut);
                    let id = (c * CHUNK + i) as u32;
                    out.extend(cut.iter().map(|&p| (p, id)));
                }
                out
            })
            .collect();
        let rounded: Vec<[Vec3; 3]> = soup
            .par_iter()
            .map(|(t, _)| t.map(DVec3::as_vec3))
            .collect();
        let (nodes, order) = tree_over(&rounded);
        drop(rounded);
        let pieces = order.par_iter().map(|&i| soup[i as usize]).collect();
        Some(CutPlan { nodes, pieces })
    }

    /// The fast winding number over the plan's tree, each piece turned with its triangle where
    /// `flipped` says the repair reversed it (`[a, b, c]` to `[a, c, b]`, as the repair does;
    /// an empty `flipped` turns nothing).
    pub(crate) fn finish(self, flipped: &[bool]) -> FastWinding {
        let pieces: Vec<[DVec3; 3]> = self
            .pieces
            .into_par_iter()
            .map(|([a, b, c], t)| {
                if flipped.get(t as usize).copied().unwrap_or(false) {
                    [a, c, b]
                } else {
                    [a, b, c]
                }
            })
            .collect();
        let far = self.nodes.par_iter().map(|n| Far::of(n, 1)).collect();
        let ranges = self
            .nodes
            .par_iter()
            .map(|n| [0, 0, n.start, n.end])
            .collect();
        FastWinding::finish(far, ranges, Vec::new(), pieces, 1)
    }
}

/// Triangles longer than this many times the mesh's median longest edge are cut into pieces
/// for the winding tree.
pub const CUT_FACTOR: f64 = 4.0;

/// Most bisection levels per triangle (at most `2^MAX_CUT_DEPTH` pieces).
const MAX_CUT_DEPTH: u32 = 8;

/// The longest edge beyond which a triangle is cut: [`CUT_FACTOR`] times the median longest
/// edge (infinite for an empty mesh).
fn cut_length(tris: &[[Vec3; 3]]) -> f64 {
    let mut longest: Vec<f64> = tris
        .iter()
        .map(|t| longest_edge2(&t.map(Vec3::as_dvec3)))
        .collect();
    if longest.is_empty() {
        return f64::INFINITY;
    }
    let mid = longest.len() / 2;
    let (_, median2, _) = longest.select_nth_unstable_by(mid, f64::total_cmp);
    CUT_FACTOR * median2.sqrt()
}

/// Squared length of a triangle's longest edge.
fn longest_edge2([a, b, c]: &[DVec3; 3]) -> f64 {
    (a - b)
        .length_squared()
        .max((b - c).length_squared())
        .max((c - a).length_squared())
}

/// Cuts a triangle by longest-edge bisection until no edge is longer than `limit2.sqrt()`
/// (or [`MAX_CUT_DEPTH`] levels), appending the pieces. Every new corner is the midpoint of
/// an edge, so the pieces tile the triangle and keep its orientation.
fn cut_triangle(t: [DVec3; 3], limit2: f64, out: &mut Vec<[DVec3; 3]>) {
    let mut stack = vec![(t, 0u32)];
    while let Some(([a, b, c], depth)) = stack.pop() {
        let (ab, bc, ca) = (
            (a - b).length_squared(),
            (b - c).length_squared(),
            (c - a).length_squared(),
        );
        let l = ab.max(bc).max(ca);
        if l <= limit2 || depth >= MAX_CUT_DEPTH {
            out.push([a, b, c]);
            continue;
        }
        let d = depth + 1;
        if ab == l {
            let m = (a + b) * 0.5;
            stack.push(([a, m, c], d));
            stack.push(([m, b, c], d));
        } else if bc == l {
            let m = (b + c) * 0.5;
            stack.push(([a, b, m], d));
            stack.push(([a, m, c], d));
        } else {
            let m = (c + a) * 0.5;
            stack.push(([a, b, m], d));
            stack.push(([m, b, c], d));
        }
    }
}

/// A node's moments in f64 about its own centre, before reduction: what a parent adds up.
#[derive(Clone, Copy, Debug, Default)]
struct Moments {
    area: f64,
    /// `sum_t a_t c_t` (area-weighted centroids).
    weighted: DVec3,
    /// The expansion centre: the area centroid rounded to f32.
    center: Vec3,
    /// Order 0: `sum_t a_t n_t`.
    n: DVec3,
    /// Order 1: row i is `sum_t a_t n_t,i (c_t - center)`.
    m1: [DVec3; 3],
    /// Order 2: `M2_i = sum_t n_t,i * integral over t of (x - center)(x - center)^T dA`, as
    /// (xx, yy, zz, xy, xz, yz).
    m2: [[f64; 6]; 3],
}

/// The moments of a leaf's triangles, directly.
fn leaf_moments(tris: &[[Vec3; 3]], pieces: &[[DVec3; 3]]) -> Moments {
    let all = || {
        tris.iter()
            .map(|t| t.map(Vec3::as_dvec3))
            .chain(pieces.iter().copied())
    };
    let mut m = Moments::default();
    for [a, b, c] in all() {
        let an = 0.5 * (b - a).cross(c - a); // area-weighted normal
        let area = an.length();
        m.area += area;
        m.weighted += area * (a + b + c) / 3.0;
        m.n += an;
    }
    m.center = if m.area > 0.0 {
        (m.weighted / m.area).as_vec3()
    } else {
        // All degenerate: any point of the set works; the moments are all zero.
        all().next().map_or(Vec3::ZERO, |t| t[0].as_vec3())
    };
    let cd = m.center.as_dvec3();
    for t in all() {
        let [a, b, c] = t.map(|v| v - cd);
        let an = 0.5 * (b - a).cross(c - a);
        if an.length() == 0.0 {
            continue;
        }
        let ct = (a + b + c) / 3.0;
        // integral over the triangle of x x^T = area / 12 * (sum_v v v^T + 9 c c^T).
        let (oa, ob, oc, occ) = (outer(a), outer(b), outer(c), outer(ct));
        for i in 0..3 {
            m.m1[i] += an[i] * ct;
            for k in 0..6 {
                // an[i] = area * n_i, and the integral carries the area factor.
                m.m2[i][k] += an[i] * (oa[k] + ob[k] + oc[k] + 9.0 * occ[k]) / 12.0;
            }
        }
    }
    m
}

/// `u u^T` as (xx, yy, zz, xy, xz, yz).
#[inline]
fn outer(u: DVec3) -> [f64; 6] {
    [
        u.x * u.x,
        u.y * u.y,
        u.z * u.z,
        u.x * u.y,
        u.x * u.z,
        u.y * u.z,
    ]
}

/// The moments of two children together, about the parent's centre: the children's moments
/// moved by `d = child centre - parent centre` (`M1 += N d^T`,
/// `M2_i += M1_i d^T + d M1_i^T + N_i d d^T`) and added.
fn merge_moments(l: &Moments, r: &Moments) -> Moments {
    let area = l.area + r.area;
    let weighted = l.weighted + r.weighted;
    let center = if area > 0.0 {
        (weighted / area).as_vec3()
    } else {
        l.center
    };
    let mut m = Moments {
        area,
        weighted,
        center,
        n: l.n + r.n,
        ..Moments::default()
    };
    for k in [l, r] {
        let d = k.center.as_dvec3() - center.as_dvec3();
        let dd = outer(d);
        for i in 0..3 {
            let a = k.m1[i];
            m.m1[i] += a + k.n[i] * d;
            let cross = [
                2.0 * a.x * d.x,
                2.0 * a.y * d.y,
                2.0 * a.z * d.z,
                a.x * d.y + a.y * d.x,
                a.x * d.z + a.z * d.x,
                a.y * d.z + a.z * d.y,
            ];
            for c in 0..6 {
                m.m2[i][c] += k.m2[i][c] + cross[c] + k.n[i] * dd[c];
            }
        }
    }
    m
}

/// Squared distance from `center` to the farthest corner, rounded up to f32 so that the
/// opening test never trusts an expansion the f64 radius would not.
fn radius2(center: Vec3, tris: &[[Vec3; 3]], pieces: &[[DVec3; 3]]) -> f32 {
    let c = center.as_dvec3();
    let mut r2: f64 = 0.0;
    for t in tris {
        for v in t {
            r2 = r2.max((v.as_dvec3() - c).length_squared());
        }
    }
    for t in pieces {
        for v in t {
            r2 = r2.max((*v - c).length_squared());
        }
    }
    let f = r2 as f32;
    if f64::from(f) < r2 { f.next_up() } else { f }
}

/// The polynomial coefficients the expansion contracts, from a node's moments.
fn reduce(m: &Moments) -> Coefficients {
    let (m1, m2) = (&m.m1, &m.m2);
    // Full 3x3 of M2_i from its six stored entries.
    let e = |i: usize, j: usize, k: usize| {
        let s = &m2[i];
        match (j.min(k), j.max(k)) {
            (0, 0) => s[0],
            (1, 1) => s[1],
            (2, 2) => s[2],
            (0, 1) => s[3],
            (0, 2) => s[4],
            _ => s[5],
        }
    };
    let v: [f64; 3] = std::array::from_fn(|k| {
        2.0 * (0..3).map(|i| e(i, i, k)).sum::<f64>() + e(k, 0, 0) + e(k, 1, 1) + e(k, 2, 2)
    });
    // Coefficient of r_a^2 r_b (a != b): the three orderings of (a, a, b).
    let aab = |a: usize, b: usize| e(a, a, b) + e(a, b, a) + e(b, a, a);
    let c = [
        e(0, 0, 0),
        e(1, 1, 1),
        e(2, 2, 2),
        aab(0, 1),
        aab(0, 2),
        aab(1, 0),
        aab(1, 2),
        aab(2, 0),
        aab(2, 1),
        2.0 * (e(0, 1, 2) + e(1, 0, 2) + e(2, 0, 1)),
    ];
    let q = [
        m1[0].x,
        m1[1].y,
        m1[2].z,
        m1[0].y + m1[1].x,
        m1[0].z + m1[2].x,
        m1[1].z + m1[2].y,
    ];
    let f = |x: f64| x as f32;
    Coefficients {
        n: m.n.to_array().map(f),
        q: q.map(f),
        v: v.map(f),
        c: c.map(f),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::measure::rng::SplitMix64;
    use crate::mesh::test_octahedron as octahedron;

    #[test]
    fn closed_mesh_winding_is_one_inside_zero_outside() {
        let m = octahedron();
        assert!(m.signed_volume() > 0.0);
        assert!((winding_number_exact(&m, Vec3::splat(0.1)) - 1.0).abs() < 1e-12);
        assert!(winding_number_exact(&m, Vec3::splat(2.0)).abs() < 1e-12);
        assert!((winding_number_exact(&m.flipped(), Vec3::ZERO) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn solid_angle_of_a_face_seen_from_the_centre_of_a_cube_is_a_sixth_of_the_sphere() {
        let (a, b, c, d) = (
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(-1.0, 1.0, 1.0),
        );
        let s = solid_angle(Vec3::ZERO, a, b, c) + solid_angle(Vec3::ZERO, a, c, d);
        assert!(
            (s.abs() - 4.0 * std::f64::consts::PI / 6.0).abs() < 1e-12,
            "{s}"
        );
    }

    /// A unit cube whose top face is a fine 32 x 32 grid and whose other faces are two
    /// triangles each: five faces of triangles far longer than the median, as in CAD files.
    fn cube_with_a_fine_top() -> TriMesh {
        let k = 32u32;
        let mut pos = Vec::new();
        let mut tris = Vec::new();
        for j in 0..=k {
            for i in 0..=k {
                pos.push(Vec3::new(i as f32 / k as f32, j as f32 / k as f32, 1.0));
            }
        }
        let at = |i: u32, j: u32| j * (k + 1) + i;
        for j in 0..k {
            for i in 0..k {
                tris.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                tris.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        // The top's four corners, then the bottom's.
        let top = [at(0, 0), at(k, 0), at(k, k), at(0, k)];
        let b = pos.len() as u32;
        for &t in &top {
            let p = pos[t as usize];
            pos.push(Vec3::new(p.x, p.y, 0.0));
        }
        let bot = [b, b + 1, b + 2, b + 3];
        tris.push([bot[0], bot[2], bot[1]]);
        tris.push([bot[0], bot[3], bot[2]]);
        for s in 0..4 {
            let (u, v) = (s, (s + 1) % 4);
            // Side s: bottom u, bottom v, top v, top u (outward by the right-hand rule).
            tris.push([bot[u], bot[v], top[v]]);
            tris.push([bot[u], top[v], top[u]]);
        }
        // The top edges also belong to the fine grid, whose boundary vertices are all on them:
        // the sides see T-junctions there, which leave the winding number unchanged.
        TriMesh::new(pos, tris).unwrap()
    }

    #[test]
    fn pieces_tile_their_triangle_exactly() {
        let t = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(10.0, 0.1, 0.3),
            DVec3::new(9.5, 0.7, -0.2),
        ];
        let mut pieces = Vec::new();
        cut_triangle(t, 0.5f64.powi(2), &mut pieces);
        assert!(pieces.len() > 16, "{}", pieces.len());
        let area = |[a, b, c]: [DVec3; 3]| 0.5 * (b - a).cross(c - a);
        let total: DVec3 = pieces.iter().map(|&p| area(p)).sum();
        assert!((total - area(t)).length() < 1e-12 * area(t).length());
        for q in [
            DVec3::new(5.0, 0.3, 0.05),
            DVec3::new(2.0, -1.0, 0.7),
            DVec3::new(9.0, 0.5, 1e-4),
        ] {
            let mut sum = AngleSum::default();
            for &p in &pieces {
                sum.push(solid_angle_half(q, p));
            }
            let whole = {
                let mut s = AngleSum::default();
                s.push(solid_angle_half(q, t));
                s.turns()
            };
            assert!(
                (sum.turns() - whole).abs() < 1e-12,
                "{q}: {} vs {whole}",
                sum.turns()
            );
        }
    }

    /// Lanes of nearby, far-apart, on-surface and coincident points against one scalar call
    /// each, bit for bit, over a cut tree (the fine-topped cube) and an uncut open one (the
    /// octahedron less a face), for both the coarse-first and the full path.
    #[test]
    fn lanes_are_the_scalar_winding_numbers_bit_for_bit() {
        let open = {
            let m = octahedron();
            let tris = m.triangles()[1..].to_vec();
            TriMesh::new(m.positions().to_vec(), tris).unwrap()
        };
        let mut rng = SplitMix64::new(0x05ee_d0f1_a4e5);
        let mut r = || rng.next_f64() as f32;
        for m in [cube_with_a_fine_top(), open] {
            let bvh = MeshBvh::build(&m);
            let fast = FastWinding::build(&bvh);
            let (mut stack, mut lanes) = (Vec::new(), Vec::new());
            let corner = m.positions()[m.triangles()[0][0] as usize];
            let mut checked = 0;
            for i in 0..3000 {
                let base = Vec3::new(r(), r(), r()) * 3.0 - 1.0;
                let spread = [0.0, 1e-3, 0.05, 2.0][i % 4];
                let mut ps = [base; WINDING_LANES];
                for p in &mut ps[1..] {
                    *p += (Vec3::new(r(), r(), r()) - 0.5) * spread;
                }
                if i % 7 == 0 {
                    // A mesh corner and a point on an edge among the lanes.
                    let [a, b, _] =
                        m.triangles()[i % m.num_triangles()].map(|v| m.positions()[v as usize]);
                    ps[1] = corner;
                    ps[2] = a.lerp(b, 0.5);
                }
                for margin in [0.0, 0.1] {
                    let got = fast.winding_numbers_for_side(&ps, margin, &mut lanes);
                    for (p, g) in ps.iter().zip(got) {
                        let want = fast.winding_number_for_side(*p, margin, &mut stack);
                        assert_eq!(g.to_bits(), want.to_bits(), "{p}: {g} against {want}");
                        checked += 1;
                    }
                }
                // Each lane about its own level (-0.5 and 1.5 as for mesh plus caps).
                let levels = [-0.5, 0.5, 1.5, 0.2 + f64::from(r())];
                let got = fast.winding_numbers_about(&ps, &levels, 0.05, &mut lanes);
                for ((p, g), level) in ps.iter().zip(got).zip(levels) {
                    let want = fast.winding_number_about(*p, level, 0.05, &mut stack);
                    assert_eq!(g.to_bits(), want.to_bits(), "{p} about {level}");
                }
                // Points about their own levels: a whole group and a short one.
                let eleven: Vec<Vec3> = (0..WALK_LANES + 3)
                    .map(|n| ps[n % 4] + Vec3::splat(n as f32 * 0.01))
                    .collect();
                let level = |n: usize| [-0.5, 0.5, 1.5][n % 3];
                let mut got = vec![0.0; WALK_LANES + 3];
                fast.winding_numbers_about_into(&eleven, level, 0.05, &mut got, &mut lanes);
                for (n, (p, g)) in eleven.iter().zip(got).enumerate() {
                    let want = fast.winding_number_about(*p, level(n), 0.05, &mut stack);
                    assert_eq!(g.to_bits(), want.to_bits(), "{p} about {}", level(n));
                }
                // The full evaluation alone, three points (a short group).
                let mut full = [0.0; 3];
                fast.winding_numbers_into(&ps[..3], &mut full, &mut lanes);
                for (p, g) in ps.iter().zip(full) {
                    let want = fast.winding_number(*p, &mut stack);
                    assert_eq!(g.to_bits(), want.to_bits(), "{p} in full");
                }
            }
            assert_eq!(checked, 3000 * 2 * WINDING_LANES);
        }
    }

    #[test]
    fn fast_winding_over_cut_long_triangles_matches_the_exact_sum() {
        let m = cube_with_a_fine_top();
        let bvh = MeshBvh::build(&m);
        let fast = FastWinding::build(&bvh);
        let (whole, pieces) = fast.triangle_counts();
        assert_eq!(whole, 0, "a cut mesh goes whole into the soup");
        assert!(pieces > m.num_triangles() + 100, "{pieces} pieces");
        let mut stack = Vec::new();
        let mut worst: f64 = 0.0;
        let mut rng = SplitMix64::new(0x9e3779b97f4a7c15);
        let mut r = || rng.next_f64() as f32;
        for i in 0..4000 {
            let p = if i % 2 == 0 {
                Vec3::new(r(), r(), r()) * 2.0 - 0.5
            } else {
                // Just off a long side face, on either side.
                let h = (r() - 0.5) * 2e-3;
                Vec3::new(r(), h, r())
            };
            let f = fast.winding_number(p, &mut stack);
            let e = winding_number_exact(&m, p);
            worst = worst.max((f - e).abs());
            assert!((f - e).abs() < 0.015, "{p}: fast {f} exact {e}");
        }
        // Measured: 0.011 (0.003 uncut); the sign guarantee needs under 0.02.
        assert!(worst < 0.015, "{worst}");
    }

    #[test]
    fn angle_sums_keep_whole_turns() {
        // Eight eighths of a turn, then their reverses: the count must go up to 1 and back.
        let mut s = AngleSum::default();
        let z = (
            std::f64::consts::FRAC_PI_4.cos(),
            std::f64::consts::FRAC_PI_4.sin(),
        );
        for k in 1..=8 {
            s.push(z);
            assert!(
                (s.turns() - k as f64 / 8.0).abs() < 1e-12,
                "{k}: {}",
                s.turns()
            );
        }
        for k in (0..8).rev() {
            s.push((z.0, -z.1));
            assert!(
                (s.turns() - k as f64 / 8.0).abs() < 1e-12,
                "{k}: {}",
                s.turns()
            );
        }
        // Half turns exactly on the negative axis, either sign of zero, and tiny and huge sizes.
        let mut h = AngleSum::default();
        h.push((-1e-200, 0.0));
        h.push((-1e200, -0.0));
        assert!((h.turns() - 1.0).abs() < 1e-12, "{}", h.turns());
        h.push((0.0, 0.0));
        assert!((h.turns() - 1.0).abs() < 1e-12, "{}", h.turns());
    }
}
