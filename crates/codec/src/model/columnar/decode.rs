//! The decoder: rebuilds a block from its streams.

use super::*;

pub(super) fn take_text<'a>(
    s: &'a [u8],
    pos: &mut usize,
    place: Place,
    what: &str,
) -> Result<&'a [u8]> {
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
