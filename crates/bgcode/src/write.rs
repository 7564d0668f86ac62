//! Writing a `.bgcode` from G-code text.

use crate::{block_type, compression, encode_gcode, encoding, write_block};

/// Block parameters for writing: PrusaSlicer's defaults by default
/// (libbgcode's `BinarizerConfig`): heatshrink 12/4 over MeatPack with
/// comments for G-code, deflate for the slicer metadata, the other
/// metadata uncompressed, CRC32.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    pub gcode_compression: u16,
    pub gcode_encoding: u16,
    pub slicer_compression: u16,
    pub metadata_compression: u16,
    pub checksum_type: u16,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            gcode_compression: compression::HEATSHRINK_12_4,
            gcode_encoding: encoding::MEATPACK_COMMENTS,
            slicer_compression: compression::DEFLATE,
            metadata_compression: compression::NONE,
            checksum_type: 1,
        }
    }
}

/// libbgcode's G-code cache size: a block is cut once its text reaches it.
pub const GCODE_BLOCK_TEXT: usize = 65535;

fn ini(pairs: &[(&str, &str)]) -> Vec<u8> {
    let mut v = Vec::new();
    for (k, val) in pairs {
        v.extend_from_slice(k.as_bytes());
        v.push(b'=');
        v.extend_from_slice(val.as_bytes());
        v.push(b'\n');
    }
    v
}

/// A `.bgcode` of `gcode` with the given file metadata, empty printer,
/// print and slicer metadata, and G-code blocks of whole lines cut once they
/// reach [`GCODE_BLOCK_TEXT`] bytes.
pub fn write_gcode(gcode: &[u8], file_metadata: &[(&str, &str)], cfg: &Config) -> Vec<u8> {
    write_with(gcode, &ini(file_metadata), b"", &[], b"", b"", cfg)
}

/// A `.bgcode` from its parts: INI data of the file, printer, print and
/// slicer metadata, thumbnails as (params, image bytes), and the G-code.
pub fn write_with(
    gcode: &[u8],
    file_md: &[u8],
    printer_md: &[u8],
    thumbnails: &[([u8; 6], Vec<u8>)],
    print_md: &[u8],
    slicer_md: &[u8],
    cfg: &Config,
) -> Vec<u8> {
    let ct = cfg.checksum_type;
    let mut out = Vec::with_capacity(gcode.len() / 3 + 1024);
    out.extend_from_slice(&crate::MAGIC);
    out.extend_from_slice(&1u32.to_le_bytes());
    out.extend_from_slice(&ct.to_le_bytes());
    let mc = cfg.metadata_compression;
    let ini_param = [0u8, 0];
    write_block(
        &mut out,
        block_type::FILE_METADATA,
        mc,
        &ini_param,
        file_md,
        ct,
    );
    write_block(
        &mut out,
        block_type::PRINTER_METADATA,
        mc,
        &ini_param,
        printer_md,
        ct,
    );
    for (p, img) in thumbnails {
        write_block(
            &mut out,
            block_type::THUMBNAIL,
            compression::NONE,
            p,
            img,
            ct,
        );
    }
    write_block(
        &mut out,
        block_type::PRINT_METADATA,
        mc,
        &ini_param,
        print_md,
        ct,
    );
    write_block(
        &mut out,
        block_type::SLICER_METADATA,
        cfg.slicer_compression,
        &ini_param,
        slicer_md,
        ct,
    );
    let enc = cfg.gcode_encoding.to_le_bytes();
    let mut start = 0;
    let flush = |out: &mut Vec<u8>, t: &[u8]| {
        if !t.is_empty() {
            write_block(
                out,
                block_type::GCODE,
                cfg.gcode_compression,
                &enc,
                &encode_gcode(cfg.gcode_encoding, t, &[]),
                ct,
            );
        }
    };
    let mut pos = 0;
    for line in gcode.split_inclusive(|&c| c == b'\n') {
        pos += line.len();
        if pos - start >= GCODE_BLOCK_TEXT {
            flush(&mut out, &gcode[start..pos]);
            start = pos;
        }
    }
    flush(&mut out, &gcode[start..]);
    out
}
