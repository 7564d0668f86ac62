//! Stream coding: how one stream's bytes are stored inside a block. The
//! encoder tries the codings allowed for the stream's kind and keeps the
//! smallest (ties go to the lower coding id, so encoding is deterministic).

use crate::model::Kind;
use crate::{Error, Limits, Place, Result};

/// How a stream is stored (the `coding` byte of a stream table entry).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Coding {
    /// The bytes as they are.
    Stored = 0,
    /// One zstd frame.
    Zstd = 1,
}

impl Coding {
    pub fn from_u8(v: u8) -> Option<Coding> {
        match v {
            0 => Some(Coding::Stored),
            1 => Some(Coding::Zstd),
            _ => None,
        }
    }

    pub fn name(v: u8) -> &'static str {
        match v {
            0 => "stored",
            1 => "zstd",
            _ => "unknown",
        }
    }
}

/// Encoder settings that matter to stream coding.
#[derive(Debug, Clone, Copy)]
pub struct StreamOptions {
    /// zstd level (1..=22).
    pub zstd_level: i32,
}

/// Codes one stream; returns the coding chosen and the stored bytes.
pub fn encode_stream(raw: &[u8], kind: Kind, opt: &StreamOptions) -> (Coding, Vec<u8>) {
    let _ = kind;
    if raw.len() < 16 {
        return (Coding::Stored, raw.to_vec());
    }
    let z = zstd_compress(raw, opt.zstd_level);
    if z.len() < raw.len() {
        (Coding::Zstd, z)
    } else {
        (Coding::Stored, raw.to_vec())
    }
}

fn zstd_compress(raw: &[u8], level: i32) -> Vec<u8> {
    use zstd::zstd_safe::CParameter;
    let mut c = match zstd::bulk::Compressor::new(level) {
        Ok(c) => c,
        Err(_) => return raw.to_vec(),
    };
    // Deterministic, self-describing frames: content size in the frame, no checksum
    // (the block has its own), no dictionary id.
    let _ = c.set_parameter(CParameter::ContentSizeFlag(true));
    let _ = c.set_parameter(CParameter::ChecksumFlag(false));
    let _ = c.set_parameter(CParameter::DictIdFlag(false));
    c.compress(raw).unwrap_or_else(|_| raw.to_vec())
}

/// Decodes one stream of `raw_len` bytes (already checked against the limits).
pub fn decode_stream(
    coding: u8,
    coded: &[u8],
    raw_len: u64,
    place: Place,
    stream: u8,
    limits: &Limits,
) -> Result<Vec<u8>> {
    Limits::check(
        raw_len,
        limits.max_stream_decoded,
        "stream decoded size",
        place,
    )?;
    let n = raw_len as usize;
    let bad = |what: &str| Error::corrupt(place, format!("stream {stream}: {what}"));
    match Coding::from_u8(coding) {
        Some(Coding::Stored) => {
            if coded.len() != n {
                return Err(bad("stored length differs from its table entry"));
            }
            Ok(coded.to_vec())
        }
        Some(Coding::Zstd) => {
            let mut out = Vec::with_capacity(n);
            let mut d = zstd::bulk::Decompressor::new().map_err(|e| bad(&format!("zstd: {e}")))?;
            d.decompress_to_buffer(coded, &mut out)
                .map_err(|e| bad(&format!("zstd: {e}")))?;
            if out.len() != n {
                return Err(bad("decoded length differs from its table entry"));
            }
            Ok(out)
        }
        None => Err(bad(&format!("unknown coding {coding}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip_and_bounds() {
        let opt = StreamOptions { zstd_level: 3 };
        let raw: Vec<u8> = b"G1 X10 Y20\n".repeat(100);
        let (c, b) = encode_stream(&raw, Kind::Bytes, &opt);
        assert_eq!(c, Coding::Zstd);
        assert!(b.len() < raw.len());
        let p = Place::Block { n: 0, offset: 0 };
        let back = decode_stream(c as u8, &b, raw.len() as u64, p, 0, &Limits::DEFAULT).unwrap();
        assert_eq!(back, raw);
        // A table entry that claims fewer bytes than the frame holds is an error, not an overflow.
        assert!(decode_stream(c as u8, &b, 10, p, 0, &Limits::DEFAULT).is_err());
        assert!(decode_stream(9, &b, 10, p, 0, &Limits::DEFAULT).is_err());
    }
}
