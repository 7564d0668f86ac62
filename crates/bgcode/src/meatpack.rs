//! MeatPack: the 4-bit packing of G-code that Marlin and Prusa firmware
//! decode on the serial port (`MEATPACK_ON_SERIAL_PORT_1`) and that bgcode
//! uses as a G-code block encoding (encodings 1 and 2).
//!
//! The 15 most common G-code characters (`0`-`9`, `.`, space, newline, `G`,
//! `X`) get a 4-bit code; two of them fill one byte, low nibble first. The
//! code `0b1111` in a nibble means "this character follows as a full byte".
//! When both nibbles are `0b1111` (the byte `0xFF`) two full bytes follow.
//! Two `0xFF` bytes in a row are a control signal: the next byte is a command
//! ([`CMD_ENABLE`], [`CMD_DISABLE`], ...). In "no spaces" mode the space's
//! code stands for `E` instead.
//!
//! The shared rules are here: the table ([`code`], [`pack_pair`]) and the
//! byte-level decoder ([`Unpack`]), whose commands the caller applies
//! (Marlin and libbgcode differ on `CMD_RESET`). gcz-send's serial packer and
//! Marlin emulator sit on them; [`pack_block`] and [`unpack_block`] are
//! libbgcode's block encoder (`MPBinarizer`) and decoder (`unbinarize`),
//! byte for byte.

/// The two bytes that announce a command.
pub const SIGNAL: [u8; 2] = [0xFF, 0xFF];
/// Command: start unpacking.
pub const CMD_ENABLE: u8 = 0xFB;
/// Command: stop unpacking.
pub const CMD_DISABLE: u8 = 0xFA;
/// Command: reset (Marlin: to the power-on state; libbgcode: stop unpacking).
pub const CMD_RESET: u8 = 0xF9;
/// Command: report the state only.
pub const CMD_QUERY: u8 = 0xF8;
/// Command: the space code stands for `E` (host strips spaces).
pub const CMD_NO_SPACES_ON: u8 = 0xF7;
/// Command: the space code stands for a space again.
pub const CMD_NO_SPACES_OFF: u8 = 0xF6;

/// The characters of codes 0-14.
pub const TABLE: [u8; 15] = [
    b'0', b'1', b'2', b'3', b'4', b'5', b'6', b'7', b'8', b'9', b'.', b' ', b'\n', b'G', b'X',
];
/// The code of the space (of `E` in no-spaces mode).
pub const SPACE_CODE: u8 = 11;

/// The three bytes that send one command.
pub fn command(cmd: u8) -> [u8; 3] {
    [SIGNAL[0], SIGNAL[1], cmd]
}

/// The 4-bit code of `c`, or `None` if it goes as a full byte.
pub fn code(c: u8, no_spaces: bool) -> Option<u8> {
    if no_spaces && c == b'E' {
        return Some(SPACE_CODE);
    }
    if no_spaces && c == b' ' {
        return None;
    }
    TABLE.iter().position(|&t| t == c).map(|p| p as u8)
}

/// Appends the packing of the character pair `(a, b)` given their codes
/// (`None`: a full byte): one byte when both pack, else the nibble byte and
/// the full bytes, first character first.
pub fn pack_pair(a: u8, ca: Option<u8>, b: u8, cb: Option<u8>, out: &mut Vec<u8>) {
    match (ca, cb) {
        (Some(ca), Some(cb)) => out.push(ca | (cb << 4)),
        (Some(ca), None) => {
            out.push(ca | 0xF0);
            out.push(b);
        }
        (None, Some(cb)) => {
            out.push(0x0F | (cb << 4));
            out.push(a);
        }
        (None, None) => {
            out.push(0xFF);
            out.push(a);
            out.push(b);
        }
    }
}

/// The byte-level MeatPack decoder shared by Marlin's `handle_rx_char` and
/// libbgcode's `unbinarize` (the same state machine): bytes in, characters
/// out, command bytes handed back to the caller, which sets
/// [`Unpack::active`] and [`Unpack::no_spaces`] as its firmware does.
#[derive(Debug, Clone, Default)]
pub struct Unpack {
    /// Unpacking is on (else bytes pass through).
    pub active: bool,
    /// The space code stands for `E`.
    pub no_spaces: bool,
    cmd_is_next: bool,
    cmd_count: u8,
    full_char_count: u8,
    second_char: u8,
}

impl Unpack {
    /// Back to the power-on state (off, spaces kept, nothing pending).
    pub fn reset(&mut self) {
        *self = Unpack::default();
    }

