//! Errors of the decoding core (`no_std`): every variant that concerns a
//! place in a `.gcz` file names it (block number and byte offset, index,
//! header or footer).

use core::fmt;

/// Where in a `.gcz` file a problem was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// The fixed file header at offset 0.
    Header,
    /// Block number `n` (0-based) starting at byte `offset` of the `.gcz` file.
    Block { n: u64, offset: u64 },
    /// The block index near the end of the file.
    Index { offset: u64 },
    /// The fixed 40-byte footer at the end of the file.
    Footer,
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Header => write!(f, "file header"),
            Place::Block { n, offset } => write!(f, "block {n} (at byte {offset})"),
            Place::Index { offset } => write!(f, "block index (at byte {offset})"),
            Place::Footer => write!(f, "footer"),
        }
    }
}

/// A failure to parse or decode. The messages are the ones `gcz-codec`
/// prints (it converts these into its own error type).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// The input does not start with the `.gcz` magic bytes.
    #[error("not a .gcz file (the first bytes are not the .gcz magic)")]
    NotGcz,
    /// The file was written by a newer (or unknown) format version.
    #[error(
        "unsupported .gcz format version {found} (this decoder reads versions 1 to {supported})"
    )]
    UnsupportedVersion { found: u16, supported: u16 },
    /// The file ends early.
    #[error("truncated .gcz file: {place} is cut off")]
    Truncated { place: Place },
    /// A checksum (CRC32 of the stored bytes, or xxh3 of the decoded bytes) does not match.
    #[error("{place} is damaged: {what} checksum mismatch")]
    Checksum { place: Place, what: &'static str },
    /// A structure is inconsistent (bad field value, wrong magic, sizes that
    /// do not add up, a model-3 stream that decodes to nonsense).
    #[error("{place} is damaged: {what}")]
    Corrupt { place: Place, what: &'static str },
    /// A header asks for more memory or items than the decoder's
    /// [`crate::Limits`] allow.
    #[error("{place} exceeds a decoder limit: {what} = {value}, limit {limit}")]
    Limit {
        place: Place,
        what: &'static str,
        value: u64,
        limit: u64,
    },
    /// The block uses a model or stream coding this decoder does not have
    /// (the core decodes model 0 with stored streams and model 3).
    #[error("{place} needs a full decoder: model {model}, stream coding {coding}")]
    Unsupported { place: Place, model: u8, coding: u8 },
    /// The storage could not be read (a [`crate::source::ReadAt`] error).
    #[error("cannot read {place} from storage")]
    Read { place: Place },
    /// The decoded content does not match the checksum of the original stored in the footer.
    #[error("decoded content does not match the checksum of the original file")]
    ContentChecksum,
}

impl Error {
    /// The block number this error concerns, if any.
    pub fn block(&self) -> Option<u64> {
        match self {
            Error::Truncated { place }
            | Error::Checksum { place, .. }
            | Error::Corrupt { place, .. }
            | Error::Limit { place, .. }
            | Error::Unsupported { place, .. }
            | Error::Read { place } => match place {
                Place::Block { n, .. } => Some(*n),
                _ => None,
            },
            _ => None,
        }
    }

    pub(crate) fn corrupt(place: Place, what: &'static str) -> Self {
        Error::Corrupt { place, what }
    }
}

/// Result alias of this crate.
pub type Result<T, E = Error> = core::result::Result<T, E>;
