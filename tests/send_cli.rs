//! `gcz send` end to end: the binary against the emulated Marlin on a pty.

use gcz_send::clean_line;
use gcz_send::emulator::{EmuConfig, Emulator, Fault};
use std::process::Command;
use std::time::{Duration, Instant};

fn program(n: usize) -> String {
    let mut s = String::from("; made by a test\nG28\nM83\n");
    for i in 0..n {
        if i % 20 == 0 {
            s.push_str(&format!(
                ";LAYER:{}\nG1 Z{:.1}\n",
                i / 20,
                0.2 * (i / 20 + 1) as f64
            ));
        }
        s.push_str(&format!(
            "G1 X{} Y{} E0.05 ; extrude\n",
            i % 100,
            (i * 3) % 100
        ));
    }
    s.push_str("M84\n");
    s
}

fn cleaned(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|l| clean_line(l.as_bytes()))
        .map(|v| String::from_utf8(v).unwrap())
        .collect()
}

fn gcz(args: &[&str], emu: &Emulator) -> std::process::Output {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_gcz"))
        .arg("send")
        .args(args)
        .args([
            "--port",
            emu.port_name(),
            "--timeout",
            "0.3",
            "--startup-wait",
            "0.5",
        ])
        .output()
        .unwrap();
    assert!(t.elapsed() < Duration::from_secs(20));
    out
}

#[test]
fn sends_a_file_with_faults() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("part.gcode");
    let text = program(80);
    std::fs::write(&path, &text).unwrap();
    let (emu, _keep_open) = Emulator::spawn(EmuConfig {
        faults: vec![Fault::Corrupt { n: 9, times: 2 }, Fault::DropOk { n: 30 }],
        ..EmuConfig::default()
    })
    .unwrap();
    let out = gcz(&[path.to_str().unwrap()], &emu);
    let log = emu.finish();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut got: Vec<String> = log.program().into_iter().map(|x| x.1).collect();
    let want = cleaned(&text);
    if got.len() == want.len() + 1 {
        assert_eq!(got.pop().as_deref(), Some("M105"));
    }
    assert_eq!(got, want);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{} lines", want.len())), "{err}");
}

#[test]
fn from_line_and_from_layer() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("part.gcode");
    let text = program(60);
    std::fs::write(&path, &text).unwrap();
    let all: Vec<&str> = text.lines().collect();

    let (emu, _k) = Emulator::spawn(EmuConfig::default()).unwrap();
    let out = gcz(&[path.to_str().unwrap(), "--from-line", "10"], &emu);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: Vec<String> = emu.finish().program().into_iter().map(|x| x.1).collect();
    assert_eq!(got, cleaned(&all[10..].join("\n")));

    let (emu, _k) = Emulator::spawn(EmuConfig::default()).unwrap();
    // ";LAYER:0" (Cura numbers from 0) is the first layer change: layer 1
    // (FORMAT.md section 6), so ";LAYER:2" starts layer 3.
    let out = gcz(&[path.to_str().unwrap(), "--from-layer", "3"], &emu);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: Vec<String> = emu.finish().program().into_iter().map(|x| x.1).collect();
    let start = all.iter().position(|l| *l == ";LAYER:2").unwrap();
    assert_eq!(got, cleaned(&all[start..].join("\n")));
    assert_eq!(got[0], "G1 Z0.6");
}

#[test]
fn halt_is_one_sentence_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("part.gcode");
    std::fs::write(&path, program(30)).unwrap();
    let (emu, _k) = Emulator::spawn(EmuConfig {
        faults: vec![Fault::Halt {
            n: 12,
            message: "Printer halted. kill() called!".into(),
        }],
        ..EmuConfig::default()
    })
    .unwrap();
    let out = gcz(&[path.to_str().unwrap(), "--quiet"], &emu);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("N12") && err.contains("kill() called"),
        "{err}"
    );
    // N12 is input line 14 (a comment line and a ;LAYER comment before it are not sent).
    assert!(err.contains("input line 14"), "{err}");
}

#[test]
fn missing_port_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("part.gcode");
    std::fs::write(&path, program(5)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_gcz"))
        .args(["send", path.to_str().unwrap(), "--port", "/nonexistent/tty"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("cannot open serial port /nonexistent/tty")
    );
}

#[test]
fn sends_a_gcz_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("part.gcz");
    let text = program(50);
    let packed = gcz_codec::encode(text.as_bytes(), &gcz_codec::EncodeOptions::default()).unwrap();
    std::fs::write(&path, packed).unwrap();
    let (emu, _k) = Emulator::spawn(EmuConfig::default()).unwrap();
    let out = gcz(&[path.to_str().unwrap()], &emu);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: Vec<String> = emu.finish().program().into_iter().map(|x| x.1).collect();
    assert_eq!(got, cleaned(&text));
}

