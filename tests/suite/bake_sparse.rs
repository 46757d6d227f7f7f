//! Narrow-band bakes against the dense bake of the same spec: band samples are bit-identical,
//! stored samples that read the clamp (closed meshes, more than a voxel past the band) lie at
//! least that far from the surface, with the dense sign, and their shading estimates are
//! upper bounds close to the distance; every empty brick's sign equals the dense signs of
//! all its samples and its bound never exceeds their distances, and sampling never
//! overestimates distance outside the band.

use crate::common;

use glam::{UVec3, Vec3};
use sdfbake::bake::{bake_mesh, bake_mesh_sparse};
use sdfbake::grid::GridSpec;
use sdfbake::grid::sparse::{BRICK, SparseGrid};
use sdfbake::mesh::TriMesh;
use sdfbake::query::{MeshSdf, SignMethod};

/// The band grid and its stored samples.
fn compare(name: &str, m: &TriMesh, res: u32, band: f32) -> (SparseGrid, u64) {
    compare_counting(name, m, res, band).0
}

/// [`compare`], and how many stored samples read the clamp.
fn compare_counting(name: &str, m: &TriMesh, res: u32, band: f32) -> ((SparseGrid, u64), u64) {
    let sdf = MeshSdf::new(m, SignMethod::FastWinding);
    let spec = GridSpec::from_bounds_res(m.bounds(), res, 2.0).unwrap();
    let (dense, _) = bake_mesh(&sdf, &spec, None);
    let (sparse, stats) = bake_mesh_sparse(&sdf, &spec, band, None).unwrap();
    let h = spec.voxel_size;
    let d = spec.dims;
    let mut band_checked = 0u64;
    let mut clamped = 0u64;
    // Estimate less distance at clamped samples, in voxels.
    let mut over = Vec::new();
    let mut sign_mismatch = Vec::new();
    for k in 0..d.z {
        for j in 0..d.y {
            for i in 0..d.x {
                let want = dense.value_at_index(i, j, k);
                match sparse.stored(i, j, k) {
                    Some(v) if sparse.is_clamped(v) => {
                        // Not searched: the sample is at least the clamp from the surface.
                        assert!(
                            want.abs() >= v.abs() * (1.0 - 1e-6)
                                && want.abs() >= (band + 1.0) * h * 0.999,
                            "{name}: clamped sample [{i},{j},{k}] reads {v}, dense {want}"
                        );
                        assert_eq!(v < 0.0, want < 0.0, "{name}: sign at [{i},{j},{k}]");
                        // Shading's estimate there, where the sample's cell is stored (else
                        // it is the brick centres', as outside the band).
                        let p = spec.position(i, j, k);
                        let x = spec.to_index_space(p);
                        let cell = x
                            .floor()
                            .max(Vec3::ZERO)
                            .as_uvec3()
                            .min(d - UVec3::splat(2));
                        if spec.sample_bounds().contains(p) && sparse.cell_corners(cell).is_some() {
                            let (_, est) = sparse.sample_and_estimate(p);
                            assert!(
                                est * want > 0.0 && est.abs() >= want.abs() * (1.0 - 1e-5),
                                "{name}: estimate {est}, distance {want} at [{i},{j},{k}]"
                            );
                            over.push((est.abs() - want.abs()) / h);
                        }
                        clamped += 1;
                        band_checked += 1;
                    }
                    Some(v) => {
                        assert_eq!(
                            v.to_bits(),
                            want.to_bits(),
                            "{name}: band sample [{i},{j},{k}]"
                        );
                        band_checked += 1;
                    }
                    None => {
                        let b = sparse.empty_bound(i, j, k).unwrap();
                        assert!(
                            want.abs() > band * h,
                            "{name}: sample [{i},{j},{k}] within the band ({want}) but its brick is empty"
                        );
                        assert!(
                            b.abs() <= want.abs(),
                            "{name}: bound {b} above distance {want} at [{i},{j},{k}]"
                        );
                        if (b < 0.0) != (want < 0.0) {
                            sign_mismatch.push((i, j, k));
                        }
                    }
                }
            }
        }
    }
    assert!(
        sign_mismatch.is_empty(),
        "{name}: {} empty-brick samples signed unlike the dense bake, e.g. {:?}",
        sign_mismatch.len(),
        &sign_mismatch[..sign_mismatch.len().min(5)]
    );
    // Every sample within the band is stored.
    assert_eq!(stats.band_cells, band_checked);
    // The range the bake took on the way is the stored values' range, taken afresh.
    let (a, b) = sdfbake::grid::min_max(sparse.brick_values());
    let (c, e) = sdfbake::grid::min_max(sparse.empty_bounds());
    assert_eq!(
        stats.value_range,
        (a.min(c), b.max(e)),
        "{name}: value range"
    );
    if !over.is_empty() {
        // Upper bounds from the samples nearest the surface: within 1.74 voxels (a sample
        // next to the foot of the perpendicular, both within half a cell diagonal) wherever
        // that sample is in a brick near this one; nearly exact typically.
        over.sort_by(f32::total_cmp);
        let (lo, hi) = (over[0], over[over.len() - 1]);
        let median = over[over.len() / 2];
        // Bunny at 128: 0.018 voxels (median), 0.35 (most); scene.gltf at 72: 0.043, 0.44.
        assert!(
            median < 0.1 && hi < 1.74,
            "{name}: estimates at clamped samples {median} (median), {hi} (most) voxels over, \
             {lo} (least)"
        );
    }
    ((sparse, band_checked), clamped)
}

