//! The `.gcz` container: file header, block framing, block index and footer,
//! exactly as FORMAT.md specifies them. This module only (de)serialises
//! slices; it knows nothing about G-code. (Moved here from `gcz-codec`, which
//! re-exports it as `gcz_codec::container`.)

use alloc::vec::Vec;

use crate::{Error, Limits, Place, Result};

/// Appends an unsigned LEB128 varint.
#[inline]
pub fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Why [`get_varint`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarintError {
    /// The bytes end inside the varint.
    Short,
    /// More than 10 bytes, or a value of 2^64 or more.
    OutOfRange,
}

/// Reads the unsigned LEB128 varint at `buf[*pos]` (at most 10 bytes, value
/// < 2^64) and moves `pos` past it: the one varint reader of every gcz
/// decoder.
#[inline]
pub fn get_varint(buf: &[u8], pos: &mut usize) -> core::result::Result<u64, VarintError> {
    let mut v = 0u64;
    for i in 0..10 {
        let Some(&b) = buf.get(*pos) else {
            return Err(VarintError::Short);
        };
        *pos += 1;
        if i == 9 && b > 1 {
            return Err(VarintError::OutOfRange);
        }
        v |= u64::from(b & 0x7f) << (7 * i);
        if b & 0x80 == 0 {
            return Ok(v);
        }
    }
    Err(VarintError::OutOfRange)
}

/// A bounds-checked reader over a byte slice; errors name `place`.
pub(crate) struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
    place: Place,
}

impl<'a> Cursor<'a> {
    pub(crate) fn new(buf: &'a [u8], place: Place) -> Self {
        Cursor { buf, pos: 0, place }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.pos >= self.buf.len()
    }

    fn bytes<const N: usize>(&mut self) -> Result<[u8; N]> {
        match self.buf.get(self.pos..self.pos + N) {
            Some(s) => {
                self.pos += N;
                let mut a = [0u8; N];
                a.copy_from_slice(s);
                Ok(a)
            }
            None => Err(Error::corrupt(
                self.place,
                "a field runs past the end of its section",
            )),
        }
    }

    pub(crate) fn u8(&mut self) -> Result<u8> {
        Ok(self.bytes::<1>()?[0])
    }

    pub(crate) fn u16(&mut self) -> Result<u16> {
        Ok(u16::from_le_bytes(self.bytes()?))
    }

    pub(crate) fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.bytes()?))
    }

    pub(crate) fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.bytes()?))
    }

    /// An unsigned LEB128 varint of at most 10 bytes (value < 2^64).
    pub(crate) fn varint(&mut self) -> Result<u64> {
        get_varint(self.buf, &mut self.pos).map_err(|e| {
            Error::corrupt(
                self.place,
                match e {
                    VarintError::Short => "a field runs past the end of its section",
                    VarintError::OutOfRange => "varint out of range",
                },
            )
        })
    }

    /// A varint count, checked against `limit` (named `what`).
    pub(crate) fn len(&mut self, limit: u64, what: &'static str) -> Result<usize> {
        let n = self.varint()?;
        Limits::check(n, limit, what, self.place)?;
        usize::try_from(n).map_err(|_| Error::corrupt(self.place, "count out of range"))
    }
}

/// First 8 bytes of every `.gcz` file (PNG-style: catches 7-bit and CR/LF mangling).
pub const MAGIC: [u8; 8] = *b"\x89GCZ\r\n\x1a\n";
/// The format version this crate writes (2: model 2 exists).
pub const VERSION: u16 = 2;
/// The version of files whose content is rebuilt into a Prusa `.bgcode`
/// from a skeleton section after the header (FORMAT.md section 10): version
/// 2 otherwise, so that decoders that predate it refuse such a file instead
/// of giving its G-code text as the original.
pub const VERSION_BGCODE: u16 = 3;
/// The oldest format version this crate reads (version 1 files have
/// models 0 and 1 only; everything else is the same).
pub const MIN_VERSION: u16 = 1;
/// Size of the fixed file header.
pub const HEADER_LEN: usize = 32;
/// Tag that starts every block.
pub const BLOCK_MAGIC: [u8; 4] = *b"GCZB";
/// Tag that starts the index.
pub const INDEX_MAGIC: [u8; 4] = *b"GCZI";
/// Size of the fixed footer.
pub const FOOTER_LEN: usize = 40;
/// Last 8 bytes of every `.gcz` file.
pub const END_MAGIC: [u8; 8] = *b"\x89GCZEND\n";
/// Size of one index entry.
pub const INDEX_ENTRY_LEN: usize = 48;
/// `original_size` value meaning "not known when the header was written".
pub const SIZE_UNKNOWN: u64 = u64::MAX;

