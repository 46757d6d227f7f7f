//! Grid files: native, NPY and EXR round trips (bit-exact, f16 equal to the f16-rounded values),
//! file layouts checked by parsing raw bytes independently of the readers, hostile inputs, atomic
//! writes, and the committed native-format fixtures.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{UVec3, Vec3};
use sdfbake::Error;
use sdfbake::bake::bake_field;
use sdfbake::grid::io::{self, GridFormat, GridMeta, ValueType, native, npy};
use sdfbake::grid::{DenseGrid, GridSpec};
use sdfbake::sdf::Sdf;

/// Exact distance to a sphere, computed in f64 and rounded once to f32, so the values do not
/// depend on how the platform orders a float dot product.
struct Sphere {
    center: [f64; 3],
    radius: f64,
}

impl Sphere {
    fn at(&self, p: [f64; 3]) -> f32 {
        let d = [
            p[0] - self.center[0],
            p[1] - self.center[1],
            p[2] - self.center[2],
        ];
        ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - self.radius) as f32
    }
}

impl Sdf for Sphere {
    fn distance(&self, p: Vec3) -> f32 {
        self.at([p.x as f64, p.y as f64, p.z as f64])
    }
}

/// A non-cubic grid with an awkward origin and voxel size, so axis swaps and float formatting
/// both show up.
fn test_grid() -> DenseGrid {
    let spec = GridSpec::new(Vec3::new(-1.3, -1.1, -0.9), 0.137, UVec3::new(13, 11, 9)).unwrap();
    let ball = Sphere {
        center: [0.1, -0.2, 0.05],
        radius: 0.7,
    };
    bake_field(&ball, &spec, None)
}

fn test_meta() -> GridMeta {
    GridMeta::new("bunny ü.obj")
        .with_sign_method("analytic")
        .with_param("res", 13)
        .with_param("pad", "2.5")
        .with_param("a_key_after_pad", "x")
}

fn path_for(dir: &Path, format: GridFormat, vt: ValueType) -> PathBuf {
    dir.join(format!("grid_{vt}.{}", format.extension()))
}

fn assert_same_grid(got: &DenseGrid, want: &DenseGrid, vt: ValueType) {
    let (gs, ws) = (got.spec(), want.spec());
    assert_eq!(gs.dims, ws.dims);
    assert_eq!(
        gs.origin.to_array().map(f32::to_bits),
        ws.origin.to_array().map(f32::to_bits)
    );
    assert_eq!(gs.voxel_size.to_bits(), ws.voxel_size.to_bits());
    for (n, (g, w)) in got.values().iter().zip(want.values()).enumerate() {
        assert_eq!(
            g.to_bits(),
            vt.quantize(*w).to_bits(),
            "sample {n}: {g} vs {w} stored as {vt}"
        );
    }
}

#[test]
fn every_format_round_trips_bit_exact_and_f16_gives_the_rounded_values() {
    let d = tempfile::tempdir().unwrap();
    let g = test_grid();
    let meta = test_meta();
    // The field really needs f16 rounding (otherwise the f16 check proves nothing).
    assert!(g.values().iter().any(|&v| ValueType::F16.quantize(v) != v));
    for format in GridFormat::ALL {
        for vt in [ValueType::F32, ValueType::F16] {
            let p = path_for(d.path(), format, vt);
            io::save(&p, &g, &meta, format, vt).unwrap();
            assert_eq!(io::detect_format(&p).unwrap(), format);
            let (back, back_meta) = io::load(&p).unwrap();
            assert_same_grid(&back, &g, vt);
            assert_eq!(
                back_meta,
                GridMeta {
                    value_type: vt,
                    ..meta.clone()
                },
                "{format} {vt}"
            );
        }
    }
}

#[test]
fn load_goes_by_magic_bytes_not_by_name() {
    let d = tempfile::tempdir().unwrap();
    let g = test_grid();
    for format in GridFormat::ALL {
        // Every file named .dat: only the contents can tell the format.
        let p = d.path().join(format!("{format}.dat"));
        io::save(&p, &g, &test_meta(), format, ValueType::F32).unwrap();
        assert_eq!(io::detect_format(&p).unwrap(), format);
        assert_same_grid(&io::load(&p).unwrap().0, &g, ValueType::F32);
    }
    let p = d.path().join("text.sdfb");
    std::fs::write(&p, "hello, not a grid").unwrap();
    let e = io::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("text.sdfb") && e.contains("not a grid file"),
        "{e}"
    );
}

/// Parses an NPY 1.0 file by hand, following the spec rather than the crate's reader.
fn raw_npy(bytes: &[u8]) -> (String, &[u8]) {
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    assert_eq!(&bytes[6..8], &[1, 0]);
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = String::from_utf8(bytes[10..10 + hlen].to_vec()).unwrap();
    (header, &bytes[10 + hlen..])
}

