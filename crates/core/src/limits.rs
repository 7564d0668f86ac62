//! Decoder limits: bounds on what a (possibly hostile) file header may make
//! a decoder allocate. Every size read from a file is checked against these
//! before any buffer of that size is allocated (the approach of image-rs/png's
//! `Limits`). `gcz-codec` re-exports this type.

use crate::{Error, Place, Result};

/// Bounds checked before the decoder allocates anything a file asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest decoded size of one block, in bytes.
    pub max_block_decoded: u64,
    /// Largest stored (compressed) size of one block, in bytes.
    pub max_block_stored: u64,
    /// Largest block header, in bytes.
    pub max_block_header: u64,
    /// Most streams in one block.
    pub max_streams: u64,
    /// Largest decoded size of one stream, in bytes.
    pub max_stream_decoded: u64,
    /// Most entries in a per-block table (line shapes, nodes, ...).
    pub max_table_entries: u64,
    /// Most blocks in a file (bounds the index allocation).
    pub max_blocks: u64,
    /// Longest line the columnar model will rebuild, in bytes.
    pub max_line_len: u64,
}

impl Limits {
    /// Limits for a host decoder: blocks up to 64 MiB (the encoder never
    /// writes more than 32 MiB, and 4 MiB with its default block size).
    pub const DEFAULT: Limits = Limits {
        max_block_decoded: 64 << 20,
        max_block_stored: 80 << 20,
        max_block_header: 1 << 16,
        max_streams: 64,
        max_stream_decoded: 64 << 20,
        max_table_entries: 1 << 20,
        max_blocks: 1 << 26,
        max_line_len: 64 << 20,
    };

    /// Limits of a small board decoding files written with `gcz encode
    /// --profile embedded` (FORMAT.md 7.3): the stored block (what the board
    /// reads into RAM before decoding it) is at most
    /// [`crate::compact::EMBEDDED_MAX_STORED`] bytes; decoded blocks are
    /// streamed, so their size costs no memory, but is bounded as well.
    pub const EMBEDDED: Limits = Limits {
        max_block_decoded: crate::compact::EMBEDDED_MAX_DECODED as u64,
        max_block_stored: crate::compact::EMBEDDED_MAX_STORED as u64,
        max_block_header: 256,
        max_streams: 1,
        max_stream_decoded: crate::compact::EMBEDDED_MAX_STORED as u64,
        max_table_entries: 0,
        max_blocks: 1 << 26,
        max_line_len: u64::MAX,
    };

    /// Accepts anything (for trusted input and tests).
    pub const UNLIMITED: Limits = Limits {
        max_block_decoded: u64::MAX,
        max_block_stored: u64::MAX,
        max_block_header: u64::MAX,
        max_streams: u64::MAX,
        max_stream_decoded: u64::MAX,
        max_table_entries: u64::MAX,
        max_blocks: u64::MAX,
        max_line_len: u64::MAX,
    };

    /// `Err(Error::Limit)` naming `what` and `place` if `value > limit`.
    pub fn check(value: u64, limit: u64, what: &'static str, place: Place) -> Result<()> {
        if value > limit {
            Err(Error::Limit {
                place,
                what,
                value,
                limit,
            })
        } else {
            Ok(())
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Limits::DEFAULT
    }
}
