//! The pull decoder: one decoded block in memory at a time, lines or bytes
//! handed out from it, the next block read and checked when it runs out.
//! With `R: Seek`, the index at the end of the file is checked once at open
//! and then looked up entry by entry (binary search, 48 bytes per lookup), so
//! seeking costs a few small reads plus one block decode.

use std::io::{self, BufRead, Read, Seek, SeekFrom};

use gcz_codec::container::{
    BlockHeader, FileHeader, IndexEntry, BLOCK_LAYER1, BLOCK_LAYER_START, BLOCK_MAGIC,
    BLOCK_MID_LINE, INDEX_ENTRY_LEN, INDEX_MAGIC, SIZE_UNKNOWN,
};
use gcz_codec::decoder::{HostDecoder, IoRead};
use gcz_codec::{Limits, Place};
use gcz_core::engine::{self, Blocks, SeqRead};
use gcz_core::{GczSource, ReadAt};

use crate::layers::{self, block_layers, exact_block_layers, expected_starts, BlockLayers};
use crate::{Error, Result};
use gcz_codec::layers::{mode_from_header_flags, LayerMode, LayerRule, Probe};

/// Longest line [`Decoder::next_line`] hands out by default (1 MiB; G-code
/// lines are short, the longest real ones are base64 thumbnail lines of ~80
/// bytes). `io::Read` has no line limit.
pub const DEFAULT_MAX_LINE: usize = 1 << 20;

/// Where the decoder stands: the next byte it will hand out. A firmware can
/// persist this (e.g. on power loss) and resume with
/// [`Decoder::seek_to_position`]; `offset` alone is Marlin's `sdpos` (resume
/// with [`Decoder::seek_to_offset`]), `block` + `offset_in_block` is Prusa
/// Buddy's scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Position {
    /// Block number (0-based).
    pub block: u64,
    /// Offset of the next byte inside the block's decoded bytes.
    pub offset_in_block: u64,
    /// Offset of the next byte in the decoded G-code (= the original file).
    pub offset: u64,
    /// 0-based number of the line holding the next byte (= number of `\n`
    /// before it).
    pub line: u64,
    /// Layer (FORMAT.md section 6) of the line holding the next byte.
    pub layer: u64,
}

/// The decoded block being handed out.
struct Cur {
    h: BlockHeader,
    /// File offset of the block's magic.
    offset: u64,
    data: Vec<u8>,
    pos: usize,
    // Lazy caches for `position()`.
    nl_upto: usize,
    nl_count: u64,
    layers: Option<BlockLayers>,
    /// Whether a marker line occurs before this block (known when the
    /// decoder read every block before it), and whether one occurs in it.
    markers_before: Option<bool>,
    has_marker: Option<bool>,
}

impl Cur {
    /// The position of the next byte, from the layer starts (`layers`,
    /// computed by the caller; without them, the block's first layer).
    fn position(&mut self) -> Position {
        let pos = self.pos;
        let line = self.h.first_line + self.newlines_before(pos);
        let layer = self
            .layers
            .as_ref()
            .map_or(self.h.first_layer, |l| l.layer_at(self.h.first_layer, pos));
        Position {
            block: self.h.n,
            offset_in_block: pos as u64,
            offset: self.h.decoded_offset + pos as u64,
            line,
            layer,
        }
    }

    fn newlines_before(&mut self, p: usize) -> u64 {
        if p < self.nl_upto {
            self.nl_upto = 0;
            self.nl_count = 0;
        }
        self.nl_count += memchr::memchr_iter(b'\n', &self.data[self.nl_upto..p]).count() as u64;
        self.nl_upto = p;
        self.nl_count
    }
}

#[derive(Debug, Clone, Copy)]
struct IndexInfo {
    index_offset: u64,
    count: u64,
    original_size: u64,
}

type SeekFn<R> = fn(&mut R, u64) -> io::Result<()>;

