//! The one decode engine: a `.gcz` read front to back, every check in one
//! place.
//!
//! Three things make a reader of `.gcz` files, and each exists once, here:
//!
//! * [`SeqRead`]: where the bytes come from, front to back (an `io::Read`
//!   stream through the std adapters of `gcz-codec`, a slice, a UART). Its
//!   random-access counterpart is [`crate::ReadAt`].
//! * [`BlockDecoder`]: how a checked block's streams become its bytes.
//!   [`CoreDecoder`] decodes what the core knows (model 0 with a stored
//!   stream, model 3); `gcz-codec` supplies one for every model.
//! * [`Sequencer`]: the whole-file checks of FORMAT.md sections 3-5 for a
//!   reader going front to back: block numbers consecutive, each block at
//!   the decoded offset and line where the one before ended, the index
//!   listing exactly those blocks (count, entries, CRC32), the footer
//!   pointing at the index, the original size in header and footer, the
//!   whole-content xxh3, and nothing after the footer.
//!
//! [`Blocks`] ties them together: it reads block after block from a
//! [`SeqRead`] with [`read_stored_block`] (each length checked against the
//! [`Limits`] before it is read), checks it (CRC32, number, position),
//! decodes it with its [`BlockDecoder`] (size and xxh3 checked) and, at the
//! index, runs the sequencer's end checks. A reader that seeks (gcz-stream)
//! restarts it at a block the index names ([`Blocks::restart_at`]); from
//! there on the blocks are checked as they follow each other, and the
//! whole-file checks, which need every block, are not made.
//!
//! ```
//! use gcz_core::engine::{Blocks, CoreDecoder};
//! use gcz_core::Limits;
//!
//! # fn file() -> Vec<u8> { gcz_core::engine::tests::verbatim_file(&[b"G28\n", b"G1 X1\n"]) }
//! let gcz: Vec<u8> = file(); // a .gcz of model 0 and model 3 blocks
//! let mut blocks = Blocks::open(&gcz[..], CoreDecoder::new(), Limits::DEFAULT)?;
//! let mut out = Vec::new();
//! while let Some(h) = blocks.next_block(&mut out)? {
//!     assert!(h.decoded_offset + h.decoded_size == out.len() as u64);
//! }
//! // The index, the footer and the whole-content xxh3 were checked.
//! assert_eq!(out, b"G28\nG1 X1\n");
//! # Ok::<(), gcz_core::Error>(())
//! ```

use alloc::boxed::Box;
use alloc::vec::Vec;
use core::ops::Range;

use xxhash_rust::xxh3::Xxh3;

use crate::compact::{BlockReader, Model};
use crate::container::{
    BlockHeader, FileHeader, Footer, IndexEntry, BLOCK_MAGIC, FOOTER_LEN, HEADER_LEN,
    INDEX_ENTRY_LEN, INDEX_MAGIC, SIZE_UNKNOWN,
};
use crate::file::RawBlock;
use crate::{Error, Limits, Place, Result};

/// Why a [`SeqRead`] read stopped short.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadStop {
    /// The input ended first (a truncated file).
    End,
    /// Reading failed (the adapter keeps the cause, e.g. an `io::Error`).
    Failed,
}

/// Bytes read front to back.
pub trait SeqRead {
    /// Fills `buf` exactly.
    fn read_exact(&mut self, buf: &mut [u8]) -> core::result::Result<(), ReadStop>;
    /// Reads at most `buf.len()` bytes; 0 only at the end of the input.
    fn read_some(&mut self, buf: &mut [u8]) -> core::result::Result<usize, ReadStop>;
}

impl SeqRead for &[u8] {
    fn read_exact(&mut self, buf: &mut [u8]) -> core::result::Result<(), ReadStop> {
        if self.len() < buf.len() {
            *self = &self[self.len()..];
            return Err(ReadStop::End);
        }
        let (a, b) = self.split_at(buf.len());
        buf.copy_from_slice(a);
        *self = b;
        Ok(())
    }

