//! Round trips over arbitrary bytes, generated G-code-like text, testdata/
//! and the shared corpus; damage (every flipped byte, every truncation) must
//! give an error, never a panic or wrong output.

use gcz_codec::{decode, encode, EncodeOptions, Level, Limits, ModelChoice};
use proptest::prelude::*;
use std::path::PathBuf;

fn opts(block: usize, model: ModelChoice) -> EncodeOptions {
    EncodeOptions {
        block_size: block,
        zstd_level: 3,
        model,
        level: Level::Default,
    }
}

/// A level's options with a small block size.
fn level(block: usize, l: Level) -> EncodeOptions {
    EncodeOptions {
        block_size: block,
        ..EncodeOptions::level(l)
    }
}

fn roundtrip(data: &[u8], o: &EncodeOptions) {
    let gcz = encode(data, o).expect("encode");
    let back = decode(&gcz).expect("decode");
    assert!(back == data, "round trip differs ({} bytes in)", data.len());
    // Deterministic.
    assert_eq!(encode(data, o).unwrap(), gcz);
}

fn gcode_line() -> impl Strategy<Value = String> {
    prop_oneof![
        (0u8..4, -20000i32..20000, -20000i32..20000, 0u32..100000).prop_map(
            |(g, x, y, e)| format!(
                "G{g} X{:.3} Y{:.3} E{:.5}",
                x as f64 / 100.0,
                y as f64 / 100.0,
                e as f64 / 1000.0
            )
        ),
        (0u32..10000).prop_map(|f| format!("G1 F{f}")),
        (0u32..500).prop_map(|z| format!("G1 Z{}", z as f64 / 10.0)),
        Just(";LAYER_CHANGE".to_string()),
        "[ -~]{0,40}".prop_map(|s| format!(";{s}")),
        "[ -~]{0,30}",
        (0u32..300).prop_map(|t| format!("M104 S{t} ; set temp")),
        Just(String::new()),
    ]
}