/// A pull-based `.gcz` decoder over any reader.
///
/// * [`Decoder::next_line`] hands out one G-code line at a time, **including
///   its `\n`** (and a `\r` before it); the last line of a file may lack the
///   `\n`. Concatenating the lines gives the original bytes exactly.
/// * `io::Read` and `io::BufRead` hand out the same bytes; `fill_buf` gives
///   the rest of the current block without a copy.
/// * Opened with [`Decoder::open_seekable`] (`R: Read + Seek`), it can seek
///   to a layer, a line, a byte offset or a saved [`Position`].
///
/// Every block is checked (CRC32 of the stored bytes, xxh3 of the decoded
/// bytes) before any of its bytes are handed out. When the file is read
/// from the start to the end without seeking, the index, the footer and the
/// whole-content xxh3 are checked too; a mismatch there surfaces as an error
/// from the call that reaches the end.
///
/// Memory: the current block and the next one while it is decoded (with
/// the codec's stream buffers), bounded by the block sizes the encoder chose
/// and by [`Limits`], whatever the file's size. Reading via a `BufReader` is
/// recommended for files (the decoder reads the block header in small pieces).
pub struct Decoder<R> {
    /// The decode engine: blocks read front to back from `R` and checked,
    /// the whole file checked when read from the start.
    blocks: Blocks<IoRead<R>, HostDecoder>,
    max_line: usize,
    seek: Option<SeekFn<R>>,
    index: Option<IndexInfo>,
    /// The reader does not stand where the engine's next block is (an index
    /// entry or another block was read since).
    r_moved: bool,
    cur: Option<Cur>,
    eof: bool,
    stopped: Option<u64>,
    /// The stored block of a look-up outside the sequence ([`Decoder::peek_block`]).
    scratch: Vec<u8>,
    line_buf: Vec<u8>,
    /// The layer rule the header names (FORMAT.md section 2).
    layer_mode: LayerMode,
    /// Z mode: the rule with where layer 1 starts, once known.
    z_rule: Option<LayerRule>,
    /// Z mode, sequential decoding: the probe over the blocks read so far
    /// from block 0 on, and the next block it expects.
    probe: Option<(Probe, u64)>,
}

/// A read error: the end of the file at `place` is a truncated file.
fn read_error(e: io::Error, place: Place) -> Error {
    if e.kind() == io::ErrorKind::UnexpectedEof {
        gcz_codec::Error::from(gcz_core::Error::Truncated { place }).into()
    } else {
        e.into()
    }
}

/// gcz-core's storage trait over a `Read + Seek` reader (for
/// `GczSource::open`): seeks only when a read does not follow the previous
/// one, and keeps the I/O error that `ReadAt` cannot carry.
struct ReaderAt<'a, R> {
    r: &'a mut R,
    len: u64,
    /// Where `r` stands, when known.
    pos: Option<u64>,
    error: &'a mut Option<io::Error>,
}

impl<R: Read + Seek> ReadAt for ReaderAt<'_, R> {
    fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> std::result::Result<(), ()> {
        let pos = self.pos.take();
        let res = if pos == Some(offset) {
            Ok(0)
        } else {
            self.r.seek(SeekFrom::Start(offset))
        }
        .and_then(|_| self.r.read_exact(buf));
        match res {
            Ok(()) => {
                self.pos = Some(offset + buf.len() as u64);
                Ok(())
            }
            Err(e) => {
                *self.error = Some(e);
                Err(())
            }
        }
    }

    fn size(&self) -> u64 {
        self.len
    }
}

fn corrupt(place: Place, what: impl Into<String>) -> Error {
    gcz_codec::Error::Corrupt {
        place,
        what: what.into(),
    }
    .into()
}

enum LineEnd {
    None,
    Block(usize, usize),
    Buf,
}

impl<R: Read> Decoder<R> {
    /// Opens a `.gcz` for sequential decoding; reads and checks the file header.
    pub fn open(r: R) -> Result<Self> {
        Self::with_limits(r, Limits::DEFAULT)
    }

    /// Like [`Decoder::open`] with explicit decoder limits.
    pub fn with_limits(r: R, limits: Limits) -> Result<Self> {
        let mut src = IoRead::new(r);
        let header =
            engine::read_file_header(&mut src).map_err(|e| Error::from(src.error(e.into())))?;
        let layer_mode = mode_from_header_flags(header.flags);
        Ok(Decoder {
            blocks: Blocks::with_header(src, HostDecoder { limits }, limits, header),
            max_line: DEFAULT_MAX_LINE,
            seek: None,
            index: None,
            r_moved: false,
            cur: None,
            eof: false,
            stopped: None,
            scratch: Vec::new(),
            line_buf: Vec::new(),
            layer_mode,
            z_rule: None,
            probe: (layer_mode == LayerMode::ZMoves).then(|| (Probe::new(), 0)),
        })
    }

    /// Sets the longest line [`Decoder::next_line`] accepts (default [`DEFAULT_MAX_LINE`]).
    pub fn set_max_line(&mut self, bytes: usize) {
        self.max_line = bytes.max(1);
    }

    /// The file header.
    pub fn header(&self) -> &FileHeader {
        self.blocks.header()
    }

    /// True if opened with [`Decoder::open_seekable`].
    pub fn is_seekable(&self) -> bool {
        self.index.is_some()
    }

    /// Number of blocks (seekable decoders only; the index says).
    pub fn block_count(&self) -> Option<u64> {
        self.index.map(|i| i.count)
    }

