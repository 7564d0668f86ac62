//! Throughput of `lines()` and `Parser::parse` in MB/s.
//!
//! Input: the largest `*.gcode` file under 16 MB in `<workspace>/../shared/corpus`
//! (or `GCZ_BENCH_FILE`), else a generated 8 MB PrusaSlicer-like file.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gcz_gcode::{lines, HeightTracker, MachineState, Parser};
use std::hint::black_box;
use std::path::{Path, PathBuf};

fn find_corpus_file() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("GCZ_BENCH_FILE") {
        return Some(PathBuf::from(p));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/corpus");
    let mut best: Option<(u64, PathBuf)> = None;
    let mut stack = vec![root];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            let Ok(md) = e.metadata() else { continue };
            if md.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "gcode")
                && md.len() < 16 << 20
                && best.as_ref().is_none_or(|(s, _)| md.len() > *s)
            {
                best = Some((md.len(), p));
            }
        }
    }
    best.map(|(_, p)| p)
}

fn generated() -> Vec<u8> {
    let mut v = Vec::with_capacity(8 << 20);
    let mut e = 0.0f64;
    let mut i = 0u64;
    v.extend_from_slice(b"; generated benchmark input\nG21\nG90\nM82\nM117 Printing\n");
    while v.len() < 8 << 20 {
        i += 1;
        if i.is_multiple_of(500) {
            v.extend_from_slice(
                format!(
                    ";LAYER_CHANGE\n;Z:{:.1}\nG1 Z{:.1} F720\n",
                    i as f64 / 2500.0,
                    i as f64 / 2500.0
                )
                .as_bytes(),
            );
        }
        e += 0.03125;
        let x = 100.0 + ((i * 37) % 5000) as f64 / 100.0;
        let y = 100.0 + ((i * 91) % 5000) as f64 / 100.0;
        if i.is_multiple_of(17) {
            v.extend_from_slice(format!("G0 X{x:.3} Y{y:.3} F9000\n").as_bytes());
        } else {
            v.extend_from_slice(format!("G1 X{x:.3} Y{y:.3} E{e:.5}\n").as_bytes());
        }
    }
    v
}

fn bench(c: &mut Criterion) {
    let (name, data) = match find_corpus_file().and_then(|p| std::fs::read(&p).ok().map(|d| (p, d)))
    {
        Some((p, d)) => (
            p.file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            d,
        ),
        None => ("generated".to_string(), generated()),
    };
    eprintln!("bench input: {name} ({} bytes)", data.len());
    let mut g = c.benchmark_group("gcode");
    g.throughput(Throughput::Bytes(data.len() as u64));
    g.sample_size(20);
    g.bench_function("lines", |b| {
        b.iter(|| {
            let mut n = 0usize;
            for l in lines(black_box(&data)) {
                n += l.text.len();
            }
            n
        })
    });
    g.bench_function("lines+tokenize", |b| {
        let mut p = Parser::new();
        b.iter(|| {
            let mut n = 0usize;
            for l in lines(black_box(&data)) {
                n += p.parse(l.text).len();
            }
            n
        })
    });
    g.bench_function("lines+tokenize+state+layers", |b| {
        let mut p = Parser::new();
        b.iter(|| {
            let mut st = MachineState::new();
            let mut lt = HeightTracker::new();
            let mut n = 0usize;
            for l in lines(black_box(&data)) {
                let t = p.parse(l.text);
                if let Some(m) = st.apply(l.text, t) {
                    n += usize::from(lt.feed(&m).is_some());
                }
            }
            n
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
