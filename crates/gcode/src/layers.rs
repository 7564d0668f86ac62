//! The layer numbering every gcz tool uses (the `.gcz` block index,
//! `gcz cat --from-layer`, `gcz send --from-layer`, `gcz info`).
//!
//! * **Layer 0** is everything before the first layer change (the start
//!   G-code). Layer `k >= 1` starts at the `k`-th layer change.
//! * A file is in **marker mode** ([`LayerMode::Markers`]) if one of its
//!   lines that end within the first [`PROBE_BYTES`] bytes is a slicer layer
//!   marker ([`is_marker`]: `;LAYER_CHANGE`, `;LAYER:n`, `;LAYER_START`,
//!   `; layer n`, BambuStudio's `; CHANGE_LAYER`). Then the marker lines
//!   start layers, anywhere in the file; Z moves never do (so the start
//!   G-code's Z lift is layer 0, and z-hops are not layers). A marker that
//!   follows another one with only comment or blank lines between them is
//!   the same layer change (gcz's own paths writer tags a layer with
//!   `;LAYER_CHANGE` ... `;LAYER:n`; user layer-change macros add `; layer
//!   5 of 40` after the slicer's tag). The
//!   layer's Z is the first `;Z:z` / `; Z_HEIGHT: z` comment or `G0`/`G1`
//!   Z word after the marker.
//! * Otherwise the file is in **Z mode** ([`LayerMode::ZMoves`]). Layer 1
//!   starts at the last `G0`/`G1` move with a Z word before the first
//!   extruding XY move (a move that raises E, as [`crate::MachineState`]
//!   tracks it), or at that move itself if no Z move precedes it, if that
//!   move ends within the probe. Without an extruding move in the probe
//!   (CNC, laser) the file has layer 0 only: layers are printed layers.
//!   Z moves before layer 1 are not layers (a start G-code's `G1 Z5 ; lift
//!   nozzle` does not hide the layers below 5 mm). After layer 1, a layer
//!   starts at a `G0`/`G1` move to a Z above every Z reached since layer 1
//!   started (more than 1e-9 mm above): a z-hop that comes back down is not
//!   a layer. The layer's Z is that move's Z.
//! * Lines longer than [`MAX_RULE_LINE`] bytes are not looked at (no
//!   marker, Z word or extrusion in them counts).
//!
//! The mode (and, in Z mode, where layer 1 starts) is a function of the
//! first [`PROBE_BYTES`] bytes only, so a streaming encoder or sender
//! decides it before it passes on the first line, and a decoder seeking
//! into the middle of a `.gcz` reads the mode from the file header.
//! [`LayerMode::Legacy`] is the rule `.gcz` files written before this
//! numbering used (their header says so); it is kept so that they still
//! seek as they did.
//!
//! ```
//! use gcz_gcode::layers::{LayerMode, LayerRule, LayerTracker};
//!
//! let src = b"G28\nG1 Z5 ; lift\n;LAYER_CHANGE\n;Z:0.2\nG1 Z.2\nG1 X1 E1\nG1 Z.6\nG1 Z.2\n;LAYER_CHANGE\n;Z:0.4\nG1 Z.4\n";
//! let rule = LayerRule::detect(src, true);
//! assert_eq!(rule.mode, LayerMode::Markers);
//! let mut t = LayerTracker::new(rule);
//! let mut starts = Vec::new();
//! let mut offset = 0u64;
//! for line in src.split_inclusive(|&c| c == b'\n') {
//!     if t.feed(offset, line) {
//!         starts.push((t.layer(), t.z(), offset));
//!     }
//!     offset += line.len() as u64;
//! }
//! // Layer 1 starts at the first marker (byte 17), not at the lift to Z5;
//! // its Z comes from the `;Z:` comment once a line after it is fed.
//! assert_eq!(starts[0].2, 17);
//! assert_eq!((starts[1].0, starts[1].2), (2, 68));
//! assert_eq!((t.layer(), t.z()), (2, 0.4));
//!
//! // Without markers: layer 1 is the Z move before the first extrusion.
//! let src = b"G28\nG1 Z5 ; lift\nG1 Z0.3\nG1 X1 E1\nG1 Z0.9\nG1 Z0.3\nG1 Z0.6\n";
//! let rule = LayerRule::detect(src, true);
//! assert_eq!(rule, LayerRule { mode: LayerMode::ZMoves, layer1_at: Some(17) });
//! ```

use alloc::collections::VecDeque;
use alloc::vec::Vec;

use crate::MachineState;

/// How many bytes at the start of a file decide its [`LayerMode`] (and, in
/// Z mode, where layer 1 starts): 2 MiB, the `.gcz` encoder's default block
/// size. Fixed, whatever block size a `.gcz` uses, so that a `.gcz` and the
/// plain G-code it came from are numbered alike.
pub const PROBE_BYTES: usize = 2 << 20;

/// Lines longer than this (bytes, line end included) are ignored by the
/// rule. Markers and moves are short lines; the limit keeps what a streaming
/// tool must hold of one line bounded.
pub const MAX_RULE_LINE: usize = 4096;

/// Heights closer than this (mm) are the same height.
const Z_EPS: f64 = 1e-9;

