//! Helpers shared by the integration tests: where the shared corpus is, and its facts.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared mesh corpus: `$SDFBAKE_CORPUS` when set, else `../shared/meshes` next to the
/// checkout. When it is missing, a test that needs it returns early after a `SKIP` line written
/// straight to the terminal (not the captured output, so a run without the corpus says so), or,
/// with `SDFBAKE_REQUIRE_CORPUS=1` (CI sets it), fails naming the variable.
pub fn corpus_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SDFBAKE_CORPUS") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes"),
    };
    if dir.join("facts.json").is_file() {
        return Some(dir);
    }
    if std::env::var("SDFBAKE_REQUIRE_CORPUS").is_ok_and(|v| v == "1") {
        panic!(
            "SDFBAKE_REQUIRE_CORPUS=1 but the mesh corpus is not at {} (no facts.json there); \
             set SDFBAKE_CORPUS to its folder",
            dir.display()
        );
    }
    skip(&format!(
        "mesh corpus not found at {} (set SDFBAKE_CORPUS to its folder)",
        dir.display()
    ));
    None
}

/// Says that the calling test did not run (or not all of it), and why, on the terminal itself:
/// libtest captures `eprintln!` of passing tests, so a skip printed that way would be invisible.
pub fn skip(why: &str) {
    use std::io::Write;
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("a test");
    let _ = writeln!(std::io::stderr().lock(), "SKIP {test}: {why}");
}

/// The corpus `facts.json`, parsed.
pub fn corpus_facts(dir: &std::path::Path) -> serde_json::Map<String, serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("facts.json")).expect("read facts.json");
    serde_json::from_str(&text).expect("parse facts.json")
}

/// `data/` of this project.
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// A fresh folder under the system temporary directory (a `tempfile` folder whose name starts
/// with the caller's tag), removed with its contents on drop.
pub struct TempDir(tempfile::TempDir);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        let dir = tempfile::Builder::new()
            .prefix(&format!("sdfbake-test-{tag}-"))
            .tempdir()
            .expect("create temp dir");
        TempDir(dir)
    }

    pub fn path(&self) -> &std::path::Path {
        self.0.path()
    }

    /// Writes `bytes` to `name` inside the folder and returns the full path.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let p = self.0.path().join(name);
        std::fs::write(&p, bytes).expect("write temp file");
        p
    }
}