#[test]
fn sparse_bake_matches_dense_on_bundled_meshes() {
    for (name, res) in [
        ("bunny.obj", 128),
        ("torus.obj", 80),
        ("box.obj", 64),
        ("scene.gltf", 72),
    ] {
        let (m, _) = sdfbake::mesh::load(common::data_dir().join(name)).unwrap();
        let ((sparse, band), clamped) = compare_counting(name, &m, res, 3.0);
        if name == "bunny.obj" {
            let total = sparse.spec().num_samples();
            assert!(band < total / 2, "{name}: {band} of {total} samples stored");
            // A closed mesh: its band bake searches no farther than the clamp.
            assert!(
                clamped > band / 4,
                "{name}: {clamped} of {band} stored samples clamped"
            );
        }
    }
}

#[test]
fn sparse_bake_matches_dense_on_corpus_meshes_open_ones_included() {
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    for name in [
        "spot.obj",
        "horse.obj",
        "stanford-bunny.obj",
        "teapot.obj",
        "suzanne.obj",
        "CesiumMilkTruck.glb",
        // Holes as large as the mesh: the band's signs carried from brick corners, or their
        // own winding numbers.
        "beetle.obj",
        "TestScene.gltf",
    ] {
        let (m, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        compare(name, &m, 64, 3.0);
    }
}

/// A ball above an open ground sheet: the caps span the whole sheet, so the band is signed
/// sample by sample, from the bricks' corners where the crossings and the boundary's field
/// decide (away from the sheet's rim), else by each sample's own winding number. Bit for bit
/// the dense bake, with fewer winding numbers than band samples (before, one per sample and
/// corner). Beneath the sheet `w` stays within a few hundredths of 1/2, where nothing but the
/// sample's own winding number decides: about half the band.
#[test]
fn a_sheet_band_carries_signs_from_brick_corners() {
    let n = 24u32;
    let mut positions: Vec<Vec3> = (0..=n)
        .flat_map(|j| {
            (0..=n).map(move |i| {
                Vec3::new(
                    -2.0 + 4.0 * i as f32 / n as f32,
                    -2.0 + 4.0 * j as f32 / n as f32,
                    0.0,
                )
            })
        })
        .collect();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            triangles.push([a, a + 1, a + n + 2]);
            triangles.push([a, a + n + 2, a + n + 1]);
        }
    }
    let ball = sdfbake::mesh::shapes::icosphere(0.6, 3).unwrap();
    let base = positions.len() as u32;
    positions.extend(
        ball.positions()
            .iter()
            .map(|p| *p + Vec3::new(0.3, -0.2, 0.9)),
    );
    triangles.extend(ball.triangles().iter().map(|t| t.map(|v| v + base)));
    let m = TriMesh::new(positions, triangles).unwrap();
    let (sparse, band) = compare("sheet and ball", &m, 96, 3.0);
    let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
    let (_, stats) = bake_mesh_sparse(&sdf, sparse.spec(), 3.0, None).unwrap();
    assert!(
        stats.winding_evaluations < band * 3 / 4,
        "{} winding numbers for {band} band samples",
        stats.winding_evaluations
    );
}

