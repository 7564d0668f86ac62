//! The sender against the emulated Marlin on a pty pair, with faults.
//! Every test checks that the emulator executed exactly the program's
//! lines, in order, none twice, none lost.

use gcz_send::emulator::{EmuConfig, EmuLog, Emulator, Fault};
use gcz_send::{
    clean_line, lines_from_reader, send, Config, Program, Quiet, Report, SendError, StartAt,
};
use std::io::Cursor;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn gcode(lines: usize) -> String {
    let mut s = String::from("; test program\nG28 ; home\nM83\n");
    for i in 0..lines {
        s.push_str(&format!(
            "G1 X{}.{} Y{} E0.{:03} F1800\n",
            i % 200,
            i % 10,
            (i * 7) % 150,
            i % 1000
        ));
        if i % 10 == 0 {
            s.push_str(&format!(";LAYER:{}\n\n", i / 10));
        }
    }
    s.push_str("M84 ; motors off\n");
    s
}

fn expected(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|l| clean_line(l.as_bytes()))
        .map(|v| String::from_utf8(v).unwrap())
        .collect()
}

fn run(text: &str, cfg: Config, emu: EmuConfig) -> (Result<Report, SendError>, EmuLog) {
    let (printer, port) = Emulator::spawn(emu).unwrap();
    let program = program_of(text, StartAt::Beginning);
    let t = Instant::now();
    let r = send(
        cfg,
        port,
        program,
        Arc::new(AtomicBool::new(false)),
        &mut Quiet,
    );
    assert!(
        t.elapsed() < Duration::from_secs(20),
        "took {:?}",
        t.elapsed()
    );
    std::thread::sleep(Duration::from_millis(20));
    (r, printer.finish())
}

/// The program of `text`, from `start`.
fn program_of(text: &str, start: StartAt) -> Program {
    Program::new(
        lines_from_reader(Cursor::new(text.as_bytes().to_vec())),
        start,
    )
}

/// A stop flag that a thread raises after `d`.
fn stop_after(d: Duration) -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    std::thread::spawn(move || {
        std::thread::sleep(d);
        s2.store(true, std::sync::atomic::Ordering::SeqCst);
    });
    stop
}

/// Exactly the expected lines, numbered 1.., with the confirming M105 at
/// the end when the report says one was sent.
fn assert_exact(text: &str, report: &Report, log: &EmuLog) {
    let want = expected(text);
    let mut got = log.program();
    if report.confirmed {
        let last = got.pop().expect("confirming M105");
        assert_eq!(last.1, "M105");
    }
    let texts: Vec<String> = got.iter().map(|x| x.1.clone()).collect();
    assert_eq!(
        texts.len(),
        want.len(),
        "executed {} lines, expected {}",
        texts.len(),
        want.len()
    );
    for (i, (g, w)) in texts.iter().zip(&want).enumerate() {
        assert_eq!(g, w, "line {i}");
    }
    for (i, (n, _)) in got.iter().enumerate() {
        assert_eq!(*n, i as u64 + 1, "numbers in order, none twice");
    }
    assert_eq!(report.lines, want.len() as u64);
}

/// [`run`], which must succeed with exactly the program executed
/// ([`assert_exact`]).
#[track_caller]
fn run_exact(text: &str, cfg: Config, emu: EmuConfig) -> (Report, EmuLog) {
    let (r, log) = run(text, cfg, emu);
    let r = r.unwrap();
    assert_exact(text, &r, &log);
    (r, log)
}

/// The default emulator with `faults`.
fn with_faults(faults: Vec<Fault>) -> EmuConfig {
    EmuConfig {
        faults,
        ..EmuConfig::default()
    }
}

#[test]
fn clean_run() {
    let text = gcode(200);
    let (r, log) = run(&text, Config::fast(), EmuConfig::default());
    let r = r.unwrap();
    assert_exact(&text, &r, &log);
    assert_eq!(r.resend_requests, 0);
    assert_eq!(r.timeouts, 0);
    assert!(log.errors.is_empty());
}

