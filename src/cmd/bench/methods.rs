//! The methods `gcz bench` compares: gcz's levels and profiles (this
//! executable) and the general compressors found on `PATH`, each a pair of
//! commands run in a work directory that holds the input as `in`.

use std::fs::File;
use std::io;
use std::path::Path;
use std::process::{Command, Stdio};

use super::Run;

/// The method sizes are compared with.
pub const REFERENCE: &str = "xz -9e";

/// One command: its arguments (the first is the program), and which work
/// files are its standard input and output (`None`: none, output discarded).
struct Step {
    argv: Vec<String>,
    stdin: Option<&'static str>,
    stdout: Option<&'static str>,
}

impl Step {
    fn new(argv: &[&str], stdin: Option<&'static str>, stdout: Option<&'static str>) -> Self {
        Step {
            argv: argv.iter().map(|s| s.to_string()).collect(),
            stdin,
            stdout,
        }
    }

    /// Runs the command in `dir`; its CPU seconds, or `None` if it failed.
    fn run(&self, dir: &Path) -> io::Result<Option<f64>> {
        let mut c = Command::new(&self.argv[0]);
        c.args(&self.argv[1..])
            .current_dir(dir)
            .stderr(Stdio::null());
        c.stdin(match self.stdin {
            Some(f) => Stdio::from(File::open(dir.join(f))?),
            None => Stdio::null(),
        });
        c.stdout(match self.stdout {
            Some(f) => Stdio::from(File::create(dir.join(f))?),
            None => Stdio::null(),
        });
        let (status, cpu) = cpu_of(c)?;
        Ok(status.then_some(cpu))
    }
}

/// Runs `c` to its end: whether it succeeded, and its CPU seconds (user +
/// system) from the kernel's account of this process's waited-for
/// children.
#[cfg(unix)]
fn cpu_of(mut c: Command) -> io::Result<(bool, f64)> {
    fn children() -> f64 {
        let mut ru = std::mem::MaybeUninit::<libc::rusage>::zeroed();
        // SAFETY: getrusage writes one rusage to the pointer it is given,
        // which points to a zeroed rusage that lives across the call.
        let ok = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, ru.as_mut_ptr()) } == 0;
        if !ok {
            return 0.0;
        }
        // SAFETY: initialised by getrusage (or still zeroed, a valid rusage).
        let ru = unsafe { ru.assume_init() };
        let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
        t(ru.ru_utime) + t(ru.ru_stime)
    }
    let before = children();
    let status = c.status()?;
    Ok((status.success(), children() - before))
}

/// Elsewhere: wall-clock time.
#[cfg(not(unix))]
fn cpu_of(mut c: Command) -> io::Result<(bool, f64)> {
    let t = std::time::Instant::now();
    let status = c.status()?;
    Ok((status.success(), t.elapsed().as_secs_f64()))
}

/// A method: how to compress `in` into `packed` and back into `back`.
pub struct Method {
    pub name: String,
    enc: Step,
    /// `None`: the method does not give the input back byte for byte
    /// (bgcode), so no decode is timed.
    dec: Option<Step>,
    packed: &'static str,
    back: &'static str,
    /// A failure is an error (gcz), not an `n/a`.
    ours: bool,
}

/// Runs `step` until it has used `min_time` CPU seconds or run five times,
/// calling `prep` before each run; the fastest run's CPU time, or `None`
/// if a run failed.
fn timed(step: &Step, dir: &Path, min_time: f64, prep: impl Fn()) -> io::Result<Option<f64>> {
    let (mut best, mut used) = (f64::MAX, 0.0);
    for _ in 0..5 {
        prep();
        let Some(t) = step.run(dir)? else {
            return Ok(None);
        };
        best = best.min(t);
        used += t;
        if used >= min_time {
            break;
        }
    }
    Ok(Some(best))
}

impl Method {
    /// Compresses and decompresses `dir/in` (which holds `data`), checking
    /// the result: the sizes and CPU times, `None` if an external tool
    /// failed.
    pub fn run(&self, dir: &Path, data: &[u8], min_time: f64) -> io::Result<Option<Run>> {
        let clean = |name: &str| {
            let _ = std::fs::remove_file(dir.join(name));
        };
        let Some(encode_cpu_s) = timed(&self.enc, dir, min_time, || clean(self.packed))? else {
            return self.failed("encoding");
        };
        let size = std::fs::metadata(dir.join(self.packed))?.len();
        let mut decode_cpu_s = None;
        if let Some(dec) = &self.dec {
            let Some(t) = timed(dec, dir, min_time, || clean(self.back))? else {
                return self.failed("decoding");
            };
            if std::fs::read(dir.join(self.back))? != data {
                return Err(io::Error::other(
                    "the decoded output differs from the input",
                ));
            }
            decode_cpu_s = Some(t);
        }
        Ok(Some(Run {
            size,
            encode_cpu_s,
            decode_cpu_s,
        }))
    }

