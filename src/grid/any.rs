//! [`Grid`]: a baked grid of either layout, dense or narrow band, with the operations every
//! user needs whichever it is (spec, trilinear sampling, densifying, saving).

use std::path::Path;

use glam::Vec3;

use crate::error::Result;
use crate::grid::io::{self, GridFormat, GridMeta, ValueType};
use crate::grid::sparse::SparseGrid;
use crate::grid::{DenseGrid, GridSpec};
use crate::sdf::Sdf;

/// A grid of either layout: every sample stored ([`DenseGrid`]) or a narrow band of 8³ bricks
/// ([`SparseGrid`]). What [`crate::bake()`] returns and [`crate::load_grid`] reads.
#[derive(Clone, Debug)]
pub enum Grid {
    /// Every sample stored.
    Dense(DenseGrid),
    /// A narrow-band grid.
    Sparse(SparseGrid),
}

impl Grid {
    /// Where the samples are.
    #[must_use]
    pub fn spec(&self) -> &GridSpec {
        match self {
            Grid::Dense(g) => g.spec(),
            Grid::Sparse(g) => g.spec(),
        }
    }

    /// Whether this is a narrow-band grid.
    #[must_use]
    pub fn is_sparse(&self) -> bool {
        matches!(self, Grid::Sparse(_))
    }

    /// The trilinear interpolant at world point `p` (see [`DenseGrid::sample`] and
    /// [`SparseGrid::sample`] for what each layout returns outside its samples).
    #[must_use]
    pub fn sample(&self, p: Vec3) -> f32 {
        match self {
            Grid::Dense(g) => g.sample(p),
            Grid::Sparse(g) => g.sample(p),
        }
    }

    /// The grid as a dense one: a copy for a dense grid; for a narrow band, every sample's
    /// value (exact in the band, the stored sign and distance bound elsewhere).
    #[must_use]
    pub fn to_dense(&self) -> DenseGrid {
        match self {
            Grid::Dense(g) => g.clone(),
            Grid::Sparse(g) => g.to_dense(),
        }
    }

    /// The grid as an analytic field (trilinear inside, a lower bound outside).
    #[must_use]
    pub fn as_sdf(&self) -> &dyn Sdf {
        match self {
            Grid::Dense(g) => g,
            Grid::Sparse(g) => g,
        }
    }

    /// Writes the grid to `path`, the format chosen by the extension (`.sdfb`, `.npy` with its
    /// `.npy.json` sidecar, `.exr`), values as f32, atomically, with `meta` minimal (see
    /// [`Grid::save_with`] to record the source and bake parameters, or [`crate::Baked::save`],
    /// which does).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.save_with(
            path,
            &GridMeta::new(""),
            GridFormat::from_path(path)?,
            ValueType::F32,
        )
    }

    /// Writes the grid to `path` in `format`, values stored as `value_type`, atomically.
    pub fn save_with(
        &self,
        path: impl AsRef<Path>,
        meta: &GridMeta,
        format: GridFormat,
        value_type: ValueType,
    ) -> Result<()> {
        match self {
            Grid::Dense(g) => io::save(path, g, meta, format, value_type),
            Grid::Sparse(g) => io::save_sparse(path, g, meta, format, value_type),
        }
    }
}

impl From<DenseGrid> for Grid {
    fn from(g: DenseGrid) -> Self {
        Grid::Dense(g)
    }
}

impl From<SparseGrid> for Grid {
    fn from(g: SparseGrid) -> Self {
        Grid::Sparse(g)
    }
}
