//! Round trips through G-code: paths/corners -> G-code -> paths/corners
//! gives the same bytes; G-code -> paths/corners -> G-code keeps the
//! printed geometry (checked with an independent reading of the G-code).

use gcz_gcode::{lines, MachineState, Parser};
use gcz_paths::{gcode_to_paths, ConvertOptions, GcodeWriter, PathFile, PrintSettings};
use proptest::prelude::*;
use std::path::PathBuf;

fn testdata(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../testdata")
        .join(rel)
}

/// paths/corners -> G-code (with `s`) -> paths/corners.
fn through_gcode(p: &[u8], c: &[u8], s: PrintSettings) -> (Vec<u8>, Vec<u8>) {
    let pf = PathFile::read(p, c).unwrap();
    let g = GcodeWriter::new(s).unwrap().write(&pf).unwrap();
    let (back, _) = gcode_to_paths(&g, &ConvertOptions::default()).unwrap();
    back.write().unwrap()
}

fn settings_variants() -> Vec<PrintSettings> {
    let d = PrintSettings::default();
    vec![
        d.clone(),
        PrintSettings {
            relative_e: true,
            z_hop: 0.4,
            ..d.clone()
        },
        PrintSettings {
            retract_length: 0.0,
            ..d.clone()
        },
        PrintSettings {
            retract_min_travel: 0.0,
            z_hop: 1.0,
            ..d
        },
    ]
}

#[test]
fn thesis_examples_through_gcode() {
    for dir in ["two_layers", "five_layers_2_5d"] {
        let p = std::fs::read(testdata(&format!("thesis/{dir}/paths.txt"))).unwrap();
        let c = std::fs::read(testdata(&format!("thesis/{dir}/corners.txt"))).unwrap();
        for s in settings_variants() {
            assert_eq!(
                through_gcode(&p, &c, s.clone()),
                (p.clone(), c.clone()),
                "{dir} {s:?}"
            );
        }
    }
}

#[test]
fn without_node_comments_the_numbering_is_canonical() {
    let p = b"1 2 0 2 1 G 3 2 3\n3 2 3\n";
    let c = b"1.25,2.75 2.25,3.50 1.75,2.00 3.00,1.50 5.00\nx x 1.85,2.20 2.95,1.60 5.10\n";
    let s = PrintSettings {
        node_comments: false,
        ..PrintSettings::default()
    };
    let (p2, c2) = through_gcode(p, c, s);
    // First appearance order: (2.25,3.50) (1.75,2.00) (1.25,2.75) (3.00,1.50);
    // layer 2's two points are new and take 0 and 1.
    assert_eq!(String::from_utf8(p2).unwrap(), "0 1 2 1 0 G 3 1 3\n0 1 0\n");
    assert_eq!(
        String::from_utf8(c2).unwrap(),
        "2.25,3.50 1.75,2.00 1.25,2.75 3.00,1.50 5.00\n2.95,1.60 1.85,2.20 5.10\n"
    );
}

/// The printed geometry of G-code, read independently of the converter:
/// per layer (a new Z of an extruding X/Y move), its z and the extruded
/// edges, with a `None` where a travel (any non-extruding move) came
/// between two edges.
/// A layer's z and its edges (`None` = a travel between two edges).
type Printed = Vec<(f64, Vec<Option<([f64; 2], [f64; 2])>>)>;

fn printed(g: &[u8]) -> Printed {
    let mut parser = Parser::new();
    let mut st = MachineState::new();
    let mut out: Printed = Vec::new();
    let mut travel = false;
    for l in lines(g) {
        let t = parser.parse(l.text);
        let Some(m) = st.apply(l.text, t) else {
            continue;
        };
        if m.retract {
            // A wipe (retracting while moving) is a travel too.
            if m.from[..3] != m.to[..3] {
                travel = true;
            }
            continue;
        }
        if !m.extrudes {
            travel = true;
            continue;
        }
        if !m.moves_xy() {
            continue;
        }
        let z = m.to[2];
        if out.last().is_none_or(|(lz, _)| *lz != z) {
            out.push((z, Vec::new()));
            travel = false;
        }
        let edges = &mut out.last_mut().unwrap().1;
        if std::mem::take(&mut travel) {
            edges.push(None);
        }
        edges.push(Some(([m.from[0], m.from[1]], [m.to[0], m.to[1]])));
    }
    out
}

