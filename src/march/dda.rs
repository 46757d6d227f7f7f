//! DDA through the cells of a grid (J. Amanatides, A. Woo, "A fast voxel traversal algorithm for
//! ray tracing", Eurographics 1987) with the exact first zero crossing of the trilinear
//! interpolant in each cell (G. Marmitt, A. Kleer, I. Wald, H. Friedrich, P. Slusallek, "Fast and
//! accurate ray-voxel intersection techniques for iso-surface ray tracing", VMV 2004), skipping
//! empty space with the stored distances.

use std::ops::ControlFlow;

use glam::{DVec3, IVec3, UVec3, Vec3};

use super::{
    MarchConfig, MarchGrid, Ray, Step, StepKind, Trace, TraceKind, grid_interval, inv_lipschitz,
};

/// Marches `ray` through `grid` cell by cell. See [`dda_march_observed`].
#[must_use]
#[inline]
pub fn dda_march<G: MarchGrid + ?Sized>(grid: &G, ray: &Ray, cfg: &MarchConfig) -> Trace {
    dda_march_observed(grid, ray, cfg, |_| {})
}

/// Marches `ray` through the cells of `grid`, reporting every step to `observe`.
///
/// The ray is clipped to the sample box (the interpolant is defined only there) and to
/// `[0, far]`. In each cell the eight corner samples decide:
///
/// - all positive: the interpolant, a convex blend of them, is at least their minimum `m`
///   everywhere in the cell, and it is `L`-Lipschitz (`L = `[`crate::sdf::Sdf::lipschitz`],
///   `sqrt 3` for distance samples, see [`MarchGrid`]), so nothing lies within `m / L` of the
///   current point. When that jump leaves the cell the marcher takes it and finds its cell again
///   (empty-space skipping); otherwise it steps to the next cell (Amanatides & Woo).
/// - some corner `<= 0`: the interpolant along the ray is a cubic in `t` ([`cell_cubic`]); its
///   first root in the cell is found exactly ([`cubic_first_root`]) and is the hit.
///
/// The hit is the exact crossing of the interpolant, so `cfg.eps` is not used. A ray that starts
/// inside (value `<= 0`) hits at once, as the sphere tracers do. Each cell visited is one step;
/// after `max_steps` the ray is [`TraceKind::Capped`].
pub fn dda_march_observed<G: MarchGrid + ?Sized>(
    grid: &G,
    ray: &Ray,
    cfg: &MarchConfig,
    observe: impl FnMut(&Step),
) -> Trace {
    if let Some(d) = grid.as_dense() {
        // Monomorphised loop for dense grids: corner fetches inline.
        return dda_loop(d, ray, cfg, observe);
    }
    dda_loop(grid, ray, cfg, observe)
}