/// Which lines start layers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LayerMode {
    /// Slicer marker comments, and only they.
    Markers,
    /// `G0`/`G1` moves to a new highest Z (after layer 1, which starts at the
    /// Z move before the first extrusion).
    ZMoves,
    /// The rule of `.gcz` files written before this numbering (header layer
    /// bits 0): a layer starts at every marker of the older set (without
    /// `; CHANGE_LAYER`) and, until the first marker, also at a `G0`/`G1`
    /// move to a Z above every Z so far. Line lengths are not limited.
    Legacy,
}

/// A file's layer rule: its mode and, in Z mode, where layer 1 starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct LayerRule {
    pub mode: LayerMode,
    /// Z mode: byte offset of the line that starts layer 1 (the last Z move
    /// before the first extruding move in the probe), or `None` if the probe
    /// has no extruding move (then the file has layer 0 only). Unused in the
    /// other modes.
    pub layer1_at: Option<u64>,
}

impl LayerRule {
    /// The rule of old `.gcz` files.
    pub const LEGACY: LayerRule = LayerRule {
        mode: LayerMode::Legacy,
        layer1_at: None,
    };
    /// Marker mode.
    pub const MARKERS: LayerRule = LayerRule {
        mode: LayerMode::Markers,
        layer1_at: None,
    };

    /// The rule of a file, from its first bytes: `head` must be the whole
    /// file (`at_eof`) or at least its first [`PROBE_BYTES`] bytes (more are
    /// ignored).
    pub fn detect(head: &[u8], at_eof: bool) -> LayerRule {
        let mut p = Probe::new();
        p.push(&head[..head.len().min(PROBE_BYTES + 1)]);
        p.finish(at_eof && head.len() <= PROBE_BYTES)
    }
}

/// True if `line` (with or without its line end) is a slicer layer marker:
/// after optional blanks, `;`, optional blanks, then `LAYER_CHANGE`
/// (PrusaSlicer, OrcaSlicer, SuperSlicer), `LAYER:` (Cura, ideaMaker),
/// `LAYER_START`, `CHANGE_LAYER` (BambuStudio, OrcaSlicer for Bambu
/// printers), or `layer ` + a digit in any case (Simplify3D `; layer 3, Z =
/// 0.6`). `;LAYER_COUNT:`, `; layer_height = ...` are not markers.
pub fn is_marker(line: &[u8]) -> bool {
    marker_body(line).is_some_and(|rest| is_old_marker(rest) || rest.starts_with(b"CHANGE_LAYER"))
}

fn marker_body(line: &[u8]) -> Option<&[u8]> {
    let rest = trim_start(line).strip_prefix(b";")?;
    Some(trim_start(rest))
}

fn is_old_marker(rest: &[u8]) -> bool {
    rest.starts_with(b"LAYER_CHANGE")
        || rest.starts_with(b"LAYER:")
        || rest.starts_with(b"LAYER_START")
        || (rest.len() > 6 && rest[..6].eq_ignore_ascii_case(b"layer ") && rest[6].is_ascii_digit())
}

fn is_legacy_marker(line: &[u8]) -> bool {
    marker_body(line).is_some_and(is_old_marker)
}

/// A line with nothing but blanks and a `;` comment (or nothing at all).
fn is_comment_or_blank(line: &[u8]) -> bool {
    let t = trim_start(line);
    t.first().is_none_or(|c| matches!(c, b';' | b'\n' | b'\r'))
}

fn trim_start(s: &[u8]) -> &[u8] {
    let i = s
        .iter()
        .position(|&c| c != b' ' && c != b'\t')
        .unwrap_or(s.len());
    &s[i..]
}

fn parse_f64(v: &[u8]) -> Option<f64> {
    let e = v
        .iter()
        .position(|c| !(c.is_ascii_digit() || *c == b'.' || *c == b'-' || *c == b'+'))
        .unwrap_or(v.len());
    core::str::from_utf8(&v[..e]).ok()?.parse::<f64>().ok()
}

/// The Z word of a `G0`/`G1` line (optionally after an `N` line number), as
/// written: `G1 Z.2 F7800` gives 0.2. `None` for other lines, for a Z in a
/// comment, and for a Z word that is not a number.
pub fn move_z(line: &[u8]) -> Option<f64> {
    let t = trim_start(line);
    let t = if t.first().is_some_and(|c| *c == b'N' || *c == b'n') {
        let i = t.iter().position(|c| *c == b' ').unwrap_or(t.len());
        trim_start(&t[i..])
    } else {
        t
    };
    let code = t.get(..2)?;
    if !code[0].eq_ignore_ascii_case(&b'G') {
        return None;
    }
    let rest = &t[1..];
    let n = rest.iter().take_while(|c| c.is_ascii_digit()).count();
    if !(rest[..n] == *b"0" || rest[..n] == *b"1" || rest[..n] == *b"00" || rest[..n] == *b"01") {
        return None;
    }
    let body = &rest[n..];
    let body = &body[..body.iter().position(|c| *c == b';').unwrap_or(body.len())];
    let i = body.iter().position(|c| *c == b'Z' || *c == b'z')?;
    parse_f64(&body[i + 1..])
}

/// The height in a layer-height comment: PrusaSlicer's `;Z:0.35`,
/// BambuStudio's `; Z_HEIGHT: 0.2`.
pub fn z_comment(line: &[u8]) -> Option<f64> {
    let rest = marker_body(line)?;
    let v = rest
        .strip_prefix(b"Z:")
        .or_else(|| rest.strip_prefix(b"Z_HEIGHT:"))?;
    parse_f64(trim_start(v))
}

