//! Front-end helpers for `gcz send`: opening the serial port, a progress
//! bar (shown only when stderr is a terminal) and Ctrl-C handling.

use crate::{GcodeLine, Observer, Report};
use serialport::SerialPort;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Opens a serial port (8N1, no flow control) with the short read timeout
/// the sender expects.
pub fn open_port(path: &str, baud: u32) -> Result<Box<dyn SerialPort>, serialport::Error> {
    serialport::new(path, baud)
        .timeout(Duration::from_millis(5))
        .open()
}

/// Sets up Ctrl-C: the first press asks for a clean stop (the returned flag
/// becomes true), a second one exits at once with status 130.
pub fn stop_on_ctrl_c() -> Result<Arc<AtomicBool>, ctrlc::Error> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    })?;
    Ok(flag)
}

/// Progress over the input lines: percent, line/total, layer, elapsed and
/// ETA. On a terminal an indicatif bar on stderr; otherwise (a log, a
/// pipe) one line on stderr at most every `log_every`, e.g.
/// `gcz send: 42% line 1234/2937, layer 5, elapsed 0:00:12, ETA 0:00:16`.
pub struct ProgressBar {
    bar: indicatif::ProgressBar,
    total: Option<u64>,
    /// Set when stderr is not a terminal.
    log_every: Option<Duration>,
    started: Instant,
    last_log: Instant,
    /// The first acknowledged input line and when (the ETA's base, so a
    /// send resumed with --from-line is timed from where it started).
    first: Option<(u64, Instant)>,
}

impl ProgressBar {
    /// Progress for an input of `total_lines` lines (a counter when
    /// unknown), with a log line every 5 s off a terminal.
    pub fn new(total_lines: Option<u64>) -> Self {
        Self::with_log_interval(total_lines, Duration::from_secs(5))
    }

    /// Like [`ProgressBar::new`], with the interval of the log lines
    /// printed when stderr is not a terminal.
    pub fn with_log_interval(total_lines: Option<u64>, every: Duration) -> Self {
        let (bar, template) = match total_lines {
            Some(t) => (
                indicatif::ProgressBar::new(t.max(1)),
                "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% line {pos}/{len} {msg} ETA {eta}",
            ),
            None => (
                indicatif::ProgressBar::no_length(),
                "{spinner} [{elapsed_precise}] line {pos} {msg} ({per_sec})",
            ),
        };
        let style = indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        bar.set_style(style);
        let terminal = std::io::stderr().is_terminal();
        bar.set_draw_target(if terminal {
            indicatif::ProgressDrawTarget::stderr()
        } else {
            indicatif::ProgressDrawTarget::hidden()
        });
        let now = Instant::now();
        ProgressBar {
            bar,
            total: total_lines,
            log_every: (!terminal).then_some(every),
            started: now,
            last_log: now,
            first: None,
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }

    /// The log line for input line `pos` of `layer`.
    fn log_line(&self, pos: u64, layer: u32, now: Instant) -> String {
        let elapsed = now.duration_since(self.started);
        let mut s = String::from("gcz send: ");
        match self.total {
            Some(t) if t > 0 => {
                let pct = (pos.min(t) as f64 * 100.0 / t as f64).floor();
                s.push_str(&format!("{pct:.0}% line {pos}/{t}"));
            }
            _ => s.push_str(&format!("line {pos}")),
        }
        s.push_str(&format!(", layer {layer}, elapsed {}", hms(elapsed)));
        if let (Some(t), Some((p0, t0))) = (self.total, self.first) {
            let done = pos.saturating_sub(p0);
            let secs = now.duration_since(t0).as_secs_f64();
            if done > 0 && secs > 0.0 {
                let left = t.saturating_sub(pos) as f64 * secs / done as f64;
                s.push_str(&format!(", ETA {}", hms(Duration::from_secs_f64(left))));
            }
        }
        s
    }
}

/// `H:MM:SS`.
fn hms(d: Duration) -> String {
    let s = d.as_secs();
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

impl Observer for ProgressBar {
    fn acked(&mut self, line: &GcodeLine, _report: &Report) {
        let now = Instant::now();
        if self.first.is_none() {
            self.first = Some((line.file_line, now));
        }
        if self.bar.length().is_some_and(|l| line.file_line > l) {
            // The index counts line ends; a last line without one is one more.
            self.bar.set_length(line.file_line);
        }
        self.bar.set_position(line.file_line);
        self.bar.set_message(format!("layer {}", line.layer));
        if let Some(every) = self.log_every {
            if now.duration_since(self.last_log) >= every {
                self.last_log = now;
                eprintln!("{}", self.log_line(line.file_line, line.layer, now));
            }
        }
    }
    fn note(&mut self, message: &str) {
        if self.bar.is_hidden() {
            eprintln!("gcz send: {message}");
        } else {
            self.bar.println(format!("gcz send: {message}"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_line_has_percent_line_layer_elapsed_and_eta() {
        let mut p = ProgressBar::with_log_interval(Some(1001), Duration::from_secs(5));
        let t0 = p.started;
        p.first = Some((1, t0));
        let now = t0 + Duration::from_secs(10);
        // 250 lines in 10 s, 750 to go: 30 s.
        assert_eq!(
            p.log_line(251, 7, now),
            "gcz send: 25% line 251/1001, layer 7, elapsed 0:00:10, ETA 0:00:30"
        );
        let q = ProgressBar::with_log_interval(None, Duration::from_secs(5));
        assert_eq!(
            q.log_line(12, 0, q.started + Duration::from_secs(3725)),
            "gcz send: line 12, layer 0, elapsed 1:02:05"
        );
    }
}