/// The tests' one seeded random stream: the library's SplitMix64, so every test that draws
/// points draws them the same way, and a seed names the same points in every version.
pub struct Rng(sdfbake::measure::rng::SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(sdfbake::measure::rng::SplitMix64::new(seed))
    }

    /// Uniform in `[0, 1)`, 24 bits.
    pub fn f(&mut self) -> f32 {
        (self.0.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in the cube `[-half, half]³`.
    pub fn v(&mut self, half: f32) -> glam::Vec3 {
        glam::Vec3::new(self.f(), self.f(), self.f()) * (2.0 * half) - glam::Vec3::splat(half)
    }

    /// Uniform in the box `b`.
    pub fn in_box(&mut self, b: sdfbake::Aabb) -> glam::Vec3 {
        b.min + b.size() * glam::Vec3::new(self.f(), self.f(), self.f())
    }

    /// A uniformly distributed unit vector (rejection sampling in the ball).
    pub fn unit(&mut self) -> glam::Vec3 {
        loop {
            let v = self.v(1.0);
            if v.length_squared() > 1e-3 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

// ------------------------------------------------------------------ glTF documents for tests

use serde_json::{Value, json};

/// A glTF document under construction: JSON plus one binary buffer. Views are 4-byte aligned
/// unless a test asks otherwise.
pub struct GltfDoc {
    pub json: Value,
    pub bin: Vec<u8>,
}

impl Default for GltfDoc {
    fn default() -> Self {
        Self::new()
    }
}

impl GltfDoc {
    pub fn new() -> GltfDoc {
        GltfDoc {
            json: json!({
                "asset": {"version": "2.0"},
                "scene": 0,
                "scenes": [{"nodes": []}],
                "nodes": [], "meshes": [], "accessors": [], "bufferViews": [],
            }),
            bin: Vec::new(),
        }
    }

    fn push(&mut self, key: &str, v: Value) -> usize {
        let a = self.json[key].as_array_mut().expect("array member");
        a.push(v);
        a.len() - 1
    }

    /// Appends `bytes` after `pad` extra bytes (beyond 4-byte alignment) as a buffer view.
    pub fn view_padded(&mut self, bytes: &[u8], stride: Option<usize>, pad: usize) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.bin.extend(std::iter::repeat_n(0xAB, pad));
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(s) = stride {
            v["byteStride"] = json!(s);
        }
        self.bin.extend_from_slice(bytes);
        self.push("bufferViews", v)
    }

    pub fn view(&mut self, bytes: &[u8]) -> usize {
        self.view_padded(bytes, None, 0)
    }

    pub fn accessor(&mut self, a: Value) -> usize {
        self.push("accessors", a)
    }

    /// A tightly packed float VEC3 accessor (no min/max: sdfbake does not need them).
    pub fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = p.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let v = self.view(&bytes);
        self.accessor(
            json!({"bufferView": v, "componentType": 5126, "count": p.len(), "type": "VEC3"}),
        )
    }

    pub fn indices_u32(&mut self, i: &[u32]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|c| c.to_le_bytes()).collect();
        let v = self.view(&bytes);
        self.accessor(
            json!({"bufferView": v, "componentType": 5125, "count": i.len(), "type": "SCALAR"}),
        )
    }

    /// A mesh with one primitive.
    pub fn mesh1(&mut self, position: usize, indices: Option<usize>, mode: u32) -> usize {
        let mut p = json!({"attributes": {"POSITION": position}, "mode": mode});
        if let Some(i) = indices {
            p["indices"] = json!(i);
        }
        self.push("meshes", json!({"primitives": [p]}))
    }

    pub fn mesh(&mut self, m: Value) -> usize {
        self.push("meshes", m)
    }

    pub fn node(&mut self, n: Value) -> usize {
        self.push("nodes", n)
    }

    /// Adds a node to scene 0's roots.
    pub fn root(&mut self, node: usize) {
        self.json["scenes"][0]["nodes"]
            .as_array_mut()
            .unwrap()
            .push(json!(node));
    }

    fn with_buffer(&self, buffer: Value) -> Value {
        let mut j = self.json.clone();
        j["buffers"] = json!([buffer]);
        j
    }

    /// `.gltf` text with the buffer embedded as a base64 data URI.
    pub fn gltf_embedded(&self) -> String {
        use base64::Engine as _;
        let b64 = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        self.with_buffer(json!({
            "byteLength": self.bin.len(),
            "uri": format!("data:application/octet-stream;base64,{b64}"),
        }))
        .to_string()
    }

    /// `.gltf` text whose buffer is the external file `uri` (write `self.bin` there yourself).
    pub fn gltf_external(&self, uri: &str) -> String {
        self.with_buffer(json!({"byteLength": self.bin.len(), "uri": uri}))
            .to_string()
    }

    /// The JSON text as is (for tests that set `buffers` themselves).
    pub fn text(&self) -> String {
        self.json.to_string()
    }

    /// A `.glb` file: header, JSON chunk, BIN chunk (each padded to 4 bytes).
    pub fn glb(&self) -> Vec<u8> {
        let json = self
            .with_buffer(json!({"byteLength": self.bin.len()}))
            .to_string();
        glb_from_parts(json.as_bytes(), Some(&self.bin), &[])
    }
}

/// Assembles a GLB from a JSON chunk, an optional BIN chunk and extra `(type, data)` chunks.
pub fn glb_from_parts(json: &[u8], bin: Option<&[u8]>, extra: &[(u32, &[u8])]) -> Vec<u8> {
    let mut chunks: Vec<(u32, Vec<u8>, u8)> = vec![(0x4E4F_534A, json.to_vec(), b' ')];
    if let Some(b) = bin {
        chunks.push((0x004E_4942, b.to_vec(), 0));
    }
    for (t, d) in extra {
        chunks.push((*t, d.to_vec(), 0));
    }
    let mut body = Vec::new();
    for (t, mut d, pad) in chunks {
        while !d.len().is_multiple_of(4) {
            d.push(pad);
        }
        body.extend((d.len() as u32).to_le_bytes());
        body.extend(t.to_le_bytes());
        body.extend(d);
    }
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + body.len()) as u32).to_le_bytes());
    out.extend(body);
    out
}