fn gcode_roundtrip(src: &[u8]) {
    let (pf, _) = gcode_to_paths(src, &ConvertOptions::default()).unwrap();
    let g = GcodeWriter::new(PrintSettings::default())
        .unwrap()
        .write(&pf)
        .unwrap();
    let a = printed(src);
    let b = printed(&g);
    assert_eq!(a.len(), b.len(), "layer count");
    for (i, (la, lb)) in a.iter().zip(&b).enumerate() {
        assert_eq!(la.0, lb.0, "layer {i} z");
        if la.1 != lb.1 {
            let k = la.1.iter().zip(&lb.1).take_while(|(x, y)| x == y).count();
            let w = |v: &[Option<([f64; 2], [f64; 2])>]| {
                v[k.saturating_sub(2)..(k + 3).min(v.len())].to_vec()
            };
            panic!(
                "layer {i} (z {}): edges differ at {k} (of {} / {}):\n  original  {:?}\n  converted {:?}",
                la.0,
                la.1.len(),
                lb.1.len(),
                w(&la.1),
                w(&lb.1)
            );
        }
    }
    // And the second conversion gives the same files as the first.
    let (pf2, _) = gcode_to_paths(&g, &ConvertOptions::default()).unwrap();
    assert_eq!(pf2.write().unwrap(), pf.write().unwrap());
}

#[test]
fn hand_made_gcode_keeps_its_geometry() {
    // Absolute E, a retraction, a z-hop, a travel that comes back, then a
    // relative-E layer with G91 moves.
    gcode_roundtrip(
        b"G21\nG90\nM82\nG92 E0\nG1 Z0.200 F600\nG0 X10.000 Y10.000 F9000\n\
          G1 X20.000 Y10.000 E0.5 F1200\nG1 Y20.000 E1.0\nG1 X10.000 E1.5\nG1 Y10.000 E2.0\n\
          G1 E1.2 F2100\nG1 Z0.600\nG0 X30 Y30\nG1 Z0.200\nG1 E2.0\nG1 X31 E2.1\nG0 X35\nG0 X31\nG1 X31 Y31 E2.2\n\
          M83\nG1 Z0.4\nG91\nG1 X1 E0.1\nG1 Y1 E0.1\nG90\nG1 X10.000 Y10.000 E0.3\n",
    );
}

#[test]
fn testdata_gcode_keeps_its_geometry() {
    let dir = testdata("");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap().flatten() {
        let p = e.path();
        if p.extension().and_then(|x| x.to_str()) != Some("gcode") {
            continue;
        }
        let src = std::fs::read(&p).unwrap();
        match gcode_to_paths(&src, &ConvertOptions::default()) {
            Ok(_) => {
                gcode_roundtrip(&src);
                n += 1;
            }
            Err(e) => eprintln!("{}: refused: {e}", p.display()),
        }
    }
    eprintln!("{n} testdata files round-tripped");
}

/// The G-code files of ../shared/corpus that convert with the default
/// options, up to 3 MB in a debug build (all in release, or with
/// GCZ_CORPUS_ALL=1): their geometry survives G-code -> paths -> G-code.
/// Skips when the corpus is absent.
#[test]
fn corpus_gcode_keeps_its_geometry() {
    let Some(corpus) = gcz_testkit::corpus("corpus_gcode_keeps_its_geometry") else {
        return;
    };
    let all = !cfg!(debug_assertions) || std::env::var_os("GCZ_CORPUS_ALL").is_some();
    let limit = if all { u64::MAX } else { 3 << 20 };
    let mut stack = vec![corpus];
    let mut n = 0;
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let ext = p.extension().and_then(|x| x.to_str());
            if !matches!(ext, Some("gcode" | "gco" | "nc")) || e.metadata().unwrap().len() >= limit
            {
                continue;
            }
            let src = std::fs::read(&p).unwrap();
            if gcode_to_paths(&src, &ConvertOptions::default()).is_ok() {
                eprintln!("{}", p.display());
                gcode_roundtrip(&src);
                n += 1;
            }
        }
    }
    eprintln!("{n} corpus files round-tripped");
    assert!(n > 0);
}