#[inline]
fn dda_loop<G: MarchGrid + ?Sized>(
    grid: &G,
    ray: &Ray,
    cfg: &MarchConfig,
    mut observe: impl FnMut(&Step),
) -> Trace {
    let spec = *grid.spec();
    let Some((t0, t1)) = grid_interval(&spec, ray, cfg) else {
        return Trace::miss(cfg.far, 0);
    };
    let inv_l = inv_lipschitz(grid.lipschitz());
    let last = (spec.dims - UVec3::splat(2)).as_ivec3();
    // Index space: sample [i, j, k] at (i, j, k); t stays in world units along a unit dir.
    let oi = spec.to_index_space(ray.origin);
    let di = ray.dir / spec.voxel_size;
    let mut t = t0;
    let mut steps = 0u32;
    // Where the last jump started: it is checked where it lands.
    let mut jumped_from: Option<f32> = None;
    'locate: loop {
        let p = oi + di * t;
        let mut cells = Cells::at(oi, di, t, last);
        // A jump is safe only where the field is the Lipschitz bound it claims. Across the sign
        // jump over an open mesh's hole it is not (samples of +6 and -6 voxels side by side), and
        // a jump can land beyond that surface. Landing at or beside a non-positive value, the
        // span jumped over is walked cell by cell for its first crossing.
        if let Some(from) = jumped_from.take() {
            let landed_inside = match grid.cell_corners(cells.cell.as_uvec3()) {
                Some(c) => c.iter().any(|&v| v <= 0.0),
                None => grid.sample_index(p) <= 0.0,
            };
            if landed_inside && let Some(r) = first_root_between(grid, oi, di, from, t) {
                return Trace {
                    kind: TraceKind::Hit,
                    t: r,
                    steps,
                };
            }
        }
        loop {
            if steps >= cfg.max_steps {
                return Trace {
                    kind: TraceKind::Capped,
                    t,
                    steps,
                };
            }
            let index = steps;
            steps += 1;
            let t_exit = cells.exit().min(t1).max(t);
            let cu = cells.cell.as_uvec3();
            // The cell's value and, when it proves the interpolant positive up to beyond the
            // cell, the safe jump; `None` once the cubic of the cell has been solved.
            let bound = if let Some(mut c) = grid.cell_corners(cu) {
                if c.iter().any(|v| !v.is_finite()) {
                    // Infinite samples ("far away") made the jump infinite, which skipped
                    // everything behind the cell, and the cubic NaN.
                    c = super::grid::finite_corners(c, spec.voxel_size);
                }
                let lo = c.iter().copied().fold(f32::INFINITY, f32::min);
                if lo > 0.0 {
                    let jump = lo * inv_l;
                    Some((lo, (t + jump > t_exit).then_some(jump)))
                } else {
                    let local = oi + di * t - cells.cell.as_vec3();
                    let root = cubic_first_root(&cell_cubic(&c, local, di), t_exit - t);
                    observe(&Step {
                        index,
                        t,
                        value: lo,
                        kind: StepKind::Solve {
                            cell: cu,
                            root: root.map(|s| t + s),
                        },
                    });
                    if let Some(s) = root {
                        return Trace {
                            kind: TraceKind::Hit,
                            t: t + s,
                            steps,
                        };
                    }
                    None
                }
            } else {
                // No stored corners (outside a narrow band): the grid's value here is a lower
                // bound `v` on the true distance. Every sample at or below zero is at least `v`
                // away, and the interpolant can only cross zero in a cell with such a corner,
                // i.e. within a cell diagonal of it: a jump of `v - sqrt(3) h` is safe.
                let v = grid.distance(ray.at(t));
                let jump = v - 3f32.sqrt() * spec.voxel_size;
                Some((v, (jump > t_exit - t).then_some(jump)))
            };
            if let Some((value, jump)) = bound {
                if let Some(length) = jump {
                    observe(&Step {
                        index,
                        t,
                        value,
                        kind: StepKind::Jump { cell: cu, length },
                    });
                    jumped_from = Some(t);
                    t += length;
                    if t >= t1 {
                        return Trace::miss(t1, steps);
                    }
                    continue 'locate;
                }
                observe(&Step {
                    index,
                    t,
                    value,
                    kind: StepKind::Cell { cell: cu },
                });
            }
            if t_exit >= t1 {
                return Trace::miss(t1, steps);
            }
            t = t_exit;
            if !cells.advance() {
                return Trace::miss(t, steps);
            }
        }
    }
}

/// Amanatides & Woo's walk through the cells along the index-space ray `oi + di t`: the cell
/// the walk is in, and the parameter of the next cell face on each axis (measured from the
/// origin, so that it does not drift with `t`).
struct Cells {
    cell: IVec3,
    next: Vec3,
    step_dir: IVec3,
    delta: Vec3,
    /// The last cell on each axis.
    last: IVec3,
}

