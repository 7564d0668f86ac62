//! Blocks coded on several threads give the same file as one thread, for
//! whole buffers and for streams, whatever the block size and layer rule;
//! blocks decoded on several threads give the same bytes and the same
//! refusals of damaged files.

use gcz_codec::{
    decode, decode_to, decode_to_threads, encode_reader_threads, encode_to_threads, EncodeOptions,
    Limits, ModelChoice,
};
use proptest::prelude::*;
use std::path::PathBuf;

fn testdata() -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../testdata");
    let mut out = Vec::new();
    for e in std::fs::read_dir(&dir).expect("testdata/") {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "gcode") {
            // The first 40 KB: many blocks at the small block sizes, and
            // quick in a debug build.
            let mut d = std::fs::read(&p).unwrap();
            d.truncate(40_000);
            out.push((p.display().to_string(), d));
        }
    }
    assert!(out.len() >= 3, "testdata/ holds the sample files");
    out
}

fn whole(data: &[u8], o: &EncodeOptions, threads: usize) -> Vec<u8> {
    let mut v = Vec::new();
    encode_to_threads(data, &mut v, o, threads).unwrap();
    v
}

fn streamed(data: &[u8], o: &EncodeOptions, threads: usize) -> Vec<u8> {
    let mut v = Vec::new();
    encode_reader_threads(data, &mut v, o, None, threads, |_| {}).unwrap();
    v
}

#[test]
fn threads_do_not_change_the_file() {
    for (name, data) in testdata() {
        for block_size in [100, 4096, 65536] {
            for model in [ModelChoice::Auto, ModelChoice::Verbatim] {
                let o = EncodeOptions {
                    block_size,
                    model,
                    ..EncodeOptions::default()
                };
                let one = whole(&data, &o, 1);
                assert!(decode(&one).unwrap() == data, "{name}");
                for t in [2, 3] {
                    assert!(whole(&data, &o, t) == one, "{name} {block_size} x{t}");
                }
                let s1 = streamed(&data, &o, 1);
                assert!(streamed(&data, &o, 3) == s1, "{name} {block_size} stream");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn threads_same_bytes(
        lines in prop::collection::vec((0u32..300, 0u32..300, 0u8..4), 0..600),
        block_size in 50usize..2000,
    ) {
        let mut s = String::new();
        for (i, (x, y, k)) in lines.iter().enumerate() {
            match k {
                0 => s.push_str(&format!("G1 Z{}\n", i / 40)),
                1 => s.push_str(&format!(";LAYER_CHANGE\nG1 X{x} Y{y}\n")),
                _ => s.push_str(&format!("G1 X{x}.5 Y{y} E{i}.1\n")),
            }
        }
        let o = EncodeOptions { block_size, ..EncodeOptions::default() };
        let one = whole(s.as_bytes(), &o, 1);
        prop_assert!(whole(s.as_bytes(), &o, 2) == one.clone());
        prop_assert!(streamed(s.as_bytes(), &o, 2) == streamed(s.as_bytes(), &o, 1));
        prop_assert!(decode(&one).unwrap() == s.as_bytes());
    }
}

fn decode_threads(gcz: &[u8], threads: usize) -> gcz_codec::Result<Vec<u8>> {
    let mut out = Vec::new();
    decode_to_threads(gcz, &mut out, &Limits::DEFAULT, threads, |_| {})?;
    Ok(out)
}

#[test]
fn threaded_decode_same_bytes_and_errors() {
    for (name, data) in testdata() {
        let o = EncodeOptions {
            block_size: 4096,
            ..EncodeOptions::default()
        };
        let gcz = whole(&data, &o, 1);
        for t in [2, 3, 8] {
            assert!(decode_threads(&gcz, t).unwrap() == data, "{name} x{t}");
        }
        // Damage anywhere (50 flipped bytes spread over the file, and
        // truncations): both decoders refuse the file.
        for at in (0..gcz.len()).step_by(gcz.len() / 50 + 1) {
            let mut bad = gcz.clone();
            bad[at] ^= 0x10;
            let mut sink = Vec::new();
            let one = decode_to(&bad[..], &mut sink, &Limits::DEFAULT, |_| {});
            let three = decode_threads(&bad, 3);
            assert_eq!(one.is_err(), three.is_err(), "{name}: byte {at} flipped");
            assert!(three.is_err(), "{name}: byte {at} flipped, decoded anyway");
        }
        for cut in (0..gcz.len()).step_by(gcz.len() / 7 + 1) {
            assert!(
                decode_threads(&gcz[..cut], 3).is_err(),
                "{name}: cut at {cut}"
            );
        }
    }
}
