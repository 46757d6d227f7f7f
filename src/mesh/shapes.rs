//! Triangle meshes of analytic shapes: icosphere, UV torus, cuboid, capsule.
//!
//! They are the project's own test meshes (written to `data/`) and the meshes whose exact
//! distance field is known, so they measure tessellation error. Every mesh is closed,
//! watertight after the exact weld (vertices are shared by index, never duplicated) and
//! outward-facing (counter-clockwise seen from outside, positive signed volume). Vertices lie on
//! the analytic surface up to `f32` rounding (computed in `f64`, rounded once), so each mesh is
//! inscribed in its shape. Axes follow the shared SDF vocabulary (Inigo Quilez, hg_sdf): the
//! torus lies in the xz plane around the y axis, the capsule runs along y; all are centred at
//! the origin.
//!
//! Parameters come from users, so bad ones are an [`Error::InvalidArgument`], never a panic;
//! resolutions are capped so that no call allocates more than a few hundred MB.

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

use glam::{DVec3, Vec3};

use super::TriMesh;
use crate::error::{Error, Result};

/// Most subdivisions of [`icosphere`]: 20 * 4^8 = 1,310,720 triangles.
pub const MAX_ICOSPHERE_SUBDIVISIONS: u32 = 8;

/// Most quads of [`uv_torus`] and [`capsule`] (`nu * nv`, `segments * rings`): 2^22.
pub const MAX_GRID_QUADS: u64 = 1 << 22;

fn positive(what: &str, v: f32) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(f64::from(v))
    } else {
        Err(Error::InvalidArgument(format!(
            "{what} must be finite and > 0, got {v}"
        )))
    }
}