#[test]
fn corrupted_bytes_both_resend_styles() {
    let text = gcode(120);
    for ok_after_resend in [false, true] {
        let emu = EmuConfig {
            ok_after_resend,
            faults: vec![
                Fault::Corrupt { n: 5, times: 1 },
                Fault::Corrupt { n: 40, times: 3 },
                Fault::Corrupt { n: 41, times: 1 },
                Fault::Corrupt { n: 100, times: 2 },
            ],
            ..EmuConfig::default()
        };
        let (r, log) = run_exact(&text, Config::fast(), emu);
        assert_eq!(r.resend_requests, 7, "{r:?}");
        assert!(log
            .errors
            .iter()
            .any(|e| e.starts_with("Error:checksum mismatch, Last Line: ")
                || e.starts_with("Error:Line Number is not Last Line Number+1, Last Line: ")));
        if ok_after_resend {
            assert_eq!(r.swallowed_oks, 7, "{r:?}");
        }
        assert_eq!(r.timeouts, 0, "no stall: {r:?}");
    }
}

#[test]
fn lost_lines_are_asked_again() {
    let text = gcode(60);
    let emu = with_faults(vec![
        Fault::Lose { n: 10, times: 1 },
        Fault::Lose { n: 30, times: 2 },
    ]);
    let (r, log) = run_exact(&text, Config::fast(), emu);
    assert!(r.timeouts >= 3, "{r:?}");
    assert!(
        log.errors
            .iter()
            .any(|e| e == "Error:Line Number is not Last Line Number+1, Last Line: 9"),
        "{:?}",
        log.errors
    );
}

#[test]
fn dropped_and_garbled_oks() {
    let text = gcode(60);
    let emu = with_faults(vec![
        Fault::DropOk { n: 7 },
        Fault::GarbleOk { n: 20 },
        Fault::DropOk { n: 63 },
    ]);
    let (r, _) = run_exact(&text, Config::fast(), emu);
    assert!(r.timeouts >= 3, "{r:?}");
}

#[test]
fn busy_storm_extends_the_timeout() {
    let text = gcode(30);
    let emu = with_faults(vec![Fault::Busy {
        n: 3,
        count: 20,
        interval: Duration::from_millis(60),
    }]);
    // 1.26 s of busy (every 60 ms) against a 300 ms timeout.
    let (r, _) = run_exact(&text, Config::fast(), emu);
    assert_eq!(r.timeouts, 0, "{r:?}");
    assert!(r.busy >= 18, "{r:?}");
}

#[test]
fn silence_sends_m105() {
    let text = gcode(30);
    let emu = with_faults(vec![Fault::Silence {
        n: 4,
        duration: Duration::from_millis(700),
    }]);
    let (r, log) = run_exact(&text, Config::fast(), emu);
    assert!(r.timeouts >= 1, "{r:?}");
    assert!(log
        .executed
        .iter()
        .any(|e| e.n.is_none() && e.text == "M105"));
}

#[test]
fn wait_is_a_prompt() {
    let text = gcode(30);
    let cfg = Config {
        timeout: Duration::from_secs(5),
        ..Config::fast()
    };
    let emu = EmuConfig {
        idle_wait: Some(Duration::from_millis(100)),
        faults: vec![Fault::DropOk { n: 5 }, Fault::Lose { n: 12, times: 1 }],
        ..EmuConfig::default()
    };
    let t = Instant::now();
    let (r, _) = run_exact(&text, cfg, emu);
    assert!(r.waits >= 2, "{r:?}");
    assert_eq!(r.timeouts, 0);
    assert!(t.elapsed() < Duration::from_secs(3));
}

#[test]
fn halt_stops_with_the_printers_words() {
    let text = gcode(50);
    let emu = with_faults(vec![Fault::Halt {
        n: 20,
        message: "Thermal Runaway, system stopped! Heater_ID: 0".into(),
    }]);
    let (r, log) = run(&text, Config::fast(), emu);
    let e = r.unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SendError::Printer { n: 20, .. }), "{msg}");
    assert!(msg.contains("Thermal Runaway"), "{msg}");
    assert_eq!(log.program().len(), 20);
}

