//! `sdfbake._sdfbake`: the Python extension module (PyO3 + numpy) over sdfbake's library front
//! door. The pure-Python package `sdfbake` (python/sdfbake/__init__.py) re-exports it.
//!
//! Rules kept here: every kernel runs with the GIL released (`py.allow_threads`); every class is
//! frozen (immutable after construction), so several Python threads may share one object; every
//! failure is a Python exception carrying the library's own message (the text the CLI prints
//! after `sdfbake: error:`), never a panic across the FFI boundary.

mod extra;

use std::sync::Arc;
use std::time::Instant;

use glam::{UVec3, Vec3};
use numpy::ndarray::ArrayView3;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::{PyFileNotFoundError, PyMemoryError, PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rayon::prelude::*;

use sdfbake::grid::io::{GridFormat, GridMeta, ValueType};
use sdfbake::mesh::LoadReport;
use sdfbake::query::{MeshClosest, MeshSdf, QueryScratch, SignMethod, SignOptions};
use sdfbake::{BakeOptions, Error, GridSize, TriMesh};

/// The library's error as the Python exception a user expects: file problems are `OSError`
/// (`FileNotFoundError` for a missing file), a refused size is `MemoryError`, everything else
/// (malformed file, invalid mesh, bad argument) is `ValueError`. The message is the library's
/// `Display`, the same text the CLI prints.
pub(crate) fn py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    match &e {
        Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(msg)
        }
        Error::Io { .. } => PyOSError::new_err(msg),
        Error::TooLarge(_) => PyMemoryError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

fn parse_sign(sign: &str) -> PyResult<SignMethod> {
    sign.parse::<SignMethod>().map_err(py_err)
}

/// `obj` as a C-contiguous `(n, 3)` array of `dtype`, after checking its shape and that its
/// dtype kind is one of `kinds` (numpy's one-letter kinds: `f` float, `i` signed, `u` unsigned).
fn as_n3<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    what: &str,
    kinds: &str,
    dtype: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (obj,))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    let dt: String = arr.getattr("dtype")?.str()?.extract()?;
    if !kinds.contains(kind.as_str()) {
        let want = if kinds == "f" {
            "a float array (float32 or float64)"
        } else if kinds == "iu" {
            "an integer array"
        } else {
            "a numeric array"
        };
        return Err(PyTypeError::new_err(format!(
            "invalid argument: {what} must be {want}, got dtype {dt}"
        )));
    }
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "invalid argument: {what} must have shape (n, 3), got {shape:?}"
        )));
    }
    np.call_method1("ascontiguousarray", (arr, dtype))
}

/// `(n, 3)` float points as `Vec3`s (float64 input is rounded to float32, the library's type).
fn points_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Vec3>> {
    let arr = as_n3(py, obj, what, "f", "float32")?;
    let arr: PyReadonlyArray2<'_, f32> = arr.extract()?;
    let s = arr.as_slice()?;
    Ok(s.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect())
}

/// Refuses a non-finite point, naming it (the library's own wording for query points).
fn check_finite(points: &[Vec3], what: &str) -> PyResult<()> {
    match points.iter().position(|p| !p.is_finite()) {
        Some(i) => Err(py_err(Error::InvalidArgument(format!(
            "{what} {i} is not finite: {}",
            points[i]
        )))),
        None => Ok(()),
    }
}

pub(crate) fn vec_f32<'py>(py: Python<'py>, v: Vec<f32>) -> Bound<'py, PyArray1<f32>> {
    PyArray1::from_vec(py, v)
}

fn vec3s<'py>(py: Python<'py>, v: &[Vec3]) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
    PyArray1::from_vec(py, flat).reshape([v.len(), 3])
}

pub(crate) fn json_to_py<'py>(
    py: Python<'py>,
    v: &serde_json::Value,
) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

/// A triangle mesh: float32 vertex positions and uint32 triangles, validated (finite
/// coordinates, indices in range, at least one triangle). Immutable.
///
/// Mesh(vertices, triangles): vertices an (n, 3) float array, triangles an (m, 3) integer array.
#[pyclass(frozen, module = "sdfbake")]
pub struct Mesh {
    pub(crate) mesh: Arc<TriMesh>,
    /// Where it was loaded from, with the loader's report and time (None when built from arrays).
    pub(crate) source: Option<(String, LoadReport, f64)>,
}

