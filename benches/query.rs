//! Query throughput (issue 3): signed-distance queries per second on 1M random points for
//! sdfbake's `MeshSdf::query_batch` with each sign method, beside the peer crate mesh_to_sdf's
//! point query on the same points in the same run. Run with `cargo bench --bench query`.
//!
//! Cases are `query/<mesh>/<impl>/<points>`. Points are uniform in the mesh's bounding box grown
//! by 10% of its extent on every side, from a fixed seed. Setup (orientation repair, BVH, fast
//! winding moments, pseudo-normals, topology) is timed apart from the queries. The exact winding
//! number costs O(triangles) per point, so `winding` runs on the first 1,000 points only and its
//! rate is extrapolated (labelled so). The peer runs `generate_sdf` with
//! `AccelerationMethod::RtreeBvh`: an R-tree for the nearest triangle and three axis-aligned rays
//! through its BVH with a majority vote for the sign, the most robust of its point-query signs
//! (`Rtree` alone signs by the nearest triangle's normal). Its trees are built inside the call,
//! so its setup is estimated by a one-point call and subtracted.
//!
//! Environment: `SDFBAKE_BENCH_POINTS` (default 1,000,000), `SDFBAKE_BENCH_RUNS` (timed runs of
//! each sdfbake batch, best kept, default 2), `SDFBAKE_BENCH_PEER_RUNS` (the same for the peer,
//! default 1: it takes minutes on the larger mesh), `RAYON_NUM_THREADS`.

mod common;

use common::*;
use glam::Vec3;
use mesh_to_sdf::{AccelerationMethod, Topology as PeerTopology, generate_sdf};
use sdfbake::mesh::Topology;
use sdfbake::mesh::orient::orient_outward;
use sdfbake::query::{
    FastWinding, MeshBvh, MeshSdf, PseudoNormals, SignMethod, closest_point_mesh_brute,
};

const MESHES: &[&str] = &["armadillo.obj", "igea.obj"];
const SEED: u64 = 0x5DFB_A4E0_0003;
const EXACT_POINTS: usize = 1000;

fn mpts(n: usize, secs: f64) -> f64 {
    n as f64 / secs / 1e6
}

