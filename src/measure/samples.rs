//! Seeded sample sets for error measurement: uniform in a box, near the surface of a reference
//! field (within a band), and on its zero set; plus batched field evaluation and central-
//! difference gradients.
//!
//! Every set is a pure function of its arguments and seed: the same call gives the same points
//! on every machine and thread count (candidates are drawn sequentially from one
//! [`SplitMix64`] stream; only the field evaluations run in parallel, order-preserving).

use glam::Vec3;
use rayon::prelude::*;

use super::rng::SplitMix64;
use crate::aabb::Aabb;
use crate::sdf::Sdf;

/// Points per parallel evaluation chunk.
const CHUNK: usize = 1024;
/// Candidates drawn per rejection round.
const ROUND: usize = 8192;
/// Deepest subdivision of the culling octree in [`SampleSet::near_surface`].
const MAX_DEPTH: u32 = 12;
/// Most cells the culling octree may keep; subdivision stops before exceeding it.
const MAX_CELLS: usize = 1 << 19;
/// Newton iterations allowed when projecting onto the surface.
const MAX_NEWTON: u32 = 24;

/// What a sample set holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SampleKind {
    /// Uniform in a box.
    Uniform,
    /// Uniform in `{p in box : |reference(p)| < band}`.
    NearSurface {
        /// Half-width of the band, in world units.
        band: f32,
    },
    /// On the reference's zero set: `|reference(p)| <= tolerance` for every point.
    OnSurface {
        /// Largest `|reference(p)|` accepted.
        tolerance: f32,
    },
}

/// A seeded set of sample points and how it was made.
#[derive(Clone, Debug)]
pub struct SampleSet {
    /// What the points are.
    pub kind: SampleKind,
    /// The points (world space).
    pub points: Vec<Vec3>,
    /// How many points were asked for. `points.len()` is smaller only when the sampler ran out
    /// of attempts (a band too thin to hit, or no surface in the box) or, for on-surface sets,
    /// when a projection did not converge.
    pub requested: usize,
    /// Candidate points drawn (rejection samplers) or projected (on-surface sets).
    pub attempts: u64,
}

/// Evaluates `field` at every point, in parallel chunks through [`Sdf::distance_batch`].
#[must_use]
pub fn evaluate(field: &dyn Sdf, points: &[Vec3]) -> Vec<f32> {
    let mut out = vec![0.0f32; points.len()];
    out.par_chunks_mut(CHUNK)
        .zip(points.par_chunks(CHUNK))
        .for_each(|(o, p)| field.distance_batch(p, o));
    out
}

/// Central-difference gradient of `field` at each point, with step `step` on each axis
/// (six evaluations per point, batched). For a trilinear grid a step well below the voxel size
/// gives the interpolant's own gradient inside a cell.
#[must_use]
pub fn gradients(field: &dyn Sdf, points: &[Vec3], step: f32) -> Vec<Vec3> {
    let mut out = vec![Vec3::ZERO; points.len()];
    out.par_chunks_mut(CHUNK)
        .zip(points.par_chunks(CHUNK))
        .for_each(|(o, p)| {
            let n = p.len();
            let mut q = Vec::with_capacity(6 * n);
            for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                q.extend(p.iter().map(|&x| x + axis * step));
                q.extend(p.iter().map(|&x| x - axis * step));
            }
            let mut v = vec![0.0f32; 6 * n];
            field.distance_batch(&q, &mut v);
            let inv = 0.5 / step;
            for (i, g) in o.iter_mut().enumerate() {
                *g = Vec3::new(
                    (v[i] - v[n + i]) * inv,
                    (v[2 * n + i] - v[3 * n + i]) * inv,
                    (v[4 * n + i] - v[5 * n + i]) * inv,
                );
            }
        });
    out
}

/// Central-difference gradient at one point (the scalar form of [`gradients`]).
#[must_use]
pub fn gradient_at(field: &dyn Sdf, p: Vec3, step: f32) -> Vec3 {
    let d = |o: Vec3| field.distance(p + o) - field.distance(p - o);
    Vec3::new(d(Vec3::X * step), d(Vec3::Y * step), d(Vec3::Z * step)) * (0.5 / step)
}

fn usable_box(b: &Aabb) -> bool {
    !b.is_empty() && b.min.is_finite() && b.max.is_finite()
}

fn attempt_cap(n: usize) -> u64 {
    1000 * n as u64 + 100_000
}