    fn failed(&self, what: &str) -> io::Result<Option<Run>> {
        if self.ours {
            Err(io::Error::other(format!("{what} failed")))
        } else {
            Ok(None)
        }
    }
}

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file()))
}

/// A stdin-to-stdout compressor and its decompressor.
fn pipe(name: &str, enc: &[&str], dec: &[&str]) -> Method {
    Method {
        name: name.to_string(),
        enc: Step::new(enc, Some("in"), Some("c")),
        dec: Some(Step::new(dec, Some("c"), Some("back"))),
        packed: "c",
        back: "back",
        ours: false,
    }
}

const BGCODE_PY: &str = r#"
import sys, pybgcode
from pybgcode import CompressionType as C
E = pybgcode._bgcode.GCodeEncodingType
cfg = pybgcode.get_config()
cfg.compression.print_metadata = C.Deflate
cfg.compression.slicer_metadata = C.Deflate
cfg.compression.gcode = C.Heatshrink_12_4
cfg.gcode_encoding = E.MeatPackComments
fi = pybgcode.open(sys.argv[1], "r"); fo = pybgcode.open(sys.argv[2], "wb")
try:
    r = pybgcode.from_ascii_to_binary(fi, fo, cfg)
finally:
    pybgcode.close(fo); pybgcode.close(fi)
sys.exit(0 if r == pybgcode.EResult.Success else 1)
"#;

fn pybgcode_imports() -> bool {
    Command::new("python3")
        .args(["-c", "import pybgcode"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// gcz's levels and profiles, then (unless `no_external`) every installed
/// compressor and level of the frontier, fastest first within a tool.
pub fn available(exe: &Path, no_external: bool) -> Vec<Method> {
    let exe = exe.to_string_lossy().to_string();
    let gcz = |name: &str, opts: &[&str]| {
        let mut enc = vec![exe.as_str(), "encode", "-T", "1", "-q", "-f"];
        enc.extend_from_slice(opts);
        enc.extend_from_slice(&["in", "-o", "c.gcz"]);
        Method {
            name: name.to_string(),
            enc: Step::new(&enc, None, None),
            dec: Some(Step::new(
                &[&exe, "decode", "-T", "1", "-q", "-f", "c.gcz", "-o", "back"],
                None,
                None,
            )),
            packed: "c.gcz",
            back: "back",
            ours: true,
        }
    };
    let mut v = vec![
        gcz("gcz fast", &["--level", "fast"]),
        gcz("gcz default", &[]),
        gcz("gcz max", &["--level", "max"]),
        gcz("gcz embedded", &["--profile", "embedded"]),
    ];
    if no_external {
        return v;
    }
    if on_path("gzip") {
        for l in ["-1", "-9"] {
            v.push(pipe(
                &format!("gzip {l}"),
                &["gzip", l, "-n", "-c"],
                &["gzip", "-d", "-c"],
            ));
        }
    }
    if on_path("zstd") {
        for l in ["-1", "-9", "-19 --long=27"] {
            let mut enc = vec!["zstd", "-q", "-c"];
            enc.extend(l.split(' '));
            v.push(pipe(
                &format!("zstd {l}"),
                &enc,
                &["zstd", "-d", "-q", "-c", "--long=27"],
            ));
        }
    }
    if on_path("xz") {
        for l in ["-1", "-6", "-9e"] {
            v.push(pipe(
                &format!("xz {l}"),
                &["xz", "-T1", "-c", l],
                &["xz", "-d", "-c"],
            ));
        }
    }
    if on_path("brotli") {
        for q in ["5", "11"] {
            v.push(pipe(
                &format!("brotli -q {q}"),
                &["brotli", "-q", q, "-c"],
                &["brotli", "-d", "-c"],
            ));
        }
    }
    if on_path("zpaq") {
        for m in ["3", "5"] {
            v.push(Method {
                name: format!("zpaq -m{m}"),
                enc: Step::new(
                    &["zpaq", "a", "c.zpaq", "in", &format!("-m{m}"), "-t1"],
                    None,
                    None,
                ),
                dec: Some(Step::new(
                    &["zpaq", "x", "c.zpaq", "-to", "x", "-t1", "-force"],
                    None,
                    None,
                )),
                packed: "c.zpaq",
                back: "x/in",
                ours: false,
            });
        }
    }
    if on_path("python3") && pybgcode_imports() {
        v.push(Method {
            name: "bgcode".to_string(),
            enc: Step::new(&["python3", "-c", BGCODE_PY, "in", "c.bgcode"], None, None),
            dec: None,
            packed: "c.bgcode",
            back: "back",
            ours: false,
        });
    }
    v
}
