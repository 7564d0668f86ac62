//! End-to-end tests of `gcz plan`'s closed parts: shells, solid bottom and
//! top layers, and the Voronoi path between them, checked on the G-code
//! the binary writes (not on the planner's own numbers).

use std::path::{Path, PathBuf};
use std::process::Command;

fn gcz() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gcz"))
}

const LINE_WIDTH: f64 = 0.45;

/// Plans with `args` into `dir`; returns the metrics.
fn plan_into(dir: &Path, args: &[&str]) -> serde_json::Value {
    let st = gcz()
        .arg("plan")
        .args(args)
        .arg("-o")
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&st.stderr)
    );
    serde_json::from_slice(&std::fs::read(dir.join("metrics.json")).unwrap()).unwrap()
}

/// Extruding X/Y moves per `;LAYER:n` (index n), and the moves before the
/// first layer (the prime line) left out.
fn moves_by_layer(gcode: &[u8]) -> Vec<Vec<([f64; 2], [f64; 2])>> {
    let mut parser = gcz_gcode::Parser::new();
    let mut state = gcz_gcode::MachineState::new();
    let mut out: Vec<Vec<([f64; 2], [f64; 2])>> = Vec::new();
    for line in gcz_gcode::lines(gcode) {
        if let Some(n) = line.text.strip_prefix(b";LAYER:") {
            let n: usize = std::str::from_utf8(n).unwrap().parse().unwrap();
            assert_eq!(n, out.len());
            out.push(Vec::new());
        }
        let toks = parser.parse(line.text);
        if let Some(m) = state.apply(line.text, toks) {
            if m.extrudes && m.moves_xy() {
                if let Some(l) = out.last_mut() {
                    l.push(([m.from[0], m.from[1]], [m.to[0], m.to[1]]));
                }
            }
        }
    }
    out
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 == 0.0 {
        0.0
    } else {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// The farthest point of the square `[lo, hi]^2`, sampled every `step`
/// mm, from the extruded moves `moves`.
fn worst_gap(moves: &[([f64; 2], [f64; 2])], lo: f64, hi: f64, step: f64) -> (f64, [f64; 2]) {
    let n = ((hi - lo) / step).round() as usize;
    let mut worst = (0.0, [0.0; 2]);
    for i in 0..=n {
        for j in 0..=n {
            let p = [
                lo + (hi - lo) * i as f64 / n as f64,
                lo + (hi - lo) * j as f64 / n as f64,
            ];
            let d = moves
                .iter()
                .map(|&(a, b)| seg_dist(p, a, b))
                .fold(f64::INFINITY, f64::min);
            if d > worst.0 {
                worst = (d, p);
            }
        }
    }
    worst
}

#[test]
fn the_default_cube_is_closed_with_the_voronoi_path_inside() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    let m = plan_into(&out, &[]);
    assert_eq!(m["report"]["totals"]["layers"], 300);
    assert_eq!(m["report"]["totals"]["u_turns"], 0);
    assert_eq!(m["skin"]["layers"], 6);
    let gcode = std::fs::read(out.join("plan.gcode")).unwrap();
    let layers = moves_by_layer(&gcode);
    assert_eq!(layers.len(), 300);
    // centred: the cube is at 95..125 on both axes; its inner area is
    // inside the second shell, 2 x 0.45 mm in
    let (lo, hi) = (95.0 + 0.9, 125.0 - 0.9);
    for i in [0, 1, 2, 297, 298, 299] {
        let (d, p) = worst_gap(&layers[i], lo, hi, 0.1);
        // (G-code coordinates are rounded to 0.001 mm)
        assert!(
            d <= LINE_WIDTH / 2.0 + 0.001,
            "layer {i}: {p:?} is {d:.3} mm from every line"
        );
    }
    // the middle layers: no solid lines, and a Voronoi lattice: far more
    // edges than the outline and the two shells (12 edges, each twice)
    let text = String::from_utf8(gcode).unwrap();
    let layer_text = |i: usize| {
        let a = text.find(&format!(";LAYER:{i}\n")).unwrap();
        let b = text[a..]
            .find(";LAYER_CHANGE")
            .map_or(text.len(), |b| a + b);
        &text[a..b]
    };
    for i in [0, 2, 297, 299] {
        assert!(layer_text(i).contains(";TYPE:Solid infill"), "layer {i}");
    }
    for i in 0..300 {
        let full = !(3..297).contains(&i);
        assert_eq!(m["layers"][i]["skin"], if full { "full" } else { "none" });
        // the loops alone have as many edges as nodes; cell walls add edges
        let lm = &m["layers"][i]["metrics"];
        let (v, e) = (lm["nodes"].as_u64().unwrap(), lm["edges"].as_u64().unwrap());
        assert_eq!(full, e == v, "layer {i}: {e} edges, {v} nodes");
    }
    for i in [3, 150, 296] {
        assert!(!layer_text(i).contains(";TYPE:Solid infill"), "layer {i}");
        assert!(layers[i].len() > 4 * 24, "layer {i}: {}", layers[i].len());
        // and it leaves holes: the Voronoi cells are not filled
        let (d, _) = worst_gap(&layers[i], lo, hi, 0.5);
        assert!(d > 1.0, "layer {i}: {d}");
    }
    // the walk (paths.txt) prints every edge twice, solid layers included
    // (their outline and shells); no U-turns
    let pf = gcz_paths::PathFile::read(
        &std::fs::read(out.join("paths.txt")).unwrap(),
        &std::fs::read(out.join("corners.txt")).unwrap(),
    )
    .unwrap();
    assert!(pf.is_doubled());
    for (i, l) in pf.layers.iter().enumerate() {
        let nodes: Vec<u32> = l
            .path()
            .iter()
            .filter_map(|s| match s {
                gcz_paths::Step::Node(n) => Some(*n),
                gcz_paths::Step::Travel => None,
            })
            .collect();
        assert!(
            !nodes.windows(3).any(|w| w[0] == w[2]),
            "layer {i} has a U-turn"
        );
    }
    // the solid layers are full volume: E per mm of a solid line is twice
    // that of a pass of the walk
    let e_per_mm = |want_solid: bool| {
        let t = layer_text(0);
        let start = t.find(";TYPE:Solid infill").unwrap();
        let part = if want_solid { &t[start..] } else { &t[..start] };
        let mut last: Option<([f64; 2], f64)> = None;
        let mut ratios = Vec::new();
        for line in part.lines() {
            let w = |c: char| {
                line.split_whitespace()
                    .find(|w| w.starts_with(c))
                    .and_then(|w| w[1..].parse::<f64>().ok())
            };
            if let (Some(x), Some(y), Some(e)) = (w('X'), w('Y'), w('E')) {
                if let Some((p, e0)) = last {
                    let len = (x - p[0]).hypot(y - p[1]);
                    if line.starts_with("G1") && len > 5.0 {
                        ratios.push((e - e0) / len);
                    }
                }
                last = Some(([x, y], e));
            } else if let (Some(x), Some(y)) = (w('X'), w('Y')) {
                last = last.map(|(_, e)| ([x, y], e));
            }
        }
        assert!(!ratios.is_empty());
        ratios.iter().sum::<f64>() / ratios.len() as f64
    };
    let (solid, walk) = (e_per_mm(true), e_per_mm(false));
    assert!((solid / walk - 2.0).abs() < 0.01, "{solid} vs {walk}");
}

#[test]
fn lattice_is_the_bare_lattice() {
    let dir = tempfile::tempdir().unwrap();
    let a = plan_into(
        &dir.path().join("a"),
        &["--lattice", "--layer-height", "1", "--no-gcode"],
    );
    let b = plan_into(
        &dir.path().join("b"),
        &[
            "--shells",
            "0",
            "--top",
            "0",
            "--bottom",
            "0",
            "--layer-height",
            "1",
            "--no-gcode",
        ],
    );
    assert_eq!(a["report"]["totals"], b["report"]["totals"]);
    assert_eq!(a["skin"]["layers"], 0);
    for f in ["paths.txt", "corners.txt"] {
        assert_eq!(
            std::fs::read(dir.path().join("a").join(f)).unwrap(),
            std::fs::read(dir.path().join("b").join(f)).unwrap()
        );
    }
    // one island per layer (the outline and the cell walls)
    assert_eq!(a["report"]["totals"]["fast_travels"], 30);
    // --lattice with a shell count is refused
    let st = gcz()
        .args(["plan", "--lattice", "--shells", "2"])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    for args in [["--top", "101"], ["--bottom", "-1"]] {
        let st = gcz().arg("plan").args(args).output().unwrap();
        assert_eq!(st.status.code(), Some(2));
        let err = String::from_utf8_lossy(&st.stderr);
        assert!(
            err.contains("is out of range: it must be 0 to 100"),
            "{err}"
        );
    }
}

fn bunny() -> Option<PathBuf> {
    gcz_testkit::corpus_file("planner_skins", "stl/stanford_bunny_JerryAZR.stl")
}

#[test]
fn the_default_bunny_is_closed_and_centred() {
    let Some(stl) = bunny() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    // 0.5 mm layers to keep the test short; the defaults otherwise
    let m = plan_into(
        &out,
        &["--stl", stl.to_str().unwrap(), "--layer-height", "0.5"],
    );
    assert_eq!(m["report"]["totals"]["u_turns"], 0);
    let n = m["report"]["totals"]["layers"].as_u64().unwrap() as usize;
    assert_eq!(n, 171);
    let gcode = std::fs::read(out.join("plan.gcode")).unwrap();
    let layers = moves_by_layer(&gcode);
    assert_eq!(layers.len(), n);
    for (a, b) in layers.iter().flatten() {
        for p in [a, b] {
            assert!((0.0..=220.0).contains(&p[0]) && (0.0..=220.0).contains(&p[1]));
        }
    }
    // centred on the 220 mm bed: the box of the part (layers above the
    // first, which has the skirt) is centred within a line width
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for (a, b) in layers[1..].iter().flatten() {
        for p in [a, b] {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    for k in 0..2 {
        assert!(
            ((lo[k] + hi[k]) / 2.0 - 110.0).abs() <= LINE_WIDTH,
            "{lo:?} {hi:?}"
        );
    }
    // solid bottom and top: the first layer is the feet's contact patches,
    // too small for anything inside two shells; the layers above it are
    // solid, and so are the last ones under the ears' tips (whose very
    // last layers are again too small)
    let text = String::from_utf8(gcode).unwrap();
    let solid_layers: Vec<usize> = text
        .split(";LAYER_CHANGE")
        .skip(1)
        .enumerate()
        .filter(|(_, t)| t.contains(";TYPE:Solid infill"))
        .map(|(i, _)| i)
        .collect();
    assert!(solid_layers.iter().any(|&i| i >= n - 5), "{solid_layers:?}");
    assert_eq!(m["skin"]["layers"], solid_layers.len());
    // at 0.5 mm the sloped sides make skin on most layers, some of them
    // only in part; a layer that is all skin has the outline and shells
    // only (loops: as many edges as nodes), the others have cell walls
    // (more edges than nodes)
    let kinds: Vec<&str> = (0..n)
        .map(|i| m["layers"][i]["skin"].as_str().unwrap())
        .collect();
    for (i, k) in kinds.iter().enumerate() {
        assert_eq!(*k != "none", solid_layers.contains(&i), "layer {i}");
        let lm = &m["layers"][i]["metrics"];
        let (v, e) = (lm["nodes"].as_u64().unwrap(), lm["edges"].as_u64().unwrap());
        match *k {
            "full" => assert_eq!(e, v, "layer {i}"),
            _ => assert!(e > v, "layer {i}: {k}, {e} edges, {v} nodes"),
        }
    }
    // (layer 3 is part skin: the feet's patches of layer 0 cover a little)
    assert_eq!(&kinds[..4], ["none", "full", "full", "part"]);
    for k in ["part", "none"] {
        let count = kinds.iter().filter(|&&x| x == k).count();
        assert!(count >= 5, "{k}: {kinds:?}");
    }
}
