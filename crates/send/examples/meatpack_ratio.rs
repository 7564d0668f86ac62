//! Bytes on the wire for G-code files sent as `gcz send` frames them
//! (`N<n> <line>*<cs>\n`), plain and MeatPack-packed.
//!
//! `cargo run --release -p gcz-send --example meatpack_ratio -- FILE...`

use gcz_send::meatpack::pack_line;
use gcz_send::{frame, lines_from_reader, Program, StartAt};

fn main() {
    for path in std::env::args().skip(1) {
        let f = match std::fs::File::open(&path) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("{path}: {e}");
                continue;
            }
        };
        let mut p = Program::new(
            lines_from_reader(std::io::BufReader::new(f)),
            StartAt::Beginning,
        );
        let (mut lines, mut plain, mut packed, mut unpackable) = (0u64, 0u64, 0u64, 0u64);
        let mut n = 0u64;
        while let Some(l) = p.next_line() {
            let Ok(l) = l else { break };
            n += 1;
            lines += 1;
            let framed = frame(n, &l.text);
            plain += framed.len() as u64;
            match pack_line(&framed[..framed.len() - 1], false) {
                Ok(v) => packed += v.len() as u64,
                Err(_) => {
                    unpackable += 1;
                    packed += framed.len() as u64;
                }
            }
        }
        println!(
            "{path}: {lines} lines, {plain} bytes framed, {packed} packed ({:.1}%), {unpackable} unpackable",
            100.0 * packed as f64 / plain.max(1) as f64
        );
    }
}