/// Block flag: the block's first line is the first line of layer `first_layer`.
pub const BLOCK_LAYER_START: u32 = 1;
/// Block flag: the block starts in the middle of a line (the previous block
/// was cut inside a line longer than the block size).
pub const BLOCK_MID_LINE: u32 = 2;
/// Block flag (Z-mode files): layer 1 starts inside this block, after its
/// first line (FORMAT.md section 6), so a decoder reading from block 0 knows
/// it before the first extruding move that places it.
pub const BLOCK_LAYER1: u32 = 4;
/// Block flag (marker-mode files): after the block's first line, the lines
/// since the last layer marker are all comments or blank, so a marker next
/// is the same layer change (FORMAT.md section 6).
pub const BLOCK_MARKER_RUN: u32 = 8;

/// File header `flags`, bits 0-1: the layer rule of the block index
/// (FORMAT.md sections 2 and 6; `gcz_codec::layers::mode_from_header_flags`).
pub const HEADER_LAYERS_MASK: u16 = 0b11;
/// Layer bits: marker mode (only slicer layer markers start layers).
pub const HEADER_LAYERS_MARKERS: u16 = 1;
/// Layer bits: Z mode (moves to a new highest Z start layers).
pub const HEADER_LAYERS_Z: u16 = 2;
/// Header flag (version 3 only, and always set there): the content is the
/// G-code text of a `.bgcode`, which the skeleton section rebuilds.
pub const HEADER_BGCODE: u16 = 4;
/// Header flags bits 3-5: how the encoder was set (FORMAT.md section 2;
/// informational, decoders do not need it): 0 not recorded, 1 level fast,
/// 2 level default, 3 level max, 4 the embedded profile, 5 the verbatim
/// baseline.
pub const HEADER_LEVEL_SHIFT: u16 = 3;
/// Mask of the header's level bits.
pub const HEADER_LEVEL_MASK: u16 = 7 << HEADER_LEVEL_SHIFT;
/// The values of the header's level bits, by what they record (index =
/// value; 0, not recorded, and 6-7, reserved, have no name).
pub const HEADER_LEVEL_NAMES: [&str; 6] = ["", "fast", "default", "max", "embedded", "verbatim"];

/// The name of what the header's level bits record (`None`: not recorded,
/// or a value this decoder does not know).
pub fn header_level_name(flags: u16) -> Option<&'static str> {
    let v = usize::from((flags & HEADER_LEVEL_MASK) >> HEADER_LEVEL_SHIFT);
    HEADER_LEVEL_NAMES.get(v).copied().filter(|n| !n.is_empty())
}

/// The header's level bits recording `name` (one of [`HEADER_LEVEL_NAMES`]).
pub fn header_level_bits(name: &str) -> u16 {
    let v = HEADER_LEVEL_NAMES
        .iter()
        .position(|n| !n.is_empty() && *n == name)
        .unwrap_or(0);
    (v as u16) << HEADER_LEVEL_SHIFT
}

