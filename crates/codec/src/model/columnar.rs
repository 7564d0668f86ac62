//! The columnar G-code model (model 1).
//!
//! Each line is tokenized (gcz-gcode's lossless tokenizer) and split into
//! a *shape* and its values:
//!
//! * the shape is the line with every number and text replaced by a slot:
//!   `G1 X{X} Y{Y} E{E}\n`. Shapes are listed once per block (stream
//!   [`S_SHAPES`]); each line costs one shape id (stream [`S_LINES`]).
//! * numbers in a slot are integers at a per-letter fixed point (the block's
//!   number format for that letter, stream [`S_FORMATS`]), coded as the
//!   difference to a prediction (the previous value of the same letter; 0
//!   for an axis in relative mode), one stream per letter ([`S_LETTER0`]+i).
//!   A number whose text the format cannot reproduce exactly (`X+1`, `X01`,
//!   `E-0`) becomes text.
//! * comments go to [`S_COMMENTS`], other text (string arguments, Klipper
//!   commands, odd bytes, exceptional numbers) to [`S_TEXT`], each item
//!   ended by `\n` (line text never contains `\n`).
//! * a `*` checksum that matches the line is recomputed, not stored.
//!
//! Decoding replays the shapes. The encoder checks every number by writing
//! it back, so the model is exact by construction; FORMAT.md section 7.1 has
//! the byte layout.

use std::cell::Cell;
use std::collections::HashMap;

use gcz_entropy::bucket;
use gcz_gcode::{lines, Ending, Number, Parser, TokenKind};

use super::numcoder::{NumModels, KEYS};
use super::{Kind, RawStream};
use crate::bytes::{put_varint, zigzag, Cursor};
use crate::{Error, Limits, Place, Result};
use gcz_entropy::{RangeDecoder, RangeEncoder};

/// Shape table.
pub const S_SHAPES: u8 = 0;
/// One shape id per line.
pub const S_LINES: u8 = 1;
/// Comment texts.
pub const S_COMMENTS: u8 = 2;
/// Other texts.
pub const S_TEXT: u8 = 3;
/// Number formats per letter.
pub const S_FORMATS: u8 = 4;
/// Every number residual of the block, context-coded in one range coder
/// (FORMAT.md 7.2); when present, the per-letter streams are absent.
pub const S_NUMBERS: u8 = 5;
/// Thumbnail images as bytes (model 2): the base64 lines after a
/// `; thumbnail begin` marker are stored decoded (FORMAT.md 7.2).
pub const S_THUMBS: u8 = 6;
/// Residuals of letter `A` on lines with an E number (`A + i` for the i-th letter).
pub const S_LETTER0: u8 = 16;
/// Residuals of letter `A` on lines without an E number (travel, setup).
pub const S_LETTER1: u8 = 42;

const OP_END_NONE: u8 = 0;
const OP_END_LF: u8 = 1;
const OP_END_CRLF: u8 = 2;
const OP_LIT: u8 = 3;
const OP_NUM: u8 = 4;
const OP_COMMENT: u8 = 5;
const OP_TEXT: u8 = 6;
const OP_CHK: u8 = 7;
const OP_MODE: u8 = 8;
/// Model 2: a run of base64 lines, `prefix_len: u8, prefix, width: varint`
/// (FORMAT.md 7.2); the image bytes come from [`S_THUMBS`].
const OP_THUMB: u8 = 9;
/// Longest line prefix (`; `) of a thumbnail run.
const MAX_THUMB_PREFIX: usize = 16;
/// Widest base64 line of a thumbnail run.
const MAX_THUMB_WIDTH: u64 = 1 << 16;

/// Number format flags of X and Y: bits 2-3 (`flags >> VARIANT_SHIFT`)
/// name the predictor variant of the letter: 0 plain, 1 move (X) / slope
/// (Y), 2 follow, 3 follow + turn (2 and 3: model 2 only).
const VARIANT_SHIFT: u8 = 2;
/// Format flag of a letter other than E, X, Y (model 2): its numbers are
/// predicted by the last value of the letter on a line of the same shape
/// (FORMAT.md 7.2).
const BY_SHAPE: u8 = 4;
/// The letters the encoder codes by shape: feedrates (travel, feature
/// start, slow-down), temperatures and fan speeds (`M104 S`, `M106 S`),
/// laser power, dwell and progress (`M73 P R`) each keep their own value
/// per kind of line. Not the axes or arc centres.
const BY_SHAPE_LETTERS: &[u8] = b"ABCDFGHLMNOPQRSTUVW";
/// Format flag of a comment key (model 2): its values are predicted by
/// the last value or the last step repeated, whichever scored better.
const KEY_STEP: u8 = 4;

const MODE_G90: u8 = 0;
const MODE_G91: u8 = 1;
const MODE_M82: u8 = 2;
const MODE_M83: u8 = 3;

/// Most fraction digits a format may have.
pub const MAX_DECIMALS: u8 = 12;
const MAX_SHAPES: usize = 1 << 16;

/// How the numbers of one letter are written in a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NumFmt {
    /// Fixed-point decimals: values are integers in units of 10^-decimals.
    pub decimals: u8,
    /// Always exactly `decimals` fraction digits (`%.3f`); otherwise
    /// trailing zeros and a bare `.` are dropped.
    pub fixed: bool,
    /// `|v| < 1` is written without the integer `0` (`.5`, `-.25`).
    pub omit_zero: bool,
}

const POW10: [u64; 19] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
    10_000_000_000,
    100_000_000_000,
    1_000_000_000_000,
    10_000_000_000_000,
    100_000_000_000_000,
    1_000_000_000_000_000,
    10_000_000_000_000_000,
    100_000_000_000_000_000,
    1_000_000_000_000_000_000,
];

#[inline]
fn write_u64(out: &mut Vec<u8>, mut v: u64) {
    let mut buf = [0u8; 20];
    let mut i = 20;
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.extend_from_slice(&buf[i..]);
}

/// `(a / 10^d, a % 10^d)` for `d <= MAX_DECIMALS`, each arm dividing by a
/// constant (a multiplication, not a hardware division: this runs once per
/// decoded number).
#[inline(always)]
fn divmod_pow10(a: u64, d: u8) -> (u64, u64) {
    macro_rules! arms {
        ($($d:literal)*) => {
            match d {
                $($d => (a / POW10[$d], a % POW10[$d]),)*
                _ => {
                    let p = POW10[(d as usize).min(POW10.len() - 1)];
                    (a / p, a % p)
                }
            }
        };
    }
    arms!(0 1 2 3 4 5 6 7 8 9 10 11 12)
}

/// Writes `v / 10^decimals` in format `f`.
#[inline]
pub fn write_num(out: &mut Vec<u8>, v: i64, f: NumFmt) {
    // One fixed-size copy per number (sign, at most 19 integer digits,
    // point, at most MAX_DECIMALS digits fit in 40 bytes).
    let mut buf = [0u8; 40];
    let mut n = 0;
    if v < 0 {
        buf[0] = b'-';
        n = 1;
    }
    let a = v.unsigned_abs();
    let (ip, mut fp) = divmod_pow10(a, f.decimals);
    let mut nd = f.decimals as usize;
    if !f.fixed {
        while nd > 0 && fp.is_multiple_of(10) {
            fp /= 10;
            nd -= 1;
        }
    }
    if ip != 0 || nd == 0 || !f.omit_zero {
        let mut k = 1;
        while k < POW10.len() && ip >= POW10[k] {
            k += 1;
        }
        let mut x = ip;
        for d in buf[n..n + k].iter_mut().rev() {
            *d = b'0' + (x % 10) as u8;
            x /= 10;
        }
        n += k;
    }
    if nd > 0 {
        buf[n] = b'.';
        n += 1;
        let mut x = fp;
        for d in buf[n..n + nd].iter_mut().rev() {
            *d = b'0' + (x % 10) as u8;
            x /= 10;
        }
        n += nd;
    }
    let len = out.len();
    out.extend_from_slice(&buf);
    out.truncate(len + n);
}

/// `x.round() as i64` (half away from zero, saturating, NaN -> 0) without
/// the libm call.
#[inline(always)]
fn round_i64(x: f64) -> i64 {
    let t = x as i64;
    if x.abs() < 4_503_599_627_370_496.0 {
        // Below 2^52 both `t` and `x - t` are exact.
        let f = x - t as f64;
        if f >= 0.5 {
            t + 1
        } else if f <= -0.5 {
            t - 1
        } else {
            t
        }
    } else {
        // Integral, infinite or NaN: truncation is rounding.
        t
    }
}

/// The fixed-point value of `n` at `decimals`, if representable.
#[inline]
fn scaled(n: &Number, decimals: u8) -> Option<i64> {
    if n.decimals > decimals {
        return None;
    }
    let m = n
        .mantissa
        .checked_mul(POW10[(decimals - n.decimals) as usize])?;
    let m = i64::try_from(m).ok()?;
    Some(if n.negative { -m } else { m })
}

#[inline]
fn letter_index(l: u8) -> Option<usize> {
    let u = l.to_ascii_uppercase();
    u.is_ascii_uppercase().then(|| (u - b'A') as usize)
}

/// Per-letter statistics for choosing the block's number formats.
#[derive(Clone, Default)]
struct FmtStats {
    /// [decimals][trailing zero][int-zero class: 0 = int part non-zero or no fraction, 1 = `.5`, 2 = `0.5`]
    bins: [[[u32; 3]; 2]; 13],
    any: bool,
}

impl FmtStats {
    fn add(&mut self, n: &Number) {
        if n.plus || n.leading_zeros > 0 || n.trailing_dot || n.decimals > MAX_DECIMALS {
            return;
        }
        let d = n.decimals as usize;
        let tz = usize::from(d > 0 && n.mantissa.is_multiple_of(10));
        let iz = if d > 0 && n.mantissa < POW10[d] {
            if n.no_int_digit {
                1
            } else {
                2
            }
        } else {
            0
        };
        self.bins[d][tz][iz] += 1;
        self.any = true;
    }

    fn count(&self, f: NumFmt) -> u64 {
        let mut c = 0u64;
        for d in 0..=MAX_DECIMALS as usize {
            for tz in 0..2 {
                for iz in 0..3 {
                    let n = u64::from(self.bins[d][tz][iz]);
                    if n == 0 {
                        continue;
                    }
                    let dec_ok = if f.fixed {
                        d == f.decimals as usize
                    } else {
                        d <= f.decimals as usize && tz == 0
                    };
                    let iz_ok = match iz {
                        1 => f.omit_zero,
                        2 => !f.omit_zero,
                        _ => true,
                    };
                    if dec_ok && iz_ok {
                        c += n;
                    }
                }
            }
        }
        c
    }

    fn best(&self) -> NumFmt {
        let mut best = NumFmt::default();
        let mut best_c = 0;
        for d in 0..=MAX_DECIMALS {
            for fixed in [false, true] {
                for omit_zero in [false, true] {
                    let f = NumFmt {
                        decimals: d,
                        fixed,
                        omit_zero,
                    };
                    let c = self.count(f);
                    if c > best_c {
                        best_c = c;
                        best = f;
                    }
                }
            }
        }
        best
    }
}

const LX: usize = 23;
const LY: usize = 24;
const LZ: usize = 25;
const LE: usize = 4;
const LF: usize = 5;
/// Extrusion-rate slots (one per feature type, selected by a hash of the
/// `;TYPE:`/`;FEATURE:` comment).
const FEATURES: usize = 16;

/// `1 - pi/4`: a line of width w and height h has the cross-section
/// `h * (w - h * AREA_K)` (rectangle with half-round sides).
const AREA_K: f64 = 0.214_601_836_602_551_72;