    fn read_some(&mut self, buf: &mut [u8]) -> core::result::Result<usize, ReadStop> {
        let n = self.len().min(buf.len());
        let (a, b) = self.split_at(n);
        buf[..n].copy_from_slice(a);
        *self = b;
        Ok(n)
    }
}

impl<S: SeqRead + ?Sized> SeqRead for &mut S {
    fn read_exact(&mut self, buf: &mut [u8]) -> core::result::Result<(), ReadStop> {
        (**self).read_exact(buf)
    }
    fn read_some(&mut self, buf: &mut [u8]) -> core::result::Result<usize, ReadStop> {
        (**self).read_some(buf)
    }
}

/// The error of a short read at `place`.
pub fn stop_error(stop: ReadStop, place: Place) -> Error {
    match stop {
        ReadStop::End => Error::Truncated { place },
        ReadStop::Failed => Error::Read { place },
    }
}

fn read_exact_at<S: SeqRead>(src: &mut S, buf: &mut [u8], place: Place) -> Result<()> {
    src.read_exact(buf).map_err(|s| stop_error(s, place))
}

/// Appends `n` bytes from `src` to `v`, growing it as the bytes arrive (in
/// steps of at most 1 MiB), so that a length field of a short or damaged
/// file cannot make the reader allocate the claimed size up front.
fn read_append<S: SeqRead>(src: &mut S, v: &mut Vec<u8>, mut n: u64, place: Place) -> Result<()> {
    const STEP: u64 = 1 << 20;
    while n > 0 {
        let k = n.min(STEP) as usize;
        let at = v.len();
        v.resize(at + k, 0);
        if let Err(s) = src.read_exact(&mut v[at..]) {
            v.truncate(at);
            return Err(stop_error(s, place));
        }
        n -= k as u64;
    }
    Ok(())
}

/// Reads the 4-byte tag at the start of a block or the index.
fn read_tag<S: SeqRead>(src: &mut S, place: Place) -> Result<[u8; 4]> {
    let mut tag = [0u8; 4];
    read_exact_at(src, &mut tag, place)?;
    Ok(tag)
}

/// Reads block `n`, stored at `offset`, whose 4-byte magic `src` has just
/// yielded: the whole stored block (magic to CRC) into `buf` (cleared
/// first), read as its lengths become known (each checked against `limits`
/// before it is read), then checked by [`RawBlock::parse`] (header, limits,
/// CRC32, number).
pub fn read_stored_block<'b, S: SeqRead>(
    src: &mut S,
    buf: &'b mut Vec<u8>,
    n: u64,
    offset: u64,
    limits: &Limits,
) -> Result<RawBlock<'b>> {
    let place = Place::Block { n, offset };
    buf.clear();
    buf.extend_from_slice(&BLOCK_MAGIC);
    read_append(src, buf, 4, place)?;
    let hlen = RawBlock::header_len(buf, place, limits)?;
    read_append(src, buf, hlen as u64, place)?;
    // The header is parsed before the CRC check only to learn the payload
    // size (bounded by the limits); `RawBlock::parse` checks it again with
    // the CRC over header and payload.
    let plen = BlockHeader::parse(&buf[8..], place, limits)?.payload_len();
    read_append(src, buf, plen.saturating_add(4), place)?;
    RawBlock::parse(buf, n, offset, limits)
}

/// Reads and checks the file header at the start of `src` (fewer than 32
/// bytes in a short input: [`FileHeader::parse`] tells a truncated header
/// from one that is not a `.gcz`).
///
/// The skeleton section of a bgcode file (version 3, FORMAT.md section 10)
/// is read past, so that `src` stands at block 0: readers of the G-code
/// text need nothing else ([`read_file_header_and_skeleton`] keeps it).
pub fn read_file_header<S: SeqRead>(src: &mut S) -> Result<FileHeader> {
    let h = read_header_only(src)?;
    let mut rest = u64::from(h.skeleton_len);
    let mut buf = [0u8; 256];
    while rest > 0 {
        let n = rest.min(buf.len() as u64) as usize;
        read_exact_at(src, &mut buf[..n], Place::Header)?;
        rest -= n as u64;
    }
    Ok(h)
}

