//! The lossless split of a `.bgcode` into its G-code text and a skeleton,
//! and the rebuild of the exact file from both (gcz's FORMAT.md, section 10,
//! specifies the skeleton's bytes).
//!
//! Every block is re-encoded at split time and compared with the original
//! bytes: a block that comes back exactly is kept as its parameters (and,
//! for metadata and thumbnails, its decoded data); one that does not (another
//! encoder's choices, deflate from another library) is kept as its bytes, so
//! the rebuild is exact in every case. A G-code block's text is in the text
//! either way, so the text is the whole print.

use crate::{block_type, parse, write_block, Error, MAX_BLOCK};

/// One block of the skeleton.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SkeletonBlock {
    /// A G-code block rebuilt from the next `text_len` bytes of the text:
    /// encoded with `encoding` (with `short_lines`, see
    /// [`crate::meatpack::pack_block`]), compressed with `compression`.
    Gcode {
        compression: u16,
        encoding: u16,
        text_len: u64,
        short_lines: Vec<u64>,
    },
    /// A G-code block whose text is the next `text_len` bytes of the text but
    /// whose bytes did not come back from it: kept as they were.
    GcodeBytes { text_len: u64, bytes: Vec<u8> },
    /// Another block, rebuilt from its parameters and decoded data.
    Data {
        kind: u16,
        compression: u16,
        params: Vec<u8>,
        data: Vec<u8>,
    },
    /// Another block kept as its bytes.
    Bytes(Vec<u8>),
}

/// What is needed besides the G-code text to rebuild a `.bgcode` exactly.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Skeleton {
    pub version: u32,
    pub checksum_type: u16,
    pub blocks: Vec<SkeletonBlock>,
}

/// How many blocks came back from their decoded content.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SplitReport {
    pub gcode_rebuilt: usize,
    pub gcode_kept: usize,
    pub other_rebuilt: usize,
    pub other_kept: usize,
}

/// Why a skeleton does not rebuild a file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SkeletonError {
    #[error("bgcode skeleton is malformed at byte {0}")]
    Malformed(usize),
    #[error("bgcode skeleton wants {want} bytes of G-code text, the text has {have}")]
    TextLength { want: u64, have: u64 },
}

/// Splits a well-formed `.bgcode` (every CRC right, every block decoding)
/// into skeleton and text. A damaged file is an error: it is for the caller
/// to keep it as bytes.
pub fn split(bytes: &[u8]) -> Result<(Skeleton, Vec<u8>), Error> {
    let file = parse(bytes)?;
    let ct = file.header.checksum_type;
    let mut text = Vec::new();
    let mut blocks = Vec::with_capacity(file.blocks.len());
    let mut again = Vec::new();
    for (i, b) in file.blocks.iter().enumerate() {
        again.clear();
        if b.kind == block_type::GCODE {
            let raw = b.decompressed(i)?;
            let enc = b.param0();
            let (t, short) = match enc {
                crate::encoding::NONE => (raw.clone(), Some(vec![])),
                crate::encoding::MEATPACK | crate::encoding::MEATPACK_COMMENTS => {
                    let t = crate::meatpack::unpack_block(&raw);
                    let s = crate::meatpack::short_lines(
                        &t,
                        enc == crate::encoding::MEATPACK_COMMENTS,
                        &raw,
                    );
                    (t, s)
                }
                e => {
                    return Err(Error::Data {
                        block: i,
                        offset: b.offset,
                        why: format!("unknown G-code encoding {e}"),
                    })
                }
            };
            if let Some(s) = &short {
                write_block(&mut again, b.kind, b.compression, b.params, &raw, ct);
                debug_assert_eq!(crate::encode_gcode(enc, &t, s), raw);
            }
            let text_len = t.len() as u64;
            text.extend_from_slice(&t);
            blocks.push(if short.is_some() && again == b.bytes {
                let short_lines = short.unwrap_or_default();
                SkeletonBlock::Gcode {
                    compression: b.compression,
                    encoding: enc,
                    text_len,
                    short_lines,
                }
            } else {
                SkeletonBlock::GcodeBytes {
                    text_len,
                    bytes: b.bytes.to_vec(),
                }
            });
        } else {
            let data = b.decompressed(i)?;
            write_block(&mut again, b.kind, b.compression, b.params, &data, ct);
            blocks.push(if again == b.bytes {
                SkeletonBlock::Data {
                    kind: b.kind,
                    compression: b.compression,
                    params: b.params.to_vec(),
                    data,
                }
            } else {
                SkeletonBlock::Bytes(b.bytes.to_vec())
            });
        }
    }
    Ok((
        Skeleton {
            version: file.header.version,
            checksum_type: ct,
            blocks,
        },
        text,
    ))
}

