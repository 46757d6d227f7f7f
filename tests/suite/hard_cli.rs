//! Hard cases as a user meets them, through the real binary: a sheet thinner than a voxel
//! (`eval` says how much of its inside the grid lost), grazing rays in `render` (capped at
//! `--max-steps`, counted apart), a camera inside a solid.

use crate::common;

use std::process::Command;

fn sdfbake(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sdfbake"))
        .args(args)
        .output()
        .expect("run sdfbake");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A closed slab 2 x 2 x `t` as OBJ text (outward winding).
fn slab_obj(t: f32) -> String {
    let mut s = String::new();
    for z in [-t / 2.0, t / 2.0] {
        for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            s.push_str(&format!("v {x} {y} {z}\n"));
        }
    }
    // Bottom (facing -z), top (+z), then the four sides.
    for f in [
        [1, 4, 3, 2],
        [5, 6, 7, 8],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 4, 8, 7],
        [4, 1, 5, 8],
    ] {
        s.push_str(&format!("f {} {} {} {}\n", f[0], f[1], f[2], f[3]));
    }
    s
}

#[test]
fn eval_says_how_much_of_a_sheet_thinner_than_a_voxel_is_lost() {
    let dir = common::TempDir::new("hard-cli-sheet");
    let h = 0.1f32;
    let mesh = dir.write("slab.obj", slab_obj(h / 4.0));
    let grid = dir.path().join("slab.sdfb");
    let (m, g) = (mesh.to_str().unwrap(), grid.to_str().unwrap());
    // --voxel 0.1 with the default padding centres the slab between two sample planes: z
    // needs 6 samples, so the slab's mid-plane is 2.5 voxels from the first.
    let (code, _, err) = sdfbake(&["bake", m, "-o", g, "--voxel", "0.1", "--json"]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = sdfbake(&["eval", g, "--reference", m, "--json", "--samples", "4000"]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let near = &j["near"];
    let inside = near["reference_inside"].as_u64().unwrap();
    // No sample lies inside the slab, so every inside point is lost, and those are all the
    // wrong signs there are.
    assert!(inside > 100, "{near}");
    assert_eq!(near["lost_inside"].as_u64(), Some(inside), "{near}");
    assert_eq!(near["false_inside"].as_u64(), Some(0));
    assert_eq!(near["wrong_sign"].as_u64(), Some(inside));
    // The human summary says so.
    let (code, out, _) = sdfbake(&["eval", g, "--reference", m, "--samples", "4000"]);
    assert_eq!(code, 0);
    assert!(
        out.contains(&format!(
            "{inside} of the {inside} near-surface points inside"
        )),
        "{out}"
    );
    assert!(out.contains("thinner than about a voxel"), "{out}");
    // A slab four voxels thick loses nothing.
    let thick = dir.write("thick.obj", slab_obj(4.0 * h));
    let tg = dir.path().join("thick.sdfb");
    let (t, tgs) = (thick.to_str().unwrap(), tg.to_str().unwrap());
    assert_eq!(sdfbake(&["bake", t, "-o", tgs, "--voxel", "0.1"]).0, 0);
    let (_, out, _) = sdfbake(&["eval", tgs, "--reference", t, "--json", "--samples", "4000"]);
    let j: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(j["near"]["lost_inside"].as_u64(), Some(0), "{}", j["near"]);
    assert!(j["near"]["reference_inside"].as_u64().unwrap() > 100);
}

#[test]
fn render_caps_grazing_rays_at_max_steps_and_counts_them() {
    let dir = common::TempDir::new("hard-cli-grazing");
    let png = dir.path().join("g.png");
    for (method, limit) in [("sphere", "48"), ("enhanced", "48")] {
        let (code, out, err) = sdfbake(&[
            "render",
            "scene:grazing",
            "-o",
            png.to_str().unwrap(),
            "--size",
            "64x48",
            "--method",
            method,
            "--max-steps",
            limit,
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let j: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        let (rays, hits, capped) = (
            j["rays"].as_u64().unwrap(),
            j["hits"].as_u64().unwrap(),
            j["capped"].as_u64().unwrap(),
        );
        assert_eq!(rays, 64 * 48);
        assert!(capped > 0 && hits > 0 && hits + capped <= rays, "{j}");
        assert!(j["max_steps"].as_u64().unwrap() <= 48, "{j}");
    }
}

#[test]
fn a_camera_inside_a_solid_sees_every_pixel_hit_at_zero() {
    let dir = common::TempDir::new("hard-cli-inside");
    let png = dir.path().join("in.png");
    let (code, out, err) = sdfbake(&[
        "render",
        "scene:sphere",
        "-o",
        png.to_str().unwrap(),
        "--size",
        "16x16",
        "--eye",
        "0,0,-0.5",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(j["hits"].as_u64(), Some(256), "{j}");
    assert_eq!(j["mean_steps"].as_f64(), Some(0.0), "{j}");
    // One ray from inside: a hit at t = 0 in 0 steps.
    let (code, out, _) = sdfbake(&[
        "ray",
        "scene:sphere",
        "--origin",
        "0,0,0",
        "--dir",
        "0,0,1",
        "--json",
    ]);
    assert_eq!(code, 0);
    let j: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(j["outcome"], "hit", "{j}");
    assert_eq!(j["t"].as_f64(), Some(0.0));
    assert_eq!(j["steps"].as_u64(), Some(0));
}
