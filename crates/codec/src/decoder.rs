//! The host decoder: the decode engine of `gcz-core`
//! ([`gcz_core::engine::Blocks`]: blocks read front to back from any
//! `io::Read`, every block and the whole file checked) with the block
//! decoder of every model ([`HostDecoder`]); memory stays bounded by one
//! block. Also: random access to blocks through the index, salvage of
//! intact blocks from a damaged file, and the summary `gcz info` prints.

use std::io::{self, Read, Write};

use xxhash_rust::xxh3::{xxh3_64, Xxh3};

use gcz_core::engine::{BlockDecoder, Blocks, ReadStop, SeqRead, StoredBlock};
use gcz_core::{GczFile, RawBlock};

use crate::container::{BlockHeader, FileHeader, Footer, IndexEntry, BLOCK_MAGIC};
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

/// gcz-core's byte source over an `io::Read`: the end of the input is a
/// truncated file, any other failure keeps its `io::Error` (which the
/// engine's error cannot carry) for [`IoRead::error`].
pub struct IoRead<R> {
    r: R,
    failed: Option<io::Error>,
}

impl<R: Read> IoRead<R> {
    /// Wraps a reader.
    pub fn new(r: R) -> Self {
        IoRead { r, failed: None }
    }

    /// The reader.
    pub fn get_mut(&mut self) -> &mut R {
        &mut self.r
    }

    /// Gives back the reader.
    pub fn into_inner(self) -> R {
        self.r
    }

    /// `e` with a failed read replaced by the `io::Error` behind it.
    pub fn error(&mut self, e: Error) -> Error {
        match e {
            Error::Format(gcz_core::Error::Read { place }) => match self.failed.take() {
                Some(io) => Error::Io(io),
                None => Error::Format(gcz_core::Error::Read { place }),
            },
            e => e,
        }
    }
}

impl<R: Read> SeqRead for IoRead<R> {
    fn read_exact(&mut self, buf: &mut [u8]) -> std::result::Result<(), ReadStop> {
        self.r.read_exact(buf).map_err(|e| {
            if e.kind() == io::ErrorKind::UnexpectedEof {
                ReadStop::End
            } else {
                self.failed = Some(e);
                ReadStop::Failed
            }
        })
    }

    fn read_some(&mut self, buf: &mut [u8]) -> std::result::Result<usize, ReadStop> {
        loop {
            match self.r.read(buf) {
                Ok(n) => return Ok(n),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => {
                    self.failed = Some(e);
                    return Err(ReadStop::Failed);
                }
            }
        }
    }
}

/// The block decoder of every model (FORMAT.md section 7) and stream
/// coding (section 4), for the engine.
#[derive(Debug, Clone, Copy)]
pub struct HostDecoder {
    /// Bounds on what a block may make the decoder allocate.
    pub limits: Limits,
}

impl BlockDecoder for HostDecoder {
    type Error = Error;

    fn decode(
        &mut self,
        h: &BlockHeader,
        payload: &[u8],
        place: Place,
        out: &mut Vec<u8>,
    ) -> Result<()> {
        let mut streams = Vec::with_capacity(h.streams.len());
        let mut at = 0usize;
        for s in &h.streams {
            let len = s.coded_len as usize;
            let coded = at
                .checked_add(len)
                .and_then(|end| payload.get(at..end))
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
                    &self.limits,
                )?,
            ));
        }
        let size = h.decoded_size as usize;
        let start = out.len();
        out.reserve(size);
        model::decode(h.model, &streams, size, place, &self.limits, out)?;
        let got = &out[start..];
        if got.len() != size {
            return Err(Error::corrupt(
                place,
                format!("decoded {} bytes, header says {size}", got.len()),
            ));
        }
        if xxh3_64(got) != h.xxh3 {
            return Err(gcz_core::Error::Checksum {
                place,
                what: "decoded-content xxh3",
            }
            .into());
        }
        Ok(())
    }
}

/// Decodes a block's payload into its original bytes, checking the block's
/// size, xxh3 and line count.
pub fn decode_payload(
    h: &BlockHeader,
    payload: &[u8],
    place: Place,
    limits: &Limits,
) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut d = HostDecoder { limits: *limits };
    gcz_core::engine::decode_checked(&mut d, h, payload, place, &mut out)?;
    Ok(out)
}

/// Sequential reader of a `.gcz` stream: the engine over an `io::Read`.
pub struct Reader<R: Read> {
    blocks: Blocks<IoRead<R>, HostDecoder>,
    /// The file header.
    pub header: FileHeader,
    /// A bgcode file's skeleton section (FORMAT.md section 10).
    pub section: Option<crate::bgcode::Section>,
}

impl<R: Read> Reader<R> {
    /// Reads and checks the file header.
    pub fn new(r: R, limits: Limits) -> Result<Self> {
        let mut src = IoRead::new(r);
        let (header, skeleton) = gcz_core::engine::read_file_header_and_skeleton(&mut src, &limits)
            .map_err(|e| src.error(e.into()))?;
        let section = if header.is_bgcode() {
            Some(crate::bgcode::parse_section(
                &skeleton,
                limits.max_block_stored,
            )?)
        } else {
            None
        };
        let blocks = Blocks::with_header(src, HostDecoder { limits }, limits, header.clone());
        Ok(Reader {
            blocks,
            header,
            section,
        })
    }

