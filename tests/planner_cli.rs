//! End-to-end tests of `gcz plan` and `gcz render`.

use std::path::PathBuf;
use std::process::Command;

fn gcz() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gcz"))
}

fn bunny() -> Option<PathBuf> {
    gcz_testkit::corpus_file("planner_cli", "stl/stanford_bunny_JerryAZR.stl")
}

/// Reads corners.txt into per-layer coordinate sets (text-exact x,y).
fn corner_sets(corners: &str) -> Vec<std::collections::HashSet<(String, String)>> {
    let mut out: Vec<std::collections::HashSet<(String, String)>> = Vec::new();
    for line in corners.lines() {
        let toks: Vec<&str> = line.split(' ').collect();
        let pts: std::collections::HashSet<_> = toks[..toks.len() - 1]
            .iter()
            .filter(|t| **t != "x")
            .map(|t| {
                let (x, y) = t.split_once(',').unwrap();
                (x.to_string(), y.to_string())
            })
            .collect();
        if pts.is_empty() {
            // 2.5D line: same corners as the layer before
            let prev = out.last().cloned().unwrap_or_default();
            out.push(prev);
        } else {
            out.push(pts);
        }
    }
    out
}

#[test]
fn bunny_plan_gives_valid_gcode_and_gcz() {
    let Some(stl) = bunny() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    let st = gcz()
        .args([
            "plan",
            "--cells",
            "grid:10x8",
            "--layer-height",
            "2",
            "--json",
            "-o",
        ])
        .arg(&out)
        .arg("--stl")
        .arg(&stl)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(report[0]["totals"]["u_turns"], 0);
    let layers = report[0]["totals"]["layers"].as_u64().unwrap() as usize;
    assert_eq!(layers, 42); // 85.6 mm / 2 mm
    for f in [
        "paths.txt",
        "corners.txt",
        "plan.gcode",
        "plan.gcode.gcz",
        "metrics.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let gcode = std::fs::read(out.join("plan.gcode")).unwrap();
    // the .gcz decodes to the same bytes
    let gz = std::fs::read(out.join("plan.gcode.gcz")).unwrap();
    assert_eq!(gcz_codec::decode(&gz).unwrap(), gcode);
    // parse the G-code back: every extruding move goes between corners of
    // its layer, and the layers are the planned ones
    let corners = std::fs::read_to_string(out.join("corners.txt")).unwrap();
    let sets = corner_sets(&corners);
    assert_eq!(sets.len(), layers);
    let mut parser = gcz_gcode::Parser::new();
    let mut state = gcz_gcode::MachineState::new();
    let mut tracker = gcz_gcode::HeightTracker::new();
    let mut layer: Option<usize> = None;
    let mut extruding = 0usize;
    for line in gcz_gcode::lines(&gcode) {
        let toks = parser.parse(line.text);
        assert!(
            toks.iter().all(|t| t.kind != gcz_gcode::TokenKind::Other),
            "unparsed bytes in {:?}",
            String::from_utf8_lossy(line.text)
        );
        if let Some(m) = state.apply(line.text, toks) {
            if let Some(l) = tracker.feed(&m) {
                layer = Some(l.index);
            }
            if m.extrudes && m.moves_xy() {
                extruding += 1;
                let li = layer.expect("extrusion before the first layer");
                let text = String::from_utf8_lossy(line.text).to_string();
                let word = |c: char| {
                    text.split_whitespace()
                        .find(|w| w.starts_with(c))
                        .map(|w| w[1..].to_string())
                };
                if let (Some(x), Some(y)) = (word('X'), word('Y')) {
                    assert!(
                        sets[li].contains(&(x.clone(), y.clone())),
                        "layer {li}: {x},{y} is not a corner"
                    );
                }
            }
        }
    }
    assert_eq!(layer, Some(layers - 1));
    assert!(extruding > 1000);
    // render a layer
    let svg = dir.path().join("l.svg");
    let st = gcz()
        .arg("render")
        .arg(&out)
        .args(["--layer", "40", "-o"])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.starts_with("<svg") && s.contains("<!-- u-turns: 0 -->"));
    // two islands at the ears (z = 81 mm): one travel, drawn dashed
    assert!(s.contains("stroke-dasharray"));
}