fn main() {
    print_header("query bench (issue 3)");
    let Some(dir) = corpus_dir() else { return };
    let n: usize = env_num("SDFBAKE_BENCH_POINTS", 1_000_000);
    let runs: usize = env_num("SDFBAKE_BENCH_RUNS", 2);
    let peer_runs: usize = env_num("SDFBAKE_BENCH_PEER_RUNS", 1);
    println!(
        "{n} points uniform in the 10%-padded bbox, seed {SEED:#x}; sdfbake best of {runs} runs, mesh_to_sdf best of {peer_runs}\n"
    );
    for &name in MESHES {
        let Some(mesh) = load_corpus(&dir, name) else {
            continue;
        };
        let tris = mesh.num_triangles();
        let points = uniform_points(padded_box(mesh.bounds(), 0.1), n, SEED);
        println!("## {name}: {tris} triangles, {n} points");

        // Setup, part by part (what MeshSdf::new does), then whole per method.
        let ms = |s: f64| s * 1e3;
        let (t_orient, (oriented, _)) = timed(|| orient_outward(&mesh));
        let (t_bvh, bvh) = timed(|| MeshBvh::build(&oriented));
        let (t_fast, _fast) = timed(|| FastWinding::build(&bvh));
        let (t_pseudo, _pn) = timed(|| PseudoNormals::build(&oriented));
        let (t_topo, _topo) = timed(|| Topology::compute(&oriented));
        println!(
            "setup/{name}/parts: orientation repair {:.1} ms, BVH {:.1} ms, fast-winding moments {:.1} ms, pseudo-normals {:.1} ms, topology {:.1} ms",
            ms(t_orient),
            ms(t_bvh),
            ms(t_fast),
            ms(t_pseudo),
            ms(t_topo)
        );

        let mut results: Vec<(SignMethod, Vec<f32>)> = Vec::new();
        println!(
            "| case | setup ms | query s | M points/s | note |\n| --- | ---: | ---: | ---: | --- |"
        );
        for method in [
            SignMethod::FastWinding,
            SignMethod::PseudoNormal,
            SignMethod::RayParity,
        ] {
            let (t_setup, sdf) = timed(|| MeshSdf::new(&mesh, method));
            let mut d = vec![0.0f32; n];
            // Warm-up on a slice: page in the tree, spin up the pool.
            sdf.query_batch(&points[..n.min(10_000)], &mut d[..n.min(10_000)], None);
            let (t, ()) = best_of(runs, || sdf.query_batch(&points, &mut d, None));
            println!(
                "| query/{name}/sdfbake-{}/{n} | {:.1} | {t:.3} | {:.2} | |",
                method.name(),
                ms(t_setup),
                mpts(n, t)
            );
            results.push((method, d));
        }
        let m = EXACT_POINTS.min(n);
        let (t_setup, exact) = timed(|| MeshSdf::new(&mesh, SignMethod::Winding));
        let mut d_exact = vec![0.0f32; m];
        let (t, ()) = timed(|| exact.query_batch(&points[..m], &mut d_exact, None));
        println!(
            "| query/{name}/sdfbake-winding/{m} | {:.1} | {t:.3} | {:.4} | extrapolated from {m} points: {:.0} s for {n} |",
            ms(t_setup),
            mpts(m, t),
            t * n as f64 / m as f64
        );

        // The peer: trees built inside each call, so a one-point call estimates its setup.
        let (verts, idx) = to_peer(&mesh);
        let pts: Vec<[f32; 3]> = points.iter().map(|p: &Vec3| p.to_array()).collect();
        let accel = AccelerationMethod::RtreeBvh;
        let (t_peer_setup, _) = best_of(peer_runs.max(3), || {
            generate_sdf(
                &verts,
                PeerTopology::TriangleList(Some(&idx)),
                &pts[..1],
                accel,
            )
        });
        let (t_peer, peer) = best_of(peer_runs, || {
            generate_sdf(&verts, PeerTopology::TriangleList(Some(&idx)), &pts, accel)
        });
        let t_peer_q = (t_peer - t_peer_setup).max(1e-9);
        println!(
            "| query/{name}/mesh_to_sdf-rtree-bvh-raycast/{n} | {:.1} | {t_peer_q:.3} | {:.2} | setup = a one-point call; {:.2} M points/s including it |",
            ms(t_peer_setup),
            mpts(n, t_peer_q),
            mpts(n, t_peer)
        );

        println!(
            "\nagreement with mesh_to_sdf on the {n} points (sign: inside is < 0; distance: max | |a| - |b| |):"
        );
        for (method, d) in &results {
            let (wrong, max_diff) = compare(d, &peer);
            println!(
                "  sdfbake-{} vs mesh_to_sdf: {wrong} sign disagreements ({:.4}%), max |distance difference| {max_diff:.3e}",
                method.name(),
                100.0 * wrong as f64 / n as f64
            );
        }
        // Who is right where the magnitudes differ most: brute-force closest point (every
        // triangle) at the 5 points of largest difference.
        let d_fast = &results[0].1;
        let mut worst: Vec<usize> = (0..n).collect();
        worst.sort_by(|&a, &b| {
            let e = |i: usize| (d_fast[i].abs() - peer[i].abs()).abs();
            e(b).total_cmp(&e(a))
        });
        for &i in worst.iter().take(5) {
            let brute = closest_point_mesh_brute(&mesh, points[i]).distance();
            println!(
                "  point {i}: brute force {brute:.6e}, sdfbake {:.6e}, mesh_to_sdf {:.6e}",
                d_fast[i].abs(),
                peer[i].abs()
            );
        }
        let (w_fast, _) = compare(&results[0].1[..m], &d_exact);
        let (w_peer, _) = compare(&peer[..m], &d_exact);
        println!(
            "  against the exact winding number on the first {m} points: sdfbake-fast-winding {w_fast} sign disagreements, mesh_to_sdf {w_peer}\n"
        );
    }
}
