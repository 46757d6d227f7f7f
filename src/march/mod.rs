//! Finding where rays meet a field: sphere tracing ([`sphere`]), enhanced sphere tracing with
//! over-relaxation ([`enhanced`]), and DDA through grid cells with the exact zero crossing of the
//! trilinear interpolant ([`dda`]); surface normals ([`normal`]).
//!
//! Every marcher is a total kernel: it returns a [`Trace`] (hit, miss, or capped at
//! `max_steps`) and never fails. Configuration lives in [`MarchConfig`]. Each marcher has an
//! `_observed` form that reports every [`Step`] to a caller closure (the one-ray debug view of
//! `sdfbake ray`); the plain form passes a no-op closure that the compiler removes.

pub mod dda;
pub mod enhanced;
pub mod grid;
pub mod normal;
pub mod sphere;

use glam::{UVec3, Vec3};

use crate::aabb::Aabb;
use crate::error::{Error, Result};
use crate::grid::GridSpec;
use crate::sdf::Sdf;

pub use dda::{dda_march, dda_march_observed};
pub use enhanced::{
    enhanced_sphere_trace, enhanced_sphere_trace_grid, enhanced_sphere_trace_grid_observed,
    enhanced_sphere_trace_observed,
};
pub use grid::MarchGrid;
pub use normal::normal_tetrahedron;
pub use sphere::{
    sphere_trace, sphere_trace_grid, sphere_trace_grid_observed, sphere_trace_observed,
};

/// A ray `origin + t * dir`, `t >= 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Direction; must be unit length (every marcher measures `t` in world units).
    pub dir: Vec3,
}

impl Ray {
    /// A ray from `origin` along `dir`, normalised here; `None` for a zero or non-finite
    /// direction.
    #[must_use]
    pub fn new(origin: Vec3, dir: Vec3) -> Option<Ray> {
        Some(Ray {
            origin,
            dir: dir.try_normalize()?,
        })
    }

    /// The point at parameter `t`.
    #[must_use]
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// How a marcher stops and how far it may go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarchConfig {
    /// A sphere tracer stops when the distance bound `|f| / L` drops below this (the seed's
    /// `eps`). DDA finds the exact crossing and ignores it.
    pub eps: f32,
    /// Rays are followed up to `t = far`; beyond it they miss.
    pub far: f32,
    /// Most steps per ray (the seed's `maxSteps`). A ray still marching then is
    /// [`TraceKind::Capped`]: not a hit, and counted separately.
    pub max_steps: u32,
    /// Pixel-scaled epsilon: with `Some(s)`, the threshold at distance `t` is
    /// `max(eps, s * t)`, with `s` the size of a pixel at unit distance (the cone slope of a
    /// pixel). Far surfaces then stop at the pixel's footprint instead of grinding to `eps`.
    pub pixel_eps: Option<f32>,
    /// Over-relaxation factor `omega` of enhanced sphere tracing, in `[1, 2)` (Keinert et al.
    /// use 1.2 to 1.6; 1 is plain sphere tracing).
    pub relaxation: f32,
    /// Skip the parts of the ray outside the field's [`Sdf::bounds`] (padded by the largest
    /// epsilon). Sound by the contract of `bounds`; off, the march starts at `t = 0` exactly
    /// as the seed's loop does.
    pub clip_to_bounds: bool,
}

impl MarchConfig {
    /// The seed page's settings: `eps = 1e-3`, `far = 50`, `max_steps = 128`, no pixel
    /// epsilon, no clipping (over-relaxation 1.6 for the enhanced marcher).
    pub const SEED: MarchConfig = MarchConfig {
        eps: 1e-3,
        far: 50.0,
        max_steps: 128,
        pixel_eps: None,
        relaxation: 1.6,
        clip_to_bounds: false,
    };

    /// Threshold at distance `t` (see [`MarchConfig::pixel_eps`]).
    #[must_use]
    #[inline]
    pub fn eps_at(&self, t: f32) -> f32 {
        match self.pixel_eps {
            Some(s) => self.eps.max(s * t),
            None => self.eps,
        }
    }

