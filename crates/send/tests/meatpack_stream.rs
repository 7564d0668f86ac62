//! Every byte the sender writes with `--meatpack`, decoded by a MeatPack
//! decoder written here from the protocol description (Scott Mudge's
//! MeatPack, as decoded by MarlinFirmware/Marlin
//! `Marlin/src/feature/meatpack.cpp` and packed by
//! scottmudge/OctoPrint-MeatPack `OctoPrint_MeatPack/meatpack.py`), not
//! with the crate's own [`gcz_send::meatpack::Unpacker`]:
//!
//! * `0xFF 0xFF` then a byte: a command (`0xFB` packing on, `0xFA` off,
//!   `0xF7` no-spaces on, `0xF6` off, `0xF9` reset, `0xF8` query).
//! * packing off: bytes are text.
//! * packing on: a byte holds two 4-bit codes, the first character in the
//!   low nibble; codes 0-14 stand for `0123456789. \nGX` (the space's
//!   code 11 is `E` in no-spaces mode); code 15 means that character
//!   follows as a whole byte (both 15: two whole bytes follow, first
//!   character first). After a newline in the low nibble the high nibble
//!   is padding.
//!
//! The decoded text must be exactly the hello and the framed program
//! lines, in order, nothing before, between or after them.

use gcz_send::emulator::{EmuConfig, Emulator};
use gcz_send::{checksum, clean_line, lines_from_reader, send, Config, Program, Quiet, StartAt};
use std::io::{self, Cursor, Read, Write};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A port that keeps a copy of every byte written to it.
struct Tap<P> {
    port: P,
    written: Arc<Mutex<Vec<u8>>>,
}

impl<P: Read> Read for Tap<P> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.port.read(buf)
    }
}

impl<P: Write> Write for Tap<P> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.port.write(buf)?;
        self.written
            .lock()
            .map_err(|_| io::Error::other("poisoned"))?
            .extend_from_slice(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.port.flush()
    }
}

/// Decodes a whole MeatPack byte stream: the text, and the commands seen.
fn decode(stream: &[u8]) -> (Vec<u8>, Vec<u8>) {
    const CODES: &[u8; 15] = b"0123456789. \nGX";
    let mut text = Vec::new();
    let mut commands = Vec::new();
    let (mut on, mut no_spaces) = (false, false);
    let char_of = |code: u8, no_spaces: bool| -> u8 {
        if code == 11 && no_spaces {
            b'E'
        } else {
            CODES[usize::from(code)]
        }
    };
    let mut i = 0;
    while i < stream.len() {
        if stream[i] == 0xFF && stream.get(i + 1) == Some(&0xFF) {
            let c = *stream.get(i + 2).expect("a command byte after the signal");
            commands.push(c);
            match c {
                0xFB => on = true,
                0xFA => on = false,
                0xF7 => no_spaces = true,
                0xF6 => no_spaces = false,
                0xF9 => (on, no_spaces) = (false, false),
                0xF8 => {}
                other => panic!("unknown MeatPack command {other:#x}"),
            }
            i += 3;
            continue;
        }
        let b = stream[i];
        i += 1;
        if !on {
            text.push(b);
            continue;
        }
        let (lo, hi) = (b & 0x0F, b >> 4);
        let mut whole = || {
            let c = *stream.get(i).expect("a whole byte after code 15");
            i += 1;
            c
        };
        let first = if lo == 15 {
            whole()
        } else {
            char_of(lo, no_spaces)
        };
        text.push(first);
        if first == b'\n' && lo != 15 {
            continue; // the high nibble is padding
        }
        let second = if hi == 15 {
            whole()
        } else {
            char_of(hi, no_spaces)
        };
        text.push(second);
    }
    (text, commands)
}

