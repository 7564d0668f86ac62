//! The `.gcz` container: file header, block framing, block index and footer,
//! exactly as FORMAT.md specifies them. The slice-based parsing and writing
//! live in the `no_std` decoding core, `gcz_core::container`, so that a
//! small board parses exactly what this crate writes; this module re-exports
//! it (its errors convert into [`crate::Error`] with `?`).

pub use gcz_core::container::*;