#[test]
fn endless_corruption_gives_up() {
    let text = gcode(20);
    let emu = with_faults(vec![Fault::Corrupt { n: 6, times: 1000 }]);
    let (r, log) = run(&text, Config::fast(), emu);
    let e = r.unwrap_err();
    assert!(
        matches!(
            e,
            SendError::TooManyResends {
                n: 6,
                count: 11,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("N6"), "{e}");
    assert_eq!(log.program().len(), 5);
}

#[test]
fn no_answer_gives_up() {
    let text = gcode(20);
    let emu = with_faults(vec![Fault::Silence {
        n: 3,
        duration: Duration::from_secs(30),
    }]);
    let cfg = Config {
        max_timeouts: 2,
        timeout: Duration::from_millis(150),
        ..Config::fast()
    };
    let (r, _log) = run(&text, cfg, emu);
    let e = r.unwrap_err();
    assert!(matches!(e, SendError::NoAnswer { n: 3, .. }), "{e}");
}

#[test]
fn reboot_on_open_and_temperature_reports() {
    let text = gcode(40);
    let emu = EmuConfig {
        boot: Some(Duration::from_millis(300)),
        autoreport: Some(Duration::from_millis(5)),
        ..EmuConfig::default()
    };
    let cfg = Config {
        startup_wait: Duration::from_secs(2),
        ..Config::fast()
    };
    let (r, _) = run_exact(&text, cfg, emu);
    assert_eq!(r.timeouts, 0);
}

#[test]
fn stop_flag_finishes_cleanly() {
    let text = gcode(2000);
    let (printer, port) = Emulator::spawn(EmuConfig {
        exec_time: Duration::from_millis(1),
        ..EmuConfig::default()
    })
    .unwrap();
    let program = program_of(&text, StartAt::Beginning);
    let stop = stop_after(Duration::from_millis(300));
    let e = send(Config::fast(), port, program, stop, &mut Quiet).unwrap_err();
    let log = printer.finish();
    let SendError::Interrupted { file_line, n } = e else {
        panic!("{e}")
    };
    let prog = log.program();
    assert_eq!(
        prog.len() as u64,
        n,
        "everything acked was executed, nothing more"
    );
    assert!(n > 5 && n < 2000);
    // Resuming from that input line sends exactly the rest.
    let rest = program_of(&text, StartAt::Line(file_line));
    let (printer2, port2) = Emulator::spawn(EmuConfig::default()).unwrap();
    let r2 = send(Config::fast(), port2, rest, Default::default(), &mut Quiet).unwrap();
    let log2 = printer2.finish();
    let mut all: Vec<String> = prog.into_iter().map(|x| x.1).collect();
    all.extend(log2.program().into_iter().map(|x| x.1));
    assert_eq!(all, expected(&text));
    assert!(r2.lines > 0);
}

#[test]
fn meatpack_on_the_wire() {
    let text = gcode(300);
    let emu = EmuConfig {
        meatpack: true,
        faults: vec![Fault::Corrupt { n: 50, times: 1 }, Fault::DropOk { n: 70 }],
        ..EmuConfig::default()
    };
    let cfg = Config {
        meatpack: true,
        ..Config::fast()
    };
    let (r, log) = run_exact(&text, cfg, emu);
    assert!(r.meatpack && log.meatpack_on);
    // Packed G-code of these lines is ~60% of the plain bytes.
    assert!(r.wire_bytes * 10 < r.plain_bytes * 7, "{r:?}");
    assert_eq!(log.wire_bytes as u64, r.wire_bytes);
}

#[test]
fn meatpack_refused_sends_plain() {
    let text = gcode(40);
    let cfg = Config {
        meatpack: true,
        ..Config::fast()
    };
    let (r, log) = run(&text, cfg, EmuConfig::default());
    let r = r.unwrap();
    assert_exact(&text, &r, &log);
    assert!(!r.meatpack);
    // The firmware without MeatPack saw one garbage line (the request) and nothing else.
    let unnumbered: Vec<_> = log.executed.iter().filter(|e| e.n.is_none()).collect();
    assert_eq!(unnumbered.len(), 1, "{unnumbered:?}");
}

#[test]
fn pipelined_with_advanced_ok_respects_the_receive_buffer() {
    let text = gcode(400);
    let emu = EmuConfig {
        advanced_ok: true,
        exec_time: Duration::from_micros(300),
        bufsize: 8,
        ..EmuConfig::default()
    };
    let cfg = Config {
        pipeline: true,
        ..Config::fast()
    };
    let (r, log) = run_exact(&text, cfg, emu);
    assert!(r.advanced_ok);
    assert_eq!(log.rx_overflow, 0);
    assert!(log.rx_peak <= 127, "peak {}", log.rx_peak);
    // Several lines were in flight at once (the first, short ones: 5 of them
    // fit in 127 bytes), never more than the 8-line queue.
    assert!((3..=8).contains(&r.max_in_flight), "{r:?}");
}

#[test]
fn pipelined_with_faults() {
    let text = gcode(220);
    for (advanced_ok, ok_after_resend) in
        [(true, false), (false, false), (true, true), (false, true)]
    {
        let emu = EmuConfig {
            advanced_ok,
            ok_after_resend,
            exec_time: Duration::from_micros(200),
            faults: vec![
                Fault::Corrupt { n: 20, times: 1 },
                Fault::Corrupt { n: 21, times: 1 },
                Fault::Lose { n: 90, times: 1 },
                Fault::DropOk { n: 150 },
                Fault::Corrupt { n: 200, times: 3 },
            ],
            ..EmuConfig::default()
        };
        let cfg = Config {
            pipeline: true,
            ..Config::fast()
        };
        let (r, log) = run(&text, cfg, emu);
        let r = r.unwrap_or_else(|e| {
            panic!("advanced_ok={advanced_ok} ok_after_resend={ok_after_resend}: {e}")
        });
        assert_exact(&text, &r, &log);
        assert_eq!(log.rx_overflow, 0, "{r:?}");
        eprintln!("advanced_ok={advanced_ok} ok_after_resend={ok_after_resend}: {r:?}");
    }
}

#[test]
fn too_big_a_budget_overflows_the_emulated_buffer() {
    // The check above can fail: a host that ignores the 128-byte buffer
    // loses bytes in the emulator. (Recovery is not asserted: with bytes
    // lost mid-line, the 8-bit XOR checksum lets about one damaged line in
    // 256 through, which is why the budget matters.) Stopped after 1 s.
    let text = gcode(100);
    let emu = EmuConfig {
        exec_time: Duration::from_millis(2),
        ..EmuConfig::default()
    };
    let cfg = Config {
        pipeline: true,
        rx_budget: 4000,
        pipeline_lines: 64,
        drain_timeout: Duration::from_millis(200),
        ..Config::fast()
    };
    let (printer, port) = Emulator::spawn(emu).unwrap();
    let program = program_of(&text, StartAt::Beginning);
    let stop = stop_after(Duration::from_secs(1));
    let t = Instant::now();
    let _ = send(cfg, port, program, stop, &mut Quiet);
    assert!(t.elapsed() < Duration::from_secs(3));
    let log = printer.finish();
    assert!(log.rx_overflow > 0);
}

#[test]
fn paced_serial_line_pipelined_with_faults() {
    // 115200 baud on the emulated wire, 2 ms per command, a 4-line queue:
    // the pipeline must never overflow the 128-byte buffer.
    let text = gcode(150);
    for meatpack in [false, true] {
        let emu = EmuConfig {
            baud: Some(115_200),
            exec_time: Duration::from_millis(2),
            advanced_ok: true,
            meatpack,
            faults: vec![
                Fault::Corrupt { n: 30, times: 1 },
                Fault::Lose { n: 77, times: 1 },
            ],
            ..EmuConfig::default()
        };
        let cfg = Config {
            pipeline: true,
            meatpack,
            ..Config::fast()
        };
        let t = Instant::now();
        let (r, log) = run(&text, cfg, emu);
        let elapsed = t.elapsed();
        let r = r.unwrap();
        assert_exact(&text, &r, &log);
        assert_eq!(log.rx_overflow, 0);
        // No faster than the wire allows.
        let wire = Duration::from_secs_f64(r.wire_bytes as f64 * 10.0 / 115_200.0);
        assert!(elapsed >= wire, "{elapsed:?} < {wire:?}");
        assert_eq!(r.meatpack, meatpack);
    }
}

#[test]
fn garbled_resend_requests() {
    // "Resend: 42" arriving as "Resend: 4" (an older line: re-sent, then
    // rejected by number) or "Resend: " (ignored: the timeout recovers).
    let text = gcode(60);
    for ok_after_resend in [false, true] {
        let emu = EmuConfig {
            ok_after_resend,
            faults: vec![
                Fault::Corrupt { n: 42, times: 1 },
                Fault::GarbleResend { n: 42 },
                Fault::Corrupt { n: 7, times: 1 },
                Fault::GarbleResend { n: 7 },
            ],
            ..EmuConfig::default()
        };
        run_exact(&text, Config::fast(), emu);
    }
}

#[test]
fn meatpack_no_spaces_mode() {
    let text = gcode(200);
    let emu = EmuConfig {
        meatpack: true,
        faults: vec![Fault::Corrupt { n: 33, times: 1 }],
        ..EmuConfig::default()
    };
    let cfg = Config {
        meatpack: true,
        meatpack_no_spaces: true,
        ..Config::fast()
    };
    let (r, log) = run(&text, cfg, emu);
    let r = r.unwrap();
    assert!(r.meatpack);
    // Moves arrive without spaces, everything else as it was.
    let want: Vec<String> = expected(&text)
        .into_iter()
        .map(|l| {
            if l.starts_with("G1 ") {
                l.replace(' ', "")
            } else {
                l
            }
        })
        .collect();
    let got: Vec<String> = log.program().into_iter().map(|x| x.1).collect();
    assert_eq!(got, want);
    // plain_bytes counts the squeezed lines already.
    assert!(r.wire_bytes * 100 < r.plain_bytes * 70, "{r:?}");
}

/// `wait` while a line is lost on the way, every time it is sent: the
/// firmware says `wait` (idle, nothing received), the sender takes it as the
/// prompt to go on, and the next line brings `Resend:` for the lost one.
/// The resend count of that line survives the `wait`s, so the send stops
/// after `--max-resends` with the firmware's own error line, in bounded
/// time (before, each `wait` reset the count and the pair repeated forever).
#[test]
fn wait_with_a_line_lost_every_time_gives_up() {
    let text = gcode(20);
    let cfg = Config {
        timeout: Duration::from_secs(5),
        ..Config::fast()
    };
    let emu = EmuConfig {
        idle_wait: Some(Duration::from_millis(30)),
        faults: vec![Fault::Lose { n: 5, times: 1000 }],
        ..EmuConfig::default()
    };
    let t = Instant::now();
    let (r, log) = run(&text, cfg, emu);
    let e = r.unwrap_err();
    assert!(
        matches!(
            e,
            SendError::TooManyResends {
                n: 5,
                count: 11,
                ..
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("Error:Line Number is not Last Line Number+1, Last Line: 4"),
        "{msg}"
    );
    assert!(t.elapsed() < Duration::from_secs(8), "{:?}", t.elapsed());
    assert_eq!(log.program().len(), 4);
}

/// The same with the line lost a few times only: the send finishes with
/// exactly the program executed, after some `wait`s.
#[test]
fn wait_with_a_line_lost_a_few_times_finishes_exact() {
    let text = gcode(20);
    let cfg = Config {
        timeout: Duration::from_secs(5),
        ..Config::fast()
    };
    for ok_after_resend in [false, true] {
        let emu = EmuConfig {
            ok_after_resend,
            idle_wait: Some(Duration::from_millis(30)),
            faults: vec![
                Fault::Lose { n: 5, times: 3 },
                Fault::Corrupt { n: 9, times: 2 },
            ],
            ..EmuConfig::default()
        };
        let (r, _) = run_exact(&text, cfg.clone(), emu);
        assert!(r.waits >= 3, "{r:?}");
        assert!(r.resend_requests >= 5, "{r:?}");
    }
}

/// No confirmed line for `stall_timeout` (resends allowed without end)
/// ends the send, quoting what the printer said last.
#[test]
fn no_progress_ends_at_the_stall_timeout() {
    let text = gcode(20);
    let cfg = Config {
        timeout: Duration::from_secs(5),
        max_resends: 100_000,
        stall_timeout: Duration::from_millis(1500),
        ..Config::fast()
    };
    let emu = EmuConfig {
        idle_wait: Some(Duration::from_millis(30)),
        faults: vec![Fault::Lose {
            n: 5,
            times: 100_000,
        }],
        ..EmuConfig::default()
    };
    let t = Instant::now();
    let (r, log) = run(&text, cfg, emu);
    let e = r.unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SendError::Stalled { n: 5, .. }), "{msg}");
    assert!(msg.contains("--stall-timeout"), "{msg}");
    assert!(
        msg.contains("\"wait\"") || msg.contains("\"Resend: 5\""),
        "{msg}"
    );
    let took = t.elapsed();
    assert!(
        took >= Duration::from_millis(1500) && took < Duration::from_secs(6),
        "{took:?}"
    );
    assert_eq!(log.program().len(), 4);
}

/// Busy reports are progress for the stall clock: a command that takes
/// longer than the stall timeout while the firmware says `busy` is fine.
#[test]
fn busy_is_not_a_stall() {
    let text = gcode(10);
    let cfg = Config {
        stall_timeout: Duration::from_millis(400),
        ..Config::fast()
    };
    let emu = with_faults(vec![Fault::Busy {
        n: 4,
        count: 8,
        interval: Duration::from_millis(150),
    }]);
    run_exact(&text, cfg, emu);
}

/// A text whose frame as line `n` is exactly `len` bytes (line end included).
fn line_of_framed_len(n: u64, len: usize) -> String {
    for extra in 0..len {
        let t = format!("M117 {}", "a".repeat(extra));
        let f = gcz_send::frame(n, t.as_bytes());
        if f.len() == len {
            return t;
        }
        if f.len() > len {
            break;
        }
    }
    // The checksum's digits can skip a length: pad with a trailing digit.
    for extra in 0..len {
        let t = format!("M117 {}1", "a".repeat(extra));
        if gcz_send::frame(n, t.as_bytes()).len() == len {
            return t;
        }
    }
    panic!("no text frames to {len} bytes");
}

/// A line of 96 bytes as sent (Marlin's MAX_CMD_SIZE, the line end taking
/// the terminator's place) goes through; one of 97 is refused before it is
/// sent, with the input line and the limit named, and the emulated
/// firmware (which keeps 95 characters, as Marlin) never sees it.
#[test]
fn over_long_line_is_refused_before_it_is_sent() {
    let fits = line_of_framed_len(3, 96);
    let text = format!("G28\nM83\n{fits}   ; a comment does not count\nG1 X1\n");
    let (_, log) = run_exact(&text, Config::fast(), EmuConfig::default());
    assert!(log.errors.is_empty(), "{:?}", log.errors);
    assert_eq!(log.program()[2].1, fits);

    let long = line_of_framed_len(3, 97);
    let text = format!("G28\n; comment\nM83\n{long}\nG1 X1\n");
    let (r, log) = run(&text, Config::fast(), EmuConfig::default());
    let e = r.unwrap_err();
    assert!(
        matches!(
            e,
            SendError::LineTooLong {
                file_line: 4,
                n: 3,
                len: 97,
                limit: 96
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.starts_with("input line 4 is 97 bytes as sent") && msg.contains("--max-line-length 96"),
        "{msg}"
    );
    assert_eq!(
        log.program(),
        vec![(1, "G28".to_string()), (2, "M83".to_string())]
    );
    assert!(log.errors.is_empty(), "{:?}", log.errors);

    // The check before the print: the whole program, nothing sent.
    let e = gcz_send::check_lines(program_of(&text, StartAt::Beginning), &Config::default())
        .unwrap_err();
    assert!(
        matches!(
            e,
            SendError::LineTooLong {
                file_line: 4,
                n: 3,
                ..
            }
        ),
        "{e}"
    );
    // A higher limit lets it through; 0 means no limit.
    for max_line in [97, 0] {
        let cfg = Config {
            max_line,
            ..Config::default()
        };
        assert_eq!(
            gcz_send::check_lines(program_of(&text, StartAt::Beginning), &cfg).unwrap(),
            4
        );
    }
}

/// Lost oks (each recovered by an M105 probe after a timeout) and `wait`s
/// over a longer send do not look like a stall: the lines after them are
/// confirmed, and the stall clock starts again.
#[test]
fn lost_oks_and_waits_are_not_a_stall() {
    let text = gcode(300);
    let cfg = Config {
        timeout: Duration::from_millis(200),
        stall_timeout: Duration::from_millis(900),
        ..Config::fast()
    };
    let emu = EmuConfig {
        idle_wait: Some(Duration::from_millis(150)),
        exec_time: Duration::from_millis(1),
        faults: [20, 60, 120, 200, 280]
            .iter()
            .map(|&n| Fault::DropOk { n })
            .chain([Fault::Lose { n: 90, times: 2 }])
            .collect(),
        ..EmuConfig::default()
    };
    let t = Instant::now();
    let (r, _) = run_exact(&text, cfg, emu);
    assert!(r.timeouts + r.waits >= 5, "{r:?}");
    // Longer than the stall timeout in all, but never that long without a
    // confirmed line.
    assert!(
        t.elapsed() > Duration::from_millis(900),
        "{:?}",
        t.elapsed()
    );
}
