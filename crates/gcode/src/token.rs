//! Lossless tokenizer for one line of G-code.

use alloc::vec::Vec;

use crate::Number;

/// What a [`Token`] is. Every byte of a line belongs to exactly one token.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TokenKind {
    /// `N12` at the start of a line (after optional spaces).
    LineNumber,
    /// A letter followed by a number: `G1`, `X10.5`, `e-.2`, `M117`.
    Word,
    /// A letter without a number, e.g. the `X` of `G28 X`.
    Letter,
    /// `*87` (number = the checksum).
    Checksum,
    /// A run of spaces and tabs.
    Space,
    /// `;` to end of line.
    Comment,
    /// `(...)`, up to and including the first `)`, or to end of line if unclosed.
    ParenComment,
    /// A single `%` (program start/end mark).
    Percent,
    /// The free text argument of a string command (`M117 Hello world`,
    /// `M23 file.gco`, the message of `M0`/`M1`), without the leading and
    /// trailing blanks, a `;` comment or (on numbered lines) the `*` checksum.
    StringArg,
    /// Klipper-style extended command: the first `Extended` token of a line is
    /// the command name (`SET_VELOCITY_LIMIT`), each following one is one
    /// parameter `KEY=VALUE` (quotes `"..."` may hold spaces); `number` is set
    /// when VALUE is a plain number.
    Extended,
    /// Anything else, verbatim (stray bytes, numbers too long to reproduce, ...).
    Other,
}

/// One token: a byte range `start..end` of the line text plus what was
/// parsed from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Token {
    /// Kind of token.
    pub kind: TokenKind,
    /// Start offset in the line text.
    pub start: u32,
    /// End offset (exclusive) in the line text.
    pub end: u32,
    /// The letter as written (may be lower case) for `Word`, `Letter`,
    /// `LineNumber`; `b'*'` for `Checksum`; 0 otherwise.
    pub letter: u8,
    /// The number of a `Word`, `LineNumber`, `Checksum`, or the numeric value
    /// of an `Extended` parameter.
    pub number: Option<Number>,
}

impl Token {
    /// The source bytes of this token in the line `text` it was parsed from.
    #[inline]
    pub fn bytes<'t>(&self, text: &'t [u8]) -> &'t [u8] {
        text.get(self.start as usize..self.end as usize)
            .unwrap_or(&[])
    }

    /// Length in bytes.
    #[inline]
    pub fn len(&self) -> usize {
        (self.end - self.start) as usize
    }

    /// True for a zero-length token (never produced by [`Parser`]).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }

    /// The upper-cased letter (`b'G'` for `g1`).
    #[inline]
    pub fn upper(&self) -> u8 {
        self.letter.to_ascii_uppercase()
    }

    /// True if this is a `Word` with letter `l` (case-insensitive, `l` upper case).
    #[inline]
    pub fn is_word(&self, l: u8) -> bool {
        self.kind == TokenKind::Word && self.upper() == l
    }
}

/// Reusable tokenizer: keeps its token buffer between lines, so the steady
/// state allocates nothing.
#[derive(Debug, Default, Clone)]
pub struct Parser {
    tokens: Vec<Token>,
}

/// M-codes whose whole argument is free text (Marlin / RepRapFirmware).
#[inline]
fn is_string_mcode(n: i64) -> bool {
    matches!(
        n,
        16 | 23 | 28 | 30 | 32 | 33 | 36 | 117 | 118 | 810..=819 | 928
    )
}

#[inline]
fn is_space(c: u8) -> bool {
    c == b' ' || c == b'\t'
}

#[inline]
fn is_num_char(c: u8) -> bool {
    c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'+'
}

impl Parser {
    /// Longest line [`Parser::parse`] tokenizes (offsets are `u32`).
    pub const MAX_LINE: usize = u32::MAX as usize;

    /// New parser.
    pub fn new() -> Self {
        Parser {
            tokens: Vec::with_capacity(32),
        }
    }

    /// The tokens of the last parsed line.
    pub fn tokens(&self) -> &[Token] {
        &self.tokens
    }