/// The fixed file header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileHeader {
    pub version: u16,
    /// Bits 0-1: the layer rule ([`HEADER_LAYERS_MASK`]; 0 in files written
    /// before it); other bits 0.
    pub flags: u16,
    /// The encoder's nominal block size (decoded bytes), informational.
    pub block_size: u32,
    /// Size of the original, or [`SIZE_UNKNOWN`] when encoding a stream.
    /// In a bgcode file (version 3): of the G-code text.
    pub original_size: u64,
    /// Bytes 24..28: reserved (0) in versions 1 and 2; in version 3 the
    /// length of the skeleton section between the header and block 0.
    pub skeleton_len: u32,
}

impl FileHeader {
    /// File offset of block 0 (after the skeleton section, if any).
    pub fn blocks_offset(&self) -> u64 {
        HEADER_LEN as u64 + u64::from(self.skeleton_len)
    }

    /// The content is a `.bgcode`'s G-code text (version 3).
    pub fn is_bgcode(&self) -> bool {
        self.version == VERSION_BGCODE
    }

    pub fn to_bytes(&self) -> [u8; HEADER_LEN] {
        let mut b = [0u8; HEADER_LEN];
        b[0..8].copy_from_slice(&MAGIC);
        b[8..10].copy_from_slice(&self.version.to_le_bytes());
        b[10..12].copy_from_slice(&self.flags.to_le_bytes());
        b[12..16].copy_from_slice(&self.block_size.to_le_bytes());
        b[16..24].copy_from_slice(&self.original_size.to_le_bytes());
        b[24..28].copy_from_slice(&self.skeleton_len.to_le_bytes());
        let crc = crate::crc::hash(&b[0..28]);
        b[28..32].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Parses the header; checks magic, then version, then CRC.
    pub fn parse(b: &[u8]) -> Result<FileHeader> {
        if b.len() < 8 || b[0..8] != MAGIC {
            if b.len() < 8 && MAGIC.starts_with(b) {
                return Err(Error::Truncated {
                    place: Place::Header,
                });
            }
            return Err(Error::NotGcz);
        }
        if b.len() < 10 {
            return Err(Error::Truncated {
                place: Place::Header,
            });
        }
        let version = u16::from_le_bytes([b[8], b[9]]);
        if !(MIN_VERSION..=VERSION_BGCODE).contains(&version) {
            return Err(Error::UnsupportedVersion {
                found: version,
                supported: VERSION_BGCODE,
            });
        }
        if b.len() < HEADER_LEN {
            return Err(Error::Truncated {
                place: Place::Header,
            });
        }
        let crc = u32::from_le_bytes([b[28], b[29], b[30], b[31]]);
        if crate::crc::hash(&b[0..28]) != crc {
            return Err(Error::Checksum {
                place: Place::Header,
                what: "header CRC32",
            });
        }
        let mut c = Cursor::new(&b[10..28], Place::Header);
        let flags = c.u16()?;
        let block_size = c.u32()?;
        let original_size = c.u64()?;
        let skeleton_len = c.u32()?;
        if version < VERSION_BGCODE && skeleton_len != 0 {
            return Err(Error::corrupt(Place::Header, "reserved field is not zero"));
        }
        if version == VERSION_BGCODE && (flags & HEADER_BGCODE == 0 || skeleton_len == 0) {
            return Err(Error::corrupt(
                Place::Header,
                "a version 3 file without its bgcode skeleton",
            ));
        }
        Ok(FileHeader {
            version,
            flags,
            block_size,
            original_size,
            skeleton_len,
        })
    }
}

/// One entry of a block's stream table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamEntry {
    /// What the stream holds (model-specific id, see FORMAT.md).
    pub id: u8,
    /// How it is stored (FORMAT.md section 4; `gcz_codec::streams::Coding`).
    pub coding: u8,
    /// Decoded length of the stream in bytes.
    pub raw_len: u64,
    /// Stored length of the stream in bytes.
    pub coded_len: u64,
}

