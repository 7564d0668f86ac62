//! The slicer post-processing recipe (scripts/slicer-postprocess.sh), run the
//! way PrusaSlicer/OrcaSlicer run a post-processing script: with the
//! temporary G-code path as the argument and the final name in
//! SLIC3R_PP_OUTPUT_NAME.

use std::path::Path;
use std::process::Command;

mod common;
use common::{assert_ok, GCZ};

#[test]
fn prusaslicer_style_post_processing_writes_a_gcz_beside_the_output() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let script = root.join("scripts/slicer-postprocess.sh");
    let dir = tempfile::tempdir().unwrap();
    // The slicer writes the G-code to a temporary name first ...
    let tmp_gcode = dir.path().join("part.gcode.pp");
    let original = std::fs::read(root.join("testdata/prusa_torus_gyroid.gcode")).unwrap();
    std::fs::write(&tmp_gcode, &original).unwrap();
    // ... and tells the script the name it will have.
    let final_name = dir.path().join("torus_0.15mm_PLA.gcode");
    let status = Command::new("sh")
        .arg(&script)
        .arg(&tmp_gcode)
        .env("SLIC3R_PP_OUTPUT_NAME", &final_name)
        .env("GCZ", GCZ)
        .status()
        .unwrap();
    assert!(status.success());
    // The G-code is untouched, and the .gcz decodes to it byte for byte.
    assert_eq!(std::fs::read(&tmp_gcode).unwrap(), original);
    let gcz = dir.path().join("torus_0.15mm_PLA.gcode.gcz");
    let out = Command::new(GCZ)
        .args(["decode", "-o", "-"])
        .arg(&gcz)
        .output()
        .unwrap();
    assert_ok(&out);
    assert_eq!(out.stdout, original);
}

#[test]
fn post_processing_without_the_slicer_variable_writes_beside_the_input() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let gcode = dir.path().join("a.gcode");
    std::fs::copy(root.join("testdata/prusa_hexnut_relE.gcode"), &gcode).unwrap();
    let status = Command::new("sh")
        .arg(root.join("scripts/slicer-postprocess.sh"))
        .arg(&gcode)
        .env_remove("SLIC3R_PP_OUTPUT_NAME")
        .env("GCZ", GCZ)
        .status()
        .unwrap();
    assert!(status.success());
    assert!(dir.path().join("a.gcode.gcz").exists());
}
