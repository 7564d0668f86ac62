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
