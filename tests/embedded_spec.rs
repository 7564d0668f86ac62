//! FORMAT.md 7.3 is exact enough for a second decoder: a Python decoder
//! written from the text (`crates/core/tests/spec_decoder.py`: range coder,
//! model 3; the container reader it shares with
//! `spec_decoder_default.py`) decodes what `EncodeOptions::embedded()` writes,
//! byte for byte, for testdata, handmade files, a mix of G-code, random
//! bytes and odd numbers at 1 KiB blocks, and the start of a corpus file.
//! Runs under `$GCZ_PYTHON` if set, else `python3`; skipped when that is
//! missing, except when `GCZ_PYTHON` is set or `GCZ_REQUIRE_CORPUS=1`
//! (CI), which also makes a missing corpus file an error.

use std::path::{Path, PathBuf};
use std::process::Command;

fn check(py: &str, name: &str, data: &[u8], block: usize, dir: &Path) {
    let opts = gcz_codec::EncodeOptions {
        block_size: block,
        ..gcz_codec::EncodeOptions::embedded()
    };
    let gcz = gcz_codec::encode(data, &opts).unwrap();
    let (g, o) = (dir.join("f.gcz"), dir.join("f.orig"));
    std::fs::write(&g, &gcz).unwrap();
    std::fs::write(&o, data).unwrap();
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/core/tests/spec_decoder.py");
    let out = Command::new(py)
        .arg(script)
        .arg(&g)
        .arg(&o)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn python_decoder_from_the_spec_agrees() {
    let Some(py) = gcz_testkit::spec_python("embedded_spec", "pass") else {
        return;
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<PathBuf> = Vec::new();
    for d in ["testdata", "testdata/handmade"] {
        for e in std::fs::read_dir(root.join(d)).unwrap().flatten() {
            if e.path().is_file() && e.path().extension().is_some_and(|x| x != "py" && x != "md") {
                files.push(e.path());
            }
        }
    }
    files.sort();
    for f in &files {
        check(
            &py,
            &f.display().to_string(),
            &std::fs::read(f).unwrap(),
            6 << 10,
            dir.path(),
        );
    }
    // G-code, pseudo-random bytes and numbers the tokenizer must keep as text.
    let hexnut = std::fs::read(root.join("testdata/prusa_hexnut_relE.gcode")).unwrap();
    let mut rng = gcz_testkit::XorShift64::new();
    let mix = gcz_testkit::mixed_input(&hexnut, &mut rng);
    check(&py, "mix", &mix, 1 << 10, dir.path());
    if let Some(corpus) = gcz_testkit::corpus_file(
        "python_decoder_from_the_spec_agrees",
        "generated/curaengine/benchy_0.3_cubic20_relE.gcode",
    ) {
        let d = std::fs::read(corpus).unwrap();
        check(
            &py,
            "cura prefix",
            &d[..d.len().min(400_000)],
            6 << 10,
            dir.path(),
        );
    }
}
