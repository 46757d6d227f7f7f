//! Helpers shared by the integration tests: where the shared corpus is, and its facts.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/meshes` next to the checkout, if it exists. Tests that need it print a line and
/// return early when it does not, so a lone clone still tests itself with `data/`.
pub fn corpus_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
    if dir.join("facts.json").is_file() {
        Some(dir)
    } else {
        eprintln!("SKIP: ../shared/meshes not found; corpus checks not run");
        None
    }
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

/// A fresh folder under the system temporary directory, removed (with its contents) on drop.
/// The name holds the process id, a caller tag and a counter, so parallel tests never share it.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("sdfbake-test-{}-{tag}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    pub fn path(&self) -> &std::path::Path {
        &self.0
    }

    /// Writes `bytes` to `name` inside the folder and returns the full path.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, bytes).expect("write temp file");
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
