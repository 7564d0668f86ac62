//! An emulated Marlin on a pseudo-terminal, for tests without a printer.
//!
//! It follows the rules of Marlin's `queue.cpp` (`get_serial_commands`,
//! `gcode_line_error`, `flush_and_request_resend`, `ok_to_send`): a line
//! starting with `N` must carry the last line number plus one (except
//! `M110`) and a correct `*checksum`; otherwise the firmware answers
//! `Error:Line Number is not Last Line Number+1, Last Line: 41` (or
//! `Error:checksum mismatch, Last Line: 41`, `Error:No Checksum with line
//! number, Last Line: 41`), empties its receive buffer and asks
//! `Resend: 42` (Marlin 1.x then also sends `ok`). Received bytes go through
//! a receive buffer of 128 bytes (bytes that arrive while it is full are
//! lost, as on a real UART) and a command queue of `BUFSIZE` lines; `ok`
//! is sent when a command has been executed. MeatPack is decoded by a port
//! of Marlin's decoder ([`crate::meatpack::Unpacker`]).
//!
//! Faults can be injected per line number: corrupted or lost bytes on the
//! wire, a lost or garbled `ok`, a long command with or without `busy`
//! keep-alives, and a halt. The log tells exactly which commands were
//! executed, so a test can check that none was lost or run twice.

use crate::meatpack::Unpacker;
use serialport::{SerialPort, TTYPort};
use std::collections::{HashMap, VecDeque};
use std::io::{self, Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A fault injected at the line with number `n`.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// A bit of line N flips on the wire, the first `times` times it arrives.
    Corrupt { n: u64, times: u32 },
    /// Line N vanishes on the wire (all its bytes), the first `times` times.
    Lose { n: u64, times: u32 },
    /// Line N is executed but its `ok` is lost (first time only).
    DropOk { n: u64 },
    /// Line N's `ok` arrives garbled (first time only).
    GarbleOk { n: u64 },
    /// Line N takes this long and the firmware says nothing meanwhile.
    Silence { n: u64, duration: Duration },
    /// Line N takes `count * interval`, with `echo:busy: processing` every
    /// `interval` (HOST_KEEPALIVE_FEATURE).
    Busy {
        n: u64,
        count: u32,
        interval: Duration,
    },
    /// When line N is executed the firmware prints `Error:<message>` and
    /// stops answering (kill()).
    Halt { n: u64, message: String },
    /// The first `Resend: N` loses its last byte on the way back.
    GarbleResend { n: u64 },
}

/// How the emulated firmware behaves.
#[derive(Debug, Clone)]
pub struct EmuConfig {
    /// Send `ok` after `Resend:` (Marlin 1.x and early 2.0 do, 2.x does not).
    pub ok_after_resend: bool,
    /// ADVANCED_OK: `ok N<line> P<planner> B<buffer>`.
    pub advanced_ok: bool,
    /// Firmware built with MeatPack.
    pub meatpack: bool,
    /// Reboots when the port opens: drops input for this long, then prints
    /// `start` and a banner.
    pub boot: Option<Duration>,
    /// Receive buffer size (Marlin: 128).
    pub rx_buffer: usize,
    /// Command queue length (Marlin's BUFSIZE: 4).
    pub bufsize: usize,
    /// Time each command takes.
    pub exec_time: Duration,
    /// Temperature auto-report interval (M155).
    pub autoreport: Option<Duration>,
    /// Print `wait` after this long idle (NO_TIMEOUTS).
    pub idle_wait: Option<Duration>,
    /// Injected faults.
    pub faults: Vec<Fault>,
    /// Pace received bytes as on a serial line at this baud rate (10 bits
    /// a byte); `None`: as fast as the pty delivers them. Replies are not
    /// paced.
    pub baud: Option<u32>,
}

impl Default for EmuConfig {
    fn default() -> Self {
        EmuConfig {
            ok_after_resend: false,
            advanced_ok: false,
            meatpack: false,
            boot: Some(Duration::from_millis(30)),
            rx_buffer: 128,
            bufsize: 4,
            exec_time: Duration::ZERO,
            autoreport: None,
            idle_wait: None,
            faults: Vec::new(),
            baud: None,
        }
    }
}

/// One executed command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Executed {
    /// Its line number, if it had one.
    pub n: Option<u64>,
    /// The command without `N<n> ` and `*checksum`.
    pub text: String,
}

