//! Fast static coder: per-stream frequency table + 4-way interleaved rANS.
//!
//! Integers are mapped to *tokens* (`u8`) plus raw *extra bits*, like
//! zstd's "code + extra bits" or JPEG XL's hybrid integers: an unsigned
//! value `u < 16` is its own token; a larger one with `k = floor(log2 u)`
//! becomes token `16 + 4 (k - 4) + (two bits below the leading one)` and
//! `k - 2` extra bits. Signed values are zigzag-mapped first. 256 tokens
//! cover the full 64-bit range.
//!
//! Tokens are coded with rANS (32-bit states, 16-bit renormalisation,
//! 12-bit probabilities, 4 interleaved states); the extra bits go to a
//! separate plain bit stream. Stream layout (all of one buffer):
//!
//! ```text
//! n == 0:   (empty)
//! mode 0:   0x00, token                       extra bits...
//! mode 1:   0x01, table, varint(nwords), nwords x u16 LE rANS words, extra bits...
//! mode 2:   0x02, 3 class thresholds, 4 tables, varint(nwords), words, extra bits...
//!           (token i uses table number = how many thresholds token i-1
//!           reaches, token -1 counting as 0; chosen when the estimated
//!           size is at least 1% below mode 1's)
//! table:    bit-packed LSB first, padded to a byte: 8 bits max token T,
//!           then for tokens 0..T: 4-bit bit length L of the frequency and
//!           L-1 bits below its leading one; L = 0 is followed by a 4-bit
//!           count of further zero frequencies. Token T takes the rest of 4096.
//! ```

#![allow(clippy::needless_range_loop)] // index loops over parallel tables read clearer

use crate::bits::{BitReader, BitWriter};
use crate::Error;

/// Probability precision of the static coder's tables.
pub const RANS_PROB_BITS: u32 = 12;
const M: u32 = 1 << RANS_PROB_BITS;
const RANS_L: u32 = 1 << 16;
const LANES: usize = 4;

/// Maps an unsigned value to (token, extra bit count, extra bits).
#[inline(always)]
fn uint_token(u: u64) -> (u8, u32, u64) {
    if u < 16 {
        (u as u8, 0, 0)
    } else {
        let k = 63 - u.leading_zeros();
        let m = (u >> (k - 2)) & 3;
        let tok = 16 + 4 * (k - 4) + m as u32;
        let nb = k - 2;
        (tok as u8, nb, u & ((1u64 << nb) - 1))
    }
}

const fn token_tables() -> ([u64; 256], [u8; 256]) {
    let mut base = [0u64; 256];
    let mut bits = [0u8; 256];
    let mut t = 0usize;
    while t < 256 {
        if t < 16 {
            base[t] = t as u64;
        } else {
            let k = (t as u32 - 16) / 4 + 4;
            let m = (t as u64 - 16) & 3;
            base[t] = (4 | m) << (k - 2);
            bits[t] = (k - 2) as u8;
        }
        t += 1;
    }
    (base, bits)
}

const TOKENS: ([u64; 256], [u8; 256]) = token_tables();
static TOKEN_BASE: [u64; 256] = TOKENS.0;
static TOKEN_BITS: [u8; 256] = TOKENS.1;

/// Zigzag mapping of a signed integer to an unsigned one (0, -1, 1, -2 ->
/// 0, 1, 2, 3): how every signed integer of a `.gcz` stream is stored.
#[inline(always)]
pub fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

/// Inverse of [`zigzag`].
#[inline(always)]
pub fn unzigzag(u: u64) -> i64 {
    ((u >> 1) as i64) ^ -((u & 1) as i64)
}

