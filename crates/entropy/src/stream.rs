//! Adaptive integer *stream* model: an [`IntModel`] behind two predictors
//! of repeats.
//!
//! G-code number streams repeat: perimeters come back layer after layer,
//! infill zig-zags alternate the same few deltas, feedrates cycle through a
//! handful of values. An order-0 integer model cannot see that, LZ coders
//! (zstd, xz) can. [`IntStreamModel`] codes each value as
//! 1. "equals the [`MatchModel`]'s prediction" (an LZ-style pointer into the
//!    stream's own history, found by hashing the last two and the last
//!    eight values and kept going across single misses), an adaptive flag
//!    whose context is the match length and the last two outcomes; else
//! 2. "equals the [`RepeatPredictor`]'s guess" (the value that followed the
//!    previous value last time), if that guess differs; else
//! 3. the value itself with an [`IntModel`] whose context is the bucket and
//!    sign of the previous value.

use crate::intmodel::{bucket, IntModel};
use crate::range::{BitModel, RangeDecoder, RangeEncoder};
use alloc::{vec, vec::Vec};

/// Remembers which value followed each recent context (hash of the last
/// `order` values) and predicts it.
#[derive(Clone, Debug)]
pub struct RepeatPredictor {
    /// (value, tag); tag 0 = empty.
    table: Vec<(i64, u32)>,
    mask: usize,
    order: usize,
    hist: [i64; 4],
    slot: usize,
    tag: u32,
}