    /// Tokenize one line (without its terminator).
    ///
    /// The spans of the returned tokens are contiguous and cover `text`
    /// exactly. A line longer than [`Parser::MAX_LINE`] gives no tokens
    /// (treat it verbatim).
    pub fn parse<'p>(&'p mut self, text: &[u8]) -> &'p [Token] {
        self.tokens.clear();
        tokenize_into(text, &mut self.tokens);
        &self.tokens
    }
}

/// Receives the tokens of one line, in order, from [`tokenize_into`].
pub trait TokenSink {
    /// The next token of the line.
    fn token(&mut self, t: Token);
}

impl TokenSink for Vec<Token> {
    #[inline]
    fn token(&mut self, t: Token) {
        self.push(t);
    }
}

/// Tokenizes one line (without its terminator) into `sink`, token by
/// token: the same tokens as [`Parser::parse`], without keeping them (a
/// reader that needs only what the words say, such as a layer probe, holds
/// no token list however long the line). A line longer than
/// [`Parser::MAX_LINE`] gives no tokens.
#[inline]
pub fn tokenize_into<S: TokenSink>(text: &[u8], sink: &mut S) {
    if text.len() > Parser::MAX_LINE {
        return;
    }
    Lexer { sink }.run(text);
}

/// One line's tokenizer, handing each token to its sink.
struct Lexer<'s, S: TokenSink> {
    sink: &'s mut S,
}

