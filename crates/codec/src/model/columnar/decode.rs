//! The decoder: rebuilds a block from its streams.

use super::*;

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
    let mut shape_at: Vec<ShapeAt> = Vec::with_capacity(nshapes);
    for _ in 0..nshapes {
        let len = c.len(tb.len() as u64, "shape size")?;
        let body_end = c.pos + len;
        shape_at.push(parse_shape(
            &mut c,
            body_end,
            v2,
            |li| fmts[li].is_some(),
            &mut elems,
        )?);
    }
    if !c.is_empty() {
        return Err(Error::corrupt(place, "shape table has trailing bytes"));
    }
    // Replay.
    let ids = get(S_LINES);
    let texts = Texts {
        comments: get(S_COMMENTS),
        text: get(S_TEXT),
        thumbs: get(S_THUMBS),
    };
    let mut ic = Cursor::new(ids, place);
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
    let mut walk = Walk::new(pred, fmts, by_shape, shape_at.len(), place);
    let used_all = match streams.iter().find(|(i, _)| *i == S_NUMBERS) {
        Some(_) if !v2 => {
            return Err(Error::corrupt(place, "numbers stream in a model 1 block"));
        }
        Some((_, b)) => {
            let dec = RangeDecoder::new(b)
                .map_err(|e| Error::corrupt(place, format!("numbers stream: {e}")))?;
            let mut side = Dec::new(
                out,
                decoded_size,
                place,
                Context {
                    dec,
                    models: NumModels::new(),
                },
            );
            replay(&mut walk, &mut ic, &shape_at, &elems, tb, &texts, &mut side)?;
            side.nums
                .dec
                .finish()
                .map_err(|e| Error::corrupt(place, format!("numbers stream: {e}")))?;
            true
        }
        None => {
            let ncur: Vec<Cursor<'_>> = (0..26u8)
                .map(|i| Cursor::new(get(S_LETTER0 + i), place))
                .chain((0..26u8).map(|i| Cursor::new(get(S_LETTER1 + i), place)))
                .collect();
            let mut side = Dec::new(out, decoded_size, place, PerLetter { ncur });
            replay(&mut walk, &mut ic, &shape_at, &elems, tb, &texts, &mut side)?;
            side.nums.ncur.iter().all(|c| c.is_empty())
        }
    };
    if !used_all || !walk.used_all(&texts) {
        return Err(Error::corrupt(
            place,
            "streams hold more values than the lines use",
        ));
    }
    Ok(())
}

/// Walks every line of the block (shape ids from `ic`).
fn replay<S: Side>(
    walk: &mut Walk,
    ic: &mut Cursor<'_>,
    shape_at: &[ShapeAt],
    elems: &[Elem],
    tb: &[u8],
    texts: &Texts<'_>,
    side: &mut S,
) -> Result<()> {
    while !ic.is_empty() {
        let id = ic.varint()? as usize;
        let &shape = shape_at
            .get(id)
            .ok_or_else(|| Error::corrupt(ic.place, "shape id out of range"))?;
        walk.line(id, shape, elems, tb, texts, side)?;
    }
    Ok(())
}

/// Where the decoder's residuals come from.
trait Residuals {
    /// The residual of key `key` (slot + [`NL`] x no E) in context `ext`.
    fn residual(&mut self, key: usize, ext: usize) -> Result<i64>;
}

/// Model 2: the context-coded numbers stream ([`S_NUMBERS`]).
struct Context<'a> {
    dec: RangeDecoder<'a>,
    models: NumModels,
}

impl Residuals for Context<'_> {
    #[inline(always)]
    fn residual(&mut self, key: usize, ext: usize) -> Result<i64> {
        Ok(self.models.decode(&mut self.dec, key, ext))
    }
}

/// Model 1: one varint stream per letter and line class.
struct PerLetter<'a> {
    ncur: Vec<Cursor<'a>>,
}

impl Residuals for PerLetter<'_> {
    #[inline(always)]
    fn residual(&mut self, key: usize, _: usize) -> Result<i64> {
        // Letters only (checked with the formats).
        let (class, li) = (key / NL, key % NL);
        self.ncur[li + 26 * class].svarint()
    }
}

/// The decoding side of the walk: residuals from `nums`, the block's text
/// to `out` (at most `limit` bytes).
struct Dec<'o, N> {
    out: &'o mut Vec<u8>,
    limit: usize,
    place: Place,
    line_start: usize,
    nums: N,
}

impl<'o, N> Dec<'o, N> {
    fn new(out: &'o mut Vec<u8>, limit: usize, place: Place, nums: N) -> Self {
        Dec {
            out,
            limit,
            place,
            line_start: 0,
            nums,
        }
    }

    #[inline(always)]
    fn check(&self) -> Result<()> {
        if self.out.len() > self.limit {
            return Err(Error::corrupt(
                self.place,
                "decoded lines exceed the block size",
            ));
        }
        Ok(())
    }
}

impl<N: Residuals> Side for Dec<'_, N> {
    #[inline(always)]
    fn number(&mut self, _: &Predictor, _: usize, key: usize, p: i64, ext: usize) -> Result<i64> {
        Ok(p.wrapping_add(self.nums.residual(key, ext)?))
    }
    #[inline(always)]
    fn line_start(&mut self) {
        self.line_start = self.out.len();
    }
    #[inline(always)]
    fn lit(&mut self, b: &[u8]) -> Result<()> {
        self.out.extend_from_slice(b);
        self.check()
    }
    #[inline(always)]
    fn number_text(&mut self, v: i64, f: NumFmt) -> Result<()> {
        write_num(self.out, v, f);
        self.check()
    }
    #[inline(always)]
    fn bytes(&mut self, b: &[u8]) {
        self.out.extend_from_slice(b);
    }
    #[inline(always)]
    fn checksum(&mut self) {
        let x = gcz_gcode::checksum(&self.out[self.line_start..]);
        self.out.push(b'*');
        write_u64(self.out, u64::from(x));
    }
    #[inline(always)]
    fn thumb(&mut self, bytes: &[u8], prefix: &[u8], width: usize, end: &[u8]) -> Result<()> {
        write_thumb(bytes, prefix, width, end, self.limit, self.place, self.out)
    }
    #[inline(always)]
    fn line_end(&mut self) -> Result<()> {
        self.check()
    }
}
