//! The encoder: cuts the input into blocks at layer boundaries, runs the
//! model over each block, codes its streams, and writes header, blocks,
//! index and footer. Memory use is bounded by two blocks (and the layer
//! rule's 2 MiB probe window before the first block), whatever the input
//! size, when fed through [`encode_reader`].

use std::io::{Read, Write};

use xxhash_rust::xxh3::{xxh3_64, Xxh3};

use crate::bgcode::BgcodeOutcome;
use crate::container::{
    frame_block, index_bytes, BlockHeader, FileHeader, Footer, IndexEntry, StreamEntry,
    BLOCK_LAYER1, BLOCK_LAYER_START, BLOCK_MARKER_RUN, BLOCK_MID_LINE, HEADER_LEN, SIZE_UNKNOWN,
    VERSION,
};
use crate::layers::{
    header_flags_for, LayerMode, LayerRule, LayerTracker, MAX_RULE_LINE, PROBE_BYTES,
};
use crate::model::{self, RawStream, MODEL_VERBATIM};
use crate::streams::{encode_stream, StreamOptions, LZMA_PRESET_VERBATIM};
use crate::{Error, Result};

/// Largest block size the encoder accepts (decoders allow 64 MiB by default).
pub const MAX_BLOCK_SIZE: usize = 16 << 20;
/// Least zstd level for the columnar model's text streams (see `code_block`).
const TEXT_ZSTD_LEVEL: i32 = 12;
/// Blocks of at most this many bytes (small files, a file's last block)
/// code their text streams at least at [`SMALL_ZSTD_LEVEL`]. Measured on
/// the corpus: level 16 gives the same median as 19 and 545 bytes more in
/// total (0.01%), and half of a small file's encode time was level 19's
/// optimal parser (the per-file median encode speed rose by 20%); level
/// 12 costs 0.06%.
const SMALL_BLOCK: usize = 1 << 20;
const SMALL_ZSTD_LEVEL: i32 = 16;
/// Least zstd level of the text streams at level fast (measured on the
/// corpus against the default's 12/16, 2026-12-22: 0.4% larger in total,
/// median encode speed 16.9 -> 20.5 MB/s).
const FAST_TEXT_ZSTD_LEVEL: i32 = 6;
/// Input bytes gathered per thread before a batch of blocks is coded.
const BATCH_BYTES: usize = 1 << 20;
/// Blocks in a batch at most.
const MAX_BATCH: usize = 1024;

/// Which model the encoder uses for each block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelChoice {
    /// The columnar G-code model, falling back to verbatim for a block where
    /// verbatim is smaller.
    Auto,
    /// Every block verbatim (zstd of the block): the baseline.
    Verbatim,
    /// The embedded profile (FORMAT.md 7.3): model 3, or model 0 with a
    /// stored stream where that is smaller; no zstd, no entropy-coded
    /// streams, so `gcz-core` (`no_std`, fixed memory) decodes every block.
    /// Use with [`EncodeOptions::embedded`]'s block size so that every
    /// stored block fits [`gcz_core::compact::EMBEDDED_MAX_STORED`].
    Compact,
}

/// Encoder level (`gcz encode --level`, `-1`, `-9`): what [`ModelChoice::Auto`]
/// trades between size and speed. The level is recorded in the file
/// header's flags (FORMAT.md section 2, informational).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Level {
    /// Model 1 (per-letter residual streams, each stored, static rANS or
    /// zstd): on the corpus, decodes 2.5-2.7x faster than the default,
    /// files 14% (median) to 23% (total) larger (docs/codec-measurements.md).
    Fast,
    /// Model 2 (context-coded numbers), 2 MiB blocks.
    #[default]
    Default,
    /// Model 2 with 8 MiB blocks (16 MiB of decoded block at most, which a
    /// decoder must hold), zstd level 19 on every zstd stream and LZMA2
    /// tried on the text streams too: on the corpus 1.1% (median) to 1.5%
    /// (total) smaller than the default, decoding at about its speed and
    /// encoding at 0.56x its speed.
    Max,
}

impl Level {
    /// Every level, fastest first.
    pub const ALL: [Level; 3] = [Level::Fast, Level::Default, Level::Max];