/// A closed tetrahedron (outward, volume 1/6) as positions and indices.
pub fn tetrahedron() -> (Vec<[f32; 3]>, Vec<u32>) {
    (
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
    )
}

/// A valid one-node document holding the tetrahedron.
pub fn tetrahedron_doc() -> GltfDoc {
    let mut d = GltfDoc::new();
    let (p, i) = tetrahedron();
    let pa = d.positions(&p);
    let ia = d.indices_u32(&i);
    let m = d.mesh1(pa, Some(ia), 4);
    let n = d.node(json!({"mesh": m}));
    d.root(n);
    d
}

// --------------------------------------------------------------------------- hostile inputs

/// The error kinds of `sdfbake::Error` that loaders return.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Io,
    Parse,
    InvalidMesh,
    Unsupported,
    MissingResource,
    TooLarge,
}

pub fn kind_of(e: &sdfbake::Error) -> Kind {
    use sdfbake::Error as E;
    match e {
        E::Io { .. } => Kind::Io,
        E::Parse { .. } => Kind::Parse,
        E::InvalidMesh { .. } => Kind::InvalidMesh,
        E::Unsupported { .. } => Kind::Unsupported,
        E::MissingResource { .. } => Kind::MissingResource,
        E::TooLarge(_) => Kind::TooLarge,
        other => panic!("a loader returned {other:?}"),
    }
}

/// One bad input: file name, bytes, the error kind it must give and a word the message must hold.
pub struct Hostile {
    pub name: &'static str,
    pub bytes: Vec<u8>,
    pub kind: Kind,
    pub says: &'static str,
}