/// A block header: where the block sits in the original and how its payload is laid out.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockHeader {
    /// Block number, 0-based, consecutive.
    pub n: u64,
    /// Offset of the block's first byte in the original file.
    pub decoded_offset: u64,
    /// Number of original bytes in the block.
    pub decoded_size: u64,
    /// Number of `\n` bytes before the block in the original (= 0-based number of its first line).
    pub first_line: u64,
    /// Number of `\n` bytes inside the block.
    pub lines: u64,
    /// Layer number of the block's first line (0 = before the first layer change).
    pub first_layer: u64,
    /// Z height of that layer (NaN when not known).
    pub first_z: f64,
    /// `BLOCK_LAYER_START`, `BLOCK_MID_LINE`.
    pub flags: u32,
    /// Which model rebuilds the bytes from the streams.
    pub model: u8,
    pub streams: Vec<StreamEntry>,
    /// xxh3-64 of the block's decoded bytes.
    pub xxh3: u64,
}

impl BlockHeader {
    /// Sum of the stored stream lengths (= payload length); `u64::MAX`
    /// when the (damaged) lengths add up to more.
    pub fn payload_len(&self) -> u64 {
        self.streams
            .iter()
            .fold(0u64, |a, s| a.saturating_add(s.coded_len))
    }

    /// Serialises the header fields (without the block magic and length).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(64 + 8 * self.streams.len());
        put_varint(&mut b, self.n);
        put_varint(&mut b, self.decoded_offset);
        put_varint(&mut b, self.decoded_size);
        put_varint(&mut b, self.first_line);
        put_varint(&mut b, self.lines);
        put_varint(&mut b, self.first_layer);
        b.extend_from_slice(&self.first_z.to_bits().to_le_bytes());
        put_varint(&mut b, u64::from(self.flags));
        b.push(self.model);
        put_varint(&mut b, self.streams.len() as u64);
        for s in &self.streams {
            b.push(s.id);
            b.push(s.coding);
            put_varint(&mut b, s.raw_len);
            put_varint(&mut b, s.coded_len);
        }
        b.extend_from_slice(&self.xxh3.to_le_bytes());
        b
    }

    /// Parses header fields, checking every size against `limits`.
    pub fn parse(b: &[u8], place: Place, limits: &Limits) -> Result<BlockHeader> {
        let mut c = Cursor::new(b, place);
        let n = c.varint()?;
        let decoded_offset = c.varint()?;
        let decoded_size = c.varint()?;
        Limits::check(
            decoded_size,
            limits.max_block_decoded,
            "block decoded size",
            place,
        )?;
        let first_line = c.varint()?;
        let lines = c.varint()?;
        if lines > decoded_size {
            return Err(Error::corrupt(place, "more lines than bytes"));
        }
        let first_layer = c.varint()?;
        let first_z = f64::from_bits(c.u64()?);
        let flags =
            u32::try_from(c.varint()?).map_err(|_| Error::corrupt(place, "flags out of range"))?;
        let model = c.u8()?;
        let ns = c.len(limits.max_streams, "stream count")?;
        let mut streams = Vec::with_capacity(ns);
        let mut raw_total: u64 = 0;
        for _ in 0..ns {
            let id = c.u8()?;
            let coding = c.u8()?;
            let raw_len = c.varint()?;
            Limits::check(
                raw_len,
                limits.max_stream_decoded,
                "stream decoded size",
                place,
            )?;
            let coded_len = c.varint()?;
            raw_total = raw_total.saturating_add(raw_len);
            streams.push(StreamEntry {
                id,
                coding,
                raw_len,
                coded_len,
            });
        }
        let h = BlockHeader {
            n,
            decoded_offset,
            decoded_size,
            first_line,
            lines,
            first_layer,
            first_z,
            flags,
            model,
            streams,
            xxh3: c.u64()?,
        };
        if !c.is_empty() {
            return Err(Error::corrupt(place, "block header has trailing bytes"));
        }
        Limits::check(
            h.payload_len(),
            limits.max_block_stored,
            "block stored size",
            place,
        )?;
        Limits::check(
            raw_total,
            limits.max_block_decoded.saturating_mul(4),
            "total stream size",
            place,
        )?;
        Ok(h)
    }

    /// The index entry describing this block stored at `offset`.
    pub fn index_entry(&self, offset: u64) -> IndexEntry {
        IndexEntry {
            block_offset: offset,
            decoded_offset: self.decoded_offset,
            first_line: self.first_line,
            decoded_size: self.decoded_size as u32,
            lines: self.lines as u32,
            first_layer: self.first_layer as u32,
            flags: self.flags,
            first_z: self.first_z,
        }
    }
}

