//! The glTF scene: node graph checks, node transforms, mesh primitives (lists, strips, fans)
//! decoded in local space, and their assembly into one world-space vertex and triangle list.

use std::path::{Path, PathBuf};

use ::gltf::json::mesh::{Mode, Semantic};
use ::gltf::json::validation::Checked;
use glam::{DMat3, DMat4, DVec3, DVec4};

use super::MAX_NODE_DEPTH;
use super::accessor::{Purpose, Reader};
use super::buffer::load_needed_buffers;
use super::container::{
    DRACO, Exact, Node, Root, check_extensions, check_version, split_container,
};
use crate::error::{Error, Result};
use crate::mesh::LoadReport;

// ------------------------------------------------------------------------------------ scene

/// A mesh placed by a node.
pub(super) struct Instance {
    pub(super) node: usize,
    pub(super) mesh: usize,
    pub(super) world: DMat4,
    pub(super) mirrored: bool,
    /// Morph target weights in effect (the node's, else the mesh's default; empty if none).
    pub(super) weights: Vec<f64>,
}

/// One primitive's local geometry, triangles expanded.
pub(super) struct PrimGeom {
    pub(super) positions: Vec<DVec3>,
    pub(super) triangles: Vec<[u32; 3]>,
    /// POSITION displacements of the morph targets some instance weights (target index, one
    /// displacement per vertex); targets no instance uses are not decoded.
    pub(super) targets: Vec<(usize, Vec<DVec3>)>,
}

/// A parsed, checked scene: instances and the decoded geometry of every mesh they use.
pub(super) struct Scene {
    pub(super) instances: Vec<Instance>,
    /// Per mesh: decoded triangle primitives (`None` for meshes no instance uses).
    pub(super) meshes: Vec<Option<Vec<PrimGeom>>>,
    pub(super) report: LoadReport,
    pub(super) path: PathBuf,
}