fn gcode_text() -> impl Strategy<Value = Vec<u8>> {
    (
        prop::collection::vec((gcode_line(), prop::bool::weighted(0.05)), 0..300),
        any::<bool>(),
    )
        .prop_map(|(lines, final_nl)| {
            let mut s = Vec::new();
            for (i, (l, crlf)) in lines.iter().enumerate() {
                s.extend_from_slice(l.as_bytes());
                if i + 1 < lines.len() || final_nl {
                    s.extend_from_slice(if *crlf { b"\r\n" } else { b"\n" });
                }
            }
            s
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn arbitrary_bytes(data in prop::collection::vec(any::<u8>(), 0..4000), block in 1usize..600) {
        roundtrip(&data, &opts(block, ModelChoice::Auto));
    }

    #[test]
    fn gcode_like(data in gcode_text(), block in 16usize..5000) {
        roundtrip(&data, &opts(block, ModelChoice::Auto));
        roundtrip(&data, &opts(block, ModelChoice::Verbatim));
    }

    #[test]
    fn every_level(data in gcode_text(), block in 16usize..5000, l in 0usize..3) {
        roundtrip(&data, &level(block, Level::ALL[l]));
    }
}

#[test]
fn edge_cases() {
    let o = EncodeOptions::default();
    for d in [
        &b""[..],
        b"\n",
        b"\r\n",
        b"G1 X1",
        b"\0\0\0",
        b"G1 X1\r\nG1 X2\r\n",
        b"\n\n\n\n",
    ] {
        roundtrip(d, &o);
    }
    let long = vec![b'x'; 3 << 20];
    roundtrip(&long, &opts(1 << 20, ModelChoice::Auto));
}

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn files_under(dir: &std::path::Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut v: Vec<_> = rd.flatten().map(|e| e.path()).collect();
    v.sort();
    for p in v {
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

#[test]
fn testdata_and_corpus_roundtrip() {
    let mut files = Vec::new();
    files_under(&workspace().join("testdata"), &mut files);
    if let Some(corpus) = gcz_testkit::corpus("testdata_and_corpus_roundtrip") {
        files_under(&corpus, &mut files);
    }
    let o = EncodeOptions {
        zstd_level: 1,
        ..EncodeOptions::default()
    };
    for f in files {
        let data = std::fs::read(&f).unwrap();
        let gcz = encode(&data, &o).unwrap();
        let back = decode(&gcz).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(back == data, "{} does not round-trip", f.display());
        // The other levels on the smaller files (all of testdata; this is a
        // debug build, and the levels share the default's code but model
        // 1's walk and the stream codings' choices).
        if data.len() <= 600 << 10 {
            for l in [Level::Fast, Level::Max] {
                let gcz = encode(&data, &EncodeOptions::level(l)).unwrap();
                let back = decode(&gcz).unwrap_or_else(|e| panic!("{} {l:?}: {e}", f.display()));
                assert!(back == data, "{} does not round-trip at {l:?}", f.display());
            }
        }
    }
}

#[test]
fn levels_are_recorded_and_trade_size() {
    let path = workspace().join("testdata");
    let mut files = Vec::new();
    files_under(&path, &mut files);
    let f = files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "gcode"))
        .max_by_key(|f| std::fs::metadata(f).map_or(0, |m| m.len()))
        .expect("a G-code file in testdata");
    let data = std::fs::read(f).unwrap();
    let mut sizes = Vec::new();
    for l in Level::ALL {
        let gcz = encode(&data, &EncodeOptions::level(l)).unwrap();
        let ix = gcz_codec::read_index(&gcz, &Limits::DEFAULT).unwrap();
        assert_eq!(
            gcz_core::container::header_level_name(ix.header.flags),
            Some(l.name())
        );
        let info = gcz_codec::inspect(&gcz, &Limits::DEFAULT).unwrap();
        let models: Vec<&str> = info.block_list.iter().map(|b| b.model).collect();
        let want = if l == Level::Fast {
            "columnar-v1"
        } else {
            "columnar"
        };
        assert!(models.iter().all(|m| *m == want), "{l:?}: {models:?}");
        sizes.push(gcz.len());
    }
    // fast > default >= max on a slicer file.
    assert!(
        sizes[0] > sizes[1] && sizes[1] >= sizes[2],
        "{} {sizes:?}",
        f.display()
    );
}

#[test]
fn every_flipped_byte_and_truncation_is_an_error() {
    let mut text = Vec::new();
    for i in 0..400 {
        text.extend_from_slice(
            format!(
                ";LAYER_CHANGE\nG1 Z{}\nG1 X{} Y{} E{}\n",
                i,
                i * 3,
                i * 7 % 50,
                i
            )
            .as_bytes(),
        );
    }
    let gcz = encode(&text, &opts(1500, ModelChoice::Auto)).unwrap();
    assert!(gcz.len() > 200);
    for i in 0..gcz.len() {
        for bit in [0x01u8, 0x80] {
            let mut bad = gcz.clone();
            bad[i] ^= bit;
            assert!(
                decode(&bad).is_err(),
                "flip of byte {i} (bit {bit:#x}) not detected"
            );
        }
    }
    for n in 0..gcz.len() {
        assert!(decode(&gcz[..n]).is_err(), "truncation to {n} not detected");
    }
    let mut extra = gcz.clone();
    extra.push(0);
    assert!(decode(&extra).is_err());
}

#[test]
fn salvage_keeps_intact_blocks() {
    let mut text = Vec::new();
    for i in 0..2000 {
        text.extend_from_slice(format!(";LAYER_CHANGE\nG1 Z{i}\nG1 X{} Y1\n", i % 97).as_bytes());
    }
    let gcz = encode(&text, &opts(4096, ModelChoice::Auto)).unwrap();
    let ix = gcz_codec::read_index(&gcz, &Limits::DEFAULT).unwrap();
    assert!(ix.blocks.len() > 4);
    let mut bad = gcz.clone();
    let b2 = ix.blocks[2];
    bad[b2.block_offset as usize + 30] ^= 0x55;
    let err = decode(&bad).unwrap_err();
    assert_eq!(err.block(), Some(2), "{err}");
    assert!(err.to_string().contains("block 2"), "{err}");
    let mut out = Vec::new();
    let rep = gcz_codec::salvage(&bad, &mut out, &Limits::DEFAULT).unwrap();
    assert_eq!(rep.intact as usize, ix.blocks.len() - 1);
    assert_eq!(rep.lost.len(), 1);
    let (a, b, _) = &rep.lost[0];
    assert_eq!(
        (*a, *b),
        (
            b2.decoded_offset,
            b2.decoded_offset + u64::from(b2.decoded_size)
        )
    );
    let mut expect = text[..*a as usize].to_vec();
    expect.extend_from_slice(&text[*b as usize..]);
    assert!(out == expect);
}

#[test]
fn foreign_files_are_named() {
    assert!(matches!(
        decode(b"G1 X1\n"),
        Err(gcz_codec::Error::Format(gcz_core::Error::NotGcz))
    ));
    let mut gcz = encode(b"G1 X1\n", &EncodeOptions::default()).unwrap();
    gcz[8] = 7;
    let e = decode(&gcz).unwrap_err();
    assert!(
        matches!(
            e,
            gcz_codec::Error::Format(gcz_core::Error::UnsupportedVersion { found: 7, .. })
        ),
        "{e}"
    );
}

#[test]
fn limits_refuse_big_blocks() {
    let data = vec![b'a'; 10000];
    let gcz = encode(&data, &opts(8192, ModelChoice::Verbatim)).unwrap();
    let tight = Limits {
        max_block_decoded: 4096,
        ..Limits::DEFAULT
    };
    let mut out = Vec::new();
    let e = gcz_codec::decode_to(&gcz[..], &mut out, &tight, |_| {}).unwrap_err();
    assert!(
        matches!(e, gcz_codec::Error::Format(gcz_core::Error::Limit { .. })),
        "{e}"
    );
}

#[test]
fn index_describes_layers() {
    let mut text = Vec::new();
    for i in 1..=50 {
        text.extend_from_slice(
            format!(
                ";LAYER_CHANGE\n;Z:{}\nG1 Z{} F600\n",
                i as f64 * 0.2,
                i as f64 * 0.2
            )
            .as_bytes(),
        );
        for j in 0..40 {
            text.extend_from_slice(format!("G1 X{j} Y{} E{}\n", j * 2, j).as_bytes());
        }
    }
    let gcz = encode(&text, &opts(2000, ModelChoice::Auto)).unwrap();
    let ix = gcz_codec::read_index(&gcz, &Limits::DEFAULT).unwrap();
    assert!(ix.blocks.len() > 10);
    for e in &ix.blocks[1..] {
        // Every block starts at a layer marker line, and knows that layer's Z.
        let at = e.decoded_offset as usize;
        assert!(text[at..].starts_with(b";LAYER_CHANGE\n"));
        assert_eq!(e.flags & 1, 1);
        assert!(
            (e.first_z - e.first_layer as f64 * 0.2).abs() < 1e-9,
            "{e:?}"
        );
        let line = text[..at].iter().filter(|&&c| c == b'\n').count() as u64;
        assert_eq!(e.first_line, line);
    }
}
