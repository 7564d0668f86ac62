//! Speed of the adaptive coder on the integer streams gcz-codec really
//! produces.
//!
//! Data: a dump of gcz-codec's columnar integer streams, as
//! `varint(stream id) varint(byte length) zigzag-varint values...` records
//! (default `tests/data/codec_streams.bin`, 35 streams, ~60k values from the
//! first 120 kB of three corpus files; override with
//! `GCZ_BENCH_STREAMS=path`).
//!
//! Prints million values per CPU second (this thread's utime + stime, so
//! the numbers mean something on a shared machine) for whole-stream
//! encode/decode with `encode_ints_adaptive` / `decode_ints_adaptive` and
//! `encode_ints_order0` / `decode_ints_order0`, then runs criterion on the
//! adaptive decoder and encoder.
//!
//! Run: `cargo bench -p gcz-entropy --bench adaptive`

use criterion::{black_box, Criterion, Throughput};
use gcz_entropy::{
    decode_ints_adaptive, decode_ints_order0, encode_ints_adaptive, encode_ints_order0,
};
use std::path::PathBuf;

fn read_varint(b: &[u8], pos: &mut usize) -> Option<u64> {
    let mut v = 0u64;
    let mut shift = 0;
    loop {
        let x = *b.get(*pos)?;
        *pos += 1;
        v |= ((x & 0x7F) as u64).checked_shl(shift)?;
        if x & 0x80 == 0 {
            return Some(v);
        }
        shift += 7;
    }
}

fn load() -> (String, Vec<Vec<i64>>) {
    let path = std::env::var_os("GCZ_BENCH_STREAMS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/codec_streams.bin")
        });
    let data = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut pos = 0;
    let mut out = Vec::new();
    while pos < data.len() {
        let _id = read_varint(&data, &mut pos).expect("stream id");
        let len = read_varint(&data, &mut pos).expect("stream length") as usize;
        let body = &data[pos..pos + len];
        pos += len;
        let mut p = 0;
        let mut vals = Vec::new();
        while p < body.len() {
            let u = read_varint(body, &mut p).expect("value");
            vals.push(((u >> 1) as i64) ^ -((u & 1) as i64));
        }
        out.push(vals);
    }
    (path.display().to_string(), out)
}

/// CPU time of this thread in seconds (utime + stime from /proc).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Million values per CPU second of `f` (which handles `n` values), over
/// at least 2 CPU seconds.
fn mvals_per_cpu_s(n: usize, mut f: impl FnMut()) -> String {
    f();
    let Some(t0) = cpu_seconds() else {
        return "n/a".into();
    };
    let mut iters = 0u64;
    loop {
        f();
        iters += 1;
        let t = cpu_seconds().unwrap_or(f64::INFINITY) - t0;
        if t >= 2.0 {
            return format!("{:.1}", n as f64 * iters as f64 / t / 1e6);
        }
    }
}

fn main() {
    let (source, streams) = load();
    let n: usize = streams.iter().map(|s| s.len()).sum();
    let adaptive: Vec<Vec<u8>> = streams.iter().map(|s| encode_ints_adaptive(s)).collect();
    let order0: Vec<Vec<u8>> = streams.iter().map(|s| encode_ints_order0(s)).collect();
    let bytes: usize = adaptive.iter().map(|b| b.len()).sum();
    println!(
        "\n{source}: {} streams, {n} values, adaptive {bytes} bytes ({:.3} bytes/value)",
        streams.len(),
        bytes as f64 / n.max(1) as f64
    );
    let mut out = Vec::with_capacity(streams.iter().map(|s| s.len()).max().unwrap_or(0));
    if std::env::var_os("GCZ_BENCH_NO_SPEED_TABLE").is_none() {
        let ae = mvals_per_cpu_s(n, || {
            for s in &streams {
                black_box(encode_ints_adaptive(black_box(s)));
            }
        });
        let ad = mvals_per_cpu_s(n, || {
            for (b, s) in adaptive.iter().zip(&streams) {
                out.clear();
                decode_ints_adaptive(black_box(b), s.len(), &mut out).unwrap();
            }
        });
        let oe = mvals_per_cpu_s(n, || {
            for s in &streams {
                black_box(encode_ints_order0(black_box(s)));
            }
        });
        let od = mvals_per_cpu_s(n, || {
            for (b, s) in order0.iter().zip(&streams) {
                out.clear();
                decode_ints_order0(black_box(b), s.len(), &mut out).unwrap();
            }
        });
        println!("million values per CPU second (1 thread):");
        println!("  adaptive encode {ae:>6}  decode {ad:>6}");
        println!("  order0   encode {oe:>6}  decode {od:>6}\n");
    }
    let mut c = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2))
        .sample_size(20)
        .configure_from_args();
    let mut g = c.benchmark_group("codec_streams");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("decode_ints_adaptive", |b| {
        b.iter(|| {
            for (buf, s) in adaptive.iter().zip(&streams) {
                out.clear();
                decode_ints_adaptive(black_box(buf), s.len(), &mut out).unwrap();
            }
        })
    });
    g.bench_function("encode_ints_adaptive", |b| {
        b.iter(|| {
            for s in &streams {
                black_box(encode_ints_adaptive(black_box(s)));
            }
        })
    });
    g.finish();
    c.final_summary();
}
