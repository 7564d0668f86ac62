//! Little helpers to write and read the container's integers: fixed-width
//! little-endian and LEB128 varints (unsigned; signed ones zigzag-mapped).
//! Reading is bounds-checked: running off the end is an error for `place`.

use crate::{Error, Place, Result};

/// Appends an unsigned LEB128 varint (the container's writer, shared with
/// the block headers `gcz-core` writes).
pub use gcz_core::container::put_varint;

/// Zigzag mapping of signed integers (gcz-entropy's, the one implementation).
pub use gcz_entropy::{unzigzag, zigzag};

/// Appends a zigzag-mapped signed varint.
#[inline]
pub fn put_svarint(out: &mut Vec<u8>, v: i64) {
    put_varint(out, zigzag(v));
}

/// A bounds-checked reader over a byte slice; errors name `place`.
pub struct Cursor<'a> {
    pub buf: &'a [u8],
    pub pos: usize,
    pub place: Place,
}

impl<'a> Cursor<'a> {
    pub fn new(buf: &'a [u8], place: Place) -> Self {
        Cursor { buf, pos: 0, place }
    }

    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    pub fn is_empty(&self) -> bool {
        self.pos >= self.buf.len()
    }

    fn short(&self) -> Error {
        Error::corrupt(self.place, "a field runs past the end of its section")
    }

    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8]> {
        if self.remaining() < n {
            return Err(self.short());
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    pub fn u8(&mut self) -> Result<u8> {
        Ok(self.bytes(1)?[0])
    }

    pub fn u16(&mut self) -> Result<u16> {
        let b = self.bytes(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    pub fn u32(&mut self) -> Result<u32> {
        let b = self.bytes(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    pub fn u64(&mut self) -> Result<u64> {
        let b = self.bytes(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    #[inline]
    pub fn varint(&mut self) -> Result<u64> {
        use gcz_core::container::{get_varint, VarintError};
        get_varint(self.buf, &mut self.pos).map_err(|e| match e {
            VarintError::Short => self.short(),
            VarintError::OutOfRange => Error::corrupt(self.place, "varint out of range"),
        })
    }

    #[inline]
    pub fn svarint(&mut self) -> Result<i64> {
        Ok(unzigzag(self.varint()?))
    }

    /// A varint that must fit in `usize` and be at most `max`.
    pub fn len(&mut self, max: u64, what: &'static str) -> Result<usize> {
        let v = self.varint()?;
        crate::Limits::check(v, max, what, self.place)?;
        usize::try_from(v).map_err(|_| Error::corrupt(self.place, format!("{what} too large")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn varint_roundtrip(v: u64, s: i64) {
            let mut b = Vec::new();
            put_varint(&mut b, v);
            put_svarint(&mut b, s);
            let mut c = Cursor::new(&b, Place::Header);
            prop_assert_eq!(c.varint().unwrap(), v);
            prop_assert_eq!(c.svarint().unwrap(), s);
            prop_assert!(c.is_empty());
        }
    }

    #[test]
    fn varint_errors() {
        let mut c = Cursor::new(&[0x80, 0x80], Place::Header);
        assert!(c.varint().is_err());
        let over = [0xff; 11];
        let mut c = Cursor::new(&over, Place::Header);
        assert!(c.varint().is_err());
        assert_eq!(zigzag(-1), 1);
        assert_eq!(zigzag(1), 2);
        assert_eq!(unzigzag(3), -2);
    }
}
