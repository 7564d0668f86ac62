//! Stream coding: how one stream's bytes are stored inside a block. The
//! encoder tries the codings allowed for the stream's kind and keeps the
//! smallest (ties go to the lower coding id, so encoding is deterministic).

use crate::bytes::{put_svarint, put_varint, Cursor};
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
    /// Varint stream: count, then gcz-entropy's adaptive range coder
    /// (`encode_ints_adaptive`) over the zigzag-decoded values.
    Adaptive = 2,
    /// Varint stream: count, then gcz-entropy's static rANS (`encode_ints_static`).
    Rans = 3,
}

impl Coding {
    pub fn from_u8(v: u8) -> Option<Coding> {
        match v {
            0 => Some(Coding::Stored),
            1 => Some(Coding::Zstd),
            2 => Some(Coding::Adaptive),
            3 => Some(Coding::Rans),
            _ => None,
        }
    }

    pub fn name(v: u8) -> &'static str {
        match v {
            0 => "stored",
            1 => "zstd",
            2 => "adaptive",
            3 => "rans",
            _ => "unknown",
        }
    }
}

/// Encoder settings that matter to stream coding.
#[derive(Debug, Clone, Copy)]
pub struct StreamOptions {
    /// zstd level (1..=22).
    pub zstd_level: i32,
    /// zstd level tried on integer streams (0 = do not try zstd on them).
    pub zstd_level_ints: i32,
}

/// Codes one stream; returns the coding chosen and the stored bytes.
#[cfg(feature = "encode")]
pub fn encode_stream(raw: &[u8], kind: Kind, opt: &StreamOptions) -> (Coding, Vec<u8>) {
    if raw.len() < 8 {
        return (Coding::Stored, raw.to_vec());
    }
    let mut best = (Coding::Stored, raw.to_vec());
    let mut consider = |c: Coding, b: Vec<u8>| {
        if b.len() < best.1.len() {
            best = (c, b);
        }
    };
    match kind {
        Kind::Bytes => consider(Coding::Zstd, zstd_compress(raw, opt.zstd_level)),
        Kind::Coded => {}
        Kind::Ints => {
            if let Some(vals) = parse_ints(raw) {
                let mut head = Vec::new();
                put_varint(&mut head, vals.len() as u64);
                let mut a = head.clone();
                a.extend_from_slice(&gcz_entropy::encode_ints_adaptive(&vals));
                consider(Coding::Adaptive, a);
                let mut r = head;
                r.extend_from_slice(&gcz_entropy::encode_ints_static(&vals));
                consider(Coding::Rans, r);
            }
            if opt.zstd_level_ints > 0 {
                consider(Coding::Zstd, zstd_compress(raw, opt.zstd_level_ints));
            }
        }
    }
    best
}

/// The values of a zigzag varint stream.
#[cfg(feature = "encode")]
fn parse_ints(raw: &[u8]) -> Option<Vec<i64>> {
    let mut c = Cursor::new(raw, Place::Header);
    let mut v = Vec::with_capacity(raw.len());
    while !c.is_empty() {
        v.push(c.svarint().ok()?);
    }
    Some(v)
}

fn ints_to_varints(vals: &[i64], out: &mut Vec<u8>) {
    for &v in vals {
        put_svarint(out, v);
    }
}

#[cfg(feature = "encode")]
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

/// Decodes one stream of `raw_len` bytes (already checked against the
/// limits); the tests' entry to [`decode_stream_capped`].
#[cfg(test)]
pub fn decode_stream(
    coding: u8,
    coded: &[u8],
    raw_len: u64,
    place: Place,
    stream: u8,
    limits: &Limits,
) -> Result<Vec<u8>> {
    decode_stream_capped(coding, coded, raw_len, u64::MAX, place, stream, limits)
}

/// [`decode_stream`] for a stream that may hold at most `max_values`
/// integers (the block's decoded size + 1 for columnar streams: every value
/// produces at least one byte), which bounds the entropy decoders' buffers.
pub fn decode_stream_capped(
    coding: u8,
    coded: &[u8],
    raw_len: u64,
    max_values: u64,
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
        Some(c @ (Coding::Adaptive | Coding::Rans)) => {
            let mut cur = Cursor::new(coded, place);
            // Every value takes at least one varint byte: the count is bounded by raw_len.
            let count = cur
                .len(raw_len.min(max_values), "value count")
                .map_err(|_| bad("value count larger than the stream"))?;
            let body = &coded[cur.pos..];
            let mut vals = Vec::new();
            let r = if c == Coding::Adaptive {
                gcz_entropy::decode_ints_adaptive(body, count, &mut vals)
            } else {
                gcz_entropy::decode_ints_static(body, count, &mut vals)
            };
            r.map_err(|e| bad(&e.to_string()))?;
            let mut out = Vec::with_capacity(n);
            ints_to_varints(&vals, &mut out);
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
        let opt = StreamOptions {
            zstd_level: 3,
            zstd_level_ints: 3,
        };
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

    #[test]
    fn int_codings_roundtrip() {
        let p = Place::Block { n: 0, offset: 0 };
        let mut raw = Vec::new();
        for i in 0..3000i64 {
            put_svarint(&mut raw, (i * 7919) % 301 - 150);
        }
        let opt = StreamOptions {
            zstd_level: 3,
            zstd_level_ints: 0,
        };
        let (c, b) = encode_stream(&raw, Kind::Ints, &opt);
        assert!(matches!(c, Coding::Adaptive | Coding::Rans), "{c:?}");
        let back = decode_stream(c as u8, &b, raw.len() as u64, p, 0, &Limits::DEFAULT).unwrap();
        assert_eq!(back, raw);
        for cc in [Coding::Adaptive, Coding::Rans] {
            // A wrong raw_len, or a cut stream, is an error.
            assert!(
                decode_stream(cc as u8, &b, raw.len() as u64 - 1, p, 0, &Limits::DEFAULT).is_err()
            );
            assert!(decode_stream(
                cc as u8,
                &b[..b.len() / 2],
                raw.len() as u64,
                p,
                0,
                &Limits::DEFAULT
            )
            .is_err());
        }
    }
}