#[test]
fn compare_json_lists_every_algorithm() {
    let st = gcz()
        .args([
            "plan",
            "--solid",
            "holed-block",
            "--cells",
            "grid:13x8",
            "--layer-height",
            "5",
            "--compare",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["algorithm"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "naive",
            "improved-naive",
            "yaman",
            "hierholzer",
            "modified-hierholzer",
            "converter",
            "proposed"
        ]
    );
    for r in v.as_array().unwrap() {
        assert!(r["gcode_bytes"].as_u64().unwrap() > 1000);
        // 7 layers, all the same: 6 of them are 2.5D lines for the continuous ones
        if r["algorithm"] == "proposed" {
            assert_eq!(r["sizes"]["repeated_layers"], 6);
            assert_eq!(r["totals"]["fast_travels"], 7);
        }
    }
}

#[test]
fn composite_cells_base_and_shells_from_the_cli() {
    let st = gcz()
        .args([
            "plan",
            "--solid",
            "sphere",
            "--cells",
            "composite:grid:4x4,random:30",
            "--layer-height",
            "4",
            "--base-layers",
            "2",
            "--shells",
            "1",
            "--algorithm",
            "modified-hierholzer",
            "--json",
            "--no-gcode",
        ])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v[0]["totals"]["layers"], 10);
    assert_eq!(v[0]["totals"]["u_turns"], 0);
    assert_eq!(
        v[0]["totals"]["fast_travels"],
        v[0]["totals"]["min_fast_travels"]
    );
    assert!(v[0]["gcode_bytes"].is_null());
}

#[test]
fn bad_input_is_reported() {
    for args in [
        vec!["plan", "--solid", "torus"],
        vec!["plan", "--cells", "grid:0"],
        vec!["plan", "--layer-height", "-1"],
        vec!["plan", "--algorithm", "dijkstra"],
        vec!["plan", "--stl", "/nonexistent/file.stl"],
        // the bunny is only for the bench, and only from --bunny
        vec!["plan", "--bunny", "bunny.stl"],
        vec!["plan", "--bench", "--bunny", "/nonexistent/bunny.stl"],
    ] {
        let st = gcz().args(&args).output().unwrap();
        assert_eq!(
            st.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&st.stderr)
        );
        assert!(!st.stderr.is_empty());
    }
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("bad.stl");
    std::fs::write(
        &stl,
        b"solid x\nfacet normal 0 0 1\n outer loop\n vertex 1 2\n",
    )
    .unwrap();
    let st = gcz().arg("plan").arg("--stl").arg(&stl).output().unwrap();
    assert_eq!(st.status.code(), Some(2));
    let st = gcz().arg("render").arg(dir.path()).output().unwrap();
    assert_ne!(st.status.code(), Some(0));
}

#[test]
fn a_mesh_without_a_closed_outline_is_refused_and_writes_nothing() {
    // one triangle standing on its edge: every layer cuts it into an open
    // piece of outline
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("open.stl");
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&[0u8; 12]);
    for v in [[0.0f32, 0.0, 0.0], [10.0, 0.0, 0.0], [5.0, 0.0, 10.0]] {
        for c in v {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b.extend_from_slice(&[0u8; 2]);
    std::fs::write(&stl, &b).unwrap();
    let out = dir.path().join("plan");
    let st = gcz()
        .args(["plan", "--cells", "grid:2x2", "--layer-height", "1", "-o"])
        .arg(&out)
        .arg("--stl")
        .arg(&stl)
        .output()
        .unwrap();
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("no layer has a closed outline") && err.contains("on 10 of 10 layers"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!out.exists(), "a failed plan left {}", out.display());
}

#[test]
fn open_pieces_beside_a_closed_outline_are_planned_with_a_warning() {
    // a 10 mm cube and, beside it, one lone triangle as tall
    let mut tris: Vec<[[f32; 3]; 3]> = Vec::new();
    let c = |x: f32, y: f32, z: f32| [x * 10.0, y * 10.0, z * 10.0];
    for (a, b, cc, d) in [
        (c(0., 0., 0.), c(0., 1., 0.), c(1., 1., 0.), c(1., 0., 0.)), // bottom, outward
        (c(0., 0., 1.), c(1., 0., 1.), c(1., 1., 1.), c(0., 1., 1.)), // top
        (c(0., 0., 0.), c(1., 0., 0.), c(1., 0., 1.), c(0., 0., 1.)), // y = 0
        (c(1., 0., 0.), c(1., 1., 0.), c(1., 1., 1.), c(1., 0., 1.)), // x = 1
        (c(1., 1., 0.), c(0., 1., 0.), c(0., 1., 1.), c(1., 1., 1.)), // y = 1
        (c(0., 1., 0.), c(0., 0., 0.), c(0., 0., 1.), c(0., 1., 1.)), // x = 0
    ] {
        tris.push([a, b, cc]);
        tris.push([a, cc, d]);
    }
    tris.push([[20.0, 0.0, 0.0], [30.0, 0.0, 0.0], [25.0, 0.0, 10.0]]);
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in &tris {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for x in v {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("cube_and_triangle.stl");
    std::fs::write(&stl, &b).unwrap();
    let st = gcz()
        .args([
            "plan",
            "--cells",
            "grid:2x2",
            "--layer-height",
            "1",
            "--no-gcode",
            "--json",
        ])
        .arg("--stl")
        .arg(&stl)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(st.status.success(), "{err}");
    assert!(
        err.contains("warning: the mesh is not a closed surface: 10 layers"),
        "{err}"
    );
    let report: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(report[0]["totals"]["layers"], 10);
    assert_eq!(report[0]["open_outline"]["layers"], 10);
}
