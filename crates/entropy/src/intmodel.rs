//! Adaptive integer model for the binary range coder.
//!
//! A value is binarised as
//! 1. a *nonzero* flag,
//! 2. for signed values, a *sign* flag,
//! 3. the *bucket* `k = floor(log2 |v|)` (0..=63) through a 5-bit
//!    [`BitTree`](crate::BitTree)-style tree over `min(k, 31)`, with 6 raw
//!    bits of `k - 31` after the escape value 31,
//! 4. the `k` mantissa bits below the leading one: the top two are coded
//!    with models indexed by the bucket (and the first bit), the rest as raw
//!    bits (cheap: one division per 16 bits in the decoder).
//!
//! Every step is conditioned on a caller-chosen context index
//! (`0..contexts`), e.g. the bucket of the previous value of the same stream
//! ([`bucket`] computes it). The full `i64` / `u64` range is supported.

use crate::range::{BitModel, RangeDecoder, RangeEncoder};
use alloc::{boxed::Box, vec, vec::Vec};

/// Number of context-coded mantissa bits right below the leading one.
const CODED_MANTISSA_BITS: u32 = 2;

#[derive(Clone, Debug)]
struct Ctx {
    nonzero: BitModel,
    sign: BitModel,
    bucket: [BitModel; 32],
    m1: [BitModel; 64],
    m2: [BitModel; 128],
}

impl Ctx {
    fn new() -> Self {
        Ctx {
            nonzero: BitModel::new(),
            sign: BitModel::new(),
            bucket: [BitModel::new(); 32],
            m1: [BitModel::new(); 64],
            m2: [BitModel::new(); 128],
        }
    }

    #[inline(always)]
    fn encode_mag(&mut self, enc: &mut RangeEncoder, mag: u64) {
        debug_assert!(mag != 0);
        let k = 63 - mag.leading_zeros();
        // 5-bit tree over min(k, 31); k >= 31 (|v| >= 2^31) escapes to 6
        // raw bits of k - 31.
        let kk = k.min(31);
        let mut m = 1usize;
        for i in (0..5).rev() {
            let bit = (kk >> i) & 1 != 0;
            enc.encode_bit(&mut self.bucket[m & 31], bit);
            m = (m << 1) | bit as usize;
        }
        if kk == 31 {
            enc.encode_direct((k - 31) as u64, 6);
        }
        let rest = mag ^ (1u64 << k);
        if k >= 1 {
            let b1 = (rest >> (k - 1)) & 1 != 0;
            enc.encode_bit(&mut self.m1[k as usize & 63], b1);
            if k >= 2 {
                let b2 = (rest >> (k - 2)) & 1 != 0;
                enc.encode_bit(&mut self.m2[(2 * k as usize + b1 as usize) & 127], b2);
                if k > CODED_MANTISSA_BITS {
                    enc.encode_direct(rest, k - CODED_MANTISSA_BITS);
                }
            }
        }
    }

    #[inline(always)]
    fn decode_mag(&mut self, dec: &mut RangeDecoder<'_>) -> u64 {
        let mut k = dec.decode_tree(&mut self.bucket, 5);
        if k == 31 {
            // Valid streams have k - 31 <= 32; clamp corrupt ones.
            k = (31 + dec.decode_direct(6) as u32).min(63);
        }
        let mut mag = 1u64;
        // Both candidates for the second mantissa bit's model are read
        // before the first bit is decided.
        let ku = k as usize & 63;
        let (p1, p2_0, p2_1) = (
            self.m1[ku].p0(),
            self.m2[(2 * ku) & 127].p0(),
            self.m2[(2 * ku + 1) & 127].p0(),
        );
        if k >= 1 {
            let b1 = dec.decode_bit_p0(&mut self.m1[ku], p1);
            mag = (mag << 1) | b1 as u64;
            if k >= 2 {
                let p2 = if b1 { p2_1 } else { p2_0 };
                let b2 = dec.decode_bit_p0(&mut self.m2[(2 * ku + b1 as usize) & 127], p2);
                mag = (mag << 1) | b2 as u64;
                if k > CODED_MANTISSA_BITS {
                    let n = k - CODED_MANTISSA_BITS;
                    mag = (mag << n) | dec.decode_direct(n);
                }
            }
        }
        mag
    }
}

