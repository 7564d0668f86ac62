//! `gcz bench DIR...`: gcz's levels against the general compressors on
//! every G-code file under the given directories, in one run. Every tool,
//! gcz included, runs as a process on a copy of the file in a temporary
//! directory and is timed by its CPU time (user + system, the kernel's
//! account of waited-for children), the fastest of up to five runs; every
//! decoded output is compared with the input. Printed: a per-file table of
//! sizes, then the frontier (per method: the median over the files of the
//! size ratio to `xz -9e` and of the encode and decode speeds); `--json`
//! writes the same numbers, `--svg` the frontier as a chart.

mod chart;
mod methods;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use crate::util::{CliError, CliResult};
use methods::{Method, REFERENCE};

#[derive(clap::Args)]
pub struct Args {
    /// Directories (searched recursively) or files.
    #[arg(required_unless_present = "replot")]
    pub paths: Vec<PathBuf>,
    /// Only gcz's levels, no other tools (sizes relative to the input).
    #[arg(long)]
    pub no_external: bool,
    /// Methods to run, by the names the table prints, comma-separated
    /// (e.g. `gcz default,xz -9e`); default: every installed one (`zpaq
    /// -m5` runs at about 0.25 MB/s each way).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// CPU seconds after which a step is not repeated (each encode and
    /// decode runs until it has used this much, at most five times; the
    /// fastest run counts).
    #[arg(long, default_value_t = 0.2)]
    pub min_time: f64,
    /// Also write every number as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Also draw the frontier (size ratio against decode speed) as SVG.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Run nothing: draw `--svg` from the `--json` of an earlier run.
    #[arg(long, requires = "svg", conflicts_with_all = ["paths", "json"])]
    pub replot: Option<PathBuf>,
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

/// One method on one file.
#[derive(Serialize, Deserialize, Clone, Copy)]
pub struct Run {
    /// Compressed bytes.
    pub size: u64,
    /// CPU seconds of the fastest encode.
    pub encode_cpu_s: f64,
    /// CPU seconds of the fastest decode (`None`: not lossless, not timed).
    pub decode_cpu_s: Option<f64>,
}

#[derive(Serialize, Deserialize)]
struct FileResult {
    file: String,
    original: u64,
    /// Per method (in `methods` order); `null` where the tool failed.
    runs: Vec<Option<Run>>,
}

/// A method's medians over the files it ran on.
#[derive(Serialize, Deserialize, Clone)]
pub struct Summary {
    pub method: String,
    pub files: usize,
    pub total_size: u64,
    /// Median over the files of size / `xz -9e`'s size (`None` without xz).
    pub median_ratio_xz: Option<f64>,
    /// Total size / `xz -9e`'s total, over the files both ran on.
    pub total_ratio_xz: Option<f64>,
    /// Median of original / compressed.
    pub median_ratio_original: f64,
    pub median_encode_mb_s: f64,
    pub median_decode_mb_s: Option<f64>,
}

#[derive(Serialize, Deserialize)]
struct Report {
    machine: String,
    date: String,
    command: String,
    files: Vec<FileResult>,
    methods: Vec<String>,
    frontier: Vec<Summary>,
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

fn summarise(methods: &[Method], files: &[FileResult]) -> Vec<Summary> {
    let xz = methods.iter().position(|m| m.name == REFERENCE);
    methods
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let (mut rx, mut ro, mut enc, mut dec) = (vec![], vec![], vec![], vec![]);
            let (mut n, mut total, mut tm, mut tx) = (0usize, 0u64, 0u64, 0u64);
            for f in files {
                let Some(r) = f.runs[i] else { continue };
                n += 1;
                total += r.size;
                if f.original == 0 {
                    continue;
                }
                let mb = f.original as f64 / 1e6;
                ro.push(f.original as f64 / r.size.max(1) as f64);
                enc.push(mb / r.encode_cpu_s.max(1e-6));
                if let Some(d) = r.decode_cpu_s {
                    dec.push(mb / d.max(1e-6));
                }
                if let Some(x) = xz.and_then(|x| f.runs[x]) {
                    rx.push(r.size as f64 / x.size.max(1) as f64);
                    tm += r.size;
                    tx += x.size;
                }
            }
            Summary {
                method: m.name.clone(),
                files: n,
                total_size: total,
                median_ratio_xz: median(rx),
                total_ratio_xz: (tx > 0).then(|| tm as f64 / tx as f64),
                median_ratio_original: median(ro).unwrap_or(0.0),
                median_encode_mb_s: median(enc).unwrap_or(0.0),
                median_decode_mb_s: median(dec),
            }
        })
        .collect()
}

/// `uname -srm` and the CPU model, for the report.
fn machine() -> String {
    let uname = Command::new("uname")
        .arg("-srm")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_default();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{uname}, {cpu}, {cpus} CPUs")
}

/// Today's UTC date (YYYY-MM-DD), from the system clock.
fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (y, m, d) = civil_from_days((secs / 86_400) as i64);
    format!("{y:04}-{m:02}-{d:02}")
}

