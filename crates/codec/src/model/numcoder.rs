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

use gcz_entropy::{
    bucket, BitModel, IntModel, MatchModel, RangeDecoder, RangeEncoder, RepeatPredictor,
};

/// Number of keys: 32 number slots (26 letters, 6 comment keys) on lines
/// with E, 32 on lines without.
pub const KEYS: usize = 64;
/// External contexts per key.
pub const EXT: usize = 18;
/// Contexts from the previous value of the key: bucket (capped) x sign.
const PREV_CTX: usize = 32;

/// log2 of the match model's hash slots.
const MATCH_LOG2: u32 = 14;
/// Match model hash length in values.
const MATCH_MIN: usize = 2;
/// log2 of the repeat predictor's slots.
const REP_LOG2: u32 = 12;
/// Values the repeat predictor's context hashes.
const REP_ORDER: usize = 2;

#[inline(always)]
fn len_bucket(len: usize) -> usize {
    match len {
        0..=7 => len,
        8..=11 => 8,
        12..=15 => 9,
        16..=23 => 10,
        24..=31 => 11,
        _ => 12,
    }
}

/// The adaptive model of one key.
#[derive(Clone, Debug)]
struct KeyModel {
    ints: IntModel,
    mm: MatchModel,
    rep: RepeatPredictor,
    hit1: [BitModel; 64 * EXT],
    hit2: [BitModel; 4 * EXT],
    hits: usize,
    prev: i64,
}

impl KeyModel {
    fn new() -> Self {
        KeyModel {
            ints: IntModel::with_contexts(PREV_CTX * EXT),
            mm: MatchModel::new(MATCH_LOG2, MATCH_MIN),
            rep: RepeatPredictor::new(REP_LOG2, REP_ORDER),
            hit1: [BitModel::new(); 64 * EXT],
            hit2: [BitModel::new(); 4 * EXT],
            hits: 0,
            prev: 0,
        }
    }

    #[inline(always)]
    fn ctx(&self, ext: usize) -> usize {
        let b = bucket(self.prev).min(PREV_CTX / 2 - 1);
        (ext * PREV_CTX) | (b << 1) | (self.prev < 0) as usize
    }

    #[inline(always)]
    fn guesses(&self) -> (Option<(i64, usize)>, Option<i64>) {
        let g1 = self.mm.predict();
        let g2 = self
            .rep
            .predict()
            .filter(|&p| !matches!(g1, Some((q, _)) if q == p));
        (g1, g2)
    }

    #[inline(always)]
    fn update(&mut self, v: i64) {
        self.mm.update(v);
        self.rep.update(v);
        self.prev = v;
    }

    #[inline]
    fn encode(&mut self, enc: &mut RangeEncoder, ext: usize, v: i64) {
        let (g1, g2) = self.guesses();
        let mut done = false;
        if let Some((p, len)) = g1 {
            let hit = p == v;
            let i = ext * 64 + (len_bucket(len) << 2 | (self.hits & 3));
            enc.encode_bit(&mut self.hit1[i], hit);
            self.hits = (self.hits << 1) | hit as usize;
            done = hit;
        }
        if !done {
            if let Some(p) = g2 {
                let hit = p == v;
                let i = ext * 4 + ((g1.is_some() as usize) << 1 | (self.hits & 1));
                enc.encode_bit(&mut self.hit2[i], hit);
                done = hit;
            }
        }
        if !done {
            let c = self.ctx(ext);
            self.ints.encode(enc, c, v);
        }
        self.update(v);
    }

    #[inline]
    fn decode(&mut self, dec: &mut RangeDecoder<'_>, ext: usize) -> i64 {
        let (g1, g2) = self.guesses();
        let mut v = None;
        if let Some((p, len)) = g1 {
            let i = ext * 64 + (len_bucket(len) << 2 | (self.hits & 3));
            let hit = dec.decode_bit(&mut self.hit1[i]);
            self.hits = (self.hits << 1) | hit as usize;
            if hit {
                v = Some(p);
            }
        }
        if v.is_none() {
            if let Some(p) = g2 {
                let i = ext * 4 + ((g1.is_some() as usize) << 1 | (self.hits & 1));
                if dec.decode_bit(&mut self.hit2[i]) {
                    v = Some(p);
                }
            }
        }
        let v = match v {
            Some(v) => v,
            None => {
                let c = self.ctx(ext);
                self.ints.decode(dec, c)
            }
        };
        self.update(v);
        v
    }
}

/// Models for every key of a block, created when a key is first used.
#[derive(Default)]
pub struct NumModels {
    keys: Vec<Option<Box<KeyModel>>>,
}

impl NumModels {
    pub fn new() -> Self {
        NumModels {
            keys: (0..KEYS).map(|_| None).collect(),
        }
    }

    #[inline(always)]
    fn key(&mut self, key: usize) -> &mut KeyModel {
        let slot = &mut self.keys[key % KEYS];
        slot.get_or_insert_with(|| Box::new(KeyModel::new()))
    }

    /// Codes residual `v` of `key` (0..KEYS) in external context `ext` (0..EXT).
    #[inline]
    pub fn encode(&mut self, enc: &mut RangeEncoder, key: usize, ext: usize, v: i64) {
        self.key(key).encode(enc, ext.min(EXT - 1), v)
    }

    /// Decodes a residual of `key` in external context `ext`.
    #[inline]
    pub fn decode(&mut self, dec: &mut RangeDecoder<'_>, key: usize, ext: usize) -> i64 {
        self.key(key).decode(dec, ext.min(EXT - 1))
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
