//! A `.gcz` held in memory (a slice: RAM, memory-mapped flash, or a whole
//! file read by a host): header, footer and index checked at open without
//! allocating, index entries read on demand (binary search for seeking),
//! blocks checked (CRC32, number) and decoded by the core ([`FileReader`],
//! with the engine's whole-file checks, [`crate::engine::Sequencer`]).

use crate::compact::{BlockReader, Model};
use crate::container::{
    BlockHeader, FileHeader, Footer, IndexEntry, BLOCK_MAGIC, FOOTER_LEN, INDEX_ENTRY_LEN,
};
use crate::engine::Sequencer;
use crate::source::{find_layer, find_line, find_offset, GczSource};
use crate::{Error, Limits, Place, Result};

/// A checked view of a whole `.gcz` in memory.
#[derive(Debug, Clone)]
pub struct GczFile<'a> {
    data: &'a [u8],
    /// The file header.
    pub header: FileHeader,
    /// The footer.
    pub footer: Footer,
    entries: &'a [u8],
    limits: Limits,
}

/// One block of a [`GczFile`], checked (CRC32) but not decoded.
#[derive(Debug, Clone)]
pub struct RawBlock<'a> {
    pub header: BlockHeader,
    /// The stored streams.
    pub payload: &'a [u8],
    /// Where the block is (for errors).
    pub place: Place,
    /// Stored size, magic to CRC inclusive.
    pub stored_size: u64,
}

impl<'a> GczFile<'a> {
    /// Checks header, footer and index (CRC, count, position): the checks
    /// of [`GczSource::open`], which reads the slice.
    pub fn open(data: &'a [u8], limits: Limits) -> Result<Self> {
        let GczSource { header, footer, .. } = GczSource::open(data, limits)?;
        // `GczSource::open` checked that the index lies within the file,
        // at least 12 bytes before the footer.
        let io = footer.index_offset as usize;
        let end = data.len() - FOOTER_LEN;
        Ok(GczFile {
            data,
            header,
            footer,
            entries: &data[io + 8..end - 4],
            limits,
        })
    }

    /// Number of blocks.
    pub fn block_count(&self) -> usize {
        self.entries.len() / INDEX_ENTRY_LEN
    }

    /// Index entry `i` (`None` past the end).
    pub fn entry(&self, i: usize) -> Option<IndexEntry> {
        let b = self
            .entries
            .get(i * INDEX_ENTRY_LEN..(i + 1) * INDEX_ENTRY_LEN)?;
        let mut a = [0u8; INDEX_ENTRY_LEN];
        a.copy_from_slice(b);
        Some(IndexEntry::parse_bytes(&a))
    }

    fn entry_or(&self, i: usize) -> Result<IndexEntry> {
        self.entry(i)
            .ok_or(Error::corrupt(Place::Footer, "no such block"))
    }

    /// The block holding byte `offset` of the decoded G-code.
    pub fn block_for_offset(&self, offset: u64) -> Option<usize> {
        let n = self.block_count();
        find_offset(n, self.footer.original_size, offset, |i| self.entry_or(i))
            .ok()
            .flatten()
    }

    /// The block holding the start of line `line` (0-based).
    pub fn block_for_line(&self, line: u64) -> Option<usize> {
        find_line(self.block_count(), line, |i| self.entry_or(i))
            .ok()
            .flatten()
    }

    /// The block in which layer `layer` begins (FORMAT.md section 6): the
    /// block with `first_layer == layer` and `LAYER_START`, else the last
    /// block with a lower `first_layer`.
    pub fn block_for_layer(&self, layer: u64) -> Option<usize> {
        find_layer(self.block_count(), layer, |i| self.entry_or(i))
            .ok()
            .flatten()
    }

    /// Reads and checks block `i` (magic, header, CRC32, number), without
    /// decoding it.
    pub fn block(&self, i: usize) -> Result<RawBlock<'a>> {
        let e = self
            .entry(i)
            .ok_or(Error::corrupt(Place::Footer, "no such block"))?;
        let place = Place::Block {
            n: i as u64,
            offset: e.block_offset,
        };
        let at = usize::try_from(e.block_offset).map_err(|_| Error::Truncated { place })?;
        let s = self.data.get(at..).ok_or(Error::Truncated { place })?;
        let b = RawBlock::parse(s, i as u64, e.block_offset, &self.limits)?;
        if b.header.decoded_offset != e.decoded_offset
            || b.header.first_line != e.first_line
            || b.header.decoded_size != u64::from(e.decoded_size)
        {
            return Err(Error::corrupt(
                place,
                "block header does not match its index entry",
            ));
        }
        Ok(b)
    }

    /// Stored size of block `i` (from the index: up to the next block, or
    /// to the index for the last one), for a reader that loads blocks into
    /// a buffer of [`Limits::max_block_stored`] bytes.
    pub fn stored_size(&self, i: usize) -> Option<u64> {
        let e = self.entry(i)?;
        let end = match self.entry(i + 1) {
            Some(n) => n.block_offset,
            None => self.footer.index_offset,
        };
        end.checked_sub(e.block_offset)
    }
}