/// Rebuilds the `.bgcode` from its skeleton and G-code text.
pub fn rebuild(s: &Skeleton, text: &[u8]) -> Result<Vec<u8>, SkeletonError> {
    let mut out = Vec::with_capacity(text.len() / 3 + 1024);
    out.extend_from_slice(&crate::MAGIC);
    out.extend_from_slice(&s.version.to_le_bytes());
    out.extend_from_slice(&s.checksum_type.to_le_bytes());
    let mut pos = 0usize;
    let mut take = |n: u64| -> Result<&[u8], SkeletonError> {
        let have = (text.len() - pos) as u64;
        if n > have {
            return Err(SkeletonError::TextLength { want: n, have });
        }
        let t = &text[pos..pos + n as usize];
        pos += n as usize;
        Ok(t)
    };
    for b in &s.blocks {
        match b {
            SkeletonBlock::Gcode {
                compression,
                encoding,
                text_len,
                short_lines,
            } => {
                let t = take(*text_len)?;
                let raw = crate::encode_gcode(*encoding, t, short_lines);
                write_block(
                    &mut out,
                    block_type::GCODE,
                    *compression,
                    &encoding.to_le_bytes(),
                    &raw,
                    s.checksum_type,
                );
            }
            SkeletonBlock::GcodeBytes { text_len, bytes } => {
                take(*text_len)?;
                out.extend_from_slice(bytes);
            }
            SkeletonBlock::Data {
                kind,
                compression,
                params,
                data,
            } => {
                write_block(&mut out, *kind, *compression, params, data, s.checksum_type);
            }
            SkeletonBlock::Bytes(bytes) => out.extend_from_slice(bytes),
        }
    }
    let rest = (text.len() - pos) as u64;
    if rest != 0 {
        return Err(SkeletonError::TextLength {
            want: text.len() as u64 - rest,
            have: text.len() as u64,
        });
    }
    Ok(out)
}

fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

