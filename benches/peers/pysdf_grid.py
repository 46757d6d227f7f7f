#!/usr/bin/env python3
"""pysdf (robust mode) at the sample positions of an sdfbake NPY grid, as one whole process.

usage: pysdf_grid.py MESH GRID.npy   (GRID.npy.json: the sidecar `sdfbake bake --format npy` writes)
MESH: an OBJ (parsed here), or a glTF `.glb`/`.gltf` scene, flattened to world space by trimesh
(`trimesh.load(MESH, force="mesh")`, what a pysdf user would do; needs trimesh in the venv).
For alternating whole-process timings against `sdfbake bake` (BENCHMARKS.md, *Same-run bakes*).
Prints one JSON line: construct and query seconds, and sign disagreements with the grid.
"""
import json, sys, time
import numpy as np, pysdf
mesh, out = sys.argv[1], sys.argv[2]
spec = json.load(open(out + '.json')); nx, ny, nz = spec['dims']
o = np.array(spec['origin'], np.float32); h = np.float32(spec['voxel_size'])
if mesh.lower().endswith(('.glb', '.gltf')):
    import trimesh
    tm = trimesh.load(mesh, force='mesh', process=False)
    v = np.asarray(tm.vertices, np.float32); f = np.asarray(tm.faces, np.uint32)
else:
    vs, fs = [], []
    for l in open(mesh, 'rb'):
        t = l.split()
        if not t: continue
        if t[0] == b'v': vs.append([float(x) for x in t[1:4]])
        elif t[0] == b'f':
            idx = [int(x.split(b'/')[0]) for x in t[1:]]
            idx = [i - 1 if i > 0 else len(vs) + i for i in idx]
            fs += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    v = np.array(vs, np.float32); f = np.array(fs, np.uint32)
k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing='ij')
p = (o + h * np.stack([i, j, k], -1).reshape(-1, 3).astype(np.float32)).astype(np.float32)
t0 = time.perf_counter(); s = pysdf.SDF(v, f); t1 = time.perf_counter(); d = s(p); t2 = time.perf_counter()
ours = np.load(out).reshape(-1)
far = np.abs(ours) > 1e-3 * float(h)
dis = int(np.sum((np.sign(-d) != np.sign(ours)) & far))  # pysdf: positive inside
print(json.dumps({'construct_s': t1 - t0, 'query_s': t2 - t1, 'sign_disagree': dis, 'cells': int(p.shape[0])}))
