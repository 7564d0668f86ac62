//! Plain LSB-first bit writer/reader for the raw "extra bits" of the static
//! coder.

use crate::Error;
use alloc::vec::Vec;

#[derive(Debug, Default, Clone)]
pub(crate) struct BitWriter {
    acc: u64,
    nacc: u32,
    out: Vec<u8>,
}

impl BitWriter {
    pub(crate) fn with_capacity(cap: usize) -> Self {
        BitWriter {
            acc: 0,
            nacc: 0,
            out: Vec::with_capacity(cap),
        }
    }

    /// Writes the low `n` bits of `v`, `n` in 0..=64.
    #[inline]
    pub(crate) fn write(&mut self, v: u64, n: u32) {
        if n > 32 {
            self.write32(v & 0xFFFF_FFFF, 32);
            self.write32(v >> 32, n - 32);
        } else {
            self.write32(v, n);
        }
    }

    #[inline(always)]
    fn write32(&mut self, v: u64, n: u32) {
        debug_assert!(n <= 32);
        let v = if n == 0 {
            0
        } else {
            v & (u64::MAX >> (64 - n))
        };
        self.acc |= v << self.nacc;
        self.nacc += n;
        if self.nacc >= 32 {
            self.out.extend_from_slice(&(self.acc as u32).to_le_bytes());
            self.acc >>= 32;
            self.nacc -= 32;
        }
    }

    /// Pads with zero bits to a byte boundary and returns the bytes.
    pub(crate) fn finish(mut self) -> Vec<u8> {
        while self.nacc > 0 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.nacc = self.nacc.saturating_sub(8);
        }
        self.out
    }
}

/// Reads bits written by [`BitWriter`]. Past the end it yields zeros and
/// remembers the overrun.
#[derive(Debug, Clone)]
pub(crate) struct BitReader<'a> {
    buf: &'a [u8],
    /// Offset of `buf` inside the caller's whole stream, for errors.
    base: usize,
    pos: usize,
    acc: u64,
    nacc: u32,
}

impl<'a> BitReader<'a> {
    pub(crate) fn new(buf: &'a [u8], base: usize) -> Self {
        BitReader {
            buf,
            base,
            pos: 0,
            acc: 0,
            nacc: 0,
        }
    }

    #[inline(always)]
    fn refill(&mut self) {
        // Bring nacc to >= 56 bits.
        if let Some(chunk) = self.buf.get(self.pos..self.pos + 8) {
            let mut b = [0u8; 8];
            b.copy_from_slice(chunk);
            let w = u64::from_le_bytes(b);
            self.acc |= w << self.nacc;
            let take = (63 - self.nacc) >> 3;
            self.pos += take as usize;
            self.nacc += take * 8;
        } else {
            while self.nacc <= 56 {
                // Zero bits past the end; only an error if consumed, which
                // `finish` sees from the bit count.
                let b = self.buf.get(self.pos).copied().unwrap_or(0);
                self.acc |= (b as u64) << self.nacc;
                self.pos += 1;
                self.nacc += 8;
            }
        }
    }

    /// Reads `n` bits, `n` in 0..=32.
    #[inline(always)]
    pub(crate) fn read32(&mut self, n: u32) -> u64 {
        debug_assert!(n <= 32);
        if self.nacc < n {
            self.refill();
        }
        let v = self.acc & ((1u64 << n) - 1);
        self.acc >>= n;
        self.nacc -= n;
        v
    }

    /// Reads `n` bits, `n` in 0..=64.
    #[inline]
    pub(crate) fn read(&mut self, n: u32) -> u64 {
        if n > 32 {
            let lo = self.read32(32);
            let hi = self.read32(n.min(64) - 32);
            lo | (hi << 32)
        } else {
            self.read32(n)
        }
    }

    /// Bytes touched so far (a partly read byte counts).
    pub(crate) fn bytes_consumed(&self) -> usize {
        (self.pos * 8 - self.nacc as usize).div_ceil(8)
    }

    /// Checks that exactly all bytes were used (up to zero padding in the
    /// last byte) and none were invented.
    pub(crate) fn finish(self) -> Result<(), Error> {
        // Bits consumed = pos*8 - nacc (pos may exceed len past the end).
        let consumed_bits = self.pos * 8 - self.nacc as usize;
        let len_bits = self.buf.len() * 8;
        if consumed_bits > len_bits {
            return Err(Error::Truncated {
                offset: self.base + self.buf.len(),
            });
        }
        let used_bytes = consumed_bits.div_ceil(8);
        if used_bytes != self.buf.len() {
            return Err(Error::TrailingBytes {
                offset: self.base + used_bytes,
                len: self.base + self.buf.len(),
            });
        }
        // Padding bits of the last byte must be zero.
        let pad = used_bytes * 8 - consumed_bits;
        if pad > 0 {
            let last = self.buf[used_bytes - 1];
            if last >> (8 - pad) != 0 {
                return Err(Error::Corrupt {
                    offset: self.base + used_bytes - 1,
                    what: "nonzero padding bits",
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_various_widths() {
        let items: Vec<(u64, u32)> = (0..2000u64)
            .map(|i| {
                let n = (i * 7 % 65) as u32;
                let v = i.wrapping_mul(0x9E37_79B9_7F4A_7C15);
                (if n == 64 { v } else { v & ((1u64 << n) - 1) }, n)
            })
            .collect();
        let mut w = BitWriter::with_capacity(0);
        for &(v, n) in &items {
            w.write(v, n);
        }
        let bytes = w.finish();
        let mut r = BitReader::new(&bytes, 0);
        for &(v, n) in &items {
            assert_eq!(r.read(n), v, "width {n}");
        }
        r.finish().unwrap();
    }

    #[test]
    fn overrun_and_trailing() {
        let mut w = BitWriter::with_capacity(0);
        w.write(0b101, 3);
        let bytes = w.finish();
        assert_eq!(bytes, vec![0b101]);
        let mut r = BitReader::new(&bytes, 10);
        r.read(9);
        assert_eq!(r.finish(), Err(Error::Truncated { offset: 11 }));
        let two = [0b101u8, 0];
        let mut r = BitReader::new(&two, 0);
        r.read(3);
        assert!(matches!(r.finish(), Err(Error::TrailingBytes { .. })));
        let bad = [0b1000_0101u8];
        let mut r = BitReader::new(&bad, 0);
        r.read(3);
        assert!(matches!(r.finish(), Err(Error::Corrupt { .. })));
    }
}
