#!/usr/bin/env python3
"""Same-run dense bakes, whole processes alternated: `sdfbake bake` against pysdf (robust mode)
at the very same sample positions, N pairs per mesh and size, medians and ratios.

usage: pysdf_pairs.py --pysdf-python PY [--sdfbake target/release/sdfbake] [--pairs 3]
                      [--res 128 [--res 256]] MESH.obj [MESH.obj ...]

For each MESH and N: one untimed `sdfbake bake MESH --dims N,N,N -o g.npy` gives the sample
positions (NPY + sidecar); then pairs of whole processes, pysdf first:
  B = PY benches/peers/pysdf_grid.py MESH g.npy   (Python start, OBJ parse, construct, query)
  A = sdfbake bake MESH --dims N,N,N -o a.npy --json   (load, preparation, bake, write)
Both use every core. PY is a venv with numpy and pysdf (see ../shared/peers/README.md). Prints
one Markdown row per mesh and size: medians of both, the ratio pysdf / sdfbake, sdfbake's
sign path and its distance and sign passes (`--json`), and how many samples pysdf signs
differently (pysdf's signs are wrong on open meshes; sdfbake's are the winding number's).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def run(cmd):
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        sys.exit("failed: %s\n%s" % (" ".join(cmd), r.stderr[-800:]))
    return dt, r.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--pysdf-python", required=True)
    ap.add_argument("--sdfbake", default="target/release/sdfbake")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--res", type=int, action="append")
    a = ap.parse_args()
    sizes = a.res or [128]
    d = tempfile.mkdtemp(prefix="pysdf-pairs-")
    print("| mesh | N³ | sdfbake (median) | pysdf robust (median) | ratio | sign path | "
          "distance pass | sign pass | pysdf signs differing |")
    print("|---|---:|---:|---:|---:|---|---:|---:|---:|")
    for mesh in a.meshes:
        name = os.path.basename(mesh)
        for n in sizes:
            dims = "%d,%d,%d" % (n, n, n)
            ref = os.path.join(d, "ref.npy")
            run([a.sdfbake, "bake", mesh, "--dims", dims, "-o", ref, "--format", "npy"])
            ours_cmd = [a.sdfbake, "bake", mesh, "--dims", dims, "-o", os.path.join(d, "a.npy"),
                        "--format", "npy", "--json"]
            peer_cmd = [a.pysdf_python, os.path.join(HERE, "pysdf_grid.py"), mesh, ref]
            ours_t, peer_t, reports, peer = [], [], [], None
            for _ in range(a.pairs):
                t, out = run(peer_cmd)
                peer_t.append(t)
                peer = json.loads(out.strip().splitlines()[-1])
                t, out = run(ours_cmd)
                ours_t.append(t)
                reports.append(json.loads(out))
            rep = min(reports, key=lambda r: r["seconds"])
            mo, mp = statistics.median(ours_t), statistics.median(peer_t)
            print("| %s | %d | %.3f s | %.3f s | %.1fx | %s | %.3f s | %.3f s | %d |"
                  % (name, n, mo, mp, mp / mo, rep.get("sign_path", "?"),
                     rep.get("distance_seconds", float("nan")),
                     rep.get("sign_seconds", float("nan")), peer["sign_disagree"]), flush=True)


if __name__ == "__main__":
    main()