/// Days since 1970-01-01 to (year, month, day), proleptic Gregorian
/// (Howard Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (era * 400 + yoe + i64::from(m <= 2), m, d)
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.digits$}"))
}

/// `--replot`: the chart of a saved report.
fn replot(json: &Path, svg: &Path) -> CliResult {
    let text = std::fs::read(json)
        .map_err(|e| CliError::other(format!("cannot read {}: {e}", json.display())))?;
    let r: Report = serde_json::from_slice(&text).map_err(|e| {
        CliError::input(format!(
            "{} is not a gcz bench --json report: {e}",
            json.display()
        ))
    })?;
    let chart = chart::frontier_svg(&r.frontier, &r.machine, &r.date);
    crate::util::write_output(svg, true, chart.as_bytes())
}

pub fn run(a: Args) -> CliResult {
    if let (Some(j), Some(s)) = (&a.replot, &a.svg) {
        return replot(j, s);
    }
    let mut files = Vec::new();
    for p in &a.paths {
        if !p.exists() {
            return Err(CliError::input(format!("{} does not exist", p.display())));
        }
        collect(p, &mut files);
    }
    if files.is_empty() {
        return Err(CliError::input("no G-code files found"));
    }
    let exe = std::env::current_exe()
        .map_err(|e| CliError::other(format!("cannot find the gcz executable: {e}")))?;
    let mut methods = methods::available(&exe, a.no_external);
    if !a.only.is_empty() {
        for o in &a.only {
            if !methods.iter().any(|m| &m.name == o) {
                return Err(CliError::input(format!(
                    "--only: no installed method is called {o:?} (known: {})",
                    methods
                        .iter()
                        .map(|m| m.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        }
        methods.retain(|m| a.only.contains(&m.name));
    }
    let work = tempfile::tempdir()
        .map_err(|e| CliError::other(format!("cannot make a temporary directory: {e}")))?;
    let mut so = std::io::stdout().lock();
    let names: Vec<&str> = methods.iter().map(|m| m.name.as_str()).collect();
    let _ = writeln!(so, "| file | original | {} |", names.join(" | "));
    let _ = writeln!(so, "|---|---:|{}", "---:|".repeat(names.len()));
    let mut results = Vec::new();
    for f in &files {
        let data = std::fs::read(f)
            .map_err(|e| CliError::other(format!("cannot read {}: {e}", f.display())))?;
        let name = f
            .strip_prefix(&a.paths[0])
            .ok()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(f)
            .display()
            .to_string();
        std::fs::write(work.path().join("in"), &data)
            .map_err(|e| CliError::other(format!("cannot write a copy of {name}: {e}")))?;
        let mut runs = Vec::new();
        for m in &methods {
            runs.push(
                m.run(work.path(), &data, a.min_time)
                    .map_err(|e| CliError::other(format!("{name}: {}: {e}", m.name)))?,
            );
        }
        let cells: Vec<String> = runs
            .iter()
            .map(|r| r.map_or("n/a".into(), |r| r.size.to_string()))
            .collect();
        let _ = writeln!(so, "| {name} | {} | {} |", data.len(), cells.join(" | "));
        let _ = so.flush();
        results.push(FileResult {
            file: name,
            original: data.len() as u64,
            runs,
        });
    }
    let frontier = summarise(&methods, &results);
    let report = Report {
        machine: machine(),
        date: today(),
        command: std::env::args()
            .map(|a| {
                if a.contains(char::is_whitespace) {
                    format!("'{a}'")
                } else {
                    a
                }
            })
            .collect::<Vec<_>>()
            .join(" "),
        files: results,
        methods: methods.iter().map(|m| m.name.clone()).collect(),
        frontier,
    };
    let _ = writeln!(
        so,
        "\n{} files; {}; {}; CPU time (user + system) of each tool's process, fastest of up to 5 runs.\n",
        report.files.len(),
        report.machine,
        report.date
    );
    let _ = writeln!(
        so,
        "| method | median size / {REFERENCE} | total / {REFERENCE} | median ratio | median encode MB/s | median decode MB/s |"
    );
    let _ = writeln!(so, "|---|---:|---:|---:|---:|---:|");
    for s in &report.frontier {
        let _ = writeln!(
            so,
            "| {} | {} | {} | {:.2} | {:.1} | {} |",
            s.method,
            fmt_opt(s.median_ratio_xz, 3),
            fmt_opt(s.total_ratio_xz, 3),
            s.median_ratio_original,
            s.median_encode_mb_s,
            fmt_opt(s.median_decode_mb_s, 1)
        );
    }
    let _ = so.flush();
    if let Some(p) = &a.json {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| CliError::other(format!("cannot write JSON: {e}")))?;
        crate::util::write_output(p, true, text.as_bytes())?;
    }
    if let Some(p) = &a.svg {
        let svg = chart::frontier_svg(&report.frontier, &report.machine, &report.date);
        crate::util::write_output(p, true, svg.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        // 2026-12-22 is day 20,809 (date -d 2026-12-22 +%s / 86400).
        assert_eq!(civil_from_days(20_809), (2026, 12, 22));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn medians() {
        assert_eq!(median(vec![]), None);
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
    }
}
