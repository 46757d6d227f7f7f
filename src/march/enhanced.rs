//! Enhanced sphere tracing: over-relaxed steps with rollback (B. Keinert, H. Schäfer, J. Korndörfer,
//! U. Ganse, M. Stamminger, "Enhanced Sphere Tracing", STAG 2014, Algorithm 1).

use std::ops::ControlFlow;

use super::{
    BoundLoop, MarchConfig, MarchGrid, NearWalk, Ray, Step, StepKind, Trace, TraceKind,
    follow_walk, report_hit, trace_field, trace_grid,
};
use crate::sdf::Sdf;

/// Enhanced sphere tracing of `ray` through `field`. See [`enhanced_sphere_trace_observed`].
#[must_use]
#[inline]
pub fn enhanced_sphere_trace<S: Sdf + ?Sized>(field: &S, ray: &Ray, cfg: &MarchConfig) -> Trace {
    enhanced_sphere_trace_observed(field, ray, cfg, |_| {})
}

/// Enhanced sphere tracing, reporting every step to `observe`.
///
/// Each step is `omega * r` (`omega = cfg.relaxation`, `r = |f| / L`) instead of `r`. The step
/// from `t_prev` is safe when the unbounding spheres at both ends overlap (`r_prev + r >= step`):
/// together they then cover the segment, so no surface lies on it. When they do not, the step may
/// have jumped over a surface: the marcher goes back (`step -= omega * step`, which lands at
/// `t_prev + (2 - omega) omega r_prev`, inside the safe sphere) and continues with `omega = 1`,
/// as in the paper. A hit is `r < eps(t)` at a point whose step was not rejected. Over-relaxation
/// pays off where successive distances shrink slowly (rays along a surface): on the grazing
/// scene it needs clearly fewer steps than plain sphere tracing (tested).
///
/// Every evaluation, rejected or not, counts as a step against `max_steps`.
pub fn enhanced_sphere_trace_observed<S: Sdf + ?Sized>(
    field: &S,
    ray: &Ray,
    cfg: &MarchConfig,
    observe: impl FnMut(&Step),
) -> Trace {
    trace_field(field, ray, cfg, observe, EnhancedLoop)
}

/// Enhanced sphere tracing of a grid's interpolant, clipped to its sample box. See
/// [`enhanced_sphere_trace_grid_observed`].
#[must_use]
#[inline]
pub fn enhanced_sphere_trace_grid<G: MarchGrid + ?Sized>(
    grid: &G,
    ray: &Ray,
    cfg: &MarchConfig,
) -> Trace {
    enhanced_sphere_trace_grid_observed(grid, ray, cfg, |_| {})
}

/// Enhanced sphere tracing specialised for grids, as
/// [`super::sphere::sphere_trace_grid_observed`] is for plain sphere tracing.
pub fn enhanced_sphere_trace_grid_observed<G: MarchGrid + ?Sized>(
    grid: &G,
    ray: &Ray,
    cfg: &MarchConfig,
    observe: impl FnMut(&Step),
) -> Trace {
    trace_grid(grid, ray, cfg, observe, EnhancedLoop)
}

/// The loop as a [`BoundLoop`], for [`trace_field`] and [`trace_grid`].
#[derive(Clone, Copy)]
struct EnhancedLoop;

impl BoundLoop for EnhancedLoop {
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
        enhanced_loop(bound, refine, walk, t0, t_end, cfg, observe)
    }
}

/// Keinert et al.'s loop over a distance bound `bound(t)` on `[t0, t_end]`.
#[inline(always)]
fn enhanced_loop(
    bound: impl Fn(f32) -> f32,
    refine: impl Fn(f32, f32) -> Option<f32>,
    walk: impl Fn(f32, f32, u32) -> Option<NearWalk>,
    t0: f32,
    t_end: f32,
    cfg: &MarchConfig,
    mut observe: impl FnMut(&Step),
) -> Trace {
    let mut omega = cfg.relaxation;
    let mut t = t0;
    let mut prev_radius = 0.0f32;
    let mut step = 0.0f32;
    // The last sample outside the surface, if the previous sample was one.
    let mut outside_at: Option<f32> = None;
    let mut i = 0;
    while i < cfg.max_steps {
        let d = bound(t);
        let radius = d.abs();
        let fail = omega > 1.0 && radius + prev_radius < step;
        // Outside, then inside without a failed relaxation: the surface was crossed between the
        // two samples, where the field is not the distance bound it claims (the sign jump over an
        // open mesh's hole); the hit is the first crossing there (when the field can find it).
        if !fail
            && d < 0.0
            && let Some(a) = outside_at
            && let Some(r) = refine(a, t)
        {
            return report_hit(&mut observe, (i, i), r, d);
        }
        outside_at = (!fail && d > 0.0).then_some(t);
        // Near the surface a grid walks its cells (see the sphere loop).
        if !fail && d >= cfg.eps_at(t) {
            match walk(t, d, i).map(|w| follow_walk(&mut observe, w, i, t, d)) {
                Some(ControlFlow::Break(end)) => return end,
                Some(ControlFlow::Continue((left, steps))) => {
                    // A fresh start: no sphere behind to overlap.
                    (t, i, prev_radius, step) = (left, steps, 0.0, 0.0);
                    outside_at = Some(left);
                    continue;
                }
                None => {}
            }
        }
        // A ray that starts inside hits at once (the seed's rule `d < eps`); later, a point
        // within eps on either side of the surface is a hit (an undetected overshoot, possible
        // only when the spheres exactly touch, leaves d < 0 and the next step goes back).
        let hit = !fail
            && if i == 0 {
                d < cfg.eps_at(t)
            } else {
                radius < cfg.eps_at(t)
            };
        if hit {
            return report_hit(&mut observe, (i, i), t, d);
        }
        if fail {
            step -= omega * step;
            omega = 1.0;
        } else {
            step = d * omega;
        }
        prev_radius = radius;
        observe(&Step {
            index: i,
            t,
            value: d,
            kind: if fail {
                StepKind::Rollback { length: step }
            } else {
                StepKind::Advance { length: step }
            },
        });
        t += step;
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