#[pymethods]
impl Mesh {
    #[new]
    fn new(
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        triangles: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let v = points_arg(py, vertices, "vertices")?;
        let t = as_n3(py, triangles, "triangles", "iu", "int64")?;
        let t: PyReadonlyArray2<'_, i64> = t.extract()?;
        let ts = t.as_slice()?;
        if let Some(i) = ts.iter().position(|&x| x < 0 || x > u32::MAX as i64) {
            return Err(py_err(Error::InvalidMesh {
                path: "<memory>".into(),
                detail: format!(
                    "triangle {} has index {} outside 0..{}",
                    i / 3,
                    ts[i],
                    v.len()
                ),
            }));
        }
        let tris: Vec<[u32; 3]> = ts
            .chunks_exact(3)
            .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
            .collect();
        let mesh = py.allow_threads(|| TriMesh::new(v, tris)).map_err(py_err)?;
        Ok(Mesh {
            mesh: Arc::new(mesh),
            source: None,
        })
    }

    /// Vertex positions, an (n, 3) float32 array (a copy).
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        vec3s(py, self.mesh.positions())
    }

    /// Triangles, an (m, 3) uint32 array of vertex indices (a copy).
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let flat: Vec<u32> = self.mesh.triangles().iter().flatten().copied().collect();
        PyArray1::from_vec(py, flat).reshape([self.mesh.num_triangles(), 3])
    }

    /// Bounding box as ((xmin, ymin, zmin), (xmax, ymax, zmax)).
    #[getter]
    fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let b = self.mesh.bounds();
        (b.min.to_array(), b.max.to_array())
    }

    /// Size, bounds and topology: a dict with the fields of `sdfbake info --json`.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = py.allow_threads(|| extra::mesh_info(&self.mesh, self.source.as_ref()));
        json_to_py(py, &v)
    }

    fn __len__(&self) -> usize {
        self.mesh.num_triangles()
    }

    fn __repr__(&self) -> String {
        format!(
            "Mesh({} vertices, {} triangles{})",
            self.mesh.num_vertices(),
            self.mesh.num_triangles(),
            self.source
                .as_ref()
                .map(|(p, _, _)| format!(", from {p}"))
                .unwrap_or_default()
        )
    }
}

