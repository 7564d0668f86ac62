//! Carry-less binary range coder in the style of LZMA's `rc`, with adaptive
//! bit models.
//!
//! * 32-bit range, 64-bit `low` with a cached byte and a count of pending
//!   `0xFF` bytes for carry propagation (exactly LZMA's `ShiftLow`).
//! * Probabilities are 15-bit and mixed from two rates ([`BitModel`]).
//! * LZMA's always-zero first output byte is not written, so an encoder that
//!   coded nothing produces 4 bytes and every coded stream is
//!   `4 + (number of renormalisations)` bytes long; the decoder reads exactly
//!   that many bytes, so it can tell truncation (it had to invent bytes) and
//!   trailing garbage (bytes left over) apart from a good stream.

use crate::Error;
use alloc::{boxed::Box, vec, vec::Vec};

/// `if c { a } else { b }` for a `c` that is a freshly coded bit, i.e.
/// unpredictable: written with a mask so that it compiles to arithmetic or
/// a conditional move, not a branch (which would mispredict about half
/// the time). `std::hint::select_unpredictable` would say the same but
/// needs Rust 1.88; the workspace's rust-version is 1.87.
#[inline(always)]
fn select_unpredictable<T: Sel>(c: bool, a: T, b: T) -> T {
    T::sel(c, a, b)
}

trait Sel: Copy {
    fn sel(c: bool, a: Self, b: Self) -> Self;
}

impl Sel for u32 {
    #[inline(always)]
    fn sel(c: bool, a: u32, b: u32) -> u32 {
        let m = (c as u32).wrapping_neg();
        b ^ ((a ^ b) & m)
    }
}

impl Sel for u16 {
    #[inline(always)]
    fn sel(c: bool, a: u16, b: u16) -> u16 {
        let m = (c as u16).wrapping_neg();
        b ^ ((a ^ b) & m)
    }
}

/// Number of bits of probability precision.
pub(crate) const PROB_BITS: u32 = 15;
const PROB_ONE: u16 = 1 << PROB_BITS;
const TOP: u32 = 1 << 24;
/// Adaptation shift of the fast half of a [`BitModel`].
const FAST_SHIFT: u32 = 3;
/// Adaptation shift of the slow half of a [`BitModel`].
const SLOW_SHIFT: u32 = 6;

/// An adaptive probability for one binary decision.
///
/// It keeps two estimates of P(bit = 0), one adapting fast (shift 3) and one
/// slowly (shift 6), and codes with their mean. This follows short bursts
/// and still converges close to a skewed stationary probability (the
/// cheapest a bit can get is about 0.0015 bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BitModel {
    fast: u16,
    slow: u16,
}

impl Default for BitModel {
    fn default() -> Self {
        Self::new()
    }
}

impl BitModel {
    /// A model at P(0) = 1/2.
    pub const fn new() -> Self {
        BitModel {
            fast: PROB_ONE / 2,
            slow: PROB_ONE / 2,
        }
    }

    /// Current probability of a 0 bit, scaled to `1 << 15`; always in
    /// `[35, 32768 - 35]`.
    #[inline(always)]
    pub fn p0(&self) -> u32 {
        (self.fast as u32 + self.slow as u32) >> 1
    }

    #[inline(always)]
    fn update(&mut self, bit: bool) {
        // Both outcomes computed, then selected: compiles to conditional
        // moves instead of an unpredictable branch.
        let (f, s) = (self.fast, self.slow);
        let (f1, s1) = (f - (f >> FAST_SHIFT), s - (s >> SLOW_SHIFT));
        let (f0, s0) = (
            f + ((PROB_ONE - f) >> FAST_SHIFT),
            s + ((PROB_ONE - s) >> SLOW_SHIFT),
        );
        self.fast = select_unpredictable(bit, f1, f0);
        self.slow = select_unpredictable(bit, s1, s0);
    }

