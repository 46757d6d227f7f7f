//! Narrow-band sparse grids: samples stored only in bricks near the surface, every other brick
//! reduced to its sign and a lower bound on distance.
//!
//! The sample lattice is the same as a [`DenseGrid`]'s ([`GridSpec`]). It is cut into bricks of
//! [`BRICK`]³ samples; brick `b` owns samples `b * BRICK .. (b + 1) * BRICK` on each axis and
//! the cells from them to the next sample, its *region* (in index space the box
//! `[b * BRICK, min((b + 1) * BRICK, n - 1)]`). A brick is **dense** when the surface comes
//! within the band of its region (or the sign may change there, for open meshes): it stores
//! all its samples, each closer to the surface than `band + CLAMP_MARGIN` voxels exactly as a
//! dense bake of the same spec would; a farther one holds its distance too or, where the bake
//! searched no farther (closed meshes), the *clamp* ([`band_clamp`]), a lower bound of it,
//! as a narrow-band level set clamps its values. Every other brick is
//! **empty**: it stores one signed number, a lower bound on the distance from its region's
//! centre to the surface (negative inside; exact near the band, where it matters for shading).
//!
//! # The band contract
//!
//! A band grid never reports a surface the dense grid of the same spec does not have:
//!
//! - **Band samples are exact**: a dense brick's samples within `band + CLAMP_MARGIN` voxels
//!   of the surface equal the dense grid's bit for bit (a farther one reads its distance or
//!   the clamp, never more), and every cell the surface crosses has all eight corners stored
//!   and exact (the band is at least [`MIN_BAND`] voxels, more than a cell diagonal).
//! - **Outside the band no sample reads below the band half-width.** Every sample of an empty
//!   brick is at least `band * h` from the surface (that is what made its brick empty), so
//!   its value is `max(floor, centre bound - |s - centre|)` with the sign of the brick, where
//!   `floor` ([`SparseGrid::floor`]) is the band half-width `band * h` shrunk by `2^-16`
//!   against rounding. (A plain `centre bound - |s - centre|` reaches 0 towards the corners of
//!   a brick, and marchers took that 0 for the surface.)
//! - **Between samples, outside the stored cells**, the value is the largest of the lower
//!   bounds the cell's corners give (a corner `s` with value `v_s`: `|v_s| - |p - s|`; an empty
//!   corner's brick with centre `c`: its bound minus `|p - c|`), with the empty brick's sign.
//!   Each term is a true lower bound by the 1-Lipschitz property, so sphere tracing stays safe.
//!   In a cell whose corners are all empty every corner reads at least `floor`, so the value
//!   is at least `floor - (sqrt 3 / 2) h` (`band - 0.87` voxels); in a cell with stored and
//!   empty corners at least `floor - sqrt 3 h` (`band - 1.74` voxels, positive since the band
//!   is at least 2). Either is far above a marcher's hit threshold, so no marcher (sphere,
//!   enhanced, DDA; primary or shadow ray) stops outside the stored cells.
//! - **Signs** of empty bricks equal the dense grid's signs of all their samples.
//! - Outside the sample box, like the dense grid: the distance to the box plus a lower bound
//!   of the distance from the box to the surface.
//!
//! - **Shading reads an estimate, never a bound.** Soft shadows and ambient occlusion measure
//!   how near a surface passes, so a lower bound there (the floor, where a dense grid reads
//!   the real distance) would darken everything. [`SparseGrid::sample_and_estimate`] gives
//!   them, outside the stored cells, the bricks' centre distances interpolated (exact within
//!   a few bricks of the band) and never below the bound, and in stored cells with a clamped
//!   corner that corner's estimate from the brick's samples nearest the surface (an upper
//!   bound, close to the distance: `SparseGrid::brick_estimates`); marchers still step and
//!   stop by the bound alone ([`Sdf::distance_and_estimate`]).
//!
//! Where all eight corners of `p`'s cell are stored and exact (everywhere within the band:
//! the corners are then within `band + 0.87` voxels of the surface) sampling is the dense
//! grid's trilinear interpolant, bit for bit; with a clamped corner it is below it. The value is 1-Lipschitz between
//! samples outside the band and `sqrt 3`-Lipschitz in it, like the dense grid.

use std::sync::OnceLock;

use glam::{UVec3, Vec3};
use rayon::prelude::*;

use super::{DenseGrid, GridSpec, trilinear_corners};
use crate::aabb::Aabb;
use crate::error::{Error, Result};
use crate::sdf::Sdf;

/// Samples per brick edge.
pub const BRICK: u32 = 8;
/// Samples per brick.
pub const BRICK_SAMPLES: usize = (BRICK * BRICK * BRICK) as usize;
/// Smallest band (in voxels) a sparse grid accepts: below it a cell the surface crosses could
/// touch an empty brick.
pub const MIN_BAND: f32 = 2.0;

/// Flag bit of an empty brick in the brick table.
pub const EMPTY_FLAG: u32 = 1 << 31;
const EMPTY: u32 = EMPTY_FLAG;

/// What [`SparseGrid::locate`] found at a point.
enum Located {
    /// The field's value there, outside the box.
    Outside(f32),
    /// Index-space position `x` in cell `base`, whose corners are all stored: the value is
    /// their trilinear interpolant.
    Stored {
        value: f32,
        corners: [f32; 8],
        x: Vec3,
        base: UVec3,
    },
    /// Index-space position `x` in cell `base`, which has an empty corner.
    Bound { x: Vec3, base: UVec3 },
}

/// A narrow-band grid (see the module docs).
#[derive(Clone, Debug)]
pub struct SparseGrid {
    spec: GridSpec,
    band: f32,
    bdims: UVec3,
    /// Per brick (x fastest): index of its samples in `values` (dense), or `EMPTY | index` into
    /// `empty`.
    table: Vec<u32>,
    /// Samples of the dense bricks, `BRICK_SAMPLES` each, x fastest within the brick. Slots of
    /// samples past the grid's end (in the last brick of an axis) hold copies and are never read.
    values: Vec<f32>,
    /// Signed lower bound of the distance at each empty brick's region centre.
    empty: Vec<f32>,
    outside_floor: f32,
    /// The least magnitude of any empty-brick sample (see [`SparseGrid::floor`]).
    floor: f32,
    /// What a stored sample beyond the band reads where the bake searched no farther.
    clamp: f32,
    /// The clamp rounded to f16, as a grid written with `--f16` holds it.
    clamp_f16: f32,
    /// Per stored brick, made on first use by shading: its samples nearest the surface
    /// (`|v| < h`), as index-space positions and distances ([`SparseGrid::brick_sources`]).
    sources: Vec<OnceLock<Box<[Source]>>>,
    /// Per stored brick, made on first use by shading: each sample's estimate, its value
    /// where that is not the floor ([`SparseGrid::brick_estimates`]).
    estimates: Vec<OnceLock<Box<[f32]>>>,
}

