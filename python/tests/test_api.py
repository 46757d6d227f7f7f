"""The Python package against the sdfbake CLI (bit for bit) and against slow obvious twins."""

import json
import struct
import threading
import time
import zlib

import numpy as np
import pytest

import sdfbake
from conftest import DATA, corpus, run_cli

BUNNY = DATA / "bunny.obj"
ICOSPHERE = DATA / "icosphere.obj"


def in_threads(f, n=4):
    """f() called from n Python threads at once; their results, in thread order."""
    out = [None] * n

    def run(i):
        out[i] = f()

    ts = [threading.Thread(target=run, args=(i,)) for i in range(n)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return out


def box_points(mesh, n, seed, pad=0.1):
    lo, hi = (np.array(b, dtype=np.float64) for b in mesh.bounds)
    ext = hi - lo
    rng = np.random.default_rng(seed)
    return (lo - pad * ext + rng.random((n, 3)) * (1 + 2 * pad) * ext).astype(np.float32)


# --- bake ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["bunny", "stanford-bunny.obj", "featuretype.obj"])
def test_bake_equals_cli_npy_bit_for_bit(cli, tmp_path, name):
    path = BUNNY if name == "bunny" else corpus(name)
    out = tmp_path / "cli.npy"
    run_cli(cli, "bake", path, "-o", out, "--res", 64)
    ref = np.load(out)
    grid = sdfbake.bake(sdfbake.load_mesh(path), res=64)
    assert grid.values.dtype == np.float32
    assert grid.values.shape == ref.shape == grid.shape
    assert grid.values.tobytes() == ref.tobytes()
    side = json.loads((tmp_path / "cli.npy.json").read_text())
    assert list(grid.dims) == list(side["dims"]) if "dims" in side else True


def test_bake_options_equal_cli(cli, tmp_path):
    out = tmp_path / "cli.npy"
    run_cli(cli, "bake", ICOSPHERE, "-o", out, "--dims", "20,24,28", "--pad", 3, "--sign", "winding")
    g = sdfbake.bake(sdfbake.load_mesh(ICOSPHERE), dims=(20, 24, 28), pad=3, sign="winding", threads=1)
    assert g.dims == [20, 24, 28] or tuple(g.dims) == (20, 24, 28)
    assert g.values.tobytes() == np.load(out).tobytes()


def test_band_bake_equals_cli(cli, tmp_path):
    out = tmp_path / "cli.sdfb"
    run_cli(cli, "bake", BUNNY, "-o", out, "--res", 96, "--band", 3)
    g = sdfbake.bake(sdfbake.load_mesh(BUNNY), res=96, band=3)
    assert g.is_sparse and g.band == 3
    with pytest.raises(ValueError, match="to_dense"):
        g.values
    ref = sdfbake.load_grid(out)
    assert ref.is_sparse
    assert g.to_dense().values.tobytes() == ref.to_dense().values.tobytes()
    b = g.bricks()
    assert b["brick_size"] == 8 and b["table"].size == int(np.prod(b["brick_dims"]))
    assert b["values"].size % 512 == 0
    # The bunny is closed: its band bake leaves samples beyond the band at the clamp, one voxel
    # past the band (a lower bound of their distance).
    h = g.voxel_size
    assert 4 * h * (1 - 2e-5) <= b["clamp"] <= 4 * h
    assert np.count_nonzero(np.abs(b["values"]) == np.float32(b["clamp"])) > 0


def test_values_share_memory_and_are_read_only():
    g = sdfbake.bake(sdfbake.load_mesh(ICOSPHERE), res=16)
    v = g.values
    assert not v.flags.writeable and v.base is not None
    assert np.shares_memory(v, g.values)
    with pytest.raises(ValueError):
        v[0, 0, 0] = 1.0


def test_mesh_from_arrays_bakes_the_same_bits():
    m = sdfbake.load_mesh(BUNNY)
    m2 = sdfbake.Mesh(m.vertices.astype(np.float64), m.triangles.astype(np.int64))
    assert len(m2) == len(m) and m2.bounds == m.bounds
    a = sdfbake.bake(m, res=32).values
    b = sdfbake.bake(m2, res=32).values
    assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("ext", ["sdfb", "npy", "exr"])
def test_save_load_every_format(tmp_path, ext):
    g = sdfbake.bake(sdfbake.load_mesh(ICOSPHERE), res=20)
    p = tmp_path / f"g.{ext}"
    g.save(p)
    back = sdfbake.load_grid(p)
    assert back.values.tobytes() == g.values.tobytes()
    assert back.origin == g.origin and back.voxel_size == g.voxel_size


def test_sample_is_trilinear_of_values():
    """Oracle: trilinear interpolation of .values written out in numpy."""
    g = sdfbake.bake(sdfbake.load_mesh(BUNNY), res=24)
    v = g.values.astype(np.float64)
    o, h = np.array(g.origin, dtype=np.float64), g.voxel_size
    nx, ny, nz = g.dims
    rng = np.random.default_rng(3)
    idx = rng.random((500, 3)) * (np.array([nx, ny, nz]) - 1)
    pts = (o + idx * h).astype(np.float32)
    x = (pts.astype(np.float64) - o) / h
    i0 = np.clip(np.floor(x).astype(int), 0, np.array([nx, ny, nz]) - 2)
    t = x - i0
    want = np.zeros(len(pts))
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (t[:, 0] if dx else 1 - t[:, 0]) * (t[:, 1] if dy else 1 - t[:, 1]) * (t[:, 2] if dz else 1 - t[:, 2])
                want += w * v[i0[:, 2] + dz, i0[:, 1] + dy, i0[:, 0] + dx]
    got = g.sample(pts)
    assert got.dtype == np.float32 and got.shape == (500,)
    assert np.max(np.abs(got - want)) < 1e-4 * max(1.0, np.abs(v).max())


# --- query --------------------------------------------------------------------------------


@pytest.mark.parametrize("sign", ["fast-winding", "winding", "pseudo-normal", "ray-parity"])
def test_query_equals_cli(cli, tmp_path, sign):
    mesh = sdfbake.load_mesh(BUNNY)
    pts = box_points(mesh, 3000, seed=1)
    np.save(tmp_path / "p.npy", pts)
    run_cli(cli, "query", BUNNY, "--points", tmp_path / "p.npy", "-o", tmp_path / "d.npy",
            "--winding", tmp_path / "w.npy", "--sign", sign)
    d, w = sdfbake.query(mesh, pts, sign, winding=True)
    assert d.tobytes() == np.load(tmp_path / "d.npy").tobytes()
    assert w.tobytes() == np.load(tmp_path / "w.npy").tobytes()
    assert sdfbake.query(mesh, pts.astype(np.float64), sign).tobytes() == d.tobytes()


def test_query_closest_points_lie_on_their_triangles():
    """Oracle: |p - closest| is |distance|, the closest point lies in its triangle (barycentric
    coordinates in [0, 1]), and no vertex is closer than it."""
    mesh = sdfbake.load_mesh(ICOSPHERE)
    pts = box_points(mesh, 400, seed=2, pad=0.5)
    d, cp, tri = sdfbake.query(mesh, pts, "winding", closest=True)
    assert cp.shape == (400, 3) and tri.dtype == np.uint32
    assert np.allclose(np.linalg.norm(pts - cp, axis=1), np.abs(d), atol=1e-5)
    V, F = mesh.vertices.astype(np.float64), mesh.triangles
    a, b, c = V[F[tri, 0]], V[F[tri, 1]], V[F[tri, 2]]
    n = np.cross(b - a, c - a)
    area = np.linalg.norm(n, axis=1)
    for (u, v_) in ((b, c), (c, a), (a, b)):
        sub = np.einsum("ij,ij->i", np.cross(v_ - u, cp - u), n) / area
        assert np.all(sub >= -1e-5 * area.max())
    vert_d = np.min(np.linalg.norm(pts[:, None, :] - V[None, :, :], axis=2), axis=1)
    assert np.all(np.abs(d) <= vert_d + 1e-6)
    inside = np.linalg.norm(pts, axis=1) < 0.95  # the icosphere is a unit sphere
    assert np.all(d[inside] < 0)


def open_cup():
    """The icosphere with its top cap removed: an open mesh, from arrays."""
    ico = sdfbake.load_mesh(ICOSPHERE)
    V, F = ico.vertices, ico.triangles
    keep = V[F].mean(axis=1)[:, 1] < 0.6
    return sdfbake.Mesh(V, F[keep])


@pytest.mark.parametrize("sign", ["fast-winding", "winding", "pseudo-normal", "ray-parity"])
def test_prepared_mesh_sdf_answers_as_query_batch_after_batch(sign):
    for mesh in (sdfbake.load_mesh(BUNNY), open_cup()):
        sdf = sdfbake.MeshSdf(mesh, sign)
        assert sdf.sign == sign and sdf.prepare_seconds > 0
        assert sdf.is_closed == (mesh.info()["unbalanced_edges"] == 0)
        for n, seed in ((1, 3), (2500, 4), (700, 5)):
            pts = box_points(mesh, n, seed=seed)
            want = sdfbake.query(mesh, pts, sign, closest=True, winding=True)
            got = sdf.query(pts, closest=True, winding=True)
            assert len(got) == len(want) == 4
            for g, w in zip(got, want):
                assert g.dtype == w.dtype and g.tobytes() == w.tobytes()
            assert sdf.query(pts).tobytes() == want[0].tobytes()
            d, w_ = sdf.query(pts.astype(np.float64), winding=True)
            assert d.tobytes() == want[0].tobytes() and w_.tobytes() == want[3].tobytes()


def test_prepared_mesh_sdf_is_shared_by_threads_and_refuses_bad_input():
    mesh = open_cup()
    sdf = sdfbake.MeshSdf(mesh)
    pts = box_points(mesh, 3000, seed=6)
    want = sdfbake.query(mesh, pts)
    out = in_threads(lambda: sdf.query(pts))
    assert all(o.tobytes() == want.tobytes() for o in out)
    with pytest.raises(ValueError, match="not finite"):
        sdf.query([[0.0, np.nan, 0.0]])
    with pytest.raises(ValueError):
        sdf.query(np.zeros(3))
    with pytest.raises(ValueError):
        sdfbake.MeshSdf(mesh, "nearest")
    assert "open" in repr(sdf)


# --- sample_near_surface ------------------------------------------------------------------


def test_sample_near_surface_deterministic_and_exact():
    mesh = sdfbake.load_mesh(BUNNY)
    p1, s1 = sdfbake.sample_near_surface(mesh, 5000, seed=7)
    p2, s2 = sdfbake.sample_near_surface(mesh, 5000, seed=7)
    p3, _ = sdfbake.sample_near_surface(mesh, 5000, seed=8)
    assert p1.shape == (5000, 3) and s1.shape == (5000,)
    assert p1.tobytes() == p2.tobytes() and s1.tobytes() == s2.tobytes()
    assert p1.tobytes() != p3.tobytes()
    # The values are the library's signed distances at those points.
    assert s1.tobytes() == sdfbake.query(mesh, p1).tobytes()
    # 6% uniform in the bounding cube of the bounding sphere, the rest near the surface.
    lo, hi = (np.array(b) for b in mesh.bounds)
    r = 0.5 * np.linalg.norm(hi - lo)
    near = np.abs(s1[:4700])
    assert np.median(near) < 0.05 * r
    assert np.all(np.abs(p1[4700:] - 0.5 * (lo + hi)) <= r * (1 + 1e-6))
    # Smaller sigmas hug the surface closer.
    _, tight = sdfbake.sample_near_surface(mesh, 2000, sigmas=(0.001,), uniform_fraction=0.0)
    assert np.max(np.abs(tight)) < 0.01 * r


# --- render, evaluate, info ---------------------------------------------------------------


def read_png_rgb(path):
    """A minimal PNG reader (8-bit RGB, non-interlaced) for comparing the CLI's images."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert (depth, ctype, interlace) == (8, 2, 0)
        elif kind == b"IDAT":
            idat += body
    raw = zlib.decompress(idat)
    stride, bpp = 3 * w, 3
    out = np.zeros((h, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=y * (stride + 1) + 1).astype(np.int32)
        cur = np.zeros(stride, dtype=np.int32)
        for x in range(stride):
            a = cur[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 0:
                p = 0
            elif f == 1:
                p = a
            elif f == 2:
                p = b
            elif f == 3:
                p = (a + b) // 2
            else:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[x] = (line[x] + p) & 255
        out[y] = cur
        prev = cur
    return out.reshape(h, w, 3)


@pytest.mark.parametrize("method,aov", [("sphere", "shaded"), ("dda", "normal"), ("enhanced", "steps")])
def test_render_equals_cli(cli, tmp_path, method, aov):
    grid = sdfbake.bake(sdfbake.load_mesh(BUNNY), res=48)
    gp = tmp_path / "g.sdfb"
    grid.save(gp)
    run_cli(cli, "render", gp, "-o", tmp_path / "r.png", "--size", "40x30", "--method", method, "--aov", aov)
    img = sdfbake.render(sdfbake.load_grid(gp), size=(40, 30), method=method, aov=aov)
    assert img.shape == (30, 40, 3) and img.dtype == np.uint8
    assert np.array_equal(img, read_png_rgb(tmp_path / "r.png"))
    assert img.std() > 0  # not a blank frame


def test_render_mesh_bakes_like_cli(cli, tmp_path):
    run_cli(cli, "render", ICOSPHERE, "-o", tmp_path / "r.png", "--size", "24x24", "--res", 32)
    img = sdfbake.render(sdfbake.load_mesh(ICOSPHERE), size=(24, 24), res=32)
    assert np.array_equal(img, read_png_rgb(tmp_path / "r.png"))


def test_evaluate_equals_cli(cli, tmp_path):
    gp = tmp_path / "g.sdfb"
    sdfbake.bake(sdfbake.load_mesh(BUNNY), res=40).save(gp)
    r = run_cli(cli, "eval", gp, "--reference", BUNNY, "--json", "--samples", 3000)
    want = json.loads(r.stdout)
    got = sdfbake.evaluate(sdfbake.load_grid(gp), sdfbake.load_mesh(BUNNY), samples=3000)
    for k in ("near", "uniform", "surface", "dims", "voxel_size", "band", "reference_kind"):
        assert got[k] == want[k], k
    assert got["near"]["count"] == 3000 and got["near"]["max"] > 0


def test_info_equals_cli(cli):
    path = corpus("stanford-bunny.obj")
    want = json.loads(run_cli(cli, "info", path, "--json").stdout)
    got = sdfbake.load_mesh(path).info()
    for d in (want, got):
        d.pop("load_seconds")
    assert got == want


# --- errors -------------------------------------------------------------------------------


def cli_message(cli, *args):
    r = run_cli(cli, *args, check=False)
    assert r.returncode == 2, r.stderr
    return r.stderr.strip().removeprefix("sdfbake: error: ")


def test_missing_file_is_file_not_found_with_cli_message(cli, tmp_path):
    missing = tmp_path / "nope.obj"
    with pytest.raises(FileNotFoundError) as e:
        sdfbake.load_mesh(missing)
    assert str(e.value) in cli_message(cli, "info", missing)
    with pytest.raises(OSError):
        sdfbake.load_grid(tmp_path / "nope.sdfb")


def test_malformed_and_invalid_meshes_are_value_errors(cli, tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(ValueError) as e:
        sdfbake.load_mesh(bad)
    assert str(e.value) in cli_message(cli, "info", bad)
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(ValueError):
        sdfbake.load_mesh(nan)
    garbage = tmp_path / "g.glb"
    garbage.write_bytes(b"glTF\x02\x00\x00\x00\xff\xff")
    with pytest.raises(ValueError):
        sdfbake.load_mesh(garbage)
    with pytest.raises(ValueError):
        sdfbake.load_grid(BUNNY)  # not a grid file


def test_bad_arrays():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    f = np.array([[0, 1, 2]])
    sdfbake.Mesh(v, f)
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        sdfbake.Mesh(v[:, :2], f)
    with pytest.raises(TypeError, match="float"):
        sdfbake.Mesh(np.array([["a", "b", "c"]] * 3), f)
    with pytest.raises(TypeError, match="integer"):
        sdfbake.Mesh(v, f.astype(np.float32))
    with pytest.raises(ValueError, match="NaN"):
        sdfbake.Mesh(np.where(np.eye(3) > 0, np.nan, v), f)
    with pytest.raises(ValueError, match="vertex 3"):
        sdfbake.Mesh(v, np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match="index"):
        sdfbake.Mesh(v, np.array([[0, 1, -1]]))
    with pytest.raises(ValueError):
        sdfbake.Mesh(v, np.zeros((0, 3), dtype=np.int32))
    mesh = sdfbake.load_mesh(ICOSPHERE)
    with pytest.raises(ValueError, match="not finite"):
        sdfbake.query(mesh, [[0.0, np.nan, 0.0]])
    with pytest.raises(ValueError, match="shape"):
        sdfbake.query(mesh, np.zeros(3))
    with pytest.raises(ValueError, match="unknown sign method"):
        sdfbake.query(mesh, np.zeros((1, 3)), "nearest")
    g = sdfbake.bake(mesh, res=8)
    with pytest.raises(ValueError, match="not finite"):
        g.sample([[np.inf, 0, 0]])
    with pytest.raises(ValueError):
        g.save("grid.txt")  # unknown extension


def test_refused_sizes_are_memory_errors():
    mesh = sdfbake.load_mesh(ICOSPHERE)
    with pytest.raises(MemoryError, match="too large"):
        sdfbake.bake(mesh, res=40000)
    with pytest.raises(MemoryError):
        sdfbake.bake(mesh, res=64, max_memory=1000)
    with pytest.raises(MemoryError):
        sdfbake.sample_near_surface(mesh, 1 << 60)
    with pytest.raises(MemoryError):
        sdfbake.render(sdfbake.bake(mesh, res=8), size=(100000, 100000))
    with pytest.raises(ValueError, match="band"):
        sdfbake.bake(mesh, res=16, band=0.1)
    with pytest.raises(ValueError, match="threads"):
        sdfbake.bake(mesh, res=16, threads=0)


# --- the GIL ------------------------------------------------------------------------------


def test_gil_is_released_during_bake():
    """While a bake runs in another thread, this thread keeps executing Python: with the GIL
    held it could not tick at all until the bake ended. Robust on a loaded machine: it counts
    ticks, not time."""
    mesh = sdfbake.load_mesh(corpus("armadillo.obj"))
    done = threading.Event()
    result = {}

    def work():
        result["g"] = sdfbake.bake(mesh, res=72, threads=1)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    assert result["g"].shape == (result["g"].shape[0],) + result["g"].shape[1:]
    assert ticks > 20, f"the main thread ticked {ticks} times during the bake: the GIL was held"


def test_two_threads_bake_in_parallel():
    """Two bakes (one worker thread each) from two Python threads run at the same time: their
    intervals overlap (with the GIL held they would run one after the other), and together
    they take clearly less than twice one bake (best of three, bound 1.7x, not 1.0x).

    The timing half needs a second core to be free: on a machine shared with other work (a
    scheduler that gives this process one core's share, whatever its thread count) even the
    library's own two-thread bake is not faster than one thread. The test measures that first
    and, when the library itself gets under 1.3x from two threads, skips only the timing bound,
    loudly; the overlap check always runs."""
    import os

    mesh = sdfbake.load_mesh(corpus("armadillo.obj"))
    spans = {}

    def one(key=None):
        t0 = time.perf_counter()
        sdfbake.bake(mesh, res=64, threads=1)
        if key is not None:
            spans[key] = (t0, time.perf_counter())

    def timed(f):
        t0 = time.perf_counter()
        f()
        return time.perf_counter() - t0

    def pair():
        ts = [threading.Thread(target=one, args=(i,)) for i in range(2)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    single = min(timed(one) for _ in range(3))
    double = float("inf")
    for _ in range(3):
        double = min(double, timed(pair))
        (a0, a1), (b0, b1) = spans[0], spans[1]
        overlap = max(0.0, min(a1, b1) - max(a0, b0))
        assert overlap > 0.5 * min(a1 - a0, b1 - b0), f"bakes did not overlap: {spans}"
    if (os.cpu_count() or 1) < 2:
        pytest.skip("SKIP: the timing bound needs 2 cores")
    lib2 = min(timed(lambda: sdfbake.bake(mesh, res=64, threads=2)) for _ in range(2))
    if single / lib2 < 1.3:
        pytest.skip(
            f"SKIP timing bound: no free second core (the library's own 2-thread bake is only "
            f"{single / lib2:.2f}x one thread; two Python threads {double:.2f} s vs one {single:.2f} s)"
        )
    assert double < 1.7 * single, f"two threads {double:.3f} s vs one {single:.3f} s"


def test_threads_share_one_mesh_safely():
    mesh = sdfbake.load_mesh(BUNNY)
    pts = box_points(mesh, 2000, seed=5)
    want = sdfbake.query(mesh, pts)
    out = in_threads(lambda: sdfbake.query(mesh, pts))
    assert all(o.tobytes() == want.tobytes() for o in out)
