//! Where the G-code comes from: any source of raw lines (a plain `.gcode`
//! file through [`lines_from_reader`], or a `.gcz` decoder yielding lines),
//! cleaned for the wire, numbered by input line, tagged with a layer, and
//! optionally started at a given line or layer.

use crate::line::clean_line;
use std::collections::VecDeque;
use std::io::{self, BufRead, Read};

/// Raw G-code lines (without their `\n`), as any producer yields them.
pub type RawLines = Box<dyn Iterator<Item = io::Result<Vec<u8>>> + Send>;

/// Longest input line accepted (bytes). Marlin's own limit is 96.
pub const MAX_LINE: usize = 64 * 1024;

/// Splits a reader into lines on `\n` (a trailing `\r` is trimmed later by
/// cleaning). A line longer than [`MAX_LINE`] is an `InvalidData` error.
pub fn lines_from_reader<R: BufRead + Send + 'static>(reader: R) -> RawLines {
    Box::new(LineReader {
        reader,
        line_no: 0,
        done: false,
    })
}

struct LineReader<R> {
    reader: R,
    line_no: u64,
    done: bool,
}

impl<R: BufRead> Iterator for LineReader<R> {
    type Item = io::Result<Vec<u8>>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let mut buf = Vec::new();
        let limit = (MAX_LINE + 1) as u64;
        match (&mut self.reader).take(limit).read_until(b'\n', &mut buf) {
            Ok(0) => {
                self.done = true;
                None
            }
            Ok(_) => {
                self.line_no += 1;
                if buf.last() == Some(&b'\n') {
                    buf.pop();
                } else if buf.len() > MAX_LINE {
                    self.done = true;
                    return Some(Err(io::Error::new(
                        io::ErrorKind::InvalidData,
                        format!("line {} is longer than {MAX_LINE} bytes", self.line_no),
                    )));
                }
                Some(Ok(buf))
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

/// Counts layers in G-code: if the file has slicer layer markers
/// (`;LAYER:`, `;LAYER_CHANGE`, `;LAYER_START`, `; layer 3`), each one
/// starts a layer; before the first marker (or in a file without any) the
/// `gcz-gcode` [`gcz_gcode::LayerTracker`] rule applies: a layer starts at an
/// extruding XY move at a Z other than the current layer's (z-hops do not
/// count). Such a layer is sent from the move that set its Z. Layers are
/// numbered from 0; lines before the first layer are in layer 0 too (the
/// start G-code), so `--from-layer 0` sends everything.
#[derive(Debug, Clone, Default)]
pub struct LayerCounter {
    comment_mode: bool,
    started: bool,
    layer: u32,
    parser: gcz_gcode::Parser,
    state: gcz_gcode::MachineState,
    tracker: gcz_gcode::LayerTracker,
}

fn is_marker(raw: &[u8]) -> bool {
    let t = raw.trim_ascii_start();
    let Some(rest) = t.strip_prefix(b";") else {
        return false;
    };
    let rest = rest.trim_ascii_start();
    rest.starts_with(b"LAYER_CHANGE")
        || rest.starts_with(b"LAYER:")
        || rest.starts_with(b"LAYER_START")
        || (rest.len() > 6 && rest[..6].eq_ignore_ascii_case(b"layer ") && rest[6].is_ascii_digit())
}

/// What one line does to the layer count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayerEvent {
    /// Nothing.
    None,
    /// This line sets Z (the layer may start here if extrusion follows).
    ZMove,
    /// A new layer starts at this line (comment rule).
    StartsHere,
    /// A new layer started at the most recent [`LayerEvent::ZMove`] line
    /// (or here if there was none since the last layer).
    StartedAtZMove,
}

impl LayerCounter {
    /// The current layer.
    pub fn layer(&self) -> u32 {
        self.layer
    }

    /// Feeds one raw line (with comments); returns what it did.
    pub fn feed(&mut self, raw: &[u8]) -> LayerEvent {
        if is_marker(raw) {
            if !self.comment_mode {
                // The first marker is layer 0, whatever the move rule made
                // of a purge line before it.
                self.comment_mode = true;
                self.started = true;
                self.layer = 0;
                return LayerEvent::StartsHere;
            }
            return self.bump(LayerEvent::StartsHere);
        }
        let tokens = self.parser.parse(raw);
        let Some(m) = self.state.apply(raw, tokens) else {
            return LayerEvent::None;
        };
        let new_layer = self.tracker.feed(&m);
        if !self.comment_mode {
            if let Some(l) = new_layer {
                self.started = true;
                self.layer = u32::try_from(l.index).unwrap_or(u32::MAX);
                return LayerEvent::StartedAtZMove;
            }
        }
        if m.to[2] != m.from[2] {
            LayerEvent::ZMove
        } else {
            LayerEvent::None
        }
    }

    fn bump(&mut self, ev: LayerEvent) -> LayerEvent {
        if self.started {
            self.layer = self.layer.saturating_add(1);
        }
        self.started = true;
        ev
    }
}

/// Where to start sending.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StartAt {
    /// From the first line.
    #[default]
    Beginning,
    /// Skip the first N input lines (resume after an interrupted send).
    Line(u64),
    /// Skip everything before layer N (see [`LayerCounter`]).
    Layer(u32),
}

/// One G-code line ready for the wire.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GcodeLine {
    /// 1-based line number in the input.
    pub file_line: u64,
    /// The layer the line belongs to.
    pub layer: u32,
    /// Cleaned text (no comment, no line end, trimmed).
    pub text: Vec<u8>,
}