/// The decimal number `b` (Rust's correctly rounded `f64` parse), 0 if it is
/// not one.
fn parse_f64(b: &[u8]) -> f64 {
    std::str::from_utf8(b)
        .ok()
        .and_then(|t| t.parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .unwrap_or(0.0)
}

/// One letter's residuals under each X/Y predictor variant.
type VariantValues = [Residuals; 4];

/// Residuals in 4 bytes each (the encoder holds a block's X and Y
/// residuals under all four variants until it has chosen one): those that
/// do not fit an `i32` (or are `i32::MIN`, the marker) are kept aside with
/// their index.
#[derive(Default)]
struct Residuals {
    small: Vec<i32>,
    /// (index, value) of the marked entries, in index order.
    big: Vec<(usize, i64)>,
}

impl Residuals {
    fn push(&mut self, r: i64) {
        match i32::try_from(r) {
            Ok(x) if x != i32::MIN => self.small.push(x),
            _ => {
                self.big.push((self.small.len(), r));
                self.small.push(i32::MIN);
            }
        }
    }

    fn len(&self) -> usize {
        self.small.len()
    }

    #[inline]
    fn get(&self, i: usize) -> i64 {
        match self.small[i] {
            i32::MIN => self.big[self.big.partition_point(|&(j, _)| j < i)].1,
            x => i64::from(x),
        }
    }

    /// Entries `at..at + n` as `i64`s.
    fn run(&self, at: usize, n: usize) -> Vec<i64> {
        (at..at + n).map(|i| self.get(i)).collect()
    }
}

/// A number of a block as the encoder holds it until the X/Y variants are
/// chosen: its key, X hits (for a Y), context under each variant, and its
/// residual (the same under every variant) or, for X and Y, its index in
/// the per-variant residuals.
#[derive(Clone, Copy)]
struct NumEntry {
    key: u8,
    hits: u8,
    ext: [u8; 4],
    v: i64,
}

impl NumEntry {
    /// The residual under variant `w`.
    #[inline]
    fn residual(&self, xy: &[[VariantValues; 2]; 2], w: usize) -> i64 {
        let (class, li) = (self.key as usize / NL, self.key as usize % NL);
        if li == LX || li == LY {
            xy[li - LX][class][w].get(self.v as usize)
        } else {
            self.v
        }
    }
}

/// Values per stream the encoder trial-codes to choose the X/Y predictors.
const TRIAL: usize = 16384;
/// Runs the trial values are taken from.
const TRIAL_CHUNKS: usize = 2;

/// Index of the lowest score (ties: the lowest index).
#[inline]
fn best_score(s: &[u32]) -> usize {
    let mut b = 0;
    for i in 1..s.len() {
        if s[i] < s[b] {
            b = i;
        }
    }
    b
}

/// Number slots: the letters `A`..`Z` (0..26), then (model 2) the numbers
/// of the comment keys in [`COMMENT_KEYS`] (26..32).
const NL: usize = 32;

/// Comment keys whose number model 2 codes as a number (`;WIDTH:0.45`,
/// `; LINE_WIDTH: 0.42`), in pseudo-letter order, and what the extrusion
/// predictor takes from them (1 width, 2 height, 0 nothing).
const COMMENT_KEYS: [(&[u8], u8); 6] = [
    (b"WIDTH", 1),
    (b"HEIGHT", 2),
    (b"LINE_WIDTH", 1),
    (b"LAYER_HEIGHT", 2),
    (b"Z", 0),
    (b"Z_HEIGHT", 0),
];

/// The comment key index and the offset of the number's text, if comment
/// `c` is `;`, an optional space, a key of [`COMMENT_KEYS`], `:`, an
/// optional space and one number that ends the comment.
fn comment_number(c: &[u8]) -> Option<(usize, usize)> {
    let mut i = 1;
    if c.get(i) == Some(&b' ') {
        i += 1;
    }
    let colon = i + memchr::memchr(b':', c.get(i..)?)?;
    let key = &c[i..colon];
    let ki = COMMENT_KEYS.iter().position(|(k, _)| *k == key)?;
    let mut at = colon + 1;
    if c.get(at) == Some(&b' ') {
        at += 1;
    }
    let (_, used) = Number::parse(c.get(at..)?)?;
    (c.first() == Some(&b';') && used > 0 && at + used == c.len()).then_some((ki, at))
}

/// The byte naming number slot `li` in the number format stream: `A`..`Z`,
/// then `a`.. for the comment keys.
fn letter_byte(li: usize) -> u8 {
    if li < 26 {
        b'A' + li as u8
    } else {
        b'a' + (li - 26) as u8
    }
}

/// Relative change of a feature's extrusion rate that restarts its
/// average (model 2).
const RATE_CHANGE: f64 = 0.02;

/// The follow predictor trusts its expected point within
/// `2^(cell shift - NEAR_SHIFT)` units.
const NEAR_SHIFT: u32 = 4;

/// Most points a layer's path keeps for the follow predictor.
const MAX_PATH_POINTS: usize = 1 << 18;
/// Buckets of the follow predictor's hash grid.
const GRID_BUCKETS: usize = 1 << 12;
/// Format flag of X (model 2, bit 4): on lines without E, the follow move
/// is the previous layer's travel that started nearest (FORMAT.md 7.2).
const TRAVEL_FOLLOW: u8 = 16;
/// Travels kept per layer, and the buckets of their grid.
const MAX_TRAVELS: usize = 1 << 16;
const TRAVEL_BUCKETS: usize = 1 << 10;

/// log2 of the follow grid's cell size for a letter with `decimals`
/// fraction digits: the largest power of two not above one mm's units.
fn cell_shift(decimals: u8) -> u32 {
    POW10[decimals.min(18) as usize].ilog2()
}

/// `h0` rotated by the angle from `h1` to `h0` (`[0, 0]` if either is
/// zero), in f64.
#[inline]
fn turn(h0: [i64; 2], h1: [i64; 2]) -> [f64; 2] {
    let (a, b) = (h0[0] as f64, h0[1] as f64);
    let (c, d) = (h1[0] as f64, h1[1] as f64);
    let n = (a * a + b * b).sqrt() * (c * c + d * d).sqrt();
    if !(n > 0.0 && n.is_finite()) {
        return [0.0, 0.0];
    }
    let re = (a * c + b * d) / n;
    let im = (b * c - a * d) / n;
    [a * re - b * im, a * im + b * re]
}

/// Hash bucket of grid cell `(cx, cy)`.
#[inline(always)]
fn bucket_of(cx: i64, cy: i64) -> usize {
    let h = (cx as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((cy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
    (h >> 52) as usize & (GRID_BUCKETS - 1)
}

/// A hash grid over a list of points (the follow and travel grids of
/// FORMAT.md 7.2): cells of `2^sx x 2^sy` units, `bucket_of` the cell
/// masked to the grid's bucket count, each bucket a chain of point indices.
#[derive(Clone, Default)]
struct PointGrid {
    /// Bucket heads and chain links (`u32::MAX` ends a chain).
    head: Vec<u32>,
    next: Vec<u32>,
}

impl PointGrid {
    /// Rebuilds the grid over `pts` (in order: each point is put at the
    /// head of its bucket's chain) with `buckets` (a power of two) buckets.
    fn rebuild(&mut self, buckets: usize, sx: u32, sy: u32, pts: impl Iterator<Item = [i64; 2]>) {
        self.head.clear();
        self.head.resize(buckets, u32::MAX);
        self.next.clear();
        for (i, [x, y]) in pts.enumerate() {
            let c = bucket_of(x >> sx, y >> sy) & (buckets - 1);
            self.next.push(self.head[c]);
            self.head[c] = i as u32;
        }
    }

    /// The index of the point with the smallest `|dx| + |dy|` to `p` among
    /// the chains of the 9 cells around it (ties: the lowest index);
    /// `usize::MAX` if they are empty. `at(k)` is point `k`.
    #[inline(always)]
    fn nearest(&self, p: [i64; 2], sx: u32, sy: u32, at: impl Fn(usize) -> [i64; 2]) -> usize {
        if self.head.is_empty() {
            return usize::MAX;
        }
        let mask = self.head.len() - 1;
        let [x, y] = p;
        let (cx, cy) = (x >> sx, y >> sy);
        let mut best = usize::MAX;
        let mut best_d = u64::MAX;
        for dy in [-1i64, 0, 1] {
            for dx in [-1i64, 0, 1] {
                let mut i = self.head[bucket_of(cx.wrapping_add(dx), cy.wrapping_add(dy)) & mask];
                while i != u32::MAX {
                    let k = i as usize;
                    let q = at(k);
                    let d = q[0]
                        .wrapping_sub(x)
                        .unsigned_abs()
                        .saturating_add(q[1].wrapping_sub(y).unsigned_abs());
                    if d < best_d || (d == best_d && k < best) {
                        best_d = d;
                        best = k;
                    }
                    i = self.next[k];
                }
            }
        }
        best
    }
}

/// Prediction state shared by encoder and decoder (FORMAT.md 7.1).
#[derive(Clone)]
struct Predictor {
    prev: [i64; NL],
    rel_xyz: bool,
    rel_e: bool,
    /// Absolute X, Y (in their fixed-point units).
    pos: [i64; 2],
    /// `pos` at the start of the current line.
    start: [i64; 2],
    /// mm per unit of X and Y; units of E per mm.
    mm_x: f64,
    mm_y: f64,
    e_per_mm_unit: f64,
    /// Extrusion per mm of XY travel (mm of E / mm), per feature.
    rate: [f64; FEATURES],
    feature: usize,
    /// The last two non-zero XY moves (`pos - start` at line end), newest first.
    hist: [[i64; 2]; 2],
    /// The last [`Self::slopes`] call: `dx`, `hist` and the result (any
    /// `hist` with `dx == 0` gives `[0, 0]`, so the start value is valid).
    slope_memo: Cell<(i64, [[i64; 2]; 2], [i64; 2])>,
    /// Decayed costs of the Y predictors (0: no change, 1: slope of
    /// `hist[0]`, 2: slope of `hist[1]`).
    score: [u32; 3],
    /// A Y number was already read on this line.
    y_seen: bool,
    /// Decayed costs of the X predictors (no change, `hist[0].x`,
    /// `-hist[1].x`, `hist[1].x`).
    x_score: [u32; 4],
    /// An X number was already read on this line.
    x_seen: bool,
    /// Model 2 rules (FORMAT.md 7.2): averaged extrusion rates.
    v2: bool,
    /// The first X of this line was predicted exactly (model 2; set by the
    /// caller, which knows the residual).
    x_hit: bool,
    /// Keep the scores of every X/Y variant (the encoder), not only the
    /// block's (a decoder).
    all_variants: bool,
    /// A `;TYPE:`/`;FEATURE:` comment was seen in this block.
    typed: bool,
    /// `10^D` of each comment key's number format.
    key_unit: [f64; NL - 26],
    /// Per feature: sums of rate x length and of length since the rate last
    /// changed by more than [`RATE_CHANGE`] (model 2).
    esum: [[f64; 2]; FEATURES],
    /// Decayed costs of the follow-mode X predictors (the four above, then
    /// the follow move) and Y predictors (no change, the two slopes, the
    /// follow move).
    xf_score: [u32; 5],
    yf_score: [u32; 4],
    /// The same with the turn predictor (variant 3): X and Y candidates as
    /// above plus the turned move.
    xt_score: [u32; 6],
    yt_score: [u32; 8],
    /// The next move if it turns like the last one did (`hist[0]` rotated
    /// by the angle from `hist[1]` to `hist[0]`), in X and Y units.
    rot: [f64; 2],
    /// Active X / Y predictor variant: 0 plain, 1 move/slope, 2 follow.
    xv: u8,
    yv: u8,
    /// Keep the previous-layer path (a block with X_FOLLOW or Y_FOLLOW; the
    /// encoder always does).
    follow_on: bool,
    /// The follow move of this line (`[0, 0]` if none).
    fol: [i64; 2],
    /// TRAVEL_FOLLOW: the travels (start x, y, end x, y) of the current
    /// and of the reference layer, and a hash grid over the reference's
    /// starts.
    travel_on: bool,
    /// The follow-mode scores (xf, yf, xt, yt) of the other kind of line
    /// (travels / lines with E), swapped in when the kind changes.
    alt_scores: ([u32; 5], [u32; 4], [u32; 6], [u32; 8]),
    on_travel: bool,
    cur_trv: Vec<[i64; 4]>,
    ref_trv: Vec<[i64; 4]>,
    trv_grid: PointGrid,
    /// Absolute Z in Z units.
    zpos: i64,
    /// Extrusion path of the current and of the reference layer.
    cur_pts: Vec<[i64; 2]>,
    ref_pts: Vec<[i64; 2]>,
    /// Z of `cur_pts`, once set.
    cur_z: Option<i64>,
    /// Index into `ref_pts` expected next (`usize::MAX`: none).
    ptr: usize,
    /// Hash grid over `ref_pts`.
    grid: PointGrid,
    /// log2 of the grid cell size in X and Y units.
    sx: u32,
    sy: u32,
    /// Comment keys with `KEY_STEP`: the value before `prev`, and the
    /// decayed costs of the two candidates (no change, the last step).
    key_lin: [bool; NL - 26],
    key_prev2: [i64; NL - 26],
    key_score: [[u32; 2]; NL - 26],
    /// Last `;WIDTH:` and `;HEIGHT:` comment values (0 = none yet).
    width: f64,
    height: f64,
    /// Cross-section factor of the extrusion (`width - height * (1 - pi/4)`,
    /// 1 without a usable width); `rate` is per unit of it.
    area: f64,
}

impl Predictor {
    fn new(fmts: &[NumFmt; NL], v2: bool) -> Self {
        let unit = |li: usize| 1.0 / POW10[fmts[li].decimals as usize] as f64;
        Predictor {
            prev: [0; NL],
            rel_xyz: false,
            rel_e: false,
            pos: [0; 2],
            start: [0; 2],
            mm_x: unit(LX),
            mm_y: unit(LY),
            e_per_mm_unit: POW10[fmts[LE].decimals as usize] as f64,
            rate: [0.0; FEATURES],
            feature: 0,
            hist: [[0; 2]; 2],
            slope_memo: Cell::new((0, [[0; 2]; 2], [0, 0])),
            score: [0; 3],
            y_seen: false,
            x_score: [0; 4],
            x_seen: false,
            width: 0.0,
            height: 0.0,
            area: 1.0,
            key_lin: [false; NL - 26],
            key_prev2: [0; NL - 26],
            key_score: [[0; 2]; NL - 26],
            v2,
            typed: false,
            all_variants: true,
            x_hit: false,
            key_unit: std::array::from_fn(|k| POW10[fmts[26 + k].decimals as usize] as f64),
            xf_score: [0; 5],
            xt_score: [0; 6],
            yt_score: [0; 8],
            rot: [0.0; 2],
            esum: [[0.0; 2]; FEATURES],
            yf_score: [0; 4],
            xv: 0,
            yv: 0,
            follow_on: false,
            fol: [0; 2],
            travel_on: false,
            alt_scores: ([0; 5], [0; 4], [0; 6], [0; 8]),
            on_travel: false,
            cur_trv: Vec::new(),
            ref_trv: Vec::new(),
            trv_grid: PointGrid::default(),
            zpos: 0,
            cur_pts: Vec::new(),
            ref_pts: Vec::new(),
            cur_z: None,
            ptr: usize::MAX,
            grid: PointGrid::default(),
            sx: cell_shift(fmts[LX].decimals),
            sy: cell_shift(fmts[LY].decimals),
        }
    }

    /// Sets the active X / Y predictor variants from the block's format
    /// flags.
    fn set_variants(&mut self, xv: u8, yv: u8) {
        self.xv = xv;
        self.yv = yv;
        self.all_variants = false;
        self.follow_on = xv >= 2 || yv >= 2;
    }

    /// Start of a line; `has_e`: the line has an E number (its shape has
    /// an E slot).
    #[inline]
    fn line_start(&mut self, has_e: bool) {
        self.start = self.pos;
        self.y_seen = false;
        self.x_seen = false;
        self.x_hit = false;
        if self.follow_on {
            if has_e && self.cur_z != Some(self.zpos) {
                if !self.cur_pts.is_empty() {
                    self.new_reference();
                }
                self.cur_z = Some(self.zpos);
            }
            if self.travel_on && self.on_travel == has_e {
                // Travels and extrusions keep their own follow scores.
                self.on_travel = !has_e;
                std::mem::swap(&mut self.xf_score, &mut self.alt_scores.0);
                std::mem::swap(&mut self.yf_score, &mut self.alt_scores.1);
                std::mem::swap(&mut self.xt_score, &mut self.alt_scores.2);
                std::mem::swap(&mut self.yt_score, &mut self.alt_scores.3);
            }
            self.fol = if self.travel_on && !has_e {
                self.travel_move()
            } else {
                self.follow_move()
            };
        }
    }

    #[inline]
    fn line_end(&mut self, has_e: bool) {
        let d = [
            self.pos[0].wrapping_sub(self.start[0]),
            self.pos[1].wrapping_sub(self.start[1]),
        ];
        if d != [0, 0] {
            self.hist[1] = self.hist[0];
            self.hist[0] = d;
            if self.follow_on {
                self.rot = turn(self.hist[0], self.hist[1]);
            }
            if self.travel_on && !has_e && self.cur_trv.len() < MAX_TRAVELS {
                let (a, b) = (self.start, self.pos);
                self.cur_trv.push([a[0], a[1], b[0], b[1]]);
            }
            if self.follow_on && has_e && self.cur_pts.len() + 2 <= MAX_PATH_POINTS {
                if self.cur_pts.last() != Some(&self.start) {
                    self.cur_pts.push(self.start);
                }
                self.cur_pts.push(self.pos);
            }
        }
    }

    /// The current layer's path becomes the reference.
    fn new_reference(&mut self) {
        std::mem::swap(&mut self.ref_pts, &mut self.cur_pts);
        self.cur_pts.clear();
        self.ptr = usize::MAX;
        let (sx, sy) = (self.sx, self.sy);
        self.grid
            .rebuild(GRID_BUCKETS, sx, sy, self.ref_pts.iter().copied());
        if self.travel_on {
            std::mem::swap(&mut self.ref_trv, &mut self.cur_trv);
            self.cur_trv.clear();
            self.trv_grid.rebuild(
                TRAVEL_BUCKETS,
                sx,
                sy,
                self.ref_trv.iter().map(|t| [t[0], t[1]]),
            );
        }
    }

    /// The follow move of a line without E (TRAVEL_FOLLOW): the move of the
    /// reference layer's travel whose start is nearest to `start` among
    /// those in the 3 x 3 grid cells around it (ties: the lowest index);
    /// `[0, 0]` if none.
    fn travel_move(&self) -> [i64; 2] {
        if self.ref_trv.is_empty() {
            return [0, 0];
        }
        let best = self.trv_grid.nearest(self.start, self.sx, self.sy, |k| {
            [self.ref_trv[k][0], self.ref_trv[k][1]]
        });
        match self.ref_trv.get(best) {
            Some(t) => [t[2].wrapping_sub(t[0]), t[3].wrapping_sub(t[1])],
            None => [0, 0],
        }
    }

    /// The follow move for a line starting at `start`: the step after the
    /// reference point that continues the expected one (or, failing that,
    /// the nearest in the 3 x 3 grid cells around `start`).
    #[inline]
    fn follow_move(&mut self) -> [i64; 2] {
        let n = self.ref_pts.len();
        if n == 0 {
            return [0, 0];
        }
        let [x, y] = self.start;
        // The expected point counts only if it is within 1/16 of a cell
        // (otherwise the nearest point predicts better).
        let near = |p: [i64; 2]| {
            (p[0].wrapping_sub(x).unsigned_abs() >> self.sx.saturating_sub(NEAR_SHIFT)) == 0
                && (p[1].wrapping_sub(y).unsigned_abs() >> self.sy.saturating_sub(NEAR_SHIFT)) == 0
        };
        let k = if self.ptr < n && near(self.ref_pts[self.ptr]) {
            self.ptr
        } else {
            self.grid
                .nearest(self.start, self.sx, self.sy, |k| self.ref_pts[k])
        };
        if k < n && k + 1 < n {
            self.ptr = k + 1;
            let (a, b) = (self.ref_pts[k], self.ref_pts[k + 1]);
            [b[0].wrapping_sub(a[0]), b[1].wrapping_sub(a[1])]
        } else {
            self.ptr = usize::MAX;
            [0, 0]
        }
    }

    /// The slope predictions `[dx * h0.y / h0.x, dx * h1.y / h1.x]` of a
    /// Y after an X move of `dx` on this line (rounded half away from zero;
    /// 0 where `h.x == 0` or `dx == 0`).
    #[inline]
    fn slopes(&self, dx: i64) -> [i64; 2] {
        // Predicting and then updating a Y asks twice with the same inputs.
        let (cdx, ch, cr) = self.slope_memo.get();
        if cdx == dx && ch == self.hist {
            return cr;
        }
        let slope = |h: [i64; 2]| -> i64 {
            if h[0] == 0 || dx == 0 {
                return 0;
            }
            // The same exact result in i64 when nothing can overflow
            // (the usual case; 128-bit division is slow).
            if let (Some(n), true) = (dx.checked_mul(h[1]), h[0] != i64::MIN) {
                if n != i64::MIN && n.unsigned_abs() < 1 << 61 && h[0].unsigned_abs() < 1 << 61 {
                    let d = h[0];
                    let mut q = n / d;
                    let r = n % d;
                    if 2 * r.abs() >= d.abs() {
                        q += if (n < 0) == (d < 0) { 1 } else { -1 };
                    }
                    return q;
                }
            }
            let n = i128::from(dx) * i128::from(h[1]);
            let d = i128::from(h[0]);
            let mut q = n / d;
            let r = n % d;
            if 2 * r.abs() >= d.abs() {
                q += if (n < 0) == (d < 0) { 1 } else { -1 };
            }
            q.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
        };
        let r = [slope(self.hist[0]), slope(self.hist[1])];
        self.slope_memo.set((dx, self.hist, r));
        r
    }

    /// Candidate Y moves of the slope variant (after a non-zero X move on
    /// this line, first Y of the line): `[0, slope0, slope1]`.
    #[inline]
    fn y_cands(&self) -> Option<[i64; 3]> {
        let dx = self.pos[0].wrapping_sub(self.start[0]);
        if self.y_seen || dx == 0 {
            return None;
        }
        let [a, b] = self.slopes(dx);
        Some([0, a, b])
    }

    /// Candidate Y moves of the follow variant (first Y of the line):
    /// `[0, slope0, slope1, follow.y]`.
    #[inline]
    fn yf_cands(&self) -> Option<[i64; 8]> {
        if self.y_seen {
            return None;
        }
        let dx = self.pos[0].wrapping_sub(self.start[0]);
        let [a, b] = self.slopes(dx);
        let [px, py] = self.rot;
        let r = if dx != 0 && px.abs() > 0.5 {
            round_i64(dx as f64 * py / px)
        } else {
            round_i64(py)
        };
        let [h0, h1] = self.hist;
        Some([0, a, b, self.fol[1], r, h0[1], h1[1].wrapping_neg(), h1[1]])
    }

    /// XY length moved so far on this line, in mm.
    #[inline]
    fn seg_len(&self) -> f64 {
        let dx = self.pos[0].wrapping_sub(self.start[0]) as f64 * self.mm_x;
        let dy = self.pos[1].wrapping_sub(self.start[1]) as f64 * self.mm_y;
        (dx * dx + dy * dy).sqrt()
    }

    /// Candidate X moves for the first X number of a line.
    #[inline]
    fn x_cands(&self) -> Option<[i64; 4]> {
        if self.x_seen {
            return None;
        }
        let [h0, h1] = self.hist;
        Some([0, h0[0], h1[0].wrapping_neg(), h1[0]])
    }

    /// Candidate X moves of the follow variant.
    #[inline]
    fn xf_cands(&self) -> Option<[i64; 6]> {
        if self.x_seen {
            return None;
        }
        let [h0, h1] = self.hist;
        Some([
            0,
            h0[0],
            h1[0].wrapping_neg(),
            h1[0],
            self.fol[0],
            round_i64(self.rot[0]),
        ])
    }

    /// The X prediction without the move predictors.
    #[inline]
    fn plain_x(&self) -> i64 {
        if self.rel_xyz {
            0
        } else {
            self.prev[LX]
        }
    }

    /// The Y prediction without the slope predictors.
    #[inline]
    fn plain_y(&self) -> i64 {
        if self.rel_xyz {
            0
        } else {
            self.prev[LY]
        }
    }

    #[inline]
    fn predict(&self, li: usize) -> i64 {
        self.predict_ext(li).0
    }

    /// The prediction of an X (`li = LX`) or Y number by predictor variant
    /// `var` (0 plain, 1 move/slope, 2 follow), and its external context
    /// (FORMAT.md 7.2): X: the index of the chosen candidate (0 if none
    /// applies); Y: 1 + that index, 0 if none applies.
    #[inline]
    fn predict_xy(&self, li: usize, var: u8) -> (i64, usize) {
        /// `base` plus the candidate with the lowest score, and its index
        /// plus `off`; `base` and 0 without candidates.
        #[inline(always)]
        fn pick(base: i64, c: Option<&[i64]>, score: &[u32], off: usize) -> (i64, usize) {
            match c {
                Some(c) => {
                    let j = best_score(score);
                    (base.wrapping_add(c[j]), j + off)
                }
                None => (base, 0),
            }
        }
        if li == LX {
            let base = self.plain_x();
            match var {
                1 => pick(
                    base,
                    self.x_cands().as_ref().map(|c| &c[..]),
                    &self.x_score,
                    0,
                ),
                2 => pick(
                    base,
                    self.xf_cands().as_ref().map(|c| &c[..5]),
                    &self.xf_score,
                    0,
                ),
                3 => pick(
                    base,
                    self.xf_cands().as_ref().map(|c| &c[..]),
                    &self.xt_score,
                    0,
                ),
                _ => (base, 0),
            }
        } else {
            let base = self.plain_y();
            match var {
                1 => pick(
                    base,
                    self.y_cands().as_ref().map(|c| &c[..]),
                    &self.score,
                    1,
                ),
                2 => pick(
                    base,
                    self.yf_cands().as_ref().map(|c| &c[..4]),
                    &self.yf_score,
                    1,
                ),
                3 => pick(
                    base,
                    self.yf_cands().as_ref().map(|c| &c[..]),
                    &self.yt_score,
                    1,
                ),
                _ => (base, 0),
            }
        }
    }

    /// The prediction for a number of letter `li`, and the external context
    /// of its residual for the context-coded numbers (FORMAT.md 7.2):
    /// X, Y: see [`Self::predict_xy`] (the block's variants); E: 0 without
    /// an XY move on this line, else 1..=3 by the size of the predicted
    /// extrusion; other letters 0.
    #[inline]
    fn predict_ext(&self, li: usize) -> (i64, usize) {
        match li {
            LE => {
                let base = if self.rel_e { 0 } else { self.prev[LE] };
                let len = self.seg_len();
                if len > 0.0 {
                    let d = round_i64(
                        len * self.rate[self.rate_slot()] * self.area * self.e_per_mm_unit,
                    );
                    let b = bucket(d);
                    let ext = if b < 8 {
                        1
                    } else if b < 11 {
                        2
                    } else {
                        3
                    };
                    (base.wrapping_add(d), ext)
                } else {
                    (base, 0)
                }
            }
            LX => self.predict_xy(LX, self.xv),
            LY => {
                let (p, e) = self.predict_xy(LY, self.yv);
                (p, e + 9 * usize::from(self.x_hit))
            }
            LZ if self.rel_xyz => (0, 0),
            li if li >= 26 && self.key_lin[li - 26] => {
                let k = li - 26;
                let p = self.prev[li];
                let sc = self.key_score[k];
                if sc[1] < sc[0] {
                    (p.wrapping_add(p.wrapping_sub(self.key_prev2[k])), 1)
                } else {
                    (p, 0)
                }
            }
            _ => (self.prev[li], 0),
        }
    }

    #[inline]
    fn update(&mut self, li: usize, v: i64) {
        let p = self.prev[li];
        self.prev[li] = v;
        #[inline(always)]
        fn decay(s: &mut [u32], c: &[i64], d: i64) {
            for (s, c) in s.iter_mut().zip(c) {
                let e = bucket(d.wrapping_sub(*c)) as u32 * 16;
                *s = *s - (*s >> 3) + e;
            }
        }

        match li {
            LX | LY => {
                let d = if self.rel_xyz { v } else { v.wrapping_sub(p) };
                // The encoder keeps every variant's scores; a decoder only
                // needs its block's variant (FORMAT.md 7.2).
                let all = self.all_variants;
                if li == LX {
                    let xv = self.xv;
                    if all || xv == 1 {
                        if let Some(c) = self.x_cands() {
                            decay(&mut self.x_score, &c, d);
                        }
                    }
                    if all || xv >= 2 {
                        if let Some(c) = self.xf_cands() {
                            decay(&mut self.xf_score, &c[..5], d);
                            decay(&mut self.xt_score, &c, d);
                        }
                    }
                    self.x_seen = true;
                } else {
                    let yv = self.yv;
                    if all || yv == 1 {
                        if let Some(c) = self.y_cands() {
                            decay(&mut self.score, &c, d);
                        }
                    }
                    if all || yv >= 2 {
                        if let Some(c) = self.yf_cands() {
                            decay(&mut self.yf_score, &c[..4], d);
                            decay(&mut self.yt_score, &c, d);
                        }
                    }
                    self.y_seen = true;
                }
                let k = li - LX;
                self.pos[k] = if self.rel_xyz {
                    self.pos[k].wrapping_add(v)
                } else {
                    v
                };
            }
            LZ => {
                self.zpos = if self.rel_xyz {
                    self.zpos.wrapping_add(v)
                } else {
                    v
                };
            }
            LE => {
                let de = if self.rel_e { v } else { v.wrapping_sub(p) };
                let len = self.seg_len();
                if len > 1e-3 && de > 0 {
                    let r = de as f64 / self.e_per_mm_unit / len / self.area;
                    if r.is_finite() {
                        let f = self.rate_slot();
                        if !self.v2 {
                            self.rate[f] = r;
                        } else {
                            // The slicer's rate is constant along a feature;
                            // averaging over the moves cancels the rounding
                            // of each E value.
                            let old = self.rate[f];
                            if !(old > 0.0 && ((r - old) / old).abs() <= RATE_CHANGE) {
                                self.esum[f] = [0.0, 0.0];
                            }
                            self.esum[f][0] += r * len;
                            self.esum[f][1] += len;
                            self.rate[f] = self.esum[f][0] / self.esum[f][1];
                        }
                    }
                }
            }
            li if li >= 26 => {
                let k = li - 26;
                if self.key_lin[k] {
                    let step = p.wrapping_sub(self.key_prev2[k]);
                    let d = v.wrapping_sub(p);
                    let sc = &mut self.key_score[k];
                    for (s, c) in sc.iter_mut().zip([0, step]) {
                        let e = bucket(d.wrapping_sub(c)) as u32 * 16;
                        *s = *s - (*s >> 3) + e;
                    }
                    self.key_prev2[k] = p;
                }
                self.comment_value(k, v)
            }
            _ => {}
        }
    }

    /// The extrusion-rate slot: the feature of the last `;TYPE:` comment;
    /// in model 2, before any such comment, a hash of the last F value
    /// (slicers without feature comments print each feature at its own
    /// speed).
    #[inline(always)]
    fn rate_slot(&self) -> usize {
        if self.typed || !self.v2 {
            self.feature
        } else {
            (self.prev[LF] as u64)
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .rotate_left(17) as usize
                % FEATURES
        }
    }

    #[inline]
    fn comment(&mut self, c: &[u8]) {
        let body = c.strip_prefix(b";").unwrap_or(c);
        let body = body.strip_prefix(b" ").unwrap_or(body);
        if body.starts_with(b"TYPE:") || body.starts_with(b"FEATURE:") {
            let h = body
                .iter()
                .fold(0u32, |h, &b| h.wrapping_mul(31).wrapping_add(u32::from(b)));
            self.feature = (h as usize) % FEATURES;
            self.typed = true;
        } else if let Some(v) = body.strip_prefix(b"WIDTH:") {
            self.width = parse_f64(v);
            self.set_area();
        } else if let Some(v) = body.strip_prefix(b"HEIGHT:") {
            self.height = parse_f64(v);
            self.set_area();
        } else if self.v2 {
            if let Some(v) = body.strip_prefix(b"LINE_WIDTH:") {
                self.width = parse_f64(v.strip_prefix(b" ").unwrap_or(v));
                self.set_area();
            } else if let Some(v) = body.strip_prefix(b"LAYER_HEIGHT:") {
                self.height = parse_f64(v.strip_prefix(b" ").unwrap_or(v));
                self.set_area();
            }
        }
    }

    /// A number `v` of comment key `ki` (model 2).
    #[inline]
    fn comment_value(&mut self, ki: usize, v: i64) {
        let x = v as f64 / self.key_unit[ki];
        match COMMENT_KEYS[ki].1 {
            1 => self.width = if x.is_finite() { x } else { 0.0 },
            2 => self.height = if x.is_finite() { x } else { 0.0 },
            _ => return,
        }
        self.set_area();
    }

    #[inline]
    fn set_area(&mut self) {
        let a = self.width - self.height * AREA_K;
        self.area = if a.is_finite() && a > 1e-6 { a } else { 1.0 };
    }

    #[inline]
    fn mode(&mut self, m: u8) {
        match m {
            MODE_G90 => {
                self.rel_xyz = false;
                self.rel_e = false;
            }
            MODE_G91 => {
                self.rel_xyz = true;
                self.rel_e = true;
            }
            MODE_M82 => self.rel_e = false,
            MODE_M83 => self.rel_e = true,
            _ => {}
        }
    }
}

/// The index of each BY_SHAPE letter among them (in letter order).
fn by_shape_index(by_shape: &[bool; 26]) -> [u8; 26] {
    let mut idx = [0u8; 26];
    let mut n = 0;
    for (i, &b) in by_shape.iter().enumerate() {
        if b {
            idx[i] = n;
            n += 1;
        }
    }
    idx
}

/// The id of shape `tpl`, added to the list if new; `None` past
/// [`MAX_SHAPES`].
fn intern(shapes: &mut HashMap<Vec<u8>, u32>, list: &mut Vec<Vec<u8>>, tpl: &[u8]) -> Option<u32> {
    if let Some(&id) = shapes.get(tpl) {
        return Some(id);
    }
    if list.len() >= MAX_SHAPES {
        return None;
    }
    let id = list.len() as u32;
    shapes.insert(tpl.to_vec(), id);
    list.push(tpl.to_vec());
    Some(id)
}

/// The thumbnail image whose base64 lines start at `it` (the line after a
/// `; thumbnail begin` marker), if they can be rebuilt exactly from its
/// bytes: every line is `prefix` + base64 text, `prefix` made of `;` and
/// spaces (starting with `;`), all with the line ending `ending` (`\n` or
/// `\r\n`), every line but the last `width` characters of text, the last
/// at most `width`, and the text the canonical padded base64 of the bytes.
/// Returns the prefix, the width, the number of lines and the bytes.
fn thumb_run<'a>(
    mut it: gcz_gcode::Lines<'a>,
    ending: Ending,
) -> Option<(&'a [u8], usize, usize, Vec<u8>)> {
    use base64::Engine as _;
    if ending == Ending::None {
        return None;
    }
    let is_b64 = |b: u8| b.is_ascii_alphanumeric() || b == b'+' || b == b'/' || b == b'=';
    let mut text: Vec<u8> = Vec::new();
    let mut prefix: &[u8] = &[];
    let mut width = 0usize;
    let mut n = 0usize;
    loop {
        let mut look = it.clone();
        let Some(line) = look.next() else { break };
        let t = line.text;
        let plen = t.iter().take_while(|&&b| b == b';' || b == b' ').count();
        let chunk = &t[plen..];
        let ok = line.ending == ending
            && t.first() == Some(&b';')
            && plen <= MAX_THUMB_PREFIX
            && !chunk.is_empty()
            && chunk.iter().all(|&b| is_b64(b))
            && if n == 0 {
                chunk.len() as u64 <= MAX_THUMB_WIDTH
            } else {
                t[..plen] == *prefix && chunk.len() <= width
            };
        if !ok {
            break;
        }
        if n == 0 {
            prefix = &t[..plen];
            width = chunk.len();
        }
        text.extend_from_slice(chunk);
        n += 1;
        it = look;
        // A short line, or the padding complete, ends the image.
        if chunk.len() < width || (chunk.contains(&b'=') && text.len().is_multiple_of(4)) {
            break;
        }
    }
    if n == 0 {
        return None;
    }
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(&text)
        .ok()?;
    // Canonical only: the bytes must give back exactly this text.
    (!bytes.is_empty()
        && base64::engine::general_purpose::STANDARD
            .encode(&bytes)
            .as_bytes()
            == text)
        .then_some((prefix, width, n, bytes))
}

/// Encodes a block with the columnar model; `None` if it does not fit the
/// model's limits (too many distinct shapes).
pub fn encode(data: &[u8]) -> Option<Vec<RawStream>> {
    encode_with(data, true)
}

/// [`encode`] as model 2 (`v2 = true`: numbers in one context-coded
/// stream, [`S_NUMBERS`], what the encoder writes) or as model 1 (`false`:
/// per-letter streams, the layout of files written before model 2; kept so
/// that decoding them stays tested).
pub fn encode_with(data: &[u8], v2: bool) -> Option<Vec<RawStream>> {
    encode_tweaked(data, v2, Tweaks::ALL)
}

/// Model 2 steps that a block's format flags switch on or off (all on in
/// what the encoder writes; tests measure each one's gain).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tweaks {
    /// `BY_SHAPE`: F, S, P... are predicted by their last value on a line
    /// of the same shape.
    pub by_shape: bool,
    /// `KEY_STEP`: comment key values may repeat their last step.
    pub key_step: bool,
    /// `TRAVEL_FOLLOW`: travels follow the previous layer's travels.
    pub travel: bool,
    /// `OP_THUMB`: thumbnail images stored as bytes, not base64 lines.
    pub thumbs: bool,
}

impl Tweaks {
    pub(crate) const ALL: Tweaks = Tweaks {
        by_shape: true,
        key_step: true,
        travel: true,
        thumbs: true,
    };
}

/// [`encode_with`] with model 2's optional steps chosen by `tw`.
pub(crate) fn encode_tweaked(data: &[u8], v2: bool, tw: Tweaks) -> Option<Vec<RawStream>> {
    let context = v2;
    let mut parser = Parser::new();
    // Pass 1: number formats.
    let mut stats: Vec<FmtStats> = vec![FmtStats::default(); NL];
    for line in lines(data) {
        let toks = parser.parse(line.text);
        for t in toks {
            if matches!(t.kind, TokenKind::Word | TokenKind::LineNumber) {
                if let (Some(li), Some(n)) = (letter_index(t.letter), t.number.as_ref()) {
                    stats[li].add(n);
                }
            } else if v2 && t.kind == TokenKind::Comment {
                if let Some((ki, at)) = comment_number(t.bytes(line.text)) {
                    if let Some((n, _)) = Number::parse(&t.bytes(line.text)[at..]) {
                        stats[26 + ki].add(&n);
                    }
                }
            }
        }
    }
    let mut fmts = [NumFmt::default(); NL];
    let mut fmt_bytes = Vec::new();
    for (i, s) in stats.iter().enumerate() {
        if s.any {
            fmts[i] = s.best();
            fmt_bytes.push(letter_byte(i));
            fmt_bytes.push(fmts[i].decimals);
            fmt_bytes.push(u8::from(fmts[i].fixed) | (u8::from(fmts[i].omit_zero) << 1));
        }
    }
    // By shape: travels, feature starts and slow-downs each keep their own
    // feedrate (and M104/M106 their own S), which the last value of the
    // letter mixes up.
    let mut by_shape = [false; 26];
    if v2 && tw.by_shape {
        for c in fmt_bytes.chunks_exact_mut(3) {
            if BY_SHAPE_LETTERS.contains(&c[0]) {
                c[2] |= BY_SHAPE;
                by_shape[(c[0] - b'A') as usize] = true;
            }
        }
    }
    let bs_idx = by_shape_index(&by_shape);
    let nbs = by_shape.iter().filter(|&&b| b).count();
    // Comment keys: ramps of widths (variable-width perimeters) and
    // heights repeat their step.
    let mut key_lin = [false; NL - 26];
    if v2 && tw.key_step {
        for c in fmt_bytes.chunks_exact_mut(3) {
            if let b'a'..=b'f' = c[0] {
                c[2] |= KEY_STEP;
                key_lin[(c[0] - b'a') as usize] = true;
            }
        }
    }
    // The last value of each BY_SHAPE letter on a line of each shape
    // (`nbs` per shape).
    let mut shape_mem: Vec<Option<i64>> = Vec::new();
    // The BY_SHAPE numbers of the current line: (index into `line_res`,
    // letter index among them, value).
    let mut line_bs: Vec<(usize, usize, i64)> = Vec::new();
    // Pass 2: shapes and values.
    let mut shapes: HashMap<Vec<u8>, u32> = HashMap::new();
    let mut shape_list: Vec<Vec<u8>> = Vec::new();
    let mut line_ids: Vec<u8> = Vec::new();
    let mut comments: Vec<u8> = Vec::new();
    let mut text: Vec<u8> = Vec::new();
    let mut nums: Vec<Vec<u8>> = vec![Vec::new(); 52];
    // The numbers of the current line: (letter, residual and external
    // context under each X/Y predictor variant: plain, move/slope, follow).
    // For a Y: bit w is set if the line's first X had residual 0 under X
    // variant w.
    let mut line_res: Vec<(usize, [i64; 4], [u8; 4], u8)> = Vec::with_capacity(8);
    // Every number of the block in order: (key, residuals, contexts, X hits).
    // (16 bytes a number: X and Y residuals are in `xy_vals`, 4 bytes
    // each, `v` is their index there.)
    let mut all: Vec<NumEntry> = Vec::new();
    // For X (k = 0) and Y (k = 1), per class (with E, without E) and
    // variant: the residuals, to choose the variant by trial coding.
    let mut xy_vals: [[VariantValues; 2]; 2] = Default::default();
    let mut pred = Predictor::new(&fmts, v2);
    pred.key_lin = key_lin;
    // The encoder keeps the state of every variant.
    pred.follow_on = true;
    pred.travel_on = v2 && tw.travel;
    if pred.travel_on {
        if let Some(f) = fmt_bytes.chunks_exact_mut(3).find(|c| c[0] == b'X') {
            f[2] |= TRAVEL_FOLLOW;
        }
    }
    // The value of number `n` (text `text`, without its letter) if the
    // format of `li` writes it back exactly.
    let is_exact = |scratch: &mut Vec<u8>, li: usize, n: &Number, text: &[u8]| -> Option<i64> {
        let f = fmts[li];
        let v = scaled(n, f.decimals)?;
        scratch.clear();
        write_num(scratch, v, f);
        (scratch[..] == *text).then_some(v)
    };
    let mut tpl: Vec<u8> = Vec::with_capacity(64);
    let mut lit: Vec<u8> = Vec::with_capacity(64);
    let mut scratch: Vec<u8> = Vec::with_capacity(32);
    fn flush(tpl: &mut Vec<u8>, lit: &mut Vec<u8>) {
        if !lit.is_empty() {
            tpl.push(OP_LIT);
            put_varint(tpl, lit.len() as u64);
            tpl.extend_from_slice(lit);
            lit.clear();
        }
    }
    let mut thumbs: Vec<u8> = Vec::new();
    // The previous line was a `; thumbnail begin` marker.
    let mut after_marker = false;
    let mut it = lines(data);
    while let Some(line) = it.next() {
        tpl.clear();
        lit.clear();
        let run = if after_marker && v2 && tw.thumbs {
            thumb_run(lines(&data[line.offset..]), line.ending)
        } else {
            None
        };
        after_marker = v2
            && matches!(
                gcz_gcode::thumbnail_marker(line.text),
                Some(gcz_gcode::ThumbnailMarker::Begin { .. })
            );
        if let Some((prefix, width, n, bytes)) = run {
            // The run becomes one line of shape [OP_THUMB prefix width, end]
            // (FORMAT.md 7.2): no numbers, no comments for the predictor.
            for _ in 1..n {
                it.next();
            }
            pred.line_start(false);
            pred.line_end(false);
            tpl.push(OP_THUMB);
            tpl.push(prefix.len() as u8);
            tpl.extend_from_slice(prefix);
            put_varint(&mut tpl, width as u64);
            tpl.push(if line.ending == Ending::CrLf {
                OP_END_CRLF
            } else {
                OP_END_LF
            });
            put_varint(&mut thumbs, bytes.len() as u64);
            thumbs.extend_from_slice(&bytes);
            let id = intern(&mut shapes, &mut shape_list, &tpl)?;
            shape_mem.resize(shape_list.len() * nbs, None);
            put_varint(&mut line_ids, u64::from(id));
            continue;
        }
        let toks = parser.parse(line.text);
        let lt = line.text;
        let mut seen_cmd = false;
        let has_e = toks.iter().any(|t| {
            t.kind == TokenKind::Word
                && letter_index(t.letter) == Some(LE)
                && t.number
                    .as_ref()
                    .is_some_and(|n| is_exact(&mut scratch, LE, n, &t.bytes(lt)[1..]).is_some())
        });
        pred.line_start(has_e);
        line_res.clear();
        line_bs.clear();
        // The residuals of the line's first X under each variant.
        let mut first_x: Option<[i64; 4]> = None;
        for t in toks {
            let bytes = t.bytes(lt);
            match t.kind {
                TokenKind::Space | TokenKind::Letter | TokenKind::Percent => {
                    lit.extend_from_slice(bytes)
                }
                TokenKind::Word | TokenKind::LineNumber => {
                    let Some(n) = t.number else {
                        flush(&mut tpl, &mut lit);
                        tpl.push(OP_TEXT);
                        text.extend_from_slice(bytes);
                        text.push(b'\n');
                        continue;
                    };
                    let up = t.upper();
                    if t.kind == TokenKind::Word
                        && !seen_cmd
                        && matches!(up, b'G' | b'M' | b'T')
                        && n.decimals <= 1
                        && n.mantissa < 100_000
                    {
                        seen_cmd = true;
                        lit.extend_from_slice(bytes);
                        let mode = match (up, n.as_int()) {
                            (b'G', Some(90)) => Some(MODE_G90),
                            (b'G', Some(91)) => Some(MODE_G91),
                            (b'M', Some(82)) => Some(MODE_M82),
                            (b'M', Some(83)) => Some(MODE_M83),
                            _ => None,
                        };
                        if let Some(m) = mode {
                            flush(&mut tpl, &mut lit);
                            tpl.push(OP_MODE);
                            tpl.push(m);
                            pred.mode(m);
                        }
                        continue;
                    }
                    if t.kind == TokenKind::Word {
                        seen_cmd = true;
                    }
                    let li = letter_index(t.letter);
                    let exact =
                        li.and_then(|li| Some((li, is_exact(&mut scratch, li, &n, &bytes[1..])?)));
                    match exact {
                        Some((li, v)) => {
                            lit.push(bytes[0]);
                            flush(&mut tpl, &mut lit);
                            tpl.push(OP_NUM);
                            tpl.push(li as u8);
                            let (r, ext) = if li == LX || li == LY {
                                let mut r = [0; 4];
                                let mut ext = [0; 4];
                                for var in 0..4 {
                                    let (p, e) = pred.predict_xy(li, var as u8);
                                    r[var] = v.wrapping_sub(p);
                                    ext[var] = e as u8;
                                }
                                if li == LX && first_x.is_none() {
                                    first_x = Some(r);
                                }
                                (r, ext)
                            } else {
                                let (p, e) = pred.predict_ext(li);
                                if li < 26 && by_shape[li] {
                                    line_bs.push((line_res.len(), bs_idx[li] as usize, v));
                                }
                                ([v.wrapping_sub(p); 4], [e as u8; 4])
                            };
                            let hits = match (li, first_x) {
                                (LY, Some(xr)) => {
                                    (0..4).fold(0u8, |m, w| m | u8::from(xr[w] == 0) << w)
                                }
                                _ => 0,
                            };
                            line_res.push((li, r, ext, hits));
                            pred.update(li, v);
                        }
                        None => {
                            flush(&mut tpl, &mut lit);
                            tpl.push(OP_TEXT);
                            text.extend_from_slice(bytes);
                            text.push(b'\n');
                        }
                    }
                }
                TokenKind::Checksum => {
                    scratch.clear();
                    scratch.push(b'*');
                    write_u64(
                        &mut scratch,
                        u64::from(gcz_gcode::checksum(&lt[..t.start as usize])),
                    );
                    flush(&mut tpl, &mut lit);
                    if scratch[..] == *bytes {
                        tpl.push(OP_CHK);
                    } else {
                        tpl.push(OP_TEXT);
                        text.extend_from_slice(bytes);
                        text.push(b'\n');
                    }
                }
                TokenKind::Comment | TokenKind::ParenComment => {
                    // Model 2: `;WIDTH:0.45` and the like become a literal
                    // and a number of the comment key's pseudo-letter.
                    let num = if v2 && t.kind == TokenKind::Comment {
                        comment_number(bytes).and_then(|(ki, at)| {
                            let (n, _) = Number::parse(&bytes[at..])?;
                            Some((ki, at, is_exact(&mut scratch, 26 + ki, &n, &bytes[at..])?))
                        })
                    } else {
                        None
                    };
                    if let Some((ki, at, v)) = num {
                        let li = 26 + ki;
                        lit.extend_from_slice(&bytes[..at]);
                        flush(&mut tpl, &mut lit);
                        tpl.push(OP_NUM);
                        tpl.push(li as u8);
                        let (p, e) = pred.predict_ext(li);
                        line_res.push((li, [v.wrapping_sub(p); 4], [e as u8; 4], 0));
                        pred.update(li, v);
                        continue;
                    }
                    flush(&mut tpl, &mut lit);
                    tpl.push(OP_COMMENT);
                    pred.comment(bytes);
                    comments.extend_from_slice(bytes);
                    comments.push(b'\n');
                }
                _ => {
                    flush(&mut tpl, &mut lit);
                    tpl.push(OP_TEXT);
                    text.extend_from_slice(bytes);
                    text.push(b'\n');
                }
            }
        }
        pred.line_end(has_e);
        flush(&mut tpl, &mut lit);
        tpl.push(match line.ending {
            Ending::Lf => OP_END_LF,
            Ending::CrLf => OP_END_CRLF,
            Ending::None => OP_END_NONE,
        });
        debug_assert_eq!(has_e, line_res.iter().any(|&(li, _, _, _)| li == LE));
        let id = intern(&mut shapes, &mut shape_list, &tpl)?;
        shape_mem.resize(shape_list.len() * nbs, None);
        if !line_bs.is_empty() {
            // Every such number of the line is predicted by the shape's
            // last value of its letter (if the shape had one); the line's
            // last value of each letter then takes its place.
            let mem = &mut shape_mem[id as usize * nbs..(id as usize + 1) * nbs];
            for &(i, k, v) in &line_bs {
                if let Some(p) = mem[k] {
                    line_res[i].1 = [v.wrapping_sub(p); 4];
                }
            }
            for &(_, k, v) in &line_bs {
                mem[k] = Some(v);
            }
        }
        let class = usize::from(!has_e);
        for &(li, r, ext, hits) in &line_res {
            let key = (class * NL + li) as u8;
            let v = if li == LX || li == LY {
                let t = &mut xy_vals[li - LX][class];
                let at = t[0].len() as i64;
                for (t, r) in t.iter_mut().zip(r) {
                    t.push(r);
                }
                at
            } else {
                r[0]
            };
            all.push(NumEntry { key, hits, ext, v });
        }
        put_varint(&mut line_ids, u64::from(id));
    }
    // Choose the X and Y predictor variants by trial-coding the first
    // TRIAL residuals of each class with gcz-entropy's adaptive coder (the
    // predictors can break repeats the match model finds, so a cheap
    // estimate is not enough). Ties go to the simpler variant. Files in the
    // per-letter layout keep to the variants older decoders know (0, 1).
    let mut var = [0u8; 2];
    for k in 0..2 {
        let vals = &xy_vals[k];
        let coded = |w: usize| -> usize {
            vals.iter()
                .map(|c| {
                    // TRIAL values: all if there are few, else
                    // TRIAL_CHUNKS evenly spread runs (the predictors'
                    // merit changes along a block).
                    let c = &c[w];
                    let run = TRIAL / TRIAL_CHUNKS;
                    if c.len() == 0 {
                        // The same for every variant: it cannot change
                        // the choice (and a trial coder costs ~320 KB of
                        // zeroed tables).
                        0
                    } else if c.len() <= TRIAL {
                        gcz_entropy::encode_ints_adaptive(&c.run(0, c.len())).len()
                    } else {
                        (0..TRIAL_CHUNKS)
                            .map(|i| {
                                let at = (c.len() - run) * i / (TRIAL_CHUNKS - 1);
                                gcz_entropy::encode_ints_adaptive(&c.run(at, run)).len()
                            })
                            .sum()
                    }
                })
                .sum()
        };
        let nvar = if v2 { 4 } else { 2 };
        let sizes: Vec<usize> = (0..nvar).map(coded).collect();
        let best = (0..nvar).fold(0, |b, w| if sizes[w] < sizes[b] { w } else { b });
        var[k] = best as u8;
        let letter = [b'X', b'Y'][k];
        if let Some(f) = fmt_bytes.chunks_exact_mut(3).find(|c| c[0] == letter) {
            f[2] |= (best as u8) << VARIANT_SHIFT;
        }
    }
    let pick = |key: u8| -> usize {
        match key as usize % NL {
            LX => var[0] as usize,
            LY => var[1] as usize,
            _ => 0,
        }
    };
    let mut numbers = Vec::new();
    if context {
        if !all.is_empty() {
            let mut enc = RangeEncoder::with_capacity(all.len() + 16);
            let mut models = NumModels::new();
            let mut count = [0usize; KEYS];
            for n in &all {
                count[n.key as usize % KEYS] += 1;
            }
            for (k, &c) in count.iter().enumerate() {
                if c > 0 {
                    models.reserve(k, c);
                }
            }
            for n in &all {
                let w = pick(n.key);
                let mut e = n.ext[w] as usize;
                if n.key as usize % NL == LY {
                    e += 9 * usize::from(n.hits >> var[0] & 1);
                }
                models.encode(&mut enc, n.key as usize, e, n.residual(&xy_vals, w));
            }
            numbers = enc.finish();
        }
    } else {
        for n in &all {
            let (class, li) = (n.key as usize / NL, n.key as usize % NL);
            put_varint(
                &mut nums[class * 26 + li],
                zigzag(n.residual(&xy_vals, pick(n.key))),
            );
        }
    }
    let mut table = Vec::new();
    put_varint(&mut table, shape_list.len() as u64);
    for s in &shape_list {
        put_varint(&mut table, s.len() as u64);
        table.extend_from_slice(s);
    }
    let mut out = vec![
        RawStream {
            id: S_SHAPES,
            kind: Kind::Bytes,
            data: table,
        },
        RawStream {
            id: S_LINES,
            kind: Kind::Ints,
            data: line_ids,
        },
        RawStream {
            id: S_COMMENTS,
            kind: Kind::Bytes,
            data: comments,
        },
        RawStream {
            id: S_TEXT,
            kind: Kind::Bytes,
            data: text,
        },
        RawStream {
            id: S_FORMATS,
            kind: Kind::Bytes,
            data: fmt_bytes,
        },
        RawStream {
            id: S_NUMBERS,
            kind: Kind::Coded,
            data: numbers,
        },
        RawStream {
            id: S_THUMBS,
            kind: Kind::Bytes,
            data: thumbs,
        },
    ];
    for (i, n) in nums.into_iter().enumerate() {
        out.push(RawStream {
            id: if i < 26 {
                S_LETTER0 + i as u8
            } else {
                S_LETTER1 + (i - 26) as u8
            },
            kind: Kind::Ints,
            data: n,
        });
    }
    out.retain(|s| !s.data.is_empty());
    Some(out)
}

/// One element of a parsed shape.
#[derive(Debug, Clone, Copy)]
enum Elem {
    Lit(u32, u32),
    /// Number slot (letter index, or 26.. for a comment key), and whether
    /// the line has no E number.
    Num(u8, bool),
    Comment,
    Text,
    Chk,
    Mode(u8),
    End(u8),
    /// A thumbnail run: prefix offset in the shape table, base64 line
    /// width, prefix length, and whether its lines end in `\r\n`.
    Thumb(u32, u32, u8, bool),
}

/// Human name of a stream of this model.
pub fn stream_name(id: u8) -> &'static str {
    const LETTERS: [&str; 26] = [
        "num A", "num B", "num C", "num D", "num E", "num F", "num G", "num H", "num I", "num J",
        "num K", "num L", "num M", "num N", "num O", "num P", "num Q", "num R", "num S", "num T",
        "num U", "num V", "num W", "num X", "num Y", "num Z",
    ];
    const LETTERS1: [&str; 26] = [
        "num A (no E)",
        "num B (no E)",
        "num C (no E)",
        "num D (no E)",
        "num E (no E)",
        "num F (no E)",
        "num G (no E)",
        "num H (no E)",
        "num I (no E)",
        "num J (no E)",
        "num K (no E)",
        "num L (no E)",
        "num M (no E)",
        "num N (no E)",
        "num O (no E)",
        "num P (no E)",
        "num Q (no E)",
        "num R (no E)",
        "num S (no E)",
        "num T (no E)",
        "num U (no E)",
        "num V (no E)",
        "num W (no E)",
        "num X (no E)",
        "num Y (no E)",
        "num Z (no E)",
    ];
    match id {
        S_SHAPES => "shape table",
        S_LINES => "shape per line",
        S_COMMENTS => "comments",
        S_TEXT => "other text",
        S_FORMATS => "number formats",
        S_NUMBERS => "numbers (context-coded)",
        S_THUMBS => "thumbnails",
        i if (S_LETTER0..S_LETTER0 + 26).contains(&i) => LETTERS[(i - S_LETTER0) as usize],
        i if (S_LETTER1..S_LETTER1 + 26).contains(&i) => LETTERS1[(i - S_LETTER1) as usize],
        _ => "unknown",
    }
}

fn take_text<'a>(s: &'a [u8], pos: &mut usize, place: Place, what: &str) -> Result<&'a [u8]> {
    let rest = s.get(*pos..).unwrap_or(&[]);
    match memchr::memchr(b'\n', rest) {
        Some(i) => {
            *pos += i + 1;
            Ok(&rest[..i])
        }
        None => Err(Error::corrupt(place, format!("{what} stream ends early"))),
    }
}

