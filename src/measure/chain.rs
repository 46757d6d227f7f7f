//! The chain analytic -> mesh -> grid, with its two losses kept apart: tessellation error
//! (mesh distance vs the analytic field) and grid error (grid vs the mesh distance it was baked
//! from), next to the total (grid vs analytic) and the grid baked straight from the analytic
//! field (pure grid error, no tessellation).

use glam::Vec3;
use serde::Serialize;

use super::samples::evaluate;
use super::stats::ErrorStats;
use crate::sdf::Sdf;

/// The error budget of one grid of a tessellated analytic shape, over one sample set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ChainSplit {
    /// Mesh distance vs analytic field: what tessellation lost.
    pub tessellation: ErrorStats,
    /// Grid of the mesh vs mesh distance: what the grid lost.
    pub grid: ErrorStats,
    /// Grid of the mesh vs analytic field: both losses together.
    pub total: ErrorStats,
    /// Grid baked from the analytic field (same spec) vs the analytic field.
    pub grid_from_analytic: ErrorStats,
    /// Samples where `total > tessellation + grid` beyond rounding: the triangle inequality
    /// says there are none, so anything else means the three were not measured on the same
    /// points or fields.
    pub triangle_violations: usize,
}

impl ChainSplit {
    /// True when the aggregate bound `max total <= max tessellation + max grid` holds.
    #[must_use]
    pub fn max_bound_holds(&self) -> bool {
        self.total.max <= self.tessellation.max + self.grid.max + slack(self.total.max)
    }
}

fn slack(x: f64) -> f64 {
    1e-12 * (1.0 + x.abs())
}

/// Measures the chain at `points`. `mesh_grid` was baked from `mesh_field`, `analytic_grid`
/// from `analytic` with the same spec.
#[must_use]
pub fn split(
    analytic: &dyn Sdf,
    mesh_field: &dyn Sdf,
    mesh_grid: &dyn Sdf,
    analytic_grid: &dyn Sdf,
    points: &[Vec3],
) -> ChainSplit {
    let a = evaluate(analytic, points);
    let m = evaluate(mesh_field, points);
    let g = evaluate(mesh_grid, points);
    let ga = evaluate(analytic_grid, points);
    let triangle_violations = (0..points.len())
        .filter(|&i| {
            let (a, m, g) = (a[i] as f64, m[i] as f64, g[i] as f64);
            let total = (g - a).abs();
            total > (m - a).abs() + (g - m).abs() + slack(total)
        })
        .count();
    ChainSplit {
        tessellation: ErrorStats::from_values(points, &m, &a),
        grid: ErrorStats::from_values(points, &g, &m),
        total: ErrorStats::from_values(points, &g, &a),
        grid_from_analytic: ErrorStats::from_values(points, &ga, &a),
        triangle_violations,
    }
}
