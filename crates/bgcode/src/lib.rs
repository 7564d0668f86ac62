//! gcz-bgcode: Prusa's binary G-code (`.bgcode`, libbgcode's
//! `doc/specifications.md`): reading, writing, the block codecs (MeatPack,
//! heatshrink, deflate, CRC32), the conversion to plain G-code, and the
//! lossless split of a `.bgcode` into its G-code text plus a *skeleton* from
//! which the exact file is rebuilt (what `gcz encode` stores; the skeleton's
//! bytes are specified in gcz's `FORMAT.md`, section 10).
//!
//! A `.bgcode` is a 10-byte file header (`GCDE`, version 1, checksum type)
//! and blocks: a header (type, compression, uncompressed size, compressed
//! size unless uncompressed), parameters (2 bytes: the encoding; 6 for a
//! thumbnail: format, width, height), the data and, with checksum type 1,
//! the CRC32 of all the block's bytes before it.
//!
//! ```
//! use gcz_bgcode::{parse, write_gcode, Config, split, rebuild};
//!
//! // A small file written with PrusaSlicer's default settings
//! // (heatshrink 12/4 over MeatPack with comments, CRC32) ...
//! let bgcode = write_gcode(b";TYPE:Perimeter\nG1 X10.5 Y20 E.031\nG1 X12 Y20 E.062\n",
//!                          &[("Producer", "gcz")], &Config::default());
//! assert_eq!(&bgcode[..4], b"GCDE");
//! let file = parse(&bgcode).unwrap();
//! assert_eq!(file.blocks.len(), 5);
//! // ... comes apart into its G-code text and a skeleton, and back.
//! let (skeleton, text) = split(&bgcode).unwrap();
//! assert_eq!(text, b";TYPE:Perimeter\nG1 X10.5 Y20 E.031\nG1 X12 Y20 E.062\n");
//! assert_eq!(rebuild(&skeleton, &text).unwrap(), bgcode);
//! ```

pub mod ascii;
pub mod heatshrink;
pub mod meatpack;
pub mod skeleton;
pub mod write;

pub use skeleton::{rebuild, split, Skeleton, SkeletonBlock, SplitReport};
pub use write::{write_gcode, Config};

/// First 4 bytes of every `.bgcode` file.
pub const MAGIC: [u8; 4] = *b"GCDE";
/// Size of the file header.
pub const FILE_HEADER_LEN: usize = 10;
/// The largest decoded block this crate accepts (libbgcode writes G-code
/// blocks of 64 KiB; metadata and thumbnails are smaller).
pub const MAX_BLOCK: usize = 64 << 20;

/// Block types.
pub mod block_type {
    pub const FILE_METADATA: u16 = 0;
    pub const GCODE: u16 = 1;
    pub const SLICER_METADATA: u16 = 2;
    pub const PRINTER_METADATA: u16 = 3;
    pub const PRINT_METADATA: u16 = 4;
    pub const THUMBNAIL: u16 = 5;

    /// The block type's name as the specification gives it.
    pub fn name(t: u16) -> &'static str {
        match t {
            FILE_METADATA => "file metadata",
            GCODE => "G-code",
            SLICER_METADATA => "slicer metadata",
            PRINTER_METADATA => "printer metadata",
            PRINT_METADATA => "print metadata",
            THUMBNAIL => "thumbnail",
            _ => "unknown",
        }
    }
}

/// Compression types.
pub mod compression {
    pub const NONE: u16 = 0;
    pub const DEFLATE: u16 = 1;
    pub const HEATSHRINK_11_4: u16 = 2;
    pub const HEATSHRINK_12_4: u16 = 3;

    pub fn name(c: u16) -> &'static str {
        match c {
            NONE => "none",
            DEFLATE => "deflate",
            HEATSHRINK_11_4 => "heatshrink 11/4",
            HEATSHRINK_12_4 => "heatshrink 12/4",
            _ => "unknown",
        }
    }
}

/// G-code block encodings.
pub mod encoding {
    pub const NONE: u16 = 0;
    pub const MEATPACK: u16 = 1;
    pub const MEATPACK_COMMENTS: u16 = 2;

    pub fn name(e: u16) -> &'static str {
        match e {
            NONE => "none",
            MEATPACK => "MeatPack",
            MEATPACK_COMMENTS => "MeatPack with comments",
            _ => "unknown",
        }
    }
}