    /// Size of the decoded G-code, if known (from the footer when seekable,
    /// else from the file header unless the encoder streamed).
    pub fn original_size(&self) -> Option<u64> {
        match self.index {
            Some(i) => Some(i.original_size),
            None if self.header().original_size != SIZE_UNKNOWN => {
                Some(self.header().original_size)
            }
            None => None,
        }
    }

    /// Gives back the reader.
    pub fn into_inner(self) -> R {
        self.blocks.into_source().into_inner()
    }

    /// Moves the reader to file offset `to` (seekable decoders only); the
    /// caller sets `r_moved` / `file_pos` as the move requires.
    fn reseek(&mut self, to: u64) -> Result<()> {
        match self.seek {
            Some(f) => {
                f(self.blocks.source_mut().get_mut(), to)?;
                Ok(())
            }
            None => Err(io::Error::other("internal: seek on a sequential decoder").into()),
        }
    }

    /// `e` with a failed read replaced by the reader's `io::Error`.
    fn io_error(&mut self, e: gcz_codec::Error) -> Error {
        self.blocks.source_mut().error(e).into()
    }

    /// Reads the next block of the sequence into `cur`. `Ok(false)` at the
    /// index (end of the blocks), after the engine's end checks; `cur` then
    /// keeps the last block.
    fn read_block(&mut self) -> Result<bool> {
        if self.r_moved {
            self.reseek(self.blocks.sequencer().offset())?;
            self.r_moved = false;
        }
        let b = match self.blocks.next_stored() {
            Ok(Some(b)) => b,
            Ok(None) => {
                self.eof = true;
                return Ok(false);
            }
            Err(e) => return Err(self.io_error(e)),
        };
        // The previous block is used up: free its bytes before decoding this
        // one, so that only one decoded block is held. (Its header and marker
        // state stay for the chain; `position()` after a failure here fails
        // too, so it never needs the old bytes.)
        if let Some(c) = &mut self.cur {
            c.data = Vec::new();
            c.layers = None;
        }
        let mut data = Vec::new();
        b.decode(self.blocks.decoder_mut(), &mut data)?;
        self.blocks.sequencer_mut().content(&data);
        let (h, offset) = (b.header.clone(), b.offset);
        self.blocks.recycle(b);
        let n = h.n;
        if self.z_rule.is_none() {
            if let Some((p, next)) = &mut self.probe {
                if *next == n {
                    p.push(&data);
                    *next += 1;
                }
            }
        }
        // The legacy layer rule's state, while the chain from block 0 is
        // unbroken (files that name their rule need none).
        let markers_before = if self.layer_mode != LayerMode::Legacy {
            None
        } else if n == 0 {
            Some(false)
        } else {
            match &self.cur {
                Some(c) if c.h.n + 1 == n => {
                    c.markers_before.map(|m| m || c.has_marker.unwrap_or(false))
                }
                _ => None,
            }
        };
        // Only worth knowing while the chain from block 0 is unbroken.
        let has_marker =
            markers_before.map(|m| m || layers::has_marker(&data, h.flags & BLOCK_MID_LINE != 0));
        self.cur = Some(Cur {
            h,
            offset,
            data,
            pos: 0,
            nl_upto: 0,
            nl_count: 0,
            layers: None,
            markers_before,
            has_marker,
        });
        Ok(true)
    }

    /// Makes sure unread bytes are at hand; `Ok(false)` at the end.
    fn fill(&mut self) -> Result<bool> {
        loop {
            if let Some(c) = &self.cur {
                if c.pos < c.data.len() {
                    return Ok(true);
                }
            }
            if self.eof {
                return Ok(false);
            }
            if let Some(block) = self.stopped {
                return Err(Error::Stopped { block });
            }
            match self.read_block() {
                Ok(true) => {}
                Ok(false) => return Ok(false),
                Err(e) => {
                    // The block the error names (a block decoded badly has
                    // already been counted by the engine), else the next.
                    let next = self.blocks.sequencer().next_block();
                    self.stopped = Some(e.block().unwrap_or(next));
                    return Err(e);
                }
            }
        }
    }

    /// The unread rest of the current block (reading the next block when it
    /// is used up); empty at the end of the file. Mark bytes as used with
    /// `BufRead::consume`. This is `BufRead::fill_buf` with this crate's error.
    pub fn fill_block(&mut self) -> Result<&[u8]> {
        if !self.fill()? {
            return Ok(&[]);
        }
        Ok(self.cur.as_ref().map_or(&[][..], |c| &c.data[c.pos..]))
    }

