//! Embedded-profile probe: decodes every zstd stream of a `.gcz` with
//! `ruzstd` (pure Rust, built here without its `std` feature) and measures
//! the peak heap the decoder needs besides the block's output buffer, and
//! its speed. `cargo run --release -p gcz-stream --example embedded_probe --
//! FILE.gcz` (encode with `gcz encode --verbatim --block-size 16K` etc.).

use std::time::Instant;

use gcz_codec::container::BlockHeader;
use gcz_codec::{read_index, Limits, Place};

/// The counting global allocator (shared with the other heap measurements).
#[path = "common/counting_alloc.rs"]
mod counting_alloc;

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: embedded_probe FILE.gcz");
    let gcz = std::fs::read(&path).expect("read");
    let ix = read_index(&gcz, &Limits::DEFAULT).expect("index");
    let (mut worst_overhead, mut worst_block, mut bytes, mut streams) =
        (0usize, 0usize, 0u64, 0u64);
    let mut secs = 0f64;
    let mut out = Vec::new();
    for (n, e) in ix.blocks.iter().enumerate() {
        let at = e.block_offset as usize;
        let hlen = u32::from_le_bytes(gcz[at + 4..at + 8].try_into().unwrap()) as usize;
        let place = Place::Block {
            n: n as u64,
            offset: e.block_offset,
        };
        let h = BlockHeader::parse(&gcz[at + 8..at + 8 + hlen], place, &Limits::DEFAULT).unwrap();
        let mut p = at + 8 + hlen;
        for s in &h.streams {
            let coded = &gcz[p..p + s.coded_len as usize];
            p += s.coded_len as usize;
            if s.coding != 1 {
                continue;
            }
            out.clear();
            out.resize(s.raw_len as usize, 0);
            let base = counting_alloc::start();
            let t = Instant::now();
            let mut d = ruzstd::decoding::FrameDecoder::new();
            let got = d.decode_all(coded, &mut out).expect("ruzstd");
            drop(d);
            secs += t.elapsed().as_secs_f64();
            assert_eq!(got, s.raw_len as usize);
            let over = counting_alloc::peak_above(base);
            if over > worst_overhead {
                worst_overhead = over;
            }
            worst_block = worst_block.max(s.raw_len as usize);
            bytes += s.raw_len;
            streams += 1;
        }
    }
    // The whole gcz-stream Decoder over the file, line by line: peak Rust heap
    // (the zstd crate's C allocations, 96,000 bytes of decoder context, are not
    // seen by this allocator; RSS includes them).
    let base = counting_alloc::start();
    let mut d = gcz_stream::Decoder::open(&gcz[..]).expect("open");
    while d.next_line().expect("decode").is_some() {}
    drop(d);
    let peak = counting_alloc::peak_above(base);
    println!(
        "{path}: gcz-stream Decoder peak Rust heap {peak} B ({:.1} KiB)",
        peak as f64 / 1024.0
    );
    println!(
        "{path}: {streams} zstd streams, largest {worst_block} B; ruzstd heap besides the output: \
         peak {worst_overhead} B ({:.1} KiB); {:.1} MB/s",
        worst_overhead as f64 / 1024.0,
        bytes as f64 / secs / 1e6
    );
}
