//! # gcz-core: the `no_std` decoding core of `.gcz`
//!
//! The last stage of the `.gcz` pipeline as a small board runs it: slice-based
//! parsing of the container (file header, block headers, CRC32 of blocks,
//! index and footer, FORMAT.md sections 2-5; `gcz-codec` re-exports this as
//! `gcz_codec::container`) and the decoder of **model 3, "compact"**
//! (FORMAT.md 7.3), the model `gcz encode --profile embedded` writes. It is
//! `#![no_std]` with `alloc`, and decodes with a fixed amount of memory:
//! one [`compact::Model`] (its tables, [`compact::Model::HEAP_BYTES`]
//! bytes, allocated once), the caller's output buffer of any size (lines
//! need not fit in it) and, when blocks are read from a file rather than
//! memory, one stored block ([`Limits::EMBEDDED`]:
//! [`compact::EMBEDDED_MAX_STORED`] bytes).
//!
//! Three ways in, all without further allocation:
//! * [`compact::BlockReader`]: one block from its stream (or
//!   [`compact::BlockReader::open`] from a parsed [`RawBlock`]), read in
//!   pieces of any size or line by line;
//! * [`GczSource`] over any [`ReadAt`] storage (an SD card): header, footer,
//!   index CRC streamed, index entries read on demand for the seeks
//!   (`block_for_layer`/`_line`/`_offset`), one block at a time read into
//!   the caller's buffer and checked;
//! * [`GczFile`] / [`FileReader`]: the same over a file in memory (mapped
//!   flash), front to back with the whole-content xxh3;
//! * [`GczSource::seek_layer`] / [`GczFile::seek_layer`] ([`seek`]): from
//!   the first line of a layer (a print resumed at layer N), found inside
//!   its block with gcz-gcode's layer rule (gcz-gcode without `std`) and
//!   one line buffer of [`SEEK_LINE`] bytes.
//!
//! Model 0 blocks with a stored stream are decoded too (the embedded encoder
//! writes them for data the G-code model does not fit); other models and
//! zstd/entropy-coded streams need `gcz-codec` ([`Error::Unsupported`]).
//!
//! ```
//! use gcz_core::compact::{self, Coder, Format, Model, BlockReader};
//! use gcz_core::Place;
//! use gcz_entropy::RangeEncoder;
//!
//! // Encode one block by hand with the shared model ("G1 X10.5\n"); the
//! // real tokenizer is gcz-codec's model/compact.rs.
//! let mut m = Model::new();
//! let mut enc = RangeEncoder::new();
//! m.symbol(&mut enc, compact::SYM_FIELD + (b'G' - b'A'));
//! m.number(&mut enc, (b'G' - b'A') as usize, 1, Format::default());
//! m.symbol(&mut enc, compact::SYM_FIELD_SP + (b'X' - b'A'));
//! let f = Format { decimals: 1, fixed: false, omit_zero: false };
//! m.number(&mut enc, (b'X' - b'A') as usize, 105, f);
//! m.symbol(&mut enc, compact::SYM_LF);
//! let stream = enc.finish();
//!
//! let text = b"G1 X10.5\n";
//! let xxh3 = xxhash_rust::xxh3::xxh3_64(text);
//! let place = Place::Block { n: 0, offset: 32 };
//! let mut dec_model = Model::new();
//! let mut r = BlockReader::new(&mut dec_model, &stream, text.len() as u64, Some(xxh3), place)?;
//! let mut line = [0u8; 4]; // any size: lines come out in pieces
//! let mut out = Vec::new();
//! loop {
//!     let n = r.read(&mut line)?;
//!     if n == 0 { break; } // end of block, stream and xxh3 checked
//!     out.extend_from_slice(&line[..n]);
//! }
//! assert_eq!(out, text);
//! # Ok::<(), gcz_core::Error>(())
//! ```

#![no_std]

extern crate alloc;

pub mod compact;
pub mod container;
mod crc;
pub mod engine;
mod error;
pub mod file;
mod limits;
pub mod seek;
pub mod source;

pub use error::{Error, Place, Result};
pub use file::{FileReader, GczFile, RawBlock};
pub use limits::Limits;
pub use seek::{LayerReader, LineBuf, SourceSeek, SEEK_LINE};
pub use source::{find_layer, find_line, find_offset, GczSource, ReadAt};
