//! `gcz encode --level` / `-1` / `-9`, the level `gcz info` reads back, and
//! `gcz bench`'s frontier (table, JSON, SVG) on a small directory.

mod common;

use common::{assert_ok, run, testdata};

fn info_json(gcz: &std::path::Path) -> serde_json::Value {
    let o = run(&["info", "--json", gcz.to_str().unwrap()]);
    assert_ok(&o);
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn each_level_round_trips_and_is_named_by_info() {
    let dir = tempfile::tempdir().unwrap();
    let src = testdata("prusa_box10_grid.gcode");
    let data = std::fs::read(&src).unwrap();
    let mut sizes = Vec::new();
    for (name, args) in [
        ("fast", &["-1"][..]),
        ("fast", &["--level", "fast"][..]),
        ("default", &[][..]),
        ("default", &["--level", "default"][..]),
        ("max", &["-9"][..]),
        ("max", &["--level", "max"][..]),
        ("embedded", &["--profile", "embedded"][..]),
        ("verbatim", &["--verbatim"][..]),
    ] {
        let gcz = dir.path().join("x.gcz");
        common::encode(&src, &gcz, args);
        let back = dir.path().join("x.gcode");
        assert_ok(&run(&[
            "decode",
            "-q",
            "-f",
            gcz.to_str().unwrap(),
            "-o",
            back.to_str().unwrap(),
        ]));
        assert!(std::fs::read(&back).unwrap() == data, "{args:?}");
        let info = info_json(&gcz);
        assert_eq!(info["level"], name, "{args:?}");
        let text = run(&["info", gcz.to_str().unwrap()]);
        assert!(
            String::from_utf8_lossy(&text.stdout).contains(&format!("level:      {name}")),
            "{args:?}"
        );
        sizes.push((name, std::fs::metadata(&gcz).unwrap().len()));
    }
    let size = |n: &str| sizes.iter().find(|(m, _)| *m == n).unwrap().1;
    assert!(size("fast") > size("default"), "{sizes:?}");
    assert!(size("max") <= size("default"), "{sizes:?}");
}

#[test]
fn a_level_with_the_embedded_profile_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let src = testdata("prusa_box10_grid.gcode");
    let out = dir.path().join("x.gcz");
    for lv in [&["-1"][..], &["--level", "max"][..]] {
        let mut args = vec!["encode", "-q", "--profile", "embedded"];
        args.extend_from_slice(lv);
        args.extend_from_slice(&[src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{lv:?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("--profile embedded"));
        assert!(!out.exists());
    }
    // Two levels at once: clap's usage error (exit 2).
    let o = run(&["encode", "-1", "-9", src.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bench_writes_the_frontier_as_a_table_json_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    let files = dir.path().join("files");
    std::fs::create_dir(&files).unwrap();
    for f in ["prusa_box10_grid.gcode", "prusa_torus_gyroid.gcode"] {
        std::fs::copy(testdata(f), files.join(f)).unwrap();
    }
    let (json, svg) = (dir.path().join("b.json"), dir.path().join("b.svg"));
    // gzip and xz must be installed (.ci/run installs them where they are
    // missing; without them --only is refused and the test fails); the
    // reference is xz -9e.
    let o = run(&[
        "bench",
        "--min-time",
        "0",
        "--only",
        "gcz fast,gcz default,gzip -9,xz -9e",
        "--json",
        json.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
        files.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("| prusa_box10_grid.gcode |"), "{table}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let methods: Vec<&str> = v["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert_eq!(methods, ["gcz fast", "gcz default", "gzip -9", "xz -9e"]);
    let files_v = v["files"].as_array().unwrap();
    assert_eq!(files_v.len(), 2);
    // The sizes are the files' sizes: gcz's match a direct encode.
    let box_ = files_v
        .iter()
        .find(|f| f["file"] == "prusa_box10_grid.gcode")
        .unwrap();
    let direct = dir.path().join("direct.gcz");
    common::encode(&testdata("prusa_box10_grid.gcode"), &direct, &["-T", "1"]);
    assert_eq!(
        box_["runs"][1]["size"].as_u64().unwrap(),
        std::fs::metadata(&direct).unwrap().len()
    );
    // xz -9e against itself is 1; the medians are those of the per-file numbers.
    let front = v["frontier"].as_array().unwrap();
    assert_eq!(front[3]["method"], "xz -9e");
    assert_eq!(front[3]["median_ratio_xz"].as_f64().unwrap(), 1.0);
    let ratio = |f: &serde_json::Value, m: usize| {
        f["runs"][m]["size"].as_f64().unwrap() / f["runs"][3]["size"].as_f64().unwrap()
    };
    let want = (ratio(&files_v[0], 1) + ratio(&files_v[1], 1)) / 2.0;
    let got = front[1]["median_ratio_xz"].as_f64().unwrap();
    assert!((got - want).abs() < 1e-9, "{got} {want}");
    for f in front {
        assert!(f["median_decode_mb_s"].as_f64().unwrap() > 0.0, "{f}");
    }
    // --replot draws the same chart from the JSON alone.
    let again = dir.path().join("again.svg");
    assert_ok(&run(&[
        "bench",
        "--replot",
        json.to_str().unwrap(),
        "--svg",
        again.to_str().unwrap(),
    ]));
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(std::fs::read_to_string(&again).unwrap(), svg);
    let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    assert_eq!(
        doc.descendants()
            .filter(|n| n.has_tag_name("circle"))
            .count(),
        4
    );
}

#[test]
fn bench_refuses_unknown_methods_and_missing_paths() {
    let o = run(&[
        "bench",
        "--only",
        "lz77 -9",
        testdata("prusa_box10_grid.gcode").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("lz77 -9"));
    let o = run(&["bench", "/nonexistent/dir"]);
    assert_eq!(o.status.code(), Some(2));
    let dir = tempfile::tempdir().unwrap();
    let (bad, svg) = (dir.path().join("bad.json"), dir.path().join("x.svg"));
    std::fs::write(&bad, "{\"not\": \"a report\"}").unwrap();
    let o = run(&[
        "bench",
        "--replot",
        bad.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a gcz bench --json report"));
    assert!(!svg.exists());
}
