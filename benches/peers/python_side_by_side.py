#!/usr/bin/env python3
"""sdfbake against the Python SDF peers, one process, the very same points.

    python benches/peers/python_side_by_side.py [--points 200000] [--rounds 2] [MESH ...]

Peers (each optional: a missing one is reported and skipped): pysdf (robust mode), libigl
`signed_distance` with the fast winding number, Open3D `RaycastingScene.compute_signed_distance`,
NVIDIA Warp on the CPU (`mesh_query_point_sign_winding_number`), mesh_to_sdf (`mesh_to_sdf` at
the same points, and `sample_sdf_near_surface` against `sdfbake.sample_near_surface`).

For each mesh, the points are half uniform in the bounding box padded by 10% and half within
about 1% of the diagonal of the surface (area-uniform surface points plus Gaussian noise),
from a fixed seed. Each figure is the whole library call, preparation included (BVH, winding
data, scene build): points per second, best of --rounds rounds, peers alternated within a round.
Wrong signs are counted against the exact generalized winding number (sdfbake `sign="winding"`,
Jacobson et al. 2013), ignoring points within 1e-6 of the diagonal of the surface. The mesh is
first moved to the unit sphere (what mesh_to_sdf does itself), so every library sees one frame.

Install (a venv of its own): pip install numpy libigl open3d-cpu warp-lang mesh-to-sdf trimesh
scikit-image; CPATH=/usr/include/eigen3 pip install pysdf (needs Debian libeigen3-dev); Open3D
needs Debian libusb-1.0-0; and the package: pip install ./python.
"""

import argparse
import json
import os
import pathlib
import time
from importlib.metadata import version

os.environ.setdefault("OMP_NUM_THREADS", str(os.cpu_count() or 2))
os.environ.setdefault("IGL_NUM_THREADS", str(os.cpu_count() or 2))
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402

import sdfbake  # noqa: E402

CORPUS = pathlib.Path(__file__).resolve().parents[3] / "shared" / "meshes"
# mesh_to_sdf's surface point cloud: 1M points instead of its default 10M (ten times less work
# for it, and coarser distances; on a shared 2-core machine the default takes minutes a call).
M2S_CLOUD = int(os.environ.get("M2S_CLOUD", "1000000"))
DEFAULT = ["armadillo.obj", "stanford-bunny.obj", "2CylinderEngine.glb"]


