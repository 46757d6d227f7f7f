#!/usr/bin/env python3
"""Same-run dense-bake comparison: sdfbake CLI vs pysdf (robust) on the very same sample positions.

The project's copy of ../shared/peers/same_run.py (see BENCHMARKS.md, *Same-run bakes*).
usage: pysdf_same_run.py SDFBAKE MESH.obj N [--pysdf-python PY]   (default: $PEERS_PYTHON, else python3)
Install pysdf into a venv first: python3 -m venv .venv-peers && .venv-peers/bin/pip install numpy &&
CPATH=/usr/include/eigen3 .venv-peers/bin/pip install pysdf   (needs Debian libeigen3-dev).
Both sides use all cores unless the caller limits them (e.g. taskset -c 0,1); OBJ files only.
Bakes MESH at --dims N,N,N with sdfbake (NPY + sidecar), then evaluates pysdf at the same sample
positions in a child process of PY (a venv with numpy + pysdf). Prints one JSON line: wall seconds
of each (whole sdfbake process; pysdf construct + query), cells/s, ratio, sign disagreement.
"""
import json, os, subprocess, sys, tempfile, time
sdfbake, mesh, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
py = (sys.argv[sys.argv.index('--pysdf-python') + 1] if '--pysdf-python' in sys.argv
      else os.environ.get('PEERS_PYTHON', 'python3'))
tmp = tempfile.mkdtemp()
out = os.path.join(tmp, 'g.npy')
t = time.perf_counter()
r = subprocess.run([sdfbake, 'bake', mesh, '--dims', f'{n},{n},{n}', '-o', out, '--format', 'npy', '--json'],
                   capture_output=True, text=True)
wall = time.perf_counter() - t
if r.returncode: sys.exit('sdfbake failed: ' + r.stderr[-300:])
rep = json.loads(r.stdout)
# The child is pysdf_grid.py beside this file (construct + query at the grid's samples).
child = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'pysdf_grid.py')
t = time.perf_counter()
c = subprocess.run([py, child, mesh, out], capture_output=True, text=True)
if c.returncode: sys.exit('pysdf failed: ' + c.stderr[-300:])
p = json.loads(c.stdout.strip().splitlines()[-1])
cells = n ** 3
ps = p['construct_s'] + p['query_s']
print(json.dumps({'mesh': os.path.basename(mesh), 'n': n, 'sdfbake_wall_s': round(wall, 3),
                  'sdfbake_bake_s': rep.get('seconds'), 'sdfbake_Mcells_s_wall': round(cells / wall / 1e6, 2),
                  'pysdf_s': round(ps, 3), 'pysdf_Mcells_s': round(cells / ps / 1e6, 2),
                  'ratio_wall': round(ps / wall, 2), 'sign_disagree': p['sign_disagree']}))
