//! What the Python package offers beyond the library's front door, built from public library
//! parts: the `info` report as JSON, DeepSDF-style near-surface samples, `render` to an RGB
//! array and `evaluate` to a dict. `mesh_info`, `render` and `evaluate` follow `sdfbake info`,
//! `sdfbake render` and `sdfbake eval` step for step with those commands' defaults, so the
//! Python results equal the CLI's (the tests check it).

use std::f64::consts::TAU;
use std::sync::Arc;

use glam::Vec3;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use serde_json::json;

use sdfbake::measure::reference::{self, Reference};
use sdfbake::measure::rng::SplitMix64;
use sdfbake::measure::{ErrorConfig, grid_error, measure_box};
use sdfbake::mesh::{LoadReport, Topology};
use sdfbake::query::{MeshSdf, SignMethod, SignOptions};
use sdfbake::render::{self, Aov, Camera, Field, ShadeConfig, Shadows};
use sdfbake::sdf::scenes::SceneView;
use sdfbake::{Aabb, Error, TriMesh};

use crate::{Grid, Mesh, json_to_py, py_err, vec_f32};

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sample_near_surface, m)?)?;
    m.add_function(wrap_pyfunction!(render_rgb, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    Ok(())
}

/// The fields of `sdfbake info --json`, for a loaded mesh (with its load report) or one built
/// from arrays (`file` null, `format` "array").
pub(crate) fn mesh_info(
    m: &TriMesh,
    source: Option<&(String, LoadReport, f64)>,
) -> serde_json::Value {
    let array_report = LoadReport {
        format: "array".into(),
        primitives: m.num_triangles(),
        polygons_triangulated: 0,
        instances: 0,
        skipped_primitives: 0,
        notes: Vec::new(),
    };
    let (file, report, load_seconds) = match source {
        Some((p, r, s)) => (Some(p.as_str()), r, *s),
        None => (None, &array_report, 0.0),
    };
    sdfbake::mesh::topology::info_json(m, &Topology::compute(m), file, report, load_seconds)
}

/// A standard normal variate by the Box-Muller transform (Box and Muller 1958), from two
/// uniforms of the seeded stream.
fn gaussian(rng: &mut SplitMix64) -> f64 {
    let u1 = 1.0 - rng.next_f64(); // (0, 1]: ln is finite
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
}

/// The DeepSDF sample protocol (Park et al. 2019, "DeepSDF", Sec. 5 and its preprocessing code):
/// points drawn area-uniformly on the surface, each perturbed once by every Gaussian scale in
/// `sigmas`, plus a `uniform_fraction` of points uniform in the bounding cube of the mesh's
/// bounding sphere. Scales are relative to the bounding-sphere radius R (half the bounding
/// box's diagonal), the unit DeepSDF and mesh_to_sdf normalise meshes to. Deterministic: one
/// SplitMix64 stream seeded by `seed` draws everything in order.
pub(crate) fn near_surface_points(
    mesh: &TriMesh,
    n: usize,
    sigmas: &[f64],
    uniform_fraction: f64,
    seed: u64,
) -> Vec<Vec3> {
    let n_uniform = ((n as f64) * uniform_fraction).round() as usize;
    let n_surface = n - n_uniform.min(n);
    let tris = mesh.triangles();
    // Cumulative areas for area-weighted triangle choice (inverse transform on the CDF).
    let mut cdf = Vec::with_capacity(tris.len());
    let mut total = 0.0f64;
    for t in 0..tris.len() {
        let [a, b, c] = mesh.triangle(t);
        total += 0.5 * f64::from((b - a).cross(c - a).length());
        cdf.push(total);
    }
    let b = mesh.bounds();
    let centre = b.center();
    let radius = 0.5 * b.diagonal();
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::with_capacity(n);
    let k = sigmas.len().max(1);
    let mut surface = Vec3::ZERO;
    for j in 0..n_surface {
        if j % k == 0 {
            let u = rng.next_f64() * total;
            let t = cdf.partition_point(|&c| c <= u).min(tris.len() - 1);
            let [p0, p1, p2] = mesh.triangle(t);
            // Uniform on a triangle: Osada et al. 2002, "Shape distributions", Eq. 1.
            let r1 = rng.next_f64().sqrt();
            let r2 = rng.next_f64();
            let (wa, wb, wc) = (1.0 - r1, r1 * (1.0 - r2), r1 * r2);
            surface = p0 * wa as f32 + p1 * wb as f32 + p2 * wc as f32;
        }
        let s = sigmas.get(j % k).copied().unwrap_or(0.0) * f64::from(radius);
        let d = Vec3::new(
            (gaussian(&mut rng) * s) as f32,
            (gaussian(&mut rng) * s) as f32,
            (gaussian(&mut rng) * s) as f32,
        );
        out.push(surface + d);
    }
    let cube = Aabb::new(centre - Vec3::splat(radius), centre + Vec3::splat(radius));
    for _ in n_surface..n {
        out.push(rng.point_in(&cube));
    }
    out
}

/// Samples for learning a signed distance function, the DeepSDF way: returns (points (n, 3)
/// float32, sdf (n,) float32), the signed distances exact in magnitude and signed by `sign`.
///
/// `sigmas` are the Gaussian perturbation scales, as fractions of the bounding-sphere radius;
/// `uniform_fraction` of the points are uniform in the bounding cube of that sphere. The
/// defaults are DeepSDF's: variances 0.005 and 0.0005 (sigmas 0.0707 and 0.0224) and 3/50 of
/// the points uniform. The same seed gives the same points and values on every machine.
#[pyfunction]
#[pyo3(signature = (mesh, n, *, sigmas = vec![0.005f64.sqrt(), 0.0005f64.sqrt()],
    uniform_fraction = 0.06, seed = 0, sign = "fast-winding"))]