/// Every hostile input the loaders must refuse cleanly, built fresh (write them with
/// [`TempDir::write`]; none refers to another file except `missing_bin.gltf`).
pub fn hostile_inputs() -> Vec<Hostile> {
    let h = |name, bytes: Vec<u8>, kind, says| Hostile {
        name,
        bytes,
        kind,
        says,
    };
    let mut out = vec![
        h(
            "nan.obj",
            b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            Kind::InvalidMesh,
            "NaN",
        ),
        h(
            "bad_index.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n".to_vec(),
            Kind::InvalidMesh,
            "index",
        ),
        h("empty.obj", Vec::new(), Kind::InvalidMesh, "no triangles"),
        h("empty.gltf", Vec::new(), Kind::Parse, "JSON"),
        h("empty.glb", Vec::new(), Kind::Parse, "GLB"),
        h(
            "not_json.gltf",
            b"{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [".to_vec(),
            Kind::Parse,
            "JSON",
        ),
        h(
            "bad_magic.glb",
            b"glTf\x02\0\0\0\x14\0\0\0xxxxxxxx".to_vec(),
            Kind::Parse,
            "magic",
        ),
        h(
            // STL is read since issue 14; FBX is not.
            "wrong_ext.fbx",
            b"Kaydara FBX Binary  \0".to_vec(),
            Kind::Unsupported,
            "unsupported mesh format .fbx",
        ),
    ];

    let glb = tetrahedron_doc().glb();
    out.push(h(
        "truncated.glb",
        glb[..glb.len() - 20].to_vec(),
        Kind::Parse,
        "truncated",
    ));
    out.push(h(
        "header_only.glb",
        glb[..12].to_vec(),
        Kind::Parse,
        "truncated",
    ));
    let mut chunk_past_end = glb.clone();
    // Declare the JSON chunk longer than the file.
    chunk_past_end[12..16].copy_from_slice(&(glb.len() as u32).to_le_bytes());
    out.push(h(
        "chunk_past_end.glb",
        chunk_past_end,
        Kind::Parse,
        "chunk",
    ));

    let mut nan = GltfDoc::new();
    let pa = nan.positions(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let m = nan.mesh1(pa, None, 4);
    let n = nan.node(json!({"mesh": m}));
    nan.root(n);
    out.push(h(
        "nan.gltf",
        nan.gltf_embedded().into_bytes(),
        Kind::InvalidMesh,
        "non-finite",
    ));

    let mut bad = GltfDoc::new();
    let (p, _) = tetrahedron();
    let pa = bad.positions(&p);
    let ia = bad.indices_u32(&[0, 1, 4]);
    let m = bad.mesh1(pa, Some(ia), 4);
    let n = bad.node(json!({"mesh": m}));
    bad.root(n);
    out.push(h(
        "bad_index.gltf",
        bad.gltf_embedded().into_bytes(),
        Kind::InvalidMesh,
        "out of range",
    ));

    let d = tetrahedron_doc();
    out.push(h(
        "missing_bin.gltf",
        d.gltf_external("missing.bin").into_bytes(),
        Kind::MissingResource,
        "missing.bin",
    ));

    for (name, ext) in [
        ("draco.gltf", "KHR_draco_mesh_compression"),
        ("meshopt.gltf", "EXT_meshopt_compression"),
        ("khr_meshopt.gltf", "KHR_meshopt_compression"),
        ("unknown_ext.gltf", "EXT_mesh_gpu_instancing"),
    ] {
        let mut d = tetrahedron_doc();
        d.json["extensionsUsed"] = json!([ext]);
        d.json["extensionsRequired"] = json!([ext]);
        let says: &'static str = Box::leak(ext.to_string().into_boxed_str());
        out.push(h(
            name,
            d.gltf_embedded().into_bytes(),
            Kind::Unsupported,
            says,
        ));
    }

    let mut past = tetrahedron_doc();
    past.json["accessors"][0]["byteOffset"] = json!(8);
    out.push(h(
        "accessor_past_buffer.gltf",
        past.gltf_embedded().into_bytes(),
        Kind::Parse,
        "bufferView",
    ));
    let mut view_past = tetrahedron_doc();
    view_past.json["bufferViews"][0]["byteLength"] = json!(4096);
    out.push(h(
        "view_past_buffer.gltf",
        view_past.gltf_embedded().into_bytes(),
        Kind::Parse,
        "bufferView 0",
    ));
    let short = tetrahedron_doc();
    let mut j: Value = serde_json::from_str(&short.gltf_embedded()).unwrap();
    j["buffers"][0]["byteLength"] = json!(short.bin.len() + 4);
    out.push(h(
        "short_buffer.gltf",
        j.to_string().into_bytes(),
        Kind::Parse,
        "byteLength",
    ));
    // A count that would need 2^40 * 12 bytes: refused before any allocation.
    let mut huge = tetrahedron_doc();
    huge.json["accessors"][0]["count"] = json!(1u64 << 40);
    out.push(h(
        "huge_count.gltf",
        huge.gltf_embedded().into_bytes(),
        Kind::Parse,
        "need",
    ));
    let mut huge_unbacked = tetrahedron_doc();
    huge_unbacked.json["accessors"][0]
        .as_object_mut()
        .unwrap()
        .remove("bufferView");
    huge_unbacked.json["accessors"][0]["count"] = json!(1u64 << 40);
    out.push(h(
        "huge_unbacked.gltf",
        huge_unbacked.gltf_embedded().into_bytes(),
        Kind::Unsupported,
        "bufferView",
    ));

    let mut cyc = tetrahedron_doc();
    cyc.json["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
    out.push(h(
        "cycle.gltf",
        cyc.gltf_embedded().into_bytes(),
        Kind::Parse,
        "cycle",
    ));
    let mut selfloop = tetrahedron_doc();
    selfloop.json["nodes"] = json!([{"mesh": 0, "children": [0]}]);
    out.push(h(
        "self_loop.gltf",
        selfloop.gltf_embedded().into_bytes(),
        Kind::Parse,
        "cycle",
    ));
    let mut unrooted = tetrahedron_doc();
    unrooted.json.as_object_mut().unwrap().remove("scenes");
    unrooted.json.as_object_mut().unwrap().remove("scene");
    unrooted.json["nodes"] =
        json!([{"mesh": 0, "children": [1]}, {"children": [2]}, {"children": [0]}]);
    out.push(h(
        "unrooted_cycle.gltf",
        unrooted.gltf_embedded().into_bytes(),
        Kind::Parse,
        "cycle",
    ));
    let mut two = tetrahedron_doc();
    two.json["nodes"] = json!([{"children": [2]}, {"children": [2]}, {"mesh": 0}]);
    two.json["scenes"] = json!([{"nodes": [0, 1]}]);
    out.push(h(
        "two_parents.gltf",
        two.gltf_embedded().into_bytes(),
        Kind::Parse,
        "both",
    ));
    // A chain of 100,000 nodes: refused by the depth limit, walked without recursion.
    let mut deep = tetrahedron_doc();
    let chain: Vec<Value> = (0..100_000u32)
        .map(|k| {
            if k + 1 < 100_000 {
                json!({"children": [k + 1]})
            } else {
                json!({"mesh": 0})
            }
        })
        .collect();
    deep.json["nodes"] = Value::Array(chain);
    out.push(h(
        "deep.gltf",
        deep.gltf_embedded().into_bytes(),
        Kind::Parse,
        "levels",
    ));

    let mut mode = tetrahedron_doc();
    mode.json["meshes"][0]["primitives"][0]["mode"] = json!(9);
    out.push(h(
        "bad_mode.gltf",
        mode.gltf_embedded().into_bytes(),
        Kind::Parse,
        "mode",
    ));
    let mut v1 = tetrahedron_doc();
    v1.json["asset"]["version"] = json!("1.0");
    out.push(h(
        "gltf1.gltf",
        v1.gltf_embedded().into_bytes(),
        Kind::Unsupported,
        "1.0",
    ));
    let remote = tetrahedron_doc();
    out.push(h(
        "remote.gltf",
        remote
            .gltf_external("https://example.com/a.bin")
            .into_bytes(),
        Kind::Unsupported,
        "local",
    ));
    // OBJ files tobj or sdfbake's own scans once mishandled, and other refusals.
    out.push(h(
        "huge_face_index.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n".to_vec(),
        Kind::Parse,
        "line 4",
    ));
    out.push(h(
        "min_face_index.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -9223372036854775808\n".to_vec(),
        Kind::InvalidMesh,
        "line 4",
    ));
    out.push(h(
        "zero_face_index.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n".to_vec(),
        Kind::InvalidMesh,
        "does not exist",
    ));
    out.push(h(
        "non_utf8_number.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 \xff\nf 1 2 3\n".to_vec(),
        Kind::Parse,
        "line 3",
    ));
    out.push(h(
        "overflow_coordinate.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 1e39\nf 1 2 3\n".to_vec(),
        Kind::InvalidMesh,
        "infinite",
    ));
    out.push(h(
        "only_points.obj",
        b"v 0 0 0\nv 1 0 0\np 1 2\nl 1 2\n".to_vec(),
        Kind::InvalidMesh,
        "no triangles",
    ));
    // Buffer URIs that name no regular file: once an IO error about the folder, or (a device)
    // a read without end.
    let empty_uri = tetrahedron_doc();
    out.push(h(
        "empty_uri.gltf",
        empty_uri.gltf_external("").into_bytes(),
        Kind::Parse,
        "empty uri",
    ));
    let dir_uri = tetrahedron_doc();
    out.push(h(
        "dir_uri.gltf",
        dir_uri.gltf_external(".").into_bytes(),
        Kind::Parse,
        "not a regular file",
    ));
    #[cfg(unix)]
    {
        let dev = tetrahedron_doc();
        out.push(h(
            "dev_zero_uri.gltf",
            dev.gltf_external("/dev/zero").into_bytes(),
            Kind::Parse,
            "not a regular file",
        ));
    }
    // Bufferless accessors each under the limit, together over it: four primitives reading
    // one accessor of 2^19 elements once took 4 x 2^19 x ~70 bytes.
    let mut shared = tetrahedron_doc();
    shared.json["accessors"][0]
        .as_object_mut()
        .unwrap()
        .remove("bufferView");
    shared.json["accessors"][0]["count"] = json!(1u64 << 19);
    let prim = json!({"attributes": {"POSITION": 0}, "mode": 4});
    shared.json["meshes"][0]["primitives"] = json!([prim, prim, prim, prim]);
    out.push(h(
        "unbacked_shared.gltf",
        shared.gltf_embedded().into_bytes(),
        Kind::Unsupported,
        "together",
    ));
    // JSON nested 100,000 deep in a member that is read: refused by the parser's recursion
    // limit, without a stack overflow. (In members that are skipped unread, such as root
    // `extras`, the nesting is passed over just as safely and the file fails for what it
    // lacks.)
    let mut nested = tetrahedron_doc();
    nested.json["nodes"][0]["extensions"] = json!({"X_deep": "@"});
    let text = nested.gltf_embedded().replace(
        "\"@\"",
        &format!("{}{}", "[".repeat(100_000), "]".repeat(100_000)),
    );
    out.push(h(
        "nested_json.gltf",
        text.into_bytes(),
        Kind::Parse,
        "recursion limit",
    ));

    let mut no_tris = tetrahedron_doc();
    no_tris.json["meshes"][0]["primitives"][0]["mode"] = json!(1);
    out.push(h(
        "only_lines.gltf",
        no_tris.gltf_embedded().into_bytes(),
        Kind::InvalidMesh,
        "no triangles",
    ));
    out
}

// ---------------------------------------------------------------------- f64 oracles (slow)

use glam::DVec3;

/// Distance from `p` to segment `[a, b]`, in f64.
pub fn segment_distance_f64(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + t * ab)).length()
}