/// Finds a file's [`LayerRule`] from its first [`PROBE_BYTES`] bytes, fed in
/// pieces of any size (for decoders and senders that see the file block by
/// block or line by line). Holds at most [`MAX_RULE_LINE`] bytes.
#[derive(Debug, Clone, Default)]
pub struct Probe {
    /// Bytes pushed so far (of the probe window).
    seen: u64,
    /// Start offset of the line being assembled.
    line_start: u64,
    carry: Vec<u8>,
    carry_long: bool,
    marker: bool,
    state: MachineState,
    last_z_move: Option<u64>,
    layer1_at: Option<u64>,
    /// Bytes past the window were pushed (and ignored).
    overflow: bool,
}

impl Probe {
    pub fn new() -> Self {
        Probe::default()
    }

    /// True once the probe has seen all the bytes it looks at.
    pub fn is_full(&self) -> bool {
        self.seen >= PROBE_BYTES as u64
    }

    /// True once the probe has seen a marker or, for Z mode, the first
    /// extruding move: more bytes cannot change [`Probe::finish`]'s
    /// `layer1_at` (and a marker fixes the mode).
    pub fn z_decided(&self) -> bool {
        self.marker || self.layer1_at.is_some() || self.is_full()
    }

    /// Offset of the last line with a `G0`/`G1` Z word seen before the first
    /// extruding move (so far): where layer 1 starts if the first extruding
    /// move is still to come and no Z move comes before it.
    pub fn last_z_move(&self) -> Option<u64> {
        self.last_z_move
    }

    /// Feeds the next bytes of the file (bytes past the probe window are
    /// ignored).
    pub fn push(&mut self, mut bytes: &[u8]) {
        while !bytes.is_empty() {
            if self.is_full() {
                self.overflow = true;
                return;
            }
            let room = (PROBE_BYTES as u64 - self.seen) as usize;
            let chunk = &bytes[..bytes.len().min(room)];
            let (piece, done) = match memchr::memchr(b'\n', chunk) {
                Some(i) => (&chunk[..=i], true),
                None => (chunk, false),
            };
            self.seen += piece.len() as u64;
            bytes = &bytes[piece.len()..];
            if done && self.carry.is_empty() && !self.carry_long {
                // The common case: a whole line inside one piece.
                self.examine(self.line_start, piece);
            } else {
                if !self.carry_long {
                    if self.carry.len() + piece.len() <= MAX_RULE_LINE {
                        self.carry.extend_from_slice(piece);
                    } else {
                        self.carry_long = true;
                        self.carry.clear();
                    }
                }
                if done {
                    let mut line = core::mem::take(&mut self.carry);
                    if !self.carry_long {
                        self.examine(self.line_start, &line);
                    }
                    line.clear();
                    self.carry = line;
                    self.carry_long = false;
                }
            }
            if done {
                self.line_start = self.seen;
            }
        }
    }

    fn examine(&mut self, start: u64, line: &[u8]) {
        if line.len() > MAX_RULE_LINE {
            return;
        }
        if is_marker(line) {
            self.marker = true;
        }
        if self.layer1_at.is_some() {
            return;
        }
        if move_z(line).is_some() {
            self.last_z_move = Some(start);
        }
        let mut text = line;
        if let Some(t) = text.strip_suffix(b"\n") {
            text = t;
        }
        if let Some(t) = text.strip_suffix(b"\r") {
            text = t;
        }
        // Token by token: no token list, however many tokens the line has.
        let mut apply = self.state.line();
        crate::tokenize_into(text, &mut apply);
        if let Some(m) = apply.finish() {
            if m.extrudes && m.moves_xy() {
                self.layer1_at = Some(self.last_z_move.unwrap_or(start));
            }
        }
    }

    /// The rule. `at_eof`: the file ended where the pushed bytes end (then
    /// an unterminated last line counts, if no byte past the window was
    /// pushed).
    pub fn finish(mut self, at_eof: bool) -> LayerRule {
        if at_eof && !self.overflow && !self.carry.is_empty() && !self.carry_long {
            let line = core::mem::take(&mut self.carry);
            let start = self.line_start;
            self.examine(start, &line);
        }
        if self.marker {
            LayerRule::MARKERS
        } else {
            LayerRule {
                mode: LayerMode::ZMoves,
                layer1_at: self.layer1_at,
            }
        }
    }
}

/// Applies a [`LayerRule`] line by line. Feed every line of the file in
/// order (or, after [`LayerTracker::resume`], every line from a block
/// start), each with its byte offset in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerTracker {
    rule: LayerRule,
    layer: u64,
    z: f64,
    max_z: f64,
    /// Legacy: a marker was seen.
    seen_marker: bool,
    /// Markers/Legacy: the layer's Z is still to come.
    z_pending: bool,
    /// Markers: only comment or blank lines since the last marker.
    marker_run: bool,
}

impl LayerTracker {
    /// At the start of a file: layer 0, no Z.
    pub fn new(rule: LayerRule) -> Self {
        LayerTracker {
            rule,
            layer: 0,
            z: f64::NAN,
            max_z: f64::NEG_INFINITY,
            seen_marker: false,
            z_pending: false,
            marker_run: false,
        }
    }