/// A sample near the surface, for shading estimates: index-space position and distance.
type Source = (Vec3, f32);

/// What a sparse grid is made of, for [`SparseGrid::from_parts`] and the file format.
#[derive(Clone, Debug)]
pub struct SparseParts {
    /// Where the samples are.
    pub spec: GridSpec,
    /// Band half-width in voxels the grid was built with.
    pub band: f32,
    /// Brick table, x fastest: a dense brick's slot in `values`, or `2^31 + slot` in `empty`.
    pub table: Vec<u32>,
    /// Dense brick samples.
    pub values: Vec<f32>,
    /// Signed lower bounds of the distance at the empty bricks' region centres.
    pub empty: Vec<f32>,
}

/// The band half-width `band * h` in world units, shrunk by `2^-16` against rounding: the
/// least distance an empty brick's samples can have, so the least magnitude they read.
#[must_use]
pub fn band_floor(band: f32, voxel_size: f32) -> f32 {
    band * voxel_size * crate::query::bvh::BOUND_SLACK
}

/// Voxels beyond the band half-width within which a band bake of a closed mesh still gives
/// stored samples their exact distance. Soft shadows step by the lower bound and measure by
/// the estimate, so where the bound is the clamp they take shorter steps than on the dense
/// grid and sample its penumbra elsewhere; at 0 that moved 2 of `chair_model.obj`'s 332 hits
/// at 256³ more than 0.05 (0.6%, over the 0.5%), at 1 none. The distance pass at
/// 512³ (armadillo) costs 8% more than at 0, 33% less than with no clamp.
pub const CLAMP_MARGIN: f32 = 1.0;

/// What a closed mesh's band bake stores at a sample of a stored brick whose distance is at
/// least this (`band + CLAMP_MARGIN` voxels, shrunk like [`band_floor`]): this value itself,
/// a lower bound of its distance. Such samples are not band samples (they lie beyond the
/// floor); [`SparseGrid::sample_and_estimate`] gives shading an estimate there instead.
#[must_use]
pub fn band_clamp(band: f32, voxel_size: f32) -> f32 {
    band_floor(band + CLAMP_MARGIN, voxel_size)
}

/// Bricks per axis for `dims` samples.
#[must_use]
pub fn brick_dims(dims: UVec3) -> UVec3 {
    (dims + UVec3::splat(BRICK - 1)) / BRICK
}

/// Region of brick `b` in index space: `[b * BRICK, min((b + 1) * BRICK, n - 1)]` per axis.
#[must_use]
pub fn brick_region(dims: UVec3, b: UVec3) -> (UVec3, UVec3) {
    let lo = b * BRICK;
    let hi = ((b + UVec3::ONE) * BRICK).min(dims - UVec3::ONE);
    (lo, hi)
}

/// Whether `table` references each of `ndense` dense and `nempty` empty stored bricks exactly
/// once: every entry in range and none twice (a bitset filled in parallel), and as many
/// entries as stored bricks, so that none is left out. Armadillo's band at 1024³ checked its
/// 1.35 M entries on one thread in 6 to 8 ms.
fn table_is_a_bijection(table: &[u32], ndense: usize, nempty: usize) -> bool {
    use std::sync::atomic::{AtomicU64, Ordering};
    if table.len() != ndense + nempty {
        return false;
    }
    let seen: Vec<AtomicU64> = (0..table.len().div_ceil(64))
        .map(|_| AtomicU64::new(0))
        .collect();
    table.par_iter().all(|&e| {
        let bit = if e & EMPTY != 0 {
            let s = (e & !EMPTY) as usize;
            if s >= nempty {
                return false;
            }
            ndense + s
        } else {
            let s = e as usize;
            if s >= ndense {
                return false;
            }
            s
        };
        let m = 1u64 << (bit % 64);
        seen[bit / 64].fetch_or(m, Ordering::Relaxed) & m == 0
    })
}

/// The first fault of a brick table that is not a bijection onto the stored bricks, as
/// the error [`SparseGrid::from_parts`] returns: a slot out of range or used twice, or a
/// stored brick left out.
fn table_fault(table: &[u32], ndense: usize, nempty: usize) -> Result<()> {
    let (mut seen_dense, mut seen_empty) = (vec![false; ndense], vec![false; nempty]);
    for (b, &e) in table.iter().enumerate() {
        let (slot, seen, what) = if e & EMPTY != 0 {
            ((e & !EMPTY) as usize, &mut seen_empty, "empty")
        } else {
            (e as usize, &mut seen_dense, "dense")
        };
        match seen.get_mut(slot) {
            Some(s) if !*s => *s = true,
            Some(_) => {
                return Err(Error::InvalidArgument(format!(
                    "brick {b} reuses {what} slot {slot}"
                )));
            }
            None => {
                return Err(Error::InvalidArgument(format!(
                    "brick {b} points at {what} slot {slot}, past the {} stored",
                    seen.len()
                )));
            }
        }
    }
    if seen_dense.iter().chain(&seen_empty).any(|s| !s) {
        return Err(Error::InvalidArgument(
            "some stored bricks are not referenced by the table".into(),
        ));
    }
    Ok(())
}

impl SparseGrid {
    /// A grid from its parts, validated: table size, indices in range, value counts, finite
    /// numbers, band at least [`MIN_BAND`].
    pub fn from_parts(parts: SparseParts) -> Result<Self> {
        Self::assemble(parts, true)
    }

    /// [`SparseGrid::from_parts`] for brick values the caller has already found free of NaN
    /// (a bake, which reads every value as it counts its inside samples): armadillo's band at
    /// 1024³ spent 12 ms scanning its 132 MB of values a second time. Every other check is
    /// made.
    pub(crate) fn from_parts_nan_checked(parts: SparseParts) -> Result<Self> {
        Self::assemble(parts, false)
    }

