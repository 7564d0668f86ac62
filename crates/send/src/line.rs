//! Preparing G-code lines for the wire: dropping comments and blank lines,
//! trimming whitespace, and framing a line as `N<n> <line>*<checksum>`.

/// The RepRap checksum: the XOR of every byte before the `*` (the one
/// implementation, gcz-gcode's).
///
/// ```
/// assert_eq!(gcz_send::checksum(b"N1 G28"), b"N1 G28".iter().fold(0, |a, b| a ^ b));
/// ```
pub use gcz_gcode::checksum;

/// Strips a G-code line to what the firmware needs: `;` comments and
/// `( ... )` comments removed, whitespace trimmed at both ends. Returns
/// `None` when nothing is left (a blank or comment-only line).
///
/// A `;` or `(` inside a double-quoted string (Marlin's
/// `GCODE_QUOTED_STRINGS`, e.g. `M118 "a;b"`) is kept. A `*` in the line
/// would be taken for the checksum by the firmware, so everything from a
/// `*` on is dropped too (a line read from a file that already carries a
/// checksum is re-framed with a fresh one).
///
/// ```
/// use gcz_send::clean_line;
/// assert_eq!(clean_line(b"G1 X1 ; move").as_deref(), Some(&b"G1 X1"[..]));
/// assert_eq!(clean_line(b"G1 (fast) X1  \r").as_deref(), Some(&b"G1  X1"[..]));
/// assert_eq!(clean_line(b"  ; only a comment"), None);
/// ```
pub fn clean_line(raw: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(raw.len());
    let mut in_paren = false;
    let mut in_quote = false;
    for &c in raw {
        if in_paren {
            if c == b')' {
                in_paren = false;
            }
            continue;
        }
        if c == b'\n' || c == b'\r' {
            // Marlin ends a line at either byte (ISEOL).
            break;
        }
        if in_quote {
            out.push(c);
            if c == b'"' {
                in_quote = false;
            }
            continue;
        }
        match c {
            b';' | b'*' => break,
            b'(' => in_paren = true,
            b'"' => {
                in_quote = true;
                out.push(c);
            }
            _ => out.push(c),
        }
    }
    let start = out
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(out.len());
    let end = out
        .iter()
        .rposition(|c| !c.is_ascii_whitespace())
        .map_or(start, |p| p + 1);
    if start >= end {
        return None;
    }
    out.truncate(end);
    out.drain(..start);
    Some(out)
}

/// Frames a cleaned line for the wire: `N<n> <line>*<checksum>\n`.
///
/// ```
/// let f = gcz_send::frame(3, b"G1 X1");
/// assert_eq!(f, format!("N3 G1 X1*{}\n", gcz_send::checksum(b"N3 G1 X1")).into_bytes());
/// ```
pub fn frame(n: u64, line: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(line.len() + 16);
    out.push(b'N');
    out.extend_from_slice(n.to_string().as_bytes());
    out.push(b' ');
    out.extend_from_slice(line);
    let cs = checksum(&out);
    out.push(b'*');
    out.extend_from_slice(cs.to_string().as_bytes());
    out.push(b'\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn checksum_by_hand() {
        // 'N'=0x4E '0'=0x30 ' '=0x20 'M'=0x4D '1'=0x31 '1'=0x31 '0'=0x30
        // ' '=0x20 'N'=0x4E '0'=0x30 -> XOR = 0x7D = 125 (OctoPrint logs "N0 M110 N0*125")
        assert_eq!(checksum(b"N0 M110 N0"), 125);
        assert_eq!(frame(0, b"M110 N0"), b"N0 M110 N0*125\n".to_vec());
    }

    #[test]
    fn cleaning() {
        assert_eq!(clean_line(b""), None);
        assert_eq!(clean_line(b"   \t\r"), None);
        assert_eq!(clean_line(b"(a comment)"), None);
        assert_eq!(clean_line(b"G28 X0*12").as_deref(), Some(&b"G28 X0"[..]));
        assert_eq!(
            clean_line(b"M118 \"a;b(c)\" ;x").as_deref(),
            Some(&b"M118 \"a;b(c)\""[..])
        );
        assert_eq!(clean_line(b"\tG1 X2\r\n").as_deref(), Some(&b"G1 X2"[..]));
    }

    proptest! {
        #[test]
        fn cleaned_lines_are_safe_to_frame(raw in proptest::collection::vec(any::<u8>(), 0..200)) {
            if let Some(c) = clean_line(&raw) {
                prop_assert!(!c.is_empty());
                prop_assert!(!c.contains(&b'\n'));
                prop_assert!(!c[0].is_ascii_whitespace());
                prop_assert!(!c[c.len() - 1].is_ascii_whitespace());
                // Idempotent.
                prop_assert_eq!(clean_line(&c), Some(c.clone()));
                let f = frame(7, &c);
                let star = f.iter().rposition(|&b| b == b'*').unwrap();
                let cs: u8 = std::str::from_utf8(&f[star + 1..f.len() - 1]).unwrap().parse().unwrap();
                prop_assert_eq!(cs, checksum(&f[..star]));
            }
        }
    }
}