/// Frames a block: magic, header length, header, payload, CRC32 of all of it.
pub fn frame_block(header: &[u8], payload: &[&[u8]]) -> Vec<u8> {
    let plen: usize = payload.iter().map(|p| p.len()).sum();
    let mut b = Vec::with_capacity(12 + header.len() + plen);
    b.extend_from_slice(&BLOCK_MAGIC);
    b.extend_from_slice(&(header.len() as u32).to_le_bytes());
    b.extend_from_slice(header);
    for p in payload {
        b.extend_from_slice(p);
    }
    let crc = crate::crc::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// One fixed-size (48-byte) index entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexEntry {
    /// Offset of the block's magic in the `.gcz` file.
    pub block_offset: u64,
    pub decoded_offset: u64,
    pub first_line: u64,
    pub decoded_size: u32,
    pub lines: u32,
    pub first_layer: u32,
    pub flags: u32,
    pub first_z: f64,
}

impl IndexEntry {
    pub fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_bytes());
    }

    /// The entry's 48 bytes (FORMAT.md section 5).
    pub fn to_bytes(&self) -> [u8; INDEX_ENTRY_LEN] {
        let mut b = [0u8; INDEX_ENTRY_LEN];
        b[0..8].copy_from_slice(&self.block_offset.to_le_bytes());
        b[8..16].copy_from_slice(&self.decoded_offset.to_le_bytes());
        b[16..24].copy_from_slice(&self.first_line.to_le_bytes());
        b[24..28].copy_from_slice(&self.decoded_size.to_le_bytes());
        b[28..32].copy_from_slice(&self.lines.to_le_bytes());
        b[32..36].copy_from_slice(&self.first_layer.to_le_bytes());
        b[36..40].copy_from_slice(&self.flags.to_le_bytes());
        b[40..48].copy_from_slice(&self.first_z.to_bits().to_le_bytes());
        b
    }

    /// Parses one 48-byte entry.
    pub fn parse_bytes(b: &[u8; INDEX_ENTRY_LEN]) -> IndexEntry {
        let u64_at = |i: usize| {
            let mut a = [0u8; 8];
            a.copy_from_slice(&b[i..i + 8]);
            u64::from_le_bytes(a)
        };
        let u32_at = |i: usize| {
            let mut a = [0u8; 4];
            a.copy_from_slice(&b[i..i + 4]);
            u32::from_le_bytes(a)
        };
        IndexEntry {
            block_offset: u64_at(0),
            decoded_offset: u64_at(8),
            first_line: u64_at(16),
            decoded_size: u32_at(24),
            lines: u32_at(28),
            first_layer: u32_at(32),
            flags: u32_at(36),
            first_z: f64::from_bits(u64_at(40)),
        }
    }

    pub(crate) fn parse(c: &mut Cursor<'_>) -> Result<IndexEntry> {
        Ok(IndexEntry {
            block_offset: c.u64()?,
            decoded_offset: c.u64()?,
            first_line: c.u64()?,
            decoded_size: c.u32()?,
            lines: c.u32()?,
            first_layer: c.u32()?,
            flags: c.u32()?,
            first_z: f64::from_bits(c.u64()?),
        })
    }

    /// True if the two describe the same block (bitwise z comparison, so NaN == NaN).
    pub fn same(&self, o: &IndexEntry) -> bool {
        self.block_offset == o.block_offset
            && self.decoded_offset == o.decoded_offset
            && self.first_line == o.first_line
            && self.decoded_size == o.decoded_size
            && self.lines == o.lines
            && self.first_layer == o.first_layer
            && self.flags == o.flags
            && self.first_z.to_bits() == o.first_z.to_bits()
    }
}