/// Writes the next thumbnail of `thumbs` (`count: varint`, `count` bytes)
/// as base64 lines of `width` characters, each after `prefix`, separated by
/// `end` (the last line's end is the shape's), within `limit` output bytes.
fn write_thumb(
    thumbs: &mut Cursor<'_>,
    prefix: &[u8],
    width: usize,
    end: &[u8],
    limit: usize,
    out: &mut Vec<u8>,
) -> Result<()> {
    use base64::Engine as _;
    let place = thumbs.place;
    let n = thumbs.len(thumbs.remaining() as u64, "thumbnail size")?;
    let bytes = thumbs.bytes(n)?;
    if n == 0 {
        return Err(Error::corrupt(place, "empty thumbnail"));
    }
    // Checked before anything is allocated: the text must fit the block.
    let text_len = n.div_ceil(3) * 4;
    let lines = text_len.div_ceil(width);
    let total = text_len + lines * prefix.len() + (lines - 1) * end.len();
    if total > limit.saturating_sub(out.len()) {
        return Err(Error::corrupt(place, "decoded lines exceed the block size"));
    }
    let text = base64::engine::general_purpose::STANDARD.encode(bytes);
    for (i, chunk) in text.as_bytes().chunks(width).enumerate() {
        if i > 0 {
            out.extend_from_slice(end);
        }
        out.extend_from_slice(prefix);
        out.extend_from_slice(chunk);
    }
    Ok(())
}

