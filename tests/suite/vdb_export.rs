//! OpenVDB export read back by OpenVDB itself: Debian's `python3-openvdb` (`pyopenvdb` for
//! `/usr/bin/python3`) opens every exported grid (dense and narrow band, a few meshes) and the
//! test checks grid class, transform (index to world of a few voxels), active voxel count,
//! every active value bit for bit against sdfbake's samples, inactive values `±background`
//! with the right sign, and that `convertToPolygons` gives a surface within one voxel of the
//! mesh (distances by sdfbake's exact closest-point query). Skips loudly when the package is
//! missing.

use crate::common;

use std::path::Path;
use std::process::Command;

use glam::Vec3;
use sdfbake::bake::{bake_mesh, bake_mesh_sparse};
use sdfbake::grid::io::{GridMeta, vdb};
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::mesh::TriMesh;
use sdfbake::query::{MeshSdf, QueryScratch, SignMethod};

/// Reads the VDB at argv[1] and checks it against the expectations at argv[2] (raw f32, x
/// fastest; NaN where the voxel must be inactive) and argv[3] (JSON); writes the
/// `convertToPolygons` points (raw f32 xyz) to argv[4]. Prints "OK <n active>".
const CHECK: &str = r#"
import sys, json
import numpy as np
import pyopenvdb as vdb
path, exp_path, info_path, pts_path = sys.argv[1:5]
info = json.load(open(info_path))
nx, ny, nz = info["dims"]
exp = np.fromfile(exp_path, dtype=np.float32).reshape(nz, ny, nx)
grids, file_meta = vdb.readAll(path)
assert len(grids) == 1, len(grids)
g = vdb.read(path, "sdf")
assert g.gridClass == vdb.GridClass.LEVEL_SET, g.gridClass
assert g.name == "sdf", g.name
assert abs(g.background - info["background"]) <= 0.0, (g.background, info["background"])
assert g["sdfbake_source"] == info["source"], g.metadata
assert "sdfbake" in file_meta.get("creator", ""), file_meta
h = info["voxel"]
o = info["origin"]
for ijk in [(0, 0, 0), (nx - 1, 0, 0), (0, ny - 1, nz - 1), (nx // 2, ny // 3, nz // 4)]:
    w = g.transform.indexToWorld(ijk)
    want = [o[a] + h * ijk[a] for a in range(3)]
    assert all(abs(w[a] - want[a]) <= 1e-9 * (1 + abs(want[a])) for a in range(3)), (ijk, w, want)
active = ~np.isnan(exp)
assert g.activeVoxelCount() == int(active.sum()), (g.activeVoxelCount(), int(active.sum()))
# Every active voxel is one of the expected ones, with the expected value bit for bit.
seen = 0
for item in g.iterOnValues():
    assert item["count"] == 1, item  # voxels, no active tiles
    i, j, k = item["min"]
    assert 0 <= i < nx and 0 <= j < ny and 0 <= k < nz, item
    want = exp[k, j, i]
    assert active[k, j, i], item
    assert np.float32(item["value"]).tobytes() == np.float32(want).tobytes(), (item, want)
    seen += 1
assert seen == int(active.sum())
# The whole box: active values as above, inactive ones +-background with the sign of sdfbake's
# value there.
arr = np.zeros((nx, ny, nz), dtype=np.float32)
g.copyToArray(arr, ijk=(0, 0, 0))
arr = arr.transpose(2, 1, 0)
assert np.array_equal(arr[active], exp[active])
sign = np.fromfile(info["signs"], dtype=np.float32).reshape(nz, ny, nx)
inact = ~active
assert np.all(np.abs(arr[inact]) == np.float32(info["background"])), "inactive magnitude"
assert np.all(np.sign(arr[inact]) == np.sign(sign[inact])), "inactive sign"
pts, tris, quads = g.convertToPolygons(isovalue=0.0, adaptivity=0.0)
assert len(pts) > 0 and len(tris) + len(quads) > 0
np.asarray(pts, dtype=np.float32).tofile(pts_path)
print("OK", seen, len(pts))
"#;

fn python_with_openvdb() -> bool {
    let ok = Command::new("/usr/bin/python3")
        .args(["-c", "import pyopenvdb, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        common::skip(
            "OpenVDB read-back not run: /usr/bin/python3 cannot import pyopenvdb and numpy \
             (needs Debian packages python3-openvdb and python3-numpy)",
        );
    }
    ok
}

fn f32_file(path: &Path, v: impl IntoIterator<Item = f32>) {
    let b: Vec<u8> = v.into_iter().flat_map(f32::to_le_bytes).collect();
    std::fs::write(path, b).unwrap();
}

/// Runs the check on `vdb_path` for a grid whose active voxels hold `expected` (NaN:
/// inactive) and whose every sample has sdfbake's value `values`; then checks the polygon
/// points against the mesh.
/// What an exported grid must hold: active voxel values (NaN: inactive), every sample's
/// sdfbake value (for the inactive signs), the background.
struct Expect<'a> {
    expected: &'a [f32],
    values: &'a [f32],
    background: f32,
}

fn check(
    name: &str,
    dir: &common::TempDir,
    vdb_path: &Path,
    spec: &GridSpec,
    want: Expect<'_>,
    mesh: &TriMesh,
) {
    let Expect {
        expected,
        values,
        background,
    } = want;
    let tag = vdb_path.file_stem().unwrap().to_string_lossy().into_owned();
    let exp = dir.path().join(format!("{tag}.exp"));
    let signs = dir.path().join(format!("{tag}.signs"));
    let pts = dir.path().join(format!("{tag}.pts"));
    let info = dir.path().join(format!("{tag}.json"));
    f32_file(&exp, expected.iter().copied());
    f32_file(&signs, values.iter().copied());
    let j = serde_json::json!({
        "dims": spec.dims.to_array(),
        "origin": spec.origin.to_array(),
        "voxel": spec.voxel_size,
        "background": background,
        "source": name,
        "signs": signs.display().to_string(),
    });
    std::fs::write(&info, j.to_string()).unwrap();
    let out = Command::new("/usr/bin/python3")
        .args(["-c", CHECK])
        .arg(vdb_path)
        .arg(&exp)
        .arg(&info)
        .arg(&pts)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name} ({tag}): pyopenvdb check failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.starts_with("OK "), "{stdout}");
    // The polygons' points lie within one voxel of the mesh.
    let b = std::fs::read(&pts).unwrap();
    let p: Vec<Vec3> = b
        .chunks_exact(12)
        .map(|c| {
            let f = |k: usize| f32::from_le_bytes(c[k..k + 4].try_into().unwrap());
            Vec3::new(f(0), f(4), f(8))
        })
        .collect();
    assert!(!p.is_empty());
    let sdf = MeshSdf::new(mesh, SignMethod::FastWinding);
    let mut scratch = QueryScratch::default();
    let worst = p
        .iter()
        .map(|&q| sdf.closest_point(q, &mut scratch).distance())
        .fold(0.0f32, f32::max);
    assert!(
        worst <= spec.voxel_size,
        "{name} ({tag}): a polygon point is {worst} from the mesh, voxel {}",
        spec.voxel_size
    );
    eprintln!(
        "{name} ({tag}): {} | {} points, farthest {:.3} voxels from the mesh",
        stdout.trim(),
        p.len(),
        worst / spec.voxel_size
    );
}