    /// Checks the ranges: positive finite `eps` and `far`, at least one step, `relaxation`
    /// in `[1, 2)`, non-negative finite pixel slope.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::InvalidArgument(what));
        if !(self.eps.is_finite() && self.eps > 0.0) {
            return bad(format!("eps {} must be a positive number", self.eps));
        }
        if !(self.far.is_finite() && self.far > 0.0) {
            return bad(format!("far {} must be a positive number", self.far));
        }
        if self.max_steps == 0 {
            return bad("max steps must be at least 1".into());
        }
        if !(self.relaxation >= 1.0 && self.relaxation < 2.0) {
            return bad(format!(
                "relaxation {} must be in [1, 2) (2 or more can step past a surface without noticing)",
                self.relaxation
            ));
        }
        if let Some(s) = self.pixel_eps
            && !(s.is_finite() && s >= 0.0)
        {
            return bad(format!(
                "pixel epsilon slope {s} must be a non-negative number"
            ));
        }
        Ok(())
    }
}

impl Default for MarchConfig {
    /// The seed's settings with 256 steps (grid fields step by `d / sqrt 3`, see
    /// [`MarchGrid`]) and clipping to the field's bounds.
    fn default() -> Self {
        MarchConfig {
            max_steps: 256,
            clip_to_bounds: true,
            ..MarchConfig::SEED
        }
    }
}

/// How a march ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TraceKind {
    /// The ray met the surface at `t`.
    Hit,
    /// The ray left the field's bounds or passed `far` without meeting the surface.
    Miss,
    /// `max_steps` ran out first (typically a grazing ray). Treated as a miss when shading,
    /// but counted apart: it is a cost, not an answer.
    Capped,
}

/// The result of marching one ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trace {
    /// How the march ended.
    pub kind: TraceKind,
    /// Ray parameter where it ended: the hit for [`TraceKind::Hit`], the last position
    /// otherwise (`far` when the bounds ruled the ray out before any step).
    pub t: f32,
    /// Steps taken: sphere-tracing advances (the seed's step count), or cells and jumps of DDA.
    pub steps: u32,
}

impl Trace {
    /// A miss that ended at `t` after `steps` steps.
    #[must_use]
    pub fn miss(t: f32, steps: u32) -> Trace {
        Trace {
            kind: TraceKind::Miss,
            t,
            steps,
        }
    }

    /// `Some(t)` for a hit.
    #[must_use]
    pub fn hit_t(&self) -> Option<f32> {
        (self.kind == TraceKind::Hit).then_some(self.t)
    }

    /// True for a hit.
    #[must_use]
    pub fn is_hit(&self) -> bool {
        self.kind == TraceKind::Hit
    }
}

/// What one step of a march did, reported to the `_observed` marchers' closures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Step number, from 0.
    pub index: u32,
    /// Ray parameter at the start of the step.
    pub t: f32,
    /// The field value there (divided by the Lipschitz constant for sphere tracers), or, for a
    /// DDA cell, the smallest corner value.
    pub value: f32,
    /// What kind of step it was.
    pub kind: StepKind,
}

/// Kinds of [`Step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepKind {
    /// A sphere-tracing step of `value` (times the relaxation factor for the enhanced marcher).
    Advance {
        /// Length of the step taken.
        length: f32,
    },
    /// Enhanced sphere tracing found the unbounding spheres of two steps disjoint (it may have
    /// jumped over a surface) and went back.
    Rollback {
        /// Length of the (negative) correction.
        length: f32,
    },
    /// DDA entered a cell with no sign change possible and moved to the next cell.
    Cell {
        /// Cell index (its lowest sample).
        cell: UVec3,
    },
    /// DDA skipped empty space: the cell's corner values bound the distance from below, so it
    /// jumped `length` along the ray.
    Jump {
        /// Cell the jump started in.
        cell: UVec3,
        /// Length of the jump.
        length: f32,
    },
    /// DDA solved the cubic of a cell that may hold a crossing.
    Solve {
        /// Cell index.
        cell: UVec3,
        /// The crossing, if the cell holds one.
        root: Option<f32>,
    },
    /// The last evaluation, at the hit.
    Hit,
}

/// The marching algorithms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// Sphere tracing (Hart 1996), the seed's loop.
    Sphere,
    /// Enhanced sphere tracing (Keinert et al. 2014): over-relaxed steps with rollback.
    Enhanced,
    /// Cell-by-cell DDA (Amanatides & Woo 1987) with the exact cubic root per cell (Marmitt et
    /// al. 2004); needs grid samples.
    Dda,
}