/// The local transform of a node, in `f64`: `matrix` (column-major) or `T * R * S`, and the
/// length of its rotation quaternion as written (1 when there is none).
pub(super) fn local_transform(path: &Path, ni: usize, node: &Node) -> Result<(DMat4, f64)> {
    let get = |v: &Option<Vec<Exact>>, name: &str, len: usize| -> Result<Option<Vec<f64>>> {
        match v {
            None => Ok(None),
            Some(v) if v.len() == len => Ok(Some(v.iter().map(|e| e.0).collect())),
            Some(v) => Err(Error::parse(
                path,
                format!(
                    "node {ni}: '{name}' has {} numbers, expected {len}",
                    v.len()
                ),
            )),
        }
    };
    if let Some(m) = get(&node.matrix, "matrix", 16)? {
        let mut a = [0.0; 16];
        a.copy_from_slice(&m);
        return Ok((DMat4::from_cols_array(&a), 1.0));
    }
    let t = get(&node.translation, "translation", 3)?.unwrap_or_else(|| vec![0.0; 3]);
    let q = get(&node.rotation, "rotation", 4)?.unwrap_or_else(|| vec![0.0, 0.0, 0.0, 1.0]);
    let s = get(&node.scale, "scale", 3)?.unwrap_or_else(|| vec![1.0; 3]);
    // The rotation matrix of the unit quaternion (x, y, z, w). glTF 2.0 requires unit rotation
    // quaternions ("Transformations"); one written with another length would scale the node by
    // its squared length, so it is normalised: the rotation the writer meant (the caller
    // notes lengths off by more than 1e-3). Lengths within 1e-6 of 1 are used as written:
    // a unit quaternion stored as f32 is off by about 1e-8 (every corpus file is), and keeping
    // it bit for bit keeps the load identical to other f64 loaders (the corpus facts); its
    // scale error, 2e-8, is below the f32 rounding of the positions. A zero quaternion has no
    // direction: it is taken as the identity, which is also what its unnormalised matrix was.
    // T * R * S is then exact: the columns of R scaled, with the translation as the last column.
    let len = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (x, y, z, w) = if (len - 1.0).abs() <= 1e-6 {
        (q[0], q[1], q[2], q[3])
    } else if len > 0.0 && len.is_finite() {
        (q[0] / len, q[1] / len, q[2] / len, q[3] / len)
    } else {
        (0.0, 0.0, 0.0, 1.0)
    };
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + z * w),
            2.0 * (x * z - y * w),
        ],
        [
            2.0 * (x * y - z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + x * w),
        ],
        [
            2.0 * (x * z + y * w),
            2.0 * (y * z - x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let m = DMat4::from_cols(
        DVec4::new(r[0][0] * s[0], r[0][1] * s[0], r[0][2] * s[0], 0.0),
        DVec4::new(r[1][0] * s[1], r[1][1] * s[1], r[1][2] * s[1], 0.0),
        DVec4::new(r[2][0] * s[2], r[2][1] * s[2], r[2][2] * s[2], 0.0),
        DVec4::new(t[0], t[1], t[2], 1.0),
    );
    Ok((m, len))
}

/// Checks that the node graph is a forest: children exist, no node has two parents, no cycle.
pub(super) fn check_forest(path: &Path, nodes: &[Node]) -> Result<Vec<Option<u32>>> {
    let mut parent: Vec<Option<u32>> = vec![None; nodes.len()];
    for (ni, node) in nodes.iter().enumerate() {
        for &c in &node.children {
            let Some(slot) = parent.get_mut(c as usize) else {
                return Err(Error::parse(
                    path,
                    format!(
                        "node {ni} has child {c}, but there are only {} nodes",
                        nodes.len()
                    ),
                ));
            };
            if let Some(p) = *slot {
                return Err(Error::parse(
                    path,
                    format!(
                        "node {c} is a child of both node {p} and node {ni}; glTF node \
                         hierarchies are trees (instance a mesh by naming it in several nodes)"
                    ),
                ));
            }
            *slot = Some(ni as u32);
        }
    }
    // Every node has at most one parent, so a cycle is found by following parents upward.
    // 0 = not seen, 1 = on the current upward path, 2 = known to reach a root.
    let mut state = vec![0u8; nodes.len()];
    let mut chain = Vec::new();
    for start in 0..nodes.len() {
        chain.clear();
        let mut x = start;
        loop {
            match state[x] {
                2 => break,
                1 => {
                    return Err(Error::parse(
                        path,
                        format!("the node graph has a cycle: node {x} is its own ancestor"),
                    ));
                }
                _ => {}
            }
            state[x] = 1;
            chain.push(x);
            match parent[x] {
                Some(p) => x = p as usize,
                None => break,
            }
        }
        for &v in &chain {
            state[v] = 2;
        }
    }
    Ok(parent)
}

/// Everything decoded from one mesh: its triangle primitives and what was skipped.
pub(super) struct DecodedMesh {
    pub(super) prims: Vec<PrimGeom>,
    /// Primitives without a surface (points, lines) or without POSITION.
    pub(super) skipped: usize,
    pub(super) no_position: usize,
    /// Trailing indices of triangle lists whose length is not a multiple of 3.
    pub(super) dropped_indices: usize,
}

impl Scene {
    pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Scene> {
        let container = split_container(path, bytes)?;
        let root: Root = serde_json::from_slice(container.json)
            .map_err(|e| Error::parse(path, format!("glTF JSON: {e}")))?;
        let mut report = LoadReport {
            format: if container.glb { "glb" } else { "gltf" }.into(),
            notes: container.notes.clone(),
            ..LoadReport::default()
        };
        check_version(path, &root.asset)?;
        check_extensions(path, &root, &mut report)?;
        let instances = walk_scene(path, &root, &mut report)?;

        let mut used_mesh = vec![false; root.meshes.len()];
        for inst in &instances {
            used_mesh[inst.mesh] = true;
        }
        // Per mesh, the morph targets that some instance gives a non-zero weight: only those
        // are decoded (and their buffers loaded).
        let mut wanted: Vec<Vec<bool>> = vec![Vec::new(); root.meshes.len()];
        let (mut morphed, mut weight_mismatch) = (0usize, None);
        for inst in &instances {
            let ntargets = root.meshes[inst.mesh]
                .primitives
                .iter()
                .map(|p| p.targets.as_ref().map_or(0, Vec::len))
                .max()
                .unwrap_or(0);
            if !inst.weights.is_empty() && inst.weights.len() != ntargets {
                weight_mismatch.get_or_insert((inst.node, inst.weights.len(), ntargets));
            }
            let w = &mut wanted[inst.mesh];
            let mut any = false;
            for (i, &x) in inst.weights.iter().enumerate().take(ntargets) {
                if x != 0.0 {
                    if w.len() <= i {
                        w.resize(i + 1, false);
                    }
                    w[i] = true;
                    any = true;
                }
            }
            morphed += usize::from(any);
        }
        if morphed > 0 {
            report.notes.push(format!(
                "morph targets: the default weights (node.weights, else mesh.weights) were applied \
                 to POSITION of {morphed} mesh instances (animations are not played)"
            ));
        }
        if let Some((ni, nw, nt)) = weight_mismatch {
            report.notes.push(format!(
                "node {ni}: {nw} morph weights for {nt} morph targets (extra weights ignored, \
                 missing ones taken as 0)"
            ));
        }
        let buffers = load_needed_buffers(path, &root, &container, &used_mesh, &wanted)?;
        let reader = Reader {
            path,
            root: &root,
            buffers: &buffers,
            unbacked: std::cell::Cell::new(0),
        };
        let mut meshes = Vec::with_capacity(root.meshes.len());
        for (mi, used) in used_mesh.iter().enumerate() {
            meshes.push(if *used {
                Some(decode_mesh(&reader, mi, &wanted[mi])?)
            } else {
                None
            });
        }

        let (mut mirrored, mut no_position, mut dropped) = (0, 0, 0);
        for inst in &instances {
            let m = meshes[inst.mesh]
                .as_ref()
                .expect("decoded: used by an instance");
            report.instances += 1;
            report.primitives += m.prims.len();
            report.skipped_primitives += m.skipped;
            no_position += m.no_position;
            dropped += m.dropped_indices;
            mirrored += usize::from(inst.mirrored);
        }
        if report.skipped_primitives > 0 {
            report.notes.push(format!(
                "skipped {} placed primitives without a surface (points, lines{})",
                report.skipped_primitives,
                if no_position > 0 { ", no POSITION" } else { "" }
            ));
        }
        if mirrored > 0 {
            report.notes.push(format!(
                "{mirrored} instances are mirrored (negative determinant): their winding was reversed"
            ));
        }
        if dropped > 0 {
            report.notes.push(format!(
                "ignored {dropped} trailing indices of triangle lists whose length is not a multiple of 3"
            ));
        }
        Ok(Scene {
            instances,
            meshes: meshes.into_iter().map(|m| m.map(|d| d.prims)).collect(),
            report,
            path: path.to_path_buf(),
        })
    }

    /// An error saying why a scene placed no triangles.
    pub(super) fn check_not_empty(&self, triangles: usize) -> Result<()> {
        if triangles > 0 {
            return Ok(());
        }
        Err(Error::invalid_mesh(
            &self.path,
            format!(
                "the scene places no triangles ({} mesh instances, {} primitives without a surface skipped)",
                self.report.instances, self.report.skipped_primitives
            ),
        ))
    }

    /// Flattens the instances into one vertex and triangle list, converting each world
    /// position with `conv`.
    pub(super) fn assemble<P>(&self, conv: impl Fn(DVec3) -> P) -> Result<(Vec<P>, Vec<[u32; 3]>)> {
        let mut nverts = 0u64;
        let mut ntris = 0u64;
        for inst in &self.instances {
            for p in self.meshes[inst.mesh].iter().flatten() {
                nverts += p.positions.len() as u64;
                ntris += p.triangles.len() as u64;
            }
        }
        if nverts > u64::from(u32::MAX) {
            return Err(Error::unsupported(
                &self.path,
                format!("the scene places {nverts} vertices; a mesh holds at most 2^32 - 1"),
            ));
        }
        // Instancing multiplies data that was checked, so this can still be more memory than
        // the machine has: ask for it without aborting on failure.
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        if positions.try_reserve_exact(nverts as usize).is_err()
            || triangles.try_reserve_exact(ntris as usize).is_err()
        {
            return Err(Error::TooLarge(format!(
                "{}: the scene places {nverts} vertices and {ntris} triangles, more than memory allows",
                self.path.display()
            )));
        }
        for inst in &self.instances {
            let m = inst.world;
            let (cx, cy, cz, t) = (m.x_axis, m.y_axis, m.z_axis, m.w_axis);
            for prim in self.meshes[inst.mesh].iter().flatten() {
                let off = positions.len() as u32;
                // The weighted targets of this instance, in target order (a fixed order keeps
                // the sum reproducible): p + sum of w_i * d_i (glTF 2.0, "Morph Targets").
                let morph: Vec<(f64, &[DVec3])> = prim
                    .targets
                    .iter()
                    .filter_map(|(i, d)| {
                        let w = inst.weights.get(*i).copied().unwrap_or(0.0);
                        (w != 0.0).then_some((w, d.as_slice()))
                    })
                    .collect();
                for (k, &p) in prim.positions.iter().enumerate() {
                    let p = morph.iter().fold(p, |acc, (w, d)| acc + *w * d[k]);
                    // ((x * c0 + y * c1) + z * c2) + t per component, in this order: a fixed
                    // summation order keeps the result reproducible across loaders.
                    let w = DVec3::new(
                        ((p.x * cx.x + p.y * cy.x) + p.z * cz.x) + t.x,
                        ((p.x * cx.y + p.y * cy.y) + p.z * cz.y) + t.y,
                        ((p.x * cx.z + p.y * cy.z) + p.z * cz.z) + t.z,
                    );
                    if !w.is_finite() {
                        return Err(Error::invalid_mesh(
                            &self.path,
                            format!(
                                "node {} places vertex {k} of mesh {} at a non-finite position ({}, {}, {})",
                                inst.node, inst.mesh, w.x, w.y, w.z
                            ),
                        ));
                    }
                    positions.push(conv(w));
                }
                triangles.extend(prim.triangles.iter().map(|&[a, b, c]| {
                    if inst.mirrored {
                        [a + off, c + off, b + off]
                    } else {
                        [a + off, b + off, c + off]
                    }
                }));
            }
        }
        Ok((positions, triangles))
    }
}

/// Walks the chosen scene depth first (iteratively: no depth can overflow the stack) and
/// returns every mesh instance with its world transform.
pub(super) fn walk_scene(
    path: &Path,
    root: &Root,
    report: &mut LoadReport,
) -> Result<Vec<Instance>> {
    let nodes = &root.nodes;
    let parent = check_forest(path, nodes)?;
    let (roots, scene_name) = if root.scenes.is_empty() {
        let r: Vec<u32> = (0..nodes.len() as u32)
            .filter(|&n| parent[n as usize].is_none())
            .collect();
        (r, "the parentless nodes".to_string())
    } else {
        let si = root.scene.unwrap_or(0) as usize;
        let s = root.scenes.get(si).ok_or_else(|| {
            Error::parse(
                path,
                format!(
                    "the default scene is {si}, but there are only {} scenes",
                    root.scenes.len()
                ),
            )
        })?;
        (s.nodes.clone(), format!("scene {si}"))
    };
    let mut instances = Vec::new();
    let mut placed = vec![false; nodes.len()];
    let mut stack: Vec<(usize, DMat4, usize)> = Vec::new();
    for &r in roots.iter().rev() {
        if r as usize >= nodes.len() {
            return Err(Error::parse(
                path,
                format!(
                    "{scene_name} names node {r}, but there are only {} nodes",
                    nodes.len()
                ),
            ));
        }
        stack.push((r as usize, DMat4::IDENTITY, 1));
    }
    let (mut skinned, mut gpu_instanced) = (0usize, 0usize);
    // Nodes whose rotation quaternion was not unit length: count, and the first (node, length).
    let (mut off_unit, mut first_off) = (0usize, None);
    while let Some((ni, parent_world, depth)) = stack.pop() {
        if placed[ni] {
            return Err(Error::parse(
                path,
                format!(
                    "node {ni} is placed twice in {scene_name} (listed twice, or listed as a \
                     root although it has a parent)"
                ),
            ));
        }
        placed[ni] = true;
        if depth > MAX_NODE_DEPTH {
            return Err(Error::parse(
                path,
                format!(
                    "node {ni} is nested {depth} levels deep; more than {MAX_NODE_DEPTH} levels \
                     are refused"
                ),
            ));
        }
        let node = &nodes[ni];
        let (local, qlen) = local_transform(path, ni, node)?;
        if (qlen - 1.0).abs() > 1e-3 {
            off_unit += 1;
            first_off.get_or_insert((ni, qlen));
        }
        let world = parent_world * local;
        if let Some(mi) = node.mesh {
            let mi = mi as usize;
            if mi >= root.meshes.len() {
                return Err(Error::parse(
                    path,
                    format!(
                        "node {ni} uses mesh {mi}, but there are only {} meshes",
                        root.meshes.len()
                    ),
                ));
            }
            skinned += usize::from(node.skin.is_some());
            gpu_instanced += usize::from(node.extensions.contains_key("EXT_mesh_gpu_instancing"));
            // glTF 2.0 "Morph Targets": node.weights, when present, override mesh.weights.
            let weights = match &node.weights {
                Some(w) => w.iter().map(|e| e.0).collect(),
                None => root.meshes[mi]
                    .weights
                    .as_ref()
                    .map_or_else(Vec::new, |w| w.iter().map(|&x| f64::from(x)).collect()),
            };
            instances.push(Instance {
                node: ni,
                mesh: mi,
                world,
                mirrored: DMat3::from_mat4(world).determinant() < 0.0,
                weights,
            });
        }
        for &c in node.children.iter().rev() {
            stack.push((c as usize, world, depth + 1));
        }
    }
    if let Some((ni, len)) = first_off {
        report.notes.push(format!(
            "{off_unit} node rotation quaternions are not unit length (node {ni}: length {len}); \
             they were normalised (zero ones taken as no rotation)"
        ));
    }
    if skinned > 0 {
        report.notes.push(format!(
            "{skinned} skinned mesh instances placed by their node transform (bind pose; joints ignored)"
        ));
    }
    if gpu_instanced > 0 {
        report.notes.push(format!(
            "EXT_mesh_gpu_instancing on {gpu_instanced} nodes ignored (not required): one instance per node"
        ));
    }
    Ok(instances)
}

/// True for the modes that have a surface.
pub(super) fn is_triangles(mode: Checked<Mode>) -> bool {
    matches!(
        mode,
        Checked::Valid(Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)
    )
}

/// Decodes the triangle primitives of mesh `mi` in local coordinates, with the POSITION
/// displacements of the morph targets marked in `wanted`.
pub(super) fn decode_mesh(reader: &Reader, mi: usize, wanted: &[bool]) -> Result<DecodedMesh> {
    let path = reader.path;
    let root = reader.root;
    let mut out = DecodedMesh {
        prims: Vec::new(),
        skipped: 0,
        no_position: 0,
        dropped_indices: 0,
    };
    for (pi, prim) in root.meshes[mi].primitives.iter().enumerate() {
        let who = format!("mesh {mi} primitive {pi}");
        let mode = match prim.mode {
            Checked::Valid(m) => m,
            Checked::Invalid => {
                return Err(Error::parse(path, format!("{who} has an unknown mode")));
            }
        };
        if !is_triangles(prim.mode) {
            out.skipped += 1;
            continue;
        }
        let Some(pos) = prim.attributes.get(&Checked::Valid(Semantic::Positions)) else {
            out.skipped += 1;
            out.no_position += 1;
            continue;
        };
        let draco = prim
            .extensions
            .as_ref()
            .is_some_and(|e| e.others.contains_key(DRACO));
        if draco
            && root
                .accessors
                .get(pos.value())
                .is_some_and(|a| a.buffer_view.is_none())
        {
            return Err(Error::unsupported(
                path,
                format!(
                    "{who} is {DRACO}-compressed without uncompressed fallback data; sdfbake \
                     has no Draco decoder (re-export the file without Draco)"
                ),
            ));
        }
        let flat = reader.read(
            pos.value(),
            Purpose::Positions,
            &format!("POSITION of {who}"),
        )?;
        let positions: Vec<DVec3> = flat
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect();
        if let Some(k) = positions.iter().position(|p| !p.is_finite()) {
            let p = positions[k];
            return Err(Error::invalid_mesh(
                path,
                format!(
                    "{who}: vertex {k} has a non-finite coordinate ({}, {}, {})",
                    p.x, p.y, p.z
                ),
            ));
        }
        let nv = u32::try_from(positions.len()).map_err(|_| {
            Error::unsupported(path, format!("{who} has more than 2^32 - 1 vertices"))
        })?;
        let indices: Vec<u32> = match &prim.indices {
            None => (0..nv).collect(),
            Some(ia) => {
                let raw =
                    reader.read(ia.value(), Purpose::Indices, &format!("indices of {who}"))?;
                if let Some(k) = raw.iter().position(|&i| i >= f64::from(nv)) {
                    return Err(Error::invalid_mesh(
                        path,
                        format!(
                            "{who}: index {} (entry {k}) is out of range: POSITION has {nv} vertices",
                            raw[k]
                        ),
                    ));
                }
                raw.iter().map(|&i| i as u32).collect()
            }
        };
        if mode == Mode::Triangles {
            out.dropped_indices += indices.len() % 3;
        }
        let mut targets = Vec::new();
        for (ti, t) in prim.targets.iter().flatten().enumerate() {
            let (true, Some(ta)) = (wanted.get(ti).copied().unwrap_or(false), t.positions) else {
                continue;
            };
            let what = format!("POSITION of morph target {ti} of {who}");
            let flat = reader.read(ta.value(), Purpose::Positions, &what)?;
            if flat.len() != positions.len() * 3 {
                return Err(Error::parse(
                    path,
                    format!(
                        "{what} has {} elements, but POSITION has {}",
                        flat.len() / 3,
                        positions.len()
                    ),
                ));
            }
            let d: Vec<DVec3> = flat
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2]))
                .collect();
            if let Some(k) = d.iter().position(|p| !p.is_finite()) {
                return Err(Error::invalid_mesh(
                    path,
                    format!("{what}: displacement {k} is not finite"),
                ));
            }
            targets.push((ti, d));
        }
        out.prims.push(PrimGeom {
            triangles: expand(mode, &indices),
            positions,
            targets,
        });
    }
    Ok(out)
}

