//! Helpers shared by the integration tests that run the `gcz` binary
//! (`mod common;` in each; every test file uses only some of them).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `gcz` binary under test.
pub const GCZ: &str = env!("CARGO_BIN_EXE_gcz");

/// A command running the `gcz` binary.
pub fn gcz() -> Command {
    Command::new(GCZ)
}

/// Runs `gcz` with `args` to completion.
pub fn run(args: &[&str]) -> Output {
    gcz().args(args).output().unwrap()
}

/// Panics with the command's standard error unless it succeeded.
#[track_caller]
pub fn assert_ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `gcz encode -q -f OPTIONS SRC -o DST`, which must succeed.
#[track_caller]
pub fn encode(src: &Path, dst: &Path, options: &[&str]) {
    let (src, dst) = (src.to_str().unwrap(), dst.to_str().unwrap());
    let mut args = vec!["encode", "-q", "-f"];
    args.extend_from_slice(options);
    args.extend_from_slice(&[src, "-o", dst]);
    assert_ok(&run(&args));
}

/// The file `name` in the workspace's `testdata/`.
pub fn testdata(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("testdata")
        .join(name)
}

/// Every `testdata/*.gcode` (sorted), then those of `corpus_files` (paths
/// below `../shared/corpus`) that exist, when the corpus is there.
pub fn inputs(corpus_files: &[&str]) -> Vec<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut v: Vec<PathBuf> = std::fs::read_dir(root.join("testdata"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "gcode"))
        .collect();
    v.sort();
    let corpus = root.join("../shared/corpus");
    if corpus.is_dir() {
        for f in corpus_files {
            let p = corpus.join(f);
            if p.is_file() {
                v.push(p);
            }
        }
    } else {
        eprintln!("corpus not found; testdata only");
    }
    v
}
