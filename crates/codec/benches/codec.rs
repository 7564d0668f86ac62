//! Speed of the whole codec (the hot path of `gcz encode` / `gcz decode`):
//! `encode` and `decode` of the slicer files in `testdata/` (PrusaSlicer
//! 2.5 output made for this project, see testdata/README.md), one thread,
//! default options.
//!
//! Criterion reports throughput in bytes of G-code per second. The files
//! are small (12-154 kB, one block each), so this measures the model and
//! the coders, not I/O; the large-file numbers in the README come from
//! `gcz encode`/`gcz decode` on corpus files under `/usr/bin/time`.
//!
//! Run: `cargo bench -p gcz-codec --bench codec`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gcz_codec::{decode, encode, EncodeOptions};
use std::path::Path;

const FILES: [&str; 3] = [
    "prusa_box10_grid.gcode",
    "prusa_torus_gyroid.gcode",
    "prusa_cylinder_vase.gcode",
];

fn bench(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata");
    let opts = EncodeOptions::default();
    for name in FILES {
        let data = std::fs::read(dir.join(name)).expect("testdata file");
        let gcz = encode(&data, &opts).expect("encode");
        assert_eq!(decode(&gcz).expect("decode"), data, "{name} round trip");
        let mut g = c.benchmark_group(name);
        g.throughput(Throughput::Bytes(data.len() as u64));
        g.bench_function("encode", |b| {
            b.iter(|| encode(black_box(&data), &opts).unwrap())
        });
        g.bench_function("decode", |b| b.iter(|| decode(black_box(&gcz)).unwrap()));
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
