//! Errors of the streaming decoder. Damage in the file is reported through
//! [`gcz_codec::Error`], which names the block number and its byte offset in
//! the `.gcz`; seeking errors name the target and what the file holds.

use thiserror::Error;

/// A failure to decode or to seek.
#[derive(Debug, Error)]
pub enum Error {
    /// The file is damaged, truncated, not a `.gcz`, or reading it failed.
    /// The inner error names the place (block `n` at byte `offset`, index, footer).
    #[error(transparent)]
    Codec(#[from] gcz_codec::Error),
    /// A seek target beyond what the file holds.
    #[error("cannot seek to {what} {target}: {have}")]
    OutOfRange {
        what: &'static str,
        target: u64,
        /// What the file has, e.g. "the file has layers 0..=41".
        have: String,
    },
    /// The index says layer `layer` starts inside block `block`, but the
    /// layer rule (FORMAT.md section 6) finds no such start in its lines.
    #[error("layer {layer}: the index places its start in block {block} (at byte {offset}), but no line there starts it")]
    LayerNotFound { layer: u64, block: u64, offset: u64 },
    /// A single line longer than the decoder's line limit (`next_line` only;
    /// `io::Read` has no such limit).
    #[error(
        "line {line} (at decoded byte {offset}) is longer than the line limit of {limit} bytes"
    )]
    LineTooLong { line: u64, offset: u64, limit: u64 },
    /// A saved [`crate::Position`] that does not belong to this file.
    #[error("position does not match this file: {0}")]
    BadPosition(String),
    /// An earlier error stopped the decoder; seek to continue elsewhere.
    #[error("the decoder stopped after an earlier error in block {block}; seek to resume")]
    Stopped { block: u64 },
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Codec(gcz_codec::Error::Io(e))
    }
}

impl Error {
    /// The block number this error concerns, if any.
    pub fn block(&self) -> Option<u64> {
        match self {
            Error::Codec(e) => e.block(),
            Error::LayerNotFound { block, .. } | Error::Stopped { block } => Some(*block),
            _ => None,
        }
    }

    /// True if the error is about the file's content or the request (as
    /// opposed to an I/O failure of the underlying reader).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Codec(e) => e.is_bad_input(),
            _ => true,
        }
    }

    /// Converts to an `io::Error` (for the `io::Read` implementation): I/O
    /// errors pass through, everything else is `InvalidData`.
    pub fn into_io(self) -> std::io::Error {
        match self {
            Error::Codec(gcz_codec::Error::Io(e)) => e,
            e => std::io::Error::new(std::io::ErrorKind::InvalidData, e),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl From<gcz_core::Error> for Error {
    fn from(e: gcz_core::Error) -> Self {
        Error::Codec(e.into())
    }
}
