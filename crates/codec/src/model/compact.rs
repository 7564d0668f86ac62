//! Model 3, "compact" (FORMAT.md 7.3), encoder side: the tokenizer that
//! turns a block's lines into the symbols, numbers and strings of
//! `gcz_core::compact::Model`, which codes them (the decoder is that same
//! model in `gcz-core`, `no_std`). One stream, id 0, stored (coding 0).

use gcz_core::compact::{
    write_number, Format, Model, MAX_DECIMALS, MAX_FIELD_LEN, SYM_COMMENT, SYM_CRLF, SYM_END,
    SYM_FIELD, SYM_FIELD_SP, SYM_LF, SYM_SP_COMMENT, SYM_TEXT,
};
use gcz_entropy::RangeEncoder;

use crate::{Limits, Place, Result};

/// Stream id of the one model-3 stream.
pub const STREAM: u8 = 0;

/// Encodes a block with model 3: its one stream (the tests' entry; the
/// encoder keeps one [`Model`] per thread and calls [`encode_with`]).
#[cfg(all(test, feature = "encode"))]
pub fn encode(data: &[u8]) -> Vec<super::RawStream> {
    let mut m = Model::new();
    vec![super::RawStream {
        id: STREAM,
        kind: super::Kind::Coded,
        data: encode_with(&mut m, data),
    }]
}

/// Encodes a block with model 3 through `m` (reset first).
#[cfg(feature = "encode")]
pub fn encode_with(m: &mut Model, data: &[u8]) -> Vec<u8> {
    m.reset();
    let mut enc = RangeEncoder::with_capacity(data.len() / 6 + 16);
    let mut pos = 0;
    while pos < data.len() {
        let (next, content_end, ending) = match memchr::memchr(b'\n', &data[pos..]) {
            Some(i) => {
                let e = pos + i;
                if e > pos && data[e - 1] == b'\r' {
                    (e + 1, e - 1, SYM_CRLF)
                } else {
                    (e + 1, e, SYM_LF)
                }
            }
            None => (data.len(), data.len(), SYM_END),
        };
        line(m, &mut enc, &data[pos..content_end]);
        m.symbol(&mut enc, ending);
        pos = next;
    }
    enc.finish()
}

fn string(m: &mut Model, enc: &mut RangeEncoder, s: &[u8]) {
    for &b in s {
        m.text_byte(enc, b);
    }
    m.text_byte(enc, b'\n');
}

/// Codes one line's items (not its ending).
fn line(m: &mut Model, enc: &mut RangeEncoder, l: &[u8]) {
    let mut i = 0;
    while i < l.len() {
        let c = l[i];
        if c == b';' {
            m.symbol(enc, SYM_COMMENT);
            string(m, enc, &l[i + 1..]);
            return;
        }
        if c == b' ' && l.get(i + 1) == Some(&b';') {
            m.symbol(enc, SYM_SP_COMMENT);
            string(m, enc, &l[i + 2..]);
            return;
        }
        if c == b' ' {
            if let Some(&u @ b'A'..=b'Z') = l.get(i + 1) {
                let li = (u - b'A') as usize;
                if let Some((v, f, n)) = number(m.format(li), &l[i + 2..]) {
                    m.symbol(enc, SYM_FIELD_SP + li as u8);
                    m.number(enc, li, v, f);
                    i += 2 + n;
                    continue;
                }
            }
        }
        if c.is_ascii_uppercase() {
            let li = (c - b'A') as usize;
            if let Some((v, f, n)) = number(m.format(li), &l[i + 1..]) {
                m.symbol(enc, SYM_FIELD + li as u8);
                m.number(enc, li, v, f);
                i += 1 + n;
                continue;
            }
        }
        let mut j = i + 1;
        while j < l.len() && l[j] != b' ' && l[j] != b';' {
            j += 1;
        }
        m.symbol(enc, SYM_TEXT);
        string(m, enc, &l[i..j]);
        i = j;
    }
}