fn sample_near_surface<'py>(
    py: Python<'py>,
    mesh: &Bound<'py, Mesh>,
    n: usize,
    sigmas: Vec<f64>,
    uniform_fraction: f64,
    seed: u64,
    sign: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<f32>>)> {
    let method: SignMethod = sign.parse().map_err(py_err)?;
    if sigmas.is_empty() || sigmas.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
        return Err(py_err(Error::InvalidArgument(format!(
            "sigmas {sigmas:?}: give at least one finite, non-negative scale"
        ))));
    }
    if !(0.0..=1.0).contains(&uniform_fraction) {
        return Err(py_err(Error::InvalidArgument(format!(
            "uniform_fraction {uniform_fraction}: must be in [0, 1]"
        ))));
    }
    // Points, distances and the Morton order of the batch query: about 24 bytes a point.
    sdfbake::memory::check(
        (n as u64).saturating_mul(24),
        None,
        &format!("sample_near_surface of {n} points"),
        "ask for fewer points per call",
    )
    .map_err(py_err)?;
    let tm: &TriMesh = &mesh.get().mesh;
    if tm.surface_area() <= 0.0 && n > 0 {
        return Err(py_err(Error::InvalidArgument(
            "the mesh has no surface area to sample".into(),
        )));
    }
    let (pts, d) = py.allow_threads(|| {
        let pts = near_surface_points(tm, n, &sigmas, uniform_fraction, seed);
        let mut d = vec![0.0f32; pts.len()];
        let options = SignOptions {
            method,
            ..Default::default()
        };
        MeshSdf::prepare_and_query(tm, options, &pts, &mut d, None);
        (pts, d)
    });
    let flat: Vec<f32> = pts.iter().flat_map(|p| p.to_array()).collect();
    let p = PyArray1::from_vec(py, flat)
        .reshape([pts.len(), 3])?
        .into_any();
    Ok((p, vec_f32(py, d)))
}

/// The field a render or an evaluation reads: a grid as it is, or a mesh baked on the fly the
/// way `sdfbake render MESH` does (dense, `res` samples on the longest axis, 2 voxels of
/// padding, fast-winding signs).
fn field_of(py: Python<'_>, obj: &Bound<'_, PyAny>, res: u32) -> PyResult<Field> {
    if let Ok(g) = obj.downcast::<Grid>() {
        let grid = g.get().grid.clone();
        return Ok(match grid {
            sdfbake::Grid::Dense(d) => Field::Grid(Box::new(d)),
            sdfbake::Grid::Sparse(s) => Field::Grid(Box::new(s)),
        });
    }
    if let Ok(m) = obj.downcast::<Mesh>() {
        let tm: &TriMesh = &m.get().mesh;
        let baked = py
            .allow_threads(|| sdfbake::bake(tm, &sdfbake::BakeOptions::res(res)))
            .map_err(py_err)?;
        return Ok(match baked.grid {
            sdfbake::Grid::Dense(d) => Field::Grid(Box::new(d)),
            sdfbake::Grid::Sparse(s) => Field::Grid(Box::new(s)),
        });
    }
    Err(pyo3::exceptions::PyTypeError::new_err(
        "invalid argument: render expects an sdfbake.Grid or an sdfbake.Mesh",
    ))
}

