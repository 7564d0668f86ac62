//! `gcz send`: stream G-code (plain or `.gcz`) to a printer's serial port
//! over the RepRap/Marlin protocol (see crates/send).

use crate::util::{read_input, show, CliError, CliResult};
use gcz_send::cli::{open_port, stop_on_ctrl_c, ProgressBar};
use gcz_send::{
    check_lines, lines_from_reader, send, Config, LayerRule, Observer, Program, RawLines,
    SendError, StartAt, MAX_CMD_SIZE,
};
use std::fs::File;
use std::io::{self, BufReader, Cursor, Read};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  gcz send part.gcode --port /dev/ttyUSB0\n  gcz send part.gcz --port /dev/ttyACM0 --baud 250000 --meatpack\n  gcz send part.gcode --port /dev/ttyUSB0 --from-line 18342   # resume after Ctrl-C"
)]
pub struct Args {
    /// G-code or .gcz file to print ('-' for standard input).
    pub input: PathBuf,
    /// Serial port of the printer, e.g. /dev/ttyUSB0.
    #[arg(long)]
    pub port: String,
    /// Baud rate.
    #[arg(long, default_value_t = 115200)]
    pub baud: u32,
    /// Skip the first N lines of the input (resume where a send stopped).
    #[arg(long, value_name = "N", conflicts_with = "from_layer")]
    pub from_line: Option<u64>,
    /// Start at the first line of layer N, numbered as `gcz cat --from-layer`
    /// does (FORMAT.md section 6): 0 = the start G-code (everything), 1 = the
    /// first printed layer; slicer layer comments if the first 2 MiB have
    /// them, else moves to a new highest Z. N >= 1 skips the start G-code.
    #[arg(long, value_name = "N")]
    pub from_layer: Option<u32>,
    /// Keep several lines in flight (as many bytes as --rx-buffer minus one,
    /// and no more lines than the firmware's command buffer, learned from
    /// ADVANCED_OK); default is one at a time.
    #[arg(long)]
    pub pipeline: bool,
    /// Size of the firmware's serial receive buffer in bytes (Marlin: 128;
    /// OctoPrint's VirtualPrinter: 64); bounds --pipeline.
    #[arg(long, value_name = "BYTES", default_value_t = 128)]
    pub rx_buffer: usize,
    /// Ask the firmware for MeatPack packing (used only if it reports ON).
    #[arg(long)]
    pub meatpack: bool,
    /// With --meatpack, use MeatPack's no-spaces mode: moves are sent
    /// without spaces (G1X10Y5E0.3) and E packs in 4 bits.
    #[arg(long)]
    pub meatpack_no_spaces: bool,
    /// Seconds without an answer before M105 is sent to provoke one.
    #[arg(long, value_name = "SECS", default_value_t = 10.0)]
    pub timeout: f64,
    /// Seconds to wait for 'start' from a firmware that reboots on open.
    #[arg(long, value_name = "SECS", default_value_t = 5.0)]
    pub startup_wait: f64,
    /// Consecutive resend requests of one line before giving up (a `wait`
    /// in between does not reset the count).
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub max_resends: u32,
    /// The firmware's command buffer in bytes, as Marlin's MAX_CMD_SIZE
    /// counts it: the line as sent (N<n>, the command without its comment,
    /// *checksum) plus its line end. A longer line is refused before the
    /// print starts. 0: no limit.
    #[arg(long, value_name = "BYTES", default_value_t = MAX_CMD_SIZE)]
    pub max_line_length: usize,
    /// Seconds without a confirmed line (the printer answering, but with
    /// resend requests or `wait`, not busy or heating) before giving up.
    #[arg(long, value_name = "SECS", default_value_t = 120.0)]
    pub stall_timeout: f64,
    /// When stderr is not a terminal, print a progress line every SECS.
    #[arg(long, value_name = "SECS", default_value_t = 5.0)]
    pub progress_every: f64,
    /// No progress bar or notes; only errors.
    #[arg(long, short)]
    pub quiet: bool,
}