/// Loads a mesh file (.obj, .gltf, .glb) as one world-space triangle mesh.
///
/// Raises FileNotFoundError / OSError for unreadable files, ValueError for malformed files or
/// invalid meshes, with the message the CLI prints.
#[pyfunction]
fn load_mesh(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Mesh> {
    let shown = path.display().to_string();
    let (mesh, report, seconds) = py
        .allow_threads(|| {
            let t0 = Instant::now();
            sdfbake::mesh::load(&path).map(|(m, r)| (m, r, t0.elapsed().as_secs_f64()))
        })
        .map_err(py_err)?;
    Ok(Mesh {
        mesh: Arc::new(mesh),
        source: Some((shown, report, seconds)),
    })
}

/// A signed distance grid (negative inside): dense, or a narrow band of bricks. Immutable.
///
/// Sample [i, j, k] sits at origin + voxel_size * (i, j, k); `values` is indexed [k, j, i]
/// (shape (nz, ny, nx), x fastest), the layout of the NPY files sdfbake writes.
#[pyclass(frozen, module = "sdfbake")]
pub struct Grid {
    pub(crate) grid: sdfbake::Grid,
    pub(crate) meta: GridMeta,
    /// Seconds the bake took, preparation included (None for a loaded grid).
    pub(crate) seconds: Option<f64>,
}

#[pymethods]
impl Grid {
    /// The samples as a read-only float32 array of shape (nz, ny, nx), sharing the grid's memory
    /// (no copy). A narrow-band grid has no dense samples: use `to_dense()` or `bricks()`.
    #[getter]
    fn values<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let py = slf.py();
        let g = match &slf.get().grid {
            sdfbake::Grid::Dense(g) => g,
            sdfbake::Grid::Sparse(_) => {
                return Err(PyValueError::new_err(
                    "invalid argument: a narrow-band grid has no dense values; use grid.to_dense().values or grid.bricks()",
                ));
            }
        };
        let d = g.spec().dims;
        let view = ArrayView3::from_shape((d.z as usize, d.y as usize, d.x as usize), g.values())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        // SAFETY: the array borrows the values of this frozen (never mutated) Grid and keeps the
        // Grid object alive as its base; it is made read-only so numpy never writes through it.
        let arr = unsafe { PyArray3::borrow_from_array(&view, slf.clone().into_any()) };
        let kw = PyDict::new(py);
        kw.set_item("write", false)?;
        arr.call_method("setflags", (), Some(&kw))?;
        Ok(arr)
    }

    /// The grid as a dense grid (a narrow band's empty bricks filled with their distance bounds;
    /// a dense grid is returned as a copy).
    fn to_dense(&self, py: Python<'_>) -> Grid {
        let g = py.allow_threads(|| self.grid.to_dense());
        Grid {
            grid: sdfbake::Grid::Dense(g),
            meta: self.meta.clone(),
            seconds: self.seconds,
        }
    }

    /// A narrow-band grid's storage: a dict with `band` (voxels), `brick_dims` (bricks per
    /// axis, x y z), `brick_size` (samples per brick side), `table` (uint32 per brick, x
    /// fastest: a dense brick's slot in `values`, or 2**31 + slot in `empty`), `values`
    /// (float32, the dense bricks' samples, brick after brick, x fastest inside a brick),
    /// `empty` (float32, a signed distance bound per empty brick) and `clamp` (float32: a
    /// stored sample of magnitude `clamp` is a lower bound of its distance, not the distance;
    /// a closed mesh's band bake searches no farther).
    fn bricks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = match &self.grid {
            sdfbake::Grid::Sparse(s) => s,
            sdfbake::Grid::Dense(_) => {
                return Err(PyValueError::new_err(
                    "invalid argument: a dense grid has no bricks (bake with band=... for a narrow band)",
                ));
            }
        };
        let p = s.parts();
        let d = PyDict::new(py);
        d.set_item("band", p.band)?;
        d.set_item("brick_dims", s.brick_dims().to_array())?;
        d.set_item("brick_size", sdfbake::grid::sparse::BRICK)?;
        d.set_item("table", PyArray1::from_vec(py, p.table))?;
        d.set_item("values", vec_f32(py, p.values))?;
        d.set_item("empty", vec_f32(py, p.empty))?;
        d.set_item("clamp", s.clamp())?;
        Ok(d)
    }

    /// Position of sample [0, 0, 0], (x, y, z).
    #[getter]
    fn origin(&self) -> [f32; 3] {
        self.grid.spec().origin.to_array()
    }

    /// Distance between neighbouring samples, in mesh units.
    #[getter]
    fn voxel_size(&self) -> f32 {
        self.grid.spec().voxel_size
    }

    /// Sample counts (nx, ny, nz).
    #[getter]
    fn dims(&self) -> [u32; 3] {
        self.grid.spec().dims.to_array()
    }

    /// Shape of `values`: (nz, ny, nx).
    #[getter]
    fn shape(&self) -> (u32, u32, u32) {
        let d = self.grid.spec().dims;
        (d.z, d.y, d.x)
    }

    /// True for a narrow-band grid.
    #[getter]
    fn is_sparse(&self) -> bool {
        self.grid.is_sparse()
    }

    /// Band half-width in voxels of a narrow-band grid, None for a dense one.
    #[getter]
    fn band(&self) -> Option<f32> {
        match &self.grid {
            sdfbake::Grid::Sparse(s) => Some(s.band()),
            sdfbake::Grid::Dense(_) => None,
        }
    }

    /// Seconds the bake took (BVH and winding data included); None for a loaded grid.
    #[getter]
    fn seconds(&self) -> Option<f64> {
        self.seconds
    }

    /// What the grid file records: a dict with `source`, `sign_method` and `params`.
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("source", &self.meta.source)?;
        d.set_item("sign_method", &self.meta.sign_method)?;
        let p = PyDict::new(py);
        for (k, v) in &self.meta.params {
            p.set_item(k, v)?;
        }
        d.set_item("params", p)?;
        Ok(d)
    }

    /// Trilinear samples at `points` ((n, 3) float array) as an (n,) float32 array; outside the
    /// grid, a lower bound of the distance.
    fn sample<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let pts = points_arg(py, points, "points")?;
        check_finite(&pts, "sample point")?;
        let out: Vec<f32> =
            py.allow_threads(|| pts.par_iter().map(|&p| self.grid.sample(p)).collect());
        Ok(vec_f32(py, out))
    }

    /// Writes the grid, atomically, in the format its name gives: `.sdfb` (sdfbake's own),
    /// `.npy` (with a `.npy.json` sidecar holding the spec) or `.exr`; `dtype` "f32" (lossless)
    /// or "f16" (half the size).
    #[pyo3(signature = (path, dtype = "f32"))]
    fn save(&self, py: Python<'_>, path: std::path::PathBuf, dtype: &str) -> PyResult<()> {
        let vt = match dtype {
            "f32" | "float32" => ValueType::F32,
            "f16" | "float16" => ValueType::F16,
            other => {
                return Err(py_err(Error::InvalidArgument(format!(
                    "dtype '{other}': expected f32 or f16"
                ))));
            }
        };
        py.allow_threads(|| {
            let format = GridFormat::from_path(&path)?;
            self.grid.save_with(&path, &self.meta, format, vt)
        })
        .map_err(py_err)
    }

    fn __repr__(&self) -> String {
        let d = self.grid.spec().dims;
        format!(
            "Grid({}x{}x{}{}, voxel_size={}, origin={:?})",
            d.x,
            d.y,
            d.z,
            match self.band() {
                Some(b) => format!(", narrow band {b} voxels"),
                None => String::new(),
            },
            self.grid.spec().voxel_size,
            self.grid.spec().origin.to_array()
        )
    }
}

