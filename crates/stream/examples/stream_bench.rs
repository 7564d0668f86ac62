//! Streaming decode throughput: `cargo run --release -p gcz-stream --example
//! stream_bench -- FILE.gcz [lines|bytes|position]`. Decodes the whole file
//! through a `BufReader<File>` (lines: `next_line`; bytes: `fill_block`;
//! position: `next_line` plus `position()` every 1000 lines) and prints
//! decoded MB/s and lines/s. Peak memory: run it under `/usr/bin/time -v`.
//!
//! A `.gcode` FILE is first encoded with this build's codec (so encoder and
//! decoder always match) to `FILE.bench.gcz`: `stream_bench FILE.gcode MODE
//! [auto|verbatim] [BLOCK_SIZE_BYTES]`.

use std::io::BufRead;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: stream_bench FILE.gcz [lines|bytes|position]");
        std::process::exit(1);
    };
    let mode = args.get(2).map_or("lines", String::as_str);
    let mut path = path.clone();
    if path.ends_with(".gcode") {
        let mut o = gcz_codec::EncodeOptions::default();
        if args.get(3).is_some_and(|m| m == "verbatim") {
            o.model = gcz_codec::ModelChoice::Verbatim;
        }
        if let Some(b) = args.get(4) {
            o.block_size = b.parse().expect("block size in bytes");
        }
        let input = std::fs::read(&path).expect("read");
        let out = format!("{path}.bench.gcz");
        let w = std::io::BufWriter::new(std::fs::File::create(&out).expect("create"));
        let t = Instant::now();
        gcz_codec::encode_to(&input, w, &o).expect("encode");
        let size = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
        eprintln!(
            "encoded {} -> {size} bytes ({:.2}x) in {:.2} s",
            input.len(),
            input.len() as f64 / size as f64,
            t.elapsed().as_secs_f64()
        );
        drop(input);
        path = out;
    }
    let f = std::fs::File::open(&path).expect("open");
    let t0 = Instant::now();
    let mut d = gcz_stream::Decoder::open(std::io::BufReader::with_capacity(1 << 16, f))
        .expect("not a .gcz");
    let (mut bytes, mut lines) = (0u64, 0u64);
    match mode {
        "bytes" => loop {
            let b = d.fill_block().expect("decode");
            if b.is_empty() {
                break;
            }
            let n = b.len();
            bytes += n as u64;
            lines += memchr_count(b);
            d.consume(n);
        },
        _ => {
            let with_pos = mode == "position";
            while let Some(l) = d.next_line().expect("decode") {
                bytes += l.len() as u64;
                lines += 1;
                if with_pos && lines % 1000 == 0 {
                    std::hint::black_box(d.position().expect("position"));
                }
            }
        }
    }
    let s = t0.elapsed().as_secs_f64();
    println!(
        "{mode}: {bytes} bytes, {lines} lines in {s:.3} s: {:.1} MB/s, {:.2} M lines/s",
        bytes as f64 / s / 1e6,
        lines as f64 / s / 1e6
    );
}

fn memchr_count(b: &[u8]) -> u64 {
    memchr::memchr_iter(b'\n', b).count() as u64
}
