//! # gcz-entropy: entropy coders for gcz's numeric streams
//!
//! The `.gcz` codec splits G-code into columnar streams of small integers
//! (per-axis coordinate deltas in fixed point, extrusion residuals, feedrate
//! codes, command ids, token-kind ids, lengths). This crate turns such
//! streams into bytes. It has two families:
//!
//! 1. **Adaptive binary range coding** (LZMA-style, carry-less):
//!    [`RangeEncoder`] / [`RangeDecoder`] with models [`BitModel`],
//!    [`BitTree`] (symbols of up to 16 bits) and [`IntModel`] (full-range
//!    signed/unsigned integers binarised as nonzero flag, sign, log2 bucket,
//!    two context-coded mantissa bits and raw low bits, with a caller-chosen
//!    context per value). [`IntStreamModel`] puts an LZ-like
//!    [`MatchModel`] and a [`RepeatPredictor`] in front of an `IntModel`, so
//!    repeats (perimeters layer after layer, infill zig-zags, feedrate
//!    cycles) cost a fraction of a bit. Best compression; models adapt to
//!    each block. [`encode_ints_adaptive`] / [`decode_ints_adaptive`] code a
//!    whole stream with one `IntStreamModel`.
//! 2. **Static rANS** (the speed path): values become a byte token plus raw
//!    extra bits, tokens are coded with one 12-bit frequency table per
//!    stream (stored compactly in the stream header) and 4 interleaved
//!    32-bit rANS states: [`encode_ints_static`] / [`decode_ints_static`],
//!    [`encode_uints_static`], [`encode_bytes_static`] and their decoders.
//!    About 5x faster to decode than the adaptive coder, order-0 only.
//!
//! See the crate README for measured sizes and speeds.
//!
//! ## Example (adaptive, with your own contexts)
//!
//! ```
//! use gcz_entropy::{bucket, IntModel, RangeDecoder, RangeEncoder};
//!
//! // Fixed-point X deltas (units of 0.001 mm).
//! let deltas = [1200i64, -35, 0, 0, 4021, -4021, 7, i64::MIN];
//!
//! let mut enc = RangeEncoder::new();
//! let mut model = IntModel::with_contexts(16);
//! let mut prev = 0;
//! for &d in &deltas {
//!     model.encode(&mut enc, bucket(prev).min(15), d);
//!     prev = d;
//! }
//! let bytes = enc.finish();
//!
//! let mut dec = RangeDecoder::new(&bytes)?;
//! let mut model = IntModel::with_contexts(16);
//! let mut prev = 0;
//! let mut out = Vec::new();
//! for _ in 0..deltas.len() {
//!     let d = model.decode(&mut dec, bucket(prev).min(15));
//!     out.push(d);
//!     prev = d;
//! }
//! dec.finish()?; // Err on truncated / corrupt / over-long input
//! assert_eq!(out, deltas);
//! # Ok::<(), gcz_entropy::Error>(())
//! ```
//!
//! ## Robustness
//!
//! Decoding arbitrary bytes never panics. Decoders take the number of
//! values expected (which the caller has already bounded) and never
//! allocate more than that. Reading past the end of a buffer feeds zeros and
//! is reported as [`Error::Truncated`] by `check`/`finish`.

#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

#[cfg(feature = "std")]
mod bits;
mod intmodel;
mod range;
#[cfg(feature = "std")]
mod rans;
mod stream;

pub use intmodel::{
    bucket, bucket_unsigned, decode_ints_order0, encode_ints_order0, IntCtx, IntModel,
};
pub use range::{BitModel, BitTree, Coder, RangeDecoder, RangeEncoder};
#[cfg(feature = "std")]
pub use rans::{
    decode_bytes_static, decode_ints_static, decode_uints_static, encode_bytes_static,
    encode_ints_static, encode_uints_static, unzigzag, zigzag, RANS_PROB_BITS,
};
pub use stream::{
    decode_ints_adaptive, encode_ints_adaptive, encode_ints_adaptive_with, IntStreamModel,
    MatchModel, RepeatPredictor, StreamConfig,
};

/// Errors from decoding an entropy-coded stream. Offsets are byte offsets
/// into the buffer passed to the decoder.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// The decoder needed bytes past the end of the buffer (which ends at
    /// `offset`).
    #[error("entropy stream truncated: data ends at byte offset {offset} but more was needed")]
    Truncated {
        /// Length of the buffer, where the missing data would have started.
        offset: usize,
    },
    /// The stream is inconsistent at or before `offset`.
    #[error("corrupt entropy stream at byte offset {offset}: {what}")]
    Corrupt {
        /// Byte offset where the problem was detected.
        offset: usize,
        /// What was wrong.
        what: &'static str,
    },
    /// The stream ended at `offset` but the buffer is `len` bytes long.
    #[error("entropy stream ends at byte offset {offset} but the buffer has {len} bytes")]
    TrailingBytes {
        /// Where the stream ended.
        offset: usize,
        /// Length of the buffer.
        len: usize,
    },
}
