//! G-code -> [`PathFile`]: extrusion moves become path edges, moves without
//! extrusion become `G` travels, everything else is dropped (and counted in
//! the [`ConvertReport`]).
//!
//! Layers: a new layer starts with an extruding X/Y move at a Z other than
//! the current layer's (the rule of `gcz_gcode::HeightTracker`; z-hops during
//! travel are not layers). Start-code purge lines are dropped (counted in
//! [`ConvertReport::purge_moves`]): extrusion before the file sets Z (or
//! after a `G28`/`G29`/`G80` of Z), at z <= 0, or changing Z before the
//! first layer, so no layer is at a height `GcodeWriter` refuses. Node numbers: a coordinate recurring in a layer
//! keeps one number, one from the previous layer keeps its number from
//! there, new ones take the lowest free numbers (the crate README has the
//! details). Coordinates keep the text of the G-code's X/Y/Z words; see
//! [`gcode_to_paths`].

use crate::format::{parse_path_tokens, Coord, Layer, PathFile, Point, Step};
use crate::numbering::{apply_hint, key, number_layer};
use gcz_gcode::{command, extended_command, lines, MachineState, MotionKind, Parser, TokenKind};
use std::sync::Arc;

/// The comment that carries a layer's node numbers (a paths.txt line) in
/// G-code written by [`crate::GcodeWriter`], so that paths -> G-code ->
/// paths gives back the same numbers.
pub const NODES_COMMENT: &str = ";GCZ_NODES:";

/// Choices for input the format cannot hold as is.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvertOptions {
    /// Put extrusion moves that change Z (spiral vase, non-planar) into flat
    /// layers instead of refusing the file. From the first such move on,
    /// every extrusion move stays in the current layer until its start Z is
    /// `flatten_step` or more above the layer's Z (or below it); then it
    /// starts a new layer at its start Z. The moves' own Z changes are
    /// dropped (each is printed at its layer's Z). Before that first move,
    /// layers are found as usual.
    pub flatten: bool,
    /// Height step of `flatten`, mm; `None` = the height of the last flat
    /// layer (difference of the last two layer Zs, or the first layer's Z),
    /// 0.2 mm if there is none.
    pub flatten_step: Option<f64>,
    /// Cut extruding G2/G3 arcs into chords instead of refusing the file.
    pub linearize_arcs: bool,
    /// Largest distance (mm) between an arc and its chords (at most
    /// [`MAX_CHORDS`] per arc, and 8 per input byte + 1 000 000 in all).
    pub arc_tolerance: f64,
    /// Use `;GCZ_NODES:` comments (see [`NODES_COMMENT`]) for node numbers
    /// when they match the moves.
    pub node_comments: bool,
}

impl Default for ConvertOptions {
    fn default() -> Self {
        ConvertOptions {
            flatten: false,
            flatten_step: None,
            linearize_arcs: false,
            arc_tolerance: 0.01,
            node_comments: true,
        }
    }
}

/// What the conversion kept and dropped.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ConvertReport {
    pub lines: u64,
    pub layers: usize,
    /// Layers written as 2.5D lines.
    pub repeat_layers: usize,
    /// Extruding X/Y moves, kept as path edges.
    pub extrusion_moves: u64,
    /// Moves without extrusion (X/Y travels, Z changes, z-hops): each run
    /// of them between two extrusions of a layer is one `G` (also when it
    /// comes back to where it started: `3 G 3`).
    pub travel_moves: u64,
    /// Moves that retract (E decreases), dropped.
    pub retractions: u64,
    /// Moves that extrude without moving X/Y (unretracts, primes), dropped.
    pub extrude_only_moves: u64,
    /// Extruding moves that end where they start at the file's precision, dropped.
    pub zero_length_moves: u64,
    /// Extruding moves of the start code's purge or intro line, dropped:
    /// at a height the file has not set (before its first Z, or after a
    /// `G28`/`G29`/`G80` that homed or levelled Z), touching z <= 0, or
    /// changing Z before the first layer (a purge that descends to the
    /// bed). See the crate README ("Purge and intro lines").
    pub purge_moves: u64,
    /// Lines with a non-motion command (M104, G28, G92, T1, SET_..., G1 F..), dropped.
    pub other_commands: u64,
    /// Tool changes (T words): the format has a single tool.
    pub tool_changes: u64,
    /// Arcs cut into chords, and the chords made.
    pub arcs_linearized: u64,
    pub arc_chords: u64,
    /// Extrusion moves that changed Z, flattened into a layer.
    pub flattened_moves: u64,
    /// `;GCZ_NODES:` comments used, and ignored (not matching the moves).
    pub hints_used: u64,
    pub hints_ignored: u64,
}