#[inline(always)]
fn mix(h: u64, v: i64) -> u64 {
    (h ^ v as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .rotate_left(29)
}

/// Asks the CPU to bring the cache line of `r` in (a hint: no effect on
/// results). The hash tables are read at random places; a model reads its
/// next slot only when its stream comes round again, after other streams'
/// values, so the line is usually there by then.
#[inline(always)]
fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and reads nothing the program sees;
    // the pointer comes from a reference.
    unsafe {
        core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T0 }>(
            (r as *const T).cast::<i8>(),
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}

impl RepeatPredictor {
    /// A predictor with `1 << log2_size` slots (16 bytes each;
    /// `log2_size` is clamped to 4..=24) over the last `order` values
    /// (clamped to 1..=4).
    pub fn new(log2_size: u32, order: usize) -> Self {
        let size = 1usize << log2_size.clamp(4, 24);
        let mut p = RepeatPredictor {
            table: vec![(0, 0); size],
            mask: size - 1,
            order: order.clamp(1, 4),
            hist: [0; 4],
            slot: 0,
            tag: 1,
        };
        p.rehash();
        p
    }

    #[inline(always)]
    fn rehash(&mut self) {
        let mut h = self.order as u64;
        for &v in &self.hist[..self.order] {
            h = mix(h, v);
        }
        self.slot = (h as usize) & self.mask;
        self.tag = ((h >> 40) as u32) | 1;
        prefetch(&self.table[self.slot]);
    }

    /// The value that followed the current context last time, if any.
    #[inline(always)]
    pub fn predict(&self) -> Option<i64> {
        let (some, v) = self.guess();
        some.then_some(v)
    }

    /// [`predict`](Self::predict) without the `Option`.
    #[inline(always)]
    fn guess(&self) -> (bool, i64) {
        let (v, tag) = self.table[self.slot & self.mask];
        (tag == self.tag, v)
    }

    /// Records that `v` followed the current context and moves on.
    #[inline(always)]
    pub fn update(&mut self, v: i64) {
        self.table[self.slot & self.mask] = (v, self.tag);
        self.hist = [v, self.hist[0], self.hist[1], self.hist[2]];
        self.rehash();
    }
}

/// LZ-style match model over the stream's own history: after the last
/// `min_len` values hash to a context seen before, it follows the earlier
/// occurrence and predicts the value that came next there, for as long as
/// the predictions keep hitting (then it re-synchronises by hash).
#[derive(Clone, Debug)]
pub struct MatchModel {
    hist: Vec<i64>,
    /// Hash of the last `min_len` values -> history position after them (0 =
    /// empty) in the low 32 bits, the low 32 bits of that hash above (see
    /// [`Self::update`]).
    table: Vec<u64>,
    /// Same for the last [`LONG_LEN`] values, to find long matches that the
    /// short hash (which only remembers the latest occurrence) misses.
    long: Vec<u64>,
    mask: usize,
    min_len: usize,
    ptr: usize,
    len: usize,
    /// The hash of the last `LONG_LEN - 1` values (started from
    /// `LONG_LEN`), so the next update mixes in only the new value: the
    /// hash chain is computed while the next value is being decoded, not
    /// after. Meaningless while the history has fewer values.
    long_prefix: u64,
    /// The same for the last `min_len - 1` values (started from `min_len`).
    short_prefix: u64,
    /// The table work of the last [`Self::update`] not yet done (see
    /// [`Self::settle`]).
    pending: Option<Pending>,
}

/// The hashes and slots of an update whose table work is deferred.
#[derive(Clone, Copy, Debug)]
struct Pending {
    hl: u64,
    hs: u64,
    il: usize,
    is: usize,
}

/// Context length of the match model's second hash.
const LONG_LEN: usize = 8;
/// Longest match verified backwards.
const MAX_VERIFY: usize = 32;

/// Hash chain `mix(..mix(start, vals[0])..,vals[last])`.
#[inline(always)]
fn chain(start: u64, vals: &[i64]) -> u64 {
    vals.iter().fold(start, |h, &v| mix(h, v))
}

impl MatchModel {
    /// `1 << log2_size` hash slots in each of two tables (8 bytes each;
    /// clamped to 4..=24), the first over the last `min_len` values
    /// (clamped to 1..=8), the second over the last 8. The history grows by
    /// 8 bytes per coded value, so the caller's bound on the value count
    /// bounds it.
    pub fn new(log2_size: u32, min_len: usize) -> Self {
        let size = 1usize << log2_size.clamp(4, 24);
        let min_len = min_len.clamp(1, 8);
        MatchModel {
            hist: Vec::new(),
            table: vec![0; size],
            long: vec![0; size],
            mask: size - 1,
            min_len,
            ptr: 0,
            len: 0,
            long_prefix: LONG_LEN as u64,
            short_prefix: min_len as u64,
            pending: None,
        }
    }

    /// Reserves history for `n` more values (optional; the history grows
    /// by itself).
    pub fn reserve(&mut self, n: usize) {
        self.hist.reserve(n);
    }

    /// Forgets everything (as if new), keeping the allocations.
    fn reset(&mut self) {
        self.hist.clear();
        self.table.fill(0);
        self.long.fill(0);
        self.ptr = 0;
        self.len = 0;
        self.long_prefix = LONG_LEN as u64;
        self.short_prefix = self.min_len as u64;
        self.pending = None;
    }

    #[inline(always)]
    fn slot(&self, h: u64) -> usize {
        (h >> 20) as usize & self.mask
    }

    /// Predicted next value and the current match length (0 = no match).
    #[inline(always)]
    pub fn predict(&mut self) -> Option<(i64, usize)> {
        self.settle();
        let (some, v, len) = self.guess();
        some.then_some((v, len))
    }

    /// [`predict`](Self::predict) without the `Option`: (has a
    /// prediction, value, match length). Call [`Self::settle`] first.
    #[inline(always)]
    fn guess(&self) -> (bool, i64, usize) {
        debug_assert!(self.pending.is_none());
        // ptr < hist.len() whenever ptr > 0 (update keeps it so).
        match self.hist.get(self.ptr) {
            Some(&v) if self.ptr > 0 => (true, v, self.len),
            _ => (false, 0, 0),
        }
    }

    /// Length of the common history before `cand` and before the end
    /// (at most [`MAX_VERIFY`]) if it is at least `need`, else 0;
    /// `cand < hist.len()`, `need <= 8`.
    #[inline(always)]
    fn verify(&self, cand: usize, need: usize) -> usize {
        let pos = self.hist.len();
        let lim = MAX_VERIFY.min(cand);
        let (Some(a), Some(b)) = (
            self.hist.get(cand - lim..cand),
            self.hist.get(pos.saturating_sub(lim)..pos),
        ) else {
            return 0;
        };
        if lim < need {
            return 0;
        }
        // The last `need` values first, without a branch per value: most
        // candidates fail here, at an unpredictable place.
        let (a0, a1) = a.split_at(lim - need);
        let (b0, b1) = b.split_at(lim - need);
        let diff = a1.iter().zip(b1).fold(0u64, |d, (x, y)| d | (x ^ y) as u64);
        if diff != 0 {
            return 0;
        }
        need + a0
            .iter()
            .rev()
            .zip(b0.iter().rev())
            .take_while(|(x, y)| x == y)
            .count()
    }

    /// Appends `v` to the history and moves the match on. After a miss the
    /// match keeps going (like LZMA's "rep0" after a literal) unless a hash
    /// finds a longer verified match.
    ///
    /// Only the cheap part happens here: the two hash-table slots are
    /// computed and prefetched, and the lookup that may move the match
    /// ([`Self::settle`]) waits until the model is used again, by which
    /// time the slots are usually in cache. The predictions are the same as
    /// doing everything at once.
    #[inline(always)]
    pub fn update(&mut self, v: i64) {
        self.settle();
        // ptr == 0 implies len == 0, and ptr < hist.len() otherwise. The
        // decisions below are written as few branches as possible (`&` on
        // bools, selects): whether a guess hit is unpredictable.
        let hit = (self.ptr > 0) & (self.hist.get(self.ptr) == Some(&v));
        self.len = (self.len + 1) & (hit as usize).wrapping_neg();
        self.ptr += (self.ptr > 0) as usize;
        self.hist.push(v);
        let pos = self.hist.len();
        if pos > u32::MAX as usize {
            // Positions no longer fit the tables: stop matching.
            self.ptr = 0;
            self.len = 0;
            return;
        }
        let (hl, hs) = (mix(self.long_prefix, v), mix(self.short_prefix, v));
        let (il, is) = (self.slot(hl), self.slot(hs));
        prefetch(&self.long[il]);
        prefetch(&self.table[is]);
        self.pending = Some(Pending { hl, hs, il, is });
        // Hash prefixes for the next update (they depend on the history
        // only, not on the table work).
        if let Some(t) = self.hist.get(pos.wrapping_sub(LONG_LEN - 1)..) {
            self.long_prefix = chain(LONG_LEN as u64, t);
        }
        if let Some(t) = self.hist.get(pos.wrapping_sub(self.min_len - 1)..) {
            self.short_prefix = chain(self.min_len as u64, t);
        }
    }

    /// Does the table work of the last [`Self::update`], if not done yet:
    /// stores the new position in both tables and takes a longer verified
    /// match from them. Every method that reads the match calls it first.
    #[inline(always)]
    pub fn settle(&mut self) {
        let Some(Pending { hl, hs, il, is }) = self.pending.take() else {
            return;
        };
        let pos = self.hist.len();
        // Both table slots are read (and rewritten) first, so the two
        // cache misses overlap. Each slot also keeps the low half of the
        // full hash of the context it was stored for: if that differs from
        // ours, the contexts differ, so `verify` would find fewer than
        // `LONG_LEN` (resp. `min_len`) common values and reject the
        // candidate; checking the tag first gives the same decisions
        // without reading the history at a random place.
        let mut el = 0u64;
        if pos >= LONG_LEN {
            el = core::mem::replace(&mut self.long[il], pos as u64 | (hl as u32 as u64) << 32);
        }
        let mut es = 0u64;
        if pos >= self.min_len {
            es = core::mem::replace(&mut self.table[is], pos as u64 | (hs as u32 as u64) << 32);
        }
        let cand = el as u32 as usize;
        if (self.len < 2 * LONG_LEN)
            & (cand > 0)
            & ((el >> 32) as u32 == hl as u32)
            & (cand < pos)
            & (cand != self.ptr)
        {
            let l = self.verify(cand, LONG_LEN);
            if l >= LONG_LEN && l > self.len {
                self.ptr = cand;
                self.len = l;
            }
        }
        let cand = es as u32 as usize;
        if (self.len < self.min_len)
            & (cand > 0)
            & ((es >> 32) as u32 == hs as u32)
            & (cand < pos)
            & (cand != self.ptr)
        {
            let l = self.verify(cand, self.min_len);
            if l >= self.min_len && l > self.len {
                self.ptr = cand;
                self.len = l;
            }
        }
        if self.ptr >= pos {
            self.ptr = 0;
            self.len = 0;
        }
    }
}

/// Configuration of an [`IntStreamModel`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StreamConfig {
    /// Match model hash length in values (0 = no match model).
    pub match_min_len: usize,
    /// log2 of the match model's hash slots.
    pub match_log2: u32,
    /// Order of the second-guess repeat predictor (0 = none).
    pub rep_order: usize,
    /// log2 of the repeat predictor's slots.
    pub rep_log2: u32,
}

