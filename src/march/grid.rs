//! [`MarchGrid`]: what a grid must offer to be marched cell by cell (spec, per-cell corner
//! samples, world-space sampling through [`Sdf`]). [`DenseGrid`] implements it; a sparse
//! narrow-band grid plugs in the same way.

use glam::{UVec3, Vec3};

use crate::grid::{DenseGrid, GridSpec};
use crate::sdf::Sdf;

/// A grid of signed distance samples that the DDA marcher can walk.
///
/// As an [`Sdf`] the grid is its world-space sample (trilinear inside the sample box): sphere
/// tracers march that, and shading takes normals from it.
///
/// **Safe step on the trilinear interpolant.** Sphere tracers step by `f / L` with
/// `L = `[`Sdf::lipschitz`]. For samples of a true distance (1-Lipschitz, so neighbouring samples
/// differ by at most `h`), each partial derivative of the trilinear interpolant is a convex blend
/// of sample differences along that axis divided by `h`, so each is at most 1 and the gradient is
/// at most `sqrt 3`. The bound is tight: around a point-like feature at a sample, the samples
/// `|p|` give the interpolant gradient `(1, 1, 1)` there. So a grid's `lipschitz()` is `sqrt 3`
/// and a step of `f / sqrt 3` never crosses the interpolated surface; stepping by `f` (the
/// distance is "exact at the samples") can tunnel through thin features between samples. The
/// DDA's empty-space jumps use the same bound. Grids whose samples are not 1-Lipschitz (sign
/// errors, clamped bands) must report a larger constant.
pub trait MarchGrid: Sdf {
    /// Where the samples are.
    fn spec(&self) -> &GridSpec;

    /// The eight samples at the corners of cell `cell` (the cell spans samples `cell` to
    /// `cell + 1`), ordered `[i + 2 j + 4 k]` for corner offset `(i, j, k)`. `None` when the grid
    /// stores no values there (outside a narrow band, where no surface is) or the cell is out of
    /// range (`cell + 1 >= dims` on some axis).
    fn cell_corners(&self, cell: UVec3) -> Option<[f32; 8]>;

    /// The trilinear interpolant at index-space position `x` (sample `[i, j, k]` at `(i, j, k)`),
    /// `x` clamped to the sample box. Marchers that have clipped the ray to the box call this
    /// instead of the world-space [`Sdf::distance`] (no box test, no world-to-index transform
    /// per step). The default goes through `distance`.
    #[inline]
    fn sample_index(&self, x: Vec3) -> f32 {
        let s = self.spec();
        let x = x.clamp(Vec3::ZERO, (s.dims - UVec3::ONE).as_vec3());
        self.distance(s.origin + x * s.voxel_size)
    }

    /// The grid as a [`DenseGrid`], when it is one: the marchers then run a loop specialised for
    /// it (inlined sampling instead of a virtual call per step).
    #[inline]
    fn as_dense(&self) -> Option<&DenseGrid> {
        None
    }
}

pub use crate::grid::finite_corners;

impl MarchGrid for DenseGrid {
    fn spec(&self) -> &GridSpec {
        DenseGrid::spec(self)
    }

    #[inline]
    fn cell_corners(&self, cell: UVec3) -> Option<[f32; 8]> {
        if (cell + UVec3::ONE).cmpge(DenseGrid::spec(self).dims).any() {
            return None;
        }
        Some(self.corners(cell))
    }

    #[inline]
    fn sample_index(&self, x: Vec3) -> f32 {
        self.trilinear_index(x)
    }

    fn as_dense(&self) -> Option<&DenseGrid> {
        Some(self)
    }
}

impl MarchGrid for crate::grid::sparse::SparseGrid {
    fn spec(&self) -> &GridSpec {
        crate::grid::sparse::SparseGrid::spec(self)
    }

    /// Stored corners only: `None` outside the band, where DDA skips ahead by the bound.
    #[inline]
    fn cell_corners(&self, cell: UVec3) -> Option<[f32; 8]> {
        crate::grid::sparse::SparseGrid::cell_corners(self, cell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn corners_are_the_cell_samples_in_documented_order() {
        let spec = GridSpec::new(Vec3::ZERO, 1.0, UVec3::new(3, 4, 5)).unwrap();
        let vals: Vec<f32> = (0..spec.num_samples()).map(|n| n as f32).collect();
        let g = DenseGrid::new(spec, vals).unwrap();
        let c = g.cell_corners(UVec3::new(1, 2, 3)).unwrap();
        for (n, v) in c.iter().enumerate() {
            let (i, j, k) = (n as u32 & 1, (n as u32 >> 1) & 1, (n as u32 >> 2) & 1);
            assert_eq!(*v, g.value_at_index(1 + i, 2 + j, 3 + k));
        }
        assert!(g.cell_corners(UVec3::new(2, 0, 0)).is_none());
    }

    #[test]
    fn infinite_corners_become_the_lipschitz_limit_of_the_finite_ones() {
        let c = [
            0.5,
            f32::INFINITY,
            0.7,
            0.2,
            f32::NEG_INFINITY,
            0.4,
            0.6,
            0.3,
        ];
        let f = finite_corners(c, 0.1);
        // Corner 1 (offset 1,0,0) is next to 0 (0.5 + 0.1), 3 (0.2 + 0.1) and 5 (0.4 + 0.1):
        // the tightest is 0.3; corner 4 (0,0,1) gets the largest of v - h |gap|.
        assert!((f[1] - 0.3).abs() < 1e-6, "{f:?}");
        assert!((f[4] - (0.7 - 0.1 * 2f32.sqrt())).abs() < 1e-6, "{f:?}");
        assert_eq!(
            [f[0], f[2], f[3], f[5], f[6], f[7]],
            [0.5, 0.7, 0.2, 0.4, 0.6, 0.3]
        );
        let all = finite_corners([f32::INFINITY; 8], 0.1);
        assert!(all.iter().all(|&v| (v - 0.1 * 3f32.sqrt()).abs() < 1e-6));
        // A dense grid samples such a cell finitely, and as usual elsewhere.
        let spec = GridSpec::new(Vec3::ZERO, 0.1, UVec3::new(2, 2, 2)).unwrap();
        let g = DenseGrid::new(spec, c.to_vec()).unwrap();
        let v = g.sample_index(Vec3::new(0.0, 0.5, 0.0));
        assert!(v.is_finite());
        assert!((v - 0.6).abs() < 1e-6, "{v}");
    }

    #[test]
    fn index_sampling_equals_world_trilinear() {
        let spec = GridSpec::new(Vec3::new(-1.0, 0.5, 2.0), 0.3, UVec3::new(5, 6, 7)).unwrap();
        let vals: Vec<f32> = (0..spec.num_samples())
            .map(|n| ((n * 7919) % 101) as f32 * 0.01 - 0.5)
            .collect();
        let g = DenseGrid::new(spec, vals).unwrap();
        for n in 0..500 {
            let u = Vec3::new(
                (n % 13) as f32 / 12.0,
                (n % 7) as f32 / 6.0,
                (n % 11) as f32 / 10.0,
            ) * (spec.dims - UVec3::ONE).as_vec3();
            let world = spec.origin + u * spec.voxel_size;
            assert!(
                (g.sample_index(u) - g.trilinear(world)).abs() < 1e-5,
                "at {u}"
            );
        }
    }
}
