//! gcz-core's `no_std` layer seek (`GczSource::seek_layer`,
//! `GczFile::seek_layer`) against gcz-stream's `Decoder::seek_to_layer`:
//! for every layer of embedded-profile files (testdata, corpus files when
//! the corpus is there, generated files with long lines), the core's output
//! is the tail of the decoded file from where gcz-stream seeks, byte for
//! byte; a layer past the end is `None` (gcz-stream: out of range); damage
//! is an error naming the block.

use std::io::Cursor;

use gcz_codec::EncodeOptions;
use gcz_stream::gcz_core::compact::Model;
use gcz_stream::gcz_core::seek::{layer_mode, LineBuf, SEEK_LINE};
use gcz_stream::gcz_core::{Error, GczFile, GczSource, Limits};
use gcz_stream::Decoder;

mod common;
use common::inputs;

/// Where gcz-stream's seek to `layer` puts the decoder (decoded offset),
/// `None` if it reports the layer out of range.
fn stream_offset(gcz: &[u8], layer: u64) -> Option<u64> {
    let mut d = Decoder::open_seekable(Cursor::new(gcz)).unwrap();
    match d.seek_to_layer(layer) {
        Ok(()) => Some(d.position().unwrap().offset),
        Err(gcz_stream::Error::OutOfRange { .. }) => None,
        Err(e) => panic!("layer {layer}: {e}"),
    }
}

/// The core's slice seek: (offset, bytes to the end of the file, or the
/// first of them once `max_out` are collected).
fn file_seek(
    gcz: &[u8],
    layer: u64,
    limits: Limits,
    max_out: usize,
) -> Result<Option<(u64, Vec<u8>)>, Error> {
    let f = GczFile::open(gcz, limits)?;
    let mut m = Model::new();
    let mut line: LineBuf = [0; SEEK_LINE];
    let Some(mut r) = f.seek_layer(layer, &mut m, &mut line)? else {
        return Ok(None);
    };
    let mut out = Vec::new();
    let mut b = [0u8; 61];
    loop {
        let n = r.read(&mut b)?;
        if n == 0 || out.len() >= max_out {
            return Ok(Some((r.offset, out)));
        }
        out.extend_from_slice(&b[..n]);
    }
}

/// The core's storage seek, the board's loop: the layer's block through
/// `SourceSeek`, then the following blocks one by one through the same
/// input buffer and model. At most `max_out` bytes are collected.
fn source_seek(
    gcz: &[u8],
    layer: u64,
    limits: Limits,
    max_out: usize,
) -> Result<Option<(u64, Vec<u8>)>, Error> {
    let mut src = GczSource::open(gcz, limits)?;
    let mut input = vec![0u8; limits.max_block_stored.min(1 << 24) as usize];
    let mut model = Model::new();
    let mut line: LineBuf = [0; SEEK_LINE];
    let mut out = Vec::new();
    let mut b = [0u8; 96];
    let (offset, next) = {
        let Some(mut s) = src.seek_layer(layer, &mut input, &mut model, &mut line)? else {
            return Ok(None);
        };
        loop {
            let n = s.read(&mut b)?;
            if n == 0 {
                break;
            }
            out.extend_from_slice(&b[..n]);
        }
        (s.offset, s.block + 1)
    };
    for i in next..src.block_count() {
        if out.len() >= max_out {
            break;
        }
        let blk = src.read_block(i, &mut input)?;
        let mut r = gcz_stream::gcz_core::compact::BlockReader::open(
            &mut model,
            &blk.header,
            blk.payload,
            blk.place,
        )?;
        loop {
            let n = r.read(&mut b)?;
            if n == 0 {
                break;
            }
            out.extend_from_slice(&b[..n]);
        }
    }
    Ok(Some((offset, out)))
}