    fn assemble(parts: SparseParts, scan_values: bool) -> Result<Self> {
        let SparseParts {
            spec,
            band,
            table,
            values,
            empty,
        } = parts;
        if !(band.is_finite() && band >= MIN_BAND) {
            return Err(Error::InvalidArgument(format!(
                "narrow band of {band} voxels: it must be at least {MIN_BAND}"
            )));
        }
        let bdims = brick_dims(spec.dims);
        let nb = bdims.x as usize * bdims.y as usize * bdims.z as usize;
        if table.len() != nb {
            return Err(Error::InvalidArgument(format!(
                "brick table has {} entries, {}x{}x{} bricks need {nb}",
                table.len(),
                bdims.x,
                bdims.y,
                bdims.z
            )));
        }
        if values.len() % BRICK_SAMPLES != 0 {
            return Err(Error::InvalidArgument(format!(
                "{} brick values is not a whole number of {BRICK_SAMPLES}-sample bricks",
                values.len()
            )));
        }
        let ndense = values.len() / BRICK_SAMPLES;
        if !table_is_a_bijection(&table, ndense, empty.len()) {
            table_fault(&table, ndense, empty.len())?;
        }
        // Chunks in parallel, the position only for the message.
        let nan = |v: &[f32]| v.par_chunks(1 << 16).any(|c| c.iter().any(|v| v.is_nan()));
        debug_assert!(scan_values || !nan(&values));
        if ((scan_values && nan(&values)) || nan(&empty))
            && let Some(i) = values.iter().chain(&empty).position(|v| v.is_nan())
        {
            return Err(Error::InvalidArgument(format!(
                "value {i} of the sparse grid is NaN"
            )));
        }
        let mut g = SparseGrid {
            spec,
            band,
            bdims,
            table,
            values,
            empty,
            outside_floor: 0.0,
            floor: band_floor(band, spec.voxel_size),
            clamp: band_clamp(band, spec.voxel_size),
            clamp_f16: half::f16::from_f32(band_clamp(band, spec.voxel_size)).to_f32(),
            sources: Vec::new(),
            estimates: Vec::new(),
        };
        let stored = g.values.len() / BRICK_SAMPLES;
        g.sources = (0..stored).map(|_| OnceLock::new()).collect();
        g.estimates = (0..stored).map(|_| OnceLock::new()).collect();
        // As for the dense grid (an empty brick's bound already covers its whole region, so the
        // half-cell allowance is only conservative there).
        // Face rows a brick at a time (sample by sample they took 40 to 50 ms of armadillo's
        // band at 1024³, on both cores).
        g.outside_floor = super::boundary_floor(
            &g.spec,
            |i, j, k| g.value_at_index(i, j, k),
            |j, k| g.row_min(j, k),
        );
        Ok(g)
    }

    /// The least [`SparseGrid::value_at_index`] along the row `(.., j, k)`, each brick of the
    /// row looked up once.
    fn row_min(&self, j: u32, k: u32) -> f32 {
        let nx = self.spec.dims.x;
        let mut m = f32::INFINITY;
        for bx in 0..self.bdims.x {
            let bc = UVec3::new(bx, j / BRICK, k / BRICK);
            let e = self.table[self.brick_index(bc)];
            let (i0, i1) = (bx * BRICK, ((bx + 1) * BRICK).min(nx));
            if e & EMPTY == 0 {
                let base = e as usize * BRICK_SAMPLES
                    + (BRICK * ((j % BRICK) + BRICK * (k % BRICK))) as usize;
                for &v in &self.values[base..base + (i1 - i0) as usize] {
                    m = m.min(v);
                }
            } else {
                // As `empty_bound` computes it, sample by sample.
                let v = self.empty[(e & !EMPTY) as usize];
                let c = self.region_center(bc);
                for i in i0..i1 {
                    let dist = (self.spec.position(i, j, k) - c).length();
                    m = m.min((v.abs() - dist).max(self.floor).copysign(v));
                }
            }
        }
        m
    }

    /// A copy of the parts (see [`SparseGrid::brick_table`], [`SparseGrid::brick_values`] and
    /// [`SparseGrid::empty_bounds`] to read them without one).
    #[must_use]
    pub fn parts(&self) -> SparseParts {
        SparseParts {
            spec: self.spec,
            band: self.band,
            table: self.table.clone(),
            values: self.values.clone(),
            empty: self.empty.clone(),
        }
    }

    /// The brick table, x fastest ([`SparseParts::table`]).
    #[must_use]
    pub fn brick_table(&self) -> &[u32] {
        &self.table
    }

    /// The dense bricks' samples ([`SparseParts::values`]).
    #[must_use]
    pub fn brick_values(&self) -> &[f32] {
        &self.values
    }

    /// The empty bricks' signed centre bounds ([`SparseParts::empty`]).
    #[must_use]
    pub fn empty_bounds(&self) -> &[f32] {
        &self.empty
    }

    /// Where the samples are.
    #[must_use]
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// Band half-width in voxels.
    #[must_use]
    pub fn band(&self) -> f32 {
        self.band
    }

    /// The band half-width in world units (shrunk by `2^-16` against rounding): no sample
    /// outside the stored bricks reads below it (the band contract, see the module docs).
    #[must_use]
    pub fn floor(&self) -> f32 {
        self.floor
    }

    /// Whether brick `bc` (brick coordinates) stores its samples.
    #[must_use]
    pub fn brick_is_dense(&self, bc: UVec3) -> bool {
        self.table[self.brick_index(bc)] & EMPTY == 0
    }

    /// Bricks per axis.
    #[must_use]
    pub fn brick_dims(&self) -> UVec3 {
        self.bdims
    }

    /// Number of dense (stored) bricks.
    #[must_use]
    pub fn dense_bricks(&self) -> usize {
        self.values.len() / BRICK_SAMPLES
    }

    /// Number of empty bricks.
    #[must_use]
    pub fn empty_bricks(&self) -> usize {
        self.empty.len()
    }

