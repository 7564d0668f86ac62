//! Helpers shared by the workspace's integration tests: running the `gcz`
//! binary, test inputs, decoding with gcz-core alone (`mod common;` in
//! each; every test file uses only some of them).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gcz_stream::gcz_core::{self, compact::Model, FileReader, GczFile, Limits};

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
    for f in corpus_files {
        if let Some(p) = gcz_testkit::corpus_file("testdata and corpus inputs", f) {
            v.push(p);
        }
    }
    v
}

/// Byte offsets of the lines of `text` that start with `;LAYER_CHANGE`
/// (PrusaSlicer's layer marker).
pub fn layer_change_offsets(text: &[u8]) -> Vec<usize> {
    text.split_inclusive(|c| *c == b'\n')
        .scan(0usize, |at, l| {
            let s = *at;
            *at += l.len();
            Some((s, l))
        })
        .filter(|(_, l)| l.starts_with(b";LAYER_CHANGE"))
        .map(|(s, _)| s)
        .collect()
}

/// Decodes an embedded-profile `.gcz` with gcz-core only (the board's
/// path: `Limits::EMBEDDED`, one `Model`), through an output buffer of `buf`
/// bytes.
pub fn core_decode(gcz: &[u8], buf: usize) -> Result<Vec<u8>, gcz_core::Error> {
    let f = GczFile::open(gcz, Limits::EMBEDDED)?;
    let mut m = Model::new();
    let mut r = FileReader::new(f, &mut m, 0);
    let mut out = Vec::new();
    let mut b = vec![0u8; buf];
    loop {
        let n = r.read(&mut b)?;
        if n == 0 {
            return Ok(out);
        }
        out.extend_from_slice(&b[..n]);
    }
}

/// A binary STL of `tris` (80-byte header, count, per triangle a zero
/// normal, three vertices and a zero attribute word), as slicers read it.
pub fn binary_stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for x in v {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}