    /// Estimated cost in bits of coding `bit` with this model now (for
    /// callers that want to choose between models; not used by the coder).
    /// Needs the `std` feature (floating-point `log2`).
    #[cfg(feature = "std")]
    pub fn cost(&self, bit: bool) -> f64 {
        let p0 = self.p0() as f64 / PROB_ONE as f64;
        let p = if bit { 1.0 - p0 } else { p0 };
        -p.log2()
    }
}

/// Range encoder. Create with [`RangeEncoder::new`], code bits with models
/// or as raw bits, then [`finish`](RangeEncoder::finish) to get the bytes.
#[derive(Debug, Clone)]
pub struct RangeEncoder {
    low: u64,
    range: u32,
    cache: u8,
    cache_size: u64,
    /// LZMA's first output byte is always 0; we drop it.
    skip_first: bool,
    out: Vec<u8>,
}

impl Default for RangeEncoder {
    fn default() -> Self {
        Self::new()
    }
}

impl RangeEncoder {
    /// A new, empty encoder.
    pub fn new() -> Self {
        Self::with_capacity(0)
    }

    /// A new encoder whose output buffer starts with `cap` bytes reserved.
    pub fn with_capacity(cap: usize) -> Self {
        RangeEncoder {
            low: 0,
            range: u32::MAX,
            cache: 0,
            cache_size: 1,
            skip_first: true,
            out: Vec::with_capacity(cap),
        }
    }

    #[inline(always)]
    fn shift_low(&mut self) {
        if (self.low as u32) < 0xFF00_0000 || (self.low >> 32) != 0 {
            let carry = (self.low >> 32) as u8;
            if self.skip_first {
                // The very first byte is the initial cache (0) and can
                // never receive a carry: low + range <= 2^32 at start.
                debug_assert_eq!(self.cache.wrapping_add(carry), 0);
                self.skip_first = false;
            } else {
                self.out.push(self.cache.wrapping_add(carry));
            }
            // The pending 0xFF bytes (cache_size >= 1 counts the cache byte).
            for _ in 1..self.cache_size {
                self.out.push(0xFFu8.wrapping_add(carry));
            }
            self.cache_size = 0;
            self.cache = (self.low >> 24) as u8;
        }
        self.cache_size += 1;
        self.low = (self.low & 0x00FF_FFFF) << 8;
    }

    #[inline(always)]
    fn normalize(&mut self) {
        while self.range < TOP {
            self.range <<= 8;
            self.shift_low();
        }
    }

    /// Codes one bit with an adaptive model and updates the model.
    #[inline(always)]
    pub fn encode_bit(&mut self, m: &mut BitModel, bit: bool) {
        let bound = (self.range >> PROB_BITS) * m.p0();
        let mask = (bit as u64).wrapping_neg();
        self.low += bound as u64 & mask;
        self.range = select_unpredictable(bit, self.range - bound, bound);
        m.update(bit);
        self.normalize();
    }

    /// Codes the low `nbits` bits of `value` (MSB first) at probability 1/2
    /// each. `nbits` may be 0..=64; higher bits of `value` are ignored.
    #[inline(always)]
    pub fn encode_direct(&mut self, value: u64, nbits: u32) {
        debug_assert!(nbits <= 64);
        let mut left = nbits.min(64);
        while left > 0 {
            let n = left.min(16);
            left -= n;
            let chunk = ((value >> left) as u32) & ((1u32 << n) - 1);
            self.range >>= n;
            self.low += chunk as u64 * self.range as u64;
            self.normalize();
        }
    }

    /// Bytes written so far (the final size is this plus at most 5).
    pub fn len(&self) -> usize {
        self.out.len()
    }

    /// True if no byte has been written yet.
    pub fn is_empty(&self) -> bool {
        self.out.is_empty()
    }

    /// Flushes the coder and returns the coded bytes (at least 4).
    pub fn finish(mut self) -> Vec<u8> {
        for _ in 0..5 {
            self.shift_low();
        }
        self.out
    }
}

