//! Model 3, "compact" (FORMAT.md 7.3): the G-code model of the embedded
//! profile. One range-coded stream per block, read line by line with a
//! fixed amount of state ([`Model`], 15,400 bytes, allocated once and reset
//! per block), so a decoder needs no memory that grows with the block or
//! line size.
//!
//! The model is written once, generic over a [`Coder`]: the encoder (in
//! `gcz-codec`, `model/compact.rs`) passes the values it wants to code and
//! gets them back; the decoder ([`BlockReader`]) passes placeholders and
//! gets the decoded values. Both therefore see the same contexts, by
//! construction.

use alloc::{boxed::Box, vec, vec::Vec};

use gcz_entropy::{bucket, BitModel, RangeDecoder};
use xxhash_rust::xxh3::Xxh3;

use crate::{Error, Place, Result};

/// Model id of the compact model in a block header.
pub const MODEL_COMPACT: u8 = 3;

/// Nominal block size of the embedded profile (`gcz encode --profile
/// embedded`; blocks hold up to twice this).
pub const EMBEDDED_BLOCK_SIZE: usize = 8 << 10;
/// Largest stored block (magic to CRC) `gcz encode --profile embedded`
/// writes, even for a block the G-code model does not fit (then stored
/// verbatim): twice the block size plus framing and header. What a board
/// reading blocks from a file must be able to hold.
pub const EMBEDDED_MAX_STORED: usize = 2 * EMBEDDED_BLOCK_SIZE + 256;
/// Largest decoded block size accepted by [`crate::Limits::EMBEDDED`]
/// (decoded bytes are streamed, so this costs no memory; it only bounds
/// the work a hostile header can ask for).
pub const EMBEDDED_MAX_DECODED: usize = 1 << 20;

/// Line symbols (FORMAT.md 7.3).
pub const SYM_LF: u8 = 0;
/// End of line `\r\n`.
pub const SYM_CRLF: u8 = 1;
/// End of the block's last line, which has no line ending.
pub const SYM_END: u8 = 2;
/// `;` and a string.
pub const SYM_COMMENT: u8 = 3;
/// ` ;` and a string.
pub const SYM_SP_COMMENT: u8 = 4;
/// A string.
pub const SYM_TEXT: u8 = 5;
/// ` ` letter number: `SYM_FIELD_SP + letter` (letter 0..26 = `A`..`Z`).
pub const SYM_FIELD_SP: u8 = 6;
/// letter number: `SYM_FIELD + letter`.
pub const SYM_FIELD: u8 = 32;
const SYM_LIMIT: u8 = 58;
/// The "previous symbol" at the start of a line.
const SYM_START: u8 = 63;
/// Symbols remembered of the previous line.
const LINE_SYMS: usize = 32;

const X: usize = 23;
const Y: usize = 24;
const Z: usize = 25;
const E: usize = 4;
const F: usize = 5;
const G: usize = 6;
const M: usize = 12;

/// Residual contexts: X 0..4, Y 4..8, E 8..12, Z, F, G, M, others.
const CTX_X: usize = 0;
const CTX_Y: usize = 4;
const CTX_E: usize = 8;
const CTX_Z: usize = 12;
const CTX_F: usize = 13;
const CTX_G: usize = 14;
const CTX_M: usize = 15;
const CTX_OTHER: usize = 16;
const INT_CONTEXTS: usize = 17;

/// Text model: ring of the last `HIST` string bytes, hash table of
/// `1 << TBITS` positions, order-1 trees over `CLASSES` classes of the
/// previous byte.
const HIST: usize = 2048;
const TBITS: u32 = 9;
const CLASSES: usize = 3;

/// Largest number of decimals of a number format.
pub const MAX_DECIMALS: u8 = 15;
/// Longest text a field (` `, letter, number) writes.
pub const MAX_FIELD_LEN: usize = 40;

/// What the model codes through: a range encoder (returns the values it is
/// given) or a range decoder (ignores them and returns what it decodes).
pub use gcz_entropy::Coder;

/// One context of the residual coder (FORMAT.md 7.3): zero flag, sign,
/// bucket `k = floor(log2 |v|)` (5-bit tree over `min(k, 31)`, 6 raw bits
/// of `k - 31` above), the two mantissa bits below the leading one with
/// models indexed by `min(k, 23)`, the rest raw. 424 bytes. The same coder
/// as gcz-entropy's `IntModel`, with fewer mantissa models (and the
/// bucket decoded one decision at a time).
type IntCtx = gcz_entropy::IntCtx<24, false>;

/// How a letter's numbers are written (FORMAT.md 7.1 number writing).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Format {
    /// Fixed-point decimals `D` (0..=15): values are in units of `10^-D`.
    pub decimals: u8,
    /// Always write `D` decimals (else trailing zeros are dropped).
    pub fixed: bool,
    /// Write `.5` instead of `0.5`.
    pub omit_zero: bool,
}

/// 10^0..=10^15, the decimals a model-3 format can name (gcz-gcode's table).
const POW10: &[u64] = gcz_gcode::POW10.split_at(16).0;