/// Reads a grid file of any format (.sdfb, .npy with its sidecar, .exr; recognised by its first
/// bytes), keeping a narrow-band grid sparse.
#[pyfunction]
fn load_grid(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Grid> {
    let (grid, meta) = py
        .allow_threads(|| sdfbake::grid::io::load_any(&path))
        .map_err(py_err)?;
    Ok(Grid {
        grid,
        meta,
        seconds: None,
    })
}

/// Bakes a mesh into a signed distance grid: exact distances, signs by `sign`, dense or a
/// narrow band of `band` voxels. Size: `res` samples along the longest axis, or exactly `dims`
/// (nx, ny, nz), or voxel size `voxel`; `pad` voxels of margin. Deterministic: the same bits for
/// any thread count, and the same bits as `sdfbake bake` with the same options.
#[pyfunction]
#[pyo3(signature = (mesh, res = 128, *, dims = None, voxel = None, pad = 2.0, band = None,
    sign = "fast-winding", threads = None, max_memory = None))]
#[allow(clippy::too_many_arguments)]
fn bake(
    py: Python<'_>,
    mesh: &Bound<'_, Mesh>,
    res: u32,
    dims: Option<(u32, u32, u32)>,
    voxel: Option<f32>,
    pad: f32,
    band: Option<f32>,
    sign: &str,
    threads: Option<usize>,
    max_memory: Option<u64>,
) -> PyResult<Grid> {
    let size = match (dims, voxel) {
        (Some(_), Some(_)) => {
            return Err(py_err(Error::InvalidArgument(
                "give dims or voxel, not both".into(),
            )));
        }
        (Some((x, y, z)), None) => GridSize::Dims(UVec3::new(x, y, z)),
        (None, Some(h)) => GridSize::Voxel(h),
        (None, None) => GridSize::Res(res),
    };
    let opts = BakeOptions {
        size,
        pad,
        band,
        sign: parse_sign(sign)?,
        threads,
        max_memory,
    };
    let m = mesh.get();
    let tm: &TriMesh = &m.mesh;
    let baked = py
        .allow_threads(|| sdfbake::bake(tm, &opts))
        .map_err(py_err)?;
    let source = m
        .source
        .as_ref()
        .map(|(p, _, _)| p.clone())
        .unwrap_or_else(|| "<memory>".into());
    let mut meta = baked.meta;
    meta.source = source;
    Ok(Grid {
        grid: baked.grid,
        meta,
        seconds: Some(baked.seconds),
    })
}

/// Signed distances (negative inside) from `mesh` at `points` ((n, 3) float array), signed by
/// `sign` ("fast-winding", "winding" (exact), "pseudo-normal", "ray-parity").
///
/// Returns an (n,) float32 array; with closest=True and/or winding=True a tuple
/// (distances[, closest_points (n, 3) float32, triangle_ids (n,) uint32][, winding (n,) float32]).
#[pyfunction]
#[pyo3(signature = (mesh, points, sign = "fast-winding", *, closest = false, winding = false))]
fn query<'py>(
    py: Python<'py>,
    mesh: &Bound<'py, Mesh>,
    points: &Bound<'py, PyAny>,
    sign: &str,
    closest: bool,
    winding: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let method = parse_sign(sign)?;
    let pts = points_arg(py, points, "points")?;
    check_finite(&pts, "query point")?;
    let tm: &TriMesh = &mesh.get().mesh;
    let out = py.allow_threads(|| {
        let mut d = vec![0.0f32; pts.len()];
        let mut w = winding.then(|| vec![0.0f32; pts.len()]);
        // One batch: its distances are computed beside the winding tree's build.
        let options = SignOptions {
            method,
            ..Default::default()
        };
        let sdf = MeshSdf::prepare_and_query(tm, options, &pts, &mut d, w.as_deref_mut());
        let cps = closest.then(|| closest_points(&sdf, &pts));
        (d, cps, w)
    });
    query_output(py, out)
}