/// Range decoder over a byte slice produced by [`RangeEncoder::finish`].
///
/// Decoding never panics. Reading past the end of the buffer feeds zero
/// bytes and remembers it: [`check`](RangeDecoder::check) and
/// [`finish`](RangeDecoder::finish) then return [`Error::Truncated`].
/// Bit models keep their invariants whatever the input, so a corrupt stream
/// only yields wrong values, which the caller bounds (it passes counts) and
/// which `check` usually detects.
#[derive(Debug, Clone)]
pub struct RangeDecoder<'a> {
    buf: &'a [u8],
    pos: usize,
    range: u32,
    code: u32,
    overrun: usize,
}

impl<'a> RangeDecoder<'a> {
    /// Starts decoding `buf`. Fails if it is shorter than the 4 bytes every
    /// stream has.
    pub fn new(buf: &'a [u8]) -> Result<Self, Error> {
        if buf.len() < 4 {
            return Err(Error::Truncated { offset: buf.len() });
        }
        let code = u32::from_be_bytes([buf[0], buf[1], buf[2], buf[3]]);
        if code == u32::MAX {
            return Err(Error::Corrupt {
                offset: 0,
                what: "range coder start value out of range",
            });
        }
        Ok(RangeDecoder {
            buf,
            pos: 4,
            range: u32::MAX,
            code,
            overrun: 0,
        })
    }

    #[inline(always)]
    fn next_byte(&mut self) -> u32 {
        match self.buf.get(self.pos) {
            Some(&b) => {
                self.pos += 1;
                b as u32
            }
            None => {
                self.overrun += 1;
                0
            }
        }
    }

    /// Brings `range` back to `>= 2^24` (one or two bytes: after any
    /// decision `range >= (2^24 >> 15) * 35 > 2^14`).
    #[inline(always)]
    fn normalize(&mut self) {
        if self.range < TOP {
            self.refill();
        }
    }

    #[inline(always)]
    fn refill(&mut self) {
        // Fast path: two bytes available (all but the last byte of a
        // stream). Two shifts are needed iff range < 2^16.
        if let Some(&[b0, b1]) = self.buf.get(self.pos..self.pos + 2) {
            if self.range < 1 << 16 {
                self.range <<= 16;
                self.code = (self.code << 16) | (b0 as u32) << 8 | b1 as u32;
                self.pos += 2;
            } else {
                self.range <<= 8;
                self.code = (self.code << 8) | b0 as u32;
                self.pos += 1;
            }
        } else {
            while self.range < TOP {
                self.range <<= 8;
                self.code = (self.code << 8) | self.next_byte();
            }
        }
    }

    /// Normalisation without a data-dependent branch (used after raw bits,
    /// where whether one or two bytes are needed is unpredictable; measured
    /// slower than the branch after binary decisions): shifts in 0, 1 or 2
    /// bytes as the leading zeros of `range` say. Needs `range >= 2^8`
    /// (true after any decision or raw chunk of at most 16 bits).
    #[inline(always)]
    fn normalize_unpredictable(&mut self) {
        if let Some(&[b0, b1]) = self.buf.get(self.pos..self.pos + 2) {
            let nbytes = self.range.leading_zeros() / 8;
            let sh = nbytes * 8;
            let w = (b0 as u32) << 8 | b1 as u32;
            self.range <<= sh;
            self.code = (self.code << sh) | (w >> (16 - sh));
            self.pos += nbytes as usize;
        } else {
            while self.range < TOP {
                self.range <<= 8;
                self.code = (self.code << 8) | self.next_byte();
            }
        }
    }

    /// Decides one bit of probability `p0` (of a 0, scaled to `2^15`) and
    /// normalises. The model update is the caller's.
    #[inline(always)]
    fn decide(&mut self, p0: u32) -> bool {
        let bound = (self.range >> PROB_BITS) * p0;
        let bit = self.code >= bound;
        let mask = (bit as u32).wrapping_neg();
        self.code = self.code.wrapping_sub(bound & mask);
        self.range = select_unpredictable(bit, self.range - bound, bound);
        self.normalize();
        bit
    }

