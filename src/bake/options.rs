//! The everyday bake in one call: [`bake`] a [`TriMesh`] with [`BakeOptions`] into a [`Baked`]
//! grid, with every default in one place ([`BakeOptions::default`]).

use std::path::Path;
use std::time::Instant;

use glam::UVec3;

use crate::bake::{BakeStats, SparseBakeStats, bake_mesh, bake_mesh_sparse};
use crate::error::{Error, Result};
use crate::grid::io::{GridFormat, GridMeta, ValueType};
use crate::grid::sparse::MIN_BAND;
use crate::grid::{Grid, GridSpec};
use crate::mesh::TriMesh;
use crate::query::{MeshSdf, SignMethod, SignOptions};
use crate::{Aabb, memory};

/// Padding around the mesh's bounding box, in voxels, unless a bake says otherwise: two voxels,
/// so every sample within two voxels of the surface exists and the zero set never touches the
/// grid's border.
pub const DEFAULT_PAD: f32 = 2.0;

/// Samples along the longest axis, unless a bake says otherwise.
pub const DEFAULT_RES: u32 = 128;

/// Most worker threads a bake accepts (each is an OS thread with its own stack).
pub const MAX_THREADS: usize = 1024;

/// How big a grid is asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GridSize {
    /// This many samples along the longest axis of the padded box.
    Res(u32),
    /// Exactly these sample counts; the voxel size is the smallest that fits the padded box.
    Dims(UVec3),
    /// This voxel size in mesh units.
    Voxel(f32),
}

impl Default for GridSize {
    fn default() -> Self {
        GridSize::Res(DEFAULT_RES)
    }
}

impl GridSize {
    /// The grid spec this size gives around `bounds` with `pad` voxels of margin.
    pub fn spec(self, bounds: Aabb, pad: f32) -> Result<GridSpec> {
        match self {
            GridSize::Res(n) => GridSpec::from_bounds_res(bounds, n, pad),
            GridSize::Dims(d) => GridSpec::from_bounds_dims(bounds, d, pad),
            GridSize::Voxel(h) => GridSpec::from_bounds_voxel(bounds, h, pad),
        }
    }
}

/// What [`bake`] makes. `BakeOptions::default()` is a dense 128-sample grid with two voxels of
/// padding, signed by the fast winding number, on every core.
///
/// ```
/// use sdfbake::{BakeOptions, SignMethod};
/// let opts = BakeOptions::res(256).band(3.0).sign(SignMethod::Winding).threads(2);
/// assert_eq!(opts.pad, 2.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeOptions {
    /// Grid size.
    pub size: GridSize,
    /// Margin around the mesh's bounding box, in voxels.
    pub pad: f32,
    /// A narrow band of this many voxels (at least [`MIN_BAND`]): exact values within it, sign
    /// and distance bound elsewhere. `None` bakes every sample.
    pub band: Option<f32>,
    /// How inside is decided (the magnitude is always the exact distance).
    pub sign: SignMethod,
    /// Worker threads; `None` uses rayon's global pool (every core).
    pub threads: Option<usize>,
    /// Refuse bakes whose memory estimate exceeds this many bytes; `None`: 80% of the memory
    /// the system reports available.
    pub max_memory: Option<u64>,
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            size: GridSize::default(),
            pad: DEFAULT_PAD,
            band: None,
            sign: SignMethod::default(),
            threads: None,
            max_memory: None,
        }
    }
}

impl BakeOptions {
    /// Defaults with `n` samples along the longest axis.
    #[must_use]
    pub fn res(n: u32) -> Self {
        Self::sized(GridSize::Res(n))
    }

    /// Defaults with exactly `x × y × z` samples.
    #[must_use]
    pub fn dims(x: u32, y: u32, z: u32) -> Self {
        Self::sized(GridSize::Dims(UVec3::new(x, y, z)))
    }