/// Checks every layer of `gcode` encoded with `opts`; returns (layers,
/// seeks inside a block, of those in layer 0's blocks of a Z-mode file).
fn check_all_layers(
    name: &str,
    gcode: &[u8],
    opts: &EncodeOptions,
    limits: Limits,
) -> (u64, u64, u64) {
    let gcz = gcz_codec::encode(gcode, opts).unwrap();
    let f = GczFile::open(&gcz, limits).unwrap();
    let z_mode = layer_mode(f.header.flags) == gcz_codec::layers::LayerMode::ZMoves;
    let (mut inside, mut probed) = (0, 0);
    // Full tails for small files; for larger ones every 8th layer and the
    // last in full, the others to the end of the block after the layer's.
    let full_all = gcode.len() <= 200_000;
    let mut layer = 0u64;
    loop {
        let want = stream_offset(&gcz, layer);
        let max_out = if full_all || layer.is_multiple_of(8) {
            usize::MAX
        } else {
            20_000
        };
        let got = file_seek(&gcz, layer, limits, max_out).unwrap();
        let Some(at) = want else {
            assert_eq!(got, None, "{name}: layer {layer} past the end");
            let s = source_seek(&gcz, layer, limits, usize::MAX).unwrap();
            assert_eq!(s, None, "{name}: layer {layer} past the end (source)");
            break;
        };
        let (off, tail) = got.unwrap_or_else(|| panic!("{name}: layer {layer} not found"));
        assert_eq!(off, at, "{name}: layer {layer} offset");
        let end = (at as usize + tail.len()).min(gcode.len());
        assert!(tail == gcode[at as usize..end], "{name}: layer {layer}");
        if max_out == usize::MAX {
            assert_eq!(end, gcode.len(), "{name}: layer {layer} short");
        }
        let (soff, stail) = source_seek(&gcz, layer, limits, max_out)
            .unwrap()
            .unwrap_or_else(|| panic!("{name}: layer {layer} not found (source)"));
        assert_eq!(soff, at, "{name}: layer {layer} offset (source)");
        let end = (at as usize + stail.len()).min(gcode.len());
        assert!(
            stail == gcode[at as usize..end],
            "{name}: layer {layer} (source)"
        );
        if max_out == usize::MAX {
            assert_eq!(end, gcode.len(), "{name}: layer {layer} (source) short");
        }
        let b = f.block_for_layer(layer).unwrap();
        let e = f.entry(b).unwrap();
        if layer > 0 && e.decoded_offset != at {
            inside += 1;
            probed += u64::from(z_mode && e.first_layer == 0);
        }
        layer += 1;
    }
    eprintln!("{name}: {layer} layers, {inside} inside a block, {probed} through the probe");
    (layer, inside, probed)
}

#[test]
fn every_layer_matches_gcz_stream() {
    let (mut inside, mut probed, mut files) = (0, 0, 0);
    for src in inputs(&[
        "generated/slic3r/calibration_cube25_0.2_rectilinear.gcode",
        "generated/curaengine/vase_0.2_spiralize.gcode",
    ]) {
        let gcode = std::fs::read(&src).unwrap();
        let name = src.file_name().unwrap().to_string_lossy().into_owned();
        let (n, i, p) =
            check_all_layers(&name, &gcode, &EncodeOptions::embedded(), Limits::EMBEDDED);
        assert!(n > 1, "{name}: layers");
        inside += i;
        probed += p;
        files += 1;
    }
    // Bigger blocks: more layers begin inside one.
    let src = common::testdata("slic3r_pyramid.gcode");
    let gcode = std::fs::read(&src).unwrap();
    let opts = EncodeOptions {
        block_size: 64 << 10,
        ..EncodeOptions::embedded()
    };
    let (_, i, p) = check_all_layers("pyramid 64K", &gcode, &opts, Limits::DEFAULT);
    assert!(files >= 5);
    assert!(inside + i > 20 && probed + p > 0, "{inside} {probed}");
}

/// Layers of `layers` lines each, with lines longer than the rule's limit
/// and than the seek's line buffer, marker or Z style.
fn long_lines(markers: bool, layers: usize) -> Vec<u8> {
    let mut s = String::from("G90\nM83\nG28\nG1 Z5 F600 ; lift\n");
    for l in 1..=layers {
        let z = l as f64 * 0.3;
        if markers {
            s.push_str(";LAYER_CHANGE\n");
            s.push_str(&format!(";Z:{z:.1}\n"));
        }
        s.push_str(&format!("G1 Z{z:.1}\n"));
        for i in 0..30 {
            s.push_str(&format!("G1 X{} Y{} E0.05\n", i % 7, l));
        }
        // Long lines: not looked at by the rule (a marker or a Z move in
        // them does not count), whatever their length.
        let n = [4094, 4095, 4096, 4097, 9000][l % 5];
        let mut long = if markers {
            String::from(";LAYER_CHANGE ")
        } else {
            format!("G1 Z{:.2} ; ", z + 0.15)
        };
        while long.len() < n - 1 {
            long.push('x');
        }
        s.push_str(&long);
        s.push('\n');
        // A z-hop (no layer in either mode).
        s.push_str(&format!("G1 Z{:.1}\nG1 X1\nG1 Z{z:.1}\n", z + 0.2));
    }
    s.into_bytes()
}

/// The layer count of plain G-code, from the rule run over the whole file.
fn layers_by_full_run(gcode: &[u8]) -> u64 {
    use gcz_codec::layers::{LayerRule, LayerTracker};
    let mut t = LayerTracker::new(LayerRule::detect(gcode, true));
    let mut off = 0u64;
    for l in gcode.split_inclusive(|&c| c == b'\n') {
        t.feed(off, l);
        off += l.len() as u64;
    }
    t.layer() + 1
}