/// Why a G-code file was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConvertError {
    #[error(
        "this is binary G-code (.bgcode, it starts with GCDE); convert it to text G-code first"
    )]
    Binary,
    #[error("line {line}: extrusion while Z changes (from {from} to {to} mm): a spiral-vase or non-planar file, and the paths format has flat layers; --flatten puts such moves into flat layers")]
    NonPlanar { line: u64, from: f64, to: f64 },
    #[error("line {line}: an extruding arc (G2/G3), and the paths format has straight edges only; --linearize-arcs cuts arcs into chords")]
    Arc { line: u64 },
    #[error("line {line}: arc cannot be linearized: {why}")]
    BadArc { line: u64, why: &'static str },
    #[error("line {line}: coordinate {value} is not a finite number")]
    BadCoord { line: u64, value: f64 },
    #[error("line {line}: the arcs cut into more than {limit} chords so far (8 per input byte + 1 000 000); use a larger --arc-tolerance")]
    TooManyChords { line: u64, limit: u64 },
    #[error("cannot write the paths files: {0}")]
    Io(String),
    #[error("internal error, a converted layer breaks the format ({0}); please report this file")]
    Internal(String),
    #[error("no extrusion move in {lines} lines ({travels} moves without E increase): nothing to convert (CNC and laser G-code has no extrusion)")]
    NoExtrusion { lines: u64, travels: u64 },
    #[error("no extrusion at a height the file sets in {lines} lines: its {purge} extrusion moves are all before any Z is set (or after G28/G29/G80), or at z <= 0, as a start-code purge line is, and are dropped: nothing to convert")]
    OnlyPurge { lines: u64, purge: u64 },
}

/// The text of each axis at the current position.
struct Texts {
    c: [Coord; 3],
    dec: [usize; 3],
    buf: Vec<u8>,
}

impl Texts {
    fn new() -> Texts {
        let zero = || Coord::parse("0").expect("literal");
        Texts {
            c: [zero(), zero(), zero()],
            dec: [3; 3],
            buf: Vec::with_capacity(32),
        }
    }

    fn point(&self) -> Point {
        Point {
            x: self.c[0].clone(),
            y: self.c[1].clone(),
        }
    }

    #[allow(clippy::needless_range_loop)] // k indexes four parallel arrays
    /// After a line: each axis takes the text of its word when that word is
    /// the position (absolute mode, mm); otherwise keeps its text if still
    /// right, or is formatted with the axis's last precision.
    fn update(
        &mut self,
        toks: &[gcz_gcode::Token],
        st: &MachineState,
        positional: bool,
        line: u64,
    ) -> Result<(), ConvertError> {
        let pos = st.position();
        for k in 0..3 {
            let word = if positional {
                toks.iter()
                    .find(|t| t.is_word(b"XYZ"[k]))
                    .and_then(|t| t.number)
            } else {
                None
            };
            if let Some(n) = word {
                self.dec[k] = n.decimals as usize;
                if !st.relative_xyz() && !st.inches() && n.value() == pos[k] {
                    self.buf.clear();
                    n.write(&mut self.buf);
                    if self.buf == self.c[k].text().as_bytes() {
                        continue;
                    }
                    if let Some(c) = std::str::from_utf8(&self.buf)
                        .ok()
                        .and_then(|t| Coord::parse(t).ok())
                    {
                        self.c[k] = c;
                        continue;
                    }
                }
            }
            if self.c[k].value() != pos[k] {
                let dec = if st.inches() {
                    self.dec[k].max(3)
                } else {
                    self.dec[k]
                };
                self.c[k] = Coord::from_f64(pos[k], dec).ok_or(ConvertError::BadCoord {
                    line,
                    value: pos[k],
                })?;
            }
        }
        Ok(())
    }
}

struct LayerBuild {
    z: Coord,
    zval: f64,
    segments: Vec<Vec<Point>>,
    hint: Option<Vec<Step>>,
}

/// Where finished layers go: collected into a [`PathFile`], or written
/// out at once (only the last layer is kept, for numbering and 2.5D).
trait LayerSink {
    fn last(&self) -> Option<&Layer>;
    fn push(&mut self, layer: Layer, repeat: bool) -> Result<(), ConvertError>;
}

struct Collect(Vec<Layer>);

impl LayerSink for Collect {
    fn last(&self) -> Option<&Layer> {
        self.0.last()
    }
    fn push(&mut self, layer: Layer, _repeat: bool) -> Result<(), ConvertError> {
        self.0.push(layer);
        Ok(())
    }
}

struct Stream<P, C> {
    paths: P,
    corners: C,
    prev: Option<Layer>,
    p: Vec<u8>,
    c: Vec<u8>,
}

impl<P: std::io::Write, C: std::io::Write> LayerSink for Stream<P, C> {
    fn last(&self) -> Option<&Layer> {
        self.prev.as_ref()
    }
    fn push(&mut self, layer: Layer, repeat: bool) -> Result<(), ConvertError> {
        crate::format::check_layer(&layer.geometry)
            .map_err(|k| ConvertError::Internal(k.to_string()))?;
        crate::format::write_layer(&mut self.p, &mut self.c, &layer, repeat);
        if self.p.len() + self.c.len() >= 1 << 16 {
            self.flush()?;
        }
        self.prev = Some(layer);
        Ok(())
    }
}

impl<P: std::io::Write, C: std::io::Write> Stream<P, C> {
    fn flush(&mut self) -> Result<(), ConvertError> {
        let io = |e: std::io::Error| ConvertError::Io(e.to_string());
        self.paths.write_all(&self.p).map_err(io)?;
        self.corners.write_all(&self.c).map_err(io)?;
        self.p.clear();
        self.c.clear();
        Ok(())
    }
}

struct Builder<'s> {
    sink: &'s mut dyn LayerSink,
    cur: Option<LayerBuild>,
    report: ConvertReport,
    node_comments: bool,
    /// A travel happened since the last extrusion: the next edge starts a
    /// new segment even if it starts where the last one ended.
    broken: bool,
}