impl Cells {
    /// The walk from the cell holding the point at `t`, in a grid whose last cell is `last`.
    #[inline]
    fn at(oi: Vec3, di: Vec3, t: f32, last: IVec3) -> Cells {
        // Truncation is floor once clamped to >= 0 (and needs no libm call).
        let cell = (oi + di * t).max(Vec3::ZERO).as_ivec3().min(last);
        let step_dir = IVec3::new(sgn(di.x), sgn(di.y), sgn(di.z));
        let mut next = Vec3::ZERO;
        for a in 0..3 {
            next[a] = match step_dir[a] {
                1 => (cell[a] as f32 + 1.0 - oi[a]) / di[a],
                -1 => (cell[a] as f32 - oi[a]) / di[a],
                _ => f32::INFINITY,
            };
        }
        Cells {
            cell,
            next,
            step_dir,
            delta: Vec3::new(inv_abs(di.x), inv_abs(di.y), inv_abs(di.z)),
            last,
        }
    }

    /// Where the ray leaves the current cell.
    #[inline]
    fn exit(&self) -> f32 {
        self.next.min_element()
    }

    /// On into the next cell; `false` once that is outside the grid.
    #[inline]
    fn advance(&mut self) -> bool {
        let next = self.next;
        let a = if next.x <= next.y && next.x <= next.z {
            0
        } else if next.y <= next.z {
            1
        } else {
            2
        };
        self.cell[a] += self.step_dir[a];
        self.next[a] += self.delta[a];
        self.cell[a] >= 0 && self.cell[a] <= self.last[a]
    }
}

/// The sphere tracers' walk near a surface: from `t` (where the field is under `near`, in the
/// field's units) the cells along the index-space ray `oi + di t` in order (Amanatides & Woo),
/// each solved exactly ([`cubic_first_root`] of the interpolant less `level(t)`) for the first
/// point where the interpolant drops to the hit threshold `level`.
///
/// `Break` ends the march: with a hit there, a miss at the end of the ray or of the grid, or
/// capped after `max_steps` steps in all (one per cell, counting from `steps`).
/// `Continue((t, steps))` hands it back at `t`, the entry of the first cell whose corners are
/// all above `near` (or which stores nothing: outside a band).
pub(crate) fn walk_near<G: MarchGrid + ?Sized>(
    grid: &G,
    (oi, di): (Vec3, Vec3),
    (t_start, t_end): (f32, f32),
    near: f32,
    level: impl Fn(f32) -> f32,
    (mut steps, max_steps): (u32, u32),
) -> ControlFlow<Trace, (f32, u32)> {
    let spec = *grid.spec();
    if spec.dims.cmplt(UVec3::splat(2)).any() {
        return ControlFlow::Break(Trace::miss(t_end, steps));
    }
    let mut cells = Cells::at(oi, di, t_start, (spec.dims - UVec3::splat(2)).as_ivec3());
    let mut t = t_start;
    loop {
        if steps >= max_steps {
            return ControlFlow::Break(Trace {
                kind: TraceKind::Capped,
                t,
                steps: max_steps,
            });
        }
        steps += 1;
        let t_exit = cells.exit().min(t_end).max(t);
        let Some(mut c) = grid.cell_corners(cells.cell.as_uvec3()) else {
            return ControlFlow::Continue((t, steps));
        };
        if c.iter().any(|v| !v.is_finite()) {
            c = super::grid::finite_corners(c, spec.voxel_size);
        }
        let lo = c.iter().copied().fold(f32::INFINITY, f32::min);
        // (The first cell is always solved: the walk starts under `near`.)
        if lo > near && t > t_start {
            return ControlFlow::Continue((t, steps));
        }
        let mut p = cell_cubic(&c, oi + di * t - cells.cell.as_vec3(), di);
        p[0] -= f64::from(level(t));
        if let Some(s) = cubic_first_root(&p, t_exit - t) {
            return ControlFlow::Break(Trace {
                kind: TraceKind::Hit,
                t: t + s,
                steps,
            });
        }
        if t_exit >= t_end {
            return ControlFlow::Break(Trace::miss(t_end, steps));
        }
        t = t_exit;
        if !cells.advance() {
            return ControlFlow::Break(Trace::miss(t, steps));
        }
    }
}

