//! Sizes and speeds of gcz-entropy's coders on realistic G-code number
//! streams.
//!
//! Data: the `G0`/`G1` moves of a corpus file (default
//! `<workspace>/../shared/corpus/generated/prusaslicer/benchy_0.2_rectilinear.gcode`,
//! override with `GCZ_BENCH_GCODE=path`), split into X and Y deltas (units
//! of 0.001 mm), E deltas (units of 0.00001 mm, `G92 E` resets) and F
//! values; synthetic random-walk data if the file is missing.
//!
//! Before the criterion runs it prints a size table: bytes per value for
//! zigzag LEB128 varints raw, through zstd -19, through `xz -9e` (if the
//! `xz` program exists), and through the adaptive and static coders.
//!
//! Run: `cargo bench -p gcz-entropy --bench entropy`

use criterion::{black_box, BenchmarkId, Criterion, Throughput};
use gcz_entropy::{
    decode_ints_adaptive, decode_ints_order0, decode_ints_static, encode_ints_adaptive,
    encode_ints_adaptive_with, encode_ints_order0, encode_ints_static, StreamConfig,
};
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// Parses a decimal like `-12.3456` into an integer scaled by 10^`dec`
/// (extra digits are truncated). None if it is not a plain decimal.
fn parse_fixed(s: &[u8], dec: u32) -> Option<i64> {
    let (neg, s) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let mut v: i64 = 0;
    let mut frac: Option<u32> = None;
    let mut any = false;
    for &c in s {
        match c {
            b'0'..=b'9' => {
                any = true;
                match frac {
                    Some(n) if n >= dec => continue,
                    Some(n) => frac = Some(n + 1),
                    None => {}
                }
                v = v.checked_mul(10)?.checked_add((c - b'0') as i64)?;
            }
            b'.' if frac.is_none() => frac = Some(0),
            _ => return None,
        }
    }
    if !any {
        return None;
    }
    let have = frac.unwrap_or(0);
    v = v.checked_mul(10i64.checked_pow(dec - have)?)?;
    Some(if neg { -v } else { v })
}

struct Streams {
    source: String,
    x: Vec<i64>,
    y: Vec<i64>,
    e: Vec<i64>,
    f: Vec<i64>,
}

fn corpus_file() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("GCZ_BENCH_GCODE") {
        return Some(PathBuf::from(p));
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let p = root.join("../shared/corpus/generated/prusaslicer/benchy_0.2_rectilinear.gcode");
    p.exists().then_some(p)
}

fn load() -> Streams {
    if let Some(path) = corpus_file() {
        if let Ok(text) = std::fs::read(&path) {
            return scan(&text, path.display().to_string());
        }
    }
    synthetic()
}

fn scan(text: &[u8], source: String) -> Streams {
    let mut s = Streams {
        source,
        x: vec![],
        y: vec![],
        e: vec![],
        f: vec![],
    };
    let (mut lx, mut ly, mut le) = (0i64, 0i64, 0i64);
    for line in text.split(|&b| b == b'\n') {
        let line = match line.iter().position(|&b| b == b';') {
            Some(i) => &line[..i],
            None => line,
        };
        let mut words = line
            .split(|&b| b == b' ' || b == b'\t' || b == b'\r')
            .filter(|w| !w.is_empty());
        let cmd = match words.next() {
            Some(c) => c,
            None => continue,
        };
        let is_move = cmd == b"G1" || cmd == b"G0";
        let is_g92 = cmd == b"G92";
        if !is_move && !is_g92 {
            continue;
        }
        for w in words {
            let (letter, num) = (w[0], &w[1..]);
            match letter {
                b'X' if is_move => {
                    if let Some(v) = parse_fixed(num, 3) {
                        s.x.push(v - lx);
                        lx = v;
                    }
                }
                b'Y' if is_move => {
                    if let Some(v) = parse_fixed(num, 3) {
                        s.y.push(v - ly);
                        ly = v;
                    }
                }
                b'E' => {
                    if let Some(v) = parse_fixed(num, 5) {
                        if is_move {
                            s.e.push(v - le);
                        }
                        le = v;
                    }
                }
                b'F' if is_move => {
                    if let Some(v) = parse_fixed(num, 0) {
                        s.f.push(v);
                    }
                }
                _ => {}
            }
        }
    }
    s
}

