//! # gcz-send: streaming G-code to a printer over the RepRap/Marlin serial protocol
//!
//! The last stage of gcz: G-code lines (from a plain `.gcode` file, or
//! decoded from a `.gcz` by any producer of lines) go to a printer's serial
//! port the way OctoPrint and Printrun send them:
//!
//! * `N0 M110 N0` resets the line numbering, then every line goes out as
//!   `N<n> <line>*<checksum>` (XOR of the bytes before `*`, in decimal);
//!   comments and blank lines are dropped, whitespace trimmed
//!   ([`clean_line`], [`frame`]).
//! * One line in flight (ping-pong on `ok`), or, with
//!   [`Config::pipeline`], as many as fit the firmware's 128-byte receive
//!   buffer and its command queue (learned from ADVANCED_OK's
//!   `ok N<line> P<planner> B<buffer>`).
//! * `Resend: N` / `rs N` are served from a bounded history, with or without
//!   the extra `ok` Marlin 1.x sends after a resend; `echo:busy:` extends the
//!   timeout; `wait` counts as a prompt to go on, never as a confirmation; a
//!   timeout sends `M105`; a non-line `Error:` (halt, thermal runaway), too
//!   many resends of one line, or no confirmed line for
//!   [`Config::stall_timeout`] stop with a [`SendError`] naming the line and
//!   what the printer said.
//! * Lines longer than the firmware's command buffer ([`Config::max_line`],
//!   Marlin's `MAX_CMD_SIZE`) are refused, by [`check_lines`] before the
//!   print and again before each line is sent.
//! * Optional MeatPack packing ([`meatpack`]), switched on only when the
//!   firmware reports `[MP] ... ON`.
//!
//! [`emulator`] is an emulated Marlin on a pty pair with injected faults,
//! used by the tests (and usable by other crates' tests).
//!
//! ```
//! use gcz_send::emulator::{EmuConfig, Emulator};
//! use gcz_send::{lines_from_reader, send, Config, Program, Quiet, StartAt};
//! use std::io::Cursor;
//!
//! let (printer, port) = Emulator::spawn(EmuConfig::default()).unwrap();
//! let gcode = b"G28 ; home\n\nG1 X10 Y5 (move)\n".to_vec();
//! let program = Program::new(lines_from_reader(Cursor::new(gcode)), StartAt::Beginning);
//! let report = send(Config::fast(), port, program, Default::default(), &mut Quiet).unwrap();
//! assert_eq!(report.lines, 2);
//! let log = printer.finish();
//! assert_eq!(log.program(), vec![(1, "G28".to_string()), (2, "G1 X10 Y5".to_string())]);
//! ```

#[cfg(feature = "cli")]
pub mod cli;
pub mod emulator;
mod host;
mod line;
pub mod meatpack;
mod reply;
mod source;

pub use gcz_gcode::layers::LayerRule;
pub use host::{check_lines, send, Config, Host, Observer, Quiet, Report, SendError, MAX_CMD_SIZE};
pub use line::{checksum, clean_line, frame};
pub use reply::{parse_reply, Reply};
pub use serialport;
pub use source::{lines_from_reader, GcodeLine, Program, RawLines, StartAt, MAX_LINE};
