//! Lossless line splitting: zero-copy over a buffer ([`lines`]) or streaming
//! with bounded memory ([`LineReader`]).

use alloc::vec::Vec;
#[cfg(feature = "std")]
use std::io::BufRead;

/// How a line was terminated in the source.
///
/// A lone `\r` (not followed by `\n`) is *not* a terminator: it stays inside
/// the line text, so old-Mac files are one long line (lossless, never split).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Ending {
    /// `\n`
    Lf,
    /// `\r\n`
    CrLf,
    /// No terminator: only the final line of an input that does not end in `\n`.
    None,
}

impl Ending {
    /// The terminator bytes (`b"\n"`, `b"\r\n"` or `b""`).
    #[inline]
    pub fn as_bytes(self) -> &'static [u8] {
        match self {
            Ending::Lf => b"\n",
            Ending::CrLf => b"\r\n",
            Ending::None => b"",
        }
    }

    /// Length of the terminator in bytes (1, 2 or 0).
    #[inline]
    pub fn len(self) -> usize {
        match self {
            Ending::Lf => 1,
            Ending::CrLf => 2,
            Ending::None => 0,
        }
    }

    /// True for [`Ending::None`].
    #[inline]
    pub fn is_empty(self) -> bool {
        self == Ending::None
    }
}

/// One line of a buffer: its text (without terminator), the terminator and
/// the byte offset of `text` in the buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Line<'a> {
    /// Line content without the terminator (may contain any bytes, including `\r` and NUL).
    pub text: &'a [u8],
    /// The terminator that followed `text`.
    pub ending: Ending,
    /// Byte offset of `text[0]` in the buffer given to [`lines`].
    pub offset: usize,
}

impl Line<'_> {
    /// Append the exact source bytes of this line (text + terminator) to `out`.
    #[inline]
    pub fn write_to(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(self.text);
        out.extend_from_slice(self.ending.as_bytes());
    }

    /// Total source length: `text.len() + ending.len()`.
    #[inline]
    pub fn source_len(&self) -> usize {
        self.text.len() + self.ending.len()
    }
}

/// Iterator over the lines of a buffer; see [`lines`].
#[derive(Debug, Clone)]
pub struct Lines<'a> {
    buf: &'a [u8],
    pos: usize,
}

/// Split `buf` into lines without copying.
///
/// Concatenating `text` + `ending` of every line gives back `buf` exactly;
/// an empty buffer yields no lines, and a buffer ending in `\n` has no extra
/// empty final line.
///
/// ```
/// use gcz_gcode::{lines, Ending};
/// let v: Vec<_> = lines(b"G1 X1\r\nM2").collect();
/// assert_eq!(v[0].text, b"G1 X1");
/// assert_eq!(v[0].ending, Ending::CrLf);
/// assert_eq!((v[1].text, v[1].ending, v[1].offset), (&b"M2"[..], Ending::None, 7));
/// ```
#[inline]
pub fn lines(buf: &[u8]) -> Lines<'_> {
    Lines { buf, pos: 0 }
}

impl<'a> Iterator for Lines<'a> {
    type Item = Line<'a>;

    #[inline]
    fn next(&mut self) -> Option<Line<'a>> {
        let rest = self.buf.get(self.pos..)?;
        if rest.is_empty() {
            return None;
        }
        let offset = self.pos;
        match memchr::memchr(b'\n', rest) {
            Some(i) => {
                self.pos += i + 1;
                if i > 0 && rest[i - 1] == b'\r' {
                    Some(Line {
                        text: &rest[..i - 1],
                        ending: Ending::CrLf,
                        offset,
                    })
                } else {
                    Some(Line {
                        text: &rest[..i],
                        ending: Ending::Lf,
                        offset,
                    })
                }
            }
            None => {
                self.pos = self.buf.len();
                Some(Line {
                    text: rest,
                    ending: Ending::None,
                    offset,
                })
            }
        }
    }
}

impl core::iter::FusedIterator for Lines<'_> {}

