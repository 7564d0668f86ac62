//! Property tests of the G-code converter on random G-code: it never
//! panics, and whatever it converts goes through the writer and back to the
//! same files.

use gcz_paths::{
    gcode_to_paths, gcode_to_paths_streaming, ConvertOptions, GcodeWriter, PathFile, PrintSettings,
};
use proptest::prelude::*;

fn num() -> impl Strategy<Value = String> {
    prop_oneof![
        (0u8..6).prop_map(|v| v.to_string()),
        (0u8..6, 0u8..3).prop_map(|(a, b)| format!("{a}.{b}0")),
        (-3i8..3, 0u8..100).prop_map(|(a, b)| format!("{a}.{b:02}")),
        Just(".5".to_string()),
    ]
}

fn line() -> impl Strategy<Value = String> {
    let e = (1u32..400).prop_map(|v| format!("{:.3}", f64::from(v) / 100.0));
    prop_oneof![
        6 => (num(), num(), e.clone()).prop_map(|(x, y, e)| format!("G1 X{x} Y{y} E{e}")),
        2 => (num(), e.clone()).prop_map(|(y, e)| format!("G1 Y{y} E{e}")),
        3 => (num(), num()).prop_map(|(x, y)| format!("G0 X{x} Y{y}")),
        2 => (0u8..4).prop_map(|z| format!("G1 Z{}.{}", z / 2, (z % 2) * 5)),
        1 => e.clone().prop_map(|e| format!("G1 E{e} F2100")),
        1 => (num(), num(), num(), e.clone()).prop_map(|(x, y, i, e)| format!("G2 X{x} Y{y} I{i} J0.5 E{e}")),
        1 => (num(), num(), e.clone()).prop_map(|(x, y, e)| format!("G3 X{x} Y{y} R1.5 E{e}")),
        1 => (num(), num(), e).prop_map(|(x, y, e)| format!("G1 X{x} Y{y} Z1.2 E{e}")),
        1 => prop::sample::select(vec!["G91", "G90", "M83", "M82", "G92 E0", "G28", "G21", "M104 S200", "T1", "G1 F1200"])
            .prop_map(String::from),
        1 => prop::collection::vec(0u8..6, 0..6).prop_map(|v| {
            let t: Vec<String> = v.iter().map(|n| n.to_string()).collect();
            format!(";GCZ_NODES:{}", t.join(" "))
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn converter_never_panics_and_round_trips(
        lines in prop::collection::vec(line(), 0..40),
        flatten in any::<bool>(),
        arcs in any::<bool>(),
    ) {
        let src = format!("G1 Z0.2\n{}\n", lines.join("\n"));
        let opts = ConvertOptions { flatten, linearize_arcs: arcs, ..ConvertOptions::default() };
        let (mut sp, mut sc) = (Vec::new(), Vec::new());
        let streamed = gcode_to_paths_streaming(src.as_bytes(), &opts, &mut sp, &mut sc);
        let (pf, report) = match gcode_to_paths(src.as_bytes(), &opts) {
            Ok(r) => r,
            Err(e) => {
                prop_assert_eq!(streamed, Err(e));
                return Ok(());
            }
        };
        let (p, c) = pf.write().expect("converted models are writable");
        // Streaming gives the same files and report.
        prop_assert_eq!(streamed, Ok(report));
        prop_assert_eq!(&sp, &p);
        prop_assert_eq!(&sc, &c);
        prop_assert_eq!(&PathFile::read(&p, &c).unwrap(), &pf);
        // What to-paths writes, from-paths accepts (issue 20: no layer at
        // z <= 0 from a purge line before Z is set).
        let g = GcodeWriter::new(PrintSettings::default())
            .unwrap()
            .write(&PathFile::read(&p, &c).unwrap())
            .unwrap_or_else(|e| panic!("from-paths refuses what to-paths wrote: {e}\n{src}"));
        let (back, _) = gcode_to_paths(&g, &ConvertOptions::default()).unwrap();
        let (p2, c2) = back.write().unwrap();
        prop_assert_eq!(String::from_utf8(p2).unwrap(), String::from_utf8(p).unwrap(), "\n{}", src);
        prop_assert_eq!(String::from_utf8(c2).unwrap(), String::from_utf8(c).unwrap(), "\n{}", src);
    }

    #[test]
    fn arbitrary_bytes_never_panic(b in prop::collection::vec(any::<u8>(), 0..300)) {
        let opts = ConvertOptions { flatten: true, linearize_arcs: true, ..ConvertOptions::default() };
        let _ = gcode_to_paths(&b, &opts);
        let _ = gcode_to_paths(&b, &ConvertOptions::default());
    }
}