/// What the emulator saw and did.
#[derive(Debug, Clone, Default)]
pub struct EmuLog {
    /// Commands executed, in order.
    pub executed: Vec<Executed>,
    /// Error lines sent.
    pub errors: Vec<String>,
    /// Bytes lost because the receive buffer was full.
    pub rx_overflow: usize,
    /// Most bytes held in the receive buffer at once.
    pub rx_peak: usize,
    /// Bytes received on the port (before MeatPack decoding).
    pub wire_bytes: usize,
    /// Whether MeatPack was on at the end.
    pub meatpack_on: bool,
}

impl EmuLog {
    /// The numbered commands executed, without the `M110` hello.
    pub fn program(&self) -> Vec<(u64, String)> {
        self.executed
            .iter()
            .filter_map(|e| e.n.map(|n| (n, e.text.clone())))
            .filter(|(_, t)| !t.starts_with("M110"))
            .collect()
    }
}

/// A running emulator.
pub struct Emulator {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<EmuLog>>,
    name: String,
}

impl Emulator {
    /// Starts an emulated printer on a new pty pair. Returns it and the
    /// host's end of the pair (what `/dev/ttyUSB0` would be), whose read
    /// timeout is set to 5 ms.
    pub fn spawn(cfg: EmuConfig) -> io::Result<(Emulator, TTYPort)> {
        let (mut master, mut slave) = TTYPort::pair().map_err(io::Error::other)?;
        master
            .set_timeout(Duration::from_millis(1))
            .map_err(io::Error::other)?;
        slave
            .set_timeout(Duration::from_millis(5))
            .map_err(io::Error::other)?;
        let name = slave.name().unwrap_or_default();
        let stop = Arc::new(AtomicBool::new(false));
        let st = stop.clone();
        let handle = std::thread::Builder::new()
            .name("marlin-emulator".into())
            .spawn(move || Firmware::new(cfg, master, st).run())?;
        Ok((
            Emulator {
                stop,
                handle: Some(handle),
                name,
            },
            slave,
        ))
    }

    /// The path of the host's end, for `gcz send --port`.
    pub fn port_name(&self) -> &str {
        &self.name
    }

