//! CRC32 (IEEE) of the container's blocks, index and footer. By default
//! crc32fast's; with the feature `small-crc`, a bytewise table of 1 KiB
//! instead of crc32fast's 16 KiB one (`no_std` builds use its
//! slice-by-16 table): about 15 KB less flash on a board, a few more
//! instructions per stored byte (the stored bytes are a seventh of the
//! decoded ones). Same values either way (tested).

#[cfg(not(feature = "small-crc"))]
pub use crc32fast::{hash, Hasher};
#[cfg(feature = "small-crc")]
pub use small::{hash, Hasher};

#[cfg_attr(not(feature = "small-crc"), allow(dead_code))]
mod small {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };

    /// Streaming CRC32 (the subset of `crc32fast::Hasher` the crate uses).
    #[derive(Clone)]
    pub struct Hasher(u32);

    impl Hasher {
        pub fn new() -> Self {
            Hasher(!0)
        }

        pub fn update(&mut self, bytes: &[u8]) {
            let mut c = self.0;
            for &b in bytes {
                c = TABLE[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8);
            }
            self.0 = c;
        }

        pub fn finalize(self) -> u32 {
            !self.0
        }
    }

    /// CRC32 of `bytes`.
    pub fn hash(bytes: &[u8]) -> u32 {
        let mut h = Hasher::new();
        h.update(bytes);
        h.finalize()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_small_table_gives_crc32fast_values() {
        let mut data = alloc::vec::Vec::new();
        let mut x = 0x1234_5678u32;
        for _ in 0..5000 {
            x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            data.push((x >> 16) as u8);
        }
        assert_eq!(super::small::hash(b"123456789"), 0xCBF4_3926);
        for n in [0, 1, 7, 255, 256, 4999, 5000] {
            assert_eq!(
                super::small::hash(&data[..n]),
                crc32fast::hash(&data[..n]),
                "{n}"
            );
        }
        let mut h = super::small::Hasher::new();
        h.update(&data[..1000]);
        h.update(&data[1000..]);
        assert_eq!(h.finalize(), crc32fast::hash(&data));
    }
}
