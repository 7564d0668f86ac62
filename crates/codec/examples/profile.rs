//! Rough timing of the encoder's stages on one file (release build):
//! `cargo run --release -p gcz-codec --example profile FILE`.
use std::time::Instant;

fn main() {
    let p = std::env::args().nth(1).expect("file");
    let data = std::fs::read(p).unwrap();
    let t = Instant::now();
    let s = gcz_codec::internals::columnar_encode(&data).unwrap();
    let tm = t.elapsed().as_secs_f64();
    println!("model: {:.1} MB/s", data.len() as f64 / tm / 1e6);
    for st in &s {
        let vals: Vec<i64> = {
            let mut c = gcz_codec::internals::Cursor::new(&st.data, gcz_codec::Place::Header);
            let mut v = Vec::new();
            while !c.is_empty() {
                v.push(c.svarint().unwrap());
            }
            v
        };
        let t = Instant::now();
        let a = gcz_entropy::encode_ints_adaptive(&vals);
        let ta = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let r = gcz_entropy::encode_ints_static(&vals);
        let tr = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let z = zstd::bulk::compress(&st.data, 19).unwrap();
        let tz = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let z9 = zstd::bulk::compress(&st.data, 9).unwrap();
        let tz9 = t.elapsed().as_secs_f64();
        println!(
            "stream {:>2} {:<16} raw {:>8}  adaptive {:>7} ({:.3}s) rans {:>7} ({:.3}s) zstd19 {:>7} ({:.3}s) zstd9 {:>7} ({:.3}s)",
            st.id,
            gcz_codec::internals::stream_name(st.id),
            st.data.len(),
            a.len(), ta, r.len(), tr, z.len(), tz, z9.len(), tz9
        );
    }
    let streams: Vec<(u8, Vec<u8>)> = s.iter().map(|s| (s.id, s.data.clone())).collect();
    let t = Instant::now();
    let mut out = Vec::new();
    for _ in 0..10 {
        out.clear();
        gcz_codec::internals::columnar_decode(
            &streams,
            true,
            data.len(),
            gcz_codec::Place::Header,
            &gcz_codec::Limits::DEFAULT,
            &mut out,
        )
        .unwrap();
    }
    println!(
        "model decode: {:.1} MB/s",
        10.0 * data.len() as f64 / t.elapsed().as_secs_f64() / 1e6
    );
    for st in &s {
        let mut c = gcz_codec::internals::Cursor::new(&st.data, gcz_codec::Place::Header);
        let mut vals = Vec::new();
        while !c.is_empty() {
            vals.push(c.svarint().unwrap());
        }
        let a = gcz_entropy::encode_ints_adaptive(&vals);
        let r = gcz_entropy::encode_ints_static(&vals);
        let t = Instant::now();
        let mut o = Vec::new();
        gcz_entropy::decode_ints_adaptive(&a, vals.len(), &mut o).unwrap();
        let ta = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut o = Vec::new();
        gcz_entropy::decode_ints_static(&r, vals.len(), &mut o).unwrap();
        let tr = t.elapsed().as_secs_f64();
        let z = zstd::bulk::compress(&st.data, 19).unwrap();
        let t = Instant::now();
        let _ = zstd::bulk::decompress(&z, st.data.len()).unwrap();
        let tz = t.elapsed().as_secs_f64();
        println!(
            "decode stream {:>2}: {} values, adaptive {:.1} Mval/s, rans {:.1} Mval/s, zstd {:.3}s",
            st.id,
            vals.len(),
            vals.len() as f64 / ta / 1e6,
            vals.len() as f64 / tr / 1e6,
            tz
        );
    }
    let t = Instant::now();
    let gcz = gcz_codec::encode(&data, &gcz_codec::EncodeOptions::default()).unwrap();
    let te = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let back = gcz_codec::decode(&gcz).unwrap();
    let td = t.elapsed().as_secs_f64();
    assert!(back == data);
    println!(
        "total {} -> {}: encode {:.1} MB/s, decode {:.1} MB/s",
        data.len(),
        gcz.len(),
        data.len() as f64 / te / 1e6,
        data.len() as f64 / td / 1e6
    );
}