    /// The next line, including its `\n` (absent only on a last line without
    /// one); `Ok(None)` at the end of the file. A line that continues into
    /// the next block is joined in an internal buffer (at most the line limit).
    pub fn next_line(&mut self) -> Result<Option<&[u8]>> {
        self.line_buf.clear();
        let max = self.max_line;
        let end = loop {
            if !self.fill()? {
                break if self.line_buf.is_empty() {
                    LineEnd::None
                } else {
                    LineEnd::Buf
                };
            }
            let Some(c) = self.cur.as_mut() else {
                break LineEnd::None;
            };
            let rest = &c.data[c.pos..];
            let (s, e, done) = match memchr::memchr(b'\n', rest) {
                Some(i) => (c.pos, c.pos + i + 1, true),
                None => (c.pos, c.data.len(), false),
            };
            if self.line_buf.len() + (e - s) > max {
                let start = c.h.decoded_offset + s as u64 - self.line_buf.len() as u64;
                let line = c.newlines_before(s) + c.h.first_line;
                return Err(Error::LineTooLong {
                    line,
                    offset: start,
                    limit: max as u64,
                });
            }
            c.pos = e;
            if done && self.line_buf.is_empty() {
                break LineEnd::Block(s, e);
            }
            self.line_buf.extend_from_slice(&c.data[s..e]);
            if done {
                break LineEnd::Buf;
            }
        };
        Ok(match end {
            LineEnd::None => None,
            LineEnd::Buf => Some(&self.line_buf[..]),
            LineEnd::Block(s, e) => self.cur.as_ref().map(|c| &c.data[s..e]),
        })
    }

    /// Where the decoder stands (the next byte it will hand out). At the end
    /// of a block this reads the next block, so that the position names it.
    /// At the end of the file it is the end of the last block.
    pub fn position(&mut self) -> Result<Position> {
        self.fill()?;
        if self.layer_mode != LayerMode::Legacy {
            return self.position_exact();
        }
        // The last block has no next entry to check the layer rule's seed
        // against: find out from the blocks before it.
        let last_unknown = match (&self.cur, self.index) {
            (Some(c), Some(ix)) => {
                c.layers.is_none() && c.markers_before.is_none() && c.h.n + 1 == ix.count
            }
            _ => false,
        };
        if last_unknown {
            let n = self.cur.as_ref().map_or(0, |c| c.h.n);
            let known = self.markers_before_block(n)?;
            if let Some(c) = self.cur.as_mut() {
                c.markers_before = known;
            }
        }
        let next_info = match (&self.cur, self.index) {
            (Some(c), Some(ix))
                if c.layers.is_none() && c.markers_before.is_none() && c.h.n + 1 < ix.count =>
            {
                let n = c.h.n + 1;
                Some(self.entry(n)?)
            }
            _ => None,
        };
        let Some(c) = self.cur.as_mut() else {
            return Ok(Position::default());
        };
        if c.layers.is_none() {
            let exp = next_info
                .and_then(|e| expected_starts(c.h.first_layer, e.first_layer.into(), e.flags));
            c.layers = Some(block_layers(&c.h, &c.data, c.markers_before, exp));
        }
        Ok(c.position())
    }

    /// [`Decoder::position`] for files whose header names the layer rule.
    fn position_exact(&mut self) -> Result<Position> {
        let need = match &self.cur {
            Some(c) if c.layers.is_none() => Some(c.h.first_layer),
            _ => None,
        };
        if let Some(first_layer) = need {
            let rule = if self.layer_mode == LayerMode::ZMoves && first_layer == 0 {
                self.z_rule()?
            } else {
                LayerRule {
                    mode: self.layer_mode,
                    layer1_at: None,
                }
            };
            if let Some(c) = self.cur.as_mut() {
                c.layers = Some(exact_block_layers(rule, &c.h, &c.data));
            }
        }
        let Some(c) = self.cur.as_mut() else {
            return Ok(Position::default());
        };
        Ok(c.position())
    }

