//! What `to-paths` writes, `from-paths` accepts (issue 20), on real files:
//! for every file of `testdata/` and of the shared corpus that converts,
//! the paths/corners read back as written, every node with coordinates is
//! on the path (so the known limit of the format's G-code, that nodes no
//! path visits come back as `x`, cannot arise), the G-code writer accepts
//! the model, and its G-code converts back to the same bytes.
//!
//! Files refused with a message naming `--flatten` or `--linearize-arcs`
//! are checked again with that flag. The corpus test runs **every** file,
//! also in the debug test build (about 70 MB of G-code; see the runtime it
//! prints); it skips when the corpus is absent, and fails then under
//! `GCZ_REQUIRE_CORPUS=1` (gcz-testkit).

use gcz_paths::{
    gcode_to_paths, ConvertError, ConvertOptions, ConvertReport, GcodeWriter, PathFile,
    PrintSettings, Step,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn testdata() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../testdata")
}

/// The property on one input: `Ok(report)` when it converts and agrees,
/// `Err` when to-paths refuses it; a panic naming `what` when it converts
/// but the two commands disagree.
fn agree(
    what: &str,
    src: &[u8],
    opts: &ConvertOptions,
    settings: &[PrintSettings],
) -> Result<ConvertReport, ConvertError> {
    let (pf, report) = gcode_to_paths(src, opts)?;
    let (p, c) = pf
        .write()
        .unwrap_or_else(|e| panic!("{what}: to-paths made a model it cannot write: {e}"));
    // from-paths reads the files, not the model in memory.
    let read = PathFile::read(&p, &c)
        .unwrap_or_else(|e| panic!("{what}: to-paths output does not read back: {e}"));
    assert_eq!(read, pf, "{what}: read back differs");
    for (i, l) in read.layers.iter().enumerate() {
        let g = &l.geometry;
        let mut on_path = vec![false; g.nodes.len()];
        for s in &g.path {
            if let Step::Node(n) = s {
                on_path[*n as usize] = true;
            }
        }
        for (n, p) in g.nodes.iter().enumerate() {
            assert!(
                p.is_none() || on_path[n],
                "{what}: layer {} node {n} has coordinates but is not on the path",
                i + 1
            );
        }
    }
    for s in settings {
        let g = GcodeWriter::new(s.clone())
            .unwrap()
            .write(&read)
            .unwrap_or_else(|e| {
                panic!("{what}: from-paths refuses what to-paths wrote: {e} ({s:?})")
            });
        let (back, _) = gcode_to_paths(&g, &ConvertOptions::default())
            .unwrap_or_else(|e| panic!("{what}: from-paths' G-code does not convert: {e}"));
        let (p2, c2) = back.write().unwrap();
        if (&p2, &c2) != (&p, &c) {
            let line = |a: &[u8], b: &[u8]| {
                let n = a
                    .split(|&x| x == b'\n')
                    .zip(b.split(|&x| x == b'\n'))
                    .take_while(|(x, y)| x == y)
                    .count();
                n + 1
            };
            panic!(
                "{what}: back through from-paths ({s:?}) gives other files: paths.txt from line {}, corners.txt from line {}",
                line(&p, &p2),
                line(&c, &c2)
            );
        }
    }
    Ok(report)
}

/// The flag a refusal names, if any.
fn flagged(e: &ConvertError) -> Option<ConvertOptions> {
    let d = ConvertOptions::default();
    match e {
        ConvertError::NonPlanar { .. } => Some(ConvertOptions { flatten: true, ..d }),
        ConvertError::Arc { .. } => Some(ConvertOptions {
            linearize_arcs: true,
            ..d
        }),
        _ => None,
    }
}

#[derive(Default)]
struct Tally {
    converted: usize,
    with_flag: usize,
    refused: Vec<String>,
    purge_files: Vec<(String, u64)>,
}

fn check_file(path: &Path, settings: &[PrintSettings], t: &mut Tally) {
    let what = path.display().to_string();
    let src = std::fs::read(path).unwrap();
    let mut opts = ConvertOptions::default();
    let mut r = agree(&what, &src, &opts, settings);
    if let Err(e) = &r {
        if let Some(o) = flagged(e) {
            opts = o;
            r = agree(&what, &src, &opts, settings);
            assert!(r.is_ok(), "{what}: refused also with the flag: {r:?}");
            t.with_flag += 1;
        }
    }
    match r {
        Ok(rep) => {
            t.converted += 1;
            if rep.purge_moves > 0 {
                t.purge_files.push((what, rep.purge_moves));
            }
        }
        Err(e) => {
            // A refusal is one sentence, never a disguised internal error.
            assert!(
                !matches!(e, ConvertError::Internal(_) | ConvertError::Io(_)),
                "{what}: {e}"
            );
            t.refused.push(format!("{what}: {e}"));
        }
    }
}

fn gcode_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if matches!(
                p.extension().and_then(|x| x.to_str()),
                Some("gcode" | "gco" | "nc" | "bgcode")
            ) {
                files.push(p);
            }
        }
    }
    files.sort();
    files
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
            ..d
        },
    ]
}

#[test]
fn testdata_to_paths_output_is_accepted_and_converts_back() {
    let mut t = Tally::default();
    let files = gcode_files(&testdata());
    for f in &files {
        check_file(f, &settings_variants(), &mut t);
    }
    eprintln!(
        "testdata: {} files, {} convert ({} with --flatten/--linearize-arcs), {} refused: {:#?}; purge moves dropped in {:?}",
        files.len(),
        t.converted,
        t.with_flag,
        t.refused.len(),
        t.refused,
        t.purge_files
    );
    // The start sequences of testdata/paths/ all convert.
    assert!(t.refused.iter().all(|r| !r.contains("testdata/paths/")));
    assert!(t.converted >= 10, "{}", t.converted);
}

#[test]
fn corpus_to_paths_output_is_accepted_and_converts_back() {
    let Some(corpus) = gcz_testkit::corpus("corpus_to_paths_output_is_accepted_and_converts_back")
    else {
        return;
    };
    let start = Instant::now();
    let mut t = Tally::default();
    let files = gcode_files(&corpus);
    for f in &files {
        check_file(f, &[PrintSettings::default()], &mut t);
    }
    eprintln!(
        "corpus: {} files, {} convert ({} with --flatten/--linearize-arcs), {} refused: {:#?}; purge moves dropped in {:?}; {:.1} s",
        files.len(),
        t.converted,
        t.with_flag,
        t.refused.len(),
        t.refused,
        t.purge_files,
        start.elapsed().as_secs_f64()
    );
    // Every refusal is a file the format cannot hold: no extrusion (CNC,
    // laser, a travel-only arc test) or binary G-code.
    for r in &t.refused {
        assert!(
            r.contains("no extrusion move") || r.contains("binary G-code"),
            "unexpected refusal: {r}"
        );
    }
    assert!(t.converted > 0);
}