/// Writes `v` in format `f` (FORMAT.md 7.1) into `out`, returns the length
/// (at most 37 bytes).
pub fn write_number(v: i64, f: Format, out: &mut [u8; MAX_FIELD_LEN]) -> usize {
    let d = f.decimals.min(MAX_DECIMALS) as usize;
    let mut n = 0;
    if v < 0 {
        out[0] = b'-';
        n = 1;
    }
    let a = v.unsigned_abs();
    let ip = a / POW10[d];
    let mut fp = a % POW10[d];
    let mut nd = d;
    if !f.fixed {
        while nd > 0 && fp.is_multiple_of(10) {
            fp /= 10;
            nd -= 1;
        }
    }
    if !(ip == 0 && nd > 0 && f.omit_zero) {
        let mut digits = [0u8; 20];
        let mut k = 0;
        let mut x = ip;
        loop {
            digits[k] = b'0' + (x % 10) as u8;
            k += 1;
            x /= 10;
            if x == 0 {
                break;
            }
        }
        for i in (0..k).rev() {
            out[n] = digits[i];
            n += 1;
        }
    }
    if nd > 0 {
        out[n] = b'.';
        n += 1;
        for i in (0..nd).rev() {
            out[n + i] = b'0' + (fp % 10) as u8;
            fp /= 10;
        }
        n += nd;
    }
    n
}

fn rescale(v: i64, from: u8, to: u8) -> i64 {
    if to > from {
        v.wrapping_mul(POW10[(to - from) as usize] as i64)
    } else if to < from {
        v / POW10[(from - to) as usize] as i64
    } else {
        v
    }
}

/// Index of the lowest score (ties: the lowest index).
#[inline]
fn argmin(s: &[u32]) -> usize {
    let mut j = 0;
    for k in 1..s.len() {
        if s[k] < s[j] {
            j = k;
        }
    }
    j
}

/// `round(dx * h.dy / h.dx)` (half away from zero, clamped to i64), 0 if
/// `h.dx = 0`.
#[inline]
fn slope(dx: i64, h: [i64; 2]) -> i64 {
    if h[0] == 0 {
        return 0;
    }
    let num = dx as i128 * h[1] as i128;
    let den = h[0] as i128;
    let q = num / den;
    let r = num % den;
    let q = if 2 * r.unsigned_abs() >= den.unsigned_abs() {
        q + if (num < 0) != (den < 0) { -1 } else { 1 }
    } else {
        q
    };
    q.clamp(i64::MIN as i128, i64::MAX as i128) as i64
}

#[inline]
fn text_class(b: u8) -> usize {
    match b {
        b'0'..=b'9' | b'.' | b'-' => 1,
        b'A'..=b'Z' | b'a'..=b'z' => 2,
        _ => 0,
    }
}

/// The fixed-size part of the model state (no heap).
#[derive(Clone)]
struct St {
    // Symbols.
    follow: [u8; 64],
    line: [u8; LINE_SYMS],
    line_len: usize,
    last: [u8; LINE_SYMS],
    last_len: usize,
    prev_sym: u8,
    h1: [BitModel; 64],
    h2: [BitModel; 64],
    sym_tree: [BitModel; 64],
    // Numbers.
    fmt: [Format; 26],
    prev: [i64; 26],
    alt: [i64; 26],
    fmt_bit: [BitModel; 26],
    alt_bit: [BitModel; 26],
    xyz_rel: bool,
    e_rel: bool,
    pos: [i64; 2],
    start: [i64; 2],
    /// The last two non-zero XY moves of a line, newest first.
    hist: [[i64; 2]; 2],
    xscore: [u32; 4],
    yscore: [u32; 3],
    x_seen: bool,
    y_seen: bool,
    rate: [(i64, u64); 16],
    // Text.
    n: u32,
    mlen: u32,
    mptr: u32,
    mhit: [BitModel; 16],
    tprev: u8,
}

impl St {
    fn new() -> Self {
        St {
            follow: [SYM_LF; 64],
            line: [0; LINE_SYMS],
            line_len: 0,
            last: [0; LINE_SYMS],
            last_len: 0,
            prev_sym: SYM_START,
            h1: [BitModel::new(); 64],
            h2: [BitModel::new(); 64],
            sym_tree: [BitModel::new(); 64],
            fmt: [Format {
                decimals: 0,
                fixed: false,
                omit_zero: false,
            }; 26],
            prev: [0; 26],
            alt: [0; 26],
            fmt_bit: [BitModel::new(); 26],
            alt_bit: [BitModel::new(); 26],
            xyz_rel: false,
            e_rel: false,
            pos: [0; 2],
            start: [0; 2],
            hist: [[0; 2]; 2],
            xscore: [0; 4],
            yscore: [0; 3],
            x_seen: false,
            y_seen: false,
            rate: [(0, 0); 16],
            n: 0,
            mlen: 0,
            mptr: 0,
            mhit: [BitModel::new(); 16],
            tprev: b'\n',
        }
    }
}

/// The state of model 3 (FORMAT.md 7.3): symbol, number and text models.
/// Everything is allocated by [`Model::new`]; nothing is allocated after.
pub struct Model {
    st: Box<St>,
    ints: Box<[IntCtx]>,
    hist: Box<[u8]>,
    table: Box<[u16]>,
    order1: Box<[BitModel]>,
}

impl Default for Model {
    fn default() -> Self {
        Self::new()
    }
}

impl Model {
    /// A model in its block-start state.
    pub fn new() -> Self {
        Model {
            st: Box::new(St::new()),
            ints: vec![IntCtx::NEW; INT_CONTEXTS].into_boxed_slice(),
            hist: vec![0u8; HIST].into_boxed_slice(),
            table: vec![0u16; 1 << TBITS].into_boxed_slice(),
            order1: vec![BitModel::new(); CLASSES * 256].into_boxed_slice(),
        }
    }