/// Scales symbol counts to frequencies summing to `M`, every present symbol
/// getting at least 1. Needs at least two present symbols.
fn normalize(counts: &[u32; 256]) -> [u32; 256] {
    let total: u64 = counts.iter().map(|&c| c as u64).sum();
    let mut f = [0u32; 256];
    let mut sum: u32 = 0;
    for s in 0..256 {
        if counts[s] > 0 {
            let x = (counts[s] as u64 * M as u64 + total / 2) / total;
            f[s] = x.clamp(1, (M - 1) as u64) as u32;
            sum += f[s];
        }
    }
    // Fix the sum greedily where it costs the least.
    while sum != M {
        let mut best = usize::MAX;
        let mut best_score = f64::INFINITY;
        for s in 0..256 {
            if counts[s] == 0 {
                continue;
            }
            let c = counts[s] as f64;
            let fs = f[s] as f64;
            let score = if sum < M {
                // Cost change of incrementing (negative = gain).
                -c * ((fs + 1.0) / fs).ln()
            } else {
                if f[s] <= 1 {
                    continue;
                }
                c * (fs / (fs - 1.0)).ln()
            };
            if score < best_score {
                best_score = score;
                best = s;
            }
        }
        if best == usize::MAX {
            break; // cannot happen with >= 2 symbols and <= 256 of them
        }
        if sum < M {
            f[best] += 1;
            sum += 1;
        } else {
            f[best] -= 1;
            sum -= 1;
        }
    }
    f
}

fn write_table(f: &[u32; 256], out: &mut Vec<u8>) {
    let max_tok = (0..256).rev().find(|&s| f[s] > 0).unwrap_or(0);
    let mut w = BitWriter::with_capacity(64);
    w.write(max_tok as u64, 8);
    let mut s = 0;
    while s < max_tok {
        let x = f[s];
        if x == 0 {
            let mut run = 0;
            while run < 15 && s + 1 + run < max_tok && f[s + 1 + run] == 0 {
                run += 1;
            }
            w.write(0, 4);
            w.write(run as u64, 4);
            s += 1 + run;
        } else {
            let l = 32 - x.leading_zeros();
            w.write(l as u64, 4);
            if l >= 2 {
                w.write(x as u64, l - 1);
            }
            s += 1;
        }
    }
    out.extend_from_slice(&w.finish());
}

/// Reads a table at `buf[pos..]`; returns frequencies and the new offset.
fn read_table(buf: &[u8], pos: usize) -> Result<([u32; 256], usize, usize), Error> {
    let rest = buf.get(pos..).unwrap_or(&[]);
    let mut r = BitReader::new(rest, pos);
    let max_tok = r.read32(8) as usize;
    let mut f = [0u32; 256];
    let mut sum = 0u32;
    let mut s = 0;
    let bad = |what| Error::Corrupt { offset: pos, what };
    while s < max_tok {
        let l = r.read32(4) as u32;
        if l == 0 {
            let run = r.read32(4) as usize;
            s += 1 + run;
            if s > max_tok {
                return Err(bad("frequency table zero run past last token"));
            }
        } else {
            if l > RANS_PROB_BITS {
                return Err(bad("frequency too large in table"));
            }
            let x = if l >= 2 {
                (1 << (l - 1)) | r.read32(l - 1) as u32
            } else {
                1
            };
            f[s] = x;
            sum += x;
            if sum >= M {
                return Err(bad("frequencies in table sum past 4096"));
            }
            s += 1;
        }
    }
    f[max_tok] = M - sum;
    if f[max_tok] == M {
        return Err(bad("frequency table has a single token"));
    }
    let used = r.bytes_consumed();
    if used > rest.len() {
        return Err(Error::Truncated { offset: buf.len() });
    }
    Ok((f, pos + used, max_tok))
}

fn write_varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn read_varint(buf: &[u8], pos: &mut usize) -> Result<u64, Error> {
    let start = *pos;
    let mut v = 0u64;
    for i in 0..10 {
        let b = *buf
            .get(*pos)
            .ok_or(Error::Truncated { offset: buf.len() })?;
        *pos += 1;
        v |= ((b & 0x7F) as u64) << (7 * i);
        if b & 0x80 == 0 {
            return Ok(v);
        }
    }
    Err(Error::Corrupt {
        offset: start,
        what: "varint too long",
    })
}

/// Number of tables in context mode (mode 2).
const CTX_TABLES: usize = 4;

/// Estimated bits to code `counts` with frequencies `f`.
fn cost_bits(counts: &[u32; 256], f: &[u32; 256]) -> f64 {
    let mut bits = 0.0;
    for s in 0..256 {
        if counts[s] > 0 {
            bits += counts[s] as f64 * (M as f64 / f[s] as f64).log2();
        }
    }
    bits
}