/// Renders a grid or a mesh to an (h, w, 3) uint8 array: what `sdfbake render INPUT -o x.png`
/// writes with the same options.
#[pyfunction]
#[pyo3(signature = (field, size = (512, 512), method = "sphere", *, eye = None, target = None,
    up = None, fov = None, aov = "shaded", shadows = "soft", ao = true, max_steps = 256,
    relaxation = 1.6, res = 128))]
#[allow(clippy::too_many_arguments)]
fn render_rgb<'py>(
    py: Python<'py>,
    field: &Bound<'py, PyAny>,
    size: (u32, u32),
    method: &str,
    eye: Option<[f32; 3]>,
    target: Option<[f32; 3]>,
    up: Option<[f32; 3]>,
    fov: Option<f32>,
    aov: &str,
    shadows: &str,
    ao: bool,
    max_steps: u32,
    relaxation: f32,
    res: u32,
) -> PyResult<Bound<'py, PyAny>> {
    let (w, h) = size;
    // The CLI's own limits (sdfbake render --size).
    const MAX_SIDE: u32 = 16384;
    const MAX_PIXELS: u64 = 1 << 26;
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE || u64::from(w) * u64::from(h) > MAX_PIXELS
    {
        return Err(py_err(Error::TooLarge(format!(
            "size {w}x{h}: each side must be 1 to {MAX_SIDE} and the image at most {MAX_PIXELS} pixels"
        ))));
    }
    let method = match method {
        "sphere" => sdfbake::march::Method::Sphere,
        "enhanced" => sdfbake::march::Method::Enhanced,
        "dda" => sdfbake::march::Method::Dda,
        m => {
            return Err(py_err(Error::InvalidArgument(format!(
                "unknown method '{m}' (expected sphere, enhanced or dda)"
            ))));
        }
    };
    let aov = match aov {
        "shaded" => Aov::Shaded,
        "normal" => Aov::Normal,
        "depth" => Aov::Depth,
        "steps" => Aov::Steps,
        a => {
            return Err(py_err(Error::InvalidArgument(format!(
                "unknown aov '{a}' (expected shaded, normal, depth or steps)"
            ))));
        }
    };
    let shadows = match shadows {
        "none" => Shadows::None,
        "hard" => Shadows::Hard,
        "soft" => Shadows::Soft { k: 12.0 },
        s => {
            return Err(py_err(Error::InvalidArgument(format!(
                "unknown shadows '{s}' (expected none, hard or soft)"
            ))));
        }
    };
    let f = field_of(py, field, res)?;
    let base = f.default_view().unwrap_or(SceneView {
        eye: Vec3::new(0.0, 0.0, -5.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_degrees: 40.0,
    });
    let eye = eye.map_or(base.eye, Vec3::from);
    let target = target.map_or(base.target, Vec3::from);
    let up = up.map_or(base.up, Vec3::from);
    let camera =
        Camera::pinhole(eye, target, up, fov.unwrap_or(base.fov_degrees)).map_err(py_err)?;
    let mut march = f.march_config(eye);
    march.max_steps = max_steps;
    march.relaxation = relaxation;
    march.validate().map_err(py_err)?;
    let rgb = py
        .allow_threads(|| -> sdfbake::Result<Vec<u8>> {
            let shading = (aov == Aov::Shaded).then(|| {
                let mut s = ShadeConfig::headlight(
                    camera.right,
                    camera.up,
                    camera.forward,
                    f.scale(),
                    f.normal_h(),
                );
                s.shadows = shadows;
                s.ambient_occlusion = ao;
                s
            });
            let normals = (aov == Aov::Normal).then(|| f.normal_h());
            let marcher = f.marcher(method)?;
            let cfg = render::RenderConfig {
                width: w,
                height: h,
                march,
                shading,
                normals,
            };
            let frame = render::render(&marcher, &camera, &cfg);
            Ok(render::image::to_rgb8(&frame, aov))
        })
        .map_err(py_err)?;
    Ok(PyArray1::from_vec(py, rgb)
        .reshape([h as usize, w as usize, 3])?
        .into_any())
}