    /// Back to the block-start state, keeping the allocations.
    pub fn reset(&mut self) {
        *self.st = St::new();
        self.ints.fill(IntCtx::NEW);
        self.hist.fill(0);
        self.table.fill(0);
        self.order1.fill(BitModel::new());
    }

    /// Bytes of heap a model holds (its tables), for budgets and reports.
    pub const HEAP_BYTES: usize = core::mem::size_of::<St>()
        + INT_CONTEXTS * core::mem::size_of::<IntCtx>()
        + HIST
        + (2 << TBITS)
        + CLASSES * 256 * 4;

    /// The current number format of letter `l` (0..26).
    pub fn format(&self, l: usize) -> Format {
        self.st.fmt[l % 26]
    }

    /// Codes a line symbol.
    #[inline]
    pub fn symbol<C: Coder>(&mut self, c: &mut C, s_in: u8) -> u8 {
        let p = (self.st.prev_sym & 63) as usize;
        let p1 = self.st.follow[p];
        let i = self.st.line_len;
        let s = if c.bit(&mut self.st.h1[p], s_in == p1) {
            p1
        } else {
            let p2 = if i < self.st.last_len {
                self.st.last[i]
            } else {
                p1
            };
            if p2 != p1 && c.bit(&mut self.st.h2[p], s_in == p2) {
                p2
            } else {
                let mut m = 1usize;
                for k in (0..6).rev() {
                    let b = c.bit(&mut self.st.sym_tree[m & 63], (s_in >> k) & 1 != 0);
                    m = (m << 1) | b as usize;
                }
                (m - 64) as u8
            }
        };
        self.st.follow[p] = s;
        if i < LINE_SYMS {
            self.st.line[i] = s;
        }
        self.st.line_len = i + 1;
        self.st.prev_sym = s;
        if s <= SYM_END {
            self.st.last = self.st.line;
            self.st.last_len = self.st.line_len.min(LINE_SYMS);
            self.st.line_len = 0;
            self.st.prev_sym = SYM_START;
            let d = [
                self.st.pos[0].wrapping_sub(self.st.start[0]),
                self.st.pos[1].wrapping_sub(self.st.start[1]),
            ];
            if d != [0, 0] {
                self.st.hist[1] = self.st.hist[0];
                self.st.hist[0] = d;
            }
            self.st.start = self.st.pos;
            self.st.x_seen = false;
            self.st.y_seen = false;
        }
        s
    }

    /// Codes one byte of a string (a string ends with `\n`).
    #[inline]
    pub fn text_byte<C: Coder>(&mut self, c: &mut C, b_in: u8) -> u8 {
        const HM: u32 = HIST as u32 - 1;
        let mut b = 0u8;
        let mut hit = false;
        if self.st.mlen > 0 {
            let pb = self.hist[(self.st.mptr & HM) as usize];
            if c.bit(&mut self.st.mhit[self.st.mlen.min(15) as usize], b_in == pb) {
                b = pb;
                hit = true;
            }
        }
        if !hit {
            let base = text_class(self.st.tprev) * 256;
            let tree = &mut self.order1[base..base + 256];
            let mut m = 1usize;
            for k in (0..8).rev() {
                let bit = c.bit(&mut tree[m & 255], (b_in >> k) & 1 != 0);
                m = (m << 1) | bit as usize;
            }
            b = (m - 256) as u8;
            self.st.mlen = 0;
        }
        self.hist[(self.st.n & HM) as usize] = b;
        self.st.n = self.st.n.wrapping_add(1);
        self.st.tprev = b;
        if hit {
            self.st.mlen += 1;
            self.st.mptr = self.st.mptr.wrapping_add(1);
        }
        if self.st.n >= 3 {
            let at = |k: u32| self.hist[(self.st.n.wrapping_sub(k) & HM) as usize];
            let (b1, b2, b3) = (at(1), at(2), at(3));
            let key = (u32::from(b3) << 16 | u32::from(b2) << 8 | u32::from(b1))
                .wrapping_mul(0x9E37_79B1)
                >> (32 - TBITS);
            if self.st.mlen == 0 {
                let cand = self.table[key as usize];
                let dist = u32::from((self.st.n as u16).wrapping_sub(cand));
                if dist >= 1 && dist <= HIST as u32 - 4 {
                    let cp = self.st.n.wrapping_sub(dist);
                    let bt = |k: u32| self.hist[(cp.wrapping_sub(k) & HM) as usize];
                    if cp >= 3 && bt(1) == b1 && bt(2) == b2 && bt(3) == b3 {
                        self.st.mptr = cp;
                        self.st.mlen = 1;
                    }
                }
            }
            self.table[key as usize] = self.st.n as u16;
        }
        b
    }