/// A Python that can import numpy: `python3` on the PATH, else Debian's `/usr/bin/python3`
/// (with python3-numpy, which CI installs).
fn numpy_python() -> Option<&'static str> {
    ["python3", "/usr/bin/python3"].into_iter().find(|py| {
        Command::new(py)
            .args(["-c", "import numpy"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

#[test]
fn npy_element_k_j_i_is_sample_i_j_k() {
    let d = tempfile::tempdir().unwrap();
    let g = test_grid();
    let p = d.path().join("g.npy");
    io::save(&p, &g, &test_meta(), GridFormat::Npy, ValueType::F32).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let (header, data) = raw_npy(&bytes);
    let dims = g.spec().dims;
    assert!(
        header.contains(&format!("'shape': ({}, {}, {})", dims.z, dims.y, dims.x)),
        "{header}"
    );
    assert!(header.contains("'descr': '<f4'") && header.contains("'fortran_order': False"));
    assert_eq!((10 + header.len()) % 64, 0);
    // C order of shape (nz, ny, nx): element [k, j, i] at flat index (k * ny + j) * nx + i.
    let (nx, ny) = (dims.x as usize, dims.y as usize);
    for k in 0..dims.z {
        for j in 0..dims.y {
            for i in 0..dims.x {
                let flat = (k as usize * ny + j as usize) * nx + i as usize;
                let v = f32::from_le_bytes(data[flat * 4..flat * 4 + 4].try_into().unwrap());
                assert_eq!(v.to_bits(), g.value_at_index(i, j, k).to_bits());
            }
        }
    }
    // The sidecar holds the exact spec, as plain JSON numbers.
    let car: serde_json::Value =
        serde_json::from_slice(&std::fs::read(npy::sidecar_path(&p)).unwrap()).unwrap();
    assert_eq!(car["dims"], serde_json::json!([dims.x, dims.y, dims.z]));
    assert_eq!(car["origin"][1].as_f64().unwrap() as f32, g.spec().origin.y);
    assert_eq!(
        car["voxel_size"].as_f64().unwrap() as f32,
        g.spec().voxel_size
    );
    assert_eq!(car["sign_convention"], "negative inside");

    let Some(python) = numpy_python() else {
        common::skip(
            "numpy not importable by python3 or /usr/bin/python3 (Debian package python3-numpy); \
             np.load layout check not run",
        );
        return;
    };
    let script = format!(
        "import numpy as np, json\n\
         a = np.load({p:?})\n\
         assert a.dtype == np.float32 and a.shape == ({nz}, {ny}, {nx}), (a.dtype, a.shape)\n\
         print(json.dumps([[int(k), int(j), int(i), float(a[k, j, i])] \
         for (k, j, i) in [(0, 0, 0), (1, 2, 3), ({lz}, {ly}, {lx}), (2, 0, 5)]]))\n",
        p = p.to_str().unwrap(),
        nz = dims.z,
        ny = dims.y,
        nx = dims.x,
        lz = dims.z - 1,
        ly = dims.y - 1,
        lx = dims.x - 1,
    );
    let out = Command::new(python).args(["-c", &script]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<(u32, u32, u32, f64)> = serde_json::from_slice(&out.stdout).unwrap();
    for (k, j, i, v) in rows {
        assert_eq!(
            v as f32,
            g.value_at_index(i, j, k),
            "numpy a[{k}, {j}, {i}]"
        );
    }
}

#[test]
fn npy_general_arrays_points_and_1d_output() {
    let d = tempfile::tempdir().unwrap();
    // 1-D output as `sdfbake query` writes it.
    let vals = [0.5f32, -1.25, 3.0e-7, f32::INFINITY];
    let p1 = d.path().join("dist.npy");
    npy::write_npy_f32_1d(&p1, &vals).unwrap();
    let (header, data) = {
        let b = std::fs::read(&p1).unwrap();
        let (h, data) = raw_npy(&b);
        (h, data.to_vec())
    };
    assert!(header.contains("'shape': (4,)"), "{header}");
    assert_eq!(data.len(), 16);
    let a = npy::read_npy(&p1).unwrap();
    assert_eq!(a.shape, vec![4]);
    assert_eq!(
        a.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        vals.map(f32::to_bits)
    );

    // Points: float32 through our writer, float64 through a hand-built file.
    let pts = [Vec3::new(0.1, 0.2, 0.3), Vec3::new(-4.0, 5.5, 1e-3)];
    let flat: Vec<f32> = pts.iter().flat_map(|p| p.to_array()).collect();
    let p32 = d.path().join("pts32.npy");
    npy::write_npy(&p32, &[2, 3], &flat, ValueType::F32).unwrap();
    assert_eq!(npy::read_npy_points(&p32).unwrap(), pts);

    let p64 = d.path().join("pts64.npy");
    let f64s: Vec<f64> = vec![0.1, 0.2, 0.3, -4.0, 5.5, 1e-3];
    std::fs::write(&p64, hand_npy("<f8", "(2, 3)", &f64s_bytes(&f64s))).unwrap();
    let got = npy::read_npy_points(&p64).unwrap();
    for (g, w) in got.iter().zip(f64s.chunks(3)) {
        assert_eq!(*g, Vec3::new(w[0] as f32, w[1] as f32, w[2] as f32));
    }

    // f16 input (`<f2`) reads exactly.
    let p16 = d.path().join("h.npy");
    let halfs = [half::f16::from_f32(0.333), half::f16::from_f32(-2.0)];
    let hb: Vec<u8> = halfs
        .iter()
        .flat_map(|h| h.to_bits().to_le_bytes())
        .collect();
    std::fs::write(&p16, hand_npy("<f2", "(2,)", &hb)).unwrap();
    let a = npy::read_npy(&p16).unwrap();
    assert_eq!(a.values, halfs.map(half::f16::to_f32));

    // Wrong shapes and non-finite points are refused, naming the file.
    let e = npy::read_npy_points(&p1).unwrap_err().to_string();
    assert!(e.contains("dist.npy") && e.contains("(n, 3)"), "{e}");
    let pnan = d.path().join("nan.npy");
    npy::write_npy(&pnan, &[1, 3], &[0.0, f32::NAN, 0.0], ValueType::F32).unwrap();
    let e = npy::read_npy_points(&pnan).unwrap_err().to_string();
    assert!(e.contains("point 0"), "{e}");
    // Zero points is a valid (empty) query.
    let p0 = d.path().join("empty.npy");
    npy::write_npy(&p0, &[0, 3], &[], ValueType::F32).unwrap();
    assert!(npy::read_npy_points(&p0).unwrap().is_empty());
}

fn f64s_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// An NPY 1.0 file built by hand (header padded to 64 bytes as NumPy does).
fn hand_npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    hand_npy_dict(
        &format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}"),
        data,
    )
}

fn hand_npy_dict(dict: &str, data: &[u8]) -> Vec<u8> {
    let mut h = dict.to_string();
    while !(10 + h.len() + 1).is_multiple_of(64) {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    out.extend_from_slice(data);
    out
}

#[test]
fn npy_refuses_fortran_order_big_endian_and_a_missing_sidecar() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("f.npy");
    let data = vec![0u8; 2 * 3 * 4];
    std::fs::write(
        &p,
        hand_npy_dict(
            "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }",
            &data,
        ),
    )
    .unwrap();
    let e = npy::read_npy(&p).unwrap_err().to_string();
    assert!(e.contains("f.npy") && e.contains("Fortran"), "{e}");
    std::fs::write(&p, hand_npy(">f4", "(2, 3)", &data)).unwrap();
    let e = npy::read_npy(&p).unwrap_err().to_string();
    assert!(e.contains("big-endian"), "{e}");

    let g = test_grid();
    let pg = d.path().join("g.npy");
    io::save(&pg, &g, &test_meta(), GridFormat::Npy, ValueType::F32).unwrap();
    std::fs::remove_file(npy::sidecar_path(&pg)).unwrap();
    let e = io::load(&pg).unwrap_err();
    assert!(matches!(e, Error::MissingResource { .. }), "{e}");
    assert!(e.to_string().contains("g.npy.json"), "{e}");
}

#[test]
fn exr_atlas_pixels_and_attributes_match_the_grid() {
    use exr::prelude::traits::*;
    use exr::prelude::{AttributeValue, FlatSamples, Text};

    let d = tempfile::tempdir().unwrap();
    let g = test_grid();
    let p = d.path().join("g.exr");
    io::save(&p, &g, &test_meta(), GridFormat::Exr, ValueType::F32).unwrap();
    // Read with the exr crate directly, not through sdfbake's reader.
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(&p)
        .unwrap();
    let layer = image.layer_data;
    let dims = g.spec().dims;
    let (w, h) = (dims.x as usize, (dims.y * dims.z) as usize);
    assert_eq!((layer.size.0, layer.size.1), (w, h));
    assert_eq!(layer.channel_data.list.len(), 1);
    let ch = &layer.channel_data.list[0];
    assert_eq!(ch.name, Text::from("sdf"));
    let FlatSamples::F32(px) = &ch.sample_data else {
        panic!("expected an f32 channel")
    };
    for k in 0..dims.z {
        for j in 0..dims.y {
            for i in 0..dims.x {
                let (x, y) = (i as usize, (k * dims.y + j) as usize);
                assert_eq!(
                    px[y * w + x].to_bits(),
                    g.value_at_index(i, j, k).to_bits(),
                    "pixel ({x}, {y}) vs sample [{i}, {j}, {k}]"
                );
            }
        }
    }
    let a = |n: &str| layer.attributes.other.get(&Text::from(n)).cloned();
    assert_eq!(
        a("dims"),
        Some(AttributeValue::IntVec3((
            dims.x as i32,
            dims.y as i32,
            dims.z as i32
        )))
    );
    let o = g.spec().origin;
    assert_eq!(
        a("origin"),
        Some(AttributeValue::FloatVec3((o.x, o.y, o.z)))
    );
    assert_eq!(
        a("voxelSize"),
        Some(AttributeValue::F32(g.spec().voxel_size))
    );
    let Some(AttributeValue::Matrix4x4(m)) = a("voxelToWorld") else {
        panic!("no voxelToWorld")
    };
    // Row-vector convention: (i, j, k, 1) * M is the world position of sample [i, j, k].
    let (i, j, k) = (3.0f32, 7.0, 2.0);
    let v = [i, j, k, 1.0];
    let world: Vec<f32> = (0..4)
        .map(|c| (0..4).map(|r| v[r] * m[r * 4 + c]).sum())
        .collect();
    let want = g.spec().position(3, 7, 2);
    assert!((Vec3::new(world[0], world[1], world[2]) - want).length() < 1e-6);
    assert_eq!(world[3], 1.0);

    // Through sdfbake's reader as well.
    let (back, meta) = io::load(&p).unwrap();
    assert_same_grid(&back, &g, ValueType::F32);
    assert_eq!(meta.source, "bunny ü.obj");
}

/// Every format's files, for the hostile-input tests.
fn all_files(dir: &Path) -> Vec<(GridFormat, PathBuf)> {
    let g = test_grid();
    let mut out = Vec::new();
    for format in GridFormat::ALL {
        for vt in [ValueType::F32, ValueType::F16] {
            let p = path_for(dir, format, vt);
            io::save(&p, &g, &test_meta(), format, vt).unwrap();
            out.push((format, p));
        }
    }
    out
}

fn must_fail(p: &Path, what: &str) -> String {
    match io::load(p) {
        Ok(_) => panic!("{}: {what}: loaded without error", p.display()),
        Err(e) => {
            let msg = e.to_string();
            let name = p.file_name().unwrap().to_str().unwrap();
            assert!(
                msg.contains(name),
                "{what}: error does not name the file: {msg}"
            );
            msg
        }
    }
}

#[test]
fn truncated_files_are_errors_never_panics() {
    let d = tempfile::tempdir().unwrap();
    for (format, p) in all_files(d.path()) {
        let good = std::fs::read(&p).unwrap();
        let n = good.len();
        let mut cuts: Vec<usize> = vec![0, 1, 3, 4, 6, 7, 8, 9, 10, 12, 20, 40, 56, 63, 64, 65];
        cuts.extend([n / 4, n / 2, 3 * n / 4, n - 9, n - 5, n - 4, n - 3, n - 1]);
        // Every byte of the first 400 for good measure: headers are where parsers go wrong.
        cuts.extend(0..400.min(n));
        let t = d.path().join(format!("trunc.{}", format.extension()));
        for cut in cuts.into_iter().filter(|&c| c < n) {
            std::fs::write(&t, &good[..cut]).unwrap();
            if format == GridFormat::Npy {
                std::fs::copy(npy::sidecar_path(&p), npy::sidecar_path(&t)).unwrap();
            }
            must_fail(&t, &format!("{format} cut at {cut} of {n}"));
        }
    }
}

#[test]
fn wrong_magic_and_unknown_versions_are_refused() {
    let d = tempfile::tempdir().unwrap();
    for (format, p) in all_files(d.path()) {
        let good = std::fs::read(&p).unwrap();
        let mut b = good.clone();
        b[0] ^= 0x20;
        std::fs::write(&p, &b).unwrap();
        let e = must_fail(&p, "flipped magic");
        assert!(e.contains("not a grid file"), "{e}");

        let mut b = good.clone();
        match format {
            GridFormat::Native => b[8] = 2,
            GridFormat::Npy => b[6] = 9,
            // The EXR version byte (2 for every current OpenEXR file).
            GridFormat::Exr => b[4] = 3,
        }
        std::fs::write(&p, &b).unwrap();
        let e = must_fail(&p, "bumped version");
        if format != GridFormat::Exr {
            assert!(e.contains("version"), "{e}");
        }
    }
}

fn put_u32(b: &mut [u8], off: usize, v: u32) {
    b[off..off + 4].copy_from_slice(&v.to_le_bytes());
}

fn put_f32(b: &mut [u8], off: usize, v: f32) {
    b[off..off + 4].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn native_huge_dims_nan_header_and_corruption_are_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("g.sdfb");
    let g = test_grid();
    io::save(&p, &g, &test_meta(), GridFormat::Native, ValueType::F32).unwrap();
    let good = std::fs::read(&p).unwrap();

    // 10^6 cubed: beyond MAX_DIM.
    let mut b = good.clone();
    for a in 0..3 {
        put_u32(&mut b, 24 + 4 * a, 1_000_000);
    }
    std::fs::write(&p, &b).unwrap();
    must_fail(&p, "dims 10^6 cubed");

    // The largest dims a spec accepts, with a payload length that agrees: 2^50 bytes declared,
    // refused against the file length before any allocation.
    let mut b = good.clone();
    for a in 0..3 {
        put_u32(&mut b, 24 + 4 * a, 65_536);
    }
    b[56..64].copy_from_slice(&(65_536u64.pow(3) * 4).to_le_bytes());
    std::fs::write(&p, &b).unwrap();
    let e = must_fail(&p, "dims 65536 cubed");
    assert!(e.contains("truncated"), "{e}");

    // NaN, infinite or non-positive spec fields.
    for (off, v) in [
        (36, f32::NAN),
        (44, f32::INFINITY),
        (48, f32::NAN),
        (48, 0.0),
        (48, -0.1),
    ] {
        let mut b = good.clone();
        put_f32(&mut b, off, v);
        std::fs::write(&p, &b).unwrap();
        must_fail(&p, &format!("{v} at offset {off}"));
    }
    // Absurd metadata length.
    let mut b = good.clone();
    put_u32(&mut b, 52, u32::MAX);
    std::fs::write(&p, &b).unwrap();
    must_fail(&p, "meta length 2^32-1");

    // Any single corrupted byte is caught; in the values it is the checksum that says so. A
    // small grid keeps the byte-by-byte loop quick.
    let small = bake_field(&FIXTURE_SPHERE, &fixture_spec(), None);
    io::save(&p, &small, &test_meta(), GridFormat::Native, ValueType::F32).unwrap();
    let good = std::fs::read(&p).unwrap();
    let m = u32::from_le_bytes(good[52..56].try_into().unwrap()) as usize;
    let value_byte = 64 + m + 4 * 17 + 1;
    for at in 0..good.len() {
        let mut b = good.clone();
        b[at] ^= 0x10;
        std::fs::write(&p, &b).unwrap();
        let e = must_fail(&p, &format!("flipped byte {at}"));
        if at == value_byte || (64..64 + m).contains(&at) {
            assert!(e.contains("checksum"), "byte {at}: {e}");
        }
    }
    // Trailing garbage is refused too.
    let mut b = good.clone();
    b.extend_from_slice(b"junk");
    std::fs::write(&p, &b).unwrap();
    must_fail(&p, "trailing bytes");
}

#[test]
fn npy_huge_shapes_and_bad_sidecars_are_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("huge.npy");
    // 10^6 cubed floats declared, a few bytes present.
    std::fs::write(
        &p,
        hand_npy("<f4", "(1000000, 1000000, 1000000)", &[0u8; 64]),
    )
    .unwrap();
    let e = npy::read_npy(&p).unwrap_err().to_string();
    assert!(e.contains("huge.npy") && e.contains("truncated"), "{e}");
    // A shape whose byte count overflows 64 bits.
    std::fs::write(
        &p,
        hand_npy("<f8", "(4294967296, 4294967296, 4)", &[0u8; 64]),
    )
    .unwrap();
    assert!(npy::read_npy(&p).is_err());

    let g = test_grid();
    let pg = d.path().join("g.npy");
    io::save(&pg, &g, &test_meta(), GridFormat::Npy, ValueType::F32).unwrap();
    let car_path = npy::sidecar_path(&pg);
    let car = std::fs::read_to_string(&car_path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&car).unwrap();
    let with = |key: &str, val: serde_json::Value| {
        let mut v = v.clone();
        v[key] = val;
        serde_json::to_string(&v).unwrap()
    };
    for (what, text) in [
        (
            "dims 10^6",
            with("dims", serde_json::json!([1_000_000, 1_000_000, 1_000_000])),
        ),
        (
            "dims that disagree with the shape",
            with("dims", serde_json::json!([9, 11, 13])),
        ),
        ("zero voxel", with("voxel_size", serde_json::json!(0.0))),
        (
            "null origin (NaN in JSON)",
            with("origin", serde_json::json!([null, 0.0, 0.0])),
        ),
        ("overflowing voxel", "{\"voxel_size\": 1e999}".to_string()),
        (
            "other sign convention",
            with("sign_convention", serde_json::json!("positive inside")),
        ),
        ("future version", with("version", serde_json::json!(2))),
        ("not JSON", "{".to_string()),
    ] {
        std::fs::write(&car_path, text).unwrap();
        let e = io::load(&pg).unwrap_err().to_string();
        assert!(e.contains("g.npy"), "{what}: {e}");
    }
}

/// Finds an EXR attribute by name and returns the offset of its value bytes.
fn exr_attr_value_offset(b: &[u8], name: &str, ty: &str) -> usize {
    let mut pat = name.as_bytes().to_vec();
    pat.push(0);
    pat.extend_from_slice(ty.as_bytes());
    pat.push(0);
    let at = b
        .windows(pat.len())
        .position(|w| w == pat)
        .unwrap_or_else(|| panic!("attribute {name} not found"));
    at + pat.len() + 4 // skip the i32 size
}

#[test]
fn exr_huge_dims_nan_attributes_and_contradictions_are_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("g.exr");
    let g = test_grid();
    io::save(&p, &g, &test_meta(), GridFormat::Exr, ValueType::F32).unwrap();
    let good = std::fs::read(&p).unwrap();
    let dims_at = exr_attr_value_offset(&good, "dims", "v3i");
    let voxel_at = exr_attr_value_offset(&good, "voxelSize", "float");
    let origin_at = exr_attr_value_offset(&good, "origin", "v3f");
    let window_at = exr_attr_value_offset(&good, "dataWindow", "box2i");

    let mut b = good.clone();
    for a in 0..3 {
        put_u32(&mut b, dims_at + 4 * a, 1_000_000);
    }
    std::fs::write(&p, &b).unwrap();
    must_fail(&p, "dims 10^6 cubed");

    // Dims and data window that agree with each other (65536 x 65536 x 2, an atlas of
    // 65536 x 131072 pixels, 32 GiB), in a file of a few kilobytes.
    let mut b = good.clone();
    for (a, v) in [65_536u32, 65_536, 2].into_iter().enumerate() {
        put_u32(&mut b, dims_at + 4 * a, v);
    }
    put_u32(&mut b, window_at + 8, 65_535);
    put_u32(&mut b, window_at + 12, 131_071);
    std::fs::write(&p, &b).unwrap();
    let e = must_fail(&p, "huge consistent dims");
    // Refused by the size check, before the exr crate allocates a pixel buffer.
    assert!(e.contains("more than a"), "{e}");

    // Dims that disagree with the image size.
    let mut b = good.clone();
    put_u32(&mut b, dims_at + 8, 3);
    std::fs::write(&p, &b).unwrap();
    let e = must_fail(&p, "dims vs image size");
    assert!(e.contains("atlas"), "{e}");

    for (off, v) in [
        (voxel_at, f32::NAN),
        (voxel_at, -1.0),
        (origin_at + 4, f32::NAN),
    ] {
        let mut b = good.clone();
        put_f32(&mut b, off, v);
        std::fs::write(&p, &b).unwrap();
        must_fail(&p, &format!("{v} in an attribute"));
    }
    // A voxel size that disagrees with the voxel-to-world matrix.
    let mut b = good.clone();
    put_f32(&mut b, voxel_at, 0.5);
    std::fs::write(&p, &b).unwrap();
    let e = must_fail(&p, "matrix contradiction");
    assert!(e.contains("voxelToWorld"), "{e}");
    // An unknown sdfbake grid version.
    let mut b = good.clone();
    let ver_at = exr_attr_value_offset(&good, "sdfbakeGridVersion", "int");
    put_u32(&mut b, ver_at, 7);
    std::fs::write(&p, &b).unwrap();
    let e = must_fail(&p, "grid version 7");
    assert!(e.contains("version 7"), "{e}");

    // Random single-byte corruption anywhere: an error or a grid, never a panic. EXR has no
    // checksum, so a flipped pixel byte loads as a different value; that is the format's limit.
    for at in (0..good.len()).step_by(7) {
        let mut b = good.clone();
        b[at] = b[at].wrapping_add(0x41);
        std::fs::write(&p, &b).unwrap();
        let _ = io::load(&p);
    }
}

#[test]
fn nan_values_and_f16_overflow_are_refused_on_write() {
    let d = tempfile::tempdir().unwrap();
    let spec = GridSpec::new(Vec3::ZERO, 1.0, UVec3::splat(2)).unwrap();
    let mut v = vec![1.0f32; 8];
    v[5] = f32::NAN;
    let nan = DenseGrid::new(spec, v).unwrap();
    let mut v = vec![1.0f32; 8];
    v[3] = 70_000.0;
    let big = DenseGrid::new(spec, v).unwrap();
    for format in GridFormat::ALL {
        let p = d.path().join(format!("bad.{}", format.extension()));
        let e = io::save(&p, &nan, &GridMeta::default(), format, ValueType::F32).unwrap_err();
        assert!(e.to_string().contains("[1, 0, 1]"), "{e}");
        let e = io::save(&p, &big, &GridMeta::default(), format, ValueType::F16).unwrap_err();
        assert!(e.to_string().contains("f16"), "{e}");
        // f32 holds it; and nothing was left behind by the refused writes.
        io::save(&p, &big, &GridMeta::default(), format, ValueType::F32).unwrap();
        assert_same_grid(&io::load(&p).unwrap().0, &big, ValueType::F32);
    }
    // Infinite values are a legitimate "far away" and survive every format.
    let mut v = vec![1.0f32; 8];
    v[0] = f32::INFINITY;
    let inf = DenseGrid::new(spec, v).unwrap();
    for format in GridFormat::ALL {
        for vt in [ValueType::F32, ValueType::F16] {
            let p = d.path().join(format!("inf_{vt}.{}", format.extension()));
            io::save(&p, &inf, &GridMeta::default(), format, vt).unwrap();
            assert_same_grid(&io::load(&p).unwrap().0, &inf, vt);
        }
    }
}

#[test]
fn a_failed_write_leaves_the_previous_file_intact() {
    let d = tempfile::tempdir().unwrap();
    let g = test_grid();
    for format in GridFormat::ALL {
        let p = d.path().join(format!("keep.{}", format.extension()));
        io::save(&p, &g, &test_meta(), format, ValueType::F32).unwrap();
        let before = std::fs::read(&p).unwrap();
        let e = io::write_atomic(&p, |w| {
            use std::io::Write;
            w.write_all(&[0xAB; 300_000])
                .map_err(|e| Error::io(&p, e))?;
            Err(Error::InvalidArgument("simulated failure midway".into()))
        })
        .unwrap_err();
        assert!(e.to_string().contains("midway"));
        assert_eq!(std::fs::read(&p).unwrap(), before);
        assert_same_grid(&io::load(&p).unwrap().0, &g, ValueType::F32);
    }
    // No temporary files left: only the grids and the NPY sidecar.
    let mut names: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["keep.exr", "keep.npy", "keep.npy.json", "keep.sdfb"]
    );

    // Writing into a missing directory fails up front and names the path.
    let bad = d.path().join("no/such/dir/g.sdfb");
    let e = io::check_writable(&bad).unwrap_err().to_string();
    assert!(e.contains("g.sdfb"), "{e}");
    assert!(io::save(&bad, &g, &test_meta(), GridFormat::Native, ValueType::F32).is_err());
}