    /// The level's name (`fast`, `default`, `max`).
    pub fn name(self) -> &'static str {
        match self {
            Level::Fast => "fast",
            Level::Default => "default",
            Level::Max => "max",
        }
    }

    /// The level of a name.
    pub fn from_name(s: &str) -> Option<Level> {
        Level::ALL.into_iter().find(|l| l.name() == s)
    }
}

/// The header's level bits for `opts` (FORMAT.md section 2).
fn header_level_bits(opts: &EncodeOptions) -> u16 {
    crate::container::header_level_bits(match opts.model {
        ModelChoice::Auto => opts.level.name(),
        ModelChoice::Compact => "embedded",
        ModelChoice::Verbatim => "verbatim",
    })
}

/// Encoder settings. Same input + same options = same output bytes.
#[derive(Debug, Clone, Copy)]
pub struct EncodeOptions {
    /// Nominal decoded bytes per block; blocks end at the first layer start
    /// after this size, and never exceed twice it.
    pub block_size: usize,
    /// zstd level for the text streams.
    pub zstd_level: i32,
    pub model: ModelChoice,
    /// With [`ModelChoice::Auto`]: which model and stream codings.
    pub level: Level,
}

impl Default for EncodeOptions {
    fn default() -> Self {
        EncodeOptions {
            block_size: 2 << 20,
            zstd_level: 3,
            model: ModelChoice::Auto,
            level: Level::Default,
        }
    }
}

impl EncodeOptions {
    /// The options of a level (block size, zstd level, model).
    pub fn level(level: Level) -> Self {
        match level {
            Level::Max => EncodeOptions {
                block_size: MAX_LEVEL_BLOCK_SIZE,
                zstd_level: 19,
                model: ModelChoice::Auto,
                level,
            },
            _ => EncodeOptions {
                level,
                ..EncodeOptions::default()
            },
        }
    }

    /// The embedded profile (`gcz encode --profile embedded`): model 3 and
    /// blocks of [`EMBEDDED_BLOCK_SIZE`] nominal bytes (at most twice that),
    /// so that every stored block, even a verbatim one, fits the
    /// [`gcz_core::Limits::EMBEDDED`] input buffer.
    pub fn embedded() -> Self {
        EncodeOptions {
            block_size: EMBEDDED_BLOCK_SIZE,
            zstd_level: 3,
            model: ModelChoice::Compact,
            level: Level::Default,
        }
    }
}

/// Nominal block size of the embedded profile (8 KiB, measured: the largest
/// whose worst-case stored block still fits 32 KiB with the model; 6 KiB
/// blocks cost 3.5% in size, 4 KiB 9%).
pub const EMBEDDED_BLOCK_SIZE: usize = gcz_core::compact::EMBEDDED_BLOCK_SIZE;

/// Nominal block size of [`Level::Max`] (8 MiB: 1.0-1.2% smaller than
/// 2 MiB on the 12 MB Cura dragon and the 3 MB PrusaSlicer benchy of the
/// corpus, 16 MiB 0.0-0.2% more; 2026-12-22).
pub const MAX_LEVEL_BLOCK_SIZE: usize = 8 << 20;

/// What an encode produced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EncodeStats {
    pub original_size: u64,
    pub encoded_size: u64,
    pub blocks: u64,
    pub lines: u64,
    /// The last layer's number (FORMAT.md section 6: layers after the start
    /// G-code).
    pub layers: u64,
}

/// A streaming encoder writing a `.gcz` to `W`, driven by [`encode_to`] (a
/// whole buffer) and [`encode_reader`] (a stream), which cut the input into
/// blocks; [`Encoder::finish`] writes the index and footer.
pub struct Encoder<W: Write> {
    w: W,
    opts: EncodeOptions,
    offset: u64,
    index: Vec<IndexEntry>,
    hasher: Xxh3,
    decoded: u64,
    lines: u64,
    /// The file header, until the layer rule is known (it goes into the
    /// header's flags) and the header is written.
    header: Option<FileHeader>,
    /// The layer rule applied line by line (FORMAT.md section 6); decided
    /// from the first [`PROBE_BYTES`] of the input before the first block.
    tracker: LayerTracker,
    mid_line: bool,
    /// Z mode: layer 1 started inside the block being cut (`BLOCK_LAYER1`).
    layer1_inside: bool,
    /// Marker mode: after the first line of the block being cut, the rule
    /// is inside a marker run (`BLOCK_MARKER_RUN`).
    run_after_first: bool,
    /// Model 3's tables, reused from block to block.
    compact: gcz_core::compact::Model,
    /// Threads that code blocks at once (1: in this thread).
    threads: usize,
    /// Decoded offset where the next block will be cut (ahead of `decoded`
    /// while cut blocks wait to be coded).
    cut_at: u64,
    /// A bgcode file's skeleton section, until the header is written.
    skeleton: Vec<u8>,
}