    /// Samples of the grid that lie in dense bricks (excluding padding slots past the end).
    #[must_use]
    pub fn band_cells(&self) -> u64 {
        let mut n = 0u64;
        for (b, &e) in self.table.iter().enumerate() {
            if e & EMPTY == 0 {
                let c = self.brick_coords(b);
                let lo = c * BRICK;
                let hi = ((c + UVec3::ONE) * BRICK).min(self.spec.dims);
                let s = hi - lo;
                n += s.x as u64 * s.y as u64 * s.z as u64;
            }
        }
        n
    }

    /// Bytes of the in-memory representation (values, bounds, table).
    #[must_use]
    pub fn bytes(&self) -> u64 {
        4 * (self.values.len() + self.empty.len() + self.table.len()) as u64
    }

    fn brick_coords(&self, b: usize) -> UVec3 {
        let (bx, by) = (self.bdims.x as usize, self.bdims.y as usize);
        UVec3::new(
            (b % bx) as u32,
            ((b / bx) % by) as u32,
            (b / (bx * by)) as u32,
        )
    }

    #[inline]
    fn brick_index(&self, c: UVec3) -> usize {
        c.x as usize + self.bdims.x as usize * (c.y as usize + self.bdims.y as usize * c.z as usize)
    }

    /// The stored value of sample `[i, j, k]` if its brick is dense.
    #[must_use]
    #[inline]
    pub fn stored(&self, i: u32, j: u32, k: u32) -> Option<f32> {
        let e = self.table[self.brick_index(UVec3::new(i / BRICK, j / BRICK, k / BRICK))];
        if e & EMPTY != 0 {
            return None;
        }
        let l = (i % BRICK) + BRICK * ((j % BRICK) + BRICK * (k % BRICK));
        Some(self.values[e as usize * BRICK_SAMPLES + l as usize])
    }

    /// Signed lower bound of the distance at sample `[i, j, k]` if its brick is empty: the
    /// brick's centre bound less the sample's distance from the centre, never below the band
    /// half-width ([`SparseGrid::floor`]), since the sample is at least that far from the
    /// surface.
    #[must_use]
    #[inline]
    pub fn empty_bound(&self, i: u32, j: u32, k: u32) -> Option<f32> {
        let bc = UVec3::new(i / BRICK, j / BRICK, k / BRICK);
        let e = self.table[self.brick_index(bc)];
        (e & EMPTY != 0).then(|| {
            let v = self.empty[(e & !EMPTY) as usize];
            let d = (self.spec.position(i, j, k) - self.region_center(bc)).length();
            (v.abs() - d).max(self.floor).copysign(v)
        })
    }

    /// What a stored sample reads where the bake did not search as far as its distance (see
    /// [`band_clamp`]): a lower bound, not a band sample.
    #[must_use]
    pub fn clamp(&self) -> f32 {
        self.clamp
    }

    /// Whether stored value `v` is the clamp (a lower bound of the sample's distance, not the
    /// distance), in f32 or, for a grid stored as f16, rounded to f16.
    #[must_use]
    #[inline]
    pub fn is_clamped(&self, v: f32) -> bool {
        v.abs() == self.clamp || v.abs() == self.clamp_f16
    }

    /// World-space centre of brick `bc`'s region.
    #[must_use]
    #[inline]
    pub fn region_center(&self, bc: UVec3) -> Vec3 {
        let (lo, hi) = brick_region(self.spec.dims, bc);
        self.spec.origin + (lo + hi).as_vec3() * (0.5 * self.spec.voxel_size)
    }

    /// Value of sample `[i, j, k]`: exact in a dense brick, a signed lower bound in an empty one.
    /// Panics if out of range.
    #[must_use]
    pub fn value_at_index(&self, i: u32, j: u32, k: u32) -> f32 {
        self.stored(i, j, k)
            .or_else(|| self.empty_bound(i, j, k))
            .expect("a brick is either dense or empty")
    }

    /// The eight corner values of cell `cell` if all are stored (the cell is in the band).
    #[must_use]
    #[inline]
    pub fn cell_corners(&self, cell: UVec3) -> Option<[f32; 8]> {
        if (cell + UVec3::ONE).cmpge(self.spec.dims).any() {
            return None;
        }
        let local = cell % BRICK;
        if local.cmplt(UVec3::splat(BRICK - 1)).all() {
            // All eight corners in one brick (7/8 of the cells in every direction).
            let e = self.table[self.brick_index(cell / BRICK)];
            if e & EMPTY != 0 {
                return None;
            }
            let base = e as usize * BRICK_SAMPLES;
            let l0 = (local.x + BRICK * (local.y + BRICK * local.z)) as usize;
            let (sy, sz) = (BRICK as usize, (BRICK * BRICK) as usize);
            let v = &self.values[base + l0..base + l0 + sz + sy + 2];
            return Some([
                v[0],
                v[1],
                v[sy],
                v[sy + 1],
                v[sz],
                v[sz + 1],
                v[sz + sy],
                v[sz + sy + 1],
            ]);
        }
        let mut c = [0.0f32; 8];
        for (n, v) in c.iter_mut().enumerate() {
            let o = UVec3::new(n as u32 & 1, (n as u32 >> 1) & 1, (n as u32 >> 2) & 1);
            let s = cell + o;
            *v = self.stored(s.x, s.y, s.z)?;
        }
        Some(c)
    }

    /// World-space sample (see the module docs for what it returns where).
    #[must_use]
    pub fn sample(&self, p: Vec3) -> f32 {
        match self.locate(p) {
            Located::Outside(v) | Located::Stored { value: v, .. } => v,
            Located::Bound { base, .. } => self.bound_at(p, base),
        }
    }

    /// Where `p` falls: outside the box, its value; in a stored cell, its value, the cell's
    /// corners and where it is; else its index-space position and cell, whose value is a bound
    /// ([`SparseGrid::bound_at`]).
    #[inline]
    fn locate(&self, p: Vec3) -> Located {
        let b = self.spec.sample_bounds();
        if !b.contains(p) {
            return Located::Outside(b.distance(p) + self.outside_floor);
        }
        let d = self.spec.dims;
        let x = self
            .spec
            .to_index_space(p)
            .clamp(Vec3::ZERO, (d - UVec3::ONE).as_vec3());
        let base = x.floor().as_uvec3().min(d - UVec3::splat(2));
        match self.cell_corners(base) {
            Some(corners) => Located::Stored {
                value: trilinear_corners(&corners, x - base.as_vec3()),
                corners,
                x,
                base,
            },
            None => Located::Bound { x, base },
        }
    }