// ---------------------------------------------------------------------------------------------
// Committed fixtures of the native format.

/// The analytic field of the fixtures: distance to a sphere of radius 0.8 at the origin,
/// computed in f64 and rounded once to f32.
const FIXTURE_SPHERE: Sphere = Sphere {
    center: [0.0, 0.0, 0.0],
    radius: 0.8,
};

/// 5 x 4 x 3 samples, origin (-1, -0.75, -0.5), voxel 0.5: every sample position is exact in
/// f32 and f64, so the field value at each sample is fixed by IEEE arithmetic alone.
fn fixture_spec() -> GridSpec {
    GridSpec::new(Vec3::new(-1.0, -0.75, -0.5), 0.5, UVec3::new(5, 4, 3)).unwrap()
}

fn fixture_meta() -> GridMeta {
    GridMeta::new("analytic sphere")
        .with_sign_method("analytic")
        .with_param("radius", "0.8")
        .with_param("center", "0 0 0")
}

fn fixture_path(vt: ValueType) -> PathBuf {
    common::data_dir().join(format!("fixtures/grid_v1_sphere_{vt}.sdfb"))
}

/// Writes the fixtures exactly as the committed ones were made:
/// `cargo test --test grid_io -- --ignored regenerate_grid_fixtures`. Only after a deliberate
/// format change (with a version bump).
#[test]
#[ignore = "regenerates data/fixtures; run only after a deliberate format change"]
fn regenerate_grid_fixtures() {
    let g = bake_field(&FIXTURE_SPHERE, &fixture_spec(), None);
    for vt in [ValueType::F32, ValueType::F16] {
        io::save(
            fixture_path(vt),
            &g,
            &fixture_meta(),
            GridFormat::Native,
            vt,
        )
        .unwrap();
    }
}

