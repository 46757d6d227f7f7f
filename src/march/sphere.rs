//! Sphere tracing (J. C. Hart, "Sphere tracing: a geometric method for the antialiased ray
//! tracing of implicit surfaces", The Visual Computer 12, 1996): step by the distance bound
//! until it drops below epsilon.

use super::{MarchConfig, Ray, Step, StepKind, Trace, TraceKind, inv_lipschitz, march_interval};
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
    mut observe: impl FnMut(&Step),
) -> Trace {
    let Some((t0, t_end)) = march_interval(field.bounds(), ray, cfg) else {
        return Trace {
            kind: TraceKind::Miss,
            t: cfg.far,
            steps: 0,
        };
    };
    let inv_l = inv_lipschitz(field.lipschitz());
    let mut t = t0;
    for i in 0..cfg.max_steps {
        let d = field.distance(ray.at(t)) * inv_l;
        if d < cfg.eps_at(t) {
            observe(&Step {
                index: i,
                t,
                value: d,
                kind: StepKind::Hit,
            });
            return Trace {
                kind: TraceKind::Hit,
                t,
                steps: i,
            };
        }
        observe(&Step {
            index: i,
            t,
            value: d,
            kind: StepKind::Advance { length: d },
        });
        t += d;
        if t > t_end {
            return Trace {
                kind: TraceKind::Miss,
                t,
                steps: i + 1,
            };
        }
    }
    Trace {
        kind: TraceKind::Capped,
        t,
        steps: cfg.max_steps,
    }
}
