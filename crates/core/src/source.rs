//! A `.gcz` read piecewise from storage (an SD card, a flash chip, a file):
//! the board's path when the file does not fit in RAM. [`GczSource`] reads
//! the header and footer, checks the index's CRC32 streamed in 256-byte
//! pieces, reads index entries (48 bytes each) on demand for its binary
//! searches, and reads one stored block at a time into the caller's buffer
//! ([`crate::Limits::max_block_stored`] bytes), where [`RawBlock::parse`]
//! checks it and [`crate::compact::BlockReader::open`] decodes it. Nothing
//! is allocated.

use crate::container::{
    FileHeader, Footer, IndexEntry, BLOCK_LAYER_START, BLOCK_MID_LINE, FOOTER_LEN, HEADER_LEN,
    INDEX_ENTRY_LEN, INDEX_MAGIC, SIZE_UNKNOWN,
};
use crate::file::RawBlock;
use crate::{Error, Limits, Place, Result};

/// Random-access storage: fill `buf` with the bytes at `offset` (all of
/// them, or fail).
pub trait ReadAt {
    /// Reads exactly `buf.len()` bytes at `offset`; `Err(())` on a read
    /// error or past the end.
    #[allow(clippy::result_unit_err)]
    fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> core::result::Result<(), ()>;
    /// Total size in bytes.
    fn size(&self) -> u64;
}

impl ReadAt for &[u8] {
    fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> core::result::Result<(), ()> {
        let at = usize::try_from(offset).map_err(|_| ())?;
        let s = self
            .get(at..at.checked_add(buf.len()).ok_or(())?)
            .ok_or(())?;
        buf.copy_from_slice(s);
        Ok(())
    }
    fn size(&self) -> u64 {
        self.len() as u64
    }
}

