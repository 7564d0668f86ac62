#![no_main]
//! Any bytes must round-trip through encode/decode, at any block size.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (block, body) = match data.split_first() {
        Some((b, rest)) => (usize::from(*b) * 37 + 1, rest),
        None => (1, data),
    };
    let opts = gcz_codec::EncodeOptions {
        block_size: block,
        zstd_level: 1,
        ..Default::default()
    };
    let gcz = gcz_codec::encode(body, &opts).expect("encode never fails on bytes");
    let back = gcz_codec::decode(&gcz).expect("own output decodes");
    assert_eq!(back, body);
});