/// The first zero crossing of `grid`'s trilinear interpolant along the index-space ray
/// `oi + di t`, `t` in `(ta, tb]`: the cells in between, walked in order (Amanatides & Woo), each
/// with a non-positive corner solved exactly ([`cubic_first_root`]). `None` when there is none.
/// The sphere tracers' refinement of a step that landed inside, and the DDA's of a jump that did.
pub(crate) fn first_root_between<G: MarchGrid + ?Sized>(
    grid: &G,
    oi: Vec3,
    di: Vec3,
    ta: f32,
    tb: f32,
) -> Option<f32> {
    let spec = *grid.spec();
    // (Written so that a NaN end returns None.)
    if ta.partial_cmp(&tb) != Some(std::cmp::Ordering::Less)
        || spec.dims.cmplt(UVec3::splat(2)).any()
    {
        return None;
    }
    let mut cells = Cells::at(oi, di, ta, (spec.dims - UVec3::splat(2)).as_ivec3());
    let mut t = ta;
    // A segment crosses at most this many cells (plus slack for rounding at the faces).
    let max_cells = (spec.dims.x + spec.dims.y + spec.dims.z) as usize + 3;
    for _ in 0..max_cells {
        let t_exit = cells.exit().min(tb).max(t);
        if let Some(mut c) = grid.cell_corners(cells.cell.as_uvec3())
            && c.iter().any(|&v| v <= 0.0 || v.is_nan())
        {
            if c.iter().any(|v| !v.is_finite()) {
                c = super::grid::finite_corners(c, spec.voxel_size);
            }
            let local = oi + di * t - cells.cell.as_vec3();
            if let Some(s) = cubic_first_root(&cell_cubic(&c, local, di), t_exit - t) {
                return Some(t + s);
            }
        }
        if t_exit >= tb {
            return None;
        }
        t = t_exit;
        if !cells.advance() {
            return None;
        }
    }
    None
}

#[inline]
fn sgn(x: f32) -> i32 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

#[inline]
fn inv_abs(x: f32) -> f32 {
    if x == 0.0 {
        f32::INFINITY
    } else {
        1.0 / x.abs()
    }
}

/// A polynomial `c[0] + c[1] s + c[2] s^2 + c[3] s^3`.
pub type Cubic = [f64; 4];

/// The trilinear interpolant of a cell along a ray, as a cubic in the ray parameter: with cell
/// corners `c` (ordered as [`MarchGrid::cell_corners`]), local coordinates `a` at `s = 0` and
/// `b` per unit `s`, the value at `s` is the trilinear blend at `a + b s`. Each of the three
/// lerp weights is linear in `s`, so their products are a cubic (Marmitt et al. 2004). Computed
/// in f64 so the expansion loses nothing to cancellation.
#[must_use]
pub fn cell_cubic(c: &[f32; 8], a: Vec3, b: Vec3) -> Cubic {
    let a = a.as_dvec3();
    let b = b.as_dvec3();
    let v = c.map(f64::from);
    // Along x: e_jk(s) = v[0jk] + (v[1jk] - v[0jk]) (ax + bx s), a line.
    let e = |n: usize| -> [f64; 2] {
        let d = v[n + 1] - v[n];
        [v[n] + d * a.x, d * b.x]
    };
    let (e00, e10, e01, e11) = (e(0), e(2), e(4), e(6));
    // Along y: g_k = e_0k + (e_1k - e_0k) (ay + by s), a quadratic.
    let g = |e0: [f64; 2], e1: [f64; 2]| -> [f64; 3] {
        let d = [e1[0] - e0[0], e1[1] - e0[1]];
        [
            e0[0] + d[0] * a.y,
            e0[1] + d[0] * b.y + d[1] * a.y,
            d[1] * b.y,
        ]
    };
    let (g0, g1) = (g(e00, e10), g(e01, e11));
    // Along z: g0 + (g1 - g0) (az + bz s), the cubic.
    let d = [g1[0] - g0[0], g1[1] - g0[1], g1[2] - g0[2]];
    [
        g0[0] + d[0] * a.z,
        g0[1] + d[0] * b.z + d[1] * a.z,
        g0[2] + d[1] * b.z + d[2] * a.z,
        d[2] * b.z,
    ]
}

