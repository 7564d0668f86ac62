//! Streaming decode throughput: `cargo run --release -p gcz-stream --example
//! stream_bench -- FILE.gcz [lines|bytes|position]`. Decodes the whole file
//! through a `BufReader<File>` (lines: `next_line`; bytes: `fill_block`;
//! position: `next_line` plus `position()` every 1000 lines) and prints
//! decoded MB/s and lines/s. Peak memory: run it under `/usr/bin/time -v`.

use std::io::BufRead;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: stream_bench FILE.gcz [lines|bytes|position]");
        std::process::exit(1);
    };
    let mode = args.get(2).map_or("lines", String::as_str);
    let f = std::fs::File::open(path).expect("open");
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