    /// [`SparseGrid::sample`] and the best estimate of the signed distance at `p`, for shading
    /// (soft shadows, ambient occlusion). In the band both are the trilinear interpolant; in
    /// a stored cell with a clamped corner the estimate interpolates the corners' estimates
    /// (`SparseGrid::brick_estimates`; the brick centres' where a corner has none).
    /// Elsewhere the sample is a lower bound that says nothing of how far the surface is,
    /// while a dense grid would read the distance itself; the estimate interpolates the
    /// bricks' centre distances instead (exact for the empty bricks near the band, the centre
    /// sample for stored ones; a lower bound farther out), never below the lower bound. It may
    /// overestimate (interpolated distances are not distances), so nothing steps by it.
    #[must_use]
    pub fn sample_and_estimate(&self, p: Vec3) -> (f32, f32) {
        let (x, base) = match self.locate(p) {
            Located::Outside(v) => return (v, v),
            Located::Stored {
                value: v,
                corners,
                x,
                base,
            } => {
                let e = self.cell_estimate(base, &corners, x - base.as_vec3(), |s| {
                    let c = self.centre_lattice(s.as_vec3());
                    c.abs().max(self.floor)
                });
                return (v, e.map_or(v, |e| e.abs().max(v.abs()).copysign(v)));
            }
            Located::Bound { x, base } => (x, base),
        };
        let lower = self.bound_at(p, base);
        // The interpolated centres, measured on the lower bound's side of the surface (they can
        // cross it near the band), never below the bound.
        let c = self.centre_lattice(x);
        let coarse = if lower.is_sign_negative() { -c } else { c };
        (lower, coarse.max(lower.abs()).copysign(lower))
    }

    /// The estimate at index-space offset `t` in stored cell `base`, whose corners read `k`,
    /// where a corner reads the clamp (a bound, not its distance): the corners' estimates
    /// ([`SparseGrid::brick_estimates`]; `fallback`'s magnitude at a corner without one)
    /// interpolated, or `None` where every corner is exact (the value is the estimate).
    fn cell_estimate(
        &self,
        base: UVec3,
        k: &[f32; 8],
        t: Vec3,
        fallback: impl Fn(UVec3) -> f32,
    ) -> Option<f32> {
        if !k.iter().any(|&c| self.is_clamped(c)) {
            return None;
        }
        let mut e = [0f32; 8];
        for (n, (e, &v)) in e.iter_mut().zip(k).enumerate() {
            if !self.is_clamped(v) {
                *e = v;
                continue;
            }
            let n = n as u32;
            let s = base + UVec3::new(n & 1, (n >> 1) & 1, (n >> 2) & 1);
            let bc = s / BRICK;
            let slot = self.table[self.brick_index(bc)] as usize;
            let l = s % BRICK;
            let est = self.brick_estimates(slot, bc)[(l.x + BRICK * (l.y + BRICK * l.z)) as usize];
            *e = if est.is_nan() {
                fallback(s).copysign(v)
            } else {
                est
            };
        }
        Some(trilinear_corners(&e, t))
    }

    /// The samples of stored brick `bc` (in `slot`) nearest the surface, `|v| < h`: their
    /// index-space positions and distances.
    fn brick_sources(&self, slot: usize, bc: UVec3) -> &[Source] {
        self.sources[slot].get_or_init(|| {
            let h = self.spec.voxel_size;
            let lo = bc * BRICK;
            let vals = &self.values[slot * BRICK_SAMPLES..(slot + 1) * BRICK_SAMPLES];
            let mut out = Vec::new();
            for (l, &v) in vals.iter().enumerate() {
                let l = l as u32;
                let s = lo + UVec3::new(l % BRICK, (l / BRICK) % BRICK, l / (BRICK * BRICK));
                if s.cmplt(self.spec.dims).all() && v.abs() < h {
                    out.push((s.as_vec3(), v.abs()));
                }
            }
            out.into_boxed_slice()
        })
    }

    /// Estimates of stored brick `bc` (in `slot`), sample by sample: the value itself where
    /// it is not the floor; at a floored sample (a bound: the bake searched no farther) the
    /// least `|v_s| + |s' - s|` over the samples `s` nearest the surface (`|v| < h`) in the
    /// stored bricks within two of this one, an upper bound of the distance that is close to it
    /// (a sample near the foot of the perpendicular makes it nearly exact), with the sample's
    /// sign; NaN where no such sample is near. Made once per brick, on first use: only
    /// shading reads it.
    fn brick_estimates(&self, slot: usize, bc: UVec3) -> &[f32] {
        self.estimates[slot].get_or_init(|| {
            let h = self.spec.voxel_size;
            let vals = &self.values[slot * BRICK_SAMPLES..(slot + 1) * BRICK_SAMPLES];
            let mut out = vals.to_vec();
            if !vals.iter().any(|&v| self.is_clamped(v)) {
                return out.into_boxed_slice();
            }
            // The sources of the stored bricks within two of this one (every sample of a stored
            // brick is within the band plus the region's diagonal, under 17 voxels, of the
            // surface), nearest bricks first, with their boxes.
            // (ring, box lo, box hi, sources)
            let mut near: Vec<(i32, Vec3, Vec3, &[Source])> = Vec::new();
            let b = bc.as_ivec3();
            const R: i32 = 2;
            for dz in -R..=R {
                for dy in -R..=R {
                    for dx in -R..=R {
                        let n = b + glam::IVec3::new(dx, dy, dz);
                        if n.cmplt(glam::IVec3::ZERO).any() || n.cmpge(self.bdims.as_ivec3()).any()
                        {
                            continue;
                        }
                        let n = n.as_uvec3();
                        let e = self.table[self.brick_index(n)];
                        if e & EMPTY != 0 {
                            continue;
                        }
                        let src = self.brick_sources(e as usize, n);
                        if src.is_empty() {
                            continue;
                        }
                        let lo = (n * BRICK).as_vec3();
                        let ring = dx * dx + dy * dy + dz * dz;
                        near.push((ring, lo, lo + Vec3::splat((BRICK - 1) as f32), src));
                    }
                }
            }
            near.sort_by_key(|e| e.0);
            let lo = bc * BRICK;
            for (l, o) in out.iter_mut().enumerate() {
                if !self.is_clamped(*o) {
                    continue;
                }
                let l = l as u32;
                let s = (lo + UVec3::new(l % BRICK, (l / BRICK) % BRICK, l / (BRICK * BRICK)))
                    .as_vec3();
                // In voxels: the least |v_s| / h + |s' - s| over the sources.
                let mut best = f32::INFINITY;
                for &(_, blo, bhi, src) in &near {
                    let gap = (blo - s).max(s - bhi).max(Vec3::ZERO).length();
                    if gap >= best {
                        continue;
                    }
                    for &(q, d) in src {
                        best = best.min(d / h + (s - q).length());
                    }
                }
                *o = if best.is_finite() {
                    (best * h).max(self.floor).copysign(*o)
                } else {
                    f32::NAN
                };
            }
            out.into_boxed_slice()
        })
    }

