//! Fuzz the streaming decoder: any bytes, read sequentially (lines and
//! bytes) and through the seekable API with seek targets taken from the
//! input. Must never panic, never allocate beyond the limits, and, when a
//! sequential read succeeds, agree with gcz_codec::decode.
//!
//! Needs in fuzz/Cargo.toml: `gcz-stream = { path = "../crates/stream" }` and
//! a `[[bin]] name = "stream_decode" path = "fuzz_targets/stream_decode.rs"`.
#![no_main]

use std::io::{Cursor, Read};

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let limits = gcz_stream::Limits {
        max_block_decoded: 1 << 20,
        max_block_stored: 1 << 20,
        max_stream_decoded: 1 << 20,
        ..gcz_stream::Limits::DEFAULT
    };
    // Sequential, line by line.
    let mut lines = Vec::new();
    let seq_ok = match gcz_stream::Decoder::with_limits(data, limits) {
        Ok(mut d) => loop {
            match d.next_line() {
                Ok(Some(l)) => lines.extend_from_slice(l),
                Ok(None) => break true,
                Err(_) => break false,
            }
        },
        Err(_) => false,
    };
    if seq_ok {
        let whole =
            gcz_codec::decode(data).expect("stream decoder accepted what the codec rejects");
        assert_eq!(whole, lines);
    }
    // Seekable, with targets from the tail of the input.
    if let Ok(mut d) = gcz_stream::Decoder::open_seekable_with_limits(Cursor::new(data), limits) {
        let t = data
            .iter()
            .rev()
            .take(8)
            .fold(0u64, |a, b| (a << 8) | u64::from(*b));
        let _ = d.seek_to_layer(t % 64);
        let _ = d.position();
        let mut buf = [0u8; 4096];
        let _ = d.read(&mut buf);
        let _ = d.seek_to_line(t % 1024);
        let _ = d.next_line();
        if d.seek_to_offset(t % 65536).is_ok() {
            let mut rest = Vec::new();
            let _ = d.read_to_end(&mut rest);
        }
        let _ = d.layer_count();
    }
});
