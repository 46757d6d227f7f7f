#!/usr/bin/env python3
"""Same-run comparison of iso-surface extraction: `sdfbake mesh` against scikit-image's
`marching_cubes` (Lewiner) on the same grid (the NPY `sdfbake bake` writes), whole processes
(start-up, loading the grid, extraction, writing a binary PLY), alternated A B A B; then the
surface error of both outputs against the source mesh with the same measure
(`examples/surface_error.rs`: seeded area-uniform samples, exact closest points both ways).

Usage (from the checkout, after `cargo build --release --examples` and a venv with
scikit-image and numpy):
    python3 benches/peers/extract_same_run.py --python .venv-extract/bin/python \
        --mesh data/bunny.obj --res 256 --pairs 5
Prints one line per pair and two medians: the extraction step alone (the `marching_cubes` call
against `extract_seconds` of `sdfbake mesh --json`, each tool's own timer around the same work:
grid in memory to triangles in memory) and whole processes, as ratios skimage / sdfbake.
`sdfbake mesh` also checks the topology of what it wrote (watertight, genus), in the whole
process time; scikit-image checks nothing.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

SKIMAGE_RUNNER = r'''
import json, sys, time
import numpy as np
from skimage.measure import marching_cubes
t0 = time.perf_counter()
grid, out = sys.argv[1], sys.argv[2]
meta = json.load(open(grid + ".json"))
a = np.load(grid)  # shape (nz, ny, nx): arr[k, j, i] is sample [i, j, k]
t1 = time.perf_counter()
verts, faces, _, _ = marching_cubes(a, level=0.0)
t2 = time.perf_counter()
# Index (k, j, i) -> world origin + h * (i, j, k); faces reversed so normals point outward
# (skimage orders them for the gradient 'descent' direction, i.e. towards lower values).
h = meta["voxel_size"]
world = (np.asarray(meta["origin"], dtype=np.float64) + h * verts[:, ::-1]).astype(np.float32)
faces = faces[:, ::-1].astype(np.int32)
if out.endswith(".ply"):
    with open(out, "wb") as f:
        f.write(("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\n"
                 "property float y\nproperty float z\nelement face %d\n"
                 "property list uchar int vertex_indices\nend_header\n"
                 % (len(world), len(faces))).encode())
        f.write(world.astype("<f4").tobytes())
        rec = np.empty(len(faces), dtype=[("n", "u1"), ("v", "<i4", 3)])
        rec["n"] = 3
        rec["v"] = faces
        f.write(rec.tobytes())
else:
    with open(out, "w") as f:
        for p in world:
            f.write("v %r %r %r\n" % (float(p[0]), float(p[1]), float(p[2])))
        for t in faces + 1:
            f.write("f %d %d %d\n" % tuple(t))
t3 = time.perf_counter()
print(json.dumps({"triangles": int(len(faces)), "vertices": int(len(world)),
                  "load_s": t1 - t0, "extract_s": t2 - t1, "write_s": t3 - t2}))
'''

# OpenVDB (Debian's python3-openvdb): the same samples as a .vdb (`sdfbake convert`, every
# sample an active voxel, voxel centres on the samples), volumeToMesh at iso 0, adaptivity 0.
OPENVDB_RUNNER = r'''
import json, sys, time
import numpy as np
import pyopenvdb as vdb
t0 = time.perf_counter()
src, out = sys.argv[1], sys.argv[2]
grid = vdb.read(src, vdb.readAllGridMetadata(src)[0].name)
t1 = time.perf_counter()
points, tris, quads = grid.convertToPolygons(isovalue=0.0, adaptivity=0.0)
t2 = time.perf_counter()
faces = np.concatenate([tris.reshape(-1, 3),
                        quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.int32)
points = points.astype("<f4")
with open(out, "wb") as f:
    f.write(("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\n"
             "property float y\nproperty float z\nelement face %d\n"
             "property list uchar int vertex_indices\nend_header\n"
             % (len(points), len(faces))).encode())
    f.write(points.tobytes())
    rec = np.empty(len(faces), dtype=[("n", "u1"), ("v", "<i4", 3)])
    rec["n"] = 3
    rec["v"] = faces
    f.write(rec.tobytes())
t3 = time.perf_counter()
print(json.dumps({"triangles": int(len(faces)), "quads": int(len(quads)),
                  "vertices": int(len(points)), "load_s": t1 - t0, "extract_s": t2 - t1,
                  "write_s": t3 - t2}))
'''


def wall(cmd):
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        sys.exit("failed: %s\n%s" % (" ".join(cmd), r.stderr))
    return dt, r.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sdfbake", default="target/release/sdfbake")
    ap.add_argument("--example", default="target/release/examples/surface_error")
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--mesh", default="data/bunny.obj")
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--openvdb-python", default=None,
                    help="a python with pyopenvdb (Debian: /usr/bin/python3 after apt-get "
                         "install python3-openvdb): adds OpenVDB's convertToPolygons")
    ap.add_argument("--threads", type=int, default=None,
                    help="sdfbake's --threads (default: every core; scikit-image uses one)")
    a = ap.parse_args()
    d = tempfile.mkdtemp(prefix="extract-same-run-")
    grid = os.path.join(d, "grid.npy")
    wall([a.sdfbake, "bake", a.mesh, "-o", grid, "--res", str(a.res)])
    runner = os.path.join(d, "skimage_mc.py")
    open(runner, "w").write(SKIMAGE_RUNNER)
    ours_cmd = [a.sdfbake, "mesh", grid, "-o", os.path.join(d, "ours.ply"), "--json"]
    if a.threads:
        ours_cmd += ["--threads", str(a.threads)]
    peer_cmd = [a.python, runner, grid, os.path.join(d, "skimage.ply")]
    wall(ours_cmd)  # warm the page cache for both
    wall(peer_cmd)
    peer_t, ours_t, step_ratios = alternate(
        peer_cmd, ours_cmd, a.pairs,
        lambda t, p: "skimage %.3f s (marching_cubes %.3f s, %d tris)"
        % (t, p["extract_s"], p["triangles"]))
    ratios = [p / o for p, o in zip(peer_t, ours_t)]
    # Surface error of both outputs against the source, same measure, same seed.
    wall([a.sdfbake, "mesh", grid, "-o", os.path.join(d, "ours.obj")])
    wall([a.python, runner, grid, os.path.join(d, "skimage.obj")])
    for name in ["ours", "skimage"]:
        surface_error(a, os.path.join(d, name + ".obj"), name)
    if a.openvdb_python:
        vdb_grid = os.path.join(d, "grid.vdb")
        wall([a.sdfbake, "convert", grid, "-o", vdb_grid])
        vrunner = os.path.join(d, "openvdb_mesh.py")
        open(vrunner, "w").write(OPENVDB_RUNNER)
        vdb_cmd = [a.openvdb_python, vrunner, vdb_grid, os.path.join(d, "openvdb.ply")]
        wall(vdb_cmd)
        v_t, o_t, v_step = alternate(
            vdb_cmd, ours_cmd, a.pairs,
            lambda t, v: "OpenVDB %.3f s (convertToPolygons %.3f s, %d tris from %d quads)"
            % (t, v["extract_s"], v["triangles"], v["quads"]))
        v_ratios = [v / o for v, o in zip(v_t, o_t)]
        surface_error(a, os.path.join(d, "openvdb.ply"), "openvdb")
        print("OpenVDB median extraction step (convertToPolygons / extract_seconds): ratio %.2f; "
              "whole process: OpenVDB %.3f s, sdfbake %.3f s, ratio %.2f"
              % (statistics.median(v_step), statistics.median(v_t), statistics.median(o_t),
                 statistics.median(v_ratios)))
    print("median extraction step (marching_cubes call / sdfbake extract_seconds): ratio %.2f "
          "(per-pair %s)" % (statistics.median(step_ratios),
                             ", ".join("%.2f" % r for r in step_ratios)))
    print("median whole-process: skimage %.3f s, sdfbake %.3f s, ratio (skimage/sdfbake) %.2f "
          "(per-pair %s)" % (statistics.median(peer_t), statistics.median(ours_t),
                             statistics.median(ratios), ", ".join("%.2f" % r for r in ratios)))


def alternate(peer_cmd, ours_cmd, pairs, describe):
    """`pairs` pairs of whole processes, the peer first; prints each pair (`describe(seconds,
    peer json)` names the peer's side) and returns the peer's and sdfbake's wall times and the
    extraction-step ratios (peer `extract_s` over sdfbake's `extract_seconds`)."""
    peer_t, ours_t, step = [], [], []
    for i in range(pairs):
        t_peer, out_peer = wall(peer_cmd)
        t_ours, out_ours = wall(ours_cmd)
        peer, ours = json.loads(out_peer), json.loads(out_ours)
        peer_t.append(t_peer)
        ours_t.append(t_ours)
        step.append(peer["extract_s"] / ours["extract_seconds"])
        print("pair %d: %s | sdfbake %.3f s (extract %.3f s, %d tris) | ratio %.2f"
              % (i + 1, describe(t_peer, peer), t_ours, ours["extract_seconds"],
                 ours["triangles"], t_peer / t_ours))
    return peer_t, ours_t, step


def surface_error(a, path, name):
    """Prints the surface error of the mesh at `path` against the source mesh."""
    _, out = wall([a.example, path, a.mesh, str(a.samples)])
    e = json.loads(out)["surface_error"]
    print("%-8s surface error vs %s: Chamfer %.3e, Hausdorff %.3e, normal consistency %.5f"
          % (name, a.mesh, e["chamfer"], e["hausdorff"], e["normal_consistency"]))


if __name__ == "__main__":
    main()