    /// Number of blocks read so far.
    pub fn blocks_read(&self) -> u64 {
        self.blocks.sequencer().next_block()
    }

    /// Bytes of the `.gcz` consumed so far (up to the index; the whole
    /// file once its end was checked).
    pub fn position(&self) -> u64 {
        match self.blocks.footer() {
            Some(f) => {
                f.index_offset
                    + 12
                    + u64::from(f.blocks) * crate::container::INDEX_ENTRY_LEN as u64
                    + crate::container::FOOTER_LEN as u64
            }
            None => self.blocks.sequencer().offset(),
        }
    }

    /// The footer, once the last block has been read.
    pub fn footer(&self) -> Option<&Footer> {
        self.blocks.footer()
    }

    /// Decodes the next block; `Ok(None)` after the last one, once the index,
    /// footer and whole-content checksum have been checked.
    pub fn next_block(&mut self) -> Result<Option<Block>> {
        let Some(b) = self.next_stored()? else {
            return Ok(None);
        };
        let mut data = Vec::new();
        let mut d = HostDecoder {
            limits: *self.blocks.limits(),
        };
        b.decode(&mut d, &mut data)?;
        self.blocks.sequencer_mut().content(&data);
        let block = Block {
            header: b.header.clone(),
            offset: b.offset,
            stored_size: b.stored.len() as u64,
            data,
        };
        self.blocks.recycle(b);
        Ok(Some(block))
    }

    /// Reads the next block without decoding it; `Ok(None)` after the last
    /// one, once the index and footer have been checked.
    fn next_stored(&mut self) -> Result<Option<StoredBlock>> {
        match self.blocks.next_stored() {
            Ok(b) => Ok(b),
            Err(e) => Err(self.blocks.source_mut().error(e)),
        }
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
///
/// A bgcode file (FORMAT.md section 10) decodes to the `.bgcode` it was
/// made from: its G-code text is held in memory and the file rebuilt from
/// the skeleton, then written. [`decode_text_to_threads`] gives the text.
pub fn decode_to<R: Read, W: Write>(
    r: R,
    w: W,
    limits: &Limits,
    progress: impl FnMut(u64),
) -> Result<DecodeStats> {
    decode_to_threads(r, w, limits, 1, progress)
}

fn text_to<R: Read, W: Write>(
    mut rd: Reader<R>,
    mut w: W,
    mut progress: impl FnMut(u64),
) -> Result<DecodeStats> {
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
    progress: impl FnMut(u64),
) -> Result<DecodeStats> {
    let mut rd = Reader::new(r, *limits)?;
    match rd.section.take() {
        None => text_threads(rd, w, limits, threads, progress),
        Some(sec) => {
            let mut text = Vec::new();
            text_threads(rd, &mut text, limits, threads, progress)?;
            let bgcode = sec.rebuild(&text)?;
            w.write_all(&bgcode)?;
            w.flush()?;
            Ok(DecodeStats {
                original_size: bgcode.len() as u64,
                blocks: sec.skeleton.blocks.len() as u64,
            })
        }
    }
}

/// The content as stored, with up to `threads` blocks decoded at once: for
/// a bgcode file its G-code text, with the section (to convert the text
/// with [`crate::bgcode::Section::to_ascii`]); for any other file what
/// [`decode_to_threads`] writes.
pub fn decode_text_to_threads<R: Read, W: Write>(
    r: R,
    w: W,
    limits: &Limits,
    threads: usize,
    progress: impl FnMut(u64),
) -> Result<(DecodeStats, Option<crate::bgcode::Section>)> {
    let mut rd = Reader::new(r, *limits)?;
    let sec = rd.section.take();
    Ok((text_threads(rd, w, limits, threads, progress)?, sec))
}

fn text_threads<R: Read, W: Write>(
    mut rd: Reader<R>,
    mut w: W,
    limits: &Limits,
    threads: usize,
    mut progress: impl FnMut(u64),
) -> Result<DecodeStats> {
    if threads <= 1 {
        return text_to(rd, w, progress);
    }
    // The blocks are decoded out of the engine: the content is hashed here.
    rd.blocks.sequencer_mut().defer_content();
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
            match rd.next_stored() {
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
        let decoded = crate::par::map_in_order(&batch, threads, |b| {
            let mut out = Vec::new();
            b.decode(&mut HostDecoder { limits: *limits }, &mut out)
                .map(|()| out)
        });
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
        _ => return Err(gcz_core::Error::ContentChecksum.into()),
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

/// The skeleton section of a bgcode file held in memory (`None` for any
/// other `.gcz`).
pub fn read_section(gcz: &[u8], limits: &Limits) -> Result<Option<crate::bgcode::Section>> {
    let mut src = IoRead::new(gcz);
    let (header, skeleton) = gcz_core::engine::read_file_header_and_skeleton(&mut src, limits)
        .map_err(|e| src.error(e.into()))?;
    if !header.is_bgcode() {
        return Ok(None);
    }
    crate::bgcode::parse_section(&skeleton, limits.max_block_stored).map(Some)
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
    let cut = gcz_core::Error::Truncated { place };
    let start = usize::try_from(offset).map_err(|_| cut.clone())?;
    let s = gcz.get(start..).ok_or(cut)?;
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