/// A block cut from the input and not yet written.
struct Pending<'a> {
    data: &'a [u8],
    first_layer: u64,
    first_z: f64,
    flags: u32,
}

impl<W: Write> Encoder<W> {
    /// Starts a file. `original_size` is `None` when not known in advance.
    /// The header is written with the first block (its flags hold the layer
    /// rule, which the first bytes of the input decide).
    pub fn new(w: W, opts: EncodeOptions, original_size: Option<u64>) -> Result<Self> {
        if opts.block_size == 0 || opts.block_size > MAX_BLOCK_SIZE {
            return Err(Error::Io(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("block size must be 1..={MAX_BLOCK_SIZE} bytes"),
            )));
        }
        let h = FileHeader {
            version: VERSION,
            flags: 0,
            block_size: opts.block_size as u32,
            original_size: original_size.unwrap_or(SIZE_UNKNOWN),
            skeleton_len: 0,
        };
        Ok(Encoder {
            w,
            opts,
            offset: HEADER_LEN as u64,
            index: Vec::new(),
            hasher: Xxh3::new(),
            decoded: 0,
            lines: 0,
            header: Some(h),
            tracker: LayerTracker::new(LayerRule::LEGACY),
            mid_line: false,
            layer1_inside: false,
            run_after_first: false,
            compact: gcz_core::compact::Model::new(),
            threads: 1,
            cut_at: 0,
            skeleton: Vec::new(),
        })
    }

    /// Makes the file a bgcode file (FORMAT.md section 10): version 3, the
    /// header's bgcode flag, and `section` (a skeleton section) between the
    /// header and block 0. Before any input.
    pub fn with_skeleton(&mut self, section: Vec<u8>) {
        if let Some(h) = self.header.as_mut() {
            h.version = crate::container::VERSION_BGCODE;
            h.skeleton_len = section.len() as u32;
            self.offset = HEADER_LEN as u64 + section.len() as u64;
            self.skeleton = section;
        }
    }

    /// Codes up to `threads` blocks at once (model 2 and verbatim blocks;
    /// the embedded profile's blocks are coded in order). The output is the
    /// same for every thread count.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// Decides the layer rule from `head` (the input's first bytes: at least
    /// [`PROBE_BYTES`] + 1 of them, or all of it with `eof`) and writes the
    /// header.
    fn start(&mut self, head: &[u8], eof: bool) -> Result<()> {
        if let Some(mut h) = self.header.take() {
            let rule = LayerRule::detect(head, eof);
            h.flags = header_flags_for(rule.mode) | header_level_bits(&self.opts);
            if h.skeleton_len > 0 {
                h.flags |= crate::container::HEADER_BGCODE;
            }
            self.w.write_all(&h.to_bytes())?;
            self.w.write_all(&std::mem::take(&mut self.skeleton))?;
            self.tracker = LayerTracker::new(rule);
        }
        Ok(())
    }

    /// The layer rule in use (known once the first block is cut).
    pub fn layer_rule(&self) -> Option<LayerRule> {
        self.header.is_none().then(|| self.tracker.rule())
    }

    /// Bytes the encoder must see past a block start before it cuts the
    /// block (unless the input ends): two blocks, and at least one line the
    /// layer rule looks at.
    fn lookahead(&self) -> usize {
        (2 * self.opts.block_size).max(MAX_RULE_LINE)
    }

    /// Finds where the next block ends in `buf` (which holds more than
    /// [`Encoder::lookahead`] bytes unless `eof`), advancing the layer tracker
    /// over the lines it takes. Returns (cut, first_layer, first_z, layer_start).
    fn cut(&mut self, buf: &[u8], eof: bool) -> (usize, u64, f64, bool) {
        let target = self.opts.block_size;
        let max = 2 * target;
        let base = self.cut_at;
        let mut pos = 0usize;
        let mut first_layer = self.tracker.layer();
        let mut first_z = self.tracker.z();
        let mut layer_start = false;
        let mut mid = self.mid_line;
        while pos < buf.len() {
            let end = match memchr::memchr(b'\n', &buf[pos..]) {
                Some(i) => pos + i + 1,
                None if eof => buf.len(),
                None => pos + max + 1, // an unfinished line: treat as long
            };
            let line = &buf[pos..end.min(buf.len())];
            let at = base + pos as u64;
            let starts = !mid && self.tracker.starts_layer(at, line);
            if pos > 0 && starts && pos >= target {
                break;
            }
            if end > max {
                if pos > 0 {
                    break;
                }
                // One line longer than the maximum block: cut inside it. The
                // layer rule still sees the line whole when it is short
                // enough for the rule to look at (the buffer holds at least
                // MAX_RULE_LINE + 1 bytes here); a longer one it ignores.
                if !mid {
                    self.tracker.feed(at, line);
                    if starts {
                        layer_start = true;
                        first_layer = self.tracker.layer();
                    }
                    first_z = self.tracker.z();
                }
                self.run_after_first = self.tracker.in_marker_run();
                pos = max.min(buf.len());
                self.mid_line = true;
                return (pos, first_layer, first_z, layer_start);
            }
            if !mid {
                self.tracker.feed(at, line);
                if pos == 0 && starts {
                    layer_start = true;
                    first_layer = self.tracker.layer();
                } else if starts
                    && self.tracker.layer() == 1
                    && self.tracker.rule().mode == LayerMode::ZMoves
                {
                    self.layer1_inside = true;
                }
            }
            if self.tracker.layer() == first_layer {
                first_z = self.tracker.z();
            }
            if pos == 0 {
                self.run_after_first = self.tracker.in_marker_run();
            }
            mid = false;
            pos = end;
        }
        self.mid_line = false;
        (pos, first_layer, first_z, layer_start)
    }

    /// Encodes `data` as one block.
    fn write_block(
        &mut self,
        data: &[u8],
        first_layer: u64,
        first_z: f64,
        flags: u32,
    ) -> Result<()> {
        let (model_id, coded) = if self.opts.model == ModelChoice::Compact {
            let s = model::compact::encode_with(&mut self.compact, data);
            let coded = if s.len() < data.len() {
                (model::MODEL_COMPACT, s)
            } else {
                (MODEL_VERBATIM, data.to_vec())
            };
            let entry = StreamEntry {
                id: 0,
                coding: 0,
                raw_len: coded.1.len() as u64,
                coded_len: coded.1.len() as u64,
            };
            (coded.0, vec![(entry, coded.1)])
        } else {
            code_block(&self.opts, data)
        };
        self.write_coded(data, first_layer, first_z, flags, model_id, coded)
    }

    /// Codes the pending blocks (in parallel when there are threads for
    /// it) and writes them in order.
    fn flush(&mut self, pending: &mut Vec<Pending<'_>>) -> Result<()> {
        if self.threads <= 1 || pending.len() <= 1 || self.opts.model == ModelChoice::Compact {
            for p in pending.drain(..) {
                self.write_block(p.data, p.first_layer, p.first_z, p.flags)?;
            }
            return Ok(());
        }
        let opts = self.opts;
        let coded = crate::par::map_in_order(pending, self.threads, |p| code_block(&opts, p.data));
        for (p, (model_id, streams)) in pending.drain(..).zip(coded) {
            self.write_coded(p.data, p.first_layer, p.first_z, p.flags, model_id, streams)?;
        }
        Ok(())
    }

    /// Frames and writes a block whose streams are coded.
    fn write_coded(
        &mut self,
        data: &[u8],
        first_layer: u64,
        first_z: f64,
        flags: u32,
        model_id: u8,
        coded: Vec<(StreamEntry, Vec<u8>)>,
    ) -> Result<()> {
        let lines = memchr::memchr_iter(b'\n', data).count() as u64;
        let h = BlockHeader {
            n: self.index.len() as u64,
            decoded_offset: self.decoded,
            decoded_size: data.len() as u64,
            first_line: self.lines,
            lines,
            first_layer,
            first_z,
            flags,
            model: model_id,
            streams: coded.iter().map(|(e, _)| *e).collect(),
            xxh3: xxh3_64(data),
        };
        let payload: Vec<&[u8]> = coded.iter().map(|(_, b)| b.as_slice()).collect();
        let framed = frame_block(&h.to_bytes(), &payload);
        self.w.write_all(&framed)?;
        self.index.push(h.index_entry(self.offset));
        self.offset += framed.len() as u64;
        self.hasher.update(data);
        self.decoded += data.len() as u64;
        self.lines += lines;
        Ok(())
    }

    /// Writes the index and footer; returns the writer and the statistics.
    pub fn finish(mut self) -> Result<(W, EncodeStats)> {
        // An empty input: the header is still to be written.
        self.start(&[], true)?;
        let idx = index_bytes(&self.index);
        self.w.write_all(&idx)?;
        let f = Footer {
            index_offset: self.offset,
            original_size: self.decoded,
            content_xxh3: self.hasher.digest(),
            blocks: self.index.len() as u32,
        };
        self.w.write_all(&f.to_bytes())?;
        self.w.flush()?;
        let stats = EncodeStats {
            original_size: self.decoded,
            encoded_size: self.offset + idx.len() as u64 + f.to_bytes().len() as u64,
            blocks: self.index.len() as u64,
            lines: self.lines,
            layers: self.tracker.layer(),
        };
        Ok((self.w, stats))
    }

    /// Encodes the blocks of `buf` that are complete; returns how many bytes it consumed.
    /// With `eof`, consumes everything.
    fn push(&mut self, buf: &[u8], eof: bool) -> Result<usize> {
        if self.header.is_some() {
            if !eof && buf.len() <= PROBE_BYTES {
                return Ok(0);
            }
            self.start(buf, eof)?;
        }
        let mut done = 0;
        let keep = self.lookahead();
        let mut pending: Vec<Pending<'_>> = Vec::new();
        let mut pending_bytes = 0usize;
        while done < buf.len() {
            let rest = &buf[done..];
            if !eof && rest.len() <= keep {
                break;
            }
            let was_mid = self.mid_line;
            let (cut, layer, z, layer_start) = self.cut(rest, eof);
            let mut flags = 0;
            if std::mem::take(&mut self.layer1_inside) {
                flags |= BLOCK_LAYER1;
            }
            if std::mem::take(&mut self.run_after_first) {
                flags |= BLOCK_MARKER_RUN;
            }
            if layer_start {
                flags |= BLOCK_LAYER_START;
            }
            if was_mid {
                flags |= BLOCK_MID_LINE;
            }
            pending.push(Pending {
                data: &rest[..cut],
                first_layer: layer,
                first_z: z,
                flags,
            });
            done += cut;
            self.cut_at += cut as u64;
            pending_bytes += cut;
            // At least one block a thread, small blocks gathered up to
            // BATCH_BYTES a thread (starting threads costs more than coding
            // a 4 KiB block); each thread codes one block at a time, so
            // memory stays bounded by the thread count.
            if (pending.len() >= self.threads && pending_bytes >= self.threads * BATCH_BYTES)
                || pending.len() >= MAX_BATCH
            {
                pending_bytes = 0;
                self.flush(&mut pending)?;
            }
        }
        self.flush(&mut pending)?;
        Ok(done)
    }
}