    /// At a line inside layer `layer` whose Z is `z` (NaN if unknown), as a
    /// `.gcz` block index gives them, in marker or Z mode: the state there is
    /// exact (marker mode needs none; in Z mode the highest Z since layer 1
    /// is the current layer's Z). In [`LayerMode::Legacy`] the state at a
    /// block start is not known; this assumes markers were seen if `layer > 0`.
    pub fn resume(rule: LayerRule, layer: u64, z: f64) -> Self {
        let mut t = LayerTracker::new(rule);
        t.layer = layer;
        t.z = z;
        match rule.mode {
            LayerMode::Markers => t.z_pending = layer > 0 && !z.is_finite(),
            LayerMode::ZMoves => {
                if layer > 0 && z.is_finite() {
                    t.max_z = z;
                }
            }
            LayerMode::Legacy => {
                t.seen_marker = layer > 0;
                if z.is_finite() {
                    t.max_z = z;
                }
            }
        }
        t
    }

    /// Marker mode: whether the last lines were a marker and then only
    /// comment or blank lines (a marker now would not start a layer). A
    /// `.gcz` block records it (block flag `MARKER_RUN`) for the state after
    /// its first line.
    pub fn in_marker_run(&self) -> bool {
        self.marker_run
    }

    /// Sets [`LayerTracker::in_marker_run`] (after [`LayerTracker::resume`]
    /// at a block whose flag says so).
    pub fn with_marker_run(mut self, in_run: bool) -> Self {
        self.marker_run = in_run && self.rule.mode == LayerMode::Markers;
        self
    }

    /// The rule this tracker applies.
    pub fn rule(&self) -> LayerRule {
        self.rule
    }

    /// The current layer (0 before the first layer change).
    pub fn layer(&self) -> u64 {
        self.layer
    }

    /// The current layer's Z (NaN until known).
    pub fn z(&self) -> f64 {
        self.z
    }

    /// True if the line at byte `offset` would start a new layer (does not
    /// change the state).
    pub fn starts_layer(&self, offset: u64, line: &[u8]) -> bool {
        match self.rule.mode {
            LayerMode::Legacy => {
                if is_legacy_marker(line) {
                    return true;
                }
                !self.seen_marker
                    && matches!(move_z(line), Some(z) if z > self.max_z + Z_EPS && z.is_finite())
            }
            _ if line.len() > MAX_RULE_LINE => false,
            LayerMode::Markers => !self.marker_run && is_marker(line),
            LayerMode::ZMoves => {
                if self.layer == 0 {
                    return self.rule.layer1_at == Some(offset);
                }
                matches!(move_z(line), Some(z) if z.is_finite() && z > self.max_z + Z_EPS)
            }
        }
    }

    /// Advances over the line at byte `offset` (a whole line, with or
    /// without its line end); returns true if it started a layer.
    pub fn feed(&mut self, offset: u64, line: &[u8]) -> bool {
        match self.rule.mode {
            LayerMode::Legacy => self.feed_legacy(line),
            _ if line.len() > MAX_RULE_LINE => false,
            LayerMode::Markers => {
                if is_marker(line) {
                    if self.marker_run {
                        return false;
                    }
                    self.marker_run = true;
                    self.layer += 1;
                    self.z = f64::NAN;
                    self.z_pending = true;
                    return true;
                }
                if !is_comment_or_blank(line) {
                    self.marker_run = false;
                }
                if self.z_pending {
                    if let Some(z) = z_comment(line).or_else(|| move_z(line)) {
                        if z.is_finite() {
                            self.z = z;
                            self.z_pending = false;
                        }
                    }
                }
                false
            }
            LayerMode::ZMoves => {
                if !self.starts_layer(offset, line) {
                    return false;
                }
                self.layer += 1;
                match move_z(line).filter(|z| z.is_finite()) {
                    Some(z) => {
                        self.z = z;
                        self.max_z = z;
                    }
                    None => self.z = f64::NAN,
                }
                true
            }
        }
    }

    /// The rule of `.gcz` files before the layer bits (kept bit for bit).
    fn feed_legacy(&mut self, line: &[u8]) -> bool {
        if is_legacy_marker(line) {
            self.seen_marker = true;
            self.layer += 1;
            self.z_pending = true;
            return true;
        }
        let mut started = false;
        if let Some(z) = move_z(line) {
            if self.seen_marker {
                if self.z_pending {
                    self.z = z;
                    self.z_pending = false;
                }
            } else if z > self.max_z + Z_EPS && z.is_finite() {
                self.layer += 1;
                self.z = z;
                started = true;
            }
            if z > self.max_z {
                self.max_z = z;
            }
        }
        started
    }
}

/// One line from [`LayeredLines`], with its place in the input and its layer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LayeredLine {
    /// 1-based line number in the input.
    pub number: u64,
    /// Byte offset of the line's first byte in the input.
    pub offset: u64,
    /// The layer the line belongs to.
    pub layer: u64,
    /// The line as pushed (with its line end, if it had one).
    pub line: Vec<u8>,
}

/// Lines tagged with their layer as they stream by, from the first line of
/// layer `from_layer` on: the one implementation behind `gcz cat
/// --from-layer` ([`layer_start`]) and `gcz send --from-layer` (gcz-send's
/// `Program`). Push the input's lines in order ([`LayeredLines::push`]),
/// call [`LayeredLines::finish`] at its end, and take the tagged lines with
/// [`LayeredLines::pop`].
///
/// Without a rule given, the first [`PROBE_BYTES`] are held back until
/// they decide it ([`Probe`]), so nothing comes out before 2 MiB (or the
/// end) were pushed; with a rule (a `.gcz` header's, or
/// [`LayerRule::detect`] over a file in memory) lines come out at once.
#[derive(Debug, Clone)]
pub struct LayeredLines {
    probe: Option<Probe>,
    /// Lines pushed while probing: number, offset, line.
    held: VecDeque<(u64, u64, Vec<u8>)>,
    tracker: LayerTracker,
    from_layer: u64,
    started: bool,
    number: u64,
    offset: u64,
    ready: VecDeque<LayeredLine>,
}