#[test]
fn long_lines_and_small_blocks() {
    for markers in [true, false] {
        let gcode = long_lines(markers, 24);
        for block in [300usize, 1000, 3000, 8 << 10] {
            let opts = EncodeOptions {
                block_size: block,
                ..EncodeOptions::embedded()
            };
            let name = format!("long lines, markers {markers}, block {block}");
            let (n, _, _) = check_all_layers(&name, &gcode, &opts, Limits::DEFAULT);
            assert_eq!(n, layers_by_full_run(&gcode), "{name}");
        }
    }
}

#[test]
fn damage_is_an_error_naming_the_block() {
    let gcode = std::fs::read(common::testdata("prusa_box10_grid.gcode")).unwrap();
    let gcz = gcz_codec::encode(&gcode, &EncodeOptions::embedded()).unwrap();
    let f = GczFile::open(&gcz, Limits::EMBEDDED).unwrap();
    // A layer that begins inside a block.
    let layer = (1..200u64)
        .find(|&l| {
            let b = f.block_for_layer(l).unwrap();
            stream_offset(&gcz, l) != Some(f.entry(b).unwrap().decoded_offset)
        })
        .unwrap();
    let b = f.block_for_layer(layer).unwrap();
    let e = f.entry(b).unwrap();
    let mut bad = gcz.clone();
    let at = e.block_offset as usize + f.stored_size(b).unwrap() as usize - 10;
    bad[at] ^= 0x40;
    let err = file_seek(&bad, layer, Limits::EMBEDDED, usize::MAX).unwrap_err();
    assert_eq!(err.block(), Some(b as u64), "{err}");
    let err = source_seek(&bad, layer, Limits::EMBEDDED, usize::MAX).unwrap_err();
    assert_eq!(err.block(), Some(b as u64), "{err}");
    // The last index entry says its block begins 40 layers later than it
    // does (CRC fixed up): the layer before that is looked for in the block
    // before, which does not hold it.
    let count = f.block_count();
    assert!(count >= 2);
    let mut bad = gcz.clone();
    let io = f.footer.index_offset as usize;
    let ent = io + 8 + (count - 1) * 48;
    let fl = u32::from_le_bytes(bad[ent + 32..ent + 36].try_into().unwrap());
    bad[ent + 32..ent + 36].copy_from_slice(&(fl + 40).to_le_bytes());
    let end = bad.len() - 40 - 4;
    let crc = crc32(&bad[io..end]);
    bad[end..end + 4].copy_from_slice(&crc.to_le_bytes());
    for err in [
        file_seek(&bad, u64::from(fl) + 39, Limits::EMBEDDED, 0).unwrap_err(),
        source_seek(&bad, u64::from(fl) + 39, Limits::EMBEDDED, 0).unwrap_err(),
    ] {
        assert!(matches!(err, Error::Corrupt { .. }), "{err}");
        assert_eq!(err.block(), Some(count as u64 - 2), "{err}");
    }
    // Not a .gcz, cut off.
    assert_eq!(
        file_seek(b"G1 X1\n", 1, Limits::EMBEDDED, 0),
        Err(Error::NotGcz)
    );
    assert!(source_seek(&gcz[..gcz.len() - 1], 1, Limits::EMBEDDED, 0).is_err());
}

/// CRC32 (IEEE), for the index fix-up above.
fn crc32(b: &[u8]) -> u32 {
    let mut c = !0u32;
    for &x in b {
        c ^= u32::from(x);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Arbitrary bytes as a file: the seek never panics, and agrees with
/// gcz-stream wherever that one finds the layer.
#[test]
fn junk_never_panics() {
    let mut seed = 7u64;
    for round in 0..40 {
        let mut g = Vec::new();
        for _ in 0..2000 + round * 97 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let pick = (seed >> 59) as usize;
            let piece: &[u8] = [
                &b";LAYER_CHANGE\n"[..],
                b"G1 Z0.3\n",
                b"G1 Z1.2\n",
                b"G1 X1 Y2 E1\n",
                b"M83\n",
                b"; c\n",
                b"\n",
                b"G1 X5\r\n",
                b"\x00\xff",
                b"G92 E0\n",
                b";Z:0.6\n",
                b"G0 Z2\n",
            ][pick % 12];
            g.extend_from_slice(piece);
        }
        let opts = EncodeOptions {
            block_size: 200 + round * 31,
            ..EncodeOptions::embedded()
        };
        let gcz = gcz_codec::encode(&g, &opts).unwrap();
        for layer in [0u64, 1, 2, 5, 17, 1000] {
            let want = stream_offset(&gcz, layer);
            let got = file_seek(&gcz, layer, Limits::DEFAULT, usize::MAX).unwrap();
            assert_eq!(
                got.as_ref().map(|x| x.0),
                want,
                "round {round} layer {layer}"
            );
            if let (Some((_, t)), Some(at)) = (got, want) {
                assert!(t == g[at as usize..]);
            }
        }
    }
}
