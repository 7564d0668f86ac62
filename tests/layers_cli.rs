//! One layer numbering end to end: `gcz cat --from-layer N` on a `.gcz` and
//! on the plain G-code it came from, and `gcz send --from-layer N` (into the
//! emulated Marlin) on both, start at the same line; `gcz info` counts the
//! same layers.
//!
//! Expectations checked by hand on the samples in testdata/:
//! * `prusa_box10_grid.gcode` (PrusaSlicer 2.5, marker mode): `grep -n
//!   '^;LAYER_CHANGE'` lists 49 markers, the first on line 24 (after the
//!   start G-code's `G1 Z5 F5000 ; lift nozzle` on line 16), the second on
//!   line 115, the last on line 4040. So layer 1 starts at line 24, layer 2
//!   at line 115, layer 49 at line 4040, and there is no layer 50.
//! * `slic3r_pyramid.gcode` (Slic3r 1.3, no markers: Z mode): `grep -n Z`
//!   shows the lift `G1 Z5 F5000` on line 12, then `G1 Z0.350 F7800.000` on
//!   line 21 followed (lines 22-25: retract, travel, unretract) by the first
//!   extrusion; the next heights are `G1 Z0.650` on line 103 ... `G1 Z9.950`
//!   on line 889, 33 rising Z moves in all. So layer 1 starts at line 21,
//!   layer 2 at line 103, layer 33 at line 889.
//! * The legacy fixture `crates/stream/tests/layers_data/prusa_box10_grid.legacy4k.gcz`
//!   (written by gcz before its header named the rule) keeps its old
//!   numbering, in which the lift on line 16 was layer 1: its layer 2 starts
//!   at line 24, for `cat` and `send` alike.

use gcz_send::clean_line;
use gcz_send::emulator::{EmuConfig, Emulator};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

mod common;
use common::{assert_ok, layer_change_offsets, run, testdata};

/// Byte offset of 1-based line `n`.
fn line_offset(orig: &[u8], n: usize) -> usize {
    orig.split_inclusive(|c| *c == b'\n')
        .take(n - 1)
        .map(|l| l.len())
        .sum()
}

fn encode(src: &Path, dst: &Path, block: &str) {
    common::encode(src, dst, &["--block-size", block]);
}

fn cat_from(file: &Path, layer: u64) -> Output {
    run(&[
        "cat",
        file.to_str().unwrap(),
        "--from-layer",
        &layer.to_string(),
    ])
}

/// What `gcz send --from-layer` made the emulated printer execute.
fn send_from(file: &Path, layer: u64) -> Vec<String> {
    let (emu, _keep) = Emulator::spawn(EmuConfig::default()).unwrap();
    let t = Instant::now();
    let out = common::gcz()
        .args(["send", file.to_str().unwrap(), "--from-layer"])
        .arg(layer.to_string())
        .args(["--port", emu.port_name(), "--timeout", "0.3"])
        .args(["--startup-wait", "0.5", "--quiet"])
        .output()
        .unwrap();
    assert!(t.elapsed() < Duration::from_secs(60));
    assert_ok(&out);
    emu.finish().program().into_iter().map(|x| x.1).collect()
}

fn cleaned(text: &[u8]) -> Vec<String> {
    text.split(|c| *c == b'\n')
        .filter_map(clean_line)
        .map(|v| String::from_utf8(v).unwrap())
        .collect()
}

/// `cat` of the .gcz (two block sizes) and of the G-code agree, and start at
/// the hand-checked lines; past the last layer both refuse.
fn check_cat(name: &str, hand: &[(u64, usize)], last: u64) -> (PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let src = testdata(name);
    let orig = std::fs::read(&src).unwrap();
    let big = dir.path().join("big.gcz");
    let small = dir.path().join("small.gcz");
    encode(&src, &big, "2M");
    encode(&src, &small, "4K");
    for &(layer, line) in hand {
        let at = line_offset(&orig, line);
        for f in [&src, &big, &small] {
            let o = cat_from(f, layer);
            assert_ok(&o);
            assert!(
                o.stdout == orig[at..],
                "{name} {}: layer {layer} should start at line {line}",
                f.display()
            );
        }
    }
    // Every layer: the three agree.
    for layer in 0..=last {
        let want = cat_from(&src, layer).stdout;
        assert!(!want.is_empty() || layer == 0);
        assert!(
            cat_from(&small, layer).stdout == want,
            "{name}: layer {layer}"
        );
        if layer % 7 == 0 {
            assert!(
                cat_from(&big, layer).stdout == want,
                "{name}: layer {layer}"
            );
        }
    }
    for f in [&src, &big] {
        let o = cat_from(f, last + 1);
        assert_eq!(o.status.code(), Some(2), "{}", f.display());
    }
    (small, dir)
}

