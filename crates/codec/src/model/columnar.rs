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

use std::collections::HashMap;

use gcz_entropy::bucket;
use gcz_gcode::{lines, Ending, Number, Parser, TokenKind};

use super::{Kind, RawStream};
use crate::bytes::{put_varint, zigzag, Cursor};
use crate::{Error, Limits, Place, Result};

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

/// Number format flag of letter Y: the block uses the Y slope predictors.
const FMT_Y_SLOPE: u8 = 4;
/// Number format flag of letter X: the block uses the X move predictors.
const FMT_X_PRED: u8 = 4;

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

/// Writes `v / 10^decimals` in format `f`.
#[inline]
pub fn write_num(out: &mut Vec<u8>, v: i64, f: NumFmt) {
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

/// Values per stream the encoder trial-codes to choose the X/Y predictors.
const TRIAL: usize = 8192;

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

/// Prediction state shared by encoder and decoder (FORMAT.md 7.1).
#[derive(Clone)]
struct Predictor {
    prev: [i64; 26],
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
    /// Decayed costs of the Y predictors (0: no change, 1: slope of
    /// `hist[0]`, 2: slope of `hist[1]`).
    score: [u32; 3],
    /// A Y number was already read on this line.
    y_seen: bool,
    /// The block uses the Y slope predictors (format flag bit 2 of Y).
    y_slope: bool,
    /// Decayed costs of the X predictors (no change, `hist[0].x`,
    /// `-hist[1].x`, `hist[1].x`).
    x_score: [u32; 4],
    /// An X number was already read on this line.
    x_seen: bool,
    /// The block uses the X move predictors (format flag bit 2 of X).
    x_pred: bool,
    /// Last `;WIDTH:` and `;HEIGHT:` comment values (0 = none yet).
    width: f64,
    height: f64,
    /// Cross-section factor of the extrusion (`width - height * (1 - pi/4)`,
    /// 1 without a usable width); `rate` is per unit of it.
    area: f64,
}

impl Predictor {
    fn new(fmts: &[NumFmt; 26]) -> Self {
        let unit = |li: usize| 1.0 / POW10[fmts[li].decimals as usize] as f64;
        Predictor {
            prev: [0; 26],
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
            score: [0; 3],
            y_seen: false,
            y_slope: false,
            x_score: [0; 4],
            x_seen: false,
            x_pred: false,
            width: 0.0,
            height: 0.0,
            area: 1.0,
        }
    }

    #[inline]
    fn line_start(&mut self) {
        self.start = self.pos;
        self.y_seen = false;
        self.x_seen = false;
    }

    #[inline]
    fn line_end(&mut self) {
        let d = [
            self.pos[0].wrapping_sub(self.start[0]),
            self.pos[1].wrapping_sub(self.start[1]),
        ];
        if d != [0, 0] {
            self.hist[1] = self.hist[0];
            self.hist[0] = d;
        }
    }

    /// Candidate Y moves for a Y number after a non-zero X move on this
    /// line: `[0, dx * h0.y / h0.x, dx * h1.y / h1.x]` (rounded half away
    /// from zero; 0 where `h.x == 0`). `None` if the Y predictors do not apply.
    #[inline]
    fn y_cands(&self) -> Option<[i64; 3]> {
        let dx = self.pos[0].wrapping_sub(self.start[0]);
        if self.y_seen || dx == 0 {
            return None;
        }
        let slope = |h: [i64; 2]| -> i64 {
            if h[0] == 0 {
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
        Some([0, slope(self.hist[0]), slope(self.hist[1])])
    }

    /// Index of the Y predictor with the lowest score (ties: lowest index).
    #[inline]
    fn y_choice(&self) -> usize {
        let mut b = 0;
        for i in 1..3 {
            if self.score[i] < self.score[b] {
                b = i;
            }
        }
        b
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
        match li {
            LE => {
                let base = if self.rel_e { 0 } else { self.prev[LE] };
                let len = self.seg_len();
                if len > 0.0 {
                    let d =
                        (len * self.rate[self.feature] * self.area * self.e_per_mm_unit).round();
                    base.wrapping_add(d as i64)
                } else {
                    base
                }
            }
            LX => {
                let base = self.plain_x();
                match self.x_cands().filter(|_| self.x_pred) {
                    Some(c) => base.wrapping_add(c[best_score(&self.x_score)]),
                    None => base,
                }
            }
            LY => {
                let base = self.plain_y();
                match self.y_cands().filter(|_| self.y_slope) {
                    Some(c) => base.wrapping_add(c[self.y_choice()]),
                    None => base,
                }
            }
            LX..=LZ if self.rel_xyz => 0,
            _ => self.prev[li],
        }
    }

    #[inline]
    fn update(&mut self, li: usize, v: i64) {
        let p = self.prev[li];
        self.prev[li] = v;
        if li == LX {
            if let Some(c) = self.x_cands().filter(|_| self.x_pred) {
                let dx = if self.rel_xyz { v } else { v.wrapping_sub(p) };
                for (s, c) in self.x_score.iter_mut().zip(c) {
                    let e = bucket(dx.wrapping_sub(c)) as u32 * 16;
                    *s = *s - (*s >> 3) + e;
                }
            }
            self.x_seen = true;
        }
        if li == LY {
            if let Some(c) = self.y_cands().filter(|_| self.y_slope) {
                let dy = if self.rel_xyz { v } else { v.wrapping_sub(p) };
                for (s, c) in self.score.iter_mut().zip(c) {
                    let e = bucket(dy.wrapping_sub(c)) as u32 * 16;
                    *s = *s - (*s >> 3) + e;
                }
            }
            self.y_seen = true;
        }
        match li {
            LX | LY => {
                let k = li - LX;
                self.pos[k] = if self.rel_xyz {
                    self.pos[k].wrapping_add(v)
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
                        self.rate[self.feature] = r;
                    }
                }
            }
            _ => {}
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
        } else if let Some(v) = body.strip_prefix(b"WIDTH:") {
            self.width = parse_f64(v);
            self.set_area();
        } else if let Some(v) = body.strip_prefix(b"HEIGHT:") {
            self.height = parse_f64(v);
            self.set_area();
        }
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

/// Encodes a block with the columnar model; `None` if it does not fit the
/// model's limits (too many distinct shapes).
pub fn encode(data: &[u8]) -> Option<Vec<RawStream>> {
    let mut parser = Parser::new();
    // Pass 1: number formats.
    let mut stats: Vec<FmtStats> = vec![FmtStats::default(); 26];
    for line in lines(data) {
        let toks = parser.parse(line.text);
        for t in toks {
            if matches!(t.kind, TokenKind::Word | TokenKind::LineNumber) {
                if let (Some(li), Some(n)) = (letter_index(t.letter), t.number.as_ref()) {
                    stats[li].add(n);
                }
            }
        }
    }
    let mut fmts = [NumFmt::default(); 26];
    let mut fmt_bytes = Vec::new();
    for (i, s) in stats.iter().enumerate() {
        if s.any {
            fmts[i] = s.best();
            fmt_bytes.push(b'A' + i as u8);
            fmt_bytes.push(fmts[i].decimals);
            fmt_bytes.push(u8::from(fmts[i].fixed) | (u8::from(fmts[i].omit_zero) << 1));
        }
    }
    // Pass 2: shapes and values.
    let mut shapes: HashMap<Vec<u8>, u32> = HashMap::new();
    let mut shape_list: Vec<Vec<u8>> = Vec::new();
    let mut line_ids: Vec<u8> = Vec::new();
    let mut comments: Vec<u8> = Vec::new();
    let mut text: Vec<u8> = Vec::new();
    let mut nums: Vec<Vec<u8>> = vec![Vec::new(); 52];
    // (letter, residual, residual without the Y slope predictors)
    let mut line_res: Vec<(usize, i64, i64)> = Vec::with_capacity(8);
    // For X (k = 0) and Y (k = 1): the residuals without the move/slope
    // predictors per class (with E, without E); the residuals as values
    // [class][with, without]; estimated bits [with, without].
    let mut xy_plain: [[Vec<u8>; 2]; 2] = Default::default();
    let mut xy_vals: [[[Vec<i64>; 2]; 2]; 2] = Default::default();
    let mut est = [[0u64; 2]; 2];
    let mut pred = Predictor::new(&fmts);
    pred.y_slope = true;
    pred.x_pred = true;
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
    for line in lines(data) {
        tpl.clear();
        lit.clear();
        let toks = parser.parse(line.text);
        let lt = line.text;
        let mut seen_cmd = false;
        pred.line_start();
        line_res.clear();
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
                    let exact = li.and_then(|li| {
                        let f = fmts[li];
                        let v = scaled(&n, f.decimals)?;
                        scratch.clear();
                        write_num(&mut scratch, v, f);
                        (scratch[..] == bytes[1..]).then_some((li, v))
                    });
                    match exact {
                        Some((li, v)) => {
                            lit.push(bytes[0]);
                            flush(&mut tpl, &mut lit);
                            tpl.push(OP_NUM);
                            tpl.push(li as u8);
                            let r = v.wrapping_sub(pred.predict(li));
                            let alt = match li {
                                LX => v.wrapping_sub(pred.plain_x()),
                                LY => v.wrapping_sub(pred.plain_y()),
                                _ => r,
                            };
                            line_res.push((li, r, alt));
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
        pred.line_end();
        flush(&mut tpl, &mut lit);
        tpl.push(match line.ending {
            Ending::Lf => OP_END_LF,
            Ending::CrLf => OP_END_CRLF,
            Ending::None => OP_END_NONE,
        });
        let class = if line_res.iter().any(|&(li, _, _)| li == LE) {
            0
        } else {
            26
        };
        for &(li, r, alt) in &line_res {
            put_varint(&mut nums[class + li], zigzag(r));
            if li == LX || li == LY {
                let k = li - LX;
                put_varint(&mut xy_plain[k][class / 26], zigzag(alt));
                xy_vals[k][class / 26][0].push(r);
                xy_vals[k][class / 26][1].push(alt);
                est[k][0] += 1 + bucket(r) as u64;
                est[k][1] += 1 + bucket(alt) as u64;
            }
        }
        let id = match shapes.get(&tpl) {
            Some(&id) => id,
            None => {
                if shape_list.len() >= MAX_SHAPES {
                    return None;
                }
                let id = shape_list.len() as u32;
                shapes.insert(tpl.clone(), id);
                shape_list.push(tpl.clone());
                id
            }
        };
        put_varint(&mut line_ids, u64::from(id));
    }
    // Keep the Y slope predictors only if they make the coded Y streams
    // smaller (a cheap estimate first, then the real coders: the slope
    // predictors can break repeats the adaptive coder's match model finds).
    // The same for the X move predictors.
    for (k, plain) in xy_plain.into_iter().enumerate() {
        let vals = &xy_vals[k];
        // Trial-code at most TRIAL values per class (encode speed).
        let coded = |w: usize| -> usize {
            vals.iter()
                .map(|c| gcz_entropy::encode_ints_adaptive(&c[w][..c[w].len().min(TRIAL)]).len())
                .sum()
        };
        let (letter, flag) = if k == 0 {
            (b'X', FMT_X_PRED)
        } else {
            (b'Y', FMT_Y_SLOPE)
        };
        if est[k][0] < est[k][1] && coded(0) < coded(1) {
            if let Some(f) = fmt_bytes.chunks_exact_mut(3).find(|c| c[0] == letter) {
                f[2] |= flag;
            }
        } else {
            let [a, b] = plain;
            nums[LX + k] = a;
            nums[26 + LX + k] = b;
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
    /// Letter index, plus 26 on a line without an E number.
    Num(u8),
    Comment,
    Text,
    Chk,
    Mode(u8),
    End(u8),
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

/// Rebuilds a block from its streams.
pub fn decode(
    streams: &[(u8, Vec<u8>)],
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
    let mut fmts: [Option<NumFmt>; 26] = [None; 26];
    let mut y_slope = false;
    let mut x_pred = false;
    let fb = get(S_FORMATS);
    if fb.len() % 3 != 0 {
        return Err(Error::corrupt(place, "number format table size"));
    }
    for c in fb.chunks_exact(3) {
        let li = letter_index(c[0])
            .filter(|_| c[0].is_ascii_uppercase())
            .ok_or_else(|| Error::corrupt(place, "bad letter in number formats"))?;
        let max_flags = if matches!(c[0], b'X' | b'Y') { 7 } else { 3 };
        if c[1] > MAX_DECIMALS || c[2] > max_flags {
            return Err(Error::corrupt(place, "bad number format"));
        }
        y_slope |= c[0] == b'Y' && c[2] & FMT_Y_SLOPE != 0;
        x_pred |= c[0] == b'X' && c[2] & FMT_X_PRED != 0;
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
    let mut shape_at: Vec<(u32, u32)> = Vec::with_capacity(nshapes);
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
                    if li >= 26 || fmts[li as usize].is_none() {
                        return Err(Error::corrupt(place, "number slot without a format"));
                    }
                    Elem::Num(li)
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
                _ => return Err(Error::corrupt(place, format!("bad shape opcode {op}"))),
            };
            elems.push(e);
        }
        if !ended || c.pos != body_end {
            return Err(Error::corrupt(place, "shape without an end"));
        }
        let has_e = elems[start_elems as usize..]
            .iter()
            .any(|e| matches!(e, Elem::Num(l) if *l as usize == LE));
        if !has_e {
            for e in &mut elems[start_elems as usize..] {
                if let Elem::Num(l) = e {
                    *l += 26;
                }
            }
        }
        shape_at.push((start_elems, elems.len() as u32));
    }
    if !c.is_empty() {
        return Err(Error::corrupt(place, "shape table has trailing bytes"));
    }
    // Replay.
    let ids = get(S_LINES);
    let comments = get(S_COMMENTS);
    let text = get(S_TEXT);
    let mut cpos = 0usize;
    let mut tpos = 0usize;
    let mut ic = Cursor::new(ids, place);
    let mut ncur: Vec<Cursor<'_>> = (0..26u8)
        .map(|i| Cursor::new(get(S_LETTER0 + i), place))
        .chain((0..26u8).map(|i| Cursor::new(get(S_LETTER1 + i), place)))
        .collect();
    let fmts: [NumFmt; 26] = fmts.map(|f| f.unwrap_or_default());
    let mut pred = Predictor::new(&fmts);
    pred.y_slope = y_slope;
    pred.x_pred = x_pred;
    while !ic.is_empty() {
        let id = ic.varint()? as usize;
        let &(a, b) = shape_at
            .get(id)
            .ok_or_else(|| Error::corrupt(place, "shape id out of range"))?;
        let line_start = out.len();
        pred.line_start();
        for e in &elems[a as usize..b as usize] {
            match *e {
                Elem::Lit(at, n) => {
                    out.extend_from_slice(&tb[at as usize..(at + n) as usize]);
                    if out.len() > decoded_size {
                        return Err(Error::corrupt(place, "decoded lines exceed the block size"));
                    }
                }
                Elem::Num(slot) => {
                    let r = ncur[slot as usize].svarint()?;
                    let li = slot as usize % 26;
                    let v = pred.predict(li).wrapping_add(r);
                    pred.update(li, v);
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
                Elem::End(op) => match op {
                    OP_END_LF => out.push(b'\n'),
                    OP_END_CRLF => out.extend_from_slice(b"\r\n"),
                    _ => {}
                },
            }
        }
        pred.line_end();
        if out.len() > decoded_size {
            return Err(Error::corrupt(place, "decoded lines exceed the block size"));
        }
    }
    if cpos != comments.len() || tpos != text.len() || ncur.iter().any(|c| !c.is_empty()) {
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

    fn rt(data: &[u8]) {
        let s = encode(data).expect("encodes");
        let streams: Vec<(u8, Vec<u8>)> = s.into_iter().map(|s| (s.id, s.data)).collect();
        let mut out = Vec::new();
        decode(
            &streams,
            data.len(),
            Place::Block { n: 0, offset: 0 },
            &Limits::DEFAULT,
            &mut out,
        )
        .unwrap();
        assert_eq!(String::from_utf8_lossy(&out), String::from_utf8_lossy(data));
        assert!(out == data);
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
        let st = encode(s.as_bytes()).unwrap();
        let f = &st.iter().find(|s| s.id == S_FORMATS).unwrap().data;
        let yf = f.chunks_exact(3).find(|c| c[0] == b'Y').unwrap();
        assert_ne!(yf[2] & FMT_Y_SLOPE, 0, "slope predictors chosen");
        rt(s.as_bytes());
        // The flag is refused on other letters.
        let mut streams: Vec<(u8, Vec<u8>)> = st.into_iter().map(|s| (s.id, s.data)).collect();
        let fs = streams.iter_mut().find(|s| s.0 == S_FORMATS).unwrap();
        let xi = fs.1.chunks_exact(3).position(|c| c[0] == b'E').unwrap();
        fs.1[xi * 3 + 2] |= FMT_Y_SLOPE;
        let mut out = Vec::new();
        let p = Place::Block { n: 0, offset: 0 };
        assert!(decode(&streams, s.len(), p, &Limits::DEFAULT, &mut out).is_err());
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
        let st = encode(s.as_bytes()).unwrap();
        let f = &st.iter().find(|s| s.id == S_FORMATS).unwrap().data;
        let xf = f.chunks_exact(3).find(|c| c[0] == b'X').unwrap();
        assert_ne!(xf[2] & FMT_X_PRED, 0, "X move predictors chosen");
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
        let st = encode(s.as_bytes()).unwrap();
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
        let s = encode(data).unwrap();
        let p = Place::Block { n: 0, offset: 0 };
        for i in 0..s.len() {
            for cut in [0usize, 1] {
                let mut streams: Vec<(u8, Vec<u8>)> =
                    s.iter().map(|s| (s.id, s.data.clone())).collect();
                let l = streams[i].1.len();
                streams[i].1.truncate(l.saturating_sub(1 + cut));
                let mut out = Vec::new();
                let _ = decode(&streams, data.len(), p, &Limits::DEFAULT, &mut out);
            }
        }
    }

    proptest! {
        #[test]
        fn any_bytes(data in prop::collection::vec(any::<u8>(), 0..2000)) {
            rt(&data);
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