#[test]
fn committed_fixtures_hold_the_documented_header_and_the_analytic_field() {
    for vt in [ValueType::F32, ValueType::F16] {
        let path = fixture_path(vt);
        let b = std::fs::read(&path).unwrap();
        // Raw bytes at the documented offsets, independent of the reader.
        let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        let f32_at = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        assert_eq!(&b[..8], b"SDFBGRID");
        assert_eq!(u32_at(8), 1, "version");
        assert_eq!(u32_at(12), 0, "layout dense");
        assert_eq!(u32_at(16), if vt == ValueType::F16 { 1 } else { 0 });
        assert_eq!(u32_at(20), 0, "negative inside");
        assert_eq!([u32_at(24), u32_at(28), u32_at(32)], [5, 4, 3]);
        assert_eq!([f32_at(36), f32_at(40), f32_at(44)], [-1.0, -0.75, -0.5]);
        assert_eq!(f32_at(48), 0.5);
        let m = u32_at(52) as usize;
        let plen = u64::from_le_bytes(b[56..64].try_into().unwrap()) as usize;
        assert_eq!(plen, 60 * vt.size_bytes());
        assert_eq!(b.len(), 68 + m + plen);
        let json: serde_json::Value = serde_json::from_slice(&b[64..64 + m]).unwrap();
        assert_eq!(
            json,
            serde_json::json!({"source": "analytic sphere", "sign_method": "analytic",
                "params": [["radius", "0.8"], ["center", "0 0 0"]]})
        );
        // The values, recomputed here from the formula (in f64, as the sample positions are
        // exact), and rounded to the stored type.
        let payload = &b[64 + m..64 + m + plen];
        for k in 0..3 {
            for j in 0..4 {
                for i in 0..5 {
                    let n = i + 5 * (j + 4 * k);
                    let pos = [
                        -1.0 + 0.5 * i as f64,
                        -0.75 + 0.5 * j as f64,
                        -0.5 + 0.5 * k as f64,
                    ];
                    let want = vt.quantize(FIXTURE_SPHERE.at(pos));
                    let got = match vt {
                        ValueType::F32 => {
                            f32::from_le_bytes(payload[4 * n..4 * n + 4].try_into().unwrap())
                        }
                        ValueType::F16 => half::f16::from_bits(u16::from_le_bytes(
                            payload[2 * n..2 * n + 2].try_into().unwrap(),
                        ))
                        .to_f32(),
                    };
                    assert_eq!(got.to_bits(), want.to_bits(), "{vt} sample [{i}, {j}, {k}]");
                }
            }
        }
        // And through the reader.
        let (g, meta) = io::load(&path).unwrap();
        assert_eq!(*g.spec(), fixture_spec());
        assert_eq!(
            meta,
            GridMeta {
                value_type: vt,
                ..fixture_meta()
            }
        );
        let h = native::read_header(&path).unwrap();
        assert_eq!((h.version, h.layout), (1, native::Layout::Dense));
        for (n, v) in g.values().iter().enumerate() {
            let off = n * vt.size_bytes();
            let raw = match vt {
                ValueType::F32 => f32::from_le_bytes(payload[off..off + 4].try_into().unwrap()),
                ValueType::F16 => half::f16::from_bits(u16::from_le_bytes(
                    payload[off..off + 2].try_into().unwrap(),
                ))
                .to_f32(),
            };
            assert_eq!(v.to_bits(), raw.to_bits());
        }
    }
}

