//! Resuming at a layer, `no_std`, in the fixed memory budget (issue 5: a
//! board restarting a print at layer N).
//!
//! The index gives the block in which layer `N` begins (FORMAT.md section
//! 6, [`GczSource::block_for_layer`]); when the layer does not start with
//! that block (`LAYER_START`), its first line is found by running the
//! encoder's layer rule — [`gcz_gcode::layers::LayerTracker`], the one
//! implementation every gcz tool uses — over the block's lines, from the
//! rule's state at the block start that the index entry gives exactly
//! (`first_layer`, `first_z`, flag `MARKER_RUN`; FORMAT.md section 6), the
//! way gcz-codec's `layers::scan_block` and gcz-stream's `seek_to_layer`
//! do. Output then starts at that line: the bytes are the tail of the
//! decoded file from the layer's first byte, exactly what `gcz cat
//! --from-layer N` prints.
//!
//! Memory: besides the decoder's [`Model`] and input buffer (as for plain
//! decoding), one line buffer of [`SEEK_LINE`] bytes ([`LineBuf`], the
//! caller's: stack, static or heap). The rule ignores lines longer than
//! [`MAX_RULE_LINE`] bytes (FORMAT.md section 6), so a line that fills the
//! buffer without a line end is skipped piece by piece, whatever its length;
//! a line that starts a layer is never longer, so it is in the buffer when
//! found and is handed out first. In a Z-mode file, seeking into layer 0's
//! blocks (layer 1 or a layer that starts in the same block) needs where
//! layer 1 starts, which the rule decides from the file's first 2 MiB: the
//! seek then decodes blocks from block 0 until the rule's [`Probe`] has
//! decided (at most 2 MiB of decoding), through the same buffers; the probe
//! allocates its tokenizer's token list (32 tokens, then as many as the
//! longest examined line has) and, only for a line cut by a block end or
//! the 2 MiB window, a copy of at most [`MAX_RULE_LINE`] bytes of it.
//!
//! Files whose header does not name the layer rule (layer bits 0, written
//! before them; no model-3 file is one) are sought exactly only at blocks
//! that start a layer; inside a block they need gcz-stream, which guesses
//! that rule's state ([`Error::Unsupported`] here).

use gcz_gcode::layers::{LayerMode, LayerRule, LayerTracker, Probe, MAX_RULE_LINE};

use crate::compact::{BlockReader, Model};
use crate::container::{
    BlockHeader, BLOCK_LAYER_START, BLOCK_MARKER_RUN, HEADER_LAYERS_MARKERS, HEADER_LAYERS_MASK,
    HEADER_LAYERS_Z,
};
use crate::file::{FileReader, GczFile, RawBlock};
use crate::source::{find_layer, GczSource, ReadAt};
use crate::{Error, Place, Result};

/// Size of the line buffer of a layer seek: one byte more than the longest
/// line the layer rule looks at, so a line that fills it without a line end
/// is one the rule ignores.
pub const SEEK_LINE: usize = MAX_RULE_LINE + 1;

/// The line buffer of a layer seek (4,097 bytes).
pub type LineBuf = [u8; SEEK_LINE];

/// The layer mode a file header's `flags` name (FORMAT.md section 2: bits
/// 0-1, 1 markers, 2 Z moves, 0 and 3 the rule of older files).
pub fn layer_mode(header_flags: u16) -> LayerMode {
    match header_flags & HEADER_LAYERS_MASK {
        HEADER_LAYERS_MARKERS => LayerMode::Markers,
        HEADER_LAYERS_Z => LayerMode::ZMoves,
        _ => LayerMode::Legacy,
    }
}

/// Feeds every byte of one block to `probe`, line by line through `line`
/// (whole lines of up to [`MAX_RULE_LINE`] bytes reach it in one piece, so
/// it copies none of them), to the block's end (so the block is checked).
fn probe_block(probe: &mut Probe, r: &mut BlockReader<'_, '_>, line: &mut LineBuf) -> Result<()> {
    loop {
        let (n, _) = r.read_line(line)?;
        if n == 0 {
            return Ok(());
        }
        probe.push(&line[..n]);
    }
}

/// Where layer 1 starts in a Z-mode file (FORMAT.md section 6): the probe
/// fed block after block from block 0 (`feed(k, probe)` decodes block `k`
/// into it) until it has decided or the blocks end.
fn probe_layer1(
    count: usize,
    mut feed: impl FnMut(usize, &mut Probe) -> Result<()>,
) -> Result<Option<u64>> {
    let mut p = Probe::new();
    let mut k = 0;
    while k < count && !p.z_decided() {
        feed(k, &mut p)?;
        k += 1;
    }
    Ok(p.finish(k == count).layer1_at)
}