/// Why bytes are not a well-formed `.bgcode`; names the block and its offset.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    #[error("not a .bgcode file (no GCDE magic)")]
    NotBgcode,
    #[error("the .bgcode file header is truncated")]
    TruncatedHeader,
    #[error("unsupported .bgcode checksum type {0}")]
    ChecksumType(u16),
    #[error("block {block} (at byte {offset}) is truncated")]
    Truncated { block: usize, offset: usize },
    #[error("block {block} (at byte {offset}) has unknown type {kind}")]
    BlockType {
        block: usize,
        offset: usize,
        kind: u16,
    },
    #[error("block {block} (at byte {offset}) has unknown compression {compression}")]
    Compression {
        block: usize,
        offset: usize,
        compression: u16,
    },
    #[error("block {block} (at byte {offset}) is damaged: CRC32 mismatch")]
    Crc { block: usize, offset: usize },
    #[error("block {block} (at byte {offset}) states {size} decoded bytes, over the limit of {MAX_BLOCK}")]
    TooLarge {
        block: usize,
        offset: usize,
        size: u64,
    },
    #[error("block {block} (at byte {offset}) does not decode: {why}")]
    Data {
        block: usize,
        offset: usize,
        why: String,
    },
}

/// The file header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileHeader {
    pub version: u32,
    /// 0 none, 1 CRC32.
    pub checksum_type: u16,
}

/// One block as it lies in the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Block<'a> {
    /// File offset of the block header.
    pub offset: usize,
    pub kind: u16,
    pub compression: u16,
    pub uncompressed_size: u32,
    /// The stored size when compressed (the field is absent otherwise: 0).
    pub compressed_size: u32,
    /// 2 bytes (the encoding), 6 for a thumbnail (format, width, height).
    pub params: &'a [u8],
    pub data: &'a [u8],
    /// All of the block's bytes, header to checksum.
    pub bytes: &'a [u8],
}

impl Block<'_> {
    /// The first parameter: the encoding, or a thumbnail's format.
    pub fn param0(&self) -> u16 {
        u16::from_le_bytes([self.params[0], self.params[1]])
    }

    /// The data without compression, checked against the stated size.
    pub fn decompressed(&self, index: usize) -> Result<Vec<u8>, Error> {
        let err = |why: String| Error::Data {
            block: index,
            offset: self.offset,
            why,
        };
        let size = self.uncompressed_size as usize;
        match self.compression {
            compression::NONE => Ok(self.data.to_vec()),
            compression::DEFLATE => {
                use std::io::Read;
                let mut out = Vec::with_capacity(size.min(self.data.len().saturating_mul(64)));
                flate2::read::ZlibDecoder::new(self.data)
                    .take(size as u64 + 1)
                    .read_to_end(&mut out)
                    .map_err(|e| err(format!("deflate: {e}")))?;
                if out.len() != size {
                    return Err(err(format!(
                        "deflate data gives {} bytes where {size} are stated",
                        out.len()
                    )));
                }
                Ok(out)
            }
            compression::HEATSHRINK_11_4 | compression::HEATSHRINK_12_4 => {
                let w = if self.compression == compression::HEATSHRINK_11_4 {
                    11
                } else {
                    12
                };
                heatshrink::decode(self.data, w, 4, size).map_err(|e| err(e.to_string()))
            }
            c => Err(err(format!("unknown compression {c}"))),
        }
    }

    /// A G-code block's text (decompressed, then MeatPack unpacked).
    pub fn gcode_text(&self, index: usize) -> Result<Vec<u8>, Error> {
        let raw = self.decompressed(index)?;
        match self.param0() {
            encoding::NONE => Ok(raw),
            encoding::MEATPACK | encoding::MEATPACK_COMMENTS => Ok(meatpack::unpack_block(&raw)),
            e => Err(Error::Data {
                block: index,
                offset: self.offset,
                why: format!("unknown G-code encoding {e}"),
            }),
        }
    }
}

/// A parsed `.bgcode`: its header and blocks, every CRC checked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct File<'a> {
    pub header: FileHeader,
    pub blocks: Vec<Block<'a>>,
}

/// Whether `bytes` start like a `.bgcode` (the `GCDE` magic).
pub fn is_bgcode(bytes: &[u8]) -> bool {
    bytes.starts_with(&MAGIC)
}

/// Parses the file header.
pub fn parse_header(bytes: &[u8]) -> Result<FileHeader, Error> {
    if !is_bgcode(bytes) {
        return Err(Error::NotBgcode);
    }
    if bytes.len() < FILE_HEADER_LEN {
        return Err(Error::TruncatedHeader);
    }
    let version = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    let checksum_type = u16::from_le_bytes([bytes[8], bytes[9]]);
    if checksum_type > 1 {
        return Err(Error::ChecksumType(checksum_type));
    }
    Ok(FileHeader {
        version,
        checksum_type,
    })
}