#[test]
fn the_writer_still_produces_the_committed_fixtures_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let g = bake_field(&FIXTURE_SPHERE, &fixture_spec(), None);
    for vt in [ValueType::F32, ValueType::F16] {
        let p = d.path().join("fixture.sdfb");
        io::save(&p, &g, &fixture_meta(), GridFormat::Native, vt).unwrap();
        assert!(
            std::fs::read(&p).unwrap() == std::fs::read(fixture_path(vt)).unwrap(),
            "the native writer no longer reproduces {}: if the format changed on purpose, bump \
             native::VERSION and regenerate (see regenerate_grid_fixtures)",
            fixture_path(vt).display()
        );
    }
}

#[test]
fn nan_samples_in_files_are_refused_on_load_naming_the_sample() {
    let d = tempfile::tempdir().unwrap();
    let g = test_grid();
    let nan = f32::NAN.to_le_bytes();

    // Native: a NaN value with a checksum that agrees, so only the NaN check can catch it.
    let p = d.path().join("g.sdfb");
    io::save(&p, &g, &test_meta(), GridFormat::Native, ValueType::F32).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    let m = u32::from_le_bytes(b[52..56].try_into().unwrap()) as usize;
    let at = 64 + m + 4 * 17;
    b[at..at + 4].copy_from_slice(&nan);
    let n = b.len();
    let crc = crc32fast::hash(&b[..n - 4]);
    b[n - 4..].copy_from_slice(&crc.to_le_bytes());
    std::fs::write(&p, &b).unwrap();
    let e = must_fail(&p, "NaN in native values");
    // Index 17 of a 13 x 11 x 9 grid is sample [4, 1, 0].
    assert!(e.contains("[4, 1, 0] is NaN"), "{e}");

    // NPY: the data section is plain floats.
    let p = d.path().join("g.npy");
    io::save(&p, &g, &test_meta(), GridFormat::Npy, ValueType::F32).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    let data = b.len() - 4 * g.values().len();
    b[data + 4 * 17..data + 4 * 17 + 4].copy_from_slice(&nan);
    std::fs::write(&p, &b).unwrap();
    let e = must_fail(&p, "NaN in NPY values");
    assert!(e.contains("[4, 1, 0] is NaN"), "{e}");

    // EXR, uncompressed scan lines: the file ends with the last pixel of the last row.
    let p = d.path().join("g.exr");
    io::save(&p, &g, &test_meta(), GridFormat::Exr, ValueType::F32).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    let n = b.len();
    b[n - 4..].copy_from_slice(&nan);
    std::fs::write(&p, &b).unwrap();
    let e = must_fail(&p, "NaN in EXR pixels");
    assert!(e.contains("[12, 10, 8] is NaN"), "{e}");
}

