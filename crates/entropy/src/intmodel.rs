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

use crate::range::{BitModel, Coder, RangeDecoder, RangeEncoder};
use alloc::{boxed::Box, vec, vec::Vec};

/// One context of the integer binarisation above, generic over the
/// direction ([`Coder`]) and over `M`, the number of mantissa models: the
/// two mantissa bits of bucket `k` use models `min(k, M - 1)`
/// (`M = 64`: one per bucket, [`IntModel`]; the compact model of gcz-core
/// shares models above bucket 23 with `M = 24`). `4 * (2 + 32 + 3M)` bytes.
///
/// `TREE`: a decoder reads the bucket with [`Coder::tree`] (each level's
/// two candidate probabilities loaded before its bit is known: more
/// instructions, a shorter dependency chain; `IntModel`), else one decision
/// at a time (the compact model, whose decoder measured fewer instructions
/// that way; its mantissa pair is then two plain decisions too). The
/// coded bits are the same either way.
#[derive(Clone, Copy, Debug)]
pub struct IntCtx<const M: usize, const TREE: bool = true> {
    nonzero: BitModel,
    sign: BitModel,
    bucket: [BitModel; 32],
    m1: [BitModel; M],
    m2: [[BitModel; 2]; M],
}

impl<const M: usize, const TREE: bool> Default for IntCtx<M, TREE> {
    fn default() -> Self {
        Self::NEW
    }
}

impl<const M: usize, const TREE: bool> IntCtx<M, TREE> {
    /// A context with every model at P = 1/2.
    pub const NEW: Self = {
        assert!(M >= 1 && M <= 64, "IntCtx needs 1..=64 mantissa models");
        IntCtx {
            nonzero: BitModel::new(),
            sign: BitModel::new(),
            bucket: [BitModel::new(); 32],
            m1: [BitModel::new(); M],
            m2: [[BitModel::new(); 2]; M],
        }
    };

    /// Codes a signed value (the encoder's `v`; a decoder passes anything)
    /// and returns it (the decoded value).
    #[inline(always)]
    pub fn code<C: Coder>(&mut self, c: &mut C, v: i64) -> i64 {
        if !c.bit(&mut self.nonzero, v != 0) {
            return 0;
        }
        let neg = c.bit(&mut self.sign, v < 0);
        let mag = self.code_mag(c, v.unsigned_abs());
        if neg {
            // mag in 1..=2^63 for valid streams; wrapping keeps i64::MIN.
            (mag as i64).wrapping_neg()
        } else {
            mag as i64
        }
    }

    /// Codes an unsigned value (no sign flag).
    #[inline(always)]
    pub fn code_unsigned<C: Coder>(&mut self, c: &mut C, v: u64) -> u64 {
        if !c.bit(&mut self.nonzero, v != 0) {
            return 0;
        }
        self.code_mag(c, v)
    }

    /// Codes a magnitude `>= 1` (any value in a decoder).
    #[inline(always)]
    fn code_mag<C: Coder>(&mut self, c: &mut C, mag_in: u64) -> u64 {
        let k_in = 63 - (mag_in | 1).leading_zeros();
        // 5-bit tree over min(k, 31); k >= 31 (|v| >= 2^31) escapes to 6
        // raw bits of k - 31.
        let kk = k_in.min(31);
        let mut k = if TREE {
            c.tree(&mut self.bucket, 5, kk)
        } else {
            let mut m = 1usize;
            for i in (0..5).rev() {
                let b = c.bit(&mut self.bucket[m & 31], (kk >> i) & 1 != 0);
                m = (m << 1) | b as usize;
            }
            (m - 32) as u32
        };
        if k == 31 {
            // Valid streams have k - 31 <= 32; clamp corrupt ones.
            k = (31 + c.direct(u64::from(k_in.saturating_sub(31)), 6) as u32).min(63);
        }
        let ki = (k as usize).min(M - 1);
        match k {
            0 => 1,
            1 => 2 | c.bit(&mut self.m1[ki], mag_in & 1 != 0) as u64,
            _ => {
                let (x1, x2) = ((mag_in >> (k - 1)) & 1 != 0, (mag_in >> (k - 2)) & 1 != 0);
                let (b1, b2) = if TREE {
                    // The host's decoder loads both candidate models of the
                    // second bit before the first is decided.
                    c.bit_pair(&mut self.m1[ki], &mut self.m2[ki], x1, x2)
                } else {
                    // The board's configuration: two plain decisions, fewer
                    // instructions on an in-order core. Same bits.
                    let b1 = c.bit(&mut self.m1[ki], x1);
                    (b1, c.bit(&mut self.m2[ki][b1 as usize], x2))
                };
                let mag = 4 | (b1 as u64) << 1 | b2 as u64;
                if k > 2 {
                    let n = k - 2;
                    (mag << n) | c.direct(mag_in & ((1u64 << n) - 1), n)
                } else {
                    mag
                }
            }
        }
    }
}

/// The contexts of an [`IntModel`]: one mantissa model per bucket.
type Ctx = IntCtx<64>;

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
        self.ctx[ctx.min(last)].get_or_insert_with(|| Box::new(Ctx::NEW))
    }

    /// Codes a signed value in context `ctx`.
    #[inline]
    pub fn encode(&mut self, enc: &mut RangeEncoder, ctx: usize, v: i64) {
        self.ctx_mut(ctx).code(enc, v);
    }

    /// Decodes a signed value in context `ctx`.
    #[inline]
    pub fn decode(&mut self, dec: &mut RangeDecoder<'_>, ctx: usize) -> i64 {
        self.ctx_mut(ctx).code(dec, 0)
    }

    /// Codes an unsigned value in context `ctx` (no sign flag).
    #[inline]
    pub fn encode_unsigned(&mut self, enc: &mut RangeEncoder, ctx: usize, v: u64) {
        self.ctx_mut(ctx).code_unsigned(enc, v);
    }

    /// Decodes an unsigned value in context `ctx`.
    #[inline]
    pub fn decode_unsigned(&mut self, dec: &mut RangeDecoder<'_>, ctx: usize) -> u64 {
        self.ctx_mut(ctx).code_unsigned(dec, 0)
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

    /// `IntCtx<M>` through the encoder and the decoder gives the values
    /// back for any number of mantissa models.
    fn ctx_round_trip<const M: usize, const TREE: bool>(vals: &[i64]) {
        let mut enc = RangeEncoder::new();
        let mut c = IntCtx::<M, TREE>::NEW;
        for &v in vals {
            assert_eq!(c.code(&mut enc, v), v);
            assert_eq!(c.code_unsigned(&mut enc, v as u64), v as u64);
        }
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes).unwrap();
        let mut c = IntCtx::<M, TREE>::NEW;
        for &v in vals {
            assert_eq!(c.code(&mut dec, 0), v);
            assert_eq!(c.code_unsigned(&mut dec, 0), v as u64);
        }
        dec.finish().unwrap();
    }

    proptest! {
        #[test]
        fn prop_int_ctx_round_trip(vals in proptest::collection::vec(
            prop_oneof![4 => -3i64..4, 2 => -3000i64..3000, 1 => any::<i64>()], 0..300)) {
            ctx_round_trip::<1, true>(&vals);
            ctx_round_trip::<24, false>(&vals);
            ctx_round_trip::<24, true>(&vals);
            ctx_round_trip::<64, true>(&vals);
        }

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
