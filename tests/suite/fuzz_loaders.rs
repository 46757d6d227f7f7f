//! Fuzz-style property tests of every file reader on stable Rust: random bytes and mutations
//! (bit flips, interesting integers, truncations, deletions, splices, number swaps in text) of
//! small valid files made here (OBJ, glTF, GLB, STL, PLY, native / NPY / EXR grids, NPY point
//! lists).
//!
//! Every input must give `Ok` or an `Err` whose message names the file: never a panic, and
//! never a large allocation. A counting global allocator measures the peak of live bytes each
//! case allocates on its thread; a header that declares a huge size must be refused before the
//! allocation, so the peak stays within a fixed budget plus a small multiple of the input.
//!
//! Runs are deterministic (a fixed seed per target) and bounded twice: by a case count and by
//! wall-clock time per target, so the suite stays within a few seconds per target in CI.
//! `SDFBAKE_FUZZ_CASES=N` runs N cases per target and lifts the time limit (for long local
//! runs); `SDFBAKE_FUZZ_SECONDS=S` changes the per-target time limit.

use crate::common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glam::{UVec3, Vec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use sdfbake::bake::bake_field;
use sdfbake::grid::GridSpec;
use sdfbake::grid::io::{self, GridFormat, GridMeta, ValueType, npy};
use sdfbake::sdf::Sdf;

// ------------------------------------------------------------------ allocation accounting

/// The system allocator, counting live bytes per thread and their peak. Loaders run on the
/// calling thread, so the peak of one case is what that case allocated.
struct Counting;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn add_live(delta: isize) {
    let _ = LIVE.try_with(|l| {
        let v = l.get() + delta;
        l.set(v);
        let _ = PEAK.try_with(|p| {
            if v > p.get() {
                p.set(v);
            }
        });
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            add_live(layout.size() as isize);
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            add_live(layout.size() as isize);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        add_live(-(layout.size() as isize));
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            add_live(new_size as isize - layout.size() as isize);
        }
        p
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Runs `f` and returns its result with the peak of bytes it had allocated at once.
fn measure_peak<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let out = f();
    let peak = PEAK.with(Cell::get) - base;
    (out, peak.max(0) as usize)
}

/// What one case may allocate: a fixed 48 MiB (decoder tables, buffers) plus 64 bytes per
/// input byte (a mesh or grid decoded from its file is a small multiple of it).
fn budget(input_len: usize) -> usize {
    (48 << 20) + 64 * input_len
}

// ----------------------------------------------------------------------- run configuration

/// Cases per target: the default, or `SDFBAKE_FUZZ_CASES`.
fn cases(default: u32) -> u32 {
    std::env::var("SDFBAKE_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Wall-clock limit per target: 3 s, or `SDFBAKE_FUZZ_SECONDS`, or none when
/// `SDFBAKE_FUZZ_CASES` asks for a number of cases.
fn time_limit() -> Option<Duration> {
    if let Some(s) = std::env::var("SDFBAKE_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
    {
        return Some(Duration::from_secs_f64(s));
    }
    if std::env::var("SDFBAKE_FUZZ_CASES").is_ok() {
        return None;
    }
    Some(Duration::from_secs(3))
}

// --------------------------------------------------------------------------------- mutations

/// Integers that break parsers: zero, all ones, sign bits, powers of two around type limits.
const INTERESTING: [u64; 12] = [
    0,
    1,
    0x7f,
    0xff,
    0x7fff,
    0xffff,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    0x7fc0_0000, // f32 NaN
    0x7f80_0000, // f32 +inf
    u64::MAX,
];

/// Numbers that break text formats when they replace a number.
const NUMBERS: [&str; 17] = [
    "0",
    "-1",
    "-9223372036854775808",
    "1048577",
    "16777216",
    "1",
    "3",
    "65536",
    "2147483647",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "99999999999999999999999",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
];

/// One edit of an input. Positions are reduced modulo the current length when applied, so
/// every edit applies to any input and shrinks well.
#[derive(Clone, Debug)]
enum Op {
    Flip {
        at: usize,
        bit: u8,
    },
    Set {
        at: usize,
        v: u8,
    },
    Interesting {
        at: usize,
        which: usize,
        width: u8,
    },
    Truncate {
        at: usize,
    },
    Delete {
        at: usize,
        len: usize,
    },
    Duplicate {
        at: usize,
        len: usize,
        to: usize,
    },
    Splice {
        file: usize,
        at: usize,
        len: usize,
        to: usize,
    },
    Number {
        nth: usize,
        which: usize,
    },
}

fn op() -> impl Strategy<Value = Op> {
    let pos = any::<u32>().prop_map(|v| v as usize);
    prop_oneof![
        (pos.clone(), 0u8..8).prop_map(|(at, bit)| Op::Flip { at, bit }),
        (pos.clone(), any::<u8>()).prop_map(|(at, v)| Op::Set { at, v }),
        (
            pos.clone(),
            0..INTERESTING.len(),
            prop_oneof![Just(1u8), Just(2), Just(4), Just(8)]
        )
            .prop_map(|(at, which, width)| Op::Interesting { at, which, width }),
        pos.clone().prop_map(|at| Op::Truncate { at }),
        (pos.clone(), 1usize..64).prop_map(|(at, len)| Op::Delete { at, len }),
        (pos.clone(), 1usize..256, pos.clone()).prop_map(|(at, len, to)| Op::Duplicate {
            at,
            len,
            to
        }),
        (any::<u8>(), pos.clone(), 1usize..256, pos.clone()).prop_map(|(f, at, len, to)| {
            Op::Splice {
                file: f as usize,
                at,
                len,
                to,
            }
        }),
        (pos, 0..NUMBERS.len()).prop_map(|(nth, which)| Op::Number { nth, which }),
    ]
}

/// Byte ranges of the numbers in `b` (runs of digits, with a leading '-' and a fraction or
/// exponent), for [`Op::Number`].
fn number_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let mut s = i;
            if s > 0 && b[s - 1] == b'-' {
                s -= 1;
            }
            let mut e = i;
            while e < b.len() && (b[e].is_ascii_digit() || matches!(b[e], b'.' | b'e' | b'E')) {
                e += 1;
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

fn apply(ops: &[Op], mut b: Vec<u8>, corpus: &[Vec<u8>]) -> Vec<u8> {
    for op in ops {
        let n = b.len();
        match *op {
            Op::Flip { at, bit } if n > 0 => b[at % n] ^= 1 << bit,
            Op::Set { at, v } if n > 0 => b[at % n] = v,
            Op::Interesting { at, which, width } if n > 0 => {
                let bytes = INTERESTING[which].to_le_bytes();
                let at = at % n;
                let w = (width as usize).min(n - at);
                b[at..at + w].copy_from_slice(&bytes[..w]);
            }
            Op::Truncate { at } => b.truncate(at % (n + 1)),
            Op::Delete { at, len } if n > 0 => {
                let at = at % n;
                b.drain(at..(at + len).min(n));
            }
            Op::Duplicate { at, len, to } if n > 0 => {
                let at = at % n;
                let piece = b[at..(at + len).min(n)].to_vec();
                let to = to % (n + 1);
                b.splice(to..to, piece);
            }
            Op::Splice { file, at, len, to } => {
                let src = &corpus[file % corpus.len()];
                if !src.is_empty() {
                    let at = at % src.len();
                    let piece = &src[at..(at + len).min(src.len())];
                    let to = to % (n + 1);
                    let end = (to + piece.len()).min(n);
                    b.splice(to..end, piece.iter().copied());
                }
            }
            Op::Number { nth, which } => {
                let spans = number_spans(&b);
                if !spans.is_empty() {
                    let (s, e) = spans[nth % spans.len()];
                    b.splice(s..e, NUMBERS[which].bytes());
                }
            }
            _ => {}
        }
    }
    b
}

/// An input: a mutated corpus file, or random bytes (half of them after a corpus file's first
/// bytes, so they get past the magic check).
fn input(corpus: Vec<Vec<u8>>) -> impl Strategy<Value = Vec<u8>> {
    let n = corpus.len();
    let c1 = corpus.clone();
    let c2 = corpus;
    prop_oneof![
        8 => (0..n, prop::collection::vec(op(), 1..6))
            .prop_map(move |(f, ops)| apply(&ops, c1[f].clone(), &c1)),
        1 => prop::collection::vec(any::<u8>(), 0..512),
        1 => (0..n, 0usize..16, prop::collection::vec(any::<u8>(), 0..512)).prop_map(
            move |(f, keep, mut tail)| {
                let head = &c2[f][..keep.min(c2[f].len())];
                let mut v = head.to_vec();
                v.append(&mut tail);
                v
            }
        ),
    ]
}

// ----------------------------------------------------------------- structured JSON edits

/// One edit of a JSON document, addressed by the index of a node in a depth-first walk
/// (reduced modulo the node count), so that edits reach the loader's checks behind the parser.
#[derive(Clone, Debug)]
enum JsonOp {
    /// A number becomes one of [`NUMBERS`] (or a small index 0..8).
    Number { nth: usize, which: usize },
    /// A member or element is removed.
    Remove { nth: usize },
    /// A node's value becomes a copy of another node's (children lists pointing back up,
    /// accessors in place of views, ...).
    Copy { from: usize, to: usize },
    /// A string becomes one that loaders interpret.
    Text { nth: usize, which: usize },
    /// An array gets one of its own elements again (shared children, repeated primitives).
    Grow { nth: usize },
}

const TEXTS: [&str; 8] = [
    "VEC3",
    "SCALAR",
    "MAT4",
    "",
    "data:application/octet-stream;base64,AAAA",
    "missing.bin",
    "../../../../etc/passwd",
    "KHR_mesh_quantization",
];

fn json_op() -> impl Strategy<Value = JsonOp> {
    let pos = any::<u16>().prop_map(|v| v as usize);
    prop_oneof![
        4 => (pos.clone(), 0..NUMBERS.len() + 8).prop_map(|(nth, which)| JsonOp::Number { nth, which }),
        2 => pos.clone().prop_map(|nth| JsonOp::Remove { nth }),
        2 => (pos.clone(), pos.clone()).prop_map(|(from, to)| JsonOp::Copy { from, to }),
        1 => (pos.clone(), 0..TEXTS.len()).prop_map(|(nth, which)| JsonOp::Text { nth, which }),
        1 => pos.prop_map(|nth| JsonOp::Grow { nth }),
    ]
}

/// JSON pointers of every node of `v`, depth first.
fn pointers(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
    use serde_json::Value;
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                pointers(
                    c,
                    format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")),
                    out,
                );
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                pointers(c, format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
    out.push(at);
}

fn apply_json(ops: &[JsonOp], mut v: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    for op in ops {
        let mut ptrs = Vec::new();
        pointers(&v, String::new(), &mut ptrs);
        let pick = |n: usize| ptrs[n % ptrs.len()].clone();
        match *op {
            JsonOp::Number { nth, which } => {
                // Only numbers are candidates, so that most edits change a count or an index.
                let nums: Vec<&String> = ptrs
                    .iter()
                    .filter(|p| v.pointer(p).is_some_and(Value::is_number))
                    .collect();
                if nums.is_empty() {
                    continue;
                }
                let p = nums[nth % nums.len()].clone();
                let new = if which < NUMBERS.len() {
                    serde_json::from_str(NUMBERS[which]).unwrap_or(Value::Null)
                } else {
                    Value::from(which - NUMBERS.len())
                };
                if let Some(t) = v.pointer_mut(&p) {
                    *t = new;
                }
            }
            JsonOp::Remove { nth } => {
                let p = pick(nth);
                if let Some((parent, last)) = p.rsplit_once('/')
                    && let Some(t) = v.pointer_mut(parent)
                {
                    match t {
                        Value::Object(m) => {
                            m.remove(&last.replace("~1", "/").replace("~0", "~"));
                        }
                        Value::Array(a) => {
                            if let Ok(i) = last.parse::<usize>()
                                && i < a.len()
                            {
                                a.remove(i);
                            }
                        }
                        _ => {}
                    }
                }
            }
            JsonOp::Copy { from, to } => {
                let (f, t) = (pick(from), pick(to));
                // Never copy a node into its own subtree's root (that would only grow it).
                if t.is_empty() || f.starts_with(&format!("{t}/")) {
                    continue;
                }
                if let Some(val) = v.pointer(&f).cloned()
                    && let Some(dst) = v.pointer_mut(&t)
                {
                    *dst = val;
                }
            }
            JsonOp::Text { nth, which } => {
                let strs: Vec<&String> = ptrs
                    .iter()
                    .filter(|p| v.pointer(p).is_some_and(Value::is_string))
                    .collect();
                if strs.is_empty() {
                    continue;
                }
                let p = strs[nth % strs.len()].clone();
                if let Some(t) = v.pointer_mut(&p) {
                    *t = Value::from(TEXTS[which]);
                }
            }
            JsonOp::Grow { nth } => {
                let arrs: Vec<&String> = ptrs
                    .iter()
                    .filter(|p| {
                        v.pointer(p)
                            .is_some_and(|x| x.as_array().is_some_and(|a| !a.is_empty()))
                    })
                    .collect();
                if arrs.is_empty() {
                    continue;
                }
                let p = arrs[nth % arrs.len()].clone();
                if let Some(Value::Array(a)) = v.pointer_mut(&p) {
                    let first = a[0].clone();
                    a.push(first);
                }
            }
        }
    }
    v
}

// ------------------------------------------------------------------------------ the harness

/// Runs `load` on `default_cases` generated inputs (fewer if the time limit comes first).
/// `load` gets the input's bytes and a folder; it writes the file(s) it needs and returns the
/// loader's result as `Err(message)` or `Ok(())`, plus the file name an error must mention.
fn fuzz(
    target: &str,
    seed: u8,
    corpus: Vec<Vec<u8>>,
    default_cases: u32,
    load: impl Fn(&[u8], &Path) -> (Result<(), String>, String),
) {
    fuzz_with(target, seed, input(corpus), default_cases, load);
}

/// Input bytes that print as an escaped string when proptest reports a failing case.
#[derive(Clone)]
struct Bytes(Vec<u8>);

impl std::fmt::Debug for Bytes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "b\"{}\" ({} bytes)", self.0.escape_ascii(), self.0.len())
    }
}

/// [`fuzz`] with any input strategy.
fn fuzz_with(
    target: &str,
    seed: u8,
    strategy: impl Strategy<Value = Vec<u8>>,
    default_cases: u32,
    load: impl Fn(&[u8], &Path) -> (Result<(), String>, String),
) {
    let dir = common::TempDir::new(&format!("fuzz-{target}"));
    let config = Config {
        cases: cases(default_cases),
        failure_persistence: None,
        max_shrink_iters: 2000,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]),
    );
    let limit = time_limit();
    let start = Instant::now();
    let ran = Cell::new(0u32);
    let loaded = Cell::new(0u32);
    let kinds = std::cell::RefCell::new(std::collections::BTreeMap::<String, u32>::new());
    let result = runner.run(&strategy.prop_map(Bytes), |Bytes(bytes)| {
        // Past the time limit (once a tenth of the cases ran) every further case passes at
        // once. A failure found before stays a failure: proptest keeps the smallest input that
        // failed, so it is reported, shrunk as far as the clock allowed.
        if limit.is_some_and(|l| start.elapsed() > l) && ran.get() >= cases(default_cases) / 10 {
            return Ok(());
        }
        ran.set(ran.get() + 1);
        let (outcome, peak) = measure_peak(|| {
            std::panic::catch_unwind(AssertUnwindSafe(|| load(&bytes, dir.path())))
        });
        let (result, name) = match outcome {
            Ok(r) => r,
            Err(_) => {
                return Err(TestCaseError::fail(format!(
                    "{target}: the loader panicked on {} bytes",
                    bytes.len()
                )));
            }
        };
        if peak > budget(bytes.len()) {
            return Err(TestCaseError::fail(format!(
                "{target}: a {}-byte input made the loader allocate {peak} bytes at once \
                 (budget {})",
                bytes.len(),
                budget(bytes.len())
            )));
        }
        match &result {
            Ok(()) => loaded.set(loaded.get() + 1),
            Err(msg) => {
                // The kind of refusal, without the file name: how deep the inputs reach.
                let key: String = msg
                    .replace(&dir.path().join(&name).display().to_string(), "")
                    .chars()
                    .filter(|c| !c.is_ascii_digit())
                    .take(60)
                    .collect();
                *kinds.borrow_mut().entry(key).or_default() += 1;
            }
        }
        if let Err(msg) = result
            && !msg.contains(&name)
        {
            return Err(TestCaseError::fail(format!(
                "{target}: the error does not name the file {name}: {msg}"
            )));
        }
        Ok(())
    });
    eprintln!(
        "{target}: {} cases in {:.2} s, {} loaded, {} distinct refusals",
        ran.get(),
        start.elapsed().as_secs_f64(),
        loaded.get(),
        kinds.borrow().len()
    );
    if std::env::var("SDFBAKE_FUZZ_VERBOSE").is_ok() {
        for (k, n) in kinds.borrow().iter() {
            eprintln!("  {n:6} {k}");
        }
    }
    if let Err(e) = result {
        panic!("{e}");
    }
}

/// Writes `bytes` as `name` in `dir` and returns the path.
fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write fuzz input");
    p
}

fn err_string<T>(r: sdfbake::Result<T>) -> Result<(), String> {
    r.map(|_| ()).map_err(|e| e.to_string())
}

// ------------------------------------------------------------------------------- the corpus

fn obj_corpus() -> Vec<Vec<u8>> {
    vec![
        std::fs::read(common::data_dir().join("box.obj")).unwrap(),
        // Groups, objects, materials, texture and normal indices, negative indices, a concave
        // quad, a pentagon, points and lines, comments, CRLF line ends.
        b"# test\r\nmtllib none.mtl\r\no a\r\nv 0 0 0\r\nv 2 1 0\r\nv 0 2 0\r\nv 1 1 0\r\n\
          vt 0 0\r\nvn 0 0 1\r\nusemtl m\r\nf 1/1/1 2/1/1 3/1/1 4/1/1\r\ng b\r\n\
          v 0 0 1\r\nv 1 0 1\r\nv 1 1 1\r\nv 0 1 1\r\nv 0.5 1.5 1\r\nf -5 -4 -3 -1 -2\r\n\
          p 1\r\nl 1 2\r\nf 5//1 6//1 7//1\r\n"
            .to_vec(),
        b"v 1e-30 0 0\nv 0 1e30 0\nv 0 0 1\nv 1 1 1 1\nf 1 2 3\nf 2 3 4\nf 1 1 2\n".to_vec(),
    ]
}

fn gltf_corpus() -> Vec<Vec<u8>> {
    use serde_json::json;
    let tet = common::tetrahedron_doc();
    let mut out = vec![
        tet.gltf_embedded().into_bytes(),
        tet.glb(),
        std::fs::read(common::data_dir().join("scene.gltf")).unwrap(),
    ];
    // A sparse accessor over a bufferless base, a strip, u16 indices and a TRS node.
    let mut d = common::GltfDoc::new();
    let (p, _) = common::tetrahedron();
    let pa = d.positions(&p);
    let idx: Vec<u8> = [0u16, 1, 2, 3, 0, 1]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let iv = d.view(&idx);
    let ia =
        d.accessor(json!({"bufferView": iv, "componentType": 5123, "count": 6, "type": "SCALAR"}));
    let sparse_idx = d.view(&[1u8, 0, 0, 0]);
    let sparse_val: Vec<u8> = [0.5f32, 0.5, 0.5]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let sv = d.view(&sparse_val);
    let sa = d.accessor(json!({
        "componentType": 5126, "count": 4, "type": "VEC3",
        "sparse": {"count": 1,
                   "indices": {"bufferView": sparse_idx, "componentType": 5121},
                   "values": {"bufferView": sv}}
    }));
    let m = d.mesh(json!({"primitives": [
        {"attributes": {"POSITION": pa}, "indices": ia, "mode": 5},
        {"attributes": {"POSITION": sa}, "mode": 4}
    ]}));
    let n = d.node(
        json!({"mesh": m, "translation": [1, 2, 3], "rotation": [0, 0.6, 0, 0.8],
                          "scale": [1, -1, 1]}),
    );
    let parent = d.node(json!({"children": [n]}));
    d.root(parent);
    out.push(d.gltf_embedded().into_bytes());
    out.push(d.glb());
    out
}

struct Ball;
impl Sdf for Ball {
    fn distance(&self, p: Vec3) -> f32 {
        p.length() - 0.6
    }
}

/// Small grid files of each format and value type: (format, value type, bytes, sidecar).
fn grid_corpus(dir: &Path) -> Vec<(GridFormat, Vec<u8>, Option<Vec<u8>>)> {
    let spec = GridSpec::new(Vec3::splat(-1.0), 0.25, UVec3::new(9, 8, 7)).unwrap();
    let g = bake_field(&Ball, &spec, None);
    let meta = GridMeta::new("ball")
        .with_sign_method("analytic")
        .with_param("r", 0.6);
    let mut out = Vec::new();
    for format in GridFormat::ALL {
        for vt in [ValueType::F32, ValueType::F16] {
            let p = dir.join(format!("seed_{vt}.{}", format.extension()));
            io::save(&p, &g, &meta, format, vt).unwrap();
            let side =
                (format == GridFormat::Npy).then(|| std::fs::read(npy::sidecar_path(&p)).unwrap());
            out.push((format, std::fs::read(&p).unwrap(), side));
        }
    }
    out
}

// ------------------------------------------------------------------------------- the targets

#[test]
fn obj_parser_survives_mutations_and_random_bytes() {
    fuzz("obj", 1, obj_corpus(), 8000, |b, dir| {
        let p = put(dir, "fuzz.obj", b);
        (err_string(sdfbake::mesh::load(&p)), "fuzz.obj".into())
    });
}

#[test]
fn gltf_loader_survives_mutations_and_random_bytes() {
    fuzz("gltf", 2, gltf_corpus(), 8000, |b, dir| {
        // The same bytes as .gltf and as .glb: the extension picks the container parser.
        let name = if b.starts_with(b"glTF") {
            "fuzz.glb"
        } else {
            "fuzz.gltf"
        };
        let p = put(dir, name, b);
        let r = err_string(sdfbake::mesh::load(&p));
        if r.is_err() {
            // The f64 path refuses what the f32 path refuses.
            if let Ok(w) = sdfbake::mesh::gltf::load_gltf_f64(&p) {
                let fits = w.positions.iter().all(|q| q.as_vec3().is_finite());
                if fits {
                    return (
                        Err(format!("f32 load failed, f64 load worked: {r:?}")),
                        "-".into(),
                    );
                }
            }
        }
        (r, name.into())
    });
}

#[test]
fn grid_readers_survive_mutations_and_random_bytes() {
    let seeds = common::TempDir::new("fuzz-grid-seeds");
    let corpus = grid_corpus(seeds.path());
    let sidecar = corpus
        .iter()
        .find_map(|(_, _, s)| s.clone())
        .expect("an npy sidecar");
    let files: Vec<Vec<u8>> = corpus.into_iter().map(|(_, b, _)| b).collect();
    fuzz("grid", 3, files, 8000, |b, dir| {
        // `load` goes by content; an NPY file gets the sidecar of the seed grid next to it.
        let p = put(dir, "fuzz.grid", b);
        std::fs::write(npy::sidecar_path(&p), &sidecar).unwrap();
        (err_string(io::load(&p)), "fuzz.grid".into())
    });
}

#[test]
fn npy_sidecar_reader_survives_mutations() {
    let seeds = common::TempDir::new("fuzz-sidecar-seeds");
    let corpus = grid_corpus(seeds.path());
    let (npy_f32, side) = corpus
        .iter()
        .find_map(|(f, b, s)| (*f == GridFormat::Npy).then(|| (b.clone(), s.clone().unwrap())))
        .unwrap();
    fuzz("sidecar", 4, vec![side], 4000, move |b, dir| {
        let p = put(dir, "fuzz.npy", &npy_f32);
        let car = npy::sidecar_path(&p);
        std::fs::write(&car, b).unwrap();
        // Errors about the sidecar name the sidecar, which contains the grid's name.
        (err_string(io::load(&p)), "fuzz.npy".into())
    });
}

#[test]
fn npy_points_reader_survives_mutations_and_random_bytes() {
    let seeds = common::TempDir::new("fuzz-points-seeds");
    let pts: Vec<f32> = (0..30).map(|k| k as f32 * 0.25 - 3.0).collect();
    let a = seeds.path().join("a.npy");
    npy::write_npy(&a, &[10, 3], &pts, ValueType::F32).unwrap();
    let b16 = seeds.path().join("b.npy");
    npy::write_npy(&b16, &[5, 3], &pts[..15], ValueType::F16).unwrap();
    // An <f8 file in NPY 2.0 written by hand.
    let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }";
    let mut f8 = b"\x93NUMPY\x02\x00".to_vec();
    f8.extend((dict.len() as u32 + 1).to_le_bytes());
    f8.extend(dict.bytes());
    f8.push(b'\n');
    for k in 0..6 {
        f8.extend((k as f64 * 0.5).to_le_bytes());
    }
    let corpus = vec![std::fs::read(&a).unwrap(), std::fs::read(&b16).unwrap(), f8];
    fuzz("points", 5, corpus, 8000, |b, dir| {
        let p = put(dir, "fuzz.npy", b);
        (err_string(npy::read_npy_points(&p)), "fuzz.npy".into())
    });
}

