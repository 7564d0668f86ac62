//! Runs the emulated Marlin on a pty and prints the port to use, e.g.
//! `gcz send part.gcode --port <that path>`. Stops after `secs` seconds.
//!
//! `cargo run -p gcz-send --example marlin_emulator -- [secs] [exec_ms]`

use gcz_send::emulator::{EmuConfig, Emulator};
use std::time::Duration;

fn main() {
    let mut args = std::env::args().skip(1);
    let secs: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(60);
    let exec_ms: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(2);
    let cfg = EmuConfig {
        exec_time: Duration::from_millis(exec_ms),
        boot: None,
        advanced_ok: true,
        meatpack: true,
        ..EmuConfig::default()
    };
    let (emu, _host_end) = Emulator::spawn(cfg).expect("cannot open a pty");
    println!("{}", emu.port_name());
    std::thread::sleep(Duration::from_secs(secs));
    let log = emu.finish();
    eprintln!(
        "executed {} commands, {} errors, {} bytes received",
        log.executed.len(),
        log.errors.len(),
        log.wire_bytes
    );
}
