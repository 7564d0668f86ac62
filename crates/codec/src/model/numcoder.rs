//! Context coding of the columnar model's numbers (stream 5, FORMAT.md 7.2).
//!
//! All number residuals of a block go through *one* range coder, in line
//! order, instead of one stream per letter. Each *key* (letter, and whether
//! the line has an E number) has its own adaptive model, the same three
//! steps as gcz-entropy's `IntStreamModel` (match model over the key's own
//! history, second-guess repeat predictor, integer model conditioned on the
//! previous value of the key), plus an *external context* the columnar
//! model computes from what the decoder already knows when it reaches the
//! number: which X/Y candidate is active, whether this line's X was
//! predicted exactly (for its Y), how large the predicted extrusion is.
//! That joint view is what separate per-letter streams cannot have.

use gcz_entropy::{IntStreamModel, RangeDecoder, RangeEncoder, StreamConfig};

/// Number of keys: 32 number slots (26 letters, 6 comment keys) on lines
/// with E, 32 on lines without.
pub const KEYS: usize = 64;
/// External contexts per key.
pub const EXT: usize = 18;
/// Buckets of the key's previous value in the integer model's contexts.
const PREV_BUCKETS: usize = 16;

/// Each key's predictors: match model (2^14 slots, hash of 2 values) and
/// repeat predictor (2^12 slots, order 2).
const CONFIG: StreamConfig = StreamConfig {
    match_min_len: 2,
    match_log2: 14,
    rep_order: 2,
    rep_log2: 12,
};

/// Models for every key of a block, created when a key is first used.
#[derive(Default)]
pub struct NumModels {
    keys: Vec<Option<Box<IntStreamModel>>>,
}

impl NumModels {
    pub fn new() -> Self {
        NumModels {
            keys: (0..KEYS).map(|_| None).collect(),
        }
    }

    #[inline(always)]
    fn key(&mut self, key: usize) -> &mut IntStreamModel {
        let slot = &mut self.keys[key % KEYS];
        slot.get_or_insert_with(|| {
            Box::new(IntStreamModel::with_contexts(CONFIG, EXT, PREV_BUCKETS))
        })
    }

    /// Reserves match history for `n` values of `key` (an encoder that
    /// knows its counts avoids the history's growth by doubling).
    pub fn reserve(&mut self, key: usize, n: usize) {
        self.key(key).reserve(n)
    }

    /// Codes residual `v` of `key` (0..KEYS) in external context `ext` (0..EXT).
    #[inline]
    pub fn encode(&mut self, enc: &mut RangeEncoder, key: usize, ext: usize, v: i64) {
        self.key(key).encode_ext(enc, ext, v)
    }

    /// Decodes a residual of `key` in external context `ext`.
    #[inline]
    pub fn decode(&mut self, dec: &mut RangeDecoder<'_>, key: usize, ext: usize) -> i64 {
        self.key(key).decode_ext(dec, ext)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip_keys_and_contexts() {
        let vals: Vec<(usize, usize, i64)> = (0..5000i64)
            .map(|i| {
                (
                    (i % 7) as usize * 5 % KEYS,
                    (i % 3) as usize,
                    ((i * 37 % 101) - 50).wrapping_add(if i % 11 == 0 { i64::MIN } else { 0 }),
                )
            })
            .collect();
        let mut enc = RangeEncoder::new();
        let mut m = NumModels::new();
        for &(k, e, v) in &vals {
            m.encode(&mut enc, k, e, v);
        }
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes).unwrap();
        let mut m = NumModels::new();
        for &(k, e, v) in &vals {
            assert_eq!(m.decode(&mut dec, k, e), v);
        }
        dec.finish().unwrap();
    }

    #[test]
    fn garbage_decodes_without_panic() {
        let bytes: Vec<u8> = (0..300u32).map(|i| (i * 97 % 251) as u8).collect();
        if let Ok(mut dec) = RangeDecoder::new(&bytes) {
            let mut m = NumModels::new();
            for i in 0..2000 {
                m.decode(&mut dec, i % KEYS, i % 9);
            }
            assert!(dec.finish().is_err());
        }
    }
}
