//! End-to-end tests of `gcz` on Prusa binary G-code: `encode` of a
//! `.bgcode` and `decode` back byte for byte, `decode --to gcode` and
//! `convert` against libbgcode's binary-to-ascii outputs (made by
//! `tests/bgcode/make.sh`; the corpus's reference for `mini_cube_b`),
//! damaged inputs stored as bytes, and `info`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn gcz() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gcz"))
}

fn run(args: &[&str]) -> (bool, Vec<u8>, String) {
    let o = gcz().args(args).output().unwrap();
    (
        o.status.success(),
        o.stdout,
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn files() -> Vec<(PathBuf, PathBuf)> {
    let dir = gcz_testkit::workspace().join("testdata/bgcode");
    let mut v: Vec<(PathBuf, PathBuf)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bgcode"))
        .map(|p| {
            let a = p.with_extension("ascii.gcode");
            (p, a)
        })
        .collect();
    v.sort();
    assert!(v.len() >= 4);
    if let Some(p) = gcz_testkit::corpus_file(
        "bgcode_cli",
        "public/prusa3d__libbgcode/tests_data_mini_cube_b.bgcode",
    ) {
        let r = p.with_file_name("tests_data_mini_cube_b_ref.gcode");
        v.push((p, r));
    }
    v
}

fn os(p: &Path) -> &str {
    p.to_str().expect("UTF-8 test paths")
}

#[test]
fn bgcode_round_trips_byte_for_byte_and_converts_as_libbgcode() {
    let tmp = tempfile::tempdir().unwrap();
    for (src, ascii) in files() {
        let name = src.file_name().unwrap();
        let b = tmp.path().join(name);
        std::fs::copy(&src, &b).unwrap();
        let (ok, _, err) = run(&["encode", os(&b)]);
        assert!(ok, "{err}");
        assert!(
            err.contains("every block rebuilds from its content"),
            "{err}"
        );
        let gz = PathBuf::from(format!("{}.gcz", b.display()));
        let orig = std::fs::read(&src).unwrap();
        let gz_len = std::fs::metadata(&gz).unwrap().len();
        // Smaller than the .bgcode; over twice for all but the 4 KB hex nut,
        // whose slicer configuration (2.3 KB deflated) is most of it.
        let factor = if orig.len() > 10_000 { 2 } else { 1 };
        assert!(
            gz_len * factor < orig.len() as u64,
            "{}: {gz_len} vs {}",
            src.display(),
            orig.len()
        );
        // decode: the .bgcode, byte for byte
        let (ok, out, err) = run(&["decode", os(&gz), "-o", "-"]);
        assert!(ok, "{err}");
        assert!(out == orig, "{}: decode differs", src.display());
        let (ok, _, err) = run(&["verify", os(&gz)]);
        assert!(ok, "{err}");
        // --to gcode and convert: libbgcode's binary-to-ascii
        let want = std::fs::read(&ascii).unwrap();
        let (ok, out, err) = run(&["decode", "--to", "gcode", os(&gz), "-o", "-"]);
        assert!(ok, "{err}");
        assert!(
            out == want,
            "{}: --to gcode differs from libbgcode",
            src.display()
        );
        let g = tmp.path().join("out.gcode");
        let (ok, _, err) = run(&["convert", os(&b), "-o", os(&g), "-f"]);
        assert!(ok, "{err}");
        assert!(
            std::fs::read(&g).unwrap() == want,
            "{}: convert differs from libbgcode",
            src.display()
        );
        // cat gives the G-code text
        let (ok, out, err) = run(&["cat", os(&gz)]);
        assert!(ok, "{err}");
        assert!(out.windows(3).any(|w| w == b"G1 "), "{}", src.display());
        // info shows the bgcode blocks and metadata
        let (ok, out, err) = run(&["info", os(&gz)]);
        assert!(ok, "{err}");
        let info = String::from_utf8_lossy(&out);
        assert!(info.contains("bgcode:"), "{info}");
        assert!(info.contains("heatshrink 12/4"), "{info}");
        assert!(info.contains("estimated printing time"), "{info}");
    }
}

#[test]
fn damaged_bgcode_is_stored_as_bytes_with_a_note() {
    let tmp = tempfile::tempdir().unwrap();
    let src = gcz_testkit::workspace().join("testdata/bgcode/prusa_hexnut_relE.bgcode");
    let good = std::fs::read(&src).unwrap();
    let mut crc = good.clone();
    let n = crc.len();
    crc[n - 10] ^= 0x40; // inside the last block: its CRC32 no longer matches
    let cases: [(&str, Vec<u8>, &str); 2] = [
        ("crc.bgcode", crc, "CRC32 mismatch"),
        ("cut.bgcode", good[..n - 100].to_vec(), "is truncated"),
    ];
    for (name, bytes, why) in cases {
        let p = tmp.path().join(name);
        std::fs::write(&p, &bytes).unwrap();
        let (ok, _, err) = run(&["encode", os(&p)]);
        assert!(ok, "{err}");
        assert!(
            err.contains("stored as bytes") && err.contains(why),
            "{name}: {err}"
        );
        let gz = PathBuf::from(format!("{}.gcz", p.display()));
        let (ok, out, err) = run(&["decode", os(&gz), "-o", "-"]);
        assert!(ok, "{err}");
        assert!(out == bytes, "{name}: not given back as it was");
        // not made from a .bgcode: --to gcode refuses (exit 2)
        let o = gcz()
            .args(["decode", "--to", "gcode"])
            .arg(&gz)
            .args(["-o", "-"])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{name}");
        // convert names the damage (exit 2)
        let o = gcz()
            .arg("convert")
            .arg(&p)
            .args(["-o", "-"])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{name}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(why), "{name}");
    }
}

#[test]
fn a_gcz_of_a_bgcode_is_version_3_and_damage_to_its_skeleton_is_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let src = gcz_testkit::workspace().join("testdata/bgcode/prusa_hexnut_relE.bgcode");
    let p = tmp.path().join("a.bgcode");
    std::fs::copy(&src, &p).unwrap();
    assert!(gcz()
        .arg("encode")
        .arg("-q")
        .arg(&p)
        .status()
        .unwrap()
        .success());
    let gz = tmp.path().join("a.bgcode.gcz");
    let mut b = std::fs::read(&gz).unwrap();
    // version 3: decoders that predate it refuse the file by version
    assert_eq!(&b[8..10], &[3, 0]);
    assert_eq!(&b[32..36], b"GCZS");
    b[40] ^= 1; // inside the skeleton section
    let bad = tmp.path().join("bad.gcz");
    std::fs::write(&bad, &b).unwrap();
    let o = gcz()
        .arg("decode")
        .arg(&bad)
        .args(["-o", "-"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("bgcode skeleton"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn gcode_converts_to_a_bgcode_and_back() {
    let tmp = tempfile::tempdir().unwrap();
    let src = gcz_testkit::workspace().join("testdata/prusa_box10_grid.gcode");
    let b = tmp.path().join("box.bgcode");
    let (ok, _, err) = run(&["convert", os(&src), "-o", os(&b)]);
    assert!(ok, "{err}");
    let bytes = std::fs::read(&b).unwrap();
    assert_eq!(&bytes[..4], b"GCDE");
    // gcz reads back what it wrote, and every block of it rebuilds
    let (ok, _, err) = run(&["encode", os(&b)]);
    assert!(ok && err.contains("every block rebuilds"), "{err}");
    let g = tmp.path().join("box.gcode");
    let (ok, _, err) = run(&["convert", os(&b), "-o", os(&g)]);
    assert!(ok, "{err}");
    let back = std::fs::read_to_string(&g).unwrap();
    assert!(back.contains("G1 X96.039 Y96.039"), "moves kept");
    assert!(
        back.contains("; estimated printing time (normal mode) = 12m 5s"),
        "print metadata kept"
    );
    assert!(
        back.contains("; prusaslicer_config = begin"),
        "slicer metadata kept"
    );
}

#[test]
fn salvage_of_a_bgcode_gcz_gives_its_text_and_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let src = gcz_testkit::workspace().join("testdata/bgcode/prusa_torus_gyroid.bgcode");
    let p = tmp.path().join("t.bgcode");
    std::fs::copy(&src, &p).unwrap();
    assert!(gcz()
        .arg("encode")
        .arg("-q")
        .arg(&p)
        .status()
        .unwrap()
        .success());
    let gz = tmp.path().join("t.bgcode.gcz");
    let text = gcz().arg("cat").arg(&gz).output().unwrap().stdout;
    let o = gcz()
        .args(["decode", "--salvage"])
        .arg(&gz)
        .args(["-o", "-"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(o.stdout, text);
    assert!(String::from_utf8_lossy(&o.stderr).contains("its G-code text, not the .bgcode"));
}
