//! Front-end helpers for `gcz send`: opening the serial port, a progress
//! bar (shown only when stderr is a terminal) and Ctrl-C handling.

use crate::{GcodeLine, Observer, Report};
use serialport::SerialPort;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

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

/// A progress bar over the input lines, with the layer and an ETA.
pub struct ProgressBar {
    bar: indicatif::ProgressBar,
}

impl ProgressBar {
    /// A bar for an input of `total_lines` lines (a counter when unknown).
    /// Hidden unless stderr is a terminal.
    pub fn new(total_lines: Option<u64>) -> Self {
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
        bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        ProgressBar { bar }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Observer for ProgressBar {
    fn acked(&mut self, line: &GcodeLine, _report: &Report) {
        self.bar.set_position(line.file_line);
        self.bar.set_message(format!("layer {}", line.layer));
    }
    fn note(&mut self, message: &str) {
        if self.bar.is_hidden() {
            eprintln!("gcz send: {message}");
        } else {
            self.bar.println(format!("gcz send: {message}"));
        }
    }
}
