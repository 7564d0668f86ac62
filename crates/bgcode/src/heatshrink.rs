//! heatshrink (LZSS with a bit stream), the compression of bgcode's
//! compression types 2 (window 2^11, lookahead 2^4) and 3 (2^12, 2^4).
//!
//! The stream, most significant bit first: a tag bit `1` and 8 bits of a
//! literal byte, or a tag bit `0`, `window` bits of `offset - 1` and
//! `lookahead` bits of `count - 1` (copy `count` bytes from `offset` bytes
//! back; before the start the window holds zeros). The last byte is padded
//! with zero bits. The decoder is this crate's own, checked; the encoder is
//! the `embedded-heatshrink` crate's port of the C library that libbgcode
//! links, whose output it reproduces byte for byte (tested against the C
//! library through Python's heatshrink2 in `tests/bgcode/check.py`).

use embedded_heatshrink::{HSEFinishRes, HSEPollRes, HSESinkRes, HeatshrinkEncoder};

/// Why a heatshrink stream does not decode to the size its block states.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("heatshrink data decodes to {got} bytes where {want} are stated")]
pub struct SizeMismatch {
    pub got: usize,
    pub want: usize,
}

struct Bits<'a> {
    data: &'a [u8],
    pos: usize,
    bit: u8,
}

impl Bits<'_> {
    fn get(&mut self, n: u8) -> Option<u32> {
        let mut v = 0u32;
        for _ in 0..n {
            let byte = *self.data.get(self.pos)?;
            let b = (byte >> (7 - self.bit)) & 1;
            v = (v << 1) | u32::from(b);
            self.bit += 1;
            if self.bit == 8 {
                self.bit = 0;
                self.pos += 1;
            }
        }
        Some(v)
    }
}

/// Decodes `data` into exactly `size` bytes (output past `size` is
/// dropped, as libbgcode does; fewer is an error).
pub fn decode(
    data: &[u8],
    window: u8,
    lookahead: u8,
    size: usize,
) -> Result<Vec<u8>, SizeMismatch> {
    let mut out = Vec::with_capacity(size.min(data.len().saturating_mul(8)));
    let mut bits = Bits {
        data,
        pos: 0,
        bit: 0,
    };
    'outer: while out.len() < size {
        match bits.get(1) {
            Some(1) => match bits.get(8) {
                Some(b) => out.push(b as u8),
                None => break,
            },
            Some(_) => {
                let (Some(idx), Some(cnt)) = (bits.get(window), bits.get(lookahead)) else {
                    break;
                };
                let offset = idx as usize + 1;
                for _ in 0..=cnt {
                    if out.len() == size {
                        break 'outer;
                    }
                    let b = if offset > out.len() {
                        0
                    } else {
                        out[out.len() - offset]
                    };
                    out.push(b);
                }
            }
            None => break,
        }
    }
    if out.len() != size {
        return Err(SizeMismatch {
            got: out.len(),
            want: size,
        });
    }
    Ok(out)
}

/// Encodes `data` as the C library does with libbgcode's calls (sink, poll,
/// finish, poll).
pub fn encode(data: &[u8], window: u8, lookahead: u8) -> Vec<u8> {
    let mut enc = HeatshrinkEncoder::new(window, lookahead).expect("window 11 or 12, lookahead 4");
    let mut out = Vec::with_capacity(data.len() / 2 + 64);
    let mut buf = vec![0u8; 4096];
    let mut rest = data;
    let mut drain = |enc: &mut HeatshrinkEncoder, out: &mut Vec<u8>| loop {
        match enc.poll(&mut buf) {
            HSEPollRes::Empty(n) => {
                out.extend_from_slice(&buf[..n]);
                break;
            }
            HSEPollRes::More(n) => out.extend_from_slice(&buf[..n]),
            e => unreachable!("heatshrink encoder misuse: {e:?}"),
        }
    };
    while !rest.is_empty() {
        match enc.sink(rest) {
            HSESinkRes::Ok(n) => rest = &rest[n..],
            e => unreachable!("heatshrink encoder misuse: {e:?}"),
        }
        drain(&mut enc, &mut out);
    }
    while enc.finish() == HSEFinishRes::More {
        drain(&mut enc, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn by_hand() {
        // "aaaa": literal 'a' (1 01100001), then a backref offset 1 count 3
        // (0, 11 zero bits of window 11 -> offset-1 = 0, 4 bits 0010).
        let enc = encode(b"aaaa", 11, 4);
        assert_eq!(decode(&enc, 11, 4, 4).unwrap(), b"aaaa");
        assert_eq!(decode(&[0b1011_0000, 0b1000_0000], 11, 4, 1).unwrap(), b"a");
        assert!(decode(&[0b1011_0000], 11, 4, 1).is_err());
        // A backref before the start copies zeros.
        // tag 0, offset-1 = 0 (11 bits), count-1 = 1 (4 bits).
        assert_eq!(decode(&[0, 0b0000_0001], 11, 4, 2).unwrap(), [0, 0]);
    }

    proptest! {
        #[test]
        fn round_trip(data in proptest::collection::vec(prop_oneof![3 => 0u8..4, 1 => any::<u8>()], 0..20000),
                      w in 11u8..=12) {
            let enc = encode(&data, w, 4);
            prop_assert_eq!(decode(&enc, w, 4, data.len()).unwrap(), data);
        }
    }
}
