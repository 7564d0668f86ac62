//! The host side of the RepRap/Marlin serial protocol.

use crate::line::frame;
use crate::meatpack;
use crate::reply::{parse_reply, Reply};
use crate::source::{GcodeLine, Program};
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Tuning of the sender. The defaults suit a real printer; tests shorten
/// the timeouts.
#[derive(Debug, Clone)]
pub struct Config {
    /// Silence (no `ok`, `busy`, `wait`, resend or heat-up report) after
    /// which `M105` is sent to provoke an answer.
    pub timeout: Duration,
    /// Consecutive timeouts without any answer before giving up.
    pub max_timeouts: u32,
    /// How long to wait after opening the port for `start` (or any line)
    /// from a firmware that reboots on open.
    pub startup_wait: Duration,
    /// Tries of the `M110 N0` hello before giving up.
    pub hello_tries: u32,
    /// After `Resend:`, how long to wait for the extra `ok` that Marlin 1.x
    /// sends, so it is not taken as the ack of the re-sent line.
    pub resend_ok_grace: Duration,
    /// Consecutive resend requests of one line before giving up.
    pub max_resends: u32,
    /// Sent lines kept for resends.
    pub history: usize,
    /// Several lines in flight, bounded by `rx_budget` and `pipeline_lines`.
    pub pipeline: bool,
    /// Bytes that may be in flight (the firmware's receive buffer, 128 in
    /// Marlin, minus one).
    pub rx_budget: usize,
    /// Lines in flight in pipelined mode until ADVANCED_OK's `B` tells the
    /// firmware's command buffer size (Marlin's BUFSIZE defaults to 4).
    pub pipeline_lines: usize,
    /// Ask for MeatPack and pack lines once the firmware reports it on.
    pub meatpack: bool,
    /// With MeatPack, also ask for its no-spaces mode (`E` packs in 4 bits)
    /// and send G0-G3 lines without spaces (`G1X10Y5E0.3`, which Marlin
    /// and Prusa firmware parse).
    pub meatpack_no_spaces: bool,
    /// How long to wait for the `[MP] ... ON` report.
    pub meatpack_wait: Duration,
    /// After Ctrl-C, how long to wait for the lines in flight.
    pub drain_timeout: Duration,
    /// Longest line the firmware takes, counted as Marlin's `MAX_CMD_SIZE`
    /// counts it: the line as sent (`N<n> `, the command, `*<checksum>`)
    /// plus one byte for the line end, which Marlin stores as the string
    /// terminator. Marlin keeps `MAX_CMD_SIZE - 1` characters and skips the
    /// rest (`process_stream_char` in MarlinFirmware/Marlin
    /// `Marlin/src/gcode/queue.cpp`), so a longer line fails its checksum
    /// forever. 0: no limit.
    pub max_line: usize,
    /// No line confirmed for this long (while the printer is not reporting
    /// busy or heating) ends the send with [`SendError::Stalled`].
    pub stall_timeout: Duration,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            timeout: Duration::from_secs(10),
            max_timeouts: 6,
            startup_wait: Duration::from_secs(5),
            hello_tries: 5,
            resend_ok_grace: Duration::from_millis(100),
            max_resends: 10,
            history: 1024,
            pipeline: false,
            rx_budget: 127,
            pipeline_lines: 4,
            meatpack: false,
            meatpack_no_spaces: false,
            meatpack_wait: Duration::from_secs(2),
            drain_timeout: Duration::from_secs(60),
            max_line: MAX_CMD_SIZE,
            stall_timeout: Duration::from_secs(120),
        }
    }
}

/// Marlin's default `MAX_CMD_SIZE` (`Configuration_adv.h`): the command
/// buffer of one line, terminator included.
pub const MAX_CMD_SIZE: usize = 96;

/// How many of the printer's last lines an error quotes.
const RECENT: usize = 4;

impl Config {
    /// Short timeouts for tests against the emulator (otherwise the
    /// defaults).
    pub fn fast() -> Self {
        Config {
            timeout: Duration::from_millis(300),
            max_timeouts: 5,
            startup_wait: Duration::from_millis(500),
            meatpack_wait: Duration::from_millis(500),
            drain_timeout: Duration::from_secs(3),
            stall_timeout: Duration::from_secs(10),
            ..Config::default()
        }
    }
}