    /// [`decode_bit`](Self::decode_bit) with `m.p0()` read earlier by the
    /// caller (to keep that load off the dependency chain).
    #[inline(always)]
    pub(crate) fn decode_bit_p0(&mut self, m: &mut BitModel, p0: u32) -> bool {
        debug_assert_eq!(p0, m.p0());
        let bit = self.decide(p0);
        m.update(bit);
        bit
    }

    /// Decodes one bit with an adaptive model and updates the model.
    #[inline(always)]
    pub fn decode_bit(&mut self, m: &mut BitModel) -> bool {
        let bit = self.decide(m.p0());
        m.update(bit);
        bit
    }

    /// Decodes `levels` bits MSB first through the binary tree `probs`
    /// (root at index 1, children of `m` at `2m` and `2m + 1`; `probs.len()`
    /// must be `1 << levels`) and returns the leaf index minus
    /// `1 << levels`. Both children's probabilities are loaded before each
    /// decision, which keeps the load off the decoder's dependency chain.
    #[inline(always)]
    pub(crate) fn decode_tree(&mut self, probs: &mut [BitModel], levels: u32) -> u32 {
        debug_assert_eq!(probs.len(), 1 << levels);
        let mask = probs.len() - 1;
        let mut m = 1usize;
        let mut bound = (self.range >> PROB_BITS) * probs[1 & mask].p0();
        for level in 0..levels {
            // The same arithmetic as `decide`, but the next level's bound
            // is computed for both outcomes before this bit is known, so
            // the multiply is off the dependency chain (unless the range
            // needs normalising, when it is recomputed).
            let bit = self.code >= bound;
            let r1 = self.range - bound;
            let c1 = self.code.wrapping_sub(bound);
            let last = level + 1 == levels;
            let (nb0, nb1) = if last {
                (0, 0)
            } else {
                (
                    (bound >> PROB_BITS) * probs[(2 * m) & mask].p0(),
                    (r1 >> PROB_BITS) * probs[(2 * m + 1) & mask].p0(),
                )
            };
            self.range = select_unpredictable(bit, r1, bound);
            self.code = select_unpredictable(bit, c1, self.code);
            probs[m & mask].update(bit);
            m = 2 * m + bit as usize;
            bound = select_unpredictable(bit, nb1, nb0);
            if self.range < TOP {
                self.refill();
                if !last {
                    bound = (self.range >> PROB_BITS) * probs[m & mask].p0();
                }
            }
        }
        (m - (1 << levels)) as u32
    }

    /// Decodes `nbits` (0..=64) raw bits written by
    /// [`RangeEncoder::encode_direct`].
    #[inline]
    pub fn decode_direct(&mut self, nbits: u32) -> u64 {
        let mut left = nbits.min(64);
        let mut v = 0u64;
        while left > 0 {
            let n = left.min(16);
            left -= n;
            self.range >>= n;
            // range >= 2^8 here, never 0.
            let mut c = self.code / self.range;
            let max = (1u32 << n) - 1;
            if c > max {
                // Only on corrupt input; `check` reports it (code stays >= range).
                c = max;
            }
            self.code = self.code.wrapping_sub(c.wrapping_mul(self.range));
            v = (v << n) | c as u64;
            self.normalize_unpredictable();
        }
        v
    }

    /// Byte offset of the next byte the decoder will read.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Ok if everything decoded so far came from real bytes of a plausible
    /// stream: no read past the end, and the coder state is consistent.
    pub fn check(&self) -> Result<(), Error> {
        if self.overrun > 0 {
            return Err(Error::Truncated {
                offset: self.buf.len(),
            });
        }
        if self.code >= self.range {
            return Err(Error::Corrupt {
                offset: self.pos,
                what: "range coder state inconsistent",
            });
        }
        Ok(())
    }

    /// Ends decoding: like [`check`](RangeDecoder::check), and also fails if
    /// bytes are left over after the end of the stream.
    pub fn finish(self) -> Result<(), Error> {
        self.check()?;
        if self.pos != self.buf.len() {
            return Err(Error::TrailingBytes {
                offset: self.pos,
                len: self.buf.len(),
            });
        }
        Ok(())
    }
}

