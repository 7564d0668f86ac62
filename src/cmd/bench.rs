//! `gcz bench DIR...`: one table comparing gcz with gzip -9, xz -9e,
//! zstd -19 --long=27 and Prusa's bgcode (via the pybgcode-jneilliii Python
//! package, if importable) on every G-code file under the given directories,
//! with gcz's encode and decode speed (this process, one thread).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use gcz_codec::{EncodeOptions, ModelChoice};

use super::encode::parse_size;
use crate::util::{CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {
    /// Directories (searched recursively) or files.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Skip gzip/xz/zstd/bgcode (only gcz).
    #[arg(long)]
    pub no_external: bool,
    /// zstd level for gcz's text streams.
    #[arg(short = 'l', long, default_value_t = 3)]
    pub level: i32,
    /// gcz block size.
    #[arg(long, default_value = "2M", value_parser = parse_size)]
    pub block_size: usize,
    /// Benchmark the verbatim (zstd-only) model.
    #[arg(long)]
    pub verbatim: bool,
    /// Minimum seconds spent timing each of encode and decode per file.
    #[arg(long, default_value_t = 0.3)]
    pub min_time: f64,
}

const EXTS: [&str; 8] = ["gcode", "gco", "g", "nc", "ngc", "tap", "cnc", "txt"];

fn collect(p: &Path, out: &mut Vec<PathBuf>) {
    if p.is_file() {
        out.push(p.to_path_buf());
        return;
    }
    let Ok(rd) = std::fs::read_dir(p) else {
        return;
    };
    let mut v: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
    v.sort();
    for q in v {
        if q.is_dir() {
            collect(&q, out);
        } else if q
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| EXTS.contains(&e.to_ascii_lowercase().as_str()))
        {
            out.push(q);
        }
    }
}

/// Size of `cmd args < file` on stdout, or None if the tool is missing or fails.
fn external(file: &Path, cmd: &str, args: &[&str]) -> Option<u64> {
    let f = std::fs::File::open(file).ok()?;
    let mut child = Command::new(cmd)
        .args(args)
        .stdin(Stdio::from(f))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let mut out = child.stdout.take()?;
    let mut n = 0u64;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        match out.read(&mut buf) {
            Ok(0) => break,
            Ok(k) => n += k as u64,
            Err(_) => return None,
        }
    }
    child.wait().ok()?.success().then_some(n)
}

const BGCODE_PY: &str = r#"
import sys, os, tempfile
import pybgcode
from pybgcode import CompressionType as C
E = pybgcode._bgcode.GCodeEncodingType
cfg = pybgcode.get_config()
cfg.compression.print_metadata = C.Deflate
cfg.compression.slicer_metadata = C.Deflate
cfg.compression.gcode = C.Heatshrink_12_4
cfg.gcode_encoding = E.MeatPackComments
d = tempfile.mkdtemp()
for src in sys.argv[1:]:
    out = os.path.join(d, "o.bgcode")
    fi = pybgcode.open(src, "r"); fo = pybgcode.open(out, "wb")
    try:
        r = pybgcode.from_ascii_to_binary(fi, fo, cfg)
    finally:
        pybgcode.close(fo); pybgcode.close(fi)
    print(os.path.getsize(out) if r == pybgcode.EResult.Success else "n/a", flush=True)
"#;