    fn lookup(&self, nibble: u8) -> u8 {
        let idx = nibble & 0x0F;
        if idx == SPACE_CODE && self.no_spaces {
            b'E'
        } else {
            TABLE.get(usize::from(idx)).copied().unwrap_or(0)
        }
    }

    fn inner(&mut self, c: u8, out: &mut Vec<u8>) {
        if !self.active {
            out.push(c);
            return;
        }
        if self.full_char_count == 0 {
            let first_literal = c & 0x0F == 0x0F;
            let second_literal = c & 0xF0 == 0xF0;
            let first = self.lookup(c);
            let second = self.lookup(c >> 4);
            if first_literal {
                self.full_char_count += 1;
                if second_literal {
                    self.full_char_count += 1;
                } else {
                    self.second_char = second;
                }
            } else {
                out.push(first);
                if first != b'\n' {
                    if second_literal {
                        self.full_char_count += 1;
                    } else {
                        out.push(second);
                    }
                }
            }
        } else {
            out.push(c);
            if self.second_char != 0 {
                out.push(self.second_char);
                self.second_char = 0;
            }
            self.full_char_count -= 1;
        }
    }

    /// Feeds one byte: decoded characters are appended to `out`; a command
    /// byte (after two `0xFF`) is returned for the caller to apply.
    pub fn push(&mut self, c: u8, out: &mut Vec<u8>) -> Option<u8> {
        if c == 0xFF {
            if self.cmd_count > 0 {
                self.cmd_is_next = true;
                self.cmd_count = 0;
            } else {
                self.cmd_count += 1;
            }
            return None;
        }
        if self.cmd_is_next {
            self.cmd_is_next = false;
            return Some(c);
        }
        if self.cmd_count > 0 {
            self.inner(0xFF, out);
            self.cmd_count = 0;
        }
        self.inner(c, out);
        None
    }
}

/// libbgcode's `MPBinarizer` code of `c` in its no-spaces mode, which bgcode
/// always uses; its table also maps the NUL byte to `0b1111`.
fn block_code(c: u8) -> Option<u8> {
    if c == 0 {
        Some(0x0F)
    } else {
        code(c, true)
    }
}

fn trim(s: &[u8]) -> &[u8] {
    // libbgcode's trim of spaces and tabs, including its handling of a
    // string that is one blank.
    if s.is_empty() {
        return s;
    }
    let ws = |c: u8| c == b' ' || c == b'\t';
    let mut start = 0;
    while start < s.len() - 1 && ws(s[start]) {
        start += 1;
    }
    let mut end = s.len() - 1;
    while end > 0 && ws(s[end]) {
        end -= 1;
    }
    if (start == end && ws(s[end])) || start > end {
        &[]
    } else {
        &s[start..=end]
    }
}

fn unified(line: &[u8]) -> Vec<u8> {
    let g = line.iter().position(|&c| c == b'G');
    let is_g = matches!(g, Some(i) if i + 1 < line.len() && line[i + 1].is_ascii_digit());
    if !is_g {
        return line.to_vec();
    }
    let mut r: Vec<u8> = line
        .iter()
        .filter(|&&c| c != b' ')
        .map(|&c| match c {
            b'e' => b'E',
            b'x' => b'X',
            b'g' => b'G',
            c => c,
        })
        .collect();
    if r.contains(&b'*') {
        r.retain(|&c| c != b'*');
        let sum = r.iter().fold(0u8, |a, &c| a ^ c);
        r.push(b'*');
        r.extend_from_slice(sum.to_string().as_bytes());
    }
    r.push(b'\n');
    r
}

fn pack_line(body: &[u8], temp: &mut Vec<u8>) -> bool {
    temp.clear();
    let cut = body.iter().position(|&c| c == b';').unwrap_or(body.len());
    let t = trim(&body[..cut]);
    if t.is_empty() {
        return false;
    }
    let mut m = unified(t);
    if m.last() != Some(&b'\n') {
        m.push(b'\n');
    }
    for pair in m.chunks(2) {
        let a = pair[0];
        let b = pair.get(1).copied().unwrap_or(b'\n');
        pack_pair(a, block_code(a), b, block_code(b), temp);
    }
    true
}