    /// Signed distance at brick centre `bc`: the stored centre bound of an empty brick (exact
    /// near the band), the interpolated samples of a stored one. (Signed, so that interpolating
    /// between centres on both sides of the surface does not fold it into a V.)
    fn centre_distance(&self, bc: UVec3) -> f32 {
        let e = self.table[self.brick_index(bc)];
        if e & EMPTY != 0 {
            return self.empty[(e & !EMPTY) as usize];
        }
        let (lo, hi) = brick_region(self.spec.dims, bc);
        let c = (lo + hi).as_vec3() * 0.5;
        let base = c.floor().as_uvec3().min(self.spec.dims - UVec3::splat(2));
        let t = c - base.as_vec3();
        let Some(k) = self.cell_corners(base) else {
            return 0.0;
        };
        // A clamped corner without an estimate counts as the floor (a bound).
        self.cell_estimate(base, &k, t, |_| self.floor)
            .unwrap_or_else(|| trilinear_corners(&k, t))
    }

    /// The signed brick-centre distances interpolated trilinearly at index-space point `x` (centres
    /// are 8 samples apart, less for a last, shorter brick; extrapolated past the outer
    /// centres).
    fn centre_lattice(&self, x: Vec3) -> f32 {
        let bd = brick_dims(self.spec.dims);
        let n = self.spec.dims;
        let mut b0 = [0u32; 3];
        let mut b1 = [0u32; 3];
        let mut t = [0f32; 3];
        for a in 0..3 {
            let centre = |b: u32| {
                let lo = (b * BRICK) as f32;
                let hi = ((b + 1) * BRICK).min(n[a] - 1) as f32;
                0.5 * (lo + hi)
            };
            // The two bricks whose centres bracket x (the first or last two past the ends,
            // extrapolating: a distance is close to linear half a brick out).
            if bd[a] < 2 {
                (b0[a], b1[a], t[a]) = (0, 0, 0.0);
                continue;
            }
            let mut lo = ((x[a] - 0.5 * BRICK as f32) / BRICK as f32)
                .floor()
                .clamp(0.0, (bd[a] - 2) as f32) as u32;
            if lo > 0 && centre(lo) > x[a] {
                lo -= 1;
            } else if lo + 2 < bd[a] && centre(lo + 1) < x[a] {
                lo += 1;
            }
            let (c0, c1) = (centre(lo), centre(lo + 1));
            (b0[a], b1[a]) = (lo, lo + 1);
            t[a] = ((x[a] - c0) / (c1 - c0)).clamp(-1.0, 2.0);
        }
        let mut k = [0f32; 8];
        for (m, v) in k.iter_mut().enumerate() {
            let pick = |a: usize| if (m >> a) & 1 == 1 { b1[a] } else { b0[a] };
            *v = self.centre_distance(UVec3::new(pick(0), pick(1), pick(2)));
        }
        trilinear_corners(&k, Vec3::from(t))
    }

    /// The lower-bound value at `p` in cell `base`, which has at least one empty corner: the
    /// largest of the corners' bounds (each corner's value less its distance from `p`, and
    /// each empty corner's centre bound less the centre's distance), with the empty corners'
    /// sign (no surface crosses a cell with an empty corner, so all corners agree).
    fn bound_at(&self, p: Vec3, base: UVec3) -> f32 {
        let mut best = 0.0f32;
        let mut sign = 1.0f32;
        for n in 0..8u32 {
            let s = base + UVec3::new(n & 1, (n >> 1) & 1, (n >> 2) & 1);
            let to_s = (p - self.spec.position(s.x, s.y, s.z)).length();
            if let Some(v) = self.stored(s.x, s.y, s.z) {
                best = best.max(v.abs() - to_s);
            } else {
                let bc = UVec3::new(s.x / BRICK, s.y / BRICK, s.z / BRICK);
                let e = self.empty[(self.table[self.brick_index(bc)] & !EMPTY) as usize];
                let c = self.region_center(bc);
                sign = if e.is_sign_negative() { -1.0 } else { 1.0 };
                let at_s =
                    (e.abs() - (self.spec.position(s.x, s.y, s.z) - c).length()).max(self.floor);
                best = best.max(at_s - to_s).max(e.abs() - (p - c).length());
            }
        }
        sign * best
    }

    /// A dense grid with the same samples: exact values in the band, the empty bricks' signed
    /// lower bounds elsewhere.
    #[must_use]
    pub fn to_dense(&self) -> DenseGrid {
        let d = self.spec.dims;
        let mut v = Vec::with_capacity(self.spec.num_samples() as usize);
        for k in 0..d.z {
            for j in 0..d.y {
                for i in 0..d.x {
                    v.push(self.value_at_index(i, j, k));
                }
            }
        }
        DenseGrid::new(self.spec, v).expect("sized from the spec")
    }

