//! Iso-surface extraction: watertight and manifold on smooth, cut, random and exactly-zero
//! grids (checked with `mesh::topology`, the code `sdfbake info` uses, and a vertex-link
//! check), vertices on the trilinear zero set (the grid's own `sample` as oracle), outward
//! orientation, band == dense, and bit-identical output for 1, 2 and 3 threads.

mod common;

use glam::{UVec3, Vec3};
use sdfbake::bake::{bake_field, bake_mesh, bake_mesh_sparse};
use sdfbake::extract::{ExtractOptions, Extraction, extract_dense, extract_sparse};
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::mesh::{Topology, TriMesh};
use sdfbake::query::{MeshSdf, SignMethod};
use sdfbake::sdf::Sdf;

struct Ball(f32);
impl Sdf for Ball {
    fn distance(&self, p: Vec3) -> f32 {
        p.length() - self.0
    }
}

struct Torus(f32, f32);
impl Sdf for Torus {
    fn distance(&self, p: Vec3) -> f32 {
        Vec3::new(glam::Vec2::new(p.x, p.z).length() - self.0, p.y, 0.0).length() - self.1
    }
}

/// Every vertex's triangles form one cycle around it (no pinched vertex), checked by walking
/// the fan: the edges opposite the vertex must chain into a single loop.
fn vertex_links_are_single_cycles(e: &Extraction) -> bool {
    let n = e.positions.len();
    let mut next: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n];
    for t in &e.triangles {
        for k in 0..3 {
            next[t[k] as usize].push((t[(k + 1) % 3], t[(k + 2) % 3]));
        }
    }
    next.iter().all(|fan| {
        if fan.is_empty() {
            return true;
        }
        let mut cur = fan[0].1;
        let mut steps = 1;
        while cur != fan[0].0 {
            match fan.iter().find(|(a, _)| *a == cur) {
                Some(&(_, b)) => cur = b,
                None => return false,
            }
            steps += 1;
            if steps > fan.len() {
                return false;
            }
        }
        steps == fan.len()
    })
}

/// The closed-surface facts every extraction must have.
fn assert_closed_manifold(e: &Extraction, what: &str) -> Topology {
    assert!(!e.is_empty(), "{what}: no triangles");
    let m = e.to_mesh().unwrap();
    let t = Topology::compute(&m);
    assert!(t.watertight, "{what}: not watertight: {t:?}");
    assert_eq!(t.boundary_edges, 0, "{what}");
    assert_eq!(t.nonmanifold_edges, 0, "{what}");
    assert_eq!(t.misoriented_edges, 0, "{what}");
    assert_eq!(t.zero_area_triangles, 0, "{what}");
    assert_eq!(t.degenerate_index_triangles, 0, "{what}");
    assert_eq!(t.duplicate_triangles, 0, "{what}");
    // Shared vertices: no two positions are equal, so the exact weld changes nothing.
    assert_eq!(t.welded_vertices, m.num_vertices(), "{what}");
    assert!(vertex_links_are_single_cycles(e), "{what}: pinched vertex");
    t
}

fn grid_of(f: &dyn Sdf, lo: f32, hi: f32, n: u32) -> DenseGrid {
    let h = (hi - lo) / (n - 1) as f32;
    let spec = GridSpec::new(Vec3::splat(lo), h, UVec3::splat(n)).unwrap();
    bake_field(f, &spec, None)
}

#[test]
fn sphere_is_one_outward_sphere_on_the_trilinear_zero_set() {
    let g = grid_of(&Ball(0.8), -1.0, 1.0, 33);
    let e = extract_dense(&g, &ExtractOptions::default());
    let t = assert_closed_manifold(&e, "sphere");
    assert_eq!(t.components, 1);
    assert_eq!(t.genus, Some(0));
    assert_eq!(e.cap_vertices, 0);
    let m = e.to_mesh().unwrap();
    // Outward: positive volume close to the ball's.
    let v = m.signed_volume();
    let want = 4.0 / 3.0 * std::f64::consts::PI * 0.8f64.powi(3);
    assert!((v - want).abs() < 0.02 * want, "{v} vs {want}");
    // On the zero set of the grid's trilinear interpolant, to f32 accuracy: |f(p)| within a
    // few units in the last place of the coordinates times the interpolant's slope (<= sqrt 3).
    let ulp = f32::EPSILON * 1.0;
    for &p in &e.positions {
        let f = g.sample(p);
        assert!(f.abs() <= 8.0 * ulp, "vertex {p} has f = {f}");
    }
}

#[test]
fn torus_has_genus_one() {
    let g = grid_of(&Torus(0.6, 0.25), -1.0, 1.0, 40);
    let e = extract_dense(&g, &ExtractOptions::default());
    let t = assert_closed_manifold(&e, "torus");
    assert_eq!(t.components, 1);
    assert_eq!(t.genus, Some(1));
}