/// Value of a cubic at `s` (Horner).
#[must_use]
#[inline]
pub fn eval_cubic(p: &Cubic, s: f64) -> f64 {
    ((p[3] * s + p[2]) * s + p[1]) * s + p[0]
}

/// The first `s` in `[0, s_max]` where the cubic is `<= 0`, given that it is the interpolant of
/// a cell along a ray (so the first such `s` is the surface crossing).
///
/// Following Marmitt et al. 2004: the roots of the derivative (a quadratic) split the interval
/// into pieces on which the cubic is monotone; the first piece whose end value is `<= 0` holds
/// the first root, alone, and the earlier pieces are positive throughout. The root is then
/// bracketed and refined by the Illinois variant of regula falsi, which keeps the bracket
/// (robust where Newton could leave it) and converges superlinearly. A value `<= 0` at `s = 0`
/// returns 0, and a cubic that only touches zero at an extremum counts as a crossing there.
#[must_use]
pub fn cubic_first_root(p: &Cubic, s_max: f32) -> Option<f32> {
    if p[0] <= 0.0 {
        return Some(0.0);
    }
    if s_max.is_nan() || s_max <= 0.0 {
        return None;
    }
    let s_max = f64::from(s_max);
    let mut splits = [s_max; 3];
    let mut n = 0;
    for r in quadratic_roots(3.0 * p[3], 2.0 * p[2], p[1])
        .into_iter()
        .flatten()
    {
        if r > 0.0 && r < s_max {
            splits[n] = r;
            n += 1;
        }
    }
    if n == 2 && splits[0] > splits[1] {
        splits.swap(0, 1);
    }
    let (mut sa, mut fa) = (0.0f64, p[0]);
    for &sb in &splits[..=n] {
        let fb = eval_cubic(p, sb);
        if fb <= 0.0 {
            return Some(refine_root(p, sa, fa, sb, fb) as f32);
        }
        sa = sb;
        fa = fb;
    }
    None
}

/// Real roots of `a s^2 + b s + c` (the numerically stable form; a vanishing `a` leaves the
/// linear root).
fn quadratic_roots(a: f64, b: f64, c: f64) -> [Option<f64>; 2] {
    if a == 0.0 {
        return [(b != 0.0).then(|| -c / b), None];
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [None, None];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        // b = 0 and c = 0: a double root at 0.
        return [Some(0.0), None];
    }
    [Some(q / a), Some(c / q)]
}

