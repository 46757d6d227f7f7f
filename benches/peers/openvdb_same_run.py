#!/usr/bin/python3
"""sdfbake's narrow band against OpenVDB's, in the same run, on the same mesh and voxel size.

usage: /usr/bin/python3 benches/peers/openvdb_same_run.py SDFBAKE MESH.obj RES [RES...]
       [--pairs N] [--half-width W] [--samples K]

For each RES: `SDFBAKE bake MESH --res RES --band W -o band.sdfb` gives the voxel size h; then
N alternating pairs of whole processes (OpenVDB first, then sdfbake):
  OpenVDB: /usr/bin/python3 -c <createLevelSetFromPolygons(points, triangles, transform=
           createLinearTransform(voxelSize=h), halfWidth=W)> (OBJ parsing and import count)
  sdfbake: SDFBAKE bake MESH --res RES --band W -o band.sdfb
Whole-process wall time and peak memory (ru_maxrss from wait4) of each, and their ratio per pair.
Then (untimed) both grids are written as .vdb (sdfbake: `bake -o band.vdb`), read back with
pyopenvdb, and the active voxels nearest K random points within the band of the surface are
checked against the exact signed distance at their centres from `SDFBAKE query --sign winding`
(exact closest point, exact winding-number sign): error of |value| against |exact| in voxels,
and sign disagreements. Needs Debian's python3-openvdb and numpy for /usr/bin/python3.
Prints a Markdown table.
"""
import json, os, statistics, subprocess, sys, tempfile, time
import numpy as np

OPENVDB = r'''
import sys, time
import numpy as np
import pyopenvdb as vdb
mesh, h, hw = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
vs, fs = [], []
for line in open(mesh, 'rb'):
    t = line.split()
    if not t:
        continue
    if t[0] == b'v':
        vs.append([float(x) for x in t[1:4]])
    elif t[0] == b'f':
        idx = [int(x.split(b'/')[0]) for x in t[1:]]
        idx = [i - 1 if i > 0 else len(vs) + i for i in idx]
        fs += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
v = np.array(vs, np.float32)
f = np.array(fs, np.int32)
g = vdb.FloatGrid.createLevelSetFromPolygons(v, triangles=f,
    transform=vdb.createLinearTransform(voxelSize=h), halfWidth=hw)
print(g.activeVoxelCount())
if len(sys.argv) > 4:
    vdb.write(sys.argv[4], grids=[g])
'''


def run(cmd):
    """Wall seconds, peak RSS in MiB, stdout of one whole process."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    out = p.stdout.read()
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    dt = time.perf_counter() - t
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{err.decode()}")
    return dt, ru.ru_maxrss / 1024.0, out.decode()


def load_obj(path):
    vs, fs = [], []
    for line in open(path, 'rb'):
        t = line.split()
        if not t:
            continue
        if t[0] == b'v':
            vs.append([float(x) for x in t[1:4]])
        elif t[0] == b'f':
            idx = [int(x.split(b'/')[0]) for x in t[1:]]
            idx = [i - 1 if i > 0 else len(vs) + i for i in idx]
            fs += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    return np.array(vs, np.float64), np.array(fs, np.int64)


def near_surface(v, f, k, reach, rng):
    """K points: uniform on the surface (by area), moved up to `reach` in a random direction."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    t = rng.choice(len(f), size=k, p=area / area.sum())
    r1, r2 = rng.random(k), rng.random(k)
    s = np.sqrt(r1)
    p = (1 - s)[:, None] * a[t] + (s * (1 - r2))[:, None] * b[t] + (s * r2)[:, None] * c[t]
    d = rng.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return p + d * (rng.random(k) * reach)[:, None]


def active_sample(path, probes):
    """The active voxels nearest the probe points (one per probe, duplicates dropped): world
    positions of their centres, values, and the grid's active voxel count. O(probes), so it
    scales to 1024^3 bands."""
    import pyopenvdb as vdb
    g = vdb.readAll(path)[0][0]
    acc = g.getConstAccessor()
    xf = g.transform
    seen, pts, vals = set(), [], []
    for q in probes:
        ijk = xf.worldToIndexCellCentered(tuple(q))
        if ijk in seen:
            continue
        seen.add(ijk)
        value, on = acc.probeValue(ijk)
        if on:
            pts.append(xf.indexToWorld(ijk))
            vals.append(value)
    return np.array(pts, np.float64), np.array(vals, np.float64), g.activeVoxelCount()


