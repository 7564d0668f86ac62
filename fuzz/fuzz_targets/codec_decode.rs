#![no_main]
//! Decoding arbitrary bytes must return Ok or an error: never panic, never
//! allocate beyond the limits. Salvage and info must cope too.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let limits = gcz_codec::Limits {
        max_block_decoded: 1 << 20,
        max_block_stored: 1 << 20,
        max_stream_decoded: 1 << 20,
        ..gcz_codec::Limits::DEFAULT
    };
    let _ = gcz_codec::decode_to(data, std::io::sink(), &limits, |_| {});
    let _ = gcz_codec::salvage(data, std::io::sink(), &limits);
    let _ = gcz_codec::inspect(data, &limits);
});
