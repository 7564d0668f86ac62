#![no_main]
//! Any bytes must round-trip through encode/decode, at any block size and
//! every level (the first byte chooses both).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (block, level, body) = match data.split_first() {
        Some((b, rest)) => (
            usize::from(*b / 3) * 111 + 1,
            gcz_codec::Level::ALL[usize::from(*b % 3)],
            rest,
        ),
        None => (1, gcz_codec::Level::Default, data),
    };
    let opts = gcz_codec::EncodeOptions {
        block_size: block,
        zstd_level: 1,
        ..gcz_codec::EncodeOptions::level(level)
    };
    let gcz = gcz_codec::encode(body, &opts).expect("encode never fails on bytes");
    let back = gcz_codec::decode(&gcz).expect("own output decodes");
    assert_eq!(back, body);
});
