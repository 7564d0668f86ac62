//! Property: for any G-code-like text and block size, the line
//! `gcz send --from-layer k` starts at (its `Program`, over the plain text
//! and over the decoded `.gcz`) is where the streaming decoder's
//! `seek_to_layer(k)` (what `gcz cat --from-layer k` uses) lands, for every
//! layer k; and both know the same number of layers.

use gcz_codec::{encode, EncodeOptions, ModelChoice};
use gcz_send::{clean_line, lines_from_reader, Program, StartAt};
use gcz_stream::Decoder;
use proptest::prelude::*;
use std::io::{Cursor, Read};

fn sent(text: &[u8], k: u32) -> Vec<Vec<u8>> {
    let raw = lines_from_reader(Cursor::new(text.to_vec()));
    let mut p = Program::new(raw, StartAt::Layer(k));
    std::iter::from_fn(|| p.next_line())
        .map(|l| l.unwrap().text)
        .collect()
}

fn cleaned(tail: &[u8]) -> Vec<Vec<u8>> {
    tail.split(|c| *c == b'\n').filter_map(clean_line).collect()
}

fn line() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(";LAYER_CHANGE".to_string()),
        (0u32..9).prop_map(|n| format!(";LAYER:{n}")),
        Just(";Z:0.4".to_string()),
        Just("; a comment".to_string()),
        Just(String::new()),
        (0u32..50).prop_map(|z| format!("G1 Z{}", z as f64 / 10.0)),
        (0u32..50).prop_map(|z| format!("G0 X1 Z{} F600", z as f64 / 10.0)),
        (0u32..99).prop_map(|x| format!("G1 X{x} Y2 E0.5")),
        Just("G1 X5 Y5".to_string()),
        Just("M83".to_string()),
        Just("G92 E0".to_string()),
        Just("M104 S200\r".to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn send_and_cat_start_at_the_same_line(
        lines in prop::collection::vec(line(), 0..150),
        bs in 8usize..2000,
        markers in any::<bool>(),
    ) {
        let mut text = lines.join("\n").into_bytes();
        if !markers {
            // Also files without markers (Z mode).
            text = text
                .split_inclusive(|c| *c == b'\n')
                .filter(|l| !l.starts_with(b";LAYER"))
                .flatten()
                .copied()
                .collect();
        }
        let gcz = encode(&text, &EncodeOptions {
            block_size: bs,
            model: ModelChoice::Verbatim,
            ..EncodeOptions::default()
        })
        .unwrap();
        let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
        let count = d.layer_count().unwrap();
        let mut decoded = Vec::new();
        Decoder::open(&gcz[..]).unwrap().read_to_end(&mut decoded).unwrap();
        prop_assert_eq!(&decoded, &text);
        for k in 0..=count {
            let from_send = sent(&text, k as u32);
            if k == count {
                prop_assert!(d.seek_to_layer(k).is_err());
                prop_assert!(from_send.is_empty());
                continue;
            }
            d.seek_to_layer(k).unwrap();
            let mut tail = Vec::new();
            d.read_to_end(&mut tail).unwrap();
            prop_assert_eq!(&cleaned(&tail), &from_send, "layer {}", k);
        }
    }
}
