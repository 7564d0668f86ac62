//! `--from-layer` on real slicer output: starting at layer k sends exactly
//! the tail of the program from that layer's first line, for every layer.
//! Layers as FORMAT.md section 6 numbers them: 0 is the start G-code, the
//! k-th layer change starts layer k.

use gcz_send::{lines_from_reader, GcodeLine, Program, StartAt};
use std::path::{Path, PathBuf};

fn program(path: &Path, start: StartAt) -> Vec<GcodeLine> {
    let f = std::fs::File::open(path).unwrap();
    let mut p = Program::new(lines_from_reader(std::io::BufReader::new(f)), start);
    let mut v = Vec::new();
    while let Some(l) = p.next_line() {
        v.push(l.unwrap());
    }
    v
}

fn check_file(path: &Path, markers: &[&str]) -> u32 {
    let all = program(path, StartAt::Beginning);
    let text = std::fs::read_to_string(path).unwrap();
    let marker_count = text
        .lines()
        .filter(|l| markers.iter().any(|m| l.starts_with(m)))
        .count() as u32;
    let layers = all.last().map_or(0, |l| l.layer);
    if marker_count > 0 {
        assert_eq!(layers, marker_count, "{}", path.display());
    }
    assert!(layers >= 1);
    assert_eq!(all[0].layer, 0, "the start G-code is layer 0");
    // Layer numbers never decrease along the file.
    assert!(all.windows(2).all(|w| w[0].layer <= w[1].layer));
    let step = (layers / 10).max(1);
    let mut k = 0;
    while k <= layers {
        let tail = program(path, StartAt::Layer(k));
        assert!(!tail.is_empty(), "layer {k} of {}", path.display());
        let start = all.len() - tail.len();
        let tail_texts: Vec<&[u8]> = tail.iter().map(|l| &l.text[..]).collect();
        let all_texts: Vec<&[u8]> = all[start..].iter().map(|l| &l.text[..]).collect();
        assert_eq!(tail_texts, all_texts, "layer {k} of {}", path.display());
        assert_eq!(tail[0].file_line, all[start].file_line);
        // The tail starts at the layer's first line.
        let first_k = all.iter().position(|l| l.layer >= k).unwrap();
        assert_eq!(start, first_k, "layer {k} of {}", path.display());
        k += step;
    }
    assert!(program(path, StartAt::Layer(layers + 1)).is_empty());
    layers
}

fn testdata() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata")
}

#[test]
fn prusaslicer_markers() {
    let n = check_file(
        &testdata().join("prusa_box10_grid.gcode"),
        &[";LAYER_CHANGE"],
    );
    assert!(n > 5);
    check_file(
        &testdata().join("prusa_hexnut_relE.gcode"),
        &[";LAYER_CHANGE"],
    );
}

#[test]
fn vase_and_slic3r() {
    check_file(
        &testdata().join("prusa_cylinder_vase.gcode"),
        &[";LAYER_CHANGE"],
    );
    check_file(&testdata().join("slic3r_pyramid.gcode"), &[";LAYER_CHANGE"]);
}

#[test]
fn move_rule_without_markers() {
    // The same file with its markers removed: layers from the Z rule.
    let src = std::fs::read_to_string(testdata().join("prusa_box10_grid.gcode")).unwrap();
    let with = src
        .lines()
        .filter(|l| l.starts_with(";LAYER_CHANGE"))
        .count() as u32;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nomarkers.gcode");
    let stripped: String = src
        .lines()
        .filter(|l| !l.starts_with(";LAYER_CHANGE"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&p, stripped).unwrap();
    let n = check_file(&p, &[]);
    assert_eq!(n, with, "the Z rule finds the slicer's layers");
}

#[test]
fn corpus_cura_markers() {
    let Some(f) = gcz_testkit::corpus_file(
        "corpus_cura_markers",
        "generated/curaengine/benchy_0.3_cubic20_relE.gcode",
    ) else {
        return;
    };
    let n = check_file(&f, &[";LAYER:"]);
    assert!(n > 100);
}
