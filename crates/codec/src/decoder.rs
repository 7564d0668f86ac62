//! The decoder: reads a `.gcz` sequentially from any `io::Read` (blocks are
//! self-delimiting, the index is only needed for seeking), checks every
//! checksum, and yields one decoded block at a time, so memory stays bounded
//! by one block. Also: random access to blocks through the index, salvage of
//! intact blocks from a damaged file, and the summary `gcz info` prints.

use std::io::{Read, Write};

use xxhash_rust::xxh3::{xxh3_64, Xxh3};

use gcz_core::{GczFile, RawBlock};

use crate::container::{
    parse_index, BlockHeader, FileHeader, Footer, IndexEntry, BLOCK_MAGIC, FOOTER_LEN, HEADER_LEN,
    INDEX_ENTRY_LEN, INDEX_MAGIC, SIZE_UNKNOWN,
};
use crate::streams::decode_stream_capped;
use crate::{model, Error, Limits, Place, Result};

/// One decoded block.
#[derive(Debug, Clone)]
pub struct Block {
    pub header: BlockHeader,
    /// Offset of the block's magic in the `.gcz` file.
    pub offset: u64,
    /// Stored size of the block (magic to CRC inclusive).
    pub stored_size: u64,
    /// The original bytes of the block.
    pub data: Vec<u8>,
}

fn read_exact_or<R: Read>(r: &mut R, buf: &mut [u8], place: Place) -> Result<()> {
    r.read_exact(buf).map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            Error::Truncated { place }
        } else {
            Error::Io(e)
        }
    })
}

/// Appends `n` bytes to `v`, growing it in steps so that a lying length
/// field on a short file cannot make us allocate the claimed size up front.
fn read_append<R: Read>(r: &mut R, v: &mut Vec<u8>, n: u64, place: Place) -> Result<()> {
    let got = r.by_ref().take(n).read_to_end(v)?;
    if (got as u64) < n {
        return Err(Error::Truncated { place });
    }
    Ok(())
}

/// Reads block `n`, stored at `offset`, whose 4-byte magic `r` has just
/// yielded: the whole stored block (magic to CRC) into `buf` (cleared
/// first), read as its lengths become known (each checked against `limits`
/// before it is read), then checked by gcz-core's block framing,
/// [`RawBlock::parse`] (header, limits, CRC32, number). The same checks as
/// for a block in memory; the payload is not copied again.
pub fn read_raw_block<'b, R: Read>(
    r: &mut R,
    buf: &'b mut Vec<u8>,
    n: u64,
    offset: u64,
    limits: &Limits,
) -> Result<RawBlock<'b>> {
    let place = Place::Block { n, offset };
    buf.clear();
    buf.extend_from_slice(&BLOCK_MAGIC);
    read_append(r, buf, 4, place)?;
    let hlen = RawBlock::header_len(buf, place, limits)?;
    read_append(r, buf, hlen as u64, place)?;
    // The header is parsed before the CRC check only to learn the payload
    // size (bounded by the limits); `RawBlock::parse` checks it again with
    // the CRC over header and payload.
    let plen = BlockHeader::parse(&buf[8..], place, limits)?.payload_len();
    read_append(r, buf, plen.saturating_add(4), place)?;
    Ok(RawBlock::parse(buf, n, offset, limits)?)
}

/// Decodes a block's payload into its original bytes, checking the block's xxh3.
pub fn decode_payload(
    h: &BlockHeader,
    payload: &[u8],
    place: Place,
    limits: &Limits,
) -> Result<Vec<u8>> {
    let mut streams = Vec::with_capacity(h.streams.len());
    let mut at = 0usize;
    for s in &h.streams {
        let len = s.coded_len as usize;
        let coded = payload
            .get(at..at + len)
            .ok_or_else(|| Error::corrupt(place, "stream table larger than payload"))?;
        at += len;
        streams.push((
            s.id,
            decode_stream_capped(
                s.coding,
                coded,
                s.raw_len,
                h.decoded_size.saturating_add(1),
                place,
                s.id,
                limits,
            )?,
        ));
    }
    let size = h.decoded_size as usize;
    let mut out = Vec::with_capacity(size);
    model::decode(h.model, &streams, size, place, limits, &mut out)?;
    if out.len() != size {
        return Err(Error::corrupt(
            place,
            format!("decoded {} bytes, header says {size}", out.len()),
        ));
    }
    if xxh3_64(&out) != h.xxh3 {
        return Err(Error::Checksum {
            place,
            what: "decoded-content xxh3",
        });
    }
    Ok(out)
}

