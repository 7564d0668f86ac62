//! The prediction state shared by encoder and decoder (FORMAT.md 7.1,
//! 7.2): positions and modes, the X/Y move, slope, follow and turn
//! candidates with their decayed scores, the extrusion rate per feature,
//! comment key steps.

use super::*;

pub(super) const LX: usize = 23;
pub(super) const LY: usize = 24;
pub(super) const LZ: usize = 25;
pub(super) const LE: usize = 4;
pub(super) const LF: usize = 5;
/// Extrusion-rate slots (one per feature type, selected by a hash of the
/// `;TYPE:`/`;FEATURE:` comment).
pub(super) const FEATURES: usize = 16;

/// Index of the lowest score (ties: the lowest index).
#[inline]
pub(super) fn best_score(s: &[u32]) -> usize {
    let mut b = 0;
    for i in 1..s.len() {
        if s[i] < s[b] {
            b = i;
        }
    }
    b
}

/// Relative change of a feature's extrusion rate that restarts its
/// average (model 2).
pub(super) const RATE_CHANGE: f64 = 0.02;

/// `h0` rotated by the angle from `h1` to `h0` (`[0, 0]` if either is
/// zero), in f64.
#[inline]
pub(super) fn turn(h0: [i64; 2], h1: [i64; 2]) -> [f64; 2] {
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

/// The external context of a Y residual: its candidate's context `e`,
/// moved past the others if the line's first X was predicted exactly.
#[inline(always)]
pub(super) fn y_context(e: usize, x_hit: bool) -> usize {
    e + 9 * usize::from(x_hit)
}

/// Prediction state shared by encoder and decoder (FORMAT.md 7.1).
#[derive(Clone)]
pub(super) struct Predictor {
    pub(super) prev: [i64; NL],
    pub(super) rel_xyz: bool,
    pub(super) rel_e: bool,
    /// Absolute X, Y (in their fixed-point units).
    pub(super) pos: [i64; 2],
    /// `pos` at the start of the current line.
    pub(super) start: [i64; 2],
    /// mm per unit of X and Y; units of E per mm.
    pub(super) mm_x: f64,
    pub(super) mm_y: f64,
    pub(super) e_per_mm_unit: f64,
    /// Extrusion per mm of XY travel (mm of E / mm), per feature.
    pub(super) rate: [f64; FEATURES],
    pub(super) feature: usize,
    /// The last two non-zero XY moves (`pos - start` at line end), newest first.
    pub(super) hist: [[i64; 2]; 2],
    /// The last [`Self::slopes`] call: `dx`, `hist` and the result (any
    /// `hist` with `dx == 0` gives `[0, 0]`, so the start value is valid).
    pub(super) slope_memo: Cell<(i64, [[i64; 2]; 2], [i64; 2])>,
    /// Decayed costs of the Y predictors (0: no change, 1: slope of
    /// `hist[0]`, 2: slope of `hist[1]`).
    pub(super) score: [u32; 3],
    /// A Y number was already read on this line.
    pub(super) y_seen: bool,
    /// Decayed costs of the X predictors (no change, `hist[0].x`,
    /// `-hist[1].x`, `hist[1].x`).
    pub(super) x_score: [u32; 4],
    /// An X number was already read on this line.
    pub(super) x_seen: bool,
    /// Model 2 rules (FORMAT.md 7.2): averaged extrusion rates.
    pub(super) v2: bool,
    /// The first X of this line was predicted exactly (model 2; set by the
    /// caller, which knows the residual).
    pub(super) x_hit: bool,
    /// Keep the scores of every X/Y variant (the encoder), not only the
    /// block's (a decoder).
    pub(super) all_variants: bool,
    /// A `;TYPE:`/`;FEATURE:` comment was seen in this block.
    pub(super) typed: bool,
    /// `10^D` of each comment key's number format.
    pub(super) key_unit: [f64; NL - 26],
    /// Per feature: sums of rate x length and of length since the rate last
    /// changed by more than [`RATE_CHANGE`] (model 2).
    pub(super) esum: [[f64; 2]; FEATURES],
    /// Decayed costs of the follow-mode X predictors (the four above, then
    /// the follow move) and Y predictors (no change, the two slopes, the
    /// follow move).
    pub(super) xf_score: [u32; 5],
    pub(super) yf_score: [u32; 4],
    /// The same with the turn predictor (variant 3): X and Y candidates as
    /// above plus the turned move.
    pub(super) xt_score: [u32; 6],
    pub(super) yt_score: [u32; 8],
    /// The next move if it turns like the last one did (`hist[0]` rotated
    /// by the angle from `hist[1]` to `hist[0]`), in X and Y units.
    pub(super) rot: [f64; 2],
    /// Active X / Y predictor variant: 0 plain, 1 move/slope, 2 follow.
    pub(super) xv: u8,
    pub(super) yv: u8,
    /// Keep the previous-layer path (a block with X_FOLLOW or Y_FOLLOW; the
    /// encoder always does).
    pub(super) follow_on: bool,
    /// The follow move of this line (`[0, 0]` if none).
    pub(super) fol: [i64; 2],
    /// TRAVEL_FOLLOW: the travels (start x, y, end x, y) of the current
    /// and of the reference layer, and a hash grid over the reference's
    /// starts.
    pub(super) travel_on: bool,
    /// The follow-mode scores (xf, yf, xt, yt) of the other kind of line
    /// (travels / lines with E), swapped in when the kind changes.
    pub(super) alt_scores: ([u32; 5], [u32; 4], [u32; 6], [u32; 8]),
    pub(super) on_travel: bool,
    pub(super) cur_trv: Vec<[i64; 4]>,
    pub(super) ref_trv: Vec<[i64; 4]>,
    pub(super) trv_grid: PointGrid,
    /// Absolute Z in Z units.
    pub(super) zpos: i64,
    /// Extrusion path of the current and of the reference layer.
    pub(super) cur_pts: Vec<[i64; 2]>,
    pub(super) ref_pts: Vec<[i64; 2]>,
    /// Z of `cur_pts`, once set.
    pub(super) cur_z: Option<i64>,
    /// Index into `ref_pts` expected next (`usize::MAX`: none).
    pub(super) ptr: usize,
    /// Hash grid over `ref_pts`.
    pub(super) grid: PointGrid,
    /// log2 of the grid cell size in X and Y units.
    pub(super) sx: u32,
    pub(super) sy: u32,
    /// Comment keys with `KEY_STEP`: the value before `prev`, and the
    /// decayed costs of the two candidates (no change, the last step).
    pub(super) key_lin: [bool; NL - 26],
    pub(super) key_prev2: [i64; NL - 26],
    pub(super) key_score: [[u32; 2]; NL - 26],
    /// Last `;WIDTH:` and `;HEIGHT:` comment values (0 = none yet).
    pub(super) width: f64,
    pub(super) height: f64,
    /// Cross-section factor of the extrusion (`width - height * (1 - pi/4)`,
    /// 1 without a usable width); `rate` is per unit of it.
    pub(super) area: f64,
}

impl Predictor {
    pub(super) fn new(fmts: &[NumFmt; NL], v2: bool) -> Self {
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
    pub(super) fn set_variants(&mut self, xv: u8, yv: u8) {
        self.xv = xv;
        self.yv = yv;
        self.all_variants = false;
        self.follow_on = xv >= 2 || yv >= 2;
    }

    /// Start of a line; `has_e`: the line has an E number (its shape has
    /// an E slot).
    #[inline(always)]
    pub(super) fn line_start(&mut self, has_e: bool) {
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

    #[inline(always)]
    pub(super) fn line_end(&mut self, has_e: bool) {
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
}

impl Predictor {
    /// The slope predictions `[dx * h0.y / h0.x, dx * h1.y / h1.x]` of a
    /// Y after an X move of `dx` on this line (rounded half away from zero;
    /// 0 where `h.x == 0` or `dx == 0`).
    #[inline]
    pub(super) fn slopes(&self, dx: i64) -> [i64; 2] {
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
    pub(super) fn y_cands(&self) -> Option<[i64; 3]> {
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
    pub(super) fn yf_cands(&self) -> Option<[i64; 8]> {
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
    pub(super) fn seg_len(&self) -> f64 {
        let dx = self.pos[0].wrapping_sub(self.start[0]) as f64 * self.mm_x;
        let dy = self.pos[1].wrapping_sub(self.start[1]) as f64 * self.mm_y;
        (dx * dx + dy * dy).sqrt()
    }

    /// Candidate X moves for the first X number of a line.
    #[inline]
    pub(super) fn x_cands(&self) -> Option<[i64; 4]> {
        if self.x_seen {
            return None;
        }
        let [h0, h1] = self.hist;
        Some([0, h0[0], h1[0].wrapping_neg(), h1[0]])
    }

    /// Candidate X moves of the follow variant.
    #[inline]
    pub(super) fn xf_cands(&self) -> Option<[i64; 6]> {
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
    pub(super) fn plain_x(&self) -> i64 {
        if self.rel_xyz {
            0
        } else {
            self.prev[LX]
        }
    }

    /// The Y prediction without the slope predictors.
    #[inline]
    pub(super) fn plain_y(&self) -> i64 {
        if self.rel_xyz {
            0
        } else {
            self.prev[LY]
        }
    }

    /// The prediction of an X (`li = LX`) or Y number by predictor variant
    /// `var` (0 plain, 1 move/slope, 2 follow), and its external context
    /// (FORMAT.md 7.2): X: the index of the chosen candidate (0 if none
    /// applies); Y: 1 + that index, 0 if none applies.
    #[inline]
    pub(super) fn predict_xy(&self, li: usize, var: u8) -> (i64, usize) {
        /// `base` plus the candidate with the lowest score, and its index
        /// plus `off`; `base` and 0 without candidates.
        #[inline(always)]
        pub(super) fn pick(
            base: i64,
            c: Option<&[i64]>,
            score: &[u32],
            off: usize,
        ) -> (i64, usize) {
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
    pub(super) fn predict_ext(&self, li: usize) -> (i64, usize) {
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
                (p, y_context(e, self.x_hit))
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

    #[inline(always)]
    pub(super) fn update(&mut self, li: usize, v: i64) {
        let p = self.prev[li];
        self.prev[li] = v;
        #[inline(always)]
        pub(super) fn decay(s: &mut [u32], c: &[i64], d: i64) {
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
    pub(super) fn rate_slot(&self) -> usize {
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
    pub(super) fn mode(&mut self, m: u8) {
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