/// Runs the rule over block `h`'s lines after its first one, from the
/// state its index entry gives, until the line that starts layer `layer`;
/// leaves that line in `line` and `r` just after it. Returns the line's
/// length and its offset in the block, `None` if the block has no such
/// line.
fn scan_to_layer(
    rule: LayerRule,
    h: &BlockHeader,
    r: &mut BlockReader<'_, '_>,
    line: &mut LineBuf,
    layer: u64,
) -> Result<Option<(usize, u64)>> {
    let mut t = LayerTracker::resume(rule, h.first_layer, h.first_z)
        .with_marker_run(h.flags & BLOCK_MARKER_RUN != 0);
    let mut pos = 0u64;
    // Skipping: the block's first line (its layer is the entry's), or the
    // rest of a line longer than the rule looks at.
    let mut skip = true;
    loop {
        let (n, nl) = r.read_line(line)?;
        if n == 0 {
            return Ok(None);
        }
        let at = pos;
        pos += n as u64;
        if skip {
            skip = !nl;
            continue;
        }
        if !nl && n == SEEK_LINE {
            skip = true;
            continue;
        }
        if t.feed(h.decoded_offset.saturating_add(at), &line[..n]) && t.layer() == layer {
            return Ok(Some((n, at)));
        }
    }
}

/// How a seek starts in its block: at the block's first byte, or at a line
/// inside it.
enum Found {
    BlockStart,
    Inside(usize, u64),
}

/// The rule to scan block `b` with, or an error for a file that needs
/// gcz-stream. `probe` runs the Z-mode probe (only needed in layer 0).
fn rule_for(
    header_flags: u16,
    first_layer: u64,
    place: Place,
    probe: impl FnOnce() -> Result<Option<u64>>,
) -> Result<LayerRule> {
    match layer_mode(header_flags) {
        LayerMode::Markers => Ok(LayerRule::MARKERS),
        LayerMode::ZMoves => Ok(LayerRule {
            mode: LayerMode::ZMoves,
            layer1_at: if first_layer == 0 { probe()? } else { None },
        }),
        LayerMode::Legacy => Err(Error::Unsupported {
            place,
            model: 0,
            coding: 0,
        }),
    }
}

/// Scans block `h` (its reader `r`) for layer `layer`, which the index says
/// begins in it (`last`: it is the file's last block).
fn find_in_block(
    rule: LayerRule,
    h: &BlockHeader,
    r: &mut BlockReader<'_, '_>,
    line: &mut LineBuf,
    layer: u64,
    place: Place,
    last: bool,
) -> Result<Option<Found>> {
    if h.first_layer >= layer {
        return Err(Error::corrupt(
            place,
            "layer does not begin where the block index says",
        ));
    }
    match scan_to_layer(rule, h, r, line, layer)? {
        Some((n, at)) => Ok(Some(Found::Inside(n, at))),
        // The layer would have to begin in this block, before a later one.
        None if !last => Err(Error::corrupt(
            place,
            "layer does not begin where the block index says",
        )),
        None => Ok(None),
    }
}

/// The output of [`GczSource::seek_layer`]: the layer's first line (from
/// the line buffer), then the rest of its block. After its end (`read`
/// gives 0, the block checked) the caller goes on with block
/// [`SourceSeek::block`]` + 1` as in its plain decoding loop, with the model
/// from [`SourceSeek::into_model`].
pub struct SourceSeek<'b, 'm, 'l> {
    /// The block the layer begins in.
    pub block: usize,
    /// Offset of the layer's first byte in the decoded file.
    pub offset: u64,
    head: &'l [u8],
    reader: BlockReader<'b, 'm>,
}

impl<'b, 'm> SourceSeek<'b, 'm, '_> {
    /// Fills `out` with the next bytes (0 at the end of the block, or for an
    /// empty `out`).
    pub fn read(&mut self, out: &mut [u8]) -> Result<usize> {
        if !self.head.is_empty() && !out.is_empty() {
            let n = self.head.len().min(out.len());
            out[..n].copy_from_slice(&self.head[..n]);
            self.head = &self.head[n..];
            return Ok(n);
        }
        self.reader.read(out)
    }

    /// The part of the layer's first line not handed out yet (empty when
    /// the layer starts with the block).
    pub fn head(&self) -> &[u8] {
        self.head
    }

    /// Gives the model back, for the next blocks.
    pub fn into_model(self) -> &'m mut Model {
        self.reader.into_model()
    }
}

