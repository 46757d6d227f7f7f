//! README's Python reader of the native format, taken from README.md itself and run with
//! `/usr/bin/python3` + numpy on a band grid (layout 1) and a dense one (layout 0): the mask
//! of exact samples is the grid's (stored and not clamped), stored values are bit for bit, and
//! the densified values outside the band match `SparseGrid::to_dense` (up to float rounding).
//! Skips loudly without numpy.

use crate::common;

use std::process::Command;

use sdfbake::grid::io::{self, native::AnyGrid};

/// The ```python block of README.md that defines `load_sdfb`.
fn readme_reader() -> String {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    readme
        .split("```python")
        .skip(1)
        .map(|b| b.split("```").next().unwrap())
        .find(|b| b.contains("def load_sdfb"))
        .expect("README.md has a python block defining load_sdfb")
        .to_string()
}

#[test]
fn readme_python_reader_reads_both_native_layouts() {
    let ok = Command::new("/usr/bin/python3")
        .args(["-c", "import numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        common::skip(
            "README reader not run: /usr/bin/python3 cannot import numpy (Debian package python3-numpy)",
        );
        return;
    }
    let dir = common::TempDir::new("band-reader");
    let mesh = common::data_dir().join("bunny.obj");
    let band = dir.path().join("band.sdfb");
    let dense = dir.path().join("dense.sdfb");
    for (out, extra) in [(&band, Some("3")), (&dense, None)] {
        let mut args = vec![
            "bake".to_string(),
            mesh.display().to_string(),
            "--res".into(),
            "44".into(),
            "-o".into(),
            out.display().to_string(),
        ];
        if let Some(b) = extra {
            args.extend(["--band".into(), b.into()]);
        }
        let o = Command::new(env!("CARGO_BIN_EXE_sdfbake"))
            .args(&args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let script = format!(
        "{}\nimport sys\nsdf, stored, origin, h, meta = load_sdfb(sys.argv[1])\n\
         sdf.astype('<f4').tofile(sys.argv[2])\nstored.astype('u1').tofile(sys.argv[3])\n\
         print(meta['source'], h, *origin)\n",
        readme_reader()
    );
    for path in [&band, &dense] {
        let vals = dir.path().join("vals.bin");
        let mask = dir.path().join("mask.bin");
        let o = Command::new("/usr/bin/python3")
            .args(["-c", &script])
            .arg(path)
            .arg(&vals)
            .arg(&mask)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.starts_with("bunny.obj "), "{stdout}");
        let v: Vec<f32> = std::fs::read(&vals)
            .unwrap()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let m = std::fs::read(&mask).unwrap();
        let (grid, _) = io::load_any(path).unwrap();
        match grid {
            AnyGrid::Dense(g) => {
                assert!(m.iter().all(|&x| x == 1));
                assert!(
                    v.iter()
                        .zip(g.values())
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
            }
            AnyGrid::Sparse(s) => {
                let want = s.to_dense();
                let d = s.spec().dims;
                let (mut n_stored, mut n_empty, mut n_clamped) = (0, 0, 0);
                for k in 0..d.z {
                    for j in 0..d.y {
                        for i in 0..d.x {
                            let at = (i + d.x * (j + d.y * k)) as usize;
                            let w = want.value_at_index(i, j, k);
                            match s.stored(i, j, k) {
                                Some(x) => {
                                    // Exact, unless clamped.
                                    let exact = u8::from(!s.is_clamped(x));
                                    assert_eq!(m[at], exact, "[{i},{j},{k}] stored: {x}");
                                    assert_eq!(v[at].to_bits(), x.to_bits(), "[{i},{j},{k}]");
                                    n_stored += 1;
                                    n_clamped += usize::from(exact == 0);
                                }
                                None => {
                                    assert_eq!(m[at], 0, "[{i},{j},{k}] empty");
                                    assert!(
                                        (v[at] - w).abs() <= 1e-5 * w.abs().max(1.0)
                                            && v[at].is_sign_negative() == w.is_sign_negative()
                                            && v[at].abs() >= s.floor(),
                                        "[{i},{j},{k}]: reader {} vs {w}",
                                        v[at]
                                    );
                                    n_empty += 1;
                                }
                            }
                        }
                    }
                }
                // The bundled bunny is closed: its band has clamped samples.
                assert!(
                    n_stored > 0 && n_empty > 0 && n_clamped > 0,
                    "{n_stored} {n_empty} {n_clamped}"
                );
            }
        }
    }
}
