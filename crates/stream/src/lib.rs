//! gcz-stream: the streaming `.gcz` decoder for firmware and sender tools.
//!
//! A printer or print server holds a `.gcz` and turns it back into G-code
//! as it prints: from the start, or — after a power loss — from a layer, a
//! line or a byte offset. [`Decoder`] pulls one block at a time from any
//! `io::Read`, checks it (CRC32 of the stored bytes, xxh3 of the decoded
//! ones) and hands out its lines ([`Decoder::next_line`]) or bytes
//! (`io::Read` / `io::BufRead`). Memory is bounded by the blocks (see
//! [`Decoder`]), not by the file.
//!
//! With `R: Read + Seek`, [`Decoder::open_seekable`] uses the block index
//! (FORMAT.md section 5) for [`Decoder::seek_to_layer`],
//! [`Decoder::seek_to_line`], [`Decoder::seek_to_offset`] and
//! [`Decoder::seek_to_position`]; [`Decoder::position`] gives a
//! [`Position`] a firmware can persist and resume from.
//!
//! ```
//! use std::io::{Cursor, Read};
//! use gcz_codec::{encode, EncodeOptions};
//! use gcz_stream::Decoder;
//!
//! let gcode = b"G28\n;LAYER_CHANGE\nG1 Z0.2\nG1 X1 E1\n;LAYER_CHANGE\nG1 Z0.4\nG1 X2 E2\n";
//! let gcz = encode(gcode, &EncodeOptions::default()).unwrap();
//!
//! // Line by line, each line with its "\n".
//! let mut d = Decoder::open(&gcz[..]).unwrap();
//! let mut lines = Vec::new();
//! while let Some(line) = d.next_line().unwrap() {
//!     lines.push(line.to_vec());
//! }
//! assert_eq!(lines[0], b"G28\n");
//! assert_eq!(lines.concat(), gcode);
//!
//! // Resume at layer 2 (the second ";LAYER_CHANGE").
//! let mut d = Decoder::open_seekable(Cursor::new(&gcz)).unwrap();
//! d.seek_to_layer(2).unwrap();
//! let p = d.position().unwrap();
//! assert_eq!((p.line, p.layer, p.offset), (4, 2, 35));
//! let mut rest = Vec::new();
//! d.read_to_end(&mut rest).unwrap();
//! assert_eq!(rest, &gcode[35..]);
//!
//! // A saved position resumes exactly there.
//! d.seek_to_position(&p).unwrap();
//! assert_eq!(d.next_line().unwrap(), Some(&b";LAYER_CHANGE\n"[..]));
//! ```

mod decoder;
mod error;
pub mod layers;

pub use decoder::{Decoder, Position, DEFAULT_MAX_LINE};
pub use error::{Error, Result};
pub use gcz_codec::Limits;
/// The `no_std` decoding core (container parsing, model 3 of the embedded
/// profile), for callers that want its slice-based API without a
/// dependency of their own.
pub use gcz_core;
