//! The band contract: a narrow-band grid never reports a surface the dense grid of the same
//! spec does not have. Band and dense are rendered with every marcher (sphere, enhanced, DDA),
//! shaded (shadow and occlusion rays), from the default camera, and compared pixel by pixel:
//! no false hits and almost no shading differences. A band hit the dense render misses, or
//! has more than two voxels farther, is a *false hit* when the dense grid has no surface there
//! (its own field at the band's hit point is not below the marcher's hit threshold), and
//! *depth off* when it has (the dense march met the same surface elsewhere, or stepped past it
//! on a grazing ray). Also: no sample read outside the band falls below the band half-width.
//!
//! CI runs small resolutions on the meshes that broke (open scans, thin sheets, multi-part CAD,
//! sparse band bricks); `corpus_at_256_band_3` (ignored by default, run with
//! `cargo test --release --test band_contract -- --ignored --nocapture`) checks the issue's
//! bar on every corpus mesh at 256.

use crate::common;

use glam::{UVec3, Vec3};
use sdfbake::bake::{bake_mesh, bake_mesh_sparse};
use sdfbake::grid::sparse::SparseGrid;
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::march::Method;
use sdfbake::mesh::TriMesh;
use sdfbake::query::{MeshSdf, SignMethod};
use sdfbake::render::{Field, render_view};
use sdfbake::sdf::Sdf;

/// Per-method comparison of a band render against the dense render.
#[derive(Debug, Default, Clone, Copy)]
struct Diff {
    dense_hits: u64,
    band_hits: u64,
    /// Band hits where the dense grid has no surface: its own field, at the band's hit point,
    /// is not below the marcher's hit threshold there.
    false_hits: u64,
    /// Band hits the dense render misses or has more than two voxels farther, at a point where
    /// the dense grid's field is below the hit threshold too: the same surface, met by a
    /// different step sequence (grazing rays; the sign jump across an open mesh's hole).
    depth_off: u64,
    missed: u64,
    shade_off: u64,
}

fn bake_both(m: &TriMesh, res: u32, band: f32) -> (DenseGrid, SparseGrid) {
    let sdf = MeshSdf::new(m, SignMethod::FastWinding);
    let spec = GridSpec::from_bounds_res(m.bounds(), res, 2.0).unwrap();
    let (dense, _) = bake_mesh(&sdf, &spec, None);
    let (sparse, _) = bake_mesh_sparse(&sdf, &spec, band, None).unwrap();
    (dense, sparse)
}

fn compare_renders(dense: DenseGrid, sparse: SparseGrid, size: u32) -> Vec<(Method, Diff)> {
    let h = dense.spec().voxel_size;
    let df = Field::Grid(Box::new(dense));
    let bf = Field::Grid(Box::new(sparse));
    let view = df.default_view().unwrap();
    [Method::Sphere, Method::Enhanced, Method::Dda]
        .into_iter()
        .map(|method| {
            let (a, camera) = render_view(&df, view, size, size, method, true).unwrap();
            let (b, _) = render_view(&bf, view, size, size, method, true).unwrap();
            let march = df.march_config(view.eye);
            let lipschitz = df.sdf().lipschitz();
            let mut d = Diff::default();
            for n in 0..a.traces.len() {
                let (ta, tb) = (a.traces[n], b.traces[n]);
                d.dense_hits += u64::from(ta.is_hit());
                d.band_hits += u64::from(tb.is_hit());
                if tb.is_hit() && (!ta.is_hit() || tb.t < ta.t - 2.0 * h) {
                    let (i, j) = (n as u32 % size, n as u32 / size);
                    let p = camera.pixel_ray(i, j, size, size).at(tb.t);
                    // Where the band stopped, would a dense marcher stop too?
                    if df.sdf().distance(p) / lipschitz < march.eps_at(tb.t) {
                        d.depth_off += 1;
                    } else {
                        d.false_hits += 1;
                    }
                }
                if ta.is_hit() && !tb.is_hit() {
                    d.missed += 1;
                }
                if ta.is_hit() || tb.is_hit() {
                    let e = (a.shaded[n] - b.shaded[n]).abs().max_element();
                    d.shade_off += u64::from(e > 0.05);
                }
            }
            (method, d)
        })
        .collect()
}

/// Every sample the band grid gives outside its stored cells is at least the band half-width
/// (in magnitude) and signed like the dense grid; checked on the lattice and at points between.
fn check_floor(name: &str, dense: &DenseGrid, sparse: &SparseGrid) {
    let spec = *dense.spec();
    let h = spec.voxel_size;
    let floor = sparse.band() * h * 0.999;
    let d = spec.dims;
    for k in 0..d.z {
        for j in 0..d.y {
            for i in 0..d.x {
                if sparse.stored(i, j, k).is_none() {
                    let v = sparse.value_at_index(i, j, k);
                    let want = dense.value_at_index(i, j, k);
                    assert!(
                        v.abs() >= floor && v.abs() <= want.abs() && v.signum() == want.signum(),
                        "{name}: empty sample [{i},{j},{k}] reads {v}, dense {want}, floor {floor}"
                    );
                }
            }
        }
    }
    // Points between samples, deterministic and spread over the box.
    let size = (d - UVec3::ONE).as_vec3();
    for n in 0..20000u32 {
        let u = Vec3::new(
            (n.wrapping_mul(2654435761) % 10007) as f32 / 10006.0,
            (n.wrapping_mul(40503) % 9973) as f32 / 9972.0,
            (n.wrapping_mul(97) % 9967) as f32 / 9966.0,
        ) * size;
        let cell = u.floor().as_uvec3().min(d - UVec3::splat(2));
        if sparse.cell_corners(cell).is_some() {
            continue;
        }
        let p = spec.origin + u * h;
        let v = sparse.distance(p);
        let exact_lo = dense.distance(p);
        // Every empty corner reads at least the floor, so p reads at least the floor less its
        // distance to the nearest empty corner: half a cell diagonal when all corners are
        // empty, a whole one when some are stored.
        let all_empty = (0..8u32).all(|n| {
            let s = cell + UVec3::new(n & 1, (n >> 1) & 1, (n >> 2) & 1);
            sparse.stored(s.x, s.y, s.z).is_none()
        });
        let reach = if all_empty { 0.5 } else { 1.0 };
        let least = sparse.floor() - reach * 3f32.sqrt() * h;
        assert!(
            v.abs() >= least * (1.0 - 1e-4),
            "{name}: between samples at {p} reads {v}, below {least}"
        );
        assert!(
            v.signum() == exact_lo.signum() || exact_lo.abs() < h,
            "{name}: sign at {p}: band {v}, dense {exact_lo}"
        );
    }
}

