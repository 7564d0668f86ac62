//! Lossless properties on real files (testdata/ and, when present,
//! ../shared/corpus) and on hand-made hard inputs.

use gcz_gcode::{
    lines, tokenize_into, Ending, HeightTracker, LineReader, MachineState, Number, Parser, Token,
    TokenKind,
};
use std::path::{Path, PathBuf};

/// Check every property on one buffer; returns the number of lines.
fn check(name: &str, data: &[u8]) -> usize {
    let mut out = Vec::with_capacity(data.len());
    let mut p = Parser::new();
    let mut st = MachineState::new();
    // the same state, fed token by token without a token list
    let mut st_stream = MachineState::new();
    let mut streamed: Vec<Token> = Vec::new();
    let mut lt = HeightTracker::new();
    let mut n = 0;
    let mut reader = LineReader::new(std::io::BufReader::with_capacity(4096, data));
    let mut rbuf = Vec::new();
    let mut numtext = Vec::new();
    for l in lines(data) {
        n += 1;
        assert_eq!(
            &data[l.offset..l.offset + l.text.len()],
            l.text,
            "{name}: offset of line {n}"
        );
        // streaming reader agrees with the zero-copy splitter
        let e = reader
            .next_line(&mut rbuf)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            (rbuf.as_slice(), e),
            (l.text, Some(l.ending)),
            "{name}: LineReader at line {n}"
        );
        let toks = p.parse(l.text);
        let mut pos = 0;
        for t in toks {
            assert_eq!(t.start, pos, "{name}: line {n} token gap");
            pos = t.end;
            out.extend_from_slice(t.bytes(l.text));
            if let (TokenKind::Word | TokenKind::LineNumber | TokenKind::Checksum, Some(num)) =
                (t.kind, t.number)
            {
                numtext.clear();
                num.write(&mut numtext);
                assert_eq!(
                    &t.bytes(l.text)[1..],
                    numtext.as_slice(),
                    "{name}: line {n} number text"
                );
            }
        }
        assert_eq!(pos as usize, l.text.len(), "{name}: line {n} not covered");
        out.extend_from_slice(l.ending.as_bytes());
        streamed.clear();
        tokenize_into(l.text, &mut streamed);
        assert_eq!(streamed.as_slice(), toks, "{name}: line {n} tokenize_into");
        let mut apply = st_stream.line();
        tokenize_into(l.text, &mut apply);
        let m_stream = apply.finish();
        let m = st.apply(l.text, toks);
        assert_eq!(m_stream, m, "{name}: line {n} MachineState::line");
        assert_eq!(
            st_stream, st,
            "{name}: line {n} state after MachineState::line"
        );
        if let Some(m) = m {
            lt.feed(&m);
        }
    }
    assert_eq!(
        reader.next_line(&mut rbuf).unwrap(),
        None,
        "{name}: LineReader has extra lines"
    );
    assert!(
        out == data,
        "{name}: tokens + endings do not reproduce the input"
    );
    n
}

fn files_under(dir: &Path, max_size: u64, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        let Ok(md) = e.metadata() else { continue };
        if md.is_dir() {
            if p.file_name().is_some_and(|f| f != "stl") {
                files_under(&p, max_size, out);
            }
        } else if md.len() < max_size {
            out.push(p);
        }
    }
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn testdata_files_are_lossless() {
    let mut files = Vec::new();
    files_under(&workspace().join("testdata"), u64::MAX, &mut files);
    if files.is_empty() {
        eprintln!("no testdata/ files yet; skipping");
    }
    for f in files {
        let data = std::fs::read(&f).unwrap();
        check(&f.display().to_string(), &data);
    }
}

#[test]
fn corpus_files_are_lossless() {
    let Some(corpus) = gcz_testkit::corpus("corpus_files_are_lossless") else {
        return;
    };
    let mut files = Vec::new();
    files_under(&corpus, 4 << 20, &mut files);
    let mut total = 0;
    for f in &files {
        let data = std::fs::read(f).unwrap();
        total += check(&f.display().to_string(), &data);
    }
    eprintln!("checked {} corpus files, {total} lines", files.len());
}

#[test]
fn hard_inputs() {
    assert_eq!(check("empty", b""), 0);
    assert_eq!(check("newline", b"\n"), 1);
    check("crlf", b"G1 X1\r\nG1 X2\r\n");
    check("mixed", b"G1 X1\r\nG1 X2\n\r\r\nM2");
    check("no final newline", b"G1 X1\nG1 X2");
    check("tabs and trailing spaces", b"G1\tX1  \t\n\t; c \t\n   \n");
    check(
        "non-utf8",
        b"M117 \xff\xfe\xc3(\x80\n;\xe9t\xe9\nG1 X\xff1\n",
    );
    check("nul", b"G1\0X1\n\0\0\0\n;\0\n");
    check("lone cr", b"G1 X1\rG1 X2\r");
    let mut big = b"; ".to_vec();
    big.extend(std::iter::repeat_n(b'A', 1 << 20));
    big.extend_from_slice(b"\nG1 X");
    big.extend(std::iter::repeat_n(b'9', 1 << 20));
    big.extend_from_slice(b"\r\nG1 ");
    for i in 0..100_000 {
        big.extend_from_slice(format!("X{i}").as_bytes());
    }
    assert_eq!(check("1 MB lines", &big), 3);
}

#[test]
fn one_mb_line_tokens() {
    let mut line = b"G1 X".to_vec();
    line.extend(std::iter::repeat_n(b'1', 1 << 20));
    let mut p = Parser::new();
    let t = p.parse(&line);
    assert_eq!(t.len(), 3);
    assert_eq!(t[2].kind, TokenKind::Other); // too many digits to keep exactly
}

#[test]
fn line_reader_bounds_memory() {
    // a 1 MiB line with a 64 KiB limit fails naming line 2, without reading it all into memory
    let mut data = b"G1 X1\n".to_vec();
    data.extend(std::iter::repeat_n(b'x', 1 << 20));
    let mut r = LineReader::with_max_line(std::io::BufReader::new(data.as_slice()), 64 << 10);
    let mut buf = Vec::new();
    assert_eq!(r.next_line(&mut buf).unwrap(), Some(Ending::Lf));
    let err = r.next_line(&mut buf).unwrap_err();
    // the text never exceeds the limit (+1 for a possible \r), so the vector stays below twice it
    assert!(
        buf.len() <= (64 << 10) + 1 && buf.capacity() <= 2 * ((64 << 10) + 8192),
        "buffer grew to {}",
        buf.capacity()
    );
    let msg = err.to_string();
    assert!(msg.contains("line 2") && msg.contains("65536"), "{msg}");
}

#[test]
fn numbers_in_real_lines() {
    let mut p = Parser::new();
    let t = p.parse(b"G1 X+010.500 Y-.0 Z5. E-0");
    let texts: Vec<Vec<u8>> = t
        .iter()
        .filter_map(|t| t.number)
        .map(|n| n.to_vec())
        .collect();
    assert_eq!(texts, [&b"1"[..], b"+010.500", b"-.0", b"5.", b"-0"]);
    assert_eq!(
        Number::parse(b"+010.500").map(|(n, _)| n.value()),
        Some(10.5)
    );
}