fn finish(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Result<TriMesh> {
    TriMesh::new(
        positions.into_iter().map(DVec3::as_vec3).collect(),
        triangles,
    )
}

/// A sphere of `radius` around the origin: an icosahedron whose triangles are split in four
/// `subdivisions` times, new vertices pushed onto the sphere. `20 * 4^subdivisions` triangles,
/// all nearly equal in size (unlike a UV sphere, no poles). Inscribed, so its volume is a little
/// below `4/3 pi r^3`, the gap shrinking about 4x per subdivision.
///
/// Errors: `radius` not finite and positive, `subdivisions > MAX_ICOSPHERE_SUBDIVISIONS`.
pub fn icosphere(radius: f32, subdivisions: u32) -> Result<TriMesh> {
    let r = positive("icosphere radius", radius)?;
    if subdivisions > MAX_ICOSPHERE_SUBDIVISIONS {
        return Err(Error::InvalidArgument(format!(
            "icosphere subdivisions must be <= {MAX_ICOSPHERE_SUBDIVISIONS}, got {subdivisions}"
        )));
    }
    // The 12 vertices of an icosahedron are the cyclic permutations of (+-1, +-phi, 0).
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut unit: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        // One midpoint per edge, shared by both triangles of the edge: keeps the mesh closed.
        let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(tris.len() * 3 / 2);
        let mut midpoint = |a: u32, b: u32, unit: &mut Vec<DVec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                unit.push((unit[a as usize] + unit[b as usize]).normalize());
                (unit.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for &[a, b, c] in &tris {
            let ab = midpoint(a, b, &mut unit);
            let bc = midpoint(b, c, &mut unit);
            let ca = midpoint(c, a, &mut unit);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    finish(unit.into_iter().map(|p| p * r).collect(), tris)
}

/// A torus in the xz plane around the y axis: tube of radius `minor` whose centre circle has
/// radius `major`. `nu` segments around the y axis, `nv` around the tube; `2 * nu * nv`
/// triangles, genus 1. Vertices on the torus; volume tends to `2 pi^2 R r^2`.
///
/// Errors: radii not finite and positive, `minor >= major` (a self-intersecting spindle torus),
/// `nu` or `nv` below 3, more than [`MAX_GRID_QUADS`] quads.
pub fn uv_torus(major: f32, minor: f32, nu: u32, nv: u32) -> Result<TriMesh> {
    let big = positive("torus major radius", major)?;
    let small = positive("torus minor radius", minor)?;
    if small >= big {
        return Err(Error::InvalidArgument(format!(
            "torus minor radius {minor} must be below the major radius {major}"
        )));
    }
    grid_size("torus", "nu", nu, "nv", nv, 3, 3)?;
    let mut p = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        let u = TAU * f64::from(i) / f64::from(nu);
        for j in 0..nv {
            let v = TAU * f64::from(j) / f64::from(nv);
            let rho = big + small * v.cos();
            p.push(DVec3::new(rho * u.cos(), small * v.sin(), rho * u.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut t = Vec::with_capacity(2 * (nu * nv) as usize);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            // d(p)/du x d(p)/dv points into the tube here, so the quad runs a -> d -> c -> b.
            t.push([a, d, c]);
            t.push([a, c, b]);
        }
    }
    finish(p, t)
}

/// An axis-aligned box centred at the origin with the given half extents: 8 vertices,
/// 12 triangles, exact (volume `8 * x * y * z`, bounds `+-half_extents`).
///
/// Errors: a half extent not finite and positive.
pub fn cuboid(half_extents: Vec3) -> Result<TriMesh> {
    let h = DVec3::new(
        positive("cuboid half extent x", half_extents.x)?,
        positive("cuboid half extent y", half_extents.y)?,
        positive("cuboid half extent z", half_extents.z)?,
    );
    // Corner i has x, y, z = bits 0, 1, 2 of i (0 -> -h, 1 -> +h).
    let p: Vec<DVec3> = (0..8)
        .map(|i| {
            let s = |bit: u32| if (i >> bit) & 1 == 1 { 1.0 } else { -1.0 };
            DVec3::new(s(0), s(1), s(2)) * h
        })
        .collect();
    let t = vec![
        [0, 2, 3],
        [0, 3, 1], // z-
        [4, 5, 7],
        [4, 7, 6], // z+
        [0, 1, 5],
        [0, 5, 4], // y-
        [2, 6, 7],
        [2, 7, 3], // y+
        [0, 4, 6],
        [0, 6, 2], // x-
        [1, 3, 7],
        [1, 7, 5], // x+
    ];
    finish(p, t)
}

/// A capsule along the y axis: the points within `radius` of the segment from
/// `(0, -half_length, 0)` to `(0, half_length, 0)` (hg_sdf `fCapsule`). `segments` around the
/// axis, `rings` latitude bands per hemispherical cap; `half_length = 0` gives a UV sphere.
/// Volume tends to `pi r^2 (2 h) + 4/3 pi r^3`.
///
/// Errors: `radius` not finite and positive, `half_length` negative or not finite,
/// `segments < 3`, `rings < 1`, more than [`MAX_GRID_QUADS`] quads.
pub fn capsule(radius: f32, half_length: f32, segments: u32, rings: u32) -> Result<TriMesh> {
    let r = positive("capsule radius", radius)?;
    if !(half_length.is_finite() && half_length >= 0.0) {
        return Err(Error::InvalidArgument(format!(
            "capsule half length must be finite and >= 0, got {half_length}"
        )));
    }
    let h = f64::from(half_length);
    grid_size("capsule", "segments", segments, "rings", rings, 3, 1)?;
    if 2 * u64::from(segments) * u64::from(rings) > MAX_GRID_QUADS {
        return Err(Error::InvalidArgument(format!(
            "capsule: 2 * segments * rings is more than {MAX_GRID_QUADS} quads"
        )));
    }
    // Profile from the top pole to the bottom pole as (distance from the axis, y). The two
    // equator rings are distinct when h > 0 (the cylinder between them), one ring when h = 0.
    let mut profile: Vec<(f64, f64)> = Vec::new();
    for k in 1..=rings {
        let th = 0.5 * PI * f64::from(k) / f64::from(rings);
        profile.push((r * th.sin(), h + r * th.cos()));
    }
    let first_bottom = if h > 0.0 { 0 } else { 1 };
    for k in first_bottom..rings {
        let th = 0.5 * PI * f64::from(k) / f64::from(rings);
        profile.push((r * th.cos(), -h - r * th.sin()));
    }
    revolve(&profile, (h + r, -h - r), segments)
}

/// A closed surface of revolution around y: a top pole, rings at the profile's `(rho, y)`
/// (top to bottom) and a bottom pole, `segments` vertices per ring.
fn revolve(profile: &[(f64, f64)], poles: (f64, f64), segments: u32) -> Result<TriMesh> {
    let rings = profile.len() as u32;
    let mut p = vec![DVec3::new(0.0, poles.0, 0.0)];
    for &(rho, y) in profile {
        for j in 0..segments {
            let phi = TAU * f64::from(j) / f64::from(segments);
            p.push(DVec3::new(rho * phi.cos(), y, rho * phi.sin()));
        }
    }
    let bottom = p.len() as u32;
    p.push(DVec3::new(0.0, poles.1, 0.0));
    let id = |k: u32, j: u32| 1 + k * segments + j % segments;
    let mut t = Vec::new();
    // With phi around y and the profile running downward, d/dphi x d/dprofile points outward,
    // so every quad runs (j, k) -> (j + 1, k) -> (j + 1, k + 1) -> (j, k + 1).
    for j in 0..segments {
        t.push([0, id(0, j + 1), id(0, j)]);
    }
    for k in 0..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (id(k, j), id(k, j + 1), id(k + 1, j + 1), id(k + 1, j));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    for j in 0..segments {
        t.push([id(rings - 1, j), id(rings - 1, j + 1), bottom]);
    }
    finish(p, t)
}

fn grid_size(
    shape: &str,
    a_name: &str,
    a: u32,
    b_name: &str,
    b: u32,
    a_min: u32,
    b_min: u32,
) -> Result<()> {
    if a < a_min || b < b_min {
        return Err(Error::InvalidArgument(format!(
            "{shape}: {a_name} must be >= {a_min} and {b_name} >= {b_min}, got {a} and {b}"
        )));
    }
    if u64::from(a) * u64::from(b) > MAX_GRID_QUADS {
        return Err(Error::InvalidArgument(format!(
            "{shape}: {a_name} * {b_name} = {} is more than {MAX_GRID_QUADS} quads",
            u64::from(a) * u64::from(b)
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Topology;

    fn sphere_volume(r: f64) -> f64 {
        4.0 / 3.0 * PI * r.powi(3)
    }

    /// Watertight, one component, the given genus, positive volume, and every vertex within
    /// `tol` of the analytic surface given by `surface_distance`.
    fn check_closed(m: &TriMesh, genus: i64, tol: f64, surface_distance: impl Fn(DVec3) -> f64) {
        let t = Topology::compute(m);
        assert!(t.watertight, "{t:?}");
        assert_eq!(t.components, 1);
        assert_eq!(t.genus, Some(genus));
        assert_eq!(t.degenerate_index_triangles, 0);
        assert_eq!(t.zero_area_triangles, 0);
        assert_eq!(t.duplicate_triangles, 0);
        assert_eq!(t.welded_vertices, m.num_vertices(), "no vertex duplicated");
        assert!(m.signed_volume() > 0.0, "outward-facing");
        for p in m.positions() {
            let d = surface_distance(p.as_dvec3());
            assert!(d.abs() <= tol, "vertex {p} is {d} off the surface");
        }
    }

    /// Relative volume errors along a refinement sequence fall by about 4x per step: the
    /// second-order convergence of an inscribed polyhedron (error ~ edge length squared).
    fn assert_second_order(errors: &[f64]) {
        for w in errors.windows(2) {
            let ratio = w[0] / w[1];
            assert!((3.3..4.7).contains(&ratio), "ratios of {errors:?}");
        }
    }

    #[test]
    fn icosphere_is_closed_and_converges_to_the_sphere() {
        let mut errors = Vec::new();
        for s in 0..=5 {
            let m = icosphere(1.5, s).unwrap();
            assert_eq!(m.num_triangles(), 20 * 4usize.pow(s));
            check_closed(&m, 0, 1e-6, |p| p.length() - 1.5);
            let v = m.signed_volume();
            assert!(v < sphere_volume(1.5), "inscribed");
            errors.push((sphere_volume(1.5) - v) / sphere_volume(1.5));
        }
        assert_second_order(&errors[1..]);
    }

    #[test]
    fn torus_is_closed_genus_one_and_converges() {
        let (big, small) = (1.0f64, 0.3f64);
        let exact = 2.0 * PI * PI * big * small * small;
        let mut errors = Vec::new();
        for n in [12u32, 24, 48, 96] {
            let m = uv_torus(big as f32, small as f32, 2 * n, n).unwrap();
            assert_eq!(m.num_triangles(), (2 * 2 * n * n) as usize);
            check_closed(&m, 1, 1e-6, |p| {
                (DVec3::new(p.x, 0.0, p.z).length() - big).hypot(p.y) - small
            });
            errors.push((exact - m.signed_volume()).abs() / exact);
        }
        assert_second_order(&errors);
    }

    #[test]
    fn cuboid_is_exact() {
        let h = Vec3::new(1.5, 0.25, 2.0);
        let m = cuboid(h).unwrap();
        assert_eq!(m.num_triangles(), 12);
        check_closed(&m, 0, 0.0, |p| {
            // Distance to the box surface for points on it: 0 on some face.
            let q = p.abs() - h.as_dvec3();
            q.max_element()
        });
        let b = m.bounds();
        assert_eq!((b.min, b.max), (-h, h));
        assert_eq!(m.signed_volume(), 8.0 * 1.5 * 0.25 * 2.0);
    }

    #[test]
    fn capsule_is_closed_and_converges() {
        let (r, h) = (0.5f64, 0.75f64);
        let exact = PI * r * r * 2.0 * h + sphere_volume(r);
        let dist = |p: DVec3| DVec3::new(p.x, p.y - p.y.clamp(-h, h), p.z).length() - r;
        let mut errors = Vec::new();
        for n in [8u32, 16, 32, 64] {
            let m = capsule(r as f32, h as f32, 2 * n, n / 2).unwrap();
            check_closed(&m, 0, 1e-6, dist);
            assert!(m.signed_volume() < exact, "inscribed");
            errors.push((exact - m.signed_volume()) / exact);
        }
        assert_second_order(&errors);
        // Zero length is a UV sphere with a single equator ring.
        let s = capsule(1.0, 0.0, 16, 4).unwrap();
        check_closed(&s, 0, 1e-6, |p| p.length() - 1.0);
        assert_eq!(s.num_vertices(), 2 + 16 * 7);
    }

    #[test]
    fn bad_parameters_are_errors() {
        for r in [
            icosphere(0.0, 1),
            icosphere(f32::NAN, 1),
            icosphere(1.0, MAX_ICOSPHERE_SUBDIVISIONS + 1),
            uv_torus(1.0, 1.0, 8, 8),
            uv_torus(1.0, 0.5, 2, 8),
            uv_torus(1.0, 0.5, 1 << 12, 1 << 11),
            cuboid(Vec3::new(1.0, -1.0, 1.0)),
            cuboid(Vec3::new(1.0, 1.0, f32::INFINITY)),
            capsule(1.0, -0.5, 8, 2),
            capsule(1.0, 0.5, 8, 0),
        ] {
            assert!(matches!(r, Err(Error::InvalidArgument(_))), "{r:?}");
        }
    }
}
