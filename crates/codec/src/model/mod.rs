//! Models: how a block's bytes become streams and back.
//!
//! * [`MODEL_VERBATIM`] (0): one stream holding the block's bytes.
//! * [`MODEL_COLUMNAR`] (1): the first G-code model (lines -> tokens ->
//!   columnar streams, one stream per letter); decoded, no longer written.
//! * [`MODEL_COLUMNAR2`] (2): the G-code model as written now: the same
//!   lines and streams, numbers context-coded in one stream.
//! * [`MODEL_COMPACT`] (3): the embedded profile's model (FORMAT.md 7.3):
//!   one range-coded stream read line by line with fixed-size state; its
//!   decoder is `gcz_core::compact` (`no_std`), its tokenizer [`compact`].

pub mod columnar;
pub mod compact;
pub mod numcoder;
pub mod verbatim;

use crate::{Limits, Place, Result};

/// Model id of the verbatim model.
pub const MODEL_VERBATIM: u8 = 0;
/// Model id of the first columnar G-code model (per-letter number streams;
/// still decoded, no longer written).
pub const MODEL_COLUMNAR: u8 = 1;
/// Model id of the columnar G-code model with context-coded numbers, the
/// follow predictor and averaged extrusion rates (FORMAT.md 7.2).
pub const MODEL_COLUMNAR2: u8 = 2;
/// Model id of the compact model of the embedded profile (FORMAT.md 7.3).
pub const MODEL_COMPACT: u8 = gcz_core::compact::MODEL_COMPACT;

/// What a stream holds, which decides which codings the encoder tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Text or bytes: stored or zstd.
    Bytes,
    /// LEB128 varints (zigzag for signed values): stored, zstd or an entropy coder.
    Ints,
    /// Already entropy-coded by the model: always stored.
    Coded,
}

/// A stream produced by a model, before stream coding.
#[derive(Debug, Clone)]
pub struct RawStream {
    pub id: u8,
    pub kind: Kind,
    pub data: Vec<u8>,
}

/// Runs the columnar model over a block: the model id and its streams;
/// `None` if it does not apply.
#[cfg(feature = "encode")]
pub fn columnar_encode(data: &[u8]) -> Option<(u8, Vec<RawStream>)> {
    columnar::encode(data).map(|s| (MODEL_COLUMNAR2, s))
}

/// Human name of a stream id of a model (for `gcz info`).
pub fn stream_name(model: u8, id: u8) -> &'static str {
    match model {
        MODEL_VERBATIM => "bytes",
        MODEL_COLUMNAR | MODEL_COLUMNAR2 => columnar::stream_name(id),
        MODEL_COMPACT => "compact",
        _ => "unknown",
    }
}

/// Rebuilds a block from its decoded streams (`streams[i]` = (id, bytes)), appending to `out`.
pub fn decode(
    model: u8,
    streams: &[(u8, Vec<u8>)],
    decoded_size: usize,
    place: Place,
    limits: &Limits,
    out: &mut Vec<u8>,
) -> Result<()> {
    match model {
        MODEL_VERBATIM => verbatim::decode(streams, decoded_size, place, out),
        MODEL_COLUMNAR => columnar::decode(streams, false, decoded_size, place, limits, out),
        MODEL_COLUMNAR2 => columnar::decode(streams, true, decoded_size, place, limits, out),
        MODEL_COMPACT => compact::decode(streams, decoded_size, place, limits, out),
        _ => Err(crate::Error::corrupt(
            place,
            format!("unknown model {model}"),
        )),
    }
}