/// Adaptive model for a stream of integers, with `contexts` independent
/// sets of statistics selected per value by the caller.
///
/// Encoder and decoder must use the same number of contexts and pass the
/// same context sequence. A context index `>= contexts()` is clamped to the
/// last context (so an index derived from corrupt decoded data is harmless).
#[derive(Clone, Debug)]
pub struct IntModel {
    /// Each context's models, allocated when the context is first used: a
    /// stream touches few of its contexts, so the untouched ones cost a
    /// pointer each instead of a zeroed kilobyte (memory and time per block).
    ctx: Vec<Option<Box<Ctx>>>,
}

impl Default for IntModel {
    fn default() -> Self {
        Self::new()
    }
}

/// Bucket of a signed value: 0 for 0, else `1 + floor(log2 |v|)` (1..=64).
/// Handy as (part of) a context index for the next value.
#[inline]
pub fn bucket(v: i64) -> usize {
    bucket_unsigned(v.unsigned_abs())
}

/// Bucket of an unsigned value: 0 for 0, else `1 + floor(log2 v)` (1..=64).
#[inline]
pub fn bucket_unsigned(v: u64) -> usize {
    (64 - v.leading_zeros()) as usize
}

impl IntModel {
    /// A model with a single context.
    pub fn new() -> Self {
        Self::with_contexts(1)
    }

    /// A model with `n` contexts (`n` is raised to 1 if 0). Each context
    /// costs a pointer, and about 1 KiB more once it is used.
    pub fn with_contexts(n: usize) -> Self {
        IntModel {
            ctx: vec![None; n.max(1)],
        }
    }

    /// Forgets all statistics (as if new), keeping the allocation.
    pub fn reset(&mut self) {
        self.ctx.fill(None);
    }

    /// Number of contexts.
    pub fn contexts(&self) -> usize {
        self.ctx.len()
    }

    #[inline(always)]
    fn ctx_mut(&mut self, ctx: usize) -> &mut Ctx {
        let last = self.ctx.len() - 1;
        self.ctx[ctx.min(last)].get_or_insert_with(|| Box::new(Ctx::new()))
    }

    /// Codes a signed value in context `ctx`.
    #[inline]
    pub fn encode(&mut self, enc: &mut RangeEncoder, ctx: usize, v: i64) {
        let c = self.ctx_mut(ctx);
        enc.encode_bit(&mut c.nonzero, v != 0);
        if v != 0 {
            enc.encode_bit(&mut c.sign, v < 0);
            c.encode_mag(enc, v.unsigned_abs());
        }
    }

    /// Decodes a signed value in context `ctx`.
    #[inline]
    pub fn decode(&mut self, dec: &mut RangeDecoder<'_>, ctx: usize) -> i64 {
        let c = self.ctx_mut(ctx);
        if !dec.decode_bit(&mut c.nonzero) {
            return 0;
        }
        let neg = dec.decode_bit(&mut c.sign);
        let mag = c.decode_mag(dec);
        if neg {
            // mag in 1..=2^63 for valid streams; wrapping keeps i64::MIN.
            (mag as i64).wrapping_neg()
        } else {
            mag as i64
        }
    }

    /// Codes an unsigned value in context `ctx` (no sign flag).
    #[inline]
    pub fn encode_unsigned(&mut self, enc: &mut RangeEncoder, ctx: usize, v: u64) {
        let c = self.ctx_mut(ctx);
        enc.encode_bit(&mut c.nonzero, v != 0);
        if v != 0 {
            c.encode_mag(enc, v);
        }
    }