/// libbgcode's block encoder: `text` (one block's G-code) packed as bgcode
/// encoding 1 (`keep_comments == false`: comment lines dropped) or 2
/// (comment lines kept as plain bytes). Inline comments and blank lines are
/// dropped, spaces are removed from lines with a `G` command. Deterministic:
/// the same text gives the same bytes.
///
/// libbgcode packs a `G` line that ended in a newline with a second one (a
/// line whose inline comment was cut has none): for a line of odd length
/// that is one more byte, which decoding drops. So the text that
/// [`unpack_block`] gives back does not say which lines had a comment; the
/// 0-based numbers of those lines within `text` are `short_lines`
/// (ascending), and [`short_lines`] finds them in a packed block.
pub fn pack_block(text: &[u8], keep_comments: bool, short_lines: &[u64]) -> Vec<u8> {
    let mut short = short_lines.iter().peekable();
    pack_guided(text, keep_comments, |i, _, _, _| {
        if short.peek() == Some(&&i) {
            short.next();
            true
        } else {
            false
        }
    })
}

/// The lines of `text` that libbgcode packed in their short form (see
/// [`pack_block`]) in `packed`, or `None` if `text` does not pack to
/// `packed` either way.
pub fn short_lines(text: &[u8], keep_comments: bool, packed: &[u8]) -> Option<Vec<u64>> {
    let mut shorts = Vec::new();
    let out = pack_guided(text, keep_comments, |i, at, long_form, short_form| {
        // the short form is a prefix of the long one
        let fits = packed.get(at..at + long_form.len()) != Some(long_form)
            && packed.get(at..at + short_form.len()) == Some(short_form);
        if fits {
            shorts.push(i);
        }
        fits
    });
    (out == packed).then_some(shorts)
}

/// The encoder; `short(line, position, long form, short form)` decides, for
/// a line whose two forms differ, whether it takes the short one.
fn pack_guided(
    text: &[u8],
    keep_comments: bool,
    mut short: impl FnMut(u64, usize, &[u8], &[u8]) -> bool,
) -> Vec<u8> {
    let mut dst = Vec::with_capacity(text.len() / 2 + 8);
    dst.extend_from_slice(&command(CMD_ENABLE));
    dst.extend_from_slice(&command(CMD_NO_SPACES_ON));
    let mut binarizing = true;
    let (mut long, mut brief) = (Vec::new(), Vec::new());
    for (i, line) in text.split_inclusive(|&c| c == b'\n').enumerate() {
        if keep_comments && line[0] == b';' {
            if binarizing {
                dst.extend_from_slice(&command(CMD_DISABLE));
                binarizing = false;
            }
            dst.extend_from_slice(line);
            continue;
        }
        if matches!(line[0], b';' | b'\n' | b'\r') || line.len() < 2 {
            continue;
        }
        if !pack_line(line, &mut long) {
            continue;
        }
        let mut temp = &long;
        if let Some(body) = line.strip_suffix(b"\n") {
            if pack_line(body, &mut brief) && brief != long {
                let at = dst.len() + if binarizing { 0 } else { 3 };
                if short(i as u64, at, &long, &brief) {
                    temp = &brief;
                }
            }
        }
        if !binarizing && !temp.is_empty() {
            dst.extend_from_slice(&command(CMD_ENABLE));
            binarizing = true;
        }
        dst.extend_from_slice(temp);
    }
    if !keep_comments {
        dst.extend_from_slice(&command(CMD_RESET));
    }
    dst
}

fn is_gline_parameter(c: u8) -> bool {
    b"XYZEFIJRGPWHCA".contains(&c)
}