/// A block's model and coded streams.
type CodedBlock = (u8, Vec<(StreamEntry, Vec<u8>)>);

/// Codes `data` as one block with model 2 (or verbatim where that is
/// smaller, or with [`ModelChoice::Verbatim`]): a pure function of the
/// options and the bytes, so blocks can be coded on any thread.
fn code_block(opts: &EncodeOptions, data: &[u8]) -> CodedBlock {
    // Text streams of the columnar model are a small share of the input
    // but a large share of the output: they get at least level
    // TEXT_ZSTD_LEVEL (measured: -9% on PrusaSlicer's comment stream at
    // about the same speed as level 3). Verbatim blocks keep the level.
    let text_level = if opts.level == Level::Fast {
        FAST_TEXT_ZSTD_LEVEL
    } else if data.len() <= SMALL_BLOCK {
        SMALL_ZSTD_LEVEL
    } else {
        TEXT_ZSTD_LEVEL
    };
    // LZMA2 is tried on a verbatim block's stream, except in the zstd
    // baseline (`ModelChoice::Verbatim`); not on the text streams of model
    // 2 (measured on the corpus, 2026-12-22: 0.11 % smaller in total, 1-3.5 %
    // on files under 1 MB, for 8 % more encode and 3 % more decode CPU
    // time; docs/codec-measurements.md).
    let lzma = opts.model != ModelChoice::Verbatim;
    let max = opts.level == Level::Max;
    let fast = opts.level == Level::Fast;
    let so_text = StreamOptions {
        zstd_level: opts.zstd_level.max(text_level),
        zstd_level_ints: opts.zstd_level,
        lzma: max.then_some(LZMA_PRESET_VERBATIM),
        adaptive: !fast,
    };
    let so = StreamOptions {
        zstd_level: opts.zstd_level,
        zstd_level_ints: opts.zstd_level,
        lzma: lzma.then_some(LZMA_PRESET_VERBATIM),
        adaptive: !fast,
    };
    let verbatim = || model::verbatim::encode(data);
    let (model_id, streams): (u8, Vec<RawStream>) = match opts.model {
        ModelChoice::Verbatim | ModelChoice::Compact => (MODEL_VERBATIM, verbatim()),
        ModelChoice::Auto if fast => match model::columnar::encode_with(data, false) {
            Some(s) => (model::MODEL_COLUMNAR, s),
            None => (MODEL_VERBATIM, verbatim()),
        },
        ModelChoice::Auto => match model::columnar_encode(data) {
            Some(ms) => ms,
            None => (MODEL_VERBATIM, verbatim()),
        },
    };
    let coded = if model_id == MODEL_VERBATIM {
        code_streams(&streams, &so)
    } else {
        code_streams(&streams, &so_text)
    };
    if model_id != MODEL_VERBATIM {
        let size: usize = coded.iter().map(|(_, b)| b.len()).sum();
        // Keep verbatim if the model did not pay (random bytes, tiny blocks,
        // G-code the model does not understand). Small blocks are always
        // tried: it is cheap, and the X/Y predictors can bring the columnar
        // size under half without beating a byte compressor. Larger ones
        // when zstd's fastest level, estimated on the block's middle 128 KiB,
        // comes within 1.4x of the model: on the corpus, slicer output is
        // 1.5-3.7x smaller by the model than that estimate, a BambuStudio
        // file of hand-written start G-code and repeated layers 1.24x, and
        // there LZMA2 of the block (about 0.7x zstd -1) beats the model
        // (FORMAT.md section 7.0).
        if size > data.len() / 2 || data.len() < 1 << 16 || zstd_fast_estimate(data) * 5 < size * 7
        {
            let v = code_streams(&verbatim(), &so);
            let vs: usize = v.iter().map(|(_, b)| b.len()).sum();
            if vs < size {
                return (MODEL_VERBATIM, v);
            }
        }
    }
    (model_id, coded)
}

