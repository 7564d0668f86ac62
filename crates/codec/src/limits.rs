//! Decoder limits: bounds on what a (possibly hostile) file header may make
//! the decoder allocate (the type lives in `gcz-core`, shared with the
//! embedded decoder; see [`Limits::EMBEDDED`]).

pub use gcz_core::Limits;
