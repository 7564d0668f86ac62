//! The columnar G-code models (models 1 and 2).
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
//!
//! Modules: `format` (number formats and writing), `stats` (choosing
//! the formats), `shapes` (shape opcodes and table), `predict` (the
//! prediction state), `follow` (previous-layer geometry), `comments`
//! (comment keys and what comments tell the predictor), `thumbs`
//! (thumbnail runs), `walk` (the walk over a block's lines that the
//! encoder and the decoder share: slot order, predictions, contexts, state
//! updates), `encode` (tokenizer, variant choice, streams; its side of
//! the walk records residuals) and `decode` (its side reads them).

mod comments;
mod decode;
#[cfg(feature = "encode")]
mod encode;
mod follow;
mod format;
mod predict;
mod shapes;
#[cfg(feature = "encode")]
mod stats;
#[cfg(test)]
mod tests;
mod thumbs;
mod walk;

use std::cell::Cell;
use std::collections::HashMap;

use gcz_entropy::bucket;
use gcz_gcode::{lines, Ending, Number, Parser, TokenKind};

use super::numcoder::{NumModels, KEYS};
use super::{Kind, RawStream};
use crate::bytes::{put_varint, zigzag, Cursor};
use crate::{Error, Limits, Place, Result};
use gcz_entropy::{RangeDecoder, RangeEncoder};

use comments::*;
#[cfg(feature = "encode")]
use encode::*;
use follow::*;
use format::*;
use predict::*;
use shapes::*;
#[cfg(feature = "encode")]
use stats::*;
use thumbs::*;
use walk::*;

pub use decode::decode;
pub use format::{write_num, NumFmt, MAX_DECIMALS};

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

/// Format flag of X (model 2, bit 4): on lines without E, the follow move
/// is the previous layer's travel that started nearest (FORMAT.md 7.2).
const TRAVEL_FOLLOW: u8 = 16;

/// Encodes a block with the columnar model; `None` if it does not fit the
/// model's limits (too many distinct shapes).
#[cfg(feature = "encode")]
pub fn encode(data: &[u8]) -> Option<Vec<RawStream>> {
    encode_with(data, true)
}

/// `encode` as model 2 (`v2 = true`: numbers in one context-coded
/// stream, `S_NUMBERS`, what the encoder writes) or as model 1 (`false`:
/// per-letter streams, the layout of files written before model 2; kept so
/// that decoding them stays tested).
#[cfg(feature = "encode")]
pub fn encode_with(data: &[u8], v2: bool) -> Option<Vec<RawStream>> {
    encode_tweaked(data, v2, Tweaks::ALL)
}

/// Model 2 steps that a block's format flags switch on or off (all on in
/// what the encoder writes; tests measure each one's gain).
#[cfg(feature = "encode")]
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

#[cfg(feature = "encode")]
impl Tweaks {
    pub(crate) const ALL: Tweaks = Tweaks {
        by_shape: true,
        key_step: true,
        travel: true,
        thumbs: true,
    };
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