/// An open mesh's band signed through caps over its holes (one winding number per free-space
/// region of a brick instead of one per sample) against the slow twin: the f64 exact winding
/// number of every band sample where it is clear of 1/2, and the dense bake bit for bit.
#[test]
fn open_band_signs_through_caps_equal_the_exact_winding_number() {
    let (m, _) = sdfbake::mesh::load(common::data_dir().join("bunny.obj")).unwrap();
    // Cut a hole in the top: drop the triangles whose centroid is in the upper tenth.
    let b = m.bounds();
    let cut = b.max.y - 0.1 * b.size().y;
    let tris: Vec<[u32; 3]> = (0..m.num_triangles())
        .filter(|&t| m.triangle(t).iter().map(|p| p.y).sum::<f32>() / 3.0 < cut)
        .map(|t| m.triangles()[t])
        .collect();
    assert!(tris.len() < m.num_triangles());
    let open = TriMesh::new(m.positions().to_vec(), tris).unwrap();
    let (sparse, band_samples) = compare("bunny with a hole", &open, 40, 3.0);
    let sdf = MeshSdf::new(&open, SignMethod::FastWinding);
    let spec = *sparse.spec();
    let (_, stats) = bake_mesh_sparse(&sdf, &spec, 3.0, None).unwrap();
    assert!(
        stats.winding_evaluations * 4 < band_samples,
        "{} winding numbers for {band_samples} band samples: the capped path did not run",
        stats.winding_evaluations
    );
    let d = spec.dims;
    let mut checked = 0;
    for k in 0..d.z {
        for j in 0..d.y {
            for i in 0..d.x {
                let Some(v) = sparse.stored(i, j, k) else {
                    continue;
                };
                if v == 0.0 {
                    continue;
                }
                let w = common::winding_f64(&open, spec.position(i, j, k).as_dvec3());
                if (w - 0.5).abs() > 0.02 {
                    assert_eq!(v < 0.0, w > 0.5, "[{i},{j},{k}]: {v} against w = {w}");
                    checked += 1;
                }
            }
        }
    }
    assert!(
        checked > band_samples / 2,
        "{checked} of {band_samples} checked"
    );
}

#[test]
fn sampling_outside_the_band_never_overestimates_and_keeps_the_sign() {
    let (m, _) = sdfbake::mesh::load(common::data_dir().join("bunny.obj")).unwrap();
    let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
    let spec = GridSpec::from_bounds_res(m.bounds(), 64, 2.0).unwrap();
    let (sparse, _) = bake_mesh_sparse(&sdf, &spec, 2.0, None).unwrap();
    let (dense, _) = bake_mesh(&sdf, &spec, None);
    let h = spec.voxel_size;
    let b = spec.sample_bounds();
    let mut scratch = sdfbake::query::QueryScratch::default();
    let mut stack = Vec::new();
    for n in 0..20000u32 {
        // A deterministic scatter over the box (and a little beyond it).
        let f = |a: u32| ((n.wrapping_mul(a) % 10007) as f32 / 10006.0) * 1.1 - 0.05;
        let p = b.min + b.size() * glam::Vec3::new(f(7919), f(104729), f(15485863));
        let v = sparse.sample(p);
        let truth = sdf.closest_point(p, &mut scratch).distance();
        let x = spec
            .to_index_space(p)
            .clamp(glam::Vec3::ZERO, (spec.dims - UVec3::ONE).as_vec3());
        let cell = x.floor().as_uvec3().min(spec.dims - UVec3::splat(2));
        let exact = sparse
            .cell_corners(cell)
            .is_some_and(|c| !c.iter().any(|&x| sparse.is_clamped(x)));
        if exact && b.contains(p) {
            assert_eq!(v.to_bits(), dense.sample(p).to_bits(), "band sample at {p}");
        } else if sparse.cell_corners(cell).is_some() && b.contains(p) {
            // A clamped corner: below the dense interpolant, with its sign.
            let want = dense.sample(p);
            assert!(
                v.abs() <= want.abs() && v * want > 0.0,
                "at {p}: {v}, dense {want}"
            );
        } else {
            assert!(v.abs() <= truth + 1e-6, "at {p}: {v} overestimates {truth}");
            if truth > h {
                let inside = sdf.winding_number(p, &mut stack) > 0.5;
                assert_eq!(v < 0.0, inside, "sign at {p}");
            }
        }
    }
    let _ = BRICK;
}

#[test]
fn conversions_round_trip_the_band() {
    let (m, _) = sdfbake::mesh::load(common::data_dir().join("torus.obj")).unwrap();
    let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
    let spec = GridSpec::from_bounds_res(m.bounds(), 48, 2.0).unwrap();
    let (sparse, _) = bake_mesh_sparse(&sdf, &spec, 3.0, None).unwrap();
    let dense = sparse.to_dense();
    let again = SparseGrid::from_dense(&dense, 3.0).unwrap();
    let d = spec.dims;
    for k in 0..d.z {
        for j in 0..d.y {
            for i in 0..d.x {
                if let Some(v) = sparse.stored(i, j, k) {
                    assert_eq!(again.value_at_index(i, j, k), v);
                }
            }
        }
    }
    assert!(
        bake_mesh_sparse(&sdf, &spec, 1.0, None).is_err(),
        "a band under 2 voxels is refused"
    );
    assert!(bake_mesh_sparse(&MeshSdf::new(&m, SignMethod::RayParity), &spec, 3.0, None).is_err());
}