/// Every point's closest point on the mesh, in parallel.
fn closest_points(sdf: &MeshSdf, pts: &[Vec3]) -> Vec<MeshClosest> {
    pts.par_chunks(1024)
        .flat_map_iter(|c| {
            let mut s = QueryScratch::default();
            c.iter()
                .map(|&p| sdf.closest_point(p, &mut s))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// What `query` returns: the distances alone, or the tuple with the closest points, triangle
/// ids and winding numbers that were asked for.
fn query_output<'py>(
    py: Python<'py>,
    (d, cps, w): (Vec<f32>, Option<Vec<MeshClosest>>, Option<Vec<f32>>),
) -> PyResult<Bound<'py, PyAny>> {
    let d = vec_f32(py, d).into_any();
    if cps.is_none() && w.is_none() {
        return Ok(d);
    }
    let mut out = vec![d];
    if let Some(c) = cps {
        let p: Vec<Vec3> = c.iter().map(|c| c.point).collect();
        out.push(vec3s(py, &p)?.into_any());
        let t: Vec<u32> = c.iter().map(|c| c.triangle).collect();
        out.push(PyArray1::from_vec(py, t).into_any());
    }
    if let Some(w) = w {
        out.push(vec_f32(py, w).into_any());
    }
    Ok(PyTuple::new(py, out)?.into_any())
}

/// A mesh prepared for queries: its trees, winding data and orientation repair, built once
/// (`sdfbake.MeshSdf(mesh, sign="fast-winding")`), then queried any number of times, from any
/// number of threads, with `.query(points, closest=False, winding=False)`. Each call returns
/// exactly what `sdfbake.query(mesh, points, sign, ...)` returns, without preparing the mesh
/// again: the way to query one mesh batch after batch (a training loop, a controller's
/// collision checks).
#[pyclass(frozen, module = "sdfbake", name = "MeshSdf")]
pub struct PreparedSdf {
    sdf: Arc<MeshSdf>,
    sign: String,
    prepare_seconds: f64,
}

#[pymethods]
impl PreparedSdf {
    #[new]
    #[pyo3(signature = (mesh, sign = "fast-winding"))]
    fn new(py: Python<'_>, mesh: &Bound<'_, Mesh>, sign: &str) -> PyResult<Self> {
        let method = parse_sign(sign)?;
        let tm = Arc::clone(&mesh.get().mesh);
        let t = Instant::now();
        let sdf = py.allow_threads(|| MeshSdf::new(&tm, method));
        Ok(PreparedSdf {
            sdf: Arc::new(sdf),
            sign: method.name().to_string(),
            prepare_seconds: t.elapsed().as_secs_f64(),
        })
    }

    /// Signed distances at `points` ((n, 3)); with `closest=True` and/or `winding=True` the
    /// same tuple as `sdfbake.query`.
    #[pyo3(signature = (points, *, closest = false, winding = false))]
    fn query<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        closest: bool,
        winding: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let pts = points_arg(py, points, "points")?;
        check_finite(&pts, "query point")?;
        let sdf = &self.sdf;
        let out = py.allow_threads(|| {
            let mut d = vec![0.0f32; pts.len()];
            let mut w = winding.then(|| vec![0.0f32; pts.len()]);
            sdf.query_batch(&pts, &mut d, w.as_deref_mut());
            let cps = closest.then(|| closest_points(sdf, &pts));
            (d, cps, w)
        });
        query_output(py, out)
    }

    /// The sign method's name.
    #[getter]
    fn sign(&self) -> &str {
        &self.sign
    }

    /// Seconds the preparation took.
    #[getter]
    fn prepare_seconds(&self) -> f64 {
        self.prepare_seconds
    }

    /// True when every edge's uses cancel (the winding number is an integer off the surface).
    #[getter]
    fn is_closed(&self) -> bool {
        self.sdf.is_closed()
    }

    fn __repr__(&self) -> String {
        format!(
            "sdfbake.MeshSdf({} triangles, sign={:?}, {})",
            self.sdf.mesh().num_triangles(),
            self.sign,
            if self.sdf.is_closed() {
                "closed"
            } else {
                "open"
            }
        )
    }
}

/// The Python extension module.
#[pymodule]
fn _sdfbake(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Mesh>()?;
    m.add_class::<Grid>()?;
    m.add_class::<PreparedSdf>()?;
    m.add_function(wrap_pyfunction!(load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(load_grid, m)?)?;
    m.add_function(wrap_pyfunction!(bake, m)?)?;
    m.add_function(wrap_pyfunction!(query, m)?)?;
    extra::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