impl<'a> RawBlock<'a> {
    /// The header length of the block at the start of `s`, from its first
    /// 8 bytes (magic and length; the rest of `s` is not looked at),
    /// checked against `limits`. The first step of [`RawBlock::parse`],
    /// for a reader that reads a block from a stream in pieces as its
    /// lengths become known, and must not read a length past the limits.
    pub fn header_len(s: &[u8], place: Place, limits: &Limits) -> Result<usize> {
        let Some(&[m0, m1, m2, m3, l0, l1, l2, l3]) = s.get(..8) else {
            return Err(Error::Truncated { place });
        };
        if [m0, m1, m2, m3] != BLOCK_MAGIC {
            return Err(Error::corrupt(place, "block magic missing"));
        }
        let hlen = u32::from_le_bytes([l0, l1, l2, l3]);
        Limits::check(
            u64::from(hlen),
            limits.max_block_header,
            "block header size",
            place,
        )?;
        Ok(hlen as usize)
    }

    /// Parses and checks (magic, header against `limits`, CRC32, number
    /// `n`) the block at the start of `s`, stored at file offset `offset`;
    /// `s` may extend past the block. The board's path: read the stored
    /// block into a buffer, parse it here, decode it with
    /// [`crate::compact::BlockReader::open`].
    pub fn parse(s: &'a [u8], n: u64, offset: u64, limits: &Limits) -> Result<Self> {
        let place = Place::Block { n, offset };
        let hlen = Self::header_len(s, place, limits)?;
        let hb = s
            .get(8..)
            .and_then(|r| r.get(..hlen))
            .ok_or(Error::Truncated { place })?;
        let header = BlockHeader::parse(hb, place, limits)?;
        // Magic, length, header, payload, CRC (saturating: damaged lengths
        // may add up to more than any slice holds).
        let total = (8 + hlen as u64)
            .saturating_add(header.payload_len())
            .saturating_add(4);
        Limits::check(total, limits.max_block_stored, "block stored size", place)?;
        let stored = usize::try_from(total)
            .ok()
            .and_then(|t| s.get(..t))
            .ok_or(Error::Truncated { place })?;
        let end = stored.len() - 4;
        let crc = u32::from_le_bytes([s[end], s[end + 1], s[end + 2], s[end + 3]]);
        if crate::crc::hash(&stored[..end]) != crc {
            return Err(Error::Checksum {
                place,
                what: "block CRC32",
            });
        }
        if header.n != n {
            return Err(Error::corrupt(place, "block number differs from its place"));
        }
        Ok(RawBlock {
            header,
            payload: &s[8 + hlen..end],
            place,
            stored_size: total,
        })
    }
}

/// Streams the decoded G-code of a [`GczFile`] from a block on, through a
/// [`Model`] the caller owns (so the caller decides where its 15 KiB live).
/// The blocks are checked as they follow each other by the engine's
/// [`Sequencer`]; read from block 0 to the end, it also checks the index
/// against the blocks, the footer and the whole-content xxh3.
pub struct FileReader<'a, 'm> {
    file: GczFile<'a>,
    next: usize,
    idle: Option<&'m mut Model>,
    cur: Option<BlockReader<'a, 'm>>,
    seq: Option<Sequencer>,
    done: bool,
}

impl<'a, 'm> FileReader<'a, 'm> {
    /// Starts at the first byte of block `block`.
    pub fn new(file: GczFile<'a>, model: &'m mut Model, block: usize) -> Self {
        let seq = if block == 0 {
            Some(Sequencer::new(&file.header))
        } else {
            file.entry(block)
                .map(|e| Sequencer::resume(&file.header, block as u64, &e))
        };
        let mut seq = seq;
        if let Some(s) = seq.as_mut() {
            s.expect_index(file.footer.index_offset, file.block_count() as u64);
        }
        FileReader {
            file,
            next: block,
            idle: Some(model),
            cur: None,
            seq,
            done: false,
        }
    }

    /// The block the next byte comes from (the block count at the end).
    pub fn block(&self) -> usize {
        if self.cur.is_some() {
            self.next - 1
        } else {
            self.next
        }
    }