/// The last index `i < count` with `key(i) <= target` (binary search over a
/// non-decreasing key).
pub fn last_at_or_before<E>(
    count: usize,
    target: u64,
    mut key: impl FnMut(usize) -> Result<u64, E>,
) -> Result<Option<usize>, E> {
    let (mut lo, mut hi) = (0usize, count);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if key(mid)? <= target {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    Ok(lo.checked_sub(1))
}

/// FORMAT.md sections 5 and 6, the index look-ups every reader uses: the
/// block holding byte `offset` of the decoded file (`None` at or past its
/// end), from the `count` index entries read by `entry` (binary search: a
/// few entries read).
pub fn find_offset<E>(
    count: usize,
    original_size: u64,
    offset: u64,
    mut entry: impl FnMut(usize) -> Result<IndexEntry, E>,
) -> Result<Option<usize>, E> {
    if offset >= original_size {
        return Ok(None);
    }
    last_at_or_before(count, offset, |i| entry(i).map(|e| e.decoded_offset))
}

/// The block holding the start of line `line` (0-based: the line after the
/// `line`-th `\n`); see [`find_offset`].
pub fn find_line<E>(
    count: usize,
    line: u64,
    mut entry: impl FnMut(usize) -> Result<IndexEntry, E>,
) -> Result<Option<usize>, E> {
    let Some(mut j) = last_at_or_before(count, line, |i| entry(i).map(|e| e.first_line))? else {
        return Ok(None);
    };
    // A block that starts inside line `line` (MID_LINE) does not hold its
    // start: step back to the block that does.
    while j > 0 {
        let e = entry(j)?;
        if e.first_line == line && e.flags & BLOCK_MID_LINE != 0 {
            j -= 1;
        } else {
            break;
        }
    }
    Ok(Some(j))
}

/// The block in which layer `layer` begins (FORMAT.md section 6): the block
/// with `first_layer == layer` and `LAYER_START` (then the layer starts with
/// it), else the last block with a lower `first_layer` (then the layer
/// starts inside it, where the layer rule finds it); see [`find_offset`].
pub fn find_layer<E>(
    count: usize,
    layer: u64,
    mut entry: impl FnMut(usize) -> Result<IndexEntry, E>,
) -> Result<Option<usize>, E> {
    if layer == 0 {
        return Ok((count > 0).then_some(0));
    }
    let key = |e: IndexEntry| u64::from(e.first_layer);
    let Some(i) = last_at_or_before(count, layer, |i| entry(i).map(key))? else {
        return Ok(None);
    };
    if key(entry(i)?) != layer {
        return Ok(Some(i));
    }
    // The first block of that layer number: there if it starts the layer,
    // else the layer begins inside the block before.
    let first = last_at_or_before(count, layer - 1, |i| entry(i).map(key))?.map_or(0, |k| k + 1);
    if entry(first)?.flags & BLOCK_LAYER_START != 0 || first == 0 {
        return Ok(Some(first));
    }
    Ok(Some(first - 1))
}

/// A checked `.gcz` on random-access storage (see the module doc).
pub struct GczSource<R: ReadAt> {
    src: R,
    /// The file header.
    pub header: FileHeader,
    /// The footer.
    pub footer: Footer,
    count: usize,
    limits: Limits,
}

impl<R: ReadAt> GczSource<R> {
    /// Reads header and footer and checks the index (magic, count, CRC32).
    pub fn open(mut src: R, limits: Limits) -> Result<Self> {
        let size = src.size();
        let mut hb = [0u8; HEADER_LEN];
        let n = size.min(HEADER_LEN as u64) as usize;
        src.read_at(0, &mut hb[..n]).map_err(|()| Error::Read {
            place: Place::Header,
        })?;
        let header = FileHeader::parse(&hb[..n])?;
        if size < (HEADER_LEN + FOOTER_LEN) as u64 {
            return Err(Error::Truncated {
                place: Place::Footer,
            });
        }
        let end = size - FOOTER_LEN as u64;
        let mut fb = [0u8; FOOTER_LEN];
        src.read_at(end, &mut fb).map_err(|()| Error::Read {
            place: Place::Footer,
        })?;
        let footer = Footer::parse(&fb)?;
        let io = footer.index_offset;
        if io < HEADER_LEN as u64 || io > end || end - io < 12 {
            return Err(Error::corrupt(Place::Footer, "index offset out of range"));
        }
        let place = Place::Index { offset: io };
        let mut h8 = [0u8; 8];
        src.read_at(io, &mut h8)
            .map_err(|()| Error::Read { place })?;
        if h8[..4] != INDEX_MAGIC {
            return Err(Error::corrupt(place, "index magic missing"));
        }
        let count = u64::from(u32::from_le_bytes([h8[4], h8[5], h8[6], h8[7]]));
        Limits::check(count, limits.max_blocks, "block count", place)?;
        if count != u64::from(footer.blocks) || 12 + count * INDEX_ENTRY_LEN as u64 != end - io {
            return Err(Error::corrupt(
                place,
                "index size does not match the footer",
            ));
        }
        // CRC32 of magic, count and entries, in pieces.
        let mut crc = crate::crc::Hasher::new();
        crc.update(&h8);
        let mut at = io + 8;
        let body_end = end - 4;
        let mut piece = [0u8; 256];
        while at < body_end {
            let n = (body_end - at).min(piece.len() as u64) as usize;
            src.read_at(at, &mut piece[..n])
                .map_err(|()| Error::Read { place })?;
            crc.update(&piece[..n]);
            at += n as u64;
        }
        let mut c4 = [0u8; 4];
        src.read_at(body_end, &mut c4)
            .map_err(|()| Error::Read { place })?;
        if crc.finalize() != u32::from_le_bytes(c4) {
            return Err(Error::Checksum {
                place,
                what: "index CRC32",
            });
        }
        if header.original_size != SIZE_UNKNOWN && header.original_size != footer.original_size {
            return Err(Error::corrupt(
                Place::Footer,
                "original size differs from the file header's",
            ));
        }
        Ok(GczSource {
            src,
            header,
            footer,
            count: count as usize,
            limits,
        })
    }

    /// Number of blocks.
    pub fn block_count(&self) -> usize {
        self.count
    }

    /// Index entry `i` (one 48-byte read).
    pub fn entry(&mut self, i: usize) -> Result<IndexEntry> {
        let place = Place::Index {
            offset: self.footer.index_offset,
        };
        if i >= self.count {
            return Err(Error::corrupt(place, "no such block"));
        }
        let mut b = [0u8; INDEX_ENTRY_LEN];
        let at = self.footer.index_offset + 8 + (i * INDEX_ENTRY_LEN) as u64;
        self.src
            .read_at(at, &mut b)
            .map_err(|()| Error::Read { place })?;
        Ok(IndexEntry::parse_bytes(&b))
    }

    /// Stored size of block `i`: up to the next block (or the index).
    pub fn stored_size(&mut self, i: usize) -> Result<u64> {
        let e = self.entry(i)?;
        let end = if i + 1 < self.count {
            self.entry(i + 1)?.block_offset
        } else {
            self.footer.index_offset
        };
        end.checked_sub(e.block_offset).ok_or(Error::corrupt(
            Place::Block {
                n: i as u64,
                offset: e.block_offset,
            },
            "index entries out of order",
        ))
    }

    /// The block holding byte `offset` of the decoded G-code.
    pub fn block_for_offset(&mut self, offset: u64) -> Result<Option<usize>> {
        let (n, size) = (self.count, self.footer.original_size);
        find_offset(n, size, offset, |i| self.entry(i))
    }

    /// The block holding the start of line `line` (0-based).
    pub fn block_for_line(&mut self, line: u64) -> Result<Option<usize>> {
        let n = self.count;
        find_line(n, line, |i| self.entry(i))
    }

    /// The block in which layer `layer` begins (FORMAT.md section 6).
    pub fn block_for_layer(&mut self, layer: u64) -> Result<Option<usize>> {
        let n = self.count;
        find_layer(n, layer, |i| self.entry(i))
    }

    /// Reads block `i` into `buf` and checks it (magic, header, CRC32,
    /// number, index entry). A block larger than `buf` or than the limits
    /// is an error naming it.
    pub fn read_block<'b>(&mut self, i: usize, buf: &'b mut [u8]) -> Result<RawBlock<'b>> {
        let e = self.entry(i)?;
        let n = self.stored_size(i)?;
        let place = Place::Block {
            n: i as u64,
            offset: e.block_offset,
        };
        let cap = (buf.len() as u64).min(self.limits.max_block_stored);
        Limits::check(n, cap, "block stored size", place)?;
        let buf = &mut buf[..n as usize];
        self.src
            .read_at(e.block_offset, buf)
            .map_err(|()| Error::Read { place })?;
        let b = RawBlock::parse(buf, i as u64, e.block_offset, &self.limits)?;
        if b.header.decoded_offset != e.decoded_offset
            || b.header.first_line != e.first_line
            || b.header.decoded_size != u64::from(e.decoded_size)
            || b.stored_size != n
        {
            return Err(Error::corrupt(
                place,
                "block header does not match its index entry",
            ));
        }
        Ok(b)
    }
}
