//! Where the repository's fixtures are.

use frostdem_format::{PackingFile, read_packing};
use std::path::PathBuf;

/// The repository's root (this crate is `crates/testkit`).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A file under the repository's `fixtures/` (not canonicalised), e.g. `fixture("tiny-column.json")`.
pub fn fixture(rel: &str) -> PathBuf {
    repo().join("fixtures").join(rel)
}

/// The tiny real packing `fixtures/tiny-column.json` (≈ 190 particles in a 15 mm × 30 mm column,
/// made by the generator: `cargo run -p frostdem-packing --example make_fixtures`).
pub fn tiny_column_path() -> PathBuf {
    fixture("tiny-column.json")
}

/// [`tiny_column_path`] read and validated.
pub fn tiny_column() -> PackingFile {
    read_packing(&tiny_column_path()).expect("fixtures/tiny-column.json")
}

/// The tiny accuracy scene `fixtures/scenes/accuracy-tiny.toml` (the tiny-column packing, a
/// 20 mm sample between +1 °C and −7 °C plates, implicit 60 s, 120 min, records every 4 min);
/// [`crate::tiny_scene`] builds its packing, plates and initial state in code.
pub fn tiny_scene_path() -> PathBuf {
    fixture("scenes/accuracy-tiny.toml")
}