/// Sequential reader of a `.gcz` stream.
pub struct Reader<R: Read> {
    r: R,
    limits: Limits,
    /// The file header.
    pub header: FileHeader,
    pos: u64,
    seen: Vec<IndexEntry>,
    hasher: Xxh3,
    decoded: u64,
    lines: u64,
    footer: Option<Footer>,
    /// A buffer for the next stored block (the last one's, once decoded).
    spare: Vec<u8>,
    /// The caller hashes the decoded content itself (blocks decoded out of
    /// this reader): the footer's content xxh3 is not checked here.
    defer_content: bool,
}

/// A block read and checked (CRC, number, position) but not decoded: its
/// stored bytes, magic to CRC.
struct StoredBlock {
    header: BlockHeader,
    stored: Vec<u8>,
    /// Where the coded streams lie in `stored`.
    payload: std::ops::Range<usize>,
    offset: u64,
}

impl StoredBlock {
    /// The coded streams (what the header's stream table describes).
    fn payload(&self) -> &[u8] {
        self.stored.get(self.payload.clone()).unwrap_or_default()
    }

    fn place(&self) -> Place {
        Place::Block {
            n: self.header.n,
            offset: self.offset,
        }
    }

    fn decode(&self, limits: &Limits) -> Result<Vec<u8>> {
        decode_payload(&self.header, self.payload(), self.place(), limits)
    }
}