impl Method {
    /// Lower-case name (`sphere`, `enhanced`, `dda`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Method::Sphere => "sphere",
            Method::Enhanced => "enhanced",
            Method::Dda => "dda",
        }
    }
}

/// A marching method bound to the field it marches. DDA needs samples, so it takes a
/// [`MarchGrid`]; sphere tracers take any [`Sdf`], and have grid forms that clip to the sample
/// box and sample in index space (the same field, a faster loop; a [`crate::grid::DenseGrid`]
/// gets a loop specialised for it).
#[derive(Clone, Copy)]
pub enum Marcher<'a> {
    /// Sphere tracing of a field.
    Sphere(&'a dyn Sdf),
    /// Enhanced sphere tracing of a field.
    Enhanced(&'a dyn Sdf),
    /// Sphere tracing of a grid's interpolant ([`sphere_trace_grid`]).
    SphereGrid(&'a dyn MarchGrid),
    /// Enhanced sphere tracing of a grid's interpolant ([`enhanced_sphere_trace_grid`]).
    EnhancedGrid(&'a dyn MarchGrid),
    /// DDA through a grid.
    Dda(&'a dyn MarchGrid),
}

impl<'a> Marcher<'a> {
    /// Marches one ray.
    #[must_use]
    pub fn trace(&self, ray: &Ray, cfg: &MarchConfig) -> Trace {
        match *self {
            Marcher::Sphere(f) => sphere_trace(f, ray, cfg),
            Marcher::Enhanced(f) => enhanced_sphere_trace(f, ray, cfg),
            Marcher::SphereGrid(g) => sphere_trace_grid(g, ray, cfg),
            Marcher::EnhancedGrid(g) => enhanced_sphere_trace_grid(g, ray, cfg),
            Marcher::Dda(g) => dda_march(g, ray, cfg),
        }
    }

    /// Marches one ray, reporting every step to `observe`.
    pub fn trace_observed(
        &self,
        ray: &Ray,
        cfg: &MarchConfig,
        observe: &mut dyn FnMut(&Step),
    ) -> Trace {
        match *self {
            Marcher::Sphere(f) => sphere_trace_observed(f, ray, cfg, observe),
            Marcher::Enhanced(f) => enhanced_sphere_trace_observed(f, ray, cfg, observe),
            Marcher::SphereGrid(g) => sphere_trace_grid_observed(g, ray, cfg, observe),
            Marcher::EnhancedGrid(g) => enhanced_sphere_trace_grid_observed(g, ray, cfg, observe),
            Marcher::Dda(g) => dda_march_observed(g, ray, cfg, observe),
        }
    }

    /// The field as an [`Sdf`] (for normals, shadows and occlusion).
    #[must_use]
    pub fn field(&self) -> &'a dyn Sdf {
        match *self {
            Marcher::Sphere(f) | Marcher::Enhanced(f) => f,
            Marcher::SphereGrid(g) | Marcher::EnhancedGrid(g) | Marcher::Dda(g) => g,
        }
    }

    /// Which method this is.
    #[must_use]
    pub fn method(&self) -> Method {
        match self {
            Marcher::Sphere(_) | Marcher::SphereGrid(_) => Method::Sphere,
            Marcher::Enhanced(_) | Marcher::EnhancedGrid(_) => Method::Enhanced,
            Marcher::Dda(_) => Method::Dda,
        }
    }
}

/// Parameter interval `[t0, t1]` where `ray` is inside `b` (slab method), or `None`.
#[must_use]
#[inline]
pub fn ray_box(ray: &Ray, b: &Aabb) -> Option<(f32, f32)> {
    let mut t0 = f32::NEG_INFINITY;
    let mut t1 = f32::INFINITY;
    for a in 0..3 {
        let o = ray.origin[a];
        let d = ray.dir[a];
        if d == 0.0 {
            // Parallel to the slab: inside it or never.
            if o < b.min[a] || o > b.max[a] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d;
        let (mut near, mut far) = ((b.min[a] - o) * inv, (b.max[a] - o) * inv);
        if near > far {
            std::mem::swap(&mut near, &mut far);
        }
        t0 = t0.max(near);
        t1 = t1.min(far);
    }
    (t0 <= t1).then_some((t0, t1))
}

/// What a grid's walk near the surface ([`dda::walk_near`]) leaves a marching loop with: the
/// end of the march, or where (and after how many steps) to go on.
pub(crate) type NearWalk = std::ops::ControlFlow<Trace, (f32, u32)>;

/// Reports a hit at `t` to `observe`, as step `index` with value `value`, and returns it as the
/// trace of a march of `steps` steps.
#[inline(always)]
pub(crate) fn report_hit(
    observe: &mut impl FnMut(&Step),
    (index, steps): (u32, u32),
    t: f32,
    value: f32,
) -> Trace {
    observe(&Step {
        index,
        t,
        value,
        kind: StepKind::Hit,
    });
    Trace {
        kind: TraceKind::Hit,
        t,
        steps,
    }
}

/// A marching loop's share of a near-surface walk that took over at sample `index` (`t`, bound
/// `value`): a hit is reported ([`report_hit`]) and, like any other end, returned as `Break`;
/// a walk that left the surface's cells is observed as one advance to where it left and
/// returned as `Continue((left, steps))`, for the loop to resume there.
#[inline(always)]
pub(crate) fn follow_walk(
    observe: &mut impl FnMut(&Step),
    walk: NearWalk,
    index: u32,
    t: f32,
    value: f32,
) -> NearWalk {
    match walk {
        std::ops::ControlFlow::Break(end) if end.is_hit() => {
            std::ops::ControlFlow::Break(report_hit(observe, (index, end.steps), end.t, value))
        }
        std::ops::ControlFlow::Continue((left, steps)) => {
            observe(&Step {
                index,
                t,
                value,
                kind: StepKind::Advance { length: left - t },
            });
            std::ops::ControlFlow::Continue((left, steps))
        }
        end => end,
    }
}

/// A marching loop over a distance bound `bound(t)` on `[t0, t_end]` (plain or enhanced sphere
/// tracing), so that the field and grid set-up around it is written once.
pub(crate) trait BoundLoop: Copy {
    /// `refine(a, b)`: the first zero crossing of the field in `(a, b]`, where the loop stepped
    /// from a point outside (`a`) to one inside (`b`) without stopping; `None` leaves the hit at
    /// `b`. `walk(t, d, steps)`: at a sample `t` of bound `d` that did not stop the loop, after
    /// `steps` steps, `Some` takes over near the surface ([`dda::walk_near`]), `None` steps on.
    /// The loops end with [`report_hit`] for every hit.
    fn run(
        self,
        bound: impl Fn(f32) -> f32,
        refine: impl Fn(f32, f32) -> Option<f32>,
        walk: impl Fn(f32, f32, u32) -> Option<NearWalk>,
        span: (f32, f32),
        cfg: &MarchConfig,
        observe: impl FnMut(&Step),
    ) -> Trace;
}

/// Runs `lp` along `ray` through `field` (its distance divided by its Lipschitz constant),
/// clipped to the field's bounds.
#[inline(always)]
pub(crate) fn trace_field<S: Sdf + ?Sized, L: BoundLoop>(
    field: &S,
    ray: &Ray,
    cfg: &MarchConfig,
    observe: impl FnMut(&Step),
    lp: L,
) -> Trace {
    let Some((t0, t_end)) = march_interval(field.bounds(), ray, cfg) else {
        return Trace::miss(cfg.far, 0);
    };
    let inv_l = inv_lipschitz(field.lipschitz());
    lp.run(
        |t| field.distance(ray.at(t)) * inv_l,
        |_, _| None,
        |_, _, _| None,
        (t0, t_end),
        cfg,
        observe,
    )
}

/// Runs `lp` along `ray` through a grid's trilinear interpolant, clipped to its sample box once,
/// each step sampling in index space ([`MarchGrid::sample_index`], no world-space box test).
/// Outside the box a grid's field is only its lower bound, and the surface is inside, so nothing
/// is lost. Dense grids get a monomorphised loop (sampling inlines).
#[inline(always)]
pub(crate) fn trace_grid<G: MarchGrid + ?Sized, L: BoundLoop>(
    grid: &G,
    ray: &Ray,
    cfg: &MarchConfig,
    observe: impl FnMut(&Step),
    lp: L,
) -> Trace {
    if let Some(d) = grid.as_dense() {
        return trace_grid_impl(d, ray, cfg, observe, lp);
    }
    trace_grid_impl(grid, ray, cfg, observe, lp)
}

#[inline(always)]
fn trace_grid_impl<G: MarchGrid + ?Sized, L: BoundLoop>(
    grid: &G,
    ray: &Ray,
    cfg: &MarchConfig,
    observe: impl FnMut(&Step),
    lp: L,
) -> Trace {
    let Some((t0, t_end)) = grid_interval(grid.spec(), ray, cfg) else {
        return Trace::miss(cfg.far, 0);
    };
    let inv_l = inv_lipschitz(grid.lipschitz());
    let spec = grid.spec();
    let oi = spec.to_index_space(ray.origin);
    let di = ray.dir / spec.voxel_size;
    let near = spec.voxel_size;
    lp.run(
        |t| grid.sample_index(oi + di * t) * inv_l,
        |a, b| dda::first_root_between(grid, oi, di, a, b),
        // Within a voxel of the surface the cells are walked for the first point under the
        // threshold: where a step happens to land decides nothing (a sheet thinner than a
        // voxel, whose interpolant dips towards zero without crossing it, is hit or missed the
        // same way from any start, and by a band grid as by the dense one).
        |t, d, steps| {
            (d < near * inv_l).then(|| {
                dda::walk_near(
                    grid,
                    (oi, di),
                    (t, t_end),
                    near,
                    |t| cfg.eps_at(t) / inv_l,
                    (steps, cfg.max_steps),
                )
            })
        },
        (t0, t_end),
        cfg,
        observe,
    )
}

/// Where a sphere tracer runs along `ray`: `[t_start, t_end]` within `[0, far]`, clipped to the
/// field's bounds (padded by the largest epsilon) when `cfg.clip_to_bounds`; `None` when the
/// bounds rule the ray out.
#[inline]
pub(crate) fn march_interval(
    bounds: Option<Aabb>,
    ray: &Ray,
    cfg: &MarchConfig,
) -> Option<(f32, f32)> {
    match bounds {
        Some(b) if cfg.clip_to_bounds => {
            let pad = cfg.eps_at(cfg.far);
            let (t0, t1) = ray_box(ray, &b.padded(pad))?;
            let (t0, t1) = (t0.max(0.0), t1.min(cfg.far));
            (t0 <= t1).then_some((t0, t1))
        }
        _ => Some((0.0, cfg.far)),
    }
}

/// Where a grid marcher runs along `ray`: the sample box (where the interpolant is defined and
/// the surface lies) within `[0, far]`.
#[inline]
pub(crate) fn grid_interval(spec: &GridSpec, ray: &Ray, cfg: &MarchConfig) -> Option<(f32, f32)> {
    let (t0, t1) = ray_box(ray, &spec.sample_bounds())?;
    let (t0, t1) = (t0.max(0.0), t1.min(cfg.far));
    (t0 <= t1).then_some((t0, t1))
}

/// `1 / L` for a field's Lipschitz bound, with a non-positive or non-finite bound read as 1.
#[inline]
pub(crate) fn inv_lipschitz(l: f32) -> f32 {
    if l.is_finite() && l > 0.0 {
        1.0 / l
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_box_handles_axis_parallel_rays() {
        let b = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let r = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z).unwrap();
        assert_eq!(ray_box(&r, &b), Some((1.0, 2.0)));
        let r = Ray::new(Vec3::new(2.0, 0.5, -1.0), Vec3::Z).unwrap();
        assert_eq!(ray_box(&r, &b), None);
        assert!(Ray::new(Vec3::ZERO, Vec3::ZERO).is_none());
    }

    #[test]
    fn config_validation_names_the_bad_value() {
        assert!(MarchConfig::SEED.validate().is_ok());
        let e = MarchConfig {
            relaxation: 2.0,
            ..MarchConfig::SEED
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("relaxation 2"));
        assert!(
            MarchConfig {
                eps: 0.0,
                ..MarchConfig::SEED
            }
            .validate()
            .is_err()
        );
    }
}