#[test]
fn prusaslicer_layer_1_is_the_first_marker() {
    let name = "prusa_box10_grid.gcode";
    let (small, _dir) = check_cat(name, &[(1, 24), (2, 115), (49, 4040)], 49);
    let orig = std::fs::read(testdata(name)).unwrap();
    for layer in [1, 49] {
        let want = cleaned(&orig[line_offset(&orig, [24, 4040][(layer > 1) as usize])..]);
        assert_eq!(
            send_from(&testdata(name), layer),
            want,
            "plain, layer {layer}"
        );
        assert_eq!(send_from(&small, layer), want, ".gcz, layer {layer}");
    }
    let o = run(&["info", "--no-blocks", small.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("layers:     49 after the start G-code (layer rule: slicer layer markers)"),
        "{text}"
    );
}

#[test]
fn slic3r_layer_1_is_the_z_move_before_the_first_extrusion() {
    let name = "slic3r_pyramid.gcode";
    let (small, _dir) = check_cat(name, &[(1, 21), (2, 103), (33, 889)], 33);
    let orig = std::fs::read(testdata(name)).unwrap();
    let want = cleaned(&orig[line_offset(&orig, 103)..]);
    assert_eq!(send_from(&testdata(name), 2), want);
    assert_eq!(send_from(&small, 2), want);
    let o = run(&["info", "--no-blocks", small.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(
            "layers:     33 after the start G-code (layer rule: moves to a new highest Z)"
        ),
        "{text}"
    );
}

#[test]
fn legacy_gcz_keeps_its_numbering_in_cat_and_send() {
    let legacy = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("crates/stream/tests/layers_data/prusa_box10_grid.legacy4k.gcz");
    let orig = std::fs::read(testdata("prusa_box10_grid.gcode")).unwrap();
    let at = line_offset(&orig, 24);
    let o = cat_from(&legacy, 2);
    assert!(o.status.success());
    assert!(o.stdout == orig[at..]);
    assert_eq!(send_from(&legacy, 2), cleaned(&orig[at..]));
    let o = run(&["info", "--no-blocks", legacy.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout)
        .contains("layers:     50 after the start G-code (layer rule: legacy"));
}

/// `gcz from-paths` tags each layer twice (`;LAYER_CHANGE`, `;Z:`,
/// `;HEIGHT:`, then `;LAYER:n`): one layer change, not two. The PrusaSlicer
/// sample through to-paths and back has 49 `;LAYER_CHANGE` lines (as
/// `grep -c` says of the original), so 49 layers, each starting at its
/// `;LAYER_CHANGE`.
#[test]
fn from_paths_output_counts_each_layer_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p");
    let back = dir.path().join("back.gcode");
    let src = testdata("prusa_box10_grid.gcode");
    let o = run(&[
        "to-paths",
        "-q",
        "-o",
        p.to_str().unwrap(),
        src.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let o = run(&[
        "from-paths",
        "-q",
        p.to_str().unwrap(),
        "-o",
        back.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let text = std::fs::read(&back).unwrap();
    let changes = layer_change_offsets(&text);
    assert_eq!(changes.len(), 49);
    let z = dir.path().join("back.gcz");
    encode(&back, &z, "4K");
    for layer in [1u64, 2, 25, 49] {
        let want = &text[changes[layer as usize - 1]..];
        assert!(cat_from(&z, layer).stdout == want, "layer {layer}");
        assert!(cat_from(&back, layer).stdout == want, "layer {layer}");
    }
    let o = run(&["info", "--no-blocks", z.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("layers:     49 after"));
}