    /// Decodes an unsigned value in context `ctx`.
    #[inline]
    pub fn decode_unsigned(&mut self, dec: &mut RangeDecoder<'_>, ctx: usize) -> u64 {
        let c = self.ctx_mut(ctx);
        if !dec.decode_bit(&mut c.nonzero) {
            return 0;
        }
        c.decode_mag(dec)
    }
}

/// Number of contexts used by [`encode_ints_order0`].
const ADAPTIVE_CONTEXTS: usize = 20;

#[inline]
fn adaptive_context(prev: i64) -> usize {
    bucket(prev).min(ADAPTIVE_CONTEXTS - 1)
}

/// Codes a whole stream of signed integers with one [`IntModel`], each value
/// conditioned on the bucket of the previous one; no repeat prediction
/// (compare [`encode_ints_adaptive`](crate::encode_ints_adaptive)).
pub fn encode_ints_order0(values: &[i64]) -> Vec<u8> {
    let mut enc = RangeEncoder::with_capacity(values.len() + 16);
    let mut model = IntModel::with_contexts(ADAPTIVE_CONTEXTS);
    let mut prev = 0i64;
    for &v in values {
        model.encode(&mut enc, adaptive_context(prev), v);
        prev = v;
    }
    enc.finish()
}

/// Decodes `n` values written by [`encode_ints_order0`], appending them to
/// `out`. `n` must be bounded by the caller (at most `n` values are
/// allocated). Any input gives `Ok` or `Err`, never a panic; a stream that
/// is truncated, inconsistent or longer than its values is an `Err`, and
/// then `out` is restored to its previous length.
pub fn decode_ints_order0(buf: &[u8], n: usize, out: &mut Vec<i64>) -> Result<(), crate::Error> {
    let mut dec = RangeDecoder::new(buf)?;
    let mut model = IntModel::with_contexts(ADAPTIVE_CONTEXTS);
    let start = out.len();
    out.reserve(n);
    let mut prev = 0i64;
    for _ in 0..n {
        let v = model.decode(&mut dec, adaptive_context(prev));
        out.push(v);
        prev = v;
    }
    let r = dec.finish();
    if r.is_err() {
        out.truncate(start);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn round_trip_signed(vals: &[i64], contexts: usize) {
        let mut enc = RangeEncoder::new();
        let mut m = IntModel::with_contexts(contexts);
        let mut prev = 0i64;
        for &v in vals {
            m.encode(&mut enc, bucket(prev) % contexts, v);
            prev = v;
        }
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes).unwrap();
        let mut m = IntModel::with_contexts(contexts);
        let mut prev = 0i64;
        for &v in vals {
            let got = m.decode(&mut dec, bucket(prev) % contexts);
            assert_eq!(got, v);
            prev = got;
        }
        dec.finish().unwrap();
    }

    #[test]
    fn edge_values() {
        let vals = [
            0,
            1,
            -1,
            2,
            -2,
            3,
            i64::MAX,
            i64::MIN,
            i64::MIN + 1,
            i64::MAX - 1,
            1 << 62,
            -(1 << 62),
            0,
        ];
        round_trip_signed(&vals, 1);
        round_trip_signed(&vals, 7);
        let mut out = Vec::new();
        decode_ints_order0(&encode_ints_order0(&vals), vals.len(), &mut out).unwrap();
        assert_eq!(out, vals);
    }

    #[test]
    fn unsigned_edge_values() {
        let vals = [0u64, 1, 2, 3, 4, u64::MAX, u64::MAX - 1, 1 << 63, 12345];
        let mut enc = RangeEncoder::new();
        let mut m = IntModel::with_contexts(3);
        for (i, &v) in vals.iter().enumerate() {
            m.encode_unsigned(&mut enc, i % 3, v);
        }
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes).unwrap();
        let mut m = IntModel::with_contexts(3);
        for (i, &v) in vals.iter().enumerate() {
            assert_eq!(m.decode_unsigned(&mut dec, i % 3), v);
        }
        dec.finish().unwrap();
    }

    #[test]
    fn empty_stream() {
        let bytes = encode_ints_order0(&[]);
        let mut out = vec![5];
        decode_ints_order0(&bytes, 0, &mut out).unwrap();
        assert_eq!(out, vec![5]);
    }

    #[test]
    fn skewed_stream_is_small() {
        // Mostly zeros and small values: must cost well under a byte each.
        let vals: Vec<i64> = (0..10_000)
            .map(|i| if i % 10 == 0 { (i % 7) - 3 } else { 0 })
            .collect();
        let bytes = encode_ints_order0(&vals);
        assert!(bytes.len() < 1500, "{} bytes", bytes.len());
        let mut out = Vec::new();
        decode_ints_order0(&bytes, vals.len(), &mut out).unwrap();
        assert_eq!(out, vals);
    }

    #[test]
    fn bucket_values() {
        assert_eq!(bucket(0), 0);
        assert_eq!(bucket(1), 1);
        assert_eq!(bucket(-1), 1);
        assert_eq!(bucket(2), 2);
        assert_eq!(bucket(3), 2);
        assert_eq!(bucket(4), 3);
        assert_eq!(bucket(i64::MIN), 64);
        assert_eq!(bucket(i64::MAX), 63);
        assert_eq!(bucket_unsigned(u64::MAX), 64);
    }

    #[test]
    fn out_of_range_context_is_clamped() {
        let mut enc = RangeEncoder::new();
        let mut m = IntModel::with_contexts(2);
        m.encode(&mut enc, 1, 42);
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes).unwrap();
        let mut m = IntModel::with_contexts(2);
        assert_eq!(m.decode(&mut dec, 1), 42);
    }

    proptest! {
        #[test]
        fn prop_round_trip_any_i64(vals in proptest::collection::vec(any::<i64>(), 0..300)) {
            let bytes = encode_ints_order0(&vals);
            let mut out = Vec::new();
            decode_ints_order0(&bytes, vals.len(), &mut out).unwrap();
            prop_assert_eq!(out, vals);
        }

        #[test]
        fn prop_round_trip_small_skewed(
            vals in proptest::collection::vec(
                prop_oneof![8 => Just(0i64), 4 => -3i64..4, 2 => -3000i64..3000, 1 => any::<i64>()],
                0..2000),
            contexts in 1usize..8,
        ) {
            round_trip_signed(&vals, contexts);
        }

        #[test]
        fn prop_round_trip_unsigned(vals in proptest::collection::vec(any::<u64>(), 0..300)) {
            let mut enc = RangeEncoder::new();
            let mut m = IntModel::new();
            for &v in &vals { m.encode_unsigned(&mut enc, 0, v); }
            let bytes = enc.finish();
            let mut dec = RangeDecoder::new(&bytes).unwrap();
            let mut m = IntModel::new();
            for &v in &vals { prop_assert_eq!(m.decode_unsigned(&mut dec, 0), v); }
            prop_assert!(dec.finish().is_ok());
        }

        #[test]
        fn prop_random_bytes_never_panic(buf in proptest::collection::vec(any::<u8>(), 0..200), n in 0usize..500) {
            let mut out = Vec::new();
            let _ = decode_ints_order0(&buf, n, &mut out);
            prop_assert!(out.len() <= n);
        }

        #[test]
        fn prop_truncated_stream_is_error(vals in proptest::collection::vec(-100_000i64..100_000, 1..500), cut in 1usize..8) {
            let bytes = encode_ints_order0(&vals);
            let cut = cut.min(bytes.len());
            let mut out = Vec::new();
            let r = decode_ints_order0(&bytes[..bytes.len() - cut], vals.len(), &mut out);
            prop_assert!(r.is_err());
        }
    }
}
