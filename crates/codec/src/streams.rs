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
    /// A raw LZMA2 stream (no `.xz` container) whose dictionary is
    /// [`lzma_dict_size`] of the stream's length.
    Lzma2 = 4,
}

impl Coding {
    pub fn from_u8(v: u8) -> Option<Coding> {
        match v {
            0 => Some(Coding::Stored),
            1 => Some(Coding::Zstd),
            2 => Some(Coding::Adaptive),
            3 => Some(Coding::Rans),
            4 => Some(Coding::Lzma2),
            _ => None,
        }
    }

    pub fn name(v: u8) -> &'static str {
        match v {
            0 => "stored",
            1 => "zstd",
            2 => "adaptive",
            3 => "rans",
            4 => "lzma2",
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
    /// Also try LZMA2 on byte streams at this xz preset (kept only where it
    /// is smaller than zstd by more than [`LZMA_MIN_GAIN`]); `None`: not.
    pub lzma: Option<u32>,
    /// Also try the adaptive integer coder on integer streams (else only
    /// stored, static rANS and zstd, which decode faster).
    pub adaptive: bool,
}

/// LZMA2 decodes several times slower than zstd: a byte stream is stored
/// as LZMA2 only when that saves more than 1/64 (1.6 %) of zstd's size.
pub const LZMA_MIN_GAIN: usize = 64;

/// The LZMA2 dictionary size of a stream of `raw_len` bytes: the length
/// itself, at least 4 KiB (liblzma's minimum). No match reaches further back
/// than the stream's start, so a decoder that uses this size holds the
/// whole stream and no more.
pub fn lzma_dict_size(raw_len: u64) -> u32 {
    raw_len.clamp(4096, u32::MAX as u64) as u32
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
        Kind::Bytes => {
            let z = zstd_compress(raw, opt.zstd_level);
            // (Not where zstd finds almost nothing: random or already
            // compressed bytes, on which LZMA2 spends 0.4 s per MB to gain
            // as little.)
            let compressible = z.len() < raw.len() - raw.len() / 16;
            if let Some(preset) = opt.lzma.filter(|_| compressible) {
                if lzma_may_pay(raw, preset, opt.zstd_level) {
                    if let Some(l) = lzma2_compress(raw, preset) {
                        if lzma_pays(l.len(), z.len()) {
                            consider(Coding::Lzma2, l);
                        }
                    }
                }
            }
            consider(Coding::Zstd, z);
        }
        Kind::Coded => {}
        Kind::Ints => {
            if let Some(vals) = parse_ints(raw) {
                let mut head = Vec::new();
                put_varint(&mut head, vals.len() as u64);
                if opt.adaptive {
                    let mut a = head.clone();
                    a.extend_from_slice(&gcz_entropy::encode_ints_adaptive(&vals));
                    consider(Coding::Adaptive, a);
                }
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

/// Streams longer than this try LZMA2 only if it pays on their middle
/// [`LZMA_SAMPLE`] bytes first ([`lzma_may_pay`]).
pub const LZMA_SAMPLE_ABOVE: usize = 256 << 10;
/// Bytes of a long stream that LZMA2 and zstd are tried on first.
pub const LZMA_SAMPLE: usize = 64 << 10;

/// For a stream over [`LZMA_SAMPLE_ABOVE`] bytes: whether LZMA2 beats zstd
/// (at `zstd_level`) by more than [`LZMA_MIN_GAIN`] on the stream's
/// middle [`LZMA_SAMPLE`] bytes, so that the full LZMA2 run (0.1-0.5 s per
/// MB) is spent only where it may pay: on 20 MB of base64 text, where zstd
/// wins, it cost 16 times the encode's time. Shorter streams: always.
#[cfg(feature = "encode")]
fn lzma_may_pay(raw: &[u8], preset: u32, zstd_level: i32) -> bool {
    if raw.len() <= LZMA_SAMPLE_ABOVE {
        return true;
    }
    let a = raw.len() / 2 - LZMA_SAMPLE / 2;
    let sample = &raw[a..a + LZMA_SAMPLE];
    let z = zstd_compress(sample, zstd_level).len();
    lzma2_compress(sample, preset).is_some_and(|l| lzma_pays(l.len(), z))
}

/// LZMA2 of `lzma` bytes is kept over zstd's `zstd` bytes: smaller by more
/// than [`LZMA_MIN_GAIN`].
#[cfg(feature = "encode")]
fn lzma_pays(lzma: usize, zstd: usize) -> bool {
    lzma + zstd / LZMA_MIN_GAIN < zstd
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

/// xz's preset for a verbatim block's stream (tried where the model coded
/// the block poorly or the block is small): preset 9 with the extreme flag
/// (on temp_plate_1, 148 KB of BambuStudio G-code, 17,765 bytes against
/// 17,964 at preset 6 or 9).
pub const LZMA_PRESET_VERBATIM: u32 = 9 | liblzma::stream::PRESET_EXTREME;

/// LZMA2 as FORMAT.md section 4 specifies it: xz's `preset`, then literal
/// context bits 3, literal position bits 0, position bits 0 (text has no
/// alignment), the dictionary of [`lzma_dict_size`].
#[cfg(feature = "encode")]
fn lzma2_compress(raw: &[u8], preset: u32) -> Option<Vec<u8>> {
    use liblzma::stream::{Action, Filters, LzmaOptions, Status, Stream};
    let mut o = LzmaOptions::new_preset(preset).ok()?;
    o.dict_size(lzma_dict_size(raw.len() as u64))
        .literal_context_bits(3)
        .literal_position_bits(0)
        .position_bits(0);
    let mut f = Filters::new();
    f.lzma2(&o);
    let mut s = Stream::new_raw_encoder(&f).ok()?;
    let mut out = Vec::with_capacity(raw.len() / 2 + 64);
    loop {
        let before = s.total_in() as usize;
        match s
            .process_vec(&raw[before..], &mut out, Action::Finish)
            .ok()?
        {
            Status::StreamEnd => return Some(out),
            _ => out.reserve(out.capacity().max(4096)),
        }
    }
}

/// Decodes a raw LZMA2 stream that must give exactly `n` bytes and end
/// exactly at the end of `coded`.
fn lzma2_decompress(coded: &[u8], n: usize) -> std::result::Result<Vec<u8>, String> {
    use liblzma::stream::{Action, Filters, LzmaOptions, Status, Stream};
    let mut o = LzmaOptions::new();
    o.dict_size(lzma_dict_size(n as u64));
    let mut f = Filters::new();
    f.lzma2(&o);
    let mut s = Stream::new_raw_decoder(&f).map_err(|e| e.to_string())?;
    // One byte more than the table says, so a longer stream is seen.
    let mut out = Vec::with_capacity(n + 1);
    loop {
        let at = s.total_in() as usize;
        let before = (at, out.len());
        match s
            .process_vec(&coded[at..], &mut out, Action::Finish)
            .map_err(|e| e.to_string())?
        {
            Status::StreamEnd => break,
            _ if out.len() > n => return Err("decodes to more bytes than its table entry".into()),
            _ if (s.total_in() as usize, out.len()) == before => {
                return Err("ends before its end marker".into())
            }
            _ => {}
        }
    }
    if s.total_in() as usize != coded.len() {
        return Err("bytes after its end marker".into());
    }
    if out.len() != n {
        return Err("decoded length differs from its table entry".into());
    }
    Ok(out)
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
        Some(Coding::Lzma2) => lzma2_decompress(coded, n).map_err(|e| bad(&format!("lzma2: {e}"))),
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
            lzma: None,
            adaptive: true,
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
    fn lzma2_roundtrip_and_damage() {
        let p = Place::Block { n: 0, offset: 0 };
        let mut raw = Vec::new();
        for i in 0..4000u32 {
            raw.extend_from_slice(format!("; note {} of {}\n", i % 37, i % 11).as_bytes());
        }
        let l = lzma2_compress(&raw, 6).unwrap();
        let n = raw.len() as u64;
        let dec = |b: &[u8], n: u64| decode_stream(4, b, n, p, 2, &Limits::DEFAULT);
        assert_eq!(dec(&l, n).unwrap(), raw);
        // shorter or longer than the table says, cut, trailing bytes: errors
        // that name the stream
        let e = dec(&l, n - 1).unwrap_err().to_string();
        assert!(e.contains("stream 2: lzma2"), "{e}");
        assert!(dec(&l, n + 1).is_err());
        assert!(dec(&l[..l.len() - 1], n).is_err());
        assert!(dec(&l[..l.len() / 2], n).is_err());
        let mut t = l.clone();
        t.push(0);
        assert!(dec(&t, n).is_err());
        assert!(dec(&[], 0).is_err());
        // the empty stream as the encoder writes it
        assert_eq!(dec(&lzma2_compress(b"", 9).unwrap(), 0).unwrap(), b"");
        // the encoder keeps LZMA2 only where it beats zstd by 1/64
        let opt = StreamOptions {
            zstd_level: 12,
            zstd_level_ints: 0,
            lzma: Some(6),
            adaptive: true,
        };
        let (c, b) = encode_stream(&raw, Kind::Bytes, &opt);
        let z = zstd_compress(&raw, 12);
        if c == Coding::Lzma2 {
            assert!(lzma_pays(b.len(), z.len()));
        } else {
            assert_eq!((c, b.len()), (Coding::Zstd, z.len()));
            assert!(!lzma_pays(l.len(), z.len()));
        }
        assert_eq!(
            decode_stream(c as u8, &b, n, p, 2, &Limits::DEFAULT).unwrap(),
            raw
        );
    }

    #[test]
    fn long_streams_try_lzma2_on_a_sample_first() {
        let p = Place::Block { n: 0, offset: 0 };
        let opt = StreamOptions {
            zstd_level: 3,
            zstd_level_ints: 0,
            lzma: Some(9),
            adaptive: true,
        };
        // pseudo-random base64 lines (zstd's entropy coder is as good as
        // LZMA2 there) and repetitive notes (LZMA2 wins)
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let abc = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut b64 = Vec::new();
        while b64.len() < 300 << 10 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            b64.push(abc[(x % 64) as usize]);
            if b64.len() % 77 == 76 {
                b64.push(b'\n');
            }
        }
        let mut notes = Vec::new();
        for i in 0..30000u32 {
            notes.extend_from_slice(format!("; note {} of {}\n", i % 37, i % 11).as_bytes());
        }
        assert!(notes.len() > LZMA_SAMPLE_ABOVE);
        for raw in [&b64, &notes] {
            let pays = lzma_may_pay(raw, 9, opt.zstd_level);
            let (c, b) = encode_stream(raw, Kind::Bytes, &opt);
            if !pays {
                assert_ne!(c, Coding::Lzma2);
            }
            let n = raw.len() as u64;
            assert_eq!(
                &decode_stream(c as u8, &b, n, p, 0, &Limits::DEFAULT).unwrap(),
                raw
            );
        }
        assert!(!lzma_may_pay(&b64, 9, 3), "base64: zstd is as good");
        assert!(lzma_may_pay(&notes, 9, 3), "repetitive text: LZMA2 wins");
        assert!(lzma_may_pay(&notes[..LZMA_SAMPLE_ABOVE], 9, 3));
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
            lzma: None,
            adaptive: true,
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
