//! Real `.bgcode` files: PrusaSlicer's defaults through libbgcode
//! (`testdata/bgcode/`, made by `tests/bgcode/make.sh`) and the corpus's
//! `mini_cube_b.bgcode` from libbgcode's tests, with libbgcode's own
//! binary-to-ascii outputs (`*.ascii.gcode`, and the corpus's reference).

use gcz_bgcode::{ascii::to_ascii, parse, rebuild, split};
use std::path::PathBuf;

fn testdata() -> Vec<PathBuf> {
    let dir = gcz_testkit::workspace().join("testdata/bgcode");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bgcode"))
        .collect();
    v.sort();
    assert!(v.len() >= 4, "testdata/bgcode has {} files", v.len());
    v
}

fn check(path: &PathBuf, ascii_ref: Option<PathBuf>) {
    let bytes = std::fs::read(path).unwrap();
    let file = parse(&bytes).unwrap();
    let (sk, text) = split(&bytes).unwrap();
    let r = sk.report();
    eprintln!("{}: {} blocks, {r:?}", path.display(), file.blocks.len());
    assert_eq!(rebuild(&sk, &text).unwrap(), bytes, "{}", path.display());
    // PrusaSlicer's defaults: every G-code block comes back from its text.
    assert_eq!(r.gcode_kept, 0, "{}", path.display());
    let sk2 = gcz_bgcode::Skeleton::from_bytes(&sk.to_bytes()).unwrap();
    assert_eq!(sk2, sk);
    if let Some(a) = ascii_ref {
        let want = std::fs::read(&a).unwrap();
        let got = to_ascii(&sk, &text).unwrap();
        if got != want {
            let at = got
                .iter()
                .zip(&want)
                .position(|(a, b)| a != b)
                .unwrap_or(got.len().min(want.len()));
            panic!(
                "{}: binary-to-ascii differs from libbgcode's at byte {at}: {:?} vs {:?}",
                path.display(),
                String::from_utf8_lossy(&got[at.saturating_sub(40)..(at + 40).min(got.len())]),
                String::from_utf8_lossy(&want[at.saturating_sub(40)..(at + 40).min(want.len())])
            );
        }
    }
}

#[test]
fn testdata_files_round_trip_and_convert_as_libbgcode() {
    for p in testdata() {
        let a = p.with_extension("ascii.gcode");
        check(&p, Some(a));
    }
}

#[test]
fn corpus_mini_cube_round_trips_and_converts_as_libbgcode() {
    let Some(p) = gcz_testkit::corpus_file(
        "mini_cube_b",
        "public/prusa3d__libbgcode/tests_data_mini_cube_b.bgcode",
    ) else {
        return;
    };
    let r = p.with_file_name("tests_data_mini_cube_b_ref.gcode");
    check(&p, Some(r));
}
