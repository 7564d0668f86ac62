//! Where the G-code comes from: any source of raw lines (a plain `.gcode`
//! file through [`lines_from_reader`], or a `.gcz` decoder yielding lines),
//! cleaned for the wire, numbered by input line, tagged with a layer, and
//! optionally started at a given line or layer.
//!
//! Layers are gcz's one numbering ([`gcz_gcode::layers`], FORMAT.md section
//! 6): layer 0 is the start G-code, layer `k` starts at the `k`-th layer
//! change; whether slicer markers or Z moves mark layer changes is decided
//! from the first 2 MiB, so [`Program`] reads that far ahead before it hands
//! out the first line. `gcz cat --from-layer N` on the same content starts
//! at the same line.

use crate::line::clean_line;
use gcz_gcode::layers::{LayerRule, LayeredLines};
use std::io::{self, BufRead};

/// Raw G-code lines (without their `\n`), as any producer yields them.
pub type RawLines = Box<dyn Iterator<Item = io::Result<Vec<u8>>> + Send>;

/// Longest input line accepted (bytes). Marlin's own limit is 96.
pub const MAX_LINE: usize = 64 * 1024;

/// Splits a reader into lines on `\n` (a trailing `\r` is trimmed later by
/// cleaning). A line longer than [`MAX_LINE`] is an `InvalidData` error.
pub fn lines_from_reader<R: BufRead + Send + 'static>(reader: R) -> RawLines {
    // gcz-gcode's line reader (the one line splitter); a line keeps its
    // `\r` before the `\n`, as the file has it (clean_line trims it).
    let mut r = gcz_gcode::LineReader::with_max_line(reader, MAX_LINE);
    Box::new(std::iter::from_fn(move || {
        let mut buf = Vec::new();
        match r.next_line(&mut buf) {
            Ok(Some(end)) => {
                if end == gcz_gcode::Ending::CrLf {
                    buf.push(b'\r');
                }
                Some(Ok(buf))
            }
            Ok(None) => None,
            Err(gcz_gcode::Error::Io { source, .. }) => Some(Err(source)),
            Err(e) => Some(Err(io::Error::new(
                io::ErrorKind::InvalidData,
                e.to_string(),
            ))),
        }
    }))
}

/// Where to start sending.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StartAt {
    /// From the first line.
    #[default]
    Beginning,
    /// Skip the first N input lines (resume after an interrupted send).
    Line(u64),
    /// Skip everything before layer N (FORMAT.md section 6; 0 is the start
    /// G-code, so `Layer(0)` sends everything; 1 is the first printed layer).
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

/// Cleaned, numbered G-code lines from a [`RawLines`] source. The layers
/// and `--from-layer` come from [`gcz_gcode::layers::LayeredLines`], the
/// same streaming numbering `gcz cat --from-layer` uses.
pub struct Program {
    raw: RawLines,
    layered: LayeredLines,
    /// `StartAt::Line(n)`: lines up to `n` are skipped.
    skip_to: u64,
    done: bool,
}

impl Program {
    /// Wraps a raw line source; layers follow the rule its first 2 MiB
    /// decide (FORMAT.md section 6).
    pub fn new(raw: RawLines, start: StartAt) -> Self {
        Self::with_layer_rule(raw, start, None)
    }

    /// Like [`Program::new`] with the layer rule given (for a `.gcz` written
    /// before its header named the rule: [`LayerRule::LEGACY`], as its
    /// index does) instead of probed.
    pub fn with_layer_rule(raw: RawLines, start: StartAt, rule: Option<LayerRule>) -> Self {
        let (from_layer, skip_to) = match start {
            StartAt::Beginning => (0, 0),
            StartAt::Line(n) => (0, n),
            StartAt::Layer(n) => (u64::from(n), 0),
        };
        Program {
            raw,
            layered: LayeredLines::new(rule, from_layer),
            skip_to,
            done: false,
        }
    }

    /// Input bytes consumed so far (line ends included), for progress.
    pub fn bytes_read(&self) -> u64 {
        self.layered.bytes()
    }

    /// The layer rule, once decided (after the first 2 MiB or the end).
    pub fn layer_rule(&self) -> Option<LayerRule> {
        self.layered.rule()
    }