/// Why a send stopped.
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    /// The serial port failed.
    #[error("serial port error while {doing}: {source}")]
    Port {
        doing: &'static str,
        #[source]
        source: io::Error,
    },
    /// Reading the G-code failed.
    #[error("cannot read the G-code after input line {file_line}: {source}")]
    Source {
        file_line: u64,
        #[source]
        source: io::Error,
    },
    /// A line cannot be packed with MeatPack.
    #[error("input line {file_line}: {source}")]
    Pack {
        file_line: u64,
        #[source]
        source: meatpack::PackError,
    },
    /// The firmware reported a fatal error.
    #[error("the printer stopped at input line {file_line} (N{n}) saying \"{message}\"")]
    Printer {
        file_line: u64,
        n: u64,
        message: String,
    },
    /// The printer never answered.
    #[error("no answer from the printer for {waited:?} while waiting for the ok of input line {file_line} (N{n}); last thing it said: \"{last}\"")]
    NoAnswer {
        file_line: u64,
        n: u64,
        waited: Duration,
        last: String,
    },
    /// The printer did not answer the hello.
    #[error("the printer did not answer M110 after {tries} tries; last thing it said: \"{last}\"")]
    NoHello { tries: u32, last: String },
    /// One line was asked for too often (`wait` in between does not reset
    /// the count). `last` is the printer's last error line about it.
    #[error("the printer asked for input line {file_line} (N{n}) {count} times in a row; it said \"{last}\"")]
    TooManyResends {
        file_line: u64,
        n: u64,
        count: u32,
        last: String,
    },
    /// A resend of a line that is not held any more, or was never sent.
    #[error("the printer asked to resend N{asked}, but only N{oldest}..N{newest} can be re-sent")]
    ResendOutOfRange {
        asked: u64,
        oldest: u64,
        newest: u64,
    },
    /// The firmware rebooted during the print.
    #[error("the printer restarted (it said \"start\") after input line {file_line} (N{n}) was acknowledged")]
    Restarted { file_line: u64, n: u64 },
    /// A line does not fit the firmware's command buffer.
    #[error("input line {file_line} is {len} bytes as sent (N{n}, the command without its comment, *checksum and the line end), more than the printer's command buffer holds (--max-line-length {limit})")]
    LineTooLong {
        file_line: u64,
        n: u64,
        len: usize,
        limit: usize,
    },
    /// The printer kept talking but no line was confirmed for too long.
    #[error("no progress for {} s (--stall-timeout): input line {file_line} (N{n}) was never confirmed; the printer's last words: {recent}", waited.as_secs())]
    Stalled {
        file_line: u64,
        n: u64,
        waited: Duration,
        recent: String,
    },
    /// Stopped by the user (Ctrl-C).
    #[error("stopped by request; the last acknowledged line is input line {file_line} (N{n}); resume with --from-line {file_line}")]
    Interrupted { file_line: u64, n: u64 },
}

/// Counts from a finished send.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Report {
    /// G-code lines acknowledged.
    pub lines: u64,
    /// Input line of the last acknowledged line.
    pub last_file_line: u64,
    /// Line number (N) of the last acknowledged line.
    pub last_n: u64,
    /// Lines sent again on request.
    pub resent: u64,
    /// Resend requests honoured.
    pub resend_requests: u64,
    /// Duplicate resend requests ignored (stale lines of a pipeline).
    pub resend_duplicates: u64,
    /// Timeouts (each sent an M105).
    pub timeouts: u64,
    /// `busy` messages seen.
    pub busy: u64,
    /// `wait` messages taken as a prompt.
    pub waits: u64,
    /// `ok`s swallowed after a resend (Marlin 1.x style).
    pub swallowed_oks: u64,
    /// Bytes written to the port.
    pub wire_bytes: u64,
    /// Bytes of the framed lines before packing.
    pub plain_bytes: u64,
    /// MeatPack was on.
    pub meatpack: bool,
    /// The firmware sent ADVANCED_OK counts.
    pub advanced_ok: bool,
    /// Most numbered lines in flight at once.
    pub max_in_flight: usize,
    /// Some ok was ambiguous (after a timeout or `wait`), so a numbered
    /// `M105` was sent after the last line to make the firmware confirm it.
    pub confirmed: bool,
}

/// Progress callback.
pub trait Observer {
    /// A line was acknowledged.
    fn acked(&mut self, _line: &GcodeLine, _report: &Report) {}
    /// Something worth telling the user (e.g. "MeatPack on").
    fn note(&mut self, _message: &str) {}
}

/// An observer that ignores everything.
pub struct Quiet;
impl Observer for Quiet {}

#[derive(Debug, Clone)]
struct Sent {
    n: u64,
    line: GcodeLine,
}

#[derive(Debug, Clone, Copy)]
struct InFlight {
    n: u64,
    bytes: usize,
    /// Sent after the probe with this index (for ADVANCED_OK probe acks).
    probe_epoch: u64,
}

const MAX_REPLY: usize = 1024;

/// The sender: owns the port and the program.
pub struct Host<'a, P: Read + Write> {
    cfg: Config,
    port: P,
    program: Program,
    stop: Arc<AtomicBool>,
    observer: &'a mut dyn Observer,
    rx: Vec<u8>,
    rx_overlong: bool,
    last_text: String,
    /// The printer's last few lines, for error messages.
    recent: VecDeque<String>,
    /// The printer's last `Error:` line about line numbers or checksums.
    last_error: Option<String>,
    /// Highest N the firmware confirmed: by an `ok` that can only be that
    /// line's, or by asking for N+1 (`Resend: N+1` means N was taken).
    /// Acks that may be something else's (`wait`, an `ok` while an M105
    /// probe is open) do not move it. Never decreases.
    progress_n: u64,
    /// When `progress_n` last grew, or the printer last said it is busy or
    /// heating.
    progress_at: Instant,
    history: VecDeque<Sent>,
    /// N of the next new line.
    next_n: u64,
    /// Next N to re-send from the history, if re-sending.
    cursor: Option<u64>,
    inflight: VecDeque<InFlight>,
    inflight_bytes: usize,
    line_window: usize,
    /// Probes (M105) sent whose ok has not come.
    probes: u64,
    probe_epoch: u64,
    uncertain: bool,
    last_activity: Instant,
    timeouts_in_row: u32,
    swallow_until: Option<Instant>,
    /// The previous reply was a Resend.
    after_resend: bool,
    /// Learned: does this firmware send `ok` after `Resend:`?
    resend_ok: Option<bool>,
    last_resend: Option<u64>,
    resends_in_row: u32,
    ignore_dups: usize,
    meatpack_on: bool,
    no_spaces: bool,
    pending: Option<GcodeLine>,
    /// N of the confirming M105 sent at the end, if any.
    sentinel: Option<u64>,
    source_done: bool,
    draining: bool,
    drain_started: Option<Instant>,
    report: Report,
}