/// Reads one block at `offset` (block number `index`, for messages).
pub fn parse_block<'a>(
    bytes: &'a [u8],
    offset: usize,
    index: usize,
    header: &FileHeader,
) -> Result<Block<'a>, Error> {
    let trunc = Error::Truncated {
        block: index,
        offset,
    };
    let rest = &bytes[offset..];
    let u16_at = |i: usize| rest.get(i..i + 2).map(|b| u16::from_le_bytes([b[0], b[1]]));
    let u32_at = |i: usize| {
        rest.get(i..i + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(kind), Some(comp), Some(usize_)) = (u16_at(0), u16_at(2), u32_at(4)) else {
        return Err(trunc);
    };
    if kind > block_type::THUMBNAIL {
        return Err(Error::BlockType {
            block: index,
            offset,
            kind,
        });
    }
    if comp > compression::HEATSHRINK_12_4 {
        return Err(Error::Compression {
            block: index,
            offset,
            compression: comp,
        });
    }
    if usize_ as usize > MAX_BLOCK {
        return Err(Error::TooLarge {
            block: index,
            offset,
            size: u64::from(usize_),
        });
    }
    let (csize, hlen) = if comp == compression::NONE {
        (0, 8)
    } else {
        (u32_at(8).ok_or(trunc.clone())?, 12)
    };
    let plen = if kind == block_type::THUMBNAIL { 6 } else { 2 };
    let dlen = if comp == compression::NONE {
        usize_
    } else {
        csize
    } as usize;
    let clen = if header.checksum_type == 1 { 4 } else { 0 };
    let total = hlen + plen + dlen + clen;
    if rest.len() < total {
        return Err(trunc);
    }
    let body = &rest[..hlen + plen + dlen];
    if clen == 4 {
        let want = u32::from_le_bytes(rest[total - 4..total].try_into().expect("4 bytes"));
        if crc32fast::hash(body) != want {
            return Err(Error::Crc {
                block: index,
                offset,
            });
        }
    }
    Ok(Block {
        offset,
        kind,
        compression: comp,
        uncompressed_size: usize_,
        compressed_size: csize,
        params: &rest[hlen..hlen + plen],
        data: &rest[hlen + plen..hlen + plen + dlen],
        bytes: &rest[..total],
    })
}

/// Parses a whole `.bgcode`: the header and every block to the end of the
/// bytes, each CRC checked. Decoding of block data is left to
/// [`Block::decompressed`] and [`Block::gcode_text`].
pub fn parse(bytes: &[u8]) -> Result<File<'_>, Error> {
    let header = parse_header(bytes)?;
    let mut blocks = Vec::new();
    let mut offset = FILE_HEADER_LEN;
    while offset < bytes.len() {
        let b = parse_block(bytes, offset, blocks.len(), &header)?;
        offset += b.bytes.len();
        blocks.push(b);
    }
    Ok(File { header, blocks })
}

/// Compresses `data` with bgcode compression `c` (deflate: a zlib stream
/// from zlib at level 6, libbgcode's `Z_DEFAULT_COMPRESSION`).
pub fn compress(c: u16, data: &[u8]) -> Vec<u8> {
    match c {
        compression::DEFLATE => {
            use std::io::Write;
            let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::new(6));
            e.write_all(data).expect("writing to a Vec");
            e.finish().expect("writing to a Vec")
        }
        compression::HEATSHRINK_11_4 => heatshrink::encode(data, 11, 4),
        compression::HEATSHRINK_12_4 => heatshrink::encode(data, 12, 4),
        _ => data.to_vec(),
    }
}

/// Encodes a G-code block's text with encoding `e` (0 none, 1 MeatPack, 2
/// MeatPack with comments; `short_lines`: see [`meatpack::pack_block`]).
pub fn encode_gcode(e: u16, text: &[u8], short_lines: &[u64]) -> Vec<u8> {
    match e {
        encoding::MEATPACK => meatpack::pack_block(text, false, short_lines),
        encoding::MEATPACK_COMMENTS => meatpack::pack_block(text, true, short_lines),
        _ => text.to_vec(),
    }
}

/// Appends one block: header, `params`, `data` compressed with `comp`
/// (`uncompressed` is its size before), and the CRC32 when `checksum_type` is 1.
pub fn write_block(
    out: &mut Vec<u8>,
    kind: u16,
    comp: u16,
    params: &[u8],
    uncompressed: &[u8],
    checksum_type: u16,
) {
    let start = out.len();
    let stored = compress(comp, uncompressed);
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&comp.to_le_bytes());
    out.extend_from_slice(&(uncompressed.len() as u32).to_le_bytes());
    if comp != compression::NONE {
        out.extend_from_slice(&(stored.len() as u32).to_le_bytes());
    }
    out.extend_from_slice(params);
    out.extend_from_slice(&stored);
    if checksum_type == 1 {
        let crc = crc32fast::hash(&out[start..]);
        out.extend_from_slice(&crc.to_le_bytes());
    }
}

/// The key-value pairs of an INI-encoded metadata block (`key=value` lines;
/// lines without `=` are skipped, as libbgcode does).
pub fn ini_pairs(data: &[u8]) -> Vec<(String, String)> {
    data.split(|&c| c == b'\n')
        .filter_map(|l| {
            let eq = l.iter().position(|&c| c == b'=')?;
            Some((
                String::from_utf8_lossy(&l[..eq]).into_owned(),
                String::from_utf8_lossy(&l[eq + 1..]).into_owned(),
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests;
