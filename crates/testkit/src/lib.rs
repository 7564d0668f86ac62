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

/// The Python that runs the spec decoders (`crates/core/tests/spec_decoder*.py`):
/// `$GCZ_PYTHON` if set, else `python3`, if it runs `-c check` (e.g.
/// `import zstandard`). `None` (after a note on stderr) on a developer
/// machine without it; a panic when `GCZ_PYTHON` is set or the corpus is
/// required (CI), so that CI cannot pass by skipping.
pub fn spec_python(test: &str, check: &str) -> Option<String> {
    let set = std::env::var("GCZ_PYTHON").ok();
    let strict = set.is_some() || corpus_required();
    let py = set.unwrap_or_else(|| "python3".into());
    let ok = std::process::Command::new(&py)
        .args(["-c", check])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return Some(py);
    }
    assert!(
        !strict,
        "{test}: {py} cannot run `{check}` (GCZ_PYTHON or {REQUIRE_CORPUS} is set)"
    );
    eprintln!("{test}: {py} cannot run `{check}`; skipped");
    None
}

/// The xorshift64 generator of the tests' pseudo-random inputs.
#[derive(Debug, Clone)]
pub struct XorShift64(pub u64);

impl XorShift64 {
    /// The seed every spec test starts from.
    pub fn new() -> Self {
        XorShift64(0x2545F4914F6CDD1D)
    }

    /// The next value (shifts 13, 7, 17).
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
}

impl Default for XorShift64 {
    fn default() -> Self {
        Self::new()
    }
}

/// `gcode` followed by 20,000 pseudo-random bytes from `rng` and lines of
/// numbers a tokenizer must keep as text (`X1.`, `+1`, `01`, `-0`,
/// `i64::MIN`, CRLF, `G91`/`M83`, a lone `;` without a line end): the mixed
/// input the spec tests decode.
pub fn mixed_input(gcode: &[u8], rng: &mut XorShift64) -> Vec<u8> {
    let mut mix = gcode.to_vec();
    for _ in 0..20_000 {
        mix.push(rng.next_u64() as u8);
    }
    mix.extend_from_slice(
        b"G1 X-0 Y+1 E01 X1. x2\r\nG91\nG1 X1 Y-.5\nM83\nG1 E-.8 ;c\n ;d\n\nX-9223372036854775808\n;",
    );
    mix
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