impl Builder<'_> {
    fn finish_layer(&mut self) -> Result<(), ConvertError> {
        let Some(b) = self.cur.take() else {
            return Ok(());
        };
        let prev = self.sink.last().map(|l| Arc::clone(&l.geometry));
        let prev_nodes: &[Option<Point>] = prev.as_ref().map_or(&[], |g| &g.nodes);
        let mut geometry = None;
        if let Some(h) = &b.hint {
            let steps: usize = b.segments.iter().map(|s| s.len() + 1).sum();
            let cap = prev_nodes.len() + 2 * steps + 1024;
            match apply_hint(&b.segments, h, cap) {
                Some(g) => {
                    self.report.hints_used += 1;
                    geometry = Some(g);
                }
                None => self.report.hints_ignored += 1,
            }
        }
        let g = geometry.unwrap_or_else(|| number_layer(&b.segments, prev_nodes));
        let (geometry, repeat) = match prev {
            Some(p) if *p == g => {
                self.report.repeat_layers += 1;
                (p, true)
            }
            _ => (Arc::new(g), false),
        };
        self.report.layers += 1;
        self.sink.push(Layer { geometry, z: b.z }, repeat)
    }

    fn start_layer(
        &mut self,
        z: Coord,
        zval: f64,
        hint: Option<Vec<Step>>,
    ) -> Result<(), ConvertError> {
        self.finish_layer()?;
        self.cur = Some(LayerBuild {
            z,
            zval,
            segments: Vec::new(),
            hint: if self.node_comments { hint } else { None },
        });
        Ok(())
    }

    /// Adds the edges from `from` through `pts` to the current layer.
    fn add(&mut self, from: Point, pts: Vec<Point>) {
        let Some(b) = self.cur.as_mut() else { return };
        let continues = !std::mem::take(&mut self.broken)
            && b.segments
                .last()
                .and_then(|s| s.last())
                .is_some_and(|p| key(p) == key(&from));
        if !continues {
            b.segments.push(vec![from]);
        }
        let seg = b.segments.last_mut().expect("pushed above");
        for p in pts {
            if seg.last().is_some_and(|q| key(q) == key(&p)) {
                continue;
            }
            seg.push(p);
        }
    }
}

/// Converts G-code text to the path model. See [`ConvertOptions`] for the
/// choices on non-planar input and arcs, [`ConvertReport`] for what is
/// dropped.
///
/// Coordinates keep the text of the X/Y/Z words (`X10.50` stays `10.50`);
/// an axis not written on the line keeps its last text. Where the position
/// is computed (relative G91 moves, inches, G92/G28 changes, arc chords) it
/// is written with the decimals of that axis's last word (at least 3 for
/// inches and arc chords).
pub fn gcode_to_paths(
    input: &[u8],
    opts: &ConvertOptions,
) -> Result<(PathFile, ConvertReport), ConvertError> {
    let mut sink = Collect(Vec::new());
    let report = convert(input, opts, &mut sink)?;
    Ok((PathFile { layers: sink.0 }, report))
}

/// [`gcode_to_paths`], writing paths.txt and corners.txt to `paths` and
/// `corners` as the layers are done: memory holds two layers, not the
/// whole file. On an error part of the files may have been written (write
/// to temporary files and keep them only on success).
pub fn gcode_to_paths_streaming<P: std::io::Write, C: std::io::Write>(
    input: &[u8],
    opts: &ConvertOptions,
    paths: P,
    corners: C,
) -> Result<ConvertReport, ConvertError> {
    let mut sink = Stream {
        paths,
        corners,
        prev: None,
        p: Vec::with_capacity(1 << 17),
        c: Vec::with_capacity(1 << 17),
    };
    let report = convert(input, opts, &mut sink)?;
    sink.flush()?;
    let io = |e: std::io::Error| ConvertError::Io(e.to_string());
    sink.paths.flush().map_err(io)?;
    sink.corners.flush().map_err(io)?;
    Ok(report)
}

fn convert(
    input: &[u8],
    opts: &ConvertOptions,
    sink: &mut dyn LayerSink,
) -> Result<ConvertReport, ConvertError> {
    match convert_pass(input, opts, sink, true) {
        // Every extrusion changed Z before a first layer: not a descending
        // purge but a file without flat layers. Nothing was written; convert
        // it as such (refused, or flattened with --flatten).
        Err(Rerun) => match convert_pass(input, opts, sink, false) {
            Err(Rerun) => Err(ConvertError::Internal("second pass".into())),
            r => r.map_err(PassError::into_convert),
        },
        r => r.map_err(PassError::into_convert),
    }
}

/// What a conversion pass ends with when it fails.
enum PassError {
    Convert(ConvertError),
    /// Only Z-changing extrusions before any layer were seen (all taken as
    /// a descending purge): run again without that rule.
    Rerun,
}
use PassError::Rerun;

impl PassError {
    fn into_convert(self) -> ConvertError {
        match self {
            PassError::Convert(e) => e,
            Rerun => ConvertError::Internal("second pass".into()),
        }
    }
}

impl From<ConvertError> for PassError {
    fn from(e: ConvertError) -> Self {
        PassError::Convert(e)
    }
}

/// Whether the line homes Z or levels the bed (`G28` without axes or with
/// Z, `G29`, `G80`): the firmware then leaves the nozzle at a height of its
/// own, which the file does not state.
fn forgets_z(toks: &[gcz_gcode::Token], text: &[u8]) -> bool {
    match command(toks, text) {
        Some((b'G', n)) => match n.scaled(1) {
            Some(280) => {
                let axis = |t: &gcz_gcode::Token| {
                    matches!(t.kind, TokenKind::Word | TokenKind::Letter)
                        && matches!(t.upper(), b'X' | b'Y' | b'Z')
                };
                let named: Vec<u8> = toks.iter().filter(|t| axis(t)).map(|t| t.upper()).collect();
                named.is_empty() || named.contains(&b'Z')
            }
            Some(290) | Some(800) => true,
            _ => false,
        },
        _ => false,
    }
}