/// Frequencies for a context table: at least two symbols present (phantom
/// counts of 1 where needed, so any table is valid).
fn normalize_padded(counts: &[u32; 256]) -> [u32; 256] {
    let mut c = *counts;
    let mut s = 0;
    while c.iter().filter(|&&x| x > 0).count() < 2 {
        if c[s] == 0 {
            c[s] = 1;
        }
        s += 1;
    }
    normalize(&c)
}

/// Class boundaries for the context mode: quartiles of the token values.
fn thresholds(counts: &[u32; 256], n: usize) -> [u8; CTX_TABLES - 1] {
    let mut th = [0u8; CTX_TABLES - 1];
    let mut cum = 0usize;
    let mut j = 0;
    for t in 0..256 {
        cum += counts[t] as usize;
        while j < CTX_TABLES - 1 && cum * CTX_TABLES > (j + 1) * n {
            // Tokens above t go to class j + 1.
            th[j] = (t + 1).min(255) as u8;
            j += 1;
        }
    }
    th
}

#[inline(always)]
fn class_table(th: &[u8; CTX_TABLES - 1]) -> [u8; 256] {
    let mut c = [0u8; 256];
    for (t, slot) in c.iter_mut().enumerate() {
        *slot = th.iter().filter(|&&x| t >= x as usize).count() as u8;
    }
    c
}

/// rANS-codes `tokens`, each with the table `tabs[class[i]]`, appending
/// varint(nwords) and the words to `out`.
fn rans_encode(
    tokens: &[u8],
    tabs: &[[u32; 256]],
    classes: impl Fn(usize) -> usize,
    out: &mut Vec<u8>,
) {
    let cums: Vec<[u32; 256]> = tabs
        .iter()
        .map(|f| {
            let mut cum = [0u32; 256];
            let mut c = 0;
            for s in 0..256 {
                cum[s] = c;
                c += f[s];
            }
            cum
        })
        .collect();
    let mut words: Vec<u16> = Vec::with_capacity(tokens.len() / 2 + 2 * LANES);
    let mut st = [RANS_L; LANES];
    for i in (0..tokens.len()).rev() {
        let s = tokens[i] as usize;
        let k = classes(i);
        let x = &mut st[i % LANES];
        let fs = tabs[k][s];
        let x_max = fs << (32 - RANS_PROB_BITS);
        if *x >= x_max {
            words.push(*x as u16);
            *x >>= 16;
        }
        *x = ((*x / fs) << RANS_PROB_BITS) + (*x % fs) + cums[k][s];
    }
    for j in (0..LANES).rev() {
        words.push((st[j] >> 16) as u16);
        words.push(st[j] as u16);
    }
    write_varint(words.len() as u64, out);
    out.reserve(words.len() * 2);
    for &w in words.iter().rev() {
        out.extend_from_slice(&w.to_le_bytes());
    }
}

/// Codes a token sequence (mode byte, table(s), rANS words) into `out`.
/// Picks one table (mode 1) or [`CTX_TABLES`] tables selected by the class
/// of the previous token (mode 2), whichever is estimated smaller.
fn encode_tokens(tokens: &[u8], out: &mut Vec<u8>) {
    if tokens.is_empty() {
        return;
    }
    let mut counts = [0u32; 256];
    for &t in tokens {
        counts[t as usize] += 1;
    }
    if counts.iter().filter(|&&c| c > 0).count() == 1 {
        out.push(0);
        out.push(tokens[0]);
        return;
    }
    let f = normalize(&counts);
    let mut one = Vec::new();
    write_table(&f, &mut one);
    let cost1 = cost_bits(&counts, &f) + 8.0 * one.len() as f64;

    // Context mode candidate.
    let th = thresholds(&counts, tokens.len());
    let class_of = class_table(&th);
    let mut ccounts = [[0u32; 256]; CTX_TABLES];
    let mut prev = 0u8;
    for &t in tokens {
        ccounts[class_of[prev as usize] as usize][t as usize] += 1;
        prev = t;
    }
    let cf: Vec<[u32; 256]> = ccounts.iter().map(normalize_padded).collect();
    let mut hdr2 = th.to_vec();
    for fk in &cf {
        write_table(fk, &mut hdr2);
    }
    let cost2: f64 = ccounts
        .iter()
        .zip(&cf)
        .map(|(c, fk)| cost_bits(c, fk))
        .sum::<f64>()
        + 8.0 * hdr2.len() as f64;

    if cost2 < cost1 * 0.99 {
        out.push(2);
        out.extend_from_slice(&hdr2);
        rans_encode(
            tokens,
            &cf,
            |i| {
                if i == 0 {
                    class_of[0] as usize
                } else {
                    class_of[tokens[i - 1] as usize] as usize
                }
            },
            out,
        );
    } else {
        out.push(1);
        out.extend_from_slice(&one);
        rans_encode(tokens, std::slice::from_ref(&f), |_| 0, out);
    }
}

