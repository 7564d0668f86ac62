//! Errors of the codec. Damage, truncation, limits and foreign files are
//! found by the decode engine in `gcz-core` and carried as its error
//! ([`Error::Format`], the same messages a board prints); the host's models
//! and stream codings add [`Error::Corrupt`] with details only a host
//! formats, and I/O failures are [`Error::Io`]. Every variant that concerns
//! a place in a `.gcz` file names it (block number and byte offset, index,
//! header or footer).

use thiserror::Error;

pub use gcz_core::Place;

/// A failure to encode or decode.
#[derive(Debug, Error)]
pub enum Error {
    /// What the decode engine found: not a `.gcz`, an unknown version, a
    /// truncated or damaged file, a limit exceeded, the content checksum.
    #[error(transparent)]
    Format(#[from] gcz_core::Error),
    /// A stream or model of a block is inconsistent (a host model's
    /// finding, with its details).
    #[error("{place} is damaged: {what}")]
    Corrupt { place: Place, what: String },
    /// An I/O error while reading or writing.
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
}

impl Error {
    /// The block number this error concerns, if any.
    pub fn block(&self) -> Option<u64> {
        match self {
            Error::Format(e) => e.block(),
            Error::Corrupt {
                place: Place::Block { n, .. },
                ..
            } => Some(*n),
            _ => None,
        }
    }

    /// True if the error is about bad input data (as opposed to an I/O
    /// failure of the reader or writer).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Io(e) => e.kind() == std::io::ErrorKind::UnexpectedEof,
            Error::Format(gcz_core::Error::Read { .. }) => false,
            _ => true,
        }
    }

    pub(crate) fn corrupt(place: Place, what: impl Into<String>) -> Self {
        Error::Corrupt {
            place,
            what: what.into(),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    /// The engine's errors keep their text and their block through the
    /// conversion (gcz-core's messages are what a board shows, this
    /// crate's what `gcz` prints).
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
        assert_eq!(Error::corrupt(place, "x").block(), Some(7));
        // A failed storage read is not bad input.
        assert!(!Error::from(C::Read { place }).is_bad_input());
    }
}