    /// Defaults with voxel size `h` in mesh units.
    #[must_use]
    pub fn voxel(h: f32) -> Self {
        Self::sized(GridSize::Voxel(h))
    }

    /// Defaults with the given size.
    #[must_use]
    pub fn sized(size: GridSize) -> Self {
        BakeOptions {
            size,
            ..Self::default()
        }
    }

    /// With `pad` voxels of margin.
    #[must_use]
    pub fn pad(mut self, pad: f32) -> Self {
        self.pad = pad;
        self
    }

    /// As a narrow band of `voxels` voxels.
    #[must_use]
    pub fn band(mut self, voxels: f32) -> Self {
        self.band = Some(voxels);
        self
    }

    /// Signed by `method`.
    #[must_use]
    pub fn sign(mut self, method: SignMethod) -> Self {
        self.sign = method;
        self
    }

    /// On `n` worker threads.
    #[must_use]
    pub fn threads(mut self, n: usize) -> Self {
        self.threads = Some(n);
        self
    }

    /// Refusing estimates above `bytes`.
    #[must_use]
    pub fn max_memory(mut self, bytes: u64) -> Self {
        self.max_memory = Some(bytes);
        self
    }

    /// The grid spec these options give for `mesh`.
    pub fn spec_for(&self, mesh: &TriMesh) -> Result<GridSpec> {
        self.size.spec(mesh.bounds(), self.pad)
    }

    /// Memory a bake of `mesh` with these options needs at its peak, in bytes (what [`bake`]
    /// checks against [`BakeOptions::max_memory`]).
    pub fn memory_estimate(&self, mesh: &TriMesh) -> Result<u64> {
        let spec = self.spec_for(mesh)?;
        Ok(match self.band {
            Some(b) => memory::sparse_bake_bytes(&spec, mesh, b),
            None => memory::dense_bake_bytes(&spec, mesh, self.sign, false),
        })
    }

    /// Checks every option before work starts: band width, thread count, and the sign
    /// method's fit with the layout.
    pub fn validate(&self) -> Result<()> {
        if let Some(band) = self.band {
            if !(band.is_finite() && band >= MIN_BAND) {
                return Err(Error::InvalidArgument(format!(
                    "--band {band}: a narrow band must be at least {MIN_BAND} voxels wide"
                )));
            }
            if !matches!(self.sign, SignMethod::Winding | SignMethod::FastWinding) {
                return Err(Error::InvalidArgument(format!(
                    "narrow-band bakes sign by winding numbers; --sign {} is available for dense bakes",
                    self.sign
                )));
            }
        }
        check_threads(self.threads)
    }
}

/// Refuses a thread count of 0 or above [`MAX_THREADS`].
pub fn check_threads(threads: Option<usize>) -> Result<()> {
    match threads {
        Some(0) => Err(Error::InvalidArgument(
            "--threads must be at least 1".into(),
        )),
        Some(n) if n > MAX_THREADS => Err(Error::InvalidArgument(format!(
            "--threads {n}: at most {MAX_THREADS} (this machine has {})",
            std::thread::available_parallelism().map_or(1, |c| c.get())
        ))),
        _ => Ok(()),
    }
}

/// Runs `f` on a rayon pool of `threads` threads (the global pool when `None`), after
/// [`check_threads`].
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    check_threads(threads)?;
    match threads {
        None => Ok(f()),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::InvalidArgument(format!("--threads {n}: {e}")))?;
            Ok(pool.install(f))
        }
    }
}

/// What each layout's bake reports.
#[derive(Clone, Copy, Debug, serde::Serialize)]
#[serde(untagged)]
pub enum BakeDetail {
    /// A dense bake's passes.
    Dense(BakeStats),
    /// A narrow-band bake's passes.
    Sparse(SparseBakeStats),
}

