//! The verbatim model: stream 0 is the block's bytes.

use super::{Kind, RawStream};
use crate::{Error, Place, Result};

#[cfg(feature = "encode")]
pub fn encode(data: &[u8]) -> Vec<RawStream> {
    vec![RawStream {
        id: 0,
        kind: Kind::Bytes,
        data: data.to_vec(),
    }]
}

pub fn decode(
    streams: &[(u8, Vec<u8>)],
    decoded_size: usize,
    place: Place,
    out: &mut Vec<u8>,
) -> Result<()> {
    match streams {
        [(0, b)] if b.len() == decoded_size => {
            out.extend_from_slice(b);
            Ok(())
        }
        _ => Err(Error::corrupt(
            place,
            "verbatim block must hold exactly one stream of the block's size",
        )),
    }
}