/// libbgcode's block decoder (`MeatPack::unbinarize`): the packed bytes of a
/// G-code block back to text. It puts a space before each parameter letter
/// of a `G` line and drops empty lines, as libbgcode does.
pub fn unpack_block(packed: &[u8]) -> Vec<u8> {
    let mut u = Unpack::default();
    let mut out: Vec<u8> = Vec::with_capacity(packed.len() * 2);
    let mut chars = Vec::with_capacity(2);
    let mut add_space = false;
    for &c in packed {
        chars.clear();
        if let Some(cmd) = u.push(c, &mut chars) {
            match cmd {
                CMD_ENABLE => u.active = true,
                CMD_DISABLE | CMD_RESET => u.active = false,
                CMD_NO_SPACES_ON => u.no_spaces = true,
                CMD_NO_SPACES_OFF => u.no_spaces = false,
                _ => {}
            }
        }
        for &ch in &chars {
            let mut new_line = false;
            if ch == b'G' && matches!(out.last(), None | Some(b'\n')) {
                add_space = true;
                new_line = true;
            } else if ch == b'\n' {
                add_space = false;
            }
            if !new_line && add_space && out.last() != Some(&b' ') && is_gline_parameter(ch) {
                out.push(b' ');
            }
            if ch != b'\n' || out.last() != Some(&b'\n') {
                out.push(ch);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn block_by_hand() {
        // Checked by hand against libbgcode's MPBinarizer: enable + no spaces,
        // "G1X10\n\n" -> G=13 '1'=1 -> 0x1D; 'X'=14 '1' -> 0x1E; '0' '\n'=12 -> 0xC0,
        // then the second newline and the padding, 0xCC (as in PrusaSlicer's
        // files, tests/real.rs); short form: without the 0xCC.
        let p = pack_block(b"G1 X10\n", true, &[]);
        assert_eq!(
            p,
            [0xFF, 0xFF, 0xFB, 0xFF, 0xFF, 0xF7, 0x1D, 0x1E, 0xC0, 0xCC]
        );
        assert_eq!(unpack_block(&p), b"G1 X10\n");
        let s = pack_block(b"G1 X10\n", true, &[0]);
        assert_eq!(s, p[..p.len() - 1]);
        assert_eq!(unpack_block(&s), b"G1 X10\n");
        assert_eq!(short_lines(b"G1 X10\n", true, &s), Some(vec![0]));
        assert_eq!(short_lines(b"G1 X10\n", true, &p), Some(vec![]));
        assert_eq!(short_lines(b"G1 X11\n", true, &p), None);
        // A comment line goes as bytes after "disable"; the next G line
        // re-enables packing. M lines keep their spaces (full bytes).
        let p = pack_block(b";TYPE:x\nM73 P1\nG1 E.5 ; c\n", true, &[]);
        assert_eq!(unpack_block(&p), b";TYPE:x\nM73 P1\nG1 E.5\n");
        // Encoding 1 drops comments and ends with a reset.
        let p = pack_block(b";TYPE:x\nG1 E.5\n", false, &[]);
        assert!(p.ends_with(&[0xFF, 0xFF, 0xF9]));
        assert_eq!(unpack_block(&p), b"G1 E.5\n");
    }

    fn gline() -> impl Strategy<Value = String> {
        let num = (-2000i32..2000, 0u32..4).prop_map(|(n, d)| {
            let v = n as f64 / 10f64.powi(d as i32);
            format!("{v:.*}", d as usize)
        });
        prop_oneof![
            (
                0u8..4,
                proptest::collection::vec((proptest::sample::select(b"XYZEF".to_vec()), num), 0..4)
            )
                .prop_map(|(g, ws)| {
                    let mut s = format!("G{g}");
                    for (l, n) in ws {
                        s.push(' ');
                        s.push(l as char);
                        s.push_str(&n);
                    }
                    s
                }),
            "M[0-9]{1,3}( [SPR][0-9]{1,3})?".prop_map(|s| s),
            ";[A-Z_:]{0,12}".prop_map(|s| s),
            "G1 X[0-9] ; [a-z ]{0,8}".prop_map(|s| s),
            Just(String::new()),
        ]
    }

    proptest! {
        /// What unpack_block gives back packs to the same bytes (the
        /// property gcz's round trip of bgcode rests on), for G-code lines.
        #[test]
        fn unpack_then_pack_is_stable(lines in proptest::collection::vec(gline(), 0..40), keep in any::<bool>()) {
            let mut text = Vec::new();
            for l in &lines { text.extend_from_slice(l.as_bytes()); text.push(b'\n'); }
            let packed = pack_block(&text, keep, &[]);
            let t = unpack_block(&packed);
            let short = short_lines(&t, keep, &packed);
            prop_assert!(short.is_some());
            prop_assert_eq!(pack_block(&t, keep, &short.unwrap()), packed);
        }

        /// For any bytes, the text settles after one round (what split's
        /// check relies on to be meaningful, not to be exact).
        #[test]
        fn any_text_settles(lines in proptest::collection::vec(proptest::collection::vec(proptest::sample::select(
                    b"0123456789. GXEYFMZ-;:T\tabex*".to_vec()), 0..40), 0..30), keep in any::<bool>()) {
            let mut text = Vec::new();
            for l in &lines { text.extend_from_slice(l); text.push(b'\n'); }
            let t = unpack_block(&pack_block(&text, keep, &[]));
            let t2 = unpack_block(&pack_block(&t, keep, &[]));
            prop_assert_eq!(unpack_block(&pack_block(&t2, keep, &[])), t2);
        }
    }
}
