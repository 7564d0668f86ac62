//! `gcz encode IN... [-o OUT]`: compress files (or standard input) to `.gcz`.
//! Several inputs are encoded in parallel; each output is written through a
//! temporary file, so a failure leaves nothing behind.

use std::fs;
use std::io::{self, IsTerminal};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use gcz_codec::{EncodeOptions, Level, ModelChoice};

use crate::util::{show, AtomicOutput, CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {
    /// Files to compress (`-` for standard input).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output file (only with one input; `-` for standard output). Default: IN.gcz.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(short, long)]
    pub force: bool,
    /// Nominal block size (decoded bytes), e.g. 512K, 2M; max 16M. Default:
    /// 2M, or 8K with `--profile embedded`.
    #[arg(long, value_parser = parse_size)]
    pub block_size: Option<usize>,
    /// `default`: the best ratio (model 2, zstd text). `embedded`: files a
    /// small board decodes with gcz-core in a fixed 32,064 bytes of
    /// RAM (model 3, 8 KiB blocks, no zstd; FORMAT.md 7.3).
    #[arg(long, value_enum, default_value_t = Profile::Default, conflicts_with = "verbatim")]
    pub profile: Profile,
    /// Level (default profile): `fast` decodes 2.5-2.7x faster for files
    /// 14-23% larger (model 1); `max` is 1-1.5% smaller than `default`
    /// at about its decode speed, with 8 MiB blocks.
    #[arg(long, conflicts_with_all = ["fast", "max"], value_parser = parse_level())]
    pub level: Option<Level>,
    /// `--level fast`.
    #[arg(short = '1', conflicts_with = "max")]
    pub fast: bool,
    /// `--level max`.
    #[arg(short = '9')]
    pub max: bool,
    /// zstd level of the zstd-coded streams (1..=22; default: the level's).
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=22))]
    pub zstd_level: Option<i32>,
    /// Store every block verbatim through zstd (no G-code model): the baseline.
    #[arg(long)]
    pub verbatim: bool,
    /// Number of files encoded at once (default: the number of CPUs).
    #[arg(short, long)]
    pub jobs: Option<usize>,
    /// Threads coding the blocks of one file (default: 2, or 1 on one CPU,
    /// and 1 with several inputs, which run in parallel instead). Each
    /// thread adds about 28 MB of memory; the output does not depend on it.
    #[arg(short = 'T', long)]
    pub threads: Option<usize>,
    /// Print a line per file with sizes and speed.
    #[arg(short, long)]
    pub verbose: bool,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--level NAME`: the names of [`Level::ALL`].
fn parse_level() -> impl clap::builder::TypedValueParser<Value = Level> {
    use clap::builder::TypedValueParser;
    // The parser yields only the names it lists, each a level's.
    clap::builder::PossibleValuesParser::new(Level::ALL.map(Level::name))
        .map(|s: String| Level::from_name(&s).unwrap_or_default())
}

impl Args {
    /// The level asked for (`--level`, `-1`, `-9`; they conflict).
    pub fn level(&self) -> Level {
        match (self.level, self.fast, self.max) {
            (Some(l), ..) => l,
            (None, true, _) => Level::Fast,
            (None, _, true) => Level::Max,
            _ => Level::Default,
        }
    }
}

/// Encoder profile (`--profile`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Profile {
    /// Model 2 and zstd: the best ratio, for hosts.
    Default,
    /// Model 3 only: decodable by gcz-core on a small board.
    Embedded,
}

/// Parses `123`, `64K`, `2M` (binary units).
pub fn parse_size(s: &str) -> Result<usize, String> {
    let t = s.trim();
    let (num, mul) = match t.char_indices().last() {
        Some((i, 'k' | 'K')) => (&t[..i], 1usize << 10),
        Some((i, 'm' | 'M')) => (&t[..i], 1 << 20),
        _ => (t, 1),
    };
    let n: usize = num
        .parse()
        .map_err(|_| format!("{s:?} is not a size like 512K or 2M"))?;
    let v = n.checked_mul(mul).ok_or("size too large")?;
    if v == 0 || v > gcz_codec::encoder::MAX_BLOCK_SIZE {
        return Err(format!(
            "block size must be between 1 byte and {} MiB",
            gcz_codec::encoder::MAX_BLOCK_SIZE >> 20
        ));
    }
    Ok(v)
}

/// A one-line progress bar on standard error (indicatif), shown only on a
/// terminal and for inputs of more than 4 MB.
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    pub fn new(label: &str, total: u64, quiet: bool) -> Self {
        let show = !quiet && total > 4_000_000 && io::stderr().is_terminal();
        let bar = show.then(|| {
            let b = indicatif::ProgressBar::new(total);
            let style = indicatif::ProgressStyle::with_template(
                "{msg} [{bar:30}] {percent:>3}% {binary_bytes_per_sec}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("#  ");
            b.set_style(style);
            b.set_message(label.to_string());
            b
        });
        Progress { bar }
    }

    pub fn update(&mut self, done: u64) {
        if let Some(b) = &self.bar {
            b.set_position(done);
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Maps a codec error on `path` to a CLI error (exit 2 for bad input).
pub fn codec_error(path: &Path, e: gcz_codec::Error) -> CliError {
    let msg = format!("{}: {e}", show(path));
    match e {
        gcz_codec::Error::Io(ref io) if io.kind() != io::ErrorKind::UnexpectedEof => {
            CliError::other(msg)
        }
        _ => CliError::input(msg),
    }
}

fn default_output(input: &Path) -> PathBuf {
    if input == Path::new("-") {
        return PathBuf::from("-");
    }
    let mut s = input.as_os_str().to_owned();
    s.push(".gcz");
    PathBuf::from(s)
}

fn encode_one(
    input: &Path,
    output: &Path,
    a: &Args,
    opts: &EncodeOptions,
    threads: usize,
) -> CliResult {
    let t0 = Instant::now();
    let mut perms = None;
    let (reader, size): (Box<dyn io::Read>, Option<u64>) = if input == Path::new("-") {
        (Box::new(io::stdin().lock()), None)
    } else {
        let f = fs::File::open(input)
            .map_err(|e| CliError::other(format!("cannot open {}: {e}", input.display())))?;
        let m = f
            .metadata()
            .map_err(|e| CliError::other(format!("cannot read {}: {e}", input.display())))?;
        if m.is_dir() {
            return Err(CliError::input(format!(
                "{} is a directory, not a file",
                input.display()
            )));
        }
        let size = if m.is_file() { Some(m.len()) } else { None };
        perms = Some(m.permissions());
        (Box::new(f), size)
    };
    let mut out = AtomicOutput::create_with_permissions(output, a.force, perms)?;
    let mut bar = Progress::new(
        &input.display().to_string(),
        size.unwrap_or(0),
        a.quiet || a.inputs.len() > 1,
    );
    // A Prusa binary G-code (GCDE magic) is read whole and split into its
    // G-code text and a skeleton (FORMAT.md section 10).
    let mut reader = io::BufReader::with_capacity(1 << 16, reader);
    let head = io::BufRead::fill_buf(&mut reader)
        .map_err(|e| CliError::other(format!("cannot read {}: {e}", show(input))))?;
    let res = if gcz_bgcode::is_bgcode(head) {
        let mut all = Vec::with_capacity(size.unwrap_or(0) as usize);
        io::Read::read_to_end(&mut reader, &mut all)
            .map_err(|e| CliError::other(format!("cannot read {}: {e}", show(input))))?;
        let r = gcz_codec::encode_auto(&all, &mut out, opts, threads);
        if let Ok((_, outcome)) = &r {
            bgcode_note(input, outcome, a.quiet);
        }
        r.map(|(st, _)| st)
    } else {
        gcz_codec::encode_reader_threads(reader, &mut out, opts, size, threads, |n| bar.update(n))
    };
    bar.finish();
    let stats = res.map_err(|e| match e {
        gcz_codec::Error::Io(e) => {
            CliError::other(format!("encoding {} to {}: {e}", show(input), show(output)))
        }
        e => codec_error(input, e),
    })?;
    out.commit()?;
    if a.verbose {
        let secs = t0.elapsed().as_secs_f64().max(1e-9);
        eprintln!(
            "{}: {} -> {} bytes ({:.2}x), {} blocks, {:.1} MB/s",
            show(input),
            stats.original_size,
            stats.encoded_size,
            stats.original_size as f64 / stats.encoded_size.max(1) as f64,
            stats.blocks,
            stats.original_size as f64 / secs / 1e6
        );
    }
    Ok(())
}

/// What became of a `.bgcode` input, on stderr (a damaged one always).
fn bgcode_note(input: &Path, outcome: &gcz_codec::BgcodeOutcome, quiet: bool) {
    match outcome {
        gcz_codec::BgcodeOutcome::Split(r) if !quiet => {
            let kept = r.gcode_kept + r.other_kept;
            eprintln!(
                "gcz: {}: Prusa binary G-code: {} G-code blocks as text, {} other blocks; {}",
                show(input),
                r.gcode_rebuilt + r.gcode_kept,
                r.other_rebuilt + r.other_kept,
                if kept == 0 {
                    "every block rebuilds from its content".to_string()
                } else {
                    format!("{kept} blocks kept as their bytes (they do not rebuild)")
                }
            );
        }
        gcz_codec::BgcodeOutcome::Bytes(why) => eprintln!(
            "gcz: {}: stored as bytes, exactly as it is (not split into G-code text): {why}",
            show(input)
        ),
        _ => {}
    }
}

pub fn run(a: Args) -> CliResult {
    if a.output.is_some() && a.inputs.len() > 1 {
        return Err(CliError::other("-o/--output needs exactly one input file"));
    }
    if a.inputs.iter().filter(|p| *p == Path::new("-")).count() > 1 {
        return Err(CliError::other("standard input can be read only once"));
    }
    if a.profile == Profile::Embedded
        && a.block_size
            .is_some_and(|b| b > gcz_codec::encoder::EMBEDDED_BLOCK_SIZE)
    {
        return Err(CliError::other(format!(
            "--profile embedded allows blocks of at most {} KiB (a board holds one stored block in its fixed buffer)",
            gcz_codec::encoder::EMBEDDED_BLOCK_SIZE >> 10
        )));
    }
    if a.profile == Profile::Embedded && (a.level.is_some() || a.fast || a.max) {
        return Err(CliError::input(
            "--level, -1 and -9 choose among the default profile's models; --profile embedded has one",
        ));
    }
    let opts = match a.profile {
        Profile::Embedded => EncodeOptions {
            block_size: a
                .block_size
                .unwrap_or(gcz_codec::encoder::EMBEDDED_BLOCK_SIZE),
            ..EncodeOptions::embedded()
        },
        Profile::Default => {
            let l = EncodeOptions::level(a.level());
            EncodeOptions {
                block_size: a.block_size.unwrap_or(l.block_size),
                zstd_level: a.zstd_level.unwrap_or(l.zstd_level),
                model: if a.verbatim {
                    ModelChoice::Verbatim
                } else {
                    ModelChoice::Auto
                },
                ..l
            }
        }
    };
    let jobs: Vec<(PathBuf, PathBuf)> = a
        .inputs
        .iter()
        .map(|i| {
            let o = a.output.clone().unwrap_or_else(|| default_output(i));
            (i.clone(), o)
        })
        .collect();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    if jobs.len() == 1 {
        // Two threads keep a 1 GB encode under 64 MB resident.
        let threads = a.threads.unwrap_or(cpus.min(2)).max(1);
        return encode_one(&jobs[0].0, &jobs[0].1, &a, &opts, threads);
    }
    let per_file = a.threads.unwrap_or(1).max(1);
    let threads = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, jobs.len());
    let next = AtomicUsize::new(0);
    let errors: Mutex<Vec<(usize, CliError)>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((inp, out)) = jobs.get(i) else {
                    break;
                };
                if let Err(e) = encode_one(inp, out, &a, &opts, per_file) {
                    errors
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .push((i, e));
                }
            });
        }
    });
    let mut errs = errors.into_inner().unwrap_or_else(|p| p.into_inner());
    errs.sort_by_key(|(i, _)| *i);
    let n = errs.len();
    let mut it = errs.into_iter().map(|(_, e)| e);
    match it.next() {
        None => Ok(()),
        Some(first) => {
            let mut code = first.code;
            for e in it {
                eprintln!("gcz: {e}");
                code = code.max(e.code);
            }
            Err(CliError {
                message: if n > 1 {
                    format!("{} ({n} files failed)", first.message)
                } else {
                    first.message
                },
                code,
            })
        }
    }
}