/// Serialises the index section: magic, count, entries, CRC32.
pub fn index_bytes(entries: &[IndexEntry]) -> Vec<u8> {
    let mut b = Vec::with_capacity(12 + entries.len() * INDEX_ENTRY_LEN);
    b.extend_from_slice(&INDEX_MAGIC);
    b.extend_from_slice(&(entries.len() as u32).to_le_bytes());
    for e in entries {
        e.write(&mut b);
    }
    let crc = crate::crc::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// Parses an index section that starts at `b[0]` (its magic) and lies at file offset `offset`.
pub fn parse_index(b: &[u8], offset: u64, limits: &Limits) -> Result<Vec<IndexEntry>> {
    let place = Place::Index { offset };
    if b.len() < 8 {
        return Err(Error::Truncated { place });
    }
    if b[0..4] != INDEX_MAGIC {
        return Err(Error::corrupt(place, "index magic missing"));
    }
    let count = u64::from(u32::from_le_bytes([b[4], b[5], b[6], b[7]]));
    Limits::check(count, limits.max_blocks, "block count", place)?;
    let body = 8 + count as usize * INDEX_ENTRY_LEN;
    if b.len() < body + 4 {
        return Err(Error::Truncated { place });
    }
    let crc = u32::from_le_bytes([b[body], b[body + 1], b[body + 2], b[body + 3]]);
    if crate::crc::hash(&b[..body]) != crc {
        return Err(Error::Checksum {
            place,
            what: "index CRC32",
        });
    }
    let mut c = Cursor::new(&b[8..body], place);
    let mut v = Vec::with_capacity(count as usize);
    for _ in 0..count {
        v.push(IndexEntry::parse(&mut c)?);
    }
    Ok(v)
}

/// The fixed footer at the very end of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Footer {
    /// Offset of the index magic.
    pub index_offset: u64,
    /// Exact size of the original.
    pub original_size: u64,
    /// xxh3-64 of the whole original.
    pub content_xxh3: u64,
    pub blocks: u32,
}

impl Footer {
    pub fn to_bytes(&self) -> [u8; FOOTER_LEN] {
        let mut b = [0u8; FOOTER_LEN];
        b[0..8].copy_from_slice(&self.index_offset.to_le_bytes());
        b[8..16].copy_from_slice(&self.original_size.to_le_bytes());
        b[16..24].copy_from_slice(&self.content_xxh3.to_le_bytes());
        b[24..28].copy_from_slice(&self.blocks.to_le_bytes());
        let crc = crate::crc::hash(&b[0..28]);
        b[28..32].copy_from_slice(&crc.to_le_bytes());
        b[32..40].copy_from_slice(&END_MAGIC);
        b
    }

