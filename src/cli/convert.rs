//! `sdfbake convert IN -o OUT [--format native|npy|exr|vdb] [--band VOXELS | --dense] [--f16]
//! [--json]`: any grid file to any format, band to dense and dense to band; and the one
//! writer `bake` and `convert` share ([`write_grid`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Result, bail};
use serde_json::json;

use super::Outcome;
use sdfbake::Error;
use sdfbake::grid::io::native::AnyGrid;
use sdfbake::grid::io::{self, GridFormat, GridMeta, ValueType, vdb};
use sdfbake::grid::sparse::{MIN_BAND, SparseGrid};

/// Formats a grid can be written in: the three grid formats, and OpenVDB (write-only).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OutFormat {
    /// sdfbake's `.sdfb` (dense or narrow-band layout).
    Native,
    /// NumPy `.npy` with a `.npy.json` sidecar (dense).
    Npy,
    /// OpenEXR atlas (dense).
    Exr,
    /// OpenVDB `FloatGrid` level set (dense or band).
    Vdb,
}

impl OutFormat {
    /// The format a file name asks for: `.vdb`, or one of [`GridFormat::from_path`]'s.
    pub fn from_path(path: &Path) -> Result<Self> {
        if vdb::is_vdb_path(path) {
            return Ok(OutFormat::Vdb);
        }
        match GridFormat::from_path(path) {
            Ok(f) => Ok(f.into()),
            Err(_) => bail!(Error::InvalidArgument(format!(
                "{}: cannot tell the grid format from the file name; use the extension .sdfb \
                 (native), .npy, .exr or .vdb, or name it with --format",
                path.display()
            ))),
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            OutFormat::Native => "native",
            OutFormat::Npy => "npy",
            OutFormat::Exr => "exr",
            OutFormat::Vdb => "vdb",
        }
    }

    fn grid_format(self) -> Option<GridFormat> {
        match self {
            OutFormat::Native => Some(GridFormat::Native),
            OutFormat::Npy => Some(GridFormat::Npy),
            OutFormat::Exr => Some(GridFormat::Exr),
            OutFormat::Vdb => None,
        }
    }

    /// Whether the format stores only dense grids (a band grid is densified for it).
    pub fn dense_only(self) -> bool {
        matches!(self, OutFormat::Npy | OutFormat::Exr)
    }
}

impl From<GridFormat> for OutFormat {
    fn from(f: GridFormat) -> Self {
        match f {
            GridFormat::Native => OutFormat::Native,
            GridFormat::Npy => OutFormat::Npy,
            GridFormat::Exr => OutFormat::Exr,
        }
    }
}

/// What [`write_grid`] wrote.
pub struct Written {
    /// `dense` or `sparse`: the layout in the file.
    pub layout: &'static str,
    /// A band grid was expanded to a dense one for a dense-only format.
    pub densified: bool,
    /// Bytes on disk (with the NPY sidecar).
    pub bytes: u64,
}

/// Writes `grid` to `path` in `format`, atomically. A band grid asked for as NPY or EXR is
/// densified ([`SparseGrid::to_dense`]: exact values in the band, the empty bricks' signed
/// lower bounds elsewhere), and [`Written::densified`] says so.
pub fn write_grid(
    path: &Path,
    grid: &AnyGrid,
    meta: &GridMeta,
    format: OutFormat,
    value_type: ValueType,
) -> Result<Written> {
    let (layout, densified) = match (grid, format) {
        (AnyGrid::Dense(_), _) => ("dense", false),
        (AnyGrid::Sparse(_), f) if f.dense_only() => ("dense", true),
        (AnyGrid::Sparse(_), _) => ("sparse", false),
    };
    match (grid, format.grid_format()) {
        (_, None) => {
            if value_type == ValueType::F16 {
                bail!(Error::InvalidArgument(format!(
                    "{}: --f16 is not available for OpenVDB files (they hold f32 level sets)",
                    path.display()
                )));
            }
            match grid {
                AnyGrid::Dense(g) => vdb::write_dense(path, g, meta)?,
                AnyGrid::Sparse(g) => vdb::write_sparse(path, g, meta)?,
            }
        }
        (AnyGrid::Dense(g), Some(f)) => io::save(path, g, meta, f, value_type)?,
        (AnyGrid::Sparse(g), Some(GridFormat::Native)) => {
            io::save_sparse(path, g, meta, GridFormat::Native, value_type)?;
        }
        (AnyGrid::Sparse(g), Some(f)) => io::save(path, &g.to_dense(), meta, f, value_type)?,
    }
    let len = |p: &Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    let mut bytes = len(path);
    if format == OutFormat::Npy {
        bytes += len(&io::npy::sidecar_path(path));
    }
    Ok(Written {
        layout,
        densified,
        bytes,
    })
}