    /// A sparse grid of a dense one. A brick is stored when its region holds a sample closer
    /// to the surface than the band half-width ([`band_floor`]) or samples of both signs (a
    /// sign change without a near sample: an open mesh's winding number crossing 1/2; the
    /// bricks holding the rest of its region's samples are stored too, so that every cell
    /// with a sign change has stored corners). Every other brick keeps its sign and the centre
    /// bound `max over its samples s of |v_s| - |s - centre|` (each sample is a distance or a
    /// lower bound of one, so each term bounds the distance at the centre).
    ///
    /// The criterion reads the samples only, so a band grid densified by
    /// [`SparseGrid::to_dense`] comes back with every band sample (every value below the
    /// floor) stored bit for bit: its empty bricks' samples read at least the floor and stay
    /// empty. Bricks a bake stored although all their samples lie beyond the floor (the
    /// surface passes near the region between samples) come back empty, which the contract
    /// allows (no cell the surface crosses has a corner there).
    pub fn from_dense(grid: &DenseGrid, band: f32) -> Result<SparseGrid> {
        if !(band.is_finite() && band >= MIN_BAND) {
            return Err(Error::InvalidArgument(format!(
                "narrow band of {band} voxels: it must be at least {MIN_BAND}"
            )));
        }
        let spec = *grid.spec();
        let h = spec.voxel_size;
        let floor = band_floor(band, h);
        let bdims = brick_dims(spec.dims);
        let nb = (bdims.x * bdims.y * bdims.z) as usize;
        let bidx = |c: UVec3| {
            c.x as usize + bdims.x as usize * (c.y as usize + bdims.y as usize * c.z as usize)
        };
        // Per brick: stored?, and for empty ones the signed centre bound.
        let mut dense = vec![false; nb];
        let mut bound = vec![0.0f32; nb];
        for bz in 0..bdims.z {
            for by in 0..bdims.y {
                for bx in 0..bdims.x {
                    let b = UVec3::new(bx, by, bz);
                    let (lo, hi) = brick_region(spec.dims, b);
                    let centre = spec.origin + (lo + hi).as_vec3() * (0.5 * h);
                    let mut near = false;
                    let (mut neg, mut pos) = (false, false);
                    let mut centre_bound = 0.0f32;
                    for k in lo.z..=hi.z {
                        for j in lo.y..=hi.y {
                            for i in lo.x..=hi.x {
                                let v = grid.value_at_index(i, j, k);
                                near |= v.abs() < floor;
                                if v.is_sign_negative() {
                                    neg = true;
                                } else {
                                    pos = true;
                                }
                                let d = (spec.position(i, j, k) - centre).length();
                                centre_bound = centre_bound.max(v.abs() - d);
                            }
                        }
                    }
                    if near {
                        dense[bidx(b)] = true;
                    } else if neg && pos {
                        for n in 0..8u32 {
                            let o = b + UVec3::new(n & 1, (n >> 1) & 1, (n >> 2) & 1);
                            if o.cmplt(bdims).all() {
                                dense[bidx(o)] = true;
                            }
                        }
                    } else {
                        // Shrunk by 2^-16 against f32 rounding (as the bake does).
                        let c = centre_bound * crate::query::bvh::BOUND_SLACK;
                        bound[bidx(b)] = if neg { -c } else { c };
                    }
                }
            }
        }
        let mut table = Vec::with_capacity(nb);
        let mut values = Vec::new();
        let mut empty = Vec::new();
        for (n, &is_dense) in dense.iter().enumerate() {
            let b = UVec3::new(
                n as u32 % bdims.x,
                (n as u32 / bdims.x) % bdims.y,
                n as u32 / (bdims.x * bdims.y),
            );
            if is_dense {
                table.push((values.len() / BRICK_SAMPLES) as u32);
                for l in 0..BRICK_SAMPLES as u32 {
                    // Slots past the grid's end copy the last sample, as the bake does.
                    let s = (b * BRICK
                        + UVec3::new(l % BRICK, (l / BRICK) % BRICK, l / (BRICK * BRICK)))
                    .min(spec.dims - UVec3::ONE);
                    values.push(grid.value_at_index(s.x, s.y, s.z));
                }
            } else {
                table.push(EMPTY | empty.len() as u32);
                empty.push(bound[n]);
            }
        }
        SparseGrid::from_parts(SparseParts {
            spec,
            band,
            table,
            values,
            empty,
        })
    }
}

impl Sdf for SparseGrid {
    fn distance(&self, p: Vec3) -> f32 {
        self.sample(p)
    }

    fn distance_and_estimate(&self, p: Vec3) -> (f32, f32) {
        self.sample_and_estimate(p)
    }

    fn bounds(&self) -> Option<Aabb> {
        Some(self.spec.sample_bounds())
    }

