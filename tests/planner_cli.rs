//! End-to-end tests of `gcz plan` and `gcz render`.

use std::path::PathBuf;
use std::process::Command;

mod common;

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
            // at the mesh's own coordinates, without prime line and skirt, so
            // that every extruding move is a corner of corners.txt as written
            "--offset",
            "0,0",
            "--no-prime",
            "--no-skirt",
            // the thesis's lattice: no skin lines, which are not corners
            "--lattice",
            "-o",
        ])
        .arg(&out)
        .arg("--stl")
        .arg(&stl)
        .output()
        .unwrap();
    common::assert_ok(&st);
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
    common::assert_ok(&st);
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
            "--lattice",
        ])
        .output()
        .unwrap();
    common::assert_ok(&st);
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
            // the base, not solid skins, on the first layers
            "--bottom",
            "0",
            "--top",
            "0",
            "--algorithm",
            "modified-hierholzer",
            "--json",
            "--no-gcode",
        ])
        .output()
        .unwrap();
    common::assert_ok(&st);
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
    let b = common::binary_stl(&[[[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [5.0, 0.0, 10.0]]]);
    std::fs::write(&stl, &b).unwrap();
    let out = dir.path().join("plan");
    let st = gcz()
        .args(["plan", "--cells", "grid:2x2", "--layer-height", "1", "-o"])
        .arg(&out)
        .arg("--stl")
        .arg(&stl)
        .output()
        .unwrap();
    // the mesh is the input's fault: exit code 2, as every bad input
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("no layer has a closed outline")
            && err.contains("on 8 of 10 layers")
            && err.contains("the widest gap is 9.500 mm"),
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
    let b = common::binary_stl(&tris);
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
    // the triangle's piece is 9.5 mm long at z = 0.5 and 0.5 mm at 9.5:
    // the two layers where it is no longer than the closing radius (2 mm)
    // drop it quietly, the other 8 warn, naming the first layer and where
    assert!(
        err.contains("warning: the mesh is not a closed surface: 8 layers"),
        "{err}"
    );
    assert!(
        err.contains(
            "the first is layer 1 (z=0.500), a piece from (20.250, 0.000) to (29.750, 0.000) mm"
        ),
        "{err}"
    );
    assert!(
        err.contains("whose nearest start is 9.500 mm away"),
        "{err}"
    );
    let report: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(report[0]["totals"]["layers"], 10);
    assert_eq!(report[0]["open_outline"]["layers"], 8);
    assert_eq!(report[0]["open_outline"]["first_layer"], 1);
    // without closing, every layer of the triangle warns
    let st = gcz()
        .args(["plan", "--cells", "grid:2x2", "--layer-height", "1"])
        .args(["--no-gcode", "--json", "--closing-radius", "0", "--stl"])
        .arg(&stl)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("warning: the mesh is not a closed surface: 10 layers"),
        "{err}"
    );
    assert!(!err.contains("note:"), "{err}");
    // with the default radius, the note says what was left out quietly
    let (_, err, _) = plan(&[
        "--cells",
        "grid:2x2",
        "--layer-height",
        "1",
        "--no-gcode",
        "--stl",
        stl.to_str().unwrap(),
    ]);
    assert!(
        err.contains("note: the mesh is not a closed surface: on 2 layers (the first at z=8.500), 2 pieces of outline no longer than the closing radius were left out (--closing-radius 2 mm)"),
        "{err}"
    );
}

/// The corpus bunny's binary STL without three triangles (the records
/// deleted from the file's bytes; the same as crates/planner/tests/closing.rs).
fn holed_bunny(dir: &std::path::Path) -> Option<PathBuf> {
    let stl = std::fs::read(bunny()?).unwrap();
    let n = u32::from_le_bytes(stl[80..84].try_into().unwrap()) as usize;
    let del = [10_000usize, 30_000, 50_000];
    let mut out = stl[..80].to_vec();
    out.extend_from_slice(&((n - del.len()) as u32).to_le_bytes());
    for i in (0..n).filter(|i| !del.contains(i)) {
        out.extend_from_slice(&stl[84 + 50 * i..84 + 50 * (i + 1)]);
    }
    let p = dir.join("holed_bunny.stl");
    std::fs::write(&p, out).unwrap();
    Some(p)
}