/// [`read_file_header`], keeping the skeleton section's bytes (empty
/// unless version 3); its length is checked against the limits' stored
/// block size first.
pub fn read_file_header_and_skeleton<S: SeqRead>(
    src: &mut S,
    limits: &Limits,
) -> Result<(FileHeader, Vec<u8>)> {
    let h = read_header_only(src)?;
    if u64::from(h.skeleton_len) > limits.max_block_stored {
        return Err(Error::corrupt(
            Place::Header,
            "bgcode skeleton section over the limit",
        ));
    }
    let mut v = Vec::new();
    read_append(src, &mut v, u64::from(h.skeleton_len), Place::Header)?;
    Ok((h, v))
}

fn read_header_only<S: SeqRead>(src: &mut S) -> Result<FileHeader> {
    let mut b = [0u8; HEADER_LEN];
    let mut got = 0;
    while got < HEADER_LEN {
        match src.read_some(&mut b[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(s) => return Err(stop_error(s, Place::Header)),
        }
    }
    FileHeader::parse(&b[..got])
}

/// The whole-file checks of a front-to-back reader (see the module doc).
/// It does no I/O but at the end ([`Sequencer::finish`]); the reader tells
/// it what it read.
#[derive(Clone)]
pub struct Sequencer {
    header_size: u64,
    next_n: u64,
    offset: u64,
    decoded: u64,
    lines: u64,
    /// Read from block 0 on: the index and footer checks apply.
    whole: bool,
    /// xxh3 of the index entries the blocks imply.
    entries: Xxh3,
    /// xxh3 of the decoded content, unless the reader checks it itself.
    content: Option<Xxh3>,
    /// Where the index is and how many blocks it lists, when known.
    index: Option<(u64, u64)>,
}

impl Sequencer {
    /// Before block 0, just after the file header.
    pub fn new(header: &FileHeader) -> Self {
        Sequencer {
            header_size: header.original_size,
            next_n: 0,
            offset: header.blocks_offset(),
            decoded: 0,
            lines: 0,
            whole: true,
            entries: Xxh3::new(),
            content: Some(Xxh3::new()),
            index: None,
        }
    }

    /// Before block `n`, which the index entry `e` describes (a reader that
    /// sought there): the blocks from there on are checked as they follow
    /// each other; the whole-file checks are not made.
    pub fn resume(header: &FileHeader, n: u64, e: &IndexEntry) -> Self {
        Sequencer {
            header_size: header.original_size,
            next_n: n,
            offset: e.block_offset,
            decoded: e.decoded_offset,
            lines: e.first_line,
            whole: false,
            entries: Xxh3::new(),
            content: None,
            index: None,
        }
    }

    /// Tells where the index is and how many blocks it lists (a reader
    /// that read it at open): the blocks must end there.
    pub fn expect_index(&mut self, index_offset: u64, count: u64) {
        self.index = Some((index_offset, count));
    }

    /// The reader checks the whole-content xxh3 itself (it decodes blocks
    /// elsewhere, e.g. on other threads): [`Sequencer::content`] is not
    /// called and [`Sequencer::finish`] skips that check.
    pub fn defer_content(&mut self) {
        self.content = None;
    }

    /// True if the reader started at block 0 (the whole-file checks apply).
    pub fn is_whole(&self) -> bool {
        self.whole
    }

    /// The number of the next block.
    pub fn next_block(&self) -> u64 {
        self.next_n
    }

    /// File offset of the next block (or of the index).
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Decoded bytes of the blocks so far (the next block's decoded offset).
    pub fn decoded(&self) -> u64 {
        self.decoded
    }

    /// Line ends before the next block.
    pub fn lines(&self) -> u64 {
        self.lines
    }

    /// The place of the next block.
    pub fn place(&self) -> Place {
        Place::Block {
            n: self.next_n,
            offset: self.offset,
        }
    }

    /// Block `h` was read at [`Sequencer::offset`], `stored` bytes (magic to
    /// CRC), and its framing checked: checks that it follows the block
    /// before (its number was checked by [`RawBlock::parse`]), and moves on.
    pub fn block(&mut self, h: &BlockHeader, stored: u64) -> Result<()> {
        let place = self.place();
        if h.n != self.next_n {
            return Err(Error::corrupt(place, "block number differs from its place"));
        }
        if h.decoded_offset != self.decoded || h.first_line != self.lines {
            return Err(Error::corrupt(
                place,
                "block position does not follow the previous block",
            ));
        }
        if let Some((io, count)) = self.index {
            if self.next_n >= count || self.offset >= io {
                return Err(Error::corrupt(place, "the index lists fewer blocks"));
            }
        }
        if self.whole {
            self.entries.update(&h.index_entry(self.offset).to_bytes());
        }
        self.next_n += 1;
        self.offset = self.offset.saturating_add(stored);
        self.decoded = self.decoded.saturating_add(h.decoded_size);
        self.lines = self.lines.saturating_add(h.lines);
        Ok(())
    }

    /// Decoded bytes of the blocks, in order, for the whole-content xxh3.
    pub fn content(&mut self, bytes: &[u8]) {
        if let Some(h) = self.content.as_mut() {
            h.update(bytes);
        }
    }

    /// At the index, whose magic `src` has just yielded at
    /// [`Sequencer::offset`]. A reader that started at block 0 reads the
    /// index and footer from `src` and checks them against the blocks (and
    /// that nothing follows); returns the footer. A reader that sought
    /// checks only that the blocks end where the index is.
    pub fn finish<S: SeqRead>(&mut self, src: &mut S) -> Result<Option<Footer>> {
        let offset = self.offset;
        let place = Place::Index { offset };
        if let Some((io, count)) = self.index {
            if offset != io || self.next_n != count {
                return Err(Error::corrupt(
                    place,
                    "the blocks end before the index says",
                ));
            }
        }
        if !self.whole {
            return Ok(None);
        }
        let mut crc = crate::crc::Hasher::new();
        crc.update(&INDEX_MAGIC);
        let mut c = [0u8; 4];
        read_exact_at(src, &mut c, place)?;
        crc.update(&c);
        let count = u64::from(u32::from_le_bytes(c));
        if count != self.next_n {
            return Err(Error::corrupt(
                place,
                "the index lists another number of blocks than the file has",
            ));
        }
        let mut eh = Xxh3::new();
        let mut e = [0u8; INDEX_ENTRY_LEN];
        for _ in 0..count {
            read_exact_at(src, &mut e, place)?;
            crc.update(&e);
            eh.update(&e);
        }
        read_exact_at(src, &mut c, place)?;
        if crc.finalize() != u32::from_le_bytes(c) {
            return Err(Error::Checksum {
                place,
                what: "index CRC32",
            });
        }
        if eh.digest() != self.entries.digest() {
            return Err(Error::corrupt(
                place,
                "index entries do not match the blocks",
            ));
        }
        let mut fb = [0u8; FOOTER_LEN];
        read_exact_at(src, &mut fb, Place::Footer)?;
        let f = Footer::parse(&fb)?;
        if f.index_offset != offset || u64::from(f.blocks) != count {
            return Err(Error::corrupt(
                Place::Footer,
                "footer does not point at the index",
            ));
        }
        if f.original_size != self.decoded
            || (self.header_size != SIZE_UNKNOWN && self.header_size != self.decoded)
        {
            return Err(Error::corrupt(
                Place::Footer,
                "original size differs from the bytes decoded",
            ));
        }
        if let Some(h) = self.content.take() {
            if h.digest() != f.content_xxh3 {
                return Err(Error::ContentChecksum);
            }
        }
        let mut extra = [0u8; 1];
        match src.read_some(&mut extra) {
            Ok(0) => {}
            Ok(_) => {
                return Err(Error::corrupt(
                    Place::Footer,
                    "bytes follow the end of the .gcz file",
                ))
            }
            Err(s) => return Err(stop_error(s, Place::Footer)),
        }
        Ok(Some(f))
    }
}

/// How a checked block's payload becomes its bytes.
pub trait BlockDecoder {
    /// The decoder's error; the engine's own errors convert into it.
    type Error: From<Error>;

    /// Appends block `h`'s decoded bytes (from `payload`, its stored
    /// streams) to `out`, checking that they are `h.decoded_size` bytes
    /// with xxh3 `h.xxh3`. Errors name `place`.
    fn decode(
        &mut self,
        h: &BlockHeader,
        payload: &[u8],
        place: Place,
        out: &mut Vec<u8>,
    ) -> core::result::Result<(), Self::Error>;
}

/// The blocks the core decodes: model 0 with a stored stream, and model 3
/// (the embedded profile); anything else is [`Error::Unsupported`].
pub struct CoreDecoder {
    model: Box<Model>,
}

impl CoreDecoder {
    /// A decoder with its model-3 tables ([`Model::HEAP_BYTES`]) on the heap.
    pub fn new() -> Self {
        CoreDecoder {
            model: Box::new(Model::new()),
        }
    }
}

impl Default for CoreDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl BlockDecoder for CoreDecoder {
    type Error = Error;

    fn decode(
        &mut self,
        h: &BlockHeader,
        payload: &[u8],
        place: Place,
        out: &mut Vec<u8>,
    ) -> Result<()> {
        let size = usize::try_from(h.decoded_size)
            .map_err(|_| Error::corrupt(place, "block size out of range"))?;
        let start = out.len();
        out.resize(start + size, 0);
        let mut r = BlockReader::open(&mut self.model, h, payload, place)?;
        let mut at = start;
        loop {
            let n = r.read(&mut out[at..])?;
            if n == 0 {
                break;
            }
            at += n;
        }
        if at != out.len() {
            out.truncate(start);
            return Err(Error::corrupt(place, "block ends before its decoded size"));
        }
        Ok(())
    }
}

/// A stored block read and checked by [`Blocks::next_stored`] but not
/// decoded: its bytes, magic to CRC.
#[derive(Debug, Clone)]
pub struct StoredBlock {
    /// The block header.
    pub header: BlockHeader,
    /// The stored block, magic to CRC.
    pub stored: Vec<u8>,
    /// Where the coded streams lie in `stored`.
    pub payload: Range<usize>,
    /// File offset of the block's magic.
    pub offset: u64,
}

impl StoredBlock {
    /// The coded streams (what the header's stream table describes).
    pub fn payload(&self) -> &[u8] {
        self.stored.get(self.payload.clone()).unwrap_or_default()
    }

    /// Where the block is, for errors.
    pub fn place(&self) -> Place {
        Place::Block {
            n: self.header.n,
            offset: self.offset,
        }
    }

    /// Decodes it with `dec`, appending to `out`, and checks its line count.
    pub fn decode<D: BlockDecoder>(
        &self,
        dec: &mut D,
        out: &mut Vec<u8>,
    ) -> core::result::Result<(), D::Error> {
        decode_checked(dec, &self.header, self.payload(), self.place(), out)
    }
}

/// `dec.decode` and the engine's own check of the result: the header's
/// line count (which line seeking relies on; the xxh3 covers the bytes,
/// not this field).
pub fn decode_checked<D: BlockDecoder>(
    dec: &mut D,
    h: &BlockHeader,
    payload: &[u8],
    place: Place,
    out: &mut Vec<u8>,
) -> core::result::Result<(), D::Error> {
    let start = out.len();
    dec.decode(h, payload, place, out)?;
    let got = out.len() - start;
    if got as u64 != h.decoded_size {
        return Err(
            Error::corrupt(place, "block decodes to another size than its header says").into(),
        );
    }
    if memchr::memchr_iter(b'\n', &out[start..]).count() as u64 != h.lines {
        return Err(Error::corrupt(place, "line count differs from the block's bytes").into());
    }
    Ok(())
}

/// A `.gcz` read front to back from a [`SeqRead`]: every block checked and
/// decoded in turn, the index and footer checked at the end (see the module
/// doc). Memory: one stored block and the caller's output.
pub struct Blocks<S, D> {
    src: S,
    dec: D,
    limits: Limits,
    header: FileHeader,
    seq: Sequencer,
    /// The buffer of the next stored block.
    spare: Vec<u8>,
    footer: Option<Footer>,
    at_end: bool,
}

impl<S: SeqRead, D: BlockDecoder> Blocks<S, D> {
    /// Reads and checks the file header; the next block is block 0.
    pub fn open(mut src: S, dec: D, limits: Limits) -> core::result::Result<Self, D::Error> {
        let header = read_file_header(&mut src)?;
        Ok(Self::with_header(src, dec, limits, header))
    }

    /// A reader whose file header was read and checked already; `src`
    /// stands at block 0.
    pub fn with_header(src: S, dec: D, limits: Limits, header: FileHeader) -> Self {
        Blocks {
            seq: Sequencer::new(&header),
            src,
            dec,
            limits,
            header,
            spare: Vec::new(),
            footer: None,
            at_end: false,
        }
    }

    /// The file header.
    pub fn header(&self) -> &FileHeader {
        &self.header
    }

    /// The limits blocks are checked against.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The footer, once the end was reached from block 0 on.
    pub fn footer(&self) -> Option<&Footer> {
        self.footer.as_ref()
    }

    /// The whole-file checks' state (where the next block is).
    pub fn sequencer(&self) -> &Sequencer {
        &self.seq
    }

    /// The whole-file checks' state, to tell it where the index is or to
    /// defer the content check.
    pub fn sequencer_mut(&mut self) -> &mut Sequencer {
        &mut self.seq
    }

    /// True after the index was reached.
    pub fn at_end(&self) -> bool {
        self.at_end
    }

    /// The byte source (to seek it; then [`Blocks::restart_at`]).
    pub fn source_mut(&mut self) -> &mut S {
        &mut self.src
    }

    /// The block decoder.
    pub fn decoder_mut(&mut self) -> &mut D {
        &mut self.dec
    }

    /// Gives back the byte source.
    pub fn into_source(self) -> S {
        self.src
    }

    /// Continues at block `n`, which index entry `e` describes; the caller
    /// has put the source at `e.block_offset`. The index's position and
    /// count, if known, stay expected.
    pub fn restart_at(&mut self, n: u64, e: &IndexEntry) {
        let index = self.seq.index;
        self.seq = Sequencer::resume(&self.header, n, e);
        self.seq.index = index;
        self.footer = None;
        self.at_end = false;
    }

    /// Reads and checks the next stored block without decoding it (the
    /// caller decodes it, and hashes the content or defers that check);
    /// `Ok(None)` at the index, after the end checks.
    pub fn next_stored(&mut self) -> core::result::Result<Option<StoredBlock>, D::Error> {
        if self.at_end {
            return Ok(None);
        }
        let place = self.seq.place();
        let tag = read_tag(&mut self.src, place)?;
        if tag == INDEX_MAGIC {
            self.footer = self.seq.finish(&mut self.src)?;
            self.at_end = true;
            return Ok(None);
        }
        if tag != BLOCK_MAGIC {
            return Err(Error::corrupt(place, "block magic missing").into());
        }
        let (n, offset) = (self.seq.next_block(), self.seq.offset());
        let mut stored = core::mem::take(&mut self.spare);
        let raw = read_stored_block(&mut self.src, &mut stored, n, offset, &self.limits)?;
        let (header, plen, size) = (raw.header, raw.payload.len(), raw.stored_size);
        self.seq.block(&header, size)?;
        let end = stored.len() - 4;
        Ok(Some(StoredBlock {
            header,
            stored,
            payload: end - plen..end,
            offset,
        }))
    }

    /// Hands a block's buffer back for the next read.
    pub fn recycle(&mut self, b: StoredBlock) {
        if b.stored.capacity() <= (1 << 20) || b.stored.capacity() <= 2 * b.stored.len() {
            self.spare = b.stored;
        }
    }

    /// Reads, checks and decodes the next block, appending its bytes to
    /// `out`; returns its header, or `Ok(None)` at the index, after the end
    /// checks.
    pub fn next_block(
        &mut self,
        out: &mut Vec<u8>,
    ) -> core::result::Result<Option<BlockHeader>, D::Error> {
        let Some(b) = self.next_stored()? else {
            return Ok(None);
        };
        let start = out.len();
        b.decode(&mut self.dec, out)?;
        self.seq.content(&out[start..]);
        let h = b.header.clone();
        self.recycle(b);
        Ok(Some(h))
    }
}

#[doc(hidden)]
pub mod tests {
    //! Test files built with the container writers (also used by the
    //! module's doc example; not part of the API).
    use super::*;
    use crate::container::{
        frame_block, index_bytes, Footer, StreamEntry, BLOCK_LAYER_START, VERSION,
    };
    use alloc::vec;

    /// The header of block `n` (layer `n`, starting it), `b` stored
    /// verbatim, at decoded offset `dec` after `line` line ends.
    pub fn verbatim_header(n: u64, b: &[u8], dec: u64, line: u64) -> BlockHeader {
        BlockHeader {
            n,
            decoded_offset: dec,
            decoded_size: b.len() as u64,
            first_line: line,
            lines: b.iter().filter(|&&c| c == b'\n').count() as u64,
            first_layer: n,
            first_z: f64::NAN,
            flags: BLOCK_LAYER_START,
            model: 0,
            streams: vec![StreamEntry {
                id: 0,
                coding: 0,
                raw_len: b.len() as u64,
                coded_len: b.len() as u64,
            }],
            xxh3: xxhash_rust::xxh3::xxh3_64(b),
        }
    }

    /// A `.gcz` of model-0 stored blocks, one per element of `blocks`.
    pub fn verbatim_file(blocks: &[&[u8]]) -> Vec<u8> {
        let h = FileHeader {
            version: VERSION,
            flags: 0,
            block_size: 4,
            original_size: blocks.iter().map(|b| b.len() as u64).sum(),
            skeleton_len: 0,
        };
        let mut out = h.to_bytes().to_vec();
        let (mut index, mut dec, mut lines) = (Vec::new(), 0u64, 0u64);
        let mut all = Vec::new();
        for (i, b) in blocks.iter().enumerate() {
            let bh = verbatim_header(i as u64, b, dec, lines);
            index.push(bh.index_entry(out.len() as u64));
            out.extend(frame_block(&bh.to_bytes(), &[b]));
            dec += b.len() as u64;
            lines += bh.lines;
            all.extend_from_slice(b);
        }
        let f = Footer {
            index_offset: out.len() as u64,
            original_size: dec,
            content_xxh3: xxhash_rust::xxh3::xxh3_64(&all),
            blocks: blocks.len() as u32,
        };
        out.extend(index_bytes(&index));
        out.extend(f.to_bytes());
        out
    }

    #[cfg(test)]
    fn decode_all(g: &[u8]) -> Result<Vec<u8>> {
        let mut b = Blocks::open(g, CoreDecoder::new(), Limits::DEFAULT)?;
        let mut out = Vec::new();
        while b.next_block(&mut out)?.is_some() {}
        assert!(b.footer().is_some());
        Ok(out)
    }

    #[test]
    fn reads_checks_and_reports_damage() {
        let g = verbatim_file(&[b"a\nbb\n", b"ccc\n", b"d"]);
        assert_eq!(decode_all(&g).unwrap(), b"a\nbb\nccc\nd");
        // Every truncation is an error, never a panic or a silent end.
        for cut in 0..g.len() {
            assert!(decode_all(&g[..cut]).is_err(), "cut at {cut}");
        }
        // A byte after the footer.
        let mut long = g.clone();
        long.push(0);
        let e = decode_all(&long).unwrap_err();
        assert_eq!(
            e,
            Error::corrupt(Place::Footer, "bytes follow the end of the .gcz file")
        );
        // Every single-bit flip is caught somewhere (CRC, xxh3, structure).
        for at in 0..g.len() {
            let mut bad = g.clone();
            bad[at] ^= 0x10;
            assert!(decode_all(&bad).is_err(), "flip at {at}");
        }
    }

    #[test]
    fn blocks_out_of_order_and_a_short_index_are_caught() {
        let g = verbatim_file(&[b"a\n", b"bb\n"]);
        let src = crate::GczSource::open(&g[..], Limits::DEFAULT).unwrap();
        let h = src.header.clone();
        let bh = |n: u64, dec: u64, line: u64| BlockHeader {
            n,
            decoded_offset: dec,
            decoded_size: 2,
            first_line: line,
            lines: 1,
            first_layer: 0,
            first_z: f64::NAN,
            flags: 0,
            model: 0,
            streams: vec![],
            xxh3: 0,
        };
        let mut s = Sequencer::new(&h);
        s.block(&bh(0, 0, 0), 30).unwrap();
        // Block 1 claiming the wrong decoded offset, or line, or number.
        assert!(s.clone().block(&bh(1, 3, 1), 30).is_err());
        assert!(s.clone().block(&bh(1, 2, 0), 30).is_err());
        assert!(s.clone().block(&bh(2, 2, 1), 30).is_err());
        s.block(&bh(1, 2, 1), 30).unwrap();
        assert_eq!((s.next_block(), s.decoded(), s.lines()), (2, 4, 2));
        // A sequencer told that the index lists one block refuses a second.
        let mut s = Sequencer::new(&h);
        s.expect_index(1000, 1);
        s.block(&bh(0, 0, 0), 30).unwrap();
        assert!(s.block(&bh(1, 2, 1), 30).is_err());
        // The index of a one-block file after two blocks: refused.
        let one = verbatim_file(&[b"a\n"]);
        let fo = Footer::parse(&one[one.len() - FOOTER_LEN..]).unwrap();
        let f2 = src.footer;
        let mut mixed = g[..f2.index_offset as usize].to_vec();
        mixed.extend_from_slice(&one[fo.index_offset as usize..]);
        assert!(decode_all(&mixed).is_err());
    }

    #[test]
    fn a_resumed_sequence_checks_only_what_follows() {
        let g = verbatim_file(&[b"a\n", b"bb\n", b"c"]);
        let src = crate::GczSource::open(&g[..], Limits::DEFAULT).unwrap();
        let (header, footer) = (src.header.clone(), src.footer);
        let mut src = src;
        let e = src.entry(1).unwrap();
        let mut rest = &g[e.block_offset as usize..];
        let mut b = Blocks::with_header(&mut rest, CoreDecoder::new(), Limits::DEFAULT, header);
        b.sequencer_mut()
            .expect_index(footer.index_offset, u64::from(footer.blocks));
        b.restart_at(1, &e);
        let mut out = Vec::new();
        while b.next_block(&mut out).unwrap().is_some() {}
        assert_eq!(out, b"bb\nc");
        assert!(b.footer().is_none(), "no whole-file checks after a seek");
    }
}
