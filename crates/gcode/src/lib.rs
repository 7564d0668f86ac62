//! # gcz-gcode: the G-code front end of gcz
//!
//! This crate is the first stage of every gcz pipeline: it turns raw bytes
//! into lines, lines into tokens, tokens into machine state and moves. It is
//! **lossless** (every byte of the input belongs to exactly one line and one
//! token, so the input can always be written back byte for byte) and
//! **zero-copy** (lines and tokens are ranges into your buffer).
//!
//! | stage | API | notes |
//! |---|---|---|
//! | lines | [`lines`] (zero-copy iterator over a buffer / mmap), [`LineReader`] (streaming, bounded memory) | `\n`, `\r\n`, no final newline; a lone `\r` stays in the text |
//! | numbers | [`Number`] | keeps the exact text (`+`, `-0`, `007`, `.5`, `5.`, trailing zeros) and the value |
//! | tokens | [`Parser::parse`] -> [`Token`]s of a [`TokenKind`] | words, `N`, `*`, `;`/`( )` comments, `%`, string args, Klipper extended commands, other bytes |
//! | helpers | [`command`], [`param`], [`extended_command`], [`extended_param`], [`checksum`], [`verify_checksum`], [`thumbnail_marker`] | |
//! | state | [`MachineState::apply`] -> [`Motion`]; [`HeightTracker`] | G90/G91, M82/M83, G92, G20/G21, G0-G3, G28, heights of extruding moves |
//! | layers | [`layers::LayerRule`], [`layers::LayerTracker`] | the layer numbering of every gcz tool (`.gcz` index, `cat`/`send --from-layer`, `info`) |
//!
//! ```
//! use gcz_gcode::{command, lines, HeightTracker, MachineState, Parser, TokenKind};
//!
//! let src = b"G21\nM83\nG1 Z0.2 F600\nG1 X10 Y0 E0.5 ; first\r\nG1 Z0.6\nG0 X0\nG1 Z0.4\nG1 X10 E0.5";
//! let mut parser = Parser::new();
//! let mut state = MachineState::new();
//! let mut layers = HeightTracker::new();
//! let mut out = Vec::new();
//! let mut heights = Vec::new();
//! for line in lines(src) {
//!     let tokens = parser.parse(line.text);
//!     if let Some(m) = state.apply(line.text, tokens) {
//!         if let Some(l) = layers.feed(&m) {
//!             heights.push(l.z);
//!         }
//!     }
//!     // write the line back from its tokens: lossless
//!     for t in tokens {
//!         out.extend_from_slice(t.bytes(line.text));
//!     }
//!     out.extend_from_slice(line.ending.as_bytes());
//! }
//! assert_eq!(out, src);
//! assert_eq!(heights, [0.2, 0.4]); // the z-hop to 0.6 is not a layer
//!
//! let t = parser.parse(b"N12 g1 X-.5*87");
//! assert_eq!(t[0].kind, TokenKind::LineNumber);
//! let (letter, number) = command(t, b"").unwrap();
//! assert_eq!((letter, number.as_int()), (b'G', Some(1)));
//! assert_eq!(t[4].number.unwrap().to_vec(), b"-.5"); // exact text kept
//! assert_eq!(t[4].number.unwrap().value(), -0.5);
//! ```
//!
//! Without its default `std` feature the crate is `#![no_std]` + `alloc`:
//! everything above except [`LineReader`] and its `Error` (they read an
//! `io::BufRead`). gcz-core depends on it that way to run the layer rule on
//! a board.
//!
//! Tokenizing is hand-written byte scanning (it must run at hundreds of
//! MB/s); nom is used for the small structured sub-grammars (thumbnail
//! markers).

#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

pub mod layers;
mod lines;
mod number;
mod state;
mod thumbnail;
mod token;

pub use lines::{lines, Ending, Line, Lines, DEFAULT_MAX_LINE};
#[cfg(feature = "std")]
pub use lines::{Error, LineReader};
pub use number::{Number, POW10};
pub use state::{ArcParams, HeightTracker, Layer, LineApply, MachineState, Motion, MotionKind};
pub use thumbnail::{thumbnail_marker, ThumbnailMarker};
pub use token::{
    checksum, command, extended_command, extended_param, param, tokenize_into, verify_checksum,
    Parser, Token, TokenKind, TokenSink,
};

/// The README's examples, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