impl LayeredLines {
    /// Lines from layer `from_layer` on (0: all), numbered by `rule`, or by
    /// the rule the first [`PROBE_BYTES`] decide when `rule` is `None`.
    pub fn new(rule: Option<LayerRule>, from_layer: u64) -> Self {
        LayeredLines {
            probe: if rule.is_none() {
                Some(Probe::new())
            } else {
                None
            },
            held: VecDeque::new(),
            tracker: LayerTracker::new(rule.unwrap_or(LayerRule::LEGACY)),
            from_layer,
            started: false,
            number: 0,
            offset: 0,
            ready: VecDeque::new(),
        }
    }

    /// The next line of the input, with its line end if it has one (a
    /// last line may have none). Lines before layer `from_layer` are
    /// numbered and dropped.
    pub fn push(&mut self, line: &[u8]) {
        self.number += 1;
        let offset = self.offset;
        self.offset += line.len() as u64;
        if let Some(p) = &mut self.probe {
            // The line end goes in before the next line: the last line of
            // the input may have none.
            if offset > 0 {
                p.push(b"\n");
            }
            p.push(line.strip_suffix(b"\n").unwrap_or(line));
            self.held.push_back((self.number, offset, line.to_vec()));
            if self.offset > PROBE_BYTES as u64 {
                self.decide(false);
            }
            return;
        }
        self.take(self.number, offset, line);
    }

    /// The input ended: lines held for the probe come out.
    pub fn finish(&mut self) {
        self.decide(true);
    }

    /// The next tagged line, if one is ready.
    pub fn pop(&mut self) -> Option<LayeredLine> {
        self.ready.pop_front()
    }

    /// The layer rule, once decided (given, or after the first
    /// [`PROBE_BYTES`] or the end).
    pub fn rule(&self) -> Option<LayerRule> {
        self.probe.is_none().then(|| self.tracker.rule())
    }

    /// The layer of the last line the rule has seen.
    pub fn layer(&self) -> u64 {
        self.tracker.layer()
    }

    /// Input bytes pushed so far.
    pub fn bytes(&self) -> u64 {
        self.offset
    }

    /// Ends the probe: the rule is known; the held lines go through it.
    fn decide(&mut self, at_eof: bool) {
        if let Some(p) = self.probe.take() {
            self.tracker = LayerTracker::new(p.finish(at_eof));
            while let Some((number, offset, line)) = self.held.pop_front() {
                self.take(number, offset, &line);
            }
        }
    }

    fn take(&mut self, number: u64, offset: u64, line: &[u8]) {
        self.tracker.feed(offset, line);
        if !self.started && self.tracker.layer() >= self.from_layer {
            self.started = true;
        }
        if self.started {
            self.ready.push_back(LayeredLine {
                number,
                offset,
                layer: self.tracker.layer(),
                line: line.to_vec(),
            });
        }
    }
}