def points_for(V, F, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = V.min(0), V.max(0)
    ext = hi - lo
    diag = float(np.linalg.norm(ext))
    u = lo - 0.1 * ext + rng.random((n // 2, 3)) * 1.2 * ext
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    t = rng.choice(len(F), size=n - n // 2, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(len(t)))[:, None], rng.random(len(t))[:, None]
    s = (1 - r1) * a[t] + r1 * (1 - r2) * b[t] + r1 * r2 * c[t]
    s += rng.normal(scale=0.01 * diag, size=s.shape)
    return np.concatenate([u, s]).astype(np.float32), diag


def peers(V, F, mesh):
    """name -> callable(points float32 (n,3)) -> signed distances, negative inside."""
    out = {
        "sdfbake.query (fast-winding)": lambda P: sdfbake.query(mesh, P),
        "sdfbake.query (winding, exact)": lambda P: sdfbake.query(mesh, P, "winding"),
    }
    V32, F32 = V.astype(np.float32), F.astype(np.uint32)
    try:
        from pysdf import SDF

        out[f"pysdf {version('pysdf')} (robust)"] = lambda P: -SDF(V32, F32)(P)  # positive inside
    except ImportError as e:
        print(f"skip pysdf: {e}")
    try:
        import igl

        Vd, Fi = V.astype(np.float64), F.astype(np.int64)
        st = igl.SIGNED_DISTANCE_TYPE_FAST_WINDING_NUMBER

        def run_igl(P):
            r = igl.signed_distance(P.astype(np.float64), Vd, Fi, sign_type=st)
            return np.asarray(r[0])

        out[f"libigl {version('libigl')} (fast winding)"] = run_igl
    except ImportError as e:
        print(f"skip libigl: {e}")
    try:
        import open3d as o3d

        def run_o3d(P):
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.core.Tensor(V32), o3d.core.Tensor(F32))
            return scene.compute_signed_distance(o3d.core.Tensor(P), nthreads=os.cpu_count() or 2).numpy()

        out[f"Open3D {o3d.__version__} (RaycastingScene)"] = run_o3d
    except (ImportError, OSError) as e:
        print(f"skip open3d: {e}")
    try:
        import warp as wp

        wp.config.quiet = True
        wp.init()

        @wp.kernel
        def wn_kernel(mesh: wp.uint64, pts: wp.array(dtype=wp.vec3), out: wp.array(dtype=float)):
            tid = wp.tid()
            p = pts[tid]
            q = wp.mesh_query_point_sign_winding_number(mesh, p, 1.0e6, 2.0, 0.5)
            d = float(1.0e6)
            if q.result:
                c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
                d = wp.length(p - c) * q.sign
            out[tid] = d

        def run_warp(P):
            m = wp.Mesh(points=wp.array(V32, dtype=wp.vec3, device="cpu"),
                        indices=wp.array(F32.reshape(-1).astype(np.int32), dtype=int, device="cpu"))
            pts = wp.array(P, dtype=wp.vec3, device="cpu")
            res = wp.zeros(len(P), dtype=float, device="cpu")
            wp.launch(wn_kernel, dim=len(P), inputs=[m.id, pts, res], device="cpu")
            wp.synchronize()
            return res.numpy()

        # Compile the kernel outside the timed calls (Warp caches it on disk).
        run_warp(np.zeros((16, 3), np.float32))
        out[f"Warp {wp.config.version} CPU (winding number)"] = run_warp
    except Exception as e:  # noqa: BLE001
        print(f"skip warp: {e}")
    try:
        import mesh_to_sdf
        import trimesh

        tm = trimesh.Trimesh(V, F, process=False)

        def run_m2s(P):
            return mesh_to_sdf.mesh_to_sdf(tm, P, surface_point_method="sample", sign_method="normal",
                                           sample_point_count=M2S_CLOUD)

        out[f"mesh_to_sdf {version('mesh-to-sdf')} (sample, normal, {M2S_CLOUD // 10**6}M cloud)"] = run_m2s
    except Exception as e:  # noqa: BLE001
        print(f"skip mesh_to_sdf: {e}")
    return out


def prepared_peers(V, F, mesh):
    """name -> (prepare() -> state, query(state, points) -> signed distances): the libraries
    whose API builds its acceleration structure once and queries it batch after batch."""
    V32, F32 = V.astype(np.float32), F.astype(np.uint32)
    out = {"sdfbake.MeshSdf (fast-winding)": (lambda: sdfbake.MeshSdf(mesh), lambda s, P: s.query(P))}
    try:
        from pysdf import SDF

        out[f"pysdf {version('pysdf')} (robust)"] = (lambda: SDF(V32, F32), lambda s, P: -s(P))
    except ImportError as e:
        print(f"skip pysdf: {e}")
    try:
        import open3d as o3d

        def prep_o3d():
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.core.Tensor(V32), o3d.core.Tensor(F32))
            return scene

        out[f"Open3D {o3d.__version__} (RaycastingScene)"] = (
            prep_o3d,
            lambda s, P: s.compute_signed_distance(o3d.core.Tensor(P), nthreads=os.cpu_count() or 2).numpy(),
        )
    except (ImportError, OSError) as e:
        print(f"skip open3d: {e}")
    return out


def timed(f, *a):
    t0 = time.perf_counter()
    r = f(*a)
    return time.perf_counter() - t0, r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("meshes", nargs="*", default=DEFAULT)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--samples", type=int, default=100_000, help="near-surface samples (sample_sdf_near_surface)")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--bake-res", type=int, default=64, help="dense bake: samples along the longest axis")
    ap.add_argument("--json", help="also write the results here")
    ap.add_argument("--peers", help="comma-separated substrings: time only the peers whose name "
                    "contains one (e.g. 'fast-winding,Open3D,pysdf')")
    ap.add_argument("--queries-only", action="store_true",
                    help="skip the dense-bake and sample-generation rows")
    ap.add_argument("--prepared", action="store_true",
                    help="also time the query alone on a structure prepared once (sdfbake.MeshSdf, "
                         "pysdf.SDF, Open3D's scene), the preparation given in the row's name")
    ap.add_argument("--truth-points", type=int,
                    help="count wrong signs on this many of the points (a fixed random subset) "
                         "instead of all: the exact winding number is O(points x triangles)")
    ap.add_argument("--no-truth", action="store_true",
                    help="skip the exact winding numbers (minutes on open meshes: O(points x "
                         "triangles)); the wrong-signs column is then empty")
    args = ap.parse_args()
    results = []
    for name in args.meshes:
        path = pathlib.Path(name) if os.path.exists(name) else CORPUS / name
        m0 = sdfbake.load_mesh(path)
        V = m0.vertices.astype(np.float64)
        lo, hi = V.min(0), V.max(0)
        V = V - 0.5 * (lo + hi)
        V /= np.linalg.norm(V, axis=1).max()
        F = m0.triangles.astype(np.int64)
        mesh = sdfbake.Mesh(V, F)
        P, diag = points_for(V, F, args.points, seed=1)
        # Wrong signs are counted on `sub` (all the points, or a fixed random subset).
        sub = np.arange(len(P))
        if args.truth_points and args.truth_points < len(P):
            sub = np.sort(np.random.default_rng(2).choice(len(P), args.truth_points, replace=False))
        truth = None if args.no_truth else sdfbake.query(mesh, P[sub], "winding")
        # mesh_to_sdf-style near-surface samples use the float32 mesh every peer sees.
        counted = None if truth is None else np.abs(truth) > 1e-6 * diag
        fns = peers(V, F, mesh)
        if args.peers:
            keep = args.peers.split(",")
            fns = {k: f for k, f in fns.items() if any(w in k for w in keep)}
        best = {k: float("inf") for k in fns}
        wrong = {}
        for rnd in range(args.rounds):
            for k, f in fns.items():
                if rnd > 0 and k.startswith("mesh_to_sdf"):
                    continue  # one round: about 100 s a call, dominated by its 10M-point cloud
                try:
                    s, d = timed(f, P)
                except Exception as e:  # noqa: BLE001
                    print(f"{name}: {k} failed: {e}")
                    best[k] = float("nan")
                    continue
                best[k] = min(best[k], s)
                d = np.asarray(d, dtype=np.float64).reshape(-1)[sub]
                if truth is not None:
                    wrong[k] = int(np.sum((np.signbit(d) != np.signbit(truth)) & counted))
        info = m0.info()  # topology of the file as loaded
        for k in fns:
            results.append({"mesh": path.name, "triangles": info["triangles"], "watertight": info["watertight"],
                            "boundary_edges": info["boundary_edges"], "peer": k, "points": len(P),
                            "seconds": best[k], "points_per_second": len(P) / best[k],
                            "wrong_signs": wrong.get(k), "truth_points": len(sub)})
        if args.prepared:
            pre = prepared_peers(V, F, mesh)
            if args.peers:
                pre = {k: f for k, f in pre.items() if any(w in k for w in args.peers.split(","))}
            states = {}
            for k, (prep, _) in pre.items():
                t, states[k] = timed(prep)
                best[k + " prepared"] = (float("inf"), t)
            for rnd in range(args.rounds):
                for k, (_, q) in pre.items():
                    s_, d = timed(q, states[k], P)
                    best[k + " prepared"] = (min(best[k + " prepared"][0], s_), best[k + " prepared"][1])
                    d = np.asarray(d, dtype=np.float64).reshape(-1)[sub]
                    if truth is not None:
                        wrong[k + " prepared"] = int(np.sum((np.signbit(d) != np.signbit(truth)) & counted))
            for k in pre:
                q_s, p_s = best[k + " prepared"]
                results.append({"mesh": path.name, "triangles": info["triangles"], "watertight": info["watertight"],
                                "boundary_edges": info["boundary_edges"],
                                "peer": f"{k}, query alone (prepared once in {p_s:.3f} s)", "points": len(P),
                                "seconds": q_s, "points_per_second": len(P) / q_s,
                                "wrong_signs": wrong.get(k + " prepared"), "truth_points": len(sub)})
            del states
        if args.queries_only:
            continue
        # A dense bake: sdfbake.bake against peers asked for the very same grid positions.
        grid = sdfbake.bake(mesh, res=args.bake_res)
        nx, ny, nz = grid.dims
        k_, j_, i_ = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
        G = (np.array(grid.origin, np.float64) + grid.voxel_size * np.stack([i_, j_, k_], -1).reshape(-1, 3)).astype(np.float32)
        gtruth = sdfbake.query(mesh, G, "winding")
        gc = np.abs(gtruth) > 1e-6 * diag
        bakers = {f"sdfbake.bake res={args.bake_res}": lambda: sdfbake.bake(mesh, res=args.bake_res).values.reshape(-1)}
        for k, f in fns.items():
            if k.startswith(("pysdf", "Open3D", "Warp")):
                bakers[k + " at the grid's points"] = (lambda f=f: f(G))
        for k, f in bakers.items():
            s = float("inf")
            for _ in range(args.rounds):
                t, d = timed(f)
                s = min(s, t)
            w = int(np.sum((np.signbit(np.asarray(d, np.float64)) != np.signbit(gtruth)) & gc))
            results.append({"mesh": path.name, "triangles": info["triangles"], "watertight": info["watertight"],
                            "boundary_edges": info["boundary_edges"], "peer": k, "points": len(G),
                            "seconds": s, "points_per_second": len(G) / s, "wrong_signs": w})
        # Sample generation, DeepSDF protocol: sdfbake vs mesh_to_sdf.sample_sdf_near_surface.
        try:
            import mesh_to_sdf
            import trimesh

            tm = trimesh.Trimesh(V, F, process=False)
            gen = {
                "sdfbake.sample_near_surface": lambda: sdfbake.sample_near_surface(mesh, args.samples, seed=0),
                "mesh_to_sdf.sample_sdf_near_surface": lambda: mesh_to_sdf.sample_sdf_near_surface(
                    tm, number_of_points=args.samples, surface_point_method="sample", sign_method="normal",
                    sample_point_count=M2S_CLOUD),
            }
            for k, f in gen.items():
                s = float("inf")
                for _ in range(1 if k.startswith("mesh_to_sdf") else args.rounds):
                    t, (p, d) = timed(f)
                    s = min(s, t)
                p = np.asarray(p, dtype=np.float32)
                tr = sdfbake.query(mesh, p, "winding")
                c = np.abs(tr) > 1e-6 * diag
                w = int(np.sum((np.signbit(np.asarray(d, np.float64)) != np.signbit(tr)) & c))
                results.append({"mesh": path.name, "triangles": info["triangles"], "watertight": info["watertight"],
                                "boundary_edges": info["boundary_edges"], "peer": k, "points": len(p),
                                "seconds": s, "points_per_second": len(p) / s, "wrong_signs": w})
        except ImportError as e:
            print(f"skip sample generation: {e}")
    if args.truth_points:
        print(f"wrong signs of the queries: counted on {args.truth_points} of the points (a fixed random subset)")
    print("| mesh | peer | points | seconds | M points/s | wrong signs |")
    print("|---|---|---:|---:|---:|---:|")
    for r in results:
        print(f"| {r['mesh']} ({r['triangles']} tris{', closed' if r['watertight'] else ', open'}) | {r['peer']} | "
              f"{r['points']} | {r['seconds']:.3f} | {r['points_per_second'] / 1e6:.3f} | "
              f"{'-' if r['wrong_signs'] is None else r['wrong_signs']} |")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