#[test]
fn an_npy_grid_made_by_hand_with_a_minimal_sidecar_loads() {
    // What a Python user writes: np.save of a float32 (nz, ny, nx) array, plus the six required
    // sidecar keys with ordinary decimals.
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("mine.npy");
    let (nx, ny, nz) = (3usize, 2usize, 2usize);
    // value = 100 k + 10 j + i, so every element says where it belongs.
    let vals: Vec<f32> = (0..nz * ny * nx)
        .map(|n| (100 * (n / (nx * ny)) + 10 * ((n / nx) % ny) + n % nx) as f32)
        .collect();
    let bytes: Vec<u8> = vals.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&p, hand_npy("<f4", "(2, 2, 3)", &bytes)).unwrap();
    std::fs::write(
        npy::sidecar_path(&p),
        r#"{"format": "sdfbake-npy-grid", "version": 1, "dims": [3, 2, 2],
            "origin": [0.1, -2, 3.5], "voxel_size": 0.25, "sign_convention": "negative inside"}"#,
    )
    .unwrap();
    let (g, meta) = io::load(&p).unwrap();
    assert_eq!(g.spec().dims, UVec3::new(3, 2, 2));
    assert_eq!(g.spec().origin, Vec3::new(0.1, -2.0, 3.5));
    assert_eq!(g.spec().voxel_size, 0.25);
    assert_eq!(g.value_at_index(2, 1, 0), 12.0);
    assert_eq!(g.value_at_index(1, 0, 1), 101.0);
    assert_eq!(meta, GridMeta::default());
}

