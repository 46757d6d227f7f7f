//! Sphere tracing (J. C. Hart, "Sphere tracing: a geometric method for the antialiased ray
//! tracing of implicit surfaces", The Visual Computer 12, 1996): step by the distance bound
//! until it drops below epsilon.

use std::ops::ControlFlow;

use super::{
    BoundLoop, MarchConfig, MarchGrid, NearWalk, Ray, Step, StepKind, Trace, TraceKind,
    follow_walk, report_hit, trace_field, trace_grid,
};
use crate::sdf::Sdf;

/// Sphere-traces `ray` through `field`. See [`sphere_trace_observed`].
#[must_use]
#[inline]
pub fn sphere_trace<S: Sdf + ?Sized>(field: &S, ray: &Ray, cfg: &MarchConfig) -> Trace {
    sphere_trace_observed(field, ray, cfg, |_| {})
}

/// Sphere-traces `ray` through `field`, reporting every step to `observe`.
///
/// The loop is the seed's `rayMarch`: at step `i`, with `d = f(p) / L` (`L` the field's
/// [`Sdf::lipschitz`], so `d` is a distance bound for the field as evaluated), stop with a hit at
/// `t` when `d < eps(t)` (the step count is then `i`, the number of advances made); otherwise
/// advance `t += d` and miss once `t` passes `far` (or the clipped bounds). After `max_steps`
/// advances the ray is [`TraceKind::Capped`]. A ray that starts inside (`d < 0`) hits at once.
pub fn sphere_trace_observed<S: Sdf + ?Sized>(
    field: &S,
    ray: &Ray,
    cfg: &MarchConfig,
    observe: impl FnMut(&Step),
) -> Trace {
    trace_field(field, ray, cfg, observe, SphereLoop)
}

/// Sphere-traces `ray` through the trilinear interpolant of `grid`, clipped to its sample box.
/// See [`sphere_trace_grid_observed`].
#[must_use]
#[inline]
pub fn sphere_trace_grid<G: MarchGrid + ?Sized>(grid: &G, ray: &Ray, cfg: &MarchConfig) -> Trace {
    sphere_trace_grid_observed(grid, ray, cfg, |_| {})
}

/// Sphere tracing specialised for grids: the loop of [`sphere_trace_observed`] on the same
/// field (the grid's trilinear interpolant, stepping by `f / sqrt 3`, see [`MarchGrid`]), but
/// the ray is clipped to the sample box once and each step samples in index space
/// ([`MarchGrid::sample_index`]), without the world-space box test. Outside the box a grid's
/// field is only its lower bound, and the surface is inside, so nothing is lost.
///
/// Two things make the answer independent of where the steps land, so that a band grid and the
/// dense grid of the same samples (which step differently away from the surface) hit the same
/// point: within a voxel of the surface the cells are walked in order and solved exactly for
/// the first point under the threshold (one step per cell, reported to `observe` as one
/// advance over the walk); and a step that lands inside is refined to the first crossing
/// between it and the step before.
pub fn sphere_trace_grid_observed<G: MarchGrid + ?Sized>(
    grid: &G,
    ray: &Ray,
    cfg: &MarchConfig,
    observe: impl FnMut(&Step),
) -> Trace {
    trace_grid(grid, ray, cfg, observe, SphereLoop)
}

/// The loop as a [`BoundLoop`], for [`trace_field`] and [`trace_grid`].
#[derive(Clone, Copy)]
struct SphereLoop;

impl BoundLoop for SphereLoop {
    #[inline(always)]
    fn run(
        self,
        bound: impl Fn(f32) -> f32,
        refine: impl Fn(f32, f32) -> Option<f32>,
        walk: impl Fn(f32, f32, u32) -> Option<NearWalk>,
        (t0, t_end): (f32, f32),
        cfg: &MarchConfig,
        observe: impl FnMut(&Step),
    ) -> Trace {
        sphere_loop(bound, refine, walk, t0, t_end, cfg, observe)
    }
}

/// The sphere-tracing loop over a distance bound `bound(t)` on `[t0, t_end]`.
#[inline(always)]
fn sphere_loop(
    bound: impl Fn(f32) -> f32,
    refine: impl Fn(f32, f32) -> Option<f32>,
    walk: impl Fn(f32, f32, u32) -> Option<NearWalk>,
    t0: f32,
    t_end: f32,
    cfg: &MarchConfig,
    mut observe: impl FnMut(&Step),
) -> Trace {
    let mut t = t0;
    // Where the previous sample was (outside: the loop did not stop there).
    let mut prev_t = t0;
    let mut i = 0;
    while i < cfg.max_steps {
        let d = bound(t);
        if d < cfg.eps_at(t) {
            // A step from outside that lands inside crossed the surface between the two
            // samples, where the field is not the distance bound it claims (the sign jump over
            // an open mesh's hole): the hit is the first crossing, not wherever the step landed.
            let t = if d < 0.0 && i > 0 {
                refine(prev_t, t).unwrap_or(t)
            } else {
                t
            };
            return report_hit(&mut observe, (i, i), t, d);
        }
        match walk(t, d, i).map(|w| follow_walk(&mut observe, w, i, t, d)) {
            Some(ControlFlow::Break(end)) => return end,
            Some(ControlFlow::Continue((left, steps))) => {
                (prev_t, t, i) = (left, left, steps);
                continue;
            }
            None => {}
        }
        observe(&Step {
            index: i,
            t,
            value: d,
            kind: StepKind::Advance { length: d },
        });
        prev_t = t;
        t += d;
        i += 1;
        if t > t_end {
            return Trace::miss(t, i);
        }
    }
    Trace {
        kind: TraceKind::Capped,
        t,
        steps: cfg.max_steps,
    }
}