/// One conversion. `descending_purge`: a Z-changing extrusion before the
/// first layer is a purge (dropped) rather than a non-planar move.
fn convert_pass(
    input: &[u8],
    opts: &ConvertOptions,
    sink: &mut dyn LayerSink,
    descending_purge: bool,
) -> Result<ConvertReport, PassError> {
    if input.starts_with(b"GCDE") {
        return Err(ConvertError::Binary.into());
    }
    let mut parser = Parser::new();
    // The file has set Z (an absolute Z word or G92 Z) since its start or
    // the last homing/levelling of Z: the nozzle height is known.
    let mut z_set = false;
    // Z-changing extrusions before the first layer dropped as a purge.
    let mut descents = 0u64;
    let mut st = MachineState::new();
    let mut texts = Texts::new();
    let mut pending_hint: Option<Vec<Step>> = None;
    let mut b = Builder {
        sink,
        cur: None,
        report: ConvertReport::default(),
        node_comments: opts.node_comments,
        broken: false,
    };
    // Flat layer heights seen, for the flatten step.
    let mut last_flat_step: Option<f64> = None;
    let mut prev_layer_z: Option<f64> = None;
    let mut spiral_step: Option<f64> = None;
    // Bounded memory: chords cost memory the input did not.
    let chord_budget = 8 * input.len() as u64 + 1_000_000;
    let mut lineno = 0u64;
    for line in lines(input) {
        lineno += 1;
        let toks = parser.parse(line.text);
        for t in toks {
            if t.kind == TokenKind::Comment {
                if let Some(rest) = t.bytes(line.text).strip_prefix(NODES_COMMENT.as_bytes()) {
                    let parsed = std::str::from_utf8(rest)
                        .ok()
                        .and_then(|s| parse_path_tokens(s.trim_end()).ok());
                    if pending_hint.is_some() {
                        b.report.hints_ignored += 1;
                    }
                    match parsed {
                        Some(h) => pending_hint = Some(h),
                        None => {
                            pending_hint = None;
                            b.report.hints_ignored += 1;
                        }
                    }
                }
            }
            if t.is_word(b'T') {
                b.report.tool_changes += 1;
            }
        }
        let motion = st.apply(line.text, toks);
        // The height is known at the start of this line's move.
        let z_known = z_set;
        if forgets_z(toks, line.text) {
            z_set = false;
        } else if toks.iter().any(|t| t.is_word(b'Z')) {
            let g92 =
                matches!(command(toks, line.text), Some((b'G', n)) if n.scaled(1) == Some(920));
            if g92 || (motion.is_some() && !st.relative_xyz()) {
                z_set = true;
            }
        }
        // The texts of the start point, before `update` moves them on (only
        // extruding X/Y moves need them).
        let from = motion
            .as_ref()
            .filter(|m| {
                m.extrudes
                    && (m.moves_xy() || matches!(m.kind, MotionKind::ArcCw | MotionKind::ArcCcw))
            })
            .map(|_| (texts.point(), texts.c[2].clone()));
        let is_g92 =
            matches!(command(toks, line.text), Some((b'G', n)) if n.scaled(1) == Some(920));
        texts.update(toks, &st, motion.is_some() || is_g92, lineno)?;
        let Some(m) = motion else {
            if command(toks, line.text).is_some() || extended_command(toks, line.text).is_some() {
                b.report.other_commands += 1;
            }
            continue;
        };
        if m.retract {
            b.report.retractions += 1;
            if m.from[..3] != m.to[..3] {
                b.broken = true;
            }
            continue;
        }
        if !m.extrudes {
            // Any travel, even one that comes back (or does not move), is
            // kept as a `G`: the G-code stopped extruding and moved.
            b.report.travel_moves += 1;
            b.broken = true;
            continue;
        }
        let is_arc = matches!(m.kind, MotionKind::ArcCw | MotionKind::ArcCcw);
        if !m.moves_xy() && !is_arc {
            b.report.extrude_only_moves += 1;
            continue;
        }
        let Some((from_pt, from_z)) = from else {
            continue; // unreachable: `from` is set for every such move
        };
        let nonplanar = m.from[2] != m.to[2];
        // A start-code purge or intro line: the nozzle height is not in the
        // file, or not above the bed, or the move descends onto the bed
        // before the first layer. Its text Zs are checked too (a computed
        // Z can round to 0).
        let at_or_below_bed = [m.from[2], m.to[2], from_z.value(), texts.c[2].value()]
            .iter()
            .any(|&z| z <= 0.0);
        let descent = descending_purge && nonplanar && b.cur.is_none();
        if !z_known || at_or_below_bed || descent {
            b.report.purge_moves += 1;
            if descent && z_known && !at_or_below_bed {
                descents += 1;
            }
            b.broken = true;
            continue;
        }
        if is_arc && !opts.linearize_arcs {
            return Err(ConvertError::Arc { line: lineno }.into());
        }
        if nonplanar && !opts.flatten {
            return Err(ConvertError::NonPlanar {
                line: lineno,
                from: m.from[2],
                to: m.to[2],
            }
            .into());
        }
        // The points this move visits after its start.
        let end = texts.point();
        let pts = if is_arc {
            let arc = m.arc.unwrap_or_default();
            let chord = linearize(
                [m.from[0], m.from[1]],
                [m.to[0], m.to[1]],
                m.kind == MotionKind::ArcCw,
                arc,
                opts.arc_tolerance,
            )
            .map_err(|why| ConvertError::BadArc { line: lineno, why })?;
            let dx = texts.dec[0].max(3);
            let dy = texts.dec[1].max(3);
            let mut v = Vec::with_capacity(chord.len() + 1);
            for [x, y] in chord {
                let bad = |value| ConvertError::BadCoord {
                    line: lineno,
                    value,
                };
                v.push(Point {
                    x: Coord::from_f64(x, dx).ok_or(bad(x))?,
                    y: Coord::from_f64(y, dy).ok_or(bad(y))?,
                });
            }
            v.push(end);
            b.report.arcs_linearized += 1;
            v
        } else {
            vec![end]
        };
        let pts: Vec<Point> = {
            let mut last = key(&from_pt);
            pts.into_iter()
                .filter(|p| {
                    let k = key(p);
                    let keep = k != last;
                    last = k;
                    keep
                })
                .collect()
        };
        if pts.is_empty() {
            b.report.zero_length_moves += 1;
            continue;
        }
        if is_arc {
            b.report.arc_chords += pts.len() as u64;
            if b.report.arc_chords > chord_budget {
                return Err(ConvertError::TooManyChords {
                    line: lineno,
                    limit: chord_budget,
                }
                .into());
            }
        }
        // Which layer. With --flatten, from the first Z-changing extrusion
        // on ("spiral mode") every extrusion move is placed by its start Z
        // with a fixed step (spirals also have moves whose Z does not change
        // at the file's precision; they must not start thin layers).
        if nonplanar && spiral_step.is_none() {
            spiral_step = Some(opts.flatten_step.or(last_flat_step).unwrap_or(0.2));
        }
        let (z, zval, new_layer) = match (spiral_step, b.cur.as_ref()) {
            (Some(step), cur) => {
                let new = cur.is_none_or(|c| {
                    let d = m.from[2] - c.zval;
                    d >= step - 1e-9 || d < -1e-6
                });
                let off_layer =
                    nonplanar || cur.is_some_and(|c| !new && (m.from[2] - c.zval).abs() > 1e-6);
                if off_layer {
                    b.report.flattened_moves += 1;
                }
                (from_z, m.from[2], new)
            }
            (None, cur) => {
                let zval = m.to[2];
                let new = cur.is_none_or(|c| (zval - c.zval).abs() > 1e-6);
                if new {
                    match prev_layer_z {
                        Some(p) if zval > p => last_flat_step = Some(zval - p),
                        None if zval > 0.0 => last_flat_step = Some(zval),
                        _ => {}
                    }
                    prev_layer_z = Some(zval);
                }
                (texts.c[2].clone(), zval, new)
            }
        };
        if new_layer {
            b.start_layer(z, zval, pending_hint.take())?;
        }
        b.report.extrusion_moves += 1;
        b.add(from_pt, pts);
    }
    b.finish_layer()?;
    b.report.lines = lineno;
    if b.report.layers == 0 {
        if descents > 0 {
            return Err(Rerun);
        }
        if b.report.purge_moves > 0 {
            return Err(ConvertError::OnlyPurge {
                lines: lineno,
                purge: b.report.purge_moves,
            }
            .into());
        }
        return Err(ConvertError::NoExtrusion {
            lines: lineno,
            travels: b.report.travel_moves,
        }
        .into());
    }
    Ok(b.report)
}

