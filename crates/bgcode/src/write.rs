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

/// Printer metadata keys libbgcode takes from a PrusaSlicer file (those
/// present are written, in this order).
const PRINTER_KEYS: [&str; 14] = [
    "printer_model",
    "filament_type",
    "nozzle_diameter",
    "bed_temperature",
    "brim_width",
    "fill_density",
    "layer_height",
    "temperature",
    "ironing",
    "support_material",
    "max_layer_z",
    "extruder_colour",
    "filament used [mm]",
    "filament used [cm3]",
];
const PRINTER_TAIL: [&str; 3] = [
    "filament used [g]",
    "filament cost",
    "estimated printing time (normal mode)",
];

fn comment_pair(line: &[u8]) -> Option<(String, String)> {
    let s = std::str::from_utf8(line)
        .ok()?
        .trim_end_matches(['\n', '\r']);
    let s = s.strip_prefix("; ")?;
    let (k, v) = s.split_once(" = ")?;
    Some((k.to_string(), v.to_string()))
}

/// A `.bgcode` of a plain G-code file, laid out as libbgcode lays out a
/// PrusaSlicer file: the `; prusaslicer_config` block becomes the slicer
/// metadata, the `; key = value` lines after the G-code (filament used,
/// estimated time) the print metadata, the keys of [`PRINTER_KEYS`] found
/// in either the printer metadata; the file metadata names gcz as producer.
/// Thumbnails stay in the G-code as comments.
pub fn from_gcode(gcode: &[u8], cfg: &Config) -> Vec<u8> {
    let mut body = Vec::with_capacity(gcode.len());
    let mut config: Vec<(String, String)> = Vec::new();
    let mut print: Vec<(String, String)> = Vec::new();
    let mut in_config = false;
    for line in gcode.split_inclusive(|&c| c == b'\n') {
        let t = line.strip_suffix(b"\n").unwrap_or(line);
        if t == b"; prusaslicer_config = begin" {
            in_config = true;
            continue;
        }
        if t == b"; prusaslicer_config = end" {
            in_config = false;
            continue;
        }
        match comment_pair(t) {
            Some(p) if in_config => config.push(p),
            Some(p)
                if p.0.contains("filament used")
                    || p.0.contains("filament cost")
                    || p.0.starts_with("estimated printing time") =>
            {
                print.push(p);
                body.extend_from_slice(line);
            }
            _ if in_config => {}
            _ => body.extend_from_slice(line),
        }
    }
    let get = |k: &str| {
        print
            .iter()
            .chain(config.iter())
            .find(|(key, _)| key == k || key.ends_with(&format!(" {k}")))
            .map(|(_, v)| v.clone())
    };
    let mut printer: Vec<(String, String)> = Vec::new();
    for k in PRINTER_KEYS.iter().chain(PRINTER_TAIL.iter()) {
        if let Some(v) = get(k) {
            printer.push((k.to_string(), v));
        }
    }
    let ini_of = |v: &[(String, String)]| {
        let pairs: Vec<(&str, &str)> = v.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        ini(&pairs)
    };
    let producer = format!("gcz {}", env!("CARGO_PKG_VERSION"));
    write_with(
        &body,
        &ini(&[("Producer", producer.as_str())]),
        &ini_of(&printer),
        &[],
        &ini_of(&print),
        &ini_of(&config),
        cfg,
    )
}
