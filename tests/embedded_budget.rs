//! The embedded decoder's memory budget, measured with a counting global
//! allocator: decoding a multi-MB file written with the embedded profile
//! the way a board does (header, footer and index entries read from
//! storage on demand, each stored block read into one fixed buffer of
//! `Limits::EMBEDDED.max_block_stored` bytes, one `Model`, a 96-byte output
//! buffer) never holds more than 32 KiB of heap, whatever the file's size;
//! nor does the layer seek (`GczSource::seek_layer`, plus its 4,097-byte
//! line buffer, here on the stack).
//! (One test in this file: the allocator counts the whole process.)

use gcz_stream::gcz_core::compact::{BlockReader, Model};
use gcz_stream::gcz_core::seek::{LineBuf, SEEK_LINE};
use gcz_stream::gcz_core::{GczSource, Limits};

/// The counting global allocator (shared with the other heap measurements).
#[path = "../crates/stream/examples/common/counting_alloc.rs"]
mod counting_alloc;

/// A deterministic G-code-like file of about `n` bytes: layers of
/// perimeters and infill with comments, a long comment line, junk bytes.
fn generated(n: usize) -> Vec<u8> {
    let mut s = String::from("; generated\nG90\nM82\nM104 S210\nG28\n");
    let mut e = 0.0f64;
    let mut layer = 0;
    let mut seed = 12345u64;
    while s.len() < n {
        layer += 1;
        s.push_str(&format!(
            ";LAYER_CHANGE\n;Z:{:.2}\nG1 Z{:.2} F7800\n",
            layer as f64 * 0.2,
            layer as f64 * 0.2
        ));
        s.push_str(";TYPE:Perimeter\n;WIDTH:0.45\nG1 F1800\n");
        for i in 0..400 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = 100.0 + 30.0 * (i as f64 * 0.05).cos() + (seed >> 60) as f64 * 0.001;
            let y = 100.0 + 30.0 * (i as f64 * 0.05).sin();
            e += 0.05123;
            s.push_str(&format!("G1 X{x:.3} Y{y:.3} E{e:.5}\n"));
        }
        if layer % 7 == 0 {
            s.push_str("; a long comment ");
            s.push_str(&"abcdefghij".repeat(1500));
            s.push('\n');
            s.push_str("\u{0}\u{1}binary\u{7f}junk\r\n");
        }
    }
    s.into_bytes()
}

#[test]
fn board_style_decode_stays_within_32k() {
    let gcode = generated(6_000_000);
    let gcz = gcz_codec::encode(&gcode, &gcz_codec::EncodeOptions::embedded()).unwrap();
    let limits = Limits::EMBEDDED;

    let base = counting_alloc::start();
    // What the board holds: the file on "storage" (read piecewise through
    // `ReadAt`, not counted: it is the SD card), its input buffer, one
    // model, an output buffer (on the stack here, and not counted: the
    // "line buffer").
    let mut file = GczSource::open(&gcz[..], limits).unwrap();
    let mut input = vec![0u8; limits.max_block_stored as usize];
    let mut model = Model::new();
    let mut out = [0u8; 96];
    let mut total = 0usize;
    // Seek by the index too (binary search over on-demand entry reads).
    assert_eq!(file.block_for_offset(0).unwrap(), Some(0));
    for i in 0..file.block_count() {
        let b = file.read_block(i, &mut input).unwrap();
        let mut r = BlockReader::open(&mut model, &b.header, b.payload, b.place).unwrap();
        loop {
            let k = r.read(&mut out).unwrap();
            if k == 0 {
                break;
            }
            assert_eq!(&out[..k], &gcode[total..total + k], "block {i}");
            total += k;
        }
    }
    let peak = counting_alloc::peak_above(base);
    drop(model);
    drop(input);
    assert_eq!(total, gcode.len());
    eprintln!(
        "peak heap {peak} bytes (model {} + input buffer {})",
        Model::HEAP_BYTES,
        limits.max_block_stored
    );
    assert!(peak <= 32 << 10, "peak heap {peak} bytes");

    // The layer seek (gcz-core's seek.rs) the same way, with its line
    // buffer on the stack (not counted, like `out`: 4,097 bytes): a marker
    // file (the one above) at layers inside blocks, and a Z-mode file at
    // layers of layer 0's blocks, which run the rule's probe from block 0.
    let zmode = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/testdata/slic3r_pyramid.gcode"
    ))
    .unwrap();
    let zgcz = gcz_codec::encode(&zmode, &gcz_codec::EncodeOptions::embedded()).unwrap();
    for (name, gcode, gcz, layers) in [
        ("markers", &gcode, &gcz, [1u64, 17, 150, 290]),
        ("z-moves", &zmode, &zgcz, [1, 2, 3, 20]),
    ] {
        let mut line: LineBuf = [0; SEEK_LINE];
        let base = counting_alloc::start();
        let mut file = GczSource::open(&gcz[..], limits).unwrap();
        let mut input = vec![0u8; limits.max_block_stored as usize];
        let mut model = Model::new();
        for &layer in &layers {
            let mut s = file
                .seek_layer(layer, &mut input, &mut model, &mut line)
                .unwrap()
                .unwrap_or_else(|| panic!("{name}: layer {layer}"));
            let at = s.offset as usize;
            let mut total = 0;
            loop {
                let k = s.read(&mut out).unwrap();
                if k == 0 {
                    break;
                }
                assert_eq!(&out[..k], &gcode[at + total..at + total + k]);
                total += k;
            }
        }
        let peak = counting_alloc::peak_above(base);
        drop(model);
        drop(input);
        eprintln!("{name}: seek peak heap {peak} bytes (+ line buffer {SEEK_LINE} on the stack)");
        assert!(peak <= 32 << 10, "{name}: seek peak heap {peak} bytes");
    }
}