    /// As for the dense grid, `sqrt(3)`: the trilinear part has that bound, and the lower-bound
    /// part is a maximum of 1-Lipschitz functions.
    fn lipschitz(&self) -> f32 {
        3f32.sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_grid(n: u32) -> DenseGrid {
        let spec = GridSpec::new(Vec3::splat(-1.5), 3.0 / (n - 1) as f32, UVec3::splat(n)).unwrap();
        let v = (0..spec.num_samples() as usize)
            .map(|s| {
                let c = spec.coords(s);
                spec.position(c.x, c.y, c.z).length() - 1.0
            })
            .collect();
        DenseGrid::new(spec, v).unwrap()
    }

    /// The `n`-th of a fixed scatter of points over the cube `[-half, half]^3` (three coprime
    /// strides, so consecutive points land far apart).
    fn probe(n: usize, half: f32) -> Vec3 {
        let t = |k: usize, m: usize| ((n * k) % m) as f32 / (m - 1) as f32 * 2.0 * half - half;
        Vec3::new(t(37, 101), t(53, 97), t(71, 89))
    }

    #[test]
    fn shading_estimate_is_near_the_distance_where_the_sample_is_only_a_bound() {
        let g = sphere_grid(81);
        let s = SparseGrid::from_dense(&g, 3.0).unwrap();
        let h = g.spec().voxel_size;
        let (mut n, mut err_lower, mut err_estimate) = (0, 0.0f64, 0.0f64);
        for m in 0..20_000 {
            let p = probe(m, 1.45);
            let truth = p.length() - 1.0;
            let (lower, estimate) = s.sample_and_estimate(p);
            assert_eq!(lower, s.sample(p), "the marching value is the sample");
            if truth.abs() < 4.0 * h {
                // In (or next to) the band: both are the interpolant where the cell is stored.
                continue;
            }
            n += 1;
            // (Trilinear interpolation of a convex distance overshoots by at most h^2 / (4 r).)
            assert!(lower.abs() <= truth.abs() + h * h, "lower bound at {p}");
            assert!(estimate.abs() >= lower.abs() && estimate.signum() == truth.signum());
            if truth < 0.0 {
                // Inside, the sphere's centre is a kink of the distance that interpolation
                // over bricks rounds off; shading looks outside only.
                continue;
            }
            assert!(
                (estimate - truth).abs() <= h,
                "estimate at {p}: {estimate} vs {truth} (h {h})"
            );
            err_lower += f64::from((lower - truth).abs());
            err_estimate += f64::from((estimate - truth).abs());
        }
        assert!(n > 3000, "{n} points outside the band");
        // The bound is far below the distance away from the band; the estimate is not.
        assert!(
            err_estimate * 10.0 < err_lower,
            "{err_estimate} vs {err_lower}"
        );
    }

    #[test]
    fn boundary_floor_by_rows_equals_the_sample_by_sample_one() {
        // Dims cut bricks short; boxes from roomy to cutting through the sphere, so that the
        // faces cross empty bricks, dense bricks and insides.
        for (n, half) in [(41u32, 1.5f32), (43, 1.1), (37, 0.9)] {
            let h = 2.0 * half / (n - 1) as f32;
            let spec = GridSpec::new(Vec3::splat(-half), h, UVec3::new(n, n + 3, n - 5)).unwrap();
            let v = (0..spec.num_samples() as usize)
                .map(|s| {
                    let c = spec.coords(s);
                    spec.position(c.x, c.y, c.z).length() - 1.0
                })
                .collect();
            let g = DenseGrid::new(spec, v).unwrap();
            let s = SparseGrid::from_dense(&g, 3.0).unwrap();
            let slow = crate::grid::boundary_floor(
                &spec,
                |i, j, k| s.value_at_index(i, j, k),
                |j, k| {
                    (0..spec.dims.x)
                        .map(|i| s.value_at_index(i, j, k))
                        .fold(f32::INFINITY, f32::min)
                },
            );
            assert_eq!(s.outside_floor.to_bits(), slow.to_bits(), "{n} {half}");
        }
    }

    #[test]
    fn from_dense_keeps_band_values_and_bounds_elsewhere() {
        let g = sphere_grid(41);
        let s = SparseGrid::from_dense(&g, 3.0).unwrap();
        assert!(s.dense_bricks() > 0 && s.empty_bricks() > 0);
        let h = g.spec().voxel_size;
        let d = g.spec().dims;
        for k in 0..d.z {
            for j in 0..d.y {
                for i in 0..d.x {
                    let exact = g.value_at_index(i, j, k);
                    let v = s.value_at_index(i, j, k);
                    if exact.abs() < s.floor() {
                        assert_eq!(v, exact, "band sample [{i},{j},{k}]");
                    } else {
                        assert!(v.abs() <= exact.abs() + 1e-6 && v.signum() == exact.signum());
                        if s.stored(i, j, k).is_none() {
                            assert!(v.abs() >= s.floor(), "floor at [{i},{j},{k}]: {v}");
                        }
                    }
                }
            }
        }
        // Sampling: equal to the dense interpolant in the band, a signed lower bound elsewhere.
        for n in 0..4000 {
            let p = probe(n, 1.6);
            let truth = p.length() - 1.0;
            let v = s.sample(p);
            // Trilinear interpolation of a convex distance overshoots by at most h^2 / (4 r);
            // the bound part never overshoots.
            assert!(v.abs() <= truth.abs() + h * h, "at {p}: {v} vs {truth}");
            if truth.abs() > h {
                assert_eq!(v.signum(), truth.signum(), "sign at {p}");
            }
            if truth.abs() < 1.5 * h {
                assert_eq!(v, g.sample(p), "band sample at {p}");
            }
        }
    }

    #[test]
    fn the_parallel_table_check_agrees_with_the_serial_walk() {
        use crate::measure::rng::SplitMix64 as Rng;
        let mut rng = Rng::new(7);
        let mut broken = 0;
        for case in 0..300 {
            let (nd, ne) = (rng.below(300) as usize, rng.below(300) as usize);
            // A valid table: every slot once, shuffled.
            let mut table: Vec<u32> = (0..nd as u32)
                .chain((0..ne as u32).map(|e| EMPTY | e))
                .collect();
            for i in (1..table.len()).rev() {
                table.swap(i, rng.below(i as u64 + 1) as usize);
            }
            // Then, in most cases, one fault: a slot repeated, out of range, or dropped.
            match case % 4 {
                0 => {}
                1 if table.len() > 1 => table[0] = table[table.len() - 1],
                2 if !table.is_empty() => {
                    let i = rng.below(table.len() as u64) as usize;
                    table[i] = if rng.below(2) == 0 {
                        nd as u32
                    } else {
                        EMPTY | ne as u32
                    };
                }
                _ => {
                    table.pop();
                }
            }
            let fast = table_is_a_bijection(&table, nd, ne);
            assert_eq!(fast, table_fault(&table, nd, ne).is_ok(), "case {case}");
            broken += usize::from(!fast);
        }
        assert!(broken > 150, "only {broken} broken tables");
    }

    #[test]
    fn parts_are_validated() {
        let g = sphere_grid(17);
        let s = SparseGrid::from_dense(&g, 2.0).unwrap();
        let mut p = s.parts();
        p.table.pop();
        assert!(SparseGrid::from_parts(p).is_err());
        let mut p = s.parts();
        p.table[0] = EMPTY | 9999;
        assert!(SparseGrid::from_parts(p).is_err());
        let mut p = s.parts();
        p.band = 1.0;
        assert!(SparseGrid::from_parts(p).is_err());
        // A NaN anywhere is refused with its place, in the bricks or in the empty bounds.
        let mut p = s.parts();
        let n = p.values.len();
        p.values[n - 3] = f32::NAN;
        let e = SparseGrid::from_parts(p).unwrap_err().to_string();
        assert!(e.contains(&format!("value {}", n - 3)), "{e}");
        let mut p = s.parts();
        p.empty[1] = f32::NAN;
        let e = SparseGrid::from_parts(p).unwrap_err().to_string();
        assert!(e.contains(&format!("value {}", n + 1)), "{e}");
        // The borrowed parts are the copied ones.
        let p = s.parts();
        assert_eq!(s.brick_table(), &p.table[..]);
        assert_eq!(s.brick_values(), &p.values[..]);
        assert_eq!(s.empty_bounds(), &p.empty[..]);
    }
}
