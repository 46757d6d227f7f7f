"""examples/python/ray_bake.py on a local Ray cluster: a handful of corpus meshes and a broken
file, a kill mid-run, and a resume that skips what is done."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import sdfbake
from conftest import REPO, corpus

SCRIPT = REPO / "examples" / "python" / "ray_bake.py"
MESHES = ["suzanne.obj", "bunny_npm.obj", "featuretype.obj", "beetle.obj", "teapot.obj", "Duck.glb"]


def rows(out):
    p = out / "manifest.jsonl"
    return [json.loads(l) for l in p.read_text().splitlines()] if p.exists() else []


def start(src, out, *extra):
    # Its own session, so the kill takes Ray's local processes with the driver.
    return subprocess.Popen(
        [sys.executable, str(SCRIPT), str(src), "-o", str(out), "--res", "48", "--num-cpus", "2", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )


def test_ray_bake_resumes_after_kill(tmp_path):
    pytest.importorskip("ray", reason="SKIP: the Ray example test needs the Python package ray")
    src = tmp_path / "meshes"
    src.mkdir()
    for name in MESHES:
        shutil.copy(corpus(name), src / name)
    (src / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
    out = tmp_path / "out"

    # Run 1: one task at a time, killed (SIGKILL to its whole session) as soon as a mesh is
    # done. Polled every 10 ms: a bake at res 48 takes tens of milliseconds, and a slower poll
    # once let every task finish before the kill.
    p = start(src, out, "--max-in-flight", "1")
    deadline = time.time() + 240
    ok_rows = lambda: [r for r in rows(out) if r["status"] == "ok"]
    while not ok_rows() and time.time() < deadline and p.poll() is None:
        time.sleep(0.01)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    before = rows(out)
    assert 1 <= len(before) < len(MESHES) + 1, f"kill came too late or too early: {len(before)} rows"
    ok_before = {r["mesh"] for r in before if r["status"] == "ok"}
    assert ok_before, "no mesh was done before the kill: nothing to skip on resume"

    # Run 2: resumes, skipping exactly what was done.
    p = start(src, out)
    stdout, stderr = p.communicate(timeout=300)
    assert p.returncode == 0, stderr
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["skipped"] == len(ok_before)
    assert summary["skipped"] + summary["ok"] + summary["failed"] == len(MESHES) + 1
    assert "FAILED" in stderr and "broken.obj" in stderr

    final = rows(out)
    ok = [r for r in final if r["status"] == "ok"]
    bad = [r for r in final if r["status"] == "error"]
    assert sorted(os.path.basename(r["mesh"]) for r in ok) == sorted(MESHES)  # each mesh baked once
    assert [os.path.basename(r["mesh"]) for r in bad][-1] == "broken.obj"
    assert "broken.obj" in bad[-1]["error"] and "ValueError" in bad[-1]["error"]
    for r in ok:
        assert r["seconds"] > 0 and 0 <= r["inside_fraction"] < 1
        g = sdfbake.bake(sdfbake.load_mesh(r["mesh"]), res=48)
        v = np.load(r["output"])
        assert list(v.shape[::-1]) == r["dims"] == list(g.dims)
        assert v.tobytes() == g.values.tobytes()
        assert r["inside_fraction"] == float(np.mean(v < 0))

    # Run 3: nothing left but the broken file, which is tried again and fails again.
    r3 = subprocess.run([sys.executable, str(SCRIPT), str(src), "-o", str(out), "--res", "48", "--num-cpus", "2"],
                        capture_output=True, text=True, timeout=300)
    assert r3.returncode == 0, r3.stderr
    s3 = json.loads(r3.stdout.strip().splitlines()[-1])
    assert (s3["skipped"], s3["ok"], s3["failed"]) == (len(MESHES), 0, 1)


def test_manifest_input_and_sample_mode(tmp_path):
    pytest.importorskip("ray", reason="SKIP: the Ray example test needs the Python package ray")
    lst = tmp_path / "list.txt"
    lst.write_text(f"# two meshes\n{corpus('suzanne.obj')}\n{corpus('bunny_npm.obj')}\n")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, str(SCRIPT), str(lst), "-o", str(out), "--mode", "sample", "--n", "3000",
                        "--num-cpus", "2"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    got = rows(out)
    assert [r["status"] for r in got] == ["ok", "ok"]
    for row in got:
        a = np.load(row["output"])
        p, d = sdfbake.sample_near_surface(sdfbake.load_mesh(row["mesh"]), 3000, seed=0)
        assert a.shape == (3000, 4) and a[:, :3].tobytes() == np.ascontiguousarray(p).tobytes()
        assert a[:, 3].tobytes() == d.tobytes()