/// Triangles of a primitive from its index list (glTF 2.0 spec, "Meshes: Topology Types").
/// Strips flip every odd triangle so all keep the first one's winding; fans pivot on index 0.
pub(super) fn expand(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|k| {
                if k % 2 == 0 {
                    [idx[k], idx[k + 1], idx[k + 2]]
                } else {
                    [idx[k + 1], idx[k], idx[k + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan => (0..idx.len().saturating_sub(2))
            .map(|k| [idx[k + 1], idx[k + 2], idx[0]])
            .collect(),
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// In a strip or fan, neighbouring triangles share an edge; one winding means they use it
    /// in opposite directions.
    fn shared_edges_run_opposite(tris: &[[u32; 3]]) -> bool {
        tris.windows(2).all(|w| {
            let edges = |t: [u32; 3]| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])];
            let a = edges(w[0]);
            edges(w[1]).iter().any(|&(x, y)| a.contains(&(y, x)))
                && !edges(w[1]).iter().any(|e| a.contains(e))
        })
    }

    #[test]
    fn strips_and_fans_expand_with_one_winding() {
        let idx: Vec<u32> = (0..9).collect();
        let strip = expand(Mode::TriangleStrip, &idx);
        assert_eq!(strip.len(), 7);
        assert!(shared_edges_run_opposite(&strip));
        let fan = expand(Mode::TriangleFan, &idx);
        assert_eq!(fan.len(), 7);
        assert!(shared_edges_run_opposite(&fan));
        assert!(fan.iter().all(|t| t.contains(&0)));
        assert_eq!(expand(Mode::Triangles, &idx).len(), 3);
        assert!(expand(Mode::TriangleStrip, &idx[..2]).is_empty());
    }
}
