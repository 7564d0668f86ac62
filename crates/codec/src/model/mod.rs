//! Models: how a block's bytes become streams and back.
//!
//! * [`MODEL_VERBATIM`] (0): one stream holding the block's bytes.
//! * [`MODEL_COLUMNAR`] (1): the G-code model (lines -> tokens -> columnar streams).

pub mod columnar;
pub mod verbatim;

use crate::{Limits, Place, Result};

/// Model id of the verbatim model.
pub const MODEL_VERBATIM: u8 = 0;
/// Model id of the columnar G-code model.
pub const MODEL_COLUMNAR: u8 = 1;

/// What a stream holds, which decides which codings the encoder tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Text or bytes: stored or zstd.
    Bytes,
    /// LEB128 varints (zigzag for signed values): stored, zstd or an entropy coder.
    Ints,
}

/// A stream produced by a model, before stream coding.
#[derive(Debug, Clone)]
pub struct RawStream {
    pub id: u8,
    pub kind: Kind,
    pub data: Vec<u8>,
}

/// Runs the columnar model over a block; `None` if it does not apply.
pub fn columnar_encode(data: &[u8]) -> Option<Vec<RawStream>> {
    columnar::encode(data)
}

/// Human name of a stream id of a model (for `gcz info`).
pub fn stream_name(model: u8, id: u8) -> &'static str {
    match model {
        MODEL_VERBATIM => "bytes",
        MODEL_COLUMNAR => columnar::stream_name(id),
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
        MODEL_COLUMNAR => columnar::decode(streams, decoded_size, place, limits, out),
        _ => Err(crate::Error::corrupt(
            place,
            format!("unknown model {model}"),
        )),
    }
}