impl Default for StreamConfig {
    fn default() -> Self {
        StreamConfig {
            match_min_len: 2,
            match_log2: 14,
            rep_order: 1,
            rep_log2: 12,
        }
    }
}

/// Contexts of the fallback [`IntModel`]: bucket of the previous value
/// (capped at 19) times its sign.
const STREAM_CONTEXTS: usize = 40;

/// Adaptive model for one stream of signed integers: a match model's
/// prediction, a second guess from a short-context repeat predictor, and
/// [`IntModel`] fallback conditioned on the previous value's bucket. Use
/// one per stream, on a shared or its own [`RangeEncoder`]; the decoder
/// must make the same calls in the same order.
#[derive(Clone, Debug)]
pub struct IntStreamModel {
    ints: IntModel,
    mm: Option<MatchModel>,
    rep: Option<RepeatPredictor>,
    /// Hit flag models, 64 (first guess) and 4 (second guess) per external
    /// context.
    hit1: Vec<BitModel>,
    hit2: Vec<BitModel>,
    /// External contexts (see [`IntStreamModel::with_contexts`]).
    ext: usize,
    /// Buckets of the previous value that select the integer model's
    /// context (the last one takes every larger bucket).
    prev_buckets: usize,
    hits: usize,
    prev: i64,
}