/// Bytes of input that [`zstd_fast_estimate`] compresses.
const ESTIMATE_SAMPLE: usize = 128 << 10;

/// zstd level 1's length for `data`, estimated from its middle
/// [`ESTIMATE_SAMPLE`] bytes (all of it if shorter) and scaled to its
/// length: what a byte compressor finds in the block, at a small share of
/// the encode's time.
fn zstd_fast_estimate(data: &[u8]) -> usize {
    let (a, b) = if data.len() <= ESTIMATE_SAMPLE {
        (0, data.len())
    } else {
        let a = data.len() / 2 - ESTIMATE_SAMPLE / 2;
        (a, a + ESTIMATE_SAMPLE)
    };
    zstd::bulk::compress(&data[a..b], 1).map_or(usize::MAX, |z| z.len() * data.len() / (b - a))
}

fn code_streams(streams: &[RawStream], so: &StreamOptions) -> Vec<(StreamEntry, Vec<u8>)> {
    streams
        .iter()
        .map(|s| {
            let (coding, bytes) = encode_stream(&s.data, s.kind, so);
            (
                StreamEntry {
                    id: s.id,
                    coding: coding as u8,
                    raw_len: s.data.len() as u64,
                    coded_len: bytes.len() as u64,
                },
                bytes,
            )
        })
        .collect()
}