def exact(sdfbake, mesh, pts, tmp):
    p = os.path.join(tmp, 'pts.npy')
    o = os.path.join(tmp, 'exact.npy')
    np.save(p, pts.astype(np.float64))
    subprocess.run([sdfbake, 'query', mesh, '--points', p, '-o', o, '--sign', 'winding'],
                   check=True, stdout=subprocess.DEVNULL)
    return np.load(o).astype(np.float64)


def errors(vals, ex, h):
    e = np.abs(np.abs(vals) - np.abs(ex)) / h
    sign = np.mean(np.sign(vals) != np.sign(ex)) * 100
    return e.mean(), e.max(), sign


def main():
    args = sys.argv[1:]
    opts = {'--pairs': 3, '--half-width': 3.0, '--samples': 20000}
    pos = []
    i = 0
    while i < len(args):
        if args[i] in opts:
            opts[args[i]] = type(opts[args[i]])(args[i + 1])
            i += 2
        else:
            pos.append(args[i])
            i += 1
    sdfbake, mesh, res = pos[0], pos[1], [int(r) for r in pos[2:]]
    hw, pairs, k = opts['--half-width'], opts['--pairs'], opts['--samples']
    rng = np.random.default_rng(12)
    name = os.path.basename(mesh)
    verts, tris = load_obj(mesh)
    print(f'load: {os.getloadavg()}', file=sys.stderr)
    rows = []
    print_header()
    with tempfile.TemporaryDirectory() as tmp:
        for n in res:
            band = os.path.join(tmp, 'band.sdfb')
            sb = [sdfbake, 'bake', mesh, '--res', str(n), '--band', str(hw), '-o', band, '--json']
            _, _, out = run(sb)
            h = json.loads(out.strip().splitlines()[-1])['voxel_size']
            ov = ['/usr/bin/python3', '-c', OPENVDB, mesh, repr(h), str(hw)]
            times = []
            for _ in range(pairs):
                to, mo, oo = run(ov)
                ts, ms, os_ = run(sb)
                times.append((to, mo, ts, ms))
                print(f'{name} {n}: openvdb {to:.2f} s {mo:.0f} MiB, sdfbake {ts:.2f} s '
                      f'{ms:.0f} MiB, ratio {to / ts:.2f}', file=sys.stderr)
            # Errors at active voxels, from the .vdb files of both.
            ovdb = os.path.join(tmp, 'openvdb.vdb')
            svdb = os.path.join(tmp, 'sdfbake.vdb')
            run(ov + [ovdb])
            run([sdfbake, 'bake', mesh, '--res', str(n), '--band', str(hw), '-o', svdb])
            res_err = []
            probes = near_surface(verts, tris, k, hw * h, rng)
            for path in (ovdb, svdb):
                pts, vals, count = active_sample(path, probes)
                ex = exact(sdfbake, mesh, pts, tmp)
                res_err.append((count,) + errors(vals, ex, h))
            # The median of each column (the mean of the middle two for an even count: with
            # two pairs, `sorted(xs)[len(xs) // 2]` was the larger of each, not a median).
            med = statistics.median
            rows.append((name, n, h, med([t[0] for t in times]), med([t[1] for t in times]),
                         med([t[2] for t in times]), med([t[3] for t in times]),
                         med([t[0] / t[2] for t in times]), res_err))
            print_row(rows[-1])
    print(f'load after: {os.getloadavg()}', file=sys.stderr)


def print_header():
    print('| mesh | res | voxel | OpenVDB s | OpenVDB MiB | sdfbake s | sdfbake MiB | speed-up '
          '(median of pairs) | active OpenVDB / sdfbake | mean, max error OpenVDB (voxels) | '
          'mean, max error sdfbake (voxels) | sign disagreement OpenVDB / sdfbake |')
    print('|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|', flush=True)


def print_row(row):
    (name, n, h, to, mo, ts, ms, r, ((co, mo_e, xo_e, so), (cs, ms_e, xs_e, ss))) = row
    print(f'| {name} | {n} | {h:.6g} | {to:.2f} | {mo:.0f} | {ts:.2f} | {ms:.0f} | {r:.2f}x | '
          f'{co:,} / {cs:,} | {mo_e:.4f}, {xo_e:.3f} | {ms_e:.2e}, {xs_e:.2e} | '
          f'{so:.2f}% / {ss:.2f}% |', flush=True)


if __name__ == '__main__':
    main()
