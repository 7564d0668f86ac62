//! The start sequences of printer definitions that CuraEngine and
//! PrusaSlicer ship (intro and purge lines, primes, a wipe, a Z-hop before
//! homing), each followed by the same two-layer model, in
//! `testdata/paths/` (each file names its definition and where it came
//! from). Each converts to paths (the expected files and purge count),
//! from-paths accepts them with several settings, and its G-code converts
//! back to the same files.

use gcz_paths::{gcode_to_paths, ConvertOptions, GcodeWriter, PathFile, PrintSettings};

/// to-paths of `testdata/paths/NAME.gcode`, then paths -> G-code -> paths
/// with several settings; returns the files and the purge moves dropped.
fn both_ways(name: &str) -> (String, String, u64) {
    let path = format!(
        "{}/../../testdata/paths/{name}.gcode",
        env!("CARGO_MANIFEST_DIR")
    );
    let src = std::fs::read(&path).unwrap();
    let (pf, r) = gcode_to_paths(&src, &ConvertOptions::default()).unwrap();
    let (p, c) = pf.write().unwrap();
    let read = PathFile::read(&p, &c).unwrap();
    let d = PrintSettings::default();
    for s in [
        d.clone(),
        PrintSettings {
            relative_e: true,
            z_hop: 0.4,
            ..d.clone()
        },
        PrintSettings {
            retract_length: 0.0,
            node_comments: false,
            ..d
        },
    ] {
        let g = GcodeWriter::new(s.clone()).unwrap().write(&read).unwrap();
        let (back, _) = gcode_to_paths(&g, &ConvertOptions::default()).unwrap();
        let (p2, c2) = back.write().unwrap();
        if s.node_comments {
            assert_eq!((&p2, &c2), (&p, &c), "{name} {s:?}");
        } else {
            // Without the node-number comments only the numbering may differ.
            assert_eq!(back.layers.len(), read.layers.len(), "{name}");
        }
    }
    (
        String::from_utf8(p).unwrap(),
        String::from_utf8(c).unwrap(),
        r.purge_moves,
    )
}

/// Cura's Prusa i3 MK3 definition: intro line after G28 W / G80 without a Z, dropped (issue 20).
#[test]
fn cura_prusa_i3_mk3() {
    let (p, c, purge) = both_ways("cura_prusa_i3_mk3");
    assert_eq!(p, "0 1 2 3 0 G 4 5\n\n");
    assert_eq!(c, "10,10 20,10 20,20 10,20 30,30 35,30 0.2\n0.4\n");
    assert_eq!(purge, 2);
}

/// PrusaSlicer's MK3S profile: the same intro line after G1 Z0.2, kept in layer 1.
#[test]
fn prusaslicer_mk3s() {
    let (p, c, purge) = both_ways("prusaslicer_mk3s");
    assert_eq!(p, "0 1 2 G 3 4 5 6 3 G 7 8\n3 4 5 6 3 G 7 8\n");
    assert_eq!(c, "0,-3 60,-3 100,-3 10,10 20,10 20,20 10,20 30,30 35,30 0.2\nx x x 10,10 20,10 20,20 10,20 30,30 35,30 0.4\n");
    assert_eq!(purge, 0);
}

/// PrusaSlicer's MK4 profile: the purge's first move descends from Z15 while extruding (dropped); the rest at Z0.2 is in layer 1; the wipe to Z0.05 is a travel.
#[test]
fn prusaslicer_mk4() {
    let (p, c, purge) = both_ways("prusaslicer_mk4");
    assert_eq!(p, "0 1 2 3 G 4 5 6 7 4 G 8 9\n4 5 6 7 4 G 8 9\n");
    assert_eq!(c, "15,-4 25,-4 35,-4 45,-4 10,10 20,10 20,20 10,20 30,30 35,30 0.2\nx x x x 10,10 20,10 20,20 10,20 30,30 35,30 0.4\n");
    assert_eq!(purge, 1);
}

