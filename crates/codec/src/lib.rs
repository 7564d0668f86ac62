//! gcz-codec: lossless, structure-aware compression of G-code into `.gcz`.
//!
//! The pipeline, one module per stage:
//!
//! 1. **lines** – the input is cut into *blocks* of whole lines (by default
//!    about 2 MiB, ending where a new layer starts; see [`encoder`]). Every
//!    block decodes on its own, so a reader can start at any layer.
//! 2. **model** – each block's lines become *streams* (FORMAT.md section 7): the
//!    columnar G-code model splits them into command ids, per-letter numbers,
//!    comments and a verbatim fallback; the verbatim model keeps the bytes.
//! 3. **stream coding** – each stream is stored raw, with zstd, or with an
//!    entropy coder, whichever is smallest (FORMAT.md section 4).
//! 4. **blocks** – framed with a header (position in the original, first
//!    line, layer and Z, stream table, xxh3 of the decoded bytes) and a
//!    CRC32 ([`container`]).
//! 5. **file** – a header (magic, version), the blocks, an index of the
//!    blocks and a fixed footer with the whole original's xxh3.
//!
//! The byte layout is specified in `FORMAT.md` at the repository root.
//! Decoding checks every checksum and never allocates more than [`Limits`]
//! allow, whatever a damaged or hostile file claims.
//!
//! ```
//! use gcz_codec::{decode, encode, EncodeOptions};
//!
//! let gcode = b";LAYER_CHANGE\nG1 Z0.2 F7800\nG1 X10.5 Y20 E0.0312\nG1 X12 Y20 E0.0624\n";
//! let gcz = encode(gcode, &EncodeOptions::default()).unwrap();
//! assert_eq!(&gcz[..4], b"\x89GCZ");
//! assert_eq!(decode(&gcz).unwrap(), gcode);
//! ```

// Without the `encode` feature (the decoding half, what gcz-stream and
// gcz-capi link) the encoder's entry points are not compiled; helpers the
// model shares with it stay, unused there. The full build (`encode`, what
// `cargo clippy --workspace` checks) warns about dead code as usual.
#![cfg_attr(not(feature = "encode"), allow(dead_code, unused_imports))]

pub mod bgcode;
// Integer writing and reading of the streams.
mod bytes;
pub mod container;
pub mod decoder;
#[cfg(feature = "encode")]
pub mod encoder;
mod error;
pub mod info;
pub mod layers;
mod limits;
// The models (FORMAT.md section 7).
mod model;
mod par;
// Stream codings (FORMAT.md section 4).
mod streams;

/// The model and stream layers below the file format, for the crate's
/// `profile` example and the spec tests (which rewrite blocks as version-1
/// files). Not part of the API: any release may change it.
#[doc(hidden)]
pub mod internals {
    pub use crate::bytes::Cursor;
    pub use crate::model::columnar::{decode as columnar_decode, stream_name};
    #[cfg(feature = "encode")]
    pub use crate::model::columnar::{
        encode as columnar_encode, encode_with as columnar_encode_with,
    };
    #[cfg(feature = "encode")]
    pub use crate::streams::{encode_stream, StreamOptions};
}

pub use bgcode::BgcodeOutcome;
pub use decoder::{
    decode, decode_block_at, decode_text_to_threads, decode_to, decode_to_threads, read_index,
    read_section, salvage, Block, DecodeStats, FileIndex, Reader, SalvageReport,
};
#[cfg(feature = "encode")]
pub use encoder::{
    encode, encode_auto, encode_reader, encode_reader_threads, encode_to, encode_to_threads,
    EncodeOptions, EncodeStats, Encoder, Level, ModelChoice,
};
pub use error::{Error, Place, Result};
pub use info::{inspect, FileInfo};
pub use limits::Limits;