#[test]
fn a_bunny_with_three_missing_triangles_is_closed_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let Some(stl) = holed_bunny(dir.path()) else {
        return;
    };
    let run = |extra: &[&str]| {
        let st = gcz()
            .args(["plan", "--cells", "grid:10x8", "--layer-height", "0.5"])
            .args(["--no-gcode", "--json"])
            .args(extra)
            .arg("--stl")
            .arg(&stl)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&st.stderr).into_owned();
        assert!(st.status.success(), "{err}");
        let r: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
        (err, r)
    };
    let (err, r) = run(&[]);
    assert!(!err.contains("warning"), "{err}");
    assert!(
        err.contains("note: the mesh is not a closed surface: ")
            && err.contains("were closed by straight edges")
            && err.contains("(--closing-radius 2 mm)"),
        "{err}"
    );
    assert!(r[0]["open_outline"].is_null());
    // 3 gaps on 2 of the 0.5 mm layers (2026-12-22)
    let layers = r[0]["closed_gaps"]["layers"].as_u64().unwrap();
    assert!(
        r[0]["closed_gaps"]["gaps"].as_u64().unwrap() >= layers,
        "{r}"
    );
    assert!(layers >= 1, "{r}");
    let (err, r) = run(&["--closing-radius", "0"]);
    assert!(
        err.contains("warning: the mesh is not a closed surface"),
        "{err}"
    );
    assert!(err.contains("--closing-radius 0 mm"), "{err}");
    assert!(err.contains("would join every piece"), "{err}");
    assert_eq!(r[0]["open_outline"]["layers"].as_u64(), Some(layers));
    // out of range: exit 2, naming the option and the range
    for bad in ["-0.1", "5.5", "nan"] {
        let st = gcz()
            .args(["plan", "--no-gcode", "--closing-radius", bad, "--stl"])
            .arg(&stl)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&st.stderr);
        assert_eq!(st.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("--closing-radius") && err.contains("0 to 5 mm"),
            "{err}"
        );
    }
}

/// Runs `gcz plan ARGS`; returns (exit code, stderr, stdout).
fn plan(args: &[&str]) -> (Option<i32>, String, Vec<u8>) {
    let st = gcz().arg("plan").args(args).output().unwrap();
    (
        st.status.code(),
        String::from_utf8_lossy(&st.stderr).into_owned(),
        st.stdout,
    )
}

/// The grid a `--json` run reports it planned (its `case`, e.g.
/// `holed-block grid:13x8`).
fn planned_case(args: &[&str]) -> String {
    let mut all = vec!["--layer-height", "5", "--no-gcode", "--json"];
    all.extend_from_slice(args);
    let (code, err, out) = plan(&all);
    assert_eq!(code, Some(0), "{args:?}: {err}");
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    v[0]["case"].as_str().unwrap().to_string()
}

#[test]
fn grid_n_counts_cells_in_the_parts_aspect_and_grid_axb_is_columns_by_rows() {
    for (args, case) in [
        // the thesis's cases: grid:N is about N cells, not N x N
        (["--solid", "cube", "--cells", "grid:64"], "cube grid:8x8"),
        (
            ["--solid", "cube", "--cells", "grid:441"],
            "cube grid:21x21",
        ),
        (
            ["--solid", "sphere", "--cells", "grid:81"],
            "sphere grid:9x9",
        ),
        (
            ["--solid", "holed-block", "--cells", "grid:104"],
            "holed-block grid:13x8",
        ),
        (
            ["--solid", "holed-block", "--cells", "grid:416"],
            "holed-block grid:26x16",
        ),
        // grid:AxB as typed; a small or prime count is not a strip
        (
            ["--solid", "holed-block", "--cells", "grid:13x8"],
            "holed-block grid:13x8",
        ),
        (["--solid", "cube", "--cells", "grid:8x8"], "cube grid:8x8"),
        (["--solid", "cube", "--cells", "grid:3x5"], "cube grid:3x5"),
        (["--solid", "cube", "--cells", "grid:8"], "cube grid:3x3"),
        (
            ["--solid", "cube", "--cells", "grid:101"],
            "cube grid:10x10",
        ),
    ] {
        assert_eq!(planned_case(&args), case, "{args:?}");
    }
    // metrics.json records the grid and its count
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    let out_s = out.to_str().unwrap();
    let (code, err, _) = plan(&[
        "--solid",
        "holed-block",
        "--cells",
        "grid:104",
        "--layer-height",
        "5",
        "--no-gcode",
        "-o",
        out_s,
    ]);
    assert_eq!(code, Some(0), "{err}");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["cells"]["spec"], "grid:13x8");
    assert_eq!(m["cells"]["count"], 104);
    // the bunny's two grid cases (86.4 x 66.9 mm box)
    if let Some(stl) = bunny() {
        let stl = stl.to_str().unwrap();
        for (n, grid) in [("grid:80", "grid:10x8"), ("grid:414", "grid:23x18")] {
            let case = planned_case(&["--stl", stl, "--cells", n]);
            assert!(case.ends_with(grid), "{n}: {case}");
        }
    }
}