    /// The next line to send, `None` at the end.
    pub fn next_line(&mut self) -> Option<io::Result<GcodeLine>> {
        loop {
            if let Some(l) = self.layered.pop() {
                if l.number <= self.skip_to {
                    continue;
                }
                if let Some(text) = clean_line(&l.line) {
                    return Some(Ok(GcodeLine {
                        file_line: l.number,
                        layer: u32::try_from(l.layer).unwrap_or(u32::MAX),
                        text,
                    }));
                }
                continue;
            }
            if self.done {
                return None;
            }
            match self.raw.next() {
                None => {
                    self.done = true;
                    self.layered.finish();
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Some(Ok(mut raw)) => {
                    // Every line is fed with a line end (the source strips
                    // them; an unterminated last line gets one too).
                    raw.push(b'\n');
                    self.layered.push(&raw);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gcz_gcode::layers::PROBE_BYTES;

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
        // No markers: layer 1 is the Z move before the first extrusion
        // (line 3), layers 2 and 3 the moves to new heights (lines 6, 9).
        assert_eq!(layers, vec![0, 0, 1, 1, 1, 2, 2, 2, 3, 3]);
        let from1 = prog(ZFILE, StartAt::Layer(1));
        assert_eq!(from1.first().map(|x| x.0), Some(3));
        assert_eq!(from1.len(), 8);
        let from3 = prog(ZFILE, StartAt::Layer(3));
        assert_eq!(
            from3.iter().map(|x| x.2.as_str()).collect::<Vec<_>>(),
            vec!["G1 Z0.6", "G1 X5 E1"]
        );
        assert!(prog(ZFILE, StartAt::Layer(4)).is_empty());
        assert_eq!(prog(ZFILE, StartAt::Layer(0)), all);
    }

    #[test]
    fn comment_layers_and_from_line() {
        // Markers: ";LAYER:0" (line 2) is layer 1, ";LAYER:1" (line 4)
        // layer 2; the Z move on line 5 is not a layer.
        let f = "G28\n;LAYER:0\nG1 X1 E1\n;LAYER:1\nG1 Z0.4\nG1 X2 E2\n";
        let from1 = prog(f, StartAt::Layer(1));
        assert_eq!(
            from1.iter().map(|x| (x.0, x.1)).collect::<Vec<_>>(),
            vec![(3, 1), (5, 2), (6, 2)]
        );
        let from2 = prog(f, StartAt::Layer(2));
        assert_eq!(
            from2.iter().map(|x| (x.0, x.1)).collect::<Vec<_>>(),
            vec![(5, 2), (6, 2)]
        );
        let skip = prog(f, StartAt::Line(3));
        assert_eq!(skip.first().map(|x| x.0), Some(4 + 1));
        assert_eq!(prog(f, StartAt::Line(0)).len(), 4);
    }

    #[test]
    fn rule_given_or_probed_past_2_mib() {
        // The legacy rule of old .gcz files: the lift before the first
        // marker was layer 1.
        let f = "G1 Z5\n;LAYER_CHANGE\nG1 X1 E1\n";
        let raw = lines_from_reader(io::Cursor::new(f.as_bytes().to_vec()));
        let mut p = Program::with_layer_rule(raw, StartAt::Beginning, Some(LayerRule::LEGACY));
        let l: Vec<u32> = std::iter::from_fn(|| p.next_line())
            .map(|l| l.unwrap().layer)
            .collect();
        assert_eq!(l, vec![1, 2]);
        assert_eq!(
            prog(f, StartAt::Beginning)
                .iter()
                .map(|x| x.1)
                .collect::<Vec<_>>(),
            vec![0, 1]
        );
        // A marker after the first 2 MiB does not make a marker file: Z
        // moves number the layers, and every held line comes out in order.
        let mut big = String::from("M83\nG1 Z0.2\n");
        while big.len() <= PROBE_BYTES {
            big.push_str("G1 X1 Y1 E1\n");
        }
        big.push_str(";LAYER_CHANGE\nG1 Z0.4\nG1 X2 E1\n");
        let out = prog(&big, StartAt::Beginning);
        assert_eq!(out.len() as u64, big.lines().count() as u64 - 1);
        assert!(out.windows(2).all(|w| w[0].0 < w[1].0));
        assert_eq!(out[1].1, 1);
        assert_eq!(out.last().map(|x| x.1), Some(2));
        let from2 = prog(&big, StartAt::Layer(2));
        assert_eq!(from2.first().map(|x| x.2.as_str()), Some("G1 Z0.4"));
    }

    #[test]
    fn long_lines_are_errors() {
        let big = vec![b'G'; MAX_LINE + 10];
        let mut it = lines_from_reader(io::Cursor::new(big));
        assert!(it.next().unwrap().is_err());
        assert!(it.next().is_none());
    }
}