    /// The Z-mode rule with where layer 1 starts (FORMAT.md section 6: from
    /// the file's first 2 MiB). A seekable decoder decodes blocks from block 0
    /// until the probe has decided (without disturbing the current block). A
    /// sequential one has probed the blocks it read; if those did not decide
    /// yet (no extruding move in them, less than 2 MiB read: only with blocks
    /// under 2 MiB), the block's `LAYER1` flag says whether layer 1 starts in
    /// it, and then it starts at the last Z move so far (that rule is not
    /// kept: a later block decides).
    fn z_rule(&mut self) -> Result<LayerRule> {
        if let Some(r) = self.z_rule {
            return Ok(r);
        }
        let rule = |layer1_at| LayerRule {
            mode: LayerMode::ZMoves,
            layer1_at,
        };
        if let Some(ix) = self.index {
            let mut p = Probe::new();
            let mut k = 0;
            while k < ix.count && !p.z_decided() {
                let (_, data) = self.peek_block(k)?;
                p.push(&data);
                k += 1;
            }
            let r = rule(p.finish(k == ix.count).layer1_at);
            self.z_rule = Some(r);
            return Ok(r);
        }
        let at_end = self.eof;
        match &self.probe {
            Some((p, _)) if p.z_decided() || at_end => {
                let r = rule(p.clone().finish(at_end).layer1_at);
                self.z_rule = Some(r);
                self.probe = None;
                Ok(r)
            }
            // Not decided from the blocks read so far (no extruding move yet):
            // if layer 1 starts in the current block (its `LAYER1` flag), it
            // is the last Z move so far; otherwise not in this block.
            Some((p, _)) => {
                let inside = self
                    .cur
                    .as_ref()
                    .is_some_and(|c| c.h.flags & BLOCK_LAYER1 != 0);
                Ok(rule(if inside {
                    p.last_z_move()
                } else {
                    Some(u64::MAX)
                }))
            }
            None => Ok(rule(Some(u64::MAX))),
        }
    }

    /// Whether a marker line occurs before block `i`, found by decoding up to
    /// 16 blocks before it (without disturbing the current block): a block
    /// with a marker says yes; block 0 without one, or a block whose layer
    /// starts the index confirms only under the "Z" state, says no.
    fn markers_before_block(&mut self, i: u64) -> Result<Option<bool>> {
        const MAX_BACK: u64 = 16;
        let mut k = i;
        while k > 0 && i - k < MAX_BACK {
            k -= 1;
            let (h, data) = self.peek_block(k)?;
            if layers::has_marker(&data, h.flags & BLOCK_MID_LINE != 0) {
                return Ok(Some(true));
            }
            if k == 0 {
                return Ok(Some(false));
            }
            let next = self.entry(k + 1)?;
            if let Some(exp) = expected_starts(h.first_layer, next.first_layer.into(), next.flags) {
                if let Some(m) = layers::confirmed_seed(&h, &data, exp) {
                    return Ok(Some(m));
                }
            }
        }
        Ok(None)
    }

    /// Reads and decodes block `k` through the index (seekable decoders),
    /// without disturbing the current block or the sequence; checks it
    /// against its entry.
    fn peek_block(&mut self, k: u64) -> Result<(BlockHeader, Vec<u8>)> {
        let e = self.entry(k)?;
        self.reseek(e.block_offset)?;
        self.r_moved = true;
        let place = Place::Block {
            n: k,
            offset: e.block_offset,
        };
        let limits = *self.blocks.limits();
        let mut tag = [0u8; 4];
        let read = self
            .blocks
            .source_mut()
            .read_exact(&mut tag)
            .map_err(|s| gcz_codec::Error::from(engine::stop_error(s, place)));
        if let Err(e) = read {
            return Err(self.io_error(e));
        }
        if tag == INDEX_MAGIC {
            return Err(corrupt(place, "the index points past the last block"));
        }
        if tag != BLOCK_MAGIC {
            return Err(corrupt(place, "block magic missing"));
        }
        let mut stored = std::mem::take(&mut self.scratch);
        let res = engine::read_stored_block(
            self.blocks.source_mut(),
            &mut stored,
            k,
            e.block_offset,
            &limits,
        )
        .map_err(gcz_codec::Error::from)
        .and_then(|raw| {
            if !raw.header.index_entry(e.block_offset).same(&e) {
                return Err(gcz_codec::Error::from(gcz_core::Error::Corrupt {
                    place,
                    what: "block does not match its index entry",
                }));
            }
            let mut data = Vec::new();
            let mut d = HostDecoder { limits };
            engine::decode_checked(&mut d, &raw.header, raw.payload, place, &mut data)?;
            Ok((raw.header, data))
        });
        self.scratch = stored;
        res.map_err(|e| self.io_error(e))
    }

    /// Index entry `i` (seekable decoders), read from the file.
    fn entry(&mut self, i: u64) -> Result<IndexEntry> {
        let Some(ix) = self.index else {
            return Err(io::Error::other("internal: index lookup on a sequential decoder").into());
        };
        if i >= ix.count {
            return Err(corrupt(
                Place::Index {
                    offset: ix.index_offset,
                },
                format!("no entry {i}"),
            ));
        }
        self.reseek(ix.index_offset + 8 + i * INDEX_ENTRY_LEN as u64)?;
        self.r_moved = true;
        let mut b = [0u8; INDEX_ENTRY_LEN];
        let place = Place::Index {
            offset: ix.index_offset,
        };
        let read = self
            .blocks
            .source_mut()
            .read_exact(&mut b)
            .map_err(|s| gcz_codec::Error::from(engine::stop_error(s, place)));
        if let Err(e) = read {
            return Err(self.io_error(e));
        }
        Ok(IndexEntry::parse_bytes(&b))
    }
}