struct Rd<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Rd<'a> {
    fn bytes(&mut self, n: usize) -> Result<&'a [u8], SkeletonError> {
        if self.b.len() - self.pos < n {
            return Err(SkeletonError::Malformed(self.pos));
        }
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, SkeletonError> {
        Ok(self.bytes(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, SkeletonError> {
        let b = self.bytes(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn varint(&mut self) -> Result<u64, SkeletonError> {
        let start = self.pos;
        let mut v = 0u64;
        for i in 0..10 {
            let b = self.u8()?;
            if i == 9 && b > 1 {
                break;
            }
            v |= u64::from(b & 0x7F) << (7 * i);
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(SkeletonError::Malformed(start))
    }
    /// A varint length followed by that many bytes (present in the input,
    /// at most [`MAX_BLOCK`] plus a block's framing).
    fn chunk(&mut self) -> Result<Vec<u8>, SkeletonError> {
        let at = self.pos;
        let n = self.varint()?;
        if n > (MAX_BLOCK + 64) as u64 {
            return Err(SkeletonError::Malformed(at));
        }
        Ok(self.bytes(n as usize)?.to_vec())
    }
}

const TAG_GCODE: u8 = 0;
const TAG_GCODE_BYTES: u8 = 1;
const TAG_DATA: u8 = 2;
const TAG_BYTES: u8 = 3;

impl Skeleton {
    /// The skeleton's bytes (FORMAT.md section 10.2).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&self.version.to_le_bytes());
        out.extend_from_slice(&self.checksum_type.to_le_bytes());
        put_varint(&mut out, self.blocks.len() as u64);
        for b in &self.blocks {
            match b {
                SkeletonBlock::Gcode {
                    compression,
                    encoding,
                    text_len,
                    short_lines,
                } => {
                    out.push(TAG_GCODE);
                    out.extend_from_slice(&compression.to_le_bytes());
                    out.extend_from_slice(&encoding.to_le_bytes());
                    put_varint(&mut out, *text_len);
                    put_varint(&mut out, short_lines.len() as u64);
                    let mut prev = 0;
                    for &l in short_lines {
                        put_varint(&mut out, l - prev);
                        prev = l;
                    }
                }
                SkeletonBlock::GcodeBytes { text_len, bytes } => {
                    out.push(TAG_GCODE_BYTES);
                    put_varint(&mut out, *text_len);
                    put_varint(&mut out, bytes.len() as u64);
                    out.extend_from_slice(bytes);
                }
                SkeletonBlock::Data {
                    kind,
                    compression,
                    params,
                    data,
                } => {
                    out.push(TAG_DATA);
                    out.extend_from_slice(&kind.to_le_bytes());
                    out.extend_from_slice(&compression.to_le_bytes());
                    out.push(params.len() as u8);
                    out.extend_from_slice(params);
                    put_varint(&mut out, data.len() as u64);
                    out.extend_from_slice(data);
                }
                SkeletonBlock::Bytes(bytes) => {
                    out.push(TAG_BYTES);
                    put_varint(&mut out, bytes.len() as u64);
                    out.extend_from_slice(bytes);
                }
            }
        }
        out
    }

    /// Reads a skeleton; every length is checked against the bytes present.
    pub fn from_bytes(b: &[u8]) -> Result<Skeleton, SkeletonError> {
        let mut r = Rd { b, pos: 0 };
        let v = r.bytes(4)?;
        let version = u32::from_le_bytes([v[0], v[1], v[2], v[3]]);
        let checksum_type = r.u16()?;
        if checksum_type > 1 {
            return Err(SkeletonError::Malformed(4));
        }
        let n = r.varint()?;
        // every block takes at least 2 bytes
        if n > (b.len() / 2) as u64 {
            return Err(SkeletonError::Malformed(6));
        }
        let mut blocks = Vec::with_capacity(n as usize);
        for _ in 0..n {
            let at = r.pos;
            blocks.push(match r.u8()? {
                TAG_GCODE => {
                    let compression = r.u16()?;
                    let encoding = r.u16()?;
                    if compression > 3 || encoding > 2 {
                        return Err(SkeletonError::Malformed(at));
                    }
                    let text_len = r.varint()?;
                    let n = r.varint()?;
                    // each entry takes at least one byte
                    if n > (b.len() - r.pos) as u64 {
                        return Err(SkeletonError::Malformed(at));
                    }
                    let mut short_lines = Vec::with_capacity(n as usize);
                    let mut prev = 0u64;
                    for k in 0..n {
                        let d = r.varint()?;
                        if k > 0 && d == 0 {
                            return Err(SkeletonError::Malformed(at));
                        }
                        prev = prev.checked_add(d).ok_or(SkeletonError::Malformed(at))?;
                        short_lines.push(prev);
                    }
                    SkeletonBlock::Gcode {
                        compression,
                        encoding,
                        text_len,
                        short_lines,
                    }
                }
                TAG_GCODE_BYTES => {
                    let text_len = r.varint()?;
                    SkeletonBlock::GcodeBytes {
                        text_len,
                        bytes: r.chunk()?,
                    }
                }
                TAG_DATA => {
                    let kind = r.u16()?;
                    let compression = r.u16()?;
                    let plen = r.u8()?;
                    let want = if kind == block_type::THUMBNAIL { 6 } else { 2 };
                    if kind > block_type::THUMBNAIL
                        || kind == block_type::GCODE
                        || compression > 3
                        || plen != want
                    {
                        return Err(SkeletonError::Malformed(at));
                    }
                    let params = r.bytes(usize::from(plen))?.to_vec();
                    SkeletonBlock::Data {
                        kind,
                        compression,
                        params,
                        data: r.chunk()?,
                    }
                }
                TAG_BYTES => SkeletonBlock::Bytes(r.chunk()?),
                _ => return Err(SkeletonError::Malformed(at)),
            });
        }
        if r.pos != b.len() {
            return Err(SkeletonError::Malformed(r.pos));
        }
        Ok(Skeleton {
            version,
            checksum_type,
            blocks,
        })
    }

    /// How many blocks rebuild from content and how many are kept as bytes.
    pub fn report(&self) -> SplitReport {
        let mut r = SplitReport::default();
        for b in &self.blocks {
            match b {
                SkeletonBlock::Gcode { .. } => r.gcode_rebuilt += 1,
                SkeletonBlock::GcodeBytes { .. } => r.gcode_kept += 1,
                SkeletonBlock::Data { .. } => r.other_rebuilt += 1,
                SkeletonBlock::Bytes(_) => r.other_kept += 1,
            }
        }
        r
    }

    /// The blocks as (type, compression, params, decoded data or None for a
    /// G-code block), decoding kept bytes where they parse. For `gcz info`
    /// and the conversion to plain G-code.
    pub fn view(&self) -> Vec<BlockView> {
        let hdr = crate::FileHeader {
            version: self.version,
            checksum_type: self.checksum_type,
        };
        self.blocks
            .iter()
            .map(|b| match b {
                SkeletonBlock::Gcode {
                    compression,
                    encoding,
                    text_len,
                    ..
                } => BlockView {
                    kind: block_type::GCODE,
                    compression: *compression,
                    params: encoding.to_le_bytes().to_vec(),
                    data: None,
                    text_len: *text_len,
                    kept: false,
                    stored_len: None,
                },
                SkeletonBlock::GcodeBytes { text_len, bytes } => {
                    let blk = crate::parse_block(bytes, 0, 0, &hdr).ok();
                    BlockView {
                        kind: block_type::GCODE,
                        compression: blk.as_ref().map_or(0, |b| b.compression),
                        params: blk.as_ref().map_or(vec![0, 0], |b| b.params.to_vec()),
                        data: None,
                        text_len: *text_len,
                        kept: true,
                        stored_len: Some(bytes.len()),
                    }
                }
                SkeletonBlock::Data {
                    kind,
                    compression,
                    params,
                    data,
                } => BlockView {
                    kind: *kind,
                    compression: *compression,
                    params: params.clone(),
                    data: Some(data.clone()),
                    text_len: 0,
                    kept: false,
                    stored_len: None,
                },
                SkeletonBlock::Bytes(bytes) => {
                    let blk = crate::parse_block(bytes, 0, 0, &hdr).ok();
                    BlockView {
                        kind: blk.as_ref().map_or(u16::MAX, |b| b.kind),
                        compression: blk.as_ref().map_or(0, |b| b.compression),
                        params: blk.as_ref().map_or(vec![], |b| b.params.to_vec()),
                        data: blk.and_then(|b| b.decompressed(0).ok()),
                        text_len: 0,
                        kept: true,
                        stored_len: Some(bytes.len()),
                    }
                }
            })
            .collect()
    }
}

/// A block of a skeleton as `gcz info` shows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BlockView {
    pub kind: u16,
    pub compression: u16,
    pub params: Vec<u8>,
    /// Decoded data of a non-G-code block.
    pub data: Option<Vec<u8>>,
    /// Bytes of G-code text of a G-code block.
    pub text_len: u64,
    /// Kept as its original bytes.
    pub kept: bool,
    pub stored_len: Option<usize>,
}