fn secs(v: f64, what: &str) -> CliResult<Duration> {
    Duration::try_from_secs_f64(v).map_err(|_| {
        CliError::input(format!(
            "--{what} must be a non-negative number of seconds, not {v}"
        ))
    })
}

/// Lines of a `.gcz`, decoded one block at a time.
struct GczLines<R: Read> {
    reader: gcz_codec::Reader<R>,
    data: Vec<u8>,
    pos: usize,
    done: bool,
}

impl<R: Read> Iterator for GczLines<R> {
    type Item = io::Result<Vec<u8>>;
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(nl) = self.data[self.pos..].iter().position(|&b| b == b'\n') {
                let line = self.data[self.pos..self.pos + nl].to_vec();
                self.pos += nl + 1;
                return Some(Ok(line));
            }
            if self.done {
                if self.pos < self.data.len() {
                    let line = self.data[self.pos..].to_vec();
                    self.pos = self.data.len();
                    return Some(Ok(line));
                }
                return None;
            }
            match self.reader.next_block() {
                Ok(Some(block)) => {
                    // Keep a line cut by the block boundary.
                    let mut rest = self.data.split_off(self.pos);
                    rest.extend_from_slice(&block.data);
                    self.data = rest;
                    self.pos = 0;
                }
                Ok(None) => self.done = true,
                Err(e) => {
                    self.done = true;
                    self.data.clear();
                    self.pos = 0;
                    return Some(Err(io::Error::new(
                        io::ErrorKind::InvalidData,
                        e.to_string(),
                    )));
                }
            }
        }
    }
}

fn is_gcz(path: &Path) -> CliResult<bool> {
    let mut f = File::open(path).map_err(|e| cannot_read("open", path, e))?;
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < magic.len() {
        match f.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) => return Err(cannot_read("read", path, e)),
        }
    }
    Ok(got == magic.len() && magic == gcz_codec::container::MAGIC)
}

/// An unreadable input is bad input (exit code 2), like a damaged one.
fn cannot_read(what: &str, path: &Path, e: io::Error) -> CliError {
    CliError::input(format!("cannot {what} {}: {e}", path.display()))
}

/// `read_input`, with its failures as bad input (exit code 2).
fn read_all(path: &Path) -> CliResult<crate::util::Input> {
    read_input(path).map_err(|e| CliError::input(e.message))
}

/// The input as raw lines, its line count when known (plain G-code: its
/// lines; `.gcz`: the line ends its index counts), and the layer rule when
/// the input fixes it (a `.gcz` written before its header named the rule:
/// the legacy rule its index uses; else probed from the first 2 MiB, which
/// gives what the `.gcz` header says).
type Source = (RawLines, Option<u64>, Option<LayerRule>);

/// What `gcz send` reads: standard input (read once, kept in memory so
/// that it can be read twice), or a file, opened anew each time.
enum Input {
    Stdin(Arc<[u8]>),
    File(PathBuf),
}

impl Input {
    fn new(path: &Path) -> CliResult<Self> {
        if path == Path::new("-") {
            return Ok(Input::Stdin(read_all(path)?.to_vec().into()));
        }
        Ok(Input::File(path.to_path_buf()))
    }

    fn open(&self) -> CliResult<Source> {
        let path = match self {
            Input::Stdin(data) => {
                let total = count_lines(data);
                return Ok((
                    lines_from_reader(Cursor::new(data.clone())),
                    Some(total),
                    None,
                ));
            }
            Input::File(p) => p.as_path(),
        };
        if is_gcz(path)? {
            // The index (at the end of the file) gives the line count
            // without decoding; a file whose index cannot be read is still
            // sent block by block, with a line counter instead of a bar.
            let total = read_all(path).ok().and_then(|data| {
                gcz_codec::decoder::read_index(&data, &gcz_codec::Limits::default())
                    .ok()
                    .map(|ix| ix.blocks.iter().map(|b| u64::from(b.lines)).sum::<u64>())
            });
            let f = File::open(path).map_err(|e| cannot_read("open", path, e))?;
            let reader = gcz_codec::Reader::new(BufReader::new(f), gcz_codec::Limits::default())
                .map_err(|e| {
                    CliError::input(format!("{} is not a readable .gcz: {e}", path.display()))
                })?;
            let mode = gcz_codec::layers::mode_from_header_flags(reader.header.flags);
            let rule = (mode == gcz_codec::layers::LayerMode::Legacy).then_some(LayerRule::LEGACY);
            let it = GczLines {
                reader,
                data: Vec::new(),
                pos: 0,
                done: false,
            };
            return Ok((Box::new(it), total, rule));
        }
        let total = count_lines(&read_all(path)?);
        let f = File::open(path).map_err(|e| cannot_read("open", path, e))?;
        Ok((
            lines_from_reader(BufReader::with_capacity(1 << 16, f)),
            Some(total),
            None,
        ))
    }
}

