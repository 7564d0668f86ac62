//! Errors of the codec. Every variant that concerns a place in a `.gcz` file
//! names it (block number, byte offset or stream), so a user can tell which
//! part of a damaged file is bad.

use thiserror::Error;

pub use gcz_core::Place;

/// A failure to encode or decode.
#[derive(Debug, Error)]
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
    /// A structure is inconsistent (bad field value, wrong magic, sizes that do not add up).
    #[error("{place} is damaged: {what}")]
    Corrupt { place: Place, what: String },
    /// A header asks for more memory or items than the decoder's [`crate::Limits`] allow.
    #[error("{place} exceeds a decoder limit: {what} = {value}, limit {limit}")]
    Limit {
        place: Place,
        what: &'static str,
        value: u64,
        limit: u64,
    },
    /// The decoded content does not match the checksum of the original stored in the footer.
    #[error("decoded content does not match the checksum of the original file")]
    ContentChecksum,
    /// An I/O error while reading or writing.
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
}

impl Error {
    /// The block number this error concerns, if any.
    pub fn block(&self) -> Option<u64> {
        match self {
            Error::Truncated { place }
            | Error::Checksum { place, .. }
            | Error::Corrupt { place, .. }
            | Error::Limit { place, .. } => match place {
                Place::Block { n, .. } => Some(*n),
                _ => None,
            },
            _ => None,
        }
    }

    /// True if the error is about bad input data (as opposed to an I/O failure).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Error::Io(e) if e.kind() != std::io::ErrorKind::UnexpectedEof)
    }

    pub(crate) fn corrupt(place: Place, what: impl Into<String>) -> Self {
        Error::Corrupt {
            place,
            what: what.into(),
        }
    }
}

impl From<gcz_core::Error> for Error {
    fn from(e: gcz_core::Error) -> Self {
        use gcz_core::Error as C;
        match e {
            C::NotGcz => Error::NotGcz,
            C::UnsupportedVersion { found, supported } => {
                Error::UnsupportedVersion { found, supported }
            }
            C::Truncated { place } => Error::Truncated { place },
            C::Checksum { place, what } => Error::Checksum { place, what },
            C::Corrupt { place, what } => Error::Corrupt {
                place,
                what: what.to_string(),
            },
            C::Limit {
                place,
                what,
                value,
                limit,
            } => Error::Limit {
                place,
                what,
                value,
                limit,
            },
            e @ C::Unsupported { place, .. } => Error::Corrupt {
                place,
                what: e.to_string(),
            },
            C::ContentChecksum => Error::ContentChecksum,
            C::Read { place } => Error::Io(std::io::Error::other(format!(
                "cannot read {place} from storage"
            ))),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    /// The two error types print the same messages (gcz-core's are what a
    /// board shows, this crate's what `gcz` prints): every core error but
    /// the two without a counterpart keeps its text through the conversion.
    #[test]
    fn core_errors_keep_their_text() {
        use gcz_core::Error as C;
        let place = Place::Block { n: 7, offset: 4242 };
        for e in [
            C::NotGcz,
            C::UnsupportedVersion {
                found: 9,
                supported: 2,
            },
            C::Truncated { place },
            C::Checksum {
                place,
                what: "block CRC32",
            },
            C::Corrupt {
                place,
                what: "block magic missing",
            },
            C::Limit {
                place,
                what: "block stored size",
                value: 10,
                limit: 5,
            },
            C::ContentChecksum,
        ] {
            let text = e.to_string();
            let ours = Error::from(e);
            assert_eq!(ours.to_string(), text);
            assert!(ours.is_bad_input());
        }
        assert_eq!(Error::from(C::Truncated { place }).block(), Some(7));
        // A model this build cannot decode is damage to it; a failed read is I/O.
        let e = Error::from(C::Unsupported {
            place,
            model: 9,
            coding: 0,
        });
        assert!(e.to_string().contains("block 7 (at byte 4242)"), "{e}");
        assert!(matches!(Error::from(C::Read { place }), Error::Io(_)));
    }
}