#[test]
fn surface_cut_by_the_grid_box_is_closed() {
    // The ball pokes out of the box on every side: caps close it just outside the box.
    let g = grid_of(&Ball(1.2), -1.0, 1.0, 21);
    let e = extract_dense(&g, &ExtractOptions::default());
    let t = assert_closed_manifold(&e, "cut ball");
    assert_eq!(t.components, 1);
    assert!(e.cap_vertices > 0);
    // A grid with every sample inside is a closed box-shaped cap surface.
    let g = grid_of(&Ball(5.0), -1.0, 1.0, 6);
    let e = extract_dense(&g, &ExtractOptions::default());
    assert_closed_manifold(&e, "all inside");
    assert_eq!(e.cap_vertices, e.positions.len());
}

/// SplitMix64, for random grids without a dependency.
fn rng(seed: &mut u64) -> u64 {
    *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[test]
fn random_grids_with_exact_zeros_are_closed_manifolds() {
    // Random signs, many samples exactly at the iso value, tiny magnitudes and infinities:
    // the cases that make marching cubes crack or pinch and naive placement degenerate.
    let mut seed = 17u64;
    for case in 0..60 {
        let dims = UVec3::new(
            2 + (rng(&mut seed) % 9) as u32,
            2 + (rng(&mut seed) % 9) as u32,
            2 + (rng(&mut seed) % 9) as u32,
        );
        let spec = GridSpec::new(Vec3::new(-0.3, 1e3, 7.0), 0.37, dims).unwrap();
        let n = spec.num_samples() as usize;
        let values: Vec<f32> = (0..n)
            .map(|_| match rng(&mut seed) % 10 {
                0..=2 => 0.0,
                3 => -0.0,
                4 => 1e-30,
                5 => -1e-30,
                6 if case % 3 == 0 => f32::INFINITY,
                _ => ((rng(&mut seed) % 2001) as f32 - 1000.0) / 1000.0,
            })
            .collect();
        let g = DenseGrid::new(spec, values).unwrap();
        for iso in [0.0f32, 0.5] {
            let e = extract_dense(
                &g,
                &ExtractOptions {
                    iso,
                    ..Default::default()
                },
            );
            if e.is_empty() {
                continue;
            }
            assert_closed_manifold(&e, &format!("random case {case} iso {iso}"));
        }
    }
}

fn extract_with_threads(g: &DenseGrid, threads: usize) -> Extraction {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| extract_dense(g, &ExtractOptions::default()))
}

#[test]
fn output_is_bit_identical_for_one_two_and_three_threads() {
    let g = grid_of(&Torus(0.6, 0.25), -1.0, 1.0, 70);
    let one = extract_with_threads(&g, 1);
    let bits = |e: &Extraction| {
        (
            e.positions
                .iter()
                .map(|p| p.to_array().map(f32::to_bits))
                .collect::<Vec<_>>(),
            e.triangles.clone(),
        )
    };
    for n in [2, 3] {
        assert_eq!(
            bits(&one),
            bits(&extract_with_threads(&g, n)),
            "{n} threads"
        );
    }
}

fn bunny() -> TriMesh {
    let path = common::data_dir().join("bunny.obj");
    sdfbake::mesh::load(&path).unwrap().0
}

#[test]
fn band_and_dense_extraction_give_the_same_mesh() {
    let m = bunny();
    let sdf = MeshSdf::new(&m, SignMethod::FastWinding);
    let spec = GridSpec::from_bounds_res(m.bounds(), 48, 2.0).unwrap();
    let (dense, _) = bake_mesh(&sdf, &spec, None);
    let (sparse, _) = bake_mesh_sparse(&sdf, &spec, 3.0, None).unwrap();
    assert!(
        sparse.empty_bricks() > 0,
        "the band must leave empty bricks"
    );
    let a = extract_dense(&dense, &ExtractOptions::default());
    let b = extract_sparse(&sparse, &ExtractOptions::default()).unwrap();
    assert_closed_manifold(&a, "bunny dense");
    assert!(b.blocks_visited < a.blocks_visited);
    assert_eq!(a.triangles, b.triangles);
    assert_eq!(
        a.positions
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect::<Vec<_>>(),
        b.positions
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    );
    // The sparse grid's own sample is the oracle for its vertices too.
    let h = spec.voxel_size;
    for &p in &b.positions {
        assert!(sparse.sample(p).abs() <= 1e-5 * h.max(1.0) + 8.0 * f32::EPSILON * 2.0);
    }
    // An iso value outside the band is refused, not cracked.
    assert!(
        extract_sparse(
            &sparse,
            &ExtractOptions {
                iso: 3.0 * h,
                ..Default::default()
            }
        )
        .is_err()
    );
}