/// A G0-G3 move: safe to send without spaces.
fn is_motion(text: &[u8]) -> bool {
    matches!(text.first(), Some(b'G' | b'g'))
        && text.get(1).is_some_and(|c| (b'0'..=b'3').contains(c))
        && !text.get(2).is_some_and(|c| c.is_ascii_digit())
        && !text.contains(&b'"')
}

/// `N<n><line>*<checksum>\n` without the space after the number.
fn frame_tight(n: u64, line: &[u8]) -> Vec<u8> {
    let mut out = frame(n, line);
    // frame() writes "N<n> "; drop that space and recompute the checksum.
    let digits = n.to_string().len();
    out.remove(1 + digits);
    let star = out.iter().rposition(|&b| b == b'*').unwrap_or(out.len());
    out.truncate(star);
    let cs = crate::line::checksum(&out);
    out.push(b'*');
    out.extend_from_slice(cs.to_string().as_bytes());
    out.push(b'\n');
    out
}

/// The line as the firmware's buffer gets it: `N<n> <text>*<cs>\n`, or,
/// with MeatPack's no-spaces mode on, a G0-G3 move without spaces.
fn wire_frame(n: u64, text: &[u8], no_spaces: bool) -> Vec<u8> {
    if no_spaces && is_motion(text) {
        let squeezed: Vec<u8> = text.iter().copied().filter(|&c| c != b' ').collect();
        frame_tight(n, &squeezed)
    } else {
        frame(n, text)
    }
}

/// [`SendError::LineTooLong`] when `framed` (line end included, as
/// Marlin's `MAX_CMD_SIZE` counts it) is over `limit` (0: no limit).
fn check_length(framed: &[u8], n: u64, file_line: u64, limit: usize) -> Result<(), SendError> {
    if limit > 0 && framed.len() > limit {
        return Err(SendError::LineTooLong {
            file_line,
            n,
            len: framed.len(),
            limit,
        });
    }
    Ok(())
}

/// Reads the whole `program` and checks every line against the firmware's
/// command buffer (`cfg.max_line`), numbered as [`Host`] numbers them
/// (N1, N2, ...; spaces dropped from moves when `cfg.meatpack_no_spaces`
/// asks for MeatPack's no-spaces mode). Returns the number of lines, or
/// the first line that does not fit ([`SendError::LineTooLong`]) or cannot
/// be read ([`SendError::Source`]). Run it on a second [`Program`] over the
/// same input before [`send`], to refuse a file before the print starts;
/// [`Host`] checks each line again before it sends it.
pub fn check_lines(mut program: Program, cfg: &Config) -> Result<u64, SendError> {
    let mut n = 0u64;
    let mut last_file_line = 0;
    while let Some(line) = program.next_line() {
        let line = line.map_err(|source| SendError::Source {
            file_line: last_file_line,
            source,
        })?;
        n += 1;
        last_file_line = line.file_line;
        let framed = wire_frame(n, &line.text, cfg.meatpack && cfg.meatpack_no_spaces);
        check_length(&framed, n, line.file_line, cfg.max_line)?;
    }
    Ok(n)
}

/// A halt the printer reported while connecting, before any line of the
/// file was sent (hence line 0).
fn fatal_before_print(message: String) -> SendError {
    SendError::Printer {
        file_line: 0,
        n: 0,
        message,
    }
}

fn is_timeout(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
    )
}

impl<'a, P: Read + Write> Host<'a, P> {
    /// A sender on `port` (whose reads must time out after a few
    /// milliseconds, as serialport's do) for `program`. Setting `stop` asks
    /// for a clean stop: no new lines, the lines in flight are finished.
    pub fn new(
        cfg: Config,
        port: P,
        program: Program,
        stop: Arc<AtomicBool>,
        observer: &'a mut dyn Observer,
    ) -> Self {
        let line_window = cfg.pipeline_lines.max(1);
        Host {
            cfg,
            port,
            program,
            stop,
            observer,
            rx: Vec::new(),
            rx_overlong: false,
            last_text: String::new(),
            recent: VecDeque::new(),
            last_error: None,
            progress_n: 0,
            progress_at: Instant::now(),
            history: VecDeque::new(),
            next_n: 1,
            cursor: None,
            inflight: VecDeque::new(),
            inflight_bytes: 0,
            line_window,
            probes: 0,
            probe_epoch: 0,
            uncertain: false,
            last_activity: Instant::now(),
            timeouts_in_row: 0,
            swallow_until: None,
            after_resend: false,
            resend_ok: None,
            last_resend: None,
            resends_in_row: 0,
            ignore_dups: 0,
            meatpack_on: false,
            no_spaces: false,
            pending: None,
            sentinel: None,
            source_done: false,
            draining: false,
            drain_started: None,
            report: Report::default(),
        }
    }