struct WordReader<'a> {
    buf: &'a [u8],
    pos: usize,
    overrun: bool,
}

impl WordReader<'_> {
    #[inline(always)]
    fn next(&mut self) -> u32 {
        match self.buf.get(self.pos..self.pos + 2) {
            Some(b) => {
                self.pos += 2;
                u16::from_le_bytes([b[0], b[1]]) as u32
            }
            None => {
                self.overrun = true;
                0
            }
        }
    }
}

/// Decodes `n` tokens from `buf`, calling `emit(token, extra_bits_reader)`
/// for each in order. Checks the whole buffer is consumed.
#[inline(always)]
fn decode_tokens<F: FnMut(u8, &mut BitReader<'_>)>(
    buf: &[u8],
    n: usize,
    mut emit: F,
) -> Result<(), Error> {
    if n == 0 {
        if !buf.is_empty() {
            return Err(Error::TrailingBytes {
                offset: 0,
                len: buf.len(),
            });
        }
        return Ok(());
    }
    let mode = *buf.first().ok_or(Error::Truncated { offset: 0 })?;
    match mode {
        0 => {
            let tok = *buf.get(1).ok_or(Error::Truncated { offset: 1 })?;
            let mut bits = BitReader::new(&buf[2..], 2);
            for _ in 0..n {
                emit(tok, &mut bits);
            }
            bits.finish()
        }
        1 => {
            let (f, pos, max_tok) = read_table(buf, 1)?;
            let mut table = vec![0u32; M as usize];
            fill_table(&mut table, &f, max_tok);
            decode_rans::<false, F>(buf, pos, n, &table, &[0; 256], emit)
        }
        2 => {
            let mut th = [0u8; CTX_TABLES - 1];
            let mut pos = 1;
            for t in th.iter_mut() {
                *t = *buf.get(pos).ok_or(Error::Truncated { offset: buf.len() })?;
                pos += 1;
            }
            let class_of = class_table(&th);
            let mut table = vec![0u32; CTX_TABLES * M as usize];
            for k in 0..CTX_TABLES {
                let (f, p, max_tok) = read_table(buf, pos)?;
                pos = p;
                fill_table(
                    &mut table[k * M as usize..(k + 1) * M as usize],
                    &f,
                    max_tok,
                );
            }
            let mut offs = [0u32; 256];
            for t in 0..256 {
                offs[t] = class_of[t] as u32 * M;
            }
            decode_rans::<true, F>(buf, pos, n, &table, &offs, emit)
        }
        _ => Err(Error::Corrupt {
            offset: 0,
            what: "unknown static stream mode",
        }),
    }
}

fn fill_table(table: &mut [u32], f: &[u32; 256], max_tok: usize) {
    let mut cum = 0u32;
    for s in 0..=max_tok {
        for slot in cum..cum + f[s] {
            if let Some(e) = table.get_mut(slot as usize) {
                *e = s as u32 | (f[s] << 8) | ((slot - cum) << 20);
            }
        }
        cum += f[s];
    }
}