impl<R: Read + Seek> Decoder<R> {
    /// Opens a `.gcz` for decoding with seeking: reads the header, then the
    /// footer and index at the end of the file (checking the index CRC
    /// without holding it in memory), then returns to the first block.
    pub fn open_seekable(r: R) -> Result<Self> {
        Self::open_seekable_with_limits(r, Limits::DEFAULT)
    }

    /// Like [`Decoder::open_seekable`] with explicit decoder limits.
    pub fn open_seekable_with_limits(mut r: R, limits: Limits) -> Result<Self> {
        r.seek(SeekFrom::Start(0))?;
        let mut d = Self::with_limits(r, limits)?;
        d.seek = Some(|r: &mut R, p: u64| r.seek(SeekFrom::Start(p)).map(|_| ()));
        // Header, footer and index (magic, counts, sizes, CRC32) are
        // checked by gcz-core's `GczSource::open`, reading through `r`.
        let r = d.blocks.source_mut().get_mut();
        let len = r.seek(SeekFrom::End(0))?;
        let mut io_error = None;
        let at = ReaderAt {
            r,
            len,
            pos: Some(len),
            error: &mut io_error,
        };
        let f = match GczSource::open(at, limits) {
            Ok(src) => src.footer,
            // A failed read: the reader's error (the end of the file: truncated).
            Err(gcz_core::Error::Read { place }) => {
                let e = io_error.unwrap_or_else(|| io::ErrorKind::UnexpectedEof.into());
                return Err(read_error(e, place));
            }
            Err(e) => return Err(e.into()),
        };
        d.index = Some(IndexInfo {
            index_offset: f.index_offset,
            count: u64::from(f.blocks),
            original_size: f.original_size,
        });
        // The blocks must end where the index is.
        d.blocks
            .sequencer_mut()
            .expect_index(f.index_offset, u64::from(f.blocks));
        d.r_moved = true;
        Ok(d)
    }

    fn ix(&self) -> IndexInfo {
        // Every `Decoder<R: Seek>` is made by `open_seekable*`, which sets it;
        // a decoder made by `open` on a seekable reader has no index.
        self.index.unwrap_or(IndexInfo {
            index_offset: 0,
            count: 0,
            original_size: 0,
        })
    }