/// The intermediate points (not the start, not the end) of an arc cut into
/// chords no farther than `tol` from it. At most [`MAX_CHORDS`] chords (at
/// the default 0.01 mm that is every full circle up to 2 m of radius).
/// Most chords per arc.
pub const MAX_CHORDS: usize = 1000;

pub(crate) fn linearize(
    from: [f64; 2],
    to: [f64; 2],
    cw: bool,
    arc: gcz_gcode::ArcParams,
    tol: f64,
) -> Result<Vec<[f64; 2]>, &'static str> {
    use std::f64::consts::{PI, TAU};
    let centre = match arc.r {
        Some(r) => {
            let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
            let d = dx.hypot(dy);
            if d == 0.0 {
                return Err("R form with the same start and end point");
            }
            let h2 = r * r - d * d / 4.0;
            if h2 < -1e-9 * r * r {
                return Err("radius smaller than half the distance between the points");
            }
            let h = h2.max(0.0).sqrt();
            // Left of the chord for a counter-clockwise arc up to 180 degrees.
            let mut s = if cw { -1.0 } else { 1.0 };
            if r < 0.0 {
                s = -s;
            }
            let (mx, my) = ((from[0] + to[0]) / 2.0, (from[1] + to[1]) / 2.0);
            [mx - dy / d * h * s, my + dx / d * h * s]
        }
        None => [from[0] + arc.i, from[1] + arc.j],
    };
    let r = (from[0] - centre[0]).hypot(from[1] - centre[1]);
    if !(r.is_finite() && r > 0.0) {
        return Err("zero radius (no I/J/R offset)");
    }
    let a0 = (from[1] - centre[1]).atan2(from[0] - centre[0]);
    let a1 = (to[1] - centre[1]).atan2(to[0] - centre[0]);
    let mut sweep = if cw { a0 - a1 } else { a1 - a0 };
    while sweep < 0.0 {
        sweep += TAU;
    }
    if sweep <= 1e-12 {
        sweep = TAU; // start = end: a full circle
    }
    let theta = if tol >= r {
        PI
    } else {
        (2.0 * (1.0 - tol / r).acos()).max(1e-9)
    };
    let n = ((sweep / theta).ceil() as usize).clamp(1, MAX_CHORDS);
    let dir = if cw { -1.0 } else { 1.0 };
    Ok((1..n)
        .map(|i| {
            let a = a0 + dir * sweep * i as f64 / n as f64;
            [centre[0] + r * a.cos(), centre[1] + r * a.sin()]
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn conv(src: &str) -> (String, String, ConvertReport) {
        conv_with(src, &ConvertOptions::default())
    }
    fn conv_with(src: &str, o: &ConvertOptions) -> (String, String, ConvertReport) {
        let (pf, r) = gcode_to_paths(src.as_bytes(), o).unwrap();
        let (p, c) = pf.write().unwrap();
        (
            String::from_utf8(p).unwrap(),
            String::from_utf8(c).unwrap(),
            r,
        )
    }

    #[test]
    fn square_two_layers_2_5d_and_travel() {
        let src = "G90\nM82\nG1 Z0.20 F600\nG0 X10.00 Y10.00\nG1 X20.00 Y10.00 E1\nG1 Y20.00 E2\n\
                   G1 X10.00 E3\nG1 Y10.00 E4\nG1 E3.2\nG0 X30 Y30\nG1 E4\nG1 X31 E5\n\
                   G1 Z0.40\nG0 X10.00 Y10.00\nG1 X20.00 Y10.00 E6\nG1 Y20.00 E7\nG1 X10.00 E8\n\
                   G1 Y10.00 E9\nG0 X30 Y30\nG1 X31 E10\nM104 S0\n";
        let (p, c, r) = conv(src);
        assert_eq!(p, "0 1 2 3 0 G 4 5\n\n");
        assert_eq!(
            c,
            "10.00,10.00 20.00,10.00 20.00,20.00 10.00,20.00 30,30 31,30 0.20\n0.40\n"
        );
        assert_eq!(r.layers, 2);
        assert_eq!(r.repeat_layers, 1);
        assert_eq!(r.extrusion_moves, 10);
        assert_eq!(r.retractions, 1);
        assert_eq!(r.extrude_only_moves, 1);
        assert_eq!(r.other_commands, 3); // G90, M82, M104
    }

    #[test]
    fn numbers_kept_from_previous_layer_and_x() {
        // Layer 2 drops the first square corner 0 and adds a new point.
        let src = "G1 Z1 F600\nG0 X0 Y0\nG1 X1 Y0 E1\nG1 X1 Y1 E2\nG1 X0 Y0 E3\n\
                   G1 Z2\nG0 X1 Y1\nG1 X1 Y0 E4\n";
        let (p, c, _) = conv(src);
        assert_eq!(p, "0 1 2 0\n2 1\n");
        assert_eq!(c, "0,0 1,0 1,1 1\nx 1,0 1,1 2\n");
    }

    #[test]
    fn relative_moves_and_relative_e() {
        let src =
            "G21\nM83\nG1 Z0.3\nG1 X1.5 Y2.25 F1000\nG91\nG1 X1.0 E0.5\nG1 Y1.00 E0.5\nG1 E-0.8\n";
        let (p, c, r) = conv(src);
        assert_eq!(p, "0 1 2\n");
        assert_eq!(c, "1.5,2.25 2.5,2.25 2.5,3.25 0.3\n");
        assert_eq!(r.retractions, 1);
    }

    #[test]
    fn only_y_written_reuses_x_text() {
        let (_, c, _) = conv("G1 Z0.2\nG1 X1.250 Y0.5\nG1 Y3 E1\n");
        assert_eq!(c, "1.250,0.5 1.250,3 0.2\n");
    }

    #[test]
    fn travel_that_returns_is_kept() {
        let src = "G1 Z0.2\nG1 X1 Y0 E1\nG0 X5\nG0 X1\nG1 X2 E2\nG1 E1\nG1 E2\nG1 X3 E3\n";
        let (p, _, r) = conv(src);
        // The retraction and unretraction in place do not break the path.
        assert_eq!(p, "0 1 G 1 2 3\n");
        assert_eq!(r.travel_moves, 3); // with the first G1 Z0.2
    }

    #[test]
    fn z_hop_is_not_a_layer() {
        let src = "G1 Z0.2\nG1 X1 Y0 E1\nG1 X2 E2\nG1 Z0.6\nG0 X5 Y5\nG1 Z0.2\nG1 X6 E3\n";
        let (p, c, _) = conv(src);
        assert_eq!(p, "0 1 2 G 3 4\n");
        assert_eq!(c, "0,0 1,0 2,0 5,5 6,5 0.2\n");
    }

    #[test]
    fn refusals() {
        let o = ConvertOptions::default();
        let e = gcode_to_paths(b"G1 Z0.2\nG1 X1 Y1 E1\nG1 X2 Y2 Z0.25 E2\n", &o).unwrap_err();
        assert_eq!(
            e,
            ConvertError::NonPlanar {
                line: 3,
                from: 0.2,
                to: 0.25
            }
        );
        let e = gcode_to_paths(b"G1 Z0.2\nG1 X1 Y1 E1\nG2 X3 Y1 I1 J0 E2\n", &o).unwrap_err();
        assert_eq!(e, ConvertError::Arc { line: 3 });
        assert!(e.to_string().contains("--linearize-arcs"));
        let e = gcode_to_paths(b"G0 X1 Y1\nG1 X2 Y2 F100\n", &o).unwrap_err();
        assert!(matches!(
            e,
            ConvertError::NoExtrusion {
                lines: 2,
                travels: 2
            }
        ));
        assert_eq!(
            gcode_to_paths(b"GCDE\x01\x00", &o).unwrap_err(),
            ConvertError::Binary
        );
        // Travel arcs are fine.
        assert!(gcode_to_paths(b"G1 Z0.2\nG2 X2 Y0 I1 J0\nG1 X3 E1\n", &o).is_ok());
    }

    #[test]
    fn arcs_linearized() {
        let o = ConvertOptions {
            linearize_arcs: true,
            arc_tolerance: 0.01,
            ..ConvertOptions::default()
        };
        // Half circle of radius 1 from (0,0) to (2,0) around (1,0), clockwise
        // (through (1,1)).
        let (pf, r) =
            gcode_to_paths(b"G1 Z0.2\nG1 X0.00 Y0.00\nG2 X2.00 Y0.00 I1 J0 E1\n", &o).unwrap();
        assert_eq!(r.arcs_linearized, 1);
        let g = &pf.layers[0].geometry;
        let pts: Vec<(f64, f64)> = g
            .path
            .iter()
            .map(|s| match s {
                Step::Node(n) => {
                    let p = g.node(*n).unwrap();
                    (p.x.value(), p.y.value())
                }
                Step::Travel => panic!("no travel"),
            })
            .collect();
        // theta = 2 acos(0.99) = 0.28308 rad: ceil(pi / theta) = 12 chords.
        assert_eq!(pts.len(), 13);
        assert_eq!(pts[0], (0.0, 0.0));
        assert_eq!(pts[12], (2.0, 0.0));
        for &(x, y) in &pts {
            assert!(((x - 1.0).hypot(y) - 1.0).abs() < 0.002, "{x},{y}");
            assert!(
                y >= 0.0,
                "clockwise from (0,0) around (1,0) goes through y > 0"
            );
        }
        assert_eq!(g.node(1).unwrap().x.text().len(), 5); // 3 decimals
                                                          // R form, counter-clockwise, same half circle below.
        let l = linearize(
            [0.0, 0.0],
            [2.0, 0.0],
            false,
            gcz_gcode::ArcParams {
                i: 0.0,
                j: 0.0,
                r: Some(1.0),
            },
            0.01,
        )
        .unwrap();
        assert!(l
            .iter()
            .all(|p| p[1] < 0.0 && ((p[0] - 1.0).hypot(p[1]) - 1.0).abs() < 1e-9));
        // Full circle when start = end.
        let l = linearize(
            [0.0, 0.0],
            [0.0, 0.0],
            false,
            gcz_gcode::ArcParams {
                i: 1.0,
                j: 0.0,
                r: None,
            },
            0.01,
        )
        .unwrap();
        assert_eq!(l.len(), 22); // ceil(2 pi / 0.28308) = 23 chords
                                 // A huge radius is capped.
        let l = linearize(
            [0.0, 0.0],
            [0.0, 0.0],
            false,
            gcz_gcode::ArcParams {
                i: 1e7,
                j: 0.0,
                r: None,
            },
            0.01,
        )
        .unwrap();
        assert_eq!(l.len(), MAX_CHORDS - 1);
    }

    #[test]
    fn flatten_vase() {
        // Two flat layers of 0.2, then a spiral rising 0.1 per move.
        let src = "G1 Z0.2\nG1 X0 Y0\nG1 X1 E1\nG1 Z0.4\nG1 X0 E2\n\
                   G1 X1 Z0.5 E3\nG1 X0 Z0.6 E4\nG1 X1 Z0.7 E5\nG1 X0 Z0.8 E6\n";
        let o = ConvertOptions {
            flatten: true,
            ..ConvertOptions::default()
        };
        let (p, c, r) = conv_with(src, &o);
        // Moves starting at 0.4 and 0.5 go to layer 0.4; at 0.6 and 0.7 to a new layer 0.6.
        assert_eq!(p, "0 1\n1 0 1 0\n0 1 0\n");
        assert_eq!(c, "0,0 1,0 0.2\n0,0 1,0 0.4\n0,0 1,0 0.6\n");
        assert_eq!(r.flattened_moves, 4);
        // A move inside the spiral whose Z does not change (rounding) does
        // not start a thin layer; the step is the last flat layer's 0.2.
        let src = "G1 Z0.2\nG1 X0 Y0\nG1 X1 E1\nG1 Z0.4\nG1 X0 E2\n\
                   G1 X1 Z0.45 E3\nG1 X0 E4\nG1 X1 Z0.5 E5\nG1 X0 Z0.6 E6\nG1 X1 Z0.65 E7\n";
        let (p, c, r) = conv_with(src, &o);
        assert_eq!(p, "0 1\n1 0 1 0 1 0\n0 1\n");
        assert_eq!(c, "0,0 1,0 0.2\n0,0 1,0 0.4\n0,0 1,0 0.6\n");
        assert_eq!(r.flattened_moves, 5);
        // Without --flatten: refused at the first Z-changing extrusion.
        let e = gcode_to_paths(src.as_bytes(), &ConvertOptions::default()).unwrap_err();
        assert!(matches!(e, ConvertError::NonPlanar { line: 6, .. }));
    }

    #[test]
    fn node_comments() {
        let src = ";GCZ_NODES:3 2 3\nG1 Z1\nG1 X0 Y0\nG1 X1 E1\nG1 X0 E2\n";
        let (p, c, r) = conv(src);
        assert_eq!((p.as_str(), c.as_str()), ("3 2 3\n", "x x 1,0 0,0 1\n"));
        assert_eq!(r.hints_used, 1);
        let o = ConvertOptions {
            node_comments: false,
            ..ConvertOptions::default()
        };
        assert_eq!(conv_with(src, &o).0, "0 1 0\n");
        // A comment that does not fit the moves is ignored.
        let (p, _, r) = conv(";GCZ_NODES:3 2\nG1 Z1\nG1 X0 Y0\nG1 X1 E1\nG1 X0 E2\n");
        assert_eq!((p.as_str(), r.hints_ignored), ("0 1 0\n", 1));
    }

    #[test]
    fn intro_line_before_z_is_set_is_dropped() {
        // Cura's Prusa i3 MK3 start code: home, level, intro line, no Z.
        let src = "G28 W\nG80\nG92 E0.0\nG1 Y-3.0 F1000.0\nG1 X60.0 E9.0 F1000.0\n\
                   G1 X100.0 E21.5 F1000.0\nG92 E0.0\nG1 Z0.2\nG0 X10 Y10\nG1 X20 E1\nG1 Y20 E2\n";
        let (p, c, r) = conv(src);
        assert_eq!(
            (p.as_str(), c.as_str()),
            ("0 1 2\n", "10,10 20,10 20,20 0.2\n")
        );
        assert_eq!(r.purge_moves, 2);
        assert_eq!(r.extrusion_moves, 2);
        // Homing or levelling Z again forgets it; homing X and Y does not.
        let (p, _, r) =
            conv("G1 Z0.2\nG1 X1 E1\nG28 X Y\nG1 X2 E2\nG28\nG1 X3 E3\nG29\nG1 X4 E4\n");
        assert_eq!((p.as_str(), r.purge_moves), ("0 1 G 0 2\n", 2));
        // A relative Z move from an unknown height leaves it unknown; G92 Z sets it.
        let (p, c, r) = conv("G28\nG91\nG1 Z0.3\nG90\nG1 X1 E1\nG92 Z0.3\nG1 X2 E2\n");
        assert_eq!(
            (p.as_str(), c.as_str(), r.purge_moves),
            ("0 1\n", "1,0 2,0 0.3\n", 1)
        );
    }

    #[test]
    fn extrusion_at_or_below_the_bed_is_dropped() {
        let src = "G1 Z1\nG1 X60.0 Z0 E9.0\nG1 X100.0 E21.5\nG1 Z0.2\nG1 X90 E22\n";
        let (p, c, r) = conv(src);
        assert_eq!((p.as_str(), c.as_str()), ("0 1\n", "100.0,0 90,0 0.2\n"));
        assert_eq!(r.purge_moves, 2);
        // A computed Z above 0 (0.1 + 0.2 - 0.3 = 5.6e-17) whose text in the
        // file's precision is 0.0.
        let src = "G1 Z0.1\nG1 X1 E1\nG91\nG1 Z0.2\nG1 Z-0.3\nG1 X1 E2\nG1 Z0.2\nG1 X1 E3\n";
        let (_, c, r) = conv(src);
        assert_eq!(
            (c.as_str(), r.purge_moves),
            ("0,0 1,0 0.1\n2,0 3,0 0.2\n", 1)
        );
    }

    #[test]
    fn descending_purge_before_the_first_layer_is_dropped() {
        // PrusaSlicer's MK4 purge: from Z15 down to the bed while extruding.
        let src = "M83\nG0 X0 Y-4 Z15\nG0 E7 X15 Z0.2 F500\nG0 X25 E4\nG0 X48 Z0.05\n\
                   G0 X51 Z0.2\nG1 X60 Y10\nG1 X70 E1\n";
        let (p, c, r) = conv(src);
        assert_eq!(p, "0 1 G 2 3\n");
        assert_eq!(c, "15,-4 25,-4 60,10 70,10 0.2\n");
        assert_eq!(r.purge_moves, 1);
        // After the first layer a Z-changing extrusion is refused as before.
        let e = gcode_to_paths(
            format!("{src}G1 X80 Z0.4 E1\n").as_bytes(),
            &ConvertOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(e, ConvertError::NonPlanar { line: 9, .. }));
        // A file whose every extrusion changes Z has no flat layer to wait for:
        // refused at its first one, or flattened.
        let vase = "G1 Z0.2\nG1 X0 Y0\nG1 X1 Z0.3 E1\nG1 X0 Z0.4 E2\n";
        let e = gcode_to_paths(vase.as_bytes(), &ConvertOptions::default()).unwrap_err();
        assert!(matches!(e, ConvertError::NonPlanar { line: 3, .. }));
        let o = ConvertOptions {
            flatten: true,
            ..ConvertOptions::default()
        };
        let (p, _, r) = conv_with(vase, &o);
        assert_eq!((p.as_str(), r.purge_moves), ("0 1 0\n", 0));
    }

    #[test]
    fn only_purge_is_refused_clearly() {
        let e = gcode_to_paths(b"G28\nG1 X10 E5\nG1 X20 E10\n", &ConvertOptions::default())
            .unwrap_err();
        assert_eq!(e, ConvertError::OnlyPurge { lines: 3, purge: 2 });
        assert!(e.to_string().contains("before any Z is set"), "{e}");
    }
}
