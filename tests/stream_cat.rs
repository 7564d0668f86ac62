//! `gcz cat`: equals `gcz decode` byte for byte, seeks like the library,
//! reads standard input, and fails cleanly (exit 2, block named) on damage.

use std::io::Write;
use std::path::Path;
use std::process::Stdio;

mod common;
use common::{assert_ok, gcz, inputs, layer_change_offsets, run, testdata};

/// `gcz encode --zstd-level 3 --block-size BLOCK`.
fn encode(src: &Path, dst: &Path, block: &str) {
    common::encode(src, dst, &["--zstd-level", "3", "--block-size", block]);
}

#[test]
fn cat_equals_decode() {
    let dir = tempfile::tempdir().unwrap();
    for src in inputs(&[
        "generated/prusaslicer/benchy_0.2_rectilinear.gcode",
        "generated/slic3r/benchy_0.2_rectilinear.gcode",
    ]) {
        for block in ["2M", "4K"] {
            let z = dir.path().join("x.gcz");
            encode(&src, &z, block);
            let cat = run(&["cat", z.to_str().unwrap()]);
            assert_ok(&cat);
            let dec = run(&["decode", "-q", z.to_str().unwrap(), "-o", "-"]);
            assert!(dec.status.success());
            assert!(
                cat.stdout == dec.stdout,
                "{}: cat differs from decode",
                src.display()
            );
            assert!(cat.stdout == std::fs::read(&src).unwrap());
            // From standard input too.
            let mut child = gcz()
                .args(["cat", "-"])
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .spawn()
                .unwrap();
            let data = std::fs::read(&z).unwrap();
            let mut stdin = child.stdin.take().unwrap();
            let w = std::thread::spawn(move || stdin.write_all(&data));
            let o = child.wait_with_output().unwrap();
            w.join().unwrap().unwrap();
            assert!(o.status.success() && o.stdout == dec.stdout);
        }
    }
}

#[test]
fn cat_from_layer_line_offset() {
    let dir = tempfile::tempdir().unwrap();
    let src = testdata("prusa_box10_grid.gcode");
    let orig = std::fs::read(&src).unwrap();
    let z = dir.path().join("x.gcz");
    encode(&src, &z, "8K");
    let zs = z.to_str().unwrap();
    // PrusaSlicer marks layers with ";LAYER_CHANGE": the k-th marker starts
    // layer k (the start G-code's Z lift before the first one is layer 0).
    let markers = layer_change_offsets(&orig);
    assert!(markers.len() > 5);
    for (k, &at) in markers.iter().enumerate() {
        let layer = (k + 1).to_string();
        let o = run(&["cat", zs, "--from-layer", &layer]);
        assert_ok(&o);
        assert!(o.stdout == orig[at..], "layer {layer}");
    }
    let o = run(&["cat", zs, "--from-line", "10"]);
    let at = orig
        .iter()
        .enumerate()
        .filter(|(_, c)| **c == b'\n')
        .nth(9)
        .unwrap()
        .0
        + 1;
    assert!(o.stdout == orig[at..]);
    let o = run(&["cat", zs, "--from-offset", "12345"]);
    assert!(o.stdout == orig[12345..]);
    let past = (markers.len() + 1).to_string();
    let o = run(&["cat", zs, "--from-layer", &past]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot seek to layer"));
    let o = run(&["cat", zs, "--from-layer", "1", "--from-line", "3"]);
    assert!(!o.status.success());
    let o = run(&["cat", "-", "--from-layer", "1"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn cat_damaged_file_names_the_block() {
    let dir = tempfile::tempdir().unwrap();
    let src = testdata("prusa_torus_gyroid.gcode");
    let orig = std::fs::read(&src).unwrap();
    let z = dir.path().join("x.gcz");
    encode(&src, &z, "4K");
    let mut data = std::fs::read(&z).unwrap();
    let mid = data.len() / 2;
    data[mid] ^= 0x20;
    std::fs::write(&z, &data).unwrap();
    let o = run(&["cat", z.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("block ") && err.contains("(at byte "), "{err}");
    // What was written before the damage is an exact prefix of the original.
    assert!(o.stdout.len() < orig.len() && orig.starts_with(&o.stdout));
    let o = run(&["cat", dir.path().join("missing.gcz").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    std::fs::write(&z, b"G1 X1\n").unwrap();
    let o = run(&["cat", z.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}