impl Default for IntStreamModel {
    fn default() -> Self {
        Self::new()
    }
}

/// See [`IntStreamModel::guesses`].
#[derive(Clone, Copy)]
struct Guesses {
    has1: bool,
    p1: i64,
    len: usize,
    has2: bool,
    p2: i64,
}

/// Match length bucket: 0..=7 as is, then 8..=11, 12..=15, 16..=23,
/// 24..=31, 32.. (8..=12).
const LEN_BUCKET: [u8; 33] = {
    let mut t = [0u8; 33];
    let mut len = 0;
    while len <= 32 {
        t[len] = match len {
            0..=7 => len as u8,
            8..=11 => 8,
            12..=15 => 9,
            16..=23 => 10,
            24..=31 => 11,
            _ => 12,
        };
        len += 1;
    }
    t
};

/// Context of the first guess's hit flag: match length bucket and the
/// last two hit outcomes.
#[inline(always)]
fn hit1_ctx(len: usize, hits: usize) -> usize {
    ((LEN_BUCKET[len.min(32)] as usize) << 2 | (hits & 3)) & 63
}

/// Context of the second guess's hit flag.
#[inline(always)]
fn hit2_ctx(has1: bool, hits: usize) -> usize {
    (has1 as usize) << 1 | (hits & 1)
}

impl IntStreamModel {
    /// Default configuration ([`StreamConfig::default`]).
    pub fn new() -> Self {
        Self::with_config(StreamConfig::default())
    }

    /// A model with the given predictors.
    pub fn with_config(c: StreamConfig) -> Self {
        Self::with_contexts(c, 1, STREAM_CONTEXTS / 2)
    }

    /// A model with the given predictors and `ext` external contexts (at
    /// least 1), which the caller passes with each value
    /// ([`Self::encode_ext`], [`Self::decode_ext`]): each external context
    /// has its own hit flags and integer-model contexts. The integer
    /// model's context within one is the previous value's bucket, capped
    /// at `prev_buckets - 1`, and its sign. `with_config(c)` is
    /// `with_contexts(c, 1, 20)`.
    pub fn with_contexts(c: StreamConfig, ext: usize, prev_buckets: usize) -> Self {
        let ext = ext.max(1);
        let prev_buckets = prev_buckets.clamp(1, 65);
        IntStreamModel {
            ints: IntModel::with_contexts(ext * 2 * prev_buckets),
            mm: (c.match_min_len > 0).then(|| MatchModel::new(c.match_log2, c.match_min_len)),
            rep: (c.rep_order > 0).then(|| RepeatPredictor::new(c.rep_log2, c.rep_order)),
            hit1: vec![BitModel::new(); 64 * ext],
            hit2: vec![BitModel::new(); 4 * ext],
            ext,
            prev_buckets,
            hits: 0,
            prev: 0,
        }
    }

    /// Reserves match history for `n` more values (8 bytes each), so that
    /// coding a stream of known length does not reallocate it. Optional.
    pub fn reserve(&mut self, n: usize) {
        if let Some(m) = self.mm.as_mut() {
            m.reserve(n);
        }
    }

    /// Forgets everything learned (as if new) but keeps the allocations, for
    /// reuse across blocks.
    pub fn reset(&mut self) {
        self.ints.reset();
        if let Some(m) = self.mm.as_mut() {
            m.reset();
        }
        if let Some(r) = self.rep.as_mut() {
            r.table.fill((0, 0));
            r.hist = [0; 4];
            r.rehash();
        }
        self.hit1.fill(BitModel::new());
        self.hit2.fill(BitModel::new());
        self.hits = 0;
        self.prev = 0;
    }