/// Where layer `layer` begins in plain G-code held in memory (FORMAT.md
/// section 6: the rule [`LayerRule::detect`] decides from the file's first
/// [`PROBE_BYTES`]): the byte offset of its first line, 0 for layer 0.
/// `Err(last)` if the file has layers `0..=last` only. This is where `gcz
/// cat --from-layer` starts in a G-code file, and where the same layer
/// starts in its `.gcz`.
pub fn layer_start(data: &[u8], layer: u64) -> Result<usize, u64> {
    if layer == 0 {
        return Ok(0);
    }
    let mut lines = LayeredLines::new(Some(LayerRule::detect(data, true)), layer);
    for line in data.split_inclusive(|&c| c == b'\n') {
        lines.push(line);
        if let Some(first) = lines.pop() {
            return usize::try_from(first.offset).map_err(|_| lines.layer());
        }
    }
    Err(lines.layer())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// (layer, offset) of every start, feeding whole lines.
    fn starts(rule: LayerRule, src: &[u8]) -> Vec<(u64, u64)> {
        let mut t = LayerTracker::new(rule);
        let mut off = 0u64;
        let mut v = Vec::new();
        for l in src.split_inclusive(|&c| c == b'\n') {
            let peek = t.starts_layer(off, l);
            let fed = t.feed(off, l);
            assert_eq!(peek, fed, "starts_layer and feed disagree at {off}");
            if fed {
                v.push((t.layer(), off));
            }
            off += l.len() as u64;
        }
        v
    }

    #[test]
    fn markers() {
        assert!(is_marker(b";LAYER_CHANGE\n"));
        assert!(is_marker(b"  ; LAYER:12"));
        assert!(is_marker(b";LAYER_START"));
        assert!(is_marker(b"; layer 3, Z = 0.6"));
        assert!(is_marker(b"; Layer 3"));
        assert!(is_marker(b"; CHANGE_LAYER\n"));
        assert!(!is_marker(b";LAYER_COUNT:30"));
        assert!(!is_marker(b"; layer_height = 0.2"));
        assert!(!is_marker(b"; layers 3"));
        assert!(!is_marker(b"M117 LAYER:3"));
        assert!(!is_legacy_marker(b"; CHANGE_LAYER"));
        assert!(is_legacy_marker(b";LAYER:3"));
        assert_eq!(z_comment(b";Z:0.35\n"), Some(0.35));
        assert_eq!(z_comment(b"; Z_HEIGHT: 0.2\n"), Some(0.2));
        assert_eq!(z_comment(b";HEIGHT:0.2"), None);
        assert_eq!(move_z(b"N12 G1 Z1.5*33"), Some(1.5));
        assert_eq!(move_z(b"G1 X1 ; Z5"), None);
        assert_eq!(move_z(b"M104 Z1"), None);
        assert_eq!(move_z(b"G10 Z1"), None);
        assert_eq!(move_z(b"G01 z.5"), Some(0.5));
    }

    /// PrusaSlicer's shape: a Z lift in the start G-code, then markers with
    /// `;Z:` and z-hops. Offsets counted by hand: "G28\n" 4, "G1 Z5\n" 6,
    /// so the first marker is at 10; then 14 + 7 + 7 + 7 + 9 + 7 = 51 more
    /// bytes to the second marker at 61.
    #[test]
    fn marker_mode_ignores_z_moves() {
        let src = b"G28\nG1 Z5\n;LAYER_CHANGE\n;Z:0.2\nG1 Z.6\nG1 Z.2\nG1 X1 E1\nG1 Z.8\n;LAYER_CHANGE\nG1 Z.4\n";
        let rule = LayerRule::detect(src, true);
        assert_eq!(rule, LayerRule::MARKERS);
        assert_eq!(starts(rule, src), vec![(1, 10), (2, 61)]);
        let mut t = LayerTracker::new(rule);
        let mut off = 0;
        let mut zs = Vec::new();
        for l in src.split_inclusive(|&c| c == b'\n') {
            t.feed(off, l);
            off += l.len() as u64;
            zs.push(t.z());
        }
        // `;Z:0.2` sets layer 1's Z (not the hop to .6); layer 2 takes the
        // first Z move after its marker.
        assert_eq!(zs[3], 0.2);
        assert_eq!(zs[7], 0.2);
        assert!(zs[8].is_nan());
        assert_eq!(zs[9], 0.4);
    }

    #[test]
    fn z_mode() {
        // Slic3r's shape: lift to 5 mm, heat, first layer at 0.35.
        // Offsets: "G28\n" 4 + "G1 Z5 F5000\n" 12 + "M109 S200\n" 10 = 26.
        let src = b"G28\nG1 Z5 F5000\nM109 S200\nG1 Z0.350 F7800\nG1 X1 Y1\nG1 E1\nG1 X2 Y2 E2\nG1 Z0.75\nG1 X3 Y3\nG1 Z0.35\nG1 X4 E3\nG1 Z0.65\nG1 X5 E4\n";
        let rule = LayerRule::detect(src, true);
        assert_eq!(
            rule,
            LayerRule {
                mode: LayerMode::ZMoves,
                layer1_at: Some(26)
            }
        );
        let s = starts(rule, src);
        // Layer 1 at "G1 Z0.350"; the hop to 0.75 is a new highest Z (a
        // layer; the known weakness of the Z rule); 0.65 is below it.
        assert_eq!(s.iter().map(|x| x.0).collect::<Vec<_>>(), vec![1, 2]);
        assert_eq!(s[0].1, 26);
        // Without an extrusion in the probe (CNC) there is layer 0 only.
        let cnc = b"G21\nG0 Z5\nG1 Z-1 F100\nG1 X10\nG0 Z5\nG0 Z10\n";
        let rule = LayerRule::detect(cnc, true);
        assert_eq!(rule.layer1_at, None);
        assert_eq!(starts(rule, cnc), vec![]);
        // An extrusion without any Z move before it starts layer 1 itself.
        let flat = b"M83\nG1 X1 Y1 E1\nG1 Z0.2\n";
        let rule = LayerRule::detect(flat, true);
        assert_eq!(rule.layer1_at, Some(4));
        // By hand: "M83\n" 4 + "G1 X1 Y1 E1\n" 12 = 16.
        assert_eq!(starts(rule, flat), vec![(1, 4), (2, 16)]);
    }

    #[test]
    fn resume_matches_a_full_run() {
        let src = b"G1 Z0.2\nG1 X1 E1\nG1 Z0.6\nG1 Z0.2\nG1 Z0.4\nG1 Z0.8\nG1 Z0.6\n";
        let rule = LayerRule::detect(src, true);
        let all = starts(rule, src);
        // Resume after line 4 (offset 33) from the layer and Z there.
        let mut t = LayerTracker::new(rule);
        let mut off = 0u64;
        let lines: Vec<&[u8]> = src.split_inclusive(|&c| c == b'\n').collect();
        for l in &lines[..4] {
            t.feed(off, l);
            off += l.len() as u64;
        }
        let mut r = LayerTracker::resume(rule, t.layer(), t.z());
        assert_eq!(r, t);
        let mut tail = Vec::new();
        for l in &lines[4..] {
            if r.feed(off, l) {
                tail.push((r.layer(), off));
            }
            off += l.len() as u64;
        }
        assert_eq!(&all[all.len() - tail.len()..], &tail[..]);
        // By hand: 8 + 9 = 17 ("G1 Z0.6"), 17 + 8 + 8 + 8 = 41 ("G1 Z0.8").
        assert_eq!(all, vec![(1, 0), (2, 17), (3, 41)]);
    }

    #[test]
    fn doubled_markers_are_one_layer_change() {
        // gcz from-paths: ";LAYER_CHANGE", ";Z:", ";HEIGHT:", ";LAYER:n".
        let src = b";LAYER_CHANGE\n;Z:0.2\n\n;LAYER:0\nG1 Z.2\n;LAYER_CHANGE\n;LAYER:1\nG1 Z.4\n;LAYER:2\n";
        // By hand: 14 + 7 + 1 + 9 + 7 = 38 (second ";LAYER_CHANGE"), then
        // 38 + 14 + 9 + 7 = 68 (";LAYER:2", after a move).
        assert_eq!(
            starts(LayerRule::MARKERS, src),
            vec![(1, 0), (2, 38), (3, 68)]
        );
        let mut t = LayerTracker::new(LayerRule::MARKERS);
        t.feed(0, b";LAYER_CHANGE\n");
        assert!(t.in_marker_run());
        t.feed(14, b"  ; note\r\n");
        assert!(t.in_marker_run());
        t.feed(25, b"M117 hi\n");
        assert!(!t.in_marker_run());
        let r = LayerTracker::resume(LayerRule::MARKERS, 3, 0.2).with_marker_run(true);
        assert!(!r.starts_layer(0, b";LAYER:3\n"));
        // Z mode and legacy have no runs.
        let z = LayerRule {
            mode: LayerMode::ZMoves,
            layer1_at: None,
        };
        assert!(!LayerTracker::new(z).with_marker_run(true).in_marker_run());
    }

    #[test]
    fn legacy_rule_is_the_old_one() {
        // Before the first marker a rising Z move starts a layer.
        let src = b"G1 Z5\n;LAYER_CHANGE\nG1 Z.2\n;LAYER_CHANGE\n; CHANGE_LAYER\n";
        assert_eq!(
            starts(LayerRule::LEGACY, src),
            vec![(1, 0), (2, 6), (3, 27)]
        );
        // Marker mode: "; CHANGE_LAYER" right after ";LAYER_CHANGE" is the
        // same layer change (legacy does not know "; CHANGE_LAYER").
        assert_eq!(starts(LayerRule::MARKERS, src), vec![(1, 6), (2, 27)]);
    }

    #[test]
    fn probe_window_and_long_lines() {
        // A marker past the window does not make a marker file.
        let mut src = vec![b'G'; 0];
        while src.len() < PROBE_BYTES - 10 {
            src.extend_from_slice(b"G1 X1 Y2\n");
        }
        src.extend_from_slice(b";LAYER_CHANGE\n");
        assert_eq!(LayerRule::detect(&src, true).mode, LayerMode::ZMoves);
        let mut p = Probe::new();
        for c in src.chunks(777) {
            p.push(c);
        }
        assert!(p.is_full());
        assert_eq!(p.finish(true).mode, LayerMode::ZMoves);
        // A marker inside a line longer than MAX_RULE_LINE does not count.
        let mut long = b";LAYER_CHANGE ".to_vec();
        long.resize(MAX_RULE_LINE + 1, b'x');
        long.push(b'\n');
        assert_eq!(LayerRule::detect(&long, true).mode, LayerMode::ZMoves);
        let t = LayerTracker::new(LayerRule::MARKERS);
        assert!(!t.starts_layer(0, &long));
        // An unterminated last line counts at the end of the file only.
        assert_eq!(
            LayerRule::detect(b"G1\n;LAYER:0", true).mode,
            LayerMode::Markers
        );
        let mut p = Probe::new();
        p.push(b"G1\n;LAYER:0");
        assert_eq!(p.finish(false).mode, LayerMode::ZMoves);
    }

    proptest! {
        /// Arbitrary bytes: no panic, layers never go down, and
        /// `starts_layer` predicts `feed` (all modes).
        #[test]
        fn any_bytes(data in proptest::collection::vec(any::<u8>(), 0..3000)) {
            let rule = LayerRule::detect(&data, true);
            for r in [rule, LayerRule::LEGACY, LayerRule::MARKERS] {
                let mut t = LayerTracker::new(r);
                let mut off = 0u64;
                let mut last = 0;
                for l in data.split_inclusive(|&c| c == b'\n') {
                    let peek = t.starts_layer(off, l);
                    prop_assert_eq!(peek, t.feed(off, l));
                    prop_assert!(t.layer() >= last);
                    last = t.layer();
                    off += l.len() as u64;
                }
            }
        }

        /// The probe gives the same rule however the bytes are split.
        #[test]
        fn probe_is_split_invariant(
            lines in proptest::collection::vec(prop_oneof![
                Just(";LAYER_CHANGE\n".to_string()),
                Just("G1 Z0.2\n".to_string()),
                Just("G1 Z5\n".to_string()),
                Just("G1 X1 Y1 E1\n".to_string()),
                Just("G1 X2 Y1\n".to_string()),
                Just("M83\n".to_string()),
                Just("G92 E0\n".to_string()),
            ], 0..40),
            cuts in proptest::collection::vec(1usize..17, 1..20),
        ) {
            let src: Vec<u8> = lines.concat().into_bytes();
            let whole = LayerRule::detect(&src, true);
            let mut p = Probe::new();
            let mut i = 0;
            let mut k = 0;
            while i < src.len() {
                let n = cuts[k % cuts.len()].min(src.len() - i);
                p.push(&src[i..i + n]);
                i += n;
                k += 1;
            }
            prop_assert_eq!(p.finish(true), whole);
        }

        /// Resuming from any line with the layer, Z and marker run reached
        /// there gives the same later starts (marker and Z mode).
        #[test]
        fn resume_anywhere(
            lines in proptest::collection::vec(prop_oneof![
                Just(";LAYER_CHANGE\n".to_string()),
                Just(";Z:0.4\n".to_string()),
                Just(";LAYER:7\n".to_string()),
                (0u32..40).prop_map(|z| format!("G1 Z{}\n", z as f64 / 10.0)),
                Just("G1 X1 Y1 E1\n".to_string()),
                Just("G1 X2 Y1\n".to_string()),
            ], 1..60),
            at in 0usize..60,
        ) {
            let src: Vec<u8> = lines.concat().into_bytes();
            let rule = LayerRule::detect(&src, true);
            let all = starts(rule, &src);
            let ls: Vec<&[u8]> = src.split_inclusive(|&c| c == b'\n').collect();
            let at = at.min(ls.len());
            let mut t = LayerTracker::new(rule);
            let mut off = 0u64;
            for l in &ls[..at] {
                t.feed(off, l);
                off += l.len() as u64;
            }
            let off_at = off;
            let mut r =
                LayerTracker::resume(rule, t.layer(), t.z()).with_marker_run(t.in_marker_run());
            let mut tail = Vec::new();
            for l in &ls[at..] {
                if r.feed(off, l) {
                    tail.push((r.layer(), off));
                }
                off += l.len() as u64;
            }
            let expect: Vec<(u64, u64)> = all.iter().copied().filter(|s| s.1 >= off_at).collect();
            prop_assert_eq!(tail, expect);
        }
    }

    #[test]
    fn layer_start_in_plain_gcode() {
        let g = b"G28\n;LAYER_CHANGE\nG1 Z.2\nG1 X1 E1\n;LAYER_CHANGE\nG1 Z.4\n";
        assert_eq!(layer_start(g, 0), Ok(0));
        assert_eq!(layer_start(g, 1), Ok(4));
        assert_eq!(layer_start(g, 2), Ok(34));
        assert_eq!(layer_start(g, 3), Err(2));
        // Z mode: layer 1 at the Z move before the first extrusion.
        let z = b"M83\nG1 Z5\nG1 Z.2\nG1 X1 E1\nG1 Z.4\nG1 X2 E1\n";
        assert_eq!(layer_start(z, 1), Ok(10));
        assert_eq!(layer_start(z, 2), Ok(26));
    }

    /// All tagged lines of `src` from layer `from`, streamed with the rule
    /// probed (`rule` None) or given.
    fn layered(src: &[u8], rule: Option<LayerRule>, from: u64) -> Vec<LayeredLine> {
        let mut l = LayeredLines::new(rule, from);
        let mut out = Vec::new();
        for line in src.split_inclusive(|&c| c == b'\n') {
            l.push(line);
            out.extend(core::iter::from_fn(|| l.pop()));
        }
        l.finish();
        out.extend(core::iter::from_fn(|| l.pop()));
        out
    }

    proptest! {
        /// Streaming with the rule probed, or given by `detect`, yields the
        /// same lines, each tagged as a full LayerTracker run tags it, and
        /// the first is where `layer_start` says the layer starts.
        #[test]
        fn layered_lines_agree_with_layer_start(
            lines in proptest::collection::vec(prop_oneof![
                Just("G1 X1 E1".to_string()),
                Just(";LAYER_CHANGE".to_string()),
                Just("G28".to_string()),
                Just("; comment".to_string()),
                (0u32..30).prop_map(|z| format!("G1 Z{}", f64::from(z) / 10.0)),
            ], 0..60),
            from in 0u64..8,
            crlf in any::<bool>(),
        ) {
            let end = if crlf { "\r\n" } else { "\n" };
            let src: String = lines.iter().map(|l| format!("{l}{end}")).collect();
            let src = src.as_bytes();
            let rule = LayerRule::detect(src, true);
            let probed = layered(src, None, from);
            prop_assert_eq!(&probed, &layered(src, Some(rule), from));
            let mut t = LayerTracker::new(rule);
            let mut off = 0u64;
            let mut all = Vec::new();
            for (i, line) in src.split_inclusive(|&c| c == b'\n').enumerate() {
                t.feed(off, line);
                all.push((i as u64 + 1, off, t.layer()));
                off += line.len() as u64;
            }
            let tail: Vec<(u64, u64, u64)> = match all.iter().position(|x| x.2 >= from) {
                Some(p) => all[p..].to_vec(),
                None => Vec::new(),
            };
            let got: Vec<(u64, u64, u64)> = probed.iter().map(|l| (l.number, l.offset, l.layer)).collect();
            prop_assert_eq!(got, tail);
            match layer_start(src, from) {
                // Layer 0 starts at 0 even in an empty file.
                Ok(0) if src.is_empty() => prop_assert!(probed.is_empty()),
                Ok(o) => prop_assert_eq!(probed.first().map(|l| l.offset as usize), Some(o)),
                Err(_) => prop_assert!(probed.is_empty()),
            }
        }
    }
}