/// Cleaned, numbered G-code lines from a [`RawLines`] source.
pub struct Program {
    raw: RawLines,
    file_line: u64,
    bytes_read: u64,
    layers: LayerCounter,
    start: StartAt,
    started: bool,
    /// Raw lines held while skipping to a layer, from the last Z move on.
    held: VecDeque<(u64, Vec<u8>)>,
    ready: VecDeque<GcodeLine>,
    done: bool,
}

/// Most raw lines held back while looking for the start of a layer.
const MAX_HELD: usize = 100_000;

impl Program {
    /// Wraps a raw line source.
    pub fn new(raw: RawLines, start: StartAt) -> Self {
        Program {
            raw,
            file_line: 0,
            bytes_read: 0,
            layers: LayerCounter::default(),
            start,
            started: matches!(
                start,
                StartAt::Beginning | StartAt::Layer(0) | StartAt::Line(0)
            ),
            held: VecDeque::new(),
            ready: VecDeque::new(),
            done: false,
        }
    }

    /// Input bytes consumed so far (line ends included), for progress.
    pub fn bytes_read(&self) -> u64 {
        self.bytes_read
    }

    fn push_ready(&mut self, file_line: u64, raw: &[u8]) {
        if let Some(text) = clean_line(raw) {
            self.ready.push_back(GcodeLine {
                file_line,
                layer: self.layers.layer(),
                text,
            });
        }
    }

    /// The next line to send, `None` at the end.
    pub fn next_line(&mut self) -> Option<io::Result<GcodeLine>> {
        loop {
            if let Some(l) = self.ready.pop_front() {
                return Some(Ok(l));
            }
            if self.done {
                return None;
            }
            let raw = match self.raw.next() {
                None => {
                    self.done = true;
                    continue;
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Some(Ok(r)) => r,
            };
            self.file_line += 1;
            self.bytes_read += raw.len() as u64 + 1;
            let ev = self.layers.feed(&raw);
            if self.started {
                self.push_ready(self.file_line, &raw);
                continue;
            }
            match self.start {
                StartAt::Line(n) => {
                    if self.file_line >= n {
                        self.started = true;
                    }
                }
                StartAt::Layer(n) => {
                    match ev {
                        LayerEvent::ZMove => self.held.clear(),
                        LayerEvent::StartsHere => self.held.clear(),
                        LayerEvent::StartedAtZMove | LayerEvent::None => {}
                    }
                    self.held.push_back((self.file_line, raw));
                    if self.held.len() > MAX_HELD {
                        self.held.pop_front();
                    }
                    if self.layers.layer() >= n && ev != LayerEvent::None && ev != LayerEvent::ZMove
                    {
                        self.started = true;
                        let held = std::mem::take(&mut self.held);
                        for (fl, r) in held {
                            self.push_ready(fl, &r);
                        }
                    }
                }
                StartAt::Beginning => self.started = true,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prog(text: &str, start: StartAt) -> Vec<(u64, u32, String)> {
        let raw = lines_from_reader(io::Cursor::new(text.as_bytes().to_vec()));
        let mut p = Program::new(raw, start);
        let mut out = Vec::new();
        while let Some(l) = p.next_line() {
            let l = l.unwrap();
            out.push((l.file_line, l.layer, String::from_utf8(l.text).unwrap()));
        }
        out
    }

    const ZFILE: &str =
        "G28\nM83\nG1 Z0.2 F300\nG1 X1 E1\nG1 X2 E1\nG1 Z0.4\nG1 X3\nG1 X4 E1\nG1 Z0.6\nG1 X5 E1\n";

    #[test]
    fn z_rule_layers() {
        let all = prog(ZFILE, StartAt::Beginning);
        let layers: Vec<u32> = all.iter().map(|x| x.1).collect();
        // Layer 0 starts at the first extrusion; layer 1 at line 8 (counted
        // on the extruding move), layer 2 at line 10.
        assert_eq!(layers, vec![0, 0, 0, 0, 0, 0, 0, 1, 1, 2]);
        let from1 = prog(ZFILE, StartAt::Layer(1));
        // Layer 1 is sent from the Z move on line 6.
        assert_eq!(from1.first().map(|x| x.0), Some(6));
        assert_eq!(from1.len(), 5);
        let from2 = prog(ZFILE, StartAt::Layer(2));
        assert_eq!(
            from2.iter().map(|x| x.2.as_str()).collect::<Vec<_>>(),
            vec!["G1 Z0.6", "G1 X5 E1"]
        );
        assert!(prog(ZFILE, StartAt::Layer(3)).is_empty());
    }

    #[test]
    fn comment_layers_and_from_line() {
        let f = "G28\n;LAYER:0\nG1 X1 E1\n;LAYER:1\nG1 Z0.4\nG1 X2 E2\n";
        let from1 = prog(f, StartAt::Layer(1));
        assert_eq!(
            from1.iter().map(|x| (x.0, x.1)).collect::<Vec<_>>(),
            vec![(5, 1), (6, 1)]
        );
        let skip = prog(f, StartAt::Line(3));
        assert_eq!(skip.first().map(|x| x.0), Some(4 + 1));
        assert_eq!(prog(f, StartAt::Line(0)).len(), 4);
    }

    #[test]
    fn long_lines_are_errors() {
        let big = vec![b'G'; MAX_LINE + 10];
        let mut it = lines_from_reader(io::Cursor::new(big));
        assert!(it.next().unwrap().is_err());
        assert!(it.next().is_none());
    }
}