impl<S: TokenSink> Lexer<'_, S> {
    #[inline]
    fn push(
        &mut self,
        kind: TokenKind,
        start: usize,
        end: usize,
        letter: u8,
        number: Option<Number>,
    ) {
        self.sink.token(Token {
            kind,
            start: start as u32,
            end: end as u32,
            letter,
            number,
        });
    }

    fn run(&mut self, text: &[u8]) {
        let n = text.len();
        let mut i = 0;
        // still at the command position (only blanks and a line number so far)
        let mut first = true;
        let mut numbered = false;
        // after M0/M1: a non-word starts the message
        let mut message_ok = false;
        while i < n {
            let c = text[i];
            match c {
                b' ' | b'\t' => {
                    let s = i;
                    i += 1;
                    while i < n && is_space(text[i]) {
                        i += 1;
                    }
                    self.push(TokenKind::Space, s, i, 0, None);
                }
                b';' => {
                    self.push(TokenKind::Comment, i, n, 0, None);
                    i = n;
                }
                b'(' => {
                    let e = match memchr::memchr(b')', &text[i + 1..]) {
                        Some(k) => i + 1 + k + 1,
                        None => n,
                    };
                    self.push(TokenKind::ParenComment, i, e, 0, None);
                    i = e;
                }
                b'%' => {
                    self.push(TokenKind::Percent, i, i + 1, 0, None);
                    i += 1;
                }
                b'*' => {
                    let mut e = i + 1;
                    while e < n && text[e].is_ascii_digit() {
                        e += 1;
                    }
                    match Number::parse(&text[i + 1..e]) {
                        Some((num, _)) => self.push(TokenKind::Checksum, i, e, b'*', Some(num)),
                        None => {
                            let e = self.other_end(text, i);
                            self.push(TokenKind::Other, i, e, 0, None);
                            i = e;
                            first = false;
                            continue;
                        }
                    }
                    i = e;
                    first = false;
                }
                _ if c.is_ascii_alphabetic() || (first && c == b'_') => {
                    let next = text.get(i + 1).copied().unwrap_or(b' ');
                    if first && (next.is_ascii_alphabetic() || next == b'_' || c == b'_') {
                        self.extended(text, i);
                        return;
                    }
                    if let Some((num, len)) = Number::parse(&text[i + 1..]) {
                        let e = i + 1 + len;
                        if first && !numbered && (c == b'N' || c == b'n') {
                            self.push(TokenKind::LineNumber, i, e, c, Some(num));
                            numbered = true;
                            i = e;
                            continue;
                        }
                        self.push(TokenKind::Word, i, e, c, Some(num));
                        i = e;
                        if first && (c == b'M' || c == b'm') {
                            match num.as_int() {
                                Some(m) if is_string_mcode(m) => {
                                    self.string_arg(text, i, numbered);
                                    return;
                                }
                                Some(0 | 1) => message_ok = true,
                                _ => {}
                            }
                        }
                        first = false;
                    } else if message_ok && !is_num_char(next) {
                        self.string_arg(text, i, numbered);
                        return;
                    } else if is_num_char(next) {
                        // a number we cannot reproduce exactly: keep verbatim
                        let mut e = i + 1;
                        while e < n && is_num_char(text[e]) {
                            e += 1;
                        }
                        self.push(TokenKind::Other, i, e, 0, None);
                        i = e;
                        first = false;
                    } else {
                        // `XYZ` (G28) are letters; a longer word or one with `_`
                        // (`M1002 judge_flag x`) is one verbatim token
                        let mut e = i + 1;
                        while e < n && (text[e].is_ascii_alphabetic() || text[e] == b'_') {
                            e += 1;
                        }
                        if e - i > 3 || text[i..e].contains(&b'_') {
                            while e < n && (text[e].is_ascii_alphanumeric() || text[e] == b'_') {
                                e += 1;
                            }
                            self.push(TokenKind::Other, i, e, 0, None);
                            i = e;
                        } else {
                            self.push(TokenKind::Letter, i, i + 1, c, None);
                            i += 1;
                        }
                        first = false;
                    }
                }
                _ => {
                    if message_ok {
                        self.string_arg(text, i, numbered);
                        return;
                    }
                    // a quoted string (RepRapFirmware `M550 P"my printer"`) stays one token
                    let e = if c == b'"' {
                        memchr::memchr(b'"', &text[i + 1..]).map_or(n, |k| i + k + 2)
                    } else {
                        self.other_end(text, i)
                    };
                    self.push(TokenKind::Other, i, e, 0, None);
                    i = e;
                    first = false;
                }
            }
        }
    }

    /// End of an `Other` run starting at `i`: up to the next blank, `;` or `(`.
    #[inline]
    fn other_end(&self, text: &[u8], i: usize) -> usize {
        let mut e = i + 1;
        while e < text.len() && !matches!(text[e], b' ' | b'\t' | b';' | b'(') {
            e += 1;
        }
        e
    }

    /// Free-text argument from `i` to the end of the line.
    fn string_arg(&mut self, text: &[u8], mut i: usize, numbered: bool) {
        let n = text.len();
        let s = i;
        while i < n && is_space(text[i]) {
            i += 1;
        }
        if i > s {
            self.push(TokenKind::Space, s, i, 0, None);
        }
        let start = i;
        let mut end = memchr::memchr(b';', &text[start..]).map_or(n, |k| start + k);
        if numbered {
            // "N5 M117 hi*34": a trailing *digits is the checksum, not text
            if let Some(k) = memchr::memrchr(b'*', &text[start..end]) {
                let star = start + k;
                let mut d = star + 1;
                while d < end && text[d].is_ascii_digit() {
                    d += 1;
                }
                let digits = d > star + 1;
                while d < end && is_space(text[d]) {
                    d += 1;
                }
                if digits && d == end {
                    end = star;
                }
            }
        }
        let mut ce = end;
        while ce > start && is_space(text[ce - 1]) {
            ce -= 1;
        }
        if ce > start {
            self.push(TokenKind::StringArg, start, ce, 0, None);
        }
        if end > ce {
            self.push(TokenKind::Space, ce, end, 0, None);
        }
        // the rest is '*' checksum / blanks / ';' comment / nothing
        self.rest_simple(text, end);
    }

    /// Tokenize a tail made of checksum, blanks and a comment.
    fn rest_simple(&mut self, text: &[u8], mut i: usize) {
        let n = text.len();
        while i < n {
            let c = text[i];
            if is_space(c) {
                let s = i;
                while i < n && is_space(text[i]) {
                    i += 1;
                }
                self.push(TokenKind::Space, s, i, 0, None);
            } else if c == b';' {
                self.push(TokenKind::Comment, i, n, 0, None);
                return;
            } else if c == b'*' {
                let mut e = i + 1;
                while e < n && text[e].is_ascii_digit() {
                    e += 1;
                }
                match Number::parse(&text[i + 1..e]) {
                    Some((num, _)) => self.push(TokenKind::Checksum, i, e, b'*', Some(num)),
                    None => {
                        e = self.other_end(text, i);
                        self.push(TokenKind::Other, i, e, 0, None);
                    }
                }
                i = e;
            } else {
                let e = self.other_end(text, i);
                self.push(TokenKind::Other, i, e, 0, None);
                i = e;
            }
        }
    }

    /// Klipper extended command from `i`: NAME, then KEY=VALUE parameters.
    fn extended(&mut self, text: &[u8], mut i: usize) {
        let n = text.len();
        let s = i;
        while i < n && (text[i].is_ascii_alphanumeric() || text[i] == b'_') {
            i += 1;
        }
        self.push(TokenKind::Extended, s, i, 0, None);
        while i < n {
            let c = text[i];
            if is_space(c) {
                let s = i;
                while i < n && is_space(text[i]) {
                    i += 1;
                }
                self.push(TokenKind::Space, s, i, 0, None);
            } else if c == b';' {
                self.push(TokenKind::Comment, i, n, 0, None);
                return;
            } else {
                let s = i;
                let mut quoted = false;
                while i < n {
                    let b = text[i];
                    if b == b'"' {
                        quoted = !quoted;
                    } else if !quoted && (is_space(b) || b == b';') {
                        break;
                    }
                    i += 1;
                }
                let param = &text[s..i];
                let number = memchr::memchr(b'=', param).and_then(|k| {
                    let v = &param[k + 1..];
                    Number::parse(v)
                        .filter(|&(_, len)| len == v.len())
                        .map(|(num, _)| num)
                });
                self.push(TokenKind::Extended, s, i, 0, number);
            }
        }
    }
}