    /// Integer-model context in external context `e`.
    #[inline(always)]
    fn ctx(&self, e: usize) -> usize {
        e * 2 * self.prev_buckets
            + ((bucket(self.prev).min(self.prev_buckets - 1) << 1) | (self.prev < 0) as usize)
    }

    /// The two guesses: (match model has one, its value, match length,
    /// repeat predictor has one that differs from the first, its value).
    /// Finishes the match model's deferred work ([`MatchModel::settle`]).
    #[inline(always)]
    fn settle(&mut self) {
        if let Some(m) = self.mm.as_mut() {
            m.settle();
        }
    }

    #[inline(always)]
    fn guesses(&self) -> Guesses {
        let (has1, p1, len) = match &self.mm {
            Some(m) => m.guess(),
            None => (false, 0, 0),
        };
        let (has2, p2) = match &self.rep {
            Some(r) => r.guess(),
            None => (false, 0),
        };
        Guesses {
            has1,
            p1,
            len,
            has2: has2 && !(has1 && p1 == p2),
            p2,
        }
    }

    #[inline(always)]
    fn update(&mut self, v: i64) {
        if let Some(m) = self.mm.as_mut() {
            m.update(v);
        }
        if let Some(r) = self.rep.as_mut() {
            r.update(v);
        }
        self.prev = v;
    }

    /// Codes `v`.
    #[inline]
    pub fn encode(&mut self, enc: &mut RangeEncoder, v: i64) {
        self.encode_ext(enc, 0, v)
    }

    /// Codes `v` in external context `e` (clamped to the last one).
    #[inline]
    pub fn encode_ext(&mut self, enc: &mut RangeEncoder, e: usize, v: i64) {
        let e = e.min(self.ext - 1);
        self.settle();
        let g = self.guesses();
        'coded: {
            if g.has1 {
                let hit = g.p1 == v;
                enc.encode_bit(&mut self.hit1[e * 64 + hit1_ctx(g.len, self.hits)], hit);
                self.hits = (self.hits << 1) | hit as usize;
                if hit {
                    break 'coded;
                }
            }
            if g.has2 {
                let hit = g.p2 == v;
                enc.encode_bit(&mut self.hit2[e * 4 + hit2_ctx(g.has1, self.hits)], hit);
                if hit {
                    break 'coded;
                }
            }
            let ctx = self.ctx(e);
            self.ints.encode(enc, ctx, v);
        }
        self.update(v);
    }

    /// Decodes a value.
    #[inline]
    pub fn decode(&mut self, dec: &mut RangeDecoder<'_>) -> i64 {
        self.decode_ext(dec, 0)
    }

    /// Decodes a value coded in external context `e`.
    #[inline]
    pub fn decode_ext(&mut self, dec: &mut RangeDecoder<'_>, e: usize) -> i64 {
        let e = e.min(self.ext - 1);
        self.settle();
        let g = self.guesses();
        let v = 'decoded: {
            if g.has1 {
                let hit = dec.decode_bit(&mut self.hit1[e * 64 + hit1_ctx(g.len, self.hits)]);
                self.hits = (self.hits << 1) | hit as usize;
                if hit {
                    break 'decoded g.p1;
                }
            }
            if g.has2 && dec.decode_bit(&mut self.hit2[e * 4 + hit2_ctx(g.has1, self.hits)]) {
                break 'decoded g.p2;
            }
            let ctx = self.ctx(e);
            self.ints.decode(dec, ctx)
        };
        self.update(v);
        v
    }
}

/// Codes `values` with an [`IntStreamModel`] of configuration `c` on its
/// own range coder.
pub fn encode_ints_adaptive_with(values: &[i64], c: StreamConfig) -> Vec<u8> {
    let mut enc = RangeEncoder::with_capacity(values.len() + 16);
    let mut model = IntStreamModel::with_config(c);
    model.reserve(values.len());
    for &v in values {
        model.encode(&mut enc, v);
    }
    enc.finish()
}

/// Codes a whole stream of signed integers (full `i64` range) with one
/// [`IntStreamModel`] on its own range coder.
pub fn encode_ints_adaptive(values: &[i64]) -> Vec<u8> {
    encode_ints_adaptive_with(values, StreamConfig::default())
}