    fn require_index(&self) -> Result<IndexInfo> {
        self.index.ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::Unsupported,
                "seeking needs a decoder made by Decoder::open_seekable",
            )
            .into()
        })
    }

    /// Index entries read through the file, for gcz-core's look-ups.
    fn lookup(&mut self) -> impl FnMut(usize) -> Result<IndexEntry> + '_ {
        |i| self.entry(i as u64)
    }

    /// Loads block `i` through the index and positions at its start: the
    /// engine continues from there, checking the blocks as they follow.
    fn load_block(&mut self, i: u64) -> Result<()> {
        let e = self.entry(i)?;
        self.cur = None;
        self.eof = false;
        self.stopped = None;
        self.reseek(e.block_offset)?;
        self.r_moved = false;
        self.blocks.restart_at(i, &e);
        let place = Place::Block {
            n: i,
            offset: e.block_offset,
        };
        let res = self.read_block().and_then(|got| {
            if !got {
                return Err(corrupt(place, "the index points past the last block"));
            }
            match &self.cur {
                Some(c) if c.h.index_entry(e.block_offset).same(&e) => Ok(()),
                _ => Err(corrupt(place, "block does not match its index entry")),
            }
        });
        if res.is_err() {
            self.cur = None;
            self.stopped = Some(i);
        }
        res
    }

    fn set_pos(&mut self, p: usize) {
        if let Some(c) = &mut self.cur {
            c.pos = p.min(c.data.len());
        }
    }

    /// Positions at the end of the file (a decoder reading on returns nothing).
    fn seek_end(&mut self) -> Result<()> {
        let ix = self.ix();
        if ix.count == 0 {
            self.cur = None;
            self.eof = true;
            self.stopped = None;
            return Ok(());
        }
        self.load_block(ix.count - 1)?;
        let len = self.cur.as_ref().map_or(0, |c| c.data.len());
        self.set_pos(len);
        self.eof = true;
        Ok(())
    }

    /// Positions at byte `offset` of the decoded G-code (Marlin's `sdpos`).
    /// `offset` may be the file's size (the end). `next_line` then hands out
    /// the rest of the line holding that byte.
    pub fn seek_to_offset(&mut self, offset: u64) -> Result<()> {
        let ix = self.require_index()?;
        if offset > ix.original_size {
            return Err(Error::OutOfRange {
                what: "decoded byte offset",
                target: offset,
                have: format!("the decoded file has {} bytes", ix.original_size),
            });
        }
        if offset == ix.original_size {
            return self.seek_end();
        }
        let count = ix.count as usize;
        let Some(i) = gcz_core::find_offset(count, ix.original_size, offset, self.lookup())? else {
            return self.seek_end();
        };
        let i = i as u64;
        let e = self.entry(i)?;
        self.load_block(i)?;
        self.set_pos((offset - e.decoded_offset) as usize);
        Ok(())
    }

    /// Number of `\n` in the decoded file (from the index).
    pub fn line_ends(&mut self) -> Result<u64> {
        let ix = self.require_index()?;
        if ix.count == 0 {
            return Ok(0);
        }
        let e = self.entry(ix.count - 1)?;
        Ok(e.first_line + u64::from(e.lines))
    }

    /// Positions at the start of line `line` (0-based: the line after the
    /// `line`-th `\n`). `line` may equal the number of `\n` in the file: that
    /// is the unterminated last line, or the end of the file.
    pub fn seek_to_line(&mut self, line: u64) -> Result<()> {
        self.require_index()?;
        let total = self.line_ends()?;
        if line > total {
            return Err(Error::OutOfRange {
                what: "line",
                target: line,
                have: format!("the file has {total} line ends"),
            });
        }
        if line == 0 {
            return self.seek_to_offset(0);
        }
        let count = self.ix().count as usize;
        let Some(i) = gcz_core::find_line(count, line, self.lookup())? else {
            return self.seek_to_offset(0);
        };
        let i = i as u64;
        self.load_block(i)?;
        let (found, size, place) = match &self.cur {
            Some(c) => {
                // The block starts at line `first_line` (the look-up steps
                // back over blocks that start inside a line): the line
                // starts there, or after the k-th line end in the block.
                let k = line.saturating_sub(c.h.first_line) as usize;
                let found = match k.checked_sub(1) {
                    None => Some(None),
                    Some(k) => memchr::memchr_iter(b'\n', &c.data).nth(k).map(Some),
                };
                let place = Place::Block {
                    n: c.h.n,
                    offset: c.offset,
                };
                (found, c.data.len(), place)
            }
            None => (None, 0, Place::Index { offset: 0 }),
        };
        let Some(found) = found else {
            return Err(corrupt(
                place,
                "block holds fewer line ends than its header says",
            ));
        };
        let Some(at) = found else {
            return Ok(());
        };
        if at + 1 == size && i + 1 < self.ix().count {
            return self.load_block(i + 1);
        }
        self.set_pos(at + 1);
        Ok(())
    }

    /// Positions at the first line of layer `layer` (FORMAT.md section 6:
    /// the block with `first_layer == layer` and `LAYER_START`, otherwise
    /// the layer's first line inside the last block with a lower
    /// `first_layer`, found with the encoder's layer rule). Layer 0 is the
    /// start of the file.
    pub fn seek_to_layer(&mut self, layer: u64) -> Result<()> {
        let ix = self.require_index()?;
        if layer == 0 {
            return self.seek_to_offset(0);
        }
        if ix.count == 0 {
            return Err(Error::OutOfRange {
                what: "layer",
                target: layer,
                have: "the file is empty (layer 0 only)".into(),
            });
        }
        let Some(j) = gcz_core::find_layer(ix.count as usize, layer, self.lookup())? else {
            return Err(Error::OutOfRange {
                what: "layer",
                target: layer,
                have: "the file is empty (layer 0 only)".into(),
            });
        };
        let j = j as u64;
        let e = self.entry(j)?;
        let first = u64::from(e.first_layer);
        if first == layer && e.flags & BLOCK_LAYER_START != 0 {
            return self.load_block(j);
        }
        if first >= layer {
            return Err(Error::LayerNotFound {
                layer,
                block: j,
                offset: e.block_offset,
            });
        }
        // The layer begins inside block j, after the lines of earlier layers.
        self.load_block(j)?;
        self.position()?; // computes the block's layer starts
        let (first_layer, start, offset) = match &self.cur {
            Some(c) => {
                let starts = c.layers.as_ref().map_or(&[][..], |l| &l.starts[..]);
                let k = layer - c.h.first_layer - 1;
                (
                    c.h.first_layer,
                    starts.get(k as usize).copied().ok_or(starts.len()),
                    c.offset,
                )
            }
            None => (0, Err(0), 0),
        };
        match start {
            Ok(s) => {
                self.set_pos(s);
                Ok(())
            }
            Err(_) if j + 1 < ix.count => Err(Error::LayerNotFound {
                layer,
                block: j,
                offset,
            }),
            Err(n) => Err(Error::OutOfRange {
                what: "layer",
                target: layer,
                have: format!("the file has layers 0..={}", first_layer + n as u64),
            }),
        }
    }

    /// The number of layers (the last layer + 1). Decodes the last block;
    /// the decoder's position is kept.
    pub fn layer_count(&mut self) -> Result<u64> {
        let ix = self.require_index()?;
        if ix.count == 0 {
            return Ok(1);
        }
        let here = self.position()?;
        self.load_block(ix.count - 1)?;
        let p = {
            let len = self.cur.as_ref().map_or(0, |c| c.data.len());
            self.set_pos(len);
            self.eof = true;
            self.position()?
        };
        self.seek_to_position(&here)?;
        Ok(p.layer + 1)
    }

    /// Resumes at a saved [`Position`]; checks that it belongs to this file
    /// (block, offset and line must agree with the index and the block).
    pub fn seek_to_position(&mut self, p: &Position) -> Result<()> {
        let ix = self.require_index()?;
        if ix.count == 0 {
            if *p == Position::default() {
                return self.seek_end();
            }
            return Err(Error::BadPosition("the file is empty".into()));
        }
        if p.block >= ix.count {
            return Err(Error::BadPosition(format!(
                "block {} (the file has {} blocks)",
                p.block, ix.count
            )));
        }
        let e = self.entry(p.block)?;
        if p.offset_in_block > u64::from(e.decoded_size)
            || e.decoded_offset + p.offset_in_block != p.offset
        {
            return Err(Error::BadPosition(format!(
                "block {} holds decoded bytes {}..{}, the position says {} + {}",
                p.block,
                e.decoded_offset,
                e.decoded_offset + u64::from(e.decoded_size),
                p.offset - p.offset_in_block.min(p.offset),
                p.offset_in_block
            )));
        }
        self.load_block(p.block)?;
        self.set_pos(p.offset_in_block as usize);
        let line = match &mut self.cur {
            Some(c) => c.h.first_line + c.newlines_before(p.offset_in_block as usize),
            None => 0,
        };
        if line != p.line {
            return Err(Error::BadPosition(format!(
                "byte {} is on line {line}, the position says line {}",
                p.offset, p.line
            )));
        }
        if p.offset_in_block == u64::from(e.decoded_size) && p.block + 1 == ix.count {
            self.eof = true;
        }
        Ok(())
    }
}