    /// Codes a number of letter `l` (0..26) whose value is `v_in` in format
    /// `f_in`; returns the value and its format.
    #[inline]
    pub fn number<C: Coder>(
        &mut self,
        c: &mut C,
        l: usize,
        v_in: i64,
        f_in: Format,
    ) -> (i64, Format) {
        let l = l % 26;
        let mut f = self.st.fmt[l];
        if c.bit(&mut self.st.fmt_bit[l], f_in != f) {
            let d = c.direct(u64::from(f_in.decimals), 4) as u8;
            let fixed = c.direct(u64::from(f_in.fixed), 1) != 0;
            let omit_zero = c.direct(u64::from(f_in.omit_zero), 1) != 0;
            let nf = Format {
                decimals: d,
                fixed,
                omit_zero,
            };
            self.st.prev[l] = rescale(self.st.prev[l], f.decimals, d);
            self.st.alt[l] = rescale(self.st.alt[l], f.decimals, d);
            self.st.fmt[l] = nf;
            f = nf;
        }
        let old = self.st.prev[l];
        let rel = match l {
            X | Y | Z => self.st.xyz_rel,
            E => self.st.e_rel,
            _ => false,
        };
        let base = if rel { 0 } else { old };
        let mut pred = base;
        let mut len = 0u64;
        let mut slot = 0usize;
        let mut cand = [0i64; 4];
        let mut nc = 0;
        let ctx = match l {
            X if !self.st.x_seen => {
                let h = &self.st.hist;
                cand = [0, h[0][0], h[1][0].wrapping_neg(), h[1][0]];
                nc = 4;
                let j = argmin(&self.st.xscore);
                pred = base.wrapping_add(cand[j]);
                CTX_X + j
            }
            X => CTX_X,
            Y if !self.st.y_seen && self.st.pos[0] != self.st.start[0] => {
                let dx = self.st.pos[0].wrapping_sub(self.st.start[0]);
                let h = &self.st.hist;
                cand = [0, slope(dx, h[0]), slope(dx, h[1]), 0];
                nc = 3;
                let j = argmin(&self.st.yscore);
                pred = base.wrapping_add(cand[j]);
                CTX_Y + 1 + j
            }
            Y => CTX_Y,
            E => {
                // |dx|, |dy| <= 2^63, so the sum of squares fits in u128.
                let dx = u128::from(self.st.pos[0].wrapping_sub(self.st.start[0]).unsigned_abs());
                let dy = u128::from(self.st.pos[1].wrapping_sub(self.st.start[1]).unsigned_abs());
                len = (dx * dx + dy * dy).isqrt() as u64;
                slot =
                    ((self.st.prev[F] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 60) as usize;
                let (rde, rlen) = self.st.rate[slot];
                let dp = if len > 0 && rlen > 0 {
                    let num = len as u128 * rde as u128 + u128::from(rlen / 2);
                    (num / u128::from(rlen)).min(i64::MAX as u128) as i64
                } else {
                    0
                };
                pred = base.wrapping_add(dp);
                CTX_E
                    + if len == 0 {
                        0
                    } else {
                        match bucket(dp) {
                            0..=7 => 1,
                            8..=10 => 2,
                            _ => 3,
                        }
                    }
            }
            Z => CTX_Z,
            F => CTX_F,
            G => CTX_G,
            M => CTX_M,
            _ => CTX_OTHER,
        };
        let alt = self.st.alt[l];
        let v = if l != E
            && l != X
            && l != Y
            && !rel
            && alt != old
            && c.bit(&mut self.st.alt_bit[l], v_in == alt)
        {
            alt
        } else {
            let r = self.ints[ctx].code(c, v_in.wrapping_sub(pred));
            pred.wrapping_add(r)
        };
        if nc > 0 {
            let d = if rel { v } else { v.wrapping_sub(old) };
            let sc = if l == X {
                &mut self.st.xscore[..]
            } else {
                &mut self.st.yscore[..]
            };
            for (k, s) in sc.iter_mut().enumerate() {
                *s = *s - (*s >> 3) + 16 * bucket(d.wrapping_sub(cand[k])) as u32;
            }
        }
        if v != old {
            self.st.alt[l] = old;
        }
        self.st.prev[l] = v;
        let unit = POW10[f.decimals.min(MAX_DECIMALS) as usize] as i64;
        match l {
            X => {
                self.st.pos[0] = if rel {
                    self.st.pos[0].wrapping_add(v)
                } else {
                    v
                };
                self.st.x_seen = true;
            }
            Y => {
                self.st.y_seen = true;
                self.st.pos[1] = if rel {
                    self.st.pos[1].wrapping_add(v)
                } else {
                    v
                }
            }
            E => {
                let de = if rel { v } else { v.wrapping_sub(old) };
                if len > 0 && de > 0 {
                    let (rde, rlen) = self.st.rate[slot];
                    // Same rate within 1/32 (128-bit cross products):
                    // average it; else start over.
                    let a = de as u128 * u128::from(rlen);
                    let b = rde as u128 * u128::from(len);
                    let near = rlen > 0 && a.abs_diff(b) <= b / 32;
                    let small = rde < 1 << 40 && de < 1 << 40 && rlen < 1 << 40 && len < 1 << 40;
                    self.st.rate[slot] = if near && small {
                        (rde + de, rlen + len)
                    } else {
                        (de, len)
                    };
                }
            }
            G => {
                if v == 90i64.wrapping_mul(unit) {
                    self.st.xyz_rel = false;
                    self.st.e_rel = false;
                } else if v == 91i64.wrapping_mul(unit) {
                    self.st.xyz_rel = true;
                    self.st.e_rel = true;
                }
            }
            M => {
                if v == 82i64.wrapping_mul(unit) {
                    self.st.e_rel = false;
                } else if v == 83i64.wrapping_mul(unit) {
                    self.st.e_rel = true;
                }
            }
            _ => {}
        }
        (v, f)
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Between items of a line (the next thing is a symbol).
    Items,
    /// Inside a string.
    Text,
    /// Inside a string, no byte of it written yet.
    TextFirst,
    /// A verbatim (model 0, stored) block: bytes copied from the stream.
    Raw,
    /// The block is complete.
    Done,
}

/// Decodes one model-3 block, a chunk at a time, into caller buffers of any
/// size (so neither the block nor a line needs to fit anywhere). Created by
/// [`BlockReader::new`] over the block's stream and a [`Model`]; it checks
/// the block's size and xxh3 and that the stream ends exactly where the
/// block does.
pub struct BlockReader<'a, 'm> {
    dec: RangeDecoder<'a>,
    model: &'m mut Model,
    mode: Mode,
    /// Decoded bytes not handed out yet (all but the last item of a chunk).
    pend: [u8; MAX_FIELD_LEN],
    pend_at: u8,
    pend_len: u8,
    /// Bytes of the block still to be produced.
    left: u64,
    hasher: Xxh3,
    xxh3: Option<u64>,
    place: Place,
    /// Model 0: the block's bytes; `raw_at` the next one.
    raw: &'a [u8],
    raw_at: usize,
}

impl<'a, 'm> BlockReader<'a, 'm> {
    /// Starts decoding a block from its header and payload, as the core can:
    /// model 3, or model 0 with a stored stream (both have exactly one
    /// stream, id 0, coding 0). Anything else is [`Error::Unsupported`].
    pub fn open(
        model: &'m mut Model,
        header: &crate::container::BlockHeader,
        payload: &'a [u8],
        place: Place,
    ) -> Result<Self> {
        let s = match header.streams.as_slice() {
            [s] => *s,
            [] if header.decoded_size == 0 && header.model == 0 => crate::container::StreamEntry {
                id: 0,
                coding: 0,
                raw_len: 0,
                coded_len: 0,
            },
            _ => {
                return Err(Error::Unsupported {
                    place,
                    model: header.model,
                    coding: header.streams.first().map_or(0, |s| s.coding),
                })
            }
        };
        if s.coding != 0 || !(header.model == 0 || header.model == MODEL_COMPACT) {
            return Err(Error::Unsupported {
                place,
                model: header.model,
                coding: s.coding,
            });
        }
        if s.id != 0 || s.raw_len != s.coded_len || s.coded_len != payload.len() as u64 {
            return Err(Error::corrupt(
                place,
                "stream table does not match the payload",
            ));
        }
        if header.model == 0 {
            if s.raw_len != header.decoded_size {
                return Err(Error::corrupt(
                    place,
                    "verbatim stream size differs from the block size",
                ));
            }
            Ok(BlockReader {
                dec: RangeDecoder::new(&[0, 0, 0, 0]).map_err(|_| Error::corrupt(place, "?"))?,
                model,
                mode: Mode::Raw,
                pend: [0; MAX_FIELD_LEN],
                pend_at: 0,
                pend_len: 0,
                left: 0,
                hasher: Xxh3::new(),
                xxh3: Some(header.xxh3),
                place,
                raw: payload,
                raw_at: 0,
            })
        } else {
            Self::new(
                model,
                payload,
                header.decoded_size,
                Some(header.xxh3),
                place,
            )
        }
    }

    /// Gives the model back (to decode the next block with it).
    pub fn into_model(self) -> &'m mut Model {
        self.model
    }

    /// Starts decoding a block of `decoded_size` bytes whose xxh3 is
    /// `xxh3` (`None`: not checked here) from its one stream `stream`;
    /// resets `model`.
    pub fn new(
        model: &'m mut Model,
        stream: &'a [u8],
        decoded_size: u64,
        xxh3: Option<u64>,
        place: Place,
    ) -> Result<Self> {
        model.reset();
        let dec = RangeDecoder::new(stream)
            .map_err(|_| Error::corrupt(place, "model 3 stream shorter than 4 bytes"))?;
        Ok(BlockReader {
            dec,
            model,
            // An empty block has no lines, so no symbols.
            mode: if decoded_size == 0 {
                Mode::Done
            } else {
                Mode::Items
            },
            pend: [0; MAX_FIELD_LEN],
            pend_at: 0,
            pend_len: 0,
            left: decoded_size,
            hasher: Xxh3::new(),
            xxh3,
            place,
            raw: &[],
            raw_at: 0,
        })
    }

    /// Bytes of the block not yet handed out.
    pub fn remaining(&self) -> u64 {
        self.left + u64::from(self.pend_len - self.pend_at) + (self.raw.len() - self.raw_at) as u64
    }

    fn take(&mut self, n: usize) -> Result<()> {
        if (n as u64) > self.left {
            return Err(Error::corrupt(
                self.place,
                "model 3 stream decodes past the block's size",
            ));
        }
        self.left -= n as u64;
        Ok(())
    }

    /// Fills `out` with the next bytes of the block; returns how many (0
    /// only at the end of the block, or for an empty `out`). The end is
    /// reported once the whole block has been checked (stream consumed
    /// exactly, xxh3); an error names the block.
    pub fn read(&mut self, out: &mut [u8]) -> Result<usize> {
        self.read_upto(out, false)
    }

    /// Like [`read`](Self::read), but stops after the first `\n`: returns
    /// the bytes written and whether they end a line. A line longer than
    /// `line` comes in several pieces (`false`, then the rest); `(0, _)` is
    /// the end of the block. For firmware that hands lines to its parser.
    pub fn read_line(&mut self, line: &mut [u8]) -> Result<(usize, bool)> {
        let n = self.read_upto(line, true)?;
        Ok((n, n > 0 && line[n - 1] == b'\n'))
    }

    fn read_upto(&mut self, out: &mut [u8], line: bool) -> Result<usize> {
        let mut w = 0;
        let r = self.fill(out, &mut w, line);
        if self.xxh3.is_some() {
            self.hasher.update(&out[..w]);
        }
        r?;
        if w == 0 && !out.is_empty() {
            self.finish_check()?;
        }
        Ok(w)
    }

    fn finish_check(&mut self) -> Result<()> {
        let place = self.place;
        if self.mode == Mode::Raw {
            return self.check_xxh3();
        }
        if self.mode != Mode::Done {
            return Ok(());
        }
        self.dec.clone().finish().map_err(|e| match e {
            gcz_entropy::Error::Truncated { .. } => Error::Truncated { place },
            _ => Error::corrupt(place, "model 3 stream does not end where the block does"),
        })?;
        self.check_xxh3()
    }

    fn check_xxh3(&self) -> Result<()> {
        match self.xxh3 {
            Some(x) if self.hasher.digest() != x => Err(Error::Checksum {
                place: self.place,
                what: "decoded-content xxh3",
            }),
            _ => Ok(()),
        }
    }

    #[inline]
    fn fill(&mut self, out: &mut [u8], w: &mut usize, line: bool) -> Result<()> {
        while *w < out.len() {
            if self.pend_at < self.pend_len {
                let p = &self.pend[self.pend_at as usize..self.pend_len as usize];
                let mut n = p.len().min(out.len() - *w);
                if line {
                    if let Some(i) = p[..n].iter().position(|&b| b == b'\n') {
                        n = i + 1;
                    }
                }
                out[*w..*w + n].copy_from_slice(&p[..n]);
                *w += n;
                self.pend_at += n as u8;
                if line && out[*w - 1] == b'\n' {
                    break;
                }
                continue;
            }
            match self.mode {
                Mode::Done => break,
                Mode::Raw => {
                    let rest = &self.raw[self.raw_at..];
                    let mut n = rest.len().min(out.len() - *w);
                    if n == 0 {
                        break;
                    }
                    let mut nl = false;
                    if line {
                        if let Some(i) = rest[..n].iter().position(|&b| b == b'\n') {
                            n = i + 1;
                            nl = true;
                        }
                    }
                    out[*w..*w + n].copy_from_slice(&rest[..n]);
                    self.raw_at += n;
                    *w += n;
                    if nl {
                        break;
                    }
                }
                Mode::Text | Mode::TextFirst => {
                    let b = self.model.text_byte(&mut self.dec, 0);
                    if b == b'\n' {
                        if self.mode == Mode::TextFirst {
                            return Err(Error::corrupt(
                                self.place,
                                "model 3 stream has an empty text item",
                            ));
                        }
                        self.mode = Mode::Items;
                    } else {
                        self.take(1)?;
                        out[*w] = b;
                        *w += 1;
                        self.mode = Mode::Text;
                    }
                }
                Mode::Items => {
                    let s = self.model.symbol(&mut self.dec, 0);
                    self.item(s)?;
                }
            }
        }
        Ok(())
    }

    #[inline]
    fn item(&mut self, s: u8) -> Result<()> {
        let place = self.place;
        let mut n = 0usize;
        match s {
            SYM_LF => {
                self.pend[0] = b'\n';
                n = 1;
            }
            SYM_CRLF => {
                self.pend[..2].copy_from_slice(b"\r\n");
                n = 2;
            }
            SYM_END => {
                if self.left != 0 {
                    return Err(Error::corrupt(place, "model 3 block ends early"));
                }
                self.mode = Mode::Done;
            }
            SYM_COMMENT => {
                self.pend[0] = b';';
                n = 1;
                self.mode = Mode::Text;
            }
            SYM_SP_COMMENT => {
                self.pend[..2].copy_from_slice(b" ;");
                n = 2;
                self.mode = Mode::Text;
            }
            SYM_TEXT => self.mode = Mode::TextFirst,
            SYM_FIELD_SP..SYM_LIMIT => {
                let (l, sp) = if s >= SYM_FIELD {
                    (s - SYM_FIELD, false)
                } else {
                    (s - SYM_FIELD_SP, true)
                };
                if sp {
                    self.pend[0] = b' ';
                    n = 1;
                }
                self.pend[n] = b'A' + l;
                n += 1;
                let (v, f) = self
                    .model
                    .number(&mut self.dec, l as usize, 0, Format::default());
                let mut num = [0u8; MAX_FIELD_LEN];
                let k = write_number(v, f, &mut num);
                self.pend[n..n + k].copy_from_slice(&num[..k]);
                n += k;
            }
            _ => {
                return Err(Error::corrupt(
                    place,
                    "model 3 stream has an unknown line symbol",
                ))
            }
        }
        self.take(n)?;
        self.pend_at = 0;
        self.pend_len = n as u8;
        if s <= SYM_CRLF && self.left == 0 {
            self.mode = Mode::Done;
        }
        Ok(())
    }
}

/// Decodes a whole model-3 block into `out` (appending), checking it
/// (the xxh3 only if given).
pub fn decode_block(
    model: &mut Model,
    stream: &[u8],
    decoded_size: u64,
    xxh3: Option<u64>,
    place: Place,
    out: &mut Vec<u8>,
) -> Result<()> {
    let size = usize::try_from(decoded_size)
        .map_err(|_| Error::corrupt(place, "block size out of range"))?;
    let start = out.len();
    out.resize(start + size, 0);
    let mut r = BlockReader::new(model, stream, decoded_size, xxh3, place)?;
    let mut at = start;
    loop {
        let n = r.read(&mut out[at..])?;
        at += n;
        if at == out.len() {
            // Reads the end (and runs the checks).
            let mut one = [0u8; 1];
            if r.read(&mut one)? != 0 {
                return Err(Error::corrupt(
                    place,
                    "model 3 stream decodes past the block's size",
                ));
            }
            return Ok(());
        }
        if n == 0 {
            out.truncate(at);
            return Err(Error::corrupt(place, "model 3 block ends early"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::string::String;
    use gcz_entropy::RangeEncoder;
    use proptest::prelude::*;

    const P: Place = Place::Block { n: 5, offset: 99 };

    fn fmt(decimals: u8, fixed: bool, omit_zero: bool) -> Format {
        Format {
            decimals,
            fixed,
            omit_zero,
        }
    }

    fn written(v: i64, f: Format) -> String {
        let mut b = [0u8; MAX_FIELD_LEN];
        let n = write_number(v, f, &mut b);
        String::from_utf8(b[..n].to_vec()).unwrap()
    }

    #[test]
    fn number_writing_as_model_1() {
        // The examples of FORMAT.md 7.1.
        assert_eq!(written(10500, fmt(3, false, false)), "10.5");
        assert_eq!(written(10500, fmt(3, true, false)), "10.500");
        assert_eq!(written(-3124, fmt(5, false, true)), "-.03124");
        assert_eq!(written(0, fmt(3, false, true)), "0");
        assert_eq!(written(0, fmt(2, true, true)), ".00");
        assert_eq!(
            written(i64::MIN, fmt(0, false, false)),
            "-9223372036854775808"
        );
        assert_eq!(
            written(i64::MIN, fmt(15, true, false)),
            "-9223.372036854775808"
        );
    }

    #[test]
    fn slope_rounds_half_away_from_zero() {
        assert_eq!(slope(3, [2, 1]), 2); // 1.5
        assert_eq!(slope(-3, [2, 1]), -2); // -1.5
        assert_eq!(slope(1, [3, 1]), 0); // 0.33
        assert_eq!(slope(5, [0, 7]), 0);
        assert_eq!(slope(i64::MAX, [1, i64::MAX]), i64::MAX); // clamped
        assert_eq!(slope(i64::MIN, [1, i64::MAX]), i64::MIN);
    }

    #[test]
    fn extreme_moves_do_not_overflow() {
        // X and Y moves of 2^63 units: the E rate's length stays in range.
        let f = Format::default();
        let items = [
            It::Sym(SYM_FIELD + 23),
            It::Num(23, i64::MIN, f),
            It::Sym(SYM_FIELD + 24),
            It::Num(24, i64::MIN, f),
            It::Sym(SYM_FIELD + 4),
            It::Num(4, i64::MAX, f),
            It::Sym(SYM_LF),
            It::Sym(SYM_FIELD + 23),
            It::Num(23, i64::MAX, f),
            It::Sym(SYM_FIELD + 24),
            It::Num(24, 7, f),
            It::Sym(SYM_FIELD + 4),
            It::Num(4, i64::MIN, f),
            It::Sym(SYM_LF),
        ];
        let s = code(&items);
        let want = alloc::format!(
            "X{}Y{}E{}\nX{}Y7E{}\n",
            i64::MIN,
            i64::MIN,
            i64::MAX,
            i64::MAX,
            i64::MIN
        );
        assert_eq!(read_all(&s, want.len() as u64, 5).unwrap(), want.as_bytes());
    }

    /// Codes `items` with the model and decodes them back through
    /// `BlockReader` (the encoder and decoder share the model code).
    enum It {
        Sym(u8),
        Num(usize, i64, Format),
        Byte(u8),
    }

    fn code(items: &[It]) -> alloc::vec::Vec<u8> {
        let mut m = Model::new();
        let mut enc = RangeEncoder::new();
        for it in items {
            match *it {
                It::Sym(s) => {
                    m.symbol(&mut enc, s);
                }
                It::Num(l, v, f) => {
                    m.number(&mut enc, l, v, f);
                }
                It::Byte(b) => {
                    m.text_byte(&mut enc, b);
                }
            }
        }
        enc.finish()
    }

    fn read_all(stream: &[u8], size: u64, buf: usize) -> Result<alloc::vec::Vec<u8>> {
        let mut m = Model::new();
        let mut r = BlockReader::new(&mut m, stream, size, None, P)?;
        let mut out = alloc::vec::Vec::new();
        let mut b = vec![0u8; buf];
        loop {
            let n = r.read(&mut b)?;
            if n == 0 {
                return Ok(out);
            }
            out.extend_from_slice(&b[..n]);
        }
    }

    #[test]
    fn block_reader_errors_name_the_block() {
        let f1 = fmt(1, false, false);
        let line = [
            It::Sym(SYM_FIELD + 6),
            It::Num(6, 1, Format::default()),
            It::Sym(SYM_FIELD_SP + 23),
            It::Num(23, 105, f1),
            It::Sym(SYM_LF),
        ];
        let s = code(&line);
        assert_eq!(read_all(&s, 9, 3).unwrap(), b"G1 X10.5\n");
        // The size says less than the stream holds / more than it holds.
        let e = read_all(&s, 5, 3).unwrap_err();
        assert_eq!(e.block(), Some(5));
        assert!(read_all(&s, 20, 3).is_err());
        // Trailing and missing bytes.
        let mut long = s.clone();
        long.push(0);
        assert!(read_all(&long, 9, 3).is_err());
        assert!(read_all(&s[..s.len() - 1], 9, 3).is_err());
        // An unknown symbol, an empty text item.
        assert!(read_all(&code(&[It::Sym(60)]), 9, 3).is_err());
        let e = read_all(&code(&[It::Sym(SYM_TEXT), It::Byte(b'\n')]), 9, 3).unwrap_err();
        assert!(matches!(
            e,
            Error::Corrupt {
                what: "model 3 stream has an empty text item",
                ..
            }
        ));
        // An empty block has no symbols; its stream is an empty coder's.
        assert_eq!(read_all(&code(&[]), 0, 3).unwrap(), b"");
        // End of block before its size.
        assert!(read_all(&code(&[It::Sym(SYM_END)]), 3, 3).is_err());
    }

    #[test]
    fn read_line_stops_after_each_newline() {
        let f1 = fmt(1, false, false);
        let mut items = alloc::vec::Vec::new();
        for _ in 0..3 {
            items.extend([
                It::Sym(SYM_FIELD + 6),
                It::Num(6, 1, Format::default()),
                It::Sym(SYM_FIELD_SP + 23),
                It::Num(23, 105, f1),
                It::Sym(SYM_CRLF),
            ]);
        }
        let s = code(&items);
        let mut m = Model::new();
        let mut r = BlockReader::new(&mut m, &s, 30, None, P).unwrap();
        let mut got = alloc::vec::Vec::new();
        let mut buf = [0u8; 6];
        loop {
            let (n, end) = r.read_line(&mut buf).unwrap();
            if n == 0 {
                break;
            }
            got.push((String::from_utf8(buf[..n].to_vec()).unwrap(), end));
        }
        let want = [("G1 X10", false), (".5\r\n", true)];
        let want: alloc::vec::Vec<(String, bool)> = want
            .iter()
            .cycle()
            .take(6)
            .map(|&(a, b)| (String::from(a), b))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn verbatim_block_through_open() {
        let data = b"hello\x00world";
        // Block 0 stored verbatim (layer 0, no line ends).
        let h = crate::engine::tests::verbatim_header(0, data, 0, 0);
        let mut m = Model::new();
        let mut r = BlockReader::open(&mut m, &h, data, P).unwrap();
        let mut b = [0u8; 4];
        let mut out = alloc::vec::Vec::new();
        loop {
            let n = r.read(&mut b).unwrap();
            if n == 0 {
                break;
            }
            out.extend_from_slice(&b[..n]);
        }
        assert_eq!(out, data);
        // A wrong xxh3 is reported at the end; zstd needs the full decoder.
        let mut bad = h.clone();
        bad.xxh3 ^= 1;
        let mut r = BlockReader::open(&mut m, &bad, data, P).unwrap();
        let mut big = [0u8; 64];
        assert_eq!(r.read(&mut big).unwrap(), data.len());
        assert!(matches!(r.read(&mut big), Err(Error::Checksum { .. })));
        let mut z = h.clone();
        z.streams[0].coding = 1;
        assert!(matches!(
            BlockReader::open(&mut m, &z, data, P),
            Err(Error::Unsupported { .. })
        ));
    }

    proptest! {
        #[test]
        fn numbers_roundtrip(vals in proptest::collection::vec((0usize..26, any::<i64>(), 0u8..16, any::<bool>(), any::<bool>()), 0..200)) {
            let mut items = alloc::vec::Vec::new();
            let mut text = alloc::vec::Vec::new();
            for &(l, v, d, fx, om) in &vals {
                let f = fmt(d, fx, om);
                items.push(It::Sym(SYM_FIELD + l as u8));
                items.push(It::Num(l, v, f));
                items.push(It::Sym(SYM_LF));
                text.push(b'A' + l as u8);
                let mut b = [0u8; MAX_FIELD_LEN];
                let n = write_number(v, f, &mut b);
                text.extend_from_slice(&b[..n]);
                text.push(b'\n');
            }
            let s = code(&items);
            prop_assert_eq!(read_all(&s, text.len() as u64, 13).unwrap(), text);
        }

        #[test]
        fn strings_roundtrip(strings in proptest::collection::vec(proptest::collection::vec(1u8..=255, 0..300), 1..40)) {
            let mut items = alloc::vec::Vec::new();
            let mut text = alloc::vec::Vec::new();
            for s in &strings {
                let s: alloc::vec::Vec<u8> = s.iter().map(|&b| if b == b'\n' { b'x' } else { b }).collect();
                items.push(It::Sym(SYM_COMMENT));
                text.push(b';');
                for &b in &s {
                    items.push(It::Byte(b));
                }
                text.extend_from_slice(&s);
                items.push(It::Byte(b'\n'));
                items.push(It::Sym(SYM_CRLF));
                text.extend_from_slice(b"\r\n");
            }
            let st = code(&items);
            prop_assert_eq!(read_all(&st, text.len() as u64, 1).unwrap(), text);
        }

        #[test]
        fn garbage_never_panics(data in proptest::collection::vec(any::<u8>(), 0..600), size in 0u64..3000) {
            let _ = read_all(&data, size, 17);
        }
    }
}
