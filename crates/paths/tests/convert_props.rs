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

/// A start sequence: (Z-hop before homing, homing, levelling, relative E,
/// how Z is set, purge lines (x, y, Some(z) = with a Z word), a descending
/// MK4-style purge first, G92 E0 after the purge).
type Start = (
    bool,
    u8,
    u8,
    bool,
    u8,
    Vec<(u8, u8, Option<u8>)>,
    bool,
    bool,
);

fn start() -> impl Strategy<Value = Start> {
    (
        any::<bool>(),
        0u8..5,
        0u8..3,
        any::<bool>(),
        0u8..5,
        prop::collection::vec((0u8..60, 0u8..4, prop::option::of(1u8..4)), 0..4),
        any::<bool>(),
        any::<bool>(),
    )
}

/// A layer: its points on a small grid, and where a retraction + travel
/// breaks the path.
type GenLayer = (Vec<(u8, u8)>, Vec<bool>);

fn layer() -> impl Strategy<Value = GenLayer> {
    (
        // A printed layer extrudes somewhere: at least two consecutive
        // points differ (a layer of one repeated point is only zero-length
        // moves, which to-paths rightly refuses as nothing to convert).
        prop::collection::vec((0u8..8, 0u8..8), 2..10).prop_filter("a layer with a move", |v| {
            v.windows(2).any(|w| w[0] != w[1])
        }),
        prop::collection::vec(any::<bool>(), 10),
    )
}

/// The G-code of a start sequence and layers, with E absolute (M82) or
/// relative (M83) as the start chose.
fn render(s: &Start, layers: &[GenLayer]) -> String {
    let (hop, home, level, rel, zset, purge, descend, reset) = s;
    let mut g = String::new();
    let mut e = 0.0f64;
    let ext = |g: &mut String, e: &mut f64, head: String, d: f64| {
        *e += d;
        let v = if *rel { d } else { *e };
        g.push_str(&format!("{head} E{v:.5}\n"));
    };
    if *hop {
        g.push_str("G91\nG1 Z5 F600\nG90\n");
    }
    g.push_str(["", "G28\n", "G28 W\n", "G28 X Y\n", "G28 Z\n"][*home as usize]);
    g.push_str(["", "G29\n", "G80\n"][*level as usize]);
    g.push_str(
        [
            "",
            "G1 Z0.2 F720\n",
            "G1 Z5\n",
            "G92 Z0.3\n",
            "G91\nG1 Z0.3\nG90\n",
        ][*zset as usize],
    );
    // After any G90 (which, Marlin 2 style, also makes E absolute).
    g.push_str(if *rel { "M83\n" } else { "M82\n" });
    g.push_str("G92 E0\n");
    if *descend {
        g.push_str("G0 X0 Y-4 Z15\n");
        ext(&mut g, &mut e, "G0 X15 Z0.2 F500".into(), 7.0);
    }
    for (x, y, z) in purge {
        match z {
            // Cura style: move to the height, then extrude with the same Z word.
            Some(z) => {
                g.push_str(&format!("G1 X{x} Y-{y} Z0.{z} F5000\n"));
                ext(&mut g, &mut e, format!("G1 X{} Y-{y} Z0.{z}", x + 40), 5.0);
            }
            None => ext(&mut g, &mut e, format!("G1 X{x} Y-{y}"), 4.0),
        }
    }
    if *reset {
        g.push_str("G92 E0\n");
        e = 0.0;
    }
    for (k, (pts, breaks)) in layers.iter().enumerate() {
        g.push_str(&format!(
            ";LAYER:{k}\nG1 Z{:.2} F720\n",
            0.2 * (k + 1) as f64
        ));
        g.push_str(&format!("G0 X{} Y{}\n", 10 + pts[0].0, 10 + pts[0].1));
        for (i, (x, y)) in pts.iter().enumerate().skip(1) {
            if breaks[i] {
                ext(&mut g, &mut e, "G1".into(), -0.8);
                g.push_str(&format!("G0 X{} Y{}\n", 20 + y, 20 + x));
                ext(&mut g, &mut e, "G1".into(), 0.8);
            }
            ext(&mut g, &mut e, format!("G1 X{} Y{}", 10 + x, 10 + y), 0.1);
        }
    }
    g.push_str("M104 S0\nG91\nG1 Z10\nG90\nM84\n");
    g
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Issue 20 on generated files: whatever the start sequence (with or
    /// without G28 / G29 / G80, Z set or not, absolute or relative, purge
    /// lines with and without Z, an MK4-style descending purge, relative
    /// or absolute E, G92 E0), to-paths converts the file, every layer is
    /// above 0, from-paths accepts the result, and its G-code converts back
    /// to the same files.
    #[test]
    fn start_sequences_then_layers_convert_both_ways(
        s in start(),
        layers in prop::collection::vec(layer(), 1..4),
    ) {
        let src = render(&s, &layers);
        let (pf, report) = gcode_to_paths(src.as_bytes(), &ConvertOptions::default())
            .unwrap_or_else(|e| panic!("refused: {e}\n{src}"));
        let (p, c) = pf.write().unwrap();
        let read = PathFile::read(&p, &c).unwrap();
        prop_assert!(read.layers.iter().all(|l| l.z.value() > 0.0), "\n{}", src);
        // A purge before Z is set is dropped and counted, never a layer.
        if s.1 == 0 && s.4 == 0 && !s.0 && !s.6 {
            // The purge extrusions before any Z word (a purge with a Z
            // word sets the height: what follows is kept) that go somewhere
            // (one back to where the nozzle is is a zero-length move,
            // counted as such); the nozzle starts at X0 Y0.
            let mut at = (0i32, 0i32);
            let mut moving = 0u64;
            for &(x, y, z) in &s.5 {
                if z.is_some() {
                    break;
                }
                let p = (i32::from(x), -i32::from(y));
                moving += u64::from(p != at);
                at = p;
            }
            prop_assert!(report.purge_moves >= moving, "\n{}", src);
        }
        for settings in [
            PrintSettings::default(),
            PrintSettings { relative_e: true, z_hop: 0.4, ..PrintSettings::default() },
        ] {
            let g = GcodeWriter::new(settings)
                .unwrap()
                .write(&read)
                .unwrap_or_else(|e| panic!("from-paths refuses: {e}\n{src}"));
            let (back, _) = gcode_to_paths(&g, &ConvertOptions::default()).unwrap();
            let (p2, c2) = back.write().unwrap();
            prop_assert_eq!(String::from_utf8(p2).unwrap(), String::from_utf8(p.clone()).unwrap(), "\n{}", src);
            prop_assert_eq!(String::from_utf8(c2).unwrap(), String::from_utf8(c.clone()).unwrap(), "\n{}", src);
        }
    }
}