#[test]
fn gltf_loader_survives_structured_json_edits() {
    // The JSON of each glTF in the corpus (GLB JSON chunks too), edited as JSON, then written
    // back as .gltf (buffers embedded) or re-wrapped with its BIN chunk as .glb.
    let docs: Vec<(serde_json::Value, Option<Vec<u8>>)> = {
        let mut d = Vec::new();
        for b in gltf_corpus() {
            if b.starts_with(b"glTF") {
                let jlen = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
                let json = serde_json::from_slice(&b[20..20 + jlen]).unwrap();
                let rest = &b[20 + jlen..];
                let bin = (rest.len() >= 8).then(|| {
                    let blen = u32::from_le_bytes(rest[0..4].try_into().unwrap()) as usize;
                    rest[8..8 + blen].to_vec()
                });
                d.push((json, bin));
            } else {
                d.push((serde_json::from_slice(&b).unwrap(), None));
            }
        }
        d
    };
    let n = docs.len();
    let strategy = (0..n, prop::collection::vec(json_op(), 1..5)).prop_map(move |(k, ops)| {
        let (json, bin) = &docs[k];
        let edited = apply_json(&ops, json.clone());
        match bin {
            Some(b) => common::glb_from_parts(edited.to_string().as_bytes(), Some(b), &[]),
            None => edited.to_string().into_bytes(),
        }
    });
    fuzz_with("gltf-json", 6, strategy, 8000, |b, dir| {
        let name = if b.starts_with(b"glTF") {
            "fuzz.glb"
        } else {
            "fuzz.gltf"
        };
        let p = put(dir, name, b);
        (err_string(sdfbake::mesh::load(&p)), name.into())
    });
}