    /// Stops the emulator and returns its log.
    pub fn finish(mut self) -> EmuLog {
        self.stop.store(true, Ordering::SeqCst);
        self.handle
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default()
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

const MAX_CMD_SIZE: usize = 96;

struct Running {
    cmd: Executed,
    done_at: Instant,
    busy_left: u32,
    busy_interval: Duration,
    next_busy: Instant,
}

struct Firmware {
    cfg: EmuConfig,
    port: TTYPort,
    stop: Arc<AtomicBool>,
    log: EmuLog,
    rx: VecDeque<u8>,
    unpacker: Unpacker,
    line: Vec<u8>,
    in_comment: bool,
    last_n: i64,
    queue: VecDeque<Executed>,
    running: Option<Running>,
    arrivals: HashMap<u64, u32>,
    executions: HashMap<u64, u32>,
    garbled_resends: std::collections::HashSet<u64>,
    booted_at: Instant,
    booted: bool,
    halted: bool,
    last_command: Instant,
    next_report: Instant,
    /// Bytes on the wire (paced mode): when each finishes arriving.
    on_wire: VecDeque<(Instant, u8)>,
    wire_clock: Instant,
}

impl Firmware {
    fn new(cfg: EmuConfig, port: TTYPort, stop: Arc<AtomicBool>) -> Self {
        let now = Instant::now();
        Firmware {
            booted_at: now + cfg.boot.unwrap_or(Duration::ZERO),
            booted: cfg.boot.is_none(),
            next_report: now + cfg.autoreport.unwrap_or(Duration::ZERO),
            cfg,
            port,
            stop,
            log: EmuLog::default(),
            rx: VecDeque::new(),
            unpacker: Unpacker::default(),
            line: Vec::new(),
            in_comment: false,
            last_n: 0,
            queue: VecDeque::new(),
            running: None,
            arrivals: HashMap::new(),
            executions: HashMap::new(),
            garbled_resends: std::collections::HashSet::new(),
            halted: false,
            last_command: now,
            on_wire: VecDeque::new(),
            wire_clock: now,
        }
    }

    fn say(&mut self, text: &str) {
        let mut v = text.as_bytes().to_vec();
        v.push(b'\n');
        let _ = self.port.write_all(&v);
        let _ = self.port.flush();
    }

    fn run(mut self) -> EmuLog {
        let mut buf = [0u8; 256];
        while !self.stop.load(Ordering::SeqCst) {
            let now = Instant::now();
            if !self.booted && now >= self.booted_at {
                self.booted = true;
                self.say("start");
                self.say("echo:Marlin (gcz emulator)");
                self.say("echo: Last Updated: 2024-01-01 | Author: (gcz)");
            }
            let n = match self.port.read(&mut buf) {
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut
                            | io::ErrorKind::WouldBlock
                            | io::ErrorKind::Interrupted
                    ) =>
                {
                    0
                }
                Err(_) => {
                    // EIO while no one holds the other end open.
                    std::thread::sleep(Duration::from_millis(2));
                    0
                }
            };
            self.log.wire_bytes += n;
            if self.halted || !self.booted {
                continue;
            }
            match self.cfg.baud {
                None => {
                    for &b in &buf[..n] {
                        self.receive(b);
                    }
                }
                Some(baud) => {
                    let byte_time = Duration::from_secs_f64(10.0 / f64::from(baud.max(1)));
                    let now = Instant::now();
                    for &b in &buf[..n] {
                        self.wire_clock = self.wire_clock.max(now) + byte_time;
                        self.on_wire.push_back((self.wire_clock, b));
                    }
                    let now = Instant::now();
                    while self.on_wire.front().is_some_and(|(t, _)| *t <= now) {
                        if let Some((_, b)) = self.on_wire.pop_front() {
                            self.receive(b);
                        }
                    }
                }
            }
            // Run every command that can run now, then wait for bytes at
            // most until the running command is due.
            loop {
                self.drain_rx();
                let before = (
                    self.log.executed.len(),
                    self.queue.len(),
                    self.running.is_some(),
                );
                self.step();
                let after = (
                    self.log.executed.len(),
                    self.queue.len(),
                    self.running.is_some(),
                );
                if before == after || self.halted {
                    break;
                }
            }
            let now = Instant::now();
            let mut wait = self.running.as_ref().map_or(Duration::from_millis(1), |r| {
                r.done_at
                    .saturating_duration_since(now)
                    .min(Duration::from_millis(1))
            });
            if let Some((t, _)) = self.on_wire.front() {
                wait = wait.min(t.saturating_duration_since(now));
            }
            let _ = self.port.set_timeout(wait);
        }
        self.log.meatpack_on = self.unpacker.active();
        self.log
    }

    /// One byte arrives from the wire: into the receive buffer, or lost
    /// when the buffer stays full.
    fn receive(&mut self, b: u8) {
        if self.rx.len() >= self.cfg.rx_buffer {
            self.drain_rx();
        }
        if self.rx.len() >= self.cfg.rx_buffer {
            self.log.rx_overflow += 1;
        } else {
            self.rx.push_back(b);
            self.log.rx_peak = self.log.rx_peak.max(self.rx.len());
        }
    }

    /// Moves bytes from the receive buffer into the command queue while
    /// the queue has room (`get_serial_commands`).
    fn drain_rx(&mut self) {
        let mut out = Vec::with_capacity(2);
        while self.queue.len() < self.cfg.bufsize && !self.halted {
            let Some(b) = self.rx.pop_front() else { break };
            out.clear();
            if self.cfg.meatpack {
                self.unpacker.push(b, &mut out);
                for r in self.unpacker.take_reports() {
                    self.say(&r);
                }
            } else {
                out.push(b);
            }
            for c in std::mem::take(&mut out) {
                self.serial_char(c);
            }
        }
    }

    fn serial_char(&mut self, c: u8) {
        if c == b'\n' || c == b'\r' {
            self.in_comment = false;
            if self.line.is_empty() {
                return;
            }
            let line = std::mem::take(&mut self.line);
            self.line_done(line);
            return;
        }
        if self.in_comment {
            return;
        }
        if c == b';' {
            self.in_comment = true;
            return;
        }
        if c == 0x08 {
            self.line.pop();
            return;
        }
        self.line.push(c);
        if self.line.len() >= MAX_CMD_SIZE - 1 {
            self.in_comment = true; // skip the rest on overflow
        }
    }

    fn line_number(line: &[u8]) -> Option<u64> {
        let t = line.trim_ascii_start();
        let rest = t.strip_prefix(b"N")?;
        let d = rest.iter().take_while(|c| c.is_ascii_digit()).count();
        std::str::from_utf8(&rest[..d]).ok()?.parse().ok()
    }

    fn line_done(&mut self, mut line: Vec<u8>) {
        // Faults on the wire, keyed by the line's number as sent.
        if let Some(n) = Self::line_number(&line) {
            let k = self.arrivals.entry(n).or_insert(0);
            *k += 1;
            let arrival = *k;
            for f in self.cfg.faults.clone() {
                match f {
                    Fault::Lose { n: fnum, times } if fnum == n && arrival <= times => return,
                    Fault::Corrupt { n: fnum, times } if fnum == n && arrival <= times => {
                        let pos = line.len() / 2;
                        let mut flipped = line[pos] ^ 0x01;
                        if matches!(flipped, b'\n' | b'\r' | b';') {
                            flipped = line[pos] ^ 0x02;
                        }
                        line[pos] = flipped;
                    }
                    _ => {}
                }
            }
        }
        let start = line.iter().take_while(|&&c| c == b' ').count();
        let command = &line[start..];
        let mut n = None;
        if command.first() == Some(&b'N') {
            let is_m110 = command.windows(4).any(|w| w == b"M110");
            let mut npos = 0;
            if is_m110 {
                if let Some(p) = command.iter().skip(4).position(|&c| c == b'N') {
                    npos = p + 4;
                }
            }
            let gcode_n = strtol(&command[npos + 1..]);
            if gcode_n != self.last_n + 1 && !is_m110 {
                return self.line_error("Line Number is not Last Line Number+1, Last Line: ");
            }
            match command.iter().rposition(|&c| c == b'*') {
                Some(apos) => {
                    let cs = gcz_gcode::checksum(&command[..apos]);
                    if strtol(&command[apos + 1..]) != i64::from(cs) {
                        return self.line_error("checksum mismatch, Last Line: ");
                    }
                }
                None => return self.line_error("No Checksum with line number, Last Line: "),
            }
            self.last_n = gcode_n;
            n = u64::try_from(gcode_n).ok();
        }
        let text = strip_for_log(command);
        self.last_command = Instant::now();
        self.queue.push_back(Executed { n, text });
    }

    fn line_error(&mut self, msg: &str) {
        let e = format!("Error:{msg}{}", self.last_n);
        self.log.errors.push(e.clone());
        self.say(&e);
        // Empty the receive buffer (its bytes still pass the MeatPack decoder).
        let mut out = Vec::new();
        while let Some(b) = self.rx.pop_front() {
            if self.cfg.meatpack {
                self.unpacker.push(b, &mut out);
                for r in self.unpacker.take_reports() {
                    self.say(&r);
                }
            }
        }
        self.line.clear();
        self.in_comment = false;
        let want = u64::try_from(self.last_n + 1).unwrap_or(0);
        let mut resend = format!("Resend: {want}");
        if self.cfg.faults.contains(&Fault::GarbleResend { n: want })
            && self.garbled_resends.insert(want)
        {
            resend.pop();
        }
        self.say(&resend);
        if self.cfg.ok_after_resend {
            self.say("ok");
        }
    }

    fn fault_for(&self, n: Option<u64>) -> Vec<Fault> {
        let Some(n) = n else { return Vec::new() };
        self.cfg
            .faults
            .iter()
            .filter(|f| {
                matches!(f,
                    Fault::DropOk { n: x } | Fault::GarbleOk { n: x } | Fault::Silence { n: x, .. }
                    | Fault::Busy { n: x, .. } | Fault::Halt { n: x, .. } if *x == n)
            })
            .cloned()
            .collect()
    }

    fn step(&mut self) {
        let now = Instant::now();
        if self.running.is_none() {
            if let Some(cmd) = self.queue.pop_front() {
                let first = match cmd.n {
                    Some(n) => !self.executions.contains_key(&n),
                    None => true,
                };
                let mut done_at = now + self.cfg.exec_time;
                let mut busy_left = 0;
                let mut busy_interval = Duration::ZERO;
                if first {
                    for f in self.fault_for(cmd.n) {
                        match f {
                            Fault::Silence { duration, .. } => done_at = now + duration,
                            Fault::Busy {
                                count, interval, ..
                            } => {
                                busy_left = count;
                                busy_interval = interval;
                                done_at = now + interval * (count + 1);
                            }
                            Fault::Halt { message, .. } => {
                                self.log.executed.push(cmd.clone());
                                let e = format!("Error:{message}");
                                self.log.errors.push(e.clone());
                                self.say(&e);
                                self.say("Error:Printer halted. kill() called!");
                                self.halted = true;
                                return;
                            }
                            _ => {}
                        }
                    }
                }
                self.running = Some(Running {
                    cmd,
                    done_at,
                    busy_left,
                    busy_interval,
                    next_busy: now + busy_interval,
                });
            }
        }
        if let Some(r) = self.running.as_mut() {
            if r.busy_left > 0 && now >= r.next_busy {
                r.busy_left -= 1;
                r.next_busy = now + r.busy_interval;
                self.say("echo:busy: processing");
            }
        }
        if self.running.as_ref().is_some_and(|r| now >= r.done_at) {
            if let Some(r) = self.running.take() {
                self.execute(r.cmd);
                self.last_command = Instant::now();
            }
        }
        if let Some(iv) = self.cfg.autoreport {
            if now >= self.next_report {
                self.next_report = now + iv;
                self.say(" T:20.00 /0.00 B:20.00 /0.00 @:0 B@:0");
            }
        }
        if let Some(w) = self.cfg.idle_wait {
            if self.queue.is_empty()
                && self.running.is_none()
                && self.rx.is_empty()
                && now.duration_since(self.last_command) >= w
            {
                self.say("wait");
                self.last_command = now;
            }
        }
    }

    fn execute(&mut self, cmd: Executed) {
        let first = match cmd.n {
            Some(n) => {
                let k = self.executions.entry(n).or_insert(0);
                *k += 1;
                *k == 1
            }
            None => true,
        };
        let word = cmd
            .text
            .split_whitespace()
            .next()
            .unwrap_or("")
            .to_ascii_uppercase();
        if word == "M110" {
            if let Some(v) = cmd
                .text
                .split_whitespace()
                .find_map(|w| w.strip_prefix('N'))
            {
                self.last_n = strtol(v.as_bytes());
            }
        }
        let faults = if first {
            self.fault_for(cmd.n)
        } else {
            Vec::new()
        };
        self.log.executed.push(cmd.clone());
        if word == "M105" {
            // M105 prints its own ok (no ADVANCED_OK counts).
            self.say("ok T:20.00 /0.00 B:20.00 /0.00 @:0 B@:0");
            return;
        }
        if faults.iter().any(|f| matches!(f, Fault::DropOk { .. })) {
            return;
        }
        if faults.iter().any(|f| matches!(f, Fault::GarbleOk { .. })) {
            self.say("o\u{7f}");
            return;
        }
        if self.cfg.advanced_ok {
            let free = self.cfg.bufsize.saturating_sub(self.queue.len() + 1);
            match cmd.n {
                Some(n) => self.say(&format!("ok N{n} P15 B{free}")),
                None => self.say(&format!("ok P15 B{free}")),
            }
        } else {
            self.say("ok");
        }
    }
}

/// C's `strtol(s, nullptr, 10)` on a byte string: leading spaces, a sign,
/// digits; 0 if none.
fn strtol(s: &[u8]) -> i64 {
    let t = s.trim_ascii_start();
    let (neg, t) = match t.first() {
        Some(b'-') => (true, &t[1..]),
        Some(b'+') => (false, &t[1..]),
        _ => (false, t),
    };
    let mut v: i64 = 0;
    for &c in t.iter().take_while(|c| c.is_ascii_digit()) {
        v = v.saturating_mul(10).saturating_add(i64::from(c - b'0'));
    }
    if neg {
        -v
    } else {
        v
    }
}

/// The command as the parser sees it: without `N<n>` and `*checksum`.
fn strip_for_log(command: &[u8]) -> String {
    let mut c = command;
    if c.first() == Some(&b'N') {
        let d = c[1..]
            .iter()
            .take_while(|x| x.is_ascii_digit() || **x == b'-')
            .count();
        c = &c[1 + d..];
        c = c.trim_ascii_start();
    }
    if let Some(a) = c.iter().rposition(|&x| x == b'*') {
        c = &c[..a];
    }
    String::from_utf8_lossy(c.trim_ascii()).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strtol_like_c() {
        assert_eq!(strtol(b"42 G1"), 42);
        assert_eq!(strtol(b" -3"), -3);
        assert_eq!(strtol(b"x"), 0);
        assert_eq!(strip_for_log(b"N12 G1 X1*99"), "G1 X1");
        assert_eq!(strip_for_log(b"M105"), "M105");
    }
}
