//! OpenVDB export: a grid written as a `.vdb` file holding one `FloatGrid` level set
//! (`Tree_float_5_4_3`), readable by OpenVDB itself, Houdini, Blender and every other client of
//! the format. Write-only: sdfbake reads its own formats.
//!
//! Written from the format's own rules (OpenVDB's `io/Archive.cc`, `io/GridDescriptor.cc`,
//! `io/Compression.h`, `tree/RootNode.h`, `InternalNode.h`, `LeafNode.h`, `math/Maps.h`),
//! file format version 224 (`OPENVDB_FILE_VERSION_MULTIPASS_IO`, OpenVDB 8 to 10; 11 and later
//! read it too), little-endian, uncompressed (compression flags 0: every node writes all its
//! values after the one-byte `NO_MASK_AND_ALL_VALS` code), full-precision floats.
//!
//! # How sdfbake's grids map onto the tree
//!
//! - **Index space is sdfbake's sample index**: VDB voxel `(i, j, k)` is sample `[i, j, k]`,
//!   and OpenVDB puts voxel centres at integer index coordinates, so the transform is a
//!   `ScaleTranslateMap` with scale `h` and translation `origin`: voxel `(i, j, k)`'s centre is
//!   `origin + h (i, j, k)`, exactly where sdfbake's sample is.
//! - **Leaves are bricks**: sdfbake's 8³ bricks start at multiples of 8, as VDB leaves do, so a
//!   dense brick becomes one leaf whose real samples are its active voxels (values bit for bit),
//!   except samples that read the clamp (a closed mesh's samples more than a voxel past the
//!   band, [`crate::grid::sparse::band_clamp`]), which are inactive `±background` as in
//!   OpenVDB's own level sets; its slots past the grid's end are inactive.
//! - **Everything else is an inactive tile** of `±background` with the sign of the region: an
//!   empty brick is a tile of its lower internal node (a lower node whose 16³ bricks are all
//!   empty with one sign is a tile of the upper node); parts of nodes outside the sample box
//!   take the sign of the nearest sample. The root has no tiles (its background is positive).
//! - **Background** is the band half-width in world units (`band * h`), the least distance an
//!   empty brick's samples have (see [`crate::grid::sparse`]); a dense grid, whose samples are
//!   all active, takes the conventional 3 voxels.
//! - **Metadata**: grid class `level set`, name `sdf`, the source, sign method and every bake
//!   parameter of [`GridMeta`] as `sdfbake_*` strings, and the band in voxels.
//!
//! VDB orders voxels z fastest (`offset = (x << 2 L) + (y << L) + z`), sdfbake x fastest; the
//! writer transposes each brick.

use std::io::Write;
use std::path::Path;

use glam::UVec3;

use super::{GridMeta, write_atomic};
use crate::error::{Error, Result};
use crate::grid::sparse::{BRICK, SparseGrid, brick_dims};
use crate::grid::{DenseGrid, GridSpec};

/// File format version written (`OPENVDB_FILE_VERSION_MULTIPASS_IO`).
pub const FILE_VERSION: u32 = 224;
/// The magic number every VDB file starts with (`OPENVDB_MAGIC`, written as an int64).
pub const MAGIC: i64 = 0x5644_4220;
/// Library version recorded in the header (the oldest that reads version 224 files as is).
const LIBRARY_VERSION: (u32, u32) = (10, 0);
/// Log2 of the node sizes of `Tree_float_5_4_3`: leaf, lower internal, upper internal.
const LOG_LEAF: u32 = 3;
const LOG_LOWER: u32 = 4;
const LOG_UPPER: u32 = 5;
/// Voxels along a lower node (16 leaves) and an upper node (32 lower nodes).
const LOWER_VOXELS: u32 = 1 << (LOG_LEAF + LOG_LOWER);
const UPPER_VOXELS: u32 = 1 << (LOG_LEAF + LOG_LOWER + LOG_UPPER);
/// `NO_MASK_AND_ALL_VALS`: the per-node compression code when every value follows.
const ALL_VALUES: u8 = 6;
/// Bytes of one leaf's buffer: value mask, compression code, 512 floats.
const LEAF_BUFFER_BYTES: u64 = 64 + 1 + 4 * 512;