/// Error of a grid against a reference (an `sdfbake.Mesh`, exact distance, or "scene:NAME"):
/// near-surface, uniform and on-surface sample sets, as `sdfbake eval --json` reports them.
#[pyfunction]
#[pyo3(signature = (grid, reference, *, samples = 20000, band = 2.0, seed = 1))]
fn evaluate<'py>(
    py: Python<'py>,
    grid: &Bound<'py, Grid>,
    reference: &Bound<'py, PyAny>,
    samples: usize,
    band: f32,
    seed: u64,
) -> PyResult<Bound<'py, PyAny>> {
    sdfbake::memory::check(
        (samples as u64).saturating_mul(3 * 128),
        None,
        &format!("--samples {samples} (three sample sets)"),
        "use fewer --samples",
    )
    .map_err(py_err)?;
    let r = if let Ok(name) = reference.extract::<String>() {
        let scene = name.strip_prefix("scene:").unwrap_or(&name).to_string();
        reference::scene(&scene).ok_or_else(|| {
            PyValueError::new_err(format!(
                "invalid argument: unknown or unbounded scene '{name}'; scenes that can be measured: {}",
                reference::scene_names()
                    .iter()
                    .map(|n| format!("scene:{n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?
    } else if let Ok(m) = reference.downcast::<Mesh>() {
        let m = m.get();
        let name = m
            .source
            .as_ref()
            .map(|(p, _, _)| p.clone())
            .unwrap_or_else(|| "<memory>".into());
        let tm: &TriMesh = &m.mesh;
        let sdf = py.allow_threads(|| Arc::new(MeshSdf::new(tm, SignMethod::FastWinding)));
        Reference::mesh_sdf(name, sdf)
    } else {
        return Err(pyo3::exceptions::PyTypeError::new_err(
            "invalid argument: reference must be an sdfbake.Mesh or 'scene:NAME'",
        ));
    };
    let g = grid.get();
    let v = py
        .allow_threads(|| evaluate_json(&g.grid, &g.meta.source, &r, samples, band, seed))
        .map_err(py_err)?;
    json_to_py(py, &v)
}

/// `sdfbake eval`'s three sample sets and statistics, as its JSON: the library's one error
/// computation (`measure::evaluation::grid_error`), which `eval`, `demo` and `sweep` share.
fn evaluate_json(
    grid: &sdfbake::Grid,
    name: &str,
    r: &Reference,
    samples: usize,
    band_voxels: f32,
    seed: u64,
) -> sdfbake::Result<serde_json::Value> {
    let spec = grid.spec();
    if measure_box(r, spec).is_empty() {
        return Err(Error::InvalidArgument(format!(
            "{name}: the grid's box does not overlap the reference {}",
            r.name
        )));
    }
    if !(band_voxels > 0.0 && band_voxels.is_finite()) || samples == 0 {
        return Err(Error::InvalidArgument(
            "band must be a positive number of voxels and samples at least 1".into(),
        ));
    }
    let cfg = ErrorConfig {
        samples,
        band_voxels,
        seed,
        gradient: true,
    };
    let ev = grid_error(grid.as_sdf(), spec, r, &cfg, None);
    if ev.near.count == 0 {
        return Err(Error::InvalidArgument(format!(
            "{name}: no point within {band_voxels} voxels of the surface of {} lies in the grid; is it the grid of that shape?",
            r.name
        )));
    }
    Ok(json!({
        "source": name,
        "reference": r.name,
        "reference_kind": r.kind,
        "dims": spec.dims.to_array(),
        "voxel_size": spec.voxel_size,
        "band": ev.band,
        "band_voxels": band_voxels,
        "seed": seed,
        "near": ev.near,
        "uniform": ev.uniform,
        "surface": ev.surface,
        "near_sign_flips": ev.near_flips,
        "uniform_sign_flips": ev.uniform_flips,
    }))
}