/// The number at the start of `s` (the longest `-?[0-9]*(\.[0-9]*)?`), if
/// some format writes it back exactly: its value, format (the letter's
/// current one `cur` if it fits) and length.
pub fn number(cur: Format, s: &[u8]) -> Option<(i64, Format, usize)> {
    let mut k = 0;
    if s.first() == Some(&b'-') {
        k = 1;
    }
    let ip0 = k;
    while k < s.len() && s[k].is_ascii_digit() {
        k += 1;
    }
    let ip = &s[ip0..k];
    let mut fr: &[u8] = &[];
    if k < s.len() && s[k] == b'.' {
        k += 1;
        let f0 = k;
        while k < s.len() && s[k].is_ascii_digit() {
            k += 1;
        }
        fr = &s[f0..k];
    }
    let text = &s[..k];
    if fr.is_empty() && ip.is_empty() || fr.len() > MAX_DECIMALS as usize {
        return None;
    }
    let value = |f: Format| -> Option<i64> {
        let d = f.decimals as usize;
        if fr.len() > d || ip.len() + d > 18 {
            return None;
        }
        let mut a: i64 = 0;
        for &b in ip {
            a = a * 10 + i64::from(b - b'0');
        }
        for i in 0..d {
            a = a * 10 + fr.get(i).map_or(0, |&b| i64::from(b - b'0'));
        }
        let v = if ip0 == 1 { -a } else { a };
        let mut buf = [0u8; MAX_FIELD_LEN];
        let n = write_number(v, f, &mut buf);
        (&buf[..n] == text).then_some(v)
    };
    if let Some(v) = value(cur) {
        return Some((v, cur, k));
    }
    let nd = fr.len() as u8;
    let omit_zero = if ip.is_empty() {
        true
    } else if ip == b"0" && nd > 0 {
        false
    } else {
        cur.omit_zero
    };
    let fixed = fr.last() == Some(&b'0');
    let tries = [
        Format {
            decimals: if fixed { nd } else { nd.max(cur.decimals) },
            fixed,
            omit_zero,
        },
        Format {
            decimals: nd,
            fixed,
            omit_zero,
        },
    ];
    tries.into_iter().find_map(|f| value(f).map(|v| (v, f, k)))
}

/// Rebuilds a model-3 block from its one stream (decoding through
/// `gcz-core`, the same code a board runs).
pub fn decode(
    streams: &[(u8, Vec<u8>)],
    decoded_size: usize,
    place: Place,
    _limits: &Limits,
    out: &mut Vec<u8>,
) -> Result<()> {
    let [(STREAM, s)] = streams else {
        return Err(crate::Error::corrupt(
            place,
            "model 3 block must have exactly one stream, id 0",
        ));
    };
    let mut m = Model::new();
    gcz_core::compact::decode_block(&mut m, s, decoded_size as u64, None, place, out)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn rt(data: &[u8]) {
        let s = encode(data);
        let mut out = Vec::new();
        decode(
            &[(STREAM, s[0].data.clone())],
            data.len(),
            Place::Block { n: 0, offset: 0 },
            &Limits::DEFAULT,
            &mut out,
        )
        .unwrap();
        assert_eq!(out, data);
    }

    #[test]
    fn numbers_written_back_exactly() {
        let f0 = Format::default();
        assert_eq!(
            number(f0, b"10.5 "),
            Some((
                105,
                Format {
                    decimals: 1,
                    fixed: false,
                    omit_zero: false
                },
                4
            ))
        );
        let (v, f, n) = number(f0, b"-.03124").unwrap();
        assert_eq!((v, f.decimals, f.omit_zero, n), (-3124, 5, true, 7));
        let (v, f, _) = number(f0, b"10.500").unwrap();
        assert_eq!((v, f.decimals, f.fixed), (10500, 3, true));
        // Not reproducible: a trailing dot, a leading zero, minus zero.
        assert_eq!(number(f0, b"10."), None);
        assert_eq!(number(f0, b"01"), None);
        assert_eq!(number(f0, b"-0"), None);
        assert_eq!(number(f0, b"-"), None);
        // The current format is kept when it fits (trimmed, 3 decimals).
        let f3 = Format {
            decimals: 3,
            fixed: false,
            omit_zero: false,
        };
        assert_eq!(number(f3, b"7"), Some((7000, f3, 1)));
    }

    #[test]
    fn roundtrips() {
        rt(b"");
        rt(b"G1 X10.5 Y20 E0.0312\nG1 X12 Y20 E0.0624\n");
        rt(b";LAYER_CHANGE\r\n;Z:0.2\r\nG1 Z.2 F7800 ; lift\r\nM117 Hello  world;x\n");
        rt(b"no newline at the end G1X1Y2");
        rt(b"G91\nG1 X1 Y1 E1\nG90\nM83\nG1 X-0 Y+1 E01 X1.\n\n\n;\n ;\n");
        rt(b"T0\nN123 G1 X1*45\nG4 P100000000000000000000000\nX-9223372036854775808\n");
        rt(&[0u8, 10, 13, 255, 10, 59, 32, 59]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        #[test]
        fn roundtrip_bytes(data in proptest::collection::vec(any::<u8>(), 0..3000)) {
            rt(&data);
        }

        #[test]
        fn roundtrip_gcode_like(lines in proptest::collection::vec(
            proptest::string::string_regex(
                "(G[0-3]|M(8[23]|104|117)|G9[01]|T[0-9]|;[A-Z_:. 0-9]{0,20}|[ XYZEFSabc*.;:+-]{0,6}[0-9]{0,7}(\\.[0-9]{0,6})?){0,6}( ;x)?(\r)?"
            ).unwrap(), 0..200)) {
            let mut data = lines.join("\n").into_bytes();
            if data.len() % 3 == 0 { data.push(b'\n'); }
            rt(&data);
        }
    }
}