/// Whether `path` asks for a VDB file (extension `.vdb`, any case).
#[must_use]
pub fn is_vdb_path(path: impl AsRef<Path>) -> bool {
    path.as_ref()
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("vdb"))
}

/// What the writer needs of a grid.
enum Source<'a> {
    Dense(&'a DenseGrid),
    Sparse(&'a SparseGrid),
}

/// One brick as the tree sees it.
enum Brick {
    /// A leaf: values in VDB order (z fastest) and the active mask.
    Leaf(Box<[f32; 512]>, [u64; 8]),
    /// An inactive region with this sign (`true`: negative, inside).
    Tile(bool),
}

impl Source<'_> {
    fn spec(&self) -> &GridSpec {
        match self {
            Source::Dense(g) => g.spec(),
            Source::Sparse(g) => g.spec(),
        }
    }

    fn value(&self, s: UVec3) -> f32 {
        match self {
            Source::Dense(g) => g.value_at_index(s.x, s.y, s.z),
            Source::Sparse(g) => g.value_at_index(s.x, s.y, s.z),
        }
    }

    /// The brick at brick coordinates `b` (which may lie past the grid: then a tile signed
    /// like the nearest sample).
    fn brick(&self, b: UVec3, background: f32) -> Brick {
        let dims = self.spec().dims;
        let bd = brick_dims(dims);
        if b.cmpge(bd).any() {
            let s = (b * BRICK).min(dims - UVec3::ONE);
            return Brick::Tile(self.value(s).is_sign_negative());
        }
        if let Source::Sparse(g) = self
            && !g.brick_is_dense(b)
        {
            let s = b * BRICK;
            return Brick::Tile(g.value_at_index(s.x, s.y, s.z).is_sign_negative());
        }
        let mut values = Box::new([0.0f32; 512]);
        let mut mask = [0u64; 8];
        let lo = b * BRICK;
        for x in 0..BRICK {
            for y in 0..BRICK {
                for z in 0..BRICK {
                    let n = ((x << 6) | (y << 3) | z) as usize;
                    let s = lo + UVec3::new(x, y, z);
                    let real = s.cmplt(dims).all();
                    let v = self.value(s.min(dims - UVec3::ONE));
                    if real && !matches!(self, Source::Sparse(g) if g.is_clamped(v)) {
                        values[n] = v;
                        mask[n >> 6] |= 1 << (n & 63);
                    } else {
                        // Past the grid's end (signed like the nearest sample), or clamped
                        // (beyond the band, a lower bound): inactive.
                        values[n] = background.copysign(v);
                    }
                }
            }
        }
        Brick::Leaf(values, mask)
    }
}

/// Writes a dense grid as a VDB level set: every sample an active voxel.
pub fn write_dense(path: impl AsRef<Path>, grid: &DenseGrid, meta: &GridMeta) -> Result<()> {
    let background = 3.0 * grid.spec().voxel_size;
    write(path.as_ref(), &Source::Dense(grid), background, None, meta)
}

/// Writes a narrow-band grid as a VDB level set: the dense bricks' samples are the active
/// voxels (but those that read the clamp), everything else inactive `±band * h`.
pub fn write_sparse(path: impl AsRef<Path>, grid: &SparseGrid, meta: &GridMeta) -> Result<()> {
    let background = grid.band() * grid.spec().voxel_size;
    write(
        path.as_ref(),
        &Source::Sparse(grid),
        background,
        Some(grid.band()),
        meta,
    )
}

fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_str(b: &mut Vec<u8>, s: &str) {
    put_u32(b, s.len() as u32);
    b.extend_from_slice(s.as_bytes());
}

/// One metadata entry: name, type name, byte size, bytes (`MetaMap::writeMeta`).
fn put_meta(b: &mut Vec<u8>, name: &str, type_name: &str, value: &[u8]) {
    put_str(b, name);
    put_str(b, type_name);
    put_u32(b, value.len() as u32);
    b.extend_from_slice(value);
}