/// Encodes a whole buffer (e.g. a memory-mapped file) to `w`.
pub fn encode_to<W: Write>(input: &[u8], w: W, opts: &EncodeOptions) -> Result<EncodeStats> {
    encode_to_threads(input, w, opts, 1)
}

/// [`encode_to`] with up to `threads` blocks coded at once (same output).
pub fn encode_to_threads<W: Write>(
    input: &[u8],
    w: W,
    opts: &EncodeOptions,
    threads: usize,
) -> Result<EncodeStats> {
    let mut e = Encoder::new(w, *opts, Some(input.len() as u64))?;
    e.set_threads(threads);
    e.push(input, true)?;
    Ok(e.finish()?.1)
}

/// Encodes a whole buffer to `w` as [`encode_to_threads`] does, except a
/// `.bgcode` (`GCDE` magic): that is split into its G-code text, encoded as
/// the content, and a skeleton section from which `gcz decode` rebuilds the
/// exact file (FORMAT.md section 10). A `.bgcode` that is damaged (a CRC
/// mismatch, a truncated block) or that does not read is encoded as bytes,
/// exactly as it is: the outcome says which and why.
pub fn encode_auto<W: Write>(
    input: &[u8],
    w: W,
    opts: &EncodeOptions,
    threads: usize,
) -> Result<(EncodeStats, BgcodeOutcome)> {
    if !gcz_bgcode::is_bgcode(input) {
        return Ok((
            encode_to_threads(input, w, opts, threads)?,
            BgcodeOutcome::NotBgcode,
        ));
    }
    let (skeleton, text) = match gcz_bgcode::split(input) {
        Ok(st) => st,
        Err(e) => {
            let stats = encode_to_threads(input, w, opts, threads)?;
            return Ok((stats, BgcodeOutcome::Bytes(e.to_string())));
        }
    };
    let report = skeleton.report();
    let section = crate::bgcode::section_bytes(&skeleton, input);
    let mut e = Encoder::new(w, *opts, Some(text.len() as u64))?;
    e.set_threads(threads);
    e.with_skeleton(section);
    e.push(&text, true)?;
    let (_, mut stats) = e.finish()?;
    stats.original_size = input.len() as u64;
    Ok((stats, BgcodeOutcome::Split(report)))
}