fn synthetic() -> Streams {
    let mut r = 0x1234_5678_9abc_def0u64;
    let mut next = move || {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        r
    };
    let mut walk = |n: usize, scale: i64| -> Vec<i64> {
        (0..n)
            .map(|_| {
                let a = (next() % 2001) as i64 - 1000;
                let b = (next() % 8) as i64;
                if b == 0 {
                    0
                } else {
                    a * scale / (b * b)
                }
            })
            .collect()
    };
    Streams {
        source: "synthetic random walk (corpus not found)".into(),
        x: walk(200_000, 20),
        y: walk(200_000, 20),
        e: walk(150_000, 3),
        f: walk(50_000, 1)
            .iter()
            .map(|v| 1800 + v.abs() / 50 * 300)
            .collect(),
    }
}

fn varints(vals: &[i64]) -> Vec<u8> {
    let mut out = Vec::with_capacity(vals.len() * 2);
    for &v in vals {
        let mut u = ((v << 1) ^ (v >> 63)) as u64;
        while u >= 0x80 {
            out.push(u as u8 | 0x80);
            u >>= 7;
        }
        out.push(u as u8);
    }
    out
}

fn unvarints(buf: &[u8], out: &mut Vec<i64>) {
    let mut u = 0u64;
    let mut shift = 0;
    for &b in buf {
        u |= ((b & 0x7F) as u64) << shift;
        if b & 0x80 == 0 {
            out.push(((u >> 1) as i64) ^ -((u & 1) as i64));
            u = 0;
            shift = 0;
        } else {
            shift += 7;
        }
    }
}

/// CPU time of this thread in seconds (utime + stime from /proc), so the
/// speed table means something on a machine shared with other jobs.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Million values per CPU second of `f` (which handles `n` values).
fn mvals_per_cpu_s(n: usize, mut f: impl FnMut()) -> Option<f64> {
    f();
    let t0 = cpu_seconds()?;
    let mut iters = 0u64;
    loop {
        f();
        iters += 1;
        let t = cpu_seconds()? - t0;
        if t >= 1.0 {
            return Some(n as f64 * iters as f64 / t / 1e6);
        }
    }
}

fn speed_table(s: &Streams) {
    println!("speed, million values per CPU second (1 thread; /proc utime+stime):");
    println!(
        "{:<10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "stream",
        "adapt-enc",
        "adapt-dec",
        "order0-enc",
        "order0-dec",
        "static-enc",
        "static-dec",
        "zstd19v-dec"
    );
    for (name, vals) in [("x_delta", &s.x), ("e_delta", &s.e)] {
        let n = vals.len();
        let a = encode_ints_adaptive(vals);
        let o = encode_ints_order0(vals);
        let st = encode_ints_static(vals);
        let z = zstd::bulk::compress(&varints(vals), 19).unwrap_or_default();
        let mut out = Vec::with_capacity(n);
        let fmt = |x: Option<f64>| x.map(|v| format!("{v:.1}")).unwrap_or_else(|| "n/a".into());
        let ae = fmt(mvals_per_cpu_s(n, || {
            black_box(encode_ints_adaptive(black_box(vals)));
        }));
        let ad = fmt(mvals_per_cpu_s(n, || {
            out.clear();
            decode_ints_adaptive(black_box(&a), n, &mut out).unwrap();
        }));
        let oe = fmt(mvals_per_cpu_s(n, || {
            black_box(encode_ints_order0(black_box(vals)));
        }));
        let od = fmt(mvals_per_cpu_s(n, || {
            out.clear();
            decode_ints_order0(black_box(&o), n, &mut out).unwrap();
        }));
        let se = fmt(mvals_per_cpu_s(n, || {
            black_box(encode_ints_static(black_box(vals)));
        }));
        let sd = fmt(mvals_per_cpu_s(n, || {
            out.clear();
            decode_ints_static(black_box(&st), n, &mut out).unwrap();
        }));
        let zd = fmt(mvals_per_cpu_s(n, || {
            out.clear();
            let raw = zstd::bulk::decompress(black_box(&z), n * 10).unwrap();
            unvarints(&raw, &mut out);
        }));
        println!("{name:<10} {ae:>10} {ad:>10} {oe:>10} {od:>10} {se:>10} {sd:>10} {zd:>12}");
    }
    println!();
}