/// A lower internal node (16³ bricks) at brick coordinates `lb`: its leaves, or `None` when
/// it is one tile of one sign.
struct Lower {
    child_mask: Vec<u64>,
    tiles: Vec<f32>,
    leaves: Vec<(Box<[f32; 512]>, [u64; 8])>,
}

fn lower_node(src: &Source<'_>, lb: UVec3, background: f32) -> std::result::Result<Lower, bool> {
    let n = 1usize << (3 * LOG_LOWER);
    let mut child_mask = vec![0u64; n / 64];
    let mut tiles = vec![0.0f32; n];
    let mut leaves = Vec::new();
    let mut signs = (false, false);
    // Offsets in VDB order: z fastest.
    for x in 0..1u32 << LOG_LOWER {
        for y in 0..1u32 << LOG_LOWER {
            for z in 0..1u32 << LOG_LOWER {
                let off = ((x << (2 * LOG_LOWER)) | (y << LOG_LOWER) | z) as usize;
                match src.brick(lb + UVec3::new(x, y, z), background) {
                    Brick::Tile(neg) => {
                        tiles[off] = if neg { -background } else { background };
                        if neg {
                            signs.0 = true;
                        } else {
                            signs.1 = true;
                        }
                    }
                    Brick::Leaf(v, mask) => {
                        child_mask[off >> 6] |= 1 << (off & 63);
                        leaves.push((v, mask));
                    }
                }
            }
        }
    }
    if leaves.is_empty() && !(signs.0 && signs.1) {
        return Err(signs.0);
    }
    Ok(Lower {
        child_mask,
        tiles,
        leaves,
    })
}