/// A reader of the native format written from its documented byte layout alone, in Python's
/// standard library (struct, zlib.crc32): an oracle that shares no code with the Rust reader.
const PY_NATIVE_READER: &str = r#"
import json, struct, sys, zlib
b = open(sys.argv[1], "rb").read()
assert b[:8] == b"SDFBGRID"
version, layout, vtype, sign = struct.unpack_from("<4I", b, 8)
assert (version, layout, sign) == (1, 0, 0)
nx, ny, nz = struct.unpack_from("<3I", b, 24)
origin = struct.unpack_from("<3f", b, 36)
(h,) = struct.unpack_from("<f", b, 48)
(m,) = struct.unpack_from("<I", b, 52)
(p,) = struct.unpack_from("<Q", b, 56)
assert len(b) == 68 + m + p
(crc,) = struct.unpack_from("<I", b, 64 + m + p)
assert zlib.crc32(b[: 64 + m + p]) == crc, "crc"
meta = json.loads(b[64 : 64 + m])
fmt = "<%d%s" % (nx * ny * nz, "f" if vtype == 0 else "e")
vals = struct.unpack_from(fmt, b, 64 + m)
print(json.dumps({"dims": [nx, ny, nz], "origin": origin, "h": h, "vtype": vtype,
                  "meta": meta, "values": vals}))