/// Errors of the streaming [`LineReader`].
#[cfg(feature = "std")]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A line longer than the configured maximum (memory bound).
    #[error("line {line} (starting at byte {offset}) is longer than the limit of {max} bytes")]
    LineTooLong {
        /// 1-based line number.
        line: u64,
        /// Byte offset of the line start in the stream.
        offset: u64,
        /// The limit in bytes.
        max: usize,
    },
    /// An I/O error while reading the given line.
    #[error("read error at line {line} (byte {offset}): {source}")]
    Io {
        /// 1-based line number being read.
        line: u64,
        /// Byte offset in the stream where the error happened.
        offset: u64,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Default maximum line length of [`LineReader`]: 16 MiB.
pub const DEFAULT_MAX_LINE: usize = 16 << 20;

/// Streaming line reader over any [`BufRead`], with the same splitting
/// rules as [`lines`] and a maximum line length so that memory stays bounded
/// for any input: the line buffer never holds more than `max + 1` bytes (its
/// capacity stays below about twice that), and a longer line is an
/// [`Error::LineTooLong`] naming its line number and byte offset.
///
/// ```
/// use gcz_gcode::{Ending, LineReader};
/// let mut r = LineReader::new(&b"G1 X1\nM2"[..]);
/// let mut buf = Vec::new();
/// assert_eq!(r.next_line(&mut buf).unwrap(), Some(Ending::Lf));
/// assert_eq!(buf, b"G1 X1");
/// assert_eq!(r.next_line(&mut buf).unwrap(), Some(Ending::None));
/// assert_eq!(buf, b"M2");
/// assert_eq!(r.next_line(&mut buf).unwrap(), None);
/// ```
#[cfg(feature = "std")]
#[derive(Debug)]
pub struct LineReader<R: BufRead> {
    inner: R,
    max: usize,
    line: u64,
    offset: u64,
    done: bool,
}

#[cfg(feature = "std")]
impl<R: BufRead> LineReader<R> {
    /// Reader with the default limit ([`DEFAULT_MAX_LINE`]).
    pub fn new(inner: R) -> Self {
        Self::with_max_line(inner, DEFAULT_MAX_LINE)
    }

    /// Reader with a maximum line length of `max` bytes (text without terminator).
    pub fn with_max_line(inner: R, max: usize) -> Self {
        LineReader {
            inner,
            max,
            line: 0,
            offset: 0,
            done: false,
        }
    }

    /// Number of lines returned so far (= 1-based number of the last line).
    pub fn line_number(&self) -> u64 {
        self.line
    }

    /// Byte offset in the stream just after the last returned line.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Give back the inner reader.
    pub fn into_inner(self) -> R {
        self.inner
    }

    /// Read the next line's text into `buf` (cleared first) and return its
    /// terminator, or `Ok(None)` at end of input.
    ///
    /// After an error the reader is finished (further calls return `Ok(None)`).
    pub fn next_line(&mut self, buf: &mut Vec<u8>) -> Result<Option<Ending>, Error> {
        buf.clear();
        if self.done {
            return Ok(None);
        }
        let line_no = self.line + 1;
        let start = self.offset;
        loop {
            let avail = match self.inner.fill_buf() {
                Ok(a) => a,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(source) => {
                    self.done = true;
                    return Err(Error::Io {
                        line: line_no,
                        offset: start + buf.len() as u64,
                        source,
                    });
                }
            };
            if avail.is_empty() {
                // EOF
                if buf.is_empty() {
                    self.done = true;
                    return Ok(None);
                }
                if buf.len() > self.max {
                    self.done = true;
                    return Err(Error::LineTooLong {
                        line: line_no,
                        offset: start,
                        max: self.max,
                    });
                }
                self.line = line_no;
                self.offset = start + buf.len() as u64;
                self.done = true;
                return Ok(Some(Ending::None));
            }
            let (take, found) = match memchr::memchr(b'\n', avail) {
                Some(i) => (i, true),
                None => (avail.len(), false),
            };
            // text may hold one extra '\r' that turns out to be part of "\r\n".
            if buf.len() + take > self.max.saturating_add(1) {
                self.done = true;
                return Err(Error::LineTooLong {
                    line: line_no,
                    offset: start,
                    max: self.max,
                });
            }
            buf.extend_from_slice(&avail[..take]);
            if found {
                self.inner.consume(take + 1);
                let ending = if buf.last() == Some(&b'\r') {
                    buf.pop();
                    Ending::CrLf
                } else {
                    Ending::Lf
                };
                if buf.len() > self.max {
                    self.done = true;
                    return Err(Error::LineTooLong {
                        line: line_no,
                        offset: start,
                        max: self.max,
                    });
                }
                self.line = line_no;
                self.offset = start + (buf.len() + ending.len()) as u64;
                return Ok(Some(ending));
            }
            self.inner.consume(take);
        }
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;

    fn join(buf: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        for l in lines(buf) {
            assert_eq!(&buf[l.offset..l.offset + l.text.len()], l.text);
            l.write_to(&mut out);
        }
        out
    }

    fn stream(buf: &[u8], cap: usize, max: usize) -> Result<Vec<(Vec<u8>, Ending)>, Error> {
        let mut r = LineReader::with_max_line(std::io::BufReader::with_capacity(cap, buf), max);
        let mut v = Vec::new();
        let mut b = Vec::new();
        while let Some(e) = r.next_line(&mut b)? {
            v.push((b.clone(), e));
        }
        Ok(v)
    }

    #[test]
    fn edge_cases() {
        assert_eq!(lines(b"").count(), 0);
        let v: Vec<_> = lines(b"\n").collect();
        assert_eq!(v.len(), 1);
        assert_eq!((v[0].text, v[0].ending), (&b""[..], Ending::Lf));
        let v: Vec<_> = lines(b"a\rb\r\n\r").collect();
        assert_eq!(v.len(), 2);
        assert_eq!((v[0].text, v[0].ending), (&b"a\rb"[..], Ending::CrLf));
        assert_eq!(
            (v[1].text, v[1].ending, v[1].offset),
            (&b"\r"[..], Ending::None, 5)
        );
        for b in [&b"a\n\nb"[..], b"\0\xff\t \r\n", b"x", b"\r\n\r\n"] {
            assert_eq!(join(b), b);
        }
    }

    #[test]
    fn reader_matches_lines() {
        let input = b"G1 X1\r\nM2\n\n\r\rx\r\n;end";
        let want: Vec<_> = lines(input).map(|l| (l.text.to_vec(), l.ending)).collect();
        for cap in [1, 2, 3, 7, 64] {
            assert_eq!(stream(input, cap, 100).unwrap(), want, "cap {cap}");
        }
    }

    #[test]
    fn reader_limit_names_line() {
        let input = b"ok\nabcdef\n";
        match stream(input, 2, 5) {
            Err(Error::LineTooLong {
                line: 2,
                offset: 3,
                max: 5,
            }) => {}
            other => panic!("{other:?}"),
        }
        // exactly at the limit, with CRLF split across reads
        assert_eq!(
            stream(b"abcde\r\n", 1, 5).unwrap(),
            vec![(b"abcde".to_vec(), Ending::CrLf)]
        );
        assert!(stream(b"abcdef\r\n", 1, 5).is_err());
        assert!(stream(b"abcdef", 4, 5).is_err());
    }

    proptest::proptest! {
        #[test]
        fn lines_lossless(buf in proptest::collection::vec(proptest::prop_oneof![
            proptest::num::u8::ANY, proptest::strategy::Just(b'\n'), proptest::strategy::Just(b'\r')], 0..300)) {
            proptest::prop_assert_eq!(join(&buf), buf.clone());
            let want: Vec<_> = lines(&buf).map(|l| (l.text.to_vec(), l.ending)).collect();
            proptest::prop_assert_eq!(stream(&buf, 3, 1000).unwrap(), want);
            for l in lines(&buf) {
                proptest::prop_assert!(l.ending != Ending::None || l.offset + l.text.len() == buf.len());
            }
        }
    }
}