    /// Fills `out` with the next bytes; 0 at the end of the file (after the
    /// checks). Errors name the block.
    pub fn read(&mut self, out: &mut [u8]) -> Result<usize> {
        if out.is_empty() {
            return Ok(0);
        }
        loop {
            if let Some(r) = self.cur.as_mut() {
                let n = r.read(out)?;
                if n > 0 {
                    if let Some(s) = self.seq.as_mut() {
                        s.content(&out[..n]);
                    }
                    return Ok(n);
                }
                let r = self.cur.take().map(BlockReader::into_model);
                self.idle = r;
            }
            if self.next >= self.file.block_count() {
                if !self.done {
                    self.done = true;
                    if let Some(s) = self.seq.as_mut() {
                        // The index after its magic, then the footer.
                        let at = self.file.footer.index_offset as usize + 4;
                        let mut rest = self.file.data.get(at..).unwrap_or_default();
                        s.finish(&mut rest)?;
                    }
                }
                return Ok(0);
            }
            let b = self.file.block(self.next)?;
            let Some(model) = self.idle.take() else {
                return Ok(0);
            };
            match self.seq.as_mut() {
                Some(s) => s.block(&b.header, b.stored_size)?,
                None => return Err(Error::corrupt(Place::Footer, "no such block")),
            }
            self.next += 1;
            self.cur = Some(BlockReader::open(model, &b.header, b.payload, b.place)?);
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::container::frame_block;
    use alloc::vec;
    use alloc::vec::Vec;

    use crate::engine::tests::{verbatim_file as file, verbatim_header};

    fn read_from(g: &[u8], block: usize) -> Result<Vec<u8>> {
        let f = GczFile::open(g, Limits::EMBEDDED)?;
        let mut m = Model::new();
        let mut r = FileReader::new(f, &mut m, block);
        let mut out = Vec::new();
        let mut b = [0u8; 3];
        loop {
            let n = r.read(&mut b)?;
            if n == 0 {
                return Ok(out);
            }
            out.extend_from_slice(&b[..n]);
        }
    }

    #[test]
    fn stored_lengths_past_any_slice_are_truncated() {
        let mut bh = verbatim_header(0, b"x", 0, 0);
        bh.streams[0].coded_len = u64::MAX - 3;
        let b = frame_block(&bh.to_bytes(), &[b"x"]);
        let place = Place::Block { n: 0, offset: 32 };
        // Limits off: the sizes add up past the slice (no overflow panic).
        let e = RawBlock::parse(&b, 0, 32, &Limits::UNLIMITED).unwrap_err();
        assert_eq!(e, Error::Truncated { place });
        let e = RawBlock::parse(&b, 0, 32, &Limits::DEFAULT).unwrap_err();
        assert!(matches!(e, Error::Limit { .. }), "{e}");
    }

    #[test]
    fn open_seek_read_and_damage() {
        let g = file(&[b"a\nbb\n", b"ccc\n", b"d"]);
        assert_eq!(read_from(&g, 0).unwrap(), b"a\nbb\nccc\nd");
        assert_eq!(read_from(&g, 1).unwrap(), b"ccc\nd");
        let f = GczFile::open(&g, Limits::EMBEDDED).unwrap();
        assert_eq!(f.block_count(), 3);
        assert_eq!(f.block_for_offset(0), Some(0));
        assert_eq!(f.block_for_offset(5), Some(1));
        assert_eq!(f.block_for_offset(9), Some(2));
        assert_eq!(f.block_for_offset(10), None);
        assert_eq!(f.block_for_line(2), Some(1));
        assert_eq!(f.block_for_layer(0), Some(0));
        assert_eq!(f.block_for_layer(1), Some(1));
        assert_eq!(f.block_for_layer(7), Some(2));
        let s0 = f.stored_size(0).unwrap() as usize;
        assert_eq!(f.block(0).unwrap().stored_size as usize, s0);
        // A flipped payload byte of block 1: the error names block 1.
        let at = f.entry(1).unwrap().block_offset as usize;
        let mut bad = g.clone();
        bad[at + f.stored_size(1).unwrap() as usize - 5] ^= 1;
        assert_eq!(read_from(&bad, 0).unwrap_err().block(), Some(1));
        // Not a .gcz, truncated, index damaged.
        assert_eq!(read_from(b"hello", 0).unwrap_err(), Error::NotGcz);
        assert!(read_from(&g[..g.len() - 1], 0).is_err());
        let mut bad = g.clone();
        let io = f.footer.index_offset as usize;
        bad[io + 9] ^= 1;
        assert!(matches!(read_from(&bad, 0), Err(Error::Checksum { .. })));
        // The same through storage reads (GczSource) into a small buffer.
        let g = file(&[b"a\nbb\n", b"ccc\n", b"d"]);
        let mut src = crate::GczSource::open(&g[..], Limits::EMBEDDED).unwrap();
        assert_eq!(src.block_count(), 3);
        assert_eq!(src.block_for_line(2).unwrap(), Some(1));
        assert_eq!(src.block_for_layer(2).unwrap(), Some(2));
        assert_eq!(src.block_for_offset(10).unwrap(), None);
        let mut buf = [0u8; 200];
        let b = src.read_block(1, &mut buf).unwrap();
        assert_eq!(b.payload, b"ccc\n");
        let mut tiny = [0u8; 20];
        let e = src.read_block(1, &mut tiny).unwrap_err();
        assert!(
            matches!(e, Error::Limit { .. }) && e.block() == Some(1),
            "{e}"
        );
        assert!(crate::GczSource::open(&g[..g.len() - 3], Limits::EMBEDDED).is_err());
        let mut bad = g.clone();
        bad[io + 9] ^= 1;
        assert!(matches!(
            crate::GczSource::open(&bad[..], Limits::EMBEDDED),
            Err(Error::Checksum { .. })
        ));
        // A block larger than the embedded input buffer is a limit error.
        let big = vec![b'x'; 20_000];
        let g = file(&[&big]);
        assert!(matches!(read_from(&g, 0), Err(Error::Limit { .. })));
    }
}