/// One direction of the range coder, so that a model is written once for
/// both: a [`RangeEncoder`] codes the values it is given and returns them;
/// a [`RangeDecoder`] ignores them and returns what it decodes. A model
/// generic over `Coder` therefore takes the same decisions with the same
/// contexts in the encoder and the decoder, by construction.
pub trait Coder {
    /// One binary decision with an adaptive model.
    fn bit(&mut self, m: &mut BitModel, bit: bool) -> bool;
    /// The low `n` bits of `v` (`n <= 63`) at probability 1/2 each.
    fn direct(&mut self, v: u64, n: u32) -> u64;
    /// `levels` (1..=16) bits of `v`, MSB first, through the binary tree
    /// `probs` (root at 1, children of `m` at `2m` and `2m + 1`;
    /// `probs.len() == 1 << levels`).
    #[inline(always)]
    fn tree(&mut self, probs: &mut [BitModel], levels: u32, v: u32) -> u32 {
        let mask = probs.len() - 1;
        let mut m = 1usize;
        for i in (0..levels).rev() {
            let b = self.bit(&mut probs[m & mask], (v >> i) & 1 != 0);
            m = (m << 1) | b as usize;
        }
        (m - (1 << levels)) as u32
    }
    /// Two decisions, the second's model chosen by the first: `b1` with
    /// `m1`, then `b2` with `m2[b1]`.
    #[inline(always)]
    fn bit_pair(
        &mut self,
        m1: &mut BitModel,
        m2: &mut [BitModel; 2],
        b1: bool,
        b2: bool,
    ) -> (bool, bool) {
        let b1 = self.bit(m1, b1);
        let b2 = self.bit(&mut m2[b1 as usize], b2);
        (b1, b2)
    }
}

impl Coder for RangeEncoder {
    #[inline(always)]
    fn bit(&mut self, m: &mut BitModel, bit: bool) -> bool {
        self.encode_bit(m, bit);
        bit
    }
    #[inline(always)]
    fn direct(&mut self, v: u64, n: u32) -> u64 {
        debug_assert!(n < 64);
        self.encode_direct(v, n);
        v & ((1u64 << n) - 1)
    }
}

impl Coder for RangeDecoder<'_> {
    #[inline(always)]
    fn bit(&mut self, m: &mut BitModel, _: bool) -> bool {
        self.decode_bit(m)
    }
    #[inline(always)]
    fn direct(&mut self, _: u64, n: u32) -> u64 {
        self.decode_direct(n)
    }
    #[inline(always)]
    fn tree(&mut self, probs: &mut [BitModel], levels: u32, _: u32) -> u32 {
        self.decode_tree(probs, levels)
    }
    #[inline(always)]
    fn bit_pair(
        &mut self,
        m1: &mut BitModel,
        m2: &mut [BitModel; 2],
        _: bool,
        _: bool,
    ) -> (bool, bool) {
        // Both candidates for the second bit's model are read before the
        // first bit is decided (off the decoder's dependency chain).
        let (p1, p2_0, p2_1) = (m1.p0(), m2[0].p0(), m2[1].p0());
        let b1 = self.decode_bit_p0(m1, p1);
        let p2 = if b1 { p2_1 } else { p2_0 };
        let b2 = self.decode_bit_p0(&mut m2[b1 as usize], p2);
        (b1, b2)
    }
}

/// A binary tree of [`BitModel`]s coding symbols of `BITS` bits (MSB first),
/// e.g. `BitTree<8>` for bytes.
#[derive(Clone, Debug)]
pub struct BitTree<const BITS: u32> {
    probs: Box<[BitModel]>,
}

impl<const BITS: u32> Default for BitTree<BITS> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const BITS: u32> BitTree<BITS> {
    const SIZE: usize = {
        assert!(BITS >= 1 && BITS <= 16, "BitTree supports 1..=16 bits");
        1 << BITS
    };

    /// A tree with all nodes at P = 1/2.
    pub fn new() -> Self {
        BitTree {
            probs: vec![BitModel::new(); Self::SIZE].into_boxed_slice(),
        }
    }