/// Encodes a whole buffer to a new vector.
pub fn encode(input: &[u8], opts: &EncodeOptions) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(input.len() / 8 + 128);
    encode_to(input, &mut out, opts)?;
    Ok(out)
}

/// Encodes everything `r` yields, holding at most about `max(2 *
/// block_size, 4 KiB) + 64 KiB` of input at a time (`max(2 * block_size, 2
/// MiB) + 64 KiB` until the first block: the layer rule's probe window,
/// FORMAT.md section 6). `progress` is called with the number of input
/// bytes consumed so far.
pub fn encode_reader<R: Read, W: Write>(
    r: R,
    w: W,
    opts: &EncodeOptions,
    original_size: Option<u64>,
    progress: impl FnMut(u64),
) -> Result<EncodeStats> {
    encode_reader_threads(r, w, opts, original_size, 1, progress)
}

/// [`encode_reader`] with up to `threads` blocks coded at once (same
/// output); it holds `threads` times as much input.
pub fn encode_reader_threads<R: Read, W: Write>(
    mut r: R,
    w: W,
    opts: &EncodeOptions,
    original_size: Option<u64>,
    threads: usize,
    mut progress: impl FnMut(u64),
) -> Result<EncodeStats> {
    let mut e = Encoder::new(w, *opts, original_size)?;
    e.set_threads(threads);
    let ahead = |e: &Encoder<W>| e.lookahead() + (threads.max(1) - 1) * 2 * opts.block_size;
    // The first block needs the layer rule's probe window too.
    let mut want = ahead(&e).max(PROBE_BYTES) + 1;
    let mut buf: Vec<u8> = Vec::with_capacity(want + (64 << 10));
    let mut total = 0u64;
    let mut eof = false;
    while !eof {
        while buf.len() < want {
            let old = buf.len();
            buf.resize(old + (64 << 10).max(want - old), 0);
            let n = loop {
                match r.read(&mut buf[old..]) {
                    Ok(n) => break n,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(e.into()),
                }
            };
            buf.truncate(old + n);
            total += n as u64;
            if n == 0 {
                eof = true;
                break;
            }
        }
        let used = e.push(&buf, eof)?;
        buf.drain(..used);
        want = ahead(&e) + 1;
        progress(total);
    }
    Ok(e.finish()?.1)
}