#[test]
fn ctrl_c_stops_cleanly_and_tells_where_to_resume() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("part.gcode");
    let text = program(3000);
    std::fs::write(&path, &text).unwrap();
    let (emu, _k) = Emulator::spawn(EmuConfig {
        exec_time: Duration::from_millis(1),
        ..EmuConfig::default()
    })
    .unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_gcz"))
        .args(["send", path.to_str().unwrap(), "--port", emu.port_name()])
        .args(["--timeout", "0.3", "--startup-wait", "0.5"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1200));
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = child.wait_with_output().unwrap();
    let log = emu.finish();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    let from = err
        .split("resume with --from-line ")
        .nth(1)
        .and_then(|r| r.trim().parse::<usize>().ok())
        .unwrap_or_else(|| panic!("no resume hint in {err}"));
    // Everything up to that input line was executed, nothing after it.
    let lines: Vec<&str> = text.lines().collect();
    let got: Vec<String> = log.program().into_iter().map(|x| x.1).collect();
    assert_eq!(got, cleaned(&lines[..from].join("\n")));
    assert!(got.len() > 10 && from < lines.len(), "{err}");
}

#[test]
fn unreadable_input_is_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-file.gcode");
    let out = Command::new(env!("CARGO_BIN_EXE_gcz"))
        .args([
            "send",
            missing.to_str().unwrap(),
            "--port",
            "/nonexistent/tty",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("cannot open") && err.contains("no-such-file.gcode"),
        "{err}"
    );
    // A directory is no better.
    let out = Command::new(env!("CARGO_BIN_EXE_gcz"))
        .args([
            "send",
            dir.path().to_str().unwrap(),
            "--port",
            "/nonexistent/tty",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn over_long_line_is_refused_before_the_port_is_opened() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("part.gcode");
    // Line 4: an M117 message of 100 characters (a comment after it does
    // not count; the message does).
    let msg = "x".repeat(100);
    std::fs::write(
        &path,
        format!("G28\n; start\nM83\nM117 {msg} ; status\nG1 X1\n"),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_gcz"))
        .args(["send", path.to_str().unwrap(), "--port", "/nonexistent/tty"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    let len = gcz_send::frame(3, format!("M117 {msg}").as_bytes()).len();
    assert!(
        err.contains(&format!("input line 4 is {len} bytes as sent"))
            && err.contains("--max-line-length 96"),
        "{err}"
    );
    // With the limit raised past what the (emulated) Marlin keeps, the line
    // goes out, is cut, fails its checksum every time, and the error quotes
    // the firmware's own error line.
    let (emu, _k) = Emulator::spawn(EmuConfig::default()).unwrap();
    let out = gcz(
        &[path.to_str().unwrap(), "--max-line-length", "0", "--quiet"],
        &emu,
    );
    let log = emu.finish();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("input line 4 (N3) 11 times in a row")
            // The cut line lost its "*checksum" (Marlin keeps 95 characters).
            && err.contains("\"Error:No Checksum with line number, Last Line: 2\""),
        "{err}"
    );
    assert_eq!(log.program().len(), 2);
}

#[test]
fn gcz_input_gets_progress_lines_off_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("part.gcz");
    let text = program(300);
    let total = text.lines().count();
    let packed = gcz_codec::encode(text.as_bytes(), &gcz_codec::EncodeOptions::default()).unwrap();
    std::fs::write(&path, packed).unwrap();
    let (emu, _k) = Emulator::spawn(EmuConfig {
        exec_time: Duration::from_millis(4),
        ..EmuConfig::default()
    })
    .unwrap();
    // stderr is a pipe here: progress comes as lines, every 0.3 s.
    let out = gcz(&[path.to_str().unwrap(), "--progress-every", "0.3"], &emu);
    emu.finish();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let progress: Vec<&str> = err.lines().filter(|l| l.contains("% line ")).collect();
    assert!(progress.len() >= 2, "{err}");
    for l in &progress {
        // "gcz send: 42% line 130/338, layer 5, elapsed 0:00:01, ETA 0:00:01"
        assert!(l.starts_with("gcz send: "), "{l}");
        assert!(l.contains(&format!("/{total}, layer ")), "{l}");
        assert!(l.contains(", elapsed 0:00:") && l.contains(", ETA "), "{l}");
    }
    // Lines and percent only grow.
    let pos: Vec<u64> = progress
        .iter()
        .map(|l| {
            l.split(" line ")
                .nth(1)
                .and_then(|r| r.split('/').next())
                .unwrap()
                .parse()
                .unwrap()
        })
        .collect();
    assert!(pos.windows(2).all(|w| w[0] <= w[1]), "{pos:?}");
}