fn count_lines(data: &[u8]) -> u64 {
    let n = data.iter().filter(|&&b| b == b'\n').count() as u64;
    n + u64::from(!data.is_empty() && data.last() != Some(&b'\n'))
}

struct Silent;
impl Observer for Silent {}

pub fn run(a: Args) -> CliResult {
    let cfg = Config {
        timeout: secs(a.timeout, "timeout")?,
        stall_timeout: secs(a.stall_timeout, "stall-timeout")?,
        max_line: a.max_line_length,
        startup_wait: secs(a.startup_wait, "startup-wait")?,
        max_resends: a.max_resends,
        pipeline: a.pipeline,
        rx_budget: a.rx_buffer.saturating_sub(1).max(1),
        meatpack: a.meatpack || a.meatpack_no_spaces,
        meatpack_no_spaces: a.meatpack_no_spaces,
        ..Config::default()
    };
    let start = match (a.from_line, a.from_layer) {
        (Some(n), _) => StartAt::Line(n),
        (None, Some(l)) => StartAt::Layer(l),
        (None, None) => StartAt::Beginning,
    };
    let progress_every = secs(a.progress_every, "progress-every")?;
    let input = Input::new(&a.input)?;
    // Every line against the firmware's command buffer, before the port is
    // opened: a file with a line the printer cannot take is refused whole.
    let (raw, _, rule) = input.open()?;
    check_lines(Program::with_layer_rule(raw, start, rule), &cfg)
        .map_err(|e| send_error(&a.input, e))?;
    let (raw, total, rule) = input.open()?;
    let program = Program::with_layer_rule(raw, start, rule);
    let port = open_port(&a.port, a.baud)
        .map_err(|e| CliError::other(format!("cannot open serial port {}: {e}", a.port)))?;
    let stop = stop_on_ctrl_c()
        .map_err(|e| CliError::other(format!("cannot install the Ctrl-C handler: {e}")))?;
    let t0 = Instant::now();
    let mut silent = Silent;
    let mut bar_obs = ProgressBar::with_log_interval(total, progress_every);
    let observer: &mut dyn Observer = if a.quiet { &mut silent } else { &mut bar_obs };
    let result = send(cfg, port, program, stop, observer);
    bar_obs.finish();
    match result {
        Ok(r) => {
            if !a.quiet {
                let secs = t0.elapsed().as_secs_f64();
                eprintln!(
                    "gcz send: {} lines of {} sent in {:.1} s ({} resend requests, {} timeouts{}{})",
                    r.lines,
                    show(&a.input),
                    secs,
                    r.resend_requests,
                    r.timeouts,
                    if r.meatpack {
                        format!(", MeatPack {} -> {} bytes", r.plain_bytes, r.wire_bytes)
                    } else {
                        String::new()
                    },
                    if r.advanced_ok { ", ADVANCED_OK" } else { "" },
                );
            }
            Ok(())
        }
        Err(e) => Err(send_error(&a.input, e)),
    }
}

/// Exit code 2 for the input's faults (unreadable, a line too long for
/// the printer), 1 for the printer's and the port's.
fn send_error(input: &Path, e: SendError) -> CliError {
    match e {
        SendError::Source { .. } | SendError::LineTooLong { .. } => {
            CliError::input(format!("{}: {e}", show(input)))
        }
        e => CliError::other(e.to_string()),
    }
}
