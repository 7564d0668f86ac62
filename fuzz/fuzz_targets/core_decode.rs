#![no_main]
//! The embedded decoding core (gcz-core) on arbitrary input: as a whole
//! `.gcz` under `Limits::EMBEDDED`, and as a raw model-3 stream (past the
//! CRC gate, the decoder itself); never a panic, an endless loop or an
//! allocation beyond the model. Also: what the embedded encoder writes
//! for the input decodes back to it through the core, and the core's layer
//! seek (`seek_layer`) starts where gcz-stream's `seek_to_layer` does, with
//! the tail of the input from there.
use gcz_core::compact::{BlockReader, Model};
use gcz_core::{FileReader, GczFile, Limits, LineBuf, Place, SEEK_LINE};
use libfuzzer_sys::fuzz_target;

/// The core's seek to `layer`: its offset and the bytes from there.
fn core_seek(gcz: &[u8], layer: u64, model: &mut Model) -> Option<(u64, Vec<u8>)> {
    let f = GczFile::open(gcz, Limits::EMBEDDED).ok()?;
    let mut line: LineBuf = [0; SEEK_LINE];
    let mut r = f.seek_layer(layer, model, &mut line).ok()??;
    let mut out = Vec::new();
    let mut buf = [0u8; 61];
    loop {
        match r.read(&mut buf) {
            Ok(0) => return Some((r.offset, out)),
            Ok(n) => out.extend_from_slice(&buf[..n]),
            Err(_) => return None,
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let mut model = Model::new();
    let mut buf = [0u8; 61];
    if let Ok(f) = GczFile::open(data, Limits::EMBEDDED) {
        let mut r = FileReader::new(f, &mut model, 0);
        while let Ok(n) = r.read(&mut buf) {
            if n == 0 {
                break;
            }
        }
    }
    if data.len() >= 2 {
        let size = u64::from(u16::from_le_bytes([data[0], data[1]]));
        let place = Place::Block { n: 0, offset: 0 };
        if let Ok(mut r) = BlockReader::new(&mut model, &data[2..], size, None, place) {
            let mut total = 0u64;
            while let Ok(n) = r.read(&mut buf) {
                if n == 0 {
                    break;
                }
                total += n as u64;
                assert!(total <= size);
            }
        }
    }
    let opts = gcz_codec::EncodeOptions {
        block_size: 256,
        ..gcz_codec::EncodeOptions::embedded()
    };
    let gcz = gcz_codec::encode(data, &opts).expect("encode");
    let f = GczFile::open(&gcz, Limits::EMBEDDED).expect("open");
    let mut r = FileReader::new(f, &mut model, 0);
    let mut out = Vec::new();
    loop {
        let n = r.read(&mut buf).expect("decode");
        if n == 0 {
            break;
        }
        out.extend_from_slice(&buf[..n]);
    }
    assert_eq!(out, data);
    // Arbitrary input as a file: no panic. The encoded input: the same
    // layers as gcz-stream.
    for layer in [1u64, 2, 7] {
        let _ = core_seek(data, layer, &mut model);
        let got = core_seek(&gcz, layer, &mut model);
        let mut d = gcz_stream::Decoder::open_seekable(std::io::Cursor::new(&gcz[..])).unwrap();
        let want = d
            .seek_to_layer(layer)
            .ok()
            .map(|()| d.position().unwrap().offset);
        assert_eq!(got.as_ref().map(|g| g.0), want, "layer {layer}");
        if let Some((at, tail)) = got {
            assert_eq!(tail, data[at as usize..]);
        }
    }
});