impl<R: ReadAt> GczSource<R> {
    /// Positions at the first line of layer `layer` (FORMAT.md section 6;
    /// layer 0 is the start of the file) with the caller's buffers: `input`
    /// for one stored block (as [`GczSource::read_block`]), `model`, and the
    /// line buffer `line` (see the module doc). `Ok(None)`: the file has no
    /// such layer (or no block at all). Errors name the block: damage, an
    /// index that names a block the layer does not begin in, a file whose
    /// rule the header does not name when the layer begins inside a block.
    pub fn seek_layer<'b, 'm, 'l>(
        &mut self,
        layer: u64,
        input: &'b mut [u8],
        model: &'m mut Model,
        line: &'l mut LineBuf,
    ) -> Result<Option<SourceSeek<'b, 'm, 'l>>> {
        let count = self.block_count();
        let Some(b) = find_layer(count, layer, |i| self.entry(i))? else {
            return Ok(None);
        };
        let e = self.entry(b)?;
        let place = Place::Block {
            n: b as u64,
            offset: e.block_offset,
        };
        let at_start =
            layer == 0 || (u64::from(e.first_layer) == layer && e.flags & BLOCK_LAYER_START != 0);
        let rule = if at_start {
            None
        } else {
            let flags = self.header.flags;
            Some(rule_for(flags, e.first_layer.into(), place, || {
                probe_layer1(count, |k, p| {
                    let blk = self.read_block(k, input)?;
                    let mut r = BlockReader::open(model, &blk.header, blk.payload, blk.place)?;
                    probe_block(p, &mut r, line)
                })
            })?)
        };
        let RawBlock {
            header: h,
            payload,
            place,
            ..
        } = self.read_block(b, input)?;
        let mut reader = BlockReader::open(model, &h, payload, place)?;
        let found = match rule {
            None => Found::BlockStart,
            Some(rule) => {
                match find_in_block(rule, &h, &mut reader, line, layer, place, b + 1 == count)? {
                    Some(f) => f,
                    None => return Ok(None),
                }
            }
        };
        let line: &'l LineBuf = line;
        let (head, at) = match found {
            Found::BlockStart => (&line[..0], 0),
            Found::Inside(n, at) => (&line[..n], at),
        };
        Ok(Some(SourceSeek {
            block: b,
            offset: h.decoded_offset.saturating_add(at),
            head,
            reader,
        }))
    }
}

/// The decoded G-code of a [`GczFile`] from the first line of a layer to
/// the end of the file ([`GczFile::seek_layer`]).
pub struct LayerReader<'a, 'm, 'l> {
    file: GczFile<'a>,
    /// Offset of the layer's first byte in the decoded file.
    pub offset: u64,
    head: &'l [u8],
    /// The rest of the layer's block, then the file from the next block.
    cur: Option<(BlockReader<'a, 'm>, usize)>,
    rest: Option<FileReader<'a, 'm>>,
}

impl LayerReader<'_, '_, '_> {
    /// Fills `out` with the next bytes; 0 at the end of the file (or for an
    /// empty `out`). Errors name the block.
    pub fn read(&mut self, out: &mut [u8]) -> Result<usize> {
        if out.is_empty() {
            return Ok(0);
        }
        if !self.head.is_empty() {
            let n = self.head.len().min(out.len());
            out[..n].copy_from_slice(&self.head[..n]);
            self.head = &self.head[n..];
            return Ok(n);
        }
        if let Some((r, _)) = self.cur.as_mut() {
            let n = r.read(out)?;
            if n > 0 {
                return Ok(n);
            }
            if let Some((r, b)) = self.cur.take() {
                self.rest = Some(FileReader::new(self.file.clone(), r.into_model(), b + 1));
            }
        }
        match self.rest.as_mut() {
            Some(r) => r.read(out),
            None => Ok(0),
        }
    }
}

impl<'a> GczFile<'a> {
    /// A reader of the decoded file from the first line of layer `layer`
    /// (layer 0: the whole file, with the whole-content check), through
    /// `model` and the line buffer `line` (see the module doc); `Ok(None)`
    /// if the file has no such layer. Errors as for
    /// [`GczSource::seek_layer`].
    pub fn seek_layer<'m, 'l>(
        &self,
        layer: u64,
        model: &'m mut Model,
        line: &'l mut LineBuf,
    ) -> Result<Option<LayerReader<'a, 'm, 'l>>> {
        let count = self.block_count();
        let entry = |i: usize| {
            self.entry(i)
                .ok_or(Error::corrupt(Place::Footer, "no such block"))
        };
        let reader = |offset, head, cur, rest| LayerReader {
            file: self.clone(),
            offset,
            head,
            cur,
            rest,
        };
        if layer == 0 {
            let r = FileReader::new(self.clone(), model, 0);
            return Ok(Some(reader(0, &[][..], None, Some(r))));
        }
        let Some(b) = find_layer(count, layer, entry)? else {
            return Ok(None);
        };
        let e = entry(b)?;
        if u64::from(e.first_layer) == layer && e.flags & BLOCK_LAYER_START != 0 {
            let r = FileReader::new(self.clone(), model, b);
            return Ok(Some(reader(e.decoded_offset, &[][..], None, Some(r))));
        }
        let place = Place::Block {
            n: b as u64,
            offset: e.block_offset,
        };
        let rule = rule_for(self.header.flags, e.first_layer.into(), place, || {
            probe_layer1(count, |k, p| {
                let blk = self.block(k)?;
                let mut r = BlockReader::open(model, &blk.header, blk.payload, blk.place)?;
                probe_block(p, &mut r, line)
            })
        })?;
        let blk = self.block(b)?;
        let mut r = BlockReader::open(model, &blk.header, blk.payload, blk.place)?;
        let found = find_in_block(
            rule,
            &blk.header,
            &mut r,
            line,
            layer,
            place,
            b + 1 == count,
        )?;
        let Some(Found::Inside(n, at)) = found else {
            return Ok(None);
        };
        let line: &'l LineBuf = line;
        Ok(Some(reader(
            blk.header.decoded_offset.saturating_add(at),
            &line[..n],
            Some((r, b)),
            None,
        )))
    }
}
