//! `.bgcode` inputs (FORMAT.md section 10): a `.gcz` of a Prusa binary
//! G-code stores its G-code text as the content (blocks, index and footer
//! as for any G-code) and a skeleton section after the file header from
//! which gcz-bgcode rebuilds the exact `.bgcode`.
//!
//! Section: `"GCZS"`, `u32 raw_len` (the skeleton's bytes), `u64
//! bgcode_size`, `u64 bgcode_xxh3` (of the rebuilt `.bgcode`), one zstd
//! frame of the skeleton, `u32 crc` (CRC32 of everything before it).

use gcz_bgcode::Skeleton;
use xxhash_rust::xxh3::xxh3_64;

use crate::{Error, Place, Result};

/// Tag of the skeleton section.
pub const SECTION_MAGIC: [u8; 4] = *b"GCZS";
/// Fixed bytes of the section besides the zstd frame.
const FIXED: usize = 4 + 4 + 8 + 8 + 4;

/// A parsed skeleton section.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Section {
    pub skeleton: Skeleton,
    /// Size and XXH3-64 of the `.bgcode` the skeleton rebuilds.
    pub bgcode_size: u64,
    pub bgcode_xxh3: u64,
    /// Stored size of the skeleton (the zstd frame).
    pub stored_len: usize,
}

fn bad(what: impl Into<String>) -> Error {
    Error::corrupt(Place::Header, format!("bgcode skeleton: {}", what.into()))
}

/// The section for `skeleton`, which rebuilds `bgcode`.
#[cfg(feature = "encode")]
pub fn section_bytes(skeleton: &Skeleton, bgcode: &[u8]) -> Vec<u8> {
    let raw = skeleton.to_bytes();
    let z = zstd::bulk::compress(&raw, 19).expect("zstd into memory");
    let mut out = Vec::with_capacity(FIXED + z.len());
    out.extend_from_slice(&SECTION_MAGIC);
    out.extend_from_slice(&(raw.len() as u32).to_le_bytes());
    out.extend_from_slice(&(bgcode.len() as u64).to_le_bytes());
    out.extend_from_slice(&xxh3_64(bgcode).to_le_bytes());
    out.extend_from_slice(&z);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Parses and checks a section (CRC first; the skeleton's size is bounded
/// by `max` before it is decompressed).
pub fn parse_section(b: &[u8], max: u64) -> Result<Section> {
    if b.len() < FIXED || b[..4] != SECTION_MAGIC {
        return Err(bad("no GCZS section after the header"));
    }
    let n = b.len();
    let crc = u32::from_le_bytes(b[n - 4..].try_into().expect("4 bytes"));
    if crc32fast::hash(&b[..n - 4]) != crc {
        return Err(gcz_core::Error::Checksum {
            place: Place::Header,
            what: "bgcode skeleton CRC32",
        }
        .into());
    }
    let raw_len = u32::from_le_bytes(b[4..8].try_into().expect("4 bytes")) as usize;
    if raw_len as u64 > max {
        return Err(bad("larger than the limit"));
    }
    let bgcode_size = u64::from_le_bytes(b[8..16].try_into().expect("8 bytes"));
    let bgcode_xxh3 = u64::from_le_bytes(b[16..24].try_into().expect("8 bytes"));
    let z = &b[24..n - 4];
    let raw = zstd::bulk::decompress(z, raw_len).map_err(|e| bad(format!("zstd: {e}")))?;
    if raw.len() != raw_len {
        return Err(bad("decompresses to another size"));
    }
    let skeleton = Skeleton::from_bytes(&raw).map_err(|e| bad(e.to_string()))?;
    Ok(Section {
        skeleton,
        bgcode_size,
        bgcode_xxh3,
        stored_len: z.len(),
    })
}

impl Section {
    /// The `.bgcode`, rebuilt from the skeleton and the G-code text, checked
    /// against the section's size and XXH3.
    pub fn rebuild(&self, text: &[u8]) -> Result<Vec<u8>> {
        let out = gcz_bgcode::rebuild(&self.skeleton, text).map_err(|e| bad(e.to_string()))?;
        if out.len() as u64 != self.bgcode_size || xxh3_64(&out) != self.bgcode_xxh3 {
            return Err(gcz_core::Error::Checksum {
                place: Place::Header,
                what: "XXH3 of the rebuilt .bgcode",
            }
            .into());
        }
        Ok(out)
    }

    /// The plain G-code libbgcode's binary-to-ascii writes for the file.
    pub fn to_ascii(&self, text: &[u8]) -> Result<Vec<u8>> {
        gcz_bgcode::ascii::to_ascii(&self.skeleton, text).map_err(|e| bad(e.to_string()))
    }
}

/// What `encode_auto` did with a `.bgcode` input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BgcodeOutcome {
    /// Not a `.bgcode` (no `GCDE` magic): encoded as it is.
    NotBgcode,
    /// Stored as text + skeleton; how many blocks rebuilt from content.
    Split(gcz_bgcode::SplitReport),
    /// A `.bgcode` that is damaged or that gcz-bgcode cannot read: stored
    /// as bytes, exactly; the reason.
    Bytes(String),
}
