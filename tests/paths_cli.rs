//! End-to-end tests of `gcz to-paths` and `gcz from-paths` (the binary).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn gcz() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gcz"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    gcz().args(args).output().expect("gcz runs")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// paths/corners -> G-code -> paths/corners through the binary.
fn through_gcode(dir: &Path, tmp: &Path, extra: &[&str]) -> (Vec<u8>, Vec<u8>) {
    let g = tmp.join("out.gcode");
    let mut args = vec!["from-paths", s(dir), "-o", s(&g), "-f"];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "from-paths: {}", stderr(&o));
    let back = tmp.join("back");
    let o = run(&["to-paths", s(&g), "-o", s(&back), "-f", "-q"]);
    assert!(o.status.success(), "to-paths: {}", stderr(&o));
    (
        read(&back.join("paths.txt")),
        read(&back.join("corners.txt")),
    )
}

#[test]
fn thesis_examples_round_trip_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    for ex in ["two_layers", "five_layers_2_5d"] {
        let dir = root().join("testdata/thesis").join(ex);
        let want = (read(&dir.join("paths.txt")), read(&dir.join("corners.txt")));
        for extra in [
            &[][..],
            &["--relative-e", "--z-hop", "0.4"][..],
            &["--retract-length", "0"][..],
        ] {
            assert_eq!(
                through_gcode(&dir, tmp.path(), extra),
                want,
                "{ex} {extra:?}"
            );
        }
    }
}