    /// Codes the low `BITS` bits of `sym`.
    #[inline]
    pub fn encode(&mut self, enc: &mut RangeEncoder, sym: u32) {
        let mut m = 1usize;
        for i in (0..BITS).rev() {
            let bit = (sym >> i) & 1 != 0;
            enc.encode_bit(&mut self.probs[m & (Self::SIZE - 1)], bit);
            m = (m << 1) | bit as usize;
        }
    }

    /// Decodes a symbol in `0..1 << BITS`.
    #[inline]
    pub fn decode(&mut self, dec: &mut RangeDecoder<'_>) -> u32 {
        dec.decode_tree(&mut self.probs[..Self::SIZE], BITS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_stream_is_four_bytes_and_decodes() {
        let bytes = RangeEncoder::new().finish();
        assert_eq!(bytes, vec![0, 0, 0, 0]);
        let dec = RangeDecoder::new(&bytes).unwrap();
        dec.finish().unwrap();
    }

    #[test]
    fn short_buffer_is_truncated() {
        assert_eq!(
            RangeDecoder::new(&[0, 0]).unwrap_err(),
            Error::Truncated { offset: 2 }
        );
    }

    #[test]
    fn bits_round_trip_and_skewed_bits_are_cheap() {
        let bits: Vec<bool> = (0..10_000).map(|i| i % 97 == 0).collect();
        let mut enc = RangeEncoder::new();
        let mut m = BitModel::new();
        for &b in &bits {
            enc.encode_bit(&mut m, b);
        }
        let bytes = enc.finish();
        // ~104 ones in 10k bits: entropy ~ 0.08 bits/bit -> ~100 bytes.
        assert!(bytes.len() < 200, "{} bytes", bytes.len());
        let mut dec = RangeDecoder::new(&bytes).unwrap();
        let mut m = BitModel::new();
        for &b in &bits {
            assert_eq!(dec.decode_bit(&mut m), b);
        }
        dec.finish().unwrap();
    }

    #[test]
    fn truncation_and_trailing_bytes_are_reported() {
        let mut enc = RangeEncoder::new();
        let mut t = BitTree::<8>::new();
        for i in 0..1000u32 {
            t.encode(&mut enc, (i * 7919) & 255);
        }
        let bytes = enc.finish();
        let cut = &bytes[..bytes.len() - 1];
        let mut dec = RangeDecoder::new(cut).unwrap();
        let mut t = BitTree::<8>::new();
        for _ in 0..1000 {
            t.decode(&mut dec);
        }
        assert!(matches!(dec.check(), Err(Error::Truncated { .. })));

        let mut long = bytes.clone();
        long.push(0);
        let mut dec = RangeDecoder::new(&long).unwrap();
        let mut t = BitTree::<8>::new();
        for _ in 0..1000 {
            t.decode(&mut dec);
        }
        assert!(matches!(dec.finish(), Err(Error::TrailingBytes { .. })));
    }

    #[test]
    fn direct_bits_round_trip() {
        let vals: Vec<(u64, u32)> = vec![
            (0, 0),
            (1, 1),
            (0xABCD, 16),
            (0x1_2345, 17),
            (u64::MAX, 64),
            (0x8000_0000_0000_0001, 64),
            (5, 3),
        ];
        let mut enc = RangeEncoder::new();
        for &(v, n) in &vals {
            enc.encode_direct(v, n);
        }
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes).unwrap();
        for &(v, n) in &vals {
            let mask = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
            assert_eq!(dec.decode_direct(n), v & mask);
        }
        dec.finish().unwrap();
    }

    #[test]
    fn model_probability_stays_in_bounds() {
        let mut m = BitModel::new();
        for _ in 0..10_000 {
            m.update(true);
        }
        assert!(m.p0() >= 32, "{}", m.p0());
        for _ in 0..10_000 {
            m.update(false);
        }
        assert!(m.p0() <= (1 << PROB_BITS) - 32, "{}", m.p0());
    }
}