fn check_mesh(name: &str, res: u32, size: u32) -> Vec<(Method, Diff)> {
    let dir = common::corpus_dir().expect("corpus");
    let (m, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
    let (dense, sparse) = bake_both(&m, res, 3.0);
    check_floor(name, &dense, &sparse);
    compare_renders(dense, sparse, size)
}

/// No false hits, no lost hits, and at most `shade_permille` of the hits shaded differently.
/// (The bar is 5 per mille; soft shadows and occlusion sample the field up to a tenth
/// of the scene away from the surface, where a band grid has only lower bounds, so today's
/// figure is higher: see BENCHMARKS.md, "Narrow band against dense".)
fn assert_bar(name: &str, res: u32, diffs: &[(Method, Diff)], shade_permille: u64) {
    for (method, d) in diffs {
        assert_eq!(
            (d.false_hits, d.depth_off, d.missed),
            (0, 0, 0),
            "{name} at {res}, {method:?}: false, displaced or lost hits {d:?}"
        );
        assert!(
            d.shade_off * 1000 <= d.dense_hits.max(1) * shade_permille,
            "{name} at {res}, {method:?}: {} of {} shaded pixels off by > 0.05 ({d:?})",
            d.shade_off,
            d.dense_hits
        );
    }
}

#[test]
fn band_renders_like_dense_on_the_meshes_that_broke() {
    if common::corpus_dir().is_none() {
        return;
    }
    // Open scan, open multi-part, cracked CAD, CAD hierarchy with thin parts (sparse bricks).
    for (name, res) in [
        ("stanford-bunny.obj", 96),
        ("teapot.obj", 96),
        ("featuretype.obj", 96),
        ("2CylinderEngine.glb", 96),
        ("CesiumMilkTruck.glb", 96),
    ] {
        let diffs = check_mesh(name, res, 128);
        eprintln!("{name} at {res}: {diffs:?}");
        assert_bar(name, res, &diffs, 5);
    }
}

#[test]
fn a_thin_sheet_has_no_ghost_surfaces() {
    // A single open quad: the band is two thin slabs of bricks, everything else is empty.
    let p = vec![
        [-1.0, 0.0, -1.0],
        [1.0, 0.0, -1.0],
        [1.0, 0.02, 1.0],
        [-1.0, 0.02, 1.0],
    ];
    let m = TriMesh::new(
        p.into_iter().map(Vec3::from).collect(),
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    let (dense, sparse) = bake_both(&m, 64, 3.0);
    check_floor("sheet", &dense, &sparse);
    let diffs = compare_renders(dense, sparse, 128);
    assert_bar("sheet", 64, &diffs, 5);
}

/// The bar on the whole corpus at 256 (band 3), for every method: asserts 0 false
/// hits and under 0.5% of the hits shaded more than 0.05 off, and prints the table. About 40 s
/// in release mode on 2 cores; `SDFBAKE_BAND_MESHES=a.obj,b.glb` picks meshes.
#[test]
#[ignore = "minutes: run with --release -- --ignored --nocapture"]
fn corpus_at_256_band_3() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let n = e.ok()?.file_name().into_string().ok()?;
            let ext = n.rsplit('.').next()?.to_ascii_lowercase();
            matches!(ext.as_str(), "obj" | "glb" | "gltf").then_some(n)
        })
        .collect();
    names.sort();
    // SDFBAKE_BAND_MESHES=a.obj,b.glb restricts the run to those meshes.
    if let Ok(only) = std::env::var("SDFBAKE_BAND_MESHES") {
        names.retain(|n| only.split(',').any(|o| o == n));
    }
    let mut failures = Vec::new();
    eprintln!(
        "| mesh | method | dense hits | band hits | false hits | depth off | missed | shaded off > 0.05 |"
    );
    eprintln!("|---|---|---:|---:|---:|---:|---:|---:|");
    for name in &names {
        let Ok((m, _)) = sdfbake::mesh::load(dir.join(name)) else {
            continue;
        };
        let (dense, sparse) = bake_both(&m, 256, 3.0);
        let diffs = compare_renders(dense, sparse, 256);
        for (method, d) in &diffs {
            eprintln!(
                "| {name} | {method:?} | {} | {} | {} | {} | {} | {} ({:.3}%) |",
                d.dense_hits,
                d.band_hits,
                d.false_hits,
                d.depth_off,
                d.missed,
                d.shade_off,
                100.0 * d.shade_off as f64 / d.dense_hits.max(1) as f64
            );
            // The bar: no false hits, and under 0.5% of the hits shaded more than
            // 0.05 off.
            if d.false_hits > 0 || d.shade_off as f64 >= 0.005 * d.dense_hits.max(1) as f64 {
                failures.push(format!("{name} {method:?}: {d:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