/// Rebuilds a block from its streams.
pub fn decode(
    streams: &[(u8, Vec<u8>)],
    v2: bool,
    decoded_size: usize,
    place: Place,
    limits: &Limits,
    out: &mut Vec<u8>,
) -> Result<()> {
    let empty: &[u8] = &[];
    let get = |id: u8| -> &[u8] {
        streams
            .iter()
            .find(|(i, _)| *i == id)
            .map_or(empty, |(_, b)| b.as_slice())
    };
    for (i, (id, _)) in streams.iter().enumerate() {
        if stream_name(*id) == "unknown" || streams[..i].iter().any(|(j, _)| j == id) {
            return Err(Error::corrupt(
                place,
                format!("unexpected or repeated stream {id}"),
            ));
        }
    }
    // Formats.
    let mut fmts: [Option<NumFmt>; NL] = [None; NL];
    let mut var = [0u8; 2];
    let mut by_shape = [false; 26];
    let mut travel_on = false;
    let mut key_lin = [false; NL - 26];
    let fb = get(S_FORMATS);
    if fb.len() % 3 != 0 {
        return Err(Error::corrupt(place, "number format table size"));
    }
    for c in fb.chunks_exact(3) {
        let li = match c[0] {
            b'A'..=b'Z' => (c[0] - b'A') as usize,
            b'a'..=b'f' if v2 => 26 + (c[0] - b'a') as usize,
            _ => return Err(Error::corrupt(place, "bad letter in number formats")),
        };
        let max_flags = match c[0] {
            b'X' if v2 => 31,
            b'Y' if v2 => 15,
            b'A'..=b'Z' | b'a'..=b'f' if v2 && c[0] != b'E' => 7,
            b'X' | b'Y' => 7,
            _ => 3,
        };
        if c[1] > MAX_DECIMALS || c[2] > max_flags {
            return Err(Error::corrupt(place, "bad number format"));
        }
        if matches!(c[0], b'X' | b'Y') {
            // Bits 2-3: the predictor variant.
            var[(c[0] - b'X') as usize] = (c[2] >> VARIANT_SHIFT) & 3;
        }
        if c[0] == b'X' {
            travel_on = c[2] & TRAVEL_FOLLOW != 0;
        }
        if li < 26 && c[0] != b'X' && c[0] != b'Y' {
            by_shape[li] = c[2] & BY_SHAPE != 0;
        }
        if li >= 26 {
            key_lin[li - 26] = c[2] & KEY_STEP != 0;
        }
        fmts[li] = Some(NumFmt {
            decimals: c[1],
            fixed: c[2] & 1 != 0,
            omit_zero: c[2] & 2 != 0,
        });
    }
    // Shapes.
    let tb = get(S_SHAPES);
    let mut c = Cursor::new(tb, place);
    let nshapes = if tb.is_empty() {
        0
    } else {
        c.len(
            limits.max_table_entries.min(MAX_SHAPES as u64),
            "shape count",
        )?
    };
    let mut elems: Vec<Elem> = Vec::new();
    let mut shape_at: Vec<(u32, u32, bool)> = Vec::with_capacity(nshapes);
    for _ in 0..nshapes {
        let len = c.len(tb.len() as u64, "shape size")?;
        let start_elems = elems.len() as u32;
        let body_start = c.pos;
        let body_end = body_start + len;
        if body_end > tb.len() {
            return Err(Error::corrupt(place, "shape runs past the table"));
        }
        let mut ended = false;
        while c.pos < body_end {
            if ended {
                return Err(Error::corrupt(place, "shape continues after its end"));
            }
            let op = c.u8()?;
            let e = match op {
                OP_END_NONE | OP_END_LF | OP_END_CRLF => {
                    ended = true;
                    Elem::End(op)
                }
                OP_LIT => {
                    let n = c.len(tb.len() as u64, "literal size")?;
                    let at = c.pos;
                    c.bytes(n)?;
                    if c.pos > body_end {
                        return Err(Error::corrupt(place, "literal runs past its shape"));
                    }
                    Elem::Lit(at as u32, n as u32)
                }
                OP_NUM => {
                    let li = c.u8()?;
                    if li as usize >= NL || fmts[li as usize].is_none() {
                        return Err(Error::corrupt(place, "number slot without a format"));
                    }
                    Elem::Num(li, false)
                }
                OP_COMMENT => Elem::Comment,
                OP_TEXT => Elem::Text,
                OP_CHK => Elem::Chk,
                OP_MODE => {
                    let m = c.u8()?;
                    if m > MODE_M83 {
                        return Err(Error::corrupt(place, "bad mode in shape"));
                    }
                    Elem::Mode(m)
                }
                OP_THUMB if v2 && elems.len() as u32 == start_elems => {
                    let plen = c.u8()?;
                    if plen as usize > MAX_THUMB_PREFIX {
                        return Err(Error::corrupt(place, "thumbnail line prefix too long"));
                    }
                    let at = c.pos;
                    c.bytes(plen as usize)?;
                    let width = c.len(MAX_THUMB_WIDTH, "thumbnail line width")?;
                    // The shape is exactly [thumbnail, end of line].
                    let crlf = match tb.get(c.pos) {
                        Some(&OP_END_LF) if c.pos + 1 == body_end => false,
                        Some(&OP_END_CRLF) if c.pos + 1 == body_end => true,
                        _ => {
                            return Err(Error::corrupt(
                                place,
                                "thumbnail shape without its line end",
                            ))
                        }
                    };
                    if width == 0 {
                        return Err(Error::corrupt(place, "thumbnail line width 0"));
                    }
                    Elem::Thumb(at as u32, width as u32, plen, crlf)
                }
                _ => return Err(Error::corrupt(place, format!("bad shape opcode {op}"))),
            };
            elems.push(e);
        }
        if !ended || c.pos != body_end {
            return Err(Error::corrupt(place, "shape without an end"));
        }
        let has_e = elems[start_elems as usize..]
            .iter()
            .any(|e| matches!(e, Elem::Num(l, _) if *l as usize == LE));
        if !has_e {
            for e in &mut elems[start_elems as usize..] {
                if let Elem::Num(_, noe) = e {
                    *noe = true;
                }
            }
        }
        shape_at.push((start_elems, elems.len() as u32, has_e));
    }
    if !c.is_empty() {
        return Err(Error::corrupt(place, "shape table has trailing bytes"));
    }
    // Replay.
    let ids = get(S_LINES);
    let comments = get(S_COMMENTS);
    let text = get(S_TEXT);
    let mut thumbs = Cursor::new(get(S_THUMBS), place);
    let mut cpos = 0usize;
    let mut tpos = 0usize;
    let mut ic = Cursor::new(ids, place);
    let mut ncur: Vec<Cursor<'_>> = (0..26u8)
        .map(|i| Cursor::new(get(S_LETTER0 + i), place))
        .chain((0..26u8).map(|i| Cursor::new(get(S_LETTER1 + i), place)))
        .collect();
    let fmts: [NumFmt; NL] = fmts.map(|f| f.unwrap_or_default());
    let mut pred = Predictor::new(&fmts, v2);
    pred.set_variants(var[0], var[1]);
    pred.key_lin = key_lin;
    pred.travel_on = travel_on && pred.follow_on;
    // Model 2's context-coded numbers (7.2) replace the per-letter streams.
    let per_letter = streams
        .iter()
        .any(|(i, _)| (S_LETTER0..S_LETTER1 + 26).contains(i));
    if v2 && per_letter {
        return Err(Error::corrupt(
            place,
            "per-letter number streams in a model 2 block",
        ));
    }
    let mut ctx_nums = match streams.iter().find(|(i, _)| *i == S_NUMBERS) {
        Some(_) if !v2 => {
            return Err(Error::corrupt(place, "numbers stream in a model 1 block"));
        }
        Some((_, b)) => {
            let dec = RangeDecoder::new(b)
                .map_err(|e| Error::corrupt(place, format!("numbers stream: {e}")))?;
            Some((dec, NumModels::new()))
        }
        None => None,
    };
    let bs_idx = by_shape_index(&by_shape);
    let nbs = by_shape.iter().filter(|&&b| b).count();
    let mut shape_mem: Vec<Option<i64>> = vec![None; shape_at.len() * nbs];
    // The last value of each by-shape letter on this line, and which are
    // set (bit k: `line_last[k]`); they go to `shape_mem` at the line end.
    let mut line_last = [0i64; 26];
    let mut line_set = 0u32;
    while !ic.is_empty() {
        let id = ic.varint()? as usize;
        let &(a, b, has_e) = shape_at
            .get(id)
            .ok_or_else(|| Error::corrupt(place, "shape id out of range"))?;
        let line_start = out.len();
        pred.line_start(has_e);
        let mem_at = id * nbs;
        for e in &elems[a as usize..b as usize] {
            match *e {
                Elem::Lit(at, n) => {
                    out.extend_from_slice(&tb[at as usize..(at + n) as usize]);
                    if out.len() > decoded_size {
                        return Err(Error::corrupt(place, "decoded lines exceed the block size"));
                    }
                }
                Elem::Num(li, noe) => {
                    let li = li as usize;
                    let v = match ctx_nums.as_mut() {
                        Some((dec, models)) => {
                            let (mut p, ext) = pred.predict_ext(li);
                            if li < 26 && by_shape[li] {
                                if let Some(m) = shape_mem[mem_at + bs_idx[li] as usize] {
                                    p = m;
                                }
                            }
                            let key = li + NL * usize::from(noe);
                            let r = models.decode(dec, key, ext);
                            if li == LX && !pred.x_seen {
                                pred.x_hit = r == 0;
                            }
                            p.wrapping_add(r)
                        }
                        None => {
                            // Model 1: letters only (checked with the formats).
                            let r = ncur[li + 26 * usize::from(noe)].svarint()?;
                            pred.predict(li).wrapping_add(r)
                        }
                    };
                    pred.update(li, v);
                    if li < 26 && by_shape[li] {
                        let k = bs_idx[li] as usize;
                        line_last[k] = v;
                        line_set |= 1 << k;
                    }
                    write_num(out, v, fmts[li]);
                    if out.len() > decoded_size {
                        return Err(Error::corrupt(place, "decoded lines exceed the block size"));
                    }
                }
                Elem::Comment => {
                    let c = take_text(comments, &mut cpos, place, "comment")?;
                    pred.comment(c);
                    out.extend_from_slice(c);
                }
                Elem::Text => out.extend_from_slice(take_text(text, &mut tpos, place, "text")?),
                Elem::Chk => {
                    let x = gcz_gcode::checksum(&out[line_start..]);
                    out.push(b'*');
                    write_u64(out, u64::from(x));
                }
                Elem::Mode(m) => pred.mode(m),
                Elem::Thumb(at, width, plen, crlf) => {
                    let prefix = &tb[at as usize..at as usize + plen as usize];
                    let end: &[u8] = if crlf { b"\r\n" } else { b"\n" };
                    write_thumb(&mut thumbs, prefix, width as usize, end, decoded_size, out)?;
                }
                Elem::End(op) => match op {
                    OP_END_LF => out.push(b'\n'),
                    OP_END_CRLF => out.extend_from_slice(b"\r\n"),
                    _ => {}
                },
            }
        }
        pred.line_end(has_e);
        while line_set != 0 {
            let k = line_set.trailing_zeros() as usize;
            line_set &= line_set - 1;
            shape_mem[mem_at + k] = Some(line_last[k]);
        }
        if out.len() > decoded_size {
            return Err(Error::corrupt(place, "decoded lines exceed the block size"));
        }
    }
    if let Some((dec, _)) = ctx_nums {
        dec.finish()
            .map_err(|e| Error::corrupt(place, format!("numbers stream: {e}")))?;
    }
    if cpos != comments.len()
        || tpos != text.len()
        || !thumbs.is_empty()
        || ncur.iter().any(|c| !c.is_empty())
    {
        return Err(Error::corrupt(
            place,
            "streams hold more values than the lines use",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Round trip through both models.
    fn rt(data: &[u8]) {
        for v2 in [false, true] {
            let s = encode_with(data, v2).expect("encodes");
            let streams: Vec<(u8, Vec<u8>)> = s.into_iter().map(|s| (s.id, s.data)).collect();
            let mut out = Vec::new();
            decode(
                &streams,
                v2,
                data.len(),
                Place::Block { n: 0, offset: 0 },
                &Limits::DEFAULT,
                &mut out,
            )
            .unwrap();
            assert_eq!(String::from_utf8_lossy(&out), String::from_utf8_lossy(data));
            assert!(out == data);
            // A block of one model is refused as the other when it uses a
            // model-2-only stream.
            if v2 && streams.iter().any(|s| s.0 == S_NUMBERS) {
                let mut o = Vec::new();
                let p = Place::Block { n: 0, offset: 0 };
                assert!(decode(&streams, false, data.len(), p, &Limits::DEFAULT, &mut o).is_err());
            }
        }
    }

    /// Size of stream `id` of `data` encoded as model 1 (0 if absent).
    fn stream_len(data: &[u8], id: u8) -> usize {
        encode_with(data, false)
            .unwrap()
            .iter()
            .find(|s| s.id == id)
            .map_or(0, |s| s.data.len())
    }

    /// The number writer before it was made one copy per number.
    fn write_num_ref(out: &mut Vec<u8>, v: i64, f: NumFmt) {
        if v < 0 {
            out.push(b'-');
        }
        let a = v.unsigned_abs();
        let p = POW10[f.decimals as usize];
        let ip = a / p;
        let mut fp = a % p;
        let mut nd = f.decimals as usize;
        if !f.fixed {
            while nd > 0 && fp.is_multiple_of(10) {
                fp /= 10;
                nd -= 1;
            }
        }
        if ip != 0 || nd == 0 || !f.omit_zero {
            write_u64(out, ip);
        }
        if nd > 0 {
            out.push(b'.');
            let mut buf = [b'0'; 20];
            let mut x = fp;
            for k in (0..nd).rev() {
                buf[k] = b'0' + (x % 10) as u8;
                x /= 10;
            }
            out.extend_from_slice(&buf[..nd]);
        }
    }

    #[test]
    fn residuals_keep_every_i64() {
        let vals = [
            0,
            -1,
            i64::from(i32::MAX),
            i64::from(i32::MIN),
            i64::from(i32::MIN) + 1,
            i64::from(i32::MAX) + 1,
            i64::MIN,
            i64::MAX,
            7,
            i64::from(i32::MIN),
        ];
        let mut r = Residuals::default();
        for &v in &vals {
            r.push(v);
        }
        assert_eq!(r.len(), vals.len());
        assert_eq!(r.big.len(), 5);
        for (i, &v) in vals.iter().enumerate() {
            assert_eq!(r.get(i), v, "index {i}");
        }
        assert_eq!(r.run(3, 4), vals[3..7].to_vec());
    }

    #[test]
    fn write_num_edges() {
        for v in [
            0,
            1,
            -1,
            9,
            10,
            99,
            100,
            i64::MAX,
            i64::MIN,
            i64::MIN + 1,
            10i64.pow(18),
            -(10i64.pow(18)),
        ] {
            for decimals in 0..=MAX_DECIMALS {
                for (fixed, omit_zero) in
                    [(false, false), (true, false), (false, true), (true, true)]
                {
                    let f = NumFmt {
                        decimals,
                        fixed,
                        omit_zero,
                    };
                    let (mut a, mut b) = (b"x".to_vec(), b"x".to_vec());
                    write_num(&mut a, v, f);
                    write_num_ref(&mut b, v, f);
                    assert_eq!(a, b, "{v} {f:?}");
                }
            }
        }
    }

    #[test]
    fn round_i64_edges() {
        for x in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            9.3e18,
            -9.3e18,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            123456.5,
            -123456.5,
        ] {
            assert_eq!(round_i64(x), x.round() as i64, "{x}");
        }
    }

    #[test]
    fn formats() {
        let f = |d, fixed, omit_zero, v| {
            let mut o = Vec::new();
            write_num(
                &mut o,
                v,
                NumFmt {
                    decimals: d,
                    fixed,
                    omit_zero,
                },
            );
            String::from_utf8(o).unwrap()
        };
        assert_eq!(f(3, false, false, 10500), "10.5");
        assert_eq!(f(3, true, false, 10500), "10.500");
        assert_eq!(f(5, false, true, 3124), ".03124");
        assert_eq!(f(5, false, true, -3124), "-.03124");
        assert_eq!(f(3, false, true, 0), "0");
        assert_eq!(f(0, false, false, -7), "-7");
        assert_eq!(f(2, true, true, 5), ".05");
        assert_eq!(f(3, false, false, 2000), "2");
    }

    #[test]
    fn lines_roundtrip() {
        rt(b"");
        rt(b"G1 X10.5 Y20 E.0312\nG1 X10 Y20.25 E.0624 ; c\r\nG92 E0\nG1 E-.8 F2100\n");
        rt(b"N1 G1 X1*33\nN2 G1 X2*99\nM117 Hello world\n;LAYER:3\n(paren) G0 X+1 X01 X-0\n");
        rt(b"G91\nG1 X1 Y-1\nG90\nM83\nG1 E1\nM82\nG1 X0.500 Y.5 E1.20000\nT1\nSET_VELOCITY_LIMIT VELOCITY=20\n");
        rt(b"G92 E0\n;TYPE:Perimeter\nG1 X1 Y1 E.5\nG1 X2 Y2 E.6\n; FEATURE: Infill\nG1 X3 E1\nG1 Y3 E1.5\n;TYPE:Perimeter\nG1 X1 Y1 E2\n");
        rt(b"\0\xff\r\rX\n\n  \t\nG1 X99999999999999999999999.5\ng1 x1 y2\nG1 X1 ");
    }

    #[test]
    fn y_slope_prediction() {
        // 45-degree zigzag infill: Y follows from X and the move before last.
        let mut s = String::from("G90\nG1 X0 Y0\n");
        let (mut x, mut y) = (0i64, 0i64);
        for i in 0..400 {
            let l = 20_000 + (i * 7919) % 13_000;
            if i % 2 == 0 {
                x += l;
                y += l;
            } else {
                x -= 500 + (i % 3) * 7;
                y -= 500 + (i % 3) * 7 - 1000;
            }
            s.push_str(&format!(
                "G1 X{}.{:03} Y{}.{:03} E.5\n",
                x / 1000,
                x % 1000,
                y / 1000,
                y % 1000
            ));
        }
        let st = encode_with(s.as_bytes(), false).unwrap();
        let f = &st.iter().find(|s| s.id == S_FORMATS).unwrap().data;
        let yf = f.chunks_exact(3).find(|c| c[0] == b'Y').unwrap();
        assert_eq!(yf[2] >> VARIANT_SHIFT, 1, "slope predictors chosen");
        rt(s.as_bytes());
        // The flag is refused on other letters.
        let mut streams: Vec<(u8, Vec<u8>)> = st.into_iter().map(|s| (s.id, s.data)).collect();
        let fs = streams.iter_mut().find(|s| s.0 == S_FORMATS).unwrap();
        let xi = fs.1.chunks_exact(3).position(|c| c[0] == b'E').unwrap();
        fs.1[xi * 3 + 2] |= 1 << VARIANT_SHIFT;
        let mut out = Vec::new();
        let p = Place::Block { n: 0, offset: 0 };
        assert!(decode(&streams, false, s.len(), p, &Limits::DEFAULT, &mut out).is_err());
    }

    #[test]
    fn x_move_prediction() {
        // Back-and-forth infill lines of growing length: each X move is
        // minus the one before last, plus 0 or 13.
        let mut s = String::from("G90\nG1 X0 Y0\n");
        let (mut x, mut y, mut len) = (0i64, 0i64, 20_000i64);
        for i in 0..400i64 {
            if i % 2 == 0 {
                len = -len + if len > 0 { -13 } else { 13 };
                x += len;
            } else {
                x += 500;
                y += 400 + (i * 7919) % 101;
            }
            s.push_str(&format!("G1 X{x} Y{y} E1\n"));
        }
        let st = encode_with(s.as_bytes(), false).unwrap();
        let f = &st.iter().find(|s| s.id == S_FORMATS).unwrap().data;
        let xf = f.chunks_exact(3).find(|c| c[0] == b'X').unwrap();
        assert_eq!(xf[2] >> VARIANT_SHIFT, 1, "X move predictors chosen");
        let x = &st
            .iter()
            .find(|s| s.id == S_LETTER0 + LX as u8)
            .unwrap()
            .data;
        // Unpredicted: ~2.5 bytes per value (1000 bytes).
        assert!(x.len() < 700, "X residuals: {x:?}");
        rt(s.as_bytes());
    }

    #[test]
    fn e_follows_width_comments() {
        // E per mm proportional to width - height * (1 - pi/4): after the
        // first line, every E residual is (about) zero.
        let mut s = String::from("G90\nM83\n;TYPE:Perimeter\n;HEIGHT:0.2\nG1 X0 Y0\n");
        let mut x = 0;
        for i in 0..200 {
            let w = 0.4 + f64::from(i % 7) * 0.03;
            x += 10;
            let e = 10.0 * (w - 0.2 * AREA_K) * 0.1;
            s.push_str(&format!(";WIDTH:{w}\nG1 X{x} E{e:.5}\n"));
        }
        rt(s.as_bytes());
        let st = encode_with(s.as_bytes(), false).unwrap();
        let e = &st
            .iter()
            .find(|s| s.id == S_LETTER0 + LE as u8)
            .unwrap()
            .data;
        // The first value (3 varint bytes) is not predicted.
        assert_eq!(e.len(), 200 + 2);
        assert!(
            e[3..].iter().all(|&b| b <= 2),
            "E residuals not predicted: {e:?}"
        );
    }

    #[test]
    fn damaged_streams_are_errors() {
        let data = b"G1 X10.5 Y20 E.0312\nG1 X10 Y20.25 E.0624 ; c\n";
        let mut s = encode(data).unwrap();
        s.extend(encode_with(data, false).unwrap());
        let p = Place::Block { n: 0, offset: 0 };
        for i in 0..s.len() {
            for cut in [0usize, 1] {
                let mut streams: Vec<(u8, Vec<u8>)> =
                    s.iter().map(|s| (s.id, s.data.clone())).collect();
                let l = streams[i].1.len();
                streams[i].1.truncate(l.saturating_sub(1 + cut));
                let mut out = Vec::new();
                let _ = decode(&streams, true, data.len(), p, &Limits::DEFAULT, &mut out);
                let _ = decode(&streams, false, data.len(), p, &Limits::DEFAULT, &mut out);
            }
        }
    }

    /// A thumbnail block as slicers write it: `; thumbnail begin`, the
    /// base64 of `img` in lines of `width` characters after `prefix`, the
    /// end marker, each line ended by `nl`.
    fn thumb_text(img: &[u8], width: usize, prefix: &str, nl: &str) -> String {
        use base64::Engine as _;
        let b64 = base64::engine::general_purpose::STANDARD.encode(img);
        let mut s = format!("G1 X1 Y2 E3{nl}; thumbnail begin 16x16 {}{nl}", b64.len());
        for c in b64.as_bytes().chunks(width) {
            s.push_str(prefix);
            s.push_str(std::str::from_utf8(c).unwrap());
            s.push_str(nl);
        }
        s.push_str(&format!("; thumbnail end{nl}G1 X2 Y3 E4{nl}"));
        s
    }

    /// The thumbnails stream of model 2 for `data` (empty if absent).
    fn thumbs_of(data: &[u8]) -> Vec<u8> {
        encode(data)
            .unwrap()
            .into_iter()
            .find(|s| s.id == S_THUMBS)
            .map_or(Vec::new(), |s| s.data)
    }

    #[test]
    fn thumbnails_are_stored_as_bytes() {
        // PNG-like bytes (incompressible), 1000 of them: 1336 base64
        // characters in lines of 78, the last shorter, padded with `=`.
        let img: Vec<u8> = (0..1000u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        for (w, prefix, nl) in [
            (78, "; ", "\n"),
            (76, ";", "\r\n"),
            (4, ";  ", "\n"),
            (1336, "; ", "\n"),
        ] {
            let t = thumb_text(&img, w, prefix, nl);
            rt(t.as_bytes());
            let th = thumbs_of(t.as_bytes());
            // count 1000 as a varint (2 bytes), then the image itself.
            assert_eq!(th.len(), 2 + img.len(), "width {w} prefix {prefix:?}");
            assert_eq!(&th[2..], &img[..]);
        }
        // Sizes 1, 2 and 3 (two, one and no `=`), and a last line of full width.
        for n in [1usize, 2, 3, 57, 58, 59] {
            let t = thumb_text(&img[..n], 76, "; ", "\n");
            rt(t.as_bytes());
            assert_eq!(thumbs_of(t.as_bytes()).len(), 1 + n, "size {n}");
        }
        // Two thumbnails in one block.
        let t = thumb_text(&img[..300], 78, "; ", "\n") + &thumb_text(&img, 78, "; ", "\n");
        rt(t.as_bytes());
        assert_eq!(thumbs_of(t.as_bytes()).len(), 2 + 300 + 2 + 1000);
        // Without the step (the measured baseline) nothing changes but the
        // streams.
        let tw = Tweaks {
            thumbs: false,
            ..Tweaks::ALL
        };
        let off = encode_tweaked(t.as_bytes(), true, tw).unwrap();
        assert!(off.iter().all(|s| s.id != S_THUMBS));
    }

    #[test]
    fn odd_thumbnail_text_stays_text() {
        let img: Vec<u8> = (0..200u8).collect();
        let good = thumb_text(&img, 78, "; ", "\n");
        // The character before `=` with its unused bits set.
        let at = good.find("=\n").unwrap() - 1;
        let mut bad = good.clone().into_bytes();
        bad[at] += 1;
        let cases = [
            // Not canonical: the last character carries non-zero padding bits.
            String::from_utf8(bad).unwrap(),
            // Unpadded base64.
            good.replace("=\n", "\n"),
            // A short line in the middle.
            good.replacen("AAECAwQFBgcI", "AAECAwQFBgc\n; I", 1),
            // Mixed line endings.
            good.replacen("\n;", "\r\n;", 3),
            // A prefix that changes.
            good.replacen("\n; ", "\n;", 3),
            // The block ends inside the run, without a line end.
            good[..good.find("; thumbnail end").unwrap() - 1].to_string(),
        ];
        for (i, t) in cases.iter().enumerate() {
            assert_ne!(t, &good, "case {i} changes the text");
            rt(t.as_bytes());
        }
        // The non-canonical case is coded as comments, not as bytes.
        assert!(thumbs_of(cases[0].as_bytes()).is_empty());
        assert!(thumbs_of(cases[1].as_bytes()).is_empty());
        // Base64-looking comments without a marker are left alone.
        let t = good.replace("; thumbnail begin", "; thumbnail start");
        rt(t.as_bytes());
        assert!(thumbs_of(t.as_bytes()).is_empty());
    }

    #[test]
    fn damaged_thumbnails_are_errors() {
        let img: Vec<u8> = (0..200u8).collect();
        let t = thumb_text(&img, 78, "; ", "\n");
        let s = encode(t.as_bytes()).unwrap();
        let streams: Vec<(u8, Vec<u8>)> = s.into_iter().map(|s| (s.id, s.data)).collect();
        let p = Place::Block { n: 0, offset: 0 };
        let run = |streams: &[(u8, Vec<u8>)], size: usize| {
            let mut out = Vec::new();
            decode(streams, true, size, p, &Limits::DEFAULT, &mut out).map(|_| out)
        };
        assert_eq!(run(&streams, t.len()).unwrap(), t.as_bytes());
        // The block size bounds the text before it is written.
        let e = run(&streams, t.len() - 1).unwrap_err().to_string();
        assert!(e.contains("exceed the block size"), "{e}");
        // A thumbnail count past its stream, or a stream left over.
        let i = streams.iter().position(|s| s.0 == S_THUMBS).unwrap();
        for (data, what) in [
            (vec![0x80, 0x80, 0x01], "thumbnail size"),
            (vec![0], "empty thumbnail"),
            ([&streams[i].1[..], &[1, 7]].concat(), "more values"),
        ] {
            let mut d = streams.clone();
            d[i].1 = data;
            let e = run(&d, t.len() + 10).unwrap_err().to_string();
            assert!(e.contains(what), "{what}: {e}");
        }
        // Model 1 has no thumbnail opcode.
        let mut out = Vec::new();
        assert!(decode(&streams, false, t.len(), p, &Limits::DEFAULT, &mut out).is_err());
    }

    /// `n` layers of a closed 64-gon (an ellipse) whose radii grow by
    /// `grow` units per layer (a cone: every move differs a little from the
    /// one below it, so exact repeats do not help), with extrusion.
    #[test]
    fn travels_follow_the_previous_layer() {
        // 40 islands at pseudo-random places, printed in the same order on
        // every layer, each a small square whose seam wanders a little:
        // the travel from one island to the next repeats the previous
        // layer's travel from the island nearest to it.
        let mut r = 99u64;
        let mut next = |m: u64| {
            r = r
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((r >> 33) % m) as i64
        };
        let isl: Vec<(i64, i64)> = (0..40).map(|_| (next(150_000), next(150_000))).collect();
        let mut s = String::from("G90\nM83\n;TYPE:Perimeter\n");
        let mm = |v: i64| format!("{}.{:03}", v / 1000, v % 1000);
        for layer in 0..30 {
            s.push_str(&format!("G1 Z{:.2}\n", 0.2 * f64::from(layer + 1)));
            for &(x0, y0) in &isl {
                let (x, y) = (x0 + next(40), y0 + next(40));
                s.push_str(&format!("G0 X{} Y{} F9000\n", mm(x), mm(y)));
                for (dx, dy) in [(3000, 0), (3000, 3000), (0, 3000), (0, 0)] {
                    s.push_str(&format!("G1 X{} Y{} E.1\n", mm(x + dx), mm(y + dy)));
                }
            }
        }
        rt(s.as_bytes());
        let (on, off) = numbers_with_and_without(s.as_bytes(), |t| t.travel = false);
        assert!(on * 10 < off * 9, "travel follow {on} bytes, without {off}");
    }

    fn cone_walls(n: i64, grow: i64) -> String {
        let mut s = String::from("G90\nM83\n;TYPE:External perimeter\n");
        for layer in 0..n {
            s.push_str(&format!("G1 Z{:.2}\n", 0.2 * (layer + 1) as f64));
            let r = (20_000 + layer * grow) as f64;
            let pts: Vec<(i64, i64)> = (0..65)
                .map(|i| {
                    let a = f64::from(i % 64) * std::f64::consts::TAU / 64.0;
                    (
                        (r * a.cos()) as i64 + 50_000,
                        (0.75 * r * a.sin()) as i64 + 50_000,
                    )
                })
                .collect();
            for &(x, y) in &pts {
                s.push_str(&format!(
                    "G1 X{}.{:03} Y{}.{:03} E.03\n",
                    x / 1000,
                    x % 1000,
                    y / 1000,
                    y % 1000
                ));
            }
        }
        s
    }

    #[test]
    fn follow_predictor_follows_the_previous_layer() {
        let s = cone_walls(30, 37);
        rt(s.as_bytes());
        let st = encode(s.as_bytes()).unwrap();
        let f = &st.iter().find(|s| s.id == S_FORMATS).unwrap().data;
        for l in [b'X', b'Y'] {
            let c = f.chunks_exact(3).find(|c| c[0] == l).unwrap();
            assert!(c[2] >> VARIANT_SHIFT >= 2, "{} follow chosen", l as char);
        }
        // Model 1 has to code every move of the shifted layers; model 2
        // follows the previous layer (only the first layer and the layer
        // changes cost much).
        let n2 = st.iter().find(|s| s.id == S_NUMBERS).unwrap().data.len();
        let n1 = stream_len(s.as_bytes(), S_LETTER0 + LX as u8)
            + stream_len(s.as_bytes(), S_LETTER0 + LY as u8);
        assert!(n2 * 2 < n1, "model 2 numbers {n2} bytes, model 1 X+Y {n1}");
    }

    #[test]
    fn follow_state_is_bounded() {
        // One huge layer: the path stops growing at MAX_PATH_POINTS.
        let mut p = Predictor::new(&[NumFmt::default(); NL], true);
        p.set_variants(2, 2);
        for i in 0..(MAX_PATH_POINTS as i64 + 10) {
            p.line_start(true);
            p.update(LX, i);
            p.update(LY, i * 3);
            p.line_end(true);
        }
        assert!(p.cur_pts.len() <= MAX_PATH_POINTS);
    }

    /// Sizes of the numbers stream with every step and without one.
    fn numbers_with_and_without(data: &[u8], off: impl Fn(&mut Tweaks)) -> (usize, usize) {
        let mut t = Tweaks::ALL;
        off(&mut t);
        (numbers_len(data, Tweaks::ALL), numbers_len(data, t))
    }

    /// Size of the model 2 numbers stream with the given steps.
    fn numbers_len(data: &[u8], tw: Tweaks) -> usize {
        encode_tweaked(data, true, tw)
            .unwrap()
            .iter()
            .find(|s| s.id == S_NUMBERS)
            .map_or(0, |s| s.data.len())
    }

    #[test]
    fn by_shape() {
        // Travels at one feedrate, each feature started by `G1 F` at a
        // slow-down speed that changes every few features: by shape, the
        // travel F costs nothing and the feature F only its changes (the
        // same for the S of M106 and M104).
        let mut s = String::from("G90\nM82\nG1 X0 Y0 F6600\n");
        let mut e = 0.0f64;
        for i in 0..2000u32 {
            let slow = 900.0 + f64::from((i / 5 * 7919) % 613) * 1.7;
            let (x, y) = (f64::from(i % 50) * 1.3, f64::from(i % 37) * 0.7);
            s.push_str(&format!("G1 X{x:.3} Y{y:.3} F6600.000\nG1 F{slow:.3}\n"));
            if i % 10 == 0 {
                // Fan and hotend: one S each, set independently.
                let fan = (i / 10 * 37) % 256;
                let temp = 200 + (i / 30) % 5;
                s.push_str(&format!("M106 S{fan}\nM104 S{temp}\n"));
            }
            e += 0.1;
            s.push_str(&format!("G1 X{:.3} Y{y:.3} E{e:.5}\n", x + 2.0));
        }
        rt(s.as_bytes());
        let streams = encode(s.as_bytes()).unwrap();
        let f = streams.iter().find(|s| s.id == S_FORMATS).unwrap();
        let ff = f.data.chunks_exact(3).find(|c| c[0] == b'F').unwrap();
        assert_ne!(ff[2] & BY_SHAPE, 0, "BY_SHAPE set");
        let (on, off) = numbers_with_and_without(s.as_bytes(), |t| t.by_shape = false);
        assert!(on * 20 < off * 19, "by shape {on} bytes, without {off}");
    }

    #[test]
    fn comment_key_ramps() {
        // PrusaSlicer's variable-width perimeters: `;WIDTH:` ramps with a
        // constant step between the moves.
        let mut s = String::from("G90\nM83\n;TYPE:Perimeter\nG1 X0 Y0\n");
        // Ramps of 3-10 values from a pseudo-random start with a
        // pseudo-random step, as the widths between two perimeter corners
        // (demo_gcodes_benchy.gcode: 0.650444 0.61209 0.573736 0.535382).
        let mut r = 12345u64;
        let mut next = |m: u64| {
            r = r
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (r >> 33) % m
        };
        let mut i = 0u32;
        while i < 3000 {
            // The step is not a whole number of units: its rounding moves
            // by one now and then, which breaks exact repeats.
            let (len, w0, step) = (
                3 + next(8),
                400_000 + next(250_000),
                next(60_000_000) as f64 / 1000.0,
            );
            for k in 0..len {
                let w = (w0 as f64 + k as f64 * step) / 1e6;
                s.push_str(&format!(
                    ";WIDTH:{w:.6}\nG1 X{:.3} Y1 E.0{}\n",
                    f64::from(i) * 0.2,
                    1000 + k
                ));
                i += 1;
            }
        }
        rt(s.as_bytes());
        let (on, off) = numbers_with_and_without(s.as_bytes(), |t| t.key_step = false);
        assert!(on * 10 < off * 9, "linear {on} bytes, without {off}");
    }

    #[test]
    fn averaged_e_rate() {
        // A constant extrusion rate, E rounded to 5 decimals on moves of
        // varying length: model 2's averaged rate predicts the rounding
        // better than the rate of the last move alone.
        let mut s = String::from("G90\nM83\n;TYPE:Perimeter\nG1 X0 Y0\n");
        let mut x = 0.0f64;
        for i in 0..3000 {
            let l = 0.1 + f64::from((i * 7919) % 97) / 20.0;
            x += l;
            s.push_str(&format!("G1 X{x:.3} E{:.5}\n", l * 0.033_263_1));
        }
        rt(s.as_bytes());
        let n2 = encode(s.as_bytes())
            .unwrap()
            .iter()
            .find(|s| s.id == S_NUMBERS)
            .unwrap()
            .data
            .len();
        let n1 = stream_len(s.as_bytes(), S_LETTER0 + LX as u8)
            + stream_len(s.as_bytes(), S_LETTER0 + LE as u8);
        assert!(
            n2 * 10 < n1 * 9,
            "model 2 numbers {n2} bytes, model 1 X+E {n1}"
        );
    }

    proptest! {
        #[test]
        fn write_num_matches(v in any::<i64>(), decimals in 0..=MAX_DECIMALS, fixed: bool, omit_zero: bool) {
            let f = NumFmt { decimals, fixed, omit_zero };
            let (mut a, mut b) = (Vec::new(), Vec::new());
            write_num(&mut a, v, f);
            write_num_ref(&mut b, v, f);
            prop_assert_eq!(a, b);
        }

        #[test]
        fn round_i64_matches(x in any::<f64>(), y in -1e7f64..1e7) {
            prop_assert_eq!(round_i64(x), x.round() as i64);
            prop_assert_eq!(round_i64(y), y.round() as i64);
        }

        #[test]
        fn any_bytes(data in prop::collection::vec(any::<u8>(), 0..2000)) {
            rt(&data);
        }

        /// Layered moves with extrusion, mode switches, comment numbers and
        /// extreme values: exercises model 2's follow, turn and averaged
        /// rates (overflow would panic in a debug build).
        #[test]
        fn layered_moves(
            moves in prop::collection::vec(
                (0u8..10, any::<i64>(), any::<i64>(), 0u32..2_000_000, 0u8..6, any::<bool>()),
                0..300,
            ),
            big in any::<bool>(),
        ) {
            let mut s = String::from(";TYPE:Perimeter\n");
            let mut z = 0i64;
            for (kind, x, y, e, d, neg) in moves {
                let (x, y) = if big { (x, y) } else { (x % 200_000, y % 200_000) };
                let num = |v: i64| {
                    let n = Number { mantissa: v.unsigned_abs(), decimals: d, negative: v < 0, ..Number::default() };
                    let mut b = Vec::new();
                    n.write(&mut b);
                    String::from_utf8(b).unwrap()
                };
                match kind {
                    0 => {
                        z += 200;
                        s.push_str(&format!("G1 Z{}\n", num(z)));
                    }
                    1 => s.push_str(["G91\n", "G90\n", "M83\n", "M82\n"][(x & 3) as usize]),
                    2 => s.push_str(&format!(";WIDTH:{}\n", num(i64::from(e))) ),
                    3 => s.push_str(&format!("G0 X{} Y{}\n", num(x), num(y))),
                    4 if neg => s.push_str(&format!("G1 Y{} E{}\n", num(y), num(i64::from(e)))),
                    _ => s.push_str(&format!("G1 X{} Y{} E{}\n", num(x), num(y), num(i64::from(e)))),
                }
            }
            rt(s.as_bytes());
        }

        /// Thumbnails of any bytes, line width and prefix round-trip, and
        /// are stored as their bytes.
        #[test]
        fn thumbnails(img in prop::collection::vec(any::<u8>(), 1..600), w in 1usize..100, p in 0usize..3, crlf: bool) {
            let prefix = ["; ", ";", ";  "][p];
            let t = thumb_text(&img, w, prefix, if crlf { "\r\n" } else { "\n" });
            rt(t.as_bytes());
            let th = thumbs_of(t.as_bytes());
            prop_assert!(th.ends_with(&img));
        }

        #[test]
        fn numbers(vals in prop::collection::vec((any::<bool>(), 0u64..10_000_000, 0u8..7, "[ XYZEFxyz]"), 0..200)) {
            let mut s = String::new();
            for (neg, m, d, l) in vals {
                let n = Number { mantissa: m, decimals: d, negative: neg, ..Number::default() };
                let mut b = Vec::new();
                n.write(&mut b);
                s.push_str(&format!("G1 {l}{}\n", String::from_utf8(b).unwrap()));
            }
            rt(s.as_bytes());
        }
    }
}