/// bgcode sizes (PrusaSlicer's default export settings) for each file, if pybgcode imports.
fn bgcode_sizes(files: &[PathBuf]) -> Vec<Option<u64>> {
    let none = vec![None; files.len()];
    let Ok(out) = Command::new("python3")
        .arg("-c")
        .arg(BGCODE_PY)
        .args(files)
        .stderr(Stdio::null())
        .output()
    else {
        return none;
    };
    if !out.status.success() {
        return none;
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<Option<u64>> = text.lines().map(|l| l.trim().parse().ok()).collect();
    if v.len() == files.len() {
        v
    } else {
        none
    }
}

/// Runs `f` until `min_time` seconds have passed (at least once); returns
/// the last result and the fastest run's wall-clock time (the fastest run
/// is the least disturbed by other processes).
fn timed<T>(min_time: f64, mut f: impl FnMut() -> T) -> (T, f64) {
    let total = Instant::now();
    let t = Instant::now();
    let mut r = f();
    let mut best = t.elapsed().as_secs_f64();
    let mut runs = 1u32;
    while total.elapsed().as_secs_f64() < min_time && runs < 50 {
        let t = Instant::now();
        r = f();
        best = best.min(t.elapsed().as_secs_f64());
        runs += 1;
    }
    (r, best)
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

pub fn run(a: Args) -> CliResult {
    let mut files = Vec::new();
    for p in &a.paths {
        if !p.exists() {
            return Err(CliError::other(format!("{} does not exist", p.display())));
        }
        collect(p, &mut files);
    }
    if files.is_empty() {
        return Err(CliError::other("no G-code files found"));
    }
    let opts = EncodeOptions {
        block_size: a.block_size,
        zstd_level: a.level,
        model: if a.verbatim {
            ModelChoice::Verbatim
        } else {
            ModelChoice::Auto
        },
    };
    let bg = if a.no_external {
        vec![None; files.len()]
    } else {
        bgcode_sizes(&files)
    };
    let fmt = |v: Option<u64>| v.map_or("n/a".to_string(), |n| n.to_string());
    let mut so = std::io::stdout().lock();
    let _ = writeln!(
        so,
        "| file | original | gcz | gzip -9 | xz -9e | zstd -19 --long=27 | bgcode | gcz/xz | encode MB/s | decode MB/s |"
    );
    let _ = writeln!(so, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut ratios = Vec::new();
    let (mut t_orig, mut t_gcz, mut t_xz) = (0u64, 0u64, 0u64);
    let (mut enc_bytes, mut enc_secs, mut dec_secs) = (0u64, 0f64, 0f64);
    // Per-file speeds, for the medians (the issue's targets are medians
    // over the corpus; small files weigh as much as large ones there).
    let (mut enc_speeds, mut dec_speeds) = (Vec::new(), Vec::new());
    for (i, f) in files.iter().enumerate() {
        let data = std::fs::read(f)
            .map_err(|e| CliError::other(format!("cannot read {}: {e}", f.display())))?;
        let (gcz, te) = timed(a.min_time, || gcz_codec::encode(&data, &opts));
        let gcz =
            gcz.map_err(|e| CliError::other(format!("{}: encode failed: {e}", f.display())))?;
        let (back, td) = timed(a.min_time, || gcz_codec::decode(&gcz));
        match back {
            Ok(b) if b == data => {}
            _ => {
                return Err(CliError::other(format!(
                    "{}: gcz round trip FAILED",
                    f.display()
                )))
            }
        }
        let (gz, xz, zs) = if a.no_external {
            (None, None, None)
        } else {
            (
                external(f, "gzip", &["-9", "-n", "-c"]),
                external(f, "xz", &["-9e", "-T1", "-c"]),
                external(f, "zstd", &["-19", "--long=27", "-q", "-c"]),
            )
        };
        let n = data.len() as u64;
        let rel = xz.map(|x| gcz.len() as f64 / x.max(1) as f64);
        if let Some(r) = rel {
            if n > 0 {
                ratios.push(r);
            }
            t_xz += xz.unwrap_or(0);
        }
        t_orig += n;
        t_gcz += gcz.len() as u64;
        enc_bytes += n;
        enc_secs += te;
        dec_secs += td;
        if n > 0 {
            enc_speeds.push(n as f64 / te.max(1e-9) / 1e6);
            dec_speeds.push(n as f64 / td.max(1e-9) / 1e6);
        }
        let name = f
            .strip_prefix(&a.paths[0])
            .unwrap_or(f)
            .display()
            .to_string();
        let _ = writeln!(
            so,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} |",
            name,
            n,
            gcz.len(),
            fmt(gz),
            fmt(xz),
            fmt(zs),
            fmt(bg[i]),
            rel.map_or("n/a".into(), |r| format!("{r:.3}")),
            n as f64 / te.max(1e-9) / 1e6,
            n as f64 / td.max(1e-9) / 1e6
        );
        let _ = so.flush();
    }
    let _ = writeln!(
        so,
        "\n{} files, {} bytes -> gcz {} bytes; xz -9e {} bytes; median gcz/xz {}; total gcz/xz {}; \
         encode {:.1} MB/s, decode {:.1} MB/s (aggregate, one thread, best-of-runs wall clock); \
         per-file median encode {} MB/s, decode {} MB/s",
        files.len(),
        t_orig,
        t_gcz,
        t_xz,
        median(ratios).map_or("n/a".into(), |m| format!("{m:.3}")),
        if t_xz > 0 {
            format!("{:.3}", t_gcz as f64 / t_xz as f64)
        } else {
            "n/a".into()
        },
        enc_bytes as f64 / enc_secs.max(1e-9) / 1e6,
        enc_bytes as f64 / dec_secs.max(1e-9) / 1e6,
        median(enc_speeds).map_or("n/a".into(), |m| format!("{m:.1}")),
        median(dec_speeds).map_or("n/a".into(), |m| format!("{m:.1}")),
    );
    Ok(())
}
