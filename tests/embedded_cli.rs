//! `gcz encode --profile embedded`: model-3 files that `gcz decode`, `gcz
//! cat` (with seeks) and `gcz info` handle through the codec's normal
//! dispatch, that gcz-core alone decodes (slice API, small output buffer),
//! whose every stored block fits the embedded input buffer, and whose
//! damage is reported with the block named.

use std::path::Path;

use gcz_stream::gcz_core::compact::EMBEDDED_MAX_STORED;
use gcz_stream::gcz_core::{GczFile, Limits};

mod common;
use common::{assert_ok, core_decode, encode, inputs, run};

/// testdata/*.gcode and two corpus files (when the corpus is there).
fn embedded_inputs() -> Vec<std::path::PathBuf> {
    inputs(&[
        "generated/prusaslicer/benchy_0.2_rectilinear.gcode",
        "generated/curaengine/benchy_0.3_cubic20_relE.gcode",
    ])
}

fn encode_embedded(src: &Path, dst: &Path) {
    encode(src, dst, &["--profile", "embedded"]);
}

#[test]
fn embedded_profile_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    for src in embedded_inputs() {
        let orig = std::fs::read(&src).unwrap();
        let gz = dir.path().join("e.gcz");
        encode_embedded(&src, &gz);
        let bytes = std::fs::read(&gz).unwrap();
        // Every block is model 3 or stored model 0, and fits the budget.
        let f = GczFile::open(&bytes, Limits::EMBEDDED).unwrap();
        let mut compact = 0;
        for i in 0..f.block_count() {
            let b = f.block(i).unwrap();
            assert!(
                b.stored_size as usize <= EMBEDDED_MAX_STORED,
                "{src:?} block {i}"
            );
            assert!(matches!(b.header.model, 0 | 3));
            assert!(b.header.streams.iter().all(|s| s.coding == 0));
            compact += usize::from(b.header.model == 3);
        }
        assert!(compact > 0 || orig.is_empty());
        assert_eq!(core_decode(&bytes, 7).unwrap(), orig, "{src:?}: gcz-core");
        // The CLI paths: decode, cat, cat with seeks, info.
        let out = dir.path().join("out.gcode");
        let o = run(&[
            "decode",
            "-f",
            gz.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_ok(&o);
        assert_eq!(std::fs::read(&out).unwrap(), orig, "{src:?}: gcz decode");
        let o = run(&["cat", gz.to_str().unwrap()]);
        assert!(o.status.success());
        assert_eq!(o.stdout, orig, "{src:?}: gcz cat");
        let lines: Vec<usize> = std::iter::once(0)
            .chain(
                orig.iter()
                    .enumerate()
                    .filter(|(_, &b)| b == b'\n')
                    .map(|(i, _)| i + 1),
            )
            .collect();
        for k in [1usize, lines.len() / 3, lines.len() - 1] {
            let o = run(&["cat", gz.to_str().unwrap(), "--from-line", &k.to_string()]);
            assert_ok(&o);
            assert_eq!(
                o.stdout,
                orig[lines[k].min(orig.len())..],
                "{src:?} from line {k}"
            );
        }
        let off = orig.len() / 2;
        let o = run(&[
            "cat",
            gz.to_str().unwrap(),
            "--from-offset",
            &off.to_string(),
        ]);
        assert!(o.status.success());
        assert_eq!(o.stdout, orig[off..]);
        let o = run(&["cat", gz.to_str().unwrap(), "--from-layer", "2"]);
        assert!(o.status.success() || o.status.code() == Some(2));
        let o = run(&["info", gz.to_str().unwrap()]);
        assert_ok(&o);
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            text.contains("compact") && !text.contains("unknown"),
            "gcz info names model 3: {text}"
        );
    }
}

#[test]
fn embedded_block_size_is_bounded() {
    // Blocks a board could not hold are refused, and nothing is written.
    let dir = tempfile::tempdir().unwrap();
    let src = embedded_inputs().into_iter().next().unwrap();
    let gz = dir.path().join("big.gcz");
    let o = run(&[
        "encode",
        "--profile",
        "embedded",
        "--block-size",
        "64K",
        src.to_str().unwrap(),
        "-o",
        gz.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("at most 8 KiB"));
    assert!(!gz.exists());
}

/// `gcz decode -f SRC -o DST` exits 2 with an error naming block 2.
#[track_caller]
fn decode_fails_at_block_2(src: &Path, dst: &Path) {
    let o = run(&[
        "decode",
        "-f",
        src.to_str().unwrap(),
        "-o",
        dst.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(msg.contains("block 2"), "{msg}");
}

#[test]
fn damaged_embedded_file_names_the_block() {
    let dir = tempfile::tempdir().unwrap();
    let src = embedded_inputs().into_iter().next().unwrap();
    let gz = dir.path().join("e.gcz");
    encode_embedded(&src, &gz);
    let good = std::fs::read(&gz).unwrap();
    let f = GczFile::open(&good, Limits::EMBEDDED).unwrap();
    assert!(f.block_count() > 2);
    let e = f.entry(2).unwrap();
    // A flipped byte inside block 2's payload.
    let mut bad = good.clone();
    bad[e.block_offset as usize + 40] ^= 0x20;
    let err = core_decode(&bad, 7).unwrap_err();
    assert_eq!(err.block(), Some(2), "{err}");
    let p = dir.path().join("bad.gcz");
    std::fs::write(&p, &bad).unwrap();
    decode_fails_at_block_2(&p, &dir.path().join("x"));
    // Truncated inside block 2.
    let cut = &good[..e.block_offset as usize + 30];
    std::fs::write(&p, cut).unwrap();
    decode_fails_at_block_2(&p, &dir.path().join("x"));
    assert!(core_decode(cut, 7).is_err());
}