/// Illinois regula falsi on a bracket with `f(sa) > 0 >= f(sb)`, to a relative width of 1e-9.
fn refine_root(p: &Cubic, mut sa: f64, mut fa: f64, mut sb: f64, mut fb: f64) -> f64 {
    if fb == 0.0 {
        return sb;
    }
    let tol = 1e-9 * sb.max(1e-30);
    let mut side = 0i8;
    for _ in 0..100 {
        if sb - sa <= tol {
            break;
        }
        let mut s = (sa * fb - sb * fa) / (fb - fa);
        if !(s > sa && s < sb) {
            s = 0.5 * (sa + sb);
        }
        let fs = eval_cubic(p, s);
        if fs == 0.0 {
            return s;
        }
        if fs > 0.0 {
            sa = s;
            fa = fs;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            sb = s;
            fb = fs;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
    }
    0.5 * (sa + sb)
}

/// The trilinear blend of cell corners at local coordinates `u` (for tests and debugging; the
/// marcher evaluates [`cell_cubic`]).
#[must_use]
pub fn trilinear_local(c: &[f32; 8], u: DVec3) -> f64 {
    let v = c.map(f64::from);
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let x00 = lerp(v[0], v[1], u.x);
    let x10 = lerp(v[2], v[3], u.x);
    let x01 = lerp(v[4], v[5], u.x);
    let x11 = lerp(v[6], v[7], u.x);
    lerp(lerp(x00, x10, u.y), lerp(x01, x11, u.y), u.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rng(u64);
    impl Rng {
        fn f(&mut self) -> f32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    #[test]
    fn cubic_equals_the_trilinear_blend_along_the_ray() {
        let mut r = Rng(7);
        for _ in 0..500 {
            let c: [f32; 8] = std::array::from_fn(|_| r.f() * 2.0 - 1.0);
            let a = Vec3::new(r.f(), r.f(), r.f());
            let b = Vec3::new(r.f() - 0.5, r.f() - 0.5, r.f() - 0.5) * 3.0;
            let p = cell_cubic(&c, a, b);
            for k in 0..5 {
                let s = k as f64 * 0.1;
                let direct = trilinear_local(&c, a.as_dvec3() + b.as_dvec3() * s);
                assert!((eval_cubic(&p, s) - direct).abs() < 1e-12);
            }
        }
    }

    /// The obvious twin: fine uniform sampling of the blend, then bisection.
    fn brute_first_root(c: &[f32; 8], a: Vec3, b: Vec3, s_max: f32) -> Option<(f64, f64)> {
        let f = |s: f64| trilinear_local(c, a.as_dvec3() + b.as_dvec3() * s);
        let n = 20_000;
        let mut prev = 0.0;
        let mut min_seen = f64::INFINITY;
        for i in 0..=n {
            let s = s_max as f64 * i as f64 / n as f64;
            let v = f(s);
            min_seen = min_seen.min(v);
            if v <= 0.0 {
                if i == 0 {
                    return Some((0.0, min_seen));
                }
                let (mut lo, mut hi) = (prev, s);
                for _ in 0..60 {
                    let m = 0.5 * (lo + hi);
                    if f(m) > 0.0 { lo = m } else { hi = m }
                }
                return Some((0.5 * (lo + hi), min_seen));
            }
            prev = s;
        }
        None
    }

    #[test]
    fn first_root_matches_brute_force_sampling() {
        let mut r = Rng(99);
        let mut found = 0;
        for _ in 0..3000 {
            let c: [f32; 8] = std::array::from_fn(|_| r.f() * 2.0 - 0.7);
            let a = Vec3::new(r.f(), r.f(), r.f());
            let b = Vec3::new(r.f() - 0.5, r.f() - 0.5, r.f() - 0.5) * 2.0;
            let s_max = 1.0;
            let fast = cubic_first_root(&cell_cubic(&c, a, b), s_max);
            let slow = brute_first_root(&c, a, b, s_max);
            match (fast, slow) {
                (Some(x), Some((y, _))) => {
                    found += 1;
                    assert!((x as f64 - y).abs() < 1e-5, "fast {x} slow {y} for {c:?}");
                }
                (None, None) => {}
                // Sampling can step over a dip that is narrower than its spacing; the exact
                // solver must not, so only that direction may disagree, and only for a dip
                // that is barely below zero.
                (Some(x), None) => {
                    let v = trilinear_local(&c, a.as_dvec3() + b.as_dvec3() * x as f64);
                    assert!(v.abs() < 1e-6, "fast root {x} not a root: {v}");
                }
                (None, Some((y, _))) => panic!("missed root at {y} for {c:?} {a} {b}"),
            }
        }
        assert!(found > 500, "too few crossings exercised: {found}");
    }

    #[test]
    fn tangent_touch_counts_as_a_crossing() {
        // Along x with y = z = 0.5: blend = (x - 0.5)^2 style from corners? Build the cubic
        // directly instead: p(s) = (s - 0.5)^2 touches zero at 0.5.
        let p: Cubic = [0.25, -1.0, 1.0, 0.0];
        let r = cubic_first_root(&p, 1.0).unwrap();
        assert!((r - 0.5).abs() < 1e-6);
        // Positive throughout: no root.
        let q: Cubic = [0.3, -1.0, 1.0, 0.0];
        assert_eq!(cubic_first_root(&q, 1.0), None);
    }
}