impl<R: Read> Reader<R> {
    /// Reads and checks the file header.
    pub fn new(mut r: R, limits: Limits) -> Result<Self> {
        let mut b = [0u8; HEADER_LEN];
        let mut got = 0;
        while got < HEADER_LEN {
            match r.read(&mut b[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
        let header = FileHeader::parse(&b[..got])?;
        Ok(Reader {
            r,
            limits,
            header,
            pos: HEADER_LEN as u64,
            seen: Vec::new(),
            hasher: Xxh3::new(),
            decoded: 0,
            lines: 0,
            footer: None,
            spare: Vec::new(),
            defer_content: false,
        })
    }

    /// Number of blocks read so far.
    pub fn blocks_read(&self) -> u64 {
        self.seen.len() as u64
    }

    /// Bytes of the `.gcz` consumed so far.
    pub fn position(&self) -> u64 {
        self.pos
    }

    /// The footer, once the last block has been read.
    pub fn footer(&self) -> Option<&Footer> {
        self.footer.as_ref()
    }

    /// Decodes the next block; `Ok(None)` after the last one, once the index,
    /// footer and whole-content checksum have been checked.
    pub fn next_block(&mut self) -> Result<Option<Block>> {
        let Some(raw) = self.next_raw()? else {
            return Ok(None);
        };
        let data = raw.decode(&self.limits)?;
        self.hasher.update(&data);
        let stored_size = raw.stored.len() as u64;
        // The next block is read into the same buffer.
        self.spare = raw.stored;
        Ok(Some(Block {
            header: raw.header,
            offset: raw.offset,
            stored_size,
            data,
        }))
    }

    /// Reads the next block without decoding it; `Ok(None)` after the last
    /// one, once the index and footer have been checked.
    fn next_raw(&mut self) -> Result<Option<StoredBlock>> {
        if self.footer.is_some() {
            return Ok(None);
        }
        let n = self.seen.len() as u64;
        let place = Place::Block {
            n,
            offset: self.pos,
        };
        let mut tag = [0u8; 4];
        read_exact_or(&mut self.r, &mut tag, place)?;
        if tag == INDEX_MAGIC {
            self.finish_index()?;
            return Ok(None);
        }
        if tag != BLOCK_MAGIC {
            return Err(Error::corrupt(place, "block magic missing"));
        }
        let mut stored = std::mem::take(&mut self.spare);
        let raw = read_raw_block(&mut self.r, &mut stored, n, self.pos, &self.limits)?;
        let (h, payload_len) = (raw.header, raw.payload.len());
        // `stored` holds exactly the block, which ends with the payload and
        // the CRC.
        let end = stored.len() - 4;
        let payload = end - payload_len..end;
        if h.decoded_offset != self.decoded || h.first_line != self.lines {
            return Err(Error::corrupt(
                place,
                "block position does not follow the previous block",
            ));
        }
        self.decoded += h.decoded_size;
        self.lines += h.lines;
        self.seen.push(h.index_entry(self.pos));
        let b = StoredBlock {
            header: h,
            stored,
            payload,
            offset: self.pos,
        };
        self.pos += b.stored.len() as u64;
        Ok(Some(b))
    }

    fn finish_index(&mut self) -> Result<()> {
        let offset = self.pos;
        let place = Place::Index { offset };
        let mut c = [0u8; 4];
        read_exact_or(&mut self.r, &mut c, place)?;
        let count = u64::from(u32::from_le_bytes(c));
        if count != self.seen.len() as u64 {
            return Err(Error::corrupt(
                place,
                format!("index lists {count} blocks, file has {}", self.seen.len()),
            ));
        }
        let mut b = Vec::with_capacity(12 + self.seen.len() * INDEX_ENTRY_LEN);
        b.extend_from_slice(&INDEX_MAGIC);
        b.extend_from_slice(&c);
        read_append(
            &mut self.r,
            &mut b,
            count * INDEX_ENTRY_LEN as u64 + 4,
            place,
        )?;
        let entries = parse_index(&b, offset, &self.limits)?;
        for (i, (a, s)) in entries.iter().zip(&self.seen).enumerate() {
            if !a.same(s) {
                return Err(Error::corrupt(
                    place,
                    format!("entry {i} does not match block {i}"),
                ));
            }
        }
        self.pos += b.len() as u64;
        let mut fb = [0u8; FOOTER_LEN];
        read_exact_or(&mut self.r, &mut fb, Place::Footer)?;
        let f = Footer::parse(&fb)?;
        if f.index_offset != offset || u64::from(f.blocks) != count {
            return Err(Error::corrupt(
                Place::Footer,
                "footer does not point at the index",
            ));
        }
        if f.original_size != self.decoded
            || (self.header.original_size != SIZE_UNKNOWN
                && self.header.original_size != self.decoded)
        {
            return Err(Error::corrupt(
                Place::Footer,
                format!(
                    "original size {} differs from the {} bytes decoded",
                    f.original_size, self.decoded
                ),
            ));
        }
        if !self.defer_content && f.content_xxh3 != self.hasher.digest() {
            return Err(Error::ContentChecksum);
        }
        self.pos += FOOTER_LEN as u64;
        let mut extra = [0u8; 1];
        loop {
            match self.r.read(&mut extra) {
                Ok(0) => break,
                Ok(_) => {
                    return Err(Error::corrupt(
                        Place::Footer,
                        "bytes follow the end of the .gcz file",
                    ))
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
        self.footer = Some(f);
        Ok(())
    }
}

/// What a decode produced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DecodeStats {
    pub original_size: u64,
    pub blocks: u64,
}

/// Decodes a whole `.gcz` stream from `r` to `w`, one block at a time.
/// `progress` gets the number of `.gcz` bytes consumed so far.
pub fn decode_to<R: Read, W: Write>(
    r: R,
    mut w: W,
    limits: &Limits,
    mut progress: impl FnMut(u64),
) -> Result<DecodeStats> {
    let mut rd = Reader::new(r, *limits)?;
    let mut st = DecodeStats::default();
    while let Some(b) = rd.next_block()? {
        w.write_all(&b.data)?;
        st.original_size += b.data.len() as u64;
        st.blocks += 1;
        progress(rd.position());
    }
    w.flush()?;
    Ok(st)
}

/// Decoded bytes gathered per thread before [`decode_to_threads`] starts
/// its threads (small blocks are decoded several to a thread).
const BATCH_BYTES: u64 = 1 << 20;
/// Blocks gathered at most per batch.
const MAX_BATCH: usize = 1024;

/// [`decode_to`] with up to `threads` blocks decoded at once: one thread
/// reads and checks the blocks in order, the others decode them, and they
/// are written in order (the same output and the same checks; memory about
/// `threads` blocks).
pub fn decode_to_threads<R: Read, W: Write>(
    r: R,
    mut w: W,
    limits: &Limits,
    threads: usize,
    mut progress: impl FnMut(u64),
) -> Result<DecodeStats> {
    if threads <= 1 {
        return decode_to(r, w, limits, progress);
    }
    let mut rd = Reader::new(r, *limits)?;
    rd.defer_content = true;
    let mut hasher = Xxh3::new();
    let mut st = DecodeStats::default();
    loop {
        let mut batch: Vec<StoredBlock> = Vec::with_capacity(threads);
        // A block that cannot be read is reported after the blocks before
        // it, as the sequential decoder would.
        let mut read_err = None;
        // At least one block a thread, and small blocks (the embedded
        // profile's 8 KiB) gathered up to BATCH_BYTES a thread, so that
        // starting the threads does not cost more than it saves. Memory:
        // `threads` blocks, or `threads` MiB and one block.
        let mut bytes = 0u64;
        while batch.len() < threads
            || (bytes < (threads as u64).saturating_mul(BATCH_BYTES) && batch.len() < MAX_BATCH)
        {
            match rd.next_raw() {
                Ok(Some(b)) => {
                    // Stored bytes count too: a file may claim small
                    // decoded sizes for large payloads.
                    let held = b.header.decoded_size.max(b.payload().len() as u64);
                    bytes = bytes.saturating_add(held);
                    batch.push(b);
                }
                Ok(None) => break,
                Err(e) => {
                    read_err = Some(e);
                    break;
                }
            }
        }
        if batch.is_empty() {
            match read_err {
                Some(e) => return Err(e),
                None => break,
            }
        }
        // Each thread takes the next block not yet taken.
        let decoded = crate::par::map_in_order(&batch, threads, |b| b.decode(limits));
        for data in decoded {
            let data = data?;
            hasher.update(&data);
            w.write_all(&data)?;
            st.original_size += data.len() as u64;
            st.blocks += 1;
        }
        progress(rd.position());
        if let Some(e) = read_err {
            return Err(e);
        }
    }
    match rd.footer() {
        Some(f) if f.content_xxh3 == hasher.digest() => {}
        _ => return Err(Error::ContentChecksum),
    }
    w.flush()?;
    Ok(st)
}

/// Decodes a whole `.gcz` held in memory.
pub fn decode(gcz: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    decode_to(gcz, &mut out, &Limits::DEFAULT, |_| {})?;
    Ok(out)
}

/// Header, footer and index of a `.gcz` held in memory (for random access).
#[derive(Debug, Clone)]
pub struct FileIndex {
    pub header: FileHeader,
    pub footer: Footer,
    pub blocks: Vec<IndexEntry>,
}

/// Reads header, footer and index from the ends of `gcz` without touching
/// the blocks: gcz-core's checks ([`GczFile::open`]: header, footer, index
/// position, size, count and CRC32).
pub fn read_index(gcz: &[u8], limits: &Limits) -> Result<FileIndex> {
    let f = GczFile::open(gcz, *limits)?;
    let blocks = (0..f.block_count()).filter_map(|i| f.entry(i)).collect();
    let GczFile { header, footer, .. } = f;
    Ok(FileIndex {
        header,
        footer,
        blocks,
    })
}

/// Reads and checks the header (not the payload) of block `n` stored at `offset`.
pub fn read_block_header(
    gcz: &[u8],
    n: u64,
    offset: u64,
    limits: &Limits,
) -> Result<(BlockHeader, u64)> {
    let b = block_at(gcz, n, offset, limits)?;
    Ok((b.header, b.stored_size))
}

/// Block `n` stored at `offset` of a `.gcz` in memory, checked by
/// gcz-core's block framing ([`RawBlock::parse`]) but not decoded.
fn block_at<'a>(gcz: &'a [u8], n: u64, offset: u64, limits: &Limits) -> Result<RawBlock<'a>> {
    let place = Place::Block { n, offset };
    let start = usize::try_from(offset).map_err(|_| Error::Truncated { place })?;
    let s = gcz.get(start..).ok_or(Error::Truncated { place })?;
    Ok(RawBlock::parse(s, n, offset, limits)?)
}

/// Decodes block `n` stored at `offset` (from the index) of a `.gcz` in memory.
pub fn decode_block_at(gcz: &[u8], n: u64, offset: u64, limits: &Limits) -> Result<Block> {
    let b = block_at(gcz, n, offset, limits)?;
    let data = decode_payload(&b.header, b.payload, b.place, limits)?;
    Ok(Block {
        header: b.header,
        offset,
        stored_size: b.stored_size,
        data,
    })
}

/// The outcome of [`salvage`].
#[derive(Debug, Clone, Default)]
pub struct SalvageReport {
    /// Blocks written.
    pub intact: u64,
    /// Bytes written.
    pub written: u64,
    /// Damaged places: (decoded byte range lost, error text).
    pub lost: Vec<(u64, u64, String)>,
}

/// Writes every intact block of a damaged `.gcz` to `w`, in order, skipping
/// the damaged ones (found by scanning for block magics, so it works without
/// a usable index or header).
pub fn salvage<W: Write>(gcz: &[u8], mut w: W, limits: &Limits) -> Result<SalvageReport> {
    let mut rep = SalvageReport::default();
    let mut expect_decoded = 0u64;
    let mut pos = 0usize;
    let mut first_err: Option<String> = None;
    let finder = memchr::memmem::Finder::new(&BLOCK_MAGIC);
    while let Some(i) = finder.find(&gcz[pos..]) {
        let off = (pos + i) as u64;
        // The block number is unknown while scanning: take the header's own.
        let n = peek_block_number(&gcz[pos + i + 4..]).unwrap_or(u64::MAX);
        let attempt = block_at(gcz, n, off, limits).and_then(|b| {
            let d = decode_payload(&b.header, b.payload, b.place, limits)?;
            Ok((b.header, d, b.stored_size))
        });
        match attempt {
            Ok((h, data, stored)) if h.decoded_offset >= expect_decoded => {
                if h.decoded_offset > expect_decoded {
                    rep.lost.push((
                        expect_decoded,
                        h.decoded_offset,
                        first_err.take().unwrap_or_else(|| "block missing".into()),
                    ));
                }
                w.write_all(&data)?;
                rep.intact += 1;
                rep.written += data.len() as u64;
                expect_decoded = h.decoded_offset + h.decoded_size;
                pos += i + stored as usize;
                first_err = None;
            }
            Ok(_) => pos += i + 4,
            Err(e) => {
                if first_err.is_none() {
                    first_err = Some(e.to_string());
                }
                pos += i + 4;
            }
        }
    }
    let total = read_index(gcz, limits)
        .map(|ix| ix.footer.original_size)
        .ok();
    match total {
        Some(t) if t > expect_decoded => rep.lost.push((
            expect_decoded,
            t,
            first_err.unwrap_or_else(|| "block missing".into()),
        )),
        None if first_err.is_some() || rep.intact == 0 => rep.lost.push((
            expect_decoded,
            u64::MAX,
            first_err.unwrap_or_else(|| "index and footer unreadable".into()),
        )),
        _ => {}
    }
    w.flush()?;
    Ok(rep)
}

fn peek_block_number(after_magic: &[u8]) -> Option<u64> {
    let h = after_magic.get(4..)?;
    let mut c = crate::bytes::Cursor::new(h, Place::Header);
    c.varint().ok()
}
