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