fn export_and_check(name: &str, m: &TriMesh, res: u32) {
    let dir = common::TempDir::new("vdb-export");
    let sdf = MeshSdf::new(m, SignMethod::FastWinding);
    let spec = GridSpec::from_bounds_res(m.bounds(), res, 2.0).unwrap();
    let meta = GridMeta::new(name).with_param("res", res);
    // Dense: every sample active.
    let (dense, _) = bake_mesh(&sdf, &spec, None);
    let pd = dir.path().join("dense.vdb");
    vdb::write_dense(&pd, &dense, &meta).unwrap();
    let vals = dense.values().to_vec();
    check(
        name,
        &dir,
        &pd,
        &spec,
        Expect {
            expected: &vals,
            values: &vals,
            background: 3.0 * spec.voxel_size,
        },
        m,
    );
    // Band: the dense bricks' samples active (but clamped ones), equal to the band (and
    // dense) samples.
    let (band, _) = bake_mesh_sparse(&sdf, &spec, 3.0, None).unwrap();
    let pb = dir.path().join("band.vdb");
    vdb::write_sparse(&pb, &band, &meta).unwrap();
    let d = spec.dims;
    let mut exp = Vec::with_capacity(vals.len());
    for k in 0..d.z {
        for j in 0..d.y {
            for i in 0..d.x {
                exp.push(
                    band.stored(i, j, k)
                        .filter(|&v| !band.is_clamped(v))
                        .unwrap_or(f32::NAN),
                );
            }
        }
    }
    let bvals = band.to_dense();
    check(
        name,
        &dir,
        &pb,
        &spec,
        Expect {
            expected: &exp,
            values: bvals.values(),
            background: 3.0 * spec.voxel_size,
        },
        m,
    );
    let _: &DenseGrid = &dense;
}

#[test]
fn pyopenvdb_reads_exported_grids_with_sdfbakes_values() {
    if !python_with_openvdb() {
        return;
    }
    let (bunny, _) = sdfbake::mesh::load(common::data_dir().join("bunny.obj")).unwrap();
    export_and_check("bunny.obj", &bunny, 40);
    let Some(dir) = common::corpus_dir() else {
        return;
    };
    for (name, res) in [("teapot.obj", 48), ("2CylinderEngine.glb", 40)] {
        let (m, _) = sdfbake::mesh::load(dir.join(name)).unwrap();
        export_and_check(name, &m, res);
    }
}