fn coord() -> impl Strategy<Value = String> {
    (0u32..20000, 0usize..4).prop_map(|(v, d)| {
        let s = format!("{:.*}", d, v as f64 / 100.0);
        s
    })
}

proptest! {
    /// Random well-formed files (distinct coordinates per number) survive
    /// paths -> G-code -> paths byte for byte, whatever their numbering.
    #[test]
    fn random_files_through_gcode(
        layers in prop::collection::vec(
            (prop::collection::vec((coord(), coord()), 2..8), prop::collection::vec(any::<prop::sample::Index>(), 2..12), any::<bool>(), 0u8..4),
            1..6),
        s in prop::sample::select(settings_variants()),
    ) {
        let mut p = String::new();
        let mut c = String::new();
        let mut z = 0.0f64;
        let mut have_prev = false;
        for (pts, walk, repeat, gaps) in layers {
            z += 0.1 + f64::from(gaps) * 0.05;
            let zt = format!("{z:.2}");
            if repeat && have_prev {
                p.push('\n');
                c.push_str(&zt);
                c.push('\n');
                continue;
            }
            // Distinct points, some numbers left absent (x).
            let mut seen = std::collections::HashSet::new();
            let mut nodes: Vec<Option<(String, String)>> = Vec::new();
            for (i, (x, y)) in pts.into_iter().enumerate() {
                let v = (x.parse::<f64>().unwrap().to_bits(), y.parse::<f64>().unwrap().to_bits());
                if i % 3 == 2 || !seen.insert(v) { nodes.push(None) } else { nodes.push(Some((x, y))) }
            }
            let present: Vec<usize> = (0..nodes.len()).filter(|&i| nodes[i].is_some()).collect();
            if present.len() < 2 { continue; }
            let mut path: Vec<String> = Vec::new();
            let mut last: Option<usize> = None;
            let mut used = std::collections::HashSet::new();
            for (k, ix) in walk.iter().enumerate() {
                let n = present[ix.index(present.len())];
                if (k == 5 || k == 9) && path.len() >= 2 && !path.ends_with(&["G".to_string()]) {
                    // A travel, possibly back to the same node (`3 G 3`).
                    path.push("G".into());
                    last = None;
                }
                if Some(n) == last { continue; }
                path.push(n.to_string());
                used.insert(n);
                last = Some(n);
            }
            // Drop a trailing lone node or travel, and lone-node segments.
            let toks = path.join(" ");
            let segs: Vec<&str> = toks.split(" G ").filter(|s| s.contains(' ')).collect();
            if segs.is_empty() { continue; }
            let line = segs.join(" G ");
            let used: std::collections::HashSet<usize> =
                line.split(' ').filter(|t| *t != "G").map(|t| t.parse().unwrap()).collect();
            // Only used nodes have coordinates (the format's own G-code
            // cannot carry unused ones); no trailing x.
            let max = *used.iter().max().unwrap();
            let mut cl = String::new();
            for (i, n) in nodes.iter().enumerate().take(max + 1) {
                match n {
                    Some((x, y)) if used.contains(&i) => cl.push_str(&format!("{x},{y} ")),
                    _ => cl.push_str("x "),
                }
            }
            cl.push_str(&zt);
            p.push_str(&line);
            p.push('\n');
            c.push_str(&cl);
            c.push('\n');
            have_prev = true;
        }
        prop_assume!(!p.is_empty());
        let (p2, c2) = through_gcode(p.as_bytes(), c.as_bytes(), s);
        prop_assert_eq!(String::from_utf8(p2).unwrap(), p);
        prop_assert_eq!(String::from_utf8(c2).unwrap(), c);
    }
}