/// Decodes `n` values written by [`encode_ints_adaptive`], appending them to
/// `out`. `n` must be bounded by the caller (at most `n` values are
/// allocated). Any input gives `Ok` or `Err`, never a panic; a stream that
/// is truncated, inconsistent or longer than its values is an `Err`, and
/// then `out` is restored to its previous length.
pub fn decode_ints_adaptive(buf: &[u8], n: usize, out: &mut Vec<i64>) -> Result<(), crate::Error> {
    let mut dec = RangeDecoder::new(buf)?;
    let mut model = IntStreamModel::new();
    // Bounded by the caller's `n`, like `out`.
    model.reserve(n);
    let start = out.len();
    out.reserve(n);
    for _ in 0..n {
        out.push(model.decode(&mut dec));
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

    #[test]
    fn predictor_learns_repeats() {
        let mut p = RepeatPredictor::new(10, 2);
        assert_eq!(p.predict(), None);
        for &v in &[1, 2, 3, 1, 2] {
            p.update(v);
        }
        assert_eq!(p.predict(), Some(3));
    }

    #[test]
    fn repeated_pattern_is_nearly_free() {
        let pattern: Vec<i64> = (0..500).map(|i| (i * 7919 % 20011) - 10000).collect();
        let vals: Vec<i64> = pattern.iter().cycle().take(500 * 20).copied().collect();
        let once = encode_ints_adaptive(&pattern).len();
        let all = encode_ints_adaptive(&vals).len();
        assert!(all < once * 2, "once {once} all {all}");
        let mut out = Vec::new();
        decode_ints_adaptive(&encode_ints_adaptive(&vals), vals.len(), &mut out).unwrap();
        assert_eq!(out, vals);
    }

    #[test]
    fn reset_model_codes_like_a_new_one() {
        let a: Vec<i64> = (0..3000).map(|i| (i * 31 % 97) - 40).collect();
        let b: Vec<i64> = (0..3000).map(|i| (i * 17 % 89) - 30).collect();
        let mut m = IntStreamModel::new();
        let mut enc = RangeEncoder::new();
        for &v in &a {
            m.encode(&mut enc, v);
        }
        m.reset();
        let mut enc = RangeEncoder::new();
        for &v in &b {
            m.encode(&mut enc, v);
        }
        assert_eq!(enc.finish(), encode_ints_adaptive(&b));
    }

    #[test]
    fn edge_values_and_empty() {
        let vals = [0, i64::MIN, i64::MAX, -1, 1, i64::MIN, i64::MAX, 0, 0];
        let mut out = Vec::new();
        decode_ints_adaptive(&encode_ints_adaptive(&vals), vals.len(), &mut out).unwrap();
        assert_eq!(out, vals);
        out.clear();
        decode_ints_adaptive(&encode_ints_adaptive(&[]), 0, &mut out).unwrap();
        assert!(out.is_empty());
    }

    proptest! {
        #[test]
        fn prop_round_trip(vals in proptest::collection::vec(
            prop_oneof![4 => Just(0i64), 4 => -3i64..4, 2 => -3000i64..3000, 1 => any::<i64>()],
            0..2000), order in 1usize..5, log2 in 4u32..12) {
            let mut enc = RangeEncoder::new();
            let c = StreamConfig { match_min_len: order, match_log2: log2, rep_order: 5 - order, rep_log2: log2 };
            let mut m = IntStreamModel::with_config(c);
            for &v in &vals { m.encode(&mut enc, v); }
            let bytes = enc.finish();
            let mut dec = RangeDecoder::new(&bytes).unwrap();
            let mut m = IntStreamModel::with_config(c);
            for &v in &vals { prop_assert_eq!(m.decode(&mut dec), v); }
            prop_assert!(dec.finish().is_ok());
        }

        #[test]
        fn prop_random_bytes_never_panic(buf in proptest::collection::vec(any::<u8>(), 0..200), n in 0usize..500) {
            let mut out = Vec::new();
            match decode_ints_adaptive(&buf, n, &mut out) {
                Ok(()) => prop_assert_eq!(out.len(), n),
                Err(_) => prop_assert!(out.is_empty()),
            }
        }

        #[test]
        fn prop_truncated_stream_is_error(vals in proptest::collection::vec(-100_000i64..100_000, 1..500), cut in 1usize..8) {
            let bytes = encode_ints_adaptive(&vals);
            let cut = cut.min(bytes.len());
            let mut out = Vec::new();
            prop_assert!(decode_ints_adaptive(&bytes[..bytes.len() - cut], vals.len(), &mut out).is_err());
        }
    }
}