fn program_text() -> String {
    let mut s = String::from("; MeatPack test\nG28 ; home\nM104 S200\nM83\n");
    for i in 0..60 {
        s.push_str(&format!(
            "G1 X{}.{} Y{} E0.{:02} F{}\n",
            10 + i % 90,
            i % 10,
            20 + (i * 7) % 80,
            i % 100,
            1200 + i
        ));
        if i % 20 == 0 {
            s.push_str(&format!(
                ";LAYER:{}\nG0 Z{}.2\nM117 Layer {}\n",
                i / 20,
                i / 20,
                i
            ));
        }
    }
    s.push_str("M84\n");
    s
}

/// `N<n> <line>*<cs>`, or `N<n><line without spaces>*<cs>` for a G0-G3
/// move in no-spaces mode (what MeatPack's no-spaces hosts send).
fn framed(n: u64, line: &str, no_spaces: bool) -> String {
    let motion = line.len() > 1
        && line.starts_with('G')
        && (b'0'..=b'3').contains(&line.as_bytes()[1])
        && !line.as_bytes().get(2).is_some_and(u8::is_ascii_digit);
    let body = if no_spaces && motion {
        format!("N{n}{}", line.replace(' ', ""))
    } else {
        format!("N{n} {line}")
    };
    format!("{body}*{}", checksum(body.as_bytes()))
}

fn run(no_spaces: bool) {
    let text = program_text();
    let (printer, port) = Emulator::spawn(EmuConfig {
        meatpack: true,
        ..EmuConfig::default()
    })
    .unwrap();
    let written = Arc::new(Mutex::new(Vec::new()));
    let tap = Tap {
        port,
        written: written.clone(),
    };
    let cfg = Config {
        meatpack: true,
        meatpack_no_spaces: no_spaces,
        ..Config::fast()
    };
    let program = Program::new(
        lines_from_reader(Cursor::new(text.clone().into_bytes())),
        StartAt::Beginning,
    );
    let report = send(cfg, tap, program, Default::default(), &mut Quiet).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    let log = printer.finish();
    assert!(report.meatpack);
    assert_eq!(report.resend_requests, 0, "{report:?}");
    // Marlin's decoder (the emulator's port of meatpack.cpp) read a clean
    // first line: no error, no resend.
    assert!(log.errors.is_empty(), "{:?}", log.errors);

    let stream = written.lock().unwrap().clone();
    // The stream opens with exactly the enable request: packing on, then
    // the space mode, and nothing else (no newline).
    let mode = if no_spaces { 0xF7 } else { 0xF6 };
    assert_eq!(stream[..6], [0xFF, 0xFF, 0xFB, 0xFF, 0xFF, mode]);
    let (decoded, commands) = decode(&stream);
    assert_eq!(commands, vec![0xFB, mode]);

    let cleaned: Vec<String> = text
        .lines()
        .filter_map(|l| clean_line(l.as_bytes()))
        .map(|v| String::from_utf8(v).unwrap())
        .collect();
    let mut want = String::from("N0 M110 N0*125\n");
    for (i, line) in cleaned.iter().enumerate() {
        want.push_str(&framed(i as u64 + 1, line, no_spaces));
        want.push('\n');
    }
    if report.confirmed {
        want.push_str(&framed(cleaned.len() as u64 + 1, "M105", no_spaces));
        want.push('\n');
    }
    // The packer pads a line of odd length with a second newline in the
    // high nibble after the first, which the decoder drops: the text is
    // exactly the lines, byte for byte.
    let decoded = String::from_utf8(decoded).unwrap();
    assert_eq!(decoded, want);
    // And the emulated firmware executed the same program.
    let got: Vec<String> = log.program().into_iter().map(|x| x.1).collect();
    let mut expect: Vec<String> = cleaned
        .iter()
        .map(|l| {
            if no_spaces && framed(1, l, true) != framed(1, l, false) {
                l.replace(' ', "")
            } else {
                l.clone()
            }
        })
        .collect();
    if report.confirmed {
        expect.push("M105".into());
    }
    assert_eq!(got, expect);
}

#[test]
fn meatpack_stream_decodes_to_exactly_the_framed_lines() {
    run(false);
}

#[test]
fn meatpack_no_spaces_stream_decodes_to_exactly_the_framed_lines() {
    run(true);
}
