//! Fuzz target for the G-code front end: any bytes must split into lines and
//! tokens that reproduce the input exactly, numbers must write back their own
//! text, and machine-state tracking must not panic.
//!
//! Run: `cargo +nightly fuzz run gcode_parse` (from the workspace root).
#![no_main]

use gcz_gcode::{
    lines, thumbnail_marker, HeightTracker, LineReader, MachineState, Number, Parser, TokenKind,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut out = Vec::with_capacity(data.len());
    let mut p = Parser::new();
    let mut st = MachineState::new();
    let mut lt = HeightTracker::new();
    let mut reader = LineReader::with_max_line(std::io::BufReader::with_capacity(7, data), 1 << 16);
    let mut rbuf = Vec::new();
    let mut num = Vec::new();
    for l in lines(data) {
        match reader.next_line(&mut rbuf) {
            Ok(e) => assert_eq!((rbuf.as_slice(), e), (l.text, Some(l.ending))),
            Err(_) => assert!(l.text.len() > 1 << 16),
        }
        let toks = p.parse(l.text);
        let mut pos = 0;
        for t in toks {
            assert_eq!(t.start, pos);
            assert!(t.end > t.start);
            pos = t.end;
            out.extend_from_slice(t.bytes(l.text));
            if let (TokenKind::Word | TokenKind::LineNumber | TokenKind::Checksum, Some(n)) =
                (t.kind, t.number)
            {
                num.clear();
                n.write(&mut num);
                assert_eq!(&t.bytes(l.text)[1..], num.as_slice());
            }
        }
        assert_eq!(pos as usize, l.text.len());
        out.extend_from_slice(l.ending.as_bytes());
        if let Some(m) = st.apply(l.text, toks) {
            lt.feed(&m);
        }
        let _ = thumbnail_marker(l.text);
    }
    assert_eq!(out, data);
    if let Some((n, used)) = Number::parse(data) {
        num.clear();
        n.write(&mut num);
        assert_eq!(num.as_slice(), &data[..used]);
        let _ = (n.value(), n.scaled(3));
    }
});
