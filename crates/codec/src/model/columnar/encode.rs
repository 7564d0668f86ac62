//! The encoder: formats, shapes and per-variant residuals of a block, the
//! choice of the X/Y predictor variants, and the streams.

use super::*;

/// One letter's residuals under each X/Y predictor variant.
pub(super) type VariantValues = [Residuals; 4];

/// Residuals in 4 bytes each (the encoder holds a block's X and Y
/// residuals under all four variants until it has chosen one): those that
/// do not fit an `i32` (or are `i32::MIN`, the marker) are kept aside with
/// their index.
#[derive(Default)]
pub(super) struct Residuals {
    pub(super) small: Vec<i32>,
    /// (index, value) of the marked entries, in index order.
    pub(super) big: Vec<(usize, i64)>,
}

impl Residuals {
    pub(super) fn push(&mut self, r: i64) {
        match i32::try_from(r) {
            Ok(x) if x != i32::MIN => self.small.push(x),
            _ => {
                self.big.push((self.small.len(), r));
                self.small.push(i32::MIN);
            }
        }
    }

    pub(super) fn len(&self) -> usize {
        self.small.len()
    }

    #[inline]
    pub(super) fn get(&self, i: usize) -> i64 {
        match self.small[i] {
            i32::MIN => self.big[self.big.partition_point(|&(j, _)| j < i)].1,
            x => i64::from(x),
        }
    }

    /// Entries `at..at + n` as `i64`s.
    pub(super) fn run(&self, at: usize, n: usize) -> Vec<i64> {
        (at..at + n).map(|i| self.get(i)).collect()
    }
}

/// A number of a block as the encoder holds it until the X/Y variants are
/// chosen: its key, X hits (for a Y), context under each variant, and its
/// residual (the same under every variant) or, for X and Y, its index in
/// the per-variant residuals.
#[derive(Clone, Copy)]
pub(super) struct NumEntry {
    pub(super) key: u8,
    pub(super) hits: u8,
    pub(super) ext: [u8; 4],
    pub(super) v: i64,
}

impl NumEntry {
    /// The residual under variant `w`.
    #[inline]
    pub(super) fn residual(&self, xy: &[[VariantValues; 2]; 2], w: usize) -> i64 {
        let (class, li) = (self.key as usize / NL, self.key as usize % NL);
        if li == LX || li == LY {
            xy[li - LX][class][w].get(self.v as usize)
        } else {
            self.v
        }
    }
}

/// The encoding side of the walk: takes each number's true value from the
/// line's values and records its residuals (under every X/Y variant) until
/// the variants are chosen.
pub(super) struct Survey {
    /// The values of the line's number slots, in order, and the next one.
    pub(super) vals: Vec<i64>,
    pub(super) at: usize,
    /// The residuals of the line's first X under each variant.
    pub(super) first_x: Option<[i64; 4]>,
    /// Every number of the block in order (16 bytes a number: X and Y
    /// residuals are in `xy_vals`, 4 bytes each, `v` is their index there).
    pub(super) all: Vec<NumEntry>,
    /// For X (k = 0) and Y (k = 1), per class (with E, without E) and
    /// variant: the residuals, to choose the variant by trial coding.
    pub(super) xy_vals: [[VariantValues; 2]; 2],
}

impl Side for Survey {
    #[inline(always)]
    fn line_start(&mut self) {
        self.first_x = None;
    }

    #[inline]
    fn number(
        &mut self,
        pred: &Predictor,
        li: usize,
        key: usize,
        p: i64,
        ext: usize,
    ) -> Result<i64> {
        let Some(&v) = self.vals.get(self.at) else {
            return Err(Error::corrupt(
                Place::Block { n: 0, offset: 0 },
                "encoder: a number slot without a value",
            ));
        };
        self.at += 1;
        let class = key / NL;
        let entry = if li == LX || li == LY {
            // The residual and external context under each X/Y predictor
            // variant; for a Y, bit w of `hits` is set if the line's first
            // X had residual 0 under X variant w.
            let mut r = [0; 4];
            let mut ext = [0; 4];
            for var in 0..4 {
                let (p, e) = pred.predict_xy(li, var as u8);
                r[var] = v.wrapping_sub(p);
                ext[var] = e as u8;
            }
            if li == LX && self.first_x.is_none() {
                self.first_x = Some(r);
            }
            let hits = match (li, self.first_x) {
                (LY, Some(xr)) => (0..4).fold(0u8, |m, w| m | u8::from(xr[w] == 0) << w),
                _ => 0,
            };
            let t = &mut self.xy_vals[li - LX][class];
            let at = t[0].len() as i64;
            for (t, r) in t.iter_mut().zip(r) {
                t.push(r);
            }
            NumEntry {
                key: key as u8,
                hits,
                ext,
                v: at,
            }
        } else {
            NumEntry {
                key: key as u8,
                hits: 0,
                ext: [ext as u8; 4],
                v: v.wrapping_sub(p),
            }
        };
        self.all.push(entry);
        Ok(v)
    }
}

