//! The walk over a block's lines that the encoder and the decoder share
//! (FORMAT.md 7.1, 7.2): for each line, its shape's elements in order —
//! which number slot is predicted how, with which context and key, which
//! comment, text or thumbnail is taken from which stream, which state
//! updates follow (predictor, modes, by-shape memory). It is written once,
//! generic over a [`Side`]: the decoder's reads each residual and writes
//! the line's text; the encoder's takes each true value (and records its
//! residuals) and writes nothing.

use super::*;

/// What differs between the directions of the walk.
pub(super) trait Side {
    /// The value of the number in slot `li` with key `key` (the slot and
    /// whether the line has no E number), predicted `p` in context `ext`:
    /// a decoder reads the residual and returns `p + residual`; an encoder
    /// returns the line's next value (its residual is `v - p`).
    fn number(
        &mut self,
        pred: &Predictor,
        li: usize,
        key: usize,
        p: i64,
        ext: usize,
    ) -> Result<i64>;

    /// A line starts.
    #[inline(always)]
    fn line_start(&mut self) {}
    /// Literal bytes of the shape.
    #[inline(always)]
    fn lit(&mut self, _: &[u8]) -> Result<()> {
        Ok(())
    }
    /// Number `v` is written in format `f`.
    #[inline(always)]
    fn number_text(&mut self, _v: i64, _f: NumFmt) -> Result<()> {
        Ok(())
    }
    /// A comment, a text item or a line end.
    #[inline(always)]
    fn bytes(&mut self, _: &[u8]) {}
    /// A recomputed `*` checksum of the line so far.
    #[inline(always)]
    fn checksum(&mut self) {}
    /// A thumbnail image written as base64 lines of `width` characters
    /// after `prefix`, separated by `end`.
    #[inline(always)]
    fn thumb(&mut self, _bytes: &[u8], _prefix: &[u8], _width: usize, _end: &[u8]) -> Result<()> {
        Ok(())
    }
    /// The line has ended.
    #[inline(always)]
    fn line_end(&mut self) -> Result<()> {
        Ok(())
    }
}

/// The byte streams the walk reads items from (the decoder's from the
/// block; the encoder's as it writes them).
pub(super) struct Texts<'a> {
    pub(super) comments: &'a [u8],
    pub(super) text: &'a [u8],
    pub(super) thumbs: &'a [u8],
}

/// The state of the walk: the predictor, the by-shape memory, and how far
/// the text streams are read.
pub(super) struct Walk {
    pub(super) pred: Predictor,
    fmts: [NumFmt; NL],
    by_shape: [bool; 26],
    bs_idx: [u8; 26],
    nbs: usize,
    /// The last value of each by-shape letter on a line of each shape
    /// (`nbs` per shape).
    shape_mem: Vec<Option<i64>>,
    /// The last value of each by-shape letter on the current line (set
    /// where the line's bit is set); they go to `shape_mem` at its end.
    line_last: [i64; 26],
    cpos: usize,
    tpos: usize,
    thumbs: usize,
    place: Place,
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

impl Walk {
    /// A walk with predictor `pred` (configured by the caller), the
    /// block's number formats and its by-shape letters, over `shapes`
    /// shapes (more can be added with [`Self::shapes`]).
    pub(super) fn new(
        pred: Predictor,
        fmts: [NumFmt; NL],
        by_shape: [bool; 26],
        shapes: usize,
        place: Place,
    ) -> Self {
        let nbs = by_shape.iter().filter(|&&b| b).count();
        Walk {
            pred,
            fmts,
            by_shape,
            bs_idx: by_shape_index(&by_shape),
            nbs,
            shape_mem: vec![None; shapes * nbs],
            line_last: [0; 26],
            cpos: 0,
            tpos: 0,
            thumbs: 0,
            place,
        }
    }

    /// The block now has `n` shapes.
    pub(super) fn shapes(&mut self, n: usize) {
        self.shape_mem.resize(n * self.nbs, None);
    }

    /// Walks one line of shape `id` (`elems`, literals in `lits`).
    #[inline(always)]
    pub(super) fn line<S: Side>(
        &mut self,
        id: usize,
        shape: ShapeAt,
        elems: &[Elem],
        lits: &[u8],
        t: &Texts<'_>,
        side: &mut S,
    ) -> Result<()> {
        let place = self.place;
        let has_e = shape.has_e;
        side.line_start();
        self.pred.line_start(has_e);
        let mem_at = id * self.nbs;
        // Which by-shape letters the line set (bit k: `line_last[k]`).
        let mut line_set = 0u32;
        for e in &elems[shape.start as usize..shape.end as usize] {
            match *e {
                Elem::Lit(at, n) => side.lit(&lits[at as usize..(at + n) as usize])?,
                Elem::Num(li, noe) => {
                    let li = li as usize;
                    let (mut p, ext) = self.pred.predict_ext(li);
                    let by_shape = li < 26 && self.by_shape[li];
                    if by_shape {
                        if let Some(m) = self.shape_mem[mem_at + self.bs_idx[li] as usize] {
                            p = m;
                        }
                    }
                    let key = li + NL * usize::from(noe);
                    let v = side.number(&self.pred, li, key, p, ext)?;
                    if li == LX && !self.pred.x_seen {
                        self.pred.x_hit = v.wrapping_sub(p) == 0;
                    }
                    self.pred.update(li, v);
                    if by_shape {
                        let k = self.bs_idx[li] as usize;
                        self.line_last[k] = v;
                        line_set |= 1 << k;
                    }
                    side.number_text(v, self.fmts[li])?;
                }
                Elem::Comment => {
                    let c = take_text(t.comments, &mut self.cpos, place, "comment")?;
                    self.pred.comment(c);
                    side.bytes(c);
                }
                Elem::Text => side.bytes(take_text(t.text, &mut self.tpos, place, "text")?),
                Elem::Chk => side.checksum(),
                Elem::Mode(m) => self.pred.mode(m),
                Elem::Thumb(at, width, plen, crlf) => {
                    let prefix = &lits[at as usize..at as usize + plen as usize];
                    let end: &[u8] = if crlf { b"\r\n" } else { b"\n" };
                    let mut c = Cursor::new(t.thumbs, place);
                    c.pos = self.thumbs;
                    let n = c.len(c.remaining() as u64, "thumbnail size")?;
                    let bytes = c.bytes(n)?;
                    if n == 0 {
                        return Err(Error::corrupt(place, "empty thumbnail"));
                    }
                    self.thumbs = c.pos;
                    side.thumb(bytes, prefix, width as usize, end)?;
                }
                Elem::End(op) => match op {
                    OP_END_LF => side.bytes(b"\n"),
                    OP_END_CRLF => side.bytes(b"\r\n"),
                    _ => {}
                },
            }
        }
        self.pred.line_end(has_e);
        while line_set != 0 {
            let k = line_set.trailing_zeros() as usize;
            line_set &= line_set - 1;
            self.shape_mem[mem_at + k] = Some(self.line_last[k]);
        }
        side.line_end()
    }

    /// Whether every item of the text streams was used.
    pub(super) fn used_all(&self, t: &Texts<'_>) -> bool {
        self.cpos == t.comments.len() && self.tpos == t.text.len() && self.thumbs == t.thumbs.len()
    }
}