/// The command of a tokenized line: the first `G`, `M` or `T` word, after an
/// optional line number and blanks, with its letter upper-cased. Returns
/// `None` for comments, blank lines, Klipper extended commands (see
/// [`extended_command`]) and lines starting with anything else (e.g. a
/// modal `X10 Y20`). `text` is accepted for symmetry with
/// [`extended_command`] and not needed.
#[inline]
pub fn command(tokens: &[Token], _text: &[u8]) -> Option<(u8, Number)> {
    let t = tokens
        .iter()
        .find(|t| !matches!(t.kind, TokenKind::Space | TokenKind::LineNumber))?;
    if t.kind != TokenKind::Word {
        return None;
    }
    let l = t.upper();
    if matches!(l, b'G' | b'M' | b'T') {
        t.number.map(|n| (l, n))
    } else {
        None
    }
}

/// The name of a Klipper extended command (`SET_VELOCITY_LIMIT`), if the line is one.
#[inline]
pub fn extended_command<'t>(tokens: &[Token], text: &'t [u8]) -> Option<&'t [u8]> {
    let t = tokens
        .iter()
        .find(|t| !matches!(t.kind, TokenKind::Space | TokenKind::LineNumber))?;
    (t.kind == TokenKind::Extended).then(|| t.bytes(text))
}

/// Split an extended parameter token's bytes `KEY=VALUE` into key and value
/// (`None` if it has no `=`). Surrounding quotes of the value are kept.
#[inline]
pub fn extended_param(bytes: &[u8]) -> Option<(&[u8], &[u8])> {
    let k = memchr::memchr(b'=', bytes)?;
    Some((&bytes[..k], &bytes[k + 1..]))
}

/// The number of the first word with letter `letter` (upper case;
/// matches either case), e.g. `param(tokens, b'X')`.
#[inline]
pub fn param(tokens: &[Token], letter: u8) -> Option<Number> {
    tokens
        .iter()
        .find(|t| t.is_word(letter))
        .and_then(|t| t.number)
}

