//! Fuzz target for gcz-entropy: every decoder must take arbitrary bytes
//! without panicking, return exactly `n` values or an error (leaving `out`
//! as it was), and every encoder must round-trip values built from the
//! input.
//!
//! Input layout: byte 0 picks the decoder, bytes 1..3 give `n` (capped at
//! 4096), the rest is the stream.
//!
//! Run: `cargo +nightly fuzz run entropy_decode` (from the workspace root).
#![no_main]

use gcz_entropy::{
    decode_bytes_static, decode_ints_adaptive, decode_ints_order0, decode_ints_static,
    decode_uints_static, encode_bytes_static, encode_ints_adaptive, encode_ints_static,
    encode_uints_static, BitTree, IntModel, RangeDecoder,
};
use libfuzzer_sys::fuzz_target;

fn check<T: Clone + PartialEq + std::fmt::Debug>(
    r: Result<(), gcz_entropy::Error>,
    out: &[T],
    n: usize,
) {
    match r {
        Ok(()) => assert_eq!(out.len(), n),
        Err(_) => assert!(out.is_empty()),
    }
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 3 {
        return;
    }
    let sel = data[0];
    let n = (u16::from_le_bytes([data[1], data[2]]) as usize) % 4097;
    let buf = &data[3..];

    // 1. Decoding arbitrary bytes.
    match sel % 6 {
        0 => {
            let mut out = Vec::new();
            let r = decode_ints_static(buf, n, &mut out);
            check(r, &out, n);
        }
        1 => {
            let mut out = Vec::new();
            let r = decode_uints_static(buf, n, &mut out);
            check(r, &out, n);
        }
        2 => {
            let mut out = Vec::new();
            let r = decode_bytes_static(buf, n, &mut out);
            check(r, &out, n);
        }
        3 => {
            let mut out = Vec::new();
            let r = decode_ints_adaptive(buf, n, &mut out);
            check(r, &out, n);
        }
        4 => {
            let mut out = Vec::new();
            let r = decode_ints_order0(buf, n, &mut out);
            check(r, &out, n);
        }
        _ => {
            if let Ok(mut dec) = RangeDecoder::new(buf) {
                let mut m = IntModel::with_contexts(4);
                let mut t = BitTree::<8>::new();
                for i in 0..n {
                    let _ = m.decode(&mut dec, i % 7); // out-of-range ctx is clamped
                    let _ = m.decode_unsigned(&mut dec, i % 4);
                    let _ = t.decode(&mut dec);
                    let _ = dec.decode_direct((i % 65) as u32);
                }
                let _ = dec.finish();
            }
        }
    }

    // 2. Round trips of values made from the input.
    let vals: Vec<i64> = buf
        .chunks(8)
        .map(|c| {
            let mut b = [0u8; 8];
            b[..c.len()].copy_from_slice(c);
            // Mix small and large magnitudes.
            i64::from_le_bytes(b) >> (sel % 64)
        })
        .collect();
    let mut out = Vec::new();
    decode_ints_static(&encode_ints_static(&vals), vals.len(), &mut out).unwrap();
    assert_eq!(out, vals);
    out.clear();
    decode_ints_adaptive(&encode_ints_adaptive(&vals), vals.len(), &mut out).unwrap();
    assert_eq!(out, vals);
    let uvals: Vec<u64> = vals.iter().map(|&v| v as u64).collect();
    let mut uout = Vec::new();
    decode_uints_static(&encode_uints_static(&uvals), uvals.len(), &mut uout).unwrap();
    assert_eq!(uout, uvals);
    let mut bout = Vec::new();
    decode_bytes_static(&encode_bytes_static(buf), buf.len(), &mut bout).unwrap();
    assert_eq!(bout, buf);
});