/// The examples of `sdfbake convert --help`.
const EXAMPLES: &str = "Examples:
  sdfbake convert arm.sdfb -o arm.vdb                  # a band (or dense) grid for OpenVDB, Houdini, Blender
  sdfbake convert arm.sdfb -o arm.npy                  # band to dense NPY (+ .npy.json sidecar)
  sdfbake convert bunny.npy -o bunny.sdfb --band 3     # dense to a narrow band
  sdfbake convert bunny.sdfb -o bunny.exr --dense --f16 --json";

#[derive(clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Input grid file (.sdfb dense or band, .npy with its sidecar, .exr).
    input: PathBuf,
    /// Output file; the format comes from the extension (.sdfb, .npy, .exr, .vdb) unless
    /// --format names it.
    #[arg(short = 'o', long = "output", alias = "out")]
    output: PathBuf,
    /// Output format.
    #[arg(long, value_enum, ignore_case = true)]
    format: Option<OutFormat>,
    /// Make a narrow-band grid of this many voxels (at least 2; from a band grid, at most its
    /// own band).
    #[arg(long, value_name = "VOXELS", conflicts_with = "dense")]
    band: Option<f32>,
    /// Make a dense grid (a band grid's empty bricks become their signed lower bounds).
    #[arg(long)]
    dense: bool,
    /// Store values as f16 (native, NPY, EXR).
    #[arg(long)]
    f16: bool,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<Outcome> {
    let format = match args.format {
        Some(f) => f,
        None => OutFormat::from_path(&args.output)?,
    };
    if let Some(b) = args.band
        && !(b.is_finite() && b >= MIN_BAND)
    {
        bail!(Error::InvalidArgument(format!(
            "--band {b}: a narrow band must be at least {MIN_BAND} voxels wide"
        )));
    }
    if args.band.is_some() && format.dense_only() {
        bail!(Error::InvalidArgument(format!(
            "{}: {} files hold dense grids; write the band to .sdfb or .vdb, or drop --band",
            args.output.display(),
            format.name()
        )));
    }
    io::check_writable(&args.output)?;
    let t0 = Instant::now();
    let (grid, mut meta) = io::load_any(&args.input)?;
    let input_layout = match &grid {
        AnyGrid::Dense(_) => "dense",
        AnyGrid::Sparse(_) => "sparse",
    };
    let grid = match (grid, args.band, args.dense) {
        (AnyGrid::Sparse(s), _, true) => AnyGrid::Dense(s.to_dense()),
        (AnyGrid::Dense(d), Some(b), _) => AnyGrid::Sparse(SparseGrid::from_dense(&d, b)?),
        (AnyGrid::Sparse(s), Some(b), _) if b != s.band() => {
            if b > s.band() {
                bail!(Error::InvalidArgument(format!(
                    "--band {b}: {} holds exact values only within {} voxels of the surface; \
                     a wider band needs a new bake (sdfbake bake MESH --band {b})",
                    args.input.display(),
                    s.band()
                )));
            }
            AnyGrid::Sparse(SparseGrid::from_dense(&s.to_dense(), b)?)
        }
        (g, _, _) => g,
    };
    if let AnyGrid::Sparse(s) = &grid {
        meta.params.retain(|(k, _)| k != "band_voxels");
        meta = meta.with_param("band_voxels", s.band());
    }
    let source_name = args.input.file_name().map_or_else(
        || args.input.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    meta = meta.with_param("converted_from", source_name);
    let value_type = if args.f16 {
        ValueType::F16
    } else {
        ValueType::F32
    };
    let written = write_grid(&args.output, &grid, &meta, format, value_type)?;
    let seconds = t0.elapsed().as_secs_f64();
    let (spec, band, band_cells) = match &grid {
        AnyGrid::Sparse(s) if !written.densified => {
            (*s.spec(), Some(s.band()), Some(s.band_cells()))
        }
        AnyGrid::Sparse(s) => (*s.spec(), None, None),
        AnyGrid::Dense(d) => (*d.spec(), None, None),
    };
    if args.json {
        super::print_json(&json!({
            "input": args.input.display().to_string(),
            "input_layout": input_layout,
            "output": args.output.display().to_string(),
            "format": format.name(),
            "layout": written.layout,
            "densified": written.densified,
            "band": band,
            "band_cells": band_cells,
            "dims": spec.dims.to_array(),
            "origin": spec.origin.to_array(),
            "voxel_size": spec.voxel_size,
            "value_type": if args.f16 { "f16" } else { "f32" },
            "bytes": written.bytes,
            "seconds": seconds,
        }));
    } else {
        let what = match (written.layout, band) {
            ("sparse", Some(b)) => format!("a {b}-voxel band"),
            _ if written.densified => "a dense grid (densified from the band)".into(),
            _ => "a dense grid".into(),
        };
        println!(
            "converted {} ({input_layout}) to {} ({}, {what}, {}x{}x{} samples, {} bytes) in {:.3} s",
            args.input.display(),
            args.output.display(),
            format.name(),
            spec.dims.x,
            spec.dims.y,
            spec.dims.z,
            written.bytes,
            seconds
        );
    }
    Ok(Outcome::Ok)
}