#[test]
fn negative_numbers_reach_the_range_check() {
    for (args, want) in [
        (
            ["--layer-height", "-0.1"],
            "--layer-height -0.1 is out of range: it must be 0.01 to 10 mm",
        ),
        (
            ["--size", "-5"],
            "--size -5 is out of range: the cube's edge must be 1 to 1000 mm",
        ),
        (
            ["--shells", "-1"],
            "--shells -1 is out of range: it must be 0 to 50",
        ),
        (
            ["--shell-spacing", "-0.5"],
            "--shell-spacing -0.5 is out of range: it must be 0.1 to 10 mm",
        ),
        (
            ["--threads", "-2"],
            "--threads -2 is out of range: it must be 1 to 64",
        ),
        (["--flow", "-1"], "--flow -1 is out of range"),
    ] {
        let (code, err, _) = plan(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn values_out_of_range_are_refused_naming_the_option_value_and_range() {
    for (args, want) in [
        (
            vec!["--size", "10000"],
            "--size 10000 is out of range: the cube's edge must be 1 to 1000 mm",
        ),
        (
            vec!["--solid", "sphere", "--size", "600"],
            "--size 600 is out of range: the sphere's radius must be 0.5 to 500 mm",
        ),
        (
            vec!["--solid", "holed-block", "--size", "50"],
            "--size 50 does not apply to holed-block",
        ),
        (
            vec!["--base-layers", "100000"],
            "--base-layers 100000 is out of range: it must be 0 to 100",
        ),
        (
            vec!["--shells", "1000"],
            "--shells 1000 is out of range: it must be 0 to 50",
        ),
        (
            vec!["--shells", "1", "--shell-spacing", "0"],
            "--shell-spacing 0 is out of range: it must be 0.1 to 10 mm",
        ),
        (
            vec!["--repeat", "0"],
            "--repeat 0 is out of range: it must be 1 to 100",
        ),
        (
            vec!["--threads", "0"],
            "--threads 0 is out of range: it must be 1 to 64",
        ),
        (
            vec!["--bench", "--threads", "0"],
            "--threads 0 is out of range: it must be 1 to 64",
        ),
        (
            vec!["--bench", "--repeat", "0"],
            "--repeat 0 is out of range: it must be 1 to 100",
        ),
        (
            vec!["--layer-height", "NaN"],
            "--layer-height NaN is out of range",
        ),
        (vec!["--cells", "grid:0"], "grid:N takes 1..=250000 cells"),
    ] {
        let (code, err, _) = plan(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
    // the values at the ends of the ranges are accepted
    for args in [
        vec![
            "--size",
            "1",
            "--cells",
            "grid:2x2",
            "--layer-height",
            "0.5",
        ],
        vec![
            "--shells",
            "50",
            "--shell-spacing",
            "0.1",
            "--cells",
            "grid:2x2",
            "--layer-height",
            "10",
        ],
        vec![
            "--base-layers",
            "100",
            "--cells",
            "grid:2x2",
            "--layer-height",
            "10",
        ],
        vec![
            "--repeat",
            "1",
            "--threads",
            "64",
            "--cells",
            "grid:2x2",
            "--layer-height",
            "10",
        ],
    ] {
        let mut all = args.clone();
        all.extend(["--no-gcode", "--json"]);
        let (code, err, _) = plan(&all);
        assert_eq!(code, Some(0), "{args:?}: {err}");
    }
}

#[test]
fn stl_with_a_built_in_solid_or_size_is_refused() {
    for extra in [["--solid", "sphere"], ["--size", "20"]] {
        let mut args = vec!["--stl", "part.stl"];
        args.extend(extra);
        let (code, err, _) = plan(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains("cannot be used with"), "{args:?}: {err}");
        assert!(err.contains(extra[0]), "{args:?}: {err}");
    }
}

#[test]
fn planner_limits_are_bad_input() {
    // the node limit: 40,000 prisms over 300 layers
    let (code, err, _) = plan(&["--cells", "grid:200x200", "--no-gcode"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("more than 10000000 nodes"), "{err}");
    // the layer limit: 1000 mm at 0.01 mm is 100,000 layers
    let (code, err, _) = plan(&["--size", "1000", "--layer-height", "0.01", "--no-gcode"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("layers is too many (at most 20000)"), "{err}");
}

#[test]
fn an_existing_output_is_refused_before_planning() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("metrics.json"), b"mine").unwrap();
    let out_s = out.to_str().unwrap();
    // a case the planner would refuse at its node limit: refused for the
    // existing file first, so the planner never ran
    let t0 = std::time::Instant::now();
    let (code, err, _) = plan(&["--cells", "grid:200x200", "--no-gcode", "-o", out_s]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("metrics.json already exists; use -f to overwrite it"),
        "{err}"
    );
    assert!(!err.contains("nodes"), "{err}");
    assert!(t0.elapsed().as_secs() < 30);
    // nothing else written, no temporary file left
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, ["metrics.json"]);
    assert_eq!(std::fs::read(out.join("metrics.json")).unwrap(), b"mine");
    // a second plan into a finished output is refused the same way; -f
    // replaces it
    let small = ["--cells", "grid:2x2", "--layer-height", "10", "-o", out_s];
    let (code, err, _) = plan(&[&small[..], &["-f"]].concat());
    assert_eq!(code, Some(0), "{err}");
    let (code, err, _) = plan(&small);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("already exists"), "{err}");
    // an output path that is a file is bad input
    let file = dir.path().join("file");
    std::fs::write(&file, b"x").unwrap();
    let (code, err, _) = plan(&["--cells", "grid:2x2", "-o", file.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is not a directory"), "{err}");
}

/// Extruding X/Y moves of a G-code file, `(from, to, layer)`: the layer
/// of its `;LAYER:n` comment, `None` before the first (the prime line).
type Moves = Vec<([f64; 2], [f64; 2], Option<usize>)>;

fn extruding_moves(gcode: &[u8]) -> Moves {
    let mut parser = gcz_gcode::Parser::new();
    let mut state = gcz_gcode::MachineState::new();
    let mut layer = None;
    let mut out = Vec::new();
    for line in gcz_gcode::lines(gcode) {
        if let Some(n) = line.text.strip_prefix(b";LAYER:") {
            layer = std::str::from_utf8(n).ok().and_then(|n| n.parse().ok());
        }
        let toks = parser.parse(line.text);
        if let Some(m) = state.apply(line.text, toks) {
            if m.extrudes && m.moves_xy() {
                out.push(([m.from[0], m.from[1]], [m.to[0], m.to[1]], layer));
            }
        }
    }
    out
}

/// The X/Y box `(min, max)` of the extruding moves of the layers `which`
/// selects.
fn moves_box(moves: &Moves, which: impl Fn(Option<usize>) -> bool) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for (a, b, l) in moves {
        if which(*l) {
            for p in [a, b] {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
    }
    (lo, hi)
}

/// The box of the part: the layers above the first (which has the skirt).
fn part_box(moves: &Moves) -> ([f64; 2], [f64; 2]) {
    moves_box(moves, |l| l.is_some_and(|l| l >= 1))
}

/// Plans into a fresh directory; returns plan.gcode and metrics.json.
fn plan_gcode(args: &[&str]) -> (Vec<u8>, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    let mut all = args.to_vec();
    all.extend(["-o", out.to_str().unwrap()]);
    let (code, err, _) = plan(&all);
    assert_eq!(code, Some(0), "{args:?}: {err}");
    let m = serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    (std::fs::read(out.join("plan.gcode")).unwrap(), m)
}

const LINE_WIDTH: f64 = 0.45;

#[test]
fn the_default_cube_is_centred_on_the_bed_after_a_prime_line() {
    let (g, m) = plan_gcode(&[]);
    let moves = extruding_moves(&g);
    assert!(moves.len() > 1000);
    for (a, b, _) in &moves {
        for p in [a, b] {
            assert!(
                (0.0..=220.0).contains(&p[0]) && (0.0..=220.0).contains(&p[1]),
                "extruding move to {p:?} outside the 220 x 220 mm bed"
            );
        }
    }
    let (lo, hi) = part_box(&moves);
    for k in 0..2 {
        let centre = (lo[k] + hi[k]) / 2.0;
        assert!((centre - 110.0).abs() <= LINE_WIDTH, "{lo:?} {hi:?}");
        assert!((hi[k] - lo[k] - 30.0).abs() <= LINE_WIDTH, "{lo:?} {hi:?}");
    }
    // the skirt: the first layer reaches 3 mm further on every side
    let (lo, hi) = moves_box(&moves, |l| l == Some(0));
    for k in 0..2 {
        assert!((lo[k] - 92.0).abs() <= LINE_WIDTH, "{lo:?}");
        assert!((hi[k] - 128.0).abs() <= LINE_WIDTH, "{hi:?}");
    }
    // the prime line: extrusion before the first layer, along the front edge
    let prime: Vec<_> = moves.iter().filter(|m| m.2.is_none()).collect();
    assert_eq!(prime.len(), 2, "{prime:?}");
    for (a, b, _) in prime {
        assert!(a[1] <= 6.0 && b[1] <= 6.0 && (b[0] - a[0]).abs() >= 50.0);
    }
    let text = String::from_utf8(g).unwrap();
    assert!(text.contains(";PRIME_LINE\n"));
    assert!(text.find(";PRIME_LINE").unwrap() < text.find(";LAYER:0").unwrap());
    assert_eq!(m["placement"]["shift"], serde_json::json!([95.0, 95.0]));
    assert_eq!(m["placement"]["prime_line"], true);
    assert_eq!(m["placement"]["skirt_mm"], 3.0);
}

#[test]
fn offset_places_the_min_corner_and_no_prime_drops_the_prime_line() {
    let small = ["--cells", "grid:4x4", "--layer-height", "1"];
    let (g, m) = plan_gcode(&[&small[..], &["--offset", "10,50"]].concat());
    let (lo, hi) = part_box(&extruding_moves(&g));
    for (k, want) in [10.0, 50.0].into_iter().enumerate() {
        assert!((lo[k] - want).abs() <= LINE_WIDTH, "{lo:?}");
        assert!((hi[k] - want - 30.0).abs() <= LINE_WIDTH, "{hi:?}");
    }
    assert_eq!(m["placement"]["min"], serde_json::json!([10.0, 50.0]));
    assert!(String::from_utf8_lossy(&g).contains(";PRIME_LINE"));
    // --no-prime: no extrusion before the first layer
    let (g, m) = plan_gcode(&[&small[..], &["--no-prime"]].concat());
    let moves = extruding_moves(&g);
    assert!(!moves.is_empty() && moves.iter().all(|m| m.2.is_some()));
    assert!(!String::from_utf8_lossy(&g).contains("PRIME"));
    assert_eq!(m["placement"]["prime_line"], false);
    // --no-skirt: the first layer is the part's box
    let (g, m) = plan_gcode(&[&small[..], &["--no-skirt"]].concat());
    let moves = extruding_moves(&g);
    assert_eq!(moves_box(&moves, |l| l == Some(0)), part_box(&moves));
    assert!(m["placement"]["skirt_mm"].is_null());
    let (g, _) = plan_gcode(&[&small[..], &["--skirt-distance", "10"]].concat());
    let (lo, _) = moves_box(&extruding_moves(&g), |l| l == Some(0));
    assert!((lo[0] - 85.0).abs() <= LINE_WIDTH, "{lo:?}");
    // the bed of a printer config; paths/corners keep the solid's
    // coordinates whatever the placement
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("printer.toml");
    std::fs::write(&cfg, "bed = [300, 200]\nmax_z = 300\n").unwrap();
    let (g, m) = plan_gcode(&[&small[..], &["--config", cfg.to_str().unwrap()]].concat());
    let (lo, hi) = part_box(&extruding_moves(&g));
    assert!(
        ((lo[0] + hi[0]) / 2.0 - 150.0).abs() <= LINE_WIDTH,
        "{lo:?} {hi:?}"
    );
    assert!(
        ((lo[1] + hi[1]) / 2.0 - 100.0).abs() <= LINE_WIDTH,
        "{lo:?} {hi:?}"
    );
    assert_eq!(m["placement"]["bed"], serde_json::json!([300.0, 200.0]));
}

#[test]
fn a_part_off_the_bed_or_too_tall_is_refused() {
    let small = ["--cells", "grid:4x4", "--layer-height", "5"];
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("printer.toml");
    std::fs::write(&cfg, "bed = [100, 100]\n").unwrap();
    let cfg = cfg.to_str().unwrap();
    let out = dir.path().join("plan");
    let out_s = out.to_str().unwrap();
    for (args, want) in [
        (
            vec!["--size", "300"],
            "gcz: the part is 300 mm tall and does not fit under the printer's Z height of 250 mm (--max-z)",
        ),
        (
            vec!["--size", "40", "--max-z", "35"],
            "gcz: the part is 40 mm tall and does not fit under the printer's Z height of 35 mm (--max-z)",
        ),
        (
            vec!["--size", "240", "--max-z", "300"],
            "gcz: the part is 240 x 240 mm (X x Y) and does not fit the 220 x 220 mm bed (--bed)",
        ),
        (
            vec!["--offset", "200,0"],
            "gcz: the part, 30 x 30 mm at --offset 200,0, spans X 200 to 230 and Y 0 to 30 mm, outside the 220 x 220 mm bed (--bed)",
        ),
        (
            vec!["--offset", "-5,10"],
            "gcz: the part, 30 x 30 mm at --offset -5,10, spans X -5 to 25 and Y 10 to 40 mm, outside the 220 x 220 mm bed (--bed)",
        ),
        (
            vec!["--bed", "200x150", "--solid", "holed-block", "--offset", "0,120"],
            "gcz: the part, 65 x 40 mm at --offset 0,120, spans X 0 to 65 and Y 120 to 160 mm, outside the 200 x 150 mm bed (--bed)",
        ),
        (
            vec!["--config", cfg, "--size", "120"],
            "gcz: the part is 120 x 120 mm (X x Y) and does not fit the 100 x 100 mm bed (--bed)",
        ),
        (
            vec!["--offset", "0,0"],
            "gcz: the part at X 0 to 30 and Y 0 to 30 mm comes within 2 mm of the prime line on the bed's front edge (X 10 to 110, Y 5 to 5.4 mm): place it with --offset or leave the prime line out with --no-prime",
        ),
        (
            vec!["--offset", "1,100"],
            "gcz: the skirt 3 mm around the part, X -2 to 34 and Y 97 to 133 mm, is not on the 220 x 220 mm bed (--bed): place the part with --offset or leave the skirt out with --no-skirt",
        ),
        (
            vec!["--skirt-distance", "0.1"],
            "gcz: --skirt-distance 0.1 is out of range: it must be 0.5 to 50 mm",
        ),
        (vec!["--bed", "220"], "gcz: --bed \"220\" is not WxH in mm (e.g. 220x220)"),
        (vec!["--offset", "5"], "gcz: --offset \"5\" is not X,Y in mm (e.g. 10,20)"),
        (
            vec!["--bed", "20x220"],
            "gcz: --bed 20 is out of range: it must be 50 to 10000 mm on each side",
        ),
    ] {
        let mut all = small.to_vec();
        all.extend(&args);
        all.extend(["-o", out_s]);
        let (code, err, _) = plan(&all);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end(), want, "{args:?}");
        assert!(!out.exists(), "{args:?}: output written");
    }
    // at the prime line's corner without the prime line: fits
    let (code, err, _) = plan(
        &[
            &small[..],
            &["--offset", "0,0", "--no-prime", "--no-skirt", "-o", out_s],
        ]
        .concat(),
    );
    assert_eq!(code, Some(0), "{err}");
}