"#;

#[test]
fn an_independent_python_reader_agrees_with_the_native_files() {
    if Command::new("python3")
        .args(["-c", "pass"])
        .output()
        .is_err()
    {
        common::skip("python3 not found; independent native-format reader not run");
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let g = test_grid();
    let mut files = vec![
        (fixture_path(ValueType::F32), ValueType::F32),
        (fixture_path(ValueType::F16), ValueType::F16),
    ];
    for vt in [ValueType::F32, ValueType::F16] {
        let p = d.path().join(format!("g_{vt}.sdfb"));
        io::save(&p, &g, &test_meta(), GridFormat::Native, vt).unwrap();
        files.push((p, vt));
    }
    for (p, vt) in files {
        let out = Command::new("python3")
            .args(["-c", PY_NATIVE_READER])
            .arg(&p)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let (grid, meta) = io::load(&p).unwrap();
        let s = grid.spec();
        assert_eq!(v["dims"], serde_json::json!(s.dims.to_array()));
        for a in 0..3 {
            assert_eq!(v["origin"][a].as_f64().unwrap() as f32, s.origin[a]);
        }
        assert_eq!(v["h"].as_f64().unwrap() as f32, s.voxel_size);
        assert_eq!(v["vtype"], if vt == ValueType::F16 { 1 } else { 0 });
        assert_eq!(v["meta"]["source"], meta.source.as_str());
        // Python holds each f32 (or f16) exactly as a double; JSON keeps the double exactly.
        let py: Vec<f32> = v["values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        assert_eq!(py.len(), grid.values().len());
        for (n, (a, b)) in py.iter().zip(grid.values()).enumerate() {
            assert_eq!(a.to_bits(), b.to_bits(), "{}: value {n}", p.display());
        }
    }
}