fn write(
    path: &Path,
    src: &Source<'_>,
    background: f32,
    band: Option<f32>,
    meta: &GridMeta,
) -> Result<()> {
    let spec = *src.spec();
    if !(background.is_finite() && background > 0.0) {
        return Err(Error::InvalidArgument(format!(
            "{}: the VDB background {background} is not a positive number",
            path.display()
        )));
    }
    let dims = spec.dims;
    // Upper nodes covering the sample box, in the root's map order (x, then y, then z).
    let uppers = (dims + UVec3::splat(UPPER_VOXELS - 1)) / UPPER_VOXELS;
    let lowers_per_upper = 1u32 << LOG_UPPER;
    let bricks_per_lower = 1u32 << LOG_LOWER;
    let nupper = 1usize << (3 * LOG_UPPER);

    // Topology (everything but the leaf buffers), built in memory: internal nodes are small.
    let mut topo = Vec::new();
    put_u32(&mut topo, 1); // buffer count (TreeBase::writeTopology)
    topo.extend_from_slice(&background.to_le_bytes());
    put_u32(&mut topo, 0); // root tiles
    put_u32(&mut topo, uppers.x * uppers.y * uppers.z); // root children
    // Leaves in file order, for the buffer pass.
    let mut leaves: Vec<(Box<[f32; 512]>, [u64; 8])> = Vec::new();
    for ux in 0..uppers.x {
        for uy in 0..uppers.y {
            for uz in 0..uppers.z {
                let u = UVec3::new(ux, uy, uz);
                for c in (u * UPPER_VOXELS).to_array() {
                    topo.extend_from_slice(&(c as i32).to_le_bytes());
                }
                let mut child_mask = vec![0u64; nupper / 64];
                let mut tiles = vec![0.0f32; nupper];
                let mut children = Vec::new();
                let lower_origin = u * lowers_per_upper;
                for x in 0..lowers_per_upper {
                    for y in 0..lowers_per_upper {
                        for z in 0..lowers_per_upper {
                            let off = ((x << (2 * LOG_UPPER)) | (y << LOG_UPPER) | z) as usize;
                            let l = lower_origin + UVec3::new(x, y, z);
                            let inside = (l * LOWER_VOXELS).cmplt(dims).all();
                            let node = if inside {
                                lower_node(src, l * bricks_per_lower, background)
                            } else {
                                let s = (l * LOWER_VOXELS).min(dims - UVec3::ONE);
                                Err(src.value(s).is_sign_negative())
                            };
                            match node {
                                Ok(lower) => {
                                    child_mask[off >> 6] |= 1 << (off & 63);
                                    children.push(lower);
                                }
                                Err(neg) => {
                                    tiles[off] = if neg { -background } else { background };
                                }
                            }
                        }
                    }
                }
                // Upper node: child mask, value mask (no active tiles), values, children.
                for w in &child_mask {
                    topo.extend_from_slice(&w.to_le_bytes());
                }
                topo.extend(std::iter::repeat_n(0u8, nupper / 8));
                topo.push(ALL_VALUES);
                for v in &tiles {
                    topo.extend_from_slice(&v.to_le_bytes());
                }
                for lower in children {
                    for w in &lower.child_mask {
                        topo.extend_from_slice(&w.to_le_bytes());
                    }
                    topo.extend(std::iter::repeat_n(0u8, lower.tiles.len() / 8));
                    topo.push(ALL_VALUES);
                    for v in &lower.tiles {
                        topo.extend_from_slice(&v.to_le_bytes());
                    }
                    for (values, mask) in lower.leaves {
                        // Leaf topology: its value mask.
                        for w in &mask {
                            topo.extend_from_slice(&w.to_le_bytes());
                        }
                        leaves.push((values, mask));
                    }
                }
            }
        }
    }

    // Header, file metadata, grid count, descriptor.
    let mut head = Vec::new();
    head.extend_from_slice(&MAGIC.to_le_bytes());
    put_u32(&mut head, FILE_VERSION);
    put_u32(&mut head, LIBRARY_VERSION.0);
    put_u32(&mut head, LIBRARY_VERSION.1);
    head.push(1); // has grid offsets
    head.extend_from_slice(uuid(&spec, meta).as_bytes());
    put_u32(&mut head, 1); // file metadata: one entry
    put_meta(
        &mut head,
        "creator",
        "string",
        format!("sdfbake {}", env!("CARGO_PKG_VERSION")).as_bytes(),
    );
    head.extend_from_slice(&1i32.to_le_bytes()); // grid count
    put_str(&mut head, "sdf");
    put_str(&mut head, "Tree_float_5_4_3");
    put_str(&mut head, ""); // instance parent
    let offsets_at = head.len();
    head.extend_from_slice(&[0u8; 24]); // grid, block and end positions, filled in below
    let grid_pos = head.len() as u64;
    put_u32(&mut head, 0); // compression flags: none
    // Grid metadata.
    let mut entries: Vec<(String, &str, Vec<u8>)> = vec![
        ("class".into(), "string", b"level set".to_vec()),
        ("name".into(), "string", b"sdf".to_vec()),
        ("is_saved_as_half_float".into(), "bool", vec![0]),
        (
            "sdfbake_source".into(),
            "string",
            meta.source.as_bytes().to_vec(),
        ),
        (
            "sdfbake_sign_convention".into(),
            "string",
            super::SIGN_CONVENTION.as_bytes().to_vec(),
        ),
    ];
    if !meta.sign_method.is_empty() {
        entries.push((
            "sdfbake_sign_method".into(),
            "string",
            meta.sign_method.as_bytes().to_vec(),
        ));
    }
    if let Some(b) = band {
        entries.push((
            "sdfbake_band_voxels".into(),
            "float",
            b.to_le_bytes().to_vec(),
        ));
    }
    for (k, v) in &meta.params {
        let key = format!("sdfbake_{k}");
        if entries.iter().all(|(n, _, _)| *n != key) {
            entries.push((key, "string", v.as_bytes().to_vec()));
        }
    }
    put_u32(&mut head, entries.len() as u32);
    for (name, ty, value) in &entries {
        put_meta(&mut head, name, ty, value);
    }
    // Transform: ScaleTranslateMap (translation, scale, voxel size, inverse scale, inverse
    // scale squared, inverse twice the scale), each three doubles.
    put_str(&mut head, "ScaleTranslateMap");
    let h = f64::from(spec.voxel_size);
    let o = spec.origin.as_dvec3();
    for v in [
        [o.x, o.y, o.z],
        [h; 3],
        [h; 3],
        [1.0 / h; 3],
        [1.0 / (h * h); 3],
        [0.5 / h; 3],
    ] {
        for c in v {
            head.extend_from_slice(&c.to_le_bytes());
        }
    }
    let block_pos = (head.len() + topo.len()) as u64;
    let end_pos = block_pos + leaves.len() as u64 * LEAF_BUFFER_BYTES;
    for (n, v) in [grid_pos, block_pos, end_pos].into_iter().enumerate() {
        head[offsets_at + 8 * n..offsets_at + 8 * n + 8].copy_from_slice(&(v as i64).to_le_bytes());
    }
    write_atomic(path, |w| {
        let io = |e| Error::io(path, e);
        w.write_all(&head).map_err(io)?;
        w.write_all(&topo).map_err(io)?;
        let mut buf = Vec::with_capacity(LEAF_BUFFER_BYTES as usize);
        for (values, mask) in &leaves {
            buf.clear();
            for m in mask {
                buf.extend_from_slice(&m.to_le_bytes());
            }
            buf.push(ALL_VALUES);
            for v in values.iter() {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            w.write_all(&buf).map_err(io)?;
        }
        Ok(())
    })
}

/// A UUID-shaped 36-character identifier (the header's fixed field), derived from the grid's
/// spec and source so that the same bake writes the same file.
fn uuid(spec: &GridSpec, meta: &GridMeta) -> String {
    // FNV-1a over what identifies the grid.
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u128::from(b);
            h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
        }
    };
    eat(meta.source.as_bytes());
    for d in spec.dims.to_array() {
        eat(&d.to_le_bytes());
    }
    eat(&spec.voxel_size.to_le_bytes());
    for c in spec.origin.to_array() {
        eat(&c.to_le_bytes());
    }
    let s = format!("{h:032X}");
    format!(
        "{}-{}-{}-{}-{}",
        &s[0..8],
        &s[8..12],
        &s[12..16],
        &s[16..20],
        &s[20..32]
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn header_and_offsets_are_consistent() {
        let spec = GridSpec::new(Vec3::new(-1.0, 0.0, 2.0), 0.1, UVec3::new(11, 9, 20)).unwrap();
        let v = (0..spec.num_samples() as usize)
            .map(|s| {
                let c = spec.coords(s);
                (spec.position(c.x, c.y, c.z) - Vec3::new(-0.5, 0.4, 3.0)).length() - 0.3
            })
            .collect();
        let g = DenseGrid::new(spec, v).unwrap();
        let dir = std::env::temp_dir().join(format!("sdfbake-vdb-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("g.vdb");
        write_dense(&p, &g, &GridMeta::new("unit")).unwrap();
        let b = std::fs::read(&p).unwrap();
        assert_eq!(&b[0..8], &MAGIC.to_le_bytes());
        assert_eq!(u32::from_le_bytes(b[8..12].try_into().unwrap()), 224);
        // The end position is the file's length; 2 x 2 x 3 bricks are leaves.
        let name_at = 8 + 4 + 8 + 1 + 36;
        let meta_len =
            4 + (4 + 7) + (4 + 6) + 4 + format!("sdfbake {}", env!("CARGO_PKG_VERSION")).len();
        let d = name_at + meta_len + 4 + (4 + 3) + (4 + 16) + 4;
        let end = i64::from_le_bytes(b[d + 16..d + 24].try_into().unwrap());
        assert_eq!(end as usize, b.len());
        let block = i64::from_le_bytes(b[d + 8..d + 16].try_into().unwrap()) as usize;
        assert_eq!(b.len() - block, 12 * LEAF_BUFFER_BYTES as usize);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn vdb_paths_are_recognised() {
        assert!(is_vdb_path("a/b.VDB"));
        assert!(!is_vdb_path("a/b.sdfb"));
    }
}