/// PrusaSlicer 2.6's MINI profile: G28, G29, then the intro line at Z0.2, kept in layer 1.
#[test]
fn prusaslicer_mini() {
    let (p, c, purge) = both_ways("prusaslicer_mini");
    assert_eq!(p, "0 1 2 G 3 4 5 6 3 G 7 8\n3 4 5 6 3 G 7 8\n");
    assert_eq!(c, "170,-2 110,-2 40,-2 10,10 20,10 20,20 10,20 30,30 35,30 0.2\nx x x 10,10 20,10 20,20 10,20 30,30 35,30 0.4\n");
    assert_eq!(purge, 0);
}

/// Cura's Ender-3 definition: two purge lines at Z0.3, a layer above the 0.2 mm first layer.
#[test]
fn cura_creality_ender3() {
    let (p, c, purge) = both_ways("cura_creality_ender3");
    assert_eq!(p, "0 1 G 2 3\n0 1 2 3 0 G 4 5\n\n");
    assert_eq!(
        c,
        "0.1,20 0.1,200.0 0.4,200.0 0.4,20 0.3\n10,10 20,10 20,20 10,20 30,30 35,30 0.2\n0.4\n"
    );
    assert_eq!(purge, 0);
}

/// Cura's Creality base definition: purge at Z0.28; the end code's G91 retract, retract-and-raise and wipe are dropped or travels.
#[test]
fn cura_creality_base_wipe() {
    let (p, c, purge) = both_ways("cura_creality_base_wipe");
    assert_eq!(p, "0 1 G 2 3\n0 1 2 3 0 G 4 5\n\n");
    assert_eq!(c, "10.1,20 10.1,200.0 10.4,200.0 10.4,20 0.28\n10,10 20,10 20,20 10,20 30,30 35,30 0.2\n0.4\n");
    assert_eq!(purge, 0);
}

/// Ultimaker 2 USB start: an extrude-only prime at Z20 (dropped as extrude-only), then extrusion at Z0.3.
#[test]
fn ultimaker2_prime() {
    let (p, c, purge) = both_ways("ultimaker2_prime");
    assert_eq!(p, "0 1 2\n0 1 2 3 0 G 4 5\n\n");
    assert_eq!(
        c,
        "5,50 5,65 5,80 0.3\n10,10 20,10 20,20 10,20 30,30 35,30 0.2\n0.4\n"
    );
    assert_eq!(purge, 0);
}

/// Cura's Anycubic i3 Mega start: G28 X0 Y0, G28 Z0, Z15, a 3 mm prime in the air (extrude-only).
#[test]
fn cura_anycubic_i3_mega() {
    let (p, c, purge) = both_ways("cura_anycubic_i3_mega");
    assert_eq!(p, "0 1 2 3 0 G 4 5\n\n");
    assert_eq!(c, "10,10 20,10 20,20 10,20 30,30 35,30 0.2\n0.4\n");
    assert_eq!(purge, 0);
}

/// A Z-hop before homing (G91 G0 Z5, G90, G28), then the intro line at Z0.2.
#[test]
fn zhop_before_homing() {
    let (p, c, purge) = both_ways("zhop_before_homing");
    assert_eq!(p, "0 1 G 2 3 4 5 2 G 6 7\n2 3 4 5 2 G 6 7\n");
    assert_eq!(c, "0,-2 60,-2 10,10 20,10 20,20 10,20 30,30 35,30 0.2\nx x 10,10 20,10 20,20 10,20 30,30 35,30 0.4\n");
    assert_eq!(purge, 0);
}

/// An intro line that descends to Z0 while extruding and goes on at Z0: dropped, nothing at z <= 0.
#[test]
fn intro_descends_to_z0() {
    let (p, c, purge) = both_ways("intro_descends_to_z0");
    assert_eq!(p, "0 1 2 3 0 G 4 5\n\n");
    assert_eq!(c, "10,10 20,10 20,20 10,20 30,30 35,30 0.2\n0.4\n");
    assert_eq!(purge, 2);
}