impl SampleSet {
    /// `n` points uniform in `bounds`, from `seed`. Empty when `bounds` is empty or not finite.
    #[must_use]
    pub fn uniform(bounds: Aabb, n: usize, seed: u64) -> SampleSet {
        let mut points = Vec::new();
        if usable_box(&bounds) {
            let mut rng = SplitMix64::new(seed);
            points = (0..n).map(|_| rng.point_in(&bounds)).collect();
        }
        SampleSet {
            kind: SampleKind::Uniform,
            attempts: points.len() as u64,
            points,
            requested: n,
        }
    }

    /// `n` points uniform in the band `|reference(p)| < band` inside `bounds`, by rejection
    /// sampling from a superset of the band.
    ///
    /// The superset is found by an octree over `bounds`: each level splits every kept cell into
    /// eight and keeps a child only if its centre `c` satisfies `|f(c)| <= band + L * r`, with
    /// `r` the child's half-diagonal and `L` the reference's [`Sdf::lipschitz`] constant; a cell
    /// failing the test holds no band point, because `|f|` changes by at most `L * r` between
    /// the centre and any point of the cell. Subdivision stops when cells are about as small
    /// as the band (or at 12 levels, or 2^19 cells). All kept cells have the same size, so
    /// picking a cell uniformly and a point uniformly in it is uniform over their union, and
    /// keeping the points with `|f(p)| < band` is uniform over the band. The plain twin
    /// [`SampleSet::near_surface_brute`] draws from the whole box instead; tests check both
    /// give the same distribution.
    ///
    /// Stops after `1000 n + 100 000` candidates, so a band that misses the surface returns
    /// fewer points (see [`SampleSet::requested`]) instead of running forever.
    #[must_use]
    pub fn near_surface(
        reference: &dyn Sdf,
        bounds: Aabb,
        band: f32,
        n: usize,
        seed: u64,
    ) -> SampleSet {
        if !(usable_box(&bounds) && band > 0.0 && band.is_finite()) || n == 0 {
            return Self::empty_near(band, n);
        }
        let cells = band_cells(reference, bounds, band);
        let cell_size = bounds.size() / (1u32 << cells.depth) as f32;
        rejection(reference, band, n, seed, |rng| {
            if cells.corners.is_empty() {
                return None;
            }
            let c = cells.corners[rng.below(cells.corners.len() as u64) as usize];
            let cell = Aabb::new(c.max(bounds.min), (c + cell_size).min(bounds.max));
            Some(rng.point_in(&cell))
        })
    }

    /// The slow, obvious twin of [`SampleSet::near_surface`]: candidates uniform in the whole
    /// of `bounds`, kept when `|reference(p)| < band`. Same attempt cap.
    #[must_use]
    pub fn near_surface_brute(
        reference: &dyn Sdf,
        bounds: Aabb,
        band: f32,
        n: usize,
        seed: u64,
    ) -> SampleSet {
        if !(usable_box(&bounds) && band > 0.0 && band.is_finite()) || n == 0 {
            return Self::empty_near(band, n);
        }
        rejection(reference, band, n, seed, |rng| Some(rng.point_in(&bounds)))
    }

    /// Up to `n` points on the zero set of `reference`, each with `|reference(p)| <= tolerance`.
    ///
    /// Starts from [`SampleSet::near_surface`] points (band `band`) and moves each onto the
    /// surface by Newton's method along the gradient, `p <- p - f(p) g / |g|^2`, with `g` the
    /// central-difference gradient (step `band / 8`). For an exact distance field one step lands
    /// on the surface up to the gradient's error; at most 24 steps are taken. Points whose
    /// projection does not reach the tolerance (a vanishing gradient, a point that leaves
    /// `bounds` padded by `band`) are dropped. The points follow the band distribution pushed
    /// along the gradient: close to area-uniform when `band` is small against the curvature
    /// radius, denser on the concave side otherwise.
    #[must_use]
    pub fn on_surface(
        reference: &dyn Sdf,
        bounds: Aabb,
        band: f32,
        n: usize,
        seed: u64,
        tolerance: f32,
    ) -> SampleSet {
        let start = Self::near_surface(reference, bounds, band, n, seed);
        let mut out = SampleSet {
            kind: SampleKind::OnSurface { tolerance },
            points: Vec::new(),
            requested: n,
            attempts: start.points.len() as u64,
        };
        if start.points.is_empty() || tolerance.is_nan() || tolerance <= 0.0 {
            return out;
        }
        let step = band / 8.0;
        let keep_in = bounds.padded(band);
        let projected: Vec<Option<Vec3>> = start
            .points
            .par_chunks(CHUNK)
            .flat_map_iter(|chunk| {
                chunk
                    .iter()
                    .map(|&p| project(reference, p, step, tolerance, &keep_in))
                    .collect::<Vec<_>>()
            })
            .collect();
        out.points = projected.into_iter().flatten().collect();
        out
    }