/// A baked grid with what it records about its bake and how long it took.
#[derive(Clone, Debug)]
pub struct Baked {
    /// The grid.
    pub grid: Grid,
    /// Source, sign method and bake parameters, written into every grid file.
    pub meta: GridMeta,
    /// Seconds building the query structures (BVH, orientation repair, winding moments).
    pub prepare_seconds: f64,
    /// Seconds of the whole bake, preparation included.
    pub seconds: f64,
    /// The passes' own figures.
    pub detail: BakeDetail,
}

impl Baked {
    /// Writes the grid to `path` with its metadata, the format chosen by the extension, values
    /// as f32, atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.grid.save_with(
            path,
            &self.meta,
            GridFormat::from_path(path)?,
            ValueType::F32,
        )
    }
}

/// Bakes `mesh` into a signed distance grid: exact distances, signs by `opts.sign`, dense or a
/// narrow band. Validates the options and refuses a bake whose memory estimate exceeds the
/// limit before allocating. Deterministic: the same bits for any thread count.
///
/// ```
/// let mesh = sdfbake::load_mesh("data/icosphere.obj")?;
/// let baked = sdfbake::bake(&mesh, &sdfbake::BakeOptions::res(24))?;
/// assert_eq!(baked.grid.spec().dims.max_element(), 24);
/// # Ok::<(), sdfbake::Error>(())
/// ```
pub fn bake(mesh: &TriMesh, opts: &BakeOptions) -> Result<Baked> {
    bake_with_progress(mesh, opts, None)
}

/// [`bake`], reporting progress as (work done, total work) through `progress`.
pub fn bake_with_progress(
    mesh: &TriMesh,
    opts: &BakeOptions,
    progress: Option<crate::bake::Progress<'_>>,
) -> Result<Baked> {
    opts.validate()?;
    let spec = opts.spec_for(mesh)?;
    let d = spec.dims;
    let what = match opts.band {
        Some(_) => format!("a narrow-band {}x{}x{} grid", d.x, d.y, d.z),
        None => format!("a dense {}x{}x{} grid", d.x, d.y, d.z),
    };
    let hint = match opts.band {
        Some(_) => "use a coarser --res or --voxel",
        None => "use a coarser --res or --voxel, or a narrow band (--band)",
    };
    memory::check(opts.memory_estimate(mesh)?, opts.max_memory, &what, hint)?;
    let t0 = Instant::now();
    let (grid, detail, prepare_seconds) = with_threads(opts.threads, || -> Result<_> {
        let tp = Instant::now();
        // The cut winding tree waits for the sign pass that needs it: a dense bake's lattice
        // paths, a band's open-mesh corners (a closed mesh's band never does).
        let sign = SignOptions {
            method: opts.sign,
            ..SignOptions::default()
        };
        let sdf = if opts.band.is_some() {
            // A closed mesh's band builds no winding tree either.
            MeshSdf::for_band(mesh, sign, spec.num_samples())
        } else {
            MeshSdf::for_queries(mesh, sign, spec.num_samples())
        };
        let prepare = tp.elapsed().as_secs_f64();
        Ok(match opts.band {
            Some(band) => {
                let (g, s) = bake_mesh_sparse(&sdf, &spec, band, progress)?;
                (Grid::Sparse(g), BakeDetail::Sparse(s), prepare)
            }
            None => {
                let (g, s) = bake_mesh(&sdf, &spec, progress);
                (Grid::Dense(g), BakeDetail::Dense(s), prepare)
            }
        })
    })??;
    let mut meta = GridMeta::new("")
        .with_sign_method(opts.sign.name())
        .with_param("pad_voxels", opts.pad)
        .with_param("triangles", mesh.num_triangles())
        .with_param("sdfbake_version", env!("CARGO_PKG_VERSION"));
    if let Some(b) = opts.band {
        meta = meta.with_param("band_voxels", b);
    }
    Ok(Baked {
        grid,
        meta,
        prepare_seconds,
        seconds: t0.elapsed().as_secs_f64(),
        detail,
    })
}
