//! # gcz-testkit: test support for the gcz workspace
//!
//! The tests of several crates read real slicer files from the shared
//! corpus, `../shared/corpus` beside the workspace root (see its
//! `MANIFEST.tsv`). A developer machine may not have it; CI has it and
//! sets `GCZ_REQUIRE_CORPUS=1`, under which a missing corpus (or a missing
//! file of it that a test names) is a failure, not a skip. This crate is
//! the one place that rule lives.
//!
//! ```
//! // Some(dir) when the corpus is there; None (after a note on stderr)
//! // when it is not and GCZ_REQUIRE_CORPUS is unset; a panic otherwise.
//! if let Some(dir) = gcz_testkit::corpus("doc example") {
//!     assert!(dir.join("MANIFEST.tsv").is_file());
//! }
//! ```

use std::path::{Path, PathBuf};

/// The environment variable under which a missing corpus fails the test.
pub const REQUIRE_CORPUS: &str = "GCZ_REQUIRE_CORPUS";

/// The workspace root (the directory of the top-level `Cargo.toml`).
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap_or_else(|_| Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."))
}

/// True if `GCZ_REQUIRE_CORPUS` is set to anything but `0` or empty.
pub fn corpus_required() -> bool {
    std::env::var_os(REQUIRE_CORPUS).is_some_and(|v| !v.is_empty() && v != "0")
}

/// What a test does without a part of the corpus: panic when the corpus
/// is required, else say on stderr that `test` skips it.
fn missing(test: &str, what: &Path) {
    assert!(
        !corpus_required(),
        "{test}: {} is missing, and {REQUIRE_CORPUS} is set (CI has the corpus)",
        what.display()
    );
    eprintln!("{test}: {} not found; skipped", what.display());
}

/// The corpus directory, `../shared/corpus` beside the workspace: `Some`
/// when it is there, `None` when it is not (the caller then skips), and a
/// panic naming `test` when it is not but [`REQUIRE_CORPUS`] is set.
pub fn corpus(test: &str) -> Option<PathBuf> {
    let d = workspace().join("../shared/corpus");
    if d.join("MANIFEST.tsv").is_file() {
        Some(d)
    } else {
        missing(test, &d);
        None
    }
}

/// A file of the corpus by its path below the corpus directory (as in
/// `MANIFEST.tsv`), with the same rule as [`corpus`].
pub fn corpus_file(test: &str, rel: &str) -> Option<PathBuf> {
    let d = corpus(test)?;
    let p = d.join(rel);
    if p.is_file() {
        Some(p)
    } else {
        missing(test, &p);
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn workspace_holds_the_top_level_manifest() {
        let ws = workspace();
        let toml = std::fs::read_to_string(ws.join("Cargo.toml")).unwrap();
        assert!(toml.contains("[workspace]"), "{}", ws.display());
    }

    #[test]
    fn a_missing_file_is_none_or_a_panic_by_the_variable() {
        let r = std::panic::catch_unwind(|| corpus_file("self-test", "no/such/file.gcode"));
        if corpus_required() {
            assert!(r.is_err(), "must panic when the corpus is required");
        } else {
            assert_eq!(r.ok().flatten(), None);
        }
    }
}
