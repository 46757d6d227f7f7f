#!/usr/bin/env python3
"""Bake (or sample) every mesh of a folder or a manifest on a Ray cluster, one task per mesh.

    python examples/python/ray_bake.py MESHES_DIR -o OUT [--res 128] [--band 3]
    python examples/python/ray_bake.py list.txt -o OUT --mode sample --n 250000
    python examples/python/ray_bake.py MESHES_DIR -o OUT --address ray://head:10001

Input: a folder (every .obj/.gltf/.glb in it, recursively) or a manifest file with one mesh path
per line (relative paths are relative to the manifest; `#` starts a comment).

Output, in OUT: one NPY per mesh (`bake`: the grid, shape (nz, ny, nx), with its .npy.json
sidecar; `sample`: an (n, 4) float32 array of x, y, z, sdf) and `manifest.jsonl`, one JSON row
per finished mesh: mesh, status ("ok" or "error"), output, dims, seconds, inside_fraction, error.
A row is appended (and flushed to disk) as soon as its task ends, and every NPY is written
atomically, so a killed run resumes: a rerun skips the meshes with an "ok" row whose output
exists, and tries failed meshes again. A mesh that fails (unreadable, invalid, too large)
gets an "error" row; it never stops the run.

Without --address, `ray.init()` starts a local cluster (no dashboard) with --num-cpus CPUs; with
it, the same script runs on a real cluster, whose workers need `sdfbake` installed (for example
`runtime_env={"pip": [...]}` or an image with `pip install ./python`) and the mesh paths
readable. Each task bakes with --threads worker threads and asks Ray for that many CPUs.
"""

import argparse
import hashlib
import json
import os
import pathlib
import sys
import time

MESH_EXT = (".obj", ".gltf", ".glb")


def list_meshes(source):
    """Mesh paths from a folder (recursive, sorted) or a manifest file (in its order)."""
    src = pathlib.Path(source)
    if src.is_dir():
        return sorted(str(p) for p in src.rglob("*") if p.suffix.lower() in MESH_EXT and p.is_file())
    if src.is_file():
        out = []
        for line in src.read_text().splitlines():
            line = line.split("#", 1)[0].strip()
            if line:
                p = pathlib.Path(line)
                out.append(str(p if p.is_absolute() else src.parent / p))
        return out
    raise SystemExit(f"ray_bake: error: {source}: no such folder or manifest")


def output_name(mesh, mode):
    """A stable, collision-free output file name: stem plus a hash of the full path."""
    h = hashlib.sha1(os.path.abspath(mesh).encode()).hexdigest()[:10]
    return f"{pathlib.Path(mesh).stem}-{h}.{'npy' if mode == 'bake' else 'samples.npy'}"


def read_done(manifest):
    """Meshes with an "ok" row whose output still exists (the rows of a killed run count)."""
    done = {}
    if manifest.is_file():
        for line in manifest.read_text().splitlines():
            try:
                row = json.loads(line)
            except ValueError:
                continue  # a row cut short by a kill
            if row.get("status") == "ok" and pathlib.Path(row.get("output", "")).is_file():
                done[row["mesh"]] = row
    return done


def process_mesh(mesh, out_path, opts):
    """One task: load, bake or sample, save atomically; returns the manifest row. Never raises
    for a bad mesh: the error becomes the row."""
    import numpy as np

    import sdfbake

    t0 = time.perf_counter()
    row = {"mesh": mesh, "output": out_path, "mode": opts["mode"]}
    try:
        m = sdfbake.load_mesh(mesh)
        if opts["mode"] == "bake":
            g = sdfbake.bake(m, res=opts["res"], band=opts["band"], sign=opts["sign"], threads=opts["threads"])
            g.save(out_path)
            values = g.to_dense().values if g.is_sparse else g.values
            row.update(dims=list(g.dims), inside_fraction=float(np.mean(values < 0)))
        else:
            p, d = sdfbake.sample_near_surface(m, opts["n"], seed=opts["seed"], sign=opts["sign"])
            tmp = out_path + ".tmp.npy"
            np.save(tmp, np.concatenate([p, d[:, None]], axis=1))
            os.replace(tmp, out_path)
            row.update(dims=[int(p.shape[0]), 4], inside_fraction=float(np.mean(d < 0)))
        row.update(status="ok", error=None)
    except Exception as e:  # noqa: BLE001 - every failure is reported in the row
        row.update(status="error", error=f"{type(e).__name__}: {e}", dims=None, inside_fraction=None)
    row["seconds"] = time.perf_counter() - t0
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("input", help="folder of meshes, or a manifest file with one mesh path per line")
    ap.add_argument("-o", "--output", required=True, help="output folder (NPY files + manifest.jsonl)")
    ap.add_argument("--mode", choices=("bake", "sample"), default="bake")
    ap.add_argument("--res", type=int, default=128, help="bake: samples along the longest axis")
    ap.add_argument("--band", type=float, default=None, help="bake: narrow band of this many voxels")
    ap.add_argument("--n", type=int, default=250_000, help="sample: points per mesh (DeepSDF protocol)")
    ap.add_argument("--seed", type=int, default=0, help="sample: seed")
    ap.add_argument("--sign", default="fast-winding")
    ap.add_argument("--threads", type=int, default=1, help="worker threads (and Ray CPUs) per task")
    ap.add_argument("--address", default=None, help="Ray cluster address (default: start a local one)")
    ap.add_argument("--num-cpus", type=int, default=None, help="local cluster CPUs (default: all)")
    ap.add_argument("--max-in-flight", type=int, default=0, help="tasks submitted at once (0: all)")
    args = ap.parse_args(argv)

    try:
        import ray
    except ImportError:
        raise SystemExit("ray_bake: error: needs the Python package `ray` (pip install ray)")

    out = pathlib.Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / "manifest.jsonl"
    meshes = list_meshes(args.input)
    done = read_done(manifest)
    todo = [m for m in meshes if m not in done]
    print(f"ray_bake: {len(meshes)} meshes, {len(meshes) - len(todo)} already done, {len(todo)} to do", flush=True)
    if not todo:
        print(json.dumps({"meshes": len(meshes), "skipped": len(meshes), "ok": 0, "failed": 0}))
        return 0

    if args.address:
        ray.init(address=args.address)
    else:
        ray.init(num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    opts = {k: getattr(args, k) for k in ("mode", "res", "band", "n", "seed", "sign", "threads")}
    task = ray.remote(num_cpus=args.threads)(process_mesh)

    pending, queue = {}, list(todo)
    limit = args.max_in_flight or len(queue)
    ok = failed = 0
    t0 = time.perf_counter()
    with open(manifest, "a", encoding="utf-8") as mf:
        while queue or pending:
            while queue and len(pending) < limit:
                m = queue.pop(0)
                pending[task.remote(m, str(out / output_name(m, args.mode)), opts)] = m
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                m = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except Exception as e:  # noqa: BLE001 - a crashed worker is one failed mesh
                    row = {"mesh": m, "status": "error", "output": None, "dims": None, "seconds": None,
                           "inside_fraction": None, "error": f"task failed: {type(e).__name__}: {e}"}
                mf.write(json.dumps(row) + "\n")
                mf.flush()
                os.fsync(mf.fileno())
                if row["status"] == "ok":
                    ok += 1
                else:
                    failed += 1
                    print(f"ray_bake: FAILED {m}: {row['error']}", file=sys.stderr, flush=True)
    summary = {"meshes": len(meshes), "skipped": len(meshes) - len(todo), "ok": ok, "failed": failed,
               "seconds": time.perf_counter() - t0}
    print(json.dumps(summary), flush=True)
    ray.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
