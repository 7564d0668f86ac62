//! Measures the embedded profile's decoder (gcz-core, `no_std` code) the
//! way a board runs it: the file read piecewise through `gcz_core::ReadAt`
//! (`GczSource`: header, footer, index entries on demand), each stored
//! block read into one buffer of
//! `Limits::EMBEDDED.max_block_stored` bytes, one `Model`, a small output
//! buffer. Prints the peak heap (counting global allocator), decode speed
//! and the largest stored block.
//!
//! ```text
//! gcz encode --profile embedded FILE.gcode -o FILE.e.gcz
//! cargo run --release -p gcz-stream --example embedded_core -- FILE.e.gcz [OUT_BUF_BYTES] [REPEAT]
//! ```

use std::time::Instant;

use gcz_core::compact::{BlockReader, Model};
use gcz_core::{GczSource, Limits};

/// The counting global allocator (shared with the other heap measurements).
#[path = "common/counting_alloc.rs"]
mod counting_alloc;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: embedded_core FILE.gcz [OUT_BUF_BYTES] [REPEAT]");
    let obuf: usize = args
        .next()
        .map_or(256, |s| s.parse().expect("OUT_BUF_BYTES"));
    let repeat: usize = args.next().map_or(1, |s| s.parse().expect("REPEAT"));
    let gcz = std::fs::read(&path).expect("read");
    let limits = Limits::EMBEDDED;
    let mut best = f64::INFINITY;
    let mut peak = 0;
    let (mut bytes, mut lines, mut max_stored, mut compact) = (0u64, 0u64, 0usize, 0usize);
    let (mut blocks, mut total) = (0usize, 0u64);
    for _ in 0..repeat {
        bytes = 0;
        lines = 0;
        let base = counting_alloc::start();
        let t = Instant::now();
        let mut file = GczSource::open(&gcz[..], limits).expect("open");
        let mut input = vec![0u8; limits.max_block_stored as usize];
        let mut model = Model::new();
        let mut out = vec![0u8; obuf];
        let out_heap = obuf;
        blocks = file.block_count();
        for i in 0..blocks {
            let b = file
                .read_block(i, &mut input)
                .unwrap_or_else(|e| panic!("{e}"));
            max_stored = max_stored.max(b.stored_size as usize);
            compact += usize::from(b.header.model == 3);
            let mut r = BlockReader::open(&mut model, &b.header, b.payload, b.place)
                .unwrap_or_else(|e| panic!("{e}"));
            loop {
                let k = r.read(&mut out).unwrap_or_else(|e| panic!("{e}"));
                if k == 0 {
                    break;
                }
                lines += memchr::memchr_iter(b'\n', &out[..k]).count() as u64;
                bytes += k as u64;
            }
        }
        total = file.footer.original_size;
        let secs = t.elapsed().as_secs_f64();
        best = best.min(secs);
        peak = counting_alloc::peak_above(base) - out_heap;
    }
    assert_eq!(bytes, total);
    println!(
        "{path}: {bytes} bytes, {lines} lines, {} blocks ({} model 3), largest stored block {max_stored} B",
        blocks,
        compact / repeat
    );
    println!(
        "peak heap besides the {obuf}-byte output buffer: {peak} B (model {} B + input buffer {} B + block header)",
        Model::HEAP_BYTES,
        limits.max_block_stored
    );
    println!(
        "decode: {:.1} MB/s, {:.2} M lines/s (best of {repeat})",
        bytes as f64 / best / 1e6,
        lines as f64 / best / 1e6
    );
}