// ------------------------------------------------------------------------ STL and PLY targets

/// The tetrahedron as binary STL (with a plain header and one starting with "solid", which
/// must still be found by its size), ASCII STL, and a quad-and-triangle STL with a polygon loop.
fn stl_corpus() -> Vec<Vec<u8>> {
    let (p, t) = common::tetrahedron();
    let tris: Vec<[[f32; 3]; 3]> = t
        .chunks(3)
        .map(|c| [p[c[0] as usize], p[c[1] as usize], p[c[2] as usize]])
        .collect();
    let binary = |header: &[u8]| {
        let mut b = vec![0u8; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend((tris.len() as u32).to_le_bytes());
        for tri in &tris {
            b.extend([0u8; 12]);
            for v in tri.iter().flatten() {
                b.extend(v.to_le_bytes());
            }
            b.extend([0u8; 2]);
        }
        b
    };
    let mut ascii = String::from("solid tet\n");
    for tri in &tris {
        ascii += "  facet normal 0 0 0\n    outer loop\n";
        for v in tri {
            ascii += &format!("      vertex {} {} {}\n", v[0], v[1], v[2]);
        }
        ascii += "    endloop\n  endfacet\n";
    }
    ascii += "endsolid tet\n";
    vec![
        binary(b"binary"),
        binary(b"solid exported by a CAD tool"),
        ascii.into_bytes(),
        b"solid q\r\nfacet normal 0 0 1\r\nouter loop\r\nvertex 0 0 0\r\nvertex 1 0 0\r\n\
          vertex 1 1 0\r\nvertex 0 1 0\r\nendloop\r\nendfacet\r\nendsolid q\r\n"
            .to_vec(),
    ]
}

/// The tetrahedron as ASCII PLY (with a quad face, colours and an extra element) and as
/// binary PLY in both byte orders with other numeric types.
fn ply_corpus() -> Vec<Vec<u8>> {
    let (p, t) = common::tetrahedron();
    let ascii = {
        let mut s = String::from(
            "ply\nformat ascii 1.0\ncomment tetrahedron\nelement vertex 4\n\
             property float x\nproperty float y\nproperty float z\nproperty uchar red\n\
             element face 4\nproperty list uchar int vertex_indices\n\
             element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n",
        );
        for v in &p {
            s += &format!("{} {} {} 200\n", v[0], v[1], v[2]);
        }
        for c in t.chunks(3) {
            s += &format!("3 {} {} {}\n", c[0], c[1], c[2]);
        }
        s += "0 1\n";
        s.into_bytes()
    };
    let binary = |big: bool| {
        let order = if big { "big" } else { "little" };
        let mut b = format!(
            "ply\r\nformat binary_{order}_endian 1.0\nelement vertex 4\nproperty double x\n\
             property float y\nproperty int16 z\nelement face 3\n\
             property list ushort uint vertex_index\nproperty float quality\nend_header\n"
        )
        .into_bytes();
        let put = |b: &mut Vec<u8>, le: &[u8]| {
            let mut v = le.to_vec();
            if big {
                v.reverse();
            }
            b.extend(v);
        };
        for v in &p {
            put(&mut b, &f64::from(v[0]).to_le_bytes());
            put(&mut b, &v[1].to_le_bytes());
            put(&mut b, &(v[2] as i16).to_le_bytes());
        }
        // Two triangles and a quad (triangulated by the reader).
        let faces: [&[u32]; 3] = [&[0, 2, 1], &[0, 1, 3], &[0, 3, 2, 1]];
        for f in faces {
            put(&mut b, &(f.len() as u16).to_le_bytes());
            for &i in f {
                put(&mut b, &i.to_le_bytes());
            }
            put(&mut b, &0.5f32.to_le_bytes());
        }
        b
    };
    vec![ascii, binary(false), binary(true)]
}

#[test]
fn stl_reader_survives_mutations_and_random_bytes() {
    fuzz("stl", 7, stl_corpus(), 8000, |b, dir| {
        let p = put(dir, "fuzz.stl", b);
        (err_string(sdfbake::mesh::load(&p)), "fuzz.stl".into())
    });
}

#[test]
fn ply_reader_survives_mutations_and_random_bytes() {
    fuzz("ply", 8, ply_corpus(), 8000, |b, dir| {
        let p = put(dir, "fuzz.ply", b);
        (err_string(sdfbake::mesh::load(&p)), "fuzz.ply".into())
    });
}