impl<R: Read> BufRead for Decoder<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        self.fill_block().map_err(Error::into_io)
    }

    fn consume(&mut self, amt: usize) {
        if let Some(c) = &mut self.cur {
            c.pos = c.pos.saturating_add(amt).min(c.data.len());
        }
    }
}

impl<R: Read> Read for Decoder<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let avail = self.fill_buf()?;
        let n = avail.len().min(buf.len());
        buf[..n].copy_from_slice(&avail[..n]);
        self.consume(n);
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gcz_codec::container::{Footer, FOOTER_LEN};
    use std::io::Cursor;

    /// A file whose reads starting in `bad` fail: with an I/O error, or
    /// (`eof`) as if the file ended there.
    struct Failing {
        c: Cursor<Vec<u8>>,
        bad: std::ops::Range<u64>,
        eof: bool,
    }

    impl Read for Failing {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            if !self.bad.contains(&self.c.position()) {
                self.c.read(buf)
            } else if self.eof {
                Ok(0)
            } else {
                Err(io::Error::other("the card was pulled"))
            }
        }
    }

    impl Seek for Failing {
        fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
            self.c.seek(to)
        }
    }

    #[test]
    fn open_seekable_reports_read_failures_in_the_index() {
        let gcz = gcz_codec::encode(b"G1 X1\nG1 X2\n", &Default::default()).unwrap();
        let end = gcz.len() as u64 - FOOTER_LEN as u64;
        let f = Footer::parse(&gcz[end as usize..]).unwrap();
        // Reads of the index entries (after its 8-byte head) fail.
        let bad = f.index_offset + 8..end;
        let open = |eof| {
            let c = Cursor::new(gcz.clone());
            let bad = bad.clone();
            Decoder::open_seekable(Failing { c, bad, eof })
        };
        let e = open(false).err().unwrap();
        assert!(!e.is_bad_input(), "an I/O error: {e}");
        assert!(e.to_string().contains("the card was pulled"), "{e}");
        let e = open(true).err().unwrap();
        assert!(e.is_bad_input(), "{e}");
        assert!(
            e.to_string().contains(&format!(
                "block index (at byte {}) is cut off",
                f.index_offset
            )),
            "{e}"
        );
        // Without failures it opens.
        assert!(Decoder::open_seekable(Cursor::new(&gcz)).is_ok());
    }
}
