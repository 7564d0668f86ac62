//! Lines per second through the emulated Marlin on a pty (no baud-rate
//! limit, commands take `exec_us` each): ping-pong versus pipelined, plain
//! versus MeatPack.
//!
//! `cargo run --release -p gcz-send --example emu_throughput -- [lines] [exec_us] [baud]`
//! (baud 0: no pacing)

use gcz_send::emulator::{EmuConfig, Emulator};
use gcz_send::{lines_from_reader, send, Config, Program, Quiet, StartAt};
use std::time::{Duration, Instant};

fn main() {
    let mut args = std::env::args().skip(1);
    let lines: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(5000);
    let exec_us: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(0);
    let baud: u32 = args.next().and_then(|a| a.parse().ok()).unwrap_or(115_200);
    let mut text = String::new();
    for i in 0..lines {
        text.push_str(&format!(
            "G1 X{}.{} Y{}.{} E0.0{} F1800\n",
            i % 200,
            i % 10,
            (i * 7) % 150,
            i % 7,
            i % 10
        ));
    }
    for (pipeline, meatpack, advanced_ok) in [
        (false, false, false),
        (true, false, true),
        (false, true, false),
        (true, true, true),
    ] {
        let emu = EmuConfig {
            advanced_ok,
            meatpack,
            exec_time: Duration::from_micros(exec_us),
            baud: (baud > 0).then_some(baud),
            ..EmuConfig::default()
        };
        let (printer, port) = Emulator::spawn(emu).expect("pty");
        let program = Program::new(
            lines_from_reader(std::io::Cursor::new(text.clone().into_bytes())),
            StartAt::Beginning,
        );
        let cfg = Config {
            pipeline,
            meatpack,
            ..Config::fast()
        };
        let t = Instant::now();
        let r = send(cfg, port, program, Default::default(), &mut Quiet).expect("send");
        let secs = t.elapsed().as_secs_f64();
        let log = printer.finish();
        assert_eq!(log.program().len(), lines);
        println!(
            "pipeline={pipeline:<5} meatpack={meatpack:<5} exec={exec_us}us baud={baud}: {lines} lines in {secs:.2} s = {:.0} lines/s, {} wire bytes",
            lines as f64 / secs,
            r.wire_bytes
        );
    }
}