/// RepRap/Marlin line checksum: the XOR of all bytes (for a numbered line,
/// everything before the `*`).
#[inline]
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |a, &b| a ^ b)
}

/// Check the `*` checksum of a tokenized line: `None` if the line has no
/// checksum token, else whether it matches [`checksum`] of the bytes before it.
pub fn verify_checksum(tokens: &[Token], text: &[u8]) -> Option<bool> {
    let t = tokens
        .iter()
        .rev()
        .find(|t| t.kind == TokenKind::Checksum)?;
    let want = t.number?.as_int()?;
    let before = text.get(..t.start as usize)?;
    Some(i64::from(checksum(before)) == want)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use TokenKind::*;

    fn kinds(text: &str) -> Vec<(TokenKind, String)> {
        let mut p = Parser::new();
        let toks = p.parse(text.as_bytes()).to_vec();
        check_cover(text.as_bytes(), &toks);
        toks.iter()
            .map(|t| {
                (
                    t.kind,
                    String::from_utf8_lossy(t.bytes(text.as_bytes())).into_owned(),
                )
            })
            .collect()
    }

    fn check_cover(text: &[u8], toks: &[Token]) {
        let mut pos = 0u32;
        for t in toks {
            assert_eq!(
                t.start,
                pos,
                "gap/overlap in {:?}",
                String::from_utf8_lossy(text)
            );
            assert!(t.end > t.start, "empty token");
            pos = t.end;
        }
        assert_eq!(pos as usize, text.len());
    }

    fn k(v: &[(TokenKind, &str)]) -> Vec<(TokenKind, String)> {
        v.iter().map(|(k, s)| (*k, s.to_string())).collect()
    }

    #[test]
    fn marlin_words_and_comment() {
        assert_eq!(
            kinds("G1 X10.5 Y-3 E0.0421 F1800 ; comment"),
            k(&[
                (Word, "G1"),
                (Space, " "),
                (Word, "X10.5"),
                (Space, " "),
                (Word, "Y-3"),
                (Space, " "),
                (Word, "E0.0421"),
                (Space, " "),
                (Word, "F1800"),
                (Space, " "),
                (Comment, "; comment")
            ])
        );
        let mut p = Parser::new();
        let t = p.parse(b"G1 X10.5 Y-3 E0.0421 F1800 ; comment");
        assert_eq!(t[4].number.unwrap().value(), -3.0);
        assert_eq!(t[6].number.unwrap().scaled(4), Some(421));
        assert_eq!(command(t, b""), Some((b'G', Number::new(false, 1, 0))));
        assert_eq!(param(t, b'F').unwrap().as_int(), Some(1800));
    }

    #[test]
    fn no_space_and_lower_case() {
        assert_eq!(
            kinds("G1X10Y20"),
            k(&[(Word, "G1"), (Word, "X10"), (Word, "Y20")])
        );
        let mut p = Parser::new();
        let t = p.parse(b"g1 x1 e-.2");
        assert_eq!(t[0].letter, b'g');
        assert_eq!(command(t, b"").map(|c| c.0), Some(b'G'));
        assert_eq!(param(t, b'E').unwrap().value(), -0.2);
        assert_eq!(t[4].kind, Word);
    }

    #[test]
    fn line_number_checksum() {
        assert_eq!(
            kinds("N12 G1 X1*87"),
            k(&[
                (LineNumber, "N12"),
                (Space, " "),
                (Word, "G1"),
                (Space, " "),
                (Word, "X1"),
                (Checksum, "*87")
            ])
        );
        // N later in the line is a parameter (M110 N100)
        assert_eq!(
            kinds("M110 N100"),
            k(&[(Word, "M110"), (Space, " "), (Word, "N100")])
        );
        assert_eq!(kinds("*x"), k(&[(Other, "*x")]));
        // the well-known host handshake line
        let mut p = Parser::new();
        let text = b"N0 M110 N0*125";
        assert_eq!(verify_checksum(p.parse(text), text), Some(true));
        let text = b"N0 M110 N1*125";
        assert_eq!(verify_checksum(p.parse(text), text), Some(false));
        assert_eq!(verify_checksum(p.parse(b"G1 X1"), b"G1 X1"), None);
        assert_eq!(checksum(b"N0 M110 N0"), 125);
    }

    #[test]
    fn paren_comments_percent_letters() {
        assert_eq!(
            kinds("G0 (rapid) X1 (open"),
            k(&[
                (Word, "G0"),
                (Space, " "),
                (ParenComment, "(rapid)"),
                (Space, " "),
                (Word, "X1"),
                (Space, " "),
                (ParenComment, "(open")
            ])
        );
        assert_eq!(kinds("%"), k(&[(Percent, "%")]));
        assert_eq!(
            kinds("G28 X Y"),
            k(&[
                (Word, "G28"),
                (Space, " "),
                (Letter, "X"),
                (Space, " "),
                (Letter, "Y")
            ])
        );
        assert_eq!(kinds("G28X"), k(&[(Word, "G28"), (Letter, "X")]));
        assert_eq!(
            kinds("G28 XYZ"),
            k(&[
                (Word, "G28"),
                (Space, " "),
                (Letter, "X"),
                (Letter, "Y"),
                (Letter, "Z")
            ])
        );
        assert_eq!(
            kinds("M1002 gcode_claim_action : 5"),
            k(&[
                (Word, "M1002"),
                (Space, " "),
                (Other, "gcode_claim_action"),
                (Space, " "),
                (Other, ":"),
                (Space, " "),
                (Other, "5")
            ])
        );
        assert_eq!(
            kinds("M1 abcd2"),
            k(&[(Word, "M1"), (Space, " "), (StringArg, "abcd2")])
        );
        assert_eq!(
            kinds("G4 abcd2 x_1"),
            k(&[
                (Word, "G4"),
                (Space, " "),
                (Other, "abcd2"),
                (Space, " "),
                (Other, "x_1")
            ])
        );
        assert_eq!(
            kinds("G1 X- 12"),
            k(&[
                (Word, "G1"),
                (Space, " "),
                (Other, "X-"),
                (Space, " "),
                (Other, "12")
            ])
        );
        assert_eq!(
            kinds("X123456789012345678901"),
            k(&[(Other, "X123456789012345678901")])
        );
    }

    #[test]
    fn string_commands() {
        assert_eq!(
            kinds("M117 Hello world  "),
            k(&[
                (Word, "M117"),
                (Space, " "),
                (StringArg, "Hello world"),
                (Space, "  ")
            ])
        );
        assert_eq!(
            kinds("M23 file.gco"),
            k(&[(Word, "M23"), (Space, " "), (StringArg, "file.gco")])
        );
        assert_eq!(
            kinds("M117 X1 ; c"),
            k(&[
                (Word, "M117"),
                (Space, " "),
                (StringArg, "X1"),
                (Space, " "),
                (Comment, "; c")
            ])
        );
        assert_eq!(
            kinds("N5 M117 a*b*34"),
            k(&[
                (LineNumber, "N5"),
                (Space, " "),
                (Word, "M117"),
                (Space, " "),
                (StringArg, "a*b"),
                (Checksum, "*34")
            ])
        );
        assert_eq!(
            kinds("M117 a*34"),
            k(&[(Word, "M117"), (Space, " "), (StringArg, "a*34")])
        );
        assert_eq!(kinds("M117"), k(&[(Word, "M117")]));
        assert_eq!(kinds("M30"), k(&[(Word, "M30")]));
        assert_eq!(
            kinds("M0 Click to go"),
            k(&[(Word, "M0"), (Space, " "), (StringArg, "Click to go")])
        );
        assert_eq!(
            kinds("M0 S10"),
            k(&[(Word, "M0"), (Space, " "), (Word, "S10")])
        );
        assert_eq!(
            kinds("M1 P5 \"go\""),
            k(&[
                (Word, "M1"),
                (Space, " "),
                (Word, "P5"),
                (Space, " "),
                (StringArg, "\"go\"")
            ])
        );
        // M117 later in a line is not the command
        assert_eq!(
            kinds("G1 M117 X"),
            k(&[
                (Word, "G1"),
                (Space, " "),
                (Word, "M117"),
                (Space, " "),
                (Letter, "X")
            ])
        );
    }

    #[test]
    fn klipper_extended() {
        assert_eq!(
            kinds("SET_VELOCITY_LIMIT ACCEL=500"),
            k(&[
                (Extended, "SET_VELOCITY_LIMIT"),
                (Space, " "),
                (Extended, "ACCEL=500")
            ])
        );
        let mut p = Parser::new();
        let text = b"SET_VELOCITY_LIMIT ACCEL=500";
        let t = p.parse(text);
        assert_eq!(t[2].number.unwrap().as_int(), Some(500));
        assert_eq!(extended_command(t, text), Some(&b"SET_VELOCITY_LIMIT"[..]));
        assert_eq!(
            extended_param(t[2].bytes(text)),
            Some((&b"ACCEL"[..], &b"500"[..]))
        );
        assert_eq!(command(t, text), None);
        assert_eq!(
            kinds("EXCLUDE_OBJECT_DEFINE NAME=a POLYGON=[[1,2],[3,4]]"),
            k(&[
                (Extended, "EXCLUDE_OBJECT_DEFINE"),
                (Space, " "),
                (Extended, "NAME=a"),
                (Space, " "),
                (Extended, "POLYGON=[[1,2],[3,4]]")
            ])
        );
        assert_eq!(
            kinds("RESPOND MSG=\"a b;c\" ;x"),
            k(&[
                (Extended, "RESPOND"),
                (Space, " "),
                (Extended, "MSG=\"a b;c\""),
                (Space, " "),
                (Comment, ";x")
            ])
        );
        assert_eq!(kinds("_MY_MACRO"), k(&[(Extended, "_MY_MACRO")]));
        assert_eq!(
            kinds("N3 PRINT_START"),
            k(&[(LineNumber, "N3"), (Space, " "), (Extended, "PRINT_START")])
        );
    }

    #[test]
    fn thumbnail_lines_are_comments() {
        assert_eq!(
            kinds("; thumbnail begin 16x16 123"),
            k(&[(Comment, "; thumbnail begin 16x16 123")])
        );
        assert_eq!(kinds(";iVBORw0KGgo="), k(&[(Comment, ";iVBORw0KGgo=")]));
    }

    #[test]
    fn odd_bytes() {
        assert_eq!(kinds(""), k(&[]));
        assert_eq!(kinds("  \t"), k(&[(Space, "  \t")]));
        assert_eq!(kinds("\r"), k(&[(Other, "\r")]));
        let mut p = Parser::new();
        let text = b"G1 \xff\x00X1\x80";
        let t = p.parse(text);
        check_cover(text, t);
        assert_eq!(t[2].kind, Other);
    }

    proptest! {
        #[test]
        fn tokens_cover_any_bytes(text in proptest::collection::vec(prop_oneof![
            any::<u8>(), Just(b' '), Just(b'G'), Just(b'1'), Just(b'.'), Just(b'-'), Just(b';'), Just(b'('),
            Just(b')'), Just(b'*'), Just(b'N'), Just(b'M'), Just(b'_'), Just(b'='), Just(b'"'), Just(b'\t')], 0..60)) {
            let mut p = Parser::new();
            let toks = p.parse(&text).to_vec();
            check_cover(&text, &toks);
            let mut out = Vec::new();
            for t in &toks {
                match t.kind {
                    Word | LineNumber | Checksum => {
                        out.push(text[t.start as usize]);
                        t.number.unwrap().write(&mut out);
                    }
                    Letter => out.push(t.letter),
                    _ => out.extend_from_slice(t.bytes(&text)),
                }
            }
            prop_assert_eq!(out, text);
        }

        #[test]
        fn tokens_cover_strings(s in "[ NGMXYEF0-9.;()*%_=a-z\"\t-]{0,40}") {
            let mut p = Parser::new();
            let toks = p.parse(s.as_bytes()).to_vec();
            check_cover(s.as_bytes(), &toks);
        }
    }
}