    /// Gives the port back (e.g. to close it after a test).
    pub fn into_port(self) -> P {
        self.port
    }

    fn write(&mut self, bytes: &[u8], doing: &'static str) -> Result<(), SendError> {
        self.port
            .write_all(bytes)
            .and_then(|_| self.port.flush())
            .map_err(|source| SendError::Port { doing, source })?;
        self.report.wire_bytes += bytes.len() as u64;
        Ok(())
    }

    /// The bytes one line (without newline) takes on the wire: packed if
    /// MeatPack is on.
    fn encode(&self, text: &[u8], file_line: u64) -> Result<Vec<u8>, SendError> {
        if self.meatpack_on {
            meatpack::pack_line(text, self.no_spaces)
                .map_err(|source| SendError::Pack { file_line, source })
        } else {
            let mut v = Vec::with_capacity(text.len() + 1);
            v.extend_from_slice(text);
            v.push(b'\n');
            Ok(v)
        }
    }

    /// Writes one line (without newline), packed if MeatPack is on.
    fn write_line(&mut self, text: &[u8], file_line: u64) -> Result<(), SendError> {
        let wire = self.encode(text, file_line)?;
        self.report.plain_bytes += text.len() as u64 + 1;
        self.write(&wire, "sending a line")
    }

    /// Reads what is available (waiting at most one port timeout) and
    /// returns the complete lines.
    fn poll(&mut self) -> Result<Vec<Reply>, SendError> {
        let mut buf = [0u8; 512];
        let n = match self.port.read(&mut buf) {
            Ok(0) => {
                std::thread::sleep(Duration::from_millis(2));
                0
            }
            Ok(n) => n,
            Err(e) if is_timeout(&e) => 0,
            Err(source) => {
                return Err(SendError::Port {
                    doing: "reading the printer's answer",
                    source,
                })
            }
        };
        let mut out = Vec::new();
        for &b in &buf[..n] {
            if b == b'\n' || b == b'\r' {
                if !self.rx.is_empty() {
                    let line = std::mem::take(&mut self.rx);
                    self.last_text = String::from_utf8_lossy(&line).trim().to_string();
                    if !self.last_text.is_empty() {
                        if self.recent.len() == RECENT {
                            self.recent.pop_front();
                        }
                        self.recent.push_back(self.last_text.clone());
                    }
                    out.push(parse_reply(&line));
                }
                self.rx_overlong = false;
            } else if self.rx.len() < MAX_REPLY {
                self.rx.push(b);
            } else {
                self.rx_overlong = true;
            }
        }
        Ok(out)
    }

    fn last_sent(&self) -> (u64, u64) {
        match self.history.back() {
            Some(s) => (s.line.file_line, s.n),
            None => (0, 0),
        }
    }

    /// Runs the whole send.
    pub fn run(&mut self) -> Result<Report, SendError> {
        self.startup()?;
        if self.cfg.meatpack {
            self.negotiate_meatpack()?;
        }
        self.hello()?;
        if self.cfg.pipeline {
            self.learn_resend_style()?;
        }
        self.progress_at = Instant::now();
        self.main_loop()?;
        self.report.meatpack = self.meatpack_on;
        Ok(self.report.clone())
    }