fn xz_size(data: &[u8]) -> Option<usize> {
    let mut child = Command::new("xz")
        .args(["-9e", "-c", "--format=xz"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let mut stdin = child.stdin.take()?;
    let data = data.to_vec();
    let writer = std::thread::spawn(move || stdin.write_all(&data));
    let out = child.wait_with_output().ok()?;
    writer.join().ok()?.ok()?;
    out.status.success().then_some(out.stdout.len())
}

fn size_table(s: &Streams) {
    println!("\nsource: {}", s.source);
    println!(
        "{:<10} {:>8} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "stream", "values", "varint", "zstd-19", "xz-9e", "order0", "adaptive", "static"
    );
    println!("{:<10} {:>8} (bytes per value)", "", "");
    for (name, vals) in [
        ("x_delta", &s.x),
        ("y_delta", &s.y),
        ("e_delta", &s.e),
        ("f", &s.f),
    ] {
        let n = vals.len().max(1) as f64;
        let v = varints(vals);
        let z = zstd::bulk::compress(&v, 19).map(|c| c.len()).unwrap_or(0);
        let x = xz_size(&v)
            .map(|b| format!("{:.3}", b as f64 / n))
            .unwrap_or_else(|| "n/a".into());
        let a = encode_ints_adaptive(vals);
        let st = encode_ints_static(vals);
        // Check the round trips while we are here.
        let mut out = Vec::new();
        decode_ints_adaptive(&a, vals.len(), &mut out).expect("adaptive decode");
        assert_eq!(&out, vals);
        out.clear();
        decode_ints_static(&st, vals.len(), &mut out).expect("static decode");
        assert_eq!(&out, vals);
        println!(
            "{:<10} {:>8} {:>8.3} {:>10.3} {:>10} {:>10.3} {:>10.3} {:>10.3}",
            name,
            vals.len(),
            v.len() as f64 / n,
            z as f64 / n,
            x,
            encode_ints_order0(vals).len() as f64 / n,
            a.len() as f64 / n,
            st.len() as f64 / n
        );
    }
    println!();
    if std::env::var_os("GCZ_BENCH_EXPLORE").is_some() {
        for mm in [1usize, 2, 3] {
            for rep in [0usize, 1, 2] {
                {
                    let c = StreamConfig {
                        match_min_len: mm,
                        rep_order: rep,
                        ..StreamConfig::default()
                    };
                    let sizes: Vec<String> = [&s.x, &s.y, &s.e, &s.f]
                        .iter()
                        .map(|v| {
                            format!(
                                "{:.3}",
                                encode_ints_adaptive_with(v, c).len() as f64
                                    / v.len().max(1) as f64
                            )
                        })
                        .collect();
                    println!("match {mm} rep {rep}: {}", sizes.join(" "));
                }
            }
        }
    }
}

fn bench(c: &mut Criterion, s: &Streams) {
    for (name, vals) in [("x_delta", &s.x), ("e_delta", &s.e)] {
        let mut g = c.benchmark_group(format!("entropy/{name}"));
        g.throughput(Throughput::Elements(vals.len() as u64));
        let a = encode_ints_adaptive(vals);
        let st = encode_ints_static(vals);
        let v = varints(vals);
        let z = zstd::bulk::compress(&v, 19).unwrap_or_default();
        g.bench_function(BenchmarkId::new("adaptive", "encode"), |b| {
            b.iter(|| encode_ints_adaptive(black_box(vals)))
        });
        g.bench_function(BenchmarkId::new("adaptive", "decode"), |b| {
            let mut out = Vec::with_capacity(vals.len());
            b.iter(|| {
                out.clear();
                decode_ints_adaptive(black_box(&a), vals.len(), &mut out).unwrap();
            })
        });
        g.bench_function(BenchmarkId::new("static", "encode"), |b| {
            b.iter(|| encode_ints_static(black_box(vals)))
        });
        g.bench_function(BenchmarkId::new("static", "decode"), |b| {
            let mut out = Vec::with_capacity(vals.len());
            b.iter(|| {
                out.clear();
                decode_ints_static(black_box(&st), vals.len(), &mut out).unwrap();
            })
        });
        g.bench_function(BenchmarkId::new("zstd19_varint", "decode"), |b| {
            b.iter(|| zstd::bulk::decompress(black_box(&z), v.len()).unwrap())
        });
        g.finish();
    }
}

fn main() {
    let s = load();
    size_table(&s);
    if std::env::var_os("GCZ_BENCH_NO_SPEED_TABLE").is_none() {
        speed_table(&s);
    }
    let mut c = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2))
        .sample_size(20)
        .configure_from_args();
    bench(&mut c, &s);
    c.final_summary();
}