/// The rANS part of [`decode_tokens`]: `buf[pos..]` holds varint(nwords),
/// the words and the extra bits. With `CTX`, symbol `i` uses the table at
/// offset `offs[token i-1]` (`offs[0]` for the first).
#[inline(always)]
fn decode_rans<const CTX: bool, F: FnMut(u8, &mut BitReader<'_>)>(
    buf: &[u8],
    mut pos: usize,
    n: usize,
    table: &[u32],
    offs: &[u32; 256],
    mut emit: F,
) -> Result<(), Error> {
    let nwords = read_varint(buf, &mut pos)?;
    let word_start = pos;
    let avail = (buf.len() - pos) as u64 / 2;
    if nwords > avail {
        return Err(Error::Truncated { offset: buf.len() });
    }
    if nwords < 2 * LANES as u64 {
        return Err(Error::Corrupt {
            offset: word_start,
            what: "rANS stream shorter than its final states",
        });
    }
    let words_end = word_start + nwords as usize * 2;
    let mut rd = WordReader {
        buf: &buf[word_start..words_end],
        pos: 0,
        overrun: false,
    };
    let mut st = [0u32; LANES];
    for x in st.iter_mut() {
        let lo = rd.next();
        let hi = rd.next();
        *x = (hi << 16) | lo;
        if *x < RANS_L {
            return Err(Error::Corrupt {
                offset: word_start,
                what: "rANS initial state out of range",
            });
        }
    }
    let mut bits = BitReader::new(&buf[words_end..], words_end);
    let mut base = if CTX { offs[0] as usize } else { 0 };
    let mut i = 0;
    macro_rules! step {
        ($j:expr) => {{
            let x = st[$j];
            let e = if CTX {
                table
                    .get(base + (x & (M - 1)) as usize)
                    .copied()
                    .unwrap_or(0)
            } else {
                table[(x & (M - 1)) as usize]
            };
            let fs = (e >> 8) & 0xFFF;
            let mut y = fs * (x >> RANS_PROB_BITS) + (e >> 20);
            if y < RANS_L {
                y = (y << 16) | rd.next();
            }
            st[$j] = y;
            if CTX {
                base = offs[(e & 0xFF) as usize] as usize;
            }
            emit(e as u8, &mut bits);
        }};
    }
    while i + LANES <= n {
        step!(0);
        step!(1);
        step!(2);
        step!(3);
        i += LANES;
    }
    for j in 0..n - i {
        step!(j);
    }
    if rd.overrun {
        return Err(Error::Truncated {
            offset: buf.len().min(words_end),
        });
    }
    if st.iter().any(|&x| x != RANS_L) {
        return Err(Error::Corrupt {
            offset: word_start + rd.pos,
            what: "rANS final state mismatch",
        });
    }
    if rd.pos != rd.buf.len() {
        return Err(Error::Corrupt {
            offset: word_start + rd.pos,
            what: "unused rANS words",
        });
    }
    bits.finish()
}

fn encode_uint_iter(n: usize, vals: impl Iterator<Item = u64> + Clone) -> Vec<u8> {
    let mut tokens = Vec::with_capacity(n);
    let mut bits = BitWriter::with_capacity(n * 2);
    for u in vals {
        let (t, nb, extra) = uint_token(u);
        tokens.push(t);
        bits.write(extra, nb);
    }
    let mut out = Vec::with_capacity(n * 2 + 64);
    encode_tokens(&tokens, &mut out);
    out.extend_from_slice(&bits.finish());
    out
}

/// Codes signed integers (full `i64` range) with a static per-stream table.
pub fn encode_ints_static(values: &[i64]) -> Vec<u8> {
    encode_uint_iter(values.len(), values.iter().map(|&v| zigzag(v)))
}

/// Codes unsigned integers (full `u64` range) with a static per-stream table.
pub fn encode_uints_static(values: &[u64]) -> Vec<u8> {
    encode_uint_iter(values.len(), values.iter().copied())
}

/// Decodes exactly `n` values written by [`encode_ints_static`] and appends
/// them to `out`. `buf` must be exactly the encoded stream. Any input gives
/// `Ok` or `Err`, never a panic, and at most `n` values are allocated; on
/// `Err`, `out` is restored to its previous length.
pub fn decode_ints_static(buf: &[u8], n: usize, out: &mut Vec<i64>) -> Result<(), Error> {
    let start = out.len();
    out.reserve(n);
    let r = decode_tokens(buf, n, |t, bits| {
        let u = TOKEN_BASE[t as usize] | bits.read(TOKEN_BITS[t as usize] as u32);
        out.push(unzigzag(u));
    });
    if r.is_err() {
        out.truncate(start);
    }
    r
}

/// Decodes exactly `n` values written by [`encode_uints_static`]; see
/// [`decode_ints_static`].
pub fn decode_uints_static(buf: &[u8], n: usize, out: &mut Vec<u64>) -> Result<(), Error> {
    let start = out.len();
    out.reserve(n);
    let r = decode_tokens(buf, n, |t, bits| {
        out.push(TOKEN_BASE[t as usize] | bits.read(TOKEN_BITS[t as usize] as u32));
    });
    if r.is_err() {
        out.truncate(start);
    }
    r
}