    fn empty_near(band: f32, n: usize) -> SampleSet {
        SampleSet {
            kind: SampleKind::NearSurface { band },
            points: Vec::new(),
            requested: n,
            attempts: 0,
        }
    }
}

/// Newton projection of one point onto the zero set (see [`SampleSet::on_surface`]).
fn project(f: &dyn Sdf, mut p: Vec3, step: f32, tol: f32, keep_in: &Aabb) -> Option<Vec3> {
    for _ in 0..MAX_NEWTON {
        let v = f.distance(p);
        if !v.is_finite() {
            return None;
        }
        if v.abs() <= tol {
            return keep_in.contains(p).then_some(p);
        }
        let g = gradient_at(f, p, step);
        let g2 = g.length_squared();
        if g2.is_nan() || g2 <= 1e-6 || !g2.is_finite() {
            return None;
        }
        p -= g * (v / g2);
        if !keep_in.contains(p) {
            return None;
        }
    }
    None
}

/// Kept cells of the culling octree: their min corners and their depth.
struct BandCells {
    corners: Vec<Vec3>,
    depth: u32,
}

fn band_cells(f: &dyn Sdf, bounds: Aabb, band: f32) -> BandCells {
    let lip = f.lipschitz().max(1.0);
    let mut corners = vec![bounds.min];
    let mut depth = 0;
    while depth < MAX_DEPTH && corners.len() * 8 <= MAX_CELLS {
        let size = bounds.size() / (1u32 << depth) as f32;
        if size.length() * 0.5 <= band {
            break;
        }
        let child = size * 0.5;
        let reach = band + lip * child.length() * 0.5;
        let kids: Vec<Vec3> = corners
            .iter()
            .flat_map(|&c| {
                (0..8u32).map(move |o| {
                    c + child * Vec3::new((o & 1) as f32, ((o >> 1) & 1) as f32, (o >> 2) as f32)
                })
            })
            .collect();
        let centres: Vec<Vec3> = kids.iter().map(|&c| c + child * 0.5).collect();
        let vals = evaluate(f, &centres);
        // A little slack for rounding in the cell geometry: keeping an extra cell costs
        // efficiency only, dropping a needed one would bias the set.
        let reach = reach * (1.0 + 1e-4) + 1e-6 * bounds.diagonal();
        corners = kids
            .into_iter()
            .zip(vals)
            // NaN centres are kept: unknown is not proof of emptiness.
            .filter(|&(_, v)| v.is_nan() || v.abs() <= reach)
            .map(|(c, _)| c)
            .collect();
        depth += 1;
        if corners.is_empty() {
            break;
        }
    }
    BandCells { corners, depth }
}

/// Draws candidates from `draw` in rounds, keeps those with `|f| < band`, until `n` are kept or
/// the attempt cap is reached.
fn rejection(
    f: &dyn Sdf,
    band: f32,
    n: usize,
    seed: u64,
    mut draw: impl FnMut(&mut SplitMix64) -> Option<Vec3>,
) -> SampleSet {
    let mut rng = SplitMix64::new(seed);
    let mut points = Vec::with_capacity(n);
    let mut attempts = 0u64;
    let cap = attempt_cap(n);
    'outer: while points.len() < n && attempts < cap {
        let want = ROUND.min((cap - attempts) as usize);
        let mut cand = Vec::with_capacity(want);
        for _ in 0..want {
            match draw(&mut rng) {
                Some(p) => cand.push(p),
                None => break 'outer,
            }
        }
        let vals = evaluate(f, &cand);
        for (p, v) in cand.into_iter().zip(vals) {
            attempts += 1;
            if v.abs() < band {
                points.push(p);
                if points.len() == n {
                    break;
                }
            }
        }
    }
    SampleSet {
        kind: SampleKind::NearSurface { band },
        points,
        requested: n,
        attempts,
    }
}