/// Distance from `p` to triangle `(a, b, c)` in f64, the obvious way: the distance to the
/// plane when the projection falls inside (all three edge tests agree), else the nearest of
/// the three edges. Degenerate triangles are their edges.
pub fn triangle_distance_f64(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let n = (b - a).cross(c - a);
    let nn = n.length_squared();
    if nn > 0.0 {
        let q = p - n * ((p - a).dot(n) / nn);
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(u, v)| (v - u).cross(q - u).dot(n) >= 0.0);
        if inside {
            return (p - a).dot(n).abs() / nn.sqrt();
        }
    }
    segment_distance_f64(p, a, b)
        .min(segment_distance_f64(p, b, c))
        .min(segment_distance_f64(p, c, a))
}

/// Unsigned distance from `p` to the mesh, brute force over every triangle in f64.
pub fn mesh_distance_f64(m: &sdfbake::mesh::TriMesh, p: DVec3) -> f64 {
    (0..m.num_triangles())
        .map(|t| {
            let [a, b, c] = m.triangle(t).map(|v| v.as_dvec3());
            triangle_distance_f64(p, a, b, c)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Generalized winding number of the mesh at `p`: the sum of the triangles' signed solid
/// angles (Van Oosterom and Strackee's formula), over 4 pi, in f64. Written here independently
/// of the library's version.
pub fn winding_f64(m: &sdfbake::mesh::TriMesh, p: DVec3) -> f64 {
    let mut s = 0.0;
    for t in 0..m.num_triangles() {
        let [a, b, c] = m.triangle(t).map(|v| v.as_dvec3() - p);
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        let num = a.dot(b.cross(c));
        let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
        s += 2.0 * num.atan2(den);
    }
    s / (4.0 * std::f64::consts::PI)
}

/// The triangles of a unit icosphere (`subdivisions` levels) whose centroids `keep` accepts:
/// spheres with holes, cups, for the open-mesh tests.
pub fn sphere_part(subdivisions: u32, keep: &dyn Fn(glam::Vec3) -> bool) -> sdfbake::mesh::TriMesh {
    let s = sdfbake::mesh::shapes::icosphere(1.0, subdivisions).unwrap();
    let tris: Vec<[u32; 3]> = (0..s.num_triangles())
        .filter(|&t| keep(s.triangle(t).iter().copied().sum::<glam::Vec3>() / 3.0))
        .map(|t| s.triangles()[t])
        .collect();
    sdfbake::mesh::TriMesh::new(s.positions().to_vec(), tris).unwrap()
}