    pub fn parse(b: &[u8]) -> Result<Footer> {
        let place = Place::Footer;
        if b.len() != FOOTER_LEN {
            return Err(Error::Truncated { place });
        }
        if b[32..40] != END_MAGIC {
            return Err(Error::corrupt(
                place,
                "end magic missing (file truncated or not a .gcz)",
            ));
        }
        let mut c = Cursor::new(b, place);
        let index_offset = c.u64()?;
        let original_size = c.u64()?;
        let content_xxh3 = c.u64()?;
        let blocks = c.u32()?;
        let crc = c.u32()?;
        if crate::crc::hash(&b[0..28]) != crc {
            return Err(Error::Checksum {
                place,
                what: "footer CRC32",
            });
        }
        Ok(Footer {
            index_offset,
            original_size,
            content_xxh3,
            blocks,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    #[test]
    fn level_bits_round_trip_beside_the_other_flags() {
        for name in ["fast", "default", "max", "embedded", "verbatim"] {
            let flags = header_level_bits(name) | HEADER_LAYERS_Z | HEADER_BGCODE;
            assert_eq!(header_level_name(flags), Some(name));
            assert_eq!(flags & HEADER_LAYERS_MASK, HEADER_LAYERS_Z);
        }
        // Not recorded, reserved values, unknown names: no name.
        assert_eq!(header_level_name(HEADER_LAYERS_MARKERS), None);
        assert_eq!(header_level_name(6 << HEADER_LEVEL_SHIFT), None);
        assert_eq!(header_level_name(7 << HEADER_LEVEL_SHIFT), None);
        assert_eq!(header_level_bits("turbo"), 0);
        assert_eq!(header_level_bits(""), 0);
    }

    #[test]
    fn header_roundtrip_and_errors() {
        let h = FileHeader {
            version: VERSION,
            flags: 0,
            block_size: 1 << 20,
            original_size: 12345,
            skeleton_len: 0,
        };
        let b = h.to_bytes();
        assert_eq!(FileHeader::parse(&b).unwrap(), h);
        let mut bad = b;
        bad[8] = 9;
        assert!(matches!(
            FileHeader::parse(&bad),
            Err(Error::UnsupportedVersion { found: 9, .. })
        ));
        let mut bad = b;
        bad[20] ^= 1;
        assert!(matches!(
            FileHeader::parse(&bad),
            Err(Error::Checksum { .. })
        ));
        assert!(matches!(FileHeader::parse(b"hello"), Err(Error::NotGcz)));
        assert!(matches!(
            FileHeader::parse(&b[..5]),
            Err(Error::Truncated { .. })
        ));
    }

    #[test]
    fn block_header_roundtrip_and_limits() {
        let h = BlockHeader {
            n: 3,
            decoded_offset: 1000,
            decoded_size: 500,
            first_line: 40,
            lines: 20,
            first_layer: 7,
            first_z: 1.4,
            flags: BLOCK_LAYER_START,
            model: 1,
            streams: vec![StreamEntry {
                id: 2,
                coding: 1,
                raw_len: 500,
                coded_len: 90,
            }],
            xxh3: 0xdead_beef,
        };
        let b = h.to_bytes();
        let p = Place::Block { n: 3, offset: 0 };
        assert_eq!(BlockHeader::parse(&b, p, &Limits::DEFAULT).unwrap(), h);
        let tight = Limits {
            max_block_decoded: 100,
            ..Limits::DEFAULT
        };
        assert!(matches!(
            BlockHeader::parse(&b, p, &tight),
            Err(Error::Limit { .. })
        ));
        assert!(BlockHeader::parse(&b[..b.len() - 1], p, &Limits::DEFAULT).is_err());
        // Stored lengths whose sum overflows u64 are over the limit, not a
        // panic (debug) or a small wrapped sum (release).
        let half = StreamEntry {
            coded_len: 1 << 63,
            ..h.streams[0]
        };
        let huge = BlockHeader {
            streams: vec![half, half],
            ..h.clone()
        };
        assert_eq!(huge.payload_len(), u64::MAX);
        assert!(matches!(
            BlockHeader::parse(&huge.to_bytes(), p, &Limits::DEFAULT),
            Err(Error::Limit { .. })
        ));
    }

    #[test]
    fn index_and_footer_roundtrip() {
        let e = IndexEntry {
            block_offset: 32,
            decoded_offset: 0,
            first_line: 0,
            decoded_size: 10,
            lines: 1,
            first_layer: 0,
            flags: 0,
            first_z: f64::NAN,
        };
        let b = index_bytes(&[e, e]);
        assert_eq!(b.len(), 12 + 2 * INDEX_ENTRY_LEN);
        let v = parse_index(&b, 0, &Limits::DEFAULT).unwrap();
        assert!(v[1].same(&e));
        let mut bad = b.clone();
        bad[20] ^= 4;
        assert!(parse_index(&bad, 0, &Limits::DEFAULT).is_err());
        let f = Footer {
            index_offset: 99,
            original_size: 10,
            content_xxh3: 5,
            blocks: 2,
        };
        assert_eq!(Footer::parse(&f.to_bytes()).unwrap(), f);
        let mut bad = f.to_bytes();
        bad[3] ^= 1;
        assert!(Footer::parse(&bad).is_err());
    }
}