    /// Waits for `start` or any sign of life after the port opened.
    fn startup(&mut self) -> Result<(), SendError> {
        let until = Instant::now() + self.cfg.startup_wait;
        while Instant::now() < until {
            for r in self.poll()? {
                match r {
                    Reply::Start => {
                        self.observer.note("the printer started");
                        // Let the banner go by.
                        self.quiet_for(Duration::from_millis(50), Duration::from_secs(2))?;
                        return Ok(());
                    }
                    Reply::FatalError(message) => return Err(fatal_before_print(message)),
                    Reply::Ok { .. } | Reply::Busy | Reply::Wait | Reply::Temperature { .. } => {
                        return Ok(())
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }

    /// Reads until nothing arrived for `quiet` (at most `max`), handling
    /// nothing but fatal errors.
    fn quiet_for(&mut self, quiet: Duration, max: Duration) -> Result<(), SendError> {
        let end = Instant::now() + max;
        let mut last = Instant::now();
        while Instant::now() < end && last.elapsed() < quiet {
            let rs = self.poll()?;
            // Temperature auto-reports do not count as talk.
            if rs.iter().any(|r| !matches!(r, Reply::Temperature { .. })) {
                last = Instant::now();
            }
            for r in rs {
                match r {
                    Reply::FatalError(message) => return Err(fatal_before_print(message)),
                    Reply::MeatPack { on, no_spaces } => {
                        self.meatpack_on = on;
                        self.no_spaces = no_spaces;
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }

    fn negotiate_meatpack(&mut self) -> Result<(), SendError> {
        let mut cmd = meatpack::command(meatpack::CMD_ENABLE).to_vec();
        cmd.extend(meatpack::command(if self.cfg.meatpack_no_spaces {
            meatpack::CMD_NO_SPACES_ON
        } else {
            meatpack::CMD_NO_SPACES_OFF
        }));
        // Exactly what OctoPrint-MeatPack sends (`get_command_bytes` in
        // scottmudge/OctoPrint-MeatPack `OctoPrint_MeatPack/meatpack.py`):
        // the signal 0xFF 0xFF and the command byte, nothing after it. Once
        // the enable command is read, Marlin's decoder (`handle_rx_char` in
        // MarlinFirmware/Marlin `Marlin/src/feature/meatpack.cpp`) unpacks
        // every following byte, so a newline sent here would arrive as the
        // packed pair ".0" in front of the hello.
        self.write(&cmd, "asking for MeatPack")?;
        let until = Instant::now() + self.cfg.meatpack_wait;
        let mut seen = false;
        while Instant::now() < until && !seen {
            for r in self.poll()? {
                match r {
                    Reply::MeatPack { on, no_spaces } => {
                        self.meatpack_on = on;
                        self.no_spaces = no_spaces;
                        seen = true;
                    }
                    Reply::FatalError(message) => return Err(fatal_before_print(message)),
                    _ => {}
                }
            }
        }
        // Let the second report and any reply to the stray newline pass.
        self.quiet_for(Duration::from_millis(30), self.cfg.meatpack_wait)?;
        if self.meatpack_on {
            self.observer.note("MeatPack is on");
        } else {
            // A firmware without MeatPack took the six bytes as the start of
            // a line: end it, so that they are one bad line and not a
            // prefix of the hello.
            self.write(b"\n", "ending the MeatPack request")?;
            self.quiet_for(Duration::from_millis(30), self.cfg.meatpack_wait)?;
            self.observer
                .note("the printer did not report MeatPack on; sending unpacked");
        }
        Ok(())
    }

    /// `N0 M110 N0` until an ok.
    fn hello(&mut self) -> Result<(), SendError> {
        let hello = frame(0, b"M110 N0");
        'tries: for _ in 0..self.cfg.hello_tries.max(1) {
            let text = &hello[..hello.len() - 1];
            self.write_line(text, 0)?;
            let until = Instant::now() + self.cfg.timeout;
            while Instant::now() < until {
                for r in self.poll()? {
                    match r {
                        Reply::Ok { buffer, .. } => {
                            if let Some(b) = buffer {
                                self.note_buffer(b);
                            }
                            // Swallow oks of repeated hellos.
                            self.quiet_for(Duration::from_millis(20), Duration::from_millis(200))?;
                            self.last_activity = Instant::now();
                            return Ok(());
                        }
                        Reply::FatalError(message) => return Err(fatal_before_print(message)),
                        Reply::MeatPack { on, no_spaces } => {
                            self.meatpack_on = on;
                            self.no_spaces = no_spaces;
                        }
                        Reply::Resend(_) => {
                            // The hello itself was garbled: say it again
                            // (after the extra ok some firmware sends).
                            self.quiet_for(self.cfg.resend_ok_grace, self.cfg.resend_ok_grace * 4)?;
                            continue 'tries;
                        }
                        _ => {}
                    }
                }
            }
        }
        Err(SendError::NoHello {
            tries: self.cfg.hello_tries.max(1),
            last: self.last_text.clone(),
        })
    }

    /// Pipelined, the `ok` Marlin 1.x adds after `Resend:` cannot be told
    /// from the acks of earlier lines, so ask once: a line with a wrong
    /// number is rejected (never executed) with a resend request, after
    /// which an `ok` follows or not.
    fn learn_resend_style(&mut self) -> Result<(), SendError> {
        let probe = frame(2, b"M105");
        self.write_line(&probe[..probe.len() - 1], 0)?;
        let until = Instant::now() + self.cfg.timeout;
        let mut resend_at = None;
        while Instant::now() < until {
            if let Some(t) = resend_at {
                if Instant::now() >= t {
                    self.resend_ok = Some(false);
                    break;
                }
            }
            for r in self.poll()? {
                match r {
                    Reply::Resend(_) if resend_at.is_none() => {
                        resend_at = Some(Instant::now() + self.cfg.resend_ok_grace);
                    }
                    Reply::Ok { .. } if resend_at.is_some() => {
                        self.resend_ok = Some(true);
                        break;
                    }
                    Reply::Ok { .. } => {
                        // It executed the line: no line-number checking.
                        return Ok(());
                    }
                    Reply::FatalError(message) => return Err(fatal_before_print(message)),
                    _ => {}
                }
            }
            if self.resend_ok.is_some() {
                break;
            }
        }
        self.quiet_for(Duration::from_millis(20), Duration::from_millis(200))?;
        self.last_activity = Instant::now();
        Ok(())
    }

    fn note_buffer(&mut self, b: u32) {
        self.report.advanced_ok = true;
        // At the ok, the acked line still holds a slot.
        let size = (b as usize).saturating_add(1);
        if size > self.line_window {
            self.line_window = size.min(64);
        }
    }

    fn window(&self) -> usize {
        if self.cfg.pipeline {
            self.line_window
        } else {
            1
        }
    }

    /// The next line to put on the wire: from the history when re-sending.
    fn next_to_send(&mut self) -> Result<Option<(u64, GcodeLine, bool)>, SendError> {
        if let Some(c) = self.cursor {
            if c < self.next_n {
                let oldest = self.history.front().map_or(self.next_n, |s| s.n);
                let idx = (c - oldest) as usize;
                if let Some(s) = self.history.get(idx) {
                    return Ok(Some((s.n, s.line.clone(), true)));
                }
            }
            self.cursor = None;
        }
        if self.draining {
            return Ok(None);
        }
        if self.pending.is_none() && !self.source_done {
            match self.program.next_line() {
                None => self.source_done = true,
                Some(Err(source)) => {
                    return Err(SendError::Source {
                        file_line: self.last_sent().0,
                        source,
                    })
                }
                Some(Ok(l)) => self.pending = Some(l),
            }
        }
        Ok(self.pending.clone().map(|l| (self.next_n, l, false)))
    }

    fn fill(&mut self) -> Result<(), SendError> {
        loop {
            if let Some(t) = self.swallow_until {
                if Instant::now() < t {
                    return Ok(());
                }
                // No ok came after the Resend: this firmware does not send one.
                self.swallow_until = None;
                if self.resend_ok.is_none() {
                    self.resend_ok = Some(false);
                }
            }
            if self.inflight.len() >= self.window() {
                return Ok(());
            }
            let Some((n, line, resend)) = self.next_to_send()? else {
                return Ok(());
            };
            let framed = wire_frame(n, &line.text, self.meatpack_on && self.no_spaces);
            if !resend {
                check_length(&framed, n, line.file_line, self.cfg.max_line)?;
            }
            let wire = self.encode(&framed[..framed.len() - 1], line.file_line)?;
            let cost = wire.len();
            if !self.inflight.is_empty() && self.inflight_bytes + cost > self.cfg.rx_budget {
                return Ok(());
            }
            if resend {
                self.cursor = Some(n + 1);
                self.report.resent += 1;
            } else {
                self.pending = None;
                self.next_n += 1;
                self.history.push_back(Sent {
                    n,
                    line: line.clone(),
                });
                while self.history.len() > self.cfg.history.max(1) {
                    self.history.pop_front();
                }
            }
            if self.inflight.is_empty() {
                self.last_activity = Instant::now();
            }
            self.report.plain_bytes += framed.len() as u64;
            self.write(&wire, "sending a line")?;
            self.inflight.push_back(InFlight {
                n,
                bytes: cost,
                probe_epoch: self.probe_epoch,
            });
            self.inflight_bytes += cost;
            self.report.max_in_flight = self.report.max_in_flight.max(self.inflight.len());
        }
    }

    /// Line `f` is done. `confirmed`: the ack can only be this line's (an
    /// `ok` with nothing else open); otherwise (`wait`, an `ok` that may be
    /// an M105 probe's) the sender goes on, but the line counts as
    /// progress only when the firmware confirms it or a later line.
    fn ack_one(&mut self, f: InFlight, confirmed: bool) {
        self.inflight_bytes = self.inflight_bytes.saturating_sub(f.bytes);
        if confirmed && Some(f.n) != self.sentinel {
            self.progress(f.n);
        }
        if Some(f.n) != self.sentinel && (f.n > self.report.last_n || self.report.lines == 0) {
            if let Some(s) = self.history.iter().rev().find(|s| s.n == f.n) {
                let line = s.line.clone();
                self.report.last_n = f.n;
                self.report.last_file_line = line.file_line;
                self.report.lines = f.n;
                self.observer.acked(&line, &self.report);
            }
        }
        if confirmed && self.last_resend.is_some_and(|r| f.n >= r) {
            self.resends_in_row = 0;
        }
    }

    /// The firmware confirmed every line up to N`n`.
    fn progress(&mut self, n: u64) {
        if n > self.progress_n {
            self.progress_n = n;
            self.progress_at = Instant::now();
        }
    }

    fn ack_all(&mut self, confirmed: bool) {
        while let Some(f) = self.inflight.pop_front() {
            self.ack_one(f, confirmed);
        }
        self.inflight_bytes = 0;
    }

    fn handle(&mut self, r: Reply) -> Result<(), SendError> {
        let after_resend = std::mem::take(&mut self.after_resend);
        if after_resend && !matches!(r, Reply::Ok { .. }) && self.swallow_until.is_some() {
            // Not an ok right after the Resend: this firmware sends none.
            self.swallow_until = None;
            self.resend_ok.get_or_insert(false);
        }
        match r {
            Reply::Ok {
                line,
                planner,
                buffer,
                temperature,
            } => {
                self.last_activity = Instant::now();
                self.timeouts_in_row = 0;
                if let Some(b) = buffer {
                    self.note_buffer(b);
                }
                // Marlin 1.x prints "ok" right after "Resend:" (in the same
                // function, so nothing comes between). Known style: swallow
                // it; unknown: it is the companion if we held back (grace).
                if after_resend
                    && line.is_none()
                    && (self.resend_ok == Some(true)
                        || (self.resend_ok.is_none() && self.swallow_until.is_some()))
                {
                    self.swallow_until = None;
                    self.resend_ok = Some(true);
                    self.report.swallowed_oks += 1;
                    return Ok(());
                }
                let advanced = planner.is_some() || buffer.is_some();
                match line {
                    Some(n) => {
                        // ADVANCED_OK names the line: a confirmation.
                        while self.inflight.front().is_some_and(|f| f.n <= n) {
                            if let Some(f) = self.inflight.pop_front() {
                                self.ack_one(f, true);
                            }
                        }
                    }
                    None if advanced
                        || self.report.advanced_ok
                        || (temperature && self.probes > 0) =>
                    {
                        // An unnumbered command's ok, or M105's `ok T:...`
                        // while a probe is open: our probe's. The firmware
                        // answers in order, so everything sent before the
                        // oldest open probe is done.
                        if self.probes > 0 {
                            self.uncertain = true;
                            let epoch = self.probe_epoch - self.probes + 1;
                            self.probes -= 1;
                            while self.inflight.front().is_some_and(|f| f.probe_epoch < epoch) {
                                if let Some(f) = self.inflight.pop_front() {
                                    self.ack_one(f, false);
                                }
                            }
                        }
                    }
                    None => {
                        if let Some(f) = self.inflight.pop_front() {
                            if self.probes > 0 {
                                self.uncertain = true;
                            }
                            // A plain ok is the line's: Marlin answers the
                            // M105 probe with `ok T:...` (the branch above).
                            // Were it a probe's after all (a firmware that
                            // answers M105 with a bare ok), the stall timeout
                            // still bounds a send that makes no progress:
                            // progress counts only lines never confirmed
                            // before.
                            self.ack_one(f, true);
                        } else if self.probes > 0 {
                            self.probes -= 1;
                        }
                    }
                }
            }
            Reply::Resend(n) => {
                self.last_activity = Instant::now();
                self.timeouts_in_row = 0;
                self.resend(n)?;
                self.after_resend = true;
            }
            Reply::Busy => {
                self.report.busy += 1;
                self.last_activity = Instant::now();
                self.progress_at = Instant::now();
                self.timeouts_in_row = 0;
            }
            Reply::Wait => {
                self.last_activity = Instant::now();
                self.timeouts_in_row = 0;
                if !self.inflight.is_empty() && self.swallow_until.is_none() {
                    self.report.waits += 1;
                    self.uncertain = true;
                    if self.cfg.pipeline {
                        // Several lines in flight: some firmware (and
                        // OctoPrint's VirtualPrinter) says `wait` while oks
                        // are still due, so ask with M105 instead of
                        // guessing how many were executed.
                        self.probe()?;
                    } else {
                        // Marlin prints `wait` when its command queue is
                        // empty and no byte is waiting, NO_TIMEOUTS ms after
                        // its last ok (`get_serial_commands` in
                        // MarlinFirmware/Marlin `Marlin/src/gcode/queue.cpp`):
                        // the line in flight was executed and its ok lost,
                        // or it never arrived whole. OctoPrint takes `wait`
                        // while printing as an ok (`supportWait` in
                        // OctoPrint/OctoPrint `src/octoprint/util/comm.py`);
                        // so does the sender, but only as a prompt: the
                        // line is not confirmed (a lost line is asked for
                        // again, with its resend count kept, and the
                        // stall timeout keeps running).
                        self.ack_all(false);
                    }
                }
            }
            Reply::Start => {
                let (file_line, n) = (self.report.last_file_line, self.report.last_n);
                return Err(SendError::Restarted { file_line, n });
            }
            Reply::Temperature { waiting } => {
                if waiting {
                    self.last_activity = Instant::now();
                    self.progress_at = Instant::now();
                }
            }
            Reply::LineError(text) => {
                self.last_activity = Instant::now();
                self.last_error = Some(text);
            }
            Reply::FatalError(message) => {
                let (file_line, n) = match self.inflight.front() {
                    Some(f) => (self.file_line_of(f.n), f.n),
                    None => self.last_sent(),
                };
                return Err(SendError::Printer {
                    file_line,
                    n,
                    message,
                });
            }
            Reply::MeatPack { on, no_spaces } => {
                self.meatpack_on = on;
                self.no_spaces = no_spaces;
            }
            Reply::Other(_) => {}
        }
        Ok(())
    }

    fn file_line_of(&self, n: u64) -> u64 {
        self.history
            .iter()
            .rev()
            .find(|s| s.n == n)
            .map_or(0, |s| s.line.file_line)
    }

    fn resend(&mut self, n: u64) -> Result<(), SendError> {
        self.report.resend_requests += 1;
        self.uncertain = false;
        if self.ignore_dups > 0 && self.last_resend == Some(n) {
            self.ignore_dups -= 1;
            self.report.resend_duplicates += 1;
            self.report.resend_requests -= 1;
            return Ok(());
        }
        // The firmware took every line before n: a confirmation of n - 1,
        // and a correction of any ack (`wait`, a probe's ok) of n or later.
        self.progress(n.saturating_sub(1));
        if self.report.last_n >= n && self.report.lines > 0 {
            let before = n.saturating_sub(1);
            self.report.last_n = before;
            self.report.lines = before;
            self.report.last_file_line = self.file_line_of(before);
        }
        if n == self.next_n {
            // Everything we sent arrived; nothing to re-send.
            return Ok(());
        }
        let oldest = self.history.front().map_or(self.next_n, |s| s.n);
        if n < oldest || n > self.next_n {
            return Err(SendError::ResendOutOfRange {
                asked: n,
                oldest,
                newest: self.next_n.saturating_sub(1),
            });
        }
        if self.last_resend == Some(n) {
            self.resends_in_row += 1;
        } else {
            self.resends_in_row = 1;
        }
        let said = self
            .last_error
            .clone()
            .unwrap_or_else(|| self.last_text.clone());
        if self.resends_in_row > self.cfg.max_resends {
            return Err(SendError::TooManyResends {
                file_line: self.file_line_of(n),
                n,
                count: self.resends_in_row,
                last: said,
            });
        }
        if self.resends_in_row >= 2 {
            let file_line = self.file_line_of(n);
            self.observer.note(&format!(
                "the printer asks for input line {file_line} (N{n}) again ({} times in a row); it said \"{said}\"",
                self.resends_in_row
            ));
        }
        let later = self.inflight.iter().filter(|f| f.n > n).count();
        let has_n = self.inflight.iter().any(|f| f.n == n);
        self.ignore_dups = if has_n {
            later
        } else {
            later.saturating_sub(1)
        };
        self.last_resend = Some(n);
        // Lines before n were accepted (their oks come when they are
        // executed); n and later ones were rejected or flushed.
        self.inflight.retain(|f| f.n < n);
        self.inflight_bytes = self.inflight.iter().map(|f| f.bytes).sum();
        self.cursor = Some(n);
        // Not knowing yet whether an ok follows Resend, hold the re-sent
        // line back a moment so that ok cannot be mistaken for its ack.
        if self.resend_ok.is_none() && self.inflight.is_empty() {
            self.swallow_until = Some(Instant::now() + self.cfg.resend_ok_grace);
        }
        Ok(())
    }

    fn check_timeout(&mut self) -> Result<(), SendError> {
        if self.inflight.is_empty() || self.last_activity.elapsed() < self.cfg.timeout {
            return Ok(());
        }
        if self.timeouts_in_row >= self.cfg.max_timeouts {
            let f = self.inflight.front().copied();
            let n = f.map_or(0, |f| f.n);
            return Err(SendError::NoAnswer {
                file_line: self.file_line_of(n),
                n,
                waited: self.cfg.timeout * self.timeouts_in_row.max(1),
                last: self.last_text.clone(),
            });
        }
        self.timeouts_in_row += 1;
        self.report.timeouts += 1;
        self.probe()
    }

    /// Ends the send when no line was confirmed for `stall_timeout` while
    /// one is due (busy and heat-up reports restart the clock; silence is
    /// [`Host::check_timeout`]'s).
    fn check_stall(&mut self) -> Result<(), SendError> {
        let waiting = !self.inflight.is_empty() || self.cursor.is_some();
        if !waiting || self.progress_at.elapsed() < self.cfg.stall_timeout {
            return Ok(());
        }
        let n = self.progress_n + 1;
        let recent = if self.recent.is_empty() {
            "nothing".to_string()
        } else {
            self.recent
                .iter()
                .map(|l| format!("\"{l}\""))
                .collect::<Vec<_>>()
                .join(", ")
        };
        Err(SendError::Stalled {
            file_line: self.file_line_of(n),
            n,
            waited: self.progress_at.elapsed(),
            recent,
        })
    }

    /// Sends an unnumbered M105 to provoke an answer.
    fn probe(&mut self) -> Result<(), SendError> {
        self.probes += 1;
        self.probe_epoch += 1;
        self.uncertain = true;
        // After a lost resend companion ok we would wait forever.
        self.swallow_until = None;
        self.write_line(b"M105", 0)?;
        self.last_activity = Instant::now();
        Ok(())
    }

    fn main_loop(&mut self) -> Result<(), SendError> {
        let mut confirmed = false;
        loop {
            if !self.draining && self.stop.load(Ordering::SeqCst) {
                self.draining = true;
                self.drain_started = Some(Instant::now());
                self.observer
                    .note("stopping: finishing the lines in flight");
            }
            self.fill()?;
            let idle =
                self.inflight.is_empty() && self.cursor.is_none() && self.swallow_until.is_none();
            if idle && (self.source_done || self.draining) && self.pending.is_none() {
                if self.uncertain && !confirmed && !self.draining && !self.history.is_empty() {
                    // An ok may have been the probe's: make the firmware
                    // confirm the last line by sending a harmless numbered
                    // M105 (a lost line is asked for again).
                    confirmed = true;
                    self.uncertain = false;
                    self.sentinel = Some(self.next_n);
                    self.report.confirmed = true;
                    self.pending = Some(GcodeLine {
                        file_line: self.last_sent().0,
                        layer: self.history.back().map_or(0, |s| s.line.layer),
                        text: b"M105".to_vec(),
                    });
                    continue;
                }
                break;
            }
            if idle && self.draining && self.pending.is_some() {
                break;
            }
            if let Some(t) = self.drain_started {
                if t.elapsed() > self.cfg.drain_timeout {
                    break;
                }
            }
            for r in self.poll()? {
                self.handle(r)?;
            }
            self.check_timeout()?;
            self.check_stall()?;
        }
        if self.draining {
            return Err(SendError::Interrupted {
                file_line: self.report.last_file_line,
                n: self.report.last_n,
            });
        }
        Ok(())
    }
}

/// Sends `program` over `port` with `cfg`; see [`Host`].
pub fn send<P: Read + Write>(
    cfg: Config,
    port: P,
    program: Program,
    stop: Arc<AtomicBool>,
    observer: &mut dyn Observer,
) -> Result<Report, SendError> {
    Host::new(cfg, port, program, stop, observer).run()
}
