//! Measuring what a grid loses: error of any field against a reference field over seeded
//! sample sets, convergence orders, the tessellation / grid split, and resolution sweeps with
//! their CSV, Markdown and PNG reports.
//!
//! Everything here takes fields through the [`Sdf`](crate::sdf::Sdf) trait, so a baked grid,
//! an analytic shape and the exact distance to a mesh are measured the same way.
//!
//! - [`samples`]: [`SampleSet`] uniform in a box, near the surface (`|ref| < band`), on the
//!   surface (Newton projection), all from a seed.
//! - [`stats`]: [`compare`] gives [`ErrorStats`] (max, mean, RMS, wrong signs, `|grad| - 1`);
//!   [`surface_error`] and [`normal_angle_error`] measure a renderer's hits;
//!   [`convergence_order`] fits the slope of log error against log voxel size.
//! - [`evaluation`]: the one error computation of a grid against a reference that `demo`,
//!   `eval` and `sweep` share ([`grid_error`], [`ErrorSets`]).
//! - [`chain`]: analytic -> mesh -> grid, tessellation and grid error apart.
//! - [`reference`](mod@reference): built-in analytic scenes (`scene:sphere`, `scene:torus`, `scene:box`) and
//!   the mesh distance reference.
//! - [`sweep`](mod@sweep): the resolution sweep driver and its `sweep.csv` / `sweep.md`
//!   writers; [`plot`]: the PNG plots.

pub mod chain;
pub mod evaluation;
#[cfg(feature = "plot")]
pub mod plot;
pub mod reference;
pub mod report;
pub mod rng;
pub mod samples;
pub mod stats;
pub mod surface;
pub mod sweep;

pub use chain::{ChainSplit, split};
pub use evaluation::{ErrorConfig, ErrorSets, GridError, SignFlips, grid_error, measure_box};
pub use reference::{Feature, Reference, ReferenceKind};
pub use samples::{SampleKind, SampleSet, evaluate, gradient_at, gradients};
pub use stats::{
    CompareOptions, ErrorStats, GradientStats, OrderFit, Summary, compare, compare_grouped,
    convergence_order, gradient_stats, normal_angle_error, surface_error,
};
pub use sweep::{Baked, RenderStats, Sweep, SweepConfig, SweepRow, sweep};