#[test]
fn gcode_round_trip_keeps_the_files() {
    // G-code -> paths -> G-code -> paths: the second conversion gives the
    // same files as the first (the geometry itself is compared move by move
    // in crates/paths/tests/roundtrip.rs).
    let tmp = tempfile::tempdir().unwrap();
    for f in [
        "prusa_box10_grid.gcode",
        "slic3r_pyramid.gcode",
        "prusa_hexnut_relE.gcode",
    ] {
        let src = root().join("testdata").join(f);
        let a = tmp.path().join("a");
        let o = run(&["to-paths", s(&src), "-o", s(&a), "-f"]);
        assert!(o.status.success(), "{f}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("layers") && e.contains("retractions"), "{e}");
        let want = (read(&a.join("paths.txt")), read(&a.join("corners.txt")));
        assert_eq!(through_gcode(&a, tmp.path(), &[]), want, "{f}");
    }
}

#[test]
fn stdin_and_stdout() {
    let tmp = tempfile::tempdir().unwrap();
    let src = read(&root().join("testdata/prusa_box10_grid.gcode"));
    let mut child = gcz()
        .args(["to-paths", "-", "-o", s(&tmp.path().join("d")), "-q"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child.stdin.take().unwrap().write_all(&src).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["from-paths", s(&tmp.path().join("d")), "-o", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = String::from_utf8(o.stdout.clone()).unwrap();
    assert!(g.contains(";LAYER:0\n") && g.contains("M109 S210") && g.contains("\nM84"));
    let e = stderr(&o);
    assert!(
        e.contains("from-paths") && e.contains("edges") && e.contains("mm of filament"),
        "{e}"
    );
}

#[test]
fn bad_input_exit_2_and_nothing_written() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    // Spiral vase without --flatten.
    let vase = root().join("testdata/prusa_cylinder_vase.gcode");
    let out = t.join("vase");
    let o = run(&["to-paths", s(&vase), "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--flatten"), "{}", stderr(&o));
    assert!(!out.exists());
    let o = run(&["to-paths", s(&vase), "-o", s(&out), "--flatten", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));

    // Binary G-code.
    let bg = t.join("x.bgcode");
    std::fs::write(&bg, b"GCDE\x01\x00\x00\x00\x01\x00").unwrap();
    let o = run(&["to-paths", s(&bg), "-o", s(&t.join("bg"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("binary G-code"), "{}", stderr(&o));

    // A node used in paths.txt but absent in corners.txt.
    let d = t.join("bad");
    std::fs::create_dir(&d).unwrap();
    std::fs::write(d.join("paths.txt"), "0 1\n0 2\n").unwrap();
    std::fs::write(d.join("corners.txt"), "0,0 1,1 0.2\n0,0 1,1 x 0.4\n").unwrap();
    let g = t.join("bad.gcode");
    let o = run(&["from-paths", s(&d), "-o", s(&g)]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("paths.txt line 2, token 2 `2`: node 2 is used here but corners.txt line 2 gives it as x"), "{e}");
    assert!(!g.exists());
    // Line-count mismatch.
    std::fs::write(d.join("corners.txt"), "0,0 1,1 0.2\n").unwrap();
    let o = run(&["from-paths", s(&d), "-o", s(&g)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("paths.txt has 2 lines but corners.txt has 1"));

    // Bad settings.
    let dir = root().join("testdata/thesis/two_layers");
    let cfg = t.join("p.toml");
    std::fs::write(&cfg, "nozzle_temperature = 200\n").unwrap();
    let o = run(&["from-paths", s(&dir), "-o", s(&g), "--config", s(&cfg)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nozzle_temperature"), "{}", stderr(&o));
    let o = run(&["from-paths", s(&dir), "-o", s(&g), "--line-width", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("line_width"));
    assert!(!g.exists());
}

#[test]
fn existing_outputs_need_force() {
    let tmp = tempfile::tempdir().unwrap();
    let src = root().join("testdata/slic3r_pyramid.gcode");
    let d = tmp.path().join("d");
    assert!(run(&["to-paths", s(&src), "-o", s(&d), "-q"])
        .status
        .success());
    let o = run(&["to-paths", s(&src), "-o", s(&d), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("-f"));
    assert!(run(&["to-paths", s(&src), "-o", s(&d), "-q", "-f"])
        .status
        .success());
}

#[test]
fn config_file_and_flags() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let cfg = t.join("p.toml");
    std::fs::write(&cfg, "nozzle_temp = 230\nrelative_e = true\nbed_temp = 0\n").unwrap();
    let dir = root().join("testdata/thesis/two_layers");
    let o = run(&[
        "from-paths",
        s(&dir),
        "-o",
        "-",
        "--config",
        s(&cfg),
        "--nozzle-temp",
        "215",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = String::from_utf8(o.stdout).unwrap();
    assert!(
        g.contains("M109 S215") && g.contains("M83") && !g.contains("M190"),
        "{g}"
    );
    // --print-config shows what is in effect, and reads back.
    let o = run(&[
        "from-paths",
        "--print-config",
        "--config",
        s(&cfg),
        "--absolute-e",
    ]);
    assert!(o.status.success());
    let shown = String::from_utf8(o.stdout).unwrap();
    assert!(
        shown.contains("nozzle_temp = 230") && shown.contains("relative_e = false"),
        "{shown}"
    );
    std::fs::write(&cfg, &shown).unwrap();
    let o = run(&["from-paths", s(&dir), "-o", "-", "--config", s(&cfg)]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn help_has_examples() {
    for sub in ["to-paths", "from-paths"] {
        let o = run(&[sub, "--help"]);
        assert!(o.status.success());
        let h = String::from_utf8(o.stdout).unwrap();
        assert!(
            h.contains("Examples:") && h.contains(&format!("gcz {sub}")),
            "{h}"
        );
    }
}

/// Every file of ../shared/corpus converts or is refused with a clear
/// message (exit 2, never a panic); refused non-planar/arc files convert
/// with the flag the message names; every conversion is printable by
/// from-paths and converts back to the same files. In a debug build only
/// files under 3 MB are run (set GCZ_CORPUS_ALL=1, or test in release, for
/// all). Skips when the corpus is absent.
#[test]
fn corpus_converts_or_refuses_clearly() {
    let Some(corpus) = gcz_testkit::corpus("corpus_converts_or_refuses_clearly") else {
        return;
    };
    let all = !cfg!(debug_assertions) || std::env::var_os("GCZ_CORPUS_ALL").is_some();
    let mut files = Vec::new();
    let mut stack = vec![corpus];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if matches!(
                p.extension().and_then(|x| x.to_str()),
                Some("gcode" | "nc" | "gco" | "bgcode")
            ) {
                files.push(p);
            }
        }
    }
    files.sort();
    let tmp = tempfile::tempdir().unwrap();
    let (mut converted, mut refused, mut skipped) = (0, 0, 0);
    for (i, f) in files.iter().enumerate() {
        if !all && std::fs::metadata(f).unwrap().len() >= 3 << 20 {
            skipped += 1;
            continue;
        }
        let out = tmp.path().join(format!("{i}"));
        let o = run(&["to-paths", s(f), "-o", s(&out), "-q"]);
        let e = stderr(&o);
        let mut flagged = None;
        match o.status.code() {
            Some(0) => converted += 1,
            Some(2) => {
                refused += 1;
                assert!(
                    e.starts_with("gcz: ") && e.lines().count() == 1,
                    "{}: {e}",
                    f.display()
                );
                assert!(!e.contains("panicked"), "{}: {e}", f.display());
                assert!(!out.join("paths.txt").exists());
                if f.extension().is_some_and(|x| x == "bgcode") {
                    assert!(e.contains("binary G-code"), "{e}");
                }
                for flag in ["--flatten", "--linearize-arcs"] {
                    if e.contains(flag) {
                        flagged = Some(flag);
                    }
                }
            }
            c => panic!("{}: exit {c:?}: {e}", f.display()),
        }
        if let Some(flag) = flagged {
            let o = run(&["to-paths", s(f), "-o", s(&out), "-q", flag]);
            assert!(o.status.success(), "{} {flag}: {}", f.display(), stderr(&o));
        }
        if out.join("paths.txt").exists() {
            let want = (read(&out.join("paths.txt")), read(&out.join("corners.txt")));
            let back = tmp.path().join(format!("{i}.back"));
            std::fs::create_dir(&back).unwrap();
            assert_eq!(through_gcode(&out, &back, &[]), want, "{}", f.display());
        }
    }
    eprintln!(
        "corpus: {converted} converted, {refused} refused, {skipped} skipped (>= 3 MB, debug build)"
    );
    assert!(converted > 0);
}

/// Issue 20: a Cura file sliced for the Prusa i3 MK3 (intro line after
/// `G28 W` / `G80`, no Z) converts both ways through the binary; the intro
/// line is dropped and counted on stderr, and nothing is at z 0.
#[test]
fn mk3_intro_line_without_z_converts_both_ways() {
    let tmp = tempfile::tempdir().unwrap();
    let src = root().join("testdata/paths/cura_prusa_i3_mk3.gcode");
    let a = tmp.path().join("a");
    let o = run(&["to-paths", s(&src), "-o", s(&a)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(", 2 purge moves (start-code extrusion before Z is set, at z <= 0, or descending before the first layer)"),
        "{e}"
    );
    assert!(e.contains("2 layers (1 written as 2.5D lines)"), "{e}");
    let want = (read(&a.join("paths.txt")), read(&a.join("corners.txt")));
    assert_eq!(
        (&want.0[..], &want.1[..]),
        (
            &b"0 1 2 3 0 G 4 5\n\n"[..],
            &b"10,10 20,10 20,20 10,20 30,30 35,30 0.2\n0.4\n"[..]
        )
    );
    // from-paths accepts it, and its G-code converts back to the same files.
    for extra in [&[][..], &["--relative-e", "--z-hop", "0.4"][..]] {
        assert_eq!(through_gcode(&a, tmp.path(), extra), want, "{extra:?}");
    }
    // A file whose only extrusion is such an intro line: exit 2, one
    // sentence, nothing written.
    let only = tmp.path().join("only.gcode");
    std::fs::write(&only, "G28 W\nG80\nG92 E0\nG1 Y-3.0 F1000\nG1 X60.0 E9.0\n").unwrap();
    let out = tmp.path().join("only");
    let o = run(&["to-paths", s(&only), "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.starts_with("gcz: ") && e.lines().count() == 1 && e.contains("before any Z is set"),
        "{e}"
    );
    assert!(!e.contains("panicked") && !out.exists(), "{e}");
}

/// The filament `gcz from-paths` reports on stderr, mm.
fn filament_mm(err: &str) -> f64 {
    let i = err.find(" mm of filament").expect("a summary line");
    let head = &err[..i];
    head[head.rfind(' ').unwrap() + 1..].parse().unwrap()
}

#[test]
fn a_doubled_plan_prints_at_half_volume_unless_told() {
    let tmp = tempfile::tempdir().unwrap();
    let plan = tmp.path().join("plan");
    // the bare lattice at the cube's own coordinates: plan.gcode is what
    // from-paths makes of the plan's own paths.txt at half volume
    let o = run(&[
        "plan",
        "--size",
        "10",
        "--cells",
        "grid:3x3",
        "--layer-height",
        "1",
        "--lattice",
        "--offset",
        "0,0",
        "--no-prime",
        "--no-skirt",
        "-o",
        s(&plan),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = tmp.path().join("g.gcode");
    let o = run(&["from-paths", s(&plan), "-o", s(&g)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("every edge is printed twice") && err.contains("--extrusion-multiplier 0.5"),
        "{err}"
    );
    assert_eq!(read(&g), read(&plan.join("plan.gcode")));
    let half = filament_mm(&err);
    // told otherwise, by the flag or the config file: full volume, no note
    let conf = tmp.path().join("p.toml");
    std::fs::write(&conf, "extrusion_multiplier = 1.0\n").unwrap();
    for extra in [
        vec!["--extrusion-multiplier", "1"],
        vec!["--config", s(&conf)],
    ] {
        let mut args = vec!["from-paths", s(&plan), "-o", s(&g), "-f"];
        args.extend(extra.iter());
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let err = stderr(&o);
        assert!(!err.contains("twice"), "{extra:?}: {err}");
        let full = filament_mm(&err);
        assert!(
            (full / half - 2.0).abs() < 0.02,
            "{extra:?}: {full} vs {half}"
        );
    }
    // a slicer's file, converted: most edges once, no note, full volume
    let sliced = tmp.path().join("sliced");
    let o = run(&[
        "to-paths",
        s(&root().join("testdata/prusa_box10_grid.gcode")),
        "-o",
        s(&sliced),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["from-paths", s(&sliced), "-o", s(&g), "-f"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("twice"), "{}", stderr(&o));
}