/// Codes a byte-symbol stream (command ids, token kinds...) with a static
/// table; no extra bits.
pub fn encode_bytes_static(symbols: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(symbols.len() / 2 + 64);
    encode_tokens(symbols, &mut out);
    out
}

/// Decodes exactly `n` symbols written by [`encode_bytes_static`]; see
/// [`decode_ints_static`].
pub fn decode_bytes_static(buf: &[u8], n: usize, out: &mut Vec<u8>) -> Result<(), Error> {
    let start = out.len();
    out.reserve(n);
    let r = decode_tokens(buf, n, |t, _| out.push(t));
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
    fn tokens_cover_u64() {
        for u in [0u64, 1, 15, 16, 17, 23, 24, 31, 32, 1000, u64::MAX, 1 << 63] {
            let (t, nb, extra) = uint_token(u);
            assert_eq!(TOKEN_BITS[t as usize] as u32, nb);
            assert_eq!(TOKEN_BASE[t as usize] | extra, u, "u={u}");
        }
        assert_eq!(uint_token(u64::MAX).0, 255);
        assert_eq!(uint_token(16), (16, 2, 0));
        assert_eq!(uint_token(31), (19, 2, 3));
        assert_eq!(uint_token(32), (20, 3, 0));
    }

    #[test]
    fn zigzag_edges() {
        for v in [0i64, 1, -1, i64::MAX, i64::MIN, 12345, -12345] {
            assert_eq!(unzigzag(zigzag(v)), v);
        }
        assert_eq!(zigzag(-1), 1);
        assert_eq!(zigzag(1), 2);
    }

    #[test]
    fn normalize_sums_to_m() {
        let mut c = [0u32; 256];
        c[0] = 1_000_000;
        for s in 1..256 {
            c[s] = 1;
        }
        let f = normalize(&c);
        assert_eq!(f.iter().sum::<u32>(), M);
        assert!(f.iter().all(|&x| x >= 1));
        let mut c = [0u32; 256];
        c[3] = 1;
        c[200] = 1;
        let f = normalize(&c);
        assert_eq!(f[3] + f[200], M);
    }

    fn rt_ints(vals: &[i64]) -> Vec<u8> {
        let bytes = encode_ints_static(vals);
        let mut out = vec![-7];
        decode_ints_static(&bytes, vals.len(), &mut out).unwrap();
        assert_eq!(&out[1..], vals);
        bytes
    }

    #[test]
    fn empty_single_and_edges() {
        assert!(rt_ints(&[]).is_empty());
        assert_eq!(rt_ints(&[5; 100]), vec![0, 10]);
        rt_ints(&[7; 100]); // extra bits in single mode
        rt_ints(&[i64::MIN, i64::MAX, 0, -1, 1, i64::MIN + 1]);
        let mut out = Vec::new();
        assert!(decode_ints_static(&[], 1, &mut out).is_err());
        assert!(decode_ints_static(&[0], 0, &mut out).is_err());
    }

    #[test]
    fn skewed_is_small() {
        let vals: Vec<i64> = (0..10_000)
            .map(|i| if i % 20 == 0 { 3 } else { 0 })
            .collect();
        let bytes = rt_ints(&vals);
        // Entropy ~0.29 bits/value -> ~360 bytes.
        assert!(bytes.len() < 500, "{}", bytes.len());
    }

    #[test]
    fn context_mode_used_and_round_trips() {
        // Small after large and large after small: the previous token
        // predicts the next one, so mode 2 must win.
        let mut r = 12345u64;
        let vals: Vec<i64> = (0..5000)
            .map(|i| {
                r = r
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let noise = (r >> 33) as i64 % 50;
                if i % 2 == 0 {
                    noise % 3
                } else {
                    3000 + noise * 40
                }
            })
            .collect();
        let bytes = rt_ints(&vals);
        assert_eq!(bytes[0], 2, "context mode expected");
        let mut one = Vec::new();
        let tokens: Vec<u8> = vals.iter().map(|&v| uint_token(zigzag(v)).0).collect();
        // Mode 1 on the same tokens is larger.
        let f = normalize(&{
            let mut c = [0u32; 256];
            for &t in &tokens {
                c[t as usize] += 1;
            }
            c
        });
        write_table(&f, &mut one);
        rans_encode(&tokens, std::slice::from_ref(&f), |_| 0, &mut one);
        let mut two = Vec::new();
        encode_tokens(&tokens, &mut two);
        assert!(two.len() < one.len(), "{} vs {}", two.len(), one.len());
        // Truncating a mode-2 stream is an error.
        let mut out = Vec::new();
        assert!(decode_ints_static(&bytes[..bytes.len() - 3], vals.len(), &mut out).is_err());
    }

    #[test]
    fn padded_tables_are_valid() {
        let mut c = [0u32; 256];
        let f = normalize_padded(&c);
        assert_eq!(f.iter().sum::<u32>(), M);
        c[0] = 7;
        let f = normalize_padded(&c);
        assert_eq!(f.iter().sum::<u32>(), M);
        // 7 real + 1 phantom count: 7/8 and 1/8 of 4096.
        assert_eq!((f[0], f[1]), (3584, 512));
    }

    #[test]
    fn corruption_detected() {
        let vals: Vec<i64> = (0..1000).map(|i| (i * 37 % 101) - 50).collect();
        let bytes = encode_ints_static(&vals);
        let mut out = Vec::new();
        assert!(decode_ints_static(&bytes[..bytes.len() - 1], vals.len(), &mut out).is_err());
        assert!(out.is_empty());
        let mut long = bytes.clone();
        long.push(0);
        assert!(decode_ints_static(&long, vals.len(), &mut out).is_err());
        assert!(decode_ints_static(&bytes, vals.len() - 1, &mut out).is_err());
    }

    proptest! {
        #[test]
        fn prop_ints_markov(seed in any::<u64>(), n in 0usize..3000) {
            // Token depends on the previous one: exercises mode 2.
            let mut r = seed | 1;
            let mut prev = 0i64;
            let vals: Vec<i64> = (0..n).map(|_| {
                r ^= r << 13; r ^= r >> 7; r ^= r << 17;
                let v = if prev.abs() < 8 { (r % 5000) as i64 - 2500 } else { (r % 7) as i64 - 3 };
                prev = v;
                v
            }).collect();
            rt_ints(&vals);
        }

        #[test]
        fn prop_ints(vals in proptest::collection::vec(any::<i64>(), 0..300)) {
            rt_ints(&vals);
        }

        #[test]
        fn prop_ints_skewed(vals in proptest::collection::vec(
            prop_oneof![8 => Just(0i64), 4 => -3i64..4, 2 => -3000i64..3000, 1 => any::<i64>()],
            0..3000)) {
            rt_ints(&vals);
        }

        #[test]
        fn prop_uints(vals in proptest::collection::vec(any::<u64>(), 0..300)) {
            let bytes = encode_uints_static(&vals);
            let mut out = Vec::new();
            decode_uints_static(&bytes, vals.len(), &mut out).unwrap();
            prop_assert_eq!(out, vals);
        }

        #[test]
        fn prop_bytes(vals in proptest::collection::vec(prop_oneof![5 => 0u8..4, 1 => any::<u8>()], 0..3000)) {
            let bytes = encode_bytes_static(&vals);
            let mut out = Vec::new();
            decode_bytes_static(&bytes, vals.len(), &mut out).unwrap();
            prop_assert_eq!(out, vals);
        }

        #[test]
        fn prop_random_bytes_never_panic(buf in proptest::collection::vec(any::<u8>(), 0..300), n in 0usize..600) {
            let mut out = Vec::new();
            if decode_ints_static(&buf, n, &mut out).is_ok() {
                prop_assert_eq!(out.len(), n);
            } else {
                prop_assert!(out.is_empty());
            }
            let mut out = Vec::new();
            let _ = decode_bytes_static(&buf, n, &mut out);
            prop_assert!(out.len() <= n);
        }

        #[test]
        fn prop_mutated_stream_never_panics(
            vals in proptest::collection::vec(-5000i64..5000, 1..400),
            idx in any::<usize>(), x in 1u8..=255,
        ) {
            let mut bytes = encode_ints_static(&vals);
            let i = idx % bytes.len();
            bytes[i] ^= x;
            let mut out = Vec::new();
            let _ = decode_ints_static(&bytes, vals.len(), &mut out);
        }
    }
}
