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
        let mut nsp = 0u64;
        let mut n = 0u64;
        while let Some(l) = p.next_line() {
            let Ok(l) = l else { break };
            n += 1;
            lines += 1;
            let framed = frame(n, &l.text);
            plain += framed.len() as u64;
            // No-spaces mode: moves without spaces (as gcz send does).
            let is_move = l.text.first() == Some(&b'G')
                && l.text.get(1).is_some_and(|c| (b'0'..=b'3').contains(c))
                && !l.text.get(2).is_some_and(|c| c.is_ascii_digit());
            let tight: Vec<u8> = if is_move {
                let mut t = format!("N{n}").into_bytes();
                t.extend(l.text.iter().copied().filter(|&c| c != b' '));
                let cs = gcz_send::checksum(&t);
                t.extend(format!("*{cs}").into_bytes());
                t
            } else {
                framed[..framed.len() - 1].to_vec()
            };
            nsp += pack_line(&tight, true).map_or(tight.len() as u64 + 1, |v| v.len() as u64);
            match pack_line(&framed[..framed.len() - 1], false) {
                Ok(v) => packed += v.len() as u64,
                Err(_) => {
                    unpackable += 1;
                    packed += framed.len() as u64;
                }
            }
        }
        println!(
            "{path}: {lines} lines, {plain} bytes framed, {packed} packed ({:.1}%), {nsp} packed without spaces ({:.1}%), {unpackable} unpackable",
            100.0 * packed as f64 / plain.max(1) as f64,
            100.0 * nsp as f64 / plain.max(1) as f64
        );
    }
}