/// Values per stream the encoder trial-codes to choose the X/Y predictors.
pub(super) const TRIAL: usize = 16384;
/// Runs the trial values are taken from.
pub(super) const TRIAL_CHUNKS: usize = 2;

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
    // Pass 2: shapes and values.
    let mut shapes: HashMap<Vec<u8>, u32> = HashMap::new();
    let mut shape_list: Vec<Vec<u8>> = Vec::new();
    // Each shape parsed as the decoder parses it: the walk goes over the
    // same elements in both directions.
    let mut elems: Vec<Elem> = Vec::new();
    let mut shape_at: Vec<ShapeAt> = Vec::new();
    let mut line_ids: Vec<u8> = Vec::new();
    let mut comments: Vec<u8> = Vec::new();
    let mut text: Vec<u8> = Vec::new();
    let mut thumbs: Vec<u8> = Vec::new();
    let mut nums: Vec<Vec<u8>> = vec![Vec::new(); 52];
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
    let place = Place::Block { n: 0, offset: 0 };
    let mut walk = Walk::new(pred, fmts, by_shape, 0, place);
    let mut survey = Survey {
        vals: Vec::with_capacity(8),
        at: 0,
        first_x: None,
        all: Vec::new(),
        xy_vals: Default::default(),
    };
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
    // The previous line was a `; thumbnail begin` marker.
    let mut after_marker = false;
    let mut it = lines(data);
    while let Some(line) = it.next() {
        tpl.clear();
        lit.clear();
        survey.vals.clear();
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
        } else {
            let toks = parser.parse(line.text);
            let lt = line.text;
            let mut seen_cmd = false;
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
                            }
                            continue;
                        }
                        if t.kind == TokenKind::Word {
                            seen_cmd = true;
                        }
                        let li = letter_index(t.letter);
                        let exact = li.and_then(|li| {
                            Some((li, is_exact(&mut scratch, li, &n, &bytes[1..])?))
                        });
                        match exact {
                            Some((li, v)) => {
                                lit.push(bytes[0]);
                                flush(&mut tpl, &mut lit);
                                tpl.push(OP_NUM);
                                tpl.push(li as u8);
                                survey.vals.push(v);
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
                        // Model 2: `;WIDTH:0.45` and the like become a
                        // literal and a number of the comment key's
                        // pseudo-letter.
                        let num = if v2 && t.kind == TokenKind::Comment {
                            comment_number(bytes).and_then(|(ki, at)| {
                                let (n, _) = Number::parse(&bytes[at..])?;
                                Some((ki, at, is_exact(&mut scratch, 26 + ki, &n, &bytes[at..])?))
                            })
                        } else {
                            None
                        };
                        if let Some((ki, at, v)) = num {
                            lit.extend_from_slice(&bytes[..at]);
                            flush(&mut tpl, &mut lit);
                            tpl.push(OP_NUM);
                            tpl.push((26 + ki) as u8);
                            survey.vals.push(v);
                            continue;
                        }
                        flush(&mut tpl, &mut lit);
                        tpl.push(OP_COMMENT);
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
            flush(&mut tpl, &mut lit);
            tpl.push(match line.ending {
                Ending::Lf => OP_END_LF,
                Ending::CrLf => OP_END_CRLF,
                Ending::None => OP_END_NONE,
            });
        }
        let id = intern(&mut shapes, &mut shape_list, &tpl)? as usize;
        if id == shape_at.len() {
            let mut c = Cursor::new(&shape_list[id], place);
            let end = shape_list[id].len();
            shape_at.push(parse_shape(&mut c, end, v2, |_| true, &mut elems).ok()?);
            walk.shapes(shape_at.len());
        }
        survey.at = 0;
        let texts = Texts {
            comments: &comments,
            text: &text,
            thumbs: &thumbs,
        };
        walk.line(
            id,
            shape_at[id],
            &elems,
            &shape_list[id],
            &texts,
            &mut survey,
        )
        .ok()?;
        debug_assert_eq!(survey.at, survey.vals.len());
        put_varint(&mut line_ids, id as u64);
    }
    let Survey { all, xy_vals, .. } = survey;
    // Choose the X and Y predictor variants by trial-coding the first
    // TRIAL residuals of each class with gcz-entropy's adaptive coder (the
    // predictors can break repeats the match model finds, so a cheap
    // estimate is not enough). Ties go to the simpler variant. Files in the
    // per-letter layout keep to the variants older decoders know (0, 1).
    // Model 1 (level fast) codes its streams with static rANS or zstd,
    // not the adaptive coder: its trials use the static coder too
    // (measured on the corpus, 2026-12-22: 0.27% smaller in total than
    // adaptive trials, 6.5% less encode CPU).
    let trial = |v: &[i64]| {
        if v2 {
            gcz_entropy::encode_ints_adaptive(v).len()
        } else {
            gcz_entropy::encode_ints_static(v).len()
        }
    };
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
                        trial(&c.run(0, c.len()))
                    } else {
                        (0..TRIAL_CHUNKS)
                            .map(|i| {
                                let at = (c.len() - run) * i / (TRIAL_CHUNKS - 1);
                                trial(&c.run(at, run))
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
                    e = y_context(e, n.hits >> var[0] & 1 != 0);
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
