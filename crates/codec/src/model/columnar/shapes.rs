//! Shapes: a line with its numbers and texts replaced by slots, the
//! opcodes they are written in (FORMAT.md 7.1), and the parsed form the
//! decoder replays.

use super::*;

pub(super) const OP_END_NONE: u8 = 0;
pub(super) const OP_END_LF: u8 = 1;
pub(super) const OP_END_CRLF: u8 = 2;
pub(super) const OP_LIT: u8 = 3;
pub(super) const OP_NUM: u8 = 4;
pub(super) const OP_COMMENT: u8 = 5;
pub(super) const OP_TEXT: u8 = 6;
pub(super) const OP_CHK: u8 = 7;
pub(super) const OP_MODE: u8 = 8;
/// Model 2: a run of base64 lines, `prefix_len: u8, prefix, width: varint`
/// (FORMAT.md 7.2); the image bytes come from [`S_THUMBS`].
pub(super) const OP_THUMB: u8 = 9;

pub(super) const MODE_G90: u8 = 0;
pub(super) const MODE_G91: u8 = 1;
pub(super) const MODE_M82: u8 = 2;
pub(super) const MODE_M83: u8 = 3;

/// Most shapes a block may have.
pub(super) const MAX_SHAPES: usize = 1 << 16;

/// The index of each BY_SHAPE letter among them (in letter order).
pub(super) fn by_shape_index(by_shape: &[bool; 26]) -> [u8; 26] {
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
pub(super) fn intern(
    shapes: &mut HashMap<Vec<u8>, u32>,
    list: &mut Vec<Vec<u8>>,
    tpl: &[u8],
) -> Option<u32> {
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

/// One element of a parsed shape.
#[derive(Debug, Clone, Copy)]
pub(super) enum Elem {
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

/// Where a parsed shape's elements are in the element list
/// (`elems[start..end]`), and whether it has an E number slot.
#[derive(Debug, Clone, Copy)]
pub(super) struct ShapeAt {
    pub(super) start: u32,
    pub(super) end: u32,
    pub(super) has_e: bool,
}

/// Parses the shape body `tb[c.pos..body_end]` into elements appended to
/// `elems` (literal and prefix offsets are into `tb`); `has_fmt(li)`: number
/// slot `li` has a number format. The decoder parses the shape table with
/// it, the encoder each new shape it makes, so both walk the same elements.
pub(super) fn parse_shape(
    c: &mut Cursor<'_>,
    body_end: usize,
    v2: bool,
    has_fmt: impl Fn(usize) -> bool,
    elems: &mut Vec<Elem>,
) -> Result<ShapeAt> {
    let place = c.place;
    let tb = c.buf;
    let start_elems = elems.len() as u32;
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
                if li as usize >= NL || !has_fmt(li as usize) {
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
    Ok(ShapeAt {
        start: start_elems,
        end: elems.len() as u32,
        has_e,
    })
}
